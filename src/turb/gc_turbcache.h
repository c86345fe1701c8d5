/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_turbcache: a generated box on disk, so a simulator computer does not regenerate it at every start.
 *
 * File: a fixed header (magic "GCTURB01", format version, byte order mark, the key below, the data
 * size and a 64-bit checksum of the data), then the three components' n0 n1 n2 floats each (without
 * FFT padding). A file is trusted only when its header, key and checksum all match; anything else
 * (truncated, corrupt, other parameters or seed, other version) is a miss, and the caller regenerates
 * and rewrites it. Files are written to a temporary name and renamed, so a crash never leaves a
 * half-written cache under the real name.
 */
#ifndef GC_TURBCACHE_H
#define GC_TURBCACHE_H

#include <stddef.h>
#include <stdint.h>

#include "turb/gc_turbbox.h"

typedef struct gc_turbcache_key {
    int n[3];
    double d_m[3];
    double sigma_mps, L_m;
    uint64_t seed;
    uint32_t generator_version; /* bump when the generator's output changes */
} gc_turbcache_key;

/* The cache file path for a key: DIR/gustcue-turb-HASH.bin (HASH: 16 hex digits of the key). */
void gc_turbcache_path(const char *dir, const gc_turbcache_key *key, char *path, size_t path_len);

/* Loads path into b (already allocated with the key's dimensions). Returns 0 when it was valid,
 * -1 (with the reason in err) when it is missing, unreadable, corrupt or for another key. */
int gc_turbcache_load(gc_turbbox *b, const char *path, const gc_turbcache_key *key, char *err, size_t err_len);

/* Writes b to path atomically (temporary file, fsync, rename). Returns 0 or -1 with a message. */
int gc_turbcache_save(const gc_turbbox *b, const char *path, const gc_turbcache_key *key, char *err, size_t err_len);

#endif
