/* axyb-predict (and axyb-solve's model options) driven as a user drives them: the real
 * binaries spawned on temporary files. Predictions are checked against the example cell's own
 * tracker poses (noise-free a_* columns of tools/solve/examples/puma-joints.csv with the truth
 * puma-truth.json) and against forward kinematics multiplied out here from the published tables,
 * not against the library's FK; a kinematic calibration's predictions against the actual robot
 * the example data was made with (puma-kinematic-truth.json, multiplied out here). */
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
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>
#include <jansson.h>

#include "test_spawn.h"

extern char **environ;

#define EXAMPLES AXYB_SOURCE_DIR "/tools/solve/examples/"
#define MODELS   AXYB_SOURCE_DIR "/tests/models/"

typedef struct run_result {
    int status;
    char *out;
    char *err;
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

static const char *tmp(const char *name)
{
    static char p[4][128];
    static int k;
    k = (k + 1) % 4;
    snprintf(p[k], sizeof p[k], "%s/%s", dir, name);
    return p[k];
}

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, strlen(text), f), strlen(text));
    assert_int_equal(fclose(f), 0);
}

/* Runs BIN with the arguments (NULL-terminated). */
static run_result run(const char *bin, ...)
{
    const char *argv[24] = {bin};
    int argc = 1;
    va_list ap;
    va_start(ap, bin);
    const char *a;
    while ((a = va_arg(ap, const char *)) != NULL && argc < 23)
        argv[argc++] = a;
    va_end(ap);
    argv[argc] = NULL;
    char out_path[128], err_path[128];
    snprintf(out_path, sizeof out_path, "%s/stdout", dir);
    snprintf(err_path, sizeof err_path, "%s/stderr", dir);
    pid_t pid = test_spawn_files(bin, (char *const *)argv, environ, NULL, out_path, err_path);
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

static void expect(const run_result *r, int status, const char *err_part)
{
    if (r->status != status || (err_part != NULL && strstr(r->err, err_part) == NULL)) {
        print_error("exit %d (wanted %d)\nstdout:\n%.2000s\nstderr:\n%s\nwanted in stderr: %s\n",
                    r->status, status, r->out, r->err, err_part ? err_part : "-");
        fail();
    }
}

/* The CSV rows of axyb-predict's output after its header; returns the count. */
static int read_poses(const char *out, double (*p)[7], int max)
{
    const char *s = out;
    assert_true(strncmp(s, "tx,ty,tz,qw,qx,qy,qz\n", 21) == 0);
    s += 21;
    int n = 0;
    while (*s != '\0' && n < max) {
        char *end;
        for (int k = 0; k < 7; k++) {
            p[n][k] = strtod(s, &end);
            assert_true(end != s);
            s = end + 1; /* ',' or '\n' */
        }
        n++;
    }
    return n;
}

typedef double mat4[4][4];

static void mat_mul(mat4 a, mat4 b)
{
    mat4 r;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            r[i][j] = 0.0;
            for (int k = 0; k < 4; k++)
                r[i][j] += a[i][k] * b[k][j];
        }
    memcpy(a, r, sizeof(mat4));
}

/* a = a * Rz(theta) Tz(d) Tx(a) Rx(alpha) (standard DH). */
static void dh(mat4 T, double th, double d, double a, double al)
{
    const double ct = cos(th), st = sin(th), ca = cos(al), sa = sin(al);
    mat4 m = {{ct, -st * ca, st * sa, a * ct},
              {st, ct * ca, -ct * sa, a * st},
              {0, sa, ca, d},
              {0, 0, 0, 1}};
    mat_mul(T, m);
}

/* The quaternion (w >= 0) of a rotation, Shepperd's method written out. */
static void quat(mat4 T, double q[4])
{
    const double tr = T[0][0] + T[1][1] + T[2][2];
    if (tr > 0) {
        double s = sqrt(tr + 1.0) * 2;
        q[0] = 0.25 * s, q[1] = (T[2][1] - T[1][2]) / s, q[2] = (T[0][2] - T[2][0]) / s,
        q[3] = (T[1][0] - T[0][1]) / s;
    } else if (T[0][0] > T[1][1] && T[0][0] > T[2][2]) {
        double s = sqrt(1.0 + T[0][0] - T[1][1] - T[2][2]) * 2;
        q[0] = (T[2][1] - T[1][2]) / s, q[1] = 0.25 * s, q[2] = (T[0][1] + T[1][0]) / s,
        q[3] = (T[0][2] + T[2][0]) / s;
    } else if (T[1][1] > T[2][2]) {
        double s = sqrt(1.0 + T[1][1] - T[0][0] - T[2][2]) * 2;
        q[0] = (T[0][2] - T[2][0]) / s, q[1] = (T[0][1] + T[1][0]) / s, q[2] = 0.25 * s,
        q[3] = (T[1][2] + T[2][1]) / s;
    } else {
        double s = sqrt(1.0 + T[2][2] - T[0][0] - T[1][1]) * 2;
        q[0] = (T[1][0] - T[0][1]) / s, q[1] = (T[0][2] + T[2][0]) / s,
        q[2] = (T[1][2] + T[2][1]) / s, q[3] = 0.25 * s;
    }
    if (q[0] < 0)
        for (int k = 0; k < 4; k++)
            q[k] = -q[k];
}

static void assert_pose(const double p[7], mat4 T, double tol_t)
{
    double q[4];
    quat(T, q);
    for (int k = 0; k < 3; k++)
        assert_true(fabs(p[k] - T[k][3]) <= tol_t);
    for (int k = 0; k < 4; k++)
        assert_true(fabs(p[3 + k] - q[k]) <= 1e-12);
}

static void help_and_usage(void **state)
{
    (void)state;
    run_result r = run(AXYB_PREDICT_BIN, "--help", NULL);
    expect(&r, 0, NULL);
    assert_non_null(strstr(r.out, "tx,ty,tz,qw,qx,qy,qz"));
    assert_non_null(strstr(r.out, "--tip-link"));
    assert_non_null(strstr(r.out, "--calibration"));
    run_free(&r);
    r = run(AXYB_PREDICT_BIN, "--version", NULL);
    expect(&r, 0, NULL);
    assert_true(strncmp(r.out, "axyb-predict ", 13) == 0);
    run_free(&r);
    r = run(AXYB_PREDICT_BIN, EXAMPLES "puma-joints.csv", NULL);
    expect(&r, 64, "--model is required");
    run_free(&r);
    r = run(AXYB_PREDICT_BIN, "--model", "puma560", "--length-unit", "cm",
            EXAMPLES "puma-joints.csv", NULL);
    expect(&r, 64, "--length-unit 'cm'");
    run_free(&r);
    r = run(AXYB_PREDICT_BIN, "--model", "puma560", "--bogus", "x", NULL);
    expect(&r, 64, "unknown option");
    run_free(&r);
    r = run(AXYB_PREDICT_BIN, "--model", "nosuch", EXAMPLES "puma-joints.csv", NULL);
    expect(&r, 2, "not a built-in model");
    run_free(&r);
}

/* The example cell: BASE FK(q) TOOL must be the file's own noise-free tracker poses. */
static void example_truth(void **state)
{
    (void)state;
    run_result r = run(AXYB_PREDICT_BIN, "--model", "puma560", "--calibration",
                       EXAMPLES "puma-truth.json", EXAMPLES "puma-joints.csv", NULL);
    expect(&r, 0, NULL);
    static double p[256][7];
    const int n = read_poses(r.out, p, 256);
    char *csv = slurp(EXAMPLES "puma-joints.csv");
    int row = 0;
    for (char *line = strtok(csv, "\n"); line != NULL; line = strtok(NULL, "\n")) {
        if (line[0] == '#' || strncmp(line, "a_tx", 4) == 0)
            continue;
        double a[7];
        char *s = line, *end;
        for (int k = 0; k < 7; k++) {
            a[k] = strtod(s, &end);
            s = end + 1;
        }
        assert_true(row < n);
        const double sign = a[3] * p[row][3] < 0 ? -1.0 : 1.0;
        for (int k = 0; k < 3; k++)
            assert_true(fabs(a[k] - p[row][k]) < 1e-9);
        for (int k = 3; k < 7; k++)
            assert_true(fabs(sign * a[k] - p[row][k]) < 1e-12);
        row++;
    }
    assert_int_equal(row, n);
    assert_true(n >= 10);
    free(csv);
    run_free(&r);
}

/* Without --calibration: FK alone, against Table I multiplied out here. */
static void fk_alone(void **state)
{
    (void)state;
    write_file(tmp("q.csv"), "\xEF\xBB\xBF# comment\r\nq6,q5,q4,q3,q2,q1,extra\r\n"
                             "0.6,0.5,0.4,0.3,0.2,0.1,7\n"
                             "\n"
                             "-1,-0.5,2,1.5,-0.25,3,x\n");
    run_result r = run(AXYB_PREDICT_BIN, "--model", "puma560", tmp("q.csv"), NULL);
    expect(&r, 0, NULL);
    double p[4][7];
    assert_int_equal(read_poses(r.out, p, 4), 2);
    const double q[2][6] = {{0.1, 0.2, 0.3, 0.4, 0.5, 0.6}, {3, -0.25, 1.5, 2, -0.5, -1}};
    for (int i = 0; i < 2; i++) {
        mat4 T = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
        /* Table I: theta offset, d, a, alpha (deg). */
        dh(T, q[i][0] + M_PI / 2, 0, 0, -M_PI / 2);
        dh(T, q[i][1], 149.09, 431.8, 0);
        dh(T, q[i][2] + M_PI / 2, 0, -20.32, M_PI / 2);
        dh(T, q[i][3], 433.07, 0, -M_PI / 2);
        dh(T, q[i][4], 0, 0, M_PI / 2);
        dh(T, q[i][5], 56.25, 0, 0);
        assert_pose(p[i], T, 1e-9);
    }
    run_free(&r);
}

/* A URDF model with the model options, data in metres, against UR's DH table. */
static void urdf_model(void **state)
{
    (void)state;
    write_file(tmp("ur.csv"), "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n0.3,-1.2,1.1,-0.4,0.9,2.5\n");
    run_result r = run(AXYB_PREDICT_BIN, "--model", MODELS "ur5e_like.urdf", tmp("ur.csv"), NULL);
    expect(&r, 2, "leaf links below 'world'");
    assert_non_null(strstr(r.err, "ur5e_like.urdf: "));
    assert_non_null(strstr(r.err, "ee_link"));
    assert_string_equal(r.out, "");
    run_free(&r);
    r = run(AXYB_PREDICT_BIN, "--model", MODELS "ur5e_like.urdf", "--base-link", "base_link",
            "--tip-link", "tool0", "--length-unit", "m", tmp("ur.csv"), NULL);
    expect(&r, 0, NULL);
    double p[2][7];
    assert_int_equal(read_poses(r.out, p, 2), 2);
    /* The zero pose of UR's documentation, in metres. */
    assert_true(fabs(p[0][0] + 0.8172) < 1e-12 && fabs(p[0][1] + 0.2329) < 1e-12 &&
                fabs(p[0][2] - 0.0628) < 1e-12);
    const double q[6] = {0.3, -1.2, 1.1, -0.4, 0.9, 2.5};
    mat4 T = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    dh(T, q[0], 0.1625, 0, M_PI / 2);
    dh(T, q[1], 0, -0.425, 0);
    dh(T, q[2], 0, -0.3922, 0);
    dh(T, q[3], 0.1333, 0, M_PI / 2);
    dh(T, q[4], 0.0997, 0, -M_PI / 2);
    dh(T, q[5], 0.0996, 0, 0);
    assert_pose(p[1], T, 1e-12);
    run_free(&r);
    /* The built-in ur5e gives the same in mm. */
    r = run(AXYB_PREDICT_BIN, "--model", "ur5e", tmp("ur.csv"), NULL);
    expect(&r, 0, NULL);
    double pm[2][7];
    assert_int_equal(read_poses(r.out, pm, 2), 2);
    for (int k = 0; k < 3; k++)
        assert_true(fabs(pm[1][k] / 1000.0 - T[k][3]) < 1e-12);
    run_free(&r);
}

static void bad_input(void **state)
{
    (void)state;
    static const struct {
        const char *text;
        const char *err;
    } bad[] = {
        {"q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n0,0,abc,0,0,0\n", "q.csv:3: q3 'abc' is not a decimal"},
        {"q1,q2,q3,q4,q5,q6\n0,0,0,0,0\n", "q.csv:2: 5 fields, the header has 6"},
        {"q1,q2,q3,q4,q5\n0,0,0,0,0\n", "q.csv:1: the header has no column q6"},
        {"q1,q2,q3,q4,q5,q6,q7\n", "q.csv:1: column q7 but the model has 6 joints"},
        {"q1,q1,q2,q3,q4,q5,q6\n", "q.csv:1: column q1 given twice"},
        {"# only a comment\n", "no header line"},
        {"q1,q2,q3,q4,q5,q6\n0,0,0,0,0,inf\n", "q.csv:2: q6 'inf' is not a decimal"},
        {"q1,q2,q3,q4,q5,q6\n0,0,0,0,0,1e999\n", "q.csv:2: q6 '1e999' is out of range"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        write_file(tmp("q.csv"), bad[k].text);
        run_result r = run(AXYB_PREDICT_BIN, "--model", "puma560", tmp("q.csv"), NULL);
        expect(&r, 2, bad[k].err);
        assert_string_equal(r.out, ""); /* nothing half-printed */
        run_free(&r);
    }
    write_file(tmp("q.csv"), "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n");
    write_file(tmp("cal.json"), "{\"tool_in_flange\": {\n  \"matrix\": 3}\n");
    run_result r = run(AXYB_PREDICT_BIN, "--model", "puma560", "--calibration", tmp("cal.json"),
                       tmp("q.csv"), NULL);
    expect(&r, 2, "cal.json");
    run_free(&r);
    r = run(AXYB_PREDICT_BIN, "--model", "puma560", "--calibration", tmp("none.json"), tmp("q.csv"),
            NULL);
    expect(&r, 2, "none.json: cannot read");
    run_free(&r);
    /* A joint outside the model's limits: computed, noted with its line. */
    write_file(tmp("q.csv"), "q1,q2,q3,q4,q5,q6,q7\n0,0,0,0,0,0,0\n");
    r = run(AXYB_PREDICT_BIN, "--model", "panda", tmp("q.csv"), NULL);
    expect(&r, 0, "q.csv:2: note: q4 = 0 is outside the model's limits");
    run_free(&r);
}

/* axyb-solve takes the same model options: a URDF model with a tip link and metres. */
static void solve_with_urdf(void **state)
{
    (void)state;
    /* Tracker poses made here: A = BASE FK(q) TOOL with FK from UR's table, BASE a pure shift,
     * TOOL a shift; axyb-solve must give them back. */
    FILE *f = fopen(tmp("cell.csv"), "w");
    assert_non_null(f);
    fprintf(f, "a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz,q1,q2,q3,q4,q5,q6\n");
    uint64_t s = 99;
    for (int i = 0; i < 20; i++) {
        double q[6];
        for (int j = 0; j < 6; j++) {
            s = s * 6364136223846793005ull + 1442695040888963407ull;
            q[j] = ((double)(s >> 11) / 9007199254740992.0 - 0.5) * 3.0;
        }
        mat4 T = {{1, 0, 0, 1.0}, {0, 1, 0, -0.5}, {0, 0, 1, 0.25}, {0, 0, 0, 1}};
        dh(T, q[0], 0.1625, 0, M_PI / 2);
        dh(T, q[1], 0, -0.425, 0);
        dh(T, q[2], 0, -0.3922, 0);
        dh(T, q[3], 0.1333, 0, M_PI / 2);
        dh(T, q[4], 0.0997, 0, -M_PI / 2);
        dh(T, q[5], 0.0996, 0, 0);
        mat4 tool = {{1, 0, 0, 0.01}, {0, 1, 0, 0.02}, {0, 0, 1, 0.1}, {0, 0, 0, 1}};
        mat_mul(T, tool);
        double qt[4];
        quat(T, qt);
        fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", T[0][3], T[1][3], T[2][3], qt[0],
                qt[1], qt[2], qt[3]);
        for (int j = 0; j < 6; j++)
            fprintf(f, ",%.17g", q[j]);
        fprintf(f, "\n");
    }
    assert_int_equal(fclose(f), 0);
    run_result r =
        run(AXYB_SOLVE_BIN, "--method", "zhuang", "--model", MODELS "ur5e_like.urdf", "--base-link",
            "base_link", "--tip-link", "tool0", "--length-unit", "m", tmp("cell.csv"), NULL);
    expect(&r, 0, NULL);
    /* base_in_world's translation, then tool_in_flange's. */
    const char *b = strstr(r.out, "\"base_in_world\"");
    assert_non_null(b);
    const char *t = strstr(b, "\"translation\"");
    assert_non_null(t);
    double v[3];
    assert_int_equal(sscanf(strchr(t, '[') + 1, " %lf , %lf , %lf", &v[0], &v[1], &v[2]), 3);
    assert_true(fabs(v[0] - 1.0) < 1e-9 && fabs(v[1] + 0.5) < 1e-9 && fabs(v[2] - 0.25) < 1e-9);
    run_free(&r);
    /* The built-in ur5e scaled to metres gives the same BASE. */
    r = run(AXYB_SOLVE_BIN, "--method", "zhuang", "--model", "ur5e", "--length-unit", "m",
            tmp("cell.csv"), NULL);
    expect(&r, 0, NULL);
    b = strstr(r.out, "\"base_in_world\"");
    t = strstr(b, "\"translation\"");
    assert_int_equal(sscanf(strchr(t, '[') + 1, " %lf , %lf , %lf", &v[0], &v[1], &v[2]), 3);
    assert_true(fabs(v[0] - 1.0) < 1e-9 && fabs(v[1] + 0.5) < 1e-9 && fabs(v[2] - 0.25) < 1e-9);
    run_free(&r);
    r = run(AXYB_SOLVE_BIN, "--model", MODELS "ur5e_like.urdf", tmp("cell.csv"), NULL);
    expect(&r, 2, "--tip-link");
    run_free(&r);
}

/* a = a * Ry(beta). */
static void rot_y(mat4 T, double b)
{
    mat4 m = {{cos(b), 0, sin(b), 0}, {0, 1, 0, 0}, {-sin(b), 0, cos(b), 0}, {0, 0, 0, 1}};
    mat_mul(T, m);
}

static void json_mat4(json_t *root, const char *key, mat4 T)
{
    json_t *m = json_object_get(json_object_get(root, key), "matrix");
    assert_true(json_array_size(m) == 4);
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            T[i][j] = json_number_value(json_array_get(json_array_get(m, (size_t)i), (size_t)j));
}

/* The q1..q6 of each data row of the example file; returns the count. */
static int read_joint_rows(const char *path, double (*q)[6], int max)
{
    char *csv = slurp(path);
    int n = 0;
    for (char *line = strtok(csv, "\n"); line != NULL && n < max; line = strtok(NULL, "\n")) {
        if (line[0] == '#' || strncmp(line, "a_tx", 4) == 0)
            continue;
        char *s = line, *end;
        for (int k = 0; k < 13; k++) {
            const double v = strtod(s, &end);
            assert_true(end != s);
            if (k >= 7)
                q[n][k - 7] = v;
            s = end + 1;
        }
        n++;
    }
    free(csv);
    return n;
}

/* Largest position error of predicted poses against the actual robot's. */
static double worst_position(const double (*p)[7], const mat4 *truth, int n)
{
    double worst = 0;
    for (int i = 0; i < n; i++) {
        const double dx = p[i][0] - truth[i][0][3], dy = p[i][1] - truth[i][1][3],
                     dz = p[i][2] - truth[i][2][3];
        worst = fmax(worst, sqrt(dx * dx + dy * dy + dz * dz));
    }
    return worst;
}

/* A kinematic calibration (axyb-solve --kinematics) carries the robot's calibrated geometry:
 * with the nominal model, axyb-predict applies it (noted), and predicts what the calibrated
 * model written with it predicts - two separate paths to the same geometry - and the actual
 * robot's poses to the noise's level; the same BASE and TOOL with the nominal geometry (the
 * block removed) are a millimetre off. A model the calibration is not of is refused. */
static void kinematic_calibration(void **state)
{
    (void)state;
    const char *data = EXAMPLES "puma-kinematic.csv";
    run_result r = run(AXYB_SOLVE_BIN, "--model", "puma560", "--kinematics", "--write-model",
                       tmp("kin.ini"), data, NULL);
    expect(&r, 0, NULL);
    write_file(tmp("kin.json"), r.out);
    /* The same file without its kinematics block: BASE/TOOL as if of the nominal model. */
    char *k = strstr(r.out, "\"kinematics\"");
    assert_non_null(k);
    memcpy(k, "\"kinematicz\"", 12);
    write_file(tmp("kin-bare.json"), r.out);
    run_free(&r);

    /* The actual robot: [theta, d, alpha, a, beta] per joint, BASE and TOOL. */
    json_error_t jerr;
    json_t *truth = json_load_file(EXAMPLES "puma-kinematic-truth.json", 0, &jerr);
    assert_non_null(truth);
    mat4 base, tool;
    json_mat4(truth, "base_in_world", base);
    json_mat4(truth, "tool_in_flange", tool);
    json_t *joints = json_object_get(truth, "joints");
    assert_int_equal(json_array_size(joints), 6);
    static double q[128][6];
    static mat4 actual[128];
    const int n = read_joint_rows(data, q, 128);
    assert_true(n >= 50);
    for (int i = 0; i < n; i++) {
        memcpy(actual[i], base, sizeof(mat4));
        for (size_t j = 0; j < 6; j++) {
            json_t *row = json_array_get(joints, j);
            double v[5];
            for (size_t c = 0; c < 5; c++)
                v[c] = json_number_value(json_array_get(row, c));
            dh(actual[i], q[i][j] + v[0], v[1], v[3], v[2]);
            rot_y(actual[i], v[4]);
        }
        mat_mul(actual[i], tool);
    }
    json_decref(truth);

    static double applied[128][7], written[128][7], bare[128][7];
    r = run(AXYB_PREDICT_BIN, "--model", "puma560", "--calibration", tmp("kin.json"), data, NULL);
    expect(&r, 0, "kinematic calibration: its robot geometry applied to puma560");
    assert_int_equal(read_poses(r.out, applied, 128), n);
    run_free(&r);
    r = run(AXYB_PREDICT_BIN, "--model", tmp("kin.ini"), "--calibration", tmp("kin.json"), data,
            NULL);
    expect(&r, 0, NULL);
    assert_null(strstr(r.err, "applied")); /* already the calibrated model */
    assert_int_equal(read_poses(r.out, written, 128), n);
    run_free(&r);
    r = run(AXYB_PREDICT_BIN, "--model", "puma560", "--calibration", tmp("kin-bare.json"), data,
            NULL);
    expect(&r, 0, NULL);
    assert_int_equal(read_poses(r.out, bare, 128), n);
    run_free(&r);
    for (int i = 0; i < n; i++)
        for (int c = 0; c < 7; c++)
            assert_true(fabs(applied[i][c] - written[i][c]) <=
                        1e-9 * fmax(1.0, fabs(written[i][c])));
    const double e_applied = worst_position(applied, actual, n);
    const double e_bare = worst_position(bare, actual, n);
    print_message("worst position error vs the actual robot: %.4f mm with the calibrated geometry, "
                  "%.4f mm with the nominal one\n",
                  e_applied, e_bare);
    assert_true(e_applied < 0.1);
    assert_true(e_bare > 0.5);

    /* Another model, or the same in another length unit: refused, naming a parameter. */
    r = run(AXYB_PREDICT_BIN, "--model", "ur5e", "--calibration", tmp("kin.json"), data, NULL);
    expect(&r, 2, "a kinematic calibration of another model");
    assert_string_equal(r.out, "");
    run_free(&r);
    r = run(AXYB_PREDICT_BIN, "--model", "puma560", "--length-unit", "m", "--calibration",
            tmp("kin.json"), data, NULL);
    expect(&r, 2, "of joint");
    run_free(&r);
    /* A malformed block names what is wrong. */
    char *text = slurp(tmp("kin.json"));
    char *e = strstr(text, "\"estimate\"");
    assert_non_null(e);
    memcpy(e, "\"estimatz\"", 10);
    write_file(tmp("kin-broken.json"), text);
    free(text);
    r = run(AXYB_PREDICT_BIN, "--model", "puma560", "--calibration", tmp("kin-broken.json"), data,
            NULL);
    expect(&r, 2, "kinematics.parameters[0]");
    run_free(&r);
}

/* The same for a URDF robot: noise-free poses of a UR5e whose DH table is off by up to
 * 0.5 mm / 0.05 deg (multiplied out here), calibrated from the nominal ur5e_like.urdf. The
 * geometry applied by axyb-predict (rotation corrections as Exp(r) R) and the URDF axyb-solve
 * writes (joint origins in xyz/rpy) predict the same poses, and the actual robot's. */
static void kinematic_calibration_urdf(void **state)
{
    (void)state;
    static const double nominal[6][4] = {{0.1625, 0, M_PI / 2},  {0, -0.425, 0},
                                         {0, -0.3922, 0},        {0.1333, 0, M_PI / 2},
                                         {0.0997, 0, -M_PI / 2}, {0.0996, 0, 0}};
    static const double err[6][4] = {{3e-4, -2e-4, 5e-4, 8e-4}, {-4e-4, 3e-4, -6e-4, -5e-4},
                                     {2e-4, 5e-4, 7e-4, 3e-4},  {-3e-4, -4e-4, -8e-4, 6e-4},
                                     {5e-4, 2e-4, 4e-4, -7e-4}, {-2e-4, -3e-4, -5e-4, 4e-4}};
    enum { N = 60 };
    static mat4 actual[N];
    FILE *f = fopen(tmp("cell.csv"), "w");
    assert_non_null(f);
    fprintf(f, "a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz,q1,q2,q3,q4,q5,q6\n");
    uint64_t s = 7;
    for (int i = 0; i < N; i++) {
        double q[6];
        for (int j = 0; j < 6; j++) {
            s = s * 6364136223846793005ull + 1442695040888963407ull;
            q[j] = ((double)(s >> 11) / 9007199254740992.0 - 0.5) * 3.0;
        }
        /* err: d, a (m), alpha, theta (rad) */
        mat4 T = {{0, -1, 0, 1.0}, {1, 0, 0, -0.5}, {0, 0, 1, 0.25}, {0, 0, 0, 1}};
        for (int j = 0; j < 6; j++)
            dh(T, q[j] + err[j][3], nominal[j][0] + err[j][0], nominal[j][1] + err[j][1],
               nominal[j][2] + err[j][2]);
        mat4 tool = {{1, 0, 0, 0.01}, {0, 0, -1, 0.02}, {0, 1, 0, 0.1}, {0, 0, 0, 1}};
        mat_mul(T, tool);
        memcpy(actual[i], T, sizeof(mat4));
        double qt[4];
        quat(T, qt);
        fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", T[0][3], T[1][3], T[2][3], qt[0],
                qt[1], qt[2], qt[3]);
        for (int j = 0; j < 6; j++)
            fprintf(f, ",%.17g", q[j]);
        fprintf(f, "\n");
    }
    assert_int_equal(fclose(f), 0);
    const char *urdf = MODELS "ur5e_like.urdf";
    run_result r = run(AXYB_SOLVE_BIN, "--model", urdf, "--base-link", "base_link", "--tip-link",
                       "tool0", "--length-unit", "m", "--kinematics", "--write-model",
                       tmp("kin.urdf"), tmp("cell.csv"), NULL);
    expect(&r, 0, NULL);
    write_file(tmp("kin.json"), r.out);
    run_free(&r);
    static double applied[N][7], written[N][7];
    r = run(AXYB_PREDICT_BIN, "--model", urdf, "--base-link", "base_link", "--tip-link", "tool0",
            "--length-unit", "m", "--calibration", tmp("kin.json"), tmp("cell.csv"), NULL);
    expect(&r, 0, "its robot geometry applied");
    assert_int_equal(read_poses(r.out, applied, N), N);
    run_free(&r);
    r = run(AXYB_PREDICT_BIN, "--model", tmp("kin.urdf"), "--base-link", "base_link", "--tip-link",
            "tool0", "--length-unit", "m", "--calibration", tmp("kin.json"), tmp("cell.csv"), NULL);
    expect(&r, 0, NULL);
    assert_null(strstr(r.err, "applied"));
    assert_int_equal(read_poses(r.out, written, N), N);
    run_free(&r);
    for (int i = 0; i < N; i++)
        for (int c = 0; c < 7; c++)
            assert_true(fabs(applied[i][c] - written[i][c]) <= 1e-9);
    const double e = worst_position(applied, actual, N);
    print_message("URDF: worst position error vs the actual robot %.3g m\n", e);
    assert_true(e < 1e-7);
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/axyb-test-predict-XXXXXX");
    return mkdtemp(dir) == NULL ? -1 : 0;
}

static int teardown(void **state)
{
    (void)state;
    static const char *const names[] = {"stdout",        "stderr",          "q.csv",   "ur.csv",
                                        "cal.json",      "cell.csv",        "kin.ini", "kin.json",
                                        "kin-bare.json", "kin-broken.json", "kin.urdf"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i)
        unlink(tmp(names[i]));
    rmdir(dir);
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(help_and_usage),
        cmocka_unit_test(example_truth),
        cmocka_unit_test(fk_alone),
        cmocka_unit_test(urdf_model),
        cmocka_unit_test(bad_input),
        cmocka_unit_test(solve_with_urdf),
        cmocka_unit_test(kinematic_calibration),
        cmocka_unit_test(kinematic_calibration_urdf),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
