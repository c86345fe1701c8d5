/* gc_limiter_params: the leg limits of the limiter block (gc_limiter), apart from its leg state so that
 * a configuration loader can hold them without the limiter. */
#ifndef GC_LIMITER_PARAMS_H
#define GC_LIMITER_PARAMS_H

typedef struct gc_limiter_params {
    double leg_min_m, leg_max_m;  /* stroke, m */
    double speed_max_mps;         /* |leg speed|, m/s */
    double accel_max_mps2;        /* |leg acceleration|, m/s^2 */
} gc_limiter_params;

#endif
