/* gc_canbus: the per-cycle driver of six CSP drives against six emulated CiA 402 drives on the fake
 * transport (NMT, expedited SDO with the start-up objects, boot-up and heartbeats, RPDO applied at SYNC,
 * TPDO1 on SYNC, the CiA 402 state machine): start-up to Operation enabled, exact cyclic frames and
 * targets, no jump before enable, SDO abort, heartbeat loss, EMCY, statusword fault, following error,
 * bus-off, stepping down on disable, no allocation, bounded frames per cycle. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "gc_can.h"
#include "gc_canbus.h"
#include "gc_canopen.h"
#include "gc_cia402.h"

/* ---- allocation counting (as tests/test_flight.c) ---- */
static atomic_long g_allocs;
#if defined(__SANITIZE_ADDRESS__)
int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void *, size_t),
                                              void (*free_hook)(const volatile void *));
static void on_malloc(const volatile void *p, size_t n)
{
    (void)p;
    (void)n;
    atomic_fetch_add_explicit(&g_allocs, 1, memory_order_relaxed);
}
static void on_free(const volatile void *p) { (void)p; }
static void alloc_counting_on(void) { __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free); }
#else
void *__libc_malloc(size_t n);
void *__libc_calloc(size_t count, size_t n);
void *__libc_realloc(void *p, size_t n);
void __libc_free(void *p);
void *malloc(size_t n)
{
    atomic_fetch_add_explicit(&g_allocs, 1, memory_order_relaxed);
    return __libc_malloc(n);
}
void *calloc(size_t count, size_t n)
{
    atomic_fetch_add_explicit(&g_allocs, 1, memory_order_relaxed);
    return __libc_calloc(count, n);
}
void *realloc(void *p, size_t n)
{
    atomic_fetch_add_explicit(&g_allocs, 1, memory_order_relaxed);
    return __libc_realloc(p, n);
}
void free(void *p) { __libc_free(p); }
static void alloc_counting_on(void) {}
#endif

#define PERIOD_US 2000u
#define CPM 100000.0   /* counts per metre */
#define OFFSET_M 0.5   /* leg at 0 counts */
#define FOLLOW_M 0.005 /* following error limit */
#define HB_PROD_MS 100u
#define HB_TMO_MS 250u

static const uint8_t IDS[6] = {3, 4, 5, 6, 7, 9}; /* not 1..6: catches index / id mix-ups */

/* ---- emulated drive ---- */

typedef struct od_entry {
    uint16_t index;
    uint8_t sub, size;
    uint32_t value;
} od_entry;

typedef struct drive {
    uint8_t id;
    od_entry od[24];
    int n;
    uint8_t nmt;             /* heartbeat state */
    uint16_t abort_index;    /* non-zero: SDO access to it aborts */
    uint8_t abort_sub;
    int hb_silent;           /* stops sending heartbeats */
    uint64_t last_hb_us;
    gc_cia402_state s;       /* CiA 402 state */
    int fault;               /* forces FAULT */
    int stuck;               /* does not follow the target */
    int follow_bit13;        /* reports a following error in bit 13 */
    uint16_t cw, prev_cw;    /* last RPDO received (pending until SYNC) */
    int32_t tgt;
    int have_rpdo;
    int32_t pos;
} drive;

static void od_add(drive *d, uint16_t index, uint8_t sub, uint8_t size, uint32_t v)
{
    d->od[d->n++] = (od_entry){index, sub, size, v};
}

static od_entry *od_find(drive *d, uint16_t index, uint8_t sub)
{
    for (int i = 0; i < d->n; i++)
        if (d->od[i].index == index && d->od[i].sub == sub)
            return &d->od[i];
    return NULL;
}

static uint32_t od_get(drive *d, uint16_t index, uint8_t sub)
{
    od_entry *e = od_find(d, index, sub);
    assert_non_null(e);
    return e->value;
}

static void drive_init(drive *d, uint8_t id, int32_t pos)
{
    memset(d, 0, sizeof *d);
    d->id = id;
    od_add(d, 0x6060, 0, 1, 0);
    od_add(d, 0x60C2, 1, 1, 1);
    od_add(d, 0x60C2, 2, 1, 0xFD);
    od_add(d, 0x1006, 0, 4, 0);
    od_add(d, 0x1017, 0, 2, 0);
    od_add(d, 0x1600, 0, 1, 2);
    od_add(d, 0x1600, 1, 4, 0x60400010u);
    od_add(d, 0x1600, 2, 4, 0x607A0020u);
    od_add(d, 0x1400, 1, 4, 0x200u + id);
    od_add(d, 0x1400, 2, 1, 1);
    od_add(d, 0x1A00, 0, 1, 2);
    od_add(d, 0x1A00, 1, 4, 0x60410010u);
    od_add(d, 0x1A00, 2, 4, 0x60640020u);
    od_add(d, 0x1800, 1, 4, 0x40000180u + id);
    od_add(d, 0x1800, 2, 1, 1);
    d->nmt = GC_CO_HB_PREOP;
    d->s = GC_402_SWITCH_ON_DISABLED;
    d->pos = pos;
    d->tgt = pos;
}

static uint16_t drive_sw(const drive *d)
{
    if (d->fault)
        return 0x0208;
    uint16_t sw = 0x0200;
    switch (d->s) {
    case GC_402_SWITCH_ON_DISABLED: sw |= 0x40; break;
    case GC_402_READY_TO_SWITCH_ON: sw |= 0x21; break;
    case GC_402_SWITCHED_ON: sw |= 0x23 | 0x10; break;
    case GC_402_OPERATION_ENABLED: sw |= 0x27 | 0x10 | 0x1000; break;
    case GC_402_FAULT: sw |= 0x08; break;
    default: break;
    }
    if (d->follow_bit13 && d->s == GC_402_OPERATION_ENABLED)
        sw |= 0x2000;
    return sw;
}

/* The CiA 402 device state machine on one controlword. */
static void drive_apply_cw(drive *d, uint16_t cw)
{
    const int rising_reset = (cw & 0x80) && !(d->prev_cw & 0x80);
    d->prev_cw = cw;
    if (d->fault) {
        d->s = GC_402_FAULT;
        return;
    }
    if (d->s == GC_402_FAULT) {
        if (rising_reset)
            d->s = GC_402_SWITCH_ON_DISABLED;
        return;
    }
    if (!(cw & 0x02)) { /* disable voltage */
        d->s = GC_402_SWITCH_ON_DISABLED;
        return;
    }
    const uint16_t c = cw & 0x0F;
    switch (d->s) {
    case GC_402_SWITCH_ON_DISABLED:
        if ((cw & 0x87) == 0x06)
            d->s = GC_402_READY_TO_SWITCH_ON;
        break;
    case GC_402_READY_TO_SWITCH_ON:
        if (c == 0x07)
            d->s = GC_402_SWITCHED_ON;
        break;
    case GC_402_SWITCHED_ON:
        if (c == 0x0F)
            d->s = GC_402_OPERATION_ENABLED;
        else if (c == 0x06)
            d->s = GC_402_READY_TO_SWITCH_ON;
        break;
    case GC_402_OPERATION_ENABLED:
        if (c == 0x07)
            d->s = GC_402_SWITCHED_ON;
        else if (c == 0x06)
            d->s = GC_402_READY_TO_SWITCH_ON;
        break;
    default: break;
    }
}

static gc_can_frame mk(uint16_t id, uint8_t dlc, const uint8_t *data)
{
    gc_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.dlc = dlc;
    if (dlc)
        memcpy(f.data, data, dlc);
    return f;
}

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* ---- the bench: bus + six drives + a log of what the master sent ---- */

typedef struct bench {
    gc_can_fake fk;
    gc_canbus bus;
    gc_canbus_params p;
    drive d[6];
    uint64_t now;
    int enable;
    double legs[6];
    gc_canbus_status st;
    gc_can_frame sent[64]; /* this cycle's frames from the master */
    int n_sent;
    int nmt_start_seen, sdo_sent, max_tx;
} bench;

static void inject(bench *b, const gc_can_frame *f) { assert_int_equal(gc_can_fake_inject(&b->fk, f), 0); }

static void send_hb(bench *b, drive *d, uint8_t state)
{
    const gc_can_frame f = mk((uint16_t)(0x700 + d->id), 1, &state);
    inject(b, &f);
    d->last_hb_us = b->now;
}

static drive *find_drive(bench *b, uint8_t id)
{
    for (int i = 0; i < 6; i++)
        if (b->d[i].id == id)
            return &b->d[i];
    return NULL;
}

static void drive_sdo(bench *b, drive *d, const gc_can_frame *req)
{
    const uint8_t cmd = req->data[0];
    const uint16_t index = (uint16_t)(req->data[1] | (req->data[2] << 8));
    const uint8_t sub = req->data[3];
    const uint32_t data = le32(req->data + 4);
    uint8_t r[8] = {0, req->data[1], req->data[2], sub, 0, 0, 0, 0};
    if (cmd == 0x80)
        return;
    od_entry *e = od_find(d, index, sub);
    uint32_t abort_code = 0;
    if (d->abort_index && index == d->abort_index && sub == d->abort_sub)
        abort_code = 0x06090030u; /* value range exceeded */
    else if (!e)
        abort_code = 0x06020000u;
    if (abort_code) {
        r[0] = 0x80;
        r[4] = (uint8_t)abort_code;
        r[5] = (uint8_t)(abort_code >> 8);
        r[6] = (uint8_t)(abort_code >> 16);
        r[7] = (uint8_t)(abort_code >> 24);
    } else if (cmd == 0x40) {
        r[0] = (uint8_t)(0x43 | ((4 - e->size) << 2));
        for (int i = 0; i < 4; i++)
            r[4 + i] = (uint8_t)(e->value >> (8 * i));
    } else {
        const int size = cmd == 0x2F ? 1 : cmd == 0x2B ? 2 : cmd == 0x23 ? 4 : 0;
        assert_int_equal(size, e->size);
        e->value = size == 4 ? data : data & ((1u << (8 * size)) - 1u);
        r[0] = 0x60;
    }
    const gc_can_frame f = mk((uint16_t)(0x580 + d->id), 8, r);
    inject(b, &f);
}

/* Drives react to what the master sent this cycle; heartbeats are produced by time. */
static void drives_react(bench *b)
{
    for (int k = 0; k < b->n_sent; k++) {
        const gc_can_frame *f = &b->sent[k];
        uint8_t node;
        const gc_co_kind kind = gc_co_classify(f, &node);
        if (kind == GC_CO_NMT) {
            for (int i = 0; i < 6; i++) {
                drive *d = &b->d[i];
                if (f->data[1] != 0 && f->data[1] != d->id)
                    continue;
                if (f->data[0] == GC_CO_NMT_RESET_COMM) {
                    od_find(d, 0x1017, 0)->value = 0; /* communication parameters to defaults */
                    d->nmt = GC_CO_HB_PREOP;
                    send_hb(b, d, GC_CO_HB_BOOTUP);
                } else if (f->data[0] == GC_CO_NMT_START) {
                    d->nmt = GC_CO_HB_OPERATIONAL;
                } else if (f->data[0] == GC_CO_NMT_PREOP) {
                    d->nmt = GC_CO_HB_PREOP;
                }
            }
        } else if (kind == GC_CO_SYNC) {
            for (int i = 0; i < 6; i++) {
                drive *d = &b->d[i];
                if (d->nmt != GC_CO_HB_OPERATIONAL)
                    continue;
                if (d->have_rpdo) {
                    drive_apply_cw(d, d->cw);
                    if (d->s == GC_402_OPERATION_ENABLED && !d->stuck)
                        d->pos = d->tgt;
                    d->have_rpdo = 0;
                }
                const uint16_t sw = drive_sw(d);
                const uint8_t t[6] = {(uint8_t)sw,           (uint8_t)(sw >> 8),          (uint8_t)d->pos,
                                      (uint8_t)(d->pos >> 8), (uint8_t)(d->pos >> 16), (uint8_t)((uint32_t)d->pos >> 24)};
                const gc_can_frame tp = mk((uint16_t)(0x180 + d->id), 6, t);
                inject(b, &tp);
            }
        } else if (kind == GC_CO_RPDO1) {
            drive *d = find_drive(b, node);
            assert_non_null(d);
            assert_int_equal(f->dlc, 6);
            if (d->nmt == GC_CO_HB_OPERATIONAL) {
                d->cw = (uint16_t)(f->data[0] | (f->data[1] << 8));
                d->tgt = (int32_t)le32(f->data + 2);
                d->have_rpdo = 1;
            }
        } else if (kind == GC_CO_SDO_REQUEST) {
            drive *d = find_drive(b, node);
            assert_non_null(d);
            b->sdo_sent++;
            drive_sdo(b, d, f);
        }
    }
    for (int i = 0; i < 6; i++) {
        drive *d = &b->d[i];
        const uint32_t prod = od_get(d, 0x1017, 0);
        if (prod && !d->hb_silent && b->now - d->last_hb_us >= (uint64_t)prod * 1000u)
            send_hb(b, d, d->nmt);
    }
}

static void bench_init(bench *b, unsigned retries)
{
    memset(b, 0, sizeof *b);
    char err[256];
    assert_int_equal(gc_can_fake_init(&b->fk, 64, 256, err, sizeof err), 0);
    for (int i = 0; i < 6; i++) {
        drive_init(&b->d[i], IDS[i], 1000 * (i + 1) - 7 * i); /* distinct park positions */
        b->p.node_ids[i] = IDS[i];
    }
    b->p.sync_period_us = PERIOD_US;
    b->p.heartbeat_timeout_ms = HB_TMO_MS;
    b->p.heartbeat_producer_ms = HB_PROD_MS;
    b->p.sdo_timeout_ms = 50;
    b->p.boot_timeout_ms = 200;
    b->p.counts_per_m = CPM;
    b->p.position_offset_m = OFFSET_M;
    b->p.following_error_max_m = FOLLOW_M;
    b->p.startup_retries = retries;
    assert_int_equal(gc_canbus_init(&b->bus, &b->fk.tp, &b->p, err, sizeof err), 0);
    b->now = 1000000u;
}

/* One motion step: the master's cycle, the log of its frames, the drives' reaction. */
static void step(bench *b)
{
    b->now += PERIOD_US;
    assert_int_equal(gc_canbus_cycle(&b->bus, b->now, b->enable, b->legs, &b->st), 0);
    b->n_sent = 0;
    gc_can_frame f;
    while (gc_can_fake_take(&b->fk, &f)) {
        assert_true(b->n_sent < 64);
        b->sent[b->n_sent++] = f;
        if (f.id == 0 && f.data[0] == GC_CO_NMT_START)
            b->nmt_start_seen++;
    }
    assert_int_equal(b->n_sent, (int)b->st.tx_frames);
    if (b->n_sent > b->max_tx)
        b->max_tx = b->n_sent;
    assert_true(b->n_sent <= GC_CANBUS_MAX_TX_PER_CYCLE);
    drives_react(b);
}

/* Runs until cond or max cycles; returns the cycles taken or -1. */
static int run_until_running(bench *b, int max)
{
    for (int k = 1; k <= max; k++) {
        step(b);
        if (b->st.phase == GC_CANBUS_RUNNING)
            return k;
        if (b->st.phase == GC_CANBUS_ERROR)
            return -1;
    }
    return -1;
}

static int run_until_ready(bench *b, int max)
{
    for (int k = 1; k <= max; k++) {
        step(b);
        if (b->st.drives_ready)
            return k;
    }
    return -1;
}

static void legs_at_actual(bench *b)
{
    for (int i = 0; i < 6; i++)
        b->legs[i] = OFFSET_M + b->d[i].pos / CPM;
}

/* Started, enabled and tracking the drives' own positions. */
static void bring_up(bench *b)
{
    bench_init(b, 0);
    assert_true(run_until_running(b, 200) > 0);
    b->enable = 1;
    legs_at_actual(b);
    assert_true(run_until_ready(b, 20) > 0);
    for (int k = 0; k < 5; k++)
        step(b);
    assert_true(b->st.tracking);
    assert_int_equal(b->st.drive_faults, 0);
}

/* ---- tests ---- */

static void test_startup_reaches_operation_enabled(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 0);
    const int k = run_until_running(&b, 200);
    assert_true(k > 0);
    assert_true(k <= 40); /* ~15 SDO round trips in parallel over six nodes */
    assert_int_equal(b.nmt_start_seen, 1);
    assert_string_equal(b.st.message, "");
    for (int i = 0; i < 6; i++) { /* REFERENCE 7 values landed in every drive */
        assert_int_equal(od_get(&b.d[i], 0x6060, 0), 8);
        assert_int_equal(od_get(&b.d[i], 0x60C2, 1), 2);
        assert_int_equal(od_get(&b.d[i], 0x60C2, 2), 0xFD); /* -3 */
        assert_int_equal(od_get(&b.d[i], 0x1017, 0), HB_PROD_MS);
        assert_int_equal(b.d[i].nmt, GC_CO_HB_OPERATIONAL);
    }
    b.enable = 1;
    legs_at_actual(&b);
    const int r = run_until_ready(&b, 20);
    assert_true(r > 0 && r <= 8); /* 0x06, 0x07, 0x0F each take one SYNC, plus the PDO latency */
    for (int i = 0; i < 6; i++)
        assert_int_equal(b.d[i].s, GC_402_OPERATION_ENABLED);
    assert_int_equal(b.st.drive_faults, 0);
    /* SDO traffic was one request in flight per node: never more than 6 SDO requests in a cycle */
    assert_true(b.max_tx <= GC_CANBUS_MAX_TX_PER_CYCLE);
}

static void test_cycle_frames_and_exact_targets(void **state)
{
    (void)state;
    bench b;
    bring_up(&b);
    const double delta[6] = {0.0012, -0.0009, 0.00033, 0.0, -0.004, 0.0021};
    for (int k = 0; k < 10; k++) {
        for (int i = 0; i < 6; i++)
            b.legs[i] += delta[i] / 10.0;
        step(&b);
        assert_int_equal(b.n_sent, 7);
        assert_int_equal(b.sent[0].id, 0x080);
        assert_int_equal(b.sent[0].dlc, 0);
        for (int i = 0; i < 6; i++) {
            const gc_can_frame *f = &b.sent[1 + i];
            assert_int_equal(f->id, 0x200 + IDS[i]);
            assert_int_equal(f->dlc, 6);
            assert_int_equal(f->data[0] | (f->data[1] << 8), 0x0F);
            const int32_t want = (int32_t)lround((b.legs[i] - OFFSET_M) * CPM);
            assert_int_equal((int32_t)le32(f->data + 2), want);
        }
        assert_int_equal(b.st.drive_faults, 0);
    }
    /* the drives followed: two cycles later actual == commanded */
    step(&b);
    step(&b);
    for (int i = 0; i < 6; i++)
        assert_int_equal(b.d[i].pos, (int32_t)lround((b.legs[i] - OFFSET_M) * CPM));
}

static void test_targets_equal_actual_before_enable(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 0);
    assert_true(run_until_running(&b, 200) > 0);
    for (int i = 0; i < 6; i++)
        b.legs[i] = 1.7; /* far away: must never be sent */
    b.enable = 0;
    for (int k = 0; k < 10; k++) {
        step(&b);
        assert_int_equal(b.n_sent, 7);
        assert_false(b.st.tracking);
        assert_false(b.st.drives_ready);
        for (int i = 0; i < 6; i++) {
            const int32_t t = (int32_t)le32(b.sent[1 + i].data + 2);
            if (k >= 1) /* once the first TPDO1 is in */
                assert_int_equal(t, b.d[i].pos);
            assert_int_equal(b.sent[1 + i].data[0], 0x00);
        }
    }
    /* enabling with legs far from the actual positions: enabled at the actual positions, the jump is
     * refused as a following error and never sent */
    b.enable = 1;
    int32_t park[6];
    for (int i = 0; i < 6; i++)
        park[i] = b.d[i].pos;
    for (int k = 0; k < 12; k++) {
        step(&b);
        for (int i = 0; i < 6; i++)
            assert_int_equal((int32_t)le32(b.sent[1 + i].data + 2), park[i]);
    }
    assert_int_equal(b.st.fault_following, 0x3F);
    legs_at_actual(&b);
    step(&b);
    assert_int_equal(b.st.drive_faults, 0);
    assert_true(b.st.tracking);
}

static void test_sdo_abort_names_node_and_object(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 1); /* one retry: fails again, the message is the first error */
    b.d[3].abort_index = 0x1017;
    b.d[3].abort_sub = 0;
    for (int k = 0; k < 400 && b.st.phase != GC_CANBUS_ERROR; k++)
        step(&b);
    assert_int_equal(b.st.phase, GC_CANBUS_ERROR);
    assert_int_equal(b.nmt_start_seen, 0);
    assert_non_null(strstr(b.st.message, "node 6"));
    assert_non_null(strstr(b.st.message, "0x1017:00"));
    assert_non_null(strstr(b.st.message, "attempt 1 of 2"));
    assert_non_null(strstr(b.st.message, "0x06090030"));
    /* nothing more is sent in ERROR */
    for (int k = 0; k < 5; k++) {
        step(&b);
        assert_int_equal(b.n_sent, 0);
    }
    /* a missing drive: boot-up timeout names it */
    bench_init(&b, 0);
    b.d[0].id = 99; /* answers to nobody we address */
    for (int k = 0; k < 200 && b.st.phase != GC_CANBUS_ERROR; k++)
        step(&b);
    assert_int_equal(b.st.phase, GC_CANBUS_ERROR);
    assert_non_null(strstr(b.st.message, "node 3: no boot-up"));
}

static void test_heartbeat_loss(void **state)
{
    (void)state;
    bench b;
    bring_up(&b);
    for (int k = 0; k < 100; k++) /* several heartbeats: no fault */
        step(&b);
    assert_int_equal(b.st.drive_faults, 0);
    b.d[2].hb_silent = 1;
    /* the master time-stamps a heartbeat at the cycle that reads it: one period after it was put on the
     * bus in this bench */
    const uint64_t last = b.d[2].last_hb_us + PERIOD_US;
    while (b.st.fault_heartbeat == 0) {
        step(&b);
        assert_true(b.now <= last + HB_TMO_MS * 1000u + PERIOD_US); /* within the timeout + 1 cycle */
    }
    assert_true(b.now > last + HB_TMO_MS * 1000u); /* and not before */
    assert_int_equal(b.st.fault_heartbeat, 1u << 2);
    assert_int_equal(b.st.drive_faults, 1u << 2);
    b.d[2].hb_silent = 0;
    for (int k = 0; k < 60; k++)
        step(&b);
    assert_int_equal(b.st.drive_faults, 0);
}

static void test_emcy_fault_and_code(void **state)
{
    (void)state;
    bench b;
    bring_up(&b);
    const uint8_t e[8] = {0x00, 0x23, 0x01, 0, 0, 0, 0, 0}; /* 0x2300 output current */
    gc_can_frame f = mk((uint16_t)(0x080 + IDS[4]), 8, e);
    inject(&b, &f);
    step(&b);
    assert_int_equal(b.st.drive_faults, 1u << 4);
    assert_int_equal(b.st.fault_emcy, 1u << 4);
    assert_int_equal(b.st.emcy_code[4], 0x2300);
    const uint8_t z[8] = {0};
    f = mk((uint16_t)(0x080 + IDS[4]), 8, z);
    inject(&b, &f);
    step(&b);
    assert_int_equal(b.st.drive_faults, 0);
    assert_int_equal(b.st.emcy_code[4], 0);
}

static void test_statusword_fault_and_reset(void **state)
{
    (void)state;
    bench b;
    bring_up(&b);
    b.d[1].fault = 1;
    b.d[1].s = GC_402_FAULT;
    step(&b); /* TPDO with the fault */
    step(&b);
    assert_int_equal(b.st.fault_statusword, 1u << 1);
    assert_int_equal(b.st.drive_faults & (1u << 1), 1u << 1);
    assert_false(b.st.drives_ready);
    assert_false(b.st.tracking);
    /* the fault clears in the drive: the master resets it (rising edge of 0x80) and re-enables */
    b.d[1].fault = 0;
    int saw_reset = 0;
    for (int k = 0; k < 40 && !b.st.drives_ready; k++) {
        step(&b);
        saw_reset |= b.sent[2].data[0] == 0x80;
    }
    assert_true(saw_reset);
    assert_true(b.st.drives_ready);
    /* bit 13 (CSP following error) from the drive is a fault too */
    b.d[0].follow_bit13 = 1;
    step(&b);
    step(&b);
    assert_int_equal(b.st.fault_statusword, 1u << 0);
}

static void test_following_error(void **state)
{
    (void)state;
    bench b;
    bring_up(&b);
    b.d[5].stuck = 1;
    int k = 0;
    while (!(b.st.drive_faults & (1u << 5))) {
        for (int i = 0; i < 6; i++)
            b.legs[i] += 0.0005; /* 0.25 m/s */
        step(&b);
        assert_true(++k < 30);
    }
    assert_int_equal(b.st.fault_following, 1u << 5);
    /* the limit is 5 mm: the fault comes after about 10 steps of 0.5 mm, not before */
    assert_true(k >= 9);
}

static void test_bus_off_all_bits(void **state)
{
    (void)state;
    bench b;
    bring_up(&b);
    gc_can_frame f;
    memset(&f, 0, sizeof f);
    f.flags = GC_CAN_FLAG_ERR;
    f.err_class = GC_CAN_ERR_BUSOFF;
    f.dlc = 8;
    inject(&b, &f);
    step(&b);
    assert_int_equal(b.st.drive_faults, 0x3F);
    assert_int_equal(b.st.fault_busoff, 0x3F);
    step(&b); /* every node heard from in a later cycle: cleared */
    assert_int_equal(b.st.fault_busoff, 0);
}

static void test_disable_steps_down(void **state)
{
    (void)state;
    bench b;
    bring_up(&b);
    b.enable = 0;
    const uint16_t want[3] = {0x07, 0x06, 0x00};
    int w = 0;
    for (int k = 0; k < 12 && w < 3; k++) {
        step(&b);
        const uint16_t cw = (uint16_t)(b.sent[1].data[0] | (b.sent[1].data[1] << 8));
        for (int i = 1; i < 6; i++)
            assert_int_equal(b.sent[1 + i].data[0], cw & 0xFF);
        if (w == 0 || cw != want[w - 1]) {
            assert_int_equal(cw, want[w]);
            w++;
        }
    }
    assert_int_equal(w, 3);
    for (int k = 0; k < 3; k++)
        step(&b);
    for (int i = 0; i < 6; i++)
        assert_int_equal(b.d[i].s, GC_402_SWITCH_ON_DISABLED);
    assert_false(b.st.drives_ready);
}

static void test_no_allocation(void **state)
{
    (void)state;
    static bench b; /* set up outside the counted region */
    bench_init(&b, 0);
    alloc_counting_on();
    long allocs = 0;
    for (int k = 0; k < 300; k++) {
        if (k == 60) {
            b.enable = 1;
            legs_at_actual(&b);
        }
        b.now += PERIOD_US;
        const long before = atomic_load(&g_allocs);
        gc_canbus_cycle(&b.bus, b.now, b.enable, b.legs, &b.st);
        allocs += atomic_load(&g_allocs) - before;
        b.n_sent = 0;
        gc_can_frame f;
        while (gc_can_fake_take(&b.fk, &f))
            b.sent[b.n_sent++] = f;
        drives_react(&b);
    }
    assert_int_equal(b.st.phase, GC_CANBUS_RUNNING);
    assert_true(b.st.drives_ready);
    assert_int_equal(allocs, 0);
}

static void test_bounded_per_cycle(void **state)
{
    (void)state;
    bench b;
    bring_up(&b);
    /* a flood of 200 unrelated frames: at most GC_CANBUS_RX_PER_CYCLE are read per cycle */
    for (int k = 0; k < 200; k++) {
        const uint8_t x = (uint8_t)k;
        const gc_can_frame f = mk(0x123, 1, &x);
        inject(&b, &f);
    }
    unsigned max_rx = 0;
    for (int k = 0; k < 12; k++) {
        step(&b);
        if (b.st.rx_frames > max_rx)
            max_rx = b.st.rx_frames;
        assert_int_equal(b.n_sent, 7);
    }
    assert_int_equal(max_rx, GC_CANBUS_RX_PER_CYCLE);
    assert_true(b.st.rx_backlog_cycles > 0);
    assert_true(b.st.rx_ignored >= 200);
    /* the backlog delays the TPDOs but the bus recovers: no fault once drained */
    for (int k = 0; k < 5; k++)
        step(&b);
    assert_true(gc_can_fake_rx_pending(&b.fk) < GC_CANBUS_RX_PER_CYCLE);
    /* a full transmit queue drops frames and counts them; the cycle does not wait */
    b.fk.tx.cap = 3;
    step(&b);
    assert_int_equal(b.n_sent, 3);
    assert_true(b.st.tx_dropped >= 4);
    b.fk.tx.cap = 64;
}

static void test_sdo_rate_limit(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 0);
    char err[256];
    b.p.sdo_poll_interval_us = 5 * PERIOD_US; /* at most one poll per 10 ms */
    assert_int_equal(gc_canbus_init(&b.bus, &b.fk.tp, &b.p, err, sizeof err), 0);
    int last_sdo_cycle = -100, k = 0;
    for (; k < 600 && b.st.phase != GC_CANBUS_RUNNING; k++) {
        const int before = b.sdo_sent;
        step(&b);
        if (b.sdo_sent > before) {
            assert_true(b.sdo_sent - before <= 6);
            assert_true(k - last_sdo_cycle >= 5);
            last_sdo_cycle = k;
        }
    }
    assert_int_equal(b.st.phase, GC_CANBUS_RUNNING);
    assert_true(k > 5 * 13); /* 14 requests per node, one poll per 5 cycles: 13 intervals at least */
}

static void test_init_rejects_bad_params(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 0);
    gc_canbus bus;
    char err[256];
    gc_canbus_params p = b.p;
    p.node_ids[2] = p.node_ids[1];
    assert_int_equal(gc_canbus_init(&bus, &b.fk.tp, &p, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "twice"));
    p = b.p;
    p.sync_period_us = 0;
    assert_int_equal(gc_canbus_init(&bus, &b.fk.tp, &p, err, sizeof err), -EINVAL);
    p = b.p;
    p.heartbeat_timeout_ms = p.heartbeat_producer_ms;
    assert_int_equal(gc_canbus_init(&bus, &b.fk.tp, &p, err, sizeof err), -EINVAL);
    p = b.p;
    p.counts_per_m = 0;
    assert_int_equal(gc_canbus_init(&bus, &b.fk.tp, &p, err, sizeof err), -EINVAL);
    p = b.p;
    p.following_error_max_m = 0;
    assert_int_equal(gc_canbus_init(&bus, &b.fk.tp, &p, err, sizeof err), -EINVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_startup_reaches_operation_enabled),
        cmocka_unit_test(test_cycle_frames_and_exact_targets),
        cmocka_unit_test(test_targets_equal_actual_before_enable),
        cmocka_unit_test(test_sdo_abort_names_node_and_object),
        cmocka_unit_test(test_heartbeat_loss),
        cmocka_unit_test(test_emcy_fault_and_code),
        cmocka_unit_test(test_statusword_fault_and_reset),
        cmocka_unit_test(test_following_error),
        cmocka_unit_test(test_bus_off_all_bits),
        cmocka_unit_test(test_disable_steps_down),
        cmocka_unit_test(test_no_allocation),
        cmocka_unit_test(test_bounded_per_cycle),
        cmocka_unit_test(test_sdo_rate_limit),
        cmocka_unit_test(test_init_rejects_bad_params),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
