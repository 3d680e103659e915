// Lie-group helpers on SO(3) and rigid poses (namespace axyb::lie, apart from core.hpp's Pose) for
// the maximum-likelihood refinement (refine.cpp).
//
// Conventions: Exp/Log are the SO(3) exponential and logarithm of rotation vectors w = axis*angle.
// The right Jacobian Jr(w) satisfies Exp(w + d) ~ Exp(w) Exp(Jr(w) d), hence
//   Log(Exp(w) Exp(e)) ~ w + Jr(w)^-1 e   and   Log(Exp(e) Exp(w)) ~ w + Jl(w)^-1 e,
// with Jl(w) = Jr(-w) (Chirikjian; Sola, Deray, Atchuthan, "A micro Lie theory", eqs. 143-146).
#pragma once

#include <cmath>

#include "internal.hpp"

namespace axyb
{
namespace lie
{

// Skew-symmetric matrix: hat(w) v = w x v.
inline Mat3 hat(const Vec3 &w)
{
    Mat3 W;
    W << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
    return W;
}

inline Vec3 vee(const Mat3 &W)
{
    return Vec3(W(2, 1), W(0, 2), W(1, 0));
}

// Rodrigues' formula; Taylor terms below 1e-4 rad so small rotations keep full precision.
inline Mat3 exp_so3(const Vec3 &w)
{
    const double th2 = w.squaredNorm();
    const double th = std::sqrt(th2);
    double a, b; // sin(th)/th, (1 - cos(th))/th^2
    if (th < 1e-4) {
        a = 1.0 - th2 / 6.0;
        b = 0.5 - th2 / 24.0;
    } else {
        a = std::sin(th) / th;
        b = (1.0 - std::cos(th)) / th2;
    }
    const Mat3 W = hat(w);
    return Mat3::Identity() + a * W + b * (W * W);
}

// Logarithm with the angle from atan2 (accurate at every angle) and, near pi where the skew part
// vanishes, the axis from the symmetric part R + R^T = 2 cos(th) I + 2 (1 - cos(th)) a a^T.
inline Vec3 log_so3(const Mat3 &R)
{
    const Vec3 s = 0.5 * vee(R - R.transpose()); // sin(th) * axis
    const double sn2 = s.squaredNorm();
    const double c = 0.5 * (R.trace() - 1.0);
    // Below 1e-3 rad (every residual of a good fit): th / sin(th) = asin(x)/x with x = sin(th),
    // by its series 1 + x^2/6 + 3x^4/40 (next term < 1e-19), no atan2.
    if (c > 0.0 && sn2 < 1e-6)
        return (1.0 + sn2 * (1.0 / 6.0 + sn2 * (3.0 / 40.0))) * s;
    const double sn = std::sqrt(sn2);
    const double th = std::atan2(sn, std::max(-1.0, std::min(1.0, c)));
    if (th < M_PI - 1e-3)
        return (th / sn) * s;
    // Near pi: a a^T = (S - c I) / (1 - c); take the best-conditioned column.
    const Mat3 S = 0.5 * (R + R.transpose());
    const double cc = std::max(-1.0, c);
    const Mat3 aat = (S - cc * Mat3::Identity()) / (1.0 - cc);
    int k = 0;
    aat.diagonal().maxCoeff(&k);
    Vec3 a = aat.col(k) / std::sqrt(std::max(aat(k, k), 1e-300));
    a.normalize();
    if (a.dot(s) < 0.0)
        a = -a;
    return th * a;
}

// Right Jacobian Jr(w) = I - (1 - cos th)/th^2 W + (th - sin th)/th^3 W^2.
inline Mat3 jr_so3(const Vec3 &w)
{
    const double th2 = w.squaredNorm();
    const double th = std::sqrt(th2);
    double a, b;
    if (th < 1e-4) {
        a = 0.5 - th2 / 24.0;
        b = 1.0 / 6.0 - th2 / 120.0;
    } else {
        a = (1.0 - std::cos(th)) / th2;
        b = (th - std::sin(th)) / (th2 * th);
    }
    const Mat3 W = hat(w);
    return Mat3::Identity() - a * W + b * (W * W);
}

// Inverse right Jacobian Jr(w)^-1 = I + W/2 + (1/th^2 - (1 + cos th)/(2 th sin th)) W^2.
inline Mat3 jr_inv_so3(const Vec3 &w)
{
    const double th2 = w.squaredNorm();
    const double th = std::sqrt(th2);
    double b;
    if (th < 1e-3)
        b = 1.0 / 12.0 + th2 / 720.0;
    else
        b = 1.0 / th2 - (1.0 + std::cos(th)) / (2.0 * th * std::sin(th));
    const Mat3 W = hat(w);
    return Mat3::Identity() + 0.5 * W + b * (W * W);
}

// k with Jr(w)^-T Jr(w)^-1 = I + k hat(w)^2. With M = I + W/2 + b W^2 (jr_inv_so3) and
// W^4 = -th^2 W^2: M^T M = (I + b W^2)^2 - W^2/4 = I + (2b - 1/4 - b^2 th^2) W^2.
inline double jr_inv_gram(double th2)
{
    if (th2 < 1e-6)
        return -1.0 / 12.0 - th2 / 240.0;
    const double th = std::sqrt(th2);
    const double b = 1.0 / th2 - (1.0 + std::cos(th)) / (2.0 * th * std::sin(th));
    return 2.0 * b - 0.25 - b * b * th2;
}

// A rigid pose T_a_b = (R, t): p_a = R p_b + t.
struct Pose {
    Mat3 R = Mat3::Identity();
    Vec3 t = Vec3::Zero();

    Pose inverse() const
    {
        Pose o;
        o.R = R.transpose();
        o.t = -(o.R * t);
        return o;
    }
    Pose operator*(const Pose &b) const
    {
        Pose o;
        o.R = R * b.R;
        o.t = R * b.t + t;
        return o;
    }
    // Perturbation in the parent frame (the covariance convention of solve.h):
    // R <- Exp(d_rot) R, t <- t + d_trans.
    Pose retract(const Vec3 &d_rot, const Vec3 &d_trans) const
    {
        Pose o;
        o.R = exp_so3(d_rot) * R;
        o.t = t + d_trans;
        return o;
    }
};

inline Pose pose_from_c(const axyb_transform &T)
{
    Pose p;
    p.R = Mat3RowCMap(T.R);
    p.t = Vec3(T.t[0], T.t[1], T.t[2]);
    return p;
}

inline void pose_to_c(const Pose &p, axyb_transform *T)
{
    // Re-orthonormalise against drift from repeated retractions (a rotation by construction).
    Eigen::JacobiSVD<Mat3> svd(p.R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Mat3 R = svd.matrixU() * svd.matrixV().transpose();
    Mat3RowMap(T->R) = R;
    for (int k = 0; k < 3; ++k)
        T->t[k] = p.t[k];
}

} // namespace lie
} // namespace axyb
