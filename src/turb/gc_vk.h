/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_vk: the von Karman isotropic turbulence model (REFERENCE section 2), analytic forms.
 *
 * L is the longitudinal integral scale (L = integral of f(r) dr), a = 1.33898 L.
 *   E(k)      = 1.45276 sigma^2 a (a k)^4 / (1 + (a k)^2)^(17/6),   integral of E dk = 1.5 sigma^2
 *   Phi_ij(k) = E(k) / (4 pi k^4) (k^2 delta_ij - k_i k_j)          (the spectral tensor)
 *   one-sided 1-D spectra along a line (Omega in rad/m, integral over 0..inf = sigma^2):
 *   Phi_u(Omega) = sigma^2 (2L/pi) / (1 + (a Omega)^2)^(5/6)
 *   Phi_v(Omega) = Phi_w(Omega) = sigma^2 (L/pi) (1 + (8/3)(a Omega)^2) / (1 + (a Omega)^2)^(11/6)
 * Units: sigma m/s, L and a m, k rad/m; E in m^3/s^2, Phi_ij in m^5/s^2, Phi_u in m^3/s^2 per rad/m.
 */
#ifndef GC_VK_H
#define GC_VK_H

typedef struct gc_vk {
    double sigma_mps; /* standard deviation of each velocity component, m/s */
    double L_m;       /* longitudinal integral scale, m */
    double a_m;       /* 1.33898 L, m */
} gc_vk;

void gc_vk_init(gc_vk *vk, double sigma_mps, double L_m);

/* Energy spectrum E(k), m^3/s^2. */
double gc_vk_energy(const gc_vk *vk, double k_radpm);

/* Spectral tensor Phi_ij(k), m^5/s^2 (0 at k = 0). */
void gc_vk_tensor(const gc_vk *vk, const double k_radpm[3], double Phi[3][3]);

/* The explicit lower-triangular factor G(k) with G G^T = Phi(k), real, even in k and divergence-free
 * (k^T G = 0), including the degenerate planes k3 = 0, q = sqrt(k2^2 + k3^2) = 0 and k = 0. */
void gc_vk_factor(const gc_vk *vk, const double k_radpm[3], double G[3][3]);

/* One-sided 1-D spectra along a line, m^3/s^2 per rad/m. */
double gc_vk_spectrum_u(const gc_vk *vk, double Omega_radpm);
double gc_vk_spectrum_vw(const gc_vk *vk, double Omega_radpm);

#endif
