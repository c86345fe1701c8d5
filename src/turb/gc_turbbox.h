/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_turbbox: a frozen 3-D turbulence field on a periodic box, generated with FFTW (single precision,
 * planned once) from the coefficients of gc_turbspec.
 *
 * Storage: component c (0 = u along box x, 1 = v along y, 2 = w along z; m/s) is a float array laid out
 * for FFTW's in-place real transforms: value (i, j, k) at u[c][(i * n1 + j) * nz_pad + k], with
 * nz_pad = 2 (n2/2 + 1) and k < n2 (the padding holds nothing after generation). Box axes: x along the
 * direction the aircraft entered the field, y to its right, z down (see gc_flythrough.h).
 */
#ifndef GC_TURBBOX_H
#define GC_TURBBOX_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "turb/gc_turbspec.h"

typedef struct gc_turbbox {
    gc_box_dims dims;
    size_t nz_pad;   /* 2 (n2/2 + 1) */
    size_t n_floats; /* floats per component, n0 n1 nz_pad */
    float *u[3];     /* the three components, m/s */
} gc_turbbox;

/* The one rule on a box's dimensions: each n even in 4..65536, n0 n1 n2 <= 2^28 points, each spacing
 * positive. Returns GC_TURBBOX_F_OK, or the field at fault with a message in err (for the key's name). */
typedef enum gc_turbbox_field { GC_TURBBOX_F_OK = 0, GC_TURBBOX_F_GRID, GC_TURBBOX_F_SPACING } gc_turbbox_field;
gc_turbbox_field gc_turbbox_check(const gc_box_dims *dims, char *err, size_t err_len);

/* Allocates the arrays (FFTW-aligned). Returns 0, or -1 with a message (dimensions refused by
 * gc_turbbox_check; out of memory). */
int gc_turbbox_alloc(gc_turbbox *b, const gc_box_dims *dims, char *err, size_t err_len);
void gc_turbbox_free(gc_turbbox *b);

/* Fills the box with a frozen von Karman field for the seed (deterministic for a given seed, box and
 * model, whatever nthreads). Uses nthreads FFTW threads (>= 1). Not real-time: allocates FFTW plans.
 * *cancel (may be NULL; set by another thread) is polled between stages; when it becomes non-zero the
 * function returns -1.
 * Returns 0, or -1 with a message. */
int gc_turbbox_generate(gc_turbbox *b, const gc_vk *vk, uint64_t seed, int nthreads, atomic_int *cancel, char *err,
                        size_t err_len);

/* FFTW's one-time, process-wide setup (threads, reentrant planner); call before any FFTW plan.
 * Idempotent and thread-safe. */
void gc_turbbox_fftw_setup(void);

/* Value of component c at grid point (i, j, k), indices wrapped periodically. */
static inline float gc_turbbox_at(const gc_turbbox *b, int c, long i, long j, long k)
{
    const long n0 = b->dims.n[0], n1 = b->dims.n[1], n2 = b->dims.n[2];
    i %= n0;
    if (i < 0)
        i += n0;
    j %= n1;
    if (j < 0)
        j += n1;
    k %= n2;
    if (k < 0)
        k += n2;
    return b->u[c][((size_t)i * (size_t)n1 + (size_t)j) * b->nz_pad + (size_t)k];
}

#endif
