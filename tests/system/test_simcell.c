/* Unit tests of the simulated cell (tools/sim/simcell.h): the plan, the motion, the noise model
 * of Table II, dropouts, the creeping and hidden stations, and --truth files. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "axyb/formats.h"
#include "simcell.h"

#define DEG (M_PI / 180.0)

static simcell *make(simcell_config *cfg)
{
    simcell *c = NULL;
    char err[256];
    int rc = simcell_create(cfg, &c, err, sizeof err);
    if (rc != 0)
        printf("simcell_create: %s\n", err);
    assert_int_equal(rc, 0);
    return c;
}

/* The default truth is eq. (41), orthonormalised: within 1e-4 of the printed entries. */
static void test_default_truth(void **state)
{
    (void)state;
    simcell_config cfg;
    simcell_config_default(&cfg);
    axyb_error err;
    assert_int_equal(axyb_transform_validate(&cfg.base_in_world, 1e-12, &err), AXYB_OK);
    assert_int_equal(axyb_transform_validate(&cfg.tool_in_flange, 1e-12, &err), AXYB_OK);
    assert_true(fabs(cfg.base_in_world.R[0] - -0.99908) < 1e-4);
    assert_true(fabs(cfg.base_in_world.R[5] - 0.99950) < 1e-4);
    assert_true(fabs(cfg.base_in_world.t[2] - -962.841) < 1e-12);
    assert_true(fabs(cfg.tool_in_flange.R[8] - 0.96782) < 1e-4);
    assert_true(fabs(cfg.tool_in_flange.t[0] - 9.190) < 1e-12);
    assert_int_equal(cfg.model.joints, 6);
    assert_string_equal(cfg.model.name, "puma560");
}

/* The plan depends on the seed only; stations are rotation-diverse. */
static void test_plan(void **state)
{
    (void)state;
    simcell_config cfg;
    simcell_config_default(&cfg);
    cfg.seed = 7;
    simcell *a = make(&cfg), *b = make(&cfg);
    cfg.seed = 8;
    simcell *d = make(&cfg);
    double qa[16], qb[16], qd[16];
    int same = 1, differ = 0;
    for (int k = 0; k < cfg.stations; k++) {
        simcell_station_joints(a, k, qa);
        simcell_station_joints(b, k, qb);
        simcell_station_joints(d, k, qd);
        for (int j = 0; j < 6; j++) {
            same &= qa[j] == qb[j];
            differ |= qa[j] != qd[j];
        }
    }
    assert_true(same);
    assert_true(differ);
    /* Flange rotations of distinct stations at least 20 deg apart (the plan asks 25). */
    double R[12][9];
    for (int k = 0; k < cfg.stations; k++) {
        axyb_transform B;
        axyb_error err;
        simcell_station_joints(a, k, qa);
        assert_int_equal(axyb_fk(&cfg.model, qa, 6, &B, &err), AXYB_OK);
        memcpy(R[k], B.R, sizeof R[k]);
    }
    double min_sep = 1e9;
    for (int i = 0; i < cfg.stations; i++)
        for (int k = i + 1; k < cfg.stations; k++)
            min_sep = fmin(min_sep, axyb_rotation_angle_between(R[i], R[k]));
    printf("seed 7: smallest rotation between two stations %.1f deg\n", min_sep / DEG);
    assert_true(min_sep > 20 * DEG);
    /* The linear solution is unique for this plan (Thm 3.1-3.3): check with the library. */
    axyb_pair pairs[12];
    memset(pairs, 0, sizeof pairs);
    for (int k = 0; k < cfg.stations; k++) {
        double t = k * (cfg.dwell_s + cfg.move_s) + 0.5 * cfg.dwell_s;
        assert_int_equal(simcell_pose_true(a, t, &pairs[k].A), 0);
        axyb_error err;
        simcell_station_joints(a, k, qa);
        assert_int_equal(axyb_fk(&cfg.model, qa, 6, &pairs[k].B, &err), AXYB_OK);
    }
    axyb_diagnostics diag;
    axyb_error err;
    assert_int_equal(axyb_check(pairs, (size_t)cfg.stations, AXYB_ROT_TOL, &diag, &err), AXYB_OK);
    simcell_destroy(a);
    simcell_destroy(b);
    simcell_destroy(d);
}

/* Still during a dwell, moving between stations, smooth at the ends of a move. */
static void test_motion(void **state)
{
    (void)state;
    simcell_config cfg;
    simcell_config_default(&cfg);
    cfg.stations = 3;
    simcell *c = make(&cfg);
    double period = cfg.dwell_s + cfg.move_s;
    assert_true(fabs(simcell_duration(c) - (3 * cfg.dwell_s + 2 * cfg.move_s)) < 1e-12);
    double q0[16], q1[16], qs[16];
    int n;
    simcell_station_joints(c, 1, qs);
    simcell_joints_true(c, period + 0.01, q0, &n);
    simcell_joints_true(c, period + cfg.dwell_s - 0.01, q1, &n);
    assert_int_equal(n, 6);
    for (int j = 0; j < 6; j++) {
        assert_true(q0[j] == qs[j]);
        assert_true(q1[j] == qs[j]);
    }
    assert_int_equal(simcell_station_at(c, period + 0.5), 1);
    assert_int_equal(simcell_station_at(c, cfg.dwell_s + 0.5 * cfg.move_s), -1);
    /* Mid-move: halfway between station 0 and 1 (the quintic is symmetric). */
    double qm[16], qa[16];
    simcell_station_joints(c, 0, qa);
    simcell_joints_true(c, cfg.dwell_s + 0.5 * cfg.move_s, qm, &n);
    for (int j = 0; j < 6; j++)
        assert_true(fabs(qm[j] - 0.5 * (qa[j] + qs[j])) < 1e-12);
    /* Velocity zero at the start of a move (the quintic blend). */
    joint_sample js;
    simcell_joints(c, cfg.dwell_s + 1e-4, 0, &js);
    assert_int_equal(js.has_velocity, 1);
    for (int j = 0; j < 6; j++)
        assert_true(fabs(js.velocity[j]) < 1e-3);
    simcell_destroy(c);
}

/* Table II: each Z-Y-Z Euler angle within +-a of the truth, each coordinate within +-b, and the
 * noise really there (spread close to the bound). */
static void test_tracker_noise(void **state)
{
    (void)state;
    simcell_config cfg;
    simcell_config_default(&cfg);
    cfg.noise_rot_deg = 0.05;
    cfg.noise_pos = 0.5;
    cfg.dropout_prob = 0.1;
    simcell *c = make(&cfg);
    double max_pos = 0, max_eul = 0;
    int visible = 0, total = 4000;
    for (int i = 0; i < total; i++) {
        double t = 0.9 * cfg.dwell_s * i / total; /* station 0 */
        tracker_sample s;
        int v = simcell_tracker(c, t, 1000 + i, &s);
        assert_int_equal(v, s.visible);
        assert_int_equal(s.frame, i);
        assert_int_equal(s.utime, 1000 + i);
        if (!v)
            continue;
        visible++;
        axyb_transform A;
        assert_int_equal(simcell_pose_true(c, t, &A), 0);
        for (int k = 0; k < 3; k++)
            max_pos = fmax(max_pos, fabs(s.position[k] - A.t[k]));
        axyb_quat q = {s.orientation[0], s.orientation[1], s.orientation[2], s.orientation[3]};
        double R[9], e_meas[3], e_true[3];
        axyb_quat_to_matrix(&q, R);
        axyb_rotation_to_zyz(R, e_meas);
        axyb_rotation_to_zyz(A.R, e_true);
        for (int k = 0; k < 3; k++) {
            double d = remainder(e_meas[k] - e_true[k], 2 * M_PI);
            max_eul = fmax(max_eul, fabs(d));
        }
    }
    printf("noise: max position %.4f (bound 0.5), max Euler %.5f deg (bound 0.05), visible "
           "%d/%d\n",
           max_pos, max_eul / DEG, visible, total);
    assert_true(max_pos <= 0.5 + 1e-9 && max_pos > 0.45);
    assert_true(max_eul <= 0.05 * DEG + 1e-9 && max_eul > 0.04 * DEG);
    /* 10 % dropouts: 400 expected, binomial sd 19. */
    assert_true(abs((total - visible) - 400) < 100);
    simcell_destroy(c);
}

static void test_creep_and_hidden(void **state)
{
    (void)state;
    simcell_config cfg;
    simcell_config_default(&cfg);
    cfg.moving_station = 1;
    cfg.hidden_station = 2;
    cfg.creep_deg_s = 0.5;
    cfg.dropout_prob = 0;
    simcell *c = make(&cfg);
    double period = cfg.dwell_s + cfg.move_s;
    double q0[16], q1[16];
    int n;
    simcell_joints_true(c, period + 0.1, q0, &n);
    simcell_joints_true(c, period + 1.1, q1, &n);
    for (int j = 0; j < 6; j++)
        assert_true(fabs(fabs(q1[j] - q0[j]) - 0.5 * DEG) < 1e-12);
    tracker_sample s;
    assert_int_equal(simcell_tracker(c, 2 * period + 0.5, 0, &s), 0);
    assert_int_equal(simcell_tracker(c, 0.5, 0, &s), 1);
    assert_int_equal(simcell_tracker(c, 2 * period - 0.1, 0, &s), 1); /* moving, not hidden */
    simcell_destroy(c);
}

static double max_abs_diff(const double *a, const double *b, int n)
{
    double m = 0;
    for (int i = 0; i < n; i++)
        m = fmax(m, fabs(a[i] - b[i]));
    return m;
}

static double tdist(const double a[3], const double b[3])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

/* D = Trans(x,y,z) Rz(rz) Ry(ry) Rx(rx), typed again here. */
static void bump_of(const double v[6], axyb_transform *D)
{
    const double ex[3] = {1, 0, 0}, ey[3] = {0, 1, 0}, ez[3] = {0, 0, 1};
    axyb_transform a, b, c, ab;
    memset(&a, 0, sizeof a);
    b = c = a;
    axyb_rotation_from_axis_angle(ez, v[5] * DEG, a.R);
    axyb_rotation_from_axis_angle(ey, v[4] * DEG, b.R);
    axyb_rotation_from_axis_angle(ex, v[3] * DEG, c.R);
    axyb_transform_compose(&a, &b, &ab);
    axyb_transform_compose(&ab, &c, D);
    memcpy(D->t, v, 3 * sizeof(double));
}

/* --bump / --tool-bump: before bump_at the truth, from then on (and on later passes) the
 * tracker measures D_b^-1 BASE FK(q) TOOL D_t; simcell_bumped_truth says the same. */
static void test_bump(void **state)
{
    (void)state;
    simcell_config cfg;
    simcell_config_default(&cfg);
    cfg.noise_pos = cfg.noise_rot_deg = 0;
    cfg.dropout_prob = 0;
    const double vb[6] = {1, -0.5, 0.25, 0.1, -0.2, 0.3}, vt[6] = {-0.3, 0.2, 0.7, 0.5, 0, -0.1};
    memcpy(cfg.bump, vb, sizeof vb);
    memcpy(cfg.tool_bump, vt, sizeof vt);
    simcell *c;
    char err[200];
    assert_int_equal(simcell_create(&cfg, &c, err, sizeof err), -1); /* no --bump-at */
    assert_non_null(strstr(err, "--bump-at"));
    cfg.bump_at_s = 5.0;
    c = make(&cfg);
    axyb_transform Db, Dt, Dbi, base, tool, A, YB, YBT, want_base, want_tool;
    bump_of(vb, &Db);
    bump_of(vt, &Dt);
    axyb_transform_inverse(&Db, &Dbi);
    axyb_transform_compose(&Dbi, &cfg.base_in_world, &base);
    axyb_transform_compose(&cfg.tool_in_flange, &Dt, &tool);
    simcell_bumped_truth(&cfg, &want_base, &want_tool);
    assert_true(max_abs_diff(base.R, want_base.R, 9) < 1e-12 && tdist(base.t, want_base.t) < 1e-9);
    assert_true(max_abs_diff(tool.R, want_tool.R, 9) < 1e-12 && tdist(tool.t, want_tool.t) < 1e-9);
    const double times[] = {0.5, 4.9, 5.0, 8.0, 0.5 /* a later pass: still bumped */};
    for (int i = 0; i < 5; i++) {
        double t = times[i], q[16];
        int n;
        tracker_sample s;
        assert_int_equal(simcell_tracker(c, t, 0, &s), 1);
        assert_int_equal(simcell_bumped(c), i >= 2);
        simcell_joints_true(c, t, q, &n);
        axyb_transform B;
        axyb_error e;
        assert_int_equal(axyb_fk(&cfg.model, q, (size_t)n, &B, &e), AXYB_OK);
        axyb_transform_compose(i >= 2 ? &base : &cfg.base_in_world, &B, &YB);
        axyb_transform_compose(&YB, i >= 2 ? &tool : &cfg.tool_in_flange, &YBT);
        axyb_quat qt = {s.orientation[0], s.orientation[1], s.orientation[2], s.orientation[3]};
        axyb_quat_to_matrix(&qt, A.R);
        assert_true(tdist(s.position, YBT.t) < 1e-9);
        assert_true(axyb_rotation_angle_between(A.R, YBT.R) < 1e-9);
    }
    simcell_destroy(c);
}

/* A calibration.json written by the formats library is a valid truth; broken files are
 * reported with the file's name. */
static void test_truth_file(void **state)
{
    (void)state;
    axyb_result r;
    memset(&r, 0, sizeof r);
    double axis[3] = {0, 0.6, 0.8};
    axyb_rotation_from_axis_angle(axis, 1.0, r.Y.R);
    r.Y.t[0] = 100;
    r.Y.t[1] = -200;
    r.Y.t[2] = 300;
    axyb_transform tool;
    axyb_rotation_from_axis_angle(axis, -0.4, tool.R);
    tool.t[0] = 1;
    tool.t[1] = 2;
    tool.t[2] = 3;
    axyb_transform_inverse(&tool, &r.X);
    char *json = axyb_calibration_json(&r, NULL, 0);
    assert_non_null(json);
    char path[] = "/tmp/axyb-simcell-truth-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    assert_int_equal(write(fd, json, strlen(json)), (ssize_t)strlen(json));
    close(fd);
    free(json);
    simcell_config cfg;
    simcell_config_default(&cfg);
    char err[512];
    assert_int_equal(simcell_load_truth(path, &cfg, err, sizeof err), 0);
    for (int i = 0; i < 3; i++) {
        assert_true(fabs(cfg.tool_in_flange.t[i] - tool.t[i]) < 1e-9);
        assert_true(fabs(cfg.base_in_world.t[i] - r.Y.t[i]) < 1e-9);
    }
    assert_true(axyb_rotation_angle_between(cfg.tool_in_flange.R, tool.R) < 1e-9);

    FILE *f = fopen(path, "w");
    fputs("{\"tool_in_flange\": {\"matrix\": [[1,0,0,0],[0,1,0,0]]}}\n", f);
    fclose(f);
    assert_int_equal(simcell_load_truth(path, &cfg, err, sizeof err), -1);
    printf("broken truth: %s\n", err);
    assert_non_null(strstr(err, path));
    unlink(path);
    assert_int_equal(simcell_load_truth("/nonexistent/truth.json", &cfg, err, sizeof err), -1);
    assert_non_null(strstr(err, "/nonexistent/truth.json"));
}

static void test_bad_config(void **state)
{
    (void)state;
    simcell_config cfg;
    simcell_config_default(&cfg);
    cfg.base_in_world.R[0] = 2.0; /* not a rotation */
    simcell *c = NULL;
    char err[256];
    assert_int_equal(simcell_create(&cfg, &c, err, sizeof err), -1);
    assert_null(c);
    assert_non_null(strstr(err, "base_in_world"));
    simcell_config_default(&cfg);
    cfg.stations = 0;
    assert_int_equal(simcell_create(&cfg, &c, err, sizeof err), -1);
    assert_non_null(strstr(err, "stations"));
    simcell_config_default(&cfg);
    cfg.dropout_prob = NAN;
    assert_int_equal(simcell_create(&cfg, &c, err, sizeof err), -1);
    assert_non_null(strstr(err, "dropout"));
}

/* Continuous motion: inside the stations' joint ranges, never still, velocities the derivative
 * of the positions, accelerations bounded, rotating about changing axes; the station plan the
 * same seed gives is untouched by it. */
static void test_continuous_motion(void **state)
{
    (void)state;
    simcell_config cfg;
    simcell_config_default(&cfg);
    simcell *st = make(&cfg);
    cfg.motion = SIMCELL_MOTION_CONTINUOUS;
    cfg.seconds = 60;
    simcell *c = make(&cfg);
    assert_true(fabs(simcell_duration(c) - 60.0) < 1e-12);
    double qs[16], qc[16];
    simcell_station_joints(st, 3, qs);
    simcell_station_joints(c, 3, qc);
    assert_memory_equal(qs, qc, 6 * sizeof(double));
    static const double lo[6] = {-100, -160, -40, -120, -100, -160};
    static const double hi[6] = {100, -20, 140, 120, 100, 160};
    double max_acc = 0, max_speed = 0;
    axyb_transform A0, A1;
    assert_int_equal(simcell_pose_true(c, 0, &A0), 0);
    double axis_min[3] = {1, 1, 1}, axis_max[3] = {-1, -1, -1};
    for (double t = 0.01; t < 60; t += 0.05) {
        double q[16], qm[16], qp[16];
        int n;
        simcell_joints_true(c, t, q, &n);
        simcell_joints_true(c, t - 1e-3, qm, &n);
        simcell_joints_true(c, t + 1e-3, qp, &n);
        assert_int_equal(simcell_station_at(c, t), -1);
        joint_sample js;
        simcell_joints(c, t, 0, &js);
        double speed = 0;
        for (int j = 0; j < 6; j++) {
            assert_true(q[j] >= lo[j] * DEG && q[j] <= hi[j] * DEG);
            double v = (qp[j] - qm[j]) / 2e-3;
            assert_true(fabs(v - js.velocity[j]) < 1e-5);
            double a = fabs(qp[j] - 2 * q[j] + qm[j]) / 1e-6;
            max_acc = a > max_acc ? a : max_acc;
            speed += v * v;
        }
        speed = sqrt(speed);
        max_speed = speed > max_speed ? speed : max_speed;
        /* The axis of the rotation over 0.05 s, in the world: it must sweep every direction. */
        assert_int_equal(simcell_pose_true(c, t, &A1), 0);
        axyb_transform inv, dA;
        axyb_transform_inverse(&A0, &inv);
        axyb_transform_compose(&A1, &inv, &dA);
        double w[3];
        axyb_rotation_log(dA.R, w);
        double wn = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        for (int i = 0; i < 3 && wn > 1e-6; i++) {
            axis_min[i] = fmin(axis_min[i], w[i] / wn);
            axis_max[i] = fmax(axis_max[i], w[i] / wn);
        }
        A0 = A1;
    }
    assert_true(max_acc < 3.0);   /* rad/s^2 */
    assert_true(max_speed > 0.3); /* rad/s: moving, the offset is observable */
    assert_true(max_speed < 3.0);
    for (int i = 0; i < 3; i++)
        assert_true(axis_min[i] < -0.7 && axis_max[i] > 0.7);
    simcell_destroy(c);
    simcell_destroy(st);
}

/* The tracker's offset and jitter: the sample stamped u shows the noise-free cell at u - D
 * (speed 2: simulated time runs twice as fast, so 2 D of it), stamped u + U[-J, J]; without
 * them simcell_tracker_offset is simcell_tracker, sample for sample. */
static void test_tracker_offset(void **state)
{
    (void)state;
    simcell_config cfg;
    simcell_config_default(&cfg);
    cfg.motion = SIMCELL_MOTION_CONTINUOUS;
    cfg.noise_pos = cfg.noise_rot_deg = 0;
    cfg.dropout_prob = 0;
    simcell *a = make(&cfg), *b = make(&cfg);
    for (int i = 0; i < 50; i++) {
        tracker_sample x, y;
        simcell_tracker(a, 0.1 * i, 1000 + i, &x);
        simcell_tracker_offset(b, 0.1 * i, 1000 + i, 2.0, &y);
        assert_memory_equal(&x, &y, sizeof x);
    }
    simcell_destroy(b);
    cfg.time_offset_ms = 23;
    cfg.jitter_ms = 1;
    b = make(&cfg);
    double jmin = 1e9, jmax = -1e9;
    for (int i = 0; i < 2000; i++) {
        double t = 1.0 + 0.005 * i;
        int64_t u = 5000000 + 5000 * (int64_t)i;
        tracker_sample y;
        assert_int_equal(simcell_tracker_offset(b, t, u, 2.0, &y), 1);
        axyb_transform A;
        assert_int_equal(simcell_pose_true(b, t - 2.0 * 0.023, &A), 0);
        for (int k = 0; k < 3; k++)
            assert_true(fabs(y.position[k] - A.t[k]) < 1e-9);
        double d = (double)(y.utime - u) / 1e3;
        jmin = fmin(jmin, d);
        jmax = fmax(jmax, d);
    }
    assert_true(jmin >= -1.0 && jmax <= 1.0);
    assert_true(jmin < -0.9 && jmax > 0.9);
    simcell_destroy(b);
    simcell_destroy(a);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_truth),    cmocka_unit_test(test_plan),
        cmocka_unit_test(test_motion),           cmocka_unit_test(test_tracker_noise),
        cmocka_unit_test(test_creep_and_hidden), cmocka_unit_test(test_truth_file),
        cmocka_unit_test(test_bad_config),       cmocka_unit_test(test_continuous_motion),
        cmocka_unit_test(test_tracker_offset),   cmocka_unit_test(test_bump),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
