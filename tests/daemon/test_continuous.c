/* Unit tests of daemon/continuous.c: the bounded window (by time and by count), samples that do
 * not continue their stream (another publisher's: set aside, and the times they touch left out
 * of every solve's pairs), a solve on the worker thread that must fail for a robot at rest (no
 * motion: the offset is unobservable) without ever becoming the published result, and a
 * requested solve (the SOLVE command) that starts at once. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include <cmocka.h>

#include "config.h"
#include "continuous.h"

static continuous *make(double window_s, double rate_hz)
{
    config cfg;
    config_default(&cfg);
    axyb_error e;
    assert_int_equal(axyb_model_builtin("puma560", &cfg.model, &e), AXYB_OK);
    cfg.cont_window_s = window_s;
    cfg.cont_max_rate_hz = rate_hz;
    cfg.cont_solve_interval_s = 1.0;
    char err[256];
    continuous *c = continuous_create(&cfg, err, sizeof err);
    assert_non_null(c);
    return c;
}

/* A tracker sample stamped utime, received at host time now (the honest streams: now = utime). */
static void tracker_from(continuous *c, int64_t utime, int64_t now, const char *target)
{
    tracker_sample s;
    memset(&s, 0, sizeof s);
    s.utime = utime;
    s.visible = 1;
    s.frame = -1;
    snprintf(s.tracker_id, sizeof s.tracker_id, "sim");
    snprintf(s.target_id, sizeof s.target_id, "%s", target);
    s.orientation[0] = 1.0;
    s.position[2] = 500.0;
    continuous_add_tracker(c, &s, now);
}

static void tracker_at(continuous *c, int64_t utime)
{
    tracker_from(c, utime, utime, "tool");
}

static void joints_from(continuous *c, int64_t utime, int64_t now, int n, const char *robot)
{
    joint_sample s;
    memset(&s, 0, sizeof s);
    s.utime = utime;
    s.num_joints = n;
    snprintf(s.robot_id, sizeof s.robot_id, "%s", robot);
    s.position[1] = -1.0;
    continuous_add_joints(c, &s, now);
}

static void joints_at(continuous *c, int64_t utime, int n)
{
    joints_from(c, utime, utime, n, "puma560");
}

/* The worker's result, waited for (a failing solve of a still robot takes milliseconds). */
static void take(continuous *c, continuous_result *r)
{
    int got = 0;
    for (int i = 0; i < 3000 && !got; i++) {
        struct timespec ts = {0, 10000000};
        nanosleep(&ts, NULL);
        got = continuous_take(c, r);
    }
    assert_true(got);
}

static void test_window_bounds(void **state)
{
    (void)state;
    continuous *c = make(5.0, 100.0);
    size_t nt, nj, cap;
    continuous_window(c, &nt, &nj, &cap);
    assert_int_equal(cap, 501);
    /* 1 kHz for 2 s: ten times the rate the window is sized for; the count bound holds. */
    for (int i = 1; i <= 2000; i++) {
        tracker_at(c, 1000000 + 1000 * (int64_t)i);
        joints_at(c, 1000000 + 1000 * (int64_t)i, 6);
    }
    continuous_window(c, &nt, &nj, &cap);
    assert_int_equal(nt, 501);
    assert_int_equal(nj, 501);
    /* 10 Hz for 20 s: the time bound, 5 s of samples (both ends inclusive). */
    continuous_clear(c);
    for (int i = 1; i <= 200; i++) {
        tracker_at(c, 10000000 + 100000 * (int64_t)i);
        joints_at(c, 10000000 + 100000 * (int64_t)i, 6);
    }
    continuous_window(c, &nt, &nj, &cap);
    assert_int_equal(nt, 51);
    assert_int_equal(nj, 51);
    /* A stamp that does not increase: another time line (interleaved, set aside); a joint
     * count other than the model's: dropped. Both counted. */
    assert_int_equal(continuous_dropped(c), 0);
    tracker_at(c, 10000000 + 100000 * 200);
    joints_at(c, 10000000 + 100000 * 150, 6);
    joints_at(c, 10000000 + 100000 * 201, 5);
    assert_int_equal(continuous_dropped(c), 1);
    continuous_stats st;
    continuous_get_stats(c, &st);
    assert_int_equal(st.interleaved_tracker, 1);
    assert_int_equal(st.interleaved_joints, 1);
    assert_non_null(strstr(st.last_interleaved, "joint stream: time not increasing"));
    continuous_window(c, &nt, &nj, &cap);
    assert_int_equal(nt, 51);
    assert_int_equal(nj, 51);
    continuous_destroy(c);
}

static void test_still_robot_no_solve(void **state)
{
    (void)state;
    continuous *c = make(30.0, 300.0);
    for (int i = 1; i <= 250 * 20; i++) {
        int64_t u = 5000000 + 4000 * (int64_t)i;
        joints_at(c, u, 6);
        if (i % 5 < 4)
            tracker_at(c, u + 1000);
    }
    assert_int_equal(continuous_tick(c, 1), 0); /* the first tick only schedules */
    assert_int_equal(continuous_tick(c, 2000000), 1);
    assert_int_equal(continuous_tick(c, 4000000), 0); /* nothing new since */
    static continuous_result r;
    take(c, &r);
    printf("still robot: %s (%.0f ms)\n", r.message, r.solve_ms);
    assert_int_not_equal(r.status, AXYB_OK);
    assert_true(r.message[0] != '\0');
    assert_int_equal(r.joint_samples, 5000);
    assert_null(continuous_good(c));
    assert_null(continuous_json(c));
    continuous_destroy(c);
}

/* Honest streams for 20 s (joints 250 Hz, tracker 200 Hz, stamped by the host clock), a second
 * tracker publisher from 5 s to 7 s at 20 Hz stamping 0.99 s ahead (issue 10's attack: within
 * max_future), and one joint state of another robot at 12 s. Every intruder sample is set aside
 * and counted, no honest one is lost, and the solve's window sees exactly the tracker samples of
 * the touched spans (and one either side of each) as dropouts. */
static void test_interleaved_spans(void **state)
{
    (void)state;
    continuous *c = make(30.0, 300.0);
    const int64_t base = 1700000000000000; /* us: a plausible host clock */
    int sent = 0;
    for (int ms = 1; ms <= 20000; ms++) {
        int64_t u = base + 1000 * (int64_t)ms;
        if (ms % 4 == 0)
            joints_at(c, u, 6);
        if (ms % 5 == 0)
            tracker_at(c, u);
        if (ms >= 5000 && ms < 7000 && ms % 50 == 0) {
            tracker_from(c, u + 990000, u, "tool");
            sent++;
        }
        if (ms == 12000)
            joints_from(c, u, u, 6, "other-robot");
    }
    continuous_stats st;
    continuous_get_stats(c, &st);
    printf("interleaved: tracker %llu, joints %llu, spans %zu; last: %s\n",
           (unsigned long long)st.interleaved_tracker, (unsigned long long)st.interleaved_joints,
           st.spans, st.last_interleaved);
    assert_int_equal(sent, 40);
    assert_int_equal(st.interleaved_tracker, 40);
    assert_int_equal(st.interleaved_joints, 1);
    assert_int_equal(continuous_dropped(c), 0);
    assert_int_equal(st.spans, 2);
    assert_non_null(strstr(st.last_interleaved, "joint stream: other ids"));
    size_t nt, nj, cap;
    continuous_window(c, &nt, &nj, &cap);
    assert_int_equal(nt, 4000); /* not one honest sample lost to the stamps ahead */
    assert_int_equal(nj, 5000);

    assert_int_equal(continuous_tick(c, 1), 0);
    assert_int_equal(continuous_tick(c, 2000000), 1);
    static continuous_result r;
    take(c, &r);
    /* Tracker span: the first intruder came at 5.000 s, the last one's stamp is 6.950 + 0.990
     * s: samples 5.000 .. 7.940 s every 5 ms, 589, and one either side. Joint span: 12.000 s
     * +- max_offset_ms (100): 11.900 .. 12.100 s, 41, and one either side. */
    printf("masked %zu tracker samples, %.3f s in %zu spans (%s)\n", r.masked, r.masked_s, r.spans,
           r.message);
    assert_int_equal(r.spans, 2);
    assert_int_equal(r.masked, 591 + 43);
    assert_true(fabs(r.masked_s - (2.940 + 0.200)) < 1e-6);
    assert_int_not_equal(r.status, AXYB_OK); /* a robot at rest */

    /* The spans the window leaves behind are forgotten at the next solve. */
    continuous_clear(c);
    for (int ms = 30001; ms <= 32000; ms++) {
        int64_t u = base + 1000 * (int64_t)ms;
        if (ms % 4 == 0)
            joints_at(c, u, 6);
        if (ms % 5 == 0)
            tracker_at(c, u);
    }
    assert_int_equal(continuous_tick(c, 4000000), 0); /* a cleared window schedules anew */
    assert_int_equal(continuous_tick(c, 5000000), 1);
    take(c, &r);
    assert_int_equal(r.masked, 0);
    assert_int_equal(r.spans, 0);
    continuous_get_stats(c, &st);
    assert_int_equal(st.spans, 0);
    continuous_destroy(c);
}

/* [station] max_age (default 5 s) in the window's admission: a sample stamped 6 s before the
 * host clock (a recording sent again) is dropped and counted with its age, not interleaved;
 * with a file:// URL (a replay) any age is taken. */
static void test_stale_samples(void **state)
{
    (void)state;
    continuous *c = make(30.0, 300.0);
    const int64_t now = 1700000000000000;
    tracker_from(c, now - 6000000, now, "tool");
    joints_from(c, now - 4000000, now, 6, "puma560");
    continuous_stats st;
    continuous_get_stats(c, &st);
    assert_int_equal(st.dropped_stale, 1);
    assert_int_equal(continuous_dropped(c), 1);
    assert_int_equal(st.interleaved_tracker + st.interleaved_joints, 0);
    assert_non_null(strstr(st.last_stale, "tracker sample stamped 6.0 s before the host clock"));
    size_t nt, nj, cap;
    continuous_window(c, &nt, &nj, &cap);
    assert_int_equal(nt, 0);
    assert_int_equal(nj, 1);
    continuous_destroy(c);

    config cfg;
    config_default(&cfg);
    axyb_error e;
    assert_int_equal(axyb_model_builtin("puma560", &cfg.model, &e), AXYB_OK);
    snprintf(cfg.lcm_url, sizeof cfg.lcm_url, "file:///tmp/session.lcm?speed=0");
    char err[256];
    c = continuous_create(&cfg, err, sizeof err);
    assert_non_null(c);
    tracker_from(c, now - 3600000000LL, now, "tool");
    continuous_get_stats(c, &st);
    assert_int_equal(st.dropped_stale, 0);
    continuous_window(c, &nt, &nj, &cap);
    assert_int_equal(nt, 1);
    continuous_destroy(c);
}

/* A requested solve (the SOLVE command) starts at the next tick, before solve_interval_s, also
 * of a window solved already; with an empty window nothing is requested. */
static void test_request(void **state)
{
    (void)state;
    continuous *c = make(30.0, 300.0);
    for (int i = 1; i <= 1000; i++) {
        int64_t u = 5000000 + 4000 * (int64_t)i;
        joints_at(c, u, 6);
        tracker_at(c, u + 1000);
    }
    assert_int_equal(continuous_tick(c, 1), 0);   /* schedules the first at 1 s */
    assert_int_equal(continuous_tick(c, 100), 0); /* not due */
    assert_int_equal(continuous_request(c), 0);
    assert_int_equal(continuous_tick(c, 200), 1); /* at once */
    static continuous_result r;
    take(c, &r);
    assert_int_equal(r.joint_samples, 1000);
    assert_int_equal(continuous_tick(c, 3000000), 0); /* due, but nothing new */
    assert_int_equal(continuous_request(c), 0);
    assert_int_equal(continuous_tick(c, 3000001), 1); /* the same window, requested */
    take(c, &r);
    continuous_clear(c);
    assert_int_equal(continuous_request(c), -1);
    assert_int_equal(continuous_tick(c, 9000000), 0);
    continuous_destroy(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_window_bounds),     cmocka_unit_test(test_still_robot_no_solve),
        cmocka_unit_test(test_interleaved_spans), cmocka_unit_test(test_stale_samples),
        cmocka_unit_test(test_request),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
