#include "gc_plugin.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "gc_augment.h"
#include "gc_aircraft.h"
#include "gc_conf.h"
#include "gc_err.h"
#include "gc_flight.h"
#include "gc_handoff.h"
#include "gc_hexapod.h"
#include "gc_limiter.h"
#include "gc_rtloop.h"
#include "gc_turb.h"
#include "gc_washout.h"

#define FK_MAX_ITER 8     /* warm-started Newton needs 1-3 */
#define FK_TOL_M 1e-12    /* leg residual, m */
/* Block 2 (model = full): CVODE tolerances (gc_flight's recommendation: 1e-8 took 5.7 internal steps a
 * 2 ms frame in strong gusts for no accuracy that matters) and the most internal steps a motion step */
#define BLOCK2_RTOL 1e-6
#define BLOCK2_ATOL 1e-8
#define BLOCK2_MAX_STEPS 50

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

#ifndef GC_SYSCONFDIR
#define GC_SYSCONFDIR "/etc"
#endif
#define GC_DEFAULT_CONF GC_SYSCONFDIR "/gustcue/plugin.conf"

gustcue_plugin *gc_plugin_create(const char *conf_path, char *err, size_t err_len)
{
    if (!conf_path)
        conf_path = GC_DEFAULT_CONF;
    gustcue_plugin *p = calloc(1, sizeof *p);
    char sub[256];
    if (!p) {
        gc_errf(err, err_len, "gustcue: out of memory");
        return NULL;
    }
    if (gc_conf_load(&p->conf, conf_path, err, err_len) != 0)
        goto fail;
    const gc_conf *c = &p->conf;
    p->step_s = 1.0 / c->rate_hz;
    p->max_steps = (int)ceil(GUSTCUE_MAX_CATCHUP_S * c->rate_hz);
    p->last_dt_s = p->step_s;
    if (gc_washout_init(&p->washout, &c->washout, p->step_s, sub, sizeof sub) != 0 ||
        gc_augment_init(&p->augment, &c->augment, p->step_s, sub, sizeof sub) != 0 ||
        gc_hexapod_init(&p->hexapod, c->base_joints_m, c->top_joints_m, c->neutral_height_m, sub, sizeof sub) != 0)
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
    p->out.state = GUSTCUE_STATE_ACTIVE;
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

void gc_plugin_destroy(gustcue_plugin *p)
{
    if (p && p->threaded)
        gc_rtloop_stop(&p->loop);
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

/* Limits the desired pose in actuator space into p->commanded and the output's pose and legs. */
static uint32_t limit_step(gustcue_plugin *p)
{
    gustcue_frame_out *o = &p->out;
    double Ld_m[GC_LEGS], L_m[GC_LEGS];
    uint32_t faults = 0u;
    gc_hexapod_ik(&p->hexapod, &p->desired, Ld_m);
    if (gc_limiter_step(&p->limiter, Ld_m, L_m) == 0u) {
        p->commanded = p->desired;
        memcpy(o->leg_m, L_m, sizeof L_m);
    } else {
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
    if (input_valid(in)) {
        p->in = *in;
        p->since_input_s = 0.0;
        dt_s = in->dt_s;
        p->last_dt_s = dt_s;
        run_chain = !(in->flags & GUSTCUE_IN_PAUSED);
        if (in->flags & GUSTCUE_IN_RESET) {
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
    }
    const int n = steps_for(p, dt_s, &faults);
    p->out.state = (run_chain || rc != GUSTCUE_OK) ? GUSTCUE_STATE_ACTIVE : GUSTCUE_STATE_HOLD;
    for (int k = 0; k < n; k++) {
        uint32_t step_faults = run_chain ? chain_step(p) : 0u;
        step_faults |= limit_step(p);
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
    (void)t_s;
    gustcue_plugin *p = user;
    host_input hi;
    if (gc_handoff_take(&p->to_thread, &hi)) {
        p->in = hi.in;
        p->since_input_s = 0.0;
        if (hi.reset_seq != p->thread_resets) {
            p->thread_resets = hi.reset_seq;
            reset_chain(p);
            if (p->turb)
                gc_turb_enter(p->turb, hi.in.pos_I, hi.in.vel_I);
        }
    }
    const int run_chain = !(p->in.flags & GUSTCUE_IN_PAUSED);
    uint32_t faults = run_chain ? chain_step(p) : 0u;
    faults |= limit_step(p);
    p->out.state = run_chain ? GUSTCUE_STATE_ACTIVE : GUSTCUE_STATE_HOLD;
    p->out.faults = faults;
    if (p->observer)
        p->observer(p->observer_user, &p->out);
    gc_handoff_put(&p->to_host, &p->out);
}

static int start_thread(gustcue_plugin *p, char *err, size_t err_len)
{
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
