// Forward kinematics from Denavit-Hartenberg tables (fk.h): B = A_1 ... A_n = T_base_flange,
// eq. (4) of the paper, the last row being the FLANGE row.
#include <cmath>
#include <cstring>

#include "axyb/fk.h"
#include "core.hpp"

using namespace axyb;

namespace
{

constexpr double kDeg = M_PI / 180.0;

Pose rot_z(double th)
{
    Pose p;
    p.R = Eigen::AngleAxisd(th, Vec3::UnitZ()).toRotationMatrix();
    return p;
}

Pose rot_x(double al)
{
    Pose p;
    p.R = Eigen::AngleAxisd(al, Vec3::UnitX()).toRotationMatrix();
    return p;
}

Pose trans(double x, double y, double z)
{
    Pose p;
    p.t = Vec3(x, y, z);
    return p;
}

// Standard DH: A = Rz(theta) Tz(d) Tx(a) Rx(alpha), written out (the closed form of that product).
Pose link_standard(double th, double d, double a, double al)
{
    const double ct = std::cos(th), st = std::sin(th), ca = std::cos(al), sa = std::sin(al);
    Pose p;
    p.R << ct, -st * ca, st * sa, //
        st, ct * ca, -ct * sa,    //
        0.0, sa, ca;
    p.t = Vec3(a * ct, a * st, d);
    return p;
}

// Modified DH (Craig): A = Rx(alpha_{j-1}) Tx(a_{j-1}) Rz(theta_j) Tz(d_j).
Pose link_modified(double th, double d, double a, double al)
{
    return rot_x(al) * trans(a, 0.0, 0.0) * rot_z(th) * trans(0.0, 0.0, d);
}

} // namespace

extern "C" {

axyb_status axyb_model_builtin(const char *name, axyb_robot_model *out, axyb_error *err)
{
    if (name == nullptr || out == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "axyb_model_builtin: NULL argument");
    if (std::strcmp(name, "puma560") != 0)
        return set_error(err, AXYB_EINVAL, -1,
                         "unknown built-in robot model '%.64s' (known: puma560)", name);
    // Table I of the paper, columns theta_i (deg, the joint offsets at the home position), d_i
    // (mm), alpha_i (deg), a_i (mm); rows 1-5 and the FLANGE row as joint 6. Standard DH.
    static const double table[6][4] = {{90.0, 0.0, -90.0, 0.0},   {0.0, 149.09, 0.0, 431.8},
                                       {90.0, 0.0, 90.0, -20.32}, {0.0, 433.07, -90.0, 0.0},
                                       {0.0, 0.0, 90.0, 0.0},     {0.0, 56.25, 0.0, 0.0}};
    std::memset(out, 0, sizeof *out);
    std::snprintf(out->name, sizeof out->name, "puma560");
    out->convention = AXYB_DH_STANDARD;
    out->joints = 6;
    for (int j = 0; j < 6; ++j) {
        out->link[j].type = AXYB_JOINT_REVOLUTE;
        out->link[j].theta = table[j][0] * kDeg;
        out->link[j].d = table[j][1];
        out->link[j].alpha = table[j][2] * kDeg;
        out->link[j].a = table[j][3];
    }
    return clear_error(err);
}

axyb_status axyb_model_validate(const axyb_robot_model *model, axyb_error *err)
{
    if (model == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "axyb_model_validate: NULL model");
    const long conv = enum_value(model->convention);
    if (conv != AXYB_DH_STANDARD && conv != AXYB_DH_MODIFIED)
        return set_error(err, AXYB_EINVAL, -1, "robot model: unknown DH convention %ld", conv);
    if (model->joints < 1 || model->joints > AXYB_MAX_JOINTS)
        return set_error(err, AXYB_EINVAL, -1, "robot model: %d joints, must be 1..%d",
                         model->joints, AXYB_MAX_JOINTS);
    for (int j = 0; j < model->joints; ++j) {
        const axyb_dh_link &l = model->link[j];
        const long type = enum_value(l.type);
        if (type != AXYB_JOINT_REVOLUTE && type != AXYB_JOINT_PRISMATIC)
            return set_error(err, AXYB_EINVAL, j, "robot model: joint %d has unknown type %ld",
                             j + 1, type);
        const double v[4] = {l.theta, l.d, l.a, l.alpha};
        static const char *const names[4] = {"theta", "d", "a", "alpha"};
        for (int k = 0; k < 4; ++k)
            if (!std::isfinite(v[k]))
                return set_error(err, AXYB_EINPUT, j, "robot model: joint %d %s is not finite (%g)",
                                 j + 1, names[k], v[k]);
    }
    return clear_error(err);
}

axyb_status axyb_fk(const axyb_robot_model *model, const double *q, size_t n, axyb_transform *out,
                    axyb_error *err)
{
    if (model == nullptr || q == nullptr || out == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "axyb_fk: NULL argument");
    axyb_status s = axyb_model_validate(model, err);
    if (s != AXYB_OK)
        return s;
    if (n != (size_t)model->joints)
        return set_error(err, AXYB_EINVAL, -1, "axyb_fk: %zu joint values for a %d-joint model", n,
                         model->joints);
    Pose B;
    for (int j = 0; j < model->joints; ++j) {
        const axyb_dh_link &l = model->link[j];
        if (!std::isfinite(q[j]))
            return set_error(err, AXYB_EINPUT, j, "joint %d value is not finite (%g)", j + 1, q[j]);
        double th = l.theta, d = l.d;
        if (l.type == AXYB_JOINT_REVOLUTE)
            th += q[j];
        else
            d += q[j];
        B = B * (model->convention == AXYB_DH_STANDARD ? link_standard(th, d, l.a, l.alpha)
                                                       : link_modified(th, d, l.a, l.alpha));
    }
    pose_to(B, out);
    return clear_error(err);
}

} // extern "C"
