/* The benchmark cell of bench_solve and bench_stages: Table I PUMA 560, BASE/TOOL of eq. (41)
 * orthonormalised, random joint angles, Table II noise level 1 on the tool pose (uniform +-0.01
 * deg on its Z-Y-Z Euler angles, +-0.1 mm on its position). Deterministic (fixed seed). */
#ifndef AXYB_BENCH_CELL_H
#define AXYB_BENCH_CELL_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "axyb/axyb.h"

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;

static inline double uniform(double lo, double hi)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    const double u = (double)((rng_state * 2685821657736338717ull) >> 11) / 9007199254740992.0;
    return lo + (hi - lo) * u;
}

static inline void make_cell(axyb_transform *X, axyb_transform *Y)
{
    static const double base[12] = {-0.99908, -0.03266, 0.02786,  164.226, 0.02737,  0.01553,
                                    0.99950,  301.638,  -0.03308, 0.99935, -0.01462, -962.841};
    static const double tool[12] = {-0.97651, -0.09468, -0.19356, 9.190,   0.06362, -0.98493,
                                    0.16082,  5.397,    -0.20587, 0.14473, 0.96782, 62.628};
    axyb_transform TOOL;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            Y->R[3 * r + c] = base[4 * r + c];
            TOOL.R[3 * r + c] = tool[4 * r + c];
        }
        Y->t[r] = base[4 * r + 3];
        TOOL.t[r] = tool[4 * r + 3];
    }
    axyb_rotation_orthonormalize(Y->R, Y->R, NULL);
    axyb_rotation_orthonormalize(TOOL.R, TOOL.R, NULL);
    axyb_transform_inverse(&TOOL, X);
}

static inline void make_pairs(const axyb_transform *X, const axyb_transform *Y, axyb_pair *p,
                              size_t m)
{
    axyb_robot_model puma;
    axyb_model_builtin("puma560", &puma, NULL);
    axyb_transform Xi;
    axyb_transform_inverse(X, &Xi);
    const double deg = M_PI / 180.0;
    for (size_t i = 0; i < m; ++i) {
        double q[6], e[3];
        for (int j = 0; j < 6; ++j)
            q[j] = uniform(-2.5, 2.5);
        memset(&p[i], 0, sizeof p[i]);
        axyb_fk(&puma, q, 6, &p[i].B, NULL);
        axyb_transform YB;
        axyb_transform_compose(Y, &p[i].B, &YB);
        axyb_transform_compose(&YB, &Xi, &p[i].A); /* tool in world, noise-free */
        axyb_rotation_to_zyz(p[i].A.R, e);
        for (int k = 0; k < 3; ++k) {
            e[k] += uniform(-0.01, 0.01) * deg;
            p[i].A.t[k] += uniform(-0.1, 0.1);
        }
        axyb_rotation_from_zyz(e, p[i].A.R);
    }
}

#endif
