/* The calibration JSON (axyb-solve's output, the daemon's calibration.json), built and read
 * with jansson.
 *
 * Units: lengths in the input's unit; every angle-valued number in this JSON is in degrees and
 * its key ends in _deg (rms_rotation_deg, rotation_deg, sigma_rot_deg, *_angle_deg, ...), because
 * this is the human-facing view. The machine-facing covariance stays in radians, as
 * covariance_convention says. Non-finite numbers (e.g. an infinite condition number) are null. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "axyb/formats.h"
#include "common.h"

#define RAD2DEG (180.0 / M_PI)

static const char frames_note[] =
    "A = T_world_tool (tracker), B = T_base_flange (forward kinematics), A X = Y B; "
    "X = T_tool_flange = tool_in_flange^-1, Y = T_world_base = base_in_world; "
    "T_a_b maps frame-b coordinates into frame a; matrices 4x4 row-major; quaternions w,x,y,z";

static const char covariance_note[] =
    "12x12 row-major covariance of (tool_in_flange, base_in_world); parameter order "
    "[tool_in_flange rotation(3) rad, tool_in_flange translation(3), base_in_world rotation(3) "
    "rad, base_in_world translation(3)]; rotation perturbation in the parent frame, "
    "R = Exp(d_rot) R_hat (flange axes for tool_in_flange, world axes for base_in_world); "
    "t = t_hat + d_trans; translations in the input length unit";

/* jansson's json_real refuses non-finite values: those become null. */
static json_t *num(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static json_t *vec(const double *v, size_t n, double scale)
{
    json_t *a = json_array();
    for (size_t i = 0; i < n; ++i)
        json_array_append_new(a, num(v[i] * scale));
    return a;
}

static json_t *mat4(const axyb_transform *t)
{
    double m[16];
    axyb_transform_to_matrix4(t, m);
    json_t *rows = json_array();
    for (int r = 0; r < 4; ++r)
        json_array_append_new(rows, vec(m + 4 * r, 4, 1.0));
    return rows;
}

static json_t *std_block(const double rot[3], const double pos[3])
{
    json_t *o = json_object();
    json_object_set_new(o, "rotation_deg", vec(rot, 3, RAD2DEG));
    json_object_set_new(o, "translation", vec(pos, 3, 1.0));
    return o;
}

static json_t *frame(const axyb_transform *t, const double *std_rot, const double *std_pos)
{
    json_t *o = json_object();
    json_object_set_new(o, "matrix", mat4(t));
    axyb_quat q;
    axyb_quat_from_matrix(t->R, &q);
    double qa[4] = {q.w, q.x, q.y, q.z};
    json_object_set_new(o, "quaternion", vec(qa, 4, 1.0));
    json_object_set_new(o, "translation", vec(t->t, 3, 1.0));
    if (std_rot != NULL)
        json_object_set_new(o, "std", std_block(std_rot, std_pos));
    return o;
}

static json_t *flag_names(unsigned bits, const char *const *names, size_t n)
{
    json_t *a = json_array();
    for (size_t i = 0; i < n; ++i)
        if (bits & (1u << i))
            json_array_append_new(a, json_string(names[i]));
    for (size_t i = n; i < 32; ++i)
        if (bits & (1u << i)) {
            char buf[24];
            snprintf(buf, sizeof buf, "bit%zu", i);
            json_array_append_new(a, json_string(buf));
        }
    return a;
}

/* Names in the order of the AXYB_DEGEN_* and AXYB_WARN_* bits. */
static const char *const degen_names[] = {"too_few_pairs", "same_axis",          "no_rotation",
                                          "half_turn",     "repeated_rotations", "rotation_rank",
                                          "position_rank"};
static const char *const warn_names[] = {"near_degenerate", "frame_change", "outliers"};

static json_t *diagnostics(const axyb_diagnostics *d)
{
    json_t *o = json_object();
    json_object_set_new(
        o, "degenerate",
        flag_names(d->degenerate, degen_names, sizeof degen_names / sizeof degen_names[0]));
    json_object_set_new(
        o, "warnings",
        flag_names(d->warnings, warn_names, sizeof warn_names / sizeof warn_names[0]));
    json_object_set_new(o, "pairs", json_integer(d->pairs));
    json_object_set_new(o, "distinct_rotations", json_integer(d->distinct_rotations));
    json_object_set_new(o, "max_axis_spread_deg", num(d->max_axis_spread * RAD2DEG));
    json_object_set_new(o, "min_rel_angle_deg", num(d->min_rel_angle * RAD2DEG));
    json_object_set_new(o, "max_rel_angle_deg", num(d->max_rel_angle * RAD2DEG));
    json_object_set_new(o, "rot_sv_min", num(d->rot_sv_min));
    json_object_set_new(o, "rot_sv_max", num(d->rot_sv_max));
    json_object_set_new(o, "rot_cond", num(d->rot_cond));
    json_object_set_new(o, "pos_sv_min", num(d->pos_sv_min));
    json_object_set_new(o, "pos_sv_max", num(d->pos_sv_max));
    json_object_set_new(o, "pos_cond", num(d->pos_cond));
    json_object_set_new(o, "min_abs_a0", num(d->min_abs_a0));
    json_object_set_new(o, "abs_y0", num(d->abs_y0));
    char summary[sizeof d->summary + 1];
    memcpy(summary, d->summary, sizeof d->summary);
    summary[sizeof d->summary] = '\0';
    json_object_set_new(o, "summary", json_string(summary));
    return o;
}

static const char *outlier_reason(unsigned bits)
{
    switch (bits & (AXYB_OUTLIER_ROTATION | AXYB_OUTLIER_POSITION)) {
    case AXYB_OUTLIER_ROTATION:
        return "large rotation residual";
    case AXYB_OUTLIER_POSITION:
        return "large position residual";
    case AXYB_OUTLIER_ROTATION | AXYB_OUTLIER_POSITION:
        return "large rotation and position residuals";
    default:
        return bits ? "rejected" : NULL;
    }
}

static char *dump(json_t *root)
{
    if (root == NULL)
        return NULL;
    char *s = json_dumps(root, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
    json_decref(root);
    return s;
}

static json_t *method_name(axyb_method m)
{
    const char *s = axyb_method_name(m);
    return json_string(s != NULL ? s : "unknown");
}

char *axyb_calibration_json_lines(const axyb_result *r, const axyb_residual *residuals, size_t m,
                                  const int *lines)
{
    if (r == NULL)
        return NULL;
    json_t *o = json_object();
    if (o == NULL)
        return NULL;
    json_object_set_new(o, "method", method_name(r->method));
    if (r->refined)
        json_object_set_new(o, "initial_method", method_name(r->initial));
    json_object_set_new(o, "pairs", json_integer((json_int_t)m));
    json_object_set_new(o, "outliers", json_integer(r->outliers));
    json_object_set_new(o, "frames", json_string(frames_note));
    json_object_set_new(o, "X", mat4(&r->X));
    json_object_set_new(o, "Y", mat4(&r->Y));

    axyb_transform tool;
    axyb_transform_inverse(&r->X, &tool);
    int cov = r->has_covariance != 0;
    json_object_set_new(o, "tool_in_flange",
                        frame(&tool, cov ? r->std_tool_rot : NULL, r->std_tool_pos));
    json_object_set_new(o, "base_in_world",
                        frame(&r->Y, cov ? r->std_base_rot : NULL, r->std_base_pos));

    json_t *res = json_object();
    json_object_set_new(res, "rms_position", num(r->rms_position));
    json_object_set_new(res, "rms_rotation_deg", num(r->rms_rotation * RAD2DEG));
    if (residuals != NULL) {
        json_t *pp = json_array();
        for (size_t i = 0; i < m; ++i) {
            json_t *e = json_object();
            json_object_set_new(e, "index", json_integer((json_int_t)i));
            if (lines != NULL)
                json_object_set_new(e, "line", json_integer(lines[i]));
            json_object_set_new(e, "position", num(residuals[i].position));
            json_object_set_new(e, "rotation_deg", num(residuals[i].rotation * RAD2DEG));
            json_object_set_new(e, "outlier", json_boolean(residuals[i].outlier != 0));
            const char *why = outlier_reason(residuals[i].outlier);
            json_object_set_new(e, "reason", why ? json_string(why) : json_null());
            json_array_append_new(pp, e);
        }
        json_object_set_new(res, "per_pair", pp);
    }
    json_object_set_new(o, "residuals", res);
    json_object_set_new(o, "diagnostics", diagnostics(&r->diag));

    if (r->refined) {
        json_object_set_new(o, "iterations", json_integer(r->iterations));
        json_t *noise = json_object();
        json_object_set_new(noise, "sigma_rot_deg", num(r->sigma_rot * RAD2DEG));
        json_object_set_new(noise, "sigma_pos", num(r->sigma_pos));
        json_object_set_new(o, "noise", noise);
    }
    if (cov) {
        json_t *s = json_object();
        json_object_set_new(s, "tool_in_flange", std_block(r->std_tool_rot, r->std_tool_pos));
        json_object_set_new(s, "base_in_world", std_block(r->std_base_rot, r->std_base_pos));
        json_object_set_new(o, "std", s);
        json_object_set_new(o, "covariance_convention", json_string(covariance_note));
        json_t *c = json_array();
        for (int i = 0; i < 12; ++i)
            json_array_append_new(c, vec(r->covariance + 12 * i, 12, 1.0));
        json_object_set_new(o, "covariance", c);
    }
    return dump(o);
}

char *axyb_calibration_json(const axyb_result *result, const axyb_residual *residuals, size_t m)
{
    return axyb_calibration_json_lines(result, residuals, m, NULL);
}

char *axyb_failure_json(axyb_status status, const char *message, size_t m,
                        const axyb_diagnostics *diag)
{
    json_t *o = json_object();
    if (o == NULL)
        return NULL;
    json_object_set_new(o, "status", json_string(axyb_status_name(status)));
    json_object_set_new(o, "error", json_string(message != NULL ? message : ""));
    json_object_set_new(o, "pairs", json_integer((json_int_t)m));
    if (diag != NULL)
        json_object_set_new(o, "diagnostics", diagnostics(diag));
    return dump(o);
}

/* ---- reading back ------------------------------------------------------------------------ */

static axyb_status read_mat4(const json_t *root, const char *key, const char *sub,
                             axyb_transform *out, axyb_error *err)
{
    const json_t *obj = json_object_get(root, key);
    const json_t *jm = sub != NULL ? json_object_get(obj, sub) : obj;
    char where[48];
    snprintf(where, sizeof where, "%s%s%s", key, sub ? "." : "", sub ? sub : "");
    if (jm == NULL)
        return axyb_fmt_error(err, AXYB_EPARSE, 0, -1, "missing %s", where);
    if (!json_is_array(jm) || json_array_size(jm) != 4)
        return axyb_fmt_error(err, AXYB_EPARSE, 0, -1, "%s must be a 4x4 matrix, 4 rows", where);
    double m[16];
    for (int r = 0; r < 4; ++r) {
        const json_t *row = json_array_get(jm, (size_t)r);
        if (!json_is_array(row) || json_array_size(row) != 4)
            return axyb_fmt_error(err, AXYB_EPARSE, 0, -1, "%s row %d must be 4 numbers", where,
                                  r + 1);
        for (int c = 0; c < 4; ++c) {
            const json_t *x = json_array_get(row, (size_t)c);
            if (!json_is_number(x) || !isfinite(json_number_value(x)))
                return axyb_fmt_error(err, AXYB_EPARSE, 0, -1,
                                      "%s row %d column %d is not a finite number", where, r + 1,
                                      c + 1);
            m[4 * r + c] = json_number_value(x);
        }
    }
    if (!(m[12] == 0 && m[13] == 0 && m[14] == 0 && m[15] == 1))
        return axyb_fmt_error(err, AXYB_EPARSE, 0, -1,
                              "%s bottom row is (%g %g %g %g), must be (0 0 0 1)", where, m[12],
                              m[13], m[14], m[15]);
    axyb_error e;
    if (axyb_transform_from_matrix4(m, AXYB_ROT_TOL, out, &e) != AXYB_OK)
        return axyb_fmt_error(err, AXYB_EPARSE, 0, -1, "%s: %.200s", where, e.message);
    return AXYB_OK;
}

static double transform_distance(const axyb_transform *a, const axyb_transform *b)
{
    double d = 0;
    for (int i = 0; i < 9; ++i)
        d = fmax(d, fabs(a->R[i] - b->R[i]));
    for (int i = 0; i < 3; ++i)
        d = fmax(d, fabs(a->t[i] - b->t[i]) / fmax(1.0, fabs(b->t[i])));
    return d;
}

axyb_status axyb_calibration_parse(const char *text, size_t len, axyb_transform *tool_in_flange,
                                   axyb_transform *base_in_world, axyb_error *err)
{
    axyb_fmt_clear(err);
    if (text == NULL || tool_in_flange == NULL || base_in_world == NULL)
        return axyb_fmt_error(err, AXYB_EINVAL, 0, -1, "axyb_calibration_parse: NULL argument");
    json_error_t jerr;
    json_t *root = json_loadb(text, len, 0, &jerr);
    if (root == NULL)
        return axyb_fmt_json_error(err, &jerr);
    axyb_status st = AXYB_OK;
    axyb_transform tool, base;
    if (!json_is_object(root)) {
        st = axyb_fmt_error(err, AXYB_EPARSE, 1, -1,
                            "a calibration is a JSON object with tool_in_flange and base_in_world");
        goto done;
    }
    st = read_mat4(root, "tool_in_flange", "matrix", &tool, err);
    if (st == AXYB_OK)
        st = read_mat4(root, "base_in_world", "matrix", &base, err);
    if (st != AXYB_OK)
        goto done;
    /* X and Y, when present, are the same calibration seen from the solver: a file where they
     * disagree has been edited by hand in one place only. */
    axyb_transform x, y, xinv;
    if (json_object_get(root, "X") != NULL) {
        st = read_mat4(root, "X", NULL, &x, err);
        if (st != AXYB_OK)
            goto done;
        axyb_transform_inverse(&x, &xinv);
        if (transform_distance(&xinv, &tool) > 1e-9) {
            st = axyb_fmt_error(err, AXYB_EPARSE, 0, -1,
                                "X and tool_in_flange disagree: tool_in_flange must be X^-1");
            goto done;
        }
    }
    if (json_object_get(root, "Y") != NULL) {
        st = read_mat4(root, "Y", NULL, &y, err);
        if (st != AXYB_OK)
            goto done;
        if (transform_distance(&y, &base) > 1e-9) {
            st = axyb_fmt_error(err, AXYB_EPARSE, 0, -1,
                                "Y and base_in_world disagree: base_in_world must equal Y");
            goto done;
        }
    }
    *tool_in_flange = tool;
    *base_in_world = base;
done:
    json_decref(root);
    return st;
}
