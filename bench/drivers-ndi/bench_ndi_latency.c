/* End-to-end latency from the device's write on a pty to the sample reaching the consumer (the
 * driver's emit callback, which is what axybd's pair logic is handed), through the real driver
 * (ndi_driver_type) on the pty slave with termios, in one poll loop like the daemon's.
 * This program plays the tracker on the pty master with a minimal scripted responder (the
 * handshake replies, then one BX or TX reply per poll, stamped at write()). Prints figures. */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "ndi.h"
#include "ndi_parse.h"

static int64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static int64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

typedef struct bench {
    int master;
    char cmd[256];
    size_t len;
    int64_t written_ns; /* last tracking reply */
    uint32_t frame;
    double *lat_us;
    long n, cap;
} bench;

static void put_text(bench *b, const char *body)
{
    uint8_t buf[512];
    size_t n = ndi_format_text(body, buf, sizeof buf);
    if (write(b->master, buf, n) != (ssize_t)n)
        perror("write");
}

static void respond(bench *b, const char *c)
{
    if (!strncmp(c, "PHSR:02", 7))
        put_text(b, "010A001");
    else if (!strncmp(c, "PHSR:03", 7))
        put_text(b, "010A031");
    else if (!strncmp(c, "TX:", 3) || !strncmp(c, "BX:", 3)) {
        ndi_tracking tr = {.n = 1};
        tr.h[0] = (ndi_handle_data){.handle = 0x0A,
                                    .status = NDI_HANDLE_VALID,
                                    .q = {0.8286, 0.1156, 0.2667, -0.4784},
                                    .t = {587.95, 897.72, -632.98},
                                    .error = 0.1,
                                    .port_status = 0x31,
                                    .frame = b->frame++,
                                    .has_frame = 1};
        uint8_t buf[512];
        size_t n;
        if (c[0] == 'B') {
            n = ndi_format_bx(&tr, buf, sizeof buf);
        } else {
            char body[256];
            ndi_format_tx_body(&tr, body, sizeof body);
            n = ndi_format_text(body, buf, sizeof buf);
        }
        b->written_ns = mono_ns();
        if (write(b->master, buf, n) != (ssize_t)n)
            perror("write");
    } else {
        put_text(b, "OKAY"); /* INIT, COMM, PINIT, PENA, TSTART, TSTOP */
    }
}

static void on_master(bench *b)
{
    uint8_t buf[512];
    ssize_t r = read(b->master, buf, sizeof buf);
    for (ssize_t i = 0; i < r; i++) {
        if (buf[i] == 0) {
            put_text(b, "RESET");
            b->len = 0;
        } else if (buf[i] == '\r') {
            b->cmd[b->len] = 0;
            respond(b, b->cmd);
            b->len = 0;
        } else if (b->len + 1 < sizeof b->cmd) {
            b->cmd[b->len++] = (char)buf[i];
        }
    }
}

static void on_sample(void *user, const void *s)
{
    (void)s;
    bench *b = user;
    if (b->written_ns && b->n < b->cap)
        b->lat_us[b->n++] = (double)(mono_ns() - b->written_ns) / 1e3;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static int run(const char *mode, long count)
{
    bench b = {0};
    b.cap = count;
    b.lat_us = calloc((size_t)count, sizeof(double));
    int slave;
    char path[128];
    struct termios t;
    memset(&t, 0, sizeof t);
    cfmakeraw(&t);
    if (openpty(&b.master, &slave, path, &t, NULL) != 0) {
        perror("openpty");
        return 1;
    }
    fcntl(b.master, F_SETFL, O_NONBLOCK);
    driver_option o[] = {
        {"device", path, 1}, {"mode", mode, 2}, {"rate_hz", "1000", 3}, {"baud", "921600", 4}};
    driver *d;
    char err[256];
    if (ndi_driver_type.open(o, 4, on_sample, &b, &d, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    int64_t end = mono_us() + 60000000;
    while (b.n < count && mono_us() < end) {
        int64_t now = mono_us();
        int64_t dl = ndi_driver_type.next_deadline(d);
        if (dl >= 0 && dl <= now)
            ndi_driver_type.on_timer(d, now);
        dl = ndi_driver_type.next_deadline(d);
        now = mono_us();
        int ms = dl < 0 ? 10 : dl <= now ? 0 : (int)((dl - now + 999) / 1000);
        struct pollfd pf[2] = {{b.master, POLLIN, 0}, {ndi_driver_type.fd(d), POLLIN, 0}};
        poll(pf, pf[1].fd >= 0 ? 2 : 1, ms);
        if (pf[0].revents & POLLIN)
            on_master(&b);
        if (pf[1].fd >= 0 && (pf[1].revents & POLLIN))
            ndi_driver_type.on_readable(d, mono_us());
    }
    ndi_driver_type.close(d);
    close(slave);
    close(b.master);
    qsort(b.lat_us, (size_t)b.n, sizeof(double), cmp);
    if (b.n == 0) {
        fprintf(stderr, "no samples\n");
        return 1;
    }
    printf("%s: %ld samples, pty write -> emit callback: median %.1f us, p99 %.1f us, max %.1f "
           "us\n",
           mode, b.n, b.lat_us[b.n / 2], b.lat_us[(long)(b.n * 0.99)], b.lat_us[b.n - 1]);
    free(b.lat_us);
    return 0;
}

int main(int argc, char **argv)
{
    long count = argc > 1 ? atol(argv[1]) : 5000;
    printf("bench_ndi_latency: real driver on a pty, polls at 1 kHz, %ld samples per mode\n",
           count);
    return run("bx", count) || run("tx", count);
}
