/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_turbspec: the Fourier coefficients of a frozen von Karman field on a periodic box (Mann's FFT
 * method), u(x) = sum over k of exp(i k.x) C(k) n(k), n complex unit Gaussian, Hermitian in k.
 *
 * Box: N_i points at spacing d_i (m), lengths L_i = N_i d_i, wavenumbers k_i = 2 pi m_i / L_i with
 * m_i in [-N_i/2, N_i/2) (the FFT order: m = 0 .. N/2-1, then -N/2 .. -1; the Nyquist index N/2 is
 * taken as -N/2), cell volume dk^3 = (2 pi)^3 / (L1 L2 L3). C(k) C(k)^T = Phi(k) dk^3 for point
 * sampling, C = sqrt(dk^3) G(k).
 *
 * The low-wavenumber trap (REFERENCE section 2): when the lateral box is much smaller than a, point
 * sampling puts the energy of the whole (k2, k3) cell at its centre and gets the variances wrong by
 * orders of magnitude. For the lowest lateral modes (|m2|, |m3| <= 2 and |k1| < 6 max(dk2, dk3);
 * REFERENCE checked <= 1, which leaves 1.9 % error in the 1-D spectra, 2 leaves 0.7 %)
 * C C^T is instead dk1 times the integral of Phi over the (k2, k3) cell (Gauss-Legendre, graded
 * towards 0 in the cells that contain 0), and C is the symmetric square root of that matrix. The
 * expected 1-D spectra then equal von Karman below the lateral Nyquist frequency.
 * C(k) is real and even in k, so a Hermitian n gives a real field. At a Nyquist index |m_i| = N_i/2
 * (where -m_i aliases to m_i) C is the symmetric root of dk^3 Phi averaged over the sign of k_i, so that
 * C(m) == C(mirror of m) exactly, as FFTW's Hermitian planes need; the variances are unchanged.
 * gc_turbspec_is_low(0, 0, 0) is 1 while the coefficient of k = 0 is 0 (no mean flow).
 */
#ifndef GC_TURBSPEC_H
#define GC_TURBSPEC_H

#include "turb/gc_vk.h"

typedef struct gc_box_dims {
    int n[3];      /* points per axis (even, >= 4) */
    double d_m[3]; /* spacing, m */
} gc_box_dims;

/* Signed mode index of FFT index i on an axis of n points: i for i < n/2, i - n otherwise. */
static inline int gc_turbspec_mode(int i, int n)
{
    return i < n / 2 ? i : i - n;
}

/* Whether mode (m1, m2, m3) is one of the cell-integrated low lateral modes. */
int gc_turbspec_is_low(const gc_box_dims *b, int m1, int m2, int m3);

/* C(k) for the mode with signed indices (m1, m2, m3), in m/s (so that u = sum C n is in m/s).
 * Point-sampled modes cost about 30 ns; cell-integrated ones 1 to 15 microseconds. Thread-safe. */
void gc_turbspec_coeff(const gc_vk *vk, const gc_box_dims *b, int m1, int m2, int m3, double C[3][3]);

/* Symmetric square root of a symmetric positive semi-definite 3x3 matrix (Jacobi eigen-decomposition;
 * negative round-off eigenvalues are taken as 0). */
void gc_sym3_sqrt(const double A[3][3], double S[3][3]);

#endif
