// Methods ml and auto: the best linear estimate by residual, then a joint maximum-likelihood
// refinement of TOOL and BASE by Levenberg-Marquardt on SE(3) x SE(3), with noise variances
// estimated from the data (variance components), robust outlier handling and the covariance.
//
// Why: the paper's Section V names the drawback of its two-stage solution, rotation error
// propagating into position through (32). Minimising the measurement residuals of all A_i jointly
// removes it and yields the covariance of the answer.
//
// Pipeline (refine()):
//  1. sigma start: given (options or per pair), else a robust scale (MAD) of the start residuals;
//  2. robust mode: if pairs lie beyond kReject sigma of the start, they are set aside and the rest
//     refined with a Huber loss (IRLS); every pair is then classified against that robust fit;
//  3. plain weighted least squares on the inliers with the variance components re-estimated at
//     every accepted step (Foerstner: sigma^2 = Omega / redundancy); re-classify, repeat if the
//     inlier set changed;
//  4. covariance N^-1 at the solution, scaled by the estimated noise (it is part of N).
//
// The parts: refine_lin.cpp (linearisation), refine_lm.cpp (LM + variance components),
// refine_robust.cpp (robust scale, classification, start selection); this file runs them
// (refine(), the entry points) and gives the covariance.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include <Eigen/Cholesky>

#include <new>

#include "core.hpp"
#include "internal.hpp"
#include "refine.h"
#include "refine.hpp"

namespace axyb
{
namespace ml
{
namespace
{

axyb_status make_problem(const axyb_pair *pairs, std::size_t m, const axyb_options &o, Problem *P,
                         axyb_error *err)
{
    if (!(std::isfinite(o.sigma_rot) && o.sigma_rot >= 0) ||
        !(std::isfinite(o.sigma_pos) && o.sigma_pos >= 0))
        return set_error(err, AXYB_EINVAL, -1,
                         "options: sigma_rot and sigma_pos must be finite and >= 0 (0 = estimate)");
    P->d.resize(m);
    P->inlier.assign(m, 1);
    for (std::size_t i = 0; i < m; ++i) {
        const axyb_pair &p = pairs[i];
        if (!(std::isfinite(p.sigma_rot) && p.sigma_rot >= 0) ||
            !(std::isfinite(p.sigma_pos) && p.sigma_pos >= 0))
            return set_error(err, AXYB_EINPUT, (int)i,
                             "pair %zu: sigma_rot and sigma_pos must be finite and >= 0", i);
        P->d[i].A = pose_from(p.A);
        P->d[i].B = pose_from(p.B);
        P->d[i].sr = p.sigma_rot;
        P->d[i].sp = p.sigma_pos;
    }
    // The larger of A's and B's robust spread (noise.hpp): one huge translation must not set it.
    P->len = std::max(robust_spread(m, [P](std::size_t i) { return P->d[i].A.t; }),
                      robust_spread(m, [P](std::size_t i) { return P->d[i].B.t; }));
    if (!(P->len > 0))
        P->len = 1.0; // no translation at all: nothing to keep scale-free
    P->rot_given = o.sigma_rot > 0;
    P->pos_given = o.sigma_pos > 0;
    P->sig_rot = o.sigma_rot;
    P->sig_pos = o.sigma_pos;
    P->max_iter = o.max_iterations > 0 ? o.max_iterations : 100;
    return AXYB_OK;
}

State state_from(const axyb_transform &X, const axyb_transform &Y)
{
    State s;
    s.tool = pose_from(X).inverse();
    s.base = pose_from(Y);
    return s;
}

// Steps 1-4 of the file comment from start s; fills result (not method/initial/diag) and
// residuals. Returns AXYB_ENOCONVERGE when the iteration cap is hit.
axyb_status refine(Problem *P, State s, const axyb_pair *pairs, const axyb_options &o,
                   axyb_result *result, axyb_residual *residuals, axyb_error *err)
{
    const std::size_t m = P->d.size();
    std::vector<unsigned> flags(m, 0u);
    const bool robust = o.robust && m >= kRobustMinPairs;
    Lin L;
    norms_pass(*P, s, &L);
    sigma_robust(P, L);
    if (robust) {
        // Gross outliers of the start: set them aside, refine the rest with the Huber loss, then
        // judge every pair against that robust fit.
        classify(*P, L, &flags);
        if (any_flag(flags) && apply_flags(P, flags, pairs, o.tol)) {
            sigma_robust(P, L);
            if (!lm(P, &s, true, &L))
                return set_error(err, AXYB_ENOCONVERGE, -1,
                                 "ml: robust refinement did not converge in %d iterations",
                                 P->max_iter);
            std::fill(P->inlier.begin(), P->inlier.end(), 1);
            sigma_robust(P, L);
            classify(*P, L, &flags);
            if (!apply_flags(P, flags, pairs, o.tol))
                std::fill(flags.begin(), flags.end(), 0u);
        } else {
            std::fill(flags.begin(), flags.end(), 0u);
        }
    }
    for (int round = 0;; ++round) {
        if (!lm(P, &s, false, &L))
            return set_error(err, AXYB_ENOCONVERGE, -1,
                             "ml: refinement did not converge in %d iterations", P->max_iter);
        if (!robust || round >= 3)
            break;
        // Re-judge every pair against the least-squares fit and its estimated noise.
        std::vector<unsigned> f2;
        classify(*P, L, &f2);
        if (f2 == flags || !apply_flags(P, f2, pairs, o.tol))
            break;
        flags = f2;
    }

    Mat12 N;
    Vec12 g;
    double cost;
    lin_combine(*P, L, &N, &g, &cost);
    Eigen::LLT<Mat12> llt(N);
    if (llt.info() != Eigen::Success)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "ml: normal matrix at the solution is not positive definite");

    // Re-orthonormalised against drift from repeated retractions (rotations by construction).
    const Pose tool{rotation_nearest(s.tool.R), s.tool.t},
        base{rotation_nearest(s.base.R), s.base.t};
    pose_to(tool.inverse(), &result->X);
    pose_to(base, &result->Y);
    double sr2 = 0, sp2 = 0;
    int nin = 0;
    result->outliers = 0;
    for (std::size_t i = 0; i < m; ++i) {
        const double r = L.er[i], p = L.ep[i];
        const unsigned f = P->inlier[i] ? 0u : flags[i];
        if (residuals != nullptr) {
            residuals[i].position = p;
            residuals[i].rotation = r;
            residuals[i].outlier = f;
        }
        if (f) {
            ++result->outliers;
        } else {
            sr2 += r * r;
            sp2 += p * p;
            ++nin;
        }
    }
    result->rms_position = std::sqrt(sp2 / nin);
    result->rms_rotation = std::sqrt(sr2 / nin);
    if (result->outliers > 0)
        result->diag.warnings |= AXYB_WARN_OUTLIERS;
    result->refined = 1;
    result->iterations = P->iterations;
    result->sigma_rot = P->sig_rot;
    result->sigma_pos = P->sig_pos;
    result->has_covariance = 0;
    std::memset(result->covariance, 0, sizeof result->covariance);
    for (int k = 0; k < 3; ++k)
        result->std_tool_rot[k] = result->std_tool_pos[k] = result->std_base_rot[k] =
            result->std_base_pos[k] = 0;
    if (o.covariance) {
        // N is built from sigma-normalised residuals, so N^-1 is already the covariance scaled by
        // the (given or estimated) noise.
        const Mat12 C = llt.solve(Mat12::Identity());
        Eigen::Map<Eigen::Matrix<double, 12, 12, Eigen::RowMajor>>(result->covariance) = C;
        for (int k = 0; k < 3; ++k) {
            result->std_tool_rot[k] = std::sqrt(C(k, k));
            result->std_tool_pos[k] = std::sqrt(C(3 + k, 3 + k));
            result->std_base_rot[k] = std::sqrt(C(6 + k, 6 + k));
            result->std_base_pos[k] = std::sqrt(C(9 + k, 9 + k));
        }
        result->has_covariance = 1;
    }
    return clear_error(err);
}

axyb_status refined_impl(const axyb_pair *pairs, std::size_t m, const axyb_options *opt,
                         axyb_result *result, axyb_residual *residuals, axyb_error *err)
{
    axyb_options o;
    if (opt != nullptr)
        o = *opt;
    else
        axyb_options_default(&o);
    if (o.method != AXYB_METHOD_AUTO && o.method != AXYB_METHOD_ML)
        return set_error(err, AXYB_EINVAL, -1, "refine: method must be auto or ml");
    Problem P;
    axyb_status st = make_problem(pairs, m, o, &P, err);
    if (st != AXYB_OK)
        return st;

    std::vector<Start> starts;
    st = linear_starts(pairs, m, o, *result, &starts, err);
    if (st != AXYB_OK)
        return st;
    std::vector<State> cands;
    for (const Start &s : starts)
        cands.push_back(state_from(s.res.X, s.res.Y));
    const bool robust = o.robust && m >= kRobustMinPairs;
    std::vector<Lin> norms;
    std::size_t best = pick_start(P, cands, robust, &norms);
    const Start &chosen = starts[best];
    State s0 = cands[best];
    axyb_method initial = chosen.method;

    // The linear start itself can be wrecked by outliers: set aside pairs far beyond the robust
    // scale of its residuals and restart the linear methods on the rest.
    if (robust) {
        sigma_robust(&P, norms[best]);
        std::vector<unsigned> flags;
        classify(P, norms[best], &flags);
        if (any_flag(flags) && apply_flags(&P, flags, pairs, o.tol)) {
            std::vector<axyb_pair> keep;
            for (std::size_t i = 0; i < m; ++i)
                if (P.inlier[i])
                    keep.push_back(pairs[i]);
            std::vector<Start> sub;
            axyb_error e;
            if (linear_starts(keep.data(), keep.size(), o, *result, &sub, &e) == AXYB_OK) {
                std::vector<State> c2;
                for (const Start &s : sub)
                    c2.push_back(state_from(s.res.X, s.res.Y));
                const std::size_t b2 = pick_start(P, c2, robust, &norms);
                s0 = c2[b2];
                initial = sub[b2].method;
            }
        }
        std::fill(P.inlier.begin(), P.inlier.end(), 1);
        if (!P.rot_given)
            P.sig_rot = 0;
        if (!P.pos_given)
            P.sig_pos = 0;
    }

    const axyb_diagnostics diag = chosen.res.diag;
    st = refine(&P, s0, pairs, o, result, residuals, err);
    if (st == AXYB_ENOCONVERGE && o.method == AXYB_METHOD_AUTO) {
        // auto falls back to the best linear estimate; ml reports the failure.
        *result = chosen.res;
        result->method = AXYB_METHOD_AUTO;
        result->initial = chosen.method;
        return axyb_residuals(pairs, m, &result->X, &result->Y, residuals, &result->rms_position,
                              &result->rms_rotation, err);
    }
    if (st != AXYB_OK)
        return st;
    const unsigned warn = result->diag.warnings & AXYB_WARN_OUTLIERS;
    result->diag = diag;
    result->diag.warnings |= warn;
    result->method = o.method;
    result->initial = initial;
    return AXYB_OK;
}

} // namespace
} // namespace ml

axyb_status solve_refined(const axyb_pair *pairs, std::size_t m, const axyb_options *opt,
                          axyb_result *result, axyb_residual *residuals, axyb_error *err)
{
    try {
        return ml::refined_impl(pairs, m, opt, result, residuals, err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "ml: out of memory");
    }
}

} // namespace axyb

using namespace axyb;
using namespace axyb::ml;

extern "C" axyb_status axyb_refine_from(const axyb_pair *pairs, size_t m, const axyb_options *opt,
                                        const axyb_transform *X0, const axyb_transform *Y0,
                                        axyb_result *result, axyb_residual *residuals,
                                        axyb_error *err)
{
    if (pairs == nullptr || X0 == nullptr || Y0 == nullptr || result == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "refine: NULL argument");
    if (m < 3)
        return set_error(err, AXYB_EINVAL, -1, "refine: %zu pairs, at least 3 needed", m);
    try {
        axyb_options o;
        if (opt != nullptr)
            o = *opt;
        else
            axyb_options_default(&o);
        Problem P;
        axyb_status st = make_problem(pairs, m, o, &P, err);
        if (st != AXYB_OK)
            return st;
        st = refine(&P, state_from(*X0, *Y0), pairs, o, result, residuals, err);
        if (st == AXYB_OK)
            result->method = o.method;
        return st;
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "refine: out of memory");
    }
}

extern "C" axyb_status axyb_predict_tool_std(const axyb_result *result, const axyb_transform *B,
                                             double std_pos[3], axyb_error *err)
{
    if (result == nullptr || B == nullptr || std_pos == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "predict_tool_std: NULL argument");
    if (!result->has_covariance)
        return set_error(err, AXYB_EINVAL, -1,
                         "predict_tool_std: the result has no covariance (method ml or auto with "
                         "covariance enabled gives one)");
    for (int k = 0; k < 9; ++k)
        if (!std::isfinite(B->R[k]))
            return set_error(err, AXYB_EINPUT, -1, "predict_tool_std: B rotation is not finite");
    for (int k = 0; k < 3; ++k)
        if (!std::isfinite(B->t[k]))
            return set_error(err, AXYB_EINPUT, -1, "predict_tool_std: B translation is not finite");
    // Tool point in the world p = R_Y (R_B t_tool + t_B) + t_Y; its tangent map in the
    // covariance order [tool rot, tool trans, base rot, base trans] is [0, R_Y R_B, -[p - t_Y]x, I]
    // (a tool rotation turns the tool frame about its own origin, which does not move).
    const Pose tool = pose_from(result->X).inverse();
    const Pose base = pose_from(result->Y);
    const Pose b = pose_from(*B);
    const Vec3 u = base.R * (b.R * tool.t + b.t);
    Eigen::Matrix<double, 3, 12> J = Eigen::Matrix<double, 3, 12>::Zero();
    J.block<3, 3>(0, 3) = base.R * b.R;
    J.block<3, 3>(0, 6) = -lie::hat(u);
    J.block<3, 3>(0, 9) = Mat3::Identity();
    const Eigen::Map<const Eigen::Matrix<double, 12, 12, Eigen::RowMajor>> C(result->covariance);
    const Mat3 S = J * C * J.transpose();
    for (int k = 0; k < 3; ++k)
        std_pos[k] = std::sqrt(std::max(S(k, k), 0.0));
    return clear_error(err);
}
