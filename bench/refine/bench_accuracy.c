/* bench_accuracy: accuracy of every method on the paper's simulation study (Section IV).
 *
 * Table I PUMA 560, eq. (41) BASE/TOOL, Table II noise levels 1-3 (uniform on the tool pose's
 * Z-Y-Z Euler angles and position), m = 3, 7, 30 calibration poses, 30 validation poses per trial.
 * Prints, per (m, level), the median over trials of the mean validation position error (mm) and
 * orientation error (deg) of each method, then the issue-3 targets as figures (not tests). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "study_sim.h"

static void usage(FILE *f)
{
    fprintf(f, "usage: bench_accuracy [--trials N] [--seed S]\n"
               "  Paper study (Table I robot, eq. (41) BASE/TOOL, Table II noise, 30 validation\n"
               "  poses); m = 3, 7, 30 and noise levels 1-3. Prints median validation errors per\n"
               "  method and the issue-3 accuracy targets. Default 300 trials, seed 1.\n");
}

int main(int argc, char **argv)
{
    int trials = 300;
    unsigned long long seed = 1;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--trials") && i + 1 < argc) {
            trials = atoi(argv[++i]);
        } else if (!strcmp(argv[i], "--seed") && i + 1 < argc) {
            seed = strtoull(argv[++i], NULL, 10);
        } else if (!strcmp(argv[i], "--help")) {
            usage(stdout);
            return 0;
        } else {
            usage(stderr);
            return 2;
        }
    }
    if (trials < 1) {
        fprintf(stderr, "bench_accuracy: --trials must be >= 1\n");
        return 2;
    }
    static const int ms[3] = {3, 7, 30};
    double med[3][3][STUDY_NMETHODS][2];
    int fails[STUDY_NMETHODS] = {0};
    double *pos = malloc(sizeof(double) * (size_t)trials * STUDY_NMETHODS);
    double *rot = malloc(sizeof(double) * (size_t)trials * STUDY_NMETHODS);
    if (pos == NULL || rot == NULL) {
        fprintf(stderr, "bench_accuracy: out of memory\n");
        return 1;
    }
    study_cell cell;
    char err[256];
    study_rng r;
    study_rng_seed(&r, seed);
    if (study_cell_init(&cell, NULL, &r, err, sizeof err) != 0) {
        fprintf(stderr, "bench_accuracy: %s\n", err);
        return 1;
    }
    printf("paper study: median over %d trials of the mean error over %d validation poses\n",
           trials, STUDY_VALIDATION_POSES);
    printf("position error (mm) / orientation error (deg)\n\n");
    printf("%3s %5s", "m", "noise");
    for (int k = 0; k < STUDY_NMETHODS; ++k)
        printf(" | %-17s", study_method_name((study_method)k));
    printf("\n");
    for (int mi = 0; mi < 3; ++mi) {
        for (int level = 1; level <= 3; ++level) {
            study_noise noise;
            study_noise_level(level, &noise);
            size_t n[STUDY_NMETHODS] = {0};
            for (int t = 0; t < trials; ++t) {
                study_errors e[STUDY_NMETHODS];
                int ok[STUDY_NMETHODS];
                if (study_trial(&cell, &noise, (size_t)ms[mi], &r, e, ok) != 0) {
                    fprintf(stderr, "bench_accuracy: could not generate a trial\n");
                    return 1;
                }
                for (int k = 0; k < STUDY_NMETHODS; ++k) {
                    if (!ok[k]) {
                        ++fails[k];
                        continue;
                    }
                    pos[k * trials + (int)n[k]] = e[k].pos_mm;
                    rot[k * trials + (int)n[k]] = e[k].rot_deg;
                    ++n[k];
                }
            }
            printf("%3d %5d", ms[mi], level);
            for (int k = 0; k < STUDY_NMETHODS; ++k) {
                double q25, q75;
                study_quantiles(pos + k * trials, n[k], &q25, &med[mi][level - 1][k][0], &q75);
                study_quantiles(rot + k * trials, n[k], &q25, &med[mi][level - 1][k][1], &q75);
                printf(" | %7.4f / %7.5f", med[mi][level - 1][k][0], med[mi][level - 1][k][1]);
            }
            printf("\n");
        }
    }
    printf("\nfailed solves:");
    for (int k = 0; k < STUDY_NMETHODS; ++k)
        printf(" %s %d", study_method_name((study_method)k), fails[k]);
    printf("\n\nissue-3 targets (figures, not tests):\n");
    for (int mi = 1; mi < 3; ++mi) {
        for (int level = 1; level <= 3; ++level) {
            const double(*v)[2] = med[mi][level - 1];
            const double ref_p = v[STUDY_ML_REF][0], ref_r = v[STUDY_ML_REF][1];
            const double ap = v[STUDY_AUTO][0], ar = v[STUDY_AUTO][1];
            double best_p = HUGE_VAL, best_r = HUGE_VAL;
            for (int k = STUDY_ZHUANG; k <= STUDY_LI; ++k) {
                best_p = fmin(best_p, v[k][0]);
                best_r = fmin(best_r, v[k][1]);
            }
            const int within = ap <= 1.05 * ref_p && ar <= 1.05 * ref_r;
            const int better = ap < best_p && ar < best_r;
            printf("  m=%-2d level %d: auto/ml-ref position %.3f, orientation %.3f (%s 5%%); "
                   "auto/best-linear position %.3f, orientation %.3f (%s)",
                   ms[mi], level, ap / ref_p, ar / ref_r, within ? "within" : "NOT within",
                   ap / best_p, ar / best_r, better ? "better" : "NOT better");
            if (level == 2)
                printf("; best-linear/auto position %.2fx (%s 2x)", best_p / ap,
                       best_p >= 2.0 * ap ? "meets" : "MISSES");
            printf("\n");
        }
    }
    free(pos);
    free(rot);
    return 0;
}
