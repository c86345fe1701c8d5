/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_vk: the von Karman isotropic turbulence model (REFERENCE section 2).
 *
 * Constants to full double precision (the REFERENCE rounds them to 6 figures):
 *   a/L   = Gamma(1/3) / (sqrt(pi) Gamma(5/6))                 = 1.33898527906528 (REFERENCE: 1.33898)
 *   C_E   = (55/9) Gamma(5/6) / (sqrt(pi) Gamma(1/3))          = 1.45276211221097 (REFERENCE: 1.45276)
 * With the exact pair the tensor's 1-D spectra equal the MIL-F-8785C forms identically (F_u(0) =
 * C_E (18/55) a = 2 L / pi); with the rounded pair they would differ by 5e-6.
 *
 * Phi_ij(k) = E(k)/(4 pi k^4) (k^2 delta_ij - k_i k_j) with
 *   E(k)/(4 pi k^4) = (C_E/(4 pi)) sigma^2 a^5 x^(-17/6),  x = 1 + (a k)^2   (m^7/s^2),
 * which is finite at k = 0, so nothing here divides by k. x^p is exp(p log1p((a k)^2)) (faster than pow).
 */
#include "turb/gc_vk.h"

#include <math.h>

#define GC_VK_A_OVER_L    1.3389852790652799886  /* a / L, dimensionless */
#define GC_VK_CE          1.4527621122109737787  /* energy-spectrum constant, dimensionless */
#define GC_VK_CE_OVER_4PI 0.11560713564749959891 /* C_E / (4 pi), dimensionless */

void gc_vk_init(gc_vk *vk, double sigma_mps, double L_m)
{
    vk->sigma_mps = sigma_mps;
    vk->L_m = L_m;
    vk->a_m = GC_VK_A_OVER_L * L_m;
}

double gc_vk_energy(const gc_vk *vk, double k_radpm)
{
    const double a = vk->a_m;                     /* m */
    const double ak2 = a * a * k_radpm * k_radpm; /* (a k)^2, dimensionless */
    /* C_E sigma^2 a (ak)^4 (1 + (ak)^2)^(-17/6), m^3/s^2 */
    return GC_VK_CE * vk->sigma_mps * vk->sigma_mps * a * ak2 * ak2 * exp(-17.0 / 6.0 * log1p(ak2));
}

void gc_vk_tensor(const gc_vk *vk, const double k_radpm[3], double Phi[3][3])
{
    const double a = vk->a_m;                                                                      /* m */
    const double k2 = k_radpm[0] * k_radpm[0] + k_radpm[1] * k_radpm[1] + k_radpm[2] * k_radpm[2]; /* rad^2/m^2 */
    /* E/(4 pi k^4), m^7/s^2 */
    const double c =
        GC_VK_CE_OVER_4PI * vk->sigma_mps * vk->sigma_mps * a * a * a * a * a * exp(-17.0 / 6.0 * log1p(a * a * k2));
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            Phi[i][j] = c * ((i == j ? k2 : 0.0) - k_radpm[i] * k_radpm[j]);
}

void gc_vk_factor(const gc_vk *vk, const double k_radpm[3], double G[3][3])
{
    const double a = vk->a_m;                                       /* m */
    const double k1 = k_radpm[0], k2 = k_radpm[1], k3 = k_radpm[2]; /* rad/m */
    const double q2 = k2 * k2 + k3 * k3;                            /* rad^2/m^2 */
    const double kk = sqrt(k1 * k1 + q2);                           /* |k|, rad/m */
    /* s = sqrt(E/(4 pi)) / k^2 = sqrt(C_E/(4 pi)) sigma a^2 sqrt(a) x^(-17/12), m^(7/2)/s */
    const double s = sqrt(GC_VK_CE_OVER_4PI * a) * vk->sigma_mps * a * a * exp(-17.0 / 12.0 * log1p(a * a * kk * kk));
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            G[i][j] = 0.0;
    if (q2 > 0.0) {
        const double q = sqrt(q2); /* rad/m */
        const double sq = s / q;   /* m^(9/2)/s */
        G[0][0] = s * q;
        G[1][0] = -sq * k1 * k2;
        G[2][0] = -sq * k1 * k3;
        if (k3 != 0.0) {
            G[1][1] = sq * kk * fabs(k3);
            G[2][1] = -(k3 > 0.0 ? 1.0 : -1.0) * sq * kk * k2;
        } else {
            G[2][2] = s * kk; /* k3 = 0: the third column carries w */
        }
    } else {
        G[1][1] = s * fabs(k1); /* k on the k1 axis (0 at k = 0) */
        G[2][2] = s * fabs(k1);
    }
}

double gc_vk_spectrum_u(const gc_vk *vk, double Omega_radpm)
{
    const double aW2 = vk->a_m * vk->a_m * Omega_radpm * Omega_radpm; /* (a Omega)^2 */
    return vk->sigma_mps * vk->sigma_mps * (2.0 * vk->L_m / M_PI) * exp(-5.0 / 6.0 * log1p(aW2));
}

double gc_vk_spectrum_vw(const gc_vk *vk, double Omega_radpm)
{
    const double aW2 = vk->a_m * vk->a_m * Omega_radpm * Omega_radpm; /* (a Omega)^2 */
    return vk->sigma_mps * vk->sigma_mps * (vk->L_m / M_PI) * (1.0 + 8.0 / 3.0 * aW2) * exp(-11.0 / 6.0 * log1p(aW2));
}
