// Drift watch (drift.h): the prediction test of one station against a calibration and its
// covariance, the explanation of a run of failing stations by a BASE, TOOL or joint change, and
// the chi-square and F distributions the tests need.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include "axyb/drift.h"
#include "refine.hpp"

namespace axyb
{
namespace
{

using Mat6 = Eigen::Matrix<double, 6, 6>;

// ---- distributions ---------------------------------------------------------------------------

// Regularised lower incomplete gamma P(a, x): its series below x = a + 1, else 1 minus the
// continued fraction of Q (Numerical Recipes, 3rd ed., 6.2); both converge fast there.
double gamma_p(double a, double x)
{
    if (x <= 0)
        return 0.0;
    const double lg = std::lgamma(a);
    if (x < a + 1.0) {
        double ap = a, del = 1.0 / a, sum = del;
        for (int n = 0; n < 10000; ++n) {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if (std::fabs(del) < std::fabs(sum) * 1e-16)
                break;
        }
        return std::min(1.0, sum * std::exp(-x + a * std::log(x) - lg));
    }
    // Lentz's method for the continued fraction of Q(a, x).
    const double tiny = 1e-300;
    double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
    for (int i = 1; i < 10000; ++i) {
        const double an = -i * (i - a);
        b += 2.0;
        d = an * d + b;
        if (std::fabs(d) < tiny)
            d = tiny;
        c = b + an / c;
        if (std::fabs(c) < tiny)
            c = tiny;
        d = 1.0 / d;
        const double del = d * c;
        h *= del;
        if (std::fabs(del - 1.0) < 1e-16)
            break;
    }
    return std::max(0.0, 1.0 - std::exp(-x + a * std::log(x) - lg) * h);
}

// Upper Q(a, x) = 1 - P without the cancellation where Q is tiny: the continued fraction itself.
double gamma_q(double a, double x)
{
    if (x <= 0)
        return 1.0;
    if (x < a + 1.0)
        return 1.0 - gamma_p(a, x);
    const double lg = std::lgamma(a);
    const double tiny = 1e-300;
    double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
    for (int i = 1; i < 10000; ++i) {
        const double an = -i * (i - a);
        b += 2.0;
        d = an * d + b;
        if (std::fabs(d) < tiny)
            d = tiny;
        c = b + an / c;
        if (std::fabs(c) < tiny)
            c = tiny;
        d = 1.0 / d;
        const double del = d * c;
        h *= del;
        if (std::fabs(del - 1.0) < 1e-16)
            break;
    }
    return std::min(1.0, std::exp(-x + a * std::log(x) - lg) * h);
}

// Continued fraction of the incomplete beta function (Numerical Recipes 6.4, Lentz).
double beta_cf(double a, double b, double x)
{
    const double tiny = 1e-300;
    const double qab = a + b, qap = a + 1.0, qam = a - 1.0;
    double c = 1.0, d = 1.0 - qab * x / qap;
    if (std::fabs(d) < tiny)
        d = tiny;
    d = 1.0 / d;
    double h = d;
    for (int m = 1; m < 10000; ++m) {
        const int m2 = 2 * m;
        double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if (std::fabs(d) < tiny)
            d = tiny;
        c = 1.0 + aa / c;
        if (std::fabs(c) < tiny)
            c = tiny;
        d = 1.0 / d;
        h *= d * c;
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if (std::fabs(d) < tiny)
            d = tiny;
        c = 1.0 + aa / c;
        if (std::fabs(c) < tiny)
            c = tiny;
        d = 1.0 / d;
        const double del = d * c;
        h *= del;
        if (std::fabs(del - 1.0) < 1e-16)
            break;
    }
    return h;
}

// Regularised incomplete beta I_x(a, b).
double beta_i(double a, double b, double x)
{
    if (x <= 0)
        return 0.0;
    if (x >= 1)
        return 1.0;
    const double lbt =
        std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
    const double bt = std::exp(lbt);
    // The fraction converges fast for x < (a + 1) / (a + b + 2); use the symmetry beyond.
    if (x < (a + 1.0) / (a + b + 2.0))
        return bt * beta_cf(a, b, x) / a;
    return 1.0 - bt * beta_cf(b, a, 1.0 - x) / b;
}

// x >= from with sf(x) = q for a decreasing sf: bracket in steps of 1.25, then the Illinois
// variant of regula falsi on log sf (superlinear: a handful of evaluations of sf, each of which
// may be an integral), stopping when the bracket or the step is below tol relative.
template <class F> double isf(F sf, double q, double tol = 1e-12, double from = 0.0)
{
    if (!(q > 0.0 && q < 1.0))
        return std::nan("");
    const double lq = std::log(q);
    double lo = from, hi = from > 0 ? 1.25 * from : 1.0;
    double fhi = std::log(sf(hi)) - lq;
    while (fhi > 0 && hi < 1e300) {
        lo = hi;
        hi *= 1.25;
        fhi = std::log(sf(hi)) - lq;
    }
    double flo = std::log(sf(lo)) - lq; // > 0 (sf(0) = 1 > q) or at a bracket step
    if (!(flo > 0) || !std::isfinite(fhi))
        return hi;
    double x = hi;
    int side = 0;
    for (int i = 0; i < 200 && hi - lo > tol * hi; ++i) {
        const double xn = (lo * fhi - hi * flo) / (fhi - flo);
        const double fx = std::log(sf(xn)) - lq;
        const bool small = std::fabs(xn - x) <= tol * xn;
        x = xn;
        if (fx == 0 || small)
            break;
        if (fx > 0) {
            lo = x;
            flo = fx;
            if (side == 1)
                fhi *= 0.5;
            side = 1;
        } else {
            hi = x;
            fhi = fx;
            if (side == -1)
                flo *= 0.5;
            side = -1;
        }
    }
    return x;
}

// Density of a F(a, nu), a chi-square with a dof over an independent chi-square with nu dof
// per degree of freedom, at x / a: the density of X = a F(a, nu) at x.
double scaled_f_pdf(double x, double a, double nu)
{
    if (x <= 0)
        return 0.0;
    const double y = x / a;
    const double lb = std::lgamma(0.5 * a) + std::lgamma(0.5 * nu) - std::lgamma(0.5 * (a + nu));
    const double l =
        0.5 * (a * std::log(a * y) + nu * std::log(nu) - (a + nu) * std::log(a * y + nu)) -
        std::log(y) - lb;
    return std::exp(l) / a;
}

// P(X + Y >= t) for independent X, Y ~ a F(a, nu): sf_X(t) + int_0^t f_X(x) sf_Y(t - x) dx,
// by Simpson's rule over x = t s^2 (the substitution takes out the sqrt(x) of f_X at 0 for a = 3).
double sum_sf(double t, double a, double nu)
{
    if (t <= 0)
        return 1.0;
    const int n = 120; // even; the integrand is smooth in s, and Simpson's error falls as n^-4
    double acc = 0;
    for (int i = 0; i <= n; ++i) {
        const double s = (double)i / n, x = t * s * s;
        const double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
        acc += w * scaled_f_pdf(x, a, nu) * axyb_f_sf((t - x) / a, a, nu) * 2.0 * t * s;
    }
    return std::min(1.0, axyb_f_sf(t / a, a, nu) + acc / (3.0 * n));
}

// P(T >= t) for the whitened residual statistic T of dof degrees of freedom, half of them
// rotation components and half position components. With known noise T is chi-square(dof). With
// the two noise components estimated, each with redundancy nu, the rotation part is scaled by
// sigma_rot_hat^-2 and the position part by sigma_pos_hat^-2, independently: T is then the sum
// of two independent (dof/2) F(dof/2, nu) (the calibration's share of S is taken to scale the
// same way, which holds to first order). A single F(dof, 2 nu) would put the two estimates'
// errors in one scale and understate the tail: at m = 12 pairs and alpha 0.05 it fails 6.4 % of
// steady stations; this form 5.0 % (tests/libaxyb/test_drift.c).
double stat_sf(double t, int dof, int nu)
{
    if (dof <= 0)
        return 1.0;
    if (nu > 0)
        return sum_sf(t, 0.5 * dof, nu);
    return axyb_chi2_sf(t, dof);
}

// ---- one station ---------------------------------------------------------------------------

struct Station {
    Pose A, B;
    double sr, sp;
    Mat6 L; // Cholesky factor of S (lower)
};

bool finite_pose(const axyb_transform &t)
{
    for (double v : t.R)
        if (!std::isfinite(v))
            return false;
    for (double v : t.t)
        if (!std::isfinite(v))
            return false;
    return true;
}

axyb_status check_common(const axyb_result *cal, const axyb_drift_options *opt, axyb_error *err)
{
    if (cal == nullptr || opt == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "drift: NULL argument");
    if (!cal->has_covariance)
        return set_error(err, AXYB_EINVAL, -1,
                         "drift: the calibration has no covariance (method ml or auto gives one)");
    if (!(opt->alpha > 0.0 && opt->alpha < 1.0))
        return set_error(err, AXYB_EINVAL, -1, "drift: alpha %g is not in (0, 1)", opt->alpha);
    if (!(std::isfinite(opt->sigma_rot) && opt->sigma_rot >= 0) ||
        !(std::isfinite(opt->sigma_pos) && opt->sigma_pos >= 0) || opt->noise_dof < 0)
        return set_error(err, AXYB_EINVAL, -1,
                         "drift: sigma_rot, sigma_pos and noise_dof must be finite and >= 0");
    for (double v : cal->covariance)
        if (!std::isfinite(v))
            return set_error(err, AXYB_EINVAL, -1, "drift: the covariance is not finite");
    return AXYB_OK;
}

// The station's noise and the Cholesky factor of S = noise + J C J^T at the calibration.
axyb_status station_of(const axyb_result *cal, const Pose &tool, const Pose &base,
                       const axyb_pair &p, std::size_t index, const axyb_drift_options *opt,
                       Station *s, Vec6 *r, axyb_error *err)
{
    if (!finite_pose(p.A) || !finite_pose(p.B))
        return set_error(err, AXYB_EINPUT, (int)index, "drift: pair %zu is not finite", index);
    if (axyb_transform_validate(&p.A, AXYB_ROT_TOL, nullptr) != AXYB_OK ||
        axyb_transform_validate(&p.B, AXYB_ROT_TOL, nullptr) != AXYB_OK)
        return set_error(err, AXYB_EINPUT, (int)index,
                         "drift: pair %zu: a rotation is not orthonormal with det +1", index);
    s->A = pose_from(p.A);
    s->B = pose_from(p.B);
    s->sr = p.sigma_rot > 0 ? p.sigma_rot : opt->sigma_rot > 0 ? opt->sigma_rot : cal->sigma_rot;
    s->sp = p.sigma_pos > 0 ? p.sigma_pos : opt->sigma_pos > 0 ? opt->sigma_pos : cal->sigma_pos;
    if (!(s->sr > 0 && std::isfinite(s->sr) && s->sp > 0 && std::isfinite(s->sp)))
        return set_error(err, AXYB_EINVAL, (int)index,
                         "drift: pair %zu: no noise (sigma_rot %g, sigma_pos %g): the "
                         "calibration, the options or the pair must give it",
                         index, s->sr, s->sp);
    PairLin l;
    pair_linearize(tool, base, s->A, s->B, &l);
    Mat6x12 J;
    pair_dense(l, r, &J);
    const Eigen::Map<const Eigen::Matrix<double, 12, 12, Eigen::RowMajor>> C(cal->covariance);
    Mat6 S = J * C * J.transpose();
    S = 0.5 * (S + S.transpose());
    S.diagonal().head<3>().array() += s->sr * s->sr;
    S.diagonal().tail<3>().array() += s->sp * s->sp;
    Eigen::LLT<Mat6> llt(S);
    if (llt.info() != Eigen::Success)
        return set_error(err, AXYB_EINVAL, (int)index,
                         "drift: pair %zu: the predicted covariance is not positive definite",
                         index);
    s->L = llt.matrixL();
    return AXYB_OK;
}

// ---- explanation ---------------------------------------------------------------------------

// Gauss-Newton over the parameters in [first, first + n) of [tool rot, tool trans, base rot,
// base trans], residuals whitened by each station's fixed L; the minimum-norm step where the
// stations do not determine them all.
void fit(const std::vector<Station> &st, const Pose &tool0, const Pose &base0, int first, int n,
         int nu, axyb_drift_fit *out)
{
    Pose tool = tool0, base = base0;
    const std::size_t k = st.size();
    Eigen::MatrixXd Jw(6 * k, n);
    Eigen::VectorXd ew(6 * k);
    double stat = 0;
    for (int it = 0; it < 50; ++it) {
        for (std::size_t i = 0; i < k; ++i) {
            PairLin l;
            pair_linearize(tool, base, st[i].A, st[i].B, &l);
            Vec6 r;
            Mat6x12 J;
            pair_dense(l, &r, &J);
            const auto Lv = st[i].L.triangularView<Eigen::Lower>();
            ew.segment<6>(6 * i) = Lv.solve(r);
            Jw.block(6 * i, 0, 6, n) = Lv.solve(J.middleCols(first, n));
        }
        stat = ew.squaredNorm();
        const Eigen::VectorXd d = -Jw.completeOrthogonalDecomposition().solve(ew);
        Vec12 full = Vec12::Zero();
        full.segment(first, n) = d;
        tool = tool.retract(full.segment<3>(0), full.segment<3>(3));
        base = base.retract(full.segment<3>(6), full.segment<3>(9));
        if (d.norm() < 1e-13)
            break;
    }
    // The statistic at the final poses.
    stat = 0;
    for (std::size_t i = 0; i < k; ++i) {
        PairLin l;
        pair_linearize(tool, base, st[i].A, st[i].B, &l);
        Vec6 r;
        r.head<3>() = l.r_rot;
        r.tail<3>() = l.r_pos;
        stat += st[i].L.triangularView<Eigen::Lower>().solve(r).squaredNorm();
    }
    out->statistic = stat;
    out->dof = std::max(0, (int)(6 * k) - n);
    out->p_value = stat_sf(stat, out->dof, nu);
    pose_to(base, &out->base_in_world);
    pose_to(tool, &out->tool_in_flange);
    const Pose E = base * base0.inverse();
    const Pose F = tool0.inverse() * tool;
    out->base_move_pos = E.t.norm();
    out->base_move_rot = lie::log_so3(E.R).norm();
    out->tool_move_pos = F.t.norm();
    out->tool_move_rot = lie::log_so3(F.R).norm();
}

} // namespace
} // namespace axyb

using namespace axyb;

extern "C" double axyb_chi2_sf(double x, double dof)
{
    if (!(dof > 0) || std::isnan(x))
        return std::nan("");
    return gamma_q(0.5 * dof, 0.5 * x);
}

extern "C" double axyb_chi2_isf(double q, double dof)
{
    if (!(dof > 0))
        return std::nan("");
    return isf([dof](double x) { return axyb_chi2_sf(x, dof); }, q);
}

extern "C" double axyb_f_sf(double x, double d1, double d2)
{
    if (!(d1 > 0 && d2 > 0) || std::isnan(x))
        return std::nan("");
    if (x <= 0)
        return 1.0;
    // P(F >= x) = I_{d2 / (d2 + d1 x)}(d2 / 2, d1 / 2).
    return beta_i(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * x));
}

extern "C" double axyb_f_isf(double q, double d1, double d2)
{
    if (!(d1 > 0 && d2 > 0))
        return std::nan("");
    return isf([d1, d2](double x) { return axyb_f_sf(x, d1, d2); }, q);
}

extern "C" const char *axyb_drift_side_name(axyb_drift_side side)
{
    switch (side) {
    case AXYB_DRIFT_NONE:
        return "none";
    case AXYB_DRIFT_BASE:
        return "BASE";
    case AXYB_DRIFT_TOOL:
        return "TOOL";
    case AXYB_DRIFT_BOTH:
        return "BASE and TOOL";
    }
    return "?";
}

extern "C" axyb_status axyb_drift_test(const axyb_result *cal, const axyb_pair *pair,
                                       const axyb_drift_options *opt, axyb_drift_test_result *out,
                                       axyb_error *err)
{
    axyb_status s = check_common(cal, opt, err);
    if (s != AXYB_OK)
        return s;
    if (pair == nullptr || out == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "drift: NULL argument");
    try {
        const Pose tool = pose_from(cal->X).inverse();
        const Pose base = pose_from(cal->Y);
        Station st;
        Vec6 r;
        s = station_of(cal, tool, base, *pair, 0, opt, &st, &r, err);
        if (s != AXYB_OK)
            return s;
        const Vec6 e = st.L.triangularView<Eigen::Lower>().solve(r);
        std::memset(out, 0, sizeof *out);
        out->statistic = e.squaredNorm();
        out->p_value = stat_sf(out->statistic, 6, opt->noise_dof);
        const int nu = opt->noise_dof;
        // Bisection from the chi-square quantile, which the estimated-noise form only raises.
        const double lo = axyb_chi2_isf(opt->alpha, 6);
        out->threshold =
            nu > 0 ? isf([nu](double x) { return stat_sf(x, 6, nu); }, opt->alpha, 1e-7, lo) : lo;
        out->failed = out->p_value < opt->alpha;
        const Mat6 S = st.L * st.L.transpose();
        for (int i = 0; i < 6; ++i) {
            out->residual[i] = r(i);
            out->std[i] = std::sqrt(S(i, i));
        }
        return clear_error(err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "drift: out of memory");
    }
}

extern "C" axyb_status axyb_drift_explain(const axyb_result *cal, const axyb_pair *pairs, size_t k,
                                          const axyb_drift_options *opt,
                                          axyb_drift_explanation *out, axyb_error *err)
{
    axyb_status s = check_common(cal, opt, err);
    if (s != AXYB_OK)
        return s;
    if (pairs == nullptr || out == nullptr || k == 0)
        return set_error(err, AXYB_EINVAL, -1, "drift: no stations to explain");
    try {
        const Pose tool = pose_from(cal->X).inverse();
        const Pose base = pose_from(cal->Y);
        std::vector<Station> st(k);
        std::memset(out, 0, sizeof *out);
        for (std::size_t i = 0; i < k; ++i) {
            Vec6 r;
            s = station_of(cal, tool, base, pairs[i], i, opt, &st[i], &r, err);
            if (s != AXYB_OK)
                return s;
            out->before += st[i].L.triangularView<Eigen::Lower>().solve(r).squaredNorm();
        }
        const int nu = opt->noise_dof;
        fit(st, tool, base, 6, 6, nu, &out->base);
        fit(st, tool, base, 0, 6, nu, &out->tool);
        fit(st, tool, base, 0, 12, nu, &out->both);
        const double a = opt->alpha;
        const double deg = 180.0 / M_PI;
        const axyb_drift_fit &b = out->base, &t = out->tool, &j = out->both;
        if (stat_sf(out->before, (int)(6 * k), nu) >= a) {
            out->side = AXYB_DRIFT_NONE;
            std::snprintf(out->summary, sizeof out->summary,
                          "no drift: the %zu stations fit the calibration (p %.2g)", k,
                          stat_sf(out->before, (int)(6 * k), nu));
        } else if (b.p_value >= a || t.p_value >= a) {
            // The single side that fits better; distinct when the other is rejected.
            const bool base_side =
                b.p_value > t.p_value || (b.p_value == t.p_value && b.statistic <= t.statistic);
            out->side = base_side ? AXYB_DRIFT_BASE : AXYB_DRIFT_TOOL;
            const axyb_drift_fit &w = base_side ? b : t, &o = base_side ? t : b;
            out->distinct = o.p_value < a;
            std::snprintf(
                out->summary, sizeof out->summary,
                "%s moved%s: %.3g mm, %.3g deg (%s alone: p %.2g%s)", base_side ? "BASE" : "TOOL",
                base_side ? " (the tracker or the robot base)" : "",
                base_side ? w.base_move_pos : w.tool_move_pos,
                (base_side ? w.base_move_rot : w.tool_move_rot) * deg, base_side ? "TOOL" : "BASE",
                o.p_value, out->distinct ? ", rejected" : ", not rejected: ambiguous");
        } else {
            out->side = AXYB_DRIFT_BOTH;
            out->distinct = 1;
            std::snprintf(out->summary, sizeof out->summary,
                          "BASE and TOOL moved: BASE %.3g mm, %.3g deg, TOOL %.3g mm, %.3g deg "
                          "(BASE alone: p %.2g, TOOL alone: p %.2g)",
                          j.base_move_pos, j.base_move_rot * deg, j.tool_move_pos,
                          j.tool_move_rot * deg, b.p_value, t.p_value);
        }
        return clear_error(err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "drift: out of memory");
    }
}
