/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_limiter: actuator-space limits for the six legs, each leg on its own.
 *
 * Each leg follows its desired length Ld exactly when it can. Otherwise its velocity for the step is the
 * one closest to the exact-tracking velocity within, at once:
 *   |v| <= v_max,  |v - v_prev| <= a_max dt,
 *   v <= vb(hi - L) and -v <= vb(L - lo), with vb(d) = -a_max dt + sqrt((a_max dt)^2 + 2 a_max d):
 * moving at v now and slowing by a_max dt per step covers at most v dt + v^2/(2 a_max), so vb is a speed
 * from which the leg surely stops within d (a leg brakes ahead of a stop and never needs more than a_max
 * there, and v dt <= d: it never reaches past the stop); and, towards the target, a relative approach
 * speed below vb(|error|) (no overshoot after a jump of the command). Position is L += v dt.
 * The braking bound stays feasible step after step (at the bound, v - a_max dt <= vb(d - v dt) with
 * a_max dt^2/2 to spare), so all limits hold together. The limits used internally are tightened by 1 micrometre and 1 ppm so the
 * configured ones hold strictly, with room for the 1e-12 m of the forward-kinematics round trip.
 * The limiter's only state is each leg's (L, v): nothing upstream is clamped, so nothing winds up.
 */
#ifndef GC_LIMITER_H
#define GC_LIMITER_H

#include <stddef.h>

#include "motion/gc_hexapod.h"
#include "motion/gc_limiter_params.h"

typedef struct gc_limiter {
    double lo_m, hi_m, v_max_mps, a_max_mps2, dt_s; /* tightened limits */
    double v_cap_mps;                               /* a further speed cap (slow ramps), <= v_max_mps */
    double L_m[GC_LEGS], v_mps[GC_LEGS];            /* leg state */
    double Ld_prev_m[GC_LEGS];                      /* previous desired length, m */
    unsigned held;                                  /* legs gc_limiter_hold set for the next step */
} gc_limiter;

/* Checks the limits (finite, positive, min < max) and starts at rest at L0_m (which must lie within).
 * Returns 0, or -1 with a message. */
int gc_limiter_init(gc_limiter *l, const gc_limiter_params *p, double dt_s, const double L0_m[GC_LEGS], char *err,
                    size_t err_len);

/* Caps the leg speed below the limit (engage and park ramps); a leg moving faster slows down at the
 * acceleration limit, never at once. A cap at or above the limit (or not positive) removes it. */
void gc_limiter_set_speed_cap(gc_limiter *l, double v_cap_mps);

/* Leg i is not commanded this step (its drive is not enabled): the next gc_limiter_step outputs L_m
 * (clamped into the stroke) for it, at rest, whatever its desired length, and does not count it as
 * limited; it moves on from there, from rest, in later steps. */
void gc_limiter_hold(gc_limiter *l, int i, double L_m);

/* One step towards the desired lengths Ld_m. Writes the commanded lengths and returns the bit mask of
 * the legs that were limited (bit i for leg i), 0 when every leg followed exactly (then L_m == Ld_m). */
unsigned gc_limiter_step(gc_limiter *l, const double Ld_m[GC_LEGS], double L_m[GC_LEGS]);

#endif
