/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_turbcache: round trips bit for bit, the file name follows every key field, and every kind of bad
 * file (missing, foreign, other version / byte order / key, truncated, corrupt, too long) is a miss
 * with a one-line reason; saves are atomic. All files live in a mkdtemp directory removed at the end.
 * The last test times save and load of the full 8192 x 32 x 32 box (about 100 MB). */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "turb/gc_turbbox.h"
#include "turb/gc_turbcache.h"

/* The documented file layout (gc_turbcache.c). */
#define HDR          96
#define OFF_VERSION  8
#define OFF_BOM      12
#define OFF_KEY      16
#define OFF_SIZE     80
#define OFF_CHECKSUM 88

/* The small test box: 16 x 8 x 6 at 5 m. */
#define N0         16
#define N1         8
#define N2         6
#define DATA_BYTES (3 * N0 * N1 * N2 * 4)

typedef struct fixture {
    char dir[256];
    gc_box_dims dims;
    gc_turbcache_key key;
    gc_turbbox box;      /* pattern 1 */
    char good_path[600]; /* a valid cache of box for key */
    unsigned char *good; /* its bytes */
    size_t good_len;
} fixture;

/* ---- helpers ---- */

static uint64_t splitmix(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* Fills every value with arbitrary 32-bit patterns (NaNs, infinities, denormals, -0 included), the
 * FFT padding with a separate pattern; copies bits, never goes through float arithmetic. */
static void fill_box(gc_turbbox *b, uint64_t seed, uint64_t pad_seed)
{
    uint64_t s = seed, p = pad_seed;
    const size_t n2 = (size_t)b->dims.n[2], rows = (size_t)b->dims.n[0] * (size_t)b->dims.n[1];
    for (int c = 0; c < 3; c++)
        for (size_t r = 0; r < rows; r++)
            for (size_t k = 0; k < b->nz_pad; k++) {
                const uint32_t bits = (uint32_t)(k < n2 ? splitmix(&s) : splitmix(&p));
                memcpy(&b->u[c][r * b->nz_pad + k], &bits, sizeof bits);
            }
    /* a few special values at known places */
    const uint32_t special[6] = {0x80000000u, 0x7f800000u, 0xff800000u, 0x7fc01234u, 0x7f800001u, 0x00000001u};
    for (int q = 0; q < 6; q++)
        memcpy(&b->u[q % 3][(size_t)q], &special[q], 4);
}

/* Whether a and b hold the same bits at every k < n2 (the padding is not compared). */
static int same_values(const gc_turbbox *a, const gc_turbbox *b)
{
    const size_t n2 = (size_t)a->dims.n[2], rows = (size_t)a->dims.n[0] * (size_t)a->dims.n[1];
    for (int c = 0; c < 3; c++)
        for (size_t r = 0; r < rows; r++)
            if (memcmp(a->u[c] + r * a->nz_pad, b->u[c] + r * b->nz_pad, n2 * sizeof(float)) != 0)
                return 0;
    return 1;
}

static unsigned char *read_all(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    assert_int_equal(fseek(f, 0, SEEK_END), 0);
    const long n = ftell(f);
    assert_true(n >= 0);
    rewind(f);
    unsigned char *buf = malloc((size_t)n + 1);
    assert_non_null(buf);
    assert_int_equal(fread(buf, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    *len = (size_t)n;
    return buf;
}

static void write_all(const char *path, const void *buf, size_t len)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    if (len > 0)
        assert_int_equal(fwrite(buf, 1, len, f), len);
    assert_int_equal(fclose(f), 0);
}

static int exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

/* Entries of dir whose name contains ".tmp." (left-over temporary files). */
static int count_tmp(const char *dir)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n = 0;
    for (struct dirent *e; (e = readdir(d)) != NULL;)
        if (strstr(e->d_name, ".tmp."))
            n++;
    closedir(d);
    return n;
}

static void join(char *out, size_t len, const char *dir, const char *name)
{
    assert_true((size_t)snprintf(out, len, "%s/%s", dir, name) < len);
}

static void assert_msg(const char *err, const char *path, const char *what)
{
    if (!strstr(err, path) || !strstr(err, what))
        fail_msg("message \"%s\" should name %s and say \"%s\"", err, path, what);
    assert_null(strchr(err, '\n'));
}

static gc_turbcache_key base_key(int fill)
{
    gc_turbcache_key k;
    memset(&k, fill, sizeof k); /* struct padding must not matter */
    k.n[0] = N0;
    k.n[1] = N1;
    k.n[2] = N2;
    k.d_m[0] = k.d_m[1] = k.d_m[2] = 5.0;
    k.sigma_mps = 1.5;
    k.L_m = 533.4;
    k.seed = 42;
    k.generator_version = 1;
    return k;
}

static gc_box_dims key_dims(const gc_turbcache_key *k)
{
    gc_box_dims d;
    for (int i = 0; i < 3; i++) {
        d.n[i] = k->n[i];
        d.d_m[i] = k->d_m[i];
    }
    return d;
}

/* The documented key serialisation and FNV-1a, independently of the implementation. */
static void le(unsigned char *p, uint64_t v, int n)
{
    for (int i = 0; i < n; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static void ref_serialise(const gc_turbcache_key *k, unsigned char out[64])
{
    uint64_t u;
    for (int i = 0; i < 3; i++)
        le(out + 4 * i, (uint32_t)k->n[i], 4);
    le(out + 12, k->generator_version, 4);
    for (int i = 0; i < 3; i++) {
        memcpy(&u, &k->d_m[i], 8);
        le(out + 16 + 8 * i, u, 8);
    }
    memcpy(&u, &k->sigma_mps, 8);
    le(out + 40, u, 8);
    memcpy(&u, &k->L_m, 8);
    le(out + 48, u, 8);
    le(out + 56, k->seed, 8);
}

static uint64_t ref_fnv1a(const unsigned char *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++)
        h = (h ^ p[i]) * 0x100000001b3ull;
    return h;
}

/* The documented checksum, one word at a time. */
static uint64_t rotl(uint64_t x, int r)
{
    return (x << r) | (x >> (64 - r));
}

static uint64_t ref_checksum(const unsigned char *p, size_t bytes)
{
    const uint64_t P1 = 0x9E3779B185EBCA87ull, P2 = 0xC2B2AE3D27D4EB4Full, P3 = 0x165667B19E3779F9ull;
    uint64_t l[4] = {P1 + P2, P2, 0, (uint64_t)0 - P1};
    for (size_t w = 0; w < bytes / 8; w++) {
        uint64_t x;
        memcpy(&x, p + 8 * w, 8);
        l[w % 4] = rotl(l[w % 4] + x * P2, 31) * P1;
    }
    uint64_t h = rotl(l[0], 1) + rotl(l[1], 7) + rotl(l[2], 12) + rotl(l[3], 18) + (uint64_t)bytes;
    h ^= h >> 33;
    h *= P2;
    h ^= h >> 29;
    h *= P3;
    h ^= h >> 32;
    return h;
}

static uint64_t get_le(const unsigned char *p, int n)
{
    uint64_t v = 0;
    for (int i = 0; i < n; i++)
        v |= (uint64_t)p[i] << (8 * i);
    return v;
}

/* Writes bytes to dir/name and loads it with the fixture's key; returns the load's result. */
static int load_bytes(fixture *fx, const char *name, const unsigned char *buf, size_t len, char *path, size_t path_len,
                      char *err, size_t err_len)
{
    gc_turbbox b;
    char e[256];
    join(path, path_len, fx->dir, name);
    write_all(path, buf, len);
    assert_int_equal(gc_turbbox_alloc(&b, &fx->dims, e, sizeof e), 0);
    err[0] = '\0';
    const int rc = gc_turbcache_load(&b, path, &fx->key, err, err_len);
    gc_turbbox_free(&b);
    return rc;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- fixture ---- */

static int group_setup(void **state)
{
    fixture *fx = calloc(1, sizeof *fx);
    if (!fx)
        return -1;
    const char *tmpdir = getenv("TMPDIR");
    snprintf(fx->dir, sizeof fx->dir, "%s/gc_turbcache.XXXXXX", tmpdir && tmpdir[0] ? tmpdir : "/tmp");
    if (!mkdtemp(fx->dir)) {
        free(fx);
        return -1;
    }
    fx->key = base_key(0);
    fx->dims = key_dims(&fx->key);
    char err[256];
    if (gc_turbbox_alloc(&fx->box, &fx->dims, err, sizeof err) != 0)
        return -1;
    fill_box(&fx->box, 1, 1000);
    gc_turbcache_path(fx->dir, &fx->key, fx->good_path, sizeof fx->good_path);
    if (gc_turbcache_save(&fx->box, fx->good_path, &fx->key, err, sizeof err) != 0)
        return -1;
    FILE *f = fopen(fx->good_path, "rb");
    if (!f)
        return -1;
    fx->good = malloc(HDR + DATA_BYTES + 1);
    fx->good_len = fread(fx->good, 1, HDR + DATA_BYTES + 1, f);
    fclose(f);
    *state = fx;
    return 0;
}

/* Removes every file (and empty directory) in fx->dir, then the directory. */
static int group_teardown(void **state)
{
    fixture *fx = *state;
    DIR *d = opendir(fx->dir);
    if (d) {
        for (struct dirent *e; (e = readdir(d)) != NULL;) {
            if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
                continue;
            char p[600];
            snprintf(p, sizeof p, "%s/%s", fx->dir, e->d_name);
            if (unlink(p) != 0)
                rmdir(p);
        }
        closedir(d);
    }
    const int rc = rmdir(fx->dir);
    gc_turbbox_free(&fx->box);
    free(fx->good);
    free(fx);
    return rc == 0 ? 0 : -1;
}

/* ---- tests ---- */

static void test_roundtrip_bit_for_bit(void **state)
{
    fixture *fx = *state;
    char err[256], p2[600];
    gc_turbbox b;
    assert_int_equal(fx->good_len, HDR + DATA_BYTES); /* no padding in the file */
    assert_int_equal(gc_turbbox_alloc(&b, &fx->dims, err, sizeof err), 0);
    fill_box(&b, 99, 99); /* different contents, to be overwritten */
    assert_false(same_values(&b, &fx->box));
    assert_int_equal(gc_turbcache_load(&b, fx->good_path, &fx->key, err, sizeof err), 0);
    assert_true(same_values(&b, &fx->box));

    /* The same values with other padding give the identical file. */
    gc_turbbox c;
    assert_int_equal(gc_turbbox_alloc(&c, &fx->dims, err, sizeof err), 0);
    fill_box(&c, 1, 2000);
    join(p2, sizeof p2, fx->dir, "otherpad.bin");
    assert_int_equal(gc_turbcache_save(&c, p2, &fx->key, err, sizeof err), 0);
    size_t len;
    unsigned char *bytes = read_all(p2, &len);
    assert_int_equal(len, fx->good_len);
    assert_memory_equal(bytes, fx->good, len);
    free(bytes);
    unlink(p2);

    /* Save what was loaded: again the identical file. */
    join(p2, sizeof p2, fx->dir, "again.bin");
    assert_int_equal(gc_turbcache_save(&b, p2, &fx->key, err, sizeof err), 0);
    bytes = read_all(p2, &len);
    assert_int_equal(len, fx->good_len);
    assert_memory_equal(bytes, fx->good, len);
    free(bytes);
    unlink(p2);
    gc_turbbox_free(&b);
    gc_turbbox_free(&c);
    assert_int_equal(count_tmp(fx->dir), 0);
}

/* The header fields and the data order are as documented (a layout change is noticed here). */
static void test_file_layout(void **state)
{
    fixture *fx = *state;
    const unsigned char *g = fx->good;
    unsigned char ser[64];
    assert_memory_equal(g, "GCTURB01", 8);
    assert_int_equal(get_le(g + OFF_VERSION, 4), 1);
    uint32_t bom;
    memcpy(&bom, g + OFF_BOM, 4);
    assert_int_equal(bom, 0x01020304u);
    ref_serialise(&fx->key, ser);
    assert_memory_equal(g + OFF_KEY, ser, 64);
    assert_int_equal(get_le(g + OFF_SIZE, 8), DATA_BYTES);
    assert_true(get_le(g + OFF_CHECKSUM, 8) == ref_checksum(g + HDR, DATA_BYTES));
    /* data: for c, for i, for j, the n2 floats of the row */
    for (int c = 0; c < 3; c++)
        for (int i = 0; i < N0; i += 5)
            for (int j = 0; j < N1; j += 3)
                for (int k = 0; k < N2; k++) {
                    const size_t off = HDR + 4 * ((((size_t)c * N0 + (size_t)i) * N1 + (size_t)j) * N2 + (size_t)k);
                    const float *v = &fx->box.u[c][((size_t)i * N1 + (size_t)j) * fx->box.nz_pad + (size_t)k];
                    assert_memory_equal(g + off, v, 4);
                }
}

/* A box bigger than the 1 MiB staging buffer, whose chunks are not a multiple of 4 words (n2 = 6),
 * round trips and carries the documented checksum. */
static void test_roundtrip_large_odd_chunks(void **state)
{
    fixture *fx = *state;
    gc_turbcache_key k = base_key(0);
    k.n[0] = 8192;
    const gc_box_dims dims = key_dims(&k);
    gc_turbbox a, b;
    char err[256], path[600];
    assert_int_equal(gc_turbbox_alloc(&a, &dims, err, sizeof err), 0);
    assert_int_equal(gc_turbbox_alloc(&b, &dims, err, sizeof err), 0);
    fill_box(&a, 7, 8);
    gc_turbcache_path(fx->dir, &k, path, sizeof path);
    assert_int_equal(gc_turbcache_save(&a, path, &k, err, sizeof err), 0);
    assert_int_equal(gc_turbcache_load(&b, path, &k, err, sizeof err), 0);
    assert_true(same_values(&a, &b));
    size_t len;
    unsigned char *bytes = read_all(path, &len);
    assert_int_equal(len, HDR + 3u * 8192 * N1 * N2 * 4);
    assert_true(get_le(bytes + OFF_CHECKSUM, 8) == ref_checksum(bytes + HDR, len - HDR));
    free(bytes);
    unlink(path);
    gc_turbbox_free(&a);
    gc_turbbox_free(&b);
}

static void test_path_stable_and_distinct(void **state)
{
    (void)state;
    char p[16][256], q[256];
    const gc_turbcache_key k0 = base_key(0), kff = base_key(0xff);
    gc_turbcache_path("/var/cache/gustcue", &k0, p[0], sizeof p[0]);
    /* one concrete value: any change of the serialisation or the hash shows up here */
    assert_string_equal(p[0], "/var/cache/gustcue/gustcue-turb-337f43f44c9cf13b.bin");
    /* and it is the documented FNV-1a of the documented serialisation */
    unsigned char ser[64];
    ref_serialise(&k0, ser);
    snprintf(q, sizeof q, "/var/cache/gustcue/gustcue-turb-%016llx.bin", (unsigned long long)ref_fnv1a(ser, 64));
    assert_string_equal(p[0], q);
    /* stable: same key, same path; struct padding bytes and a trailing slash do not matter */
    gc_turbcache_path("/var/cache/gustcue", &k0, q, sizeof q);
    assert_string_equal(p[0], q);
    gc_turbcache_path("/var/cache/gustcue", &kff, q, sizeof q);
    assert_string_equal(p[0], q);
    gc_turbcache_path("/var/cache/gustcue/", &k0, q, sizeof q);
    assert_string_equal(p[0], q);

    /* every field changes the name */
    int n = 1;
    for (int v = 0; v < 14; v++, n++) {
        gc_turbcache_key k = base_key(0);
        switch (v) {
        case 0:
            k.n[0] = 18;
            break;
        case 1:
            k.n[1] = 10;
            break;
        case 2:
            k.n[2] = 8;
            break;
        case 3:
            k.d_m[0] = nextafter(5.0, 6.0);
            break;
        case 4:
            k.d_m[1] = 4.0;
            break;
        case 5:
            k.d_m[2] = 5.5;
            break;
        case 6:
            k.sigma_mps = nextafter(1.5, 0.0);
            break;
        case 7:
            k.L_m = 762.0;
            break;
        case 8:
            k.seed = 43;
            break;
        case 9:
            k.seed = 42 | (1ull << 63);
            break;
        case 10:
            k.generator_version = 2;
            break;
        case 11:
            k.n[0] = N1, k.n[1] = N0;
            break; /* swapped axes */
        case 12:
            k.d_m[0] = 0.0;
            break;
        default:
            k.d_m[0] = -0.0;
            break; /* the bit pattern counts: -0 is not +0 */
        }
        gc_turbcache_path("/var/cache/gustcue", &k, p[n], sizeof p[n]);
        assert_int_equal(strlen(p[n]), strlen(p[0]));
        assert_memory_equal(p[n], "/var/cache/gustcue/gustcue-turb-", 32);
    }
    for (int a = 0; a < n; a++)
        for (int b = a + 1; b < n; b++)
            if (!strcmp(p[a], p[b]))
                fail_msg("variants %d and %d share the name %s", a, b, p[a]);
    /* format: 16 lower-case hex digits */
    for (int i = 32; i < 48; i++)
        assert_non_null(strchr("0123456789abcdef", p[0][i]));
    assert_string_equal(p[0] + 48, ".bin");
    /* a buffer too small gives an empty path, never a truncated name */
    char small[40];
    gc_turbcache_path("/var/cache/gustcue", &k0, small, sizeof small);
    assert_string_equal(small, "");
    gc_turbcache_path("/var/cache/gustcue", &k0, small, 0); /* no write at all */
}

static void test_load_missing(void **state)
{
    fixture *fx = *state;
    char path[600], err[256], e[256];
    gc_turbbox b;
    join(path, sizeof path, fx->dir, "does-not-exist.bin");
    assert_int_equal(gc_turbbox_alloc(&b, &fx->dims, e, sizeof e), 0);
    assert_int_equal(gc_turbcache_load(&b, path, &fx->key, err, sizeof err), -1);
    assert_msg(err, path, "cannot open: No such file or directory");
    /* a directory is not a cache either */
    assert_int_equal(gc_turbcache_load(&b, fx->dir, &fx->key, err, sizeof err), -1);
    assert_msg(err, fx->dir, "not a regular file");
    /* err may be NULL */
    assert_int_equal(gc_turbcache_load(&b, path, &fx->key, NULL, 0), -1);
    gc_turbbox_free(&b);
}

static void test_load_wrong_magic(void **state)
{
    fixture *fx = *state;
    char path[600], err[256];
    unsigned char *g = malloc(fx->good_len);
    assert_non_null(g);
    memcpy(g, fx->good, fx->good_len);
    g[7] = '2'; /* "GCTURB02" */
    assert_int_equal(load_bytes(fx, "magic.bin", g, fx->good_len, path, sizeof path, err, sizeof err), -1);
    assert_msg(err, path, "not a gustcue turbulence cache");
    g[7] = '1';
    g[0] = 'g';
    assert_int_equal(load_bytes(fx, "magic.bin", g, fx->good_len, path, sizeof path, err, sizeof err), -1);
    assert_msg(err, path, "not a gustcue turbulence cache");
    const char text[] = "[turbulence]\nseed = 42\n";
    assert_int_equal(
        load_bytes(fx, "magic.bin", (const unsigned char *)text, sizeof text - 1, path, sizeof path, err, sizeof err),
        -1);
    assert_msg(err, path, "not a gustcue turbulence cache");
    free(g);
}

static void test_load_other_version(void **state)
{
    fixture *fx = *state;
    char path[600], err[256];
    unsigned char *g = malloc(fx->good_len);
    assert_non_null(g);
    const uint32_t versions[3] = {0, 2, 0x01000000u};
    for (int v = 0; v < 3; v++) {
        memcpy(g, fx->good, fx->good_len);
        le(g + OFF_VERSION, versions[v], 4);
        assert_int_equal(load_bytes(fx, "version.bin", g, fx->good_len, path, sizeof path, err, sizeof err), -1);
        assert_msg(err, path, "version");
    }
    free(g);
}

static void test_load_other_byte_order(void **state)
{
    fixture *fx = *state;
    char path[600], err[256];
    unsigned char *g = malloc(fx->good_len);
    assert_non_null(g);
    memcpy(g, fx->good, fx->good_len);
    const uint32_t swapped = 0x04030201u, junk = 0x01020305u;
    memcpy(g + OFF_BOM, &swapped, 4);
    assert_int_equal(load_bytes(fx, "bom.bin", g, fx->good_len, path, sizeof path, err, sizeof err), -1);
    assert_msg(err, path, "other byte order");
    memcpy(g + OFF_BOM, &junk, 4);
    assert_int_equal(load_bytes(fx, "bom.bin", g, fx->good_len, path, sizeof path, err, sizeof err), -1);
    assert_msg(err, path, "byte order mark");
    free(g);
}

/* Each key field different from the file's: a miss (with a box of the other key's grid). */
static void test_load_other_key(void **state)
{
    fixture *fx = *state;
    char err[256], e[256];
    for (int v = 0; v < 11; v++) {
        gc_turbcache_key k = base_key(0);
        const char *what = NULL;
        switch (v) {
        case 0:
            k.n[0] = 18, what = "grid";
            break;
        case 1:
            k.n[1] = 10, what = "grid";
            break;
        case 2:
            k.n[2] = 8, what = "grid";
            break;
        case 3:
            k.d_m[0] = nextafter(5.0, 6.0), what = "spacing";
            break;
        case 4:
            k.d_m[1] = 4.0, what = "spacing";
            break;
        case 5:
            k.d_m[2] = 5.5, what = "spacing";
            break;
        case 6:
            k.sigma_mps = nextafter(1.5, 0.0), what = "sigma";
            break;
        case 7:
            k.L_m = 762.0, what = "L ";
            break;
        case 8:
            k.seed = 43, what = "seed 42 in the file, 43 expected";
            break;
        case 9:
            k.seed = 42 | (1ull << 32), what = "seed";
            break;
        default:
            k.generator_version = 2, what = "generator version 1 in the file, 2 expected";
            break;
        }
        const gc_box_dims dims = key_dims(&k);
        gc_turbbox b;
        assert_int_equal(gc_turbbox_alloc(&b, &dims, e, sizeof e), 0);
        assert_int_equal(gc_turbcache_load(&b, fx->good_path, &k, err, sizeof err), -1);
        assert_msg(err, fx->good_path, "written for another grid/seed/parameters");
        assert_msg(err, fx->good_path, what);
        gc_turbbox_free(&b);
    }
    /* The base key still loads. */
    gc_turbbox b;
    assert_int_equal(gc_turbbox_alloc(&b, &fx->dims, e, sizeof e), 0);
    assert_int_equal(gc_turbcache_load(&b, fx->good_path, &fx->key, err, sizeof err), 0);
    /* A box that is not the key's grid is the caller's error, reported as such. */
    gc_turbcache_key k = fx->key;
    k.n[0] = 32;
    assert_int_equal(gc_turbcache_load(&b, fx->good_path, &k, err, sizeof err), -1);
    assert_msg(err, fx->good_path, "not the key's grid");
    assert_int_equal(gc_turbcache_save(&b, fx->good_path, &k, err, sizeof err), -1);
    assert_msg(err, fx->good_path, "not the key's grid");
    gc_turbbox_free(&b);
}

static void test_load_truncated(void **state)
{
    fixture *fx = *state;
    char path[600], err[256];
    const size_t L = fx->good_len;
    const size_t cuts[] = {
        0,     1,     7,    8, 12, 16, 50, 79, 80, 88, 95, 96, 97, 100, 96 + DATA_BYTES / 3, 96 + DATA_BYTES / 2,
        L - 8, L - 4, L - 1};
    for (size_t c = 0; c < sizeof cuts / sizeof cuts[0]; c++) {
        assert_int_equal(load_bytes(fx, "cut.bin", fx->good, cuts[c], path, sizeof path, err, sizeof err), -1);
        assert_msg(err, path, "truncated");
    }
}

static void test_load_flipped_bit(void **state)
{
    fixture *fx = *state;
    char path[600], err[256];
    unsigned char *g = malloc(fx->good_len);
    assert_non_null(g);
    /* in the data: a checksum mismatch */
    const size_t pos[] = {
        0, 1, 3, 4, 7, 8, 100, 1000, 1536, DATA_BYTES / 3, DATA_BYTES / 2, DATA_BYTES - 8, DATA_BYTES - 1};
    for (size_t q = 0; q < sizeof pos / sizeof pos[0]; q++) {
        for (int bit = 0; bit < 8; bit += 3 + (int)(q % 2)) {
            memcpy(g, fx->good, fx->good_len);
            g[HDR + pos[q]] ^= (unsigned char)(1u << bit);
            assert_int_equal(load_bytes(fx, "flip.bin", g, fx->good_len, path, sizeof path, err, sizeof err), -1);
            assert_msg(err, path, "checksum mismatch");
        }
    }
    /* every single bit of the header: a miss of some kind */
    for (size_t bit = 0; bit < 8 * HDR; bit++) {
        memcpy(g, fx->good, fx->good_len);
        g[bit / 8] ^= (unsigned char)(1u << (bit % 8));
        if (load_bytes(fx, "flip.bin", g, fx->good_len, path, sizeof path, err, sizeof err) != -1)
            fail_msg("header bit %zu flipped, and the file still loads", bit);
        assert_msg(err, path, ": ");
        if (bit / 8 >= OFF_CHECKSUM)
            assert_msg(err, path, "checksum mismatch");
    }
    /* two words swapped (same multiset of values): a mismatch too */
    memcpy(g, fx->good, fx->good_len);
    memcpy(g + HDR, fx->good + HDR + 8, 8);
    memcpy(g + HDR + 8, fx->good + HDR, 8);
    assert_int_equal(load_bytes(fx, "flip.bin", g, fx->good_len, path, sizeof path, err, sizeof err), -1);
    assert_msg(err, path, "checksum mismatch");
    free(g);
}

static void test_load_trailing_garbage(void **state)
{
    fixture *fx = *state;
    char path[600], err[256];
    unsigned char *g = malloc(2 * fx->good_len);
    assert_non_null(g);
    memcpy(g, fx->good, fx->good_len);
    memcpy(g + fx->good_len, fx->good, fx->good_len);
    const size_t extra[] = {1, 8, 4096, fx->good_len};
    for (size_t q = 0; q < 4; q++) {
        assert_int_equal(load_bytes(fx, "long.bin", g, fx->good_len + extra[q], path, sizeof path, err, sizeof err),
                         -1);
        assert_msg(err, path, "trailing data");
    }
    free(g);
}

/* After any rejected load the caller regenerates, saves over the bad file and loads it. */
static void test_save_after_rejected_load(void **state)
{
    fixture *fx = *state;
    char path[600], err[256], e[256];
    gc_turbbox b;
    join(path, sizeof path, fx->dir, "recover.bin");
    assert_int_equal(gc_turbbox_alloc(&b, &fx->dims, e, sizeof e), 0);
    unsigned char *g = malloc(fx->good_len);
    assert_non_null(g);
    for (int v = 0; v < 4; v++) {
        memcpy(g, fx->good, fx->good_len);
        size_t len = fx->good_len;
        if (v == 0)
            g[HDR + 17] ^= 0x10;
        else if (v == 1)
            len = 50;
        else if (v == 2)
            g[0] = 'X';
        else
            le(g + OFF_KEY + 56, 7, 8); /* another seed */
        write_all(path, g, len);
        assert_int_equal(gc_turbcache_load(&b, path, &fx->key, err, sizeof err), -1);
        assert_int_equal(gc_turbcache_save(&fx->box, path, &fx->key, err, sizeof err), 0);
        fill_box(&b, 5, 5);
        assert_int_equal(gc_turbcache_load(&b, path, &fx->key, err, sizeof err), 0);
        assert_true(same_values(&b, &fx->box));
    }
    /* and a save where there was no file at all */
    unlink(path);
    assert_int_equal(gc_turbcache_save(&fx->box, path, &fx->key, err, sizeof err), 0);
    assert_int_equal(gc_turbcache_load(&b, path, &fx->key, err, sizeof err), 0);
    unlink(path);
    free(g);
    gc_turbbox_free(&b);
    assert_int_equal(count_tmp(fx->dir), 0);
}

static void test_save_missing_dir(void **state)
{
    fixture *fx = *state;
    char dir[600], path[600], err[512];
    join(dir, sizeof dir, fx->dir, "no-such-dir");
    gc_turbcache_path(dir, &fx->key, path, sizeof path);
    assert_int_equal(gc_turbcache_save(&fx->box, path, &fx->key, err, sizeof err), -1);
    assert_msg(err, path, "No such file or directory");
    assert_false(exists(dir)); /* nothing created */
    assert_int_equal(count_tmp(fx->dir), 0);
}

/* A write that fails half-way (file size limit, EFBIG) removes the temporary file and leaves the real
 * path as it was. */
static void test_save_write_error_cleans_up(void **state)
{
    fixture *fx = *state;
    char path[600], err[256], e[256];
    join(path, sizeof path, fx->dir, "efbig.bin");
    struct rlimit old;
    assert_int_equal(getrlimit(RLIMIT_FSIZE, &old), 0);
    if (old.rlim_cur != RLIM_INFINITY && old.rlim_cur < 1u << 20) {
        print_message("file size limit already set; skipping\n");
        return;
    }
    void (*old_handler)(int) = signal(SIGXFSZ, SIG_IGN);
    fflush(stdout);
    fflush(stderr);
    for (int pre = 0; pre < 2; pre++) {
        if (pre)
            write_all(path, fx->good, fx->good_len); /* the real path holds a valid cache */
        struct rlimit lim = old;
        lim.rlim_cur = 4096;
        assert_int_equal(setrlimit(RLIMIT_FSIZE, &lim), 0);
        const int rc = gc_turbcache_save(&fx->box, path, &fx->key, err, sizeof err);
        assert_int_equal(setrlimit(RLIMIT_FSIZE, &old), 0);
        assert_int_equal(rc, -1);
        assert_msg(err, path, "File too large");
        assert_int_equal(count_tmp(fx->dir), 0);
        assert_int_equal(exists(path), pre);
    }
    signal(SIGXFSZ, old_handler);
    gc_turbbox b;
    assert_int_equal(gc_turbbox_alloc(&b, &fx->dims, e, sizeof e), 0);
    assert_int_equal(gc_turbcache_load(&b, path, &fx->key, err, sizeof err), 0);
    assert_true(same_values(&b, &fx->box));
    gc_turbbox_free(&b);
    unlink(path);
}

/* The temporary name cannot be opened (it is a directory): the save fails and the real path is
 * untouched, whether it held a cache or nothing. */
static void test_interrupted_save(void **state)
{
    fixture *fx = *state;
    char path[600], tmp[700], err[512], e[256];
    join(path, sizeof path, fx->dir, "interrupted.bin");
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    assert_int_equal(mkdir(tmp, 0700), 0);
    assert_int_equal(gc_turbcache_save(&fx->box, path, &fx->key, err, sizeof err), -1);
    assert_msg(err, path, tmp);
    assert_false(exists(path));

    gc_turbbox other;
    assert_int_equal(gc_turbbox_alloc(&other, &fx->dims, e, sizeof e), 0);
    fill_box(&other, 77, 77);
    assert_int_equal(rmdir(tmp), 0);
    assert_int_equal(gc_turbcache_save(&fx->box, path, &fx->key, err, sizeof err), 0);
    assert_int_equal(mkdir(tmp, 0700), 0);
    assert_int_equal(gc_turbcache_save(&other, path, &fx->key, err, sizeof err), -1);
    assert_msg(err, path, "Is a directory");
    struct stat st;
    assert_int_equal(stat(tmp, &st), 0);
    assert_true(S_ISDIR(st.st_mode)); /* not removed: it was not ours */
    assert_int_equal(rmdir(tmp), 0);
    size_t len;
    unsigned char *bytes = read_all(path, &len);
    assert_int_equal(len, fx->good_len);
    assert_memory_equal(bytes, fx->good, len);
    free(bytes);
    assert_int_equal(gc_turbcache_load(&other, path, &fx->key, err, sizeof err), 0);
    assert_true(same_values(&other, &fx->box));
    gc_turbbox_free(&other);
    unlink(path);
}

/* The real box: 8192 x 32 x 32 at 5 m, about 100 MB. Times only (no assertion on speed). */
static void test_timing_full_box(void **state)
{
    fixture *fx = *state;
    gc_turbcache_key k = base_key(0);
    k.n[0] = 8192;
    k.n[1] = 32;
    k.n[2] = 32;
    const gc_box_dims dims = key_dims(&k);
    gc_turbbox a, b;
    char err[256], path[600];
    if (gc_turbbox_alloc(&a, &dims, err, sizeof err) != 0) {
        print_message("timing skipped: %s\n", err);
        return;
    }
    if (gc_turbbox_alloc(&b, &dims, err, sizeof err) != 0) {
        print_message("timing skipped: %s\n", err);
        gc_turbbox_free(&a);
        return;
    }
    for (int c = 0; c < 3; c++)
        for (size_t q = 0; q < a.n_floats; q++)
            a.u[c][q] = (float)((double)(q % 1009) * 0.001 - 0.5 + c);
    const double mb = 3.0 * 8192 * 32 * 32 * 4 / 1e6;
    gc_turbcache_path(fx->dir, &k, path, sizeof path);
    double t0 = now_s();
    const int rs = gc_turbcache_save(&a, path, &k, err, sizeof err);
    const double t_save = now_s() - t0;
    if (rs != 0) {
        print_message("timing skipped: %s\n", err);
    } else {
        t0 = now_s();
        const int r1 = gc_turbcache_load(&b, path, &k, err, sizeof err);
        const double t_load1 = now_s() - t0;
        assert_int_equal(r1, 0);
        t0 = now_s();
        const int r2 = gc_turbcache_load(&b, path, &k, err, sizeof err);
        const double t_load2 = now_s() - t0;
        assert_int_equal(r2, 0);
        assert_true(same_values(&a, &b));
        print_message("full box %.1f MB: save %.3f s (incl. fsync, %.0f MB/s), load %.3f s then %.3f s "
                      "(page cache, incl. checksum: %.0f MB/s)\n",
                      mb, t_save, mb / t_save, t_load1, t_load2, mb / t_load2);
    }
    unlink(path);
    gc_turbbox_free(&a);
    gc_turbbox_free(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_roundtrip_bit_for_bit),
        cmocka_unit_test(test_file_layout),
        cmocka_unit_test(test_roundtrip_large_odd_chunks),
        cmocka_unit_test(test_path_stable_and_distinct),
        cmocka_unit_test(test_load_missing),
        cmocka_unit_test(test_load_wrong_magic),
        cmocka_unit_test(test_load_other_version),
        cmocka_unit_test(test_load_other_byte_order),
        cmocka_unit_test(test_load_other_key),
        cmocka_unit_test(test_load_truncated),
        cmocka_unit_test(test_load_flipped_bit),
        cmocka_unit_test(test_load_trailing_garbage),
        cmocka_unit_test(test_save_after_rejected_load),
        cmocka_unit_test(test_save_missing_dir),
        cmocka_unit_test(test_save_write_error_cleans_up),
        cmocka_unit_test(test_interrupted_save),
        cmocka_unit_test(test_timing_full_box),
    };
    return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
