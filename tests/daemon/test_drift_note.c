/* The drift watch's re-calibration note in calibration.json (drift.c): written with the
 * calibration (drift_json), read back at a start (drift_restore: the state is a re-calibration
 * after that drift again), and dropped from the file by a RESET (drift_reset), so that a restart
 * after a RESET does not bring it back; the calibration itself survives each step unchanged.
 * And drift.json, the drift raised but not re-calibrated yet: a start finds the drift again
 * (status "drift", the text, no calibration restored), the file goes once calibration.json
 * carries the note (drift_on_saved, or a start that finds both), a corrupt one is kept aside,
 * a RESET removes it. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <unistd.h>

#include <cmocka.h>
#include <jansson.h>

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

static int exists(const char *dir, const char *name)
{
    char path[256];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    return access(path, F_OK) == 0;
}

static void write_text(const char *dir, const char *name, const char *text)
{
    char msg[512];
    assert_int_equal(store_write_file(dir, name, text, strlen(text), 0, msg, sizeof msg), 0);
}

static void test_pending_drift(void **state)
{
    (void)state;
    axybd *d = calloc(1, sizeof *d);
    assert_non_null(d);
    d->pol = policy_create();
    assert_non_null(d->pol);
    char dir[] = "/tmp/axybd-drift-pending-XXXXXX";
    assert_non_null(mkdtemp(dir));
    snprintf(d->state_dir, sizeof d->state_dir, "%s", dir);

    /* No file: nothing pending. */
    assert_int_equal(drift_restore_pending(d), 0);
    assert_int_equal(d->drift.active, 0);

    /* As raise_drift leaves it (calibration.json archived, too few pairs after the drift), and
     * a stale calibration.json left in place: the start is in the drift again, and the old
     * calibration is not restored. */
    json_t *o = json_pack("{s:s}", "drift", TEXT);
    char *pending = json_dumps(o, JSON_INDENT(2));
    json_decref(o);
    write_text(dir, "drift.json", pending);
    axyb_result r = sample_result();
    char *cal = axyb_calibration_json(&r, NULL, 0);
    assert_non_null(cal);
    axyb_transform tool, base;
    axyb_error e;
    assert_int_equal(axyb_calibration_parse(cal, strlen(cal), &tool, &base, &e), AXYB_OK);
    free(cal);
    policy_restore(d->pol, &tool, &base);
    policy_result pr;
    policy_get_result(d->pol, &pr);
    assert_true(pr.calibrated);
    assert_int_equal(drift_restore_pending(d), 0);
    assert_int_equal(d->drift.active, 1);
    assert_int_equal(d->drift.recalibration, 0);
    assert_string_equal(d->drift.text, TEXT);
    assert_non_null(strstr(d->last_error, "raised before the restart"));
    policy_get_result(d->pol, &pr);
    assert_false(pr.calibrated);
    assert_true(exists(dir, "drift.json"));

    /* A save while the drift is pending keeps the file; the re-calibration's save removes it. */
    drift_on_saved(d);
    assert_true(exists(dir, "drift.json"));
    d->drift.active = 0; /* drift_on_solved */
    d->drift.recalibration = 1;
    drift_on_saved(d);
    assert_false(exists(dir, "drift.json"));

    /* A stop between calibration.json with the note and the removal: a start finds both, the
     * re-calibration stands and the file goes. */
    write_text(dir, "drift.json", pending);
    memset(&d->drift, 0, sizeof d->drift);
    snprintf(d->drift.text, sizeof d->drift.text, "%s", TEXT); /* drift_restore's */
    d->drift.recalibration = 1;
    assert_int_equal(drift_restore_pending(d), 0);
    assert_int_equal(d->drift.active, 0);
    assert_int_equal(d->drift.recalibration, 1);
    assert_false(exists(dir, "drift.json"));

    /* A later drift whose calibration.json could not be archived (it carries the earlier note):
     * the later drift stands. */
    write_text(dir, "drift.json", "{\"drift\": \"TOOL moved: 2 mm\"}");
    assert_int_equal(drift_restore_pending(d), 0);
    assert_int_equal(d->drift.active, 1);
    assert_string_equal(d->drift.text, "TOOL moved: 2 mm");

    /* A RESET removes it. */
    drift_reset(d);
    assert_false(exists(dir, "drift.json"));
    assert_int_equal(d->drift.active, 0);

    /* A corrupt one: kept aside, named with its line, the start goes on without a drift. */
    memset(&d->drift, 0, sizeof d->drift);
    write_text(dir, "drift.json", "{\n\"drift\": \n");
    assert_int_equal(drift_restore_pending(d), 0);
    assert_int_equal(d->drift.active, 0);
    assert_false(exists(dir, "drift.json"));
    assert_true(exists(dir, "drift.json.corrupt"));
    assert_non_null(strstr(d->last_error, "drift.json:"));
    assert_non_null(strstr(d->last_error, "kept as drift.json.corrupt"));
    write_text(dir, "drift.json", "{\"note\": 1}");
    assert_int_equal(drift_restore_pending(d), 0);
    assert_non_null(strstr(d->last_error, "no \"drift\" string"));
    assert_non_null(strstr(d->last_error, "kept as drift.json.corrupt.")); /* never over one */
    assert_false(exists(dir, "drift.json"));
    assert_true(exists(dir, "drift.json.corrupt"));

    free(pending);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
    policy_destroy(d->pol);
    free(d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_note_restored_and_reset),
                                       cmocka_unit_test(test_pending_drift)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
