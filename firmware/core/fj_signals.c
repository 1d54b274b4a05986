#include "fj_signals.h"

#include "fj_params.h"

/* The order is the telemetry index: append only, never reorder. */
static const fj_signal_info_t signals[] = {
    {"t", offsetof(fj_loop_t, t), "s"},
    {"y_r", offsetof(fj_loop_t, y_r), "rad"},
    {"y_r_dot", offsetof(fj_loop_t, y_r_dot), "rad/s"},
    {"x1", offsetof(fj_loop_t, x[0]), "rad"},
    {"x2", offsetof(fj_loop_t, x[1]), "rad/s"},
    {"x3", offsetof(fj_loop_t, x[2]), "rad"},
    {"x4", offsetof(fj_loop_t, x[3]), "rad/s"},
    {"x5", offsetof(fj_loop_t, x[4]), "A"},
    {"z1", offsetof(fj_loop_t, ctrl.sig.z[0]), ""},
    {"z2", offsetof(fj_loop_t, ctrl.sig.z[1]), ""},
    {"z3", offsetof(fj_loop_t, ctrl.sig.z[2]), ""},
    {"z4", offsetof(fj_loop_t, ctrl.sig.z[3]), ""},
    {"z5", offsetof(fj_loop_t, ctrl.sig.z[4]), ""},
    {"lam1", offsetof(fj_loop_t, ctrl.sig.lam[0]), ""},
    {"lam2", offsetof(fj_loop_t, ctrl.sig.lam[1]), ""},
    {"lam3", offsetof(fj_loop_t, ctrl.sig.lam[2]), ""},
    {"lam4", offsetof(fj_loop_t, ctrl.sig.lam[3]), ""},
    {"lam5", offsetof(fj_loop_t, ctrl.sig.lam[4]), ""},
    {"v1", offsetof(fj_loop_t, ctrl.sig.ve[0]), ""},
    {"v2", offsetof(fj_loop_t, ctrl.sig.ve[1]), ""},
    {"v3", offsetof(fj_loop_t, ctrl.sig.ve[2]), ""},
    {"v4", offsetof(fj_loop_t, ctrl.sig.ve[3]), ""},
    {"v5", offsetof(fj_loop_t, ctrl.sig.ve[4]), ""},
    {"alpha1", offsetof(fj_loop_t, ctrl.sig.alpha[0]), ""},
    {"alpha2", offsetof(fj_loop_t, ctrl.sig.alpha[1]), ""},
    {"alpha3", offsetof(fj_loop_t, ctrl.sig.alpha[2]), ""},
    {"alpha4", offsetof(fj_loop_t, ctrl.sig.alpha[3]), ""},
    {"x2c", offsetof(fj_loop_t, ctrl.sig.xc[0]), ""},
    {"x3c", offsetof(fj_loop_t, ctrl.sig.xc[1]), ""},
    {"x4c", offsetof(fj_loop_t, ctrl.sig.xc[2]), ""},
    {"x5c", offsetof(fj_loop_t, ctrl.sig.xc[3]), ""},
    {"x2c_dot", offsetof(fj_loop_t, ctrl.sig.xc_dot[0]), ""},
    {"x3c_dot", offsetof(fj_loop_t, ctrl.sig.xc_dot[1]), ""},
    {"x4c_dot", offsetof(fj_loop_t, ctrl.sig.xc_dot[2]), ""},
    {"x5c_dot", offsetof(fj_loop_t, ctrl.sig.xc_dot[3]), ""},
    {"r1", offsetof(fj_loop_t, ctrl.sig.r[0]), ""},
    {"r2", offsetof(fj_loop_t, ctrl.sig.r[1]), ""},
    {"r3", offsetof(fj_loop_t, ctrl.sig.r[2]), ""},
    {"r4", offsetof(fj_loop_t, ctrl.sig.r[3]), ""},
    {"r5", offsetof(fj_loop_t, ctrl.sig.r[4]), ""},
    {"lambda", offsetof(fj_loop_t, ctrl.sig.lambda), ""},
    {"x3f", offsetof(fj_loop_t, ctrl.sig.x3f), ""},
    {"x5f", offsetof(fj_loop_t, ctrl.sig.x5f), ""},
    {"uf", offsetof(fj_loop_t, ctrl.sig.uf), ""},
    {"theta2_norm", offsetof(fj_loop_t, ctrl.sig.theta_norm[0]), ""},
    {"theta4_norm", offsetof(fj_loop_t, ctrl.sig.theta_norm[1]), ""},
    {"theta5_norm", offsetof(fj_loop_t, ctrl.sig.theta_norm[2]), ""},
    {"v", offsetof(fj_loop_t, ctrl.sig.v), ""},
    {"w", offsetof(fj_loop_t, ctrl.sig.w), ""},
    {"u", offsetof(fj_loop_t, u), "V"},
    {"d1_hat", offsetof(fj_loop_t, d_hat[0]), "rad/s^2"},
    {"d2_hat", offsetof(fj_loop_t, d_hat[1]), "rad/s^2"},
};

#define SIGNAL_COUNT ((uint32_t)(sizeof signals / sizeof signals[0]))

uint32_t fj_signal_count(void) { return SIGNAL_COUNT; }

const fj_signal_info_t *fj_signal_info(uint32_t index) { return (index < SIGNAL_COUNT) ? &signals[index] : NULL; }

fj_status_t fj_signal_find(const char *name, uint32_t *index)
{
    if ((name == NULL) || (index == NULL)) {
        return FJ_ERR_NULL;
    }
    for (uint32_t i = 0U; i < SIGNAL_COUNT; i++) {
        if (fj_name_equal(signals[i].name, name)) {
            *index = i;
            return FJ_OK;
        }
    }
    return FJ_ERR_UNKNOWN_PARAM;
}

static float value_at(const fj_loop_t *loop, uint32_t i)
{
    return *(const float *)(const void *)((const unsigned char *)loop + signals[i].offset);
}

float fj_signal_value(const fj_loop_t *loop, uint32_t index)
{
    return ((loop != NULL) && (index < SIGNAL_COUNT)) ? value_at(loop, index) : 0.0F;
}

uint32_t fj_signals_read(const fj_loop_t *loop, float *out, uint32_t n)
{
    if ((loop == NULL) || (out == NULL)) {
        return 0U;
    }
    uint32_t i = 0U;
    for (; (i < n) && (i < SIGNAL_COUNT); i++) {
        out[i] = value_at(loop, i);
    }
    return i;
}
