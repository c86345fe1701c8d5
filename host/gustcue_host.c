/* gustcue-host: a small driver host for the gustcue plugin.
 *
 *   gustcue-host --plugin build/gustcue.so --conf FILE --rate HZ --duration S --input SPEC
 *                --out run.csv [--quiet]
 *
 * Loads the plugin with dlopen() + dlsym(GUSTCUE_API_SYMBOL) (it is never linked), checks the ABI
 * version, create()s one instance, calls frame() once per host frame and destroy()s it; writes every
 * frame's input and output to a CSV (which the replay term reads back) and prints a summary. */
#include "host.h"

#include <dlfcn.h>
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#define PROG "gustcue-host"

typedef struct host_options {
    const char *plugin, *conf, *input, *out;
    double rate_hz, duration_s;
    bool have_duration, quiet, help;
} host_options;

typedef struct host_plugin {
    void *dl;
    const gustcue_api *api;
    gustcue_plugin *inst;
} host_plugin;

typedef struct host_stats {
    size_t frames, rc_bad, first_bad;
    int first_bad_rc;
    size_t limited, fault_input, fault_overrun, fault_fk, fault_internal;
    double s_sum2[3], s_peak[3];       /* S_I1_z, S_I2_z, S_I_z */
    double b_sum2[3], b_peak[3];       /* beta_S phi, theta, psi (rad) */
    double leg_min, leg_max;
} host_stats;

static void usage(FILE *f)
{
    fprintf(f,
"usage: " PROG " --plugin LIB.so --conf FILE [--rate HZ] --duration S [--input SPEC]\n"
"                    [--out FILE.csv|-] [--quiet]\n"
"       " PROG " --help\n"
"\n"
"Loads the gustcue plugin LIB.so with dlopen(), creates it from the INI file FILE and flies it for\n"
"S seconds at HZ host frames per second (frame k at t_s = k/HZ, dt_s = 1/HZ), one frame() per frame.\n"
"\n"
"options (also accepted as --option=VALUE):\n"
"  --plugin LIB.so   the plugin library (required; a name without '/' is taken from the current\n"
"                    directory)\n"
"  --conf FILE       the plugin's INI configuration, passed to create() (required)\n"
"  --rate HZ         host frame rate, Hz (default 60)\n"
"  --duration S      run time, s: the frames with t_s < S (required, except with replay, where it\n"
"                    defaults to the whole file and otherwise limits the run to rows with\n"
"                    t_s - t_s(first row) < S)\n"
"  --input SPEC      what the aircraft does (default level); see below\n"
"  --out FILE.csv    write one CSV row per frame ('-' is stdout; without --out no CSV is written)\n"
"  --quiet           no summary on stderr\n"
"  --help, -h        this text\n"
"\n"
"SPEC: terms joined by '+', each added on top of steady level flight (f_pilot_B = (0, 0, -g), zero\n"
"rates and attitude, tas 205.8 m/s (400 kt), pos_I = (tas t, 0, -6400.8 m), vel_I = (tas, 0, 0),\n"
"no host gust, flags 0). Times are host times t_s in seconds. Only a '+' followed by a letter\n"
"separates terms, so 1e+3 and +2 stay numbers.\n"
"  level                       nothing added\n"
"  step:AXIS:AMP[:T0_S]        AMP added for t >= T0 (default T0 = 1 s)\n"
"  sine:AXIS:AMP:W_RADPS[:T0_S] AMP sin(W (t - T0)) added for t >= T0 (default T0 = 0)\n"
"  turb:SIGMA_MPS[:SEED]       host vertical turbulence added to host_gust_B[2] (w_G): Dryden filter\n"
"                              (MIL-F-8785C, L = 762 m, V = tas) driven by Gaussian white noise from\n"
"                              a splitmix64 generator seeded with SEED (default 1), discretised\n"
"                              exactly at the frame's dt; std dev SIGMA once it has built up from\n"
"                              rest (a few L/V = 3.7 s); no gust while tas < 0.1 m/s\n"
"  replay:FILE.csv             frames from a CSV with a header line (this program's --out format or\n"
"                              any subset of its input columns, matched by name; other columns are\n"
"                              ignored, missing ones keep the level-flight value; with a t_s column\n"
"                              each row is one frame and dt_s defaults to the t_s difference, first\n"
"                              row 1/HZ); at most one replay term\n"
"  pause:T0_S:T1_S             flag PAUSED for T0 <= t < T1\n"
"  reset:T0_S                  flag RESET on the first frame with t >= T0\n"
"  ground                      flag ON_GROUND on every frame\n"
"AXIS: fx fy fz (f_pilot_B, m/s^2), p q r (omega_B, rad/s), phi theta psi (euler, rad),\n"
"      ug vg wg (host_gust_B[0..2], m/s), pg qg rg (host_gust_B[3..5], rad/s), tas (tas_mps, m/s;\n"
"      pos_I and vel_I keep the level-flight values)\n"
"example: --input 'turb:2.18:7+step:fz:-2.0:20+step:fz:2.0:23'\n"
"\n"
"CSV columns: t_s,dt_s,f_pilot_B_x..z,omega_B_p..r,euler_phi..psi,pos_I_n..d,vel_I_n..d,tas_mps,\n"
"host_gust_B_u..r,flags, then gust_B_u..r,a_aug_I_x..z,S_I1_x..z,S_I2_x..z,S_I_x..z,\n"
"beta_S_phi..psi,leg_1_m..leg_6_m,state,faults,rc (%%.17g, so a run's CSV replays exactly).\n"
"\n"
"exit status: 0 run completed (frames with rc != 0 are counted in the summary), 1 plugin could not\n"
"be loaded or created (its message is printed) or the CSV could not be written, 2 usage error\n"
"(bad option, SPEC or replay file, or an --out file that cannot be created).\n");
}

__attribute__((format(printf, 1, 2)))
static int usage_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs(PROG ": ", stderr);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputs("\n" PROG ": try '" PROG " --help'\n", stderr);
    return HOST_EXIT_USAGE;
}

/* Returns -1 to continue, or an exit status. */
static int parse_args(int argc, char **argv, host_options *o)
{
    memset(o, 0, sizeof *o);
    o->rate_hz = HOST_RATE_HZ;
    o->input = "level";
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            o->help = true;
            return HOST_EXIT_OK;
        }
        if (strcmp(arg, "--quiet") == 0) {
            o->quiet = true;
            continue;
        }
        static const char *const valued[] = { "--plugin", "--conf", "--rate", "--duration", "--input", "--out" };
        size_t which = sizeof valued / sizeof valued[0];
        const char *val = NULL;
        for (size_t v = 0; v < sizeof valued / sizeof valued[0]; v++) {
            size_t n = strlen(valued[v]);
            if (strncmp(arg, valued[v], n) == 0 && (arg[n] == '\0' || arg[n] == '=')) {
                which = v;
                val = arg[n] == '=' ? arg + n + 1 : NULL;
                break;
            }
        }
        if (which == sizeof valued / sizeof valued[0]) {
            if (arg[0] == '-' && arg[1] != '\0')
                return usage_error("unknown option '%s'", arg);
            return usage_error("unexpected argument '%s'", arg);
        }
        if (val == NULL) {
            if (i + 1 >= argc)
                return usage_error("%s needs a value", valued[which]);
            val = argv[++i];
        }
        switch (which) {
        case 0: o->plugin = val; break;
        case 1: o->conf = val; break;
        case 2:
            if (!host_parse_double(val, &o->rate_hz) || !(o->rate_hz > 0.0) || o->rate_hz > 1e6)
                return usage_error("--rate: '%s' is not a frame rate (a number of Hz, 0 < HZ <= 1e6)", val);
            break;
        case 3:
            if (!host_parse_double(val, &o->duration_s) || !(o->duration_s > 0.0))
                return usage_error("--duration: '%s' is not a duration (a number of seconds > 0)", val);
            o->have_duration = true;
            break;
        case 4: o->input = val; break;
        case 5: o->out = val; break;
        default: break;
        }
    }
    if (o->plugin == NULL || *o->plugin == '\0')
        return usage_error("--plugin LIB.so is required");
    if (o->conf == NULL || *o->conf == '\0')
        return usage_error("--conf FILE is required");
    if (o->out != NULL && *o->out == '\0')
        return usage_error("--out: empty file name (use '-' for stdout)");
    if (o->have_duration && o->duration_s * o->rate_hz > 1e9)
        return usage_error("--duration %g s at %g Hz is more than 1e9 frames", o->duration_s, o->rate_hz);
    return -1;
}

static int plugin_load(host_plugin *hp, const char *path, char *err, size_t err_len)
{
    memset(hp, 0, sizeof *hp);
    /* dlopen() searches the library path for a bare name; a host is given a file. */
    char *full = malloc(strlen(path) + 3);
    if (full == NULL) {
        snprintf(err, err_len, "out of memory");
        return -1;
    }
    sprintf(full, "%s%s", strchr(path, '/') ? "" : "./", path);
    dlerror();
    hp->dl = dlopen(full, RTLD_NOW | RTLD_LOCAL);
    free(full);
    if (hp->dl == NULL) {
        const char *e = dlerror();
        snprintf(err, err_len, "cannot load plugin: %s", e ? e : path);
        return -1;
    }
    dlerror();
    void *sym = dlsym(hp->dl, GUSTCUE_API_SYMBOL);
    const char *e = dlerror();
    if (sym == NULL || e != NULL) {
        snprintf(err, err_len, "%s: no symbol " GUSTCUE_API_SYMBOL ": %s", path, e ? e : "NULL");
        return -1;
    }
    gustcue_plugin_api_fn fn;
    _Static_assert(sizeof fn == sizeof sym, "function and object pointers differ in size");
    memcpy(&fn, &sym, sizeof fn);
    hp->api = fn();
    if (hp->api == NULL) {
        snprintf(err, err_len, "%s: " GUSTCUE_API_SYMBOL "() returned NULL", path);
        return -1;
    }
    if (hp->api->abi_version != GUSTCUE_ABI_VERSION) {
        snprintf(err, err_len, "%s: ABI version %" PRIu32 ", this host speaks %u", path,
                 hp->api->abi_version, GUSTCUE_ABI_VERSION);
        return -1;
    }
    if (hp->api->create == NULL || hp->api->frame == NULL || hp->api->destroy == NULL) {
        snprintf(err, err_len, "%s: the API table has a NULL create, frame or destroy", path);
        return -1;
    }
    return 0;
}

static void plugin_unload(host_plugin *hp)
{
    if (hp->inst != NULL)
        hp->api->destroy(hp->inst);
    hp->inst = NULL;
    if (hp->dl != NULL)
        dlclose(hp->dl);
    hp->dl = NULL;
}

static void stats_init(host_stats *st)
{
    memset(st, 0, sizeof *st);
    st->leg_min = INFINITY;
    st->leg_max = -INFINITY;
}

static void acc(double *sum2, double *peak, double v)
{
    *sum2 += v * v;
    if (fabs(v) > *peak || isnan(v))
        *peak = isnan(v) ? v : fabs(v);
}

static void stats_add(host_stats *st, const gustcue_frame_out *out, int rc, size_t k)
{
    st->frames++;
    if (rc != GUSTCUE_OK) {
        if (st->rc_bad == 0) {
            st->first_bad = k;
            st->first_bad_rc = rc;
        }
        st->rc_bad++;
    }
    if (out->faults & GUSTCUE_FAULT_LIMITED)  st->limited++;
    if (out->faults & GUSTCUE_FAULT_INPUT)    st->fault_input++;
    if (out->faults & GUSTCUE_FAULT_OVERRUN)  st->fault_overrun++;
    if (out->faults & GUSTCUE_FAULT_FK)       st->fault_fk++;
    if (out->faults & GUSTCUE_FAULT_INTERNAL) st->fault_internal++;
    acc(&st->s_sum2[0], &st->s_peak[0], out->S_I1[2]);
    acc(&st->s_sum2[1], &st->s_peak[1], out->S_I2[2]);
    acc(&st->s_sum2[2], &st->s_peak[2], out->S_I[2]);
    for (int i = 0; i < 3; i++)
        acc(&st->b_sum2[i], &st->b_peak[i], out->beta_S[i]);
    for (int i = 0; i < 6; i++) {
        if (out->leg_m[i] < st->leg_min) st->leg_min = out->leg_m[i];
        if (out->leg_m[i] > st->leg_max) st->leg_max = out->leg_m[i];
    }
}

static void stats_print(const host_stats *st, const host_options *o, const char *version)
{
    const double n = st->frames > 0 ? (double)st->frames : 1.0, deg = 180.0 / M_PI;
    fprintf(stderr, PROG ": plugin %s, %zu frames at %g Hz, input '%s'\n", version, st->frames,
            o->rate_hz, o->input);
    fprintf(stderr, "  frames with rc != 0: %zu", st->rc_bad);
    if (st->rc_bad > 0)
        fprintf(stderr, " (first: frame %zu, rc %d: %s)", st->first_bad, st->first_bad_rc,
                gustcue_strerror(st->first_bad_rc));
    fputc('\n', stderr);
    static const char *const sname[3] = { "S_I1_z", "S_I2_z", "S_I_z " };
    for (int i = 0; i < 3; i++)
        fprintf(stderr, "  %s      rms %10.6f m    peak |.| %10.6f m\n", sname[i], sqrt(st->s_sum2[i] / n),
                st->s_peak[i]);
    static const char *const bname[3] = { "phi  ", "theta", "psi  " };
    for (int i = 0; i < 3; i++)
        fprintf(stderr, "  beta_S %s rms %10.6f deg  peak |.| %10.6f deg\n", bname[i],
                sqrt(st->b_sum2[i] / n) * deg, st->b_peak[i] * deg);
    if (st->frames > 0)
        fprintf(stderr, "  leg length   min %.6f m  max %.6f m\n", st->leg_min, st->leg_max);
    fprintf(stderr, "  frames LIMITED: %zu", st->limited);
    if (st->fault_input || st->fault_overrun || st->fault_fk || st->fault_internal)
        fprintf(stderr, "   (INPUT %zu, OVERRUN %zu, FK %zu, INTERNAL %zu)", st->fault_input,
                st->fault_overrun, st->fault_fk, st->fault_internal);
    fputc('\n', stderr);
}

int main(int argc, char **argv)
{
    host_options opt;
    int rc = parse_args(argc, argv, &opt);
    if (opt.help) {
        usage(stdout);
        return fflush(stdout) == 0 ? HOST_EXIT_OK : HOST_EXIT_PLUGIN;
    }
    if (rc >= 0)
        return rc;

    char err[1024] = "";
    host_input hi;
    if (host_input_parse(&hi, opt.input, opt.rate_hz, err, sizeof err) != 0) {
        host_input_free(&hi);
        return usage_error("%s", err);
    }
    if (!hi.has_replay && !opt.have_duration) {
        host_input_free(&hi);
        return usage_error("--duration S is required (except with a replay term)");
    }
    bool truncated;
    size_t nframes = host_input_frames(&hi, opt.have_duration, opt.duration_s, &truncated);
    if (truncated && !opt.quiet)
        fprintf(stderr, PROG ": note: replay:%s ends before --duration %g s; running its %zu rows\n",
                hi.replay.path, opt.duration_s, nframes);

    host_plugin hp;
    if (plugin_load(&hp, opt.plugin, err, sizeof err) != 0) {
        fprintf(stderr, PROG ": %s\n", err);
        plugin_unload(&hp);
        host_input_free(&hi);
        return HOST_EXIT_PLUGIN;
    }
    err[0] = '\0';
    hp.inst = hp.api->create(opt.conf, err, sizeof err);
    err[sizeof err - 1] = '\0';
    if (hp.inst == NULL) {
        fprintf(stderr, PROG ": plugin create failed: %s\n", err[0] ? err : "(the plugin gave no message)");
        plugin_unload(&hp);
        host_input_free(&hi);
        return HOST_EXIT_PLUGIN;
    }

    FILE *csv = NULL;
    char *csv_buf = NULL;
    if (opt.out != NULL) {
        csv = strcmp(opt.out, "-") == 0 ? stdout : fopen(opt.out, "w");
        if (csv == NULL) {
            int e = errno;
            plugin_unload(&hp);
            host_input_free(&hi);
            return usage_error("--out: cannot create '%s': %s", opt.out, strerror(e));
        }
        if (csv != stdout && (csv_buf = malloc(1u << 20)) != NULL)
            setvbuf(csv, csv_buf, _IOFBF, 1u << 20);
    }

    int status = HOST_EXIT_OK;
    if (csv != NULL && host_csv_header(csv) != 0)
        status = HOST_EXIT_PLUGIN;

    /* The frame loop: no allocation, no I/O other than the buffered CSV row. */
    host_stats st;
    stats_init(&st);
    gustcue_frame_in in;
    gustcue_frame_out out;
    for (size_t k = 0; k < nframes && status == HOST_EXIT_OK; k++) {
        host_input_frame(&hi, k, &in);
        memset(&out, 0, sizeof out);
        int frc = hp.api->frame(hp.inst, &in, &out);
        stats_add(&st, &out, frc, k);
        if (csv != NULL && host_csv_row(csv, &in, &out, frc) != 0)
            status = HOST_EXIT_PLUGIN;
    }

    /* The version string lives in the plugin: copy it before dlclose(). */
    char version[64];
    const char *v = hp.api->version != NULL ? hp.api->version() : NULL;
    snprintf(version, sizeof version, "%s", v != NULL ? v : "(no version)");
    plugin_unload(&hp);
    if (csv != NULL) {
        int e = 0;
        if (fflush(csv) != 0 || ferror(csv))
            e = errno ? errno : EIO;
        if (csv != stdout && fclose(csv) != 0 && e == 0)
            e = errno ? errno : EIO;
        if (e != 0 || status != HOST_EXIT_OK) {
            fprintf(stderr, PROG ": writing '%s' failed: %s\n", opt.out, strerror(e ? e : EIO));
            status = HOST_EXIT_PLUGIN;
        }
    }
    free(csv_buf);
    if (!opt.quiet)
        stats_print(&st, &opt, version);
    host_input_free(&hi);
    return status;
}
