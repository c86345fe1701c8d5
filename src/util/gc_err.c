/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_err: formats one-line error messages into a caller's buffer. */
#include "util/gc_err.h"

#include <stdarg.h>
#include <stdio.h>

int gc_errf(char *err, size_t err_len, const char *fmt, ...)
{
    if (err && err_len > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, err_len, fmt, ap);
        va_end(ap);
    }
    return -1;
}
