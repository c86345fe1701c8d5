/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_turbspec: Fourier coefficients of the frozen von Karman box (see gc_turbspec.h).
 *
 * Point-sampled modes: C = sqrt(dk^3) G(k), G the explicit factor of gc_vk_factor (inlined here with
 * sqrt(dk^3) folded in; x^(-17/12) as exp(log()), no pow): about 30 ns a mode. A mode with a Nyquist
 * index (|m_i| = N_i/2) stands for k_i = +-pi/d_i at once and is its own mirror on the FFT's Hermitian
 * planes; there C is the symmetric root of dk^3 Phi averaged over that sign (nyquist_coeff), so that C
 * equals C(mirror) exactly and a Hermitian noise gives a real field.
 *
 * Cell-integrated low modes (|m2|, |m3| <= 1, |k1| < 6 max(dk2, dk3)): C C^T = dk1 I (point-sampled
 * in k1), with I_ij = integral over the cell [k2 - dk2/2, k2 + dk2/2] x [k3 - dk3/2, k3 + dk3/2] of
 * Phi_ij(k1, ., .), and C the symmetric square root. Phi_ij = c0 g (k^2 delta_ij - k_i k_j) with
 * c0 = (C_E / 4 pi) sigma^2 a^5 and g = x^(-17/6), x = 1 + a^2 k^2, so a cell needs only six moments
 * of g at fixed k1: S0 = int g, S2 = int g k2, S3 = int g k3, S22 = int g k2^2, S33 = int g k3^2,
 * S23 = int g k2 k3, and
 *   I11 = c0 (S22 + S33), I22 = c0 (k1^2 S0 + S33), I33 = c0 (k1^2 S0 + S22),
 *   I12 = -c0 k1 S2,      I13 = -c0 k1 S3,           I23 = -c0 S23.
 * Symmetry: only |m1|, |m2|, |m3| are integrated; C(s1 m1, s2 m2, s3 m3) = D C(|m|) D with
 * D = diag(s1, s2, s3), because Phi(D k) = D Phi(k) D and the symmetric square root commutes with
 * that orthogonal similarity. On an axis with m = 0 the integrand's even part is integrated over
 * [0, dk/2] and doubled; the moments odd in that coordinate are exactly 0.
 *
 * Quadrature (8-point Gauss-Legendre panels). g has branch points where k2^2 + k3^2 = -(1/a^2 + k1^2):
 * along k3 at fixed k2 the nearest one is at distance w = sqrt(1/a^2 + k1^2 + k2^2) from the real axis,
 * above k3 = 0 (and symmetrically for k2). When w << dk (a dk2 = 40 in the aircraft box) the integrand
 * is sharply peaked at the axis, so:
 *   - an axis with m = 0: [0, h] (h = dk/2) in panels graded towards 0, [0, GRADE_C w], then ratio
 *     GRADE_R up to h (one panel when h <= GRADE_C w); the inner axis grades with the outer node's w,
 *     the outer axis with the w at the inner axis's smallest |k|;
 *   - an axis with m = 1, [h, 3h]: one panel, or two split at sqrt(3) h when w < SPLIT_W h (the peak at
 *     0 is then h from the cell's edge).
 * The aircraft box's worst cell (m = (1, 0, 0)) takes about 650 nodes and 10-15 us, cells with
 * |k1| > dk2/2 take 64-128 nodes and 1-3 us (including the square root); the 18,426 low modes of the
 * 8192 x 32 x 32 half spectrum take 25-35 ms on this machine. Accuracy: worst entry error 3e-9 of sqrt(I_ii I_jj)
 * against a converged reference (tests/unit/test_vk.c, test_low_quadrature_converged).
 */
#include "turb/gc_turbspec.h"

#include <math.h>
#include <stdlib.h>

/* Quadrature resolution, chosen by test_low_quadrature_converged (worst cell error ~3e-9 against a
 * converged reference; GRADE_R 2.5 with SPLIT_W 3 gives 5e-10 for 25 % more time, SPLIT_W 1 leaves
 * 4e-9..1e-6 on the m = 1 axes at |k1| ~ dk2/2). */
#define GC_TS_GRADE_C 1.0                   /* first graded panel [0, GRADE_C w], dimensionless */
#define GC_TS_GRADE_R 3.0                   /* ratio of consecutive graded panels, dimensionless */
#define GC_TS_SPLIT_W 2.0                   /* an m = 1 axis gets two panels when w < SPLIT_W h, dimensionless */
#define GC_TS_SQRT3   1.7320508075688772935 /* sqrt(3), dimensionless */
#define GC_TS_LOW_LAT \
    2 /* cell-integrated lateral modes: |m2|, |m3| <= GC_TS_LOW_LAT (1 leaves 1.9 % spectrum error, 2 leaves 0.7 %) */

#define GC_TS_CE_OVER_4PI 0.11560713564749959891 /* C_E / (4 pi), as in gc_vk.c, dimensionless */
#define GC_TS_MAX_NODES   256                    /* per axis: 32 panels (h/w up to 3^30 graded) */

/* 8-point Gauss-Legendre on [-1, 1]: abscissae and weights of the positive half (dimensionless). */
static const double GL8_X[4] = {0.18343464249564980494, 0.52553240991632898582, 0.79666647741362673959,
                                0.96028985649753623168};
static const double GL8_W[4] = {0.36268378337836198297, 0.31370664587788728734, 0.22238103445337447054,
                                0.10122853629037625915};

/* Appends the 8 Gauss nodes of [lo, hi] (rad/m) to x, wt; returns the new count. */
static int gl8_panel(double lo, double hi, double *x, double *wt, int n)
{
    const double c = 0.5 * (lo + hi), r = 0.5 * (hi - lo); /* rad/m */
    for (int j = 0; j < 4; j++) {
        x[n] = c - r * GL8_X[j];
        wt[n] = r * GL8_W[j];
        n++;
        x[n] = c + r * GL8_X[j];
        wt[n] = r * GL8_W[j];
        n++;
    }
    return n;
}

/* Nodes (rad/m) and weights (rad/m) on one axis of a cell, for a singularity at distance w (rad/m)
 * from the real axis above k = 0 on this axis:
 *   m = 0: the half-cell [0, h], graded towards 0: [0, GRADE_C w], then panels of ratio GRADE_R;
 *   m >= 1: [(2m-1) h, (2m+1) h], one panel, or for m = 1 and w < SPLIT_W h two panels split at
 *   sqrt(3) h (the geometric mean: both then see a singularity near 0 equally far, Bernstein ellipse
 *   rho = 7.2 instead of 3.7 for the single panel). Returns the count. */
static int axis_nodes(int m, double h, double w, double *x, double *wt)
{
    int n = 0;
    if (m != 0) {
        if (m == 1 && w < GC_TS_SPLIT_W * h) {
            n = gl8_panel(h, GC_TS_SQRT3 * h, x, wt, n);
            return gl8_panel(GC_TS_SQRT3 * h, 3.0 * h, x, wt, n);
        }
        return gl8_panel((2 * m - 1) * h, (2 * m + 1) * h, x, wt, n);
    }
    double t = GC_TS_GRADE_C * w; /* end of the first graded panel, rad/m */
    if (!(t < h))
        return gl8_panel(0.0, h, x, wt, n);
    n = gl8_panel(0.0, t, x, wt, n);
    while (t < h) { /* the last panel always ends at h, also if the node budget ran out */
        const double next = (t * GC_TS_GRADE_R < h && n + 16 <= GC_TS_MAX_NODES) ? t * GC_TS_GRADE_R : h;
        n = gl8_panel(t, next, x, wt, n); /* rad/m */
        t = next;
    }
    return n;
}

/* I = integral of Phi(k1, ., .) over the cell with lateral indices m2, m3 >= 0 and half-widths h2, h3
 * (rad/m), in m^3/s^2 (m^2/s^2 per rad/m of k1). */
static void cell_integral(const gc_vk *vk, double k1, int m2, int m3, double h2, double h3, double I[3][3])
{
    const double a = vk->a_m, a2 = a * a;   /* m, m^2 */
    const double w1sq = 1.0 / a2 + k1 * k1; /* rad^2/m^2 */
    /* Outer axis: the one with m != 0 when exactly one is 0 (so that the graded inner axis sees the
     * outer node's distance from 0), else k2. */
    const int swap = (m2 == 0 && m3 != 0);
    const int mo = swap ? m3 : m2, mi = swap ? m2 : m3;
    const double ho = swap ? h3 : h2, hi = swap ? h2 : h3; /* rad/m */
    double xo[GC_TS_MAX_NODES], wo[GC_TS_MAX_NODES], xi[GC_TS_MAX_NODES], wi[GC_TS_MAX_NODES];
    const double min_inner = mi == 0 ? 0.0 : (2 * mi - 1) * hi; /* smallest |inner| in the cell, rad/m */
    const int no = axis_nodes(mo, ho, sqrt(w1sq + min_inner * min_inner), xo, wo);
    /* Moments of g in (outer, inner) variables: T0, To, Ti, Too, Tii, Toi, in (rad/m)^2 times
     * (rad/m)^(number of k factors). */
    double T0 = 0.0, To = 0.0, Ti = 0.0, Too = 0.0, Tii = 0.0, Toi = 0.0;
    /* An inner axis with m = 1 has fixed nodes; one with m = 0 is graded for each outer node's w. */
    const double min_outer = mo == 0 ? 0.0 : (2 * mo - 1) * ho; /* rad/m */
    int ni = mi == 0 ? 0 : axis_nodes(mi, hi, sqrt(w1sq + min_outer * min_outer), xi, wi);
    for (int p = 0; p < no; p++) {
        const double ko = xo[p];           /* rad/m */
        const double wsq = w1sq + ko * ko; /* rad^2/m^2 */
        if (mi == 0)
            ni = axis_nodes(0, hi, sqrt(wsq), xi, wi);
        const double base = a2 * (k1 * k1 + ko * ko); /* a^2 (k1^2 + ko^2), dimensionless */
        double U0 = 0.0, U1 = 0.0, U2 = 0.0;
        for (int q = 0; q < ni; q++) {
            const double kq = xi[q]; /* rad/m */
            /* weight (rad/m) times g = x^(-17/6) (dimensionless) */
            const double g = wi[q] * exp(-17.0 / 6.0 * log(1.0 + base + a2 * kq * kq));
            U0 += g;
            U1 += g * kq;
            U2 += g * kq * kq;
        }
        const double wt = wo[p];
        T0 += wt * U0;
        To += wt * ko * U0;
        Ti += wt * U1;
        Too += wt * ko * ko * U0;
        Tii += wt * U2;
        Toi += wt * ko * U1;
    }
    double S0 = T0, S2 = swap ? Ti : To, S3 = swap ? To : Ti;
    double S22 = swap ? Tii : Too, S33 = swap ? Too : Tii, S23 = Toi;
    /* Half-cells [0, h] stand for [-h, h]: even moments double, odd ones vanish. */
    if (m2 == 0) {
        S0 *= 2.0;
        S3 *= 2.0;
        S22 *= 2.0;
        S33 *= 2.0;
        S2 = 0.0;
        S23 = 0.0;
    }
    if (m3 == 0) {
        S0 *= 2.0;
        S2 *= 2.0;
        S22 *= 2.0;
        S33 *= 2.0;
        S3 = 0.0;
        S23 = 0.0;
    }
    const double c0 = GC_TS_CE_OVER_4PI * vk->sigma_mps * vk->sigma_mps * a2 * a2 * a; /* m^7/s^2 */
    I[0][0] = c0 * (S22 + S33);
    I[1][1] = c0 * (k1 * k1 * S0 + S33);
    I[2][2] = c0 * (k1 * k1 * S0 + S22);
    I[0][1] = I[1][0] = -c0 * k1 * S2;
    I[0][2] = I[2][0] = -c0 * k1 * S3;
    I[1][2] = I[2][1] = -c0 * S23;
}

/* Symmetric square root of the symmetric positive semi-definite 2x2 block (a, b; b, d) in place:
 * sqrt(A) = (A + sqrt(det A) I) / sqrt(tr A + 2 sqrt(det A)) (Cayley-Hamilton; round-off in det A
 * only shifts sqrt(A)^2 by (round-off)/tr A, i.e. a few ulps of A). */
static void sqrt2_block(double *a, double *b, double *d)
{
    const double det = *a * *d - *b * *b;
    const double sd = det > 0.0 ? sqrt(det) : 0.0;
    const double t2 = *a + *d + 2.0 * sd;
    if (!(t2 > 0.0)) {
        *a = *b = *d = 0.0;
        return;
    }
    const double it = 1.0 / sqrt(t2);
    *a = (*a + sd) * it;
    *b *= it;
    *d = (*d + sd) * it;
}

/* A point mode with a Nyquist index (|m_i| = N_i/2 on axis i): the index stands for k_i = +pi/d_i and
 * -pi/d_i at once (and is its own mirror), so C C^T = dk^3 (Phi(.., +K_i, ..) + Phi(.., -K_i, ..))/2,
 * which is Phi dk^3 with the entries Phi_ij, j != i, set to 0 (the diagonal, hence every variance, is
 * unchanged), and C is its symmetric square root. This C is even in every index including the
 * Nyquist ones, as the Hermitian planes of the FFT need (with G it would not be: G_31 = -s k1 k3 / q
 * changes sign between (m1, m2, -N3/2) and its mirror (-m1, -m2, -N3/2)). */
static void nyquist_coeff(double c_m2ps2, const double k[3], const int nyq[3], double C[3][3])
{
    const double kk2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2]; /* rad^2/m^2 */
    double P[3][3];                                             /* dk^3 Phi, m^2/s^2 */
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            P[i][j] = (i == j) ? c_m2ps2 * (kk2 - k[i] * k[i]) : (nyq[i] || nyq[j]) ? 0.0 : -c_m2ps2 * k[i] * k[j];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            C[i][j] = 0.0;
    if (nyq[0] + nyq[1] + nyq[2] == 1) { /* one 2x2 block (j, l) and the Nyquist axis alone */
        const int i = nyq[0] ? 0 : nyq[1] ? 1 : 2, j = i == 0 ? 1 : 0, l = i == 2 ? 1 : 2;
        double a = P[j][j], bb = P[j][l], d = P[l][l];
        sqrt2_block(&a, &bb, &d);
        C[j][j] = a;
        C[j][l] = C[l][j] = bb;
        C[l][l] = d;
        C[i][i] = sqrt(P[i][i]);
    } else { /* two or three Nyquist axes: P is diagonal */
        for (int i = 0; i < 3; i++)
            C[i][i] = sqrt(P[i][i]);
    }
}

int gc_turbspec_is_low(const gc_box_dims *b, int m1, int m2, int m3)
{
    if (abs(m2) > GC_TS_LOW_LAT || abs(m3) > GC_TS_LOW_LAT)
        return 0;
    /* |k1| < 6 max(dk2, dk3)  <=>  |m1| min(L2, L3) < 6 L1 (exact for integer lengths, no 2 pi) */
    const double L1 = b->n[0] * b->d_m[0], L2 = b->n[1] * b->d_m[1], L3 = b->n[2] * b->d_m[2]; /* m */
    return fabs((double)m1) * (L2 < L3 ? L2 : L3) < 6.0 * L1;
}

void gc_turbspec_coeff(const gc_vk *vk, const gc_box_dims *b, int m1, int m2, int m3, double C[3][3])
{
    const double two_pi = 2.0 * M_PI;
    const double dk1 = two_pi / (b->n[0] * b->d_m[0]); /* rad/m */
    const double dk2 = two_pi / (b->n[1] * b->d_m[1]); /* rad/m */
    const double dk3 = two_pi / (b->n[2] * b->d_m[2]); /* rad/m */
    if (m1 == 0 && m2 == 0 && m3 == 0) {
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                C[i][j] = 0.0; /* no mean flow */
        return;
    }
    if (!gc_turbspec_is_low(b, m1, m2, m3)) {
        /* C = sqrt(dk^3) G(k) (gc_vk_factor inlined, with sqrt(dk^3) folded into s) */
        const double a = vk->a_m;                                 /* m */
        const double k1 = m1 * dk1, k2 = m2 * dk2, k3 = m3 * dk3; /* rad/m */
        const double q2 = k2 * k2 + k3 * k3, kk2 = k1 * k1 + q2;  /* rad^2/m^2 */
        /* s = sqrt(dk^3 C_E a / (4 pi)) sigma a^2 x^(-17/12), m/s per rad/m */
        const double s = sqrt(GC_TS_CE_OVER_4PI * a * dk1 * dk2 * dk3) * vk->sigma_mps * a * a *
                         exp(-17.0 / 12.0 * log(1.0 + a * a * kk2));
        const int nyq[3] = {abs(m1) == b->n[0] / 2, abs(m2) == b->n[1] / 2, abs(m3) == b->n[2] / 2};
        if (nyq[0] || nyq[1] || nyq[2]) {
            const double kv[3] = {k1, k2, k3};
            nyquist_coeff(s * s, kv, nyq, C); /* s^2 = dk^3 E / (4 pi k^4), m^2/s^2 per (rad/m)^2 */
            return;
        }
        const double q = sqrt(q2), kk = sqrt(kk2); /* rad/m */
        C[0][1] = 0.0;
        C[0][2] = 0.0;
        C[1][2] = 0.0;
        if (q2 == 0.0) { /* k on the k1 axis beyond the low modes: s diag(0, |k1|, |k1|) */
            C[0][0] = 0.0;
            C[1][0] = 0.0;
            C[2][0] = 0.0;
            C[2][1] = 0.0;
            C[1][1] = C[2][2] = s * fabs(k1);
            return;
        }
        const double sq = s / q; /* m/s per (rad/m)^2 */
        C[0][0] = s * q;
        C[1][0] = -sq * k1 * k2;
        C[2][0] = -sq * k1 * k3;
        if (m3 != 0) {
            C[1][1] = sq * kk * fabs(k3);
            C[2][1] = (m3 > 0 ? -sq : sq) * kk * k2;
            C[2][2] = 0.0;
        } else {
            C[1][1] = 0.0;
            C[2][1] = 0.0;
            C[2][2] = s * kk; /* k3 = 0: the third column carries w */
        }
        return;
    }
    double I[3][3], S[3][3];
    cell_integral(vk, abs(m1) * dk1, abs(m2), abs(m3), 0.5 * dk2, 0.5 * dk3, I);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            I[i][j] *= dk1; /* C C^T, m^2/s^2 */
    /* A Nyquist index on any axis (a box only a few cells wide there): average over the sign of that k,
     * i.e. drop the terms odd in it, so that C(m) == C(mirror of m) (sqrt keeps the block structure). */
    const int m_abs[3] = {abs(m1), abs(m2), abs(m3)};
    for (int i = 0; i < 3; i++)
        if (m_abs[i] == b->n[i] / 2)
            for (int j = 0; j < 3; j++)
                if (j != i)
                    I[i][j] = I[j][i] = 0.0;
    gc_sym3_sqrt(I, S);
    const double sgn[3] = {m1 < 0 ? -1.0 : 1.0, m2 < 0 ? -1.0 : 1.0, m3 < 0 ? -1.0 : 1.0};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            C[i][j] = sgn[i] * sgn[j] * S[i][j];
}

/* Cyclic Jacobi (Numerical Recipes' rotation) on the symmetrised A; converges quadratically, 3-6 sweeps
 * for 3x3; an off-diagonal entry below 1e-18 of its diagonal pair (under the round-off of adding it) is
 * dropped. S = V diag(sqrt(max(lambda, 0))) V^T. Units: those of A, square-rooted. */
void gc_sym3_sqrt(const double A[3][3], double S[3][3])
{
    double M[3][3], V[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            M[i][j] = 0.5 * (A[i][j] + A[j][i]);
            V[i][j] = i == j ? 1.0 : 0.0;
        }
    static const int P[3] = {0, 0, 1}, Q[3] = {1, 2, 2};
    for (int sweep = 0; sweep < 50; sweep++) { /* 50 sweeps: a bound never reached */
        int rotated = 0;
        for (int r = 0; r < 3; r++) {
            const int p = P[r], q = Q[r], o = 3 - p - q;
            const double apq = M[p][q];
            if (apq == 0.0)
                continue;
            const double app = M[p][p], aqq = M[q][q];
            if (fabs(apq) <= 1e-18 * (fabs(app) + fabs(aqq))) { /* below round-off of the diagonal */
                M[p][q] = M[q][p] = 0.0;
                continue;
            }
            rotated = 1;
            const double theta = (aqq - app) / (2.0 * apq);
            /* t = tan of the rotation angle, the smaller root; for |theta| > 1e150 theta^2 would overflow */
            const double t = fabs(theta) > 1e150
                                 ? 0.5 / theta
                                 : (theta >= 0.0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
            const double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
            M[p][p] = app - t * apq;
            M[q][q] = aqq + t * apq;
            M[p][q] = M[q][p] = 0.0;
            const double aop = M[o][p], aoq = M[o][q];
            M[o][p] = M[p][o] = c * aop - s * aoq;
            M[o][q] = M[q][o] = s * aop + c * aoq;
            for (int k = 0; k < 3; k++) {
                const double vp = V[k][p], vq = V[k][q];
                V[k][p] = c * vp - s * vq;
                V[k][q] = s * vp + c * vq;
            }
        }
        if (!rotated)
            break;
    }
    double r[3]; /* square roots of the eigenvalues, round-off negatives taken as 0 */
    for (int i = 0; i < 3; i++)
        r[i] = M[i][i] > 0.0 ? sqrt(M[i][i]) : 0.0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            S[i][j] = V[i][0] * r[0] * V[j][0] + V[i][1] * r[1] * V[j][1] + V[i][2] * r[2] * V[j][2];
}
