// Time offset between a tracker pose stream and a joint stream, pair selection from the streams,
// and the joint solve of X, Y and the offset (axyb/timesync.h says what and why; issue 13).
//
// Time inside this file: utime in microseconds as double (exact below 2^53 us, ~285 years), the
// offset delta in milliseconds as in the API. The tracker sample stamped t saw the robot at
// joint-clock time t - delta.
#include "axyb/timesync.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <new>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "core.hpp"
#include "internal.hpp"
#include "se3.hpp"

namespace axyb
{
namespace
{

constexpr double kUsPerMs = 1000.0;

// Sorted, disjoint time intervals [a, b] (us) where a stream is unusable: dropouts and gaps.
struct BadTimes {
    std::vector<double> a, b;
    void add(double lo, double hi)
    {
        if (!b.empty() && lo <= b.back()) {
            b.back() = std::max(b.back(), hi);
            return;
        }
        a.push_back(lo);
        b.push_back(hi);
    }
    // Whether any interval meets [t - g, t + g].
    bool near(double t, double g) const
    {
        auto it = std::lower_bound(b.begin(), b.end(), t - g);
        if (it == b.end())
            return false;
        return a[(size_t)(it - b.begin())] <= t + g;
    }
};

BadTimes tracker_bad_times(const axyb_stream_pose *tr, size_t nt, double max_gap_us)
{
    BadTimes bt;
    for (size_t i = 0; i < nt; ++i) {
        const double t = (double)tr[i].utime;
        if (i > 0 && t - (double)tr[i - 1].utime > max_gap_us)
            bt.add((double)tr[i - 1].utime, t);
        if (!tr[i].visible)
            bt.add(t, t);
    }
    return bt;
}

BadTimes joint_bad_times(const axyb_stream_joints *js, size_t nj, double max_gap_us)
{
    BadTimes bt;
    for (size_t i = 1; i < nj; ++i) {
        const double t0 = (double)js[i - 1].utime, t1 = (double)js[i].utime;
        if (t1 - t0 > max_gap_us)
            bt.add(t0, t1);
    }
    return bt;
}

// The three-point (parabola) derivative of joint j at knot k (0 < k < nj-1), exact for
// quadratics on a non-uniform grid: the slopes of both segments weighted by the other's width.
inline double knot_slope(const axyb_stream_joints *js, size_t k, int j)
{
    const double h0 = (double)(js[k].utime - js[k - 1].utime);
    const double h1 = (double)(js[k + 1].utime - js[k].utime);
    const double s0 = (js[k].q[j] - js[k - 1].q[j]) / h0;
    const double s1 = (js[k + 1].q[j] - js[k].q[j]) / h1;
    return (h1 * s0 + h0 * s1) / (h0 + h1);
}

// Second difference of joint j at knot k (0 < k < nj-1), per us^2.
inline double knot_accel(const axyb_stream_joints *js, size_t k, int j)
{
    const double h0 = (double)(js[k].utime - js[k - 1].utime);
    const double h1 = (double)(js[k + 1].utime - js[k].utime);
    const double s0 = (js[k].q[j] - js[k - 1].q[j]) / h0;
    const double s1 = (js[k + 1].q[j] - js[k].q[j]) / h1;
    return 2.0 * (s1 - s0) / (h0 + h1);
}

// The segment k with utime[k] <= t < utime[k+1] and 1 <= k <= nj-3, or -1 outside.
long segment_of(const axyb_stream_joints *js, size_t nj, double t)
{
    if (nj < 4 || t < (double)js[1].utime || t > (double)js[nj - 2].utime)
        return -1;
    size_t lo = 1, hi = nj - 2; // utime[lo] <= t <= utime[hi]
    while (hi - lo > 1) {
        const size_t mid = lo + (hi - lo) / 2;
        if ((double)js[mid].utime <= t)
            lo = mid;
        else
            hi = mid;
    }
    return (long)lo;
}

// Cubic Hermite on segment k at t (us); returns the largest |q''| of the segment's two knots
// (per us^2) through accel when non-NULL.
void hermite(const axyb_stream_joints *js, size_t k, int n, double t, double *q, double *accel)
{
    const double t0 = (double)js[k].utime, t1 = (double)js[k + 1].utime;
    const double h = t1 - t0;
    const double s = (t - t0) / h;
    const double s2 = s * s, s3 = s2 * s;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s;
    const double h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    double amax = 0.0;
    for (int j = 0; j < n; ++j) {
        const double m0 = knot_slope(js, k, j), m1 = knot_slope(js, k + 1, j);
        q[j] = h00 * js[k].q[j] + h10 * h * m0 + h01 * js[k + 1].q[j] + h11 * h * m1;
        if (accel != nullptr)
            amax = std::max(amax, std::max(std::fabs(knot_accel(js, k, j)),
                                           std::fabs(knot_accel(js, k + 1, j))));
    }
    if (accel != nullptr)
        *accel = amax;
}

// Whether the segment k's cubic is free of gaps: its own step and its neighbours' (which the
// knot derivatives use) are at most max_gap_us.
bool segment_ok(const axyb_stream_joints *js, size_t k, double max_gap_us)
{
    for (size_t i = k - 1; i <= k + 1; ++i)
        if ((double)(js[i + 1].utime - js[i].utime) > max_gap_us)
            return false;
    return true;
}

bool fk_pose(const axyb_robot_model *model, const double *q, Pose *out)
{
    axyb_transform B;
    if (axyb_fk(model, q, (size_t)model->joints, &B, nullptr) != AXYB_OK)
        return false;
    *out = pose_from(B);
    return true;
}

// The median step of a stream's timestamps (us). Strides in samples, not in stamped time, keep
// timestamp jitter from biasing which samples are taken: "the first sample at least 20 ms later"
// prefers samples stamped late, which shifts the offset by a fraction of the jitter.
double median_step(const std::vector<double> &times)
{
    std::vector<double> d;
    d.reserve(times.size());
    for (size_t i = 1; i < times.size(); ++i)
        d.push_back(times[i] - times[i - 1]);
    if (d.empty())
        return 1.0;
    std::nth_element(d.begin(), d.begin() + (long)(d.size() / 2), d.end());
    return d[d.size() / 2];
}

// Step 0, the clock fit (timesync.h). Each sample gets a period count k; the stamps are modelled
// as t_i = t0 + k_i T + e_i with e_i the host's jitter, and replaced by the fitted line.
struct ClockFit {
    std::vector<double> fitted; // us, relative to the first stamp
    axyb_stream_clock info;
};

// A line t = a + T k fitted to the pairs (k, t) in sums with centring (exact enough for the
// counts and times of any stream: k and t are taken relative to the first sample).
struct LineSums {
    double n = 0, sk = 0, st = 0, skk = 0, skt = 0;
    void add(double k, double t, double w)
    {
        n += w;
        sk += w * k;
        st += w * t;
        skk += w * k * k;
        skt += w * k * t;
    }
    bool line(double *a, double *T) const
    {
        if (n < 2)
            return false;
        const double mk = sk / n, mt = st / n;
        const double ckk = skk - n * mk * mk, ckt = skt - n * mk * mt;
        if (!(ckk > 0))
            return false;
        *T = ckt / ckk;
        *a = mt - *T * mk;
        return true;
    }
};

ClockFit clock_fit(const std::vector<double> &t)
{
    ClockFit f;
    std::memset(&f.info, 0, sizeof f.info);
    const size_t n = t.size();
    f.info.n = n;
    f.fitted = t;
    f.info.state = AXYB_CLOCK_SHORT;
    f.info.period_us = median_step(t);
    if (n < 32)
        return f;
    f.info.state = AXYB_CLOCK_IRREGULAR;
    const double T0 = f.info.period_us;
    if (!(T0 > 0))
        return f;
    // Period counts. Bootstrap: the phase of the first samples on the median step's grid (the
    // circular mean, robust to the first stamp's own jitter), their counts, a line through them.
    // Then each sample's count from the line through the last M placed samples (extrapolated by
    // at most a gap: its error grows far slower than the period), which follows a drifting rate.
    const size_t m0 = std::min<size_t>(n, 128);
    double cs = 0, sn = 0;
    for (size_t i = 0; i < m0; ++i) {
        const double ph = 2.0 * M_PI * std::fmod(t[i] - t[0], T0) / T0;
        cs += std::cos(ph);
        sn += std::sin(ph);
    }
    double a = t[0] + std::atan2(sn, cs) / (2.0 * M_PI) * T0, T = T0;
    std::vector<double> k(n, 0.0);
    std::vector<char> ok(n, 0);
    for (int pass = 0; pass < 2; ++pass) {
        LineSums ls;
        for (size_t i = 0; i < m0; ++i) {
            k[i] = std::nearbyint((t[i] - a) / T);
            ls.add(k[i], t[i], 1.0);
        }
        if (!ls.line(&a, &T) || !(T > 0))
            return f;
    }
    // A sample whose rounding repeats the previous placed sample's count (one of the two is
    // delayed past half a period) leaves only the one nearer its grid point placed.
    const size_t M = 400;
    std::vector<size_t> ring; // the placed samples; ring[head..] are in the running fit
    ring.reserve(n);
    size_t head = 0;
    LineSums run;
    double last_k = -INFINITY, last_r = 0.0;
    for (size_t i = 0; i < n; ++i) {
        double ra = a, rT = T;
        // The bootstrap's line until the running one has as many samples: a line's error at
        // its newest end is 2 rms / sqrt(its samples), which must stay well inside the margin
        // between the jitter and half a period.
        if (run.n >= (double)m0 && !run.line(&ra, &rT))
            return f;
        const double ki = std::nearbyint((t[i] - ra) / rT);
        const double r = t[i] - (ra + rT * ki);
        if (ki < last_k)
            continue;
        if (ki == last_k) {
            if (std::fabs(r) >= std::fabs(last_r))
                continue;
            const size_t o = ring.back();
            ok[o] = 0;
            if (ring.size() > head)
                run.add(k[o], t[o], -1.0);
            ring.pop_back();
        }
        k[i] = ki;
        ok[i] = 1;
        last_k = ki;
        last_r = r;
        ring.push_back(i);
        run.add(ki, t[i], 1.0);
        if (ring.size() - head > M) {
            const size_t o = ring[head++];
            run.add(k[o], t[o], -1.0);
        }
    }
    // The local line at each placed sample: least squares over the placed samples within
    // +-H periods (10 s: a line's error at the ends of its window is twice its mean's, and the
    // mean stamp error goes straight into delta; a crystal's rate wanders far slower), from prefix
    // sums of the residuals about one global line (small numbers, so the differences of prefix sums
    // keep their precision).
    std::vector<size_t> idx;
    for (size_t i = 0; i < n; ++i)
        if (ok[i])
            idx.push_back(i);
    if (idx.size() < 32)
        return f;
    LineSums g;
    for (size_t i : idx)
        g.add(k[i] - k[idx[0]], t[i] - t[idx[0]], 1.0);
    double ga, gT;
    if (!g.line(&ga, &gT) || !(gT > 0))
        return f;
    const double k00 = k[idx[0]], t00 = t[idx[0]];
    const size_t np = idx.size();
    std::vector<double> kk(np), u(np);
    for (size_t j = 0; j < np; ++j) {
        kk[j] = k[idx[j]] - k00;
        u[j] = t[idx[j]] - t00 - (ga + gT * kk[j]);
    }
    const double H = std::max(16.0, std::nearbyint(10e6 / gT));
    std::vector<double> fit(np);
    auto local = [&](const std::vector<char> &use) {
        // Prefix sums of 1, k, u, k^2, k u over the samples in use.
        std::vector<double> P0(np + 1, 0), P1(np + 1, 0), P2(np + 1, 0), P3(np + 1, 0),
            P4(np + 1, 0);
        for (size_t j = 0; j < np; ++j) {
            const double w = use[j] ? 1.0 : 0.0;
            P0[j + 1] = P0[j] + w;
            P1[j + 1] = P1[j] + w * kk[j];
            P2[j + 1] = P2[j] + w * u[j];
            P3[j + 1] = P3[j] + w * kk[j] * kk[j];
            P4[j + 1] = P4[j] + w * kk[j] * u[j];
        }
        size_t lo = 0, hi = 0;
        for (size_t j = 0; j < np; ++j) {
            while (kk[lo] < kk[j] - H)
                ++lo;
            while (hi < np && kk[hi] <= kk[j] + H)
                ++hi;
            LineSums w;
            w.n = P0[hi] - P0[lo];
            w.sk = P1[hi] - P1[lo];
            w.st = P2[hi] - P2[lo];
            w.skk = P3[hi] - P3[lo];
            w.skt = P4[hi] - P4[lo];
            double la = 0, lT = 0;
            fit[j] = w.line(&la, &lT) ? la + lT * kk[j] : (w.n > 0 ? w.st / w.n : 0.0);
        }
    };
    std::vector<char> use(np, 1);
    local(use);
    std::vector<double> ar(np);
    for (size_t j = 0; j < np; ++j)
        ar[j] = std::fabs(u[j] - fit[j]);
    std::vector<double> tmp = ar;
    std::nth_element(tmp.begin(), tmp.begin() + (long)(np / 2), tmp.end());
    double sig = 1.4826 * tmp[np / 2];
    // Inliers: within 4 rms (1 us at least: integer stamps of a jitter-free clock), refitted
    // without the rest so that a few delayed stamps do not pull the line.
    const double lim = std::max(4.0 * sig, 1.0);
    for (size_t j = 0; j < np; ++j)
        use[j] = ar[j] <= lim ? 1 : 0;
    local(use);
    for (size_t j = 0; j < np; ++j)
        ar[j] = std::fabs(u[j] - fit[j]);
    tmp = ar;
    std::nth_element(tmp.begin(), tmp.begin() + (long)(np / 2), tmp.end());
    sig = 1.4826 * tmp[np / 2];
    f.info.period_us = gT;
    f.info.residual_rms_us = sig;
    // Placed: within 4 rms of the local line, and less than 0.45 periods off it (nearer half a
    // period the count itself is in doubt).
    const double place = std::min(std::max(4.0 * sig, 1.0), 0.45 * gT);
    size_t kept = n - np;
    for (size_t j = 0; j < np; ++j)
        if (ar[j] > place)
            ++kept;
    f.info.kept = kept;
    if (sig > 0.22 * gT || (double)kept > 0.05 * (double)n)
        return f;
    double shift = 0.0;
    for (size_t j = 0; j < np; ++j) {
        if (ar[j] > place)
            continue;
        const size_t i = idx[j];
        f.fitted[i] = t00 + ga + gT * kk[j] + fit[j];
        shift = std::max(shift, std::fabs(f.fitted[i] - t[i]));
    }
    f.info.max_shift_us = shift;
    f.info.state = AXYB_CLOCK_FITTED;
    return f;
}

// The clock fit of a stream of int64 stamps into int64 stamps; the stamps stay as given unless
// the fit holds and its rounded stamps increase strictly.
axyb_stream_clock fit_stamps(const int64_t *utime, size_t n, std::vector<int64_t> *out)
{
    // Times relative to the first stamp: a CLOCK_REALTIME utime (~1.7e15 us) as a double would
    // keep only quarter microseconds, and its products in the sums far less.
    std::vector<double> t(n);
    for (size_t i = 0; i < n; ++i)
        t[i] = (double)(utime[i] - utime[0]);
    ClockFit f = clock_fit(t);
    out->resize(n);
    for (size_t i = 0; i < n; ++i)
        (*out)[i] = utime[0] + (int64_t)std::llround(f.fitted[i]);
    if (f.info.state == AXYB_CLOCK_FITTED)
        for (size_t i = 1; i < n; ++i)
            if ((*out)[i] <= (*out)[i - 1]) {
                f.info.state = AXYB_CLOCK_IRREGULAR;
                f.info.max_shift_us = 0.0;
                break;
            }
    if (f.info.state != AXYB_CLOCK_FITTED)
        for (size_t i = 0; i < n; ++i)
            (*out)[i] = utime[i];
    return f.info;
}

// Angular speed norms of a sequence of rotations: for each sample i, the rotation to sample
// j = i + stride (stride samples of the median step span win_us; no gap or dropout between them),
// |Log(R_i^T R_j)| / (t_j - t_i), placed at the midpoint.
struct SpeedSeries {
    std::vector<double> t, s;
};

template <class GetR>
SpeedSeries speeds(size_t n, const std::vector<double> &times, const std::vector<char> &ok,
                   double win_us, double max_gap_us, GetR get_rot)
{
    SpeedSeries out;
    const size_t stride = std::max<size_t>(1, (size_t)std::llround(win_us / median_step(times)));
    for (size_t i = 0; i + stride < n; ++i) {
        const size_t j = i + stride;
        if (!ok[i])
            continue;
        bool good = true;
        for (size_t k = i; k < j && good; ++k)
            good = ok[k + 1] && times[k + 1] - times[k] <= max_gap_us;
        if (!good)
            continue;
        const Mat3 Ri = get_rot(i), Rj = get_rot(j);
        const double dt = times[j] - times[i];
        out.t.push_back(0.5 * (times[i] + times[j]));
        out.s.push_back(lie::log_so3(Ri.transpose() * Rj).norm() / (dt * 1e-6));
    }
    return out;
}

// Linear resampling of a speed series onto grid t0 + k g (k < K); valid[k] = 0 where no two
// neighbouring speed points within max_gap_us bracket the grid point.
void resample(const SpeedSeries &ss, double t0, double g, size_t K, double max_gap_us,
              std::vector<double> *v, std::vector<char> *valid)
{
    v->assign(K, 0.0);
    valid->assign(K, 0);
    size_t j = 0;
    for (size_t k = 0; k < K; ++k) {
        const double t = t0 + (double)k * g;
        while (j + 1 < ss.t.size() && ss.t[j + 1] < t)
            ++j;
        if (j + 1 >= ss.t.size() || ss.t[j] > t)
            continue;
        const double a = ss.t[j], b = ss.t[j + 1];
        if (b - a > max_gap_us)
            continue;
        const double w = (t - a) / (b - a);
        (*v)[k] = (1 - w) * ss.s[j] + w * ss.s[j + 1];
        (*valid)[k] = 1;
    }
}

axyb_status check_common(const axyb_robot_model *model, const axyb_stream_pose *tracker, size_t nt,
                         const axyb_stream_joints *joints, size_t nj,
                         const axyb_stream_options *opt, axyb_error *err)
{
    if (model == nullptr || opt == nullptr || (tracker == nullptr && nt > 0) ||
        (joints == nullptr && nj > 0))
        return set_error(err, AXYB_EINVAL, -1, "axyb_stream: NULL argument");
    axyb_status s = axyb_model_validate(model, err);
    if (s != AXYB_OK)
        return s;
    if (!(opt->max_offset_ms > 0) || !(opt->grid_ms > 0) || !(opt->max_gap_ms > 0) ||
        !(opt->guard_ms >= 0) || !(opt->max_accel >= 0) || !(opt->min_speed >= 0) ||
        !std::isfinite(opt->max_offset_ms + opt->grid_ms + opt->pair_spacing_ms + opt->max_gap_ms +
                       opt->guard_ms + opt->max_accel + opt->min_speed))
        return set_error(err, AXYB_EINVAL, -1,
                         "axyb_stream options: max_offset_ms, grid_ms and max_gap_ms must be > 0, "
                         "the other limits >= 0 (pair_spacing_ms < 0: auto), all finite");
    s = axyb_stream_check_tracker(tracker, nt, opt->solve.tol > 0 ? opt->solve.tol : AXYB_ROT_TOL,
                                  err);
    if (s != AXYB_OK)
        return s;
    s = axyb_stream_check_joints(joints, nj, model->joints, err);
    if (s != AXYB_OK)
        return s;
    if (nt < 4 || nj < 4)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "streams too short: %zu tracker and %zu joint samples (need at least 4 "
                         "of each, and seconds of motion)",
                         nt, nj);
    return clear_error(err);
}

axyb_status coarse(const axyb_robot_model *model, const axyb_stream_pose *tr, size_t nt,
                   const axyb_stream_joints *js, size_t nj, const axyb_stream_options *opt,
                   double *coarse_ms, double *peak, axyb_error *err)
{
    const double max_gap_us = opt->max_gap_ms * kUsPerMs;
    const double g = opt->grid_ms * kUsPerMs;
    // Speeds over a 20 ms baseline (at least two grid steps): a 1 ms timestamp jitter then moves
    // a speed point by ~5%, which the correlation over seconds averages away.
    const double win = std::max(20.0 * kUsPerMs, 2.0 * g);

    std::vector<double> tt(nt), tj(nj);
    std::vector<char> okt(nt), okj(nj, 1);
    for (size_t i = 0; i < nt; ++i) {
        tt[i] = (double)tr[i].utime;
        okt[i] = tr[i].visible ? 1 : 0;
    }
    std::vector<Mat3> RB(nj);
    for (size_t i = 0; i < nj; ++i) {
        tj[i] = (double)js[i].utime;
        Pose B;
        if (!fk_pose(model, js[i].q, &B))
            return set_error(err, AXYB_EINPUT, (int)i,
                             "joint sample %zu: forward kinematics failed", i);
        RB[i] = B.R;
    }
    const SpeedSeries st = speeds(nt, tt, okt, win, max_gap_us,
                                  [&](size_t i) { return Mat3(Mat3RowCMap(tr[i].A.R)); });
    const SpeedSeries sj = speeds(nj, tj, okj, win, max_gap_us, [&](size_t i) { return RB[i]; });
    if (st.t.size() < 2 || sj.t.size() < 2)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "streams too short: no angular speed over a %.0f ms baseline without "
                         "gaps in the %s stream",
                         win / kUsPerMs, st.t.size() < 2 ? "tracker" : "joint");
    double smax = 0.0;
    for (double v : sj.s)
        smax = std::max(smax, v);
    if (!(smax > opt->min_speed))
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "no motion: the flange's largest angular speed is %.3g rad/s (min_speed "
                         "%.3g); a time offset is observable only while the robot moves",
                         smax, opt->min_speed);

    const double t0 = std::min(st.t.front(), sj.t.front());
    const double t1 = std::max(st.t.back(), sj.t.back());
    const size_t K = (size_t)((t1 - t0) / g) + 1;
    std::vector<double> vt, vj;
    std::vector<char> mt, mj;
    resample(st, t0, g, K, max_gap_us, &vt, &mt);
    resample(sj, t0, g, K, max_gap_us, &vj, &mj);

    const long L = (long)std::ceil(opt->max_offset_ms * kUsPerMs / g);
    const double overlap =
        std::min(st.t.back(), sj.t.back()) - std::max(st.t.front(), sj.t.front());
    if (overlap < 4.0 * opt->max_offset_ms * kUsPerMs + 1e6)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "streams too short: they overlap by %.0f ms of common time, need at "
                         "least %.0f (1 s plus four times max_offset_ms; are both stamped on "
                         "clocks that agree within max_offset_ms?)",
                         overlap / kUsPerMs, 4.0 * opt->max_offset_ms + 1000.0);
    // c(l) = Pearson correlation of s_T(t + l g) and s_J(t): the tracker's profile is the joints'
    // delayed by delta, so the peak is at l g = delta.
    std::vector<double> c((size_t)(2 * L + 1), -2.0);
    for (long l = -L; l <= L; ++l) {
        double n = 0, sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
        for (long k = 0; k < (long)K; ++k) {
            const long kt = k + l;
            if (kt < 0 || kt >= (long)K || !mt[(size_t)kt] || !mj[(size_t)k])
                continue;
            const double a = vt[(size_t)kt], b = vj[(size_t)k];
            n += 1;
            sa += a;
            sb += b;
            saa += a * a;
            sbb += b * b;
            sab += a * b;
        }
        if (n < 3)
            continue;
        const double va = saa - sa * sa / n, vb = sbb - sb * sb / n;
        if (va > 0 && vb > 0)
            c[(size_t)(l + L)] = (sab - sa * sb / n) / std::sqrt(va * vb);
    }
    size_t best = 0;
    for (size_t i = 1; i < c.size(); ++i)
        if (c[i] > c[best])
            best = i;
    if (c[best] < -1.5)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "no motion: the angular speed profiles do not vary over the overlap");
    if (best == 0 || best + 1 == c.size())
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "time offset outside the search range: the angular speed correlation "
                         "peaks at its edge (%+.1f ms; max_offset_ms %.1f), or the motion has no "
                         "distinct speed profile",
                         ((double)best - (double)L) * opt->grid_ms, opt->max_offset_ms);
    const double cm = c[best - 1], c0 = c[best], cp = c[best + 1];
    const double den = cm - 2 * c0 + cp;
    const double frac = den < 0 ? 0.5 * (cm - cp) / den : 0.0;
    *coarse_ms = ((double)best - (double)L + frac) * opt->grid_ms;
    if (peak != nullptr)
        *peak = c0;
    return clear_error(err);
}

// The selection of axyb_stream_pairs; edge_us keeps t - delta that far inside the joint
// stream (the refinement moves delta a little between selections).
struct Selected {
    size_t src;
    Pose B;
};

axyb_status select(const axyb_robot_model *model, const axyb_stream_pose *tr, size_t nt,
                   const axyb_stream_joints *js, size_t nj, double delta_ms,
                   const axyb_stream_options *opt, double edge_us, std::vector<Selected> *out,
                   axyb_stream_rejects *rej, axyb_error *err)
{
    const double max_gap_us = opt->max_gap_ms * kUsPerMs;
    const double guard = opt->guard_ms * kUsPerMs;
    std::vector<double> tt(nt);
    for (size_t i = 0; i < nt; ++i)
        tt[i] = (double)tr[i].utime;
    // The spacing as a stride in samples (see median_step); 0 ms takes every sample.
    const size_t stride = (size_t)std::llround(opt->pair_spacing_ms * kUsPerMs / median_step(tt));
    const double amax = opt->max_accel * 1e-12; // rad/s^2 -> rad/us^2
    const BadTimes bt = tracker_bad_times(tr, nt, max_gap_us);
    const BadTimes bj = joint_bad_times(js, nj, max_gap_us);
    axyb_stream_rejects r;
    std::memset(&r, 0, sizeof r);
    out->clear();
    bool any = false;
    size_t last = 0;
    double q[AXYB_MAX_JOINTS];
    for (size_t i = 0; i < nt; ++i) {
        const double t = (double)tr[i].utime;
        const double tq = t - delta_ms * kUsPerMs;
        if (!tr[i].visible) {
            ++r.invisible;
            continue;
        }
        if (bt.near(t, guard) || bj.near(tq, guard)) {
            ++r.gap;
            continue;
        }
        const long k = segment_of(js, nj, tq);
        if (k < 0 || tq - edge_us < (double)js[1].utime ||
            tq + edge_us > (double)js[nj - 2].utime || !segment_ok(js, (size_t)k, max_gap_us)) {
            ++r.outside;
            continue;
        }
        double acc = 0.0;
        hermite(js, (size_t)k, model->joints, tq, q, &acc);
        if (amax > 0 && acc > amax) {
            ++r.accel;
            continue;
        }
        if (any && i - last < stride) {
            ++r.spacing;
            continue;
        }
        Selected s;
        s.src = i;
        if (!fk_pose(model, q, &s.B))
            return set_error(err, AXYB_EINPUT, (int)i,
                             "tracker sample %zu: forward kinematics of the interpolated joints "
                             "failed",
                             i);
        out->push_back(s);
        last = i;
        any = true;
    }
    if (rej != nullptr)
        *rej = r;
    return clear_error(err);
}

void fill_pair(const axyb_stream_pose &p, const Pose &B, axyb_pair *out)
{
    out->A = p.A;
    pose_to(B, &out->B);
    out->sigma_pos = p.sigma_pos;
    out->sigma_rot = p.sigma_rot;
}

// B at tracker sample time t (us) and offset delta (ms), or false outside the joint stream.
bool b_at(const axyb_robot_model *model, const axyb_stream_joints *js, size_t nj, double t,
          double delta_ms, Pose *B)
{
    const double tq = t - delta_ms * kUsPerMs;
    const long k = segment_of(js, nj, tq);
    if (k < 0)
        return false;
    double q[AXYB_MAX_JOINTS];
    hermite(js, (size_t)k, model->joints, tq, q, nullptr);
    return fk_pose(model, q, B);
}

// The whitened residual of one pair (6): the measured A against Y B T, rotation Log(R_pred^T
// R_meas) / sigma_rot (tool frame), position (t_meas - t_pred) / sigma_pos (world frame).
typedef Eigen::Matrix<double, 6, 1> Vec6;
inline Vec6 residual(const Pose &A, const Pose &B, const Pose &T, const Pose &Y, double wr,
                     double wp)
{
    const Pose P = Y * B * T;
    Vec6 r;
    r.head<3>() = wr * lie::log_so3(P.R.transpose() * A.R);
    r.tail<3>() = wp * (A.t - P.t);
    return r;
}

typedef Eigen::Matrix<double, 13, 13> Mat13;
typedef Eigen::Matrix<double, 13, 1> Vec13;

struct Fine {
    Pose T, Y; // TOOL = tool_in_flange (X^-1), BASE = Y
    double delta_ms = 0.0;
    double sigma_rot = 0.0, sigma_pos = 0.0;
    double std_ms = 0.0;
    int iterations = 0;
};

// One linearisation at the current state: H = J^T J, g = J^T r, cost = r^T r, and the unweighted
// sums of squared rotation and position residuals (for the noise estimate) over the selection.
struct Linearised {
    Mat13 H;
    Mat13 M; // sum of g_i g_i^T, g_i = J_i^T r_i: the "meat" of the sandwich covariance
    Vec13 g;
    double cost = 0.0, ss_rot = 0.0, ss_pos = 0.0;
    size_t n = 0;
};

double cost_at(const axyb_robot_model *model, const axyb_stream_pose *tr,
               const axyb_stream_joints *js, size_t nj, const std::vector<Selected> &sel,
               const Fine &f, const Pose &T, const Pose &Y, double delta_ms)
{
    double c = 0.0;
    for (const Selected &s : sel) {
        Pose B;
        if (!b_at(model, js, nj, (double)tr[s.src].utime, delta_ms, &B))
            return INFINITY;
        const axyb_stream_pose &p = tr[s.src];
        const double wr = 1.0 / (p.sigma_rot > 0 ? p.sigma_rot : f.sigma_rot);
        const double wp = 1.0 / (p.sigma_pos > 0 ? p.sigma_pos : f.sigma_pos);
        c += residual(pose_from(p.A), B, T, Y, wr, wp).squaredNorm();
    }
    return c;
}

Linearised linearise(const axyb_robot_model *model, const axyb_stream_pose *tr,
                     const axyb_stream_joints *js, size_t nj, const std::vector<Selected> &sel,
                     const Fine &f)
{
    Linearised L;
    L.H.setZero();
    L.M.setZero();
    L.g.setZero();
    const double hd = 0.01; // ms, central difference in delta (the cubic is C1 at the knots)
    const double hr = 1e-6; // rad
    for (const Selected &s : sel) {
        const axyb_stream_pose &p = tr[s.src];
        const double t = (double)p.utime;
        Pose Bp, Bm;
        if (!b_at(model, js, nj, t, f.delta_ms + hd, &Bp) ||
            !b_at(model, js, nj, t, f.delta_ms - hd, &Bm))
            continue;
        const double wr = 1.0 / (p.sigma_rot > 0 ? p.sigma_rot : f.sigma_rot);
        const double wp = 1.0 / (p.sigma_pos > 0 ? p.sigma_pos : f.sigma_pos);
        const Pose A = pose_from(p.A);
        const Pose &B = s.B;
        const Vec6 r = residual(A, B, f.T, f.Y, wr, wp);
        Eigen::Matrix<double, 6, 13> J;
        for (int k = 0; k < 3; ++k) {
            Vec3 e = Vec3::Zero();
            e[k] = hr;
            J.col(k) = (residual(A, B, f.T, f.Y.retract(e, Vec3::Zero()), wr, wp) -
                        residual(A, B, f.T, f.Y.retract(-e, Vec3::Zero()), wr, wp)) /
                       (2 * hr);
            J.col(6 + k) = (residual(A, B, f.T.retract(e, Vec3::Zero()), f.Y, wr, wp) -
                            residual(A, B, f.T.retract(-e, Vec3::Zero()), f.Y, wr, wp)) /
                           (2 * hr);
            // Residuals are linear in the translations: one-sided differences of 1 are exact.
            e[k] = 1.0;
            J.col(3 + k) = residual(A, B, f.T, f.Y.retract(Vec3::Zero(), e), wr, wp) - r;
            J.col(9 + k) = residual(A, B, f.T.retract(Vec3::Zero(), e), f.Y, wr, wp) - r;
        }
        J.col(12) =
            (residual(A, Bp, f.T, f.Y, wr, wp) - residual(A, Bm, f.T, f.Y, wr, wp)) / (2 * hd);
        L.H.noalias() += J.transpose() * J;
        const Vec13 gi = J.transpose() * r;
        L.g += gi;
        L.M.noalias() += gi * gi.transpose();
        L.cost += r.squaredNorm();
        L.ss_rot += r.head<3>().squaredNorm() / (wr * wr);
        L.ss_pos += r.tail<3>().squaredNorm() / (wp * wp);
        ++L.n;
    }
    return L;
}

// The caller's cancel callback (axyb_stream_options.cancel), polled between steps.
bool cancelled(const axyb_stream_options *opt, axyb_error *err, const char *where)
{
    if (opt->cancel == nullptr || opt->cancel(opt->cancel_user) == 0)
        return false;
    set_error(err, AXYB_ECANCELLED, -1, "time-offset solve cancelled by the caller (%s)", where);
    return true;
}

axyb_status refine_offset(const axyb_robot_model *model, const axyb_stream_pose *tr, size_t nt,
                          const axyb_stream_joints *js, size_t nj, const axyb_stream_options *opt,
                          Fine *f, axyb_error *err)
{
    const bool est_rot = !(opt->solve.sigma_rot > 0), est_pos = !(opt->solve.sigma_pos > 0);
    if (!est_rot)
        f->sigma_rot = opt->solve.sigma_rot;
    if (!est_pos)
        f->sigma_pos = opt->solve.sigma_pos;
    // A margin of 2 max_gap keeps every selected sample interpolable while delta moves.
    const double edge = 2.0 * opt->max_gap_ms * kUsPerMs;
    std::vector<Selected> sel;
    const int maxit = opt->max_iterations > 0 ? opt->max_iterations : 20;
    Linearised L;
    for (int it = 0; it < maxit; ++it) {
        if (cancelled(opt, err, "joint refinement"))
            return AXYB_ECANCELLED;
        axyb_status s = select(model, tr, nt, js, nj, f->delta_ms, opt, edge, &sel, nullptr, err);
        if (s != AXYB_OK)
            return s;
        if (sel.size() < 3)
            return set_error(err, AXYB_EDEGENERATE, -1,
                             "too few pairs at a %.2f ms offset (%zu) for the joint refinement",
                             f->delta_ms, sel.size());
        L = linearise(model, tr, js, nj, sel, *f);
        if (L.n < 3)
            return set_error(err, AXYB_EDEGENERATE, -1, "too few pairs for the joint refinement");
        // Gauss-Newton step with a small Levenberg damping (the normal matrix is well
        // conditioned whenever the data determine X, Y and delta), halved while the cost rises.
        Mat13 H = L.H;
        for (int k = 0; k < 13; ++k)
            H(k, k) *= 1.0 + 1e-9;
        const Vec13 dx = -H.ldlt().solve(L.g);
        if (!dx.allFinite())
            return set_error(err, AXYB_EDEGENERATE, -1,
                             "the joint refinement of the offset is singular (no motion that "
                             "reveals the offset?)");
        double step = 1.0;
        bool moved = false;
        for (int h = 0; h < 8; ++h, step *= 0.5) {
            const Vec13 d = step * dx;
            const Pose Y = f->Y.retract(d.segment<3>(0), d.segment<3>(3));
            const Pose T = f->T.retract(d.segment<3>(6), d.segment<3>(9));
            const double dm = f->delta_ms + d[12];
            if (std::fabs(dm) > opt->max_offset_ms)
                continue;
            if (cost_at(model, tr, js, nj, sel, *f, T, Y, dm) <= L.cost) {
                f->Y = Y;
                f->T = T;
                f->delta_ms = dm;
                moved = true;
                break;
            }
        }
        f->iterations = it + 1;
        // The noise, where not given, from the residuals (3 components each of rotation and
        // position per pair): delta's std must come with weights of the right scale.
        const double n3 = 3.0 * (double)L.n;
        const double sr = std::sqrt(L.ss_rot / n3), sp = std::sqrt(L.ss_pos / n3);
        bool noise_changed = false;
        if (est_rot && sr > 0 && std::fabs(sr / f->sigma_rot - 1) > 0.01) {
            f->sigma_rot = sr;
            noise_changed = true;
        }
        if (est_pos && sp > 0 && std::fabs(sp / f->sigma_pos - 1) > 0.01) {
            f->sigma_pos = sp;
            noise_changed = true;
        }
        if ((!moved || std::fabs(step * dx[12]) < 1e-4) && !noise_changed)
            break;
    }
    // Covariance at the final state, delta's entry last: the sandwich H^-1 M H^-1 rather than
    // H^-1 alone. Timestamp jitter moves a pose along its own velocity, exactly the direction of
    // the delta column, so the pose noise is neither isotropic nor the same for every pair; H^-1
    // with isotropic sigmas then understates delta's spread (by ~1.6x at 1 ms jitter in
    // tests/timesync), the sandwich does not depend on the noise model being right.
    select(model, tr, nt, js, nj, f->delta_ms, opt, edge, &sel, nullptr, nullptr);
    L = linearise(model, tr, js, nj, sel, *f);
    const Mat13 Hi = L.H.ldlt().solve(Mat13::Identity());
    const Mat13 C = Hi * L.M * Hi;
    f->std_ms = C(12, 12) > 0 && std::isfinite(C(12, 12)) ? std::sqrt(C(12, 12)) : 0.0;
    if (std::fabs(f->delta_ms) > opt->max_offset_ms)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "time offset outside the search range: the refinement reached %.2f ms "
                         "(max_offset_ms %.1f)",
                         f->delta_ms, opt->max_offset_ms);
    return clear_error(err);
}

// AXYB_STREAM_SPACING_AUTO: the least stride k (in tracker samples) whose whitened residuals,
// at the refined state, correlate below 0.1 with those k samples later (over the sample pairs
// exactly k apart, all selected with stride 1); at most 100 ms of samples. rho1: the lag-1 value.
size_t auto_stride(const axyb_robot_model *model, const axyb_stream_pose *tr, size_t nt,
                   const axyb_stream_joints *js, size_t nj, const axyb_stream_options *opt,
                   const Fine &f, double step_us, double *rho1, axyb_error *err)
{
    axyb_stream_options o = *opt;
    o.pair_spacing_ms = 0.0;
    std::vector<Selected> sel;
    *rho1 = 0.0;
    if (select(model, tr, nt, js, nj, f.delta_ms, &o, 0.0, &sel, nullptr, err) != AXYB_OK)
        return 0;
    std::vector<Vec6> r(sel.size());
    for (size_t i = 0; i < sel.size(); ++i) {
        const axyb_stream_pose &p = tr[sel[i].src];
        const double wr = 1.0 / (p.sigma_rot > 0 ? p.sigma_rot : f.sigma_rot);
        const double wp = 1.0 / (p.sigma_pos > 0 ? p.sigma_pos : f.sigma_pos);
        r[i] = residual(pose_from(p.A), sel[i].B, f.T, f.Y, wr, wp);
    }
    const size_t kmax = std::max<size_t>(1, (size_t)std::llround(100.0 * kUsPerMs / step_us));
    for (size_t k = 1; k <= kmax; ++k) {
        double num = 0.0, d0 = 0.0, d1 = 0.0;
        size_t n = 0;
        // sel is in sample order: the partner k samples later is at most k entries on.
        for (size_t i = 0, j = 0; i < sel.size(); ++i) {
            j = std::max(j, i + 1);
            while (j < sel.size() && sel[j].src < sel[i].src + k)
                ++j;
            if (j == sel.size())
                break;
            if (sel[j].src != sel[i].src + k)
                continue;
            num += r[i].dot(r[j]);
            d0 += r[i].squaredNorm();
            d1 += r[j].squaredNorm();
            ++n;
        }
        const double rho = n > 10 && d0 > 0 && d1 > 0 ? num / std::sqrt(d0 * d1) : 0.0;
        if (k == 1)
            *rho1 = rho;
        if (rho < 0.1)
            return k;
    }
    return kmax;
}

// axyb_solve of the pairs at delta.
axyb_status solve_at(const axyb_robot_model *model, const axyb_stream_pose *tr, size_t nt,
                     const axyb_stream_joints *js, size_t nj, double delta_ms,
                     const axyb_stream_options *opt, axyb_stream_result *out,
                     std::vector<axyb_residual> *res, axyb_error *err)
{
    std::vector<Selected> sel;
    axyb_status s = select(model, tr, nt, js, nj, delta_ms, opt, 0.0, &sel, &out->rejects, err);
    if (s != AXYB_OK)
        return s;
    std::vector<axyb_pair> pairs(sel.size());
    for (size_t i = 0; i < sel.size(); ++i)
        fill_pair(tr[sel[i].src], sel[i].B, &pairs[i]);
    res->assign(sel.size(), axyb_residual());
    out->pairs = sel.size();
    return axyb_solve(pairs.data(), pairs.size(), &opt->solve, &out->result, res->data(), err);
}

// Steps 1 and 2 on the given streams: the coarse offset, the solve at it, the refinement (when
// opt->refine); out's offset fields and, at the coarse offset, its solve; f the refined state.
axyb_status offset_and_refine(const axyb_robot_model *model, const axyb_stream_pose *tr, size_t nt,
                              const axyb_stream_joints *js, size_t nj,
                              const axyb_stream_options *opt, axyb_stream_result *out,
                              std::vector<axyb_residual> *res, Fine *f, axyb_error *err)
{
    double c = 0.0, peak = 0.0;
    axyb_status s = coarse(model, tr, nt, js, nj, opt, &c, &peak, err);
    if (s != AXYB_OK)
        return s;
    out->coarse_ms = c;
    out->coarse_peak = peak;
    out->tracker_late_ms = c;
    out->std_ms = 0.0;
    out->iterations = 0;
    if (cancelled(opt, err, "after the cross-correlation"))
        return AXYB_ECANCELLED;
    // The ML solve at the coarse offset starts the joint refinement.
    s = solve_at(model, tr, nt, js, nj, c, opt, out, res, err);
    if (s != AXYB_OK || !opt->refine)
        return s;
    *f = Fine();
    f->delta_ms = c;
    f->Y = pose_from(out->result.Y);
    f->T = pose_from(out->result.X).inverse();
    f->sigma_rot = out->result.sigma_rot > 0 ? out->result.sigma_rot
                                             : std::max(out->result.rms_rotation, 1e-9);
    f->sigma_pos = out->result.sigma_pos > 0 ? out->result.sigma_pos
                                             : std::max(out->result.rms_position, 1e-9);
    s = refine_offset(model, tr, nt, js, nj, opt, f, err);
    if (s != AXYB_OK)
        return s;
    out->tracker_late_ms = f->delta_ms;
    out->std_ms = f->std_ms;
    out->iterations = f->iterations;
    return clear_error(err);
}

} // namespace
} // namespace axyb

using namespace axyb;

extern "C" {

void axyb_stream_options_default(axyb_stream_options *opt)
{
    if (opt == nullptr)
        return;
    std::memset(opt, 0, sizeof *opt);
    opt->max_offset_ms = 100.0;
    opt->grid_ms = 2.0;
    opt->pair_spacing_ms = 20.0;
    opt->max_gap_ms = 50.0;
    opt->guard_ms = 20.0;
    opt->max_accel = 20.0;
    opt->min_speed = 0.05;
    opt->max_iterations = 20;
    opt->refine = 1;
    opt->dejitter = 1;
    axyb_options_default(&opt->solve);
}

axyb_status axyb_stream_check_tracker(const axyb_stream_pose *tracker, size_t nt, double tol,
                                      axyb_error *err)
{
    if (tracker == nullptr && nt > 0)
        return set_error(err, AXYB_EINVAL, -1, "axyb_stream_check_tracker: NULL samples");
    // The pairs' length cap (check.cpp) for at most nt pairs: a sample beyond it would be refused
    // as a pair later, where the pair index no longer names the caller's sample (and line).
    const double limit = length_limit(nt);
    for (size_t i = 0; i < nt; ++i) {
        const axyb_stream_pose &p = tracker[i];
        if (i > 0 && p.utime <= tracker[i - 1].utime)
            return set_error(err, AXYB_EINPUT, (int)i,
                             "tracker sample %zu: utime %lld is not after the previous sample's "
                             "%lld (times must increase strictly)",
                             i, (long long)p.utime, (long long)tracker[i - 1].utime);
        if (!std::isfinite(p.sigma_pos) || !std::isfinite(p.sigma_rot) || p.sigma_pos < 0 ||
            p.sigma_rot < 0)
            return set_error(err, AXYB_EINPUT, (int)i,
                             "tracker sample %zu: sigma_pos %g / sigma_rot %g must be finite and "
                             ">= 0",
                             i, p.sigma_pos, p.sigma_rot);
        if (!p.visible)
            continue;
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(p.A.t[k]))
                return set_error(err, AXYB_EINPUT, (int)i,
                                 "tracker sample %zu: A translation is not finite (%g)", i,
                                 p.A.t[k]);
        for (int k = 0; k < 3; ++k)
            if (!(std::fabs(p.A.t[k]) <= limit))
                return set_error(err, AXYB_EINPUT, (int)i,
                                 "tracker sample %zu: A translation %c = %.3g is too large: "
                                 "lengths beyond %.1e overflow the solvers' sums of squares",
                                 i, "xyz"[k], p.A.t[k], limit);
        const double dev = rotation_deviation(p.A.R);
        if (!(dev <= tol))
            return set_error(err, AXYB_EINPUT, (int)i,
                             "tracker sample %zu: A rotation is not finite and orthonormal "
                             "(deviation %.2g > %g)",
                             i, dev, tol);
    }
    return clear_error(err);
}

axyb_status axyb_stream_check_joints(const axyb_stream_joints *joints, size_t nj, int njoints,
                                     axyb_error *err)
{
    if (joints == nullptr && nj > 0)
        return set_error(err, AXYB_EINVAL, -1, "axyb_stream_check_joints: NULL samples");
    if (njoints < 1 || njoints > AXYB_MAX_JOINTS)
        return set_error(err, AXYB_EINVAL, -1, "axyb_stream_check_joints: %d joints (1..%d)",
                         njoints, AXYB_MAX_JOINTS);
    for (size_t i = 0; i < nj; ++i) {
        if (i > 0 && joints[i].utime <= joints[i - 1].utime)
            return set_error(err, AXYB_EINPUT, (int)i,
                             "joint sample %zu: utime %lld is not after the previous sample's "
                             "%lld (times must increase strictly)",
                             i, (long long)joints[i].utime, (long long)joints[i - 1].utime);
        for (int j = 0; j < njoints; ++j)
            if (!std::isfinite(joints[i].q[j]))
                return set_error(err, AXYB_EINPUT, (int)i,
                                 "joint sample %zu: q%d is not finite (%g)", i, j + 1,
                                 joints[i].q[j]);
    }
    return clear_error(err);
}

axyb_status axyb_stream_clock_fit(const int64_t *utime, size_t n, int64_t *fitted,
                                  axyb_stream_clock *info, axyb_error *err)
{
    try {
        if ((utime == nullptr && n > 0) || (fitted == nullptr && n > 0) || info == nullptr)
            return set_error(err, AXYB_EINVAL, -1, "axyb_stream_clock_fit: NULL argument");
        for (size_t i = 1; i < n; ++i)
            if (utime[i] <= utime[i - 1])
                return set_error(err, AXYB_EINPUT, (int)i,
                                 "sample %zu: utime %lld is not after the previous sample's %lld "
                                 "(times must increase strictly)",
                                 i, (long long)utime[i], (long long)utime[i - 1]);
        std::vector<int64_t> out;
        if (n == 0) {
            std::memset(info, 0, sizeof *info);
            info->state = AXYB_CLOCK_SHORT;
            return clear_error(err);
        }
        *info = fit_stamps(utime, n, &out);
        std::memcpy(fitted, out.data(), n * sizeof *fitted);
        return clear_error(err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "axyb_stream_clock_fit: out of memory");
    }
}

axyb_status axyb_stream_interpolate(const axyb_stream_joints *joints, size_t nj, int njoints,
                                    double t_us, double max_gap_ms, double *q, axyb_error *err)
{
    if (joints == nullptr || q == nullptr || njoints < 1 || njoints > AXYB_MAX_JOINTS)
        return set_error(err, AXYB_EINVAL, -1, "axyb_stream_interpolate: bad argument");
    const long k = segment_of(joints, nj, t_us);
    if (k < 0)
        return set_error(err, AXYB_EINPUT, -1,
                         "time %.0f us is outside the interpolable joint stream", t_us);
    if (!segment_ok(joints, (size_t)k, max_gap_ms * kUsPerMs))
        return set_error(err, AXYB_EINPUT, (int)k,
                         "time %.0f us: joint samples %ld..%ld span a gap over %g ms", t_us, k - 1,
                         k + 2, max_gap_ms);
    hermite(joints, (size_t)k, njoints, t_us, q, nullptr);
    return clear_error(err);
}

axyb_status axyb_stream_offset_coarse(const axyb_robot_model *model,
                                      const axyb_stream_pose *tracker, size_t nt,
                                      const axyb_stream_joints *joints, size_t nj,
                                      const axyb_stream_options *opt, double *coarse_ms,
                                      double *peak, axyb_error *err)
{
    try {
        if (coarse_ms == nullptr)
            return set_error(err, AXYB_EINVAL, -1, "axyb_stream_offset_coarse: NULL output");
        axyb_status s = check_common(model, tracker, nt, joints, nj, opt, err);
        if (s != AXYB_OK)
            return s;
        return coarse(model, tracker, nt, joints, nj, opt, coarse_ms, peak, err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "axyb_stream_offset_coarse: out of memory");
    }
}

axyb_status axyb_stream_pairs(const axyb_robot_model *model, const axyb_stream_pose *tracker,
                              size_t nt, const axyb_stream_joints *joints, size_t nj,
                              double tracker_late_ms, const axyb_stream_options *opt,
                              axyb_pair *pairs, size_t *src, size_t cap, size_t *m,
                              axyb_stream_rejects *rejects, axyb_error *err)
{
    try {
        if (m == nullptr || (pairs == nullptr && cap > 0) || !std::isfinite(tracker_late_ms))
            return set_error(err, AXYB_EINVAL, -1, "axyb_stream_pairs: bad argument");
        axyb_status s = check_common(model, tracker, nt, joints, nj, opt, err);
        if (s != AXYB_OK)
            return s;
        std::vector<Selected> sel;
        s = select(model, tracker, nt, joints, nj, tracker_late_ms, opt, 0.0, &sel, rejects, err);
        if (s != AXYB_OK)
            return s;
        for (size_t i = 0; i < sel.size() && i < cap; ++i) {
            fill_pair(tracker[sel[i].src], sel[i].B, &pairs[i]);
            if (src != nullptr)
                src[i] = sel[i].src;
        }
        *m = sel.size();
        return clear_error(err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "axyb_stream_pairs: out of memory");
    }
}

axyb_status axyb_stream_solve(const axyb_robot_model *model, const axyb_stream_pose *tracker,
                              size_t nt, const axyb_stream_joints *joints, size_t nj,
                              const axyb_stream_options *opt, axyb_stream_result *out,
                              axyb_residual *residuals, size_t res_cap, axyb_error *err)
{
    try {
        if (out == nullptr || (residuals == nullptr && res_cap > 0))
            return set_error(err, AXYB_EINVAL, -1, "axyb_stream_solve: bad argument");
        std::memset(out, 0, sizeof *out);
        axyb_status s = check_common(model, tracker, nt, joints, nj, opt, err);
        if (s != AXYB_OK)
            return s;
        // AUTO spacing: the offset is refined at the default 20 ms, the final solve's spacing
        // comes from the residuals there (auto_stride).
        const bool auto_spacing = opt->pair_spacing_ms < 0;
        axyb_stream_options o_fixed = *opt;
        if (auto_spacing)
            o_fixed.pair_spacing_ms = 20.0;
        opt = &o_fixed;
        out->spacing_ms = opt->pair_spacing_ms;
        out->tracker_clock.n = nt;
        out->joints_clock.n = nj;
        // Step 0: the streams with their fitted clocks' stamps, where they are periodic (sample
        // indices stay those of the caller's arrays).
        std::vector<axyb_stream_pose> tr_fit;
        std::vector<axyb_stream_joints> js_fit;
        if (opt->dejitter) {
            std::vector<int64_t> u(std::max(nt, nj));
            for (size_t i = 0; i < nt; ++i)
                u[i] = tracker[i].utime;
            std::vector<int64_t> f;
            out->tracker_clock = fit_stamps(u.data(), nt, &f);
            if (out->tracker_clock.state == AXYB_CLOCK_FITTED) {
                tr_fit.assign(tracker, tracker + nt);
                for (size_t i = 0; i < nt; ++i)
                    tr_fit[i].utime = f[i];
            }
            for (size_t i = 0; i < nj; ++i)
                u[i] = joints[i].utime;
            out->joints_clock = fit_stamps(u.data(), nj, &f);
            if (out->joints_clock.state == AXYB_CLOCK_FITTED) {
                js_fit.assign(joints, joints + nj);
                for (size_t i = 0; i < nj; ++i)
                    js_fit[i].utime = f[i];
            }
            if (cancelled(opt, err, "after the clock fit"))
                return AXYB_ECANCELLED;
        }
        const axyb_stream_pose *tr = tr_fit.empty() ? tracker : tr_fit.data();
        const axyb_stream_joints *js = js_fit.empty() ? joints : js_fit.data();
        std::vector<axyb_residual> res;
        Fine f;
        s = offset_and_refine(model, tr, nt, js, nj, opt, out, &res, &f, err);
        if (s != AXYB_OK)
            return s;
        // The fitted stamps are a model of the sensor's clock; the pairs judge it. A stream
        // sampled at irregular instants but stamped truly (a software-timed sampler) can look
        // periodic with jitter when its irregularity is small against the period: its fitted
        // stamps are then wrong by that irregularity, and the poses fit them worse than the given
        // ones. At the refined X, Y and delta, the cost (the whitened residuals of the
        // refinement's pairs) with each stream's given stamps against its fitted ones; a stream
        // whose given stamps fit better gets them back (state AXYB_CLOCK_REJECTED) and steps 1-2
        // run again. With jitter the fitted stamps win by far: 1 ms at 200 mm/s is 0.2 mm per
        // pair against the tracker's ~0.05 mm.
        if (opt->refine && (!tr_fit.empty() || !js_fit.empty())) {
            std::vector<Selected> sel;
            s = select(model, tr, nt, js, nj, f.delta_ms, opt, 2.0 * opt->max_gap_ms * kUsPerMs,
                       &sel, nullptr, err);
            if (s != AXYB_OK)
                return s;
            const double c_fit = cost_at(model, tr, js, nj, sel, f, f.T, f.Y, f.delta_ms);
            bool redo = false;
            if (!tr_fit.empty() &&
                !(cost_at(model, tracker, js, nj, sel, f, f.T, f.Y, f.delta_ms) >= c_fit)) {
                out->tracker_clock.state = AXYB_CLOCK_REJECTED;
                tr = tracker;
                redo = true;
            }
            if (!js_fit.empty() && !(cost_at(model, tr_fit.empty() ? tracker : tr_fit.data(),
                                             joints, nj, sel, f, f.T, f.Y, f.delta_ms) >= c_fit)) {
                out->joints_clock.state = AXYB_CLOCK_REJECTED;
                js = joints;
                redo = true;
            }
            if (redo) {
                s = offset_and_refine(model, tr, nt, js, nj, opt, out, &res, &f, err);
                if (s != AXYB_OK)
                    return s;
            }
        }
        if (opt->refine) {
            // The fitted stamps' own error is common to many pairs, and a common stamp error is
            // an offset: their mean's variance (rms^2 / n per fitted stream) adds to delta's.
            double v = out->std_ms * out->std_ms;
            if (tr != tracker)
                v += std::pow(out->tracker_clock.residual_rms_us / kUsPerMs, 2) / (double)nt;
            if (js != joints)
                v += std::pow(out->joints_clock.residual_rms_us / kUsPerMs, 2) / (double)nj;
            out->std_ms = std::sqrt(v);
            if (auto_spacing) {
                std::vector<double> tt(nt);
                for (size_t i = 0; i < nt; ++i)
                    tt[i] = (double)tr[i].utime;
                const double step = median_step(tt);
                const size_t k =
                    auto_stride(model, tr, nt, js, nj, opt, f, step, &out->autocorr_lag1, err);
                if (k == 0)
                    return err != nullptr ? err->status : AXYB_EINPUT;
                // A stride of k samples: select() rounds pair_spacing_ms / step back to k.
                o_fixed.pair_spacing_ms = k == 1 ? 0.0 : (double)k * step / kUsPerMs;
                out->spacing_ms = o_fixed.pair_spacing_ms;
            }
            if (cancelled(opt, err, "before the last solve"))
                return AXYB_ECANCELLED;
            s = solve_at(model, tr, nt, js, nj, f.delta_ms, opt, out, &res, err);
            if (s != AXYB_OK)
                return s;
        }
        for (size_t i = 0; i < res.size() && i < res_cap; ++i)
            residuals[i] = res[i];
        return clear_error(err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "axyb_stream_solve: out of memory");
    }
}

} // extern "C"
