/* NDI reply framer (after gpsd's packet layer): bytes in, CRC-checked replies out.
 *
 * Two reply shapes share one stream:
 *   text   printable ASCII (and LF) + 4 upper-case hex CRC + CR        ("OKAYA896\r", TX replies)
 *   binary C4 A5, u16 body length, u16 header CRC, body, u16 body CRC  (BX replies, little endian)
 *
 * Resynchronisation and what is counted:
 *   garbage    bytes that cannot start a reply (control or high bytes outside a frame, an over-long
 *              line, a binary header whose length is absurd), counted per byte and skipped;
 *   bad_crc    a reply whose CRC does not match (the whole reply is dropped);
 *   truncated  a reply cut short: a text run interrupted by a non-text byte, a text line whose CRC
 *              fails but whose tail is a valid reply (the head was a reply cut short), a binary
 *              frame with a valid header interrupted by the next valid header, or a partial reply
 *              still pending when ndi_lexer_flush() is called (the driver calls it when a reply
 *              times out).
 * A valid reply that follows any of these is still delivered. */
#ifndef AXYB_NDI_LEXER_H
#define AXYB_NDI_LEXER_H

#include <stddef.h>
#include <stdint.h>

#define NDI_MAX_TEXT 4096 /* longest text reply, CRC included */
#define NDI_MAX_BODY 4096 /* longest binary body */

typedef enum ndi_frame_kind { NDI_FRAME_TEXT = 1, NDI_FRAME_BINARY = 2 } ndi_frame_kind;

typedef struct ndi_frame {
    ndi_frame_kind kind;
    const uint8_t *data; /* text: reply without CRC and CR; binary: the body only */
    size_t len;
} ndi_frame;

typedef struct ndi_lexer_stats {
    uint64_t frames;
    uint64_t bad_crc;
    uint64_t truncated;
    uint64_t garbage; /* bytes */
} ndi_lexer_stats;

typedef struct ndi_lexer ndi_lexer;

ndi_lexer *ndi_lexer_create(void);
void ndi_lexer_destroy(ndi_lexer *lx);
/* Appends bytes; returns how many were taken (all of them, once ndi_lexer_next has returned 0,
 * up to NDI_LEXER_ROOM bytes). */
#define NDI_LEXER_ROOM 4096
size_t ndi_lexer_feed(ndi_lexer *lx, const void *data, size_t n);
/* 1 and *out filled when a reply is complete (data valid until the next call), 0 when more bytes
 * are needed. */
int ndi_lexer_next(ndi_lexer *lx, ndi_frame *out);
/* Drops whatever is pending; a partial reply counts as truncated. */
void ndi_lexer_flush(ndi_lexer *lx);
/* Forgets pending bytes without counting them (reconnect). */
void ndi_lexer_reset(ndi_lexer *lx);
void ndi_lexer_stats_get(const ndi_lexer *lx, ndi_lexer_stats *out);

#endif
