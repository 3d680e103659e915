/* axyb-solve --streams and axyb-log2csv, the real binaries (issue 13):
 *  - the committed example streams (tools/solve/examples/make-streams.py, Python, independent of
 *    libaxyb) give the offset and BASE/TOOL they were made with;
 *  - bad files are named FILE:LINE (a time that goes back, a NaN, an unknown column), usage;
 *  - a session published over real LCM (loopback multicast) and recorded by lcm-logger converts
 *    with axyb-log2csv, and axyb-solve --streams recovers the simulated offset from it;
 *  - a committed axybd session (tests/data/moving.lcm: axyb-sim-cell, one clock for both streams)
 *    converts too, and gives an offset of 0 and its recorded truth. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>
#include <jansson.h>
#include <lcm/lcm.h>

#include "test_spawn.h"

#include "axyb_joint_state_t.h"
#include "axyb_tracker_pose_t.h"
#include "streamsim.h"
#include "test_lcm_url.h"

#define PORT 7913

extern char **environ;

typedef struct run {
    int status;
    char *out, *err;
} run;

static char dir[256];

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return strdup("");
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *b = malloc((size_t)n + 1);
    size_t got = fread(b, 1, (size_t)n, f);
    b[got] = '\0';
    fclose(f);
    return b;
}

static const char *path_in(const char *name)
{
    /* A ring the tests never go round within one test case (each uses fewer than 64). */
    static char buf[64][512];
    static int k;
    k = (k + 1) % 64;
    snprintf(buf[k], sizeof buf[k], "%s/%s", dir, name);
    return buf[k];
}

static pid_t spawn(char **argv, const char *out, const char *err)
{
    return test_spawn_files(argv[0], argv, environ, NULL, out, err);
}

/* Runs argv (NULL-terminated) to its end, 60 s at most. */
static run run_argv(char **argv)
{
    run r = {-1, NULL, NULL};
    const char *o = path_in("stdout"), *e = path_in("stderr");
    pid_t pid = spawn(argv, o, e);
    assert_true(pid > 0);
    int st = 0;
    for (int i = 0; i < 6000; ++i) {
        pid_t w = waitpid(pid, &st, WNOHANG);
        if (w == pid)
            break;
        if (i == 5999) {
            kill(pid, SIGKILL);
            waitpid(pid, &st, 0);
            fail_msg("%s did not finish within 60 s", argv[0]);
        }
        usleep(10000);
    }
    r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    r.out = slurp(o);
    r.err = slurp(e);
    return r;
}

static void run_free(run *r)
{
    free(r->out);
    free(r->err);
}

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static double num(const json_t *root, const char *a, const char *b)
{
    const json_t *o = json_object_get(root, a);
    assert_non_null(o);
    const json_t *v = json_object_get(o, b);
    assert_true(json_is_number(v));
    return json_number_value(v);
}

/* Translation of a 4x4 "matrix" under key k of root. */
static void translation(const json_t *root, const char *k, double t[3])
{
    const json_t *m = json_object_get(json_object_get(root, k), "matrix");
    assert_non_null(m);
    for (int i = 0; i < 3; ++i)
        t[i] = json_number_value(json_array_get(json_array_get(m, (size_t)i), 3));
}

static double dist(const double a[3], const double b[3])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

static void example_streams(void **state)
{
    (void)state;
    char *argv[] = {AXYB_SOLVE_BIN,
                    "--model",
                    "puma560",
                    "--streams",
                    AXYB_EXAMPLES "/streams-tracker.csv",
                    AXYB_EXAMPLES "/streams-joints.csv",
                    NULL};
    run r = run_argv(argv);
    if (r.status != 0)
        fail_msg("exit %d: %s", r.status, r.err);
    json_error_t je;
    json_t *out = json_loads(r.out, 0, &je);
    json_t *truth = json_load_file(AXYB_EXAMPLES "/streams-truth.json", 0, &je);
    assert_non_null(out);
    assert_non_null(truth);
    const double late = num(out, "time_offset", "tracker_late_ms");
    const double sd = num(out, "time_offset", "std_ms");
    const double want = num(truth, "time_offset", "tracker_late_ms");
    printf("examples: %.3f +- %.3f ms (made with %.1f)\n", late, sd, want);
    assert_true(sd > 0 && sd < 0.5);
    assert_true(fabs(late - want) < 4 * sd + 0.05);
    double a[3], b[3];
    translation(out, "tool_in_flange", a);
    translation(truth, "tool_in_flange", b);
    assert_true(dist(a, b) < 0.2);
    translation(out, "base_in_world", a);
    translation(truth, "base_in_world", b);
    assert_true(dist(a, b) < 0.2);
    /* The per-pair residuals name tracker lines. */
    const json_t *pp = json_object_get(json_object_get(out, "residuals"), "per_pair");
    assert_true(json_array_size(pp) > 50);
    assert_true(json_integer_value(json_object_get(json_array_get(pp, 0), "line")) >= 6);
    assert_non_null(strstr(r.err, "tracker late by"));
    /* The examples' tracker is periodic with 0.5 ms of jitter: the solve used its clock's
     * stamps, and the residual lines above come from the same selection on them. */
    assert_non_null(strstr(r.err, "stamps: tracker fitted to their clock"));
    /* The default spacing is auto: said on stderr, whatever stride the residuals asked for. */
    assert_non_null(strstr(r.err, "pairs (spacing "));
    const size_t chosen = json_array_size(pp);
    json_decref(out);
    json_decref(truth);
    run_free(&r);

    /* Every sample: the 60 Hz tracker's 360 samples less the dropout's and the edges', at least
     * as many as auto took, the residual lines still of the same pairs. */
    char *argv20[] = {AXYB_SOLVE_BIN,
                      "--model",
                      "puma560",
                      "--pair-spacing-ms",
                      "0",
                      "--streams",
                      AXYB_EXAMPLES "/streams-tracker.csv",
                      AXYB_EXAMPLES "/streams-joints.csv",
                      NULL};
    r = run_argv(argv20);
    if (r.status != 0)
        fail_msg("--pair-spacing-ms 0: exit %d: %s", r.status, r.err);
    assert_non_null(strstr(r.err, "pairs (spacing 0 ms)"));
    out = json_loads(r.out, 0, &je);
    assert_non_null(out);
    pp = json_object_get(json_object_get(out, "residuals"), "per_pair");
    printf("examples: %zu pairs at auto spacing, %zu at every sample\n", chosen,
           json_array_size(pp));
    assert_true(json_array_size(pp) > 300 && json_array_size(pp) >= chosen);
    assert_true(json_integer_value(json_object_get(json_array_get(pp, 1), "line")) >
                json_integer_value(json_object_get(json_array_get(pp, 0), "line")));
    json_decref(out);
    run_free(&r);
}

/* A copy of the example tracker file with line `line` (1-based) replaced. */
static void tracker_with(const char *path, int line, const char *replacement)
{
    char *text = slurp(AXYB_EXAMPLES "/streams-tracker.csv");
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    int ln = 1;
    for (char *p = text; *p;) {
        char *nl = strchr(p, '\n');
        size_t n = nl ? (size_t)(nl - p) : strlen(p);
        if (ln == line)
            fprintf(f, "%s\n", replacement);
        else
            fprintf(f, "%.*s\n", (int)n, p);
        p += n + (nl ? 1 : 0);
        ++ln;
    }
    fclose(f);
    free(text);
}

static void expect_named(char **argv, int status, const char *needle)
{
    run r = run_argv(argv);
    if (r.status != status || strstr(r.err, needle) == NULL)
        fail_msg("want exit %d and \"%s\", got %d: %s", status, needle, r.status, r.err);
    if (status == 2)
        assert_string_equal(r.out, ""); /* nothing on stdout for bad input */
    run_free(&r);
}

static void bad_streams(void **state)
{
    (void)state;
    const char *bad = path_in("bad-tracker.csv");
    char want[600];
    char *argv[] = {AXYB_SOLVE_BIN,
                    "--model",
                    "puma560",
                    "--streams",
                    (char *)bad,
                    AXYB_EXAMPLES "/streams-joints.csv",
                    NULL};
    /* Line 20 stamped before line 19 (a time that goes back). */
    tracker_with(bad, 20,
                 "1700000000000000,454.5,526.8,-99.6,0.843134469,0.205547995,0.115640183,"
                 "0.483220072,1");
    snprintf(want, sizeof want, "%s:20: tracker sample 14: utime", bad);
    expect_named(argv, 2, want);
    /* A NaN. */
    tracker_with(bad, 30, "1700000000500000,nan,526.8,-99.6,1,0,0,0,1");
    snprintf(want, sizeof want, "%s:30: a_tx is NaN", bad);
    expect_named(argv, 2, want);
    /* An unknown column. */
    tracker_with(bad, 5, "utime,a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz,seen");
    snprintf(want, sizeof want, "%s:5: header: unknown column 'seen'", bad);
    expect_named(argv, 2, want);
    /* A joints file with the wrong joint count for the model. */
    write_file(path_in("j.csv"), "utime,q1,q2\n1,0,0\n");
    char *argv2[] = {AXYB_SOLVE_BIN,
                     "--model",
                     "puma560",
                     "--streams",
                     AXYB_EXAMPLES "/streams-tracker.csv",
                     (char *)path_in("j.csv"),
                     NULL};
    snprintf(want, sizeof want, "%s:1: header: column q3 missing", path_in("j.csv"));
    expect_named(argv2, 2, want);
    /* Too short: 3 joint rows. */
    write_file(path_in("j.csv"), "utime,q1,q2,q3,q4,q5,q6\n1,0,0,0,0,0,0\n2,0,0,0,0,0,0\n"
                                 "3,0,0,0,0,0,0\n");
    expect_named(argv2, 3, "too short");
    /* Usage: --streams without --model. */
    char *argv3[] = {AXYB_SOLVE_BIN, "--streams", AXYB_EXAMPLES "/streams-tracker.csv",
                     AXYB_EXAMPLES "/streams-joints.csv", NULL};
    expect_named(argv3, 64, "--streams needs --model");
    char *argv4[] = {AXYB_SOLVE_BIN,
                     "--model",
                     "puma560",
                     "--pair-spacing-ms",
                     "-3",
                     "--streams",
                     AXYB_EXAMPLES "/streams-tracker.csv",
                     AXYB_EXAMPLES "/streams-joints.csv",
                     NULL};
    expect_named(argv4, 64, "--pair-spacing-ms '-3': expected auto or 0-10000 ms");
}

/* Issue 10 item 1 (audit G5): a 1e200 tracker translation was refused only as a pair of the
 * solve, "st.csv + joints.csv: pair 44: A translation x = 1e+200 is too large", without the
 * file line. Now the tracker check refuses it as its sample, at its line; and an input error of
 * the solve naming a pair is given at the pair's tracker line. */
static void huge_stream_sample(void **state)
{
    (void)state;
    char *text = slurp(AXYB_EXAMPLES "/streams-tracker.csv");
    /* Line 40 with a_tx (the second field) set to 1e200. */
    char *p = text;
    for (int ln = 1; ln < 40; ++ln)
        p = strchr(p, '\n') + 1;
    char *c1 = strchr(p, ','), *c2 = strchr(c1 + 1, ','), *nl = strchr(p, '\n');
    char line[400];
    snprintf(line, sizeof line, "%.*s,1e200%.*s", (int)(c1 - p), p, (int)(nl - c2), c2);
    const char *bad = path_in("huge-tracker.csv");
    tracker_with(bad, 40, line);
    char *argv[] = {AXYB_SOLVE_BIN,
                    "--model",
                    "puma560",
                    "--streams",
                    (char *)bad,
                    AXYB_EXAMPLES "/streams-joints.csv",
                    NULL};
    char want[600];
    snprintf(want, sizeof want, "%s:40: tracker sample 34: A translation x = 1e+200 is too large",
             bad);
    expect_named(argv, 2, want);
    /* 1e12 is within the cap: auto sets the pair aside; zhuang's answer is out of scale, an
     * input error of the solve naming its pair, now at that pair's tracker line. */
    snprintf(line, sizeof line, "%.*s,1e12%.*s", (int)(c1 - p), p, (int)(nl - c2), c2);
    tracker_with(bad, 40, line);
    char *argv2[] = {AXYB_SOLVE_BIN,
                     "--model",
                     "puma560",
                     "--method",
                     "zhuang",
                     "--streams",
                     (char *)bad,
                     AXYB_EXAMPLES "/streams-joints.csv",
                     NULL};
    snprintf(want, sizeof want, "%s:40: pair ", bad);
    expect_named(argv2, 2, want);
    expect_named(argv2, 2, "times the data's length scale");
    argv2[4] = "auto";
    expect_named(argv2, 0, "tracker late by");
    free(text);
}

/* Publishes simulated streams on real LCM while lcm-logger records them, converts the log with
 * axyb-log2csv and solves it with axyb-solve --streams. */
static void recorded_log(void **state)
{
    (void)state;
    char url[128];
    test_lcm_url(PORT, url, sizeof url);
    const char *log = path_in("session.lcm");
    char *logger_argv[] = {"/usr/bin/lcm-logger", "--quiet", "--force",   "-c", "AXYB_.*",
                           "--lcm-url",           url,       (char *)log, NULL};
    pid_t logger = spawn(logger_argv, path_in("logger.out"), path_in("logger.err"));
    assert_true(logger > 0);
    lcm_t *lcm = lcm_create(url);
    assert_non_null(lcm);
    usleep(700000); /* let lcm-logger subscribe */

    streamsim_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.seconds = 10.0;
    cfg.tracker_hz = 100.0;
    cfg.joints_hz = 125.0;
    cfg.late_ms = -18.0; /* the tracker early */
    cfg.jitter_ms = 0.5;
    cfg.sigma_pos = 0.05;
    cfg.sigma_rot = 1e-4;
    cfg.dropouts = 1;
    cfg.seed = 77;
    streamsim s;
    assert_int_equal(streamsim_make(&cfg, &s), 0);
    /* In time order of the stamps, as a live cell would publish them; a pause every 10
     * messages keeps loopback multicast from dropping any. */
    size_t it = 0, ij = 0, sent = 0;
    while (it < s.nt || ij < s.nj) {
        const int tracker_next =
            ij >= s.nj || (it < s.nt && s.tracker[it].utime < s.joints[ij].utime);
        if (tracker_next) {
            axyb_tracker_pose_t m;
            memset(&m, 0, sizeof m);
            m.utime = s.tracker[it].utime;
            m.tracker_id = "sim";
            m.target_id = "tool";
            m.frame = (int64_t)it;
            axyb_quat q;
            axyb_quat_from_matrix(s.tracker[it].A.R, &q);
            for (int k = 0; k < 3; ++k)
                m.position[k] = s.tracker[it].A.t[k];
            m.orientation[0] = q.w;
            m.orientation[1] = q.x;
            m.orientation[2] = q.y;
            m.orientation[3] = q.z;
            m.error_rms = -1;
            m.visible = (int8_t)s.tracker[it].visible;
            assert_int_equal(axyb_tracker_pose_t_publish(lcm, "AXYB_TRACKER", &m), 0);
            ++it;
        } else {
            axyb_joint_state_t m;
            memset(&m, 0, sizeof m);
            m.utime = s.joints[ij].utime;
            m.robot_id = "ur5e";
            m.num_joints = 6;
            m.position = s.joints[ij].q;
            assert_int_equal(axyb_joint_state_t_publish(lcm, "AXYB_JOINTS", &m), 0);
            ++ij;
        }
        if (++sent % 10 == 0)
            usleep(2000);
    }
    usleep(500000);
    kill(logger, SIGINT); /* lcm-logger flushes and closes the log on SIGINT */
    int st = 0;
    waitpid(logger, &st, 0);
    lcm_destroy(lcm);

    const char *tcsv = path_in("tracker.csv"), *jcsv = path_in("joints.csv");
    char *conv[] = {AXYB_LOG2CSV_BIN, (char *)log, (char *)tcsv, (char *)jcsv, NULL};
    run r = run_argv(conv);
    if (r.status != 0)
        fail_msg("axyb-log2csv exit %d: %s", r.status, r.err);
    printf("%s", r.err);
    run_free(&r);
    /* Nearly every message arrived, and the dropouts are kept as visible 0. lcm-logger reads
     * through liblcm's own queue, which drops a few percent on a loaded machine even at this
     * pace; the solve below checks what was converted, so 90 % is asked here. */
    char *t = slurp(tcsv);
    size_t rows = 0, invisible = 0;
    for (char *p = t; (p = strchr(p, '\n')) != NULL; ++p) {
        ++rows;
        if (p > t + 2 && p[-1] == '0' && p[-2] == ',')
            ++invisible;
    }
    free(t);
    assert_true(rows >= s.nt * 90 / 100);
    assert_true(invisible >= 10);

    char *solve[] = {AXYB_SOLVE_BIN, "--model",    "ur5e", "--streams",
                     (char *)tcsv,   (char *)jcsv, NULL};
    r = run_argv(solve);
    if (r.status != 0)
        fail_msg("axyb-solve exit %d: %s", r.status, r.err);
    json_error_t je;
    json_t *out = json_loads(r.out, 0, &je);
    assert_non_null(out);
    const double late = num(out, "time_offset", "tracker_late_ms");
    const double sd = num(out, "time_offset", "std_ms");
    printf("recorded log: %.3f +- %.3f ms (simulated %.1f)\n", late, sd, cfg.late_ms);
    assert_true(fabs(late - cfg.late_ms) < 4 * sd + 0.05);
    double a[3];
    translation(out, "base_in_world", a);
    assert_true(dist(a, s.base.t) < 0.3);
    json_decref(out);
    run_free(&r);

    /* Bad input to the converter: not a log. */
    write_file(path_in("not-a-log"), "hello\n");
    char *conv2[] = {AXYB_LOG2CSV_BIN, (char *)path_in("not-a-log"), (char *)tcsv, (char *)jcsv,
                     NULL};
    r = run_argv(conv2);
    assert_int_equal(r.status, 2);
    run_free(&r);
    streamsim_free(&s);
}

static void committed_log(void **state)
{
    (void)state;
    const char *tcsv = path_in("tracker.csv"), *jcsv = path_in("joints.csv");
    char *conv[] = {AXYB_LOG2CSV_BIN, AXYB_DATA "/moving.lcm", (char *)tcsv, (char *)jcsv, NULL};
    run r = run_argv(conv);
    if (r.status != 0)
        fail_msg("axyb-log2csv exit %d: %s", r.status, r.err);
    run_free(&r);
    char *solve[] = {AXYB_SOLVE_BIN, "--model",    "puma560", "--streams",
                     (char *)tcsv,   (char *)jcsv, NULL};
    r = run_argv(solve);
    if (r.status != 0)
        fail_msg("axyb-solve exit %d: %s", r.status, r.err);
    json_error_t je;
    json_t *out = json_loads(r.out, 0, &je);
    json_t *truth = json_load_file(AXYB_DATA "/moving.truth.json", 0, &je);
    assert_non_null(out);
    assert_non_null(truth);
    const double late = num(out, "time_offset", "tracker_late_ms");
    const double sd = num(out, "time_offset", "std_ms");
    printf("tests/data/moving.lcm: %.4f +- %.4f ms (one clock: 0)\n", late, sd);
    assert_true(fabs(late) < 4 * sd + 0.05);
    double a[3], b[3];
    translation(out, "tool_in_flange", a);
    translation(truth, "tool_in_flange", b);
    assert_true(dist(a, b) < 0.1);
    translation(out, "base_in_world", a);
    translation(truth, "base_in_world", b);
    assert_true(dist(a, b) < 0.1);
    json_decref(out);
    json_decref(truth);
    run_free(&r);
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/axyb-test-streams-XXXXXX");
    return mkdtemp(dir) != NULL ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    static const char *names[] = {"stdout",      "stderr",     "bad-tracker.csv", "j.csv",
                                  "session.lcm", "logger.out", "logger.err",      "tracker.csv",
                                  "joints.csv",  "not-a-log"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i)
        unlink(path_in(names[i]));
    rmdir(dir);
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(example_streams),    cmocka_unit_test(bad_streams),
        cmocka_unit_test(huge_stream_sample), cmocka_unit_test(recorded_log),
        cmocka_unit_test(committed_log),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
