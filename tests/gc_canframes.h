/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_canframes: building a CAN frame and asserting its exact bytes, for the CANopen unit tests (after cmocka.h). */
#ifndef GC_CANFRAMES_H
#define GC_CANFRAMES_H

#include <stdint.h>
#include <string.h>

#include "drives/gc_can.h"

static inline void assert_bytes(const gc_can_frame *f, uint16_t id, uint8_t dlc, const uint8_t *want)
{
    assert_int_equal(f->id, id);
    assert_int_equal(f->dlc, dlc);
    assert_int_equal(f->flags, 0);
    for (int i = 0; i < dlc; i++) {
        if (f->data[i] != want[i])
            fail_msg("frame 0x%03X byte %d: 0x%02X, want 0x%02X", f->id, i, f->data[i], want[i]);
    }
    for (int i = dlc; i < 8; i++)
        assert_int_equal(f->data[i], 0);
}

static inline gc_can_frame mk(uint16_t id, uint8_t dlc, const uint8_t *data)
{
    gc_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.dlc = dlc;
    if (dlc)
        memcpy(f.data, data, dlc);
    return f;
}

#endif
