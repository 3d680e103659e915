// libaxyb internals shared between the translation units. Not installed, not C.
#pragma once

#include <cstddef>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "axyb/solve.h"

namespace axyb
{

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using Mat4 = Eigen::Matrix4d;
// Row-major maps over the C structs' storage (rotation matrices are row-major double[9]).
using Mat3RowMap = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>;
using Mat3RowCMap = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>;

// Fills err (may be NULL) and returns status. printf-style message.
axyb_status set_error(axyb_error *err, axyb_status status, int index, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
// Clears err (may be NULL) and returns AXYB_OK.
axyb_status clear_error(axyb_error *err);

struct Prepared; // core.hpp

// solve.cpp: one linear method (zhuang, shah, li) on pairs that axyb_solve already validated and
// checked; fills X, Y, residuals, RMS and the method's part of result->diag. prep (may be NULL):
// what prepare_pairs computed (quaternions, sum R_A), reused instead of recomputed; with it, the
// residuals take the quaternion route (residuals_quat in solve.cpp).
axyb_status solve_linear(axyb_method method, const axyb_pair *pairs, std::size_t m,
                         const axyb_options *opt, axyb_result *result, axyb_residual *residuals,
                         axyb_error *err, const Prepared *prep = nullptr);

// refine.cpp: methods ml and auto: best linear estimate by residual, then maximum-likelihood
// refinement with covariance (issue 3). Same contract as solve_linear.
axyb_status solve_refined(const axyb_pair *pairs, std::size_t m, const axyb_options *opt,
                          axyb_result *result, axyb_residual *residuals, axyb_error *err);

} // namespace axyb
