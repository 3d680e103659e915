/* Station detector: still / moving / hidden / moved windows, pairing by timestamp with
 * out-of-order arrival, dropped timestamps, capture by command, the SO(3) mean and its sqrt(N)
 * noise reduction. Pure logic: synthetic samples, no I/O. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "station.h"
#include "testutil.h"

#define T0  1700000000000000LL      /* utime of the synthetic session's start */
#define NOW (T0 + 3600LL * 1000000) /* the "host clock": later than every sample */
#define NJ  6

/* Deterministic Gaussian noise (xorshift + Box-Muller). */
static uint64_t rng = 88172645463325252ULL;
static double uniform(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return ((rng >> 11) + 0.5) / 9007199254740992.0;
}
static double gauss(void)
{
    return sqrt(-2 * log(uniform())) * cos(2 * M_PI * uniform());
}

static station_params params(void)
{
    station_params p;
    p.settle_s = 0.5;
    p.joint_still_rad = 0.01 * M_PI / 180;
    p.spread_pos = 1.0;
    p.spread_rot_rad = 0.1 * M_PI / 180;
    p.min_samples = 20;
    p.max_dropout = 0.3;
    p.max_latency_s = 0.2;
    p.max_future_s = 1.0;
    p.max_age_s = 0; /* the samples are an hour older than NOW */
    p.auto_detect = 1;
    return p;
}

static void quat_from_rotvec(const double w[3], double q[4])
{
    double a = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    double s = a > 0 ? sin(a / 2) / a : 0.5;
    q[0] = cos(a / 2);
    q[1] = w[0] * s;
    q[2] = w[1] * s;
    q[3] = w[2] * s;
}

static void quat_mul(const double a[4], const double b[4], double o[4])
{
    o[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    o[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    o[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    o[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

/* The session: the robot's joint angles and the tracker's true pose as functions of time. A
 * station is [start, start + dwell) with the joints at station_q(k); between stations the joints
 * ramp. The tracker pose is tied to the station index so each station has its own A. */
typedef struct scene {
    double dwell, move;
    int stations;
    double pos_noise, rot_noise; /* tracker noise: sigma of each coordinate / rotation axis */
    double drift;                /* tracker drift per second during station `drift_station` */
    int drift_station;
    int hidden_station;  /* tracker not visible during this station */
    double hidden_until; /* ... or only for this many seconds from its start */
    int creep_station;   /* the joints creep during this station ... */
    double creep;        /* ... at this rate (rad/s, every joint); the tracker follows */
    double creep_until;  /* ... only for this many seconds from its start (0: all of it) */
} scene;

static void station_q(int k, double q[NJ])
{
    for (int j = 0; j < NJ; j++)
        q[j] = 0.3 * sin(1.0 + k * 1.7 + j * 0.9);
}

static double period(const scene *s)
{
    return s->dwell + s->move;
}

/* Joints at time t (s); *at = station index while dwelling, -1 while moving. */
static void joints_at(const scene *s, double t, double q[NJ], int *at)
{
    int k = (int)floor(t / period(s));
    double u = t - k * period(s);
    double a[NJ], b[NJ];
    station_q(k, a);
    station_q(k + 1, b);
    if (u < s->dwell) {
        memcpy(q, a, sizeof a);
        if (k == s->creep_station)
            for (int j = 0; j < NJ; j++)
                q[j] += s->creep * (s->creep_until > 0 ? fmin(u, s->creep_until) : u);
        *at = k;
    } else {
        double f = (u - s->dwell) / s->move;
        for (int j = 0; j < NJ; j++)
            q[j] = a[j] + f * (b[j] - a[j]);
        *at = -1;
    }
}

/* The tracker's true pose along the path: x = k at station k, k + f while moving on to k + 1.
 * Continuous, so the tracker agrees with the joints at every instant. */
static void true_pose_at(double x, double p[3], double q[4])
{
    p[0] = 100 + 10 * x;
    p[1] = -50 + 3 * x;
    p[2] = 800;
    double w[3] = {0.2 + 0.1 * x, -0.3, 0.5 + 0.05 * x};
    quat_from_rotvec(w, q);
}

static void true_pose(int k, double p[3], double q[4])
{
    true_pose_at(k, p, q);
}

static void tracker_at(const scene *s, double t, tracker_sample *ts)
{
    memset(ts, 0, sizeof *ts);
    ts->utime = T0 + (int64_t)llround(t * 1e6);
    ts->frame = -1;
    ts->error_rms = 0.1;
    int kk = (int)floor(t / period(s));
    double u = t - kk * period(s);
    int k = u < s->dwell ? kk : -1;
    double x = k >= 0 ? kk : kk + (u - s->dwell) / s->move;
    if (k >= 0 && k == s->creep_station)
        x += 100 * s->creep * (s->creep_until > 0 ? fmin(u, s->creep_until) : u); /* tool too */
    double p[3], r[4];
    true_pose_at(x, p, r);
    if (k >= 0 && k == s->drift_station)
        p[1] += s->drift * u;
    for (int i = 0; i < 3; i++)
        p[i] += s->pos_noise * gauss();
    double w[3] = {s->rot_noise * gauss(), s->rot_noise * gauss(), s->rot_noise * gauss()};
    double dq[4];
    quat_from_rotvec(w, dq);
    quat_mul(r, dq, ts->orientation);
    memcpy(ts->position, p, sizeof p);
    ts->visible = 1;
    if (k >= 0 && k == s->hidden_station && (s->hidden_until <= 0 || u < s->hidden_until))
        ts->visible = 0;
}

static void joint_sample_at(const scene *s, double t, joint_sample *js)
{
    memset(js, 0, sizeof *js);
    js->utime = T0 + (int64_t)llround(t * 1e6);
    js->num_joints = NJ;
    int k;
    joints_at(s, t, js->position, &k);
}

typedef struct collected {
    station_event ev[32];
    int n;
} collected;

/* Event e is a rejection for `reason` whose message contains `needle`. */
static void assert_rejected(const station_event *e, int reason, const char *needle)
{
    assert_int_equal(e->kind, STATION_EVENT_REJECTED);
    assert_int_equal(e->reason, reason);
    if (strstr(e->message, needle) == NULL)
        fail_msg("rejection message '%s' lacks '%s'", e->message, needle);
}

static void drain(station *st, collected *c)
{
    station_event e;
    while (station_next_event(st, &e)) {
        assert_true(c->n < 32);
        c->ev[c->n++] = e;
    }
}

/* Feeds [0, duration) in time order: joints at jr Hz, tracker at tr Hz, interleaved. */
static void run_in_order(station *st, const scene *s, double duration, double jr, double tr,
                         collected *c)
{
    double tj = 0, tt = 0;
    while (tj < duration || tt < duration) {
        if (tj <= tt && tj < duration) {
            joint_sample js;
            joint_sample_at(s, tj, &js);
            assert_int_equal(station_add_joints(st, &js, NOW), 0);
            tj += 1.0 / jr;
        } else {
            tracker_sample ts;
            tracker_at(s, tt, &ts);
            assert_int_equal(station_add_tracker(st, &ts, NOW), 0);
            tt += 1.0 / tr;
        }
        drain(st, c);
    }
}

static scene base_scene(void)
{
    scene s;
    memset(&s, 0, sizeof s);
    s.dwell = 1.0;
    s.move = 0.6;
    s.stations = 4;
    s.pos_noise = 0.05;
    s.rot_noise = 0.0002;
    s.drift_station = -1;
    s.hidden_station = -1;
    s.creep_station = -1;
    return s;
}

static void test_still_stations_give_pairs(void **state)
{
    (void)state;
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    collected c = {0};
    run_in_order(st, &s, 4 * period(&s), 250, 200, &c);
    assert_int_equal(c.n, 4);
    for (int k = 0; k < 4; k++) {
        const station_event *e = &c.ev[k];
        assert_int_equal(e->kind, STATION_EVENT_PAIR);
        double q[NJ], tp[3], tq[4];
        station_q(k, q);
        for (int j = 0; j < NJ; j++)
            assert_near(e->pair.q[j], q[j], 1e-12);
        true_pose(k, tp, tq);
        for (int i = 0; i < 3; i++) /* 100 samples, sigma 0.05: the mean within 0.05 */
            assert_near(e->pair.position[i], tp[i], 0.05);
        assert_true(station_quat_angle(e->pair.orientation, tq) < 0.0002);
        /* The window lies inside the dwell and is settle_s long. */
        int64_t start = T0 + (int64_t)(k * period(&s) * 1e6);
        assert_true(e->pair.t_start >= start);
        assert_true(e->pair.t_end <= start + (int64_t)(s.dwell * 1e6));
        assert_int_equal(e->pair.t_end - e->pair.t_start, 500000);
        assert_in_range(e->pair.tracker_visible, 95, 105);
        assert_in_range(e->pair.joint_samples, 120, 130);
        assert_true(e->pair.spread_pos < 1.0);
    }
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(ss.pairs, 4);
    assert_int_equal(ss.rejected, 0);
    station_destroy(st);
}

static void test_moving_robot_gives_nothing(void **state)
{
    (void)state;
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    s.dwell = 0.3; /* shorter than settle_s: never still long enough */
    collected c = {0};
    run_in_order(st, &s, 5 * period(&s), 250, 200, &c);
    assert_int_equal(c.n, 0);
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(ss.pairs + ss.rejected, 0);
    station_destroy(st);
}

static void test_hidden_tracker_rejected(void **state)
{
    (void)state;
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    s.hidden_station = 1;
    collected c = {0};
    run_in_order(st, &s, 3 * period(&s), 250, 200, &c);
    assert_int_equal(c.n, 3);
    assert_int_equal(c.ev[0].kind, STATION_EVENT_PAIR);
    assert_rejected(&c.ev[1], STATION_REJECT_HIDDEN, "tracker hidden");
    assert_int_equal(c.ev[2].kind, STATION_EVENT_PAIR);
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(ss.rejected, 1);
    assert_int_equal(ss.rejected_hidden, 1);
    assert_non_null(strstr(ss.last_rejection, "tracker hidden"));
    station_destroy(st);
}

static void test_brief_occlusion_retried(void **state)
{
    (void)state;
    /* Hidden for the first 0.2 s of a 1 s dwell: the first window fails, a later one (slid by a
     * quarter window) is clean and gives the pair; nothing is rejected. */
    station_params p = params();
    p.max_dropout = 0.05;
    station *st = station_create(&p);
    scene s = base_scene();
    s.hidden_station = 1;
    s.hidden_until = 0.2;
    collected c = {0};
    run_in_order(st, &s, 3 * period(&s), 250, 200, &c);
    assert_int_equal(c.n, 3);
    for (int i = 0; i < 3; i++)
        assert_int_equal(c.ev[i].kind, STATION_EVENT_PAIR);
    assert_true(c.ev[1].pair.t_start >= T0 + (int64_t)((period(&s) + 0.2) * 1e6) - 50000);
    assert_int_equal(c.ev[1].pair.tracker_visible, c.ev[1].pair.tracker_samples);
    station_destroy(st);
}

static void test_tracker_moved_rejected(void **state)
{
    (void)state;
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    s.drift_station = 2;
    s.drift = 5.0; /* 5 mm/s: 2.5 mm over a window, spread > 1 */
    collected c = {0};
    run_in_order(st, &s, 4 * period(&s), 250, 200, &c);
    assert_int_equal(c.n, 4);
    assert_rejected(&c.ev[2], STATION_REJECT_MOVED, "position spread");
    assert_int_equal(c.ev[3].kind, STATION_EVENT_PAIR);
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(ss.rejected_moved, 1);
    station_destroy(st);
}

static void test_creeping_robot_rejected(void **state)
{
    (void)state;
    /* Station 1: the joints creep at 0.1 deg/s for 2 s. joint_still (0.01 deg) is passed every
     * 0.1 s, so no still period reaches settle_s (0.5 s) and no window is ever judged - yet the
     * robot dwelt there. One rejection, "robot moved", when it moves on; stations 0 and 2 give
     * their pairs. (The motion between stations, a new still period nearly every sample, is no
     * creep.) */
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    s.dwell = 2.0;
    s.creep_station = 1;
    s.creep = 0.1 * M_PI / 180;
    collected c = {0};
    run_in_order(st, &s, 3 * period(&s), 250, 200, &c);
    assert_int_equal(c.n, 3);
    assert_int_equal(c.ev[0].kind, STATION_EVENT_PAIR);
    assert_rejected(&c.ev[1], STATION_REJECT_MOVING, "robot moved: joints crept");
    assert_int_equal(c.ev[2].kind, STATION_EVENT_PAIR);
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(ss.pairs, 2);
    assert_int_equal(ss.rejected, 1);
    assert_int_equal(ss.rejected_moving, 1);
    assert_non_null(strstr(ss.last_rejection, "robot moved"));
    station_destroy(st);
}

static void test_creep_below_still_threshold_rejected(void **state)
{
    (void)state;
    /* Station 1: the joints creep at 0.004 deg/s for 3 s, slowly enough that a still period
     * lasts 2.5 s and windows are judged, while the tool drifts 5 mm/s (2.5 mm per window), so
     * every window fails "tracker moved". Counted with that reason, no pair. */
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    s.dwell = 3.0;
    s.creep_station = 1;
    s.creep = 0.004 * M_PI / 180;
    s.drift_station = 1;
    s.drift = 5.0;
    station_destroy(st);
    st = station_create(&p);
    collected c = {0};
    run_in_order(st, &s, 3 * period(&s), 250, 200, &c);
    assert_int_equal(c.ev[0].kind, STATION_EVENT_PAIR);
    assert_int_equal(c.ev[c.n - 1].kind, STATION_EVENT_PAIR);
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(ss.pairs, 2);
    assert_true(ss.rejected >= 1);
    assert_int_equal(ss.rejected, ss.rejected_moved);
    for (int i = 1; i < c.n - 1; i++)
        assert_rejected(&c.ev[i], STATION_REJECT_MOVED, "tracker moved");
    station_destroy(st);
}

static void test_creep_then_stop_counts_only_the_pair(void **state)
{
    (void)state;
    /* Station 1 creeps (0.1 deg/s) for its first 1.5 s, then stands still for 1.5 s: the robot
     * came to rest slowly; the pair stands for the station and the creep is not a rejection. */
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    s.dwell = 3.0;
    s.creep_station = 1;
    s.creep = 0.1 * M_PI / 180;
    s.creep_until = 1.5;
    collected c = {0};
    run_in_order(st, &s, 3 * period(&s), 250, 200, &c);
    assert_int_equal(c.n, 3);
    for (int i = 0; i < 3; i++)
        assert_int_equal(c.ev[i].kind, STATION_EVENT_PAIR);
    /* Its window starts with the still period that ends the creep: at most one creep period
     * (0.1 s) before the stop. */
    assert_true(c.ev[1].pair.t_start >= T0 + (int64_t)((period(&s) + 1.4) * 1e6) - 5000);
    station_destroy(st);
}

static void test_tracker_silent_rejected_after_latency(void **state)
{
    (void)state;
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    collected c = {0};
    /* Only joints: every station waits max_latency for the tracker, then is judged hidden. */
    for (double t = 0; t < 2 * period(&s); t += 1.0 / 250) {
        joint_sample js;
        joint_sample_at(&s, t, &js);
        station_add_joints(st, &js, NOW);
        drain(st, &c);
    }
    assert_int_equal(c.n, 2);
    assert_int_equal(c.ev[0].reason, STATION_REJECT_HIDDEN);
    assert_non_null(strstr(c.ev[0].message, "0 of 0"));
    station_destroy(st);
}

/* All input stops while a window waits for the tracker (joints still for 0.6 s, the tracker up
 * to 0.4 s): nothing happens until the daemon reports the silence; then the window is judged
 * with the samples it has (a pair) and the still period ends, as a gap would end it. */
static void test_silence_judges_pending_window(void **state)
{
    (void)state;
    station_params p = params(); /* settle 0.5, max_latency 0.2 */
    station *st = station_create(&p);
    scene s = base_scene();
    collected c = {0};
    for (double t = 0; t < 0.6; t += 1.0 / 250) {
        joint_sample js;
        joint_sample_at(&s, t, &js);
        station_add_joints(st, &js, NOW);
        if (t < 0.4) {
            tracker_sample ts;
            tracker_at(&s, t, &ts);
            station_add_tracker(st, &ts, NOW);
        }
        drain(st, &c);
    }
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(c.n, 0);
    assert_string_equal(ss.phase, "settling"); /* before: stuck here for good */
    station_on_silence(st, 0.1);               /* shorter than max_latency: still waiting */
    drain(st, &c);
    assert_int_equal(c.n, 0);
    station_on_silence(st, 1.0);
    drain(st, &c);
    assert_int_equal(c.n, 1);
    assert_int_equal(c.ev[0].kind, STATION_EVENT_PAIR);
    assert_true(c.ev[0].pair.tracker_visible >= p.min_samples);
    station_get_stats(st, &ss);
    assert_string_not_equal(ss.phase, "settling");
    station_on_silence(st, 2.0); /* nothing more to judge */
    drain(st, &c);
    assert_int_equal(c.n, 1);
    station_destroy(st);
}

/* Pairing is by utime: joints arriving long before the tracker (a whole station and the motion
 * after it), or tracker long before joints, give the very same pairs as in-order arrival. */
static void test_out_of_order_arrival(void **state)
{
    (void)state;
    station_params p = params();
    p.max_latency_s = 5.0; /* a lagging stream is waited for */
    scene s = base_scene();
    s.pos_noise = 0; /* identical samples in both runs */
    s.rot_noise = 0;

    station *ref = station_create(&p);
    collected a = {0};
    run_in_order(ref, &s, 3 * period(&s), 250, 200, &a);
    assert_int_equal(a.n, 3);

    for (int variant = 0; variant < 2; variant++) {
        station *st = station_create(&p);
        collected b = {0};
        double lag = 1.3; /* seconds the later stream lags: more than a station */
        double tj = 0, tt = 0, end = 3 * period(&s);
        while (tj < end || tt < end) {
            /* Arrival order: the leading stream's sample at t goes first while the lagging
             * stream's next sample is older than t - lag. */
            double lead = variant == 0 ? tj : tt, lagging = variant == 0 ? tt : tj;
            int take_lead = lead < end && (lagging >= end || lead < lagging + lag);
            int take_joints = variant == 0 ? take_lead : !take_lead;
            if (take_joints) {
                joint_sample js;
                joint_sample_at(&s, tj, &js);
                assert_int_equal(station_add_joints(st, &js, NOW), 0);
                tj += 1.0 / 250;
            } else {
                tracker_sample ts;
                tracker_at(&s, tt, &ts);
                assert_int_equal(station_add_tracker(st, &ts, NOW), 0);
                tt += 1.0 / 200;
            }
            drain(st, &b);
        }
        assert_int_equal(b.n, a.n);
        for (int i = 0; i < a.n; i++) {
            if (b.ev[i].kind != STATION_EVENT_PAIR)
                fail_msg("variant %d event %d: %s window %lld..%lld ref %lld..%lld", variant, i,
                         b.ev[i].message, (long long)(b.ev[i].pair.t_start - T0),
                         (long long)(b.ev[i].pair.t_end - T0),
                         (long long)(a.ev[i].pair.t_start - T0),
                         (long long)(a.ev[i].pair.t_end - T0));
            assert_int_equal(b.ev[i].pair.t_start, a.ev[i].pair.t_start);
            assert_int_equal(b.ev[i].pair.tracker_samples, a.ev[i].pair.tracker_samples);
            for (int k = 0; k < 3; k++)
                assert_near(b.ev[i].pair.position[k], a.ev[i].pair.position[k], 1e-9);
            assert_true(station_quat_angle(b.ev[i].pair.orientation, a.ev[i].pair.orientation) <
                        1e-9);
        }
        station_destroy(st);
    }
    station_destroy(ref);
}

static void test_bad_timestamps_dropped(void **state)
{
    (void)state;
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    joint_sample js;
    tracker_sample ts;
    joint_sample_at(&s, 0.5, &js);
    assert_int_equal(station_add_joints(st, &js, NOW), 0);
    joint_sample_at(&s, 0.4, &js); /* backwards */
    assert_int_equal(station_add_joints(st, &js, NOW), -1);
    joint_sample_at(&s, 0.5, &js); /* repeated */
    assert_int_equal(station_add_joints(st, &js, NOW), -1);
    tracker_at(&s, 0.5, &ts);
    assert_int_equal(station_add_tracker(st, &ts, NOW), 0);
    tracker_at(&s, 0.1, &ts);
    assert_int_equal(station_add_tracker(st, &ts, NOW), -1);
    /* Far in the future: 10 s ahead of the host clock (max_future 1 s). */
    joint_sample_at(&s, 0.6, &js);
    assert_int_equal(station_add_joints(st, &js, js.utime - 10000000), -1);
    tracker_at(&s, 0.6, &ts);
    assert_int_equal(station_add_tracker(st, &ts, ts.utime - 10000000), -1);
    /* ... but 0.5 s ahead is fine for a stream that is that far ahead from its start. */
    station *st2 = station_create(&p);
    assert_int_equal(station_add_tracker(st2, &ts, ts.utime - 500000), 0);
    tracker_at(&s, 0.65, &ts);
    assert_int_equal(station_add_tracker(st2, &ts, ts.utime - 500000), 0);
    station_destroy(st2);
    tracker_at(&s, 0.6, &ts);
    assert_int_equal(station_add_tracker(st, &ts, NOW), 0);
    /* A different joint count in the same stream. */
    joint_sample_at(&s, 0.7, &js);
    js.num_joints = 5;
    assert_int_equal(station_add_joints(st, &js, NOW), -1);
    station_stats ss;
    station_get_stats(st, &ss);
    /* Times that do not increase come from a second time line: interleaved, not "backwards". */
    assert_int_equal(ss.interleaved_joints, 2);
    assert_int_equal(ss.interleaved_tracker, 1);
    assert_int_equal(ss.dropped_future, 2);
    assert_int_equal(ss.dropped_joints, 1);
    station_destroy(st);
}

static void test_capture_command(void **state)
{
    (void)state;
    station_params p = params();
    p.auto_detect = 0;
    station *st = station_create(&p);
    scene s = base_scene();
    collected c = {0};
    station_capture(st); /* nothing yet */
    drain(st, &c);
    assert_int_equal(c.n, 1);
    assert_int_equal(c.ev[0].reason, STATION_REJECT_NO_DATA);
    /* Up to the middle of station 0's dwell (still): no automatic pair. */
    run_in_order(st, &s, 0.8, 250, 200, &c);
    assert_int_equal(c.n, 1);
    station_capture(st);
    drain(st, &c);
    assert_int_equal(c.n, 2);
    assert_int_equal(c.ev[1].kind, STATION_EVENT_PAIR);
    assert_int_equal(c.ev[1].by_command, 1);
    double q[NJ];
    station_q(0, q);
    assert_near(c.ev[1].pair.q[2], q[2], 1e-12);
    /* While moving the capture is refused. */
    station *st2 = station_create(&p);
    collected c2 = {0};
    run_in_order(st2, &s, s.dwell + s.move / 2, 250, 200, &c2);
    station_capture(st2);
    drain(st2, &c2);
    assert_int_equal(c2.n, 1);
    assert_int_equal(c2.ev[0].reason, STATION_REJECT_MOVING);
    assert_non_null(strstr(c2.ev[0].message, "robot moving"));
    station_destroy(st2);
    station_destroy(st);
}

static void test_so3_mean_exact(void **state)
{
    (void)state;
    /* R0 Exp(+w_k), R0 Exp(-w_k): the mean is R0, and the sign of each quaternion is arbitrary. */
    double r0[4];
    double w0[3] = {2.5, -0.7, 1.1}; /* a large rotation (143 deg): no small-angle shortcut */
    quat_from_rotvec(w0, r0);
    double q[20][4];
    for (int k = 0; k < 10; k++) {
        double w[3] = {0.01 * sin(k), 0.02 * cos(3 * k), 0.015 * sin(2 * k + 1)};
        double mw[3] = {-w[0], -w[1], -w[2]}, d[4];
        quat_from_rotvec(w, d);
        quat_mul(r0, d, q[2 * k]);
        quat_from_rotvec(mw, d);
        quat_mul(r0, d, q[2 * k + 1]);
        if (k % 3 == 0)
            for (int i = 0; i < 4; i++)
                q[2 * k][i] = -q[2 * k][i];
    }
    double m[4];
    station_quat_mean((const double(*)[4])q, 20, m);
    /* Symmetric perturbations: the chordal mean equals R0 up to O(|w|^4) ~ 1e-9. */
    assert_true(station_quat_angle(m, r0) < 1e-8);
    assert_true(m[0] >= 0);
    double norm = sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2] + m[3] * m[3]);
    assert_near(norm, 1.0, 1e-12);
    /* A naive component average would be ruined by the flipped signs. */
    double naive[4] = {0};
    for (int k = 0; k < 20; k++)
        for (int i = 0; i < 4; i++)
            naive[i] += q[k][i] / 20;
    double nn =
        sqrt(naive[0] * naive[0] + naive[1] * naive[1] + naive[2] * naive[2] + naive[3] * naive[3]);
    for (int i = 0; i < 4; i++)
        naive[i] /= nn;
    assert_true(station_quat_angle(naive, r0) > 1e-3 || nn < 0.9);
    /* One sample: itself. Angle helper on known rotations. */
    station_quat_mean((const double(*)[4])q, 1, m);
    assert_true(station_quat_angle(m, q[0]) < 1e-12);
    double a[4] = {1, 0, 0, 0}, wz[3] = {0, 0, 0.3}, b[4];
    quat_from_rotvec(wz, b);
    assert_near(station_quat_angle(a, b), 0.3, 1e-12);
    for (int i = 0; i < 4; i++)
        b[i] = -b[i];
    assert_near(station_quat_angle(a, b), 0.3, 1e-12);
}

/* Averaging N samples cuts white noise by sqrt(N), in rotation and in position. */
static void test_sqrt_n_noise_reduction(void **state)
{
    (void)state;
    const int trials = 400, n = 100;
    const double sigma = 0.002; /* rad per axis */
    double r0[4], w0[3] = {0.4, 1.2, -0.8};
    quat_from_rotvec(w0, r0);
    double single2 = 0, mean2 = 0;
    static double q[100][4];
    for (int t = 0; t < trials; t++) {
        for (int i = 0; i < n; i++) {
            double w[3] = {sigma * gauss(), sigma * gauss(), sigma * gauss()}, d[4];
            quat_from_rotvec(w, d);
            quat_mul(r0, d, q[i]);
        }
        double e1 = station_quat_angle(q[0], r0);
        double m[4];
        station_quat_mean((const double(*)[4])q, n, m);
        double em = station_quat_angle(m, r0);
        single2 += e1 * e1;
        mean2 += em * em;
    }
    double ratio = sqrt(single2 / mean2);
    print_message("rotation: rms error single %.3g rad, mean of %d %.3g rad, ratio %.2f\n",
                  sqrt(single2 / trials), n, sqrt(mean2 / trials), ratio);
    assert_in_range((long)(ratio * 10), 85, 115); /* sqrt(100) = 10, +-15 % */

    /* The whole detector path: position noise of averaged pairs vs single samples. */
    station_params p = params();
    p.spread_pos = 100;
    scene s = base_scene();
    s.pos_noise = 0.2;
    s.rot_noise = 0;
    station *st = station_create(&p);
    collected c = {0};
    run_in_order(st, &s, 20 * period(&s), 250, 200, &c);
    assert_int_equal(c.n, 20);
    double e2 = 0;
    for (int k = 0; k < c.n; k++) {
        double tp[3], tq[4];
        true_pose(k, tp, tq);
        for (int i = 0; i < 3; i++)
            e2 += pow(c.ev[k].pair.position[i] - tp[i], 2);
    }
    double pair_sigma = sqrt(e2 / (3.0 * c.n));
    double expect = 0.2 / sqrt(c.ev[0].pair.tracker_visible);
    print_message("position: sigma single 0.2, averaged pairs %.4f (expected %.4f)\n", pair_sigma,
                  expect);
    assert_true(pair_sigma < 1.4 * expect && pair_sigma > 0.6 * expect);
    station_destroy(st);
}

/* The hijack of issue 10: alongside the honest streams (stamped by the host clock as they are
 * sent, received 1 ms later), a second publisher sends valid samples on one stream from
 * attack_start to attack_end (s), with station 0's pose 50 mm off (tracker) or station 0's joints
 * (joints). attack_tracker: on the tracker stream, else on the joints. How it stamps them: */
typedef enum hijack_kind {
    HIJACK_AHEAD,    /* now + 0.99 s (within max_future), at 20 Hz */
    HIJACK_NO_FRAME, /* the honest tracker counts frames; the attacker sends frame -1, stamped
                        now + 1 ms (between the cell's samples), at 20 Hz */
    HIJACK_RAMP,     /* at 200 Hz, each stamp 40 ms further ahead of the host clock than the
                        previous one, up to 0.99 s: every step under the lead tolerance */
    HIJACK_SENDER    /* stamped now + 1 ms like HIJACK_NO_FRAME, but with the cell's ids and
                        frame rule (none): it differs from the cell only in its UDP port */
} hijack_kind;

/* 127.0.0.1:40000 and 127.0.0.1:40001, as lcmrx reports them (sample_sender). */
#define CELL_SENDER     (((uint64_t)0x7f000001 << 16) | 40000)
#define INTRUDER_SENDER (((uint64_t)0x7f000001 << 16) | 40001)

/* Returns how many honest samples were refused; *sent: the attacker's samples. */
static int run_hijack_kind(station *st, const scene *s, double duration, double attack_start,
                           double attack_end, int attack_tracker, hijack_kind kind, collected *c,
                           int *sent)
{
    double tj = 0, tt = 0, ta = attack_start;
    double rate = kind == HIJACK_RAMP ? 200 : 20;
    int refused = 0;
    int64_t frame = 0;
    *sent = 0;
    while (tj < duration || tt < duration) {
        double t = fmin(tj, tt);
        int64_t now = T0 + (int64_t)llround(t * 1e6) + 1000;
        int64_t ahead = 990000;
        if (kind == HIJACK_NO_FRAME || kind == HIJACK_SENDER)
            ahead = 1000;
        else if (kind == HIJACK_RAMP)
            ahead = (int64_t)fmin(990000, 40000.0 * (*sent + 1));
        if (ta <= t && ta < attack_end) {
            if (attack_tracker) {
                tracker_sample ts;
                tracker_at(s, 0, &ts); /* a plausible pose: near station 0's */
                ts.position[0] += 50;
                ts.utime = now + ahead;
                ts.sender = kind == HIJACK_SENDER ? INTRUDER_SENDER : 0;
                station_add_tracker(st, &ts, now);
            } else {
                joint_sample js;
                joint_sample_at(s, 0, &js);
                js.utime = now + ahead;
                js.sender = kind == HIJACK_SENDER ? INTRUDER_SENDER : 0;
                station_add_joints(st, &js, now);
            }
            ta += 1.0 / rate;
            (*sent)++;
        } else if (tj <= tt && tj < duration) {
            joint_sample js;
            joint_sample_at(s, tj, &js);
            js.sender = kind == HIJACK_SENDER ? CELL_SENDER : 0;
            refused += station_add_joints(st, &js, now) != 0;
            tj += 1.0 / 250;
        } else {
            tracker_sample ts;
            tracker_at(s, tt, &ts);
            if (kind == HIJACK_NO_FRAME)
                ts.frame = frame++;
            ts.sender = kind == HIJACK_SENDER ? CELL_SENDER : 0;
            refused += station_add_tracker(st, &ts, now) != 0;
            tt += 1.0 / 200;
        }
        drain(st, c);
    }
    return refused;
}

static int run_hijack(station *st, const scene *s, double duration, double attack_start,
                      double attack_end, int attack_tracker, collected *c, int *sent)
{
    return run_hijack_kind(st, s, duration, attack_start, attack_end, attack_tracker, HIJACK_AHEAD,
                           c, sent);
}

/* Every pair is its station's truth: never the attacker's pose, never a mix. */
static void check_pairs_true(const collected *c, const scene *s)
{
    for (int i = 0; i < c->n; i++) {
        const station_event *e = &c->ev[i];
        if (e->kind != STATION_EVENT_PAIR)
            continue;
        int k = (int)((e->pair.t_start - T0) / (int64_t)(period(s) * 1e6));
        double q[NJ], tp[3], tq[4];
        station_q(k, q);
        for (int j = 0; j < NJ; j++)
            assert_near(e->pair.q[j], q[j], 1e-12);
        true_pose(k, tp, tq);
        for (int j = 0; j < 3; j++)
            assert_near(e->pair.position[j], tp[j], 0.05);
    }
}

static void check_hijack(int attack_tracker)
{
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    s.stations = 5;
    collected c = {0};
    /* The attack joins 0.3 s after the cell and covers stations 0..2 (its stamps reach 4.69 s,
     * station 3 starts at 4.8 s); 3 and 4 are clean. */
    int sent;
    int refused = run_hijack(st, &s, 5 * period(&s), 0.3, 3.7, attack_tracker, &c, &sent);
    assert_int_equal(refused, 0); /* no honest sample silenced */
    station_stats ss;
    station_get_stats(st, &ss);
    print_message("%s attack: %d events, %llu pairs, %llu rejected (%llu interleaved), "
                  "interleaved samples %llu/%llu; last: %s\n",
                  attack_tracker ? "tracker" : "joint", c.n, (unsigned long long)ss.pairs,
                  (unsigned long long)ss.rejected, (unsigned long long)ss.rejected_interleaved,
                  (unsigned long long)ss.interleaved_tracker,
                  (unsigned long long)ss.interleaved_joints, ss.last_interleaved);
    assert_int_equal(attack_tracker ? ss.interleaved_tracker : ss.interleaved_joints, sent);
    assert_int_equal(attack_tracker ? ss.interleaved_joints : ss.interleaved_tracker, 0);
    assert_non_null(strstr(ss.last_interleaved, "ahead of the stream"));
    /* Stations 0..2 rejected as interleaved, 3 and 4 give their true pairs. */
    assert_int_equal(c.n, 5);
    for (int k = 0; k < 3; k++)
        assert_rejected(&c.ev[k], STATION_REJECT_INTERLEAVED, "interleaved sources");
    for (int k = 3; k < 5; k++) {
        assert_int_equal(c.ev[k].kind, STATION_EVENT_PAIR);
        double q[NJ], tp[3], tq[4];
        station_q(k, q);
        for (int j = 0; j < NJ; j++)
            assert_near(c.ev[k].pair.q[j], q[j], 1e-12);
        true_pose(k, tp, tq);
        for (int i = 0; i < 3; i++)
            assert_near(c.ev[k].pair.position[i], tp[i], 0.05);
    }
    assert_int_equal(ss.rejected_interleaved, 3);
    station_destroy(st);

    /* An attacker heard before the cell holds the stream while it sends (the cell's samples are
     * then the interleaved ones), but no pair comes from a window with both, and once it stops
     * the cell is accepted again and gives its true pairs: as soon as the cell's stamps pass
     * the attacker's last one, before a second of silence would switch the stream. */
    st = station_create(&p);
    memset(&c, 0, sizeof c);
    run_hijack(st, &s, 5 * period(&s), 0, 3.7, attack_tracker, &c, &sent);
    station_get_stats(st, &ss);
    print_message("attacker first: %d events, %llu pairs, %llu interleaved rejections, %llu "
                  "switches\n",
                  c.n, (unsigned long long)ss.pairs, (unsigned long long)ss.rejected_interleaved,
                  (unsigned long long)ss.source_switches);
    check_pairs_true(&c, &s);
    for (int i = 0; i < c.n; i++)
        assert_true(c.ev[i].kind != STATION_EVENT_PAIR || c.ev[i].pair.t_start > T0 + 3700000);
    assert_true(ss.pairs >= 1);
    assert_int_equal(ss.source_switches, 0);
    station_destroy(st);
}

static void test_hijack_tracker(void **state)
{
    (void)state;
    check_hijack(1);
}

static void test_hijack_joints(void **state)
{
    (void)state;
    check_hijack(0);
}

/* A second tracker (other ids) on the channel: interleaved, its window refused; a restarted
 * publisher (the first one silent for STATION_RESYNC_SAMPLES samples) is accepted. */
static void test_other_ids_and_resync(void **state)
{
    (void)state;
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    collected c = {0};
    int other = 0;
    double tj = 0, tt = 0;
    while (tj < period(&s) || tt < period(&s)) {
        if (tj <= tt) {
            joint_sample js;
            joint_sample_at(&s, tj, &js);
            assert_int_equal(station_add_joints(st, &js, NOW), 0);
            tj += 1.0 / 250;
        } else {
            tracker_sample ts;
            tracker_at(&s, tt, &ts);
            snprintf(ts.tracker_id, sizeof ts.tracker_id, "ndi0");
            assert_int_equal(station_add_tracker(st, &ts, NOW), 0);
            if (tt > 0.2 && tt < 0.3) { /* another tracker's pose of the same target */
                snprintf(ts.tracker_id, sizeof ts.tracker_id, "ndi1");
                ts.utime += 100;
                assert_int_equal(station_add_tracker(st, &ts, NOW), -1);
                other++;
            }
            tt += 1.0 / 200;
        }
        drain(st, &c);
    }
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(ss.interleaved_tracker, (uint64_t)other);
    assert_non_null(strstr(ss.last_interleaved, "other ids"));
    assert_non_null(strstr(ss.last_interleaved, "ndi1"));
    /* The window [0, 0.5] had them: retried a quarter window on, [0.25.., 0.75..] too; the
     * next one after them gives the pair. */
    assert_int_equal(c.n, 1);
    assert_int_equal(c.ev[0].kind, STATION_EVENT_PAIR);
    assert_true(c.ev[0].pair.t_start > T0 + 300000);

    /* ndi0 falls silent, ndi1 goes on (at 200 Hz): accepted once there have been
     * STATION_RESYNC_SAMPLES of its samples and a second of host time without ndi0's, once. */
    int silent = (int)(SOURCE_RESYNC_SILENCE_US / 5000);
    assert_true(silent > STATION_RESYNC_SAMPLES);
    for (int i = 0; i < 2 * silent; i++) {
        tracker_sample ts;
        tracker_at(&s, tt, &ts);
        snprintf(ts.tracker_id, sizeof ts.tracker_id, "ndi1");
        int rc = station_add_tracker(st, &ts, NOW + (int64_t)(i + 1) * 5000);
        assert_int_equal(rc, i < silent - 1 ? -1 : 0);
        tt += 1.0 / 200;
    }
    station_get_stats(st, &ss);
    assert_int_equal(ss.source_switches, 1);
    station_destroy(st);
}

/* A tracker polled faster than it measures reports its last frame again: a repeat of the
 * accepted publisher (dropped, not interleaved); a lower frame counter is another publisher. */
static void test_repeated_frame(void **state)
{
    (void)state;
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    tracker_sample ts;
    tracker_at(&s, 0.1, &ts);
    ts.frame = 7;
    assert_int_equal(station_add_tracker(st, &ts, NOW), 0);
    assert_int_equal(station_add_tracker(st, &ts, NOW), -1); /* the same frame again */
    ts.utime += 5000;
    ts.frame = 6;
    assert_int_equal(station_add_tracker(st, &ts, NOW), -1);
    ts.frame = 8;
    assert_int_equal(station_add_tracker(st, &ts, NOW), 0);
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(ss.dropped_repeats, 1);
    assert_int_equal(ss.interleaved_tracker, 1);
    assert_non_null(strstr(ss.last_interleaved, "frame counter not increasing"));
    station_destroy(st);
}

/* Issue 10's audit, G1a: an attacker with the cell's ids sends frame -1 between the cell's
 * samples (stamped like them). frame -1 used to switch the frame-counter rule off, and its poses
 * went into the pairs; now a stream that counts frames refuses a sample without a counter, and
 * a stream without counters one with a counter. */
static void test_hijack_frame_minus_one(void **state)
{
    (void)state;
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    s.stations = 5;
    collected c = {0};
    int sent;
    int refused = run_hijack_kind(st, &s, 5 * period(&s), 0.3, 3.7, 1, HIJACK_NO_FRAME, &c, &sent);
    station_stats ss;
    station_get_stats(st, &ss);
    print_message("frame -1 attack: %d sent, %llu interleaved, %llu pairs, %llu interleaved "
                  "rejections; last: %s\n",
                  sent, (unsigned long long)ss.interleaved_tracker, (unsigned long long)ss.pairs,
                  (unsigned long long)ss.rejected_interleaved, ss.last_interleaved);
    assert_int_equal(refused, 0);
    assert_int_equal(ss.interleaved_tracker, sent);
    assert_non_null(strstr(ss.last_interleaved, "no frame counter"));
    check_pairs_true(&c, &s); /* no pair holds a pose of the attacker's */
    assert_int_equal(c.n, 5);
    for (int k = 0; k < 3; k++)
        assert_rejected(&c.ev[k], STATION_REJECT_INTERLEAVED, "interleaved sources");
    for (int k = 3; k < 5; k++)
        assert_int_equal(c.ev[k].kind, STATION_EVENT_PAIR);
    assert_int_equal(ss.source_switches, 0);
    station_destroy(st);

    /* The other way round: the stream carries no counter, a sample with one is another's. */
    st = station_create(&p);
    tracker_sample ts;
    tracker_at(&s, 0.1, &ts);
    assert_int_equal(station_add_tracker(st, &ts, NOW), 0);
    ts.utime += 5000;
    ts.frame = 1000000;
    assert_int_equal(station_add_tracker(st, &ts, NOW), -1);
    ts.frame = -1;
    assert_int_equal(station_add_tracker(st, &ts, NOW), 0);
    station_get_stats(st, &ss);
    assert_int_equal(ss.interleaved_tracker, 1);
    assert_non_null(strstr(ss.last_interleaved, "frame counter on a stream without"));
    station_destroy(st);
}

/* A second publisher that copies everything the cell's samples carry - ids, no frame counter,
 * stamps 1 ms after the cell's, within the lead tolerance - and sends from another UDP port
 * (another process, or another LCM instance on the cell PC): only the sender tells it apart.
 * Without the sender rule its poses went into station 0's window (rejected as moved). A
 * publisher restarted on a new port is accepted after the resync silence, as with other ids. */
static void check_sender(int attack_tracker)
{
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    s.stations = 5;
    collected c = {0};
    int sent;
    int refused =
        run_hijack_kind(st, &s, 5 * period(&s), 0.3, 3.7, attack_tracker, HIJACK_SENDER, &c, &sent);
    station_stats ss;
    station_get_stats(st, &ss);
    uint64_t il = attack_tracker ? ss.interleaved_tracker : ss.interleaved_joints;
    print_message("%s from another port: %d sent, %llu interleaved, %llu pairs, %llu interleaved "
                  "rejections; last: %s\n",
                  attack_tracker ? "tracker" : "joints", sent, (unsigned long long)il,
                  (unsigned long long)ss.pairs, (unsigned long long)ss.rejected_interleaved,
                  ss.last_interleaved);
    assert_int_equal(refused, 0);
    assert_int_equal(il, (uint64_t)sent);
    assert_non_null(strstr(ss.last_interleaved, "other sender, 127.0.0.1:40001 instead of "
                                                "127.0.0.1:40000"));
    check_pairs_true(&c, &s);
    assert_int_equal(c.n, 5);
    for (int k = 0; k < 3; k++)
        assert_rejected(&c.ev[k], STATION_REJECT_INTERLEAVED, "interleaved sources");
    for (int k = 3; k < 5; k++)
        assert_int_equal(c.ev[k].kind, STATION_EVENT_PAIR);
    assert_int_equal(ss.source_switches, 0);
    station_destroy(st);
}

static void test_hijack_other_sender(void **state)
{
    (void)state;
    check_sender(1);
    check_sender(0);

    /* The cell's tracker publisher restarts (a new port): its samples are another sender's
     * until the old one has been silent for the resync samples and second. */
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    tracker_sample ts;
    tracker_at(&s, 0, &ts);
    ts.sender = CELL_SENDER;
    assert_int_equal(station_add_tracker(st, &ts, NOW), 0);
    int silent = (int)(SOURCE_RESYNC_SILENCE_US / 5000);
    for (int i = 0; i < 2 * silent; i++) {
        tracker_at(&s, 0.005 * (i + 1), &ts);
        ts.sender = INTRUDER_SENDER;
        int rc = station_add_tracker(st, &ts, NOW + (int64_t)(i + 1) * 5000);
        assert_int_equal(rc, i < silent - 1 ? -1 : 0);
    }
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(ss.source_switches, 1);
    assert_int_equal(ss.interleaved_tracker, (uint64_t)silent - 1);
    station_destroy(st);
}

/* Issue 10's audit, G1b: a lead raised by 40 ms a sample (each step under the 50 ms tolerance
 * against the previous sample) up to 0.99 s took the stream over and set 898 honest samples
 * aside. Judged against the stream's baseline, only the first attacker sample (40 ms ahead,
 * within the tolerance) is taken; every later one is interleaved, and the cell's samples go on. */
static void check_ramp(int attack_tracker)
{
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    s.stations = 5;
    collected c = {0};
    int sent;
    int refused =
        run_hijack_kind(st, &s, 5 * period(&s), 0.3, 3.7, attack_tracker, HIJACK_RAMP, &c, &sent);
    station_stats ss;
    station_get_stats(st, &ss);
    uint64_t il = attack_tracker ? ss.interleaved_tracker : ss.interleaved_joints;
    print_message("%s ramp: %d sent, %llu interleaved, %d honest refused, %llu pairs, %llu "
                  "switches; last: %s\n",
                  attack_tracker ? "tracker" : "joint", sent, (unsigned long long)il, refused,
                  (unsigned long long)ss.pairs, (unsigned long long)ss.source_switches,
                  ss.last_interleaved);
    /* The first one overtakes the cell's samples of its next 40 ms (joints at 250 Hz: 10, and
     * one more as they are received 1 ms after their stamps) */
    assert_true(refused <= 11);
    assert_int_equal(il, (uint64_t)sent - 1 + (uint64_t)refused);
    assert_int_equal(ss.source_switches, 0);
    assert_non_null(strstr(ss.last_interleaved, "ahead of the stream"));
    check_pairs_true(&c, &s);
    assert_true(ss.pairs >= 2); /* stations 3 and 4, after the attack */
    station_destroy(st);
}

static void test_hijack_ramped_lead(void **state)
{
    (void)state;
    check_ramp(1);
    check_ramp(0);
}

/* The honest cases the lead baseline must take: a tracker whose clock runs 0.3 s ahead of the
 * host's (judged by its lead) and drifts by 100 ppm, received 0..20 ms after its stamps,
 * through loop stalls of 0.4 s and 3 s (the samples of a stall arrive in one batch, then fresh
 * ones), for two minutes at 200 Hz: not one sample set aside. */
static void test_honest_leads_accepted(void **state)
{
    (void)state;
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    collected c = {0};
    int n = 120 * 200;
    double host = 0; /* the host clock when the sample is received (s from T0): increasing */
    for (int i = 0; i < n; i++) {
        double t = i / 200.0;
        double at = t + 0.02 * uniform();
        if (t >= 20.0 && t < 20.4)
            at = 20.4; /* a stall: received when the loop wakes */
        if (t >= 50.0 && t < 53.0)
            at = 53.0;
        host = fmax(host, at);
        tracker_sample ts;
        tracker_at(&s, t, &ts);
        ts.frame = i;
        ts.utime += 300000 + (int64_t)llround(100e-6 * t * 1e6); /* 0.3 s ahead, 100 ppm */
        if (station_add_tracker(st, &ts, T0 + (int64_t)llround(host * 1e6)) != 0) {
            station_stats ss;
            station_get_stats(st, &ss);
            fail_msg("sample %d (t %.3f s) set aside: %s", i, t, ss.last_interleaved);
        }
        drain(st, &c); /* no joints: nothing to judge */
    }
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(ss.interleaved_tracker, 0);
    station_destroy(st);
}

/* The cell publishes (200 Hz); between every two of its samples another publisher sends 150
 * (more than STATION_RESYNC_SAMPLES). It used to take the stream over after 100; a switch now
 * also takes the accepted publisher to have been silent for a second of host time. */
static void test_flood_does_not_resync(void **state)
{
    (void)state;
    station_params p = params();
    station *st = station_create(&p);
    scene s = base_scene();
    collected c = {0};
    int foreign = 0;
    double tj = 0, tt = 0, end = 2 * period(&s);
    while (tj < end || tt < end) {
        int64_t now = T0 + (int64_t)llround(fmin(tj, tt) * 1e6) + 1000;
        if (tj <= tt) {
            joint_sample js;
            joint_sample_at(&s, tj, &js);
            assert_int_equal(station_add_joints(st, &js, now), 0);
            tj += 1.0 / 250;
        } else {
            tracker_sample ts;
            tracker_at(&s, tt, &ts);
            assert_int_equal(station_add_tracker(st, &ts, now), 0);
            for (int i = 0; i < 150 && tt > 0.1 && tt < 0.9; i++) {
                tracker_sample fs = ts;
                snprintf(fs.tracker_id, sizeof fs.tracker_id, "ndi1");
                fs.utime = ts.utime + 1 + i * 10;
                assert_int_equal(station_add_tracker(st, &fs, now), -1);
                foreign++;
            }
            tt += 1.0 / 200;
        }
        drain(st, &c);
    }
    station_stats ss;
    station_get_stats(st, &ss);
    print_message("flood: %d foreign samples, %llu interleaved, %llu switches, %llu pairs\n",
                  foreign, (unsigned long long)ss.interleaved_tracker,
                  (unsigned long long)ss.source_switches, (unsigned long long)ss.pairs);
    assert_true(foreign > 2 * STATION_RESYNC_SAMPLES);
    assert_int_equal(ss.interleaved_tracker, (uint64_t)foreign);
    assert_int_equal(ss.source_switches, 0);
    check_pairs_true(&c, &s);
    assert_true(ss.pairs >= 1); /* station 1 at least: the flood covered station 0 */
    station_destroy(st);
}

/* [station] max_age: a sample stamped more than max_age before the host clock (a recording sent
 * again) is dropped and counted, with the stream and its age; 0 takes any age. */
static void test_stale_samples_dropped(void **state)
{
    (void)state;
    station_params p = params();
    p.max_age_s = 5;
    station *st = station_create(&p);
    scene s = base_scene();
    joint_sample js;
    tracker_sample ts;
    joint_sample_at(&s, 0.5, &js);
    assert_int_equal(station_add_joints(st, &js, js.utime + 6000000), -1);
    tracker_at(&s, 0.5, &ts);
    assert_int_equal(station_add_tracker(st, &ts, ts.utime + 7500000), -1);
    station_stats ss;
    station_get_stats(st, &ss);
    assert_int_equal(ss.dropped_stale, 2);
    assert_non_null(strstr(ss.last_stale, "tracker sample stamped 7.5 s before the host clock"));
    assert_non_null(strstr(ss.last_stale, "max_age 5"));
    assert_string_equal(ss.phase, "idle"); /* nothing of them was kept */
    /* 4 s late is within the bound */
    assert_int_equal(station_add_joints(st, &js, js.utime + 4000000), 0);
    assert_int_equal(station_add_tracker(st, &ts, ts.utime + 4000000), 0);
    station_get_stats(st, &ss);
    assert_int_equal(ss.dropped_stale, 2);
    assert_int_equal(ss.interleaved_tracker + ss.interleaved_joints, 0);
    station_destroy(st);

    p.max_age_s = 0;
    st = station_create(&p);
    assert_int_equal(station_add_joints(st, &js, js.utime + 3600000000LL), 0);
    station_get_stats(st, &ss);
    assert_int_equal(ss.dropped_stale, 0);
    station_destroy(st);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_still_stations_give_pairs),
        cmocka_unit_test(test_moving_robot_gives_nothing),
        cmocka_unit_test(test_hidden_tracker_rejected),
        cmocka_unit_test(test_brief_occlusion_retried),
        cmocka_unit_test(test_tracker_moved_rejected),
        cmocka_unit_test(test_creeping_robot_rejected),
        cmocka_unit_test(test_creep_below_still_threshold_rejected),
        cmocka_unit_test(test_creep_then_stop_counts_only_the_pair),
        cmocka_unit_test(test_tracker_silent_rejected_after_latency),
        cmocka_unit_test(test_silence_judges_pending_window),
        cmocka_unit_test(test_out_of_order_arrival),
        cmocka_unit_test(test_bad_timestamps_dropped),
        cmocka_unit_test(test_hijack_tracker),
        cmocka_unit_test(test_hijack_joints),
        cmocka_unit_test(test_other_ids_and_resync),
        cmocka_unit_test(test_repeated_frame),
        cmocka_unit_test(test_hijack_frame_minus_one),
        cmocka_unit_test(test_hijack_ramped_lead),
        cmocka_unit_test(test_hijack_other_sender),
        cmocka_unit_test(test_honest_leads_accepted),
        cmocka_unit_test(test_flood_does_not_resync),
        cmocka_unit_test(test_stale_samples_dropped),
        cmocka_unit_test(test_capture_command),
        cmocka_unit_test(test_so3_mean_exact),
        cmocka_unit_test(test_sqrt_n_noise_reduction),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
