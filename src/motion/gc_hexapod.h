/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_hexapod: Stewart-platform (6-6 hexapod) leg kinematics from explicit joint coordinates.
 *
 * Frames: the base frame is NED-like (x forward, y right, z down), fixed to the floor. The platform
 * frame F_S has its origin at the centroid of the six upper joints; at the neutral pose it is level and
 * its origin is at (0, 0, -neutral_height_m) in the base frame. A pose is the displacement of F_S from
 * that neutral pose: pos_m in base-frame components, m, and the 3-2-1 Euler angles of F_S, rad.
 * Leg i joins base joint b_i to top joint t_i:
 *   leg_i = | (0, 0, -neutral_height_m) + pos_m + R(euler_rad) t_i - b_i |,   R = gc_rot321.
 */
#ifndef GC_HEXAPOD_H
#define GC_HEXAPOD_H

#include <stddef.h>

#define GC_LEGS 6

typedef struct gc_pose {
    double pos_m[3];     /* platform origin relative to its neutral position, base frame, m */
    double euler_rad[3]; /* platform attitude phi, theta, psi (3-2-1), rad */
} gc_pose;

typedef struct gc_hexapod {
    double base_m[GC_LEGS][3]; /* lower joints, base frame, m */
    double top_m[GC_LEGS][3];  /* upper joints, platform frame, m (centroid at the origin) */
    double neutral_height_m;   /* height of the platform origin above the base origin at neutral, m */
} gc_hexapod;

/* Copies and checks the geometry: finite coordinates, neutral_height_m > 0, the upper joints' centroid
 * at the platform origin (within 1e-6 m), no leg of zero length at neutral, and a forward-kinematics
 * Jacobian at neutral that is well conditioned (not a singular design). Returns 0, or -1 with a
 * one-line message in err. */
int gc_hexapod_init(gc_hexapod *h, const double base_m[GC_LEGS][3], const double top_m[GC_LEGS][3],
                    double neutral_height_m, char *err, size_t err_len);

/* Inverse kinematics: leg lengths (m) of a pose. */
void gc_hexapod_ik(const gc_hexapod *h, const gc_pose *pose, double leg_m[GC_LEGS]);

/* Jacobian J[i][j] = d leg_i / d pose_j at a pose, pose_j = (x, y, z, phi, theta, psi); also returns
 * the leg lengths when leg_m is not NULL. */
void gc_hexapod_jacobian(const gc_hexapod *h, const gc_pose *pose, double J[GC_LEGS][6], double leg_m[GC_LEGS]);

/* Forward kinematics by Newton-Raphson: *pose holds the initial guess on entry (the previous pose or
 * neutral) and the solution on return. Iterates at most max_iter times, until every leg residual is
 * below tol_m. Returns the number of iterations used (>= 0), or -1 when it did not converge or the
 * Jacobian was singular (then *pose holds the last iterate). Allocates nothing. */
int gc_hexapod_fk(const gc_hexapod *h, const double leg_m[GC_LEGS], gc_pose *pose, int max_iter, double tol_m);

#endif
