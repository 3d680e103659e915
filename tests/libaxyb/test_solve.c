/* axyb_solve: noise-free exactness of every linear method (random poses, rotations at and near
 * 180 deg for A_i and Y, quaternion signs that a naive choice gets wrong), the PUMA 560 of
 * Table I with BASE/TOOL of eq. (41), input validation naming the pair, residuals, options. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

#include "testutil.h"

static const axyb_method kLinear[] = {AXYB_METHOD_ZHUANG, AXYB_METHOD_SHAH, AXYB_METHOD_LI};

/* Solves with `method` and asserts X, Y within 1e-9 (rotation angle, rad; translation relative to
 * `scale`). Returns the result for further checks. */
static axyb_result solve_exact(const axyb_pair *p, size_t m, axyb_method method,
                               const axyb_transform *X, const axyb_transform *Y, double scale)
{
    axyb_options opt;
    axyb_options_default(&opt);
    opt.method = method;
    axyb_result res;
    axyb_error err;
    axyb_residual *r = calloc(m, sizeof *r);
    assert_non_null(r);
    axyb_status s = axyb_solve(p, m, &opt, &res, r, &err);
    if (s != AXYB_OK)
        fail_msg("%s: %s", axyb_method_name(method), err.message);
    const double ex = axyb_rotation_angle_between(res.X.R, X->R);
    const double ey = axyb_rotation_angle_between(res.Y.R, Y->R);
    const double tx = tdist(res.X.t, X->t) / scale, ty = tdist(res.Y.t, Y->t) / scale;
    if (!(ex <= 1e-9 && ey <= 1e-9 && tx <= 1e-9 && ty <= 1e-9))
        fail_msg("%s m=%zu: rotation errors %.2e %.2e, relative translation errors %.2e %.2e",
                 axyb_method_name(method), m, ex, ey, tx, ty);
    assert_true(res.rms_position <= 1e-9 * scale);
    assert_true(res.rms_rotation <= 1e-9);
    for (size_t i = 0; i < m; ++i)
        assert_true(r[i].position <= 1e-8 * scale && r[i].rotation <= 1e-8);
    assert_int_equal(res.method, method);
    assert_int_equal(res.diag.degenerate, 0);
    assert_true(res.diag.rot_sv_min > 0.0 && res.diag.rot_sv_max >= res.diag.rot_sv_min);
    free(r);
    return res;
}

static void random_xy(rng *g, axyb_transform *X, axyb_transform *Y)
{
    rng_transform(g, 100.0, X);
    rng_transform(g, 1000.0, Y);
}

static void test_exact_random(void **state)
{
    (void)state;
    rng g = {0x5eed0001u};
    const size_t ms[] = {3, 4, 7, 30, 200};
    for (int trial = 0; trial < 40; ++trial) {
        const size_t m = ms[trial % 5];
        axyb_transform X, Y;
        random_xy(&g, &X, &Y);
        axyb_pair *p = calloc(m, sizeof *p);
        for (size_t i = 0; i < m; ++i) {
            axyb_transform B;
            rng_transform(&g, 1000.0, &B);
            make_pair(&X, &Y, &B, &p[i]);
        }
        for (int k = 0; k < 3; ++k)
            solve_exact(p, m, kLinear[k], &X, &Y, 1000.0);
        free(p);
    }
}

/* A_i rotations at and within 1e-4 rad of 180 deg: B_i = Y^-1 A_i X. */
static void test_exact_a_near_pi(void **state)
{
    (void)state;
    rng g = {0x5eed0002u};
    const double offs[] = {0.0, 1e-12, 1e-8, 3e-5, 1e-4};
    for (int trial = 0; trial < 15; ++trial) {
        const size_t m = 6 + (size_t)trial % 3;
        axyb_transform X, Y, Yi;
        random_xy(&g, &X, &Y);
        axyb_transform_inverse(&Y, &Yi);
        axyb_pair *p = calloc(m, sizeof *p);
        for (size_t i = 0; i < m; ++i) {
            axyb_transform A, YiA;
            if (i % 2 == 0) {
                rng_rotation_angle(&g, M_PI - offs[(i / 2 + trial) % 5], A.R);
                for (int k = 0; k < 3; ++k)
                    A.t[k] = rng_range(&g, -1000, 1000);
            } else {
                rng_transform(&g, 1000.0, &A);
            }
            axyb_transform_compose(&Yi, &A, &YiA);
            axyb_transform_compose(&YiA, &X, &p[i].B);
            p[i].A = A;
        }
        for (int k = 0; k < 3; ++k) {
            axyb_result r = solve_exact(p, m, kLinear[k], &X, &Y, 1000.0);
            if (kLinear[k] == AXYB_METHOD_ZHUANG) {
                /* (21) was near: the frame was changed and |a0| moved well away from 0 */
                assert_true(r.diag.warnings & AXYB_WARN_FRAME_CHANGE);
                assert_true(r.diag.min_abs_a0 > 1e-3);
            }
        }
        free(p);
    }
}

/* Y at and within 1e-4 rad of 180 deg. */
static void test_exact_y_near_pi(void **state)
{
    (void)state;
    rng g = {0x5eed0003u};
    const double offs[] = {0.0, 1e-10, 1e-6, 5e-5, 1e-4};
    for (int trial = 0; trial < 15; ++trial) {
        const size_t m = 5 + (size_t)trial % 4;
        axyb_transform X, Y;
        random_xy(&g, &X, &Y);
        rng_rotation_angle(&g, M_PI - offs[trial % 5], Y.R);
        axyb_pair *p = calloc(m, sizeof *p);
        for (size_t i = 0; i < m; ++i) {
            axyb_transform B;
            rng_transform(&g, 1000.0, &B);
            make_pair(&X, &Y, &B, &p[i]);
        }
        for (int k = 0; k < 3; ++k) {
            axyb_result r = solve_exact(p, m, kLinear[k], &X, &Y, 1000.0);
            if (kLinear[k] == AXYB_METHOD_ZHUANG) {
                assert_true(r.diag.warnings & AXYB_WARN_FRAME_CHANGE);
                assert_true(r.diag.abs_y0 > 1e-3);
            }
        }
        free(p);
    }
}

/* X near a half-turn (x0 ~ 0.02, like TOOL of eq. (41)) with noisy A rotations: (24d) alone
 * turns the noise bias of |x| into a bias of x0 that does not fall with m, so zhuang must change
 * the flange frame and then stay within a small factor of shah's error; without noise it stays
 * exact and reports the change. */
static void test_x_near_pi_noisy(void **state)
{
    (void)state;
    rng g = {0x5eed0009u};
    const size_t m = 30;
    const int trials = 20;
    double err_z = 0.0, err_s = 0.0;
    int warned = 0;
    for (int trial = 0; trial < trials; ++trial) {
        axyb_transform X, Y;
        random_xy(&g, &X, &Y);
        rng_rotation_angle(&g, M_PI - 0.04, X.R);
        axyb_pair *p = calloc(m, sizeof *p);
        assert_non_null(p);
        for (size_t i = 0; i < m; ++i) {
            axyb_transform B;
            rng_transform(&g, 1000.0, &B);
            make_pair(&X, &Y, &B, &p[i]);
        }
        if (trial == 0) {
            axyb_result r = solve_exact(p, m, AXYB_METHOD_ZHUANG, &X, &Y, 1000.0);
            warned = r.diag.warnings & AXYB_WARN_FRAME_CHANGE;
        }
        for (size_t i = 0; i < m; ++i) { /* 1 mrad rotation noise on every A */
            axyb_transform N = {{0}, {0, 0, 0}};
            rng_rotation_angle(&g, 1e-3, N.R);
            axyb_transform_compose(&N, &p[i].A, &p[i].A);
        }
        for (int k = 0; k < 2; ++k) {
            axyb_options opt;
            axyb_options_default(&opt);
            opt.method = k == 0 ? AXYB_METHOD_ZHUANG : AXYB_METHOD_SHAH;
            axyb_result res;
            axyb_error err;
            if (axyb_solve(p, m, &opt, &res, NULL, &err) != AXYB_OK)
                fail_msg("%s: %s", axyb_method_name(opt.method), err.message);
            const double e = axyb_rotation_angle_between(res.X.R, X.R) +
                             axyb_rotation_angle_between(res.Y.R, Y.R);
            *(k == 0 ? &err_z : &err_s) += e / trials;
        }
        free(p);
    }
    if (!(err_z <= 4.0 * err_s))
        fail_msg("zhuang rotation error %.2e rad vs shah %.2e rad at m = %zu", err_z, err_s, m);
    assert_true(warned); /* the flange frame was changed */
}

/* Quaternion signs a naive choice breaks: (a) every relative rotation to pair 0 is 150..179 deg,
 * so sign(a_0.a_i) = sign(b_0.b_i) cannot be read reliably from pair 0 for any pair; (b) A
 * rotations whose canonical (w >= 0) quaternion flips sign under tiny changes (w ~ 0) mixed
 * with ordinary ones. */
static void test_exact_sign_traps(void **state)
{
    (void)state;
    rng g = {0x5eed0004u};
    int mixed = 0;
    for (int trial = 0; trial < 20; ++trial) {
        const size_t m = 8;
        axyb_transform X, Y, B0;
        random_xy(&g, &X, &Y);
        rng_transform(&g, 1000.0, &B0);
        axyb_pair *p = calloc(m, sizeof *p);
        for (size_t i = 0; i < m; ++i) {
            axyb_transform B = B0, D;
            if (i > 0) {
                if (trial % 2 == 0)
                    rng_rotation_angle(&g, rng_range(&g, 150.0, 179.0) * M_PI / 180.0, D.R);
                else
                    rng_rotation_angle(&g, M_PI - (i % 2 ? 1e-9 : 0.3), D.R);
                for (int k = 0; k < 3; ++k)
                    D.t[k] = rng_range(&g, -500, 500);
                axyb_transform_compose(&B0, &D, &B);
            }
            make_pair(&X, &Y, &B, &p[i]);
        }
        /* the trap is really there: some pair's canonical quaternions disagree in sign with
         * a_i o x = y o b_i */
        axyb_quat qx, qy;
        axyb_quat_from_matrix(X.R, &qx);
        axyb_quat_from_matrix(Y.R, &qy);
        int disagree = 0;
        for (size_t i = 0; i < m; ++i) {
            axyb_quat a, b, ax, yb;
            axyb_quat_from_matrix(p[i].A.R, &a);
            axyb_quat_from_matrix(p[i].B.R, &b);
            axyb_quat_multiply(&a, &qx, &ax);
            axyb_quat_multiply(&qy, &b, &yb);
            if (ax.w * yb.w + ax.x * yb.x + ax.y * yb.y + ax.z * yb.z < 0)
                ++disagree;
        }
        if (disagree > 0 && disagree < (int)m)
            ++mixed;
        for (int k = 0; k < 3; ++k)
            solve_exact(p, m, kLinear[k], &X, &Y, 1000.0);
        free(p);
    }
    assert_true(mixed >= 15);
}

/* The paper's Section IV cell: Table I PUMA, BASE and TOOL of (41) orthonormalised,
 * X = TOOL^-1, Y = BASE, B_i = fk(q_i); recovered exactly from joint angles. */
static void test_puma_table1(void **state)
{
    (void)state;
    static const double base[16] = {-0.99908, -0.03266, 0.02786,  164.226, 0.02737,  0.01553,
                                    0.99950,  301.638,  -0.03308, 0.99935, -0.01462, -962.841,
                                    0,        0,        0,        1};
    static const double tool[16] = {-0.97651, -0.09468, -0.19356, 9.190,   0.06362, -0.98493,
                                    0.16082,  5.397,    -0.20587, 0.14473, 0.96782, 62.628,
                                    0,        0,        0,        1};
    axyb_transform BASE, TOOL, X;
    axyb_error err;
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
            BASE.R[3 * r + c] = base[4 * r + c];
            TOOL.R[3 * r + c] = tool[4 * r + c];
        }
    for (int r = 0; r < 3; ++r) {
        BASE.t[r] = base[4 * r + 3];
        TOOL.t[r] = tool[4 * r + 3];
    }
    /* (41) is printed to 5 digits: not orthonormal at 1e-6, but close */
    assert_int_equal(axyb_rotation_validate(BASE.R, 1e-6, &err), AXYB_EINPUT);
    assert_int_equal(axyb_rotation_validate(BASE.R, 1e-3, &err), AXYB_OK);
    assert_int_equal(axyb_rotation_orthonormalize(BASE.R, BASE.R, &err), AXYB_OK);
    assert_int_equal(axyb_rotation_orthonormalize(TOOL.R, TOOL.R, &err), AXYB_OK);
    assert_int_equal(axyb_rotation_validate(BASE.R, 1e-12, &err), AXYB_OK);
    axyb_transform_inverse(&TOOL, &X);

    axyb_robot_model puma;
    assert_int_equal(axyb_model_builtin("puma560", &puma, &err), AXYB_OK);
    rng g = {0x5eed0005u};
    const size_t ms[] = {3, 7, 30};
    for (int k = 0; k < 3; ++k) {
        const size_t m = ms[k];
        for (int trial = 0; trial < 5; ++trial) {
            axyb_pair p[30];
            memset(p, 0, sizeof p);
            for (size_t i = 0; i < m; ++i) {
                double q[6];
                for (int j = 0; j < 6; ++j)
                    q[j] = rng_range(&g, -2.5, 2.5);
                axyb_transform B;
                assert_int_equal(axyb_fk(&puma, q, 6, &B, &err), AXYB_OK);
                make_pair(&X, &BASE, &B, &p[i]);
            }
            for (int j = 0; j < 3; ++j)
                solve_exact(p, m, kLinear[j], &X, &BASE, 1000.0);
        }
    }
}

static void fill_random(rng *g, axyb_pair *p, size_t m)
{
    axyb_transform X, Y;
    random_xy(g, &X, &Y);
    for (size_t i = 0; i < m; ++i) {
        axyb_transform B;
        rng_transform(g, 1000.0, &B);
        make_pair(&X, &Y, &B, &p[i]);
    }
}

static void expect_input_error(const axyb_pair *p, size_t m, int index, const char *needle)
{
    axyb_result res;
    axyb_error err;
    axyb_options opt;
    axyb_options_default(&opt);
    opt.method = AXYB_METHOD_ZHUANG;
    assert_int_equal(axyb_solve(p, m, &opt, &res, NULL, &err), AXYB_EINPUT);
    assert_int_equal(err.status, AXYB_EINPUT);
    assert_int_equal(err.index, index);
    if (strstr(err.message, needle) == NULL)
        fail_msg("message '%s' lacks '%s'", err.message, needle);
    /* axyb_check reports the same */
    axyb_diagnostics d;
    assert_int_equal(axyb_check(p, m, 1e-6, &d, &err), AXYB_EINPUT);
    assert_int_equal(err.index, index);
}

static void test_invalid_input(void **state)
{
    (void)state;
    rng g = {0x5eed0006u};
    axyb_pair p[10], q[10];
    fill_random(&g, p, 10);

    memcpy(q, p, sizeof p);
    q[3].A.t[1] = NAN;
    expect_input_error(q, 10, 3, "pair 3: A translation y is not finite");

    memcpy(q, p, sizeof p);
    q[4].B.R[5] = INFINITY;
    expect_input_error(q, 10, 4, "pair 4: B rotation has a non-finite entry");

    memcpy(q, p, sizeof p);
    q[5].B.R[0] += 1e-3; /* not orthonormal: 2e-3 measured against 1e-6 */
    expect_input_error(q, 10, 5, "pair 5: B rotation is not orthonormal (max |R^T R - I| = ");
    expect_input_error(q, 10, 5, "e-03 > 1e-06)");

    memcpy(q, p, sizeof p);
    for (int k = 0; k < 3; ++k) /* a reflection: orthonormal, det -1 */
        q[7].A.R[6 + k] = -q[7].A.R[6 + k];
    expect_input_error(q, 10, 7, "pair 7: A rotation has det -1");

    memcpy(q, p, sizeof p);
    q[0].sigma_rot = -1.0;
    expect_input_error(q, 10, 0, "pair 0: sigma_rot");

    /* within a looser tolerance the slightly non-orthonormal rotation is accepted */
    memcpy(q, p, sizeof p);
    for (int k = 0; k < 9; ++k) /* |R^T R - I| = 4e-6, |det - 1| = 6e-6 */
        q[5].B.R[k] *= 1.0 + 2e-6;
    axyb_options opt;
    axyb_options_default(&opt);
    opt.method = AXYB_METHOD_SHAH;
    axyb_result res;
    axyb_error err;
    assert_int_equal(axyb_solve(q, 10, &opt, &res, NULL, &err), AXYB_EINPUT);
    opt.tol = 1e-5;
    assert_int_equal(axyb_solve(q, 10, &opt, &res, NULL, &err), AXYB_OK);
    /* every deviation within 7e-6: the exact test accepts what the fast one (deviations below
     * tol / 5) sends to it; 5.5e-6 is below the det deviation */
    opt.tol = 7e-6;
    assert_int_equal(axyb_solve(q, 10, &opt, &res, NULL, &err), AXYB_OK);
    opt.tol = 5.5e-6;
    assert_int_equal(axyb_solve(q, 10, &opt, &res, NULL, &err), AXYB_EINPUT);
    assert_int_equal(err.index, 5);

    /* an infinite entry fails even against an infinite tolerance */
    memcpy(q, p, sizeof p);
    q[2].A.R[1] = INFINITY;
    axyb_diagnostics diag;
    assert_int_equal(axyb_check(q, 10, INFINITY, &diag, &err), AXYB_EINPUT);
    assert_int_equal(err.index, 2);

    /* bad arguments */
    assert_int_equal(axyb_solve(NULL, 3, &opt, &res, NULL, &err), AXYB_EINVAL);
    assert_int_equal(axyb_solve(p, 3, &opt, NULL, NULL, &err), AXYB_EINVAL);
    opt.method = (axyb_method)42;
    assert_int_equal(axyb_solve(p, 3, &opt, &res, NULL, &err), AXYB_EINVAL);
    opt.method = AXYB_METHOD_SHAH;
    opt.tol = NAN;
    assert_int_equal(axyb_solve(p, 3, &opt, &res, NULL, &err), AXYB_EINVAL);
}

static int all_finite(const double *v, int n)
{
    for (int k = 0; k < n; ++k)
        if (!isfinite(v[k]))
            return 0;
    return 1;
}

/* Every field of a successful result is finite (issue 10 item 1). */
static void assert_result_finite(const axyb_result *r, const axyb_residual *res, size_t m)
{
    assert_true(all_finite(r->X.R, 9) && all_finite(r->X.t, 3));
    assert_true(all_finite(r->Y.R, 9) && all_finite(r->Y.t, 3));
    assert_true(isfinite(r->rms_position) && isfinite(r->rms_rotation));
    for (size_t i = 0; i < m; ++i)
        assert_true(isfinite(res[i].position) && isfinite(res[i].rotation));
    assert_true(isfinite(r->sigma_rot) && isfinite(r->sigma_pos));
    if (r->has_covariance) {
        assert_true(all_finite(r->covariance, 144));
        assert_true(all_finite(r->std_tool_pos, 3) && all_finite(r->std_base_pos, 3));
        assert_true(all_finite(r->std_tool_rot, 3) && all_finite(r->std_base_rot, 3));
    }
}

/* Issue 10 item 1: one huge length among 30 good pairs made the squares overflow, and every
 * method returned AXYB_OK with a NaN RMS and a TOOL translation of ~1e153. Now a value the
 * arithmetic cannot square and sum is an input error naming the pair, and whatever is accepted
 * gives a result whose every field is finite. */
static void test_huge_lengths(void **state)
{
    (void)state;
    rng g = {0x5eed0010u};
    enum { M = 30 };
    axyb_pair p[M], q[M];
    axyb_residual res[M];
    fill_random(&g, p, M);
    const axyb_method methods[] = {AXYB_METHOD_ZHUANG, AXYB_METHOD_SHAH, AXYB_METHOD_LI,
                                   AXYB_METHOD_ML, AXYB_METHOD_AUTO};
    for (size_t k = 0; k < sizeof methods / sizeof methods[0]; ++k) {
        axyb_options opt;
        axyb_options_default(&opt);
        opt.method = methods[k];
        axyb_result r;
        axyb_error err;
        /* The case: 1.4e154 in a_tx of one pair; and B, and the sigma. */
        memcpy(q, p, sizeof p);
        q[3].A.t[0] = 1.4e154;
        assert_int_equal(axyb_solve(q, M, &opt, &r, res, &err), AXYB_EINPUT);
        assert_int_equal(err.index, 3);
        if (strstr(err.message, "pair 3: A translation x = 1.4e+154 is too large") == NULL)
            fail_msg("%s: '%s'", axyb_method_name(methods[k]), err.message);
        memcpy(q, p, sizeof p);
        q[17].B.t[2] = -1e200;
        assert_int_equal(axyb_solve(q, M, &opt, &r, res, &err), AXYB_EINPUT);
        assert_int_equal(err.index, 17);
        assert_non_null(strstr(err.message, "pair 17: B translation z = -1e+200 is too large"));
        memcpy(q, p, sizeof p);
        q[5].sigma_pos = 1e160;
        assert_int_equal(axyb_solve(q, M, &opt, &r, res, &err), AXYB_EINPUT);
        assert_int_equal(err.index, 5);
        assert_non_null(strstr(err.message, "pair 5: sigma_rot 0 / sigma_pos 1e+160 is too large"));
        q[5].sigma_pos = 1e-300; /* its weight 1/sigma^2 would overflow */
        assert_int_equal(axyb_solve(q, M, &opt, &r, res, &err), AXYB_EINPUT);
        assert_int_equal(err.index, 5);
        assert_non_null(strstr(err.message, "pair 5: sigma_rot 0 / sigma_pos 1e-300 is too small"));
        opt.sigma_pos = 1e-300; /* the same for a given global sigma: a bad argument */
        assert_int_equal(axyb_solve(p, M, &opt, &r, res, &err), AXYB_EINVAL);
        assert_non_null(
            strstr(err.message, "sigma_pos 1e-300: each must be 0 (estimate) or within"));
        opt.sigma_pos = 0.0;
        /* axyb_check applies the same limit */
        memcpy(q, p, sizeof p);
        q[3].A.t[0] = 1.4e154;
        axyb_diagnostics d;
        assert_int_equal(axyb_check(q, M, 1e-6, &d, &err), AXYB_EINPUT);
        assert_int_equal(err.index, 3);

        /* Every magnitude from 1e5 to 1e300 in one pair: an input error naming it, another
         * honest failure (a linear method's system ruined by the outlier is rank deficient), or
         * a success with every field finite; never a success with NaN or Inf. Beyond the limit
         * it is always the input error. */
        for (double v = 1e5; v < 1e301; v *= 1e5) {
            memcpy(q, p, sizeof p);
            q[11].A.t[1] = v;
            const axyb_status st = axyb_solve(q, M, &opt, &r, res, &err);
            if (getenv("AXYB_TEST_VERBOSE"))
                printf("%s a_ty=%g: %s %s\n", axyb_method_name(methods[k]), v, axyb_status_name(st),
                       st == AXYB_OK ? "" : err.message);
            if (st == AXYB_OK) {
                assert_result_finite(&r, res, M);
                /* the refinement survives it: the pair is an outlier, the rest fit exactly */
                if (methods[k] == AXYB_METHOD_ML || methods[k] == AXYB_METHOD_AUTO) {
                    assert_true(res[11].outlier != 0);
                    assert_true(r.rms_position < 1e-6);
                }
            } else if (st == AXYB_EINPUT)
                assert_int_equal(err.index, 11);
            else if (st != AXYB_EDEGENERATE && st != AXYB_ENOCONVERGE)
                fail_msg("%s, a_ty = %g: %s", axyb_method_name(methods[k]), v, err.message);
            if (v > 1e72)
                assert_int_equal(st, AXYB_EINPUT);
        }
    }
}

/* Issue 10 item 1, noisy data: one huge translation among 30 noisy pairs. ml and auto set the pair
 * aside, but their characteristic length was the RMS spread of all translations, whose sigma
 * floors then grew with the outlier: sigma_pos 1.8e3 and a TOOL std of 343 mm at 1e12 where the
 * clean solve gives 0.06 and 0.01. Now X, Y, sigma_pos and every std stay within a small factor
 * of the clean solve. The linear methods cannot set it aside: their answer is refused as an
 * input error naming the pair rather than returned with a TOOL of ~1e10 and summary "ok". */
static void test_huge_length_noisy(void **state)
{
    (void)state;
    rng g = {0x5eed0011u};
    enum { M = 30 };
    axyb_pair p[M], q[M];
    axyb_residual res[M];
    fill_random(&g, p, M);
    for (size_t i = 0; i < M; ++i) { /* 0.1 mrad and 0.1 mm of noise on every A */
        axyb_transform N = {{0}, {0, 0, 0}};
        rng_rotation_angle(&g, 1e-4, N.R);
        for (int k = 0; k < 3; ++k)
            N.t[k] = 0.1 * rng_normal(&g);
        axyb_transform_compose(&N, &p[i].A, &p[i].A);
    }
    const axyb_method refined[] = {AXYB_METHOD_ML, AXYB_METHOD_AUTO};
    for (size_t k = 0; k < 2; ++k) {
        axyb_options opt;
        axyb_options_default(&opt);
        opt.method = refined[k];
        axyb_result c, r;
        axyb_error err;
        assert_int_equal(axyb_solve(p, M, &opt, &c, res, &err), AXYB_OK);
        assert_true(c.sigma_pos > 0.03 && c.sigma_pos < 0.3);
        const double vals[] = {1e8, 1e12, 1e30, 1e70};
        for (size_t j = 0; j < sizeof vals / sizeof vals[0]; ++j) {
            memcpy(q, p, sizeof p);
            q[7].A.t[0] = vals[j];
            if (axyb_solve(q, M, &opt, &r, res, &err) != AXYB_OK)
                fail_msg("%s a_tx=%g: %s", axyb_method_name(refined[k]), vals[j], err.message);
            assert_true(res[7].outlier != 0);
            assert_true(tdist(r.X.t, c.X.t) < 0.1 && tdist(r.Y.t, c.Y.t) < 0.1);
            if (!(r.sigma_pos < 2.0 * c.sigma_pos && r.sigma_pos > 0.5 * c.sigma_pos))
                fail_msg("%s a_tx=%g: sigma_pos %g vs clean %g", axyb_method_name(refined[k]),
                         vals[j], r.sigma_pos, c.sigma_pos);
            assert_true(r.sigma_rot < 2.0 * c.sigma_rot && r.sigma_rot > 0.5 * c.sigma_rot);
            assert_true(r.has_covariance);
            for (int a = 0; a < 3; ++a) {
                if (!(r.std_tool_pos[a] < 2.0 * c.std_tool_pos[a] &&
                      r.std_base_pos[a] < 2.0 * c.std_base_pos[a]))
                    fail_msg("%s a_tx=%g: std %g %g vs clean %g %g", axyb_method_name(refined[k]),
                             vals[j], r.std_tool_pos[a], r.std_base_pos[a], c.std_tool_pos[a],
                             c.std_base_pos[a]);
                assert_true(r.std_tool_rot[a] < 2.0 * c.std_tool_rot[a]);
                assert_true(r.std_base_rot[a] < 2.0 * c.std_base_rot[a]);
            }
            assert_true(r.rms_position < 2.0 * c.rms_position);
        }
    }
    for (int k = 0; k < 3; ++k) {
        axyb_options opt;
        axyb_options_default(&opt);
        opt.method = kLinear[k];
        axyb_result r;
        axyb_error err;
        assert_int_equal(axyb_solve(p, M, &opt, &r, res, &err), AXYB_OK); /* clean: a success */
        const double vals[] = {1e8, 1e12, 1e30, 1e70};
        for (size_t j = 0; j < sizeof vals / sizeof vals[0]; ++j) {
            memcpy(q, p, sizeof p);
            q[7].A.t[0] = vals[j];
            const axyb_status st = axyb_solve(q, M, &opt, &r, res, &err);
            if (st == AXYB_EDEGENERATE)
                continue; /* an honest failure */
            if (st != AXYB_EINPUT)
                fail_msg("%s a_tx=%g: %s, TOOL %g, rms %g, summary '%s'",
                         axyb_method_name(kLinear[k]), vals[j], axyb_status_name(st), tnorm(r.X.t),
                         r.rms_position, r.diag.summary);
            assert_int_equal(err.index, 7);
            if (strstr(err.message, "pair 7: the ") == NULL ||
                strstr(err.message, "times the data's length scale") == NULL)
                fail_msg("'%s'", err.message);
            assert_null(strstr(r.diag.summary, "ok"));
        }
    }
}

/* One translation of 1e5..1e7 among poses of about 1 m: under the 1000x rule, but a linear
 * answer fitted to it has an RMS position residual beyond the data's length scale (zhuang's
 * TOOL and BASE came out 30 m long, summary ok). Refused, naming the pair by its residual,
 * whether or not residuals are asked for; ml and auto set it aside. Heavy but honest noise
 * (50 mm, 5 % of the scale) is still a success. */
static void test_outlier_linear_residual(void **state)
{
    (void)state;
    rng g = {0x5eed0012u};
    enum { M = 30 };
    axyb_pair p[M], q[M];
    axyb_residual res[M];
    fill_random(&g, p, M);
    memcpy(q, p, sizeof p);
    for (size_t i = 0; i < M; ++i) {
        axyb_transform N = {{0}, {0, 0, 0}}, Nq = {{0}, {0, 0, 0}};
        rng_rotation_angle(&g, 1e-4, N.R);
        rng_rotation_angle(&g, 1e-2, Nq.R);
        for (int k = 0; k < 3; ++k) {
            N.t[k] = 0.1 * rng_normal(&g);
            Nq.t[k] = 50.0 * rng_normal(&g);
        }
        axyb_transform_compose(&N, &p[i].A, &p[i].A);
        axyb_transform_compose(&Nq, &q[i].A, &q[i].A);
    }
    for (int k = 0; k < 3; ++k) {
        axyb_options opt;
        axyb_options_default(&opt);
        opt.method = kLinear[k];
        axyb_result r;
        axyb_error err;
        if (axyb_solve(q, M, &opt, &r, res, &err) != AXYB_OK)
            fail_msg("%s, 50 mm noise: %s", axyb_method_name(kLinear[k]), err.message);
    }
    const double vals[] = {1e5, 1e6, 1e7};
    for (size_t j = 0; j < sizeof vals / sizeof vals[0]; ++j) {
        memcpy(q, p, sizeof p);
        q[7].A.t[1] = vals[j];
        for (int k = 0; k < 3; ++k) {
            axyb_options opt;
            axyb_options_default(&opt);
            opt.method = kLinear[k];
            axyb_result r;
            axyb_error err;
            for (int with_res = 0; with_res < 2; ++with_res) {
                const axyb_status st = axyb_solve(q, M, &opt, &r, with_res ? res : NULL, &err);
                if (st != AXYB_EINPUT)
                    fail_msg("%s a_ty=%g: %s, TOOL %g, rms %g, summary '%s'",
                             axyb_method_name(kLinear[k]), vals[j], axyb_status_name(st),
                             tnorm(r.X.t), r.rms_position, r.diag.summary);
                assert_int_equal(err.index, 7);
                if (strstr(err.message, "pair 7: the ") == NULL ||
                    (strstr(err.message, "rms_position") == NULL &&
                     strstr(err.message, "times the data's length scale") == NULL))
                    fail_msg("'%s'", err.message);
                assert_null(strstr(r.diag.summary, "ok"));
            }
        }
        const axyb_method refined[] = {AXYB_METHOD_ML, AXYB_METHOD_AUTO};
        for (size_t k = 0; k < 2; ++k) {
            axyb_options opt;
            axyb_options_default(&opt);
            opt.method = refined[k];
            axyb_result r;
            axyb_error err;
            if (axyb_solve(q, M, &opt, &r, res, &err) != AXYB_OK)
                fail_msg("%s a_ty=%g: %s", axyb_method_name(refined[k]), vals[j], err.message);
            assert_true(res[7].outlier != 0);
        }
    }
}

static void test_residuals(void **state)
{
    (void)state;
    rng g = {0x5eed0007u};
    axyb_transform X, Y;
    random_xy(&g, &X, &Y);
    axyb_pair p[5];
    for (int i = 0; i < 5; ++i) {
        axyb_transform B;
        rng_transform(&g, 1000.0, &B);
        make_pair(&X, &Y, &B, &p[i]);
    }
    /* move the measured tool position of pair 2 by (3, 4, 0): residual 5; rotate pair 4's A by
     * 0.01 rad */
    p[2].A.t[0] += 3.0;
    p[2].A.t[1] += 4.0;
    double Rz[9], axis[3] = {0, 0, 1};
    axyb_rotation_from_axis_angle(axis, 0.01, Rz);
    axyb_transform Dz = {{0}, {0, 0, 0}};
    memcpy(Dz.R, Rz, sizeof Rz);
    axyb_transform_compose(&Dz, &p[4].A, &p[4].A);
    axyb_residual r[5];
    double rp, rr;
    axyb_error err;
    assert_int_equal(axyb_residuals(p, 5, &X, &Y, r, &rp, &rr, &err), AXYB_OK);
    assert_true(fabs(r[2].position - 5.0) < 1e-9);
    assert_true(r[2].rotation < 1e-12);
    assert_true(fabs(r[4].rotation - 0.01) < 1e-12);
    assert_true(r[0].position < 1e-9 && r[0].rotation < 1e-12);
    assert_true(fabs(rp - sqrt((25.0 + r[4].position * r[4].position) / 5.0)) < 1e-9);
    assert_true(fabs(rr - 0.01 / sqrt(5.0)) < 1e-12);
    assert_int_equal(axyb_residuals(p, 5, NULL, &Y, r, &rp, &rr, &err), AXYB_EINVAL);
}

/* The residuals axyb_solve returns (computed from the quaternions of its validation pass) equal
 * axyb_residuals (3x3 matrix products) at the returned X, Y: noisy pairs, one pair rotated by
 * 0.5 rad (outside the short series), for every linear method. */
static void test_solve_residuals_match(void **state)
{
    (void)state;
    rng g = {0x5eed000au};
    enum { M = 40 };
    axyb_transform X, Y;
    random_xy(&g, &X, &Y);
    axyb_pair p[M];
    for (int i = 0; i < M; ++i) {
        axyb_transform B, N = {{0}, {rng_range(&g, -0.1, 0.1), 0.0, 0.2}};
        rng_transform(&g, 1000.0, &B);
        make_pair(&X, &Y, &B, &p[i]);
        rng_rotation_angle(&g, i == 7 ? 0.5 : 1e-3, N.R);
        axyb_transform_compose(&N, &p[i].A, &p[i].A);
    }
    for (int k = 0; k < 3; ++k) {
        axyb_options opt;
        axyb_options_default(&opt);
        opt.method = kLinear[k];
        axyb_result res;
        axyb_residual rs[M], rr[M];
        axyb_error err;
        if (axyb_solve(p, M, &opt, &res, rs, &err) != AXYB_OK)
            fail_msg("%s: %s", axyb_method_name(opt.method), err.message);
        double rp, rrot;
        assert_int_equal(axyb_residuals(p, M, &res.X, &res.Y, rr, &rp, &rrot, &err), AXYB_OK);
        for (int i = 0; i < M; ++i) {
            if (!(fabs(rs[i].position - rr[i].position) <= 1e-9 * (1.0 + rr[i].position) &&
                  fabs(rs[i].rotation - rr[i].rotation) <= 1e-12 * (1.0 + rr[i].rotation)))
                fail_msg("%s pair %d: solve residual %.15g / %.15g, axyb_residuals %.15g / %.15g",
                         axyb_method_name(opt.method), i, rs[i].position, rs[i].rotation,
                         rr[i].position, rr[i].rotation);
        }
        assert_true(rr[7].rotation > 0.4);
        assert_true(fabs(res.rms_position - rp) <= 1e-9 * rp);
        assert_true(fabs(res.rms_rotation - rrot) <= 1e-12 * rrot);
    }
}

static void test_options_and_names(void **state)
{
    (void)state;
    axyb_options o;
    axyb_options_default(&o);
    assert_int_equal(o.method, AXYB_METHOD_AUTO);
    assert_true(o.tol == AXYB_ROT_TOL);
    assert_int_equal(o.robust, 1);
    assert_int_equal(o.max_iterations, 100);
    assert_int_equal(o.covariance, 1);
    const char *names[] = {"auto", "ml", "zhuang", "shah", "li"};
    for (int k = 0; k < 5; ++k) {
        axyb_method m;
        axyb_error err;
        assert_string_equal(axyb_method_name((axyb_method)k), names[k]);
        assert_int_equal(axyb_method_from_name(names[k], &m, &err), AXYB_OK);
        assert_int_equal(m, k);
    }
    axyb_method m;
    axyb_error err;
    assert_int_equal(axyb_method_from_name("tsai", &m, &err), AXYB_EINVAL);
    assert_non_null(strstr(err.message, "tsai"));
    assert_string_equal(axyb_method_name((axyb_method)99), "unknown");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact_random),
        cmocka_unit_test(test_exact_a_near_pi),
        cmocka_unit_test(test_exact_y_near_pi),
        cmocka_unit_test(test_exact_sign_traps),
        cmocka_unit_test(test_puma_table1),
        cmocka_unit_test(test_invalid_input),
        cmocka_unit_test(test_residuals),
        cmocka_unit_test(test_options_and_names),
        cmocka_unit_test(test_x_near_pi_noisy),
        cmocka_unit_test(test_solve_residuals_match),
        cmocka_unit_test(test_huge_lengths),
        cmocka_unit_test(test_huge_length_noisy),
        cmocka_unit_test(test_outlier_linear_residual),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
