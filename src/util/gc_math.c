/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_math: small dense linear algebra and the attitude matrices of REFERENCE section 1. */
#include "util/gc_math.h"

#include <math.h>
#include <string.h>

void gc_rot321(const double e_rad[3], double R[3][3])
{
    const double cf = cos(e_rad[0]), sf = sin(e_rad[0]);
    const double ct = cos(e_rad[1]), st = sin(e_rad[1]);
    const double cp = cos(e_rad[2]), sp = sin(e_rad[2]);
    R[0][0] = ct * cp;
    R[0][1] = sf * st * cp - cf * sp;
    R[0][2] = cf * st * cp + sf * sp;
    R[1][0] = ct * sp;
    R[1][1] = sf * st * sp + cf * cp;
    R[1][2] = cf * st * sp - sf * cp;
    R[2][0] = -st;
    R[2][1] = sf * ct;
    R[2][2] = cf * ct;
}

void gc_mat3_mul_vec(const double R[3][3], const double x[3], double y[3])
{
    for (int i = 0; i < 3; i++)
        y[i] = R[i][0] * x[0] + R[i][1] * x[1] + R[i][2] * x[2];
}

void gc_mat3_tmul_vec(const double R[3][3], const double x[3], double y[3])
{
    for (int i = 0; i < 3; i++)
        y[i] = R[0][i] * x[0] + R[1][i] * x[1] + R[2][i] * x[2];
}

void gc_euler_rates(const double e_rad[3], const double pqr_radps[3], double rates_radps[3])
{
    const double theta_max_rad = 80.0 * M_PI / 180.0;
    const double th = gc_clamp(e_rad[1], -theta_max_rad, theta_max_rad);
    const double sf = sin(e_rad[0]), cf = cos(e_rad[0]);
    const double ct = cos(th), tt = tan(th);
    const double p = pqr_radps[0], q = pqr_radps[1], r = pqr_radps[2];
    rates_radps[0] = p + (sf * q + cf * r) * tt;
    rates_radps[1] = cf * q - sf * r;
    rates_radps[2] = (sf * q + cf * r) / ct;
}

int gc_solve(int n, double *A, double *b, double pivot_min)
{
    for (int c = 0; c < n; c++) {
        int piv = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(A[r * n + c]) > fabs(A[piv * n + c]))
                piv = r;
        if (!(fabs(A[piv * n + c]) > pivot_min))
            return -1;
        if (piv != c) {
            for (int k = 0; k < n; k++) {
                double t = A[c * n + k];
                A[c * n + k] = A[piv * n + k];
                A[piv * n + k] = t;
            }
            double t = b[c];
            b[c] = b[piv];
            b[piv] = t;
        }
        for (int r = c + 1; r < n; r++) {
            const double m = A[r * n + c] / A[c * n + c];
            if (m == 0.0)
                continue;
            for (int k = c; k < n; k++)
                A[r * n + k] -= m * A[c * n + k];
            b[r] -= m * b[c];
        }
    }
    for (int r = n - 1; r >= 0; r--) {
        double s = b[r];
        for (int k = r + 1; k < n; k++)
            s -= A[r * n + k] * b[k];
        b[r] = s / A[r * n + r];
    }
    return 0;
}

int gc_invert(int n, const double *A, double *Ainv)
{
    double work[64], col[8];
    if (n < 1 || n > 8)
        return -1;
    for (int j = 0; j < n; j++) {
        memcpy(work, A, sizeof(double) * (size_t)(n * n));
        for (int i = 0; i < n; i++)
            col[i] = (i == j) ? 1.0 : 0.0;
        if (gc_solve(n, work, col, 1e-300) != 0)
            return -1;
        for (int i = 0; i < n; i++)
            Ainv[i * n + j] = col[i];
    }
    return 0;
}
