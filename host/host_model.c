/* SPDX-License-Identifier: GPL-2.0-or-later */
/* --aircraft: the host's own block 1 (the paper's Fig. 4), the nonlinear flight equations of
 * src/gc_flight.c trimmed at the aircraft file's condition, and the --scenario inputs that fly it.
 * Everything is allocated at create; host_model_frame() allocates nothing. */
#include "util/gc_err.h"
#include "host.h"

#include <math.h>
#include <stdarg.h>
#include <string.h>

/* Block-1 integrator settings: relative and absolute tolerance, most internal steps per frame. */
#define HOST_MODEL_RTOL      1e-8
#define HOST_MODEL_ATOL      1e-10
#define HOST_MODEL_MAX_STEPS 500

/* Largest gust-step amplitude (the ABI's bound on host_gust_B[2]), m/s, and doublet amplitude, deg. */
#define HOST_GUST_STEP_MAX_MPS 200.0
#define HOST_DOUBLET_MAX_DEG   30.0

/* ---- --scenario --------------------------------------------------------------------------------- */

int host_scenario_parse(host_scenario *s, const char *text, char *err, size_t err_len)
{
    memset(s, 0, sizeof *s);
    s->text = text;
    if (strcmp(text, "level") == 0) {
        s->kind = HOST_SCENARIO_LEVEL;
        return 0;
    }
    if (strcmp(text, "gust-step") == 0 || strncmp(text, "gust-step:", 10) == 0) {
        s->kind = HOST_SCENARIO_GUST_STEP;
        const char *w = text[9] == ':' ? text + 10 : NULL;
        if (w == NULL || *w == '\0')
            return gc_errf(err, err_len,
                           "--scenario '%s': expected gust-step:W_MPS (the step's vertical gust, "
                           "m/s, w_G > 0 a downdraft)",
                           text);
        if (!host_parse_double(w, &s->amp) || fabs(s->amp) > HOST_GUST_STEP_MAX_MPS)
            return gc_errf(err, err_len,
                           "--scenario '%s': W_MPS '%s' is not a gust in m/s (a finite number, "
                           "|W| <= %g)",
                           text, w, HOST_GUST_STEP_MAX_MPS);
        return 0;
    }
    if (strcmp(text, "pilot-doublet") == 0 || strncmp(text, "pilot-doublet:", 14) == 0) {
        s->kind = HOST_SCENARIO_DOUBLET;
        double deg = HOST_DOUBLET_DEG;
        if (text[13] == ':') {
            const char *a = text + 14;
            if (!host_parse_double(a, &deg) || fabs(deg) > HOST_DOUBLET_MAX_DEG)
                return gc_errf(err, err_len,
                               "--scenario '%s': AMP_DEG '%s' is not an elevator amplitude in "
                               "degrees (a finite number, |AMP| <= %g)",
                               text, a, HOST_DOUBLET_MAX_DEG);
        }
        s->amp = deg * (M_PI / 180.0);
        return 0;
    }
    return gc_errf(err, err_len,
                   "--scenario '%s': unknown scenario (expected level, gust-step:W_MPS or "
                   "pilot-doublet[:AMP_DEG])",
                   text);
}

void host_scenario_gust(const host_scenario *s, double t_s, double gust_B[6])
{
    memset(gust_B, 0, 6 * sizeof gust_B[0]);
    if (s->kind == HOST_SCENARIO_GUST_STEP && t_s >= HOST_SCENARIO_T0_S)
        gust_B[2] = s->amp;
}

bool host_scenario_plugin_gust(const host_scenario *s)
{
    return s->kind != HOST_SCENARIO_DOUBLET;
}

bool host_scenario_host_gust(const host_scenario *s)
{
    return s->kind == HOST_SCENARIO_LEVEL;
}

/* The controls at host time t_s: trim, plus the doublet's elevator. */
static void scenario_controls(const host_scenario *s, const gc_controls *trim, double t_s, gc_controls *c)
{
    *c = *trim;
    if (s->kind != HOST_SCENARIO_DOUBLET)
        return;
    const double t0 = HOST_SCENARIO_T0_S;
    if (t_s >= t0 && t_s < t0 + 1.0)
        c->de_rad += s->amp;
    else if (t_s >= t0 + 1.0 && t_s < t0 + 2.0)
        c->de_rad -= s->amp;
}

/* ---- block 1 ------------------------------------------------------------------------------------ */

int host_model_create(host_model *m, const char *path, char *err, size_t err_len)
{
    memset(m, 0, sizeof *m);
    m->path = path;
    char msg[768];
    msg[0] = '\0';
    if (gc_aircraft_load(&m->ac, path, msg, sizeof msg) != 0) {
        gc_errf(err, err_len, "--aircraft: %s", msg[0] ? msg : path);
        return -1;
    }
    m->fl = gc_flight_create(&m->ac, HOST_MODEL_RTOL, HOST_MODEL_ATOL, HOST_MODEL_MAX_STEPS, msg, sizeof msg);
    if (m->fl == NULL) {
        gc_errf(err, err_len, "--aircraft %s: block 1 could not be created: %s", path, msg[0] ? msg : "(no message)");
        return -2;
    }
    /* Trim again for the residual (create trimmed already; this leaves the same trim point at t = 0). */
    if (gc_flight_trim(m->fl, &m->trim, &m->trim_residual, msg, sizeof msg) != 0) {
        gc_errf(err, err_len, "--aircraft %s: block 1 could not be trimmed: %s", path, msg[0] ? msg : "(no message)");
        return -2;
    }
    const double still[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    m->ctl = m->trim;
    gc_flight_outputs(m->fl, &m->trim, still, &m->out);
    m->trim_alpha_rad = m->out.alpha_rad;
    m->alt0_m = -m->out.pos_I[2];
    m->tas0_mps = m->out.tas_mps;
    return 0;
}

int host_model_frame(host_model *m, const host_scenario *s, size_t k, double t_s, const double T1[6])
{
    scenario_controls(s, &m->trim, t_s, &m->ctl);
    memcpy(m->gust_B, T1, sizeof m->gust_B);
    if (k == 0) {
        gc_flight_outputs(m->fl, &m->ctl, m->gust_B, &m->out);
        return 0;
    }
    /* Up to t_s from where the model is: t_s - t is exact (the two are within a factor of 2), so the
     * model's time lands on t_s exactly and does not drift from k / rate. */
    gc_flight_out o;
    int rc = gc_flight_step(m->fl, t_s - m->out.t_s, &m->ctl, m->gust_B, &o);
    if (rc != 0) {
        m->fail_rc = rc;
        return -1;
    }
    m->out = o;
    return 0;
}

void host_model_frame_in(const host_model *m, double dt_s, gustcue_frame_in *in)
{
    in->t_s = m->out.t_s;
    in->dt_s = dt_s;
    memcpy(in->f_pilot_B, m->out.f_pilot_B, sizeof in->f_pilot_B);
    memcpy(in->omega_B, m->out.omega_B, sizeof in->omega_B);
    memcpy(in->euler, m->out.euler, sizeof in->euler);
    memcpy(in->pos_I, m->out.pos_I, sizeof in->pos_I);
    memcpy(in->vel_I, m->out.vel_I, sizeof in->vel_I);
    in->tas_mps = m->out.tas_mps;
}

void host_model_row_get(const host_model *m, host_model_row *row)
{
    const gc_flight_out *o = &m->out;
    memcpy(row->vel_B, o->vel_B, sizeof row->vel_B);
    memcpy(row->omega_B, o->omega_B, sizeof row->omega_B);
    memcpy(row->euler, o->euler, sizeof row->euler);
    memcpy(row->pos_I, o->pos_I, sizeof row->pos_I);
    row->alpha_rad = o->alpha_rad;
    row->beta_rad = o->beta_rad;
    row->tas_mps = o->tas_mps;
    memcpy(row->f_pilot_B, o->f_pilot_B, sizeof row->f_pilot_B);
    memcpy(row->a_pilot_B, o->a_pilot_B, sizeof row->a_pilot_B);
    memcpy(row->gust_B, m->gust_B, sizeof row->gust_B);
    row->de_rad = m->ctl.de_rad;
}

void host_model_stats(const host_model *m, long *steps, long *rhs_evals)
{
    *steps = *rhs_evals = 0;
    if (m->fl != NULL)
        gc_flight_stats(m->fl, steps, rhs_evals);
}

void host_model_destroy(host_model *m)
{
    if (m->fl != NULL)
        gc_flight_destroy(m->fl);
    m->fl = NULL;
}
