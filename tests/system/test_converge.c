/* System test: axybd and axyb-sim-cell as separate processes over real LCM (udpm on loopback,
 * ttl=0, a port of this test's own). The calibration axybd publishes must converge to the
 * simulated cell's truth, and calibration.json in its state directory must say the same.
 *
 * One source, one scenario per executable (SYS_SCENARIO, set by CMake), so CTest runs them in
 * parallel on distinct ports. */
#include <math.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "axyb/formats.h"
#include "simcell.h"
#include "syshelp.h"

typedef struct scenario {
    const char *name;
    int port;
    const char *seed;
    int stations;
    const char *sim_args[8]; /* extra axyb-sim-cell options */
    int expected_pairs;      /* stations minus those that must not give a pair */
    int expect_rejection;    /* status must count a rejected station */
    int custom_truth;        /* the cell runs on a --truth file this test writes */
    int record;              /* lcm-logger records the session for the decode tests */
} scenario;

/* Tolerances: a small multiple of Table II noise level 1 (U[-0.1, 0.1] mm, U[-0.01, 0.01] deg per
 * sample). Each pair averages hundreds of samples, so a working daemon is far inside them. */
#define TOL_POS     0.1
#define TOL_ROT_DEG 0.01

static const scenario scenarios[] = {
    {"clean", 7711, "11", 8, {"--joint-noise", "0.001"}, 8, 0, 0, 0},
    /* Many single-sample dropouts, and one station where the target is hidden throughout. */
    {"dropouts", 7712, "12", 8, {"--dropout", "0.2", "--hidden-station", "3"}, 7, 1, 0, 0},
    /* The robot creeps through station 2: it must not become a pair. */
    {"moving", 7713, "13", 8, {"--moving-station", "2", "--creep", "0.5"}, 7, 0, 0, 0},
    /* A truth given as a calibration.json-shaped file, far from the default. */
    {"truth", 7714, "14", 8, {0}, 8, 0, 1, 0},
    /* A short clean session recorded with lcm-logger (lcm_decode_python, lcm_decode_java). */
    {"record", 7715, "15", 6, {0}, 6, 0, 0, 1},
};

static const scenario *S = &scenarios[SYS_SCENARIO];

static void custom_truth(axyb_transform *tool, axyb_transform *base)
{
    const double ab[3] = {0.3, -0.5, 0.8}, at[3] = {0.9, 0.2, -0.4};
    double nb = 0, nt = 0, ub[3], ut[3];
    for (int i = 0; i < 3; i++) {
        nb += ab[i] * ab[i];
        nt += at[i] * at[i];
    }
    for (int i = 0; i < 3; i++) {
        ub[i] = ab[i] / sqrt(nb);
        ut[i] = at[i] / sqrt(nt);
    }
    axyb_rotation_from_axis_angle(ub, 2.1, base->R);
    base->t[0] = -850.0;
    base->t[1] = 420.0;
    base->t[2] = 310.0;
    axyb_rotation_from_axis_angle(ut, 0.6, tool->R);
    tool->t[0] = 20.0;
    tool->t[1] = -15.0;
    tool->t[2] = 140.0;
}

/* Writes the truth the way axybd writes calibration.json, through the formats library. */
static void write_truth(const char *path, const axyb_transform *tool, const axyb_transform *base)
{
    axyb_result r;
    memset(&r, 0, sizeof r);
    r.method = AXYB_METHOD_ZHUANG;
    r.initial = AXYB_METHOD_ZHUANG;
    axyb_transform_inverse(tool, &r.X); /* X = TOOL^-1 */
    r.Y = *base;
    r.diag.pairs = 3;
    char *json = axyb_calibration_json(&r, NULL, 0);
    assert_non_null(json);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(json, f);
    fclose(f);
    free(json);
}

static char *read_text(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *t = malloc((size_t)n + 1);
    *len = fread(t, 1, (size_t)n, f);
    t[*len] = '\0';
    fclose(f);
    return t;
}

static void test_converges(void **state)
{
    (void)state;
    char dir[600], url[128], cfg[700], logd[700], logs[700], truth_path[700];
    sys_tmpdir(S->name, dir, sizeof dir);
    sys_url(S->port, url, sizeof url);
    snprintf(cfg, sizeof cfg, "%s/axybd.conf", dir);
    snprintf(logd, sizeof logd, "%s/axybd.log", dir);
    snprintf(logs, sizeof logs, "%s/sim.log", dir);
    snprintf(truth_path, sizeof truth_path, "%s/truth.json", dir);
    /* Dwell 1.5 s, settle 0.6 s: a pair is taken well inside every dwell. */
    sys_write_config(cfg, url, dir,
                     "[station]\nsettle_time = 0.6\n\n[solve]\nmethod = auto\nmin_pairs = 3\n");

    simcell_config truth;
    simcell_config_default(&truth);
    if (S->custom_truth) {
        custom_truth(&truth.tool_in_flange, &truth.base_in_world);
        write_truth(truth_path, &truth.tool_in_flange, &truth.base_in_world);
    }

    sys_listener l;
    assert_int_equal(sys_listen(&l, url), 0);

    char *daemon_argv[] = {AXYB_BINARY_DIR "/daemon/axybd", "--config", cfg, NULL};
    pid_t logger = 0;
    if (S->record) {
        char *logger_argv[] = {"/usr/bin/lcm-logger",
                               "--quiet",
                               "--force",
                               "-c",
                               "AXYB_.*",
                               "--lcm-url",
                               url,
                               AXYB_BINARY_DIR "/tests/system/daemon-session.lcm",
                               NULL};
        logger = sys_spawn(logger_argv, logs, NULL);
        assert_true(logger > 0);
    }
    pid_t daemon = sys_spawn(daemon_argv, logd, NULL);
    assert_true(daemon > 0);
    sys_pump(&l, 1.0, 0); /* let it subscribe before the cell starts */

    char stations[16];
    snprintf(stations, sizeof stations, "%d", S->stations);
    char *sim_argv[32] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                          "--seed",
                          (char *)S->seed,
                          "--stations",
                          stations,
                          "--dwell",
                          "1.5",
                          "--move",
                          "1.0",
                          "--lcm-url",
                          url,
                          "--once"};
    int n = 12;
    if (S->custom_truth) {
        sim_argv[n++] = "--truth";
        sim_argv[n++] = truth_path;
    }
    for (int i = 0; S->sim_args[i]; i++)
        sim_argv[n++] = (char *)S->sim_args[i];
    sim_argv[n] = NULL;
    pid_t sim = sys_spawn(sim_argv, logs, NULL);
    assert_true(sim > 0);

    /* The plan takes stations * 1.5 + (stations - 1) * 1.0 s; allow for a loaded machine. */
    double plan = S->stations * 1.5 + (S->stations - 1) * 1.0;
    sys_pump(&l, plan + 10.0, S->expected_pairs);
    int sim_rc = sys_wait(sim, 10.0);
    sys_pump(&l, 1.5, 0); /* a last status message */
    sys_unlisten(&l);
    int daemon_rc = sys_stop(daemon, 10.0);
    if (logger > 0) {
        kill(logger, SIGINT); /* lcm-logger flushes and closes the log on SIGINT */
        assert_int_equal(sys_wait(logger, 5.0), 0);
    }

    double tp, tr, bp, br;
    sys_errors(&l.cal.tool, &truth.tool_in_flange, &tp, &tr);
    sys_errors(&l.cal.base, &truth.base_in_world, &bp, &br);
    printf("[%s] %d calibrations, last: %d pairs, status %d, method %s; TOOL %.4f mm %.5f deg, "
           "BASE %.4f mm %.5f deg; rms %.4f mm; status: %s, %d pairs, %d rejected (%s); "
           "sim rc %d, axybd rc %d\n",
           S->name, l.cal.received, l.cal.num_pairs, l.cal.status, l.cal.method, tp, tr, bp, br,
           l.cal.rms_position, l.status.state, l.status.pairs, l.status.stations_rejected,
           l.status.last_rejection, sim_rc, daemon_rc);
    int ok = l.cal.received > 0 && l.cal.status == 0 && l.cal.num_pairs == S->expected_pairs &&
             tp <= TOL_POS && bp <= TOL_POS && tr <= TOL_ROT_DEG && br <= TOL_ROT_DEG &&
             sim_rc == 0 && daemon_rc == 0;
    if (!ok) {
        sys_dump(logd);
        sys_dump(logs);
    }
    assert_int_equal(sim_rc, 0);
    assert_true(l.cal.received > 0);
    assert_int_equal(l.cal.status, 0);
    assert_int_equal(l.cal.num_pairs, S->expected_pairs);
    assert_true(tp <= TOL_POS);
    assert_true(bp <= TOL_POS);
    assert_true(tr <= TOL_ROT_DEG);
    assert_true(br <= TOL_ROT_DEG);
    assert_true(l.status.received > 0);
    assert_int_equal(l.status.pairs, S->expected_pairs);
    if (S->expect_rejection)
        assert_true(l.status.stations_rejected >= 1);
    assert_int_equal(daemon_rc, 0); /* SIGTERM exits cleanly */

    /* calibration.json agrees with what was published. */
    char json_path[700];
    snprintf(json_path, sizeof json_path, "%s/calibration.json", dir);
    size_t len = 0;
    char *text = read_text(json_path, &len);
    assert_non_null(text);
    axyb_transform ftool, fbase;
    axyb_error err;
    axyb_status st = axyb_calibration_parse(text, len, &ftool, &fbase, &err);
    free(text);
    if (st != AXYB_OK)
        printf("calibration.json: %s\n", err.message);
    assert_int_equal(st, AXYB_OK);
    double d[4];
    sys_errors(&ftool, &l.cal.tool, &d[0], &d[1]);
    sys_errors(&fbase, &l.cal.base, &d[2], &d[3]);
    /* The file may round: 1e-4 mm and 1e-5 deg still catch any real disagreement. */
    assert_true(d[0] < 1e-4 && d[2] < 1e-4 && d[1] < 1e-5 && d[3] < 1e-5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_converges)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
