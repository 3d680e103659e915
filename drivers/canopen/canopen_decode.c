/* axyb CANopen driver — TPDO and error-frame decoding (see canopen_decode.h). */
#include "canopen_decode.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include <linux/can/error.h>

int canopen_map_index(canopen_map *map, char *err, size_t err_len)
{
    if (map->num_joints < 1 || map->num_joints > SAMPLE_MAX_JOINTS) {
        snprintf(err, err_len, "joints = %d: must be 1..%d", map->num_joints, SAMPLE_MAX_JOINTS);
        return -1;
    }
    memset(map->cob_joints, 0, sizeof map->cob_joints);
    for (int j = 0; j < map->num_joints; j++) {
        const canopen_joint_map *jm = &map->joint[j];
        if (jm->node < 1 || jm->node > CANOPEN_NODE_MAX) {
            snprintf(err, err_len, "joint%d: node=%d out of range 1..%d", j + 1, jm->node,
                     CANOPEN_NODE_MAX);
            return -1;
        }
        if (jm->pdo < 1 || jm->pdo > CANOPEN_PDO_MAX) {
            snprintf(err, err_len, "joint%d: pdo=%d out of range 1..%d", j + 1, jm->pdo,
                     CANOPEN_PDO_MAX);
            return -1;
        }
        if (jm->byte < 0 || jm->byte > CAN_MAX_DLEN - 4) {
            snprintf(err, err_len, "joint%d: byte=%d out of range 0..%d (an INT32 needs 4 bytes)",
                     j + 1, jm->byte, CAN_MAX_DLEN - 4);
            return -1;
        }
        if (!(jm->scale > 0.0) || !isfinite(jm->scale)) {
            snprintf(err, err_len, "joint%d: scale=%g must be a finite number > 0", j + 1,
                     jm->scale);
            return -1;
        }
        if (jm->sign != 1 && jm->sign != -1) {
            snprintf(err, err_len, "joint%d: sign=%d must be +1 or -1", j + 1, jm->sign);
            return -1;
        }
        if (!isfinite(jm->offset_rad)) {
            snprintf(err, err_len, "joint%d: offset_rad is not finite", j + 1);
            return -1;
        }
        uint32_t cob = canopen_tpdo_cob(jm->pdo, jm->node);
        /* Two joints may share a PDO (a dual-axis drive) but not the same bytes. */
        for (int k = 0; k < j; k++) {
            const canopen_joint_map *o = &map->joint[k];
            if (canopen_tpdo_cob(o->pdo, o->node) == cob && jm->byte < o->byte + 4 &&
                o->byte < jm->byte + 4) {
                snprintf(err, err_len,
                         "joint%d: bytes %d..%d of TPDO%d of node %d overlap joint%d (bytes "
                         "%d..%d)",
                         j + 1, jm->byte, jm->byte + 3, jm->pdo, jm->node, k + 1, o->byte,
                         o->byte + 3);
                return -1;
            }
        }
        map->cob_joints[cob] |= 1u << j;
    }
    return 0;
}

static int32_t get_i32_le(const uint8_t *p)
{
    uint32_t u = (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
    int32_t v;
    memcpy(&v, &u,
           sizeof v); /* two's complement reinterpretation, no implementation-defined cast */
    return v;
}

static void decode_error(const struct can_frame *f, canopen_decoded *out)
{
    uint32_t cls = f->can_id & CAN_ERR_MASK;
    out->kind = CANOPEN_FRAME_ERROR;
    out->bus = 0;
    if (cls & CAN_ERR_BUSOFF)
        out->bus |= CANOPEN_BUS_OFF;
    if (cls & CAN_ERR_CRTL) {
        out->bus |= CANOPEN_BUS_CRTL;
        out->crtl = f->len >= 2 ? f->data[1] : 0;
    }
    if (cls & CAN_ERR_RESTARTED)
        out->bus |= CANOPEN_BUS_RESTARTED;
    if (cls & ~(uint32_t)(CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_RESTARTED))
        out->bus |= CANOPEN_BUS_OTHER;
    canopen_error_text(f, out->text, sizeof out->text);
}

void canopen_decode_frame(const canopen_map *map, const struct can_frame *f, canopen_decoded *out)
{
    out->kind = CANOPEN_FRAME_IGNORED;
    out->joints = 0;
    out->bus = 0;
    out->crtl = 0;
    out->text[0] = '\0';

    if (f->can_id & CAN_ERR_FLAG) {
        decode_error(f, out);
        return;
    }
    /* CANopen (CiA 301) uses 11-bit identifiers; a 29-bit id with the same low bits is another
     * protocol sharing the bus, and an RTR carries no data. */
    if (f->can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG))
        return;
    uint32_t id = f->can_id & CAN_SFF_MASK;
    if (id == CANOPEN_SYNC_COB) {
        out->kind = CANOPEN_FRAME_SYNC;
        return;
    }
    uint32_t joints = map->cob_joints[id];
    if (joints == 0)
        return;
    unsigned len = f->len > CAN_MAX_DLEN ? CAN_MAX_DLEN : f->len;
    for (uint32_t m = joints; m != 0; m &= m - 1) {
        int j = __builtin_ctz(m);
        const canopen_joint_map *jm = &map->joint[j];
        if ((unsigned)jm->byte + 4 > len) {
            /* Drop the whole frame: a truncated PDO says the mapping or the device is wrong. */
            out->kind = CANOPEN_FRAME_SHORT;
            out->joints = 0;
            snprintf(out->text, sizeof out->text,
                     "TPDO%d of node %d (id 0x%03X) has DLC %u, joint%d needs bytes %d..%d",
                     jm->pdo, jm->node, (unsigned)id, len, j + 1, jm->byte, jm->byte + 3);
            return;
        }
        int32_t counts = get_i32_le(&f->data[jm->byte]);
        out->value[j] = jm->sign * (double)counts * jm->scale + jm->offset_rad;
        out->joints |= 1u << j;
    }
    out->kind = CANOPEN_FRAME_TPDO;
}

int canopen_encode_joint(const canopen_joint_map *jm, double q, uint8_t data[CAN_MAX_DLEN])
{
    double c = round((q - jm->offset_rad) / (jm->sign * jm->scale));
    if (!(c >= (double)INT32_MIN && c <= (double)INT32_MAX))
        return -1;
    int32_t v = (int32_t)c;
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    uint8_t *p = &data[jm->byte];
    p[0] = (uint8_t)u;
    p[1] = (uint8_t)(u >> 8);
    p[2] = (uint8_t)(u >> 16);
    p[3] = (uint8_t)(u >> 24);
    return 0;
}

static size_t append(char *buf, size_t len, size_t n, const char *s)
{
    if (n < len) {
        int w = snprintf(buf + n, len - n, "%s", s);
        if (w > 0)
            n += (size_t)w;
    }
    return n;
}

void canopen_error_text(const struct can_frame *f, char *buf, size_t len)
{
    static const char *const classes[] = {
        "tx-timeout",
        "lost-arbitration",
        "controller-problem",
        "protocol-violation",
        "transceiver-status",
        "no-acknowledgement-on-tx",
        "bus-off",
        "bus-error",
        "restarted-after-bus-off",
    };
    static const char *const crtl[] = {
        "rx-overflow",      "tx-overflow",      "rx-error-warning",     "tx-error-warning",
        "rx-error-passive", "tx-error-passive", "back-to-error-active",
    };
    if (len == 0)
        return;
    buf[0] = '\0';
    uint32_t cls = f->can_id & CAN_ERR_MASK;
    size_t n = 0;
    int first = 1;
    for (unsigned i = 0; i < sizeof classes / sizeof classes[0]; i++) {
        if (!(cls & (1u << i)))
            continue;
        n = append(buf, len, n, first ? "" : ",");
        n = append(buf, len, n, classes[i]);
        first = 0;
        if ((1u << i) == CAN_ERR_CRTL) {
            uint8_t d = f->len >= 2 ? f->data[1] : 0;
            n = append(buf, len, n, "{");
            int f2 = 1;
            for (unsigned b = 0; b < sizeof crtl / sizeof crtl[0]; b++) {
                if (d & (1u << b)) {
                    n = append(buf, len, n, f2 ? "" : ",");
                    n = append(buf, len, n, crtl[b]);
                    f2 = 0;
                }
            }
            n = append(buf, len, n, f2 ? "unspecified}" : "}");
        }
    }
    uint32_t known = (1u << (sizeof classes / sizeof classes[0])) - 1;
    if (cls & ~known) {
        char tmp[32];
        snprintf(tmp, sizeof tmp, "%sclass 0x%X", first ? "" : ",", (unsigned)(cls & ~known));
        n = append(buf, len, n, tmp);
        first = 0;
    }
    if (first)
        append(buf, len, n, "error frame without class");
}
