/* libFuzzer: decoder + assembler on arbitrary struct can_frame bytes. Input: one byte of mode
 * (bit 0: SYNC mode; bits 1..7: window in 100 us), then records of 2 bytes time step (us,
 * little-endian) + 16 bytes of struct can_frame, exactly as SocketCAN would deliver them. The
 * map has six joints across TPDO1..4, two of them sharing one PDO. Samples must be complete and
 * finite; the counters must add up. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "canopen_assembler.h"
#include "canopen_decode.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static canopen_map *map_get(void)
{
    static canopen_map m;
    static int ready;
    if (!ready) {
        m.num_joints = 6;
        const canopen_joint_map j[6] = {{1, 1, 0, 1e-5, 1, 0},  {2, 1, 0, 1e-5, -1, 0.5},
                                        {3, 2, 4, 1e-6, 1, 0},  {3, 2, 0, 1e-6, 1, 0},
                                        {4, 3, 2, 1e-3, 1, -1}, {0x7F, 4, 1, 1e-4, -1, 0}};
        memcpy(m.joint, j, sizeof j);
        char err[160];
        if (canopen_map_index(&m, err, sizeof err) != 0)
            abort();
        ready = 1;
    }
    return &m;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    const canopen_map *m = map_get();
    canopen_asm a;
    int sync = data[0] & 1;
    canopen_asm_init(&a, m->num_joints, sync, 100 * (int64_t)(data[0] >> 1) + 1);
    int64_t t = 0;
    uint64_t tpdo = 0, emitted = 0;
    for (size_t off = 1; off + 18 <= size; off += 18) {
        t += data[off] | data[off + 1] << 8;
        struct can_frame f;
        memcpy(&f, data + off + 2, sizeof f);
        canopen_decoded d;
        canopen_decode_frame(m, &f, &d);
        canopen_asm_expire(&a, t);
        if (d.kind == CANOPEN_FRAME_SYNC) {
            canopen_asm_sync(&a, t);
        } else if (d.kind == CANOPEN_FRAME_TPDO) {
            tpdo++;
            if (d.joints == 0)
                abort();
            double pos[SAMPLE_MAX_JOINTS];
            int64_t ut;
            if (canopen_asm_values(&a, t, d.joints, d.value, pos, &ut)) {
                emitted++;
                if (ut > t)
                    abort();
                for (int j = 0; j < m->num_joints; j++)
                    if (!isfinite(pos[j]))
                        abort();
            }
        } else if (d.joints != 0) {
            abort();
        }
        if (d.kind == CANOPEN_FRAME_ERROR && !(f.can_id & CAN_ERR_FLAG))
            abort();
    }
    if (a.stats.complete != emitted || emitted > tpdo)
        abort();
    return 0;
}
