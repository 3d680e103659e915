/* libaxyb private: the refinement stage of methods ml/auto on its own, from a given start.
 * Not installed. C-callable so the C benchmark (bench/refine) can time refinement + covariance
 * without the linear starts. Same output contract as axyb_solve. */
#ifndef AXYB_REFINE_H
#define AXYB_REFINE_H

#include <stddef.h>

#include "axyb/solve.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Refines X0, Y0 (X = T_tool_flange, Y = T_world_base) on pairs already validated and checked:
 * robust classification (opt->robust), variance components (unless opt gives sigmas), LM on
 * SE(3) x SE(3), covariance (opt->covariance). result->initial is left as the caller set it. */
axyb_status axyb_refine_from(const axyb_pair *pairs, size_t m, const axyb_options *opt,
                             const axyb_transform *X0, const axyb_transform *Y0,
                             axyb_result *result, axyb_residual *residuals, axyb_error *err);

#ifdef __cplusplus
}
#endif

#endif
