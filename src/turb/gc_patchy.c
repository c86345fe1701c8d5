/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_patchy: the slow modulation sigma(xi) of patchy turbulence (see gc_patchy.h).
 *
 * Each g_i: white Gaussian noise of n samples (splitmix64 + Box-Muller), r2c, times the amplitude
 * 1/(1 + (k L_s)^2) = |1/(1 + i k L_s)^2| (so the spectrum is |1/(1 + i k L_s)^2|^2), the k = 0 mode
 * zeroed (so the sample mean is 0 and the sample variance is the mean square), c2r, then rescaled to a
 * sample variance of exactly 1. Taking the r2c of a real field makes the spectrum Hermitian for free
 * (the k = 0 and Nyquist bins stay real). sigma^2 = sum c_i g_i^2 is accumulated in double and finally
 * rescaled to a sample mean of exactly 1.
 *
 * Weights: r = (K/3 - 1)/2 = sum c_i^2 / (sum c_i)^2. With m = floor(1/r) weights of 1 and one of f,
 * (m + f^2)/(m + f)^2 = r  <=>  (1 - r) f^2 - 2 r m f + m (1 - r m) = 0. The left side decreases from
 * 1/m >= r (f = 0) to 1/(m + 1) < r (f = 1), so exactly one root lies in [0, 1): the smaller one,
 * f = m (1 - r m) / (r m + sqrt(m (r (m + 1) - 1))) (written without the cancellation of the textbook
 * form; it is 0 when r = 1/m and stays finite at r = 1, where the textbook form divides by 1 - r).
 *
 * The k = 0 mode is dropped because on a box of a few patch lengths it would carry most of the
 * variance (72 % on the default box below; 4 L_s / (n dx) on long boxes), a constant the
 * normalisation would then divide out. Even so, the kurtosis realised over one period is that of a
 * finite sample of patches: on the plugin's default box (8192 x 5 m, L_s = 7620 m, 5.4 patch lengths)
 * a target of 6 gives 4.4 on average (seed-to-seed sd 0.7, 100 seeds); on long boxes the target is
 * met (5243 km: 6.05, sd 0.3).
 *
 * FFTW: init creates two 1-D plans (FFTW_ESTIMATE, deterministic). FFTW's planner is process-wide
 * state: it must not run concurrently with other planning unless fftwf_make_planner_thread_safe()
 * has been called (gc_turbbox_generate does that once per process).
 */
#include "turb/gc_patchy.h"

#include "turb/gc_turbbox.h"

#include <fftw3.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "util/gc_err.h"

/* More fields than this would make init slow (one FFT each) for a kurtosis indistinguishable from 3. */
#define GC_PATCHY_MAX_FIELDS 1000

static uint64_t splitmix64(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* Uniform in (0, 1]: never 0, so log() below is finite. */
static double uniform_open0(uint64_t *state)
{
    return ((double)(splitmix64(state) >> 11) + 1.0) * (1.0 / 9007199254740992.0);
}

/* n independent unit Gaussian samples (Box-Muller, both outputs used). */
static void gauss_fill(float *x, int n, uint64_t *state)
{
    for (int i = 0; i < n; i += 2) {
        const double rad = sqrt(-2.0 * log(uniform_open0(state)));
        const double ang = 2.0 * M_PI * uniform_open0(state);
        x[i] = (float)(rad * cos(ang));
        if (i + 1 < n)
            x[i + 1] = (float)(rad * sin(ang));
    }
}

/* Number of fields and the last (fractional) weight for kurtosis K in (3, 9]; weights before
 * normalisation are 1 (m of them) and f (when f > 0). */
static int patchy_weights(double kurtosis, int *m_out, double *f_out, char *err, size_t err_len)
{
    const double r = (kurtosis / 3.0 - 1.0) / 2.0;
    /* 1/r within round-off of an integer m is r = 1/m (K = 6 gives 1/r = 2 exactly, K = 5 gives
     * 2.9999999999999996): take m fields of equal weight. */
    const double inv_r = 1.0 / r;
    const double m_d = floor(inv_r + 1e-9 * inv_r);
    if (m_d + 1.0 > GC_PATCHY_MAX_FIELDS)
        return gc_errf(err, err_len,
                       "patchy kurtosis %.6g is too close to 3: it needs at least %.0f modulation "
                       "fields (at most %d); use 3 to turn it off, or more than %.6g",
                       kurtosis, m_d, GC_PATCHY_MAX_FIELDS, 3.0 * (1.0 + 2.0 / GC_PATCHY_MAX_FIELDS));
    const double disc = m_d * (r * (m_d + 1.0) - 1.0);
    double f = m_d * (1.0 - r * m_d) / (r * m_d + sqrt(disc > 0.0 ? disc : 0.0));
    if (!(f > 1e-12))
        f = 0.0;
    *m_out = (int)m_d;
    *f_out = f;
    return 0;
}

int gc_patchy_check(int n, double dx_m, double kurtosis, double patch_length_m, char *err, size_t err_len)
{
    if (!(kurtosis <= 9.0))
        return gc_errf(err, err_len, "patchy kurtosis %g is outside (3, 9] (9: Gaussian sigma; 3 or less: off)",
                       kurtosis);
    if (n < 4)
        return gc_errf(err, err_len, "patchy modulation: %d samples along x, at least 4 needed", n);
    if (!(dx_m > 0.0) || !isfinite(dx_m))
        return gc_errf(err, err_len, "patchy modulation: spacing %g m must be positive", dx_m);
    if (!(patch_length_m > 0.0) || !isfinite(patch_length_m))
        return gc_errf(err, err_len, "patch length %g m must be positive", patch_length_m);
    const double period_m = (double)n * dx_m;
    if (patch_length_m > 0.5 * period_m)
        return gc_errf(err, err_len,
                       "patch length %g m does not fit twice in the box length %g m (%d x %g m "
                       "along x): use at most %g m or a longer box",
                       patch_length_m, period_m, n, dx_m, 0.5 * period_m);
    return 0;
}

/* The FFT work space of one init. */
typedef struct patchy_work {
    int n;
    float *x;         /* n: noise, then g */
    fftwf_complex *X; /* n/2 + 1 */
    double *amp;      /* n/2 + 1: |1/(1 + i k L_s)^2| */
    double *sig2;     /* n: sum c_i g_i^2 */
    fftwf_plan fwd, inv;
} patchy_work;

static void work_free(patchy_work *w)
{
    if (w->fwd)
        fftwf_destroy_plan(w->fwd);
    if (w->inv)
        fftwf_destroy_plan(w->inv);
    fftwf_free(w->x);
    fftwf_free(w->X);
    free(w->amp);
    free(w->sig2);
    memset(w, 0, sizeof *w);
}

static int work_alloc(patchy_work *w, int n, double dx_m, double patch_length_m)
{
    memset(w, 0, sizeof *w);
    const int nc = n / 2 + 1;
    w->n = n;
    w->x = fftwf_alloc_real((size_t)n);
    w->X = fftwf_alloc_complex((size_t)nc);
    w->amp = malloc((size_t)nc * sizeof *w->amp);
    w->sig2 = calloc((size_t)n, sizeof *w->sig2);
    if (!w->x || !w->X || !w->amp || !w->sig2)
        return -1;
    /* FFTW_ESTIMATE: no timing measurements, so the plan (and the result) is the same every run. */
    w->fwd = fftwf_plan_dft_r2c_1d(n, w->x, w->X, FFTW_ESTIMATE);
    w->inv = fftwf_plan_dft_c2r_1d(n, w->X, w->x, FFTW_ESTIMATE);
    if (!w->fwd || !w->inv)
        return -1;
    const double dk_radpm = 2.0 * M_PI / ((double)n * dx_m);
    for (int m = 0; m < nc; m++) {
        const double kl = (double)m * dk_radpm * patch_length_m;
        w->amp[m] = 1.0 / (1.0 + kl * kl);
    }
    w->amp[0] = 0.0; /* zero mean: the sample variance is then the mean square */
    return 0;
}

/* Adds weight * g^2 for one new unit-variance field g to w->sig2. */
static void add_field(patchy_work *w, double weight, uint64_t *state)
{
    const int n = w->n, nc = n / 2 + 1;
    gauss_fill(w->x, n, state);
    fftwf_execute(w->fwd);
    for (int m = 0; m < nc; m++) {
        w->X[m][0] = (float)(w->X[m][0] * w->amp[m]);
        w->X[m][1] = (float)(w->X[m][1] * w->amp[m]);
    }
    fftwf_execute(w->inv);
    double sum = 0.0, sum2 = 0.0;
    for (int i = 0; i < n; i++) {
        sum += w->x[i];
        sum2 += (double)w->x[i] * w->x[i];
    }
    /* The mean is 0 to float round-off (k = 0 zeroed); remove what is left so the variance is exact. */
    const double mean = sum / n, var = sum2 / n - mean * mean;
    const double scale2 = var > 0.0 ? weight / var : 0.0;
    for (int i = 0; i < n; i++) {
        const double g = (double)w->x[i] - mean;
        w->sig2[i] += scale2 * g * g;
    }
}

/* sigma = sqrt(sig2) after an affine map sig2' = alpha + beta sig2 chosen from this realisation's own
 * moments so that, over the period, mean(sig2') = 1 exactly and 3 mean(sig2'^2) = the target kurtosis:
 * with M2 = mean(sig2) and V = mean(sig2^2) - M2^2, beta = sqrt((K/3 - 1)/V) and alpha = 1 - beta M2.
 * A box only a few patch lengths long would otherwise realise a kurtosis well below the target (4.4 for
 * 6 on 8192 x 5 m with L_s = 7620 m). alpha >= 0 keeps sig2' >= 0; when the realisation cannot reach
 * the target that way, alpha = 0 gives the largest kurtosis it can. The map is affine, so sigma stays as
 * smooth as the g_i are. */
static void finish_sigma(const patchy_work *w, double kurtosis, float *sigma)
{
    double m2 = 0.0, m4 = 0.0;
    for (int i = 0; i < w->n; i++) {
        m2 += w->sig2[i];
        m4 += w->sig2[i] * w->sig2[i];
    }
    m2 /= w->n;
    m4 /= w->n;
    const double var = m4 - m2 * m2;
    double beta = var > 0.0 ? sqrt((kurtosis / 3.0 - 1.0) / var) : 0.0;
    if (!(beta * m2 <= 1.0))
        beta = m2 > 0.0 ? 1.0 / m2 : 0.0;
    const double alpha = 1.0 - beta * m2;
    for (int i = 0; i < w->n; i++)
        sigma[i] = (float)sqrt(fmax(0.0, alpha + beta * w->sig2[i]));
}

int gc_patchy_init(gc_patchy *p, int n, double dx_m, double kurtosis, double patch_length_m, uint64_t seed, char *err,
                   size_t err_len)
{
    memset(p, 0, sizeof *p);
    p->n = n;
    p->dx_m = dx_m;
    if (kurtosis <= 3.0)
        return 0; /* disabled: sigma = 1 */
    int m = 0;
    double f = 0.0;
    if (gc_patchy_check(n, dx_m, kurtosis, patch_length_m, err, err_len) != 0 ||
        patchy_weights(kurtosis, &m, &f, err, err_len) != 0)
        return -1;
    patchy_work w;
    memset(&w, 0, sizeof w);
    gc_turbbox_fftw_setup(); /* before any FFTW plan: the planner must be reentrant */
    float *sigma = fftwf_alloc_real((size_t)n);
    if (!sigma || work_alloc(&w, n, dx_m, patch_length_m) != 0) {
        fftwf_free(sigma);
        work_free(&w);
        return gc_errf(err, err_len, "patchy modulation: out of memory (%d samples)", n);
    }
    uint64_t state = seed;
    const double total = (double)m + f;
    for (int i = 0; i < m; i++)
        add_field(&w, 1.0 / total, &state);
    if (f > 0.0)
        add_field(&w, f / total, &state);
    finish_sigma(&w, kurtosis, sigma);
    work_free(&w);
    p->sigma = sigma;
    return 0;
}

void gc_patchy_free(gc_patchy *p)
{
    if (p->sigma)
        fftwf_free(p->sigma);
    p->sigma = NULL;
}

double gc_patchy_at(const gc_patchy *p, double xi_m)
{
    if (!p || !p->sigma || !isfinite(xi_m))
        return 1.0; /* disabled; a non-finite position gets the neutral value, not an undefined index */
    const double n = (double)p->n;
    double s = xi_m / p->dx_m;
    s -= n * floor(s / n);
    if (!(s >= 0.0 && s < n))
        s = 0.0; /* rounded to exactly n (or, for |xi| beyond 2^53 dx, anywhere) */
    const int i = (int)s;
    const int j = i + 1 < p->n ? i + 1 : 0;
    const double t = s - (double)i;
    return (double)p->sigma[i] + t * ((double)p->sigma[j] - (double)p->sigma[i]);
}
