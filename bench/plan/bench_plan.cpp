// bench_plan: pose planning (plan.h, issue 12) on the setup, figures only (never a test).
//
// PUMA 560 (Table I) with eq. (41) BASE/TOOL (tools/study), a pool of candidates uniform over the
// joint ranges within a visibility cone of the tracker: the marker's normal (TOOL's z axis)
// within 50 deg of the direction to the tracker (the world origin). Table II noise level 1 on
// the measured tool poses. Per trial: fresh noise at the planned configurations and at a fresh
// random N of the same pool; the calibration (axyb_solve auto as a user runs it, or
// axyb_kinematics_solve with --kinematics on the issue-14 robot with kinematic errors,
// study_cell_kinematic); the mean tool-position error at 30 validation configurations of the
// pool's distribution against the truth. Medians over the trials, planned / random.
// Then: how much the plan depends on the BASE/TOOL estimate (planned at identity BASE and a
// 100 mm TOOL instead of the truth), planning time for N = 12 from 5000 candidates, and
// axyb_plan_next's cost for 500 candidates x 100 workspace configurations.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "axyb/axyb.h"
#include "study_sim.h"

namespace
{

constexpr double kDeg = M_PI / 180.0;

double now_s()
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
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

// The 12x12 inverse by Gauss-Jordan with partial pivoting (the bench's own, not the library's).
void invert12(const double *N, double *C)
{
    double A[12][24];
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 24; ++j)
            A[i][j] = j < 12 ? N[12 * i + j] : (j - 12 == i);
    for (int k = 0; k < 12; ++k) {
        int piv = k;
        for (int i = k + 1; i < 12; ++i)
            if (std::fabs(A[i][k]) > std::fabs(A[piv][k]))
                piv = i;
        for (int j = 0; j < 24; ++j)
            std::swap(A[k][j], A[piv][j]);
        const double p = A[k][k];
        for (int j = 0; j < 24; ++j)
            A[k][j] /= p;
        for (int i = 0; i < 12; ++i)
            if (i != k) {
                const double f = A[i][k];
                for (int j = 0; j < 24; ++j)
                    A[i][j] -= f * A[k][j];
            }
    }
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 12; ++j)
            C[12 * i + j] = 0.5 * (A[i][12 + j] + A[j][12 + i]);
}

struct Setup;
double predicted_rms(const Setup &s, const std::vector<size_t> &idx, double sr, double sp);

struct Setup {
    study_cell c;
    study_noise noise;
    std::vector<double> pool, val;
    bool kin;
};

// The predicted RMS tool-point std over the validation configurations of a BASE/TOOL
// calibration at idx (plan.h's figure, what the guidance reports).
double predicted_rms(const Setup &s, const std::vector<size_t> &idx, double sr, double sp)
{
    double N[144] = {0}, I[144], C[144];
    axyb_error e;
    for (size_t i : idx) {
        axyb_plan_pair_information(&s.c.nominal, &s.c.base, &s.c.tool, &s.pool[6 * i], sr, sp, I,
                                   &e);
        for (int k = 0; k < 144; ++k)
            N[k] += I[k];
    }
    invert12(N, C);
    double mx = 0, rms = 0;
    axyb_plan_tool_std(&s.c.nominal, &s.c.base, &s.c.tool, C, s.val.data(), s.val.size() / 6, &mx,
                       &rms, &e);
    return rms;
}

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

struct Compare {
    double planned, random, guess;    // medians
    double pred_planned, pred_random; // predicted RMS std (BASE/TOOL only), median
    int fail_p, fail_r, fail_g;
};

// Median validation errors of planned (at the truth and at the default guess) and random sets.
bool compare(const Setup &s, size_t n, const axyb_plan_options &o, int trials, study_rng *r,
             Compare *out)
{
    const size_t count = s.pool.size() / 6;
    std::vector<size_t> planned(n), guessed(n);
    axyb_error e;
    // Planned at the nominal model (what the user has) and the true BASE/TOOL...
    if (axyb_plan_select(&s.c.nominal, &s.c.base, &s.c.tool, s.pool.data(), count, n, nullptr, 0,
                         &o, planned.data(), nullptr, nullptr, &e) != AXYB_OK) {
        std::printf("  N = %zu: plan failed: %s\n", n, e.message);
        return false;
    }
    // ... and at axyb-plan's default guess: identity BASE, TOOL 100 mm along the flange's z.
    axyb_transform gb, gt;
    axyb_transform_identity(&gb);
    axyb_transform_identity(&gt);
    gt.t[2] = 100;
    if (axyb_plan_select(&s.c.nominal, &gb, &gt, s.pool.data(), count, n, nullptr, 0, &o,
                         guessed.data(), nullptr, nullptr, &e) != AXYB_OK) {
        std::printf("  N = %zu: plan at the guess failed: %s\n", n, e.message);
        return false;
    }
    std::vector<double> ep, er, eg, pr;
    const double sr = o.sigma_rot, sp = o.sigma_pos;
    out->fail_p = out->fail_r = out->fail_g = 0;
    std::vector<size_t> all(count);
    for (size_t i = 0; i < count; ++i)
        all[i] = i;
    for (int t = 0; t < trials; ++t) {
        double v = trial_error(s, planned, r);
        std::isfinite(v) ? ep.push_back(v) : (void)++out->fail_p;
        v = trial_error(s, guessed, r);
        std::isfinite(v) ? eg.push_back(v) : (void)++out->fail_g;
        // A random N of the pool (partial Fisher-Yates with the study generator).
        for (size_t i = 0; i < n; ++i) {
            const size_t j = i + (size_t)study_rng_uniform(r, 0, double(count - i));
            std::swap(all[i], all[std::min(j, count - 1)]);
        }
        const std::vector<size_t> rnd(all.begin(), all.begin() + (long)n);
        if (!s.kin)
            pr.push_back(predicted_rms(s, rnd, sr, sp));
        v = trial_error(s, rnd, r);
        std::isfinite(v) ? er.push_back(v) : (void)++out->fail_r;
    }
    out->planned = median(ep);
    out->random = median(er);
    out->guess = median(eg);
    out->pred_planned = s.kin ? NAN : predicted_rms(s, planned, sr, sp);
    out->pred_random = median(pr);
    return true;
}

void usage(FILE *f)
{
    std::fprintf(f, "usage: bench_plan [--trials N] [--seed S] [--quick] [--only bt|kin|time]\n"
                    "                  [--exchange PASSES]\n"
                    "  Issue-12 setup (PUMA 560, eq. (41) BASE/TOOL, 2000 candidates within a\n"
                    "  50 deg visibility cone, Table II noise level 1): median validation error\n"
                    "  of planned vs random poses for N = 6, 12, 20, 24 with and without the\n"
                    "  kinematic parameters, D- and I-optimal; planning time; plan_next cost.\n"
                    "  Default 100 trials (kinematic: a third), seed 1. --quick: 20 trials.\n");
}

} // namespace

int main(int argc, char **argv)
{
    int trials = 100, exchange = -1;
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
        const int tr = kin ? std::max(1, trials / 3) : trials;
        std::printf("%s: 2000 candidates, %d trials, median mean validation position error "
                    "(mm) over %d configurations:\n",
                    kin ? "kinematic calibration (issue-14 robot errors, plan --kinematics)"
                        : "BASE/TOOL (axyb_solve auto)",
                    tr, STUDY_VALIDATION_POSES);
        std::printf("  %-4s %-4s %10s %10s %8s %12s %8s %15s %s\n", "N", "crit", "planned",
                    "random", "ratio", "plan@guess", "ratio", "predicted p/r", "failures p/r/g");
        const size_t ns[4] = {6, 12, 20, 24};
        for (size_t n : ns) {
            for (int crit = 0; crit < 2; ++crit) {
                axyb_plan_options o;
                axyb_plan_options_default(&o);
                o.criterion = (axyb_plan_criterion)crit;
                o.kinematics = kin;
                if (exchange >= 0)
                    o.exchange_passes = exchange;
                o.sigma_rot = s.noise.rot_deg * kDeg / std::sqrt(3.0);
                o.sigma_pos = s.noise.pos_mm / std::sqrt(3.0);
                Compare cmp;
                if (!compare(s, n, o, tr, &r, &cmp))
                    continue;
                std::printf("  %-4zu %-4s %10.4f %10.4f %8.3f %12.4f %8.3f %7.4f/%7.4f %d/%d/%d\n",
                            n, crit ? "I" : "D", cmp.planned, cmp.random, cmp.planned / cmp.random,
                            cmp.guess, cmp.guess / cmp.random, cmp.pred_planned, cmp.pred_random,
                            cmp.fail_p, cmp.fail_r, cmp.fail_g);
                std::fflush(stdout);
            }
        }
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
                const double t0 = now_s();
                const axyb_status st =
                    axyb_plan_select(&c.nominal, &c.base, &c.tool, pool.data(), 5000, 12, nullptr,
                                     0, &o, ch.data(), nullptr, nullptr, &e);
                const double t1 = now_s();
                std::printf("planning time, N = 12 of 5000, %s-optimal%s: %.3f s%s\n",
                            crit ? "I" : "D", kin ? ", kinematics" : "", t1 - t0,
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
        double C[144];
        invert12(N, C);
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
