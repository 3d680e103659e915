/* The time offset between a tracker stream and a joint stream (axyb/timesync.h): recovered from
 * simulated streams (streamsim.h: FK of a smooth trajectory with a known BASE/TOOL, the tracker
 * late by a known offset, with timestamp jitter and dropouts) within a few std; ignoring the
 * offset gives a clearly worse BASE/TOOL; the interpolation is exact for quadratics; pair
 * selection keeps away from dropouts, respects the spacing and the acceleration limit; the
 * uniqueness diagnostics hold as for stations; bad input is named. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "streamsim.h"

static streamsim_config base_config(double late_ms)
{
    streamsim_config c;
    memset(&c, 0, sizeof c);
    c.seconds = 12.0; /* ~580 pairs: seconds under ASan + UBSan in Debug */
    c.tracker_hz = 200.0;
    c.joints_hz = 250.0;
    c.late_ms = late_ms;
    c.jitter_ms = 1.0;
    c.sigma_pos = 0.05;
    c.sigma_rot = 1e-4;
    c.dropouts = 3;
    c.seed = 0x1234567ull + (uint64_t)(late_ms * 10 + 1000);
    return c;
}

/* Offsets -40..+40 ms: delta within 4 std (+0.05 ms for the interpolation's own error), the
 * coarse estimate within 5 ms, BASE/TOOL close to the truth. */
static void test_offsets_recovered(void **state)
{
    (void)state;
    static const double offsets[] = {-40.0, -12.5, 0.0, 23.0, 40.0};
    for (size_t k = 0; k < sizeof offsets / sizeof offsets[0]; ++k) {
        streamsim_config cfg = base_config(offsets[k]);
        streamsim s;
        assert_int_equal(streamsim_make(&cfg, &s), 0);
        axyb_stream_options opt;
        axyb_stream_options_default(&opt);
        axyb_stream_result out;
        axyb_error err;
        axyb_status st =
            axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &out, NULL, 0, &err);
        if (st != AXYB_OK)
            fail_msg("offset %.1f: %s", offsets[k], err.message);
        double bmm, bdeg, tmm, tdeg;
        streamsim_errors(&s, &out.result, &bmm, &bdeg, &tmm, &tdeg);
        printf("offset %+6.1f ms: coarse %+7.2f  fine %+7.3f +- %.3f ms  pairs %zu  base %.3f "
               "mm %.4f deg  tool %.3f mm %.4f deg\n",
               offsets[k], out.coarse_ms, out.tracker_late_ms, out.std_ms, out.pairs, bmm, bdeg,
               tmm, tdeg);
        /* The coarse step only has to land in the refinement's basin: the slow speed profile
         * of 12 s gives a broad correlation peak. */
        assert_true(fabs(out.coarse_ms - offsets[k]) < 5.0);
        assert_true(out.std_ms > 0.0 && out.std_ms < 0.5);
        assert_true(fabs(out.tracker_late_ms - offsets[k]) < 4.0 * out.std_ms + 0.05);
        assert_true(out.pairs > 450);
        assert_true(bmm < 0.3 && tmm < 0.3 && bdeg < 0.02 && tdeg < 0.02);
        streamsim_free(&s);
    }
}

/* The same streams solved at offset 0 (what a solver that ignores the clocks does) against the
 * stream solve: the ignored offset leaves millimetres, the estimated one a fraction of that. */
static void test_ignoring_offset_is_worse(void **state)
{
    (void)state;
    streamsim_config cfg = base_config(30.0);
    streamsim s;
    assert_int_equal(streamsim_make(&cfg, &s), 0);
    axyb_stream_options opt;
    axyb_stream_options_default(&opt);
    axyb_stream_result out;
    axyb_error err;
    assert_int_equal(
        axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &out, NULL, 0, &err),
        AXYB_OK);
    double bmm, bdeg, tmm, tdeg;
    streamsim_errors(&s, &out.result, &bmm, &bdeg, &tmm, &tdeg);

    size_t m = 0;
    assert_int_equal(axyb_stream_pairs(&s.model, s.tracker, s.nt, s.joints, s.nj, 0.0, &opt, NULL,
                                       NULL, 0, &m, NULL, &err),
                     AXYB_OK);
    axyb_pair *pairs = calloc(m, sizeof *pairs);
    assert_non_null(pairs);
    size_t m2 = 0;
    assert_int_equal(axyb_stream_pairs(&s.model, s.tracker, s.nt, s.joints, s.nj, 0.0, &opt, pairs,
                                       NULL, m, &m2, NULL, &err),
                     AXYB_OK);
    assert_int_equal(m2, m);
    axyb_result naive;
    assert_int_equal(axyb_solve(pairs, m, &opt.solve, &naive, NULL, &err), AXYB_OK);
    double nbmm, nbdeg, ntmm, ntdeg;
    streamsim_errors(&s, &naive, &nbmm, &nbdeg, &ntmm, &ntdeg);
    printf("30 ms offset ignored: base %.3f mm %.4f deg, tool %.3f mm %.4f deg, rms %.3f mm\n",
           nbmm, nbdeg, ntmm, ntdeg, naive.rms_position);
    printf("30 ms offset estimated: base %.3f mm %.4f deg, tool %.3f mm %.4f deg, rms %.3f mm\n",
           bmm, bdeg, tmm, tdeg, out.result.rms_position);
    const double naive_worst = fmax(nbmm, ntmm), est_worst = fmax(bmm, tmm);
    assert_true(est_worst < 0.3);
    assert_true(naive_worst > 1.0);
    assert_true(naive_worst > 10.0 * est_worst);
    assert_true(naive.rms_position > 5.0 * out.result.rms_position);
    free(pairs);
    streamsim_free(&s);
}

/* AXYB_STREAM_SPACING_AUTO: white tracker noise gives every sample a pair (and then BASE/TOOL
 * at least as good as the default 20 ms spacing's, which keeps one sample in four); noise
 * filtered over 6 frames (a moving average: correlated up to 5 samples apart) gives a stride of
 * about that, whose residuals are nearly uncorrelated. */
static void test_auto_spacing(void **state)
{
    (void)state;
    for (int smooth = 1; smooth <= 6; smooth += 5) {
        streamsim_config cfg = base_config(23.0);
        cfg.seconds = 8.0;
        cfg.smooth = smooth;
        streamsim s;
        assert_int_equal(streamsim_make(&cfg, &s), 0);
        axyb_stream_options opt;
        axyb_stream_options_default(&opt);
        axyb_stream_result fixed, au;
        axyb_error err;
        assert_int_equal(axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &fixed,
                                           NULL, 0, &err),
                         AXYB_OK);
        assert_true(fixed.spacing_ms == 20.0);
        opt.pair_spacing_ms = AXYB_STREAM_SPACING_AUTO;
        axyb_status st =
            axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &au, NULL, 0, &err);
        if (st != AXYB_OK)
            fail_msg("auto spacing: %s", err.message);
        double fb, fbd, ft, ftd, ab, abd, at, atd;
        streamsim_errors(&s, &fixed.result, &fb, &fbd, &ft, &ftd);
        streamsim_errors(&s, &au.result, &ab, &abd, &at, &atd);
        printf("noise smoothed over %d: auto spacing %.1f ms (lag-1 autocorrelation %.3f), %zu "
               "pairs: base %.4f mm tool %.4f mm; at 20 ms %zu pairs: base %.4f mm tool %.4f mm\n",
               smooth, au.spacing_ms, au.autocorr_lag1, au.pairs, ab, at, fixed.pairs, fb, ft);
        /* The offset is refined at 20 ms either way. */
        assert_true(au.tracker_late_ms == fixed.tracker_late_ms);
        if (smooth == 1) {
            assert_true(au.spacing_ms == 0.0);
            assert_true(fabs(au.autocorr_lag1) < 0.1);
            assert_true(au.pairs > 3 * fixed.pairs);
            assert_true(ab + at < fb + ft); /* four times the pairs: better (a fixed seed) */
        } else {
            /* MA(6): autocorrelation (6 - k) / 6 at lag k, below 0.1 from k = 6 (30 ms). */
            assert_true(au.autocorr_lag1 > 0.6);
            assert_true(au.spacing_ms >= 20.0 && au.spacing_ms <= 35.0);
        }
        streamsim_free(&s);
    }
}

/* The cancel callback: polled at least at the cross-correlation and at every Gauss-Newton
 * iteration; a nonzero answer at its k-th call stops the solve with AXYB_ECANCELLED, naming the
 * step; one that never says stop changes nothing. */
typedef struct cancel_count {
    int calls, stop_at;
} cancel_count;

static int cancel_after(void *user)
{
    cancel_count *c = user;
    return ++c->calls >= c->stop_at;
}

static void test_cancel(void **state)
{
    (void)state;
    streamsim_config cfg = base_config(23.0);
    cfg.seconds = 6.0;
    streamsim s;
    assert_int_equal(streamsim_make(&cfg, &s), 0);
    axyb_stream_options opt;
    axyb_stream_options_default(&opt);
    axyb_stream_result plain, out;
    axyb_error err;
    assert_int_equal(
        axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &plain, NULL, 0, &err),
        AXYB_OK);

    cancel_count never = {0, 1 << 30};
    opt.cancel = cancel_after;
    opt.cancel_user = &never;
    assert_int_equal(
        axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &out, NULL, 0, &err),
        AXYB_OK);
    assert_true(never.calls >= 2 + plain.iterations); /* after the correlation, per iteration */
    assert_true(out.tracker_late_ms == plain.tracker_late_ms);

    for (int k = 1; k <= never.calls; ++k) {
        cancel_count at = {0, k};
        opt.cancel_user = &at;
        axyb_status st =
            axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &out, NULL, 0, &err);
        assert_int_equal(st, AXYB_ECANCELLED);
        assert_int_equal(at.calls, k); /* stopped at once */
        assert_non_null(strstr(err.message, "cancelled"));
    }
    assert_string_equal(axyb_status_name(AXYB_ECANCELLED), "cancelled");
    streamsim_free(&s);
}

/* q = a + b t + c t^2 on a non-uniform grid: the cubic Hermite with three-point derivatives
 * reproduces it exactly between the knots (an independent formula, not the library's). */
static void test_interpolation_exact_for_quadratics(void **state)
{
    (void)state;
    axyb_stream_joints js[12];
    memset(js, 0, sizeof js);
    int64_t t = 5000000;
    for (int i = 0; i < 12; ++i) {
        t += 3000 + (i % 3) * 1100; /* 3.0, 4.1, 5.2 ms steps */
        js[i].utime = t;
        const double s = (double)t * 1e-6;
        js[i].q[0] = 0.3 - 1.2 * s + 0.7 * s * s;
        js[i].q[1] = -2.0 + 0.5 * s;
    }
    axyb_error err;
    for (double tt = (double)js[1].utime; tt <= (double)js[10].utime; tt += 777.0) {
        double q[2];
        assert_int_equal(axyb_stream_interpolate(js, 12, 2, tt, 50.0, q, &err), AXYB_OK);
        const double s = tt * 1e-6;
        assert_true(fabs(q[0] - (0.3 - 1.2 * s + 0.7 * s * s)) < 1e-9);
        assert_true(fabs(q[1] - (-2.0 + 0.5 * s)) < 1e-9);
    }
    double q[2];
    assert_int_equal(axyb_stream_interpolate(js, 12, 2, (double)js[0].utime, 50.0, q, &err),
                     AXYB_EINPUT);
    assert_non_null(strstr(err.message, "outside"));
    /* A gap longer than max_gap_ms inside the cubic's support. */
    assert_int_equal(axyb_stream_interpolate(js, 12, 2, (double)js[5].utime + 100.0, 2.0, q, &err),
                     AXYB_EINPUT);
    assert_non_null(strstr(err.message, "gap"));
}

/* Pair selection: none within guard_ms of a dropout, consecutive pairs pair_spacing_ms apart at
 * least, B = FK of the joints at t - delta (against the trajectory itself), and a low max_accel
 * rejects samples. */
static void test_pair_selection(void **state)
{
    (void)state;
    streamsim_config cfg = base_config(15.0);
    cfg.jitter_ms = 0.0;
    cfg.sigma_pos = 0.0;
    cfg.sigma_rot = 0.0;
    streamsim s;
    assert_int_equal(streamsim_make(&cfg, &s), 0);
    axyb_stream_options opt;
    axyb_stream_options_default(&opt);
    opt.pair_spacing_ms = 25.0;
    size_t m = 0;
    axyb_error err;
    axyb_stream_rejects rej;
    assert_int_equal(axyb_stream_pairs(&s.model, s.tracker, s.nt, s.joints, s.nj, 15.0, &opt, NULL,
                                       NULL, 0, &m, &rej, &err),
                     AXYB_OK);
    axyb_pair *pairs = calloc(m, sizeof *pairs);
    size_t *src = calloc(m, sizeof *src);
    assert_non_null(pairs);
    assert_non_null(src);
    assert_int_equal(axyb_stream_pairs(&s.model, s.tracker, s.nt, s.joints, s.nj, 15.0, &opt, pairs,
                                       src, m, &m, &rej, &err),
                     AXYB_OK);
    assert_true(rej.invisible > 0 && rej.gap > 0 && rej.spacing > 0);
    assert_int_equal(rej.accel, 0);
    for (size_t i = 0; i < m; ++i) {
        const int64_t t = s.tracker[src[i]].utime;
        if (i > 0)
            assert_true(t - s.tracker[src[i - 1]].utime >= 25000);
        for (size_t k = 0; k < s.nt; ++k)
            if (!s.tracker[k].visible)
                assert_true(llabs(s.tracker[k].utime - t) >= 20000);
        /* B against FK of the trajectory at the true instant (no jitter here). */
        double q[AXYB_MAX_JOINTS];
        streamsim_q(&s, (double)(t - 15000) * 1e-6 - 1.0e3, q);
        axyb_transform B;
        assert_int_equal(axyb_fk(&s.model, q, 6, &B, &err), AXYB_OK);
        for (int k = 0; k < 3; ++k)
            assert_true(fabs(B.t[k] - pairs[i].B.t[k]) < 1e-3); /* mm: 4 ms cubic on sines */
    }
    /* The uniqueness checks as for stations. */
    axyb_diagnostics diag;
    assert_int_equal(axyb_check(pairs, m, AXYB_ROT_TOL, &diag, &err), AXYB_OK);

    opt.max_accel = 0.5;
    size_t m3 = 0;
    assert_int_equal(axyb_stream_pairs(&s.model, s.tracker, s.nt, s.joints, s.nj, 15.0, &opt, NULL,
                                       NULL, 0, &m3, &rej, &err),
                     AXYB_OK);
    assert_true(rej.accel > 0);
    assert_true(m3 < m);
    free(pairs);
    free(src);
    streamsim_free(&s);
}

/* Only the last joint moves: every relative rotation shares one axis, and the stream solve
 * reports the station solve's condition (Thm 3.2). */
static void test_single_axis_degenerate(void **state)
{
    (void)state;
    streamsim_config cfg = base_config(10.0);
    streamsim s;
    assert_int_equal(streamsim_make(&cfg, &s), 0);
    for (size_t i = 0; i < s.nj; ++i) {
        const double t = (double)(s.joints[i].utime) * 1e-6 - 1.0e3;
        for (int j = 0; j < 5; ++j)
            s.joints[i].q[j] = s.c[j];
        s.joints[i].q[5] = s.c[5] + 0.8 * sin(0.9 * t) + 0.3 * sin(2.3 * t);
    }
    for (size_t i = 0; i < s.nt; ++i) {
        const double t = (double)(s.tracker[i].utime - 10000) * 1e-6 - 1.0e3;
        double q[6];
        for (int j = 0; j < 5; ++j)
            q[j] = s.c[j];
        q[5] = s.c[5] + 0.8 * sin(0.9 * t) + 0.3 * sin(2.3 * t);
        axyb_transform B, A;
        axyb_fk(&s.model, q, 6, &B, NULL);
        axyb_transform_compose(&s.base, &B, &A);
        axyb_transform_compose(&A, &s.tool, &s.tracker[i].A);
    }
    axyb_stream_options opt;
    axyb_stream_options_default(&opt);
    axyb_stream_result out;
    axyb_error err;
    assert_int_equal(
        axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &out, NULL, 0, &err),
        AXYB_EDEGENERATE);
    assert_true(out.result.diag.degenerate & AXYB_DEGEN_SAME_AXIS);
    streamsim_free(&s);
}

static void expect_error(const streamsim *s, const axyb_stream_options *opt, axyb_status want,
                         int index, const char *needle)
{
    axyb_stream_result out;
    axyb_error err;
    axyb_status st =
        axyb_stream_solve(&s->model, s->tracker, s->nt, s->joints, s->nj, opt, &out, NULL, 0, &err);
    if (st != want || err.index != index || strstr(err.message, needle) == NULL)
        fail_msg("want %s index %d \"%s\", got %s index %d: %s", axyb_status_name(want), index,
                 needle, axyb_status_name(st), err.index, err.message);
}

static void test_bad_input_named(void **state)
{
    (void)state;
    streamsim_config cfg = base_config(20.0);
    cfg.seconds = 6.0;
    streamsim s;
    assert_int_equal(streamsim_make(&cfg, &s), 0);
    axyb_stream_options opt;
    axyb_stream_options_default(&opt);

    /* Non-monotonic times, in each stream. */
    int64_t keep = s.tracker[37].utime;
    s.tracker[37].utime = s.tracker[36].utime;
    expect_error(&s, &opt, AXYB_EINPUT, 37, "tracker sample 37: utime");
    s.tracker[37].utime = keep;
    keep = s.joints[101].utime;
    s.joints[101].utime = s.joints[100].utime - 5;
    expect_error(&s, &opt, AXYB_EINPUT, 101, "joint sample 101: utime");
    s.joints[101].utime = keep;

    /* NaN in each stream; an invisible sample's A is not looked at. */
    double kq = s.joints[55].q[2];
    s.joints[55].q[2] = NAN;
    expect_error(&s, &opt, AXYB_EINPUT, 55, "joint sample 55: q3 is not finite");
    s.joints[55].q[2] = kq;
    double kt = s.tracker[80].A.t[1];
    s.tracker[80].A.t[1] = NAN;
    expect_error(&s, &opt, AXYB_EINPUT, 80, "tracker sample 80: A translation");
    s.tracker[80].visible = 0;
    axyb_stream_result out;
    axyb_error err;
    assert_int_equal(
        axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &out, NULL, 0, &err),
        AXYB_OK);
    s.tracker[80].A.t[1] = kt;
    s.tracker[80].visible = 1;
    s.tracker[90].A.R[0] = 1.5;
    expect_error(&s, &opt, AXYB_EINPUT, 90, "tracker sample 90: A rotation");
    s.tracker[90].visible = 0;

    /* Too short: 3 samples, then less overlap than the search range needs. */
    axyb_stream_result o2;
    assert_int_equal(
        axyb_stream_solve(&s.model, s.tracker, 3, s.joints, s.nj, &opt, &o2, NULL, 0, &err),
        AXYB_EDEGENERATE);
    assert_non_null(strstr(err.message, "too short"));
    assert_int_equal(
        axyb_stream_solve(&s.model, s.tracker, 150, s.joints, 190, &opt, &o2, NULL, 0, &err),
        AXYB_EDEGENERATE);
    assert_non_null(strstr(err.message, "too short"));

    /* Offset outside the search range. */
    axyb_stream_options narrow = opt;
    narrow.max_offset_ms = 8.0;
    expect_error(&s, &narrow, AXYB_EDEGENERATE, -1, "outside the search range");

    /* No motion: the robot at rest. */
    for (size_t i = 0; i < s.nj; ++i)
        memcpy(s.joints[i].q, s.joints[0].q, sizeof s.joints[0].q);
    expect_error(&s, &opt, AXYB_EDEGENERATE, -1, "no motion");

    /* Bad options and arguments. */
    axyb_stream_options bad = opt;
    bad.grid_ms = 0.0;
    expect_error(&s, &bad, AXYB_EINVAL, -1, "grid_ms");
    assert_int_equal(axyb_stream_solve(&s.model, NULL, 5, s.joints, s.nj, &opt, &o2, NULL, 0, &err),
                     AXYB_EINVAL);
    streamsim_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_interpolation_exact_for_quadratics),
        cmocka_unit_test(test_bad_input_named),
        cmocka_unit_test(test_pair_selection),
        cmocka_unit_test(test_single_axis_degenerate),
        cmocka_unit_test(test_cancel),
        cmocka_unit_test(test_auto_spacing),
        cmocka_unit_test(test_ignoring_offset_is_worse),
        cmocka_unit_test(test_offsets_recovered),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
