/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_aircraft: aircraft data for the flight equations, one INI file per aircraft and flight condition
 * (data/b747-cruise.ini ships the B-747 at 400 KTAS / 21,000 ft, clean, from Roskam's Airplane J).
 * All values SI, body axes x forward, y right, z down; aerodynamic derivatives non-dimensional, per
 * rad, in stability axes, rates non-dimensionalised with c/(2V) (longitudinal) or b/(2V) (lateral),
 * the u-derivatives per (delta u / V_trim). Every key is required; errors name file:line and key. */
#ifndef GC_AIRCRAFT_H
#define GC_AIRCRAFT_H

#include <stddef.h>

typedef struct gc_aircraft {
    char name[64];
    /* mass and geometry */
    double mass_kg;
    double Ixx_kgm2, Iyy_kgm2, Izz_kgm2, Ixz_kgm2;
    double S_m2, b_m, cbar_m;
    double pilot_m[3]; /* pilot station relative to the c.g., body axes, m */
    /* flight condition (ISA troposphere) */
    double altitude_m, tas_mps;
    /* longitudinal */
    double CL0, CL_alpha, CL_alphadot, CL_q, CL_u, CL_de;
    double CD0, CD_k; /* CD = CD0 + CD_k CL^2 */
    double Cm0, Cm_alpha, Cm_alphadot, Cm_q, Cm_u, Cm_de;
    /* lateral-directional */
    double CY_beta, CY_dr;
    double Cl_beta, Cl_p, Cl_r, Cl_da, Cl_dr;
    double Cn_beta, Cn_p, Cn_r, Cn_da, Cn_dr;
} gc_aircraft;

/* Reads and checks an aircraft file (positive mass, inertias and geometry, a physically possible
 * inertia tensor, finite derivatives). Returns 0, or -1 with "FILE:LINE: [section] key: reason". */
int gc_aircraft_load(gc_aircraft *a, const char *path, char *err, size_t err_len);

/* ISA troposphere density at altitude_m (0..11 km), kg/m^3. */
double gc_isa_density(double altitude_m);

#endif
