/* SPDX-License-Identifier: GPL-2.0-or-later */
/* The run CSV: column names (shared by the writer and the replay reader, so a run replays exactly)
 * and the writer. */
#include "host.h"

#include <inttypes.h>
#include <string.h>

#define IN_COL(name, member)                     \
    {                                            \
        name, offsetof(gustcue_frame_in, member) \
    }
#define OUT_COL(name, member)                     \
    {                                             \
        name, offsetof(gustcue_frame_out, member) \
    }

static const host_column in_cols[] = {
    IN_COL("t_s", t_s),
    IN_COL("dt_s", dt_s),
    IN_COL("f_pilot_B_x", f_pilot_B[0]),
    IN_COL("f_pilot_B_y", f_pilot_B[1]),
    IN_COL("f_pilot_B_z", f_pilot_B[2]),
    IN_COL("omega_B_p", omega_B[0]),
    IN_COL("omega_B_q", omega_B[1]),
    IN_COL("omega_B_r", omega_B[2]),
    IN_COL("euler_phi", euler[0]),
    IN_COL("euler_theta", euler[1]),
    IN_COL("euler_psi", euler[2]),
    IN_COL("pos_I_n", pos_I[0]),
    IN_COL("pos_I_e", pos_I[1]),
    IN_COL("pos_I_d", pos_I[2]),
    IN_COL("vel_I_n", vel_I[0]),
    IN_COL("vel_I_e", vel_I[1]),
    IN_COL("vel_I_d", vel_I[2]),
    IN_COL("tas_mps", tas_mps),
    IN_COL("host_gust_B_u", host_gust_B[0]),
    IN_COL("host_gust_B_v", host_gust_B[1]),
    IN_COL("host_gust_B_w", host_gust_B[2]),
    IN_COL("host_gust_B_p", host_gust_B[3]),
    IN_COL("host_gust_B_q", host_gust_B[4]),
    IN_COL("host_gust_B_r", host_gust_B[5]),
};

static const host_column out_cols[] = {
    OUT_COL("gust_B_u", gust_B[0]),   OUT_COL("gust_B_v", gust_B[1]),     OUT_COL("gust_B_w", gust_B[2]),
    OUT_COL("gust_B_p", gust_B[3]),   OUT_COL("gust_B_q", gust_B[4]),     OUT_COL("gust_B_r", gust_B[5]),
    OUT_COL("a_aug_I_x", a_aug_I[0]), OUT_COL("a_aug_I_y", a_aug_I[1]),   OUT_COL("a_aug_I_z", a_aug_I[2]),
    OUT_COL("S_I1_x", S_I1[0]),       OUT_COL("S_I1_y", S_I1[1]),         OUT_COL("S_I1_z", S_I1[2]),
    OUT_COL("S_I2_x", S_I2[0]),       OUT_COL("S_I2_y", S_I2[1]),         OUT_COL("S_I2_z", S_I2[2]),
    OUT_COL("S_I_x", S_I[0]),         OUT_COL("S_I_y", S_I[1]),           OUT_COL("S_I_z", S_I[2]),
    OUT_COL("beta_S_phi", beta_S[0]), OUT_COL("beta_S_theta", beta_S[1]), OUT_COL("beta_S_psi", beta_S[2]),
    OUT_COL("leg_1_m", leg_m[0]),     OUT_COL("leg_2_m", leg_m[1]),       OUT_COL("leg_3_m", leg_m[2]),
    OUT_COL("leg_4_m", leg_m[3]),     OUT_COL("leg_5_m", leg_m[4]),       OUT_COL("leg_6_m", leg_m[5]),
};

#define MODEL_COL(name, member)                \
    {                                          \
        name, offsetof(host_model_row, member) \
    }

static const host_column model_cols[] = {
    MODEL_COL("model_u_mps", vel_B[0]),        MODEL_COL("model_v_mps", vel_B[1]),
    MODEL_COL("model_w_mps", vel_B[2]),        MODEL_COL("model_p_radps", omega_B[0]),
    MODEL_COL("model_q_radps", omega_B[1]),    MODEL_COL("model_r_radps", omega_B[2]),
    MODEL_COL("model_phi_rad", euler[0]),      MODEL_COL("model_theta_rad", euler[1]),
    MODEL_COL("model_psi_rad", euler[2]),      MODEL_COL("model_n_m", pos_I[0]),
    MODEL_COL("model_e_m", pos_I[1]),          MODEL_COL("model_d_m", pos_I[2]),
    MODEL_COL("alpha_rad", alpha_rad),         MODEL_COL("beta_rad", beta_rad),
    MODEL_COL("model_tas_mps", tas_mps),       MODEL_COL("f_pilot_x_mps2", f_pilot_B[0]),
    MODEL_COL("f_pilot_y_mps2", f_pilot_B[1]), MODEL_COL("f_pilot_z_mps2", f_pilot_B[2]),
    MODEL_COL("a_pilot_x_mps2", a_pilot_B[0]), MODEL_COL("a_pilot_y_mps2", a_pilot_B[1]),
    MODEL_COL("a_pilot_z_mps2", a_pilot_B[2]), MODEL_COL("gust_u_mps", gust_B[0]),
    MODEL_COL("gust_v_mps", gust_B[1]),        MODEL_COL("gust_w_mps", gust_B[2]),
    MODEL_COL("gust_p_radps", gust_B[3]),      MODEL_COL("gust_q_radps", gust_B[4]),
    MODEL_COL("gust_r_radps", gust_B[5]),      MODEL_COL("de_rad", de_rad),
};

size_t host_in_columns(const host_column **cols)
{
    *cols = in_cols;
    return sizeof in_cols / sizeof in_cols[0];
}

size_t host_out_columns(const host_column **cols)
{
    *cols = out_cols;
    return sizeof out_cols / sizeof out_cols[0];
}

size_t host_model_columns(const host_column **cols)
{
    *cols = model_cols;
    return sizeof model_cols / sizeof model_cols[0];
}

static double get_double(const void *base, size_t offset)
{
    double v;
    memcpy(&v, (const unsigned char *)base + offset, sizeof v);
    return v;
}

int host_csv_header(FILE *f, bool model)
{
    for (size_t i = 0; i < sizeof in_cols / sizeof in_cols[0]; i++)
        if (fprintf(f, "%s,", in_cols[i].name) < 0)
            return -1;
    if (fputs(HOST_FLAGS_COLUMN ",", f) == EOF)
        return -1;
    for (size_t i = 0; i < sizeof out_cols / sizeof out_cols[0]; i++)
        if (fprintf(f, "%s,", out_cols[i].name) < 0)
            return -1;
    if (fputs("state,faults,rc", f) == EOF)
        return -1;
    if (model)
        for (size_t i = 0; i < sizeof model_cols / sizeof model_cols[0]; i++)
            if (fprintf(f, ",%s", model_cols[i].name) < 0)
                return -1;
    return fputc('\n', f) == EOF ? -1 : 0;
}

int host_csv_row(FILE *f, const gustcue_frame_in *in, const gustcue_frame_out *out, int rc, const host_model_row *m)
{
    for (size_t i = 0; i < sizeof in_cols / sizeof in_cols[0]; i++)
        if (fprintf(f, "%.17g,", get_double(in, in_cols[i].offset)) < 0)
            return -1;
    if (fprintf(f, "%" PRIu32 ",", in->flags) < 0)
        return -1;
    for (size_t i = 0; i < sizeof out_cols / sizeof out_cols[0]; i++)
        if (fprintf(f, "%.17g,", get_double(out, out_cols[i].offset)) < 0)
            return -1;
    if (fprintf(f, "%" PRIu32 ",%" PRIu32 ",%d", out->state, out->faults, rc) < 0)
        return -1;
    if (m != NULL)
        for (size_t i = 0; i < sizeof model_cols / sizeof model_cols[0]; i++)
            if (fprintf(f, ",%.17g", get_double(m, model_cols[i].offset)) < 0)
                return -1;
    return fputc('\n', f) == EOF ? -1 : 0;
}
