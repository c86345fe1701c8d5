/* SPDX-License-Identifier: GPL-2.0-or-later */
/* The generated field against its own exact expectation and against von Karman, over seed
 * ensembles; determinism; the gc_turb life cycle and cache.
 *
 * Why the tolerances are what they are: the field is u(x) = sum_k U(k) e^{ik.x} with U = C n, so any
 * quadratic statistic of one box (the mean square, the lateral-average periodogram of a band along x,
 * the correlation at a lag along x) is a sum over independent modes of |U|^2 w(k), |U|^2 exponential
 * with mean P = (C C^T)_cc. Its expectation sum P w and its variance sum P^2 w^2 (times 2 where a
 * Hermitian pair appears twice) follow exactly from the coefficients. An ensemble mean over n seeds
 * must then lie within 4 sigma/sqrt(n) of the expectation (a false failure about once in 16,000 per
 * check). These checks test the generator (noise, Hermitian planes, FFT normalisation); test_vk.c
 * tests the coefficients against the analytic von Karman forms.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <fftw3.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "turb/gc_turb.h"
#include "turb/gc_turbbox.h"
#include "turb/gc_turbcache.h"
#include "turb/gc_turbspec.h"
#include "turb/gc_vk.h"

#define N_SEEDS 8
#define N_BANDS 7
static const double BAND_EDGES_RADPM[N_BANDS + 1] = {1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3};
#define N_LAGS 5
/* REFERENCE section 2: f(r), g(r) for L = 762 m at r = 10, 100, 500, 762, 2000 m (762 m is taken at
 * 760 m, a whole number of 5 m cells) */
static const double LAG_M[N_LAGS] = {10.0, 100.0, 500.0, 760.0, 2000.0};
static const double F_REF[N_LAGS] = {0.95629, 0.80017, 0.47083, 0.34700, 0.09080};
static const double G_REF[N_LAGS] = {0.94174, 0.73560, 0.32979, 0.19651, -0.00464};

static const gc_box_dims AIRCRAFT = {{8192, 32, 32}, {5.0, 5.0, 5.0}};

/* Exact expectation and variance of the per-box statistics, from the coefficients. */
typedef struct expect {
    double var[3], var_var[3];                     /* mean square per component and its variance */
    double band[3][N_BANDS], band_var[3][N_BANDS]; /* lateral-average one-sided band power */
    double corr[3][N_LAGS], corr_var[3][N_LAGS];   /* correlation at lag r along x */
} expect;

static void expected_stats(const gc_vk *vk, const gc_box_dims *b, expect *e)
{
    memset(e, 0, sizeof *e);
    const int n0 = b->n[0], n1 = b->n[1], n2 = b->n[2];
    const double dk1 = 2.0 * M_PI / (n0 * b->d_m[0]);
    /* the half spectrum m3 >= 0: an interior m3 stands for a mode and its partner (-k), which has
     * the same P; on the planes m3 = 0 and n2/2 both members of each pair are stored */
    for (int i = 0; i < n0; i++) {
        const int m1 = gc_turbspec_mode(i, n0);
        const double k1 = m1 * dk1;
        double cosr[N_LAGS];
        for (int l = 0; l < N_LAGS; l++)
            cosr[l] = cos(k1 * LAG_M[l]);
        int bd = -1;
        for (int q = 0; q < N_BANDS; q++)
            if (fabs(k1) >= BAND_EDGES_RADPM[q] && fabs(k1) < BAND_EDGES_RADPM[q + 1])
                bd = q;
        for (int j = 0; j < n1; j++)
            for (int k = 0; k <= n2 / 2; k++) {
                const int plane = (k == 0 || k == n2 / 2);
                const double mult = plane ? 1.0 : 2.0; /* modes this entry stands for */
                double C[3][3];
                gc_turbspec_coeff(vk, b, m1, gc_turbspec_mode(j, n1), gc_turbspec_mode(k, n2), C);
                for (int c = 0; c < 3; c++) {
                    const double P = C[c][0] * C[c][0] + C[c][1] * C[c][1] + C[c][2] * C[c][2];
                    /* over all modes: mean sum P, variance sum P^2 over pairs of (2P)^2 = 2 sum over modes P^2 */
                    e->var[c] += mult * P;
                    e->var_var[c] += 2.0 * mult * P * P;
                    for (int l = 0; l < N_LAGS; l++) {
                        e->corr[c][l] += mult * P * cosr[l];
                        e->corr_var[c][l] += 2.0 * mult * P * P * cosr[l] * cosr[l];
                    }
                    /* bands: one-sided 2P per mode with m1 > 0 (its partner has -m1); an interior entry
                     * with m1 != 0 always has exactly one member with m1 > 0 */
                    if (bd >= 0 && (plane ? m1 > 0 : m1 != 0)) {
                        e->band[c][bd] += 2.0 * P;
                        e->band_var[c][bd] += 4.0 * P * P;
                    }
                }
            }
    }
}

/* The same statistics measured on one box: the mean square in real space, and from the 1-D r2c of
 * every line along x the band powers of the lateral-average periodogram and the circular lagged
 * correlations (R(r) = sum over m1 of p(m1) cos(k1 r), exact for a periodic line). */
static void measured_stats(const gc_turbbox *b, expect *m)
{
    memset(m, 0, sizeof *m);
    const int n0 = b->dims.n[0], n1 = b->dims.n[1], n2 = b->dims.n[2];
    const double npts = (double)n0 * n1 * n2, dk1 = 2.0 * M_PI / (n0 * b->dims.d_m[0]);
    const double norm = 1.0 / ((double)n0 * n0 * n1 * n2); /* |A|^2 to mode power, lateral average */
    float *line = fftwf_alloc_real((size_t)n0);
    fftwf_complex *spec = fftwf_alloc_complex((size_t)n0 / 2 + 1);
    fftwf_plan plan = fftwf_plan_dft_r2c_1d(n0, line, spec, FFTW_ESTIMATE);
    double *cosr = malloc(sizeof(double) * N_LAGS * (size_t)(n0 / 2 + 1));
    int *band_of = malloc(sizeof(int) * (size_t)(n0 / 2 + 1));
    for (int i = 0; i <= n0 / 2; i++) {
        band_of[i] = -1;
        for (int q = 0; q < N_BANDS; q++)
            if (i > 0 && i * dk1 >= BAND_EDGES_RADPM[q] && i * dk1 < BAND_EDGES_RADPM[q + 1])
                band_of[i] = q;
        for (int l = 0; l < N_LAGS; l++)
            cosr[l * (n0 / 2 + 1) + i] = cos(i * dk1 * LAG_M[l]);
    }
    for (int c = 0; c < 3; c++)
        for (int j = 0; j < n1; j++)
            for (int k = 0; k < n2; k++) {
                double ms = 0.0;
                for (int i = 0; i < n0; i++) {
                    line[i] = gc_turbbox_at(b, c, i, j, k);
                    ms += (double)line[i] * line[i];
                }
                m->var[c] += ms / npts;
                fftwf_execute(plan);
                for (int i = 0; i <= n0 / 2; i++) {
                    const double p = norm * ((double)spec[i][0] * spec[i][0] + (double)spec[i][1] * spec[i][1]);
                    const double w = (i == 0 || i == n0 / 2) ? 1.0 : 2.0; /* +m1 and -m1 */
                    for (int l = 0; l < N_LAGS; l++)
                        m->corr[c][l] += w * p * cosr[l * (n0 / 2 + 1) + i];
                    if (band_of[i] >= 0)
                        m->band[c][band_of[i]] += 2.0 * p;
                }
            }
    free(cosr);
    free(band_of);
    fftwf_destroy_plan(plan);
    fftwf_free(line);
    fftwf_free(spec);
}

static void generate(gc_turbbox *b, const gc_vk *vk, uint64_t seed, int threads)
{
    char err[256];
    assert_int_equal(gc_turbbox_alloc(b, &AIRCRAFT, err, sizeof err), 0);
    assert_int_equal(gc_turbbox_generate(b, vk, seed, threads, NULL, err, sizeof err), 0);
}

static int check(const char *what, int c, double meas, double mean, double var, int n)
{
    const double sd = sqrt(var / n), dev = (meas - mean) / sd;
    if (fabs(dev) <= 4.0)
        return 0;
    print_error("%s (component %d): ensemble %.6g, expected %.6g, sigma of the mean %.3g: %.1f sigma\n", what, c, meas,
                mean, sd, dev);
    return 1;
}

/* Ensemble of 8 seeds of the aircraft box: variance, band spectra along x, f(r) and g(r). */
static void test_ensemble_statistics(void **state)
{
    (void)state;
    gc_vk vk;
    gc_vk_init(&vk, 1.0, 762.0);
    expect e, sum, one;
    expected_stats(&vk, &AIRCRAFT, &e);
    memset(&sum, 0, sizeof sum);
    for (int s = 0; s < N_SEEDS; s++) {
        gc_turbbox b;
        generate(&b, &vk, 1000 + (uint64_t)s, 2);
        measured_stats(&b, &one);
        gc_turbbox_free(&b);
        double *acc = (double *)&sum, *add = (double *)&one;
        for (size_t i = 0; i < sizeof sum / sizeof(double); i++)
            acc[i] += add[i] / N_SEEDS;
    }
    int failures = 0;
    static const char *const comp = "uvw";
    for (int c = 0; c < 3; c++) {
        failures += check("variance", c, sum.var[c], e.var[c], e.var_var[c], N_SEEDS);
        print_message("%c: variance %.4f (expected %.4f +- %.4f; von Karman 1)\n", comp[c], sum.var[c], e.var[c],
                      sqrt(e.var_var[c] / N_SEEDS));
        for (int bd = 0; bd < N_BANDS; bd++) {
            failures += check("band power", c, sum.band[c][bd], e.band[c][bd], e.band_var[c][bd], N_SEEDS);
            /* von Karman's power in the band, for the record (the grid holds less at high k1) */
            double vk_power = 0.0;
            const double lo = BAND_EDGES_RADPM[bd], hi = BAND_EDGES_RADPM[bd + 1];
            for (int q = 0; q < 400; q++) {
                const double k = lo * pow(hi / lo, (q + 0.5) / 400.0), dk = k * log(hi / lo) / 400.0;
                vk_power += dk * (c == 0 ? gc_vk_spectrum_u(&vk, k) : gc_vk_spectrum_vw(&vk, k));
            }
            print_message("   band %.0e..%.0e rad/m: ensemble/expected %.3f (+- %.3f), box/von Karman %.3f\n", lo, hi,
                          sum.band[c][bd] / e.band[c][bd], 4.0 * sqrt(e.band_var[c][bd] / N_SEEDS) / e.band[c][bd],
                          e.band[c][bd] / vk_power);
        }
        for (int l = 0; l < N_LAGS; l++) {
            failures += check("correlation", c, sum.corr[c][l], e.corr[c][l], e.corr_var[c][l], N_SEEDS);
            if (c < 2)
                print_message("   %s(%4.0f m) = %.4f (expected in the box %.4f; von Karman %.4f)\n", c == 0 ? "f" : "g",
                              LAG_M[l], sum.corr[c][l] / sum.var[c], e.corr[c][l] / e.var[c],
                              c == 0 ? F_REF[l] : G_REF[l]);
        }
    }
    /* The box against the analytic correlations (sigma = 1, so R_vK = f or g): R_vK(r) - R_box(r) is
     * the part of the spectrum the box cannot hold (the k = 0 cell, beyond the grid's Nyquist), sum P
     * cos(k1 r) over it, so |R_vK(r) - R_box(r)| <= 1 - R_box(0), the variance the box lacks (5.5 %
     * for u, 3.6 % for v), plus the coefficients' own 1e-3. (760 m stands in for the reference's 762 m:
     * f and g change by less than 1e-3 over 2 m.) That deficit is bounded here by fixed figures, not
     * taken from the box (which would let the tolerance grow with the box's own error): at least the
     * k = 0 cell's share, F_u(0) dk1 / 2 = L dk1 / pi = 3.72 % for u and half of it for v (F_v(0) =
     * L / pi), at most the measured 5.46 % and 3.61 % (the cell plus the lateral band limit, 1.7 % each)
     * plus 0.1 %, the coefficients' accuracy. */
    const double dk1_radpm = 2.0 * M_PI / (AIRCRAFT.n[0] * AIRCRAFT.d_m[0]);
    const double cell0_u = vk.L_m * dk1_radpm / M_PI, max_deficit[2] = {0.0556, 0.0371};
    print_message("variance deficit of the box: u %.4f (k = 0 cell %.4f), v %.4f (cell %.4f)\n", 1.0 - e.var[0],
                  cell0_u, 1.0 - e.var[1], cell0_u / 2.0);
    assert_true(1.0 - e.var[0] >= cell0_u && 1.0 - e.var[0] <= max_deficit[0]);
    assert_true(1.0 - e.var[1] >= cell0_u / 2.0 && 1.0 - e.var[1] <= max_deficit[1]);
    for (int l = 0; l < N_LAGS; l++) {
        assert_true(fabs(F_REF[l] - e.corr[0][l]) <= max_deficit[0] + 2e-3);
        assert_true(fabs(G_REF[l] - e.corr[1][l]) <= max_deficit[1] + 2e-3);
    }
    assert_int_equal(failures, 0);
}

/* Same seed, same field to the bit, whatever the thread count; another seed, another field. */
static void test_deterministic(void **state)
{
    (void)state;
    gc_vk vk;
    gc_vk_init(&vk, 2.18, 762.0);
    gc_turbbox a, b, c;
    generate(&a, &vk, 7, 1);
    generate(&b, &vk, 7, 2);
    generate(&c, &vk, 8, 2);
    for (int k = 0; k < 3; k++) {
        for (size_t i = 0; i < a.n_floats; i += (size_t)AIRCRAFT.n[2] + 2) /* every row's values */
            for (int z = 0; z < AIRCRAFT.n[2]; z++)
                assert_true(a.u[k][i + (size_t)z] == b.u[k][i + (size_t)z]);
        assert_true(memcmp(a.u[k], c.u[k], 4096) != 0);
    }
    gc_turbbox_free(&a);
    gc_turbbox_free(&b);
    gc_turbbox_free(&c);
}

static gc_turb_params turb_params(const char *cache_dir, int background)
{
    gc_turb_params p;
    memset(&p, 0, sizeof p);
    p.sigma_mps = 2.18;
    p.L_m = 762.0;
    p.dims = AIRCRAFT;
    p.seed = 3;
    p.patchy = true;
    p.patchy_kurtosis = 6.0;
    p.patch_length_m = 7620.0;
    p.span_m = 59.6;
    p.tail_arm_m = 31.0;
    snprintf(p.cache_dir, sizeof p.cache_dir, "%s", cache_dir);
    p.background = background;
    p.threads = 2;
    return p;
}

/* Fly 20 s north and return the gusts at the end and their sum of squares. */
static void fly(gc_turb *t, double g_end[6], double *w_ms)
{
    const double vel[3] = {205.8, 0.0, 0.0}, eul[3] = {0.0, 0.0, 0.0};
    *w_ms = 0.0;
    for (int k = 0; k < 10000; k++) {
        const double pos[3] = {205.8 * 0.002 * k, 0.0, -6400.0};
        gc_turb_gusts(t, pos, vel, eul, g_end);
        *w_ms += g_end[2] * g_end[2] / 10000.0;
    }
}

/* Background generation: zeros and PENDING first, then READY; the cache: written, then loaded (same
 * gusts to the bit), a corrupt file regenerated (same gusts again). */
static void test_life_cycle_and_cache(void **state)
{
    (void)state;
    char dir[] = "/tmp/gustcue-turb-XXXXXX";
    assert_non_null(mkdtemp(dir));
    char err[512];
    gc_turb_params p = turb_params(dir, 1);
    gc_turb *t = gc_turb_create(&p, err, sizeof err);
    assert_non_null(t);
    double g[6] = {1, 1, 1, 1, 1, 1}, g1[6], g2[6], g3[6], w1, w2, w3;
    const double pos[3] = {0, 0, -6400}, vel[3] = {205.8, 0, 0}, eul[3] = {0, 0, 0};
    /* generation takes ~0.4 s (seconds under ASan), this a few microseconds after create returned: it is
     * pending, and a check that allowed otherwise would pass a create that blocks until the field is there */
    assert_int_equal(gc_turb_state_now(t), GC_TURB_PENDING);
    gc_turb_gusts(t, pos, vel, eul, g);
    for (int i = 0; i < 6; i++)
        assert_true(g[i] == 0.0);
    assert_string_equal(gc_turb_status(t), "pending");
    gc_turb_wait(t);
    assert_int_equal(gc_turb_state_now(t), GC_TURB_READY);
    assert_non_null(strstr(gc_turb_status(t), "cached as"));
    fly(t, g1, &w1);
    gc_turb_destroy(t);
    assert_true(sqrt(w1) > 0.5 && sqrt(w1) < 6.0); /* sigma 2.18 m/s; one 4 km line scatters widely */

    p.background = 0;
    t = gc_turb_create(&p, err, sizeof err);
    assert_non_null(t);
    assert_non_null(strstr(gc_turb_status(t), "loaded from"));
    fly(t, g2, &w2);
    gc_turb_destroy(t);
    assert_memory_equal(g1, g2, sizeof g1);
    assert_true(w1 == w2);

    /* corrupt the cache: one byte in the data */
    gc_turbcache_key key = {{8192, 32, 32}, {5, 5, 5}, 2.18, 762.0, 3, 1};
    char path[600];
    gc_turbcache_path(dir, &key, path, sizeof path);
    FILE *f = fopen(path, "r+b");
    assert_non_null(f);
    fseek(f, 5000000, SEEK_SET);
    fputc(0x5a, f);
    fclose(f);
    t = gc_turb_create(&p, err, sizeof err);
    assert_non_null(t);
    assert_non_null(strstr(gc_turb_status(t), "checksum"));
    fly(t, g3, &w3);
    gc_turb_destroy(t);
    assert_memory_equal(g1, g3, sizeof g1);

    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Destroying while the background thread still generates cancels it promptly: the generator polls
 * the flag after filling the spectrum and before each of the three FFTs, so a destroy right after
 * create waits for the fill and at most one FFT, never the whole generation (timed here in the
 * foreground: the same box, seed and threads). */
static void test_destroy_while_pending(void **state)
{
    (void)state;
    char err[256];
    gc_turb_params p = turb_params("", 0);
    double t0 = mono_s();
    gc_turb *t = gc_turb_create(&p, err, sizeof err);
    const double full_s = mono_s() - t0;
    assert_non_null(t);
    gc_turb_destroy(t);
    p.background = 1;
    double cancel_s = 1e9; /* the best of three: this machine is shared */
    for (int n = 0; n < 3; n++) {
        t0 = mono_s();
        t = gc_turb_create(&p, err, sizeof err);
        assert_non_null(t);
        assert_int_equal(gc_turb_state_now(t), GC_TURB_PENDING);
        gc_turb_destroy(t);
        cancel_s = fmin(cancel_s, mono_s() - t0);
    }
    print_message("generation %.3f s in the foreground; create + destroy while pending %.3f s\n", full_s, cancel_s);
    assert_true(cancel_s < full_s); /* measured 0.5 - 0.8 of it (the fill is most of the work) */
}

/* The cancellation itself, deterministically: a generation whose flag is already set stops before any
 * FFT and says so. */
static void test_generate_cancelled(void **state)
{
    (void)state;
    const gc_box_dims small = {{256, 8, 8}, {5.0, 5.0, 5.0}};
    gc_vk vk;
    gc_vk_init(&vk, 1.0, 762.0);
    gc_turbbox b;
    char err[256] = "";
    assert_int_equal(gc_turbbox_alloc(&b, &small, err, sizeof err), 0);
    atomic_int cancel;
    atomic_init(&cancel, 1);
    assert_int_not_equal(gc_turbbox_generate(&b, &vk, 1, 1, &cancel, err, sizeof err), 0);
    assert_non_null(strstr(err, "cancelled"));
    atomic_store(&cancel, 0);
    assert_int_equal(gc_turbbox_generate(&b, &vk, 1, 1, &cancel, err, sizeof err), 0);
    gc_turbbox_free(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ensemble_statistics),  cmocka_unit_test(test_deterministic),
        cmocka_unit_test(test_life_cycle_and_cache), cmocka_unit_test(test_destroy_while_pending),
        cmocka_unit_test(test_generate_cancelled),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
