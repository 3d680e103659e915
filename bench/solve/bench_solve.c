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
#include "cell.h"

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
