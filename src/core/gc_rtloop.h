/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_rtloop: a fixed-rate thread for the motion loop: clock_nanosleep on CLOCK_MONOTONIC absolute
 * deadlines (no drift), SCHED_FIFO when permitted (otherwise the default policy, reported: the
 * library prints nothing), a late cycle is run at once and counted (no catch-up burst: the deadlines
 * move on), and a stop flag polled each cycle. The step function runs on the thread; it must be
 * real-time safe (no allocation, lock or blocking call). */
#ifndef GC_RTLOOP_H
#define GC_RTLOOP_H

#include <pthread.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

typedef void (*gc_rtloop_fn)(void *user, double t_s);

typedef struct gc_rtloop {
    pthread_t thread;
    gc_rtloop_fn fn;
    void *user;
    long period_ns;
    int priority; /* SCHED_FIFO priority asked for (0: do not ask) */
    atomic_int stop;
    atomic_long cycles, late_cycles, max_late_ns;
    int realtime; /* 1 when SCHED_FIFO was granted */
    int started;
} gc_rtloop;

/* Starts fn at rate_hz (t_s: seconds since start at each deadline). Returns 0, or -1 with a message
 * when no thread could be started. realtime tells whether SCHED_FIFO was granted. */
int gc_rtloop_start(gc_rtloop *l, double rate_hz, int fifo_priority, gc_rtloop_fn fn, void *user, char *err,
                    size_t err_len);

/* Stops and joins the thread (at most one period plus the step's own time). Idempotent. */
void gc_rtloop_stop(gc_rtloop *l);

#endif
