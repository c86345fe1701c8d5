/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_flythrough: the sign convention of the gust gradients, the box frame, Catmull-Rom interpolation
 * (exactness, continuity, periodic wrap, spectral loss) and the real-time properties of the gusts call.
 *
 * The boxes are filled with analytic fields (the von Karman generator is not needed here). Values are
 * chosen to be exact in float (dyadic rationals, small integers), so "to round-off" means double
 * round-off of the interpolation sums, bounded in each test.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "turb/gc_flythrough.h"
#include "turb/gc_patchy.h"
#include "gc_testutil.h"
#include "turb/gc_turbbox.h"

#define DEG (M_PI / 180.0)

#include "gc_alloc.h" /* the heap-call counter (gc_flythrough_gusts must allocate nothing): defines malloc() and friends */

/* ---- box helpers ---- */

static void box_make(gc_turbbox *b, int n0, int n1, int n2, double d0_m, double d1_m, double d2_m)
{
    const gc_box_dims dims = {{n0, n1, n2}, {d0_m, d1_m, d2_m}};
    char err[256];
    if (gc_turbbox_alloc(b, &dims, err, sizeof err) != 0) {
        print_error("%s\n", err);
        fail();
    }
}

static void box_set(gc_turbbox *b, int c, int i, int j, int k, double v)
{
    b->u[c][((size_t)i * (size_t)b->dims.n[1] + (size_t)j) * b->nz_pad + (size_t)k] = (float)v;
}

/* Fills component c with fn(c, i, j, k, ctx) at every grid point. */
typedef double (*field_fn)(int c, int i, int j, int k, const void *ctx);
static void box_fill(gc_turbbox *b, field_fn fn, const void *ctx)
{
    for (int c = 0; c < 3; c++)
        for (int i = 0; i < b->dims.n[0]; i++)
            for (int j = 0; j < b->dims.n[1]; j++)
                for (int k = 0; k < b->dims.n[2]; k++)
                    box_set(b, c, i, j, k, fn(c, i, j, k, ctx));
}

static double field_random(int c, int i, int j, int k, const void *ctx)
{
    (void)c;
    (void)i;
    (void)j;
    (void)k;
    return 2.0 * test_uniform((uint64_t *)ctx) - 1.0;
}

/* ---- rotation helpers written here, independently of gc_math ---- */

static void mat_mul(const double A[3][3], const double B[3][3], double C[3][3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            C[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
}

/* L_IB = Rz(psi) Ry(theta) Rx(phi), from the elementary rotations. */
static void test_L_IB(const double e[3], double L[3][3])
{
    const double cf = cos(e[0]), sf = sin(e[0]), ct = cos(e[1]), st = sin(e[1]), cp = cos(e[2]), sp = sin(e[2]);
    const double Rx[3][3] = {{1, 0, 0}, {0, cf, -sf}, {0, sf, cf}};
    const double Ry[3][3] = {{ct, 0, st}, {0, 1, 0}, {-st, 0, ct}};
    const double Rz[3][3] = {{cp, -sp, 0}, {sp, cp, 0}, {0, 0, 1}};
    double T[3][3];
    mat_mul(Ry, Rx, T);
    mat_mul(Rz, T, L);
}

/* ---- 1. sign convention on a linear shear field ----
 * 64^3 box at 1 m; with i, j, k measured from the centre (32, 32, 32):
 *   u = delta j,  v = beta i + eps k,  w = alpha j + gamma i     (m/s; box gradients in 1/s).
 * The field wraps (jumps) at the box edge, but the probes (within 6 m of the centre) and their
 * Catmull-Rom stencils (2 more points) stay within 9 points of it. Catmull-Rom reproduces linear
 * functions, so every probe value is exact but for double round-off (~1e-16 relative on values of a
 * few m/s, divided by span or tail arm of 6..8 m): the tolerance 1e-12 1/s leaves a factor ~1e3. */
static const double ALPHA = 0.0625, BETA = -0.125, GAMMA = 0.03125, DELTA = 0.25, EPS = -0.046875;

static double field_shear(int c, int i, int j, int k, const void *ctx)
{
    (void)ctx;
    const double x = i - 32, y = j - 32, z = k - 32;
    return c == 0 ? DELTA * y : (c == 1 ? BETA * x + EPS * z : ALPHA * y + GAMMA * x);
}

static void gusts_at(gc_turbbox *b, const double pos[3], const double euler[3], double g[6])
{
    gc_flythrough f;
    gc_flythrough_init(&f, b, NULL, 8.0, 6.0);
    const double origin[3] = {0, 0, 0}, north[3] = {100, 0, 0}; /* box frame = NED */
    gc_flythrough_enter(&f, origin, north);
    gc_flythrough_gusts(&f, pos, north, euler, g);
}

static void expect6(const double g[6], const double e[6], double tol, const char *what)
{
    for (int i = 0; i < 6; i++)
        if (!(fabs(g[i] - e[i]) <= tol)) {
            print_error("%s: gust[%d] = %.15g, expected %.15g\n", what, i, g[i], e[i]);
            fail();
        }
}

static void test_sign_convention_level_north(void **state)
{
    (void)state;
    gc_turbbox b;
    box_make(&b, 64, 64, 64, 1.0, 1.0, 1.0);
    box_fill(&b, field_shear, NULL);
    const double pos[3] = {32, 32, 32}, level[3] = {0, 0, 0};
    double g[6];
    gusts_at(&b, pos, level, g);
    /* body = NED = box: p_G = +dw/dy = alpha, q_G = -dw/dx = -gamma, r_G = +dv/dx = beta; no gust at
     * the centre. */
    const double e[6] = {0, 0, 0, ALPHA, -GAMMA, BETA};
    expect6(g, e, 1e-12, "level, heading north, at the centre");
    /* Off a grid point: the gradients are the same, the velocities the linear field's values. */
    const double pos2[3] = {33.3, 31.7, 32.2};
    gusts_at(&b, pos2, level, g);
    const double x = 1.3, y = -0.3, z = 0.2;
    const double e2[6] = {DELTA * y, BETA * x + EPS * z, ALPHA * y + GAMMA * x, ALPHA, -GAMMA, BETA};
    expect6(g, e2, 1e-12, "level, heading north, off the grid");
    gc_turbbox_free(&b);
}

/* Heading east (psi = 90 deg), the box frame still NED. Body x = east = y_I, body y = south = -x_I,
 * body z = down. Velocities: u_B = v_I, v_B = -u_I, w_B = w_I; derivatives d/dx_B = d/dy_I,
 * d/dy_B = -d/dx_I. So p_G = dw_B/dy_B = -dw/dx_I = -gamma, q_G = -dw_B/dx_B = -dw/dy_I = -alpha,
 * r_G = dv_B/dx_B = -du/dy_I = -delta. At (33.3, 31.7, 32.2): u_B = v_I, v_B = -u_I, w_B = w_I. */
static void test_sign_convention_heading_east(void **state)
{
    (void)state;
    gc_turbbox b;
    box_make(&b, 64, 64, 64, 1.0, 1.0, 1.0);
    box_fill(&b, field_shear, NULL);
    const double pos[3] = {33.3, 31.7, 32.2}, east[3] = {0, 0, 90 * DEG};
    double g[6];
    gusts_at(&b, pos, east, g);
    const double x = 1.3, y = -0.3, z = 0.2;
    const double uI = DELTA * y, vI = BETA * x + EPS * z, wI = ALPHA * y + GAMMA * x;
    const double e[6] = {vI, -uI, wI, -GAMMA, -ALPHA, -DELTA};
    expect6(g, e, 1e-12, "level, heading east");
    gc_turbbox_free(&b);
}

/* Bank phi = 30 deg, heading north. Body y = (0, c, s), body z = (0, -s, c) in NED (c = cos phi,
 * s = sin phi): right wing down. u_B = u_I, v_B = c v_I + s w_I, w_B = -s v_I + c w_I;
 * d/dx_B = d/dx_I, d/dy_B = c d/dy_I + s d/dz_I. Hence
 *   p_G = dw_B/dy_B = c (-s dv/dy + c dw/dy) + s (-s dv/dz + c dw/dz) = alpha c^2 - eps s^2,
 *   q_G = -dw_B/dx_B = s beta - c gamma,   r_G = dv_B/dx_B = c beta + s gamma. */
static void test_sign_convention_bank(void **state)
{
    (void)state;
    gc_turbbox b;
    box_make(&b, 64, 64, 64, 1.0, 1.0, 1.0);
    box_fill(&b, field_shear, NULL);
    const double pos[3] = {32, 32, 32}, bank[3] = {30 * DEG, 0, 0};
    const double c = cos(30 * DEG), s = sin(30 * DEG);
    double g[6];
    gusts_at(&b, pos, bank, g);
    const double e[6] = {0, 0, 0, ALPHA * c * c - EPS * s * s, s * BETA - c * GAMMA, c * BETA + s * GAMMA};
    expect6(g, e, 1e-12, "bank 30 deg, heading north");
    gc_turbbox_free(&b);
}

/* Any track and attitude: the body-axis gradient tensor is G_B = M^T G_box M with M = Rz(track)^T L_IB
 * (body to box), and p_G = G_B[2][1], q_G = -G_B[2][0], r_G = G_B[1][0]: the rigid-body
 * transformation, with L_IB built here from elementary rotations. */
static void test_sign_convention_any_attitude(void **state)
{
    (void)state;
    gc_turbbox b;
    box_make(&b, 64, 64, 64, 1.0, 1.0, 1.0);
    box_fill(&b, field_shear, NULL);
    const double Gbox[3][3] = {{0, DELTA, 0}, {BETA, 0, EPS}, {GAMMA, ALPHA, 0}};
    uint64_t rng = 42;
    for (int trial = 0; trial < 50; trial++) {
        const double track = (2.0 * test_uniform(&rng) - 1.0) * M_PI;
        const double e[3] = {(2 * test_uniform(&rng) - 1) * 60 * DEG, (2 * test_uniform(&rng) - 1) * 60 * DEG,
                             (2 * test_uniform(&rng) - 1) * M_PI};
        const double entry[3] = {1000 * test_uniform(&rng), -500 * test_uniform(&rng), -3000.0};
        const double vel[3] = {200 * cos(track), 200 * sin(track), 3.0};
        const double xb[3] = {32 + 2 * test_uniform(&rng) - 1, 32 + 2 * test_uniform(&rng) - 1,
                              32 + 2 * test_uniform(&rng) - 1};
        const double pos[3] = {entry[0] + cos(track) * xb[0] - sin(track) * xb[1],
                               entry[1] + sin(track) * xb[0] + cos(track) * xb[1], entry[2] + xb[2]};
        double L[3][3], M[3][3], GM[3][3], GB[3][3];
        test_L_IB(e, L);
        const double RzT[3][3] = {{cos(track), sin(track), 0}, {-sin(track), cos(track), 0}, {0, 0, 1}};
        mat_mul(RzT, L, M);
        mat_mul(Gbox, M, GM);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                GB[i][j] = M[0][i] * GM[0][j] + M[1][i] * GM[1][j] + M[2][i] * GM[2][j];
        double ubox[3];
        for (int i = 0; i < 3; i++) /* the linear field at the c.g. */
            ubox[i] = Gbox[i][0] * (xb[0] - 32) + Gbox[i][1] * (xb[1] - 32) + Gbox[i][2] * (xb[2] - 32);
        double expect[6];
        for (int i = 0; i < 3; i++)
            expect[i] = M[0][i] * ubox[0] + M[1][i] * ubox[1] + M[2][i] * ubox[2];
        expect[3] = GB[2][1];
        expect[4] = -GB[2][0];
        expect[5] = GB[1][0];
        gc_flythrough f;
        gc_flythrough_init(&f, &b, NULL, 8.0, 6.0);
        gc_flythrough_enter(&f, entry, vel);
        double g[6];
        gc_flythrough_gusts(&f, pos, vel, e, g);
        /* positions of ~3000 m lose ~5e-13 m to round-off; over 6 m that is 1e-13 1/s */
        expect6(g, expect, 1e-11, "random track and attitude");
    }
    gc_turbbox_free(&b);
}

/* ---- 2. interpolation ---- */

/* Polynomials of degree <= 2 in each index (s_i = x_i/d_i - n_i/2), exact in float: Catmull-Rom is a
 * tensor product of 1-D interpolants that reproduce quadratics, so it reproduces them. */
static double quad_u(double s0, double s1, double s2)
{
    return s0 * s0 - 3 * s0 * s1 + 2 * s2 * s2 + s0 * s1 * s2 - 4 * s1 + 7;
}
static double quad_v(double s0, double s1, double s2)
{
    return 0.5 * s1 * s1 * s2 - s0 * s2 * s2 + s2;
}
static double quad_w(double s0, double s1, double s2)
{
    return s0 * s0 * s1 * s1 * s2 * s2 / 64.0 - s0;
}

static double field_quad(int c, int i, int j, int k, const void *ctx)
{
    const int *n = ctx;
    const double s0 = i - n[0] / 2, s1 = j - n[1] / 2, s2 = k - n[2] / 2;
    return c == 0 ? quad_u(s0, s1, s2) : (c == 1 ? quad_v(s0, s1, s2) : quad_w(s0, s1, s2));
}

static double field_cubic(int c, int i, int j, int k, const void *ctx)
{
    (void)c;
    (void)j;
    (void)k;
    const int *n = ctx;
    const double s0 = i - n[0] / 2;
    return s0 * s0 * s0 / 8.0;
}

static void test_interp_exact_for_quadratics(void **state)
{
    (void)state;
    const int n[3] = {32, 24, 16};
    const double d[3] = {2.0, 1.5, 0.5};
    gc_turbbox b;
    box_make(&b, n[0], n[1], n[2], d[0], d[1], d[2]);
    box_fill(&b, field_quad, n);
    uint64_t rng = 7;
    double worst = 0.0;
    for (int trial = 0; trial < 2000; trial++) {
        double s[3], x[3], u[3];
        for (int a = 0; a < 3; a++) { /* keep the stencil off the wrap: s in [-n/2 + 2, n/2 - 3) */
            s[a] = -n[a] / 2 + 2 + (n[a] - 5) * test_uniform(&rng);
            x[a] = (s[a] + n[a] / 2) * d[a];
        }
        gc_flythrough_sample_box(&b, x, u);
        const double e[3] = {quad_u(s[0], s[1], s[2]), quad_v(s[0], s[1], s[2]), quad_w(s[0], s[1], s[2])};
        for (int c = 0; c < 3; c++)
            worst = fmax(worst, fabs(u[c] - e[c]));
    }
    /* |values| <= 1.1e4; 64 terms with weights summing (in magnitude) to < 2.2, each rounded at
     * 1.1e-16: ~2e-10 absolute. */
    print_message("quadratics: worst interpolation error %.2e (values up to 1.1e4)\n", worst);
    assert_true(worst < 1e-8);
    /* ... and the test can fail: a cubic is not reproduced. */
    box_fill(&b, field_cubic, n);
    double worst3 = 0.0;
    for (int trial = 0; trial < 200; trial++) {
        const double s0 = -n[0] / 2 + 2 + (n[0] - 5) * test_uniform(&rng);
        const double x[3] = {(s0 + n[0] / 2) * d[0], 3.3, 1.1};
        double u[3];
        gc_flythrough_sample_box(&b, x, u);
        worst3 = fmax(worst3, fabs(u[0] - s0 * s0 * s0 / 8.0));
    }
    print_message("cubic s^3/8: worst error %.3f (not exact, as expected)\n", worst3);
    assert_true(worst3 > 1e-3);
    gc_turbbox_free(&b);
}

static double sample_c(const gc_turbbox *b, const double x[3], int c)
{
    double u[3];
    gc_flythrough_sample_box(b, x, u);
    return u[c];
}

/* Value, one-sided first and second derivatives of component c along axis a at x, from the side
 * sgn = -1 (left) or +1 (right). First derivative: second-order one-sided difference with h1 = 1e-4 d
 * (truncation (h1^2/3) |f'''| ~ 1e-8 d^2 * 12/d^3, round-off 1e-16/h1: both below 1e-7 here). Second
 * derivative: first-order difference with h2 = 1e-3 d (error h2 |f'''| ~ 1e-2/d^2; the jumps it has to
 * show are O(1/d^2) in a random field). */
static void one_sided(const gc_turbbox *b, const double x[3], int a, int c, int sgn, double *d1, double *d2)
{
    const double h1 = 1e-4 * b->dims.d_m[a] * sgn, h2 = 1e-3 * b->dims.d_m[a] * sgn;
    double xa[3] = {x[0], x[1], x[2]}, xb[3] = {x[0], x[1], x[2]};
    const double f0 = sample_c(b, x, c);
    xa[a] = x[a] + h1;
    xb[a] = x[a] + 2 * h1;
    *d1 = (-3 * f0 + 4 * sample_c(b, xa, c) - sample_c(b, xb, c)) / (2 * h1);
    xa[a] = x[a] + h2;
    xb[a] = x[a] + 2 * h2;
    *d2 = (f0 - 2 * sample_c(b, xa, c) + sample_c(b, xb, c)) / (h2 * h2);
}

static void test_interp_continuity(void **state)
{
    (void)state;
    gc_turbbox b;
    box_make(&b, 16, 16, 16, 5.0, 4.0, 3.0);
    uint64_t rng = 99;
    box_fill(&b, field_random, &rng);
    double worst_c0 = 0.0, worst_c1 = 0.0, max_c2_jump = 0.0, worst_node = 0.0;
    for (int a = 0; a < 3; a++)
        for (int node = 0; node <= 16; node++) { /* node 16 = node 0 through the wrap */
            double x[3];
            for (int q = 0; q < 3; q++)
                x[q] = 16 * b.dims.d_m[q] * test_uniform(&rng);
            x[a] = node * b.dims.d_m[a];
            for (int c = 0; c < 3; c++) {
                /* C0: the limits from both sides at h0 = 1e-9 d differ by ~2 h0 |f'| ~ 1e-9 */
                double xl[3] = {x[0], x[1], x[2]}, xr[3] = {x[0], x[1], x[2]};
                xl[a] -= 1e-9 * b.dims.d_m[a];
                xr[a] += 1e-9 * b.dims.d_m[a];
                worst_c0 = fmax(worst_c0, fabs(sample_c(&b, xl, c) - sample_c(&b, xr, c)));
                double d1l, d2l, d1r, d2r;
                one_sided(&b, x, a, c, -1, &d1l, &d2l);
                one_sided(&b, x, a, c, +1, &d1r, &d2r);
                worst_c1 = fmax(worst_c1, fabs(d1l - d1r));
                max_c2_jump = fmax(max_c2_jump, fabs(d2l - d2r));
            }
        }
    /* Interpolating: at a grid point the value is the stored one. */
    for (int t = 0; t < 100; t++) {
        const int i = (int)(16 * test_uniform(&rng)), j = (int)(16 * test_uniform(&rng)),
                  k = (int)(16 * test_uniform(&rng));
        const double x[3] = {i * 5.0, j * 4.0, k * 3.0};
        for (int c = 0; c < 3; c++)
            worst_node = fmax(worst_node, fabs(sample_c(&b, x, c) - gc_turbbox_at(&b, c, i, j, k)));
    }
    print_message("continuity at grid planes: value jump %.1e, slope jump %.1e 1/s, curvature jump up to "
                  "%.3f 1/(m s) (C1, not C2); node error %.1e\n",
                  worst_c0, worst_c1, max_c2_jump, worst_node);
    assert_true(worst_c0 < 1e-7);
    assert_true(worst_c1 < 1e-6);
    assert_true(max_c2_jump > 1e-3); /* the one-sided differences do see the cell boundaries */
    assert_true(worst_node < 1e-12);
    gc_turbbox_free(&b);
}

/* Keys' cubic convolution kernel with a = -1/2 (Catmull-Rom), as a function of distance in cells. */
static double keys_kernel(double s)
{
    s = fabs(s);
    if (s <= 1.0)
        return 1.5 * s * s * s - 2.5 * s * s + 1.0;
    if (s < 2.0)
        return -0.5 * s * s * s + 2.5 * s * s - 4.0 * s + 2.0;
    return 0.0;
}

/* Independent reference: sum over the 4^3 neighbours with explicitly wrapped indices. */
static double reference_interp(const gc_turbbox *b, int c, const double x[3])
{
    double s[3];
    long i0[3];
    for (int a = 0; a < 3; a++) {
        s[a] = x[a] / b->dims.d_m[a];
        i0[a] = (long)floor(s[a]);
    }
    double sum = 0.0;
    for (long i = i0[0] - 1; i <= i0[0] + 2; i++)
        for (long j = i0[1] - 1; j <= i0[1] + 2; j++)
            for (long k = i0[2] - 1; k <= i0[2] + 2; k++)
                sum += keys_kernel(s[0] - i) * keys_kernel(s[1] - j) * keys_kernel(s[2] - k) *
                       gc_turbbox_at(b, c, i, j, k);
    return sum;
}

static void test_interp_periodic_wrap(void **state)
{
    (void)state;
    gc_turbbox b;
    box_make(&b, 8, 6, 4, 5.0, 4.0, 3.0); /* 4 points: the smallest axis a box may have */
    uint64_t rng = 5;
    box_fill(&b, field_random, &rng);
    const double len[3] = {40.0, 24.0, 12.0};
    double worst_ref = 0.0, worst_shift = 0.0;
    for (int t = 0; t < 3000; t++) {
        double x[3];
        for (int a = 0; a < 3; a++) /* anywhere in [-2, 3) periods, edges included */
            x[a] = len[a] * (5.0 * test_uniform(&rng) - 2.0);
        if (t % 3 == 0) /* and often within a cell of the upper edge */
            for (int a = 0; a < 3; a++)
                x[a] = len[a] - b.dims.d_m[a] * test_uniform(&rng);
        double u[3];
        gc_flythrough_sample_box(&b, x, u);
        for (int c = 0; c < 3; c++)
            worst_ref = fmax(worst_ref, fabs(u[c] - reference_interp(&b, c, x)));
        for (int a = 0; a < 3; a++)
            for (int m = -3; m <= 3; m += 2) {
                double xs[3] = {x[0], x[1], x[2]}, us[3];
                xs[a] += m * len[a];
                gc_flythrough_sample_box(&b, xs, us);
                for (int c = 0; c < 3; c++)
                    worst_shift = fmax(worst_shift, fabs(us[c] - u[c]));
            }
    }
    /* Round-off: x up to 5 periods (200 m) gives the cell offset to ~1e-14, slopes are O(1) per cell. */
    print_message("periodic wrap: vs wrapped-index reference %.1e, shifted by whole periods %.1e\n", worst_ref,
                  worst_shift);
    assert_true(worst_ref < 1e-12);
    assert_true(worst_shift < 1e-12);
    gc_turbbox_free(&b);
}

/* ---- 3. spectral loss of the interpolation ----
 * For f = exp(i k x) on the grid, the interpolant at x = (i + t) d is exp(i k x) H(t) with
 *   H(t) = sum_{j=-1..2} w_j(t) exp(i k d (j - t)).
 * With u = cos(k x) and v = sin(k x) in the box, u_int + i v_int = exp(i k x) H(t), so
 * u_int^2 + v_int^2 = |H(t)|^2 sample by sample: the phase-averaged power transfer is the mean of
 * |H(t)|^2 over the offsets visited, which for a long flight at an incommensurate step is
 * P(k d) = integral_0^1 |H(t)|^2 dt. (A single cos at the Nyquist frequency is phase-locked to the grid
 * and gives 2 integral A(t)^2 dt with A = H e^{i pi t}, twice the phase average: the u-only column.) */
static double power_transfer(double kd)
{
    const int n = 4000; /* midpoint rule on a smooth integrand: error ~1e-8 */
    double sum = 0.0;
    for (int m = 0; m < n; m++) {
        const double t = (m + 0.5) / n;
        double re = 0.0, im = 0.0;
        for (int j = -1; j <= 2; j++) {
            const double w = keys_kernel(t - j);
            re += w * cos(kd * (j - t));
            im += w * sin(kd * (j - t));
        }
        sum += re * re + im * im;
    }
    return sum / n;
}

static void test_interp_spectral_loss(void **state)
{
    (void)state;
    const int n0 = 1024;
    const double d = 5.0, len = n0 * d;
    const double v_mps = 400 * 0.514444, dt_s = 1.0 / 500;             /* 400 kt at 500 Hz: 0.4116 m steps */
    const int modes[] = {8, 24, 41, 81, 163, 244, 326, 407, 463, 512}; /* k = 2 pi m / 5120 m */
    const int n_modes = (int)(sizeof modes / sizeof modes[0]);
    gc_turbbox b;
    box_make(&b, n0, 4, 4, d, d, d);
    print_message("Catmull-Rom power transfer, 5 m grid, 400 kt at 500 Hz (0.41 m steps), 3 box lengths:\n");
    print_message("  k rad/m   k d     analytic  measured  (cos only)\n");
    double p_at_01 = 0.0, prev = 2.0;
    for (int q = 0; q < n_modes; q++) {
        const double k = 2 * M_PI * modes[q] / len;
        for (int i = 0; i < n0; i++)
            for (int j = 0; j < 4; j++)
                for (int kk = 0; kk < 4; kk++) {
                    box_set(&b, 0, i, j, kk, cos(k * i * d));
                    box_set(&b, 1, i, j, kk, sin(k * i * d));
                    box_set(&b, 2, i, j, kk, 0.0);
                }
        gc_flythrough f;
        gc_flythrough_init(&f, &b, NULL, 0.0, 0.0);
        const double pos0[3] = {0, 0, 0}, vel[3] = {v_mps, 0, 0}, e[3] = {0, 0, 0};
        gc_flythrough_enter(&f, pos0, vel);
        const long steps = lround(3 * len / (v_mps * dt_s));
        double sum_uv = 0.0, sum_u = 0.0;
        for (long s = 0; s < steps; s++) {
            const double pos[3] = {v_mps * dt_s * s, 0, 0};
            double g[6];
            gc_flythrough_gusts(&f, pos, vel, e, g);
            sum_uv += g[0] * g[0] + g[1] * g[1];
            sum_u += g[0] * g[0];
        }
        const double meas = sum_uv / steps, meas_u = sum_u / steps / 0.5, an = power_transfer(k * d);
        print_message("  %7.4f  %6.4f   %.5f   %.5f   (%.5f)\n", k, k * d, an, meas, meas_u);
        /* 37,000 samples over ~3,000 cells at a step of 0.0823 cells: the visited offsets are uniform to
         * ~1e-4, and |H|^2 varies by < 1 over a cell, so measured and analytic agree to ~1e-4 (measured
         * <= 1e-5): 5e-4, not the 2e-3 this once allowed, 20x what the argument predicts. */
        assert_true(fabs(meas - an) < 5e-4);
        assert_true(meas < prev + 1e-6); /* monotone loss with k */
        prev = meas;
        if (modes[q] == 81)
            p_at_01 = meas;
    }
    /* Closed form at the Nyquist frequency: integral of (w_0 + w_2 - w_-1 - w_1)^2 = 17/35. */
    assert_true(fabs(power_transfer(M_PI) - 17.0 / 35.0) < 1e-6);
    assert_true(1.0 - p_at_01 < 0.01); /* loss below 1 % at 0.1 rad/m (k d = 0.5) */
    gc_turbbox_free(&b);
}

/* ---- 4. the box frame ---- */

static double field_along_x(int c, int i, int j, int k, const void *ctx)
{
    (void)j;
    (void)k;
    (void)ctx;
    const double ph = 2 * M_PI * i / 64.0;
    return c == 0 ? cos(ph) : (c == 1 ? 0.5 * sin(ph) : 0.25 * cos(2 * ph));
}

static void test_entry_frame_track_east(void **state)
{
    (void)state;
    gc_turbbox b;
    box_make(&b, 64, 8, 8, 5.0, 5.0, 5.0); /* 320 m along x */
    box_fill(&b, field_along_x, NULL);
    gc_flythrough f;
    gc_flythrough_init(&f, &b, NULL, 30.0, 20.0);
    const double entry[3] = {100.0, -50.0, -1000.0}, vel[3] = {0.0, 200.0, 0.0}; /* flying east */
    double g[6];
    const double e_east[3] = {0, 0, 90 * DEG}, e_north[3] = {0, 0, 0};
    gc_flythrough_gusts(&f, entry, vel, e_east, g); /* the first call enters */
    assert_int_equal(f.entered, 1);
    assert_true(fabs(f.entry_track_rad - M_PI / 2) < 1e-15);
    assert_true(f.entry_pos_I_m[0] == 100.0 && f.entry_pos_I_m[1] == -50.0 && f.entry_pos_I_m[2] == -1000.0);
    double worst = 0.0, worst_side = 0.0, worst_yaw = 0.0;
    for (int step = 0; step <= 1600; step++) {
        const double s = 0.4 * step; /* two box lengths along the track (east) */
        const double pos[3] = {entry[0], entry[1] + s, entry[2]};
        gc_flythrough_gusts(&f, pos, vel, e_east, g);
        const double ph = 2 * M_PI * s / 320.0;
        const double e[3] = {cos(ph), 0.5 * sin(ph), 0.25 * cos(2 * ph)};
        for (int c = 0; c < 3; c++)
            worst = fmax(worst, fabs(g[c] - e[c]));
        /* Sideways (37 m north = box -y) and down (12 m): the field does not vary across the track. */
        const double pos_side[3] = {pos[0] + 37.0, pos[1], pos[2] + 12.0};
        double gs[6];
        gc_flythrough_gusts(&f, pos_side, vel, e_east, gs);
        for (int c = 0; c < 6; c++)
            worst_side = fmax(worst_side, fabs(gs[c] - g[c]));
        /* Yawed to north at the same point: body x = north = box -y, body y = east = box x. */
        gc_flythrough_gusts(&f, pos, vel, e_north, gs);
        const double ey[3] = {-g[1], g[0], g[2]};
        for (int c = 0; c < 3; c++)
            worst_yaw = fmax(worst_yaw, fabs(gs[c] - ey[c]));
    }
    /* k d = 0.098 (and 0.196 for w): Catmull-Rom's pointwise error there is below 1e-3 of the
     * amplitude; a wrong frame would give errors of order 1. */
    print_message("entry on track 090: worst error along the path %.1e (interpolation), across %.1e, "
                  "yawed %.1e\n",
                  worst, worst_side, worst_yaw);
    assert_true(worst < 1e-3);
    assert_true(worst_side < 1e-12);
    assert_true(worst_yaw < 1e-12);
    /* Gradients along the path: the tail probe lags by 20 m, so q_G = -(w_cg - w_tail)/20 m != 0. */
    const double pos[3] = {entry[0], entry[1] + 40.0, entry[2]};
    gc_flythrough_gusts(&f, pos, vel, e_east, g);
    assert_true(fabs(g[4]) > 1e-3 && fabs(g[3]) < 1e-12);
    gc_turbbox_free(&b);
}

static void test_entry_slow_and_reset(void **state)
{
    (void)state;
    gc_turbbox b;
    box_make(&b, 64, 8, 8, 5.0, 5.0, 5.0);
    box_fill(&b, field_along_x, NULL);
    gc_flythrough f;
    gc_flythrough_init(&f, &b, NULL, 30.0, 20.0);
    assert_int_equal(f.entered, 0);
    const double p0[3] = {0, 0, 0}, slow[3] = {0.5, -0.6, -20.0}; /* 0.78 m/s horizontally: north */
    gc_flythrough_enter(&f, p0, slow);
    assert_true(f.entry_track_rad == 0.0);
    const double nan_vel[3] = {NAN, 1.0, 0.0};
    gc_flythrough_enter(&f, p0, nan_vel);
    assert_true(f.entry_track_rad == 0.0);
    /* A RESET: entering again moves the origin and turns the frame (here to track 180). */
    const double p1[3] = {500, 200, -100}, south[3] = {-150, 0, 0};
    gc_flythrough_enter(&f, p1, south);
    assert_true(fabs(f.entry_track_rad - M_PI) < 1e-15);
    const double pos[3] = {500 - 80.0, 200, -100}, e[3] = {0, 0, M_PI}; /* 80 m along the new track */
    double g[6];
    gc_flythrough_gusts(&f, pos, south, e, g);
    const double ph = 2 * M_PI * 80.0 / 320.0;
    assert_true(fabs(g[0] - cos(ph)) < 1e-3 && fabs(g[1] - 0.5 * sin(ph)) < 1e-3);
    /* A non-finite entry position is not taken: the next finite call enters there. */
    gc_flythrough_enter(&f, (const double[3]){NAN, 0, 0}, south);
    assert_int_equal(f.entered, 0);
    gc_flythrough_gusts(&f, p1, south, e, g);
    assert_int_equal(f.entered, 1);
    assert_true(f.entry_pos_I_m[0] == 500.0 && fabs(f.entry_track_rad - M_PI) < 1e-15);
    /* Absurdly far away: some value of the field, with defined indices. */
    const double far[3] = {1e300, -1e300, 1e200};
    double uf[3];
    gc_flythrough_sample_box(&b, far, uf);
    assert_true(isfinite(uf[0]) && isfinite(uf[1]) && isfinite(uf[2]));
    /* Non-finite inputs give calm air, not NaN. */
    const double bad[3] = {NAN, 0, 0};
    gc_flythrough_gusts(&f, bad, south, e, g);
    for (int c = 0; c < 6; c++)
        assert_true(g[c] == 0.0);
    gc_flythrough_gusts(&f, pos, south, bad, g);
    for (int c = 0; c < 6; c++)
        assert_true(g[c] == 0.0);
    gc_turbbox_free(&b);
}

/* Patchy modulation: sigma(x_box) multiplies all components at each probe. */
static void test_patchy_scales_gusts(void **state)
{
    (void)state;
    gc_turbbox b;
    box_make(&b, 64, 8, 8, 5.0, 5.0, 5.0);
    box_fill(&b, field_along_x, NULL);
    gc_patchy p;
    char err[256];
    assert_int_equal(gc_patchy_init(&p, 64, 5.0, 6.0, 40.0, 3, err, sizeof err), 0);
    gc_flythrough plain, patchy;
    gc_flythrough_init(&plain, &b, NULL, 0.0, 0.0);
    gc_flythrough_init(&patchy, &b, &p, 0.0, 0.0);
    const double p0[3] = {0, 0, 0}, vel[3] = {200, 0, 0}, e[3] = {0.1, -0.05, 0.2};
    gc_flythrough_enter(&plain, p0, vel);
    gc_flythrough_enter(&patchy, p0, vel);
    for (int t = 0; t < 100; t++) {
        const double pos[3] = {3.7 * t, 1.0, -2.0};
        double g0[6], g1[6];
        gc_flythrough_gusts(&plain, pos, vel, e, g0);
        gc_flythrough_gusts(&patchy, pos, vel, e, g1);
        const double s = gc_patchy_at(&p, pos[0]);
        for (int c = 0; c < 3; c++)
            assert_true(fabs(g1[c] - s * g0[c]) < 1e-12);
    }
    gc_patchy_free(&p);
    gc_turbbox_free(&b);
}

/* ---- 5. real time: no allocation, time per call ---- */

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return 1e9 * (double)ts.tv_sec + (double)ts.tv_nsec;
}

static void test_gusts_no_alloc_and_timing(void **state)
{
    (void)state;
    gc_turbbox b;
    box_make(&b, 1024, 32, 32, 5.0, 5.0, 5.0); /* 13 MiB: larger than the caches */
    uint64_t rng = 11;
    box_fill(&b, field_random, &rng);
    gc_patchy p;
    char err[256];
    assert_int_equal(gc_patchy_init(&p, 1024, 5.0, 6.0, 762.0, 3, err, sizeof err), 0);
    gc_flythrough f;
    gc_flythrough_init(&f, &b, &p, 59.6, 31.0); /* B747-like span and tail arm: 4 probes */
    enum { BATCHES = 201, PER_BATCH = 500 };
    double batch_ns[BATCHES];
    volatile double sink = 0.0; /* keeps the calls from being optimised away */
    double pos[3] = {0, 0, -6400}, vel[3] = {200, 30, 0}, e[3] = {0.05, 0.03, 0.15};
    const heap_calls control = counting_control(); /* positive control: the counter does count */
    assert_int_equal(control.allocs, COUNTING_CONTROL_ALLOCS);
    assert_int_equal(control.frees, COUNTING_CONTROL_FREES);
    counting_start();
    for (int bt = 0; bt < BATCHES; bt++) {
        const double t0 = now_ns();
        for (int c = 0; c < PER_BATCH; c++) { /* 500 Hz along a gentle turn */
            e[2] += 1e-4;
            e[0] = 0.3 * sin(1e-3 * (bt * PER_BATCH + c));
            vel[0] = 202 * cos(e[2]);
            vel[1] = 202 * sin(e[2]);
            pos[0] += vel[0] / 500;
            pos[1] += vel[1] / 500;
            double g[6];
            gc_flythrough_gusts(&f, pos, vel, e, g);
            sink += g[0] + g[3] + g[4] + g[5];
        }
        batch_ns[bt] = (now_ns() - t0) / PER_BATCH;
    }
    const long allocs = (long)counting_stop().allocs;
    qsort(batch_ns, BATCHES, sizeof batch_ns[0], cmp_double);
    print_message("gc_flythrough_gusts: %ld allocations in %d calls; %.0f ns per call (median of %d batches of "
                  "%d; 4 probes, patchy on; min %.0f, max %.0f)\n",
                  allocs, BATCHES * PER_BATCH, batch_ns[BATCHES / 2], BATCHES, PER_BATCH, batch_ns[0],
                  batch_ns[BATCHES - 1]);
    assert_int_equal(allocs, 0);
#if defined(__OPTIMIZE__) && !defined(__SANITIZE_ADDRESS__)
    assert_true(batch_ns[BATCHES / 2] < 5000.0); /* target < 1 us; 5x margin for a loaded machine */
#endif
    gc_patchy_free(&p);
    gc_turbbox_free(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sign_convention_level_north), cmocka_unit_test(test_sign_convention_heading_east),
        cmocka_unit_test(test_sign_convention_bank),        cmocka_unit_test(test_sign_convention_any_attitude),
        cmocka_unit_test(test_interp_exact_for_quadratics), cmocka_unit_test(test_interp_continuity),
        cmocka_unit_test(test_interp_periodic_wrap),        cmocka_unit_test(test_interp_spectral_loss),
        cmocka_unit_test(test_entry_frame_track_east),      cmocka_unit_test(test_entry_slow_and_reset),
        cmocka_unit_test(test_patchy_scales_gusts),         cmocka_unit_test(test_gusts_no_alloc_and_timing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
