/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_rtloop: the fixed-rate motion thread, absolute deadlines on CLOCK_MONOTONIC, SCHED_FIFO when allowed. */
#include "core/gc_rtloop.h"

#include <errno.h>
#include <sched.h>
#include <string.h>
#include <time.h>

#include "util/gc_err.h"

#define NS_PER_S 1000000000L

static void add_ns(struct timespec *t, long ns)
{
    t->tv_nsec += ns;
    while (t->tv_nsec >= NS_PER_S) {
        t->tv_nsec -= NS_PER_S;
        t->tv_sec++;
    }
}

static long diff_ns(const struct timespec *a, const struct timespec *b)
{
    return (long)(a->tv_sec - b->tv_sec) * NS_PER_S + (a->tv_nsec - b->tv_nsec);
}

static void *loop(void *arg)
{
    gc_rtloop *l = arg;
    struct timespec start, next, now;
    clock_gettime(CLOCK_MONOTONIC, &start);
    next = start;
    while (!atomic_load_explicit(&l->stop, memory_order_acquire)) {
        add_ns(&next, l->period_ns);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR)
            ;
        clock_gettime(CLOCK_MONOTONIC, &now);
        const long late_ns = diff_ns(&now, &next);
        if (late_ns > l->period_ns / 2) {
            atomic_fetch_add(&l->late_cycles, 1);
            if (late_ns > l->period_ns) /* more than a cycle behind: move the deadlines on */
                next = now;
        }
        if (late_ns > atomic_load(&l->max_late_ns))
            atomic_store(&l->max_late_ns, late_ns);
        l->fn(l->user, 1e-9 * (double)diff_ns(&next, &start));
        atomic_fetch_add(&l->cycles, 1);
    }
    return NULL;
}

int gc_rtloop_start(gc_rtloop *l, double rate_hz, int fifo_priority, gc_rtloop_fn fn, void *user, char *err,
                    size_t err_len)
{
    memset(l, 0, sizeof *l);
    if (!(rate_hz >= 1.0 && rate_hz <= 20000.0))
        return gc_errf(err, err_len, "motion thread rate %g Hz must be in [1, 20000]", rate_hz);
    l->fn = fn;
    l->user = user;
    l->period_ns = (long)((double)NS_PER_S / rate_hz + 0.5);
    l->priority = fifo_priority;
    atomic_init(&l->stop, 0);
    atomic_init(&l->cycles, 0);
    atomic_init(&l->late_cycles, 0);
    atomic_init(&l->max_late_ns, 0);
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    int rc = -1;
    if (fifo_priority > 0) { /* ask for SCHED_FIFO; without the privilege, fall back to the default */
        struct sched_param sp = {.sched_priority = fifo_priority};
        pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
        pthread_attr_setschedpolicy(&attr, SCHED_FIFO);
        pthread_attr_setschedparam(&attr, &sp);
        rc = pthread_create(&l->thread, &attr, loop, l);
        l->realtime = rc == 0;
    }
    pthread_attr_destroy(&attr);
    if (rc != 0 && (rc = pthread_create(&l->thread, NULL, loop, l)) != 0)
        return gc_errf(err, err_len, "motion thread: pthread_create: %s", strerror(rc));
    l->started = 1;
    return 0;
}

void gc_rtloop_stop(gc_rtloop *l)
{
    if (!l->started)
        return;
    atomic_store_explicit(&l->stop, 1, memory_order_release);
    pthread_join(l->thread, NULL);
    l->started = 0;
}
