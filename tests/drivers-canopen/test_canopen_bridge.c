/* `axyb-bridge canopen`: the generic bridge runs the canopen driver from the table on a candump
 * log written by axyb-sim-can, prints --json lines and publishes axyb_joint_state_t on real LCM
 * (udpm on loopback, this test's own port), and stops after --count samples. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <jansson.h>
#include <lcm/lcm.h>

#include "test_spawn.h"

#include "axyb_joint_state_t.h"
#include "simcell.h"
#include "test_lcm_url.h"
#include "testutil.h"

#define SIM    AXYB_BINARY_DIR "/tools/sim-can/axyb-sim-can"
#define BRIDGE AXYB_BINARY_DIR "/tools/bridge/axyb-bridge"
static char LCM_URL[64]; /* the test port, set in setup() */
#define QUANT (M_PI / 1048576)

static char log_path[] = "/tmp/axyb-bridge-can-XXXXXX";
static simcell *cell;

/* What arrived on LCM. Copied field by field: LCM 1.3.1's generated _copy() passes NULL to
 * memcpy for an empty velocity array, which UBSan rightly rejects. */
typedef struct got_msg {
    int64_t utime;
    char robot_id[32];
    int num_joints;
    double position[SAMPLE_MAX_JOINTS];
} got_msg;

typedef struct got {
    int n;
    got_msg msg[64];
} got;

static void on_joints(const lcm_recv_buf_t *rbuf, const char *channel,
                      const axyb_joint_state_t *msg, void *user)
{
    (void)rbuf;
    (void)channel;
    got *g = user;
    if (g->n < 64 && msg->num_joints >= 0 && msg->num_joints <= SAMPLE_MAX_JOINTS) {
        got_msg *m = &g->msg[g->n];
        m->utime = msg->utime;
        snprintf(m->robot_id, sizeof m->robot_id, "%s", msg->robot_id);
        m->num_joints = msg->num_joints;
        memcpy(m->position, msg->position, sizeof(double) * (size_t)msg->num_joints);
    }
    g->n++;
}

static int setup(void **state)
{
    (void)state;
    test_lcm_url(7797, LCM_URL, sizeof LCM_URL);
    int fd = mkstemp(log_path);
    if (fd < 0)
        return -1;
    close(fd);
    const pid_t parent = getpid();
    pid_t pid = fork();
    if (pid == 0) {
        test_die_with_parent(parent);
        execl(SIM, SIM, "--candump", log_path, "--seed", "3", "--joint-noise", "0", "--rate", "250",
              "--duration", "1", "--quiet", (char *)NULL);
        _exit(127);
    }
    int st;
    waitpid(pid, &st, 0);
    if (!WIFEXITED(st) || WEXITSTATUS(st) != 0)
        return -1;
    simcell_config cfg;
    simcell_config_default(&cfg);
    cfg.seed = 3;
    cfg.joint_noise_deg = 0;
    char err[256];
    return simcell_create(&cfg, &cell, err, sizeof err);
}

static int teardown(void **state)
{
    (void)state;
    unlink(log_path);
    simcell_destroy(cell);
    return 0;
}

/* Runs the bridge with args; returns its exit status; stdout lines in out (NUL-separated per
 * line, '\n' kept), stderr into errbuf; LCM messages into g. */
static int run_bridge(const char *const *args, char *out, size_t out_len, char *errbuf,
                      size_t err_len, got *g)
{
    lcm_t *lcm = lcm_create(LCM_URL);
    assert_non_null(lcm);
    axyb_joint_state_t_subscription_t *sub =
        axyb_joint_state_t_subscribe(lcm, "AXYB_JOINTS", on_joints, g);
    int po[2], pe[2];
    assert_int_equal(pipe(po), 0);
    assert_int_equal(pipe(pe), 0);
    const pid_t parent = getpid();
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        test_die_with_parent(parent);
        dup2(po[1], 1);
        dup2(pe[1], 2);
        close(po[0]);
        close(pe[0]);
        const char *argv[32] = {BRIDGE};
        int n = 1;
        for (; args[n - 1] != NULL && n < 31; n++)
            argv[n] = args[n - 1];
        argv[n] = NULL;
        execv(BRIDGE, (char *const *)argv);
        _exit(127);
    }
    close(po[1]);
    close(pe[1]);
    size_t no = 0, ne = 0;
    int open_o = 1, open_e = 1;
    int64_t deadline = 0;
    for (int spins = 0; (open_o || open_e) && spins < 2000; spins++) {
        struct pollfd p[3] = {{.fd = open_o ? po[0] : -1, .events = POLLIN},
                              {.fd = open_e ? pe[0] : -1, .events = POLLIN},
                              {.fd = lcm_get_fileno(lcm), .events = POLLIN}};
        if (poll(p, 3, 10) <= 0)
            continue;
        if (p[0].revents) {
            ssize_t r = read(po[0], out + no, out_len - 1 - no);
            if (r <= 0)
                open_o = 0;
            else
                no += (size_t)r;
        }
        if (p[1].revents) {
            ssize_t r = read(pe[0], errbuf + ne, err_len - 1 - ne);
            if (r <= 0)
                open_e = 0;
            else
                ne += (size_t)r;
        }
        if (p[2].revents)
            lcm_handle(lcm);
    }
    (void)deadline;
    out[no] = '\0';
    errbuf[ne] = '\0';
    /* messages still in flight on loopback */
    for (int k = 0; k < 20; k++) {
        struct pollfd p = {.fd = lcm_get_fileno(lcm), .events = POLLIN};
        if (poll(&p, 1, 20) > 0)
            lcm_handle(lcm);
    }
    close(po[0]);
    close(pe[0]);
    int st;
    assert_int_equal(waitpid(pid, &st, 0), pid);
    axyb_joint_state_t_unsubscribe(lcm, sub);
    lcm_destroy(lcm);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

static void check_json_lines(const char *out, int want)
{
    int k = 0;
    for (const char *line = out; *line; k++) {
        const char *nl = strchr(line, '\n');
        assert_non_null(nl);
        json_error_t je;
        json_t *o = json_loadb(line, (size_t)(nl - line), 0, &je);
        if (o == NULL)
            print_error("line %d: %s: %.*s\n", k + 1, je.text, (int)(nl - line), line);
        assert_non_null(o);
        json_t *pos = json_object_get(o, "position");
        assert_true(json_is_array(pos));
        double q[SAMPLE_MAX_JOINTS];
        int n;
        simcell_joints_true(cell, k / 250.0, q, &n);
        assert_int_equal(json_array_size(pos), n);
        assert_int_equal(json_integer_value(json_object_get(o, "num_joints")), n);
        assert_true(json_integer_value(json_object_get(o, "utime")) ==
                    1700000000000000LL + k * 4000);
        for (int j = 0; j < n; j++)
            assert_near(json_number_value(json_array_get(pos, (size_t)j)), q[j], QUANT + 1e-9);
        json_decref(o);
        line = nl + 1;
    }
    assert_int_equal(k, want);
}

static got G;

static void test_bridge_opts(void **state)
{
    (void)state;
    char opt[128];
    snprintf(opt, sizeof opt, "candump=%s", log_path);
    static char out[65536], err[8192];
    memset(&G, 0, sizeof G);
    int rc = run_bridge((const char *[]){"canopen", "--opt", opt, "--opt", "candump_pace=fast",
                                         "--opt", "robot_id=cell7", "--json", "--count", "5",
                                         "--lcm-url", LCM_URL, NULL},
                        out, sizeof out, err, sizeof err, &G);
    if (rc != 0)
        print_error("bridge exit %d, stderr: %s\n", rc, err);
    assert_int_equal(rc, 0);
    check_json_lines(out, 5);
    /* the same samples went out on LCM */
    assert_int_equal(G.n, 5);
    double q[SAMPLE_MAX_JOINTS];
    int n;
    for (int k = 0; k < 5; k++) {
        simcell_joints_true(cell, k / 250.0, q, &n);
        assert_string_equal(G.msg[k].robot_id, "cell7");
        assert_int_equal(G.msg[k].num_joints, n);
        assert_true(G.msg[k].utime == 1700000000000000LL + k * 4000);
        for (int j = 0; j < n; j++)
            assert_near(G.msg[k].position[j], q[j], QUANT + 1e-9);
    }
}

static void test_bridge_config_section(void **state)
{
    (void)state;
    char ini[] = "/tmp/axyb-bridge-ini-XXXXXX";
    int fd = mkstemp(ini);
    assert_true(fd >= 0);
    FILE *fp = fdopen(fd, "w");
    fprintf(fp,
            "[joints]\n"
            "source = canopen\n"
            "candump = %s\n"
            "candump_pace = fast\n"
            "joints = 6\n"
            "joint3 = node=3 pdo=1 byte=0 counts_per_rev=1048576 sign=+1\n",
            log_path);
    fclose(fp);
    static char out[65536], err[8192];
    memset(&G, 0, sizeof G);
    int rc = run_bridge((const char *[]){"canopen", "--config", ini, "--section", "joints",
                                         "--json", "--count", "3", "--lcm-url", LCM_URL, NULL},
                        out, sizeof out, err, sizeof err, &G);
    if (rc != 0)
        print_error("bridge exit %d, stderr: %s\n", rc, err);
    assert_int_equal(rc, 0);
    check_json_lines(out, 3);
    assert_int_equal(G.n, 3);

    /* a bad key in the section: the bridge fails naming the file's line */
    fp = fopen(ini, "a");
    fprintf(fp, "jitter = 3\n");
    fclose(fp);
    memset(&G, 0, sizeof G);
    rc = run_bridge((const char *[]){"canopen", "--config", ini, "--section", "joints", "--json",
                                     "--count", "3", "--lcm-url", LCM_URL, NULL},
                    out, sizeof out, err, sizeof err, &G);
    assert_int_equal(rc, 1);
    if (strstr(err, "line 7: jitter: unknown option") == NULL)
        print_error("stderr: %s\n", err);
    assert_non_null(strstr(err, "line 7: jitter: unknown option"));
    unlink(ini);
}

/* A candump log that ends: the bridge stops by itself, exit 0 without --count and 1 when the
 * log holds fewer samples than --count asked for. */
static void test_bridge_input_ends(void **state)
{
    (void)state;
    char opt[128];
    snprintf(opt, sizeof opt, "candump=%s", log_path);
    static char out[262144], err[8192];
    memset(&G, 0, sizeof G);
    int rc = run_bridge((const char *[]){"canopen", "--opt", opt, "--opt", "candump_pace=fast",
                                         "--json", "--lcm-url", LCM_URL, NULL},
                        out, sizeof out, err, sizeof err, &G);
    if (rc != 0)
        print_error("bridge exit %d, stderr: %s\n", rc, err);
    assert_int_equal(rc, 0);
    assert_non_null(strstr(err, "input ended after"));
    int lines = 0;
    for (const char *p = out; (p = strchr(p, '\n')) != NULL; p++)
        lines++;
    assert_true(lines >= 240 && lines <= 260); /* 1 s at 250 Hz */

    memset(&G, 0, sizeof G);
    rc = run_bridge((const char *[]){"canopen", "--opt", opt, "--opt", "candump_pace=fast",
                                     "--count", "100000", "--lcm-url", LCM_URL, NULL},
                    out, sizeof out, err, sizeof err, &G);
    assert_int_equal(rc, 1);
    assert_non_null(strstr(err, "input ended after"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bridge_opts),
        cmocka_unit_test(test_bridge_input_ends),
        cmocka_unit_test(test_bridge_config_section),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
