/* axyb drivers — the samples every input produces, whether it is LCM, a serial tracker or a
 * CAN bus. The daemon's pair logic sees only these. */
#ifndef AXYB_DRIVERS_SAMPLE_H
#define AXYB_DRIVERS_SAMPLE_H

#include <stdint.h>

#define SAMPLE_MAX_JOINTS 16
#define SAMPLE_ID_LEN     32

/* Who sent a sample over the network: its IPv4 address and UDP port, (address << 16) | port in
 * host order (daemon/lcmrx.c). 0 = not known: a serial or CAN driver's sample, or one that
 * came through another LCM provider than udpm. */
typedef uint64_t sample_sender;

/* A_i candidate: T_world_tool from a tracker. */
typedef struct tracker_sample {
    int64_t utime; /* host clock (CLOCK_REALTIME) at reception, microseconds */
    char tracker_id[SAMPLE_ID_LEN];
    char target_id[SAMPLE_ID_LEN];
    int64_t frame;         /* tracker frame counter, -1 if none */
    double position[3];    /* length unit of the tracker (mm) */
    double orientation[4]; /* unit quaternion w, x, y, z */
    double error_rms;      /* tracker's error estimate; negative = unknown */
    int visible;           /* 0: missing/disabled; pose fields undefined */
    sample_sender sender;
} tracker_sample;

/* B_i candidate: joint readings of one robot. */
typedef struct joint_sample {
    int64_t utime; /* host clock at reception, microseconds */
    char robot_id[SAMPLE_ID_LEN];
    int num_joints;                     /* 1..SAMPLE_MAX_JOINTS */
    double position[SAMPLE_MAX_JOINTS]; /* rad (length for prismatic joints) */
    int has_velocity;
    double velocity[SAMPLE_MAX_JOINTS];
    sample_sender sender;
} joint_sample;

#endif
