/* Status that follows what is happening: all input stops while a still window waits for the
 * tracker: the window is judged by the host clock (a pair here: its tracker samples suffice)
 * and the state becomes "waiting" within seconds; before, it stayed "station" and the window
 * was never judged. Real axybd, real LCM on loopback. The full state directory (ENOSPC) is
 * test_status_enospc.c: it needs to mount a tmpfs, and skips (exit 77) where it cannot. */
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "axyb_joint_state_t.h"
#include "axyb_tracker_pose_t.h"
#include "harness.h"

#define PORT_SILENCE 7955

/* The harness lives here so that the teardown stops axybd (and removes the directory) even
 * when an assertion ended the test early: an orphaned axybd would hold ctest's output pipe. */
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

static void publish_joints(harness *to, int64_t utime, const double q[6])
{
    axyb_joint_state_t js;
    memset(&js, 0, sizeof js);
    js.utime = utime;
    js.robot_id = (char *)"test";
    js.num_joints = 6;
    js.position = (double *)q;
    assert_int_equal(axyb_joint_state_t_publish(to->lcm, "AXYB_JOINTS", &js), 0);
}

static void publish_tracker(harness *to, int64_t utime)
{
    axyb_tracker_pose_t tp;
    memset(&tp, 0, sizeof tp);
    tp.utime = utime;
    tp.tracker_id = (char *)"sim";
    tp.target_id = (char *)"tool";
    tp.frame = -1;
    tp.position[0] = 1000;
    tp.position[2] = 400;
    tp.orientation[0] = 1;
    tp.visible = 1;
    assert_int_equal(axyb_tracker_pose_t_publish(to->lcm, "AXYB_TRACKER", &tp), 0);
}

static void test_silence_judges_window_and_waits(void **state)
{
    (void)state;
    h_init(&h, PORT_SILENCE, NULL);
    h_live = 1; /* settle_time 0.3, max_latency 0.3, min_samples 10 */
    h_spawn(&h, NULL);
    assert_int_equal(h_wait_status(&h, 5000), 0);
    /* Joints still for 0.5 s, the tracker only for its first 0.2 s, then nothing at all: the
     * window [0, 0.3 s] waits for the tracker to reach 0.3 s, or for the joints to reach 0.6 s. */
    double q[6];
    h_station_q(0, q);
    for (int i = 0; i < 100; i++) {
        int64_t t = h.t + i * 5000;
        publish_joints(&h, t, q);
        if (i < 40)
            publish_tracker(&h, t + 1000);
        if (i % 10 == 9)
            usleep(2000);
    }
    h_pump(&h, 300);
    int station_seen = 0;
    /* Within 4 s of silence: judged (one pair) and "waiting". */
    int ok = 0;
    for (int i = 0; i < 8 && !ok; i++) {
        assert_int_equal(h_wait_status(&h, 2000), 0);
        station_seen |= strcmp(h.status->state, "station") == 0;
        ok = h.status->pairs == 1 && strcmp(h.status->state, "waiting") == 0;
    }
    print_message("state %s, %d pairs, %d rejected (station seen: %d)\n", h.status->state,
                  h.status->pairs, h.status->stations_rejected, station_seen);
    if (!ok)
        fail_msg("after the input stopped: state %s, %d pairs (see %s)", h.status->state,
                 h.status->pairs, h.log);
    int stop = h_stop(&h, SIGTERM);
    assert_true(WIFEXITED(stop) && WEXITSTATUS(stop) == 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_silence_judges_window_and_waits, stop_daemon),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
