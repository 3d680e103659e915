/* System tests of issue 10's trust items, the real axybd and the real axyb-sim-cell as separate
 * processes over real LCM (udpm on loopback, ttl=0, a port of each scenario's own):
 *
 *   hijack_tracker  alongside the simulated cell, a second publisher sends valid poses stamped
 *                   now + 0.99 s (within max_future) at 20 Hz on AXYB_TRACKER during the first
 *                   three stations: no honest sample may be dropped, no pair in pairs.json may
 *                   hold its pose or joints, or be off the cell's truth,
 *                   status and log must name the interleaved sources, and the stations after
 *                   the attack must calibrate the cell.
 *   hijack_joints   the same on AXYB_JOINTS (joint states of a plausible pose).
 *   hijack_frame    the tracker attack stamped by the host clock like the cell's samples, with
 *                   frame -1 where the cell counts frames (before issue 10's audit frame -1
 *                   switched the frame rule off and its poses went into the pairs).
 *   In the three hijacks the intruder (this process) has the cell's ids; what the log names
 *   first is its UDP port, another than axyb-sim-cell's (the frame and lead rules behind that
 *   are daemon_station's, with the sender unknown).
 *   signed          [lcm] key_file set, axyb-sim-cell --key-file signs: the cell calibrates, and
 *                   unsigned, forged and other-key messages sent alongside are dropped and
 *                   counted (status unauthenticated_messages, log); signed samples stamped
 *                   30 s back (a captured message replayed) are dropped by [station]
 *                   max_age and counted (dropped_samples, "stale input" in the log).
 *
 * One source, one scenario per executable (TRUST_SCENARIO, set by CMake). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include <cmocka.h>

#include "axyb_auth.h"
#include "axyb_joint_state_t.h"
#include "axyb_tracker_pose_t.h"
#include "simcell.h"
#include "store.h"
#include "syshelp.h"

#define TOL_POS     0.1
#define TOL_ROT_DEG 0.01
#define STATIONS    7
#define DWELL       1.5
#define MOVE        1.0
#define ATTACK_S    7.0 /* stations 0..2 (the third ends at 6.5 s) */

typedef struct scenario {
    const char *name;
    int port;
    int attack; /* 1 tracker, 2 joints, 3 tracker stamped like the cell, 0 none */
    int signed_inputs;
} scenario;

static const scenario scenarios[] = {
    {"hijack_tracker", 7901, 1, 0},
    {"hijack_joints", 7902, 2, 0},
    {"signed", 7903, 0, 1},
    {"hijack_frame", 7904, 3, 0},
};
static const scenario *S = &scenarios[TRUST_SCENARIO];

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int64_t real_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* The intruder's tracker position and joint angles (far from the cell's). */
static const double intruder_p[3] = {250, -400, 600};
static const double intruder_q[6] = {0.2, -0.4, 0.6, 0.1, 0.3, -0.2};

/* The intruder's pose: valid, visible, with the cell's own ids, far from the tool's. */
/* age_us: stamped this far in the past (a captured message replayed later). */
static void intruder_tracker(lcm_t *lcm, const axyb_auth_key *key, int forge, int64_t age_us)
{
    axyb_tracker_pose_t m;
    memset(&m, 0, sizeof m);
    /* hijack_frame: stamped by the host clock like the cell's own samples, among them */
    m.utime = real_us() + (S->attack == 1 || S->attack == 2 ? 990000 : 0) - age_us;
    m.tracker_id = (char *)"sim";
    m.target_id = (char *)"tool";
    m.frame = -1;
    memcpy(m.position, intruder_p, sizeof m.position);
    m.orientation[0] = 1;
    m.error_rms = 0.05;
    m.visible = 1;
    if (key)
        axyb_auth_sign_tracker(key, &m);
    if (forge) { /* the cell's key id, a made-up MAC */
        m.key_id = forge;
        memset(m.mac, 0x5a, sizeof m.mac);
    }
    axyb_tracker_pose_t_publish(lcm, "AXYB_TRACKER", &m);
}

static void intruder_joints(lcm_t *lcm, const axyb_auth_key *key)
{
    double q[6];
    memcpy(q, intruder_q, sizeof q);
    axyb_joint_state_t m;
    memset(&m, 0, sizeof m);
    m.utime = real_us() + (S->attack ? 990000 : 0);
    m.robot_id = (char *)"puma560";
    m.num_joints = 6;
    m.position = q;
    if (key)
        axyb_auth_sign_joints(key, &m);
    axyb_joint_state_t_publish(lcm, "AXYB_JOINTS", &m);
}

static int log_has(const char *path, const char *needle)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    static char buf[1 << 20];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    return strstr(buf, needle) != NULL;
}

static void write_key(const char *path, uint8_t fill)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    for (int i = 0; i < 32; i++)
        fprintf(f, "%02x", (unsigned)(fill + 37 * i) & 0xff);
    fputc('\n', f);
    fclose(f);
    assert_int_equal(chmod(path, 0600), 0);
}

/* Every pair axybd kept (pairs.json, read by the daemon's own loader) is the cell's: its tracker
 * position is far from the intruder's, its joints are not the intruder's, and its tracker pose
 * is the one the cell's truth gives for its joints (BASE * FK(q) * TOOL), so not even a few
 * intruder samples were averaged into it (one in a hundred would move it by several mm). */
static void check_pairs(const char *dir, const simcell_config *truth)
{
    store *st = store_create(dir, 100000);
    assert_non_null(st);
    char msg[512];
    int rc = store_load(st, msg, sizeof msg);
    if (rc < 0)
        fail_msg("pairs.json: %s", msg);
    int n = store_count(st);
    assert_true(n >= STATIONS - 3);
    double worst = 0;
    for (int i = 0; i < n; i++) {
        const station_pair *p = store_get(st, i);
        double d2 = 0, dq = 0;
        for (int k = 0; k < 3; k++)
            d2 += (p->position[k] - intruder_p[k]) * (p->position[k] - intruder_p[k]);
        for (int k = 0; k < 6 && k < p->num_joints; k++)
            dq = fmax(dq, fabs(p->q[k] - intruder_q[k]));
        if (sqrt(d2) < 50)
            fail_msg("pair %d: tracker_position %.3f mm from the intruder's", i, sqrt(d2));
        if (dq < 1e-3)
            fail_msg("pair %d: joints within %.2g rad of the intruder's", i, dq);
        axyb_transform B, A;
        axyb_error e;
        assert_int_equal(axyb_fk(&truth->model, p->q, p->num_joints, &B, &e), AXYB_OK);
        axyb_transform_compose(&truth->base_in_world, &B, &A);
        axyb_transform_compose(&A, &truth->tool_in_flange, &A);
        double r2 = 0;
        for (int k = 0; k < 3; k++)
            r2 += (p->position[k] - A.t[k]) * (p->position[k] - A.t[k]);
        worst = fmax(worst, sqrt(r2));
    }
    printf("[%s] pairs.json: %d pairs, none the intruder's; worst |A - BASE B TOOL| %.4f mm\n",
           S->name, n, worst);
    assert_true(worst < 1.0);
    store_destroy(st);
}

static void test_trust(void **state)
{
    (void)state;
    char dir[600], url[128], cfg[700], logd[700], logs[700], key[700], other[700];
    sys_tmpdir(S->name, dir, sizeof dir);
    sys_url(S->port, url, sizeof url);
    snprintf(cfg, sizeof cfg, "%s/axybd.conf", dir);
    snprintf(logd, sizeof logd, "%s/axybd.log", dir);
    snprintf(logs, sizeof logs, "%s/sim.log", dir);
    snprintf(key, sizeof key, "%s/cell.key", dir);
    snprintf(other, sizeof other, "%s/other.key", dir);
    write_key(key, 3);
    write_key(other, 4);
    char extra[1600];
    snprintf(extra, sizeof extra,
             "[station]\nsettle_time = 0.6\n\n[solve]\nmethod = auto\nmin_pairs = 3\n%s%s\n",
             S->signed_inputs ? "[lcm]\nkey_file = " : "", S->signed_inputs ? key : "");
    sys_write_config(cfg, url, dir, extra);
    /* sys_write_config writes an [lcm] section first; a second [lcm] header adds to it. */
    axyb_auth_key k_cell, k_other;
    char err[512];
    assert_int_equal(axyb_auth_key_load(key, &k_cell, err, sizeof err), 0);
    assert_int_equal(axyb_auth_key_load(other, &k_other, err, sizeof err), 0);

    sys_listener l;
    assert_int_equal(sys_listen(&l, url), 0);
    char *daemon_argv[] = {AXYB_BINARY_DIR "/daemon/axybd", "--config", cfg, NULL};
    pid_t daemon = sys_spawn(daemon_argv, logd, NULL);
    assert_true(daemon > 0);
    sys_pump(&l, 1.0, 0);

    char stations[16];
    snprintf(stations, sizeof stations, "%d", STATIONS);
    char *sim_argv[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                        "--seed",
                        "31",
                        "--stations",
                        stations,
                        "--dwell",
                        "1.5",
                        "--move",
                        "1.0",
                        "--lcm-url",
                        url,
                        "--once",
                        S->signed_inputs ? "--key-file" : NULL,
                        key,
                        NULL};
    pid_t sim = sys_spawn(sim_argv, logs, NULL);
    assert_true(sim > 0);
    double t0 = mono();

    /* The attack (or the unauthenticated chatter) at 20 Hz while the cell runs. */
    int sent = 0, unsigned_sent = 0, forged_sent = 0, other_sent = 0, stale_sent = 0;
    double plan = STATIONS * DWELL + (STATIONS - 1) * MOVE;
    sys_pump(&l, 0.5, 0); /* the cell's streams are established first */
    for (double next = mono(); mono() - t0 < ATTACK_S; next += 0.05) {
        if (S->attack == 1 || S->attack == 3) {
            intruder_tracker(l.lcm, NULL, 0, 0);
            sent++;
        } else if (S->attack == 2) {
            intruder_joints(l.lcm, NULL);
            sent++;
        } else {
            int kind = sent++ % 5;
            if (kind == 0) {
                intruder_tracker(l.lcm, NULL, 0, 0);
                unsigned_sent++;
            } else if (kind == 1) {
                intruder_tracker(l.lcm, NULL, k_cell.id, 0);
                forged_sent++;
            } else if (kind == 2) {
                intruder_tracker(l.lcm, &k_other, 0, 0);
                other_sent++;
            } else if (kind == 3) {
                /* A signed sample of the cell's captured 30 s ago and sent again: valid MAC,
                 * refused by [station] max_age (default 5 s) */
                intruder_tracker(l.lcm, &k_cell, 0, 30000000);
                stale_sent++;
            } else {
                intruder_joints(l.lcm, NULL);
                unsigned_sent++;
            }
        }
        double left = next + 0.05 - mono();
        if (left > 0)
            sys_pump(&l, left, 0);
    }
    sys_pump(&l, plan - (mono() - t0) + 8.0, STATIONS - 3);
    int sim_rc = sys_wait(sim, 10.0);
    sys_pump(&l, 1.5, 0);
    sys_unlisten(&l);
    int daemon_rc = sys_stop(daemon, 10.0);

    simcell_config truth;
    simcell_config_default(&truth);
    double tp, tr, bp, br;
    sys_errors(&l.cal.tool, &truth.tool_in_flange, &tp, &tr);
    sys_errors(&l.cal.base, &truth.base_in_world, &bp, &br);
    printf("[%s] sent %d; calibration: %d pairs, status %d; TOOL %.4f mm %.5f deg, BASE %.4f mm "
           "%.5f deg; status: %d pairs, %d rejected (%s), dropped %lld, interleaved %lld, "
           "unauthenticated %lld; last_error: %s; sim rc %d, axybd rc %d\n",
           S->name, sent, l.cal.num_pairs, l.cal.status, tp, tr, bp, br, l.status.pairs,
           l.status.stations_rejected, l.status.last_rejection, l.status.dropped,
           l.status.interleaved, l.status.unauthenticated, l.status.last_error, sim_rc, daemon_rc);
    int ok = l.cal.received > 0 && l.cal.status == 0 && tp <= TOL_POS && bp <= TOL_POS &&
             tr <= TOL_ROT_DEG && br <= TOL_ROT_DEG && sim_rc == 0 && daemon_rc == 0;
    if (!ok || l.status.dropped != l.status.interleaved + stale_sent)
        sys_dump(logd);
    assert_int_equal(sim_rc, 0);
    assert_int_equal(daemon_rc, 0);
    assert_true(l.status.received > 0);
    if (S->attack) {
        /* Only the intruder's samples were set aside; every one of them was. */
        assert_int_equal(l.status.dropped, l.status.interleaved);
        assert_in_range(l.status.interleaved, sent - 2, sent);
        assert_non_null(strstr(l.status.last_error, "interleaved sources"));
        assert_true(log_has(logd, "interleaved sources"));
        assert_true(log_has(logd, "other sender, "));
        assert_true(l.status.stations_rejected >= 3);
        assert_true(log_has(logd, "station rejected: interleaved sources"));
    } else {
        assert_int_equal(l.status.interleaved, 0);
        assert_int_equal(l.status.dropped, stale_sent);
        assert_true(stale_sent > 10);
        assert_true(log_has(logd, "stale input"));
        assert_int_equal(l.status.unauthenticated, unsigned_sent + forged_sent + other_sent);
        assert_true(log_has(logd, "dropped unauthenticated input"));
        assert_true(log_has(logd, "bad MAC"));
        assert_int_equal(l.status.stations_rejected, 0);
    }
    /* No pair holds the intruder's pose or joints; the cell calibrates. */
    assert_true(l.cal.received > 0);
    assert_int_equal(l.cal.status, 0);
    assert_true(l.cal.num_pairs >= STATIONS - 3);
    assert_true(tp <= TOL_POS && bp <= TOL_POS);
    assert_true(tr <= TOL_ROT_DEG && br <= TOL_ROT_DEG);
    assert_true(l.cal.rms_position < 0.05);
    check_pairs(dir, &truth);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_trust)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
