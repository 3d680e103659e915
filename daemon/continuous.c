/* axybd — calibration from continuous motion (see continuous.h). */
#include "continuous.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "axyb/formats.h"
#include "axyb/streams.h"
#include "axyb/transform.h"

/* A ring of samples of one stream: the newest at (head + n - 1) % cap. */
typedef struct ring {
    void *items;
    size_t size, cap, head, n;
    int64_t last_utime; /* of the newest sample ever added (INT64_MIN: none) */
} ring;

/* Times touched by interleaved samples, tracker clock, us: [lo, hi]. */
typedef struct span {
    int64_t lo, hi;
} span;

struct continuous {
    /* settings */
    axyb_robot_model model;
    axyb_stream_options opt;
    double window_s, interval_s, max_rate_hz;

    ring tracker, joints;
    int64_t max_future_us;
    int64_t max_age_us; /* 0 = any ([station] max_age; not for a replay) */
    source tsrc, jsrc;  /* the accepted publishers (source.h) */
    continuous_stats st;
    span spans[CONTINUOUS_SPANS]; /* sorted, disjoint, CONTINUOUS_SPAN_JOIN_US apart */
    size_t n_spans;
    int requested;                /* a SOLVE command: solve at the next tick */
    uint64_t added, added_at_job; /* samples taken: no new solve of an unchanged window */
    int64_t next_solve;           /* CLOCK_MONOTONIC us; 0 = at the first tick */

    /* The worker and what it shares with the loop, under mu. */
    pthread_t thread;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int busy; /* the job below is the worker's until it clears this */
    int done; /* result holds a finished solve not yet taken */
    int quit;
    int stop_job; /* the running solve is to stop (a reconfiguration replaces its arrays) */
    axyb_stream_pose *job_t;
    axyb_stream_joints *job_j;
    size_t job_nt, job_nj, job_cap_t, job_cap_j;
    axyb_robot_model job_model;
    axyb_stream_options job_opt;
    axyb_residual *job_res; /* job_cap_t: every pair's residual */
    size_t job_masked, job_spans;
    double job_masked_s;
    continuous_result result;
    double job_copy_ms; /* the loop's copy of the job's window */

    int have_good;
    continuous_result good;
};

static int64_t now_us(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static int ring_init(ring *r, size_t size, size_t cap)
{
    memset(r, 0, sizeof *r);
    r->items = calloc(cap, size);
    r->size = size;
    r->cap = cap;
    r->last_utime = INT64_MIN;
    return r->items ? 0 : -1;
}

static void *ring_at(const ring *r, size_t i)
{
    return (char *)r->items + ((r->head + i) % r->cap) * r->size;
}

/* Appends (the oldest is overwritten when full) and drops what is older than window_s. */
static void *ring_push(ring *r, int64_t utime, double window_s)
{
    if (r->n == r->cap) {
        r->head = (r->head + 1) % r->cap;
        r->n--;
    }
    void *slot = ring_at(r, r->n);
    r->n++;
    r->last_utime = utime;
    /* Every item starts with its int64_t utime (axyb_stream_pose, axyb_stream_joints). */
    int64_t oldest = utime - (int64_t)(window_s * 1e6);
    while (r->n > 1) {
        int64_t u;
        memcpy(&u, ring_at(r, 0), sizeof u);
        if (u >= oldest)
            break;
        r->head = (r->head + 1) % r->cap;
        r->n--;
    }
    return slot;
}

/* The ring's items, oldest first, into out (two memcpy at most). */
static void ring_copy(const ring *r, void *out)
{
    size_t first = r->cap - r->head < r->n ? r->cap - r->head : r->n;
    memcpy(out, (char *)r->items + r->head * r->size, first * r->size);
    memcpy((char *)out + first * r->size, r->items, (r->n - first) * r->size);
}

static int64_t ring_utime(const ring *r, size_t i)
{
    int64_t u;
    memcpy(&u, ring_at(r, i), sizeof u);
    return u;
}

/* Another publisher accepted (SOURCE_SWITCH): what the stream holds at or after utime goes. */
static void ring_rewind(ring *r, int64_t utime)
{
    while (r->n > 0 && ring_utime(r, r->n - 1) >= utime)
        r->n--;
    r->last_utime = r->n ? ring_utime(r, r->n - 1) : INT64_MIN;
}

/* A time touched by an interleaved sample: [lo, hi] joins the spans (see continuous.h). */
static void span_add(continuous *c, int64_t lo, int64_t hi)
{
    span *sp = c->spans;
    size_t n = c->n_spans, i = 0;
    while (i < n && sp[i].hi + CONTINUOUS_SPAN_JOIN_US < lo)
        i++;
    if (i < n && sp[i].lo - CONTINUOUS_SPAN_JOIN_US <= hi) {
        /* joins sp[i], and whatever it then reaches */
        if (lo < sp[i].lo)
            sp[i].lo = lo;
        if (hi > sp[i].hi)
            sp[i].hi = hi;
        size_t j = i + 1;
        while (j < n && sp[j].lo - CONTINUOUS_SPAN_JOIN_US <= sp[i].hi) {
            if (sp[j].hi > sp[i].hi)
                sp[i].hi = sp[j].hi;
            j++;
        }
        memmove(&sp[i + 1], &sp[j], (n - j) * sizeof *sp);
        c->n_spans = n - (j - i - 1);
        return;
    }
    if (n == CONTINUOUS_SPANS) {
        /* Full: the nearer neighbour grows over it (the time between is refused too). */
        size_t k = i == n || (i > 0 && lo - sp[i - 1].hi < sp[i].lo - hi) ? i - 1 : i;
        if (lo < sp[k].lo)
            sp[k].lo = lo;
        if (hi > sp[k].hi)
            sp[k].hi = hi;
        return;
    }
    memmove(&sp[i + 1], &sp[i], (n - i) * sizeof *sp);
    sp[i] = (span){lo, hi};
    c->n_spans = n + 1;
}

/* An interleaved sample at utime, its stream at `at` when it came (tracker or joint clock). */
static void mark(continuous *c, int tracker, int64_t utime, int64_t at, const char *why)
{
    if (tracker)
        c->st.interleaved_tracker++;
    else
        c->st.interleaved_joints++;
    snprintf(c->st.last_interleaved, sizeof c->st.last_interleaved, "%s stream: %s",
             tracker ? "tracker" : "joint", why);
    /* A joint time t pairs with tracker times t + delta, |delta| <= max_offset_ms. */
    int64_t w = tracker ? 0 : (int64_t)(c->opt.max_offset_ms * 1000.0);
    span_add(c, utime - w, utime + w);
    span_add(c, at - w, at + w);
}

/* 0: the sample is the stream's (its ring rewound on a switch of publisher); -1: set aside. */
static int admit(continuous *c, int tracker, const char *id_a, const char *id_b,
                 sample_sender sender, int64_t frame, int64_t utime, int64_t now_us)
{
    ring *r = tracker ? &c->tracker : &c->joints;
    if (utime > now_us + c->max_future_us) {
        c->st.dropped_future++;
        return -1;
    }
    if (c->max_age_us > 0 && utime < now_us - c->max_age_us) { /* a recording sent again */
        c->st.dropped_stale++;
        snprintf(c->st.last_stale, sizeof c->st.last_stale,
                 "%s sample stamped %.1f s before the host clock (max_age %g s)",
                 tracker ? "tracker" : "joint", (now_us - utime) / 1e6, c->max_age_us / 1e6);
        return -1;
    }
    char why[140];
    switch (source_admit(tracker ? &c->tsrc : &c->jsrc, id_a, id_b, sender, frame, utime,
                         r->last_utime, now_us, why, sizeof why)) {
    case SOURCE_ACCEPT:
        return 0;
    case SOURCE_SWITCH:
        c->st.source_switches++;
        ring_rewind(r, utime);
        return 0;
    case SOURCE_REPEAT:
        c->st.dropped_repeats++;
        return -1;
    case SOURCE_INTERLEAVED:
        break;
    }
    mark(c, tracker, utime, r->last_utime == INT64_MIN ? utime : r->last_utime, why);
    return -1;
}

/* The job's tracker samples within a span, and the nearest one either side, become
 * dropouts (the solve's guard_ms then keeps pairs off them too); the spans the window has left
 * behind are forgotten. On the loop, with the job just copied. */
static void mask_job(continuous *c)
{
    c->job_masked = c->job_spans = 0;
    c->job_masked_s = 0;
    if (c->job_nt == 0)
        return;
    axyb_stream_pose *t = c->job_t;
    size_t nt = c->job_nt, keep = 0;
    int64_t first = t[0].utime, last = t[nt - 1].utime;
    for (size_t k = 0; k < c->n_spans; k++) {
        span sp = c->spans[k];
        if (sp.hi < first)
            continue; /* behind the window: forgotten */
        c->spans[keep++] = sp;
        if (sp.lo > last)
            continue; /* ahead of it (a sample stamped in the future): kept for later */
        c->job_spans++;
        c->job_masked_s += ((sp.hi < last ? sp.hi : last) - (sp.lo > first ? sp.lo : first)) / 1e6;
        size_t lo = 0, hi = nt; /* the first sample at or after sp.lo */
        while (lo < hi) {
            size_t mid = lo + (hi - lo) / 2;
            if (t[mid].utime < sp.lo)
                lo = mid + 1;
            else
                hi = mid;
        }
        size_t i = lo > 0 ? lo - 1 : 0; /* the one before the span too */
        for (; i < nt && t[i].utime <= sp.hi; i++) {
            if (t[i].visible)
                c->job_masked++;
            t[i].visible = 0;
        }
        if (i < nt && t[i].visible) { /* and the one after it */
            c->job_masked++;
            t[i].visible = 0;
        }
    }
    c->n_spans = keep;
}

/* Every pair's residuals (the worker's job_res) into res's bounded set (continuous.h). */
static void keep_residuals(const axyb_residual *all, size_t m, continuous_result *res)
{
    size_t n = m < CONTINUOUS_RESIDUALS ? m : CONTINUOUS_RESIDUALS;
    for (size_t k = 0; k < n; k++)
        res->res[k] = all[m <= CONTINUOUS_RESIDUALS ? k : k * m / CONTINUOUS_RESIDUALS];
    res->num_res = n;
    res->outliers = 0;
    for (size_t i = 0; i < m; i++)
        res->outliers += all[i].outlier != 0;
}

/* axyb_stream_options.cancel: polled by the solve between its steps, on the worker. A stop or a
 * reconfiguration then waits a fraction of a solve, not a whole one (seconds for a long window). */
static int worker_cancel(void *user)
{
    continuous *c = user;
    pthread_mutex_lock(&c->mu);
    int stop = c->quit || c->stop_job;
    pthread_mutex_unlock(&c->mu);
    return stop;
}

static void *worker(void *arg)
{
    continuous *c = arg;
    pthread_mutex_lock(&c->mu);
    for (;;) {
        while (!c->busy && !c->quit)
            pthread_cond_wait(&c->cv, &c->mu);
        if (c->quit)
            break;
        pthread_mutex_unlock(&c->mu);
        /* The job's arrays are the worker's while busy: the loop does not touch them. */
        continuous_result res;
        memset(&res, 0, sizeof res);
        res.tracker_samples = c->job_nt;
        res.joint_samples = c->job_nj;
        if (c->job_nj > 1)
            res.window_s = (c->job_j[c->job_nj - 1].utime - c->job_j[0].utime) / 1e6;
        int64_t w0 = now_us(CLOCK_MONOTONIC), c0 = now_us(CLOCK_THREAD_CPUTIME_ID);
        axyb_error e;
        memset(&e, 0, sizeof e);
        res.masked = c->job_masked;
        res.spans = c->job_spans;
        res.masked_s = c->job_masked_s;
        res.status = axyb_stream_solve(&c->job_model, c->job_t, c->job_nt, c->job_j, c->job_nj,
                                       &c->job_opt, &res.r, c->job_res, c->job_cap_t, &e);
        res.solve_ms = (now_us(CLOCK_MONOTONIC) - w0) / 1e3;
        res.cpu_ms = (now_us(CLOCK_THREAD_CPUTIME_ID) - c0) / 1e3;
        if (res.status == AXYB_OK) /* pairs <= tracker samples = job_cap_t at most */
            keep_residuals(c->job_res, res.r.pairs < c->job_cap_t ? res.r.pairs : c->job_cap_t,
                           &res);
        else
            snprintf(res.message, sizeof res.message, "%s: %s", axyb_status_name(res.status),
                     e.message);
        pthread_mutex_lock(&c->mu);
        res.copy_ms = c->job_copy_ms;
        c->busy = 0;
        if (res.status != AXYB_ECANCELLED) { /* a cancelled solve has no result to take */
            c->result = res;
            c->done = 1;
        }
    }
    pthread_mutex_unlock(&c->mu);
    return NULL;
}

static void settings_from(continuous *c, const config *cfg)
{
    c->model = cfg->model;
    c->window_s = cfg->cont_window_s;
    c->interval_s = cfg->cont_solve_interval_s;
    c->max_rate_hz = cfg->cont_max_rate_hz;
    axyb_stream_options_default(&c->opt);
    c->opt.max_offset_ms = cfg->cont_max_offset_ms;
    c->opt.pair_spacing_ms = cfg->cont_pair_spacing_ms;
    c->opt.dejitter = cfg->cont_dejitter;
    axyb_method m;
    axyb_error e;
    if (axyb_method_from_name(cfg->method, &m, &e) == AXYB_OK)
        c->opt.solve.method = m;
    c->opt.solve.sigma_rot = cfg->sigma_rot_deg * M_PI / 180.0;
    c->opt.solve.sigma_pos = cfg->sigma_pos;
    c->opt.solve.robust = cfg->robust;
    c->max_future_us = (int64_t)(cfg->max_future * 1e6);
    c->max_age_us = (int64_t)(config_max_age(cfg) * 1e6);
}

static size_t capacity(const config *cfg)
{
    return (size_t)ceil(cfg->cont_window_s * cfg->cont_max_rate_hz) + 1;
}

static void buffers_free(continuous *c)
{
    free(c->tracker.items);
    free(c->joints.items);
    free(c->job_t);
    free(c->job_j);
    free(c->job_res);
    c->tracker.items = c->joints.items = NULL;
    c->job_t = NULL;
    c->job_j = NULL;
    c->job_res = NULL;
}

static int buffers_alloc(continuous *c, size_t cap)
{
    int bad = ring_init(&c->tracker, sizeof(axyb_stream_pose), cap) != 0;
    bad |= ring_init(&c->joints, sizeof(axyb_stream_joints), cap) != 0;
    c->job_t = calloc(cap, sizeof *c->job_t);
    c->job_j = calloc(cap, sizeof *c->job_j);
    c->job_res = calloc(cap, sizeof *c->job_res);
    c->job_cap_t = c->job_cap_j = cap;
    if (bad || !c->job_t || !c->job_j || !c->job_res) {
        buffers_free(c);
        return -1;
    }
    return 0;
}

continuous *continuous_create(const config *cfg, char *err, size_t err_len)
{
    continuous *c = calloc(1, sizeof *c);
    if (c == NULL || buffers_alloc(c, capacity(cfg)) != 0) {
        free(c);
        snprintf(err, err_len, "continuous: out of memory for a %g s window at %g Hz",
                 cfg->cont_window_s, cfg->cont_max_rate_hz);
        return NULL;
    }
    settings_from(c, cfg);
    pthread_mutex_init(&c->mu, NULL);
    pthread_cond_init(&c->cv, NULL);
    int rc = pthread_create(&c->thread, NULL, worker, c);
    if (rc != 0) {
        snprintf(err, err_len, "continuous: pthread_create: %s", strerror(rc));
        pthread_mutex_destroy(&c->mu);
        pthread_cond_destroy(&c->cv);
        buffers_free(c);
        free(c);
        return NULL;
    }
    pthread_setname_np(c->thread, "axybd-solve"); /* top -H, /proc/PID/task/TID/comm */
    return c;
}

void continuous_destroy(continuous *c)
{
    if (c == NULL)
        return;
    pthread_mutex_lock(&c->mu);
    c->quit = 1;
    pthread_cond_signal(&c->cv);
    pthread_mutex_unlock(&c->mu);
    pthread_join(c->thread, NULL);
    pthread_mutex_destroy(&c->mu);
    pthread_cond_destroy(&c->cv);
    buffers_free(c);
    free(c);
}

int continuous_configure(continuous *c, const config *cfg, char *err, size_t err_len)
{
    size_t cap = capacity(cfg);
    if (cap != c->tracker.cap || cfg->model.joints != c->model.joints) {
        /* The worker may be reading the job arrays: stop its solve and wait before replacing them.
         */
        pthread_mutex_lock(&c->mu);
        c->stop_job = 1;
        while (c->busy) {
            pthread_mutex_unlock(&c->mu);
            struct timespec ts = {0, 1000000};
            nanosleep(&ts, NULL);
            pthread_mutex_lock(&c->mu);
        }
        c->stop_job = 0;
        ring ot = c->tracker, oj = c->joints;
        axyb_stream_pose *jt = c->job_t;
        axyb_stream_joints *jj = c->job_j;
        axyb_residual *jr = c->job_res;
        size_t cap_t = c->job_cap_t, cap_j = c->job_cap_j;
        if (buffers_alloc(c, cap) != 0) {
            c->tracker = ot;
            c->joints = oj;
            c->job_t = jt;
            c->job_j = jj;
            c->job_res = jr;
            c->job_cap_t = cap_t;
            c->job_cap_j = cap_j;
            pthread_mutex_unlock(&c->mu);
            snprintf(err, err_len, "continuous: out of memory for a %g s window at %g Hz",
                     cfg->cont_window_s, cfg->cont_max_rate_hz);
            return -1;
        }
        free(ot.items);
        free(oj.items);
        free(jt);
        free(jj);
        free(jr);
        pthread_mutex_unlock(&c->mu);
    }
    settings_from(c, cfg);
    return 0;
}

void continuous_add_tracker(continuous *c, const tracker_sample *s, int64_t now_us)
{
    if (admit(c, 1, s->tracker_id, s->target_id, s->sender, s->frame, s->utime, now_us) != 0)
        return;
    c->added++;
    axyb_stream_pose *p = ring_push(&c->tracker, s->utime, c->window_s);
    memset(p, 0, sizeof *p);
    p->utime = s->utime;
    p->visible = s->visible != 0;
    axyb_quat q = {s->orientation[0], s->orientation[1], s->orientation[2], s->orientation[3]};
    axyb_quat_to_matrix(&q, p->A.R);
    memcpy(p->A.t, s->position, sizeof p->A.t);
}

void continuous_add_joints(continuous *c, const joint_sample *s, int64_t now_us)
{
    if (s->num_joints != c->model.joints) {
        c->st.dropped_joints++;
        return;
    }
    if (admit(c, 0, "", s->robot_id, s->sender, -1, s->utime, now_us) != 0)
        return;
    c->added++;
    axyb_stream_joints *j = ring_push(&c->joints, s->utime, c->window_s);
    memset(j, 0, sizeof *j);
    j->utime = s->utime;
    memcpy(j->q, s->position, (size_t)s->num_joints * sizeof(double));
}

void continuous_clear(continuous *c)
{
    c->tracker.n = c->tracker.head = 0;
    c->joints.n = c->joints.head = 0;
    c->next_solve = 0;
}

int continuous_tick(continuous *c, int64_t now)
{
    if (c->next_solve == 0)
        c->next_solve = now + (int64_t)(c->interval_s * 1e6);
    int due = c->requested || (now >= c->next_solve && c->added != c->added_at_job);
    if (!due || c->tracker.n < 2 || c->joints.n < 2)
        return 0;
    pthread_mutex_lock(&c->mu);
    if (c->busy) {
        pthread_mutex_unlock(&c->mu);
        return 0; /* the last one is still running: the next tick tries again */
    }
    int64_t t0 = now_us(CLOCK_MONOTONIC);
    ring_copy(&c->tracker, c->job_t);
    ring_copy(&c->joints, c->job_j);
    c->job_nt = c->tracker.n;
    c->job_nj = c->joints.n;
    c->job_model = c->model;
    c->job_opt = c->opt;
    c->job_opt.cancel = worker_cancel;
    c->job_opt.cancel_user = c;
    mask_job(c);
    c->job_copy_ms = (now_us(CLOCK_MONOTONIC) - t0) / 1e3;
    c->added_at_job = c->added;
    c->busy = 1;
    pthread_cond_signal(&c->cv);
    pthread_mutex_unlock(&c->mu);
    c->next_solve = now + (int64_t)(c->interval_s * 1e6);
    c->requested = 0;
    return 1;
}

int continuous_request(continuous *c)
{
    if (c->tracker.n < 2 || c->joints.n < 2)
        return -1;
    c->requested = 1;
    return 0;
}

int continuous_take(continuous *c, continuous_result *out)
{
    pthread_mutex_lock(&c->mu);
    int done = c->done;
    if (done) {
        *out = c->result;
        c->done = 0;
    }
    pthread_mutex_unlock(&c->mu);
    if (done && out->status == AXYB_OK) {
        c->good = *out;
        c->have_good = 1;
    }
    return done;
}

const continuous_result *continuous_good(const continuous *c)
{
    return c->have_good ? &c->good : NULL;
}

char *continuous_json(const continuous *c)
{
    if (!c->have_good)
        return NULL;
    char *base = axyb_calibration_json(&c->good.r.result, NULL, 0);
    if (base == NULL)
        return NULL;
    char *out = axyb_time_offset_json_append(base, c->good.r.tracker_late_ms, c->good.r.std_ms);
    free(base);
    return out;
}

uint64_t continuous_dropped(const continuous *c)
{
    return c->st.dropped_future + c->st.dropped_stale + c->st.dropped_repeats +
           c->st.dropped_joints;
}

void continuous_get_stats(const continuous *c, continuous_stats *out)
{
    *out = c->st;
    out->spans = c->n_spans;
}

void continuous_window(const continuous *c, size_t *tracker, size_t *joints, size_t *capacity)
{
    *tracker = c->tracker.n;
    *joints = c->joints.n;
    *capacity = c->tracker.cap;
}
