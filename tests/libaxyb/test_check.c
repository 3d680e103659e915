/* axyb_check and the degenerate statuses of axyb_solve: each uniqueness condition of the paper
 * (Thm 3.1-3.3) gives its named status, and the diagnostics hold the measured quantities. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

#include "testutil.h"

typedef struct cell {
    axyb_transform X, Y, A0;
} cell;

static void cell_init(rng *g, cell *c)
{
    rng_transform(g, 100.0, &c->X);
    rng_transform(g, 1000.0, &c->Y);
    rng_transform(g, 1000.0, &c->A0);
}

/* Pair whose tool rotation is A0 * Rot(axis, angle), at a random position. */
static void cell_pair(rng *g, const cell *c, const double axis[3], double angle, axyb_pair *p)
{
    axyb_transform D, A, Yi, YiA;
    axyb_rotation_from_axis_angle(axis, angle, D.R);
    for (int k = 0; k < 3; ++k)
        D.t[k] = rng_range(g, -300, 300);
    axyb_transform_compose(&c->A0, &D, &A);
    axyb_transform_inverse(&c->Y, &Yi);
    axyb_transform_compose(&Yi, &A, &YiA);
    memset(p, 0, sizeof *p);
    p->A = A;
    axyb_transform_compose(&YiA, &c->X, &p->B);
}

/* Asserts axyb_check and every method of axyb_solve report `flag` as the named condition. */
static void expect_degenerate(const axyb_pair *p, size_t m, unsigned flag, const char *needle)
{
    axyb_diagnostics d;
    axyb_error err;
    assert_int_equal(axyb_check(p, m, 1e-6, &d, &err), AXYB_EDEGENERATE);
    if (!(d.degenerate & flag))
        fail_msg("flags 0x%x lack 0x%x (%s)", d.degenerate, flag, d.summary);
    if (strstr(d.summary, needle) == NULL || strstr(err.message, needle) == NULL)
        fail_msg("summary '%s' / message '%s' lack '%s'", d.summary, err.message, needle);
    assert_int_equal(err.status, AXYB_EDEGENERATE);
    for (int k = 0; k < 5; ++k) {
        axyb_options opt;
        axyb_options_default(&opt);
        opt.method = (axyb_method)k;
        axyb_result res;
        assert_int_equal(axyb_solve(p, m, &opt, &res, NULL, &err), AXYB_EDEGENERATE);
        assert_true(res.diag.degenerate & flag);
        assert_non_null(strstr(err.message, needle));
    }
}

static const double kX[3] = {1, 0, 0}, kY[3] = {0, 1, 0}, kZ[3] = {0, 0, 1};

static void test_too_few_pairs(void **state)
{
    (void)state;
    rng g = {0xc0ffee01u};
    cell c;
    cell_init(&g, &c);
    axyb_pair p[2];
    cell_pair(&g, &c, kX, 0.0, &p[0]);
    cell_pair(&g, &c, kY, 1.0, &p[1]);
    expect_degenerate(p, 2, AXYB_DEGEN_TOO_FEW_PAIRS,
                      "at least 3 are needed to determine X and Y (Thm 3.1)");
    expect_degenerate(p, 1, AXYB_DEGEN_TOO_FEW_PAIRS, "only 1 pair:");
    expect_degenerate(p, 0, AXYB_DEGEN_TOO_FEW_PAIRS, "only 0 pairs");
}

static void test_identical_rotations(void **state)
{
    (void)state;
    rng g = {0xc0ffee02u};
    cell c;
    cell_init(&g, &c);
    axyb_pair p[6];
    for (int i = 0; i < 6; ++i) /* translation only, and a 1e-8 rad wobble */
        cell_pair(&g, &c, kZ, i * 1e-8, &p[i]);
    expect_degenerate(p, 6, AXYB_DEGEN_NO_ROTATION, "all A rotations are the same");
    axyb_diagnostics d;
    axyb_check(p, 6, 1e-6, &d, NULL);
    assert_int_equal(d.distinct_rotations, 1);
    assert_true(d.max_rel_angle < 1e-6);
}

static void test_repeated_rotations(void **state)
{
    (void)state;
    rng g = {0xc0ffee03u};
    cell c;
    cell_init(&g, &c);
    axyb_pair p[6];
    for (int i = 0; i < 6; ++i) /* two orientations, different positions */
        cell_pair(&g, &c, kY, i % 2 ? 0.7 : 0.0, &p[i]);
    expect_degenerate(p, 6, AXYB_DEGEN_REPEATED, "only 2 distinct rotations among 6 pairs");
    axyb_diagnostics d;
    axyb_check(p, 6, 1e-6, &d, NULL);
    assert_int_equal(d.distinct_rotations, 2);
    /* the position system is singular too, although m = 6 >= 3 */
    assert_true(d.degenerate & AXYB_DEGEN_POS_RANK);
}

static void test_same_axis(void **state)
{
    (void)state;
    rng g = {0xc0ffee04u};
    cell c;
    cell_init(&g, &c);
    axyb_pair p[8];
    double axis[3];
    rng_unit3(&g, axis);
    for (int i = 0; i < 8; ++i) /* 8 distinct rotations, one relative axis */
        cell_pair(&g, &c, axis, 0.4 * i - 1.0, &p[i]);
    expect_degenerate(p, 8, AXYB_DEGEN_SAME_AXIS,
                      "all relative rotations share one axis: rotation about it is unobservable");
    axyb_diagnostics d;
    axyb_check(p, 8, 1e-6, &d, NULL);
    assert_int_equal(d.distinct_rotations, 8);
    assert_true(d.max_axis_spread < 1e-9);
    assert_true(d.degenerate & AXYB_DEGEN_POS_RANK);
    assert_true(d.degenerate & AXYB_DEGEN_ROT_RANK);
    assert_true(d.pos_sv_min < 1e-6 * d.pos_sv_max);
}

static void test_half_turns(void **state)
{
    (void)state;
    rng g = {0xc0ffee05u};
    cell c;
    cell_init(&g, &c);
    axyb_pair p[4];
    /* relative angles only 0 and pi about x, y, z: Rot(z, pi) commutes with all of them */
    cell_pair(&g, &c, kX, 0.0, &p[0]);
    cell_pair(&g, &c, kX, M_PI, &p[1]);
    cell_pair(&g, &c, kY, M_PI, &p[2]);
    cell_pair(&g, &c, kZ, M_PI, &p[3]);
    expect_degenerate(p, 3, AXYB_DEGEN_HALF_TURN, "half-turns (pi)");
    expect_degenerate(p, 4, AXYB_DEGEN_HALF_TURN, "X and Y have two solutions");
    axyb_diagnostics d;
    axyb_check(p, 4, 1e-6, &d, NULL);
    assert_true(fabs(d.min_rel_angle - M_PI) < 1e-9 && fabs(d.max_rel_angle - M_PI) < 1e-9);
    assert_true(fabs(d.max_axis_spread - M_PI / 2) < 1e-9);
    /* half-turns about coplanar axes at 45 deg: still ambiguous (about their common normal) */
    const double k45[3] = {M_SQRT1_2, M_SQRT1_2, 0};
    cell_pair(&g, &c, k45, M_PI, &p[2]);
    expect_degenerate(p, 3, AXYB_DEGEN_HALF_TURN, "half-turns (pi)");
}

/* Half-turns about three non-coplanar, non-perpendicular axes determine X and Y: not flagged,
 * and solved exactly (the relative rotations among pairs 1..3 are generic). */
static void test_half_turns_unique(void **state)
{
    (void)state;
    rng g = {0xc0ffee06u};
    cell c;
    cell_init(&g, &c);
    const double k1[3] = {M_SQRT1_2, M_SQRT1_2, 0}, k2[3] = {M_SQRT1_2, 0, M_SQRT1_2};
    axyb_pair p[4];
    cell_pair(&g, &c, kX, 0.0, &p[0]);
    cell_pair(&g, &c, kX, M_PI, &p[1]);
    cell_pair(&g, &c, k1, M_PI, &p[2]);
    cell_pair(&g, &c, k2, M_PI, &p[3]);
    axyb_diagnostics d;
    axyb_error err;
    assert_int_equal(axyb_check(p, 4, 1e-6, &d, &err), AXYB_OK);
    assert_int_equal(d.degenerate, 0);
    const axyb_method ms[] = {AXYB_METHOD_ZHUANG, AXYB_METHOD_SHAH, AXYB_METHOD_LI};
    for (int k = 0; k < 3; ++k) {
        axyb_options opt;
        axyb_options_default(&opt);
        opt.method = ms[k];
        axyb_result res;
        if (axyb_solve(p, 4, &opt, &res, NULL, &err) != AXYB_OK)
            fail_msg("%s: %s", axyb_method_name(ms[k]), err.message);
        assert_true(axyb_rotation_angle_between(res.X.R, c.X.R) < 1e-9);
        assert_true(axyb_rotation_angle_between(res.Y.R, c.Y.R) < 1e-9);
        assert_true(tdist(res.Y.t, c.Y.t) < 1e-6);
    }
}

/* The validation of axyb_check (a fast sufficient test, the exact one for the pairs it does not
 * pass) accepts exactly what axyb_rotation_validate accepts: random perturbations of a rotation
 * of 1/20 to 4 times the tolerance, on either side, every entry or one column. */
static void test_validation_agrees_with_exact(void **state)
{
    (void)state;
    rng g = {0x5eed0010u};
    const double tol = 1e-6;
    cell c;
    cell_init(&g, &c);
    axyb_pair p[4];
    for (int i = 0; i < 4; ++i) {
        double axis[3];
        rng_unit3(&g, axis);
        cell_pair(&g, &c, axis, rng_range(&g, 0.5, 2.5), &p[i]);
    }
    int accepted = 0, rejected = 0;
    for (int trial = 0; trial < 4000; ++trial) {
        axyb_pair q[4];
        memcpy(q, p, sizeof p);
        double *R = (trial & 1) ? q[2].B.R : q[2].A.R;
        const double scale = tol * exp(rng_range(&g, log(0.05), log(4.0)));
        const int col = (trial & 2) ? (int)(rng_uniform(&g) * 3.0) : -1;
        for (int k = 0; k < 9; ++k)
            if (col < 0 || k % 3 == col)
                R[k] += scale * rng_range(&g, -1.0, 1.0);
        axyb_error e1, e2;
        axyb_diagnostics d;
        const axyb_status exact = axyb_rotation_validate(R, tol, &e1);
        const axyb_status got = axyb_check(q, 4, tol, &d, &e2);
        if (exact == AXYB_OK) {
            if (got == AXYB_EINPUT)
                fail_msg("trial %d: rejected (%s) what the exact test accepts", trial, e2.message);
            ++accepted;
        } else {
            assert_int_equal(got, AXYB_EINPUT);
            assert_int_equal(e2.index, 2);
            ++rejected;
        }
    }
    /* both verdicts are exercised */
    assert_true(accepted > 500 && rejected > 500);
}

static void test_good_data_diagnostics(void **state)
{
    (void)state;
    rng g = {0xc0ffee07u};
    cell c;
    cell_init(&g, &c);
    axyb_pair p[5];
    cell_pair(&g, &c, kX, 0.0, &p[0]);
    cell_pair(&g, &c, kX, 0.5, &p[1]);
    cell_pair(&g, &c, kY, 1.0, &p[2]);
    cell_pair(&g, &c, kZ, 2.0, &p[3]);
    cell_pair(&g, &c, kZ, 2.0 + 1e-8, &p[4]); /* the same rotation as pair 3 within 1e-6 */
    axyb_diagnostics d;
    axyb_error err;
    assert_int_equal(axyb_check(p, 5, 1e-6, &d, &err), AXYB_OK);
    assert_int_equal(err.status, AXYB_OK);
    assert_int_equal(d.degenerate, 0);
    assert_int_equal(d.pairs, 5);
    assert_int_equal(d.distinct_rotations, 4);
    assert_true(fabs(d.min_rel_angle - 0.5) < 1e-12);
    assert_true(fabs(d.max_rel_angle - (2.0 + 1e-8)) < 1e-12);
    assert_true(fabs(d.max_axis_spread - M_PI / 2) < 1e-12);
    assert_true(d.rot_sv_min > 0.1 && d.pos_sv_min > 0.1);
    assert_true(isfinite(d.rot_cond) && isfinite(d.pos_cond));
    assert_true(strncmp(d.summary, "ok: 5 pairs, 4 distinct rotations", 33) == 0);

    /* nearly one axis (spread 1e-4 rad): solvable, but warned */
    double k2[3] = {0, 1e-4, 1};
    cell_pair(&g, &c, kZ, 0.0, &p[0]);
    cell_pair(&g, &c, kZ, 0.5, &p[1]);
    cell_pair(&g, &c, k2, 1.0, &p[2]);
    cell_pair(&g, &c, kZ, 2.0, &p[3]);
    assert_int_equal(axyb_check(p, 4, 1e-6, &d, &err), AXYB_OK);
    assert_true(d.warnings & AXYB_WARN_NEAR_DEGENERATE);
    assert_non_null(strstr(d.summary, "near-degenerate"));
    assert_true(d.max_axis_spread > 0.9e-4 && d.max_axis_spread < 1.1e-4);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_too_few_pairs),
        cmocka_unit_test(test_identical_rotations),
        cmocka_unit_test(test_repeated_rotations),
        cmocka_unit_test(test_same_axis),
        cmocka_unit_test(test_half_turns),
        cmocka_unit_test(test_half_turns_unique),
        cmocka_unit_test(test_good_data_diagnostics),
        cmocka_unit_test(test_validation_agrees_with_exact),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
