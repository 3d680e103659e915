/* axyb — forward kinematics from Denavit-Hartenberg tables.
 *
 * Standard DH (the paper's Table I): A_j = Rz(theta_j) Tz(d_j) Tx(a_j) Rx(alpha_j).
 * Modified DH (Craig):               A_j = Rx(alpha_{j-1}) Tx(a_{j-1}) Rz(theta_j) Tz(d_j),
 * where each row stores (alpha, a) of the preceding axis, so the row layout is the same.
 * theta_j = q_j + theta_offset_j for a revolute joint; d_j = q_j + d_offset_j for a prismatic one.
 * B = A_1 ... A_n = T_base_flange (eq. 4): the last row is the FLANGE row. */
#ifndef AXYB_FK_H
#define AXYB_FK_H

#include <stddef.h>

#include "axyb/status.h"
#include "axyb/transform.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AXYB_MAX_JOINTS 16

typedef enum axyb_dh_convention { AXYB_DH_STANDARD = 0, AXYB_DH_MODIFIED = 1 } axyb_dh_convention;
typedef enum axyb_joint_type { AXYB_JOINT_REVOLUTE = 0, AXYB_JOINT_PRISMATIC = 1 } axyb_joint_type;

typedef struct axyb_dh_link {
    axyb_joint_type type;
    double theta; /* rad: offset for revolute joints, fixed angle for prismatic */
    double d;     /* length: fixed for revolute joints, offset for prismatic */
    double a;     /* length */
    double alpha; /* rad */
} axyb_dh_link;

typedef struct axyb_robot_model {
    char name[32];
    axyb_dh_convention convention;
    int joints; /* 1..AXYB_MAX_JOINTS */
    axyb_dh_link link[AXYB_MAX_JOINTS];
} axyb_robot_model;

/* Built-in models by name: "puma560" (Table I with its FLANGE row as joint 6). */
axyb_status axyb_model_builtin(const char *name, axyb_robot_model *out, axyb_error *err);
/* Finite parameters, 1..16 joints. */
axyb_status axyb_model_validate(const axyb_robot_model *model, axyb_error *err);
/* B = T_base_flange for joint values q[0..n-1] (n must equal model->joints). */
axyb_status axyb_fk(const axyb_robot_model *model, const double *q, size_t n, axyb_transform *out,
                    axyb_error *err);

#ifdef __cplusplus
}
#endif

#endif
