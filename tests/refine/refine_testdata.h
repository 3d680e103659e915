/* Test data for the refinement tests: a random robot-like cell (TOOL ~100, BASE ~1000, flange
 * poses ~500 length units), exact pairs A_i = BASE B_i TOOL and isotropic Gaussian measurement
 * noise on A_i (rotation Exp(n) R_A in world axes, position + n). Header-only, static functions,
 * each test owns its generator state. */
#ifndef AXYB_REFINE_TESTDATA_H
#define AXYB_REFINE_TESTDATA_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "axyb/solve.h"
#include "axyb/transform.h"

typedef struct td_rng {
    uint64_t s;
} td_rng;

static inline uint64_t td_next(td_rng *r)
{
    /* splitmix64: small, good enough for test noise. */
    uint64_t z = (r->s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static inline double td_uniform(td_rng *r) /* (0, 1) */
{
    return ((double)(td_next(r) >> 11) + 0.5) / 9007199254740992.0;
}

static inline double td_gauss(td_rng *r)
{
    const double u = td_uniform(r), v = td_uniform(r);
    return sqrt(-2.0 * log(u)) * cos(2.0 * M_PI * v);
}

static inline void td_gauss3(td_rng *r, double s, double out[3])
{
    for (int k = 0; k < 3; ++k)
        out[k] = s * td_gauss(r);
}

/* Random unit vector times a given length. */
static inline void td_dir(td_rng *r, double len, double out[3])
{
    double n = 0;
    do {
        td_gauss3(r, 1.0, out);
        n = sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2]);
    } while (n < 1e-6);
    for (int k = 0; k < 3; ++k)
        out[k] *= len / n;
}

/* Random rotation of angle in [0, max_angle) and translation of Gaussian scale len. */
static inline void td_pose(td_rng *r, double max_angle, double len, axyb_transform *T)
{
    double w[3];
    td_dir(r, max_angle * td_uniform(r), w);
    axyb_rotation_exp(w, T->R);
    td_gauss3(r, len, T->t);
}

typedef struct td_cell {
    axyb_transform X, Y, tool; /* X = T_tool_flange, Y = T_world_base, tool = X^-1 */
} td_cell;

static inline void td_cell_random(td_rng *r, td_cell *c)
{
    td_pose(r, 3.0, 100.0, &c->tool);
    td_pose(r, 3.0, 1000.0, &c->Y);
    axyb_transform_inverse(&c->tool, &c->X);
}

/* Exact pairs for flange poses B (rotations up to 2.5 rad, translations ~500). */
static inline void td_pairs_exact(td_rng *r, const td_cell *c, axyb_pair *p, size_t m)
{
    for (size_t i = 0; i < m; ++i) {
        memset(&p[i], 0, sizeof p[i]);
        td_pose(r, 2.5, 500.0, &p[i].B);
        axyb_transform yb;
        axyb_transform_compose(&c->Y, &p[i].B, &yb);
        axyb_transform_compose(&yb, &c->tool, &p[i].A);
    }
}

/* Copies exact pairs and adds Gaussian noise (rad, length) to every A. */
static inline void td_pairs_noisy(td_rng *r, const axyb_pair *exact, axyb_pair *p, size_t m,
                                  double sig_rot, double sig_pos)
{
    for (size_t i = 0; i < m; ++i) {
        p[i] = exact[i];
        double w[3], dR[9], n[3];
        td_gauss3(r, sig_rot, w);
        axyb_rotation_exp(w, dR);
        axyb_transform d;
        memcpy(d.R, dR, sizeof dR);
        d.t[0] = d.t[1] = d.t[2] = 0;
        axyb_transform out;
        axyb_transform_compose(&d, &exact[i].A, &out); /* rotation Exp(n) R_A */
        td_gauss3(r, sig_pos, n);
        for (int k = 0; k < 3; ++k)
            out.t[k] = exact[i].A.t[k] + n[k];
        p[i].A = out;
    }
}

/* Error of an estimate in the covariance convention of solve.h:
 * e = [Log(R_tool_est R_tool^T), t_tool_est - t_tool, Log(R_base_est R_base^T), t_est - t]. */
static inline void td_error12(const td_cell *c, const axyb_result *res, double e[12])
{
    axyb_transform tool_est, d;
    axyb_transform_inverse(&res->X, &tool_est);
    axyb_transform inv;
    axyb_transform_inverse(&c->tool, &inv);
    axyb_transform_compose(&tool_est, &inv, &d);
    axyb_rotation_log(d.R, &e[0]);
    for (int k = 0; k < 3; ++k)
        e[3 + k] = tool_est.t[k] - c->tool.t[k];
    axyb_transform_inverse(&c->Y, &inv);
    axyb_transform_compose(&res->Y, &inv, &d);
    axyb_rotation_log(d.R, &e[6]);
    for (int k = 0; k < 3; ++k)
        e[9 + k] = res->Y.t[k] - c->Y.t[k];
}

#endif
