/* Timestamped tracker and joint CSVs, and the calibration JSON's "time_offset" block
 * (axyb/streams.h). */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "axyb/streams.h"
#include "common.h"

/* Columns of both files: utime, then the tracker's or q1..q16. */
enum {
    C_UTIME = 0,
    C_TX,
    C_TY,
    C_TZ,
    C_QW,
    C_QX,
    C_QY,
    C_QZ,
    C_VISIBLE,
    C_SIGMA_POS,
    C_SIGMA_ROT_RAD,
    C_SIGMA_ROT_DEG,
    C_Q1,
    C_COUNT = C_Q1 + AXYB_MAX_JOINTS
};
#define MAX_FIELDS C_COUNT

static const char *const tracker_names[] = {
    "utime", "a_tx", "a_ty",    "a_tz",      "a_qw",          "a_qx",
    "a_qy",  "a_qz", "visible", "sigma_pos", "sigma_rot_rad", "sigma_rot_deg"};

typedef struct cursor {
    const char *p, *end;
    int line;
} cursor;

/* The next line [*s, *s + *n) (without its newline); 0 at the end. */
static int next_line(cursor *c, const char **s, size_t *n)
{
    if (c->p >= c->end)
        return 0;
    const char *nl = memchr(c->p, '\n', (size_t)(c->end - c->p));
    const char *e = nl != NULL ? nl : c->end;
    *s = c->p;
    *n = (size_t)(e - c->p);
    c->p = nl != NULL ? nl + 1 : c->end;
    ++c->line;
    return 1;
}

static int skippable(const char *s, size_t n)
{
    axyb_fmt_trim(&s, &n);
    return n == 0 || s[0] == '#';
}

/* Splits on commas; returns the field count, or -1 beyond max. */
static int split(const char *s, size_t n, const char **fs, size_t *fn, int max)
{
    int k = 0;
    const char *start = s, *end = s + n;
    for (const char *p = s;; ++p) {
        if (p == end || *p == ',') {
            if (k == max)
                return -1;
            const char *f = start;
            size_t len = (size_t)(p - start);
            axyb_fmt_trim(&f, &len);
            fs[k] = f;
            fn[k] = len;
            ++k;
            if (p == end)
                break;
            start = p + 1;
        }
    }
    return k;
}

static void column_name(int col, char *buf, size_t n)
{
    if (col >= C_Q1)
        snprintf(buf, n, "q%d", col - C_Q1 + 1);
    else
        snprintf(buf, n, "%s", tracker_names[col]);
}

/* The column a header field names, or -1. q columns only when joints > 0, tracker ones only
 * when joints == 0. */
static int column_of(const char *s, size_t n, int joints)
{
    if (n == 5 && memcmp(s, "utime", 5) == 0)
        return C_UTIME;
    if (joints == 0) {
        for (int c = 1; c < C_Q1; ++c)
            if (strlen(tracker_names[c]) == n && memcmp(s, tracker_names[c], n) == 0)
                return c;
        return -1;
    }
    if (n >= 2 && n <= 3 && s[0] == 'q') {
        int k = 0;
        for (size_t i = 1; i < n; ++i) {
            if (s[i] < '0' || s[i] > '9')
                return -1;
            k = k * 10 + (s[i] - '0');
        }
        if (s[1] != '0' && k >= 1 && k <= joints)
            return C_Q1 + k - 1;
    }
    return -1;
}

typedef struct header {
    int ncols;
    int col[MAX_FIELDS]; /* field -> column */
    int have[C_COUNT];
} header;

static axyb_status header_parse(const char *s, size_t n, int line, int joints, header *h,
                                axyb_error *err)
{
    const char *fs[MAX_FIELDS];
    size_t fn[MAX_FIELDS];
    memset(h, 0, sizeof *h);
    int k = split(s, n, fs, fn, MAX_FIELDS);
    if (k < 0)
        return axyb_fmt_error(err, AXYB_EPARSE, line, -1, "header: more than %d columns",
                              MAX_FIELDS);
    for (int i = 0; i < k; ++i) {
        int c = column_of(fs[i], fn[i], joints);
        if (c < 0)
            return axyb_fmt_error(err, AXYB_EPARSE, line, -1,
                                  "header: unknown column '%.*s' (expected utime and %s)",
                                  (int)(fn[i] > 40 ? 40 : fn[i]), fs[i],
                                  joints ? "q1..qN of the model's joints"
                                         : "a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz [visible, "
                                           "sigma_pos, sigma_rot_rad|sigma_rot_deg]");
        if (h->have[c]) {
            char name[16];
            column_name(c, name, sizeof name);
            return axyb_fmt_error(err, AXYB_EPARSE, line, -1, "header: column %s given twice",
                                  name);
        }
        h->have[c] = 1;
        h->col[i] = c;
    }
    h->ncols = k;
    int need_lo = joints ? C_Q1 : C_TX, need_hi = joints ? C_Q1 + joints : C_QZ + 1;
    for (int c = C_UTIME; c < need_hi; c = c == C_UTIME ? need_lo : c + 1) {
        if (!h->have[c]) {
            char name[16];
            column_name(c, name, sizeof name);
            return axyb_fmt_error(err, AXYB_EPARSE, line, -1, "header: column %s missing", name);
        }
    }
    if (h->have[C_SIGMA_ROT_RAD] && h->have[C_SIGMA_ROT_DEG])
        return axyb_fmt_error(err, AXYB_EPARSE, line, -1,
                              "header: sigma_rot_rad and sigma_rot_deg both given");
    return axyb_fmt_clear(err);
}

/* One row's numbers by column; utime as an exact integer. */
static axyb_status row_parse(const char *s, size_t n, int line, int index, const header *h,
                             int64_t *utime, double *v, axyb_error *err)
{
    const char *fs[MAX_FIELDS];
    size_t fn[MAX_FIELDS];
    int k = split(s, n, fs, fn, MAX_FIELDS);
    if (k != h->ncols)
        return axyb_fmt_error(err, AXYB_EPARSE, line, index, "%s fields, the header has %d",
                              k < 0          ? "too many"
                              : k < h->ncols ? "too few"
                                             : "too many",
                              h->ncols);
    for (int i = 0; i < k; ++i) {
        const int c = h->col[i];
        if (c == C_UTIME) {
            char buf[32];
            if (fn[i] == 0 || fn[i] >= sizeof buf)
                return axyb_fmt_error(err, AXYB_EPARSE, line, index,
                                      "utime '%.*s' is not an integer of microseconds",
                                      (int)(fn[i] > 24 ? 24 : fn[i]), fs[i]);
            memcpy(buf, fs[i], fn[i]);
            buf[fn[i]] = '\0';
            char *end = NULL;
            errno = 0;
            long long t = strtoll(buf, &end, 10);
            if (end == buf || *end != '\0' || errno == ERANGE)
                return axyb_fmt_error(err, AXYB_EPARSE, line, index,
                                      "utime '%s' is not an integer of microseconds", buf);
            *utime = (int64_t)t;
            continue;
        }
        const char *why = axyb_fmt_parse_double(fs[i], fn[i], &v[c]);
        if (why != NULL) {
            char name[16];
            column_name(c, name, sizeof name);
            return axyb_fmt_error(err, AXYB_EPARSE, line, index, "%s %s", name, why);
        }
    }
    return axyb_fmt_clear(err);
}

static axyb_status grow(void **p, size_t size, size_t *cap, size_t need, int **lines)
{
    if (need <= *cap)
        return AXYB_OK;
    size_t nc = *cap ? *cap * 2 : 1024;
    void *np = realloc(*p, nc * size);
    if (np == NULL)
        return AXYB_ENOMEM;
    *p = np;
    int *nl = realloc(*lines, nc * sizeof **lines);
    if (nl == NULL)
        return AXYB_ENOMEM;
    *lines = nl;
    *cap = nc;
    return AXYB_OK;
}

/* Shared loop: joints == 0 for the tracker file. */
static axyb_status parse(const char *text, size_t len, int joints, double tol, void **samples,
                         int **lines, size_t *count, axyb_error *err)
{
    cursor c = {text, text + len, 0};
    const char *s;
    size_t n;
    header h;
    int have_header = 0;
    size_t cap = 0;
    *samples = NULL;
    *lines = NULL;
    *count = 0;
    const size_t size = joints ? sizeof(axyb_stream_joints) : sizeof(axyb_stream_pose);
    axyb_status st = AXYB_OK;
    while (next_line(&c, &s, &n)) {
        if (c.line == 1 && n >= 3 && memcmp(s, "\xEF\xBB\xBF", 3) == 0) {
            s += 3;
            n -= 3;
        }
        if (skippable(s, n))
            continue;
        if (!have_header) {
            st = header_parse(s, n, c.line, joints, &h, err);
            if (st != AXYB_OK)
                goto fail;
            have_header = 1;
            continue;
        }
        double v[C_COUNT] = {0};
        int64_t utime = 0;
        const int index = (int)*count;
        st = row_parse(s, n, c.line, index, &h, &utime, v, err);
        if (st != AXYB_OK)
            goto fail;
        if (grow(samples, size, &cap, *count + 1, lines) != AXYB_OK) {
            st = axyb_fmt_error(err, AXYB_ENOMEM, c.line, index, "out of memory");
            goto fail;
        }
        if (joints) {
            axyb_stream_joints *js = (axyb_stream_joints *)*samples + *count;
            memset(js, 0, sizeof *js);
            js->utime = utime;
            for (int j = 0; j < joints; ++j)
                js->q[j] = v[C_Q1 + j];
        } else {
            axyb_stream_pose *p = (axyb_stream_pose *)*samples + *count;
            memset(p, 0, sizeof *p);
            p->utime = utime;
            p->visible = h.have[C_VISIBLE] ? v[C_VISIBLE] != 0.0 : 1;
            if (h.have[C_VISIBLE] && v[C_VISIBLE] != 0.0 && v[C_VISIBLE] != 1.0) {
                st = axyb_fmt_error(err, AXYB_EPARSE, c.line, index, "visible must be 0 or 1");
                goto fail;
            }
            p->sigma_pos = v[C_SIGMA_POS];
            p->sigma_rot =
                h.have[C_SIGMA_ROT_DEG] ? v[C_SIGMA_ROT_DEG] * (M_PI / 180.0) : v[C_SIGMA_ROT_RAD];
            if (p->sigma_pos < 0 || p->sigma_rot < 0) {
                st = axyb_fmt_error(err, AXYB_EPARSE, c.line, index, "a sigma is negative");
                goto fail;
            }
            if (p->visible) {
                axyb_quat q = {v[C_QW], v[C_QX], v[C_QY], v[C_QZ]};
                const double t[3] = {v[C_TX], v[C_TY], v[C_TZ]};
                axyb_error e;
                if (axyb_transform_from_quat(&q, t, tol, &p->A, &e) != AXYB_OK) {
                    st = axyb_fmt_error(err, AXYB_EPARSE, c.line, index, "A: %s", e.message);
                    goto fail;
                }
            } else {
                axyb_transform_identity(&p->A);
            }
        }
        (*lines)[*count] = c.line;
        ++*count;
    }
    if (!have_header) {
        st = axyb_fmt_error(err, AXYB_EPARSE, 0, -1, "no header line (utime,%s)",
                            joints ? "q1..qN" : "a_tx,...,a_qz");
        goto fail;
    }
    return axyb_fmt_clear(err);
fail:
    free(*samples);
    free(*lines);
    *samples = NULL;
    *lines = NULL;
    *count = 0;
    return st;
}

axyb_status axyb_tracker_csv_parse(const char *text, size_t len, double tol,
                                   axyb_tracker_stream *out, axyb_error *err)
{
    if (out == NULL || (text == NULL && len > 0))
        return axyb_fmt_error(err, AXYB_EINVAL, 0, -1, "axyb_tracker_csv_parse: NULL argument");
    memset(out, 0, sizeof *out);
    void *s = NULL;
    axyb_status st =
        parse(text, len, 0, tol > 0 ? tol : AXYB_QUAT_TOL, &s, &out->lines, &out->count, err);
    out->samples = s;
    return st;
}

axyb_status axyb_joints_csv_parse(const char *text, size_t len, int joints, axyb_joint_stream *out,
                                  axyb_error *err)
{
    if (out == NULL || (text == NULL && len > 0) || joints < 1 || joints > AXYB_MAX_JOINTS)
        return axyb_fmt_error(err, AXYB_EINVAL, 0, -1, "axyb_joints_csv_parse: bad argument");
    memset(out, 0, sizeof *out);
    void *s = NULL;
    axyb_status st = parse(text, len, joints, 0.0, &s, &out->lines, &out->count, err);
    out->samples = s;
    out->joints = joints;
    return st;
}

void axyb_tracker_stream_free(axyb_tracker_stream *s)
{
    if (s == NULL)
        return;
    free(s->samples);
    free(s->lines);
    memset(s, 0, sizeof *s);
}

void axyb_joint_stream_free(axyb_joint_stream *s)
{
    if (s == NULL)
        return;
    free(s->samples);
    free(s->lines);
    memset(s, 0, sizeof *s);
}

char *axyb_time_offset_json_append(const char *json, double tracker_late_ms, double std_ms)
{
    if (json == NULL || !isfinite(tracker_late_ms) || !isfinite(std_ms))
        return NULL;
    json_error_t jerr;
    json_t *root = json_loads(json, 0, &jerr);
    if (root == NULL)
        return NULL;
    char *s = NULL;
    json_t *block = json_pack("{s:f,s:f}", "tracker_late_ms", tracker_late_ms, "std_ms", std_ms);
    if (json_is_object(root) && block != NULL) {
        json_object_del(root, "time_offset");
        if (json_object_set_new(root, "time_offset", block) == 0)
            s = json_dumps(root, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
        block = NULL;
    }
    json_decref(block);
    json_decref(root);
    return s;
}
