/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_augment_params: the parameters of the augmentation channel (gc_augment) and their one check, apart
 * from its filters' state so that a configuration loader can hold and check them without the filter code. */
#ifndef GC_AUGMENT_PARAMS_H
#define GC_AUGMENT_PARAMS_H

#include <stdbool.h>
#include <stddef.h>

#include "motion/gc_washout_params.h"

typedef struct gc_augment_params {
    bool enabled;
    double tf_gain;       /* K of K/(s+a)^2, 1/s^3 (DC gain K/a^2 in (m/s^2)/(m/s)) */
    double tf_pole_radps; /* a, rad/s (double pole) */
    double scale;         /* SCALE 2, - */
    gc_hp_params hp_z;    /* HP FILT 2, heave */
} gc_augment_params;

/* The field gc_augment_check finds at fault. */
typedef enum gc_augment_field {
    GC_AUGMENT_F_OK = 0,
    GC_AUGMENT_F_TF_GAIN,
    GC_AUGMENT_F_TF_POLE,
    GC_AUGMENT_F_HP_Z
} gc_augment_field;

/* Checks the channel at the motion rate rate_hz: a finite tf_gain, tf_pole_radps in (0, w_max] and
 * hp_z by gc_hp_check (w_max: GC_FILTER_W_MAX_RADPS). Returns GC_AUGMENT_F_OK (0), or the first field
 * at fault with a message about it in err. Checked whether enabled or not. */
gc_augment_field gc_augment_check(const gc_augment_params *p, double rate_hz, char *err, size_t err_len);

#endif
