/* NDI reply framer; see ndi_lexer.h for the rules. */
#include "ndi_lexer.h"

#include <stdlib.h>
#include <string.h>

#include "ndi_crc.h"

#define BUF_SIZE (NDI_MAX_TEXT + NDI_MAX_BODY + 16 + NDI_LEXER_ROOM)

struct ndi_lexer {
    uint8_t buf[BUF_SIZE];
    size_t pos;  /* start of the unconsumed bytes */
    size_t len;  /* end of the buffered bytes */
    size_t scan; /* text: how far the search for CR has got (absolute index) */
    ndi_lexer_stats st;
};

ndi_lexer *ndi_lexer_create(void)
{
    return calloc(1, sizeof(ndi_lexer));
}
void ndi_lexer_destroy(ndi_lexer *lx)
{
    free(lx);
}

static int is_text(uint8_t b)
{
    return (b >= 0x20 && b <= 0x7E) || b == '\n';
}
static unsigned le16(const uint8_t *p)
{
    return (unsigned)p[0] | ((unsigned)p[1] << 8);
}

static int hexval(uint8_t c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

/* The 4 hex digits at p, or -1. Upper case only: that is what the device sends. */
static long hex4(const uint8_t *p)
{
    long v = 0;
    for (int i = 0; i < 4; i++) {
        int h = hexval(p[i]);
        if (h < 0)
            return -1;
        v = (v << 4) | h;
    }
    return v;
}

size_t ndi_lexer_feed(ndi_lexer *lx, const void *data, size_t n)
{
    if (lx->pos > 0) {
        /* scan may lag pos (it is only meaningful inside a text run): never let it wrap. */
        size_t scan = lx->scan > lx->pos ? lx->scan - lx->pos : 0;
        memmove(lx->buf, lx->buf + lx->pos, lx->len - lx->pos);
        lx->len -= lx->pos;
        lx->scan = scan;
        lx->pos = 0;
    }
    size_t room = BUF_SIZE - lx->len;
    if (n > room)
        n = room;
    memcpy(lx->buf + lx->len, data, n);
    lx->len += n;
    return n;
}

/* A binary header with a valid CRC and a sane length at p (with at least 6 bytes)? */
static int header_ok(const uint8_t *p)
{
    return p[0] == 0xC4 && p[1] == 0xA5 && le16(p + 2) <= NDI_MAX_BODY &&
           ndi_crc16(p, 4) == le16(p + 4);
}

static int take_binary(ndi_lexer *lx, ndi_frame *out)
{
    const uint8_t *p = lx->buf + lx->pos;
    size_t avail = lx->len - lx->pos;
    if (avail < 6)
        return 0;
    if (ndi_crc16(p, 4) != le16(p + 4)) {
        lx->st.bad_crc++; /* a corrupted header: rescan from the next byte */
        lx->pos++;
        return -1;
    }
    size_t body = le16(p + 2);
    if (body > NDI_MAX_BODY) {
        lx->st.garbage++;
        lx->pos++;
        return -1;
    }
    /* A new valid header inside the claimed frame means this one was cut short. */
    size_t total = 6 + body + 2;
    size_t lim = avail < total ? avail : total;
    for (size_t q = 6; q + 6 <= lim; q++) {
        if (header_ok(p + q)) {
            lx->st.truncated++;
            lx->pos += q;
            lx->scan = lx->pos;
            return -1;
        }
    }
    if (avail < total)
        return 0;
    if (ndi_crc16(p + 6, body) != le16(p + 6 + body)) {
        lx->st.bad_crc++;
        lx->pos += total;
        lx->scan = lx->pos;
        return -1;
    }
    out->kind = NDI_FRAME_BINARY;
    out->data = p + 6;
    out->len = body;
    lx->pos += total;
    lx->scan = lx->pos;
    lx->st.frames++;
    return 1;
}

static int line_crc_ok(const uint8_t *s, size_t n)
{
    long want = hex4(s + n - 4);
    return want >= 0 && ndi_crc16(s, n - 4) == (uint16_t)want;
}

static int take_text(ndi_lexer *lx, ndi_frame *out)
{
    if (lx->scan < lx->pos)
        lx->scan = lx->pos;
    size_t i = lx->scan;
    while (i < lx->len && lx->buf[i] != '\r') {
        if (!is_text(lx->buf[i])) {
            /* The run so far was a reply cut short; the byte is looked at again at a boundary. */
            lx->st.truncated++;
            lx->pos = i;
            lx->scan = i;
            return -1;
        }
        if (i - lx->pos >= NDI_MAX_TEXT) {
            lx->st.garbage += i - lx->pos;
            lx->pos = i;
            lx->scan = i;
            return -1;
        }
        i++;
    }
    lx->scan = i;
    if (i == lx->len)
        return 0;
    const uint8_t *s = lx->buf + lx->pos;
    size_t n = i - lx->pos; /* without CR */
    lx->pos = i + 1;
    lx->scan = lx->pos;
    if (n >= 4 && line_crc_ok(s, n)) {
        out->kind = NDI_FRAME_TEXT;
        out->data = s;
        out->len = n - 4;
        lx->st.frames++;
        return 1;
    }
    /* The head of the line may be a reply cut short, followed by a complete one. */
    for (size_t k = 1; n >= 4 && k + 4 <= n; k++) {
        if (line_crc_ok(s + k, n - k)) {
            lx->st.truncated++;
            out->kind = NDI_FRAME_TEXT;
            out->data = s + k;
            out->len = n - k - 4;
            lx->st.frames++;
            return 1;
        }
    }
    if (n < 4)
        lx->st.garbage += n + 1;
    else
        lx->st.bad_crc++;
    return -1;
}

int ndi_lexer_next(ndi_lexer *lx, ndi_frame *out)
{
    for (;;) {
        if (lx->pos >= lx->len)
            return 0;
        int r;
        uint8_t b = lx->buf[lx->pos];
        if (lx->scan > lx->pos) {
            r = take_text(lx, out); /* a text run is in progress */
        } else if (b == 0xC4) {
            if (lx->len - lx->pos < 2)
                return 0;
            if (lx->buf[lx->pos + 1] == 0xA5) {
                r = take_binary(lx, out);
            } else {
                lx->st.garbage++;
                lx->pos++;
                r = -1;
            }
        } else if (is_text(b)) {
            r = take_text(lx, out);
        } else {
            lx->st.garbage++;
            lx->pos++;
            lx->scan = lx->pos;
            r = -1;
        }
        if (r >= 0)
            return r;
    }
}

void ndi_lexer_flush(ndi_lexer *lx)
{
    if (lx->pos < lx->len)
        lx->st.truncated++;
    ndi_lexer_reset(lx);
}

void ndi_lexer_reset(ndi_lexer *lx)
{
    lx->pos = lx->len = lx->scan = 0;
}

void ndi_lexer_stats_get(const ndi_lexer *lx, ndi_lexer_stats *out)
{
    *out = lx->st;
}
