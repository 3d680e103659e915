/* Frame-counter timestamp smoothing; the model is in ndi_clock.h. */
#include "ndi_clock.h"

#include <math.h>
#include <string.h>

void ndi_clock_init(ndi_clock *c, double frame_hz)
{
    memset(c, 0, sizeof *c);
    c->frame_hz = frame_hz > 0 ? frame_hz : 0;
    ndi_clock_reset(c);
}

void ndi_clock_reset(ndi_clock *c)
{
    c->n = c->head = 0;
    c->last_frame = -1;
    c->period_us = 1e6 / (c->frame_hz > 0 ? c->frame_hz : 60.0);
}

static void fit_period(ndi_clock *c)
{
    if (c->frame_hz > 0 || c->n < 8)
        return;
    /* Centre on the first sample to keep the sums well conditioned. */
    int i0 = (c->head - c->n + NDI_CLOCK_WINDOW) % NDI_CLOCK_WINDOW;
    double sf = 0, sr = 0, sff = 0, sfr = 0;
    for (int k = 0; k < c->n; k++) {
        int i = (i0 + k) % NDI_CLOCK_WINDOW;
        double f = (double)(c->f[i] - c->f[i0]), r = (double)(c->r[i] - c->r[i0]);
        sf += f;
        sr += r;
        sff += f * f;
        sfr += f * r;
    }
    double span = (double)(c->r[(c->head - 1 + NDI_CLOCK_WINDOW) % NDI_CLOCK_WINDOW] - c->r[i0]);
    double den = c->n * sff - sf * sf;
    if (span < 0.5e6 || den <= 0)
        return;
    double p = (c->n * sfr - sf * sr) / den;
    if (p > 100.0 && p < 1e6) /* 1 Hz .. 10 kHz frame rates */
        c->period_us = p;
}

int64_t ndi_clock_stamp(ndi_clock *c, int64_t frame, int64_t rx_us)
{
    if (frame < 0)
        return rx_us; /* no counter: the reception time is all there is */
    if (c->n > 0) {
        int last = (c->head - 1 + NDI_CLOCK_WINDOW) % NDI_CLOCK_WINDOW;
        double pred = (double)c->r[last] + c->period_us * (double)(frame - c->f[last]);
        if (frame < c->last_frame || fabs(pred - (double)rx_us) > 100e3) {
            c->restarts++;
            ndi_clock_reset(c);
        }
    }
    c->last_frame = frame;
    c->r[c->head] = rx_us;
    c->f[c->head] = frame;
    c->head = (c->head + 1) % NDI_CLOCK_WINDOW;
    if (c->n < NDI_CLOCK_WINDOW)
        c->n++;
    fit_period(c);
    /* Lower envelope, relative to the current sample: min_i (r_i - P (f_i - f)). */
    double best = (double)rx_us;
    for (int k = 0; k < c->n; k++) {
        double v = (double)c->r[k] - c->period_us * (double)(c->f[k] - frame);
        if (v < best)
            best = v;
    }
    return (int64_t)llround(best);
}
