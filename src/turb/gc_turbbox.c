/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_turbbox: generates the frozen von Karman box with FFTW from gc_turbspec's coefficients. */
#include "turb/gc_turbbox.h"

#include <fftw3.h>
#include <math.h>
#include <pthread.h>
#include <string.h>

#include "util/gc_err.h"

gc_turbbox_field gc_turbbox_check(const gc_box_dims *dims, char *err, size_t err_len)
{
    double total = 1.0; /* points */
    for (int i = 0; i < 3; i++) {
        if (dims->n[i] < 4 || dims->n[i] > 65536 || dims->n[i] % 2 != 0)
            return gc_errf(err, err_len, "every count must be even, in 4..65536 (axis %d has %d points)", i + 1,
                           dims->n[i]),
                   GC_TURBBOX_F_GRID;
        if (!(dims->d_m[i] > 0.0) || !isfinite(dims->d_m[i]))
            return gc_errf(err, err_len, "%g m on axis %d must be positive", dims->d_m[i], i + 1), GC_TURBBOX_F_SPACING;
        total *= dims->n[i];
    }
    if (total > 268435456.0)
        return gc_errf(err, err_len, "%.0f points: every count must be even and their product at most 2^28", total),
               GC_TURBBOX_F_GRID;
    return GC_TURBBOX_F_OK;
}

int gc_turbbox_alloc(gc_turbbox *b, const gc_box_dims *dims, char *err, size_t err_len)
{
    memset(b, 0, sizeof *b);
    char sub[160];
    const gc_turbbox_field f = gc_turbbox_check(dims, sub, sizeof sub);
    if (f != GC_TURBBOX_F_OK)
        return gc_errf(err, err_len, "turbulence %s: %s", f == GC_TURBBOX_F_GRID ? "grid" : "spacing", sub);
    b->dims = *dims;
    b->nz_pad = 2 * ((size_t)dims->n[2] / 2 + 1);
    b->n_floats = (size_t)dims->n[0] * (size_t)dims->n[1] * b->nz_pad;
    for (int c = 0; c < 3; c++) {
        b->u[c] = fftwf_alloc_real(b->n_floats);
        if (!b->u[c]) {
            gc_turbbox_free(b);
            return gc_errf(err, err_len, "turbulence box: out of memory (%zu MiB)",
                           3 * b->n_floats * sizeof(float) >> 20);
        }
        memset(b->u[c], 0, b->n_floats * sizeof(float));
    }
    return 0;
}

void gc_turbbox_free(gc_turbbox *b)
{
    for (int c = 0; c < 3; c++) {
        if (b->u[c])
            fftwf_free(b->u[c]);
        b->u[c] = NULL;
    }
}

/* ---- generation ------------------------------------------------------------------------------ */

#define GC_TURB_MAX_THREADS 16

/* Counter-based noise: the value for a mode depends only on (seed, mode index, component), so the
 * field does not depend on how the modes are split between threads. */
static inline uint64_t mix64(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* A complex Gaussian with E|n|^2 = 1 (Box-Muller: |n|^2 = -ln U is exponential with mean 1), or, for a
 * self-conjugate mode, a real Gaussian of unit variance. */
static inline void noise(uint64_t seed, uint64_t idx, int c, int real_only, float *re, float *im)
{
    const uint64_t z = mix64(seed + 0x9E3779B97F4A7C15ull * (3u * idx + (uint64_t)c + 1u));
    const float u1 = ((float)(uint32_t)(z >> 32) + 1.0f) * (1.0f / 4294967296.0f); /* (0, 1] */
    const float u2 = (float)(uint32_t)z * (1.0f / 4294967296.0f);                  /* [0, 1) */
    const float th = 6.28318530717958647692f * u2;
    if (real_only) {
        *re = sqrtf(-2.0f * logf(u1)) * cosf(th);
        *im = 0.0f;
    } else {
        const float r = sqrtf(-logf(u1));
        *re = r * cosf(th);
        *im = r * sinf(th);
    }
}

typedef struct fill_job {
    gc_turbbox *b;
    const gc_vk *vk;
    uint64_t seed;
    int i0, i1; /* FFT index range along axis 1 */
} fill_job;

/* Half-spectrum index (i, j, k) of the FFT layout, and its mirror (-i, -j, k) within the planes k = 0
 * and k = n2/2, where FFTW expects Hermitian values. */
static inline size_t spec_index(const gc_turbbox *b, int i, int j, int k)
{
    return ((size_t)i * (size_t)b->dims.n[1] + (size_t)j) * (b->nz_pad / 2) + (size_t)k;
}

static void *fill_slab(void *arg)
{
    const fill_job *J = arg;
    gc_turbbox *b = J->b;
    const int n0 = b->dims.n[0], n1 = b->dims.n[1], n2 = b->dims.n[2], nh = n2 / 2 + 1;
    fftwf_complex *U[3] = {(fftwf_complex *)b->u[0], (fftwf_complex *)b->u[1], (fftwf_complex *)b->u[2]};
    for (int i = J->i0; i < J->i1; i++) {
        const int m1 = gc_turbspec_mode(i, n0), mi = (n0 - i) % n0; /* mirror index of -m1 */
        for (int j = 0; j < n1; j++) {
            const int m2 = gc_turbspec_mode(j, n1), mj = (n1 - j) % n1;
            for (int k = 0; k < nh; k++) {
                const int m3 = gc_turbspec_mode(k, n2);
                const int plane = (k == 0 || k == n2 / 2);
                /* on the Hermitian planes, the draw belongs to the smaller of the pair's indices and
                 * the partner takes its complex conjugate; a mode that is its own partner is real */
                size_t idx = spec_index(b, i, j, k), partner = plane ? spec_index(b, mi, mj, k) : idx;
                const int self = plane && partner == idx;
                const int conj = plane && partner < idx;
                const size_t draw = conj ? partner : idx;
                double C[3][3];
                gc_turbspec_coeff(J->vk, &b->dims, m1, m2, m3, C);
                float nr[3], ni[3];
                for (int c = 0; c < 3; c++) {
                    noise(J->seed, draw, c, self, &nr[c], &ni[c]);
                    if (conj)
                        ni[c] = -ni[c];
                }
                for (int r = 0; r < 3; r++) {
                    U[r][idx][0] = (float)(C[r][0] * nr[0] + C[r][1] * nr[1] + C[r][2] * nr[2]);
                    U[r][idx][1] = (float)(C[r][0] * ni[0] + C[r][1] * ni[1] + C[r][2] * ni[2]);
                }
            }
        }
    }
    return NULL;
}

/* Fills the half spectra of the three components with nthreads threads over slabs of axis 1; a slab
 * whose thread cannot be started runs on the calling thread. */
static void fill_spectrum(gc_turbbox *b, const gc_vk *vk, uint64_t seed, int nthreads)
{
    pthread_t tid[GC_TURB_MAX_THREADS];
    int started[GC_TURB_MAX_THREADS] = {0};
    fill_job jobs[GC_TURB_MAX_THREADS];
    const long n0 = b->dims.n[0];
    for (int t = 0; t < nthreads; t++) {
        jobs[t] = (fill_job){b, vk, seed, (int)(n0 * t / nthreads), (int)(n0 * (t + 1) / nthreads)};
        if (t < nthreads - 1 && pthread_create(&tid[t], NULL, fill_slab, &jobs[t]) == 0)
            started[t] = 1;
        else
            fill_slab(&jobs[t]);
    }
    for (int t = 0; t < nthreads; t++)
        if (started[t])
            pthread_join(tid[t], NULL);
}

/* FFTW keeps process-wide planner state (it is FFTW's, not ours): its thread support must be set up
 * once per process, before any plan, and its planner made reentrant because several plugin instances
 * may generate at once. pthread_once is the one static this needs. */
static pthread_once_t fftw_once = PTHREAD_ONCE_INIT;
static void fftw_setup(void)
{
    fftwf_init_threads();
    fftwf_make_planner_thread_safe();
}

void gc_turbbox_fftw_setup(void)
{
    pthread_once(&fftw_once, fftw_setup);
}

int gc_turbbox_generate(gc_turbbox *b, const gc_vk *vk, uint64_t seed, int nthreads, atomic_int *cancel, char *err,
                        size_t err_len)
{
    if (nthreads < 1)
        nthreads = 1;
    if (nthreads > GC_TURB_MAX_THREADS)
        nthreads = GC_TURB_MAX_THREADS;
    fill_spectrum(b, vk, seed, nthreads);
    if (cancel && atomic_load_explicit(cancel, memory_order_acquire))
        return gc_errf(err, err_len, "turbulence generation cancelled");
    /* Plan once, execute for each component. */
    gc_turbbox_fftw_setup();
    fftwf_plan_with_nthreads(nthreads);
    const int n[3] = {b->dims.n[0], b->dims.n[1], b->dims.n[2]};
    fftwf_plan plan = fftwf_plan_dft_c2r_3d(n[0], n[1], n[2], (fftwf_complex *)b->u[0], b->u[0], FFTW_ESTIMATE);
    if (!plan)
        return gc_errf(err, err_len, "turbulence generation: FFTW could not plan a %d x %d x %d transform", n[0], n[1],
                       n[2]);
    for (int c = 0; c < 3; c++) {
        if (cancel && atomic_load_explicit(cancel, memory_order_acquire))
            break;
        fftwf_execute_dft_c2r(plan, (fftwf_complex *)b->u[c], b->u[c]);
    }
    fftwf_destroy_plan(plan);
    if (cancel && atomic_load_explicit(cancel, memory_order_acquire))
        return gc_errf(err, err_len, "turbulence generation cancelled");
    return 0;
}
