/* SPDX-License-Identifier: GPL-2.0-or-later */
/*
 * bench_util.h - what the benchmarks share: sample statistics (median and percentiles), the CPU's name,
 * monotonic timing, and (opt-in) counting of heap calls with an interposed allocator.
 *
 * Header-only, for the programs in bench/: each is one translation unit, so everything here is static
 * inline except the allocator, which exists only when the includer defines BENCH_UTIL_HEAP first:
 *
 *   #define BENCH_UTIL_HEAP
 *   #include "bench_util.h"
 *
 * Heap-call counting (BENCH_UTIL_HEAP): tests/gc_alloc.h, the allocator counter the unit tests use
 * too (counting_install, counting_start / counting_stop, counting_pause / counting_resume,
 * counting_control, heap_in_use, report_interposition; see there). It defines malloc() and friends in
 * the executable, so define BENCH_UTIL_HEAP in one translation unit of a program only.
 */
#ifndef BENCH_UTIL_H
#define BENCH_UTIL_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* BENCH_ASAN: 1 when built with AddressSanitizer (timings are then not representative). */
#ifdef BENCH_UTIL_HEAP
#include "gc_alloc.h" /* tests/gc_alloc.h: the heap-call counter the unit tests use too */
#define BENCH_ASAN GC_ASAN
#elif defined(__SANITIZE_ADDRESS__)
#define BENCH_ASAN 1
#else
#define BENCH_ASAN 0
#endif

/* ------------------------------------------------------------------------------------------------- */
/* Timing, statistics, the CPU                                                                       */

/* CLOCK_MONOTONIC now, ns. */
static inline double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

/* b - a, ns. */
static inline int64_t ts_diff_ns(const struct timespec *a, const struct timespec *b)
{
    return (int64_t)(b->tv_sec - a->tv_sec) * 1000000000 + (int64_t)(b->tv_nsec - a->tv_nsec);
}

static inline int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef struct stats {
    double median, p99, p999, max, mean; /* in the samples' unit */
} stats;

/* Nearest-rank percentile of a sorted array. */
static inline double percentile(const double *sorted, size_t n, double q)
{
    size_t rank = (size_t)ceil(q * (double)n);
    if (rank < 1)
        rank = 1;
    if (rank > n)
        rank = n;
    return sorted[rank - 1];
}

/* Order statistics and mean of v (n > 0); sorts v in place. */
static inline stats summarize(double *v, size_t n)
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

/* The first "model name" of /proc/cpuinfo, or "unknown". */
static inline void cpu_model(char *buf, size_t len)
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

/* n back-to-back clock_gettime(CLOCK_MONOTONIC) pairs into buf (n > 0 doubles), ns: the cost every
 * timed sample includes. Sorts buf. */
static inline stats clock_pair_stats(double *buf, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        clock_gettime(CLOCK_MONOTONIC, &b);
        buf[i] = (double)ts_diff_ns(&a, &b);
    }
    return summarize(buf, n);
}

#endif
