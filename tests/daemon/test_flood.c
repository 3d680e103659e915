/* Floods on both input channels, starting while axybd's loop is stalled for 4 s
 * (AXYBD_DEBUG_STALL_MS + SIGUSR1, standing in for a slow fsync): its peak RSS (VmHWM) stays
 * within 64 MB, the oversize messages and the full input buffer are counted in its status, and
 * it collects pairs normally afterwards.
 *  - 1 MB messages on the tracker channel and valid-size (3000-byte) garbage on the joints
 *    channel: before the bound (LCM queues of 10 000 messages per channel) the 1 MB flood took
 *    it to gigabytes; the garbage fills the input buffer ([lcm] input_buffer_bytes) during the
 *    stall, which must be counted (queue_full), not grow.
 *  - 8 MiB messages (128 datagrams each) on both: liblcm's own receive path reassembles each
 *    whole before any handler sees it (86 MB peak with queues of 20); axybd's receiver drops
 *    them at their first datagram.
 * Real axybd, real flooding processes, real LCM on loopback. */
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

#include "test_spawn.h"

#include "harness.h"

#define PORT      7954
#define PORT_8MIB 7964
#define BOUND_KB  (64 * 1024)

#if defined(__SANITIZE_ADDRESS__)
#define SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SANITIZED 1
#endif
#endif
#ifndef SANITIZED
#define SANITIZED 0
#endif

/* The harness lives here so that the teardown stops axybd (and removes the directory) even
 * when an assertion ended the test early: an orphaned axybd would hold ctest's output pipe. */
static harness h;
static int h_live;

static int stop_daemon(void **state)
{
    (void)state;
    if (h_live)
        h_cleanup(&h);
    h_live = 0;
    return 0;
}

static long vm_kb(pid_t pid, const char *key)
{
    char path[64], line[256];
    snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return -1;
    long kb = -1;
    size_t n = strlen(key);
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, key, n) == 0) {
            kb = strtol(line + n, NULL, 10);
            break;
        }
    }
    fclose(f);
    return kb;
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec / 1e9;
}

/* A separate process publishing size-byte messages on channel as fast as it can for seconds. */
static pid_t flooder(const char *url, const char *channel, size_t size, double seconds)
{
    const pid_t parent = getpid();
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid > 0)
        return pid;
    test_die_with_parent(parent);
    lcm_t *lcm = lcm_create(url);
    char *buf = malloc(size);
    if (lcm == NULL || buf == NULL)
        _exit(1);
    for (size_t i = 0; i < size; i++)
        buf[i] = (char)(i * 131 + 7);
    long sent = 0;
    double end = mono_s() + seconds;
    while (mono_s() < end) {
        if (lcm_publish(lcm, channel, buf, (unsigned)size) == 0)
            sent++;
    }
    fprintf(stderr, "flooder %s: %ld messages of %zu bytes in %.1f s\n", channel, sent, size,
            seconds);
    free(buf);
    lcm_destroy(lcm);
    _exit(sent > 0 ? 0 : 1);
}

/* sizes[0] on AXYB_TRACKER, sizes[1] on AXYB_JOINTS, for seconds, starting 0.1 s into a 4 s
 * stall. */
static void flood_stalled(int port, const size_t sizes[2], double seconds, int expect_buffer_full)
{
    h_init(&h, port, NULL);
    h_live = 1;
    const char *env[] = {"AXYBD_DEBUG_STALL_MS=4000", NULL};
    h_spawn(&h, env);
    assert_int_equal(h_wait_status(&h, 5000), 0);
    long before = vm_kb(h.pid, "VmHWM:");
    print_message("axybd VmHWM before the flood: %ld kB\n", before);

    assert_int_equal(kill(h.pid, SIGUSR1), 0);
    usleep(100000);
    pid_t f1 = flooder(h.url, "AXYB_TRACKER", sizes[0], seconds);
    pid_t f2 = flooder(h.url, "AXYB_JOINTS", sizes[1], seconds);
    int st1, st2;
    assert_int_equal(waitpid(f1, &st1, 0), f1);
    assert_int_equal(waitpid(f2, &st2, 0), f2);
    assert_true(WIFEXITED(st1) && WEXITSTATUS(st1) == 0);
    assert_true(WIFEXITED(st2) && WEXITSTATUS(st2) == 0);

    /* Alive, out of the stall, and it says what happened. */
    assert_int_equal(h_wait_status(&h, 5000), 0);
    assert_int_equal(h_wait_status(&h, 3000), 0);
    long hwm = vm_kb(h.pid, "VmHWM:"), rss = vm_kb(h.pid, "VmRSS:");
    print_message("axybd after the flood: VmHWM %ld kB, VmRSS %ld kB; oversize %lld, queue "
                  "full %lld, undecodable %lld\n",
                  hwm, rss, (long long)h.status->oversize_messages, (long long)h.status->queue_full,
                  (long long)h.status->undecodable_messages);
    assert_true(hwm > 0);
    if (!SANITIZED && hwm > BOUND_KB)
        fail_msg("peak RSS %ld kB over the %d kB bound (see %s)", hwm, BOUND_KB, h.log);
    assert_true(h.status->oversize_messages > 0);
    if (expect_buffer_full) {
        /* the garbage filled the buffer during the stall; what was queued was then decoded */
        assert_true(h.status->queue_full > 0);
        assert_true(h.status->undecodable_messages > 0);
    }
    const char *le = h.status->last_error;
    if (strstr(le, "oversize message") == NULL && strstr(le, "input buffer full") == NULL &&
        strstr(le, "socket buffer full") == NULL)
        fail_msg("last_error does not say what was dropped: '%s'", le);

    /* And it works normally afterwards. */
    h_pump(&h, 500);
    for (int k = 0; k < 4; k++)
        h_station(&h, k, 0.6, 0.3, 200);
    if (h_wait_pairs(&h, 3, 5000) != 0)
        fail_msg("no pairs after the flood (see %s)", h.log);
    int stop = h_stop(&h, SIGTERM);
    assert_true(WIFEXITED(stop) && WEXITSTATUS(stop) == 0);
}

static void test_flood_1mb_with_stalled_loop(void **state)
{
    (void)state;
    const size_t sizes[2] = {1 << 20, 3000};
    flood_stalled(PORT, sizes, 5.0, 1);
}

static void test_flood_8mib_with_stalled_loop(void **state)
{
    (void)state;
    const size_t sizes[2] = {8 << 20, 8 << 20};
    flood_stalled(PORT_8MIB, sizes, 5.0, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_flood_1mb_with_stalled_loop, stop_daemon),
        cmocka_unit_test_teardown(test_flood_8mib_with_stalled_loop, stop_daemon),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
