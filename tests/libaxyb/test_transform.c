/* transform.h: conversions round-trip (quaternion, matrix, axis-angle, Z-Y-Z, exp/log) at
 * ordinary angles and at and near 0 and pi; compose/inverse/apply; validation messages. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

#include "testutil.h"

static void matmul3(const double a[9], const double b[9], double out[9])
{
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
            out[3 * r + c] = a[3 * r] * b[c] + a[3 * r + 1] * b[3 + c] + a[3 * r + 2] * b[6 + c];
}

static void rz(double a, double R[9])
{
    const double m[9] = {cos(a), -sin(a), 0, sin(a), cos(a), 0, 0, 0, 1};
    memcpy(R, m, sizeof m);
}

static void ry(double a, double R[9])
{
    const double m[9] = {cos(a), 0, sin(a), 0, 1, 0, -sin(a), 0, cos(a)};
    memcpy(R, m, sizeof m);
}

/* Angles to test: ordinary, and at / near 0 and pi. */
static const double kAngles[] = {0.0,          1e-15,        1e-10, 1e-7,        1e-4,
                                 0.3,          1.0,          2.0,   M_PI - 1e-4, M_PI - 1e-7,
                                 M_PI - 1e-10, M_PI - 1e-15, M_PI};

static void test_quat_matrix_roundtrip(void **state)
{
    (void)state;
    rng g = {0xabc001u};
    for (int n = 0; n < 13 * 20; ++n) {
        double k[3], R[9], R2[9];
        rng_unit3(&g, k);
        const double th = kAngles[n % 13];
        axyb_rotation_from_axis_angle(k, th, R);
        axyb_quat q;
        axyb_quat_from_matrix(R, &q);
        assert_true(q.w >= 0.0);
        assert_true(fabs(sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z) - 1.0) < 1e-15);
        /* the quaternion is cos(th/2), sin(th/2) k up to the overall sign */
        const double s = sin(th / 2), sg = (q.x * k[0] + q.y * k[1] + q.z * k[2]) < 0 ? -1 : 1;
        assert_true(fabs(q.w - cos(th / 2)) < 1e-15 || fabs(q.w + cos(th / 2)) < 1e-15);
        assert_true(fabs(q.x - sg * s * k[0]) < 2e-15 && fabs(q.y - sg * s * k[1]) < 2e-15 &&
                    fabs(q.z - sg * s * k[2]) < 2e-15);
        axyb_quat_to_matrix(&q, R2);
        assert_true(max_abs_diff(R, R2, 9) < 2e-15);
    }
    /* the paper's example of (21): a half-turn about (0, .707, .707) */
    const double Rp[9] = {-1, 0, 0, 0, 0, 1, 0, 1, 0};
    axyb_quat q;
    axyb_quat_from_matrix(Rp, &q);
    assert_true(fabs(q.w) < 1e-15 && fabs(q.x) < 1e-15);
    assert_true(fabs(fabs(q.y) - M_SQRT1_2) < 1e-15 && fabs(q.y - q.z) < 1e-15);
    /* Hamilton product: i * j = k */
    axyb_quat i = {0, 1, 0, 0}, j = {0, 0, 1, 0}, ij;
    axyb_quat_multiply(&i, &j, &ij);
    assert_true(ij.w == 0 && ij.x == 0 && ij.y == 0 && ij.z == 1);
    /* product of quaternions = product of matrices */
    for (int n = 0; n < 50; ++n) {
        double A[9], B[9], AB[9], M[9];
        rng_rotation(&g, A);
        rng_rotation(&g, B);
        matmul3(A, B, AB);
        axyb_quat qa, qb, qab;
        axyb_quat_from_matrix(A, &qa);
        axyb_quat_from_matrix(B, &qb);
        axyb_quat_multiply(&qa, &qb, &qab);
        axyb_quat_to_matrix(&qab, M);
        assert_true(max_abs_diff(M, AB, 9) < 1e-14);
    }
}

static void test_axis_angle_exp_log(void **state)
{
    (void)state;
    rng g = {0xabc002u};
    for (int n = 0; n < 13 * 20; ++n) {
        double k[3], R[9], R2[9], w[3], v[3], axis[3], ang;
        rng_unit3(&g, k);
        const double th = kAngles[n % 13];
        for (int i = 0; i < 3; ++i)
            w[i] = th * k[i];
        axyb_rotation_exp(w, R);
        axyb_rotation_log(R, v);
        if (th < M_PI - 1e-9) {
            /* log(exp(w)) = w with relative accuracy, also at 1e-15 rad */
            assert_true(tdist(v, w) <= 1e-15 * (1.0 + th) + 4e-16 * th / (M_PI - th));
        } else {
            /* at pi the sign of the axis is free: compare rotations */
            axyb_rotation_exp(v, R2);
            assert_true(max_abs_diff(R, R2, 9) < 1e-14);
            assert_true(fabs(tnorm(v) - th) < 1e-14);
        }
        axyb_rotation_to_axis_angle(R, axis, &ang);
        assert_true(fabs(ang - th) < 1e-15 * (1 + th) + (th > 3 ? 1e-13 : 0));
        if (th > 1e-10) {
            const double d = axis[0] * k[0] + axis[1] * k[1] + axis[2] * k[2];
            assert_true(fabs(fabs(d) - 1.0) < 1e-12);
        }
        axyb_rotation_from_axis_angle(axis, ang, R2);
        assert_true(max_abs_diff(R, R2, 9) < 1e-14);
        assert_true(fabs(axyb_rotation_angle_between(R, R2)) < 1e-14);
    }
    /* exp near 0 is I + [w]x to second order */
    const double w[3] = {1e-9, -2e-9, 3e-9};
    double R[9];
    axyb_rotation_exp(w, R);
    const double E[9] = {1, -3e-9, -2e-9, 3e-9, 1, -1e-9, 2e-9, 1e-9, 1};
    assert_true(max_abs_diff(R, E, 9) < 1e-17);
    /* angle_between: exact values away from and near 0 and pi */
    double A[9], B[9], D[9];
    rng_rotation(&g, A);
    for (int n = 1; n < 13; ++n) {
        rng_rotation_angle(&g, kAngles[n], D);
        matmul3(A, D, B);
        assert_true(fabs(axyb_rotation_angle_between(A, B) - kAngles[n]) <
                    1e-15 * 10 + 1e-15 * kAngles[n] * 10);
    }
    /* zero axis gives the identity */
    const double z[3] = {0, 0, 0};
    axyb_rotation_from_axis_angle(z, 1.0, R);
    const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    assert_true(max_abs_diff(R, I, 9) == 0.0);
}

static void test_zyz(void **state)
{
    (void)state;
    rng g = {0xabc003u};
    for (int n = 0; n < 400; ++n) {
        double e[3], R[9], R2[9], A[9], B[9], C[9], T[9], e2[3];
        e[0] = rng_range(&g, -M_PI, M_PI);
        e[2] = rng_range(&g, -M_PI, M_PI);
        e[1] = n % 4 == 0 ? kAngles[n / 4 % 13] : rng_range(&g, 0, M_PI);
        axyb_rotation_from_zyz(e, R);
        /* definition: R = Rz(phi) Ry(theta) Rz(psi) */
        rz(e[0], A);
        ry(e[1], B);
        rz(e[2], C);
        matmul3(A, B, T);
        matmul3(T, C, R2);
        assert_true(max_abs_diff(R, R2, 9) < 1e-15 * 4);
        axyb_rotation_to_zyz(R, e2);
        assert_true(e2[1] >= 0.0 && e2[1] <= M_PI);
        axyb_rotation_from_zyz(e2, R2);
        assert_true(max_abs_diff(R, R2, 9) < 1e-14);
        if (e[1] > 1e-6 && e[1] < M_PI - 1e-6) /* away from gimbal lock the angles come back */
            assert_true(fabs(e2[0] - e[0]) < 1e-9 && fabs(e2[1] - e[1]) < 1e-12 &&
                        fabs(remainder(e2[2] - e[2], 2 * M_PI)) < 1e-9);
        if (e[1] == 0.0 || e[1] == M_PI)
            assert_true(e2[2] == 0.0); /* documented convention at gimbal lock */
    }
}

static void test_compose_inverse_apply(void **state)
{
    (void)state;
    rng g = {0xabc004u};
    for (int n = 0; n < 50; ++n) {
        axyb_transform a, b, ab, ai, I, c;
        rng_transform(&g, 1000, &a);
        rng_transform(&g, 1000, &b);
        axyb_transform_compose(&a, &b, &ab);
        const double p[3] = {rng_range(&g, -5, 5), rng_range(&g, -5, 5), rng_range(&g, -5, 5)};
        double bp[3], abp[3], abp2[3];
        axyb_transform_apply(&b, p, bp);
        axyb_transform_apply(&a, bp, abp);
        axyb_transform_apply(&ab, p, abp2);
        assert_true(tdist(abp, abp2) < 1e-11);
        axyb_transform_inverse(&a, &ai);
        axyb_transform_compose(&a, &ai, &I);
        axyb_transform id;
        axyb_transform_identity(&id);
        assert_true(max_abs_diff(I.R, id.R, 9) < 1e-15 && tnorm(I.t) < 1e-12);
        c = a; /* aliasing */
        axyb_transform_compose(&c, &b, &c);
        assert_true(max_abs_diff(c.R, ab.R, 9) == 0 && max_abs_diff(c.t, ab.t, 3) == 0);
        c = a;
        axyb_transform_inverse(&c, &c);
        assert_true(max_abs_diff(c.R, ai.R, 9) == 0);
        double m[16];
        axyb_transform_to_matrix4(&a, m);
        assert_true(m[3] == a.t[0] && m[1] == a.R[1] && m[15] == 1.0 && m[12] == 0.0);
        axyb_transform back;
        axyb_error err;
        assert_int_equal(axyb_transform_from_matrix4(m, 1e-9, &back, &err), AXYB_OK);
        assert_true(max_abs_diff(back.R, a.R, 9) == 0 && max_abs_diff(back.t, a.t, 3) == 0);
        m[14] = 0.5;
        assert_int_equal(axyb_transform_from_matrix4(m, 1e-9, &back, &err), AXYB_EINPUT);
        assert_non_null(strstr(err.message, "bottom row"));
        m[14] = 0;
        m[5] = NAN;
        assert_int_equal(axyb_transform_from_matrix4(m, 1e-9, &back, &err), AXYB_EINPUT);
        assert_non_null(strstr(err.message, "[1][1] is not finite"));
    }
}

static void test_validation(void **state)
{
    (void)state;
    axyb_error err;
    double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    assert_int_equal(axyb_rotation_validate(R, 1e-6, &err), AXYB_OK);
    assert_int_equal(err.status, AXYB_OK);
    R[1] = 0.01;
    assert_int_equal(axyb_rotation_validate(R, 1e-6, &err), AXYB_EINPUT);
    assert_string_equal(err.message,
                        "rotation is not orthonormal (max |R^T R - I| = 1.0e-02 > 1e-06)");
    assert_int_equal(axyb_rotation_validate(R, 0.1, &err), AXYB_OK);
    double F[9] = {1, 0, 0, 0, 1, 0, 0, 0, -1};
    assert_int_equal(axyb_rotation_validate(F, 1e-6, &err), AXYB_EINPUT);
    assert_non_null(strstr(err.message, "det -1, not +1"));
    assert_non_null(strstr(err.message, "reflection"));
    F[4] = NAN;
    assert_int_equal(axyb_rotation_validate(F, 1e-6, &err), AXYB_EINPUT);
    assert_non_null(strstr(err.message, "non-finite"));

    axyb_quat q = {1.0 + 1e-3, 0, 0, 0};
    assert_int_equal(axyb_quat_validate(&q, 1e-6, &err), AXYB_EINPUT);
    assert_non_null(strstr(err.message, "not unit (|q| = 1.001"));
    assert_non_null(strstr(err.message, "> 1e-06"));
    const double t[3] = {1, 2, 3};
    axyb_transform T;
    assert_int_equal(axyb_transform_from_quat(&q, t, 1e-6, &T, &err), AXYB_EINPUT);
    assert_int_equal(axyb_transform_from_quat(&q, t, 1e-2, &T, &err), AXYB_OK);
    assert_int_equal(axyb_rotation_validate(T.R, 1e-14, &err), AXYB_OK); /* normalised */
    const double tn[3] = {1, INFINITY, 3};
    assert_int_equal(axyb_transform_from_quat(&q, tn, 1e-2, &T, &err), AXYB_EINPUT);
    assert_non_null(strstr(err.message, "translation component y"));
    T.t[2] = NAN;
    assert_int_equal(axyb_transform_validate(&T, 1e-6, &err), AXYB_EINPUT);
    q.x = NAN;
    assert_int_equal(axyb_quat_validate(&q, 1e-6, &err), AXYB_EINPUT);
    assert_non_null(strstr(err.message, "component x"));

    /* orthonormalisation: only on request; nearest rotation, det +1 even from a reflection */
    rng g = {0xabc005u};
    double A[9], M[9], O[9];
    rng_rotation(&g, A);
    for (int i = 0; i < 9; ++i)
        M[i] = A[i] + rng_range(&g, -1e-4, 1e-4);
    assert_int_equal(axyb_rotation_validate(M, 1e-6, &err), AXYB_EINPUT);
    assert_int_equal(axyb_rotation_orthonormalize(M, O, &err), AXYB_OK);
    assert_int_equal(axyb_rotation_validate(O, 1e-14, &err), AXYB_OK);
    assert_true(axyb_rotation_angle_between(O, A) < 3e-4);
    const double Z[9] = {0};
    assert_int_equal(axyb_rotation_orthonormalize(Z, O, &err), AXYB_EINPUT);
    double Fl[9] = {1, 0, 0, 0, 1, 0, 0, 0, -1};
    assert_int_equal(axyb_rotation_orthonormalize(Fl, O, &err), AXYB_OK);
    assert_int_equal(axyb_rotation_validate(O, 1e-14, &err), AXYB_OK);
    assert_int_equal(axyb_rotation_validate(NULL, 1e-6, &err), AXYB_EINVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_quat_matrix_roundtrip),
        cmocka_unit_test(test_axis_angle_exp_log),
        cmocka_unit_test(test_zyz),
        cmocka_unit_test(test_compose_inverse_apply),
        cmocka_unit_test(test_validation),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
