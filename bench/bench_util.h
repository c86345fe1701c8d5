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
 * Heap-call counting (BENCH_UTIL_HEAP): malloc, calloc, realloc, reallocarray, free and the aligned
 * variants are defined in the executable, forwarding to glibc's __libc_* entry points and counting calls
 * while counting is switched on (counting_start / counting_stop, or counting_resume / counting_pause to
 * count only some regions of a run). Code linked into the executable calls them directly; a dlopen()ed
 * plugin reaches them because the executable comes first in the global lookup scope, for the symbols it
 * exports dynamically (without -rdynamic, GNU ld exports a definition when a linked shared library, here
 * libc, references or defines the same name: report_interposition checks that at run time). A back-stop
 * for calls that escape the counter: glibc's in-use heap (heap_in_use, mallinfo2). Under
 * AddressSanitizer the sanitizer owns malloc, so nothing is defined; its allocation hooks count instead
 * (counting_install). Define BENCH_UTIL_HEAP in one translation unit of a program only.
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
#if defined(__SANITIZE_ADDRESS__)
#define BENCH_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define BENCH_ASAN 1
#endif
#endif
#ifndef BENCH_ASAN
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

#ifdef BENCH_UTIL_HEAP
#include <dlfcn.h>
#include <errno.h>
#include <malloc.h>
#include <stdatomic.h>

/* ------------------------------------------------------------------------------------------------- */
/* Heap-call counting (BENCH_UTIL_HEAP)                                                               */

/* The interposed allocator's counters: file-scope state because malloc() and friends are called by
 * libc, libdl and the benchmarked code with no context argument. Atomic (relaxed) so that a thread of
 * the benchmarked code could not tear them. */
static atomic_int g_counting;
static atomic_ulong g_allocs;
static atomic_ulong g_frees;

static inline void count_alloc(void)
{
    if (atomic_load_explicit(&g_counting, memory_order_relaxed))
        atomic_fetch_add_explicit(&g_allocs, 1ul, memory_order_relaxed);
}

static inline void count_free(const volatile void *ptr)
{
    if (ptr && atomic_load_explicit(&g_counting, memory_order_relaxed))
        atomic_fetch_add_explicit(&g_frees, 1ul, memory_order_relaxed);
}

typedef struct heap_calls {
    unsigned long allocs, frees;
} heap_calls;

static inline void counting_start(void)
{
    atomic_store(&g_allocs, 0ul);
    atomic_store(&g_frees, 0ul);
    atomic_store(&g_counting, 1);
}

static inline heap_calls counting_stop(void)
{
    atomic_store(&g_counting, 0);
    heap_calls h = {atomic_load(&g_allocs), atomic_load(&g_frees)};
    return h;
}

/* Counting off and on again without clearing the counts (to leave a region of a run out). */
static inline void counting_pause(void)
{
    atomic_store_explicit(&g_counting, 0, memory_order_relaxed);
}

static inline void counting_resume(void)
{
    atomic_store_explicit(&g_counting, 1, memory_order_relaxed);
}

#if BENCH_ASAN
/* Exported by the ASan runtime (compiler-rt sanitizer/allocator_interface.h, which GCC 12 does not
 * ship). Returns non-zero when the hooks were installed. */
int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void *, size_t),
                                              void (*free_hook)(const volatile void *));

static inline void asan_malloc_hook(const volatile void *ptr, size_t size)
{
    (void)ptr;
    (void)size;
    count_alloc();
}

static inline int counting_install(void)
{
    return __sanitizer_install_malloc_and_free_hooks(asan_malloc_hook, count_free) != 0;
}

static inline size_t heap_in_use(void)
{
    return 0; /* the sanitizer's heap is not glibc's; its hooks see every call anyway */
}
#else
/* glibc's own allocator entry points (exported by libc.so.6 for exactly this purpose). */
extern void *__libc_malloc(size_t size);
extern void *__libc_calloc(size_t nmemb, size_t size);
extern void *__libc_realloc(void *ptr, size_t size);
extern void __libc_free(void *ptr);
extern void *__libc_memalign(size_t alignment, size_t size);
extern void *__libc_valloc(size_t size);
extern void *__libc_pvalloc(size_t size);

/* The Makefile builds with -fvisibility=hidden; these must be visible to be interposed at all. */
#define BENCH_EXPORT __attribute__((visibility("default")))

BENCH_EXPORT void *malloc(size_t size)
{
    count_alloc();
    return __libc_malloc(size);
}

BENCH_EXPORT void *calloc(size_t nmemb, size_t size)
{
    count_alloc();
    return __libc_calloc(nmemb, size);
}

BENCH_EXPORT void *realloc(void *ptr, size_t size)
{
    count_alloc(); /* even a shrink or realloc(p, 0) is a call into the allocator */
    return __libc_realloc(ptr, size);
}

BENCH_EXPORT void *reallocarray(void *ptr, size_t nmemb, size_t size)
{
    count_alloc();
    if (size != 0 && nmemb > SIZE_MAX / size) {
        errno = ENOMEM;
        return NULL;
    }
    return __libc_realloc(ptr, nmemb * size);
}

BENCH_EXPORT void free(void *ptr)
{
    count_free(ptr);
    __libc_free(ptr);
}

static inline int power_of_two(size_t a)
{
    return a != 0 && (a & (a - 1)) == 0;
}

BENCH_EXPORT int posix_memalign(void **memptr, size_t alignment, size_t size)
{
    count_alloc();
    if (!power_of_two(alignment) || alignment % sizeof(void *) != 0)
        return EINVAL;
    void *p = __libc_memalign(alignment, size);
    if (!p)
        return ENOMEM;
    *memptr = p;
    return 0;
}

BENCH_EXPORT void *aligned_alloc(size_t alignment, size_t size)
{
    count_alloc();
    if (!power_of_two(alignment)) {
        errno = EINVAL;
        return NULL;
    }
    return __libc_memalign(alignment, size);
}

BENCH_EXPORT void *memalign(size_t alignment, size_t size)
{
    count_alloc();
    return __libc_memalign(alignment, size);
}

BENCH_EXPORT void *valloc(size_t size)
{
    count_alloc();
    return __libc_valloc(size);
}

BENCH_EXPORT void *pvalloc(size_t size)
{
    count_alloc();
    return __libc_pvalloc(size);
}

static inline int counting_install(void)
{
    return 1;
}

/* Bytes of glibc heap in use (arena chunks plus mmap()ed blocks). */
static inline size_t heap_in_use(void)
{
    struct mallinfo2 mi = mallinfo2();
    return mi.uordblks + mi.hblkhd;
}

/* Reports which allocator symbols the global scope resolves to this executable (that is, which ones a
 * dlopen()ed plugin reaches). Returns 0 unless malloc, calloc, realloc and free all are. */
static inline int report_interposition(void)
{
    static const char *const names[] = {"malloc", "calloc", "realloc", "free", "posix_memalign",
                                        "aligned_alloc", "memalign", "valloc", "pvalloc", "reallocarray"};
    void (*const ours[])(void) = {
        (void (*)(void))malloc,         (void (*)(void))calloc,        (void (*)(void))realloc,
        (void (*)(void))free,           (void (*)(void))posix_memalign, (void (*)(void))aligned_alloc,
        (void (*)(void))memalign,       (void (*)(void))valloc,        (void (*)(void))pvalloc,
        (void (*)(void))reallocarray,
    };
    _Static_assert(sizeof names / sizeof names[0] == sizeof ours / sizeof ours[0], "one per name");
    void *self = dlopen(NULL, RTLD_NOW); /* the main program: dlsym searches the global scope */
    if (!self) {
        printf("interposition: dlopen(NULL) failed: %s\n", dlerror());
        return 0;
    }
    char live[256] = "", dead[256] = "";
    int essential_ok = 1;
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        void *found = dlsym(self, names[i]);
        void *mine;
        memcpy(&mine, &ours[i], sizeof mine);
        const int ok = found == mine;
        char *list = ok ? live : dead;
        size_t len = strlen(list);
        snprintf(list + len, sizeof live - len, "%s%s", len ? " " : "", names[i]);
        if (!ok && i < 4)
            essential_ok = 0;
    }
    dlclose(self);
    printf("interposed in the global scope: %s\n", live[0] ? live : "(none)");
    if (dead[0])
        printf("  NOT interposed (not exported by this executable), not counted if the plugin calls\n"
               "  them: %s (an aligned allocation still shows as heap growth and fails the run)\n",
               dead);
    return essential_ok;
}
#endif
#endif /* BENCH_UTIL_HEAP */

#endif
