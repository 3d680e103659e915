// The paper's uniqueness conditions (Section III) as diagnostics: axyb_check.
//
// Everything here is O(m) or O(m log m) with 3x3 / 4-vector blocks, so the daemon can run it on
// every new pair and axyb_solve can run it before every solve.
//
// Quantities (relative rotations are taken to pair 0 as in (27a): R_rel_i = R_A0^T R_Ai, i >= 1):
// - beta_i, the relative rotation angles; max_axis_spread, the largest angle between the lines
//   of two relative rotation axes (beta_i > kAngleEps only), by a two-sweep search (exact when
//   the widest pair involves the axis farthest from the first one; always a lower bound that is
//   0 exactly when all axes are parallel, which is what the test needs);
// - distinct_rotations: greedy clustering of the A rotations at kAngleEps (sorted by a fixed
//   projection of the quaternion, so O(m log m));
// - the "rotation system" of the check: the stacked linearised relative-rotation equations
//   [I - R_Ai^T R_Aj], i < j (a rotation Q of X commuting with every relative rotation is
//   unobservable). Its Gram matrix is sum_{i<j} (2I - M_ij - M_ij^T) = m^2 I - S^T S with
//   S = sum_i R_Ai, so its singular values are sqrt(m^2 - sigma_k(S)^2);
// - the position system F = [R_Ai, -I] of (32): F^T F = [[mI, -S^T], [-S, mI]] has eigenvalues
//   m -/+ sigma_k(S), so its singular values are sqrt(m -/+ sigma_k(S)). Both systems are
//   singular exactly when all relative rotations share one axis (or are all identity): m >= 3
//   distinct rotations do not suffice then, contrary to a literal reading of Thm 3.3.
//
// Thresholds (documented in solve.h terms): kAngleEps = 1e-6 rad for "rotation equal", "relative
// angle 0" and "relative angle pi"; kAxisEps = 1e-6 rad for "axes parallel/perpendicular";
// kRankRatio (core.hpp) = 1e-6 on smallest/largest singular value for "rank deficient" (the
// eigenvalue route is accurate to ~1e-8 relative); kWarnRatio = 1e-3 for the near-degenerate
// warning.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include <Eigen/SVD>

#include "core.hpp"

using namespace axyb;

namespace
{

constexpr double kAngleEps = 1e-6;
constexpr double kAxisEps = 1e-6;

// Angle in [0, pi/2] between the lines spanned by unit vectors u and v.
double line_angle(const Vec3 &u, const Vec3 &v)
{
    return std::atan2(u.cross(v).norm(), std::fabs(u.dot(v)));
}

// Angle in [0, pi] between the rotations of unit quaternions p and q: 4 asin(|p -/+ q| / 2).
double quat_angle(const Eigen::Vector4d &p, const Eigen::Vector4d &q)
{
    const double c = p.dot(q) >= 0.0 ? (p - q).norm() : (p + q).norm();
    return 4.0 * std::asin(std::min(1.0, 0.5 * c));
}

struct Rel {
    Vec3 axis;   // unit (meaningful when moving)
    bool moving; // beta > kAngleEps
    bool half;   // beta within kAngleEps of pi
};

// sin^2 of the angle between the lines of unit u and v: monotone on [0, pi/2] and, through the
// cross product, accurate for small angles; cheaper than an atan2 per comparison.
double line_key(const Vec3 &u, const Vec3 &v)
{
    return u.cross(v).squaredNorm();
}

// A half-turn ambiguity about u: every relative rotation is about u, or a half-turn about an axis
// perpendicular to u, and at least one is the latter. Then Rot(u, pi) commutes with all of them
// and X, Y have a second solution (the discrete case of Thm 3.2).
bool half_turn_ambiguity(const std::vector<Rel> &rel, const Vec3 &u)
{
    bool any_perp = false;
    for (const Rel &r : rel) {
        if (!r.moving)
            continue;
        const double ang = line_angle(r.axis, u);
        if (ang <= kAxisEps)
            continue;
        if (r.half && ang >= M_PI / 2 - kAxisEps) {
            any_perp = true;
            continue;
        }
        return false;
    }
    return any_perp;
}

int count_distinct(const std::vector<Eigen::Quaterniond> &qa)
{
    // Canonical sign: largest-magnitude component positive, so nearby rotations get nearby
    // 4-vectors. Sort by a fixed generic projection; two rotations within kAngleEps have
    // quaternions within kAngleEps/2, hence projections within kAngleEps/2.
    const Eigen::Vector4d dir = Eigen::Vector4d(0.5377, 0.1832, -0.2258, 0.7862).normalized();
    const std::size_t m = qa.size();
    std::vector<std::pair<double, std::size_t>> key(m);
    std::vector<Eigen::Vector4d> c(m);
    for (std::size_t i = 0; i < m; ++i) {
        const Eigen::Vector4d q(qa[i].w(), qa[i].x(), qa[i].y(), qa[i].z());
        Eigen::Index k;
        q.cwiseAbs().maxCoeff(&k);
        c[i] = q[k] < 0.0 ? Eigen::Vector4d(-q) : q;
        key[i] = {c[i].dot(dir), i};
    }
    // Bucket (counting) sort on the key, then insertion sort of the nearly sorted result:
    // O(m) expected instead of O(m log m).
    {
        std::vector<std::size_t> count(m + 1, 0);
        auto bucket = [m](double k) {
            const double u = 0.5 * (k + 1.0) * (double)m;
            return u <= 0.0 ? std::size_t{0} : std::min(m - 1, (std::size_t)u);
        };
        for (const auto &k : key)
            ++count[bucket(k.first) + 1];
        for (std::size_t b = 0; b < m; ++b)
            count[b + 1] += count[b];
        std::vector<std::pair<double, std::size_t>> sorted(m);
        for (const auto &k : key)
            sorted[count[bucket(k.first)]++] = k;
        for (std::size_t i = 1; i < m; ++i)
            for (std::size_t j = i; j > 0 && sorted[j] < sorted[j - 1]; --j)
                std::swap(sorted[j], sorted[j - 1]);
        key.swap(sorted);
    }
    std::vector<std::size_t> reps; // in increasing key order
    for (std::size_t s = 0; s < m; ++s) {
        const std::size_t i = key[s].second;
        bool same = false;
        for (std::size_t r = reps.size(); r-- > 0;) {
            const std::size_t j = reps[r];
            if (c[j].dot(dir) < key[s].first - kAngleEps)
                break;
            if (quat_angle(c[i], c[j]) <= kAngleEps) {
                same = true;
                break;
            }
        }
        if (!same)
            reps.push_back(i);
    }
    return (int)reps.size();
}

} // namespace

namespace axyb
{

axyb_status check_pairs(const axyb_pair *pairs, std::size_t m, axyb_diagnostics *diag,
                        axyb_error *err, std::vector<Eigen::Quaterniond> *qa)
{
    axyb_diagnostics &d = *diag;
    d.pairs = (int)m;
    d.degenerate = 0;
    std::vector<Eigen::Quaterniond> own;
    std::vector<Eigen::Quaterniond> &q = qa != nullptr ? *qa : own;
    q.resize(m);
    Mat3 S = Mat3::Zero();
    for (std::size_t i = 0; i < m; ++i) {
        const Mat3RowCMap RA(pairs[i].A.R);
        S += RA;
        q[i] = quat_from_rotation(RA);
    }
    d.distinct_rotations = count_distinct(q);

    // Relative rotations to pair 0, (27a). beta = 2 atan2(|v|, |w|) is monotone in
    // |v| / (|v| + |w|), so only the extremes need an atan2; "moving" and "half" compare |v| and
    // |w| against tan(kAngleEps / 2).
    std::vector<Rel> rel;
    rel.reserve(m);
    const double te = std::tan(0.5 * kAngleEps);
    const Eigen::Quaterniond a0 = m ? q[0] : Eigen::Quaterniond(1, 0, 0, 0);
    int moving = 0;
    bool any_half = false;
    double kmin = INFINITY, kmax = -INFINITY;
    std::size_t imin = 0, imax = 0;
    std::vector<Eigen::Vector2d> nw(m);
    for (std::size_t i = 1; i < m; ++i) {
        const Eigen::Quaterniond r = a0.conjugate() * q[i];
        const double n = r.vec().norm(), w = std::fabs(r.w());
        nw[i] = Eigen::Vector2d(n, w);
        Rel x;
        x.axis = n > 0.0 ? Vec3(r.vec() / n) : Vec3::UnitX();
        x.moving = n > te * w;
        x.half = w <= te * n;
        const double k = n / (n + w);
        if (k < kmin) {
            kmin = k;
            imin = i;
        }
        if (k > kmax) {
            kmax = k;
            imax = i;
        }
        moving += x.moving;
        any_half = any_half || x.half;
        rel.push_back(x);
    }
    d.min_rel_angle = m > 1 ? 2.0 * std::atan2(nw[imin][0], nw[imin][1]) : 0.0;
    d.max_rel_angle = m > 1 ? 2.0 * std::atan2(nw[imax][0], nw[imax][1]) : 0.0;

    // Axis spread, two sweeps on sin^2 of the line angle; atan2 only for the result.
    d.max_axis_spread = 0.0;
    const Rel *first = nullptr;
    for (const Rel &r : rel)
        if (r.moving) {
            first = &r;
            break;
        }
    if (first != nullptr) {
        const Rel *far = first;
        double best = 0.0;
        for (const Rel &r : rel)
            if (r.moving && line_key(r.axis, first->axis) > best) {
                best = line_key(r.axis, first->axis);
                far = &r;
            }
        const Rel *far2 = far;
        double best2 = 0.0;
        for (const Rel &r : rel)
            if (r.moving && line_key(r.axis, far->axis) > best2) {
                best2 = line_key(r.axis, far->axis);
                far2 = &r;
            }
        d.max_axis_spread =
            std::max(line_angle(far->axis, first->axis), line_angle(far2->axis, far->axis));
    }

    // Half-turn ambiguity candidates: the axis of a generic relative rotation if there is one;
    // else (all half-turns) the first axis, the first non-parallel one, and their common normal.
    bool half_turn = false;
    if (any_half && first != nullptr && d.max_axis_spread > kAxisEps) {
        const Rel *generic = nullptr;
        for (const Rel &r : rel)
            if (r.moving && !r.half) {
                generic = &r;
                break;
            }
        if (generic != nullptr) {
            half_turn = half_turn_ambiguity(rel, generic->axis);
        } else {
            const Rel *other = nullptr;
            for (const Rel &r : rel)
                if (r.moving && line_angle(r.axis, first->axis) > kAxisEps) {
                    other = &r;
                    break;
                }
            half_turn = half_turn_ambiguity(rel, first->axis) ||
                        (other != nullptr &&
                         (half_turn_ambiguity(rel, other->axis) ||
                          half_turn_ambiguity(rel, first->axis.cross(other->axis).normalized())));
        }
    }

    // Rotation and position systems from the singular values of S.
    const Vec3 sig = Eigen::JacobiSVD<Mat3>(S).singularValues(); // decreasing
    const double md = (double)m;
    const double top = std::min(sig[0], md), low = std::min(sig[2], md);
    d.rot_sv_min = std::sqrt(std::max(0.0, (md - top) * (md + top)));
    d.rot_sv_max = std::sqrt(std::max(0.0, (md - low) * (md + low)));
    d.rot_cond = d.rot_sv_min > 0.0 ? d.rot_sv_max / d.rot_sv_min : INFINITY;
    d.pos_sv_min = std::sqrt(std::max(0.0, md - top));
    d.pos_sv_max = std::sqrt(md + top);
    d.pos_cond = d.pos_sv_min > 0.0 ? d.pos_sv_max / d.pos_sv_min : INFINITY;

    char *sum = d.summary;
    const std::size_t n = sizeof d.summary;
    unsigned f = 0;
    if (m < 3)
        f |= AXYB_DEGEN_TOO_FEW_PAIRS;
    if (m >= 2 && moving == 0)
        f |= AXYB_DEGEN_NO_ROTATION;
    if (m >= 1 && d.distinct_rotations < 3)
        f |= AXYB_DEGEN_REPEATED;
    if (moving > 0 && d.max_axis_spread <= kAxisEps)
        f |= AXYB_DEGEN_SAME_AXIS;
    if (half_turn)
        f |= AXYB_DEGEN_HALF_TURN;
    if (m >= 1 && !(d.rot_sv_min > kRankRatio * d.rot_sv_max))
        f |= AXYB_DEGEN_ROT_RANK;
    if (m >= 1 && !(d.pos_sv_min > kRankRatio * d.pos_sv_max))
        f |= AXYB_DEGEN_POS_RANK;
    d.degenerate = f;

    if (f & AXYB_DEGEN_TOO_FEW_PAIRS)
        std::snprintf(sum, n,
                      "only %zu pair%s: at least 3 are needed to determine X and Y (Thm 3.1)", m,
                      m == 1 ? "" : "s");
    else if (f & AXYB_DEGEN_NO_ROTATION)
        std::snprintf(sum, n,
                      "all A rotations are the same (relative angles <= %.0e rad): the rotations "
                      "of X and Y are unobservable; change the tool orientation between poses",
                      kAngleEps);
    else if (f & AXYB_DEGEN_REPEATED)
        std::snprintf(sum, n,
                      "only %d distinct rotations among %zu pairs: at least 3 are needed (Thm 3.3)",
                      d.distinct_rotations, m);
    else if (f & AXYB_DEGEN_SAME_AXIS)
        std::snprintf(sum, n,
                      "all relative rotations share one axis: rotation about it is unobservable, "
                      "and so is translation along it (Thm 3.2)");
    else if (f & AXYB_DEGEN_HALF_TURN)
        std::snprintf(
            sum, n,
            "relative rotations are only half-turns (pi) about axes perpendicular to "
            "one direction (or rotations about it): X and Y have two solutions (Thm 3.2)");
    else if (f & AXYB_DEGEN_ROT_RANK)
        std::snprintf(sum, n,
                      "relative rotation system is rank deficient (singular value ratio %.1e <= "
                      "%.0e): rotations nearly share one axis",
                      d.rot_sv_max > 0 ? d.rot_sv_min / d.rot_sv_max : 0.0, kRankRatio);
    else if (f & AXYB_DEGEN_POS_RANK)
        std::snprintf(sum, n,
                      "position system (32) is rank deficient (singular value ratio %.1e <= %.0e)",
                      d.pos_sv_min / d.pos_sv_max, kRankRatio);
    if (f != 0)
        return set_error(err, AXYB_EDEGENERATE, -1, "%s", sum);

    if (d.rot_sv_min < kWarnRatio * d.rot_sv_max || d.pos_sv_min < kWarnRatio * d.pos_sv_max) {
        d.warnings |= AXYB_WARN_NEAR_DEGENERATE;
        std::snprintf(sum, n,
                      "near-degenerate: condition numbers %.1e (relative rotations), %.1e "
                      "(positions); axis spread %.3g deg",
                      d.rot_cond, d.pos_cond, d.max_axis_spread * 180.0 / M_PI);
    } else {
        std::snprintf(sum, n,
                      "ok: %zu pairs, %d distinct rotations, axis spread %.1f deg, relative angles "
                      "%.1f..%.1f deg",
                      m, d.distinct_rotations, d.max_axis_spread * 180.0 / M_PI,
                      d.min_rel_angle * 180.0 / M_PI, d.max_rel_angle * 180.0 / M_PI);
    }
    return clear_error(err);
}

} // namespace axyb
