/* libaxyb drift watch (drift.h): the distributions against closed forms and published tables,
 * the station statistic against a hand computation, the false-alarm rate of the test on
 * simulated steady stations against alpha, and the side and size of simulated bumps against the
 * bump that made them. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "axyb/axyb.h"
#include "axyb/drift.h"
#include "testutil.h"

#define DEG (M_PI / 180.0)

/* ---- distributions ---------------------------------------------------------------------- */

/* Closed forms: chi-square with 6 dof, Q = e^{-x/2} (1 + x/2 + x^2/8); with 3 dof,
 * Q = erfc(sqrt(x/2)) + sqrt(2x/pi) e^{-x/2}; F(6, d2): with w = 6f / (6f + d2), b = d2/2,
 * P(F >= f) = (1 - w)^b (1 + b w + b (b+1)/2 w^2). */
static double chi6_q(double x)
{
    return exp(-x / 2) * (1 + x / 2 + x * x / 8);
}

static double chi3_q(double x)
{
    return erfc(sqrt(x / 2)) + sqrt(2 * x / M_PI) * exp(-x / 2);
}

static double f6_q(double f, double d2)
{
    double w = 6 * f / (6 * f + d2), b = d2 / 2;
    return pow(1 - w, b) * (1 + b * w + b * (b + 1) / 2 * w * w);
}

static void test_distributions(void **state)
{
    (void)state;
    const double xs[] = {0.01, 0.5, 1, 3, 6, 12.5916, 22.4577, 40, 80};
    for (size_t i = 0; i < sizeof xs / sizeof xs[0]; i++) {
        double x = xs[i];
        assert_true(fabs(axyb_chi2_sf(x, 6) - chi6_q(x)) <= 1e-12 + 1e-10 * chi6_q(x));
        assert_true(fabs(axyb_chi2_sf(x, 3) - chi3_q(x)) <= 1e-12 + 1e-10 * chi3_q(x));
        for (double d2 = 4; d2 <= 200; d2 *= 2.5) {
            double f = x / 6;
            assert_true(fabs(axyb_f_sf(f, 6, d2) - f6_q(f, d2)) <= 1e-12 + 1e-9 * f6_q(f, d2));
        }
    }
    /* Published quantiles (Abramowitz & Stegun, tables 26.8 and 26.9). */
    assert_true(fabs(axyb_chi2_isf(0.05, 6) - 12.5916) < 1e-4);
    assert_true(fabs(axyb_chi2_isf(0.001, 6) - 22.4577) < 1e-4);
    assert_true(fabs(axyb_chi2_isf(0.01, 1) - 6.6349) < 1e-4);
    assert_true(fabs(axyb_f_isf(0.05, 6, 24) - 2.51) < 5e-3);
    assert_true(fabs(axyb_f_isf(0.01, 6, 60) - 3.12) < 5e-3);
    /* Round trips, and F -> chi-square / d1 as d2 grows. */
    for (double q = 1e-6; q < 0.9; q *= 7) {
        assert_true(fabs(axyb_chi2_sf(axyb_chi2_isf(q, 6), 6) - q) < 1e-9 * q + 1e-15);
        assert_true(fabs(axyb_f_sf(axyb_f_isf(q, 6, 30), 6, 30) - q) < 1e-9 * q + 1e-15);
    }
    assert_true(fabs(6 * axyb_f_isf(0.001, 6, 1e7) - axyb_chi2_isf(0.001, 6)) < 1e-2);
    assert_true(isnan(axyb_chi2_isf(0, 6)) && isnan(axyb_chi2_isf(1, 6)));
}

/* ---- the statistic ----------------------------------------------------------------------- */

/* A calibration whose covariance is c I on the base translation only: then S = diag(sr^2 I,
 * (sp^2 + c) I) and T = |r_rot|^2 / sr^2 + |r_pos|^2 / (sp^2 + c), computed here without J. */
static void test_statistic_by_hand(void **state)
{
    (void)state;
    rng g = {0x1234567ull};
    axyb_result cal;
    memset(&cal, 0, sizeof cal);
    rng_transform(&g, 100, &cal.X);
    rng_transform(&g, 1000, &cal.Y);
    cal.has_covariance = 1;
    const double c = 0.003, sr = 2e-4, sp = 0.05;
    for (int i = 9; i < 12; i++)
        cal.covariance[12 * i + i] = c;
    cal.sigma_rot = sr;
    cal.sigma_pos = sp;
    axyb_transform B;
    rng_transform(&g, 500, &B);
    axyb_pair p;
    make_pair(&cal.X, &cal.Y, &B, &p);
    const double w[3] = {3e-4, -1e-4, 2e-4}, dt[3] = {0.1, -0.05, 0.02};
    double E[9], R[9];
    axyb_rotation_exp(w, E);
    memcpy(R, p.A.R, sizeof R);
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++) {
            p.A.R[3 * r + k] = 0;
            for (int j = 0; j < 3; j++)
                p.A.R[3 * r + k] += E[3 * r + j] * R[3 * j + k];
        }
    for (int i = 0; i < 3; i++)
        p.A.t[i] += dt[i];
    axyb_drift_options o = {0.01, 0, 0, 0};
    axyb_drift_test_result t;
    axyb_error e;
    assert_int_equal(axyb_drift_test(&cal, &p, &o, &t, &e), AXYB_OK);
    double want = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]) / (sr * sr) +
                  (dt[0] * dt[0] + dt[1] * dt[1] + dt[2] * dt[2]) / (sp * sp + c);
    printf("statistic %.9g, by hand %.9g, threshold %.6g, p %.3g\n", t.statistic, want, t.threshold,
           t.p_value);
    assert_true(fabs(t.statistic - want) < 1e-6 * want);
    assert_true(fabs(t.threshold - 16.8119) < 1e-3); /* chi-square 6 dof, 0.99 */
    assert_true(fabs(t.p_value - chi6_q(want)) < 1e-12);
    assert_int_equal(t.failed, t.statistic > t.threshold);
    /* The pair's own sigma replaces the calibration's. */
    p.sigma_pos = 0.5;
    assert_int_equal(axyb_drift_test(&cal, &p, &o, &t, &e), AXYB_OK);
    want = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]) / (sr * sr) +
           (dt[0] * dt[0] + dt[1] * dt[1] + dt[2] * dt[2]) / (0.25 + c);
    assert_true(fabs(t.statistic - want) < 1e-6 * want);
    /* With estimated noise (each sigma with 24 dof) T is the sum of two independent 3 F(3, 24):
     * its tail and threshold against a Monte Carlo of that sum, drawn here from normals. */
    o.noise_dof = 24;
    assert_int_equal(axyb_drift_test(&cal, &p, &o, &t, &e), AXYB_OK);
    assert_true(t.threshold > 16.82 + 3);
    rng mc = {0x5eedull};
    const int N = 100000;
    int above = 0, above_thr = 0;
    for (int i = 0; i < N; i++) {
        double sum = 0;
        for (int part = 0; part < 2; part++) {
            double num = 0, den = 0;
            for (int j = 0; j < 3; j++)
                num += pow(rng_normal(&mc), 2);
            for (int j = 0; j < 24; j++)
                den += pow(rng_normal(&mc), 2);
            sum += num / (den / 24);
        }
        above += sum >= want;
        above_thr += sum >= t.threshold;
    }
    printf("estimated noise: p %.4f (Monte Carlo %.4f), threshold %.3f (Monte Carlo tail %.4f of "
           "alpha %.2f)\n",
           t.p_value, (double)above / N, t.threshold, (double)above_thr / N, o.alpha);
    assert_true(fabs(t.p_value - (double)above / N) < 5 * sqrt(0.25 / N));
    assert_true(fabs((double)above_thr / N - o.alpha) < 5 * sqrt(o.alpha / N));
    /* Errors name the cause. */
    cal.has_covariance = 0;
    assert_int_equal(axyb_drift_test(&cal, &p, &o, &t, &e), AXYB_EINVAL);
    assert_non_null(strstr(e.message, "covariance"));
    cal.has_covariance = 1;
    o.alpha = 0;
    assert_int_equal(axyb_drift_test(&cal, &p, &o, &t, &e), AXYB_EINVAL);
    assert_non_null(strstr(e.message, "alpha"));
    o.alpha = 0.01;
    p.A.t[1] = NAN;
    assert_int_equal(axyb_drift_test(&cal, &p, &o, &t, &e), AXYB_EINPUT);
}

/* ---- simulated cells ----------------------------------------------------------------------- */

typedef struct cell {
    axyb_transform X, Y; /* the truth: X = TOOL^-1, Y = BASE */
    double sr, sp;       /* the pairs' noise: Gaussian, per component, world axes */
} cell;

/* A pair at a random flange pose of a robot about 1 m from the tracker, A = Y B X^-1 with the
 * noise applied in the world frame (A -> Exp(n_r) A, t + n_p): the test's noise model exactly. */
static void station(rng *g, const cell *c, const axyb_transform *X, const axyb_transform *Y,
                    axyb_pair *p)
{
    axyb_transform B;
    rng_rotation(g, B.R);
    B.t[0] = rng_range(g, 300, 700);
    B.t[1] = rng_range(g, -300, 300);
    B.t[2] = rng_range(g, 0, 500);
    make_pair(X, Y, &B, p);
    double n[3], E[9], R[9];
    for (int i = 0; i < 3; i++)
        n[i] = c->sr * rng_normal(g);
    axyb_rotation_exp(n, E);
    memcpy(R, p->A.R, sizeof R);
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++) {
            p->A.R[3 * r + k] = 0;
            for (int j = 0; j < 3; j++)
                p->A.R[3 * r + k] += E[3 * r + j] * R[3 * j + k];
        }
    for (int i = 0; i < 3; i++)
        p->A.t[i] += c->sp * rng_normal(g);
}

static void make_cell(rng *g, cell *c)
{
    rng_transform(g, 80, &c->X);
    rng_rotation(g, c->Y.R);
    c->Y.t[0] = 200;
    c->Y.t[1] = -300;
    c->Y.t[2] = 1500;
    c->sr = 0.003 * DEG;
    c->sp = 0.02;
}

static void calibrate(rng *g, const cell *c, int m, axyb_result *r)
{
    axyb_pair p[64];
    for (int i = 0; i < m; i++)
        station(g, c, &c->X, &c->Y, &p[i]);
    axyb_options o;
    axyb_options_default(&o);
    o.method = AXYB_METHOD_ML;
    o.robust = 0;
    axyb_error e;
    assert_int_equal(axyb_solve(p, (size_t)m, &o, r, NULL, &e), AXYB_OK);
    assert_true(r->has_covariance);
}

/* The per-station rate on a steady cell matches alpha: 1000 calibrations of 12 pairs, 2 new
 * stations each. With the noise estimated, the test (two 3 F(3, 3m - 6)) holds alpha; a chi-square
 * threshold with the estimated sigmas plugged in (noise_dof = 0) does not, and is printed to
 * show why the F form is used. */
static void test_false_alarm_rate(void **state)
{
    (void)state;
    rng g = {0xfa15e5ull};
    const int trials = 1000, per = 2, m = 12;
    const double alphas[] = {0.05, 0.01};
    int fail_f[2] = {0, 0}, fail_chi[2] = {0, 0};
    for (int t = 0; t < trials; t++) {
        cell c;
        make_cell(&g, &c);
        axyb_result cal;
        calibrate(&g, &c, m, &cal);
        for (int s = 0; s < per; s++) {
            axyb_pair p;
            station(&g, &c, &c.X, &c.Y, &p);
            for (int a = 0; a < 2; a++) {
                axyb_drift_options o = {alphas[a], 0, 0, 3 * m - 6};
                axyb_drift_test_result r;
                axyb_error e;
                assert_int_equal(axyb_drift_test(&cal, &p, &o, &r, &e), AXYB_OK);
                fail_f[a] += r.failed;
                o.noise_dof = 0;
                assert_int_equal(axyb_drift_test(&cal, &p, &o, &r, &e), AXYB_OK);
                fail_chi[a] += r.failed;
            }
        }
    }
    const int n = trials * per;
    for (int a = 0; a < 2; a++)
        printf("alpha %.3f: the test fails %.2f %% of %d steady stations, chi-square with the "
               "estimated sigmas plugged in %.2f %%\n",
               alphas[a], 100.0 * fail_f[a] / n, n, 100.0 * fail_chi[a] / n);
    /* 5 +- 1.5 % and 1 +- 0.6 % (about 4 binomial standard deviations at n = 2000). */
    assert_true(fabs(100.0 * fail_f[0] / n - 5.0) <= 1.5);
    assert_true(fabs(100.0 * fail_f[1] / n - 1.0) <= 0.6);
}

/* The daemon's defaults on a steady cell: 5 calibrations, 200 stations each, alpha 0.001 and 2
 * failures in a row for an alarm: about 1 failing station in the 1000 is expected and no alarm
 * (its chance is about 1000 alpha^2 = 0.001). */
static void test_steady_no_alarm(void **state)
{
    (void)state;
    rng g = {0x57eadull};
    int failures = 0, alarms = 0;
    for (int t = 0; t < 5; t++) {
        cell c;
        make_cell(&g, &c);
        axyb_result cal;
        calibrate(&g, &c, 12, &cal);
        axyb_drift_options o = {0.001, 0, 0, 3 * 12 - 6};
        int run = 0;
        for (int s = 0; s < 200; s++) {
            axyb_pair p;
            station(&g, &c, &c.X, &c.Y, &p);
            axyb_drift_test_result r;
            axyb_error e;
            assert_int_equal(axyb_drift_test(&cal, &p, &o, &r, &e), AXYB_OK);
            failures += r.failed;
            run = r.failed ? run + 1 : 0;
            alarms += run == 2;
        }
    }
    printf("steady: %d of 1000 stations failed at alpha 0.001, %d alarms\n", failures, alarms);
    assert_int_equal(alarms, 0);
    assert_true(failures <= 6); /* Poisson(1): P(> 6) ~ 1e-4 */
}

/* The bump of the simulator (tools/sim/simcell.h): D = Trans(x,y,z) Rz(rz) Ry(ry) Rx(rx). */
static void bump(const double v[6], axyb_transform *D)
{
    const double ex[3] = {1, 0, 0}, ey[3] = {0, 1, 0}, ez[3] = {0, 0, 1};
    axyb_transform a, b, c, ab;
    memset(&a, 0, sizeof a);
    b = c = a;
    axyb_rotation_from_axis_angle(ez, v[5] * DEG, a.R);
    axyb_rotation_from_axis_angle(ey, v[4] * DEG, b.R);
    axyb_rotation_from_axis_angle(ex, v[3] * DEG, c.R);
    axyb_transform_compose(&a, &b, &ab);
    axyb_transform_compose(&ab, &c, D);
    for (int i = 0; i < 3; i++)
        D->t[i] = v[i];
}

static double rot_deg(const double R[9])
{
    const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    return axyb_rotation_angle_between(R, I) / DEG;
}

/* 1 mm / 0.1 deg of the tracker (BASE' = D^-1 BASE), of the tool (TOOL' = TOOL D), of both:
 * every station after it fails, and two (both: three) name the side and its size. */
static void test_explain(void **state)
{
    (void)state;
    rng g = {0xb0b0ull};
    const double v[6] = {0.6, -0.5, 0.62, 0.05, -0.06, 0.06};
    axyb_transform D, Di;
    bump(v, &D);
    axyb_transform_inverse(&D, &Di);
    const double dpos = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), drot = rot_deg(D.R);
    printf("bump: %.3f mm, %.4f deg\n", dpos, drot);
    for (int side = 1; side <= 3; side++) {
        cell c;
        make_cell(&g, &c);
        axyb_result cal;
        calibrate(&g, &c, 15, &cal);
        /* The moved truth, computed here: BASE' = D^-1 BASE; TOOL' = TOOL D, X' = D^-1 X. */
        axyb_transform X = c.X, Y = c.Y;
        if (side & 1)
            axyb_transform_compose(&Di, &c.Y, &Y);
        if (side & 2)
            axyb_transform_compose(&Di, &c.X, &X);
        const int k = side == 3 ? 4 : 2;
        axyb_pair p[4];
        axyb_drift_options o = {0.001, 0, 0, 3 * 15 - 6};
        for (int i = 0; i < k; i++) {
            station(&g, &c, &X, &Y, &p[i]);
            axyb_drift_test_result r;
            axyb_error e;
            assert_int_equal(axyb_drift_test(&cal, &p[i], &o, &r, &e), AXYB_OK);
            assert_true(r.failed);
        }
        axyb_drift_explanation x;
        axyb_error e;
        assert_int_equal(axyb_drift_explain(&cal, p, (size_t)k, &o, &x, &e), AXYB_OK);
        printf("side %s: %s\n", axyb_drift_side_name((axyb_drift_side)side), x.summary);
        assert_int_equal(x.side, side);
        assert_true(x.distinct);
        const axyb_drift_fit *f = side == 1 ? &x.base : side == 2 ? &x.tool : &x.both;
        if (side & 1) {
            /* Against the moved truth: the change found is the bump's. */
            axyb_transform Yt;
            axyb_transform_compose(&Di, &c.Y, &Yt);
            assert_true(fabs(f->base_move_pos - dpos) < 0.1 * dpos);
            assert_true(fabs(f->base_move_rot / DEG - drot) < 0.1 * drot);
            assert_true(tdist(f->base_in_world.t, Yt.t) < 0.1);
        }
        if (side & 2) {
            axyb_transform Tt, T0;
            axyb_transform_inverse(&c.X, &T0);
            axyb_transform_compose(&T0, &D, &Tt);
            assert_true(fabs(f->tool_move_pos - dpos) < 0.1 * dpos);
            assert_true(fabs(f->tool_move_rot / DEG - drot) < 0.1 * drot);
            assert_true(tdist(f->tool_in_flange.t, Tt.t) < 0.1);
        }
    }
    /* Steady stations are no drift. */
    cell c;
    make_cell(&g, &c);
    axyb_result cal;
    calibrate(&g, &c, 15, &cal);
    axyb_pair p[2];
    station(&g, &c, &c.X, &c.Y, &p[0]);
    station(&g, &c, &c.X, &c.Y, &p[1]);
    axyb_drift_options o = {0.001, 0, 0, 39};
    axyb_drift_explanation x;
    axyb_error e;
    assert_int_equal(axyb_drift_explain(&cal, p, 2, &o, &x, &e), AXYB_OK);
    assert_int_equal(x.side, AXYB_DRIFT_NONE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_distributions),    cmocka_unit_test(test_statistic_by_hand),
        cmocka_unit_test(test_false_alarm_rate), cmocka_unit_test(test_steady_no_alarm),
        cmocka_unit_test(test_explain),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
