/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_cia402: the CiA 402 device-control state machine as the master sees it, and the leg-length <->
 * position-count conversion for cyclic synchronous position (CSP).
 *
 * Statusword (0x6041) mask/value pairs (REFERENCE 7):
 *   not ready to switch on 0x4F/0x00   switch on disabled 0x4F/0x40   ready to switch on 0x6F/0x21
 *   switched on 0x6F/0x23   operation enabled 0x6F/0x27   quick stop active 0x6F/0x07
 *   fault reaction active 0x4F/0x0F   fault 0x4F/0x08
 * Controlword (0x6040) commands: 0x06 shutdown, 0x07 switch on (also: disable operation), 0x0F enable
 * operation, 0x00 disable voltage, 0x02 quick stop, 0x80 fault reset (acts on the rising edge of bit 7).
 *
 * gc_cia402_step is called once per cycle with the drive's latest statusword (from its TPDO1) and
 * returns the controlword for this cycle's RPDO1. It walks one transition at a time, waiting for the
 * statusword to show each state before the next command, so it works with drives that need several
 * cycles per transition. Pure computation: no I/O, no allocation.
 */
#ifndef GC_CIA402_H
#define GC_CIA402_H

#include <stddef.h>
#include <stdint.h>

typedef enum gc_cia402_state {
    GC_402_UNKNOWN = 0, /* a statusword matching no state */
    GC_402_NOT_READY,   /* not ready to switch on */
    GC_402_SWITCH_ON_DISABLED,
    GC_402_READY_TO_SWITCH_ON,
    GC_402_SWITCHED_ON,
    GC_402_OPERATION_ENABLED,
    GC_402_QUICK_STOP_ACTIVE,
    GC_402_FAULT_REACTION_ACTIVE,
    GC_402_FAULT
} gc_cia402_state;

/* Controlword commands */
#define GC_402_CW_DISABLE_VOLTAGE  0x0000u
#define GC_402_CW_QUICK_STOP       0x0002u
#define GC_402_CW_SHUTDOWN         0x0006u
#define GC_402_CW_SWITCH_ON        0x0007u /* also "disable operation" from operation enabled */
#define GC_402_CW_ENABLE_OPERATION 0x000Fu
#define GC_402_CW_FAULT_RESET      0x0080u

/* Statusword bits worth watching besides the state */
#define GC_402_SW_VOLTAGE_ENABLED 0x0010u /* bit 4 */
#define GC_402_SW_WARNING         0x0080u /* bit 7 */
#define GC_402_SW_REMOTE          0x0200u /* bit 9: 0 = the drive ignores the controlword (local control) */
#define GC_402_SW_TARGET_REACHED  0x0400u /* bit 10 */
#define GC_402_SW_CSP_FOLLOWING   0x1000u /* bit 12 in CSP: the drive follows the target position */
#define GC_402_SW_CSP_FOLLOW_ERR  0x2000u /* bit 13 in CSP: following error */

/* The state a statusword shows. */
gc_cia402_state gc_cia402_decode(uint16_t statusword);
/* "not ready to switch on", "switch on disabled", ..., "fault", "unknown". Never NULL. */
const char *gc_cia402_state_name(gc_cia402_state s);

typedef enum gc_cia402_target {
    GC_402_TARGET_DISABLED = 0, /* switch on disabled (no torque), stepping down through switched on and
                                 * ready to switch on so the drive runs its disable-operation / shutdown
                                 * reactions; a fault stays latched (not reset) */
    GC_402_TARGET_ENABLED,      /* operation enabled; a fault is reset first (rising edge of bit 7) */
    GC_402_TARGET_QUICK_STOP    /* quick stop (0x02): from operation enabled to quick stop active, whence
                                 * the drive goes to switch on disabled as its quick-stop option code says */
} gc_cia402_target;

typedef struct gc_cia402_drive {
    gc_cia402_target target;
    gc_cia402_state state;   /* as of the last step */
    uint16_t controlword;    /* last controlword returned */
    uint8_t fr_phase;        /* fault reset: 0 idle, 1 low frame sent, 2 bit 7 held, 3 waiting */
    uint8_t fr_hold_cycles;  /* cycles 0x80 is held (>= 1) */
    uint16_t fr_wait_cycles; /* 0x00 frames between a hold and the next edge while the fault stays */
    uint16_t fr_count;       /* cycles spent in the current phase */
    uint32_t fault_resets;   /* rising edges issued since init (a supervisor can cap retries) */
} gc_cia402_drive;

/* Starts with target DISABLED and controlword 0x00. fr_hold_cycles (0 means 2, so one dropped RPDO
 * still leaves a whole cycle of 0x80 at the drive) is how many cycles the fault-reset bit is held;
 * fr_wait_cycles (0 means 50) how many 0x00 frames follow a hold before another edge, if the fault
 * stays. */
void gc_cia402_init(gc_cia402_drive *d, unsigned fr_hold_cycles, unsigned fr_wait_cycles);
void gc_cia402_set_target(gc_cia402_drive *d, gc_cia402_target target);

/* One cycle: from the drive's statusword, the controlword to send now. Towards ENABLED:
 *   switch on disabled -> 0x06, ready to switch on -> 0x07, switched on -> 0x0F, operation enabled -> 0x0F;
 *   fault -> 0x00 (one frame at least), then 0x80 for fr_hold_cycles, then 0x00 until the fault clears;
 *   quick stop active -> 0x00 (through switch on disabled, never straight back to enabled);
 *   not ready / fault reaction active -> 0x00 (wait).
 * An unknown statusword (matching no state) repeats the previous controlword without bit 7.
 * Towards DISABLED: operation enabled -> 0x07, switched on -> 0x06, ready / quick stop -> 0x00, else 0x00.
 * Towards QUICK_STOP: 0x02 in every state but fault (0x00). */
uint16_t gc_cia402_step(gc_cia402_drive *d, uint16_t statusword);

/* ---- position scaling ---- */

typedef struct gc_cia402_scale {
    double position_offset_m; /* leg length at position 0 counts, m */
    double counts_per_m;      /* position counts per metre of leg length (negative: reversed axis) */
} gc_cia402_scale;

/* Checks the scale (finite, counts_per_m != 0). Returns 0 or -EINVAL with a message. */
int gc_cia402_scale_init(gc_cia402_scale *s, double position_offset_m, double counts_per_m, char *err, size_t err_len);

/* target = round((leg_m - position_offset_m) * counts_per_m) (half away from zero) as int32. Returns 0,
 * 1 when the result was saturated to INT32_MIN / INT32_MAX (never wrapped), or -EDOM for a non-finite
 * leg_m (then *counts is left unchanged: keep the previous target). */
int gc_cia402_leg_to_counts(const gc_cia402_scale *s, double leg_m, int32_t *counts);
/* The inverse: position_offset_m + counts / counts_per_m, m. */
double gc_cia402_counts_to_leg(const gc_cia402_scale *s, int32_t counts);

#endif
