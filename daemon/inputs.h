/* axybd — the two inputs (tracker, joints): each either an LCM channel or a hardware driver from
 * the driver table. Both kinds end as validated tracker_sample / joint_sample handed to the
 * callbacks; anything invalid is counted by kind and dropped. */
#ifndef AXYBD_INPUTS_H
#define AXYBD_INPUTS_H

#include <stddef.h>
#include <stdint.h>

#include <lcm/lcm.h>

#include "config.h"
#include "lcmrx.h"
#include "sample.h"

typedef struct inputs_callbacks {
    void (*tracker)(void *user, const tracker_sample *s);
    void (*joints)(void *user, const joint_sample *s);
    void *user;
} inputs_callbacks;

typedef struct inputs_counters {
    uint64_t tracker_msgs, joint_msgs; /* valid samples passed on */
    uint64_t invalid_nan;              /* NaN/Inf in a pose or joint value */
    uint64_t invalid_quaternion;       /* | |q| - 1 | above tolerance */
    uint64_t invalid_joint_count;      /* num_joints differs from the robot model */
    uint64_t invalid_other;            /* e.g. velocity count, bad utime */
    uint64_t undecodable;              /* truncated or foreign LCM payloads */
    uint64_t other_id;                 /* another target/robot id: ignored, not an error */
    uint64_t driver_errors;            /* CRC, framing, device errors of the drivers */
    uint64_t oversize;                 /* LCM payloads over max_message_size, not decoded */
    uint64_t queue_full;               /* udpm: lost to a full buffer; else: full drains */
    uint64_t auth_unsigned;            /* [lcm] key_file set: input without a MAC */
    uint64_t auth_bad;                 /* ... with a wrong MAC or another key's id */
    char last_error[200];
} inputs_counters;

typedef struct inputs inputs;

/* Subscribes / opens drivers. model_joints: the joint count the robot model expects. With rx
 * (a udpm URL) the LCM inputs are subscribed there (before lcmrx_start), and its counters
 * (every channel's) join inputs_get_counters' oversize and queue_full (its buffer's drops and the
 * kernel's on its socket); else on lcm. */
inputs *inputs_open(const config *cfg, int model_joints, lcm_t *lcm, lcmrx *rx,
                    const inputs_callbacks *cb, char *err, size_t err_len);
void inputs_close(inputs *in);

/* The drivers' descriptors (-1 when none); at most 2. */
void inputs_fds(inputs *in, int fds[2]);
void inputs_on_readable(inputs *in, int fd, int64_t mono_us);
void inputs_on_timer(inputs *in, int64_t mono_us);
int64_t inputs_next_deadline(inputs *in); /* CLOCK_MONOTONIC us, -1 if none */
/* "lcm", or the driver's link state. which: 0 tracker, 1 joints. */
const char *inputs_link(inputs *in, int which);
/* During a callback: the host clock (CLOCK_REALTIME, us) at which the LCM message being
 * delivered was received (by the udpm reader thread, or liblcm), so a sample is judged by when
 * it came, not by when a stalled loop got to it; 0 for a driver's sample. */
int64_t inputs_received_us(const inputs *in);
void inputs_get_counters(inputs *in, inputs_counters *out);
/* Around one drain of LCM: begin resets the per-input counts of messages handled; end returns
 * the largest of them and counts a full queue for each input that had queue_capacity + 1
 * messages waiting (LCM's queue holds no more; it drops the rest without counting). */
void inputs_drain_begin(inputs *in);
int inputs_drain_end(inputs *in);

/* Validation shared by LCM and drivers; 0 = valid (a tracker quaternion is normalised), else -1
 * with the counter bumped and why filled. Exposed for tests. */
int inputs_check_tracker(tracker_sample *s, inputs_counters *c, char *why, size_t why_len);
int inputs_check_joints(const joint_sample *s, int model_joints, inputs_counters *c, char *why,
                        size_t why_len);

#endif
