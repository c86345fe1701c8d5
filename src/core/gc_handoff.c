/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_handoff: the triple-buffer hand-off between the host frame and the motion thread (C11 atomics). */
#include "core/gc_handoff.h"

#include <string.h>

#define GC_HANDOFF_FRESH 4u

void gc_handoff_init(gc_handoff *h, size_t size)
{
    memset(h->slot, 0, sizeof h->slot);
    h->size = size <= GC_HANDOFF_MAX_BYTES ? size : GC_HANDOFF_MAX_BYTES;
    h->back = 0;
    h->front = 1;
    atomic_init(&h->middle, 2u);
}

void gc_handoff_put(gc_handoff *h, const void *value)
{
    memcpy(h->slot[h->back], value, h->size);
    /* release: the copy above is visible to whoever takes this slot */
    const unsigned old =
        atomic_exchange_explicit(&h->middle, (unsigned)h->back | GC_HANDOFF_FRESH, memory_order_acq_rel);
    h->back = (int)(old & 3u);
}

int gc_handoff_take(gc_handoff *h, void *value)
{
    if (!(atomic_load_explicit(&h->middle, memory_order_acquire) & GC_HANDOFF_FRESH))
        return 0;
    const unsigned old = atomic_exchange_explicit(&h->middle, (unsigned)h->front, memory_order_acq_rel);
    h->front = (int)(old & 3u);
    memcpy(value, h->slot[h->front], h->size);
    return 1;
}
