/* axybd — commands (axyb_command_t on [commands] channel): admitted when signed with the
 * [commands] key, fresh and not replayed, then executed. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include <sodium.h>

#include "axyb_command_t.h"
#include "axybd_internal.h"

/* A command not obeyed: counted, in last_error, and logged once a second at most (a flood of
 * forged commands must not flood the log). */
static void refuse_command(axybd *d, const char *channel, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void refuse_command(axybd *d, const char *channel, const char *fmt, ...)
{
    char why[200];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, sizeof why, fmt, ap);
    va_end(ap);
    d->refused_commands++;
    snprintf(d->last_error, sizeof d->last_error, "%s: command refused: %s", channel, why);
    int64_t now = loop_mono_us();
    if (d->refused_logged_mono == 0 || now - d->refused_logged_mono >= 1000000) {
        daemon_log("%s (%llu refused in all)", d->last_error,
                   (unsigned long long)d->refused_commands);
        d->refused_logged_mono = now;
    }
}

/* 0 when the command may be obeyed: signed with the [commands] key, within COMMAND_WINDOW_US of
 * the host clock, and not seen before (its MAC is remembered while its utime is in the window,
 * so a captured datagram sent again is refused). */
static int admit_command(axybd *d, const char *channel, const lcm_recv_buf_t *rbuf, int used,
                         const axyb_command_t *c)
{
    axyb_auth_result r = axyb_auth_verify_encoded(&d->cfg.command_key, rbuf->data, (size_t)used);
    if (r != AXYB_AUTH_OK) {
        refuse_command(d, channel, "%s", axyb_auth_result_name(r));
        return -1;
    }
    int64_t now = loop_real_us();
    if (c->utime < d->started_real) {
        refuse_command(d, channel, "sent before this axybd started (a replay across a restart)");
        return -1;
    }
    if (c->utime < now - COMMAND_WINDOW_US) {
        refuse_command(d, channel, "stale: sent %.1f s ago (at most %d s)", (now - c->utime) / 1e6,
                       COMMAND_WINDOW_US / 1000000);
        return -1;
    }
    if (c->utime > now + COMMAND_WINDOW_US) {
        refuse_command(d, channel, "stamped %.1f s ahead of this host's clock (at most %d s)",
                       (c->utime - now) / 1e6, COMMAND_WINDOW_US / 1000000);
        return -1;
    }
    int k = 0;
    for (int i = 0; i < d->n_seen; i++) /* forget what the window has left behind */
        if (d->seen[i].utime >= now - COMMAND_WINDOW_US)
            d->seen[k++] = d->seen[i];
    d->n_seen = k;
    for (int i = 0; i < d->n_seen; i++) {
        if (sodium_memcmp(d->seen[i].mac, c->mac, AXYB_AUTH_MAC_BYTES) == 0) {
            refuse_command(d, channel, "replayed (this command was obeyed already)");
            return -1;
        }
    }
    if (d->n_seen == COMMANDS_SEEN) {
        refuse_command(d, channel, "more than %d commands within %d s", COMMANDS_SEEN,
                       2 * COMMAND_WINDOW_US / 1000000);
        return -1;
    }
    d->seen[d->n_seen].utime = c->utime;
    memcpy(d->seen[d->n_seen].mac, c->mac, AXYB_AUTH_MAC_BYTES);
    d->n_seen++;
    return 0;
}

/* SOLVE in mode continuous or both: the continuous solve starts now (on the worker, or as soon
 * as it has finished the one it runs), not at the next solve_interval_s; its result is published
 * when it is ready (daemon_continuous). 0, or -1 when the window is too short (last_error). */
static int solve_continuous(axybd *d)
{
    size_t nt, nj, cap;
    continuous_window(d->cont, &nt, &nj, &cap);
    if (continuous_request(d->cont) != 0) {
        daemon_set_error(d,
                         "command: solve: the continuous window has %zu tracker / %zu joint "
                         "samples: nothing to solve yet",
                         nt, nj);
        return -1;
    }
    int started = continuous_tick(d->cont, loop_mono_us());
    daemon_log("command: solve: continuous solve of %zu tracker / %zu joint samples %s", nt, nj,
               started ? "started" : "queued (the worker is busy with the last one)");
    return 0;
}

static void exclude_pair(axybd *d, int32_t k, int excluded)
{
    const char *what = excluded ? "drop" : "undrop";
    if (store_exclude(d->store, k, excluded) != 0) {
        daemon_set_error(d, "command: %s pair %d: no such pair (%d pairs)", what, (int)k,
                         store_count(d->store));
        return;
    }
    daemon_log("command: %s pair %d: %s the solves (kept in pairs.json; %d of %d excluded)", what,
               (int)k, excluded ? "excluded from" : "back in", store_excluded(d->store),
               store_count(d->store));
    daemon_save_pairs(d);
    daemon_solve(d, 1);
}

void commands_on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    axybd *d = user;
    axyb_command_t c;
    if (rbuf->data_size > (uint32_t)d->cfg.max_message_size) {
        d->oversize_commands++;
        return;
    }
    int used = axyb_command_t_decode(rbuf->data, 0, (int)rbuf->data_size, &c);
    if (used < 0) {
        d->undecodable_commands++;
        snprintf(d->last_error, sizeof d->last_error, "%s: undecodable payload", channel);
        return;
    }
    int ok = admit_command(d, channel, rbuf, used, &c) == 0;
    int8_t cmd = c.command;
    int32_t k = c.pair_index;
    axyb_command_t_decode_cleanup(&c);
    if (!ok)
        return;
    switch (cmd) {
    case AXYB_COMMAND_T_CAPTURE:
        daemon_log("command: capture");
        station_capture(d->st);
        daemon_drain_station(d);
        break;
    case AXYB_COMMAND_T_SOLVE:
        daemon_log("command: solve");
        /* mode both: the station solve too, as in mode stations; continuous: a window too short
         * to solve republishes what there is, as a SOLVE without pairs does */
        if ((d->cont ? solve_continuous(d) : -1) != 0 ||
            d->cfg.station_mode != CONFIG_MODE_CONTINUOUS)
            daemon_solve(d, 1);
        break;
    case AXYB_COMMAND_T_RESET: {
        /* Nothing is destroyed: the pairs go to the archive first, or the reset is refused. */
        char path[4608] = "", msg[512];
        int n = store_count(d->store);
        if (n > 0 && store_archive(d->store, path, sizeof path, msg, sizeof msg) != 0) {
            daemon_set_error(d, "command: reset refused: cannot archive the %d pairs: %s", n, msg);
            break;
        }
        daemon_log("command: reset (%d pairs archived%s%s)", n, n ? " as " : "", path);
        store_clear(d->store);
        drift_reset(d);
        daemon_save_pairs_restart(d); /* no pairs.json.bak of the archived pairs */
        if (d->cont)
            continuous_clear(d->cont); /* the motion before the reset is not solved with */
        /* The guidance was of the archived pairs: what the new collection needs, from scratch. */
        d->guide_after_reset = 1;
        daemon_guide(d);
        break;
    }
    case AXYB_COMMAND_T_DROP_PAIR:
        exclude_pair(d, k, 1);
        break;
    case AXYB_COMMAND_T_UNDROP:
        exclude_pair(d, k, 0);
        break;
    case AXYB_COMMAND_T_SAVE:
        daemon_log("command: save");
        daemon_save_pairs(d);
        daemon_save_calibration(d);
        break;
    default:
        daemon_set_error(d, "%s: unknown command %d", channel, (int)cmd);
        break;
    }
}
