/* axyb-plan driven as a user drives it: the real binary spawned on temporary files. Checks the
 * output format (header, rows copied verbatim from the candidates, distinct, in a visiting order
 * that no 2-opt move shortens, computed here), the sampled pool against --limits, determinism in
 * --seed, and that bad input names FILE:LINE. */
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

#include "test_spawn.h"

extern char **environ;

#define EXAMPLES AXYB_SOURCE_DIR "/tools/solve/examples/"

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

/* Runs axyb-plan with the arguments (NULL-terminated). */
static run_result run(const char *first, ...)
{
    const char *argv[32] = {AXYB_PLAN_BIN, first};
    int argc = first ? 2 : 1;
    va_list ap;
    va_start(ap, first);
    const char *a;
    while (first && (a = va_arg(ap, const char *)) != NULL && argc < 31)
        argv[argc++] = a;
    va_end(ap);
    argv[argc] = NULL;
    char out_path[128], err_path[128];
    snprintf(out_path, sizeof out_path, "%s/stdout", dir);
    snprintf(err_path, sizeof err_path, "%s/stderr", dir);
    pid_t pid =
        test_spawn_files(AXYB_PLAN_BIN, (char *const *)argv, environ, NULL, out_path, err_path);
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

/* The output's rows after the header q1,...,q6: the lines (copied) and their values. */
#define MAXR 64
typedef struct plan_out {
    int n;
    char line[MAXR][256];
    double q[MAXR][6];
} plan_out;

static void read_out(const char *out, plan_out *p)
{
    assert_true(strncmp(out, "q1,q2,q3,q4,q5,q6\n", 18) == 0);
    const char *s = out + 18;
    p->n = 0;
    while (*s != '\0') {
        assert_true(p->n < MAXR);
        const char *nl = strchr(s, '\n');
        assert_non_null(nl);
        assert_true((size_t)(nl - s) < sizeof p->line[0]);
        memcpy(p->line[p->n], s, (size_t)(nl - s));
        p->line[p->n][nl - s] = '\0';
        char *end;
        const char *f = s;
        for (int k = 0; k < 6; k++) {
            p->q[p->n][k] = strtod(f, &end);
            assert_true(end != f);
            assert_true(*end == (k < 5 ? ',' : '\n'));
            f = end + 1;
        }
        p->n++;
        s = nl + 1;
    }
}

static double dist(const double *a, const double *b)
{
    double s = 0;
    for (int k = 0; k < 6; k++)
        s += (a[k] - b[k]) * (a[k] - b[k]);
    return sqrt(s);
}

/* No 2-opt move (reversing a segment of the open path) shortens the order by more than 1e-9. */
static void assert_two_opt(const plan_out *p)
{
    for (int i = 1; i < p->n; i++)
        for (int j = i + 1; j < p->n; j++) {
            const double before =
                dist(p->q[i - 1], p->q[i]) + (j + 1 < p->n ? dist(p->q[j], p->q[j + 1]) : 0);
            const double after =
                dist(p->q[i - 1], p->q[j]) + (j + 1 < p->n ? dist(p->q[i], p->q[j + 1]) : 0);
            assert_true(after >= before - 1e-9);
        }
}

static void help_and_usage(void **state)
{
    (void)state;
    run_result r = run("--help", NULL);
    expect(&r, 0, NULL);
    assert_non_null(strstr(r.out, "--candidates"));
    assert_non_null(strstr(r.out, "--truth"));
    assert_non_null(strstr(r.out, "--limits"));
    run_free(&r);
    r = run("--version", NULL);
    expect(&r, 0, NULL);
    assert_true(strncmp(r.out, "axyb-plan ", 10) == 0);
    run_free(&r);
    r = run("--count", "12", NULL);
    expect(&r, 64, "--model is required");
    run_free(&r);
    r = run("--model", "ur5e", "--count", "x", NULL);
    expect(&r, 64, "--count 'x'");
    run_free(&r);
    r = run("--model", "ur5e", "--criterion", "a", NULL);
    expect(&r, 64, "--criterion 'a'");
    run_free(&r);
    r = run("--model", "ur5e", "--sigma-rot", "-1", NULL);
    expect(&r, 64, "--sigma-rot");
    run_free(&r);
    r = run("--model", "ur5e", "--bogus", NULL);
    expect(&r, 64, "unknown option '--bogus'");
    run_free(&r);
}

/* A candidate file with an extra column, blanks and over-long numbers: rows come out verbatim. */
static void candidates_verbatim(void **state)
{
    (void)state;
    const char *path = tmp("cand.csv");
    /* 40 configurations spread over the PUMA's joint space, written with odd precision. */
    char text[16384];
    size_t o = (size_t)snprintf(text, sizeof text, "# reachable poses\nid, q1,q2,q3,q4,q5,q6\n");
    uint64_t s = 12345;
    for (int i = 0; i < 40; i++) {
        o += (size_t)snprintf(text + o, sizeof text - o, "%d", i);
        for (int k = 0; k < 6; k++) {
            s = s * 6364136223846793005ull + 1442695040888963407ull;
            const double u = (double)(s >> 11) / 9007199254740992.0;
            o += (size_t)snprintf(text + o, sizeof text - o, ", %.21f", -2.5 + 5 * u);
        }
        o += (size_t)snprintf(text + o, sizeof text - o, "\n");
    }
    write_file(path, text);
    run_result r = run("--model", "puma560", "--candidates", path, "--count", "8", NULL);
    expect(&r, 0, "predicted 1-sigma tool-point position error");
    assert_non_null(strstr(r.err, "8 of 40 candidates"));
    assert_non_null(strstr(r.err, "default BASE/TOOL guess"));
    plan_out p;
    read_out(r.out, &p);
    assert_int_equal(p.n, 8);
    for (int i = 0; i < p.n; i++) {
        /* Each output row is the q fields of one input row as written: ", " -> ",". */
        int found = 0;
        const char *l = text;
        while ((l = strchr(l, '\n')) != NULL) {
            l++;
            const char *c = strchr(l, ',');
            if (c == NULL)
                break;
            char row[256];
            size_t k = 0;
            for (const char *f = c + 1; *f != '\n' && *f != '\0' && k + 1 < sizeof row; f++)
                if (*f != ' ')
                    row[k++] = *f;
            row[k] = '\0';
            if (strcmp(row, p.line[i]) == 0)
                found++;
        }
        assert_int_equal(found, 1);
        for (int j = 0; j < i; j++)
            assert_string_not_equal(p.line[i], p.line[j]);
    }
    assert_two_opt(&p);
    run_free(&r);
    /* The same with the truth of the example cell: no guess note. */
    r = run("--model", "puma560", "--candidates", path, "--count", "8", "--truth",
            EXAMPLES "puma-truth.json", "--criterion", "i", NULL);
    expect(&r, 0, "I-optimal");
    assert_null(strstr(r.err, "guess"));
    read_out(r.out, &p);
    assert_int_equal(p.n, 8);
    run_free(&r);
    /* Not enough candidates for --count. */
    r = run("--model", "puma560", "--candidates", path, "--count", "41", NULL);
    expect(&r, 2, "41 of only 40");
    run_free(&r);
    r = run("--model", "puma560", "--candidates", path, "--count", "2", NULL);
    expect(&r, 3, "at least 3");
    run_free(&r);
}

static void sampled_pool(void **state)
{
    (void)state;
    const char *lim = tmp("limits.csv");
    write_file(lim, "# UR5e, a safe box\nq1,-90,90\n q2 , -120, -60\nq5,10,170\n");
    run_result r = run("--model", "ur5e", "--limits", lim, "--count", "20", "--seed", "7", NULL);
    expect(&r, 0, "20 of 2000 candidates");
    plan_out p;
    read_out(r.out, &p);
    assert_int_equal(p.n, 20);
    const double d = M_PI / 180;
    for (int i = 0; i < p.n; i++) {
        assert_true(p.q[i][0] >= -90 * d && p.q[i][0] <= 90 * d);
        assert_true(p.q[i][1] >= -120 * d && p.q[i][1] <= -60 * d);
        assert_true(p.q[i][4] >= 10 * d && p.q[i][4] <= 170 * d);
        assert_true(fabs(p.q[i][2]) <= 2 * M_PI + 1e-9); /* the model's own limit */
    }
    assert_two_opt(&p);
    char *first = strdup(r.out);
    assert_non_null(first);
    run_free(&r);
    r = run("--model", "ur5e", "--limits", lim, "--count", "20", "--seed", "7", NULL);
    expect(&r, 0, NULL);
    assert_string_equal(r.out, first);
    run_free(&r);
    r = run("--model", "ur5e", "--limits", lim, "--count", "20", "--seed", "8", NULL);
    expect(&r, 0, NULL);
    assert_string_not_equal(r.out, first);
    run_free(&r);
    free(first);
    /* --kinematics runs on the same pool. */
    r = run("--model", "ur5e", "--count", "24", "--kinematics", "--samples", "300", NULL);
    expect(&r, 0, "with the kinematic parameters");
    read_out(r.out, &p);
    assert_int_equal(p.n, 24);
    run_free(&r);
    /* A kinematic plan axyb-solve --kinematics would refuse (fewer residuals than its
     * parameters) is a named degenerate case, not a plan. */
    r = run("--model", "ur5e", "--count", "6", "--kinematics", "--samples", "300", NULL);
    expect(&r, 3, "fewer than axyb_kinematics_solve needs");
    run_free(&r);
}

static void errors_named(void **state)
{
    (void)state;
    /* The PUMA built-in has no joint limits: nothing to sample. */
    run_result r = run("--model", "puma560", NULL);
    expect(&r, 2, "joint 1 has no limits");
    assert_string_equal(r.out, "");
    run_free(&r);
    const char *path = tmp("bad.csv");
    write_file(path, "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n0.1,0.2,x,0,0,0\n");
    r = run("--model", "puma560", "--candidates", path, NULL);
    char want[200];
    snprintf(want, sizeof want, "%s:3: q3 'x' is not a decimal number", path);
    expect(&r, 2, want);
    assert_string_equal(r.out, "");
    run_free(&r);
    write_file(path, "# c\nq1,q2,q4,q5,q6\n");
    r = run("--model", "puma560", "--candidates", path, NULL);
    snprintf(want, sizeof want, "%s:2: the header has no column q3", path);
    expect(&r, 2, want);
    run_free(&r);
    write_file(path, "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,0\n");
    r = run("--model", "puma560", "--candidates", path, NULL);
    snprintf(want, sizeof want, "%s:2: 7 fields, the header has 6", path);
    expect(&r, 2, want);
    run_free(&r);
    r = run("--model", "puma560", "--candidates", tmp("missing.csv"), NULL);
    expect(&r, 2, "cannot read");
    run_free(&r);
    const char *lim = tmp("badlim.csv");
    write_file(lim, "q1,-90,90\n\nq7,0,1\n");
    r = run("--model", "ur5e", "--limits", lim, NULL);
    snprintf(want, sizeof want, "%s:3: 'q7' is not a joint q1..q6", lim);
    expect(&r, 2, want);
    run_free(&r);
    write_file(lim, "q2,10,-10\n");
    r = run("--model", "ur5e", "--limits", lim, NULL);
    snprintf(want, sizeof want, "%s:1: q2: MIN 10 is above MAX -10", lim);
    expect(&r, 2, want);
    run_free(&r);
    write_file(lim, "q2,10\n");
    r = run("--model", "ur5e", "--limits", lim, NULL);
    snprintf(want, sizeof want, "%s:1: expected 'qJ,MIN,MAX'", lim);
    expect(&r, 2, want);
    run_free(&r);
    /* Degenerate pool: only joint 6 moves, all rotations about the flange's axis. */
    write_file(path, "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n0,0,0,0,0,1\n0,0,0,0,0,2\n0,0,0,0,0,3\n");
    r = run("--model", "puma560", "--candidates", path, "--count", "3", NULL);
    expect(&r, 3, "one axis");
    assert_string_equal(r.out, "");
    run_free(&r);
    write_file(path, "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n0,1,0,0,0,1\n0,0,0,0,0,0\n");
    r = run("--model", "puma560", "--candidates", path, "--count", "3", NULL);
    expect(&r, 3, "fewer than 3 candidates with distinct flange rotations");
    run_free(&r);
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/axyb-test-plan-XXXXXX");
    return mkdtemp(dir) == NULL ? -1 : 0;
}

static int teardown(void **state)
{
    (void)state;
    static const char *const names[] = {"stdout",     "stderr",  "cand.csv",
                                        "limits.csv", "bad.csv", "badlim.csv"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        unlink(tmp(names[i]));
    return rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(help_and_usage),
        cmocka_unit_test(candidates_verbatim),
        cmocka_unit_test(sampled_pool),
        cmocka_unit_test(errors_named),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
