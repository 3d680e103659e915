/* Test harness for the real axybd binary: temp state, config, spawning, and a synthetic cell
 * that publishes joint states and tracker poses over real LCM (udpm on loopback, ttl=0, a port
 * per test). The poses are exact A = BASE * FK(q) * TOOL of the puma560, so the daemon's
 * calibration can be compared with the truth. */
#ifndef AXYBD_HARNESS_H
#define AXYBD_HARNESS_H

#include <stdint.h>
#include <sys/types.h>

#include <lcm/lcm.h>

#include "axyb/axyb.h"
#include "axyb_calibration_t.h"
#include "axyb_daemon_status_t.h"

typedef struct harness {
    char dir[128]; /* temp directory: config, log, state/ */
    char conf[192];
    char state[192];
    char log[192];
    char url[96];
    lcm_t *lcm;
    pid_t pid;
    /* latest messages seen */
    int have_status, have_calibration;
    axyb_daemon_status_t *status;
    axyb_calibration_t *calibration;
    int calibrations; /* how many were received */
    axyb_daemon_status_t_subscription_t *status_sub;
    axyb_calibration_t_subscription_t *calibration_sub;
    /* the synthetic cell */
    axyb_robot_model model;
    axyb_transform base_in_world, tool_in_flange;
    int64_t t; /* utime of the next sample */
} harness;

/* Creates the directory and an LCM instance on port; extra_config is appended to the config
 * (e.g. "[commands]\nenabled = true\n"). */
void h_init(harness *h, int port, const char *extra_config);
void h_cleanup(harness *h);
/* Starts axybd --config h->conf; env: NULL-terminated "K=V" list added to the environment. */
void h_spawn(harness *h, const char *const *env);
/* The same, run as user:group with no supplementary groups (as setpriv --reuid --regid
 * --clear-groups would): the tests run as root, whom file permissions do not stop. Both die
 * with the test (tests/test_spawn.h). */
void h_spawn_as(harness *h, const char *const *env, const char *user, const char *group);
/* Waits up to timeout_ms for axybd to exit by itself: its wait status, or -1 (still running). */
int h_wait_exit(harness *h, int timeout_ms);
/* Sends sig and waits for the exit; returns the wait status. */
int h_stop(harness *h, int sig);
/* Handles LCM for up to ms milliseconds. */
void h_pump(harness *h, int ms);
/* Pumps until a status with pairs >= n arrives (returns 0), or timeout_ms passes (-1). */
int h_wait_pairs(harness *h, int n, int timeout_ms);
/* Pumps until a fresh status arrives. */
int h_wait_status(harness *h, int timeout_ms);

/* Publishes one station of the synthetic cell: dwell_s still at joints q_k, then move_s moving
 * towards the next, at rate Hz on both streams. Sample times run an hour behind the wall clock
 * (so that they are never "in the future") and are published faster than real time. */
void h_station(harness *h, int k, double dwell_s, double move_s, double rate);
/* Joint angles of station k (varied so that the pairs determine X and Y). */
void h_station_q(int k, double q[6]);

#endif
