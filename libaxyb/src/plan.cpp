// Pose planning (plan.h, issue 12): optimal design on the Fisher information of the ML problem.
//
// A pair's residual Jacobian J (6 x p, zero residual) weighted by its noise, Jw = W^1/2 J, adds
// Jw^T Jw to the information N. Everything the planner scores is a rank-6 change of N, so with
// C = N^-1 and S = Jw C Jw^T (6x6):
//   log det(N + Jw^T Jw) = log det N + log det(I6 + S)                    (determinant lemma)
//   C' = C - C Jw^T (I6 + S)^-1 Jw C                                      (Woodbury)
//   mean_w trace(G_w C' G_w^T) = trace(M C') = trace(M C) - trace((I6 + S)^-1 Jw D Jw^T)
// with M = mean_w G_w^T G_w over the workspace sample and D = C M C, both p x p and computed once
// per step: scoring a candidate costs two 6 x p by p x p products, never a p x p inverse.
// G_w, the tool point's tangent map at w, is minus the position rows of the unweighted J there
// (t_pred moves with the parameters, the residual t_A - t_pred against them).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include "axyb/kinematics.h"
#include "axyb/plan.h"
#include "axyb/solve.h"
#include "core.hpp"
#include "kin_design.hpp"
#include "refine.hpp"

namespace axyb
{
namespace
{

using Mat6 = Eigen::Matrix<double, 6, 6>;
using RowMap12 = Eigen::Map<const Eigen::Matrix<double, 12, 12, Eigen::RowMajor>>;

// Relative ridge on the information during greedy selection: with fewer pairs than needed N is
// singular; 1e-8 of the pool's mean diagonal keeps C finite without changing any real choice.
constexpr double kRidge = 1e-8;
// Rotations closer than this (rad) are the same (solve.h's distinct_rotations).
constexpr double kDistinct = 1e-6;
// Relative rotation axes within this angle (rad) of each other count as one axis.
constexpr double kSameAxis = 1e-3;

axyb_status check_common(const axyb_robot_model *model, const axyb_transform *base,
                         const axyb_transform *tool, const char *fn, axyb_error *err)
{
    if (model == nullptr || base == nullptr || tool == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "%s: NULL argument", fn);
    axyb_error e;
    if (axyb_model_validate(model, &e) != AXYB_OK)
        return set_error(err, AXYB_EINVAL, -1, "%s: model: %s", fn, e.message);
    if (axyb_transform_validate(base, AXYB_ROT_TOL, &e) != AXYB_OK)
        return set_error(err, AXYB_EINPUT, -1, "%s: BASE: %s", fn, e.message);
    if (axyb_transform_validate(tool, AXYB_ROT_TOL, &e) != AXYB_OK)
        return set_error(err, AXYB_EINPUT, -1, "%s: TOOL: %s", fn, e.message);
    return AXYB_OK;
}

axyb_status check_sigmas(double sr, double sp, const char *fn, axyb_error *err)
{
    if (!(sr > 0 && std::isfinite(sr) && sp > 0 && std::isfinite(sp)))
        return set_error(err, AXYB_EINVAL, -1,
                         "%s: sigma_rot and sigma_pos must be finite and > 0 (got %g, %g)", fn, sr,
                         sp);
    return AXYB_OK;
}

axyb_status check_rows(const double *q, std::size_t count, int n, const char *what, const char *fn,
                       axyb_error *err)
{
    if (q == nullptr && count > 0)
        return set_error(err, AXYB_EINVAL, -1, "%s: %s is NULL", fn, what);
    for (std::size_t i = 0; i < count; ++i)
        for (int j = 0; j < n; ++j)
            if (!std::isfinite(q[i * (std::size_t)n + (std::size_t)j]))
                return set_error(err, AXYB_EINPUT, (int)std::min<std::size_t>(i, 0x7fffffff),
                                 "%s: %s %zu: joint %d is not finite", fn, what, i + 1, j + 1);
    return AXYB_OK;
}

Pose flange(const axyb_robot_model &m, const double *q)
{
    axyb_transform B;
    axyb_fk(&m, q, (std::size_t)m.joints, &B, nullptr);
    return pose_from(B);
}

// The (TOOL, BASE) Jacobian of one pair at zero residual (refine.hpp).
Mat6x12 bt_jacobian(const axyb_robot_model &m, const Pose &base, const Pose &tool, const double *q)
{
    const Pose B = flange(m, q);
    const Pose A = base * B * tool;
    PairLin l;
    pair_linearize(tool, base, A, B, &l);
    l.r_rot.setZero(); // exactly zero residual (rounding of Log near identity aside)
    l.r_pos.setZero();
    Vec6 r;
    Mat6x12 J;
    pair_dense(l, &r, &J);
    return J;
}

// The planning problem: weighted candidate Jacobians and the workspace's tool-point maps. P = 12
// (TOOL, BASE: fixed-size products, the common case and the live guidance) or Eigen::Dynamic
// (with the kinematic parameters).
template <int P> struct Design {
    using Mat6P = Eigen::Matrix<double, 6, P>;
    using Mat3P = Eigen::Matrix<double, 3, P>;
    using MatP = Eigen::Matrix<double, P, P>;
    int p = 12;
    std::vector<Mat6P> Jw; // W^1/2 J per candidate
    std::vector<Mat3P> G;  // tool-point tangent map per workspace configuration
    MatP M;                // mean_w G_w^T G_w
    void finish()
    {
        M = MatP::Zero(p, p);
        for (const Mat3P &g : G)
            M.noalias() += g.transpose() * g;
        M /= double(G.size());
    }
};
using Design12 = Design<12>;
using DesignX = Design<Eigen::Dynamic>;

template <class J> void weight(J *w, double sr, double sp)
{
    w->topRows(3) /= sr;
    w->bottomRows(3) /= sp;
}

void design_bt(const axyb_robot_model &m, const Pose &base, const Pose &tool, const double *cand,
               std::size_t count, const double *ws, std::size_t wcount, double sr, double sp,
               Design12 *d)
{
    const std::size_t n = (std::size_t)m.joints;
    d->p = 12;
    d->Jw.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
        d->Jw[i] = bt_jacobian(m, base, tool, cand + i * n);
        weight(&d->Jw[i], sr, sp);
    }
    d->G.resize(wcount);
    for (std::size_t w = 0; w < wcount; ++w)
        d->G[w] = -bt_jacobian(m, base, tool, ws + w * n).bottomRows(3);
    d->finish();
}

axyb_status design_kin(const axyb_robot_model &m, const Pose &base, const Pose &tool,
                       const double *cand, std::size_t count, const double *ws, std::size_t wcount,
                       double sr, double sp, DesignX *d, axyb_error *err)
{
    KinDesign kd;
    axyb_status st = kin_design(m, base, tool, cand, count, ws, wcount, sr, sp, &kd, err);
    if (st != AXYB_OK)
        return st;
    d->p = kd.params;
    d->Jw.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
        d->Jw[i] = kd.J[i];
        weight(&d->Jw[i], sr, sp);
    }
    d->G.resize(wcount);
    for (std::size_t w = 0; w < wcount; ++w)
        d->G[w] = -kd.J[count + w].bottomRows(3);
    d->finish();
    return AXYB_OK;
}

// Scores of one step: for the current C (and D = C M C for I-optimal), the criterion's gain of
// each candidate (larger is better): the log det increase, or the decrease of trace(M C).
template <int P> struct Scorer {
    using MatP = typename Design<P>::MatP;
    using Mat6P = typename Design<P>::Mat6P;
    const Design<P> *d;
    axyb_plan_criterion crit;
    MatP C, D;

    void set_cov(const MatP &Cov)
    {
        C = 0.5 * (Cov + Cov.transpose());
        if (crit == AXYB_PLAN_I_OPTIMAL)
            D = C * d->M * C;
    }
    void set(const MatP &N) { set_cov(N.llt().solve(MatP::Identity(d->p, d->p))); }
    double gain(const Mat6P &Jw) const
    {
        const Mat6P U = Jw * C; // 6 x p
        Mat6 S = U * Jw.transpose();
        S.diagonal().array() += 1.0;
        const Eigen::LLT<Mat6> llt(S);
        if (crit == AXYB_PLAN_D_OPTIMAL) {
            const Mat6 L = llt.matrixL();
            return 2.0 * L.diagonal().array().log().sum();
        }
        const Mat6 V = Jw * D * Jw.transpose();
        return llt.solve(V).trace();
    }
};

template <int P>
double criterion_value(const Design<P> &d, axyb_plan_criterion crit,
                       const typename Design<P>::MatP &N)
{
    using MatP = typename Design<P>::MatP;
    const Eigen::LLT<MatP> llt(N);
    if (crit == AXYB_PLAN_D_OPTIMAL) {
        const MatP L = llt.matrixL();
        return 2.0 * L.diagonal().array().log().sum(); // larger is better
    }
    const MatP C = llt.solve(MatP::Identity(d.p, d.p));
    return -(d.M.cwiseProduct(C)).sum(); // -trace(M C): larger is better
}

// Per-configuration predicted std sqrt(trace(G C G^T)): max and RMS.
template <int P>
void tool_std(const Design<P> &d, const typename Design<P>::MatP &C, double *smax, double *srms)
{
    double mx = 0, s2 = 0;
    for (const auto &g : d.G) {
        const double v = std::max((g * C * g.transpose()).trace(), 0.0);
        mx = std::max(mx, v);
        s2 += v;
    }
    if (smax)
        *smax = std::sqrt(mx);
    if (srms)
        *srms = std::sqrt(s2 / double(d.G.size()));
}

double joint_dist(const double *a, const double *b, int n)
{
    double s = 0;
    for (int j = 0; j < n; ++j)
        s += (a[j] - b[j]) * (a[j] - b[j]);
    return std::sqrt(s);
}

// Visiting order of an open path: nearest neighbour from every start, the shortest, then 2-opt.
void visiting_order(const double *cand, int nj, std::vector<std::size_t> *idx, int passes)
{
    const std::size_t n = idx->size();
    if (n < 3)
        return;
    std::vector<double> Dm(n * n);
    for (std::size_t a = 0; a < n; ++a)
        for (std::size_t b = 0; b < n; ++b)
            Dm[a * n + b] = joint_dist(cand + (*idx)[a] * (std::size_t)nj,
                                       cand + (*idx)[b] * (std::size_t)nj, nj);
    std::vector<std::size_t> best;
    double best_len = HUGE_VAL;
    std::vector<std::size_t> path(n);
    std::vector<char> used(n);
    for (std::size_t s = 0; s < n; ++s) {
        std::fill(used.begin(), used.end(), 0);
        path[0] = s;
        used[s] = 1;
        double len = 0;
        for (std::size_t k = 1; k < n; ++k) {
            std::size_t nb = n;
            double nd = HUGE_VAL;
            for (std::size_t c = 0; c < n; ++c)
                if (!used[c] && Dm[path[k - 1] * n + c] < nd) {
                    nd = Dm[path[k - 1] * n + c];
                    nb = c;
                }
            path[k] = nb;
            used[nb] = 1;
            len += nd;
        }
        if (len < best_len) {
            best_len = len;
            best = path;
        }
    }
    // 2-opt on the open path: reversing best[i..j] replaces edges (i-1,i) and (j,j+1).
    for (int pass = 0; pass < passes; ++pass) {
        bool improved = false;
        for (std::size_t i = 1; i + 1 < n + 1; ++i)
            for (std::size_t j = i + 1; j < n; ++j) {
                const std::size_t a = best[i - 1], b = best[i], c = best[j];
                const double before = Dm[a * n + b] + (j + 1 < n ? Dm[c * n + best[j + 1]] : 0.0);
                const double after = Dm[a * n + c] + (j + 1 < n ? Dm[b * n + best[j + 1]] : 0.0);
                if (after < before - 1e-12) {
                    std::reverse(best.begin() + (std::ptrdiff_t)i,
                                 best.begin() + (std::ptrdiff_t)j + 1);
                    improved = true;
                }
            }
        // The path's first node may also move to its end (reverse a prefix).
        for (std::size_t j = 1; j + 1 < n; ++j) {
            const double before = Dm[best[j] * n + best[j + 1]];
            const double after = Dm[best[0] * n + best[j + 1]];
            if (after < before - 1e-12) {
                std::reverse(best.begin(), best.begin() + (std::ptrdiff_t)j + 1);
                improved = true;
            }
        }
        if (!improved)
            break;
    }
    std::vector<std::size_t> out(n);
    for (std::size_t k = 0; k < n; ++k)
        out[k] = (*idx)[best[k]];
    *idx = out;
}

// Degenerate pools (the paper's Thm 3.2, 3.3 on the flange side): fewer than 3 distinct flange
// rotations, or every relative rotation R_B0^T R_Bi about one axis.
axyb_status check_pool(const axyb_robot_model &m, const double *cand, std::size_t count,
                       axyb_error *err)
{
    std::vector<Mat3> R(count);
    for (std::size_t i = 0; i < count; ++i)
        R[i] = flange(m, cand + i * (std::size_t)m.joints).R;
    std::vector<std::size_t> distinct;
    for (std::size_t i = 0; i < count && distinct.size() < 3; ++i) {
        bool same = false;
        for (std::size_t k : distinct)
            if (lie::log_so3(R[k].transpose() * R[i]).norm() <= kDistinct)
                same = true;
        if (!same)
            distinct.push_back(i);
    }
    if (distinct.size() < 3)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "plan: degenerate pool: fewer than 3 candidates with distinct flange "
                         "rotations (%zu; the paper's Thm 3.3)",
                         distinct.size());
    Vec3 axis = Vec3::Zero();
    bool one_axis = true;
    for (std::size_t i = 1; i < count && one_axis; ++i) {
        const Vec3 w = lie::log_so3(R[0].transpose() * R[i]);
        if (w.norm() <= kDistinct)
            continue;
        const Vec3 a = w.normalized();
        if (axis.isZero(0.0))
            axis = a;
        else if (a.cross(axis).norm() > std::sin(kSameAxis))
            one_axis = false;
    }
    if (one_axis)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "plan: degenerate pool: all candidates' relative flange rotations are "
                         "about one axis (flange axis %.3f %.3f %.3f): BASE and TOOL are not "
                         "determined (the paper's Thm 3.2); move more than one rotation axis",
                         axis.x(), axis.y(), axis.z());
    return AXYB_OK;
}

// Greedy selection, exchange and the final check on one design; *sel gets the chosen indices.
template <int P>
axyb_status select_core(const Design<P> &d, std::size_t count, std::size_t n,
                        const axyb_plan_options &o, std::vector<std::size_t> *selp, double *std_max,
                        double *std_rms, axyb_error *err)
{
    const int p = d.p;
    if (6 * n < (std::size_t)p)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "plan: n = %zu pairs give %zu residuals for %d parameters (TOOL, BASE "
                         "and the identifiable kinematic ones): at least %d pairs are needed",
                         n, 6 * n, p, (p + 5) / 6);
    // The ridge: kRidge of the pool's mean information diagonal, per parameter (units differ).
    using MatP = typename Design<P>::MatP;
    using VecP = Eigen::Matrix<double, P, 1>;
    VecP diag = VecP::Zero(p);
    for (const auto &J : d.Jw)
        diag += J.colwise().squaredNorm().transpose();
    diag /= double(count);
    MatP N0 = MatP::Zero(p, p);
    for (int k = 0; k < p; ++k)
        N0(k, k) = kRidge * std::max(diag[k], 1e-300);

    std::vector<std::size_t> &sel = *selp;
    sel.clear();
    std::vector<char> in(count, 0);
    MatP N = N0;
    Scorer<P> sc{&d, o.criterion, MatP(), MatP()};
    // Greedy.
    for (std::size_t k = 0; k < n; ++k) {
        sc.set(N);
        double bg = -HUGE_VAL;
        std::size_t bi = count;
        for (std::size_t i = 0; i < count; ++i) {
            if (in[i])
                continue;
            const double g = sc.gain(d.Jw[i]);
            if (g > bg) {
                bg = g;
                bi = i;
            }
        }
        if (bi == count)
            return set_error(err, AXYB_EDEGENERATE, -1, "plan: no candidate adds information");
        sel.push_back(bi);
        in[bi] = 1;
        N.noalias() += d.Jw[bi].transpose() * d.Jw[bi];
    }
    // Exchange: each selected configuration in turn leaves, and the best candidate (it included)
    // takes its place.
    double cur = criterion_value<P>(d, o.criterion, N);
    for (int pass = 0; pass < o.exchange_passes; ++pass) {
        bool changed = false;
        for (std::size_t k = 0; k < n; ++k) {
            const std::size_t out_i = sel[k];
            MatP Nm = N;
            Nm.noalias() -= d.Jw[out_i].transpose() * d.Jw[out_i];
            sc.set(Nm);
            double bg = sc.gain(d.Jw[out_i]);
            std::size_t bi = out_i;
            for (std::size_t i = 0; i < count; ++i) {
                if (in[i])
                    continue;
                const double g = sc.gain(d.Jw[i]);
                if (g > bg * (1.0 + 1e-12) + 1e-300) {
                    bg = g;
                    bi = i;
                }
            }
            if (bi == out_i)
                continue;
            MatP Nn = Nm;
            Nn.noalias() += d.Jw[bi].transpose() * d.Jw[bi];
            const double v = criterion_value<P>(d, o.criterion, Nn);
            if (!(v > cur + 1e-12 * std::fabs(cur)))
                continue;
            in[out_i] = 0;
            in[bi] = 1;
            sel[k] = bi;
            N = Nn;
            cur = v;
            changed = true;
        }
        if (!changed)
            break;
    }
    // The design without the ridge must determine every parameter.
    const MatP Nt = N - N0;
    Eigen::SelfAdjointEigenSolver<MatP> es(
        Nt.cwiseQuotient((diag.cwiseSqrt() * diag.cwiseSqrt().transpose()).cwiseMax(1e-300)));
    const double ev_min = es.eigenvalues()[0], ev_max = es.eigenvalues()[p - 1];
    if (!(ev_min > 1e-12 * ev_max))
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "plan: the %zu selected configurations do not determine the %d "
                         "parameters (scaled information condition %.3g); the pool lacks "
                         "rotation variety",
                         n, p, ev_min > 0 ? ev_max / ev_min : HUGE_VAL);
    if (std_max != nullptr || std_rms != nullptr) {
        const MatP C = Nt.llt().solve(MatP::Identity(p, p));
        tool_std<P>(d, C, std_max, std_rms);
    }
    return AXYB_OK;
}

axyb_status select_impl(const axyb_robot_model *model, const axyb_transform *base_c,
                        const axyb_transform *tool_c, const double *cand, std::size_t count,
                        std::size_t n, const double *ws, std::size_t wcount,
                        const axyb_plan_options &o, std::size_t *chosen, double *std_max,
                        double *std_rms, axyb_error *err)
{
    const char *fn = "plan_select";
    axyb_status st = check_common(model, base_c, tool_c, fn, err);
    if (st != AXYB_OK)
        return st;
    if ((st = check_sigmas(o.sigma_rot, o.sigma_pos, fn, err)) != AXYB_OK)
        return st;
    if (chosen == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "%s: chosen is NULL", fn);
    if (o.criterion != AXYB_PLAN_D_OPTIMAL && o.criterion != AXYB_PLAN_I_OPTIMAL)
        return set_error(err, AXYB_EINVAL, -1, "%s: unknown criterion %d", fn, (int)o.criterion);
    if (o.exchange_passes < 0 || o.order_passes < 0)
        return set_error(err, AXYB_EINVAL, -1, "%s: negative pass count", fn);
    if (n < 3)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "plan: n = %zu: at least 3 pairs are needed (the paper's Thm 3.1)", n);
    if (n > count)
        return set_error(err, AXYB_EINVAL, -1, "%s: n = %zu of only %zu candidates", fn, n, count);
    const int nj = model->joints;
    if ((st = check_rows(cand, count, nj, "candidate", fn, err)) != AXYB_OK)
        return st;
    if (ws == nullptr || wcount == 0) {
        ws = cand;
        wcount = count;
    } else if ((st = check_rows(ws, wcount, nj, "workspace configuration", fn, err)) != AXYB_OK) {
        return st;
    }
    if ((st = check_pool(*model, cand, count, err)) != AXYB_OK)
        return st;
    const Pose base = pose_from(*base_c), tool = pose_from(*tool_c);
    std::vector<std::size_t> sel;
    if (o.kinematics) {
        // axyb_kinematics_solve refuses fewer residuals than all its parameters, identifiable or
        // not, and than the identified ones plus one (kinematics.cpp): a plan it would refuse is
        // no plan. The first is known before the pool's Jacobian is.
        axyb_kin_options ko;
        axyb_kin_options_default(&ko);
        const std::size_t all = axyb_kin_parameter_count(model, &ko);
        auto too_few = [&](std::size_t need, const char *ident) {
            return set_error(err, AXYB_EDEGENERATE, -1,
                             "plan: n = %zu pairs give %zu residuals for %zu parameters (TOOL, "
                             "BASE and the robot model's%s), fewer than axyb_kinematics_solve "
                             "needs: at least %zu pairs are needed",
                             n, 6 * n, all, ident, (need + 5) / 6);
        };
        if (6 * n < all)
            return too_few(all, "");
        DesignX d;
        if ((st = design_kin(*model, base, tool, cand, count, ws, wcount, o.sigma_rot, o.sigma_pos,
                             &d, err)) != AXYB_OK)
            return st;
        if (6 * n <= (std::size_t)d.p)
            return too_few((std::size_t)d.p + 1, ", all identifiable from the pool");
        st = select_core<Eigen::Dynamic>(d, count, n, o, &sel, std_max, std_rms, err);
    } else {
        Design12 d;
        design_bt(*model, base, tool, cand, count, ws, wcount, o.sigma_rot, o.sigma_pos, &d);
        st = select_core<12>(d, count, n, o, &sel, std_max, std_rms, err);
    }
    if (st != AXYB_OK)
        return st;
    visiting_order(cand, nj, &sel, o.order_passes);
    for (std::size_t k = 0; k < n; ++k)
        chosen[k] = sel[k];
    return clear_error(err);
}

// splitmix64: the same sequence on every platform.
uint64_t splitmix(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

} // namespace
} // namespace axyb

using namespace axyb;

extern "C" {

void axyb_plan_options_default(axyb_plan_options *opt)
{
    if (opt == nullptr)
        return;
    std::memset(opt, 0, sizeof *opt);
    opt->criterion = AXYB_PLAN_D_OPTIMAL;
    // Table II's level 1 (U[-a, a], sigma = a / sqrt(3)): 0.01 deg and 0.1 mm half-widths.
    opt->sigma_rot = 0.01 * M_PI / 180.0 / std::sqrt(3.0);
    opt->sigma_pos = 0.1 / std::sqrt(3.0);
    opt->kinematics = 0;
    opt->exchange_passes = 4;
    opt->order_passes = 50;
    opt->seed = 1;
}

axyb_status axyb_plan_pair_information(const axyb_robot_model *model, const axyb_transform *base,
                                       const axyb_transform *tool, const double *q,
                                       double sigma_rot, double sigma_pos, double info[144],
                                       axyb_error *err)
{
    const char *fn = "plan_pair_information";
    axyb_status st = check_common(model, base, tool, fn, err);
    if (st != AXYB_OK)
        return st;
    if ((st = check_sigmas(sigma_rot, sigma_pos, fn, err)) != AXYB_OK)
        return st;
    if (q == nullptr || info == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "%s: NULL argument", fn);
    if ((st = check_rows(q, 1, model->joints, "configuration", fn, err)) != AXYB_OK)
        return st;
    Mat6x12 Jw = bt_jacobian(*model, pose_from(*base), pose_from(*tool), q);
    weight(&Jw, sigma_rot, sigma_pos);
    Eigen::Map<Eigen::Matrix<double, 12, 12, Eigen::RowMajor>> I(info);
    I.noalias() = Jw.transpose() * Jw;
    return clear_error(err);
}

axyb_status axyb_plan_tool_std(const axyb_robot_model *model, const axyb_transform *base,
                               const axyb_transform *tool, const double cov[144],
                               const double *workspace, size_t count, double *std_max,
                               double *std_rms, axyb_error *err)
{
    const char *fn = "plan_tool_std";
    axyb_status st = check_common(model, base, tool, fn, err);
    if (st != AXYB_OK)
        return st;
    if (cov == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "%s: cov is NULL", fn);
    if (count == 0)
        return set_error(err, AXYB_EINVAL, -1, "%s: empty workspace sample", fn);
    if ((st = check_rows(workspace, count, model->joints, "workspace configuration", fn, err)) !=
        AXYB_OK)
        return st;
    for (int k = 0; k < 144; ++k)
        if (!std::isfinite(cov[k]))
            return set_error(err, AXYB_EINPUT, -1, "%s: covariance entry %d is not finite", fn, k);
    Design12 d;
    design_bt(*model, pose_from(*base), pose_from(*tool), nullptr, 0, workspace, count, 1, 1, &d);
    const Mat12 C = RowMap12(cov);
    tool_std<12>(d, C, std_max, std_rms);
    return clear_error(err);
}

axyb_status axyb_plan_next(const axyb_robot_model *model, const axyb_transform *base,
                           const axyb_transform *tool, const double cov[144], double sigma_rot,
                           double sigma_pos, const double *candidates, size_t count,
                           const double *workspace, size_t wcount, const axyb_plan_options *opt,
                           size_t *best, double *std_max_after, double *std_rms_after,
                           axyb_error *err)
{
    const char *fn = "plan_next";
    try {
        axyb_plan_options o;
        axyb_plan_options_default(&o);
        if (opt != nullptr)
            o = *opt;
        axyb_status st = check_common(model, base, tool, fn, err);
        if (st != AXYB_OK)
            return st;
        if ((st = check_sigmas(sigma_rot, sigma_pos, fn, err)) != AXYB_OK)
            return st;
        if (cov == nullptr || best == nullptr)
            return set_error(err, AXYB_EINVAL, -1, "%s: NULL argument", fn);
        if (count == 0)
            return set_error(err, AXYB_EINVAL, -1, "%s: no candidates", fn);
        if (o.criterion != AXYB_PLAN_D_OPTIMAL && o.criterion != AXYB_PLAN_I_OPTIMAL)
            return set_error(err, AXYB_EINVAL, -1, "%s: unknown criterion %d", fn,
                             (int)o.criterion);
        const int nj = model->joints;
        if ((st = check_rows(candidates, count, nj, "candidate", fn, err)) != AXYB_OK)
            return st;
        if (workspace == nullptr || wcount == 0) {
            workspace = candidates;
            wcount = count;
        } else if ((st = check_rows(workspace, wcount, nj, "workspace configuration", fn, err)) !=
                   AXYB_OK) {
            return st;
        }
        const Mat12 C0 = RowMap12(cov);
        if (!C0.allFinite() || !(C0 - C0.transpose()).isZero(1e-9 * C0.cwiseAbs().maxCoeff()))
            return set_error(err, AXYB_EINPUT, -1, "%s: the covariance is not finite and symmetric",
                             fn);
        const Eigen::LLT<Mat12> lc(C0);
        if (lc.info() != Eigen::Success)
            return set_error(err, AXYB_EINPUT, -1, "%s: the covariance is not positive definite",
                             fn);
        Design12 d;
        design_bt(*model, pose_from(*base), pose_from(*tool), candidates, count, workspace, wcount,
                  sigma_rot, sigma_pos, &d);
        Scorer<12> sc{&d, o.criterion, Mat12(), Mat12()};
        sc.set_cov(C0);
        double bg = -HUGE_VAL;
        std::size_t bi = 0;
        for (std::size_t i = 0; i < count; ++i) {
            const double g = sc.gain(d.Jw[i]);
            if (g > bg) {
                bg = g;
                bi = i;
            }
        }
        *best = bi;
        if (std_max_after != nullptr || std_rms_after != nullptr) {
            // Woodbury: C' = C - U^T (I6 + S)^-1 U with U = Jw C.
            const Mat6x12 &J = d.Jw[bi];
            const Mat6x12 U = J * sc.C;
            Mat6 S = U * J.transpose();
            S.diagonal().array() += 1.0;
            const Mat12 Cn = sc.C - U.transpose() * Eigen::LLT<Mat6>(S).solve(U);
            tool_std<12>(d, Cn, std_max_after, std_rms_after);
        }
        return clear_error(err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "%s: out of memory", fn);
    }
}

axyb_status axyb_plan_select(const axyb_robot_model *model, const axyb_transform *base,
                             const axyb_transform *tool, const double *candidates, size_t count,
                             size_t n, const double *workspace, size_t wcount,
                             const axyb_plan_options *opt, size_t *chosen, double *std_max,
                             double *std_rms, axyb_error *err)
{
    try {
        axyb_plan_options o;
        axyb_plan_options_default(&o);
        if (opt != nullptr)
            o = *opt;
        return select_impl(model, base, tool, candidates, count, n, workspace, wcount, o, chosen,
                           std_max, std_rms, err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "plan_select: out of memory");
    }
}

axyb_status axyb_plan_sample(const axyb_robot_model *model, uint64_t seed, size_t count,
                             double *out, axyb_error *err)
{
    if (model == nullptr || (out == nullptr && count > 0))
        return set_error(err, AXYB_EINVAL, -1, "plan_sample: NULL argument");
    axyb_error e;
    if (axyb_model_validate(model, &e) != AXYB_OK)
        return set_error(err, AXYB_EINVAL, -1, "plan_sample: model: %s", e.message);
    for (int j = 0; j < model->joints; ++j)
        if (!model->link[j].has_limits)
            return set_error(err, AXYB_EINVAL, j, "plan_sample: joint %d%s%s%s has no limits",
                             j + 1, model->link[j].name[0] ? " (" : "", model->link[j].name,
                             model->link[j].name[0] ? ")" : "");
    uint64_t s = seed;
    const std::size_t nj = (std::size_t)model->joints;
    for (std::size_t i = 0; i < count; ++i)
        for (std::size_t j = 0; j < nj; ++j) {
            const double u = double(splitmix(&s) >> 11) * (1.0 / 9007199254740992.0);
            const axyb_dh_link &l = model->link[j];
            out[i * nj + j] = l.q_min + u * (l.q_max - l.q_min);
        }
    return clear_error(err);
}

} // extern "C"
