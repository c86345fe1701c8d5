/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_washout: the CW2 classical washout's translational, tilt and rotational channels (S_I1, beta_S). */
#include "motion/gc_washout.h"

#include <math.h>
#include <string.h>

#include "util/gc_err.h"
#include "util/gc_math.h"
#include "gustcue/gustcue.h"

int gc_washout_trans_filter(gc_lti *f, const gc_hp_params *hp, double dt_s, char *err, size_t err_len)
{
    if (hp->wb_radps == 0.0)
        return gc_lti_init_order2(f, hp->wn_radps, hp->zeta, dt_s, err, err_len);
    return gc_lti_init_order3(f, hp->wn_radps, hp->zeta, hp->wb_radps, dt_s, err, err_len);
}

int gc_hp_check(const gc_hp_params *hp, int with_wb, double rate_hz, char *err, size_t err_len)
{
    const double w_max_radps = GC_FILTER_W_MAX_RADPS(rate_hz);
    const double wb = with_wb ? hp->wb_radps : 0.0;
    if (!(hp->wn_radps > 0.0 && hp->wn_radps <= w_max_radps))
        return gc_errf(err, err_len, "wn = %g rad/s must be in (0, %g] (a tenth of Nyquist at %g Hz)", hp->wn_radps,
                       w_max_radps, rate_hz);
    if (!(hp->zeta > 0.0 && hp->zeta <= 5.0))
        return gc_errf(err, err_len, "zeta = %g must be in (0, 5]", hp->zeta);
    if (!(wb >= 0.0 && wb <= w_max_radps))
        return gc_errf(err, err_len, "wb = %g rad/s must be 0 (second order) or in (0, %g]", wb, w_max_radps);
    return 0;
}

gc_washout_field gc_washout_check(const gc_washout_params *p, double rate_hz, char *err, size_t err_len)
{
    for (int i = 0; i < 3; i++)
        if (gc_hp_check(&p->hp_trans[i], 1, rate_hz, err, err_len) != 0)
            return (gc_washout_field)(GC_WASHOUT_F_HP_X + i);
    for (int i = 0; i < 3; i++)
        if (gc_hp_check(&p->hp_rot[i], 0, rate_hz, err, err_len) != 0)
            return (gc_washout_field)(GC_WASHOUT_F_HP_P + i);
    if (gc_hp_check(&p->tilt_lp, 0, rate_hz, err, err_len) != 0)
        return GC_WASHOUT_F_TILT_LP;
    if (!(p->tilt_rate_limit_radps > 0.0))
        return gc_errf(err, err_len, "%g rad/s must be positive", p->tilt_rate_limit_radps), GC_WASHOUT_F_TILT_RATE;
    return GC_WASHOUT_F_OK;
}

static const char *const FIELD_NAME[] = {
    "", "hp_x", "hp_y", "hp_z", "hp_p", "hp_q", "hp_r", "tilt_lp", "tilt_rate_limit_radps"}; /* by gc_washout_field */

int gc_washout_init(gc_washout *w, const gc_washout_params *p, double dt_s, char *err, size_t err_len)
{
    static const char *const axis[3] = {"x", "y", "z"};
    static const char *const rot[3] = {"p", "q", "r"};
    char sub[160];
    memset(w, 0, sizeof *w);
    /* a step that is not positive is refused by gc_lti_init below */
    if (dt_s > 0.0) {
        const gc_washout_field f = gc_washout_check(p, 1.0 / dt_s, sub, sizeof sub);
        if (f != GC_WASHOUT_F_OK)
            return gc_errf(err, err_len, "washout %s: %s", FIELD_NAME[f], sub);
    }
    w->p = *p;
    w->dt_s = dt_s;
    for (int i = 0; i < 3; i++) {
        if (gc_washout_trans_filter(&w->trans[i], &p->hp_trans[i], dt_s, sub, sizeof sub) != 0)
            return gc_errf(err, err_len, "washout hp_%s: %s", axis[i], sub);
        if (gc_lti_init_order2(&w->rot[i], p->hp_rot[i].wn_radps, p->hp_rot[i].zeta, dt_s, sub, sizeof sub) != 0)
            return gc_errf(err, err_len, "washout hp_%s: %s", rot[i], sub);
    }
    for (int i = 0; i < 2; i++) {
        if (gc_lti_init_order2(&w->tilt[i], p->tilt_lp.wn_radps, p->tilt_lp.zeta, dt_s, sub, sizeof sub) != 0)
            return gc_errf(err, err_len, "washout tilt_lp: %s", sub);
        gc_lti_scale_output(&w->tilt[i], 0, p->tilt_lp.wn_radps * p->tilt_lp.wn_radps); /* wn^2 x: unit DC gain */
    }
    return 0;
}

void gc_washout_reset(gc_washout *w)
{
    for (int i = 0; i < 3; i++) {
        gc_lti_reset(&w->trans[i]);
        gc_lti_reset(&w->rot[i]);
    }
    for (int i = 0; i < 2; i++) {
        gc_lti_reset(&w->tilt[i]);
        w->tilt_rad[i] = 0.0;
    }
    memset(w->S_I1_m, 0, sizeof w->S_I1_m);
    memset(w->beta_S_rad, 0, sizeof w->beta_S_rad);
}

/* Tilt-coordination angle for a low-passed specific force, rad (asin argument clamped to +-1). */
static double tilt_angle(double f_lp_mps2)
{
    return asin(gc_clamp(f_lp_mps2 / GUSTCUE_G_MPS2, -1.0, 1.0));
}

void gc_washout_step(gc_washout *w, const double f_B_mps2[3], const double omega_B_radps[3], double S_I1_m[3],
                     double beta_S_rad[3])
{
    const double g = GUSTCUE_G_MPS2;
    const double *k = w->p.scale;
    double y[GC_LTI_MAX_Y];

    /* Scaled inputs: SCALE 1 on the deviation of f from 1 g. */
    const double f_s[3] = {k[0] * f_B_mps2[0], k[1] * f_B_mps2[1], -g + k[2] * (f_B_mps2[2] + g)};
    const double w_s[3] = {k[3] * omega_B_radps[0], k[4] * omega_B_radps[1], k[5] * omega_B_radps[2]};

    /* Tilt coordination: low-pass of the scaled f_x, f_y, asin, rate limit. */
    const double max_step_rad = w->p.tilt_rate_limit_radps * w->dt_s;
    gc_lti_step(&w->tilt[0], f_s[0], y);
    const double theta_target_rad = tilt_angle(y[0]);
    gc_lti_step(&w->tilt[1], f_s[1], y);
    const double phi_target_rad = -tilt_angle(y[0]);
    w->tilt_rad[0] += gc_clamp(phi_target_rad - w->tilt_rad[0], -max_step_rad, max_step_rad);
    w->tilt_rad[1] += gc_clamp(theta_target_rad - w->tilt_rad[1], -max_step_rad, max_step_rad);

    /* Rotational: Euler-rate transform at the previous attitude, high-pass, 1/s. */
    double rates[3], beta_hp[3];
    gc_euler_rates(w->beta_S_rad, w_s, rates);
    for (int i = 0; i < 3; i++) {
        gc_lti_step(&w->rot[i], rates[i], y);
        beta_hp[i] = y[1];
    }
    w->beta_S_rad[0] = beta_hp[0] + w->tilt_rad[0];
    w->beta_S_rad[1] = beta_hp[1] + w->tilt_rad[1];
    w->beta_S_rad[2] = beta_hp[2];

    /* Translational: L_IS at this step's attitude (so the tilt's gravity component cancels the
     * low-passed specific force without a one-step lag), + g_I, HP FILT 1 and 1/s^2. */
    double L_IS[3][3], a_I[3];
    gc_rot321(w->beta_S_rad, L_IS);
    gc_mat3_mul_vec(L_IS, f_s, a_I);
    a_I[2] += g;
    for (int i = 0; i < 3; i++) {
        gc_lti_step(&w->trans[i], a_I[i], y);
        w->S_I1_m[i] = y[0];
    }

    memcpy(S_I1_m, w->S_I1_m, sizeof w->S_I1_m);
    memcpy(beta_S_rad, w->beta_S_rad, sizeof w->beta_S_rad);
}
