/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_turbcache: the turbulence box on disk (see gc_turbcache.h).
 *
 * Key serialisation (64 bytes, little-endian, fixed width; used for both the file name hash and the
 * header, so no struct padding ever reaches the disk):
 *    0  n[0], n[1], n[2]          3 x int32 (two's complement)
 *   12  generator_version         uint32
 *   16  d_m[0], d_m[1], d_m[2]    3 x IEEE-754 binary64 bit patterns (uint64)
 *   40  sigma_mps                 binary64 bits
 *   48  L_m                       binary64 bits
 *   56  seed                      uint64
 * File name hash: 64-bit FNV-1a over those 64 bytes. Every step of FNV-1a is a bijection of the state
 * for a given byte, so two keys whose serialisations differ in one byte always get different names.
 *
 * File layout (header 96 bytes, then the data):
 *    0  magic "GCTURB01"          8 bytes
 *    8  format version            uint32 LE (GC_TURBCACHE_FORMAT)
 *   12  byte order mark           uint32 0x01020304 in the WRITER's byte order (the data are native
 *                                 floats; a file from a machine of the other byte order reads 0x04030201)
 *   16  key                       64 bytes, as above
 *   80  data size in bytes        uint64 LE (= 12 n0 n1 n2)
 *   88  checksum of the data      uint64 LE
 *   96  data: for c = 0..2, i = 0..n0-1, j = 0..n1-1: the n2 floats of row (c, i, j), native float,
 *       without the FFT padding (the file does not depend on nz_pad).
 * The file size must be exactly 96 + data size. Every header field is checked on load, so a flipped
 * bit anywhere in the file is a miss (in the header: magic, version, mark, key or size mismatch, or a
 * wrong checksum; in the data: the checksum).
 *
 * Checksum ("gc64", 4-lane multiply-rotate, the XXH64 round without its final merge):
 *   the data are read as 64-bit words (8 bytes in native order; the data size is always a multiple
 *   of 8 since n2 is even); word number w goes to lane w mod 4:
 *       lane = rotl64(lane + word * P2, 31) * P1
 *   with lanes started at (P1 + P2, P2, 0, -P1); at the end
 *       h = rotl(l0, 1) + rotl(l1, 7) + rotl(l2, 12) + rotl(l3, 18) + size_in_bytes
 *       h ^= h >> 33; h *= P2; h ^= h >> 29; h *= P3; h ^= h >> 32
 *   (P1 = 0x9E3779B185EBCA87, P2 = 0xC2B2AE3D27D4EB4F, P3 = 0x165667B19E3779F9, all odd).
 *   Each round is a bijection of its lane for a given word and of the word for a given lane, and the
 *   final step is a bijection of each lane with the others fixed, so any error confined to one 64-bit
 *   word (in particular any single flipped bit) always changes the checksum. The four independent
 *   lanes keep the multiplier busy: several GB/s, far faster than the disk or even the page cache.
 *
 * I/O goes through a staging buffer of whole rows (about 1 MiB, the only allocation): rows are
 * gathered into it (save) or scattered out of it (load), and the checksum runs over the buffer. If
 * that allocation fails, rows are read and written one at a time straight from / into the box.
 */
#include "turb/gc_turbcache.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include "util/gc_err.h"

#ifndef PATH_MAX
#define PATH_MAX 4096
#endif

#define GC_TURBCACHE_FORMAT 1u
#define GC_TURBCACHE_BOM    0x01020304u
#define KEY_BYTES           64
#define HDR_BYTES           96
#define OFF_VERSION         8
#define OFF_BOM             12
#define OFF_KEY             16
#define OFF_SIZE            80
#define OFF_CHECKSUM        88
#define STAGING_BYTES       (1u << 20)

static const unsigned char MAGIC[8] = {'G', 'C', 'T', 'U', 'R', 'B', '0', '1'};

/* ---- serialisation ---- */

static void put_u32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static void put_u64(unsigned char *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static uint32_t get_u32(const unsigned char *p)
{
    uint32_t v = 0;
    for (int i = 0; i < 4; i++)
        v |= (uint32_t)p[i] << (8 * i);
    return v;
}

static uint64_t get_u64(const unsigned char *p)
{
    uint64_t v = 0;
    for (int i = 0; i < 8; i++)
        v |= (uint64_t)p[i] << (8 * i);
    return v;
}

static uint64_t double_bits(double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static double bits_double(uint64_t u)
{
    double x;
    memcpy(&x, &u, sizeof x);
    return x;
}

static void key_serialise(const gc_turbcache_key *k, unsigned char out[KEY_BYTES])
{
    for (int i = 0; i < 3; i++)
        put_u32(out + 4 * i, (uint32_t)k->n[i]);
    put_u32(out + 12, k->generator_version);
    for (int i = 0; i < 3; i++)
        put_u64(out + 16 + 8 * i, double_bits(k->d_m[i]));
    put_u64(out + 40, double_bits(k->sigma_mps));
    put_u64(out + 48, double_bits(k->L_m));
    put_u64(out + 56, k->seed);
}

static void key_deserialise(const unsigned char in[KEY_BYTES], gc_turbcache_key *k)
{
    memset(k, 0, sizeof *k);
    for (int i = 0; i < 3; i++)
        k->n[i] = (int)(int32_t)get_u32(in + 4 * i);
    k->generator_version = get_u32(in + 12);
    for (int i = 0; i < 3; i++)
        k->d_m[i] = bits_double(get_u64(in + 16 + 8 * i));
    k->sigma_mps = bits_double(get_u64(in + 40));
    k->L_m = bits_double(get_u64(in + 48));
    k->seed = get_u64(in + 56);
}

static uint64_t fnv1a64(const unsigned char *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

/* ---- checksum ---- */

#define P1 0x9E3779B185EBCA87ull
#define P2 0xC2B2AE3D27D4EB4Full
#define P3 0x165667B19E3779F9ull

typedef struct cksum {
    uint64_t lane[4];
    uint64_t nwords;
} cksum;

static inline uint64_t rotl64(uint64_t x, int r)
{
    return (x << r) | (x >> (64 - r));
}
static inline uint64_t round64(uint64_t lane, uint64_t w)
{
    return rotl64(lane + w * P2, 31) * P1;
}

static inline uint64_t load64(const unsigned char *p)
{
    uint64_t w;
    memcpy(&w, p, sizeof w);
    return w;
}

static void cksum_init(cksum *s)
{
    s->lane[0] = P1 + P2;
    s->lane[1] = P2;
    s->lane[2] = 0;
    s->lane[3] = (uint64_t)0 - P1;
    s->nwords = 0;
}

/* Adds nwords 64-bit words at p (any alignment). */
static void cksum_update(cksum *s, const void *data, size_t nwords)
{
    const unsigned char *p = data;
    size_t w = (size_t)(s->nwords & 3u);
    s->nwords += nwords;
    while (nwords > 0 && w != 0) { /* finish the current group of four */
        s->lane[w] = round64(s->lane[w], load64(p));
        p += 8;
        nwords--;
        w = (w + 1) & 3u;
    }
    uint64_t l0 = s->lane[0], l1 = s->lane[1], l2 = s->lane[2], l3 = s->lane[3];
    for (; nwords >= 4; nwords -= 4, p += 32) {
        l0 = round64(l0, load64(p));
        l1 = round64(l1, load64(p + 8));
        l2 = round64(l2, load64(p + 16));
        l3 = round64(l3, load64(p + 24));
    }
    s->lane[0] = l0;
    s->lane[1] = l1;
    s->lane[2] = l2;
    s->lane[3] = l3;
    for (w = 0; nwords > 0; nwords--, p += 8, w++)
        s->lane[w] = round64(s->lane[w], load64(p));
}

static uint64_t cksum_final(const cksum *s)
{
    uint64_t h = rotl64(s->lane[0], 1) + rotl64(s->lane[1], 7) + rotl64(s->lane[2], 12) + rotl64(s->lane[3], 18);
    h += s->nwords * 8u;
    h ^= h >> 33;
    h *= P2;
    h ^= h >> 29;
    h *= P3;
    h ^= h >> 32;
    return h;
}

/* ---- shared checks ---- */

/* The box must have been allocated for the key's grid. Sets *data_bytes (12 n0 n1 n2). */
static int check_box(const gc_turbbox *b, const char *path, const gc_turbcache_key *key, uint64_t *data_bytes,
                     char *err, size_t err_len)
{
    for (int i = 0; i < 3; i++) {
        if (key->n[i] < 2 || key->n[i] % 2 != 0)
            return gc_errf(err, err_len, "%s: invalid cache key (%d points on axis %d)", path, key->n[i], i + 1);
        if (b->dims.n[i] != key->n[i] || b->dims.d_m[i] != key->d_m[i])
            return gc_errf(err, err_len,
                           "%s: the box (%dx%dx%d at %g x %g x %g m) is not the key's grid "
                           "(%dx%dx%d at %g x %g x %g m)",
                           path, b->dims.n[0], b->dims.n[1], b->dims.n[2], b->dims.d_m[0], b->dims.d_m[1],
                           b->dims.d_m[2], key->n[0], key->n[1], key->n[2], key->d_m[0], key->d_m[1], key->d_m[2]);
    }
    if (b->nz_pad < (size_t)key->n[2] || b->n_floats != (size_t)key->n[0] * (size_t)key->n[1] * b->nz_pad || !b->u[0] ||
        !b->u[1] || !b->u[2])
        return gc_errf(err, err_len, "%s: the turbulence box is not allocated", path);
    *data_bytes = 3u * (uint64_t)key->n[0] * (uint64_t)key->n[1] * (uint64_t)key->n[2] * sizeof(float);
    return 0;
}

/* Names the first key field that differs, for the "another key" message. */
static int key_mismatch(const char *path, const unsigned char file_key[KEY_BYTES], const gc_turbcache_key *want,
                        char *err, size_t err_len)
{
    gc_turbcache_key f;
    key_deserialise(file_key, &f);
    const char *what = "written for another grid/seed/parameters";
    if (f.n[0] != want->n[0] || f.n[1] != want->n[1] || f.n[2] != want->n[2])
        return gc_errf(err, err_len, "%s: %s (grid %dx%dx%d in the file, %dx%dx%d expected)", path, what, f.n[0],
                       f.n[1], f.n[2], want->n[0], want->n[1], want->n[2]);
    for (int i = 0; i < 3; i++)
        if (double_bits(f.d_m[i]) != double_bits(want->d_m[i]))
            return gc_errf(err, err_len, "%s: %s (spacing %.17g m on axis %d in the file, %.17g expected)", path, what,
                           f.d_m[i], i + 1, want->d_m[i]);
    if (double_bits(f.sigma_mps) != double_bits(want->sigma_mps))
        return gc_errf(err, err_len, "%s: %s (sigma %.17g m/s in the file, %.17g expected)", path, what, f.sigma_mps,
                       want->sigma_mps);
    if (double_bits(f.L_m) != double_bits(want->L_m))
        return gc_errf(err, err_len, "%s: %s (L %.17g m in the file, %.17g expected)", path, what, f.L_m, want->L_m);
    if (f.seed != want->seed)
        return gc_errf(err, err_len, "%s: %s (seed %llu in the file, %llu expected)", path, what,
                       (unsigned long long)f.seed, (unsigned long long)want->seed);
    return gc_errf(err, err_len, "%s: %s (generator version %u in the file, %u expected)", path, what,
                   (unsigned)f.generator_version, (unsigned)want->generator_version);
}

/* ---- public ---- */

void gc_turbcache_path(const char *dir, const gc_turbcache_key *key, char *path, size_t path_len)
{
    if (!path || path_len == 0)
        return;
    unsigned char ser[KEY_BYTES];
    key_serialise(key, ser);
    const unsigned long long h = (unsigned long long)fnv1a64(ser, sizeof ser);
    const size_t dl = strlen(dir);
    const char *sep = dl > 0 && dir[dl - 1] == '/' ? "" : "/";
    const int n = snprintf(path, path_len, "%s%sgustcue-turb-%016llx.bin", dir, sep, h);
    if (n < 0 || (size_t)n >= path_len)
        path[0] = '\0'; /* never hand out a truncated (wrong) name */
}

/* Whole rows per staging chunk: as many as STAGING_BYTES holds, at least one, at most all. */
static size_t staging_rows(size_t rows, size_t row_bytes)
{
    size_t n = STAGING_BYTES / row_bytes;
    if (n < 1)
        n = 1;
    return n > rows ? rows : n;
}

/* Moves the data (u, v, w in file order: row after row of n2 floats, without the padding) between the box
 * and f through the staging buffer: load reads each chunk from f and scatters it into the box, save gathers
 * it from the box and writes it; the checksum runs over the bytes as they are in the file and goes to *sum.
 * Returns 0, or -1 on a short read / write with errno as fread / fwrite left it (the caller tells why). */
static int stage_data(float *const *u, size_t nz_pad, const gc_turbcache_key *key, FILE *f, int load, uint64_t *sum)
{
    const size_t rows = (size_t)key->n[0] * (size_t)key->n[1], row_bytes = (size_t)key->n[2] * sizeof(float);
    const size_t chunk_rows = staging_rows(rows, row_bytes);
    unsigned char *stage = malloc(chunk_rows * row_bytes); /* NULL: row by row straight from / into the box */
    int rc = 0;
    cksum cs;
    cksum_init(&cs);
    for (int c = 0; c < 3 && rc == 0; c++) {
        for (size_t r = 0; r < rows;) {
            const size_t nr = stage ? (rows - r < chunk_rows ? rows - r : chunk_rows) : 1;
            float *box = u[c] + r * nz_pad;
            void *buf = stage ? (void *)stage : (void *)box;
            if (!load && stage)
                for (size_t q = 0; q < nr; q++)
                    memcpy(stage + q * row_bytes, box + q * nz_pad, row_bytes);
            if ((load ? fread(buf, row_bytes, nr, f) : fwrite(buf, row_bytes, nr, f)) != nr) {
                rc = -1;
                break;
            }
            cksum_update(&cs, buf, nr * row_bytes / 8);
            if (load && stage)
                for (size_t q = 0; q < nr; q++)
                    memcpy(box + q * nz_pad, stage + q * row_bytes, row_bytes);
            r += nr;
        }
    }
    const int e = errno;
    free(stage);
    errno = e;
    *sum = cksum_final(&cs);
    return rc;
}

/* Opens path for reading: a regular file only, never waiting on a FIFO. NULL with a message on failure;
 * *st gets its status. */
static FILE *open_regular(const char *path, struct stat *st, char *err, size_t err_len)
{
    const int fd = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK); /* O_NONBLOCK: never hang on a FIFO */
    if (fd < 0)
        return gc_errf(err, err_len, "%s: cannot open: %s", path, strerror(errno)), NULL;
    if (fstat(fd, st) != 0) {
        const int e = errno;
        close(fd);
        return gc_errf(err, err_len, "%s: cannot stat: %s", path, strerror(e)), NULL;
    }
    if (!S_ISREG(st->st_mode)) {
        close(fd);
        return gc_errf(err, err_len, "%s: not a regular file", path), NULL;
    }
    FILE *f = fdopen(fd, "rb");
    if (!f) {
        const int e = errno;
        close(fd);
        return gc_errf(err, err_len, "%s: cannot open: %s", path, strerror(e)), NULL;
    }
    return f;
}

/* Reads the header into hdr and checks every field against the key and the file's size. */
static int read_header(FILE *f, const char *path, const gc_turbcache_key *key, uint64_t data_bytes,
                       const struct stat *st, unsigned char hdr[HDR_BYTES], char *err, size_t err_len)
{
    const uint64_t file_bytes = HDR_BYTES + data_bytes;
    unsigned char want_key[KEY_BYTES];
    const size_t got = fread(hdr, 1, HDR_BYTES, f);
    if (got >= sizeof MAGIC && memcmp(hdr, MAGIC, sizeof MAGIC) != 0)
        return gc_errf(err, err_len, "%s: not a gustcue turbulence cache", path);
    if (got < HDR_BYTES) {
        if (ferror(f))
            return gc_errf(err, err_len, "%s: read error: %s", path, strerror(errno));
        return gc_errf(err, err_len, "%s: truncated (%zu bytes, the header alone has %d)", path, got, HDR_BYTES);
    }
    const uint32_t version = get_u32(hdr + OFF_VERSION);
    if (version != GC_TURBCACHE_FORMAT)
        return gc_errf(err, err_len, "%s: cache format version %u, this build reads version %u", path,
                       (unsigned)version, GC_TURBCACHE_FORMAT);
    uint32_t bom;
    memcpy(&bom, hdr + OFF_BOM, sizeof bom);
    if (bom != GC_TURBCACHE_BOM) {
        if (bom == 0x04030201u)
            return gc_errf(err, err_len, "%s: written on a machine of the other byte order", path);
        return gc_errf(err, err_len, "%s: corrupt header (byte order mark 0x%08x)", path, (unsigned)bom);
    }
    key_serialise(key, want_key);
    if (memcmp(hdr + OFF_KEY, want_key, KEY_BYTES) != 0)
        return key_mismatch(path, hdr + OFF_KEY, key, err, err_len);
    const uint64_t size_field = get_u64(hdr + OFF_SIZE);
    if (size_field != data_bytes)
        return gc_errf(err, err_len, "%s: corrupt header (data size %llu, the grid needs %llu)", path,
                       (unsigned long long)size_field, (unsigned long long)data_bytes);
    if ((uint64_t)st->st_size < file_bytes)
        return gc_errf(err, err_len, "%s: truncated (%lld bytes, %llu expected)", path, (long long)st->st_size,
                       (unsigned long long)file_bytes);
    if ((uint64_t)st->st_size > file_bytes)
        return gc_errf(err, err_len, "%s: trailing data (%lld bytes, %llu expected)", path, (long long)st->st_size,
                       (unsigned long long)file_bytes);
    return 0;
}

int gc_turbcache_load(gc_turbbox *b, const char *path, const gc_turbcache_key *key, char *err, size_t err_len)
{
    uint64_t data_bytes;
    if (check_box(b, path, key, &data_bytes, err, err_len) != 0)
        return -1;
    struct stat st;
    FILE *f = open_regular(path, &st, err, err_len);
    if (!f)
        return -1;
    int rc = -1;
    unsigned char hdr[HDR_BYTES];
    uint64_t sum;
    if (read_header(f, path, key, data_bytes, &st, hdr, err, err_len) != 0)
        goto out;
    if (stage_data(b->u, b->nz_pad, key, f, 1, &sum) != 0) {
        if (ferror(f))
            gc_errf(err, err_len, "%s: read error: %s", path, strerror(errno));
        else
            gc_errf(err, err_len, "%s: truncated (the file shrank while it was read)", path);
        goto out;
    }
    if (fgetc(f) != EOF) {
        gc_errf(err, err_len, "%s: trailing data (the file grew while it was read)", path);
        goto out;
    }
    if (sum != get_u64(hdr + OFF_CHECKSUM)) {
        gc_errf(err, err_len, "%s: checksum mismatch (corrupt data)", path);
        goto out;
    }
    rc = 0;
out:
    fclose(f);
    return rc;
}

int gc_turbcache_save(const gc_turbbox *b, const char *path, const gc_turbcache_key *key, char *err, size_t err_len)
{
    uint64_t data_bytes;
    if (check_box(b, path, key, &data_bytes, err, err_len) != 0)
        return -1;
    char tmp[PATH_MAX + 32];
    const int tl = snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    if (tl < 0 || (size_t)tl >= sizeof tmp)
        return gc_errf(err, err_len, "%s: path too long", path);

    /* No O_EXCL: a stale temporary file left by a crashed process with the same pid is overwritten. */
    const int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd < 0) {
        const int e = errno;
        return gc_errf(err, err_len, "%s: cannot create the temporary file %s: %s%s", path, tmp, strerror(e),
                       e == ENOENT ? " (does the directory exist?)" : "");
    }
    FILE *f = fdopen(fd, "wb");
    if (!f) {
        const int e = errno;
        close(fd);
        unlink(tmp);
        return gc_errf(err, err_len, "%s: cannot write %s: %s", path, tmp, strerror(e));
    }

    unsigned char hdr[HDR_BYTES];
    memset(hdr, 0, sizeof hdr);
    memcpy(hdr, MAGIC, sizeof MAGIC);
    put_u32(hdr + OFF_VERSION, GC_TURBCACHE_FORMAT);
    const uint32_t bom = GC_TURBCACHE_BOM;
    memcpy(hdr + OFF_BOM, &bom, sizeof bom); /* native order on purpose, see the top of the file */
    key_serialise(key, hdr + OFF_KEY);
    put_u64(hdr + OFF_SIZE, data_bytes);
    /* the checksum (offset 88) is filled in once the data are written */

    const char *what = "cannot write";
    uint64_t sum;
    if (fwrite(hdr, 1, sizeof hdr, f) != sizeof hdr || stage_data(b->u, b->nz_pad, key, f, 0, &sum) != 0)
        goto fail;
    put_u64(hdr + OFF_CHECKSUM, sum);
    if (fseek(f, OFF_CHECKSUM, SEEK_SET) != 0 || fwrite(hdr + OFF_CHECKSUM, 1, 8, f) != 8)
        goto fail;
    what = "cannot flush";
    if (fflush(f) != 0)
        goto fail;
    what = "cannot sync";
    if (fsync(fileno(f)) != 0)
        goto fail;
    what = "cannot close";
    if (fclose(f) != 0) {
        f = NULL;
        goto fail;
    }
    f = NULL;
    what = "cannot rename the temporary file onto it";
    if (rename(tmp, path) != 0)
        goto fail;
    return 0;

fail:;
    const int e = errno;
    if (f)
        fclose(f);
    unlink(tmp);
    return gc_errf(err, err_len, "%s: %s: %s", path, what, strerror(e));
}
