// Pose planning (plan.h) through the public C API, against independent computations written
// here: the pair information from a central finite-difference Jacobian of the residual, the
// predicted std from axyb_predict_tool_std, the next station by brute force (a full inverse per
// candidate), the exchange against a brute-force evaluation of every swap, and a Monte-Carlo check
// that planned poses beat random ones on the PUMA 560. C++ only for Eigen's linear algebra in the
// references.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "axyb/axyb.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

extern "C" { // Debian's cmocka.h has no C++ linkage guards
#include <cmocka.h>
}

namespace
{

constexpr double kDeg = M_PI / 180.0;
using Mat12 = Eigen::Matrix<double, 12, 12, Eigen::RowMajor>;
using MatR = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// ---- the cell: PUMA 560 (Table I) with eq. (41)-like BASE and TOOL --------------------------

void rot_xyz(double rx, double ry, double rz, double R[9])
{
    const double w[3] = {rx, ry, rz};
    axyb_rotation_exp(w, R);
}

struct Cell {
    axyb_robot_model model;
    axyb_transform base, tool;
};

Cell puma()
{
    Cell c;
    axyb_error e;
    assert_int_equal(axyb_model_builtin("puma560", &c.model, &e), AXYB_OK);
    // BASE: the tracker ~1 m from the robot, looking at it (eq. 41a's geometry); TOOL ~100 mm.
    rot_xyz(0.03, M_PI - 0.02, 0.04, c.base.R);
    c.base.t[0] = 164.2;
    c.base.t[1] = 301.6;
    c.base.t[2] = -962.8;
    rot_xyz(0.1, -0.2, 0.3, c.tool.R);
    c.tool.t[0] = 9.19;
    c.tool.t[1] = 15.2;
    c.tool.t[2] = 95.4;
    return c;
}

// PUMA 560 joint ranges (deg; Corke's toolbox, as tools/study).
const double kLim[6][2] = {{-160, 160}, {-245, 45},  {-45, 225},
                           {-110, 170}, {-100, 100}, {-266, 266}};

std::vector<double> random_configs(std::mt19937_64 &g, std::size_t n)
{
    std::vector<double> q(6 * n);
    for (std::size_t i = 0; i < n; ++i)
        for (int j = 0; j < 6; ++j)
            q[6 * i + j] = std::uniform_real_distribution<double>(kLim[j][0], kLim[j][1])(g) * kDeg;
    return q;
}

axyb_transform tool_pose(const Cell &c, const double *q)
{
    axyb_transform B, T;
    axyb_error e;
    axyb_fk(&c.model, q, 6, &B, &e);
    axyb_transform_compose(&c.base, &B, &T);
    axyb_transform_compose(&T, &c.tool, &T);
    return T;
}

// Candidates the tracker sees: the marker's normal (TOOL's z axis) within cone of the direction
// to the tracker (the world origin).
std::vector<double> visible_configs(const Cell &c, std::mt19937_64 &g, std::size_t n, double cone)
{
    std::vector<double> out;
    while (out.size() < 6 * n) {
        const std::vector<double> q = random_configs(g, 1);
        const axyb_transform T = tool_pose(c, q.data());
        const Eigen::Vector3d z(T.R[2], T.R[5], T.R[8]);
        const Eigen::Vector3d to(-T.t[0], -T.t[1], -T.t[2]);
        if (z.dot(to.normalized()) >= std::cos(cone))
            out.insert(out.end(), q.begin(), q.end());
    }
    return out;
}

// ---- independent pair information: finite differences of the residual --------------------

// The residual r = [Log(R_A R_pred^T); t_A - t_pred] at parameters d (TOOL rot, trans, BASE rot,
// trans; R <- Exp(d_rot) R, t <- t + d_trans).
Eigen::Matrix<double, 6, 1> residual(const Cell &c, const axyb_transform &B,
                                     const axyb_transform &A, const double *d)
{
    axyb_transform tool = c.tool, base = c.base, P;
    double E[9];
    rot_xyz(d[0], d[1], d[2], E);
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(tool.R) =
        Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(E) *
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c.tool.R);
    rot_xyz(d[6], d[7], d[8], E);
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(base.R) =
        Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(E) *
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c.base.R);
    for (int k = 0; k < 3; ++k) {
        tool.t[k] += d[3 + k];
        base.t[k] += d[9 + k];
    }
    axyb_transform_compose(&base, &B, &P);
    axyb_transform_compose(&P, &tool, &P);
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> RA(A.R), RP(P.R);
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> D = RA * RP.transpose();
    double w[3];
    axyb_rotation_log(D.data(), w);
    Eigen::Matrix<double, 6, 1> r;
    r << w[0], w[1], w[2], A.t[0] - P.t[0], A.t[1] - P.t[1], A.t[2] - P.t[2];
    return r;
}

Mat12 fd_information(const Cell &c, const double *q, double sr, double sp)
{
    axyb_transform B;
    axyb_error e;
    axyb_fk(&c.model, q, 6, &B, &e);
    const axyb_transform A = tool_pose(c, q);
    Eigen::Matrix<double, 6, 12> J;
    for (int k = 0; k < 12; ++k) {
        const double h = k % 6 < 3 ? 1e-6 : 1e-4;
        double d[12] = {0};
        d[k] = h;
        const auto rp = residual(c, B, A, d);
        d[k] = -h;
        const auto rm = residual(c, B, A, d);
        J.col(k) = (rp - rm) / (2 * h);
    }
    J.topRows(3) /= sr;
    J.bottomRows(3) /= sp;
    return J.transpose() * J;
}

void test_pair_information(void **state)
{
    (void)state;
    const Cell c = puma();
    std::mt19937_64 g(3);
    const std::vector<double> q = random_configs(g, 5);
    const double sr = 0.01 * kDeg, sp = 0.05;
    for (int i = 0; i < 5; ++i) {
        Mat12 info;
        axyb_error e;
        assert_int_equal(axyb_plan_pair_information(&c.model, &c.base, &c.tool, &q[6 * i], sr, sp,
                                                    info.data(), &e),
                         AXYB_OK);
        const Mat12 ref = fd_information(c, &q[6 * i], sr, sp);
        const double rel = (info - ref).norm() / ref.norm();
        std::printf("pair %d: |info - fd| / |fd| = %.2e\n", i, rel);
        assert_true(rel < 1e-6);
        assert_true((info - info.transpose()).norm() <= 1e-12 * info.norm());
    }
    // Bad arguments are named.
    Mat12 info;
    axyb_error e;
    assert_int_equal(
        axyb_plan_pair_information(&c.model, &c.base, &c.tool, q.data(), 0, sp, info.data(), &e),
        AXYB_EINVAL);
    assert_non_null(std::strstr(e.message, "sigma"));
    double bad[6] = {0, 0, NAN, 0, 0, 0};
    assert_int_equal(
        axyb_plan_pair_information(&c.model, &c.base, &c.tool, bad, sr, sp, info.data(), &e),
        AXYB_EINPUT);
    assert_non_null(std::strstr(e.message, "joint 3"));
}

// ---- a real calibration ---------------------------------------------------------------------

struct Noise {
    double sr, sp;
};

axyb_transform noisy(const axyb_transform &T, const Noise &n, std::mt19937_64 &g)
{
    std::normal_distribution<double> N(0.0, 1.0);
    double w[3] = {N(g) * n.sr, N(g) * n.sr, N(g) * n.sr}, E[9];
    axyb_rotation_exp(w, E);
    axyb_transform out = T;
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(out.R) =
        Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(E) *
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(T.R);
    for (int k = 0; k < 3; ++k)
        out.t[k] += N(g) * n.sp;
    return out;
}

// axyb_solve (ml, told the noise) on noisy A at the configurations; false if it failed.
bool calibrate(const Cell &c, const double *q, const std::vector<std::size_t> &idx, const Noise &n,
               std::mt19937_64 &g, axyb_result *res)
{
    std::vector<axyb_pair> pairs(idx.size());
    axyb_error e;
    for (std::size_t i = 0; i < idx.size(); ++i) {
        std::memset(&pairs[i], 0, sizeof pairs[i]);
        axyb_fk(&c.model, q + 6 * idx[i], 6, &pairs[i].B, &e);
        pairs[i].A = noisy(tool_pose(c, q + 6 * idx[i]), n, g);
    }
    axyb_options o;
    axyb_options_default(&o);
    o.method = AXYB_METHOD_ML;
    o.robust = 0;
    o.sigma_rot = n.sr;
    o.sigma_pos = n.sp;
    return axyb_solve(pairs.data(), pairs.size(), &o, res, nullptr, &e) == AXYB_OK;
}

void test_tool_std(void **state)
{
    (void)state;
    const Cell c = puma();
    std::mt19937_64 g(5);
    const std::vector<double> q = random_configs(g, 20), ws = random_configs(g, 40);
    std::vector<std::size_t> idx(20);
    for (std::size_t i = 0; i < 20; ++i)
        idx[i] = i;
    axyb_result res;
    assert_true(calibrate(c, q.data(), idx, {0.01 * kDeg, 0.05}, g, &res));
    assert_int_equal(res.has_covariance, 1);
    // The calibrated X, Y: planning uses the estimate, as a user would.
    axyb_transform base = res.Y, tool;
    axyb_transform_inverse(&res.X, &tool);
    double mx = 0, ms = 0;
    axyb_error e;
    assert_int_equal(
        axyb_plan_tool_std(&c.model, &base, &tool, res.covariance, ws.data(), 40, &mx, &ms, &e),
        AXYB_OK);
    double rmx = 0, rs2 = 0;
    for (int w = 0; w < 40; ++w) {
        axyb_transform B;
        axyb_fk(&c.model, &ws[6 * w], 6, &B, &e);
        double s[3];
        assert_int_equal(axyb_predict_tool_std(&res, &B, s, &e), AXYB_OK);
        const double v = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
        rmx = std::max(rmx, v);
        rs2 += v;
    }
    rmx = std::sqrt(rmx);
    const double rrms = std::sqrt(rs2 / 40);
    std::printf("tool std: max %.5f (predict_tool_std %.5f), rms %.5f (%.5f)\n", mx, rmx, ms, rrms);
    assert_true(std::fabs(mx - rmx) <= 1e-9 * rmx);
    assert_true(std::fabs(ms - rrms) <= 1e-9 * rrms);
    assert_true(ms > 0 && ms <= mx);
}

// ---- next station: against a brute-force inverse per candidate ------------------------------

void test_next(void **state)
{
    (void)state;
    const Cell c = puma();
    std::mt19937_64 g(9);
    const std::vector<double> q = random_configs(g, 8), cand = random_configs(g, 60),
                              ws = random_configs(g, 30);
    const double sr = 0.01 * kDeg, sp = 0.05;
    Mat12 N = Mat12::Zero();
    axyb_error e;
    for (int i = 0; i < 8; ++i) {
        Mat12 I;
        axyb_plan_pair_information(&c.model, &c.base, &c.tool, &q[6 * i], sr, sp, I.data(), &e);
        N += I;
    }
    const Mat12 C = N.inverse();
    const Mat12 Cs = 0.5 * (C + C.transpose());
    for (int crit = 0; crit < 2; ++crit) {
        axyb_plan_options o;
        axyb_plan_options_default(&o);
        o.criterion = (axyb_plan_criterion)crit;
        std::size_t best = 99;
        double amx = 0, ars = 0;
        assert_int_equal(axyb_plan_next(&c.model, &c.base, &c.tool, Cs.data(), sr, sp, cand.data(),
                                        60, ws.data(), 30, &o, &best, &amx, &ars, &e),
                         AXYB_OK);
        // Brute force: the full new covariance of each candidate.
        double bv = crit == 0 ? -HUGE_VAL : HUGE_VAL;
        std::size_t bi = 0;
        double bmx = 0, brs = 0;
        for (std::size_t i = 0; i < 60; ++i) {
            Mat12 I;
            axyb_plan_pair_information(&c.model, &c.base, &c.tool, &cand[6 * i], sr, sp, I.data(),
                                       &e);
            const Mat12 Nn = N + I;
            const Mat12 Cn = Nn.inverse();
            double mx, rs;
            axyb_plan_tool_std(&c.model, &c.base, &c.tool, Cn.data(), ws.data(), 30, &mx, &rs, &e);
            const double v = crit == 0 ? std::log(Nn.determinant()) : rs;
            if (crit == 0 ? v > bv : v < bv) {
                bv = v;
                bi = i;
                bmx = mx;
                brs = rs;
            }
        }
        std::printf("next (%s): %zu (brute force %zu), rms after %.5f (%.5f), max %.5f (%.5f)\n",
                    crit == 0 ? "D" : "I", best, bi, ars, brs, amx, bmx);
        assert_int_equal(best, bi);
        assert_true(std::fabs(ars - brs) <= 1e-7 * brs);
        assert_true(std::fabs(amx - bmx) <= 1e-7 * bmx);
    }
    // Not a covariance.
    Mat12 bad = Cs;
    bad(0, 0) = -1;
    std::size_t best;
    assert_int_equal(axyb_plan_next(&c.model, &c.base, &c.tool, bad.data(), sr, sp, cand.data(), 60,
                                    ws.data(), 30, nullptr, &best, nullptr, nullptr, &e),
                     AXYB_EINPUT);
    assert_non_null(std::strstr(e.message, "positive definite"));
}

// ---- degenerate pools -----------------------------------------------------------------------

void test_degenerate(void **state)
{
    (void)state;
    const Cell c = puma();
    std::mt19937_64 g(11);
    std::vector<double> cand = random_configs(g, 30);
    std::size_t chosen[30];
    axyb_error e;
    // n < 3.
    assert_int_equal(axyb_plan_select(&c.model, &c.base, &c.tool, cand.data(), 30, 2, nullptr, 0,
                                      nullptr, chosen, nullptr, nullptr, &e),
                     AXYB_EDEGENERATE);
    assert_non_null(std::strstr(e.message, "at least 3"));
    // One joint moving: every relative flange rotation about joint 1's axis.
    std::vector<double> one(cand);
    for (int i = 0; i < 30; ++i)
        for (int j = 1; j < 6; ++j)
            one[6 * i + j] = 0.3;
    assert_int_equal(axyb_plan_select(&c.model, &c.base, &c.tool, one.data(), 30, 6, nullptr, 0,
                                      nullptr, chosen, nullptr, nullptr, &e),
                     AXYB_EDEGENERATE);
    std::printf("one axis: %s\n", e.message);
    assert_non_null(std::strstr(e.message, "one axis"));
    // Joint 6 alone, likewise (the flange's own axis).
    for (int i = 0; i < 30; ++i)
        one[6 * i + 5] = cand[6 * i + 5], one[6 * i] = 0.1;
    assert_int_equal(axyb_plan_select(&c.model, &c.base, &c.tool, one.data(), 30, 6, nullptr, 0,
                                      nullptr, chosen, nullptr, nullptr, &e),
                     AXYB_EDEGENERATE);
    assert_non_null(std::strstr(e.message, "one axis"));
    // Two distinct configurations, repeated.
    std::vector<double> two(6 * 10);
    for (int i = 0; i < 10; ++i)
        std::memcpy(&two[6 * i], &cand[6 * (i % 2)], 6 * sizeof(double));
    assert_int_equal(axyb_plan_select(&c.model, &c.base, &c.tool, two.data(), 10, 4, nullptr, 0,
                                      nullptr, chosen, nullptr, nullptr, &e),
                     AXYB_EDEGENERATE);
    std::printf("two distinct: %s\n", e.message);
    assert_non_null(std::strstr(e.message, "fewer than 3"));
    // With the kinematic parameters 4 pairs (24 residuals) cannot determine them.
    axyb_plan_options ko;
    axyb_plan_options_default(&ko);
    ko.kinematics = 1;
    assert_int_equal(axyb_plan_select(&c.model, &c.base, &c.tool, cand.data(), 30, 4, nullptr, 0,
                                      &ko, chosen, nullptr, nullptr, &e),
                     AXYB_EDEGENERATE);
    std::printf("kinematics, 4 pairs: %s\n", e.message);
    assert_non_null(std::strstr(e.message, "residuals for"));
    // n > count.
    assert_int_equal(axyb_plan_select(&c.model, &c.base, &c.tool, cand.data(), 5, 6, nullptr, 0,
                                      nullptr, chosen, nullptr, nullptr, &e),
                     AXYB_EINVAL);
    // A well-spread pool is fine, with distinct indices.
    assert_int_equal(axyb_plan_select(&c.model, &c.base, &c.tool, cand.data(), 30, 6, nullptr, 0,
                                      nullptr, chosen, nullptr, nullptr, &e),
                     AXYB_OK);
    std::vector<std::size_t> v(chosen, chosen + 6);
    std::sort(v.begin(), v.end());
    assert_true(std::unique(v.begin(), v.end()) == v.end() && v.back() < 30);
    // Sampling needs limits: the PUMA built-in has none, the UR5e has.
    std::vector<double> s(6 * 4);
    assert_int_equal(axyb_plan_sample(&c.model, 1, 4, s.data(), &e), AXYB_EINVAL);
    assert_non_null(std::strstr(e.message, "no limits"));
    axyb_robot_model ur;
    assert_int_equal(axyb_model_builtin("ur5e", &ur, &e), AXYB_OK);
    assert_int_equal(axyb_plan_sample(&ur, 7, 4, s.data(), &e), AXYB_OK);
    std::vector<double> s2(6 * 4);
    assert_int_equal(axyb_plan_sample(&ur, 7, 4, s2.data(), &e), AXYB_OK);
    assert_true(s == s2);
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 6; ++j)
            assert_true(s[6 * i + j] >= ur.link[j].q_min && s[6 * i + j] <= ur.link[j].q_max);
}

// ---- the exchange: against a brute-force evaluation of every swap -------------------------

// The criterion of a set by brute force: N = sum of the pair information
// (axyb_plan_pair_information, checked against finite differences above), one full inverse, then
// log det N (D, larger is better) or the mean predicted variance trace(G C G^T) over the workspace
// via axyb_plan_tool_std (I, smaller is better). Returned as "smaller is better" (-log det for D).
double brute_criterion(const Cell &c, const std::vector<double> &cand,
                       const std::vector<std::size_t> &set, const std::vector<double> &ws,
                       axyb_plan_criterion crit, const Noise &noise)
{
    Mat12 N = Mat12::Zero();
    axyb_error e;
    for (std::size_t i : set) {
        Mat12 I;
        assert_int_equal(axyb_plan_pair_information(&c.model, &c.base, &c.tool, &cand[6 * i],
                                                    noise.sr, noise.sp, I.data(), &e),
                         AXYB_OK);
        N += I;
    }
    if (crit == AXYB_PLAN_D_OPTIMAL)
        return -std::log(N.determinant());
    const Mat12 C = N.inverse();
    double smax = 0, srms = 0;
    assert_int_equal(axyb_plan_tool_std(&c.model, &c.base, &c.tool, C.data(), ws.data(),
                                        ws.size() / 6, &smax, &srms, &e),
                     AXYB_OK);
    return srms * srms;
}

void test_exchange(void **state)
{
    (void)state;
    const Cell c = puma();
    std::mt19937_64 g(77);
    const std::size_t pool = 120, n = 8;
    const std::vector<double> cand = visible_configs(c, g, pool, 50 * kDeg);
    const Noise noise{0.01 * kDeg / std::sqrt(3.0), 0.1 / std::sqrt(3.0)};
    for (int crit = 0; crit < 2; ++crit) {
        double prev = HUGE_VAL;
        std::vector<std::size_t> chosen(n);
        const int passes[3] = {0, 1, 100};
        for (int pi = 0; pi < 3; ++pi) {
            axyb_plan_options o;
            axyb_plan_options_default(&o);
            o.criterion = (axyb_plan_criterion)crit;
            o.sigma_rot = noise.sr;
            o.sigma_pos = noise.sp;
            o.exchange_passes = passes[pi];
            double smax = 0, srms = 0;
            axyb_error e;
            assert_int_equal(axyb_plan_select(&c.model, &c.base, &c.tool, cand.data(), pool, n,
                                              nullptr, 0, &o, chosen.data(), &smax, &srms, &e),
                             AXYB_OK);
            const double v = brute_criterion(c, cand, chosen, cand, o.criterion, noise);
            // The reported std is the chosen set's own: the brute-force I-criterion's root.
            if (crit == AXYB_PLAN_I_OPTIMAL)
                assert_true(std::fabs(std::sqrt(v) - srms) <= 1e-6 * srms);
            std::printf("exchange (%s), %d passes: criterion %.9g, predicted std rms %.5f\n",
                        crit ? "I" : "D", passes[pi], v, srms);
            // More exchange never makes the criterion worse.
            assert_true(v <= prev + 1e-9 * std::fabs(prev));
            prev = v;
        }
        // Converged: no single swap of a chosen configuration for any other candidate improves
        // the criterion (what the exchange promises), evaluated by brute force.
        std::vector<char> in(pool, 0);
        for (std::size_t k : chosen)
            in[k] = 1;
        double best_swap = HUGE_VAL;
        for (std::size_t k = 0; k < n; ++k)
            for (std::size_t i = 0; i < pool; ++i) {
                if (in[i])
                    continue;
                std::vector<std::size_t> s2 = chosen;
                s2[k] = i;
                best_swap = std::min(best_swap, brute_criterion(c, cand, s2, cand,
                                                                (axyb_plan_criterion)crit, noise));
            }
        std::printf("exchange (%s): converged %.9g, best single swap %.9g\n", crit ? "I" : "D",
                    prev, best_swap);
        assert_true(best_swap >= prev - 1e-7 * std::fabs(prev));
    }
}

// ---- planned against random: Monte Carlo on the PUMA ----------------------------------------

double validation_error(const Cell &c, const axyb_result &r, const std::vector<double> &val)
{
    axyb_transform tool;
    axyb_transform_inverse(&r.X, &tool);
    Cell est = c;
    est.base = r.Y;
    est.tool = tool;
    double s = 0;
    const std::size_t n = val.size() / 6;
    for (std::size_t v = 0; v < n; ++v) {
        const axyb_transform P = tool_pose(est, &val[6 * v]), T = tool_pose(c, &val[6 * v]);
        s += std::sqrt((P.t[0] - T.t[0]) * (P.t[0] - T.t[0]) +
                       (P.t[1] - T.t[1]) * (P.t[1] - T.t[1]) +
                       (P.t[2] - T.t[2]) * (P.t[2] - T.t[2]));
    }
    return s / double(n);
}

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void test_planned_beats_random(void **state)
{
    (void)state;
    const Cell c = puma();
    std::mt19937_64 g(2024);
    const std::size_t pool = 500, n = 12;
    const int trials = 100;
    const std::vector<double> cand = visible_configs(c, g, pool, 50 * kDeg);
    const std::vector<double> val = visible_configs(c, g, 30, 50 * kDeg);
    const Noise noise{0.01 * kDeg / std::sqrt(3.0), 0.1 / std::sqrt(3.0)};
    // Planned at the true BASE and TOOL (bench/plan measures how little a rough guess costs).
    axyb_plan_options o;
    axyb_plan_options_default(&o);
    o.sigma_rot = noise.sr;
    o.sigma_pos = noise.sp;
    std::vector<std::size_t> planned(n);
    double smax = 0, srms = 0;
    axyb_error e;
    assert_int_equal(axyb_plan_select(&c.model, &c.base, &c.tool, cand.data(), pool, n, val.data(),
                                      30, &o, planned.data(), &smax, &srms, &e),
                     AXYB_OK);
    std::vector<double> ep, er;
    for (int t = 0; t < trials; ++t) {
        axyb_result r;
        if (calibrate(c, cand.data(), planned, noise, g, &r))
            ep.push_back(validation_error(c, r, val));
        std::vector<std::size_t> rnd(pool);
        for (std::size_t i = 0; i < pool; ++i)
            rnd[i] = i;
        std::shuffle(rnd.begin(), rnd.end(), g);
        rnd.resize(n);
        if (calibrate(c, cand.data(), rnd, noise, g, &r))
            er.push_back(validation_error(c, r, val));
    }
    const double mp = median(ep), mr = median(er);
    std::printf("PUMA, %zu of %zu candidates (50 deg cone), %d trials: median validation error "
                "planned %.4f mm, random %.4f mm, ratio %.3f; predicted std rms %.4f max %.4f\n",
                n, pool, trials, mp, mr, mp / mr, srms, smax);
    assert_true(ep.size() >= (std::size_t)trials * 9 / 10);
    assert_true(er.size() >= (std::size_t)trials * 9 / 10);
    assert_true(mp < mr);
}

} // namespace

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pair_information),
        cmocka_unit_test(test_tool_std),
        cmocka_unit_test(test_next),
        cmocka_unit_test(test_degenerate),
        cmocka_unit_test(test_exchange),
        cmocka_unit_test(test_planned_beats_random),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
