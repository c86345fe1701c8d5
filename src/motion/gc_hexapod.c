/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_hexapod: Stewart-platform (6-6 hexapod) inverse kinematics, analytic Jacobian and Newton-Raphson
 * forward kinematics. See gc_hexapod.h for frames and conventions. No allocation, no state. */
#include "motion/gc_hexapod.h"

#include "util/gc_err.h"
#include "util/gc_math.h"

#include <math.h>
#include <string.h>

#define GC_HEXAPOD_CENTROID_TOL_M 1e-6 /* allowed offset of the top joints' centroid from the origin, m */
#define GC_HEXAPOD_LEG_MIN_M      1e-3 /* shortest acceptable leg at the neutral pose, m */
#define GC_HEXAPOD_COND_MAX       1e6  /* largest acceptable ||J||_inf ||J^-1||_inf at neutral, - */
/* Smallest pivot gc_solve accepts in the FK Newton step. J's entries are unit-vector components (-)
 * and lever arms (m/rad) of order 0.1..1, so 1e-12 flags a Jacobian singular to working precision. */
#define GC_HEXAPOD_PIVOT_MIN 1e-12

/* p = (0, 0, -h) + pos + R t_i - b_i: leg i as a vector from its base joint, base frame, m. */
static void gc_hexapod_leg_vec(const gc_hexapod *h, const double R[3][3], const double pos_m[3], int i, double p_m[3])
{
    double rt_m[3];
    gc_mat3_mul_vec(R, h->top_m[i], rt_m);
    p_m[0] = pos_m[0] + rt_m[0] - h->base_m[i][0];
    p_m[1] = pos_m[1] + rt_m[1] - h->base_m[i][1];
    p_m[2] = -h->neutral_height_m + pos_m[2] + rt_m[2] - h->base_m[i][2];
}

static double gc_hexapod_norm3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static double gc_hexapod_dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* dR/dphi, dR/dtheta and dR/dpsi (per rad) of R = Rz(psi) Ry(theta) Rx(phi), differentiated entry by
 * entry from the closed form of gc_rot321. */
static void gc_hexapod_drot(const double e_rad[3], double dR[3][3][3])
{
    const double cf = cos(e_rad[0]), sf = sin(e_rad[0]);
    const double ct = cos(e_rad[1]), st = sin(e_rad[1]);
    const double cp = cos(e_rad[2]), sp = sin(e_rad[2]);
    /* d/dphi: first column is independent of phi */
    dR[0][0][0] = 0.0;
    dR[0][0][1] = cf * st * cp + sf * sp;
    dR[0][0][2] = -sf * st * cp + cf * sp;
    dR[0][1][0] = 0.0;
    dR[0][1][1] = cf * st * sp - sf * cp;
    dR[0][1][2] = -sf * st * sp - cf * cp;
    dR[0][2][0] = 0.0;
    dR[0][2][1] = cf * ct;
    dR[0][2][2] = -sf * ct;
    /* d/dtheta */
    dR[1][0][0] = -st * cp;
    dR[1][0][1] = sf * ct * cp;
    dR[1][0][2] = cf * ct * cp;
    dR[1][1][0] = -st * sp;
    dR[1][1][1] = sf * ct * sp;
    dR[1][1][2] = cf * ct * sp;
    dR[1][2][0] = -ct;
    dR[1][2][1] = -sf * st;
    dR[1][2][2] = -cf * st;
    /* d/dpsi: last row is independent of psi */
    dR[2][0][0] = -ct * sp;
    dR[2][0][1] = -sf * st * sp - cf * cp;
    dR[2][0][2] = -cf * st * sp + sf * cp;
    dR[2][1][0] = ct * cp;
    dR[2][1][1] = sf * st * cp - cf * sp;
    dR[2][1][2] = cf * st * cp + sf * sp;
    dR[2][2][0] = 0.0;
    dR[2][2][1] = 0.0;
    dR[2][2][2] = 0.0;
}

void gc_hexapod_ik(const gc_hexapod *h, const gc_pose *pose, double leg_m[GC_LEGS])
{
    double R[3][3], p_m[3];
    gc_rot321(pose->euler_rad, R);
    for (int i = 0; i < GC_LEGS; i++) {
        gc_hexapod_leg_vec(h, R, pose->pos_m, i, p_m);
        leg_m[i] = gc_hexapod_norm3(p_m);
    }
}

/* Row i of the Jacobian: unit leg vector n (d leg / d pos, -) and n . (dR/de_k t_i) (d leg / d e_k,
 * m/rad). A zero-length leg has no direction; its row is left zero (a singular Jacobian). */
static void gc_hexapod_jacobian_row(const gc_hexapod *h, int i, const double p_m[3], double len_m,
                                    const double dR[3][3][3], double row[6])
{
    double n[3] = {0.0, 0.0, 0.0}, drt_m[3];
    if (len_m > 0.0)
        for (int k = 0; k < 3; k++)
            n[k] = p_m[k] / len_m;
    for (int k = 0; k < 3; k++) {
        row[k] = n[k];
        gc_mat3_mul_vec(dR[k], h->top_m[i], drt_m);
        row[3 + k] = gc_hexapod_dot3(n, drt_m);
    }
}

void gc_hexapod_jacobian(const gc_hexapod *h, const gc_pose *pose, double J[GC_LEGS][6], double leg_m[GC_LEGS])
{
    double R[3][3], dR[3][3][3], p_m[3];
    gc_rot321(pose->euler_rad, R);
    gc_hexapod_drot(pose->euler_rad, dR);
    for (int i = 0; i < GC_LEGS; i++) {
        gc_hexapod_leg_vec(h, R, pose->pos_m, i, p_m);
        const double len_m = gc_hexapod_norm3(p_m);
        gc_hexapod_jacobian_row(h, i, p_m, len_m, dR, J[i]);
        if (leg_m)
            leg_m[i] = len_m;
    }
}

static int gc_hexapod_finite_n(const double *x, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return 0;
    return 1;
}

static int gc_hexapod_pose_finite(const gc_pose *pose)
{
    return gc_hexapod_finite_n(pose->pos_m, 3) && gc_hexapod_finite_n(pose->euler_rad, 3);
}

/* Legs must be finite and positive, the guess finite and the tolerance a finite positive length. */
static int gc_hexapod_fk_inputs_ok(const double leg_m[GC_LEGS], const gc_pose *pose, double tol_m)
{
    if (!gc_hexapod_finite_n(leg_m, GC_LEGS) || !gc_hexapod_pose_finite(pose))
        return 0;
    for (int i = 0; i < GC_LEGS; i++)
        if (!(leg_m[i] > 0.0))
            return 0;
    return isfinite(tol_m) && tol_m > 0.0;
}

/* One Newton update: solves J dx = r (r = leg(pose) - leg_target, m) and applies pose -= dx. Returns 0,
 * or -1 (pose untouched) when J is singular or the updated pose would not be finite. */
static int gc_hexapod_newton_step(double J[GC_LEGS][6], double r_m[GC_LEGS], gc_pose *pose)
{
    gc_pose next = *pose;
    if (gc_solve(6, &J[0][0], r_m, GC_HEXAPOD_PIVOT_MIN) != 0)
        return -1;
    for (int k = 0; k < 3; k++) {
        next.pos_m[k] -= r_m[k];         /* m */
        next.euler_rad[k] -= r_m[3 + k]; /* rad */
    }
    if (!gc_hexapod_pose_finite(&next))
        return -1;
    *pose = next;
    return 0;
}

/* Residual r = leg(pose) - leg_target (m) and the Jacobian at pose; returns max |r|, m (NaN if any
 * residual is not finite, so that it never compares below a tolerance). */
static double gc_hexapod_residual(const gc_hexapod *h, const double leg_m[GC_LEGS], const gc_pose *pose,
                                  double J[GC_LEGS][6], double r_m[GC_LEGS])
{
    double max_m = 0.0;
    gc_hexapod_jacobian(h, pose, J, r_m);
    for (int i = 0; i < GC_LEGS; i++) {
        r_m[i] -= leg_m[i];
        if (!isfinite(r_m[i]))
            return NAN;
        max_m = fmax(max_m, fabs(r_m[i]));
    }
    return max_m;
}

/* Iterations used = Newton updates applied: 0 when the guess already meets tol_m. */
int gc_hexapod_fk(const gc_hexapod *h, const double leg_m[GC_LEGS], gc_pose *pose, int max_iter, double tol_m)
{
    double J[GC_LEGS][6], r_m[GC_LEGS];
    if (!gc_hexapod_fk_inputs_ok(leg_m, pose, tol_m))
        return -1;
    for (int iter = 0;; iter++) {
        const double max_res_m = gc_hexapod_residual(h, leg_m, pose, J, r_m);
        if (max_res_m < tol_m)
            return iter;
        if (iter >= max_iter || !isfinite(max_res_m) || gc_hexapod_newton_step(J, r_m, pose) != 0)
            return -1;
    }
}

/* --- init checks --- */

static int gc_hexapod_check_finite(const gc_hexapod *h, char *err, size_t err_len)
{
    for (int i = 0; i < GC_LEGS; i++) {
        const double *b = h->base_m[i], *t = h->top_m[i];
        if (!gc_hexapod_finite_n(b, 3))
            return gc_errf(err, err_len, "base joint %d has a non-finite coordinate (%g, %g, %g) m", i + 1, b[0], b[1],
                           b[2]);
        if (!gc_hexapod_finite_n(t, 3))
            return gc_errf(err, err_len, "top joint %d has a non-finite coordinate (%g, %g, %g) m", i + 1, t[0], t[1],
                           t[2]);
    }
    if (!isfinite(h->neutral_height_m))
        return gc_errf(err, err_len, "neutral_height_m is %g; it must be a finite length", h->neutral_height_m);
    return 0;
}

static int gc_hexapod_check_centroid(const gc_hexapod *h, char *err, size_t err_len)
{
    double c_m[3] = {0.0, 0.0, 0.0};
    for (int i = 0; i < GC_LEGS; i++)
        for (int k = 0; k < 3; k++)
            c_m[k] += h->top_m[i][k] / GC_LEGS;
    if (gc_hexapod_norm3(c_m) > GC_HEXAPOD_CENTROID_TOL_M)
        return gc_errf(err, err_len,
                       "top joints' centroid is at (%g, %g, %g) m; it must be the platform "
                       "origin",
                       c_m[0], c_m[1], c_m[2]);
    return 0;
}

static double gc_hexapod_inf_norm6(const double *A)
{
    double max_row = 0.0;
    for (int i = 0; i < 6; i++) {
        double s = 0.0;
        for (int j = 0; j < 6; j++)
            s += fabs(A[i * 6 + j]);
        max_row = fmax(max_row, s);
    }
    return max_row;
}

/* Leg lengths and conditioning of the Jacobian at the neutral pose. */
static int gc_hexapod_check_neutral(const gc_hexapod *h, char *err, size_t err_len)
{
    const gc_pose neutral = {{0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
    double J[GC_LEGS][6], Jinv[6][6], leg_m[GC_LEGS];
    gc_hexapod_jacobian(h, &neutral, J, leg_m);
    for (int i = 0; i < GC_LEGS; i++)
        if (!(leg_m[i] > GC_HEXAPOD_LEG_MIN_M))
            return gc_errf(err, err_len, "leg %d is %g m long at the neutral pose; it must exceed %g m", i + 1,
                           leg_m[i], GC_HEXAPOD_LEG_MIN_M);
    double cond = INFINITY; /* ||J||_inf ||J^-1||_inf, - */
    if (gc_invert(6, &J[0][0], &Jinv[0][0]) == 0)
        cond = gc_hexapod_inf_norm6(&J[0][0]) * gc_hexapod_inf_norm6(&Jinv[0][0]);
    if (!(cond <= GC_HEXAPOD_COND_MAX))
        return gc_errf(err, err_len,
                       "hexapod geometry is singular at the neutral pose (condition number "
                       "%g)",
                       cond);
    return 0;
}

int gc_hexapod_init(gc_hexapod *h, const double base_m[GC_LEGS][3], const double top_m[GC_LEGS][3],
                    double neutral_height_m, char *err, size_t err_len)
{
    gc_hexapod g; /* checked copy; *h is written only on success */
    if (!h || !base_m || !top_m)
        return gc_errf(err, err_len, "hexapod init needs non-NULL hexapod, base and top joint arrays");
    memcpy(g.base_m, base_m, sizeof g.base_m);
    memcpy(g.top_m, top_m, sizeof g.top_m);
    g.neutral_height_m = neutral_height_m;
    if (gc_hexapod_check_finite(&g, err, err_len) != 0)
        return -1;
    if (!(g.neutral_height_m > 0.0))
        return gc_errf(err, err_len, "neutral_height_m is %g m; it must be positive", g.neutral_height_m);
    if (gc_hexapod_check_centroid(&g, err, err_len) != 0 || gc_hexapod_check_neutral(&g, err, err_len) != 0)
        return -1;
    *h = g;
    return 0;
}
