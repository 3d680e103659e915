/* axybd — solve policy (see policy.h). */
#include "policy.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "axyb/formats.h"
#include "axyb/kinematics.h"
#include "axyb/kinematics_json.h"

struct policy {
    axyb_options opt;
    axyb_method configured;
    int min_pairs;
    axyb_robot_model model;
    int kinematics;           /* [solve] kinematics */
    int kinematics_min_pairs; /* ... from this many pairs */
    axyb_kin_options kopt;
    size_t kin_np; /* axyb_kin_parameter_count of the model */

    axyb_pair *pairs;
    axyb_residual *res;
    axyb_kin_sample *samples; /* the same pairs as joint readings and A (kinematic solve) */
    axyb_residual *kres;
    size_t cap, m;

    /* The kinematic solve: work buffers of a run, and the last good one (swapped on success). */
    axyb_kin_result *kin_work, *kin_good;
    double *kcov_work, *kcov_good; /* kin_np x kin_np */
    int good_kin;                  /* the good result is kin_good's (else BASE/TOOL only) */
    int kin_failed;                /* the last run's kinematic solve failed */
    double kin_ms;                 /* time of the last kinematic solve */

    /* The last run. */
    policy_outcome outcome;
    axyb_status status;
    char diagnostics[1024];
    /* The last good solve (or a restored calibration). */
    int calibrated;
    int restored;
    axyb_result good;
    size_t good_m;
    axyb_residual *good_res;
};

policy *policy_create(void)
{
    policy *p = calloc(1, sizeof *p);
    if (p == NULL)
        return NULL;
    axyb_options_default(&p->opt);
    return p;
}

void policy_destroy(policy *p)
{
    if (p == NULL)
        return;
    free(p->pairs);
    free(p->res);
    free(p->good_res);
    free(p->samples);
    free(p->kres);
    free(p->kin_work);
    free(p->kin_good);
    free(p->kcov_work);
    free(p->kcov_good);
    free(p);
}

int policy_error_line(const config *cfg, const char *err)
{
    if (strncmp(err, "[solve] method", 14) == 0)
        return cfg->method_line;
    if (strncmp(err, "[solve] kinematics", 18) == 0)
        return cfg->kinematics_line;
    if (strncmp(err, "[robot]", 7) == 0)
        return cfg->robot_model_file[0] ? cfg->robot_model_file_line : cfg->robot_model_line;
    return 0;
}

int policy_configure(policy *p, const config *cfg, char *err, size_t err_len)
{
    axyb_error e;
    axyb_method m;
    if (axyb_method_from_name(cfg->method, &m, &e) != AXYB_OK) {
        snprintf(err, err_len, "[solve] method: %s", e.message);
        return -1;
    }
    if (axyb_model_validate(&cfg->model, &e) != AXYB_OK) {
        snprintf(err, err_len, "[robot] %s", e.message);
        return -1;
    }
    axyb_options_default(&p->opt);
    p->opt.method = m;
    p->configured = m;
    p->opt.sigma_rot = cfg->sigma_rot_deg * M_PI / 180.0;
    p->opt.sigma_pos = cfg->sigma_pos;
    p->opt.robust = cfg->robust;
    p->min_pairs = cfg->min_pairs;
    p->model = cfg->model;
    p->kinematics = cfg->kinematics;
    p->kinematics_min_pairs = cfg->kinematics_min_pairs;
    if (p->kinematics) {
        /* The same noise handling as the BASE/TOOL solve (axyb-solve --kinematics does alike). */
        axyb_kin_options_default(&p->kopt);
        p->kopt.data = AXYB_KIN_POSES;
        p->kopt.tol = p->opt.tol;
        p->kopt.sigma_rot = p->opt.sigma_rot;
        p->kopt.sigma_pos = p->opt.sigma_pos;
        p->kopt.robust = p->opt.robust;
        p->kopt.max_iterations = p->opt.max_iterations;
        p->kin_np = axyb_kin_parameter_count(&p->model, &p->kopt);
        p->kin_work = calloc(1, sizeof *p->kin_work);
        p->kin_good = calloc(1, sizeof *p->kin_good);
        p->kcov_work = calloc(p->kin_np * p->kin_np, sizeof *p->kcov_work);
        p->kcov_good = calloc(p->kin_np * p->kin_np, sizeof *p->kcov_good);
        if (p->kin_np == 0 || !p->kin_work || !p->kin_good || !p->kcov_work || !p->kcov_good) {
            snprintf(err, err_len, "[solve] kinematics: %s",
                     p->kin_np == 0 ? "the robot model has no kinematic parameters"
                                    : "out of memory");
            return -1;
        }
    }
    return 0;
}

static int reserve(policy *p, size_t m)
{
    if (m <= p->cap)
        return 0;
    size_t cap = m < 16 ? 16 : m * 2;
    axyb_pair *np = realloc(p->pairs, cap * sizeof *np);
    if (np)
        p->pairs = np;
    axyb_residual *nr = realloc(p->res, cap * sizeof *nr);
    if (nr)
        p->res = nr;
    axyb_residual *ng = realloc(p->good_res, cap * sizeof *ng);
    if (ng)
        p->good_res = ng;
    axyb_kin_sample *ns = realloc(p->samples, cap * sizeof *ns);
    if (ns)
        p->samples = ns;
    axyb_residual *nk = realloc(p->kres, cap * sizeof *nk);
    if (nk)
        p->kres = nk;
    if (!np || !nr || !ng || !ns || !nk)
        return -1;
    p->cap = cap;
    return 0;
}

/* A_i from the tracker pose, B_i = T_base_flange under the configured model; 0 or -1 with err. */
static int pair_of(const policy *p, const station_pair *sp, axyb_pair *out, axyb_error *err)
{
    memset(out, 0, sizeof *out);
    const axyb_quat q = {sp->orientation[0], sp->orientation[1], sp->orientation[2],
                         sp->orientation[3]};
    axyb_status s = axyb_transform_from_quat(&q, sp->position, AXYB_QUAT_TOL, &out->A, err);
    if (s != AXYB_OK)
        return -1;
    /* B_i = T_base_flange = FK(q_i) (eq. 4) from the station's averaged joints. */
    s = axyb_fk(&p->model, sp->q, (size_t)sp->num_joints, &out->B, err);
    return s == AXYB_OK ? 0 : -1;
}

static void keep_good(policy *p, const axyb_result *r, size_t m, int kin)
{
    p->good_kin = kin;
    p->good = *r;
    p->good_m = m;
    memcpy(p->good_res, p->res, m * sizeof *p->res);
    p->calibrated = 1;
    p->restored = 0;
}

/* The kinematic calibration of the m pairs in p->samples (q) and p->pairs (A). 0 with it in
 * kin_good (and the good result, residuals and covariance its own), or -1 with why in msg and
 * nothing good changed. */
static int kinematic_run(policy *p, size_t m, char *msg, size_t msg_len)
{
    for (size_t i = 0; i < m; i++)
        p->samples[i].A = p->pairs[i].A;
    axyb_error e;
    memset(p->kin_work, 0, sizeof *p->kin_work);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    axyb_status s = axyb_kinematics_solve(&p->model, p->samples, m, &p->kopt, p->kin_work, p->kres,
                                          p->kcov_work, &e);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    p->kin_ms = (double)(t1.tv_sec - t0.tv_sec) * 1e3 + (double)(t1.tv_nsec - t0.tv_nsec) / 1e6;
    if (s != AXYB_OK) {
        snprintf(msg, msg_len, "%s: %.200s", axyb_status_name(s), e.message);
        return -1;
    }
    axyb_result r;
    axyb_kin_to_result(p->kin_work, p->kcov_work, &r);
    axyb_kin_result *k = p->kin_work;
    p->kin_work = p->kin_good;
    p->kin_good = k;
    double *c = p->kcov_work;
    p->kcov_work = p->kcov_good;
    p->kcov_good = c;
    memcpy(p->res, p->kres, m * sizeof *p->res);
    keep_good(p, &r, m, 1);
    p->kin_failed = 0;
    return 0;
}

policy_outcome policy_run(policy *p, const store *st, char *msg, size_t msg_len)
{
    size_t m = (size_t)store_count(st);
    p->m = 0;
    p->kin_failed = 0;
    if (reserve(p, m) != 0) {
        snprintf(msg, msg_len, "out of memory for %zu pairs", m);
        return p->outcome = POLICY_NOT_READY;
    }
    axyb_error e;
    size_t used = 0;
    for (size_t i = 0; i < m; i++) {
        const station_pair *sp = store_get(st, (int)i);
        if (sp->excluded)
            continue; /* dropped by command: kept in the store, not solved with */
        if (p->kinematics) {
            /* The kinematic solve takes the joint readings themselves (FK is what it refines). */
            axyb_kin_sample *ks = &p->samples[used];
            memset(ks, 0, sizeof *ks);
            memcpy(ks->q, sp->q, (size_t)sp->num_joints * sizeof sp->q[0]);
        }
        if (pair_of(p, sp, &p->pairs[used++], &e) != 0) {
            /* Cannot happen for pairs the detector made; a hand-edited pairs.json could. */
            snprintf(msg, msg_len, "pair %zu: %s", i, e.message);
            p->status = AXYB_EINPUT;
            snprintf(p->diagnostics, sizeof p->diagnostics, "%s", msg);
            return p->outcome = POLICY_FAILED;
        }
    }
    m = used;
    p->m = m;
    axyb_diagnostics diag;
    memset(&diag, 0, sizeof diag);
    if ((int)m < p->min_pairs) {
        snprintf(msg, msg_len, "%zu of %d pairs needed before solving", m, p->min_pairs);
        return p->outcome = POLICY_NOT_READY;
    }
    if (axyb_check(p->pairs, m, p->opt.tol, &diag, &e) != AXYB_OK) {
        snprintf(msg, msg_len, "%zu pairs do not determine X and Y yet: %s", m,
                 diag.summary[0] ? diag.summary : e.message);
        return p->outcome = POLICY_NOT_READY;
    }
    axyb_result r;
    axyb_status s = axyb_solve(p->pairs, m, &p->opt, &r, p->res, &e);
    char fallback[400] = "";
    if (s == AXYB_EINVAL &&
        (p->opt.method == AXYB_METHOD_AUTO || p->opt.method == AXYB_METHOD_ML)) {
        /* A libaxyb built without the refinement: fall back to the linear method and say so. */
        snprintf(fallback, sizeof fallback, "method %s not available (%s); fell back to zhuang; ",
                 axyb_method_name(p->opt.method), e.message);
        axyb_options o = p->opt;
        o.method = AXYB_METHOD_ZHUANG;
        s = axyb_solve(p->pairs, m, &o, &r, p->res, &e);
    }
    p->status = s;
    if (s != AXYB_OK) {
        snprintf(p->diagnostics, sizeof p->diagnostics, "%s%s: %s", fallback, axyb_status_name(s),
                 r.diag.summary[0] ? r.diag.summary : e.message);
        snprintf(msg, msg_len, "solve failed on %zu pairs: %s", m, p->diagnostics);
        return p->outcome = POLICY_FAILED;
    }
    if (p->kinematics && (int)m >= p->kinematics_min_pairs) {
        char kmsg[256];
        if (kinematic_run(p, m, kmsg, sizeof kmsg) == 0) {
            const axyb_kin_result *k = p->kin_good;
            snprintf(p->diagnostics, sizeof p->diagnostics,
                     "%skinematic calibration: %d of %d parameters identified, cross-validated "
                     "%.3g (position), %.3g deg; %s",
                     fallback, k->identified, k->count, k->cv_position, k->cv_rotation * 180 / M_PI,
                     r.diag.summary);
            snprintf(msg, msg_len,
                     "solved %zu pairs with the kinematic calibration (%d of %d parameters "
                     "identified, kinematic solve %.1f ms): rms %.3g (position), %.3g deg, "
                     "cross-validated %.3g, %.3g deg; %d outliers%s%s",
                     m, k->identified, k->count, p->kin_ms, p->good.rms_position,
                     p->good.rms_rotation * 180 / M_PI, k->cv_position, k->cv_rotation * 180 / M_PI,
                     p->good.outliers, fallback[0] ? "; " : "", fallback);
            return p->outcome = POLICY_SOLVED;
        }
        /* The BASE/TOOL solve of this run is good: it is published, with the reason the
         * kinematic one failed in the diagnostics (and so in last_error, see daemon_solve). */
        snprintf(fallback + strlen(fallback), sizeof fallback - strlen(fallback),
                 "kinematic calibration failed (%.200s); published the BASE/TOOL solve; ", kmsg);
        p->kin_failed = 1;
    }
    keep_good(p, &r, m, 0);
    snprintf(p->diagnostics, sizeof p->diagnostics, "%s%s", fallback, r.diag.summary);
    snprintf(msg, msg_len,
             "solved %zu pairs with %s: rms %.3g (position), %.3g deg; %d outliers%s%s", m,
             axyb_method_name(r.method), r.rms_position, r.rms_rotation * 180 / M_PI, r.outliers,
             fallback[0] ? "; " : "", fallback);
    return p->outcome = POLICY_SOLVED;
}

void policy_get_result(const policy *p, policy_result *out)
{
    out->outcome = p->outcome;
    out->status = p->status;
    out->diagnostics = p->diagnostics;
    out->m = p->m;
    out->calibrated = p->calibrated;
    out->restored = p->restored;
    out->good = &p->good;
    out->good_res = p->good_res;
    out->good_m = p->good_m;
    out->kin = p->good_kin && p->calibrated && !p->restored ? p->kin_good : NULL;
    out->kin_ms = p->kin_ms;
    out->kin_failed = p->kin_failed;
}

char *policy_json(const policy *p)
{
    if (!p->calibrated || p->restored)
        return NULL;
    if (p->good_kin)
        return axyb_kinematics_json(p->kin_good, p->kcov_good, p->good_res, p->good_m, NULL);
    return axyb_calibration_json(&p->good, p->good_res, p->good_m);
}

void policy_restore(policy *p, const axyb_transform *tool_in_flange,
                    const axyb_transform *base_in_world)
{
    memset(&p->good, 0, sizeof p->good);
    axyb_transform_inverse(tool_in_flange, &p->good.X);
    p->good.Y = *base_in_world;
    p->good.method = p->configured;
    p->good_m = 0;
    p->good_kin = 0;
    p->calibrated = 1;
    p->restored = 1;
    p->status = AXYB_OK;
    snprintf(p->diagnostics, sizeof p->diagnostics, "restored from the state directory");
}

int policy_calibrated(const policy *p)
{
    return p->calibrated;
}

void policy_forget(policy *p)
{
    memset(&p->good, 0, sizeof p->good);
    p->good_m = 0;
    p->calibrated = 0;
    p->restored = 0;
    p->outcome = POLICY_NOT_READY;
    snprintf(p->diagnostics, sizeof p->diagnostics, "forgotten after a drift");
}
