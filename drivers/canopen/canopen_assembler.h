/* axyb CANopen driver — joint assembler: the TPDOs of one cycle form one joint sample.
 *
 * SYNC mode: a SYNC frame opens a cycle (synchronous TPDOs answer it, CiA 301); the cycle's time
 * is the SYNC's reception time, the instant the drives latched their positions. The sample is
 * emitted as soon as every joint arrived. A cycle still incomplete when the next SYNC comes is
 * counted and dropped. Frames before the first SYNC belong to no cycle (counted as orphans).
 *
 * Window mode (no SYNC on the bus): the first frame opens a cycle that lasts window_us; its time
 * is that frame's reception time. A cycle is emitted when complete; it is counted incomplete and
 * dropped when the window passes, or when a joint already filled arrives again (the next cycle
 * began before this one finished).
 *
 * A sample is never emitted half-filled. Times are the caller's, in microseconds; the assembler
 * reads no clock, so a log replays deterministically. */
#ifndef AXYB_CANOPEN_ASSEMBLER_H
#define AXYB_CANOPEN_ASSEMBLER_H

#include <stdint.h>

#include "sample.h"

typedef struct canopen_asm_stats {
    uint64_t complete;     /* cycles emitted */
    uint64_t incomplete;   /* cycles dropped because a joint was missing (empty SYNC cycles too) */
    uint64_t duplicates;   /* a joint seen twice in one SYNC cycle (the later value is ignored) */
    uint64_t orphans;      /* TPDOs before the first SYNC (SYNC mode) */
    uint32_t last_missing; /* joints missing from the last incomplete cycle (bit j = joint j) */
} canopen_asm_stats;

typedef struct canopen_asm {
    int num_joints;
    int sync_mode;
    int64_t window_us;
    uint32_t all;  /* mask of every joint */
    int seen_sync; /* SYNC mode: a SYNC has been seen */
    int open;      /* a cycle is collecting */
    uint32_t have; /* joints filled in the open cycle */
    int64_t start_us;
    double value[SAMPLE_MAX_JOINTS];
    canopen_asm_stats stats;
} canopen_asm;

void canopen_asm_init(canopen_asm *a, int num_joints, int sync_mode, int64_t window_us);

/* A SYNC at t. In window mode SYNC frames are ignored. */
void canopen_asm_sync(canopen_asm *a, int64_t t_us);

/* Joint values decoded from one frame received at t (bit j of mask = values[j]). Returns 1 when
 * this completed a cycle: positions[0..num_joints-1] and *utime are then the sample. */
int canopen_asm_values(canopen_asm *a, int64_t t_us, uint32_t mask, const double *values,
                       double *positions, int64_t *utime);

/* Window mode: time at which the open cycle expires, or -1. */
int64_t canopen_asm_deadline(const canopen_asm *a);
/* Window mode: drops the open cycle if its window has passed by now. */
void canopen_asm_expire(canopen_asm *a, int64_t now_us);
/* End of input: drops an open cycle that had some joints (counted incomplete). */
void canopen_asm_flush(canopen_asm *a);

#endif
