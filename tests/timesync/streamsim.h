/* Simulated continuous-motion streams for the time-offset tests and bench/timesync: a smooth joint
 * trajectory (sums of sines, changing speeds), the joint stream sampled on the joints' clock, and
 * the tracker stream A = BASE B(t) TOOL with pose noise, its timestamps late by a known offset
 * plus Gaussian jitter, and dropouts (invisible stretches). The truth is kept for comparison. */
#ifndef AXYB_STREAMSIM_H
#define AXYB_STREAMSIM_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "axyb/axyb.h"

typedef struct streamsim_rng {
    uint64_t s;
} streamsim_rng;

static inline double streamsim_uniform(streamsim_rng *r)
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    return (double)((r->s * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}

static inline double streamsim_normal(streamsim_rng *r)
{
    double u = streamsim_uniform(r), v = streamsim_uniform(r);
    if (u < 1e-300)
        u = 1e-300;
    return sqrt(-2.0 * log(u)) * cos(2.0 * M_PI * v);
}

typedef struct streamsim_config {
    double seconds;
    double tracker_hz, joints_hz;
    double late_ms;   /* the tracker's timestamps are late by this (negative: early) */
    double jitter_ms; /* Gaussian std of the tracker's timestamps (clipped at 2 std, so that
                         they stay increasing at 200 Hz with 1 ms) */
    double sigma_pos; /* tracker position noise (mm) */
    double sigma_rot; /* tracker rotation noise (rad) */
    int dropouts;     /* number of 150 ms invisible stretches */
    double amplitude; /* rad, scale of the joint motion (default 0.5 when 0) */
    double irregular; /* > 0: the tracker samples at irregular true instants, i/tracker_hz plus
                         U[-irregular/2, irregular/2] periods (a software-timed sampler; its
                         stamps then follow no clock); 0: on its period */
    int smooth;       /* > 1: the tracker's noise is a moving average over this many samples
                         (a tracker's own filter: noise correlated over a few frames), of the
                         same per-sample std; 0 or 1: white */
    uint64_t seed;
} streamsim_config;

typedef struct streamsim {
    axyb_robot_model model;
    axyb_transform base, tool; /* truth: BASE = T_world_base = Y, TOOL = T_flange_tool = X^-1 */
    axyb_stream_pose *tracker;
    size_t nt;
    axyb_stream_joints *joints;
    size_t nj;
    /* the trajectory */
    double c[AXYB_MAX_JOINTS], a[AXYB_MAX_JOINTS][3], f[AXYB_MAX_JOINTS][3], ph[AXYB_MAX_JOINTS][3];
} streamsim;

static inline void streamsim_q(const streamsim *s, double t, double *q)
{
    for (int j = 0; j < s->model.joints; ++j) {
        q[j] = s->c[j];
        for (int k = 0; k < 3; ++k)
            q[j] += s->a[j][k] * sin(2.0 * M_PI * s->f[j][k] * t + s->ph[j][k]);
    }
}

/* Pose noise: rotation by a Gaussian rotation vector, translation by Gaussian noise. */
static inline void streamsim_perturb(streamsim_rng *r, double sp, double sr, axyb_transform *T)
{
    double w[3] = {sr * streamsim_normal(r), sr * streamsim_normal(r), sr * streamsim_normal(r)};
    double E[9];
    axyb_transform N;
    axyb_rotation_exp(w, E);
    memcpy(N.R, E, sizeof E);
    N.t[0] = N.t[1] = N.t[2] = 0.0;
    axyb_transform_compose(&N, T, T);
    for (int i = 0; i < 3; ++i)
        T->t[i] += sp * streamsim_normal(r);
}

/* T perturbed by the noise w (rotation vector w[0..2] rad, then position w[3..5]). */
static inline void streamsim_apply(const double *w, axyb_transform *T)
{
    double E[9];
    axyb_transform N;
    axyb_rotation_exp(w, E);
    memcpy(N.R, E, sizeof E);
    N.t[0] = N.t[1] = N.t[2] = 0.0;
    axyb_transform_compose(&N, T, T);
    for (int i = 0; i < 3; ++i)
        T->t[i] += w[3 + i];
}

/* Fills s (model ur5e, lengths mm); 0 on success. Free with streamsim_free. */
static inline int streamsim_make(const streamsim_config *cfg, streamsim *s)
{
    memset(s, 0, sizeof *s);
    if (axyb_model_builtin("ur5e", &s->model, NULL) != AXYB_OK)
        return -1;
    streamsim_rng r = {cfg->seed ? cfg->seed : 0x9e3779b97f4a7c15ull};
    const double amp = cfg->amplitude > 0 ? cfg->amplitude : 0.5;
    static const double centre[6] = {0.3, -1.4, 1.5, -1.7, -1.5, 0.4};
    for (int j = 0; j < s->model.joints; ++j) {
        s->c[j] = centre[j % 6];
        for (int k = 0; k < 3; ++k) {
            s->a[j][k] = amp * (0.6 - 0.2 * k) * (0.6 + 0.4 * streamsim_uniform(&r));
            s->f[j][k] = (0.07 + 0.09 * k) * (0.7 + 0.6 * streamsim_uniform(&r));
            s->ph[j][k] = 2.0 * M_PI * streamsim_uniform(&r);
        }
    }
    /* A BASE a metre and a half away, turned; a TOOL 150 mm out, tilted. */
    const double wb[3] = {0.1, -0.2, 2.5}, wt[3] = {0.3, 0.2, -0.4};
    axyb_rotation_exp(wb, s->base.R);
    s->base.t[0] = 1500.0;
    s->base.t[1] = -300.0;
    s->base.t[2] = 200.0;
    axyb_rotation_exp(wt, s->tool.R);
    s->tool.t[0] = 20.0;
    s->tool.t[1] = -10.0;
    s->tool.t[2] = 150.0;

    const double t0 = 1.0e3; /* both clocks start well above 0 s */
    s->nj = (size_t)(cfg->seconds * cfg->joints_hz);
    s->nt = (size_t)(cfg->seconds * cfg->tracker_hz);
    s->joints = (axyb_stream_joints *)calloc(s->nj ? s->nj : 1, sizeof *s->joints);
    s->tracker = (axyb_stream_pose *)calloc(s->nt ? s->nt : 1, sizeof *s->tracker);
    if (s->joints == NULL || s->tracker == NULL)
        return -1;
    for (size_t i = 0; i < s->nj; ++i) {
        const double t = (double)i / cfg->joints_hz;
        s->joints[i].utime = (int64_t)llround((t0 + t) * 1e6);
        streamsim_q(s, (double)(s->joints[i].utime) * 1e-6 - t0, s->joints[i].q);
    }
    double drop_at[64];
    int nd = cfg->dropouts < 64 ? cfg->dropouts : 64;
    for (int d = 0; d < nd; ++d)
        drop_at[d] = cfg->seconds * (d + 0.5) / nd;
    double ring[64][6];
    if (cfg->smooth > 64)
        return -1;
    for (size_t i = 0; i < s->nt; ++i) {
        double t = (double)i / cfg->tracker_hz; /* true instant */
        if (cfg->irregular > 0)
            t += cfg->irregular * (streamsim_uniform(&r) - 0.5) / cfg->tracker_hz;
        double jit = cfg->jitter_ms * streamsim_normal(&r);
        if (jit > 2.0 * cfg->jitter_ms)
            jit = 2.0 * cfg->jitter_ms;
        if (jit < -2.0 * cfg->jitter_ms)
            jit = -2.0 * cfg->jitter_ms;
        s->tracker[i].utime = (int64_t)llround((t0 + t) * 1e6 + (cfg->late_ms + jit) * 1e3);
        double q[AXYB_MAX_JOINTS];
        axyb_transform B, A;
        streamsim_q(s, t, q);
        axyb_fk(&s->model, q, (size_t)s->model.joints, &B, NULL);
        axyb_transform_compose(&s->base, &B, &A);
        axyb_transform_compose(&A, &s->tool, &A);
        if (cfg->smooth > 1) {
            /* ring[i % smooth] is the newest of the last `smooth` white draws */
            double *wn = ring[i % (size_t)cfg->smooth], w[6] = {0, 0, 0, 0, 0, 0};
            for (int k = 0; k < 6; ++k)
                wn[k] = (k < 3 ? cfg->sigma_rot : cfg->sigma_pos) * streamsim_normal(&r);
            const size_t have = i + 1 < (size_t)cfg->smooth ? i + 1 : (size_t)cfg->smooth;
            for (size_t m = 0; m < have; ++m)
                for (int k = 0; k < 6; ++k)
                    w[k] += ring[m][k] / sqrt((double)have);
            streamsim_apply(w, &A);
        } else {
            streamsim_perturb(&r, cfg->sigma_pos, cfg->sigma_rot, &A);
        }
        s->tracker[i].A = A;
        s->tracker[i].visible = 1;
        for (int d = 0; d < nd; ++d)
            if (t >= drop_at[d] && t < drop_at[d] + 0.15)
                s->tracker[i].visible = 0;
    }
    return 0;
}

static inline void streamsim_free(streamsim *s)
{
    free(s->tracker);
    free(s->joints);
    s->tracker = NULL;
    s->joints = NULL;
}

/* Errors of an estimate against the truth: BASE position (mm) and angle (deg), TOOL likewise. */
static inline void streamsim_errors(const streamsim *s, const axyb_result *res, double *base_mm,
                                    double *base_deg, double *tool_mm, double *tool_deg)
{
    axyb_transform tool;
    axyb_transform_inverse(&res->X, &tool);
    double db = 0, dt = 0;
    for (int i = 0; i < 3; ++i) {
        db += (res->Y.t[i] - s->base.t[i]) * (res->Y.t[i] - s->base.t[i]);
        dt += (tool.t[i] - s->tool.t[i]) * (tool.t[i] - s->tool.t[i]);
    }
    *base_mm = sqrt(db);
    *tool_mm = sqrt(dt);
    *base_deg = axyb_rotation_angle_between(res->Y.R, s->base.R) * 180.0 / M_PI;
    *tool_deg = axyb_rotation_angle_between(tool.R, s->tool.R) * 180.0 / M_PI;
}

#endif
