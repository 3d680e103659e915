/* axybd --check-config runs every check the daemon runs at start short of opening devices: for
 * each config below the daemon refuses to start, and --check-config must say so first, with
 * FILE:LINE: problem (it printed "ok" to all of them before). The daemon's own messages name
 * the file too. A FIFO or a device given as the config must not hang either. Real binary. */
#include <fcntl.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "test_spawn.h"

#define AXYBD AXYB_BINARY_DIR "/daemon/axybd"

static char dir[64];

/* Runs axybd with args, stdout and stderr into out; returns the exit code, or -1 when it had to
 * be killed after timeout_s (it hung). */
static int run(const char *mode, const char *conf, char *out, size_t out_len, double timeout_s)
{
    char log[128];
    snprintf(log, sizeof log, "%s/out.txt", dir);
    const pid_t parent = getpid();
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        test_die_with_parent(parent);
        int fd = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd < 0)
            _exit(126);
        dup2(fd, 1);
        dup2(fd, 2);
        close(fd);
        unsetenv("STATE_DIRECTORY");
        execl(AXYBD, "axybd", mode, conf, (char *)NULL);
        _exit(127);
    }
    int st = 0, rc = -1;
    struct timespec t0, t;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (;;) {
        if (waitpid(pid, &st, WNOHANG) == pid) {
            rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
            break;
        }
        clock_gettime(CLOCK_MONOTONIC, &t);
        if ((double)(t.tv_sec - t0.tv_sec) + (t.tv_nsec - t0.tv_nsec) / 1e9 > timeout_s) {
            kill(pid, SIGKILL);
            waitpid(pid, &st, 0);
            break;
        }
        usleep(10000);
    }
    FILE *f = fopen(log, "r");
    assert_non_null(f);
    size_t n = fread(out, 1, out_len - 1, f);
    out[n] = '\0';
    fclose(f);
    return rc;
}

static void write_conf(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

/* Both --check-config and the daemon itself reject text with FILE:LINE: want. */
static void expect_refused(const char *text, int line, const char *want)
{
    char conf[128], loc[192], out[8192];
    snprintf(conf, sizeof conf, "%s/bad.conf", dir);
    write_conf(conf, text);
    snprintf(loc, sizeof loc, "%s:%d: ", conf, line);

    int rc = run("--check-config", conf, out, sizeof out, 10);
    print_message("--check-config: %s", out);
    assert_int_equal(rc, 2);
    assert_null(strstr(out, "ok\n"));
    char *at = strstr(out, loc);
    if (at == NULL || strstr(at, want) == NULL)
        fail_msg("expected '%s%s' in: %s", loc, want, out);

    rc = run("--config", conf, out, sizeof out, 10);
    assert_int_not_equal(rc, 0);
    assert_true(rc > 0); /* exited by itself, did not hang */
    at = strstr(out, loc);
    if (at == NULL || strstr(at, want) == NULL)
        fail_msg("the daemon's own message lacks '%s%s': %s", loc, want, out);
}

static void test_configs_the_daemon_refuses(void **state)
{
    (void)state;
    char text[512];
    expect_refused("[lcm]\nurl = nonsense://foo\n", 2, "url: 'nonsense://foo' is not an LCM URL");
    expect_refused("[lcm]\nurl = udpm\n", 2, "is not an LCM URL");
    expect_refused("[tracker]\nsource = ndi\n", 2, "[tracker] ndi: option 'device' is required");
    expect_refused("[tracker]\nsource = ndi\ndevice = /dev/ttyUSB0\nbaud = 12\n", 4,
                   "[tracker] ndi: baud = '12'");
    expect_refused("[tracker]\nsource = ndi\ndevice = /dev/ttyUSB0\ncolour = red\n", 4,
                   "unknown ndi option 'colour'");
    expect_refused("[joints]\nsource = canopen\n", 2, "[joints] canopen: no input");
    expect_refused("[state]\ndirectory = relative/state\n", 2,
                   "directory: 'relative/state' is a relative path");
    snprintf(text, sizeof text, "[state]\ndirectory = %s/no/such/state\n", dir);
    expect_refused(text, 2, "does not exist and neither does its parent");
    snprintf(text, sizeof text, "[state]\ndirectory = %s/bad.conf\n", dir);
    expect_refused(text, 2, "exists and is not a directory");
}

/* [guidance] candidates: a bad candidates file is refused by --check-config and by the start,
 * with the config's FILE:LINE and the candidates file's own. (config_load reads the file;
 * --check-config also runs guidance_configure as the start does, for what only it checks.) */
static void test_guidance_candidates_checked(void **state)
{
    (void)state;
    char cand[128], text[512], want[192];
    snprintf(cand, sizeof cand, "%s/cand.csv", dir);
    write_conf(cand, "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n0,0,x,0,0,0\n");
    snprintf(text, sizeof text, "[guidance]\nenabled = true\ncandidates = %s\n", cand);
    snprintf(want, sizeof want, "candidates: %s:3: q3: 'x' is not a number", cand);
    expect_refused(text, 3, want);
}

/* model_file = /etc/passwd: the file and line are named, none of its content is echoed. */
static void test_model_file_not_echoed(void **state)
{
    (void)state;
    char conf[128], out[8192];
    snprintf(conf, sizeof conf, "%s/passwd.conf", dir);
    write_conf(conf, "[robot]\nmodel_file = /etc/passwd\n");
    assert_int_equal(run("--check-config", conf, out, sizeof out, 10), 2);
    print_message("%s", out);
    char want[192];
    snprintf(want, sizeof want, "%s:2: model_file: /etc/passwd:1: not a model file", conf);
    assert_non_null(strstr(out, want));
    assert_null(strstr(out, "root"));
}

static void test_fifo_and_device_do_not_hang(void **state)
{
    (void)state;
    char fifo[128], out[8192];
    snprintf(fifo, sizeof fifo, "%s/fifo.conf", dir);
    assert_int_equal(mkfifo(fifo, 0600), 0);
    assert_int_equal(run("--check-config", fifo, out, sizeof out, 5), 2);
    assert_non_null(strstr(out, "not a regular file"));
    assert_int_equal(run("--check-config", "/dev/zero", out, sizeof out, 5), 2);
    assert_non_null(strstr(out, "/dev/zero: not a regular file"));
    assert_int_equal(run("--config", fifo, out, sizeof out, 5), 2);
    assert_non_null(strstr(out, "not a regular file"));
}

static void test_good_config_ok(void **state)
{
    (void)state;
    char conf[128], text[512], out[8192];
    snprintf(conf, sizeof conf, "%s/good.conf", dir);
    snprintf(text, sizeof text,
             "[lcm]\nurl = udpm://239.255.76.67:7951?ttl=0\n[state]\ndirectory = %s/state\n", dir);
    write_conf(conf, text);
    assert_int_equal(run("--check-config", conf, out, sizeof out, 10), 0);
    assert_string_equal(out, "ok\n");
}

static int setup(void **state)
{
    (void)state;
    strcpy(dir, "/tmp/axybd-check-XXXXXX");
    return mkdtemp(dir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_configs_the_daemon_refuses),
        cmocka_unit_test(test_model_file_not_echoed),
        cmocka_unit_test(test_guidance_candidates_checked),
        cmocka_unit_test(test_fifo_and_device_do_not_hang),
        cmocka_unit_test(test_good_config_ok),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
