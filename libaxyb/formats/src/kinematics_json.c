/* The JSON of a kinematic calibration (kinematics_json.h): the calibration JSON of the solve,
 * parsed back and extended by the "kinematics" object, so the two never drift apart. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "axyb/formats.h"
#include "axyb/kinematics_json.h"
#include "common.h"

static json_t *knum(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static const char *convention_name(axyb_dh_convention c)
{
    switch (c) {
    case AXYB_DH_STANDARD:
        return "standard";
    case AXYB_DH_MODIFIED:
        return "modified";
    default:
        return "urdf";
    }
}

/* Angles: theta, alpha, beta and every *_r? rotation entry. */
static int is_angle(const char *name)
{
    size_t n = strlen(name);
    if (strcmp(name, "theta") == 0 || strcmp(name, "alpha") == 0 || strcmp(name, "beta") == 0)
        return 1;
    return n >= 3 && name[n - 3] == '_' && name[n - 2] == 'r';
}

static json_t *kinematics_object(const axyb_kin_result *k)
{
    json_t *o = json_object();
    json_object_set_new(o, "convention", json_string(convention_name(k->model.convention)));
    json_object_set_new(o, "data",
                        json_string(k->data == AXYB_KIN_POSITIONS ? "positions" : "poses"));
    json_t *ps = json_array();
    for (int i = 0; i < k->count; ++i) {
        const axyb_kin_param *p = &k->param[i];
        json_t *e = json_object();
        json_object_set_new(e, "joint",
                            p->group == AXYB_KIN_JOINT ? json_integer(p->joint) : json_null());
        json_object_set_new(e, "name", json_string(p->name));
        json_object_set_new(e, "unit", json_string(is_angle(p->name) ? "rad" : "length"));
        json_object_set_new(e, "nominal", knum(p->nominal));
        json_object_set_new(e, "estimate", knum(p->estimate));
        json_object_set_new(e, "std", knum(p->std));
        json_object_set_new(e, "status", json_string(p->identified ? "identified" : "fixed"));
        json_object_set_new(e, "reason", p->identified ? json_null() : json_string(p->reason));
        json_array_append_new(ps, e);
    }
    json_object_set_new(o, "parameters", ps);
    json_object_set_new(o, "count", json_integer(k->count));
    json_object_set_new(o, "identified", json_integer(k->identified));
    json_object_set_new(o, "observability", knum(k->observability));
    json_object_set_new(o, "condition", knum(k->condition));
    json_t *cv = json_object();
    json_object_set_new(cv, "folds", json_integer(k->folds));
    json_object_set_new(cv, "position", k->folds ? knum(k->cv_position) : json_null());
    json_object_set_new(cv, "orientation_deg",
                        k->folds && k->data == AXYB_KIN_POSES
                            ? knum(k->cv_rotation * (180.0 / M_PI))
                            : json_null());
    json_object_set_new(o, "cross_validation", cv);
    return o;
}

char *axyb_kinematics_json(const axyb_kin_result *kin, const double *covariance,
                           const axyb_residual *residuals, size_t m, const int *lines)
{
    if (kin == NULL)
        return NULL;
    axyb_result *r = malloc(sizeof *r);
    if (r == NULL)
        return NULL;
    axyb_kin_to_result(kin, covariance, r);
    char *base = axyb_calibration_json_lines(r, residuals, m, lines);
    free(r);
    if (base == NULL)
        return NULL;
    json_error_t jerr;
    json_t *root = json_loads(base, 0, &jerr);
    free(base);
    json_t *k = root != NULL ? kinematics_object(kin) : NULL;
    if (k == NULL || json_object_set_new(root, "kinematics", k) != 0) {
        json_decref(root);
        return NULL;
    }
    char *s = json_dumps(root, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
    json_decref(root);
    return s;
}

/* The value of one block parameter in model: a pointer to the DH value or chain translation it
 * names, or to rot[3] (the rotation vector of a chain origin or tip, applied after the scan).
 * NULL for BASE and TOOL (the calibration's transforms carry them) and for names that are not a
 * parameter of model (set in *bad). */
typedef struct kin_slot {
    double *value;   /* DH value or translation, NULL for a rotation */
    double *rot;     /* rotation vector component */
    const char *why; /* not a parameter of model */
} kin_slot;

static kin_slot kin_find(axyb_robot_model *m, double (*rot)[3], json_t *joint, const char *name)
{
    kin_slot s = {NULL, NULL, NULL};
    static const char *const dh[5] = {"theta", "d", "a", "alpha", "beta"};
    static const char *const xyz[6] = {"x", "y", "z", "rx", "ry", "rz"};
    if (strncmp(name, "base_", 5) == 0 || strncmp(name, "tool_", 5) == 0)
        return s;
    const int chain = m->convention == AXYB_CHAIN_URDF;
    if (joint == NULL || json_is_null(joint)) {
        if (!chain || strncmp(name, "tip_", 4) != 0) {
            s.why = "is not a parameter of this model";
            return s;
        }
        for (int k = 0; k < 6; ++k)
            if (strcmp(name + 4, xyz[k]) == 0) {
                if (k < 3)
                    s.value = &m->tip.t[k];
                else
                    s.rot = &rot[m->joints][k - 3];
                return s;
            }
        s.why = "is not a parameter of this model";
        return s;
    }
    json_int_t j = json_is_integer(joint) ? json_integer_value(joint) : 0;
    if (j < 1 || j > m->joints) {
        s.why = "names a joint this model does not have";
        return s;
    }
    axyb_dh_link *l = &m->link[j - 1];
    if (!chain) {
        double *f[5] = {&l->theta, &l->d, &l->a, &l->alpha, &l->beta};
        for (int k = 0; k < 5; ++k)
            if (strcmp(name, dh[k]) == 0) {
                s.value = f[k];
                return s;
            }
    } else if (strncmp(name, "origin_", 7) == 0) {
        for (int k = 0; k < 6; ++k)
            if (strcmp(name + 7, xyz[k]) == 0) {
                if (k < 3)
                    s.value = &l->origin.t[k];
                else
                    s.rot = &rot[j - 1][k - 3];
                return s;
            }
    }
    s.why = "is not a parameter of this model";
    return s;
}

static int kin_same(double v, double ref)
{
    return fabs(v - ref) <= 1e-9 * fmax(1.0, fabs(ref));
}

axyb_status axyb_kinematics_json_model(const char *text, size_t len, const axyb_robot_model *model,
                                       axyb_robot_model *out, int *applied, axyb_error *err)
{
    axyb_fmt_clear(err);
    if (text == NULL || model == NULL || out == NULL || applied == NULL)
        return axyb_fmt_error(err, AXYB_EINVAL, 0, -1, "axyb_kinematics_json_model: NULL argument");
    *applied = 0;
    json_error_t jerr;
    json_t *root = json_loadb(text, len, 0, &jerr);
    if (root == NULL)
        return axyb_fmt_json_error(err, &jerr);
    axyb_status st = AXYB_OK;
    axyb_robot_model nom = *model;
    json_t *k = json_is_object(root) ? json_object_get(root, "kinematics") : NULL;
    if (k == NULL) {
        *out = *model;
        goto done;
    }
    json_t *conv = json_object_get(k, "convention"), *ps = json_object_get(k, "parameters");
    if (!json_is_object(k) || !json_is_string(conv) || !json_is_array(ps)) {
        st = axyb_fmt_error(err, AXYB_EPARSE, 0, -1,
                            "kinematics: an object with convention and parameters expected");
        goto done;
    }
    if (strcmp(json_string_value(conv), convention_name(model->convention)) != 0) {
        st = axyb_fmt_error(err, AXYB_EINPUT, 0, -1,
                            "a kinematic calibration of a %.20s model, and the model is %s: pass "
                            "the model it was calibrated from, or its calibrated model",
                            json_string_value(conv), convention_name(model->convention));
        goto done;
    }
    /* One pass: does the model equal the nominal values, or the estimates? Each parameter read
     * into nom (the estimates applied) as it goes. */
    double rot[AXYB_MAX_JOINTS + 1][3];
    memset(rot, 0, sizeof rot);
    int is_nominal = 1, is_estimate = 1, first_bad = -1;
    double bad_v = 0, bad_n = 0, bad_e = 0;
    const char *bad_name = "";
    json_int_t bad_joint = 0;
    for (size_t i = 0; i < json_array_size(ps); ++i) {
        json_t *p = json_array_get(ps, i);
        json_t *name = json_object_get(p, "name"), *joint = json_object_get(p, "joint");
        json_t *jn = json_object_get(p, "nominal"), *je = json_object_get(p, "estimate");
        if (!json_is_object(p) || !json_is_string(name) || !json_is_number(jn) ||
            !json_is_number(je)) {
            st = axyb_fmt_error(err, AXYB_EPARSE, 0, (int)i,
                                "kinematics.parameters[%zu]: an object with name, nominal and "
                                "estimate (finite numbers) expected",
                                i);
            goto done;
        }
        const char *nm = json_string_value(name);
        const double vn = json_number_value(jn), ve = json_number_value(je);
        kin_slot s = kin_find(&nom, rot, joint, nm);
        if (s.why != NULL) {
            st = axyb_fmt_error(
                err, AXYB_EINPUT, 0, (int)i,
                "kinematics.parameters[%zu] (%.20s, joint %lld) %s: the "
                "calibration is of another model",
                i, nm, json_is_integer(joint) ? (long long)json_integer_value(joint) : 0LL, s.why);
            goto done;
        }
        if (s.rot != NULL) {
            *s.rot = ve; /* a rotation's nominal is 0: the model's cannot be compared */
            continue;
        }
        if (s.value == NULL)
            continue; /* BASE, TOOL */
        const double v = *s.value;
        const int n_ok = kin_same(v, vn), e_ok = kin_same(v, ve);
        if (!n_ok && !e_ok && first_bad < 0) {
            first_bad = (int)i;
            bad_v = v, bad_n = vn, bad_e = ve, bad_name = nm;
            bad_joint = json_is_integer(joint) ? json_integer_value(joint) : 0;
        }
        is_nominal &= n_ok;
        is_estimate &= e_ok;
        *s.value = ve;
    }
    if (is_nominal) {
        for (int slot = 0; slot <= nom.joints; ++slot) {
            if (rot[slot][0] == 0 && rot[slot][1] == 0 && rot[slot][2] == 0)
                continue;
            axyb_transform *T = slot == nom.joints ? &nom.tip : &nom.link[slot].origin;
            double E[9], R[9];
            axyb_rotation_exp(rot[slot], E);
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c)
                    R[3 * r + c] = E[3 * r] * T->R[c] + E[3 * r + 1] * T->R[3 + c] +
                                   E[3 * r + 2] * T->R[6 + c];
            memcpy(T->R, R, sizeof R);
        }
        *out = nom;
        *applied = 1;
    } else if (is_estimate) {
        *out = *model;
    } else {
        char where[48] = "", vals[96];
        if (bad_joint > 0)
            snprintf(where, sizeof where, " of joint %lld", (long long)bad_joint);
        if (bad_n == bad_e)
            snprintf(vals, sizeof vals, "%.17g", bad_n);
        else
            snprintf(vals, sizeof vals, "%.17g nominal, %.17g calibrated", bad_n, bad_e);
        st = axyb_fmt_error(err, AXYB_EINPUT, 0, first_bad,
                            "a kinematic calibration of another model: %.20s%s is %.17g in the "
                            "model, %s in the calibration (pass the model it was calibrated "
                            "from, or its calibrated model, with the same length unit)",
                            bad_name, where, bad_v, vals);
    }
done:
    json_decref(root);
    return st;
}
