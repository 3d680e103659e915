/* The calibrated model file beside calibration.json (issue 14): with [solve] kinematics, a
 * kinematic solve writes model.ini, and calibration.json carries its geometry; a later solve that
 * is BASE/TOOL only (here: the daemon restarted with kinematics off) sets model.ini aside as
 * model.ini.stale, unchanged, so that the state directory never holds a model that
 * calibration.json's BASE and TOOL are not of (they would predict the tool off by the robot's
 * geometry error). Real axybd, real LCM on loopback. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "harness.h"

#define PORT 7841

static char *slurp(const char *dir, const char *name)
{
    char path[256];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    static char buf[1 << 20];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    char *s = malloc(n + 1);
    assert_non_null(s);
    memcpy(s, buf, n + 1);
    return s;
}

static int exists(const char *dir, const char *name)
{
    char path[256];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    struct stat st;
    return stat(path, &st) == 0;
}

/* Pumps until a calibration of at least `pairs` pairs has come since h->calibrations was 0. */
static void wait_calibration(harness *h, int pairs, int timeout_ms)
{
    for (int t = 0; t < timeout_ms; t += 50) {
        if (h->calibrations > 0 && h->calibration->num_pairs >= pairs)
            return;
        h_pump(h, 50);
    }
    fail_msg("no calibration of %d pairs within %d ms", pairs, timeout_ms);
}

static void test_model_set_aside(void **state)
{
    (void)state;
    harness h;
    h_init(&h, PORT, "[solve]\nkinematics = true\nkinematics_min_pairs = 10\n");
    h_spawn(&h, NULL);
    assert_int_equal(h_wait_status(&h, 5000), 0);
    for (int k = 0; k < 11; k++)
        h_station(&h, k, 0.6, 0.3, 200);
    wait_calibration(&h, 11, 30000);
    assert_true(h.calibration->num_kinematic > 0);
    assert_int_equal(WIFEXITED(h_stop(&h, SIGTERM)), 1);
    char *model = slurp(h.state, "model.ini");
    assert_non_null(model);
    char *cal = slurp(h.state, "calibration.json");
    assert_non_null(cal);
    assert_non_null(strstr(cal, "\"kinematics\""));
    free(cal);
    assert_false(exists(h.state, "model.ini.stale"));

    /* The same cell, kinematics off: the next calibration is BASE/TOOL of the nominal model. */
    char *conf = slurp(h.dir, "axybd.conf");
    assert_non_null(conf);
    char *on = strstr(conf, "kinematics = true");
    assert_non_null(on);
    memcpy(on, "kinematics = off ", 17);
    FILE *f = fopen(h.conf, "w");
    assert_non_null(f);
    fputs(conf, f);
    assert_int_equal(fclose(f), 0);
    free(conf);
    h.calibrations = 0;
    h_spawn(&h, NULL);
    assert_int_equal(h_wait_status(&h, 5000), 0);
    h_station(&h, 11, 0.6, 0.3, 200);
    wait_calibration(&h, 12, 30000);
    assert_int_equal(h.calibration->num_kinematic, 0);
    h_pump(&h, 300); /* the files follow the publication */
    assert_int_equal(WIFEXITED(h_stop(&h, SIGTERM)), 1);
    cal = slurp(h.state, "calibration.json");
    assert_non_null(cal);
    assert_null(strstr(cal, "\"kinematics\""));
    free(cal);
    assert_false(exists(h.state, "model.ini"));
    char *stale = slurp(h.state, "model.ini.stale");
    assert_non_null(stale);
    assert_string_equal(stale, model);
    free(stale);
    free(model);
    char *log = slurp(h.dir, "axybd.log");
    assert_non_null(log);
    assert_non_null(strstr(log, "model.ini set aside as model.ini.stale"));
    free(log);
    h_cleanup(&h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_model_set_aside)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
