/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_lti: bilinear (Tustin) discretisation, pre-warped at the corner, of filters up to third order. */
#include "motion/gc_lti.h"

#include <math.h>
#include <string.h>

#include "util/gc_err.h"
#include "util/gc_math.h"

/* Builds M, N from A (n x n, row-major) and B with the pre-warped trapezoid step. */
static int lti_discretise(gc_lti *f, int n, const double *A, const double *B, double w0_radps, double dt_s, char *err,
                          size_t err_len)
{
    if (!(dt_s > 0.0) || !isfinite(dt_s))
        return gc_errf(err, err_len, "sample time %g s must be positive", dt_s);
    if (!(w0_radps > 0.0) || !(w0_radps * dt_s < M_PI))
        return gc_errf(err, err_len, "pre-warp frequency %g rad/s must be in (0, pi/dt = %g)", w0_radps, M_PI / dt_s);
    const double h = tan(0.5 * w0_radps * dt_s) / w0_radps; /* pre-warped half step, s */
    double Im[9], Ip[9], Iinv[9];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            const double e = (i == j) ? 1.0 : 0.0;
            Im[i * n + j] = e - h * A[i * n + j];
            Ip[i * n + j] = e + h * A[i * n + j];
        }
    if (gc_invert(n, Im, Iinv) != 0)
        return gc_errf(err, err_len, "filter discretisation is singular");
    memset(f, 0, sizeof *f);
    f->n = n;
    for (int i = 0; i < n; i++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) {
            double m = 0.0;
            for (int k = 0; k < n; k++)
                m += Iinv[i * n + k] * Ip[k * n + j];
            f->M[i][j] = m;
            s += Iinv[i * n + j] * h * B[j];
        }
        f->N[i] = s;
    }
    return 0;
}

static int check_wz(double wn_radps, double zeta, char *err, size_t err_len)
{
    if (!(wn_radps > 0.0) || !isfinite(wn_radps))
        return gc_errf(err, err_len, "natural frequency %g rad/s must be positive", wn_radps);
    if (!(zeta > 0.0) || !isfinite(zeta))
        return gc_errf(err, err_len, "damping ratio %g must be positive", zeta);
    return 0;
}

int gc_lti_init_order2(gc_lti *f, double wn_radps, double zeta, double dt_s, char *err, size_t err_len)
{
    if (check_wz(wn_radps, zeta, err, err_len) != 0)
        return -1;
    const double a1 = 2.0 * zeta * wn_radps, a0 = wn_radps * wn_radps;
    const double A[4] = {0.0, 1.0, -a0, -a1};
    const double B[2] = {0.0, 1.0};
    if (lti_discretise(f, 2, A, B, wn_radps, dt_s, err, err_len) != 0)
        return -1;
    f->ny = 3;
    f->C[0][0] = 1.0; /* x */
    f->C[1][1] = 1.0; /* xdot */
    f->C[2][0] = -a0;
    f->C[2][1] = -a1;
    f->D[2] = 1.0; /* xddot = u - a0 x - a1 xdot */
    return 0;
}

int gc_lti_init_order3(gc_lti *f, double wn_radps, double zeta, double wb_radps, double dt_s, char *err, size_t err_len)
{
    if (check_wz(wn_radps, zeta, err, err_len) != 0)
        return -1;
    if (!(wb_radps > 0.0) || !isfinite(wb_radps))
        return gc_errf(err, err_len, "break frequency %g rad/s must be positive", wb_radps);
    /* (s + wb)(s^2 + 2 zeta wn s + wn^2) = s^3 + c2 s^2 + c1 s + c0 */
    const double c2 = wb_radps + 2.0 * zeta * wn_radps;
    const double c1 = wn_radps * wn_radps + 2.0 * zeta * wn_radps * wb_radps;
    const double c0 = wn_radps * wn_radps * wb_radps;
    const double A[9] = {0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -c0, -c1, -c2};
    const double B[3] = {0.0, 0.0, 1.0};
    if (lti_discretise(f, 3, A, B, wn_radps, dt_s, err, err_len) != 0)
        return -1;
    f->ny = 3;
    f->C[0][1] = 1.0; /* ydot */
    f->C[1][2] = 1.0; /* yddot */
    f->C[2][0] = -c0;
    f->C[2][1] = -c1;
    f->C[2][2] = -c2;
    f->D[2] = 1.0; /* ydddot */
    return 0;
}

void gc_lti_reset(gc_lti *f)
{
    memset(f->x, 0, sizeof f->x);
    f->u_prev = 0.0;
}

void gc_lti_step(gc_lti *f, double u, double y[GC_LTI_MAX_Y])
{
    double xn[GC_LTI_MAX_N];
    const double us = f->u_prev + u;
    for (int i = 0; i < f->n; i++) {
        double s = f->N[i] * us;
        for (int j = 0; j < f->n; j++)
            s += f->M[i][j] * f->x[j];
        xn[i] = s;
    }
    for (int i = 0; i < f->n; i++)
        f->x[i] = xn[i];
    f->u_prev = u;
    for (int i = 0; i < f->ny; i++) {
        double s = f->D[i] * u;
        for (int j = 0; j < f->n; j++)
            s += f->C[i][j] * f->x[j];
        y[i] = s;
    }
}

void gc_lti_scale_output(gc_lti *f, int i, double k)
{
    for (int j = 0; j < f->n; j++)
        f->C[i][j] *= k;
    f->D[i] *= k;
}
