/* SPDX-License-Identifier: GPL-2.0-or-later */
/*
 * gc_alloc.h - the one heap-call counter of the tests and the benchmarks: an interposed allocator that
 * counts malloc, calloc, realloc, reallocarray, free and the aligned variants while counting is on, so
 * that "the real-time path allocates nothing" can be asserted (tests/unit) and reported (bench/).
 *
 * Including this header DEFINES malloc() and friends in the including translation unit: include it
 * in one translation unit of a program only (every test and benchmark here is one). bench/bench_util.h
 * includes it when its includer defines BENCH_UTIL_HEAP.
 *
 *   assert_true(counting_install());
 *   counting_start();                      ... the code under test ...
 *   heap_calls h = counting_stop();        h.allocs, h.frees: the calls made in between
 *   counting_pause() / counting_resume()   leave a region out without clearing the counts
 *   counting_control()                     the positive control (below): a counter that never counts
 *                                          would pass every "allocates nothing" check
 *
 * How: the definitions forward to glibc's __libc_* entry points. Code linked into the executable calls
 * them directly; a shared library (libc's own strdup, FFTW, SUNDIALS) or a dlopen()ed plugin reaches
 * them because the executable comes first in the global lookup scope, for the symbols it exports
 * dynamically: they have default visibility (the Makefile builds with -fvisibility=hidden), and
 * without -rdynamic GNU ld exports a definition when a linked shared library (libc) references or
 * defines the same name (report_interposition checks that at run time). A back-stop for calls that
 * escape the counter: glibc's in-use heap (heap_in_use, mallinfo2). Under AddressSanitizer the
 * sanitizer owns malloc, so nothing is defined; its allocation hooks count instead (counting_install).
 */
#ifndef GC_ALLOC_H
#define GC_ALLOC_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* GC_ASAN: 1 when built with AddressSanitizer. */
#if defined(__SANITIZE_ADDRESS__)
#define GC_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define GC_ASAN 1
#endif
#endif
#ifndef GC_ASAN
#define GC_ASAN 0
#endif

#include <dlfcn.h>
#include <errno.h>
#include <malloc.h>
#include <stdatomic.h>

/* ------------------------------------------------------------------------------------------------- */
/* The counters                                                                                      */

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

#if GC_ASAN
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

/* Installs the hooks once (every call would add one more, counting each allocation again). */
static inline int counting_install(void)
{
    static atomic_int installed; /* 1 once the hooks are in */
    if (atomic_load(&installed))
        return 1;
    const int ok = __sanitizer_install_malloc_and_free_hooks(asan_malloc_hook, count_free) != 0;
    atomic_store(&installed, ok);
    return ok;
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
#define GC_ALLOC_EXPORT __attribute__((visibility("default")))

GC_ALLOC_EXPORT void *malloc(size_t size)
{
    count_alloc();
    return __libc_malloc(size);
}

GC_ALLOC_EXPORT void *calloc(size_t nmemb, size_t size)
{
    count_alloc();
    return __libc_calloc(nmemb, size);
}

GC_ALLOC_EXPORT void *realloc(void *ptr, size_t size)
{
    count_alloc(); /* even a shrink or realloc(p, 0) is a call into the allocator */
    return __libc_realloc(ptr, size);
}

GC_ALLOC_EXPORT void *reallocarray(void *ptr, size_t nmemb, size_t size)
{
    count_alloc();
    if (size != 0 && nmemb > SIZE_MAX / size) {
        errno = ENOMEM;
        return NULL;
    }
    return __libc_realloc(ptr, nmemb * size);
}

GC_ALLOC_EXPORT void free(void *ptr)
{
    count_free(ptr);
    __libc_free(ptr);
}

static inline int power_of_two(size_t a)
{
    return a != 0 && (a & (a - 1)) == 0;
}

GC_ALLOC_EXPORT int posix_memalign(void **memptr, size_t alignment, size_t size)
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

GC_ALLOC_EXPORT void *aligned_alloc(size_t alignment, size_t size)
{
    count_alloc();
    if (!power_of_two(alignment)) {
        errno = EINVAL;
        return NULL;
    }
    return __libc_memalign(alignment, size);
}

GC_ALLOC_EXPORT void *memalign(size_t alignment, size_t size)
{
    count_alloc();
    return __libc_memalign(alignment, size);
}

GC_ALLOC_EXPORT void *valloc(size_t size)
{
    count_alloc();
    return __libc_valloc(size);
}

GC_ALLOC_EXPORT void *pvalloc(size_t size)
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
    static const char *const names[] = {"malloc",        "calloc",   "realloc", "free",    "posix_memalign",
                                        "aligned_alloc", "memalign", "valloc",  "pvalloc", "reallocarray"};
    void (*const ours[])(void) = {
        (void (*)(void))malloc,         (void (*)(void))calloc,        (void (*)(void))realloc,  (void (*)(void))free,
        (void (*)(void))posix_memalign, (void (*)(void))aligned_alloc, (void (*)(void))memalign, (void (*)(void))valloc,
        (void (*)(void))pvalloc,        (void (*)(void))reallocarray,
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

/* ------------------------------------------------------------------------------------------------- */
/* The positive control                                                                              */

/* What counting_control() must count: malloc, calloc, realloc and libc's strdup (an allocation made
 * inside a shared library) are 4 allocations; 3 frees, and one more under ASan, whose realloc always
 * moves the block and so frees the old one. */
#define COUNTING_CONTROL_ALLOCS 4ul
#define COUNTING_CONTROL_FREES  (GC_ASAN ? 4ul : 3ul)

/* Makes a known set of heap calls with counting on, and one malloc/free pair with counting off (which
 * must not count), and returns what the counter saw: {COUNTING_CONTROL_ALLOCS, COUNTING_CONTROL_FREES}
 * when it works. Clears the counts and leaves counting off. The calls go through volatile pointers so
 * that the compiler cannot pair up and remove a malloc and its free. */
static inline heap_calls counting_control(void)
{
    void *(*volatile do_malloc)(size_t) = malloc;
    void *(*volatile do_calloc)(size_t, size_t) = calloc;
    void *(*volatile do_realloc)(void *, size_t) = realloc;
    char *(*volatile do_strdup)(const char *) = strdup;
    void (*volatile do_free)(void *) = free;
    counting_install();
    counting_start();
    void *a = do_malloc(24);
    void *b = do_calloc(3, 8);
    a = do_realloc(a, 4096); /* a new size class: the block may move */
    char *c = do_strdup("counted");
    do_free(a);
    do_free(b);
    do_free(c);
    do_free(NULL); /* not a heap call worth counting */
    const heap_calls h = counting_stop();
    void *d = do_malloc(16); /* counting off: not counted */
    do_free(d);
    const heap_calls after = {atomic_load(&g_allocs), atomic_load(&g_frees)};
    if (after.allocs != h.allocs || after.frees != h.frees) /* counted while off: report it as broken */
        return (heap_calls){0ul, 0ul};
    return h;
}

#endif
