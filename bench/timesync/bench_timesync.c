/* Figures for issue 13 (not a test: prints, never passes or fails). Calibration from continuous
 * motion on simulated streams (tests/timesync/streamsim.h: UR5e, a smooth sum-of-sines
 * trajectory, the tracker's timestamps late by D ms with Gaussian jitter J, pose noise, 150 ms
 * dropouts): |delta_hat - D|, delta's std against the spread over seeds, BASE/TOOL error against
 * the truth, solve time (wall and CPU), beside two references on the same 60 s: the offset
 * ignored (pairs at delta = 0), and stop-and-go stations (one pair per 4 s station, A averaged
 * over 1.5 s of rest at the tracker's rate).
 *
 * The clock fit (axyb_stream_options.dejitter) is on unless --dejitter 0; its effect on the
 * tracker's stamps is printed against their true instants.
 *
 *   bench_timesync [--runs N] [--offset-ms D] [--jitter-ms J] [--seconds S]
 *                  [--tracker-hz F] [--joints-hz F] [--spacing-ms P|auto] [--dejitter 0|1]
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "streamsim.h"

static double now(clockid_t c)
{
    struct timespec ts;
    clock_gettime(c, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct errs {
    double bmm, bdeg, tmm, tdeg;
} errs;

static void acc_max(errs *m, const errs *e)
{
    m->bmm = fmax(m->bmm, e->bmm);
    m->bdeg = fmax(m->bdeg, e->bdeg);
    m->tmm = fmax(m->tmm, e->tmm);
    m->tdeg = fmax(m->tdeg, e->tdeg);
}

static void acc_sum(errs *m, const errs *e)
{
    m->bmm += e->bmm;
    m->bdeg += e->bdeg;
    m->tmm += e->tmm;
    m->tdeg += e->tdeg;
}

/* Stations over the same time: one every 4 s (2.5 s move, 1.5 s dwell), at the trajectory's pose
 * at that instant, A with the noise of the mean of 1.5 s of tracker samples at rest. */
static int stations(const streamsim *s, const streamsim_config *cfg, const axyb_options *opt,
                    errs *e)
{
    const int m = (int)(cfg->seconds / 4.0);
    axyb_pair *p = calloc((size_t)m, sizeof *p);
    if (p == NULL)
        return -1;
    streamsim_rng r = {cfg->seed ^ 0xabcdefull};
    const double k = 1.0 / sqrt(1.5 * cfg->tracker_hz);
    for (int i = 0; i < m; ++i) {
        double q[AXYB_MAX_JOINTS];
        streamsim_q(s, 4.0 * i + 3.0, q);
        axyb_fk(&s->model, q, 6, &p[i].B, NULL);
        axyb_transform_compose(&s->base, &p[i].B, &p[i].A);
        axyb_transform_compose(&p[i].A, &s->tool, &p[i].A);
        streamsim_perturb(&r, cfg->sigma_pos * k, cfg->sigma_rot * k, &p[i].A);
    }
    axyb_result res;
    axyb_error err;
    int rc = axyb_solve(p, (size_t)m, opt, &res, NULL, &err) == AXYB_OK ? 0 : -1;
    if (rc == 0)
        streamsim_errors(s, &res, &e->bmm, &e->bdeg, &e->tmm, &e->tdeg);
    free(p);
    return rc;
}

static int naive(const streamsim *s, const axyb_stream_options *so, errs *e)
{
    size_t m = 0;
    axyb_error err;
    if (axyb_stream_pairs(&s->model, s->tracker, s->nt, s->joints, s->nj, 0.0, so, NULL, NULL, 0,
                          &m, NULL, &err) != AXYB_OK)
        return -1;
    axyb_pair *p = calloc(m, sizeof *p);
    if (p == NULL)
        return -1;
    axyb_stream_pairs(&s->model, s->tracker, s->nt, s->joints, s->nj, 0.0, so, p, NULL, m, &m, NULL,
                      &err);
    axyb_result res;
    int rc = axyb_solve(p, m, &so->solve, &res, NULL, &err) == AXYB_OK ? 0 : -1;
    if (rc == 0)
        streamsim_errors(s, &res, &e->bmm, &e->bdeg, &e->tmm, &e->tdeg);
    free(p);
    return rc;
}

int main(int argc, char **argv)
{
    streamsim_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.seconds = 60.0;
    cfg.tracker_hz = 200.0;
    cfg.joints_hz = 250.0;
    cfg.late_ms = 23.0;
    cfg.jitter_ms = 1.0;
    cfg.sigma_pos = 0.05;               /* mm, an optical tracker's */
    cfg.sigma_rot = 0.005 * M_PI / 180; /* rad */
    cfg.dropouts = 6;
    int runs = 10;
    double spacing = NAN; /* the library's default unless given; "auto": chosen from the data */
    int dejitter = 1;
    for (int i = 1; i + 1 < argc; i += 2) {
        const double v = atof(argv[i + 1]);
        if (strcmp(argv[i], "--runs") == 0)
            runs = (int)v;
        else if (strcmp(argv[i], "--offset-ms") == 0)
            cfg.late_ms = v;
        else if (strcmp(argv[i], "--jitter-ms") == 0)
            cfg.jitter_ms = v;
        else if (strcmp(argv[i], "--seconds") == 0)
            cfg.seconds = v;
        else if (strcmp(argv[i], "--tracker-hz") == 0)
            cfg.tracker_hz = v;
        else if (strcmp(argv[i], "--joints-hz") == 0)
            cfg.joints_hz = v;
        else if (strcmp(argv[i], "--spacing-ms") == 0)
            spacing = strcmp(argv[i + 1], "auto") == 0 ? AXYB_STREAM_SPACING_AUTO : v;
        else if (strcmp(argv[i], "--dejitter") == 0)
            dejitter = (int)v;
        else {
            fprintf(stderr, "bench_timesync: unknown option %s\n", argv[i]);
            return 64;
        }
    }
    axyb_stream_options so;
    axyb_stream_options_default(&so);
    if (!isnan(spacing))
        so.pair_spacing_ms = spacing;
    so.dejitter = dejitter;
    printf("bench_timesync: D = %.1f ms, J = %.1f ms, tracker %.0f Hz, joints %.0f Hz, %.0f s, "
           "noise %.3f mm / %.4f deg, %d dropouts of 150 ms, pair spacing %g ms (-1: auto), clock "
           "fit %s, "
           "%d runs\n",
           cfg.late_ms, cfg.jitter_ms, cfg.tracker_hz, cfg.joints_hz, cfg.seconds, cfg.sigma_pos,
           cfg.sigma_rot * 180 / M_PI, cfg.dropouts, so.pair_spacing_ms, dejitter ? "on" : "off",
           runs);
    printf("%4s %9s %9s %8s %8s %6s %8s %8s %8s %8s %8s %8s\n", "run", "coarse", "delta", "|err|",
           "std", "pairs", "base_mm", "base_deg", "tool_mm", "tool_deg", "wall_ms", "cpu_ms");
    double se = 0, se2 = 0, emax = 0, ssd = 0, wall = 0, cpu = 0, jg2 = 0, jf2 = 0, jn = 0;
    int fitted = 0;
    errs mx = {0, 0, 0, 0}, sm = {0, 0, 0, 0}, nmx = {0, 0, 0, 0}, smx = {0, 0, 0, 0},
         ssum = {0, 0, 0, 0};
    int done = 0;
    for (int k = 0; k < runs; ++k) {
        cfg.seed = 0x5eed0000ull + (uint64_t)k;
        streamsim s;
        if (streamsim_make(&cfg, &s) != 0) {
            fprintf(stderr, "bench_timesync: simulation failed\n");
            return 1;
        }
        axyb_stream_result out;
        axyb_error err;
        const double w0 = now(CLOCK_MONOTONIC), c0 = now(CLOCK_PROCESS_CPUTIME_ID);
        axyb_status st =
            axyb_stream_solve(&s.model, s.tracker, s.nt, s.joints, s.nj, &so, &out, NULL, 0, &err);
        const double w = now(CLOCK_MONOTONIC) - w0, c = now(CLOCK_PROCESS_CPUTIME_ID) - c0;
        if (st != AXYB_OK) {
            printf("%4d failed: %s\n", k, err.message);
            streamsim_free(&s);
            continue;
        }
        /* The tracker's stamps against their true instants (the simulation's grid, late by D),
         * as given and as the clock fit makes them. */
        int64_t *u = malloc(s.nt * sizeof *u), *fu = malloc(s.nt * sizeof *fu);
        axyb_stream_clock ck;
        if (u != NULL && fu != NULL) {
            for (size_t i = 0; i < s.nt; ++i)
                u[i] = s.tracker[i].utime;
            if (axyb_stream_clock_fit(u, s.nt, fu, &ck, &err) == AXYB_OK) {
                for (size_t i = 0; i < s.nt; ++i) {
                    const double tru =
                        (1.0e3 + (double)i / cfg.tracker_hz) * 1e6 + cfg.late_ms * 1e3;
                    jg2 += ((double)u[i] - tru) * ((double)u[i] - tru);
                    jf2 += ((double)fu[i] - tru) * ((double)fu[i] - tru);
                    jn += 1;
                }
            }
        }
        free(u);
        free(fu);
        fitted += out.tracker_clock.state == AXYB_CLOCK_FITTED;
        errs e;
        streamsim_errors(&s, &out.result, &e.bmm, &e.bdeg, &e.tmm, &e.tdeg);
        const double d = out.tracker_late_ms - cfg.late_ms;
        printf("%4d %+9.3f %+9.4f %8.4f %8.4f %6zu %8.4f %8.5f %8.4f %8.5f %8.1f %8.1f\n", k,
               out.coarse_ms, out.tracker_late_ms, fabs(d), out.std_ms, out.pairs, e.bmm, e.bdeg,
               e.tmm, e.tdeg, 1e3 * w, 1e3 * c);
        se += d;
        se2 += d * d;
        emax = fmax(emax, fabs(d));
        ssd += out.std_ms;
        wall += w;
        cpu += c;
        acc_max(&mx, &e);
        acc_sum(&sm, &e);
        errs ne = {0, 0, 0, 0}, ste = {0, 0, 0, 0};
        if (naive(&s, &so, &ne) == 0)
            acc_max(&nmx, &ne);
        if (stations(&s, &cfg, &so.solve, &ste) == 0) {
            acc_max(&smx, &ste);
            acc_sum(&ssum, &ste);
        }
        ++done;
        streamsim_free(&s);
    }
    if (done == 0)
        return 1;
    const double n = (double)done;
    if (jn > 0)
        printf(
            "\ntracker stamps - true instants - D: rms %.1f us as given, %.1f us after the clock "
            "fit; the solve used fitted tracker stamps in %d of %d runs\n",
            sqrt(jg2 / jn), sqrt(jf2 / jn), fitted, done);
    printf("\n|delta_hat - D|: rms %.4f ms, max %.4f ms (mean error %+.4f ms); mean reported "
           "std %.4f ms\n",
           sqrt(se2 / n), emax, se / n, ssd / n);
    printf("BASE error: mean %.4f mm %.5f deg, max %.4f mm %.5f deg\n", sm.bmm / n, sm.bdeg / n,
           mx.bmm, mx.bdeg);
    printf("TOOL error: mean %.4f mm %.5f deg, max %.4f mm %.5f deg\n", sm.tmm / n, sm.tdeg / n,
           mx.tmm, mx.tdeg);
    printf("solve time: mean %.1f ms wall, %.1f ms CPU (axyb_stream_solve, the whole window)\n",
           1e3 * wall / n, 1e3 * cpu / n);
    printf("offset ignored (pairs at 0 ms): max BASE %.3f mm %.4f deg, TOOL %.3f mm %.4f deg\n",
           nmx.bmm, nmx.bdeg, nmx.tmm, nmx.tdeg);
    printf("stations over the same %.0f s (%d, 1.5 s dwell): mean BASE %.4f mm %.5f deg, TOOL "
           "%.4f mm %.5f deg; max BASE %.4f mm, TOOL %.4f mm\n",
           cfg.seconds, (int)(cfg.seconds / 4.0), ssum.bmm / n, ssum.bdeg / n, ssum.tmm / n,
           ssum.tdeg / n, smx.bmm, smx.tmm);
    return 0;
}
