/* axybd — calibration from continuous motion ([station] mode = continuous | both; issue 13).
 *
 * Keeps a bounded window of both streams (the last [continuous] window_s seconds, at most
 * window_s x max_rate_hz samples per stream), and every solve_interval_s hands a copy of it to a
 * worker thread that estimates the time offset between the streams, forms pairs and solves
 * (axyb_stream_solve, libaxyb's timesync.h). The loop only copies the window (a few ms for a
 * minute of data, measured: continuous_stats) and picks the result up when it is ready; the
 * solve itself, hundreds of ms for thousands of pairs, never runs on the loop.
 *
 * Memory: two copies of the window (the ring and the worker's), each max_rate_hz x window_s x
 * (sizeof(axyb_stream_pose) + sizeof(axyb_stream_joints)) bytes at most: 2 x 60 000 x (128 +
 * 136) = 32 MB reserved with the defaults, sized at configure time and never grown; only what
 * the actual rates fill is touched (7 MB at 200 + 250 Hz); the worker's residuals of every pair,
 * 24 bytes per tracker sample of the window (1.4 MB with the defaults).
 *
 * One publisher per stream: samples are admitted by the station path's rules (source.h, the
 * rules in station.h). A sample of another publisher ("interleaved") never enters the window
 * and never moves its stream's clock; the times it touches (its own utime and the stream's time
 * when it came; for the joint stream widened by max_offset_ms, the offset's range) become spans,
 * joined when less than CONTINUOUS_SPAN_JOIN_US apart, and every solve sees the window's tracker
 * samples within a span (and the nearest one either side) as dropouts: the solve forms no pair
 * there nor within its guard_ms of one, so no pair mixes two publishers. */
#ifndef AXYBD_CONTINUOUS_H
#define AXYBD_CONTINUOUS_H

#include <stddef.h>
#include <stdint.h>

#include "axyb/timesync.h"
#include "config.h"
#include "sample.h"
#include "source.h"

/* Interleaved samples closer than this are one attack (a publisher at 10 Hz or faster): the time
 * between them is refused too. Farther apart, each costs only its own neighbourhood: a sample
 * of the accepted publisher that steps back (a jittery clock, a sender that fell behind its
 * schedule) looks exactly like one that lost a race to another publisher, and is treated so. */
#define CONTINUOUS_SPAN_JOIN_US 100000
/* Spans remembered (16 KB); beyond, a new one joins its nearest (more refused, never less). */
#define CONTINUOUS_SPANS 1024
/* Residuals a result carries for the calibration message: all pairs' up to this many, else this
 * many evenly spaced over the pairs in time order (17 bytes each in the message: 17 KB). */
#define CONTINUOUS_RESIDUALS 1000

typedef struct continuous continuous;

/* The outcome of one solve on the worker. */
typedef struct continuous_result {
    axyb_status status;   /* of axyb_stream_solve */
    char message[320];    /* why it failed (status != AXYB_OK) */
    axyb_stream_result r; /* the offset, its std, the pairs and the solve (status AXYB_OK) */
    size_t tracker_samples, joint_samples; /* in the window it was solved from */
    double window_s;                       /* the window's length (joint stream) */
    double copy_ms;                        /* the loop's part: copying the window */
    double solve_ms, cpu_ms;               /* the worker's: wall and thread CPU time */
    /* Tracker samples of the window left out (seen as dropouts) for interleaved sources, the
     * time the spans covered within the window, and how many spans. */
    size_t masked, spans;
    double masked_s;
    /* The residuals (status AXYB_OK): num_res of them, all pairs' when r.pairs <=
     * CONTINUOUS_RESIDUALS, else pair k * r.pairs / CONTINUOUS_RESIDUALS for k = 0..; outliers
     * counts over all the pairs. */
    size_t num_res, outliers;
    axyb_residual res[CONTINUOUS_RESIDUALS];
} continuous_result;

/* What was set aside before the window (totals since the start). */
typedef struct continuous_stats {
    uint64_t interleaved_tracker, interleaved_joints; /* samples of another publisher */
    uint64_t source_switches;   /* another publisher accepted after the first fell silent */
    uint64_t dropped_future;    /* utime more than [station] max_future ahead of the host clock */
    uint64_t dropped_stale;     /* ... or more than [station] max_age behind it */
    char last_stale[160];       /* the stream and the sample's age */
    uint64_t dropped_repeats;   /* the accepted tracker's last frame again */
    uint64_t dropped_joints;    /* a joint count other than the model's */
    char last_interleaved[160]; /* the stream, the reason, the figures */
    size_t spans;               /* interleaved spans remembered now */
} continuous_stats;

/* Sizes the window from cfg ([continuous], [solve], the robot model) and starts the worker.
 * NULL with err (out of memory, pthread_create). */
continuous *continuous_create(const config *cfg, char *err, size_t err_len);
/* Stops the worker (waits for a solve in progress) and frees everything. */
void continuous_destroy(continuous *c);
/* A reload: keeps the window unless its size, the robot's joint count or the mode changed. 0 or
 * -1 with err (the old settings stay). */
int continuous_configure(continuous *c, const config *cfg, char *err, size_t err_len);

/* Samples in stream order; now_us: the host clock (CLOCK_REALTIME) when it was received. A
 * sample of another publisher is set aside and its times refused (see the top); one too far in
 * the future or the past, a repeated frame or a wrong joint count is dropped; each counted
 * (continuous_get_stats). */
void continuous_add_tracker(continuous *c, const tracker_sample *s, int64_t now_us);
void continuous_add_joints(continuous *c, const joint_sample *s, int64_t now_us);
/* Drops the window (a RESET command); the last good result stays. */
void continuous_clear(continuous *c);

/* Called from the loop: starts a solve when solve_interval_s has passed since the last one
 * started (or one was requested) and the worker is idle (returns 1 then), else 0. now:
 * CLOCK_MONOTONIC us. */
int continuous_tick(continuous *c, int64_t now);
/* A SOLVE command: the next tick starts a solve whatever solve_interval_s says, also of a window
 * solved before (as soon as the worker is idle). 0, or -1 when the window has fewer than 2
 * samples of a stream (nothing requested). */
int continuous_request(continuous *c);
/* A finished solve: 1 and *out, else 0. The last successful one is kept (continuous_good). */
int continuous_take(continuous *c, continuous_result *out);
/* The last successful solve, NULL before there is one. */
const continuous_result *continuous_good(const continuous *c);
/* calibration.json of the last successful solve with "time_offset" (malloc'd), NULL when there
 * is none. */
char *continuous_json(const continuous *c);
/* Samples dropped (not interleaved): too far in the future or past, repeats, a joint count other
 * than the model's (both streams). */
uint64_t continuous_dropped(const continuous *c);
void continuous_get_stats(const continuous *c, continuous_stats *out);
/* Samples in the window now, per stream, and the capacity of each ring. */
void continuous_window(const continuous *c, size_t *tracker, size_t *joints, size_t *capacity);

#endif
