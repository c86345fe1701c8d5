/* SPDX-License-Identifier: GPL-2.0-or-later */
/* Test helpers: ASSERT_NEAR, sinusoid fitting, continuous transfer functions and a deterministic PRNG
 * (header-only, tests only; the heap-call counter is in gc_alloc.h, which defines malloc). */
#ifndef GC_TESTUTIL_H
#define GC_TESTUTIL_H

#include <complex.h>
#include <math.h>
#include <stdint.h>

/* Fails with both values printed when |a - b| > tol, or when either is NaN (tol 0: exactly equal). For
 * cmocka tests (print_error, fail): include cmocka.h first. */
#define ASSERT_NEAR(a, b, tol)                                                                              \
    do {                                                                                                    \
        const double a_ = (a), b_ = (b), tol_ = (tol);                                                      \
        if (!(fabs(a_ - b_) <= tol_)) {                                                                     \
            print_error("%s = %.17g, %s = %.17g, |diff| = %g > %g\n", #a, a_, #b, b_, fabs(a_ - b_), tol_); \
            fail();                                                                                         \
        }                                                                                                   \
    } while (0)

/* The 12 OMCT frequencies (ICAO 9625 ed. 4), rad/s. */
static const double OMCT_W_RADPS[12] = {0.100, 0.158, 0.251, 0.398, 0.631,  1.000,
                                        1.585, 2.512, 3.981, 6.310, 10.000, 15.849};

/* Least-squares fit of y_k = a sin(w t_k) + b cos(w t_k) + c, accumulated sample by sample. */
typedef struct sine_fit {
    double S[3][3], r[3];
} sine_fit;

static inline void sine_fit_add(sine_fit *f, double w_radps, double t_s, double y)
{
    const double phi[3] = {sin(w_radps * t_s), cos(w_radps * t_s), 1.0};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            f->S[i][j] += phi[i] * phi[j];
        f->r[i] += phi[i] * y;
    }
}

/* Complex amplitude G e^{j phase} of the fitted sinusoid relative to a unit sin(w t). */
static inline double complex sine_fit_result(const sine_fit *f)
{
    double A[3][4];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            A[i][j] = f->S[i][j];
        A[i][3] = f->r[i];
    }
    for (int c = 0; c < 3; c++) { /* Gauss-Jordan, the normal matrix is well conditioned here */
        for (int r = 0; r < 3; r++) {
            if (r == c)
                continue;
            const double m = A[r][c] / A[c][c];
            for (int k = c; k < 4; k++)
                A[r][k] -= m * A[c][k];
        }
    }
    const double a = A[0][3] / A[0][0], b = A[1][3] / A[1][1];
    /* a sin + b cos = G sin(wt + phase): G cos(phase) = a, G sin(phase) = b */
    return a + I * b;
}

/* Relative gain error and phase error (deg) of a measured response against the expected one. */
static inline double gain_error(double complex meas, double complex expect)
{
    return fabs(cabs(meas) / cabs(expect) - 1.0);
}
static inline double phase_error_deg(double complex meas, double complex expect)
{
    return fabs(carg(meas / expect)) * 180.0 / M_PI;
}

/* Second-order denominator s^2 + 2 zeta wn s + wn^2 at s. */
static inline double complex den2(double complex s, double wn, double zeta)
{
    return s * s + 2.0 * zeta * wn * s + wn * wn;
}

/* Translational HP FILT: s^2/den2 [* s/(s + wb)] (wb = 0: second order). */
static inline double complex hp_trans(double complex s, double wn, double zeta, double wb)
{
    double complex h = s * s / den2(s, wn, zeta);
    return wb > 0.0 ? h * s / (s + wb) : h;
}

/* Deterministic PRNG for tests: splitmix64, uniform in [0, 1). */
static inline double test_uniform(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

#endif
