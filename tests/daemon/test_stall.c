/* No valid input lost when axybd's main loop stalls: 1 kHz tracker + 1 kHz joints in real time
 * for 3 s, the loop stalled twice for 200 ms (AXYBD_DEBUG_STALL_MS + SIGUSR1, standing in for
 * a slow fsync or a long solve). axybd's input reader thread keeps reading during the stalls,
 * so every sample sent is taken: the totals it logs when it exits equal what this test sent,
 * and nothing is counted lost. With liblcm's queues of 20 messages per channel (the daemon
 * before its reader thread) each stall lost ~180 samples per channel. The same stamped live
 * with [station] max_age = 0.1 s: the samples that waited out a 200 ms stall are judged by when
 * they were received, not taken for stale (none dropped). Real axybd, real LCM on loopback. */
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "axyb_joint_state_t.h"
#include "axyb_tracker_pose_t.h"
#include "harness.h"

#define PORT    7965
#define RATE_HZ 1000
#define SECONDS 3
#define STALLS  2

static harness h;
static int h_live;

static int stop_daemon(void **state)
{
    (void)state;
    if (h_live)
        h_cleanup(&h);
    h_live = 0;
    return 0;
}

static int64_t real_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* The last "inputs: N tracker and M joint samples valid; K oversize; lost to a full input or
 * socket buffer L" line of the daemon's log. */
static int read_totals(const char *log, long long *tracker, long long *joints, long long *lost)
{
    FILE *f = fopen(log, "r");
    if (f == NULL)
        return -1;
    char line[1024];
    int found = 0;
    while (fgets(line, sizeof line, f)) {
        const char *p = strstr(line, "inputs: ");
        long long t, j, o, l;
        if (p && sscanf(p,
                        "inputs: %lld tracker and %lld joint samples valid; %lld oversize; lost "
                        "to a full input or socket buffer %lld",
                        &t, &j, &o, &l) == 4) {
            *tracker = t;
            *joints = j;
            *lost = l;
            found = 1;
        }
    }
    fclose(f);
    return found ? 0 : -1;
}

static int count_lines(const char *log, const char *what)
{
    FILE *f = fopen(log, "r");
    if (f == NULL)
        return -1;
    char line[1024];
    int n = 0;
    while (fgets(line, sizeof line, f))
        if (strstr(line, what))
            n++;
    fclose(f);
    return n;
}

/* live: stamped as sent (else an hour back), with max_age 0.1 s. */
static void run_stalls(int live)
{
    h_init(&h, PORT, live ? "[station]\nmax_age = 0.1\n" : NULL);
    h_live = 1;
    const char *env[] = {"AXYBD_DEBUG_STALL_MS=200", NULL};
    h_spawn(&h, env);
    assert_int_equal(h_wait_status(&h, 5000), 0);

    /* Valid samples of a robot standing still (the harness's ids and joint count); times an
     * hour behind the wall clock, so never "in the future". */
    double q[6] = {0.1, -0.2, 0.3, 0.4, 0.5, 0.6};
    axyb_joint_state_t js;
    memset(&js, 0, sizeof js);
    js.robot_id = (char *)"test";
    js.num_joints = 6;
    js.position = q;
    axyb_tracker_pose_t tp;
    memset(&tp, 0, sizeof tp);
    tp.tracker_id = (char *)"sim";
    tp.target_id = (char *)"tool";
    tp.frame = -1;
    tp.position[0] = 0.5;
    tp.orientation[0] = 1.0;
    tp.error_rms = 0.05;
    tp.visible = 1;

    const int n = RATE_HZ * SECONDS;
    int64_t t0 = real_us() - 3600LL * 1000000;
    struct timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    int sent = 0, stalls = 0;
    for (int i = 0; i < n; i++) {
        js.utime = live ? real_us() : t0 + (int64_t)i * (1000000 / RATE_HZ);
        tp.utime = js.utime + 300;
        if (axyb_joint_state_t_publish(h.lcm, "AXYB_JOINTS", &js) == 0)
            sent++;
        if (axyb_tracker_pose_t_publish(h.lcm, "AXYB_TRACKER", &tp) == 0)
            sent++;
        /* A stall at 1 s and at 2 s, while the samples keep coming. */
        if (i > 0 && i % RATE_HZ == 0 && stalls < STALLS) {
            assert_int_equal(kill(h.pid, SIGUSR1), 0);
            stalls++;
        }
        next.tv_nsec += 1000000000L / RATE_HZ;
        if (next.tv_nsec >= 1000000000L) {
            next.tv_nsec -= 1000000000L;
            next.tv_sec++;
        }
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
    }
    assert_int_equal(sent, 2 * n);
    h_pump(&h, 1500); /* the daemon drains what it holds */
    assert_non_null(h.status);
    print_message("status: dropped %lld; last_error: %s\n", (long long)h.status->dropped_samples,
                  h.status->last_error);
    assert_int_equal(h.status->dropped_samples, 0);
    assert_int_equal(count_lines(h.log, "stale input"), 0);
    int stop = h_stop(&h, SIGTERM);
    assert_true(WIFEXITED(stop) && WEXITSTATUS(stop) == 0);

    assert_int_equal(count_lines(h.log, "debug: stalling the loop for 200 ms"), STALLS);
    long long tracker = -1, joints = -1, lost = -1;
    if (read_totals(h.log, &tracker, &joints, &lost) != 0)
        fail_msg("no input totals in %s", h.log);
    print_message("sent %d + %d samples; axybd took %lld tracker, %lld joints, lost %lld\n", n, n,
                  tracker, joints, lost);
    assert_int_equal(lost, 0);
    assert_int_equal(tracker, n);
    assert_int_equal(joints, n);
}

static void test_no_loss_in_stalls(void **state)
{
    (void)state;
    run_stalls(0);
}

static void test_no_stale_after_stalls(void **state)
{
    (void)state;
    run_stalls(1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_no_loss_in_stalls, stop_daemon),
        cmocka_unit_test_teardown(test_no_stale_after_stalls, stop_daemon),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
