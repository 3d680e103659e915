// Kinematic calibration (axyb_kinematics_solve) through the public C API, checked against an
// independent implementation written here: the prediction A = BASE FK(q) TOOL from axyb_fk, its
// Jacobian by central finite differences, a plain Gauss-Newton least squares, and the rank of
// that Jacobian by SVD. C++ only for Eigen's linear algebra in the reference.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "axyb/axyb.h"
#include "kin_reference.hpp"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

extern "C" { // Debian's cmocka.h has no C++ linkage guards
#include <cmocka.h>
}

namespace
{

using namespace kinref;
constexpr double kDeg = M_PI / 180.0;

// ---- test data ------------------------------------------------------------------------------

struct Cell {
    axyb_robot_model nominal, actual;
    axyb_transform base, tool;
};

void set_rt(double rz, double ry, double rx, double tx, double ty, double tz, axyb_transform *T)
{
    // R = Rz(rz) Ry(ry) Rx(rx) built from axis-angle products.
    double Rz[9], Ry[9], Rx[9], t[9];
    const double z[3] = {0, 0, rz}, y[3] = {0, ry, 0}, x[3] = {rx, 0, 0};
    axyb_rotation_exp(z, Rz);
    axyb_rotation_exp(y, Ry);
    axyb_rotation_exp(x, Rx);
    axyb_transform a, b, c;
    axyb_transform_identity(&a);
    axyb_transform_identity(&b);
    axyb_transform_identity(&c);
    std::memcpy(a.R, Rz, sizeof Rz);
    std::memcpy(b.R, Ry, sizeof Ry);
    std::memcpy(c.R, Rx, sizeof Rx);
    axyb_transform_compose(&a, &b, T);
    axyb_transform_compose(T, &c, T);
    (void)t;
    T->t[0] = tx;
    T->t[1] = ty;
    T->t[2] = tz;
}

Cell puma_cell()
{
    Cell c;
    axyb_error e;
    assert_int_equal(axyb_model_builtin("puma560", &c.nominal, &e), AXYB_OK);
    c.actual = c.nominal;
    // BASE and TOOL of the paper's eq. (41) in spirit: a base far from the tracker, a tool
    // offset of some 60 mm.
    set_rt(3.1, 0.03, 1.6, 164.2, 301.6, -962.8, &c.base);
    set_rt(-3.0, 0.2, 0.15, 9.19, 5.40, 62.63, &c.tool);
    return c;
}

void random_q(std::mt19937_64 &rng, double *q)
{
    static const double lim[6][2] = {{-160, 160}, {-245, 45},  {-45, 225},
                                     {-110, 170}, {-100, 100}, {-266, 266}};
    for (int j = 0; j < 6; ++j) {
        std::uniform_real_distribution<double> u(lim[j][0] * kDeg, lim[j][1] * kDeg);
        q[j] = u(rng);
    }
}

// Samples of the actual robot, Gaussian noise (rad about world axes, length), 0 = none.
std::vector<axyb_kin_sample> make_samples(std::mt19937_64 &rng, const Cell &c, size_t m, double sr,
                                          double sp)
{
    std::vector<axyb_kin_sample> s(m);
    std::normal_distribution<double> n(0.0, 1.0);
    for (auto &x : s) {
        std::memset(&x, 0, sizeof x);
        random_q(rng, x.q);
        x.A = predict(c.actual, c.base, c.tool, x.q);
        double w[3] = {sr * n(rng), sr * n(rng), sr * n(rng)};
        rot_left(w, x.A.R);
        for (int k = 0; k < 3; ++k)
            x.A.t[k] += sp * n(rng);
    }
    return s;
}

// Mean position / rotation error at fresh configurations of the calibrated prediction.
void validation_error(std::mt19937_64 &rng, const Cell &c, const axyb_kin_result &res, int n,
                      double *pos, double *rot)
{
    *pos = *rot = 0;
    for (int i = 0; i < n; ++i) {
        double q[6];
        random_q(rng, q);
        const axyb_transform T = predict(c.actual, c.base, c.tool, q);
        axyb_transform P;
        axyb_error e;
        assert_int_equal(axyb_kin_predict(&res, q, 6, &P, &e), AXYB_OK);
        double d = 0;
        for (int k = 0; k < 3; ++k)
            d += (P.t[k] - T.t[k]) * (P.t[k] - T.t[k]);
        *pos += std::sqrt(d) / n;
        *rot += axyb_rotation_angle_between(P.R, T.R) / n;
    }
}

axyb_status calibrate(const Cell &c, const std::vector<axyb_kin_sample> &s,
                      const axyb_kin_options &o, axyb_kin_result *res,
                      axyb_residual *resid = nullptr, double *cov = nullptr)
{
    axyb_error e;
    const axyb_status st =
        axyb_kinematics_solve(&c.nominal, s.data(), s.size(), &o, res, resid, cov, &e);
    if (st != AXYB_OK)
        print_error("axyb_kinematics_solve: %s: %s\n", axyb_status_name(st), e.message);
    return st;
}

const axyb_kin_param *find(const axyb_kin_result &r, int joint, const char *name)
{
    for (int k = 0; k < r.count; ++k)
        if (r.param[k].joint == joint && std::strcmp(r.param[k].name, name) == 0)
            return &r.param[k];
    return nullptr;
}

Ref ref_of(const axyb_kin_result &r, const Cell &c, bool identified_only)
{
    Ref ref;
    ref.model = c.nominal;
    ref.positions = r.data == AXYB_KIN_POSITIONS;
    // The start's BASE/TOOL: the records' nominal values (rotation corrections 0).
    ref.base = r.start.Y;
    axyb_transform_inverse(&r.start.X, &ref.tool);
    for (int k = 0; k < r.count; ++k)
        if (!identified_only || r.param[k].identified)
            ref.params.push_back(r.param[k]);
    return ref;
}

// Model-3-sized error (theta, alpha +-0.05 deg, d, a +-0.5 mm) on the identified joint
// parameters of r, applied to c.actual; returns the true corrections by parameter index.
std::vector<double> perturb_identified(std::mt19937_64 &rng, const axyb_kin_result &r, Cell *c)
{
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<double> delta(r.count, 0.0);
    for (int k = 0; k < r.count; ++k) {
        const axyb_kin_param &p = r.param[k];
        if (!p.identified || p.group != AXYB_KIN_JOINT)
            continue;
        axyb_dh_link &l = c->actual.link[p.joint - 1];
        const std::string n = p.name;
        const double ang = 0.05 * kDeg * u(rng), len = 0.5 * u(rng);
        if (n == "theta")
            l.theta += (delta[k] = ang);
        else if (n == "alpha")
            l.alpha += (delta[k] = ang);
        else if (n == "beta")
            l.beta += (delta[k] = ang);
        else if (n == "d")
            l.d += (delta[k] = len);
        else if (n == "a")
            l.a += (delta[k] = len);
    }
    return delta;
}

void opts_default(axyb_kin_options *o)
{
    axyb_kin_options_default(o);
}

// ---- tests ----------------------------------------------------------------------------------

// PUMA, 6-D poses: 37 parameters (4 DH per joint, beta2 for the parallel axes 2-3, BASE 6, TOOL
// 6), 30 identifiable (4 per revolute joint + 6: Everett, Driels and Mooring). The fixed ones and
// their reasons; the count and the choice checked against the rank of the reference's numeric
// Jacobian: the 30 are independent, each fixed one is dependent on them.
void test_puma_identifiability(void **)
{
    std::mt19937_64 rng(1);
    Cell c = puma_cell();
    const auto s = make_samples(rng, c, 50, 0, 0);
    axyb_kin_options o;
    opts_default(&o);
    axyb_kin_result r;
    assert_int_equal(calibrate(c, s, o, &r), AXYB_OK);
    assert_int_equal(r.count, 37);
    assert_int_equal((int)axyb_kin_parameter_count(&c.nominal, &o), 37);
    assert_int_equal(r.identified, 30);
    assert_non_null(find(r, 2, "beta"));
    assert_true(find(r, 2, "beta")->identified);
    const char *base_fixed[] = {"theta", "d"};
    for (const char *n : base_fixed) {
        const axyb_kin_param *p = find(r, 1, n);
        assert_false(p->identified);
        assert_string_equal(p->reason, "absorbed by BASE");
    }
    const char *tool_fixed[] = {"theta", "d", "a", "alpha"};
    for (const char *n : tool_fixed) {
        const axyb_kin_param *p = find(r, 6, n);
        assert_false(p->identified);
        assert_string_equal(p->reason, "absorbed by TOOL");
    }
    // d2 and d3 shift along the same (parallel) axis: one of them is redundant with the other.
    const axyb_kin_param *d2 = find(r, 2, "d"), *d3 = find(r, 3, "d");
    assert_true(d2->identified != d3->identified);
    const axyb_kin_param *fx = d2->identified ? d3 : d2;
    assert_string_equal(fx->reason, d2->identified ? "redundant with d2" : "redundant with d3");
    assert_true(r.observability > 0 && std::isfinite(r.condition) && r.condition > 1);

    // Independent rank: numeric Jacobian over all 37 (sigmas 1 mrad : 0.1 mm).
    const Ref all = ref_of(r, c, false);
    const MatX J = num_jacobian(all, VecX::Zero(37), s, 1e-3, 0.1);
    assert_int_equal(num_rank(J, 1e-5), 30);
    MatX Jid(J.rows(), 30);
    int col = 0;
    for (int k = 0; k < 37; ++k)
        if (r.param[k].identified)
            Jid.col(col++) = J.col(k);
    assert_int_equal(num_rank(Jid, 1e-5), 30);
    for (int k = 0; k < 37; ++k) {
        if (r.param[k].identified)
            continue;
        MatX J31(J.rows(), 31);
        J31 << Jid, J.col(k);
        assert_int_equal(num_rank(J31, 1e-5), 30);
    }
}

// Noise-free data from a robot with a random error in every identifiable parameter: each one is
// recovered to 1e-9 (rad, or relative to the arm's 1000 mm scale). With an error in all 37 the
// fixed ones are absorbed exactly: the prediction at new configurations is exact.
void test_noise_free_recovery(void **)
{
    std::mt19937_64 rng(2);
    Cell c = puma_cell();
    axyb_kin_options o;
    opts_default(&o);
    axyb_kin_result r0;
    assert_int_equal(calibrate(c, make_samples(rng, c, 50, 0, 0), o, &r0), AXYB_OK);
    for (int trial = 0; trial < 3; ++trial) {
        Cell t = c;
        const std::vector<double> delta = perturb_identified(rng, r0, &t);
        const auto s = make_samples(rng, t, 50, 0, 0);
        axyb_kin_result r;
        assert_int_equal(calibrate(t, s, o, &r), AXYB_OK);
        assert_int_equal(r.identified, 30);
        for (int k = 0; k < r.count; ++k) {
            const axyb_kin_param &p = r.param[k];
            assert_int_equal(p.identified, r0.param[k].identified);
            if (p.group != AXYB_KIN_JOINT)
                continue;
            const double err = p.estimate - (p.nominal + delta[k]);
            const bool len = !std::strcmp(p.name, "d") || !std::strcmp(p.name, "a");
            if (std::fabs(err) > (len ? 1e-9 * 1000.0 : 1e-9))
                fail_msg("trial %d: %s%d off by %g", trial, p.name, p.joint, err);
        }
        for (int k = 0; k < 9; ++k) {
            assert_true(std::fabs(r.base.R[k] - t.base.R[k]) < 1e-9);
            assert_true(std::fabs(r.tool.R[k] - t.tool.R[k]) < 1e-9);
        }
        for (int k = 0; k < 3; ++k) {
            assert_true(std::fabs(r.base.t[k] - t.base.t[k]) < 1e-6);
            assert_true(std::fabs(r.tool.t[k] - t.tool.t[k]) < 1e-6);
        }
        assert_true(r.rms_position < 1e-8);
        assert_true(r.cv_position < 1e-8);
    }
    // Errors everywhere, including the 7 that cannot be identified.
    Cell t = c;
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int j = 0; j < 6; ++j) {
        t.actual.link[j].theta += 0.05 * kDeg * u(rng);
        t.actual.link[j].alpha += 0.05 * kDeg * u(rng);
        t.actual.link[j].d += 0.5 * u(rng);
        t.actual.link[j].a += 0.5 * u(rng);
    }
    t.actual.link[1].beta = 0.05 * kDeg;
    axyb_kin_result r;
    assert_int_equal(calibrate(t, make_samples(rng, t, 50, 0, 0), o, &r), AXYB_OK);
    double pos, rot;
    validation_error(rng, t, r, 30, &pos, &rot);
    if (pos > 1e-8 || rot > 1e-11)
        fail_msg("all 37 perturbed: validation error %g mm, %g rad", pos, rot);
    // The uncalibrated nominal model is ~1 mm off: the test data are not trivially exact.
    axyb_kin_result nominal = r;
    nominal.model = c.nominal;
    validation_error(rng, t, nominal, 30, &pos, &rot);
    assert_true(pos > 0.1);
}

// Noisy data, known sigma, no robust loss: the estimates and standard deviations equal the
// reference Gauss-Newton's (numeric Jacobian of axyb_fk) on the same identified set. The second
// round gives every third sample its own, 4x larger position sigma (a per-sample noise estimate).
void test_against_reference(void **)
{
    for (int per_sample = 0; per_sample < 2; ++per_sample) {
        std::mt19937_64 rng(3);
        Cell c = puma_cell();
        axyb_kin_options o;
        opts_default(&o);
        axyb_kin_result r0;
        assert_int_equal(calibrate(c, make_samples(rng, c, 40, 0, 0), o, &r0), AXYB_OK);
        perturb_identified(rng, r0, &c);
        const double sr = 0.01 * kDeg, sp = 0.05;
        auto s = make_samples(rng, c, 40, sr, sp);
        if (per_sample) {
            std::normal_distribution<double> nd(0.0, 1.0);
            for (size_t i = 0; i < s.size(); i += 3) {
                s[i].sigma_pos = 4 * sp;
                for (int k = 0; k < 3; ++k)
                    s[i].A.t[k] += std::sqrt(15.0) * sp * nd(rng); // total 4 sp
            }
        }
        o.sigma_rot = sr;
        o.sigma_pos = sp;
        o.robust = 0;
        axyb_kin_result r;
        assert_int_equal(calibrate(c, s, o, &r), AXYB_OK);
        const Ref ref = ref_of(r, c, true);
        MatX cov;
        const VecX x = gauss_newton(ref, s, sr, sp, &cov);
        int idx = 0;
        for (int k = 0; k < r.count; ++k) {
            const axyb_kin_param &p = r.param[k];
            if (!p.identified)
                continue;
            const double ref_est = p.nominal + x[idx];
            const double ref_std = std::sqrt(cov(idx, idx));
            if (std::fabs(p.estimate - ref_est) > 1e-4 * ref_std)
                fail_msg("%s%d: %.12g against the reference %.12g (std %g)", p.name, p.joint,
                         p.estimate, ref_est, ref_std);
            if (std::fabs(p.std / ref_std - 1.0) > 1e-4)
                fail_msg("%s%d: std %g against the reference %g", p.name, p.joint, p.std, ref_std);
            ++idx;
        }
        assert_true(std::fabs(r.sigma_rot - sr) < 1e-15 && std::fabs(r.sigma_pos - sp) < 1e-15);
    }
}

// The covariance against Monte Carlo: 200 noisy trials of one robot and one set of
// configurations (m = 30, Gaussian noise, sigmas estimated). The empirical standard deviation of
// every identified parameter's error must match the mean predicted one within 20%. Likewise the
// 12x12 BASE/TOOL block that axyb_kin_to_result makes of the covariance (what axybd publishes and
// guidance and drift use): the std_* of each BASE/TOOL rotation (log(R_est R_true^T), about the
// flange resp. world axes) and translation error, and, for the off-diagonal terms too, the mean
// squared Mahalanobis distance e^T C^-1 e of the 12-vector, which must be 12 within 20%.
void test_monte_carlo_covariance(void **)
{
    std::mt19937_64 rng(4);
    Cell c = puma_cell();
    axyb_kin_options o;
    opts_default(&o);
    enum { M = 30, TRIALS = 200 };
    const auto ex = make_samples(rng, c, M, 0, 0);
    axyb_kin_result r0;
    assert_int_equal(calibrate(c, ex, o, &r0), AXYB_OK);
    perturb_identified(rng, r0, &c);
    // Exact samples of the perturbed robot at fixed configurations.
    std::vector<axyb_kin_sample> base = ex;
    for (auto &x : base)
        x.A = predict(c.actual, c.base, c.tool, x.q);
    axyb_kin_result rt;
    o.folds = 0;
    assert_int_equal(calibrate(c, base, o, &rt), AXYB_OK); // the truth: exact data
    const int n = rt.count;
    std::vector<double> sum(n, 0), sum2(n, 0), pred(n, 0);
    std::normal_distribution<double> nd(0.0, 1.0);
    const double sr = 0.01 * kDeg, sp = 0.05;
    // BASE/TOOL in solve.h's order: TOOL rotation, TOOL translation (flange axes), BASE rotation,
    // BASE translation (world axes).
    double bt_sum[12] = {}, bt_sum2[12] = {}, bt_pred[12] = {}, maha = 0;
    std::vector<double> cov((size_t)n * (size_t)n);
    for (int t = 0; t < TRIALS; ++t) {
        std::vector<axyb_kin_sample> s = base;
        for (auto &x : s) {
            double w[3] = {sr * nd(rng), sr * nd(rng), sr * nd(rng)};
            rot_left(w, x.A.R);
            for (int k = 0; k < 3; ++k)
                x.A.t[k] += sp * nd(rng);
        }
        axyb_kin_result r;
        assert_int_equal(calibrate(c, s, o, &r, nullptr, cov.data()), AXYB_OK);
        axyb_result out;
        axyb_kin_to_result(&r, cov.data(), &out);
        assert_int_equal(out.has_covariance, 1);
        axyb_transform tool;
        axyb_transform_inverse(&out.X, &tool);
        Eigen::Matrix<double, 12, 1> e12;
        const axyb_transform *est[2] = {&tool, &out.Y}, *tru[2] = {&rt.tool, &rt.base};
        const double *sd[4] = {out.std_tool_rot, out.std_tool_pos, out.std_base_rot,
                               out.std_base_pos};
        for (int b = 0; b < 2; ++b) {
            double RT[9], D[9], w[3];
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j)
                    RT[3 * i + j] = tru[b]->R[3 * j + i];
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) {
                    D[3 * i + j] = 0;
                    for (int k = 0; k < 3; ++k)
                        D[3 * i + j] += est[b]->R[3 * i + k] * RT[3 * k + j];
                }
            axyb_rotation_log(D, w);
            for (int k = 0; k < 3; ++k) {
                e12[6 * b + k] = w[k];
                e12[6 * b + 3 + k] = est[b]->t[k] - tru[b]->t[k];
            }
        }
        for (int k = 0; k < 12; ++k) {
            bt_sum[k] += e12[k];
            bt_sum2[k] += e12[k] * e12[k];
            bt_pred[k] += sd[k / 3][k % 3] * sd[k / 3][k % 3];
        }
        const Eigen::Map<const Eigen::Matrix<double, 12, 12, Eigen::RowMajor>> C(out.covariance);
        maha += e12.dot(C.ldlt().solve(e12)) / TRIALS;
        for (int k = 0; k < n; ++k) {
            if (!r.param[k].identified || r.param[k].group == AXYB_KIN_BASE ||
                r.param[k].group == AXYB_KIN_TOOL)
                continue;
            const double e = r.param[k].estimate - rt.param[k].estimate;
            sum[k] += e;
            sum2[k] += e * e;
            pred[k] += r.param[k].std * r.param[k].std;
        }
    }
    double lo = HUGE_VAL, hi = 0;
    for (int k = 0; k < n; ++k) {
        if (pred[k] == 0)
            continue;
        const double mean = sum[k] / TRIALS;
        const double emp = std::sqrt((sum2[k] - TRIALS * mean * mean) / (TRIALS - 1));
        const double ratio = emp / std::sqrt(pred[k] / TRIALS);
        lo = std::fmin(lo, ratio);
        hi = std::fmax(hi, ratio);
    }
    std::printf("monte carlo (%d trials, m=%d): empirical/predicted std of the identified model "
                "parameters %.3f..%.3f\n",
                TRIALS, M, lo, hi);
    assert_true(lo > 0.8 && hi < 1.2);
    static const char *const block[4] = {"TOOL rotation", "TOOL translation", "BASE rotation",
                                         "BASE translation"};
    double bt_lo = HUGE_VAL, bt_hi = 0;
    for (int k = 0; k < 12; ++k) {
        const double mean = bt_sum[k] / TRIALS;
        const double emp = std::sqrt((bt_sum2[k] - TRIALS * mean * mean) / (TRIALS - 1));
        const double ratio = emp / std::sqrt(bt_pred[k] / TRIALS);
        std::printf("  %s %c: empirical std %.3g, predicted %.3g (%.3f)\n", block[k / 3],
                    "xyz"[k % 3], emp, std::sqrt(bt_pred[k] / TRIALS), ratio);
        bt_lo = std::fmin(bt_lo, ratio);
        bt_hi = std::fmax(bt_hi, ratio);
    }
    std::printf("monte carlo: empirical/predicted std of BASE/TOOL (axyb_kin_to_result) "
                "%.3f..%.3f, mean Mahalanobis^2 %.2f (12 expected)\n",
                bt_lo, bt_hi, maha);
    assert_true(bt_lo > 0.8 && bt_hi < 1.2);
    assert_true(maha > 0.8 * 12 && maha < 1.2 * 12);
}

// A 0.05 deg tilt between the parallel axes 2 and 3 (Hayati's beta2): recovered with beta,
// not expressible without it (standard DH can only approximate it, the error stays).
void test_hayati_beta(void **)
{
    std::mt19937_64 rng(5);
    Cell c = puma_cell();
    c.actual.link[1].beta = 0.05 * kDeg;
    const auto s = make_samples(rng, c, 50, 0, 0);
    axyb_kin_options o;
    opts_default(&o);
    axyb_kin_result with, without;
    assert_int_equal(calibrate(c, s, o, &with), AXYB_OK);
    const axyb_kin_param *b = find(with, 2, "beta");
    assert_non_null(b);
    assert_true(b->identified);
    assert_true(std::fabs(b->estimate - 0.05 * kDeg) < 1e-9);
    double pw, rw, po, ro;
    validation_error(rng, c, with, 30, &pw, &rw);
    o.hayati = 0;
    assert_int_equal(calibrate(c, s, o, &without), AXYB_OK);
    assert_null(find(without, 2, "beta"));
    assert_int_equal(without.count, 36);
    std::mt19937_64 rng2(55);
    validation_error(rng2, c, without, 30, &po, &ro);
    std::printf("0.05 deg tilt of axes 2-3: validation error with beta %.3g mm, without %.3g mm\n",
                pw, po);
    assert_true(pw < 1e-8);
    assert_true(po > 0.01);
    assert_true(without.rms_position > 0.01);
}

// Positions only (a laser tracker's reflector): TOOL is a point (3 parameters), 34 in all.
// Identifiable: 27 = 30 - 3. The tool orientation is gone, and with it what absorbed the last
// joint's 4 parameters: theta6, d6, a6, alpha6 and the point form one point in joint 6's frame
// (3 numbers), so 4 of those 7 are redundant; theta1, d1 (BASE) and d2/d3 as for poses.
void test_positions_identifiability(void **)
{
    std::mt19937_64 rng(6);
    Cell c = puma_cell();
    const auto s = make_samples(rng, c, 50, 0, 0);
    axyb_kin_options o;
    opts_default(&o);
    o.data = AXYB_KIN_POSITIONS;
    axyb_kin_result r;
    assert_int_equal(calibrate(c, s, o, &r), AXYB_OK);
    assert_int_equal(r.count, 34);
    assert_int_equal(r.identified, 27);
    assert_null(find(r, 0, "tool_rx"));
    const Ref all = ref_of(r, c, false);
    const MatX J = num_jacobian(all, VecX::Zero(34), s, 1, 0.1);
    assert_int_equal(num_rank(J, 1e-5), 27);
    // With a perturbed robot: positions predicted exactly at new configurations.
    Cell t = c;
    perturb_identified(rng, r, &t);
    t.actual.link[0].theta += 0.03 * kDeg; // not identifiable: absorbed by BASE
    axyb_kin_result r2;
    assert_int_equal(calibrate(t, make_samples(rng, t, 50, 0, 0), o, &r2), AXYB_OK);
    double pos, rot;
    validation_error(rng, t, r2, 30, &pos, &rot);
    if (pos > 1e-8)
        fail_msg("positions: validation error %g mm", pos);
    assert_true(r2.cv_rotation == 0.0);
}

// A general (URDF-convention) chain built here: six revolute joints with origins (a PUMA-like
// arm), a tip; every origin off by a random 0.5 mm / 0.05 deg. Recovered in position: the
// calibrated chain predicts the tool exactly at new configurations.
void test_urdf_chain(void **)
{
    std::mt19937_64 rng(7);
    Cell c = puma_cell();
    axyb_robot_model &m = c.nominal;
    std::memset(&m, 0, sizeof m);
    std::snprintf(m.name, sizeof m.name, "chain6");
    m.convention = AXYB_CHAIN_URDF;
    m.joints = 6;
    const double org[6][6] = {{0, 0, 0, 0, 0, 0},         {0, 0, 0, -M_PI / 2, 0, 0},
                              {431.8, 0, 149.1, 0, 0, 0}, {-20.3, -433.1, 0, M_PI / 2, 0, 0},
                              {0, 0, 0, -M_PI / 2, 0, 0}, {0, 0, 0, M_PI / 2, 0, 0}};
    for (int j = 0; j < 6; ++j) {
        axyb_dh_link &l = m.link[j];
        l.type = AXYB_JOINT_REVOLUTE;
        set_rt(org[j][5], org[j][4], org[j][3], org[j][0], org[j][1], org[j][2], &l.origin);
        l.axis[2] = 1.0;
    }
    set_rt(0, 0, 0, 0, 0, 56.25, &m.tip);
    c.actual = m;
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int j = 0; j < 6; ++j) {
        double w[3] = {0.05 * kDeg * u(rng), 0.05 * kDeg * u(rng), 0.05 * kDeg * u(rng)};
        rot_left(w, c.actual.link[j].origin.R);
        for (int k = 0; k < 3; ++k)
            c.actual.link[j].origin.t[k] += 0.5 * u(rng);
    }
    axyb_kin_options o;
    opts_default(&o);
    for (int mode = 0; mode < 2; ++mode) {
        o.data = mode ? AXYB_KIN_POSITIONS : AXYB_KIN_POSES;
        const auto s = make_samples(rng, c, 60, 0, 0);
        axyb_kin_result r;
        assert_int_equal(calibrate(c, s, o, &r), AXYB_OK);
        assert_int_equal(r.count, mode ? 51 : 54);
        const Ref all = ref_of(r, c, false);
        const MatX J = num_jacobian(all, VecX::Zero(r.count), s, 1e-3, 0.1);
        assert_int_equal(r.identified, num_rank(J, 1e-5));
        double pos, rot;
        validation_error(rng, c, r, 30, &pos, &rot);
        std::printf("general chain, %s: %d of %d identified, validation error %.3g mm\n",
                    mode ? "positions" : "poses", r.identified, r.count, pos);
        if (pos > 1e-8)
            fail_msg("general chain: validation error %g mm", pos);
        int bad = 0;
        for (int k = 0; k < r.count; ++k)
            bad += !r.param[k].identified && r.param[k].reason[0] == '\0';
        assert_int_equal(bad, 0);
        // The calibrated model is a valid model of the same convention.
        axyb_error e;
        assert_int_equal(axyb_model_validate(&r.model, &e), AXYB_OK);
        assert_int_equal(r.model.convention, AXYB_CHAIN_URDF);
    }
}

// Modified DH (Craig's PUMA 560 table: beta3 for the parallel axes 2-3) and a standard-DH arm
// whose first joint is prismatic (a lift): the counts equal the reference's numeric rank, every
// identified parameter of a random robot error is recovered, the prediction is exact.
void test_modified_and_prismatic(void **)
{
    std::mt19937_64 rng(11);
    for (int variant = 0; variant < 2; ++variant) {
        Cell c = puma_cell();
        axyb_robot_model &m = c.nominal;
        if (variant == 0) {
            // alpha_{i-1} (deg), a_{i-1}, d_i, theta_i offset (deg); Craig, 3rd ed., Fig. 3.21.
            static const double t[6][4] = {{0, 0, 0, 0},          {-90, 0, 0, 0},
                                           {0, 431.8, 149.09, 0}, {-90, -20.32, 433.07, 0},
                                           {90, 0, 0, 0},         {-90, 0, 0, 0}};
            m.convention = AXYB_DH_MODIFIED;
            for (int j = 0; j < 6; ++j) {
                m.link[j].alpha = t[j][0] * kDeg;
                m.link[j].a = t[j][1];
                m.link[j].d = t[j][2];
                m.link[j].theta = t[j][3] * kDeg;
            }
        } else {
            m.link[0].type = AXYB_JOINT_PRISMATIC; // a lift along the base z axis
            m.link[0].theta = 0.3;
            m.link[0].d = 100.0;
        }
        c.actual = m;
        axyb_kin_options o;
        opts_default(&o);
        auto gen = [&](const Cell &cc, size_t n) {
            auto s = make_samples(rng, cc, n, 0, 0);
            if (variant == 1) {
                std::uniform_real_distribution<double> lift(0.0, 300.0);
                for (auto &x : s) {
                    x.q[0] = lift(rng);
                    x.A = predict(cc.actual, cc.base, cc.tool, x.q);
                }
            }
            return s;
        };
        axyb_kin_result r0;
        const auto s0 = gen(c, 50);
        assert_int_equal(calibrate(c, s0, o, &r0), AXYB_OK);
        const Ref all = ref_of(r0, c, false);
        const int rank = num_rank(num_jacobian(all, VecX::Zero(r0.count), s0, 1e-3, 0.1), 1e-5);
        std::printf("%s: %d of %d identified (reference rank %d)\n",
                    variant ? "prismatic joint 1" : "modified DH", r0.identified, r0.count, rank);
        assert_int_equal(r0.identified, rank);
        assert_int_equal(r0.identified, variant ? 28 : 30); // 4R + 2P + 6
        if (variant == 0) {
            assert_non_null(find(r0, 3, "beta"));
            assert_true(find(r0, 3, "beta")->identified);
        }
        Cell t = c;
        const std::vector<double> delta = perturb_identified(rng, r0, &t);
        axyb_kin_result r;
        assert_int_equal(calibrate(t, gen(t, 50), o, &r), AXYB_OK);
        for (int k = 0; k < r.count; ++k) {
            const axyb_kin_param &p = r.param[k];
            if (p.group != AXYB_KIN_JOINT || !p.identified)
                continue;
            const double err = p.estimate - (p.nominal + delta[k]);
            const bool len = !std::strcmp(p.name, "d") || !std::strcmp(p.name, "a");
            if (std::fabs(err) > (len ? 1e-6 : 1e-9))
                fail_msg("variant %d: %s%d off by %g", variant, p.name, p.joint, err);
        }
    }
}

// Every built-in model, 6-D poses and positions: the identified count equals the reference's
// numeric rank, and a random error on the identified parameters is predicted exactly afterwards.
// Expected from theory (4 per revolute joint + 6; positions: 3 fewer): puma560 30/27, ur5e and
// ur10e 30/27 (beta2 and beta3 for the three parallel axes 2-3-4), panda 34/31 (7 joints).
void test_builtin_models(void **)
{
    std::mt19937_64 rng(12);
    struct {
        const char *name;
        int count, identified;
    } const models[] = {
        {"puma560", 37, 30}, {"ur5e", 38, 30}, {"ur10e", 38, 30}, {"panda", 40, 34}};
    for (const auto &md : models) {
        for (int positions = 0; positions < 2; ++positions) {
            Cell c = puma_cell();
            axyb_error e;
            assert_int_equal(axyb_model_builtin(md.name, &c.nominal, &e), AXYB_OK);
            c.actual = c.nominal;
            const int n = c.nominal.joints;
            auto gen = [&](const Cell &cc, size_t m) {
                std::vector<axyb_kin_sample> s(m);
                for (auto &x : s) {
                    std::memset(&x, 0, sizeof x);
                    for (int j = 0; j < n; ++j) {
                        const axyb_dh_link &l = cc.nominal.link[j];
                        const double lo = l.has_limits ? l.q_min : -M_PI,
                                     hi = l.has_limits ? l.q_max : M_PI;
                        x.q[j] = std::uniform_real_distribution<double>(lo, hi)(rng);
                    }
                    x.A = predict(cc.actual, cc.base, cc.tool, x.q);
                }
                return s;
            };
            axyb_kin_options o;
            opts_default(&o);
            o.data = positions ? AXYB_KIN_POSITIONS : AXYB_KIN_POSES;
            const auto s0 = gen(c, 60);
            axyb_kin_result r0;
            assert_int_equal(calibrate(c, s0, o, &r0), AXYB_OK);
            const Ref all = ref_of(r0, c, false);
            const int rank = num_rank(num_jacobian(all, VecX::Zero(r0.count), s0, 1e-3, 0.1), 1e-5);
            std::printf("%s, %s: %d of %d identified (reference rank %d)\n", md.name,
                        positions ? "positions" : "poses", r0.identified, r0.count, rank);
            assert_int_equal(r0.identified, rank);
            assert_int_equal(r0.count, md.count - (positions ? 3 : 0));
            assert_int_equal(r0.identified, md.identified - (positions ? 3 : 0));
            Cell t = c;
            perturb_identified(rng, r0, &t);
            axyb_kin_result r;
            assert_int_equal(calibrate(t, gen(t, 60), o, &r), AXYB_OK);
            double pos = 0;
            for (int v = 0; v < 20; ++v) {
                const auto x = gen(t, 1)[0];
                axyb_transform P;
                assert_int_equal(axyb_kin_predict(&r, x.q, (size_t)n, &P, &e), AXYB_OK);
                for (int k = 0; k < 3; ++k)
                    pos = std::fmax(pos, std::fabs(P.t[k] - x.A.t[k]));
            }
            if (pos > 1e-8)
                fail_msg("%s: validation error %g mm", md.name, pos);
        }
    }
}

// Gross outliers: 3 of 50 samples 20 mm off are flagged (position), the others not, and the
// estimate matches the calibration without them.
void test_outliers(void **)
{
    std::mt19937_64 rng(8);
    Cell c = puma_cell();
    axyb_kin_options o;
    opts_default(&o);
    auto s = make_samples(rng, c, 50, 0.005 * kDeg, 0.03);
    const auto clean = s;
    for (int i : {4, 17, 33})
        s[i].A.t[1] += 20.0;
    std::vector<axyb_residual> res(50);
    axyb_kin_result r;
    assert_int_equal(calibrate(c, s, o, &r, res.data()), AXYB_OK);
    for (int i = 0; i < 50; ++i) {
        const bool bad = i == 4 || i == 17 || i == 33;
        if (bad != (res[i].outlier != 0))
            fail_msg("sample %d: outlier flag %u", i, res[i].outlier);
        if (bad)
            assert_true(res[i].outlier & AXYB_OUTLIER_POSITION);
    }
    assert_int_equal(r.outliers, 3);
    std::vector<axyb_kin_sample> kept;
    for (int i = 0; i < 50; ++i)
        if (i != 4 && i != 17 && i != 33)
            kept.push_back(clean[i]);
    axyb_kin_result rc;
    assert_int_equal(calibrate(c, kept, o, &rc), AXYB_OK);
    for (int k = 0; k < r.count; ++k)
        if (r.param[k].identified)
            assert_true(std::fabs(r.param[k].estimate - rc.param[k].estimate) <
                        1e-6 + 1e-3 * r.param[k].std);
}

// Too few samples, degenerate motion, bad input: named errors.
void test_errors(void **)
{
    std::mt19937_64 rng(9);
    Cell c = puma_cell();
    axyb_kin_options o;
    opts_default(&o);
    axyb_kin_result r;
    axyb_error e;
    auto s = make_samples(rng, c, 6, 0, 0); // 36 residuals for 37 parameters
    assert_int_equal(axyb_kinematics_solve(&c.nominal, s.data(), 6, &o, &r, nullptr, nullptr, &e),
                     AXYB_EDEGENERATE);
    assert_non_null(std::strstr(e.message, "too few samples"));
    assert_non_null(std::strstr(e.message, "37 parameters"));
    // Only joint 1 moves: BASE and TOOL are not determined.
    s = make_samples(rng, c, 30, 0, 0);
    for (auto &x : s) {
        for (int j = 1; j < 6; ++j)
            x.q[j] = 0.3 * j;
        x.A = predict(c.actual, c.base, c.tool, x.q);
    }
    assert_int_equal(axyb_kinematics_solve(&c.nominal, s.data(), 30, &o, &r, nullptr, nullptr, &e),
                     AXYB_EDEGENERATE);
    std::printf("one joint moving: %s\n", e.message);
    // Positions only, all at one point: degenerate.
    o.data = AXYB_KIN_POSITIONS;
    for (auto &x : s)
        for (int j = 0; j < 6; ++j)
            x.q[j] = 0.1;
    assert_int_equal(axyb_kinematics_solve(&c.nominal, s.data(), 30, &o, &r, nullptr, nullptr, &e),
                     AXYB_EDEGENERATE);
    o.data = AXYB_KIN_POSES;
    // Bad input names the sample.
    s = make_samples(rng, c, 30, 0, 0);
    s[12].q[3] = NAN;
    assert_int_equal(axyb_kinematics_solve(&c.nominal, s.data(), 30, &o, &r, nullptr, nullptr, &e),
                     AXYB_EINPUT);
    assert_int_equal(e.index, 12);
    assert_non_null(std::strstr(e.message, "sample 12: q4"));
    s[12].q[3] = 0;
    s[7].A.R[0] = 2.0;
    assert_int_equal(axyb_kinematics_solve(&c.nominal, s.data(), 30, &o, &r, nullptr, nullptr, &e),
                     AXYB_EINPUT);
    assert_int_equal(e.index, 7);
    assert_int_equal(axyb_kinematics_solve(nullptr, s.data(), 30, &o, &r, nullptr, nullptr, &e),
                     AXYB_EINVAL);
    o.rank_tol = 0;
    assert_int_equal(axyb_kinematics_solve(&c.nominal, s.data(), 30, &o, &r, nullptr, nullptr, &e),
                     AXYB_EINVAL);
}

// The covariance output: count x count, zero rows for fixed parameters, its diagonal the stds.
// The diagnostics against the reference: observability (O1) and condition against the SVD of the
// reference's numeric Jacobian of the identified set, the cross-validation against a k-fold
// refit by the reference's Gauss-Newton.
void test_covariance_output(void **)
{
    std::mt19937_64 rng(10);
    Cell c = puma_cell();
    axyb_kin_options o;
    opts_default(&o);
    const auto s = make_samples(rng, c, 40, 0.01 * kDeg, 0.05);
    std::vector<double> cov(37 * 37, -1.0);
    axyb_kin_result r;
    assert_int_equal(calibrate(c, s, o, &r, nullptr, cov.data()), AXYB_OK);

    // kinematics.h's definition: the Jacobian at the start (nominal model, the start's BASE/TOOL),
    // rows weighted by the sigmas of the identifiability test (none given: the start's, see
    // start_state), each column scaled to unit norm; O1 = geometric mean of the singular values
    // of the identified columns / sqrt(samples), condition = largest / smallest. They agree to
    // ~1e-9 (central differences); a wrong weight ratio of 3 moves O1 by 4%, the condition by 6%.
    const Ref id = ref_of(r, c, true);
    const double wr = r.start.sigma_rot, wp = r.start.sigma_pos;
    MatX J = num_jacobian(id, VecX::Zero(r.identified), s, wr, wp);
    for (Eigen::Index k = 0; k < J.cols(); ++k)
        J.col(k).normalize();
    const VecX sv = Eigen::JacobiSVD<MatX>(J).singularValues();
    const double o1 = std::exp(sv.array().log().mean()) / std::sqrt((double)s.size());
    const double cond = sv[0] / sv[sv.size() - 1];
    std::printf("observability %.6g (reference %.6g), condition %.6g (reference %.6g)\n",
                r.observability, o1, r.condition, cond);
    assert_true(std::fabs(r.observability / o1 - 1) < 1e-3);
    assert_true(std::fabs(r.condition / cond - 1) < 1e-3);

    // Cross-validation: sample i in fold i mod 5, each fold refitted on the others with the full
    // fit's identified set and sigmas (plain least squares), the held-out distance and angle.
    // The held-out error includes the held-out noise, the fit residual does not all of it.
    assert_int_equal(r.folds, 5);
    assert_int_equal(r.outliers, 0); // else the folds would exclude them too
    double cvp = 0, cvr = 0;
    for (int f = 0; f < 5; ++f) {
        std::vector<axyb_kin_sample> train;
        for (size_t i = 0; i < s.size(); ++i)
            if ((int)(i % 5) != f)
                train.push_back(s[i]);
        // Gauss-Newton as the reference's, stopped once the step is negligible: its own 1e-13
        // is below the finite differences' noise, and its 30 iterations a minute of the
        // sanitizer build.
        VecX x = VecX::Zero(r.identified);
        for (int it = 0; it < 10; ++it) {
            const MatX Jf = num_jacobian(id, x, train, r.sigma_rot, r.sigma_pos);
            const VecX rf = residuals(id, x, train, r.sigma_rot, r.sigma_pos);
            const VecX dx = (Jf.transpose() * Jf).ldlt().solve(-Jf.transpose() * rf);
            x += dx;
            if (dx.norm() < 1e-9 * (1 + x.norm()))
                break;
        }
        axyb_robot_model m;
        axyb_transform b, t;
        apply(id, x, &m, &b, &t);
        for (size_t i = (size_t)f; i < s.size(); i += 5) {
            const axyb_transform P = predict(m, b, t, s[i].q);
            double d = 0;
            for (int k = 0; k < 3; ++k)
                d += (P.t[k] - s[i].A.t[k]) * (P.t[k] - s[i].A.t[k]);
            cvp += std::sqrt(d) / (double)s.size();
            cvr += axyb_rotation_angle_between(P.R, s[i].A.R) / (double)s.size();
        }
    }
    std::printf("cross-validated %.6g mm, %.6g rad (reference %.6g mm, %.6g rad); fit rms %.6g "
                "mm\n",
                r.cv_position, r.cv_rotation, cvp, cvr, r.rms_position);
    assert_true(std::fabs(r.cv_position / cvp - 1) < 1e-3);
    assert_true(std::fabs(r.cv_rotation / cvr - 1) < 1e-3);
    assert_true(r.cv_position > r.rms_position);
    for (int k = 0; k < 37; ++k) {
        const double d = cov[k * 37 + k];
        if (r.param[k].identified)
            assert_true(std::fabs(std::sqrt(d) - r.param[k].std) <= 1e-12 * r.param[k].std);
        else
            assert_true(d == 0.0 && r.param[k].std == 0.0);
    }
    axyb_result out;
    axyb_kin_to_result(&r, cov.data(), &out);
    assert_int_equal(out.has_covariance, 1);
    for (int a = 0; a < 12; ++a)
        for (int b = 0; b < 12; ++b)
            assert_true(out.covariance[12 * a + b] == out.covariance[12 * b + a]);
    axyb_transform tool;
    axyb_transform_inverse(&out.X, &tool);
    for (int k = 0; k < 3; ++k)
        assert_true(std::fabs(tool.t[k] - r.tool.t[k]) < 1e-9);
    assert_true(std::fabs(out.std_base_pos[0] - find(r, 0, "base_tx")->std) <= 1e-15);
    assert_true(r.folds == 5 && r.cv_position > 0 && r.cv_position < 0.5);
}

// Issue 10 item 1 (audit G2): one huge tracker translation among noisy samples. The calibration's
// characteristic length was the RMS spread of all A translations, so the sigma floors grew with
// the outlier: at 1e30 TOOL came out ~1e8 mm, rms 2.4e8, exit 0 in axyb-solve. Now the sample is
// flagged and the result stays at the clean one (or, at least, the solve refuses it by index).
void test_huge_translation(void **)
{
    std::mt19937_64 rng(12);
    Cell c = puma_cell();
    axyb_kin_options o;
    opts_default(&o);
    const auto clean = make_samples(rng, c, 60, 0.005 * kDeg, 0.05);
    axyb_kin_result r0;
    assert_int_equal(calibrate(c, clean, o, &r0), AXYB_OK);
    for (double v : {1e12, 1e30, 1e70}) {
        auto s = clean;
        s[5].A.t[0] = v;
        std::vector<axyb_residual> res(s.size());
        axyb_kin_result r;
        axyb_error e;
        const axyb_status st =
            axyb_kinematics_solve(&c.nominal, s.data(), s.size(), &o, &r, res.data(), nullptr, &e);
        if (st == AXYB_EINPUT) {
            assert_int_equal(e.index, 5);
            continue;
        }
        if (st != AXYB_OK)
            fail_msg("a_tx = %g: %s: %s", v, axyb_status_name(st), e.message);
        assert_true(res[5].outlier != 0);
        double dt = 0, db = 0;
        for (int k = 0; k < 3; ++k) {
            dt = std::fmax(dt, std::fabs(r.tool.t[k] - r0.tool.t[k]));
            db = std::fmax(db, std::fabs(r.base.t[k] - r0.base.t[k]));
        }
        if (!(dt < 0.1 && db < 0.1))
            fail_msg("a_tx = %g: TOOL off the clean fit by %g, BASE by %g", v, dt, db);
        if (!(r.sigma_pos < 2.0 * r0.sigma_pos && r.rms_position < 2.0 * r0.rms_position &&
              r.cv_position < 2.0 * r0.cv_position))
            fail_msg("a_tx = %g: sigma_pos %g (clean %g), rms %g (%g), cv %g (%g)", v, r.sigma_pos,
                     r0.sigma_pos, r.rms_position, r0.rms_position, r.cv_position, r0.cv_position);
        for (int k = 0; k < r.count; ++k)
            if (r.param[k].identified && !(r.param[k].std < 2.0 * r0.param[k].std))
                fail_msg("a_tx = %g: %s std %g, clean %g", v, r.param[k].name, r.param[k].std,
                         r0.param[k].std);
    }
}

} // namespace

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_puma_identifiability),
        cmocka_unit_test(test_noise_free_recovery),
        cmocka_unit_test(test_against_reference),
        cmocka_unit_test(test_monte_carlo_covariance),
        cmocka_unit_test(test_hayati_beta),
        cmocka_unit_test(test_positions_identifiability),
        cmocka_unit_test(test_urdf_chain),
        cmocka_unit_test(test_modified_and_prismatic),
        cmocka_unit_test(test_builtin_models),
        cmocka_unit_test(test_outliers),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_covariance_output),
        cmocka_unit_test(test_huge_translation),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
