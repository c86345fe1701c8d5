/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_limiter_params: the leg limits of the limiter block (gc_limiter) and their one check, apart from the
 * limiter's leg state so that a configuration loader can hold and check them without the limiter. */
#ifndef GC_LIMITER_PARAMS_H
#define GC_LIMITER_PARAMS_H

#include <stddef.h>

typedef struct gc_limiter_params {
    double leg_min_m, leg_max_m; /* stroke, m */
    double speed_max_mps;        /* |leg speed|, m/s */
    double accel_max_mps2;       /* |leg acceleration|, m/s^2 */
} gc_limiter_params;

/* The field gc_limiter_check finds at fault. */
typedef enum gc_limiter_field {
    GC_LIMITER_F_OK = 0,
    GC_LIMITER_F_LEG_MIN,
    GC_LIMITER_F_LEG_MAX,
    GC_LIMITER_F_SPEED,
    GC_LIMITER_F_ACCEL
} gc_limiter_field;

/* Checks the limits: leg_min_m finite and positive, leg_max_m finite and above it by more than
 * 4 um (the limiter keeps 1 um inside each end), speed and acceleration finite and positive. Returns GC_LIMITER_F_OK (0), or
 * the first field at fault with a message about it in err. */
gc_limiter_field gc_limiter_check(const gc_limiter_params *p, char *err, size_t err_len);

#endif
