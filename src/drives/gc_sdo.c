/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_sdo: the expedited SDO client, request queues and response checks (see gc_sdo.h). */
#include "drives/gc_sdo.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "util/gc_err.h"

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

/* The part every request frame shares: 0x600+node, DLC 8, [cmd, index (LE), sub, 0, 0, 0, 0]. 0, or -EINVAL
 * for a node id outside 1..127 (f untouched). */
static int sdo_request(gc_can_frame *f, uint8_t node, uint8_t cmd, uint16_t index, uint8_t sub)
{
    if (!gc_co_node_ok(node))
        return -EINVAL;
    gc_co_frame_init(f, (uint16_t)(GC_CO_COB_SDO_REQ + node), 8);
    f->data[0] = cmd;
    gc_co_put_u16(f->data + 1, index);
    f->data[3] = sub;
    return 0;
}

int gc_sdo_encode_download(gc_can_frame *f, uint8_t node, uint16_t index, uint8_t sub, uint8_t size, uint32_t value)
{
    uint8_t cmd;
    switch (size) {
    case 1:
        cmd = 0x2F;
        break;
    case 2:
        cmd = 0x2B;
        break;
    case 4:
        cmd = 0x23;
        break;
    default:
        return -EINVAL;
    }
    if (sdo_request(f, node, cmd, index, sub) != 0)
        return -EINVAL;
    for (unsigned i = 0; i < size; i++)
        f->data[4 + i] = (uint8_t)((value >> (8 * i)) & 0xFFu);
    return 0;
}

int gc_sdo_encode_upload(gc_can_frame *f, uint8_t node, uint16_t index, uint8_t sub)
{
    return sdo_request(f, node, 0x40, index, sub);
}

int gc_sdo_encode_abort(gc_can_frame *f, uint8_t node, uint16_t index, uint8_t sub, uint32_t abort_code)
{
    if (sdo_request(f, node, 0x80, index, sub) != 0)
        return -EINVAL;
    gc_co_put_u32(f->data + 4, abort_code);
    return 0;
}

gc_sdo_node *gc_sdo_find(gc_sdo_client *c, uint8_t node)
{
    for (int i = 0; i < c->n; i++)
        if (c->node[i].id == node)
            return &c->node[i];
    return NULL;
}

int gc_sdo_init(gc_sdo_client *c, gc_can_transport *tp, const uint8_t *node_ids, int n, uint32_t timeout_ms, char *err,
                size_t err_len)
{
    memset(c, 0, sizeof *c);
    const int rc = gc_co_check_ids(node_ids, n, "SDO client", err, err_len);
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
        return gc_errf(err, err_len, "SDO: node %u is in error (%s); clear it first", (unsigned)node, s->msg), -EBUSY;
    if (s->count >= GC_SDO_QUEUE)
        return gc_errf(err, err_len, "SDO: node %u: queue full (%d requests)", (unsigned)node, GC_SDO_QUEUE), -ENOSPC;
    s->q[(s->head + s->count) % GC_SDO_QUEUE] = *r;
    s->count++;
    return 0;
}

int gc_sdo_write(gc_sdo_client *c, uint8_t node, uint16_t index, uint8_t sub, uint8_t size, uint32_t value, char *err,
                 size_t err_len)
{
    const gc_sdo_req r = {.op = GC_SDO_WRITE, .size = size, .index = index, .sub = sub, .value = value};
    return gc_sdo_queue(c, node, &r, err, err_len);
}

int gc_sdo_read(gc_sdo_client *c, uint8_t node, uint16_t index, uint8_t sub, uint32_t *dest, char *err, size_t err_len)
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
    return snprintf(buf, len, "node %u: SDO %s 0x%04X:%02X%s%s%s", (unsigned)s->id, op_name(r->op), (unsigned)r->index,
                    (unsigned)r->sub, r->what ? " (" : "", r->what ? r->what : "", r->what ? ")" : "");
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
                node_fail(s, GC_SDO_ETIMEOUT, "timed out: no response within %u ms", (unsigned)(c->timeout_us / 1000u));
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
    const uint16_t index = gc_co_get_u16(d + 1);
    const uint8_t sub = d[3];
    if (index != r->index || sub != r->sub) {
        c->stray++; /* a late answer to an earlier request: the current one keeps waiting */
        return 1;
    }
    if (cmd == 0x80) {
        const uint32_t code = gc_co_get_u32(d + 4);
        s->abort_code = code;
        node_fail(s, GC_SDO_EABORT, "aborted by the drive with 0x%08X (%s)", (unsigned)code, gc_sdo_abort_text(code));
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
                  (unsigned)gc_co_get_u32(d + 4));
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
