/* axybd — station detection (see station.h for the rules). */
#include "station.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Ring capacity per stream: at 1 kHz it holds 8 s, well over settle_s + max_latency_s. */
#define RING   8192
#define EVENTS 8
/* A still period at least this fraction of settle_s long is a robot that has (nearly) stopped;
 * shorter ones are the motion between stations (at 1 kHz a moving robot starts a new still
 * period nearly every sample). */
#define CREEP_MIN 0.1
/* Interleaved samples remembered for judging windows; older ones are summed up in lost_hi. */
#define MARKS 512

typedef struct jrec {
    int64_t utime;
    double q[SAMPLE_MAX_JOINTS];
} jrec;

typedef struct trec {
    int64_t utime;
    int visible;
    double p[3];
    double q[4];
    double err;
} trec;

typedef enum phase { PHASE_IDLE, PHASE_MOVING, PHASE_SETTLING, PHASE_CAPTURED } phase;

/* An interleaved sample: its own utime, and the time its stream had reached when it came. */
typedef struct mark {
    int64_t utime, at;
} mark;

struct station {
    station_params prm;
    jrec *jr;
    trec *tr;
    size_t jhead, jcount; /* jhead: index of the oldest */
    size_t thead, tcount;
    int num_joints;
    int64_t jlast, tlast; /* utime of the newest kept sample; INT64_MIN = none */

    /* The current still period: joints within joint_still since cand_start. */
    int cand_active;
    int64_t cand_start;
    double cand_min[SAMPLE_MAX_JOINTS], cand_max[SAMPLE_MAX_JOINTS];
    uint64_t period;     /* id of the current still period */
    int captured;        /* the current still period gave its pair */
    int64_t try_start;   /* start of the next window to judge in this still period */
    station_reject fail; /* last failed window of this still period */
    char fail_msg[160];

    /* Creep: consecutive still periods that each lasted at least CREEP_MIN of settle_s but
     * ended (a joint drifted past joint_still) before any window could be judged. */
    int creep_active;
    int64_t creep_start, creep_end; /* first still sample, last still sample */
    int64_t creep_longest;          /* the longest of its still periods */
    /* Gaps in the joint stream inside the episode: a dwell cut into pieces by lost samples goes
     * on across them while the joints come back where they were (creep_q). */
    int creep_gaps;
    double creep_q[SAMPLE_MAX_JOINTS];

    /* A complete still window waiting for the tracker stream to reach its end. It outlives its
     * still period: the joints may well move on before a lagging tracker stream arrives. */
    int pending;
    int64_t pend_start, pend_end;
    uint64_t pend_period;
    int64_t pend_still_end; /* last still joint sample of its period once that ended */
    int silent;             /* station_on_silence: no more samples are coming for now */

    /* Interleaved publishers (see station.h). */
    source tsrc, jsrc;
    mark marks[MARKS];
    size_t mark_next, mark_count;
    int64_t lost_hi; /* the latest time of a mark that fell out of the ring; INT64_MIN = none */

    station_event events[EVENTS];
    int ev_head, ev_count;
    double (*qbuf)[4]; /* scratch for the quaternion mean */

    station_stats st;
};

static const char *phase_name(phase p)
{
    switch (p) {
    case PHASE_IDLE:
        return "idle";
    case PHASE_MOVING:
        return "moving";
    case PHASE_SETTLING:
        return "settling";
    case PHASE_CAPTURED:
        return "station";
    }
    return "idle";
}

station *station_create(const station_params *params)
{
    station *s = calloc(1, sizeof *s);
    if (s == NULL)
        return NULL;
    s->jr = malloc(RING * sizeof *s->jr);
    s->tr = malloc(RING * sizeof *s->tr);
    s->qbuf = malloc(RING * sizeof *s->qbuf);
    if (s->jr == NULL || s->tr == NULL || s->qbuf == NULL) {
        station_destroy(s);
        return NULL;
    }
    s->prm = *params;
    s->jlast = s->tlast = s->lost_hi = INT64_MIN;
    return s;
}

void station_get_params(const station *s, station_params *out)
{
    *out = s->prm;
}

int station_params_equal(const station_params *a, const station_params *b)
{
    return a->settle_s == b->settle_s && a->joint_still_rad == b->joint_still_rad &&
           a->spread_pos == b->spread_pos && a->spread_rot_rad == b->spread_rot_rad &&
           a->min_samples == b->min_samples && a->max_dropout == b->max_dropout &&
           a->max_latency_s == b->max_latency_s && a->max_future_s == b->max_future_s &&
           a->max_age_s == b->max_age_s && a->auto_detect == b->auto_detect;
}

void station_destroy(station *s)
{
    if (s == NULL)
        return;
    free(s->jr);
    free(s->tr);
    free(s->qbuf);
    free(s);
}

static int64_t us(double seconds)
{
    return (int64_t)llround(seconds * 1e6);
}

static void push_event(station *s, const station_event *ev)
{
    if (ev->kind == STATION_EVENT_PAIR) {
        s->st.pairs++;
    } else {
        s->st.rejected++;
        if (ev->reason == STATION_REJECT_HIDDEN)
            s->st.rejected_hidden++;
        else if (ev->reason == STATION_REJECT_MOVED)
            s->st.rejected_moved++;
        else if (ev->reason == STATION_REJECT_INTERLEAVED)
            s->st.rejected_interleaved++;
        else if (ev->reason == STATION_REJECT_GAPS)
            s->st.rejected_gaps++;
        else
            s->st.rejected_moving++;
        snprintf(s->st.last_rejection, sizeof s->st.last_rejection, "%s", ev->message);
    }
    if (s->ev_count == EVENTS) { /* the caller drains after every sample; never expected */
        s->ev_head = (s->ev_head + 1) % EVENTS;
        s->ev_count--;
    }
    s->events[(s->ev_head + s->ev_count) % EVENTS] = *ev;
    s->ev_count++;
}

int station_has_event(const station *s)
{
    return s->ev_count > 0;
}

int station_next_event(station *s, station_event *out)
{
    if (s->ev_count == 0)
        return 0;
    *out = s->events[s->ev_head];
    s->ev_head = (s->ev_head + 1) % EVENTS;
    s->ev_count--;
    return 1;
}

static void quat_mul(const double a[4], const double b[4], double o[4])
{
    o[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    o[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    o[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    o[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

double station_quat_angle(const double a[4], const double b[4])
{
    /* r = conj(a) b; atan2 keeps precision for the tiny angles a station sees (acos does not). */
    const double ac[4] = {a[0], -a[1], -a[2], -a[3]};
    double r[4];
    quat_mul(ac, b, r);
    double v = sqrt(r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
    return 2.0 * atan2(v, fabs(r[0]));
}

void station_quat_mean(const double (*q)[4], int n, double out[4])
{
    /* M = sum q q^T is invariant under q -> -q; its dominant eigenvector is the mean. For a
     * cluster of rotations the eigenvalue gap is large (about n against n * spread^2), so power
     * iteration from one member converges in a few steps. */
    double M[4][4] = {{0}};
    for (int i = 0; i < n; i++)
        for (int r = 0; r < 4; r++)
            for (int c = 0; c < 4; c++)
                M[r][c] += q[i][r] * q[i][c];
    double v[4] = {q[0][0], q[0][1], q[0][2], q[0][3]};
    for (int it = 0; it < 200; it++) {
        double w[4] = {0};
        for (int r = 0; r < 4; r++)
            for (int c = 0; c < 4; c++)
                w[r] += M[r][c] * v[c];
        double norm = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3]);
        double change = 0;
        for (int k = 0; k < 4; k++) {
            w[k] /= norm;
            change += (w[k] - v[k]) * (w[k] - v[k]);
            v[k] = w[k];
        }
        if (change < 1e-30)
            break;
    }
    double sign = v[0] < 0 ? -1.0 : 1.0;
    for (int k = 0; k < 4; k++)
        out[k] = sign * v[k];
}

/* Interleaved samples that touch [ws, we] (by their utime or by when they came); a window whose
 * marks may have been overwritten counts as touched. */
static int marks_in(const station *s, int64_t ws, int64_t we)
{
    int n = 0;
    for (size_t i = 0; i < s->mark_count; i++) {
        const mark *m = &s->marks[i];
        if ((m->utime >= ws && m->utime <= we) || (m->at >= ws && m->at <= we))
            n++;
    }
    if (n == 0 && s->lost_hi >= ws)
        n = 1;
    return n;
}

/* Judges the window [ws, we]: fills ev with a PAIR or a REJECTED. check_joints: also require the
 * joints to be still over it (capture by command; the detector guarantees it otherwise). */
static void judge(station *s, int64_t ws, int64_t we, int check_joints, station_event *ev)
{
    memset(ev, 0, sizeof *ev);
    station_pair *pr = &ev->pair;
    pr->t_start = ws;
    pr->t_end = we;
    pr->num_joints = s->num_joints;
    pr->error_rms = -1;

    double jmin[SAMPLE_MAX_JOINTS], jmax[SAMPLE_MAX_JOINTS];
    for (int k = 0; k < s->num_joints; k++) {
        jmin[k] = INFINITY;
        jmax[k] = -INFINITY;
    }
    for (size_t i = 0; i < s->jcount; i++) {
        const jrec *j = &s->jr[(s->jhead + i) % RING];
        if (j->utime < ws || j->utime > we)
            continue;
        pr->joint_samples++;
        for (int k = 0; k < s->num_joints; k++) {
            pr->q[k] += j->q[k];
            jmin[k] = fmin(jmin[k], j->q[k]);
            jmax[k] = fmax(jmax[k], j->q[k]);
        }
    }
    ev->kind = STATION_EVENT_REJECTED;
    if (pr->joint_samples == 0) {
        ev->reason = STATION_REJECT_NO_DATA;
        snprintf(ev->message, sizeof ev->message, "no joint samples in the window");
        return;
    }
    double excursion = 0;
    for (int k = 0; k < s->num_joints; k++) {
        pr->q[k] /= pr->joint_samples;
        excursion = fmax(excursion, jmax[k] - jmin[k]);
    }
    if (check_joints && excursion > s->prm.joint_still_rad) {
        ev->reason = STATION_REJECT_MOVING;
        snprintf(ev->message, sizeof ev->message,
                 "robot moving: joint excursion %.4f deg > %.4f deg", excursion * 180 / M_PI,
                 s->prm.joint_still_rad * 180 / M_PI);
        return;
    }
    int foreign = marks_in(s, ws, we);
    if (foreign > 0) {
        ev->reason = STATION_REJECT_INTERLEAVED;
        snprintf(ev->message, sizeof ev->message,
                 "interleaved sources: %d sample%s of another publisher in the window (%.80s)",
                 foreign, foreign == 1 ? "" : "s", s->st.last_interleaved);
        return;
    }

    int nv = 0;
    double err_sum = 0;
    int err_n = 0;
    for (size_t i = 0; i < s->tcount; i++) {
        const trec *t = &s->tr[(s->thead + i) % RING];
        if (t->utime < ws || t->utime > we)
            continue;
        pr->tracker_samples++;
        if (!t->visible)
            continue;
        for (int k = 0; k < 3; k++)
            pr->position[k] += t->p[k];
        memcpy(s->qbuf[nv], t->q, sizeof t->q);
        nv++;
        if (t->err >= 0) {
            err_sum += t->err;
            err_n++;
        }
    }
    pr->tracker_visible = nv;
    double dropout =
        pr->tracker_samples ? (double)(pr->tracker_samples - nv) / pr->tracker_samples : 1.0;
    if (nv < s->prm.min_samples || dropout > s->prm.max_dropout) {
        ev->reason = STATION_REJECT_HIDDEN;
        snprintf(ev->message, sizeof ev->message,
                 "tracker hidden: %d of %d samples visible (need %d, dropout at most %.0f%%)", nv,
                 pr->tracker_samples, s->prm.min_samples, s->prm.max_dropout * 100);
        return;
    }
    for (int k = 0; k < 3; k++)
        pr->position[k] /= nv;
    station_quat_mean((const double(*)[4])s->qbuf, nv, pr->orientation);
    if (err_n > 0)
        pr->error_rms = err_sum / err_n;
    for (int i = 0; i < nv; i++)
        pr->spread_rot = fmax(pr->spread_rot, station_quat_angle(pr->orientation, s->qbuf[i]));
    for (size_t i = 0; i < s->tcount; i++) {
        const trec *t = &s->tr[(s->thead + i) % RING];
        if (t->utime < ws || t->utime > we || !t->visible)
            continue;
        double d2 = 0;
        for (int k = 0; k < 3; k++)
            d2 += (t->p[k] - pr->position[k]) * (t->p[k] - pr->position[k]);
        pr->spread_pos = fmax(pr->spread_pos, sqrt(d2));
    }
    if (pr->spread_pos > s->prm.spread_pos) {
        ev->reason = STATION_REJECT_MOVED;
        snprintf(ev->message, sizeof ev->message, "tracker moved: position spread %.3g > %.3g",
                 pr->spread_pos, s->prm.spread_pos);
        return;
    }
    if (pr->spread_rot > s->prm.spread_rot_rad) {
        ev->reason = STATION_REJECT_MOVED;
        snprintf(ev->message, sizeof ev->message,
                 "tracker moved: rotation spread %.4f deg > %.4f deg", pr->spread_rot * 180 / M_PI,
                 s->prm.spread_rot_rad * 180 / M_PI);
        return;
    }
    ev->kind = STATION_EVENT_PAIR;
    ev->reason = STATION_REJECT_NONE;
}

static void push_rejection(station *s, station_reject reason, const char *msg)
{
    station_event ev;
    memset(&ev, 0, sizeof ev);
    ev.kind = STATION_EVENT_REJECTED;
    ev.reason = reason;
    snprintf(ev.message, sizeof ev.message, "%s", msg);
    push_event(s, &ev);
}

/* Ends a creep episode; one that lasted a whole settle_s is a station the robot never stood
 * still for: rejected once as "robot moved". */
static void creep_close(station *s)
{
    if (s->creep_active && s->creep_end - s->creep_start >= us(s->prm.settle_s)) {
        char msg[160];
        if (s->creep_gaps > 0)
            snprintf(msg, sizeof msg,
                     "joint samples missing: still for %.2f s, cut by %d gap%s of the joint "
                     "stream into pieces of at most %.2f s (settle_time %.2f s)",
                     (s->creep_end - s->creep_start) / 1e6, s->creep_gaps,
                     s->creep_gaps == 1 ? "" : "s", s->creep_longest / 1e6, s->prm.settle_s);
        else
            snprintf(msg, sizeof msg,
                     "robot moved: joints crept for %.2f s, still for at most %.2f s at a time "
                     "(settle_time %.2f s, joint_still %.4f deg)",
                     (s->creep_end - s->creep_start) / 1e6, s->creep_longest / 1e6, s->prm.settle_s,
                     s->prm.joint_still_rad * 180 / M_PI);
        push_rejection(s, s->creep_gaps > 0 ? STATION_REJECT_GAPS : STATION_REJECT_MOVING, msg);
    }
    s->creep_active = 0;
    s->creep_gaps = 0;
}

/* The still period ends (the joints moved, or their stream had a gap). A period whose windows
 * all failed is rejected once, with the last reason; a window still waiting for the tracker is
 * judged when the tracker catches up. A period too short for any window joins the creep
 * episode when it lasted CREEP_MIN of settle_s, and ends it otherwise (or after a gap); a
 * period that had a window judged stands for the station itself, so the creep before it (the
 * robot coming to rest) is not counted. */
static void still_end(station *s, int64_t last_still, int gap)
{
    int judged = s->captured || s->fail != STATION_REJECT_NONE ||
                 (s->pending && s->pend_period == s->period);
    int64_t len = last_still - s->cand_start;
    if (!judged && len >= us(s->prm.settle_s) && s->prm.auto_detect) {
        /* Still long enough for a window, but none was judged: the one window that may wait
         * for the tracker was an earlier station's, still waiting when this one ended. */
        char msg[160];
        snprintf(msg, sizeof msg,
                 "tracker late: still for %.2f s, ended while an earlier station's window still "
                 "waited for the tracker stream (max_latency %.2f s)",
                 len / 1e6, s->prm.max_latency_s);
        push_rejection(s, STATION_REJECT_HIDDEN, msg);
    }
    if (judged || len >= us(s->prm.settle_s) || !s->prm.auto_detect) {
        s->creep_active = 0; /* still long enough: not a creep (capture mode: not judged here) */
        s->creep_gaps = 0;
    } else if (len >= (int64_t)llround(CREEP_MIN * us(s->prm.settle_s))) {
        if (!s->creep_active) {
            s->creep_active = 1;
            s->creep_start = s->cand_start;
            s->creep_longest = 0;
            s->creep_gaps = 0;
        }
        s->creep_end = last_still;
        if (len > s->creep_longest)
            s->creep_longest = len;
        if (gap) {
            /* Nobody saw the joints during the gap: the episode goes on if they are found where
             * they were after it (still_begin), and ends there otherwise. */
            s->creep_gaps++;
            for (int k = 0; k < s->num_joints; k++)
                s->creep_q[k] = 0.5 * (s->cand_min[k] + s->cand_max[k]);
        }
    } else {
        creep_close(s);
    }
    if (s->pending && s->pend_period == s->period)
        s->pend_still_end = last_still;
    else if (!s->captured && s->fail != STATION_REJECT_NONE)
        push_rejection(s, s->fail, s->fail_msg);
    s->fail = STATION_REJECT_NONE;
    s->captured = 0;
    s->period++;
    s->cand_active = 0;
}

static void still_begin(station *s, const jrec *j)
{
    if (s->creep_active && s->creep_gaps > 0) {
        /* After a gap: the same pose continues the episode, another one ends it. */
        for (int k = 0; k < s->num_joints; k++)
            if (fabs(j->q[k] - s->creep_q[k]) > s->prm.joint_still_rad) {
                creep_close(s);
                break;
            }
    }
    s->cand_active = 1;
    s->cand_start = j->utime;
    s->try_start = j->utime;
    for (int k = 0; k < s->num_joints; k++)
        s->cand_min[k] = s->cand_max[k] = j->q[k];
}

static void evaluate(station *s)
{
    const int64_t settle = us(s->prm.settle_s);
    for (;;) {
        if (!s->pending) {
            if (!s->prm.auto_detect || !s->cand_active || s->captured ||
                s->jlast < s->try_start + settle)
                return; /* not still for long enough yet */
            s->pending = 1;
            s->pend_start = s->try_start;
            s->pend_end = s->try_start + settle;
            s->pend_period = s->period;
            s->pend_still_end = INT64_MAX;
        }
        /* Wait for the tracker to reach the window's end, or give up waiting after max_latency:
         * a tracker that stopped sending counts as hidden. */
        if (s->tlast < s->pend_end && s->jlast < s->pend_end + us(s->prm.max_latency_s) &&
            !s->silent)
            return;
        station_event ev;
        judge(s, s->pend_start, s->pend_end, 0, &ev);
        s->pending = 0;
        int current = s->pend_period == s->period && s->cand_active;
        int64_t next = s->pend_start + settle / 4 + 1; /* slide on while still */
        if (ev.kind == STATION_EVENT_PAIR) {
            push_event(s, &ev);
            if (current) {
                s->captured = 1;
                s->fail = STATION_REJECT_NONE;
            }
        } else if (current) {
            s->fail = ev.reason;
            snprintf(s->fail_msg, sizeof s->fail_msg, "%s", ev.message);
            s->try_start = next;
        } else if (next + settle <= s->pend_still_end) {
            /* Its still period is over but lasted long enough for a later window: judging late
             * (a lagging stream) must not change the outcome. */
            s->pending = 1;
            s->pend_start = next;
            s->pend_end = next + settle;
        } else {
            push_rejection(s, ev.reason, ev.message); /* its still period is over */
        }
    }
}

/* Forgets the samples of one stream from utime on: the publisher now accepted overtook them
 * (their times belong to the one that fell silent). A still period or a pending window that
 * reaches into them is dropped too: it was collected from another publisher. */
static void rewind_stream(station *s, int tracker, int64_t utime)
{
    if (tracker) {
        while (s->tcount > 0 && s->tr[(s->thead + s->tcount - 1) % RING].utime >= utime)
            s->tcount--;
        s->tlast = s->tcount ? s->tr[(s->thead + s->tcount - 1) % RING].utime : INT64_MIN;
        return;
    }
    /* A station in progress (a window waiting, or the joints still for long enough to be one)
     * is dropped with them: said and counted, not lost. */
    if ((s->pending ||
         (s->cand_active && !s->captured && s->jlast - s->cand_start >= us(s->prm.settle_s))) &&
        s->prm.auto_detect)
        push_rejection(s, STATION_REJECT_INTERLEAVED,
                       "interleaved sources: the joint stream's publisher changed during the "
                       "station (its samples were another publisher's)");
    while (s->jcount > 0 && s->jr[(s->jhead + s->jcount - 1) % RING].utime >= utime)
        s->jcount--;
    s->jlast = s->jcount ? s->jr[(s->jhead + s->jcount - 1) % RING].utime : INT64_MIN;
    s->cand_active = 0;
    s->captured = 0;
    s->fail = STATION_REJECT_NONE;
    s->creep_active = 0;
    s->creep_gaps = 0;
    s->pending = 0;
    s->period++;
}

/* 0 when the sample comes from the stream's accepted publisher (or makes its first), else -1:
 * interleaved, counted and marked (see station.h; the verdict is source.c's). */
static int admit(station *s, source *src, int tracker, const char *id_a, const char *id_b,
                 sample_sender sender, int64_t frame, int64_t utime, int64_t now_us)
{
    int64_t last = tracker ? s->tlast : s->jlast;
    char why[140];
    switch (source_admit(src, id_a, id_b, sender, frame, utime, last, now_us, why, sizeof why)) {
    case SOURCE_ACCEPT:
        return 0;
    case SOURCE_SWITCH:
        s->st.source_switches++;
        rewind_stream(s, tracker, utime);
        return 0;
    case SOURCE_REPEAT:
        s->st.dropped_repeats++;
        return -1;
    case SOURCE_INTERLEAVED:
        break;
    }
    if (tracker)
        s->st.interleaved_tracker++;
    else
        s->st.interleaved_joints++;
    snprintf(s->st.last_interleaved, sizeof s->st.last_interleaved, "%s stream: %s",
             tracker ? "tracker" : "joint", why);
    if (s->mark_count == MARKS) {
        const mark *old = &s->marks[s->mark_next];
        int64_t hi = old->utime > old->at ? old->utime : old->at;
        if (hi > s->lost_hi)
            s->lost_hi = hi;
    } else {
        s->mark_count++;
    }
    s->marks[s->mark_next] = (mark){utime, last == INT64_MIN ? utime : last};
    s->mark_next = (s->mark_next + 1) % MARKS;
    return -1;
}

/* -1 (counted) when utime is further from the host clock than max_future / max_age allow. */
static int out_of_time(station *s, int tracker, int64_t utime, int64_t now_us)
{
    if (utime > now_us + us(s->prm.max_future_s)) {
        s->st.dropped_future++;
        return -1;
    }
    /* A recorded sample sent again (signed or not) is this old; a live one never is. */
    if (s->prm.max_age_s > 0 && utime < now_us - us(s->prm.max_age_s)) {
        s->st.dropped_stale++;
        snprintf(s->st.last_stale, sizeof s->st.last_stale,
                 "%s sample stamped %.1f s before the host clock (max_age %g s)",
                 tracker ? "tracker" : "joint", (now_us - utime) / 1e6, s->prm.max_age_s);
        return -1;
    }
    return 0;
}

int station_add_joints(station *s, const joint_sample *j, int64_t now_us)
{
    if (out_of_time(s, 0, j->utime, now_us) != 0)
        return -1;
    if (j->num_joints < 1 || j->num_joints > SAMPLE_MAX_JOINTS ||
        (s->num_joints != 0 && j->num_joints != s->num_joints)) {
        s->st.dropped_joints++;
        return -1;
    }
    if (admit(s, &s->jsrc, 0, "", j->robot_id, j->sender, -1, j->utime, now_us) != 0)
        return -1;
    s->num_joints = j->num_joints;
    int64_t prev = s->jlast;
    jrec *r;
    if (s->jcount == RING) {
        r = &s->jr[s->jhead];
        s->jhead = (s->jhead + 1) % RING;
    } else {
        r = &s->jr[(s->jhead + s->jcount++) % RING];
    }
    r->utime = j->utime;
    memcpy(r->q, j->position, sizeof r->q[0] * (size_t)j->num_joints);
    s->jlast = j->utime;

    /* A gap of half the settle time in the joint stream ends a still period: nobody saw what the
     * robot did meanwhile. */
    int gap = s->cand_active && j->utime - prev > us(s->prm.settle_s) / 2;
    int moved = !s->cand_active || gap;
    for (int k = 0; k < s->num_joints && !moved; k++) {
        double lo = fmin(s->cand_min[k], r->q[k]), hi = fmax(s->cand_max[k], r->q[k]);
        if (hi - lo > s->prm.joint_still_rad)
            moved = 1;
        s->cand_min[k] = lo;
        s->cand_max[k] = hi;
    }
    if (moved) {
        if (s->cand_active)
            still_end(s, prev, gap);
        still_begin(s, r);
    }
    evaluate(s);
    return 0;
}

int station_add_tracker(station *s, const tracker_sample *t, int64_t now_us)
{
    if (out_of_time(s, 1, t->utime, now_us) != 0)
        return -1;
    if (admit(s, &s->tsrc, 1, t->tracker_id, t->target_id, t->sender, t->frame, t->utime, now_us) !=
        0)
        return -1;
    trec *r;
    if (s->tcount == RING) {
        r = &s->tr[s->thead];
        s->thead = (s->thead + 1) % RING;
    } else {
        r = &s->tr[(s->thead + s->tcount++) % RING];
    }
    r->utime = t->utime;
    r->visible = t->visible != 0;
    memcpy(r->p, t->position, sizeof r->p);
    memcpy(r->q, t->orientation, sizeof r->q);
    r->err = t->error_rms;
    s->tlast = t->utime;
    evaluate(s);
    return 0;
}

void station_on_silence(station *s, double silent_s)
{
    if (s->jcount == 0)
        return;
    /* The same rules as for a gap seen at the next sample, by the host clock instead: the still
     * period ends after half the settle time, a window stops waiting after max_latency. */
    if (silent_s > s->prm.settle_s / 2) {
        if (s->cand_active)
            still_end(s, s->jlast, 1);
        creep_close(s); /* no sample is coming to continue a run of still periods */
    }
    if (silent_s >= s->prm.max_latency_s) {
        s->silent = 1;
        evaluate(s);
        s->silent = 0;
    }
}

void station_capture(station *s)
{
    station_event ev;
    if (s->jcount == 0) {
        memset(&ev, 0, sizeof ev);
        ev.kind = STATION_EVENT_REJECTED;
        ev.reason = STATION_REJECT_NO_DATA;
        snprintf(ev.message, sizeof ev.message, "capture: no joint samples yet");
    } else {
        int64_t we = s->jlast;
        judge(s, we - us(s->prm.settle_s), we, 1, &ev);
        if (ev.kind == STATION_EVENT_PAIR && s->cand_active)
            s->captured = 1; /* the detector must not take this station a second time */
    }
    ev.by_command = 1;
    push_event(s, &ev);
}

void station_get_stats(const station *s, station_stats *out)
{
    *out = s->st;
    phase ph = PHASE_IDLE;
    if (s->jcount > 0) {
        ph = PHASE_MOVING;
        if (s->captured)
            ph = PHASE_CAPTURED;
        else if (s->cand_active &&
                 s->jlast >= s->try_start + (int64_t)llround(s->prm.settle_s * 1e6))
            ph = PHASE_SETTLING;
    }
    out->phase = phase_name(ph);
}
