/* The clock fit of step 0 (axyb_stream_clock_fit, axyb_stream_options.dejitter; timesync.h):
 * jittered stamps of a periodic stream come back close to their true instants (the residual
 * against the known jitter), through gaps, a drifting rate and delayed stamps, with no stamp
 * made worse; streams that are not periodic (a rate change, irregular spacing, too few samples)
 * keep their stamps, and a solve on them is the solve without the fit; at 1 ms of jitter the
 * stream solve with the fit reaches a BASE/TOOL rotation bound it missed without it. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "streamsim.h"

static streamsim_config config(double seconds, double jitter_ms, uint64_t seed)
{
    streamsim_config c;
    memset(&c, 0, sizeof c);
    c.seconds = seconds;
    c.tracker_hz = 200.0;
    c.joints_hz = 250.0;
    c.late_ms = 23.0;
    c.jitter_ms = jitter_ms;
    c.sigma_pos = 0.05;
    c.sigma_rot = 1e-4;
    c.dropouts = 3;
    c.seed = seed;
    return c;
}

static double rms_against(const int64_t *u, const double *truth, size_t n)
{
    double s = 0;
    for (size_t i = 0; i < n; ++i)
        s += ((double)u[i] - truth[i]) * ((double)u[i] - truth[i]);
    return sqrt(s / (double)n);
}

/* streamsim's tracker: true instants on a 5 ms grid, stamps late by 23 ms plus 1 ms Gaussian
 * jitter. The fit finds the period, reports the jitter it removed, and leaves ~1/40 of it; the
 * jitter-free joint stream is left as it was. */
static void test_jitter_removed(void **state)
{
    (void)state;
    streamsim_config cfg = config(12.0, 1.0, 0xc10c0001ull);
    streamsim s;
    assert_int_equal(streamsim_make(&cfg, &s), 0);
    int64_t *u = calloc(s.nt, sizeof *u), *f = calloc(s.nt, sizeof *f);
    double *truth = calloc(s.nt, sizeof *truth);
    assert_true(u != NULL && f != NULL && truth != NULL);
    for (size_t i = 0; i < s.nt; ++i) {
        u[i] = s.tracker[i].utime;
        truth[i] = (1.0e3 + (double)i / cfg.tracker_hz) * 1e6 + cfg.late_ms * 1e3;
    }
    axyb_stream_clock ck;
    axyb_error err;
    assert_int_equal(axyb_stream_clock_fit(u, s.nt, f, &ck, &err), AXYB_OK);
    const double given = rms_against(u, truth, s.nt), fitted = rms_against(f, truth, s.nt);
    printf("tracker: period %.3f us, residual rms %.1f us, kept %zu, max shift %.0f us; stamps - "
           "truth rms %.1f us given, %.1f us fitted\n",
           ck.period_us, ck.residual_rms_us, ck.kept, ck.max_shift_us, given, fitted);
    assert_int_equal(ck.state, AXYB_CLOCK_FITTED);
    assert_int_equal(ck.n, s.nt);
    assert_true(fabs(ck.period_us - 5000.0) < 1.0);
    /* The jitter the fit saw is the simulated one (1 ms std, clipped at 2 ms: the MAD's estimate
     * is that of the unclipped std). */
    assert_true(ck.residual_rms_us > 900.0 && ck.residual_rms_us < 1100.0);
    assert_true(given > 900.0);
    assert_true(fitted < 60.0);
    assert_true(ck.max_shift_us <= 2300.0);
    free(u);
    free(f);
    free(truth);

    /* The joints: on their grid to the microsecond already. */
    u = calloc(s.nj, sizeof *u);
    f = calloc(s.nj, sizeof *f);
    assert_true(u != NULL && f != NULL);
    for (size_t i = 0; i < s.nj; ++i)
        u[i] = s.joints[i].utime;
    assert_int_equal(axyb_stream_clock_fit(u, s.nj, f, &ck, &err), AXYB_OK);
    assert_int_equal(ck.state, AXYB_CLOCK_FITTED);
    assert_true(fabs(ck.period_us - 4000.0) < 0.01);
    assert_true(ck.residual_rms_us < 1.0);
    for (size_t i = 0; i < s.nj; ++i)
        assert_true(llabs(f[i] - u[i]) <= 1);
    free(u);
    free(f);
    streamsim_free(&s);
}

/* A sensor clock 50 ppm fast whose rate drifts by 20 ppm over the minute, 0.3 ms of host jitter,
 * a 1.5 s gap (samples not delivered), and 1% of the stamps delayed by a further 2.5-3 ms. The
 * fit follows the drift through the gap; no stamp ends further from its true instant than it
 * was (but for the fit's own ~0.01 ms), the delayed ones are kept as they were. */
static void test_drift_gap_outliers(void **state)
{
    (void)state;
    const size_t total = 12000;
    int64_t *u = calloc(total, sizeof *u), *f = calloc(total, sizeof *f);
    double *truth = calloc(total, sizeof *truth);
    char *late = calloc(total, 1);
    assert_true(u != NULL && f != NULL && truth != NULL && late != NULL);
    streamsim_rng r = {0xd41f7ull};
    size_t n = 0, nlate = 0;
    for (size_t k = 0; k < total; ++k) {
        if (k >= 5000 && k < 5300)
            continue; /* the gap */
        const double T = 5000.0 * (1.0 - 50e-6), drift = 20e-6 / (double)total;
        const double tau = 1.7e15 + (double)k * T * (1.0 + 0.5 * drift * (double)k);
        double jit = 300.0 * streamsim_normal(&r);
        jit = jit > 900.0 ? 900.0 : jit < -900.0 ? -900.0 : jit;
        late[n] = streamsim_uniform(&r) < 0.01;
        if (late[n]) {
            jit += 2500.0 + 500.0 * streamsim_uniform(&r);
            ++nlate;
        }
        truth[n] = tau;
        u[n] = (int64_t)llround(tau + jit);
        ++n;
    }
    axyb_stream_clock ck;
    axyb_error err;
    assert_int_equal(axyb_stream_clock_fit(u, n, f, &ck, &err), AXYB_OK);
    double s_in = 0, s_given = 0, worst = 0;
    size_t nin = 0;
    for (size_t i = 0; i < n; ++i) {
        const double eg = fabs((double)u[i] - truth[i]), ef = fabs((double)f[i] - truth[i]);
        worst = fmax(worst, ef - eg);
        if (late[i]) {
            assert_true(f[i] == u[i]); /* a delayed stamp is kept */
            continue;
        }
        s_in += ef * ef;
        s_given += eg * eg;
        ++nin;
    }
    printf("drifting clock: period %.4f us, residual rms %.1f us, kept %zu (%zu delayed); stamps "
           "- truth rms %.1f us given, %.1f us fitted; worst change %+.1f us\n",
           ck.period_us, ck.residual_rms_us, ck.kept, nlate, sqrt(s_given / (double)nin),
           sqrt(s_in / (double)nin), worst);
    assert_int_equal(ck.state, AXYB_CLOCK_FITTED);
    assert_true(ck.residual_rms_us > 250.0 && ck.residual_rms_us < 350.0);
    assert_true(ck.kept >= nlate && ck.kept < nlate + 20);
    assert_true(sqrt(s_in / (double)nin) < 20.0);
    assert_true(worst < 50.0);
    free(u);
    free(f);
    free(truth);
    free(late);
}

static void expect_left_alone(const int64_t *u, size_t n, axyb_clock_state want, const char *what)
{
    int64_t *f = calloc(n ? n : 1, sizeof *f);
    assert_non_null(f);
    axyb_stream_clock ck;
    axyb_error err;
    assert_int_equal(axyb_stream_clock_fit(u, n, f, &ck, &err), AXYB_OK);
    printf("%s: state %d, period %.1f us, residual rms %.1f us, kept %zu of %zu\n", what,
           (int)ck.state, ck.period_us, ck.residual_rms_us, ck.kept, ck.n);
    assert_int_equal(ck.state, want);
    assert_true(ck.max_shift_us == 0.0);
    for (size_t i = 0; i < n; ++i)
        assert_true(f[i] == u[i]);
    free(f);
}

/* Streams that are not periodic keep their stamps: 200 Hz that becomes 130 Hz halfway, spacing
 * uniform in 2-8 ms, 20 samples; and stamps that do not increase are named. */
static void test_not_periodic_left_alone(void **state)
{
    (void)state;
    const size_t n = 8000;
    int64_t *u = calloc(n, sizeof *u);
    assert_non_null(u);
    streamsim_rng r = {0x1e9ull};
    double t = 1.0e12;
    for (size_t i = 0; i < n; ++i) {
        t += i < n / 2 ? 5000.0 : 1e6 / 130.0;
        u[i] = (int64_t)llround(t + 200.0 * streamsim_normal(&r));
    }
    expect_left_alone(u, n, AXYB_CLOCK_IRREGULAR, "200 Hz then 130 Hz");
    t = 1.0e12;
    for (size_t i = 0; i < n; ++i) {
        t += 2000.0 + 6000.0 * streamsim_uniform(&r);
        u[i] = (int64_t)llround(t);
    }
    expect_left_alone(u, n, AXYB_CLOCK_IRREGULAR, "spacing U[2, 8] ms");
    expect_left_alone(u, 20, AXYB_CLOCK_SHORT, "20 samples");

    int64_t f[4];
    const int64_t back[4] = {10, 20, 20, 30};
    axyb_stream_clock ck;
    axyb_error err;
    assert_int_equal(axyb_stream_clock_fit(back, 4, f, &ck, &err), AXYB_EINPUT);
    assert_int_equal(err.index, 2);
    assert_non_null(strstr(err.message, "sample 2"));
    assert_int_equal(axyb_stream_clock_fit(NULL, 4, f, &ck, &err), AXYB_EINVAL);
    free(u);
}

/* Software-timed trackers, stamped at their true instants (plus jitter) that wander off the
 * period: by +-0.35 periods, not periodic by the stamps alone; by +-0.25 periods
 * (0.3 ms jitter), periodic-looking, but the pairs fit its given stamps better. Either way the
 * solve leaves them alone and gives exactly what it gives without the fit. */
static void test_irregular_solve_unchanged(void **state)
{
    (void)state;
    for (int c = 0; c < 2; ++c) {
        streamsim_config cfg = config(12.0, c == 0 ? 0.0 : 0.3, 0x1eeeull);
        cfg.irregular = c == 0 ? 0.7 : 0.5;
        streamsim s;
        assert_int_equal(streamsim_make(&cfg, &s), 0);
        axyb_stream_options opt;
        axyb_stream_options_default(&opt);
        axyb_stream_result on, off;
        axyb_error err;
        assert_int_equal(
            axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &on, NULL, 0, &err),
            AXYB_OK);
        opt.dejitter = 0;
        assert_int_equal(
            axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &off, NULL, 0, &err),
            AXYB_OK);
        printf(
            "irregular tracker: clock state %d (rms %.0f us of %.0f), delta %+.3f ms, joints %d\n",
            (int)on.tracker_clock.state, on.tracker_clock.residual_rms_us,
            on.tracker_clock.period_us, on.tracker_late_ms, (int)on.joints_clock.state);
        assert_int_equal(on.tracker_clock.state,
                         c == 0 ? AXYB_CLOCK_IRREGULAR : AXYB_CLOCK_REJECTED);
        assert_int_equal(off.tracker_clock.state, AXYB_CLOCK_OFF);
        assert_int_equal(off.tracker_clock.n, s.nt);
        /* The joints are periodic and jitter-free: fitted, but to the same microseconds. */
        assert_int_equal(on.joints_clock.state, AXYB_CLOCK_FITTED);
        assert_true(on.joints_clock.max_shift_us <= 1.0);
        assert_true(on.tracker_late_ms == off.tracker_late_ms);
        assert_true(memcmp(&on.result.X, &off.result.X, sizeof on.result.X) == 0);
        assert_true(memcmp(&on.result.Y, &off.result.Y, sizeof on.result.Y) == 0);
        streamsim_free(&s);
    }
}

/* At 1 ms of jitter (15 s, three seeds), what the fit reliably buys: the rotations of BASE and
 * TOOL (the larger per seed, mean over seeds) under BOUND_DEG, which the same streams without the
 * fit miss, and delta's std roughly halved, delta within 4 std. Positions, noise-limited in 15 s
 * (the fit gains ~15% in the mean at 60 s, bench/timesync/README.md, and loses on some seeds),
 * only within the 0.1 mm either way. */
#define BOUND_DEG 0.0017
static void test_accuracy_at_1ms(void **state)
{
    (void)state;
    double deg_on = 0, deg_off = 0, std_on = 0, std_off = 0;
    for (uint64_t k = 0; k < 3; ++k) {
        streamsim_config cfg = config(15.0, 1.0, 0xacc0ull + k);
        streamsim s;
        assert_int_equal(streamsim_make(&cfg, &s), 0);
        axyb_stream_options opt;
        axyb_stream_options_default(&opt);
        axyb_stream_result out;
        axyb_error err;
        for (int dj = 1; dj >= 0; --dj) {
            opt.dejitter = dj;
            if (axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &opt, &out, NULL, 0,
                                  &err) != AXYB_OK)
                fail_msg("seed %d: %s", (int)k, err.message);
            double bmm, bdeg, tmm, tdeg;
            streamsim_errors(&s, &out.result, &bmm, &bdeg, &tmm, &tdeg);
            const double d = fabs(out.tracker_late_ms - cfg.late_ms);
            printf("seed %d, clock fit %s: |delta - D| %.4f ms (std %.4f), base %.4f mm %.5f deg, "
                   "tool %.4f mm %.5f deg\n",
                   (int)k, dj ? "on " : "off", d, out.std_ms, bmm, bdeg, tmm, tdeg);
            assert_true(d < 4.0 * out.std_ms);
            assert_true(bmm < 0.1 && tmm < 0.1);
            if (dj) {
                assert_int_equal(out.tracker_clock.state, AXYB_CLOCK_FITTED);
                deg_on += fmax(bdeg, tdeg) / 3.0;
                std_on += out.std_ms / 3.0;
            } else {
                assert_int_equal(out.tracker_clock.state, AXYB_CLOCK_OFF);
                deg_off += fmax(bdeg, tdeg) / 3.0;
                std_off += out.std_ms / 3.0;
            }
        }
        streamsim_free(&s);
    }
    printf("mean rotation error %.5f deg with the fit, %.5f deg without (bound %.4f); mean delta "
           "std %.4f ms with, %.4f ms without\n",
           deg_on, deg_off, BOUND_DEG, std_on, std_off);
    assert_true(deg_on < BOUND_DEG);
    assert_true(deg_off > BOUND_DEG);
    assert_true(std_on < 0.6 * std_off);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_jitter_removed),
        cmocka_unit_test(test_drift_gap_outliers),
        cmocka_unit_test(test_not_periodic_left_alone),
        cmocka_unit_test(test_irregular_solve_unchanged),
        cmocka_unit_test(test_accuracy_at_1ms),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
