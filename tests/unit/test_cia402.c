/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_cia402: statusword decoding (every mask/value of REFERENCE 7), the controlword sequences against an
 * emulated CiA 402 drive (enable, fault reset with its rising edge, quick stop, disable), and the
 * leg-length <-> counts conversion with saturation. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <string.h>

#include "drives/gc_cia402.h"

/* ---- decoding ---- */

static void test_decode_reference_values(void **state)
{
    (void)state;
    const struct {
        uint16_t sw;
        gc_cia402_state s;
    } c[] = {
        /* the values of REFERENCE 7 */
        {0x0000, GC_402_NOT_READY},
        {0x0040, GC_402_SWITCH_ON_DISABLED},
        {0x0021, GC_402_READY_TO_SWITCH_ON},
        {0x0023, GC_402_SWITCHED_ON},
        {0x0027, GC_402_OPERATION_ENABLED},
        {0x0007, GC_402_QUICK_STOP_ACTIVE},
        {0x000F, GC_402_FAULT_REACTION_ACTIVE},
        {0x0008, GC_402_FAULT},
        /* as drives send them: remote, voltage enabled, warning, target reached, CSP bits */
        {0x0250, GC_402_SWITCH_ON_DISABLED},
        {0x0270, GC_402_SWITCH_ON_DISABLED}, /* bit 5 is outside the 0x4F mask */
        {0x0231, GC_402_READY_TO_SWITCH_ON},
        {0x02B1, GC_402_READY_TO_SWITCH_ON}, /* warning */
        {0x0233, GC_402_SWITCHED_ON},
        {0x1637, GC_402_OPERATION_ENABLED},
        {0x3637, GC_402_OPERATION_ENABLED}, /* following error bit */
        {0x0217, GC_402_QUICK_STOP_ACTIVE},
        {0x021F, GC_402_FAULT_REACTION_ACTIVE},
        {0x023F, GC_402_FAULT_REACTION_ACTIVE},
        {0x0218, GC_402_FAULT},
        {0x0238, GC_402_FAULT},
        {0x0010, GC_402_NOT_READY},
        /* matching no state */
        {0x0001, GC_402_UNKNOWN},
        {0x0067, GC_402_UNKNOWN},
        {0x0048, GC_402_UNKNOWN},
    };
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        if (gc_cia402_decode(c[i].sw) != c[i].s)
            fail_msg("statusword 0x%04X: %s, want %s", c[i].sw, gc_cia402_state_name(gc_cia402_decode(c[i].sw)),
                     gc_cia402_state_name(c[i].s));
    }
    assert_string_equal(gc_cia402_state_name(GC_402_OPERATION_ENABLED), "operation enabled");
    assert_string_equal(gc_cia402_state_name(GC_402_UNKNOWN), "unknown");
}

/* The mask/value pairs are mutually exclusive over all 65536 statuswords, and decode returns the one
 * that matches. */
static void test_decode_exhaustive(void **state)
{
    (void)state;
    const struct {
        uint16_t mask, value;
        gc_cia402_state s;
    } t[] = {{0x4F, 0x00, GC_402_NOT_READY},
             {0x4F, 0x40, GC_402_SWITCH_ON_DISABLED},
             {0x6F, 0x21, GC_402_READY_TO_SWITCH_ON},
             {0x6F, 0x23, GC_402_SWITCHED_ON},
             {0x6F, 0x27, GC_402_OPERATION_ENABLED},
             {0x6F, 0x07, GC_402_QUICK_STOP_ACTIVE},
             {0x4F, 0x0F, GC_402_FAULT_REACTION_ACTIVE},
             {0x4F, 0x08, GC_402_FAULT}};
    for (uint32_t sw = 0; sw <= 0xFFFF; sw++) {
        int matches = 0;
        gc_cia402_state want = GC_402_UNKNOWN;
        for (size_t i = 0; i < 8; i++)
            if ((sw & t[i].mask) == t[i].value) {
                matches++;
                want = t[i].s;
            }
        assert_true(matches <= 1);
        assert_int_equal(gc_cia402_decode((uint16_t)sw), want);
    }
}

/* ---- an emulated drive: applies the controlword at the next SYNC, as a CSP drive does ---- */

typedef struct drive_emu {
    gc_cia402_state s;
    int prev_bit7;
    int fault_clearable; /* 0: the fault persists through resets */
    int qs_cycles;       /* quick stop active lasts this many cycles, then switch on disabled */
    int fra_cycles;      /* fault reaction lasts this many cycles, then fault */
    int timer;
    int edges; /* rising edges of bit 7 seen in fault */
} drive_emu;

static uint16_t emu_sw(const drive_emu *e)
{
    switch (e->s) {
    case GC_402_NOT_READY:
        return 0x0000;
    case GC_402_SWITCH_ON_DISABLED:
        return 0x0250;
    case GC_402_READY_TO_SWITCH_ON:
        return 0x0231;
    case GC_402_SWITCHED_ON:
        return 0x0233;
    case GC_402_OPERATION_ENABLED:
        return 0x1637;
    case GC_402_QUICK_STOP_ACTIVE:
        return 0x0217;
    case GC_402_FAULT_REACTION_ACTIVE:
        return 0x021F;
    case GC_402_FAULT:
        return 0x0218;
    default:
        return 0x0001;
    }
}

static void emu_apply(drive_emu *e, uint16_t cw)
{
    const int bit7 = (cw & 0x80) != 0;
    const int rising = bit7 && !e->prev_bit7;
    e->prev_bit7 = bit7;
    const int disable_voltage = !bit7 && !(cw & 0x02);
    const int quick_stop = !bit7 && (cw & 0x06) == 0x02;
    const int shutdown = !bit7 && (cw & 0x07) == 0x06;
    const int switch_on = !bit7 && (cw & 0x0F) == 0x07;
    const int enable_op = !bit7 && (cw & 0x0F) == 0x0F;
    switch (e->s) {
    case GC_402_NOT_READY:
        e->s = GC_402_SWITCH_ON_DISABLED;
        break;
    case GC_402_SWITCH_ON_DISABLED:
        if (shutdown)
            e->s = GC_402_READY_TO_SWITCH_ON;
        break;
    case GC_402_READY_TO_SWITCH_ON:
        if (disable_voltage || quick_stop)
            e->s = GC_402_SWITCH_ON_DISABLED;
        else if (switch_on)
            e->s = GC_402_SWITCHED_ON;
        else if (enable_op)
            e->s = GC_402_OPERATION_ENABLED;
        break;
    case GC_402_SWITCHED_ON:
        if (disable_voltage || quick_stop)
            e->s = GC_402_SWITCH_ON_DISABLED;
        else if (shutdown)
            e->s = GC_402_READY_TO_SWITCH_ON;
        else if (enable_op)
            e->s = GC_402_OPERATION_ENABLED;
        break;
    case GC_402_OPERATION_ENABLED:
        if (disable_voltage)
            e->s = GC_402_SWITCH_ON_DISABLED;
        else if (quick_stop) {
            e->s = GC_402_QUICK_STOP_ACTIVE;
            e->timer = 0;
        } else if (shutdown)
            e->s = GC_402_READY_TO_SWITCH_ON;
        else if (switch_on)
            e->s = GC_402_SWITCHED_ON;
        break;
    case GC_402_QUICK_STOP_ACTIVE:
        if (disable_voltage || ++e->timer >= e->qs_cycles)
            e->s = GC_402_SWITCH_ON_DISABLED;
        break;
    case GC_402_FAULT_REACTION_ACTIVE:
        if (++e->timer >= e->fra_cycles)
            e->s = GC_402_FAULT;
        break;
    case GC_402_FAULT:
        if (rising) {
            e->edges++;
            if (e->fault_clearable)
                e->s = GC_402_SWITCH_ON_DISABLED;
        }
        break;
    default:
        break;
    }
}

static void emu_init(drive_emu *e, gc_cia402_state s)
{
    memset(e, 0, sizeof *e);
    e->s = s;
    e->fault_clearable = 1;
    e->qs_cycles = 3;
    e->fra_cycles = 2;
}

/* A master (fault reset held for hold cycles, wait cycles between edges) and an emulated drive in state s,
 * the master aiming at target. */
static void start(gc_cia402_drive *d, drive_emu *e, unsigned hold, unsigned wait, gc_cia402_state s,
                  gc_cia402_target target)
{
    gc_cia402_init(d, hold, wait);
    emu_init(e, s);
    gc_cia402_set_target(d, target);
}

/* Runs n cycles (statusword -> controlword -> drive), recording the controlwords. */
static void run(gc_cia402_drive *d, drive_emu *e, int n, uint16_t *cw)
{
    for (int k = 0; k < n; k++) {
        cw[k] = gc_cia402_step(d, emu_sw(e));
        emu_apply(e, cw[k]);
    }
}

static void assert_cws(const uint16_t *got, const uint16_t *want, int n)
{
    for (int k = 0; k < n; k++)
        if (got[k] != want[k])
            fail_msg("cycle %d: controlword 0x%02X, want 0x%02X", k, got[k], want[k]);
}

static void test_enable_from_switch_on_disabled(void **state)
{
    (void)state;
    gc_cia402_drive d;
    drive_emu e;
    gc_cia402_init(&d, 0, 0);
    emu_init(&e, GC_402_NOT_READY);
    uint16_t cw[8];
    run(&d, &e, 2, cw); /* target DISABLED: 0x00 while the drive comes up */
    assert_cws(cw, (const uint16_t[]){0x00, 0x00}, 2);
    assert_int_equal(e.s, GC_402_SWITCH_ON_DISABLED);
    gc_cia402_set_target(&d, GC_402_TARGET_ENABLED);
    run(&d, &e, 6, cw);
    assert_cws(cw, (const uint16_t[]){0x06, 0x07, 0x0F, 0x0F, 0x0F, 0x0F}, 6);
    assert_int_equal(e.s, GC_402_OPERATION_ENABLED);
    assert_int_equal(d.state, GC_402_OPERATION_ENABLED);
    assert_int_equal(d.fault_resets, 0);
}

/* Fault reset: a 0x00 frame, then 0x80 (the rising edge) held for the hold cycles, then back. */
static void test_fault_reset_sequence(void **state)
{
    (void)state;
    gc_cia402_drive d;
    drive_emu e;
    uint16_t cw[10];
    start(&d, &e, 2, 0, GC_402_FAULT, GC_402_TARGET_ENABLED);
    run(&d, &e, 8, cw);
    assert_cws(cw, (const uint16_t[]){0x00, 0x80, 0x80, 0x00, 0x06, 0x07, 0x0F, 0x0F}, 8);
    assert_int_equal(e.s, GC_402_OPERATION_ENABLED);
    assert_int_equal(e.edges, 1);
    assert_int_equal(d.fault_resets, 1);
    /* hold of one cycle */
    start(&d, &e, 1, 0, GC_402_FAULT, GC_402_TARGET_ENABLED);
    run(&d, &e, 7, cw);
    assert_cws(cw, (const uint16_t[]){0x00, 0x80, 0x00, 0x06, 0x07, 0x0F, 0x0F}, 7);
    assert_int_equal(e.s, GC_402_OPERATION_ENABLED);
    /* the 0x80 follows a 0x00 frame even when the previous controlword was enable operation */
    start(&d, &e, 1, 0, GC_402_OPERATION_ENABLED, GC_402_TARGET_ENABLED);
    run(&d, &e, 2, cw);
    e.s = GC_402_FAULT_REACTION_ACTIVE; /* the drive trips */
    e.timer = 0;
    run(&d, &e, 10, cw);
    assert_cws(cw, (const uint16_t[]){0x00, 0x00, 0x00, 0x80, 0x00, 0x06, 0x07, 0x0F, 0x0F, 0x0F}, 10);
    assert_int_equal(e.s, GC_402_OPERATION_ENABLED);
}

/* A fault that stays after the edge: 0x00 for the wait cycles, then another edge. */
static void test_fault_reset_repeats_when_fault_persists(void **state)
{
    (void)state;
    gc_cia402_drive d;
    drive_emu e;
    uint16_t cw[32];
    gc_cia402_init(&d, 1, 5);
    emu_init(&e, GC_402_FAULT);
    e.fault_clearable = 0;
    gc_cia402_set_target(&d, GC_402_TARGET_ENABLED);
    run(&d, &e, 16, cw);
    assert_cws(cw,
               (const uint16_t[]){0x00, 0x80, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80,
                                  0x00, 0x00},
               16);
    assert_int_equal(e.edges, 3);
    assert_int_equal(d.fault_resets, 3);
    /* the drive recovers: the sequence goes on to operation enabled */
    e.fault_clearable = 1;
    run(&d, &e, 12, cw);
    assert_int_equal(e.s, GC_402_OPERATION_ENABLED);
    /* a fault is not reset towards DISABLED or QUICK_STOP: it stays latched for the supervisor */
    gc_cia402_init(&d, 1, 5);
    emu_init(&e, GC_402_FAULT);
    run(&d, &e, 10, cw);
    for (int k = 0; k < 10; k++)
        assert_int_equal(cw[k], 0x00);
    gc_cia402_set_target(&d, GC_402_TARGET_QUICK_STOP);
    run(&d, &e, 10, cw);
    for (int k = 0; k < 10; k++)
        assert_int_equal(cw[k], 0x00);
    assert_int_equal(e.s, GC_402_FAULT);
    assert_int_equal(d.fault_resets, 0);
}

static void test_quick_stop_path(void **state)
{
    (void)state;
    gc_cia402_drive d;
    drive_emu e;
    uint16_t cw[12];
    start(&d, &e, 0, 0, GC_402_SWITCH_ON_DISABLED, GC_402_TARGET_ENABLED);
    run(&d, &e, 4, cw);
    assert_int_equal(e.s, GC_402_OPERATION_ENABLED);
    gc_cia402_set_target(&d, GC_402_TARGET_QUICK_STOP);
    run(&d, &e, 1, cw);
    assert_int_equal(cw[0], 0x02);
    assert_int_equal(e.s, GC_402_QUICK_STOP_ACTIVE);
    run(&d, &e, 5, cw); /* held while the drive stops, then it drops to switch on disabled */
    assert_cws(cw, (const uint16_t[]){0x02, 0x02, 0x02, 0x02, 0x02}, 5);
    assert_int_equal(d.state, GC_402_SWITCH_ON_DISABLED);
    assert_int_equal(e.s, GC_402_SWITCH_ON_DISABLED);
    /* back to enabled from there */
    gc_cia402_set_target(&d, GC_402_TARGET_ENABLED);
    run(&d, &e, 4, cw);
    assert_cws(cw, (const uint16_t[]){0x06, 0x07, 0x0F, 0x0F}, 4);
    /* target ENABLED while still in quick stop active: through switch on disabled, never straight back */
    gc_cia402_set_target(&d, GC_402_TARGET_QUICK_STOP);
    run(&d, &e, 1, cw);
    assert_int_equal(e.s, GC_402_QUICK_STOP_ACTIVE);
    gc_cia402_set_target(&d, GC_402_TARGET_ENABLED);
    run(&d, &e, 5, cw);
    assert_cws(cw, (const uint16_t[]){0x00, 0x06, 0x07, 0x0F, 0x0F}, 5);
    assert_int_equal(e.s, GC_402_OPERATION_ENABLED);
    /* quick stop from switched on goes to switch on disabled */
    start(&d, &e, 0, 0, GC_402_SWITCHED_ON, GC_402_TARGET_QUICK_STOP);
    run(&d, &e, 2, cw);
    assert_cws(cw, (const uint16_t[]){0x02, 0x02}, 2);
    assert_int_equal(e.s, GC_402_SWITCH_ON_DISABLED);
}

static void test_disable_path(void **state)
{
    (void)state;
    gc_cia402_drive d;
    drive_emu e;
    uint16_t cw[8];
    start(&d, &e, 0, 0, GC_402_OPERATION_ENABLED, GC_402_TARGET_DISABLED);
    run(&d, &e, 5, cw);
    assert_cws(cw, (const uint16_t[]){0x07, 0x06, 0x00, 0x00, 0x00}, 5);
    assert_int_equal(e.s, GC_402_SWITCH_ON_DISABLED);
    /* from quick stop active: disable voltage */
    emu_init(&e, GC_402_QUICK_STOP_ACTIVE);
    e.qs_cycles = 100;
    run(&d, &e, 2, cw);
    assert_cws(cw, (const uint16_t[]){0x00, 0x00}, 2);
    assert_int_equal(e.s, GC_402_SWITCH_ON_DISABLED);
}

static void test_unknown_statusword_holds(void **state)
{
    (void)state;
    gc_cia402_drive d;
    gc_cia402_init(&d, 0, 0);
    gc_cia402_set_target(&d, GC_402_TARGET_ENABLED);
    assert_int_equal(gc_cia402_step(&d, 0x0233), 0x0F);
    assert_int_equal(gc_cia402_step(&d, 0x0001), 0x0F);
    assert_int_equal(d.state, GC_402_UNKNOWN);
    assert_int_equal(gc_cia402_step(&d, 0x0218), 0x00); /* fault: low frame first */
    assert_int_equal(gc_cia402_step(&d, 0x0218), 0x80);
    assert_int_equal(gc_cia402_step(&d, 0x0001), 0x00); /* held without bit 7 */
}

/* ---- position scaling ---- */

static void test_counts_conversion(void **state)
{
    (void)state;
    gc_cia402_scale s;
    char err[160] = "";
    int32_t c = 0;
    assert_int_equal(gc_cia402_scale_init(&s, 1.727, 1e6, err, sizeof err), 0); /* 1 count = 1 um */
    assert_int_equal(gc_cia402_leg_to_counts(&s, 1.9305, &c), 0);
    assert_int_equal(c, 203500);
    assert_int_equal(gc_cia402_leg_to_counts(&s, 1.727, &c), 0);
    assert_int_equal(c, 0);
    assert_int_equal(gc_cia402_leg_to_counts(&s, 1.7, &c), 0);
    assert_int_equal(c, -27000);
    assert_true(fabs(gc_cia402_counts_to_leg(&s, 203500) - 1.9305) < 1e-12);
    assert_true(fabs(gc_cia402_counts_to_leg(&s, -27000) - 1.7) < 1e-12);
    /* the round trip is within half a count */
    for (double L = 1.70; L < 2.20; L += 0.0123457) {
        assert_int_equal(gc_cia402_leg_to_counts(&s, L, &c), 0);
        assert_true(fabs(gc_cia402_counts_to_leg(&s, c) - L) <= 0.5e-6 + 1e-12);
    }
    /* round half away from zero */
    assert_int_equal(gc_cia402_scale_init(&s, 0.0, 2.0, err, sizeof err), 0);
    assert_int_equal(gc_cia402_leg_to_counts(&s, 0.25, &c), 0);
    assert_int_equal(c, 1);
    assert_int_equal(gc_cia402_leg_to_counts(&s, -0.25, &c), 0);
    assert_int_equal(c, -1);
    assert_int_equal(gc_cia402_leg_to_counts(&s, 0.2, &c), 0);
    assert_int_equal(c, 0);
    /* a reversed axis */
    assert_int_equal(gc_cia402_scale_init(&s, 2.0, -1000.0, err, sizeof err), 0);
    assert_int_equal(gc_cia402_leg_to_counts(&s, 1.5, &c), 0);
    assert_int_equal(c, 500);
    assert_true(fabs(gc_cia402_counts_to_leg(&s, 500) - 1.5) < 1e-12);
}

static void test_counts_saturate_never_wrap(void **state)
{
    (void)state;
    gc_cia402_scale s;
    int32_t c = 0;
    assert_int_equal(gc_cia402_scale_init(&s, 1.727, 1e9, NULL, 0), 0); /* 1 nm: +-2.147 m of range */
    assert_int_equal(gc_cia402_leg_to_counts(&s, 1.727 + 2.147483647, &c), 0);
    assert_int_equal(c, INT32_MAX);
    assert_int_equal(gc_cia402_leg_to_counts(&s, 1.727 + 2.2, &c), 1);
    assert_int_equal(c, INT32_MAX);
    assert_int_equal(gc_cia402_leg_to_counts(&s, 1e300, &c), 1);
    assert_int_equal(c, INT32_MAX);
    assert_int_equal(gc_cia402_leg_to_counts(&s, 1.727 - 2.147483648, &c), 0);
    assert_int_equal(c, INT32_MIN);
    assert_int_equal(gc_cia402_leg_to_counts(&s, -5.0, &c), 1);
    assert_int_equal(c, INT32_MIN);
    assert_int_equal(gc_cia402_leg_to_counts(&s, -1e300, &c), 1);
    assert_int_equal(c, INT32_MIN);
    /* non-finite input: refused, the previous target is kept */
    c = 4242;
    assert_int_equal(gc_cia402_leg_to_counts(&s, NAN, &c), -EDOM);
    assert_int_equal(gc_cia402_leg_to_counts(&s, INFINITY, &c), -EDOM);
    assert_int_equal(gc_cia402_leg_to_counts(&s, -INFINITY, &c), -EDOM);
    assert_int_equal(c, 4242);
    assert_true(fabs(gc_cia402_counts_to_leg(&s, INT32_MAX) - (1.727 + 2.147483647)) < 1e-9);
    assert_true(fabs(gc_cia402_counts_to_leg(&s, INT32_MIN) - (1.727 - 2.147483648)) < 1e-9);
}

static void test_scale_checks(void **state)
{
    (void)state;
    gc_cia402_scale s;
    char err[160] = "";
    assert_int_equal(gc_cia402_scale_init(&s, 1.0, 0.0, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "counts/m"));
    assert_int_equal(gc_cia402_scale_init(&s, NAN, 1e6, err, sizeof err), -EINVAL);
    assert_int_equal(gc_cia402_scale_init(&s, 1.0, INFINITY, err, sizeof err), -EINVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_decode_reference_values),
        cmocka_unit_test(test_decode_exhaustive),
        cmocka_unit_test(test_enable_from_switch_on_disabled),
        cmocka_unit_test(test_fault_reset_sequence),
        cmocka_unit_test(test_fault_reset_repeats_when_fault_persists),
        cmocka_unit_test(test_quick_stop_path),
        cmocka_unit_test(test_disable_path),
        cmocka_unit_test(test_unknown_statusword_holds),
        cmocka_unit_test(test_counts_conversion),
        cmocka_unit_test(test_counts_saturate_never_wrap),
        cmocka_unit_test(test_scale_checks),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
