/* axyb CANopen driver — candump log lines (see candump.h). */
#include "candump.h"

#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int hexval(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

static int is_blank(char c)
{
    return c == ' ' || c == '\t';
}

#define FAIL(...)                                                                                  \
    do {                                                                                           \
        snprintf(err, err_len, __VA_ARGS__);                                                       \
        return CANDUMP_ERROR;                                                                      \
    } while (0)

int candump_parse_line(const char *s, size_t n, candump_record *out, char *err, size_t err_len)
{
    /* Line end: "\n" or "\r\n" (a log written on another system), then trailing blanks. */
    if (n > 0 && s[n - 1] == '\n')
        n--;
    if (n > 0 && s[n - 1] == '\r')
        n--;
    while (n > 0 && is_blank(s[n - 1]))
        n--;
    if (n == 0 || s[0] != '(')
        return CANDUMP_SKIP;
    memset(out, 0, sizeof *out);

    /* (seconds.fraction) */
    size_t i = 1;
    int64_t sec = 0;
    size_t d0 = i;
    while (i < n && s[i] >= '0' && s[i] <= '9') {
        if (i - d0 >= 12)
            FAIL("column %zu: timestamp seconds have more than 12 digits", d0 + 1);
        sec = sec * 10 + (s[i] - '0');
        i++;
    }
    if (i == d0)
        FAIL("column %zu: expected timestamp seconds after '('", i + 1);
    if (i >= n || s[i] != '.')
        FAIL("column %zu: expected '.' in the timestamp", i + 1);
    i++;
    int64_t usec = 0;
    size_t f0 = i;
    while (i < n && s[i] >= '0' && s[i] <= '9') {
        if (i - f0 >= 9)
            FAIL("column %zu: timestamp fraction has more than 9 digits", f0 + 1);
        if (i - f0 < 6)
            usec = usec * 10 + (s[i] - '0');
        i++;
    }
    if (i == f0)
        FAIL("column %zu: expected digits after '.' in the timestamp", i + 1);
    for (size_t k = i - f0; k < 6; k++)
        usec *= 10;
    if (i >= n || s[i] != ')')
        FAIL("column %zu: expected ')' closing the timestamp", i + 1);
    i++;
    out->utime = sec * 1000000 + usec;

    /* interface (candump -L right-aligns names, so several blanks may precede it) */
    if (i >= n || !is_blank(s[i]))
        FAIL("column %zu: expected a blank after the timestamp", i + 1);
    while (i < n && is_blank(s[i]))
        i++;
    size_t n0 = i;
    while (i < n && !is_blank(s[i])) {
        /* A NUL or control byte would make the name read back differently (found by fuzzing). */
        if ((unsigned char)s[i] < 0x20 || s[i] == 0x7f)
            FAIL("column %zu: control character 0x%02X in the interface name", i + 1,
                 (unsigned)(unsigned char)s[i]);
        i++;
    }
    if (i == n0)
        FAIL("column %zu: expected an interface name", n0 + 1);
    if (i == n)
        FAIL("column %zu: expected a frame after the interface name", i + 1);
    if (i - n0 >= IF_NAMESIZE)
        FAIL("column %zu: interface name longer than %d characters", n0 + 1, IF_NAMESIZE - 1);
    memcpy(out->ifname, s + n0, i - n0);
    out->ifname[i - n0] = '\0';
    while (i < n && is_blank(s[i]))
        i++;

    /* id */
    size_t id0 = i;
    uint32_t id = 0;
    while (i < n && hexval(s[i]) >= 0 && i - id0 < 8) {
        id = id << 4 | (uint32_t)hexval(s[i]);
        i++;
    }
    size_t idlen = i - id0;
    if (i >= n || s[i] != '#') {
        if (i < n && hexval(s[i]) >= 0)
            FAIL("column %zu: CAN id longer than 8 hex digits", id0 + 1);
        if (idlen == 0)
            FAIL("column %zu: expected a hex CAN id", id0 + 1);
        FAIL("column %zu: expected '#' after the CAN id", i + 1);
    }
    if (idlen == 0)
        FAIL("column %zu: expected a hex CAN id", id0 + 1);
    canid_t can_id;
    if (idlen == 3) {
        if (id > CAN_SFF_MASK)
            FAIL("column %zu: standard id 0x%03X exceeds 11 bits (0x7FF)", id0 + 1, (unsigned)id);
        can_id = id;
    } else if (idlen == 8) {
        if (id & CAN_ERR_FLAG) {
            if (id & (CAN_EFF_FLAG | CAN_RTR_FLAG))
                FAIL("column %zu: error frame id 0x%08X has EFF/RTR bits set", id0 + 1,
                     (unsigned)id);
            can_id = id; /* error class bits with CAN_ERR_FLAG, as SocketCAN delivers them */
        } else {
            if (id > CAN_EFF_MASK)
                FAIL("column %zu: extended id 0x%08X exceeds 29 bits", id0 + 1, (unsigned)id);
            can_id = id | CAN_EFF_FLAG;
        }
    } else {
        FAIL("column %zu: CAN id must have 3 (standard) or 8 (extended) hex digits, not %zu",
             id0 + 1, idlen);
    }
    i++; /* '#' */

    /* data */
    if (i < n && (s[i] == 'R' || s[i] == 'r')) {
        if (can_id & CAN_ERR_FLAG)
            FAIL("column %zu: an error frame cannot be an RTR", i + 1);
        can_id |= CAN_RTR_FLAG;
        i++;
        if (i < n) {
            int d = hexval(s[i]);
            if (d < 0 || d > CAN_MAX_DLC || i + 1 != n)
                FAIL("column %zu: RTR takes only an optional DLC digit 0..8", i + 1);
            out->frame.len = (uint8_t)d;
        }
    } else if (i < n && s[i] == '#') {
        FAIL("column %zu: CAN FD frames (##) are not supported", i + 1);
    } else {
        int len = 0;
        while (i < n) {
            if (s[i] == '.') {
                i++;
                continue;
            }
            if (is_blank(s[i]))
                FAIL("column %zu: unexpected text after the frame", i + 1);
            int hi = hexval(s[i]);
            if (hi < 0)
                FAIL("column %zu: '%c' is not a hex digit", i + 1,
                     (s[i] >= 0x20 && s[i] < 0x7f) ? s[i] : '?');
            if (i + 1 >= n || hexval(s[i + 1]) < 0)
                FAIL("column %zu: data byte needs two hex digits", i + 1);
            if (len == CAN_MAX_DLEN)
                FAIL("column %zu: more than %d data bytes", i + 1, CAN_MAX_DLEN);
            out->frame.data[len++] = (uint8_t)(hi << 4 | hexval(s[i + 1]));
            i += 2;
        }
        out->frame.len = (uint8_t)len;
    }
    out->frame.can_id = can_id;
    return CANDUMP_FRAME;
}

int candump_format_line(const candump_record *r, char *buf, size_t len)
{
    if (r->utime < 0)
        return -1;
    const struct can_frame *f = &r->frame;
    char frame[32];
    int n;
    if (f->can_id & CAN_ERR_FLAG)
        n = snprintf(frame, sizeof frame, "%08X#",
                     (unsigned)(f->can_id & (CAN_ERR_MASK | CAN_ERR_FLAG)));
    else if (f->can_id & CAN_EFF_FLAG)
        n = snprintf(frame, sizeof frame, "%08X#", (unsigned)(f->can_id & CAN_EFF_MASK));
    else
        n = snprintf(frame, sizeof frame, "%03X#", (unsigned)(f->can_id & CAN_SFF_MASK));
    unsigned dlen = f->len > CAN_MAX_DLEN ? CAN_MAX_DLEN : f->len;
    if (!(f->can_id & CAN_ERR_FLAG) && (f->can_id & CAN_RTR_FLAG)) {
        if (dlen > 0)
            snprintf(frame + n, sizeof frame - (size_t)n, "R%u", dlen);
        else
            snprintf(frame + n, sizeof frame - (size_t)n, "R");
    } else {
        for (unsigned k = 0; k < dlen; k++)
            n += snprintf(frame + n, sizeof frame - (size_t)n, "%02X", f->data[k]);
    }
    const char *ifname = r->ifname[0] ? r->ifname : "can0";
    int w = snprintf(buf, len, "(%010" PRId64 ".%06" PRId64 ") %s %s\n", r->utime / 1000000,
                     r->utime % 1000000, ifname, frame);
    if (w < 0 || (size_t)w >= len)
        return -1;
    return w;
}

struct candump_reader {
    FILE *fp;
    char *path;
    char *line;
    size_t cap;
    long lineno;
    int failed;
};

int candump_reader_open(const char *path, candump_reader **out, char *err, size_t err_len)
{
    FILE *fp = fopen(path, "r");
    if (fp == NULL) {
        snprintf(err, err_len, "candump %s: %s", path, strerror(errno));
        return -1;
    }
    candump_reader *r = calloc(1, sizeof *r);
    char *p = strdup(path);
    if (r == NULL || p == NULL) {
        free(r);
        free(p);
        fclose(fp);
        snprintf(err, err_len, "candump %s: out of memory", path);
        return -1;
    }
    r->fp = fp;
    r->path = p;
    *out = r;
    return 0;
}

int candump_reader_next(candump_reader *r, candump_record *out, char *err, size_t err_len)
{
    for (;;) {
        errno = 0;
        ssize_t n = getline(&r->line, &r->cap, r->fp);
        if (n < 0) {
            if (ferror(r->fp)) {
                r->failed = 1;
                snprintf(err, err_len, "%s:%ld: read error: %s", r->path, r->lineno + 1,
                         strerror(errno ? errno : EIO));
                return -1;
            }
            return 0;
        }
        r->lineno++;
        char why[128];
        int rc = candump_parse_line(r->line, (size_t)n, out, why, sizeof why);
        if (rc == CANDUMP_FRAME)
            return 1;
        if (rc == CANDUMP_ERROR) {
            snprintf(err, err_len, "%s:%ld: %s", r->path, r->lineno, why);
            return -1;
        }
    }
}

int candump_reader_failed(const candump_reader *r)
{
    return r->failed;
}

long candump_reader_line(const candump_reader *r)
{
    return r->lineno;
}

void candump_reader_close(candump_reader *r)
{
    if (r == NULL)
        return;
    fclose(r->fp);
    free(r->line);
    free(r->path);
    free(r);
}
