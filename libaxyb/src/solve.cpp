// axyb_solve: validation, the uniqueness checks, method dispatch, residuals (solve.h).
#include <cmath>
#include <cstring>
#include <new>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include "core.hpp"

using namespace axyb;

namespace
{

const char *const kMethodNames[] = {"auto", "ml", "zhuang", "shah", "li"};

// The acceptance test of check_rotation (|R^T R - I| entrywise and |det - 1| within tol) on the
// row-major storage itself, without a copy; the translation's finiteness rides along (t - t is 0
// when finite, NaN otherwise, and NaN fails every comparison).
inline bool side_ok(const axyb_transform &T, double tol)
{
    const double *r = T.R;
    const Vec3 c0(r[0], r[3], r[6]), c1(r[1], r[4], r[7]), c2(r[2], r[5], r[8]);
    const double det = c0.dot(c1.cross(c2));
    const double tt = (T.t[0] - T.t[0]) + (T.t[1] - T.t[1]) + (T.t[2] - T.t[2]);
    return std::fabs(c0.squaredNorm() - 1.0) <= tol && std::fabs(c1.squaredNorm() - 1.0) <= tol &&
           std::fabs(c2.squaredNorm() - 1.0) <= tol && std::fabs(c0.dot(c1)) <= tol &&
           std::fabs(c0.dot(c2)) <= tol && std::fabs(c1.dot(c2)) <= tol &&
           std::fabs(det - 1.0) <= tol && tt == 0.0;
}

// One side (A or B) of pair i: finite translation, rotation orthonormal with det +1 within tol.
axyb_status validate_side(const axyb_transform &T, std::size_t i, char side, double tol,
                          axyb_error *err)
{
    if (side_ok(T, tol))
        return AXYB_OK;
    for (int k = 0; k < 3; ++k)
        if (!std::isfinite(T.t[k]))
            return set_error(err, AXYB_EINPUT, (int)i,
                             "pair %zu: %c translation %c is not finite (%g)", i, side, "xyz"[k],
                             T.t[k]);
    char what[200];
    if (check_rotation(Mat3RowCMap(T.R), tol, what, sizeof what) != AXYB_OK)
        return set_error(err, AXYB_EINPUT, (int)i, "pair %zu: %c %s", i, side, what);
    return AXYB_OK;
}

axyb_status validate_pairs(const axyb_pair *pairs, std::size_t m, double tol, axyb_error *err)
{
    for (std::size_t i = 0; i < m; ++i) {
        axyb_status s = validate_side(pairs[i].A, i, 'A', tol, err);
        if (s != AXYB_OK)
            return s;
        s = validate_side(pairs[i].B, i, 'B', tol, err);
        if (s != AXYB_OK)
            return s;
        if (!(pairs[i].sigma_rot >= 0.0 && std::isfinite(pairs[i].sigma_rot)) ||
            !(pairs[i].sigma_pos >= 0.0 && std::isfinite(pairs[i].sigma_pos)))
            return set_error(err, AXYB_EINPUT, (int)i,
                             "pair %zu: sigma_rot %g / sigma_pos %g must be finite and >= 0", i,
                             pairs[i].sigma_rot, pairs[i].sigma_pos);
    }
    return AXYB_OK;
}

// Residual of one pair: measured A_i against predicted Y B_i X^-1 (both T_world_tool).
// The angle comes from |R_pred - R_meas|_F = 2 sqrt(2) sin(angle / 2): for the small residuals
// of a solution a short asin series gives it to full precision without a libm call.
void residual_of(const axyb_pair &p, const Pose &Y, const Pose &Xinv, double *pos, double *rot)
{
    const Mat3RowCMap RA(p.A.R), RB(p.B.R);
    const Mat3 YB = Y.R * RB;
    const Mat3 Rp = YB * Xinv.R;
    const Vec3 tp = YB * Xinv.t + Y.R * Vec3(p.B.t[0], p.B.t[1], p.B.t[2]) + Y.t;
    *pos = (tp - Vec3(p.A.t[0], p.A.t[1], p.A.t[2])).norm();
    const double h = (Rp - RA).norm() * (0.5 * M_SQRT1_2); // sin(angle / 2)
    if (h < 1e-2) {
        const double h2 = h * h; // asin(h) = h + h^3/6 + 3h^5/40 + 5h^7/112 + O(h^9 < 1e-18 h)
        *rot = 2.0 * h * (1.0 + h2 * (1.0 / 6.0 + h2 * (3.0 / 40.0 + h2 * (5.0 / 112.0))));
    } else {
        *rot = rotation_angle(Rp.transpose() * RA);
    }
}

} // namespace

namespace axyb
{

void solve_positions(const axyb_pair *pairs, std::size_t m, const Mat3 &RX, const Mat3 &RY,
                     Vec3 *pX, Vec3 *pY)
{
    (void)RX; // (9) does not involve R_X: R_Ai p_X + p_Ai = R_Y p_Bi + p_Y
    // (32): F = [R_Ai, -I] stacked, D = [R_Y p_Bi - p_Ai]. F^T F = [[m I, -S^T], [-S, m I]] with
    // S = sum R_Ai (R_Ai^T R_Ai = I), F^T D = [sum R_Ai^T d_i; -sum d_i]. Accumulating these is
    // O(m) with 3x3 blocks; the 6x6 solve is an LDLT. One step of iterative refinement (residual
    // of (32) with the first solution) recovers the digits the normal equations lose.
    using Mat6 = Eigen::Matrix<double, 6, 6>;
    using Vec6 = Eigen::Matrix<double, 6, 1>;
    Mat3 S = Mat3::Zero();
    Vec3 g1 = Vec3::Zero(), g2 = Vec3::Zero();
    for (std::size_t i = 0; i < m; ++i) {
        const Mat3RowCMap RA(pairs[i].A.R);
        const Vec3 d = RY * Vec3(pairs[i].B.t[0], pairs[i].B.t[1], pairs[i].B.t[2]) -
                       Vec3(pairs[i].A.t[0], pairs[i].A.t[1], pairs[i].A.t[2]);
        S += RA;
        g1 += RA.transpose() * d;
        g2 -= d;
    }
    Mat6 N;
    N << (double)m * Mat3::Identity(), -S.transpose(), -S, (double)m * Mat3::Identity();
    Vec6 g;
    g << g1, g2;
    const Eigen::LDLT<Mat6> ldlt(N);
    Vec6 z = ldlt.solve(g);
    // cond(F^T F) = (m + sigma_1(S)) / (m - sigma_1(S)); the normal equations lose eps times
    // that, so the refinement pass is only needed when it exceeds 1e4.
    const double s1 = Eigen::JacobiSVD<Mat3>(S).singularValues()[0];
    if ((double)m + s1 < 1e4 * ((double)m - s1)) {
        *pX = z.head<3>();
        *pY = z.tail<3>();
        return;
    }
    Vec3 r1 = Vec3::Zero(), r2 = Vec3::Zero();
    for (std::size_t i = 0; i < m; ++i) {
        const Mat3RowCMap RA(pairs[i].A.R);
        const Vec3 d = RY * Vec3(pairs[i].B.t[0], pairs[i].B.t[1], pairs[i].B.t[2]) -
                       Vec3(pairs[i].A.t[0], pairs[i].A.t[1], pairs[i].A.t[2]);
        const Vec3 r = d - (RA * z.head<3>() - z.tail<3>());
        r1 += RA.transpose() * r;
        r2 -= r;
    }
    Vec6 gr;
    gr << r1, r2;
    z += ldlt.solve(gr);
    *pX = z.head<3>();
    *pY = z.tail<3>();
}

axyb_status solve_linear(axyb_method method, const axyb_pair *pairs, std::size_t m,
                         const axyb_options *opt, axyb_result *result, axyb_residual *residuals,
                         axyb_error *err, const Eigen::Quaterniond *qa)
{
    (void)opt;
    LinearOut out;
    axyb_status s;
    switch (method) {
    case AXYB_METHOD_ZHUANG:
        s = solve_zhuang(pairs, m, qa, &out, err);
        break;
    case AXYB_METHOD_SHAH:
        s = solve_shah(pairs, m, &out, err);
        break;
    case AXYB_METHOD_LI:
        s = solve_li(pairs, m, &out, err);
        break;
    default:
        return set_error(err, AXYB_EINVAL, -1, "solve_linear: %s is not a linear method",
                         axyb_method_name(method));
    }
    axyb_diagnostics &dg = result->diag;
    if (s != AXYB_OK) {
        if (s == AXYB_EDEGENERATE && err != nullptr) {
            dg.degenerate |= AXYB_DEGEN_ROT_RANK;
            std::snprintf(dg.summary, sizeof dg.summary, "%s", err->message);
        }
        return s;
    }
    result->method = method;
    result->initial = method;
    pose_to(out.X, &result->X);
    pose_to(out.Y, &result->Y);
    // The method's own rotation system replaces the generic one of the check.
    dg.rot_sv_min = out.rot_sv_min;
    dg.rot_sv_max = out.rot_sv_max;
    dg.rot_cond = out.rot_sv_min > 0.0 ? out.rot_sv_max / out.rot_sv_min : INFINITY;
    dg.min_abs_a0 = out.min_abs_a0;
    dg.abs_y0 = out.abs_y0;
    dg.warnings |= out.warnings;
    if (!(out.rot_sv_min > kRankRatio * out.rot_sv_max)) {
        dg.degenerate |= AXYB_DEGEN_ROT_RANK;
        std::snprintf(dg.summary, sizeof dg.summary,
                      "%s rotation system is rank deficient (smallest/largest singular value "
                      "%.1e < %.0e): the data do not determine the rotations",
                      axyb_method_name(method), out.rot_sv_min / out.rot_sv_max, kRankRatio);
        return set_error(err, AXYB_EDEGENERATE, -1, "%s", dg.summary);
    }
    if (out.rot_sv_min < kWarnRatio * out.rot_sv_max) {
        dg.warnings |= AXYB_WARN_NEAR_DEGENERATE;
        if (dg.summary[0] == '\0' || std::strncmp(dg.summary, "ok", 2) == 0)
            std::snprintf(dg.summary, sizeof dg.summary,
                          "near-degenerate: %s rotation system condition number %.1e",
                          axyb_method_name(method), dg.rot_cond);
    }
    for (int k = 0; k < 9; ++k)
        if (!std::isfinite(result->X.R[k]) || !std::isfinite(result->Y.R[k]))
            return set_error(err, AXYB_EDEGENERATE, -1, "%s produced a non-finite rotation",
                             axyb_method_name(method));
    return axyb_residuals(pairs, m, &result->X, &result->Y, residuals, &result->rms_position,
                          &result->rms_rotation, err);
}

} // namespace axyb

extern "C" {

const char *axyb_method_name(axyb_method method)
{
    const long k = enum_value(method);
    if (k >= 0 && k < 5)
        return kMethodNames[k];
    return "unknown";
}

axyb_status axyb_method_from_name(const char *name, axyb_method *out, axyb_error *err)
{
    if (name == nullptr || out == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "axyb_method_from_name: NULL argument");
    for (int k = 0; k < 5; ++k)
        if (std::strcmp(name, kMethodNames[k]) == 0) {
            *out = (axyb_method)k;
            return clear_error(err);
        }
    return set_error(err, AXYB_EINVAL, -1,
                     "unknown method '%.64s' (known: auto, ml, zhuang, shah, li)", name);
}

void axyb_options_default(axyb_options *opt)
{
    if (opt == nullptr)
        return;
    std::memset(opt, 0, sizeof *opt);
    opt->method = AXYB_METHOD_AUTO;
    opt->tol = AXYB_ROT_TOL;
    opt->sigma_rot = 0.0;
    opt->sigma_pos = 0.0;
    opt->robust = 1;
    opt->max_iterations = 100;
    opt->covariance = 1;
}

axyb_status axyb_residuals(const axyb_pair *pairs, size_t m, const axyb_transform *X,
                           const axyb_transform *Y, axyb_residual *residuals, double *rms_position,
                           double *rms_rotation, axyb_error *err)
{
    if ((pairs == nullptr && m > 0) || X == nullptr || Y == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "axyb_residuals: NULL argument");
    try {
        const Pose Yp = pose_from(*Y), Xinv = pose_from(*X).inverse();
        double sp = 0.0, sr = 0.0;
        for (size_t i = 0; i < m; ++i) {
            double p, r;
            residual_of(pairs[i], Yp, Xinv, &p, &r);
            sp += p * p;
            sr += r * r;
            if (residuals != nullptr) {
                residuals[i].position = p;
                residuals[i].rotation = r;
                residuals[i].outlier = 0;
            }
        }
        if (rms_position != nullptr)
            *rms_position = m > 0 ? std::sqrt(sp / (double)m) : 0.0;
        if (rms_rotation != nullptr)
            *rms_rotation = m > 0 ? std::sqrt(sr / (double)m) : 0.0;
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "out of memory");
    } catch (...) {
        return set_error(err, AXYB_EINVAL, -1, "internal error in axyb_residuals");
    }
    return clear_error(err);
}

axyb_status axyb_check(const axyb_pair *pairs, size_t m, double tol, axyb_diagnostics *diag,
                       axyb_error *err)
{
    if ((pairs == nullptr && m > 0) || diag == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "axyb_check: NULL argument");
    if (!(tol > 0.0))
        tol = AXYB_ROT_TOL;
    try {
        std::memset(diag, 0, sizeof *diag);
        axyb_status s = validate_pairs(pairs, m, tol, err);
        if (s != AXYB_OK) {
            std::snprintf(diag->summary, sizeof diag->summary, "%s",
                          err ? err->message : "bad input");
            return s;
        }
        return check_pairs(pairs, m, diag, err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "out of memory");
    } catch (...) {
        return set_error(err, AXYB_EINVAL, -1, "internal error in axyb_check");
    }
}

axyb_status axyb_solve(const axyb_pair *pairs, size_t m, const axyb_options *opt,
                       axyb_result *result, axyb_residual *residuals, axyb_error *err)
{
    if ((pairs == nullptr && m > 0) || result == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "axyb_solve: NULL argument");
    axyb_options def;
    if (opt == nullptr) {
        axyb_options_default(&def);
        opt = &def;
    }
    const long method = enum_value(opt->method);
    if (method < 0 || method > 4)
        return set_error(err, AXYB_EINVAL, -1, "axyb_solve: unknown method %ld", method);
    if (!(opt->tol > 0.0) || !std::isfinite(opt->tol))
        return set_error(err, AXYB_EINVAL, -1, "axyb_solve: tol must be > 0 (got %g)", opt->tol);
    try {
        std::memset(result, 0, sizeof *result);
        result->method = opt->method;
        result->initial = opt->method;
        axyb_transform_identity(&result->X);
        axyb_transform_identity(&result->Y);
        result->diag.pairs = (int)m;
        axyb_status s = validate_pairs(pairs, m, opt->tol, err);
        if (s != AXYB_OK) {
            std::snprintf(result->diag.summary, sizeof result->diag.summary, "%s",
                          err ? err->message : "bad input");
            return s;
        }
        std::vector<Eigen::Quaterniond> qa; // R_Ai as quaternions, shared by check and zhuang
        s = check_pairs(pairs, m, &result->diag, err, &qa);
        if (s != AXYB_OK)
            return s;
        switch (opt->method) {
        case AXYB_METHOD_ZHUANG:
        case AXYB_METHOD_SHAH:
        case AXYB_METHOD_LI:
            s = solve_linear(opt->method, pairs, m, opt, result, residuals, err, qa.data());
            break;
        case AXYB_METHOD_ML:
        case AXYB_METHOD_AUTO:
            s = solve_refined(pairs, m, opt, result, residuals, err);
            break;
        }
        if (s == AXYB_OK)
            clear_error(err);
        return s;
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "out of memory");
    } catch (...) {
        return set_error(err, AXYB_EINVAL, -1, "internal error in axyb_solve");
    }
}

} // extern "C"
