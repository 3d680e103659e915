/* bench_solve: in-process time of axyb_solve per method for m = 10, 100, 1000, 10000 pairs,
 * median of repeats, one thread, printed as a table in microseconds.
 *
 * Data: the paper's cell (Table I PUMA 560, BASE/TOOL of eq. (41) orthonormalised), random joint
 * angles, noise level 1 of Table II (uniform +-0.01 deg on the tool's Z-Y-Z Euler angles, +-0.1
 * mm on its position). The time covers everything axyb_solve does: validation of every pair, the
 * uniqueness checks, the method, residuals. The "check" column is axyb_check alone. The ml and
 * auto columns appear when axyb_solve succeeds for them in this build. Times are the calling
 * thread's CPU time (CLOCK_THREAD_CPUTIME_ID), so other load on a shared machine does not count;
 * the load average is printed because hyper-threads and caches still feel it.
 *
 * Usage: bench_solve [--quick] [--m M] [--method NAME]
 *   --quick: fewer repeats; --m: only that size (any m in 3..10000); --method: only that method
 *   (the check column is always printed). The two filters make a profile of one case easy:
 *   perf record build/bench/solve/bench_solve --m 1000 --method shah */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "axyb/axyb.h"

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;

static double uniform(double lo, double hi)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    const double u = (double)((rng_state * 2685821657736338717ull) >> 11) / 9007199254740992.0;
    return lo + (hi - lo) * u;
}

static double now_us(void)
{
    struct timespec ts;
    /* CPU time of this thread: the machine is shared, and wall time would count the time other
     * processes hold the core. */
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec * 1e6 + (double)ts.tv_nsec * 1e-3;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void make_cell(axyb_transform *X, axyb_transform *Y)
{
    static const double base[12] = {-0.99908, -0.03266, 0.02786,  164.226, 0.02737,  0.01553,
                                    0.99950,  301.638,  -0.03308, 0.99935, -0.01462, -962.841};
    static const double tool[12] = {-0.97651, -0.09468, -0.19356, 9.190,   0.06362, -0.98493,
                                    0.16082,  5.397,    -0.20587, 0.14473, 0.96782, 62.628};
    axyb_transform TOOL;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            Y->R[3 * r + c] = base[4 * r + c];
            TOOL.R[3 * r + c] = tool[4 * r + c];
        }
        Y->t[r] = base[4 * r + 3];
        TOOL.t[r] = tool[4 * r + 3];
    }
    axyb_rotation_orthonormalize(Y->R, Y->R, NULL);
    axyb_rotation_orthonormalize(TOOL.R, TOOL.R, NULL);
    axyb_transform_inverse(&TOOL, X);
}

static void make_pairs(const axyb_transform *X, const axyb_transform *Y, axyb_pair *p, size_t m)
{
    axyb_robot_model puma;
    axyb_model_builtin("puma560", &puma, NULL);
    axyb_transform Xi;
    axyb_transform_inverse(X, &Xi);
    const double deg = M_PI / 180.0;
    for (size_t i = 0; i < m; ++i) {
        double q[6], e[3];
        for (int j = 0; j < 6; ++j)
            q[j] = uniform(-2.5, 2.5);
        memset(&p[i], 0, sizeof p[i]);
        axyb_fk(&puma, q, 6, &p[i].B, NULL);
        axyb_transform YB;
        axyb_transform_compose(Y, &p[i].B, &YB);
        axyb_transform_compose(&YB, &Xi, &p[i].A); /* tool in world, noise-free */
        axyb_rotation_to_zyz(p[i].A.R, e);
        for (int k = 0; k < 3; ++k) {
            e[k] += uniform(-0.01, 0.01) * deg;
            p[i].A.t[k] += uniform(-0.1, 0.1);
        }
        axyb_rotation_from_zyz(e, p[i].A.R);
    }
}

int main(int argc, char **argv)
{
    int quick = 0;
    size_t only_m = 0;
    const char *only_method = NULL;
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--quick") == 0) {
            quick = 1;
        } else if (strcmp(argv[i], "--m") == 0 && i + 1 < argc) {
            char *end;
            const unsigned long v = strtoul(argv[++i], &end, 10);
            if (*end != '\0' || v < 3 || v > 10000) {
                fprintf(stderr, "bench_solve: --m wants an integer in 3..10000, not '%s'\n",
                        argv[i]);
                return 2;
            }
            only_m = (size_t)v;
        } else if (strcmp(argv[i], "--method") == 0 && i + 1 < argc) {
            only_method = argv[++i];
        } else {
            printf("usage: bench_solve [--quick] [--m M] [--method NAME]\n"
                   "Median time of axyb_solve per method (us) for m = 10 .. 10000 pairs.\n"
                   "  --quick        fewer repeats\n"
                   "  --m M          only m = M (3..10000)\n"
                   "  --method NAME  only that method (zhuang, shah, li, ml, auto)\n");
            return strcmp(argv[i], "--help") == 0 ? 0 : 2;
        }
    }
    size_t ms[] = {10, 100, 1000, 10000};
    int nsizes = 4;
    if (only_m != 0) {
        ms[0] = only_m;
        nsizes = 1;
    }
    axyb_transform X, Y;
    make_cell(&X, &Y);
    axyb_pair *pairs = calloc(10000, sizeof *pairs);
    axyb_residual *res = calloc(10000, sizeof *res);
    double *t = calloc(4000, sizeof *t);
    if (pairs == NULL || res == NULL || t == NULL)
        return 1;
    make_pairs(&X, &Y, pairs, 10000);

    axyb_method methods[5] = {AXYB_METHOD_ZHUANG, AXYB_METHOD_SHAH, AXYB_METHOD_LI};
    int nm = 3;
    const axyb_method extra[2] = {AXYB_METHOD_ML, AXYB_METHOD_AUTO};
    for (int k = 0; k < 2; ++k) {
        axyb_options o;
        axyb_options_default(&o);
        o.method = extra[k];
        axyb_result r;
        axyb_error e;
        if (axyb_solve(pairs, 10, &o, &r, res, &e) == AXYB_OK)
            methods[nm++] = extra[k];
        else
            printf("# %s not timed: %s\n", axyb_method_name(extra[k]), e.message);
    }
    if (only_method != NULL) {
        axyb_method want;
        axyb_error e;
        if (axyb_method_from_name(only_method, &want, &e) != AXYB_OK) {
            fprintf(stderr, "bench_solve: %s\n", e.message);
            return 2;
        }
        int found = 0;
        for (int k = 0; k < nm; ++k)
            if (methods[k] == want)
                found = 1;
        if (!found) {
            fprintf(stderr, "bench_solve: method %s is not timed in this build\n", only_method);
            return 2;
        }
        methods[0] = want;
        nm = 1;
    }
    printf("# axyb_solve median time in microseconds (one thread); check = axyb_check alone\n");
    printf("# data: Table I PUMA, eq. (41) BASE/TOOL, Table II noise level 1\n");
    FILE *la = fopen("/proc/loadavg", "r");
    char line[64] = "";
    if (la != NULL) {
        if (fgets(line, sizeof line, la) != NULL)
            printf("# load average: %s", line);
        fclose(la);
    }
    printf("%8s %10s", "m", "check");
    for (int k = 0; k < nm; ++k)
        printf(" %10s", axyb_method_name(methods[k]));
    printf("\n");
    for (int s = 0; s < nsizes; ++s) {
        const size_t m = ms[s];
        int reps = m <= 10 ? 2001 : m <= 100 ? 1001 : m <= 1000 ? 301 : 31;
        if (quick)
            reps = reps / 10 + 1;
        printf("%8zu", m);
        for (int k = -1; k < nm; ++k) {
            axyb_options o;
            axyb_options_default(&o);
            int n = reps;
            if (k >= 0) {
                o.method = methods[k];
                if (o.method == AXYB_METHOD_ML || o.method == AXYB_METHOD_AUTO)
                    n = reps / 10 + 1; /* iterative: slower */
            }
            int ok = 1;
            for (int r = 0; r < n; ++r) {
                axyb_result out;
                axyb_diagnostics d;
                axyb_error e;
                const double t0 = now_us();
                const axyb_status st = k < 0 ? axyb_check(pairs, m, AXYB_ROT_TOL, &d, &e)
                                             : axyb_solve(pairs, m, &o, &out, res, &e);
                t[r] = now_us() - t0;
                if (st != AXYB_OK) {
                    fprintf(stderr, "m=%zu %s: %s\n", m,
                            k < 0 ? "check" : axyb_method_name(o.method), e.message);
                    ok = 0;
                    break;
                }
            }
            qsort(t, (size_t)n, sizeof *t, cmp_double);
            if (ok)
                printf(" %10.1f", t[n / 2]);
            else
                printf(" %10s", "error");
            fflush(stdout);
        }
        printf("\n");
    }
    free(pairs);
    free(res);
    free(t);
    return 0;
}
