/* axybd — one publisher per stream (see source.h and station.h). */
#include "source.h"

#include <stdio.h>
#include <string.h>

static void copy_id(char *dst, const char *src)
{
    snprintf(dst, SAMPLE_ID_LEN, "%s", src);
}

/* The baseline follows the accepted samples' lead, by at most SOURCE_LEAD_RISE_PPM (up) or
 * SOURCE_LEAD_FALL_PPM (down) of the host time since the stream's previous accepted sample,
 * that time counted up to SOURCE_LEAD_STEP_US:
 * - a clock drifting by ppm, and the jitter of the host's reception (a few ms either way), are
 *   followed (faster down than up: it settles low among the jittered leads, so the samples
 *   received fastest stay within the tolerance above it);
 * - a lead stepped up under the tolerance sample by sample has to wait for it, so the steps add
 *   up until the tolerance catches them;
 * - a late batch after a stalled loop (leads lower by up to the stall) moves it by the capped
 *   step only, whatever the stall: the fresh samples after it are not judged ahead;
 * - a baseline an earlier publisher left high (it was heard first, stamped ahead, then stopped)
 *   comes down to the cell's at 10 ms per second. */
static void follow_lead(source *src, int64_t lead, int64_t now_us)
{
    int64_t dt = now_us - src->heard_us;
    if (dt < 0)
        dt = 0; /* the host clock stepped back: the baseline stays */
    if (dt > SOURCE_LEAD_STEP_US)
        dt = SOURCE_LEAD_STEP_US;
    int64_t d = lead - src->lead;
    int64_t up = dt * SOURCE_LEAD_RISE_PPM / 1000000, down = dt * SOURCE_LEAD_FALL_PPM / 1000000;
    if (d > up)
        d = up;
    else if (d < -down)
        d = -down;
    src->lead += d;
}

/* a.b.c.d:port */
static void format_sender(char *dst, size_t len, sample_sender s)
{
    snprintf(dst, len, "%u.%u.%u.%u:%u", (unsigned)(s >> 40) & 255u, (unsigned)(s >> 32) & 255u,
             (unsigned)(s >> 24) & 255u, (unsigned)(s >> 16) & 255u, (unsigned)s & 65535u);
}

source_verdict source_admit(source *src, const char *id_a, const char *id_b, sample_sender sender,
                            int64_t frame, int64_t utime, int64_t last, int64_t now_us, char *why,
                            size_t why_len)
{
    int64_t lead = utime - now_us;
    const char *reason = NULL;
    char fig[96] = "";
    if (!src->known) {
        reason = NULL;
    } else if (strcmp(src->id_a, id_a) != 0 || strcmp(src->id_b, id_b) != 0) {
        reason = "other ids";
        /* ids are up to 31 characters; 16 of each name them well enough in a message */
        snprintf(fig, sizeof fig, "'%.16s%s%.16s' instead of '%.16s%s%.16s'", id_a,
                 id_a[0] ? "/" : "", id_b, src->id_a, src->id_a[0] ? "/" : "", src->id_b);
    } else if (sender != 0 && src->sender != 0 && sender != src->sender) {
        /* Each LCM instance sends from a UDP port of its own: a second publisher on the same
         * host, with the cell's ids, counters and stamps, still differs here. */
        char a[24], b[24];
        format_sender(a, sizeof a, sender);
        format_sender(b, sizeof b, src->sender);
        reason = "other sender";
        snprintf(fig, sizeof fig, "%s instead of %s", a, b);
    } else if (frame < 0 && src->frame >= 0) {
        /* A tracker sends its counter with every sample or never: a sample without one on a
         * stream that has one is another publisher (else -1 would switch the rule off). */
        reason = "no frame counter";
        snprintf(fig, sizeof fig, "the stream's is at %lld", (long long)src->frame);
    } else if (frame >= 0 && src->frame < 0) {
        /* ... and the other way round: a made-up counter must not outrank a stream without. */
        reason = "frame counter on a stream without";
        snprintf(fig, sizeof fig, "frame %lld", (long long)frame);
    } else if (utime == last && frame >= 0 && frame == src->frame) {
        /* The tracker reported its last frame again (polled faster than it measures): a repeat
         * from the accepted publisher, not another one. */
        return SOURCE_REPEAT;
    } else if (utime <= last) {
        reason = "time not increasing";
        snprintf(fig, sizeof fig, "utime %.3f s behind the stream", (last - utime) / 1e6);
    } else if (frame >= 0 && frame <= src->frame) {
        reason = "frame counter not increasing";
        snprintf(fig, sizeof fig, "frame %lld after %lld", (long long)frame, (long long)src->frame);
    } else if (lead > SOURCE_LEAD_TOL_US && lead - src->lead > SOURCE_LEAD_TOL_US) {
        /* Judged against the stream's baseline, not its last sample, so a lead raised in steps
         * under the tolerance is caught once the steps add up to it. Only a sample ahead of the
         * host clock is judged: a replayed log's stamps are in the past. */
        reason = "stamped ahead of the stream";
        snprintf(fig, sizeof fig, "%.3f s ahead of the host clock, the stream %.3f s", lead / 1e6,
                 src->lead / 1e6);
    }
    source_verdict v = SOURCE_ACCEPT;
    /* The other publisher takes over only once the accepted one has gone quiet by the host
     * clock too: a flood of foreign samples between two of the cell's must not flip the stream
     * while the cell publishes. */
    if (reason != NULL && ++src->foreign_run >= SOURCE_RESYNC_SAMPLES &&
        now_us - src->heard_us >= SOURCE_RESYNC_SILENCE_US) {
        v = SOURCE_SWITCH; /* the accepted publisher is gone: accept this one */
        reason = NULL;
    }
    if (reason != NULL) {
        snprintf(why, why_len, "%s, %s", reason, fig);
        return SOURCE_INTERLEAVED;
    }
    if (!src->known || v == SOURCE_SWITCH) {
        src->known = 1;
        copy_id(src->id_a, id_a);
        copy_id(src->id_b, id_b);
        src->sender = sender;
        src->lead = lead;
    } else {
        follow_lead(src, lead, now_us);
        if (src->sender == 0)
            src->sender = sender; /* known from now on (a reload that moved the input to LCM) */
    }
    src->frame = frame; /* frame < 0 only on a stream without counters (the rules above) */
    src->heard_us = now_us;
    src->foreign_run = 0;
    return v;
}
