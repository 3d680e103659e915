/* axyb — calibration from continuous motion: the time offset between a tracker pose stream and a
 * joint stream, pair selection from the streams, and the solve of X, Y and the offset together.
 *
 * Clocks. Both streams carry timestamps in microseconds (utime) on their own clocks. The offset
 * delta = tracker_late_ms is positive when the tracker's timestamps are LATER than the joints'
 * for the same physical instant: the tracker sample stamped t saw the robot at joint-clock time
 * t - delta. Tracker latency (exposure to host timestamp) usually makes it positive.
 *
 * Method (issue 13; the approach of ETH's hand_eye_calibration and of Kalibr, in our words):
 *  1. Coarse: the angular speed norm of the tool (from the tracker's rotations) and of the flange
 *     (from forward kinematics of the joints) are the same rigid-body rate, whatever X and Y are.
 *     Both are resampled on a common grid, cross-correlated over lags within +-max_offset_ms, and
 *     the correlation peak is refined by a parabola through its three samples.
 *  2. Fine: the maximum-likelihood problem of A_i X = Y B_i (solve.h) with delta as a 13th
 *     parameter, B_i = FK(q(t_i - delta)), q interpolated piecewise-cubically (Hermite with the
 *     three-point derivatives, exact for quadratics) between the joint samples. Gauss-Newton from
 *     the coarse delta and the ML solve at it; delta's standard deviation comes from the inverse
 *     of the Gauss-Newton normal matrix (X, Y and delta jointly, so it includes their coupling).
 *  3. Final: pairs formed at the refined delta and solved with axyb_solve (opt->solve), so the
 *     result, residuals and uniqueness diagnostics are exactly those of a station solve.
 *
 *  0. Stamps (axyb_stream_clock_fit, opt->dejitter): a tracker or a robot controller samples on
 *     its own crystal clock at a fixed period; the host stamps what it receives, adding jitter.
 *     Each stream's stamps are fitted with utime_k ~ t0 + k T (k the sample's period count, from
 *     the stamps' rounding to a running fit, so that gaps and dropouts keep their places; the
 *     line fitted locally over +-10 s, so a slowly drifting clock is followed), and the fitted
 *     stamps replace the host's. The idea is that of passive synchronisation (Olson, "A passive
 *     solution to the sensor synchronization problem", IROS 2010) without sensor-side stamps:
 *     the sensor's clock is known only through its period. 1 ms of jitter at 200 Hz becomes
 *     ~0.02 ms. A stream that is not periodic (residuals not small against the
 *     period, a rate change, irregular spacing) keeps its stamps, and the result says so; so
 *     does one whose fitted stamps the pairs fit worse than its given ones, at the refined
 *     X, Y and delta (then steps 1-2 run again on the given stamps).
 *
 * A constant offset is observable only while the robot moves, best with changing speeds; at rest
 * it is invisible (that is why stop-and-go stations never needed it).
 *
 * The calls keep no state and allocate only scratch memory they free again; a caller with
 * bounded windows (the daemon) passes the windows' contents as arrays. */
#ifndef AXYB_TIMESYNC_H
#define AXYB_TIMESYNC_H

#include <stddef.h>
#include <stdint.h>

#include "axyb/fk.h"
#include "axyb/solve.h"
#include "axyb/status.h"
#include "axyb/transform.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One tracker sample: A = T_world_tool at tracker-clock time utime (microseconds). visible = 0
 * marks a dropout (the tracker lost the tool; A is then ignored and may hold anything).
 * sigma_pos, sigma_rot: optional per-sample noise (length unit, rad), 0 = the global value. */
typedef struct axyb_stream_pose {
    int64_t utime;
    axyb_transform A;
    int visible;
    double sigma_pos, sigma_rot;
} axyb_stream_pose;

/* One joint sample at joint-clock time utime: q[0..model->joints-1] (rad, or length for
 * prismatic joints). */
typedef struct axyb_stream_joints {
    int64_t utime;
    double q[AXYB_MAX_JOINTS];
} axyb_stream_joints;

typedef struct axyb_stream_options {
    double max_offset_ms;   /* |delta| search range of the coarse step (default 100) */
    double grid_ms;         /* common grid of the cross-correlation (default 2) */
    double pair_spacing_ms; /* time between two pairs, for decorrelation: a stride of
                               round(pair_spacing_ms / median tracker step) samples, counted in
                               samples so that timestamp jitter cannot bias which are taken
                               (default 20; 0 = every sample). Negative: chosen from the data
                               (AXYB_STREAM_SPACING_AUTO, see axyb_stream_result.spacing) */
    double max_gap_ms;      /* a step longer than this in either stream is a gap (default 50) */
    double guard_ms;        /* no pair within this time of a gap or dropout (default 20) */
    double max_accel;       /* largest |q''| of any joint at a pair, rad/s^2 (length/s^2 for
                               prismatic joints); 0 = no limit (default 20) */
    double min_speed;       /* rad/s: the flange's largest angular speed must exceed this, or the
                               offset is unobservable: AXYB_EDEGENERATE "no motion" (default 0.05) */
    int max_iterations;     /* Gauss-Newton iterations of the fine step (default 20) */
    int refine;             /* 0: coarse offset only, no joint refinement (default 1) */
    int dejitter;           /* 1: replace each periodic stream's stamps by its fitted clock's
                               (step 0 above, axyb_stream_clock_fit); 0: use the stamps as given
                               (default 1) */
    axyb_options solve;     /* the solve at the offset (axyb_options_default) */
    /* Optional: polled between the solve's steps (the cross-correlation, every Gauss-Newton
     * iteration, each solve at an offset; well under a tenth of the call apart). A nonzero return
     * stops the call with AXYB_ECANCELLED: a daemon told to stop or reconfigure need not wait
     * seconds for a solve of a long window. Called on the solving thread. */
    int (*cancel)(void *user);
    void *cancel_user;
} axyb_stream_options;

void axyb_stream_options_default(axyb_stream_options *opt);

/* Why samples were not made pairs (counts over tracker samples). */
typedef struct axyb_stream_rejects {
    size_t invisible; /* the tracker did not see the tool */
    size_t gap;       /* within guard_ms of a gap or dropout in either stream */
    size_t outside;   /* t - delta outside the joint stream (no interpolation possible) */
    size_t accel;     /* a joint's acceleration above max_accel */
    size_t spacing;   /* fewer than the stride's samples after the previous pair */
} axyb_stream_rejects;

/* What the clock fit (step 0) did to one stream. */
typedef enum axyb_clock_state {
    AXYB_CLOCK_OFF = 0,       /* not tried (opt->dejitter = 0) */
    AXYB_CLOCK_FITTED = 1,    /* the stamps were replaced by the fitted clock's */
    AXYB_CLOCK_SHORT = 2,     /* too few samples (< 32) for a fit: stamps left alone */
    AXYB_CLOCK_IRREGULAR = 3, /* not periodic (see axyb_stream_clock_fit): stamps left alone */
    AXYB_CLOCK_REJECTED = 4   /* fitted, but the pairs fit the given stamps better (a sampler at
                                 irregular instants with true stamps): stamps left alone */
} axyb_clock_state;

typedef struct axyb_stream_clock {
    axyb_clock_state state;
    double period_us;       /* the fitted period (the median step when not fitted) */
    double residual_rms_us; /* robust rms (1.4826 MAD) of the stamps about the fitted clock: the
                               host's jitter, when the model holds */
    double max_shift_us;    /* the largest |fitted - given| stamp change (0 when not fitted by
                               axyb_stream_clock_fit) */
    size_t kept;            /* samples whose stamps were kept: too far off the grid to place
                               surely (beyond 4 rms or 0.45 period), or out of order */
    size_t n;               /* samples in the stream */
} axyb_stream_clock;

typedef struct axyb_stream_result {
    double tracker_late_ms; /* the estimate of delta (see the top of this file) */
    double std_ms;          /* its standard deviation (0 when refine = 0): the refinement's,
                               and that of the fitted stamps' mean (a common stamp error is an
                               offset) */
    double coarse_ms;       /* the cross-correlation estimate */
    double coarse_peak;     /* the normalised correlation at the peak (-1..1) */
    int iterations;         /* Gauss-Newton iterations of the fine step */
    size_t pairs;           /* pairs at tracker_late_ms, the ones result was solved from */
    axyb_stream_rejects rejects;
    axyb_stream_clock tracker_clock, joints_clock; /* step 0, per stream */
    axyb_result result;                            /* axyb_solve of the pairs at tracker_late_ms */
    /* The pair spacing the final solve used (ms; pair_spacing_ms unless that is AUTO). AUTO: the
     * offset is refined at 20 ms; then, at the refined offset, the whitened residuals of every
     * sample give their autocorrelation at lags of 1, 2, ... samples, and the final solve takes
     * every k-th sample for the least k whose autocorrelation is below 0.1 (at most 100 ms): white
     * tracker noise gives every sample, noise filtered or correlated over a few frames a stride
     * that keeps the pairs nearly independent, as axyb_solve's covariance assumes. A smooth
     * systematic error (joint interpolation, the robot's own geometry) correlates the residuals
     * too and gets the 100 ms cap: more samples of the same motion would not average it away. */
    double spacing_ms;
    double autocorr_lag1; /* AUTO only: the residuals' autocorrelation one sample apart */
} axyb_stream_result;

/* pair_spacing_ms of axyb_stream_options: chosen from the residuals' autocorrelation. */
#define AXYB_STREAM_SPACING_AUTO (-1.0)

/* Validation of one stream (the solve calls them too; tools call them first to map a sample
 * index to a file line). Tracker: times strictly increasing, visible samples' A finite and
 * orthonormal within tol, its translation within the length cap of axyb_solve for nt pairs
 * ((DBL_MAX / (2^64 nt))^(1/4), ~1e71), sigmas finite and >= 0. Joints: times strictly
 * increasing, q[0..joints-1] finite. AXYB_EINPUT with err->index the 0-based sample and a message
 * naming it ("tracker sample 7: ..." / "joint sample 7: ..."); AXYB_EINVAL for NULL with n > 0 or
 * joints out of range. */
axyb_status axyb_stream_check_tracker(const axyb_stream_pose *tracker, size_t nt, double tol,
                                      axyb_error *err);
axyb_status axyb_stream_check_joints(const axyb_stream_joints *joints, size_t nj, int njoints,
                                     axyb_error *err);

/* Step 0 on one stream's stamps utime[0..n-1] (strictly increasing): the clock fit described at
 * the top. fitted[0..n-1] receives the stamps to use (the given ones when info->state is not
 * AXYB_CLOCK_FITTED; fitted may be utime itself). The stream counts as periodic when the robust
 * rms of the stamps about the fit is at most 0.22 of the period (beyond, a stamp falls into its
 * neighbour's period too often to count periods surely), at most 5% of the samples are kept
 * (see below) and the fitted stamps increase strictly; otherwise state AXYB_CLOCK_IRREGULAR
 * and the stamps stay. Kept as given: samples off the grid by more than 4 rms (a stamp delayed
 * by the host more than its jitter explains: the fit cannot tell a late stamp from a late
 * sample) or by more than 0.45 periods (the count itself in doubt), and the one of two samples
 * that round to the same period further from it. Slightly irregular streams with true stamps
 * (a sampler woken late by its host, stamped when it woke) can pass as periodic here: only
 * axyb_stream_solve, which judges the fit by the pairs, catches them. AXYB_EINVAL for NULL
 * arguments, AXYB_EINPUT (with err->index) for stamps that do not increase. */
axyb_status axyb_stream_clock_fit(const int64_t *utime, size_t n, int64_t *fitted,
                                  axyb_stream_clock *info, axyb_error *err);

/* The joint values at joint-clock time t_us (piecewise-cubic Hermite, see the top); AXYB_EINPUT
 * when t_us lies outside [joints[1].utime, joints[nj-2].utime] (the cubic needs a neighbour on
 * either side) or the bracketing samples span a gap longer than max_gap_ms. */
axyb_status axyb_stream_interpolate(const axyb_stream_joints *joints, size_t nj, int njoints,
                                    double t_us, double max_gap_ms, double *q, axyb_error *err);

/* Step 1: the coarse offset by cross-correlation of angular speed norms. peak may be NULL.
 * AXYB_EDEGENERATE when the streams overlap too little (less than 4 max_offset_ms plus 1 s of
 * common time), there is no motion (min_speed), or the peak lies at the edge of the search
 * range (the offset is outside +-max_offset_ms, or the motion has no distinct speed profile). */
axyb_status axyb_stream_offset_coarse(const axyb_robot_model *model,
                                      const axyb_stream_pose *tracker, size_t nt,
                                      const axyb_stream_joints *joints, size_t nj,
                                      const axyb_stream_options *opt, double *coarse_ms,
                                      double *peak, axyb_error *err);

/* Pair selection at a given offset: each visible tracker sample, in time order, away from gaps
 * and dropouts (guard_ms), inside the joint stream, below max_accel and at least the stride of
 * pair_spacing_ms after the previous pair, becomes a pair (A, B = FK(q(t - delta)), the sample's
 * sigmas). Writes at most cap pairs (pairs may be NULL with cap 0 to count); *m is the number
 * selected (may exceed cap: then only cap were written). src: NULL, or cap entries, the tracker
 * sample index of each pair. rejects may be NULL. */
axyb_status axyb_stream_pairs(const axyb_robot_model *model, const axyb_stream_pose *tracker,
                              size_t nt, const axyb_stream_joints *joints, size_t nj,
                              double tracker_late_ms, const axyb_stream_options *opt,
                              axyb_pair *pairs, size_t *src, size_t cap, size_t *m,
                              axyb_stream_rejects *rejects, axyb_error *err);

/* Steps 1-3: the offset, its std, and the solve at it. residuals: NULL, or res_cap entries, the
 * residuals of the first min(out->pairs, res_cap) pairs. Errors: those of the checks and the
 * coarse step; AXYB_EDEGENERATE when the refined offset leaves +-max_offset_ms or the pairs do
 * not determine X and Y (out->result.diag says which condition, as for axyb_solve). */
axyb_status axyb_stream_solve(const axyb_robot_model *model, const axyb_stream_pose *tracker,
                              size_t nt, const axyb_stream_joints *joints, size_t nj,
                              const axyb_stream_options *opt, axyb_stream_result *out,
                              axyb_residual *residuals, size_t res_cap, axyb_error *err);

#ifdef __cplusplus
}
#endif

#endif
