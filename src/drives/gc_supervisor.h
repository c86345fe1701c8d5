/* SPDX-License-Identifier: GPL-2.0-or-later */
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
 *                          to ask: a base never starts moving again by itself; gc_supervisor_step_drives
 *                          passes 0 there and lets CONNECTING find out whether the fault is gone)
 * A leg in idle_legs (its drive not enabled) counts as arrived at the end of a ramp.
 * The legs always go through the actuator limiter (speed, acceleration, stroke); the supervisor only
 * chooses its target and speed cap. Allocates nothing; one call per motion step.
 *
 * gc_supervisor_step_drives is that step on the bus's status (gc_canbus_status of the last cycle): it
 * maps the bus's faults to the drives it acts on and to GUSTCUE_FAULT_* bits, and latches them:
 *   - the drives acted on (drive_faults): those the bus reports faulted; every drive once the start-up
 *     failed (bus phase ERROR); once CONNECTING has lasted longer than startup_bound_s +
 *     GC_SUPERVISOR_ENABLE_S also those not in Operation enabled (every drive if none is missing), with
 *     GUSTCUE_FAULT_STARTUP; none in FAULT and PARKED (a RESET always tries again: what still holds then
 *     parks at once from CONNECTING); in the first GC_SUPERVISOR_FAULT_RESET_S of CONNECTING a drive's
 *     own fault alone (statusword, EMCY) does not count: the enable sequence is resetting it;
 *   - fault_bits: the causes and legs that hold now (the watchdog too), and while PARKING, FAULT or
 *     PARKED also those latched when PARKING began and (after a fault) the drive faults added while
 *     parking; re-entering CONNECTING clears the latch, and restarts the bus's start-up when what was
 *     latched was a lost node, a bus-off or a failed start-up, or the bus is in ERROR (a drive's own
 *     fault is reset by enabling).
 */
#ifndef GC_SUPERVISOR_H
#define GC_SUPERVISOR_H

#include <stdint.h>

#include "drives/gc_canbus.h"
#include "motion/gc_hexapod.h"

/* After a host RESET re-engages, a drive's own fault (statusword, EMCY) is given this long to be reset by
 * the enable sequence (fault reset, then 0x06 0x07 0x0F) before it counts again, s */
#define GC_SUPERVISOR_FAULT_RESET_S 0.5
/* CONNECTING may last the bus's start-up bound and this (the enable sequence) before it is a fault, s */
#define GC_SUPERVISOR_ENABLE_S 1.0

typedef struct gc_supervisor_params {
    int with_drives;                /* 0: no drives (CAN disabled) */
    double park_legs_m[GC_LEGS];    /* the park pose, m */
    double neutral_legs_m[GC_LEGS]; /* the neutral pose, m */
    double ramp_speed_mps;          /* engage and park ramps, m/s */
    double watchdog_s;              /* host silence that parks, s */
    double settle_m;                /* a leg within this of its ramp target has arrived, m */
    double step_s;                  /* gc_supervisor_step_drives: the motion step, s */
    double startup_bound_s;         /* gc_supervisor_step_drives: the longest start-up of the bus
                                       * (gc_canbus_startup_bound_s), s */
} gc_supervisor_params;

typedef struct gc_supervisor_in {
    int drives_ready;            /* every drive in Operation enabled */
    uint32_t drive_faults;       /* a bit per drive, 0 = none */
    double since_host_s;         /* time since the last host frame, s */
    int paused, reset, shutdown; /* host flags / destroy */
    const double *legs_m;        /* the legs commanded last step, m */
    uint32_t idle_legs;          /* bit i: leg i's drive is not enabled (it stays where it is), so
                                       * it does not hold up the end of a ramp */
} gc_supervisor_in;

typedef struct gc_supervisor_out {
    uint32_t state;              /* enum gustcue_state */
    int run_chain;               /* 1: the motion chain runs and its legs are the target */
    int reset_chain;             /* 1: hold the chain at reset this step */
    int enable_drives;           /* 1: bring/keep the drives in Operation enabled */
    const double *target_legs_m; /* when not run_chain: the legs to ramp to (NULL: hold) */
    double speed_cap_mps;        /* 0: no cap (the chain's own limits) */
    uint32_t latched_faults;     /* the drive faults that caused FAULT */
    /* gc_supervisor_step_drives only (0 from gc_supervisor_step): */
    uint32_t fault_bits; /* GUSTCUE_FAULT_* causes and leg bits of the drives (see above) */
    uint32_t idle_legs;  /* bit i: leg i's drive reports and is not in Operation enabled: the
                                       * bus sends it its position actual, so that is its command */
    int restart_bus;     /* 1: start the bus's start-up again (gc_canbus_restart) now */
    int bus_enable;      /* this step's gc_canbus_cycle enable (GC_CANBUS_DISABLE, ...) */
} gc_supervisor_out;

/* gc_supervisor_step_drives: what the host side says this step. */
typedef struct gc_supervisor_host {
    double since_host_s;         /* time since the last valid host frame, s */
    int paused, reset, shutdown; /* host flags / destroy */
    const double *legs_m;        /* the legs commanded last step, m */
} gc_supervisor_host;

typedef struct gc_supervisor {
    gc_supervisor_params p;
    uint32_t state;
    uint32_t latched_faults;
    int after_fault;       /* this PARKING ends in FAULT */
    double connecting_s;   /* time in CONNECTING since it was entered, s */
    uint32_t latched_bits; /* fault_bits of the park in progress or done */
} gc_supervisor;

void gc_supervisor_init(gc_supervisor *s, const gc_supervisor_params *p);
void gc_supervisor_step(gc_supervisor *s, const gc_supervisor_in *in, gc_supervisor_out *out);

/* One motion step on the bus's last status bus (may be NULL without drives: then gc_supervisor_step). */
void gc_supervisor_step_drives(gc_supervisor *s, const gc_supervisor_host *host, const gc_canbus_status *bus,
                               gc_supervisor_out *out);

/* 1 when the park is over (PARKED or FAULT) and no drive that reports is enabled any more (switch on
 * disabled, not ready, or in fault; none while the bus is not RUNNING). */
int gc_supervisor_at_rest(const gc_supervisor *s, const gc_canbus_status *bus);

#endif
