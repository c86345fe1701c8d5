/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_flight: 6-DOF rigid-body flight equations, linear-derivative aerodynamics, CVODE (SUNDIALS 6).
 *
 * Equations (body axes F_B, x forward, y right, z down; quaternion q body -> NED):
 *   air-relative velocity and rates   (u_a, v_a, w_a) = (u, v, w) - V_G,  (p_a, q_a, r_a) = omega - omega_G
 *   V = |V_a|, alpha = atan2(w_a, u_a), beta = asin(v_a / V), qbar = rho(h) V^2 / 2 (ISA troposphere)
 *   coefficients (stability axes; hats: q_a cbar/2V, alphadot cbar/2V, p_s b/2V, r_s b/2V, u = (V - V_trim)/V_trim)
 *     CL = CL0 + CL_alpha alpha + CL_u u + CL_de de + CL_q q + CL_alphadot alphadot
 *     CD = CD0 + CD_k CL_s^2 with the quasi-static CL_s (alpha, u, de terms; Roskam's CD_q = CD_alphadot = 0)
 *     CY = CY_beta beta + CY_dr dr
 *     Cl = Cl_beta beta + Cl_p p_s + Cl_r r_s + Cl_da da + Cl_dr dr       (p_s, r_s stability-axis rates)
 *     Cm = Cm0 + Cm_alpha alpha + Cm_u u + Cm_de de + Cm_q q + Cm_alphadot alphadot
 *     Cn = Cn_beta beta + Cn_p p_s + Cn_r r_s + Cn_da da + Cn_dr dr
 *   forces  X = qS(-CD cos a + CL sin a) + T,  Y = qS CY,  Z = qS(-CD sin a - CL cos a)
 *   moments L = qSb(Cl cos a - Cn sin a),  M = qS cbar Cm,  N = qSb(Cl sin a + Cn cos a)
 *   translation  udot = r v - q w + X/m + g_x,  vdot = p w - r u + Y/m + g_y,  wdot = q u - p v + Z/m + g_z
 *   rotation     Ixx pdot - Ixz rdot = L + (Iyy - Izz) q r + Ixz p q
 *                Iyy qdot            = M + (Izz - Ixx) p r + Ixz (r^2 - p^2)
 *                Izz rdot - Ixz pdot = N + (Ixx - Iyy) p q - Ixz q r
 *   attitude     qdot = 1/2 q (x) (0, omega) + K (1 - |q|^2) q   (K = 1/s holds |q| at 1)
 *   position     d(N, E, D)/dt = L_IB (u, v, w)
 * alphadot = (u_a wdot - w_a udot) / (u_a^2 + w_a^2) (the held gust has no rate). X and Z are linear in
 * alphadot through the CL_alphadot lift: udot = A_u + B_u alphadot, wdot = A_w + B_w alphadot, so
 *   alphadot = (u_a A_w - w_a A_u) / (u_a^2 + w_a^2 - u_a B_w + w_a B_u)
 * exactly, and M (hence qdot) follows. No iteration.
 *
 * Integrator: CVODE Adams-Moulton with fixed-point (functional) iteration, no Jacobian and no linear
 * solver. The system is not stiff at the frame rates used (its fastest eigenvalue is about 1 1/s, so
 * h |lambda| ~ 0.002 at 2 ms and the fixed point converges in one iteration). The inputs change at every
 * frame, so the step stops at each frame end (CVodeSetStopTime) and one internal step per 2 ms frame is
 * the floor whatever the tolerance. Measured against BDF with a dense Newton solver at the same
 * tolerances: the same accuracy, about 15 % less median time (1.00 instead of 1.22 right-hand sides
 * per frame: no difference-quotient Jacobian), half the 99th percentile (no Jacobian refresh frames),
 * and less sub-stepping in severe turbulence (6 m/s gusts with 40 rad/s content: 1.01 internal steps
 * per frame at rtol 1e-7 and 5.7 at 1e-8, against BDF's 2.5 and 11). Recommended: rtol 1e-6, atol 1e-8
 * (one step per frame up to twice severe turbulence; see tests/unit/test_flight.c for the accuracy).
 */
#include "flight/gc_flight.h"

#include <cvode/cvode.h>
#include <math.h>
#include <nvector/nvector_serial.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include "util/gc_err.h"
#include "util/gc_math.h"

enum { X_U, X_V, X_W, X_P, X_Q, X_R, X_Q0, X_Q1, X_Q2, X_Q3, X_N, X_E, X_D };

#define G_MPS2          9.80665
#define QUAT_GAIN_PER_S 1.0  /* pull of |q| back to 1; zero on the constraint, so no effect on the motion */
#define TRIM_TOL        1e-9 /* m/s^2 and rad/s^2 */
#define TRIM_MAX_ITER   50

struct gc_flight {
    gc_aircraft ac;
    SUNContext ctx;
    void *cvode;
    N_Vector y;             /* the state CVODE returns (also its initial value at reset) */
    SUNNonlinearSolver nls; /* fixed-point (functional) iteration for the Adams corrector */
    double x_trim[GC_FLIGHT_NX];
    gc_controls trim;
    gc_controls c_held; /* inputs held over the current step, read by the right-hand side */
    double gust_held[6];
    double t_s;
    long steps_before, rhs_before; /* work counted before the last CVodeReInit */
    int reinit_flag;               /* CVodeReInit's flag at the last reset (0: good) */
    char cv_msg[200];              /* CVODE's last message: its handler here prints nothing */
};

/* ---- attitude helpers ---- */

/* L_IB from a quaternion (normalised here), body to NED. */
static void quat_dcm(const double *q_in, double R[3][3])
{
    const double n = sqrt(q_in[0] * q_in[0] + q_in[1] * q_in[1] + q_in[2] * q_in[2] + q_in[3] * q_in[3]);
    const double s = n > 0.0 ? 1.0 / n : 0.0;
    const double q0 = q_in[0] * s, q1 = q_in[1] * s, q2 = q_in[2] * s, q3 = q_in[3] * s;
    R[0][0] = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3;
    R[0][1] = 2.0 * (q1 * q2 - q0 * q3);
    R[0][2] = 2.0 * (q1 * q3 + q0 * q2);
    R[1][0] = 2.0 * (q1 * q2 + q0 * q3);
    R[1][1] = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3;
    R[1][2] = 2.0 * (q2 * q3 - q0 * q1);
    R[2][0] = 2.0 * (q1 * q3 - q0 * q2);
    R[2][1] = 2.0 * (q2 * q3 + q0 * q1);
    R[2][2] = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3;
}

static void euler_from_dcm(const double R[3][3], double e_rad[3])
{
    e_rad[0] = atan2(R[2][1], R[2][2]);
    e_rad[1] = asin(gc_clamp(-R[2][0], -1.0, 1.0));
    e_rad[2] = atan2(R[1][0], R[0][0]);
}

static void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* ---- aerodynamics ---- */

typedef struct air_state {
    double ua, va, wa, pa, qa, ra; /* air-relative velocity (m/s) and rates (rad/s), F_B */
    double V, Vxz2;                /* airspeed, m/s; u_a^2 + w_a^2, m^2/s^2 */
    double alpha, beta, ca, sa;    /* rad; cos, sin alpha */
    double qbar;                   /* Pa */
} air_state;

static void air_state_from(const double x[GC_FLIGHT_NX], const double gust[6], air_state *s)
{
    s->ua = x[X_U] - gust[0];
    s->va = x[X_V] - gust[1];
    s->wa = x[X_W] - gust[2];
    s->pa = x[X_P] - gust[3];
    s->qa = x[X_Q] - gust[4];
    s->ra = x[X_R] - gust[5];
    s->Vxz2 = fmax(s->ua * s->ua + s->wa * s->wa, 1e-12);
    s->V = sqrt(s->Vxz2 + s->va * s->va);
    s->alpha = atan2(s->wa, s->ua);
    s->beta = asin(gc_clamp(s->va / s->V, -1.0, 1.0));
    s->ca = cos(s->alpha);
    s->sa = sin(s->alpha);
    /* density at the current altitude, held at the troposphere's bounds outside it */
    s->qbar = 0.5 * gc_isa_density(gc_clamp(-x[X_D], -1000.0, 11000.0)) * s->V * s->V;
}

/* Body forces (N, thrust included) and moments (N m) without the alphadot terms, and their
 * derivatives with respect to alphadot (per rad/s). */
typedef struct aero_out {
    double F0[3], M0[3];
    double dX_dad, dZ_dad, dM_dad;
} aero_out;

static void aero_forces(const gc_aircraft *a, const air_state *s, const gc_controls *c, aero_out *o)
{
    const double klon_s = a->cbar_m / (2.0 * s->V), klat_s = a->b_m / (2.0 * s->V);
    const double uhat = (s->V - a->tas_mps) / a->tas_mps;
    const double ps = s->pa * s->ca + s->ra * s->sa, rs = -s->pa * s->sa + s->ra * s->ca;
    const double CLs = a->CL0 + a->CL_alpha * s->alpha + a->CL_u * uhat + a->CL_de * c->de_rad;
    const double CL = CLs + a->CL_q * s->qa * klon_s;
    const double CD = a->CD0 + a->CD_k * CLs * CLs;
    const double CY = a->CY_beta * s->beta + a->CY_dr * c->dr_rad;
    const double Cl =
        a->Cl_beta * s->beta + (a->Cl_p * ps + a->Cl_r * rs) * klat_s + a->Cl_da * c->da_rad + a->Cl_dr * c->dr_rad;
    const double Cm =
        a->Cm0 + a->Cm_alpha * s->alpha + a->Cm_u * uhat + a->Cm_de * c->de_rad + a->Cm_q * s->qa * klon_s;
    const double Cn =
        a->Cn_beta * s->beta + (a->Cn_p * ps + a->Cn_r * rs) * klat_s + a->Cn_da * c->da_rad + a->Cn_dr * c->dr_rad;
    const double qS_N = s->qbar * a->S_m2;
    o->F0[0] = qS_N * (-CD * s->ca + CL * s->sa) + c->thrust_N;
    o->F0[1] = qS_N * CY;
    o->F0[2] = qS_N * (-CD * s->sa - CL * s->ca);
    o->M0[0] = qS_N * a->b_m * (Cl * s->ca - Cn * s->sa);
    o->M0[1] = qS_N * a->cbar_m * Cm;
    o->M0[2] = qS_N * a->b_m * (Cl * s->sa + Cn * s->ca);
    o->dX_dad = qS_N * a->CL_alphadot * klon_s * s->sa;
    o->dZ_dad = -qS_N * a->CL_alphadot * klon_s * s->ca;
    o->dM_dad = qS_N * a->cbar_m * a->Cm_alphadot * klon_s;
}

/* ---- the state derivative ---- */

typedef struct flight_eval {
    double xdot[GC_FLIGHT_NX];
    double f_B[3];  /* specific force at the c.g. (aerodynamic + thrust) / m, m/s^2 */
    double g_B[3];  /* gravity in F_B, m/s^2 */
    double R[3][3]; /* L_IB */
    air_state air;
} flight_eval;

/* Rigid-body rotation: pdot, qdot, rdot from the moments (N m) with the Ixz coupling. */
static void rotation(const gc_aircraft *a, const double *w, const double Mom[3], double wdot[3])
{
    const double p = w[0], q = w[1], r = w[2];
    const double L1 = Mom[0] + (a->Iyy_kgm2 - a->Izz_kgm2) * q * r + a->Ixz_kgm2 * p * q;
    const double N1 = Mom[2] + (a->Ixx_kgm2 - a->Iyy_kgm2) * p * q - a->Ixz_kgm2 * q * r;
    const double gam = a->Ixx_kgm2 * a->Izz_kgm2 - a->Ixz_kgm2 * a->Ixz_kgm2;
    wdot[0] = (a->Izz_kgm2 * L1 + a->Ixz_kgm2 * N1) / gam;
    wdot[1] = (Mom[1] + (a->Izz_kgm2 - a->Ixx_kgm2) * p * r + a->Ixz_kgm2 * (r * r - p * p)) / a->Iyy_kgm2;
    wdot[2] = (a->Ixz_kgm2 * L1 + a->Ixx_kgm2 * N1) / gam;
}

static void kinematics(const double x[GC_FLIGHT_NX], const double R[3][3], double xdot[GC_FLIGHT_NX])
{
    const double *q = x + X_Q0;
    const double p = x[X_P], qr = x[X_Q], r = x[X_R];
    const double k = QUAT_GAIN_PER_S * (1.0 - (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]));
    xdot[X_Q0] = 0.5 * (-p * q[1] - qr * q[2] - r * q[3]) + k * q[0];
    xdot[X_Q1] = 0.5 * (p * q[0] + r * q[2] - qr * q[3]) + k * q[1];
    xdot[X_Q2] = 0.5 * (qr * q[0] - r * q[1] + p * q[3]) + k * q[2];
    xdot[X_Q3] = 0.5 * (r * q[0] + qr * q[1] - p * q[2]) + k * q[3];
    gc_mat3_mul_vec(R, x + X_U, xdot + X_N);
}

static void eval_derivs(const gc_aircraft *a, const double x[GC_FLIGHT_NX], const gc_controls *c, const double gust[6],
                        flight_eval *e)
{
    const double u = x[X_U], v = x[X_V], w = x[X_W], p = x[X_P], q = x[X_Q], r = x[X_R];
    quat_dcm(x + X_Q0, e->R);
    for (int i = 0; i < 3; i++)
        e->g_B[i] = G_MPS2 * e->R[2][i];
    air_state_from(x, gust, &e->air);
    aero_out ao;
    aero_forces(a, &e->air, c, &ao);
    const air_state *s = &e->air;
    const double m = a->mass_kg;
    /* udot = A_u + B_u alphadot, wdot = A_w + B_w alphadot; alphadot solved exactly */
    const double A_u = r * v - q * w + ao.F0[0] / m + e->g_B[0];
    const double A_w = q * u - p * v + ao.F0[2] / m + e->g_B[2];
    const double B_u = ao.dX_dad / m, B_w = ao.dZ_dad / m;
    const double ad_radps = (s->ua * A_w - s->wa * A_u) / (s->Vxz2 - s->ua * B_w + s->wa * B_u);
    e->xdot[X_U] = A_u + B_u * ad_radps;
    e->xdot[X_V] = p * w - r * u + ao.F0[1] / m + e->g_B[1];
    e->xdot[X_W] = A_w + B_w * ad_radps;
    e->f_B[0] = (ao.F0[0] + ao.dX_dad * ad_radps) / m;
    e->f_B[1] = ao.F0[1] / m;
    e->f_B[2] = (ao.F0[2] + ao.dZ_dad * ad_radps) / m;
    const double Mom[3] = {ao.M0[0], ao.M0[1] + ao.dM_dad * ad_radps, ao.M0[2]};
    rotation(a, x + X_P, Mom, e->xdot + X_P);
    kinematics(x, e->R, e->xdot);
}

static const double NO_GUST[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};

int gc_flight_derivs(const gc_flight *f, const double x[GC_FLIGHT_NX], const gc_controls *c, const double gust_B[6],
                     double xdot[GC_FLIGHT_NX])
{
    flight_eval e;
    eval_derivs(&f->ac, x, c ? c : &f->trim, gust_B ? gust_B : NO_GUST, &e);
    memcpy(xdot, e.xdot, sizeof e.xdot);
    return 0;
}

/* ---- CVODE glue ---- */

static int cvode_rhs(sunrealtype t, N_Vector y, N_Vector ydot, void *user)
{
    (void)t;
    const gc_flight *f = user;
    flight_eval e;
    eval_derivs(&f->ac, N_VGetArrayPointer(y), &f->c_held, f->gust_held, &e);
    double *yd = N_VGetArrayPointer(ydot);
    for (int i = 0; i < GC_FLIGHT_NX; i++) {
        if (!isfinite(e.xdot[i]))
            return 1; /* recoverable: CVODE retries with a smaller step */
        yd[i] = e.xdot[i];
    }
    return 0;
}

/* CVODE's messages are kept (the last one), never printed. */
static void cvode_message(int code, const char *module, const char *function, char *msg, void *user)
{
    gc_flight *f = user;
    snprintf(f->cv_msg, sizeof f->cv_msg, "%s %s (%d): %s", module, function, code, msg);
}

static int cv_check(const gc_flight *f, int flag, const char *what, char *err, size_t err_len)
{
    return flag == CV_SUCCESS ? 0 : gc_errf(err, err_len, "gc_flight: %s failed (flag %d) %s", what, flag, f->cv_msg);
}

static int setup_cvode(gc_flight *f, double rtol, double atol, int max_steps, char *err, size_t err_len)
{
    if (SUNContext_Create(NULL, &f->ctx) != 0)
        return gc_errf(err, err_len, "gc_flight: SUNContext_Create failed");
    if (!(f->y = N_VNew_Serial(GC_FLIGHT_NX, f->ctx)))
        return gc_errf(err, err_len, "gc_flight: N_VNew_Serial failed");
    N_VConst(0.0, f->y);
    N_VGetArrayPointer(f->y)[X_Q0] = 1.0;
    if (!(f->cvode = CVodeCreate(CV_ADAMS, f->ctx)))
        return gc_errf(err, err_len, "gc_flight: CVodeCreate failed");
    if (cv_check(f, CVodeSetErrHandlerFn(f->cvode, cvode_message, f), "CVodeSetErrHandlerFn", err, err_len) ||
        cv_check(f, CVodeInit(f->cvode, cvode_rhs, 0.0, f->y), "CVodeInit", err, err_len) ||
        cv_check(f, CVodeSetUserData(f->cvode, f), "CVodeSetUserData", err, err_len) ||
        cv_check(f, CVodeSStolerances(f->cvode, rtol, atol), "CVodeSStolerances", err, err_len) ||
        cv_check(f, CVodeSetMaxNumSteps(f->cvode, max_steps), "CVodeSetMaxNumSteps", err, err_len))
        return -1;
    if (!(f->nls = SUNNonlinSol_FixedPoint(f->y, 0, f->ctx)))
        return gc_errf(err, err_len, "gc_flight: SUNNonlinSol_FixedPoint failed");
    return cv_check(f, CVodeSetNonlinearSolver(f->cvode, f->nls), "CVodeSetNonlinearSolver", err, err_len);
}

gc_flight *gc_flight_create(const gc_aircraft *a, double rtol, double atol, int max_steps, char *err, size_t err_len)
{
    if (!a) {
        gc_errf(err, err_len, "gc_flight_create: no aircraft");
        return NULL;
    }
    if (!(rtol > 0.0 && rtol < 1.0) || !(atol > 0.0 && isfinite(atol)) || max_steps < 1) {
        gc_errf(err, err_len, "gc_flight_create: rtol %g must be in (0, 1), atol %g positive, max_steps %d >= 1", rtol,
                atol, max_steps);
        return NULL;
    }
    gc_flight *f = calloc(1, sizeof *f);
    if (!f) {
        gc_errf(err, err_len, "gc_flight_create: out of memory");
        return NULL;
    }
    f->ac = *a;
    gc_controls trim;
    double residual;
    if (setup_cvode(f, rtol, atol, max_steps, err, err_len) != 0 ||
        gc_flight_trim(f, &trim, &residual, err, err_len) != 0) {
        gc_flight_destroy(f);
        return NULL;
    }
    return f;
}

void gc_flight_destroy(gc_flight *f)
{
    if (!f)
        return;
    if (f->cvode)
        CVodeFree(&f->cvode);
    if (f->nls)
        SUNNonlinSolFree(f->nls);
    if (f->y)
        N_VDestroy(f->y);
    if (f->ctx)
        SUNContext_Free(&f->ctx);
    free(f);
}

/* ---- trim ---- */

/* The straight-and-level state at alpha (theta = alpha, heading north, at the trim altitude). */
static void level_state(const gc_aircraft *a, double alpha_rad, double x[GC_FLIGHT_NX])
{
    memset(x, 0, GC_FLIGHT_NX * sizeof x[0]);
    x[X_U] = a->tas_mps * cos(alpha_rad);
    x[X_W] = a->tas_mps * sin(alpha_rad);
    x[X_Q0] = cos(0.5 * alpha_rad);
    x[X_Q2] = sin(0.5 * alpha_rad);
    x[X_D] = -a->altitude_m;
}

/* z = (alpha rad, elevator rad, thrust / weight); r = (udot, wdot, qdot). */
static gc_controls trim_controls_of(const gc_aircraft *a, const double z[3])
{
    const gc_controls c = {z[1], 0.0, 0.0, z[2] * a->mass_kg * G_MPS2};
    return c;
}

static void trim_residual(const gc_aircraft *a, const double z[3], double r[3])
{
    double x[GC_FLIGHT_NX];
    level_state(a, z[0], x);
    const gc_controls c = trim_controls_of(a, z);
    flight_eval e;
    eval_derivs(a, x, &c, NO_GUST, &e);
    r[0] = e.xdot[X_U];
    r[1] = e.xdot[X_W];
    r[2] = e.xdot[X_Q];
}

static double max_abs3(const double r[3])
{
    return fmax(fabs(r[0]), fmax(fabs(r[1]), fabs(r[2])));
}

/* The quasi-static first guess: lift = weight, Cm = 0, thrust = drag. */
static void trim_guess(const gc_aircraft *a, double z[3])
{
    const double qS_N = 0.5 * gc_isa_density(a->altitude_m) * a->tas_mps * a->tas_mps * a->S_m2;
    const double CL = a->mass_kg * G_MPS2 / qS_N;
    const double det = a->CL_alpha * a->Cm_de - a->CL_de * a->Cm_alpha;
    z[0] = fabs(det) > 1e-12 ? ((CL - a->CL0) * a->Cm_de + a->CL_de * a->Cm0) / det : 0.05;
    z[1] = fabs(a->Cm_de) > 1e-12 ? -(a->Cm0 + a->Cm_alpha * z[0]) / a->Cm_de : 0.0;
    z[2] = (a->CD0 + a->CD_k * CL * CL) / CL;
}

/* One Newton step with a central-difference Jacobian and step halving; returns 0 or -1. */
static int trim_newton_step(const gc_aircraft *a, double z[3], double r[3])
{
    static const double H[3] = {1e-7, 1e-7, 1e-7}; /* rad, rad, - */
    double J[9], dz[3] = {-r[0], -r[1], -r[2]};
    for (int j = 0; j < 3; j++) {
        double zp[3] = {z[0], z[1], z[2]}, zm[3] = {z[0], z[1], z[2]}, rp[3], rm[3];
        zp[j] += H[j];
        zm[j] -= H[j];
        trim_residual(a, zp, rp);
        trim_residual(a, zm, rm);
        for (int i = 0; i < 3; i++)
            J[3 * i + j] = (rp[i] - rm[i]) / (2.0 * H[j]);
    }
    if (gc_solve(3, J, dz, 1e-14) != 0)
        return -1;
    const double r0 = max_abs3(r);
    for (double lam = 1.0; lam > 1e-3; lam *= 0.5) {
        const double zn[3] = {z[0] + lam * dz[0], z[1] + lam * dz[1], z[2] + lam * dz[2]};
        double rn[3];
        trim_residual(a, zn, rn);
        if (max_abs3(rn) < r0 || lam < 0.01) {
            memcpy(z, zn, sizeof zn);
            memcpy(r, rn, sizeof rn);
            return 0;
        }
    }
    return 0;
}

int gc_flight_trim(gc_flight *f, gc_controls *trim, double *residual, char *err, size_t err_len)
{
    const gc_aircraft *a = &f->ac;
    double z[3], r[3];
    trim_guess(a, z);
    trim_residual(a, z, r);
    for (int it = 0; it < TRIM_MAX_ITER && !(max_abs3(r) < TRIM_TOL); it++)
        if (trim_newton_step(a, z, r) != 0)
            return gc_errf(err, err_len, "gc_flight_trim: singular trim Jacobian at alpha %g rad", z[0]);
    if (!(max_abs3(r) < TRIM_TOL))
        return gc_errf(err, err_len, "gc_flight_trim: no trim at %g m, %g m/s (residual %g after %d iterations)",
                       a->altitude_m, a->tas_mps, max_abs3(r), TRIM_MAX_ITER);
    if (!(fabs(z[0]) < 0.5 && fabs(z[1]) < 0.5 && z[2] > 0.0))
        return gc_errf(err, err_len, "gc_flight_trim: implausible trim: alpha %g rad, elevator %g rad, T/W %g", z[0],
                       z[1], z[2]);
    level_state(a, z[0], f->x_trim);
    f->trim = trim_controls_of(a, z);
    double xdot[GC_FLIGHT_NX];
    gc_flight_derivs(f, f->x_trim, &f->trim, NO_GUST, xdot);
    double res = 0.0;
    for (int i = X_U; i <= X_R; i++)
        res = fmax(res, fabs(xdot[i]));
    if (trim)
        *trim = f->trim;
    if (residual)
        *residual = res;
    gc_flight_reset(f);
    return f->reinit_flag == 0 ? 0 : gc_errf(err, err_len, "gc_flight_trim: CVodeReInit failed (%d)", f->reinit_flag);
}

gc_controls gc_flight_trim_controls(const gc_flight *f)
{
    return f->trim;
}

/* ---- stepping ---- */

static void hold_inputs(gc_flight *f, const gc_controls *c, const double gust_B[6])
{
    f->c_held = c ? *c : f->trim;
    memcpy(f->gust_held, gust_B ? gust_B : NO_GUST, sizeof f->gust_held);
}

static void cvode_work(const gc_flight *f, long *steps, long *rhs)
{
    long nst = 0, nfe = 0;
    if (CVodeGetNumSteps(f->cvode, &nst) != CV_SUCCESS)
        nst = 0;
    if (CVodeGetNumRhsEvals(f->cvode, &nfe) != CV_SUCCESS)
        nfe = 0;
    *steps = nst;
    *rhs = nfe;
}

void gc_flight_reset(gc_flight *f)
{
    long nst, nfe;
    cvode_work(f, &nst, &nfe);
    f->steps_before += nst;
    f->rhs_before += nfe;
    memcpy(N_VGetArrayPointer(f->y), f->x_trim, sizeof f->x_trim);
    hold_inputs(f, &f->trim, NO_GUST);
    f->t_s = 0.0;
    f->reinit_flag = CVodeReInit(f->cvode, 0.0, f->y);
}

int gc_flight_step(gc_flight *f, double dt_s, const gc_controls *c, const double gust_B[6], gc_flight_out *out)
{
    if (f->reinit_flag != CV_SUCCESS)
        return f->reinit_flag < 0 ? f->reinit_flag : CV_ILL_INPUT;
    if (!(dt_s > 0.0) || !isfinite(dt_s))
        return CV_ILL_INPUT;
    hold_inputs(f, c, gust_B);
    const double tout_s = f->t_s + dt_s;
    int flag = CVodeSetStopTime(f->cvode, tout_s); /* the inputs change at tout: never step past it */
    if (flag != CV_SUCCESS)
        return flag < 0 ? flag : CV_ILL_INPUT;
    sunrealtype tret = f->t_s;
    flag = CVode(f->cvode, tout_s, f->y, &tret, CV_NORMAL);
    f->t_s = tret;
    if (flag < 0)
        return flag;
    if (out)
        gc_flight_outputs(f, &f->c_held, f->gust_held, out);
    return 0;
}

/* ---- outputs ---- */

void gc_flight_outputs(gc_flight *f, const gc_controls *c, const double gust_B[6], gc_flight_out *out)
{
    const double *x = N_VGetArrayPointer(f->y);
    flight_eval e;
    eval_derivs(&f->ac, x, c ? c : &f->trim, gust_B ? gust_B : NO_GUST, &e);
    const double *w = x + X_P, *wdot = e.xdot + X_P, *r = f->ac.pilot_m;
    double wxr[3], wwxr[3], wdxr[3];
    cross3(w, r, wxr);
    cross3(w, wxr, wwxr);
    cross3(wdot, r, wdxr);
    out->t_s = f->t_s;
    for (int i = 0; i < 3; i++) {
        out->f_cg_B[i] = e.f_B[i];
        out->f_pilot_B[i] = e.f_B[i] + wdxr[i] + wwxr[i];
        out->a_pilot_B[i] = out->f_pilot_B[i] + e.g_B[i];
        out->vel_B[i] = x[X_U + i];
        out->omega_B[i] = w[i];
        out->pos_I[i] = x[X_N + i];
    }
    euler_from_dcm(e.R, out->euler);
    gc_mat3_mul_vec(e.R, x + X_U, out->vel_I);
    out->tas_mps = e.air.V;
    out->alpha_rad = e.air.alpha;
    out->beta_rad = e.air.beta;
}

void gc_flight_state(const gc_flight *f, double x[GC_FLIGHT_NX])
{
    memcpy(x, N_VGetArrayPointer(f->y), GC_FLIGHT_NX * sizeof x[0]);
}

void gc_flight_stats(const gc_flight *f, long *steps, long *rhs_evals)
{
    long nst, nfe;
    cvode_work(f, &nst, &nfe);
    if (steps)
        *steps = f->steps_before + nst;
    if (rhs_evals)
        *rhs_evals = f->rhs_before + nfe;
}
