/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_limiter: holds each leg inside its stroke, speed and acceleration limits, braking ahead of a stop. */
#include "motion/gc_limiter.h"

#include <math.h>
#include <string.h>

#include "util/gc_err.h"
#include "util/gc_math.h"

#define LIM_MARGIN_M   1e-6 /* length margin inside the configured stroke, m */
#define LIM_MARGIN_REL 1e-6 /* relative margin on speed and acceleration, - */

gc_limiter_field gc_limiter_check(const gc_limiter_params *p, char *err, size_t err_len)
{
    if (!(p->leg_min_m > 0.0) || !isfinite(p->leg_min_m))
        return gc_errf(err, err_len, "%g m must be positive", p->leg_min_m), GC_LIMITER_F_LEG_MIN;
    if (!(p->leg_max_m - p->leg_min_m > 4.0 * LIM_MARGIN_M) || !isfinite(p->leg_max_m))
        return gc_errf(err, err_len, "%g m must be above leg_min_m = %g m (by more than the limiter's %g um margins)",
                       p->leg_max_m, p->leg_min_m, 4.0 * LIM_MARGIN_M * 1e6),
               GC_LIMITER_F_LEG_MAX;
    if (!(p->speed_max_mps > 0.0) || !isfinite(p->speed_max_mps))
        return gc_errf(err, err_len, "%g m/s must be positive", p->speed_max_mps), GC_LIMITER_F_SPEED;
    if (!(p->accel_max_mps2 > 0.0) || !isfinite(p->accel_max_mps2))
        return gc_errf(err, err_len, "%g m/s^2 must be positive", p->accel_max_mps2), GC_LIMITER_F_ACCEL;
    return GC_LIMITER_F_OK;
}

int gc_limiter_init(gc_limiter *l, const gc_limiter_params *p, double dt_s, const double L0_m[GC_LEGS], char *err,
                    size_t err_len)
{
    static const char *const FIELD[] = {"", "leg_min_m", "leg_max_m", "speed_max_mps", "accel_max_mps2"};
    memset(l, 0, sizeof *l);
    char why[160];
    const gc_limiter_field f = gc_limiter_check(p, why, sizeof why);
    if (f != GC_LIMITER_F_OK)
        return gc_errf(err, err_len, "limiter %s: %s", FIELD[f], why);
    if (!(dt_s > 0.0))
        return gc_errf(err, err_len, "limiter step %g s must be positive", dt_s);
    l->lo_m = p->leg_min_m + LIM_MARGIN_M;
    l->hi_m = p->leg_max_m - LIM_MARGIN_M;
    l->v_max_mps = p->speed_max_mps * (1.0 - LIM_MARGIN_REL);
    l->a_max_mps2 = p->accel_max_mps2 * (1.0 - LIM_MARGIN_REL);
    l->v_cap_mps = l->v_max_mps;
    l->dt_s = dt_s;
    for (int i = 0; i < GC_LEGS; i++) {
        if (!(L0_m[i] >= l->lo_m && L0_m[i] <= l->hi_m))
            return gc_errf(err, err_len, "leg %d starts at %.6f m, outside [%g, %g] m", i + 1, L0_m[i], p->leg_min_m,
                           p->leg_max_m);
        l->L_m[i] = L0_m[i];
        l->Ld_prev_m[i] = L0_m[i];
    }
    return 0;
}

void gc_limiter_set_speed_cap(gc_limiter *l, double v_cap_mps)
{
    l->v_cap_mps = (v_cap_mps > 0.0 && v_cap_mps < l->v_max_mps) ? v_cap_mps : l->v_max_mps;
}

/* Largest speed (m/s) from which a leg surely stops within d_m at the acceleration limit, in whole
 * steps: moving at v this step and v - a dt, v - 2 a dt, ... after it covers at most v dt + v^2/(2a),
 * so vb solves vb^2/(2a) + vb dt = d. */
static double brake_speed(const gc_limiter *l, double d_m)
{
    const double h = l->a_max_mps2 * l->dt_s;
    return d_m > 0.0 ? -h + sqrt(h * h + 2.0 * l->a_max_mps2 * d_m) : 0.0;
}

static unsigned limit_leg(gc_limiter *l, int i, double Ld_m, double *L_out_m)
{
    const double dt = l->dt_s, L = l->L_m[i], v_prev = l->v_mps[i];
    const double target_m = gc_clamp(Ld_m, l->lo_m, l->hi_m);
    const double v_target = gc_clamp((Ld_m - l->Ld_prev_m[i]) / dt, -l->v_max_mps, l->v_max_mps);
    l->Ld_prev_m[i] = Ld_m;

    /* Exact tracking, unless that approaches the target faster than one can stop on it. */
    const double e_m = target_m - L;
    double v_want = e_m / dt;
    if (e_m > 0.0)
        v_want = fmin(v_want, v_target + brake_speed(l, e_m));
    else if (e_m < 0.0)
        v_want = fmax(v_want, v_target - brake_speed(l, -e_m));

    /* the speed cap: above it, slow down at the acceleration limit */
    const double dv = l->a_max_mps2 * dt;
    const double cap_hi = fmax(l->v_cap_mps, v_prev - dv), cap_lo = fmin(-l->v_cap_mps, v_prev + dv);
    const double v_hi = fmin(fmin(v_prev + dv, fmin(l->v_max_mps, cap_hi)), brake_speed(l, l->hi_m - L));
    const double v_lo = fmax(fmax(v_prev - dv, fmax(-l->v_max_mps, cap_lo)), -brake_speed(l, L - l->lo_m));
    /* v_lo <= v_hi holds by construction (see the header); if round-off ever inverts them, the stop wins. */
    const double v = fmin(fmax(v_want, v_lo), v_hi);

    if (v == e_m / dt && target_m == Ld_m) {
        l->L_m[i] = Ld_m; /* followed exactly: no round-off from L + v dt */
        l->v_mps[i] = v;
        *L_out_m = Ld_m;
        return 0u;
    }
    l->L_m[i] = gc_clamp(L + v * dt, l->lo_m, l->hi_m);
    l->v_mps[i] = (l->L_m[i] - L) / dt;
    *L_out_m = l->L_m[i];
    return 1u << i;
}

void gc_limiter_hold(gc_limiter *l, int i, double L_m)
{
    if (i < 0 || i >= GC_LEGS || !isfinite(L_m))
        return;
    l->L_m[i] = l->Ld_prev_m[i] = gc_clamp(L_m, l->lo_m, l->hi_m);
    l->v_mps[i] = 0.0;
    l->held |= 1u << i;
}

unsigned gc_limiter_step(gc_limiter *l, const double Ld_m[GC_LEGS], double L_m[GC_LEGS])
{
    unsigned limited = 0u;
    const unsigned held = l->held;
    l->held = 0u;
    for (int i = 0; i < GC_LEGS; i++) {
        if (held >> i & 1u) {
            L_m[i] = l->L_m[i];
            continue;
        }
        const double Ld = isfinite(Ld_m[i]) ? Ld_m[i] : l->Ld_prev_m[i];
        limited |= limit_leg(l, i, Ld, &L_m[i]);
    }
    return limited;
}
