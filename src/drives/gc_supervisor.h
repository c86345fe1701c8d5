/* gc_supervisor: the safety supervisor of the motion base (states as enum gustcue_state).
 *
 * Without drives ([can] enabled = false) the platform is ACTIVE from the start at neutral (HOLD while
 * the host is paused) and nothing else applies. With drives:
 *   OFF -> CONNECTING      at start: the CAN layer brings the drives up (enable_drives); legs held
 *   CONNECTING -> ENGAGING when every drive is in Operation enabled
 *   ENGAGING -> ACTIVE     the legs ramp from the park pose to neutral at ramp_speed_mps (the chain is
 *                          held at reset, so ACTIVE starts from neutral with no jump)
 *   ACTIVE <-> HOLD        host paused / resumed
 *   any of these -> PARKING on a drive fault (fault bit, EMCY, heartbeat loss, following error,
 *                          bus-off), on host silence longer than watchdog_s, or on shutdown: the
 *                          legs ramp to the park pose at ramp_speed_mps, the chain is reset
 *   PARKING -> FAULT       parked after a fault (latched; the drives are disabled)
 *   PARKING -> PARKED      parked after a watchdog or shutdown (the drives are disabled)
 *   FAULT or PARKED -> CONNECTING on a host RESET when drive_faults is 0 (re-engaging needs the host
 *                          to ask: a base never starts moving again by itself; the plugin passes 0 there
 *                          and lets CONNECTING find out whether the fault is gone)
 * A leg in idle_legs (its drive not enabled) counts as arrived at the end of a ramp.
 * The legs always go through the actuator limiter (speed, acceleration, stroke); the supervisor only
 * chooses its target and speed cap. Allocates nothing; one call per motion step.
 */
#ifndef GC_SUPERVISOR_H
#define GC_SUPERVISOR_H

#include <stdint.h>

#include "motion/gc_hexapod.h"

typedef struct gc_supervisor_params {
    int with_drives;                  /* 0: no drives (CAN disabled) */
    double park_legs_m[GC_LEGS];      /* the park pose, m */
    double neutral_legs_m[GC_LEGS];   /* the neutral pose, m */
    double ramp_speed_mps;            /* engage and park ramps, m/s */
    double watchdog_s;                /* host silence that parks, s */
    double settle_m;                  /* a leg within this of its ramp target has arrived, m */
} gc_supervisor_params;

typedef struct gc_supervisor_in {
    int drives_ready;                 /* every drive in Operation enabled */
    uint32_t drive_faults;            /* a bit per drive, 0 = none */
    double since_host_s;              /* time since the last host frame, s */
    int paused, reset, shutdown;      /* host flags / destroy */
    const double *legs_m;             /* the legs commanded last step, m */
    uint32_t idle_legs;               /* bit i: leg i's drive is not enabled (it stays where it is), so
                                       * it does not hold up the end of a ramp */
} gc_supervisor_in;

typedef struct gc_supervisor_out {
    uint32_t state;                   /* enum gustcue_state */
    int run_chain;                    /* 1: the motion chain runs and its legs are the target */
    int reset_chain;                  /* 1: hold the chain at reset this step */
    int enable_drives;                /* 1: bring/keep the drives in Operation enabled */
    const double *target_legs_m;      /* when not run_chain: the legs to ramp to (NULL: hold) */
    double speed_cap_mps;             /* 0: no cap (the chain's own limits) */
    uint32_t latched_faults;          /* the drive faults that caused FAULT */
} gc_supervisor_out;

typedef struct gc_supervisor {
    gc_supervisor_params p;
    uint32_t state;
    uint32_t latched_faults;
    int after_fault;                  /* this PARKING ends in FAULT */
} gc_supervisor;

void gc_supervisor_init(gc_supervisor *s, const gc_supervisor_params *p);
void gc_supervisor_step(gc_supervisor *s, const gc_supervisor_in *in, gc_supervisor_out *out);

#endif
