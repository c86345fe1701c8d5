/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_handoff: a lock-free single-producer / single-consumer "latest value" hand-off (a triple
 * buffer) between the host frame and the motion thread. The producer never waits and never
 * overwrites the slot the consumer reads; the consumer always gets the newest complete value. Three
 * slots of a fixed size, allocated by the owner; no lock, no allocation, no system call. */
#ifndef GC_HANDOFF_H
#define GC_HANDOFF_H

#include <stdatomic.h>
#include <stddef.h>

#define GC_HANDOFF_MAX_BYTES 512

typedef struct gc_handoff {
    unsigned char slot[3][GC_HANDOFF_MAX_BYTES];
    size_t size;
    int back, front;    /* producer's and consumer's own slots */
    atomic_uint middle; /* slot index | GC_HANDOFF_FRESH when it holds a value not yet taken */
} gc_handoff;

/* size <= GC_HANDOFF_MAX_BYTES. */
void gc_handoff_init(gc_handoff *h, size_t size);

/* Producer: publishes a copy of value. */
void gc_handoff_put(gc_handoff *h, const void *value);

/* Consumer: copies the newest value into value and returns 1, or returns 0 when nothing new was
 * published since the last take (value untouched). */
int gc_handoff_take(gc_handoff *h, void *value);

#endif
