/* axybd — one publisher per stream: the accepted publisher of one input stream and the verdict
 * on each sample against it (the rules are in station.h). Shared by the station path
 * (station.c) and the continuous window (continuous.c), so both set aside the same samples.
 * Pure logic, no I/O, no clock. */
#ifndef AXYBD_SOURCE_H
#define AXYBD_SOURCE_H

#include <stddef.h>
#include <stdint.h>

#include "sample.h"

/* A sample ahead of the host clock by more than this may lead it by this much more than its
 * stream's baseline lead does. */
#define SOURCE_LEAD_TOL_US 50000
/* How fast the baseline lead follows the accepted samples' (source.c follow_lead): up by 1 ms
 * per s of host time (ten times the drift of a poor crystal; a lead raised faster than this is
 * caught once it is TOL ahead), down by 10 ms per s; a gap between two samples counts as
 * SOURCE_LEAD_STEP_US at most. */
#define SOURCE_LEAD_RISE_PPM 1000
#define SOURCE_LEAD_FALL_PPM 10000
#define SOURCE_LEAD_STEP_US  100000
/* Interleaved samples in a row, none from the accepted publisher, before the other is
 * accepted ... */
#define SOURCE_RESYNC_SAMPLES 100
/* ... and the host time without an accepted sample that this takes as well. */
#define SOURCE_RESYNC_SILENCE_US 1000000

/* The accepted publisher of one stream; all zero = none heard yet. */
typedef struct source {
    int known;
    char id_a[SAMPLE_ID_LEN], id_b[SAMPLE_ID_LEN]; /* tracker_id and target_id / robot_id */
    sample_sender sender;                          /* its network address and port; 0 = not known */
    int64_t frame;        /* its last tracker frame counter; -1: its samples carry none */
    int64_t lead;         /* baseline of utime - host clock (source.c follow_lead) */
    int64_t heard_us;     /* host clock of its last accepted sample */
    uint64_t foreign_run; /* interleaved samples since its last one */
} source;

typedef enum source_verdict {
    SOURCE_ACCEPT = 0,     /* the accepted publisher (or the first one heard) */
    SOURCE_SWITCH = 1,     /* accepted: the old publisher fell silent; the caller drops what
                              its stream holds at or after the sample's utime */
    SOURCE_REPEAT = 2,     /* the accepted tracker's last frame again: dropped, not foreign */
    SOURCE_INTERLEAVED = 3 /* another publisher: not used; why says so with figures */
} source_verdict;

/* The verdict on one sample. ids: tracker_id/target_id, or "" and robot_id; sender: where the
 * sample came from (0 = not known: then only the other rules tell publishers apart); frame: the
 * tracker's frame counter (-1 = none; joints -1); last: the stream's newest accepted utime
 * (INT64_MIN = none); now_us: the host clock (CLOCK_REALTIME). On ACCEPT and SWITCH src follows the
 * sample. */
source_verdict source_admit(source *src, const char *id_a, const char *id_b, sample_sender sender,
                            int64_t frame, int64_t utime, int64_t last, int64_t now_us, char *why,
                            size_t why_len);

#endif
