/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_augment: the motion-augmentation channel of the paper (Fig. 4 block 2 and Fig. 5 lower path),
 * heave only, reduced-order flight equations:
 *   a_G    = TF(s) w_G,  TF(s) = K / (s + a)^2      (gust w_G in F_B, downdraft > 0, m/s; a_G m/s^2)
 *   a_aug  = (0, 0, SCALE 2 * a_G)                  F_I, m/s^2 (heave augmentation)
 *   S_I2   = HP FILT 2(s) / s^2 a_aug               m (x and y stay exactly 0)
 * With the gust convention of gustcue.h the paper's -65/(s+10)^2 is K = +65 (1/s^3), a = 10 rad/s:
 * a downdraft accelerates the cockpit downwards, DC gain K/a^2 = +0.65 (m/s^2)/(m/s).
 */
#ifndef GC_AUGMENT_H
#define GC_AUGMENT_H

#include <stdbool.h>
#include <stddef.h>

#include "motion/gc_lti.h"
#include "motion/gc_augment_params.h"
#include "motion/gc_washout.h"

typedef struct gc_augment {
    gc_augment_params p;
    gc_lti tf; /* output 0 scaled to K x: a_G */
    gc_lti hp; /* output 0: heave position */
} gc_augment;

int gc_augment_init(gc_augment *a, const gc_augment_params *p, double dt_s, char *err, size_t err_len);
void gc_augment_reset(gc_augment *a);

/* One step with the gust input w_G (m/s) through the reduced-order TF. Writes a_aug_I (after SCALE 2,
 * before HP FILT 2, m/s^2) and S_I2 (m). When disabled, both are exactly 0 and no filter runs. */
void gc_augment_step(gc_augment *a, double w_G_mps, double a_aug_I_mps2[3], double S_I2_m[3]);

/* The same with a_G (cockpit heave acceleration, m/s^2) from full-order block-2 flight equations
 * instead of the TF: SCALE 2, HP FILT 2 and 1/s^2 as above. */
void gc_augment_step_accel(gc_augment *a, double a_G_mps2, double a_aug_I_mps2[3], double S_I2_m[3]);

#endif
