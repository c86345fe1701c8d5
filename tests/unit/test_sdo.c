/* gc_canopen: exact bytes of every encoded frame, decoding of TPDO1 / EMCY / heartbeat, the heartbeat
 * consumer, the expedited SDO client against scripted fake drives (ack, upload, abort, timeout,
 * mismatch, drops, a full CSP start-up of six nodes) and the bus-load figures of REFERENCE 7. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <string.h>

#include "drives/gc_can.h"
#include "drives/gc_coframe.h"
#include "drives/gc_csp.h"
#include "drives/gc_sdo.h"

static void assert_bytes(const gc_can_frame *f, uint16_t id, uint8_t dlc, const uint8_t *want)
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

/* ---- encoding ---- */

static void test_nmt_bytes(void **state)
{
    (void)state;
    gc_can_frame f;
    const struct {
        uint8_t cmd, node;
    } c[] = {{0x01, 5}, {0x02, 1}, {0x80, 127}, {0x81, 3}, {0x82, 6}, {0x01, 0}};
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        assert_int_equal(gc_co_nmt(&f, c[i].cmd, c[i].node), 0);
        const uint8_t want[2] = {c[i].cmd, c[i].node};
        assert_bytes(&f, 0x000, 2, want);
    }
    assert_int_equal(gc_co_nmt(&f, 0x03, 1), -EINVAL);
    assert_int_equal(gc_co_nmt(&f, 0x01, 128), -EINVAL);
}

static void test_sync_bytes(void **state)
{
    (void)state;
    gc_can_frame f;
    memset(&f, 0xAA, sizeof f);
    gc_co_sync(&f);
    assert_bytes(&f, 0x080, 0, NULL);
}

static void test_rpdo1_bytes_little_endian(void **state)
{
    (void)state;
    gc_can_frame f;
    assert_int_equal(gc_co_rpdo1(&f, 3, 0x000F, 0x12345678), 0);
    assert_bytes(&f, 0x203, 6, (const uint8_t[]){0x0F, 0x00, 0x78, 0x56, 0x34, 0x12});
    assert_int_equal(gc_co_rpdo1(&f, 1, 0x0080, -2), 0);
    assert_bytes(&f, 0x201, 6, (const uint8_t[]){0x80, 0x00, 0xFE, 0xFF, 0xFF, 0xFF});
    assert_int_equal(gc_co_rpdo1(&f, 6, 0x1234, -203500), 0); /* -203500 = 0xFFFCE514 */
    assert_bytes(&f, 0x206, 6, (const uint8_t[]){0x34, 0x12, 0x14, 0xE5, 0xFC, 0xFF});
    assert_int_equal(gc_co_rpdo1(&f, 127, 0x0006, INT32_MIN), 0);
    assert_bytes(&f, 0x27F, 6, (const uint8_t[]){0x06, 0x00, 0x00, 0x00, 0x00, 0x80});
    assert_int_equal(gc_co_rpdo1(&f, 2, 0x0007, INT32_MAX), 0);
    assert_bytes(&f, 0x202, 6, (const uint8_t[]){0x07, 0x00, 0xFF, 0xFF, 0xFF, 0x7F});
    assert_int_equal(gc_co_rpdo1(&f, 0, 0, 0), -EINVAL);
    assert_int_equal(gc_co_rpdo1(&f, 128, 0, 0), -EINVAL);
}

static void test_sdo_request_bytes(void **state)
{
    (void)state;
    gc_can_frame f;
    assert_int_equal(gc_sdo_encode_download(&f, 1, 0x6060, 0x00, 1, 8), 0);
    assert_bytes(&f, 0x601, 8, (const uint8_t[]){0x2F, 0x60, 0x60, 0x00, 0x08, 0x00, 0x00, 0x00});
    assert_int_equal(gc_sdo_encode_download(&f, 2, 0x60C2, 0x02, 1, (uint32_t)(uint8_t)(int8_t)-3), 0);
    assert_bytes(&f, 0x602, 8, (const uint8_t[]){0x2F, 0xC2, 0x60, 0x02, 0xFD, 0x00, 0x00, 0x00});
    assert_int_equal(gc_sdo_encode_download(&f, 3, 0x1017, 0x00, 2, 100), 0);
    assert_bytes(&f, 0x603, 8, (const uint8_t[]){0x2B, 0x17, 0x10, 0x00, 0x64, 0x00, 0x00, 0x00});
    assert_int_equal(gc_sdo_encode_download(&f, 4, 0x1006, 0x00, 4, 2000), 0);
    assert_bytes(&f, 0x604, 8, (const uint8_t[]){0x23, 0x06, 0x10, 0x00, 0xD0, 0x07, 0x00, 0x00});
    /* only the low size bytes go out */
    assert_int_equal(gc_sdo_encode_download(&f, 5, 0x2000, 0x07, 2, 0xAABBCCDDu), 0);
    assert_bytes(&f, 0x605, 8, (const uint8_t[]){0x2B, 0x00, 0x20, 0x07, 0xDD, 0xCC, 0x00, 0x00});
    assert_int_equal(gc_sdo_encode_download(&f, 6, 0x607A, 0x00, 4, (uint32_t)-1000), 0);
    assert_bytes(&f, 0x606, 8, (const uint8_t[]){0x23, 0x7A, 0x60, 0x00, 0x18, 0xFC, 0xFF, 0xFF});
    assert_int_equal(gc_sdo_encode_upload(&f, 6, 0x1600, 0x01), 0);
    assert_bytes(&f, 0x606, 8, (const uint8_t[]){0x40, 0x00, 0x16, 0x01, 0x00, 0x00, 0x00, 0x00});
    assert_int_equal(gc_sdo_encode_abort(&f, 4, 0x1017, 0x00, 0x05040000u), 0);
    assert_bytes(&f, 0x604, 8, (const uint8_t[]){0x80, 0x17, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05});
    assert_int_equal(gc_sdo_encode_download(&f, 1, 0x6060, 0, 3, 0), -EINVAL);
    assert_int_equal(gc_sdo_encode_download(&f, 0, 0x6060, 0, 1, 0), -EINVAL);
}

/* ---- decoding ---- */

static void test_classify(void **state)
{
    (void)state;
    const struct {
        uint16_t id;
        gc_co_kind kind;
        uint8_t node;
    } c[] = {{0x000, GC_CO_NMT, 0},          {0x080, GC_CO_SYNC, 0},         {0x085, GC_CO_EMCY, 5},
             {0x181, GC_CO_TPDO1, 1},        {0x206, GC_CO_RPDO1, 6},        {0x5FF, GC_CO_SDO_RESPONSE, 127},
             {0x603, GC_CO_SDO_REQUEST, 3},  {0x704, GC_CO_HEARTBEAT, 4},    {0x180, GC_CO_OTHER, 0},
             {0x281, GC_CO_OTHER, 0},        {0x700, GC_CO_OTHER, 0}};
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        const gc_can_frame f = mk(c[i].id, 0, NULL);
        uint8_t node = 99;
        assert_int_equal(gc_co_classify(&f, &node), c[i].kind);
        assert_int_equal(node, c[i].node);
    }
    gc_can_frame e = mk(0x181, 8, (const uint8_t[8]){0});
    e.flags = GC_CAN_FLAG_ERR;
    assert_int_equal(gc_co_classify(&e, NULL), GC_CO_OTHER);
}

static void test_tpdo1_decode(void **state)
{
    (void)state;
    gc_co_tpdo1 t;
    gc_can_frame f = mk(0x185, 6, (const uint8_t[]){0x37, 0x16, 0xFE, 0xFF, 0xFF, 0xFF});
    assert_int_equal(gc_co_decode_tpdo1(&f, &t), 0);
    assert_int_equal(t.node, 5);
    assert_int_equal(t.statusword, 0x1637);
    assert_int_equal(t.position_counts, -2);
    f = mk(0x181, 6, (const uint8_t[]){0x50, 0x02, 0xEC, 0x1A, 0x03, 0x00});
    assert_int_equal(gc_co_decode_tpdo1(&f, &t), 0);
    assert_int_equal(t.statusword, 0x0250);
    assert_int_equal(t.position_counts, 203500);
    f = mk(0x181, 6, (const uint8_t[]){0x27, 0x00, 0x00, 0x00, 0x00, 0x80});
    assert_int_equal(gc_co_decode_tpdo1(&f, &t), 0);
    assert_int_equal(t.position_counts, INT32_MIN);
    f.dlc = 8; /* mapped otherwise */
    assert_int_equal(gc_co_decode_tpdo1(&f, &t), -EBADMSG);
    f = mk(0x201, 6, (const uint8_t[6]){0});
    assert_int_equal(gc_co_decode_tpdo1(&f, &t), -EBADMSG);
}

static void test_emcy_decode(void **state)
{
    (void)state;
    gc_co_emcy e;
    gc_can_frame f = mk(0x082, 8, (const uint8_t[]){0x11, 0x86, 0x80, 0x01, 0x02, 0x03, 0x04, 0x05});
    assert_int_equal(gc_co_decode_emcy(&f, &e), 0);
    assert_int_equal(e.node, 2);
    assert_int_equal(e.code, 0x8611);
    assert_int_equal(e.reg, 0x80);
    assert_memory_equal(e.vendor, ((const uint8_t[]){1, 2, 3, 4, 5}), 5);
    assert_string_equal(gc_co_emcy_text(e.code), "following error");
    f = mk(0x086, 8, (const uint8_t[8]){0});
    assert_int_equal(gc_co_decode_emcy(&f, &e), 0);
    assert_int_equal(e.code, 0x0000);
    assert_string_equal(gc_co_emcy_text(e.code), "error reset / no error");
    f = mk(0x083, 3, (const uint8_t[]){0x10, 0x42, 0x09}); /* short EMCY: vendor bytes read as 0 */
    assert_int_equal(gc_co_decode_emcy(&f, &e), 0);
    assert_int_equal(e.code, 0x4210);
    assert_int_equal(e.vendor[4], 0);
    f.dlc = 2;
    assert_int_equal(gc_co_decode_emcy(&f, &e), -EBADMSG);
    f = mk(0x080, 0, NULL); /* SYNC, not EMCY */
    assert_int_equal(gc_co_decode_emcy(&f, &e), -EBADMSG);
    /* every code REFERENCE names has its own text; others get their class */
    const uint16_t named[] = {0x0000, 0x1000, 0x2300, 0x3200, 0x4200, 0x8110,
                              0x8120, 0x8130, 0x8140, 0x8250, 0x8611};
    for (size_t i = 0; i < sizeof named / sizeof named[0]; i++)
        assert_null(strstr(gc_co_emcy_text(named[i]), "class"));
    assert_string_equal(gc_co_emcy_text(0x2310), "current, device output side (class)");
    assert_string_equal(gc_co_emcy_text(0x4210), "temperature (class)");
    assert_string_equal(gc_co_emcy_text(0x3210), "voltage (class)");
    assert_string_equal(gc_co_emcy_text(0x8111), "communication (class)");
    assert_string_equal(gc_co_emcy_text(0xFF01), "device specific");
}

static void test_heartbeat_decode(void **state)
{
    (void)state;
    uint8_t node, st;
    const uint8_t states[] = {0x00, 0x04, 0x05, 0x7F};
    const char *names[] = {"boot-up", "stopped", "operational", "pre-operational"};
    for (int i = 0; i < 4; i++) {
        const gc_can_frame f = mk(0x703, 1, &states[i]);
        assert_int_equal(gc_co_decode_heartbeat(&f, &node, &st), 0);
        assert_int_equal(node, 3);
        assert_int_equal(st, states[i]);
        assert_string_equal(gc_co_nmt_state_text(st), names[i]);
    }
    const gc_can_frame bad = mk(0x703, 2, (const uint8_t[]){5, 0});
    assert_int_equal(gc_co_decode_heartbeat(&bad, &node, &st), -EBADMSG);
}

static void test_heartbeat_consumer(void **state)
{
    (void)state;
    gc_co_hb hb;
    const uint8_t ids[6] = {1, 2, 3, 4, 5, 6};
    char err[128];
    assert_int_equal(gc_co_hb_init(&hb, ids, 6, 100, 1000000, err, sizeof err), 0);
    const uint8_t op = GC_CO_HB_OPERATIONAL, boot = GC_CO_HB_BOOTUP;
    assert_int_equal(gc_co_hb_check(&hb, 1050000), 0);
    for (int i = 0; i < 6; i++) {
        const gc_can_frame f = mk((uint16_t)(0x701 + i), 1, i == 0 ? &boot : &op);
        assert_int_equal(gc_co_hb_rx(&hb, &f, 1050000), 1);
    }
    assert_int_equal(hb.node[0].bootups, 1);
    assert_int_equal(hb.node[1].state, GC_CO_HB_OPERATIONAL);
    assert_int_equal(gc_co_hb_check(&hb, 1150000), 0); /* exactly the timeout: not yet */
    assert_int_equal(gc_co_hb_check(&hb, 1150001), 0x3F);
    const gc_can_frame f2 = mk(0x702, 1, &op);
    assert_int_equal(gc_co_hb_rx(&hb, &f2, 1160000), 1);
    assert_int_equal(gc_co_hb_check(&hb, 1170000), 0x3D);
    assert_int_equal(hb.node[1].timed_out, 0);
    assert_int_equal(hb.node[0].timeouts, 1); /* counted once per loss */
    /* frames that are not a watched node's heartbeat are not consumed */
    const gc_can_frame other = mk(0x709, 1, &op), tpdo = mk(0x181, 6, (const uint8_t[6]){0});
    assert_int_equal(gc_co_hb_rx(&hb, &other, 1170000), 0);
    assert_int_equal(gc_co_hb_rx(&hb, &tpdo, 1170000), 0);
    /* a node never heard from times out after the timeout from start */
    assert_int_equal(gc_co_hb_init(&hb, ids, 2, 50, 0, err, sizeof err), 0);
    assert_int_equal(gc_co_hb_check(&hb, 50000), 0);
    assert_int_equal(gc_co_hb_check(&hb, 50001), 0x3);
    assert_int_equal(gc_co_hb_init(&hb, ids, 2, 0, 0, err, sizeof err), -EINVAL);
    const uint8_t dup[2] = {3, 3};
    assert_int_equal(gc_co_hb_init(&hb, dup, 2, 50, 0, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "twice"));
}

/* ---- a scripted fake drive for the SDO client ---- */

typedef struct od_entry {
    uint16_t index;
    uint8_t sub, size;
    uint32_t value;
    uint32_t abort_code; /* non-zero: every access is aborted with it */
    int silent;          /* never answered */
} od_entry;

typedef struct sdo_log {
    uint8_t cmd;
    uint16_t index;
    uint8_t sub;
    uint32_t data;
} sdo_log;

typedef struct sim_drive {
    uint8_t id;
    od_entry od[32];
    int n;
    uint8_t upload_cmd; /* non-zero: answer uploads with this command byte (protocol tests) */
    int log_n;
    sdo_log log[64]; /* every request the drive received */
} sim_drive;

static void sim_add(sim_drive *d, uint16_t index, uint8_t sub, uint8_t size, uint32_t value)
{
    d->od[d->n++] = (od_entry){index, sub, size, value, 0, 0};
}

static od_entry *sim_find(sim_drive *d, uint16_t index, uint8_t sub)
{
    for (int i = 0; i < d->n; i++)
        if (d->od[i].index == index && d->od[i].sub == sub)
            return &d->od[i];
    return NULL;
}

/* A drive as shipped for CSP: mapping in place, mode and periods not yet set. */
static void sim_init(sim_drive *d, uint8_t id)
{
    memset(d, 0, sizeof *d);
    d->id = id;
    sim_add(d, 0x6060, 0, 1, 0);
    sim_add(d, 0x60C2, 1, 1, 1);
    sim_add(d, 0x60C2, 2, 1, 0xFD);
    sim_add(d, 0x1006, 0, 4, 0);
    sim_add(d, 0x1017, 0, 2, 0);
    sim_add(d, 0x607D, 1, 4, 0x80000000u);
    sim_add(d, 0x607D, 2, 4, 0x7FFFFFFFu);
    sim_add(d, 0x6065, 0, 4, 0);
    sim_add(d, 0x1600, 0, 1, 2);
    sim_add(d, 0x1600, 1, 4, 0x60400010u);
    sim_add(d, 0x1600, 2, 4, 0x607A0020u);
    sim_add(d, 0x1400, 1, 4, 0x200u + id);
    sim_add(d, 0x1400, 2, 1, 1);
    sim_add(d, 0x1A00, 0, 1, 2);
    sim_add(d, 0x1A00, 1, 4, 0x60410010u);
    sim_add(d, 0x1A00, 2, 4, 0x60640020u);
    sim_add(d, 0x1800, 1, 4, 0x40000180u + id); /* bit 30: RTR not allowed, must be ignored */
    sim_add(d, 0x1800, 2, 1, 1);
    sim_add(d, 0x6064, 0, 4, (uint32_t)-123456);
    sim_add(d, 0x6041, 0, 2, 0x0250);
    sim_add(d, 0x6061, 0, 1, 8);
}

static gc_can_frame sdo_resp(uint8_t id, uint8_t cmd, uint16_t index, uint8_t sub, uint32_t data)
{
    const uint8_t b[8] = {cmd,
                          (uint8_t)(index & 0xFF),
                          (uint8_t)(index >> 8),
                          sub,
                          (uint8_t)(data & 0xFF),
                          (uint8_t)((data >> 8) & 0xFF),
                          (uint8_t)((data >> 16) & 0xFF),
                          (uint8_t)(data >> 24)};
    return mk((uint16_t)(0x580 + id), 8, b);
}

/* The drive's answer to one request, or 0 when it says nothing. */
static int sim_handle(sim_drive *d, const gc_can_frame *req, gc_can_frame *resp)
{
    const uint8_t cmd = req->data[0];
    const uint16_t index = (uint16_t)(req->data[1] | (req->data[2] << 8));
    const uint8_t sub = req->data[3];
    const uint32_t data = (uint32_t)req->data[4] | ((uint32_t)req->data[5] << 8) | ((uint32_t)req->data[6] << 16) |
                          ((uint32_t)req->data[7] << 24);
    if (d->log_n < 64)
        d->log[d->log_n++] = (sdo_log){cmd, index, sub, data};
    assert_int_equal(req->dlc, 8);
    if (cmd == 0x80)
        return 0; /* abort from the client: no answer */
    od_entry *e = sim_find(d, index, sub);
    if (!e) {
        *resp = sdo_resp(d->id, 0x80, index, sub, 0x06020000u);
        return 1;
    }
    if (e->silent)
        return 0;
    if (e->abort_code) {
        *resp = sdo_resp(d->id, 0x80, index, sub, e->abort_code);
        return 1;
    }
    if (cmd == 0x40) {
        const uint8_t c = d->upload_cmd ? d->upload_cmd : (uint8_t)(0x43 | ((4 - e->size) << 2));
        *resp = sdo_resp(d->id, c, index, sub, e->value);
        return 1;
    }
    const int size = cmd == 0x2F ? 1 : cmd == 0x2B ? 2 : cmd == 0x27 ? 3 : cmd == 0x23 ? 4 : 0;
    if (size == 0) {
        *resp = sdo_resp(d->id, 0x80, index, sub, 0x05040001u);
        return 1;
    }
    if (size != e->size) {
        *resp = sdo_resp(d->id, 0x80, index, sub, 0x06070010u);
        return 1;
    }
    e->value = size == 4 ? data : data & ((1u << (8 * size)) - 1u);
    *resp = sdo_resp(d->id, 0x60, index, sub, 0);
    return 1;
}

typedef struct bench {
    gc_can_fake fk;
    gc_sdo_client c;
    sim_drive drive[6];
    int n;
    int other_frames; /* frames sent that were not SDO requests to a drive */
    gc_can_frame other[16];
} bench;

static void bench_init(bench *b, int n, unsigned tx_cap, uint32_t timeout_ms)
{
    memset(b, 0, sizeof *b);
    char err[160];
    assert_int_equal(gc_can_fake_init(&b->fk, tx_cap, 64, err, sizeof err), 0);
    uint8_t ids[6];
    for (int i = 0; i < n; i++) {
        ids[i] = (uint8_t)(i + 1);
        sim_init(&b->drive[i], ids[i]);
    }
    b->n = n;
    assert_int_equal(gc_sdo_init(&b->c, &b->fk.tp, ids, n, timeout_ms, err, sizeof err), 0);
}

/* The drives answer everything the master sent (the answers arrive for the next cycle). */
static void bench_pump(bench *b)
{
    gc_can_frame f, r;
    while (gc_can_fake_take(&b->fk, &f)) {
        uint8_t node;
        if (gc_co_classify(&f, &node) == GC_CO_SDO_REQUEST && node >= 1 && node <= b->n) {
            if (sim_handle(&b->drive[node - 1], &f, &r))
                assert_int_equal(gc_can_fake_inject(&b->fk, &r), 0);
        } else if (b->other_frames < 16) {
            b->other[b->other_frames++] = f;
        }
    }
}

/* One 2 ms cycle at now_us: read what arrived, poll, let the drives answer. Returns gc_sdo_poll's. */
static int bench_cycle(bench *b, uint64_t now_us)
{
    gc_can_frame f;
    while (gc_can_recv(&b->fk.tp, &f) == 1)
        (void)gc_sdo_rx(&b->c, &f, now_us);
    const int busy = gc_sdo_poll(&b->c, now_us);
    bench_pump(b);
    return busy;
}

/* Runs 2 ms cycles until no node is busy (each is done or in error); returns the cycles taken. */
static int bench_run(bench *b, int max_cycles)
{
    for (int k = 0; k < max_cycles; k++) {
        bench_cycle(b, 2000u * (uint64_t)k);
        int busy = 0;
        for (int i = 0; i < b->n; i++)
            busy |= gc_sdo_status(&b->c, (uint8_t)(i + 1), NULL) == GC_SDO_BUSY;
        if (!busy)
            return k + 1;
    }
    return -1;
}

static void test_sdo_ack_path(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 1, 16, 100);
    char err[256] = "";
    assert_int_equal(gc_sdo_write(&b.c, 1, 0x6060, 0, 1, 8, err, sizeof err), 0);
    assert_int_equal(gc_sdo_status(&b.c, 1, NULL), GC_SDO_BUSY);
    assert_int_equal(gc_sdo_poll(&b.c, 0), 1);
    gc_can_frame f;
    assert_int_equal(gc_can_fake_take(&b.fk, &f), 1);
    assert_bytes(&f, 0x601, 8, (const uint8_t[]){0x2F, 0x60, 0x60, 0x00, 0x08, 0x00, 0x00, 0x00});
    assert_int_equal(gc_sdo_poll(&b.c, 1000), 1); /* waiting: nothing sent again */
    assert_int_equal(gc_can_fake_tx_pending(&b.fk), 0);
    const gc_can_frame ack = sdo_resp(1, 0x60, 0x6060, 0, 0);
    assert_int_equal(gc_sdo_rx(&b.c, &ack, 2000), 1);
    assert_int_equal(gc_sdo_status(&b.c, 1, NULL), GC_SDO_IDLE);
    assert_int_equal(gc_sdo_result(&b.c, err, sizeof err), 0);
    assert_int_equal(b.c.node[0].completed, 1);
    assert_int_equal(gc_sdo_poll(&b.c, 3000), 0);
    /* against the fake drive: 2- and 4-byte writes land */
    assert_int_equal(gc_sdo_write(&b.c, 1, 0x1017, 0, 2, 100, err, sizeof err), 0);
    assert_int_equal(gc_sdo_write(&b.c, 1, 0x1006, 0, 4, 2000, err, sizeof err), 0);
    assert_true(bench_run(&b, 10) > 0);
    assert_int_equal(gc_sdo_result(&b.c, err, sizeof err), 0);
    assert_int_equal(sim_find(&b.drive[0], 0x1017, 0)->value, 100);
    assert_int_equal(sim_find(&b.drive[0], 0x1006, 0)->value, 2000);
    /* frames that are not SDO responses of a client node are not taken */
    const gc_can_frame hb = mk(0x701, 1, (const uint8_t[]){5}), foreign = sdo_resp(9, 0x60, 0x6060, 0, 0);
    assert_int_equal(gc_sdo_rx(&b.c, &hb, 0), 0);
    assert_int_equal(gc_sdo_rx(&b.c, &foreign, 0), 0);
}

static void test_sdo_upload_path(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 1, 16, 100);
    char err[256] = "";
    uint32_t pos = 0, sw = 0, mode = 0, raw = 0;
    assert_int_equal(gc_sdo_read(&b.c, 1, 0x6064, 0, &pos, err, sizeof err), 0);
    assert_int_equal(gc_sdo_read(&b.c, 1, 0x6041, 0, &sw, err, sizeof err), 0);
    assert_int_equal(gc_sdo_read(&b.c, 1, 0x6061, 0, &mode, err, sizeof err), 0);
    assert_true(bench_run(&b, 10) > 0);
    assert_int_equal(gc_sdo_result(&b.c, err, sizeof err), 0);
    assert_int_equal((int32_t)pos, -123456); /* 0x43: 4 bytes */
    assert_int_equal(sw, 0x0250);            /* 0x4B: 2 bytes */
    assert_int_equal(mode, 8);               /* 0x4F: 1 byte */
    assert_int_equal(b.drive[0].log[0].cmd, 0x40);
    assert_int_equal(b.drive[0].log[0].index, 0x6064);
    /* 0x42: expedited, size not indicated: 4 bytes */
    b.drive[0].upload_cmd = 0x42;
    assert_int_equal(gc_sdo_read(&b.c, 1, 0x1600, 1, &raw, err, sizeof err), 0);
    assert_true(bench_run(&b, 10) > 0);
    assert_int_equal(gc_sdo_result(&b.c, err, sizeof err), 0);
    assert_int_equal(raw, 0x60400010u);
    /* direct: a 0x4F answer carries one byte even if the rest of the frame is not zero */
    assert_int_equal(gc_sdo_read(&b.c, 1, 0x6061, 0, &raw, err, sizeof err), 0);
    assert_int_equal(gc_sdo_poll(&b.c, 0), 1);
    const gc_can_frame r = sdo_resp(1, 0x4F, 0x6061, 0, 0xEEEEEE08u);
    assert_int_equal(gc_sdo_rx(&b.c, &r, 0), 1);
    assert_int_equal(raw, 8);
}

static void test_sdo_abort_path(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 2, 16, 100);
    char err[256] = "";
    sim_find(&b.drive[1], 0x6060, 0)->abort_code = 0x06090030u; /* node 2 refuses the mode */
    assert_int_equal(gc_sdo_write(&b.c, 2, 0x6060, 0, 1, 8, err, sizeof err), 0);
    assert_int_equal(gc_sdo_write(&b.c, 2, 0x1017, 0, 2, 100, err, sizeof err), 0);
    assert_int_equal(gc_sdo_write(&b.c, 1, 0x6060, 0, 1, 8, err, sizeof err), 0);
    assert_true(bench_run(&b, 10) > 0);
    const char *msg;
    assert_int_equal(gc_sdo_status(&b.c, 2, &msg), GC_SDO_EABORT);
    assert_int_equal(b.c.node[1].abort_code, 0x06090030u);
    assert_non_null(strstr(msg, "node 2"));
    assert_non_null(strstr(msg, "0x6060:00"));
    assert_non_null(strstr(msg, "0x06090030"));
    assert_non_null(strstr(msg, "invalid value for parameter"));
    assert_int_equal(gc_sdo_status(&b.c, 1, NULL), GC_SDO_IDLE); /* the other node is unaffected */
    assert_int_equal(gc_sdo_result(&b.c, err, sizeof err), GC_SDO_EABORT);
    assert_string_equal(err, msg);
    /* the rest of node 2's sequence was discarded: 0x1017 never went out */
    for (int i = 0; i < b.drive[1].log_n; i++)
        assert_int_not_equal(b.drive[1].log[i].index, 0x1017);
    /* a node in error takes no more requests until cleared */
    assert_int_equal(gc_sdo_write(&b.c, 2, 0x1017, 0, 2, 100, err, sizeof err), -EBUSY);
    assert_non_null(strstr(err, "clear it first"));
    gc_sdo_clear(&b.c, 2);
    assert_int_equal(gc_sdo_status(&b.c, 2, &msg), GC_SDO_IDLE);
    assert_string_equal(msg, "");
    /* a missing object: the fake drive aborts with 0x06020000 */
    assert_int_equal(gc_sdo_read(&b.c, 2, 0x2222, 5, NULL, err, sizeof err), 0);
    assert_true(bench_run(&b, 10) > 0);
    assert_int_equal(gc_sdo_status(&b.c, 2, &msg), GC_SDO_EABORT);
    assert_non_null(strstr(msg, "0x2222:05"));
    assert_non_null(strstr(msg, "object does not exist in the object dictionary"));
    /* a write of the wrong size: 0x06070010 */
    gc_sdo_clear(&b.c, 2);
    assert_int_equal(gc_sdo_write(&b.c, 2, 0x1017, 0, 4, 100, err, sizeof err), 0);
    assert_true(bench_run(&b, 10) > 0);
    assert_int_equal(gc_sdo_status(&b.c, 2, &msg), GC_SDO_EABORT);
    assert_non_null(strstr(msg, "length of service parameter does not match"));
    assert_string_equal(gc_sdo_abort_text(0x12345678u), "unknown abort code");
    assert_string_equal(gc_sdo_abort_text(0x06010002u), "attempt to write a read-only object");
}

static void test_sdo_timeout_path(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 4, 16, 100);
    char err[256] = "";
    sim_find(&b.drive[3], 0x1017, 0)->silent = 1;
    assert_int_equal(gc_sdo_write(&b.c, 4, 0x1017, 0, 2, 100, err, sizeof err), 0);
    assert_int_equal(gc_sdo_poll(&b.c, 10000), 1);
    bench_pump(&b);
    assert_int_equal(gc_sdo_poll(&b.c, 110000), 1); /* 100 ms exactly: still waiting */
    assert_int_equal(gc_sdo_status(&b.c, 4, NULL), GC_SDO_BUSY);
    assert_int_equal(gc_sdo_poll(&b.c, 110001), 0);
    const char *msg;
    assert_int_equal(gc_sdo_status(&b.c, 4, &msg), GC_SDO_ETIMEOUT);
    assert_non_null(strstr(msg, "node 4"));
    assert_non_null(strstr(msg, "0x1017:00"));
    assert_non_null(strstr(msg, "timed out"));
    assert_non_null(strstr(msg, "100 ms"));
    /* the client told the drive it gave up: abort 0x05040000 */
    gc_can_frame f;
    assert_int_equal(gc_can_fake_take(&b.fk, &f), 1);
    assert_bytes(&f, 0x604, 8, (const uint8_t[]){0x80, 0x17, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05});
    /* a late answer after the timeout is stray, not a result */
    const gc_can_frame late = sdo_resp(4, 0x60, 0x1017, 0, 0);
    assert_int_equal(gc_sdo_rx(&b.c, &late, 120000), 1);
    assert_int_equal(b.c.stray, 1);
    assert_int_equal(gc_sdo_status(&b.c, 4, NULL), GC_SDO_ETIMEOUT);
}

static void test_sdo_mismatch_and_protocol_errors(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 3, 16, 100);
    char err[256] = "";
    sim_find(&b.drive[2], 0x1600, 1)->value = 0x60400020u; /* wrong length in the mapping */
    assert_int_equal(gc_sdo_verify(&b.c, 3, 0x1600, 1, 0x60400010u, 0xFFFFFFFFu, err, sizeof err), 0);
    assert_true(bench_run(&b, 10) > 0);
    const char *msg;
    assert_int_equal(gc_sdo_status(&b.c, 3, &msg), GC_SDO_EMISMATCH);
    assert_non_null(strstr(msg, "node 3"));
    assert_non_null(strstr(msg, "0x1600:01"));
    assert_non_null(strstr(msg, "is 0x60400020, expected 0x60400010"));
    /* a segmented upload answer (0x41) is refused clearly */
    gc_sdo_clear(&b.c, 3);
    b.drive[2].upload_cmd = 0x41;
    assert_int_equal(gc_sdo_read(&b.c, 3, 0x1008, 0, NULL, err, sizeof err), 0);
    sim_add(&b.drive[2], 0x1008, 0, 4, 20);
    assert_true(bench_run(&b, 10) > 0);
    assert_int_equal(gc_sdo_status(&b.c, 3, &msg), GC_SDO_EPROTO);
    assert_non_null(strstr(msg, "segmented upload"));
    /* an upload answer to a write */
    gc_sdo_clear(&b.c, 3);
    assert_int_equal(gc_sdo_write(&b.c, 3, 0x6060, 0, 1, 8, err, sizeof err), 0);
    assert_int_equal(gc_sdo_poll(&b.c, 0), 1);
    const gc_can_frame wrong = sdo_resp(3, 0x4F, 0x6060, 0, 8);
    assert_int_equal(gc_sdo_rx(&b.c, &wrong, 0), 1);
    assert_int_equal(gc_sdo_status(&b.c, 3, &msg), GC_SDO_EPROTO);
    assert_non_null(strstr(msg, "expected the download response 0x60, got command 0x4F"));
    /* an answer for another object is stray: the request keeps waiting */
    gc_sdo_clear(&b.c, 3);
    while (gc_can_fake_take(&b.fk, &(gc_can_frame){0}))
        ;
    assert_int_equal(gc_sdo_write(&b.c, 3, 0x6060, 0, 1, 8, err, sizeof err), 0);
    assert_int_equal(gc_sdo_poll(&b.c, 0), 1);
    const uint64_t stray0 = b.c.stray;
    const gc_can_frame other = sdo_resp(3, 0x60, 0x1017, 0, 0);
    assert_int_equal(gc_sdo_rx(&b.c, &other, 0), 1);
    assert_int_equal(b.c.stray, stray0 + 1);
    assert_int_equal(gc_sdo_status(&b.c, 3, NULL), GC_SDO_BUSY);
}

static void test_sdo_queue_limits_and_args(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 1, 16, 100);
    char err[256] = "";
    for (int i = 0; i < GC_SDO_QUEUE; i++)
        assert_int_equal(gc_sdo_write(&b.c, 1, 0x2000, (uint8_t)i, 1, 0, err, sizeof err), 0);
    assert_int_equal(gc_sdo_write(&b.c, 1, 0x2000, 0, 1, 0, err, sizeof err), -ENOSPC);
    assert_non_null(strstr(err, "queue full"));
    assert_int_equal(gc_sdo_write(&b.c, 9, 0x2000, 0, 1, 0, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "node 9"));
    gc_sdo_clear(&b.c, 1);
    assert_int_equal(gc_sdo_write(&b.c, 1, 0x2000, 0, 3, 0, err, sizeof err), -EINVAL);
    assert_int_equal(gc_sdo_status(&b.c, 9, NULL), -EINVAL);
    gc_sdo_client c;
    const uint8_t ids[1] = {1};
    assert_int_equal(gc_sdo_init(&c, &b.fk.tp, ids, 1, 0, err, sizeof err), -EINVAL);
    assert_int_equal(gc_sdo_init(&c, NULL, ids, 1, 100, err, sizeof err), -EINVAL);
    assert_int_equal(gc_sdo_init(&c, &b.fk.tp, ids, 0, 100, err, sizeof err), -EINVAL);
}

/* A request the transport dropped goes out again at the next poll; its timeout runs from that send. */
static void test_sdo_dropped_request_is_resent(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 1, 1, 100);
    char err[256] = "";
    gc_can_frame filler;
    gc_co_sync(&filler);
    assert_int_equal(gc_can_send(&b.fk.tp, &filler), 0); /* the 1-frame ring is full */
    assert_int_equal(gc_sdo_write(&b.c, 1, 0x6060, 0, 1, 8, err, sizeof err), 0);
    assert_int_equal(gc_sdo_poll(&b.c, 0), 1);
    assert_int_equal(b.fk.tp.counters.tx_dropped, 1);
    assert_int_equal(b.c.node[0].in_flight, 0);
    gc_can_frame f;
    assert_int_equal(gc_can_fake_take(&b.fk, &f), 1);
    assert_int_equal(f.id, 0x080);
    assert_int_equal(gc_sdo_poll(&b.c, 150000), 1); /* sent now, long after the queueing */
    assert_int_equal(b.c.node[0].in_flight, 1);
    assert_int_equal(gc_sdo_poll(&b.c, 200000), 1); /* 50 ms after the send: no timeout */
    bench_pump(&b);
    assert_int_equal(bench_cycle(&b, 202000), 0);
    assert_int_equal(gc_sdo_result(&b.c, err, sizeof err), 0);
    /* any other send failure stops the node with the transport's message */
    b.fk.send_errno = ENETDOWN;
    assert_int_equal(gc_sdo_write(&b.c, 1, 0x6060, 0, 1, 8, err, sizeof err), 0);
    assert_int_equal(gc_sdo_poll(&b.c, 300000), 0);
    const char *msg;
    assert_int_equal(gc_sdo_status(&b.c, 1, &msg), -ENETDOWN);
    assert_non_null(strstr(msg, "Network is down"));
}

static void test_interp_period(void **state)
{
    (void)state;
    uint8_t m;
    int8_t e;
    const struct {
        uint32_t us;
        uint8_t m;
        int8_t e;
    } c[] = {{2000, 2, -3}, {1000, 1, -3}, {4000, 4, -3}, {250, 25, -5}, {2500, 25, -4},
             {1, 1, -6},    {1000000, 1, 0}, {255000, 255, -3}, {100000, 1, -1}};
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        assert_int_equal(gc_co_interp_period(c[i].us, &m, &e), 0);
        assert_int_equal(m, c[i].m);
        assert_int_equal(e, c[i].e);
    }
    assert_int_equal(gc_co_interp_period(0, &m, &e), -EINVAL);
    assert_int_equal(gc_co_interp_period(256000001u, &m, &e), -EINVAL);
}

/* The start-up sequence of one node, request by request, as the drive saw it. */
static void check_startup_log(const sim_drive *d, int with_1006, uint16_t hb_ms)
{
    const sdo_log want[] = {
        {0x2F, 0x6060, 0, 8},       {0x2F, 0x60C2, 1, 2},    {0x2F, 0x60C2, 2, 0xFD}, {0x23, 0x1006, 0, 2000},
        {0x2B, 0x1017, 0, hb_ms},   {0x40, 0x1600, 0, 0},    {0x40, 0x1600, 1, 0},    {0x40, 0x1600, 2, 0},
        {0x40, 0x1400, 1, 0},       {0x40, 0x1400, 2, 0},    {0x40, 0x1A00, 0, 0},    {0x40, 0x1A00, 1, 0},
        {0x40, 0x1A00, 2, 0},       {0x40, 0x1800, 1, 0},    {0x40, 0x1800, 2, 0},
    };
    int k = 0;
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
        if (want[i].index == 0x1006 && !with_1006)
            continue;
        assert_true(k < d->log_n);
        assert_int_equal(d->log[k].cmd, want[i].cmd);
        assert_int_equal(d->log[k].index, want[i].index);
        assert_int_equal(d->log[k].sub, want[i].sub);
        assert_int_equal(d->log[k].data, want[i].data);
        k++;
    }
    assert_int_equal(k, d->log_n);
}

static void test_csp_startup_six_nodes(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 6, 64, 100);
    char err[256] = "";
    const gc_co_csp_params p = {.sync_period_us = 2000, .heartbeat_ms = 50, .write_sync_period = 0};
    for (uint8_t id = 1; id <= 6; id++)
        assert_int_equal(gc_co_csp_startup(&b.c, id, &p, err, sizeof err), 0);
    for (int i = 0; i < 6; i++)
        assert_int_equal(b.c.node[i].count, GC_CO_CSP_STARTUP_REQUESTS);
    const int cycles = bench_run(&b, 100);
    assert_true(cycles > 0);
    assert_true(cycles <= GC_CO_CSP_STARTUP_REQUESTS + 2); /* nodes in parallel, one request per cycle */
    assert_int_equal(gc_sdo_result(&b.c, err, sizeof err), 0);
    for (int i = 0; i < 6; i++) {
        const sim_drive *d = &b.drive[i];
        assert_int_equal(gc_sdo_status(&b.c, (uint8_t)(i + 1), NULL), GC_SDO_IDLE);
        assert_int_equal(b.c.node[i].completed, GC_CO_CSP_STARTUP_REQUESTS);
        assert_int_equal(sim_find((sim_drive *)d, 0x6060, 0)->value, 8);
        assert_int_equal(sim_find((sim_drive *)d, 0x60C2, 1)->value, 2);
        assert_int_equal(sim_find((sim_drive *)d, 0x60C2, 2)->value, 0xFD); /* -3 */
        assert_int_equal(sim_find((sim_drive *)d, 0x1017, 0)->value, 50);
        check_startup_log(d, 0, 50);
    }
    assert_int_equal(b.c.stray, 0);
    /* then NMT start for all: the drives go operational */
    gc_can_frame f;
    assert_int_equal(gc_co_nmt(&f, GC_CO_NMT_START, 0), 0);
    assert_int_equal(gc_can_send(&b.fk.tp, &f), 0);
    bench_pump(&b);
    assert_int_equal(b.other_frames, 1);
    assert_bytes(&b.other[0], 0x000, 2, (const uint8_t[]){0x01, 0x00});
}

/* write_limits: the drive's own stroke (0x607D, signed 32 bit, here negative counts too) and following
 * window (0x6065) go right after the heartbeat, as 4-byte expedited downloads (0x23). */
static void test_csp_startup_writes_drive_limits(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 6, 64, 100);
    char err[256] = "";
    const gc_co_csp_params p = {2000, 100, 0, 1, -227000, 634000, 20000};
    for (uint8_t id = 1; id <= 6; id++)
        assert_int_equal(gc_co_csp_startup(&b.c, id, &p, err, sizeof err), 0);
    assert_int_equal(b.c.node[0].count, GC_CO_CSP_STARTUP_REQUESTS + 3);
    assert_true(bench_run(&b, 100) > 0);
    assert_int_equal(gc_sdo_result(&b.c, err, sizeof err), 0);
    for (int i = 0; i < 6; i++) {
        sim_drive *d = &b.drive[i];
        assert_int_equal((int32_t)sim_find(d, 0x607D, 1)->value, -227000);
        assert_int_equal(sim_find(d, 0x607D, 2)->value, 634000);
        assert_int_equal(sim_find(d, 0x6065, 0)->value, 20000);
        assert_int_equal(d->log[3].cmd, 0x2B); /* 0x1017 */
        assert_int_equal(d->log[4].cmd, 0x23);
        assert_int_equal(d->log[4].index, 0x607D);
        assert_int_equal(d->log[4].sub, 1);
        assert_int_equal(d->log[4].data, (uint32_t)-227000);
        assert_int_equal(d->log[5].index, 0x607D);
        assert_int_equal(d->log[5].sub, 2);
        assert_int_equal(d->log[6].index, 0x6065);
        assert_int_equal(d->log[6].data, 20000);
        assert_int_equal(d->log[7].index, 0x1600); /* then the mapping checks as without limits */
    }
    /* inconsistent limits are refused before anything is queued */
    const gc_co_csp_params bad = {2000, 100, 0, 1, 634000, 634000, 20000};
    gc_sdo_clear(&b.c, 1);
    assert_int_equal(gc_co_csp_startup(&b.c, 1, &bad, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "position limits"));
    const gc_co_csp_params no_window = {2000, 100, 0, 1, 0, 634000, 0};
    assert_int_equal(gc_co_csp_startup(&b.c, 1, &no_window, err, sizeof err), -EINVAL);
    assert_int_equal(b.c.node[0].count, 0);
}

static void test_csp_startup_with_sync_period_and_bad_mapping(void **state)
{
    (void)state;
    bench b;
    bench_init(&b, 6, 64, 100);
    char err[256] = "";
    const gc_co_csp_params p = {.sync_period_us = 2000, .heartbeat_ms = 100, .write_sync_period = 1};
    sim_find(&b.drive[4], 0x1800, 2)->value = 0xFF; /* node 5's TPDO1 is event-driven */
    for (uint8_t id = 1; id <= 6; id++)
        assert_int_equal(gc_co_csp_startup(&b.c, id, &p, err, sizeof err), 0);
    assert_true(bench_run(&b, 100) > 0);
    assert_int_equal(gc_sdo_result(&b.c, err, sizeof err), GC_SDO_EMISMATCH);
    assert_non_null(strstr(err, "node 5"));
    assert_non_null(strstr(err, "0x1800:02"));
    assert_non_null(strstr(err, "transmission type"));
    assert_non_null(strstr(err, "is 0x000000FF, expected 0x00000001"));
    for (int i = 0; i < 6; i++) {
        if (i == 4)
            continue;
        assert_int_equal(gc_sdo_status(&b.c, (uint8_t)(i + 1), NULL), GC_SDO_IDLE);
        assert_int_equal(sim_find(&b.drive[i], 0x1006, 0)->value, 2000);
        check_startup_log(&b.drive[i], 1, 100);
    }
    /* a sync period with no exact interpolation period is refused */
    const gc_co_csp_params bad = {.sync_period_us = 0, .heartbeat_ms = 100};
    assert_int_equal(gc_co_csp_startup(&b.c, 1, &bad, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "interpolation period"));
    assert_int_equal(gc_co_csp_startup(&b.c, 9, &p, err, sizeof err), -EINVAL);
}

static void test_send_cycle_sync_first(void **state)
{
    (void)state;
    gc_can_fake fk;
    assert_int_equal(gc_can_fake_init(&fk, 16, 4, NULL, 0), 0);
    const uint8_t ids[6] = {1, 2, 3, 4, 5, 6};
    const uint16_t cw[6] = {0x0F, 0x0F, 0x0F, 0x07, 0x06, 0x00};
    const int32_t tgt[6] = {100, -100, 0, 203500, -1, INT32_MAX};
    assert_int_equal(gc_co_send_cycle(&fk.tp, ids, 6, cw, tgt), 0);
    gc_can_frame f;
    assert_int_equal(gc_can_fake_take(&fk, &f), 1);
    assert_bytes(&f, 0x080, 0, NULL);
    for (int i = 0; i < 6; i++) {
        assert_int_equal(gc_can_fake_take(&fk, &f), 1);
        gc_can_frame want;
        assert_int_equal(gc_co_rpdo1(&want, ids[i], cw[i], tgt[i]), 0);
        assert_bytes(&f, (uint16_t)(0x201 + i), 6, want.data);
    }
    assert_int_equal(gc_can_fake_take(&fk, &f), 0);
    /* a queue with room for 4 frames: SYNC + 3 RPDOs go, 3 are dropped and counted */
    assert_int_equal(gc_can_fake_init(&fk, 4, 4, NULL, 0), 0);
    assert_int_equal(gc_co_send_cycle(&fk.tp, ids, 6, cw, tgt), 3);
    assert_int_equal(fk.tp.counters.tx_dropped, 3);
    fk.send_errno = ENETDOWN;
    assert_int_equal(gc_co_send_cycle(&fk.tp, ids, 6, cw, tgt), -ENETDOWN);
    assert_int_equal(fk.tp.counters.tx_errors, 7);
}

/* ---- bus load ---- */

static void test_frame_bits(void **state)
{
    (void)state;
    assert_int_equal(gc_co_frame_bits(8), 111);
    assert_int_equal(gc_co_frame_bits_worst(8), 135);
    assert_int_equal(gc_co_frame_bits(0), 47);
    assert_int_equal(gc_co_frame_bits_worst(0), 55);
    assert_int_equal(gc_co_frame_bits(6), 95);
    assert_int_equal(gc_co_frame_bits_worst(6), 115);
    assert_int_equal(gc_co_frame_bits(1), 55);
    assert_int_equal(gc_co_frame_bits_worst(1), 65);
}

static gc_co_busload load(double hz, int rpdo, int tpdo, double hb_ms)
{
    const gc_co_busload_cfg cfg = {.bitrate_bps = 1e6,
                                   .cycle_hz = hz,
                                   .nodes = 6,
                                   .sync = 1,
                                   .rpdo_bytes = rpdo,
                                   .tpdo_bytes = tpdo,
                                   .heartbeat_ms = hb_ms};
    gc_co_busload out;
    char err[160];
    assert_int_equal(gc_co_busload_compute(&cfg, &out, err, sizeof err), 0);
    print_message("# %4.0f Hz, RPDO %d B, TPDO %d B, heartbeat %g ms: %.2f %% nominal, %.2f %% worst\n", hz, rpdo,
                  tpdo, hb_ms, out.nominal_pct, out.worst_pct);
    return out;
}

static void test_busload_reference_figures(void **state)
{
    (void)state;
    /* REFERENCE 7: SYNC + 6 RPDO (8 B) at 500 Hz, 1 Mbit/s: 35.6 % / 43.2 % */
    gc_co_busload l = load(500, 8, 0, 0);
    assert_true(fabs(l.nominal_pct - 35.6) < 0.1);
    assert_true(fabs(l.worst_pct - 43.2) < 0.1);
    assert_true(fabs(l.cycle_bits_nominal - 713) < 1e-9);
    assert_true(fabs(l.cycle_bits_worst - 865) < 1e-9);
    /* REFERENCE 7: with 6 TPDO (6 B) feedback 59.4 % / 71.8 %: these figures are 6-byte RPDOs
     * (47 + 12 x 95 = 1187 bits and 55 + 12 x 115 = 1435 bits per 2 ms cycle) */
    l = load(500, 6, 6, 0);
    assert_true(fabs(l.nominal_pct - 59.4) < 0.1);
    assert_true(fabs(l.worst_pct - 71.8) < 0.1);
    /* with 8-byte RPDOs and 6-byte TPDOs: 1283 / 1555 bits per cycle */
    l = load(500, 8, 6, 0);
    assert_true(fabs(l.nominal_pct - 64.15) < 1e-9);
    assert_true(fabs(l.worst_pct - 77.75) < 1e-9);
    /* our RPDO1 is 6 bytes: SYNC + 6 RPDO(6 B), no feedback */
    l = load(500, 6, 0, 0);
    assert_true(fabs(l.nominal_pct - 30.85) < 1e-9);
    assert_true(fabs(l.worst_pct - 37.25) < 1e-9);
    /* 1 kHz with feedback does not fit one bus, even nominally, for either RPDO length */
    assert_true(load(1000, 6, 6, 0).nominal_pct > 100.0);
    assert_true(load(1000, 8, 6, 0).nominal_pct > 100.0);
    /* heartbeats at 100 ms add 6 x 10 x 55 bit/s nominal, 6 x 10 x 65 worst */
    const gc_co_busload h = load(500, 6, 6, 100);
    assert_true(fabs(h.nominal_pct - (59.35 + 0.33)) < 1e-9);
    assert_true(fabs(h.worst_pct - (71.75 + 0.39)) < 1e-9);
}

static void test_busload_errors(void **state)
{
    (void)state;
    gc_co_busload out;
    char err[160] = "";
    gc_co_busload_cfg cfg = {.bitrate_bps = 0, .cycle_hz = 500, .nodes = 6, .sync = 1, .rpdo_bytes = 6};
    assert_int_equal(gc_co_busload_compute(&cfg, &out, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "bit rate"));
    cfg.bitrate_bps = 1e6;
    cfg.rpdo_bytes = 9;
    assert_int_equal(gc_co_busload_compute(&cfg, &out, err, sizeof err), -EINVAL);
    cfg.rpdo_bytes = 6;
    cfg.heartbeat_ms = NAN;
    assert_int_equal(gc_co_busload_compute(&cfg, &out, err, sizeof err), -EINVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_nmt_bytes),
        cmocka_unit_test(test_sync_bytes),
        cmocka_unit_test(test_rpdo1_bytes_little_endian),
        cmocka_unit_test(test_sdo_request_bytes),
        cmocka_unit_test(test_classify),
        cmocka_unit_test(test_tpdo1_decode),
        cmocka_unit_test(test_emcy_decode),
        cmocka_unit_test(test_heartbeat_decode),
        cmocka_unit_test(test_heartbeat_consumer),
        cmocka_unit_test(test_sdo_ack_path),
        cmocka_unit_test(test_sdo_upload_path),
        cmocka_unit_test(test_sdo_abort_path),
        cmocka_unit_test(test_sdo_timeout_path),
        cmocka_unit_test(test_sdo_mismatch_and_protocol_errors),
        cmocka_unit_test(test_sdo_queue_limits_and_args),
        cmocka_unit_test(test_sdo_dropped_request_is_resent),
        cmocka_unit_test(test_interp_period),
        cmocka_unit_test(test_csp_startup_six_nodes),
        cmocka_unit_test(test_csp_startup_writes_drive_limits),
        cmocka_unit_test(test_csp_startup_with_sync_period_and_bad_mapping),
        cmocka_unit_test(test_send_cycle_sync_first),
        cmocka_unit_test(test_frame_bits),
        cmocka_unit_test(test_busload_reference_figures),
        cmocka_unit_test(test_busload_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
