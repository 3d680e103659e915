/* axyb-solve --streams (issue 13): parse both CSVs (axyb/streams.h), check them with the file
 * lines at hand, estimate the offset and solve (axyb_stream_solve), print the calibration JSON
 * with its "time_offset" block. */
#include "solve_streams.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "axyb/formats.h"
#include "axyb/streams.h"
#include "escape.h"

enum { S_OK = 0, S_FAIL = 1, S_INPUT = 2, S_DEGENERATE = 3 };

static void located(const char *name, int line, const char *message)
{
    escape_fputs(name, stderr);
    if (line > 0)
        fprintf(stderr, ":%d", line);
    fputs(": ", stderr);
    escape_fputs(message, stderr);
    fputc('\n', stderr);
}

static int print_json(char *json)
{
    if (json == NULL) {
        fputs("axyb-solve: out of memory formatting the JSON\n", stderr);
        return S_FAIL;
    }
    int bad = fputs(json, stdout) < 0 || fputc('\n', stdout) < 0 || fflush(stdout) != 0;
    free(json);
    if (bad) {
        fputs("axyb-solve: writing stdout failed\n", stderr);
        return S_FAIL;
    }
    return S_OK;
}

/* How the solve treated a stream's stamps (timesync.h, step 0), for the report line. */
static const char *clock_word(axyb_clock_state s)
{
    switch (s) {
    case AXYB_CLOCK_FITTED:
        return "fitted to their clock";
    case AXYB_CLOCK_SHORT:
        return "as given (too few to fit)";
    case AXYB_CLOCK_IRREGULAR:
        return "as given (not periodic)";
    case AXYB_CLOCK_REJECTED:
        return "as given (the pairs fit them better than the clock's)";
    default:
        return "as given";
    }
}

/* A stream's stamps replaced by its fitted clock's, as axyb_stream_solve did: n items of `size`
 * bytes, each starting with its int64_t utime (axyb_stream_pose, axyb_stream_joints); 0, or -1
 * out of memory. */
static int refit(void *items, size_t n, size_t size)
{
    int64_t *u = calloc(n ? n : 1, sizeof *u);
    if (u == NULL)
        return -1;
    for (size_t i = 0; i < n; ++i)
        memcpy(&u[i], (char *)items + i * size, sizeof *u);
    axyb_stream_clock ck;
    axyb_error err;
    if (axyb_stream_clock_fit(u, n, u, &ck, &err) == AXYB_OK)
        for (size_t i = 0; i < n; ++i)
            memcpy((char *)items + i * size, &u[i], sizeof *u);
    free(u);
    return 0;
}

/* The tracker line of pair `index` of a failed solve, or 0 when it cannot be established. The
 * solve stops at several stages, each with its own pairs; the pairs are formed again at the
 * offset and spacing `out` holds (on the clocks' stamps it kept) and solved alone: only when that
 * gives the same status for the same pair are they the failing solve's, and the line is its. */
static int failed_pair_line(const axyb_robot_model *model, axyb_tracker_stream *ts,
                            axyb_joint_stream *js, const axyb_stream_options *so,
                            const axyb_stream_result *out, axyb_status st, int index)
{
    if (index < 0 || out->pairs == 0 || ts->count == 0)
        return 0;
    if ((out->tracker_clock.state == AXYB_CLOCK_FITTED &&
         refit(ts->samples, ts->count, sizeof *ts->samples) != 0) ||
        (out->joints_clock.state == AXYB_CLOCK_FITTED &&
         refit(js->samples, js->count, sizeof *js->samples) != 0))
        return 0;
    axyb_pair *pairs = calloc(ts->count, sizeof *pairs);
    size_t *src = calloc(ts->count, sizeof *src);
    int line = 0;
    axyb_stream_options o = *so;
    o.pair_spacing_ms = out->spacing_ms;
    size_t m = 0;
    axyb_error err;
    axyb_result r;
    if (pairs != NULL && src != NULL &&
        axyb_stream_pairs(model, ts->samples, ts->count, js->samples, js->count,
                          out->tracker_late_ms, &o, pairs, src, ts->count, &m, NULL,
                          &err) == AXYB_OK &&
        (size_t)index < m && axyb_solve(pairs, m, &so->solve, &r, NULL, &err) == st &&
        err.index == index)
        line = ts->lines[src[index]];
    free(pairs);
    free(src);
    return line;
}

int solve_streams(const char *tname, const char *tracker_text, size_t tlen, const char *jname,
                  const char *joints_text, size_t jlen, const axyb_robot_model *model,
                  const axyb_options *opt, double max_offset_ms, double pair_spacing_ms)
{
    axyb_tracker_stream ts;
    axyb_joint_stream js;
    axyb_error err;
    if (axyb_tracker_csv_parse(tracker_text, tlen, opt->tol, &ts, &err) != AXYB_OK) {
        located(tname, err.line, err.message);
        return err.status == AXYB_ENOMEM ? S_FAIL : S_INPUT;
    }
    if (axyb_joints_csv_parse(joints_text, jlen, model->joints, &js, &err) != AXYB_OK) {
        located(jname, err.line, err.message);
        axyb_tracker_stream_free(&ts);
        return err.status == AXYB_ENOMEM ? S_FAIL : S_INPUT;
    }
    int rc = S_OK;
    axyb_pair *pairs = NULL;
    size_t *src = NULL;
    int *lines = NULL;
    axyb_residual *res = NULL;
    /* The checks first, here, where the sample index maps back to a file line. */
    if (axyb_stream_check_tracker(ts.samples, ts.count, opt->tol, &err) != AXYB_OK) {
        located(tname, err.index >= 0 ? ts.lines[err.index] : 0, err.message);
        rc = S_INPUT;
        goto done;
    }
    if (axyb_stream_check_joints(js.samples, js.count, model->joints, &err) != AXYB_OK) {
        located(jname, err.index >= 0 ? js.lines[err.index] : 0, err.message);
        rc = S_INPUT;
        goto done;
    }
    axyb_stream_options so;
    axyb_stream_options_default(&so);
    so.solve = *opt;
    so.max_offset_ms = max_offset_ms;
    so.pair_spacing_ms = pair_spacing_ms;
    res = calloc(ts.count ? ts.count : 1, sizeof *res);
    pairs = calloc(ts.count ? ts.count : 1, sizeof *pairs);
    src = calloc(ts.count ? ts.count : 1, sizeof *src);
    lines = calloc(ts.count ? ts.count : 1, sizeof *lines);
    if (res == NULL || pairs == NULL || src == NULL || lines == NULL) {
        fputs("axyb-solve: out of memory\n", stderr);
        rc = S_FAIL;
        goto done;
    }
    axyb_stream_result out;
    axyb_status st = axyb_stream_solve(model, ts.samples, ts.count, js.samples, js.count, &so, &out,
                                       res, ts.count, &err);
    if (st != AXYB_OK) {
        const int degenerate = st == AXYB_EDEGENERATE;
        /* An input error naming a pair: at its tracker sample's line where it can be found. */
        const int line =
            st == AXYB_EINPUT ? failed_pair_line(model, &ts, &js, &so, &out, st, err.index) : 0;
        if (line > 0) {
            located(tname, line, err.message);
            rc = S_INPUT;
            goto done;
        }
        fputs("axyb-solve: ", stderr);
        escape_fputs(tname, stderr);
        fputs(" + ", stderr);
        escape_fputs(jname, stderr);
        fputs(degenerate ? ": degenerate data: " : ": ", stderr);
        escape_fputs(err.message, stderr);
        fputc('\n', stderr);
        /* A condition of the pairs comes with the station solve's diagnostics. */
        const int has_diag = degenerate && out.result.diag.degenerate != 0;
        rc = print_json(
            axyb_failure_json(st, err.message, out.pairs, has_diag ? &out.result.diag : NULL));
        if (rc == S_OK)
            rc = degenerate ? S_DEGENERATE : st == AXYB_EINPUT ? S_INPUT : S_FAIL;
        goto done;
    }
    /* The same selection again, for the tracker line of each pair's residual: on the stamps the
     * solve used (its clock fit, where it kept one; the fit is deterministic). */
    if ((out.tracker_clock.state == AXYB_CLOCK_FITTED &&
         refit(ts.samples, ts.count, sizeof *ts.samples) != 0) ||
        (out.joints_clock.state == AXYB_CLOCK_FITTED &&
         refit(js.samples, js.count, sizeof *js.samples) != 0)) {
        fputs("axyb-solve: out of memory\n", stderr);
        rc = S_FAIL;
        goto done;
    }
    size_t m = 0;
    so.pair_spacing_ms = out.spacing_ms; /* what auto chose */
    if (axyb_stream_pairs(model, ts.samples, ts.count, js.samples, js.count, out.tracker_late_ms,
                          &so, pairs, src, ts.count, &m, NULL, &err) != AXYB_OK ||
        m != out.pairs) {
        fputs("axyb-solve: internal error: the pair selection changed\n", stderr);
        rc = S_FAIL;
        goto done;
    }
    for (size_t i = 0; i < m; ++i)
        lines[i] = ts.lines[src[i]];
    fprintf(stderr,
            "axyb-solve: tracker late by %.3f ms (std %.3f; coarse %.2f, correlation %.3f), %zu "
            "pairs (spacing %g ms) from %zu tracker and %zu joint samples\n",
            out.tracker_late_ms, out.std_ms, out.coarse_ms, out.coarse_peak, out.pairs,
            out.spacing_ms, ts.count, js.count);
    fprintf(stderr,
            "axyb-solve: stamps: tracker %s (period %.1f us, jitter rms %.0f us), joints %s "
            "(period %.1f us, jitter rms %.0f us)\n",
            clock_word(out.tracker_clock.state), out.tracker_clock.period_us,
            out.tracker_clock.residual_rms_us, clock_word(out.joints_clock.state),
            out.joints_clock.period_us, out.joints_clock.residual_rms_us);
    char *json = axyb_calibration_json_lines(&out.result, res, m, lines);
    char *with = json ? axyb_time_offset_json_append(json, out.tracker_late_ms, out.std_ms) : NULL;
    free(json);
    rc = print_json(with);
done:
    free(res);
    free(pairs);
    free(src);
    free(lines);
    axyb_tracker_stream_free(&ts);
    axyb_joint_stream_free(&js);
    return rc;
}
