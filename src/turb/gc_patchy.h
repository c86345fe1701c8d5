/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_patchy: patchy (non-Gaussian) turbulence by slow modulation, w = sigma(xi) z (the paper's eq. 6).
 *
 * sigma(xi) is a frozen, periodic 1-D field along the box x axis (the direction of flight), so the
 * patches are spatial and the same sigma scales every component and every probe point:
 *   sigma^2 = sum_i c_i g_i(xi)^2,  sum c_i = 1 (so E[sigma^2] = 1 and the variance is kept),
 * with g_i independent unit-variance Gaussian fields of spectrum |1/(1 + i k L_s)^2|^2 (a critically
 * damped second-order filter of length L_s = patch_length_m: differentiable, as the paper requires).
 * Kurtosis of w: K = 3 E[sigma^4] / E[sigma^2]^2 = 3 (1 + 2 sum c_i^2); equal weights over m fields
 * give 3 (m + 2)/m (m = 2: K = 6, Laplace-like), a fractional last weight reaches any K in (3.006, 9].
 * A box only a few patch lengths long realises less than that, so each realisation is then mapped
 * affinely (sigma^2' = alpha + beta sigma^2) to hit the target over its own period (see gc_patchy.c).
 * The spectrum of w is that of z when (L / L_s)^2 << 1: L_s of 5 to 10 L (REFERENCE: 10 L keeps every
 * band within 3.5 %).
 */
#ifndef GC_PATCHY_H
#define GC_PATCHY_H

#include <stddef.h>
#include <stdint.h>

typedef struct gc_patchy {
    int n;        /* samples (the box's n0) */
    double dx_m;  /* spacing, m (the box's d0) */
    float *sigma; /* sigma at xi = i dx, -, periodic; NULL when disabled (sigma = 1) */
} gc_patchy;

/* Builds sigma for a box axis of n points at dx_m with the target kurtosis (in (3.006, 9]) and patch
 * length (m), deterministic for the seed. kurtosis <= 3 disables it (sigma = 1). Allocates; not
 * real-time. Returns 0, or -1 with a message. */
int gc_patchy_init(gc_patchy *p, int n, double dx_m, double kurtosis, double patch_length_m, uint64_t seed, char *err,
                   size_t err_len);
void gc_patchy_free(gc_patchy *p);

/* The one rule on the modulation's parameters (gc_patchy_init applies it when the modulation is on):
 * kurtosis at most 9, n >= 4 samples at dx_m > 0, and a positive patch length that fits twice in the
 * period n dx_m. Returns 0, or -1 with a message. */
int gc_patchy_check(int n, double dx_m, double kurtosis, double patch_length_m, char *err, size_t err_len);

/* sigma at distance xi_m along the box x axis (periodic, linear interpolation). 1 when disabled. */
double gc_patchy_at(const gc_patchy *p, double xi_m);

#endif
