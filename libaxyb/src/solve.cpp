// axyb_solve: validation, the uniqueness checks, method dispatch, residuals (solve.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include "core.hpp"
#include "noise.hpp"

using namespace axyb;

namespace
{

const char *const kMethodNames[] = {"auto", "ml", "zhuang", "shah", "li"};

// c = a b for row-major 3x3 a, b (written out: the per-pair loops below call it for every pair,
// and plain arrays keep the compiler from spilling through Eigen temporaries).
inline void mul3(const double *a, const double *b, double *c)
{
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
            c[3 * r + k] = a[3 * r] * b[k] + a[3 * r + 1] * b[3 + k] + a[3 * r + 2] * b[6 + k];
}

// Residual of one pair: measured A_i against predicted Y B_i X^-1 (both T_world_tool), with Y and
// X^-1 row-major (yR, yt, xR, xt). The angle comes from |R_pred - R_meas|_F = 2 sqrt(2)
// sin(angle / 2): for the small residuals of a solution a short asin series gives it to full
// precision without a libm call.
inline void residual_of(const axyb_pair &p, const double *yR, const double *yt, const double *xR,
                        const double *xt, double *pos, double *rot)
{
    double YB[9], Rp[9];
    mul3(yR, p.B.R, YB);
    mul3(YB, xR, Rp);
    double d2 = 0.0, h2 = 0.0;
    for (int r = 0; r < 3; ++r) {
        const double tp = YB[3 * r] * xt[0] + YB[3 * r + 1] * xt[1] + YB[3 * r + 2] * xt[2] +
                          yR[3 * r] * p.B.t[0] + yR[3 * r + 1] * p.B.t[1] +
                          yR[3 * r + 2] * p.B.t[2] + yt[r] - p.A.t[r];
        d2 += tp * tp;
    }
    for (int k = 0; k < 9; ++k)
        h2 += (Rp[k] - p.A.R[k]) * (Rp[k] - p.A.R[k]);
    *pos = std::sqrt(d2);
    const double h = std::sqrt(h2) * (0.5 * M_SQRT1_2); // sin(angle / 2)
    if (h < 1e-2) {
        const double s = h * h; // asin(h) = h + h^3/6 + 3h^5/40 + 5h^7/112 + O(h^9 < 1e-18 h)
        *rot = 2.0 * h * (1.0 + s * (1.0 / 6.0 + s * (3.0 / 40.0 + s * (5.0 / 112.0))));
    } else {
        double M[9]; // R_pred^T R_meas
        for (int r = 0; r < 3; ++r)
            for (int k = 0; k < 3; ++k)
                M[3 * r + k] =
                    Rp[r] * p.A.R[k] + Rp[3 + r] * p.A.R[3 + k] + Rp[6 + r] * p.A.R[6 + k];
        *rot = rotation_angle(Mat3RowCMap(M));
    }
}

// axyb_residuals with the rotations of A_i and B_i as quaternions (prepare_pairs). The predicted
// rotation y o b_i o x* is one 4x4 product per pair (L b_i, L fixed by x and y), and the angle
// comes from the chord |p - a| = 2 sin(angle / 4) of unit quaternions (signs aligned), as exact
// as the matrix route for small angles at about half its arithmetic. The positions are as in
// residual_of. test_libaxyb_solve checks it against axyb_residuals.
void residuals_quat(const axyb_pair *pairs, std::size_t m, const Eigen::Quaterniond *qa,
                    const Eigen::Quaterniond *qb, const axyb_transform &X, const axyb_transform &Y,
                    axyb_residual *residuals, double *rms_position, double *rms_rotation)
{
    const Eigen::Quaterniond x = quat_from_rows(X.R), y = quat_from_rows(Y.R);
    Eigen::Matrix4d L; // q -> y o q o x* on the coefficient vectors (x, y, z, w order)
    for (int k = 0; k < 4; ++k) {
        Eigen::Quaterniond e(0, 0, 0, 0);
        e.coeffs()[k] = 1.0;
        L.col(k) = (y * e * x.conjugate()).coeffs();
    }
    axyb_transform Xinv;
    axyb_transform_inverse(&X, &Xinv);
    const double *yR = Y.R, *xt = Xinv.t;
    double sp = 0.0, sr = 0.0;
    for (std::size_t i = 0; i < m; ++i) {
        const axyb_pair &p = pairs[i];
        const double *b = p.B.R;
        double u[3], d2 = 0.0;
        for (int r = 0; r < 3; ++r) // R_B t_Xinv + t_B
            u[r] = b[3 * r] * xt[0] + b[3 * r + 1] * xt[1] + b[3 * r + 2] * xt[2] + p.B.t[r];
        for (int r = 0; r < 3; ++r) {
            const double e =
                yR[3 * r] * u[0] + yR[3 * r + 1] * u[1] + yR[3 * r + 2] * u[2] + Y.t[r] - p.A.t[r];
            d2 += e * e;
        }
        const Eigen::Vector4d q = L * qb[i].coeffs(), a = qa[i].coeffs();
        const Eigen::Vector4d diff =
            q.dot(a) >= 0.0 ? Eigen::Vector4d(q - a) : Eigen::Vector4d(q + a);
        const double h = 0.5 * diff.norm(); // sin(angle / 4)
        double rot;
        if (h < 1e-2) {
            const double s = h * h; // asin(h) = h + h^3/6 + 3h^5/40 + 5h^7/112 + O(h^9 < 1e-18 h)
            rot = 4.0 * h * (1.0 + s * (1.0 / 6.0 + s * (3.0 / 40.0 + s * (5.0 / 112.0))));
        } else {
            rot = 4.0 * std::asin(std::min(1.0, h));
        }
        const double pos = std::sqrt(d2);
        sp += d2;
        sr += rot * rot;
        if (residuals != nullptr) {
            residuals[i].position = pos;
            residuals[i].rotation = rot;
            residuals[i].outlier = 0;
        }
    }
    *rms_position = m > 0 ? std::sqrt(sp / (double)m) : 0.0;
    *rms_rotation = m > 0 ? std::sqrt(sr / (double)m) : 0.0;
}

// The index of the pair with the largest translation coordinate (A or B), that length in *big.
std::size_t largest_pair(const axyb_pair *pairs, std::size_t m, double *big)
{
    std::size_t worst = 0;
    *big = -1.0;
    for (std::size_t i = 0; i < m; ++i)
        for (int k = 0; k < 3; ++k) {
            const double v = std::fmax(std::fabs(pairs[i].A.t[k]), std::fabs(pairs[i].B.t[k]));
            if (v > *big)
                *big = v, worst = i;
        }
    return worst;
}

// A success is absurd when one of its lengths L (|X.t|, |Y.t|, rms_position, and sigma_pos when
// refined) exceeds kScaleCap times the data's robust length scale S = max(median_i |A_i.t|,
// median_i |B_i.t|). Why that scale: |Y.t| <= |A.t| + |X.t| + |B.t| for every pair, and a tool
// offset is within the reach of the moves, so every length of a sound answer (and its residuals)
// is of the order of S in any unit; only pairs the solver could not set aside (the linear methods
// have no outlier handling) push it orders beyond. The median ignores up to half the pairs, so
// one huge translation does not raise S. S >= L / kScaleCap holds when at least half the pairs
// have an A (or a B) translation of at least L / kScaleCap: one counting pass, no sort, on the
// path of every solve. Returns the field's name (with L in *len, S in *scale) or NULL.
constexpr double kScaleCap = 1e3;

// Whether S < c: fewer than half the pairs have an A translation of at least c, and fewer than
// half a B translation (one counting pass, no sort).
bool scale_below(const axyb_pair *pairs, std::size_t m, double c)
{
    const double c2 = c * c; // may be inf: then no pair reaches it
    std::size_t na = 0, nb = 0;
    for (std::size_t i = 0; i < m; ++i) {
        const double *a = pairs[i].A.t, *b = pairs[i].B.t;
        na += a[0] * a[0] + a[1] * a[1] + a[2] * a[2] >= c2;
        nb += b[0] * b[0] + b[1] * b[1] + b[2] * b[2] >= c2;
    }
    return !(2 * na >= m || 2 * nb >= m);
}

// S itself (rare path: for a message).
double length_scale(const axyb_pair *pairs, std::size_t m)
{
    std::vector<double> va(m), vb(m);
    for (std::size_t i = 0; i < m; ++i) {
        const double *a = pairs[i].A.t, *b = pairs[i].B.t;
        va[i] = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        vb[i] = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    }
    return std::max(median(va), median(vb));
}

// The residuals of a sound answer are of the order of the measurement noise, far below S; an RMS
// position residual of S or more means the answer explains nothing of the positions. That is
// a linear solve pulled off by a pair it cannot set aside, an outlier too small for the rule
// above: among poses of about 1 m, one translation of 1e6 mm made zhuang's TOOL and BASE 30 m
// long with an RMS residual of 177 m, each well under 1000 S. A refined answer's RMS is over the
// pairs it kept.
constexpr double kResidualCap = 1.0;

const char *out_of_scale(const axyb_result &r, const axyb_pair *pairs, std::size_t m, double *len,
                         double *scale)
{
    const double tx = std::sqrt(r.X.t[0] * r.X.t[0] + r.X.t[1] * r.X.t[1] + r.X.t[2] * r.X.t[2]);
    const double ty = std::sqrt(r.Y.t[0] * r.Y.t[0] + r.Y.t[1] * r.Y.t[1] + r.Y.t[2] * r.Y.t[2]);
    const char *field = "|X.t|";
    double L = tx;
    if (ty > L)
        L = ty, field = "|Y.t|";
    if (r.rms_position > L)
        L = r.rms_position, field = "rms_position";
    if (r.refined && r.sigma_pos > L)
        L = r.sigma_pos, field = "sigma_pos";
    if (!(L > 0.0) || m == 0 || !scale_below(pairs, m, L / kScaleCap))
        return nullptr;
    *len = L;
    *scale = length_scale(pairs, m);
    return field;
}

bool is_linear(axyb_method m)
{
    return m == AXYB_METHOD_ZHUANG || m == AXYB_METHOD_SHAH || m == AXYB_METHOD_LI;
}

// The pair with the largest position residual under the answer, computed here so that the pair
// named does not depend on whether the caller asked for residuals (a caller that re-solves
// without them must find the same index); pairs the refinement set aside (res given) are
// skipped, as rms_position does. Its residual in *big.
std::size_t likeliest_pair(const axyb_pair *pairs, const axyb_residual *res, std::size_t m,
                           const axyb_result &r, double *big)
{
    axyb_transform Xinv;
    axyb_transform_inverse(&r.X, &Xinv);
    std::size_t worst = 0;
    *big = -1.0;
    for (std::size_t i = 0; i < m; ++i) {
        if (res != nullptr && res[i].outlier)
            continue;
        double pos, rot;
        residual_of(pairs[i], r.Y.R, r.Y.t, Xinv.R, Xinv.t, &pos, &rot);
        if (pos > *big)
            *big = pos, worst = i;
    }
    return worst;
}

// The name of the first non-finite field of a successful result, or NULL when all are finite.
const char *nonfinite_field(const axyb_result &r, const axyb_residual *res, std::size_t m)
{
    auto bad = [](const double *v, int n) {
        for (int k = 0; k < n; ++k)
            if (!std::isfinite(v[k]))
                return true;
        return false;
    };
    if (bad(r.X.R, 9) || bad(r.X.t, 3))
        return "X";
    if (bad(r.Y.R, 9) || bad(r.Y.t, 3))
        return "Y";
    if (!std::isfinite(r.rms_position) || !std::isfinite(r.rms_rotation))
        return "RMS residual";
    if (res != nullptr) {
        // One sum: not finite when some term is not (every term is bounded by the validated
        // lengths, so finite terms cannot overflow it); cheaper than a test per entry.
        double sum = 0.0;
        for (std::size_t i = 0; i < m; ++i)
            sum += res[i].position + res[i].rotation;
        if (!std::isfinite(sum))
            return "residual";
    }
    if (r.refined && (!std::isfinite(r.sigma_rot) || !std::isfinite(r.sigma_pos)))
        return "noise estimate";
    if (r.has_covariance &&
        (bad(r.covariance, 144) || bad(r.std_tool_rot, 3) || bad(r.std_tool_pos, 3) ||
         bad(r.std_base_rot, 3) || bad(r.std_base_pos, 3)))
        return "covariance";
    return nullptr;
}

} // namespace

namespace axyb
{

void solve_positions(const axyb_pair *pairs, std::size_t m, const Mat3 &RY, const Mat3 *Sin,
                     Vec3 *pX, Vec3 *pY)
{
    // (9) does not involve R_X: R_Ai p_X + p_Ai = R_Y p_Bi + p_Y
    // (32): F = [R_Ai, -I] stacked, D = [R_Y p_Bi - p_Ai]. F^T F = [[m I, -S^T], [-S, m I]] with
    // S = sum R_Ai (R_Ai^T R_Ai = I), F^T D = [sum R_Ai^T d_i; -sum d_i]. Accumulating these is
    // O(m) with 3x3 blocks; the 6x6 solve is an LDLT. One step of iterative refinement (residual
    // of (32) with the first solution) recovers the digits the normal equations lose.
    using Mat6 = Eigen::Matrix<double, 6, 6>;
    using Vec6 = Eigen::Matrix<double, 6, 1>;
    // Sums over the pairs in plain arrays (row-major R_Ai, t_Ai, t_Bi as stored); S only when
    // the caller does not have it.
    double S[9] = {0}, g1[3] = {0, 0, 0}, g2[3] = {0, 0, 0};
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> RYr = RY;
    const double *y = RYr.data();
    for (std::size_t i = 0; i < m; ++i) {
        const double *a = pairs[i].A.R, *tb = pairs[i].B.t, *ta = pairs[i].A.t;
        double d[3];
        for (int r = 0; r < 3; ++r)
            d[r] = y[3 * r] * tb[0] + y[3 * r + 1] * tb[1] + y[3 * r + 2] * tb[2] - ta[r];
        if (Sin == nullptr)
            for (int k = 0; k < 9; ++k)
                S[k] += a[k];
        for (int c = 0; c < 3; ++c) {
            g1[c] += a[c] * d[0] + a[3 + c] * d[1] + a[6 + c] * d[2]; // (R_Ai^T d)_c
            g2[c] -= d[c];
        }
    }
    const Mat3 Sm = Sin != nullptr ? *Sin : Mat3(Mat3RowCMap(S));
    Mat6 N;
    N << (double)m * Mat3::Identity(), -Sm.transpose(), -Sm, (double)m * Mat3::Identity();
    Vec6 g;
    g << g1[0], g1[1], g1[2], g2[0], g2[1], g2[2];
    const Eigen::LDLT<Mat6> ldlt(N);
    Vec6 z = ldlt.solve(g);
    // cond(F^T F) = (m + sigma_1(S)) / (m - sigma_1(S)); the normal equations lose eps times
    // that, so the refinement pass is only needed when it exceeds 1e4.
    const double s1 = Eigen::JacobiSVD<Mat3>(Sm).singularValues()[0];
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
                         axyb_error *err, const Prepared *prep)
{
    (void)opt;
    LinearOut out;
    axyb_status s;
    switch (method) {
    case AXYB_METHOD_ZHUANG:
        s = solve_zhuang(pairs, m, prep, &out, err);
        break;
    case AXYB_METHOD_SHAH:
        s = solve_shah(pairs, m, prep, &out, err);
        break;
    case AXYB_METHOD_LI:
        s = solve_li(pairs, m, prep, &out, err);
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
    if (prep != nullptr) {
        residuals_quat(pairs, m, prep->qa.data(), prep->qb.data(), result->X, result->Y, residuals,
                       &result->rms_position, &result->rms_rotation);
        return clear_error(err);
    }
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
        axyb_transform Xinv;
        axyb_transform_inverse(X, &Xinv);
        double sp = 0.0, sr = 0.0;
        for (size_t i = 0; i < m; ++i) {
            double p, r;
            residual_of(pairs[i], Y->R, Y->t, Xinv.R, Xinv.t, &p, &r);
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
        Prepared prep;
        axyb_status s = prepare_pairs(pairs, m, tol, &prep, err);
        if (s != AXYB_OK) {
            std::snprintf(diag->summary, sizeof diag->summary, "%s",
                          err ? err->message : "bad input");
            return s;
        }
        return check_pairs(m, prep, diag, err);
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
    // Given sigmas weight the refinement's squares by 1/sigma^2: 0 (estimate) or within the
    // range whose squares and reciprocal squares the sums can hold (as the lengths').
    const double lim = length_limit(m);
    for (const double sg : {opt->sigma_rot, opt->sigma_pos})
        if (!(sg == 0.0 || (sg >= 1.0 / lim && sg <= lim)))
            return set_error(err, AXYB_EINVAL, -1,
                             "axyb_solve: sigma_rot %g / sigma_pos %g: each must be 0 (estimate) "
                             "or within [%.1e, %.1e]",
                             opt->sigma_rot, opt->sigma_pos, 1.0 / lim, lim);
    try {
        std::memset(result, 0, sizeof *result);
        result->method = opt->method;
        result->initial = opt->method;
        axyb_transform_identity(&result->X);
        axyb_transform_identity(&result->Y);
        result->diag.pairs = (int)m;
        Prepared prep; // validated, with the R_Ai as quaternions for the check and zhuang
        axyb_status s = prepare_pairs(pairs, m, opt->tol, &prep, err);
        if (s != AXYB_OK) {
            std::snprintf(result->diag.summary, sizeof result->diag.summary, "%s",
                          err ? err->message : "bad input");
            return s;
        }
        s = check_pairs(m, prep, &result->diag, err);
        if (s != AXYB_OK)
            return s;
        switch (opt->method) {
        case AXYB_METHOD_ZHUANG:
        case AXYB_METHOD_SHAH:
        case AXYB_METHOD_LI:
            s = solve_linear(opt->method, pairs, m, opt, result, residuals, err, &prep);
            break;
        case AXYB_METHOD_ML:
        case AXYB_METHOD_AUTO:
            s = solve_refined(pairs, m, opt, result, residuals, err);
            break;
        }
        if (s != AXYB_OK)
            return s;
        // Validation keeps every length within length_limit(m), so the arithmetic stays finite;
        // this is the last guard that no success carries a non-finite field. The pair with the
        // largest length is the likeliest cause and is named.
        if (const char *field = nonfinite_field(*result, residuals, m)) {
            double big;
            const std::size_t worst = largest_pair(pairs, m, &big);
            char *sum = result->diag.summary;
            std::snprintf(sum, sizeof result->diag.summary,
                          "pair %zu: the %s solution has a non-finite %s (arithmetic overflow); "
                          "this pair holds the largest length (%.3g)",
                          worst, axyb_method_name(result->method), field, big);
            return set_error(err, AXYB_EINPUT, (int)worst, "%s", sum);
        }
        double len, scale;
        if (const char *field = out_of_scale(*result, pairs, m, &len, &scale)) {
            double big;
            const std::size_t worst = largest_pair(pairs, m, &big);
            const bool linear = is_linear(result->method);
            char msg[512];
            std::snprintf(msg, sizeof msg,
                          "pair %zu: the %s solution has %s %.3g, over %g times the data's length "
                          "scale %.3g; this pair holds the largest length (%.3g)%s",
                          worst, axyb_method_name(result->method), field, len, kScaleCap, scale,
                          big,
                          linear ? ": linear methods have no outlier handling (ml and auto set "
                                   "such a pair aside)"
                                 : "");
            std::snprintf(result->diag.summary, sizeof result->diag.summary, "%.255s", msg);
            return set_error(err, AXYB_EINPUT, (int)worst, "%s", msg);
        }
        if (m > 0 && result->rms_position > 0.0 &&
            scale_below(pairs, m, result->rms_position / kResidualCap)) {
            double big;
            const std::size_t worst = likeliest_pair(pairs, residuals, m, *result, &big);
            char msg[512];
            std::snprintf(msg, sizeof msg,
                          "pair %zu: the %s solution's rms_position %.3g exceeds the data's length "
                          "scale %.3g; this pair has the largest residual (%.3g)%s",
                          worst, axyb_method_name(result->method), result->rms_position,
                          length_scale(pairs, m), big,
                          is_linear(result->method) ? " (linear methods keep outliers; ml and "
                                                      "auto set them aside)"
                                                    : "");
            std::snprintf(result->diag.summary, sizeof result->diag.summary, "%.255s", msg);
            return set_error(err, AXYB_EINPUT, (int)worst, "%s", msg);
        }
        return clear_error(err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "out of memory");
    } catch (...) {
        return set_error(err, AXYB_EINVAL, -1, "internal error in axyb_solve");
    }
}

} // extern "C"
