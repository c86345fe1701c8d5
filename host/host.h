/* gustcue-host internals: the driver host that dlopen()s gustcue.so and flies it through a scripted or
 * replayed input. Split into host_input.c (the --input SPEC: terms, host turbulence, replay reader),
 * host_csv.c (the run CSV columns and writer) and gustcue_host.c (command line, plugin loading, the
 * frame loop and the summary). There is no global mutable state: everything lives in the structs below
 * and is passed around explicitly. */
#ifndef GUSTCUE_HOST_H
#define GUSTCUE_HOST_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "gustcue/gustcue.h"

/* Exit statuses. */
#define HOST_EXIT_OK     0 /* the run completed */
#define HOST_EXIT_PLUGIN 1 /* the plugin could not be loaded or created, or the CSV could not be written */
#define HOST_EXIT_USAGE  2 /* bad command line, --input SPEC or replay file */

/* Steady level flight, the default frame: 400 kt true airspeed northbound at 21,000 ft. */
#define HOST_TAS_MPS   205.8
#define HOST_DOWN_M    (-6400.8)
#define HOST_RATE_HZ   60.0

/* Host-turbulence Dryden vertical filter (MIL-F-8785C, medium altitude): scale length, m. */
#define HOST_DRYDEN_L_M 762.0

/* ---- numbers ---------------------------------------------------------------------------------- */

/* Parses the whole of s (no leading/trailing junk, not empty) as a finite double. */
bool host_parse_double(const char *s, double *out);
/* Parses the whole of s as a decimal unsigned 64-bit integer (digits only, no sign). */
bool host_parse_u64(const char *s, uint64_t *out);

/* ---- CSV columns (host_csv.c) ----------------------------------------------------------------- */

/* One double column of the run CSV: its name and the byte offset of the double in its struct. */
typedef struct host_column {
    const char *name;
    size_t offset;
} host_column;

/* The 24 double input columns (t_s ... host_gust_B_r) in CSV order, offsets into gustcue_frame_in;
 * the flags column (uint32_t) follows them. */
size_t host_in_columns(const host_column **cols);
#define HOST_FLAGS_COLUMN "flags"
/* The 27 double output columns (gust_B_u ... leg_6_m) in CSV order, offsets into gustcue_frame_out;
 * state, faults and rc follow them. */
size_t host_out_columns(const host_column **cols);

/* Writes the header line. Returns 0, or -1 on a write error. */
int host_csv_header(FILE *f);
/* Writes one row (%.17g for every double so values round-trip). Returns 0, or -1 on a write error. */
int host_csv_row(FILE *f, const gustcue_frame_in *in, const gustcue_frame_out *out, int rc);

/* ---- the --input SPEC (host_input.c) ---------------------------------------------------------- */

typedef enum host_term_kind {
    HOST_TERM_LEVEL,
    HOST_TERM_STEP,
    HOST_TERM_SINE,
    HOST_TERM_TURB,
    HOST_TERM_REPLAY,
    HOST_TERM_PAUSE,
    HOST_TERM_RESET,
    HOST_TERM_GROUND
} host_term_kind;

/* Dryden vertical gust filter state, exactly discretised for the frame's dt and V (recomputed only
 * when either changes). State x = (x1, x2): x1' = -lam x1 + n, x2' = -lam x2 + x1, w_G = c1 x1 + c2 x2. */
typedef struct host_turb {
    double sigma_mps;
    uint64_t rng;          /* splitmix64 state */
    double x[2];
    bool started;          /* the first frame outputs the initial (zero) state */
    bool have_disc;        /* the discretisation below is valid for (disc_dt, disc_v) */
    double disc_dt, disc_v;
    double phi_d, phi_h;   /* e^{A dt} = phi_d [[1, 0], [phi_h, 1]] */
    double l11, l21, l22;  /* Cholesky factor of the discrete process-noise covariance */
    double c1, c2;         /* output row */
} host_turb;

typedef struct host_term {
    host_term_kind kind;
    size_t offset;         /* step/sine: byte offset of the double in gustcue_frame_in */
    double amp, w, t0, t1; /* step/sine amplitude and rad/s; start (and pause end) time, s */
    bool fired;            /* reset: already applied */
    host_turb turb;
} host_term;

/* A replay file loaded into memory before the run: one complete gustcue_frame_in per row. */
typedef struct host_replay {
    char *path;
    gustcue_frame_in *rows;
    size_t n;
} host_replay;

typedef struct host_input {
    char *spec;            /* the SPEC as given (for messages) */
    host_term *terms;
    size_t nterms;
    bool has_replay;
    host_replay replay;
    double rate_hz;
} host_input;

/* Parses SPEC for a host running at rate_hz (and loads a replay file). Returns 0, or -1 with a
 * one-line message naming the offending term in err. */
int host_input_parse(host_input *hi, const char *spec, double rate_hz, char *err, size_t err_len);
/* Frames to run: without replay, the frames with t = k/rate < duration_s; with replay, the file's
 * rows (the whole file, or the rows with t - t_first < duration_s when have_duration). *truncated is
 * set when --duration asked for more than the replay file holds. */
size_t host_input_frames(const host_input *hi, bool have_duration, double duration_s, bool *truncated);
/* Fills frame k (0-based; called once per frame, in order). Allocates nothing. */
void host_input_frame(host_input *hi, size_t k, gustcue_frame_in *in);
void host_input_free(host_input *hi);

/* Steady level flight at time t_s. */
void host_level_flight(double t_s, double dt_s, gustcue_frame_in *in);

/* The Dryden filter on its own (used by host_input.c; exposed for checks). */
void host_turb_init(host_turb *tb, double sigma_mps, uint64_t seed);
/* Advances by dt_s (not on the first call) at airspeed v_mps and returns w_G, m/s. */
double host_turb_step(host_turb *tb, double dt_s, double v_mps);

#endif
