/* axybd — the LCM link: lcm_create, the inputs and the command subscription, the drivers'
 * descriptors in the loop, and the draining of the inputs with its batching pause.
 *
 * Threads. With a udpm URL (the cell's network) the inputs and commands are read by lcmrx: a
 * reader thread of its own that owns the receiving socket, drops messages over
 * max_message_size at their first datagram and queues the rest in a buffer of [lcm]
 * input_buffer_bytes; the main loop polls its eventfd and runs the handlers (inputs.c,
 * commands.c) on the main thread, so nothing else in the daemon is shared between threads.
 * The lcm_t only publishes (status, calibration) from the main thread and never subscribes,
 * so liblcm starts no receive thread (its udpm provider starts one at the first subscribe or
 * lcm_get_fileno). Peak memory is then the daemon's own plus input_buffer_bytes plus two
 * messages being reassembled (2 x max_message_size), whatever arrives and however long the
 * loop stalls; a stall loses input only once the buffer is full (counted in queue_full).
 * Other providers (file:// for replays, memq://, tcpq://) keep liblcm's receive path on the
 * main thread, with [lcm] queue_capacity messages per subscription. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "axybd_internal.h"

#define CMD_QUEUE 4 /* LCM queue of the command subscription */

void lcmlink_close(axybd *d)
{
    for (int i = 0; i < 2; i++) {
        if (d->drv_fds[i] >= 0)
            loop_unwatch(d->lp, d->drv_fds[i]);
        d->drv_fds[i] = -1;
    }
    if (d->in) {
        /* Totals since the link opened (a reload or the exit closes it): what a flood or a
         * stall cost, next to what was taken. */
        inputs_counters ic;
        inputs_get_counters(d->in, &ic);
        daemon_log("inputs: %llu tracker and %llu joint samples valid; %llu oversize; %s %llu%s "
                   "(totals)",
                   (unsigned long long)ic.tracker_msgs, (unsigned long long)ic.joint_msgs,
                   (unsigned long long)ic.oversize,
                   d->rx ? "lost to a full input or socket buffer" : "input queue found full",
                   (unsigned long long)ic.queue_full, d->rx ? "" : " times");
    }
    inputs_close(d->in);
    d->in = NULL;
    if (d->rx) {
        if (d->lcm_watched)
            loop_unwatch(d->lp, d->lcm_fd);
        d->lcm_watched = 0;
        d->lcm_fd = -1;
        lcmrx_close(d->rx); /* joins its thread */
        d->rx = NULL;
    }
    if (d->cmd_sub)
        lcm_unsubscribe(d->lcm, d->cmd_sub);
    d->cmd_sub = NULL;
    if (d->lcm_fd >= 0 && d->lcm_watched)
        loop_unwatch(d->lp, d->lcm_fd);
    d->lcm_fd = -1;
    d->lcm_watched = 0;
    if (d->lcm)
        lcm_destroy(d->lcm);
    d->lcm = NULL;
}

int lcmlink_open(axybd *d)
{
    /* udpm's receive buffer defaults to the kernel's rmem_default (~200 KiB), which overflows at
     * a few thousand messages per second when the loop is briefly busy (a solve, an fsync).
     * Unless the URL says otherwise, ask for 2 MiB (the kernel caps it at rmem_max). */
    char url_buf[CONFIG_STR + 64];
    const char *url = d->cfg.lcm_url[0] ? d->cfg.lcm_url : getenv("LCM_DEFAULT_URL");
    if (url == NULL || url[0] == '\0')
        url = "udpm://239.255.76.67:7667?ttl=0"; /* LCM's own default */
    if (strncmp(url, "udpm://", 7) == 0 && strstr(url, "recv_buf_size=") == NULL) {
        snprintf(url_buf, sizeof url_buf, "%s%crecv_buf_size=%d", url, strchr(url, '?') ? '&' : '?',
                 2 << 20);
        url = url_buf;
    }
    daemon_log("lcm: %s", url);
    /* LCM's file provider (lcm-logger logs, axyb-replay) reads the log as input; lcm_handle
     * fails for good at its end, which is then the end of the run. */
    d->replay = strncmp(url, "file://", 7) == 0;
    d->lcm = lcm_create(url);
    if (d->lcm == NULL) {
        if (d->cfg.lcm_url[0])
            daemon_set_error(d, "%s:%d: url: lcm_create(%s) failed", d->config_path,
                             d->cfg.lcm_url_line, url);
        else
            daemon_set_error(d, "lcm_create(%s) failed", url);
        return -1;
    }
    inputs_callbacks cb = {daemon_on_tracker, daemon_on_joints, d};
    char err[512];
    if (lcmrx_is_udpm(url)) {
        d->rx = lcmrx_open(url, (size_t)d->cfg.input_buffer_bytes, (size_t)d->cfg.max_message_size,
                           err, sizeof err);
        if (d->rx == NULL) {
            daemon_set_error(d, "%s: lcm: %s", d->config_path, err);
            return -1;
        }
    }
    d->in = inputs_open(&d->cfg, d->cfg.model.joints, d->lcm, d->rx, &cb, err, sizeof err);
    if (d->in == NULL) {
        daemon_set_error(d, "%s: inputs: %s", d->config_path, err);
        return -1;
    }
    if (d->rx) {
        if (d->cfg.commands_enabled &&
            lcmrx_subscribe(d->rx, d->cfg.command_channel, commands_on_message, d) != 0) {
            daemon_set_error(d, "cannot subscribe to %s", d->cfg.command_channel);
            return -1;
        }
        if (lcmrx_start(d->rx, err, sizeof err) != 0) {
            daemon_set_error(d, "lcm: %s", err);
            return -1;
        }
        d->lcm_fd = lcmrx_fd(d->rx);
    } else if (d->cfg.commands_enabled) {
        d->cmd_sub = lcm_subscribe(d->lcm, d->cfg.command_channel, commands_on_message, d);
        if (d->cmd_sub == NULL) {
            daemon_set_error(d, "cannot subscribe to %s", d->cfg.command_channel);
            return -1;
        }
        /* Commands come one at a time; a short queue keeps a flood on the channel small. */
        lcm_subscription_set_queue_capacity(d->cmd_sub, CMD_QUEUE);
    }
    if (d->rx == NULL)
        d->lcm_fd = lcm_get_fileno(d->lcm);
    if (d->lcm_fd < 0 || loop_watch(d->lp, d->lcm_fd) != 0) {
        daemon_set_error(d, "lcm: no descriptor to poll");
        return -1;
    }
    d->lcm_watched = 1;
    d->lcm_errors = 0;
    daemon_log("inputs: tracker %s%s%s, joints %s%s%s; commands %s", d->cfg.tracker.source,
               strcmp(d->cfg.tracker.source, "lcm") == 0 ? " " : "",
               strcmp(d->cfg.tracker.source, "lcm") == 0 ? d->cfg.tracker.channel : "",
               d->cfg.joints.source, strcmp(d->cfg.joints.source, "lcm") == 0 ? " " : "",
               strcmp(d->cfg.joints.source, "lcm") == 0 ? d->cfg.joints.channel : "",
               d->cfg.commands_enabled ? d->cfg.command_channel : "disabled");
    return 0;
}

/* Watches the drivers' current descriptors (they change across reconnects). */
void lcmlink_watch_drivers(axybd *d)
{
    int fds[2];
    inputs_fds(d->in, fds);
    for (int i = 0; i < 2; i++) {
        if (fds[i] == d->drv_fds[i])
            continue;
        if (d->drv_fds[i] >= 0)
            loop_unwatch(d->lp, d->drv_fds[i]);
        d->drv_fds[i] = -1;
        if (fds[i] >= 0 && loop_watch(d->lp, fds[i]) == 0)
            d->drv_fds[i] = fds[i];
    }
}

/* Handles what LCM has queued (at most LCM_DRAIN_MAX messages); returns how many. */
int lcmlink_handle(axybd *d)
{
    int n = 0;
    if (d->rx) {
        inputs_drain_begin(d->in);
        n = lcmrx_handle(d->rx, LCM_DRAIN_MAX);
        d->drain_busiest = inputs_drain_end(d->in);
        return n;
    }
    inputs_drain_begin(d->in);
    while (n < LCM_DRAIN_MAX && d->running) {
        int r = lcm_handle_timeout(d->lcm, 0);
        if (r > 0) {
            if (d->lcm_errors >= LCM_ERROR_LIMIT)
                daemon_clear_error(d, ERR_LCM, "lcm_handle works again");
            d->lcm_errors = 0;
            n++;
            continue;
        }
        if (r < 0 && d->replay) {
            daemon_log("end of log: exiting");
            d->running = 0;
            break;
        }
        if (r < 0 && ++d->lcm_errors == LCM_ERROR_LIMIT) {
            daemon_set_error(d, "lcm_handle keeps failing: the loop is unhealthy");
            d->last_error_src = ERR_LCM;
        }
        break;
    }
    d->drain_busiest = inputs_drain_end(d->in);
    return n;
}

/* Drains LCM, then decides whether to keep watching its descriptor.
 *
 * LCM's udpm receive thread writes one byte to the notify pipe when its queue turns non-empty,
 * so at 1 kHz + 1 kHz the loop would wake for nearly every message, and each wake-up (two
 * context switches, epoll_wait, the timer) costs more than handling the message. After a drain
 * that found messages, the descriptor is therefore left out of the epoll set for [lcm] batch_ms
 * and the timer drains again at its end: the messages of that interval are handled in one pass.
 * Pairing is by utime, so the outcome is the same; only the handling is up to batch_ms later.
 * A drain that finds nothing re-arms the descriptor, so after a quiet spell the first message
 * is handled at once; a drain that hit LCM_DRAIN_MAX re-arms it too (the pipe is still
 * readable: the loop comes straight back). LCM's queue holds LCM_QUEUE messages per channel,
 * 2.5 s at 2 kHz - far more than any batch. The file provider (replay) is never paused. */
void lcmlink_drain(axybd *d)
{
    int n = lcmlink_handle(d);
    int64_t batch_us = (int64_t)llround(d->cfg.batch_ms * 1000.0);
    if (d->lcm == NULL || d->lcm_fd < 0)
        return;
    /* No pause either when one input had a quarter of its queue waiting: [lcm] queue_capacity
     * is small (it bounds memory), and at rates that fill it within batch_ms (above ~1 kHz per
     * input with the defaults) waiting would overflow it; the loop then drains on every wake-up.
     * The udpm receiver's buffer (megabytes, seconds of input) has no such limit: it pauses
     * unless a quarter of it is in use. */
    int room = d->rx ? 4 * lcmrx_queued_bytes(d->rx) < (size_t)d->cfg.input_buffer_bytes
                     : 4 * d->drain_busiest < d->cfg.queue_capacity;
    if (batch_us > 0 && !d->replay && n > 0 && n < LCM_DRAIN_MAX && room) {
        if (d->lcm_watched && loop_unwatch(d->lp, d->lcm_fd) == 0)
            d->lcm_watched = 0;
        d->lcm_resume = loop_mono_us() + batch_us;
    } else if (!d->lcm_watched) {
        if (loop_watch(d->lp, d->lcm_fd) == 0)
            d->lcm_watched = 1;
        else
            daemon_set_error(d, "lcm: cannot watch its descriptor: %s", strerror(errno));
    }
}
