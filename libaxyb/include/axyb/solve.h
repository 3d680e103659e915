/* axyb — solving A_i X = Y B_i for X and Y.
 *
 * A_i = T_world_tool (tracker), B_i = T_base_flange (forward kinematics),
 * X = T_tool_flange = TOOL^-1, Y = T_world_base = BASE. Both sides are T_world_flange.
 *
 * The library never prints, aborts or exits and keeps no state between calls. Memory for the
 * per-pair output is the caller's (m entries). */
#ifndef AXYB_SOLVE_H
#define AXYB_SOLVE_H

#include <stddef.h>

#include "axyb/status.h"
#include "axyb/transform.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum axyb_method {
    AXYB_METHOD_AUTO = 0, /* best linear estimate by residual, then ml refinement */
    AXYB_METHOD_ML,       /* maximum-likelihood refinement from the best linear estimate */
    AXYB_METHOD_ZHUANG,   /* Zhuang, Roth, Sudhakar 1994: quaternions, eqs. (22)-(24), (32) */
    AXYB_METHOD_SHAH,     /* Shah 2013: Kronecker product */
    AXYB_METHOD_LI /* Li, Wang, Wu 2010: dual quaternion / Kronecker, joint rotation+position */
} axyb_method;

/* "auto", "ml", "zhuang", "shah", "li". */
const char *axyb_method_name(axyb_method method);
axyb_status axyb_method_from_name(const char *name, axyb_method *out, axyb_error *err);

typedef struct axyb_pair {
    axyb_transform A; /* T_world_tool, measured */
    axyb_transform B; /* T_base_flange, from forward kinematics */
    /* Optional per-pair noise of A (e.g. from the tracker's own error estimate): standard
     * deviations of rotation (rad) and position (length unit); 0 = use the global value. */
    double sigma_rot;
    double sigma_pos;
} axyb_pair;

typedef struct axyb_options {
    axyb_method method;
    double tol;         /* input validation tolerance (AXYB_ROT_TOL by default) */
    double sigma_rot;   /* known rotation noise (rad) of A; 0 = estimate from the data */
    double sigma_pos;   /* known position noise of A; 0 = estimate from the data */
    int robust;         /* ml/auto: robust loss and gross-outlier rejection (default 1) */
    int max_iterations; /* ml/auto: LM iteration cap (default 100) */
    int covariance;     /* ml/auto: compute the covariance (default 1) */
} axyb_options;

void axyb_options_default(axyb_options *opt);

/* Degeneracy conditions (the paper's uniqueness theorems); bit flags. */
#define AXYB_DEGEN_TOO_FEW_PAIRS (1u << 0) /* m < 3 (Thm 3.1) */
#define AXYB_DEGEN_SAME_AXIS     (1u << 1) /* all relative rotation axes (anti)parallel (Thm 3.2) */
#define AXYB_DEGEN_NO_ROTATION   (1u << 2) /* relative rotations all ~0: rotations not distinct */
#define AXYB_DEGEN_HALF_TURN     (1u << 3) /* relative angles only 0 or pi (Thm 3.2) */
#define AXYB_DEGEN_REPEATED      (1u << 4) /* fewer than 3 distinct rotations (Thm 3.3) */
#define AXYB_DEGEN_ROT_RANK      (1u << 5) /* rotation system numerically rank deficient */
#define AXYB_DEGEN_POS_RANK      (1u << 6) /* position system (32) numerically rank deficient */

/* Warnings: the answer stands, but a user should know. */
#define AXYB_WARN_NEAR_DEGENERATE (1u << 0) /* a condition number is large */
#define AXYB_WARN_FRAME_CHANGE    (1u << 1) /* zhuang: near (21); solved in a changed frame */
#define AXYB_WARN_OUTLIERS        (1u << 2) /* robust mode rejected pairs */

typedef struct axyb_diagnostics {
    unsigned degenerate; /* AXYB_DEGEN_* that hold; nonzero iff the solve returned EDEGENERATE */
    unsigned warnings;   /* AXYB_WARN_* */
    int pairs;
    int distinct_rotations; /* pairs whose A rotations differ pairwise by > 1e-6 rad */
    double max_axis_spread; /* rad, largest angle between two relative rotation axes (0..pi/2) */
    double min_rel_angle;   /* rad, smallest/largest relative rotation angle beta_i */
    double max_rel_angle;
    double rot_sv_min; /* smallest / largest singular value of the method's rotation system */
    double rot_sv_max;
    double rot_cond;   /* rot_sv_max / rot_sv_min (inf when singular) */
    double pos_sv_min; /* the same for the position system F of (32) */
    double pos_sv_max;
    double pos_cond;
    double min_abs_a0; /* zhuang: smallest |a0| used, and |y0| of the solution (eq. 20-21) */
    double abs_y0;
    char summary[256]; /* one line; names the failing condition when degenerate */
} axyb_diagnostics;

/* Per-pair residual of the solution: the measured A_i against the predicted Y B_i X^-1, both
 * T_world_tool, i.e. in the tracker frame where the measurement noise lives. */
#define AXYB_OUTLIER_ROTATION (1u << 0)
#define AXYB_OUTLIER_POSITION (1u << 1)
typedef struct axyb_residual {
    double position;  /* |t_pred - t_meas|, length unit */
    double rotation;  /* angle of R_pred^T R_meas, rad */
    unsigned outlier; /* 0, or AXYB_OUTLIER_* saying why the pair was rejected */
} axyb_residual;

typedef struct axyb_result {
    axyb_method method;  /* the method that produced X and Y (auto and ml name the one refined) */
    axyb_method initial; /* ml/auto: the linear method the refinement started from */
    axyb_transform X;    /* T_tool_flange = TOOL^-1 */
    axyb_transform Y;    /* T_world_base  = BASE */
    double rms_position; /* over inlier pairs */
    double rms_rotation; /* rad */
    int outliers;
    axyb_diagnostics diag;
    /* Refinement (ml/auto); zero otherwise. */
    int refined;
    int iterations;
    double sigma_rot; /* rad, the noise used: given or estimated */
    double sigma_pos;
    /* Covariance of (TOOL, BASE) = (X^-1, Y), 12x12 row-major, parameter order
     * [tool_in_flange rot(3), tool_in_flange trans(3), base_in_world rot(3), base_in_world
     * trans(3)] with R = Exp(d_rot) R_hat (perturbation in the parent frame) and t = t_hat +
     * d_trans. */
    int has_covariance;
    double covariance[144];
    double std_tool_rot[3]; /* rad, about the flange frame's axes */
    double std_tool_pos[3]; /* length unit, along the flange frame's axes */
    double std_base_rot[3]; /* rad, about the world frame's axes */
    double std_base_pos[3]; /* length unit, along the world frame's axes */
} axyb_result;

/* Validates every pair, checks the uniqueness conditions, solves, computes residuals.
 * residuals: NULL or m entries. Returns AXYB_EDEGENERATE (result->diag says which condition)
 * when the data cannot determine X and Y; AXYB_EINPUT naming the pair for bad input: a
 * non-finite entry, a rotation that is not orthonormal with det +1 within opt->tol, a bad sigma,
 * or a length (translation component, sigma) beyond what the solvers' sums of squares can hold
 * in double precision for m pairs (L = (DBL_MAX / (2^64 m))^(1/4): ~4e71 at m = 30), or a nonzero
 * sigma below 1/L (its weight 1/sigma^2 would overflow); AXYB_EINVAL for option sigmas outside
 * {0} U [1/L, L]. A success never carries a non-finite field (X, Y, residuals, RMS, noise,
 * covariance, std), nor an absurd one: when |X.t|, |Y.t|, rms_position or (refined) sigma_pos
 * exceeds 1000 times the data's robust length scale S = max(median |A_i.t|, median |B_i.t|),
 * the result is AXYB_EINPUT naming the pair with the largest translation coordinate (the
 * likeliest cause; the linear methods zhuang, shah and li have no outlier handling, so one huge
 * translation reaches their answer, while ml and auto set such a pair aside and succeed).
 * Every length of a sound answer is of the order of S in any unit (|Y.t| <= |A.t| + |X.t| +
 * |B.t|), so the rule refuses no real cell. Nor is an answer whose rms_position reaches S
 * itself (its residuals, of the order of the noise in a sound answer, are as large as the cell:
 * a smaller outlier that pulled a linear solve off, 1e6 mm among poses of 1 m); that
 * AXYB_EINPUT names the pair with the largest position residual (among the pairs kept). */
axyb_status axyb_solve(const axyb_pair *pairs, size_t m, const axyb_options *opt,
                       axyb_result *result, axyb_residual *residuals, axyb_error *err);

/* The uniqueness checks alone (no solve): fills diag, returns AXYB_OK or AXYB_EDEGENERATE. The
 * daemon uses it to decide when its pairs determine X and Y. */
axyb_status axyb_check(const axyb_pair *pairs, size_t m, double tol, axyb_diagnostics *diag,
                       axyb_error *err);

/* Residuals of a given X, Y against pairs (see axyb_residual). */
axyb_status axyb_residuals(const axyb_pair *pairs, size_t m, const axyb_transform *X,
                           const axyb_transform *Y, axyb_residual *residuals, double *rms_position,
                           double *rms_rotation, axyb_error *err);

/* Predicted 1-sigma position uncertainty (along world axes) of the tool point at flange pose B,
 * from result->covariance. Needs has_covariance. */
axyb_status axyb_predict_tool_std(const axyb_result *result, const axyb_transform *B,
                                  double std_pos[3], axyb_error *err);

#ifdef __cplusplus
}
#endif

#endif
