/* axyb — pose planning (issue 12): which joint configurations to calibrate at.
 *
 * Optimal experimental design on the Fisher information of the maximum-likelihood problem of
 * solve.h (methods ml/auto): a pair at joint configuration q with B = FK(q) predicts the tool
 * pose A = BASE B TOOL; its residual r = [Log(R_A R_pred^T); t_A - t_pred] (tracker frame) has
 * the Jacobian J(q) over the 12 parameters of (TOOL, BASE) in axyb_result.covariance's order and
 * perturbation convention (refine.hpp), and with A's noise W = diag(sigma_rot^-2 I3,
 * sigma_pos^-2 I3) the pair contributes J^T W J (rank <= 6) to the information N; N^-1 is the
 * covariance the solve reports. The information depends on BASE and TOOL: planning needs an
 * estimate of them (a previous calibration, or a rough guess: the design changes little with it,
 * bench/plan measures how little).
 *
 * Criteria over a selected set S:
 *  - D-optimal: maximise log det N(S) (the volume of the confidence ellipsoid of all parameters;
 *    unit-free, so rotation and length parameters need no weighting);
 *  - I-optimal: minimise the mean over a workspace sample w of the tool point's predicted position
 *    variance trace(G_w N(S)^-1 G_w^T), G_w the 3 x p tangent map of the tool point (TOOL's
 *    origin in the world) at w: what a user sees as the calibrated cell's error.
 * The predicted "1-sigma tool-point position error" at w is sqrt(trace(G_w C G_w^T)) (the RMS
 * length of the position error vector: the root-sum-square of axyb_predict_tool_std's three
 * per-axis values); std_max / std_rms are its maximum and root-mean-square over the sample.
 *
 * With kinematics the parameters are (TOOL, BASE) followed by the robot model's corrections that
 * are identifiable from the whole candidate pool, as kinematics.h defines them (same Jacobian,
 * same identifiability test, default axyb_kin_options); the predicted tool-point error then
 * includes the model's uncertainty.
 *
 * Like the rest of libaxyb: no printing, no state between calls, status codes returned; joint
 * configurations are rows of model->joints doubles (rad or length unit). */
#ifndef AXYB_PLAN_H
#define AXYB_PLAN_H

#include <stddef.h>
#include <stdint.h>

#include "axyb/fk.h"
#include "axyb/status.h"
#include "axyb/transform.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum axyb_plan_criterion {
    AXYB_PLAN_D_OPTIMAL = 0, /* maximise log det of the information */
    AXYB_PLAN_I_OPTIMAL = 1  /* minimise the mean predicted tool-point variance over a workspace */
} axyb_plan_criterion;

typedef struct axyb_plan_options {
    axyb_plan_criterion criterion; /* default AXYB_PLAN_D_OPTIMAL */
    /* Noise of A: rotation (rad) and position (length unit) standard deviations, > 0. Defaults:
     * Table II's level 1, 0.01 deg / sqrt(3) and 0.1 / sqrt(3) (mm; scale it for other units). */
    double sigma_rot, sigma_pos;
    /* axyb_plan_select: also the identifiable kinematic parameters (default 0). */
    int kinematics;
    /* axyb_plan_select: passes of the exchange after the greedy selection; each pass tries, for
     * every selected configuration, the candidate that improves the criterion most in its place,
     * and stops early when a pass changes nothing (default 4; 0 = greedy only). */
    int exchange_passes;
    /* 2-opt passes on the visiting order (default 50; 0 = nearest neighbour only). */
    int order_passes;
    /* The seed of a sampled pool, for callers that draw one with axyb_plan_sample (default 1);
     * the selection itself is deterministic (ties go to the lower index) and does not use it. */
    uint64_t seed;
} axyb_plan_options;

void axyb_plan_options_default(axyb_plan_options *opt);

/* Fisher information (12x12, row-major) of one pair at joint configuration q (model->joints
 * values) about (TOOL, BASE) in solve.h's 12-parameter order and perturbation convention
 * (axyb_result.covariance), with A's noise sigma_rot (rad) and sigma_pos (length unit), both > 0:
 * J^T W J with J the residual's Jacobian at A = BASE FK(q) TOOL (zero residual). base = BASE =
 * T_world_base, tool = TOOL = T_flange_tool. AXYB_EINVAL for NULL or bad sigmas, AXYB_EINPUT for
 * a non-finite q or pose. */
axyb_status axyb_plan_pair_information(const axyb_robot_model *model, const axyb_transform *base,
                                       const axyb_transform *tool, const double *q,
                                       double sigma_rot, double sigma_pos, double info[144],
                                       axyb_error *err);

/* Predicted 1-sigma tool-point position error (tool point = TOOL's origin; see above) over a
 * workspace sample (count >= 1 rows of model->joints doubles) from a 12x12 row-major (TOOL, BASE)
 * covariance in axyb_result.covariance's convention: the maximum and the root-mean-square over
 * the sample (std_max or std_rms may be NULL). */
axyb_status axyb_plan_tool_std(const axyb_robot_model *model, const axyb_transform *base,
                               const axyb_transform *tool, const double cov[144],
                               const double *workspace, size_t count, double *std_max,
                               double *std_rms, axyb_error *err);

/* The next station (the live guidance): of count >= 1 candidates, the one whose pair, added to a
 * calibration with (TOOL, BASE) covariance cov (12x12, e.g. axyb_result.covariance), improves
 * opt->criterion most: D-optimal the largest log det(I6 + W^1/2 J C J^T W^1/2) (the information
 * gain), I-optimal the smallest mean predicted variance over the workspace (wcount >= 1 rows).
 * Rank-6 Woodbury updates of cov, so the cost is O(count + wcount) small matrix products (no
 * 12x12 inverse per candidate). sigma_rot, sigma_pos: the new pair's noise (> 0; e.g. the solve's
 * result.sigma_rot/sigma_pos). best: the candidate's index; std_max_after, std_rms_after (may be
 * NULL): the predicted tool-point error over the workspace after it. opt may be NULL (defaults);
 * opt->kinematics is ignored (the covariance is of TOOL and BASE only). AXYB_EINPUT when cov is
 * not symmetric positive definite. */
axyb_status axyb_plan_next(const axyb_robot_model *model, const axyb_transform *base,
                           const axyb_transform *tool, const double cov[144], double sigma_rot,
                           double sigma_pos, const double *candidates, size_t count,
                           const double *workspace, size_t wcount, const axyb_plan_options *opt,
                           size_t *best, double *std_max_after, double *std_rms_after,
                           axyb_error *err);

/* Selects n of count candidates (rows of model->joints doubles) for a calibration from scratch:
 * greedy selection on opt->criterion (a vanishing ridge makes the first steps well defined), then
 * opt->exchange_passes exchange passes (Fedorov-type: one selected configuration at a time is
 * replaced by the best candidate), with opt->kinematics on the (TOOL, BASE, identifiable model
 * parameters) information. A configuration may be chosen at most once. chosen (n entries):
 * the indices into candidates in a visiting order that keeps joint motion short (nearest
 * neighbour from every start, the shortest path, then opt->order_passes 2-opt passes, on the
 * Euclidean joint distance of the open path). std_max, std_rms (may be NULL): the predicted
 * tool-point error over the workspace (wcount rows) after the n pairs with opt's noise.
 * workspace NULL or wcount 0: the candidates themselves are the workspace sample (also in
 * axyb_plan_next). opt may be NULL (defaults). AXYB_EDEGENERATE, the message naming the condition:
 * n < 3, fewer than 3 candidates with distinct flange rotations, all relative flange rotations
 * about one axis (Thm 3.2 of the paper: BASE and TOOL are then not determined), with kinematics
 * fewer residuals (6 n) than axyb_kinematics_solve needs (as many as all its parameters,
 * axyb_kin_parameter_count, identifiable or not; the PUMA: 37, so 7 pairs), or a selection whose
 * information is singular; AXYB_EINVAL for n > count or bad options; AXYB_EINPUT naming a
 * non-finite candidate. */
axyb_status axyb_plan_select(const axyb_robot_model *model, const axyb_transform *base,
                             const axyb_transform *tool, const double *candidates, size_t count,
                             size_t n, const double *workspace, size_t wcount,
                             const axyb_plan_options *opt, size_t *chosen, double *std_max,
                             double *std_rms, axyb_error *err);

/* count configurations sampled uniformly within the model's joint limits into out (count rows of
 * model->joints doubles), deterministic in seed (the same seed gives the same rows on every
 * platform: a 64-bit generator, no libc rand). AXYB_EINVAL if a joint of the model has no limits
 * (the message names it). */
axyb_status axyb_plan_sample(const axyb_robot_model *model, uint64_t seed, size_t count,
                             double *out, axyb_error *err);

#ifdef __cplusplus
}
#endif

#endif
