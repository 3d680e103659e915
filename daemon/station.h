/* axybd — station detection: pure logic over timestamped samples, no I/O, no clock.
 *
 * The robot moves from pose to pose and stops. Joint samples feed a stillness detector: the
 * joints are still while every joint's excursion (max - min) since the still period began stays
 * within joint_still. Once the joints have been still for settle_s, the window
 * [start, start + settle_s] is judged against the tracker samples with timestamps inside it (the
 * two streams are paired by utime, never by arrival order; the later stream is waited for up to
 * max_latency_s). A good window becomes one pair from the averages over it: joints averaged
 * arithmetically, tracker position averaged, tracker rotation averaged on SO(3) (the quaternion
 * eigenvector mean), which cuts white noise by about sqrt(N). A bad window (tracker hidden: too
 * few visible samples or too many dropouts; tracker moved: spread too large) is retried a quarter
 * window later while the joints stay still; a still period that ends without a pair is rejected
 * once, with the last reason. After a pair, the next station starts only once the joints move.
 * No station vanishes unsaid: a still period long enough for a window that ended while the one
 * waiting window was an earlier station's is rejected (tracker late); still periods too short
 * for a window, one after the other, are one rejection once they span settle_s (the robot
 * crept, or - across gaps of the joint stream after which the joints are where they were -
 * its samples were lost: GAPS); a station in progress when the joint stream's publisher
 * changes is rejected (interleaved).
 *
 * Within one stream, a sample that leads the host clock by more than max_future_s, or lags it by
 * more than max_age_s (when not 0), is dropped and counted. Each stream has one accepted
 * publisher (the first one heard): a sample from another (other ids; another sender, the UDP
 * address and port of an LCM message when both are known; no frame counter on a
 * stream whose tracker counts frames, or one on a stream without; a utime or tracker frame
 * counter that does not increase; a sample ahead of the host clock by more than
 * STATION_LEAD_TOL_US beyond the stream's baseline lead, a baseline that follows the accepted
 * samples' lead by 1 ms per second up and 10 ms per second down; not the tracker's last frame
 * again with its utime, a repeat that is only dropped) is "interleaved": it is not used, it is
 * counted, and no pair is formed from a window that had one (by its utime, or by the stream's
 * time when it came). So a second publisher cannot move the stream's clock far ahead and
 * silence the first by its timestamps, nor have its poses mixed into a pair, as long as its
 * samples differ from the cell's in sender, ids, frame counters or stamps (see daemon/README.md,
 * "Threat model", for what it can still do). When the accepted publisher has been silent for
 * STATION_RESYNC_SAMPLES interleaved samples in a row and SOURCE_RESYNC_SILENCE_US of host time,
 * the other one is accepted instead (a restarted bridge, a clock step): the samples it overtook
 * are forgotten. */
#ifndef AXYBD_STATION_H
#define AXYBD_STATION_H

#include <stdint.h>

#include "sample.h"
#include "source.h"

/* The admission rules' constants (source.h: the continuous window applies the same rules). */
#define STATION_LEAD_TOL_US    SOURCE_LEAD_TOL_US
#define STATION_RESYNC_SAMPLES SOURCE_RESYNC_SAMPLES

typedef struct station_params {
    double settle_s;        /* still time before a pair is taken; also the averaging window */
    double joint_still_rad; /* max joint excursion over the still period */
    double spread_pos;      /* max distance of a tracker position from the window's mean */
    double spread_rot_rad;  /* max angle of a tracker rotation from the window's mean */
    int min_samples;        /* visible tracker samples needed in a window */
    double max_dropout;     /* max fraction of tracker samples in the window not visible */
    double max_latency_s;   /* how long the joint stream may lead the tracker's */
    double max_future_s;    /* how far a sample may lead the host clock */
    double max_age_s;       /* how far it may lag it (0 = any: a replay's stamps are past) */
    int auto_detect;        /* 0: pairs only by station_capture */
} station_params;

/* One pair candidate: averaged joints (B_i via FK) and averaged tracker pose (A_i). */
typedef struct station_pair {
    int64_t t_start, t_end; /* the averaging window, utime */
    int num_joints;
    double q[SAMPLE_MAX_JOINTS];
    double position[3];
    double orientation[4]; /* w, x, y, z; w >= 0 */
    int joint_samples;
    int tracker_samples; /* in the window, visible or not */
    int tracker_visible;
    double spread_pos; /* as judged: max distance from the mean position */
    double spread_rot; /* rad: max angle from the mean rotation */
    double error_rms;  /* mean of the tracker's own estimates; negative = unknown */
    int excluded;      /* set by the store only: dropped from the solves by command (kept) */
} station_pair;

typedef enum station_reject {
    STATION_REJECT_NONE = 0,
    STATION_REJECT_HIDDEN = 1,      /* too few visible tracker samples, or too many dropouts */
    STATION_REJECT_MOVED = 2,       /* tracker spread too large while the joints were still */
    STATION_REJECT_MOVING = 3,      /* capture command while the joints were not still */
    STATION_REJECT_NO_DATA = 4,     /* capture command without joint samples */
    STATION_REJECT_INTERLEAVED = 5, /* samples of a second publisher in the window */
    STATION_REJECT_GAPS = 6         /* still long enough, but cut by gaps in the joint stream */
} station_reject;

typedef enum station_event_kind {
    STATION_EVENT_PAIR = 1,
    STATION_EVENT_REJECTED = 2
} station_event_kind;

typedef struct station_event {
    station_event_kind kind;
    station_reject reason; /* REJECTED */
    int by_command;
    station_pair pair; /* PAIR; for REJECTED the window and the counts that were judged */
    char message[160]; /* REJECTED: the reason with figures */
} station_event;

typedef struct station_stats {
    uint64_t pairs;
    uint64_t rejected;
    uint64_t rejected_hidden, rejected_moved, rejected_moving, rejected_interleaved;
    uint64_t rejected_gaps;
    uint64_t interleaved_tracker, interleaved_joints; /* samples of a second publisher */
    uint64_t source_switches;   /* another publisher accepted after the first fell silent */
    char last_interleaved[160]; /* the stream, the reason, the figures */
    uint64_t dropped_future;    /* utime too far ahead of the host clock */
    uint64_t dropped_stale;     /* utime more than max_age behind it (a replayed recording) */
    char last_stale[160];       /* the stream and the sample's age */
    uint64_t dropped_repeats;   /* the accepted tracker's last frame again (same utime, frame) */
    uint64_t dropped_joints;    /* joint count changed within the stream */
    char last_rejection[160];
    const char *phase; /* "idle" (no joints yet), "moving", "settling", "station" (pair taken) */
} station_stats;

typedef struct station station;

/* NULL when out of memory. */
station *station_create(const station_params *params);
void station_get_params(const station *s, station_params *out);
/* 1 when a and b hold the same thresholds (field by field). */
int station_params_equal(const station_params *a, const station_params *b);
void station_destroy(station *s);

/* The samples of each stream in increasing utime; now_us is the host clock (CLOCK_REALTIME)
 * when the sample was received. Returns 0 when kept, -1 when dropped (counted in the stats). Events
 * that result are queued. */
int station_add_tracker(station *s, const tracker_sample *t, int64_t now_us);
int station_add_joints(station *s, const joint_sample *j, int64_t now_us);

/* Both streams have been silent for silent_s seconds of host time (the daemon's clock: sample
 * utimes need not follow it). Ends the still period after settle_s / 2, like a gap in the joint
 * stream, and judges a window still waiting for the tracker after max_latency_s, with the
 * samples it has: a station is never left pending when the input stops. */
void station_on_silence(station *s, double silent_s);

/* Explicit capture: judges the latest settle_s of data now (the joints must be still over it
 * too) and queues a PAIR or REJECTED event with by_command set. */
void station_capture(station *s);

/* Pops the next queued event; 1 when one was returned, 0 when the queue is empty. */
int station_next_event(station *s, station_event *out);
/* 1 when station_next_event has an event to give. */
int station_has_event(const station *s);

void station_get_stats(const station *s, station_stats *out);

/* The quaternion mean of n unit quaternions (w,x,y,z): the eigenvector of the largest eigenvalue
 * of sum q q^T (Markley et al., "Averaging Quaternions", 2007), which ignores the sign ambiguity
 * q ~ -q. Returns it with w >= 0. Exposed for tests. */
void station_quat_mean(const double (*q)[4], int n, double out[4]);
/* Angle (rad, 0..pi) between the rotations of two unit quaternions. */
double station_quat_angle(const double a[4], const double b[4]);

#endif
