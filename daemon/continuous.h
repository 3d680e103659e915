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
 * the actual rates fill is touched (7 MB at 200 + 250 Hz). */
#ifndef AXYBD_CONTINUOUS_H
#define AXYBD_CONTINUOUS_H

#include <stddef.h>
#include <stdint.h>

#include "axyb/timesync.h"
#include "config.h"
#include "sample.h"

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
} continuous_result;

/* Sizes the window from cfg ([continuous], [solve], the robot model) and starts the worker.
 * NULL with err (out of memory, pthread_create). */
continuous *continuous_create(const config *cfg, char *err, size_t err_len);
/* Stops the worker (waits for a solve in progress) and frees everything. */
void continuous_destroy(continuous *c);
/* A reload: keeps the window unless its size, the robot's joint count or the mode changed. 0 or
 * -1 with err (the old settings stay). */
int continuous_configure(continuous *c, const config *cfg, char *err, size_t err_len);

/* Samples in stream order; one whose utime does not increase is dropped and counted. */
void continuous_add_tracker(continuous *c, const tracker_sample *s);
void continuous_add_joints(continuous *c, const joint_sample *s);
/* Drops the window (a RESET command); the last good result stays. */
void continuous_clear(continuous *c);

/* Called from the loop: starts a solve when solve_interval_s has passed since the last one
 * started and the worker is idle (returns 1 then), else 0. now: CLOCK_MONOTONIC us. */
int continuous_tick(continuous *c, int64_t now);
/* A finished solve: 1 and *out, else 0. The last successful one is kept (continuous_good). */
int continuous_take(continuous *c, continuous_result *out);
/* The last successful solve, NULL before there is one. */
const continuous_result *continuous_good(const continuous *c);
/* calibration.json of the last successful solve with "time_offset" (malloc'd), NULL when there
 * is none. */
char *continuous_json(const continuous *c);
/* Samples dropped for utimes that do not increase or a joint count other than the model's
 * (both streams). */
uint64_t continuous_dropped(const continuous *c);
/* Samples in the window now, per stream, and the capacity of each ring. */
void continuous_window(const continuous *c, size_t *tracker, size_t *joints, size_t *capacity);

#endif
