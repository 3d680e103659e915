/* bench_refine: time of the ml refinement + covariance (issue 3 targets: m = 10 <= 50 us,
 * m = 1000 <= 1 ms on one core), and of complete auto solves for comparison.
 *
 * Data: the paper's study cell (PUMA 560, eq. (41)), Table II noise level 1. "refine" is
 * axyb_refine_from started at the linear estimate auto picks (robust classification, variance
 * components, LM, covariance); "auto" is axyb_solve with the default options (three linear starts
 * + refine). Pinned to one core, single-threaded; each figure is the median over rounds of the
 * thread CPU time per call (CPU time, not wall time: the build machines are shared). */
#include <math.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "refine.h"
#include "study_sim.h"

static double now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef struct job {
    const axyb_pair *pairs;
    size_t m;
    axyb_options opt;
    const axyb_transform *X0, *Y0; /* NULL: axyb_solve */
    int iterations;
} job;

static int run(job *j)
{
    axyb_result res;
    axyb_error err;
    axyb_status st;
    memset(&res, 0, sizeof res);
    if (j->X0 != NULL)
        st = axyb_refine_from(j->pairs, j->m, &j->opt, j->X0, j->Y0, &res, NULL, &err);
    else
        st = axyb_solve(j->pairs, j->m, &j->opt, &res, NULL, &err);
    if (st != AXYB_OK) {
        fprintf(stderr, "bench_refine: %s\n", err.message);
        return -1;
    }
    j->iterations = res.iterations;
    return 0;
}

/* Median time of one call (us) over `rounds` rounds, each timing `inner` calls. */
static double time_job(job *j, int rounds, int inner)
{
    double *t = malloc(sizeof(double) * (size_t)rounds);
    if (t == NULL)
        return NAN;
    if (run(j) != 0) { /* warm-up and error check */
        free(t);
        return NAN;
    }
    for (int r = 0; r < rounds; ++r) {
        const double t0 = now_us();
        for (int k = 0; k < inner; ++k)
            run(j);
        t[r] = (now_us() - t0) / inner;
    }
    qsort(t, (size_t)rounds, sizeof *t, cmp_double);
    const double med = t[rounds / 2];
    free(t);
    return med;
}

int main(int argc, char **argv)
{
    if (argc > 1) {
        fprintf(strcmp(argv[1], "--help") ? stderr : stdout,
                "usage: bench_refine\n"
                "  Times ml refinement + covariance from the start auto picks and complete auto\n"
                "  solves at m = 10 and m = 1000 (paper study cell, noise level 1), pinned to\n"
                "  one core; medians of repeated runs, thread CPU time in microseconds.\n");
        return strcmp(argv[1], "--help") ? 2 : 0;
    }
    cpu_set_t cpus;
    CPU_ZERO(&cpus);
    CPU_SET(0, &cpus);
    const int pinned = sched_setaffinity(0, sizeof cpus, &cpus) == 0;
    study_rng r;
    study_rng_seed(&r, 7);
    study_cell cell;
    char msg[256];
    if (study_cell_init(&cell, NULL, &r, msg, sizeof msg) != 0) {
        fprintf(stderr, "bench_refine: %s\n", msg);
        return 1;
    }
    study_noise noise;
    study_noise_level(1, &noise);
    printf("bench_refine (%s): median time per call, us\n",
           pinned ? "pinned to cpu 0" : "unpinned");
    printf("%6s  %-48s %10s %6s  %s\n", "m", "what", "time_us", "iters", "target");
    static const size_t ms[2] = {10, 1000};
    for (int mi = 0; mi < 2; ++mi) {
        const size_t m = ms[mi];
        axyb_pair *p = calloc(m, sizeof *p);
        if (p == NULL || study_make_pairs(&cell, &noise, &r, m, p) != 0) {
            fprintf(stderr, "bench_refine: could not make pairs\n");
            return 1;
        }
        job j;
        memset(&j, 0, sizeof j);
        j.pairs = p;
        j.m = m;
        /* The start auto would refine from: its chosen linear method's estimate. */
        axyb_options_default(&j.opt);
        axyb_result start;
        axyb_error err;
        if (axyb_solve(p, m, &j.opt, &start, NULL, &err) != AXYB_OK) {
            fprintf(stderr, "bench_refine: auto: %s\n", err.message);
            return 1;
        }
        j.opt.method = start.initial;
        if (axyb_solve(p, m, &j.opt, &start, NULL, &err) != AXYB_OK) {
            fprintf(stderr, "bench_refine: %s: %s\n", axyb_method_name(j.opt.method), err.message);
            return 1;
        }
        const int rounds = 31, inner = m < 100 ? 200 : 5;
        const char *target = m == 10 ? "<= 50 us" : "<= 1000 us";
        struct {
            const char *what;
            int robust, refine_only, known_sigma;
            axyb_method method;
        } cases[] = {
            {"refine + covariance (robust, sigmas estimated)", 1, 1, 0, AXYB_METHOD_ML},
            {"refine + covariance (robust off)", 0, 1, 0, AXYB_METHOD_ML},
            {"refine + covariance (sigmas given, robust off)", 0, 1, 1, AXYB_METHOD_ML},
            {"axyb_solve auto (3 linear starts + refine)", 1, 0, 0, AXYB_METHOD_AUTO},
            {"axyb_solve zhuang", 1, 0, 0, AXYB_METHOD_ZHUANG},
            {"axyb_solve shah", 1, 0, 0, AXYB_METHOD_SHAH},
            {"axyb_solve li", 1, 0, 0, AXYB_METHOD_LI},
        };
        for (size_t c = 0; c < sizeof cases / sizeof cases[0]; ++c) {
            axyb_options_default(&j.opt);
            j.opt.method = cases[c].method;
            j.opt.robust = cases[c].robust;
            if (cases[c].known_sigma) {
                j.opt.sigma_rot = noise.rot_deg * M_PI / 180.0 / sqrt(3.0);
                j.opt.sigma_pos = noise.pos_mm / sqrt(3.0);
            }
            j.X0 = cases[c].refine_only ? &start.X : NULL;
            j.Y0 = cases[c].refine_only ? &start.Y : NULL;
            const double t = time_job(&j, rounds, inner);
            printf("%6zu  %-48s %10.1f %6d  %s\n", m, cases[c].what, t, j.iterations,
                   cases[c].refine_only ? target : "");
        }
        /* Every 10th pair corrupted by 30 mm and 5 deg: the robust path with the Huber stage,
         * the linear restart on inliers (auto) and the degeneracy check of the inlier set. */
        for (size_t i = 0; i < m; i += 10) {
            const double w[3] = {0, 0, 5.0 * M_PI / 180.0};
            axyb_transform d, a = p[i].A;
            axyb_rotation_exp(w, d.R);
            d.t[0] = d.t[1] = d.t[2] = 0;
            axyb_transform_compose(&d, &a, &p[i].A);
            memcpy(p[i].A.t, a.t, sizeof a.t);
            p[i].A.t[0] += 30.0;
        }
        axyb_options_default(&j.opt);
        if (axyb_solve(p, m, &j.opt, &start, NULL, &err) != AXYB_OK) {
            fprintf(stderr, "bench_refine: auto with outliers: %s\n", err.message);
            return 1;
        }
        const int outliers = start.outliers;
        j.opt.method = start.initial;
        if (axyb_solve(p, m, &j.opt, &start, NULL, &err) != AXYB_OK) {
            fprintf(stderr, "bench_refine: %s: %s\n", axyb_method_name(j.opt.method), err.message);
            return 1;
        }
        axyb_options_default(&j.opt);
        j.opt.method = AXYB_METHOD_ML;
        j.X0 = &start.X;
        j.Y0 = &start.Y;
        double t = time_job(&j, rounds, inner); /* before printf: it sets j.iterations */
        printf("%6zu  %-48s %10.1f %6d  %s (%d of %zu flagged)\n", m,
               "refine + covariance, 10% outliers (robust)", t, j.iterations, target, outliers, m);
        j.opt.method = AXYB_METHOD_AUTO;
        j.X0 = j.Y0 = NULL;
        t = time_job(&j, rounds, inner);
        printf("%6zu  %-48s %10.1f %6d\n", m, "axyb_solve auto, 10% outliers", t, j.iterations);
        free(p);
    }
    return 0;
}
