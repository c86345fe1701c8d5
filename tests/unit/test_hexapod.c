/* SPDX-License-Identifier: GPL-2.0-or-later */
/* Unit tests for gc_hexapod: inverse kinematics against closed forms, the analytic Jacobian against
 * finite differences, and the Newton-Raphson forward kinematics (round trip, warm start, failures).
 *
 * Geometry: the "large hexapod" of the project reference -- base joint radius 1.455 m, platform joint
 * radius 0.710 m, neutral height 1.83 m, all joints in their frame's z = 0 plane. Base joints come in
 * pairs at 120k -+ 10 deg, top joints in pairs at 60 + 120k -+ 10 deg; leg i joins base joint i to the
 * neighbouring top joint, i.e. base angle 120k -+ 10 deg to top angle 120k -+ 50 deg (k = i / 2, minus
 * for even i). Every leg therefore spans 40 deg in plan view and all six are equal at neutral. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "motion/gc_hexapod.h"
#include "gc_testutil.h"

#define T_PI      3.14159265358979323846
#define T_DEG_RAD (T_PI / 180.0) /* rad per deg */

#define T_BASE_RADIUS_M    1.455
#define T_TOP_RADIUS_M     0.710
#define T_NEUTRAL_HEIGHT_M 1.83
#define T_BASE_HALF_DEG    10.0 /* base joint angle offset from its pair centre, deg */
#define T_TOP_OFFSET_DEG   50.0 /* top joint angle offset from the base pair centre, deg */
#define T_LEG_SPAN_DEG     (T_TOP_OFFSET_DEG - T_BASE_HALF_DEG) /* plan-view angle between b_i and t_i, deg */

/* --- deterministic PRNG (splitmix64) --- */

static uint64_t t_splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* Uniform in [-a, a). */
static double t_uniform(uint64_t *s, double a)
{
    const double u = (double)(t_splitmix64(s) >> 11) * 0x1.0p-53; /* [0, 1) */
    return a * (2.0 * u - 1.0);
}

/* Random pose: +-0.25 m in each translation, +-20 deg in each Euler angle. */
static void t_random_pose(uint64_t *s, gc_pose *p)
{
    for (int k = 0; k < 3; k++) {
        p->pos_m[k] = t_uniform(s, 0.25);
        p->euler_rad[k] = t_uniform(s, 20.0 * T_DEG_RAD);
    }
}

/* --- geometry --- */

static void t_large_geometry(double base_m[GC_LEGS][3], double top_m[GC_LEGS][3])
{
    for (int i = 0; i < GC_LEGS; i++) {
        const double centre_deg = 120.0 * (i / 2);
        const double sign = (i % 2 == 0) ? -1.0 : 1.0;
        const double b_rad = (centre_deg + sign * T_BASE_HALF_DEG) * T_DEG_RAD;
        const double t_rad = (centre_deg + sign * T_TOP_OFFSET_DEG) * T_DEG_RAD;
        base_m[i][0] = T_BASE_RADIUS_M * cos(b_rad);
        base_m[i][1] = T_BASE_RADIUS_M * sin(b_rad);
        base_m[i][2] = 0.0;
        top_m[i][0] = T_TOP_RADIUS_M * cos(t_rad);
        top_m[i][1] = T_TOP_RADIUS_M * sin(t_rad);
        top_m[i][2] = 0.0;
    }
}

static void t_large_hexapod(gc_hexapod *h)
{
    double base_m[GC_LEGS][3], top_m[GC_LEGS][3];
    char err[256] = "";
    t_large_geometry(base_m, top_m);
    const int rc = gc_hexapod_init(h, base_m, top_m, T_NEUTRAL_HEIGHT_M, err, sizeof err);
    if (rc != 0)
        print_error("init: %s\n", err);
    assert_int_equal(rc, 0);
}

/* Plan-view distance between a leg's joints by the law of cosines, m (independent of the cos/sin
 * coordinates above). */
static double t_plan_span_m(void)
{
    const double rb = T_BASE_RADIUS_M, rt = T_TOP_RADIUS_M;
    return sqrt(rb * rb + rt * rt - 2.0 * rb * rt * cos(T_LEG_SPAN_DEG * T_DEG_RAD));
}

static double t_pose_err(const gc_pose *a, const gc_pose *b, int angles)
{
    double e = 0.0;
    for (int k = 0; k < 3; k++)
        e = fmax(e, fabs(angles ? a->euler_rad[k] - b->euler_rad[k] : a->pos_m[k] - b->pos_m[k]));
    return e;
}

/* --- inverse kinematics --- */

/* All six legs equal sqrt(d^2 + h^2) at neutral. Tolerance 1e-12 m: both sides are a handful of
 * roundings of ~2 m quantities (eps * 2 m = 4.4e-16 m each), so 1e-12 m leaves > 100x margin. */
static void test_ik_neutral_closed_form(void **state)
{
    (void)state;
    gc_hexapod h;
    const gc_pose neutral = {{0, 0, 0}, {0, 0, 0}};
    double leg_m[GC_LEGS];
    t_large_hexapod(&h);
    gc_hexapod_ik(&h, &neutral, leg_m);
    const double d_m = t_plan_span_m(), z_m = T_NEUTRAL_HEIGHT_M;
    const double expect_m = sqrt(d_m * d_m + z_m * z_m);
    for (int i = 0; i < GC_LEGS; i++)
        ASSERT_NEAR(leg_m[i], expect_m, 1e-12);
}

/* Heave up by dz (pose z = -dz, z is down): every leg is sqrt(d^2 + (h + dz)^2). Same 1e-12 m
 * rounding argument as above. */
static void test_ik_pure_heave(void **state)
{
    (void)state;
    gc_hexapod h;
    const double dz_m[] = {-0.30, -0.05, 0.10, 0.25};
    double leg_m[GC_LEGS];
    t_large_hexapod(&h);
    const double d_m = t_plan_span_m();
    for (size_t c = 0; c < sizeof dz_m / sizeof dz_m[0]; c++) {
        const gc_pose p = {{0, 0, -dz_m[c]}, {0, 0, 0}};
        const double z_m = T_NEUTRAL_HEIGHT_M + dz_m[c];
        gc_hexapod_ik(&h, &p, leg_m);
        for (int i = 0; i < GC_LEGS; i++)
            ASSERT_NEAR(leg_m[i], sqrt(d_m * d_m + z_m * z_m), 1e-12);
    }
}

/* Pure yaw psi: the top joints turn by psi in plan view, so leg i spans 40 deg + psi (odd i) or
 * 40 deg - psi (even i) between its joints, and its length is sqrt(d(psi)^2 + h^2) with d by the law
 * of cosines: no rotation matrix involved. Same 1e-12 m rounding argument. */
static void test_ik_pure_yaw_closed_form(void **state)
{
    (void)state;
    gc_hexapod h;
    const double psi_rad[] = {-0.35, -0.1, 0.05, 0.3};
    double leg_m[GC_LEGS];
    t_large_hexapod(&h);
    const double rb = T_BASE_RADIUS_M, rt = T_TOP_RADIUS_M, z_m = T_NEUTRAL_HEIGHT_M;
    for (size_t c = 0; c < sizeof psi_rad / sizeof psi_rad[0]; c++) {
        const gc_pose p = {{0, 0, 0}, {0, 0, psi_rad[c]}};
        gc_hexapod_ik(&h, &p, leg_m);
        for (int i = 0; i < GC_LEGS; i++) {
            const double span_rad = T_LEG_SPAN_DEG * T_DEG_RAD + (i % 2 ? psi_rad[c] : -psi_rad[c]);
            const double d2 = rb * rb + rt * rt - 2.0 * rb * rt * cos(span_rad);
            ASSERT_NEAR(leg_m[i], sqrt(d2 + z_m * z_m), 1e-12);
        }
    }
}

/* 3x3 product C = A B. */
static void t_mat_mul(const double A[3][3], const double B[3][3], double C[3][3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
}

/* Random rotated and displaced poses against the definition (gc_hexapod.h) computed here: R as the
 * product Rz(psi) Ry(theta) Rx(phi) of the three elementary rotations (not gc_rot321's expanded closed
 * form), leg_i = |(0, 0, -h) + pos + R t_i - b_i| from this file's own joint coordinates. Both sides
 * are ~20 roundings of ~2 m quantities: 1e-12 m leaves > 100x margin; a transposed R, a swapped angle
 * or a wrong sign moves legs by mm to cm at +-20 deg. */
static void test_ik_rotated_vs_definition(void **state)
{
    (void)state;
    gc_hexapod h;
    double base_m[GC_LEGS][3], top_m[GC_LEGS][3], leg_m[GC_LEGS];
    t_large_geometry(base_m, top_m);
    t_large_hexapod(&h);
    uint64_t seed = 0x5eedULL;
    double worst_m = 0.0, moved_m = 0.0;
    for (int c = 0; c < 200; c++) {
        gc_pose p;
        t_random_pose(&seed, &p);
        const double f = p.euler_rad[0], t = p.euler_rad[1], y = p.euler_rad[2];
        const double Rx[3][3] = {{1, 0, 0}, {0, cos(f), -sin(f)}, {0, sin(f), cos(f)}};
        const double Ry[3][3] = {{cos(t), 0, sin(t)}, {0, 1, 0}, {-sin(t), 0, cos(t)}};
        const double Rz[3][3] = {{cos(y), -sin(y), 0}, {sin(y), cos(y), 0}, {0, 0, 1}};
        double Ryx[3][3], R[3][3];
        t_mat_mul(Ry, Rx, Ryx);
        t_mat_mul(Rz, Ryx, R);
        gc_hexapod_ik(&h, &p, leg_m);
        for (int i = 0; i < GC_LEGS; i++) {
            double v[3];
            for (int k = 0; k < 3; k++)
                v[k] = (k == 2 ? -T_NEUTRAL_HEIGHT_M : 0.0) + p.pos_m[k] + R[k][0] * top_m[i][0] +
                       R[k][1] * top_m[i][1] + R[k][2] * top_m[i][2] - base_m[i][k];
            const double expect_m = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            ASSERT_NEAR(leg_m[i], expect_m, 1e-12);
            worst_m = fmax(worst_m, fabs(leg_m[i] - expect_m));
            moved_m = fmax(moved_m, fabs(expect_m - leg_m[0]));
        }
    }
    print_message("# ik vs the definition (200 rotated poses): max |error| %.3g m\n", worst_m);
    assert_true(moved_m > 0.1); /* the poses did move the legs */
}

/* --- Jacobian --- */

/* Central difference of IK in pose coordinate j with step step (m or rad). */
static void t_fd_column(const gc_hexapod *h, const gc_pose *p, int j, double step, double col[GC_LEGS])
{
    gc_pose hi = *p, lo = *p;
    double leg_hi_m[GC_LEGS], leg_lo_m[GC_LEGS];
    double *xh = (j < 3) ? &hi.pos_m[j] : &hi.euler_rad[j - 3];
    double *xl = (j < 3) ? &lo.pos_m[j] : &lo.euler_rad[j - 3];
    *xh += step;
    *xl -= step;
    gc_hexapod_ik(h, &hi, leg_hi_m);
    gc_hexapod_ik(h, &lo, leg_lo_m);
    for (int i = 0; i < GC_LEGS; i++)
        col[i] = (leg_hi_m[i] - leg_lo_m[i]) / (2.0 * step);
}

/* Max |J - central difference| over 100 random poses; fails on any entry beyond 1e-8 * (1 + |J|). */
static double t_check_jacobian(const gc_hexapod *h, uint64_t seed)
{
    double max_err = 0.0;
    for (int c = 0; c < 100; c++) {
        gc_pose p;
        double J[GC_LEGS][6], leg_m[GC_LEGS], ik_m[GC_LEGS], col[GC_LEGS];
        t_random_pose(&seed, &p);
        gc_hexapod_jacobian(h, &p, J, leg_m);
        gc_hexapod_ik(h, &p, ik_m);
        for (int i = 0; i < GC_LEGS; i++)
            assert_true(leg_m[i] == ik_m[i]); /* same formula, so bit-identical */
        for (int j = 0; j < 6; j++) {
            t_fd_column(h, &p, j, 1e-6, col);
            for (int i = 0; i < GC_LEGS; i++) {
                ASSERT_NEAR(J[i][j], col[i], 1e-8 * (1.0 + fabs(J[i][j])));
                max_err = fmax(max_err, fabs(J[i][j] - col[i]));
            }
        }
    }
    return max_err;
}

/* Step 1e-6 (m or rad). Central-difference truncation error is step^2 / 6 * |d^3 leg| ~ 1e-13
 * (third derivatives are O(1) for ~2 m legs and ~1 m lever arms); the rounding error is
 * ~ eps * leg / step = 2.2e-16 * 2.3 m / 1e-6 ~ 5e-10. Entries are O(0.1..1), so an error bound of
 * 1e-8 * (1 + |J|) is > 10x the expected error yet far below any sign or factor mistake.
 * The planar design (all t_i z = 0) never exercises the third column of dR/de; a second, non-planar
 * variant (top joints at z = -+0.08 m alternately, base joints at z = 0 / 0.1 m) covers it. */
static void test_jacobian_vs_finite_differences(void **state)
{
    (void)state;
    gc_hexapod h;
    double base_m[GC_LEGS][3], top_m[GC_LEGS][3];
    char err[256] = "";
    t_large_hexapod(&h);
    const double planar_err = t_check_jacobian(&h, 0x5EEDBEEFull);
    t_large_geometry(base_m, top_m);
    for (int i = 0; i < GC_LEGS; i++) {
        top_m[i][2] = (i % 2 == 0) ? -0.08 : 0.08;
        base_m[i][2] = (i % 2 == 0) ? 0.0 : 0.1;
    }
    assert_int_equal(gc_hexapod_init(&h, base_m, top_m, T_NEUTRAL_HEIGHT_M, err, sizeof err), 0);
    const double bent_err = t_check_jacobian(&h, 0xC0FFEEull);
    print_message("# jacobian vs central differences (100 poses each): max |error| %.3g planar, "
                  "%.3g non-planar\n",
                  planar_err, bent_err);
}

/* The leg_m output is optional. */
static void test_jacobian_null_legs(void **state)
{
    (void)state;
    gc_hexapod h;
    const gc_pose p = {{0.1, -0.05, 0.02}, {0.1, -0.2, 0.3}};
    double J1[GC_LEGS][6], J2[GC_LEGS][6], leg_m[GC_LEGS];
    t_large_hexapod(&h);
    gc_hexapod_jacobian(&h, &p, J1, NULL);
    gc_hexapod_jacobian(&h, &p, J2, leg_m);
    assert_memory_equal(J1, J2, sizeof J1);
}

/* --- forward kinematics --- */

/* 10,000 random poses from neutral, tol 1e-12 m. The neutral Jacobian's inverse has an inf-norm of a
 * few (m per m, rad per m), so a leg residual below 1e-12 m bounds the pose error to ~1e-11; 1e-9 m /
 * 1e-9 rad leaves a 100x margin. IK of the recovered pose is within tol_m by construction. */
static void test_fk_round_trip(void **state)
{
    (void)state;
    gc_hexapod h;
    uint64_t seed = 12345u;
    double max_pos_m = 0.0, max_ang_rad = 0.0, max_leg_m = 0.0;
    int max_iter_used = 0;
    t_large_hexapod(&h);
    for (int c = 0; c < 10000; c++) {
        gc_pose truth, p = {{0, 0, 0}, {0, 0, 0}};
        double leg_m[GC_LEGS], back_m[GC_LEGS];
        t_random_pose(&seed, &truth);
        gc_hexapod_ik(&h, &truth, leg_m);
        const int it = gc_hexapod_fk(&h, leg_m, &p, 50, 1e-12);
        if (it < 0)
            print_error("case %d did not converge\n", c);
        assert_true(it >= 0);
        max_iter_used = it > max_iter_used ? it : max_iter_used;
        max_pos_m = fmax(max_pos_m, t_pose_err(&p, &truth, 0));
        max_ang_rad = fmax(max_ang_rad, t_pose_err(&p, &truth, 1));
        gc_hexapod_ik(&h, &p, back_m);
        for (int i = 0; i < GC_LEGS; i++)
            max_leg_m = fmax(max_leg_m, fabs(back_m[i] - leg_m[i]));
    }
    print_message("# fk round trip (10000 poses): max pos err %.3g m, max angle err %.3g rad, "
                  "max leg err %.3g m, max iterations %d\n",
                  max_pos_m, max_ang_rad, max_leg_m, max_iter_used);
    ASSERT_NEAR(max_pos_m, 0.0, 1e-9);
    ASSERT_NEAR(max_ang_rad, 0.0, 1e-9);
    ASSERT_NEAR(max_leg_m, 0.0, 1e-9);
}

/* Motion for the warm-start test: 0.2 m at 1 Hz per axis (up to 1.26 m/s) and 15 deg at 0.5 Hz per
 * angle (up to 0.82 rad/s), each axis with its own phase. */
static void t_trajectory(double t_s, gc_pose *p)
{
    for (int k = 0; k < 3; k++) {
        p->pos_m[k] = 0.2 * sin(2.0 * T_PI * 1.0 * t_s + 0.7 * k);
        p->euler_rad[k] = 15.0 * T_DEG_RAD * sin(2.0 * T_PI * 0.5 * t_s + 1.1 * k);
    }
}

/* Started from the previous solution 2 ms earlier (<= 2.5 mm, 1.6 mrad away), Newton's quadratic
 * convergence reaches 1e-12 m in <= 3 steps (1e-3 -> ~1e-6 -> ~1e-12). */
static void test_fk_warm_start(void **state)
{
    (void)state;
    gc_hexapod h;
    const double dt_s = 0.002;
    gc_pose p;
    int max_iter_used = 0;
    double max_err = 0.0;
    t_large_hexapod(&h);
    t_trajectory(0.0, &p);
    for (int n = 1; n <= 2000; n++) {
        gc_pose truth;
        double leg_m[GC_LEGS];
        t_trajectory(n * dt_s, &truth);
        gc_hexapod_ik(&h, &truth, leg_m);
        const int it = gc_hexapod_fk(&h, leg_m, &p, 50, 1e-12);
        assert_true(it >= 0 && it <= 3);
        max_iter_used = it > max_iter_used ? it : max_iter_used;
        max_err = fmax(max_err, fmax(t_pose_err(&p, &truth, 0), t_pose_err(&p, &truth, 1)));
    }
    print_message("# fk warm start (2000 steps of 2 ms): max iterations %d, max pose err %.3g\n", max_iter_used,
                  max_err);
    ASSERT_NEAR(max_err, 0.0, 1e-9);
}

/* An exact guess needs no iteration, even with max_iter 0. */
static void test_fk_exact_guess(void **state)
{
    (void)state;
    gc_hexapod h;
    const gc_pose truth = {{0.05, 0.1, -0.1}, {0.1, 0.05, -0.2}};
    gc_pose p = truth;
    double leg_m[GC_LEGS];
    t_large_hexapod(&h);
    gc_hexapod_ik(&h, &truth, leg_m);
    assert_int_equal(gc_hexapod_fk(&h, leg_m, &p, 0, 1e-12), 0);
    assert_memory_equal(&p, &truth, sizeof p);
}

static int t_pose_is_finite(const gc_pose *p)
{
    for (int k = 0; k < 3; k++)
        if (!isfinite(p->pos_m[k]) || !isfinite(p->euler_rad[k]))
            return 0;
    return 1;
}

/* Bad legs (NaN, inf, negative, zero) or a bad guess/tolerance: -1 and the guess left untouched. */
static void test_fk_rejects_bad_input(void **state)
{
    (void)state;
    gc_hexapod h;
    const gc_pose guess = {{0.01, 0.02, 0.03}, {0.01, 0.02, 0.03}};
    const double bad_m[] = {NAN, INFINITY, -INFINITY, -2.0, 0.0};
    double leg_m[GC_LEGS];
    t_large_hexapod(&h);
    for (size_t c = 0; c < sizeof bad_m / sizeof bad_m[0]; c++) {
        gc_pose p = guess;
        gc_hexapod_ik(&h, &guess, leg_m);
        leg_m[c % GC_LEGS] = bad_m[c];
        assert_int_equal(gc_hexapod_fk(&h, leg_m, &p, 50, 1e-12), -1);
        assert_memory_equal(&p, &guess, sizeof p);
    }
    gc_hexapod_ik(&h, &guess, leg_m);
    gc_pose p = guess;
    p.euler_rad[1] = NAN;
    assert_int_equal(gc_hexapod_fk(&h, leg_m, &p, 50, 1e-12), -1);
    p = guess;
    assert_int_equal(gc_hexapod_fk(&h, leg_m, &p, 50, 0.0), -1);
    assert_int_equal(gc_hexapod_fk(&h, leg_m, &p, 50, NAN), -1);
    assert_memory_equal(&p, &guess, sizeof p);
}

/* Unreachable: the rigid platform bounds |leg_1 - leg_0| <= |b_1 - b_0| + |t_1 - t_0| < 2.91 + 1.42 m,
 * so legs alternating 1 m / 10 m have no solution. Also a reachable but distant target (all legs 10 m)
 * with only 2 iterations allowed. Both must fail with a finite last iterate. */
static void test_fk_unreachable(void **state)
{
    (void)state;
    gc_hexapod h;
    const double alt_m[GC_LEGS] = {1.0, 10.0, 1.0, 10.0, 1.0, 10.0};
    const double far_m[GC_LEGS] = {10.0, 10.0, 10.0, 10.0, 10.0, 10.0};
    t_large_hexapod(&h);
    gc_pose p = {{0, 0, 0}, {0, 0, 0}};
    assert_int_equal(gc_hexapod_fk(&h, alt_m, &p, 50, 1e-12), -1);
    assert_true(t_pose_is_finite(&p));
    gc_pose q = {{0, 0, 0}, {0, 0, 0}};
    assert_int_equal(gc_hexapod_fk(&h, far_m, &q, 2, 1e-12), -1);
    assert_true(t_pose_is_finite(&q));
}

/* --- init --- */

static void test_init_accepts_large_hexapod(void **state)
{
    (void)state;
    double base_m[GC_LEGS][3], top_m[GC_LEGS][3];
    gc_hexapod h;
    char err[256] = "";
    t_large_geometry(base_m, top_m);
    assert_int_equal(gc_hexapod_init(&h, base_m, top_m, T_NEUTRAL_HEIGHT_M, err, sizeof err), 0);
    assert_memory_equal(h.base_m, base_m, sizeof base_m);
    assert_memory_equal(h.top_m, top_m, sizeof top_m);
    assert_true(h.neutral_height_m == T_NEUTRAL_HEIGHT_M);
}

/* Expects init to fail with a message containing want (and leave *h untouched). */
static void t_expect_reject(const double base_m[GC_LEGS][3], const double top_m[GC_LEGS][3], double height_m,
                            const char *want)
{
    gc_hexapod h, before;
    char err[256] = "";
    memset(&h, 0xA5, sizeof h);
    before = h;
    assert_int_equal(gc_hexapod_init(&h, base_m, top_m, height_m, err, sizeof err), -1);
    assert_true(strlen(err) > 0);
    assert_null(strchr(err, '\n'));
    if (!strstr(err, want))
        print_error("message \"%s\" lacks \"%s\"\n", err, want);
    assert_non_null(strstr(err, want));
    assert_memory_equal(&h, &before, sizeof h);
}

static void test_init_rejects_off_centre_top(void **state)
{
    (void)state;
    double base_m[GC_LEGS][3], top_m[GC_LEGS][3];
    t_large_geometry(base_m, top_m);
    for (int i = 0; i < GC_LEGS; i++)
        top_m[i][0] += 0.01;
    t_expect_reject(base_m, top_m, T_NEUTRAL_HEIGHT_M, "centroid is at (0.01, ");
}

/* Six vertical legs (each top joint straight above its base joint): no leg resists surge, sway or
 * yaw, so the Jacobian has zero x and y columns. */
static void test_init_rejects_vertical_legs(void **state)
{
    (void)state;
    double base_m[GC_LEGS][3], top_m[GC_LEGS][3];
    t_large_geometry(base_m, top_m);
    memcpy(top_m, base_m, sizeof top_m);
    t_expect_reject(base_m, top_m, T_NEUTRAL_HEIGHT_M, "singular at the neutral pose");
}

/* All top joints at the platform origin: rotations do not change any leg (zero angle columns). */
static void test_init_rejects_coincident_top(void **state)
{
    (void)state;
    double base_m[GC_LEGS][3], top_m[GC_LEGS][3];
    t_large_geometry(base_m, top_m);
    memset(top_m, 0, sizeof top_m);
    t_expect_reject(base_m, top_m, T_NEUTRAL_HEIGHT_M, "singular at the neutral pose");
}

static void test_init_rejects_non_finite(void **state)
{
    (void)state;
    double base_m[GC_LEGS][3], top_m[GC_LEGS][3];
    t_large_geometry(base_m, top_m);
    base_m[3][1] = NAN;
    t_expect_reject(base_m, top_m, T_NEUTRAL_HEIGHT_M, "base joint 4 has a non-finite");
    t_large_geometry(base_m, top_m);
    top_m[5][2] = INFINITY;
    t_expect_reject(base_m, top_m, T_NEUTRAL_HEIGHT_M, "top joint 6 has a non-finite");
    t_large_geometry(base_m, top_m);
    t_expect_reject(base_m, top_m, NAN, "neutral_height_m");
    t_expect_reject(base_m, top_m, INFINITY, "neutral_height_m");
}

static void test_init_rejects_bad_height(void **state)
{
    (void)state;
    double base_m[GC_LEGS][3], top_m[GC_LEGS][3];
    t_large_geometry(base_m, top_m);
    t_expect_reject(base_m, top_m, 0.0, "neutral_height_m is 0 m; it must be positive");
    t_expect_reject(base_m, top_m, -1.83, "neutral_height_m is -1.83 m; it must be positive");
}

/* Base joint index 2 (joint 3) placed exactly on its top joint: a zero-length leg 3 (1-based). */
static void test_init_rejects_zero_leg(void **state)
{
    (void)state;
    double base_m[GC_LEGS][3], top_m[GC_LEGS][3];
    t_large_geometry(base_m, top_m);
    base_m[2][0] = top_m[2][0];
    base_m[2][1] = top_m[2][1];
    base_m[2][2] = -T_NEUTRAL_HEIGHT_M;
    t_expect_reject(base_m, top_m, T_NEUTRAL_HEIGHT_M, "leg 3 is 0 m long");
}

static void test_init_rejects_null(void **state)
{
    (void)state;
    double base_m[GC_LEGS][3], top_m[GC_LEGS][3];
    gc_hexapod h;
    char err[256] = "";
    t_large_geometry(base_m, top_m);
    assert_int_equal(gc_hexapod_init(NULL, base_m, top_m, 1.83, err, sizeof err), -1);
    assert_true(strlen(err) > 0);
    assert_int_equal(gc_hexapod_init(&h, NULL, top_m, 1.83, err, sizeof err), -1);
    assert_int_equal(gc_hexapod_init(&h, base_m, NULL, 1.83, err, sizeof err), -1);
    /* no message buffer: still a plain -1 */
    assert_int_equal(gc_hexapod_init(&h, base_m, top_m, -1.0, NULL, 0), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ik_neutral_closed_form),
        cmocka_unit_test(test_ik_pure_heave),
        cmocka_unit_test(test_ik_pure_yaw_closed_form),
        cmocka_unit_test(test_ik_rotated_vs_definition),
        cmocka_unit_test(test_jacobian_vs_finite_differences),
        cmocka_unit_test(test_jacobian_null_legs),
        cmocka_unit_test(test_fk_round_trip),
        cmocka_unit_test(test_fk_warm_start),
        cmocka_unit_test(test_fk_exact_guess),
        cmocka_unit_test(test_fk_rejects_bad_input),
        cmocka_unit_test(test_fk_unreachable),
        cmocka_unit_test(test_init_accepts_large_hexapod),
        cmocka_unit_test(test_init_rejects_off_centre_top),
        cmocka_unit_test(test_init_rejects_vertical_legs),
        cmocka_unit_test(test_init_rejects_coincident_top),
        cmocka_unit_test(test_init_rejects_non_finite),
        cmocka_unit_test(test_init_rejects_bad_height),
        cmocka_unit_test(test_init_rejects_zero_leg),
        cmocka_unit_test(test_init_rejects_null),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
