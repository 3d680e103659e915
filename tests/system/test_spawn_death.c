/* The system tests' children die with the test (tests/test_spawn.h): a test process killed while
 * axyb-sim-cell runs (CTest's timeout, a crash, kill -9) must not leave the simulator running
 * and holding its port. A stand-in for the test, forked here, starts the real simulator with
 * sys_spawn and is killed with SIGKILL - no cleanup of its own runs; the simulator must be gone
 * within seconds. And a program that cannot be executed is reported by sys_spawn, as
 * posix_spawn reported it. */
#include <errno.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "syshelp.h"

/* 1 while pid is a live process (a zombie no one reaps yet counts as gone: it runs no more). */
static int alive(pid_t pid)
{
    char path[64], buf[512];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return 0;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    const char *paren = strrchr(buf, ')'); /* "pid (comm) S ...": comm may hold spaces */
    return paren != NULL && paren[1] == ' ' && paren[2] != 'Z' && paren[2] != 'X';
}

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec / 1e9;
}

static void test_child_dies_with_the_test(void **state)
{
    (void)state;
    char dir[600], url[128], log[700];
    sys_tmpdir("spawn_death", dir, sizeof dir);
    sys_url(7772, url, sizeof url);
    snprintf(log, sizeof log, "%s/sim.log", dir);
    int p[2];
    assert_int_equal(pipe(p), 0);
    pid_t test = fork();
    assert_true(test >= 0);
    if (test == 0) {
        close(p[0]);
        char *argv[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell", "--lcm-url", url, "--quiet",
                        NULL};
        pid_t sim = sys_spawn(argv, log, NULL);
        if (write(p[1], &sim, sizeof sim) != (ssize_t)sizeof sim)
            _exit(1);
        for (;;)
            pause(); /* killed below */
    }
    close(p[1]);
    pid_t sim = -1;
    assert_int_equal(read(p[0], &sim, sizeof sim), (ssize_t)sizeof sim);
    close(p[0]);
    assert_true(sim > 0);
    /* It runs (publishing) until its test dies. */
    double t0 = mono();
    while (mono() - t0 < 0.5)
        usleep(20000);
    assert_true(alive(sim));
    assert_int_equal(kill(test, SIGKILL), 0);
    int st;
    assert_int_equal(waitpid(test, &st, 0), test);
    t0 = mono();
    while (alive(sim) && mono() - t0 < 10.0)
        usleep(10000);
    int gone = !alive(sim);
    printf("simulator %d %s %.2f s after its test was killed\n", (int)sim,
           gone ? "gone" : "still running", mono() - t0);
    if (!gone)
        kill(sim, SIGKILL); /* not to leave it behind when the assertion fails */
    assert_true(gone);
}

static void test_exec_failure_reported(void **state)
{
    (void)state;
    char dir[600], log[700];
    sys_tmpdir("spawn_exec_failure", dir, sizeof dir);
    snprintf(log, sizeof log, "%s/none.log", dir);
    char *argv[] = {AXYB_BINARY_DIR "/no/such/program", NULL};
    assert_int_equal(sys_spawn(argv, log, NULL), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_child_dies_with_the_test),
        cmocka_unit_test(test_exec_failure_reported),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
