/* gc_washout_params: the parameters of the washout block (gc_washout) and the high-pass filter parameters
 * it shares with the augmentation channel, apart from the filters' state so that a configuration loader
 * can hold them without the filter code. */
#ifndef GC_WASHOUT_PARAMS_H
#define GC_WASHOUT_PARAMS_H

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

#endif
