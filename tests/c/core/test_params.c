/*
 * Black-box tests of fj_params (fj_params.h): the table (unique names, lookup, metadata), that each
 * name writes exactly the fj_config_t member it names, round trips per type, integer and range
 * checks (open and closed ends), non-finite values, unknown indices and names, and that a rejected
 * set leaves the configuration untouched.
 *
 * Unreachable branches of fj_params.c (documented here as the task asks):
 *  - fj_param_validate(): no entry of the table has FJ_PARAM_MAX_OPEN, so its "value >= max" arm
 *    cannot be reached through the public API;
 *  - fj_param_set() and fj_param_get(): the implicit "default" exit of the switch on the entry's
 *    type — every entry of the table has one of the four fj_param_type_t values.
 */
#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "fj_loop.h"
#include "fj_params.h"
#include "fj_test.h"

typedef struct {
    const char *name;
    void *member;
    fj_param_type_t type;
} expected_t;

static fj_config_t cfg_buf;

/* Every parameter of the core (fj_config_t), with the member its name refers to (the drive's own: drive/test_drive_config.c). */
static const expected_t expected[] = {
    {"control.rate_hz", &cfg_buf.rate_hz, FJ_PARAM_FLOAT},
    {"controller.c1", &cfg_buf.controller.c1, FJ_PARAM_FLOAT},
    {"controller.c2", &cfg_buf.controller.c2, FJ_PARAM_FLOAT},
    {"controller.c3", &cfg_buf.controller.c3, FJ_PARAM_FLOAT},
    {"controller.c4", &cfg_buf.controller.c4, FJ_PARAM_FLOAT},
    {"controller.c5", &cfg_buf.controller.c5, FJ_PARAM_FLOAT},
    {"controller.eta2", &cfg_buf.controller.eta2, FJ_PARAM_FLOAT},
    {"controller.eta4", &cfg_buf.controller.eta4, FJ_PARAM_FLOAT},
    {"controller.eta5", &cfg_buf.controller.eta5, FJ_PARAM_FLOAT},
    {"controller.sigma2", &cfg_buf.controller.sigma2, FJ_PARAM_FLOAT},
    {"controller.sigma4", &cfg_buf.controller.sigma4, FJ_PARAM_FLOAT},
    {"controller.sigma5", &cfg_buf.controller.sigma5, FJ_PARAM_FLOAT},
    {"controller.omega", &cfg_buf.controller.omega, FJ_PARAM_FLOAT},
    {"controller.zeta", &cfg_buf.controller.zeta, FJ_PARAM_FLOAT},
    {"controller.lpf_omega", &cfg_buf.controller.lpf_omega, FJ_PARAM_FLOAT},
    {"controller.u_N", &cfg_buf.controller.u_N, FJ_PARAM_FLOAT},
    {"controller.discretisation", &cfg_buf.controller.discretisation, FJ_PARAM_ENUM},
    {"controller.scaling", &cfg_buf.controller.scaling, FJ_PARAM_BOOL},
    {"controller.fls", &cfg_buf.controller.fls, FJ_PARAM_BOOL},
    {"controller.lambda_comp", &cfg_buf.controller.lambda_comp, FJ_PARAM_BOOL},
    {"nominal.K", &cfg_buf.nominal.K, FJ_PARAM_FLOAT},
    {"nominal.J1", &cfg_buf.nominal.J1, FJ_PARAM_FLOAT},
    {"nominal.N", &cfg_buf.nominal.N, FJ_PARAM_FLOAT},
    {"nominal.Kt", &cfg_buf.nominal.Kt, FJ_PARAM_FLOAT},
    {"nominal.J2", &cfg_buf.nominal.J2, FJ_PARAM_FLOAT},
    {"nominal.L", &cfg_buf.nominal.L, FJ_PARAM_FLOAT},
    {"reference.amplitude", &cfg_buf.reference.amplitude, FJ_PARAM_FLOAT},
    {"reference.omega", &cfg_buf.reference.omega, FJ_PARAM_FLOAT},
    {"reference.phase", &cfg_buf.reference.phase, FJ_PARAM_FLOAT},
    {"reference.offset", &cfg_buf.reference.offset, FJ_PARAM_FLOAT},
    {"reference.blend_s", &cfg_buf.reference.blend_s, FJ_PARAM_FLOAT},
    {"control.law", &cfg_buf.law, FJ_PARAM_ENUM},
    {"pid.kp_link", &cfg_buf.pid.kp_link, FJ_PARAM_FLOAT},
    {"pid.ki_link", &cfg_buf.pid.ki_link, FJ_PARAM_FLOAT},
    {"pid.kd_link", &cfg_buf.pid.kd_link, FJ_PARAM_FLOAT},
    {"pid.kp_motor", &cfg_buf.pid.kp_motor, FJ_PARAM_FLOAT},
    {"pid.kd_motor", &cfg_buf.pid.kd_motor, FJ_PARAM_FLOAT},
    {"pid.kp_current", &cfg_buf.pid.kp_current, FJ_PARAM_FLOAT},
    {"pid.ki_current", &cfg_buf.pid.ki_current, FJ_PARAM_FLOAT},
    {"pid.i_max", &cfg_buf.pid.i_max, FJ_PARAM_FLOAT},
    {"sensors.encoder_cpr_link", &cfg_buf.sensors.encoder_cpr_link, FJ_PARAM_UINT},
    {"sensors.encoder_cpr_motor", &cfg_buf.sensors.encoder_cpr_motor, FJ_PARAM_UINT},
    {"sensors.adc_bits", &cfg_buf.sensors.adc_bits, FJ_PARAM_UINT},
    {"sensors.adc_range_a", &cfg_buf.sensors.adc_range_a, FJ_PARAM_FLOAT},
    {"estimator.omega_link", &cfg_buf.estimator.omega_link, FJ_PARAM_FLOAT},
    {"estimator.omega_motor", &cfg_buf.estimator.omega_motor, FJ_PARAM_FLOAT},
    {"estimator.method", &cfg_buf.estimator.method, FJ_PARAM_ENUM},
    {"controller.variant", &cfg_buf.controller.variant, FJ_PARAM_ENUM},
    {"controller.theta_max", &cfg_buf.controller.theta_max, FJ_PARAM_FLOAT},
    {"controller.ff5", &cfg_buf.controller.ff5, FJ_PARAM_FLOAT},
    {"controller.lambda_rate", &cfg_buf.controller.lambda_rate, FJ_PARAM_FLOAT},
    {"nominal.R", &cfg_buf.nominal.R, FJ_PARAM_FLOAT},
    {"nominal.Kb", &cfg_buf.nominal.Kb, FJ_PARAM_FLOAT},
    {"nominal.F1", &cfg_buf.nominal.F1, FJ_PARAM_FLOAT},
    {"nominal.F2", &cfg_buf.nominal.F2, FJ_PARAM_FLOAT},
    {"nominal.m", &cfg_buf.nominal.m, FJ_PARAM_FLOAT},
    {"nominal.d", &cfg_buf.nominal.d, FJ_PARAM_FLOAT},
    {"nominal.g", &cfg_buf.nominal.g, FJ_PARAM_FLOAT},
    {"estimator.obs_q_w1", &cfg_buf.estimator.obs_q_w1, FJ_PARAM_FLOAT},
    {"estimator.obs_q_w2", &cfg_buf.estimator.obs_q_w2, FJ_PARAM_FLOAT},
    {"estimator.obs_q_d1", &cfg_buf.estimator.obs_q_d1, FJ_PARAM_FLOAT},
    {"estimator.obs_q_d2", &cfg_buf.estimator.obs_q_d2, FJ_PARAM_FLOAT},
    {"estimator.obs_r_link", &cfg_buf.estimator.obs_r_link, FJ_PARAM_FLOAT},
    {"estimator.obs_r_motor", &cfg_buf.estimator.obs_r_motor, FJ_PARAM_FLOAT},
    {"estimator.obs_delay_s", &cfg_buf.estimator.obs_delay_s, FJ_PARAM_FLOAT},
};
#define N_EXPECTED ((uint32_t)(sizeof expected / sizeof expected[0]))

static uint32_t index_of(const char *name)
{
    uint32_t i = 0xFFFFFFFFU;
    FJ_CHECK(fj_param_find(name, &i) == FJ_OK);
    return i;
}

static bool same_float(float a, float b) { return memcmp(&a, &b, sizeof a) == 0; }

static void test_table_names(void)
{
    const uint32_t n = fj_param_count();
    FJ_CHECK(n == N_EXPECTED);
    FJ_CHECK(fj_param_info(n) == NULL);
    FJ_CHECK(fj_param_info(0xFFFFFFFFU) == NULL);
    for (uint32_t i = 0U; i < n; i++) {
        const fj_param_info_t *info = fj_param_info(i);
        FJ_CHECK(info != NULL);
        if (info == NULL) {
            continue;
        }
        FJ_CHECK((info->name != NULL) && (info->name[0] != '\0'));
        FJ_CHECK(strchr(info->name, '.') != NULL); /* "section.field" */
        for (uint32_t j = 0U; j < i; j++) {
            FJ_CHECK(strcmp(info->name, fj_param_info(j)->name) != 0);
        }
        uint32_t found = 0xFFFFFFFFU;
        FJ_CHECK(fj_param_find(info->name, &found) == FJ_OK);
        FJ_CHECK(found == i);
        /* Each entry is one this test knows the member of (so a new one needs a test here). */
        bool known = false;
        for (uint32_t k = 0U; k < N_EXPECTED; k++) {
            known = known || (strcmp(info->name, expected[k].name) == 0);
        }
        FJ_CHECK(known);
        if (!known) {
            printf("   untested parameter %s\n", info->name);
        }
        /* Metadata: unit and doc present, min <= max, choices only (and consistently) for enums. */
#ifndef FJ_PARAMS_NO_TEXT /* a drive's image keeps no units and docs (fj_params.c) */
        FJ_CHECK(info->unit != NULL);
        FJ_CHECK((info->doc != NULL) && (info->doc[0] != '\0'));
#endif
        FJ_CHECK(info->min < info->max);
        FJ_CHECK(info->offset < sizeof(fj_config_t));
        FJ_CHECK(info->choices != NULL);
        if (info->type == FJ_PARAM_ENUM) {
            unsigned commas = 0U;
            for (const char *c = info->choices; *c != '\0'; c++) {
                commas += (*c == ',') ? 1U : 0U;
            }
            FJ_CHECK_NEAR(info->min, 0.0, 0.0);
            FJ_CHECK_NEAR((double)commas, (double)info->max, 0.0); /* choices 0..max */
        } else {
            FJ_CHECK(info->choices[0] == '\0');
        }
        if (info->type == FJ_PARAM_BOOL) {
            FJ_CHECK_NEAR(info->min, 0.0, 0.0);
            FJ_CHECK_NEAR(info->max, 1.0, 0.0);
        }
    }
    /* The published order is the wire index (append only): the first entries are fixed. */
    FJ_CHECK(index_of("control.rate_hz") == 0U);
    FJ_CHECK(index_of("controller.c1") == 1U);
    /* Enum choices by name. */
    FJ_CHECK(strcmp(fj_param_info(index_of("controller.discretisation"))->choices, "euler,zoh,tustin") == 0);
    FJ_CHECK(strcmp(fj_param_info(index_of("estimator.method"))->choices,
                    "backward_euler,tustin,tracking_loop,observer") == 0);
    FJ_CHECK(strcmp(fj_param_info(index_of("control.law"))->choices, "backstepping,pid") == 0);
}

static void test_find_errors(void)
{
    uint32_t i = 77U;
    FJ_CHECK(fj_param_find("controller.c9", &i) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(fj_param_find("", &i) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(fj_param_find("controller.c1 ", &i) == FJ_ERR_UNKNOWN_PARAM); /* exact names only */
    FJ_CHECK(fj_param_find("CONTROLLER.C1", &i) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(fj_param_find("c1", &i) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(i == 77U);
    FJ_CHECK(fj_param_find(NULL, &i) == FJ_ERR_NULL);
    FJ_CHECK(fj_param_find("controller.c1", NULL) == FJ_ERR_NULL);
    FJ_CHECK(fj_param_find("controller.c", &i) == FJ_ERR_UNKNOWN_PARAM); /* a prefix is not a name */
}

static void test_name_equal(void)
{
    FJ_CHECK(fj_name_equal("", ""));
    FJ_CHECK(fj_name_equal("nominal.K", "nominal.K"));
    FJ_CHECK(!fj_name_equal("nominal.K", "nominal.Kt"));
    FJ_CHECK(!fj_name_equal("nominal.Kt", "nominal.K"));
    FJ_CHECK(!fj_name_equal("a", ""));
    FJ_CHECK(!fj_name_equal("", "a"));
    FJ_CHECK(!fj_name_equal("ab", "ac"));
}

/* A valid non-default value for each entry: the documented maximum (closed) for integers, or a
 * value strictly inside the range for floats. */
static float probe_value(const fj_param_info_t *info)
{
    if (info->type != FJ_PARAM_FLOAT) {
        return info->max;
    }
    return info->min + 0.375F * (info->max - info->min);
}

static void test_each_name_writes_its_member(void)
{
    FJ_CHECK(fj_param_count() == N_EXPECTED);
    for (uint32_t k = 0U; k < N_EXPECTED; k++) {
        fj_config_default(&cfg_buf);
        fj_config_t before;
        memcpy(&before, &cfg_buf, sizeof before);
        uint32_t i = 0U;
        FJ_CHECK(fj_param_find(expected[k].name, &i) == FJ_OK);
        const fj_param_info_t *info = fj_param_info(i);
        if (info == NULL) {
            continue;
        }
        FJ_CHECK(info->type == expected[k].type);
        const float value = probe_value(info);
        FJ_CHECK(fj_param_set(&cfg_buf, i, value) == FJ_OK);
        /* Apply the same change by hand to the copy: the two must then be byte-identical,
         * i.e. the set touched exactly this member. */
        unsigned char *hand =
            (unsigned char *)&before + ((unsigned char *)expected[k].member - (unsigned char *)&cfg_buf);
        switch (expected[k].type) {
        case FJ_PARAM_FLOAT:
            memcpy(hand, &value, sizeof value);
            break;
        case FJ_PARAM_UINT:
        case FJ_PARAM_ENUM: {
            const uint32_t u = (uint32_t)value;
            memcpy(hand, &u, sizeof u);
            break;
        }
        case FJ_PARAM_BOOL: {
            const bool b = true;
            memcpy(hand, &b, sizeof b);
            break;
        }
        }
        FJ_CHECK(memcmp(&before, &cfg_buf, sizeof before) == 0);
        float back = -1.0F;
        FJ_CHECK(fj_param_get(&cfg_buf, i, &back) == FJ_OK);
        FJ_CHECK(same_float(back, value));
    }
}

static void test_round_trip_per_type(void)
{
    fj_config_t cfg;
    fj_config_default(&cfg);
    float v = 0.0F;
    /* float */
    const uint32_t c1 = index_of("controller.c1");
    FJ_CHECK(fj_param_set(&cfg, c1, 40.25F) == FJ_OK);
    FJ_CHECK_NEAR(cfg.controller.c1, 40.25, 0.0);
    FJ_CHECK(fj_param_get(&cfg, c1, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 40.25, 0.0);
    const uint32_t amp = index_of("reference.amplitude");
    FJ_CHECK(fj_param_set(&cfg, amp, -0.125F) == FJ_OK);
    FJ_CHECK(fj_param_get(&cfg, amp, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, -0.125, 0.0);
    /* uint */
    const uint32_t bits = index_of("sensors.adc_bits");
    FJ_CHECK(fj_param_get(&cfg, bits, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 12.0, 0.0); /* the default */
    FJ_CHECK(fj_param_set(&cfg, bits, 14.0F) == FJ_OK);
    FJ_CHECK(cfg.sensors.adc_bits == 14U);
    FJ_CHECK(fj_param_get(&cfg, bits, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 14.0, 0.0);
    const uint32_t cpr = index_of("sensors.encoder_cpr_motor");
    FJ_CHECK(fj_param_set(&cfg, cpr, 16777216.0F) == FJ_OK); /* closed max 2^24 */
    FJ_CHECK(cfg.sensors.encoder_cpr_motor == 16777216U);
    FJ_CHECK(fj_param_get(&cfg, cpr, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 16777216.0, 0.0);
    /* bool */
    const uint32_t fls = index_of("controller.fls");
    FJ_CHECK(fj_param_get(&cfg, fls, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 1.0, 0.0); /* default on */
    FJ_CHECK(fj_param_set(&cfg, fls, 0.0F) == FJ_OK);
    FJ_CHECK(!cfg.controller.fls);
    FJ_CHECK(fj_param_get(&cfg, fls, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 0.0, 0.0);
    FJ_CHECK(fj_param_set(&cfg, fls, 1.0F) == FJ_OK);
    FJ_CHECK(cfg.controller.fls);
    FJ_CHECK(fj_param_get(&cfg, fls, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 1.0, 0.0);
    /* enum */
    const uint32_t disc = index_of("controller.discretisation");
    FJ_CHECK(fj_param_get(&cfg, disc, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 0.0, 0.0); /* euler */
    FJ_CHECK(fj_param_set(&cfg, disc, 2.0F) == FJ_OK);
    FJ_CHECK(cfg.controller.discretisation == (uint32_t)FJ_DISC_TUSTIN);
    FJ_CHECK(fj_param_get(&cfg, disc, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 2.0, 0.0);
    const uint32_t method = index_of("estimator.method");
    FJ_CHECK(fj_param_set(&cfg, method, 1.0F) == FJ_OK);
    FJ_CHECK(cfg.estimator.method == (uint32_t)FJ_VEL_TUSTIN);
    const uint32_t law = index_of("control.law");
    FJ_CHECK(fj_param_set(&cfg, law, 1.0F) == FJ_OK);
    FJ_CHECK(cfg.law == (uint32_t)FJ_LAW_PID);
    FJ_CHECK(fj_param_get(&cfg, law, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 1.0, 0.0);
    FJ_CHECK(fj_param_set(&cfg, law, 2.0F) == FJ_ERR_RANGE);
    /* A PID gain may be 0 (closed min), the current-loop gain may not (open min). */
    FJ_CHECK(fj_param_set(&cfg, index_of("pid.ki_link"), 0.0F) == FJ_OK);
    FJ_CHECK(fj_param_set(&cfg, index_of("pid.kp_current"), 0.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_set(&cfg, index_of("pid.ki_link"), -1.0F) == FJ_ERR_RANGE);
}

static void test_default_config_is_valid(void)
{
    fj_config_t cfg;
    fj_config_default(&cfg);
    for (uint32_t i = 0U; i < fj_param_count(); i++) {
        float v = NAN;
        FJ_CHECK(fj_param_get(&cfg, i, &v) == FJ_OK);
        FJ_CHECK(fj_param_validate(i, v) == FJ_OK);
    }
}

static void test_validate_integers(void)
{
    const uint32_t bits = index_of("sensors.adc_bits");
    const uint32_t disc = index_of("controller.discretisation");
    const uint32_t fls = index_of("controller.fls");
    FJ_CHECK(fj_param_validate(bits, 12.5F) == FJ_ERR_NOT_INTEGER);
    FJ_CHECK(fj_param_validate(bits, 12.000001F) == FJ_ERR_NOT_INTEGER);
    FJ_CHECK(fj_param_validate(disc, 1.5F) == FJ_ERR_NOT_INTEGER);
    FJ_CHECK(fj_param_validate(disc, -0.5F) == FJ_ERR_NOT_INTEGER);
    FJ_CHECK(fj_param_validate(fls, 0.5F) == FJ_ERR_NOT_INTEGER);
    FJ_CHECK(fj_param_validate(fls, 0.999F) == FJ_ERR_NOT_INTEGER);
    /* Whole numbers outside the range are a range error, not an integer error. */
    FJ_CHECK(fj_param_validate(disc, 3.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(disc, -1.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(fls, 2.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(fls, -1.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(index_of("estimator.method"), 4.0F) == FJ_ERR_RANGE);
    /* A float parameter takes fractions. */
    FJ_CHECK(fj_param_validate(index_of("controller.c2"), 12.5F) == FJ_OK);
}

static void test_validate_range_ends(void)
{
    const uint32_t rate = index_of("control.rate_hz");    /* [10, 1e5], both closed */
    const uint32_t c1 = index_of("controller.c1");        /* (0, 1e9] */
    const uint32_t zeta = index_of("controller.zeta");    /* (0, 1] */
    const uint32_t bits = index_of("sensors.adc_bits");   /* [2, 16] */
    const uint32_t blend = index_of("reference.blend_s"); /* [0, 3600] */
    FJ_CHECK(fj_param_validate(rate, 10.0F) == FJ_OK);
    FJ_CHECK(fj_param_validate(rate, 9.999999F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(rate, 100000.0F) == FJ_OK);
    FJ_CHECK(fj_param_validate(rate, 100000.01F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(c1, 0.0F) == FJ_ERR_RANGE); /* open */
    FJ_CHECK(fj_param_validate(c1, -0.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(c1, FLT_MIN) == FJ_OK);
    FJ_CHECK(fj_param_validate(c1, 1.0e9F) == FJ_OK); /* closed */
    FJ_CHECK(fj_param_validate(c1, 1.1e9F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(zeta, 1.0F) == FJ_OK);
    FJ_CHECK(fj_param_validate(zeta, 1.0000001F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(zeta, 0.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(bits, 2.0F) == FJ_OK);
    FJ_CHECK(fj_param_validate(bits, 1.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(bits, 16.0F) == FJ_OK);
    FJ_CHECK(fj_param_validate(bits, 17.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_validate(blend, 0.0F) == FJ_OK); /* closed min 0 */
    FJ_CHECK(fj_param_validate(blend, -1.0e-6F) == FJ_ERR_RANGE);
}

static void test_validate_non_finite_and_unknown(void)
{
    const uint32_t c1 = index_of("controller.c1");
    const uint32_t bits = index_of("sensors.adc_bits");
    FJ_CHECK(fj_param_validate(c1, NAN) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_param_validate(c1, INFINITY) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_param_validate(bits, -INFINITY) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_param_validate(bits, NAN) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_param_validate(fj_param_count(), 1.0F) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(fj_param_validate(0xFFFFFFFFU, 1.0F) == FJ_ERR_UNKNOWN_PARAM);
}

static void test_rejected_set_leaves_config_unchanged(void)
{
    fj_config_t cfg;
    fj_config_t copy;
    fj_config_default(&cfg);
    memcpy(&copy, &cfg, sizeof cfg);
    FJ_CHECK(fj_param_set(&cfg, index_of("controller.c1"), NAN) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_param_set(&cfg, index_of("controller.c1"), -1.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_set(&cfg, index_of("controller.zeta"), 1.5F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_set(&cfg, index_of("sensors.adc_bits"), 8.5F) == FJ_ERR_NOT_INTEGER);
    FJ_CHECK(fj_param_set(&cfg, index_of("controller.scaling"), 0.5F) == FJ_ERR_NOT_INTEGER);
    FJ_CHECK(fj_param_set(&cfg, index_of("estimator.method"), 7.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_param_set(&cfg, fj_param_count(), 1.0F) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(memcmp(&copy, &cfg, sizeof cfg) == 0);
    FJ_CHECK(fj_param_set(NULL, 0U, 1000.0F) == FJ_ERR_NULL);
}

static void test_get_errors(void)
{
    fj_config_t cfg;
    fj_config_default(&cfg);
    float v = 3.0F;
    FJ_CHECK(fj_param_get(&cfg, fj_param_count(), &v) == FJ_ERR_UNKNOWN_PARAM);
    FJ_CHECK(fj_param_get(NULL, 0U, &v) == FJ_ERR_NULL);
    FJ_CHECK(fj_param_get(&cfg, 0U, NULL) == FJ_ERR_NULL);
    FJ_CHECK_NEAR(v, 3.0, 0.0);
    FJ_CHECK(fj_param_get(&cfg, 0U, &v) == FJ_OK);
    FJ_CHECK_NEAR(v, 1000.0, 0.0); /* default rate */
}

int main(void)
{
    FJ_RUN(test_table_names);
    FJ_RUN(test_find_errors);
    FJ_RUN(test_name_equal);
    FJ_RUN(test_each_name_writes_its_member);
    FJ_RUN(test_round_trip_per_type);
    FJ_RUN(test_default_config_is_valid);
    FJ_RUN(test_validate_integers);
    FJ_RUN(test_validate_range_ends);
    FJ_RUN(test_validate_non_finite_and_unknown);
    FJ_RUN(test_rejected_set_leaves_config_unchanged);
    FJ_RUN(test_get_errors);
    return FJ_TEST_END();
}
