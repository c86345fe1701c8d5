/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_limiter: the actuator-space limits hold strictly, and the limiter is transparent when it can be.
 * Limits as in plugin.conf: stroke [1.727, 2.134] m, 0.6 m/s, 8 m/s^2, 500 Hz. Speeds and accelerations
 * are measured as finite differences of the commanded lengths, exactly as a drive would see them. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "motion/gc_limiter.h"
#include "gc_testutil.h"

#define DT_S (1.0 / 500.0)
static const gc_limiter_params LIM = {1.727, 2.134, 0.6, 8.0};
#define MID_M 1.9305

typedef struct tracker {
    double L[GC_LEGS], v[GC_LEGS];
    double worst_v, worst_a, lo, hi;
    int n;
} tracker;

static void track(tracker *t, const double L[GC_LEGS])
{
    for (int i = 0; i < GC_LEGS; i++) {
        const double v = (L[i] - t->L[i]) / DT_S, a = (v - t->v[i]) / DT_S;
        t->worst_v = fmax(t->worst_v, fabs(v));
        if (t->n > 0)
            t->worst_a = fmax(t->worst_a, fabs(a));
        t->lo = fmin(t->lo, L[i]);
        t->hi = fmax(t->hi, L[i]);
        t->L[i] = L[i];
        t->v[i] = v;
    }
    t->n++;
}

/* A limiter with every leg at rest at MID_M, its tracker, and the command Ld set to Ld_m on every leg. */
static void start(gc_limiter *l, tracker *t, double Ld[GC_LEGS], double Ld_m)
{
    double L0[GC_LEGS];
    char err[128];
    for (int i = 0; i < GC_LEGS; i++) {
        L0[i] = MID_M;
        Ld[i] = Ld_m;
    }
    assert_int_equal(gc_limiter_init(l, &LIM, DT_S, L0, err, sizeof err), 0);
    memset(t, 0, sizeof *t);
    memcpy(t->L, L0, sizeof L0);
    t->lo = 1e9;
    t->hi = -1e9;
}

/* One limiter step towards Ld, the output L tracked; returns the step's limited-leg mask. */
static unsigned step(gc_limiter *l, tracker *t, const double Ld[GC_LEGS], double L[GC_LEGS])
{
    const unsigned lim = gc_limiter_step(l, Ld, L);
    track(t, L);
    return lim;
}

static void assert_within_limits(const tracker *t)
{
    assert_true(t->lo >= LIM.leg_min_m && t->hi <= LIM.leg_max_m);
    assert_true(t->worst_v <= LIM.speed_max_mps);
    assert_true(t->worst_a <= LIM.accel_max_mps2);
}

/* A smooth command inside every limit comes out bit for bit. */
static void test_transparent_inside_limits(void **state)
{
    (void)state;
    gc_limiter l;
    tracker t;
    double Ld[GC_LEGS], L[GC_LEGS];
    start(&l, &t, Ld, MID_M);
    for (int k = 1; k < 20000; k++) {
        /* 0.05 m (1 - cos) at 1..2.5 rad/s: at rest at the start, <= 0.13 m/s, <= 0.32 m/s^2 */
        for (int i = 0; i < GC_LEGS; i++)
            Ld[i] = MID_M + 0.05 * (1.0 - cos((1.0 + 0.3 * i) * k * DT_S));
        assert_int_equal(gc_limiter_step(&l, Ld, L), 0);
        for (int i = 0; i < GC_LEGS; i++)
            assert_true(L[i] == Ld[i]);
    }
}

/* Wild targets (jumps anywhere in and beyond the stroke, NaN) never break a limit. */
static void test_random_targets_respect_limits(void **state)
{
    (void)state;
    gc_limiter l;
    tracker t;
    uint64_t rng = 42;
    double Ld[GC_LEGS], L[GC_LEGS], vd[GC_LEGS] = {0}; /* desired lengths, m, and their rates, m/s */
    start(&l, &t, Ld, MID_M);
    int limited_steps = 0;
    for (int k = 0; k < 300000; k++) {
        for (int i = 0; i < GC_LEGS; i++) {
            const double u = test_uniform(&rng);
            if (u < 0.0001) {
                Ld[i] = 1.2 + 1.5 * test_uniform(&rng); /* a jump, often beyond a stop */
            } else if (u < 0.00011) {
                Ld[i] = NAN;
            } else {
                if (!isfinite(Ld[i]))
                    Ld[i] = MID_M;
                /* a smooth random motion: random acceleration up to 3 m/s^2, rate pulled to centre */
                vd[i] += (6.0 * (test_uniform(&rng) - 0.5) - 2.0 * (Ld[i] - MID_M) - 0.5 * vd[i]) * DT_S;
                Ld[i] += vd[i] * DT_S;
            }
        }
        limited_steps += step(&l, &t, Ld, L) != 0u;
    }
    print_message("random targets: %d of 300000 steps limited; legs [%.7f, %.7f] m, |v| <= %.7f m/s, "
                  "|a| <= %.6f m/s^2\n",
                  limited_steps, t.lo, t.hi, t.worst_v, t.worst_a);
    assert_within_limits(&t);
    /* the test exercised both the limits and free tracking */
    assert_true(limited_steps > 30000 && limited_steps < 270000);
}

/* Commanded far beyond the top stop: the leg runs at full speed, brakes at the acceleration limit and
 * stops at the stop (within the 1 um margin), never beyond. */
static void test_brakes_ahead_of_stop(void **state)
{
    (void)state;
    gc_limiter l;
    tracker t;
    double Ld[GC_LEGS], L[GC_LEGS];
    start(&l, &t, Ld, 5.0);
    for (int k = 0; k < 1000; k++)
        step(&l, &t, Ld, L);
    assert_within_limits(&t);
    assert_true(t.worst_v > 0.999 * LIM.speed_max_mps);
    assert_true(fabs(L[0] - LIM.leg_max_m) < 2e-6 && L[0] < LIM.leg_max_m);
    assert_true(fabs(t.v[0]) < 1e-9);
}

/* A 0.2 m jump of the command: no overshoot beyond one step of a_max dt^2, and close to the minimum
 * time of a trapezoidal profile, t = d/v + v/a = 0.2/0.6 + 0.6/8 = 0.4083 s. */
static void test_jump_is_time_optimal_without_overshoot(void **state)
{
    (void)state;
    gc_limiter l;
    tracker t;
    double Ld[GC_LEGS], L[GC_LEGS];
    start(&l, &t, Ld, MID_M + 0.2);
    double overshoot = 0.0;
    int arrived = -1;
    for (int k = 0; k < 1000; k++) {
        unsigned lim = step(&l, &t, Ld, L);
        overshoot = fmax(overshoot, L[0] - Ld[0]);
        if (arrived < 0 && lim == 0u)
            arrived = k + 1;
    }
    const double t_min = 0.2 / 0.6 + 0.6 / 8.0;
    print_message("0.2 m jump: arrived after %.4f s (minimum %.4f s), overshoot %.2e m\n", arrived * DT_S, t_min,
                  overshoot);
    assert_within_limits(&t);
    assert_true(arrived > 0 && arrived * DT_S < t_min * 1.03 + 3 * DT_S);
    assert_true(overshoot <= LIM.accel_max_mps2 * DT_S * DT_S);
    assert_true(L[0] == Ld[0]);
}

/* One leg saturating does not touch the other five: they follow their commands bit for bit. */
static void test_saturating_leg_does_not_scale_others(void **state)
{
    (void)state;
    gc_limiter l;
    tracker t;
    double Ld[GC_LEGS], L[GC_LEGS];
    start(&l, &t, Ld, MID_M);
    for (int k = 1; k < 5000; k++) {
        for (int i = 1; i < GC_LEGS; i++) /* at rest at the start, <= 0.15 m/s, <= 0.3 m/s^2 */
            Ld[i] = MID_M + 0.015 * (1.0 - cos(2.0 * k * DT_S)) * i; /* up to +0.15 m: inside */
        Ld[0] = MID_M - 0.5 * (1.0 - cos(2.0 * k * DT_S));           /* 1 m down: past the stop, 1 m/s: above v_max */
        const unsigned lim = step(&l, &t, Ld, L);
        assert_true((lim & ~1u) == 0u);
        for (int i = 1; i < GC_LEGS; i++)
            assert_true(L[i] == Ld[i]);
    }
    assert_within_limits(&t);
}

/* A speed cap set while a leg runs at full speed: it slows at the acceleration limit to the cap, then
 * holds it; removing the cap lets it speed up again. */
static void test_speed_cap(void **state)
{
    (void)state;
    gc_limiter l;
    tracker t;
    double Ld[GC_LEGS], L[GC_LEGS];
    start(&l, &t, Ld, 1.73); /* far down: full speed */
    for (int k = 0; k < 100; k++)
        step(&l, &t, Ld, L);
    assert_true(fabs(t.v[0]) > 0.59);
    gc_limiter_set_speed_cap(&l, 0.05);
    int settled = -1;
    for (int k = 0; k < 200; k++) {
        step(&l, &t, Ld, L);
        if (settled < 0 && fabs(fabs(t.v[0]) - 0.05) < 1e-9)
            settled = k + 1;
    }
    assert_within_limits(&t);
    /* from 0.6 to 0.05 m/s at 8 m/s^2: 0.069 s = 35 steps */
    assert_true(settled >= 34 && settled <= 36);
    assert_true(fabs(t.v[0]) <= 0.05 + 1e-9);
    gc_limiter_set_speed_cap(&l, 0.0); /* removed */
    for (int k = 0; k < 100; k++)
        step(&l, &t, Ld, L);
    assert_within_limits(&t);
}

static void test_rejects_bad_limits(void **state)
{
    (void)state;
    gc_limiter l;
    char err[128];
    double L0[GC_LEGS] = {MID_M, MID_M, MID_M, MID_M, MID_M, MID_M};
    gc_limiter_params p = LIM;
    p.leg_max_m = p.leg_min_m;
    assert_int_equal(gc_limiter_init(&l, &p, DT_S, L0, err, sizeof err), -1);
    p = LIM;
    p.speed_max_mps = 0.0;
    assert_int_equal(gc_limiter_init(&l, &p, DT_S, L0, err, sizeof err), -1);
    p = LIM;
    p.accel_max_mps2 = NAN;
    assert_int_equal(gc_limiter_init(&l, &p, DT_S, L0, err, sizeof err), -1);
    L0[3] = 2.2;
    assert_int_equal(gc_limiter_init(&l, &LIM, DT_S, L0, err, sizeof err), -1);
    assert_non_null(strstr(err, "leg 4"));
}

/* gc_limiter_hold: the held leg outputs the given length (clamped into the stroke) at rest, is not
 * counted as limited, and moves on from rest within the limits; the other legs are untouched. */
static void test_hold_leg(void **state)
{
    (void)state;
    gc_limiter l;
    double L0[GC_LEGS], L[GC_LEGS], Ld[GC_LEGS];
    for (int i = 0; i < GC_LEGS; i++)
        L0[i] = Ld[i] = MID_M;
    char err[128];
    assert_int_equal(gc_limiter_init(&l, &LIM, DT_S, L0, err, sizeof err), 0);
    gc_limiter_hold(&l, 4, 1.80);
    assert_int_equal(gc_limiter_step(&l, Ld, L), 0u);
    assert_true(L[4] == 1.80);
    for (int i = 0; i < GC_LEGS; i++)
        if (i != 4)
            assert_true(L[i] == MID_M);
    gc_limiter_hold(&l, 1, 0.5); /* outside the stroke: clamped to the tightened bottom */
    gc_limiter_step(&l, Ld, L);
    assert_true(L[1] >= LIM.leg_min_m && L[1] < LIM.leg_min_m + 2e-6);
    /* leg 4 released: from rest at 1.80 towards 1.9305 m, the first step at most a_max dt^2 */
    assert_true(L[4] > 1.80 && L[4] - 1.80 <= LIM.accel_max_mps2 * DT_S * DT_S * (1 + 1e-9));
    gc_limiter_hold(&l, 7, 1.8); /* out of range: ignored */
    gc_limiter_hold(&l, 0, NAN); /* not finite: ignored */
    gc_limiter_step(&l, Ld, L);
    assert_true(L[0] == MID_M);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_transparent_inside_limits),
        cmocka_unit_test(test_hold_leg),
        cmocka_unit_test(test_random_targets_respect_limits),
        cmocka_unit_test(test_brakes_ahead_of_stop),
        cmocka_unit_test(test_jump_is_time_optimal_without_overshoot),
        cmocka_unit_test(test_saturating_leg_does_not_scale_others),
        cmocka_unit_test(test_speed_cap),
        cmocka_unit_test(test_rejects_bad_limits),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
