/* axybd under a flood (figures, not a test): peak RSS (VmHWM) of the real axybd while flooding
 * processes publish oversized messages on its input channels as fast as they can, with its
 * loop stalled for --stall-ms in the middle (AXYBD_DEBUG_STALL_MS + SIGUSR1, standing in for a
 * slow fsync) or not stalled (--stall-ms 0). Prints the messages sent, VmHWM and VmRSS before
 * and after, and the daemon's oversize_messages and queue_full counters. Run it with --size
 * 1048576 and --size 8388608 (the latter fragmented into 128 datagrams per message: liblcm would
 * reassemble each whole; axybd's receiver drops them at their first datagram).
 *
 * Usage: bench_flood [--size BYTES] [--seconds S] [--stall-ms MS] [--stall-first]
 *                    [--channels 1|2] [--queue-capacity N] [--input-buffer BYTES]
 *                    [--port P] [--axybd PATH]
 * --stall-first stalls the loop before the flood starts. --queue-capacity applies to non-udpm
 * URLs only (udpm input goes through the receiver's [lcm] input_buffer_bytes, --input-buffer).
 * Defaults: 1 MiB messages, 6 s, a 4000 ms stall 0.5 s in, both input channels, the daemon's
 * default queue_capacity, port 7958. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "axyb_daemon_status_t.h"

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec / 1e9;
}

static long proc_kb(pid_t pid, const char *key)
{
    char path[64], line[256];
    snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return -1;
    long kb = -1;
    while (fgets(line, sizeof line, f))
        if (strncmp(line, key, strlen(key)) == 0)
            kb = strtol(line + strlen(key), NULL, 10);
    fclose(f);
    return kb;
}

static axyb_daemon_status_t last;
static int have_status;

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const axyb_daemon_status_t *m,
                      void *user)
{
    (void)rb;
    (void)ch;
    (void)user;
    last.pairs = m->pairs;
    last.oversize_messages = m->oversize_messages;
    last.queue_full = m->queue_full;
    have_status++;
}

static void pump(lcm_t *lcm, double seconds)
{
    double end = mono() + seconds;
    while (mono() < end)
        lcm_handle_timeout(lcm, 50);
}

/* Publishes size-byte messages on channel for seconds; writes the count to fd. */
static pid_t flooder(const char *url, const char *channel, size_t size, double seconds, int fd)
{
    pid_t pid = fork();
    if (pid != 0)
        return pid;
    lcm_t *lcm = lcm_create(url);
    char *buf = calloc(1, size);
    if (lcm == NULL || buf == NULL)
        _exit(1);
    long sent = 0;
    double end = mono() + seconds;
    while (mono() < end)
        sent += lcm_publish(lcm, channel, buf, (unsigned)size) == 0;
    if (write(fd, &sent, sizeof sent) != (ssize_t)sizeof sent)
        _exit(1);
    _exit(0);
}

int main(int argc, char **argv)
{
    size_t size = 1 << 20;
    double seconds = 6;
    long stall_ms = 4000;
    int channels = 2, queue = 0, port = 7958, stall_first = 0;
    long input_buffer = 0;
    const char *axybd = AXYB_BINARY_DIR "/daemon/axybd";
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0) {
            printf("usage: bench_flood [--size BYTES] [--seconds S] [--stall-ms MS] "
                   "[--stall-first] [--channels 1|2]\n"
                   "                   [--queue-capacity N] [--input-buffer BYTES] [--port P]\n"
                   "                   [--axybd PATH]\n"
                   "Peak RSS of axybd under a flood of large messages, its loop stalled or "
                   "not.\n");
            return 0;
        }
        if (strcmp(argv[i], "--stall-first") == 0) {
            stall_first = 1;
            continue;
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "bench_flood: %s needs a value\n", argv[i]);
            return 2;
        }
        const char *v = argv[++i];
        if (strcmp(argv[i - 1], "--size") == 0)
            size = (size_t)atol(v);
        else if (strcmp(argv[i - 1], "--seconds") == 0)
            seconds = atof(v);
        else if (strcmp(argv[i - 1], "--stall-ms") == 0)
            stall_ms = atol(v);
        else if (strcmp(argv[i - 1], "--channels") == 0)
            channels = atoi(v) == 1 ? 1 : 2;
        else if (strcmp(argv[i - 1], "--queue-capacity") == 0)
            queue = atoi(v);
        else if (strcmp(argv[i - 1], "--input-buffer") == 0)
            input_buffer = atol(v);
        else if (strcmp(argv[i - 1], "--port") == 0)
            port = atoi(v);
        else if (strcmp(argv[i - 1], "--axybd") == 0)
            axybd = v;
        else {
            fprintf(stderr, "bench_flood: unknown option %s\n", argv[i - 1]);
            return 2;
        }
    }
    char dir[] = "/tmp/axyb-bench-flood-XXXXXX", url[96], conf[128], log[128], extra[128] = "";
    if (mkdtemp(dir) == NULL)
        return 1;
    snprintf(url, sizeof url, "udpm://239.255.76.67:%d?ttl=0", port);
    snprintf(conf, sizeof conf, "%s/axybd.conf", dir);
    snprintf(log, sizeof log, "%s/axybd.log", dir);
    if (queue > 0)
        snprintf(extra, sizeof extra, "queue_capacity = %d\n", queue);
    if (input_buffer > 0)
        snprintf(extra + strlen(extra), sizeof extra - strlen(extra), "input_buffer_bytes = %ld\n",
                 input_buffer);
    FILE *f = fopen(conf, "w");
    if (f == NULL)
        return 1;
    fprintf(f, "[lcm]\nurl = %s\n%s[state]\ndirectory = %s/state\n", url, extra, dir);
    fclose(f);

    lcm_t *lcm = lcm_create(url);
    if (lcm == NULL)
        return 1;
    axyb_daemon_status_t_subscribe(lcm, "AXYB_STATUS", on_status, NULL);
    pid_t pid = fork();
    if (pid == 0) {
        FILE *lf = freopen(log, "w", stderr);
        (void)lf;
        char env[64];
        snprintf(env, sizeof env, "AXYBD_DEBUG_STALL_MS=%ld", stall_ms > 0 ? stall_ms : 1);
        putenv(env);
        execl(axybd, "axybd", "--config", conf, (char *)NULL);
        _exit(127);
    }
    for (int i = 0; i < 100 && !have_status; i++)
        pump(lcm, 0.05);
    if (!have_status) {
        fprintf(stderr, "bench_flood: no status from axybd (see %s)\n", log);
        kill(pid, SIGKILL);
        return 1;
    }
    long hwm0 = proc_kb(pid, "VmHWM:");
    int fds[2];
    if (pipe(fds) != 0)
        return 1;
    pid_t fl[2];
    const char *ch[2] = {"AXYB_TRACKER", "AXYB_JOINTS"};
    if (stall_ms > 0 && stall_first) {
        kill(pid, SIGUSR1);
        usleep(100000);
    }
    for (int c = 0; c < channels; c++)
        fl[c] = flooder(url, ch[c], size, seconds, fds[1]);
    pump(lcm, 0.5);
    if (stall_ms > 0 && !stall_first)
        kill(pid, SIGUSR1);
    long sent = 0;
    for (int c = 0; c < channels; c++) {
        long n = 0;
        waitpid(fl[c], NULL, 0);
        if (read(fds[0], &n, sizeof n) == (ssize_t)sizeof n)
            sent += n;
    }
    int before = have_status;
    for (int i = 0; i < 100 && have_status < before + 2; i++)
        pump(lcm, 0.05);
    long hwm = proc_kb(pid, "VmHWM:"), rss = proc_kb(pid, "VmRSS:");
    printf("flood: %d channel(s), %zu-byte messages, %.1f s, %ld sent (%.0f msg/s, %.2f GB/s); "
           "stall %ld ms%s\n",
           channels, size, seconds, sent, sent / seconds, sent * (double)size / seconds / 1e9,
           stall_ms, stall_first ? " before the flood" : " 0.5 s into it");
    printf("axybd: VmHWM %.1f MB before, peak %.1f MB; VmRSS after %.1f MB; input_buffer_bytes "
           "%ld%s; oversize_messages %lld, queue_full %lld%s\n",
           hwm0 / 1024.0, hwm / 1024.0, rss / 1024.0, input_buffer > 0 ? input_buffer : 4L << 20,
           input_buffer > 0 ? "" : " (default)", (long long)last.oversize_messages,
           (long long)last.queue_full, have_status > before ? "" : " (no status after the flood)");
    kill(pid, SIGTERM);
    waitpid(pid, NULL, 0);
    char cmd[96];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "bench_flood: could not remove %s\n", dir);
    lcm_destroy(lcm);
    return 0;
}
