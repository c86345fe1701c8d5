#include "drives/gc_supervisor.h"

#include <math.h>
#include <string.h>

#include "gustcue/gustcue.h"

void gc_supervisor_init(gc_supervisor *s, const gc_supervisor_params *p)
{
    memset(s, 0, sizeof *s);
    s->p = *p;
    s->state = p->with_drives ? GUSTCUE_STATE_CONNECTING : GUSTCUE_STATE_ACTIVE;
}

static int legs_at(const gc_supervisor *s, const gc_supervisor_in *in, const double *target_m)
{
    const double *legs_m = in->legs_m;
    for (int i = 0; i < GC_LEGS; i++)
        if (!(in->idle_legs >> i & 1u) && !(fabs(legs_m[i] - target_m[i]) <= s->p.settle_m))
            return 0;
    return 1;
}

/* The state this step, from the last one and the inputs. */
static uint32_t next_state(gc_supervisor *s, const gc_supervisor_in *in)
{
    const uint32_t st = s->state;
    const int moving = st == GUSTCUE_STATE_ENGAGING || st == GUSTCUE_STATE_ACTIVE || st == GUSTCUE_STATE_HOLD;
    const int bringing_up = st == GUSTCUE_STATE_CONNECTING || moving;
    if (bringing_up && (in->drive_faults || in->since_host_s > s->p.watchdog_s || in->shutdown)) {
        s->after_fault = in->drive_faults != 0;
        s->latched_faults |= in->drive_faults;
        return GUSTCUE_STATE_PARKING;
    }
    switch (st) {
    case GUSTCUE_STATE_CONNECTING:
        return in->drives_ready ? GUSTCUE_STATE_ENGAGING : st;
    case GUSTCUE_STATE_ENGAGING:
        return legs_at(s, in, s->p.neutral_legs_m) ? GUSTCUE_STATE_ACTIVE : st;
    case GUSTCUE_STATE_ACTIVE:
    case GUSTCUE_STATE_HOLD:
        return in->paused ? GUSTCUE_STATE_HOLD : GUSTCUE_STATE_ACTIVE;
    case GUSTCUE_STATE_PARKING:
        s->latched_faults |= in->drive_faults;
        if (!legs_at(s, in, s->p.park_legs_m))
            return st;
        return s->after_fault ? GUSTCUE_STATE_FAULT : GUSTCUE_STATE_PARKED;
    case GUSTCUE_STATE_FAULT:
    case GUSTCUE_STATE_PARKED:
        if (in->reset && !in->drive_faults && !in->shutdown) {
            s->latched_faults = 0;
            s->after_fault = 0;
            return GUSTCUE_STATE_CONNECTING;
        }
        return st;
    default:
        return GUSTCUE_STATE_CONNECTING;
    }
}

void gc_supervisor_step(gc_supervisor *s, const gc_supervisor_in *in, gc_supervisor_out *out)
{
    memset(out, 0, sizeof *out);
    if (!s->p.with_drives) {
        s->state = in->paused ? GUSTCUE_STATE_HOLD : GUSTCUE_STATE_ACTIVE;
        out->state = s->state;
        out->run_chain = 1;
        return;
    }
    s->state = next_state(s, in);
    out->state = s->state;
    out->latched_faults = s->latched_faults;
    switch (s->state) {
    case GUSTCUE_STATE_ACTIVE:
    case GUSTCUE_STATE_HOLD:
        out->run_chain = 1;
        out->enable_drives = 1;
        break;
    case GUSTCUE_STATE_ENGAGING:
        out->reset_chain = 1;
        out->enable_drives = 1;
        out->target_legs_m = s->p.neutral_legs_m;
        out->speed_cap_mps = s->p.ramp_speed_mps;
        break;
    case GUSTCUE_STATE_CONNECTING:
        out->reset_chain = 1;
        out->enable_drives = 1; /* legs held where they are (target NULL) */
        break;
    case GUSTCUE_STATE_PARKING:
        out->reset_chain = 1;
        out->enable_drives = 1;
        out->target_legs_m = s->p.park_legs_m;
        out->speed_cap_mps = s->p.ramp_speed_mps;
        break;
    default: /* PARKED, FAULT: at the park pose, drives disabled */
        out->reset_chain = 1;
        out->target_legs_m = s->p.park_legs_m;
        out->speed_cap_mps = s->p.ramp_speed_mps;
        break;
    }
}
