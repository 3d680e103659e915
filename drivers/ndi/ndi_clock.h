/* Reception timestamps smoothed with the tracker's frame counter.
 *
 * Each sample's host reception time r_i (CLOCK_REALTIME us) is the frame's capture time plus a
 * latency that is never negative: serial transfer, the poll phase and scheduling only ever delay
 * it. With frame numbers f_i and frame period P the capture times are a + P f_i, so
 *     r_i = a + P f_i + d_i,  d_i >= 0.
 * P is the configured period (frame_hz option) or, when that is 0, the least-squares slope of r
 * against f over the window once the window spans at least 0.5 s (1/60 s before that, the rate of
 * Polaris trackers). The offset is the lower envelope over the last NDI_CLOCK_WINDOW samples,
 * a = min_i (r_i - P f_i): the least-delayed reception, which removes the jitter rather than
 * averaging it in. The smoothed time a + P f is never later than the reception itself.
 * A frame counter that goes backwards, or a prediction more than 100 ms from the reception
 * (device reset, long stall), restarts the fit. */
#ifndef AXYB_NDI_CLOCK_H
#define AXYB_NDI_CLOCK_H

#include <stdint.h>

#define NDI_CLOCK_WINDOW 64

typedef struct ndi_clock {
    double frame_hz; /* configured; 0 = estimate */
    int n, head;
    int64_t r[NDI_CLOCK_WINDOW];
    int64_t f[NDI_CLOCK_WINDOW];
    int64_t last_frame;
    double period_us;
    uint64_t restarts;
} ndi_clock;

void ndi_clock_init(ndi_clock *c, double frame_hz);
void ndi_clock_reset(ndi_clock *c);
/* The smoothed timestamp for frame f received at rx_us. */
int64_t ndi_clock_stamp(ndi_clock *c, int64_t frame, int64_t rx_us);

#endif
