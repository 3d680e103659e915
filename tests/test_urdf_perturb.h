/* A perturbed copy of a URDF for the kinematic tests: a robot that is actually off its model, with
 * the model's text otherwise unchanged. Each named joint's <origin xyz="x y z" rpy="r p y"/> gets
 * xyz += dxyz (metres) and rpy += drpy (rad); the joint must have an <origin> with both attributes,
 * as in tests/models. Header-only, for C tests (tests/kinematics, tests/system). */
#ifndef AXYB_TEST_URDF_PERTURB_H
#define AXYB_TEST_URDF_PERTURB_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct urdf_shift {
    const char *joint;
    double dxyz[3], drpy[3];
} urdf_shift;

/* Returns a malloc'd copy of text with every shift applied, or NULL (and a message on stderr)
 * when a joint or its origin is missing. */
static inline char *urdf_perturb(const char *text, const urdf_shift *shifts, int n)
{
    char *cur = strdup(text);
    for (int k = 0; k < n && cur != NULL; k++) {
        char key[160];
        snprintf(key, sizeof key, "<joint name=\"%s\"", shifts[k].joint);
        char *j = strstr(cur, key);
        char *end = j ? strstr(j, "</joint>") : NULL;
        char *o = j ? strstr(j, "<origin") : NULL;
        char *oe = o ? strstr(o, "/>") : NULL;
        char *xyz = o ? strstr(o, "xyz=\"") : NULL, *rpy = o ? strstr(o, "rpy=\"") : NULL;
        double v[6];
        if (end == NULL || o == NULL || o > end || oe == NULL || xyz == NULL || xyz > oe ||
            rpy == NULL || rpy > oe ||
            sscanf(xyz, "xyz=\"%lf %lf %lf\"", &v[0], &v[1], &v[2]) != 3 ||
            sscanf(rpy, "rpy=\"%lf %lf %lf\"", &v[3], &v[4], &v[5]) != 3) {
            fprintf(stderr, "urdf_perturb: no <origin xyz rpy> in joint '%s'\n", shifts[k].joint);
            free(cur);
            return NULL;
        }
        for (int i = 0; i < 3; i++) {
            v[i] += shifts[k].dxyz[i];
            v[3 + i] += shifts[k].drpy[i];
        }
        char origin[256];
        int on = snprintf(origin, sizeof origin,
                          "<origin xyz=\"%.17g %.17g %.17g\" rpy=\"%.17g %.17g %.17g\"/>", v[0],
                          v[1], v[2], v[3], v[4], v[5]);
        const size_t head = (size_t)(o - cur), tail = strlen(oe + 2);
        char *next = malloc(head + (size_t)on + tail + 1);
        if (next != NULL) {
            memcpy(next, cur, head);
            memcpy(next + head, origin, (size_t)on);
            memcpy(next + head + (size_t)on, oe + 2, tail + 1);
        }
        free(cur);
        cur = next;
    }
    return cur;
}

/* The shifts the kinematic tests give tests/models/ur5e_like.urdf: every movable joint's origin
 * moved by up to 0.3 mm and turned by up to 0.05 deg, signs mixed so no two are alike. */
#define UR5E_LIKE_SHIFT_DEG (3.14159265358979323846 / 180.0)
static const urdf_shift ur5e_like_shifts[] = {
    {"shoulder_pan_joint", {0.0002, -0.0001, 0.0003}, {0, 0, 0.04 * UR5E_LIKE_SHIFT_DEG}},
    {"shoulder_lift_joint",
     {-0.0003, 0.0002, 0.0001},
     {0.05 * UR5E_LIKE_SHIFT_DEG, -0.03 * UR5E_LIKE_SHIFT_DEG, 0.02 * UR5E_LIKE_SHIFT_DEG}},
    {"elbow_joint",
     {0.0003, 0.0001, -0.0002},
     {-0.02 * UR5E_LIKE_SHIFT_DEG, 0.05 * UR5E_LIKE_SHIFT_DEG, -0.04 * UR5E_LIKE_SHIFT_DEG}},
    {"wrist_1_joint",
     {-0.0001, -0.0003, 0.0002},
     {0.03 * UR5E_LIKE_SHIFT_DEG, 0.04 * UR5E_LIKE_SHIFT_DEG, 0.05 * UR5E_LIKE_SHIFT_DEG}},
    {"wrist_2_joint",
     {0.0002, 0.0003, -0.0001},
     {-0.05 * UR5E_LIKE_SHIFT_DEG, -0.02 * UR5E_LIKE_SHIFT_DEG, 0.03 * UR5E_LIKE_SHIFT_DEG}},
    {"wrist_3_joint",
     {-0.0002, 0.0001, 0.0003},
     {0.04 * UR5E_LIKE_SHIFT_DEG, -0.05 * UR5E_LIKE_SHIFT_DEG, -0.03 * UR5E_LIKE_SHIFT_DEG}},
};
#define UR5E_LIKE_SHIFTS ((int)(sizeof ur5e_like_shifts / sizeof ur5e_like_shifts[0]))

#endif
