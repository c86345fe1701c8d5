/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_turb_params: the parameters of the plugin's own turbulence (gc_turb), apart from the field and its
 * generator so that a configuration loader can hold them without the turbulence code. */
#ifndef GC_TURB_PARAMS_H
#define GC_TURB_PARAMS_H

#include <stdbool.h>
#include <stdint.h>

#include "turb/gc_turbspec.h"

typedef struct gc_turb_params {
    double sigma_mps; /* von Karman sigma of each component, m/s */
    double L_m;       /* integral scale, m */
    gc_box_dims dims; /* grid and spacing */
    uint64_t seed;
    bool patchy;
    double patchy_kurtosis; /* target kurtosis, - */
    double patch_length_m;  /* L_s of the modulation, m */
    double span_m;          /* wing span for p_G, m */
    double tail_arm_m;      /* c.g. to tail for q_G and r_G, m */
    char cache_dir[256];    /* "" = no cache */
    bool background;        /* generate on a thread (true) or in create (false) */
    int threads;            /* generation threads */
} gc_turb_params;

#endif
