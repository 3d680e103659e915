/* axyb-solve driven as a user drives it: the real binary, spawned (tests/test_spawn.h) on temporary
 * files, exit codes, FILE:LINE messages on stderr, and the JSON on stdout checked against the
 * example cell's truth (PUMA 560 of Table I, BASE/TOOL of eq. 41).
 *
 * argv[1] selects a group: "linear" (default: usage, errors, the linear methods) or "refined"
 * (auto/ml with covariance, issue 3), registered as two CTest tests. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>
#include <jansson.h>

#include "test_spawn.h"

#include "axyb/axyb.h"
#include "axyb/formats.h"

extern char **environ;

#define EXAMPLES AXYB_SOURCE_DIR "/tools/solve/examples/"

typedef struct run_result {
    int status; /* exit code, or -1 if killed */
    char *out;
    char *err;
} run_result;

typedef struct cli_fixture {
    char dir[64];
    axyb_transform tool, base; /* truth: TOOL = tool_in_flange, BASE = base_in_world */
} cli_fixture;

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

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, strlen(text), f), strlen(text));
    assert_int_equal(fclose(f), 0);
}

/* Runs axyb-solve with the given arguments (NULL-terminated), stdin from stdin_path or
 * /dev/null. */
static run_result run_solve(const cli_fixture *fx, const char *stdin_path, ...)
{
    const char *argv[16] = {AXYB_SOLVE_BIN};
    int argc = 1;
    va_list ap;
    va_start(ap, stdin_path);
    const char *a;
    while ((a = va_arg(ap, const char *)) != NULL && argc < 15)
        argv[argc++] = a;
    va_end(ap);
    argv[argc] = NULL;

    char out_path[128], err_path[128];
    snprintf(out_path, sizeof out_path, "%s/stdout", fx->dir);
    snprintf(err_path, sizeof err_path, "%s/stderr", fx->dir);
    pid_t pid = test_spawn_files(AXYB_SOLVE_BIN, (char *const *)argv, environ, stdin_path, out_path,
                                 err_path);
    assert_true(pid > 0);
    int ws;
    assert_int_equal(waitpid(pid, &ws, 0), pid);
    run_result r = {WIFEXITED(ws) ? WEXITSTATUS(ws) : -1, slurp(out_path), slurp(err_path)};
    return r;
}

static void run_free(run_result *r)
{
    free(r->out);
    free(r->err);
}

static void expect_status(const run_result *r, int status)
{
    if (r->status != status)
        print_error("exit %d, wanted %d\nstdout:\n%.2000s\nstderr:\n%s\n", r->status, status,
                    r->out, r->err);
    assert_int_equal(r->status, status);
}

static int setup(void **state)
{
    cli_fixture *fx = calloc(1, sizeof *fx);
    if (fx == NULL)
        return -1;
    snprintf(fx->dir, sizeof fx->dir, "/tmp/axyb-test-cli-XXXXXX");
    if (mkdtemp(fx->dir) == NULL)
        return -1;
    char *truth = slurp(EXAMPLES "puma-truth.json");
    axyb_error err;
    int ok = axyb_calibration_parse(truth, strlen(truth), &fx->tool, &fx->base, &err) == AXYB_OK;
    free(truth);
    *state = fx;
    return ok ? 0 : -1;
}

static int teardown(void **state)
{
    cli_fixture *fx = *state;
    static const char *const names[] = {"stdout", "stderr", "in.csv", "in.json", "model.ini"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i) {
        char p[128];
        snprintf(p, sizeof p, "%s/%s", fx->dir, names[i]);
        unlink(p);
    }
    rmdir(fx->dir);
    free(fx);
    return 0;
}

static const char *tmp_path(const cli_fixture *fx, const char *name)
{
    static char buf[4][128];
    static int k;
    char *p = buf[k++ % 4];
    snprintf(p, 128, "%s/%s", fx->dir, name);
    return p;
}

/* ---- JSON helpers ------------------------------------------------------------------------ */

static const json_t *get(const json_t *root, const char *path)
{
    char buf[128];
    snprintf(buf, sizeof buf, "%s", path);
    const json_t *cur = root;
    for (char *tok = strtok(buf, "."); tok != NULL && cur != NULL; tok = strtok(NULL, "."))
        cur =
            json_is_array(cur) ? json_array_get(cur, (size_t)atoi(tok)) : json_object_get(cur, tok);
    if (cur == NULL)
        print_error("missing key %s\n", path);
    assert_non_null(cur);
    return cur;
}

static void get_matrix(const json_t *root, const char *path, axyb_transform *out)
{
    const json_t *m = get(root, path);
    assert_int_equal(json_array_size(m), 4);
    double v[16];
    for (size_t r = 0; r < 4; ++r) {
        const json_t *row = json_array_get(m, r);
        assert_int_equal(json_array_size(row), 4);
        for (size_t c = 0; c < 4; ++c) {
            assert_true(json_is_number(json_array_get(row, c)));
            v[4 * r + c] = json_number_value(json_array_get(row, c));
        }
    }
    axyb_error err;
    assert_int_equal(axyb_transform_from_matrix4(v, 1e-9, out, &err), AXYB_OK);
}

/* Largest rotation entry difference and largest translation difference. */
static void transform_diff(const axyb_transform *a, const axyb_transform *b, double *drot,
                           double *dpos)
{
    *drot = 0;
    *dpos = 0;
    for (int i = 0; i < 9; ++i)
        *drot = fmax(*drot, fabs(a->R[i] - b->R[i]));
    for (int i = 0; i < 3; ++i)
        *dpos = fmax(*dpos, fabs(a->t[i] - b->t[i]));
}

/* X, Y, tool_in_flange, base_in_world against the truth: rotation entries within rot_tol,
 * translations within pos_tol (mm; the cell's translations are up to ~1000 mm). */
static json_t *check_solution(const cli_fixture *fx, const run_result *r, double rot_tol,
                              double pos_tol)
{
    json_error_t jerr;
    json_t *root = json_loads(r->out, 0, &jerr);
    if (root == NULL)
        print_error("stdout is not JSON (%s at line %d):\n%.2000s\n", jerr.text, jerr.line, r->out);
    assert_non_null(root);
    axyb_transform X, Y, tool, base, xinv, ident;
    get_matrix(root, "X", &X);
    get_matrix(root, "Y", &Y);
    get_matrix(root, "tool_in_flange.matrix", &tool);
    get_matrix(root, "base_in_world.matrix", &base);
    double dr, dp;
    transform_diff(&tool, &fx->tool, &dr, &dp);
    if (dr > rot_tol || dp > pos_tol)
        print_error("tool_in_flange off the truth by %.3g (rotation) %.3g (position)\n", dr, dp);
    assert_true(dr <= rot_tol && dp <= pos_tol);
    transform_diff(&base, &fx->base, &dr, &dp);
    if (dr > rot_tol || dp > pos_tol)
        print_error("base_in_world off the truth by %.3g (rotation) %.3g (position)\n", dr, dp);
    assert_true(dr <= rot_tol && dp <= pos_tol);
    /* tool_in_flange = X^-1, base_in_world = Y, exactly as printed. */
    axyb_transform_compose(&X, &tool, &ident);
    axyb_transform id;
    axyb_transform_identity(&id);
    transform_diff(&ident, &id, &dr, &dp);
    assert_true(dr <= 1e-12 && dp <= 1e-9);
    axyb_transform_inverse(&fx->tool, &xinv);
    transform_diff(&X, &xinv, &dr, &dp);
    assert_true(dr <= rot_tol && dp <= pos_tol);
    transform_diff(&Y, &base, &dr, &dp);
    assert_true(dr == 0 && dp == 0);
    /* Quaternion (w, x, y, z) and translation agree with the matrix. */
    const char *frames[2] = {"tool_in_flange", "base_in_world"};
    const axyb_transform *mats[2] = {&tool, &base};
    for (int k = 0; k < 2; ++k) {
        char p[64];
        snprintf(p, sizeof p, "%s.quaternion", frames[k]);
        const json_t *q = get(root, p);
        assert_int_equal(json_array_size(q), 4);
        axyb_quat qq = {
            json_number_value(json_array_get(q, 0)), json_number_value(json_array_get(q, 1)),
            json_number_value(json_array_get(q, 2)), json_number_value(json_array_get(q, 3))};
        double R[9];
        axyb_quat_to_matrix(&qq, R);
        for (int i = 0; i < 9; ++i)
            assert_true(fabs(R[i] - mats[k]->R[i]) < 1e-12);
        snprintf(p, sizeof p, "%s.translation", frames[k]);
        const json_t *t = get(root, p);
        for (size_t i = 0; i < 3; ++i)
            assert_true(json_number_value(json_array_get(t, i)) == mats[k]->t[i]);
    }
    /* The keys issue 2 names. */
    assert_true(json_is_string(get(root, "method")));
    assert_true(json_is_integer(get(root, "pairs")));
    assert_true(json_is_number(get(root, "residuals.rms_position")));
    assert_true(json_is_number(get(root, "residuals.rms_rotation_deg")));
    const json_t *pp = get(root, "residuals.per_pair");
    assert_int_equal(json_array_size(pp), (size_t)json_integer_value(get(root, "pairs")));
    assert_true(json_is_number(get(root, "residuals.per_pair.0.position")));
    assert_true(json_is_number(get(root, "residuals.per_pair.0.rotation_deg")));
    assert_true(json_is_boolean(get(root, "residuals.per_pair.0.outlier")));
    assert_true(json_is_integer(get(root, "residuals.per_pair.0.line")));
    assert_true(json_is_object(get(root, "diagnostics")));
    assert_true(json_is_array(get(root, "diagnostics.degenerate")));
    assert_true(json_is_string(get(root, "diagnostics.summary")));
    return root;
}

/* ---- usage ------------------------------------------------------------------------------- */

static void help_and_usage(void **state)
{
    cli_fixture *fx = *state;
    run_result r = run_solve(fx, NULL, "--help", NULL);
    expect_status(&r, 0);
    assert_non_null(strstr(r.out, "T_world_tool"));
    assert_non_null(strstr(r.out, "T_base_flange"));
    assert_non_null(strstr(r.out, "tool_in_flange"));
    assert_non_null(strstr(r.out, "Exit status"));
    assert_non_null(strstr(r.out, "no quoting"));
    run_free(&r);

    static const char *const bad[][3] = {
        {NULL},
        {"--method", "fastest", EXAMPLES "puma-exact.csv"},
        {"--robust", "maybe", EXAMPLES "puma-exact.csv"},
        {"--sigma-rot", "-1", EXAMPLES "puma-exact.csv"},
        {"--sigma-pos", "abc", EXAMPLES "puma-exact.csv"},
        {"--tol", "0", EXAMPLES "puma-exact.csv"},
        {"--frobnicate", EXAMPLES "puma-exact.csv"},
        {EXAMPLES "puma-exact.csv", EXAMPLES "puma-exact.csv"},
        {"--method"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        r = run_solve(fx, NULL, bad[i][0], bad[i][1], bad[i][2], NULL);
        expect_status(&r, 64);
        assert_non_null(strstr(r.err, "axyb-solve: "));
        assert_non_null(strstr(r.err, "--help"));
        assert_string_equal(r.out, "");
        run_free(&r);
    }
}

/* ---- malformed input: exit 2, FILE:LINE: what --------------------------------------------- */

#define HDR "a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz,b_tx,b_ty,b_tz,b_qw,b_qx,b_qy,b_qz\n"
#define ROW "1,2,3,1,0,0,0,4,5,6,1,0,0,0\n"

static void expect_input_error(const cli_fixture *fx, const char *text, int line, const char *want)
{
    const char *path = tmp_path(fx, "in.csv");
    write_file(path, text);
    run_result r = run_solve(fx, NULL, "--method", "zhuang", path, NULL);
    expect_status(&r, 2);
    char prefix[256];
    snprintf(prefix, sizeof prefix, "%s:%d: ", path, line);
    if (strncmp(r.err, prefix, strlen(prefix)) != 0 || strstr(r.err, want) == NULL)
        print_error("stderr '%s', wanted '%s%s'\n", r.err, prefix, want);
    assert_true(strncmp(r.err, prefix, strlen(prefix)) == 0);
    assert_non_null(strstr(r.err, want));
    assert_string_equal(r.out, "");
    run_free(&r);
}

static void malformed_input(void **state)
{
    cli_fixture *fx = *state;
    expect_input_error(fx, HDR ROW "1,2,3,1,0,0,0,nan,5,6,1,0,0,0\n", 3,
                       "column 'b_tx' (field 8): 'nan' is NaN");
    expect_input_error(fx, HDR ROW "1,2,3,1,0,0,0,4,5,6,1,0,0,inf\n", 3, "'inf' is infinite");
    expect_input_error(fx, HDR ROW ROW "1,2,3,1,0,0,0,4,5,6,1,0\n", 4,
                       "short row: 12 fields, the header has 14");
    expect_input_error(fx,
                       "# poses\n\na_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz,b_tx,b_ty,b_tz,b_qw,"
                       "b_qx,b_qy,b_qz,temperature\n",
                       3, "unknown column 'temperature'");
    expect_input_error(fx, HDR ROW "1,2,3,0.9,0.1,0,0,4,5,6,1,0,0,0\n", 3,
                       "a quaternion (a_qw,a_qx,a_qy,a_qz) is not a unit quaternion: |q| = "
                       "0.905538514");
    expect_input_error(fx, "[\n [[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],\n  [[1,0,0,0]]]\n]\n",
                       2, "pair 0: B must be a 4x4 matrix");
    expect_input_error(fx, "[\n [[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n  [[1,0,0,0]]]\n]\n", 3,
                       "invalid JSON");
    expect_input_error(fx,
                       "[[[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],\n"
                       "  [[1,0,0,0],[0,1,0.2,0],[0,0,1,0],[0,0,0,1]]]]\n",
                       1, "pair 0: B rotation: rotation is not orthonormal");
    expect_input_error(fx, "a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz,q1,q2,q3\n", 1,
                       "joint angle columns q1..q3 need a robot model");

    /* Line 0: the text as a whole; printed as FILE: message. */
    const char *path = tmp_path(fx, "in.csv");
    write_file(path, "# nothing here\n");
    run_result r = run_solve(fx, NULL, path, NULL);
    expect_status(&r, 2);
    char want[256];
    snprintf(want, sizeof want, "%s: no header line", path);
    assert_non_null(strstr(r.err, want));
    run_free(&r);

    /* Unreadable file. */
    r = run_solve(fx, NULL, tmp_path(fx, "does-not-exist.csv"), NULL);
    expect_status(&r, 2);
    assert_non_null(strstr(r.err, "does-not-exist.csv: cannot read: No such file or directory"));
    run_free(&r);

    /* A directory is unreadable as a file too. */
    r = run_solve(fx, NULL, fx->dir, NULL);
    expect_status(&r, 2);
    assert_non_null(strstr(r.err, "cannot read"));
    run_free(&r);

    /* Standard input is named <stdin>. */
    write_file(path, HDR "1,2,3\n");
    r = run_solve(fx, path, "-", NULL);
    expect_status(&r, 2);
    assert_non_null(strstr(r.err, "<stdin>:2: short row: 3 fields, the header has 14"));
    run_free(&r);
}

static void model_option(void **state)
{
    cli_fixture *fx = *state;
    const char *model = tmp_path(fx, "model.ini");
    write_file(model, "[robot]\nconvention = standard\n\n[joint1]\ntheta_rad = 0\nd = 0\n"
                      "a = 1\nalpha = 0\n");
    run_result r = run_solve(fx, NULL, "--model", model, EXAMPLES "puma-joints.csv", NULL);
    expect_status(&r, 2);
    char want[256];
    snprintf(want, sizeof want, "%s:8: [joint1] 'alpha' needs its unit", model);
    if (strstr(r.err, want) == NULL)
        print_error("stderr '%s', wanted '%s'\n", r.err, want);
    assert_non_null(strstr(r.err, want));
    run_free(&r);

    r = run_solve(fx, NULL, "--model", "kuka-kr6", EXAMPLES "puma-joints.csv", NULL);
    expect_status(&r, 2);
    assert_non_null(
        strstr(r.err, "--model kuka-kr6: not a built-in model (puma560, ur5e, ur10e, panda)"));
    run_free(&r);

    /* A 1-joint model against a 6-joint file: the header line is named. */
    write_file(model, "[robot]\nconvention = standard\n[joint1]\ntheta_rad = 0\nd = 0\n"
                      "a = 1\nalpha_rad = 0\n");
    r = run_solve(fx, NULL, "--model", model, EXAMPLES "puma-joints.csv", NULL);
    expect_status(&r, 2);
    assert_non_null(strstr(r.err, "puma-joints.csv:5: header: wrong joint count: the file has "
                                  "q1..q6 but the robot model 'unnamed' has 1 joints"));
    run_free(&r);
}

/* ---- solutions --------------------------------------------------------------------------- */

static void exact_linear_methods(void **state)
{
    cli_fixture *fx = *state;
    static const char *const methods[] = {"zhuang", "shah", "li"};
    static const char *const files[] = {EXAMPLES "puma-exact.csv", EXAMPLES "puma-exact.json"};
    for (size_t f = 0; f < 2; ++f)
        for (size_t i = 0; i < 3; ++i) {
            run_result r = run_solve(fx, NULL, "--method", methods[i], files[f], NULL);
            expect_status(&r, 0);
            json_t *root = check_solution(fx, &r, 1e-9, 1e-9 * 1000);
            assert_string_equal(json_string_value(get(root, "method")), methods[i]);
            assert_true(json_number_value(get(root, "residuals.rms_position")) < 1e-8);
            assert_true(json_number_value(get(root, "residuals.rms_rotation_deg")) < 1e-8);
            assert_int_equal(json_integer_value(get(root, "pairs")), f == 0 ? 12 : 8);
            /* puma-exact.csv: 5 lines of comments and a blank line, header on line 6. */
            if (f == 0)
                assert_int_equal(json_integer_value(get(root, "residuals.per_pair.0.line")), 7);
            json_decref(root);
            run_free(&r);
        }
}

static void joint_angles(void **state)
{
    cli_fixture *fx = *state;
    /* B from the built-in model and from the shipped model file: the same answer. */
    static const char *const models[] = {"puma560",
                                         AXYB_SOURCE_DIR "/tools/solve/models/puma560.ini"};
    for (size_t k = 0; k < 2; ++k) {
        run_result r = run_solve(fx, NULL, "--method", "zhuang", "--model", models[k],
                                 EXAMPLES "puma-joints.csv", NULL);
        expect_status(&r, 0);
        json_t *root = check_solution(fx, &r, 1e-9, 1e-9 * 1000);
        json_decref(root);
        run_free(&r);
    }
    /* --model with a b_ file: a note, and the file's B. */
    run_result r = run_solve(fx, NULL, "--method", "shah", "--model", "puma560",
                             EXAMPLES "puma-exact.csv", NULL);
    expect_status(&r, 0);
    assert_non_null(strstr(r.err, "note: --model ignored"));
    json_decref(check_solution(fx, &r, 1e-9, 1e-6));
    run_free(&r);
}

static void stdin_input(void **state)
{
    cli_fixture *fx = *state;
    run_result r = run_solve(fx, EXAMPLES "puma-exact.json", "--method", "li", "-", NULL);
    expect_status(&r, 0);
    json_decref(check_solution(fx, &r, 1e-9, 1e-6));
    run_free(&r);
}

static void noisy_example(void **state)
{
    cli_fixture *fx = *state;
    /* Noise level 1 of Table II (0.01 deg, 0.1 mm uniform) over 30 poses: the linear methods
     * land within a few hundredths of a degree and a few tenths of a mm of the truth
     * (the paper's Figs. 2-3 put zhuang's errors at that level). */
    static const char *const methods[] = {"zhuang", "shah", "li"};
    for (size_t i = 0; i < 3; ++i) {
        run_result r = run_solve(fx, NULL, "--method", methods[i], EXAMPLES "puma-noisy.csv", NULL);
        expect_status(&r, 0);
        json_t *root = check_solution(fx, &r, 1e-3, 2.0);
        double rms = json_number_value(get(root, "residuals.rms_position"));
        assert_true(rms > 0.01 && rms < 1.0);
        json_decref(root);
        run_free(&r);
    }
}

static void degenerate_example(void **state)
{
    cli_fixture *fx = *state;
    run_result r =
        run_solve(fx, NULL, "--method", "zhuang", EXAMPLES "degenerate-one-axis.csv", NULL);
    expect_status(&r, 3);
    assert_non_null(strstr(r.err, "degenerate-one-axis.csv: degenerate data: "));
    assert_non_null(strstr(r.err, "axis"));
    json_error_t jerr;
    json_t *root = json_loads(r.out, 0, &jerr);
    assert_non_null(root);
    assert_string_equal(json_string_value(get(root, "status")), "degenerate");
    assert_int_equal(json_integer_value(get(root, "pairs")), 6);
    const json_t *deg = get(root, "diagnostics.degenerate");
    int same_axis = 0;
    for (size_t i = 0; i < json_array_size(deg); ++i)
        same_axis |= strcmp(json_string_value(json_array_get(deg, i)), "same_axis") == 0;
    assert_true(same_axis);
    assert_null(json_object_get(root, "X"));
    json_decref(root);
    run_free(&r);

    /* Two pairs: too few (Thm 3.1). */
    const char *path = tmp_path(fx, "in.csv");
    char *text = slurp(EXAMPLES "puma-exact.csv");
    /* Header on line 6, keep two data lines. */
    char *p = text;
    for (int line = 0; line < 8 && p != NULL; ++line)
        p = strchr(p, '\n') ? strchr(p, '\n') + 1 : NULL;
    assert_non_null(p);
    *p = '\0';
    write_file(path, text);
    free(text);
    r = run_solve(fx, NULL, "--method", "shah", path, NULL);
    expect_status(&r, 3);
    assert_non_null(strstr(r.out, "too_few_pairs"));
    run_free(&r);
}

/* ---- issue 10: one huge value, input caps, escaped stderr --------------------------------- */

/* puma-noisy.csv with the a_tx field of its k-th data row replaced by value; returns that row's
 * line number. */
static int write_with(const cli_fixture *fx, const char *src, int k, const char *value)
{
    char *text = slurp(src);
    const size_t n = strlen(text);
    char *out = malloc(n + 64);
    assert_non_null(out);
    size_t o = 0;
    int line = 1, row = -1, hit = 0; /* row -1: the header */
    for (const char *p = text; *p != '\0';) {
        const char *e = strchr(p, '\n');
        const size_t len = e ? (size_t)(e - p) + 1 : strlen(p);
        if (*p != '#' && *p != '\n' && row++ == k) {
            const char *comma = memchr(p, ',', len);
            assert_non_null(comma);
            o += (size_t)sprintf(out + o, "%s", value);
            memcpy(out + o, comma, len - (size_t)(comma - p));
            o += len - (size_t)(comma - p);
            hit = line;
        } else {
            memcpy(out + o, p, len);
            o += len;
        }
        p += len;
        ++line;
    }
    out[o] = '\0';
    write_file(tmp_path(fx, "in.csv"), out);
    free(out);
    free(text);
    assert_true(hit > 0);
    return hit;
}

static int write_noisy_with(const cli_fixture *fx, int k, const char *value)
{
    return write_with(fx, EXAMPLES "puma-noisy.csv", k, value);
}

static void huge_value(void **state)
{
    cli_fixture *fx = *state;
    /* The case: exit 0, rms_position null, TOOL ~1.7e153, diagnostics "ok". Now every
     * method refuses it as input, at its line. */
    const int line = write_noisy_with(fx, 4, "1.4e154");
    static const char *const methods[] = {"zhuang", "shah", "li", "ml", "auto"};
    char want[256];
    snprintf(want, sizeof want, "%s:%d: pair 4: A translation x = 1.4e+154 is too large",
             tmp_path(fx, "in.csv"), line);
    for (size_t i = 0; i < 5; ++i) {
        run_result r = run_solve(fx, NULL, "--method", methods[i], tmp_path(fx, "in.csv"), NULL);
        expect_status(&r, 2);
        if (strstr(r.err, want) == NULL)
            print_error("%s: stderr '%s', wanted '%s'\n", methods[i], r.err, want);
        assert_non_null(strstr(r.err, want));
        assert_string_equal(r.out, "");
        run_free(&r);
    }
    /* A large value the arithmetic can carry is an outlier auto survives: the answer stays at
     * the truth and the pair is flagged. */
    write_noisy_with(fx, 4, "1e40");
    run_result r = run_solve(fx, NULL, tmp_path(fx, "in.csv"), NULL);
    expect_status(&r, 0);
    json_t *root = check_solution(fx, &r, 1e-3, 2.0);
    assert_true(json_is_true(get(root, "residuals.per_pair.4.outlier")));
    assert_true(json_is_number(get(root, "residuals.rms_position")));
    json_decref(root);
    run_free(&r);
}

/* Issue 10 item 1 (audit G2): values the arithmetic carries but no cell has. ml/auto set the
 * pair aside, but sigma_pos and every std grew with it (1.8e3 and 343 mm at 1e12, clean 0.06 and
 * 0.011); the linear methods printed a TOOL of ~1e10 mm with summary "ok" and exit 0; the
 * kinematic calibration printed TOOL ~1e8 mm at 1e30 with exit 0. */
static double num_at(const json_t *root, const char *path)
{
    const json_t *v = get(root, path);
    assert_true(json_is_number(v));
    return json_number_value(v);
}

static void huge_value_scale(void **state)
{
    cli_fixture *fx = *state;
    static const char *const std_keys[] = {
        "std.tool_in_flange.translation.0", "std.tool_in_flange.translation.1",
        "std.tool_in_flange.translation.2", "std.base_in_world.translation.0",
        "std.base_in_world.translation.1",  "std.base_in_world.translation.2"};
    run_result r = run_solve(fx, NULL, EXAMPLES "puma-noisy.csv", NULL);
    expect_status(&r, 0);
    json_t *clean = check_solution(fx, &r, 1e-3, 2.0);
    run_free(&r);
    static const char *const values[] = {"1e12", "1e30", "1e70"};
    for (size_t v = 0; v < 3; ++v) {
        const int line = write_noisy_with(fx, 4, values[v]);
        static const char *const refined[] = {"auto", "ml"};
        for (size_t k = 0; k < 2; ++k) {
            r = run_solve(fx, NULL, "--method", refined[k], tmp_path(fx, "in.csv"), NULL);
            expect_status(&r, 0);
            json_t *root = check_solution(fx, &r, 1e-3, 2.0);
            assert_true(json_is_true(get(root, "residuals.per_pair.4.outlier")));
            const double sp = num_at(root, "noise.sigma_pos"),
                         sp0 = num_at(clean, "noise.sigma_pos");
            if (!(sp < 2.0 * sp0 && sp > 0.5 * sp0))
                print_error("%s a_tx=%s: sigma_pos %g, clean %g\n", refined[k], values[v], sp, sp0);
            assert_true(sp < 2.0 * sp0 && sp > 0.5 * sp0);
            for (size_t j = 0; j < 6; ++j) {
                const double sd = num_at(root, std_keys[j]), sd0 = num_at(clean, std_keys[j]);
                if (!(sd < 2.0 * sd0))
                    print_error("%s a_tx=%s: %s %g, clean %g\n", refined[k], values[v], std_keys[j],
                                sd, sd0);
                assert_true(sd < 2.0 * sd0);
            }
            json_decref(root);
            run_free(&r);
        }
        /* The linear methods: an input error at the pair's line, nothing on stdout. */
        char want[256];
        snprintf(want, sizeof want, "%s:%d: pair 4: the ", tmp_path(fx, "in.csv"), line);
        static const char *const linear[] = {"zhuang", "shah", "li"};
        for (size_t k = 0; k < 3; ++k) {
            r = run_solve(fx, NULL, "--method", linear[k], tmp_path(fx, "in.csv"), NULL);
            if (r.status != 3) { /* degenerate would be honest too */
                expect_status(&r, 2);
                if (strstr(r.err, want) == NULL || strstr(r.err, "length scale") == NULL)
                    print_error("%s a_tx=%s: stderr '%s', wanted '%s'\n", linear[k], values[v],
                                r.err, want);
                assert_non_null(strstr(r.err, want));
                assert_non_null(strstr(r.err, "times the data's length scale"));
                assert_string_equal(r.out, "");
            }
            run_free(&r);
        }
    }
    json_decref(clean);

    /* --kinematics: survives the pair (flagged; TOOL, BASE and the cross-validated error near
     * the clean file's) or refuses it at its line; never exit 0 with absurd values. */
    r = run_solve(fx, NULL, "--model", "puma560", "--kinematics", EXAMPLES "puma-kinematic.csv",
                  NULL);
    expect_status(&r, 0);
    json_error_t jerr;
    clean = json_loads(r.out, 0, &jerr);
    assert_non_null(clean);
    run_free(&r);
    for (size_t v = 0; v < 3; ++v) {
        const int line = write_with(fx, EXAMPLES "puma-kinematic.csv", 0, values[v]);
        r = run_solve(fx, NULL, "--model", "puma560", "--kinematics", tmp_path(fx, "in.csv"), NULL);
        if (r.status == 2) {
            char want[256];
            snprintf(want, sizeof want, "%s:%d: ", tmp_path(fx, "in.csv"), line);
            assert_non_null(strstr(r.err, want));
            run_free(&r);
            continue;
        }
        expect_status(&r, 0);
        json_t *root = json_loads(r.out, 0, &jerr);
        assert_non_null(root);
        assert_true(json_is_true(get(root, "residuals.per_pair.0.outlier")));
        for (int k = 0; k < 3; ++k) {
            char key[64];
            snprintf(key, sizeof key, "tool_in_flange.translation.%d", k);
            if (!(fabs(num_at(root, key) - num_at(clean, key)) < 0.1))
                print_error("kinematics a_tx=%s: %s %g, clean %g\n", values[v], key,
                            num_at(root, key), num_at(clean, key));
            assert_true(fabs(num_at(root, key) - num_at(clean, key)) < 0.1);
            snprintf(key, sizeof key, "base_in_world.translation.%d", k);
            assert_true(fabs(num_at(root, key) - num_at(clean, key)) < 0.1);
        }
        const char *cv = "kinematics.cross_validation.position";
        assert_true(num_at(root, cv) < 2.0 * num_at(clean, cv));
        assert_true(num_at(root, "noise.sigma_pos") < 2.0 * num_at(clean, "noise.sigma_pos"));
        assert_true(num_at(root, "residuals.rms_position") <
                    2.0 * num_at(clean, "residuals.rms_position"));
        json_decref(root);
        run_free(&r);
    }
    json_decref(clean);

    /* --method with --kinematics was silently ignored (the start is always auto): refused. */
    r = run_solve(fx, NULL, "--method", "zhuang", "--model", "puma560", "--kinematics",
                  EXAMPLES "puma-kinematic.csv", NULL);
    expect_status(&r, 64);
    assert_non_null(strstr(r.err, "--method and --kinematics do not go together"));
    assert_string_equal(r.out, "");
    run_free(&r);
}

/* axyb-solve run with stdin fed from `feed` (a pattern written repeatedly, after `head`, up to
 * `limit` bytes or until the child stops reading) or from stdin_path; peak RSS of the child (KiB)
 * from wait4. Without the caps the child would read everything: outside a sanitizer build an
 * address-space limit keeps such a failure from eating the machine's memory. */
typedef struct capped_run {
    run_result r;
    long maxrss_kib;
    size_t fed; /* bytes the child accepted */
} capped_run;

#if defined(__SANITIZE_ADDRESS__)
#define CLI_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CLI_ASAN 1
#endif
#endif

static capped_run run_capped(const cli_fixture *fx, const char *stdin_path, const char *head,
                             const char *feed, size_t limit, const char *const *args)
{
    const char *argv[16] = {AXYB_SOLVE_BIN};
    int argc = 1;
    for (; args[argc - 1] != NULL && argc < 15; ++argc)
        argv[argc] = args[argc - 1];
    argv[argc] = NULL;
    char out_path[128], err_path[128];
    snprintf(out_path, sizeof out_path, "%s/stdout", fx->dir);
    snprintf(err_path, sizeof err_path, "%s/stderr", fx->dir);
    int pfd[2] = {-1, -1};
    if (feed != NULL)
        assert_int_equal(pipe(pfd), 0);
    const pid_t parent = getpid();
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        test_die_with_parent(parent);
        int in = feed != NULL ? pfd[0] : open(stdin_path, O_RDONLY);
        int out = open(out_path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
        int err = open(err_path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
        if (in < 0 || out < 0 || err < 0)
            _exit(120);
        dup2(in, 0);
        dup2(out, 1);
        dup2(err, 2);
        if (feed != NULL)
            close(pfd[1]);
#ifndef CLI_ASAN
        struct rlimit rl = {(rlim_t)1 << 30, (rlim_t)1 << 30};
        setrlimit(RLIMIT_AS, &rl);
#endif
        execv(AXYB_SOLVE_BIN, (char *const *)argv);
        _exit(121);
    }
    capped_run c = {0};
    if (feed != NULL) {
        close(pfd[0]);
        void (*old)(int) = signal(SIGPIPE, SIG_IGN);
        const size_t hl = strlen(head), fl = strlen(feed);
        char *chunk = malloc(1 << 16);
        assert_non_null(chunk);
        size_t cl = 0;
        while (cl + fl <= (1 << 16)) {
            memcpy(chunk + cl, feed, fl);
            cl += fl;
        }
        ssize_t w = write(pfd[1], head, hl);
        c.fed = w > 0 ? (size_t)w : 0;
        while (c.fed < limit) {
            w = write(pfd[1], chunk, cl);
            if (w <= 0)
                break;
            c.fed += (size_t)w;
        }
        free(chunk);
        close(pfd[1]);
        signal(SIGPIPE, old);
    }
    int ws;
    struct rusage ru;
    assert_int_equal(wait4(pid, &ws, 0, &ru), pid);
    c.maxrss_kib = ru.ru_maxrss;
    c.r.status = WIFEXITED(ws) ? WEXITSTATUS(ws) : -1;
    c.r.out = slurp(out_path);
    c.r.err = slurp(err_path);
    return c;
}

static void expect_capped(capped_run *c, const char *want, long max_rss_kib)
{
    expect_status(&c->r, 2);
    if (strstr(c->r.err, want) == NULL)
        print_error("stderr '%s', wanted '%s'\n", c->r.err, want);
    assert_non_null(strstr(c->r.err, want));
    assert_string_equal(c->r.out, "");
    if (c->maxrss_kib > max_rss_kib)
        print_error("peak RSS %ld KiB > %ld KiB\n", c->maxrss_kib, max_rss_kib);
    assert_true(c->maxrss_kib <= max_rss_kib);
    run_free(&c->r);
}

/* Issue 10 item 6: axyb-solve /dev/zero grew ~550 MB/s until killed. Peak RSS bounds: the
 * program's own footprint is measured first (a small solve: a few MiB, ~60 MiB under ASan);
 * what the caps allow on top is a 1 MiB line (buffers of up to 2 MiB), or 2 KiB per allowed
 * pair. Sanitizers keep freed buffers in quarantine and pad every block, hence the factor. */
static void input_caps(void **state)
{
    cli_fixture *fx = *state;
#ifdef CLI_ASAN
    const long k = 2;
#else
    const long k = 1;
#endif
    const char *const small[] = {"--method", "zhuang", EXAMPLES "puma-noisy.csv", NULL};
    capped_run c0 = run_capped(fx, "/dev/null", NULL, NULL, 0, small);
    expect_status(&c0.r, 0);
    run_free(&c0.r);
    const long base = c0.maxrss_kib, line_kib = 8 * 1024 * k;
    const char *const dz[] = {"/dev/zero", NULL};
    capped_run c = run_capped(fx, "/dev/zero", NULL, NULL, 0, dz);
    expect_capped(&c, "/dev/zero:1: line longer than 1048576 bytes", base + line_kib);

    /* Standard input from /dev/zero too. */
    const char *const dash[] = {"-", NULL};
    c = run_capped(fx, "/dev/zero", NULL, NULL, 0, dash);
    expect_capped(&c, "<stdin>:1: line longer than 1048576 bytes", base + line_kib);

    /* A huge generated CSV through a pipe: refused at the first row beyond --max-pairs, having
     * read little more than that. */
    const char *const mp[] = {"--max-pairs", "1000", "-", NULL};
    c = run_capped(fx, NULL, HDR, ROW, (size_t)1 << 30, mp);
    assert_true(c.fed < ((size_t)1 << 30));
    expect_capped(&c, "<stdin>:1002: more than 1000 pose pairs (--max-pairs)", base + line_kib);

    /* The default cap, 1,000,000 pairs: 28 MB of rows before it. */
    c = run_capped(fx, NULL, HDR, ROW, (size_t)1 << 30, dash);
    assert_true(c.fed < ((size_t)1 << 30));
    expect_capped(&c, "<stdin>:1000002: more than 1000000 pose pairs (--max-pairs)",
                  base + 80 * 1024 * k);

    /* JSON pairs are counted as [A, B] elements. */
    c = run_capped(fx, NULL, "[\n",
                   "[[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],"
                   "[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]],\n",
                   (size_t)1 << 30, mp);
    expect_capped(&c, "<stdin>:1002: more than 1000 pose pairs (--max-pairs)", base + line_kib);

    /* Blank lines count against the byte budget (2 KiB per allowed pair + 1 MiB), and the error
     * names the line of the first byte beyond it (it named the line at the end of the chunk
     * read, 4194236 here). After the header every byte is a blank line's newline. */
    const size_t budget = 1000 * 2048 + ((size_t)1 << 20), hl = strlen(HDR);
    char at[160];
    c = run_capped(fx, NULL, HDR, "\n\n\n\n", (size_t)1 << 30, mp);
    snprintf(at, sizeof at, "<stdin>:%zu: input longer than 3096576 bytes", budget + 1 - hl + 1);
    expect_capped(&c, at, base + line_kib);
    /* Comment lines of 2 bytes: line 2 + (k - 1) / 2 holds byte k after the header. */
    c = run_capped(fx, NULL, HDR, "#\n", (size_t)1 << 30, mp);
    snprintf(at, sizeof at, "<stdin>:%zu: input longer than 3096576 bytes (2 KiB per pair",
             2 + (budget + 1 - hl - 1) / 2);
    expect_capped(&c, at, base + line_kib);

    /* A model file is capped too (4 MiB: the largest URDFs of real arms are a tenth of that). */
    const char *const md[] = {"--model", "/dev/zero", EXAMPLES "puma-joints.csv", NULL};
    c = run_capped(fx, "/dev/null", NULL, NULL, 0, md);
    expect_capped(&c, "--model /dev/zero: more than 4 MiB (the cap of a model file)",
                  base + line_kib);

    /* Within the cap all is as before; a bad --max-pairs is a usage error. */
    const char *const ok[] = {"--max-pairs", "30", "--method", "zhuang", EXAMPLES "puma-noisy.csv",
                              NULL};
    c = run_capped(fx, "/dev/null", NULL, NULL, 0, ok);
    expect_status(&c.r, 0);
    run_free(&c.r);
    const char *const few[] = {"--max-pairs", "29", EXAMPLES "puma-noisy.csv", NULL};
    c = run_capped(fx, "/dev/null", NULL, NULL, 0, few);
    expect_capped(&c, "puma-noisy.csv:", base + line_kib);
    /* The count starts after the header, a byte-order mark notwithstanding. */
    write_file(tmp_path(fx, "in.csv"), "\xEF\xBB\xBF" HDR ROW ROW ROW);
    char want[160];
    snprintf(want, sizeof want, "%s:4: more than 2 pose pairs", tmp_path(fx, "in.csv"));
    const char *const bom[] = {"--max-pairs", "2", tmp_path(fx, "in.csv"), NULL};
    c = run_capped(fx, "/dev/null", NULL, NULL, 0, bom);
    expect_capped(&c, want, base + line_kib);
    run_result r = run_solve(fx, NULL, "--max-pairs", "0", EXAMPLES "puma-noisy.csv", NULL);
    expect_status(&r, 64);
    assert_non_null(strstr(r.err, "--max-pairs '0': expected a count"));
    run_free(&r);
}

/* Issue 10 item 9: bytes of the input that reach stderr are printed escaped. */
static void escaped_stderr(void **state)
{
    cli_fixture *fx = *state;
    const char *path = tmp_path(fx, "in.csv");
    write_file(path, "a_tx,a_ty,\x1b[31mred\x07,\xff\n");
    run_result r = run_solve(fx, NULL, path, NULL);
    expect_status(&r, 2);
    for (const char *p = r.err; *p != '\0'; ++p)
        assert_true((*p >= 0x20 && *p < 0x7f) || *p == '\n');
    assert_non_null(strstr(r.err, "\\x1b[31mred\\x07"));
    run_free(&r);
}

/* ---- refined (issue 3) ------------------------------------------------------------------- */

static void refined_default(void **state)
{
    cli_fixture *fx = *state;
    /* The default method is auto: refinement with covariance, std and noise in the output. */
    run_result r = run_solve(fx, NULL, EXAMPLES "puma-noisy.csv", NULL);
    expect_status(&r, 0);
    json_t *root = check_solution(fx, &r, 1e-3, 2.0);
    assert_true(json_is_string(get(root, "initial_method")));
    const json_t *cov = get(root, "covariance");
    assert_int_equal(json_array_size(cov), 12);
    assert_int_equal(json_array_size(json_array_get(cov, 11)), 12);
    assert_true(json_is_string(get(root, "covariance_convention")));
    static const char *const keys[] = {
        "std.tool_in_flange.rotation_deg", "std.tool_in_flange.translation",
        "std.base_in_world.rotation_deg",  "std.base_in_world.translation",
        "tool_in_flange.std.rotation_deg", "base_in_world.std.translation"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; ++i) {
        const json_t *a = get(root, keys[i]);
        assert_int_equal(json_array_size(a), 3);
        for (size_t k = 0; k < 3; ++k)
            assert_true(json_number_value(json_array_get(a, k)) > 0);
    }
    /* Table II level 1 is uniform: sigma = 0.1 / sqrt(3) mm; the estimate is near it. */
    double sp = json_number_value(get(root, "noise.sigma_pos"));
    assert_true(sp > 0.02 && sp < 0.2);
    assert_true(json_number_value(get(root, "noise.sigma_rot_deg")) > 0);
    json_decref(root);
    run_free(&r);

    /* Given noise and robust off are accepted; ml on the exact data is exact. */
    r = run_solve(fx, NULL, "--method", "ml", "--sigma-rot", "0.01", "--sigma-pos", "0.1",
                  "--robust", "off", EXAMPLES "puma-exact.csv", NULL);
    expect_status(&r, 0);
    json_decref(check_solution(fx, &r, 1e-9, 1e-6));
    run_free(&r);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest linear[] = {
        cmocka_unit_test(help_and_usage), cmocka_unit_test(malformed_input),
        cmocka_unit_test(model_option),   cmocka_unit_test(exact_linear_methods),
        cmocka_unit_test(joint_angles),   cmocka_unit_test(stdin_input),
        cmocka_unit_test(noisy_example),  cmocka_unit_test(degenerate_example),
        cmocka_unit_test(huge_value),     cmocka_unit_test(huge_value_scale),
        cmocka_unit_test(input_caps),     cmocka_unit_test(escaped_stderr),
    };
    const struct CMUnitTest refined[] = {
        cmocka_unit_test(refined_default),
    };
    if (argc > 1 && strcmp(argv[1], "refined") == 0)
        return cmocka_run_group_tests_name("cli_refined", refined, setup, teardown);
    return cmocka_run_group_tests_name("cli_linear", linear, setup, teardown);
}
