/*
 * Black-box tests of fj_signals (fj_signals.h): the table (unique names, count, units), and that
 * fj_signals_read() returns exactly the loop's values after fj_loop_step().
 */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "fj_loop.h"
#include "fj_signals.h"
#include "fj_test.h"

static fj_loop_t loop_buf;

typedef struct {
    const char *name;
    const float *where;
} expected_t;

/* Every signal with the fj_loop_t member its name refers to (docs/controller.md names). */
static const expected_t expected[] = {
    {"t", &loop_buf.t},
    {"y_r", &loop_buf.y_r},
    {"y_r_dot", &loop_buf.y_r_dot},
    {"x1", &loop_buf.x[0]},
    {"x2", &loop_buf.x[1]},
    {"x3", &loop_buf.x[2]},
    {"x4", &loop_buf.x[3]},
    {"x5", &loop_buf.x[4]},
    {"z1", &loop_buf.ctrl.sig.z[0]},
    {"z2", &loop_buf.ctrl.sig.z[1]},
    {"z3", &loop_buf.ctrl.sig.z[2]},
    {"z4", &loop_buf.ctrl.sig.z[3]},
    {"z5", &loop_buf.ctrl.sig.z[4]},
    {"lam1", &loop_buf.ctrl.sig.lam[0]},
    {"lam2", &loop_buf.ctrl.sig.lam[1]},
    {"lam3", &loop_buf.ctrl.sig.lam[2]},
    {"lam4", &loop_buf.ctrl.sig.lam[3]},
    {"lam5", &loop_buf.ctrl.sig.lam[4]},
    {"v1", &loop_buf.ctrl.sig.ve[0]},
    {"v2", &loop_buf.ctrl.sig.ve[1]},
    {"v3", &loop_buf.ctrl.sig.ve[2]},
    {"v4", &loop_buf.ctrl.sig.ve[3]},
    {"v5", &loop_buf.ctrl.sig.ve[4]},
    {"alpha1", &loop_buf.ctrl.sig.alpha[0]},
    {"alpha2", &loop_buf.ctrl.sig.alpha[1]},
    {"alpha3", &loop_buf.ctrl.sig.alpha[2]},
    {"alpha4", &loop_buf.ctrl.sig.alpha[3]},
    {"x2c", &loop_buf.ctrl.sig.xc[0]},
    {"x3c", &loop_buf.ctrl.sig.xc[1]},
    {"x4c", &loop_buf.ctrl.sig.xc[2]},
    {"x5c", &loop_buf.ctrl.sig.xc[3]},
    {"x2c_dot", &loop_buf.ctrl.sig.xc_dot[0]},
    {"x3c_dot", &loop_buf.ctrl.sig.xc_dot[1]},
    {"x4c_dot", &loop_buf.ctrl.sig.xc_dot[2]},
    {"x5c_dot", &loop_buf.ctrl.sig.xc_dot[3]},
    {"r1", &loop_buf.ctrl.sig.r[0]},
    {"r2", &loop_buf.ctrl.sig.r[1]},
    {"r3", &loop_buf.ctrl.sig.r[2]},
    {"r4", &loop_buf.ctrl.sig.r[3]},
    {"r5", &loop_buf.ctrl.sig.r[4]},
    {"lambda", &loop_buf.ctrl.sig.lambda},
    {"x3f", &loop_buf.ctrl.sig.x3f},
    {"x5f", &loop_buf.ctrl.sig.x5f},
    {"uf", &loop_buf.ctrl.sig.uf},
    {"theta2_norm", &loop_buf.ctrl.sig.theta_norm[0]},
    {"theta4_norm", &loop_buf.ctrl.sig.theta_norm[1]},
    {"theta5_norm", &loop_buf.ctrl.sig.theta_norm[2]},
    {"v", &loop_buf.ctrl.sig.v},
    {"w", &loop_buf.ctrl.sig.w},
    {"u", &loop_buf.u},
    {"d1_hat", &loop_buf.d_hat[0]},
    {"d2_hat", &loop_buf.d_hat[1]},
};
#define N_EXPECTED ((uint32_t)(sizeof expected / sizeof expected[0]))

/* Index of a signal by name, or fj_signal_count() if there is none. */
static uint32_t signal_index(const char *name)
{
    for (uint32_t i = 0U; i < fj_signal_count(); i++) {
        if (strcmp(fj_signal_info(i)->name, name) == 0) {
            return i;
        }
    }
    return fj_signal_count();
}

static bool same_float(float a, float b) { return memcmp(&a, &b, sizeof a) == 0; }

static void test_table(void)
{
    const uint32_t n = fj_signal_count();
    FJ_CHECK(n == N_EXPECTED);
    FJ_CHECK(fj_signal_info(n) == NULL);
    FJ_CHECK(fj_signal_info(0xFFFFFFFFU) == NULL);
    for (uint32_t i = 0U; i < n; i++) {
        const fj_signal_info_t *s = fj_signal_info(i);
        FJ_CHECK(s != NULL);
        if (s == NULL) {
            continue;
        }
        FJ_CHECK((s->name != NULL) && (s->name[0] != '\0'));
        FJ_CHECK(s->unit != NULL);
        FJ_CHECK(s->offset + sizeof(float) <= sizeof(fj_loop_t));
        FJ_CHECK(s->offset % sizeof(float) == 0U);
        for (uint32_t j = 0U; j < i; j++) {
            FJ_CHECK(strcmp(s->name, fj_signal_info(j)->name) != 0);
        }
        /* Each table entry is one of the documented signals. */
        bool known = false;
        for (uint32_t k = 0U; k < N_EXPECTED; k++) {
            known = known || (strcmp(s->name, expected[k].name) == 0);
        }
        FJ_CHECK(known);
    }
    /* Telemetry order is fixed (append only): the first and a few units. */
    FJ_CHECK(strcmp(fj_signal_info(0U)->name, "t") == 0);
    FJ_CHECK(strcmp(fj_signal_info(signal_index("t"))->unit, "s") == 0);
    FJ_CHECK(strcmp(fj_signal_info(signal_index("u"))->unit, "V") == 0);
    FJ_CHECK(strcmp(fj_signal_info(signal_index("x5"))->unit, "A") == 0);
    FJ_CHECK(strcmp(fj_signal_info(signal_index("x1"))->unit, "rad") == 0);
}

static void test_read_returns_loop_values(void)
{
    fj_config_t cfg;
    fj_config_default(&cfg);
    FJ_CHECK(fj_loop_init(&loop_buf, &cfg) == FJ_OK);
    float u = 0.0F;
    const uint32_t steps = 25U;
    for (uint32_t k = 0U; k < steps; k++) {
        fj_sensor_sample_t s;
        s.link_counts = (int32_t)(3U * k) - 500;
        s.motor_counts = 200 - (int32_t)k;
        s.current_code = (uint16_t)(2000U + k);
        FJ_CHECK(fj_loop_step(&loop_buf, &s, &u) == FJ_OK);
    }
    float out[64];
    for (size_t i = 0U; i < 64U; i++) {
        out[i] = -12345.0F;
    }
    FJ_CHECK(fj_signals_read(&loop_buf, out, 64U) == fj_signal_count());
    FJ_CHECK_NEAR(out[fj_signal_count()], -12345.0, 0.0); /* nothing written past the table */
    /* Every signal is the member its name says. */
    for (uint32_t k = 0U; k < N_EXPECTED; k++) {
        const uint32_t i = signal_index(expected[k].name);
        FJ_CHECK(i < fj_signal_count());
        if (i < fj_signal_count()) {
            FJ_CHECK(same_float(out[i], *expected[k].where));
        }
    }
    /* And the values mean what they say: u is the last voltage, t = k Ts of the last sample,
     * x5 the decoded current, lam1 = z1 - y_r. */
    FJ_CHECK(same_float(out[signal_index("u")], u));
    FJ_CHECK_NEAR(out[signal_index("t")], 0.001 * (double)(steps - 1U), 1e-7);
    FJ_CHECK_NEAR(out[signal_index("x5")], (2000.0 + 24.0 - 2048.0) * 10.0 / 4096.0, 1e-6);
    FJ_CHECK_NEAR(out[signal_index("lam1")], (double)out[signal_index("z1")] - (double)out[signal_index("y_r")], 1e-6);
    FJ_CHECK_NEAR(out[signal_index("y_r")], sin(0.001 * 24.0 - 1.0), 2e-6);
    FJ_CHECK_NEAR(out[signal_index("r5")], 0.0, 0.0);
}

static void test_partial_and_bad_reads(void)
{
    fj_config_t cfg;
    fj_config_default(&cfg);
    FJ_CHECK(fj_loop_init(&loop_buf, &cfg) == FJ_OK);
    fj_sensor_sample_t s;
    s.link_counts = 0;
    s.motor_counts = 0;
    s.current_code = 2048U;
    float u = 0.0F;
    FJ_CHECK(fj_loop_step(&loop_buf, &s, &u) == FJ_OK);
    float out[4] = {-1.0F, -1.0F, -1.0F, -1.0F};
    FJ_CHECK(fj_signals_read(&loop_buf, out, 3U) == 3U);
    FJ_CHECK(same_float(out[0], loop_buf.t));
    FJ_CHECK(same_float(out[1], loop_buf.y_r));
    FJ_CHECK(same_float(out[2], loop_buf.y_r_dot));
    FJ_CHECK_NEAR(out[3], -1.0, 0.0);
    FJ_CHECK(fj_signals_read(&loop_buf, out, 0U) == 0U);
    FJ_CHECK(fj_signals_read(NULL, out, 3U) == 0U);
    FJ_CHECK(fj_signals_read(&loop_buf, NULL, 3U) == 0U);
    FJ_CHECK_NEAR(out[3], -1.0, 0.0);
}

/* fj_signal_find and fj_signal_value: one signal by name and index, as the drive's telemetry reads it. */
static void test_find_and_value(void)
{
    fj_config_t cfg;
    fj_config_default(&cfg);
    FJ_CHECK(fj_loop_init(&loop_buf, &cfg) == FJ_OK);
    fj_sensor_sample_t s = {40, -30, 2100U};
    float u = 0.0F;
    FJ_CHECK(fj_loop_step(&loop_buf, &s, &u) == FJ_OK);
    uint32_t i = 12345U;
    FJ_CHECK(fj_signal_find("y_r", &i) == FJ_OK);
    FJ_CHECK(i == 1U);
    FJ_CHECK(same_float(fj_signal_value(&loop_buf, i), loop_buf.y_r));
    FJ_CHECK(fj_signal_find("v", &i) == FJ_OK);
    FJ_CHECK(same_float(fj_signal_value(&loop_buf, i), loop_buf.ctrl.sig.v));
    i = 12345U;
    FJ_CHECK(fj_signal_find("no_such_signal", &i) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(i == 12345U);
    FJ_CHECK(fj_signal_find(NULL, &i) == FJ_ERR_NULL);
    FJ_CHECK(fj_signal_find("v", NULL) == FJ_ERR_NULL);
    FJ_CHECK_NEAR(fj_signal_value(&loop_buf, fj_signal_count()), 0.0, 0.0);
    FJ_CHECK_NEAR(fj_signal_value(NULL, 0U), 0.0, 0.0);
}

int main(void)
{
    FJ_RUN(test_table);
    FJ_RUN(test_read_returns_loop_values);
    FJ_RUN(test_partial_and_bad_reads);
    FJ_RUN(test_find_and_value);
    return FJ_TEST_END();
}
