// bench_plan: pose planning (plan.h, issue 12) on the setup, figures only (never a test).
//
// PUMA 560 (Table I) with eq. (41) BASE/TOOL (tools/study), a pool of candidates uniform over the
// joint ranges within a visibility cone of the tracker: the marker's normal (TOOL's z axis)
// within 50 deg of the direction to the tracker (the world origin). Table II noise level 1 on
// the measured tool poses. Per trial: fresh noise at each plan's configurations and at a fresh
// random N of the same pool (one random baseline per N, shared by the D and I rows); the
// calibration (axyb_solve auto as a user runs it, or axyb_kinematics_solve with --kinematics on
// the issue-14 robot with kinematic errors, study_cell_kinematic); the mean tool-position error
// at 30 validation configurations of the pool's distribution against the truth. Medians over
// the trials, planned / random, with a bootstrap interval of that ratio (the Monte Carlo's own
// uncertainty: at 100 trials it was +-6%).
// Beside it the model's view: the predicted RMS tool-point std over the pool's distribution
// (what the I-criterion minimises, the expectation of the squared validation error) of the plan
// and of random sets, and a proven lower bound of it for any N configurations of this pool
// (design_bound): a target below "bound" cannot be met by any selection from the pool.
// Then: how much the plan depends on the BASE/TOOL estimate (planned at identity BASE and a
// 100 mm TOOL instead of the truth), planning time for N = 12 from 5000 candidates, and
// axyb_plan_next's cost for 500 candidates x 100 workspace configurations.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>

#include <Eigen/Dense>

#include "axyb/axyb.h"
#include "core.hpp"
#include "kin_design.hpp"
#include "study_sim.h"

namespace
{

constexpr double kDeg = M_PI / 180.0;

double now_s()
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

// The process's CPU time: on a shared, loaded machine the wall clock measures the others too.
double cpu_s()
{
    timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double median(std::vector<double> v)
{
    if (v.empty())
        return NAN;
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

axyb_transform pose_of(const axyb_robot_model &m, const axyb_transform &base,
                       const axyb_transform &tool, const double *q)
{
    axyb_transform B, T;
    axyb_error e;
    axyb_fk(&m, q, 6, &B, &e);
    axyb_transform_compose(&base, &B, &T);
    axyb_transform_compose(&T, &tool, &T);
    return T;
}

// Configurations of the actual robot the tracker sees (50 deg cone).
std::vector<double> visible(const study_cell &c, study_rng *r, size_t n, double cone)
{
    std::vector<double> out;
    double q[6];
    while (out.size() < 6 * n) {
        study_random_joints(r, q);
        const axyb_transform T = pose_of(c.actual, c.base, c.tool, q);
        const double z[3] = {T.R[2], T.R[5], T.R[8]};
        const double d = std::sqrt(T.t[0] * T.t[0] + T.t[1] * T.t[1] + T.t[2] * T.t[2]);
        if (-(z[0] * T.t[0] + z[1] * T.t[1] + z[2] * T.t[2]) / d >= std::cos(cone))
            out.insert(out.end(), q, q + 6);
    }
    return out;
}

// The model's view of the pool: every candidate's information I_i (p x p, noise-weighted) and
// M = mean over the pool of G^T G (G the tool point's tangent map), so that a set S has the
// predicted mean tool-point variance trace(M (sum_S I_i)^-1) over the pool's distribution - the
// expectation of the squared validation error over validation configurations drawn like the
// pool's (plan.h's I-criterion). BASE/TOOL through the public plan.h; with the kinematic
// parameters through kin_design (libaxyb/src, the planner's own Jacobian).
struct Model {
    int p = 0;
    std::vector<Eigen::MatrixXd> I;
    Eigen::MatrixXd M;
};

bool model_of(const study_cell &c, const std::vector<double> &pool, bool kin, double sr, double sp,
              Model *m)
{
    const size_t count = pool.size() / 6;
    axyb_error e;
    m->I.assign(count, Eigen::MatrixXd());
    if (!kin) {
        m->p = 12;
        m->M = Eigen::MatrixXd::Zero(12, 12);
        double info[144], pos[144];
        for (size_t i = 0; i < count; ++i) {
            if (axyb_plan_pair_information(&c.nominal, &c.base, &c.tool, &pool[6 * i], sr, sp, info,
                                           &e) != AXYB_OK ||
                // A vanishing rotation weight leaves the position rows' G^T G / sp^2.
                axyb_plan_pair_information(&c.nominal, &c.base, &c.tool, &pool[6 * i], 1e150, 1,
                                           pos, &e) != AXYB_OK)
                return false;
            m->I[i] = Eigen::Map<Eigen::Matrix<double, 12, 12, Eigen::RowMajor>>(info);
            m->M += Eigen::Map<Eigen::Matrix<double, 12, 12, Eigen::RowMajor>>(pos);
        }
    } else {
        axyb::KinDesign kd;
        if (axyb::kin_design(c.nominal, axyb::pose_from(c.base), axyb::pose_from(c.tool),
                             pool.data(), count, nullptr, 0, sr, sp, &kd, &e) != AXYB_OK)
            return false;
        m->p = kd.params;
        m->M = Eigen::MatrixXd::Zero(m->p, m->p);
        for (size_t i = 0; i < count; ++i) {
            Eigen::MatrixXd Jw = kd.J[i];
            Jw.topRows(3) /= sr;
            Jw.bottomRows(3) /= sp;
            m->I[i] = Jw.transpose() * Jw;
            m->M += kd.J[i].bottomRows(3).transpose() * kd.J[i].bottomRows(3);
        }
    }
    m->M /= double(count);
    return true;
}

// Predicted RMS tool-point std over the pool's distribution of a calibration at idx.
double predicted(const Model &m, const std::vector<size_t> &idx)
{
    Eigen::MatrixXd N = Eigen::MatrixXd::Zero(m.p, m.p);
    for (size_t i : idx)
        N += m.I[i];
    const Eigen::LDLT<Eigen::MatrixXd> l(N);
    const Eigen::MatrixXd C = l.solve(Eigen::MatrixXd::Identity(m.p, m.p));
    return std::sqrt(m.M.cwiseProduct(C).sum());
}

// The best any selection of n configurations from the pool can do under the model: the
// continuous relaxation of the I-optimal design (weights w_i >= 0, sum 1, instead of n chosen
// ones: every n-subset is such a design scaled by n, so min_w f(w) / n is a lower bound of
// trace(M N(S)^-1) for every S), f(w) = trace(M N(w)^-1) convex. The multiplicative algorithm
// w_i <- w_i (phi_i / f)^1/2 with phi_i = trace(C M C I_i) = -df/dw_i (sum_i w_i phi_i = f) moves
// w towards the optimum; at any w convexity gives f* >= f(w) + min_j grad f . (e_j - w) =
// 2 f(w) - max_i phi_i (the equivalence theorem's gap). The largest such value met is returned:
// a proven lower bound of f* whether or not the iteration has converged (it stops at a gap of
// 0.1%), not an estimate. Per unit weight; the n-point bound on the RMS is sqrt(f* / n).
double design_bound(const Model &m, int *iterations)
{
    const size_t count = m.I.size();
    std::vector<double> w(count, 1.0 / double(count)), phi(count);
    double lb = 0;
    int it = 0;
    for (; it < 5000; ++it) {
        Eigen::MatrixXd N = Eigen::MatrixXd::Zero(m.p, m.p);
        for (size_t i = 0; i < count; ++i)
            N += w[i] * m.I[i];
        const Eigen::MatrixXd C = N.ldlt().solve(Eigen::MatrixXd::Identity(m.p, m.p));
        const Eigen::MatrixXd D = C * m.M * C;
        const double f = m.M.cwiseProduct(C).sum();
        double mx = 0;
        for (size_t i = 0; i < count; ++i) {
            phi[i] = D.cwiseProduct(m.I[i]).sum();
            mx = std::max(mx, phi[i]);
        }
        lb = std::max(lb, 2 * f - mx);
        if (f - lb < 1e-3 * f)
            break;
        double sum = 0;
        for (size_t i = 0; i < count; ++i)
            sum += (w[i] *= std::sqrt(std::max(phi[i], 0.0) / f));
        for (double &x : w)
            x /= sum;
    }
    *iterations = it;
    return lb;
}

struct Setup {
    study_cell c;
    study_noise noise;
    std::vector<double> pool, val;
    bool kin;
    Model model;
};

// One calibration at the configurations idx; the mean validation position error, NaN on failure.
double trial_error(const Setup &s, const std::vector<size_t> &idx, study_rng *r)
{
    const size_t m = idx.size();
    axyb_error e;
    const size_t nv = s.val.size() / 6;
    double err = 0;
    if (!s.kin) {
        std::vector<axyb_pair> pairs(m);
        for (size_t i = 0; i < m; ++i) {
            std::memset(&pairs[i], 0, sizeof pairs[i]);
            const double *q = &s.pool[6 * idx[i]];
            axyb_fk(&s.c.nominal, q, 6, &pairs[i].B, &e);
            const axyb_transform T = pose_of(s.c.actual, s.c.base, s.c.tool, q);
            study_measure(&s.noise, r, &T, &pairs[i].A);
        }
        axyb_options o;
        axyb_options_default(&o);
        axyb_result res;
        if (axyb_solve(pairs.data(), m, &o, &res, nullptr, &e) != AXYB_OK)
            return NAN;
        axyb_transform tool;
        axyb_transform_inverse(&res.X, &tool);
        for (size_t v = 0; v < nv; ++v) {
            const axyb_transform P = pose_of(s.c.nominal, res.Y, tool, &s.val[6 * v]);
            const axyb_transform T = pose_of(s.c.actual, s.c.base, s.c.tool, &s.val[6 * v]);
            double d = 0;
            for (int k = 0; k < 3; ++k)
                d += (P.t[k] - T.t[k]) * (P.t[k] - T.t[k]);
            err += std::sqrt(d) / double(nv);
        }
        return err;
    }
    std::vector<axyb_kin_sample> smp(m);
    for (size_t i = 0; i < m; ++i) {
        std::memset(&smp[i], 0, sizeof smp[i]);
        std::memcpy(smp[i].q, &s.pool[6 * idx[i]], 6 * sizeof(double));
        const axyb_transform T = pose_of(s.c.actual, s.c.base, s.c.tool, smp[i].q);
        study_measure(&s.noise, r, &T, &smp[i].A);
    }
    axyb_kin_options ko;
    axyb_kin_options_default(&ko);
    ko.folds = 0;
    static axyb_kin_result kr;
    if (axyb_kinematics_solve(&s.c.nominal, smp.data(), m, &ko, &kr, nullptr, nullptr, &e) !=
        AXYB_OK)
        return NAN;
    for (size_t v = 0; v < nv; ++v) {
        axyb_transform P;
        axyb_kin_predict(&kr, &s.val[6 * v], 6, &P, &e);
        const axyb_transform T = pose_of(s.c.actual, s.c.base, s.c.tool, &s.val[6 * v]);
        double d = 0;
        for (int k = 0; k < 3; ++k)
            d += (P.t[k] - T.t[k]) * (P.t[k] - T.t[k]);
        err += std::sqrt(d) / double(nv);
    }
    return err;
}

// The 5% and 95% points of the ratio of medians med(a) / med(b) over bootstrap resamples of the
// trials (a and b independent): how far the Monte-Carlo figure itself can be trusted.
void ratio_interval(const std::vector<double> &a, const std::vector<double> &b, study_rng *r,
                    double *lo, double *hi)
{
    std::vector<double> q, ra(a.size()), rb(b.size());
    for (int k = 0; k < 400; ++k) {
        for (double &x : ra)
            x = a[std::min(a.size() - 1, (size_t)study_rng_uniform(r, 0, double(a.size())))];
        for (double &x : rb)
            x = b[std::min(b.size() - 1, (size_t)study_rng_uniform(r, 0, double(b.size())))];
        q.push_back(median(ra) / median(rb));
    }
    std::sort(q.begin(), q.end());
    *lo = q[q.size() * 5 / 100];
    *hi = q[q.size() * 95 / 100];
}

struct Row {
    std::vector<double> errors; // per trial, failures left out
    int failures = 0;
    double pred = NAN; // predicted RMS std over the pool's distribution
};

void add_trial(const Setup &s, const std::vector<size_t> &idx, study_rng *r, Row *row)
{
    const double v = trial_error(s, idx, r);
    std::isfinite(v) ? row->errors.push_back(v) : (void)++row->failures;
}

// One N: D- and I-optimal plans (at the true BASE/TOOL and at the default guess) and one shared
// random baseline (per trial a fresh random N of the pool), every one calibrated with fresh noise.
void compare(const Setup &s, size_t n, int trials, int exchange, double bound_f, study_rng *r)
{
    const size_t count = s.pool.size() / 6;
    axyb_transform gb, gt; // axyb-plan's default guess: identity BASE, TOOL 100 mm along z
    axyb_transform_identity(&gb);
    axyb_transform_identity(&gt);
    gt.t[2] = 100;
    std::vector<size_t> plan[2][2]; // [criterion][at the guess]
    for (int crit = 0; crit < 2; ++crit)
        for (int guess = 0; guess < 2; ++guess) {
            axyb_plan_options o;
            axyb_plan_options_default(&o);
            o.criterion = (axyb_plan_criterion)crit;
            o.kinematics = s.kin;
            if (exchange >= 0)
                o.exchange_passes = exchange;
            o.sigma_rot = s.noise.rot_deg * kDeg / std::sqrt(3.0);
            o.sigma_pos = s.noise.pos_mm / std::sqrt(3.0);
            plan[crit][guess].assign(n, 0);
            axyb_error e;
            if (axyb_plan_select(&s.c.nominal, guess ? &gb : &s.c.base, guess ? &gt : &s.c.tool,
                                 s.pool.data(), count, n, nullptr, 0, &o, plan[crit][guess].data(),
                                 nullptr, nullptr, &e) != AXYB_OK) {
                std::printf("  %-4zu %s-optimal%s: %s\n", n, crit ? "I" : "D",
                            guess ? " at the guess" : "", e.message);
                return;
            }
        }
    Row rows[2][2], rnd;
    std::vector<double> pred_rnd;
    std::vector<size_t> all(count);
    for (size_t i = 0; i < count; ++i)
        all[i] = i;
    for (int t = 0; t < trials; ++t) {
        for (int crit = 0; crit < 2; ++crit)
            for (int guess = 0; guess < 2; ++guess)
                add_trial(s, plan[crit][guess], r, &rows[crit][guess]);
        // A random N of the pool (partial Fisher-Yates with the study generator).
        for (size_t i = 0; i < n; ++i) {
            const size_t j = i + (size_t)study_rng_uniform(r, 0, double(count - i));
            std::swap(all[i], all[std::min(j, count - 1)]);
        }
        const std::vector<size_t> set(all.begin(), all.begin() + (long)n);
        pred_rnd.push_back(predicted(s.model, set));
        add_trial(s, set, r, &rnd);
    }
    const double mr = median(rnd.errors), pr = median(pred_rnd);
    const double bound = std::sqrt(bound_f / double(n));
    for (int crit = 0; crit < 2; ++crit) {
        const Row &p = rows[crit][0], &g = rows[crit][1];
        const double mp = median(p.errors), mg = median(g.errors);
        double lo = NAN, hi = NAN;
        if (!p.errors.empty() && !rnd.errors.empty())
            ratio_interval(p.errors, rnd.errors, r, &lo, &hi);
        const double pp = predicted(s.model, plan[crit][0]);
        std::printf("  %-4zu %-4s %9.4f %9.4f %7.3f [%5.3f,%5.3f] %10.4f %7.3f | %7.4f %7.4f "
                    "%7.3f %7.3f | %d/%d/%d\n",
                    n, crit ? "I" : "D", mp, mr, mp / mr, lo, hi, mg, mg / mr, pp, pr, pp / pr,
                    bound / pr, p.failures, rnd.failures, g.failures);
    }
    std::fflush(stdout);
}

void usage(FILE *f)
{
    std::fprintf(f, "usage: bench_plan [--trials N] [--seed S] [--quick] [--only bt|kin|time]\n"
                    "                  [--exchange PASSES]\n"
                    "  Issue-12 setup (PUMA 560, eq. (41) BASE/TOOL, 2000 candidates within a\n"
                    "  50 deg visibility cone, Table II noise level 1): median validation error\n"
                    "  of planned vs random poses for N = 6, 12, 20, 24 with and without the\n"
                    "  kinematic parameters, D- and I-optimal, with the bootstrap 90%% interval\n"
                    "  of the ratio; the model's predicted ratio and its lower bound for any N\n"
                    "  of the pool; planning time; plan_next cost.\n"
                    "  Default 400 trials (kinematic: a third), seed 1. --quick: 20 trials.\n");
}

} // namespace

int main(int argc, char **argv)
{
    int trials = 400, exchange = -1;
    unsigned long long seed = 1;
    const char *only = "";
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--trials") && i + 1 < argc) {
            trials = std::atoi(argv[++i]);
        } else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) {
            seed = std::strtoull(argv[++i], nullptr, 10);
        } else if (!std::strcmp(argv[i], "--only") && i + 1 < argc) {
            only = argv[++i];
        } else if (!std::strcmp(argv[i], "--exchange") && i + 1 < argc) {
            exchange = std::atoi(argv[++i]);
        } else if (!std::strcmp(argv[i], "--quick")) {
            trials = 20;
        } else if (!std::strcmp(argv[i], "--help")) {
            usage(stdout);
            return 0;
        } else {
            usage(stderr);
            return 2;
        }
    }
    if (trials < 1) {
        std::fprintf(stderr, "bench_plan: --trials must be >= 1\n");
        return 2;
    }
    study_rng r;
    study_rng_seed(&r, seed);
    char err[256];
    const double cone = 50 * kDeg;
    for (int kin = 0; kin < 2; ++kin) {
        if (*only && std::strcmp(only, kin ? "kin" : "bt") != 0)
            continue;
        Setup s;
        if (study_cell_init(&s.c, nullptr, &r, err, sizeof err) != 0) {
            std::fprintf(stderr, "bench_plan: %s\n", err);
            return 1;
        }
        if (kin)
            study_cell_kinematic(&s.c, &r);
        study_noise_level(1, &s.noise);
        s.kin = kin != 0;
        s.pool = visible(s.c, &r, 2000, cone);
        s.val = visible(s.c, &r, STUDY_VALIDATION_POSES, cone);
        if (!model_of(s.c, s.pool, s.kin, s.noise.rot_deg * kDeg / std::sqrt(3.0),
                      s.noise.pos_mm / std::sqrt(3.0), &s.model)) {
            std::fprintf(stderr, "bench_plan: the pool's information failed\n");
            return 1;
        }
        int iters = 0;
        const double t0 = now_s();
        const double fstar = design_bound(s.model, &iters);
        const double t1 = now_s();
        const int tr = kin ? std::max(1, trials / 3) : trials;
        std::printf("%s: 2000 candidates, %d parameters, %d trials; median over the trials of the "
                    "mean validation position error (mm) over %d configurations:\n",
                    kin ? "kinematic calibration (issue-14 robot errors, plan --kinematics)"
                        : "BASE/TOOL (axyb_solve auto)",
                    s.model.p, tr, STUDY_VALIDATION_POSES);
        std::printf("  model: predicted RMS tool-point std over the pool's distribution; bound = "
                    "the least any N of the pool can reach (continuous I-optimal design, "
                    "certified, %d iterations, %.1f s) / random's median\n",
                    iters, t1 - t0);
        std::printf("  %-4s %-4s %9s %9s %7s %13s %10s %7s | %7s %7s %7s %7s | %s\n", "N", "crit",
                    "planned", "random", "ratio", "90% interval", "plan@guess", "ratio", "pred p",
                    "pred r", "ratio", "bound", "failures p/r/g");
        const size_t ns[4] = {6, 12, 20, 24};
        for (size_t n : ns)
            compare(s, n, tr, exchange, fstar, &r);
    }

    if (*only && std::strcmp(only, "time") != 0)
        return 0;
    // Planning time, N = 12 from 5000 candidates.
    {
        study_cell c;
        study_cell_init(&c, nullptr, &r, err, sizeof err);
        const std::vector<double> pool = visible(c, &r, 5000, cone);
        for (int kin = 0; kin < 2; ++kin)
            for (int crit = 0; crit < 2; ++crit) {
                axyb_plan_options o;
                axyb_plan_options_default(&o);
                o.criterion = (axyb_plan_criterion)crit;
                o.kinematics = kin;
                std::vector<size_t> ch(12);
                axyb_error e;
                const double t0 = now_s(), c0 = cpu_s();
                const axyb_status st =
                    axyb_plan_select(&c.nominal, &c.base, &c.tool, pool.data(), 5000, 12, nullptr,
                                     0, &o, ch.data(), nullptr, nullptr, &e);
                const double t1 = now_s(), c1 = cpu_s();
                std::printf("planning time, N = 12 of 5000, %s-optimal%s: %.3f s (CPU %.3f s)%s\n",
                            crit ? "I" : "D", kin ? ", kinematics" : "", t1 - t0, c1 - c0,
                            st == AXYB_OK ? "" : " (failed)");
            }
    }

    // axyb_plan_next: 500 candidates x 100 workspace configurations, after 12 pairs.
    {
        study_cell c;
        study_cell_init(&c, nullptr, &r, err, sizeof err);
        const std::vector<double> cand = visible(c, &r, 500, cone), ws = visible(c, &r, 100, cone),
                                  first = visible(c, &r, 12, cone);
        const double sr = 0.01 * kDeg / std::sqrt(3.0), sp = 0.1 / std::sqrt(3.0);
        double N[144] = {0}, I[144];
        axyb_error e;
        for (int i = 0; i < 12; ++i) {
            axyb_plan_pair_information(&c.nominal, &c.base, &c.tool, &first[6 * i], sr, sp, I, &e);
            for (int k = 0; k < 144; ++k)
                N[k] += I[k];
        }
        using RowMat12 = Eigen::Matrix<double, 12, 12, Eigen::RowMajor>;
        double C[144];
        Eigen::Map<RowMat12> Cm(C);
        Cm = Eigen::Map<const RowMat12>(N).inverse();
        for (int crit = 0; crit < 2; ++crit) {
            axyb_plan_options o;
            axyb_plan_options_default(&o);
            o.criterion = (axyb_plan_criterion)crit;
            const int reps = 200;
            size_t best = 0;
            double mx = 0, rms = 0;
            const double t0 = now_s();
            for (int k = 0; k < reps; ++k)
                axyb_plan_next(&c.nominal, &c.base, &c.tool, C, sr, sp, cand.data(), 500, ws.data(),
                               100, &o, &best, &mx, &rms, &e);
            const double t1 = now_s();
            double b0 = 0, br = 0;
            axyb_plan_tool_std(&c.nominal, &c.base, &c.tool, C, ws.data(), 100, &b0, &br, &e);
            std::printf("plan_next, 500 candidates x 100 workspace, %s-optimal: %.3f ms per call "
                        "(std rms %.4f -> %.4f mm, max %.4f -> %.4f mm)\n",
                        crit ? "I" : "D", (t1 - t0) / reps * 1e3, br, rms, b0, mx);
        }
    }
    return 0;
}
