/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_cia402: the CiA 402 device-control state machine seen from the master, and leg-length scaling. */
#include "drives/gc_cia402.h"

#include <errno.h>
#include <math.h>
#include <string.h>

#include "util/gc_err.h"

#define FR_IDLE 0u /* no fault reset under way */
#define FR_LOW  1u /* a 0x00 frame was sent: the next 0x80 is a rising edge */
#define FR_HIGH 2u /* 0x80 is being held */
#define FR_WAIT 3u /* back to 0x00, waiting for the fault to clear */

gc_cia402_state gc_cia402_decode(uint16_t sw)
{
    static const struct {
        uint16_t mask, value;
        gc_cia402_state state;
    } t[] = {
        {0x4F, 0x00, GC_402_NOT_READY},
        {0x4F, 0x40, GC_402_SWITCH_ON_DISABLED},
        {0x6F, 0x21, GC_402_READY_TO_SWITCH_ON},
        {0x6F, 0x23, GC_402_SWITCHED_ON},
        {0x6F, 0x27, GC_402_OPERATION_ENABLED},
        {0x6F, 0x07, GC_402_QUICK_STOP_ACTIVE},
        {0x4F, 0x0F, GC_402_FAULT_REACTION_ACTIVE},
        {0x4F, 0x08, GC_402_FAULT},
    };
    for (size_t i = 0; i < sizeof t / sizeof t[0]; i++)
        if ((sw & t[i].mask) == t[i].value)
            return t[i].state;
    return GC_402_UNKNOWN;
}

const char *gc_cia402_state_name(gc_cia402_state s)
{
    switch (s) {
    case GC_402_NOT_READY:
        return "not ready to switch on";
    case GC_402_SWITCH_ON_DISABLED:
        return "switch on disabled";
    case GC_402_READY_TO_SWITCH_ON:
        return "ready to switch on";
    case GC_402_SWITCHED_ON:
        return "switched on";
    case GC_402_OPERATION_ENABLED:
        return "operation enabled";
    case GC_402_QUICK_STOP_ACTIVE:
        return "quick stop active";
    case GC_402_FAULT_REACTION_ACTIVE:
        return "fault reaction active";
    case GC_402_FAULT:
        return "fault";
    case GC_402_UNKNOWN:
        break;
    }
    return "unknown";
}

void gc_cia402_init(gc_cia402_drive *d, unsigned fr_hold_cycles, unsigned fr_wait_cycles)
{
    memset(d, 0, sizeof *d);
    d->target = GC_402_TARGET_DISABLED;
    d->state = GC_402_UNKNOWN;
    d->controlword = GC_402_CW_DISABLE_VOLTAGE;
    d->fr_hold_cycles = (uint8_t)(fr_hold_cycles == 0 ? 2 : fr_hold_cycles > 255 ? 255 : fr_hold_cycles);
    d->fr_wait_cycles = (uint16_t)(fr_wait_cycles == 0 ? 50 : fr_wait_cycles > 65535 ? 65535 : fr_wait_cycles);
}

void gc_cia402_set_target(gc_cia402_drive *d, gc_cia402_target target)
{
    if (target != GC_402_TARGET_ENABLED)
        d->fr_phase = FR_IDLE;
    d->target = target;
}

/* Fault reset towards ENABLED while the drive shows fault: 0x00, 0x80 held, 0x00 while waiting. */
static uint16_t fault_reset_step(gc_cia402_drive *d)
{
    switch (d->fr_phase) {
    case FR_LOW:
        d->fr_phase = FR_HIGH;
        d->fr_count = 1;
        d->fault_resets++;
        return GC_402_CW_FAULT_RESET;
    case FR_HIGH:
        if (d->fr_count < d->fr_hold_cycles) {
            d->fr_count++;
            return GC_402_CW_FAULT_RESET;
        }
        d->fr_phase = FR_WAIT;
        d->fr_count = 1; /* this 0x00 frame is the first of the wait */
        return GC_402_CW_DISABLE_VOLTAGE;
    case FR_WAIT:
        if (++d->fr_count >= d->fr_wait_cycles)
            d->fr_phase = FR_LOW; /* still faulted: this 0x00 frame is the low before another edge */
        return GC_402_CW_DISABLE_VOLTAGE;
    default:
        d->fr_phase = FR_LOW;
        d->fr_count = 0;
        return GC_402_CW_DISABLE_VOLTAGE;
    }
}

static uint16_t towards_enabled(gc_cia402_drive *d, gc_cia402_state s)
{
    if (d->fr_phase == FR_HIGH && d->fr_count < d->fr_hold_cycles)
        return fault_reset_step(d); /* hold bit 7 the full time even if the fault already cleared */
    if (s == GC_402_FAULT)
        return fault_reset_step(d);
    if (d->fr_phase == FR_HIGH) {
        d->fr_phase = FR_WAIT; /* hold done, fault cleared: one 0x00 frame, then on */
        d->fr_count = 0;
        return GC_402_CW_DISABLE_VOLTAGE;
    }
    d->fr_phase = FR_IDLE;
    switch (s) {
    case GC_402_SWITCH_ON_DISABLED:
        return GC_402_CW_SHUTDOWN;
    case GC_402_READY_TO_SWITCH_ON:
        return GC_402_CW_SWITCH_ON;
    case GC_402_SWITCHED_ON:
    case GC_402_OPERATION_ENABLED:
        return GC_402_CW_ENABLE_OPERATION;
    default:
        return GC_402_CW_DISABLE_VOLTAGE; /* not ready, quick stop active, fault reaction active */
    }
}

static uint16_t towards_disabled(gc_cia402_state s)
{
    switch (s) {
    case GC_402_OPERATION_ENABLED:
        return GC_402_CW_SWITCH_ON; /* disable operation */
    case GC_402_SWITCHED_ON:
        return GC_402_CW_SHUTDOWN;
    default:
        return GC_402_CW_DISABLE_VOLTAGE;
    }
}

uint16_t gc_cia402_step(gc_cia402_drive *d, uint16_t statusword)
{
    const gc_cia402_state s = gc_cia402_decode(statusword);
    d->state = s;
    uint16_t cw;
    if (s == GC_402_UNKNOWN) {
        cw = (uint16_t)(d->controlword & ~GC_402_CW_FAULT_RESET); /* no state to act on: hold */
    } else if (d->target == GC_402_TARGET_ENABLED) {
        cw = towards_enabled(d, s);
    } else if (d->target == GC_402_TARGET_QUICK_STOP) {
        d->fr_phase = FR_IDLE;
        cw = s == GC_402_FAULT ? GC_402_CW_DISABLE_VOLTAGE : GC_402_CW_QUICK_STOP;
    } else {
        d->fr_phase = FR_IDLE;
        cw = towards_disabled(s);
    }
    d->controlword = cw;
    return cw;
}

/* ---- position scaling ---- */

int gc_cia402_scale_init(gc_cia402_scale *s, double position_offset_m, double counts_per_m, char *err, size_t err_len)
{
    memset(s, 0, sizeof *s);
    if (!isfinite(position_offset_m) || !isfinite(counts_per_m) || counts_per_m == 0.0)
        return gc_errf(err, err_len, "position scale: offset %g m and %g counts/m must be finite, counts/m non-zero",
                       position_offset_m, counts_per_m),
               -EINVAL;
    s->position_offset_m = position_offset_m;
    s->counts_per_m = counts_per_m;
    return 0;
}

int gc_cia402_leg_to_counts(const gc_cia402_scale *s, double leg_m, int32_t *counts)
{
    if (!isfinite(leg_m))
        return -EDOM;
    const double x = round((leg_m - s->position_offset_m) * s->counts_per_m);
    if (isnan(x))
        return -EDOM;
    if (x > (double)INT32_MAX) {
        *counts = INT32_MAX;
        return 1;
    }
    if (x < (double)INT32_MIN) {
        *counts = INT32_MIN;
        return 1;
    }
    *counts = (int32_t)x;
    return 0;
}

double gc_cia402_counts_to_leg(const gc_cia402_scale *s, int32_t counts)
{
    return s->position_offset_m + (double)counts / s->counts_per_m;
}
