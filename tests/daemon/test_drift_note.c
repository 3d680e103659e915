/* The drift watch's re-calibration note in calibration.json (drift.c): written with the
 * calibration (drift_json), read back at a start (drift_restore: the state is a re-calibration
 * after that drift again), and dropped from the file by a RESET (drift_reset), so that a restart
 * after a RESET does not bring it back; the calibration itself survives each step unchanged. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "axyb/formats.h"
#include "axybd_internal.h"

static const char *TEXT = "BASE moved (the tracker or the robot base): 1 mm, 0.1 deg \"quoted\"";

static axyb_result sample_result(void)
{
    axyb_result r;
    memset(&r, 0, sizeof r);
    const double ez[3] = {0, 0, 1}, ex[3] = {1, 0, 0};
    axyb_rotation_from_axis_angle(ez, 0.3, r.X.R);
    axyb_rotation_from_axis_angle(ex, -0.2, r.Y.R);
    r.X.t[0] = 10;
    r.X.t[2] = -5;
    r.Y.t[1] = 700;
    r.method = AXYB_METHOD_ZHUANG;
    return r;
}

static void test_note_restored_and_reset(void **state)
{
    (void)state;
    axybd *d = calloc(1, sizeof *d);
    assert_non_null(d);
    char dir[] = "/tmp/axybd-drift-note-XXXXXX";
    assert_non_null(mkdtemp(dir));
    snprintf(d->state_dir, sizeof d->state_dir, "%s", dir);

    /* The calibration as a re-calibration saves it. */
    axyb_result r = sample_result();
    d->drift.recalibration = 1;
    snprintf(d->drift.text, sizeof d->drift.text, "%s", TEXT);
    char *json = drift_json(d, axyb_calibration_json(&r, NULL, 0));
    assert_non_null(json);
    char msg[512];
    assert_int_equal(
        store_write_file(dir, "calibration.json", json, strlen(json), 0, msg, sizeof msg), 0);
    free(json);

    /* A new start: nothing in memory, the note comes from the file. */
    memset(&d->drift, 0, sizeof d->drift);
    size_t len;
    char *text = store_read_file(dir, "calibration.json", &len, msg, sizeof msg);
    assert_non_null(text);
    drift_restore(d, text, len);
    free(text);
    assert_int_equal(d->drift.recalibration, 1);
    assert_string_equal(d->drift.text, TEXT);
    assert_int_equal(d->drift.active, 0);

    /* A file without the note restores nothing. */
    char *plain = axyb_calibration_json(&r, NULL, 0);
    memset(&d->drift, 0, sizeof d->drift);
    drift_restore(d, plain, strlen(plain));
    assert_int_equal(d->drift.recalibration, 0);
    assert_string_equal(d->drift.text, "");

    /* RESET: the note leaves the file, the calibration stays. */
    d->drift.recalibration = 1;
    drift_reset(d);
    assert_int_equal(d->drift.recalibration, 0);
    text = store_read_file(dir, "calibration.json", &len, msg, sizeof msg);
    assert_non_null(text);
    assert_null(strstr(text, "recalibration"));
    assert_null(strstr(text, "\"drift\""));
    axyb_transform tool, base, tool0, base0;
    axyb_error e;
    assert_int_equal(axyb_calibration_parse(text, len, &tool, &base, &e), AXYB_OK);
    assert_int_equal(axyb_calibration_parse(plain, strlen(plain), &tool0, &base0, &e), AXYB_OK);
    assert_memory_equal(&tool, &tool0, sizeof tool);
    assert_memory_equal(&base, &base0, sizeof base);
    memset(&d->drift, 0, sizeof d->drift);
    drift_restore(d, text, len);
    assert_int_equal(d->drift.recalibration, 0);
    free(text);
    free(plain);

    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
    free(d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_note_restored_and_reset)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
