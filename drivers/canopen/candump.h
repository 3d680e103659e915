/* axyb CANopen driver — candump log lines (can-utils `candump -L` / `canplayer` format).
 *
 *   (1700000000.123456) can0 181#0102030405060708
 *
 * Timestamp in seconds with up to 9 fractional digits (candump writes 6), interface name, then
 * the frame: 3 hex digits for an 11-bit id, 8 hex digits for a 29-bit id (or, with CAN_ERR_FLAG
 * 0x20000000 set in them, an error frame), '#', then 0..8 data bytes as hex pairs, optionally
 * separated by '.'. `R` (or `r`) after '#' marks an RTR frame, optionally followed by its DLC
 * digit. CAN FD frames (`##`) are reported as unsupported. A line that does not start with '(' is
 * not a frame and is skipped (blank lines, comments). */
#ifndef AXYB_CANDUMP_H
#define AXYB_CANDUMP_H

#include <stddef.h>
#include <stdint.h>

#include <linux/can.h>
#include <net/if.h>

typedef struct candump_record {
    int64_t utime; /* microseconds since the epoch (fraction beyond 1 us truncated) */
    char ifname[IF_NAMESIZE];
    struct can_frame frame; /* as SocketCAN would deliver it: flags in can_id, len, data */
} candump_record;

enum { CANDUMP_ERROR = -1, CANDUMP_SKIP = 0, CANDUMP_FRAME = 1 };

/* Parses one line (len bytes, no NUL needed; a trailing "\n" or "\r\n" is allowed).
 * Returns CANDUMP_FRAME with *out filled, CANDUMP_SKIP for a non-frame line, or CANDUMP_ERROR
 * with err naming the column and the problem. */
int candump_parse_line(const char *line, size_t len, candump_record *out, char *err,
                       size_t err_len);

/* Writes the record as one line with a trailing '\n' (the format candump -L writes and
 * canplayer reads). Returns the length, or -1 if buf is too small or the record cannot be
 * written (negative time). 64 bytes always suffice. */
int candump_format_line(const candump_record *r, char *buf, size_t len);

/* Reads a log file line by line. Errors carry "path:line:". */
typedef struct candump_reader candump_reader;

int candump_reader_open(const char *path, candump_reader **out, char *err, size_t err_len);
/* 1: *out holds the next frame; 0: end of file; -1: a malformed line (err says where) or a read
 * error (candump_reader_failed() then returns 1). After a malformed line the reader can go on. */
int candump_reader_next(candump_reader *r, candump_record *out, char *err, size_t err_len);
int candump_reader_failed(const candump_reader *r);
long candump_reader_line(const candump_reader *r); /* number of the last line read */
void candump_reader_close(candump_reader *r);

#endif
