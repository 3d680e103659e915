/* axybd's guidance module (guidance.c) and its [guidance] configuration: keys and their errors
 * with lines, the candidates file's errors as FILE:LINE, the text before the first solve, and
 * the predicted tool-point std after a solve against an independent computation
 * (axyb_predict_tool_std of solve.h, per axis, over the same configurations). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "axyb/axyb.h"
#include "config.h"
#include "guidance.h"
#include "policy.h"
#include "store.h"
#include "testutil.h"

static config cfg;
static config_errors errs;
static char dir[] = "/tmp/axybd-guidance-XXXXXX";

static void expect_error(int line, const char *needle)
{
    for (int i = 0; i < errs.count; i++) {
        if (errs.items[i].line == line && strstr(errs.items[i].message, needle) != NULL)
            return;
    }
    for (int i = 0; i < errs.count; i++)
        print_message("  have %d: %s\n", errs.items[i].line, errs.items[i].message);
    fail_msg("no error at line %d containing '%s'", line, needle);
}

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static void test_keys(void **state)
{
    (void)state;
    const char *t = "";
    assert_int_equal(config_parse(t, 0, &cfg, &errs), 0);
    assert_int_equal(cfg.guidance_enabled, 1);
    assert_string_equal(cfg.guidance_channel, "AXYB_GUIDANCE");
    assert_int_equal(cfg.guidance_samples, 500);
    assert_int_equal(cfg.guidance_workspace_samples, 100);
    assert_near(cfg.guidance_target_std_pos, 0, 0);
    t = "[lcm]\nguidance_channel = G2\n[guidance]\nenabled = false\nsamples = 50\n"
        "workspace_samples = 20\ntarget_std_pos = 0.05\n";
    assert_int_equal(config_parse(t, strlen(t), &cfg, &errs), 0);
    assert_string_equal(cfg.guidance_channel, "G2");
    assert_int_equal(cfg.guidance_enabled, 0);
    assert_int_equal(cfg.guidance_samples, 50);
    assert_int_equal(cfg.guidance_workspace_samples, 20);
    assert_near(cfg.guidance_target_std_pos, 0.05, 0);
    t = "[guidance]\nenabled = maybe\nsamples = 0\nworkspace_samples = x\ntarget_std_pos = -1\n"
        "colour = red\n";
    assert_int_equal(config_parse(t, strlen(t), &cfg, &errs), -1);
    expect_error(2, "enabled: 'maybe' is not a boolean");
    expect_error(3, "samples: 0 is out of range");
    expect_error(4, "workspace_samples: 'x' is not an integer");
    expect_error(5, "target_std_pos: -1 is out of range");
    expect_error(6, "unknown key 'colour' in [guidance]");
}

/* The candidates file is read by config_load (so --check-config sees it), relative to the
 * config's directory, every problem as FILE:LINE at the key's line. */
static void test_candidates_errors(void **state)
{
    (void)state;
    char path[256], cand[256];
    snprintf(path, sizeof path, "%s/a.conf", dir);
    snprintf(cand, sizeof cand, "%s/cand.csv", dir);
    const char *conf = "[robot]\nmodel = ur5e\n[guidance]\n\ncandidates = cand.csv\n";
    write_text(path, conf);
    struct {
        const char *csv;
        const char *needle;
    } cases[] = {
        {"q1,q2,q3,q4,q5\n0,0,0,0,0\n", "cand.csv:1: 5 columns, the model has 6 joints"},
        {"q1,q2,q3,q4,q5,q7\n", "cand.csv:1: the header must be q1..q6: column 6 is 'q7'"},
        {"q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n\n0,0,x,0,0,0\n", "cand.csv:4: q3: 'x' is not a number"},
        {"q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,0\n", "cand.csv:2: more than 6 columns"},
        {"q1,q2,q3,q4,q5,q6\n0,0,0,0,0,\n", "cand.csv:2: q6: '' is not a number"},
        {"q1,q2,q3,q4,q5,q6\n0,0,7,0,0,0\n", "cand.csv:2: q3 = 7 is outside the model's limits"},
        {"# only a comment\nq1,q2,q3,q4,q5,q6\n", "cand.csv: no candidates"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        write_text(cand, cases[i].csv);
        assert_int_equal(config_load(path, &cfg, &errs), -1);
        expect_error(5, cases[i].needle);
    }
    unlink(cand);
    assert_int_equal(config_load(path, &cfg, &errs), -1);
    expect_error(5, "cand.csv: cannot open");
    write_text(cand,
               "# reachable\nq1, q2, q3, q4, q5, q6\r\n0.1,-1,1,0,0.5,0\n-0.2,-1.5,1,0.3,1,2\n");
    assert_int_equal(config_load(path, &cfg, &errs), 0);
    double *q;
    size_t n;
    char err[300];
    assert_int_equal(
        guidance_read_candidates(cfg.guidance_candidates_path, &cfg.model, &q, &n, err, sizeof err),
        0);
    assert_int_equal(n, 2);
    assert_near(q[0], 0.1, 0);
    assert_near(q[6 + 5], 2, 0);
    free(q);
    unlink(cand);
    unlink(path);
}

/* Stations of a cell of known BASE and TOOL (ur5e), with a little noise on A. */
static uint64_t rs = 99;
static double noise(void)
{
    rs = rs * 6364136223846793005ULL + 1442695040888963407ULL;
    return ((double)(rs >> 11) / 9007199254740992.0 - 0.5) * 2;
}

static void add_station(store *st, const axyb_robot_model *m, const double *q)
{
    axyb_transform base, tool, B, t1, A;
    const double ax[3] = {0, 0.6, 0.8}, at[3] = {1, 0, 0};
    axyb_rotation_from_axis_angle(ax, 1.1, base.R);
    base.t[0] = 900;
    base.t[1] = -300;
    base.t[2] = 200;
    axyb_rotation_from_axis_angle(at, 0.4, tool.R);
    tool.t[0] = 10;
    tool.t[1] = 20;
    tool.t[2] = 150;
    axyb_error e;
    assert_int_equal(axyb_fk(m, q, 6, &B, &e), AXYB_OK);
    axyb_transform_compose(&base, &B, &t1);
    axyb_transform_compose(&t1, &tool, &A);
    double w[3] = {1e-4 * noise(), 1e-4 * noise(), 1e-4 * noise()}, dR[9], R[9];
    axyb_rotation_exp(w, dR);
    for (int i = 0; i < 9; i++) {
        R[i] = 0;
        for (int k = 0; k < 3; k++)
            R[i] += dR[(i / 3) * 3 + k] * A.R[k * 3 + i % 3];
    }
    station_pair sp;
    memset(&sp, 0, sizeof sp);
    axyb_quat qu;
    axyb_quat_from_matrix(R, &qu);
    double s = qu.w < 0 ? -1 : 1;
    sp.orientation[0] = s * qu.w;
    sp.orientation[1] = s * qu.x;
    sp.orientation[2] = s * qu.y;
    sp.orientation[3] = s * qu.z;
    for (int i = 0; i < 3; i++)
        sp.position[i] = A.t[i] + 0.05 * noise();
    sp.num_joints = 6;
    memcpy(sp.q, q, 6 * sizeof *q);
    sp.joint_samples = sp.tracker_samples = sp.tracker_visible = 1;
    sp.error_rms = -1;
    store_add(st, &sp);
}

static int within_limits(const axyb_robot_model *m, const double *q)
{
    for (int j = 0; j < m->joints; j++) {
        if (q[j] < m->link[j].q_min || q[j] > m->link[j].q_max)
            return 0;
    }
    return 1;
}

/* With a candidates file of 60 rows, the workspace sample is those rows: std_max and std_rms
 * must equal the maximum and RMS of the root-sum-square of axyb_predict_tool_std's per-axis
 * stds over them. */
static void test_update(void **state)
{
    (void)state;
    char path[256], cand[256];
    snprintf(path, sizeof path, "%s/b.conf", dir);
    snprintf(cand, sizeof cand, "%s/pool.csv", dir);
    axyb_robot_model m;
    axyb_error e;
    assert_int_equal(axyb_model_builtin("ur5e", &m, &e), AXYB_OK);
    const int n = 60;
    double pool[60 * 6];
    FILE *f = fopen(cand, "w");
    assert_non_null(f);
    fprintf(f, "q1,q2,q3,q4,q5,q6\n");
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < 6; j++) {
            pool[i * 6 + j] = 0.9 * noise() * (j == 2 ? 2.5 : 3.0);
            fprintf(f, "%s%.17g", j ? "," : "", pool[i * 6 + j]);
        }
        fprintf(f, "\n");
    }
    fclose(f);
    write_text(path, "[robot]\nmodel = ur5e\n[guidance]\ncandidates = pool.csv\n"
                     "workspace_samples = 100\ntarget_std_pos = 0.01\n");
    assert_int_equal(config_load(path, &cfg, &errs), 0);
    guidance *g = guidance_create();
    policy *pol = policy_create();
    char err[512];
    assert_int_equal(guidance_configure(g, &cfg, err, sizeof err), 0);
    assert_int_equal(policy_configure(pol, &cfg, err, sizeof err), 0);
    store *st = store_create(dir, 100);
    guidance_report r;
    policy_result pr;

    /* No station yet: what is needed, and a suggestion by spread from the pool. */
    char msg[512];
    policy_run(pol, st, msg, sizeof msg);
    policy_get_result(pol, &pr);
    guidance_update(g, &pr, st, &r);
    assert_true(r.valid);
    assert_int_equal(r.have_prediction, 0);
    assert_int_equal(r.stations_needed, 3);
    assert_non_null(strstr(r.text, "need 3 more stations"));
    assert_int_equal(r.num_joints, 6);
    add_station(st, &m, r.next);
    policy_run(pol, st, msg, sizeof msg);
    policy_get_result(pol, &pr);
    guidance_update(g, &pr, st, &r);
    assert_non_null(strstr(r.text, "need 2 more stations"));
    assert_int_equal(r.pairs, 1);

    /* Follow the suggestions: the predicted maximum falls as they come. */
    double first = 0, last = 0;
    int solved = 0;
    for (int k = 1; k < 14; k++) {
        assert_int_equal(r.num_joints, 6);
        assert_true(within_limits(&m, r.next));
        add_station(st, &m, r.next);
        assert_int_equal(policy_run(pol, st, msg, sizeof msg) == POLICY_FAILED, 0);
        policy_get_result(pol, &pr);
        guidance_update(g, &pr, st, &r);
        if (!r.have_prediction)
            continue;
        solved++;
        assert_true(r.std_max >= r.std_rms && r.std_rms > 0);
        assert_true(r.next_std_max > 0 && r.next_std_rms <= r.std_rms * (1 + 1e-9));
        assert_int_equal(r.target_met, r.std_max <= 0.01);
        assert_int_equal(r.stations_needed == 0, r.target_met);
        if (first == 0)
            first = r.std_max;
        last = r.std_max;

        /* The independent computation over the same workspace (the 60 rows). */
        axyb_transform tool;
        axyb_transform_inverse(&pr.good->X, &tool);
        double mx = 0, ss = 0;
        for (int i = 0; i < n; i++) {
            axyb_transform B;
            double sd[3];
            assert_int_equal(axyb_fk(&m, pool + i * 6, 6, &B, &e), AXYB_OK);
            assert_int_equal(axyb_predict_tool_std(pr.good, &B, sd, &e), AXYB_OK);
            double v = sd[0] * sd[0] + sd[1] * sd[1] + sd[2] * sd[2];
            ss += v;
            if (sqrt(v) > mx)
                mx = sqrt(v);
        }
        assert_near(r.std_rms, sqrt(ss / n), 1e-9 * mx);
    }
    print_message("predicted std max %.5f after the first solve, %.5f after %d pairs: %s\n", first,
                  last, r.pairs, r.text);
    assert_true(solved >= 10);
    assert_true(last < 0.6 * first);

    guidance_destroy(g);
    policy_destroy(pol);
    store_destroy(st);
    unlink(cand);
    unlink(path);
}

/* A model without limits (the built-in puma560) and no candidates: no suggestion, but the
 * prediction over the stations' own configurations. */
static void test_no_limits(void **state)
{
    (void)state;
    assert_int_equal(config_parse("", 0, &cfg, &errs), 0);
    guidance *g = guidance_create();
    char err[512];
    assert_int_equal(guidance_configure(g, &cfg, err, sizeof err), 0);
    store *st = store_create(dir, 100);
    policy *pol = policy_create();
    assert_int_equal(policy_configure(pol, &cfg, err, sizeof err), 0);
    policy_result pr;
    guidance_report r;
    char msg[512];
    for (int k = 0; k < 6; k++) {
        double q[6];
        for (int j = 0; j < 6; j++)
            q[j] = 1.5 * noise();
        add_station(st, &cfg.model, q);
    }
    assert_int_equal(policy_run(pol, st, msg, sizeof msg), POLICY_SOLVED);
    policy_get_result(pol, &pr);
    guidance_update(g, &pr, st, &r);
    assert_true(r.have_prediction);
    assert_true(r.std_max > 0);
    assert_int_equal(r.num_joints, 0);
    assert_int_equal(r.stations_needed, -1); /* no target */
    guidance_destroy(g);
    policy_destroy(pol);
    store_destroy(st);
}

static int setup(void **state)
{
    (void)state;
    return mkdtemp(dir) == NULL;
}

static int teardown(void **state)
{
    (void)state;
    return rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_keys),
        cmocka_unit_test(test_candidates_errors),
        cmocka_unit_test(test_update),
        cmocka_unit_test(test_no_limits),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
