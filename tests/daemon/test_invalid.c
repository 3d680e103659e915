/* Invalid messages to the real axybd over real LCM: NaN, non-unit quaternion, wrong joint count,
 * truncated and foreign payloads are counted in status by kind and dropped; the daemon keeps
 * running, loses nothing and still collects pairs. Commands are off by default: a RESET on the
 * command channel is ignored. */
#include <math.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "axyb_command_t.h"
#include "axyb_joint_state_t.h"
#include "axyb_tracker_pose_t.h"
#include "harness.h"

#define PORT 7831

static axyb_tracker_pose_t good_pose(int64_t utime)
{
    axyb_tracker_pose_t p;
    memset(&p, 0, sizeof p);
    p.utime = utime;
    p.tracker_id = (char *)"t";
    p.target_id = (char *)"tool";
    p.frame = -1;
    p.orientation[0] = 1;
    p.visible = 1;
    return p;
}

static void publish_raw(harness *h, const char *channel, const void *data, int len)
{
    assert_int_equal(lcm_publish(h->lcm, channel, data, (unsigned)len), 0);
}

static void test_invalid_messages_counted(void **state)
{
    (void)state;
    harness h;
    h_init(&h, PORT, NULL);
    h_spawn(&h, NULL);
    assert_int_equal(h_wait_status(&h, 5000), 0);
    for (int k = 0; k < 2; k++)
        h_station(&h, k, 0.6, 0.3, 200);
    assert_int_equal(h_wait_pairs(&h, 2, 5000), 0);
    int64_t t = h.t;

    /* Decoded but invalid: 6 kinds. */
    axyb_tracker_pose_t p = good_pose(t);
    p.position[1] = NAN;
    assert_int_equal(axyb_tracker_pose_t_publish(h.lcm, "AXYB_TRACKER", &p), 0);
    p = good_pose(t + 1);
    p.orientation[0] = 0.5; /* |q| = 0.5 */
    assert_int_equal(axyb_tracker_pose_t_publish(h.lcm, "AXYB_TRACKER", &p), 0);
    double q5[5] = {0, 0, 0, 0, 0}, q6[6] = {0, 0, NAN, 0, 0, 0};
    axyb_joint_state_t js = {.utime = t, .robot_id = (char *)"r", .num_joints = 5, .position = q5};
    assert_int_equal(axyb_joint_state_t_publish(h.lcm, "AXYB_JOINTS", &js), 0);
    js.num_joints = 6;
    js.position = q6;
    assert_int_equal(axyb_joint_state_t_publish(h.lcm, "AXYB_JOINTS", &js), 0);
    /* Finite but beyond any measurement: a station of them would fail every later solve. */
    p = good_pose(t + 2);
    p.position[2] = 1e100;
    assert_int_equal(axyb_tracker_pose_t_publish(h.lcm, "AXYB_TRACKER", &p), 0);
    double q6huge[6] = {0, 0, 0, 2e9, 0, 0};
    js.position = q6huge;
    assert_int_equal(axyb_joint_state_t_publish(h.lcm, "AXYB_JOINTS", &js), 0);

    /* Undecodable: truncated tracker pose, truncated joint state, foreign type on each. */
    uint8_t buf[1024];
    p = good_pose(t + 2);
    int n = axyb_tracker_pose_t_encode(buf, 0, sizeof buf, &p);
    assert_true(n > 20);
    publish_raw(&h, "AXYB_TRACKER", buf, n - 9);
    double q6ok[6] = {0};
    js.position = q6ok;
    n = axyb_joint_state_t_encode(buf, 0, sizeof buf, &js);
    publish_raw(&h, "AXYB_JOINTS", buf, n / 2);
    publish_raw(&h, "AXYB_TRACKER", buf, n); /* a joint state on the tracker channel */
    const char junk[] = "not an LCM message at all";
    publish_raw(&h, "AXYB_JOINTS", junk, (int)sizeof junk);

    /* Commands are disabled: this RESET must not touch the pairs. */
    axyb_command_t c = {.utime = 1, .command = AXYB_COMMAND_T_RESET};
    assert_int_equal(axyb_command_t_publish(h.lcm, "AXYB_COMMAND", &c), 0);

    h_pump(&h, 200);
    assert_int_equal(h_wait_status(&h, 3000), 0);
    assert_int_equal(h.status->invalid_messages, 6);
    assert_int_equal(h.status->undecodable_messages, 4);
    assert_int_equal(h.status->pairs, 2);
    assert_true(strlen(h.status->last_error) > 0);
    print_message("last_error: %s\n", h.status->last_error);
    assert_non_null(strstr(h.status->last_error, "AXYB_"));

    /* Samples stamped in the future or going backwards are dropped and counted. */
    int64_t dropped0 = h.status->dropped_samples;
    p = good_pose(t + 3600LL * 1000000 * 2); /* an hour ahead of the wall clock */
    assert_int_equal(axyb_tracker_pose_t_publish(h.lcm, "AXYB_TRACKER", &p), 0);
    p = good_pose(t - 10000000); /* before the last one */
    assert_int_equal(axyb_tracker_pose_t_publish(h.lcm, "AXYB_TRACKER", &p), 0);
    h_pump(&h, 100);
    assert_int_equal(h_wait_status(&h, 3000), 0);
    assert_int_equal(h.status->dropped_samples - dropped0, 2);

    /* Still alive and still collecting: one more station, three pairs, a calibration. */
    h.t += 1000000;
    h_station(&h, 2, 0.6, 0.3, 200);
    assert_int_equal(h_wait_pairs(&h, 3, 5000), 0);
    h_pump(&h, 200);
    assert_true(h.calibrations >= 1);
    assert_int_equal(h.calibration->status, AXYB_CALIBRATION_T_STATUS_OK);
    assert_int_equal(h.status->stations_rejected, 0);
    int st = h_stop(&h, SIGTERM);
    assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    h_cleanup(&h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_invalid_messages_counted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
