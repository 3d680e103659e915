/* Benchmark (figures, not a test): CAN frames decoded per second by the CANopen decoder +
 * assembler, candump lines parsed per second, and frames per second through the whole driver
 * from an AF_UNIX SOCK_SEQPACKET socketpair (recvmsg + SO_TIMESTAMP per frame, as on CAN_RAW).
 *
 *   bench_canopen [CYCLES]     (default 200000 cycles of SYNC + 6 TPDOs = 1.4 M frames) */
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "candump.h"
#include "canopen.h"
#include "canopen_assembler.h"
#include "canopen_decode.h"

#define JOINTS  6
#define REPEATS 5

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static void report(const char *what, const char *unit, double *rate, int n)
{
    qsort(rate, (size_t)n, sizeof rate[0], cmp_double);
    printf("%-44s median %12.0f %s   best %12.0f %s   (%d runs)\n", what, rate[n / 2], unit,
           rate[n - 1], unit, n);
}

static void map_init(canopen_map *m)
{
    memset(m, 0, sizeof *m);
    m->num_joints = JOINTS;
    for (int j = 0; j < JOINTS; j++)
        m->joint[j] = (canopen_joint_map){j + 1, 1, 0, 2 * M_PI / 1048576, 1, 0};
    char err[160];
    if (canopen_map_index(m, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        exit(1);
    }
}

static struct can_frame *make_frames(const canopen_map *m, long cycles, size_t *n)
{
    size_t total = (size_t)cycles * (JOINTS + 1);
    struct can_frame *f = calloc(total, sizeof *f);
    if (f == NULL)
        exit(1);
    size_t k = 0;
    for (long c = 0; c < cycles; c++) {
        f[k++].can_id = CANOPEN_SYNC_COB;
        for (int j = 0; j < JOINTS; j++) {
            f[k].can_id = canopen_tpdo_cob(1, j + 1);
            f[k].len = 4;
            canopen_encode_joint(&m->joint[j], sin(c * 1e-3 + j), f[k].data);
            k++;
        }
    }
    *n = total;
    return f;
}

static void bench_decode(const canopen_map *m, const struct can_frame *f, size_t n)
{
    double rate[REPEATS];
    volatile double sink = 0;
    for (int r = 0; r < REPEATS; r++) {
        canopen_asm a;
        canopen_asm_init(&a, JOINTS, 1, 0);
        double t0 = now_s();
        for (size_t k = 0; k < n; k++) {
            canopen_decoded d;
            canopen_decode_frame(m, &f[k], &d);
            int64_t t = (int64_t)k * 100;
            if (d.kind == CANOPEN_FRAME_SYNC) {
                canopen_asm_sync(&a, t);
            } else if (d.kind == CANOPEN_FRAME_TPDO) {
                double pos[SAMPLE_MAX_JOINTS];
                int64_t ut;
                if (canopen_asm_values(&a, t, d.joints, d.value, pos, &ut))
                    sink += pos[0];
            }
        }
        double dt = now_s() - t0;
        if (a.stats.complete != n / (JOINTS + 1)) {
            fprintf(stderr, "decode: %" PRIu64 " samples, expected %zu\n", a.stats.complete,
                    n / (JOINTS + 1));
            exit(1);
        }
        rate[r] = (double)n / dt;
    }
    (void)sink;
    report("decode + assemble (in memory)", "frames/s", rate, REPEATS);
}

static void bench_candump(const struct can_frame *f, size_t n)
{
    /* the text of a candump -L log of the same frames */
    size_t cap = n * 48 + 1, len = 0;
    char *text = malloc(cap);
    size_t *starts = malloc(n * sizeof *starts);
    if (text == NULL || starts == NULL)
        exit(1);
    for (size_t k = 0; k < n; k++) {
        candump_record r;
        memset(&r, 0, sizeof r);
        r.utime = 1700000000000000LL + (int64_t)k * 100;
        strcpy(r.ifname, "can0");
        r.frame = f[k];
        starts[k] = len;
        len += (size_t)candump_format_line(&r, text + len, cap - len);
    }
    double rate[REPEATS], wrate[REPEATS];
    for (int rep = 0; rep < REPEATS; rep++) {
        double t0 = now_s();
        size_t ok = 0;
        for (size_t k = 0; k < n; k++) {
            size_t e = k + 1 < n ? starts[k + 1] : len;
            candump_record r;
            char err[160];
            ok += candump_parse_line(text + starts[k], e - starts[k], &r, err, sizeof err) ==
                  CANDUMP_FRAME;
        }
        double dt = now_s() - t0;
        if (ok != n) {
            fprintf(stderr, "candump: %zu of %zu lines parsed\n", ok, n);
            exit(1);
        }
        rate[rep] = (double)n / dt;
        char line[80];
        t0 = now_s();
        size_t bytes = 0;
        for (size_t k = 0; k < n; k++) {
            candump_record r;
            memset(&r, 0, sizeof r);
            r.utime = (int64_t)k;
            strcpy(r.ifname, "can0");
            r.frame = f[k];
            bytes += (size_t)candump_format_line(&r, line, sizeof line);
        }
        wrate[rep] = (double)n / (now_s() - t0);
        if (bytes == 0)
            exit(1);
    }
    printf("candump log: %zu lines, %.1f MB\n", n, len / 1e6);
    report("candump lines parsed", "lines/s", rate, REPEATS);
    report("candump lines written", "lines/s", wrate, REPEATS);
    free(text);
    free(starts);
}

typedef struct counter {
    long n;
} counter;

static void count_sample(void *user, const void *sample)
{
    (void)sample;
    ((counter *)user)->n++;
}

static void bench_driver(const struct can_frame *f, size_t n)
{
    double rate[3];
    for (int rep = 0; rep < 3; rep++) {
        int sv[2];
        if (socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv) != 0)
            exit(1);
        int bufsz = 1 << 20;
        setsockopt(sv[0], SOL_SOCKET, SO_RCVBUF, &bufsz, sizeof bufsz);
        char num[16];
        snprintf(num, sizeof num, "%d", sv[0]);
        driver_option o[] = {{"fd", num, 1}, {"joints", "6", 2}, {"timeout_ms", "100000", 3}};
        counter c = {0};
        driver *d;
        char err[256];
        const driver_type *T = &canopen_driver_type;
        if (T->open(o, 3, count_sample, &c, &d, err, sizeof err) != 0) {
            fprintf(stderr, "%s\n", err);
            exit(1);
        }
        double t0 = now_s();
        pid_t pid = fork();
        if (pid == 0) {
            close(sv[0]);
            for (size_t k = 0; k < n; k++)
                if (send(sv[1], &f[k], sizeof f[k], 0) != (ssize_t)sizeof f[k])
                    _exit(1);
            _exit(0);
        }
        close(sv[1]);
        canopen_stats st;
        do {
            struct pollfd p = {.fd = T->fd(d), .events = POLLIN};
            if (p.fd < 0 || poll(&p, 1, 1000) <= 0)
                break;
            struct timespec ts;
            clock_gettime(CLOCK_MONOTONIC, &ts);
            T->on_readable(d, (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000);
            canopen_get_stats(d, &st);
        } while (!st.eof);
        double dt = now_s() - t0;
        waitpid(pid, NULL, 0);
        canopen_get_stats(d, &st);
        if (st.frames != n || (size_t)c.n != n / (JOINTS + 1)) {
            fprintf(stderr, "driver: %" PRIu64 " frames, %ld samples\n", st.frames, c.n);
            exit(1);
        }
        rate[rep] = (double)n / dt;
        T->close(d);
        close(sv[0]);
    }
    report("driver via socketpair (2 processes)", "frames/s", rate, 3);
}

int main(int argc, char **argv)
{
    long cycles = argc > 1 ? strtol(argv[1], NULL, 10) : 200000;
    if (cycles < 1) {
        fprintf(stderr, "usage: bench_canopen [CYCLES]\n");
        return 2;
    }
    canopen_map *m = malloc(sizeof *m);
    map_init(m);
    size_t n;
    struct can_frame *f = make_frames(m, cycles, &n);
    printf("bench_canopen: %ld cycles of SYNC + %d TPDOs = %zu frames\n", cycles, JOINTS, n);
    bench_decode(m, f, n);
    bench_candump(f, n);
    bench_driver(f, n);
    free(f);
    free(m);
    return 0;
}
