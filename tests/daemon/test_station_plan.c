/* Every station of a plan is accounted for: the simulated cell's plan (tools/sim/simcell.h, the
 * one axyb-sim-cell publishes) is replayed sample by sample, in time order, into the station
 * detector with the daemon's own [station] parameters, and each of its stations must end as a
 * pair or as a rejection (queued as an event, which axybd logs, and counted in the stats that
 * its status carries) - never vanish. Clean streams, and streams with the disturbances a loaded
 * host gives: samples lost in bursts, and the tracker stream arriving late. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "axybd_internal.h"
#include "simcell.h"

typedef struct counts {
    int pairs, rejected;
    uint64_t stat_pairs, stat_rejected, stat_gaps;
    char last_rejection[160];
} counts;

/* A disturbance: which samples are lost (1) at simulated time t. */
typedef struct disturb {
    double lose_every_s;  /* a burst of lost samples of both streams every this (0: none) */
    double lose_for_s;    /* ... this long */
    double tracker_lag_s; /* the tracker's samples reach the station this much later */
} disturb;

static void drain(station *st, counts *c)
{
    station_event ev;
    while (station_next_event(st, &ev)) {
        if (ev.kind == STATION_EVENT_PAIR) {
            c->pairs++;
        } else {
            c->rejected++;
            print_message("  rejected: %s\n", ev.message);
        }
    }
}

static int lost(const disturb *d, double t)
{
    return d->lose_every_s > 0 && fmod(t, d->lose_every_s) >= d->lose_every_s - d->lose_for_s;
}

/* The plan of axyb-sim-cell --seed seed --stations n --dwell dwell --move move at its default
 * rates (joints 250 Hz, tracker 200 Hz) into a station with the daemon's parameters for
 * station_conf ([station] section text). */
static void replay(const char *station_conf, uint64_t seed, int n, double dwell, double move,
                   const disturb *d, counts *c)
{
    config cfg;
    config_errors errs;
    assert_int_equal(config_parse(station_conf, strlen(station_conf), &cfg, &errs), 0);
    station_params sp;
    daemon_station_params(&cfg, &sp);
    station *st = station_create(&sp);
    assert_non_null(st);

    simcell_config sc;
    simcell_config_default(&sc);
    sc.seed = seed;
    sc.stations = n;
    sc.dwell_s = dwell;
    sc.move_s = move;
    simcell *cell;
    char err[256];
    assert_int_equal(simcell_create(&sc, &cell, err, sizeof err), 0);
    const double end = simcell_duration(cell);
    const int64_t t0 = 1700000000000000LL;
    const double jp = 1.0 / 250, tp = 1.0 / 200;
    memset(c, 0, sizeof *c);
    /* The two streams merged by arrival: a sample of simulated time t arrives at t (joints) or
     * t + tracker_lag (tracker); the host clock is the arrival time. */
    long jk = 0, tk = 0;
    for (;;) {
        double tj = jk * jp, tt = tk * tp;
        if (tj > end && tt > end)
            break;
        int joints_next = tj <= end && (tt > end || tj <= tt + d->tracker_lag_s);
        if (joints_next) {
            jk++;
            if (lost(d, tj))
                continue;
            joint_sample js;
            int64_t utime = t0 + llround(tj * 1e6);
            simcell_joints(cell, tj, utime, &js);
            station_add_joints(st, &js, utime);
        } else {
            tk++;
            if (lost(d, tt))
                continue;
            tracker_sample ts;
            int64_t utime = t0 + llround(tt * 1e6);
            simcell_tracker(cell, tt, utime, &ts);
            station_add_tracker(st, &ts, utime + llround(d->tracker_lag_s * 1e6));
        }
        drain(st, c);
    }
    /* The simulator exits at the end of the last dwell: the input falls silent. */
    station_on_silence(st, 2.0);
    drain(st, c);
    station_stats ss;
    station_get_stats(st, &ss);
    c->stat_pairs = ss.pairs;
    c->stat_rejected = ss.rejected;
    c->stat_gaps = ss.rejected_gaps;
    snprintf(c->last_rejection, sizeof c->last_rejection, "%s", ss.last_rejection);
    station_destroy(st);
    simcell_destroy(cell);
}

static void check(const char *what, const counts *c, int n)
{
    print_message("%s: %d stations, %d pairs, %d rejected (stats %llu, %llu; last \"%s\")\n", what,
                  n, c->pairs, c->rejected, (unsigned long long)c->stat_pairs,
                  (unsigned long long)c->stat_rejected, c->last_rejection);
    assert_int_equal((int)c->stat_pairs, c->pairs);
    assert_int_equal((int)c->stat_rejected, c->rejected);
    assert_int_equal(c->pairs + c->rejected, n);
}

/* system_kinematics_urdf's plan: 48 stations of 0.5 s + 0.25 s, settle_time 0.15. */
#define KIN_CONF "[station]\nsettle_time = 0.15\n"

static void test_clean_plan(void **state)
{
    (void)state;
    disturb d = {0, 0, 0};
    counts c;
    replay(KIN_CONF, 21, 48, 0.5, 0.25, &d, &c);
    check("clean, 48 x (0.5 + 0.25) s", &c, 48);
    assert_int_equal(c.pairs, 48);
}

static void test_default_plan(void **state)
{
    (void)state;
    disturb d = {0, 0, 0};
    counts c;
    replay("", 7, 12, 2.0, 1.5, &d, &c); /* axyb-sim-cell's and axybd's defaults */
    check("clean, defaults", &c, 12);
    assert_int_equal(c.pairs, 12);
}

/* Bursts of lost samples (a stalled simulator or host): 0.08 s (over settle_time / 2: a gap)
 * every 0.18 s cuts each dwell into pieces of 0.1 s, shorter than settle_time, none of which can
 * be judged - each station must still be rejected, with its reason, not lost. */
static void test_lost_bursts(void **state)
{
    (void)state;
    disturb d = {0.18, 0.08, 0};
    counts c;
    replay(KIN_CONF, 21, 48, 0.5, 0.25, &d, &c);
    check("0.08 s lost every 0.18 s", &c, 48);
    assert_true(c.stat_gaps > 0);
    assert_non_null(strstr(c.last_rejection, "joint samples missing"));
}

/* The tracker arriving 0.6 s after the joints (a lagging bridge; max_latency 0.5 s by default):
 * each window waits for it until its still period is long over. */
static void test_tracker_lag(void **state)
{
    (void)state;
    disturb d = {0, 0, 0.6};
    counts c;
    replay(KIN_CONF, 21, 48, 0.5, 0.25, &d, &c);
    check("tracker 0.6 s late", &c, 48);
}

/* The tracker 1.5 s late, waited for (max_latency 3 s): a window waits longer than a whole
 * station lasts, so the next station's still period can end while the one window that may
 * wait is still the previous station's. */
static void test_tracker_later_than_a_station(void **state)
{
    (void)state;
    disturb d = {0, 0, 1.5};
    counts c;
    replay("[station]\nsettle_time = 0.15\nmax_latency = 3\n", 21, 48, 0.5, 0.25, &d, &c);
    check("tracker 1.5 s late, waited for", &c, 48);
    assert_true(c.pairs > 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_clean_plan),
        cmocka_unit_test(test_default_plan),
        cmocka_unit_test(test_lost_bursts),
        cmocka_unit_test(test_tracker_lag),
        cmocka_unit_test(test_tracker_later_than_a_station),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
