/* axybd benchmark (figures, not a test). Spawns the real axybd on its own loopback LCM port and
 * publishes synthetic puma560 joint states and exact tracker poses itself.
 *
 *  1. CPU: 1 kHz tracker + 1 kHz joints in real time for --seconds (stations of 1.5 s dwell,
 *     0.5 s motion); CPU from /proc/PID/stat (utime + stime) over the run.
 *  2. Latency: from the moment the sample completing a station window is published to the
 *     arrival of the calibration it triggers (default method auto).
 *  3. Throughput: bursts at increasing rates; ingested count from the daemon's status (rate x
 *     interval), compared with what was sent; and exactly, from the totals axybd logs when its
 *     LCM link closes (a SIGHUP after each burst closes and reopens it; "n/a" for a daemon
 *     that logs no totals). The status figure is approximate: a status the benchmark's own
 *     LCM queue lost while it was publishing merges two intervals.
 *  4. Peak RSS: VmHWM from /proc/PID/status at the end.
 *
 * Usage: bench_daemon [--seconds S] [--port P] [--axybd PATH] [--recv-buf BYTES]
 *                     [--batch-ms MS] [--bare] [--cpu-only] [--key-file F] [--stall-ms MS]
 * --recv-buf appends LCM's recv_buf_size=BYTES to the daemon's URL (SO_RCVBUF; the kernel caps it
 * at net.core.rmem_max). --batch-ms sets the daemon's [lcm] batch_ms. --bare runs, instead of
 * axybd, a subscriber that does nothing per message (this program in its --subscriber role: the
 * same two channels, lcm_handle until the queue is empty, then with --batch-ms a sleep of that
 * long), and measures only the CPU phase: the floor that LCM itself costs at these rates.
 * --cpu-only skips the throughput bursts (quicker comparisons). --key-file F signs every message
 * with the key in F and gives axybd the same [lcm] key_file, so it checks every MAC (the cost of
 * authenticated inputs); it also times the check alone in this process (ns per message).
 * --stall-ms MS stalls the daemon's loop for MS 0.5 s into each throughput burst
 * (AXYBD_DEBUG_STALL_MS + SIGUSR1, standing in for a slow fsync): what a stall costs in input. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <poll.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "axyb/axyb.h"
#include "axyb_auth.h"
#include "axyb_calibration_t.h"
#include "axyb_daemon_status_t.h"
#include "axyb_joint_state_t.h"
#include "axyb_tracker_pose_t.h"

#define SETTLE 1.0

typedef struct bench {
    lcm_t *lcm;
    pid_t pid;
    axyb_robot_model model;
    axyb_transform base, tool;
    /* latency */
    double pending_pub; /* mono s when the completing sample went out; <0 none */
    double lat[64];
    int n_lat;
    int calibrations;
    /* status integration */
    int64_t last_status_utime;
    double ingested;
    int status_pairs;
    long long unauthenticated; /* from the daemon's status */
    int sign;                  /* --key-file */
    axyb_auth_key key;
} bench;

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int64_t real_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static void on_cal(const lcm_recv_buf_t *rb, const char *ch, const axyb_calibration_t *m,
                   void *user)
{
    (void)rb;
    (void)ch;
    bench *b = user;
    b->calibrations++;
    if (b->pending_pub >= 0 && m->status == AXYB_CALIBRATION_T_STATUS_OK && b->n_lat < 64) {
        b->lat[b->n_lat++] = (mono() - b->pending_pub) * 1e3;
        b->pending_pub = -1;
    }
}

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const axyb_daemon_status_t *m,
                      void *user)
{
    (void)rb;
    (void)ch;
    bench *b = user;
    if (b->last_status_utime > 0)
        b->ingested +=
            (m->tracker_rate_hz + m->joints_rate_hz) * (m->utime - b->last_status_utime) / 1e6;
    b->last_status_utime = m->utime;
    b->status_pairs = m->pairs;
    b->unauthenticated = m->unauthenticated_messages;
}

static void station_q(int k, double q[6])
{
    const double deg = M_PI / 180;
    q[0] = (10 + 25 * k) * deg;
    q[1] = (-30 + 12 * ((k * 7) % 5)) * deg;
    q[2] = (20 + 15 * ((k * 3) % 4)) * deg;
    q[3] = (40 * sin(k + 1.0)) * deg;
    q[4] = (30 + 20 * cos(2.0 * k)) * deg;
    q[5] = (60 * sin(0.7 * k)) * deg;
}

static void publish(bench *b, const double q[6], int64_t utime)
{
    axyb_joint_state_t js = {
        .utime = utime, .robot_id = (char *)"bench", .num_joints = 6, .position = (double *)q};
    if (b->sign)
        axyb_auth_sign_joints(&b->key, &js);
    axyb_joint_state_t_publish(b->lcm, "AXYB_JOINTS", &js);
    axyb_transform B, A;
    axyb_error e;
    axyb_fk(&b->model, q, 6, &B, &e);
    axyb_transform_compose(&b->base, &B, &A);
    axyb_transform_compose(&A, &b->tool, &A);
    axyb_quat qa;
    axyb_quat_from_matrix(A.R, &qa);
    axyb_tracker_pose_t tp = {.utime = utime,
                              .tracker_id = (char *)"bench",
                              .target_id = (char *)"tool",
                              .frame = -1,
                              .error_rms = -1,
                              .visible = 1};
    memcpy(tp.position, A.t, sizeof A.t);
    tp.orientation[0] = qa.w;
    tp.orientation[1] = qa.x;
    tp.orientation[2] = qa.y;
    tp.orientation[3] = qa.z;
    if (b->sign)
        axyb_auth_sign_tracker(&b->key, &tp);
    axyb_tracker_pose_t_publish(b->lcm, "AXYB_TRACKER", &tp);
}

static void pump_until(bench *b, double until)
{
    for (;;) {
        double left = until - mono();
        if (left <= 0)
            return;
        int ms = (int)(left * 1000);
        lcm_handle_timeout(b->lcm, ms > 0 ? ms : 0);
        if (ms == 0)
            return;
    }
}

static double proc_cpu_s(pid_t pid)
{
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return -1;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    char *p = strrchr(buf, ')');
    unsigned long ut = 0, st = 0;
    /* fields after ')': state(3) ... utime(14) stime(15) */
    if (p == NULL ||
        sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &ut, &st) != 2)
        return -1;
    return (double)(ut + st) / sysconf(_SC_CLK_TCK);
}

/* CPU seconds of each thread (the main loop, LCM's receive thread), for the split: the
 * scheduler's exact run time (schedstat, ns) rather than utime+stime, which are sampled at
 * clock ticks (10 ms) and too coarse for a thread that runs a few microseconds at a time. */
static int thread_cpu(pid_t pid, double *cpu, int max)
{
    char path[96];
    int n = 0;
    for (int tid = pid; tid < pid + 64 && n < max; tid++) {
        snprintf(path, sizeof path, "/proc/%d/task/%d/schedstat", (int)pid, tid);
        FILE *f = fopen(path, "r");
        if (f == NULL)
            continue;
        unsigned long long ns = 0;
        if (fscanf(f, "%llu", &ns) == 1)
            cpu[n++] = ns * 1e-9;
        fclose(f);
    }
    return n;
}

static long proc_kb(pid_t pid, const char *key)
{
    char path[64], line[256];
    snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    FILE *f = fopen(path, "r");
    long v = -1;
    while (f && fgets(line, sizeof line, f))
        if (strncmp(line, key, strlen(key)) == 0)
            v = strtol(line + strlen(key), NULL, 10);
    if (f)
        fclose(f);
    return v;
}

/* The totals of the last "inputs: N tracker and M joint samples valid" line of axybd's log, and
 * how many such lines there are (0: none, e.g. a daemon that does not log them). */
static int log_totals(const char *path, long long *taken)
{
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return 0;
    char line[1024];
    int n = 0;
    while (fgets(line, sizeof line, f)) {
        const char *p = strstr(line, "inputs: ");
        long long t, j;
        if (p && sscanf(p, "inputs: %lld tracker and %lld joint samples valid", &t, &j) == 2) {
            *taken = t + j;
            n++;
        }
    }
    fclose(f);
    return n;
}

/* SIGHUP: axybd logs the totals since the last reload (its link closes and reopens). The
 * number taken since then, or -1 when the daemon logs none. */
static long long reload_totals(bench *b, const char *logp)
{
    long long taken = -1;
    int before = log_totals(logp, &taken);
    kill(b->pid, SIGHUP);
    for (int i = 0; i < 40; i++) {
        pump_until(b, mono() + 0.05);
        if (log_totals(logp, &taken) > before)
            return taken;
    }
    return -1;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void on_nothing(const lcm_recv_buf_t *rb, const char *ch, void *user)
{
    (void)rb;
    (void)ch;
    (*(long *)user)++;
}

/* --subscriber URL BATCH_MS: the bare LCM subscriber (runs until killed). */
static int bare_subscriber(const char *url, int batch_ms)
{
    lcm_t *lcm = lcm_create(url);
    if (lcm == NULL)
        return 1;
    long n = 0;
    lcm_subscribe(lcm, "AXYB_TRACKER", on_nothing, &n);
    lcm_subscribe(lcm, "AXYB_JOINTS", on_nothing, &n);
    struct pollfd pfd = {.fd = lcm_get_fileno(lcm), .events = POLLIN};
    for (;;) {
        if (poll(&pfd, 1, -1) < 0 && errno != EINTR)
            return 1;
        while (lcm_handle_timeout(lcm, 0) > 0) {
        }
        if (batch_ms > 0) {
            struct timespec ts = {batch_ms / 1000, (batch_ms % 1000) * 1000000L};
            nanosleep(&ts, NULL);
        }
    }
}

/* The MAC check alone: ns per message over n checks of one signed tracker pose / joint state. */
static void time_verify(bench *b)
{
    double q[6] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
    axyb_joint_state_t js = {
        .utime = real_us(), .robot_id = (char *)"bench", .num_joints = 6, .position = q};
    axyb_tracker_pose_t tp = {.utime = real_us(),
                              .tracker_id = (char *)"bench",
                              .target_id = (char *)"tool",
                              .frame = -1,
                              .orientation = {1, 0, 0, 0},
                              .visible = 1};
    axyb_auth_sign_joints(&b->key, &js);
    axyb_auth_sign_tracker(&b->key, &tp);
    uint8_t jb[512], tb[512];
    int jn = axyb_joint_state_t_encode(jb, 0, sizeof jb, &js);
    int tn = axyb_tracker_pose_t_encode(tb, 0, sizeof tb, &tp);
    const int n = 200000;
    int ok = 0;
    double t0 = mono();
    for (int i = 0; i < n; i++)
        ok += axyb_auth_verify_encoded(&b->key, tb, (size_t)tn) == AXYB_AUTH_OK;
    double t1 = mono();
    for (int i = 0; i < n; i++)
        ok += axyb_auth_verify_encoded(&b->key, jb, (size_t)jn) == AXYB_AUTH_OK;
    double t2 = mono();
    printf("mac: check alone %.0f ns per tracker pose (%d bytes), %.0f ns per joint state (%d "
           "bytes), %d of %d verified; at 1 kHz + 1 kHz: %.3f %% of one core\n",
           (t1 - t0) / n * 1e9, tn, (t2 - t1) / n * 1e9, jn, ok, 2 * n,
           100 * ((t1 - t0) + (t2 - t1)) / n * 1000);
}

int main(int argc, char **argv)
{
    if (argc == 4 && strcmp(argv[1], "--subscriber") == 0)
        return bare_subscriber(argv[2], atoi(argv[3]));
    double seconds = 20;
    int port = 7851;
    const char *axybd = AXYB_BINARY_DIR "/daemon/axybd";
    long recv_buf = 0;
    int batch_ms = -1, bare = 0, cpu_only = 0;
    long stall_ms = 0;
    const char *key_file = NULL;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0) {
            printf(
                "usage: bench_daemon [--seconds S] [--port P] [--axybd PATH] [--recv-buf BYTES]\n"
                "                    [--batch-ms MS] [--bare] [--cpu-only] [--key-file F]\n"
                "                    [--stall-ms MS]\n"
                "CPU at 1 kHz tracker + 1 kHz joints, station-end -> calibration latency,\n"
                "throughput and peak RSS of axybd on its own loopback LCM port.\n"
                "  --bare      a do-nothing LCM subscriber instead of axybd (LCM's own floor)\n"
                "  --cpu-only  skip the throughput bursts\n"
                "  --batch-ms  the daemon's [lcm] batch_ms\n"
                "  --recv-buf  LCM's recv_buf_size for the daemon's URL\n"
                "  --key-file  sign every message with the key in F; axybd checks them\n"
                "  --stall-ms  stall the daemon's loop this long 0.5 s into each burst\n");
            return 0;
        }
        if (strcmp(argv[i], "--bare") == 0) {
            bare = 1;
            continue;
        }
        if (strcmp(argv[i], "--cpu-only") == 0) {
            cpu_only = 1;
            continue;
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "bench_daemon: %s needs a value\n", argv[i]);
            return 2;
        }
        if (strcmp(argv[i], "--batch-ms") == 0)
            batch_ms = atoi(argv[i + 1]);
        else if (strcmp(argv[i], "--seconds") == 0)
            seconds = atof(argv[i + 1]);
        else if (strcmp(argv[i], "--port") == 0)
            port = atoi(argv[i + 1]);
        else if (strcmp(argv[i], "--axybd") == 0)
            axybd = argv[i + 1];
        else if (strcmp(argv[i], "--recv-buf") == 0)
            recv_buf = atol(argv[i + 1]);
        else if (strcmp(argv[i], "--key-file") == 0)
            key_file = argv[i + 1];
        else if (strcmp(argv[i], "--stall-ms") == 0)
            stall_ms = atol(argv[i + 1]);
        else {
            fprintf(stderr, "bench_daemon: unknown option %s\n", argv[i]);
            return 2;
        }
        i++;
    }
    char dir[] = "/tmp/axybd-bench-XXXXXX";
    if (mkdtemp(dir) == NULL)
        return 1;
    char conf[128], url[96], sub_url[160], logp[128];
    snprintf(conf, sizeof conf, "%s/axybd.conf", dir);
    snprintf(logp, sizeof logp, "%s/axybd.log", dir);
    snprintf(url, sizeof url, "udpm://239.255.76.67:%d?ttl=0", port);
    /* The bare subscriber gets the URL axybd would make of it (2 MiB receive buffer). */
    snprintf(sub_url, sizeof sub_url, "%s&recv_buf_size=%ld", url,
             recv_buf > 0 ? recv_buf : 2L << 20);
    FILE *f = fopen(conf, "w");
    if (recv_buf > 0)
        fprintf(f, "[lcm]\nurl = %s&recv_buf_size=%ld\n", url, recv_buf);
    else
        fprintf(f, "[lcm]\nurl = %s\n", url);
    if (batch_ms >= 0)
        fprintf(f, "batch_ms = %d\n", batch_ms);
    if (key_file)
        fprintf(f, "key_file = %s\n", key_file);
    fprintf(f, "[state]\ndirectory = %s/state\n", dir);
    fclose(f);

    bench b;
    memset(&b, 0, sizeof b);
    b.pending_pub = -1;
    if (key_file) {
        char kerr[512];
        if (key_file[0] != '/' || axyb_auth_key_load(key_file, &b.key, kerr, sizeof kerr) != 0) {
            fprintf(stderr, "bench_daemon: --key-file: %s\n",
                    key_file[0] != '/' ? "give an absolute path" : kerr);
            return 2;
        }
        b.sign = 1;
    }
    axyb_error e;
    axyb_model_builtin("puma560", &b.model, &e);
    double wb[3] = {0.1, -0.2, 0.3}, wt[3] = {-0.3, 0.25, 0.4};
    axyb_rotation_exp(wb, b.base.R);
    axyb_rotation_exp(wt, b.tool.R);
    b.base.t[0] = 1500;
    b.base.t[1] = -300;
    b.base.t[2] = 200;
    b.tool.t[0] = 10;
    b.tool.t[1] = -20;
    b.tool.t[2] = 150;
    b.lcm = lcm_create(url);
    axyb_calibration_t_subscribe(b.lcm, "AXYB_CALIBRATION", on_cal, &b);
    axyb_daemon_status_t_subscribe(b.lcm, "AXYB_STATUS", on_status, &b);

    b.pid = fork();
    if (b.pid == 0) {
        int fd = open(logp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(fd, 2);
        if (bare) {
            char ms[16];
            snprintf(ms, sizeof ms, "%d", batch_ms > 0 ? batch_ms : 0);
            execl("/proc/self/exe", "bench_daemon", "--subscriber", sub_url, ms, (char *)NULL);
        }
        char stall_env[64];
        snprintf(stall_env, sizeof stall_env, "AXYBD_DEBUG_STALL_MS=%ld", stall_ms);
        if (stall_ms > 0)
            putenv(stall_env);
        execl(axybd, "axybd", "--config", conf, (char *)NULL);
        _exit(127);
    }
    pump_until(&b, mono() + 1.0);
    int early;
    if (waitpid(b.pid, &early, WNOHANG) == b.pid) {
        fprintf(stderr, "bench_daemon: %s exited at start (status %d); log in %s\n",
                bare ? "the subscriber" : axybd, WIFEXITED(early) ? WEXITSTATUS(early) : -1, logp);
        return 1;
    }

    /* 1 + 2: real time, 1 kHz each, stations. */
    const double rate = 1000, dwell = 1.5, move = 0.5;
    int ticks = (int)(seconds * rate);
    double th0[8] = {0}, th1[8] = {0};
    int nth = thread_cpu(b.pid, th0, 8);
    double cpu0 = proc_cpu_s(b.pid), t0 = mono();
    int per_station = (int)((dwell + move) * rate), n_dwell = (int)(dwell * rate);
    int64_t still_since = 0;
    for (int i = 0; i < ticks; i++) {
        int k = i / per_station, u = i % per_station;
        double qa[6], qb[6], q[6];
        station_q(k, qa);
        station_q(k + 1, qb);
        double fr = u < n_dwell ? 0 : (double)(u - n_dwell + 1) / (per_station - n_dwell);
        for (int j = 0; j < 6; j++)
            q[j] = qa[j] + fr * (qb[j] - qa[j]);
        int64_t ut = real_us();
        /* The still period starts with the motion's last sample (it already equals q_{k+1})
         * or with the first dwell sample; the window ends SETTLE later. */
        if (u == per_station - 1)
            still_since = ut;
        else if (u == 0 && i == 0)
            still_since = ut;
        publish(&b, q, ut);
        if (u >= 1 && u < n_dwell && still_since && ut >= still_since + (int64_t)(SETTLE * 1e6)) {
            b.pending_pub = mono(); /* this sample completes the window */
            still_since = 0;
        }
        pump_until(&b, t0 + (i + 1) / rate);
    }
    double cpu1 = proc_cpu_s(b.pid), t1 = mono();
    thread_cpu(b.pid, th1, 8);
    pump_until(&b, mono() + 1.5);
    double cpu_pct = 100 * (cpu1 - cpu0) / (t1 - t0);
    long rss_cpu_phase = proc_kb(b.pid, "VmHWM:");

    /* 3: throughput bursts (constant pose: the detector still works on every sample). */
    if (bare)
        printf("bare LCM subscriber (no work per message; drain, then sleep %d ms)\n",
               batch_ms > 0 ? batch_ms : 0);
    else if (batch_ms >= 0)
        printf("axybd benchmark (%s, batch_ms = %d)\n", axybd, batch_ms);
    else
        printf("axybd benchmark (%s, batch_ms as configured by default)\n", axybd);
    printf("cpu: %.2f %% of one core at 1 kHz tracker + 1 kHz joints over %.1f s "
           "(%d pairs, %d calibrations)\n",
           cpu_pct, t1 - t0, b.status_pairs, b.calibrations);
    double th_sum = 0;
    for (int i = 0; i < nth; i++) {
        printf("cpu: thread %d (%s): %.2f %% (schedstat)\n", i,
               i == 0 ? "main loop"
               : bare ? "LCM receive"
                      : "input reader",
               100 * (th1[i] - th0[i]) / (t1 - t0));
        th_sum += th1[i] - th0[i];
    }
    printf("cpu: all threads %.2f %% (schedstat)\n", 100 * th_sum / (t1 - t0));
    if (b.sign) {
        printf("mac: every message signed, axybd checking (%lld refused as unauthenticated)\n",
               b.unauthenticated);
        time_verify(&b);
    }
    if (bare) {
        kill(b.pid, SIGTERM);
        waitpid(b.pid, NULL, 0);
        lcm_destroy(b.lcm);
        return 0;
    }
    if (b.n_lat > 0) {
        qsort(b.lat, (size_t)b.n_lat, sizeof b.lat[0], cmp_double);
        printf("latency station end -> calibration received: median %.2f ms, max %.2f ms over %d "
               "solves (method auto)\n",
               b.lat[b.n_lat / 2], b.lat[b.n_lat - 1], b.n_lat);
    }
    const double rates[] = {2000, 10000, 20000, 50000, 100000};
    double best = 0;
    if (!cpu_only)
        reload_totals(&b, logp); /* the counts start afresh for the first burst */
    for (size_t r = 0; r < sizeof rates / sizeof rates[0] && !cpu_only; r++) {
        pump_until(&b, mono() + 1.2);
        double before = b.ingested;
        double q[6];
        station_q(0, q);
        int n = (int)(rates[r] * 2.0 / 2); /* 2 s, two messages per tick */
        double tb = mono();
        /* Paced in 1 ms slices (sleeping, not spinning: the daemon needs the CPU). */
        int per_ms = (int)(rates[r] / 2 / 1000);
        int stalled = stall_ms <= 0;
        for (int i = 0; i < n; i += per_ms) {
            if (!stalled && mono() - tb >= 0.5) {
                kill(b.pid, SIGUSR1);
                stalled = 1;
            }
            for (int j = 0; j < per_ms && i + j < n; j++)
                publish(&b, q, real_us());
            double next = tb + (i + per_ms) * 2.0 / rates[r];
            struct timespec ts = {0, 0};
            double left = next - mono();
            if (left > 0) {
                ts.tv_nsec = (long)(left * 1e9);
                nanosleep(&ts, NULL);
            }
        }
        pump_until(&b, mono() + 2.5); /* two status periods cover the burst */
        double got = b.ingested - before, sent = 2.0 * n;
        long long exact = reload_totals(&b, logp);
        char ex[64] = "n/a";
        if (exact >= 0)
            snprintf(ex, sizeof ex, "%lld (%.2f %%)", exact, 100 * exact / sent);
        printf("throughput: sent %.0f msg/s for 2 s%s: ingested %.0f of %.0f (%.2f %%) by "
               "status; exactly %s\n",
               rates[r], stall_ms > 0 ? ", the loop stalled once" : "", got, sent, 100 * got / sent,
               ex);
        if (exact >= 0)
            got = (double)exact;
        if (got >= 0.999 * sent)
            best = rates[r];
    }
    if (!cpu_only)
        printf("throughput: highest rate ingested without drops: %.0f msg/s\n", best);
    long hwm = proc_kb(b.pid, "VmHWM:");
    printf("peak RSS (VmHWM): %.1f MB (after the 1 kHz phase %.1f MB)\n", hwm / 1024.0,
           rss_cpu_phase / 1024.0);
    kill(b.pid, SIGTERM);
    int st;
    waitpid(b.pid, &st, 0);
    printf("axybd exit status %d; log in %s\n", WIFEXITED(st) ? WEXITSTATUS(st) : -1, logp);
    lcm_destroy(b.lcm);
    return 0;
}
