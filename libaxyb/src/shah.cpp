// Shah 2013, "Solving the robot-world/hand-eye calibration problem using the Kronecker product"
// (J. Mech. Robot. 5(3)), in this library's frames.
//
// Shah writes A X = Z B; here A_i X = Y B_i with A_i = T_world_tool, B_i = T_base_flange, so the
// rotation part R_Ai R_X = R_Y R_Bi is, with column-major vec and vec(P Q R) = (R^T (x) P) vec Q,
//     K_i [vec R_X; vec R_Y] = 0,   K_i = [ I (x) R_Ai ,  -(R_Bi^T (x) I) ]   (9 x 18).
// Shah takes the null vector of the stacked 9m x 18 K by SVD. Here K^T K is accumulated instead:
// (I (x) R_A)^T (I (x) R_A) = I, (R_B^T (x) I)^T (R_B^T (x) I) = I and the cross block is
// R_B^T (x) R_A^T, so
//     K^T K = [[m I, -M], [-M^T, m I]],   M = sum_i R_Bi^T (x) R_Ai^T   (9 x 9),
// whose smallest eigenvalue is m - sigma_1(M) with eigenvector [u_1; v_1], the top singular pair
// of M. Finding that pair from the 9x9 M (eigenvectors of M^T M) is the same null vector as the
// SVD of K, at O(m) cost with 81 multiply-adds per pair instead of a 9m x 18 SVD.
// Then, as in the paper: scale each 3x3 block by sign(det)/|det|^(1/3), take the nearest rotation
// (SVD), and solve the translations by least squares of (32) (Shah's eq. for t_X, t_Z).
#include <cmath>

#include <Eigen/Eigenvalues>

#include "core.hpp"

namespace axyb
{

Eigen::Matrix<double, 9, 9> kronecker_sum(const axyb_pair *pairs, std::size_t m)
{
    // M(3r+k, 3c+l) = sum_i R_Bi(c, r) R_Ai(l, k) = K(3c+r, 3l+k) with K = sum_i b_i a_i^T, the
    // outer product of the row-major storages b_i = B_i.R, a_i = A_i.R (Van Loan's rearrangement
    // of a Kronecker product into an outer product). The outer product is one rank-1 update per
    // pair on contiguous data, which the compiler vectorises; the rearrangement is done once.
    using Vec9 = Eigen::Matrix<double, 9, 1>;
    using RowVec9 = Eigen::Matrix<double, 1, 9>;
    Eigen::Matrix<double, 9, 9> K = Eigen::Matrix<double, 9, 9>::Zero();
    for (std::size_t i = 0; i < m; ++i)
        K.noalias() +=
            Eigen::Map<const Vec9>(pairs[i].B.R) * Eigen::Map<const RowVec9>(pairs[i].A.R);
    Eigen::Matrix<double, 9, 9> M;
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
            for (int c = 0; c < 3; ++c)
                for (int l = 0; l < 3; ++l)
                    M(3 * r + k, 3 * c + l) = K(3 * c + r, 3 * l + k);
    return M;
}

// Rotations only (also used by zhuang.cpp as a sign-free first estimate). sv2 is the second
// smallest singular value of K (the smallest is ~0 for consistent data: the null vector); svmax
// the largest.
axyb_status shah_rotations(const axyb_pair *pairs, std::size_t m, Mat3 *RX, Mat3 *RY, double *sv2,
                           double *svmax)
{
    using Mat9 = Eigen::Matrix<double, 9, 9>;
    const Mat9 M = kronecker_sum(pairs, m);
    const Eigen::SelfAdjointEigenSolver<Mat9> es(M.transpose() * M);
    const Eigen::Matrix<double, 9, 1> ev = es.eigenvalues(); // increasing
    const double s1 = std::sqrt(std::max(0.0, ev[8]));
    const double s2 = std::sqrt(std::max(0.0, ev[7]));
    const double md = (double)m;
    *sv2 = std::sqrt(std::max(0.0, md - std::min(s2, md)));
    *svmax = std::sqrt(md + std::min(s1, md));
    if (!(s1 > 0.0))
        return AXYB_EDEGENERATE;
    const Eigen::Matrix<double, 9, 1> v = es.eigenvectors().col(8); // vec R_Y
    const Eigen::Matrix<double, 9, 1> u = M * v / s1;               // vec R_X
    Mat3 X, Y;
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) {
            X(r, c) = u[3 * c + r];
            Y(r, c) = v[3 * c + r];
        }
    const double dx = X.determinant(), dy = Y.determinant();
    if (dx == 0.0 || dy == 0.0 || !std::isfinite(dx) || !std::isfinite(dy))
        return AXYB_EDEGENERATE;
    X *= std::copysign(1.0, dx) / std::cbrt(std::fabs(dx));
    Y *= std::copysign(1.0, dy) / std::cbrt(std::fabs(dy));
    *RX = rotation_nearest(X);
    *RY = rotation_nearest(Y);
    return AXYB_OK;
}

axyb_status solve_shah(const axyb_pair *pairs, std::size_t m, const Prepared *prep, LinearOut *out,
                       axyb_error *err)
{
    Mat3 RX, RY;
    if (shah_rotations(pairs, m, &RX, &RY, &out->rot_sv_min, &out->rot_sv_max) != AXYB_OK)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "shah: the Kronecker system has no usable null vector");
    Vec3 pX, pY;
    solve_positions(pairs, m, RY, prep != nullptr ? &prep->S : nullptr, &pX, &pY);
    out->X = Pose{RX, pX};
    out->Y = Pose{RY, pY};
    return AXYB_OK;
}

} // namespace axyb
