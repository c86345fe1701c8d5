/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_flythrough: the aircraft flying through the frozen field: gusts at the c.g. and gust gradients.
 *
 * Box frame: origin at the aircraft's c.g. position when it entered the field (the first frame, or a
 * RESET), x along its ground track then (horizontal), y to the right, z down; the field is periodic in
 * all three directions. A point at pos_I (NED, m) is at x_box = Rz(track)^T (pos_I - pos_entry); the
 * aircraft's heading, path and turns move it through the box in all three directions.
 *
 * Velocities: interpolated in the box (Catmull-Rom cubic along each axis, 64 points per probe: C1,
 * exact for quadratics; its spectral loss is measured by tests and documented in the README), times
 * the patchy modulation sigma(x_box), rotated to F_I then to F_B with the aircraft's attitude.
 * Gradients (rigid-body convention, REFERENCE section 1): from probes at the wing tips (0, +-span/2, 0)
 * and the tail (-tail_arm, 0, 0) in F_B,
 *   p_G = +dw/dy = (w_right - w_left) / span,  q_G = -dw/dx = -(w_cg - w_tail) / tail_arm,
 *   r_G = +dv/dx = (v_cg - v_tail) / tail_arm,   (w, v: body-axis gust components at the probes).
 */
#ifndef GC_FLYTHROUGH_H
#define GC_FLYTHROUGH_H

#include "turb/gc_patchy.h"
#include "turb/gc_turbbox.h"

typedef struct gc_flythrough {
    const gc_turbbox *box;   /* not owned */
    const gc_patchy *patchy; /* not owned; NULL = no modulation */
    double span_m, tail_arm_m;
    double entry_pos_I_m[3];
    double entry_track_rad;
    int entered;
} gc_flythrough;

void gc_flythrough_init(gc_flythrough *f, const gc_turbbox *box, const gc_patchy *patchy, double span_m,
                        double tail_arm_m);

/* Sets the entry point and track (track from vel_I; north when the horizontal speed is below 1 m/s). */
void gc_flythrough_enter(gc_flythrough *f, const double pos_I_m[3], const double vel_I_mps[3]);

/* Interpolated box-frame velocity (m/s, box axes, without modulation) at a box-frame point (m). */
void gc_flythrough_sample_box(const gc_turbbox *box, const double x_box_m[3], double u_box_mps[3]);

/* T1 at the aircraft: gust_B = (u, v, w in F_B, m/s; p, q, r gust rates, rad/s). Enters on the first
 * call. Allocates nothing. */
void gc_flythrough_gusts(gc_flythrough *f, const double pos_I_m[3], const double vel_I_mps[3],
                         const double euler_rad[3], double gust_B[6]);

#endif
