/* The input receiver (daemon/lcmrx.c) against liblcm's own sender on loopback: short and
 * fragmented messages arrive byte for byte as liblcm sent them; oversize ones (short, or
 * fragmented and announced so in the first fragment) and foreign datagrams are counted and
 * never delivered; a forged first fragment announcing 1 GB allocates nothing; a full buffer
 * drops and counts, and every message it took is then delivered in order. Each message's sender
 * (address and port) is known to its handler. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmocka.h>

#include "lcmrx.h"
#include "test_lcm_url.h"

#define PORT 7966

typedef struct got {
    int n;
    char channel[64];
    size_t sizes[4096];
    int ok[4096]; /* the bytes are the sender's pattern */
} got;

static unsigned char pattern(size_t i, unsigned seed)
{
    return (unsigned char)(i * 131 + seed);
}

static void on_msg(const lcm_recv_buf_t *rb, const char *channel, void *user)
{
    got *g = user;
    if (g->n >= 4096)
        return;
    const unsigned char *d = rb->data;
    unsigned seed = rb->data_size > 0 ? d[0] : 0; /* pattern(0, seed) is seed (mod 256) */
    int ok = 1;
    for (size_t i = 0; i < rb->data_size && ok; i++)
        ok = d[i] == pattern(i, seed);
    snprintf(g->channel, sizeof g->channel, "%s", channel);
    g->sizes[g->n] = rb->data_size;
    g->ok[g->n] = ok;
    g->n++;
}

static void publish(lcm_t *lcm, const char *channel, size_t size, unsigned seed)
{
    unsigned char *b = malloc(size);
    assert_non_null(b);
    for (size_t i = 0; i < size; i++)
        b[i] = pattern(i, seed);
    assert_int_equal(lcm_publish(lcm, channel, b, (unsigned)size), 0);
    free(b);
}

/* Handles until want messages were delivered or 3 s passed. */
static void handle_until(lcmrx *rx, got *g, int want)
{
    for (int i = 0; i < 300 && g->n < want; i++) {
        struct pollfd p = {lcmrx_fd(rx), POLLIN, 0};
        if (poll(&p, 1, 10) > 0)
            lcmrx_handle(rx, 1000);
    }
}

/* A raw datagram to the group (as a foreign or hostile peer sends it). */
static void send_raw(int port, const void *b, size_t n)
{
    int s = socket(AF_INET, SOCK_DGRAM, 0);
    assert_true(s >= 0);
    unsigned char ttl = 0, loop = 1;
    setsockopt(s, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl);
    setsockopt(s, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    inet_aton("239.255.76.67", &a.sin_addr);
    assert_int_equal(sendto(s, b, n, 0, (struct sockaddr *)&a, sizeof a), (ssize_t)n);
    close(s);
}

static int test_port(int port)
{
    const char *off = getenv("AXYB_TEST_PORT_OFFSET");
    return port + (off ? atoi(off) : 0);
}

static void test_messages_and_oversize(void **state)
{
    (void)state;
    char url[96], err[256];
    test_lcm_url(PORT, url, sizeof url);
    lcmrx *rx = lcmrx_open(url, 1 << 20, 128 << 10, err, sizeof err);
    if (rx == NULL)
        fail_msg("%s", err);
    got g;
    memset(&g, 0, sizeof g);
    assert_int_equal(lcmrx_subscribe(rx, "RX_A", on_msg, &g), 0);
    assert_int_equal(lcmrx_start(rx, err, sizeof err), 0);
    assert_int_equal(lcmrx_subscribe(rx, "RX_LATE", on_msg, &g), -1); /* not once running */
    lcm_t *lcm = lcm_create(url);
    assert_non_null(lcm);

    publish(lcm, "RX_OTHER", 500, 1);   /* not subscribed: ignored, uncounted */
    publish(lcm, "RX_A", 100, 2);       /* short */
    publish(lcm, "RX_A", 100000, 3);    /* two fragments */
    publish(lcm, "RX_A", 200000, 4);    /* fragmented, over 128 KiB: oversize */
    publish(lcm, "RX_A", 128 << 10, 5); /* fragmented, exactly the maximum */
    handle_until(rx, &g, 3);
    usleep(100000);
    lcmrx_handle(rx, 1000);
    assert_int_equal(g.n, 3);
    assert_string_equal(g.channel, "RX_A");
    assert_int_equal(g.sizes[0], 100);
    assert_int_equal(g.sizes[1], 100000);
    assert_int_equal(g.sizes[2], 128 << 10);
    for (int i = 0; i < 3; i++)
        assert_true(g.ok[i]);

    /* Hostile datagrams: a bad magic, a first fragment announcing 1 GB (nothing allocated: ASan
     * would see a 1 GB allocation, and RSS would not stay bounded), a truncated fragment
     * header. */
    send_raw(test_port(PORT), "XXXXXXXXXXXX", 12);
    unsigned char f[20 + 5 + 100];
    memset(f, 0, sizeof f);
    uint32_t v[4] = {htonl(0x4c433033u), htonl(77), htonl(1u << 30), 0};
    memcpy(f, v, 16);
    uint16_t no = 0, total = htons(20000);
    memcpy(f + 16, &no, 2);
    memcpy(f + 18, &total, 2);
    memcpy(f + 20, "RX_A", 5);
    send_raw(test_port(PORT), f, sizeof f);
    send_raw(test_port(PORT), f, 14); /* "LC03" but shorter than its header */
    usleep(200000);
    lcmrx_handle(rx, 1000);
    assert_int_equal(g.n, 3);
    lcmrx_counters c;
    lcmrx_get_counters(rx, &c);
    assert_int_equal(c.received, 3);
    assert_int_equal(c.oversize, 2); /* the 200000 bytes, the forged 1 GB */
    assert_int_equal(c.bad, 2);
    assert_int_equal(c.dropped, 0);
    assert_string_equal(c.last_oversize_channel, "RX_A");
    assert_int_equal(c.last_oversize_bytes, 1u << 30);
    assert_int_equal(lcmrx_queued_bytes(rx), 0);
    lcm_destroy(lcm);
    lcmrx_close(rx);
}

static void test_short_oversize_and_full_buffer(void **state)
{
    (void)state;
    char url[96], err[256];
    test_lcm_url(PORT + 1, url, sizeof url);
    /* 64 KiB of buffer: about 60 messages of 1000 bytes. */
    lcmrx *rx = lcmrx_open(url, 64 << 10, 1000, err, sizeof err);
    if (rx == NULL)
        fail_msg("%s", err);
    got *g = calloc(1, sizeof *g);
    assert_non_null(g);
    assert_int_equal(lcmrx_subscribe(rx, "RX_B", on_msg, g), 0);
    assert_int_equal(lcmrx_start(rx, err, sizeof err), 0);
    lcm_t *lcm = lcm_create(url);
    assert_non_null(lcm);

    publish(lcm, "RX_B", 1001, 9); /* short, one byte over */
    /* The loop does not drain (a stall): 200 messages, the buffer takes what fits. */
    for (int i = 0; i < 200; i++) {
        publish(lcm, "RX_B", 1000, (unsigned)i);
        if (i % 20 == 19)
            usleep(2000); /* the kernel's socket buffer is not the one under test */
    }
    usleep(300000);
    lcmrx_counters c;
    lcmrx_get_counters(rx, &c);
    print_message("received %llu, dropped %llu, kernel drops %llu, peak %zu bytes\n",
                  (unsigned long long)c.received, (unsigned long long)c.dropped,
                  (unsigned long long)c.kernel_drops, c.peak_bytes);
    assert_int_equal(c.oversize, 1);
    assert_true(c.dropped > 0);
    assert_true(c.received > 20);
    assert_true(c.received + c.dropped <= 200);
    assert_true(c.peak_bytes <= 64 << 10);
    handle_until(rx, g, (int)c.received);
    assert_int_equal(g->n, (int)c.received);
    for (int i = 0; i < g->n; i++) {
        assert_int_equal(g->sizes[i], 1000);
        assert_true(g->ok[i]);
    }
    /* Room again: the next message is taken. */
    publish(lcm, "RX_B", 1000, 7);
    handle_until(rx, g, (int)c.received + 1);
    assert_int_equal(g->n, (int)c.received + 1);
    /* Every datagram is accounted for: taken, dropped by the full buffer, or dropped by the
     * kernel (its count arrives with the next datagram, so after the last one). */
    lcmrx_get_counters(rx, &c);
    assert_int_equal(c.received + c.dropped + c.kernel_drops, 201);
    free(g);
    lcm_destroy(lcm);
    lcmrx_close(rx);
}

typedef struct senders {
    lcmrx *rx;
    int n;
    uint64_t of[8];
} senders;

static void on_sender(const lcm_recv_buf_t *rb, const char *channel, void *user)
{
    (void)rb;
    (void)channel;
    senders *s = user;
    if (s->n < 8)
        s->of[s->n++] = lcmrx_sender(s->rx);
}

/* Two LCM instances of this process, and a socket of ours bound to a known port: a short and a
 * fragmented message of one instance have its sender, the other instance another (each sends
 * from a port of its own), and the raw socket's message has its port. */
static void test_sender(void **state)
{
    (void)state;
    char url[96], err[256];
    test_lcm_url(PORT, url, sizeof url);
    lcmrx *rx = lcmrx_open(url, 1 << 20, 128 << 10, err, sizeof err);
    if (rx == NULL)
        fail_msg("%s", err);
    senders s;
    memset(&s, 0, sizeof s);
    s.rx = rx;
    assert_int_equal(lcmrx_subscribe(rx, "RX_S", on_sender, &s), 0);
    assert_int_equal(lcmrx_start(rx, err, sizeof err), 0);
    lcm_t *a = lcm_create(url), *b = lcm_create(url);
    assert_non_null(a);
    assert_non_null(b);
    publish(a, "RX_S", 100, 1);
    publish(a, "RX_S", 100000, 2); /* fragmented */
    publish(b, "RX_S", 100, 3);

    int sock = socket(AF_INET, SOCK_DGRAM, 0);
    assert_true(sock >= 0);
    unsigned char ttl = 0, loop = 1;
    setsockopt(sock, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl);
    setsockopt(sock, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop);
    struct sockaddr_in me;
    memset(&me, 0, sizeof me);
    me.sin_family = AF_INET;
    assert_int_equal(bind(sock, (struct sockaddr *)&me, sizeof me), 0);
    socklen_t ml = sizeof me;
    assert_int_equal(getsockname(sock, (struct sockaddr *)&me, &ml), 0);
    unsigned char d[8 + 5 + 4] = {'L', 'C', '0', '2', 0, 0, 0, 9, 'R', 'X', '_', 'S', 0, 1, 2, 3};
    struct sockaddr_in to;
    memset(&to, 0, sizeof to);
    to.sin_family = AF_INET;
    to.sin_port = htons((uint16_t)test_port(PORT));
    inet_aton("239.255.76.67", &to.sin_addr);
    assert_int_equal(sendto(sock, d, sizeof d, 0, (struct sockaddr *)&to, sizeof to),
                     (ssize_t)sizeof d);

    for (int i = 0; i < 300 && s.n < 4; i++) {
        struct pollfd p = {lcmrx_fd(rx), POLLIN, 0};
        if (poll(&p, 1, 10) > 0)
            lcmrx_handle(rx, 1000);
    }
    print_message("senders: %012llx %012llx %012llx %012llx (raw socket port %u)\n",
                  (unsigned long long)s.of[0], (unsigned long long)s.of[1],
                  (unsigned long long)s.of[2], (unsigned long long)s.of[3],
                  (unsigned)ntohs(me.sin_port));
    assert_int_equal(s.n, 4);
    assert_true(s.of[0] != 0);
    assert_true(s.of[0] == s.of[1]); /* short and fragmented, one instance */
    assert_true(s.of[2] != 0 && s.of[2] != s.of[0]);
    assert_int_equal(s.of[3] & 0xffff, ntohs(me.sin_port));
    assert_int_equal(lcmrx_sender(rx), 0); /* outside a handler */
    close(sock);
    lcm_destroy(a);
    lcm_destroy(b);
    lcmrx_close(rx);
}

static void test_bad_urls(void **state)
{
    (void)state;
    char err[256];
    assert_null(lcmrx_open("file:///tmp/x.lcm", 1 << 20, 4096, err, sizeof err));
    assert_non_null(strstr(err, "not a udpm URL"));
    assert_null(lcmrx_open("udpm://10.0.0.1:7667", 1 << 20, 4096, err, sizeof err));
    assert_non_null(strstr(err, "not a multicast IPv4 address"));
    assert_null(lcmrx_open("udpm://239.255.76.67:99999", 1 << 20, 4096, err, sizeof err));
    assert_non_null(strstr(err, "bad port"));
    assert_true(lcmrx_is_udpm("udpm://239.255.76.67:7667?ttl=0"));
    assert_false(lcmrx_is_udpm("memq://"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_messages_and_oversize),
        cmocka_unit_test(test_short_oversize_and_full_buffer),
        cmocka_unit_test(test_sender),
        cmocka_unit_test(test_bad_urls),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
