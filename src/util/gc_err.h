/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_err: one-line error messages into a caller's buffer. */
#ifndef GC_ERR_H
#define GC_ERR_H

#include <stddef.h>

/* Formats a message into err (err_len bytes; err may be NULL or err_len 0) and returns -1. */
int gc_errf(char *err, size_t err_len, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

#endif
