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
    int64_t last_utime; /* of the newest sample ever added (0: none) */
} ring;

struct continuous {
    /* settings */
    axyb_robot_model model;
    axyb_stream_options opt;
    double window_s, interval_s, max_rate_hz;

    ring tracker, joints;
    uint64_t dropped;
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
        res.status = axyb_stream_solve(&c->job_model, c->job_t, c->job_nt, c->job_j, c->job_nj,
                                       &c->job_opt, &res.r, NULL, 0, &e);
        res.solve_ms = (now_us(CLOCK_MONOTONIC) - w0) / 1e3;
        res.cpu_ms = (now_us(CLOCK_THREAD_CPUTIME_ID) - c0) / 1e3;
        if (res.status != AXYB_OK)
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
    c->tracker.items = c->joints.items = NULL;
    c->job_t = NULL;
    c->job_j = NULL;
}

static int buffers_alloc(continuous *c, size_t cap)
{
    int bad = ring_init(&c->tracker, sizeof(axyb_stream_pose), cap) != 0;
    bad |= ring_init(&c->joints, sizeof(axyb_stream_joints), cap) != 0;
    c->job_t = calloc(cap, sizeof *c->job_t);
    c->job_j = calloc(cap, sizeof *c->job_j);
    c->job_cap_t = c->job_cap_j = cap;
    if (bad || !c->job_t || !c->job_j) {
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
        if (buffers_alloc(c, cap) != 0) {
            c->tracker = ot;
            c->joints = oj;
            c->job_t = jt;
            c->job_j = jj;
            pthread_mutex_unlock(&c->mu);
            snprintf(err, err_len, "continuous: out of memory for a %g s window at %g Hz",
                     cfg->cont_window_s, cfg->cont_max_rate_hz);
            return -1;
        }
        free(ot.items);
        free(oj.items);
        free(jt);
        free(jj);
        pthread_mutex_unlock(&c->mu);
    }
    settings_from(c, cfg);
    return 0;
}

void continuous_add_tracker(continuous *c, const tracker_sample *s)
{
    if (s->utime <= c->tracker.last_utime) {
        c->dropped++;
        return;
    }
    c->added++;
    axyb_stream_pose *p = ring_push(&c->tracker, s->utime, c->window_s);
    memset(p, 0, sizeof *p);
    p->utime = s->utime;
    p->visible = s->visible != 0;
    axyb_quat q = {s->orientation[0], s->orientation[1], s->orientation[2], s->orientation[3]};
    axyb_quat_to_matrix(&q, p->A.R);
    memcpy(p->A.t, s->position, sizeof p->A.t);
}

void continuous_add_joints(continuous *c, const joint_sample *s)
{
    if (s->utime <= c->joints.last_utime || s->num_joints != c->model.joints) {
        c->dropped++;
        return;
    }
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
    if (now < c->next_solve || c->tracker.n < 2 || c->joints.n < 2 || c->added == c->added_at_job)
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
    c->job_copy_ms = (now_us(CLOCK_MONOTONIC) - t0) / 1e3;
    c->added_at_job = c->added;
    c->busy = 1;
    pthread_cond_signal(&c->cv);
    pthread_mutex_unlock(&c->mu);
    c->next_solve = now + (int64_t)(c->interval_s * 1e6);
    return 1;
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
    return c->dropped;
}

void continuous_window(const continuous *c, size_t *tracker, size_t *joints, size_t *capacity)
{
    *tracker = c->tracker.n;
    *joints = c->joints.n;
    *capacity = c->tracker.cap;
}
