/* axybd — the input receiver: LCM's udpm wire protocol read by a thread of our own, so that
 * memory stays bounded under any flood and the main loop may stall without losing input.
 *
 * Why not liblcm's receive path: LCM 1.3.1's udpm provider reassembles a fragmented message in
 * a buffer of the size its first fragment announces (up to LCM_MAX_MESSAGE_SIZE, 256 MB) and up
 * to 16 MB of such buffers at once, and queues complete messages of any size before a handler
 * can look at them; neither a subscription's queue capacity nor recv_buf_size (the kernel's
 * SO_RCVBUF) bounds that. Here a message whose header announces more than max_message_size is
 * dropped when its first datagram arrives (counted as oversize), before any copy.
 *
 * Threading: lcmrx_start starts one reader thread that owns the socket. It blocks in poll,
 * reads every datagram as soon as the kernel has it, and appends each accepted message (a
 * subscribed channel, at most max_message_size bytes) to a FIFO whose total size is capped at
 * buffer_bytes; a message that does not fit is dropped and counted. The FIFO is the only
 * state the two threads share (one mutex). An eventfd is readable exactly while the FIFO is
 * not empty: the main loop polls it and calls lcmrx_handle, which runs the handlers on the
 * main thread. Subscriptions are made before lcmrx_start and never change while it runs.
 * Publishing is not done here (the daemon's lcm_t publishes; it never subscribes, so liblcm
 * starts no receive thread of its own). */
#ifndef AXYBD_LCMRX_H
#define AXYBD_LCMRX_H

#include <stddef.h>
#include <stdint.h>

#include <lcm/lcm.h>

/* The handler type of lcm_subscribe, so the same handlers serve both paths (rbuf->lcm is
 * NULL here). */
typedef void (*lcmrx_handler)(const lcm_recv_buf_t *rbuf, const char *channel, void *user);

typedef struct lcmrx_counters {
    uint64_t received;     /* messages queued for the handlers */
    uint64_t oversize;     /* messages on a subscribed channel over max_message_size */
    uint64_t dropped;      /* messages dropped because the buffer was full */
    uint64_t bad;          /* datagrams that are not LCM (bad magic, channel, fragment) */
    uint64_t kernel_drops; /* datagrams the kernel dropped (socket buffer full; SO_RXQ_OVFL) */
    size_t peak_bytes;     /* the buffer's highest fill */
    char last_oversize_channel[64]; /* of the latest oversize message */
    uint32_t last_oversize_bytes;   /* its announced payload size */
} lcmrx_counters;

typedef struct lcmrx lcmrx;

/* Whether url (an LCM URL) is udpm, the provider lcmrx reads. */
int lcmrx_is_udpm(const char *url);
/* Whether a udpm URL is one lcmrx_open can use (a multicast IPv4 address, a port): 0, or -1
 * with err filled. --check-config and config_parse run it. */
int lcmrx_check_url(const char *url, char *err, size_t err_len);
/* Parses a udpm URL (udpm://ADDR:PORT?recv_buf_size=N&...), opens and joins the multicast
 * group as liblcm does. buffer_bytes caps the queued messages; max_message_size is the largest
 * payload accepted. NULL with err filled on failure. */
lcmrx *lcmrx_open(const char *url, size_t buffer_bytes, size_t max_message_size, char *err,
                  size_t err_len);
/* An exact channel name (LCM's are regular expressions; the daemon's are plain names). At most
 * LCMRX_MAX_SUBS, before lcmrx_start. 0, or -1. */
#define LCMRX_MAX_SUBS 4
int lcmrx_subscribe(lcmrx *rx, const char *channel, lcmrx_handler h, void *user);
/* Starts the reader thread. 0, or -1 with err filled. */
int lcmrx_start(lcmrx *rx, char *err, size_t err_len);
/* The descriptor to poll: readable while messages wait. */
int lcmrx_fd(const lcmrx *rx);
/* Runs the handlers of up to max queued messages, oldest first; returns how many. */
int lcmrx_handle(lcmrx *rx, int max);
/* The sender of the message whose handler lcmrx_handle runs now: its IPv4 address and UDP port,
 * (address << 16) | port (sample.h's sample_sender), which tells two publishers apart even on
 * one host (each LCM instance sends from a port of its own); 0 outside a handler. */
uint64_t lcmrx_sender(const lcmrx *rx);
/* Bytes queued now. */
size_t lcmrx_queued_bytes(lcmrx *rx);
void lcmrx_get_counters(lcmrx *rx, lcmrx_counters *out);
/* Stops the thread, frees everything (NULL is fine). */
void lcmrx_close(lcmrx *rx);

#endif
