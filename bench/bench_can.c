/*
 * bench_can - how long one gc_canbus_cycle takes with six drives running and tracking, with and without
 * faults arriving.
 *
 *   build/bench/bench_can
 *
 * The master drives six emulated CiA 402 CSP drives (tests/gc_fakedrives.h) on the in-memory fake
 * transport. Each scenario brings the bus up on a fresh rig (NMT, SDO start-up, enable, untimed) until
 * it tracks, then runs 5,000 warm-up and 200,000 timed cycles of 2 ms simulated time; the legs follow
 * slow sinusoids (50 mm, 0.2..0.5 Hz). Only the master's gc_canbus_cycle call is timed
 * (CLOCK_MONOTONIC around it); the fake drives' reaction and the fault injection run between the
 * timed calls. Scenarios:
 *   tracking    no faults
 *   hb loss     drive 2 stops its heartbeat for 300 cycles (600 ms > the 250 ms consumer timeout),
 *               then resumes for 300 cycles, and so on
 *   emcy        drive 4 sends EMCY 0x2300 every 50 cycles and EMCY 0x0000 25 cycles after each
 *   bus-off     a bus-off error frame every 500 cycles
 *   all         the three together
 * Besides all timed cycles, the cycles in which the fault mask (gc_canbus_status.drive_faults)
 * changed are summarised separately ("transitions"): the cost of the cycle that detects or clears a
 * fault. Figures are order statistics of single calls on an unpinned machine: a report, not a
 * pass/fail test. Exit status 0, or 1 when a rig does not come up, a cycle returns an error or the
 * fake drives saw a frame a real drive would refuse.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "gc_canbus.h"

#include "../tests/gc_fakedrives.h"

#define WARMUP_CYCLES 5000u
#define TIMED_CYCLES 200000u
#define CLOCK_PAIRS 200000u
#define PERIOD_US 2000u          /* SYNC period, us (500 Hz) */
#define CPM 100000.0             /* position counts per metre of leg */
#define OFFSET_M 0.5             /* leg length at 0 counts, m */
#define LEG_AMPL_M 0.05          /* leg motion amplitude, m */
#define TWO_PI 6.283185307179586

enum { F_HB = 1, F_EMCY = 2, F_BUSOFF = 4 };

typedef struct scenario {
    const char *name;
    int faults; /* F_* */
} scenario;

typedef struct rig {
    gc_fakedrives fd;
    gc_canbus bus;
    gc_canbus_params p;
    uint64_t now_us;
    double base_m[GC_CANBUS_NODES]; /* leg lengths at bring-up, m */
    double legs_m[GC_CANBUS_NODES];
    gc_canbus_status st;
} rig;

typedef struct stats {
    double median, p99, p999, max, mean; /* us */
} stats;

static int64_t ts_diff_ns(const struct timespec *a, const struct timespec *b)
{
    return (int64_t)(b->tv_sec - a->tv_sec) * 1000000000 + (int64_t)(b->tv_nsec - a->tv_nsec);
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Nearest-rank percentile of a sorted array. */
static double percentile(const double *sorted, size_t n, double q)
{
    size_t rank = (size_t)ceil(q * (double)n);
    if (rank < 1)
        rank = 1;
    if (rank > n)
        rank = n;
    return sorted[rank - 1];
}

/* Sorts v (n > 0) in place. */
static stats summarize(double *v, size_t n)
{
    stats s;
    double sum = 0.0;
    for (size_t i = 0; i < n; i++)
        sum += v[i];
    qsort(v, n, sizeof v[0], cmp_double);
    s.median = percentile(v, n, 0.5);
    s.p99 = percentile(v, n, 0.99);
    s.p999 = percentile(v, n, 0.999);
    s.max = v[n - 1];
    s.mean = sum / (double)n;
    return s;
}

static void cpu_model(char *buf, size_t len)
{
    snprintf(buf, len, "unknown");
    FILE *f = fopen("/proc/cpuinfo", "r");
    if (!f)
        return;
    char line[512];
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "model name", 10) != 0)
            continue;
        const char *colon = strchr(line, ':');
        if (!colon)
            continue;
        colon++;
        while (*colon == ' ' || *colon == '\t')
            colon++;
        snprintf(buf, len, "%.*s", (int)strcspn(colon, "\r\n"), colon);
        break;
    }
    fclose(f);
}

/* The legs at cycle k: each around its bring-up length, 50 mm at 0.2 + 0.06 i Hz. */
static void legs_at(rig *r, uint64_t k)
{
    const double t_s = (double)k * (double)PERIOD_US * 1e-6;
    for (int i = 0; i < GC_CANBUS_NODES; i++)
        r->legs_m[i] = r->base_m[i] + LEG_AMPL_M * sin(TWO_PI * (0.2 + 0.06 * i) * t_s);
}

/* One cycle; returns its duration, ns. The drives react after it (untimed). */
static double cycle(rig *r, int *rc)
{
    r->now_us += PERIOD_US;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    const int c = gc_canbus_cycle(&r->bus, r->now_us, 1, r->legs_m, &r->st);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    if (c != 0)
        *rc = c;
    gc_fakedrives_react(&r->fd, r->now_us);
    return (double)ts_diff_ns(&t0, &t1);
}

/* A fresh bus up to tracking (untimed). Returns 0, or -1 with a message. */
static int rig_up(rig *r)
{
    static const uint8_t ids[GC_CANBUS_NODES] = {3, 4, 5, 6, 7, 9};
    int32_t park[GC_CANBUS_NODES];
    memset(r, 0, sizeof *r);
    for (int i = 0; i < GC_CANBUS_NODES; i++) {
        park[i] = 20000 + 1000 * i; /* counts: legs 0.70..0.75 m */
        r->p.node_ids[i] = ids[i];
    }
    if (gc_fakedrives_init(&r->fd, ids, park) != 0) {
        fprintf(stderr, "bench_can: gc_fakedrives_init failed\n");
        return -1;
    }
    r->p.sync_period_us = PERIOD_US;
    r->p.heartbeat_timeout_ms = 250;
    r->p.heartbeat_producer_ms = 100;
    r->p.sdo_timeout_ms = 50;
    r->p.boot_timeout_ms = 200;
    r->p.counts_per_m = CPM;
    r->p.position_offset_m = OFFSET_M;
    r->p.following_error_max_m = 0.005;
    char err[256];
    if (gc_canbus_init(&r->bus, gc_fakedrives_transport(&r->fd), &r->p, err, sizeof err) != 0) {
        fprintf(stderr, "bench_can: gc_canbus_init: %s\n", err);
        return -1;
    }
    r->now_us = 1000000u;
    for (int i = 0; i < GC_CANBUS_NODES; i++)
        r->base_m[i] = OFFSET_M + park[i] / CPM;
    memcpy(r->legs_m, r->base_m, sizeof r->legs_m);
    int rc = 0;
    for (int k = 0; k < 2000; k++) {
        cycle(r, &rc);
        if (r->st.tracking && r->st.drive_faults == 0)
            return rc;
        if (r->st.phase == GC_CANBUS_ERROR)
            break;
    }
    fprintf(stderr, "bench_can: the bus did not come up to tracking (phase %s: %s)\n",
            gc_canbus_phase_name(r->st.phase), r->st.message ? r->st.message : "");
    return -1;
}

/* Faults for the cycle after k (put on the bus now, drained by the next cycle). */
static void inject(rig *r, int faults, uint64_t k)
{
    if ((faults & F_HB) && k % 600 == 0)
        gc_fakedrives_stop_heartbeat(&r->fd, 2);
    if ((faults & F_HB) && k % 600 == 300)
        gc_fakedrives_resume_heartbeat(&r->fd, 2);
    if ((faults & F_EMCY) && k % 50 == 0)
        gc_fakedrives_emcy(&r->fd, 4, 0x2300); /* output current */
    if ((faults & F_EMCY) && k % 50 == 25)
        gc_fakedrives_emcy(&r->fd, 4, 0x0000);
    if ((faults & F_BUSOFF) && k % 500 == 250)
        gc_fakedrives_busoff(&r->fd);
}

typedef struct result {
    stats all, trans;
    size_t n_trans;
    double rx_mean, tx_mean;    /* frames per timed cycle */
    unsigned rx_max, tx_max;    /* frames in one cycle */
    double faulted_frac, tracking_frac;
    uint64_t rx_backlog_cycles, tx_dropped;
} result;

static int run(const scenario *sc, rig *r, double *ns, double *trans_ns, result *res)
{
    if (rig_up(r) != 0)
        return -1;
    memset(res, 0, sizeof *res);
    int rc = 0;
    uint32_t prev_faults = r->st.drive_faults;
    uint64_t rx = 0, tx = 0, faulted = 0, tracking = 0;
    const uint64_t backlog0 = r->st.rx_backlog_cycles, dropped0 = r->st.tx_dropped;
    for (uint64_t k = 0; k < WARMUP_CYCLES + TIMED_CYCLES; k++) {
        legs_at(r, k);
        const double t_ns = cycle(r, &rc);
        inject(r, sc->faults, k);
        const uint32_t f = r->st.drive_faults;
        if (k >= WARMUP_CYCLES) {
            ns[k - WARMUP_CYCLES] = t_ns * 1e-3; /* us */
            if (f != prev_faults)
                trans_ns[res->n_trans++] = t_ns * 1e-3;
            rx += r->st.rx_frames;
            tx += r->st.tx_frames;
            if (r->st.rx_frames > res->rx_max)
                res->rx_max = r->st.rx_frames;
            if (r->st.tx_frames > res->tx_max)
                res->tx_max = r->st.tx_frames;
            faulted += f != 0;
            tracking += r->st.tracking != 0;
        }
        prev_faults = f;
    }
    if (rc != 0) {
        fprintf(stderr, "bench_can: %s: gc_canbus_cycle returned %d\n", sc->name, rc);
        return -1;
    }
    if (r->fd.unexpected || r->fd.inject_failed) {
        fprintf(stderr, "bench_can: %s: the fake drives saw %llu unexpected frames, lost %llu (%s)\n", sc->name,
                (unsigned long long)r->fd.unexpected, (unsigned long long)r->fd.inject_failed, r->fd.problem);
        return -1;
    }
    res->all = summarize(ns, TIMED_CYCLES);
    if (res->n_trans)
        res->trans = summarize(trans_ns, res->n_trans);
    res->rx_mean = (double)rx / TIMED_CYCLES;
    res->tx_mean = (double)tx / TIMED_CYCLES;
    res->faulted_frac = (double)faulted / TIMED_CYCLES;
    res->tracking_frac = (double)tracking / TIMED_CYCLES;
    res->rx_backlog_cycles = r->st.rx_backlog_cycles - backlog0;
    res->tx_dropped = r->st.tx_dropped - dropped0;
    return 0;
}

static void print_row(const char *name, const char *which, size_t n, const stats *s)
{
    printf("%-9s %-11s %7zu %7.2f %7.2f %7.2f %7.2f %7.3f", name, which, n, s->median, s->p99, s->p999, s->max,
           s->mean);
}

int main(void)
{
    char cpu[256];
    cpu_model(cpu, sizeof cpu);
    printf("gustcue gc_canbus_cycle benchmark: RUNNING, tracking six emulated CiA 402 CSP drives\n"
           "(tests/gc_fakedrives.h) on the in-memory fake transport, 2 ms cycles of simulated time\n");
    printf("cpu: %s\n", cpu);
    printf("note: medians and percentiles of single gc_canbus_cycle calls (%u timed after %u warm-up cycles\n"
           "      per scenario, fresh bus each, unpinned, other load not controlled); the fake drives'\n"
           "      reaction is not timed. A report, not a pass/fail test.\n",
           TIMED_CYCLES, WARMUP_CYCLES);
#if defined(__SANITIZE_ADDRESS__)
    printf("note: built with AddressSanitizer: timings are not representative.\n");
#endif

    double *ns = malloc(TIMED_CYCLES * sizeof *ns);
    double *trans_ns = malloc(TIMED_CYCLES * sizeof *trans_ns);
    rig *r = malloc(sizeof *r);
    if (!ns || !trans_ns || !r) {
        fprintf(stderr, "bench_can: out of memory\n");
        return 1;
    }
    memset(ns, 0, TIMED_CYCLES * sizeof *ns); /* touched once: no page fault in a timed loop */
    memset(trans_ns, 0, TIMED_CYCLES * sizeof *trans_ns);

    for (unsigned i = 0; i < CLOCK_PAIRS; i++) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        clock_gettime(CLOCK_MONOTONIC, &b);
        ns[i] = (double)ts_diff_ns(&a, &b);
    }
    const stats clk = summarize(ns, CLOCK_PAIRS);
    printf("clock: back-to-back clock_gettime pair: median %.0f ns, p99 %.0f ns (included in every sample\n"
           "       below, not subtracted)\n\n",
           clk.median, clk.p99);

    const scenario scenarios[] = {
        {"tracking", 0},
        {"hb loss", F_HB},
        {"emcy", F_EMCY},
        {"bus-off", F_BUSOFF},
        {"all", F_HB | F_EMCY | F_BUSOFF},
    };
    printf("%-9s %-11s %7s %7s %7s %7s %7s %7s   %s\n", "scenario", "cycles", "n", "median", "p99", "p99.9", "max",
           "mean", "(us)  rx/cycle mean max  tx/cycle mean max  faulted  tracking");
    int status = 0;
    for (size_t s = 0; s < sizeof scenarios / sizeof scenarios[0]; s++) {
        result res;
        if (run(&scenarios[s], r, ns, trans_ns, &res) != 0) {
            status = 1;
            continue;
        }
        print_row(scenarios[s].name, "all", TIMED_CYCLES, &res.all);
        printf("        %5.2f %3u         %5.2f %3u  %6.2f%%  %6.2f%%\n", res.rx_mean, res.rx_max, res.tx_mean,
               res.tx_max, 100.0 * res.faulted_frac, 100.0 * res.tracking_frac);
        if (res.n_trans) {
            print_row("", "transitions", res.n_trans, &res.trans);
            printf("   (cycles where drive_faults changed)\n");
        }
        if (res.rx_backlog_cycles || res.tx_dropped)
            printf("  %s: %llu cycles left a receive backlog, %llu frames dropped on send\n", scenarios[s].name,
                   (unsigned long long)res.rx_backlog_cycles, (unsigned long long)res.tx_dropped);
    }
    free(r);
    free(trans_ns);
    free(ns);
    return status;
}
