/* CANopen TPDO and error-frame decoding with real struct can_frame bytes. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <math.h>
#include <string.h>

#include <linux/can/error.h>

#include "canopen_decode.h"
#include "testutil.h"

static struct can_frame frame(uint32_t id, uint8_t len, const uint8_t *data)
{
    struct can_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = id;
    f.len = len;
    if (data != NULL)
        memcpy(f.data, data, len);
    return f;
}

static void map_default(canopen_map *m, int n, double scale)
{
    memset(m, 0, sizeof *m);
    m->num_joints = n;
    for (int j = 0; j < n && j < SAMPLE_MAX_JOINTS; j++) {
        m->joint[j] = (canopen_joint_map){
            .node = j + 1, .pdo = 1, .byte = 0, .scale = scale, .sign = 1, .offset_rad = 0};
    }
}

static void index_ok(canopen_map *m)
{
    char err[200] = "";
    int rc = canopen_map_index(m, err, sizeof err);
    if (rc != 0)
        print_error("map: %s\n", err);
    assert_int_equal(rc, 0);
}

/* The 16 bytes SocketCAN hands over: u32 can_id (host order), u8 len, 3 pad, 8 data. */
static void test_wire_layout(void **state)
{
    (void)state;
    assert_int_equal(sizeof(struct can_frame), 16);
    assert_int_equal(offsetof(struct can_frame, len), 4);
    assert_int_equal(offsetof(struct can_frame, data), 8);
    /* node 1 TPDO1: 0x181, 4 bytes 0x00012345 little-endian = 74565 counts */
    const uint8_t raw[16] = {0x81, 0x01, 0x00, 0x00, 4, 0, 0, 0, 0x45, 0x23, 0x01, 0x00};
    struct can_frame f;
    memcpy(&f, raw, sizeof f);
    canopen_map m;
    map_default(&m, 1, 1.0);
    index_ok(&m);
    canopen_decoded d;
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_TPDO);
    assert_int_equal(d.joints, 1);
    assert_true(d.value[0] == 74565.0);
}

static void test_sign_scale_offset(void **state)
{
    (void)state;
    canopen_map m;
    map_default(&m, 2, 1e-3);
    m.joint[1].sign = -1;
    m.joint[1].offset_rad = 0.5;
    index_ok(&m);
    const uint8_t neg[4] = {0x18, 0xFC, 0xFF, 0xFF}; /* -1000 */
    struct can_frame f1 = frame(0x181, 4, neg);
    struct can_frame f2 = frame(0x182, 4, neg);
    canopen_decoded d;
    canopen_decode_frame(&m, &f1, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_TPDO);
    assert_int_equal(d.joints, 1u << 0);
    assert_near(d.value[0], -1.0, 1e-12);
    canopen_decode_frame(&m, &f2, &d);
    assert_int_equal(d.joints, 1u << 1);
    assert_near(d.value[1], -1.0 * -1000 * 1e-3 + 0.5, 1e-12); /* 1.5 */
    /* INT32 extremes */
    const uint8_t mn[4] = {0x00, 0x00, 0x00, 0x80}, mx[4] = {0xFF, 0xFF, 0xFF, 0x7F};
    f1 = frame(0x181, 4, mn);
    canopen_decode_frame(&m, &f1, &d);
    assert_near(d.value[0], -2147483648.0 * 1e-3, 1e-6);
    f1 = frame(0x181, 4, mx);
    canopen_decode_frame(&m, &f1, &d);
    assert_near(d.value[0], 2147483647.0 * 1e-3, 1e-6);
}

static void test_pdos_and_byte_offsets(void **state)
{
    (void)state;
    canopen_map m;
    map_default(&m, 3, 1.0);
    m.joint[0] = (canopen_joint_map){.node = 5, .pdo = 2, .byte = 4, .scale = 1, .sign = 1};
    m.joint[1] = (canopen_joint_map){.node = 5, .pdo = 2, .byte = 0, .scale = 1, .sign = 1};
    m.joint[2] = (canopen_joint_map){.node = 0x7F, .pdo = 4, .byte = 2, .scale = 2, .sign = 1};
    index_ok(&m);
    assert_int_equal(canopen_tpdo_cob(1, 1), 0x181);
    assert_int_equal(canopen_tpdo_cob(2, 5), 0x285);
    assert_int_equal(canopen_tpdo_cob(3, 0x10), 0x390);
    assert_int_equal(canopen_tpdo_cob(4, 0x7F), 0x4FF);
    /* One TPDO carrying two joints (a dual-axis drive): bytes 0..3 joint2, 4..7 joint1. */
    const uint8_t two[8] = {0x02, 0, 0, 0, 0x01, 0, 0, 0};
    struct can_frame f = frame(0x285, 8, two);
    canopen_decoded d;
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_TPDO);
    assert_int_equal(d.joints, 0x3);
    assert_true(d.value[0] == 1.0);
    assert_true(d.value[1] == 2.0);
    /* statusword in bytes 0..1, position at byte 2 of TPDO4 */
    const uint8_t sw[6] = {0x37, 0x06, 0x10, 0x00, 0x00, 0x00};
    f = frame(0x4FF, 6, sw);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.joints, 1u << 2);
    assert_true(d.value[2] == 32.0);
    /* the same node's TPDO1 is not mapped */
    f = frame(0x185, 8, two);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_IGNORED);
}

static void test_ignored_frames(void **state)
{
    (void)state;
    canopen_map m;
    map_default(&m, 1, 1.0);
    index_ok(&m);
    const uint8_t v[8] = {1, 0, 0, 0};
    canopen_decoded d;
    struct can_frame f = frame(0x181 | CAN_EFF_FLAG, 8, v); /* 29-bit id 0x00000181 */
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_IGNORED);
    f = frame(0x181 | CAN_RTR_FLAG, 4, NULL);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_IGNORED);
    f = frame(0x701, 1, v); /* heartbeat */
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_IGNORED);
    f = frame(0x080, 0, NULL);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_SYNC);
    f = frame(0x080 | CAN_EFF_FLAG, 0, NULL);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_IGNORED);
}

static void test_short_dlc(void **state)
{
    (void)state;
    canopen_map m;
    map_default(&m, 2, 1.0);
    m.joint[1] = (canopen_joint_map){.node = 1, .pdo = 1, .byte = 4, .scale = 1, .sign = 1};
    index_ok(&m);
    const uint8_t v[8] = {1, 0, 0, 0, 2, 0, 0, 0};
    canopen_decoded d;
    struct can_frame f = frame(0x181, 7, v);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_SHORT);
    assert_int_equal(d.joints, 0); /* the whole frame is dropped, not half of it */
    assert_non_null(strstr(d.text, "DLC 7"));
    assert_non_null(strstr(d.text, "joint2"));
    f = frame(0x181, 0, v);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_SHORT);
    /* a len above 8 (corrupt) is clamped, not read past data[] */
    f = frame(0x181, 8, v);
    f.len = 200;
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_TPDO);
    assert_int_equal(d.joints, 3);
}

static void test_map_errors(void **state)
{
    (void)state;
    canopen_map m;
    char err[200];
    map_default(&m, 2, 1.0);
    m.joint[1].node = 1;
    m.joint[1].byte = 2; /* overlaps bytes 0..3 of joint1 */
    assert_int_equal(canopen_map_index(&m, err, sizeof err), -1);
    assert_non_null(strstr(err, "joint2"));
    assert_non_null(strstr(err, "overlap joint1"));
    map_default(&m, 2, 1.0);
    m.joint[0].node = 128;
    assert_int_equal(canopen_map_index(&m, err, sizeof err), -1);
    assert_non_null(strstr(err, "joint1: node=128"));
    map_default(&m, 2, 1.0);
    m.joint[1].byte = 5;
    assert_int_equal(canopen_map_index(&m, err, sizeof err), -1);
    assert_non_null(strstr(err, "byte=5"));
    map_default(&m, 2, 1.0);
    m.joint[1].scale = NAN;
    assert_int_equal(canopen_map_index(&m, err, sizeof err), -1);
    assert_non_null(strstr(err, "scale"));
    map_default(&m, 2, 1.0);
    m.joint[0].pdo = 5;
    assert_int_equal(canopen_map_index(&m, err, sizeof err), -1);
    map_default(&m, 17, 1.0);
    assert_int_equal(canopen_map_index(&m, err, sizeof err), -1);
    assert_non_null(strstr(err, "joints = 17"));
}

static void test_error_frames(void **state)
{
    (void)state;
    canopen_map m;
    map_default(&m, 1, 1.0);
    index_ok(&m);
    canopen_decoded d;
    uint8_t e[8] = {0};
    struct can_frame f = frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, CAN_ERR_DLC, e);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_ERROR);
    assert_int_equal(d.bus, CANOPEN_BUS_OFF);
    assert_string_equal(d.text, "bus-off");

    e[1] = CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_PASSIVE;
    f = frame(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC, e);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.bus, CANOPEN_BUS_CRTL);
    assert_int_equal(d.crtl, CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_PASSIVE);
    assert_string_equal(d.text, "controller-problem{rx-overflow,tx-error-passive}");

    f = frame(CAN_ERR_FLAG | CAN_ERR_RESTARTED, CAN_ERR_DLC, NULL);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.bus, CANOPEN_BUS_RESTARTED);
    assert_string_equal(d.text, "restarted-after-bus-off");

    f = frame(CAN_ERR_FLAG | CAN_ERR_ACK | CAN_ERR_BUSOFF, CAN_ERR_DLC, NULL);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.bus, CANOPEN_BUS_OFF | CANOPEN_BUS_OTHER);
    assert_string_equal(d.text, "no-acknowledgement-on-tx,bus-off");

    /* error frame whose id bits look like a TPDO: still an error, never a position */
    f = frame(CAN_ERR_FLAG | 0x181, CAN_ERR_DLC, NULL);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.kind, CANOPEN_FRAME_ERROR);
    assert_int_equal(d.joints, 0);

    /* CRTL with a short DLC: detail unknown, no read past len */
    f = frame(CAN_ERR_FLAG | CAN_ERR_CRTL, 1, e);
    canopen_decode_frame(&m, &f, &d);
    assert_int_equal(d.crtl, 0);
    assert_string_equal(d.text, "controller-problem{unspecified}");
}

static void test_encode_round_trip(void **state)
{
    (void)state;
    canopen_joint_map jm = {
        .node = 3, .pdo = 3, .byte = 2, .scale = 2 * M_PI / 1048576, .sign = -1, .offset_rad = 0.1};
    canopen_map m;
    memset(&m, 0, sizeof m);
    m.num_joints = 1;
    m.joint[0] = jm;
    index_ok(&m);
    for (double q = -3.0; q <= 3.0; q += 0.37) {
        struct can_frame f = frame(canopen_tpdo_cob(3, 3), 8, NULL);
        assert_int_equal(canopen_encode_joint(&jm, q, f.data), 0);
        canopen_decoded d;
        canopen_decode_frame(&m, &f, &d);
        assert_int_equal(d.kind, CANOPEN_FRAME_TPDO);
        assert_true(fabs(d.value[0] - q) <= jm.scale / 2 + 1e-12);
    }
    uint8_t data[8];
    jm.scale = 1e-9;
    assert_int_equal(canopen_encode_joint(&jm, 100.0, data), -1); /* does not fit INT32 */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_wire_layout),
        cmocka_unit_test(test_sign_scale_offset),
        cmocka_unit_test(test_pdos_and_byte_offsets),
        cmocka_unit_test(test_ignored_frames),
        cmocka_unit_test(test_short_dlc),
        cmocka_unit_test(test_map_errors),
        cmocka_unit_test(test_error_frames),
        cmocka_unit_test(test_encode_round_trip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
