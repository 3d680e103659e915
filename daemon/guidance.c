/* axybd — live guidance (see guidance.h). */
#include "guidance.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "axyb/plan.h"
#include "axyb/transform.h"

#define CANDIDATES_MAX_BYTES (64u << 20)
#define SEED_POOL            1 /* fixed: the same config gives the same pool after a restart */
#define SEED_WORKSPACE       2

struct guidance {
    int enabled;
    axyb_robot_model model;
    double target;
    double *pool; /* n_pool rows of model.joints */
    size_t n_pool;
    double (*pool_rot)[9]; /* flange rotations of the pool, for the suggestion by spread */
    double *ws;            /* the workspace sample; NULL: the stations' own configurations */
    size_t n_ws;
    double *stq; /* the stations' configurations (scratch) */
    double (*st_rot)[9];
    size_t st_cap;
};

guidance *guidance_create(void)
{
    return calloc(1, sizeof(guidance));
}

static void clear(guidance *g)
{
    free(g->pool);
    free(g->pool_rot);
    free(g->ws);
    g->pool = g->ws = NULL;
    g->pool_rot = NULL;
    g->n_pool = g->n_ws = 0;
}

void guidance_destroy(guidance *g)
{
    if (g == NULL)
        return;
    clear(g);
    free(g->stq);
    free(g->st_rot);
    free(g);
}

int guidance_enabled(const guidance *g)
{
    return g->enabled;
}

static int has_limits(const axyb_robot_model *m)
{
    for (int j = 0; j < m->joints; j++) {
        if (!m->link[j].has_limits)
            return 0;
    }
    return m->joints > 0;
}

static char *read_text(const char *path, size_t *len, char *err, size_t err_len)
{
    /* O_NONBLOCK: a FIFO must not block the daemon (or --check-config). */
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) {
        snprintf(err, err_len, "%s: cannot open: %s", path, strerror(errno));
        return NULL;
    }
    struct stat sb;
    if (fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        snprintf(err, err_len, "%s: not a regular file", path);
        close(fd);
        return NULL;
    }
    if ((unsigned long long)sb.st_size > CANDIDATES_MAX_BYTES) {
        snprintf(err, err_len, "%s: larger than %u MiB", path, CANDIDATES_MAX_BYTES >> 20);
        close(fd);
        return NULL;
    }
    size_t cap = (size_t)sb.st_size + 1, n = 0;
    char *buf = malloc(cap);
    if (buf == NULL) {
        snprintf(err, err_len, "%s: out of memory", path);
        close(fd);
        return NULL;
    }
    for (;;) {
        ssize_t k = read(fd, buf + n, cap - 1 - n);
        if (k < 0 && errno == EINTR)
            continue;
        if (k < 0) {
            snprintf(err, err_len, "%s: read error: %s", path, strerror(errno));
            free(buf);
            close(fd);
            return NULL;
        }
        if (k == 0 || n + (size_t)k == cap - 1) {
            n += (size_t)k;
            break;
        }
        n += (size_t)k;
    }
    close(fd);
    buf[n] = '\0';
    *len = n;
    return buf;
}

/* One field of a CSV line: [s, end) without surrounding blanks. */
static void trim(const char **s, const char **end)
{
    while (*s < *end && (**s == ' ' || **s == '\t'))
        (*s)++;
    while (*end > *s && ((*end)[-1] == ' ' || (*end)[-1] == '\t' || (*end)[-1] == '\r'))
        (*end)--;
}

int guidance_read_candidates(const char *path, const axyb_robot_model *model, double **q, size_t *n,
                             char *err, size_t err_len)
{
    *q = NULL;
    *n = 0;
    size_t len;
    char *text = read_text(path, &len, err, err_len);
    if (text == NULL)
        return -1;
    const int nj = model->joints;
    size_t cap = 0, rows = 0;
    double *out = NULL;
    int line = 0, header = 0, rc = -1;
    const char *p = text, *stop = text + len;
    while (p < stop) {
        const char *eol = memchr(p, '\n', (size_t)(stop - p));
        if (eol == NULL)
            eol = stop;
        line++;
        const char *ls = p, *le = eol;
        p = eol + 1;
        trim(&ls, &le);
        if (ls == le || *ls == '#')
            continue; /* blank lines and comments */
        if (memchr(ls, '\0', (size_t)(le - ls)) != NULL) {
            snprintf(err, err_len, "%s:%d: a NUL byte", path, line);
            goto out;
        }
        int col = 0;
        double row[AXYB_MAX_JOINTS];
        const char *f = ls;
        for (;;) {
            const char *fe = memchr(f, ',', (size_t)(le - f));
            if (fe == NULL)
                fe = le;
            const char *a = f, *b = fe;
            trim(&a, &b);
            if (col >= nj) {
                snprintf(err, err_len, "%s:%d: more than %d columns (the model has %d joints)",
                         path, line, nj, nj);
                goto out;
            }
            char cell[64];
            size_t cl = (size_t)(b - a) < sizeof cell - 1 ? (size_t)(b - a) : sizeof cell - 1;
            memcpy(cell, a, cl);
            cell[cl] = '\0';
            if (!header) {
                char want[16];
                snprintf(want, sizeof want, "q%d", col + 1);
                if (strcmp(cell, want) != 0) {
                    snprintf(err, err_len, "%s:%d: the header must be q1..q%d: column %d is '%s'",
                             path, line, nj, col + 1, cell);
                    goto out;
                }
            } else {
                char *e;
                errno = 0;
                double v = strtod(cell, &e);
                if (cl == 0 || *e != '\0' || errno == ERANGE || !isfinite(v)) {
                    snprintf(err, err_len, "%s:%d: q%d: '%s' is not a number", path, line, col + 1,
                             cell);
                    goto out;
                }
                const axyb_dh_link *l = &model->link[col];
                if (l->has_limits && (v < l->q_min || v > l->q_max)) {
                    snprintf(err, err_len, "%s:%d: q%d = %g is outside the model's limits [%g, %g]",
                             path, line, col + 1, v, l->q_min, l->q_max);
                    goto out;
                }
                row[col] = v;
            }
            col++;
            if (fe == le)
                break;
            f = fe + 1;
        }
        if (col != nj) {
            snprintf(err, err_len, "%s:%d: %d columns, the model has %d joints (q1..q%d)", path,
                     line, col, nj, nj);
            goto out;
        }
        if (!header) {
            header = 1;
            continue;
        }
        if (rows >= GUIDANCE_MAX_POOL) {
            snprintf(err, err_len, "%s:%d: more than %d candidates", path, line, GUIDANCE_MAX_POOL);
            goto out;
        }
        if (rows == cap) {
            size_t nc = cap ? cap * 2 : 256;
            double *nq = realloc(out, nc * (size_t)nj * sizeof *nq);
            if (nq == NULL) {
                snprintf(err, err_len, "%s: out of memory", path);
                goto out;
            }
            out = nq;
            cap = nc;
        }
        memcpy(out + rows * (size_t)nj, row, (size_t)nj * sizeof *row);
        rows++;
    }
    if (rows == 0) {
        snprintf(err, err_len, "%s: no candidates (a header q1..q%d and one row per configuration)",
                 path, nj);
        goto out;
    }
    *q = out;
    *n = rows;
    out = NULL;
    rc = 0;
out:
    free(out);
    free(text);
    return rc;
}

static int flange_rotations(const axyb_robot_model *m, const double *q, size_t n, double (*rot)[9])
{
    for (size_t i = 0; i < n; i++) {
        axyb_transform B;
        axyb_error e;
        if (axyb_fk(m, q + i * (size_t)m->joints, (size_t)m->joints, &B, &e) != AXYB_OK)
            return -1;
        memcpy(rot[i], B.R, sizeof B.R);
    }
    return 0;
}

int guidance_configure(guidance *g, const config *cfg, char *err, size_t err_len)
{
    clear(g);
    g->enabled = cfg->guidance_enabled;
    g->model = cfg->model;
    g->target = cfg->guidance_target_std_pos;
    if (!g->enabled)
        return 0;
    const size_t nj = (size_t)g->model.joints;
    axyb_error e;
    if (cfg->guidance_candidates[0] != '\0') {
        char msg[400];
        if (guidance_read_candidates(cfg->guidance_candidates_path, &g->model, &g->pool, &g->n_pool,
                                     msg, sizeof msg) != 0) {
            snprintf(err, err_len, "[guidance] candidates: %s", msg);
            return -1;
        }
    } else if (has_limits(&g->model)) {
        g->n_pool = (size_t)cfg->guidance_samples;
        g->pool = malloc(g->n_pool * nj * sizeof *g->pool);
        if (g->pool == NULL || axyb_plan_sample(&g->model, SEED_POOL, g->n_pool, g->pool, &e)) {
            snprintf(err, err_len, "[guidance] samples: %s", g->pool ? e.message : "out of memory");
            clear(g);
            return -1;
        }
    }
    if (g->n_pool > 0) {
        g->pool_rot = malloc(g->n_pool * sizeof *g->pool_rot);
        if (g->pool_rot == NULL || flange_rotations(&g->model, g->pool, g->n_pool, g->pool_rot)) {
            snprintf(err, err_len, "[guidance] %s",
                     g->pool_rot ? "forward kinematics failed on a candidate" : "out of memory");
            clear(g);
            return -1;
        }
    }
    /* The workspace sample: the reachable configurations the user gave, else the model's joint
     * space, else (no limits) the stations themselves, at each update. */
    size_t want = (size_t)cfg->guidance_workspace_samples;
    if (cfg->guidance_candidates[0] != '\0') {
        g->n_ws = g->n_pool < want ? g->n_pool : want;
        g->ws = malloc(g->n_ws * nj * sizeof *g->ws);
        if (g->ws == NULL) {
            snprintf(err, err_len, "[guidance] out of memory");
            clear(g);
            return -1;
        }
        /* Evenly strided through the file, so the sample covers all of it. */
        for (size_t i = 0; i < g->n_ws; i++)
            memcpy(g->ws + i * nj, g->pool + (i * g->n_pool / g->n_ws) * nj, nj * sizeof *g->ws);
    } else if (has_limits(&g->model)) {
        g->n_ws = want;
        g->ws = malloc(g->n_ws * nj * sizeof *g->ws);
        if (g->ws == NULL || axyb_plan_sample(&g->model, SEED_WORKSPACE, g->n_ws, g->ws, &e)) {
            snprintf(err, err_len, "[guidance] workspace_samples: %s",
                     g->ws ? e.message : "out of memory");
            clear(g);
            return -1;
        }
    }
    return 0;
}

/* The stations the solve uses (not the excluded ones): their configurations and flange
 * rotations into g's scratch; returns how many, or -1 (out of memory). */
static int stations_of(guidance *g, const store *st)
{
    size_t total = (size_t)store_count(st), nj = (size_t)g->model.joints;
    if (total > g->st_cap) {
        double *q = realloc(g->stq, total * nj * sizeof *q);
        if (q != NULL)
            g->stq = q;
        double(*r)[9] = realloc(g->st_rot, total * sizeof *r);
        if (r != NULL)
            g->st_rot = r;
        if (q == NULL || r == NULL)
            return -1;
        g->st_cap = total;
    }
    size_t m = 0;
    for (size_t i = 0; i < total; i++) {
        const station_pair *sp = store_get(st, (int)i);
        if (sp->excluded || sp->num_joints != (int)nj)
            continue;
        memcpy(g->stq + m * nj, sp->q, nj * sizeof *g->stq);
        m++;
    }
    if (flange_rotations(&g->model, g->stq, m, g->st_rot) != 0)
        return -1;
    return (int)m;
}

/* Before a covariance exists: the candidate whose flange rotation is farthest (its smallest
 * angle to any station's) from the stations taken, so that the relative rotations come about
 * different axes (the uniqueness conditions, paper Sec. III). -1 without a pool. */
static long by_spread(const guidance *g, int m)
{
    long best = -1;
    double best_angle = -1;
    for (size_t c = 0; c < g->n_pool; c++) {
        double nearest = M_PI;
        for (int i = 0; i < m; i++) {
            double a = axyb_rotation_angle_between(g->pool_rot[c], g->st_rot[i]);
            if (a < nearest)
                nearest = a;
        }
        if (nearest > best_angle) {
            best_angle = nearest;
            best = (long)c;
        }
    }
    return best;
}

static void set_next(const guidance *g, size_t idx, guidance_report *out)
{
    out->num_joints = g->model.joints;
    memcpy(out->next, g->pool + idx * (size_t)g->model.joints,
           (size_t)g->model.joints * sizeof out->next[0]);
}

/* "; next q = (a, b, ...) deg" (revolute joints in degrees, prismatic ones in length). */
static void append_next(const guidance *g, const guidance_report *r, char *s, size_t size)
{
    if (r->num_joints == 0)
        return;
    size_t n = strlen(s);
    n += (size_t)snprintf(s + n, n < size ? size - n : 0, "; next q = (");
    for (int j = 0; j < r->num_joints && n < size; j++) {
        int rev = g->model.link[j].type == AXYB_JOINT_REVOLUTE;
        n += (size_t)snprintf(s + n, size - n, "%s%.1f%s", j ? ", " : "",
                              rev ? r->next[j] * 180 / M_PI : r->next[j], rev ? "" : " len");
    }
    if (n < size)
        n += (size_t)snprintf(s + n, size - n, ") deg");
    if (r->next_std_max > 0 && n < size)
        snprintf(s + n, size - n, " -> %.3g max, %.3g RMS", r->next_std_max, r->next_std_rms);
}

void guidance_update(guidance *g, const policy_result *r, const store *st, guidance_report *out)
{
    memset(out, 0, sizeof *out);
    out->valid = 1;
    out->target = g->target;
    out->stations_needed = -1;
    int m = stations_of(g, st);
    if (m < 0) {
        snprintf(out->text, sizeof out->text, "guidance: out of memory");
        return;
    }
    out->pairs = m;
    const axyb_result *good = r->good;
    int predict = r->calibrated && !r->restored && good->has_covariance;
    if (!predict) {
        long c = by_spread(g, m);
        if (c >= 0)
            set_next(g, (size_t)c, out);
        if (r->calibrated && r->restored)
            snprintf(out->text, sizeof out->text,
                     "calibration restored from the state directory: no prediction until the "
                     "next solve");
        else if (r->calibrated)
            snprintf(out->text, sizeof out->text,
                     "method %s gives no covariance: no prediction (use ml or auto)",
                     axyb_method_name(good->method));
        else if (m < 3) {
            out->stations_needed = 3 - m;
            snprintf(out->text, sizeof out->text,
                     "need %d more station%s: at least 3, with rotations about 2 different axes",
                     3 - m, 3 - m == 1 ? "" : "s");
        } else {
            out->stations_needed = 1;
            snprintf(out->text, sizeof out->text,
                     "%d stations do not determine BASE and TOOL yet: need rotations about 2 "
                     "different axes",
                     m);
        }
        append_next(g, out, out->text, sizeof out->text);
        return;
    }
    out->pairs = (int)r->good_m;
    axyb_transform tool;
    axyb_transform_inverse(&good->X, &tool);
    /* The covariance as the solve gives it. With the noise estimated from m pairs' residuals
     * (the default) one might expect an optimistic prediction (the fit's 12 parameters shrink
     * the residuals), but bench/guidance measures the actual error at 1.0x the prediction from
     * m = 4 on (the robust estimator's median is not the shrunken mean square): no correction. */
    const double *cov = good->covariance;
    const double *ws = g->ws ? g->ws : g->stq;
    size_t nws = g->ws ? g->n_ws : (size_t)m;
    axyb_error e;
    if (nws == 0 || axyb_plan_tool_std(&g->model, &good->Y, &tool, cov, ws, nws, &out->std_max,
                                       &out->std_rms, &e) != AXYB_OK) {
        snprintf(out->text, sizeof out->text, "no prediction: %.200s",
                 nws ? e.message : "no workspace sample");
        return;
    }
    out->have_prediction = 1;
    if (g->n_pool > 0 && good->sigma_rot > 0 && good->sigma_pos > 0) {
        axyb_plan_options po;
        axyb_plan_options_default(&po);
        po.criterion = AXYB_PLAN_I_OPTIMAL; /* what the operator sees: the tool-point error */
        size_t best;
        if (axyb_plan_next(&g->model, &good->Y, &tool, cov, good->sigma_rot, good->sigma_pos,
                           g->pool, g->n_pool, ws, nws, &po, &best, &out->next_std_max,
                           &out->next_std_rms, &e) == AXYB_OK)
            set_next(g, best, out);
    }
    if (g->target > 0) {
        out->target_met = out->std_max <= g->target;
        if (out->target_met) {
            out->stations_needed = 0;
        } else if (out->num_joints > 0 && out->next_std_max <= g->target) {
            out->stations_needed = 1;
        } else {
            /* Independent stations of like quality: the covariance falls as 1/m, the std as
             * 1/sqrt(m); so m (std/target)^2 stations in all. */
            double ratio = out->std_max / g->target;
            double k = ceil(out->pairs * ratio * ratio - out->pairs - 1e-9);
            out->stations_needed = k < 1 ? 1 : k > 1e6 ? 1000000 : (int)k;
        }
    }
    if (g->target > 0 && out->target_met)
        snprintf(out->text, sizeof out->text,
                 "target %.3g met: predicted tool-point error %.3g max, %.3g RMS from %d pairs",
                 g->target, out->std_max, out->std_rms, out->pairs);
    else if (g->target > 0)
        snprintf(out->text, sizeof out->text,
                 "need ~%d more station%s for the target %.3g: predicted tool-point error %.3g "
                 "max, %.3g RMS from %d pairs",
                 out->stations_needed, out->stations_needed == 1 ? "" : "s", g->target,
                 out->std_max, out->std_rms, out->pairs);
    else
        snprintf(out->text, sizeof out->text,
                 "predicted tool-point error %.3g max, %.3g RMS from %d pairs", out->std_max,
                 out->std_rms, out->pairs);
    append_next(g, out, out->text, sizeof out->text);
}
