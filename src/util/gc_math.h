/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_math: small dense linear algebra and attitude helpers (no allocation, no state).
 * Conventions: Euler angles e = (phi, theta, psi), rad, 3-2-1; L_IB = Rz(psi) Ry(theta) Rx(phi). */
#ifndef GC_MATH_H
#define GC_MATH_H

/* R = Rz(psi) Ry(theta) Rx(phi): body (or platform) components to inertial (or base) components. */
void gc_rot321(const double e_rad[3], double R[3][3]);

/* y = R x and y = R^T x (y may not alias x). */
void gc_mat3_mul_vec(const double R[3][3], const double x[3], double y[3]);
void gc_mat3_tmul_vec(const double R[3][3], const double x[3], double y[3]);

/* Euler rates (phidot, thetadot, psidot), rad/s, from body rates (p, q, r), rad/s, at attitude e_rad.
 * |theta| is clamped to 80 deg inside, so the transform stays finite for any input. */
void gc_euler_rates(const double e_rad[3], const double pqr_radps[3], double rates_radps[3]);

/* Solves A x = b in place for n <= 8 by Gaussian elimination with partial pivoting; A (row-major,
 * n x n, leading dimension n) and b are overwritten, x returned in b. Returns 0, or -1 when a pivot is
 * smaller than pivot_min in magnitude (singular to working precision). */
int gc_solve(int n, double *A, double *b, double pivot_min);

/* Inverse of a small n x n matrix (n <= 8) into Ainv; A is not modified. Returns 0 or -1 if singular. */
int gc_invert(int n, const double *A, double *Ainv);

static inline double gc_clamp(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

#endif
