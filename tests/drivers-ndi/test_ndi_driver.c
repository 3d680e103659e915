/* The NDI driver against axyb-sim-ndi on a real pseudo-terminal: the full handshake (break,
 * INIT, COMM with host retune, PHSR/PINIT/PENA, TSTART) to samples in BX and TX; damaged replies
 * counted and skipped with every valid one still delivered; unplug and reconnect; ERROR replies;
 * bad options. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "ndi.h"
#include "ndi_serial.h"
#include "proc.h"
#include "simcell.h"

typedef struct collect {
    int n, visible;
    int64_t last_frame;
    int frame_backwards;
    int bad_quat;
    int64_t max_future_us; /* utime - reception, max */
    int64_t max_lag_us;
    int after_second_up; /* samples after the link came back */
    int ups, downs;
    double pos_sum[3]; /* visible samples' positions, summed */
    double last_q[4];  /* the last visible orientation */
} collect;

static int64_t realtime_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static void on_sample(void *user, const void *sample)
{
    collect *c = user;
    const tracker_sample *s = sample;
    int64_t now = realtime_us();
    c->n++;
    if (c->ups >= 2)
        c->after_second_up++;
    if (s->frame < c->last_frame && c->ups < 2)
        c->frame_backwards++;
    c->last_frame = s->frame;
    if (s->utime - now > c->max_future_us)
        c->max_future_us = s->utime - now;
    if (now - s->utime > c->max_lag_us)
        c->max_lag_us = now - s->utime;
    if (s->visible) {
        c->visible++;
        double nq = 0;
        for (int i = 0; i < 4; i++)
            nq += s->orientation[i] * s->orientation[i];
        if (fabs(nq - 1) > 1e-9)
            c->bad_quat++;
        for (int i = 0; i < 3; i++)
            c->pos_sum[i] += s->position[i];
        memcpy(c->last_q, s->orientation, sizeof c->last_q);
        assert_string_equal(s->tracker_id, "ndi0");
    }
}

/* The daemon's loop in miniature: poll the fd, call on_timer at the deadline. Runs until the
 * collector has `want` samples (after the link came back, when again is set) or timeout. */
static void run(const driver_type *t, driver *d, collect *c, int want, int again, int timeout_ms)
{
    int64_t end = test_mono_us() + (int64_t)timeout_ms * 1000;
    driver_link last = DRIVER_LINK_DOWN;
    while (test_mono_us() < end && (again ? c->after_second_up : c->n) < want) {
        int64_t now = test_mono_us();
        int64_t dl = t->next_deadline(d);
        if (dl >= 0 && dl <= now)
            t->on_timer(d, now);
        driver_link l = t->link(d);
        if (l != last) {
            if (l == DRIVER_LINK_UP)
                c->ups++;
            if (l == DRIVER_LINK_DOWN && last == DRIVER_LINK_UP)
                c->downs++;
            last = l;
        }
        dl = t->next_deadline(d);
        now = test_mono_us();
        int ms = dl < 0 ? 100 : dl <= now ? 0 : (int)((dl - now + 999) / 1000);
        if (ms > 100)
            ms = 100;
        struct pollfd pf = {t->fd(d), POLLIN, 0};
        if (pf.fd >= 0) {
            if (poll(&pf, 1, ms) > 0)
                t->on_readable(d, test_mono_us());
        } else {
            usleep((useconds_t)ms * 1000);
        }
    }
}

static void start_sim(child *sim, char *path, size_t cap, const char *extra[])
{
    char bin[512];
    char *argv[32];
    int n = 0;
    argv[n++] = (char *)test_bin("tools/sim-ndi/axyb-sim-ndi", bin, sizeof bin);
    argv[n++] = "--quiet";
    for (int i = 0; extra && extra[i]; i++)
        argv[n++] = (char *)extra[i];
    argv[n] = NULL;
    assert_int_equal(child_start(sim, argv), 0);
    assert_int_equal(child_line(sim, path, cap, 5000), 1);
    assert_true(strncmp(path, "/dev/", 5) == 0);
}

static uint64_t stop_sim(child *sim)
{
    char line[256];
    assert_int_equal(child_stop_signal(sim), 0);
    uint64_t replies = 0;
    while (child_line(sim, line, sizeof line, 3000) == 1)
        if (sscanf(line, "replies %" SCNu64, &replies) == 1)
            break;
    child_wait(sim, 5000);
    return replies;
}

static driver *open_driver(const char *const kv[][2], size_t n, collect *c)
{
    driver_option o[16];
    for (size_t i = 0; i < n; i++)
        o[i] = (driver_option){kv[i][0], kv[i][1], (int)i + 1};
    driver *d = NULL;
    char err[256];
    int r = ndi_driver_type.open(o, n, on_sample, c, &d, err, sizeof err);
    if (r != 0)
        fprintf(stderr, "open: %s\n", err);
    assert_int_equal(r, 0);
    return d;
}

static void check_stream(const collect *c)
{
    assert_int_equal(c->frame_backwards, 0);
    assert_int_equal(c->bad_quat, 0);
    /* Smoothed stamps are never later than the reception; and not far before it. */
    assert_true(c->max_future_us <= 0);
    assert_true(c->max_lag_us < 200000);
}

static void test_bx_115200(void **state)
{
    (void)state;
    child sim;
    char path[256];
    start_sim(&sim, path, sizeof path, NULL);
    collect c = {.last_frame = -1};
    const char *kv[][2] = {{"device", path}, {"mode", "bx"}, {"baud", "115200"}, {"rate_hz", "50"}};
    driver *d = open_driver(kv, 4, &c);
    assert_int_equal(ndi_driver_type.link(d), DRIVER_LINK_DOWN);
    run(&ndi_driver_type, d, &c, 40, 0, 15000);
    assert_true(c.n >= 40);
    assert_int_equal(ndi_driver_type.link(d), DRIVER_LINK_UP);
    /* The host side was retuned after COMM (the simulator garbles commands otherwise). */
    assert_int_equal(ndi_serial_get_baud(ndi_driver_type.fd(d)), 115200);
    assert_true(c.visible >= 30);
    check_stream(&c);
    driver_stats st;
    ndi_driver_type.stats(d, &st);
    assert_int_equal(st.samples, (uint64_t)c.n);
    assert_int_equal(st.bad_crc + st.truncated + st.garbage + st.device_errors, 0);
    ndi_driver_type.close(d);
    stop_sim(&sim);
}

static void test_tx_9600(void **state)
{
    (void)state;
    child sim;
    char path[256];
    start_sim(&sim, path, sizeof path, NULL);
    collect c = {.last_frame = -1};
    const char *kv[][2] = {{"device", path},  {"mode", "tx"},   {"baud", "9600"},
                           {"rate_hz", "30"}, {"handle", "0A"}, {"target_id", "tool"}};
    driver *d = open_driver(kv, 6, &c);
    run(&ndi_driver_type, d, &c, 20, 0, 15000);
    assert_true(c.n >= 20);
    assert_int_equal(ndi_serial_get_baud(ndi_driver_type.fd(d)), 9600);
    check_stream(&c);
    ndi_driver_type.close(d);
    stop_sim(&sim);
}

/* Damage at documented intervals: every reply that is not damaged still becomes a sample. */
static void damage(const char *mode)
{
    child sim;
    char path[256];
    const char *extra[] = {
        "--bad-crc-every", "5", "--truncate-every", "7", "--garbage-every", "3", NULL};
    start_sim(&sim, path, sizeof path, extra);
    collect c = {.last_frame = -1};
    const char *kv[][2] = {
        {"device", path}, {"mode", mode}, {"rate_hz", "100"}, {"timeout_ms", "100"}};
    driver *d = open_driver(kv, 4, &c);
    run(&ndi_driver_type, d, &c, 80, 0, 30000);
    assert_true(c.n >= 80);
    assert_int_equal(c.downs, 0); /* damage is not a lost link */
    driver_stats st;
    ndi_driver_type.stats(d, &st);
    ndi_driver_type.close(d); /* TSTOP: no more replies after this */
    uint64_t replies = stop_sim(&sim);
    fprintf(stderr,
            "%s: replies %" PRIu64 " samples %d bad_crc %" PRIu64 " truncated %" PRIu64
            " garbage %" PRIu64 "\n",
            mode, replies, c.n, st.bad_crc, st.truncated, st.garbage);
    assert_true(st.bad_crc >= 1);
    assert_true(st.truncated >= 1);
    assert_true(st.garbage >= 7);
    /* lost = replies n with n % 5 == 0 or n % 7 == 0; the last reply may still be in flight. */
    uint64_t lost = 0;
    for (uint64_t k = 1; k <= replies; k++)
        lost += (k % 5 == 0 || k % 7 == 0);
    assert_true((uint64_t)c.n <= replies - lost);
    assert_true((uint64_t)c.n + 1 >= replies - lost);
    assert_true(st.bad_crc + st.truncated >= lost - 1 && st.bad_crc + st.truncated <= lost);
    check_stream(&c);
}

static void test_damage_bx(void **state)
{
    (void)state;
    damage("bx");
}

static void test_damage_tx(void **state)
{
    (void)state;
    damage("tx");
}

static void test_reconnect(void **state)
{
    (void)state;
    child sim;
    char path[256], link[128];
    snprintf(link, sizeof link, "/tmp/axyb-ndi-test-%d", (int)getpid());
    const char *extra[] = {"--link", link, "--unplug-after", "1", "--unplug-for", "0.5", NULL};
    start_sim(&sim, path, sizeof path, extra);
    collect c = {.last_frame = -1};
    const char *kv[][2] = {{"device", link}, {"rate_hz", "50"}, {"timeout_ms", "200"}};
    driver *d = open_driver(kv, 3, &c);
    run(&ndi_driver_type, d, &c, 20, 1, 20000);
    char line[256];
    assert_int_equal(child_line(&sim, line, sizeof line, 1000), 1);
    assert_true(strncmp(line, "reopened /dev/", 14) == 0);
    assert_int_equal(c.downs, 1);
    assert_int_equal(c.ups, 2);
    assert_true(c.after_second_up >= 20);
    driver_stats st;
    ndi_driver_type.stats(d, &st);
    assert_int_equal(st.reconnects, 1);
    ndi_driver_type.close(d);
    stop_sim(&sim);
}

static void test_device_error(void **state)
{
    (void)state;
    child sim;
    char path[256];
    const char *extra[] = {"--mode", "tx", NULL}; /* a tracker without BX */
    start_sim(&sim, path, sizeof path, extra);
    collect c = {.last_frame = -1};
    const char *kv[][2] = {{"device", path}, {"mode", "bx"}, {"rate_hz", "50"}};
    driver *d = open_driver(kv, 3, &c);
    int64_t end = test_mono_us() + 10000000;
    driver_stats st = {0};
    while (test_mono_us() < end && st.device_errors < 5) {
        run(&ndi_driver_type, d, &c, 1, 0, 200);
        ndi_driver_type.stats(d, &st);
    }
    assert_true(st.device_errors >= 5);
    assert_int_equal(c.n, 0);
    assert_non_null(strstr(st.last_error, "ERROR01"));
    ndi_driver_type.close(d);
    stop_sim(&sim);
}

static void test_absent_device_and_bad_options(void **state)
{
    (void)state;
    collect c = {.last_frame = -1};
    const char *kv[][2] = {{"device", "/nonexistent/ttyNDI"}};
    driver *d = open_driver(kv, 1, &c);
    run(&ndi_driver_type, d, &c, 1, 0, 300);
    assert_int_equal(ndi_driver_type.link(d), DRIVER_LINK_DOWN);
    assert_int_equal(ndi_driver_type.fd(d), -1);
    driver_stats st;
    ndi_driver_type.stats(d, &st);
    assert_non_null(strstr(st.last_error, "/nonexistent/ttyNDI"));
    /* It retries: the next attempt is scheduled. */
    assert_true(ndi_driver_type.next_deadline(d) > 0);
    ndi_driver_type.close(d);

    char err[256];
    driver *e = NULL;
    driver_option bad[] = {{"device", "/dev/null", 3}, {"baud", "12345", 4}};
    assert_int_equal(ndi_driver_type.open(bad, 2, on_sample, &c, &e, err, sizeof err), -1);
    assert_non_null(strstr(err, "line 4"));
    assert_non_null(strstr(err, "baud"));
    driver_option unk[] = {{"device", "/dev/null", 3}, {"colour", "blue", 7}};
    assert_int_equal(ndi_driver_type.open(unk, 2, on_sample, &c, &e, err, sizeof err), -1);
    assert_non_null(strstr(err, "line 7: unknown ndi option 'colour'"));
    driver_option none[] = {{"mode", "tx", 2}};
    assert_int_equal(ndi_driver_type.open(none, 1, on_sample, &c, &e, err, sizeof err), -1);
    assert_non_null(strstr(err, "device"));
    assert_non_null(driver_find("ndi"));
}

/* --bump (shared with axyb-sim-cell, tools/sim/simcell.h): with the robot standing at its one
 * station and the bump from the start, every pose is D^-1 A of the unbumped cell's A (computed
 * here from the definition, D = Trans(x,y,z) Rz Ry Rx), not A itself; --help lists the bump
 * options, and a malformed --bump is refused with the shared error. */
static void test_bump(void **state)
{
    (void)state;
    static const double v[6] = {6, -8, 0, 0, 0, 2}; /* 10 mm, 2 deg about z */
    child sim;
    char path[256];
    const char *extra[] = {"--seed",    "5", "--stations", "1", "--dwell", "1000",
                           "--dropout", "0", "--bump-at",  "0", "--bump",  "6,-8,0,0,0,2",
                           NULL};
    start_sim(&sim, path, sizeof path, extra);
    collect c = {.last_frame = -1};
    const char *kv[][2] = {{"device", path}, {"mode", "bx"}, {"baud", "115200"}, {"rate_hz", "50"}};
    driver *d = open_driver(kv, 4, &c);
    run(&ndi_driver_type, d, &c, 30, 0, 15000);
    ndi_driver_type.close(d);
    stop_sim(&sim);
    assert_true(c.visible >= 20);

    simcell_config cfg;
    simcell_config_default(&cfg);
    cfg.seed = 5;
    cfg.stations = 1;
    cfg.dwell_s = 1000;
    simcell *cell;
    char err[256];
    assert_int_equal(simcell_create(&cfg, &cell, err, sizeof err), 0);
    axyb_transform A, D, Di, Ab;
    assert_int_equal(simcell_pose_true(cell, 1.0, &A), 0);
    simcell_destroy(cell);
    const double ez[3] = {0, 0, 1};
    memset(&D, 0, sizeof D);
    axyb_rotation_from_axis_angle(ez, v[5] * M_PI / 180, D.R);
    memcpy(D.t, v, 3 * sizeof(double));
    axyb_transform_inverse(&D, &Di);
    axyb_transform_compose(&Di, &A, &Ab);
    double dp = 0, dp0 = 0;
    for (int i = 0; i < 3; i++) {
        double m = c.pos_sum[i] / c.visible;
        dp += (m - Ab.t[i]) * (m - Ab.t[i]);
        dp0 += (m - A.t[i]) * (m - A.t[i]);
    }
    axyb_quat q = {c.last_q[0], c.last_q[1], c.last_q[2], c.last_q[3]};
    axyb_transform M, E;
    axyb_error e;
    const double zero[3] = {0, 0, 0};
    assert_int_equal(axyb_transform_from_quat(&q, zero, 1e-6, &M, &e), AXYB_OK);
    memcpy(M.t, Ab.t, sizeof M.t);
    axyb_transform Abi;
    axyb_transform_inverse(&Ab, &Abi);
    axyb_transform_compose(&Abi, &M, &E);
    double tr = E.R[0] + E.R[4] + E.R[8];
    double rot_deg = acos(fmin(1.0, fmax(-1.0, (tr - 1) / 2))) * 180 / M_PI;
    print_message("bumped: mean position %.4f mm from D^-1 A, %.3f mm from A; rotation %.4f deg "
                  "from D^-1 A (%d samples)\n",
                  sqrt(dp), sqrt(dp0), rot_deg, c.visible);
    assert_true(sqrt(dp) < 0.1);  /* noise U[-0.1, 0.1] mm per coordinate, averaged */
    assert_true(sqrt(dp0) > 5.0); /* the 10 mm of the bump (less the rotation's lever) */
    assert_true(rot_deg < 0.05);  /* noise 0.01 deg per Euler angle; the bump 2 deg */

    /* --help names them; a malformed bump is a usage error with the shared message. */
    char bin[512], line[512];
    char *help[] = {(char *)test_bin("tools/sim-ndi/axyb-sim-ndi", bin, sizeof bin), "--help",
                    NULL};
    child h;
    assert_int_equal(child_start(&h, help), 0);
    int seen = 0;
    while (child_line(&h, line, sizeof line, 5000) == 1)
        seen |= (strstr(line, "--bump-at S") ? 1 : 0) | (strstr(line, "--bump X,Y,Z") ? 2 : 0) |
                (strstr(line, "--tool-bump X,Y,Z") ? 4 : 0);
    assert_int_equal(child_wait(&h, 5000), 0);
    assert_int_equal(seen, 7);
    char *bad[] = {bin, "--bump-at", "1", "--tool-bump", "1,2,3", NULL};
    assert_int_equal(child_start(&h, bad), 0);
    assert_int_equal(child_wait(&h, 5000), 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bx_115200),
        cmocka_unit_test(test_tx_9600),
        cmocka_unit_test(test_damage_bx),
        cmocka_unit_test(test_damage_tx),
        cmocka_unit_test(test_reconnect),
        cmocka_unit_test(test_device_error),
        cmocka_unit_test(test_absent_device_and_bad_options),
        cmocka_unit_test(test_bump),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
