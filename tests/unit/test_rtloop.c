/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_rtloop: the thread runs at its rate on absolute deadlines and stops promptly. Timing on a shared
 * 2-core VM is noisy, so the assertions are on counts with a wide margin, and the jitter is reported
 * (the timing figures that matter come from a native run, not a test). */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>
#include <time.h>

#include "core/gc_rtloop.h"

typedef struct counter {
    atomic_long n;
    double last_t_s;
} counter;

static void tick(void *user, double t_s)
{
    counter *c = user;
    atomic_fetch_add(&c->n, 1);
    c->last_t_s = t_s;
}

static void test_rate_and_stop(void **state)
{
    (void)state;
    static counter c;
    atomic_init(&c.n, 0);
    gc_rtloop l;
    char err[128];
    assert_int_equal(gc_rtloop_start(&l, 500.0, 50, tick, &c, err, sizeof err), 0);
    const struct timespec half = {0, 500000000};
    nanosleep(&half, NULL);
    gc_rtloop_stop(&l);
    const long n = atomic_load(&c.n);
    print_message("0.5 s at 500 Hz: %ld cycles (250 expected), %ld late, max lateness %.1f us, SCHED_FIFO %s\n", n,
                  atomic_load(&l.late_cycles), 1e-3 * (double)atomic_load(&l.max_late_ns), l.realtime ? "yes" : "no");
    assert_true(n >= 200 && n <= 260); /* the deadlines are absolute: never more than the period allows */
    assert_true(c.last_t_s > 0.39 && c.last_t_s < 0.53);
    const long after = atomic_load(&c.n);
    nanosleep(&half, NULL);
    assert_int_equal(atomic_load(&c.n), after); /* stopped */
    gc_rtloop_stop(&l);                         /* idempotent */
}

/* A cycle whose work takes 1 ms of the 2 ms period: on absolute deadlines the thread still runs 500
 * times a second and every cycle's time stamp (its deadline) is exactly one period after the last; a
 * loop that sleeps a period after its work (a relative deadline) runs every 3 ms or more, 167 times a
 * second, and no stamp steps by the period (a stamp is then its wake-up time plus a period: equal to
 * the last plus a period to the ns by chance only). Only a cycle more than a period late moves the
 * deadlines on, so on a loaded machine some steps are longer (a loaded run here: 218 cycles, 199
 * exact): at least a quarter must be exact, of at least 100 cycles. */
typedef struct worker {
    long n, exact;
    double prev_t_s;
} worker;

static void busy_ms(double ms)
{
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    do
        clock_gettime(CLOCK_MONOTONIC, &b);
    while ((double)(b.tv_sec - a.tv_sec) * 1e3 + (double)(b.tv_nsec - a.tv_nsec) * 1e-6 < ms);
}

static void work(void *user, double t_s)
{
    worker *w = user;
    if (w->n > 0 && fabs(t_s - w->prev_t_s - 0.002) < 1e-9) /* the stamps are whole ns: exact to 1 ns */
        w->exact++;
    w->prev_t_s = t_s;
    w->n++;
    busy_ms(1.0);
}

static void test_absolute_deadlines(void **state)
{
    (void)state;
    static worker w; /* written by the loop's thread only; read after the join */
    memset(&w, 0, sizeof w);
    gc_rtloop l;
    char err[128];
    assert_int_equal(gc_rtloop_start(&l, 500.0, 0, work, &w, err, sizeof err), 0);
    const struct timespec half = {0, 500000000};
    nanosleep(&half, NULL);
    gc_rtloop_stop(&l);
    print_message("0.5 s at 500 Hz with 1 ms of work a cycle: %ld cycles (250 expected), %ld stamps one period "
                  "after the last\n",
                  w.n, w.exact);
    assert_true(w.n >= 100 && w.n <= 260); /* never more than the period allows */
    assert_true(w.exact >= w.n / 4);
}

static void test_bad_rate(void **state)
{
    (void)state;
    gc_rtloop l;
    char err[128];
    assert_int_equal(gc_rtloop_start(&l, 0.0, 0, tick, NULL, err, sizeof err), -1);
    gc_rtloop_stop(&l);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rate_and_stop),
        cmocka_unit_test(test_absolute_deadlines),
        cmocka_unit_test(test_bad_rate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
