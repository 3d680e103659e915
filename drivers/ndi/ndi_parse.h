/* NDI Combined API reply parsing (reply option 0001: transforms and status), and the formatting
 * of commands and replies that the simulator and the tests share with the driver.
 *
 * TX (text), after the framer removed the CRC: 2 hex handle count; per handle 2 hex handle, then
 * UNOCCUPIED, or DISABLED [+ 8 hex port status + 8 hex frame], or MISSING + port status + frame,
 * or the transform as fixed-width signed decimals Q0 Qx Qy Qz (sign + 5 digits, x 1e-4),
 * Tx Ty Tz (sign + 6 digits, x 0.01 mm), error (sign + 5 digits, x 1e-4 mm), then port status
 * and frame number; each handle's block ends with LF; then 4 hex system status.
 * BX (binary body, little endian): u8 handle count; per handle u8 handle, u8 status (1 valid,
 * 2 missing, 4 disabled); valid: 8 float32 (Q0 Qx Qy Qz Tx Ty Tz error) + u32 port status +
 * u32 frame; missing: u32 port status + u32 frame; disabled: nothing; then u16 system status.
 * (PlusToolkit/ndicapi ndicapi.cxx and NDI's own CAPI sample parse it the same way.) */
#ifndef AXYB_NDI_PARSE_H
#define AXYB_NDI_PARSE_H

#include <stddef.h>
#include <stdint.h>

#define NDI_MAX_HANDLES 24

typedef enum ndi_handle_status {
    NDI_HANDLE_VALID = 1,
    NDI_HANDLE_MISSING = 2,
    NDI_HANDLE_DISABLED = 4
} ndi_handle_status;

typedef struct ndi_handle_data {
    int handle; /* 0x01..0xFF */
    ndi_handle_status status;
    double q[4];  /* w x y z, as sent (not renormalised) */
    double t[3];  /* mm */
    double error; /* RMS, mm */
    uint32_t port_status;
    uint32_t frame;
    int has_frame; /* port status and frame were present */
} ndi_handle_data;

typedef struct ndi_tracking {
    int n;
    ndi_handle_data h[NDI_MAX_HANDLES];
    uint16_t system_status;
} ndi_tracking;

/* 0, or -1 with err naming the cause and the byte offset. */
int ndi_parse_tx(const uint8_t *s, size_t n, ndi_tracking *out, char *err, size_t err_len);
int ndi_parse_bx(const uint8_t *b, size_t n, ndi_tracking *out, char *err, size_t err_len);
/* 1 and *code when the text reply is ERRORnn (nn hex), else 0. */
int ndi_parse_error(const uint8_t *s, size_t n, int *code);
/* PHSR reply: 2 hex count, then per handle 2 hex handle + 3 hex status. Returns the count of
 * handles stored in handles[] (at most max), or -1. */
int ndi_parse_phsr(const uint8_t *s, size_t n, int *handles, int max, char *err, size_t err_len);

/* Formatting. Each returns the bytes written, or 0 when cap is too small. */
/* body + 4 hex CRC + CR: a command ("INIT:") or a text reply ("OKAY"). */
size_t ndi_format_text(const char *body, uint8_t *out, size_t cap);
/* The TX body (without CRC) for tr. */
size_t ndi_format_tx_body(const ndi_tracking *tr, char *out, size_t cap);
/* The complete BX frame (header, CRCs) for tr. */
size_t ndi_format_bx(const ndi_tracking *tr, uint8_t *out, size_t cap);

/* COMM baud code (0..7) for a rate, or -1. */
int ndi_baud_code(int baud);
int ndi_baud_from_code(int code); /* -1 when unknown */

#endif
