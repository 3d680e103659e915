/* axybd — solve policy (see policy.h). */
#include "policy.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "axyb/formats.h"

struct policy {
    axyb_options opt;
    axyb_method configured;
    int min_pairs;
    axyb_robot_model model;

    axyb_pair *pairs;
    axyb_residual *res;
    size_t cap, m;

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
    free(p);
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
    if (!np || !nr || !ng)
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

static void keep_good(policy *p, const axyb_result *r, size_t m)
{
    p->good = *r;
    p->good_m = m;
    memcpy(p->good_res, p->res, m * sizeof *p->res);
    p->calibrated = 1;
    p->restored = 0;
}

policy_outcome policy_run(policy *p, const store *st, char *msg, size_t msg_len)
{
    size_t m = (size_t)store_count(st);
    p->m = 0;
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
    keep_good(p, &r, m);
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
}

char *policy_json(const policy *p)
{
    if (!p->calibrated || p->restored)
        return NULL;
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
