/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_lti: single-input linear filters of order <= 3, discretised by the bilinear (Tustin) transform
 * with pre-warping, in their physical state coordinates.
 *
 * The continuous system xdot = A x + B u, y = C x + D u is integrated by the trapezoidal rule with the
 * step h = tan(w0 dt / 2) / w0 in place of dt / 2, i.e. s = (w0 / tan(w0 dt / 2)) (z - 1)/(z + 1):
 *     (I - h A) x_k = (I + h A) x_{k-1} + h B (u_{k-1} + u_k),   y_k = C x_k + D u_k.
 * The discrete frequency response at w is the continuous one at w' = w0 tan(w dt / 2) / tan(w0 dt / 2),
 * exact at the pre-warp frequency w0 (no phase lag is added). Sample semantics: between samples the
 * input is taken as linear, so a step between two samples acts as a step half a sample earlier.
 * Because the states are the physical ones (position, velocity, ...), several outputs of one chain
 * (position, velocity and acceleration of a washout axis) come from one realisation, with no separate
 * integrators that could drift or wind up.
 */
#ifndef GC_LTI_H
#define GC_LTI_H

#include <stddef.h>

#define GC_LTI_MAX_N 3 /* states */
#define GC_LTI_MAX_Y 3 /* outputs */

typedef struct gc_lti {
    int n, ny;
    double M[GC_LTI_MAX_N][GC_LTI_MAX_N]; /* (I - hA)^-1 (I + hA) */
    double N[GC_LTI_MAX_N];               /* (I - hA)^-1 h B */
    double C[GC_LTI_MAX_Y][GC_LTI_MAX_N];
    double D[GC_LTI_MAX_Y];
    double x[GC_LTI_MAX_N]; /* state */
    double u_prev;          /* previous input sample */
} gc_lti;

/* Continuous companion-form filters, all with physical states and outputs documented per function.
 * Every function returns 0, or -1 with a message when the parameters are not finite and positive
 * where they must be or the pre-warped step is not valid (w0 dt >= pi). dt_s is the sample time, s. */

/* Second order: states (x, xdot) of  xddot + 2 zeta wn xdot + wn^2 x = u.
 * Outputs: y0 = x (TF 1/(s^2 + 2 zeta wn s + wn^2)), y1 = xdot (s/(...)), y2 = xddot (s^2/(...)).
 * So for an acceleration input, y2 is the high-passed acceleration and y0, y1 its double and single
 * integrals; for a rate input, y1 is the high-passed angle. Pre-warped at wn. */
int gc_lti_init_order2(gc_lti *f, double wn_radps, double zeta, double dt_s, char *err, size_t err_len);

/* Third order: states (y, ydot, yddot) of (s + wb)(s^2 + 2 zeta wn s + wn^2) y = u.
 * Outputs: y0 = ydot (TF s/((s + wb)(s^2 + 2 zeta wn s + wn^2))), y1 = yddot (s^2/(...)),
 * y2 = ydddot (s^3/(...)): for an acceleration input, the position, velocity and high-passed
 * acceleration of the third-order high-pass s^2/(s^2 + 2 zeta wn s + wn^2) * s/(s + wb). Pre-warped at wn. */
int gc_lti_init_order3(gc_lti *f, double wn_radps, double zeta, double wb_radps, double dt_s, char *err,
                       size_t err_len);

/* Zeroes the state and the remembered input. */
void gc_lti_reset(gc_lti *f);

/* One sample: input u, outputs y[0..ny-1]. */
void gc_lti_step(gc_lti *f, double u, double y[GC_LTI_MAX_Y]);

/* Scales output row i by k (to turn x into, e.g., K x). */
void gc_lti_scale_output(gc_lti *f, int i, double k);

#endif
