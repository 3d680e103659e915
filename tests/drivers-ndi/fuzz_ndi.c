/* libFuzzer targets for the NDI framer + parsers (CRC framing included). Built twice:
 * FUZZ_BINARY=0 (fuzz_ndi_tx: text frames through the TX / ERROR / PHSR parsers) and
 * FUZZ_BINARY=1 (fuzz_ndi_bx: binary frames through the BX parser, with a format/parse round
 * trip that must reproduce the parse). The first input byte picks the feed chunk size so the
 * reassembly paths are exercised too. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ndi_lexer.h"
#include "ndi_parse.h"

static void check_same(const ndi_tracking *a, const ndi_tracking *b)
{
    if (a->n != b->n || a->system_status != b->system_status)
        abort();
    for (int i = 0; i < a->n; i++) {
        const ndi_handle_data *x = &a->h[i], *y = &b->h[i];
        if (x->handle != y->handle || x->status != y->status || x->frame != y->frame ||
            x->port_status != y->port_status)
            abort();
        /* -0 may come back as +0 (TX) and a NaN's payload may change (BX). */
        for (int j = 0; j < 4; j++)
            if (!(x->q[j] == y->q[j] || (isnan(x->q[j]) && isnan(y->q[j]))))
                abort();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    size_t chunk = (size_t)(data[0] % 64) + 1;
    data++;
    size--;
    ndi_lexer *lx = ndi_lexer_create();
    if (!lx)
        return 0;
    char err[160];
    ndi_tracking tr, back;
    for (size_t off = 0; off < size;) {
        size_t k = size - off < chunk ? size - off : chunk;
        off += ndi_lexer_feed(lx, data + off, k);
        ndi_frame f;
        while (ndi_lexer_next(lx, &f) == 1) {
#if FUZZ_BINARY
            if (f.kind != NDI_FRAME_BINARY)
                continue;
            if (ndi_parse_bx(f.data, f.len, &tr, err, sizeof err) == 0) {
                uint8_t buf[NDI_MAX_BODY + 16];
                size_t n = ndi_format_bx(&tr, buf, sizeof buf);
                if (n == 0 || ndi_parse_bx(buf + 6, n - 8, &back, err, sizeof err) != 0)
                    abort();
                check_same(&tr, &back);
            }
#else
            if (f.kind != NDI_FRAME_TEXT)
                continue;
            int code, handles[NDI_MAX_HANDLES];
            ndi_parse_error(f.data, f.len, &code);
            ndi_parse_phsr(f.data, f.len, handles, NDI_MAX_HANDLES, err, sizeof err);
            if (ndi_parse_tx(f.data, f.len, &tr, err, sizeof err) == 0) {
                char body[NDI_MAX_TEXT * 2];
                size_t n = ndi_format_tx_body(&tr, body, sizeof body);
                if (n == 0 || ndi_parse_tx((const uint8_t *)body, n, &back, err, sizeof err) != 0)
                    abort();
                check_same(&tr, &back);
            }
#endif
        }
    }
    ndi_lexer_flush(lx);
    ndi_lexer_destroy(lx);
    return 0;
}
