/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_augment: the augmentation channel, block 2's TF or a_G through SCALE 2 and HP FILT 2 to S_I2. */
#include "motion/gc_augment.h"

#include <math.h>
#include <string.h>

#include "util/gc_err.h"

gc_augment_field gc_augment_check(const gc_augment_params *p, double rate_hz, char *err, size_t err_len)
{
    const double w_max_radps = GC_FILTER_W_MAX_RADPS(rate_hz);
    if (!isfinite(p->tf_gain))
        return gc_errf(err, err_len, "%g must be finite", p->tf_gain), GC_AUGMENT_F_TF_GAIN;
    if (!(p->tf_pole_radps > 0.0 && p->tf_pole_radps <= w_max_radps))
        return gc_errf(err, err_len, "%.15g rad/s is outside (0, %g]", p->tf_pole_radps, w_max_radps),
               GC_AUGMENT_F_TF_POLE;
    if (gc_hp_check(&p->hp_z, 1, rate_hz, err, err_len) != 0)
        return GC_AUGMENT_F_HP_Z;
    return GC_AUGMENT_F_OK;
}

static const char *const FIELD_NAME[] = {"", "tf_gain", "tf_pole_radps", "hp_z"}; /* by gc_augment_field */

int gc_augment_init(gc_augment *a, const gc_augment_params *p, double dt_s, char *err, size_t err_len)
{
    memset(a, 0, sizeof *a);
    a->p = *p;
    char sub[160];
    /* a step that is not positive is refused by gc_lti_init below */
    const gc_augment_field f = dt_s > 0.0 ? gc_augment_check(p, 1.0 / dt_s, sub, sizeof sub) : GC_AUGMENT_F_OK;
    if (f != GC_AUGMENT_F_OK)
        return gc_errf(err, err_len, "augmentation %s: %s", FIELD_NAME[f], sub);
    if (gc_lti_init_order2(&a->tf, p->tf_pole_radps, 1.0, dt_s, sub, sizeof sub) != 0)
        return gc_errf(err, err_len, "augmentation tf_pole_radps: %s", sub);
    gc_lti_scale_output(&a->tf, 0, p->tf_gain); /* K/(s^2 + 2 a s + a^2) = K/(s+a)^2 */
    if (gc_washout_trans_filter(&a->hp, &p->hp_z, dt_s, sub, sizeof sub) != 0)
        return gc_errf(err, err_len, "augmentation hp_z: %s", sub);
    return 0;
}

void gc_augment_reset(gc_augment *a)
{
    gc_lti_reset(&a->tf);
    gc_lti_reset(&a->hp);
}

void gc_augment_step_accel(gc_augment *a, double a_G_mps2, double a_aug_I_mps2[3], double S_I2_m[3])
{
    double y[GC_LTI_MAX_Y];
    memset(a_aug_I_mps2, 0, 3 * sizeof(double));
    memset(S_I2_m, 0, 3 * sizeof(double));
    if (!a->p.enabled)
        return;
    a_aug_I_mps2[2] = a->p.scale * a_G_mps2;
    gc_lti_step(&a->hp, a_aug_I_mps2[2], y);
    S_I2_m[2] = y[0];
}

void gc_augment_step(gc_augment *a, double w_G_mps, double a_aug_I_mps2[3], double S_I2_m[3])
{
    double y[GC_LTI_MAX_Y] = {0.0};
    if (a->p.enabled)
        gc_lti_step(&a->tf, w_G_mps, y);
    gc_augment_step_accel(a, y[0], a_aug_I_mps2, S_I2_m);
}
