#include "core/gc_plugin.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "motion/gc_augment.h"
#include "flight/gc_aircraft.h"
#include "drives/gc_can.h"
#include "drives/gc_canbus.h"
#include "drives/gc_canopen.h"
#include "drives/gc_cia402.h"
#include "core/gc_conf.h"
#include "util/gc_err.h"
#include "flight/gc_flight.h"
#include "core/gc_handoff.h"
#include "motion/gc_hexapod.h"
#include "motion/gc_limiter.h"
#include "core/gc_rtloop.h"
#include "drives/gc_supervisor.h"
#include "turb/gc_turb.h"
#include "motion/gc_washout.h"

#define FK_MAX_ITER 8     /* warm-started Newton needs 1-3 */
#define FK_TOL_M 1e-12    /* leg residual, m */
/* Block 2 (model = full): CVODE tolerances (gc_flight's recommendation: 1e-8 took 5.7 internal steps a
 * 2 ms frame in strong gusts for no accuracy that matters) and the most internal steps a motion step */
#define BLOCK2_RTOL 1e-6
#define BLOCK2_ATOL 1e-8
#define BLOCK2_MAX_STEPS 50
/* [can]: a ramp leg within this of its target has arrived, m */
#define CAN_SETTLE_M 1e-6
/* [can]: after a host RESET re-engages, a drive's own fault (statusword, EMCY) is given this long to be
 * reset by the enable sequence (fault reset, then 0x06 0x07 0x0F) before it counts again, s */
#define CAN_FAULT_RESET_S 0.5
/* [can]: destroy() gives the drives this long to leave Operation enabled once parked, s */
#define CAN_DISABLE_S 0.5
#define ALL_LEGS 0x3Fu

struct gustcue_plugin {
    gc_conf conf;
    double step_s;            /* motion step, s */
    int max_steps;            /* most motion steps one host frame may advance */
    double clock_s;           /* host time not yet turned into motion steps, s, in [0, step_s) */
    double last_dt_s;         /* last valid host dt, s */
    gc_washout washout;
    gc_augment augment;
    gc_hexapod hexapod;
    gc_limiter limiter;
    gc_turb *turb;            /* the plugin's own turbulence ([turbulence] source = plugin), or NULL */
    gc_flight *block2;        /* full-order block-2 flight equations ([augmentation] model = full), or NULL */
    gc_controls block2_trim;  /* its controls, held at trim (no pilot input reaches block 2) */
    double since_input_s;     /* motion time since the held input's host frame, s */
    gustcue_frame_in in;      /* latest valid input, held between host frames */
    gc_pose desired;          /* chain output before limiting */
    gc_pose commanded;        /* after limiting */
    gustcue_frame_out out;    /* last step's output */
    gc_step_observer observer;
    void *observer_user;
    /* [motion] thread = true: the motion loop runs on its own thread, fed through lock-free hand-offs */
    int threaded;
    gc_rtloop loop;
    gc_handoff to_thread;     /* host_input: the newest valid input */
    gc_handoff to_host;       /* gustcue_frame_out: the newest output */
    uint64_t host_resets;     /* host side only: RESETs asked for */
    uint64_t thread_resets;   /* thread side only: RESETs done (each side writes only its own) */
    gustcue_frame_out host_out; /* host side: the output returned last */
    /* [can] enabled = true: the drives, their bus and the supervisor (used only by the thread that runs
     * the motion steps: frame() without the motion thread, else the motion thread; create and destroy
     * when no motion step can run) */
    int with_can;
    gc_plugin_hooks hooks;
    gc_can_socket sock;       /* the SocketCAN transport, unless hooks.can replaced it */
    int sock_open;
    gc_can_transport *tp;
    gc_canbus bus;
    gc_canbus_status cst;     /* the last cycle's status */
    gc_supervisor sup;
    gc_supervisor_out sout;   /* the last step's decisions */
    double neutral_legs_m[GC_LEGS]; /* the legs at the neutral pose, m */
    uint64_t can_now_us;      /* time of the next CAN cycle, us */
    uint64_t thread_base_us;  /* thread mode: can_now_us when the thread started */
    double silence_s;         /* frame mode: host silence the supervisor sees, s */
    double thread_silence_s;  /* thread mode: motion time since the last input taken, s */
    double connecting_s;      /* time in CONNECTING since it was entered, s */
    double connect_limit_s;   /* CONNECTING longer than this (the start-up's bound + 1 s) is a fault, s */
    uint32_t latched;         /* fault bits (causes and legs) of the park in progress or done */
    atomic_int shutdown;      /* thread mode: destroy asks the thread to park */
    atomic_int parked_done;   /* thread mode: the thread has parked and disabled the drives */
};

/* What the host frame hands to the motion thread. */
typedef struct host_input {
    gustcue_frame_in in;
    uint64_t reset_seq;       /* changes when the host asked for a RESET (so none is lost) */
} host_input;

static int all_finite_within(const double *v, int n, double bound)
{
    for (int i = 0; i < n; i++)
        if (!(fabs(v[i]) <= bound)) /* false for NaN too */
            return 0;
    return 1;
}

/* The plausibility bounds documented in gustcue.h. */
static int input_valid(const gustcue_frame_in *in)
{
    return in->dt_s >= 0.0 && in->dt_s <= 3600.0 && isfinite(in->t_s) &&
           all_finite_within(in->f_pilot_B, 3, 200.0) && all_finite_within(in->omega_B, 3, 10.0) &&
           all_finite_within(in->euler, 3, 1000.0) && all_finite_within(in->pos_I, 3, 1e8) &&
           all_finite_within(in->vel_I, 3, 1e4) && in->tas_mps >= 0.0 && in->tas_mps <= 2000.0 &&
           all_finite_within(in->host_gust_B, 3, 200.0) && all_finite_within(in->host_gust_B + 3, 3, 10.0);
}

static void level_flight(gustcue_frame_in *in)
{
    memset(in, 0, sizeof *in);
    in->f_pilot_B[2] = -GUSTCUE_G_MPS2;
}

static void reset_chain(gustcue_plugin *p)
{
    gc_washout_reset(&p->washout);
    gc_augment_reset(&p->augment);
    if (p->block2)
        gc_flight_reset(p->block2);
    memset(&p->desired, 0, sizeof p->desired);
}

static int start_thread(gustcue_plugin *p, char *err, size_t err_len);

/* ---- [can]: the drives ---------------------------------------------------------------------------- */

static uint64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

/* Sleeps until the absolute CLOCK_MONOTONIC time t_us (create and destroy only). */
static void sleep_until_us(uint64_t t_us)
{
    const struct timespec ts = {(time_t)(t_us / 1000000u), (long)(t_us % 1000000u) * 1000L};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

/* One CAN cycle at p->can_now_us: the test hook, then the bus; the time moves on one SYNC period. */
static void can_cycle(gustcue_plugin *p, int enable, const double *legs_m)
{
    if (p->hooks.on_cycle)
        p->hooks.on_cycle(p->hooks.user, p->can_now_us);
    gc_canbus_cycle(&p->bus, p->can_now_us, enable, legs_m, &p->cst);
    p->can_now_us += p->conf.can.bus.sync_period_us;
}

/* The GUSTCUE_FAULT_* cause bits and leg bits of what the bus reports now (not the watchdog). */
static uint32_t can_fault_bits(const gc_canbus_status *st)
{
    uint32_t bits = 0u, legs = st->drive_faults;
    if (st->fault_statusword | st->fault_emcy)
        bits |= GUSTCUE_FAULT_DRIVE;
    if (st->fault_heartbeat | st->fault_nmt | st->fault_tpdo)
        bits |= GUSTCUE_FAULT_COMM;
    if (st->fault_following)
        bits |= GUSTCUE_FAULT_FOLLOWING;
    if (st->fault_busoff)
        bits |= GUSTCUE_FAULT_BUS;
    if (st->phase == GC_CANBUS_ERROR) {
        bits |= GUSTCUE_FAULT_STARTUP;
        legs = ALL_LEGS;
    }
    return bits | (legs & ALL_LEGS) << GUSTCUE_FAULT_LEG_SHIFT;
}

/* CONNECTING for too long: the drives (bit i = leg i) that did not come to Operation enabled. */
static uint32_t connect_timeout_legs(const gustcue_plugin *p)
{
    if (p->sup.state != GUSTCUE_STATE_CONNECTING || p->connecting_s <= p->connect_limit_s)
        return 0u;
    uint32_t legs = 0u;
    for (int i = 0; i < GC_CANBUS_NODES; i++)
        if (!(p->cst.have_actual >> i & 1u) || gc_cia402_decode(p->cst.statusword[i]) != GC_402_OPERATION_ENABLED)
            legs |= 1u << i;
    return legs ? legs : ALL_LEGS;
}

/* The drives (bit i = leg i) whose faults the supervisor acts on this step. */
static uint32_t can_fault_legs(const gustcue_plugin *p)
{
    const gc_canbus_status *st = &p->cst;
    const uint32_t state = p->sup.state;
    if (state == GUSTCUE_STATE_FAULT || state == GUSTCUE_STATE_PARKED)
        return 0u; /* a RESET always tries again: what still holds then parks at once from CONNECTING */
    if (st->phase == GC_CANBUS_ERROR)
        return ALL_LEGS;
    uint32_t legs = st->drive_faults | connect_timeout_legs(p);
    if (state == GUSTCUE_STATE_CONNECTING && p->connecting_s < CAN_FAULT_RESET_S) {
        /* the enable sequence is resetting the drives' own faults: those alone do not count yet */
        const uint32_t other = st->fault_heartbeat | st->fault_nmt | st->fault_tpdo | st->fault_following |
                               st->fault_busoff;
        legs &= ~((st->fault_statusword | st->fault_emcy) & ~other);
    }
    return legs & ALL_LEGS;
}

static uint32_t limit_legs(gustcue_plugin *p, const double Ld_m[GC_LEGS], const gc_pose *desired);
static uint32_t limit_step(gustcue_plugin *p);

/* One motion step with the drives: the supervisor on the last cycle's status, the chain or a ramp, the
 * limiter, then the CAN cycle that sends this step's legs. */
typedef struct can_ctl {
    double since_host_s;      /* host silence, s */
    int paused;               /* the host's PAUSED flag (HOLD) */
    int advance;              /* the chain may advance (valid, unpaused input) */
    int reset, shutdown;      /* the host's RESET flag; destroy */
} can_ctl;

static uint32_t chain_step(gustcue_plugin *p);

static uint32_t can_motion_step(gustcue_plugin *p, const can_ctl *ctl)
{
    gustcue_frame_out *o = &p->out;
    const uint32_t before = p->sup.state;
    const int watchdog = ctl->since_host_s > p->conf.can.watchdog_s;
    const uint32_t late = connect_timeout_legs(p); /* before the supervisor leaves CONNECTING for it */
    /* legs whose drive reports and is not in Operation enabled: the bus sends them their position actual,
     * so that is their command (the limiter holds them there, from rest). A drive that lags (a following
     * error) is not held: snapping its command back to a late position actual would be a jump; the bus
     * never sends it a target beyond following_error_max_m from its actual instead. */
    uint32_t idle = 0u;
    for (int i = 0; i < GC_LEGS; i++)
        if ((p->cst.have_actual >> i & 1u) && gc_cia402_decode(p->cst.statusword[i]) != GC_402_OPERATION_ENABLED)
            idle |= 1u << i;
    const gc_supervisor_in si = {p->cst.drives_ready, can_fault_legs(p), ctl->since_host_s, ctl->paused, ctl->reset,
                                 ctl->shutdown, o->leg_m, idle};
    gc_supervisor_step(&p->sup, &si, &p->sout);
    const gc_supervisor_out *so = &p->sout;
    const uint32_t state = so->state;
    const uint32_t now_bits = can_fault_bits(&p->cst) | (watchdog ? GUSTCUE_FAULT_WATCHDOG : 0u) |
                              (late ? GUSTCUE_FAULT_STARTUP | late << GUSTCUE_FAULT_LEG_SHIFT : 0u);
    uint32_t faults = 0u;

    if (state == GUSTCUE_STATE_CONNECTING && before != GUSTCUE_STATE_CONNECTING) {
        /* re-engaging after a host RESET: a lost node, a bus-off or a failed start-up starts the bus
         * again (NMT reset communication, boot-up, SDO); a drive's own fault is reset by enabling */
        if (p->latched & (GUSTCUE_FAULT_COMM | GUSTCUE_FAULT_BUS | GUSTCUE_FAULT_STARTUP) ||
            p->cst.phase == GC_CANBUS_ERROR)
            gc_canbus_restart(&p->bus);
        p->latched = 0u;
        p->connecting_s = 0.0;
    }
    if (state == GUSTCUE_STATE_CONNECTING)
        p->connecting_s += p->step_s;
    if (state == GUSTCUE_STATE_PARKING && before != GUSTCUE_STATE_PARKING)
        p->latched = now_bits;
    else if (state == GUSTCUE_STATE_PARKING && p->sup.after_fault)
        p->latched |= now_bits & ~GUSTCUE_FAULT_WATCHDOG; /* more drives may fail while parking */

    if (so->reset_chain)
        reset_chain(p);
    gc_limiter_set_speed_cap(&p->limiter, so->speed_cap_mps);
    for (int i = 0; i < GC_LEGS; i++)
        if (idle >> i & 1u)
            gc_limiter_hold(&p->limiter, i, p->cst.legs_actual_m[i]);
    if (so->run_chain) {
        if (ctl->advance && !ctl->paused)
            faults |= chain_step(p);
        faults |= limit_step(p);
    } else if (!so->target_legs_m) {
        /* CONNECTING: every leg stays where it is (the drives not enabled report their actual) */
        faults |= limit_legs(p, p->limiter.L_m, NULL);
    } else {
        faults |= limit_legs(p, so->target_legs_m, NULL) & ~GUSTCUE_FAULT_LIMITED; /* a ramp is limited by design */
    }
    /* faults are reset (by the enable sequence) only in CONNECTING: after create() or the host's RESET */
    can_cycle(p, !so->enable_drives ? GC_CANBUS_DISABLE
                 : state == GUSTCUE_STATE_CONNECTING ? GC_CANBUS_ENABLE : GC_CANBUS_ENABLE_KEEP, o->leg_m);
    o->state = state;
    const int parked = state == GUSTCUE_STATE_PARKING || state == GUSTCUE_STATE_PARKED || state == GUSTCUE_STATE_FAULT;
    return faults | now_bits | (parked ? p->latched : 0u);
}

/* create(): the transport, the bus and the supervisor; the drives' start-up (NMT reset communication,
 * boot-up, SDO configuration, NMT start) runs here, paced at the SYNC period, so that a drive that does
 * not answer is a create() error naming the node and the object. */
static int can_create(gustcue_plugin *p, char *err, size_t err_len)
{
    const gc_can_conf *cc = &p->conf.can;
    char sub[256];
    if (p->hooks.can) {
        p->tp = p->hooks.can;
    } else {
        if (gc_can_socket_open(&p->sock, cc->interface, cc->bus.node_ids, GC_CANBUS_NODES, sub, sizeof sub) != 0)
            return gc_errf(err, err_len, "[can] interface %s: %s", cc->interface, sub), -1;
        p->sock_open = 1;
        p->tp = &p->sock.tp;
    }
    if (gc_canbus_init(&p->bus, p->tp, &cc->bus, sub, sizeof sub) != 0)
        return gc_errf(err, err_len, "[can] %s", sub), -1;
    gc_supervisor_params sp = {1, {0}, {0}, cc->ramp_speed_mps, cc->watchdog_s, CAN_SETTLE_M};
    for (int i = 0; i < GC_LEGS; i++) {
        sp.park_legs_m[i] = cc->park_leg_m;
        sp.neutral_legs_m[i] = p->neutral_legs_m[i];
    }
    gc_supervisor_init(&p->sup, &sp);
    p->sout.state = p->sup.state;
    /* until the drives report where they are, the legs are said to be at the park pose */
    if (gc_limiter_init(&p->limiter, &p->conf.legs, p->step_s, sp.park_legs_m, sub, sizeof sub) != 0)
        return gc_errf(err, err_len, "[can] park_leg_m: %s", sub), -1;
    (void)limit_legs(p, sp.park_legs_m, NULL);
    p->out.state = p->sup.state;
    p->with_can = 1;

    /* the bound: every attempt's boot-up wait and its SDO transfers one after another, and a second */
    const gc_canbus_params *b = &cc->bus;
    const double attempt_s = (b->boot_timeout_ms + 64.0 * b->sdo_timeout_ms) * 1e-3 + 0.1;
    const double limit_s = (1.0 + b->startup_retries) * attempt_s + 1.0;
    p->connect_limit_s = limit_s + 1.0; /* a restart's start-up, then the enable sequence */
    const uint64_t n_max = (uint64_t)ceil(limit_s * 1e6 / b->sync_period_us);
    uint64_t deadline_us = mono_us();
    p->can_now_us = p->hooks.no_sleep ? 0u : deadline_us;
    for (uint64_t k = 0; k < n_max; k++) {
        can_cycle(p, 0, NULL);
        if (p->cst.phase == GC_CANBUS_RUNNING)
            return 0;
        if (p->cst.phase == GC_CANBUS_ERROR)
            return gc_errf(err, err_len, "[can] the drives did not start on %s: %s",
                           p->hooks.can ? "the given transport" : cc->interface, p->cst.message), -1;
        if (!p->hooks.no_sleep) {
            deadline_us += b->sync_period_us;
            sleep_until_us(deadline_us);
        }
    }
    return gc_errf(err, err_len, "[can] the drives did not start on %s within %.1f s (phase %s)",
                   p->hooks.can ? "the given transport" : cc->interface, limit_s, gc_canbus_phase_name(p->cst.phase)),
           -1;
}

/* 1 while any drive that reports is not yet disabled (switch on disabled, not ready, or in fault). */
static int any_drive_enabled(const gustcue_plugin *p)
{
    if (p->cst.phase != GC_CANBUS_RUNNING)
        return 0;
    for (int i = 0; i < GC_CANBUS_NODES; i++) {
        const gc_cia402_state s = gc_cia402_decode(p->cst.statusword[i]);
        if ((p->cst.have_actual >> i & 1u) && s != GC_402_SWITCH_ON_DISABLED && s != GC_402_NOT_READY &&
            s != GC_402_FAULT)
            return 1;
    }
    return 0;
}

/* Parks (the supervisor's shutdown ramp) and disables the drives, within park_timeout_s +
 * CAN_DISABLE_S of cycles; returns when done. Paced at the SYNC period unless sleep is 0. */
static void can_park_and_disable(gustcue_plugin *p, int sleep)
{
    const double limit_s = p->conf.can.park_timeout_s + CAN_DISABLE_S;
    const uint64_t n_max = (uint64_t)ceil(limit_s / p->step_s);
    uint64_t deadline_us = mono_us();
    const can_ctl ctl = {0.0, 0, 0, 0, 1};
    for (uint64_t k = 0; k < n_max; k++) {
        (void)can_motion_step(p, &ctl);
        const uint32_t st = p->sup.state;
        if ((st == GUSTCUE_STATE_PARKED || st == GUSTCUE_STATE_FAULT) && !any_drive_enabled(p))
            break;
        if (sleep) {
            deadline_us += p->conf.can.bus.sync_period_us;
            sleep_until_us(deadline_us);
        }
    }
}

/* After the park: NMT pre-operational to every drive (no more PDOs expected), then the transport closed. */
static void can_close(gustcue_plugin *p)
{
    if (p->with_can && p->bus.phase == GC_CANBUS_RUNNING) {
        gc_can_frame f;
        if (gc_co_nmt(&f, GC_CO_NMT_PREOP, 0) == 0)
            (void)gc_can_send(p->tp, &f);
    }
    if (p->sock_open)
        gc_can_close(&p->sock.tp);
    p->sock_open = 0;
}

#ifndef GC_SYSCONFDIR
#define GC_SYSCONFDIR "/etc"
#endif
#define GC_DEFAULT_CONF GC_SYSCONFDIR "/gustcue/plugin.conf"

gustcue_plugin *gc_plugin_create(const char *conf_path, char *err, size_t err_len)
{
    return gc_plugin_create_hooked(conf_path, NULL, err, err_len);
}

gustcue_plugin *gc_plugin_create_hooked(const char *conf_path, const gc_plugin_hooks *hooks, char *err,
                                        size_t err_len)
{
    if (!conf_path)
        conf_path = GC_DEFAULT_CONF;
    gustcue_plugin *p = calloc(1, sizeof *p);
    char sub[512];
    if (!p) {
        gc_errf(err, err_len, "gustcue: out of memory");
        return NULL;
    }
    if (hooks)
        p->hooks = *hooks;
    if (gc_conf_load(&p->conf, conf_path, err, err_len) != 0)
        goto fail;
    const gc_conf *c = &p->conf;
    p->step_s = 1.0 / c->rate_hz;
    p->max_steps = (int)ceil(GUSTCUE_MAX_CATCHUP_S * c->rate_hz);
    p->last_dt_s = p->step_s;
    p->hexapod = c->platform; /* the one gc_conf_load built and checked the neutral pose with */
    if (gc_washout_init(&p->washout, &c->washout, p->step_s, sub, sizeof sub) != 0 ||
        gc_augment_init(&p->augment, &c->augment, p->step_s, sub, sizeof sub) != 0)
        goto fail_sub;
    double neutral_m[GC_LEGS];
    gc_hexapod_ik(&p->hexapod, &p->commanded, neutral_m);
    if (gc_limiter_init(&p->limiter, &c->legs, p->step_s, neutral_m, sub, sizeof sub) != 0)
        goto fail_sub;
    if (c->turb_source == GC_TURB_PLUGIN && !(p->turb = gc_turb_create(&c->turb, sub, sizeof sub)))
        goto fail_sub;
    if (c->augment_full) {
        gc_aircraft ac;
        if (gc_aircraft_load(&ac, c->block2_aircraft, sub, sizeof sub) != 0 ||
            !(p->block2 = gc_flight_create(&ac, BLOCK2_RTOL, BLOCK2_ATOL, BLOCK2_MAX_STEPS, sub, sizeof sub)))
            goto fail_sub;
        p->block2_trim = gc_flight_trim_controls(p->block2);
    }
    level_flight(&p->in);
    memcpy(p->out.leg_m, neutral_m, sizeof neutral_m);
    memcpy(p->neutral_legs_m, neutral_m, sizeof neutral_m);
    p->out.state = GUSTCUE_STATE_ACTIVE;
    if (c->can_enabled && can_create(p, sub, sizeof sub) != 0)
        goto fail_sub;
    p->host_out = p->out;
    if (c->thread && start_thread(p, sub, sizeof sub) != 0)
        goto fail_sub;
    return p;
fail_sub:
    gc_errf(err, err_len, "%s: %s", conf_path, sub);
fail:
    gc_plugin_destroy(p);
    return NULL;
}

static void wait_parked_by_thread(gustcue_plugin *p);

void gc_plugin_destroy(gustcue_plugin *p)
{
    if (p && p->threaded && p->with_can)
        wait_parked_by_thread(p);
    if (p && p->threaded)
        gc_rtloop_stop(&p->loop);
    if (p && p->with_can && (!p->threaded || !atomic_load(&p->parked_done)))
        can_park_and_disable(p, !p->hooks.no_sleep); /* the thread is stopped: this thread is the bus's now */
    if (p)
        can_close(p); /* also the socket of a create() that failed after opening it */
    if (p) {
        gc_turb_destroy(p->turb);
        gc_flight_destroy(p->block2);
    }
    free(p);
}

void gc_plugin_set_observer(gustcue_plugin *p, gc_step_observer fn, void *user)
{
    p->observer = fn;
    p->observer_user = user;
}

double gc_plugin_step_s(const gustcue_plugin *p)
{
    return p->step_s;
}

/* The gust input T2 (w_G, m/s) of this step; with the plugin's own turbulence also T1 into the output:
 * the probe moves on from the held input's position with its velocity between host frames. */
static double gust_step(gustcue_plugin *p)
{
    gustcue_frame_out *o = &p->out;
    double w_G_mps = 0.0;
    if (p->conf.turb_source == GC_TURB_HOST) {
        w_G_mps = p->in.host_gust_B[2];
    } else if (p->turb) {
        double pos_m[3];
        for (int i = 0; i < 3; i++)
            pos_m[i] = p->in.pos_I[i] + p->in.vel_I[i] * p->since_input_s;
        gc_turb_gusts(p->turb, pos_m, p->in.vel_I, p->in.euler, o->gust_B);
        w_G_mps = o->gust_B[2]; /* [augmentation] input = w: T2 is the vertical gust alone */
    }
    p->since_input_s += p->step_s;
    return (p->in.flags & GUSTCUE_IN_ON_GROUND) ? 0.0 : w_G_mps;
}

/* Runs the washout and the augmentation one step from the held input into p->desired and p->out. */
static uint32_t chain_step(gustcue_plugin *p)
{
    gustcue_frame_out *o = &p->out;
    const double w_G_mps = gust_step(p);
    uint32_t faults = 0u;
    gc_washout_step(&p->washout, p->in.f_pilot_B, p->in.omega_B, o->S_I1, o->beta_S);
    if (p->block2) {
        /* block 2: the flight equations driven by T2 alone, from trim with the controls fixed; its
         * pilot-station heave acceleration is a_G. A CVODE failure costs this step's a_G and the
         * block goes back to trim (bounded cost: BLOCK2_MAX_STEPS internal steps at most). */
        const double T2[6] = {0.0, 0.0, w_G_mps, 0.0, 0.0, 0.0};
        gc_flight_out fo;
        double a_G_mps2 = 0.0;
        if (gc_flight_step(p->block2, p->step_s, &p->block2_trim, T2, &fo) == 0) {
            a_G_mps2 = fo.a_pilot_B[2];
        } else {
            faults |= GUSTCUE_FAULT_BLOCK2;
            gc_flight_reset(p->block2);
        }
        gc_augment_step_accel(&p->augment, a_G_mps2, o->a_aug_I, o->S_I2);
    } else {
        gc_augment_step(&p->augment, w_G_mps, o->a_aug_I, o->S_I2);
    }
    for (int i = 0; i < 3; i++) {
        p->desired.pos_m[i] = o->S_I1[i] + o->S_I2[i];
        p->desired.euler_rad[i] = o->beta_S[i];
    }
    if (all_finite_within(p->desired.pos_m, 3, 1e9) && all_finite_within(p->desired.euler_rad, 3, 1e9))
        return faults;
    /* Cannot happen with validated input; if it ever does, never let it reach the legs. */
    reset_chain(p);
    memset(o->S_I1, 0, sizeof o->S_I1);
    memset(o->S_I2, 0, sizeof o->S_I2);
    memset(o->a_aug_I, 0, sizeof o->a_aug_I);
    return faults | GUSTCUE_FAULT_INTERNAL;
}

/* Limits the desired legs Ld_m in actuator space into p->commanded and the output's pose and legs. desired:
 * the pose Ld_m came from (used as the commanded pose when no leg was limited), or NULL (the pose is then
 * the forward kinematics of the legs). */
static uint32_t limit_legs(gustcue_plugin *p, const double Ld_m[GC_LEGS], const gc_pose *desired)
{
    gustcue_frame_out *o = &p->out;
    double L_m[GC_LEGS];
    uint32_t faults = 0u;
    const unsigned held = p->limiter.held; /* legs not commanded (CAN): not the desired pose's either */
    const unsigned limited = gc_limiter_step(&p->limiter, Ld_m, L_m);
    if (limited == 0u && held == 0u && desired) {
        p->commanded = *desired;
        memcpy(o->leg_m, L_m, sizeof L_m);
    } else {
        if (limited)
            faults |= GUSTCUE_FAULT_LIMITED;
        gc_pose pose = p->commanded; /* warm start: the legs moved by at most v_max dt */
        if (gc_hexapod_fk(&p->hexapod, L_m, &pose, FK_MAX_ITER, FK_TOL_M) >= 0) {
            p->commanded = pose;
            gc_hexapod_ik(&p->hexapod, &p->commanded, o->leg_m);
        } else {
            faults |= GUSTCUE_FAULT_FK; /* the legs stay the limited ones; the pose is the last good one */
            memcpy(o->leg_m, L_m, sizeof L_m);
        }
    }
    memcpy(o->S_I, p->commanded.pos_m, sizeof o->S_I);
    memcpy(o->beta_S, p->commanded.euler_rad, sizeof o->beta_S);
    return faults;
}

/* Limits the desired pose (the chain's output). */
static uint32_t limit_step(gustcue_plugin *p)
{
    double Ld_m[GC_LEGS];
    gc_hexapod_ik(&p->hexapod, &p->desired, Ld_m);
    return limit_legs(p, Ld_m, &p->desired);
}

/* Host time to whole motion steps; the remainder carries over. */
static int steps_for(gustcue_plugin *p, double dt_s, uint32_t *faults)
{
    p->clock_s += dt_s;
    double n = floor(p->clock_s / p->step_s + 1e-9);
    if (n > p->max_steps) {
        *faults |= GUSTCUE_FAULT_OVERRUN;
        p->clock_s = 0.0;
        return p->max_steps;
    }
    p->clock_s = fmax(0.0, p->clock_s - n * p->step_s);
    return (int)n;
}

static int frame_threaded(gustcue_plugin *p, const gustcue_frame_in *in, gustcue_frame_out *out);

int gc_plugin_frame(gustcue_plugin *p, const gustcue_frame_in *in, gustcue_frame_out *out)
{
    if (!p) {
        if (out)
            memset(out, 0, sizeof *out);
        return GUSTCUE_ERR_ARG;
    }
    if (!in || !out) {
        if (out)
            *out = p->threaded ? p->host_out : p->out;
        return GUSTCUE_ERR_ARG;
    }
    if (p->threaded)
        return frame_threaded(p, in, out);
    uint32_t faults = 0u;
    int rc = GUSTCUE_OK;
    double dt_s = p->last_dt_s;
    int run_chain = 0;
    int reset = 0;
    if (input_valid(in)) {
        p->in = *in;
        p->since_input_s = 0.0;
        dt_s = in->dt_s;
        p->last_dt_s = dt_s;

        run_chain = !(in->flags & GUSTCUE_IN_PAUSED);
        reset = (in->flags & GUSTCUE_IN_RESET) != 0;
        if (reset) {
            reset_chain(p);
            if (p->turb)
                gc_turb_enter(p->turb, in->pos_I, in->vel_I); /* a reposition: fly on from here */
        }
    } else {
        /* Ignored: the chain does not advance; the legs keep obeying their limits over the frame. */
        faults |= GUSTCUE_FAULT_INPUT;
        rc = GUSTCUE_ERR_INPUT;
        if (in->dt_s >= 0.0 && in->dt_s <= 3600.0)
            dt_s = in->dt_s;
        p->silence_s += dt_s; /* invalid frames do not feed the watchdog */
    }
    const int n = steps_for(p, dt_s, &faults);
    if (!p->with_can)
        p->out.state = (run_chain || rc != GUSTCUE_OK) ? GUSTCUE_STATE_ACTIVE : GUSTCUE_STATE_HOLD;
    /* host silence: a valid frame ends a gap of dt_s; invalid frames extend the one since the last valid */
    const can_ctl ctl = {rc == GUSTCUE_OK ? dt_s : p->silence_s, rc == GUSTCUE_OK && !run_chain, run_chain, reset, 0};
    if (rc == GUSTCUE_OK)
        p->silence_s = 0.0;
    for (int k = 0; k < n; k++) {
        uint32_t step_faults;
        if (p->with_can) {
            step_faults = can_motion_step(p, &ctl);
        } else {
            step_faults = run_chain ? chain_step(p) : 0u;
            step_faults |= limit_step(p);
        }
        faults |= step_faults;
        if (p->observer) {
            p->out.faults = step_faults;
            p->observer(p->observer_user, &p->out);
        }
    }
    if (p->turb) {
        const gc_turb_state ts = gc_turb_state_now(p->turb);
        faults |= ts == GC_TURB_PENDING ? GUSTCUE_FAULT_TURB_PENDING : ts == GC_TURB_FAILED ? GUSTCUE_FAULT_TURB_FAILED : 0u;
    }
    p->out.faults = faults;
    *out = p->out;
    return rc;
}

/* ---- [motion] thread = true ---------------------------------------------------------------------- */

/* One cycle of the motion thread: the newest input (if any), one motion step, the output published. */
static void thread_cycle(void *user, double t_s)
{
    gustcue_plugin *p = user;
    host_input hi;
    int reset = 0;
    if (gc_handoff_take(&p->to_thread, &hi)) {
        p->in = hi.in;
        p->since_input_s = 0.0;
        p->thread_silence_s = 0.0;
        if (hi.reset_seq != p->thread_resets) {
            reset = 1;
            p->thread_resets = hi.reset_seq;
            reset_chain(p);
            if (p->turb)
                gc_turb_enter(p->turb, hi.in.pos_I, hi.in.vel_I);
        }
    }
    const int run_chain = !(p->in.flags & GUSTCUE_IN_PAUSED);
    uint32_t faults;
    if (p->with_can) {
        p->can_now_us = p->thread_base_us + (uint64_t)llround(t_s * 1e6);
        const can_ctl ctl = {p->thread_silence_s, !run_chain, run_chain, reset, atomic_load(&p->shutdown)};
        p->thread_silence_s += p->step_s;
        faults = can_motion_step(p, &ctl);
        const uint32_t st = p->sup.state;
        if (ctl.shutdown && (st == GUSTCUE_STATE_PARKED || st == GUSTCUE_STATE_FAULT) && !any_drive_enabled(p))
            atomic_store(&p->parked_done, 1);
    } else {
        faults = run_chain ? chain_step(p) : 0u;
        faults |= limit_step(p);
        p->out.state = run_chain ? GUSTCUE_STATE_ACTIVE : GUSTCUE_STATE_HOLD;
    }
    p->out.faults = faults;
    if (p->observer)
        p->observer(p->observer_user, &p->out);
    gc_handoff_put(&p->to_host, &p->out);
}

/* destroy() with the motion thread: the thread parks and disables the drives, for at most
 * park_timeout_s + CAN_DISABLE_S (polled every 10 ms); this thread only waits. */
static void wait_parked_by_thread(gustcue_plugin *p)
{
    atomic_store(&p->shutdown, 1);
    const double limit_s = p->conf.can.park_timeout_s + CAN_DISABLE_S;
    const uint64_t t0_us = mono_us();
    while (!atomic_load(&p->parked_done) && (double)(mono_us() - t0_us) * 1e-6 < limit_s) {
        const struct timespec ts = {0, 10000000L};
        nanosleep(&ts, NULL);
    }
}

static int start_thread(gustcue_plugin *p, char *err, size_t err_len)
{
    p->thread_base_us = p->can_now_us;
    gc_handoff_init(&p->to_thread, sizeof(host_input));
    gc_handoff_init(&p->to_host, sizeof(gustcue_frame_out));
    if (gc_rtloop_start(&p->loop, p->conf.rate_hz, p->conf.rt_priority, thread_cycle, p, err, err_len) != 0)
        return -1;
    p->threaded = 1;
    return 0;
}

/* frame() with the motion thread: hand the input over, return the newest output; never waits. */
static int frame_threaded(gustcue_plugin *p, const gustcue_frame_in *in, gustcue_frame_out *out)
{
    int rc = GUSTCUE_OK;
    uint32_t faults = 0u;
    if (input_valid(in)) {
        if (in->flags & GUSTCUE_IN_RESET)
            p->host_resets++;
        const host_input hi = {*in, p->host_resets};
        gc_handoff_put(&p->to_thread, &hi);
    } else {
        rc = GUSTCUE_ERR_INPUT;
        faults |= GUSTCUE_FAULT_INPUT;
    }
    gc_handoff_take(&p->to_host, &p->host_out); /* unchanged when the thread has published nothing new */
    *out = p->host_out;
    out->faults |= faults;
    if (!p->loop.realtime && p->conf.rt_priority > 0)
        out->faults |= GUSTCUE_FAULT_NOT_RT;
    if (p->turb) {
        const gc_turb_state ts = gc_turb_state_now(p->turb);
        out->faults |= ts == GC_TURB_PENDING ? GUSTCUE_FAULT_TURB_PENDING : ts == GC_TURB_FAILED ? GUSTCUE_FAULT_TURB_FAILED : 0u;
    }
    return rc;
}
