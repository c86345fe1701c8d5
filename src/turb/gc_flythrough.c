/* SPDX-License-Identifier: GPL-2.0-or-later */
/* gc_flythrough: gusts and gust gradients from the frozen box (see gc_flythrough.h).
 *
 * Interpolation: Catmull-Rom (Keys' cubic convolution, a = -1/2) along each axis, as a tensor product
 * over the 4 x 4 x 4 neighbours. For the offset t in [0, 1) from grid point i the weights of points
 * i-1, i, i+1, i+2 are
 *   w_-1 = (-t^3 + 2 t^2 - t)/2,  w_0 = (3 t^3 - 5 t^2 + 2)/2,  w_1 = (-3 t^3 + 4 t^2 + t)/2,
 *   w_2 = (t^3 - t^2)/2,
 * which sum to 1, interpolate (t = 0 gives 0, 1, 0, 0), reproduce quadratics and give a C1 curve.
 * The stencil (wrapped indices and weights) is computed once per probe and serves the 3 components:
 * the 16 (x, y) row offsets and the products w_x w_y are formed once, then the 3 components are
 * accumulated together along the 16 rows, 4 contiguous z values each (the box is z-fastest).
 */
#include "turb/gc_flythrough.h"

#include <math.h>
#include <string.h>

#include "util/gc_math.h"

/* Per-call constants of the box: spacings and counts as doubles, their inverses (no divisions per probe). */
typedef struct cr_box {
    const gc_turbbox *box;
    double inv_d[3]; /* 1/m */
    double n[3], inv_n[3];
} cr_box;

/* A probe's stencil: 16 (x, y) row offsets with their weights w_x w_y, and the 4 z indices with their
 * weights; contig when the 4 z indices are consecutive (no wrap). */
typedef struct cr_stencil {
    size_t row[16];
    double wxy[16];
    size_t kz[4];
    double wz[4];
    int contig;
} cr_stencil;

static void cr_box_init(cr_box *cb, const gc_turbbox *box)
{
    cb->box = box;
    for (int a = 0; a < 3; a++) {
        cb->inv_d[a] = 1.0 / box->dims.d_m[a];
        cb->n[a] = (double)box->dims.n[a];
        cb->inv_n[a] = 1.0 / cb->n[a];
    }
}

static void cr_weights(double t, double w[4])
{
    const double t2 = t * t, t3 = t2 * t;
    w[0] = 0.5 * (-t3 + 2.0 * t2 - t);
    w[1] = 0.5 * (3.0 * t3 - 5.0 * t2 + 2.0);
    w[2] = 0.5 * (-3.0 * t3 + 4.0 * t2 + t);
    w[3] = 0.5 * (t3 - t2);
}

/* Wrapped indices idx[4] and weights w[4] along axis a for coordinate x_m (finite). */
static void cr_axis_at(const cr_box *cb, int a, double x_m, long idx[4], double w[4])
{
    const double nd = cb->n[a];
    double s = x_m * cb->inv_d[a];
    s -= nd * floor(s * cb->inv_n[a]); /* periodic: s in [0, n], up to round-off */
    if (s < 0.0 || s >= nd)
        s = 0.0; /* rounded to (just below 0 or) exactly n */
    const long n = cb->box->dims.n[a], i0 = (long)s;
    cr_weights(s - (double)i0, w);
    idx[0] = i0 > 0 ? i0 - 1 : n - 1;
    idx[1] = i0;
    idx[2] = i0 + 1 < n ? i0 + 1 : i0 + 1 - n;
    idx[3] = i0 + 2 < n ? i0 + 2 : i0 + 2 - n;
}

static void cr_stencil_at(const cr_box *cb, const double x_box_m[3], cr_stencil *st)
{
    long ix[4], iy[4], iz[4];
    double wx[4], wy[4];
    cr_axis_at(cb, 0, x_box_m[0], ix, wx);
    cr_axis_at(cb, 1, x_box_m[1], iy, wy);
    cr_axis_at(cb, 2, x_box_m[2], iz, st->wz);
    const size_t n1 = (size_t)cb->box->dims.n[1], nz_pad = cb->box->nz_pad;
    for (int a = 0; a < 4; a++)
        for (int b = 0; b < 4; b++) {
            st->row[4 * a + b] = ((size_t)ix[a] * n1 + (size_t)iy[b]) * nz_pad;
            st->wxy[4 * a + b] = wx[a] * wy[b];
        }
    for (int c = 0; c < 4; c++)
        st->kz[c] = (size_t)iz[c];
    st->contig = iz[3] == iz[0] + 3;
}

/* The 3 components at the stencil: for each of the 16 rows, the 4 z values of every component are
 * accumulated with weight w_x w_y (4 independent sums per component), then weighted along z. Two
 * versions: 4 consecutive z values (vectorisable), and the z wrap (which a level flight at the entry
 * altitude sits on: z_box = 0), with explicit register accumulators. */
static void cr_apply3_contig(const gc_turbbox *box, const cr_stencil *st, double out[3])
{
    double acc[3][4] = {{0.0}};
    const float *u0 = box->u[0], *u1 = box->u[1], *u2 = box->u[2];
    const size_t k0 = st->kz[0];
    for (int r = 0; r < 16; r++) {
        const size_t off = st->row[r] + k0;
        const double w = st->wxy[r];
        for (int k = 0; k < 4; k++) {
            acc[0][k] += w * u0[off + k];
            acc[1][k] += w * u1[off + k];
            acc[2][k] += w * u2[off + k];
        }
    }
    for (int c = 0; c < 3; c++)
        out[c] = st->wz[0] * acc[c][0] + st->wz[1] * acc[c][1] + st->wz[2] * acc[c][2] + st->wz[3] * acc[c][3];
}

/* One component along the wrapped z indices: the 4 sums stay in registers. */
static double cr_apply_wrapped(const float *u, const cr_stencil *st)
{
    const size_t k0 = st->kz[0], k1 = st->kz[1], k2 = st->kz[2], k3 = st->kz[3];
    double a0 = 0.0, a1 = 0.0, a2 = 0.0, a3 = 0.0;
    for (int r = 0; r < 16; r++) {
        const float *row = u + st->row[r];
        const double w = st->wxy[r];
        a0 += w * row[k0];
        a1 += w * row[k1];
        a2 += w * row[k2];
        a3 += w * row[k3];
    }
    return st->wz[0] * a0 + st->wz[1] * a1 + st->wz[2] * a2 + st->wz[3] * a3;
}

static void cr_apply3(const gc_turbbox *box, const cr_stencil *st, double out[3])
{
    if (st->contig) {
        cr_apply3_contig(box, st, out);
        return;
    }
    for (int c = 0; c < 3; c++)
        out[c] = cr_apply_wrapped(box->u[c], st);
}

static int finite3(const double v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

void gc_flythrough_init(gc_flythrough *f, const gc_turbbox *box, const gc_patchy *patchy, double span_m,
                        double tail_arm_m)
{
    memset(f, 0, sizeof *f);
    f->box = box;
    f->patchy = patchy;
    f->span_m = span_m;
    f->tail_arm_m = tail_arm_m;
}

void gc_flythrough_enter(gc_flythrough *f, const double pos_I_m[3], const double vel_I_mps[3])
{
    const double min_speed_mps = 1.0;
    if (!finite3(pos_I_m)) { /* no usable origin: enter again at the next call with a finite position */
        f->entered = 0;
        return;
    }
    for (int i = 0; i < 3; i++)
        f->entry_pos_I_m[i] = pos_I_m[i];
    const double vn = vel_I_mps[0], ve = vel_I_mps[1];
    f->entry_track_rad = isfinite(vn) && isfinite(ve) && hypot(vn, ve) >= min_speed_mps ? atan2(ve, vn) : 0.0;
    f->entered = 1;
}

static void sample(const cr_box *cb, const double x_box_m[3], double u_box_mps[3])
{
    if (!finite3(x_box_m)) { /* no defined grid index: report calm air */
        u_box_mps[0] = u_box_mps[1] = u_box_mps[2] = 0.0;
        return;
    }
    cr_stencil st;
    cr_stencil_at(cb, x_box_m, &st);
    cr_apply3(cb->box, &st, u_box_mps);
}

void gc_flythrough_sample_box(const gc_turbbox *box, const double x_box_m[3], double u_box_mps[3])
{
    cr_box cb;
    cr_box_init(&cb, box);
    sample(&cb, x_box_m, u_box_mps);
}

/* Precomputed per call: the box constants and M = Rz(track)^T L_IB, body axes to box axes. */
typedef struct fly_frame {
    cr_box cb;
    double M[3][3];
} fly_frame;

static void frame_init(fly_frame *fr, const gc_flythrough *f, const double euler_rad[3])
{
    double L[3][3];
    cr_box_init(&fr->cb, f->box);
    gc_rot321(euler_rad, L);
    const double ct = cos(f->entry_track_rad), st = sin(f->entry_track_rad);
    for (int j = 0; j < 3; j++) {
        fr->M[0][j] = ct * L[0][j] + st * L[1][j];
        fr->M[1][j] = -st * L[0][j] + ct * L[1][j];
        fr->M[2][j] = L[2][j];
    }
}

/* Gust velocity in F_B (m/s) at the box-frame point x_box_m: interpolated, modulated by sigma(x_box),
 * then u_B = M^T u_box. */
static void probe(const gc_flythrough *f, const fly_frame *fr, const double x_box_m[3], double u_B_mps[3])
{
    double u_box[3];
    sample(&fr->cb, x_box_m, u_box);
    const double s = f->patchy ? gc_patchy_at(f->patchy, x_box_m[0]) : 1.0;
    for (int j = 0; j < 3; j++)
        u_B_mps[j] = s * (fr->M[0][j] * u_box[0] + fr->M[1][j] * u_box[1] + fr->M[2][j] * u_box[2]);
}

/* Box-frame position of the probe at x_cg + scale * (column col of M), i.e. the body-axis offset
 * scale along axis col. */
static void probe_pos(const fly_frame *fr, const double x_cg[3], int col, double scale, double x[3])
{
    for (int i = 0; i < 3; i++)
        x[i] = x_cg[i] + scale * fr->M[i][col];
}

void gc_flythrough_gusts(gc_flythrough *f, const double pos_I_m[3], const double vel_I_mps[3],
                         const double euler_rad[3], double gust_B[6])
{
    memset(gust_B, 0, 6 * sizeof(double));
    if (!finite3(pos_I_m) || !finite3(euler_rad))
        return; /* calm air rather than NaN into the motion platform */
    if (!f->entered)
        gc_flythrough_enter(f, pos_I_m, vel_I_mps);
    fly_frame fr;
    frame_init(&fr, f, euler_rad);
    /* c.g.: x_box = Rz(track)^T (pos_I - pos_entry) */
    const double ct = cos(f->entry_track_rad), st = sin(f->entry_track_rad);
    const double d[3] = {pos_I_m[0] - f->entry_pos_I_m[0], pos_I_m[1] - f->entry_pos_I_m[1],
                         pos_I_m[2] - f->entry_pos_I_m[2]};
    const double x_cg[3] = {ct * d[0] + st * d[1], -st * d[0] + ct * d[1], d[2]};
    double cg[3], x[3];
    probe(f, &fr, x_cg, cg);
    for (int i = 0; i < 3; i++)
        gust_B[i] = cg[i];
    if (f->span_m > 0.0) { /* p_G = +dw/dy: tips at (0, -+span/2, 0) in F_B */
        double ul[3], ur[3];
        probe_pos(&fr, x_cg, 1, -0.5 * f->span_m, x);
        probe(f, &fr, x, ul);
        probe_pos(&fr, x_cg, 1, 0.5 * f->span_m, x);
        probe(f, &fr, x, ur);
        gust_B[3] = (ur[2] - ul[2]) / f->span_m;
    }
    if (f->tail_arm_m > 0.0) { /* q_G = -dw/dx, r_G = +dv/dx: tail at (-tail_arm, 0, 0) in F_B */
        double ut[3];
        probe_pos(&fr, x_cg, 0, -f->tail_arm_m, x);
        probe(f, &fr, x, ut);
        gust_B[4] = -(cg[2] - ut[2]) / f->tail_arm_m;
        gust_B[5] = (cg[1] - ut[1]) / f->tail_arm_m;
    }
}
