/* axyb/streams.h: the tracker and joints CSVs (columns by name, visible, sigmas, comments, the
 * line of every sample and of every error) and the "time_offset" block of the calibration JSON
 * (added last, replacing one already there, refused for text that is not a JSON object). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>
#include <jansson.h>

#include "axyb/formats.h"
#include "axyb/streams.h"

static void tracker_csv(void **state)
{
    (void)state;
    const char *text = "# comment\n"
                       "\n"
                       "a_qw,a_qx,a_qy,a_qz,utime,a_tx,a_ty,a_tz,visible,sigma_rot_deg\n"
                       "1,0,0,0,1000,1.5,2,3,1,0.01\n"
                       "# a dropout\n"
                       "0,0,0,0,2000,0,0,0,0,0\n"
                       "0.70710678118654757,0,0,0.70710678118654757,3000,4,5,6,1,0\n";
    axyb_tracker_stream s;
    axyb_error err;
    assert_int_equal(axyb_tracker_csv_parse(text, strlen(text), 1e-6, &s, &err), AXYB_OK);
    assert_int_equal(s.count, 3);
    assert_int_equal(s.lines[0], 4);
    assert_int_equal(s.lines[1], 6);
    assert_int_equal(s.lines[2], 7);
    assert_true(s.samples[0].utime == 1000 && s.samples[2].utime == 3000);
    assert_true(s.samples[0].visible && !s.samples[1].visible && s.samples[2].visible);
    assert_true(fabs(s.samples[0].A.t[0] - 1.5) < 1e-15);
    assert_true(fabs(s.samples[0].sigma_rot - 0.01 * M_PI / 180) < 1e-15);
    /* 90 degrees about z: R = [0 -1 0; 1 0 0; 0 0 1]. */
    assert_true(fabs(s.samples[2].A.R[1] + 1.0) < 1e-12 && fabs(s.samples[2].A.R[3] - 1.0) < 1e-12);
    /* The stream check names the sample, which lines[] maps to the file. */
    assert_int_equal(axyb_stream_check_tracker(s.samples, s.count, 1e-6, &err), AXYB_OK);
    axyb_tracker_stream_free(&s);
}

static void expect_tracker_error(const char *text, int line, const char *needle)
{
    axyb_tracker_stream s;
    axyb_error err;
    assert_int_equal(axyb_tracker_csv_parse(text, strlen(text), 1e-6, &s, &err), AXYB_EPARSE);
    if (err.line != line || strstr(err.message, needle) == NULL)
        fail_msg("want line %d \"%s\", got line %d: %s", line, needle, err.line, err.message);
    assert_null(s.samples);
    assert_int_equal(s.count, 0);
}

static void tracker_csv_errors(void **state)
{
    (void)state;
    const char *h = "utime,a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz\n";
    char buf[512];
    expect_tracker_error("utime,a_tx,a_ty,a_tz,a_qw,a_qx,a_qy\n", 1, "column a_qz missing");
    expect_tracker_error("utime,a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz,q1\n", 1, "unknown column 'q1'");
    expect_tracker_error("utime,utime,a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz\n", 1, "given twice");
    snprintf(buf, sizeof buf, "%s1,0,0,0,1,0,0,0\n2.5,0,0,0,1,0,0,0\n", h);
    expect_tracker_error(buf, 3, "utime '2.5' is not an integer");
    snprintf(buf, sizeof buf, "%s1,0,0,0,1,0,0,0\n2,0,inf,0,1,0,0,0\n", h);
    expect_tracker_error(buf, 3, "a_ty is infinite");
    snprintf(buf, sizeof buf, "%s1,0,0,0,1,0,0\n", h);
    expect_tracker_error(buf, 2, "too few fields");
    snprintf(buf, sizeof buf, "%s1,0,0,0,2,0,0,0\n", h);
    expect_tracker_error(buf, 2, "A: ");
    expect_tracker_error("# nothing\n", 0, "no header");
    expect_tracker_error("utime,a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz,visible\n1,0,0,0,1,0,0,0,2\n", 2,
                         "visible must be 0 or 1");
}

static void joints_csv(void **state)
{
    (void)state;
    const char *text = "utime,q2,q1\n10,0.2,0.1\n20,0.4,0.3\n";
    axyb_joint_stream s;
    axyb_error err;
    assert_int_equal(axyb_joints_csv_parse(text, strlen(text), 2, &s, &err), AXYB_OK);
    assert_int_equal(s.count, 2);
    assert_true(s.samples[1].utime == 20 && s.samples[1].q[0] == 0.3 && s.samples[1].q[1] == 0.4);
    assert_int_equal(s.lines[1], 3);
    axyb_joint_stream_free(&s);
    assert_int_equal(axyb_joints_csv_parse(text, strlen(text), 3, &s, &err), AXYB_EPARSE);
    assert_int_equal(err.line, 1);
    assert_non_null(strstr(err.message, "column q3 missing"));
    const char *bad = "utime,q1\n10,nan\n";
    assert_int_equal(axyb_joints_csv_parse(bad, strlen(bad), 1, &s, &err), AXYB_EPARSE);
    assert_int_equal(err.line, 2);
    assert_non_null(strstr(err.message, "q1 is NaN"));
    const char *q0 = "utime,q0\n";
    assert_int_equal(axyb_joints_csv_parse(q0, strlen(q0), 1, &s, &err), AXYB_EPARSE);
    assert_non_null(strstr(err.message, "unknown column 'q0'"));
}

static void time_offset_block(void **state)
{
    (void)state;
    char *j = axyb_time_offset_json_append("{\"method\": \"ml\", \"pairs\": 3}", 23.25, 0.125);
    assert_non_null(j);
    json_error_t je;
    json_t *root = json_loads(j, 0, &je);
    assert_non_null(root);
    /* Last member, the two numbers exactly. */
    void *it = json_object_iter(root);
    const char *last = NULL;
    while (it != NULL) {
        last = json_object_iter_key(it);
        it = json_object_iter_next(root, it);
    }
    assert_string_equal(last, "time_offset");
    json_t *to = json_object_get(root, "time_offset");
    assert_true(json_real_value(json_object_get(to, "tracker_late_ms")) == 23.25);
    assert_true(json_real_value(json_object_get(to, "std_ms")) == 0.125);
    assert_string_equal(json_string_value(json_object_get(root, "method")), "ml");
    json_decref(root);
    /* Again: replaced, not duplicated. */
    char *k = axyb_time_offset_json_append(j, -4.0, 0.5);
    assert_non_null(k);
    root = json_loads(k, 0, &je);
    assert_true(json_real_value(json_object_get(json_object_get(root, "time_offset"),
                                                "tracker_late_ms")) == -4.0);
    assert_int_equal(json_object_size(root), 3);
    json_decref(root);
    free(j);
    free(k);
    assert_null(axyb_time_offset_json_append("[1, 2]", 1.0, 0.1));
    assert_null(axyb_time_offset_json_append("{\"a\": ", 1.0, 0.1));
    assert_null(axyb_time_offset_json_append("{}", NAN, 0.1));

    /* On a real calibration JSON (the shape axyb-solve and axybd write). */
    axyb_result r;
    memset(&r, 0, sizeof r);
    axyb_transform_identity(&r.X);
    axyb_transform_identity(&r.Y);
    r.method = AXYB_METHOD_ZHUANG;
    char *cal = axyb_calibration_json(&r, NULL, 0);
    assert_non_null(cal);
    char *with = axyb_time_offset_json_append(cal, 1.5, 0.25);
    assert_non_null(with);
    axyb_transform tool, base;
    axyb_error err;
    assert_int_equal(axyb_calibration_parse(with, strlen(with), &tool, &base, &err), AXYB_OK);
    assert_non_null(strstr(with, "\"time_offset\""));
    free(cal);
    free(with);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(tracker_csv),
        cmocka_unit_test(tracker_csv_errors),
        cmocka_unit_test(joints_csv),
        cmocka_unit_test(time_offset_block),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
