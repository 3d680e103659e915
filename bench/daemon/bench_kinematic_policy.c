/* axybd's solve with [solve] kinematics = true (figures, not a test): the time of policy_run -
 * the daemon's BASE/TOOL solve plus its kinematic calibration, exactly the code axybd runs after
 * each pair - at m pairs, and the accuracy of the BASE/TOOL it publishes.
 *
 * The pairs are synthetic stations of a PUMA 560 off its nominal model by Model-3-sized errors
 * (theta, alpha +-0.05 deg, d, a +-0.5 mm per joint, random signs, and a 0.05 deg tilt of axes
 * 2-3), tracker noise of one averaged station (U[-a, a], a = 0.02 mm and 0.002 deg per Euler
 * angle, about Table II level 1 averaged over 25 samples), the policy configured with the
 * nominal puma560.
 *
 * Columns: policy_run's time (median, max over trials), the kinematic solve's share, the mean
 * position and rotation error of the published BASE FK_calibrated(q) TOOL against the true tool
 * at 30 configurations per trial that no pair used, parameters identified.
 *
 * Usage: bench_kinematic_policy [--trials N] [m ...]   (default 5 trials; m = 40 100) */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "axyb/axyb.h"
#include "config.h"
#include "policy.h"
#include "store.h"

#define DEG (M_PI / 180.0)

static uint64_t rng_state = 88172645463325252ull;
static double unit(void) /* U[0, 1) */
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) / 9007199254740992.0;
}
static double sym(void) /* U[-1, 1) */
{
    return 2 * unit() - 1;
}

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static void rot_err(const axyb_transform *a, const axyb_transform *b, double *pos, double *deg)
{
    double dp = 0, tr = 0;
    for (int i = 0; i < 3; i++)
        dp += (a->t[i] - b->t[i]) * (a->t[i] - b->t[i]);
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            tr += a->R[3 * k + i] * b->R[3 * k + i];
    double c = (tr - 1) / 2;
    *pos = sqrt(dp);
    *deg = acos(c > 1 ? 1 : c < -1 ? -1 : c) / DEG;
}

static void euler_zyz(double a, double b, double c, double R[9])
{
    const double ca = cos(a), sa = sin(a), cb = cos(b), sb = sin(b), cc = cos(c), sc = sin(c);
    const double m[9] = {ca * cb * cc - sa * sc,
                         -ca * cb * sc - sa * cc,
                         ca * sb,
                         sa * cb * cc + ca * sc,
                         -sa * cb * sc + ca * cc,
                         sa * sb,
                         -sb * cc,
                         sb * sc,
                         cb};
    memcpy(R, m, sizeof m);
}

int main(int argc, char **argv)
{
    int trials = 5;
    int ms[16], n_m = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--trials") == 0 && i + 1 < argc)
            trials = atoi(argv[++i]);
        else if (n_m < 16)
            ms[n_m++] = atoi(argv[i]);
    }
    if (n_m == 0) {
        ms[n_m++] = 40;
        ms[n_m++] = 100;
    }
    config cfg;
    config_errors errs;
    const char *text = "[solve]\nkinematics = true\nkinematics_min_pairs = 10\nmax_pairs = 10000\n";
    if (config_parse(text, strlen(text), &cfg, &errs) != 0) {
        fprintf(stderr, "config: %s\n", errs.items[0].message);
        return 1;
    }
    const axyb_robot_model nom = cfg.model;
    axyb_kin_options ko;
    axyb_kin_options_default(&ko);
    const int count = (int)axyb_kin_parameter_count(&nom, &ko);
    static const double lo[6] = {-100, -160, -40, -120, -100, -160};
    static const double hi[6] = {100, -20, 140, 120, 100, 160};
    axyb_transform base, tool;
    const double ab[3] = {0.48, -0.6, 0.64}, at[3] = {0.0, 0.6, 0.8};
    axyb_rotation_from_axis_angle(ab, 0.7, base.R);
    axyb_rotation_from_axis_angle(at, 0.4, tool.R);
    const double bt[3] = {800, -300, 200}, tt[3] = {10, -20, 120};
    memcpy(base.t, bt, sizeof bt);
    memcpy(tool.t, tt, sizeof tt);

    printf("policy_run with [solve] kinematics (BASE/TOOL solve + kinematic calibration, "
           "5-fold cross-validation), PUMA 560 off nominal by Model-3 errors, %d trials\n",
           trials);
    printf("%6s %12s %12s %14s %16s %16s %12s\n", "pairs", "median ms", "max ms", "kin solve ms",
           "validation mm", "validation deg", "identified");
    for (int k = 0; k < n_m; k++) {
        const int m = ms[k];
        double *t = calloc((size_t)trials, sizeof *t), kin_ms = 0, terr = 0, berr = 0;
        int ident = 0, solved = 0;
        for (int tr = 0; tr < trials; tr++) {
            axyb_robot_model tru = nom;
            for (int j = 0; j < 6; j++) {
                tru.link[j].theta += 0.05 * DEG * (sym() < 0 ? -1 : 1);
                tru.link[j].alpha += 0.05 * DEG * (sym() < 0 ? -1 : 1);
                tru.link[j].d += 0.5 * (sym() < 0 ? -1 : 1);
                tru.link[j].a += 0.5 * (sym() < 0 ? -1 : 1);
            }
            tru.link[1].beta = 0.05 * DEG;
            store *st = store_create("/nonexistent-bench-dir", 10000);
            policy *p = policy_create();
            char msg[512];
            if (st == NULL || p == NULL || policy_configure(p, &cfg, msg, sizeof msg) != 0) {
                fprintf(stderr, "setup: %s\n", msg);
                return 1;
            }
            for (int i = 0; i < m; i++) {
                station_pair sp;
                memset(&sp, 0, sizeof sp);
                sp.num_joints = 6;
                for (int j = 0; j < 6; j++)
                    sp.q[j] = DEG * (lo[j] + (hi[j] - lo[j]) * unit());
                axyb_transform B, A, tmp, noise;
                axyb_error e;
                axyb_fk(&tru, sp.q, 6, &B, &e);
                axyb_transform_compose(&base, &B, &tmp);
                axyb_transform_compose(&tmp, &tool, &A);
                euler_zyz(0.002 * DEG * sym(), 0.002 * DEG * sym(), 0.002 * DEG * sym(), noise.R);
                for (int c = 0; c < 3; c++)
                    noise.t[c] = 0.02 * sym();
                axyb_transform_compose(&A, &noise, &tmp);
                axyb_quat q;
                axyb_quat_from_matrix(tmp.R, &q);
                if (q.w < 0) {
                    q.w = -q.w;
                    q.x = -q.x;
                    q.y = -q.y;
                    q.z = -q.z;
                }
                memcpy(sp.position, tmp.t, sizeof sp.position);
                sp.orientation[0] = q.w;
                sp.orientation[1] = q.x;
                sp.orientation[2] = q.y;
                sp.orientation[3] = q.z;
                store_add(st, &sp);
            }
            const double t0 = now_ms();
            policy_outcome o = policy_run(p, st, msg, sizeof msg);
            t[tr] = now_ms() - t0;
            policy_result r;
            policy_get_result(p, &r);
            if (o == POLICY_SOLVED && r.kin != NULL) {
                solved++;
                kin_ms += r.kin_ms;
                ident = r.kin->identified;
                /* The published BASE/TOOL with the calibrated model against the truth,
                 * at 30 configurations the calibration did not see. */
                axyb_transform e_tool;
                axyb_transform_inverse(&r.good->X, &e_tool);
                for (int v = 0; v < 30; v++) {
                    double q[6], pe, re;
                    for (int j = 0; j < 6; j++)
                        q[j] = DEG * (lo[j] + (hi[j] - lo[j]) * unit());
                    axyb_transform Bt, Bc, a1, a2, c1, c2;
                    axyb_error e;
                    axyb_fk(&tru, q, 6, &Bt, &e);
                    axyb_fk(&r.kin->model, q, 6, &Bc, &e);
                    axyb_transform_compose(&base, &Bt, &a1);
                    axyb_transform_compose(&a1, &tool, &c1);
                    axyb_transform_compose(&r.good->Y, &Bc, &a2);
                    axyb_transform_compose(&a2, &e_tool, &c2);
                    rot_err(&c1, &c2, &pe, &re);
                    terr += pe / 30;
                    berr += re / 30;
                }
            } else {
                printf("  m = %d trial %d: %s\n", m, tr, msg);
            }
            policy_destroy(p);
            store_destroy(st);
        }
        /* median */
        for (int a = 0; a < trials; a++)
            for (int b = a + 1; b < trials; b++)
                if (t[b] < t[a]) {
                    double x = t[a];
                    t[a] = t[b];
                    t[b] = x;
                }
        printf("%6d %12.1f %12.1f %14.1f %16.4f %16.5f %9d/%d\n", m, t[trials / 2], t[trials - 1],
               solved ? kin_ms / solved : 0, solved ? terr / solved : 0, solved ? berr / solved : 0,
               ident, count);
        free(t);
    }
    return 0;
}
