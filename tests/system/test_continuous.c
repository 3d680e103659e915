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
 * stations, is what is published in the end, with the offset.
 * CONT_SCENARIO 3 (continuous_hijack): scenario 0 with a second, hostile publisher on
 * AXYB_TRACKER from 4 s to 10 s of the motion (valid poses stamped now + 0.99 s at 20 Hz, issue
 * 10's attack): every one of its samples set aside and counted (status interleaved_samples, all
 * of dropped_samples), last_error and the log naming the interleaved sources, the solve leaving
 * the tracker samples of the hijacked span (6 s plus the stamps' 0.99 s) out of its pairs, and
 * BASE, TOOL and the offset still at the truth, no published residual (outliers
 * included) anywhere near the intruder's pose.
 * CONT_SCENARIO 4 (continuous_command): solve_interval_s = 3600; a signed SOLVE command
 * (axyb-command solve) after 10 s of motion must bring the continuous solve at once, at the
 * truth. Scenarios 0 and 3 also check the published residuals of the continuous pairs. */
#include <math.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include <cmocka.h>

#include "axyb/formats.h"
#include "axyb_calibration_t.h"
#include "axyb_daemon_status_t.h"
#include "axyb_tracker_pose_t.h"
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
    int64_t status_interleaved, status_dropped;
    char status_last_error[512];
    /* the last calibration's residuals: count, inlier RMS, largest, outliers */
    int res_n, res_outliers;
    double res_rms, res_max, res_max_all; /* _all: outliers too */
} seen;

#define ATTACK_FROM 4.0 /* s into the motion (scenario 3) */
#define ATTACK_TO   10.0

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
    s->res_n = m->num_residuals;
    s->res_outliers = 0;
    s->res_max = s->res_max_all = 0;
    double sum = 0;
    int in = 0;
    for (int i = 0; i < m->num_residuals; i++) {
        if (m->residual_position[i] > s->res_max_all)
            s->res_max_all = m->residual_position[i];
        if (m->outlier[i]) {
            s->res_outliers++;
            continue;
        }
        sum += m->residual_position[i] * m->residual_position[i];
        in++;
        if (m->residual_position[i] > s->res_max)
            s->res_max = m->residual_position[i];
    }
    s->res_rms = in ? sqrt(sum / in) : 0;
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
    s->status_interleaved = m->interleaved_samples;
    s->status_dropped = m->dropped_samples;
    snprintf(s->status_last_error, sizeof s->status_last_error, "%s", m->last_error);
}

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int64_t real_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* The hostile publisher: a valid, visible pose with the cell's own ids, far from the tool's,
 * stamped 0.99 s ahead (within max_future). */
static void intruder(lcm_t *lcm)
{
    axyb_tracker_pose_t m;
    memset(&m, 0, sizeof m);
    m.utime = real_us() + 990000;
    m.tracker_id = (char *)"sim";
    m.target_id = (char *)"tool";
    m.frame = -1;
    m.position[0] = 250;
    m.position[1] = -400;
    m.position[2] = 600;
    m.orientation[0] = 1;
    m.error_rms = 0.05;
    m.visible = 1;
    axyb_tracker_pose_t_publish(lcm, "AXYB_TRACKER", &m);
}

/* Listens for seconds; from..to (s since t0) the intruder sends at 20 Hz. Returns how many;
 * at[]: when it sent each (s, at most cap). */
static int pump_attack(lcm_t *lcm, double t0, double seconds, double from, double to, double *at,
                       int cap)
{
    int sent = 0;
    double next = t0 + from;
    while (mono() - t0 < seconds) {
        double now = mono() - t0;
        if (now >= from && now < to && mono() >= next) {
            intruder(lcm);
            if (sent < cap)
                at[sent] = mono();
            sent++;
            next += 0.05;
        }
        double wait = next - mono();
        int ms = now < from || now >= to ? 100 : wait > 0 ? (int)(wait * 1000) + 1 : 0;
        lcm_handle_timeout(lcm, ms);
    }
    return sent;
}

/* The time the intruder's samples touch, as axybd counts it: each one at the stream's time when it
 * came (its send time: the cell stamps with the host clock) and at its own stamp (0.99 s later),
 * spans joined when less than 100 ms apart (CONTINUOUS_SPAN_JOIN_US). Seconds in all. */
static double attack_span(const double *at, int n)
{
    static double p[2000];
    for (int i = 0; i < n; i++) {
        p[i] = at[i];
        p[n + i] = at[i] + 0.990;
    }
    for (int i = 1; i < 2 * n; i++) /* insertion sort: two sorted halves, 240 points */
        for (int j = i; j > 0 && p[j - 1] > p[j]; j--) {
            double t = p[j];
            p[j] = p[j - 1];
            p[j - 1] = t;
        }
    double total = 0, lo = p[0], hi = p[0];
    for (int i = 1; i < 2 * n; i++) {
        if (p[i] - hi < 0.1) {
            hi = p[i];
            continue;
        }
        total += hi - lo;
        lo = hi = p[i];
    }
    return n > 0 ? total + hi - lo : 0;
}

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return NULL;
    static char buf[1 << 20];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    return buf;
}

static void write_key(const char *path)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    for (int i = 0; i < 32; i++)
        fprintf(f, "%02x", (unsigned)(11 + 37 * i) & 0xff);
    fputc('\n', f);
    fclose(f);
    assert_int_equal(chmod(path, 0600), 0);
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

static void run(int mode)
{
    static const char *const names[] = {"continuous", "stations", "both", "continuous_hijack",
                                        "continuous_command"};
    static const char *const configs[] = {
        "[station]\nmode = continuous\n\n[continuous]\nwindow_s = 60\nsolve_interval_s = 5\n",
        "[station]\nmode = stations\nsettle_time = 0.6\n",
        "[station]\nmode = both\nsettle_time = 0.6\n\n[continuous]\nwindow_s = 60\n"
        "solve_interval_s = 5\n",
        "[station]\nmode = continuous\n\n[continuous]\nwindow_s = 60\nsolve_interval_s = 5\n",
        "[station]\nmode = continuous\n\n[continuous]\nwindow_s = 60\nsolve_interval_s = "
        "3600\n"};
    const char *name = names[mode];
    int continuous = mode != 1;          /* a continuous solve is expected */
    int moving = mode == 0 || mode >= 3; /* continuous motion (else stations) */
    int stations = mode == 2 ? 8 : 6;
    char dir[600], url[128], cfg[700], logd[700], logs[700], key[700], extra[1600];
    sys_tmpdir(name, dir, sizeof dir);
    sys_url(7721 + mode, url, sizeof url);
    snprintf(cfg, sizeof cfg, "%s/axybd.conf", dir);
    snprintf(logd, sizeof logd, "%s/axybd.log", dir);
    snprintf(logs, sizeof logs, "%s/sim.log", dir);
    snprintf(key, sizeof key, "%s/command.key", dir);
    write_key(key);
    snprintf(extra, sizeof extra, "%s%s%s", configs[mode],
             mode == 4 ? "\n[commands]\nenabled = true\nkey_file = " : "", mode == 4 ? key : "");
    sys_write_config(cfg, url, dir, extra);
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
                        mode == 4 ? "12" : "25",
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
    pid_t sim = sys_spawn(moving ? sim_cont : sim_st, logs, NULL);
    assert_true(sim > 0);
    double t0 = mono();
    double plan = mode == 4 ? 12.0 : moving ? 25.0 : stations * 1.5 + (stations - 1) * 1.0;
    int sent = 0;
    static double at[1000];
    if (mode == 3)
        sent = pump_attack(lcm, t0, plan, ATTACK_FROM, ATTACK_TO, at, 1000);
    else if (mode == 4)
        pump(lcm, 10.0);
    else
        pump(lcm, plan);
    int before_command = s.calibrations;
    double command_at = 0;
    if (mode == 4) {
        /* No solve came in 10 s (the interval is an hour); the command brings one at once. */
        char cmd[1600];
        snprintf(cmd, sizeof cmd,
                 "%s/tools/command/axyb-command --key-file %s --lcm-url '%s' solve >>%s/cmd.log "
                 "2>&1",
                 AXYB_BINARY_DIR, key, url, dir);
        command_at = mono();
        assert_int_equal(system(cmd), 0);
    }
    int sim_rc = sys_wait(sim, 10.0);
    /* The last solve: up to solve_interval_s after the motion ended, and its own time. */
    int before = mode == 4 ? before_command : s.calibrations;
    /* (Up to 40 s: under a sanitizer on a loaded host a solve of a few seconds' window takes
     * tens of seconds.) */
    /* Mode both: a station's pair publishes too; the one waited for is a new continuous solve
     * (its pair count differs from the last one's). */
    int cont_before = s.cal.continuous_pairs;
    for (int i = 0;
         i < 400 && continuous &&
         (s.calibrations == before || (mode == 2 && s.cal.continuous_pairs == cont_before));
         i++)
        pump(lcm, 0.1);
    double answered = mono() - command_at;
    pump(lcm, 1.5); /* a status after it */
    int daemon_rc = sys_stop_listening(lcm, daemon, 10.0);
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
    printf("[%s] residuals: %d (rms %.4f, max %.4f, %.4f with outliers, %d outliers); status "
           "interleaved %lld, "
           "dropped %lld, last_error: %s; intruder sent %d\n",
           name, s.res_n, s.res_rms, s.res_max, s.res_max_all, s.res_outliers,
           (long long)s.status_interleaved, (long long)s.status_dropped, s.status_last_error, sent);
    if (mode == 4)
        printf("[%s] %d calibrations before the command, the first after it in %.1f s\n", name,
               before_command, answered);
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
    if (mode == 0 || mode >= 3) {
        /* The continuous pairs' residuals: all of them up to CONTINUOUS_RESIDUALS (1000), else
         * that many spread over the pairs; their inlier RMS is the message's rms_position (all
         * pairs') within the scatter of a sample, and none is far off the noise. */
        int want = c->num_pairs < 1000 ? c->num_pairs : 1000;
        assert_int_equal(s.res_n, want);
        assert_true(fabs(s.res_rms - c->rms_position) < 0.25 * c->rms_position);
        assert_true(s.res_max < 10 * c->rms_position);
    }
    if (mode == 3) {
        /* Every intruder sample set aside and counted; nothing honest dropped. */
        assert_in_range(s.status_interleaved, sent - 2, sent);
        assert_int_equal(s.status_dropped, s.status_interleaved);
        assert_non_null(strstr(s.status_last_error, "interleaved sources"));
        const char *log = slurp(logd);
        assert_non_null(log);
        assert_non_null(strstr(log, "interleaved sources: "));
        assert_non_null(strstr(log, "other sender, ")); /* the intruder's own port */
        /* The last solve with the attack in its window: the tracker samples of the span it
         * touched are out of the pairs (attack_span), all of it once the window reaches past
         * that (always, unless a sanitizer on a loaded host
         * made the solves too slow for a later one to finish). */
        const char *last = NULL;
        for (const char *p = log; (p = strstr(p, "continuous: interleaved sources: ")) != NULL; p++)
            last = p;
        assert_non_null(last);
        size_t masked = 0;
        double span_s = 0;
        assert_int_equal(sscanf(last, "continuous: interleaved sources: %zu tracker samples (%lf s",
                                &masked, &span_s),
                         2);
        double expect = attack_span(at, sent < 1000 ? sent : 1000);
        printf("[%s] last solve: %zu tracker samples, %.2f s left out (the attack: %.2f s)\n", name,
               masked, span_s, expect);
        assert_true(span_s > 0 && span_s < expect + 0.1);
        /* ... at the rate the window had (a loaded host's simulator skips late periods): that
         * solve's own line says how many tracker samples over how long. */
        const char *solved = strstr(last, "continuous: tracker late ");
        assert_non_null(solved);
        solved = strstr(solved, " from ");
        assert_non_null(solved);
        size_t nt = 0, nj = 0;
        double window = 0;
        assert_int_equal(
            sscanf(solved, " from %zu tracker / %zu joint samples (%lf s", &nt, &nj, &window), 3);
        double rate = nt / window;
        int whole = window > ATTACK_TO + 1.2; /* the solve started after the span's end */
        printf("[%s] the window: %zu tracker samples over %.1f s (%.0f Hz)%s\n", name, nt, window,
               rate, whole ? ": the whole attack" : ": a part of the attack");
        if (whole)
            assert_true(fabs(span_s - expect) < 0.1);
        assert_true(masked > 0.7 * rate * span_s && masked < 1.3 * rate * span_s + 2);
        /* No pair holds the intruder's pose (hundreds of mm off): not even an outlier. */
        assert_true(s.res_max_all < 10 * c->rms_position);
    }
    if (mode == 4) {
        assert_int_equal(before_command, 0);
        assert_true(s.calibrations > 0);
        const char *log = slurp(logd);
        assert_non_null(log);
        assert_non_null(strstr(log, "command: solve: continuous solve of "));
    }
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
