/* axyb-solve --kinematics driven as a user drives it: the real binary spawned on the example
 * files (tools/solve/examples/puma-kinematic*.csv, written by make-examples.py from a robot with
 * known errors), exit codes, messages, and the JSON's "kinematics" object checked against the
 * generator's truth (puma-kinematic-truth.json), not against the library's own output; only its
 * diagnostics are compared with the library's for the same file (the CLI passes them on). The
 * URDF path end to end on poses generated here from a perturbed copy of ur5e_like.urdf. */
#include <fcntl.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>
#include <jansson.h>

#include "test_spawn.h"
#include "test_urdf_perturb.h"

#include "axyb/formats.h"

extern char **environ;

#define EXAMPLES  AXYB_SOURCE_DIR "/tools/solve/examples/"
#define UR5E_URDF AXYB_SOURCE_DIR "/tests/models/ur5e_like.urdf"
#define DEG       (M_PI / 180.0)

typedef struct run_result {
    int status;
    char *out, *err;
} run_result;

static char dir[64];

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    assert_non_null(buf);
    assert_int_equal(fread(buf, 1, (size_t)n, f), (size_t)n);
    buf[n] = '\0';
    fclose(f);
    return buf;
}

/* Runs axyb-solve with the NULL-terminated arguments. */
static run_result run(const char *first, ...)
{
    const char *argv[16] = {AXYB_SOLVE_BIN, first};
    int argc = 2;
    va_list ap;
    va_start(ap, first);
    const char *a;
    while ((a = va_arg(ap, const char *)) != NULL && argc < 15)
        argv[argc++] = a;
    va_end(ap);
    argv[argc] = NULL;
    char out_path[128], err_path[128];
    snprintf(out_path, sizeof out_path, "%s/stdout", dir);
    snprintf(err_path, sizeof err_path, "%s/stderr", dir);
    pid_t pid =
        test_spawn_files(AXYB_SOLVE_BIN, (char *const *)argv, environ, NULL, out_path, err_path);
    assert_true(pid > 0);
    int ws;
    assert_int_equal(waitpid(pid, &ws, 0), pid);
    run_result r = {WIFEXITED(ws) ? WEXITSTATUS(ws) : -1, slurp(out_path), slurp(err_path)};
    if (r.status != 0)
        printf("exit %d, stderr: %s", r.status, r.err);
    return r;
}

static void run_free(run_result *r)
{
    free(r->out);
    free(r->err);
}

static json_t *param(json_t *k, int joint, const char *name)
{
    size_t i;
    json_t *p;
    json_array_foreach(json_object_get(k, "parameters"), i, p)
    {
        json_t *j = json_object_get(p, "joint");
        if (json_is_integer(j) == (joint > 0) && (joint == 0 || json_integer_value(j) == joint) &&
            strcmp(json_string_value(json_object_get(p, "name")), name) == 0)
            return p;
    }
    return NULL;
}

static double num(json_t *o, const char *key)
{
    json_t *v = json_object_get(o, key);
    assert_true(json_is_number(v));
    return json_number_value(v);
}

/* 6-D poses: 30 of 37 identified, the fixed ones with reasons, and every identified joint
 * parameter within 4 std of the generator's robot (d2 excepted: it also carries d3's error, d3
 * being redundant with it); beta2 = 0.05 deg found. */
static void test_poses(void **state)
{
    (void)state;
    run_result r = run("--model", "puma560", "--kinematics", EXAMPLES "puma-kinematic.csv", NULL);
    assert_int_equal(r.status, 0);
    json_error_t je;
    json_t *root = json_loads(r.out, 0, &je);
    assert_non_null(root);
    char *ts = slurp(EXAMPLES "puma-kinematic-truth.json");
    json_t *truth = json_loads(ts, 0, &je);
    free(ts);
    assert_non_null(truth);
    json_t *k = json_object_get(root, "kinematics");
    assert_non_null(k);
    assert_string_equal(json_string_value(json_object_get(k, "convention")), "standard");
    assert_int_equal((int)num(k, "count"), 37);
    assert_int_equal((int)num(k, "identified"), 30);
    assert_true(num(k, "observability") > 0 && num(k, "condition") >= 1);
    json_t *cv = json_object_get(k, "cross_validation");
    /* Held-out measurements carry noise level 1 (~0.1 mm): the error is that, not 1 mm. */
    assert_true(num(cv, "position") > 0.02 && num(cv, "position") < 0.3);
    assert_true(num(cv, "orientation_deg") < 0.05);
    assert_string_equal(json_string_value(json_object_get(param(k, 1, "theta"), "reason")),
                        "absorbed by BASE");
    assert_string_equal(json_string_value(json_object_get(param(k, 6, "alpha"), "reason")),
                        "absorbed by TOOL");
    assert_string_equal(json_string_value(json_object_get(param(k, 3, "d"), "status")), "fixed");
    static const char *const names[5] = {"theta", "d", "alpha", "a", "beta"};
    int checked = 0;
    for (int j = 1; j <= 5; ++j)
        for (int c = 0; c < 5; ++c) {
            json_t *p = param(k, j, names[c]);
            if (p == NULL ||
                strcmp(json_string_value(json_object_get(p, "status")), "identified") != 0 ||
                (j == 2 && c == 1))
                continue;
            const double t = json_number_value(json_array_get(
                json_array_get(json_object_get(truth, "joints"), (size_t)j - 1), (size_t)c));
            const double est = num(p, "estimate"), sd = num(p, "std");
            if (fabs(est - t) > 4 * sd)
                fail_msg("%s%d: %.9g, truth %.9g, std %.3g", names[c], j, est, t, sd);
            ++checked;
        }
    assert_int_equal(checked, 17);
    assert_true(fabs(num(param(k, 2, "beta"), "estimate") - 0.05 * DEG) < 0.005 * DEG);
    /* Beside it the calibration keys as without --kinematics. */
    assert_non_null(json_object_get(root, "tool_in_flange"));
    assert_non_null(json_object_get(root, "base_in_world"));
    assert_non_null(json_object_get(json_object_get(root, "std"), "tool_in_flange"));
    assert_true(num(json_object_get(root, "residuals"), "rms_position") < 0.2);
    json_decref(truth);
    json_decref(root);
    run_free(&r);
}

/* Positions only: TOOL a point, 27 of 34 identified, no orientation error. */
static void test_positions(void **state)
{
    (void)state;
    run_result r =
        run("--model", "puma560", "--kinematics", EXAMPLES "puma-kinematic-positions.csv", NULL);
    assert_int_equal(r.status, 0);
    json_error_t je;
    json_t *root = json_loads(r.out, 0, &je);
    assert_non_null(root);
    json_t *k = json_object_get(root, "kinematics");
    assert_string_equal(json_string_value(json_object_get(k, "data")), "positions");
    assert_int_equal((int)num(k, "count"), 34);
    assert_int_equal((int)num(k, "identified"), 27);
    assert_null(param(k, 0, "tool_rx"));
    assert_true(
        json_is_null(json_object_get(json_object_get(k, "cross_validation"), "orientation_deg")));
    assert_true(fabs(num(param(k, 2, "beta"), "estimate") - 0.05 * DEG) < 0.01 * DEG);
    json_decref(root);
    run_free(&r);
}

/* Usage and input errors. */
static void test_errors(void **state)
{
    (void)state;
    run_result r = run("--kinematics", EXAMPLES "puma-kinematic.csv", NULL);
    assert_int_equal(r.status, 64);
    assert_non_null(strstr(r.err, "--kinematics needs --model"));
    run_free(&r);
    /* Position-only rows are for --kinematics only. */
    r = run("--model", "puma560", EXAMPLES "puma-kinematic-positions.csv", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "missing column 'a_qw'"));
    run_free(&r);
    r = run("--model", "puma560", "--kinematics", EXAMPLES "puma-exact.csv", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "needs joint columns"));
    run_free(&r);
    /* Too few rows: the first 6 of the example. */
    char *text = slurp(EXAMPLES "puma-kinematic.csv");
    char path[128];
    snprintf(path, sizeof path, "%s/few.csv", dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    int rows = 0;
    for (char *line = strtok(text, "\n"); line != NULL && rows < 7; line = strtok(NULL, "\n")) {
        fprintf(f, "%s\n", line);
        rows += line[0] != '#';
    }
    fclose(f);
    free(text);
    r = run("--model", "puma560", "--kinematics", path, NULL);
    assert_int_equal(r.status, 3);
    assert_non_null(strstr(r.err, "too few samples: 6 give 36 residuals for 37 parameters"));
    assert_non_null(strstr(r.out, "\"degenerate\""));
    run_free(&r);
    unlink(path);
}

/* The pose parser's position-only rows (AXYB_POSES_POSITIONS) and the joint values it keeps. */
static void test_parse_positions(void **state)
{
    (void)state;
    axyb_robot_model m;
    axyb_error e;
    assert_int_equal(axyb_model_builtin("puma560", &m, &e), AXYB_OK);
    const char *text = "# positions\n"
                       "a_tx,a_ty,a_tz,q1,q2,q3,q4,q5,q6\n"
                       "1.5,-2,3,0.1,0.2,0.3,0.4,0.5,0.6\n"
                       "4,5,6.25,-0.1,-0.2,-0.3,-0.4,-0.5,-0.6\n";
    axyb_pose_set set;
    assert_int_equal(axyb_poses_parse(text, strlen(text), &m, 1e-6, &set, &e), AXYB_EPARSE);
    assert_int_equal(e.line, 2);
    assert_non_null(strstr(e.message, "missing column 'a_qw'"));
    assert_int_equal(
        axyb_poses_parse_flags(text, strlen(text), &m, 1e-6, AXYB_POSES_POSITIONS, &set, &e),
        AXYB_OK);
    assert_int_equal(set.count, 2);
    assert_int_equal(set.positions_only, 1);
    assert_int_equal(set.joints, 6);
    assert_non_null(set.q);
    static const double q[6] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
    for (int j = 0; j < 6; ++j) {
        assert_true(set.q[j] == q[j]);
        assert_true(set.q[AXYB_MAX_JOINTS + j] == -q[j]);
    }
    assert_true(set.pairs[1].A.t[0] == 4 && set.pairs[1].A.t[2] == 6.25);
    assert_true(set.pairs[0].A.R[0] == 1 && set.pairs[0].A.R[4] == 1 && set.pairs[0].A.R[1] == 0);
    assert_int_equal(set.lines[1], 4);
    axyb_pose_set_free(&set);
    /* A partial quaternion is an error, not a position-only file. */
    const char *partial = "a_tx,a_ty,a_tz,a_qw,q1,q2,q3,q4,q5,q6\n1,2,3,1,0,0,0,0,0,0\n";
    assert_int_equal(
        axyb_poses_parse_flags(partial, strlen(partial), &m, 1e-6, AXYB_POSES_POSITIONS, &set, &e),
        AXYB_EPARSE);
    assert_non_null(strstr(e.message, "missing column 'a_qx'"));
    /* b_ columns give no joint values: positions need q columns. */
    const char *bcols = "a_tx,a_ty,a_tz,b_tx,b_ty,b_tz,b_qw,b_qx,b_qy,b_qz\n1,2,3,0,0,0,1,0,0,0\n";
    assert_int_equal(
        axyb_poses_parse_flags(bcols, strlen(bcols), &m, 1e-6, AXYB_POSES_POSITIONS, &set, &e),
        AXYB_EPARSE);
    assert_non_null(strstr(e.message, "missing column 'a_qw'"));
}

/* --write-model OUT.ini: the file is an INI model that reads back, and it carries the
 * calibration: every identified joint parameter of the model read back is the JSON's estimate and
 * lies within 4 std of the generator's robot (d2 excepted, as above). Usage errors first. */
static void test_write_model(void **state)
{
    (void)state;
    char out[128];
    snprintf(out, sizeof out, "%s/calibrated.ini", dir);
    run_result r = run("--write-model", out, EXAMPLES "puma-kinematic.csv", NULL);
    assert_int_equal(r.status, 64); /* needs --kinematics */
    run_free(&r);
    r = run("--model", "puma560", "--kinematics", "--write-model", "model.txt",
            EXAMPLES "puma-kinematic.csv", NULL);
    assert_int_equal(r.status, 64);
    assert_non_null(strstr(r.err, ".ini or .urdf"));
    run_free(&r);
    r = run("--model", "puma560", "--kinematics", "--write-model", out,
            EXAMPLES "puma-kinematic.csv", NULL);
    assert_int_equal(r.status, 0);
    json_error_t je;
    json_t *root = json_loads(r.out, 0, &je);
    assert_non_null(root);
    json_t *k = json_object_get(root, "kinematics");
    char *ts = slurp(EXAMPLES "puma-kinematic-truth.json");
    json_t *truth = json_loads(ts, 0, &je);
    free(ts);
    assert_non_null(truth);
    char *text = slurp(out);
    axyb_robot_model m;
    axyb_error e;
    if (axyb_model_parse(text, strlen(text), &m, &e) != AXYB_OK)
        fail_msg("%s:%d: %s", out, e.line, e.message);
    free(text);
    assert_int_equal(m.joints, 6);
    static const char *const names[5] = {"theta", "d", "alpha", "a", "beta"};
    int checked = 0;
    for (int j = 1; j <= 5; ++j)
        for (int c = 0; c < 5; ++c) {
            json_t *p = param(k, j, names[c]);
            if (p == NULL ||
                strcmp(json_string_value(json_object_get(p, "status")), "identified") != 0 ||
                (j == 2 && c == 1))
                continue;
            const axyb_dh_link *l = &m.link[j - 1];
            const double v[5] = {l->theta, l->d, l->alpha, l->a, l->beta};
            const double t = json_number_value(json_array_get(
                json_array_get(json_object_get(truth, "joints"), (size_t)j - 1), (size_t)c));
            const double est = num(p, "estimate"), sd = num(p, "std");
            if (fabs(v[c] - est) > 1e-9 * fmax(1.0, fabs(est)) || fabs(v[c] - t) > 4 * sd)
                fail_msg("%s%d in %s: %.12g, estimate %.12g, truth %.9g, std %.3g", names[c], j,
                         out, v[c], est, t, sd);
            ++checked;
        }
    assert_int_equal(checked, 17);
    unlink(out);
    json_decref(truth);
    json_decref(root);
    run_free(&r);
}

/* The JSON's observability and condition are the library's for the same file: the file parsed
 * and calibrated here with axyb-solve's defaults (the JSON prints 17 digits). */
static void test_diagnostics_match_library(void **state)
{
    (void)state;
    run_result r = run("--model", "puma560", "--kinematics", EXAMPLES "puma-kinematic.csv", NULL);
    assert_int_equal(r.status, 0);
    json_error_t je;
    json_t *root = json_loads(r.out, 0, &je);
    assert_non_null(root);
    json_t *k = json_object_get(root, "kinematics");
    assert_non_null(k);

    axyb_robot_model m;
    axyb_error e;
    assert_int_equal(axyb_model_builtin("puma560", &m, &e), AXYB_OK);
    axyb_options so;
    axyb_options_default(&so);
    char *text = slurp(EXAMPLES "puma-kinematic.csv");
    axyb_pose_set set;
    assert_int_equal(
        axyb_poses_parse_flags(text, strlen(text), &m, so.tol, AXYB_POSES_POSITIONS, &set, &e),
        AXYB_OK);
    free(text);
    axyb_kin_sample *s = calloc(set.count, sizeof *s);
    assert_non_null(s);
    for (size_t i = 0; i < set.count; ++i) {
        memcpy(s[i].q, &set.q[i * AXYB_MAX_JOINTS], sizeof s[i].q);
        s[i].A = set.pairs[i].A;
        s[i].sigma_rot = set.pairs[i].sigma_rot;
        s[i].sigma_pos = set.pairs[i].sigma_pos;
    }
    axyb_kin_options ko;
    axyb_kin_options_default(&ko);
    ko.tol = so.tol;
    ko.robust = so.robust;
    ko.max_iterations = so.max_iterations;
    axyb_kin_result *kr = malloc(sizeof *kr);
    assert_non_null(kr);
    assert_int_equal(axyb_kinematics_solve(&m, s, set.count, &ko, kr, NULL, NULL, &e), AXYB_OK);
    const double obs = num(k, "observability"), cond = num(k, "condition");
    printf("observability %.17g (library %.17g), condition %.17g (library %.17g)\n", obs,
           kr->observability, cond, kr->condition);
    assert_true(fabs(obs - kr->observability) <= 1e-15 * kr->observability);
    assert_true(fabs(cond - kr->condition) <= 1e-15 * kr->condition);
    assert_true(fabs(num(json_object_get(k, "cross_validation"), "position") - kr->cv_position) <=
                1e-15 * kr->cv_position);
    free(kr);
    free(s);
    axyb_pose_set_free(&set);
    json_decref(root);
    run_free(&r);
}

/* xorshift64*, and normal deviates from it (Box-Muller): the same data on every platform. */
static double uniform01(uint64_t *x)
{
    *x ^= *x >> 12;
    *x ^= *x << 25;
    *x ^= *x >> 27;
    return (double)((*x * 2685821657736338717ull) >> 11) / 9007199254740992.0;
}

static double normal(uint64_t *x)
{
    const double u = uniform01(x), v = uniform01(x);
    return sqrt(-2.0 * log(u > 0 ? u : 1e-300)) * cos(2.0 * M_PI * v);
}

static void tool_pose(const axyb_robot_model *m, const axyb_transform *base,
                      const axyb_transform *tool, const double *q, axyb_transform *out)
{
    axyb_transform B, t;
    axyb_error e;
    assert_int_equal(axyb_fk(m, q, (size_t)m->joints, &B, &e), AXYB_OK);
    axyb_transform_compose(base, &B, &t);
    axyb_transform_compose(&t, tool, out);
}

static void pose_errors(const axyb_transform *a, const axyb_transform *b, double *pos, double *rot)
{
    double d = 0;
    for (int k = 0; k < 3; ++k)
        d += (a->t[k] - b->t[k]) * (a->t[k] - b->t[k]);
    *pos = sqrt(d);
    *rot = axyb_rotation_angle_between(a->R, b->R);
}

static void random_q(uint64_t *x, double q[6])
{
    for (int j = 0; j < 6; ++j)
        q[j] = (2.0 * uniform01(x) - 1.0) * (j == 2 ? 2.8 : M_PI);
}

/* The URDF path end to end: poses of a robot whose joint origins are off ur5e_like.urdf's by up
 * to 0.3 mm / 0.05 deg (a perturbed copy of the file, test_urdf_perturb.h), 0.01 mm noise;
 * axyb-solve --model ur5e_like.urdf --base-link --tip-link --kinematics --write-model out.urdf.
 * out.urdf loads as a model (and keeps the source's other elements), and with the JSON's
 * BASE/TOOL predicts the true tool at 30 unseen configurations far better than the nominal URDF
 * with axyb-solve's BASE/TOOL-only calibration. */
static void test_urdf_write_model(void **state)
{
    (void)state;
    char *src = slurp(UR5E_URDF);
    char *pert = urdf_perturb(src, ur5e_like_shifts, UR5E_LIKE_SHIFTS);
    assert_non_null(pert);
    axyb_model_options mo;
    axyb_model_options_default(&mo);
    mo.base_link = "base_link";
    mo.tip_link = "tool0";
    axyb_robot_model nom, tru;
    axyb_error e;
    assert_int_equal(axyb_model_load(UR5E_URDF, src, strlen(src), &mo, &nom, &e), AXYB_OK);
    assert_int_equal(axyb_model_load("true.urdf", pert, strlen(pert), &mo, &tru, &e), AXYB_OK);
    free(pert);
    assert_int_equal(nom.joints, 6);

    /* The cell: BASE far from the tracker and turned, a 100 mm tool. */
    axyb_transform base, tool;
    const double wb[3] = {0.3, -0.2, 1.1}, wt[3] = {0.1, 0.2, -0.4};
    axyb_transform_identity(&base);
    axyb_transform_identity(&tool);
    axyb_rotation_exp(wb, base.R);
    axyb_rotation_exp(wt, tool.R);
    base.t[0] = 1200;
    base.t[1] = -300;
    base.t[2] = 400;
    tool.t[0] = 10;
    tool.t[1] = -5;
    tool.t[2] = 100;

    char csv[128], out[128];
    snprintf(csv, sizeof csv, "%s/ur5e.csv", dir);
    snprintf(out, sizeof out, "%s/out.urdf", dir);
    FILE *f = fopen(csv, "w");
    assert_non_null(f);
    fputs("a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz,q1,q2,q3,q4,q5,q6\n", f);
    uint64_t rng = 0x9e3779b97f4a7c15ull;
    const double sp = 0.01, sr = 0.001 * DEG;
    for (int i = 0; i < 60; ++i) {
        double q[6];
        random_q(&rng, q);
        axyb_transform A;
        tool_pose(&tru, &base, &tool, q, &A);
        double w[3], E[9], R[9];
        for (int k = 0; k < 3; ++k) {
            w[k] = sr * normal(&rng);
            A.t[k] += sp * normal(&rng);
        }
        axyb_rotation_exp(w, E);
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                R[3 * a + b] =
                    E[3 * a] * A.R[b] + E[3 * a + 1] * A.R[3 + b] + E[3 * a + 2] * A.R[6 + b];
        axyb_quat qa;
        axyb_quat_from_matrix(R, &qa);
        fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", A.t[0], A.t[1], A.t[2], qa.w, qa.x,
                qa.y, qa.z);
        for (int j = 0; j < 6; ++j)
            fprintf(f, ",%.17g", q[j]);
        fputc('\n', f);
    }
    fclose(f);

    run_result r = run("--model", UR5E_URDF, "--base-link", "base_link", "--tip-link", "tool0",
                       "--kinematics", "--write-model", out, csv, NULL);
    assert_int_equal(r.status, 0);
    json_error_t je;
    json_t *root = json_loads(r.out, 0, &je);
    assert_non_null(root);
    json_t *k = json_object_get(root, "kinematics");
    assert_string_equal(json_string_value(json_object_get(k, "convention")), "urdf");
    assert_int_equal((int)num(k, "count"), 54);
    const int identified = (int)num(k, "identified");
    json_decref(root);
    axyb_transform ktool, kbase, btool, bbase;
    assert_int_equal(axyb_calibration_parse(r.out, strlen(r.out), &ktool, &kbase, &e), AXYB_OK);
    run_free(&r);
    r = run("--model", UR5E_URDF, "--base-link", "base_link", "--tip-link", "tool0", csv, NULL);
    assert_int_equal(r.status, 0);
    assert_int_equal(axyb_calibration_parse(r.out, strlen(r.out), &btool, &bbase, &e), AXYB_OK);
    run_free(&r);

    char *text = slurp(out);
    /* The rest of the document is the source's (meshes, the other leaves, transmissions). */
    assert_non_null(strstr(text, "package://ur_description/meshes/ur5e/visual/base.dae"));
    assert_non_null(strstr(text, "<transmission name=\"shoulder_pan_trans\">"));
    axyb_robot_model cal;
    if (axyb_model_load(out, text, strlen(text), &mo, &cal, &e) != AXYB_OK)
        fail_msg("%s:%d: %s", out, e.line, e.message);
    free(text);
    assert_int_equal(cal.convention, AXYB_CHAIN_URDF);
    assert_int_equal(cal.joints, 6);

    double cal_pos = 0, cal_rot = 0, nom_pos = 0;
    for (int i = 0; i < 30; ++i) {
        double q[6];
        random_q(&rng, q);
        axyb_transform T, Pc, Pn;
        tool_pose(&tru, &base, &tool, q, &T);
        tool_pose(&cal, &kbase, &ktool, q, &Pc);
        tool_pose(&nom, &bbase, &btool, q, &Pn);
        double ep, er, np, nr;
        pose_errors(&Pc, &T, &ep, &er);
        pose_errors(&Pn, &T, &np, &nr);
        cal_pos = fmax(cal_pos, ep);
        cal_rot = fmax(cal_rot, er);
        nom_pos = fmax(nom_pos, np);
    }
    printf("URDF: %d of 54 identified; at 30 unseen configurations out.urdf + its BASE/TOOL max "
           "%.4f mm %.5f deg, ur5e_like.urdf + BASE/TOOL only max %.4f mm\n",
           identified, cal_pos, cal_rot / DEG, nom_pos);
    assert_true(nom_pos > 0.3); /* the robot is really off its model */
    assert_true(cal_pos < 0.05 && cal_rot < 0.005 * DEG);
    assert_true(cal_pos < nom_pos / 20);
    unlink(out);
    unlink(csv);
    free(src);
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/axyb-test-kincli-XXXXXX");
    return mkdtemp(dir) == NULL ? -1 : 0;
}

static int teardown(void **state)
{
    (void)state;
    char p[128];
    snprintf(p, sizeof p, "%s/stdout", dir);
    unlink(p);
    snprintf(p, sizeof p, "%s/stderr", dir);
    unlink(p);
    rmdir(dir);
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_poses),
        cmocka_unit_test(test_positions),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_parse_positions),
        cmocka_unit_test(test_write_model),
        cmocka_unit_test(test_diagnostics_match_library),
        cmocka_unit_test(test_urdf_write_model),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
