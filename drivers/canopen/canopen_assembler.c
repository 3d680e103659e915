/* axyb CANopen driver — joint assembler (see canopen_assembler.h). */
#include "canopen_assembler.h"

#include <string.h>

void canopen_asm_init(canopen_asm *a, int num_joints, int sync_mode, int64_t window_us)
{
    memset(a, 0, sizeof *a);
    a->num_joints = num_joints;
    a->sync_mode = sync_mode;
    a->window_us = window_us;
    a->all = num_joints >= 32 ? 0xFFFFFFFFu : (1u << num_joints) - 1;
}

static void drop_open(canopen_asm *a)
{
    if (a->open && a->have != a->all) {
        a->stats.incomplete++;
        a->stats.last_missing = a->all & ~a->have;
    }
    a->open = 0;
    a->have = 0;
}

static void start(canopen_asm *a, int64_t t_us)
{
    a->open = 1;
    a->have = 0;
    a->start_us = t_us;
}

void canopen_asm_sync(canopen_asm *a, int64_t t_us)
{
    if (!a->sync_mode)
        return;
    /* A cycle that was completed has been emitted and is closed; only unfinished ones count. */
    drop_open(a);
    a->seen_sync = 1;
    start(a, t_us);
}

int canopen_asm_values(canopen_asm *a, int64_t t_us, uint32_t mask, const double *values,
                       double *positions, int64_t *utime)
{
    mask &= a->all;
    if (mask == 0)
        return 0;
    if (a->sync_mode) {
        if (!a->open) {
            /* Either before the first SYNC, or after this cycle was already emitted. */
            if (!a->seen_sync)
                a->stats.orphans++;
            else
                a->stats.duplicates++;
            return 0;
        }
        if (a->have & mask) {
            a->stats.duplicates++;
            mask &= ~a->have;
        }
    } else {
        if (a->open && t_us - a->start_us > a->window_us)
            drop_open(a);
        if (a->open && (a->have & mask))
            drop_open(a); /* the next cycle began before this one was complete */
        if (!a->open)
            start(a, t_us);
    }
    for (uint32_t m = mask; m != 0; m &= m - 1) {
        int j = __builtin_ctz(m);
        a->value[j] = values[j];
    }
    a->have |= mask;
    if (a->have != a->all)
        return 0;
    memcpy(positions, a->value, sizeof a->value[0] * (size_t)a->num_joints);
    *utime = a->start_us;
    a->stats.complete++;
    a->open = 0;
    a->have = 0;
    return 1;
}

int64_t canopen_asm_deadline(const canopen_asm *a)
{
    if (a->sync_mode || !a->open)
        return -1;
    return a->start_us + a->window_us;
}

void canopen_asm_expire(canopen_asm *a, int64_t now_us)
{
    if (!a->sync_mode && a->open && now_us > a->start_us + a->window_us)
        drop_open(a);
}

void canopen_asm_flush(canopen_asm *a)
{
    if (a->open && a->have != 0)
        drop_open(a);
    a->open = 0;
    a->have = 0;
}
