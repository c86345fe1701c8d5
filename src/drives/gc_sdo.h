/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_sdo: the expedited SDO client of the CANopen master (non-blocking, one request in flight per node).
 *
 * Each node has a queue of requests, worked through one at a time (one SDO channel per node); nodes
 * run in parallel. gc_sdo_poll sends the next request of each idle node and checks timeouts;
 * gc_sdo_rx takes the responses. A request the transport dropped is sent again at the next poll; its
 * timeout runs from the send that succeeded. On an abort, a timeout (then the client also sends an
 * abort 0x05040000 to the drive), a protocol error or a verify mismatch the node stops in error with a
 * message naming the node, index:subindex, the object and the cause; its remaining requests are
 * discarded until gc_sdo_clear. */
#ifndef GC_SDO_H
#define GC_SDO_H

#include <errno.h>
#include <stddef.h>
#include <stdint.h>

#include "drives/gc_can.h"
#include "drives/gc_coframe.h"

#define GC_SDO_QUEUE 32 /* requests per node */

/* Error codes (besides -EINVAL for bad arguments, -ENOSPC for a full queue, -EBUSY for a node in error) */
#define GC_SDO_EABORT    (-ECONNABORTED) /* the drive aborted the transfer */
#define GC_SDO_ETIMEOUT  (-ETIMEDOUT)    /* no response in time */
#define GC_SDO_EPROTO    (-EPROTO)       /* unexpected response (command byte, index echo, segmented) */
#define GC_SDO_EMISMATCH (-ERANGE)       /* a verified object holds another value */

typedef enum gc_sdo_op {
    GC_SDO_WRITE = 0, /* expedited download of size 1, 2 or 4 bytes: 0x2F / 0x2B / 0x23 */
    GC_SDO_READ,      /* expedited upload 0x40; the value goes to *dest (if not NULL) */
    GC_SDO_VERIFY     /* upload and check (value & mask) == (expected & mask) */
} gc_sdo_op;

typedef struct gc_sdo_req {
    uint8_t op;   /* gc_sdo_op */
    uint8_t size; /* WRITE: 1, 2 or 4 bytes */
    uint16_t index;
    uint8_t sub;
    uint32_t value;   /* WRITE: value (two's complement for signed); VERIFY: expected */
    uint32_t mask;    /* VERIFY: bits compared */
    uint32_t *dest;   /* READ: where the value goes (may be NULL) */
    const char *what; /* object name for messages (a string literal), may be NULL */
} gc_sdo_req;

typedef enum gc_sdo_state { GC_SDO_IDLE = 0, GC_SDO_BUSY = 1 } gc_sdo_state;

typedef struct gc_sdo_node {
    uint8_t id;
    gc_sdo_req q[GC_SDO_QUEUE];
    unsigned head, count; /* queue; q[head] is the current request while count > 0 */
    uint8_t in_flight;    /* q[head] was sent and waits for its response */
    uint64_t sent_us;     /* when it was sent */
    int error;            /* 0, or the negative code of the failure */
    uint32_t abort_code;  /* the drive's (or our) abort code when error == GC_SDO_EABORT / ETIMEOUT */
    uint32_t completed;   /* requests completed since init / clear */
    char msg[256];        /* message of the failure */
} gc_sdo_node;

typedef struct gc_sdo_client {
    gc_can_transport *tp;
    uint64_t timeout_us;
    int n;
    gc_sdo_node node[GC_CO_MAX_NODES];
    uint64_t stray; /* responses that matched no outstanding request */
} gc_sdo_client;

/* Client for node_ids[0..n-1] on tp with a per-request timeout (ms). Returns 0 or -EINVAL. */
int gc_sdo_init(gc_sdo_client *c, gc_can_transport *tp, const uint8_t *node_ids, int n, uint32_t timeout_ms, char *err,
                size_t err_len);
/* Queues a request for node (a node id given to init). Returns 0, or -EINVAL, -ENOSPC, -EBUSY (the
 * node is in error: gc_sdo_clear it first) with a message. */
int gc_sdo_queue(gc_sdo_client *c, uint8_t node, const gc_sdo_req *r, char *err, size_t err_len);
/* Convenience forms of gc_sdo_queue (what = NULL). */
int gc_sdo_write(gc_sdo_client *c, uint8_t node, uint16_t index, uint8_t sub, uint8_t size, uint32_t value, char *err,
                 size_t err_len);
int gc_sdo_read(gc_sdo_client *c, uint8_t node, uint16_t index, uint8_t sub, uint32_t *dest, char *err, size_t err_len);
int gc_sdo_verify(gc_sdo_client *c, uint8_t node, uint16_t index, uint8_t sub, uint32_t expected, uint32_t mask,
                  char *err, size_t err_len);
/* Sends what is due and checks timeouts. Returns the number of nodes with requests left (0 when all
 * are done or in error); never blocks. */
int gc_sdo_poll(gc_sdo_client *c, uint64_t now_us);
/* Feeds a received frame: 1 when it was an SDO response from a client node (consumed), else 0.
 * now_us is taken for symmetry with gc_sdo_poll (timeouts are checked there). */
int gc_sdo_rx(gc_sdo_client *c, const gc_can_frame *f, uint64_t now_us);
/* A node's state: GC_SDO_IDLE (queue done), GC_SDO_BUSY, or its negative error code; *msg (if not
 * NULL) gets the message ("" when no error). -EINVAL for an unknown node. */
int gc_sdo_status(const gc_sdo_client *c, uint8_t node, const char **msg);
/* All nodes: 0 when every queue is done, 1 while any is busy (and none failed), or the first failed
 * node's error code with its message copied to err. */
int gc_sdo_result(const gc_sdo_client *c, char *err, size_t err_len);
/* Empties a node's queue and clears its error (a response still on the bus will count as stray). */
void gc_sdo_clear(gc_sdo_client *c, uint8_t node);
/* The client's state of node, or NULL for a node not given to init (gc_csp checks its queue room). */
gc_sdo_node *gc_sdo_find(gc_sdo_client *c, uint8_t node);

/* Frame of an expedited SDO request (exposed for tests and tools): download of size 1/2/4 bytes
 * (0x2F/0x2B/0x23, data little-endian, unused bytes 0), upload (0x40), or abort (0x80 + code). */
int gc_sdo_encode_download(gc_can_frame *f, uint8_t node, uint16_t index, uint8_t sub, uint8_t size, uint32_t value);
int gc_sdo_encode_upload(gc_can_frame *f, uint8_t node, uint16_t index, uint8_t sub);
int gc_sdo_encode_abort(gc_can_frame *f, uint8_t node, uint16_t index, uint8_t sub, uint32_t abort_code);
/* Meaning of an SDO abort code (CiA 301's common codes), or "unknown abort code". Never NULL. */
const char *gc_sdo_abort_text(uint32_t abort_code);

#endif
