/* Unit tests of daemon/continuous.c: the bounded window (by time and by count), samples that do
 * not continue their stream, and a solve on the worker thread that must fail for a robot at
 * rest (no motion: the offset is unobservable) without ever becoming the published result. */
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

static void tracker_at(continuous *c, int64_t utime)
{
    tracker_sample s;
    memset(&s, 0, sizeof s);
    s.utime = utime;
    s.visible = 1;
    s.orientation[0] = 1.0;
    s.position[2] = 500.0;
    continuous_add_tracker(c, &s);
}

static void joints_at(continuous *c, int64_t utime, int n)
{
    joint_sample s;
    memset(&s, 0, sizeof s);
    s.utime = utime;
    s.num_joints = n;
    s.position[1] = -1.0;
    continuous_add_joints(c, &s);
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
    /* A stamp that does not increase, a joint count other than the model's: dropped, counted. */
    assert_int_equal(continuous_dropped(c), 0);
    tracker_at(c, 10000000 + 100000 * 200);
    joints_at(c, 10000000 + 100000 * 150, 6);
    joints_at(c, 10000000 + 100000 * 201, 5);
    assert_int_equal(continuous_dropped(c), 3);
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
    continuous_result r;
    int got = 0;
    for (int i = 0; i < 3000 && !got; i++) {
        struct timespec ts = {0, 10000000};
        nanosleep(&ts, NULL);
        got = continuous_take(c, &r);
    }
    assert_true(got);
    printf("still robot: %s (%.0f ms)\n", r.message, r.solve_ms);
    assert_int_not_equal(r.status, AXYB_OK);
    assert_true(r.message[0] != '\0');
    assert_int_equal(r.joint_samples, 5000);
    assert_null(continuous_good(c));
    assert_null(continuous_json(c));
    continuous_destroy(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_window_bounds),
        cmocka_unit_test(test_still_robot_no_solve),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
