/* Black-box tests of fj_drive_config: the drive's settings and the one table the parameter service
 * serves by wire index (the core's entries with the drive's first four between 46 and 47, its fifth last).
 *
 * No branch of fj_drive_config.c is left untaken. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "fj_drive_config.h"
#include "fj_test.h"

/* The wire order, as on CAN and in protocol/vectors: it must never change. */
static const char *const wire_names[] = {
    "control.rate_hz",
    "controller.c1",
    "controller.c2",
    "controller.c3",
    "controller.c4",
    "controller.c5",
    "controller.eta2",
    "controller.eta4",
    "controller.eta5",
    "controller.sigma2",
    "controller.sigma4",
    "controller.sigma5",
    "controller.omega",
    "controller.zeta",
    "controller.lpf_omega",
    "controller.u_N",
    "controller.discretisation",
    "controller.scaling",
    "controller.fls",
    "controller.lambda_comp",
    "nominal.K",
    "nominal.J1",
    "nominal.N",
    "nominal.Kt",
    "nominal.J2",
    "nominal.L",
    "reference.amplitude",
    "reference.omega",
    "reference.phase",
    "reference.offset",
    "reference.blend_s",
    "control.law",
    "pid.kp_link",
    "pid.ki_link",
    "pid.kd_link",
    "pid.kp_motor",
    "pid.kd_motor",
    "pid.kp_current",
    "pid.ki_current",
    "pid.i_max",
    "sensors.encoder_cpr_link",
    "sensors.encoder_cpr_motor",
    "sensors.adc_bits",
    "sensors.adc_range_a",
    "estimator.omega_link",
    "estimator.omega_motor",
    "estimator.method",
    "drive.node",
    "drive.sensor_timeout_periods",
    "drive.heartbeat_hz",
    "drive.telemetry_divider",
    "controller.variant",
    "controller.theta_max",
    "controller.ff5",
    "controller.lambda_rate",
    "nominal.R",
    "nominal.Kb",
    "nominal.F1",
    "nominal.F2",
    "nominal.m",
    "nominal.d",
    "nominal.g",
    "estimator.obs_q_w1",
    "estimator.obs_q_w2",
    "estimator.obs_q_d1",
    "estimator.obs_q_d2",
    "estimator.obs_r_link",
    "estimator.obs_r_motor",
    "estimator.obs_delay_s",
    "drive.host_timeout_ms",
};

#define N_WIRE (sizeof wire_names / sizeof wire_names[0])

static void test_wire_order_is_fixed(void)
{
    FJ_CHECK(fj_drive_param_count() == N_WIRE);
    FJ_CHECK(fj_drive_param_count() == fj_param_count() + 5U); /* every entry of both tables once */
    for (uint32_t i = 0U; i < N_WIRE; i++) {
        const fj_param_info_t *info = fj_drive_param_info(i);
        FJ_CHECK((info != NULL) && (strcmp(info->name, wire_names[i]) == 0));
        uint32_t found = 9999U;
        FJ_CHECK(fj_drive_param_find(wire_names[i], &found) == FJ_OK);
        FJ_CHECK(found == i);
    }
    FJ_CHECK(fj_drive_param_info((uint32_t)N_WIRE) == NULL);
    FJ_CHECK(strcmp(fj_drive_param_info(FJ_DRIVE_PARAM_FIRST)->name, "drive.node") == 0);
    /* Core indices map to wire indices around the drive's block. */
    FJ_CHECK(fj_drive_param_of_core(0U) == 0U);
    FJ_CHECK(fj_drive_param_of_core(46U) == 46U);
    FJ_CHECK(fj_drive_param_of_core(47U) == 51U);
    FJ_CHECK(strcmp(fj_param_info(47U)->name, fj_drive_param_info(51U)->name) == 0);
    FJ_CHECK(fj_drive_param_of_core(fj_param_count() - 1U) == 68U);
    FJ_CHECK(fj_drive_param_of_core(fj_param_count()) == UINT32_MAX); /* no such core entry on the wire */
}

static void test_find_errors(void)
{
    uint32_t i = 77U;
    FJ_CHECK(fj_drive_param_find("drive.no_such", &i) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(i == 77U);
    FJ_CHECK(fj_drive_param_find(NULL, &i) == FJ_ERR_NULL);
    FJ_CHECK(fj_drive_param_find("drive.node", NULL) == FJ_ERR_NULL);
}

static void test_defaults_set_and_get(void)
{
    fj_drive_config_t cfg;
    fj_drive_config_default(&cfg);
    fj_drive_config_default(NULL); /* ignored */
    FJ_CHECK(cfg.drive.node == 1U);
    FJ_CHECK(cfg.drive.sensor_timeout_periods == 3U);
    FJ_CHECK_NEAR(cfg.drive.heartbeat_hz, 10.0, 0.0);
    FJ_CHECK(cfg.drive.telemetry_divider == 4U);
    FJ_CHECK_NEAR(cfg.drive.host_timeout_ms, 0.0, 0.0); /* off unless a board or a host sets one */
    FJ_CHECK(fj_drive_config_check(&cfg, NULL) == FJ_OK);
    FJ_CHECK(fj_drive_config_size() == sizeof(fj_drive_config_t));
    uint32_t i = 0U;
    /* A drive parameter lands in cfg.drive, a core one in cfg.core. */
    FJ_CHECK(fj_drive_param_find("drive.sensor_timeout_periods", &i) == FJ_OK);
    FJ_CHECK(fj_drive_param_set(&cfg, i, 4.0F) == FJ_OK);
    FJ_CHECK(cfg.drive.sensor_timeout_periods == 4U);
    float v = 0.0F;
    FJ_CHECK(fj_drive_param_get(&cfg, i, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 4.0, 0.0);
    FJ_CHECK(fj_drive_param_set(&cfg, i, 0.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_drive_param_set(&cfg, i, 2.5F) == FJ_ERR_NOT_INTEGER);
    FJ_CHECK(cfg.drive.sensor_timeout_periods == 4U);
    FJ_CHECK(fj_drive_param_validate(i, 5.0F) == FJ_OK);
    FJ_CHECK(fj_drive_param_find("drive.host_timeout_ms", &i) == FJ_OK); /* the drive's second segment */
    FJ_CHECK(i == 69U);
    FJ_CHECK(fj_drive_param_set(&cfg, i, 250.0F) == FJ_OK);
    FJ_CHECK_NEAR(cfg.drive.host_timeout_ms, 250.0, 0.0);
    FJ_CHECK(fj_drive_param_set(&cfg, i, -1.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_drive_param_find("controller.ff5", &i) == FJ_OK);
    FJ_CHECK(i > FJ_DRIVE_PARAM_FIRST);
    FJ_CHECK(fj_drive_param_set(&cfg, i, 0.25F) == FJ_OK);
    FJ_CHECK_NEAR(cfg.core.controller.ff5, 0.25, 0.0);
    FJ_CHECK(fj_drive_param_get(&cfg, i, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 0.25, 0.0);
    FJ_CHECK(fj_drive_param_set(&cfg, (uint32_t)N_WIRE, 1.0F) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(fj_drive_param_get(&cfg, (uint32_t)N_WIRE, &v) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(fj_drive_param_validate((uint32_t)N_WIRE, 1.0F) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(fj_drive_param_set(NULL, 0U, 1.0F) == FJ_ERR_NULL);
    FJ_CHECK(fj_drive_param_get(NULL, 0U, &v) == FJ_ERR_NULL);
    FJ_CHECK(fj_drive_param_get(&cfg, 0U, NULL) == FJ_ERR_NULL);
}

static void test_check_names_the_wire_index(void)
{
    fj_drive_config_t cfg;
    fj_drive_config_default(&cfg);
    uint32_t bad = 0U;
    FJ_CHECK(fj_drive_config_check(NULL, &bad) == FJ_ERR_NULL);
    cfg.drive.node = 0U; /* a drive parameter out of range */
    FJ_CHECK(fj_drive_config_check(&cfg, &bad) == FJ_ERR_RANGE);
    FJ_CHECK(bad == FJ_DRIVE_PARAM_FIRST);
    fj_drive_config_default(&cfg);
    cfg.core.controller.theta_max = -1.0F; /* a core parameter beyond the drive's block */
    FJ_CHECK(fj_drive_config_check(&cfg, &bad) == FJ_ERR_RANGE);
    FJ_CHECK(strcmp(fj_drive_param_info(bad)->name, "controller.theta_max") == 0);
    fj_drive_config_default(&cfg);
    cfg.core.controller.c1 = 1.0e6F; /* in range, but unstable at 1 kHz: fj_config_check's combinations */
    FJ_CHECK(fj_drive_config_check(&cfg, &bad) == FJ_ERR_UNSTABLE);
    FJ_CHECK(strcmp(fj_drive_param_info(bad)->name, "controller.c1") == 0);
}

static void test_apply_settings(void)
{
    fj_drive_config_t cfg;
    fj_drive_config_default(&cfg);
    const fj_drive_setting_t good[] = {
        {"controller.c1", 40.0F}, {"drive.telemetry_divider", 0.0F}, {"controller.variant", 1.0F}};
    FJ_CHECK(fj_drive_config_apply(&cfg, good, 3U, NULL) == FJ_OK);
    FJ_CHECK_NEAR(cfg.core.controller.c1, 40.0, 0.0);
    FJ_CHECK(cfg.drive.telemetry_divider == 0U);
    FJ_CHECK(cfg.core.controller.variant == 1U);
    const fj_drive_setting_t bad[] = {{"controller.c2", 20.0F}, {"no.such", 1.0F}, {"controller.c3", 30.0F}};
    uint32_t at = 99U;
    FJ_CHECK(fj_drive_config_apply(&cfg, bad, 3U, &at) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(at == 1U);
    FJ_CHECK_NEAR(cfg.core.controller.c2, 20.0, 0.0); /* the ones before stay applied */
    const fj_drive_setting_t out_of_range[] = {{"drive.node", 64.0F}};
    FJ_CHECK(fj_drive_config_apply(&cfg, out_of_range, 1U, NULL) == FJ_ERR_RANGE);
    FJ_CHECK(fj_drive_config_apply(&cfg, out_of_range, 1U, &at) == FJ_ERR_RANGE);
    FJ_CHECK(at == 0U);
    FJ_CHECK(fj_drive_config_apply(&cfg, NULL, 0U, NULL) == FJ_OK);
    FJ_CHECK(fj_drive_config_apply(&cfg, NULL, 1U, NULL) == FJ_ERR_NULL);
    FJ_CHECK(fj_drive_config_apply(NULL, good, 1U, NULL) == FJ_ERR_NULL);
}

int main(void)
{
    FJ_RUN(test_wire_order_is_fixed);
    FJ_RUN(test_find_errors);
    FJ_RUN(test_defaults_set_and_get);
    FJ_RUN(test_check_names_the_wire_index);
    FJ_RUN(test_apply_settings);
    return FJ_TEST_END();
}
