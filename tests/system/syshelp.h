/* System-test helpers: real processes (axybd, axyb-sim-cell, lcm-logger) over real LCM on
 * loopback multicast, and a listener that keeps the last calibration and status axybd published. */
#ifndef AXYB_TESTS_SYSHELP_H
#define AXYB_TESTS_SYSHELP_H

#include <stddef.h>
#include <sys/types.h>

#include <lcm/lcm.h>

#include "axyb/axyb.h"

/* udpm on loopback, ttl=0: nothing leaves the host; each test passes its own port. */
void sys_url(int port, char *out, size_t len);

/* A fresh directory under the build tree for one test's config, state and logs. */
void sys_tmpdir(const char *name, char *out, size_t len);

/* Writes a daemon config (INI) for url and state directory; extra is appended verbatim
 * (e.g. "[station]\nsettle_time = 0.5\n"). */
void sys_write_config(const char *path, const char *url, const char *state_dir, const char *extra);

/* Starts argv[0] (a path) with stdout and stderr appended to log_path; env entries
 * ("NAME=value", NULL-terminated, may be NULL) are added to the environment. The child dies
 * with the test (SIGKILL, tests/test_spawn.h): a killed test leaves nothing running. */
pid_t sys_spawn(char *const argv[], const char *log_path, char *const env[]);
/* SIGTERM, then waits up to timeout_s (SIGKILL after that). Returns the exit status, or 128 +
 * signal number if it died by a signal, or -1 if it had to be killed. */
int sys_stop(pid_t pid, double timeout_s);
/* sys_stop while lcm's subscriptions keep being handled until the process has exited: whatever
 * axybd publishes before it exits is heard (a solve that ends at the stop is published and
 * written to calibration.json in one step, so the last message heard is the file's). */
int sys_stop_listening(lcm_t *lcm, pid_t pid, double timeout_s);
/* Waits up to timeout_s for the process to exit by itself; same return values as sys_stop, or
 * -2 if it is still running. */
int sys_wait(pid_t pid, double timeout_s);
/* Prints the tail of a log file to stdout (for failures). */
void sys_dump(const char *log_path);

/* The listener. */
typedef struct sys_calibration {
    int received; /* calibrations received */
    int status;   /* of the last one */
    int num_pairs;
    char method[16];
    axyb_transform tool, base;
    double rms_position, rms_rotation;
    int num_residuals;
    char diagnostics[256];
} sys_calibration;

typedef struct sys_status {
    int received;
    char state[32];
    int pairs, stations_rejected;
    char last_rejection[160];
    long long invalid, undecodable, dropped;
    long long interleaved, unauthenticated, refused_commands;
    char last_error[512];
} sys_status;

typedef struct sys_listener {
    lcm_t *lcm;
    void *sub_cal, *sub_status; /* generated subscriptions, freed by sys_unlisten */
    sys_calibration cal;
    sys_status status;
} sys_listener;

int sys_listen(sys_listener *l, const char *url);
/* Handles messages for up to timeout_s, returning early once a calibration with at least
 * min_pairs pairs has arrived (min_pairs <= 0: never early). */
void sys_pump(sys_listener *l, double timeout_s, int min_pairs);
void sys_unlisten(sys_listener *l);

/* Position (length unit) and rotation (deg) errors of a transform against the truth. */
void sys_errors(const axyb_transform *est, const axyb_transform *truth, double *pos,
                double *rot_deg);

#endif
