/* axybd — the solve policy: after each new pair, once axyb_check says the pairs determine X and
 * Y (and there are at least min_pairs), solve with the configured method and keep the result for
 * publishing (publish.c builds the axyb_calibration_t from policy_get_result) and for
 * calibration.json. With [solve] kinematics and at least kinematics_min_pairs pairs, the robot's
 * geometry is calibrated too (axyb_kinematics_solve, from the BASE/TOOL solve of the same run):
 * its BASE/TOOL become the good result; when it fails, the run's BASE/TOOL solve does. */
#ifndef AXYBD_POLICY_H
#define AXYBD_POLICY_H

#include <stddef.h>
#include <stdint.h>

#include "axyb/kinematics.h"
#include "axyb/solve.h"
#include "config.h"
#include "store.h"

typedef enum policy_outcome {
    POLICY_NOT_READY = 0, /* too few pairs, or they do not determine X and Y yet */
    POLICY_SOLVED = 1,
    POLICY_FAILED = 2 /* the solve failed: the message says why, the last good result stands */
} policy_outcome;

typedef struct policy policy;

policy *policy_create(void);
void policy_destroy(policy *p);
/* Method, noise, robust flag, min_pairs and the robot model (B_i = FK(q_i)). 0 or -1. */
int policy_configure(policy *p, const config *cfg, char *err, size_t err_len);
/* The config line an error of policy_configure is about (the key its "[section] key" names), 0
 * when the key was not written (a default). */
int policy_error_line(const config *cfg, const char *err);

/* Checks and, when determined, solves the store's pairs. msg: one log line. */
policy_outcome policy_run(policy *p, const store *st, char *msg, size_t msg_len);

/* The last run and the last good solve, for the calibration message (publish.c); the pointers
 * refer into p and are valid until the next run, restore or destroy. */
typedef struct policy_result {
    policy_outcome outcome; /* of the last run */
    axyb_status status;     /* of the last run (AXYB_OK after a restore) */
    const char *diagnostics;
    size_t m;       /* pairs the last run used */
    int calibrated; /* there is a good solve, or a restored calibration */
    int restored;   /* the good poses are restored ones (no residuals, no standard deviations) */
    const axyb_result *good;
    const axyb_residual *good_res; /* good_m residuals of the good solve */
    size_t good_m;
    /* The good solve's kinematic calibration ([solve] kinematics, kinematics_min_pairs pairs):
     * good's X and Y are its BASE/TOOL; NULL when the good solve is BASE/TOOL only. */
    const axyb_kin_result *kin;
    double kin_ms;  /* time of the last kinematic solve (ms) */
    int kin_failed; /* the last run's kinematic solve failed (its BASE/TOOL solve stands) */
} policy_result;
void policy_get_result(const policy *p, policy_result *out);
/* calibration.json of the last successful solve (malloc'd), NULL when there is none. */
char *policy_json(const policy *p);
/* A calibration restored from the state directory at start: the poses failures fall back to. */
void policy_restore(policy *p, const axyb_transform *tool_in_flange,
                    const axyb_transform *base_in_world);
int policy_calibrated(const policy *p);
/* Forgets the good solve and a restored calibration (a drift made them wrong, drift.c): not
 * calibrated until the next successful solve. */
void policy_forget(policy *p);

#endif
