/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_handoff: the latest value, never a torn one, under a producer and a consumer on two threads. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <pthread.h>
#include <stdatomic.h>
#include <string.h>

#include "core/gc_handoff.h"

typedef struct value {
    uint64_t seq;
    uint64_t words[40]; /* every word = seq: a torn read would mix two values */
} value;

static void test_single_thread(void **state)
{
    (void)state;
    gc_handoff h;
    gc_handoff_init(&h, sizeof(value));
    value v, got;
    assert_int_equal(gc_handoff_take(&h, &got), 0);
    for (uint64_t s = 1; s <= 5; s++) {
        v.seq = s;
        gc_handoff_put(&h, &v);
    }
    assert_int_equal(gc_handoff_take(&h, &got), 1);
    assert_int_equal(got.seq, 5); /* the newest, not the oldest */
    assert_int_equal(gc_handoff_take(&h, &got), 0);
    v.seq = 6;
    gc_handoff_put(&h, &v);
    assert_int_equal(gc_handoff_take(&h, &got), 1);
    assert_int_equal(got.seq, 6);
}

typedef struct shared {
    gc_handoff h;
    uint64_t n;
    atomic_int done; /* release/acquire: the last put happens before done is seen */
} shared;

static void *producer(void *arg)
{
    shared *s = arg;
    value v;
    for (uint64_t i = 1; i <= s->n; i++) {
        v.seq = i;
        for (int w = 0; w < 40; w++)
            v.words[w] = i;
        gc_handoff_put(&s->h, &v);
    }
    atomic_store_explicit(&s->done, 1, memory_order_release);
    return NULL;
}

/* 2 million puts against a consumer spinning on takes: every value taken is whole and newer than the
 * one before, and the last one taken is the last one put. */
static void test_two_threads(void **state)
{
    (void)state;
    static shared s; /* large: not on the stack */
    gc_handoff_init(&s.h, sizeof(value));
    s.n = 2000000;
    atomic_init(&s.done, 0);
    pthread_t t;
    assert_int_equal(pthread_create(&t, NULL, producer, &s), 0);
    value got;
    uint64_t last = 0, takes = 0;
    int torn = 0, backwards = 0;
    for (;;) {
        const int was_done = atomic_load_explicit(&s.done, memory_order_acquire);
        if (gc_handoff_take(&s.h, &got)) {
            takes++;
            for (int w = 0; w < 40; w++)
                torn += got.words[w] != got.seq;
            backwards += got.seq <= last;
            last = got.seq;
        } else if (was_done) {
            break;
        }
    }
    pthread_join(t, NULL);
    print_message("%llu values taken of %llu put, last %llu\n", (unsigned long long)takes, (unsigned long long)s.n,
                  (unsigned long long)last);
    assert_int_equal(torn, 0);
    assert_int_equal(backwards, 0);
    assert_int_equal(last, s.n);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_single_thread),
        cmocka_unit_test(test_two_threads),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
