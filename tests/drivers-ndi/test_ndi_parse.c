/* NDI CRC, framer and parser on handcrafted replies: valid, MISSING, DISABLED, ERROR, bad CRC,
 * truncated, garbage between frames — each counted and skipped, nothing valid lost. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "ndi_crc.h"
#include "ndi_lexer.h"
#include "ndi_parse.h"

static void test_crc_vectors(void **state)
{
    (void)state;
    static const struct {
        const char *s;
        uint16_t crc;
    } v[] = {{"RESET", 0xBE6F},      {"INIT:", 0xE3A5},   {"OKAY", 0xA896},
             {"COMM:50000", 0x0048}, {"TX:0001", 0x031A}, {"BX:0001", 0xC26D}};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        assert_int_equal(ndi_crc16(v[i].s, strlen(v[i].s)), v[i].crc);
    uint8_t out[32];
    size_t n = ndi_format_text("TX:0001", out, sizeof out);
    assert_int_equal(n, 12);
    assert_memory_equal(out, "TX:0001031A\r", 12);
    /* Incremental == one-shot. */
    assert_int_equal(ndi_crc16_update(ndi_crc16("CO", 2), "MM:50000", 8), 0x0048);
}

/* A TX reply with one valid handle: q = (0.5, -0.5, 0.5, -0.5), t = (12.34, -567.89, 1000.00),
 * error 0.1234, port status 00000031, frame 0000ABCD, system status 0000. */
static const char *tx_valid = "010A+05000-05000+05000-05000+001234-056789+100000+01234"
                              "000000310000ABCD\n0000";

static void test_tx_valid(void **state)
{
    (void)state;
    ndi_tracking tr;
    char err[160];
    assert_int_equal(
        ndi_parse_tx((const uint8_t *)tx_valid, strlen(tx_valid), &tr, err, sizeof err), 0);
    assert_int_equal(tr.n, 1);
    const ndi_handle_data *h = &tr.h[0];
    assert_int_equal(h->handle, 0x0A);
    assert_int_equal(h->status, NDI_HANDLE_VALID);
    assert_true(fabs(h->q[0] - 0.5) < 1e-12 && fabs(h->q[1] + 0.5) < 1e-12);
    assert_true(fabs(h->t[0] - 12.34) < 1e-9 && fabs(h->t[1] + 567.89) < 1e-9);
    assert_true(fabs(h->t[2] - 1000.0) < 1e-9);
    assert_true(fabs(h->error - 0.1234) < 1e-12);
    assert_int_equal(h->port_status, 0x31);
    assert_int_equal(h->frame, 0xABCD);
    assert_int_equal(tr.system_status, 0);
    /* Formatting it back gives the same text. */
    char back[512];
    size_t n = ndi_format_tx_body(&tr, back, sizeof back);
    assert_int_equal(n, strlen(tx_valid));
    assert_memory_equal(back, tx_valid, n);
}

static void test_tx_missing_disabled_unoccupied(void **state)
{
    (void)state;
    const char *s = "030AMISSING000000710000000F\n0BDISABLED\n0CUNOCCUPIED\n0001";
    ndi_tracking tr;
    char err[160];
    assert_int_equal(ndi_parse_tx((const uint8_t *)s, strlen(s), &tr, err, sizeof err), 0);
    assert_int_equal(tr.n, 2); /* the unoccupied port carries nothing */
    assert_int_equal(tr.h[0].status, NDI_HANDLE_MISSING);
    assert_int_equal(tr.h[0].frame, 15);
    assert_int_equal(tr.h[0].port_status, 0x71);
    assert_int_equal(tr.h[1].handle, 0x0B);
    assert_int_equal(tr.h[1].status, NDI_HANDLE_DISABLED);
    assert_int_equal(tr.h[1].has_frame, 0);
    assert_int_equal(tr.system_status, 1);
}

static void test_tx_malformed(void **state)
{
    (void)state;
    ndi_tracking tr;
    char err[160];
    /* A digit where the sign of Qx belongs: the error names the field and the byte. */
    const char *s = "010A+0500005000+05000-05000+001234-056789+100000+01234000000310000ABCD\n0000";
    assert_int_equal(ndi_parse_tx((const uint8_t *)s, strlen(s), &tr, err, sizeof err), -1);
    assert_non_null(strstr(err, "quaternion field 1"));
    assert_non_null(strstr(err, "byte 10"));
    const char *t = "02"; /* count without handles */
    assert_int_equal(ndi_parse_tx((const uint8_t *)t, 2, &tr, err, sizeof err), -1);
    const char *u = "010AMISSING000000710000000F0000"; /* no LF */
    assert_int_equal(ndi_parse_tx((const uint8_t *)u, strlen(u), &tr, err, sizeof err), -1);
    assert_non_null(strstr(err, "line feed"));
}

static ndi_tracking sample_tracking(void)
{
    ndi_tracking tr = {0};
    tr.n = 3;
    tr.h[0] = (ndi_handle_data){.handle = 0x0A,
                                .status = NDI_HANDLE_VALID,
                                .q = {0.5, -0.5, 0.5, -0.5},
                                .t = {12.5, -567.25, 1000},
                                .error = 0.125,
                                .port_status = 0x31,
                                .frame = 77,
                                .has_frame = 1};
    tr.h[1] = (ndi_handle_data){.handle = 0x0B,
                                .status = NDI_HANDLE_MISSING,
                                .port_status = 0x71,
                                .frame = 77,
                                .has_frame = 1};
    tr.h[2] = (ndi_handle_data){.handle = 0x0C, .status = NDI_HANDLE_DISABLED};
    tr.system_status = 0x0002;
    return tr;
}

static void test_bx_roundtrip(void **state)
{
    (void)state;
    ndi_tracking tr = sample_tracking(), back;
    uint8_t buf[512];
    size_t n = ndi_format_bx(&tr, buf, sizeof buf);
    /* 6 header + 1 + (2+32+8) + (2+8) + 2 + 2 system + 2 body CRC */
    assert_int_equal(n, 6 + 1 + 42 + 10 + 2 + 2 + 2);
    assert_int_equal(buf[0], 0xC4);
    assert_int_equal(buf[1], 0xA5);
    ndi_lexer *lx = ndi_lexer_create();
    ndi_lexer_feed(lx, buf, n);
    ndi_frame f;
    assert_int_equal(ndi_lexer_next(lx, &f), 1);
    assert_int_equal(f.kind, NDI_FRAME_BINARY);
    char err[160];
    assert_int_equal(ndi_parse_bx(f.data, f.len, &back, err, sizeof err), 0);
    assert_int_equal(back.n, 3);
    assert_true(back.h[0].q[1] == -0.5 && back.h[0].t[1] == -567.25 && back.h[0].error == 0.125);
    assert_int_equal(back.h[0].frame, 77);
    assert_int_equal(back.h[1].status, NDI_HANDLE_MISSING);
    assert_int_equal(back.h[1].frame, 77);
    assert_int_equal(back.h[2].status, NDI_HANDLE_DISABLED);
    assert_int_equal(back.system_status, 2);
    /* A body one byte short of its system status is an error naming the place. */
    assert_int_equal(ndi_parse_bx(f.data, f.len - 1, &back, err, sizeof err), -1);
    assert_non_null(strstr(err, "system status"));
    /* Unknown handle status. */
    uint8_t bad[] = {1, 0x0A, 0x03, 0, 0};
    assert_int_equal(ndi_parse_bx(bad, sizeof bad, &back, err, sizeof err), -1);
    assert_non_null(strstr(err, "unknown handle status 0x03"));
    ndi_lexer_destroy(lx);
}

static void test_error_reply(void **state)
{
    (void)state;
    uint8_t buf[32];
    size_t n = ndi_format_text("ERROR0C", buf, sizeof buf);
    ndi_lexer *lx = ndi_lexer_create();
    ndi_lexer_feed(lx, buf, n);
    ndi_frame f;
    assert_int_equal(ndi_lexer_next(lx, &f), 1);
    int code = -1;
    assert_int_equal(ndi_parse_error(f.data, f.len, &code), 1);
    assert_int_equal(code, 0x0C);
    assert_int_equal(ndi_parse_error((const uint8_t *)"OKAY", 4, &code), 0);
    ndi_lexer_destroy(lx);
}

/* Every kind of damage in one stream, with valid replies between: each damage is counted, each
 * valid reply comes out, in order. */
static void test_stream_damage(void **state)
{
    (void)state;
    ndi_tracking tr = sample_tracking();
    uint8_t bx[512], txt[512], okay[16], bad[512], stream[8192];
    char body[512];
    size_t nbx = ndi_format_bx(&tr, bx, sizeof bx);
    ndi_format_tx_body(&tr, body, sizeof body);
    size_t ntx = ndi_format_text(body, txt, sizeof txt);
    size_t nok = ndi_format_text("OKAY", okay, sizeof okay);
    size_t n = 0;
#define ADD(p, k)                                                                                  \
    do {                                                                                           \
        memcpy(stream + n, p, k);                                                                  \
        n += k;                                                                                    \
    } while (0)
    ADD(txt, ntx);                  /* 1 valid TX */
    ADD("\x01\xFE\x80\x13\x00", 5); /* garbage: 5 bytes */
    ADD(bx, nbx);                   /* 2 valid BX */
    memcpy(bad, txt, ntx);
    bad[ntx - 2] ^= 1; /* bad CRC on a text reply */
    ADD(bad, ntx);
    ADD(okay, nok); /* 3 OKAY */
    memcpy(bad, bx, nbx);
    bad[nbx - 1] ^= 0x55; /* bad body CRC on a binary reply */
    ADD(bad, nbx);
    ADD(bx, nbx);           /* 4 valid BX */
    ADD(bx, nbx / 2);       /* binary reply cut short by the next one */
    ADD(bx, nbx);           /* 5 valid BX */
    ADD(txt, ntx / 2);      /* text reply cut short by the next one */
    ADD(txt, ntx);          /* 6 valid TX */
    ADD("\xFF\xC4\x00", 3); /* garbage with a lone C4: 3 bytes */
    ADD(okay, nok);         /* 7 OKAY */
    ADD(txt, ntx / 3);      /* a reply still pending at the reply timeout */

    /* Feed in awkward pieces to exercise reassembly. */
    ndi_lexer *lx = ndi_lexer_create();
    ndi_frame f;
    int kinds[16], got = 0;
    size_t lens[16];
    for (size_t off = 0; off < n;) {
        size_t k = n - off < 7 ? n - off : 7;
        ndi_lexer_feed(lx, stream + off, k);
        off += k;
        while (ndi_lexer_next(lx, &f) == 1) {
            assert_true(got < 16);
            kinds[got] = f.kind;
            lens[got++] = f.len;
        }
    }
    ndi_lexer_flush(lx);
    assert_int_equal(got, 7);
    const int want[] = {NDI_FRAME_TEXT,   NDI_FRAME_BINARY, NDI_FRAME_TEXT, NDI_FRAME_BINARY,
                        NDI_FRAME_BINARY, NDI_FRAME_TEXT,   NDI_FRAME_TEXT};
    for (int i = 0; i < 7; i++)
        assert_int_equal(kinds[i], want[i]);
    assert_int_equal(lens[0], ntx - 5);
    assert_int_equal(lens[2], 4);
    assert_int_equal(lens[5], ntx - 5);
    ndi_lexer_stats st;
    ndi_lexer_stats_get(lx, &st);
    assert_int_equal(st.frames, 7);
    assert_int_equal(st.bad_crc, 2);
    assert_int_equal(st.truncated, 3); /* binary cut, text cut, pending at flush */
    assert_int_equal(st.garbage, 8);
    ndi_lexer_destroy(lx);
}

/* The garbage/truncation paths must never swallow the valid reply right after them. */
static void test_truncated_then_valid_text(void **state)
{
    (void)state;
    uint8_t okay[16], reset[16];
    size_t nok = ndi_format_text("OKAY", okay, sizeof okay);
    size_t nrs = ndi_format_text("RESET", reset, sizeof reset);
    ndi_lexer *lx = ndi_lexer_create();
    ndi_lexer_feed(lx, "RES", 3);
    ndi_lexer_feed(lx, okay, nok);
    ndi_frame f;
    assert_int_equal(ndi_lexer_next(lx, &f), 1);
    assert_int_equal(f.len, 4);
    assert_memory_equal(f.data, "OKAY", 4);
    ndi_lexer_feed(lx, reset, nrs);
    assert_int_equal(ndi_lexer_next(lx, &f), 1);
    assert_memory_equal(f.data, "RESET", 5);
    assert_int_equal(ndi_lexer_next(lx, &f), 0);
    ndi_lexer_stats st;
    ndi_lexer_stats_get(lx, &st);
    assert_int_equal(st.truncated, 1);
    assert_int_equal(st.bad_crc, 0);
    ndi_lexer_destroy(lx);
}

static void test_phsr(void **state)
{
    (void)state;
    int h[4];
    char err[160];
    assert_int_equal(ndi_parse_phsr((const uint8_t *)"020A0010B031", 12, h, 4, err, sizeof err), 2);
    assert_int_equal(h[0], 0x0A);
    assert_int_equal(h[1], 0x0B);
    assert_int_equal(ndi_parse_phsr((const uint8_t *)"00", 2, h, 4, err, sizeof err), 0);
    assert_int_equal(ndi_parse_phsr((const uint8_t *)"010A", 4, h, 4, err, sizeof err), -1);
    assert_int_equal(ndi_baud_code(115200), 5);
    assert_int_equal(ndi_baud_code(921600), 6);
    assert_int_equal(ndi_baud_code(1228739), 7);
    assert_int_equal(ndi_baud_code(4800), -1);
}

/* Fuzzer-found (fuzz_ndi_tx): a lone C4 skipped as garbage left the CR search index behind
 * the consumed position, and the next feed's compaction wrapped it around. Replays the input
 * the way the fuzzer does (chunk size from the first byte). */
static void test_regression_scan_wrap(void **state)
{
    (void)state;
    FILE *f = fopen(AXYB_SOURCE_DIR "/tests/fuzz/corpus/fuzz_ndi_tx/regression_scan_wrap", "rb");
    assert_non_null(f);
    uint8_t d[4096];
    size_t n = fread(d, 1, sizeof d, f);
    fclose(f);
    assert_true(n > 1);
    size_t chunk = (size_t)(d[0] % 64) + 1;
    ndi_lexer *lx = ndi_lexer_create();
    ndi_frame fr;
    for (size_t off = 1; off < n;) {
        size_t k = n - off < chunk ? n - off : chunk;
        off += ndi_lexer_feed(lx, d + off, k);
        while (ndi_lexer_next(lx, &fr) == 1)
            assert_true(fr.len < n);
    }
    ndi_lexer_flush(lx);
    ndi_lexer_stats st;
    ndi_lexer_stats_get(lx, &st);
    assert_true(st.garbage <= n);
    assert_true(st.garbage > 0);
    ndi_lexer_destroy(lx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc_vectors),
        cmocka_unit_test(test_tx_valid),
        cmocka_unit_test(test_tx_missing_disabled_unoccupied),
        cmocka_unit_test(test_tx_malformed),
        cmocka_unit_test(test_bx_roundtrip),
        cmocka_unit_test(test_error_reply),
        cmocka_unit_test(test_stream_damage),
        cmocka_unit_test(test_truncated_then_valid_text),
        cmocka_unit_test(test_phsr),
        cmocka_unit_test(test_regression_scan_wrap),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
