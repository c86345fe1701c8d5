/* SPDX-License-Identifier: GPL-2.0-or-later */
/*
 * bench_frame - how long one gustcue frame() call takes, and proof that it does not allocate.
 *
 *   build/bench/bench_frame build/gustcue.so plugin.conf
 *
 * Loads the plugin exactly as a host does (dlopen, dlsym(GUSTCUE_API_SYMBOL), abi_version check,
 * create) and times single frame() calls with CLOCK_MONOTONIC in four scenarios:
 *   level           500 Hz host frames, steady level flight f = (0, 0, -g)
 *   manoeuvre+turb  500 Hz, sums of sinusoids on f_pilot_B, omega_B and host_gust_B (limiter mostly idle)
 *   saturating      500 Hz, +-6 m/s^2 heave steps and 0.5 rad/s rates (limiter and forward kinematics busy)
 *   60 Hz host      dt_s = 1/60 (8-9 motion steps per host frame), manoeuvre+turb inputs
 * Each runs 5,000 warm-up frames then 200,000 timed frames on a fresh instance. The figures are
 * order statistics of single calls on an unpinned machine: a report, not a pass/fail test.
 *
 * The one requirement it does check: frame() must not touch the heap. malloc, calloc, realloc, free and
 * the aligned variants are defined in the executable (bench_util.h, BENCH_UTIL_HEAP), forwarding to
 * glibc's __libc_* entry points and counting calls while counting is switched on (around create(), to
 * prove the interposition reaches the plugin, and around the frames of each scenario). Because the
 * executable comes first in the global lookup scope, the dlopen()ed plugin's calls resolve to these
 * definitions. Only symbols that the executable exports dynamically are reached; without -rdynamic,
 * GNU ld exports a definition when a linked shared library (here libc) references or defines the same
 * name, which covers all of these, but the check below looks each one up at run time and reports which
 * are live. Two back-stops for a call that escaped the counter: any free() of a non-NULL pointer fails
 * the run, and so does growth of glibc's in-use heap (mallinfo2) over a scenario (this catches aligned
 * allocations; a small malloc served from the thread cache does not change the figure, so it is a
 * back-stop only).
 * Under AddressSanitizer the sanitizer owns malloc, so nothing is defined; the sanitizer's
 * allocation hooks count instead.
 *
 * Exit status: 0 on success; 1 if the plugin cannot be loaded, create() fails, a frame() returns an
 * error, the counting cannot be shown to work, or any heap call happens in frame(); 2 on bad usage.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

#include "gustcue/gustcue.h"

#define BENCH_UTIL_HEAP
#include "bench_util.h"

#define WARMUP_FRAMES   5000u
#define TIMED_FRAMES    200000u
#define CLOCK_PAIRS     200000u
#define DEFAULT_RATE_HZ 500.0
#define TWO_PI          6.283185307179586

/* ------------------------------------------------------------------------------------------------- */
/* Small helpers                                                                                      */

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r' || s[n - 1] == '\n'))
        s[--n] = '\0';
    return s;
}

/* [motion] rate_hz from the conf, to know how many motion steps a host frame holds (the plugin has
 * already validated the file; this only reads the one number). */
static double conf_rate_hz(const char *path, int *found)
{
    double rate = DEFAULT_RATE_HZ;
    *found = 0;
    FILE *f = fopen(path, "r");
    if (!f)
        return rate;
    char line[1024];
    int in_motion = 0;
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, ";#")] = '\0';
        char *s = trim(line);
        if (s[0] == '[') {
            s[strcspn(s, "]")] = '\0';
            in_motion = strcasecmp(trim(s + 1), "motion") == 0;
            continue;
        }
        char *eq = strchr(s, '=');
        if (!in_motion || !eq)
            continue;
        *eq = '\0';
        if (strcasecmp(trim(s), "rate_hz") != 0)
            continue;
        char *end;
        const double v = strtod(eq + 1, &end);
        if (end != eq + 1 && v > 0.0) {
            rate = v;
            *found = 1;
        }
    }
    fclose(f);
    return rate;
}

/* Motion steps in host frame k (0-based since create) with ratio r = dt_s * rate_hz, as documented in
 * gustcue.h: whole steps of the accumulated host time, the remainder carried. */
static unsigned steps_in_frame(unsigned long k, double r)
{
    return (unsigned)(floor((double)(k + 1) * r + 1e-9) - floor((double)k * r + 1e-9));
}

/* ------------------------------------------------------------------------------------------------- */
/* Scenarios                                                                                          */

typedef enum input_kind { IN_LEVEL, IN_MANOEUVRE, IN_SATURATING } input_kind;

typedef struct scenario {
    const char *name;
    input_kind kind;
    double dt_s;
} scenario;

static double square(double t_s, double period_s)
{
    return fmod(t_s, period_s) < 0.5 * period_s ? 1.0 : -1.0;
}

/* The host's input for the frame ending at t_s. euler and pos_I are integrated in place, like a host. */
static void fill_input(input_kind kind, double t_s, double dt_s, gustcue_frame_in *in)
{
    const double g = GUSTCUE_G_MPS2, w = TWO_PI * t_s;
    in->t_s = t_s;
    in->dt_s = dt_s;
    in->tas_mps = 120.0;
    in->vel_I[0] = 120.0;
    in->flags = 0u;
    switch (kind) {
    case IN_LEVEL:
        in->f_pilot_B[0] = 0.0;
        in->f_pilot_B[1] = 0.0;
        in->f_pilot_B[2] = -g;
        break;
    case IN_MANOEUVRE:
        /* +-1.5 m/s^2, +-0.1 rad/s and ~2 m/s of vertical gust, mostly above the washout breaks so the
         * platform stays well inside its envelope. */
        in->f_pilot_B[0] = 0.7 * sin(w * 0.9) + 0.5 * sin(w * 2.3 + 0.7) + 0.3 * sin(w * 0.15 + 1.1);
        in->f_pilot_B[1] = 0.6 * sin(w * 1.1 + 1.3) + 0.6 * sin(w * 3.1 + 2.1) + 0.3 * sin(w * 0.2 + 0.4);
        in->f_pilot_B[2] = -g + 0.8 * sin(w * 1.3 + 0.4) + 0.5 * sin(w * 2.7 + 1.9) + 0.2 * sin(w * 0.25);
        in->omega_B[0] = 0.06 * sin(w * 0.7) + 0.04 * sin(w * 1.9 + 0.5);
        in->omega_B[1] = 0.06 * sin(w * 0.6 + 1.1) + 0.04 * sin(w * 1.7 + 2.5);
        in->omega_B[2] = 0.05 * sin(w * 0.3 + 0.3) + 0.05 * sin(w * 1.2 + 1.7);
        in->host_gust_B[0] = 0.8 * sin(w * 0.4 + 0.2) + 0.4 * sin(w * 1.3);
        in->host_gust_B[1] = 0.8 * sin(w * 0.5 + 1.2) + 0.4 * sin(w * 1.7);
        in->host_gust_B[2] = 0.9 * sin(w * 1.1) + 0.7 * sin(w * 2.3 + 0.9) + 0.4 * sin(w * 4.1 + 2.2);
        in->host_gust_B[3] = 0.01 * sin(w * 2.1);
        in->host_gust_B[4] = 0.01 * sin(w * 1.9 + 0.6);
        in->host_gust_B[5] = 0.005 * sin(w * 0.9);
        break;
    case IN_SATURATING:
        /* Far beyond the envelope: +-6 m/s^2 heave steps every 2 s, surge and sway steps, 0.5 rad/s rates
         * and 4 m/s gusts, so the legs hit their length, speed and acceleration limits. */
        in->f_pilot_B[0] = 3.0 * square(t_s, 6.0);
        in->f_pilot_B[1] = 2.0 * square(t_s + 1.0, 10.0);
        in->f_pilot_B[2] = -g + 6.0 * square(t_s, 4.0);
        in->omega_B[0] = 0.5 * sin(w * 0.25);
        in->omega_B[1] = 0.5 * sin(w * 0.2 + 1.0);
        in->omega_B[2] = 0.5 * sin(w * 0.15 + 2.0);
        in->host_gust_B[2] = 3.0 * sin(w * 0.5) + 1.0 * sin(w * 1.7 + 0.4);
        break;
    }
    for (int i = 0; i < 3; i++) {
        in->euler[i] += in->omega_B[i] * dt_s; /* a plausible attitude, not a rigid-body integration */
        in->pos_I[i] += in->vel_I[i] * dt_s;
    }
}

typedef struct result {
    stats frame, step;
    double steps_per_frame;
    double limited_frac, fk_frac;
    unsigned long create_allocs, destroy_frees, rc_errors;
    heap_calls heap;
    long long heap_growth;
} result;

/* Creates a fresh instance, runs warm-up and timed frames, destroys it. frame_ns and step_ns hold
 * TIMED_FRAMES samples each, allocated by the caller. Returns 0, or -1 if create() failed. */
static int run_scenario(const gustcue_api *api, const char *conf, double rate_hz, const scenario *sc, double *frame_ns,
                        double *step_ns, result *r)
{
    char err[512] = "";
    memset(r, 0, sizeof *r);

    counting_start();
    gustcue_plugin *p = api->create(conf, err, sizeof err);
    r->create_allocs = counting_stop().allocs;
    if (!p) {
        fprintf(stderr, "bench_frame: %s: create() failed: %s\n", sc->name, err[0] ? err : "(no message)");
        return -1;
    }

    gustcue_frame_in in;
    gustcue_frame_out out;
    memset(&in, 0, sizeof in);
    memset(&out, 0, sizeof out);
    in.pos_I[2] = -3000.0;
    const double ratio = sc->dt_s * rate_hz;
    unsigned long limited = 0, fk = 0, steps_total = 0;
    double sum_ns = 0.0;

    const size_t heap_before = heap_in_use();
    counting_start();
    for (unsigned long k = 0; k < WARMUP_FRAMES + TIMED_FRAMES; k++) {
        fill_input(sc->kind, (double)(k + 1) * sc->dt_s, sc->dt_s, &in);
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        const int rc = api->frame(p, &in, &out);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        if (rc != GUSTCUE_OK)
            r->rc_errors++;
        if (k < WARMUP_FRAMES)
            continue;
        const size_t i = k - WARMUP_FRAMES;
        const unsigned n = steps_in_frame(k, ratio);
        frame_ns[i] = (double)ts_diff_ns(&t0, &t1);
        step_ns[i] = frame_ns[i] / (double)(n ? n : 1u);
        sum_ns += frame_ns[i];
        steps_total += n;
        limited += (out.faults & GUSTCUE_FAULT_LIMITED) != 0u;
        fk += (out.faults & GUSTCUE_FAULT_FK) != 0u;
    }
    r->heap = counting_stop();
    r->heap_growth = (long long)heap_in_use() - (long long)heap_before;
    counting_start();
    api->destroy(p); /* only the plugin itself calls free() here: proof its own calls are counted */
    r->destroy_frees = counting_stop().frees;

    r->frame = summarize(frame_ns, TIMED_FRAMES);
    r->step = summarize(step_ns, TIMED_FRAMES);
    if (steps_total > 0)
        r->step.mean = sum_ns / (double)steps_total; /* per step of the whole run, not a mean of ratios */
    r->steps_per_frame = (double)steps_total / TIMED_FRAMES;
    r->limited_frac = (double)limited / TIMED_FRAMES;
    r->fk_frac = (double)fk / TIMED_FRAMES;
    return 0;
}

static void print_row(const char *name, const char *unit, const stats *s)
{
    printf("%-15s %-5s %8.0f %8.0f %8.0f %9.0f %9.1f", name, unit, s->median, s->p99, s->p999, s->max, s->mean);
}

/* ------------------------------------------------------------------------------------------------- */

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: %s PLUGIN.so PLUGIN.conf\n", argc > 0 ? argv[0] : "bench_frame");
        return 2;
    }
    const char *plugin_path = argv[1], *conf_path = argv[2];

    void *lib = dlopen(plugin_path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "bench_frame: dlopen: %s\n", dlerror());
        return 1;
    }
    void *sym = dlsym(lib, GUSTCUE_API_SYMBOL);
    if (!sym) {
        fprintf(stderr, "bench_frame: dlsym(%s): %s\n", GUSTCUE_API_SYMBOL, dlerror());
        dlclose(lib);
        return 1;
    }
    gustcue_plugin_api_fn get_api;
    _Static_assert(sizeof get_api == sizeof sym, "POSIX: function and object pointers have one size");
    memcpy(&get_api, &sym, sizeof get_api);
    const gustcue_api *api = get_api();
    if (!api || api->abi_version != GUSTCUE_ABI_VERSION || !api->create || !api->frame || !api->destroy ||
        !api->version) {
        fprintf(stderr, "bench_frame: %s: ABI version %u, expected %u (or an incomplete API table)\n", plugin_path,
                api ? (unsigned)api->abi_version : 0u, (unsigned)GUSTCUE_ABI_VERSION);
        dlclose(lib);
        return 1;
    }

    char cpu[256];
    cpu_model(cpu, sizeof cpu);
    int rate_found;
    const double rate_hz = conf_rate_hz(conf_path, &rate_found);
    printf("gustcue frame() benchmark: plugin %s, version %s, ABI %u\n", plugin_path, api->version(),
           (unsigned)api->abi_version);
    printf("cpu: %s\n", cpu);
    printf("conf: %s, [motion] rate_hz = %g%s\n", conf_path, rate_hz, rate_found ? "" : " (not found; assumed)");
    printf("note: medians and percentiles of single frame() calls (%u timed after %u warm-up frames per\n"
           "      scenario, fresh instance each, unpinned, other load not controlled). A report, not a\n"
           "      pass/fail test; the one requirement checked is that frame() makes no heap calls.\n",
           TIMED_FRAMES, WARMUP_FRAMES);
#if BENCH_ASAN
    printf("note: built with AddressSanitizer: timings are not representative; heap calls are counted\n"
           "      with the sanitizer's malloc/free hooks instead of an interposed malloc.\n");
    const int interposed = counting_install();
    if (!interposed)
        printf("interposition: __sanitizer_install_malloc_and_free_hooks failed\n");
#else
    const int interposed = counting_install() && report_interposition();
#endif

    /* All sample storage before any timed loop; touched once so no page fault lands in a scenario. */
    double *frame_ns = malloc(TIMED_FRAMES * sizeof *frame_ns);
    double *step_ns = malloc(TIMED_FRAMES * sizeof *step_ns);
    double *clock_ns = malloc(CLOCK_PAIRS * sizeof *clock_ns);
    if (!frame_ns || !step_ns || !clock_ns) {
        fprintf(stderr, "bench_frame: out of memory\n");
        return 1;
    }
    memset(frame_ns, 0, TIMED_FRAMES * sizeof *frame_ns);
    memset(step_ns, 0, TIMED_FRAMES * sizeof *step_ns);

    const stats clk = clock_pair_stats(clock_ns, CLOCK_PAIRS);
    struct timespec res;
    clock_getres(CLOCK_MONOTONIC, &res);
    printf("clock: CLOCK_MONOTONIC, resolution %ld ns; back-to-back clock_gettime pair: median %.0f ns,\n"
           "       p99 %.0f ns (included in every sample below, not subtracted)\n",
           (long)res.tv_nsec, clk.median, clk.p99);

    const scenario scenarios[] = {
        {"level", IN_LEVEL, 0.002},
        {"manoeuvre+turb", IN_MANOEUVRE, 0.002},
        {"saturating", IN_SATURATING, 0.002},
        {"60 Hz host", IN_MANOEUVRE, 1.0 / 60.0},
    };
    int status = 0;
    unsigned long allocs_after_create = 0, frees_after_create = 0, create_allocs = 0, destroy_frees = 0;
    long long heap_growth = 0;
    int header_done = 0;
    const double t_start = now_ns();
    for (size_t s = 0; s < sizeof scenarios / sizeof scenarios[0]; s++) {
        const scenario *sc = &scenarios[s];
        result r;
        if (run_scenario(api, conf_path, rate_hz, sc, frame_ns, step_ns, &r) != 0) {
            status = 1;
            break;
        }
        if (!header_done) {
            create_allocs = r.create_allocs;
            destroy_frees = r.destroy_frees;
            printf("heap calls during create(): %lu allocations, during destroy(): %lu frees (%s)\n", create_allocs,
                   destroy_frees,
                   create_allocs > 0 && destroy_frees > 0 ? "the counter sees the plugin's calls"
                                                          : "NOT SEEN: counting misses the plugin");
            printf("\n%-15s %-5s %8s %8s %8s %9s %9s  %s\n", "scenario", "per", "median", "p99", "p99.9", "max", "mean",
                   "(ns)   steps/frame  limited  fk-fail  heap calls");
            header_done = 1;
        }
        print_row(sc->name, "frame", &r.frame);
        printf("   %11.2f  %6.2f%%  %6.2f%%  %lu alloc %lu free\n", r.steps_per_frame, 100.0 * r.limited_frac,
               100.0 * r.fk_frac, r.heap.allocs, r.heap.frees);
        if (r.steps_per_frame > 1.0 + 1e-9) {
            print_row("", "step", &r.step);
            printf("\n");
        }
        if (r.rc_errors) {
            printf("  %s: %lu frame() calls returned an error\n", sc->name, r.rc_errors);
            status = 1;
        }
        if (r.heap_growth > 0)
            printf("  %s: glibc heap in use grew by %lld bytes over the frames\n", sc->name, r.heap_growth);
        allocs_after_create += r.heap.allocs;
        frees_after_create += r.heap.frees;
        heap_growth += r.heap_growth > 0 ? r.heap_growth : 0;
    }
    const double wall_s = (now_ns() - t_start) * 1e-9;

    if (status == 0) {
        printf("\nallocations after create: %lu (frees: %lu, glibc heap growth: %lld bytes; counted over\n"
               "all warm-up and timed frames of every scenario)\n",
               allocs_after_create, frees_after_create, heap_growth);
        printf("wall time of the scenarios: %.1f s\n", wall_s);
        if (!interposed || create_allocs == 0 || destroy_frees == 0) {
            printf("FAIL: the heap-call counting could not be shown to reach the plugin\n");
            status = 1;
        } else if (allocs_after_create != 0 || frees_after_create != 0 || heap_growth != 0) {
            printf("FAIL: frame() must not touch the heap\n");
            status = 1;
        }
    }
    free(clock_ns);
    free(step_ns);
    free(frame_ns);
    dlclose(lib);
    return status;
}
