/* axyb — drift watch: is a new station consistent with a calibration, and if a run of stations
 * is not, which side moved (BASE, TOOL or both) and by how much.
 *
 * A station i (A_i, B_i) is predicted by the calibration as A_pred = BASE B_i TOOL. Its residual
 * r = [Log(R_A R_pred^T); t_A - t_pred] (world axes, as in solve.h) has, under "nothing moved",
 * covariance S = diag(sigma_rot^2 I3, sigma_pos^2 I3) + J C J^T: the pair's own noise (the
 * solve's per-component sigmas, or the pair's sigma_rot/sigma_pos when nonzero) plus the
 * calibration's uncertainty (C = axyb_result.covariance, J the 6x12 Jacobian of r in C's
 * parameter order). The statistic T = r^T S^-1 r is chi-square with 6 degrees of freedom when
 * the sigmas are known. When they were estimated from the calibration's own pairs (two variance
 * components, each with redundancy noise_dof: about 3 m - 6 for m pairs), S scales with the
 * estimates, and T is instead the sum of two independent 3 F(3, noise_dof), its rotation and its
 * position part (Hotelling's prediction test, per component): with a handful of pairs its tail
 * is much heavier than the chi-square's, and a chi-square threshold would raise the false-alarm
 * rate well above alpha. The test fails when P(T >= t) < alpha.
 *
 * The explanation fits three hypotheses to the failing stations, each weighted by its S:
 * BASE' (a world-frame change E: BASE' = E BASE, i.e. the tracker moved by E^-1), TOOL' (a
 * tool-frame change F: TOOL' = TOOL F), and both (the least change of both that explains them,
 * minimum norm when the stations cannot determine both). Each fit's residual statistic has
 * 6k - 6 (one side) or max(6k - 12, 0) (both) degrees of freedom, half rotation, half
 * position, distributed as above. */
#ifndef AXYB_DRIFT_H
#define AXYB_DRIFT_H

#include <stddef.h>

#include "axyb/solve.h"
#include "axyb/status.h"
#include "axyb/transform.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct axyb_drift_options {
    double alpha;     /* false-alarm probability per station, in (0, 1) */
    double sigma_rot; /* rad, the pairs' noise when a pair has none (0: the calibration's) */
    double sigma_pos; /* length unit, likewise */
    int noise_dof;    /* redundancy of each estimated sigma (~3 m - 6); 0 = the sigmas are known */
} axyb_drift_options;

typedef struct axyb_drift_test_result {
    double statistic;   /* T = r^T S^-1 r */
    double threshold;   /* T at which P(T >= t) = alpha */
    double p_value;     /* P(T >= statistic) under "nothing moved" */
    int failed;         /* p_value < alpha */
    double residual[6]; /* r: rotation (rad, world axes), position (length unit, world axes) */
    double std[6];      /* sqrt(diag S) */
} axyb_drift_test_result;

/* cal: a calibration with has_covariance (ml/auto). Returns AXYB_EINVAL for a calibration without
 * covariance, a bad alpha or noise; AXYB_EINPUT for a non-finite or invalid pair. */
axyb_status axyb_drift_test(const axyb_result *cal, const axyb_pair *pair,
                            const axyb_drift_options *opt, axyb_drift_test_result *out,
                            axyb_error *err);

typedef enum axyb_drift_side {
    AXYB_DRIFT_NONE = 0, /* the stations fit the calibration */
    AXYB_DRIFT_BASE = 1, /* a world-frame change explains them: tracker or robot base moved */
    AXYB_DRIFT_TOOL = 2, /* a tool-frame change explains them */
    AXYB_DRIFT_BOTH = 3  /* neither alone does */
} axyb_drift_side;

/* "none", "BASE", "TOOL", "BASE and TOOL". */
const char *axyb_drift_side_name(axyb_drift_side side);

typedef struct axyb_drift_fit {
    double statistic; /* whitened residual sum of squares after the fit */
    int dof;
    double p_value;                /* P(stat >= statistic) if the hypothesis holds; 1 at 0 dof */
    axyb_transform base_in_world;  /* the fitted BASE (unchanged for the tool hypothesis) */
    axyb_transform tool_in_flange; /* the fitted TOOL (unchanged for the base hypothesis) */
    double base_move_pos, base_move_rot; /* |t|, angle (rad) of E = BASE' BASE^-1 */
    double tool_move_pos, tool_move_rot; /* |t|, angle (rad) of F = TOOL^-1 TOOL' */
} axyb_drift_fit;

typedef struct axyb_drift_explanation {
    axyb_drift_side side;
    int distinct; /* 1: the other single side is rejected at alpha (the stations tell them apart) */
    axyb_drift_fit base, tool, both;
    double before;     /* the statistic of the stations against the calibration unchanged */
    char summary[256]; /* e.g. "BASE moved: 1.00 mm, 0.100 deg (TOOL alone: p 1e-30)" */
} axyb_drift_explanation;

/* k >= 1 stations that failed the test. */
axyb_status axyb_drift_explain(const axyb_result *cal, const axyb_pair *pairs, size_t k,
                               const axyb_drift_options *opt, axyb_drift_explanation *out,
                               axyb_error *err);

/* Distributions behind the tests, for the caller's thresholds and for tests: the upper tail
 * P(X >= x) and the quantile x with P(X >= x) = q (0 < q < 1) of chi-square with dof degrees of
 * freedom and of F(d1, d2). Regularised incomplete gamma and beta functions (series and
 * continued fractions, Numerical Recipes' forms), inverted by bisection to 1e-12 relative. */
double axyb_chi2_sf(double x, double dof);
double axyb_chi2_isf(double q, double dof);
double axyb_f_sf(double x, double d1, double d2);
double axyb_f_isf(double q, double d1, double d2);

#ifdef __cplusplus
}
#endif

#endif
