/* candump log lines: parser (valid, malformed with columns and line numbers, RTR, extended,
 * error frames) and writer round trip. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <linux/can/error.h>

#include "candump.h"

static int parse(const char *line, candump_record *r, char *err, size_t len)
{
    return candump_parse_line(line, strlen(line), r, err, len);
}

static void test_valid_lines(void **state)
{
    (void)state;
    candump_record r;
    char err[160] = "";
    assert_int_equal(parse("(1700000000.123456) can0 181#0102030405060708\n", &r, err, sizeof err),
                     CANDUMP_FRAME);
    assert_true(r.utime == 1700000000123456LL);
    assert_string_equal(r.ifname, "can0");
    assert_int_equal(r.frame.can_id, 0x181);
    assert_int_equal(r.frame.len, 8);
    for (int k = 0; k < 8; k++)
        assert_int_equal(r.frame.data[k], k + 1);

    /* extended id, lower-case hex, '.' separators, CRLF, right-aligned interface name */
    assert_int_equal(parse("(0000000001.5)   vcan10 1ABCDEF0#de.ad.be.ef\r\n", &r, err, sizeof err),
                     CANDUMP_FRAME);
    assert_true(r.utime == 1500000);
    assert_string_equal(r.ifname, "vcan10");
    assert_int_equal(r.frame.can_id, 0x1ABCDEF0u | CAN_EFF_FLAG);
    assert_int_equal(r.frame.len, 4);
    assert_int_equal(r.frame.data[3], 0xEF);

    /* 8-digit id below 0x800 is still extended */
    assert_int_equal(parse("(1.000000) can0 00000181#01", &r, err, sizeof err), CANDUMP_FRAME);
    assert_int_equal(r.frame.can_id, 0x181u | CAN_EFF_FLAG);

    /* empty data, RTR, RTR with DLC */
    assert_int_equal(parse("(1.000000) can0 080#", &r, err, sizeof err), CANDUMP_FRAME);
    assert_int_equal(r.frame.can_id, 0x080);
    assert_int_equal(r.frame.len, 0);
    assert_int_equal(parse("(1.000000) can0 181#R", &r, err, sizeof err), CANDUMP_FRAME);
    assert_int_equal(r.frame.can_id, 0x181u | CAN_RTR_FLAG);
    assert_int_equal(r.frame.len, 0);
    assert_int_equal(parse("(1.000000) can0 12345678#r4", &r, err, sizeof err), CANDUMP_FRAME);
    assert_int_equal(r.frame.can_id, 0x12345678u | CAN_EFF_FLAG | CAN_RTR_FLAG);
    assert_int_equal(r.frame.len, 4);

    /* error frame: the flag lives in the 8-digit id; classes in the low bits */
    assert_int_equal(parse("(1.000000) can0 20000044#0004000000000000", &r, err, sizeof err),
                     CANDUMP_FRAME);
    assert_int_equal(r.frame.can_id, CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_CRTL);
    assert_false(r.frame.can_id & CAN_EFF_FLAG);
    assert_int_equal(r.frame.data[1], CAN_ERR_CRTL_RX_WARNING);

    /* 9 fractional digits: nanoseconds truncated to microseconds */
    assert_int_equal(parse("(12.123456789) can0 181#", &r, err, sizeof err), CANDUMP_FRAME);
    assert_true(r.utime == 12123456);
}

static void test_skipped_lines(void **state)
{
    (void)state;
    candump_record r;
    char err[160];
    assert_int_equal(parse("", &r, err, sizeof err), CANDUMP_SKIP);
    assert_int_equal(parse("\n", &r, err, sizeof err), CANDUMP_SKIP);
    assert_int_equal(parse("# a comment (1.0) can0 181#00", &r, err, sizeof err), CANDUMP_SKIP);
    assert_int_equal(parse("  can0  181   [4]  01 02 03 04", &r, err, sizeof err), CANDUMP_SKIP);
}

struct bad {
    const char *line;
    const char *msg;
};

static void test_malformed_lines(void **state)
{
    (void)state;
    static const struct bad cases[] = {
        {"(", "column 2: expected timestamp seconds"},
        {"(1700000000) can0 181#00", "column 12: expected '.'"},
        {"(17.) can0 181#00", "column 5: expected digits after '.'"},
        {"(17.5 can0 181#00", "column 6: expected ')'"},
        {"(17.5)can0 181#00", "column 7: expected a blank"},
        {"(17.5) can0", "expected a frame after the interface name"},
        {"(17.5) can0 ", "expected a frame after the interface name"},
        {"(17.5) averyveryverylongname0 181#00", "interface name longer than 15"},
        {"(17.5) can0 18#00", "3 (standard) or 8 (extended) hex digits, not 2"},
        {"(17.5) can0 1811#00", "not 4"},
        {"(17.5) can0 800#00", "standard id 0x800 exceeds 11 bits"},
        {"(17.5) can0 5FFFFFFF#00", "extended id 0x5FFFFFFF exceeds 29 bits"},
        {"(17.5) can0 123456789#00", "longer than 8 hex digits"},
        {"(17.5) can0 181 00", "column 16: expected '#'"},
        {"(17.5) can0 #00", "expected a hex CAN id"},
        {"(17.5) can0 181#0", "column 17: data byte needs two hex digits"},
        {"(17.5) can0 181#0G", "data byte needs two hex digits"},
        {"(17.5) can0 181#zz", "column 17: 'z' is not a hex digit"},
        {"(17.5) can0 181#000102030405060708", "more than 8 data bytes"},
        {"(17.5) can0 181##100", "CAN FD frames (##) are not supported"},
        {"(17.5) can0 181#R9", "optional DLC digit 0..8"},
        {"(17.5) can0 181#R12", "optional DLC digit 0..8"},
        {"(17.5) can0 20000004#R", "error frame cannot be an RTR"},
        {"(17.5) can0 A0000004#00", "EFF/RTR bits set"},
        {"(1234567890123.0) can0 181#00", "more than 12 digits"},
        {"(1.1234567890) can0 181#00", "more than 9 digits"},
        {"(17.5) can0 181#00 trailing", "column 19: unexpected text after the frame"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        candump_record r;
        char err[160] = "";
        int rc = parse(cases[k].line, &r, err, sizeof err);
        if (rc != CANDUMP_ERROR || strstr(err, cases[k].msg) == NULL)
            print_error("line '%s': rc %d, err '%s', expected '%s'\n", cases[k].line, rc, err,
                        cases[k].msg);
        assert_int_equal(rc, CANDUMP_ERROR);
        assert_non_null(strstr(err, cases[k].msg));
    }
    /* regression (fuzz_candump): NUL bytes inside the interface name used to be accepted, so
     * the writer printed a shorter name than was parsed */
    static const char nul_name[] = "(17000.123456) can\0\0\0\0\0000 181#0102030405060708\n";
    {
        candump_record r;
        char err[160] = "";
        assert_int_equal(candump_parse_line(nul_name, sizeof nul_name - 1, &r, err, sizeof err),
                         CANDUMP_ERROR);
        assert_string_equal(err, "column 19: control character 0x00 in the interface name");
    }
    /* not NUL-terminated input: the parser reads only len bytes */
    char buf[32];
    memcpy(buf, "(1.000000) can0 181#0102", 24);
    memset(buf + 24, 'F', sizeof buf - 24);
    candump_record r;
    char err[160];
    assert_int_equal(candump_parse_line(buf, 24, &r, err, sizeof err), CANDUMP_FRAME);
    assert_int_equal(r.frame.len, 2);
}

static void test_writer_round_trip(void **state)
{
    (void)state;
    static const char *const lines[] = {
        "(1700000000.123456) can0 181#0102030405060708\n",
        "(0000000001.000001) vcan0 080#\n",
        "(0000000002.500000) can1 1ABCDEF0#DEADBEEF\n",
        "(0000000003.000000) can0 181#R\n",
        "(0000000003.000000) can0 00000181#R4\n",
        "(0000000004.000000) can0 20000040#0000000000000000\n",
        "(0000000005.000000) can0 7FF#FF\n",
    };
    for (size_t k = 0; k < sizeof lines / sizeof lines[0]; k++) {
        candump_record r, r2;
        char err[160], out[128];
        assert_int_equal(parse(lines[k], &r, err, sizeof err), CANDUMP_FRAME);
        int n = candump_format_line(&r, out, sizeof out);
        assert_int_equal(n, (int)strlen(lines[k]));
        assert_string_equal(out, lines[k]);
        assert_int_equal(parse(out, &r2, err, sizeof err), CANDUMP_FRAME);
        assert_memory_equal(&r, &r2, sizeof r);
    }
    /* every kind of frame the writer can be given comes back identical */
    for (uint32_t id = 0; id < 0x800; id += 0x55) {
        candump_record r, r2;
        memset(&r, 0, sizeof r);
        r.utime = 1700000000000000LL + id;
        strcpy(r.ifname, "can0");
        r.frame.can_id = id;
        r.frame.len = (uint8_t)(id % 9);
        for (int b = 0; b < r.frame.len; b++)
            r.frame.data[b] = (uint8_t)(id * 7 + b);
        char out[128], err[160];
        assert_true(candump_format_line(&r, out, sizeof out) > 0);
        assert_int_equal(parse(out, &r2, err, sizeof err), CANDUMP_FRAME);
        assert_memory_equal(&r, &r2, sizeof r);
    }
    candump_record r;
    memset(&r, 0, sizeof r);
    char small[10];
    assert_int_equal(candump_format_line(&r, small, sizeof small), -1);
    r.utime = -1;
    char out[64];
    assert_int_equal(candump_format_line(&r, out, sizeof out), -1);
}

static void test_reader_line_numbers(void **state)
{
    (void)state;
    char path[] = "/tmp/axyb-candump-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *fp = fdopen(fd, "w");
    fputs("# recorded by candump -L\n"
          "(1.000000) can0 080#\n"
          "(1.000100) can0 181#01000000\n"
          "(1.000200) can0 181#0100000\n" /* line 4: odd digit count */
          "\n"
          "(1.000300) can0 182#02000000\n",
          fp);
    fclose(fp);
    candump_reader *rd;
    char err[256];
    assert_int_equal(candump_reader_open(path, &rd, err, sizeof err), 0);
    candump_record r;
    assert_int_equal(candump_reader_next(rd, &r, err, sizeof err), 1);
    assert_int_equal(r.frame.can_id, 0x080);
    assert_int_equal(candump_reader_line(rd), 2);
    assert_int_equal(candump_reader_next(rd, &r, err, sizeof err), 1);
    assert_int_equal(candump_reader_next(rd, &r, err, sizeof err), -1);
    char want[300];
    snprintf(want, sizeof want, "%s:4: column 27: data byte needs two hex digits", path);
    assert_string_equal(err, want);
    assert_false(candump_reader_failed(rd));
    /* the reader goes on after a bad line: nothing after it is lost */
    assert_int_equal(candump_reader_next(rd, &r, err, sizeof err), 1);
    assert_int_equal(r.frame.can_id, 0x182);
    assert_int_equal(candump_reader_line(rd), 6);
    assert_int_equal(candump_reader_next(rd, &r, err, sizeof err), 0);
    candump_reader_close(rd);
    unlink(path);

    assert_int_equal(candump_reader_open("/nonexistent/log.txt", &rd, err, sizeof err), -1);
    assert_non_null(strstr(err, "/nonexistent/log.txt: No such file"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_valid_lines),         cmocka_unit_test(test_skipped_lines),
        cmocka_unit_test(test_malformed_lines),     cmocka_unit_test(test_writer_round_trip),
        cmocka_unit_test(test_reader_line_numbers),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
