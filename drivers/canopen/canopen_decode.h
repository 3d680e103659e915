/* axyb CANopen driver — TPDO and error-frame decoding.
 *
 * A joint's position arrives as the CiA 402 "position actual value" (object 0x6064, INTEGER32,
 * little-endian, encoder increments) mapped into a TPDO of its node. Which TPDO and which byte
 * offset depends on the device's mapping (objects 0x1A00..0x1A03), which differs between vendors,
 * so it comes from configuration rather than being assumed. CiA 406 encoders map their position
 * value (0x6004, also INTEGER32) the same way, so they are decoded by the same code.
 *
 *   q = sign * counts * scale + offset_rad
 *
 * Frames are the kernel's own `struct can_frame` (<linux/can.h>), bytes as SocketCAN delivers
 * them. */
#ifndef AXYB_CANOPEN_DECODE_H
#define AXYB_CANOPEN_DECODE_H

#include <stddef.h>
#include <stdint.h>

#include <linux/can.h>

#include "sample.h"

#define CANOPEN_SYNC_COB 0x080u /* CiA 301 default COB-ID of SYNC */
#define CANOPEN_NODE_MAX 127
#define CANOPEN_PDO_MAX  4

typedef struct canopen_joint_map {
    int node;          /* 1..127 */
    int pdo;           /* TPDO number 1..4: COB-ID 0x180/0x280/0x380/0x480 + node */
    int byte;          /* byte offset of the INT32 in the PDO payload, 0..4 */
    double scale;      /* rad (or length unit) per count, > 0 */
    int sign;          /* +1 or -1 */
    double offset_rad; /* added after scaling */
} canopen_joint_map;

typedef struct canopen_map {
    int num_joints; /* 1..SAMPLE_MAX_JOINTS */
    canopen_joint_map joint[SAMPLE_MAX_JOINTS];
    /* Derived by canopen_map_index(): for each 11-bit COB-ID, the joints it carries (bit j =
     * joint j), so decoding a frame is one table look-up. */
    uint32_t cob_joints[CAN_SFF_MASK + 1];
} canopen_map;

/* COB-ID of TPDO `pdo` (1..4) of `node`: 0x180, 0x280, 0x380, 0x480 + node. */
static inline uint32_t canopen_tpdo_cob(int pdo, int node)
{
    return 0x080u + 0x100u * (uint32_t)pdo + (uint32_t)node;
}

/* Validates the joint table (ranges, overlapping INT32 fields in one PDO) and builds the look-up
 * table. Returns 0, or -1 with err naming the joint and the problem. */
int canopen_map_index(canopen_map *map, char *err, size_t err_len);

typedef enum canopen_frame_kind {
    CANOPEN_FRAME_IGNORED = 0, /* not for us: unmapped id, extended id, RTR */
    CANOPEN_FRAME_TPDO,        /* joint values decoded */
    CANOPEN_FRAME_SYNC,
    CANOPEN_FRAME_SHORT, /* a mapped TPDO whose DLC does not cover a mapped INT32 */
    CANOPEN_FRAME_ERROR  /* CAN_ERR_FLAG set: a controller/bus error report */
} canopen_frame_kind;

/* Bits of canopen_decoded.bus for error frames. */
enum {
    CANOPEN_BUS_OFF = 1,       /* CAN_ERR_BUSOFF */
    CANOPEN_BUS_CRTL = 2,      /* CAN_ERR_CRTL, detail in crtl */
    CANOPEN_BUS_RESTARTED = 4, /* CAN_ERR_RESTARTED */
    CANOPEN_BUS_OTHER = 8      /* any other error class */
};

typedef struct canopen_decoded {
    canopen_frame_kind kind;
    uint32_t joints;                 /* TPDO: bit j set = value[j] decoded */
    double value[SAMPLE_MAX_JOINTS]; /* TPDO: rad */
    int bus;                         /* ERROR: CANOPEN_BUS_* bits */
    uint8_t crtl;                    /* ERROR: data[1] of a CAN_ERR_CRTL frame */
    char text[96];                   /* ERROR/SHORT/IGNORED: what it was, for last_error */
} canopen_decoded;

/* Decodes one frame against the map. Never fails: every frame gets a kind. */
void canopen_decode_frame(const canopen_map *map, const struct can_frame *f, canopen_decoded *out);

/* The inverse, for simulators and tests: writes joint j's value into a TPDO payload (counts
 * rounded to nearest). Returns 0, or -1 when the value does not fit INT32 counts. */
int canopen_encode_joint(const canopen_joint_map *jm, double q, uint8_t data[CAN_MAX_DLEN]);

/* Names of error classes and controller problems, e.g. "bus-off", "controller-problem{rx-overflow}"
 * — the words can-utils uses, so a log and our status read alike. */
void canopen_error_text(const struct can_frame *f, char *buf, size_t len);

#endif
