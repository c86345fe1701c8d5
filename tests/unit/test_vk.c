/* SPDX-License-Identifier: GPL-2.0-or-later */
/* Tests of gc_vk (the von Karman model) and gc_turbspec (the box coefficients, Mann's FFT method).
 * Deterministic: random inputs come from splitmix64 (test_uniform); no noise fields are drawn, the
 * statistics are checked on the coefficients themselves (expected variances and spectra). */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "gc_testutil.h"
#include "turb/gc_turbspec.h"
#include "turb/gc_vk.h"

#define L_M       762.0 /* integral scale at 21,000 ft, m */
#define SIGMA_MPS 1.0   /* intensity, m/s */

static const gc_box_dims AIRCRAFT_BOX = {{8192, 32, 32}, {5.0, 5.0, 5.0}};   /* 40960 x 160 x 160 m */
static const gc_box_dims LARGE_BOX = {{1024, 256, 256}, {20.0, 20.0, 20.0}}; /* 20480 x 5120 x 5120 m */
static const gc_box_dims ANISO_BOX = {{4096, 64, 16}, {5.0, 2.5, 5.0}};      /* 20480 x 160 x 80 m */

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double dk_radpm(const gc_box_dims *b, int axis)
{
    return 2.0 * M_PI / (b->n[axis] * b->d_m[axis]);
}

static void mat_mul(const double A[3][3], const double B[3][3], double P[3][3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            P[i][j] = A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j];
}

static void mat_mul_t(const double A[3][3], const double B[3][3], double P[3][3]) /* A B^T */
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            P[i][j] = A[i][0] * B[j][0] + A[i][1] * B[j][1] + A[i][2] * B[j][2];
}

static double mat_maxabs(const double A[3][3])
{
    double m = 0.0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            m = fmax(m, fabs(A[i][j]));
    return m;
}

/* Gauss-Legendre nodes and weights on [-1, 1] of any order n <= 64 (Newton on the recurrence). */
static void gauss_legendre(int n, double *x, double *w)
{
    for (int i = 0; i < n; i++) {
        double z = cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 1.0;
        for (int it = 0; it < 100; it++) {
            double p0 = 1.0, p1 = z;
            for (int k = 2; k <= n; k++) {
                const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = n * (z * p1 - p0) / (z * z - 1.0);
            const double dz = p1 / dp;
            z -= dz;
            if (fabs(dz) < 1e-16)
                break;
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
}

/* ---------------------------------------------------------------- 1. energy spectrum */

static void test_energy_integral(void **state)
{
    (void)state;
    const double ce = (55.0 / 9.0) * tgamma(5.0 / 6.0) / (sqrt(M_PI) * tgamma(1.0 / 3.0));
    /* The REFERENCE prints 6 figures: 1.45276 is ce rounded (|diff| < 5e-6). */
    assert_true(fabs(ce - 1.45276) < 5e-6);
    gc_vk vk;
    gc_vk_init(&vk, 2.0, L_M);
    /* a/L = Gamma(1/3) / (sqrt(pi) Gamma(5/6)); the REFERENCE's 1.33898 is it truncated (< 1e-5). */
    const double aL = tgamma(1.0 / 3.0) / (sqrt(M_PI) * tgamma(5.0 / 6.0));
    assert_true(fabs(vk.a_m / L_M - aL) < 1e-14);
    assert_true(fabs(vk.a_m / L_M - 1.33898) < 1e-5);
    /* The constant in E: at a k = 1, E = ce sigma^2 a 2^(-17/6) exactly. */
    const double e1 = gc_vk_energy(&vk, 1.0 / vk.a_m);
    assert_true(fabs(e1 / (ce * 4.0 * vk.a_m * pow(2.0, -17.0 / 6.0)) - 1.0) < 1e-13);
    /* integral of E dk on a log grid (trapezoid in t = ln k: exponentially convergent because the
     * integrand decays like e^{5t} and e^{-5t/3} and is analytic in a strip |Im t| < pi/2). */
    double sum = 0.0;
    const double dt = 0.02;
    for (double t = log(1.0 / vk.a_m) - 40.0; t < log(1.0 / vk.a_m) + 60.0; t += dt) {
        const double k = exp(t);
        sum += gc_vk_energy(&vk, k) * k * dt;
    }
    const double ratio = sum / (1.5 * vk.sigma_mps * vk.sigma_mps);
    print_message("integral of E dk / (1.5 sigma^2) - 1 = %.3e\n", ratio - 1.0);
    assert_true(fabs(ratio - 1.0) < 1e-10); /* quadrature error ~1e-15; the constant is exact */
}

/* ---------------------------------------------------------------- 2. factor and tensor */

static double rand_signed_log(uint64_t *s, double lo, double hi)
{
    const double mag = exp(log(lo) + (log(hi) - log(lo)) * test_uniform(s));
    return test_uniform(s) < 0.5 ? -mag : mag;
}

/* Checks G G^T = Phi, k^T G = 0, G lower triangular and G(-k) = G(k) at k; returns the worst
 * relative errors (reconstruction relative to max |Phi|, divergence relative to |k| max |G|). */
static void check_factor(const gc_vk *vk, const double k[3], double *err_rec, double *err_div)
{
    double G[3][3], Gm[3][3], P[3][3], Phi[3][3];
    const double km[3] = {-k[0], -k[1], -k[2]};
    gc_vk_factor(vk, k, G);
    gc_vk_factor(vk, km, Gm);
    gc_vk_tensor(vk, k, Phi);
    mat_mul_t(G, G, P);
    const double pmax = mat_maxabs(Phi), gmax = mat_maxabs(G);
    const double kn = sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
    double er = 0.0, ed = 0.0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            const double d = fabs(P[i][j] - Phi[i][j]);
            er = fmax(er, pmax > 0.0 ? d / pmax : d);
            assert_true(G[i][j] == Gm[i][j]); /* even in k, exactly (same arithmetic) */
            if (j > i)
                assert_true(G[i][j] == 0.0); /* lower triangular */
        }
    for (int j = 0; j < 3; j++) {
        const double div = k[0] * G[0][j] + k[1] * G[1][j] + k[2] * G[2][j];
        ed = fmax(ed, kn * gmax > 0.0 ? fabs(div) / (kn * gmax) : fabs(div));
    }
    *err_rec = fmax(*err_rec, er);
    *err_div = fmax(*err_div, ed);
}

static void test_factor(void **state)
{
    (void)state;
    gc_vk vk;
    gc_vk_init(&vk, SIGMA_MPS, L_M);
    uint64_t s = 12345;
    double er = 0.0, ed = 0.0;
    for (int n = 0; n < 1000; n++) {
        const double k[3] = {rand_signed_log(&s, 1e-7, 10.0), rand_signed_log(&s, 1e-7, 10.0),
                             rand_signed_log(&s, 1e-7, 10.0)};
        check_factor(&vk, k, &er, &ed);
    }
    print_message("random k: worst |GG^T - Phi|/max|Phi| = %.2e, |k^T G|/(|k| max|G|) = %.2e\n", er, ed);
    /* 1e-12: a handful of roundings in each of G and Phi, ~1e-15; leaves margin */
    assert_true(er < 1e-12);
    assert_true(ed < 1e-12);
    /* The degenerate planes: k3 = 0 (either sign of k1, k2), q = 0, k = 0. */
    double er2 = 0.0, ed2 = 0.0;
    for (int n = 0; n < 200; n++) {
        const double k3z[3] = {rand_signed_log(&s, 1e-7, 10.0), rand_signed_log(&s, 1e-7, 10.0), 0.0};
        const double k2z[3] = {rand_signed_log(&s, 1e-7, 10.0), 0.0, rand_signed_log(&s, 1e-7, 10.0)};
        const double q0[3] = {rand_signed_log(&s, 1e-7, 10.0), 0.0, 0.0};
        const double k1z[3] = {0.0, rand_signed_log(&s, 1e-7, 10.0), rand_signed_log(&s, 1e-7, 10.0)};
        check_factor(&vk, k3z, &er2, &ed2);
        check_factor(&vk, k2z, &er2, &ed2);
        check_factor(&vk, q0, &er2, &ed2);
        check_factor(&vk, k1z, &er2, &ed2);
    }
    print_message("degenerate planes: worst reconstruction %.2e, divergence %.2e\n", er2, ed2);
    assert_true(er2 < 1e-12);
    assert_true(ed2 < 1e-12);
    const double zero[3] = {0.0, 0.0, 0.0};
    double G[3][3], Phi[3][3];
    gc_vk_factor(&vk, zero, G);
    gc_vk_tensor(&vk, zero, Phi);
    assert_true(mat_maxabs(G) == 0.0);
    assert_true(mat_maxabs(Phi) == 0.0);
    /* Tensor against its definition via E: trace Phi = E / (2 pi k^2). */
    for (int n = 0; n < 100; n++) {
        const double k[3] = {rand_signed_log(&s, 1e-6, 1.0), rand_signed_log(&s, 1e-6, 1.0),
                             rand_signed_log(&s, 1e-6, 1.0)};
        const double kn2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
        gc_vk_tensor(&vk, k, Phi);
        const double tr = Phi[0][0] + Phi[1][1] + Phi[2][2];
        assert_true(fabs(tr / (gc_vk_energy(&vk, sqrt(kn2)) / (2.0 * M_PI * kn2)) - 1.0) < 1e-12);
    }
}

/* ---------------------------------------------------------------- 3. 1-D spectra */

/* One-sided 1-D spectrum of component i at k1 by the definition F_ii(k1) = 2 * integral over the
 * (k2, k3) plane of Phi_ii: polar coordinates, trapezoid in theta (16 points, exact for the
 * degree-2 trigonometric dependence) and in t = ln(rho) (exponentially convergent, step 0.05). */
static double spectrum_by_integral(const gc_vk *vk, int i, double k1)
{
    const double w = sqrt(1.0 / (vk->a_m * vk->a_m) + k1 * k1); /* scale of the integrand, rad/m */
    const double dt = 0.05, dth = 2.0 * M_PI / 16.0;
    double sum = 0.0;
    for (double t = log(w) - 30.0; t < log(w) + 40.0; t += dt) {
        const double rho = exp(t);
        for (int j = 0; j < 16; j++) {
            const double k[3] = {k1, rho * cos(j * dth), rho * sin(j * dth)};
            double Phi[3][3];
            gc_vk_tensor(vk, k, Phi);
            sum += Phi[i][i] * rho * rho * dt * dth;
        }
    }
    return 2.0 * sum;
}

static void test_spectra_1d(void **state)
{
    (void)state;
    gc_vk vk;
    gc_vk_init(&vk, 1.7, L_M);
    const double s2 = vk.sigma_mps * vk.sigma_mps;
    /* integrals over 0..inf = sigma^2 (log grid, trapezoid in ln Omega; tails e^{t} and e^{-2t/3}) */
    double iu = 0.0, iv = 0.0;
    const double dt = 0.01;
    for (double t = log(1.0 / vk.a_m) - 40.0; t < log(1.0 / vk.a_m) + 60.0; t += dt) {
        const double W = exp(t);
        iu += gc_vk_spectrum_u(&vk, W) * W * dt;
        iv += gc_vk_spectrum_vw(&vk, W) * W * dt;
    }
    print_message("integral of Phi_u / sigma^2 - 1 = %.2e, of Phi_v - 1 = %.2e\n", iu / s2 - 1.0, iv / s2 - 1.0);
    assert_true(fabs(iu / s2 - 1.0) < 1e-9); /* the cut tails are e^{-40} and e^{-40} */
    assert_true(fabs(iv / s2 - 1.0) < 1e-9);
    /* against the definition from the 3-D tensor (this fixes the one-sided factor 2), 1e-5 (REFERENCE):
     * measured ~3e-14, the quadrature being exponentially convergent and the constants exact */
    double worst = 0.0;
    for (double k1 = 1e-5; k1 <= 1.0001; k1 *= sqrt(10.0)) {
        const double fu = spectrum_by_integral(&vk, 0, k1);
        const double fv = spectrum_by_integral(&vk, 1, k1);
        const double fw = spectrum_by_integral(&vk, 2, k1);
        const double eu = fabs(fu / gc_vk_spectrum_u(&vk, k1) - 1.0);
        const double ev = fabs(fv / gc_vk_spectrum_vw(&vk, k1) - 1.0);
        const double ew = fabs(fw / gc_vk_spectrum_vw(&vk, k1) - 1.0);
        worst = fmax(worst, fmax(eu, fmax(ev, ew)));
    }
    print_message("1-D spectra vs 2 * double integral of Phi_ii, k1 = 1e-5..1 rad/m: worst rel. error %.2e\n", worst);
    /* the REFERENCE's 1e-5 would pass the rounded constant pair (5e-6, gc_vk.c); the exponentially
     * convergent quadrature predicts round-off, measured 3e-14: 1e-12 */
    assert_true(worst < 1e-12);
}

/* ---------------------------------------------------------------- low-mode quadrature */

/* Independent reference for the cell integral of Phi over [k2 - h2, k2 + h2] x [k3 - h3, k3 + h3]:
 * the whole cell (no symmetry folding), every axis split at 0 when the cell contains it, panels graded
 * geometrically (ratio r, first panel c w) towards 0 on both sides, n-point Gauss in each, Phi from
 * gc_vk_tensor. Gives I, m^3/s^2. */
typedef struct ref_rule {
    int n;
    double c, r;
    double x[64], w[64];
    double *x2, *w2, *x3, *w3; /* node buffers, REF_MAX_NODES each */
} ref_rule;

#define REF_MAX_NODES 8192

/* Nodes on [lo, hi]: split at 0 when inside; each part graded from its end nearer 0: panels end at
 * distances c w, c w r, c w r^2, ... from 0 (a part touching 0), or d0 r, d0 r^2, ... (a part at
 * distance d0 > 0 from 0). */
static int ref_axis(const ref_rule *rr, double lo, double hi, double w, double *x, double *wt)
{
    int n = 0;
    double pan[2][2]; /* [end nearer 0, other end] */
    int npan;
    if (lo < 0.0 && hi > 0.0) {
        pan[0][0] = 0.0;
        pan[0][1] = hi;
        pan[1][0] = 0.0;
        pan[1][1] = lo;
        npan = 2;
    } else if (lo >= 0.0) {
        pan[0][0] = lo;
        pan[0][1] = hi;
        npan = 1;
    } else {
        pan[0][0] = hi;
        pan[0][1] = lo;
        npan = 1;
    }
    for (int p = 0; p < npan; p++) {
        const double a0 = pan[p][0], a1 = pan[p][1];
        const double sgn = a1 >= a0 ? 1.0 : -1.0;
        const double d0 = fabs(a0), d1 = fabs(a1); /* distances of the ends from 0 */
        double t0 = d0, t = d0 == 0.0 ? rr->c * w : d0 * rr->r;
        for (;;) {
            const double t1 = fmin(t, d1);
            const double s0 = sgn * t0, s1 = sgn * t1;
            for (int j = 0; j < rr->n; j++) {
                assert_true(n < REF_MAX_NODES);
                x[n] = 0.5 * (s0 + s1) + 0.5 * (s1 - s0) * rr->x[j];
                wt[n] = 0.5 * fabs(s1 - s0) * rr->w[j];
                n++;
            }
            if (t1 >= d1)
                break;
            t0 = t1;
            t *= rr->r;
        }
    }
    return n;
}

static void ref_cell(const gc_vk *vk, const ref_rule *rr, double k1, double k2c, double h2, double k3c, double h3,
                     double Icell[3][3])
{
    double *x2 = rr->x2, *w2 = rr->w2, *x3 = rr->x3, *w3 = rr->w3;
    const double w1 = sqrt(1.0 / (vk->a_m * vk->a_m) + k1 * k1);
    const double min3 = (k3c - h3 < 0.0 && k3c + h3 > 0.0) ? 0.0 : fmin(fabs(k3c - h3), fabs(k3c + h3));
    const int n2 = ref_axis(rr, k2c - h2, k2c + h2, sqrt(w1 * w1 + min3 * min3), x2, w2);
    memset(Icell, 0, sizeof(double) * 9);
    for (int p = 0; p < n2; p++) {
        const int n3 = ref_axis(rr, k3c - h3, k3c + h3, sqrt(w1 * w1 + x2[p] * x2[p]), x3, w3);
        for (int q = 0; q < n3; q++) {
            const double k[3] = {k1, x2[p], x3[q]};
            double Phi[3][3];
            gc_vk_tensor(vk, k, Phi);
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    Icell[i][j] += w2[p] * w3[q] * Phi[i][j];
        }
    }
}

static void ref_rule_init(ref_rule *rr, int n, double c, double r)
{
    rr->n = n;
    rr->c = c;
    rr->r = r;
    gauss_legendre(n, rr->x, rr->w);
    rr->x2 = calloc(4 * REF_MAX_NODES, sizeof(double));
    assert_non_null(rr->x2);
    rr->w2 = rr->x2 + REF_MAX_NODES;
    rr->x3 = rr->w2 + REF_MAX_NODES;
    rr->w3 = rr->x3 + REF_MAX_NODES;
}

/* Error of A against the reference B, entry by entry relative to sqrt(B_ii B_jj). */
static double cell_err(const double A[3][3], const double B[3][3])
{
    double e = 0.0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            e = fmax(e, fabs(A[i][j] - B[i][j]) / sqrt(B[i][i] * B[j][j]));
    return e;
}

static void test_low_quadrature_converged(void **state)
{
    (void)state;
    gc_vk vk;
    gc_vk_init(&vk, SIGMA_MPS, L_M);
    const double t0 = now_s();
    ref_rule fine, finer;
    ref_rule_init(&fine, 20, 0.25, 1.6);
    ref_rule_init(&finer, 28, 0.15, 1.35);
    const gc_box_dims *boxes[3] = {&AIRCRAFT_BOX, &LARGE_BOX, &ANISO_BOX};
    const char *names[3] = {"aircraft", "large", "anisotropic"};
    double worst_all = 0.0, worst_ref = 0.0;
    for (int bi = 0; bi < 3; bi++) {
        const gc_box_dims *b = boxes[bi];
        const double dk1 = dk_radpm(b, 0), dk2 = dk_radpm(b, 1), dk3 = dk_radpm(b, 2);
        int m1_last = 0;
        while (gc_turbspec_is_low(b, m1_last + 1, 0, 0))
            m1_last++;
        double worst = 0.0;
        int worst_m[3] = {0, 0, 0};
        int m1s[256], nm = 0; /* every m1 <= 48 (the graded regime), then 15 % steps, and the last */
        for (int m = 0; m < m1_last && nm < 255; m = m < 48 ? m + 1 : m + m / 7)
            m1s[nm++] = m;
        m1s[nm++] = m1_last;
        for (int im = 0; im < nm; im++) {
            const int m1 = m1s[im];
            for (int m2 = -1; m2 <= 1; m2++)
                for (int m3 = -1; m3 <= 1; m3++) {
                    if (m1 == 0 && m2 == 0 && m3 == 0)
                        continue;
                    assert_true(gc_turbspec_is_low(b, m1, m2, m3));
                    double C[3][3], CC[3][3], R[3][3];
                    gc_turbspec_coeff(&vk, b, m1, m2, m3, C);
                    mat_mul_t(C, C, CC);
                    ref_cell(&vk, &fine, m1 * dk1, m2 * dk2, 0.5 * dk2, m3 * dk3, 0.5 * dk3, R);
                    for (int i = 0; i < 3; i++)
                        for (int j = 0; j < 3; j++)
                            R[i][j] *= dk1;
                    const double e = cell_err(CC, R);
                    if (e > worst) {
                        worst = e;
                        worst_m[0] = m1;
                        worst_m[1] = m2;
                        worst_m[2] = m3;
                    }
                    /* the reference converged: two much finer rules agree (checked on the cells
                     * containing 0, the hard ones, for small m1) */
                    if (m1 <= 1 && (m2 == 0 || m3 == 0) && m2 >= 0 && m3 >= 0) {
                        double R2[3][3];
                        ref_cell(&vk, &finer, m1 * dk1, m2 * dk2, 0.5 * dk2, m3 * dk3, 0.5 * dk3, R2);
                        for (int i = 0; i < 3; i++)
                            for (int j = 0; j < 3; j++)
                                R2[i][j] *= dk1;
                        worst_ref = fmax(worst_ref, cell_err(R2, R));
                    }
                }
        }
        print_message("%s box: low modes |m1| <= %d, worst cell error vs reference %.2e at m = (%d, %d, %d)\n",
                      names[bi], m1_last, worst, worst_m[0], worst_m[1], worst_m[2]);
        worst_all = fmax(worst_all, worst);
    }
    print_message("reference rules (n 20 c 0.25 r 1.6) vs (n 28 c 0.15 r 1.35): %.2e (%.2f s)\n", worst_ref,
                  now_s() - t0);
    free(fine.x2);
    free(finer.x2);
    assert_true(worst_ref < 1e-12);
    /* 1e-7: far below the 2 % spectral requirement; the production rule measures 3e-9 (the cells
     * containing 0 at |k1| ~ 10 dk1, in the graded regime) */
    assert_true(worst_all < 1e-7);
}

/* C(s1 m1, s2 m2, s3 m3) = D C(m) D for every low mode, C(-m) = C(m) for point modes. */
static void test_coeff_symmetry(void **state)
{
    (void)state;
    gc_vk vk;
    gc_vk_init(&vk, SIGMA_MPS, L_M);
    const gc_box_dims *b = &AIRCRAFT_BOX;
    for (int m1 = 0; gc_turbspec_is_low(b, m1, 0, 0); m1 += 7) {
        for (int m2 = 0; m2 <= 1; m2++)
            for (int m3 = 0; m3 <= 1; m3++) {
                double C[3][3];
                gc_turbspec_coeff(&vk, b, m1, m2, m3, C);
                for (int s = 1; s < 8; s++) {
                    const double sg[3] = {(s & 1) ? -1.0 : 1.0, (s & 2) ? -1.0 : 1.0, (s & 4) ? -1.0 : 1.0};
                    double Cs[3][3];
                    gc_turbspec_coeff(&vk, b, (int)sg[0] * m1, (int)sg[1] * m2, (int)sg[2] * m3, Cs);
                    for (int i = 0; i < 3; i++)
                        for (int j = 0; j < 3; j++) {
                            const double si = (i == 0 ? m1 : i == 1 ? m2 : m3) ? sg[i] : 1.0;
                            const double sj = (j == 0 ? m1 : j == 1 ? m2 : m3) ? sg[j] : 1.0;
                            assert_true(Cs[i][j] == si * sj * C[i][j]);
                        }
                }
            }
    }
    double C0[3][3];
    gc_turbspec_coeff(&vk, b, 0, 0, 0, C0);
    assert_true(mat_maxabs(C0) == 0.0); /* no mean flow */
    uint64_t s = 99;
    for (int n = 0; n < 2000; n++) {
        const int m1 = (int)(test_uniform(&s) * 8191) - 4095, m2 = (int)(test_uniform(&s) * 31) - 15;
        const int m3 = (int)(test_uniform(&s) * 31) - 15;
        double C[3][3], Cm[3][3];
        gc_turbspec_coeff(&vk, b, m1, m2, m3, C);
        gc_turbspec_coeff(&vk, b, -m1, -m2, -m3, Cm);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                assert_true(C[i][j] == Cm[i][j]);
    }
    /* is_low boundary: |k1| < 6 max(dk2, dk3): 6 * 40960 / 160 = 1536 */
    assert_true(gc_turbspec_is_low(b, 1535, 1, -1));
    assert_true(!gc_turbspec_is_low(b, 1536, 0, 0));
    assert_true(!gc_turbspec_is_low(b, -1536, 0, 0));
    assert_true(gc_turbspec_is_low(b, 0, 2, 0));
    assert_true(gc_turbspec_is_low(b, 0, 0, -2));
    assert_true(!gc_turbspec_is_low(b, 0, 3, 0));
    assert_true(!gc_turbspec_is_low(b, 0, 0, -3));
}

/* The FFT's Hermitian planes (k3 index 0 and n3/2) hold both members of each pair m, mirror(m) (index
 * (n - i) % n on axes 1 and 2); a Hermitian noise there gives a real field only if C(m) equals
 * C(mirror(m)) exactly, including the Nyquist lines where -(-N/2) wraps to -N/2. At a Nyquist index
 * C C^T is dk^3 Phi averaged over the sign of that k (same diagonal, the odd off-diagonals 0). */
static void check_hermitian_planes(const gc_vk *vk, const gc_box_dims *b, double *worst)
{
    const int n1 = b->n[0], n2 = b->n[1], n3 = b->n[2];
    const double dk[3] = {dk_radpm(b, 0), dk_radpm(b, 1), dk_radpm(b, 2)};
    for (int pl = 0; pl < 2; pl++) {
        const int m3 = gc_turbspec_mode(pl == 0 ? 0 : n3 / 2, n3);
        for (int i = 0; i < n1; i++)
            for (int j = 0; j < n2; j++) {
                const int m1 = gc_turbspec_mode(i, n1), m2 = gc_turbspec_mode(j, n2);
                const int r1 = gc_turbspec_mode((n1 - i) % n1, n1), r2 = gc_turbspec_mode((n2 - j) % n2, n2);
                double C[3][3], Cr[3][3];
                gc_turbspec_coeff(vk, b, m1, m2, m3, C);
                gc_turbspec_coeff(vk, b, r1, r2, m3, Cr);
                for (int a = 0; a < 3; a++)
                    for (int c = 0; c < 3; c++)
                        assert_true(C[a][c] == Cr[a][c]);
                const int nyq[3] = {m1 == -n1 / 2, m2 == -n2 / 2, m3 == -n3 / 2};
                if (!(nyq[0] || nyq[1] || nyq[2]) || gc_turbspec_is_low(b, m1, m2, m3))
                    continue;
                const double k[3] = {m1 * dk[0], m2 * dk[1], m3 * dk[2]};
                double Phi[3][3], CC[3][3];
                gc_vk_tensor(vk, k, Phi);
                mat_mul_t(C, C, CC);
                const double sc = mat_maxabs(Phi) * dk[0] * dk[1] * dk[2];
                for (int a = 0; a < 3; a++)
                    for (int c = 0; c < 3; c++) {
                        const double want = (a != c && (nyq[a] || nyq[c])) ? 0.0 : Phi[a][c] * dk[0] * dk[1] * dk[2];
                        *worst = fmax(*worst, fabs(CC[a][c] - want) / sc);
                    }
            }
    }
}

static void test_hermitian_planes(void **state)
{
    (void)state;
    gc_vk vk;
    gc_vk_init(&vk, SIGMA_MPS, L_M);
    /* the last box is 8 m wide and 5 m long-spaced: there even the k1 Nyquist index is a low mode */
    const gc_box_dims thin = {{64, 4, 4}, {5.0, 2.0, 2.0}};
    assert_true(gc_turbspec_is_low(&thin, -32, 1, 0));
    const gc_box_dims *boxes[4] = {&AIRCRAFT_BOX, &ANISO_BOX, &thin, &LARGE_BOX};
    double worst = 0.0;
    for (int bi = 0; bi < 4; bi++)
        check_hermitian_planes(&vk, boxes[bi], &worst);
    print_message("Hermitian planes: C(m) == C(mirror m) exactly; Nyquist |C C^T - dk^3 Phi_avg| / max = %.2e\n",
                  worst);
    assert_true(worst < 1e-14); /* closed-form 2x2 root: a few ulps */
}

/* Point-sampled modes: C = sqrt(dk^3) G(k) with G from gc_vk_factor (the inlined copy in
 * gc_turbspec_coeff agrees), including the k3 = 0 plane and the k1 axis beyond the low modes (the
 * Nyquist indices: test_hermitian_planes); C scales with sigma. */
static void test_point_coeff(void **state)
{
    (void)state;
    gc_vk vk, vk2;
    gc_vk_init(&vk, SIGMA_MPS, L_M);
    gc_vk_init(&vk2, 2.0 * SIGMA_MPS, L_M);
    const gc_box_dims *b = &AIRCRAFT_BOX;
    const double dk1 = dk_radpm(b, 0), dk2 = dk_radpm(b, 1), dk3 = dk_radpm(b, 2);
    const double sdk3 = sqrt(dk1 * dk2 * dk3);
    uint64_t s = 4242;
    double worst = 0.0;
    for (int n = 0; n < 20000; n++) {
        int m1 = (int)(test_uniform(&s) * 8192) - 4096, m2 = (int)(test_uniform(&s) * 32) - 16;
        int m3 = (int)(test_uniform(&s) * 32) - 16;
        switch (n % 5) {
        case 1:
            m3 = 0;
            break; /* k3 = 0 plane */
        case 2:
            m2 = m3 = 0;
            m1 = m1 >= 0 ? 1536 + m1 % 2560 : -1536 + m1 % 2560;
            break; /* k1 axis */
        case 3:
            m2 = -15;
            break; /* next to the Nyquist index */
        case 4:
            m3 = 15;
            break;
        default:
            break;
        }
        if (gc_turbspec_is_low(b, m1, m2, m3) || m2 == -16 || m3 == -16)
            continue; /* Nyquist modes: test_hermitian_planes */
        double C[3][3], C2[3][3], G[3][3];
        const double k[3] = {m1 * dk1, m2 * dk2, m3 * dk3};
        gc_turbspec_coeff(&vk, b, m1, m2, m3, C);
        gc_turbspec_coeff(&vk2, b, m1, m2, m3, C2);
        gc_vk_factor(&vk, k, G);
        const double gmax = mat_maxabs(G) * sdk3;
        assert_true(gmax > 0.0);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                worst = fmax(worst, fabs(C[i][j] - sdk3 * G[i][j]) / gmax);
                assert_true(fabs(C2[i][j] - 2.0 * C[i][j]) <= 1e-14 * gmax);
            }
    }
    print_message("point modes: worst |C - sqrt(dk^3) G| / max|C| = %.2e\n", worst);
    assert_true(worst < 1e-14); /* log vs log1p and the folded constant: a few roundings */
    /* low modes scale with sigma too */
    double C[3][3], C2[3][3];
    gc_turbspec_coeff(&vk, b, 3, 1, 0, C);
    gc_turbspec_coeff(&vk2, b, 3, 1, 0, C2);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            assert_true(fabs(C2[i][j] - 2.0 * C[i][j]) <= 1e-14 * mat_maxabs(C));
}

/* ---------------------------------------------------------------- 4. box variances and spectra */

typedef struct box_stats {
    double var[3]; /* expected variance of each component, m^2/s^2 */
    double *F[3];  /* one-sided expected 1-D spectra along k1 at m1 = 0..n1/2, m^3/s^2 per rad/m */
} box_stats;

/* Diagonal of C C^T summed over the box (octant symmetry: every (C C^T)_ii is even in each index,
 * checked by test_coeff_symmetry); point_only: plain point sampling C = sqrt(dk^3) G everywhere. */
static void box_expect(const gc_vk *vk, const gc_box_dims *b, int point_only, box_stats *st)
{
    const int h1 = b->n[0] / 2, h2 = b->n[1] / 2, h3 = b->n[2] / 2;
    const double dk1 = dk_radpm(b, 0), dk2 = dk_radpm(b, 1), dk3 = dk_radpm(b, 2);
    const double sdk3 = sqrt(dk1 * dk2 * dk3);
    for (int c = 0; c < 3; c++) {
        st->var[c] = 0.0;
        for (int m = 0; m <= h1; m++)
            st->F[c][m] = 0.0;
    }
    for (int a1 = 0; a1 <= h1; a1++) {
        const int m1 = a1 == h1 ? -h1 : a1; /* the Nyquist index is -n/2 */
        const double w1 = (a1 == 0 || a1 == h1) ? 1.0 : 2.0;
        double line[3] = {0.0, 0.0, 0.0};
        for (int a2 = 0; a2 <= h2; a2++) {
            const int m2 = a2 == h2 ? -h2 : a2;
            const double w2 = (a2 == 0 || a2 == h2) ? 1.0 : 2.0;
            for (int a3 = 0; a3 <= h3; a3++) {
                const int m3 = a3 == h3 ? -h3 : a3;
                const double w3 = (a3 == 0 || a3 == h3) ? 1.0 : 2.0;
                double C[3][3];
                if (point_only) {
                    const double k[3] = {m1 * dk1, m2 * dk2, m3 * dk3};
                    gc_vk_factor(vk, k, C);
                    for (int i = 0; i < 3; i++)
                        for (int j = 0; j < 3; j++)
                            C[i][j] *= sdk3;
                } else {
                    gc_turbspec_coeff(vk, b, m1, m2, m3, C);
                }
                for (int c = 0; c < 3; c++)
                    line[c] += w2 * w3 * (C[c][0] * C[c][0] + C[c][1] * C[c][1] + C[c][2] * C[c][2]);
            }
        }
        for (int c = 0; c < 3; c++) {
            st->var[c] += w1 * line[c];
            st->F[c][a1] = w1 * line[c] / dk1; /* one-sided: (m1 and -m1) / dk1 */
        }
    }
}

/* box_expect's octant folding against the plain sum over every mode of a small box. */
static void test_box_octant_sum(void **state)
{
    (void)state;
    gc_vk vk;
    gc_vk_init(&vk, SIGMA_MPS, L_M);
    const gc_box_dims b = {{256, 8, 16}, {5.0, 5.0, 2.5}};
    box_stats st;
    for (int c = 0; c < 3; c++)
        st.F[c] = calloc((size_t)b.n[0] / 2 + 1, sizeof(double));
    box_expect(&vk, &b, 0, &st);
    double var[3] = {0.0, 0.0, 0.0};
    for (int i = 0; i < b.n[0]; i++)
        for (int j = 0; j < b.n[1]; j++)
            for (int k = 0; k < b.n[2]; k++) {
                double C[3][3];
                gc_turbspec_coeff(&vk, &b, gc_turbspec_mode(i, b.n[0]), gc_turbspec_mode(j, b.n[1]),
                                  gc_turbspec_mode(k, b.n[2]), C);
                for (int c = 0; c < 3; c++)
                    var[c] += C[c][0] * C[c][0] + C[c][1] * C[c][1] + C[c][2] * C[c][2];
            }
    for (int c = 0; c < 3; c++) {
        assert_true(fabs(st.var[c] / var[c] - 1.0) < 1e-13); /* summation order only */
        free(st.F[c]);
    }
}

/* Worst |F/F_vk - 1| per component for 0 < k1 < k1_max; returns the k1 of the worst ratio in kw. */
static void spectra_worst(const gc_vk *vk, const gc_box_dims *b, const box_stats *st, double k1_max, double worst[3],
                          double kw[3])
{
    const double dk1 = dk_radpm(b, 0);
    for (int c = 0; c < 3; c++) {
        worst[c] = 0.0;
        kw[c] = 0.0;
        for (int m = 1; m < b->n[0] / 2 && m * dk1 < k1_max; m++) {
            const double k1 = m * dk1;
            const double F = c == 0 ? gc_vk_spectrum_u(vk, k1) : gc_vk_spectrum_vw(vk, k1);
            const double e = st->F[c][m] / F - 1.0;
            if (fabs(e) > fabs(worst[c])) {
                worst[c] = e;
                kw[c] = k1;
            }
        }
    }
}

/* The band-limited von Karman 1-D spectra, what a grid field can hold: one-sided
 * F_K,ii(k1) = 2 * integral of Phi_ii over the lateral Nyquist square |k2| < K2, |k3| < K3
 * (4 quadrants x the quarter [0, K2] x [0, K3], graded towards 0 on both axes). m^3/s^2 per rad/m. */
static void band_limited_spectra(const gc_vk *vk, const ref_rule *rr, double k1, double K2, double K3, double F[3])
{
    const double w1 = sqrt(1.0 / (vk->a_m * vk->a_m) + k1 * k1);
    const int n2 = ref_axis(rr, 0.0, K2, w1, rr->x2, rr->w2);
    F[0] = F[1] = F[2] = 0.0;
    for (int p = 0; p < n2; p++) {
        const int n3 = ref_axis(rr, 0.0, K3, sqrt(w1 * w1 + rr->x2[p] * rr->x2[p]), rr->x3, rr->w3);
        for (int q = 0; q < n3; q++) {
            const double k[3] = {k1, rr->x2[p], rr->x3[q]};
            double Phi[3][3];
            gc_vk_tensor(vk, k, Phi);
            for (int c = 0; c < 3; c++)
                F[c] += rr->w2[p] * rr->w3[q] * Phi[c][c];
        }
    }
    for (int c = 0; c < 3; c++)
        F[c] *= 8.0; /* 4 quadrants, one-sided 2 */
}

/* The expected spectra of the box's coefficient array against
 *  (a) the band-limited von Karman spectra F_K (all k1 below the lateral Nyquist K): the REFERENCE's
 *      "within 2 % below the lateral Nyquist". No grid field can hold the energy at |k2| > K2 or
 *      |k3| > K3, so against the unlimited gc_vk_spectrum_u/_vw the box must fall short near K (u holds
 *      only 26 % of it at K: the 1-D u spectrum at k1 gathers lateral wavenumbers up to ~10 k1);
 *  (b) the analytic gc_vk_spectrum_u/_vw wherever the band limit costs < 0.5 % (F_K > 0.995 F_vk),
 *      also within 2 %.
 * The k1 are every m1 <= 64 (where the low modes act), then steps of 8 %, up to K. */
static void check_box(const gc_box_dims *b, const char *name)
{
    gc_vk vk;
    gc_vk_init(&vk, SIGMA_MPS, L_M);
    box_stats st;
    for (int c = 0; c < 3; c++)
        st.F[c] = calloc((size_t)b->n[0] / 2 + 1, sizeof(double));
    const double t0 = now_s();
    box_expect(&vk, b, 0, &st);
    const double t1 = now_s();
    const double dk1 = dk_radpm(b, 0);
    const double K2 = M_PI / b->d_m[1], K3 = M_PI / b->d_m[2]; /* lateral Nyquist, rad/m */
    const double K = fmin(K2, K3);                             /* pi / max(d2, d3) */
    ref_rule rr;
    ref_rule_init(&rr, 12, 0.5, 2.0); /* per-panel Bernstein rho >= 5.8: ~1e-15 (checked below) */
    double worst_band[3] = {0, 0, 0}, worst_vk[3] = {0, 0, 0}, k_band[3] = {0, 0, 0}, k_vk[3] = {0, 0, 0};
    double k_vk_max = 0.0; /* largest k1 where (b) applies */
    int n_k = 0;
    for (int m = 1; m < b->n[0] / 2 && m * dk1 < K; m = m < 64 ? m + 1 : (int)(m * 1.08)) {
        const double k1 = m * dk1;
        double FK[3];
        band_limited_spectra(&vk, &rr, k1, K2, K3, FK);
        n_k++;
        for (int c = 0; c < 3; c++) {
            const double Fvk = c == 0 ? gc_vk_spectrum_u(&vk, k1) : gc_vk_spectrum_vw(&vk, k1);
            const double eb = st.F[c][m] / FK[c] - 1.0;
            if (fabs(eb) > fabs(worst_band[c])) {
                worst_band[c] = eb;
                k_band[c] = k1;
            }
            if (FK[c] > 0.995 * Fvk) {
                const double ev = st.F[c][m] / Fvk - 1.0;
                if (fabs(ev) > fabs(worst_vk[c])) {
                    worst_vk[c] = ev;
                    k_vk[c] = k1;
                }
                if (c == 0)
                    k_vk_max = fmax(k_vk_max, k1);
            }
        }
    }
    print_message("%s box %dx%dx%d at %g m: variances u %.4f v %.4f w %.4f (sigma^2 = 1; %.2f s for %d modes)\n", name,
                  b->n[0], b->n[1], b->n[2], b->d_m[0], st.var[0], st.var[1], st.var[2], t1 - t0,
                  (b->n[0] / 2 + 1) * (b->n[1] / 2 + 1) * (b->n[2] / 2 + 1));
    for (int c = 0; c < 3; c++) {
        print_message("  %c: worst F_box/F_band - 1 = %+.4f at k1 = %.4g (k1 < K = %.3g rad/m, %d k1 values)\n",
                      "uvw"[c], worst_band[c], k_band[c], K, n_k);
        print_message("  %c: worst F_box/F_vk - 1 = %+.4f at k1 = %.4g (where F_band > 0.995 F_vk; u: k1 <= %.3g)\n",
                      "uvw"[c], worst_vk[c], k_vk[c], k_vk_max);
    }
    double Fa[3], Fb[3];
    band_limited_spectra(&vk, &rr, 0.5 * K, K2, K3, Fa);
    band_limited_spectra(&vk, &rr, K, K2, K3, Fb);
    print_message("  the band limit alone at k1 = K/2 and K: F_band/F_vk u %.3f %.3f, v %.3f %.3f\n",
                  Fa[0] / gc_vk_spectrum_u(&vk, 0.5 * K), Fb[0] / gc_vk_spectrum_u(&vk, K),
                  Fa[1] / gc_vk_spectrum_vw(&vk, 0.5 * K), Fb[1] / gc_vk_spectrum_vw(&vk, K));
    /* The band-limited reference is converged: a finer rule at the first low mode and near K agrees. */
    ref_rule rf;
    ref_rule_init(&rf, 20, 0.25, 1.6);
    const double kt[2] = {dk1, 0.7 * K};
    for (int i = 0; i < 2; i++) {
        double F1[3], F2[3];
        band_limited_spectra(&vk, &rr, kt[i], K2, K3, F1);
        band_limited_spectra(&vk, &rf, kt[i], K2, K3, F2);
        for (int c = 0; c < 3; c++)
            assert_true(fabs(F1[c] / F2[c] - 1.0) < 1e-12);
    }
    for (int c = 0; c < 3; c++) {
        assert_true(fabs(worst_band[c]) < 0.02); /* REFERENCE requirement; measured <= 1.9 % */
        assert_true(fabs(worst_vk[c]) < 0.02);
    }
    assert_true(k_vk_max > 0.02 * K); /* (b) covers a real range (2.5-7 % of K, measured) */
    /* Variances: below sigma^2 = 1 by the energy the box cannot hold (the k = 0 cell, whose u share is
     * about F_u(0) dk1 / 2 = 3.7 % here, and the lateral band limit, 1-3 %), but not by more than 10 %
     * (point sampling: u 13 %, v and w 8500 %, test_box_point_sampling_fails). */
    for (int c = 0; c < 3; c++)
        assert_true(st.var[c] > 0.9 && st.var[c] < 1.0);
    free(rr.x2);
    free(rf.x2);
    for (int c = 0; c < 3; c++)
        free(st.F[c]);
}

static void test_box_aircraft(void **state)
{
    (void)state;
    check_box(&AIRCRAFT_BOX, "aircraft");
}

static void test_box_large(void **state)
{
    (void)state;
    check_box(&LARGE_BOX, "large");
}

/* The failure mode the correction fixes: plain point sampling in the aircraft box. */
static void test_box_point_sampling_fails(void **state)
{
    (void)state;
    gc_vk vk;
    gc_vk_init(&vk, SIGMA_MPS, L_M);
    const gc_box_dims *b = &AIRCRAFT_BOX;
    box_stats st;
    for (int c = 0; c < 3; c++)
        st.F[c] = calloc((size_t)b->n[0] / 2 + 1, sizeof(double));
    box_expect(&vk, b, 1, &st);
    double worst[3], kw[3];
    spectra_worst(&vk, b, &st, M_PI / 5.0, worst, kw);
    print_message("point sampling, aircraft box: variances u %.4f v %.3f w %.3f; worst F/F_vk - 1: u %+.3g v %+.3g "
                  "w %+.3g\n",
                  st.var[0], st.var[1], st.var[2], worst[0], worst[1], worst[2]);
    /* REFERENCE: 0.13 and 85 sigma^2 */
    assert_true(st.var[0] < 0.5);
    assert_true(st.var[1] > 5.0);
    assert_true(st.var[2] > 5.0);
    for (int c = 0; c < 3; c++)
        free(st.F[c]);
}

/* ---------------------------------------------------------------- 5. symmetric square root */

static void check_sqrt(const double A[3][3], double *worst)
{
    double S[3][3], P[3][3];
    gc_sym3_sqrt(A, S);
    mat_mul(S, S, P);
    const double amax = mat_maxabs(A);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            assert_true(S[i][j] == S[j][i] || fabs(S[i][j] - S[j][i]) <= 1e-15 * mat_maxabs(S));
            const double e = fabs(P[i][j] - A[i][j]);
            *worst = fmax(*worst, amax > 0.0 ? e / amax : e);
        }
    /* positive semi-definite (the principal root): necessarily a non-negative diagonal */
    for (int i = 0; i < 3; i++)
        assert_true(S[i][i] >= -1e-15 * sqrt(amax));
}

static void test_sym3_sqrt(void **state)
{
    (void)state;
    uint64_t s = 777;
    double worst_spd = 0.0, worst_def = 0.0;
    for (int n = 0; n < 2000; n++) {
        double B[3][3], A[3][3];
        const double scale = exp(20.0 * (test_uniform(&s) - 0.5)); /* 1e-4 .. 1e4 */
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                B[i][j] = scale * (2.0 * test_uniform(&s) - 1.0);
        mat_mul_t(B, B, A);
        check_sqrt(A, &worst_spd);
        /* rank 1 and rank 2: columns of B zeroed */
        B[0][2] = B[1][2] = B[2][2] = 0.0;
        mat_mul_t(B, B, A);
        check_sqrt(A, &worst_def);
        B[0][1] = B[1][1] = B[2][1] = 0.0;
        mat_mul_t(B, B, A);
        check_sqrt(A, &worst_def);
    }
    /* Phi itself (rank 2) at random k, and the low-mode matrices */
    gc_vk vk;
    gc_vk_init(&vk, SIGMA_MPS, L_M);
    for (int n = 0; n < 1000; n++) {
        const double k[3] = {rand_signed_log(&s, 1e-6, 1.0), rand_signed_log(&s, 1e-6, 1.0),
                             n % 3 == 0 ? 0.0 : rand_signed_log(&s, 1e-6, 1.0)};
        double Phi[3][3];
        gc_vk_tensor(&vk, k, Phi);
        check_sqrt(Phi, &worst_def);
    }
    /* special: zero, identity (repeated eigenvalues), diagonal with a zero, strongly graded */
    const double Z[3][3] = {{0}}, Id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    const double Dg[3][3] = {{4, 0, 0}, {0, 0, 0}, {0, 0, 9}};
    const double Gr[3][3] = {{1e8, 1e-2, 0}, {1e-2, 1e-8, 0}, {0, 0, 1.0}};
    double S[3][3];
    check_sqrt(Z, &worst_def);
    gc_sym3_sqrt(Z, S);
    assert_true(mat_maxabs(S) == 0.0);
    check_sqrt(Id, &worst_spd);
    check_sqrt(Dg, &worst_def);
    check_sqrt(Gr, &worst_spd);
    gc_sym3_sqrt(Dg, S);
    assert_true(fabs(S[0][0] - 2.0) < 1e-15 && fabs(S[2][2] - 3.0) < 1e-15 && S[1][1] == 0.0);
    print_message("sym3_sqrt: worst |SS - A|/max|A|: SPD %.2e, rank-deficient %.2e\n", worst_spd, worst_def);
    assert_true(worst_spd < 1e-12); /* Jacobi is backward stable: errors ~ 10 eps max|A| */
    assert_true(worst_def < 1e-12);
}

/* ---------------------------------------------------------------- 6. timing report */

static void test_timing_report(void **state)
{
    (void)state;
    gc_vk vk;
    gc_vk_init(&vk, SIGMA_MPS, L_M);
    const gc_box_dims *b = &AIRCRAFT_BOX;
    const int n1 = b->n[0], n2 = b->n[1], n3h = b->n[2] / 2 + 1;
    double chk = 0.0;
    long n_low = 0, n_point = 0;
    double C[3][3];
    double t0 = now_s();
    for (int i1 = 0; i1 < n1; i1++)
        for (int i2 = 0; i2 < n2; i2++)
            for (int i3 = 0; i3 < n3h; i3++) {
                const int m1 = gc_turbspec_mode(i1, n1), m2 = gc_turbspec_mode(i2, n2);
                const int m3 = gc_turbspec_mode(i3, b->n[2]);
                if (!gc_turbspec_is_low(b, m1, m2, m3))
                    continue;
                gc_turbspec_coeff(&vk, b, m1, m2, m3, C);
                chk += C[0][0] + C[1][1] + C[2][2];
                n_low++;
            }
    const double t_low = now_s() - t0;
    t0 = now_s();
    for (int i1 = 0; i1 < n1; i1++)
        for (int i2 = 0; i2 < n2; i2++)
            for (int i3 = 0; i3 < n3h; i3++) {
                const int m1 = gc_turbspec_mode(i1, n1), m2 = gc_turbspec_mode(i2, n2);
                const int m3 = gc_turbspec_mode(i3, b->n[2]);
                if (gc_turbspec_is_low(b, m1, m2, m3))
                    continue;
                gc_turbspec_coeff(&vk, b, m1, m2, m3, C);
                chk += C[0][0] + C[1][1] + C[2][2];
                n_point++;
            }
    const double t_point = now_s() - t0;
    /* the same loop without the coefficient calls: what the loop itself costs */
    long n_loop = 0;
    t0 = now_s();
    for (int i1 = 0; i1 < n1; i1++)
        for (int i2 = 0; i2 < n2; i2++)
            for (int i3 = 0; i3 < n3h; i3++) {
                const int m1 = gc_turbspec_mode(i1, n1), m2 = gc_turbspec_mode(i2, n2);
                const int m3 = gc_turbspec_mode(i3, b->n[2]);
                if (gc_turbspec_is_low(b, m1, m2, m3))
                    continue;
                chk += 1e-300 * (m1 + m2 + m3);
                n_loop++;
            }
    const double t_loop = now_s() - t0;
    print_message("aircraft box %dx%dx%d half spectrum (m3 >= 0): %ld low modes %.1f ms (%.2f us each); %ld point "
                  "modes %.1f ms (%.1f ns each, %.1f ns of it the loop and is_low); total %.1f ms (checksum %.6g)\n",
                  n1, n2, b->n[2], n_low, 1e3 * t_low, 1e6 * t_low / (double)n_low, n_point, 1e3 * t_point,
                  1e9 * t_point / (double)n_point, 1e9 * t_loop / (double)n_loop, 1e3 * (t_low + t_point), chk);
    assert_true(n_low > 0 && n_point > 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_energy_integral),
        cmocka_unit_test(test_factor),
        cmocka_unit_test(test_spectra_1d),
        cmocka_unit_test(test_low_quadrature_converged),
        cmocka_unit_test(test_coeff_symmetry),
        cmocka_unit_test(test_point_coeff),
        cmocka_unit_test(test_hermitian_planes),
        cmocka_unit_test(test_box_octant_sum),
        cmocka_unit_test(test_box_aircraft),
        cmocka_unit_test(test_box_large),
        cmocka_unit_test(test_box_point_sampling_fails),
        cmocka_unit_test(test_sym3_sqrt),
        cmocka_unit_test(test_timing_report),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
