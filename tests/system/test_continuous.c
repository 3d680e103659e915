/* System test of [station] mode (issue 13): axybd and axyb-sim-cell as separate processes over
 * real LCM (udpm on loopback, ttl=0), the calibration message decoded with the generated C types.
 *
 * CONT_SCENARIO 0 (continuous): the cell moves continuously for 25 s and its tracker's stamps
 * are 23 ms late with U[-1, 1] ms jitter; axybd in mode continuous must publish BASE and TOOL at
 * the simulator's truth and the offset at 23 ms within a few of its standard deviations, in the
 * calibration message, in status and in calibration.json ("time_offset").
 * CONT_SCENARIO 1 (stations): the same late tracker, stop-and-go stations and mode = stations
 * said explicitly: the station path is what it was (every station a pair, the truth within the
 * station tests' tolerances: averages at rest do not see the offset), and no time offset is
 * published.
 * CONT_SCENARIO 2 (both): the late tracker, stations, mode = both: the station path gives its
 * pairs (status counts every station) and the continuous solve, from the motion between the
 * stations, is what is published in the end, with the offset. */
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
#include "axyb_calibration_t.h"
#include "axyb_daemon_status_t.h"
#include "simcell.h"
#include "syshelp.h"

#define OFFSET_MS 23.0

typedef struct seen {
    int calibrations, statuses;
    axyb_calibration_t cal; /* the last one's scalars (arrays not kept) */
    axyb_transform tool, base;
    int status_has_offset;
    double status_late_ms, status_late_std_ms;
    char status_state[32];
    int status_pairs;
} seen;

static void pose_to(const axyb_pose_t *p, axyb_transform *out)
{
    axyb_quat q = {p->orientation[0], p->orientation[1], p->orientation[2], p->orientation[3]};
    axyb_quat_to_matrix(&q, out->R);
    memcpy(out->t, p->position, sizeof out->t);
}

static void on_cal(const lcm_recv_buf_t *rb, const char *ch, const axyb_calibration_t *m,
                   void *user)
{
    (void)rb;
    (void)ch;
    seen *s = user;
    s->calibrations++;
    s->cal = *m;
    s->cal.method = s->cal.diagnostics = s->cal.drift = NULL;
    s->cal.residual_position = s->cal.residual_rotation = NULL;
    s->cal.outlier = NULL;
    s->cal.kinematic_joint = NULL;
    s->cal.kinematic_nominal = s->cal.kinematic_estimate = s->cal.kinematic_std = NULL;
    s->cal.kinematic_identified = NULL;
    pose_to(&m->tool_in_flange, &s->tool);
    pose_to(&m->base_in_world, &s->base);
}

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const axyb_daemon_status_t *m,
                      void *user)
{
    (void)rb;
    (void)ch;
    seen *s = user;
    s->statuses++;
    s->status_has_offset = m->has_time_offset;
    s->status_late_ms = m->tracker_late_ms;
    s->status_late_std_ms = m->tracker_late_std_ms;
    s->status_pairs = m->pairs;
    snprintf(s->status_state, sizeof s->status_state, "%s", m->state);
}

static void pump(lcm_t *lcm, double seconds)
{
    for (double t = 0; t < seconds; t += 0.1)
        lcm_handle_timeout(lcm, 100);
}

/* The file into buf (a failed assertion after it then leaks nothing); buf, or NULL. */
static char *read_text(const char *path, char *buf, size_t cap)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    size_t n = fread(buf, 1, cap - 1, f);
    buf[n] = '\0';
    fclose(f);
    return buf;
}

/* SIGTERM, listening until axybd has exited: whatever it publishes before it exits is seen (a
 * solve that ends at the stop is published and written to calibration.json in one step). */
static int stop_listening(lcm_t *lcm, pid_t pid, double timeout_s)
{
    kill(pid, SIGTERM);
    for (double t = 0; t < timeout_s; t += 0.05) {
        lcm_handle_timeout(lcm, 50);
        int rc = sys_wait(pid, 0);
        if (rc != -2)
            return rc;
    }
    sys_stop(pid, 1.0); /* then SIGKILL */
    return -1;          /* not stopped in time */
}

static void run(int mode)
{
    static const char *const names[] = {"continuous", "stations", "both"};
    static const char *const configs[] = {
        "[station]\nmode = continuous\n\n[continuous]\nwindow_s = 60\nsolve_interval_s = 5\n",
        "[station]\nmode = stations\nsettle_time = 0.6\n",
        "[station]\nmode = both\nsettle_time = 0.6\n\n[continuous]\nwindow_s = 60\n"
        "solve_interval_s = 5\n"};
    const char *name = names[mode];
    int continuous = mode != 1; /* a continuous solve is expected */
    int stations = mode == 2 ? 8 : 6;
    char dir[600], url[128], cfg[700], logd[700], logs[700];
    sys_tmpdir(name, dir, sizeof dir);
    sys_url(7721 + mode, url, sizeof url);
    snprintf(cfg, sizeof cfg, "%s/axybd.conf", dir);
    snprintf(logd, sizeof logd, "%s/axybd.log", dir);
    snprintf(logs, sizeof logs, "%s/sim.log", dir);
    sys_write_config(cfg, url, dir, configs[mode]);
    lcm_t *lcm = lcm_create(url);
    assert_non_null(lcm);
    seen s;
    memset(&s, 0, sizeof s);
    axyb_calibration_t_subscription_t *sc =
        axyb_calibration_t_subscribe(lcm, "AXYB_CALIBRATION", on_cal, &s);
    axyb_daemon_status_t_subscription_t *ss =
        axyb_daemon_status_t_subscribe(lcm, "AXYB_STATUS", on_status, &s);

    char *daemon_argv[] = {AXYB_BINARY_DIR "/daemon/axybd", "--config", cfg, NULL};
    pid_t daemon = sys_spawn(daemon_argv, logd, NULL);
    assert_true(daemon > 0);
    pump(lcm, 1.0);
    char *sim_cont[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                        "--seed",
                        "21",
                        "--motion",
                        "continuous",
                        "--seconds",
                        "25",
                        "--time-offset-ms",
                        "23",
                        "--jitter-ms",
                        "1",
                        "--lcm-url",
                        url,
                        NULL};
    char *sim_st[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                      "--seed",
                      mode == 2 ? "23" : "22",
                      "--stations",
                      mode == 2 ? "8" : "6",
                      "--dwell",
                      "1.5",
                      "--move",
                      "1.0",
                      "--time-offset-ms",
                      "23",
                      "--jitter-ms",
                      "1",
                      "--once",
                      "--lcm-url",
                      url,
                      NULL};
    pid_t sim = sys_spawn(mode == 0 ? sim_cont : sim_st, logs, NULL);
    assert_true(sim > 0);
    double plan = mode == 0 ? 25.0 : stations * 1.5 + (stations - 1) * 1.0;
    pump(lcm, plan);
    int sim_rc = sys_wait(sim, 10.0);
    /* The last solve: up to solve_interval_s after the motion ended, and its own time. */
    int before = s.calibrations;
    for (int i = 0; i < 150 && continuous && s.calibrations == before; i++)
        pump(lcm, 0.1);
    pump(lcm, 1.5); /* a status after it */
    int daemon_rc = stop_listening(lcm, daemon, 10.0);
    axyb_calibration_t_unsubscribe(lcm, sc);
    axyb_daemon_status_t_unsubscribe(lcm, ss);
    lcm_destroy(lcm);

    simcell_config truth;
    simcell_config_default(&truth);
    double tp, tr, bp, br;
    sys_errors(&s.tool, &truth.tool_in_flange, &tp, &tr);
    sys_errors(&s.base, &truth.base_in_world, &bp, &br);
    const axyb_calibration_t *c = &s.cal;
    printf("[%s] %d calibrations, last: status %d, %d pairs (%d continuous), tracker late "
           "%.4f ms (std %.4f; has %d); TOOL %.4f mm %.5f deg, BASE %.4f mm %.5f deg (std TOOL "
           "%.4f mm, BASE %.4f mm); status %s, late %.4f ms (has %d); sim rc %d, axybd rc %d\n",
           name, s.calibrations, c->status, c->num_pairs, c->continuous_pairs, c->tracker_late_ms,
           c->tracker_late_std_ms, c->has_time_offset, tp, tr, bp, br, c->tool_std_translation[0],
           c->base_std_translation[0], s.status_state, s.status_late_ms, s.status_has_offset,
           sim_rc, daemon_rc);
    int ok = s.calibrations > 0 && c->status == 0 && tp < 0.1 && bp < 0.1 && tr < 0.01 &&
             br < 0.01 && sim_rc == 0 && daemon_rc == 0;
    if (!ok || (continuous && fabs(c->tracker_late_ms - OFFSET_MS) > 0.5)) {
        sys_dump(logd);
        sys_dump(logs);
    }
    assert_int_equal(sim_rc, 0);
    assert_int_equal(daemon_rc, 0);
    assert_true(s.calibrations > 0);
    assert_int_equal(c->status, AXYB_CALIBRATION_T_STATUS_OK);
    /* Table II noise level 1 per sample; thousands of pairs (continuous) or hundreds of samples
     * per pair (stations) put a working solve far inside the station tests' tolerances. */
    assert_true(tp < 0.1 && bp < 0.1);
    assert_true(tr < 0.01 && br < 0.01);

    char path[700];
    snprintf(path, sizeof path, "%s/calibration.json", dir);
    static char text[1 << 16];
    const char *json = read_text(path, text, sizeof text);
    assert_non_null(json);
    if (continuous) {
        assert_true(c->has_time_offset);
        assert_true(c->continuous_pairs > 100);
        assert_int_equal(c->num_pairs, c->continuous_pairs);
        /* delta at the simulated 23 ms within a few of its std (plus 0.1 ms: the std of a
         * 25 s window is ~0.01 ms, and the stamps' U[-1, 1] ms jitter is not white noise of
         * the poses, which the std assumes), and the std itself a fraction of the jitter (else
         * the check would be empty). Issue 13's target is 0.5 ms. */
        assert_true(c->tracker_late_std_ms > 0 && c->tracker_late_std_ms < 0.5);
        assert_true(fabs(c->tracker_late_ms - OFFSET_MS) < 5 * c->tracker_late_std_ms + 0.1);
        assert_true(s.status_has_offset);
        assert_true(fabs(s.status_late_ms - c->tracker_late_ms) < 1e-9);
        assert_true(fabs(s.status_late_std_ms - c->tracker_late_std_ms) < 1e-9);
        assert_string_equal(s.status_state, "calibrated");
        /* mode both: every station is a pair (the station path works beside the continuous
         * one), and the continuous solve is what is published. */
        assert_int_equal(s.status_pairs, mode == 2 ? stations : 0);
        const char *to = strstr(json, "\"time_offset\"");
        assert_non_null(to);
        const char *lm = strstr(to, "\"tracker_late_ms\":");
        const char *sm = strstr(to, "\"std_ms\":");
        assert_non_null(lm);
        assert_non_null(sm);
        double fl = strtod(lm + strlen("\"tracker_late_ms\":"), NULL);
        double fs = strtod(sm + strlen("\"std_ms\":"), NULL);
        assert_true(fabs(fl - c->tracker_late_ms) < 1e-5);
        assert_true(fabs(fs - c->tracker_late_std_ms) < 1e-5);
    } else {
        assert_false(c->has_time_offset);
        assert_int_equal(c->continuous_pairs, 0);
        assert_int_equal(c->num_pairs, stations);
        assert_int_equal(s.status_pairs, stations);
        assert_false(s.status_has_offset);
        assert_null(strstr(json, "time_offset"));
    }
    axyb_transform ftool, fbase;
    axyb_error err;
    assert_int_equal(axyb_calibration_parse(json, strlen(json), &ftool, &fbase, &err), AXYB_OK);
    double d[4];
    sys_errors(&ftool, &s.tool, &d[0], &d[1]);
    sys_errors(&fbase, &s.base, &d[2], &d[3]);
    assert_true(d[0] < 1e-4 && d[2] < 1e-4 && d[1] < 1e-5 && d[3] < 1e-5);
}

static void test_mode(void **state)
{
    (void)state;
    run(CONT_SCENARIO);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_mode)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
