/* Shared helpers of the libaxyb tests: a fixed-seed generator, random poses, comparisons. */
#ifndef AXYB_TESTUTIL_H
#define AXYB_TESTUTIL_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "axyb/axyb.h"

/* xorshift64*: reproducible across platforms, unlike rand(). */
typedef struct rng {
    uint64_t s;
} rng;

static inline double rng_uniform(rng *r) /* [0, 1) */
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    return (double)((r->s * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}

static inline double rng_range(rng *r, double lo, double hi)
{
    return lo + (hi - lo) * rng_uniform(r);
}

static inline double rng_normal(rng *r)
{
    double u = rng_uniform(r), v = rng_uniform(r);
    if (u < 1e-300)
        u = 1e-300;
    return sqrt(-2.0 * log(u)) * cos(2.0 * M_PI * v);
}

static inline void rng_unit3(rng *r, double v[3])
{
    double n;
    do {
        v[0] = rng_normal(r);
        v[1] = rng_normal(r);
        v[2] = rng_normal(r);
        n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    } while (n < 1e-6);
    v[0] /= n;
    v[1] /= n;
    v[2] /= n;
}

/* Uniformly distributed rotation (normalised Gaussian quaternion). */
static inline void rng_rotation(rng *r, double R[9])
{
    axyb_quat q;
    double n;
    do {
        q.w = rng_normal(r);
        q.x = rng_normal(r);
        q.y = rng_normal(r);
        q.z = rng_normal(r);
        n = sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    } while (n < 1e-6);
    q.w /= n;
    q.x /= n;
    q.y /= n;
    q.z /= n;
    axyb_quat_to_matrix(&q, R);
}

static inline void rng_transform(rng *r, double tscale, axyb_transform *T)
{
    rng_rotation(r, T->R);
    for (int i = 0; i < 3; ++i)
        T->t[i] = rng_range(r, -tscale, tscale);
}

/* Rotation by `angle` about a random axis. */
static inline void rng_rotation_angle(rng *r, double angle, double R[9])
{
    double k[3];
    rng_unit3(r, k);
    axyb_rotation_from_axis_angle(k, angle, R);
}

/* A = Y B X^-1: the noise-free measurement for flange pose B. */
static inline void make_pair(const axyb_transform *X, const axyb_transform *Y,
                             const axyb_transform *B, axyb_pair *p)
{
    axyb_transform Xi, YB;
    memset(p, 0, sizeof *p);
    axyb_transform_inverse(X, &Xi);
    axyb_transform_compose(Y, B, &YB);
    axyb_transform_compose(&YB, &Xi, &p->A);
    p->B = *B;
}

static inline double max_abs_diff(const double *a, const double *b, int n)
{
    double m = 0.0;
    for (int i = 0; i < n; ++i)
        if (fabs(a[i] - b[i]) > m || a[i] != a[i] || b[i] != b[i])
            m = (a[i] != a[i] || b[i] != b[i]) ? INFINITY : fabs(a[i] - b[i]);
    return m;
}

static inline double tnorm(const double t[3])
{
    return sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
}

static inline double tdist(const double a[3], const double b[3])
{
    const double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return tnorm(d);
}

#endif
