// Li, Wang, Wu 2010, "Simultaneous robot-world and hand-eye calibration using dual-quaternions
// and Kronecker product" (Int. J. Phys. Sci. 5(10)), the Kronecker formulation that solves
// rotation and translation together, in this library's frames (A_i X = Y B_i, see solve.h).
//
// Per pair, unknowns z = [vec R_X (9); vec R_Y (9); t_X (3); t_Y (3)] (column-major vec):
//     [ I (x) R_Ai   -(R_Bi^T (x) I)         0      0 ] z = [  0   ]   rotation, (8)
//     [     0        -(t_Bi^T (x) I3)       R_Ai   -I ]     [ -t_Ai ]   translation, (9)
// (R_Y t_B = (t_B^T (x) I) vec R_Y). The 12m x 24 system is solved in least squares through its
// 24x24 normal equations, accumulated in O(m) from 3x3/9x9 blocks:
//   N_XX = m I9, N_XY = -M (M = sum R_B^T (x) R_A^T), N_YY = m I9 + (sum t_B t_B^T) (x) I3,
//   N_Y,tX = -sum t_B (x) R_A, N_Y,tY = (sum t_B) (x) I3, N_tX,tX = N_tY,tY = m I3,
//   N_tX,tY = -S^T (S = sum R_A); right side h_Y = vec-rows of sum t_B (x) t_A,
//   h_tX = -sum R_A^T t_A, h_tY = sum t_A.
// The rotation blocks are then made rotations (nearest rotation, SVD) and the translations are
// solved again by (32) with the orthonormal R_Y, as Li et al. and OpenCV do.
//
// Units: the least-squares mix of unitless rotation rows and length-valued translation rows
// makes the raw method depend on the length unit (mm vs m) and, for translations of ~1 m in mm,
// squares a condition number of ~1e6. Lengths are therefore expressed in units of the RMS
// translation of the data for the joint solve; the result is then unit-independent. Noise-free,
// this changes nothing (the system is consistent).
#include <cmath>

#include <Eigen/Eigenvalues>

#include "core.hpp"

namespace axyb
{

axyb_status solve_li(const axyb_pair *pairs, std::size_t m, LinearOut *out, axyb_error *err)
{
    using Mat9 = Eigen::Matrix<double, 9, 9>;
    using Mat24 = Eigen::Matrix<double, 24, 24>;
    using Vec24 = Eigen::Matrix<double, 24, 1>;
    double ss = 0.0;
    for (std::size_t i = 0; i < m; ++i)
        for (int k = 0; k < 3; ++k)
            ss += pairs[i].A.t[k] * pairs[i].A.t[k] + pairs[i].B.t[k] * pairs[i].B.t[k];
    double scale = std::sqrt(ss / (2.0 * (double)m));
    if (!(scale > 0.0) || !std::isfinite(scale))
        scale = 1.0;
    const double inv = 1.0 / scale;

    Mat9 M = Mat9::Zero();
    Mat3 S = Mat3::Zero(), TBB = Mat3::Zero(), TBA = Mat3::Zero();
    Eigen::Matrix<double, 9, 3> TBRA = Eigen::Matrix<double, 9, 3>::Zero();
    Vec3 sumB = Vec3::Zero(), sumA = Vec3::Zero(), sumRAtA = Vec3::Zero();
    for (std::size_t i = 0; i < m; ++i) {
        const Mat3RowCMap RA(pairs[i].A.R), RB(pairs[i].B.R);
        const Mat3 RAt = RA.transpose();
        const Vec3 tA = inv * Vec3(pairs[i].A.t[0], pairs[i].A.t[1], pairs[i].A.t[2]);
        const Vec3 tB = inv * Vec3(pairs[i].B.t[0], pairs[i].B.t[1], pairs[i].B.t[2]);
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c)
                M.block<3, 3>(3 * r, 3 * c) += RB(c, r) * RAt;
        S += RA;
        TBB += tB * tB.transpose();
        TBA += tB * tA.transpose();
        for (int r = 0; r < 3; ++r)
            TBRA.block<3, 3>(3 * r, 0) += tB[r] * RA;
        sumB += tB;
        sumA += tA;
        sumRAtA += RAt * tA;
    }
    const double md = (double)m;
    Mat24 N = Mat24::Zero();
    N.block<9, 9>(0, 0) = md * Mat9::Identity();
    N.block<9, 9>(0, 9) = -M;
    N.block<9, 9>(9, 0) = -M.transpose();
    N.block<9, 9>(9, 9) = md * Mat9::Identity();
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
            N.block<3, 3>(9 + 3 * r, 9 + 3 * c) += TBB(r, c) * Mat3::Identity();
            N.block<3, 3>(9 + 3 * r, 21) = sumB[r] * Mat3::Identity();
        }
    N.block<9, 3>(9, 18) = -TBRA;
    N.block<3, 3>(18, 18) = md * Mat3::Identity();
    N.block<3, 3>(18, 21) = -S.transpose();
    N.block<3, 3>(21, 21) = md * Mat3::Identity();
    N.block<3, 9>(18, 9) = N.block<9, 3>(9, 18).transpose();
    N.block<3, 9>(21, 9) = N.block<9, 3>(9, 21).transpose();
    N.block<3, 3>(21, 18) = N.block<3, 3>(18, 21).transpose();
    Vec24 h = Vec24::Zero();
    for (int r = 0; r < 3; ++r)
        h.segment<3>(9 + 3 * r) = TBA.row(r).transpose();
    h.segment<3>(18) = -sumRAtA;
    h.segment<3>(21) = sumA;

    const Eigen::SelfAdjointEigenSolver<Mat24> es(N);
    const Vec24 ev = es.eigenvalues();
    out->rot_sv_min = std::sqrt(std::max(0.0, ev[0]));
    out->rot_sv_max = std::sqrt(std::max(0.0, ev[23]));
    if (!(ev[0] > kRankRatio * kRankRatio * ev[23]))
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "li: the joint Kronecker system is rank deficient (singular value ratio "
                         "%.1e)",
                         out->rot_sv_min / out->rot_sv_max);
    const Vec24 z = es.eigenvectors() * (es.eigenvalues().cwiseInverse().asDiagonal() *
                                         (es.eigenvectors().transpose() * h));
    Mat3 X, Y;
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) {
            X(r, c) = z[3 * c + r];
            Y(r, c) = z[9 + 3 * c + r];
        }
    const Mat3 RX = rotation_nearest(X), RY = rotation_nearest(Y);
    Vec3 pX, pY;
    solve_positions(pairs, m, RX, RY, &pX, &pY);
    out->X = Pose{RX, pX};
    out->Y = Pose{RY, pY};
    return AXYB_OK;
}

} // namespace axyb
