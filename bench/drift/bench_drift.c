/* bench_drift: figures for the drift watch (libaxyb/include/axyb/drift.h, daemon/drift.c).
 *
 * The simulated cell's robot and truth (tools/sim: the PUMA 560, eq. (41)); stations at random
 * joint angles within the simulator's plan ranges; each pair is one averaged station with
 * Gaussian noise of the given sigma per component, in the tracker frame. Per trial: a calibration
 * from --pairs stations (method auto, as axybd), then
 *   - steady: --steady new stations tested against it: the per-station failure rate (target:
 *     alpha) and the alarm rate (--consecutive failures in a row) per 200 stations;
 *   - bumped: the tracker moved by a pure translation of each size in a random direction (BASE'
 *     = D^-1 BASE): stations until --consecutive fail in a row (the alarm), and whether the
 *     explanation names BASE.
 * The calibration is not updated with the passing stations here (axybd re-solves with them).
 * Prints figures; never passes or fails. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "axyb/axyb.h"
#include "axyb/drift.h"
#include "simcell.h"

#define DEG (M_PI / 180.0)

static uint64_t rs = 0x5eedull;
static double uni(void)
{
    rs ^= rs >> 12;
    rs ^= rs << 25;
    rs ^= rs >> 27;
    return (double)((rs * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}
static double gauss(void)
{
    double u = uni(), v = uni();
    if (u < 1e-300)
        u = 1e-300;
    return sqrt(-2 * log(u)) * cos(2 * M_PI * v);
}

static const double lo[6] = {-100, -160, -40, -120, -100, -160};
static const double hi[6] = {100, -20, 140, 120, 100, 160};

/* One station of the cell whose BASE is Y and TOOL is T, with the pair noise sr (rad), sp. */
static void station(const axyb_robot_model *m, const axyb_transform *Y, const axyb_transform *T,
                    double sr, double sp, axyb_pair *p)
{
    double q[6];
    for (int j = 0; j < 6; j++)
        q[j] = DEG * (lo[j] + (hi[j] - lo[j]) * uni());
    axyb_error e;
    axyb_transform YB;
    memset(p, 0, sizeof *p);
    axyb_fk(m, q, 6, &p->B, &e);
    axyb_transform_compose(Y, &p->B, &YB);
    axyb_transform_compose(&YB, T, &p->A);
    double n[3], E[9], R[9];
    for (int i = 0; i < 3; i++)
        n[i] = sr * gauss();
    axyb_rotation_exp(n, E);
    memcpy(R, p->A.R, sizeof R);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            p->A.R[3 * r + c] = 0;
            for (int k = 0; k < 3; k++)
                p->A.R[3 * r + c] += E[3 * r + k] * R[3 * k + c];
        }
    for (int i = 0; i < 3; i++)
        p->A.t[i] += sp * gauss();
}

static int cmp(const void *a, const void *b)
{
    int x = *(const int *)a, y = *(const int *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    int trials = 200, pairs = 12, steady = 200, consecutive = 2;
    double alpha = 0.001;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (strcmp(argv[i], "--trials") == 0)
            trials = atoi(argv[i + 1]);
        else if (strcmp(argv[i], "--pairs") == 0)
            pairs = atoi(argv[i + 1]);
        else if (strcmp(argv[i], "--steady") == 0)
            steady = atoi(argv[i + 1]);
        else if (strcmp(argv[i], "--consecutive") == 0)
            consecutive = atoi(argv[i + 1]);
        else if (strcmp(argv[i], "--alpha") == 0)
            alpha = atof(argv[i + 1]);
        else {
            fprintf(stderr, "usage: bench_drift [--trials N] [--pairs M] [--steady K] "
                            "[--consecutive C] [--alpha A]\n");
            return 2;
        }
    }
    if (trials < 1 || pairs < 3 || pairs > 1000 || steady < 0 || consecutive < 1 ||
        consecutive > 64 || !(alpha > 0 && alpha < 1)) {
        fprintf(stderr, "bench_drift: bad option value\n");
        return 2;
    }
    simcell_config cell;
    simcell_config_default(&cell);
    const axyb_transform *Y = &cell.base_in_world, *T = &cell.tool_in_flange;
    const double sigmas[3][2] = {{0.002, 0.02}, {0.01, 0.1}, {0.03, 0.3}}; /* deg, mm per pair */
    const double bumps[4] = {0.2, 0.5, 1.0, 2.0};
    enum { CAP = 50 };
    setvbuf(stdout, NULL, _IOLBF, 0);
    printf("bench_drift: PUMA 560, eq. (41) truth; calibration from %d pairs (auto); alpha %g per "
           "station, %d in a row = alarm; %d trials per row\n",
           pairs, alpha, consecutive, trials);
    printf("%-16s %-26s %-26s %-26s %-26s %s\n", "pair noise", "bump 0.2 mm", "bump 0.5 mm",
           "bump 1 mm", "bump 2 mm", "steady: fail rate, alarms/200 stations");
    axyb_pair *p = malloc((size_t)(pairs > 64 ? pairs : 64) * sizeof *p);
    int *n_detect = malloc((size_t)trials * sizeof *n_detect);
    for (int s = 0; s < 3; s++) {
        double sr = sigmas[s][0] * DEG, sp = sigmas[s][1];
        char cols[4][64];
        long tested = 0, failed = 0, alarms = 0, windows = 0;
        for (int b = 0; b < 4; b++) {
            int named = 0, never = 0;
            for (int t = 0; t < trials; t++) {
                for (int i = 0; i < pairs; i++)
                    station(&cell.model, Y, T, sr, sp, &p[i]);
                axyb_options o;
                axyb_options_default(&o);
                axyb_result r;
                axyb_error e;
                if (axyb_solve(p, (size_t)pairs, &o, &r, NULL, &e) != AXYB_OK ||
                    !r.has_covariance) {
                    n_detect[t] = CAP + 1;
                    never++;
                    continue;
                }
                axyb_drift_options dopt = {alpha, 0, 0, 3 * (pairs - r.outliers) - 6};
                if (b == 0) { /* the steady stations, once per trial */
                    int run = 0, alarm = 0;
                    for (int k = 0; k < steady; k++) {
                        axyb_pair q;
                        station(&cell.model, Y, T, sr, sp, &q);
                        axyb_drift_test_result dr;
                        axyb_drift_test(&r, &q, &dopt, &dr, &e);
                        tested++;
                        failed += dr.failed;
                        run = dr.failed ? run + 1 : 0;
                        if (run >= consecutive) {
                            alarm++;
                            run = 0;
                        }
                    }
                    alarms += alarm;
                    windows += steady;
                }
                /* Tracker moved by a translation of bumps[b] in a random direction. */
                double dir[3], nn = 0;
                for (int i = 0; i < 3; i++) {
                    dir[i] = gauss();
                    nn += dir[i] * dir[i];
                }
                axyb_transform Yb = *Y;
                for (int i = 0; i < 3; i++)
                    Yb.t[i] -= bumps[b] * dir[i] / sqrt(nn); /* D^-1 BASE, D a translation */
                int run = 0, k = 0;
                axyb_pair fail[64];
                for (k = 1; k <= CAP; k++) {
                    axyb_pair q;
                    station(&cell.model, &Yb, T, sr, sp, &q);
                    axyb_drift_test_result dr;
                    axyb_drift_test(&r, &q, &dopt, &dr, &e);
                    if (dr.failed)
                        fail[run++] = q;
                    else
                        run = 0;
                    if (run >= consecutive)
                        break;
                }
                n_detect[t] = k;
                if (k > CAP) {
                    never++;
                    continue;
                }
                axyb_drift_explanation x;
                if (axyb_drift_explain(&r, fail, (size_t)run, &dopt, &x, &e) == AXYB_OK &&
                    x.side == AXYB_DRIFT_BASE)
                    named++;
            }
            qsort(n_detect, (size_t)trials, sizeof *n_detect, cmp);
            char med[16], p90[16];
            int nm = n_detect[trials / 2], n9 = n_detect[(int)(0.9 * trials)];
            snprintf(med, sizeof med, nm > CAP ? ">%d" : "%d", nm > CAP ? CAP : nm);
            snprintf(p90, sizeof p90, n9 > CAP ? ">%d" : "%d", n9 > CAP ? CAP : n9);
            snprintf(cols[b], sizeof cols[b], "%s/%s det %.0f%% BASE %.0f%%", med, p90,
                     100.0 * (trials - never) / trials,
                     trials > never ? 100.0 * named / (trials - never) : 0.0);
        }
        printf("%5.3g mm %5.3g deg %-26s %-26s %-26s %-26s %.3f %% (of %ld), %.3f\n", sp,
               sigmas[s][0], cols[0], cols[1], cols[2], cols[3], 100.0 * failed / tested, tested,
               windows ? 200.0 * alarms / windows : 0.0);
    }
    printf("bump columns: stations after the bump to the alarm, median/90th percentile (>%d: "
           "not within %d); det: trials alarmed within %d; BASE: of those, the explanation "
           "named BASE\n",
           CAP, CAP, CAP);
    free(p);
    free(n_detect);
    return 0;
}
