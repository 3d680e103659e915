/* Frames per second through the framer (CRC check) and the TX / BX parsers, for replies with
 * 1 and 4 handles, fed in 4 KiB reads as the driver does. Prints figures; asserts nothing. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ndi_lexer.h"
#include "ndi_parse.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void run(int binary, int handles, long frames)
{
    ndi_tracking tr = {0};
    tr.n = handles;
    for (int k = 0; k < handles; k++)
        tr.h[k] = (ndi_handle_data){.handle = 0x0A + k,
                                    .status = NDI_HANDLE_VALID,
                                    .q = {0.8286, 0.1156, 0.2667, -0.4784},
                                    .t = {587.95, 897.72, -632.98},
                                    .error = 0.1,
                                    .port_status = 0x31,
                                    .frame = 1234,
                                    .has_frame = 1};
    uint8_t one[2048];
    size_t n1;
    if (binary) {
        n1 = ndi_format_bx(&tr, one, sizeof one);
    } else {
        char body[1024];
        ndi_format_tx_body(&tr, body, sizeof body);
        n1 = ndi_format_text(body, one, sizeof one);
    }
    /* A stream of 256 replies, replayed. */
    size_t per = 256, sn = n1 * per;
    uint8_t *stream = malloc(sn);
    for (size_t i = 0; i < per; i++)
        memcpy(stream + i * n1, one, n1);
    ndi_lexer *lx = ndi_lexer_create();
    long parsed = 0, bad = 0;
    char err[160];
    double t0 = now_s();
    while (parsed < frames) {
        for (size_t off = 0; off < sn;) {
            size_t k = sn - off < NDI_LEXER_ROOM ? sn - off : NDI_LEXER_ROOM;
            off += ndi_lexer_feed(lx, stream + off, k);
            ndi_frame f;
            while (ndi_lexer_next(lx, &f) == 1) {
                int r = binary ? ndi_parse_bx(f.data, f.len, &tr, err, sizeof err)
                               : ndi_parse_tx(f.data, f.len, &tr, err, sizeof err);
                if (r == 0)
                    parsed++;
                else
                    bad++;
            }
        }
    }
    double dt = now_s() - t0;
    printf("%s %d handle%s: %zu bytes/reply, %ld frames in %.3f s = %.0f frames/s (%.1f MB/s)%s\n",
           binary ? "BX" : "TX", handles, handles > 1 ? "s" : " ", n1, parsed, dt, parsed / dt,
           parsed * (double)n1 / dt / 1e6, bad ? " PARSE ERRORS" : "");
    ndi_lexer_destroy(lx);
    free(stream);
}

int main(int argc, char **argv)
{
    long frames = argc > 1 ? atol(argv[1]) : 2000000;
    printf("bench_ndi_parse: framer (CRC-16/ARC) + parser, %ld frames per case\n", frames);
    run(0, 1, frames);
    run(1, 1, frames);
    run(0, 4, frames / 2);
    run(1, 4, frames / 2);
    return 0;
}
