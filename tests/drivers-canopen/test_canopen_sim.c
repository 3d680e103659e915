/* End to end: axyb-sim-can (a separate process) writes the simulated robot's CANopen frames into
 * an AF_UNIX socketpair or a candump log; the canopen driver turns them back into joint samples,
 * which must equal the simulator's joint angles within one encoder count's quantisation. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include "test_spawn.h"

#include "canopen.h"
#include "drvloop.h"
#include "simcell.h"
#include "testutil.h"

extern char **environ;

#define SIM   AXYB_BINARY_DIR "/tools/sim-can/axyb-sim-can"
#define SEED  "7"
#define QUANT (M_PI / 1048576) /* half a count at 2^20 counts per revolution */

static const driver_type *T = &canopen_driver_type;
static collected *C;
static simcell *cell;

static int setup(void **state)
{
    (void)state;
    C = calloc(1, sizeof *C);
    simcell_config cfg;
    simcell_config_default(&cfg);
    cfg.seed = strtoull(SEED, NULL, 10);
    cfg.joint_noise_deg = 0;
    char err[256];
    if (simcell_create(&cfg, &cell, err, sizeof err) < 0) {
        fprintf(stderr, "%s\n", err);
        return -1;
    }
    return C == NULL;
}

static int teardown(void **state)
{
    (void)state;
    free(C);
    simcell_destroy(cell);
    return 0;
}

/* Runs the simulator with argv (NULL-terminated, after the program name); keep_fd stays open in
 * the child. Returns the pid. */
static pid_t spawn(const char *const *args, int keep_fd, int close_fd)
{
    const pid_t parent = getpid();
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        test_die_with_parent(parent);
        if (close_fd >= 0)
            close(close_fd);
        (void)keep_fd;
        const char *argv[32] = {SIM};
        int n = 1;
        for (; args[n - 1] != NULL && n < 31; n++)
            argv[n] = args[n - 1];
        argv[n] = NULL;
        execv(SIM, (char *const *)argv);
        fprintf(stderr, "exec %s: %s\n", SIM, strerror(errno));
        _exit(127);
    }
    return pid;
}

static int wait_exit(pid_t pid)
{
    int st;
    assert_int_equal(waitpid(pid, &st, 0), pid);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

static void expect_truth(int k, double rate, const joint_sample *s)
{
    double q[SAMPLE_MAX_JOINTS];
    int n;
    simcell_joints_true(cell, k / rate, q, &n);
    assert_int_equal(s->num_joints, n);
    for (int j = 0; j < n; j++)
        assert_near(s->position[j], q[j], QUANT + 1e-9);
}

static void run_until_eof(driver *d, int ms)
{
    int64_t end = drvloop_now_us() + (int64_t)ms * 1000;
    canopen_stats st;
    do {
        drvloop_run(T, d, C, -1, 20);
        canopen_get_stats(d, &st);
    } while (!st.eof && drvloop_now_us() < end);
    assert_int_equal(st.eof, 1);
}

static driver *open_fd(int fd, const char *extra_key, const char *extra_value)
{
    char num[16];
    snprintf(num, sizeof num, "%d", fd);
    driver_option o[] = {{"fd", num, 1}, {extra_key, extra_value, 2}};
    driver *d;
    char err[256];
    int rc = T->open(o, extra_key ? 2 : 1, drvloop_collect, C, &d, err, sizeof err);
    if (rc != 0)
        print_error("%s\n", err);
    assert_int_equal(rc, 0);
    return d;
}

static void test_socketpair_sync(void **state)
{
    (void)state;
    int sv[2];
    assert_int_equal(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
    char num[16];
    snprintf(num, sizeof num, "%d", sv[1]);
    pid_t pid = spawn((const char *[]){"--fd", num, "--seed", SEED, "--joint-noise", "0", "--rate",
                                       "250", "--duration", "2", "--fast", "--quiet", NULL},
                      sv[1], sv[0]);
    close(sv[1]);
    driver *d = open_fd(sv[0], "robot_id", "puma560");
    run_until_eof(d, 20000);
    assert_int_equal(wait_exit(pid), 0);
    assert_int_equal(C->n, 500);
    for (int k = 0; k < C->n; k++) {
        expect_truth(k, 250, &C->s[k]);
        assert_string_equal(C->s[k].robot_id, "puma560");
    }
    canopen_stats st;
    canopen_get_stats(d, &st);
    assert_int_equal(st.syncs, 500);
    assert_int_equal(st.tpdos, 3000);
    assert_int_equal(st.incomplete, 0);
    driver_stats ds;
    T->stats(d, &ds);
    assert_int_equal(ds.samples, 500);
    assert_int_equal(ds.garbage + ds.truncated + ds.device_errors, 0);
    T->close(d);
    close(sv[0]);
}

static void test_socketpair_window_mode(void **state)
{
    (void)state;
    int sv[2];
    assert_int_equal(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
    char num[16];
    snprintf(num, sizeof num, "%d", sv[1]);
    /* real-time pacing, so cycles are 10 ms apart and the 2 ms window separates them */
    pid_t pid = spawn((const char *[]){"--fd", num, "--seed", SEED, "--joint-noise", "0", "--rate",
                                       "100", "--duration", "0.5", "--no-sync", "--quiet", NULL},
                      sv[1], sv[0]);
    close(sv[1]);
    driver *d = open_fd(sv[0], "sync", "off");
    run_until_eof(d, 20000);
    assert_int_equal(wait_exit(pid), 0);
    canopen_stats st;
    canopen_get_stats(d, &st);
    /* A loaded machine may delay a cycle's frames past the window; such a cycle is dropped, the
     * rest must be exact. */
    assert_true(C->n >= 40);
    assert_int_equal(st.complete, (uint64_t)C->n);
    assert_int_equal(st.syncs, 0);
    for (int k = 0; k < C->n; k++) {
        /* which cycle: the one whose truth matches (cycles are 10 ms apart) */
        int best = -1;
        double q[SAMPLE_MAX_JOINTS];
        int n;
        for (int c = 0; c < 50 && best < 0; c++) {
            simcell_joints_true(cell, c / 100.0, q, &n);
            int ok = 1;
            for (int j = 0; j < n; j++)
                ok &= fabs(C->s[k].position[j] - q[j]) <= QUANT + 1e-9;
            if (ok)
                best = c;
        }
        assert_true(best >= 0);
    }
    T->close(d);
    close(sv[0]);
}

static void test_candump_log(void **state)
{
    (void)state;
    char path[] = "/tmp/axyb-sim-can-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    pid_t pid = spawn((const char *[]){"--candump", path, "--seed", SEED, "--joint-noise", "0",
                                       "--rate", "500", "--duration", "3", "--quiet", NULL},
                      -1, -1);
    assert_int_equal(wait_exit(pid), 0);
    driver_option o[] = {{"candump", path, 1}, {"candump_pace", "fast", 2}};
    driver *d;
    char err[256];
    assert_int_equal(T->open(o, 2, drvloop_collect, C, &d, err, sizeof err), 0);
    run_until_eof(d, 20000);
    assert_int_equal(C->n, 1500);
    for (int k = 0; k < C->n; k++) {
        expect_truth(k, 500, &C->s[k]);
        assert_true(C->s[k].utime == 1700000000000000LL + k * 2000); /* the SYNC's stamp */
    }
    T->close(d);
    unlink(path);
}

static void test_driver_as_sync_producer(void **state)
{
    (void)state;
    int sv[2];
    assert_int_equal(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
    char num[16];
    snprintf(num, sizeof num, "%d", sv[1]);
    pid_t pid = spawn((const char *[]){"--fd", num, "--seed", SEED, "--joint-noise", "0",
                                       "--answer-sync", "--duration", "1", "--quiet", NULL},
                      sv[1], sv[0]);
    close(sv[1]);
    /* 50 ms between SYNCs: the simulator process (a separate program, maybe under ASan on a
     * loaded machine) answers well within one period. An answer later than the next SYNC would
     * be counted against the next cycle: CANopen TPDOs carry no SYNC counter. */
    driver *d = open_fd(sv[0], "sync_hz", "20");
    run_until_eof(d, 20000);
    assert_int_equal(wait_exit(pid), 0);
    canopen_stats st;
    canopen_get_stats(d, &st);
    assert_true(st.syncs_sent >= 18);
    assert_true(C->n >= 12);
    /* each sample is the simulated pose at some instant of the plan's first 1.1 s; samples are
     * distinct SYNCs of the driver */
    for (int k = 0; k < C->n; k++) {
        int found = 0;
        double q[SAMPLE_MAX_JOINTS];
        int n;
        for (int c = 0; c <= 1100 && !found; c++) {
            simcell_joints_true(cell, c / 1000.0, q, &n);
            int ok = 1;
            for (int j = 0; j < n; j++)
                ok &= fabs(C->s[k].position[j] - q[j]) <= 1e-3;
            found = ok;
        }
        assert_true(found);
        if (k > 0)
            assert_true(C->s[k].utime - C->s[k - 1].utime >= 1000); /* distinct SYNCs */
    }
    T->close(d);
    close(sv[0]);
}

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *t = malloc((size_t)n + 1);
    assert_non_null(t);
    size_t got = fread(t, 1, (size_t)n, f);
    t[got] = '\0';
    fclose(f);
    return t;
}

/* Runs the simulator with args to its end, stdout and stderr into files; the exit status. */
static int run_logged(char *const args[], const char *out, const char *err)
{
    pid_t pid = test_spawn_files(SIM, args, environ, NULL, out, err);
    assert_true(pid > 0);
    return wait_exit(pid);
}

/* The bump options of every simulator (simcell_option): a bump moves the tracker or the tool,
 * so the joints' frames are the same with it as without; the simulator logs the bump and the
 * truth after it (simcell_announce_bump), lists the options in --help, and refuses a
 * malformed one with the shared message. */
static void test_bump_options(void **state)
{
    (void)state;
    char dir[] = "/tmp/axyb-sim-can-bump-XXXXXX";
    assert_non_null(mkdtemp(dir));
    char plain[64], bumped[64], out[64], err[64];
    snprintf(plain, sizeof plain, "%s/plain.log", dir);
    snprintf(bumped, sizeof bumped, "%s/bumped.log", dir);
    snprintf(out, sizeof out, "%s/stdout", dir);
    snprintf(err, sizeof err, "%s/stderr", dir);
    char *a[] = {SIM, "--candump", plain, "--seed", SEED, "--rate", "100", "--duration", "2", NULL};
    assert_int_equal(run_logged(a, out, err), 0);
    char *text = slurp(err);
    assert_null(strstr(text, "bump"));
    free(text);
    char *b[] = {SIM,      "--candump", bumped,          "--seed",      SEED,
                 "--rate", "100",       "--duration",    "2",           "--bump-at",
                 "1",      "--bump",    "1,2,3,0,0,0.5", "--tool-bump", "0,0,1,0,0,0",
                 NULL};
    assert_int_equal(run_logged(b, out, err), 0);
    text = slurp(err);
    print_message("%s", text);
    assert_non_null(strstr(text, "axyb-sim-can: bump at 1.0"));
    assert_non_null(strstr(text, "BASE = base_in_world"));
    free(text);
    char *p = slurp(plain), *q = slurp(bumped);
    assert_true(strlen(p) > 1000);
    assert_string_equal(p, q);
    free(p);
    free(q);

    char *h[] = {SIM, "--help", NULL};
    assert_int_equal(run_logged(h, out, err), 0);
    text = slurp(out);
    assert_non_null(strstr(text, "--bump-at S"));
    assert_non_null(strstr(text, "--bump X,Y,Z,RX,RY,RZ"));
    assert_non_null(strstr(text, "--tool-bump X,Y,Z,RX,RY,RZ"));
    free(text);
    char *bad[] = {SIM, "--candump", plain, "--bump-at", "1", "--bump", "1,2,x,0,0,0", NULL};
    assert_int_equal(run_logged(bad, out, err), 2);
    text = slurp(err);
    assert_non_null(strstr(text, "--bump: '1,2,x,0,0,0' is not x,y,z,rx,ry,rz"));
    free(text);
    char *nt[] = {SIM, "--candump", plain, "--bump", "1,2,3,0,0,0", NULL};
    assert_int_equal(run_logged(nt, out, err), 1); /* as every simulator: simcell_create's */
    text = slurp(err);
    assert_non_null(strstr(text, "needs its time (--bump-at)"));
    free(text);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static void test_sim_errors(void **state)
{
    (void)state;
    assert_int_equal(wait_exit(spawn((const char *[]){"--quiet", NULL}, -1, -1)), 2);
    assert_int_equal(
        wait_exit(spawn((const char *[]){"--fd", "0", "--candump", "/tmp/x", NULL}, -1, -1)), 2);
    assert_int_equal(
        wait_exit(spawn((const char *[]){"--candump", "/tmp/x", "--answer-sync", NULL}, -1, -1)),
        2);
    int p[2];
    assert_int_equal(pipe(p), 0);
    char num[16];
    snprintf(num, sizeof num, "%d", p[1]);
    assert_int_equal(
        wait_exit(spawn((const char *[]){"--fd", num, "--duration", "0.1", NULL}, p[1], -1)), 1);
    close(p[0]);
    close(p[1]);
    assert_int_equal(
        wait_exit(spawn((const char *[]){"--candump", "/nonexistent/dir/x.log", NULL}, -1, -1)), 1);
    int probe = socket(PF_CAN, SOCK_RAW, 1);
    if (probe < 0 && errno == EAFNOSUPPORT)
        assert_int_equal(
            wait_exit(
                spawn((const char *[]){"--interface", "can0", "--duration", "0.1", NULL}, -1, -1)),
            1);
    if (probe >= 0)
        close(probe);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_socketpair_sync, setup, teardown),
        cmocka_unit_test_setup_teardown(test_socketpair_window_mode, setup, teardown),
        cmocka_unit_test_setup_teardown(test_candump_log, setup, teardown),
        cmocka_unit_test_setup_teardown(test_driver_as_sync_producer, setup, teardown),
        cmocka_unit_test(test_sim_errors),
        cmocka_unit_test(test_bump_options),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
