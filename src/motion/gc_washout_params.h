/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_washout_params: the parameters of the washout block (gc_washout), the filter parameters it shares
 * with the augmentation channel, and their one check, apart from the filters' state so that a
 * configuration loader can hold and check them without the filter code. */
#ifndef GC_WASHOUT_PARAMS_H
#define GC_WASHOUT_PARAMS_H

#include <stddef.h>

typedef struct gc_hp_params {
    double wn_radps; /* natural frequency, rad/s */
    double zeta;     /* damping ratio, - */
    double wb_radps; /* first-order break, rad/s; 0 = pure second order (translational only) */
} gc_hp_params;

typedef struct gc_washout_params {
    double scale[6];              /* SCALE 1 for f_x, f_y, f_z, p, q, r, - */
    gc_hp_params hp_trans[3];     /* HP FILT 1 for x, y, z */
    gc_hp_params hp_rot[3];       /* rotational high-pass for roll, pitch, yaw (wb unused) */
    gc_hp_params tilt_lp;         /* tilt-coordination low-pass (wb unused) */
    double tilt_rate_limit_radps; /* largest tilt-coordination rate, rad/s */
} gc_washout_params;

/* The largest filter frequency at the motion rate rate_hz: a tenth of the Nyquist frequency, rad/s. */
#define GC_FILTER_W_MAX_RADPS(rate_hz) (0.1 * 3.14159265358979323846 * (rate_hz))

/* A filter at the motion rate rate_hz: wn in (0, w_max], zeta in (0, 5], and with with_wb a break wb
 * of 0 (second order) or in (0, w_max]; w_max = GC_FILTER_W_MAX_RADPS(rate_hz). Returns 0, or -1 with
 * a message naming the number at fault. */
int gc_hp_check(const gc_hp_params *hp, int with_wb, double rate_hz, char *err, size_t err_len);

/* The field gc_washout_check finds at fault. */
typedef enum gc_washout_field {
    GC_WASHOUT_F_OK = 0,
    GC_WASHOUT_F_HP_X,
    GC_WASHOUT_F_HP_Y,
    GC_WASHOUT_F_HP_Z, /* hp_trans[0..2] */
    GC_WASHOUT_F_HP_P,
    GC_WASHOUT_F_HP_Q,
    GC_WASHOUT_F_HP_R, /* hp_rot[0..2] */
    GC_WASHOUT_F_TILT_LP,
    GC_WASHOUT_F_TILT_RATE
} gc_washout_field;

/* Checks the filters at the motion rate rate_hz (gc_hp_check; the rotational ones and the tilt
 * low-pass have no break) and a positive tilt rate limit. Returns GC_WASHOUT_F_OK (0), or the first
 * field at fault with a message about it in err. The scales are not limited here. */
gc_washout_field gc_washout_check(const gc_washout_params *p, double rate_hz, char *err, size_t err_len);

#endif
