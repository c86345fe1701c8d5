/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_lti: the discrete filter blocks against their continuous transfer functions.
 *
 * Method: drive the running filter with a unit sinusoid, let the transient die (60 s: the slowest pole
 * here is wb = 0.2 rad/s, e^-12 = 6e-6), then least-squares fit a sin + b cos + c over a whole number of
 * periods (>= 20 s). The bilinear map with pre-warp at wn moves a frequency w to
 * w' = wn tan(w dt/2)/tan(wn dt/2): |w'/w - 1| < (w dt)^2/12 = 8.4e-5 at 15.85 rad/s and 500 Hz, so a
 * response whose log-slope is at most 3 has a gain error below 2.6e-4 and no phase lag of its own.
 * The tolerances below (1e-3 relative, 0.05 deg) leave room for that and for the fit.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "motion/gc_lti.h"
#include "gc_testutil.h"

#define RATE_HZ 500.0
#define DT_S    (1.0 / RATE_HZ)

/* Measures outputs 0..2 of f at w, into H[3]. f is reset first. */
static void measure(gc_lti *f, double w_radps, double dt_s, double complex H[3])
{
    const double period_s = 2.0 * M_PI / w_radps;
    const double settle_s = 60.0;
    const double n_periods = ceil(20.0 / period_s);
    const long n_settle = lround(settle_s / dt_s), n_meas = lround(n_periods * period_s / dt_s);
    sine_fit fit[3];
    memset(fit, 0, sizeof fit);
    gc_lti_reset(f);
    double y[GC_LTI_MAX_Y];
    for (long k = 0; k < n_settle + n_meas; k++) {
        const double t = (double)k * dt_s;
        gc_lti_step(f, sin(w_radps * t), y);
        if (k >= n_settle)
            for (int i = 0; i < f->ny; i++)
                sine_fit_add(&fit[i], w_radps, t, y[i]);
    }
    for (int i = 0; i < f->ny; i++)
        H[i] = sine_fit_result(&fit[i]);
}

static void check_close(double complex meas, double complex expect, double gain_tol, double phase_tol_deg,
                        const char *what, double w, double *worst_gain, double *worst_phase)
{
    const double ge = gain_error(meas, expect), pe = phase_error_deg(meas, expect);
    if (ge > *worst_gain)
        *worst_gain = ge;
    if (pe > *worst_phase)
        *worst_phase = pe;
    if (ge > gain_tol || pe > phase_tol_deg) {
        print_error("%s at %.3f rad/s: gain %.6g (expect %.6g, err %.2e), phase %.4f deg (expect %.4f)\n", what, w,
                    cabs(meas), cabs(expect), ge, carg(meas) * 180 / M_PI, carg(expect) * 180 / M_PI);
        fail();
    }
}

static void test_order2_frequency_response(void **state)
{
    (void)state;
    const double wn = 0.8, zeta = 0.7;
    gc_lti f;
    char err[128];
    assert_int_equal(gc_lti_init_order2(&f, wn, zeta, DT_S, err, sizeof err), 0);
    double wg = 0, wp = 0;
    for (int i = 0; i < 12; i++) {
        const double w = OMCT_W_RADPS[i];
        const double complex s = I * w, d = den2(s, wn, zeta);
        double complex H[3];
        measure(&f, w, DT_S, H);
        check_close(H[0], 1.0 / d, 1e-3, 0.05, "order2 x", w, &wg, &wp);
        check_close(H[1], s / d, 1e-3, 0.05, "order2 xdot", w, &wg, &wp);
        check_close(H[2], s * s / d, 1e-3, 0.05, "order2 xddot", w, &wg, &wp);
    }
    print_message("order 2: worst gain error %.2e, worst phase error %.4f deg\n", wg, wp);
}

static void test_order3_frequency_response(void **state)
{
    (void)state;
    const double wn = 1.0, zeta = 1.0, wb = 0.2;
    gc_lti f;
    char err[128];
    assert_int_equal(gc_lti_init_order3(&f, wn, zeta, wb, DT_S, err, sizeof err), 0);
    double wg = 0, wp = 0;
    for (int i = 0; i < 12; i++) {
        const double w = OMCT_W_RADPS[i];
        const double complex s = I * w, d = den2(s, wn, zeta) * (s + wb);
        double complex H[3];
        measure(&f, w, DT_S, H);
        check_close(H[0], s / d, 1e-3, 0.05, "order3 position", w, &wg, &wp);
        check_close(H[1], s * s / d, 1e-3, 0.05, "order3 velocity", w, &wg, &wp);
        check_close(H[2], s * s * s / d, 1e-3, 0.05, "order3 acceleration", w, &wg, &wp);
    }
    print_message("order 3: worst gain error %.2e, worst phase error %.4f deg\n", wg, wp);
}

/* The corner: |s^2/den2| at w = wn is exactly 1/(2 zeta) and the phase exactly 90 deg. At 100 Hz with
 * wn = 30 rad/s (wn dt/2 = 0.15) a missing or wrong pre-warp would move the corner by 0.75 % (the bug
 * REFERENCE section 4 reports moved it by 25 %); with the right one the discrete response at wn is the
 * continuous one to round-off, so 1e-5 is tight but safe (the fit over >= 20 s is good to 1e-8). */
static void test_corner_prewarped(void **state)
{
    (void)state;
    const double rates_hz[3] = {500.0, 100.0, 60.0}, wns[3] = {1.0, 30.0, 5.0};
    for (int r = 0; r < 3; r++) {
        const double dt = 1.0 / rates_hz[r], wn = wns[r], zeta = 1.0;
        gc_lti f;
        char err[128];
        assert_int_equal(gc_lti_init_order2(&f, wn, zeta, dt, err, sizeof err), 0);
        double complex H[3];
        measure(&f, wn, dt, H);
        assert_true(fabs(cabs(H[2]) - 0.5) < 1e-5);
        assert_true(fabs(carg(H[2]) * 180 / M_PI - 90.0) < 1e-3);
        /* half an octave away the response is off only by the warping, < (w dt)^2/12 relative */
        measure(&f, 2.0 * wn, dt, H);
        const double complex s = I * 2.0 * wn;
        const double warp = pow(2.0 * wn * dt, 2) / 12.0 * 2.0;
        assert_true(gain_error(H[2], s * s / den2(s, wn, zeta)) < warp + 1e-6);
    }
}

/* Step responses against closed forms. A step applied at sample 0 (u_-1 = 0, u_0 = 1) is, for the
 * trapezoidal rule, a ramp over the first interval: the continuous step at t = -dt/2 to O(dt^2). The
 * remaining error is the trapezoid's, about (w dt)^2/12 = 3e-7 relative for w = 1 rad/s; 1e-5 of the
 * peak is a safe bound. */
static void test_step_closed_forms(void **state)
{
    (void)state;
    gc_lti f2, f3;
    char err[128];
    const double wn = 1.0, wb = 0.2;
    assert_int_equal(gc_lti_init_order2(&f2, wn, 1.0, DT_S, err, sizeof err), 0);
    assert_int_equal(gc_lti_init_order3(&f3, wn, 1.0, wb, DT_S, err, sizeof err), 0);
    /* order 2, zeta 1: x(t) = (1 - e^-wt (1 + wt))/w^2; order 3 position (the heave washout):
     * 1/((s+b)(s+a)^2) impulse = A e^-bt - A e^-at + C t e^-at, A = 1/(a-b)^2, C = 1/(b-a). */
    const double A = 1.0 / ((wn - wb) * (wn - wb)), C = 1.0 / (wb - wn);
    double worst2 = 0, worst3 = 0;
    double y[GC_LTI_MAX_Y];
    for (long k = 0; k < 30 * 500; k++) {
        const double t = (double)k * DT_S + 0.5 * DT_S;
        gc_lti_step(&f2, 1.0, y);
        const double x2 = (1.0 - exp(-wn * t) * (1.0 + wn * t)) / (wn * wn);
        worst2 = fmax(worst2, fabs(y[0] - x2));
        gc_lti_step(&f3, 1.0, y);
        const double x3 = A * exp(-wb * t) - A * exp(-wn * t) + C * t * exp(-wn * t);
        worst3 = fmax(worst3, fabs(y[0] - x3));
    }
    print_message("step: worst |error| order 2 %.2e (peak 1), order 3 %.2e (peak ~0.6)\n", worst2, worst3);
    assert_true(worst2 < 1e-5);
    assert_true(worst3 < 1e-5);
}

static void test_rejects_bad_parameters(void **state)
{
    (void)state;
    gc_lti f;
    char err[128];
    assert_int_equal(gc_lti_init_order2(&f, 0.0, 1.0, DT_S, err, sizeof err), -1);
    assert_non_null(strstr(err, "natural frequency"));
    assert_int_equal(gc_lti_init_order2(&f, 1.0, 0.0, DT_S, err, sizeof err), -1);
    assert_int_equal(gc_lti_init_order2(&f, NAN, 1.0, DT_S, err, sizeof err), -1);
    assert_int_equal(gc_lti_init_order2(&f, 2000.0, 1.0, DT_S, err, sizeof err), -1); /* beyond pi/dt */
    assert_non_null(strstr(err, "pre-warp"));
    assert_int_equal(gc_lti_init_order3(&f, 1.0, 1.0, 0.0, DT_S, err, sizeof err), -1);
    assert_int_equal(gc_lti_init_order2(&f, 1.0, 1.0, 0.0, err, sizeof err), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_order2_frequency_response), cmocka_unit_test(test_order3_frequency_response),
        cmocka_unit_test(test_corner_prewarped),          cmocka_unit_test(test_step_closed_forms),
        cmocka_unit_test(test_rejects_bad_parameters),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
