// Noise handling shared by the maximum-likelihood refinement (refine.cpp) and the kinematic
// calibration (kinematics.cpp): the Huber loss, the gross-outlier threshold and the robust scale
// of 3-D residual norms. Not installed, not C.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include <Eigen/Core>

namespace axyb
{

constexpr double kHuber = 3.0;         // Huber threshold on |r|/sigma of a 3-D residual
constexpr double kReject = 5.0;        // gross outlier: |r|/sigma beyond this (chi_3: p ~ 1e-5)
constexpr double kChi3Median = 1.5382; // median of |r|/sigma for an isotropic 3-D Gaussian

// Huber: weight w = rho'(z)/z and cost 2 rho(z) for the normalised norm z.
inline void huber(double z, double *w, double *cost)
{
    if (z <= kHuber) {
        *w = 1.0;
        *cost = z * z;
    } else {
        *w = kHuber / z;
        *cost = 2.0 * kHuber * z - kHuber * kHuber;
    }
}

inline double median(std::vector<double> v)
{
    if (v.empty())
        return 0;
    const std::size_t h = v.size() / 2;
    std::nth_element(v.begin(), v.begin() + h, v.end());
    double med = v[h];
    if (v.size() % 2 == 0)
        med = 0.5 * (med + *std::max_element(v.begin(), v.begin() + h));
    return med;
}

constexpr double kSpreadCap = 3.0; // characteristic length: at most this times the median spread

// The characteristic length of a set of translations t(0..n-1), which scales the sigma floors of
// the refinement and the kinematic calibration: their RMS spread about the mean, but at most
// kSpreadCap times their median distance from the componentwise median. Why: the RMS alone grows
// with one huge translation (an outlier the solve survives), and the floors it sets would then
// inflate sigma_pos and the covariance with it; the median spread ignores up to half the points.
// On clean data the RMS is below the cap (about 1.2-1.5 times the median spread for a compact
// cloud), so the length, and every result, is the RMS one. When the median spread is 0 (more than
// half the translations coincide) the RMS is kept; 0 when there is no spread at all.
template <class Get> double robust_spread(std::size_t n, Get t)
{
    if (n == 0)
        return 0.0;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < n; ++i)
        c += t(i);
    c /= double(n);
    double ss = 0;
    std::vector<double> v(n);
    Eigen::Vector3d med;
    for (int k = 0; k < 3; ++k) {
        for (std::size_t i = 0; i < n; ++i)
            v[i] = t(i)[k];
        med[k] = median(v);
    }
    for (std::size_t i = 0; i < n; ++i) {
        ss += (t(i) - c).squaredNorm();
        v[i] = (t(i) - med).norm();
    }
    const double rms = std::sqrt(ss / double(n)), mad = median(v);
    return mad > 0 ? std::min(rms, kSpreadCap * mad) : rms;
}

} // namespace axyb
