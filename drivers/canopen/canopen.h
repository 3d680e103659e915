/* axyb drivers — CANopen joint encoders over SocketCAN (`source = canopen`).
 *
 * Reads the CiA 402 position actual value (0x6064, INT32 counts, little-endian; CiA 406 encoders'
 * 0x6004 maps the same way) from the TPDOs of one node per joint and turns the TPDOs of one SYNC
 * cycle (or one time window) into one joint_sample. See canopen_decode.h and
 * canopen_assembler.h for the rules.
 *
 * Options (`key = value`; an unknown key is an error naming its line):
 *
 *   Input, exactly one of:
 *   interface = can0        a SocketCAN interface. Missing interface: link down, retried every
 *                           second. A kernel without SocketCAN (AF_CAN) is an error at open.
 *   candump = FILE          replay a candump -L log (can-utils format). Sample times are the
 *                           log's. Malformed lines are counted (garbage) and skipped.
 *   fd = N                  an open datagram socket carrying one struct can_frame per datagram
 *                           (SocketCAN, or AF_UNIX SOCK_SEQPACKET/SOCK_DGRAM). The driver does
 *                           not close it.
 *   candump_pace = realtime | fast
 *                           replay at the log's own pace (default) or as fast as possible.
 *
 *   Joints:
 *   joints = 6              number of joints, 1..16.
 *   counts_per_rev = 1048576
 *                           default scale for every joint: scale = 2*pi / counts_per_rev rad
 *                           per count (2^20, the default of axyb-sim-can).
 *   jointK = node=K pdo=1 byte=0 scale=S | counts_per_rev=C sign=+1 offset_rad=0
 *                           joint K (1-based). Every field is optional; defaults: node=K, pdo=1
 *                           (COB-ID 0x180+node; 2..4 give 0x280/0x380/0x480+node), byte=0 (the
 *                           INT32's offset in the PDO, 0..4), the global scale, sign=+1,
 *                           offset_rad=0. q = sign * counts * scale + offset_rad.
 *
 *   Cycles:
 *   sync = on | off         on (default): cycles are delimited by SYNC (COB-ID 0x080); off: by
 *                           window_us after a cycle's first frame.
 *   sync_hz = 0             > 0: the driver is the SYNC producer at this rate (interface or fd
 *                           input, sync = on). SYNC frames from another producer are then ignored
 *                           and counted in last_error.
 *   window_us = 2000        cycle window when sync = off, 1..1000000.
 *   timeout_ms = 500        link goes down after this long without a valid TPDO.
 *   robot_id = robot        copied into every sample (at most 31 characters).
 *
 * The key `source` is accepted and ignored (the daemon's config section holds it).
 *
 * Stats (driver_stats): samples; truncated = TPDOs whose DLC misses a mapped joint plus cycles
 * dropped incomplete; garbage = frames/datagrams/log lines that are not CAN frames; device_errors
 * = CAN error frames; reconnects = interface (re)opens after the first. canopen_get_stats() has
 * the breakdown. Link: connecting until the first TPDO, up while TPDOs arrive, down on bus-off,
 * timeout, end of input or a missing interface. */
#ifndef AXYB_DRIVERS_CANOPEN_H
#define AXYB_DRIVERS_CANOPEN_H

#include <stdint.h>

#include "driver.h"

extern const driver_type canopen_driver_type;

typedef struct canopen_stats {
    uint64_t frames;        /* frames received (any kind) */
    uint64_t tpdos;         /* TPDO frames decoded */
    uint64_t syncs;         /* SYNC frames received */
    uint64_t syncs_sent;    /* SYNC frames produced (sync_hz) */
    uint64_t ignored;       /* frames not for us: unmapped, extended id, RTR */
    uint64_t short_frames;  /* TPDOs with too small a DLC */
    uint64_t bad_datagrams; /* fd/socket datagrams that are not one can_frame */
    uint64_t bad_lines;     /* malformed candump lines */
    uint64_t error_frames;
    uint64_t bus_off;
    uint64_t restarted;
    uint64_t crtl;          /* controller-problem error frames */
    uint64_t complete;      /* cycles emitted */
    uint64_t incomplete;    /* cycles dropped for a missing joint */
    uint64_t duplicates;    /* a joint twice in one cycle */
    uint64_t orphans;       /* TPDOs before the first SYNC */
    uint64_t foreign_syncs; /* SYNC frames from another producer while sync_hz > 0 */
    int eof;                /* candump or fd input ended */
} canopen_stats;

/* The canopen driver's counters; `d` must have been opened by canopen_driver_type. */
void canopen_get_stats(driver *d, canopen_stats *out);

#endif
