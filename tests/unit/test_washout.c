/* SPDX-License-Identifier: GPL-2.0-or-later */
/* CW2 washout and augmentation channels against their continuous transfer functions.
 *
 * The running gc_washout / gc_augment are driven with a small sinusoid on one input; the response is
 * fitted as in test_lti.c (60 s settling, >= 20 s of whole periods). Small-signal transfer functions of
 * the chain (k = SCALE 1 of the axis, LP the tilt low-pass, HP the axis high-pass):
 *   surge  S_x/f_x     = k (1 - LP) HP_x/s^2   (tilt coordination cancels the low-passed part through
 *   sway   S_y/f_y     = k (1 - LP) HP_y/s^2    L_IS: a_I = k f - g theta, theta = LP k f / g)
 *   heave  S_z/f_z     = k HP_z/s^2
 *   roll, pitch, yaw   beta_i/omega_i = k_i s/(s^2 + 2 zeta wn s + wn^2)
 *   tilt   theta/f_x   = k_x LP / g,  phi/f_y = -k_y LP / g
 *   augmentation a_aug/w_G = SCALE2 K/(s+a)^2,  S_I2/w_G = SCALE2 K/(s+a)^2 HP2_z/s^2
 * The amplitudes keep the tilt below 3.1 mrad, so asin and L_IS are linear to 5e-6 and the tilt rate
 * stays far below its limit. L_IS uses this step's attitude, so the cancellation has no lag (with a
 * one-step lag the surge gain error at low frequency would be dt w_tilt/(2 zeta) = 2e-3). The warping
 * (< 2.6e-4) leaves the errors far inside the required 1 % and 1 deg, and the test holds every channel
 * to the warping's own bound (4e-4, 0.01 deg), which the lag would exceed.
 */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "motion/gc_augment.h"
#include "gc_testutil.h"
#include "motion/gc_washout.h"
#include "gustcue/gustcue.h"
#include "util/gc_math.h"

#define DT_S (1.0 / 500.0)
#define G    GUSTCUE_G_MPS2

/* The shipped plugin.conf set (TU Delft classical washout) with a distinct damping on two filters so a
 * swapped parameter shows. */
static gc_washout_params params(void)
{
    gc_washout_params p = {
        .scale = {0.6, 0.6, 0.5, 0.6, 0.6, 0.6},
        .hp_trans = {{0.8, 1.0, 0.0}, {1.0, 0.7, 0.0}, {1.0, 1.0, 0.2}},
        .hp_rot = {{1.0, 1.0, 0.0}, {0.8, 0.9, 0.0}, {1.0, 1.0, 0.0}},
        .tilt_lp = {2.0, 1.0, 0.0},
        .tilt_rate_limit_radps = 3.0 * M_PI / 180.0,
    };
    return p;
}

static gc_augment_params aug_params(void)
{
    gc_augment_params a = {
        .enabled = true, .tf_gain = 65.0, .tf_pole_radps = 10.0, .scale = 0.5, .hp_z = {1.0, 1.0, 0.2}};
    return a;
}

enum { IN_FX, IN_FY, IN_FZ, IN_P, IN_Q, IN_R, IN_WG };
enum { OUT_SX, OUT_SY, OUT_SZ, OUT_PHI, OUT_THETA, OUT_PSI, OUT_AAUG, OUT_S2, N_OUT };

/* Runs washout + augmentation with amp*sin(w t) on one input; fits every output. */
static void measure(int input, double amp, double w_radps, double complex H[N_OUT])
{
    gc_washout wo;
    gc_augment au;
    char err[160];
    const gc_washout_params p = params();
    const gc_augment_params a = aug_params();
    assert_int_equal(gc_washout_init(&wo, &p, DT_S, err, sizeof err), 0);
    assert_int_equal(gc_augment_init(&au, &a, DT_S, err, sizeof err), 0);
    const double period_s = 2.0 * M_PI / w_radps;
    const long n_settle = lround(60.0 / DT_S);
    const long n_meas = lround(ceil(20.0 / period_s) * period_s / DT_S);
    sine_fit fit[N_OUT];
    memset(fit, 0, sizeof fit);
    for (long k = 0; k < n_settle + n_meas; k++) {
        const double t = (double)k * DT_S, u = amp * sin(w_radps * t);
        double f[3] = {0.0, 0.0, -G}, om[3] = {0.0, 0.0, 0.0}, wg = 0.0;
        if (input <= IN_FZ)
            f[input] += u;
        else if (input <= IN_R)
            om[input - IN_P] = u;
        else
            wg = u;
        double S1[3], beta[3], aaug[3], S2[3];
        gc_washout_step(&wo, f, om, S1, beta);
        gc_augment_step(&au, wg, aaug, S2);
        const double y[N_OUT] = {S1[0], S1[1], S1[2], beta[0], beta[1], beta[2], aaug[2], S2[2]};
        if (k >= n_settle)
            for (int i = 0; i < N_OUT; i++)
                sine_fit_add(&fit[i], w_radps, t, y[i] / amp);
    }
    for (int i = 0; i < N_OUT; i++)
        H[i] = sine_fit_result(&fit[i]);
}

typedef struct channel {
    const char *name;
    int input, output;
    double amp;
} channel;

/* The expected small-signal response of a channel at s. */
static double complex expected(const channel *c, double complex s)
{
    const gc_washout_params p = params();
    const gc_augment_params a = aug_params();
    const double complex lp = p.tilt_lp.wn_radps * p.tilt_lp.wn_radps / den2(s, p.tilt_lp.wn_radps, p.tilt_lp.zeta);
    const double complex tf = a.scale * a.tf_gain / ((s + a.tf_pole_radps) * (s + a.tf_pole_radps));
    switch (c->output) {
    case OUT_SX:
    case OUT_SY:
    case OUT_SZ: {
        const gc_hp_params *h = &p.hp_trans[c->output];
        const double complex hp = hp_trans(s, h->wn_radps, h->zeta, h->wb_radps) / (s * s);
        return p.scale[c->input] * hp * (c->output == OUT_SZ ? 1.0 : 1.0 - lp);
    }
    case OUT_PHI:
    case OUT_THETA:
    case OUT_PSI:
        if (c->input == IN_FX)
            return p.scale[0] * lp / G;
        if (c->input == IN_FY)
            return -p.scale[1] * lp / G;
        {
            const gc_hp_params *h = &p.hp_rot[c->output - OUT_PHI];
            return p.scale[c->input] * s / den2(s, h->wn_radps, h->zeta);
        }
    case OUT_AAUG:
        return tf;
    default:
        return tf * hp_trans(s, a.hp_z.wn_radps, a.hp_z.zeta, a.hp_z.wb_radps) / (s * s);
    }
}

static void test_channels_frequency_response(void **state)
{
    (void)state;
    static const channel ch[] = {
        {"surge S_x/f_x", IN_FX, OUT_SX, 0.05},     {"sway S_y/f_y", IN_FY, OUT_SY, 0.05},
        {"heave S_z/f_z", IN_FZ, OUT_SZ, 0.5},      {"roll phi/p", IN_P, OUT_PHI, 0.05},
        {"pitch theta/q", IN_Q, OUT_THETA, 0.05},   {"yaw psi/r", IN_R, OUT_PSI, 0.05},
        {"tilt theta/f_x", IN_FX, OUT_THETA, 0.05}, {"tilt phi/f_y", IN_FY, OUT_PHI, 0.05},
        {"aug a_G/w_G", IN_WG, OUT_AAUG, 1.0},      {"aug S_I2/w_G", IN_WG, OUT_S2, 1.0},
    };
    const int n_ch = (int)(sizeof ch / sizeof ch[0]);
    double worst_g[16] = {0}, worst_p[16] = {0};
    int failures = 0;
    for (int i = 0; i < 12; i++) {
        const double w = OMCT_W_RADPS[i];
        double complex H[7][N_OUT];
        for (int in = IN_FX; in <= IN_WG; in++) {
            double amp = 0.0;
            for (int c = 0; c < n_ch; c++)
                if (ch[c].input == in)
                    amp = ch[c].amp;
            measure(in, amp, w, H[in]);
        }
        for (int c = 0; c < n_ch; c++) {
            const double complex m = H[ch[c].input][ch[c].output], e = expected(&ch[c], I * w);
            const double ge = gain_error(m, e), pe = phase_error_deg(m, e);
            worst_g[c] = fmax(worst_g[c], ge);
            worst_p[c] = fmax(worst_p[c], pe);
            if (ge > 0.01 || pe > 1.0) {
                print_error("%s at %.3f rad/s: gain %.6g expect %.6g, phase %.3f expect %.3f deg\n", ch[c].name, w,
                            cabs(m), cabs(e), carg(m) * 180 / M_PI, carg(e) * 180 / M_PI);
                failures++;
            }
        }
    }
    for (int c = 0; c < n_ch; c++)
        print_message("%-16s worst gain error %.2e, worst phase error %.4f deg (12 OMCT frequencies)\n", ch[c].name,
                      worst_g[c], worst_p[c]);
    assert_int_equal(failures, 0);
    /* The 1 % / 1 deg requirement above cannot see a one-step lag in L_IS (2e-3). The error theory can:
     * the discretisation's warping is below 2.6e-4 in gain (measured up to 2.4e-4), and its frequency
     * shift (w dt)^2/12 <= 8.4e-5 moves a phase of slope <= 2 rad per unit ln w by <= 1.7e-4 rad, 0.01 deg
     * (measured up to 0.0033 deg). So every channel within 4e-4 (1.5x the warping bound, 5x below the
     * lag) and 0.01 deg. */
    for (int c = 0; c < n_ch; c++) {
        if (!(worst_g[c] <= 4e-4 && worst_p[c] <= 0.01))
            fail_msg("%s: gain error %.2e or phase error %.4f deg beyond the discretisation's 4e-4 / 0.01 deg",
                     ch[c].name, worst_g[c], worst_p[c]);
    }
}

/* Cross-talk: an input on one channel must leave the unrelated outputs at exactly zero (e.g. the
 * augmentation never feeds the primary channel; heave never tilts). */
static void test_no_cross_feed(void **state)
{
    (void)state;
    double complex H[N_OUT];
    measure(IN_WG, 1.0, 1.0, H);
    for (int o = OUT_SX; o <= OUT_PSI; o++)
        assert_true(cabs(H[o]) == 0.0);
    measure(IN_FZ, 0.5, 1.0, H);
    assert_true(cabs(H[OUT_AAUG]) == 0.0 && cabs(H[OUT_S2]) == 0.0);
    assert_true(cabs(H[OUT_PHI]) == 0.0 && cabs(H[OUT_THETA]) == 0.0 && cabs(H[OUT_PSI]) == 0.0);
}

/* Steady level flight leaves everything exactly at neutral, for any scale and filter order. */
static void test_level_flight_is_neutral(void **state)
{
    (void)state;
    const double scales[4] = {0.0, 0.3, 1.0, 2.0};
    for (int si = 0; si < 4; si++)
        for (int order = 0; order < 2; order++) {
            gc_washout_params p = params();
            for (int i = 0; i < 6; i++)
                p.scale[i] = scales[si];
            for (int i = 0; i < 3; i++)
                p.hp_trans[i].wb_radps = order ? 0.3 : 0.0;
            gc_washout wo;
            char err[160];
            assert_int_equal(gc_washout_init(&wo, &p, DT_S, err, sizeof err), 0);
            const double f[3] = {0.0, 0.0, -G}, om[3] = {0.0, 0.0, 0.0};
            double S1[3], beta[3];
            for (int k = 0; k < 50000; k++) {
                gc_washout_step(&wo, f, om, S1, beta);
                for (int i = 0; i < 3; i++) {
                    assert_true(S1[i] == 0.0);
                    assert_true(beta[i] == 0.0);
                }
            }
        }
}

/* A sustained change df of f_z leaves scale*df/wn^2 with the second-order HP and returns to 0 with wb:
 * closed forms k df (1 - e^-wt (1 + wt))/wn^2 (zeta 1) and the order-3 one of test_lti.c. */
static void test_heave_step_closed_form(void **state)
{
    (void)state;
    const double df = -1.0, k = 0.5, wn = 1.0, wb = 0.2; /* m/s^2, -, rad/s, rad/s */
    for (int order3 = 0; order3 < 2; order3++) {
        gc_washout_params p = params();
        p.hp_trans[2].wb_radps = order3 ? wb : 0.0;
        gc_washout wo;
        char err[160];
        assert_int_equal(gc_washout_init(&wo, &p, DT_S, err, sizeof err), 0);
        const double f[3] = {0.0, 0.0, -G + df}, om[3] = {0.0, 0.0, 0.0};
        const double A = 1.0 / ((wn - wb) * (wn - wb)), C = 1.0 / (wb - wn);
        double S1[3], beta[3], worst = 0.0;
        for (long i = 0; i < 200 * 500; i++) {
            gc_washout_step(&wo, f, om, S1, beta);
            const double t = (double)i * DT_S + 0.5 * DT_S;
            const double x = order3 ? A * exp(-wb * t) - A * exp(-wn * t) + C * t * exp(-wn * t)
                                    : (1.0 - exp(-wn * t) * (1.0 + wn * t)) / (wn * wn);
            worst = fmax(worst, fabs(S1[2] - k * df * x));
        }
        print_message("heave step (%s): worst error %.2e m, final %.6f m (theory %.6f)\n",
                      order3 ? "wb 0.2" : "2nd order", worst, S1[2], order3 ? 0.0 : k * df / (wn * wn));
        assert_true(worst < 1e-5);
        assert_true(fabs(S1[2] - (order3 ? 0.0 : k * df / (wn * wn))) < 1e-6);
    }
}

/* Roll step: phi = k P t e^-wt (zeta 1) for a step P of p. */
static void test_roll_step_closed_form(void **state)
{
    (void)state;
    gc_washout_params p = params();
    gc_washout wo;
    char err[160];
    assert_int_equal(gc_washout_init(&wo, &p, DT_S, err, sizeof err), 0);
    const double P = 0.05, k = p.scale[3], wn = p.hp_rot[0].wn_radps; /* rad/s, -, rad/s */
    const double f[3] = {0.0, 0.0, -G}, om[3] = {P, 0.0, 0.0};
    double S1[3], beta[3], worst = 0.0;
    for (long i = 0; i < 20 * 500; i++) {
        gc_washout_step(&wo, f, om, S1, beta);
        const double t = (double)i * DT_S + 0.5 * DT_S;
        worst = fmax(worst, fabs(beta[0] - k * P * t * exp(-wn * t)));
    }
    /* the Euler-rate transform is exactly the identity for pure roll at theta = 0 */
    assert_true(worst < 1e-7);
}

/* A large sustained f_x: the tilt rises at exactly the rate limit (3 deg/s) until it nears asin(k f/g). */
static void test_tilt_rate_limit(void **state)
{
    (void)state;
    gc_washout_params p = params();
    gc_washout wo;
    char err[160];
    assert_int_equal(gc_washout_init(&wo, &p, DT_S, err, sizeof err), 0);
    const double fx = 3.0; /* m/s^2: tilt target asin(0.6*3/g) = 10.6 deg */
    const double f[3] = {fx, 0.0, -G}, om[3] = {0.0, 0.0, 0.0};
    const double step_rad = p.tilt_rate_limit_radps * DT_S;
    double S1[3], beta[3], prev = 0.0, max_step = 0.0;
    int at_limit = 0;
    for (long i = 0; i < 10 * 500; i++) {
        gc_washout_step(&wo, f, om, S1, beta);
        const double d = beta[1] - prev;
        max_step = fmax(max_step, fabs(d));
        if (fabs(d - step_rad) < 1e-15)
            at_limit++;
        prev = beta[1];
    }
    const double target = asin(p.scale[0] * fx / G);
    print_message("tilt: %d of 5000 steps at the rate limit, final %.4f deg (target %.4f)\n", at_limit,
                  beta[1] * 180 / M_PI, target * 180 / M_PI);
    assert_true(max_step <= step_rad * (1.0 + 1e-12));
    assert_true(at_limit > 1500); /* 10.6 deg at 3 deg/s: about 3.5 s of the 10 s at the limit */
    assert_true(fabs(beta[1] - target) < 1e-6);
}

static void test_augment_disabled_is_zero(void **state)
{
    (void)state;
    gc_augment_params a = aug_params();
    a.enabled = false;
    gc_augment au;
    char err[160];
    assert_int_equal(gc_augment_init(&au, &a, DT_S, err, sizeof err), 0);
    double aaug[3], S2[3];
    for (int k = 0; k < 1000; k++) {
        gc_augment_step(&au, 3.0 * sin(0.01 * k), aaug, S2);
        for (int i = 0; i < 3; i++)
            assert_true(aaug[i] == 0.0 && S2[i] == 0.0);
    }
}

/* The sign: a steady downdraft (w_G > 0) gives a downward (z > 0) augmentation acceleration of
 * SCALE2 K/a^2 = 0.5 * 0.65 m/s^2 per m/s, and the aug TF step matches (K/a^2)(1 - e^-at (1 + at)). */
static void test_augment_sign_and_step(void **state)
{
    (void)state;
    const gc_augment_params a = aug_params();
    gc_augment au;
    char err[160];
    assert_int_equal(gc_augment_init(&au, &a, DT_S, err, sizeof err), 0);
    double aaug[3], S2[3], worst = 0.0;
    const double dc = a.scale * a.tf_gain / (a.tf_pole_radps * a.tf_pole_radps);
    for (long i = 0; i < 5 * 500; i++) {
        gc_augment_step(&au, 1.0, aaug, S2);
        const double t = (double)i * DT_S + 0.5 * DT_S, at = a.tf_pole_radps * t;
        worst = fmax(worst, fabs(aaug[2] - dc * (1.0 - exp(-at) * (1.0 + at))));
    }
    assert_true(dc > 0.0 && fabs(dc - 0.325) < 1e-12);
    assert_true(worst < 1e-4 * dc); /* (a dt)^2/12 = 3e-5 relative at a = 10 rad/s */
    assert_true(aaug[2] > 0.0);
}

/* The rotational channel's Euler-rate transform (gc_euler_rates, at the previous attitude) against its
 * inverse written out here: body rates from Euler rates, p = phidot - psidot sin(theta), q = thetadot
 * cos(phi) + psidot sin(phi) cos(theta), r = -thetadot sin(phi) + psidot cos(phi) cos(theta). The
 * frequency responses excite one axis at a time from a level cabin, where sin(phi) ~ 0 hides a wrong
 * cross term. Random attitudes within +-60 deg, rates within +-1 rad/s: round-off ~1e-15 (tan and
 * 1/cos at 60 deg are 1.7 and 2), tolerance 1e-13. */
static void test_euler_rates_inverse(void **state)
{
    (void)state;
    uint64_t seed = 0xe1e1ULL;
    for (int n = 0; n < 1000; n++) {
        double e[3], ed[3], w[3], got[3];
        for (int i = 0; i < 3; i++) {
            e[i] = (test_uniform(&seed) - 0.5) * (120.0 * M_PI / 180.0);
            ed[i] = 2.0 * test_uniform(&seed) - 1.0;
        }
        const double sf = sin(e[0]), cf = cos(e[0]), st = sin(e[1]), ct = cos(e[1]);
        w[0] = ed[0] - ed[2] * st;
        w[1] = ed[1] * cf + ed[2] * sf * ct;
        w[2] = -ed[1] * sf + ed[2] * cf * ct;
        gc_euler_rates(e, w, got);
        for (int i = 0; i < 3; i++)
            if (!(fabs(got[i] - ed[i]) < 1e-13))
                fail_msg("attitude (%g, %g, %g) rad: Euler rate %d %.17g, expected %.17g", e[0], e[1], e[2], i, got[i],
                         ed[i]);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_channels_frequency_response), cmocka_unit_test(test_no_cross_feed),
        cmocka_unit_test(test_level_flight_is_neutral),     cmocka_unit_test(test_heave_step_closed_form),
        cmocka_unit_test(test_roll_step_closed_form),       cmocka_unit_test(test_tilt_rate_limit),
        cmocka_unit_test(test_euler_rates_inverse),         cmocka_unit_test(test_augment_disabled_is_zero),
        cmocka_unit_test(test_augment_sign_and_step),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
