/* bench_guidance: figures for axybd's live guidance (issue 12), from the daemon's own modules
 * (policy.c solves, guidance.c predicts; no LCM):
 *
 *  1. cost: the time of guidance_update after each pair (what axybd adds per pair on top of the
 *     solve), for m = 3 .. 30 pairs, with the default pool of 500 candidates and workspace sample
 *     of 100 (and a pool of 2000): median and maximum, ms;
 *  2. calibration of the prediction (Monte Carlo): for m pairs at random configurations within
 *     the model's limits, with Gaussian noise on A (left rotation perturbation sigma_rot per
 *     axis, position sigma_pos per axis, the model solve.h's ML assumes), solved with method
 *     auto (noise estimated from the data, as axybd does), the guidance's predicted RMS
 *     tool-point error against the actual one (the calibrated BASE FK(q) TOOL's origin against
 *     the truth's, RMS over an independent workspace sample within the limits). The ratio
 *     sqrt(mean actual^2) / sqrt(mean predicted^2) over the trials should be 0.8 .. 1.25 for the
 *     stopping rule (target_std_pos) to be trusted.
 *
 * Usage: bench_guidance [--trials N] [--model NAME]   (defaults: 200 trials, ur5e). Prints only. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "axyb/axyb.h"
#include "axyb/plan.h"
#include "config.h"
#include "guidance.h"
#include "policy.h"
#include "store.h"

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

/* splitmix64 + Box-Muller: deterministic Gaussian noise. */
static uint64_t rng_state = 0x1234567u;
static double unit(void)
{
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return ((double)(z >> 11) + 0.5) / 9007199254740992.0;
}
static double gauss(void)
{
    return sqrt(-2 * log(unit())) * cos(2 * M_PI * unit());
}

typedef struct cell {
    axyb_robot_model model;
    axyb_transform base, tool;
    double sigma_rot, sigma_pos;
} cell;

static void truth(cell *c)
{
    const double ab[3] = {0.3, -0.5, 0.8}, at[3] = {0.9, 0.2, -0.4};
    double ub[3], ut[3], nb = 0, nt = 0;
    for (int i = 0; i < 3; i++) {
        nb += ab[i] * ab[i];
        nt += at[i] * at[i];
    }
    for (int i = 0; i < 3; i++) {
        ub[i] = ab[i] / sqrt(nb);
        ut[i] = at[i] / sqrt(nt);
    }
    axyb_rotation_from_axis_angle(ub, 2.1, c->base.R);
    c->base.t[0] = -850;
    c->base.t[1] = 420;
    c->base.t[2] = 310;
    axyb_rotation_from_axis_angle(ut, 0.6, c->tool.R);
    c->tool.t[0] = 20;
    c->tool.t[1] = -15;
    c->tool.t[2] = 140;
}

/* A station at q: A = BASE FK(q) TOOL with noise, as axybd's station detector would average it. */
static void station_at(const cell *c, const double *q, station_pair *sp)
{
    memset(sp, 0, sizeof *sp);
    axyb_transform B, t1, A;
    axyb_error e;
    axyb_fk(&c->model, q, (size_t)c->model.joints, &B, &e);
    axyb_transform_compose(&c->base, &B, &t1);
    axyb_transform_compose(&t1, &c->tool, &A);
    double w[3] = {gauss() * c->sigma_rot, gauss() * c->sigma_rot, gauss() * c->sigma_rot}, dR[9],
           R[9];
    axyb_rotation_exp(w, dR);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            R[3 * i + j] = 0;
            for (int k = 0; k < 3; k++)
                R[3 * i + j] += dR[3 * i + k] * A.R[3 * k + j];
        }
    axyb_quat qu;
    axyb_quat_from_matrix(R, &qu);
    if (qu.w < 0) {
        qu.w = -qu.w;
        qu.x = -qu.x;
        qu.y = -qu.y;
        qu.z = -qu.z;
    }
    sp->orientation[0] = qu.w;
    sp->orientation[1] = qu.x;
    sp->orientation[2] = qu.y;
    sp->orientation[3] = qu.z;
    for (int i = 0; i < 3; i++)
        sp->position[i] = A.t[i] + gauss() * c->sigma_pos;
    sp->num_joints = c->model.joints;
    memcpy(sp->q, q, (size_t)c->model.joints * sizeof *q);
    sp->joint_samples = sp->tracker_samples = sp->tracker_visible = 1;
    sp->error_rms = -1;
}

/* This thread's CPU time: on the shared machine the wall clock also counts other processes. */
static double cpu_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int setup(const char *model, int pool, config *cfg, policy **pol, guidance **g)
{
    config_default(cfg);
    axyb_error e;
    if (axyb_model_builtin(model, &cfg->model, &e) != AXYB_OK) {
        fprintf(stderr, "bench_guidance: %s\n", e.message);
        return -1;
    }
    cfg->guidance_samples = pool;
    char err[512];
    *pol = policy_create();
    *g = guidance_create();
    if (policy_configure(*pol, cfg, err, sizeof err) != 0 ||
        guidance_configure(*g, cfg, err, sizeof err) != 0) {
        fprintf(stderr, "bench_guidance: %s\n", err);
        return -1;
    }
    return 0;
}

static void bench_cost(const char *model, int pool)
{
    config *cfg = malloc(sizeof *cfg);
    policy *pol;
    guidance *g;
    if (cfg == NULL || setup(model, pool, cfg, &pol, &g) != 0)
        exit(1);
    cell c = {cfg->model, {{0}, {0}}, {{0}, {0}}, 0.01 * M_PI / 180, 0.05};
    truth(&c);
    enum { M = 30, REPS = 5 };
    double *q = malloc(M * (size_t)c.model.joints * sizeof *q);
    axyb_error e;
    axyb_plan_sample(&c.model, 77, M, q, &e);
    double t_guide[M * REPS], t_solve[M * REPS], c_guide[M * REPS];
    int n = 0;
    for (int rep = 0; rep < REPS; rep++) {
        store *st = store_create("/nonexistent-bench-guidance", 1000);
        for (int k = 0; k < M; k++) {
            station_pair sp;
            station_at(&c, q + (size_t)k * c.model.joints, &sp);
            store_add(st, &sp);
            char msg[512];
            double t0 = now_ms();
            policy_run(pol, st, msg, sizeof msg);
            double t1 = now_ms(), c1 = cpu_ms();
            policy_result r;
            policy_get_result(pol, &r);
            guidance_report gr;
            guidance_update(g, &r, st, &gr);
            double t2 = now_ms(), c2 = cpu_ms();
            if (k >= 2) {
                t_solve[n] = t1 - t0;
                c_guide[n] = c2 - c1;
                t_guide[n++] = t2 - t1;
            }
        }
        store_destroy(st);
    }
    qsort(t_guide, (size_t)n, sizeof *t_guide, cmp_double);
    qsort(t_solve, (size_t)n, sizeof *t_solve, cmp_double);
    qsort(c_guide, (size_t)n, sizeof *c_guide, cmp_double);
    printf("cost  %-8s pool %5d, workspace %d: guidance_update CPU median %.3f ms, p90 %.3f, max "
           "%.3f; wall median %.3f ms, p90 %.3f, max %.3f (the solve: wall median %.3f ms); "
           "m = 3..%d, %d runs\n",
           model, pool, cfg->guidance_workspace_samples, c_guide[n / 2], c_guide[n * 9 / 10],
           c_guide[n - 1], t_guide[n / 2], t_guide[n * 9 / 10], t_guide[n - 1], t_solve[n / 2], M,
           REPS);
    free(q);
    policy_destroy(pol);
    guidance_destroy(g);
    free(cfg);
}

static void bench_mc(const char *model, int m, int trials)
{
    config *cfg = malloc(sizeof *cfg);
    policy *pol;
    guidance *g;
    if (cfg == NULL || setup(model, 500, cfg, &pol, &g) != 0)
        exit(1);
    cell c = {cfg->model, {{0}, {0}}, {{0}, {0}}, 0.01 * M_PI / 180, 0.05};
    truth(&c);
    const size_t nj = (size_t)c.model.joints, nw = 200;
    double *ws = malloc(nw * nj * sizeof *ws), *q = malloc((size_t)m * nj * sizeof *q);
    axyb_error e;
    axyb_plan_sample(&c.model, 4242, nw, ws, &e); /* independent of the guidance's own sample */
    double sum_act = 0, sum_pred = 0, sum_act_max = 0, sum_pred_max = 0;
    int used = 0, below = 0;
    for (int t = 0; t < trials; t++) {
        axyb_plan_sample(&c.model, 1000 + (uint64_t)t, (size_t)m, q, &e);
        store *st = store_create("/nonexistent-bench-guidance", 1000);
        for (int k = 0; k < m; k++) {
            station_pair sp;
            station_at(&c, q + (size_t)k * nj, &sp);
            store_add(st, &sp);
        }
        char msg[512];
        policy_outcome o = policy_run(pol, st, msg, sizeof msg);
        policy_result r;
        policy_get_result(pol, &r);
        guidance_report gr;
        guidance_update(g, &r, st, &gr);
        store_destroy(st);
        if (o != POLICY_SOLVED || !gr.have_prediction)
            continue;
        axyb_transform tool;
        axyb_transform_inverse(&r.good->X, &tool);
        double ss = 0, mx = 0;
        for (size_t w = 0; w < nw; w++) {
            axyb_transform B, t1, a_est, a_true;
            axyb_fk(&c.model, ws + w * nj, nj, &B, &e);
            axyb_transform_compose(&r.good->Y, &B, &t1);
            axyb_transform_compose(&t1, &tool, &a_est);
            axyb_transform_compose(&c.base, &B, &t1);
            axyb_transform_compose(&t1, &c.tool, &a_true);
            double d2 = 0;
            for (int i = 0; i < 3; i++)
                d2 += (a_est.t[i] - a_true.t[i]) * (a_est.t[i] - a_true.t[i]);
            ss += d2;
            if (d2 > mx)
                mx = d2;
        }
        double act = sqrt(ss / nw);
        sum_act += act * act;
        sum_pred += gr.std_rms * gr.std_rms;
        sum_act_max += sqrt(mx);
        sum_pred_max += gr.std_max;
        below += act <= gr.std_rms;
        used++;
    }
    printf("mc    %-8s m = %2d: %d trials; actual RMS tool-point error %.5f, predicted %.5f: "
           "ratio actual/predicted %.3f; mean actual max %.5f vs predicted max %.5f; "
           "%.0f %% of trials within the predicted RMS\n",
           model, m, used, sqrt(sum_act / used), sqrt(sum_pred / used),
           sqrt(sum_act / used) / sqrt(sum_pred / used), sum_act_max / used, sum_pred_max / used,
           100.0 * below / used);
    free(ws);
    free(q);
    policy_destroy(pol);
    guidance_destroy(g);
    free(cfg);
}

int main(int argc, char **argv)
{
    int trials = 200;
    const char *model = "ur5e";
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--trials") == 0 && i + 1 < argc)
            trials = atoi(argv[++i]);
        else if (strcmp(argv[i], "--model") == 0 && i + 1 < argc)
            model = argv[++i];
        else {
            fprintf(stderr, "usage: bench_guidance [--trials N] [--model NAME]\n");
            return 2;
        }
    }
    if (trials < 1)
        trials = 1;
    printf("bench_guidance: noise sigma_rot 0.01 deg, sigma_pos 0.05 mm per axis (Gaussian), "
           "method auto (noise estimated)\n");
    bench_cost(model, 500);
    bench_cost(model, 2000);
    const int ms[] = {4, 6, 12, 24};
    for (size_t i = 0; i < sizeof ms / sizeof ms[0]; i++)
        bench_mc(model, ms[i], trials);
    return 0;
}
