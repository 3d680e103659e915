// Kinematic calibration (kinematics.h): BASE, TOOL and the identifiable corrections of the robot
// model from measured tool poses or positions and joint readings.
//
// Measurement model: A_i = BASE FK(q_i; p) TOOL, the generalisation of the paper's eq. (1)
// A X = Y B with B = FK(q) depending on the model parameters p. The residual is the one of the
// maximum-likelihood refinement (refine.hpp, pair_linearize): r = [Log(R_A R_pred^T); t_A -
// t_pred] in the tracker frame, where the noise lives; its BASE and TOOL columns are exactly
// pair_dense's. A model parameter moves the chain after it rigidly: by a rotation about a
// world-fixed axis w through a point o (theta, alpha, beta, origin rotations) or a translation
// along w (d, a, origin translations). With f the tool point in the base frame this gives the
// base-frame twist phi = w, v = w x (f - o) (rotation) or phi = 0, v = w (translation), and
//   d r_rot = -Jr^-1(r_rot) R_BASE phi,   d r_pos = -R_BASE v.
//
// Pipeline (kin_solve()): validate; BASE/TOOL start (axyb_solve on the nominal FK, or a point fit
// for positions); identifiability by pivoted QR of the weighted, column-scaled Jacobian at the
// start; Levenberg-Marquardt on the identified parameters with the noise handling of refine.cpp
// (robust Huber stage and outlier classification, variance components); covariance; k-fold
// cross-validation.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include "axyb/kinematics.h"
#include "core.hpp"
#include "kin_design.hpp"
#include "noise.hpp"
#include "refine.hpp"
#include "se3.hpp"

namespace axyb
{
namespace
{

using MatX = Eigen::MatrixXd;
using VecX = Eigen::VectorXd;
using Mat6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;

constexpr double kStepTol = 1e-10;      // converged: step^T N step (sigma units) below this
constexpr double kRobustStepTol = 1e-4; // the Huber stage only prepares the classification
constexpr double kSigmaTol = 1e-3;      // variance components settled
constexpr int kSweeps = 10;
constexpr int kMaxVceUpdates = 12;
constexpr std::size_t kRobustMinSamples = 10;

enum Kind { K_THETA, K_D, K_A, K_ALPHA, K_BETA, K_TX, K_TY, K_TZ, K_RX, K_RY, K_RZ, K_COUNT };
const char *const kKindName[K_COUNT] = {"theta", "d", "a",  "alpha", "beta", "x",
                                        "y",     "z", "rx", "ry",    "rz"};

struct Def {
    axyb_kin_group group;
    int joint; // 0-based joint for JOINT, -1 otherwise
    Kind kind;
    int bt_col; // BASE/TOOL: column in pair_dense's 6x12 block, else -1
};

// The state being estimated.
struct State {
    axyb_robot_model model;
    Pose base, tool;
};

// One parameter's effect on the chain in the base frame (see the file comment).
struct Axis {
    Vec3 w = Vec3::Zero(), o = Vec3::Zero();
    bool rot = false;
};

lie::Pose to_lie(const Pose &p)
{
    lie::Pose l;
    l.R = p.R;
    l.t = p.t;
    return l;
}

Pose rz(double a)
{
    Pose p;
    p.R = Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix();
    return p;
}
Pose rx(double a)
{
    Pose p;
    p.R = Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix();
    return p;
}
Pose ry(double a)
{
    Pose p;
    p.R = Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix();
    return p;
}
Pose tr(const Vec3 &t)
{
    Pose p;
    p.t = t;
    return p;
}

bool beta_joint(const axyb_robot_model &m, int j, const axyb_kin_options &o)
{
    if (!o.hayati || m.convention == AXYB_CHAIN_URDF)
        return false;
    if (std::fabs(m.link[j].alpha) > o.parallel_tol)
        return false;
    // Standard DH: row j's alpha is between axes j and j+1 (there must be a next axis);
    // modified DH: between axes j-1 and j (there must be a previous one).
    return m.convention == AXYB_DH_STANDARD ? j + 1 < m.joints : j >= 1;
}

std::vector<Def> make_defs(const axyb_robot_model &m, const axyb_kin_options &o)
{
    std::vector<Def> d;
    const bool chain = m.convention == AXYB_CHAIN_URDF;
    for (int j = 0; j < m.joints; ++j) {
        if (chain) {
            for (int k = K_TX; k <= K_RZ; ++k)
                d.push_back({AXYB_KIN_JOINT, j, Kind(k), -1});
            continue;
        }
        for (int k = K_THETA; k <= K_ALPHA; ++k)
            d.push_back({AXYB_KIN_JOINT, j, Kind(k), -1});
        if (beta_joint(m, j, o))
            d.push_back({AXYB_KIN_JOINT, j, K_BETA, -1});
    }
    if (chain)
        for (int k = K_TX; k <= K_RZ; ++k)
            d.push_back({AXYB_KIN_TIP, -1, Kind(k), -1});
    // pair_dense's columns: [tool rot 0-2, tool trans 3-5, base rot 6-8, base trans 9-11].
    for (int k = 0; k < 3; ++k)
        d.push_back({AXYB_KIN_BASE, -1, Kind(K_RX + k), 6 + k});
    for (int k = 0; k < 3; ++k)
        d.push_back({AXYB_KIN_BASE, -1, Kind(K_TX + k), 9 + k});
    if (o.data == AXYB_KIN_POSES)
        for (int k = 0; k < 3; ++k)
            d.push_back({AXYB_KIN_TOOL, -1, Kind(K_RX + k), k});
    for (int k = 0; k < 3; ++k)
        d.push_back({AXYB_KIN_TOOL, -1, Kind(K_TX + k), 3 + k});
    return d;
}

std::string def_name(const Def &d)
{
    const char *k = kKindName[d.kind];
    switch (d.group) {
    case AXYB_KIN_JOINT:
        return d.kind >= K_TX ? std::string("origin_") + k : std::string(k);
    case AXYB_KIN_TIP:
        return std::string("tip_") + k;
    case AXYB_KIN_BASE:
        return std::string("base_") + (d.kind >= K_RX ? k : std::string("t") + k);
    default:
        return std::string("tool_") + (d.kind >= K_RX ? k : std::string("t") + k);
    }
}

// Display name with the joint number, for reasons ("d2", "origin_x3", "BASE").
std::string def_label(const Def &d)
{
    if (d.group == AXYB_KIN_JOINT)
        return def_name(d) + std::to_string(d.joint + 1);
    return def_name(d);
}

// Column of each (joint or tip slot, kind) among the active parameters, -1 if inactive.
struct ColMap {
    int c[AXYB_MAX_JOINTS + 1][K_COUNT];
};

ColMap make_colmap(const std::vector<Def> &defs, const std::vector<int> &active, int joints)
{
    ColMap cm;
    for (auto &row : cm.c)
        for (int &v : row)
            v = -1;
    for (std::size_t a = 0; a < active.size(); ++a) {
        const Def &d = defs[active[a]];
        if (d.group == AXYB_KIN_JOINT)
            cm.c[d.joint][d.kind] = (int)a;
        else if (d.group == AXYB_KIN_TIP)
            cm.c[joints][d.kind] = (int)a;
    }
    return cm;
}

// Forward kinematics with the axes of the active model parameters (axes may be NULL). The same
// products as fk.cpp, with the intermediate frames kept.
Pose chain(const axyb_robot_model &m, const double *q, const ColMap *cm, Axis *axes)
{
    Pose P;
    auto rot = [&](int col, const Pose &F, int axis) {
        if (axes != nullptr && col >= 0)
            axes[col] = Axis{F.R.col(axis), F.t, true};
    };
    auto lin = [&](int col, const Pose &F, int axis) {
        if (axes != nullptr && col >= 0)
            axes[col] = Axis{F.R.col(axis), Vec3::Zero(), false};
    };
    for (int j = 0; j < m.joints; ++j) {
        const axyb_dh_link &l = m.link[j];
        double th = l.theta, d = l.d;
        if (l.type == AXYB_JOINT_REVOLUTE)
            th += q[j];
        else
            d += q[j];
        const int *c = cm ? cm->c[j] : nullptr;
        auto col = [&](Kind k) { return c ? c[k] : -1; };
        switch (m.convention) {
        case AXYB_DH_STANDARD: {
            // A = Rz(theta) Tz(d) Tx(a) Rx(alpha) Ry(beta)
            rot(col(K_THETA), P, 2);
            lin(col(K_D), P, 2);
            Pose F = P * rz(th) * tr(Vec3(0, 0, d));
            lin(col(K_A), F, 0);
            F = F * tr(Vec3(l.a, 0, 0));
            rot(col(K_ALPHA), F, 0);
            F = F * rx(l.alpha);
            rot(col(K_BETA), F, 1);
            P = l.beta != 0.0 ? F * ry(l.beta) : F;
            break;
        }
        case AXYB_DH_MODIFIED: {
            // A = Rx(alpha) Tx(a) Ry(beta) Rz(theta) Tz(d)
            rot(col(K_ALPHA), P, 0);
            Pose F = P * rx(l.alpha);
            lin(col(K_A), F, 0);
            F = F * tr(Vec3(l.a, 0, 0));
            rot(col(K_BETA), F, 1);
            if (l.beta != 0.0)
                F = F * ry(l.beta);
            rot(col(K_THETA), F, 2);
            lin(col(K_D), F, 2);
            P = F * rz(th) * tr(Vec3(0, 0, d));
            break;
        }
        default: {
            // A = origin M(q): origin perturbed in the parent frame, rotations about the joint
            // frame's origin.
            const Pose O = P * pose_from(l.origin);
            for (int k = 0; k < 3; ++k) {
                lin(col(Kind(K_TX + k)), P, k);
                if (axes != nullptr && col(Kind(K_RX + k)) >= 0)
                    axes[col(Kind(K_RX + k))] = Axis{P.R.col(k), O.t, true};
            }
            const Vec3 axis(l.axis[0], l.axis[1], l.axis[2]);
            Pose M;
            if (l.type == AXYB_JOINT_REVOLUTE)
                M.R = Eigen::AngleAxisd(th, axis).toRotationMatrix();
            else
                M.t = d * axis;
            P = O * M;
            break;
        }
        }
    }
    if (m.convention == AXYB_CHAIN_URDF) {
        const Pose T = P * pose_from(m.tip);
        const int *c = cm ? cm->c[m.joints] : nullptr;
        for (int k = 0; k < 3; ++k) {
            if (c && c[K_TX + k] >= 0 && axes)
                axes[c[K_TX + k]] = Axis{P.R.col(k), Vec3::Zero(), false};
            if (c && c[K_RX + k] >= 0 && axes)
                axes[c[K_RX + k]] = Axis{P.R.col(k), T.t, true};
        }
        P = T;
    }
    return P;
}

// Applies a step over the active parameters.
State apply_step(const State &s, const std::vector<Def> &defs, const std::vector<int> &active,
                 const VecX &step)
{
    State o = s;
    const int n = s.model.joints;
    std::vector<Vec3> drot(n + 1, Vec3::Zero());
    Vec3 base_r = Vec3::Zero(), tool_r = Vec3::Zero();
    for (std::size_t a = 0; a < active.size(); ++a) {
        const Def &d = defs[active[a]];
        const double v = step[(Eigen::Index)a];
        if (d.group == AXYB_KIN_JOINT && d.kind <= K_BETA) {
            axyb_dh_link &l = o.model.link[d.joint];
            double *f[5] = {&l.theta, &l.d, &l.a, &l.alpha, &l.beta};
            *f[d.kind] += v;
        } else if (d.group == AXYB_KIN_JOINT || d.group == AXYB_KIN_TIP) {
            const int slot = d.group == AXYB_KIN_TIP ? n : d.joint;
            axyb_transform &T = slot == n ? o.model.tip : o.model.link[slot].origin;
            if (d.kind <= K_TZ)
                T.t[d.kind - K_TX] += v;
            else
                drot[slot][d.kind - K_RX] += v;
        } else {
            Pose &P = d.group == AXYB_KIN_BASE ? o.base : o.tool;
            Vec3 &r = d.group == AXYB_KIN_BASE ? base_r : tool_r;
            if (d.kind <= K_TZ)
                P.t[d.kind - K_TX] += v;
            else
                r[d.kind - K_RX] += v;
        }
    }
    for (int slot = 0; slot <= n; ++slot) {
        if (drot[slot].isZero(0.0))
            continue;
        axyb_transform &T = slot == n ? o.model.tip : o.model.link[slot].origin;
        Pose P = pose_from(T);
        P.R = lie::exp_so3(drot[slot]) * P.R;
        pose_to(P, &T);
    }
    o.base.R = lie::exp_so3(base_r) * o.base.R;
    o.tool.R = lie::exp_so3(tool_r) * o.tool.R;
    return o;
}

struct Sample {
    double q[AXYB_MAX_JOINTS];
    Pose A;
    double sr, sp;
};

struct Problem {
    std::vector<Def> defs;
    std::vector<int> active; // def indices being estimated
    ColMap cm;
    std::vector<Sample> d;
    std::vector<unsigned char> inlier;
    bool positions = false;
    double len = 1.0;
    bool rot_given = false, pos_given = false;
    double sig_rot = 0, sig_pos = 0;
    int max_iter = 100;
    int iterations = 0;
    int rows = 6; // residual rows per sample
};

double sigma_rot_of(const Problem &P, const Sample &s)
{
    return s.sr > 0 ? s.sr : P.sig_rot;
}
double sigma_pos_of(const Problem &P, const Sample &s)
{
    return s.sp > 0 ? s.sp : P.sig_pos;
}

// Residual (rows 0-2 rotation, 3-5 position; positions: rows 3-5 only) and, when J is given, the
// Jacobian over the active parameters (6 x n).
void sample_lin(const Problem &P, const State &s, const Sample &x, Vec6 *r, Mat6X *J,
                std::vector<Axis> *axes)
{
    Pose B = chain(s.model, x.q, J ? &P.cm : nullptr, J ? axes->data() : nullptr);
    PairLin l;
    pair_linearize(to_lie(s.tool), to_lie(s.base), to_lie(x.A), to_lie(B), &l);
    if (P.positions)
        l.r_rot.setZero();
    Mat6x12 J12;
    pair_dense(l, r, &J12);
    if (J == nullptr)
        return;
    const Mat3 Jb = -lie::jr_inv_so3(l.r_rot);
    const Vec3 f = B.R * s.tool.t + B.t; // tool point in the base frame
    const Mat3 &RY = s.base.R;
    for (std::size_t a = 0; a < P.active.size(); ++a) {
        const Def &d = P.defs[P.active[a]];
        if (d.bt_col >= 0) {
            J->col((Eigen::Index)a) = J12.col(d.bt_col);
            continue;
        }
        const Axis &ax = (*axes)[a];
        if (ax.rot) {
            J->col((Eigen::Index)a).head<3>() = Jb * (RY * ax.w);
            J->col((Eigen::Index)a).tail<3>() = -(RY * ax.w.cross(f - ax.o));
        } else {
            J->col((Eigen::Index)a).head<3>().setZero();
            J->col((Eigen::Index)a).tail<3>() = -(RY * ax.w);
        }
    }
}

// Sums of one linearisation, as refine.cpp's Lin: rows with an estimated sigma unweighted in
// (Nr, gr, Or) / (Np, gp, Op), rows of known sigma (and the robust stage) pre-weighted in
// (Ng, gg, Og). Lower triangles. er/ep: every sample's residual norms.
struct Lin {
    MatX Nr, Np, Ng;
    VecX gr, gp, gg;
    double Or = 0, Op = 0, Og = 0;
    double nr = 0, np = 0;
    std::vector<double> er, ep;
};

void lin_pass(const Problem &P, const State &s, bool robust, bool normals, Lin *L)
{
    const Eigen::Index n = (Eigen::Index)P.active.size();
    if (normals) {
        L->Nr.setZero(n, n);
        L->Np.setZero(n, n);
        L->Ng.setZero(n, n);
        L->gr.setZero(n);
        L->gp.setZero(n);
        L->gg.setZero(n);
    }
    L->Or = L->Op = L->Og = 0;
    L->nr = L->np = 0;
    L->er.resize(P.d.size());
    L->ep.resize(P.d.size());
    Mat6X J(6, n);
    std::vector<Axis> axes(P.active.size());
    Vec6 r;
    auto add = [&](int row0, double w, MatX *N, VecX *g) {
        const auto Jb = J.middleRows(row0, 3);
        N->selfadjointView<Eigen::Lower>().rankUpdate(Jb.transpose(), w);
        g->noalias() += w * (Jb.transpose() * r.segment<3>(row0));
    };
    for (std::size_t i = 0; i < P.d.size(); ++i) {
        const Sample &x = P.d[i];
        const bool use = P.inlier[i] && normals;
        sample_lin(P, s, x, &r, use ? &J : nullptr, &axes);
        const double er = r.head<3>().squaredNorm(), ep = r.tail<3>().squaredNorm();
        L->er[i] = std::sqrt(er);
        L->ep[i] = std::sqrt(ep);
        if (!P.inlier[i])
            continue;
        const bool rot_rows = !P.positions;
        if (robust) {
            double w, c;
            if (rot_rows) {
                const double sr = sigma_rot_of(P, x);
                huber(L->er[i] / sr, &w, &c);
                if (use)
                    add(0, w / (sr * sr), &L->Ng, &L->gg);
                L->Og += c;
            }
            const double sp = sigma_pos_of(P, x);
            huber(L->ep[i] / sp, &w, &c);
            if (use)
                add(3, w / (sp * sp), &L->Ng, &L->gg);
            L->Og += c;
            continue;
        }
        if (rot_rows) {
            if (x.sr > 0 || P.rot_given) {
                const double sr = sigma_rot_of(P, x);
                if (use)
                    add(0, 1.0 / (sr * sr), &L->Ng, &L->gg);
                L->Og += er / (sr * sr);
            } else {
                if (use)
                    add(0, 1.0, &L->Nr, &L->gr);
                L->Or += er;
                L->nr += 3;
            }
        }
        if (x.sp > 0 || P.pos_given) {
            const double sp = sigma_pos_of(P, x);
            if (use)
                add(3, 1.0 / (sp * sp), &L->Ng, &L->gg);
            L->Og += ep / (sp * sp);
        } else {
            if (use)
                add(3, 1.0, &L->Np, &L->gp);
            L->Op += ep;
            L->np += 3;
        }
    }
}

void lin_combine(const Problem &P, const Lin &L, MatX *N, VecX *g, double *cost)
{
    const double ar = L.nr > 0 ? 1.0 / (P.sig_rot * P.sig_rot) : 0.0;
    const double ap = L.np > 0 ? 1.0 / (P.sig_pos * P.sig_pos) : 0.0;
    const MatX U = L.Ng + ar * L.Nr + ap * L.Np;
    *N = U.selfadjointView<Eigen::Lower>();
    *g = L.gg + ar * L.gr + ap * L.gp;
    *cost = L.Og + ar * L.Or + ap * L.Op;
}

// As refine.cpp's sigma_floor: finite weights on noise-free data, bounded ratio.
void sigma_floor(Problem *P)
{
    const double L = P->len;
    if (!P->rot_given)
        P->sig_rot = std::max(P->sig_rot, 1e-10);
    if (!P->pos_given)
        P->sig_pos = std::max(P->sig_pos, 1e-10 * L);
    if (P->positions)
        return;
    if (!P->rot_given && P->sig_rot * L < 1e-4 * P->sig_pos)
        P->sig_rot = 1e-4 * P->sig_pos / L;
    if (!P->pos_given && P->sig_pos < 1e-4 * P->sig_rot * L)
        P->sig_pos = 1e-4 * P->sig_rot * L;
}

// Variance components (Foerstner), as refine.cpp's sigma_update.
double sigma_update(Problem *P, const Lin &L)
{
    if (!((L.nr > 0 && !P->rot_given) || (L.np > 0 && !P->pos_given)))
        return 0;
    double change = 0;
    const MatX Nr = L.Nr.selfadjointView<Eigen::Lower>();
    const MatX Np = L.Np.selfadjointView<Eigen::Lower>();
    const Eigen::Index n = Nr.rows();
    for (int k = 0; k < kSweeps; ++k) {
        MatX N;
        VecX g;
        double cost;
        lin_combine(*P, L, &N, &g, &cost);
        Eigen::LLT<MatX> llt(N);
        if (llt.info() != Eigen::Success)
            return 0;
        const MatX Ninv = llt.solve(MatX::Identity(n, n));
        const double old_r = P->sig_rot, old_p = P->sig_pos;
        if (L.nr > 0 && !P->rot_given) {
            const double red = L.nr - Ninv.cwiseProduct(Nr).sum() / (old_r * old_r);
            if (red > 0.5)
                P->sig_rot = std::sqrt(L.Or / red);
        }
        if (L.np > 0 && !P->pos_given) {
            const double red = L.np - Ninv.cwiseProduct(Np).sum() / (old_p * old_p);
            if (red > 0.5)
                P->sig_pos = std::sqrt(L.Op / red);
        }
        sigma_floor(P);
        change = std::max(L.nr > 0 ? std::fabs(P->sig_rot / old_r - 1.0) : 0.0,
                          L.np > 0 ? std::fabs(P->sig_pos / old_p - 1.0) : 0.0);
        if (change < 0.1 * kSigmaTol)
            break;
    }
    return change;
}

// Levenberg-Marquardt with Marquardt's diagonal scaling, as refine.cpp's lm(). vce: re-estimate
// the variance components at new linearisations. Returns false at the iteration cap.
bool lm(Problem *P, State *s, bool robust, bool vce, Lin *L0)
{
    Lin L1;
    lin_pass(*P, *s, robust, true, L0);
    int updates = 0;
    double dsig = 0.0;
    if (vce) {
        dsig = sigma_update(P, *L0);
        ++updates;
    }
    double lambda = 1e-6;
    for (;;) {
        MatX N;
        VecX g;
        double cost;
        lin_combine(*P, *L0, &N, &g, &cost);
        MatX Nd = N;
        Nd.diagonal() *= 1.0 + lambda;
        Eigen::LLT<MatX> llt(Nd);
        if (llt.info() != Eigen::Success) {
            lambda = std::max(lambda * 10.0, 1e-6);
            if (lambda > 1e12)
                return false;
            continue;
        }
        const VecX step = -llt.solve(g);
        const double dn = step.dot(N * step);
        if (dn < (robust ? kRobustStepTol : kStepTol) && dsig < kSigmaTol)
            return true;
        if (P->iterations >= P->max_iter)
            return false;
        ++P->iterations;
        const State cand = apply_step(*s, P->defs, P->active, step);
        lin_pass(*P, cand, robust, true, &L1);
        MatX N1;
        VecX g1;
        double cost1;
        lin_combine(*P, L1, &N1, &g1, &cost1);
        if (cost1 <= cost) {
            *s = cand;
            std::swap(*L0, L1);
            lambda = std::max(lambda * 0.1, 1e-12);
            if (vce && updates < kMaxVceUpdates) {
                dsig = sigma_update(P, *L0);
                ++updates;
            } else {
                dsig = 0.0;
            }
        } else {
            lambda *= 10.0;
            if (lambda > 1e10)
                return true;
        }
    }
}

void sigma_robust(Problem *P, const Lin &L)
{
    std::vector<double> er, ep;
    for (std::size_t i = 0; i < P->d.size(); ++i) {
        if (!P->inlier[i])
            continue;
        if (P->d[i].sr <= 0)
            er.push_back(L.er[i]);
        if (P->d[i].sp <= 0)
            ep.push_back(L.ep[i]);
    }
    if (!P->rot_given)
        P->sig_rot = median(er) / kChi3Median;
    if (!P->pos_given)
        P->sig_pos = median(ep) / kChi3Median;
    sigma_floor(P);
}

// AXYB_OUTLIER_* where |r|/sigma > kReject (refine.cpp's classify).
std::vector<unsigned> classify(const Problem &P, const Lin &L)
{
    std::vector<unsigned> f(P.d.size(), 0u);
    for (std::size_t i = 0; i < P.d.size(); ++i) {
        if (!P.positions && L.er[i] > kReject * sigma_rot_of(P, P.d[i]))
            f[i] |= AXYB_OUTLIER_ROTATION;
        if (L.ep[i] > kReject * sigma_pos_of(P, P.d[i]))
            f[i] |= AXYB_OUTLIER_POSITION;
    }
    return f;
}

// The inlier mask from flags when at least half the samples remain and they still give more
// residuals than parameters.
bool apply_flags(Problem *P, const std::vector<unsigned> &f)
{
    std::size_t keep = 0;
    for (unsigned v : f)
        keep += v == 0;
    if (2 * keep < f.size() || keep * (std::size_t)P->rows <= P->active.size())
        return false;
    for (std::size_t i = 0; i < f.size(); ++i)
        P->inlier[i] = f[i] ? 0 : 1;
    return true;
}

// Robust stage, classification and the final weighted least squares (refine.cpp's refine()).
axyb_status fit(Problem *P, State *s, bool robust, std::vector<unsigned> *flags, Lin *L,
                axyb_error *err)
{
    flags->assign(P->d.size(), 0u);
    if (robust) {
        lin_pass(*P, *s, false, false, L);
        sigma_robust(P, *L);
        if (!lm(P, s, true, false, L))
            return set_error(err, AXYB_ENOCONVERGE, -1,
                             "kinematics: robust stage did not converge in %d iterations",
                             P->max_iter);
        sigma_robust(P, *L);
        std::vector<unsigned> f = classify(*P, *L);
        if (apply_flags(P, f))
            *flags = f;
    }
    for (int round = 0;; ++round) {
        if (!lm(P, s, false, true, L))
            return set_error(err, AXYB_ENOCONVERGE, -1,
                             "kinematics: refinement did not converge in %d iterations",
                             P->max_iter);
        if (!robust || round >= 3)
            break;
        std::fill(P->inlier.begin(), P->inlier.end(), 1);
        std::vector<unsigned> f2 = classify(*P, *L);
        if (f2 == *flags || !apply_flags(P, f2)) {
            for (std::size_t i = 0; i < flags->size(); ++i)
                P->inlier[i] = (*flags)[i] ? 0 : 1;
            break;
        }
        *flags = f2;
    }
    return AXYB_OK;
}

// Positions only: BASE and the tool point from p_i = R_Y (R_Bi t + t_Bi) + t_Y by alternating a
// rigid point fit (Horn/Kabsch via SVD) for BASE with linear least squares for t.
axyb_status point_start(const std::vector<Sample> &d, const axyb_robot_model &m, Pose *base,
                        Pose *tool, axyb_error *err)
{
    const std::size_t n = d.size();
    std::vector<Pose> B(n);
    for (std::size_t i = 0; i < n; ++i)
        B[i] = chain(m, d[i].q, nullptr, nullptr);
    Vec3 t = Vec3::Zero();
    Pose Y;
    for (int it = 0; it < 200; ++it) {
        Vec3 cf = Vec3::Zero(), cp = Vec3::Zero();
        for (std::size_t i = 0; i < n; ++i) {
            cf += B[i].R * t + B[i].t;
            cp += d[i].A.t;
        }
        cf /= double(n);
        cp /= double(n);
        Mat3 H = Mat3::Zero();
        for (std::size_t i = 0; i < n; ++i)
            H += (B[i].R * t + B[i].t - cf) * (d[i].A.t - cp).transpose();
        Eigen::JacobiSVD<Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
        const Vec3 sv = svd.singularValues();
        if (!(sv[1] > 1e-9 * sv[0]))
            return set_error(err, AXYB_EDEGENERATE, -1,
                             "positions: the flange points are collinear or coincide; BASE is "
                             "not determined");
        Mat3 D = Mat3::Identity();
        D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
        Y.R = svd.matrixV() * D * svd.matrixU().transpose();
        Y.t = cp - Y.R * cf;
        // t: sum (R_Y R_Bi)^T (p_i - t_Y - R_Y t_Bi) = sum I t (rotations are orthonormal).
        Vec3 rhs = Vec3::Zero();
        for (std::size_t i = 0; i < n; ++i)
            rhs += (Y.R * B[i].R).transpose() * (d[i].A.t - Y.t - Y.R * B[i].t);
        const Vec3 t1 = rhs / double(n);
        const double change = (t1 - t).norm();
        t = t1;
        if (change < 1e-9 * (1.0 + t.norm()))
            break;
    }
    *base = Y;
    tool->R = Mat3::Identity();
    tool->t = t;
    return AXYB_OK;
}

// Identifiability from the weighted, column-scaled Jacobian at the start (see kinematics.h).
// Fills active (identified def indices in def order) and reasons; observability and condition.
axyb_status identify(Problem *P, const State &s, double rank_tol, std::vector<int> *active,
                     std::vector<std::string> *reasons, double *observability, double *condition,
                     axyb_error *err)
{
    const std::size_t nd = P->defs.size();
    P->active.resize(nd);
    for (std::size_t k = 0; k < nd; ++k)
        P->active[k] = (int)k;
    P->cm = make_colmap(P->defs, P->active, s.model.joints);
    const Eigen::Index rows = (Eigen::Index)(P->d.size() * (std::size_t)P->rows);
    MatX J(rows, (Eigen::Index)nd);
    Mat6X Ji(6, (Eigen::Index)nd);
    std::vector<Axis> axes(nd);
    Vec6 r;
    for (std::size_t i = 0; i < P->d.size(); ++i) {
        const Sample &x = P->d[i];
        sample_lin(*P, s, x, &r, &Ji, &axes);
        const Eigen::Index r0 = (Eigen::Index)i * P->rows;
        if (P->positions) {
            J.middleRows(r0, 3) = Ji.bottomRows(3) / sigma_pos_of(*P, x);
        } else {
            J.middleRows(r0, 3) = Ji.topRows(3) / sigma_rot_of(*P, x);
            J.middleRows(r0 + 3, 3) = Ji.bottomRows(3) / sigma_pos_of(*P, x);
        }
    }
    VecX scale = J.colwise().norm().transpose();
    const double smax = scale.maxCoeff();
    std::vector<int> model_cols, bt_cols;
    reasons->assign(nd, std::string());
    for (std::size_t k = 0; k < nd; ++k) {
        if (P->defs[k].bt_col >= 0) {
            bt_cols.push_back((int)k);
        } else if (!(scale[(Eigen::Index)k] > 1e-12 * smax)) {
            (*reasons)[k] = "no effect on the measurements";
            scale[(Eigen::Index)k] = 1.0;
        } else {
            model_cols.push_back((int)k);
        }
        J.col((Eigen::Index)k) /= scale[(Eigen::Index)k];
    }
    // BASE and TOOL must be determined on their own.
    MatX Jbt(rows, (Eigen::Index)bt_cols.size());
    for (std::size_t c = 0; c < bt_cols.size(); ++c)
        Jbt.col((Eigen::Index)c) = J.col(bt_cols[c]);
    Eigen::ColPivHouseholderQR<MatX> qbt(Jbt);
    const Eigen::Index nbt = (Eigen::Index)bt_cols.size();
    for (Eigen::Index k = 0; k < nbt; ++k)
        if (!(std::fabs(qbt.matrixQR()(k, k)) > rank_tol)) {
            const int bad = bt_cols[qbt.colsPermutation().indices()[k]];
            return set_error(err, AXYB_EDEGENERATE, -1,
                             "kinematics: the samples do not determine BASE and TOOL (%s is "
                             "dependent on the others); move more joints, through larger "
                             "rotations",
                             def_name(P->defs[bad]).c_str());
        }
    // Model columns with the BASE/TOOL span projected off, then pivoted QR.
    Eigen::HouseholderQR<MatX> hbt(Jbt);
    const MatX Q = hbt.householderQ() * MatX::Identity(rows, nbt);
    MatX K(rows, (Eigen::Index)model_cols.size());
    for (std::size_t c = 0; c < model_cols.size(); ++c)
        K.col((Eigen::Index)c) = J.col(model_cols[c]);
    K -= Q * (Q.transpose() * K);
    // Exact ties (d2 and d3 of two parallel axes have equal columns) are decided in favour of the
    // earlier parameter, so the choice does not depend on rounding: a relative bias of 1e-9.
    for (Eigen::Index c = 0; c < K.cols(); ++c)
        K.col(c) *= 1.0 + 1e-9 * double(K.cols() - c) / double(K.cols());
    std::vector<int> kept;
    if (!model_cols.empty()) {
        Eigen::ColPivHouseholderQR<MatX> qk(K);
        for (Eigen::Index k = 0; k < K.cols() && k < rows; ++k) {
            if (!(std::fabs(qk.matrixQR()(k, k)) > rank_tol))
                break;
            kept.push_back(model_cols[qk.colsPermutation().indices()[k]]);
        }
    }
    active->clear();
    for (std::size_t k = 0; k < nd; ++k)
        if (P->defs[k].bt_col >= 0 || std::find(kept.begin(), kept.end(), (int)k) != kept.end())
            active->push_back((int)k);
    // Reasons: least squares of each fixed column on the identified ones; the columns with a
    // significant coefficient (unit-norm columns, so coefficients compare) span it.
    MatX Jid(rows, (Eigen::Index)active->size());
    for (std::size_t c = 0; c < active->size(); ++c)
        Jid.col((Eigen::Index)c) = J.col((*active)[c]);
    Eigen::HouseholderQR<MatX> hid(Jid);
    for (int k : model_cols) {
        if (std::find(active->begin(), active->end(), k) != active->end())
            continue;
        const VecX x = hid.solve(VecX(J.col(k)));
        const double xmax = x.cwiseAbs().maxCoeff();
        bool base = false, tool = false;
        std::string others;
        int named = 0;
        for (std::size_t c = 0; c < active->size(); ++c) {
            if (!(std::fabs(x[(Eigen::Index)c]) >= 0.1 * xmax))
                continue;
            const Def &d = P->defs[(*active)[c]];
            if (d.group == AXYB_KIN_BASE)
                base = true;
            else if (d.group == AXYB_KIN_TOOL)
                tool = true;
            else if (named++ < 3)
                others += (others.empty() ? "" : ", ") + def_label(d);
        }
        std::string why;
        if (others.empty())
            why = std::string("absorbed by ") + (base && tool ? "BASE and TOOL"
                                                 : base       ? "BASE"
                                                              : "TOOL");
        else
            why = "redundant with " + others + (named > 3 ? ", ..." : "") + (base ? ", BASE" : "") +
                  (tool ? ", TOOL" : "");
        (*reasons)[k] = why;
    }
    // Observability index O1 (Borm and Menq) and condition of the identified, scaled Jacobian.
    const Eigen::Index nid = (Eigen::Index)active->size();
    const MatX R = hid.matrixQR().topRows(nid).triangularView<Eigen::Upper>();
    Eigen::JacobiSVD<MatX> svd(R);
    const VecX sv = svd.singularValues();
    double logsum = 0;
    for (Eigen::Index k = 0; k < sv.size(); ++k)
        logsum += std::log(std::max(sv[k], 1e-300));
    *observability = std::exp(logsum / double(sv.size())) / std::sqrt(double(P->d.size()));
    *condition = sv[sv.size() - 1] > 0 ? sv[0] / sv[sv.size() - 1] : HUGE_VAL;
    return AXYB_OK;
}

axyb_status check_options(const axyb_kin_options &o, axyb_error *err)
{
    if (o.data != AXYB_KIN_POSES && o.data != AXYB_KIN_POSITIONS)
        return set_error(err, AXYB_EINVAL, -1, "kinematics: unknown data kind %ld",
                         enum_value(o.data));
    if (!(o.tol > 0) || !std::isfinite(o.tol))
        return set_error(err, AXYB_EINVAL, -1, "kinematics: tolerance %g must be positive", o.tol);
    if (!(std::isfinite(o.sigma_rot) && o.sigma_rot >= 0) ||
        !(std::isfinite(o.sigma_pos) && o.sigma_pos >= 0))
        return set_error(err, AXYB_EINVAL, -1,
                         "kinematics: sigma_rot and sigma_pos must be finite and >= 0 (0 = "
                         "estimate)");
    if (o.folds < 0 || o.folds == 1)
        return set_error(err, AXYB_EINVAL, -1, "kinematics: folds %d must be 0 or >= 2", o.folds);
    if (!(o.parallel_tol >= 0) || !std::isfinite(o.parallel_tol))
        return set_error(err, AXYB_EINVAL, -1, "kinematics: parallel_tol must be finite, >= 0");
    if (!(o.rank_tol > 0 && o.rank_tol < 1))
        return set_error(err, AXYB_EINVAL, -1, "kinematics: rank_tol %g must be in (0, 1)",
                         o.rank_tol);
    return AXYB_OK;
}

axyb_status load_samples(const axyb_kin_sample *samples, std::size_t m, const axyb_robot_model &md,
                         const axyb_kin_options &o, Problem *P, axyb_error *err)
{
    P->d.resize(m);
    for (std::size_t i = 0; i < m; ++i) {
        const axyb_kin_sample &s = samples[i];
        for (int j = 0; j < md.joints; ++j)
            if (!std::isfinite(s.q[j]))
                return set_error(err, AXYB_EINPUT, (int)i, "sample %zu: q%d is not finite (%g)", i,
                                 j + 1, s.q[j]);
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(s.A.t[k]))
                return set_error(err, AXYB_EINPUT, (int)i,
                                 "sample %zu: A translation is not finite", i);
        Sample &x = P->d[i];
        std::memcpy(x.q, s.q, sizeof x.q);
        if (o.data == AXYB_KIN_POSES) {
            axyb_error e;
            if (axyb_rotation_validate(s.A.R, o.tol, &e) != AXYB_OK)
                return set_error(err, AXYB_EINPUT, (int)i, "sample %zu: A rotation: %.200s", i,
                                 e.message);
            x.A = pose_from(s.A);
        } else {
            x.A.t = Vec3(s.A.t[0], s.A.t[1], s.A.t[2]);
        }
        if (!(std::isfinite(s.sigma_rot) && s.sigma_rot >= 0) ||
            !(std::isfinite(s.sigma_pos) && s.sigma_pos >= 0))
            return set_error(err, AXYB_EINPUT, (int)i,
                             "sample %zu: sigma_rot and sigma_pos must be finite and >= 0", i);
        x.sr = s.sigma_rot;
        x.sp = s.sigma_pos;
    }
    // Robust (noise.hpp): one huge tracker translation must not set the sigma floors' length.
    P->len = robust_spread(m, [P](std::size_t i) { return P->d[i].A.t; });
    if (!(P->len > 0))
        P->len = 1.0;
    return AXYB_OK;
}

// The start: BASE and TOOL on the nominal model. Poses: axyb_solve (auto, robust, sigmas
// estimated: the model error is not the noise the user may have given). Its sigmas weight the
// identifiability test where none are given.
axyb_status start_state(Problem *P, const axyb_robot_model &nominal, const axyb_kin_options &o,
                        State *s, axyb_result *start, axyb_error *err)
{
    s->model = nominal;
    std::memset(start, 0, sizeof *start);
    if (P->positions) {
        axyb_status st = point_start(P->d, nominal, &s->base, &s->tool, err);
        if (st != AXYB_OK)
            return st;
        pose_to(s->tool.inverse(), &start->X);
        pose_to(s->base, &start->Y);
        start->diag.pairs = (int)P->d.size();
        Lin L;
        lin_pass(*P, *s, false, false, &L);
        sigma_robust(P, L);
        return AXYB_OK;
    }
    std::vector<axyb_pair> pairs(P->d.size());
    for (std::size_t i = 0; i < P->d.size(); ++i) {
        pose_to(P->d[i].A, &pairs[i].A);
        pose_to(chain(nominal, P->d[i].q, nullptr, nullptr), &pairs[i].B);
        pairs[i].sigma_rot = P->d[i].sr;
        pairs[i].sigma_pos = P->d[i].sp;
    }
    axyb_options so;
    axyb_options_default(&so);
    so.method = AXYB_METHOD_AUTO;
    so.tol = o.tol;
    so.robust = 1;
    so.covariance = 0;
    axyb_status st = axyb_solve(pairs.data(), pairs.size(), &so, start, nullptr, err);
    if (st != AXYB_OK)
        return st;
    s->base = pose_from(start->Y);
    s->tool = pose_from(start->X).inverse();
    if (!P->rot_given)
        P->sig_rot = start->sigma_rot;
    if (!P->pos_given)
        P->sig_pos = start->sigma_pos;
    sigma_floor(P);
    return AXYB_OK;
}

// Mean prediction errors at held-out samples, k-fold (fold = index mod k), each fold fitted from
// the full solution with the full fit's identified set and noise, outliers excluded.
void cross_validate(const Problem &full, const State &s, int folds, axyb_kin_result *res)
{
    res->folds = 0;
    res->cv_position = res->cv_rotation = NAN;
    if (folds < 2)
        return;
    double sp = 0, sr = 0;
    int count = 0;
    for (int f = 0; f < folds; ++f) {
        Problem P = full;
        P.rot_given = P.pos_given = true; // the full fit's noise, fixed
        P.iterations = 0;
        std::size_t train = 0;
        for (std::size_t i = 0; i < P.d.size(); ++i) {
            if ((int)(i % (std::size_t)folds) == f)
                P.inlier[i] = 0;
            train += P.inlier[i];
        }
        if (train * (std::size_t)P.rows <= P.active.size())
            return;
        State t = s;
        Lin L;
        if (!lm(&P, &t, false, false, &L))
            return;
        for (std::size_t i = 0; i < P.d.size(); ++i) {
            if ((int)(i % (std::size_t)folds) != f || !full.inlier[i])
                continue;
            sp += L.ep[i];
            sr += L.er[i];
            ++count;
        }
    }
    if (count == 0)
        return;
    res->folds = folds;
    res->cv_position = sp / count;
    res->cv_rotation = full.positions ? 0.0 : sr / count;
}

void fill_params(const Problem &P, const State &start, const State &s,
                 const std::vector<int> &active, const std::vector<std::string> &reasons,
                 const MatX &C, axyb_kin_result *res)
{
    res->count = (int)P.defs.size();
    res->identified = (int)active.size();
    for (std::size_t k = 0; k < P.defs.size(); ++k) {
        const Def &d = P.defs[k];
        axyb_kin_param &p = res->param[k];
        std::memset(&p, 0, sizeof p);
        p.group = d.group;
        p.joint = d.group == AXYB_KIN_JOINT ? d.joint + 1 : 0;
        std::snprintf(p.name, sizeof p.name, "%s", def_name(d).c_str());
        if (d.group == AXYB_KIN_JOINT && d.kind <= K_BETA) {
            const axyb_dh_link &a = start.model.link[d.joint], &b = s.model.link[d.joint];
            const double va[5] = {a.theta, a.d, a.a, a.alpha, a.beta};
            const double vb[5] = {b.theta, b.d, b.a, b.alpha, b.beta};
            p.nominal = va[d.kind];
            p.estimate = vb[d.kind];
        } else {
            Pose a, b;
            if (d.group == AXYB_KIN_JOINT) {
                a = pose_from(start.model.link[d.joint].origin);
                b = pose_from(s.model.link[d.joint].origin);
            } else if (d.group == AXYB_KIN_TIP) {
                a = pose_from(start.model.tip);
                b = pose_from(s.model.tip);
            } else if (d.group == AXYB_KIN_BASE) {
                a = start.base;
                b = s.base;
            } else {
                a = start.tool;
                b = s.tool;
            }
            if (d.kind <= K_TZ) {
                p.nominal = a.t[d.kind - K_TX];
                p.estimate = b.t[d.kind - K_TX];
            } else {
                p.nominal = 0.0;
                p.estimate = lie::log_so3(b.R * a.R.transpose())[d.kind - K_RX];
            }
        }
        const auto it = std::find(active.begin(), active.end(), (int)k);
        if (it != active.end()) {
            const Eigen::Index a = it - active.begin();
            p.identified = 1;
            p.std = std::sqrt(std::max(C(a, a), 0.0));
        } else {
            std::snprintf(p.reason, sizeof p.reason, "%s", reasons[k].c_str());
        }
    }
}

axyb_status kin_solve(const axyb_robot_model *nominal, const axyb_kin_sample *samples,
                      std::size_t m, const axyb_kin_options *opt, axyb_kin_result *res,
                      axyb_residual *residuals, double *covariance, axyb_error *err)
{
    if (nominal == nullptr || samples == nullptr || res == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "axyb_kinematics_solve: NULL argument");
    axyb_kin_options o;
    if (opt != nullptr)
        o = *opt;
    else
        axyb_kin_options_default(&o);
    axyb_status st = check_options(o, err);
    if (st != AXYB_OK)
        return st;
    st = axyb_model_validate(nominal, err);
    if (st != AXYB_OK)
        return st;
    std::memset(res, 0, sizeof *res);
    res->data = o.data;
    Problem P;
    P.positions = o.data == AXYB_KIN_POSITIONS;
    P.rows = P.positions ? 3 : 6;
    P.defs = make_defs(*nominal, o);
    P.rot_given = o.sigma_rot > 0;
    P.pos_given = o.sigma_pos > 0;
    P.sig_rot = o.sigma_rot;
    P.sig_pos = o.sigma_pos;
    P.max_iter = o.max_iterations > 0 ? o.max_iterations : 100;
    const std::size_t need = (P.defs.size() + (std::size_t)P.rows - 1) / (std::size_t)P.rows;
    if (m * (std::size_t)P.rows < P.defs.size() || m < 3)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "kinematics: too few samples: %zu give %zu residuals for %zu parameters; "
                         "at least %zu samples are needed",
                         m, m * (std::size_t)P.rows, P.defs.size(), std::max<std::size_t>(need, 3));
    st = load_samples(samples, m, *nominal, o, &P, err);
    if (st != AXYB_OK)
        return st;
    P.inlier.assign(m, 1);

    State s0;
    st = start_state(&P, *nominal, o, &s0, &res->start, err);
    if (st != AXYB_OK)
        return st;

    std::vector<int> active;
    std::vector<std::string> reasons;
    st = identify(&P, s0, o.rank_tol, &active, &reasons, &res->observability, &res->condition, err);
    if (st != AXYB_OK)
        return st;
    P.active = active;
    P.cm = make_colmap(P.defs, P.active, nominal->joints);
    if (m * (std::size_t)P.rows <= active.size())
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "kinematics: too few samples: %zu residuals for %zu identified "
                         "parameters leave no redundancy",
                         m * (std::size_t)P.rows, active.size());

    // The user's sigmas (or the start's estimates) were only for the test above: the fit
    // estimates its own unless given.
    State s = s0;
    std::vector<unsigned> flags;
    Lin L;
    const bool robust = o.robust && m >= kRobustMinSamples;
    st = fit(&P, &s, robust, &flags, &L, err);
    if (st != AXYB_OK)
        return st;

    MatX N;
    VecX g;
    double cost;
    lin_combine(P, L, &N, &g, &cost);
    Eigen::LLT<MatX> llt(N);
    if (llt.info() != Eigen::Success)
        return set_error(err, AXYB_EDEGENERATE, -1,
                         "kinematics: normal matrix at the solution is not positive definite");
    const Eigen::Index n = (Eigen::Index)active.size();
    MatX C = llt.solve(MatX::Identity(n, n));
    C = (0.5 * (C + C.transpose())).eval(); // exactly symmetric, as a covariance is

    res->model = s.model;
    pose_to(s.base, &res->base);
    pose_to(s.tool, &res->tool);
    res->iterations = P.iterations;
    res->sigma_rot = P.positions ? 0.0 : P.sig_rot;
    res->sigma_pos = P.sig_pos;
    double sr2 = 0, sp2 = 0;
    int nin = 0;
    for (std::size_t i = 0; i < m; ++i) {
        const unsigned f = P.inlier[i] ? 0u : flags[i];
        if (residuals != nullptr) {
            residuals[i].position = L.ep[i];
            residuals[i].rotation = L.er[i];
            residuals[i].outlier = f;
        }
        if (f) {
            ++res->outliers;
        } else {
            sr2 += L.er[i] * L.er[i];
            sp2 += L.ep[i] * L.ep[i];
            ++nin;
        }
    }
    res->rms_position = std::sqrt(sp2 / nin);
    res->rms_rotation = std::sqrt(sr2 / nin);
    fill_params(P, s0, s, active, reasons, C, res);
    if (covariance != nullptr) {
        const std::size_t nd = P.defs.size();
        std::memset(covariance, 0, sizeof(double) * nd * nd);
        for (Eigen::Index a = 0; a < n; ++a)
            for (Eigen::Index b = 0; b < n; ++b)
                covariance[(std::size_t)active[a] * nd + (std::size_t)active[b]] = C(a, b);
    }
    cross_validate(P, s, std::min<int>(o.folds, (int)m), res);
    return clear_error(err);
}

} // namespace

// The planner's view (kin_design.hpp): the pool as zero-residual samples, identify() on them, then
// sample_lin()'s Jacobian of the identified set, the 12 BASE/TOOL columns first in pair_dense's
// order.
axyb_status kin_design(const axyb_robot_model &model, const Pose &base, const Pose &tool,
                       const double *pool, std::size_t count, const double *extra,
                       std::size_t extra_count, double sigma_rot, double sigma_pos, KinDesign *out,
                       axyb_error *err)
{
    axyb_kin_options o;
    axyb_kin_options_default(&o);
    Problem P;
    P.defs = make_defs(model, o);
    P.rot_given = P.pos_given = true;
    P.sig_rot = sigma_rot;
    P.sig_pos = sigma_pos;
    State s;
    s.model = model;
    s.base = base;
    s.tool = tool;
    const int n = model.joints;
    auto sample_at = [&](const double *q) {
        Sample x;
        std::memset(x.q, 0, sizeof x.q);
        for (int j = 0; j < n; ++j)
            x.q[j] = q[j];
        x.A = base * chain(model, x.q, nullptr, nullptr) * tool;
        x.sr = x.sp = 0;
        return x;
    };
    P.d.reserve(count);
    for (std::size_t i = 0; i < count; ++i)
        P.d.push_back(sample_at(pool + i * (std::size_t)n));
    P.inlier.assign(count, 1);
    std::vector<int> active;
    std::vector<std::string> reasons;
    double obs = 0, cond = 0;
    axyb_status st = identify(&P, s, o.rank_tol, &active, &reasons, &obs, &cond, err);
    if (st != AXYB_OK)
        return st;
    // BASE/TOOL first, by their pair_dense column; then the model parameters in def order.
    std::vector<int> order(12, -1);
    for (int k : active)
        if (P.defs[k].bt_col >= 0)
            order[P.defs[k].bt_col] = k;
    for (int k : active)
        if (P.defs[k].bt_col < 0)
            order.push_back(k);
    P.active = order;
    P.cm = make_colmap(P.defs, P.active, n);
    out->params = (int)order.size();
    out->J.assign(count + extra_count, Mat6X(6, (Eigen::Index)order.size()));
    std::vector<Axis> axes(order.size());
    Vec6 r;
    for (std::size_t i = 0; i < count + extra_count; ++i) {
        const Sample x = i < count ? P.d[i] : sample_at(extra + (i - count) * (std::size_t)n);
        sample_lin(P, s, x, &r, &out->J[i], &axes);
    }
    return AXYB_OK;
}

} // namespace axyb

using namespace axyb;

extern "C" {

void axyb_kin_options_default(axyb_kin_options *opt)
{
    if (opt == nullptr)
        return;
    std::memset(opt, 0, sizeof *opt);
    opt->data = AXYB_KIN_POSES;
    opt->tol = AXYB_ROT_TOL;
    opt->robust = 1;
    opt->max_iterations = 100;
    opt->folds = 5;
    opt->hayati = 1;
    opt->parallel_tol = 2.0 * M_PI / 180.0;
    opt->rank_tol = 1e-6;
}

size_t axyb_kin_parameter_count(const axyb_robot_model *model, const axyb_kin_options *opt)
{
    if (model == nullptr || axyb_model_validate(model, nullptr) != AXYB_OK)
        return 0;
    axyb_kin_options o;
    if (opt != nullptr)
        o = *opt;
    else
        axyb_kin_options_default(&o);
    try {
        return make_defs(*model, o).size();
    } catch (const std::bad_alloc &) {
        return 0;
    }
}

axyb_status axyb_kinematics_solve(const axyb_robot_model *nominal, const axyb_kin_sample *samples,
                                  size_t m, const axyb_kin_options *opt, axyb_kin_result *result,
                                  axyb_residual *residuals, double *covariance, axyb_error *err)
{
    try {
        return kin_solve(nominal, samples, m, opt, result, residuals, covariance, err);
    } catch (const std::bad_alloc &) {
        return set_error(err, AXYB_ENOMEM, -1, "kinematics: out of memory");
    }
}

axyb_status axyb_kin_predict(const axyb_kin_result *result, const double *q, size_t n,
                             axyb_transform *out, axyb_error *err)
{
    if (result == nullptr || q == nullptr || out == nullptr)
        return set_error(err, AXYB_EINVAL, -1, "axyb_kin_predict: NULL argument");
    axyb_transform B;
    axyb_status st = axyb_fk(&result->model, q, n, &B, err);
    if (st != AXYB_OK)
        return st;
    pose_to(pose_from(result->base) * pose_from(B) * pose_from(result->tool), out);
    return clear_error(err);
}

void axyb_kin_to_result(const axyb_kin_result *kin, const double *covariance, axyb_result *out)
{
    if (kin == nullptr || out == nullptr)
        return;
    *out = kin->start;
    pose_to(pose_from(kin->tool).inverse(), &out->X);
    out->Y = kin->base;
    out->rms_position = kin->rms_position;
    out->rms_rotation = kin->rms_rotation;
    out->outliers = kin->outliers;
    out->refined = 1;
    out->iterations = kin->iterations;
    out->sigma_rot = kin->sigma_rot;
    out->sigma_pos = kin->sigma_pos;
    out->has_covariance = 0;
    std::memset(out->covariance, 0, sizeof out->covariance);
    for (int k = 0; k < 3; ++k)
        out->std_tool_rot[k] = out->std_tool_pos[k] = out->std_base_rot[k] = out->std_base_pos[k] =
            0;
    if (kin->outliers > 0)
        out->diag.warnings |= AXYB_WARN_OUTLIERS;
    if (covariance == nullptr || kin->data != AXYB_KIN_POSES)
        return;
    // solve.h's order: [tool rot, tool trans, base rot, base trans]; the parameters' names say
    // which is which.
    int idx[12];
    int found = 0;
    for (int k = 0; k < kin->count; ++k) {
        const axyb_kin_param &p = kin->param[k];
        if (p.group != AXYB_KIN_BASE && p.group != AXYB_KIN_TOOL)
            continue;
        const int axis = p.name[6] - 'x';
        const int block = (p.group == AXYB_KIN_BASE ? 2 : 0) + (p.name[5] == 'r' ? 0 : 1);
        if (axis < 0 || axis > 2 || !p.identified)
            return;
        idx[3 * block + axis] = k;
        ++found;
    }
    if (found != 12)
        return;
    const std::size_t n = (std::size_t)kin->count;
    for (int a = 0; a < 12; ++a)
        for (int b = 0; b < 12; ++b)
            out->covariance[12 * a + b] = covariance[(std::size_t)idx[a] * n + (std::size_t)idx[b]];
    for (int k = 0; k < 3; ++k) {
        out->std_tool_rot[k] = std::sqrt(out->covariance[13 * k]);
        out->std_tool_pos[k] = std::sqrt(out->covariance[13 * (3 + k)]);
        out->std_base_rot[k] = std::sqrt(out->covariance[13 * (6 + k)]);
        out->std_base_pos[k] = std::sqrt(out->covariance[13 * (9 + k)]);
    }
    out->has_covariance = 1;
}

} // extern "C"
