/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_patchy: the slow modulation sigma(xi) of patchy turbulence.
 *
 * Deterministic checks (mean square, determinism, interpolation, validation) and statistical ones
 * (kurtosis, spectrum kept). The statistical tolerances come from the seed-to-seed scatter, measured
 * once with more seeds than the test runs (numbers in each test's comment); the seeds here are fixed,
 * so the test is deterministic, and the tolerances are 4 or more standard deviations wide.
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

#include "turb/gc_patchy.h"
#include "gc_testutil.h"

/* n unit Gaussian samples (Box-Muller on the test PRNG, both outputs used). */
static void gauss_fill(float *x, int n, uint64_t *rng)
{
    for (int i = 0; i < n; i += 2) {
        const double r = sqrt(-2.0 * log(1.0 - test_uniform(rng))), a = 2.0 * M_PI * test_uniform(rng);
        x[i] = (float)(r * cos(a));
        if (i + 1 < n)
            x[i + 1] = (float)(r * sin(a));
    }
}

static void init_ok(gc_patchy *p, int n, double dx_m, double kurtosis, double ls_m, uint64_t seed)
{
    char err[256] = "";
    if (gc_patchy_init(p, n, dx_m, kurtosis, ls_m, seed, err, sizeof err) != 0) {
        print_error("gc_patchy_init(n %d, dx %g, K %g, L_s %g): %s\n", n, dx_m, kurtosis, ls_m, err);
        fail();
    }
    assert_non_null(p->sigma);
}

/* Moments of the stored sigma, in double. */
static void sigma_moments(const gc_patchy *p, double *m2, double *m4)
{
    double s2 = 0.0, s4 = 0.0;
    for (int i = 0; i < p->n; i++) {
        const double s = p->sigma[i], q = s * s;
        s2 += q;
        s4 += q * q;
    }
    *m2 = s2 / p->n;
    *m4 = s4 / p->n;
}

/* ---- E[sigma^2] = 1 over the period ----
 * Each stored float carries a relative rounding error <= 2^-24 (6e-8), so sigma^2 <= 1.2e-7 each; the
 * mean is within 1.2e-7 of 1 even if every error had the same sign (they do not: ~1e-10 is typical),
 * and the double accumulation adds n 1e-16. Tolerance 1e-6. */
static void test_mean_square_is_one(void **state)
{
    (void)state;
    const double ks[] = {3.3, 4.5, 5.0, 6.0, 7.0, 8.5, 9.0};
    const int ns[] = {4096, 1001, 64};
    double worst = 0.0;
    for (size_t a = 0; a < sizeof ns / sizeof ns[0]; a++)
        for (size_t b = 0; b < sizeof ks / sizeof ks[0]; b++) {
            gc_patchy p;
            init_ok(&p, ns[a], 5.0, ks[b], ns[a] * 5.0 / 4.0, 17 + b);
            double m2, m4;
            sigma_moments(&p, &m2, &m4);
            worst = fmax(worst, fabs(m2 - 1.0));
            for (int i = 0; i < p.n; i++)
                assert_true(p.sigma[i] >= 0.0f && isfinite(p.sigma[i]));
            gc_patchy_free(&p);
        }
    print_message("mean of sigma^2 over the period: worst |E - 1| = %.1e\n", worst);
    assert_true(worst < 1e-6);
}

/* ---- determinism ---- */
static void test_deterministic_per_seed(void **state)
{
    (void)state;
    gc_patchy a, b, c;
    init_ok(&a, 8192, 5.0, 6.0, 7620.0, 7);
    init_ok(&b, 8192, 5.0, 6.0, 7620.0, 7);
    init_ok(&c, 8192, 5.0, 6.0, 7620.0, 8);
    assert_memory_equal(a.sigma, b.sigma, 8192 * sizeof(float));
    double d2 = 0.0;
    for (int i = 0; i < 8192; i++)
        d2 += (double)(a.sigma[i] - c.sigma[i]) * (a.sigma[i] - c.sigma[i]);
    const double rms = sqrt(d2 / 8192);
    print_message("seeds 7 and 8: rms difference of sigma %.3f\n", rms);
    assert_true(rms > 0.1); /* independent fields: E[(s1 - s2)^2] = 2 (1 - E[sigma]^2) = 0.43 for K = 6 */
    gc_patchy_free(&a);
    gc_patchy_free(&b);
    gc_patchy_free(&c);
}

/* ---- the weights: kurtosis K = 3 E[sigma^4] / E[sigma^2]^2 on many short patches ----
 * L_s = 25 m on 2^18 points at 5 m is 52,000 patch lengths: the seed-to-seed scatter of K measured
 * with 16 seeds is 0.07 % (K = 3.3) rising to 0.96 % (K = 9) relative. Two seeds, mean within 3 %
 * (>= 4.4 standard deviations of the mean). This separates the weight formulas: the integer cases
 * r = 1/m (K = 3.3 (m = 20), 4.5, 5 (1/r = 2.9999999999999996), 6, 9) and the fractional ones (7: m = 1,
 * f = 0.268; 8.5: m = 1, f = 0.0455), whose neighbours with f = 0 would give K = 9 (6 % and 29 % off).
 * sigma alone: the z factor of w = sigma z only adds noise (its kurtosis is exactly 3). */
static void test_kurtosis_weights(void **state)
{
    (void)state;
    const double ks[] = {3.3, 4.5, 5.0, 6.0, 7.0, 8.5, 9.0};
    for (size_t b = 0; b < sizeof ks / sizeof ks[0]; b++) {
        double sum = 0.0;
        for (int s = 0; s < 2; s++) {
            gc_patchy p;
            init_ok(&p, 1 << 18, 5.0, ks[b], 25.0, 100 + 10 * b + s);
            double m2, m4;
            sigma_moments(&p, &m2, &m4);
            sum += 3.0 * m4 / (m2 * m2);
            gc_patchy_free(&p);
        }
        const double k_meas = sum / 2;
        print_message("target K %.2f: sigma-only K %.4f (2 seeds, L_s = 25 m)\n", ks[b], k_meas);
        assert_true(fabs(k_meas / ks[b] - 1.0) < 0.03);
    }
}

/* ---- kurtosis of w = sigma z over a long box (the plugin's kind of parameters) ----
 * n = 2^20 at 5 m (5243 km), L_s = 7620 m (10 L at 21,000 ft): ~690 patch lengths. The scatter of K
 * from seed to seed, measured with 20 seeds: sd 0.13 (K = 4.5), 0.30 (6), 0.65 (8.5), means 4.51, 6.05,
 * 8.65 (unbiased within their errors). Here 4 seeds each: every one within 4 sd, and the mean within
 * 2 sd (4 sd of a 4-seed mean). (600 s runs at 400 kt see only 123 km: K 5.1 +- 1.4 in REFERENCE.) */
static void test_kurtosis_long_box(void **state)
{
    (void)state;
    const int n = 1 << 20;
    const double ks[] = {4.5, 6.0, 8.5}, sd[] = {0.13, 0.30, 0.65};
    float *z = malloc((size_t)n * sizeof *z);
    assert_non_null(z);
    for (int b = 0; b < 3; b++) {
        double sum = 0.0;
        for (int s = 0; s < 4; s++) {
            gc_patchy p;
            init_ok(&p, n, 5.0, ks[b], 7620.0, 1000 + 10 * b + s);
            uint64_t rng = 5000 + 10 * b + s;
            gauss_fill(z, n, &rng);
            double w2 = 0.0, w4 = 0.0;
            for (int i = 0; i < n; i++) {
                const double w = (double)p.sigma[i] * z[i], q = w * w;
                w2 += q;
                w4 += q * q;
            }
            const double k = (double)n * w4 / (w2 * w2);
            print_message("target K %.1f seed %d: K of sigma z = %.3f\n", ks[b], s, k);
            assert_true(fabs(k - ks[b]) < 4 * sd[b]);
            sum += k;
            double m2, m4;
            sigma_moments(&p, &m2, &m4);
            assert_true(fabs(m2 - 1.0) < 1e-6);
            gc_patchy_free(&p);
        }
        print_message("target K %.1f: mean of 4 seeds %.3f (tolerance +-%.2f)\n", ks[b], sum / 4, 2 * sd[b]);
        assert_true(fabs(sum / 4 - ks[b]) < 2 * sd[b]);
    }
    free(z);
}

/* ---- the spectrum is kept ----
 * z: a periodic first-order (exponential correlation, L = 762 m) Gaussian process, made by FFT;
 * w = sigma z with L_s = 7620 m. Band-averaged periodograms of w and z, summed over seeds; their ratio
 * in 6 bands from 1e-4 to 0.3 rad/m (2^18 points at 5 m: 188 to 41,700 bins per band and seed). The
 * expected ratio is 1 + O((L/L_s)^2) (REFERENCE: within 3.5 %). The scatter of the ratio, measured
 * with 128 seeds: per seed 0.066 (K = 6) and 0.094 (K = 9) in the lowest band, less above; with 24
 * seeds that is <= 1.9 %, and the test prints its own estimate. Tolerance 5 %. */
enum { SPEC_BANDS = 6 };
static const double BAND_EDGES[SPEC_BANDS + 1] = {1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3};

typedef struct spec_work {
    int n;
    double dx_m;
    float *x, *z;
    fftwf_complex *X;
    fftwf_plan fwd, inv;
} spec_work;

static void spec_work_init(spec_work *s, int n, double dx_m)
{
    s->n = n;
    s->dx_m = dx_m;
    s->x = fftwf_alloc_real((size_t)n);
    s->z = fftwf_alloc_real((size_t)n);
    s->X = fftwf_alloc_complex((size_t)n / 2 + 1);
    assert_true(s->x && s->z && s->X);
    s->fwd = fftwf_plan_dft_r2c_1d(n, s->x, s->X, FFTW_ESTIMATE);
    s->inv = fftwf_plan_dft_c2r_1d(n, s->X, s->x, FFTW_ESTIMATE);
}

static void spec_work_free(spec_work *s)
{
    fftwf_destroy_plan(s->fwd);
    fftwf_destroy_plan(s->inv);
    fftwf_free(s->x);
    fftwf_free(s->z);
    fftwf_free(s->X);
}

/* z = white noise filtered by 1/sqrt(1 + (k L)^2) in amplitude (spectrum 1/(1 + (k L)^2)). */
static void make_z(spec_work *s, double L_m, uint64_t seed)
{
    uint64_t rng = seed;
    gauss_fill(s->x, s->n, &rng);
    fftwf_execute(s->fwd);
    const double dk = 2 * M_PI / (s->n * s->dx_m);
    for (int m = 0; m <= s->n / 2; m++) {
        const double a = 1.0 / sqrt(1.0 + (m * dk * L_m) * (m * dk * L_m)) / s->n;
        s->X[m][0] = (float)(s->X[m][0] * a);
        s->X[m][1] = (float)(s->X[m][1] * a);
    }
    fftwf_execute(s->inv);
    memcpy(s->z, s->x, (size_t)s->n * sizeof(float));
}

/* Band sums of the periodogram of s->x (which the transform leaves intact: r2c does not destroy). */
static void band_power(spec_work *s, double P[SPEC_BANDS])
{
    fftwf_execute(s->fwd);
    const double dk = 2 * M_PI / (s->n * s->dx_m);
    for (int b = 0; b < SPEC_BANDS; b++)
        P[b] = 0.0;
    int b = 0;
    for (int m = 1; m <= s->n / 2; m++) {
        const double k = m * dk;
        while (b < SPEC_BANDS && k >= BAND_EDGES[b + 1])
            b++;
        if (b == SPEC_BANDS)
            break;
        if (k >= BAND_EDGES[b])
            P[b] += (double)s->X[m][0] * s->X[m][0] + (double)s->X[m][1] * s->X[m][1];
    }
}

static void spectrum_kept(spec_work *s, double kurtosis, int seeds)
{
    double Pw[SPEC_BANDS] = {0}, Pz[SPEC_BANDS] = {0}, r1[SPEC_BANDS] = {0}, r2[SPEC_BANDS] = {0};
    for (int q = 0; q < seeds; q++) {
        gc_patchy p;
        init_ok(&p, s->n, s->dx_m, kurtosis, 7620.0, 300 + q);
        make_z(s, 762.0, 900 + q);
        double pz[SPEC_BANDS], pw[SPEC_BANDS];
        band_power(s, pz);
        for (int i = 0; i < s->n; i++)
            s->x[i] = p.sigma[i] * s->z[i];
        band_power(s, pw);
        for (int b = 0; b < SPEC_BANDS; b++) {
            Pw[b] += pw[b];
            Pz[b] += pz[b];
            r1[b] += pw[b] / pz[b];
            r2[b] += (pw[b] / pz[b]) * (pw[b] / pz[b]);
        }
        gc_patchy_free(&p);
    }
    print_message("spectrum of sigma z / spectrum of z, K = %.0f, L_s = 7620 m, L = 762 m, %d seeds:\n", kurtosis,
                  seeds);
    for (int b = 0; b < SPEC_BANDS; b++) {
        const double ratio = Pw[b] / Pz[b], mean = r1[b] / seeds;
        const double scatter = sqrt(fmax(r2[b] / seeds - mean * mean, 0.0) / seeds);
        print_message("  %.0e..%.0e rad/m: %.4f (ensemble scatter %.4f)\n", BAND_EDGES[b], BAND_EDGES[b + 1], ratio,
                      scatter);
        assert_true(fabs(ratio - 1.0) < 0.05);
        assert_true(scatter < 0.025); /* the design assumption behind the 5 % */
    }
}

static void test_spectrum_kept(void **state)
{
    (void)state;
    spec_work s;
    spec_work_init(&s, 1 << 18, 5.0);
    spectrum_kept(&s, 6.0, 24);
    spectrum_kept(&s, 9.0, 24);
    spec_work_free(&s);
}

/* ---- gc_patchy_at: periodic linear interpolation ---- */
static void test_at_interpolation(void **state)
{
    (void)state;
    gc_patchy p;
    init_ok(&p, 16, 2.0, 6.0, 8.0, 3); /* period 32 m */
    const float *s = p.sigma;
    for (int i = 0; i < 16; i++) {
        assert_true(gc_patchy_at(&p, 2.0 * i) == (double)s[i]);
        const double mid = 0.5 * ((double)s[i] + s[(i + 1) % 16]);
        assert_true(fabs(gc_patchy_at(&p, 2.0 * i + 1.0) - mid) < 1e-12);
        const double q = (double)s[i] + 0.25 * ((double)s[(i + 1) % 16] - s[i]);
        assert_true(fabs(gc_patchy_at(&p, 2.0 * i + 0.5) - q) < 1e-12);
    }
    /* wrap: 31 m lies between sample 15 and sample 0 (= 32 m); -1 m is the same point */
    const double wrap = 0.5 * ((double)s[15] + s[0]);
    assert_true(fabs(gc_patchy_at(&p, 31.0) - wrap) < 1e-12);
    assert_true(fabs(gc_patchy_at(&p, -1.0) - wrap) < 1e-12);
    assert_true(fabs(gc_patchy_at(&p, 32.0) - s[0]) < 1e-12);
    uint64_t rng = 1;
    for (int t = 0; t < 1000; t++) {
        const double x = 32.0 * test_uniform(&rng);
        const double v = gc_patchy_at(&p, x);
        /* whole periods away: s = x/dx loses ~1e-15 relative, so 1e-12 covers 3 periods, 1e-6 a million */
        assert_true(fabs(gc_patchy_at(&p, x + 3 * 32.0) - v) < 1e-12);
        assert_true(fabs(gc_patchy_at(&p, x - 3 * 32.0) - v) < 1e-12);
        assert_true(fabs(gc_patchy_at(&p, x + 1e6 * 32.0) - v) < 1e-6);
    }
    /* absurdly far away: any sample value, but a defined one (no index outside the array) */
    const double far = gc_patchy_at(&p, 1e300), far_neg = gc_patchy_at(&p, -1e300);
    assert_true(isfinite(far) && isfinite(far_neg));
    /* neutral values */
    assert_true(gc_patchy_at(NULL, 5.0) == 1.0);
    assert_true(gc_patchy_at(&p, NAN) == 1.0);
    gc_patchy_free(&p);
    assert_null(p.sigma);
    assert_true(gc_patchy_at(&p, 5.0) == 1.0);
    gc_patchy_free(&p); /* twice is harmless */
}

/* ---- disabled and rejected parameters ---- */
static void test_disabled(void **state)
{
    (void)state;
    const double off[] = {3.0, 2.5, -1.0, -INFINITY};
    for (size_t i = 0; i < sizeof off / sizeof off[0]; i++) {
        gc_patchy p;
        char err[128] = "";
        /* the patch length is not looked at when the modulation is off */
        assert_int_equal(gc_patchy_init(&p, 1024, 5.0, off[i], 0.0, 1, err, sizeof err), 0);
        assert_null(p.sigma);
        assert_true(gc_patchy_at(&p, 123.0) == 1.0);
        gc_patchy_free(&p);
    }
    gc_patchy zeroed; /* as a calloc'ed owner holds it before init */
    memset(&zeroed, 0, sizeof zeroed);
    gc_patchy_free(&zeroed);
}

static void test_rejects_bad_parameters(void **state)
{
    (void)state;
    const struct {
        int n;
        double dx_m, kurtosis, ls_m;
        const char *needle;
    } bad[] = {
        {1024, 5.0, 9.5, 1000.0, "outside (3, 9]"},
        {1024, 5.0, NAN, 1000.0, "outside (3, 9]"},
        {1024, 5.0, INFINITY, 1000.0, "outside (3, 9]"},
        {1024, 5.0, 3.001, 1000.0, "too close to 3"},
        {1024, 5.0, 6.0, 0.0, "patch length 0 m must be positive"},
        {1024, 5.0, 6.0, -100.0, "must be positive"},
        {1024, 5.0, 6.0, NAN, "must be positive"},
        {1024, 5.0, 6.0, 2560.5, "does not fit twice in the box length 5120 m"},
        {1024, 0.0, 6.0, 1000.0, "spacing 0 m must be positive"},
        {1024, NAN, 6.0, 1000.0, "spacing"},
        {2, 5.0, 6.0, 2.0, "at least 4"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        gc_patchy p;
        char err[256] = "";
        assert_int_equal(gc_patchy_init(&p, bad[i].n, bad[i].dx_m, bad[i].kurtosis, bad[i].ls_m, 1, err, sizeof err),
                         -1);
        if (!strstr(err, bad[i].needle)) {
            print_error("case %zu: message \"%s\" lacks \"%s\"\n", i, err, bad[i].needle);
            fail();
        }
        assert_null(p.sigma);
        gc_patchy_free(&p);
        if (i == 3 || i == 7)
            print_message("e.g.: %s\n", err);
    }
    /* the limits themselves are accepted: K = 9, L_s = n dx / 2, K = 3 (1 + 2/999) (999 fields) */
    gc_patchy p;
    init_ok(&p, 1024, 5.0, 9.0, 2560.0, 1);
    gc_patchy_free(&p);
    init_ok(&p, 64, 5.0, 3.0 * (1.0 + 2.0 / 999.0), 100.0, 1);
    gc_patchy_free(&p);
    /* err may be NULL */
    assert_int_equal(gc_patchy_init(&p, 1024, 5.0, 10.0, 1000.0, 1, NULL, 0), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mean_square_is_one), cmocka_unit_test(test_deterministic_per_seed),
        cmocka_unit_test(test_kurtosis_weights),   cmocka_unit_test(test_kurtosis_long_box),
        cmocka_unit_test(test_spectrum_kept),      cmocka_unit_test(test_at_interpolation),
        cmocka_unit_test(test_disabled),           cmocka_unit_test(test_rejects_bad_parameters),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
