/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_washout: CW2 classical washout, six degrees of freedom (Reid & Nahon, UTIAS), the primary
 * channel of the paper's Fig. 5. Axes: see include/gustcue/gustcue.h.
 *
 * One step at dt:
 *   f_s   = (0, 0, -g) + SCALE1 (f_pilot_B - (0, 0, -g))     scale the deviation from 1 g, per axis
 *   a_I   = L_IS(beta_S) f_s + g_I                           g_I = (0, 0, g); exactly 0 in level flight
 *   S_I1  = HP_i(s) / s^2 a_I,i per axis                     HP = s^2/(s^2 + 2 zeta wn s + wn^2) [* s/(s + wb)]
 *   tilt  = (-asin(LP(s) scale_y f_y / g), asin(LP(s) scale_x f_x / g)), rate limited   LP = wn^2/(s^2 + ...)
 *   beta_HP = HProt_i(s) / s [T(beta_S) SCALE1 omega_B]_i    HProt = s^2/(s^2 + 2 zeta wn s + wn^2)
 *   beta_S = beta_HP + (tilt_phi, tilt_theta, 0)
 * Order within a step: tilt and rotation first; the Euler-rate transform T uses the previous step's
 * beta_S, L_IS this step's, so tilt coordination cancels the low-passed specific force with no lag.
 * Both use the washout's own beta_S (never the limited command), so the primary channel does not
 * depend on anything downstream.
 * A sustained deviation df on an axis with wb = 0 leaves the offset scale * df / wn^2; with wb > 0, none.
 */
#ifndef GC_WASHOUT_H
#define GC_WASHOUT_H

#include <stddef.h>

#include "motion/gc_lti.h"
#include "motion/gc_washout_params.h"

typedef struct gc_washout {
    gc_washout_params p;
    double dt_s;
    gc_lti trans[3];      /* per axis: outputs position, velocity, high-passed acceleration */
    gc_lti rot[3];        /* per axis: output 1 is the high-passed angle */
    gc_lti tilt[2];       /* x, y: output 0 is the low-passed scaled specific force, m/s^2 */
    double tilt_rad[2];   /* rate-limited tilt: phi (from f_y), theta (from f_x), rad */
    double S_I1_m[3];     /* last position command, m */
    double beta_S_rad[3]; /* last attitude command, rad */
} gc_washout;

/* Builds the filters for the sample time dt_s. Returns 0, or -1 with a message naming the filter. */
int gc_washout_init(gc_washout *w, const gc_washout_params *p, double dt_s, char *err, size_t err_len);

/* Zeroes every state: the command returns to neutral. */
void gc_washout_reset(gc_washout *w);

/* One step with the specific force f_B (m/s^2) and body rates omega_B (rad/s) at the pilot reference
 * point. Writes the primary position command S_I1 (m) and the attitude command beta_S (rad). */
void gc_washout_step(gc_washout *w, const double f_B_mps2[3], const double omega_B_radps[3], double S_I1_m[3],
                     double beta_S_rad[3]);

/* Builds the translational high-pass-and-double-integration filter of one axis (order 2 when
 * wb_radps == 0, else 3): outputs position, velocity, high-passed acceleration. Shared with the
 * augmentation channel's HP FILT 2. */
int gc_washout_trans_filter(gc_lti *f, const gc_hp_params *hp, double dt_s, char *err, size_t err_len);

#endif
