/* gc_augment_params: the parameters of the augmentation channel (gc_augment), apart from its filters'
 * state so that a configuration loader can hold them without the filter code. */
#ifndef GC_AUGMENT_PARAMS_H
#define GC_AUGMENT_PARAMS_H

#include <stdbool.h>

#include "motion/gc_washout_params.h"

typedef struct gc_augment_params {
    bool enabled;
    double tf_gain;       /* K of K/(s+a)^2, 1/s^3 (DC gain K/a^2 in (m/s^2)/(m/s)) */
    double tf_pole_radps; /* a, rad/s (double pole) */
    double scale;         /* SCALE 2, - */
    gc_hp_params hp_z;    /* HP FILT 2, heave */
} gc_augment_params;

#endif
