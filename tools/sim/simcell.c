/* axyb simulated cell: station plan, smooth motion, tracker and joint noise (simcell.h).
 *
 * Time t is seconds since the start of the plan. Station k dwells over
 * [k (dwell + move), k (dwell + move) + dwell] and the robot then moves to station k+1 with a
 * quintic blend s(u) = 10u^3 - 15u^4 + 6u^5 (zero velocity and acceleration at both ends), so the
 * joints are truly still during a dwell, as on a real robot that has reached its target.
 *
 * Continuous motion (cfg.motion = SIMCELL_MOTION_CONTINUOUS, issue 13) never stops: each joint is
 * the middle of its plan range plus a sum of CONT_WAVES sinusoids, q_j(t) = c_j + sum_k a_jk
 * sin(w_jk t + phi_jk), with periods in [CONT_PERIOD_LO, CONT_PERIOD_HI] s and amplitudes that
 * sum to CONT_REACH of the half range, so q stays inside the plan's ranges (the same envelope the
 * stations are drawn from), velocity and acceleration are smooth and bounded (|q''| <= sum a w^2,
 * about 1 rad/s^2 on the widest joint), and with six joints on incommensurate frequencies the
 * flange turns about ever-changing axes, which a solve of AX = YB needs (Thm 3.3). */
#include "simcell.h"

#include "axyb/formats.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEG (M_PI / 180.0)

/* xoshiro256** (Blackman & Vigna): small, fast, and the same sequence on every platform, so a
 * seed names one plan and one noise history everywhere. */
typedef struct rng {
    uint64_t s[4];
} rng;

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static void rng_seed(rng *r, uint64_t seed)
{
    for (int i = 0; i < 4; i++)
        r->s[i] = splitmix64(&seed);
}

static uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

static uint64_t rng_next(rng *r)
{
    uint64_t *s = r->s;
    uint64_t result = rotl(s[1] * 5, 7) * 9;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

/* Uniform on [0, 1). */
static double rng_unit(rng *r)
{
    return (double)(rng_next(r) >> 11) * 0x1.0p-53;
}
/* Uniform on [-a, a]: the paper's U[-a, a] (Table II). */
static double rng_sym(rng *r, double a)
{
    return a * (2.0 * rng_unit(r) - 1.0);
}

/* Joint ranges the plan draws from (deg). They keep the PUMA 560 inside its usual working
 * envelope while the wrist joints sweep wide, which is where rotation diversity comes from. */
static const double plan_lo[6] = {-100.0, -160.0, -40.0, -120.0, -100.0, -160.0};
static const double plan_hi[6] = {100.0, -20.0, 140.0, 120.0, 100.0, 160.0};
/* Every station's flange rotation differs from every other's by at least this much, so no two
 * pairs repeat a rotation (Thm 3.3) and relative rotations are large against the noise. */
#define PLAN_MIN_SEPARATION_DEG 25.0
/* ...and the relative rotation between consecutive stations is not near a half turn, where
 * (20)-(21) are singular (and axes are ill-defined). */
#define PLAN_MAX_STEP_DEG 150.0
#define PLAN_TRIES        2000

#define CONT_WAVES     3
#define CONT_PERIOD_LO 6.0  /* s */
#define CONT_PERIOD_HI 20.0 /* s */
#define CONT_REACH     0.6  /* of the half range: the amplitudes' sum */

struct simcell {
    simcell_config cfg;
    int n;           /* joints */
    double *station; /* stations x n, rad */
    rng noise;       /* this simulator's own noise stream */
    int64_t frame;   /* tracker frame counter */
    /* Continuous motion: per joint and wave, amplitude (rad), angular frequency (rad/s), phase. */
    double (*wave)[CONT_WAVES][3];
    rng jitter;    /* the tracker stamps' jitter, apart from the noise stream */
    int bumped;    /* the bump has happened (latched) */
    int announced; /* simcell_announce_bump has printed it */
    axyb_transform base_bumped, tool_bumped;
};

static int plan_waves(simcell *c, char *err, size_t err_len);
static void waves_at(const simcell *c, double t, double *q, double *qd);

/* Eq. (41a) and (41b) as printed: five digits, so not quite orthonormal. */
static const double base41[16] = {-0.99908, -0.03266, 0.02786,  164.226, 0.02737,  0.01553,
                                  0.99950,  301.638,  -0.03308, 0.99935, -0.01462, -962.841,
                                  0.0,      0.0,      0.0,      1.0};
static const double tool41[16] = {-0.97651, -0.09468, -0.19356, 9.190,   0.06362, -0.98493,
                                  0.16082,  5.397,    -0.20587, 0.14473, 0.96782, 62.628,
                                  0.0,      0.0,      0.0,      1.0};

static void transform_from_printed(const double m[16], axyb_transform *out)
{
    double R[9];
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++)
            R[3 * r + c] = m[4 * r + c];
        out->t[r] = m[4 * r + 3];
    }
    axyb_error err;
    /* The nearest rotation (polar factor); the printed matrices are within 1e-4 of one. */
    if (axyb_rotation_orthonormalize(R, out->R, &err) != AXYB_OK)
        memcpy(out->R, R, sizeof R);
}

void simcell_config_default(simcell_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    axyb_error err;
    if (axyb_model_builtin("puma560", &cfg->model, &err) != AXYB_OK)
        cfg->model.joints = 0; /* simcell_create reports it */
    transform_from_printed(base41, &cfg->base_in_world);
    transform_from_printed(tool41, &cfg->tool_in_flange);
    cfg->seed = 1;
    cfg->stations = 12;
    cfg->dwell_s = 2.0;
    cfg->move_s = 1.5;
    cfg->noise_rot_deg = 0.01; /* Table II, noise level 1 */
    cfg->noise_pos = 0.1;
    cfg->joint_noise_deg = 0.0;
    cfg->dropout_prob = 0.01;
    cfg->moving_station = -1;
    cfg->creep_deg_s = 1.0;
    cfg->hidden_station = -1;
    cfg->motion = SIMCELL_MOTION_STATIONS;
    cfg->seconds = 60.0;
    cfg->time_offset_ms = 0.0;
    cfg->jitter_ms = 0.0;
    cfg->bump_at_s = -1;
}

void simcell_bump_transform(const double v[6], axyb_transform *out)
{
    static const double ax[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    double Rx[9], Ry[9], Rz[9], Rzy[9];
    axyb_rotation_from_axis_angle(ax[0], v[3] * DEG, Rx);
    axyb_rotation_from_axis_angle(ax[1], v[4] * DEG, Ry);
    axyb_rotation_from_axis_angle(ax[2], v[5] * DEG, Rz);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            Rzy[3 * r + c] = 0;
            for (int k = 0; k < 3; k++)
                Rzy[3 * r + c] += Rz[3 * r + k] * Ry[3 * k + c];
        }
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            out->R[3 * r + c] = 0;
            for (int k = 0; k < 3; k++)
                out->R[3 * r + c] += Rzy[3 * r + k] * Rx[3 * k + c];
        }
    for (int i = 0; i < 3; i++)
        out->t[i] = v[i];
}

void simcell_bumped_truth(const simcell_config *cfg, axyb_transform *base_in_world,
                          axyb_transform *tool_in_flange)
{
    axyb_transform Db, Dt, Dbi;
    simcell_bump_transform(cfg->bump, &Db);
    simcell_bump_transform(cfg->tool_bump, &Dt);
    axyb_transform_inverse(&Db, &Dbi);
    axyb_transform_compose(&Dbi, &cfg->base_in_world, base_in_world);
    axyb_transform_compose(&cfg->tool_in_flange, &Dt, tool_in_flange);
}

int simcell_bumped(const simcell *c)
{
    return c->bumped;
}

void simcell_print_transform(FILE *f, const char *name, const axyb_transform *t)
{
    fprintf(f, "  %s =\n", name);
    for (int r = 0; r < 3; r++)
        fprintf(f, "    [% .8f % .8f % .8f  % 11.4f]\n", t->R[3 * r], t->R[3 * r + 1],
                t->R[3 * r + 2], t->t[r]);
}

int simcell_announce_bump(simcell *c, double t, const char *prog, FILE *f)
{
    if (c->announced || c->cfg.bump_at_s < 0 || !(c->bumped || t >= c->cfg.bump_at_s))
        return 0;
    c->announced = 1;
    if (f != NULL) {
        fprintf(f, "%s: bump at %.3f s; the truth is now\n", prog, t);
        simcell_print_transform(f, "BASE = base_in_world", &c->base_bumped);
        simcell_print_transform(f, "TOOL = tool_in_flange", &c->tool_bumped);
        fflush(f);
    }
    return 1;
}

int simcell_load_truth(const char *path, simcell_config *cfg, char *err, size_t err_len)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(err, err_len, "%s: %s", path, strerror(errno));
        return -1;
    }
    size_t cap = 4096, len = 0;
    char *text = malloc(cap);
    while (text) {
        if (len + 1 >= cap) {
            char *bigger = realloc(text, cap * 2);
            if (!bigger) {
                free(text);
                text = NULL;
                break;
            }
            text = bigger;
            cap *= 2;
        }
        size_t got = fread(text + len, 1, cap - len - 1, f);
        len += got;
        if (got == 0)
            break;
    }
    int read_error = ferror(f);
    fclose(f);
    if (!text) {
        snprintf(err, err_len, "%s: out of memory", path);
        return -1;
    }
    if (read_error) {
        free(text);
        snprintf(err, err_len, "%s: read error", path);
        return -1;
    }
    text[len] = '\0';
    axyb_transform tool, base;
    axyb_error e;
    axyb_status st = axyb_calibration_parse(text, len, &tool, &base, &e);
    free(text);
    if (st != AXYB_OK) {
        if (e.line > 0)
            snprintf(err, err_len, "%s:%d: %s", path, e.line, e.message);
        else
            snprintf(err, err_len, "%s: %s", path, e.message);
        return -1;
    }
    cfg->tool_in_flange = tool;
    cfg->base_in_world = base;
    return 0;
}

static void flange_rotation(const axyb_robot_model *m, const double *q, double R[9])
{
    axyb_transform B;
    axyb_error err;
    if (axyb_fk(m, q, (size_t)m->joints, &B, &err) == AXYB_OK)
        memcpy(R, B.R, sizeof B.R);
    else
        memset(R, 0, 9 * sizeof(double));
}

/* Draws the stations: uniform joint angles in the plan ranges, accepted only if the flange
 * rotation is well separated from every earlier station and the step from the previous one is
 * below a half turn. Only the seed and the model decide the plan (the truth does not: relative
 * rotations of A and B have the same angles, A_i^-1 A_j = X B_i^-1 B_j X^-1). */
static int plan_stations(simcell *c, char *err, size_t err_len)
{
    const simcell_config *cfg = &c->cfg;
    int n = c->n;
    rng plan;
    rng_seed(&plan, cfg->seed);
    double(*rot)[9] = calloc((size_t)cfg->stations, sizeof *rot);
    if (!rot) {
        snprintf(err, err_len, "out of memory");
        return -1;
    }
    for (int k = 0; k < cfg->stations; k++) {
        double *q = c->station + (size_t)k * n;
        double sep = PLAN_MIN_SEPARATION_DEG * DEG;
        int tries = 0;
        for (;;) {
            for (int j = 0; j < n; j++) {
                int r = j < 6 ? j : 5;
                q[j] = DEG * (plan_lo[r] + (plan_hi[r] - plan_lo[r]) * rng_unit(&plan));
            }
            flange_rotation(&cfg->model, q, rot[k]);
            int ok = 1;
            for (int i = 0; i < k && ok; i++)
                ok = axyb_rotation_angle_between(rot[i], rot[k]) >= sep;
            if (ok && k > 0)
                ok = axyb_rotation_angle_between(rot[k - 1], rot[k]) <= PLAN_MAX_STEP_DEG * DEG;
            if (ok)
                break;
            /* Many stations cannot all be 25 deg apart: relax gradually rather than fail. */
            if (++tries % 200 == 0)
                sep *= 0.8;
            if (tries > PLAN_TRIES) {
                free(rot);
                snprintf(err, err_len, "cannot plan station %d of %d with distinct rotations", k,
                         cfg->stations);
                return -1;
            }
        }
    }
    free(rot);
    return 0;
}

int simcell_create(const simcell_config *cfg, simcell **out, char *err, size_t err_len)
{
    *out = NULL;
    axyb_error e;
    if (axyb_model_validate(&cfg->model, &e) != AXYB_OK) {
        snprintf(err, err_len, "robot model: %s", e.message);
        return -1;
    }
    if (cfg->model.joints > SAMPLE_MAX_JOINTS) {
        snprintf(err, err_len, "robot model: %d joints, at most %d", cfg->model.joints,
                 SAMPLE_MAX_JOINTS);
        return -1;
    }
    if (axyb_transform_validate(&cfg->base_in_world, AXYB_ROT_TOL, &e) != AXYB_OK) {
        snprintf(err, err_len, "base_in_world: %s", e.message);
        return -1;
    }
    if (axyb_transform_validate(&cfg->tool_in_flange, AXYB_ROT_TOL, &e) != AXYB_OK) {
        snprintf(err, err_len, "tool_in_flange: %s", e.message);
        return -1;
    }
    if (cfg->stations < 1 || cfg->stations > 10000) {
        snprintf(err, err_len, "stations: %d is not in 1..10000", cfg->stations);
        return -1;
    }
    if (!(cfg->dwell_s > 0 && cfg->dwell_s < 1e6) || !(cfg->move_s > 0 && cfg->move_s < 1e6)) {
        snprintf(err, err_len, "dwell (%g s) and move (%g s) times must be positive", cfg->dwell_s,
                 cfg->move_s);
        return -1;
    }
    if (!(cfg->noise_rot_deg >= 0) || !(cfg->noise_pos >= 0) || !(cfg->joint_noise_deg >= 0) ||
        !isfinite(cfg->noise_rot_deg) || !isfinite(cfg->noise_pos) ||
        !isfinite(cfg->joint_noise_deg)) {
        snprintf(err, err_len, "noise amplitudes must be finite and >= 0");
        return -1;
    }
    if (!(cfg->dropout_prob >= 0 && cfg->dropout_prob <= 1)) {
        snprintf(err, err_len, "dropout probability %g is not in [0, 1]", cfg->dropout_prob);
        return -1;
    }
    for (int i = 0; i < 6; i++)
        if (cfg->bump_at_s < 0 && (cfg->bump[i] != 0 || cfg->tool_bump[i] != 0)) {
            snprintf(err, err_len, "a bump (--bump, --tool-bump) needs its time (--bump-at)");
            return -1;
        }
    if (!isfinite(cfg->creep_deg_s)) {
        snprintf(err, err_len, "creep rate must be finite");
        return -1;
    }
    if (cfg->motion != SIMCELL_MOTION_STATIONS && cfg->motion != SIMCELL_MOTION_CONTINUOUS) {
        snprintf(err, err_len, "motion: %d is neither stations (0) nor continuous (1)",
                 cfg->motion);
        return -1;
    }
    if (!(cfg->seconds > 0 && cfg->seconds <= 1e6) || !isfinite(cfg->time_offset_ms) ||
        !(cfg->jitter_ms >= 0 && cfg->jitter_ms < 1e6)) {
        snprintf(err, err_len,
                 "seconds (%g) must be in (0, 1e6], time offset (%g ms) finite, jitter (%g ms) "
                 ">= 0",
                 cfg->seconds, cfg->time_offset_ms, cfg->jitter_ms);
        return -1;
    }
    simcell *c = calloc(1, sizeof *c);
    if (!c) {
        snprintf(err, err_len, "out of memory");
        return -1;
    }
    c->cfg = *cfg;
    c->n = cfg->model.joints;
    c->station = calloc((size_t)cfg->stations * (size_t)c->n, sizeof(double));
    if (!c->station) {
        free(c);
        snprintf(err, err_len, "out of memory");
        return -1;
    }
    if (plan_stations(c, err, err_len) != 0) {
        simcell_destroy(c);
        return -1;
    }
    simcell_bumped_truth(cfg, &c->base_bumped, &c->tool_bumped);
    /* A stream of its own, distinct from the plan's, so noise never changes the plan. */
    rng_seed(&c->noise, cfg->seed ^ 0x6E6F697365ull);
    rng_seed(&c->jitter, cfg->seed ^ 0x6A6974746572ull);
    if (cfg->motion == SIMCELL_MOTION_CONTINUOUS && plan_waves(c, err, err_len) != 0) {
        simcell_destroy(c);
        return -1;
    }
    *out = c;
    return 0;
}

void simcell_destroy(simcell *c)
{
    if (!c)
        return;
    free(c->station);
    free(c->wave);
    free(c);
}

double simcell_duration(const simcell *c)
{
    if (c->cfg.motion == SIMCELL_MOTION_CONTINUOUS)
        return c->cfg.seconds;
    return c->cfg.stations * c->cfg.dwell_s + (c->cfg.stations - 1) * c->cfg.move_s;
}

int simcell_station_at(const simcell *c, double t)
{
    double period = c->cfg.dwell_s + c->cfg.move_s;
    if (c->cfg.motion == SIMCELL_MOTION_CONTINUOUS)
        return -1; /* never still */
    if (t < 0)
        return 0;
    int k = (int)floor(t / period);
    if (k >= c->cfg.stations)
        return c->cfg.stations - 1;
    return t - k * period <= c->cfg.dwell_s ? k : -1;
}

void simcell_station_joints(const simcell *c, int k, double *q)
{
    memcpy(q, c->station + (size_t)k * c->n, (size_t)c->n * sizeof(double));
}

/* Draws the continuous motion's waves from a stream of their own (the station plan stays what
 * the seed gives without it). */
static int plan_waves(simcell *c, char *err, size_t err_len)
{
    c->wave = calloc((size_t)c->n, sizeof *c->wave);
    if (!c->wave) {
        snprintf(err, err_len, "out of memory");
        return -1;
    }
    rng r;
    rng_seed(&r, c->cfg.seed ^ 0x7761766573ull);
    for (int j = 0; j < c->n; j++) {
        int k = j < 6 ? j : 5;
        double half = 0.5 * (plan_hi[k] - plan_lo[k]) * DEG;
        double w[CONT_WAVES], sum = 0;
        for (int i = 0; i < CONT_WAVES; i++)
            sum += w[i] = 0.5 + rng_unit(&r);
        for (int i = 0; i < CONT_WAVES; i++) {
            double period = CONT_PERIOD_LO + (CONT_PERIOD_HI - CONT_PERIOD_LO) * rng_unit(&r);
            c->wave[j][i][0] = CONT_REACH * half * w[i] / sum;
            c->wave[j][i][1] = 2.0 * M_PI / period;
            c->wave[j][i][2] = 2.0 * M_PI * rng_unit(&r);
        }
    }
    return 0;
}

static void waves_at(const simcell *c, double t, double *q, double *qd)
{
    for (int j = 0; j < c->n; j++) {
        int k = j < 6 ? j : 5;
        q[j] = 0.5 * (plan_lo[k] + plan_hi[k]) * DEG;
        qd[j] = 0.0;
        for (int i = 0; i < CONT_WAVES; i++) {
            const double *w = c->wave[j][i];
            q[j] += w[0] * sin(w[1] * t + w[2]);
            qd[j] += w[0] * w[1] * cos(w[1] * t + w[2]);
        }
    }
}

/* Joint angles and velocities at t. */
static void joints_at(const simcell *c, double t, double *q, double *qd)
{
    const simcell_config *cfg = &c->cfg;
    int n = c->n;
    double period = cfg->dwell_s + cfg->move_s;
    if (c->wave) {
        waves_at(c, t, q, qd);
        return;
    }
    if (t < 0)
        t = 0;
    int k = (int)floor(t / period);
    double in = t - k * period;
    if (k >= cfg->stations - 1 && (k > cfg->stations - 1 || in > cfg->dwell_s)) {
        /* After the plan the robot stays at the last station. */
        k = cfg->stations - 1;
        in = cfg->dwell_s;
    }
    const double *a = c->station + (size_t)k * n;
    if (in <= cfg->dwell_s) {
        double creep = k == cfg->moving_station ? cfg->creep_deg_s * DEG : 0.0;
        for (int j = 0; j < n; j++) {
            /* The creeping robot drifts on every joint, alternating signs, from the station's
             * start: it never settles, so the station must be rejected. */
            double dir = (j % 2) ? -1.0 : 1.0;
            q[j] = a[j] + dir * creep * in;
            qd[j] = dir * creep;
        }
        return;
    }
    const double *b = a + n;
    double u = (in - cfg->dwell_s) / cfg->move_s;
    double s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
    double ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / cfg->move_s;
    double drift = k == cfg->moving_station ? cfg->creep_deg_s * DEG * cfg->dwell_s : 0.0;
    for (int j = 0; j < n; j++) {
        /* Leaving a creeping station, blend from where the creep ended. */
        double dir = (j % 2) ? -1.0 : 1.0;
        double from = a[j] + dir * drift;
        q[j] = from + (b[j] - from) * s;
        qd[j] = (b[j] - from) * ds;
    }
}

void simcell_joints_true(const simcell *c, double t, double *q, int *n)
{
    double qd[SAMPLE_MAX_JOINTS];
    joints_at(c, t, q, qd);
    *n = c->n;
}

void simcell_joints(simcell *c, double t, int64_t utime, joint_sample *out)
{
    memset(out, 0, sizeof *out);
    out->utime = utime;
    snprintf(out->robot_id, sizeof out->robot_id, "%s", c->cfg.model.name);
    out->num_joints = c->n;
    joints_at(c, t, out->position, out->velocity);
    out->has_velocity = 1;
    for (int j = 0; j < c->n; j++)
        out->position[j] += rng_sym(&c->noise, c->cfg.joint_noise_deg * DEG);
}

static int pose_with(const simcell *c, double t, const axyb_transform *base,
                     const axyb_transform *tool, axyb_transform *A);

int simcell_pose_true(const simcell *c, double t, axyb_transform *A)
{
    return pose_with(c, t, &c->cfg.base_in_world, &c->cfg.tool_in_flange, A);
}

static int pose_with(const simcell *c, double t, const axyb_transform *base,
                     const axyb_transform *tool, axyb_transform *A)
{
    double q[SAMPLE_MAX_JOINTS], qd[SAMPLE_MAX_JOINTS];
    joints_at(c, t, q, qd);
    axyb_transform B, YB;
    axyb_error err;
    if (axyb_fk(&c->cfg.model, q, (size_t)c->n, &B, &err) != AXYB_OK)
        return -1;
    /* A = T_world_tool = BASE * B * TOOL (eq. 2, with X = TOOL^-1, Y = BASE). */
    axyb_transform_compose(base, &B, &YB);
    axyb_transform_compose(&YB, tool, A);
    return 0;
}

int simcell_tracker(simcell *c, double t, int64_t utime, tracker_sample *out)
{
    memset(out, 0, sizeof *out);
    out->utime = utime;
    snprintf(out->tracker_id, sizeof out->tracker_id, "sim");
    snprintf(out->target_id, sizeof out->target_id, "tool");
    out->frame = c->frame++;
    /* The tracker's own error estimate: the RMS of U[-a, a] position noise over 3 axes. */
    out->error_rms = c->cfg.noise_pos;
    /* Draw every random number whether or not the sample is visible, so a dropout does not
     * shift the noise of later samples. */
    double dpos[3], deul[3];
    for (int i = 0; i < 3; i++) {
        dpos[i] = rng_sym(&c->noise, c->cfg.noise_pos);
        deul[i] = rng_sym(&c->noise, c->cfg.noise_rot_deg * DEG);
    }
    int dropped = rng_unit(&c->noise) < c->cfg.dropout_prob;
    if (dropped ||
        (c->cfg.hidden_station >= 0 && simcell_station_at(c, t) == c->cfg.hidden_station)) {
        out->visible = 0;
        out->orientation[0] = 1.0;
        return 0;
    }
    if (c->cfg.bump_at_s >= 0 && t >= c->cfg.bump_at_s)
        c->bumped = 1;
    axyb_transform A;
    if (pose_with(c, t, c->bumped ? &c->base_bumped : &c->cfg.base_in_world,
                  c->bumped ? &c->tool_bumped : &c->cfg.tool_in_flange, &A) != 0) {
        out->visible = 0;
        out->orientation[0] = 1.0;
        return 0;
    }
    /* Table II: uniform noise on the Z-Y-Z Euler angles and the position of the tool pose. */
    double eul[3], R[9];
    axyb_rotation_to_zyz(A.R, eul);
    for (int i = 0; i < 3; i++)
        eul[i] += deul[i];
    axyb_rotation_from_zyz(eul, R);
    axyb_quat qt;
    axyb_quat_from_matrix(R, &qt);
    out->orientation[0] = qt.w;
    out->orientation[1] = qt.x;
    out->orientation[2] = qt.y;
    out->orientation[3] = qt.z;
    for (int i = 0; i < 3; i++)
        out->position[i] = A.t[i] + dpos[i];
    out->visible = 1;
    return 1;
}

int simcell_tracker_offset(simcell *c, double t, int64_t utime, double speed, tracker_sample *out)
{
    double jit = 0.0;
    if (c->cfg.jitter_ms > 0)
        jit = rng_sym(&c->jitter, c->cfg.jitter_ms);
    /* Late stamps: the sample stamped utime shows the cell as it was time_offset earlier. */
    double at = t - speed * c->cfg.time_offset_ms * 1e-3;
    return simcell_tracker(c, at, utime + (int64_t)llround(jit * 1e3), out);
}
