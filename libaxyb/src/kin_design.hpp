// The kinematic calibration's parameters, Jacobian and identifiability test (kinematics.cpp)
// seen from the pose planner (plan.cpp): one implementation of both, so a plan is made for
// exactly the parameters axyb_kinematics_solve will estimate. Not installed, not C.
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "axyb/fk.h"
#include "axyb/status.h"
#include "se3.hpp"

namespace axyb
{

struct KinDesign {
    // Parameters: the 12 of (TOOL, BASE) in solve.h's order and perturbation convention, then the
    // model corrections identifiable from the pool (kinematics.h, default axyb_kin_options).
    int params = 0;
    // Unweighted 6 x params residual Jacobian at zero residual (A = BASE FK(q) TOOL) of every
    // pool configuration, then every extra configuration; rows [rotation; position].
    std::vector<Eigen::Matrix<double, 6, Eigen::Dynamic>> J;
};

// pool: count rows of model.joints values (the identifiability test runs on them, with noise
// sigma_rot, sigma_pos); extra: extra_count rows (e.g. a workspace sample) that only get their
// Jacobian. AXYB_EDEGENERATE (named) when the pool does not determine BASE and TOOL.
axyb_status kin_design(const axyb_robot_model &model, const Pose &base, const Pose &tool,
                       const double *pool, std::size_t count, const double *extra,
                       std::size_t extra_count, double sigma_rot, double sigma_pos, KinDesign *out,
                       axyb_error *err);

} // namespace axyb
