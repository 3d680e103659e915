/* Joint assembler: SYNC cycles, incomplete cycles dropped and counted, window mode. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <string.h>

#include "canopen_assembler.h"

static double vals[SAMPLE_MAX_JOINTS];

static int feed(canopen_asm *a, int64_t t, int joint, double v, double *pos, int64_t *ut)
{
    vals[joint] = v;
    return canopen_asm_values(a, t, 1u << joint, vals, pos, ut);
}

static void test_sync_cycles(void **state)
{
    (void)state;
    canopen_asm a;
    canopen_asm_init(&a, 3, 1, 0);
    double pos[SAMPLE_MAX_JOINTS];
    int64_t ut = 0;
    /* before the first SYNC: orphan */
    assert_int_equal(feed(&a, 5, 0, 9.0, pos, &ut), 0);
    assert_int_equal(a.stats.orphans, 1);
    for (int c = 0; c < 4; c++) {
        int64_t t0 = 1000 + c * 4000;
        canopen_asm_sync(&a, t0);
        assert_int_equal(feed(&a, t0 + 100, 2, c + 0.3, pos, &ut), 0);
        assert_int_equal(feed(&a, t0 + 200, 0, c + 0.1, pos, &ut), 0);
        assert_int_equal(feed(&a, t0 + 300, 1, c + 0.2, pos, &ut), 1);
        assert_true(ut == t0); /* the SYNC's time: when the drives latched */
        assert_true(pos[0] == c + 0.1 && pos[1] == c + 0.2 && pos[2] == c + 0.3);
    }
    assert_int_equal(a.stats.complete, 4);
    assert_int_equal(a.stats.incomplete, 0);
    /* a late frame after the cycle was emitted is a duplicate, not a new sample */
    assert_int_equal(feed(&a, 20000, 1, 7.0, pos, &ut), 0);
    assert_int_equal(a.stats.duplicates, 1);
}

static void test_sync_missing_node(void **state)
{
    (void)state;
    canopen_asm a;
    canopen_asm_init(&a, 3, 1, 0);
    double pos[SAMPLE_MAX_JOINTS];
    int64_t ut = 0;
    canopen_asm_sync(&a, 1000);
    feed(&a, 1100, 0, 1, pos, &ut);
    feed(&a, 1200, 2, 3, pos, &ut); /* joint 2 (index 1) never answers */
    canopen_asm_sync(&a, 5000);     /* closes the incomplete cycle */
    assert_int_equal(a.stats.incomplete, 1);
    assert_int_equal(a.stats.last_missing, 1u << 1);
    assert_int_equal(a.stats.complete, 0);
    /* the next cycle does not inherit the old values */
    assert_int_equal(feed(&a, 5100, 0, 10, pos, &ut), 0);
    assert_int_equal(feed(&a, 5200, 2, 30, pos, &ut), 0);
    assert_int_equal(feed(&a, 5300, 1, 20, pos, &ut), 1);
    assert_true(pos[0] == 10 && pos[1] == 20 && pos[2] == 30);
    assert_true(ut == 5000);
    /* an empty cycle (no node answered) is incomplete too */
    canopen_asm_sync(&a, 9000);
    canopen_asm_sync(&a, 13000);
    assert_int_equal(a.stats.incomplete, 2);
    /* duplicate inside a cycle keeps the first value */
    feed(&a, 13100, 0, 1, pos, &ut);
    feed(&a, 13150, 0, 99, pos, &ut);
    feed(&a, 13200, 1, 2, pos, &ut);
    assert_int_equal(feed(&a, 13300, 2, 3, pos, &ut), 1);
    assert_true(pos[0] == 1);
    assert_int_equal(a.stats.duplicates, 1);
    /* end of input mid-cycle */
    canopen_asm_sync(&a, 17000);
    feed(&a, 17100, 0, 1, pos, &ut);
    canopen_asm_flush(&a);
    assert_int_equal(a.stats.incomplete, 3);
}

static void test_window_mode(void **state)
{
    (void)state;
    canopen_asm a;
    canopen_asm_init(&a, 2, 0, 2000);
    double pos[SAMPLE_MAX_JOINTS];
    int64_t ut = 0;
    canopen_asm_sync(&a, 1); /* ignored without SYNC mode */
    assert_int_equal(canopen_asm_deadline(&a), -1);
    assert_int_equal(feed(&a, 10000, 1, 2.0, pos, &ut), 0);
    assert_true(canopen_asm_deadline(&a) == 12000);
    assert_int_equal(feed(&a, 11500, 0, 1.0, pos, &ut), 1);
    assert_true(ut == 10000); /* first frame of the cycle */
    assert_true(pos[0] == 1.0 && pos[1] == 2.0);
    assert_int_equal(canopen_asm_deadline(&a), -1);

    /* window passes with one joint: dropped by expire() */
    feed(&a, 20000, 0, 1.0, pos, &ut);
    canopen_asm_expire(&a, 21999);
    assert_int_equal(a.stats.incomplete, 0);
    canopen_asm_expire(&a, 22001);
    assert_int_equal(a.stats.incomplete, 1);
    assert_int_equal(a.stats.last_missing, 1u << 1);

    /* window passes, noticed by the next frame, which opens a new cycle */
    feed(&a, 30000, 0, 1.0, pos, &ut);
    assert_int_equal(feed(&a, 32500, 1, 2.0, pos, &ut), 0);
    assert_int_equal(a.stats.incomplete, 2);
    assert_int_equal(feed(&a, 33000, 0, 5.0, pos, &ut), 1);
    assert_true(ut == 32500 && pos[0] == 5.0 && pos[1] == 2.0);

    /* the same joint again inside the window: the next cycle started; old one dropped */
    feed(&a, 40000, 0, 1.0, pos, &ut);
    assert_int_equal(feed(&a, 40500, 0, 6.0, pos, &ut), 0);
    assert_int_equal(a.stats.incomplete, 3);
    assert_int_equal(feed(&a, 40900, 1, 7.0, pos, &ut), 1);
    assert_true(ut == 40500 && pos[0] == 6.0 && pos[1] == 7.0);
    assert_int_equal(a.stats.complete, 3);
}

static void test_multi_joint_frame(void **state)
{
    (void)state;
    canopen_asm a;
    canopen_asm_init(&a, 16, 1, 0);
    double pos[SAMPLE_MAX_JOINTS];
    int64_t ut;
    for (int j = 0; j < 16; j++)
        vals[j] = j;
    canopen_asm_sync(&a, 7);
    assert_int_equal(canopen_asm_values(&a, 8, 0x00FF, vals, pos, &ut), 0);
    assert_int_equal(canopen_asm_values(&a, 9, 0xFF00 | 0x10000, vals, pos, &ut), 1);
    for (int j = 0; j < 16; j++)
        assert_true(pos[j] == j);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sync_cycles),
        cmocka_unit_test(test_sync_missing_node),
        cmocka_unit_test(test_window_mode),
        cmocka_unit_test(test_multi_joint_frame),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
