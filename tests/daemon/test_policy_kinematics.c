/* The solve policy with [solve] kinematics (issue 14), on synthetic pairs:
 *  - below kinematics_min_pairs: BASE/TOOL only, equal to axyb_solve of the same pairs;
 *  - from it on: the kinematic calibration's BASE/TOOL (equal to axyb_kin_to_result of
 *    axyb_kinematics_solve on the same samples, called here), its parameters, calibration.json
 *    with the "kinematics" block;
 *  - a kinematic solve that fails (a 16-joint arm: 10 pairs give 60 residuals for its 76
 *    parameters) leaves the run's BASE/TOOL solve as the result, with the reason in the
 *    diagnostics, and no kinematic parameters;
 *  - a later run whose BASE/TOOL solve fails keeps the good kinematic calibration. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "axyb/axyb.h"
#include "axyb/kinematics.h"
#include "config.h"
#include "policy.h"
#include "store.h"

#define DEG (M_PI / 180.0)

static uint64_t rng = 0x9e3779b97f4a7c15ull;
static double unit(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static void cell(axyb_transform *base, axyb_transform *tool)
{
    const double ab[3] = {0.48, -0.6, 0.64}, at[3] = {0.0, 0.6, 0.8};
    axyb_rotation_from_axis_angle(ab, 0.7, base->R);
    axyb_rotation_from_axis_angle(at, 0.4, tool->R);
    const double bt[3] = {800, -300, 200}, tt[3] = {10, -20, 120};
    memcpy(base->t, bt, sizeof bt);
    memcpy(tool->t, tt, sizeof tt);
}

/* m exact pairs of robot `tru` (random joints in +-100 deg) into st. */
static void add_pairs(store *st, const axyb_robot_model *tru, int m)
{
    axyb_transform base, tool;
    cell(&base, &tool);
    for (int i = 0; i < m; i++) {
        station_pair sp;
        memset(&sp, 0, sizeof sp);
        sp.num_joints = tru->joints;
        for (int j = 0; j < tru->joints; j++)
            sp.q[j] = DEG * (200 * unit() - 100);
        axyb_transform B, t, A;
        axyb_error e;
        assert_int_equal(axyb_fk(tru, sp.q, (size_t)tru->joints, &B, &e), AXYB_OK);
        axyb_transform_compose(&base, &B, &t);
        axyb_transform_compose(&t, &tool, &A);
        axyb_quat q;
        axyb_quat_from_matrix(A.R, &q);
        const double s = q.w < 0 ? -1 : 1;
        sp.orientation[0] = s * q.w;
        sp.orientation[1] = s * q.x;
        sp.orientation[2] = s * q.y;
        sp.orientation[3] = s * q.z;
        memcpy(sp.position, A.t, sizeof sp.position);
        store_add(st, &sp);
    }
}

static void configure(policy *p, const char *text, config *cfg)
{
    config_errors errs;
    assert_int_equal(config_parse(text, strlen(text), cfg, &errs), 0);
    char err[256];
    assert_int_equal(policy_configure(p, cfg, err, sizeof err), 0);
}

static double diff(const axyb_transform *a, const axyb_transform *b)
{
    double d = 0;
    for (int i = 0; i < 9; i++)
        d = fmax(d, fabs(a->R[i] - b->R[i]));
    for (int i = 0; i < 3; i++)
        d = fmax(d, fabs(a->t[i] - b->t[i]) / 1000);
    return d;
}

/* The store's pairs as libaxyb samples (q, A) and pairs (A, FK_nominal(q)). */
static size_t samples_of(const store *st, const axyb_robot_model *nom, axyb_kin_sample *ks,
                         axyb_pair *pairs)
{
    size_t m = (size_t)store_count(st);
    for (size_t i = 0; i < m; i++) {
        const station_pair *sp = store_get(st, (int)i);
        axyb_error e;
        const axyb_quat q = {sp->orientation[0], sp->orientation[1], sp->orientation[2],
                             sp->orientation[3]};
        memset(&ks[i], 0, sizeof ks[i]);
        memcpy(ks[i].q, sp->q, sizeof sp->q);
        assert_int_equal(axyb_transform_from_quat(&q, sp->position, AXYB_QUAT_TOL, &ks[i].A, &e),
                         AXYB_OK);
        pairs[i].A = ks[i].A;
        assert_int_equal(axyb_fk(nom, sp->q, (size_t)nom->joints, &pairs[i].B, &e), AXYB_OK);
    }
    return m;
}

static void test_threshold_and_result(void **state)
{
    (void)state;
    config cfg;
    policy *p = policy_create();
    configure(p,
              "[solve]\nkinematics = true\nkinematics_min_pairs = 40\nsigma_rot_deg = 0.001\n"
              "sigma_pos = 0.01\n",
              &cfg);
    axyb_robot_model tru = cfg.model;
    for (int j = 0; j < 6; j++) {
        tru.link[j].theta += 0.05 * DEG;
        tru.link[j].d += (j % 2 ? 0.5 : -0.5);
        tru.link[j].a += 0.5;
        tru.link[j].alpha -= 0.05 * DEG;
    }
    store *st = store_create("/nonexistent-policy-test", 1000);
    assert_non_null(st);
    static axyb_kin_sample ks[64];
    static axyb_pair pairs[64];
    char msg[512];
    policy_result r;

    /* 39 pairs: BASE/TOOL only, axyb_solve's result. */
    add_pairs(st, &tru, 39);
    assert_int_equal(policy_run(p, st, msg, sizeof msg), POLICY_SOLVED);
    policy_get_result(p, &r);
    assert_null(r.kin);
    assert_int_equal(r.kin_failed, 0);
    size_t m = samples_of(st, &cfg.model, ks, pairs);
    axyb_options o;
    axyb_options_default(&o);
    o.sigma_rot = 0.001 * DEG;
    o.sigma_pos = 0.01;
    axyb_result bt;
    axyb_error e;
    assert_int_equal(axyb_solve(pairs, m, &o, &bt, NULL, &e), AXYB_OK);
    assert_true(diff(&bt.X, &r.good->X) < 1e-12 && diff(&bt.Y, &r.good->Y) < 1e-12);
    char *json = policy_json(p);
    assert_non_null(json);
    assert_null(strstr(json, "\"kinematics\""));
    free(json);

    /* 40: the kinematic calibration, as libaxyb gives it for the same samples. */
    add_pairs(st, &tru, 1);
    assert_int_equal(policy_run(p, st, msg, sizeof msg), POLICY_SOLVED);
    print_message("%s\n", msg);
    policy_get_result(p, &r);
    assert_non_null(r.kin);
    assert_true(r.kin_ms > 0);
    m = samples_of(st, &cfg.model, ks, pairs);
    axyb_kin_options ko;
    axyb_kin_options_default(&ko);
    ko.sigma_rot = o.sigma_rot;
    ko.sigma_pos = o.sigma_pos;
    ko.tol = o.tol;
    ko.max_iterations = o.max_iterations;
    static axyb_kin_result kr;
    assert_int_equal(axyb_kinematics_solve(&cfg.model, ks, m, &ko, &kr, NULL, NULL, &e), AXYB_OK);
    axyb_result kres;
    axyb_kin_to_result(&kr, NULL, &kres);
    assert_true(diff(&kres.X, &r.good->X) < 1e-9 && diff(&kres.Y, &r.good->Y) < 1e-9);
    assert_int_equal(r.kin->count, kr.count);
    assert_int_equal(r.kin->identified, 30);
    for (int i = 0; i < kr.count; i++)
        assert_true(fabs(r.kin->param[i].estimate - kr.param[i].estimate) < 1e-9);
    /* Standard deviations of BASE/TOOL from the kinematic covariance (axyb_kin_to_result). */
    assert_true(r.good->std_tool_pos[0] > 0 && r.good->std_base_rot[2] > 0);
    json = policy_json(p);
    assert_non_null(json);
    assert_non_null(strstr(json, "\"kinematics\""));
    axyb_transform ftool, fbase;
    assert_int_equal(axyb_calibration_parse(json, strlen(json), &ftool, &fbase, &e), AXYB_OK);
    free(json);

    /* A later run that cannot solve (the pairs cleared, two left: not ready) keeps it. */
    store_clear(st);
    add_pairs(st, &tru, 2);
    assert_int_equal(policy_run(p, st, msg, sizeof msg), POLICY_NOT_READY);
    policy_get_result(p, &r);
    assert_non_null(r.kin);
    assert_true(diff(&kres.X, &r.good->X) < 1e-9);

    store_destroy(st);
    policy_destroy(p);
}

static void test_failed_kinematic_solve_falls_back(void **state)
{
    (void)state;
    /* A 16-joint arm: 16 x 4 + 12 = 76 parameters, 10 pairs give 60 residuals. */
    config cfg;
    config_errors errs;
    const char *t2 = "[solve]\nkinematics = true\nkinematics_min_pairs = 10\n";
    assert_int_equal(config_parse(t2, strlen(t2), &cfg, &errs), 0);
    axyb_robot_model *m16 = &cfg.model;
    memset(m16, 0, sizeof *m16);
    snprintf(m16->name, sizeof m16->name, "snake16");
    m16->convention = AXYB_DH_STANDARD;
    m16->joints = 16;
    for (int j = 0; j < 16; j++) {
        m16->link[j].type = AXYB_JOINT_REVOLUTE;
        m16->link[j].d = 20 + j;
        m16->link[j].a = 60 - 2 * j;
        m16->link[j].alpha = (j % 2 ? -1 : 1) * 90 * DEG;
    }
    policy *p = policy_create();
    char err[256];
    assert_int_equal(policy_configure(p, &cfg, err, sizeof err), 0);
    store *st = store_create("/nonexistent-policy-test", 1000);
    add_pairs(st, m16, 10);
    char msg[512];
    assert_int_equal(policy_run(p, st, msg, sizeof msg), POLICY_SOLVED);
    policy_result r;
    policy_get_result(p, &r);
    print_message("%s\n", r.diagnostics);
    assert_null(r.kin);
    assert_int_equal(r.kin_failed, 1);
    assert_int_equal(r.status, AXYB_OK);
    assert_non_null(strstr(r.diagnostics, "kinematic calibration failed"));
    assert_non_null(strstr(r.diagnostics, "too few samples"));
    /* The result is the BASE/TOOL solve of the same pairs: exact data, so the truth itself. */
    axyb_transform base, tool, tool_est;
    cell(&base, &tool);
    axyb_transform_inverse(&r.good->X, &tool_est);
    assert_true(diff(&tool_est, &tool) < 1e-6 && diff(&r.good->Y, &base) < 1e-6);
    char *json = policy_json(p);
    assert_non_null(json);
    assert_null(strstr(json, "\"kinematics\""));
    free(json);
    store_destroy(st);
    policy_destroy(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_threshold_and_result),
        cmocka_unit_test(test_failed_kinematic_solve_falls_back),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
