/* axybd — the input receiver (see lcmrx.h for why and for the threading model).
 *
 * LCM's udpm wire format (lcm/udpm_util.h of liblcm 1.3.1), all integers big-endian:
 *   short message, one datagram:  "LC02" magic, u32 seqno, channel NUL, payload
 *   fragment of a long message:   "LC03" magic, u32 seqno, u32 payload size, u32 offset of this
 *                                 fragment in the payload, u16 fragment number, u16 fragments;
 *                                 fragment 0 carries the channel (NUL-terminated) first.
 * A sender's fragments share its seqno; senders are told apart by their address and port. */
#include "lcmrx.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#define MAGIC_SHORT    0x4c433032u /* "LC02" */
#define MAGIC_LONG     0x4c433033u /* "LC03" */
#define SHORT_HDR      8
#define LONG_HDR       20
#define CHANNEL_MAX    63 /* LCM_MAX_CHANNEL_NAME_LENGTH */
#define DGRAM_MAX      65536
#define DEFAULT_RCVBUF (2 << 20) /* as lcmlink asks of liblcm: the kernel caps it at rmem_max */
/* Messages being reassembled at once (each at most max_message_size): two senders of large
 * valid messages interleaving are served; a third evicts the oldest incomplete one. */
#define SLOTS 2
/* What a queued message costs beyond its payload: the node and malloc's own header. */
#define NODE_OVERHEAD 32
#define BATCH         256 /* datagrams read per poll wake-up */

typedef struct node {
    struct node *next;
    size_t charge; /* bytes counted against the buffer */
    uint32_t size;
    int64_t recv_utime;
    uint64_t sender; /* lcmrx_sender */
    int sub;
    unsigned char data[];
} node;

typedef struct slot {
    node *n; /* NULL: free */
    struct sockaddr_in from;
    uint32_t seqno;
    uint32_t remaining; /* fragments still to come */
    uint64_t stamp;     /* age order, for eviction */
} slot;

typedef struct sub {
    char channel[CHANNEL_MAX + 1];
    lcmrx_handler h;
    void *user;
} sub;

struct lcmrx {
    int sock, efd, stop_fd;
    size_t cap, max;
    sub subs[LCMRX_MAX_SUBS];
    int n_subs;
    pthread_t thread;
    int started;
    uint64_t handling_sender; /* the main thread's: the sender of the message being handled */

    /* shared with the reader thread, under mu */
    pthread_mutex_t mu;
    node *head, *tail;
    size_t used;
    lcmrx_counters c;

    /* the reader thread's own */
    slot slots[SLOTS];
    uint64_t stamp;
    unsigned char dgram[DGRAM_MAX + 1]; /* +1: a NUL after the longest datagram */
};

int lcmrx_is_udpm(const char *url)
{
    return url != NULL && strncmp(url, "udpm://", 7) == 0;
}

/* udpm://[ADDR][:PORT][?k=v&...]; LCM's defaults 239.255.76.67:7667. */
static int parse_url(const char *url, struct in_addr *addr, int *port, int *rcvbuf, char *err,
                     size_t err_len)
{
    const char *p = url + 7;
    size_t n = strcspn(p, ":?");
    char host[64] = "239.255.76.67";
    if (n > 0) {
        if (n >= sizeof host) {
            snprintf(err, err_len, "%s: address too long", url);
            return -1;
        }
        memcpy(host, p, n);
        host[n] = '\0';
    }
    p += n;
    *port = 7667;
    if (*p == ':') {
        char *end;
        long v = strtol(p + 1, &end, 10);
        if (end == p + 1 || v < 1 || v > 65535 || (*end != '\0' && *end != '?')) {
            snprintf(err, err_len, "%s: bad port", url);
            return -1;
        }
        *port = (int)v;
        p = end;
    }
    if (inet_aton(host, addr) == 0 || !IN_MULTICAST(ntohl(addr->s_addr))) {
        snprintf(err, err_len, "%s: '%s' is not a multicast IPv4 address", url, host);
        return -1;
    }
    *rcvbuf = DEFAULT_RCVBUF;
    if (*p == '?') {
        const char *o = strstr(p, "recv_buf_size=");
        if (o != NULL) {
            long v = strtol(o + 14, NULL, 0);
            if (v > 0 && v < (1L << 30))
                *rcvbuf = (int)v;
        }
    }
    return 0;
}

int lcmrx_check_url(const char *url, char *err, size_t err_len)
{
    struct in_addr group;
    int port, rcvbuf;
    if (!lcmrx_is_udpm(url)) {
        snprintf(err, err_len, "%s: not a udpm URL", url ? url : "(null)");
        return -1;
    }
    return parse_url(url, &group, &port, &rcvbuf, err, err_len);
}

lcmrx *lcmrx_open(const char *url, size_t buffer_bytes, size_t max_message_size, char *err,
                  size_t err_len)
{
    struct in_addr group;
    int port, rcvbuf;
    if (!lcmrx_is_udpm(url)) {
        snprintf(err, err_len, "%s: not a udpm URL", url ? url : "(null)");
        return NULL;
    }
    if (parse_url(url, &group, &port, &rcvbuf, err, err_len) != 0)
        return NULL;
    lcmrx *rx = calloc(1, sizeof *rx);
    if (rx == NULL) {
        snprintf(err, err_len, "out of memory");
        return NULL;
    }
    rx->cap = buffer_bytes;
    rx->max = max_message_size;
    rx->efd = rx->stop_fd = -1;
    pthread_mutex_init(&rx->mu, NULL);
    const char *what = "socket";
    int one = 1;
    rx->sock = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (rx->sock < 0)
        goto fail;
    what = "SO_REUSEADDR"; /* others on this host listen on the same group and port */
    if (setsockopt(rx->sock, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0)
        goto fail;
    /* A larger kernel buffer only helps the reader thread through scheduling gaps; a failure
     * (capped at rmem_max) is not an error, as with liblcm. */
    (void)setsockopt(rx->sock, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    /* The kernel's count of datagrams it dropped on this socket, with every datagram. */
    (void)setsockopt(rx->sock, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_ANY);
    a.sin_port = htons((uint16_t)port);
    what = "bind";
    if (bind(rx->sock, (struct sockaddr *)&a, sizeof a) != 0)
        goto fail;
    struct ip_mreq mreq;
    mreq.imr_multiaddr = group;
    mreq.imr_interface.s_addr = htonl(INADDR_ANY);
    what = "IP_ADD_MEMBERSHIP";
    if (setsockopt(rx->sock, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0)
        goto fail;
    what = "eventfd";
    rx->efd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    rx->stop_fd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (rx->efd < 0 || rx->stop_fd < 0)
        goto fail;
    return rx;
fail:
    snprintf(err, err_len, "%s: %s: %s", url, what, strerror(errno));
    lcmrx_close(rx);
    return NULL;
}

int lcmrx_subscribe(lcmrx *rx, const char *channel, lcmrx_handler h, void *user)
{
    if (rx->started || rx->n_subs >= LCMRX_MAX_SUBS || strlen(channel) > CHANNEL_MAX)
        return -1;
    sub *s = &rx->subs[rx->n_subs++];
    snprintf(s->channel, sizeof s->channel, "%s", channel);
    s->h = h;
    s->user = user;
    return 0;
}

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static uint16_t be16(const unsigned char *p)
{
    return (uint16_t)(p[0] << 8 | p[1]);
}

static int find_sub(const lcmrx *rx, const char *channel)
{
    for (int i = 0; i < rx->n_subs; i++)
        if (strcmp(rx->subs[i].channel, channel) == 0)
            return i;
    return -1;
}

static void count(lcmrx *rx, uint64_t *counter)
{
    pthread_mutex_lock(&rx->mu);
    (*counter)++;
    pthread_mutex_unlock(&rx->mu);
}

static void count_oversize(lcmrx *rx, int s, uint32_t size)
{
    pthread_mutex_lock(&rx->mu);
    rx->c.oversize++;
    memcpy(rx->c.last_oversize_channel, rx->subs[s].channel, sizeof rx->subs[s].channel);
    rx->c.last_oversize_bytes = size;
    pthread_mutex_unlock(&rx->mu);
}

static int64_t real_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static node *node_new(size_t size, int s)
{
    node *n = malloc(sizeof *n + size);
    if (n == NULL)
        return NULL;
    n->next = NULL;
    n->charge = sizeof *n + size + NODE_OVERHEAD;
    n->size = (uint32_t)size;
    n->sub = s;
    return n;
}

/* Appends a complete message (takes it), or drops it when the buffer has no room for it. */
static void push(lcmrx *rx, node *n)
{
    n->recv_utime = real_us();
    pthread_mutex_lock(&rx->mu);
    if (rx->used + n->charge > rx->cap) {
        rx->c.dropped++;
        pthread_mutex_unlock(&rx->mu);
        free(n);
        return;
    }
    if (rx->tail != NULL) {
        rx->tail->next = n;
    } else {
        rx->head = n;
        uint64_t one = 1; /* empty -> not empty: wake the main loop */
        if (write(rx->efd, &one, sizeof one) < 0) {
            /* EAGAIN only (the counter cannot overflow at one write per transition) */
        }
    }
    rx->tail = n;
    rx->used += n->charge;
    if (rx->used > rx->c.peak_bytes)
        rx->c.peak_bytes = rx->used;
    rx->c.received++;
    pthread_mutex_unlock(&rx->mu);
}

static uint64_t sender_of(const struct sockaddr_in *a)
{
    return ((uint64_t)ntohl(a->sin_addr.s_addr) << 16) | ntohs(a->sin_port);
}

static int same_sender(const struct sockaddr_in *a, const struct sockaddr_in *b)
{
    return a->sin_addr.s_addr == b->sin_addr.s_addr && a->sin_port == b->sin_port;
}

static void slot_free(slot *sl)
{
    free(sl->n);
    sl->n = NULL;
}

/* The slot for a new message of this sender: its own (an incomplete earlier message of it is
 * given up, as liblcm does), else a free one, else the oldest. */
static slot *slot_take(lcmrx *rx, const struct sockaddr_in *from)
{
    slot *pick = NULL;
    for (int i = 0; pick == NULL && i < SLOTS; i++)
        if (rx->slots[i].n != NULL && same_sender(&rx->slots[i].from, from))
            pick = &rx->slots[i];
    for (int i = 0; pick == NULL && i < SLOTS; i++)
        if (rx->slots[i].n == NULL)
            pick = &rx->slots[i];
    if (pick == NULL) {
        pick = &rx->slots[0];
        for (int i = 1; i < SLOTS; i++)
            if (rx->slots[i].stamp < pick->stamp)
                pick = &rx->slots[i];
    }
    slot_free(pick);
    return pick;
}

static slot *slot_find(lcmrx *rx, const struct sockaddr_in *from, uint32_t seqno, uint32_t size)
{
    for (int i = 0; i < SLOTS; i++) {
        slot *sl = &rx->slots[i];
        if (sl->n != NULL && sl->seqno == seqno && sl->n->size == size &&
            same_sender(&sl->from, from))
            return sl;
    }
    return NULL;
}

/* Whether a message of size bytes finds no room now (then counted as dropped): checked before
 * copying, so a flood into a full buffer costs no allocation. Room only grows until the push
 * (the main thread only takes messages out). */
static int no_room(lcmrx *rx, size_t size)
{
    pthread_mutex_lock(&rx->mu);
    int full = rx->used + sizeof(node) + size + NODE_OVERHEAD > rx->cap;
    if (full)
        rx->c.dropped++;
    pthread_mutex_unlock(&rx->mu);
    return full;
}

static void on_short(lcmrx *rx, size_t sz, const struct sockaddr_in *from)
{
    const char *ch = (const char *)rx->dgram + SHORT_HDR;
    size_t room = sz - SHORT_HDR;
    const char *nul = memchr(ch, '\0', room < CHANNEL_MAX + 1 ? room : CHANNEL_MAX + 1);
    if (nul == NULL) {
        count(rx, &rx->c.bad);
        return;
    }
    int s = find_sub(rx, ch);
    if (s < 0)
        return; /* another channel: not ours, not an error */
    size_t off = SHORT_HDR + (size_t)(nul - ch) + 1, len = sz - off;
    if (len > rx->max) {
        count_oversize(rx, s, (uint32_t)len);
        return;
    }
    if (no_room(rx, len))
        return;
    node *n = node_new(len, s);
    if (n == NULL) {
        count(rx, &rx->c.dropped);
        return;
    }
    memcpy(n->data, rx->dgram + off, len);
    n->sender = sender_of(from);
    push(rx, n);
}

static void on_fragment(lcmrx *rx, size_t sz, const struct sockaddr_in *from)
{
    if (sz < LONG_HDR) {
        count(rx, &rx->c.bad);
        return;
    }
    const unsigned char *b = rx->dgram;
    uint32_t seqno = be32(b + 4), size = be32(b + 8), off = be32(b + 12);
    uint16_t no = be16(b + 16), total = be16(b + 18);
    const unsigned char *p = b + LONG_HDR;
    size_t len = sz - LONG_HDR;
    slot *sl;
    if (no == 0) {
        const char *ch = (const char *)p;
        const char *nul = memchr(ch, '\0', len < CHANNEL_MAX + 1 ? len : CHANNEL_MAX + 1);
        if (nul == NULL || off != 0 || total == 0) {
            count(rx, &rx->c.bad);
            return;
        }
        int s = find_sub(rx, ch);
        if (s < 0)
            return;
        /* The bound: the announced size is checked before anything is allocated; the
         * message's other fragments then find no slot and are dropped as they come. */
        if (size > rx->max) {
            count_oversize(rx, s, size);
            return;
        }
        size_t cl = (size_t)(nul - ch) + 1;
        p += cl;
        len -= cl;
        sl = slot_take(rx, from);
        /* Zeroed: a repeated fragment counts like a new one (as in liblcm), so a message can
         * complete with a hole, which must not hold stale heap bytes. */
        sl->n = node_new(size, s);
        if (sl->n != NULL)
            memset(sl->n->data, 0, size);
        if (sl->n == NULL) {
            count(rx, &rx->c.dropped);
            return;
        }
        sl->n->sender = sender_of(from);
        sl->from = *from;
        sl->seqno = seqno;
        sl->remaining = total;
        sl->stamp = ++rx->stamp;
    } else {
        sl = slot_find(rx, from, seqno, size);
        if (sl == NULL)
            return; /* of a message not being reassembled: oversize, not ours, or its start lost */
    }
    if (off > size || len > size - off) {
        count(rx, &rx->c.bad);
        slot_free(sl);
        return;
    }
    memcpy(sl->n->data + off, p, len);
    if (--sl->remaining == 0) {
        node *n = sl->n;
        sl->n = NULL;
        push(rx, n);
    }
}

static void on_datagram(lcmrx *rx, size_t sz, const struct sockaddr_in *from)
{
    if (sz < SHORT_HDR) {
        count(rx, &rx->c.bad);
        return;
    }
    uint32_t magic = be32(rx->dgram);
    if (magic == MAGIC_SHORT)
        on_short(rx, sz, from);
    else if (magic == MAGIC_LONG)
        on_fragment(rx, sz, from);
    else
        count(rx, &rx->c.bad);
}

static void *reader(void *arg)
{
    lcmrx *rx = arg;
    struct pollfd pf[2] = {{rx->sock, POLLIN, 0}, {rx->stop_fd, POLLIN, 0}};
    for (;;) {
        if (poll(pf, 2, -1) < 0) {
            if (errno == EINTR)
                continue;
            break;
        }
        if (pf[1].revents != 0)
            break;
        for (int k = 0; k < BATCH; k++) {
            struct sockaddr_in from;
            struct iovec iov = {rx->dgram, DGRAM_MAX};
            union {
                char buf[CMSG_SPACE(sizeof(uint32_t))];
                struct cmsghdr align;
            } ctl;
            struct msghdr msg;
            memset(&msg, 0, sizeof msg);
            msg.msg_name = &from;
            msg.msg_namelen = sizeof from;
            msg.msg_iov = &iov;
            msg.msg_iovlen = 1;
            msg.msg_control = ctl.buf;
            msg.msg_controllen = sizeof ctl.buf;
            ssize_t sz = recvmsg(rx->sock, &msg, MSG_DONTWAIT);
            if (sz < 0) {
                if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
                    /* not expected on a UDP socket; no busy loop if it persists */
                    count(rx, &rx->c.bad);
                    struct timespec ms = {0, 1000000};
                    nanosleep(&ms, NULL);
                }
                break; /* EAGAIN: all read */
            }
            for (struct cmsghdr *cm = CMSG_FIRSTHDR(&msg); cm; cm = CMSG_NXTHDR(&msg, cm)) {
                if (cm->cmsg_level == SOL_SOCKET && cm->cmsg_type == SO_RXQ_OVFL) {
                    uint32_t drops;
                    memcpy(&drops, CMSG_DATA(cm), sizeof drops);
                    pthread_mutex_lock(&rx->mu);
                    rx->c.kernel_drops = drops; /* the kernel's running total */
                    pthread_mutex_unlock(&rx->mu);
                }
            }
            rx->dgram[sz] = '\0';
            on_datagram(rx, (size_t)sz, &from);
        }
    }
    return NULL;
}

int lcmrx_start(lcmrx *rx, char *err, size_t err_len)
{
    /* The thread takes no signals: the main loop reads them from its signalfd. */
    sigset_t all, old;
    sigfillset(&all);
    pthread_sigmask(SIG_SETMASK, &all, &old);
    int e = pthread_create(&rx->thread, NULL, reader, rx);
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    if (e != 0) {
        snprintf(err, err_len, "cannot start the input reader thread: %s", strerror(e));
        return -1;
    }
    rx->started = 1;
    return 0;
}

int lcmrx_fd(const lcmrx *rx)
{
    return rx->efd;
}

int lcmrx_handle(lcmrx *rx, int max)
{
    int n = 0;
    while (n < max) {
        pthread_mutex_lock(&rx->mu);
        node *m = rx->head;
        if (m == NULL) {
            /* Empty: clear the wake-up (under the lock, so that the next push sets it again). */
            uint64_t v;
            if (read(rx->efd, &v, sizeof v) < 0) {
                /* EAGAIN: it was clear */
            }
            pthread_mutex_unlock(&rx->mu);
            break;
        }
        rx->head = m->next;
        if (rx->head == NULL)
            rx->tail = NULL;
        rx->used -= m->charge;
        pthread_mutex_unlock(&rx->mu);
        const sub *s = &rx->subs[m->sub];
        lcm_recv_buf_t rb;
        memset(&rb, 0, sizeof rb);
        rb.data = m->data;
        rb.data_size = m->size;
        rb.recv_utime = m->recv_utime;
        rx->handling_sender = m->sender;
        s->h(&rb, s->channel, s->user);
        rx->handling_sender = 0;
        free(m);
        n++;
    }
    return n;
}

uint64_t lcmrx_sender(const lcmrx *rx)
{
    return rx->handling_sender;
}

size_t lcmrx_queued_bytes(lcmrx *rx)
{
    pthread_mutex_lock(&rx->mu);
    size_t u = rx->used;
    pthread_mutex_unlock(&rx->mu);
    return u;
}

void lcmrx_get_counters(lcmrx *rx, lcmrx_counters *out)
{
    pthread_mutex_lock(&rx->mu);
    *out = rx->c;
    pthread_mutex_unlock(&rx->mu);
}

void lcmrx_close(lcmrx *rx)
{
    if (rx == NULL)
        return;
    if (rx->started) {
        uint64_t one = 1;
        if (write(rx->stop_fd, &one, sizeof one) < 0) {
            /* cannot fail: a fresh eventfd takes one write */
        }
        pthread_join(rx->thread, NULL);
    }
    for (int i = 0; i < SLOTS; i++)
        slot_free(&rx->slots[i]);
    while (rx->head != NULL) {
        node *m = rx->head;
        rx->head = m->next;
        free(m);
    }
    if (rx->sock >= 0)
        close(rx->sock);
    if (rx->efd >= 0)
        close(rx->efd);
    if (rx->stop_fd >= 0)
        close(rx->stop_fd);
    pthread_mutex_destroy(&rx->mu);
    free(rx);
}
