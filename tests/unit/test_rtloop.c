/* gc_rtloop: the thread runs at its rate on absolute deadlines and stops promptly. Timing on a shared
 * 2-core VM is noisy, so the assertions are on counts with a wide margin, and the jitter is reported
 * (the timing figures that matter come from a native run, not a test). */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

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
    gc_rtloop_stop(&l);                          /* idempotent */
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
        cmocka_unit_test(test_bad_rate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
