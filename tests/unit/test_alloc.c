/* SPDX-License-Identifier: GPL-2.0-or-later */
/* tests/gc_alloc.h, the heap-call counter behind every "allocates nothing" test and the benchmarks'
 * frame checks: the positive control. A counter that never counts would pass all of those, so each
 * kind of heap call made between counting_start and counting_stop must be counted, exactly, calls from
 * a shared library too (libc's strdup, FFTW's fftwf_malloc), and nothing while counting is off. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <fftw3.h>
#include <stdlib.h>
#include <string.h>

#include "gc_alloc.h"

/* Called through volatile pointers, so that the compiler cannot pair up and remove a malloc and its
 * free (it knows what malloc and free do). */
static void *(*volatile do_malloc)(size_t) = malloc;
static void *(*volatile do_calloc)(size_t, size_t) = calloc;
static void *(*volatile do_realloc)(void *, size_t) = realloc;
static void *(*volatile do_reallocarray)(void *, size_t, size_t) = reallocarray;
static int (*volatile do_posix_memalign)(void **, size_t, size_t) = posix_memalign;
static void *(*volatile do_aligned_alloc)(size_t, size_t) = aligned_alloc;
static char *(*volatile do_strdup)(const char *) = strdup;
static void (*volatile do_free)(void *) = free;

static int setup(void **state)
{
    (void)state;
    return counting_install() ? 0 : -1;
}

/* The control the other tests run before they trust a zero. */
static void test_control_counts_exactly(void **state)
{
    (void)state;
    const heap_calls h = counting_control();
    assert_int_equal(h.allocs, COUNTING_CONTROL_ALLOCS);
    assert_int_equal(h.frees, COUNTING_CONTROL_FREES);
}

/* One call of each kind, each counted once. */
static void test_each_call_counts_once(void **state)
{
    (void)state;
    counting_start();
    void *p = do_malloc(40);
    heap_calls h = counting_stop();
    assert_non_null(p);
    assert_int_equal(h.allocs, 1);
    assert_int_equal(h.frees, 0);

    counting_start();
    void *q = do_calloc(5, 8);
    h = counting_stop();
    assert_non_null(q);
    assert_int_equal(h.allocs, 1);

    counting_start();
    p = do_realloc(p, 48); /* may stay in place: still a call into the allocator */
    h = counting_stop();
    assert_non_null(p);
    assert_int_equal(h.allocs, 1);

    counting_start();
    q = do_reallocarray(q, 10, 8);
    h = counting_stop();
    assert_non_null(q);
    assert_int_equal(h.allocs, 1);

    void *r = NULL;
    counting_start();
    const int rc = do_posix_memalign(&r, 64, 256);
    void *s = do_aligned_alloc(64, 256);
    h = counting_stop();
    assert_int_equal(rc, 0);
    assert_non_null(r);
    assert_non_null(s);
    assert_int_equal(h.allocs, 2);

    counting_start();
    do_free(p);
    do_free(q);
    do_free(r);
    do_free(s);
    do_free(NULL); /* no block: not counted */
    h = counting_stop();
    assert_int_equal(h.allocs, 0);
    assert_int_equal(h.frees, 4);
}

/* Allocations made inside shared libraries reach the counter: libc's strdup and FFTW's aligned
 * allocator (the kind of call a real-time path could hide in a library). */
static void test_shared_library_calls_count(void **state)
{
    (void)state;
    counting_start();
    char *c = do_strdup("gustcue");
    float *f = fftwf_malloc(1024 * sizeof *f);
    heap_calls h = counting_stop();
    assert_non_null(c);
    assert_non_null(f);
    assert_int_equal(h.allocs, 2);
    counting_start();
    fftwf_free(f);
    do_free(c);
    h = counting_stop();
    assert_int_equal(h.frees, 2);
}

/* Nothing counts while counting is off or paused; resume keeps the counts, start clears them. */
static void test_off_and_paused_do_not_count(void **state)
{
    (void)state;
    counting_start();
    (void)counting_stop();
    do_free(do_malloc(16)); /* off */
    counting_start();
    do_free(do_malloc(16));
    counting_pause();
    do_free(do_malloc(16)); /* paused */
    counting_resume();
    do_free(do_calloc(1, 16));
    heap_calls h = counting_stop();
    assert_int_equal(h.allocs, 2);
    assert_int_equal(h.frees, 2);
    do_free(do_malloc(16)); /* off again */
    counting_start();
    h = counting_stop();
    assert_int_equal(h.allocs, 0);
    assert_int_equal(h.frees, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_control_counts_exactly),
        cmocka_unit_test(test_each_call_counts_once),
        cmocka_unit_test(test_shared_library_calls_count),
        cmocka_unit_test(test_off_and_paused_do_not_count),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
