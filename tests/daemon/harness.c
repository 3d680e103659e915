/* Test harness for the real axybd binary (see harness.h). */
#include "harness.h"

#include "test_lcm_url.h"
#include "test_spawn.h"

#include <errno.h>
#include <fcntl.h>
#include <grp.h>
#include <math.h>
#include <pwd.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "axyb_joint_state_t.h"
#include "axyb_tracker_pose_t.h"

static int64_t now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const axyb_daemon_status_t *m,
                      void *user)
{
    (void)rb;
    (void)ch;
    harness *h = user;
    if (h->status)
        axyb_daemon_status_t_destroy(h->status);
    h->status = axyb_daemon_status_t_copy(m);
    h->have_status++;
}

static void on_calibration(const lcm_recv_buf_t *rb, const char *ch, const axyb_calibration_t *m,
                           void *user)
{
    (void)rb;
    (void)ch;
    harness *h = user;
    if (h->calibration)
        axyb_calibration_t_destroy(h->calibration);
    h->calibration = axyb_calibration_t_copy(m);
    h->calibrations++;
}

void h_init(harness *h, int port, const char *extra_config)
{
    memset(h, 0, sizeof *h);
    strcpy(h->dir, "/tmp/axybd-test-XXXXXX");
    assert_non_null(mkdtemp(h->dir));
    snprintf(h->conf, sizeof h->conf, "%s/axybd.conf", h->dir);
    snprintf(h->state, sizeof h->state, "%s/state", h->dir);
    snprintf(h->log, sizeof h->log, "%s/axybd.log", h->dir);
    test_lcm_url(port, h->url, sizeof h->url);
    FILE *f = fopen(h->conf, "w");
    assert_non_null(f);
    fprintf(f,
            "[lcm]\nurl = %s\n"
            "[station]\nsettle_time = 0.3\nmin_samples = 10\nmax_latency = 0.3\n%s"
            "[solve]\nmethod = zhuang\n"
            "[state]\ndirectory = %s\n%s",
            h->url,
            /* max_age 0 unless the test sets it: the samples are stamped an hour back (h->t),
             * and faster than real time */
            extra_config && strstr(extra_config, "max_age") ? "" : "max_age = 0\n", h->state,
            extra_config ? extra_config : "");
    fclose(f);
    h->lcm = lcm_create(h->url);
    assert_non_null(h->lcm);
    h->status_sub = axyb_daemon_status_t_subscribe(h->lcm, "AXYB_STATUS", on_status, h);
    h->calibration_sub =
        axyb_calibration_t_subscribe(h->lcm, "AXYB_CALIBRATION", on_calibration, h);
    h->pid = -1;
    axyb_error e;
    assert_int_equal(axyb_model_builtin("puma560", &h->model, &e), AXYB_OK);
    /* A BASE and a TOOL with every component nonzero. */
    double wb[3] = {0.1, -0.2, 0.3}, wt[3] = {-0.3, 0.25, 0.4};
    axyb_rotation_exp(wb, h->base_in_world.R);
    axyb_rotation_exp(wt, h->tool_in_flange.R);
    double tb[3] = {1500, -300, 200}, tt[3] = {10, -20, 150};
    memcpy(h->base_in_world.t, tb, sizeof tb);
    memcpy(h->tool_in_flange.t, tt, sizeof tt);
    h->t = now_us() - 3600LL * 1000000;
}

void h_cleanup(harness *h)
{
    if (h->pid > 0)
        h_stop(h, SIGKILL);
    if (h->status)
        axyb_daemon_status_t_destroy(h->status);
    if (h->calibration)
        axyb_calibration_t_destroy(h->calibration);
    axyb_daemon_status_t_unsubscribe(h->lcm, h->status_sub);
    axyb_calibration_t_unsubscribe(h->lcm, h->calibration_sub);
    lcm_destroy(h->lcm);
    if (getenv("AXYBD_TEST_KEEP") == NULL) {
        char cmd[256];
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", h->dir);
        if (system(cmd) != 0)
            print_message("could not remove %s\n", h->dir);
    } else {
        print_message("kept %s\n", h->dir);
    }
}

void h_spawn(harness *h, const char *const *env)
{
    const pid_t parent = getpid();
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        /* A failed assertion leaves the test without its cleanup: the daemon dies with the test
         * process instead of living on, holding ctest's pipe and answering the next run's port. */
        test_die_with_parent(parent);
        int fd = open(h->log, O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (fd >= 0) {
            dup2(fd, 2);
            close(fd);
        }
        for (int i = 0; env && env[i]; i++)
            putenv((char *)env[i]);
        execl(AXYB_BINARY_DIR "/daemon/axybd", "axybd", "--config", h->conf, (char *)NULL);
        _exit(127);
    }
    h->pid = pid;
    h->have_status = 0;
}

int h_stop(harness *h, int sig)
{
    int st = 0;
    if (h->pid <= 0)
        return -1;
    kill(h->pid, sig);
    for (int i = 0; i < 1000; i++) { /* 10 s */
        pid_t r = waitpid(h->pid, &st, WNOHANG);
        if (r == h->pid) {
            h->pid = -1;
            return st;
        }
        usleep(10000);
    }
    kill(h->pid, SIGKILL);
    waitpid(h->pid, &st, 0);
    h->pid = -1;
    fail_msg("axybd did not exit after signal %d", sig);
    return st;
}

void h_pump(harness *h, int ms)
{
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (;;) {
        clock_gettime(CLOCK_MONOTONIC, &b);
        int left = ms - (int)((b.tv_sec - a.tv_sec) * 1000 + (b.tv_nsec - a.tv_nsec) / 1000000);
        if (left <= 0)
            return;
        lcm_handle_timeout(h->lcm, left);
    }
}

int h_wait_status(harness *h, int timeout_ms)
{
    int before = h->have_status;
    for (int waited = 0; waited < timeout_ms; waited += 50) {
        h_pump(h, 50);
        if (h->have_status > before)
            return 0;
    }
    return -1;
}

int h_wait_pairs(harness *h, int n, int timeout_ms)
{
    for (int waited = 0; waited < timeout_ms; waited += 50) {
        h_pump(h, 50);
        if (h->status && h->status->pairs >= n)
            return 0;
    }
    return -1;
}

void h_station_q(int k, double q[6])
{
    /* Different orientations of the wrist and arm for each station (Thm 3.2: the relative
     * rotation axes must not all be parallel). */
    const double deg = M_PI / 180;
    q[0] = (10 + 25 * k) * deg;
    q[1] = (-30 + 12 * ((k * 7) % 5)) * deg;
    q[2] = (20 + 15 * ((k * 3) % 4)) * deg;
    q[3] = (40 * sin(k + 1.0)) * deg;
    q[4] = (30 + 20 * cos(2.0 * k)) * deg;
    q[5] = (60 * sin(0.7 * k)) * deg;
}

static void publish_sample(harness *h, const double q[6])
{
    axyb_joint_state_t js;
    memset(&js, 0, sizeof js);
    js.utime = h->t;
    js.robot_id = (char *)"test";
    js.num_joints = 6;
    js.position = (double *)q;
    js.num_velocities = 0;
    assert_int_equal(axyb_joint_state_t_publish(h->lcm, "AXYB_JOINTS", &js), 0);

    axyb_transform B, A;
    axyb_error e;
    assert_int_equal(axyb_fk(&h->model, q, 6, &B, &e), AXYB_OK);
    /* A = T_world_tool = BASE * B * TOOL (A X = Y B with X = TOOL^-1, Y = BASE). */
    axyb_transform_compose(&h->base_in_world, &B, &A);
    axyb_transform_compose(&A, &h->tool_in_flange, &A);
    axyb_quat qa;
    axyb_quat_from_matrix(A.R, &qa);
    axyb_tracker_pose_t tp;
    memset(&tp, 0, sizeof tp);
    tp.utime = h->t + 1000; /* another stream, its own instants */
    tp.tracker_id = (char *)"sim";
    tp.target_id = (char *)"tool";
    tp.frame = -1;
    memcpy(tp.position, A.t, sizeof A.t);
    tp.orientation[0] = qa.w;
    tp.orientation[1] = qa.x;
    tp.orientation[2] = qa.y;
    tp.orientation[3] = qa.z;
    tp.error_rms = 0.05;
    tp.visible = 1;
    assert_int_equal(axyb_tracker_pose_t_publish(h->lcm, "AXYB_TRACKER", &tp), 0);
}

void h_station(harness *h, int k, double dwell_s, double move_s, double rate)
{
    double a[6], b[6], q[6];
    h_station_q(k, a);
    h_station_q(k + 1, b);
    int n_dwell = (int)(dwell_s * rate), n_move = (int)(move_s * rate);
    int64_t dt = (int64_t)llround(1e6 / rate);
    for (int i = 0; i < n_dwell + n_move; i++) {
        double f = i < n_dwell ? 0 : (double)(i - n_dwell + 1) / n_move;
        for (int j = 0; j < 6; j++)
            q[j] = a[j] + f * (b[j] - a[j]);
        publish_sample(h, q);
        h->t += dt;
        /* Faster than real time (2500 samples/s), but gentle on axybd's input queues (20 each):
         * with its 4 ms LCM batching a drain finds at most ~10 samples per input, half the
         * queue, so a loaded machine does not make LCM drop samples. */
        if (i % 5 == 4)
            usleep(2000);
    }
}

void h_spawn_as(harness *h, const char *const *env, const char *user, const char *group)
{
    /* The credentials are changed here rather than by setpriv: a change of credentials clears
     * the parent-death signal, so it is asked for after them, in axybd's own process. */
    const struct passwd *pw = getpwnam(user);
    const struct group *gr = getgrnam(group);
    assert_non_null(pw);
    assert_non_null(gr);
    const uid_t uid = pw->pw_uid;
    const gid_t gid = gr->gr_gid;
    const pid_t parent = getpid();
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        int fd = open(h->log, O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (fd >= 0) {
            dup2(fd, 2);
            close(fd);
        }
        for (int i = 0; env && env[i]; i++)
            putenv((char *)env[i]);
        /* As setpriv --reuid --regid --clear-groups: no supplementary groups, then the group,
         * then the user (real and effective), each checked. */
        if (setgroups(0, NULL) != 0 || setregid(gid, gid) != 0 || setreuid(uid, uid) != 0)
            _exit(126);
        test_die_with_parent(parent);
        execl(AXYB_BINARY_DIR "/daemon/axybd", "axybd", "--config", h->conf, (char *)NULL);
        _exit(127);
    }
    h->pid = pid;
    h->have_status = 0;
}

int h_wait_exit(harness *h, int timeout_ms)
{
    int st = 0;
    for (int waited = 0; waited < timeout_ms; waited += 10) {
        if (waitpid(h->pid, &st, WNOHANG) == h->pid) {
            h->pid = -1;
            return st;
        }
        usleep(10000);
    }
    return -1;
}
