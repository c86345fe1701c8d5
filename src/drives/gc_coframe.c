#include "drives/gc_coframe.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "util/gc_err.h"

/* ---- little-endian helpers ---- */

static void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)((v >> (8 * i)) & 0xFFu);
}

static uint16_t get_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static int node_ok(uint8_t node)
{
    return node >= 1 && node <= 127;
}

static void frame_init(gc_can_frame *f, uint16_t id, uint8_t dlc)
{
    memset(f, 0, sizeof *f);
    f->id = id;
    f->dlc = dlc;
}

/* ---- classification ---- */

gc_co_kind gc_co_classify(const gc_can_frame *f, uint8_t *node)
{
    gc_co_kind k = GC_CO_OTHER;
    uint8_t n = 0;
    if (!(f->flags & (GC_CAN_FLAG_ERR | GC_CAN_FLAG_RTR))) {
        const unsigned id = f->id, fn = id & 0x780u, nid = id & 0x7Fu;
        if (id == GC_CO_COB_NMT) {
            k = GC_CO_NMT;
        } else if (id == GC_CO_COB_SYNC) {
            k = GC_CO_SYNC;
        } else if (nid != 0) {
            n = (uint8_t)nid;
            switch (fn) {
            case GC_CO_COB_EMCY: k = GC_CO_EMCY; break;
            case GC_CO_COB_TPDO1: k = GC_CO_TPDO1; break;
            case GC_CO_COB_RPDO1: k = GC_CO_RPDO1; break;
            case GC_CO_COB_SDO_RESP: k = GC_CO_SDO_RESPONSE; break;
            case GC_CO_COB_SDO_REQ: k = GC_CO_SDO_REQUEST; break;
            case GC_CO_COB_HEARTBEAT: k = GC_CO_HEARTBEAT; break;
            default: n = 0; break;
            }
        }
    }
    if (node)
        *node = n;
    return k;
}

/* ---- encoding ---- */

int gc_co_nmt(gc_can_frame *f, uint8_t cmd, uint8_t node)
{
    if (cmd != GC_CO_NMT_START && cmd != GC_CO_NMT_STOP && cmd != GC_CO_NMT_PREOP && cmd != GC_CO_NMT_RESET_NODE &&
        cmd != GC_CO_NMT_RESET_COMM)
        return -EINVAL;
    if (node > 127)
        return -EINVAL;
    frame_init(f, GC_CO_COB_NMT, 2);
    f->data[0] = cmd;
    f->data[1] = node;
    return 0;
}

void gc_co_sync(gc_can_frame *f)
{
    frame_init(f, GC_CO_COB_SYNC, 0);
}

int gc_co_rpdo1(gc_can_frame *f, uint8_t node, uint16_t controlword, int32_t target_counts)
{
    if (!node_ok(node))
        return -EINVAL;
    frame_init(f, (uint16_t)(GC_CO_COB_RPDO1 + node), 6);
    put_u16(f->data, controlword);
    put_u32(f->data + 2, (uint32_t)target_counts); /* two's complement, as the drive reads an INTEGER32 */
    return 0;
}

/* ---- decoding ---- */

int gc_co_decode_tpdo1(const gc_can_frame *f, gc_co_tpdo1 *out)
{
    uint8_t node;
    if (gc_co_classify(f, &node) != GC_CO_TPDO1 || f->dlc != 6)
        return -EBADMSG;
    out->node = node;
    out->statusword = get_u16(f->data);
    const uint32_t u = get_u32(f->data + 2);
    int32_t s;
    memcpy(&s, &u, sizeof s); /* INTEGER32, two's complement */
    out->position_counts = s;
    return 0;
}

int gc_co_decode_emcy(const gc_can_frame *f, gc_co_emcy *out)
{
    uint8_t node;
    if (gc_co_classify(f, &node) != GC_CO_EMCY || f->dlc < 3)
        return -EBADMSG;
    uint8_t d[8] = {0};
    memcpy(d, f->data, f->dlc);
    out->node = node;
    out->code = get_u16(d);
    out->reg = d[2];
    memcpy(out->vendor, d + 3, 5);
    return 0;
}

const char *gc_co_emcy_text(uint16_t code)
{
    static const struct {
        uint16_t code;
        const char *text;
    } exact[] = {
        {0x0000, "error reset / no error"},
        {0x1000, "generic error"},
        {0x2300, "current, device output side"},
        {0x3200, "voltage inside the device"},
        {0x4200, "device temperature"},
        {0x8110, "CAN overrun (objects lost)"},
        {0x8120, "CAN in error passive mode"},
        {0x8130, "life guard or heartbeat error"},
        {0x8140, "CAN recovered from bus off"},
        {0x8250, "RPDO timeout"},
        {0x8611, "following error"},
    };
    for (size_t i = 0; i < sizeof exact / sizeof exact[0]; i++)
        if (exact[i].code == code)
            return exact[i].text;
    switch (code >> 8) {
    case 0x00: return "error reset (with data)";
    case 0x10: return "generic error (class)";
    case 0x21: return "current, device input side (class)";
    case 0x22: return "current inside the device (class)";
    case 0x23: return "current, device output side (class)";
    case 0x81: return "communication (class)";
    case 0x82: return "protocol error (class)";
    case 0x86: return "positioning controller (class)";
    case 0xF0: return "additional functions (class)";
    case 0xFF: return "device specific";
    default: break;
    }
    switch (code >> 12) {
    case 0x2: return "current (class)";
    case 0x3: return "voltage (class)";
    case 0x4: return "temperature (class)";
    case 0x5: return "device hardware (class)";
    case 0x6: return "device software (class)";
    case 0x7: return "additional modules (class)";
    case 0x8: return "monitoring (class)";
    case 0x9: return "external error (class)";
    default: return "unknown error code";
    }
}

int gc_co_decode_heartbeat(const gc_can_frame *f, uint8_t *node, uint8_t *state)
{
    uint8_t n;
    if (gc_co_classify(f, &n) != GC_CO_HEARTBEAT || f->dlc != 1)
        return -EBADMSG;
    if (node)
        *node = n;
    if (state)
        *state = f->data[0] & 0x7Fu; /* bit 7 is node guarding's toggle bit, 0 in heartbeats */
    return 0;
}

const char *gc_co_nmt_state_text(uint8_t state)
{
    switch (state) {
    case GC_CO_HB_BOOTUP: return "boot-up";
    case GC_CO_HB_STOPPED: return "stopped";
    case GC_CO_HB_OPERATIONAL: return "operational";
    case GC_CO_HB_PREOP: return "pre-operational";
    default: return "unknown";
    }
}

/* ---- heartbeat consumer ---- */

static int check_ids(const uint8_t *ids, int n, const char *who, char *err, size_t err_len)
{
    if (!ids || n < 1 || n > GC_CO_MAX_NODES)
        return gc_errf(err, err_len, "%s: %d nodes, must be 1..%d", who, n, GC_CO_MAX_NODES), -EINVAL;
    for (int i = 0; i < n; i++) {
        if (!node_ok(ids[i]))
            return gc_errf(err, err_len, "%s: node id %u must be 1..127", who, (unsigned)ids[i]), -EINVAL;
        for (int j = 0; j < i; j++)
            if (ids[j] == ids[i])
                return gc_errf(err, err_len, "%s: node id %u given twice", who, (unsigned)ids[i]), -EINVAL;
    }
    return 0;
}

int gc_co_hb_init(gc_co_hb *hb, const uint8_t *node_ids, int n, uint32_t timeout_ms, uint64_t start_us,
                  char *err, size_t err_len)
{
    memset(hb, 0, sizeof *hb);
    const int rc = check_ids(node_ids, n, "heartbeat consumer", err, err_len);
    if (rc)
        return rc;
    if (timeout_ms == 0)
        return gc_errf(err, err_len, "heartbeat consumer: timeout must be > 0 ms"), -EINVAL;
    hb->n = n;
    hb->timeout_us = (uint64_t)timeout_ms * 1000u;
    for (int i = 0; i < n; i++) {
        hb->node[i].id = node_ids[i];
        hb->node[i].last_us = start_us;
    }
    return 0;
}

int gc_co_hb_rx(gc_co_hb *hb, const gc_can_frame *f, uint64_t now_us)
{
    uint8_t node, state;
    if (gc_co_decode_heartbeat(f, &node, &state) != 0)
        return 0;
    for (int i = 0; i < hb->n; i++) {
        gc_co_hb_node *h = &hb->node[i];
        if (h->id != node)
            continue;
        h->state = state;
        h->seen = 1;
        h->timed_out = 0;
        h->last_us = now_us;
        if (state == GC_CO_HB_BOOTUP)
            h->bootups++;
        return 1;
    }
    return 0;
}

uint32_t gc_co_hb_check(gc_co_hb *hb, uint64_t now_us)
{
    uint32_t mask = 0;
    for (int i = 0; i < hb->n; i++) {
        gc_co_hb_node *h = &hb->node[i];
        if (now_us > h->last_us && now_us - h->last_us > hb->timeout_us) {
            if (!h->timed_out)
                h->timeouts++;
            h->timed_out = 1;
            mask |= 1u << i;
        }
    }
    return mask;
}

/* ---- SDO ---- */

#define SDO_ABORT_TIMEOUT 0x05040000u

const char *gc_sdo_abort_text(uint32_t code)
{
    static const struct {
        uint32_t code;
        const char *text;
    } t[] = {
        {0x05030000u, "toggle bit not alternated"},
        {0x05040000u, "SDO protocol timed out"},
        {0x05040001u, "client/server command specifier not valid or unknown"},
        {0x05040005u, "out of memory"},
        {0x06010000u, "unsupported access to an object"},
        {0x06010001u, "attempt to read a write-only object"},
        {0x06010002u, "attempt to write a read-only object"},
        {0x06020000u, "object does not exist in the object dictionary"},
        {0x06040041u, "object cannot be mapped to the PDO"},
        {0x06040042u, "the mapped objects would exceed the PDO length"},
        {0x06040043u, "general parameter incompatibility"},
        {0x06040047u, "general internal incompatibility in the device"},
        {0x06060000u, "access failed due to a hardware error"},
        {0x06070010u, "data type does not match, length of service parameter does not match"},
        {0x06070012u, "data type does not match, length of service parameter too high"},
        {0x06070013u, "data type does not match, length of service parameter too low"},
        {0x06090011u, "sub-index does not exist"},
        {0x06090030u, "invalid value for parameter"},
        {0x06090031u, "value of parameter written too high"},
        {0x06090032u, "value of parameter written too low"},
        {0x06090036u, "maximum value is less than minimum value"},
        {0x060A0023u, "resource not available: SDO connection"},
        {0x08000000u, "general error"},
        {0x08000020u, "data cannot be transferred or stored to the application"},
        {0x08000021u, "data cannot be transferred or stored to the application because of local control"},
        {0x08000022u, "data cannot be transferred or stored to the application in the present device state"},
        {0x08000023u, "object dictionary dynamic generation failed or no object dictionary is present"},
        {0x08000024u, "no data available"},
    };
    for (size_t i = 0; i < sizeof t / sizeof t[0]; i++)
        if (t[i].code == code)
            return t[i].text;
    return "unknown abort code";
}

int gc_sdo_encode_download(gc_can_frame *f, uint8_t node, uint16_t index, uint8_t sub, uint8_t size,
                           uint32_t value)
{
    uint8_t cmd;
    switch (size) {
    case 1: cmd = 0x2F; break;
    case 2: cmd = 0x2B; break;
    case 4: cmd = 0x23; break;
    default: return -EINVAL;
    }
    if (!node_ok(node))
        return -EINVAL;
    frame_init(f, (uint16_t)(GC_CO_COB_SDO_REQ + node), 8);
    f->data[0] = cmd;
    put_u16(f->data + 1, index);
    f->data[3] = sub;
    for (unsigned i = 0; i < size; i++)
        f->data[4 + i] = (uint8_t)((value >> (8 * i)) & 0xFFu);
    return 0;
}

int gc_sdo_encode_upload(gc_can_frame *f, uint8_t node, uint16_t index, uint8_t sub)
{
    if (!node_ok(node))
        return -EINVAL;
    frame_init(f, (uint16_t)(GC_CO_COB_SDO_REQ + node), 8);
    f->data[0] = 0x40;
    put_u16(f->data + 1, index);
    f->data[3] = sub;
    return 0;
}

int gc_sdo_encode_abort(gc_can_frame *f, uint8_t node, uint16_t index, uint8_t sub, uint32_t abort_code)
{
    if (!node_ok(node))
        return -EINVAL;
    frame_init(f, (uint16_t)(GC_CO_COB_SDO_REQ + node), 8);
    f->data[0] = 0x80;
    put_u16(f->data + 1, index);
    f->data[3] = sub;
    put_u32(f->data + 4, abort_code);
    return 0;
}

gc_sdo_node *gc_sdo_find(gc_sdo_client *c, uint8_t node)
{
    for (int i = 0; i < c->n; i++)
        if (c->node[i].id == node)
            return &c->node[i];
    return NULL;
}

int gc_sdo_init(gc_sdo_client *c, gc_can_transport *tp, const uint8_t *node_ids, int n, uint32_t timeout_ms,
                char *err, size_t err_len)
{
    memset(c, 0, sizeof *c);
    const int rc = check_ids(node_ids, n, "SDO client", err, err_len);
    if (rc)
        return rc;
    if (!tp)
        return gc_errf(err, err_len, "SDO client: no transport"), -EINVAL;
    if (timeout_ms == 0)
        return gc_errf(err, err_len, "SDO client: timeout must be > 0 ms"), -EINVAL;
    c->tp = tp;
    c->timeout_us = (uint64_t)timeout_ms * 1000u;
    c->n = n;
    for (int i = 0; i < n; i++)
        c->node[i].id = node_ids[i];
    return 0;
}

static const char *op_name(uint8_t op)
{
    return op == GC_SDO_WRITE ? "write" : op == GC_SDO_READ ? "read" : "verify";
}

int gc_sdo_queue(gc_sdo_client *c, uint8_t node, const gc_sdo_req *r, char *err, size_t err_len)
{
    gc_sdo_node *s = gc_sdo_find(c, node);
    if (!s)
        return gc_errf(err, err_len, "SDO: node %u is not one of the client's nodes", (unsigned)node), -EINVAL;
    if (r->op > GC_SDO_VERIFY || (r->op == GC_SDO_WRITE && r->size != 1 && r->size != 2 && r->size != 4))
        return gc_errf(err, err_len, "SDO: node %u: %s 0x%04X:%02X: bad operation %u / size %u bytes (1, 2 or 4)",
                       (unsigned)node, op_name(r->op), (unsigned)r->index, (unsigned)r->sub, (unsigned)r->op,
                       (unsigned)r->size),
               -EINVAL;
    if (s->error)
        return gc_errf(err, err_len, "SDO: node %u is in error (%s); clear it first", (unsigned)node, s->msg),
               -EBUSY;
    if (s->count >= GC_SDO_QUEUE)
        return gc_errf(err, err_len, "SDO: node %u: queue full (%d requests)", (unsigned)node, GC_SDO_QUEUE),
               -ENOSPC;
    s->q[(s->head + s->count) % GC_SDO_QUEUE] = *r;
    s->count++;
    return 0;
}

int gc_sdo_write(gc_sdo_client *c, uint8_t node, uint16_t index, uint8_t sub, uint8_t size, uint32_t value,
                 char *err, size_t err_len)
{
    const gc_sdo_req r = {.op = GC_SDO_WRITE, .size = size, .index = index, .sub = sub, .value = value};
    return gc_sdo_queue(c, node, &r, err, err_len);
}

int gc_sdo_read(gc_sdo_client *c, uint8_t node, uint16_t index, uint8_t sub, uint32_t *dest, char *err,
                size_t err_len)
{
    const gc_sdo_req r = {.op = GC_SDO_READ, .index = index, .sub = sub, .dest = dest};
    return gc_sdo_queue(c, node, &r, err, err_len);
}

int gc_sdo_verify(gc_sdo_client *c, uint8_t node, uint16_t index, uint8_t sub, uint32_t expected, uint32_t mask,
                  char *err, size_t err_len)
{
    const gc_sdo_req r = {.op = GC_SDO_VERIFY, .index = index, .sub = sub, .value = expected, .mask = mask};
    return gc_sdo_queue(c, node, &r, err, err_len);
}

/* "node 3: SDO write 0x6060:00 (modes of operation)" */
static int req_name(char *buf, size_t len, const gc_sdo_node *s, const gc_sdo_req *r)
{
    return snprintf(buf, len, "node %u: SDO %s 0x%04X:%02X%s%s%s", (unsigned)s->id, op_name(r->op),
                    (unsigned)r->index, (unsigned)r->sub, r->what ? " (" : "", r->what ? r->what : "",
                    r->what ? ")" : "");
}

static void node_fail(gc_sdo_node *s, int code, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* Stops the node in error: "<request>: <cause>"; the rest of its sequence is discarded. */
static void node_fail(gc_sdo_node *s, int code, const char *fmt, ...)
{
    size_t k = (size_t)req_name(s->msg, sizeof s->msg, s, &s->q[s->head]);
    if (k + 2 < sizeof s->msg) {
        memcpy(s->msg + k, ": ", 3);
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(s->msg + k + 2, sizeof s->msg - k - 2, fmt, ap);
        va_end(ap);
    }
    s->error = code;
    s->in_flight = 0;
    s->head = 0;
    s->count = 0;
}

static void node_done(gc_sdo_node *s)
{
    s->head = (s->head + 1) % GC_SDO_QUEUE;
    s->count--;
    s->in_flight = 0;
    s->completed++;
}

int gc_sdo_poll(gc_sdo_client *c, uint64_t now_us)
{
    int busy = 0;
    for (int i = 0; i < c->n; i++) {
        gc_sdo_node *s = &c->node[i];
        if (s->error || s->count == 0)
            continue;
        const gc_sdo_req *r = &s->q[s->head];
        if (s->in_flight) {
            if (now_us > s->sent_us && now_us - s->sent_us > c->timeout_us) {
                gc_can_frame ab;
                if (gc_sdo_encode_abort(&ab, s->id, r->index, r->sub, SDO_ABORT_TIMEOUT) == 0)
                    (void)gc_can_send(c->tp, &ab); /* best effort: tell the drive we gave up */
                s->abort_code = SDO_ABORT_TIMEOUT;
                node_fail(s, GC_SDO_ETIMEOUT, "timed out: no response within %u ms",
                          (unsigned)(c->timeout_us / 1000u));
                continue;
            }
            busy++;
            continue;
        }
        gc_can_frame f;
        const int enc = r->op == GC_SDO_WRITE ? gc_sdo_encode_download(&f, s->id, r->index, r->sub, r->size, r->value)
                                              : gc_sdo_encode_upload(&f, s->id, r->index, r->sub);
        if (enc != 0) {
            node_fail(s, -EINVAL, "cannot encode the request");
            continue;
        }
        const int rc = gc_can_send(c->tp, &f);
        if (rc == 0) {
            s->in_flight = 1;
            s->sent_us = now_us;
        } else if (rc != GC_CAN_DROPPED) {
            node_fail(s, rc, "send failed: %s", gc_can_last_error(c->tp));
            continue;
        }
        busy++; /* dropped: sent again at the next poll */
    }
    return busy;
}

int gc_sdo_rx(gc_sdo_client *c, const gc_can_frame *f, uint64_t now_us)
{
    (void)now_us;
    uint8_t node;
    if (gc_co_classify(f, &node) != GC_CO_SDO_RESPONSE)
        return 0;
    gc_sdo_node *s = gc_sdo_find(c, node);
    if (!s)
        return 0;
    if (!s->in_flight || s->error || s->count == 0 || f->dlc < 4) {
        c->stray++;
        return 1;
    }
    gc_sdo_req *r = &s->q[s->head];
    uint8_t d[8] = {0};
    memcpy(d, f->data, f->dlc);
    const uint8_t cmd = d[0];
    const uint16_t index = get_u16(d + 1);
    const uint8_t sub = d[3];
    if (index != r->index || sub != r->sub) {
        c->stray++; /* a late answer to an earlier request: the current one keeps waiting */
        return 1;
    }
    if (cmd == 0x80) {
        const uint32_t code = get_u32(d + 4);
        s->abort_code = code;
        node_fail(s, GC_SDO_EABORT, "aborted by the drive with 0x%08X (%s)", (unsigned)code,
                  gc_sdo_abort_text(code));
        return 1;
    }
    if (r->op == GC_SDO_WRITE) {
        if (cmd != 0x60) {
            node_fail(s, GC_SDO_EPROTO, "expected the download response 0x60, got command 0x%02X", (unsigned)cmd);
            return 1;
        }
        node_done(s);
        return 1;
    }
    /* upload: initiate response 010x nnes */
    if ((cmd & 0xE0u) != 0x40u) {
        node_fail(s, GC_SDO_EPROTO, "expected an upload response 0x4x, got command 0x%02X", (unsigned)cmd);
        return 1;
    }
    if (!(cmd & 0x02u)) {
        node_fail(s, GC_SDO_EPROTO, "segmented upload (command 0x%02X, %u bytes) is not supported", (unsigned)cmd,
                  (unsigned)get_u32(d + 4));
        return 1;
    }
    const unsigned size = (cmd & 0x01u) ? 4u - ((cmd >> 2) & 3u) : 4u;
    if (f->dlc < 4 + size) {
        node_fail(s, GC_SDO_EPROTO, "upload response of %u bytes in a frame of DLC %u", size, (unsigned)f->dlc);
        return 1;
    }
    uint32_t v = 0;
    for (unsigned i = 0; i < size; i++)
        v |= (uint32_t)d[4 + i] << (8 * i);
    if (r->op == GC_SDO_VERIFY && (v & r->mask) != (r->value & r->mask)) {
        node_fail(s, GC_SDO_EMISMATCH, "is 0x%08X, expected 0x%08X", (unsigned)v, (unsigned)r->value);
        return 1;
    }
    if (r->op == GC_SDO_READ && r->dest)
        *r->dest = v;
    node_done(s);
    return 1;
}

int gc_sdo_status(const gc_sdo_client *c, uint8_t node, const char **msg)
{
    for (int i = 0; i < c->n; i++) {
        const gc_sdo_node *s = &c->node[i];
        if (s->id != node)
            continue;
        if (msg)
            *msg = s->msg;
        if (s->error)
            return s->error;
        return s->count ? GC_SDO_BUSY : GC_SDO_IDLE;
    }
    if (msg)
        *msg = "";
    return -EINVAL;
}

int gc_sdo_result(const gc_sdo_client *c, char *err, size_t err_len)
{
    int busy = 0;
    for (int i = 0; i < c->n; i++) {
        const gc_sdo_node *s = &c->node[i];
        if (s->error) {
            gc_errf(err, err_len, "%s", s->msg);
            return s->error;
        }
        busy |= s->count != 0;
    }
    return busy;
}

void gc_sdo_clear(gc_sdo_client *c, uint8_t node)
{
    gc_sdo_node *s = gc_sdo_find(c, node);
    if (!s)
        return;
    s->head = s->count = 0;
    s->in_flight = 0;
    s->error = 0;
    s->abort_code = 0;
    s->msg[0] = '\0';
}

/* ---- cyclic frames ---- */

int gc_co_send_cycle(gc_can_transport *tp, const uint8_t *node_ids, int n, const uint16_t *controlword,
                     const int32_t *target_counts)
{
    int dropped = 0, first_err = 0;
    gc_can_frame f;
    gc_co_sync(&f);
    int rc = gc_can_send(tp, &f); /* SYNC first: these RPDOs take effect at the next SYNC */
    for (int i = 0;; i++) {
        if (rc == GC_CAN_DROPPED)
            dropped++;
        else if (rc < 0 && !first_err)
            first_err = rc;
        if (i >= n)
            break;
        rc = gc_co_rpdo1(&f, node_ids[i], controlword[i], target_counts[i]);
        if (rc == 0)
            rc = gc_can_send(tp, &f);
    }
    return first_err ? first_err : dropped;
}

/* ---- bus load ---- */

unsigned gc_co_frame_bits(unsigned n_bytes)
{
    return 47u + 8u * n_bytes;
}

unsigned gc_co_frame_bits_worst(unsigned n_bytes)
{
    return gc_co_frame_bits(n_bytes) + (34u + 8u * n_bytes - 1u) / 4u;
}

int gc_co_busload_compute(const gc_co_busload_cfg *cfg, gc_co_busload *out, char *err, size_t err_len)
{
    memset(out, 0, sizeof *out);
    if (!(cfg->bitrate_bps > 0.0) || !isfinite(cfg->bitrate_bps) || !(cfg->cycle_hz > 0.0) ||
        !isfinite(cfg->cycle_hz))
        return gc_errf(err, err_len, "bus load: bit rate %g bit/s and cycle rate %g Hz must be positive",
                       cfg->bitrate_bps, cfg->cycle_hz),
               -EINVAL;
    if (cfg->nodes < 0 || cfg->rpdo_bytes < 0 || cfg->rpdo_bytes > 8 || cfg->tpdo_bytes < 0 || cfg->tpdo_bytes > 8 ||
        !(cfg->heartbeat_ms >= 0.0))
        return gc_errf(err, err_len,
                       "bus load: %d nodes, RPDO %d B, TPDO %d B (0..8), heartbeat %g ms (>= 0) out of range",
                       cfg->nodes, cfg->rpdo_bytes, cfg->tpdo_bytes, cfg->heartbeat_ms),
               -EINVAL;
    double nom = 0.0, worst = 0.0; /* bits per cycle */
    if (cfg->sync) {
        nom += gc_co_frame_bits(0);
        worst += gc_co_frame_bits_worst(0);
    }
    if (cfg->rpdo_bytes > 0) {
        nom += cfg->nodes * (double)gc_co_frame_bits((unsigned)cfg->rpdo_bytes);
        worst += cfg->nodes * (double)gc_co_frame_bits_worst((unsigned)cfg->rpdo_bytes);
    }
    if (cfg->tpdo_bytes > 0) {
        nom += cfg->nodes * (double)gc_co_frame_bits((unsigned)cfg->tpdo_bytes);
        worst += cfg->nodes * (double)gc_co_frame_bits_worst((unsigned)cfg->tpdo_bytes);
    }
    out->cycle_bits_nominal = nom;
    out->cycle_bits_worst = worst;
    out->nominal_bits_s = nom * cfg->cycle_hz;
    out->worst_bits_s = worst * cfg->cycle_hz;
    if (cfg->heartbeat_ms > 0.0) {
        const double hb_hz = 1000.0 / cfg->heartbeat_ms;
        out->nominal_bits_s += cfg->nodes * hb_hz * gc_co_frame_bits(1);
        out->worst_bits_s += cfg->nodes * hb_hz * gc_co_frame_bits_worst(1);
    }
    out->nominal_pct = 100.0 * out->nominal_bits_s / cfg->bitrate_bps;
    out->worst_pct = 100.0 * out->worst_bits_s / cfg->bitrate_bps;
    return 0;
}
