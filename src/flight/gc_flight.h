/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_flight: nonlinear 6-DOF rigid-body flight equations with a linear-derivative aerodynamic model,
 * integrated with SUNDIALS CVODE (SUNContext API, SUNDIALS 6). One module serves the driver host's
 * block 1 and the plugin's full-order block 2.
 *
 * State (13): body velocity u, v, w (m/s); body rates p, q, r (rad/s); attitude quaternion q0..q3
 * (body to NED, renormalised at output); c.g. position north, east, down (m).
 * Gusts T = (u_G, v_G, w_G in F_B, m/s; p_G, q_G, r_G, rad/s), held over a step: the aerodynamics see
 * the air-relative velocity V - V_G and rates omega - omega_G (REFERENCE section 1: a downdraft has
 * w_G > 0). alphadot in the CL_alphadot and Cm_alphadot terms is the rate of the air-relative angle
 * of attack from the body accelerations (the held gust has no rate of its own).
 * Outputs: specific force f = a - g at the pilot station (the c.g.'s plus omegadot x r + omega x
 * (omega x r)), its heave acceleration a = f + g_B, rates, Euler angles, position, NED velocity, TAS.
 * Real-time use: everything is allocated at create; gc_flight_step allocates nothing, takes at most
 * max_steps internal CVODE steps, and a CVODE failure is returned, never a hang.
 */
#ifndef GC_FLIGHT_H
#define GC_FLIGHT_H

#include <stddef.h>

#include "flight/gc_aircraft.h"

#define GC_FLIGHT_NX 13

typedef struct gc_controls {
    double de_rad, da_rad, dr_rad; /* elevator, aileron, rudder, rad (positive trailing edge down / right
                                      aileron down / trailing edge left, as the derivatives' signs) */
    double thrust_N;               /* along body x, through the c.g., N */
} gc_controls;

typedef struct gc_flight_out {
    double t_s;
    double f_pilot_B[3]; /* specific force at the pilot station, F_B, m/s^2 */
    double a_pilot_B[3]; /* acceleration at the pilot station, F_B, m/s^2 (a = f + g_B) */
    double f_cg_B[3];    /* specific force at the c.g., m/s^2 */
    double vel_B[3];     /* u, v, w, m/s */
    double omega_B[3];   /* p, q, r, rad/s */
    double euler[3];     /* phi, theta, psi, rad */
    double pos_I[3];     /* NED, m */
    double vel_I[3];     /* NED, m/s */
    double tas_mps, alpha_rad, beta_rad;
} gc_flight_out;

typedef struct gc_flight gc_flight;

/* Allocates the integrator (tolerances rtol, atol; at most max_steps internal steps per
 * gc_flight_step) and trims the aircraft in straight and level flight at its condition (see
 * gc_flight_trim). Returns NULL with a message on failure. */
gc_flight *gc_flight_create(const gc_aircraft *a, double rtol, double atol, int max_steps, char *err, size_t err_len);
void gc_flight_destroy(gc_flight *f);

/* Straight and level trim at the aircraft's altitude and TAS, wings level, heading north: finds alpha,
 * elevator and thrust (theta = alpha) so that udot = wdot = qdot = 0; the lateral controls are 0.
 * Writes the trim controls and the largest residual acceleration (m/s^2 or rad/s^2). Sets the state to
 * the trim point at t = 0 and position (0, 0, -altitude). Returns 0, or -1 with a message. */
int gc_flight_trim(gc_flight *f, gc_controls *trim, double *residual, char *err, size_t err_len);

/* The trim controls found by create. */
gc_controls gc_flight_trim_controls(const gc_flight *f);

/* Back to the trim state at t = 0 (CVODE re-initialised; allocates nothing). */
void gc_flight_reset(gc_flight *f);

/* Integrates over dt_s with the controls and the gusts held. Returns 0, or a negative CVODE flag (the
 * state is then left at the last good point). out may be NULL. */
int gc_flight_step(gc_flight *f, double dt_s, const gc_controls *c, const double gust_B[6], gc_flight_out *out);

/* Outputs at the current state with the given controls and gusts. */
void gc_flight_outputs(gc_flight *f, const gc_controls *c, const double gust_B[6], gc_flight_out *out);

/* The state derivative (for trim, linearisation and tests). Returns 0. */
int gc_flight_derivs(const gc_flight *f, const double x[GC_FLIGHT_NX], const gc_controls *c, const double gust_B[6],
                     double xdot[GC_FLIGHT_NX]);

/* The current state vector (13). */
void gc_flight_state(const gc_flight *f, double x[GC_FLIGHT_NX]);

/* Work statistics: total internal steps and right-hand-side evaluations since create. */
void gc_flight_stats(const gc_flight *f, long *steps, long *rhs_evals);

#endif
