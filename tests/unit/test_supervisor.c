/* gc_supervisor with the real actuator limiter in the loop: every transition, the ramp times, and the
 * legs within their limits through all of them (plugin.conf's stroke and limits, 500 Hz). */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "motion/gc_limiter.h"
#include "drives/gc_supervisor.h"
#include "gustcue/gustcue.h"

#define DT_S (1.0 / 500.0)
static const gc_limiter_params LIM = {1.727, 2.134, 0.6, 8.0};
#define NEUTRAL_M 1.9305
#define PARK_M 1.737 /* 10 mm above the bottom of the stroke */
#define RAMP_MPS 0.1

typedef struct rig {
    gc_supervisor sup;
    gc_limiter lim;
    double legs[GC_LEGS], v[GC_LEGS], worst_v, worst_a, lo, hi;
    gc_supervisor_in in;
    gc_supervisor_out out;
    double t_s;
} rig;

static void rig_init(rig *r, int with_drives)
{
    memset(r, 0, sizeof *r);
    gc_supervisor_params p = {.with_drives = with_drives, .ramp_speed_mps = RAMP_MPS, .watchdog_s = 0.2,
                              .settle_m = 1e-6};
    for (int i = 0; i < GC_LEGS; i++) {
        p.park_legs_m[i] = PARK_M;
        p.neutral_legs_m[i] = NEUTRAL_M;
        r->legs[i] = with_drives ? PARK_M : NEUTRAL_M;
    }
    gc_supervisor_init(&r->sup, &p);
    char err[128];
    assert_int_equal(gc_limiter_init(&r->lim, &LIM, DT_S, r->legs, err, sizeof err), 0);
    r->lo = 1e9;
    r->hi = -1e9;
    r->in.legs_m = r->legs;
}

/* One motion step as the plugin will do it: supervisor, then the limiter towards its target. */
static void rig_step(rig *r)
{
    gc_supervisor_step(&r->sup, &r->in, &r->out);
    double target[GC_LEGS];
    for (int i = 0; i < GC_LEGS; i++) /* the chain's legs: neutral plus a slow 2 cm motion */
        target[i] = r->out.run_chain ? NEUTRAL_M + 0.02 * (1.0 - cos(1.0 * r->t_s)) :
                    r->out.target_legs_m ? r->out.target_legs_m[i] : r->legs[i];
    gc_limiter_set_speed_cap(&r->lim, r->out.speed_cap_mps);
    double L[GC_LEGS];
    gc_limiter_step(&r->lim, target, L);
    for (int i = 0; i < GC_LEGS; i++) {
        const double v = (L[i] - r->legs[i]) / DT_S, a = (v - r->v[i]) / DT_S;
        r->worst_v = fmax(r->worst_v, fabs(v));
        r->worst_a = fmax(r->worst_a, fabs(a));
        r->lo = fmin(r->lo, L[i]);
        r->hi = fmax(r->hi, L[i]);
        r->legs[i] = L[i];
        r->v[i] = v;
    }
    r->t_s += DT_S;
}

/* Steps until the state is st (at most max_s); returns the time it took. */
static double run_until(rig *r, uint32_t st, double max_s)
{
    const double t0 = r->t_s;
    while (r->out.state != st && r->t_s - t0 < max_s)
        rig_step(r);
    assert_int_equal(r->out.state, st);
    return r->t_s - t0;
}

static void assert_limits(const rig *r)
{
    assert_true(r->lo >= LIM.leg_min_m && r->hi <= LIM.leg_max_m);
    assert_true(r->worst_v <= LIM.speed_max_mps && r->worst_a <= LIM.accel_max_mps2);
}

static void test_without_drives(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 0);
    rig_step(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_ACTIVE);
    assert_true(r.out.run_chain);
    r.in.paused = 1;
    rig_step(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_HOLD);
    r.in.drive_faults = 1u; /* no drives: nothing to fault */
    rig_step(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_HOLD);
}

/* Connecting holds the legs; engaging ramps park -> neutral at the ramp speed (0.1935 m at 0.1 m/s:
 * 1.935 s plus the acceleration phases, a few ms); then ACTIVE follows the chain. */
static void test_engage(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 1);
    for (int k = 0; k < 100; k++)
        rig_step(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_CONNECTING);
    assert_true(r.out.enable_drives && !r.out.run_chain && r.legs[0] == PARK_M);
    r.in.drives_ready = 1;
    rig_step(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_ENGAGING);
    const double t = run_until(&r, GUSTCUE_STATE_ACTIVE, 5.0);
    const double t_min = (NEUTRAL_M - PARK_M) / RAMP_MPS;
    print_message("engage: %.3f s (ramp alone %.3f s), peak leg speed %.4f m/s\n", t, t_min, r.worst_v);
    assert_true(t > t_min && t < t_min + 0.1);
    assert_true(r.worst_v <= RAMP_MPS * (1.0 + 1e-6));
    for (int k = 0; k < 1000; k++)
        rig_step(&r);
    assert_true(r.out.run_chain);
    assert_limits(&r);
}

static void engage(rig *r)
{
    r->in.drives_ready = 1;
    run_until(r, GUSTCUE_STATE_ACTIVE, 5.0);
    for (int k = 0; k < 500; k++)
        rig_step(r);
}

/* A drive fault while active: park at the ramp speed, then FAULT (latched, drives disabled); a reset
 * while the fault remains does nothing; after it clears, a reset re-connects. */
static void test_fault_parks_and_latches(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 1);
    engage(&r);
    r.in.drive_faults = 1u << 3;
    r.worst_v = 0.0; /* the park's own peak speed */
    rig_step(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_PARKING);
    const double t = run_until(&r, GUSTCUE_STATE_FAULT, 5.0);
    print_message("fault -> parked in %.3f s, peak leg speed %.4f m/s\n", t, r.worst_v);
    /* both sides: the chain's legs are at or above neutral (0.02 m/s at most, under the cap), so the park
     * covers at least NEUTRAL - PARK at no more than the ramp speed (1 ppm: the limiter's margin), and at
     * most 0.04 m more plus the acceleration phases. A park without the cap runs at 0.6 m/s: 0.33 s. */
    assert_true(t >= (NEUTRAL_M - PARK_M) / RAMP_MPS);
    assert_true(t < (NEUTRAL_M + 0.04 - PARK_M) / RAMP_MPS + 0.2);
    assert_true(r.worst_v <= RAMP_MPS * (1.0 + 1e-6));
    assert_true(r.worst_v >= RAMP_MPS * (1.0 - 1e-5)); /* it did ramp at the cap, not below it */
    assert_int_equal(r.out.latched_faults, 1u << 3);
    assert_false(r.out.enable_drives);
    r.in.reset = 1;
    rig_step(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_FAULT); /* still faulted */
    r.in.drive_faults = 0;
    rig_step(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_CONNECTING);
    r.in.reset = 0;
    engage(&r);
    assert_limits(&r);
}

/* ACTIVE lifts the ramp's speed cap: a 0.1 m step of the chain's legs then runs at the full leg speed
 * (0.6 m/s, reached after 0.075 s and 22.5 mm at 8 m/s^2, well inside the 0.1 m), 6x the ramp speed. */
static void test_speed_cap_lifted_when_active(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 1);
    engage(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_ACTIVE);
    double target[GC_LEGS], L[GC_LEGS], peak_mps = 0.0;
    for (int i = 0; i < GC_LEGS; i++)
        target[i] = NEUTRAL_M + 0.1;
    for (int k = 0; k < 200; k++) { /* rig_step with the step in place of the chain's slow motion */
        gc_supervisor_step(&r.sup, &r.in, &r.out);
        assert_true(r.out.run_chain);
        gc_limiter_set_speed_cap(&r.lim, r.out.speed_cap_mps);
        gc_limiter_step(&r.lim, target, L);
        peak_mps = fmax(peak_mps, fabs(r.lim.v_mps[0]));
    }
    assert_true(peak_mps >= LIM.speed_max_mps * (1.0 - 1e-5)); /* the limiter keeps 1 ppm below the limit */
    assert_true(fabs(L[0] - target[0]) <= 1e-9);                /* and it got there */
}

/* Host silence beyond the watchdog parks (PARKED, not FAULT); shutdown parks too. */
static void test_watchdog_and_shutdown(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 1);
    engage(&r);
    r.in.since_host_s = 0.25;
    rig_step(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_PARKING);
    run_until(&r, GUSTCUE_STATE_PARKED, 5.0);
    r.in.since_host_s = 0.0;
    for (int k = 0; k < 100; k++)
        rig_step(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_PARKED); /* no restart without the host asking */
    r.in.reset = 1;
    rig_step(&r);
    r.in.reset = 0;
    engage(&r);
    r.in.shutdown = 1;
    rig_step(&r);
    assert_int_equal(r.out.state, GUSTCUE_STATE_PARKING);
    run_until(&r, GUSTCUE_STATE_PARKED, 5.0);
    assert_true(fabs(r.legs[0] - PARK_M) <= 1e-6);
    assert_limits(&r);
}

/* A fault at full speed: the leg first slows at the acceleration limit, then ramps at the cap. */
static void test_fault_at_speed_respects_accel(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 1);
    engage(&r);
    /* drive the chain legs hard: replace the chain target by a fast move for a while */
    double target[GC_LEGS], L[GC_LEGS];
    for (int i = 0; i < GC_LEGS; i++)
        target[i] = 2.12;
    for (int k = 0; k < 40; k++)
        gc_limiter_step(&r.lim, target, L);
    memcpy(r.legs, L, sizeof L);
    memcpy(r.v, r.lim.v_mps, sizeof r.v); /* the rig's finite differences continue from the limiter's state */
    r.worst_v = r.worst_a = 0.0;
    const double v0_mps = fabs(r.lim.v_mps[0]);
    r.in.drive_faults = 1u;
    run_until(&r, GUSTCUE_STATE_FAULT, 10.0);
    print_message("fault at %.3f m/s: parked with peak |a| %.4f m/s^2\n", v0_mps, r.worst_a);
    assert_true(r.worst_a <= LIM.accel_max_mps2);
    assert_true(r.worst_a > 1.0); /* it did have to brake */
}

/* A drive that cannot move (not enabled: idle) does not hold up the end of a park: the others arrive
 * at the park pose in the ramp's time, the idle leg stays where it is, and the park still ends. */
static void test_idle_leg_does_not_hold_up_the_park(void **state)
{
    (void)state;
    rig r;
    rig_init(&r, 1);
    r.in.drives_ready = 1;
    run_until(&r, GUSTCUE_STATE_ACTIVE, 5.0);
    /* leg 2's drive faults and stops where it is; the limiter is told so every step (as the plugin does) */
    const double stopped_m = r.legs[2];
    r.in.drive_faults = 1u << 2;
    r.in.idle_legs = 1u << 2;
    while (r.out.state != GUSTCUE_STATE_FAULT && r.t_s < 30.0) {
        gc_limiter_hold(&r.lim, 2, stopped_m);
        rig_step(&r);
    }
    assert_int_equal(r.out.state, GUSTCUE_STATE_FAULT);
    for (int i = 0; i < GC_LEGS; i++)
        assert_true(fabs(r.legs[i] - (i == 2 ? stopped_m : PARK_M)) <= 1e-6);
    /* without the idle mask the same park would never end */
    rig_init(&r, 1);
    r.in.drives_ready = 1;
    run_until(&r, GUSTCUE_STATE_ACTIVE, 5.0);
    r.in.drive_faults = 1u << 2;
    const double t0 = r.t_s;
    while (r.t_s - t0 < 5.0) {
        gc_limiter_hold(&r.lim, 2, stopped_m);
        rig_step(&r);
    }
    assert_int_equal(r.out.state, GUSTCUE_STATE_PARKING);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_without_drives),
        cmocka_unit_test(test_engage),
        cmocka_unit_test(test_fault_parks_and_latches),
        cmocka_unit_test(test_speed_cap_lifted_when_active),
        cmocka_unit_test(test_watchdog_and_shutdown),
        cmocka_unit_test(test_fault_at_speed_respects_accel),
        cmocka_unit_test(test_idle_leg_does_not_hold_up_the_park),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
