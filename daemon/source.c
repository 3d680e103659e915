/* axybd — one publisher per stream (see source.h and station.h). */
#include "source.h"

#include <stdio.h>
#include <string.h>

static void copy_id(char *dst, const char *src)
{
    snprintf(dst, SAMPLE_ID_LEN, "%s", src);
}

source_verdict source_admit(source *src, const char *id_a, const char *id_b, int64_t frame,
                            int64_t utime, int64_t last, int64_t now_us, char *why, size_t why_len)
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
    } else if (utime == last && frame >= 0 && frame == src->frame) {
        /* The tracker reported its last frame again (polled faster than it measures): a repeat
         * from the accepted publisher, not another one. */
        return SOURCE_REPEAT;
    } else if (utime <= last) {
        reason = "time not increasing";
        snprintf(fig, sizeof fig, "utime %.3f s behind the stream", (last - utime) / 1e6);
    } else if (frame >= 0 && src->frame >= 0 && frame <= src->frame) {
        reason = "frame counter not increasing";
        snprintf(fig, sizeof fig, "frame %lld after %lld", (long long)frame, (long long)src->frame);
    } else if (lead > SOURCE_LEAD_TOL_US && lead - src->lead > SOURCE_LEAD_TOL_US) {
        reason = "stamped ahead of the stream";
        snprintf(fig, sizeof fig, "%.3f s ahead of the host clock, the stream %.3f s", lead / 1e6,
                 src->lead / 1e6);
    }
    source_verdict v = SOURCE_ACCEPT;
    if (reason != NULL && ++src->foreign_run >= SOURCE_RESYNC_SAMPLES) {
        v = SOURCE_SWITCH; /* the accepted publisher is gone: accept this one */
        reason = NULL;
    }
    if (reason != NULL) {
        snprintf(why, why_len, "%s, %s", reason, fig);
        return SOURCE_INTERLEAVED;
    }
    src->known = 1;
    copy_id(src->id_a, id_a);
    copy_id(src->id_b, id_b);
    src->frame = frame;
    src->lead = lead;
    src->foreign_run = 0;
    return v;
}
