/* axybd — live guidance ([guidance]): after every pair and every solve, how good the current
 * calibration is predicted to be at the tool point, whether [guidance] target_std_pos is met, how
 * many stations are still needed, and which configuration of the candidate pool to take next.
 *
 * The predicted 1-sigma tool-point position error at a configuration q is the standard deviation
 * of BASE * FK(q) * TOOL's origin under the calibration's 12x12 (TOOL, BASE) covariance
 * (axyb_result.covariance, first order); "max" and "RMS" are over the workspace sample. The next
 * configuration is the pool's candidate whose pair, added to the Fisher information (the inverse
 * covariance) with the noise the solve estimated, lowers the predicted maximum most (libaxyb's
 * axyb_plan_next). Before the first solve with a covariance the text says what the solve still
 * needs, and the suggestion is the candidate whose flange rotation is farthest from every station
 * taken (the uniqueness conditions want rotations about different axes). */
#ifndef AXYBD_GUIDANCE_H
#define AXYBD_GUIDANCE_H

#include <stddef.h>

#include "axyb/fk.h"
#include "config.h"
#include "policy.h"
#include "store.h"

#define GUIDANCE_MAX_POOL      100000 /* candidates (file rows or samples) */
#define GUIDANCE_MAX_WORKSPACE 10000

typedef struct guidance guidance;

/* What the guidance message and the status carry (guidance_t.lcm). */
typedef struct guidance_report {
    int valid;           /* computed at least once since the start or the last configure */
    int pairs;           /* pairs the prediction is from */
    int have_prediction; /* the calibration has a covariance: the std fields are set */
    double std_max;      /* length unit */
    double std_rms;
    double target;       /* [guidance] target_std_pos; 0 = none */
    int target_met;      /* a target is set and std_max <= target */
    int stations_needed; /* 0 when met, -1 unknown */
    int num_joints;      /* 0 when there is no suggestion */
    double next[AXYB_MAX_JOINTS];
    double next_std_max; /* the predicted std after a station at next (0 when unknown) */
    double next_std_rms;
    char text[240]; /* one line for the operator */
} guidance_report;

guidance *guidance_create(void);
void guidance_destroy(guidance *g);
/* The pool (the candidates file, else samples within the model's joint limits; none for a model
 * without limits) and the workspace sample. 0, or -1 with err naming the file and line. */
int guidance_configure(guidance *g, const config *cfg, char *err, size_t err_len);
/* Recomputes the report from the policy's current result and the store's stations. The cost is
 * what bench/guidance measures (<= 5 ms per pair). */
void guidance_update(guidance *g, const policy_result *r, const store *st, guidance_report *out);
/* Whether guidance is on ([guidance] enabled). */
int guidance_enabled(const guidance *g);

/* A candidates file: CSV with the header q1..qN (N = model->joints), one reachable
 * configuration per line (rad, or length for prismatic joints), each within the model's limits
 * where it has them. *q (malloc'd, n * joints values) and *n, or -1 with err "FILE:LINE: what".
 */
int guidance_read_candidates(const char *path, const axyb_robot_model *model, double **q, size_t *n,
                             char *err, size_t err_len);

#endif
