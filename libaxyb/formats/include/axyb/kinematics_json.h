/* axyb formats — the JSON of a kinematic calibration (axyb-solve --kinematics): the calibration
 * JSON of axyb_calibration_json (X, Y, tool_in_flange, base_in_world of the kinematic solve,
 * residuals, the start's diagnostics, noise) plus "kinematics":
 *   {convention, data, parameters: [{joint, name, unit, nominal, estimate, std,
 *    status: "identified"|"fixed", reason}], count, identified, observability, condition,
 *    cross_validation: {folds, position, orientation_deg}}
 * Parameter values keep the API's units: radians for angles (unit "rad"), the data's length unit
 * (unit "length"). joint is 1..N for a joint's parameter, null for tip, BASE and TOOL. */
#ifndef AXYB_KINEMATICS_JSON_H
#define AXYB_KINEMATICS_JSON_H

#include <stddef.h>

#include "axyb/axyb.h"

#ifdef __cplusplus
extern "C" {
#endif

/* covariance: NULL or the count x count matrix of axyb_kinematics_solve (gives the std and
 * 12x12 covariance of TOOL and BASE for pose data). residuals, lines: NULL or m entries. Returns
 * a malloc'd string (the caller frees it) or NULL when out of memory. */
char *axyb_kinematics_json(const axyb_kin_result *kin, const double *covariance,
                           const axyb_residual *residuals, size_t m, const int *lines);

/* The robot model a calibration JSON's BASE and TOOL belong to. A kinematic calibration's BASE and
 * TOOL are only right with its calibrated geometry: with the nominal model they are off by the
 * robot's own error (mm on a real arm), so the two must never be combined by mistake.
 *   text, len: a calibration JSON (what axyb-solve prints, the daemon's calibration.json).
 *   model:     the model the user gives.
 * Without a "kinematics" object the calibration is BASE/TOOL on the user's model: *out = *model,
 * *applied = 0. With one, model must be one of:
 *   - the calibration's nominal model: every DH value and chain translation of the block equals
 *     its "nominal" (to 1e-9 relative). *out = model with the block's estimates applied (DH values
 *     and translations set; chain rotations R = Exp(r) R_nominal, r the block's origin_r* / tip_r*
 *     estimate, as axyb_kinematics_solve reports them), *applied = 1;
 *   - the calibrated model itself (the model.ini / OUT.urdf written with the calibration): every
 *     value equals its "estimate". *out = *model, *applied = 0.
 * The nominal test comes first, so a block whose estimates equal its nominals is applied (a no-op
 * for DH values; a chain's rotation corrections are applied then).
 * Errors: AXYB_EPARSE (not JSON, a malformed block), AXYB_EINPUT (the block is of another model:
 * the message names the first parameter that is neither, with the three values), AXYB_EINVAL. */
axyb_status axyb_kinematics_json_model(const char *text, size_t len, const axyb_robot_model *model,
                                       axyb_robot_model *out, int *applied, axyb_error *err);

#ifdef __cplusplus
}
#endif

#endif
