/*
 * Black-box tests of fj_loop (fj_loop.h) and of the PID baseline it can run (fj_pid.h): defaults,
 * fj_config_check culprit indices, sensor decoding, speed from counts, int32 extremes, the
 * wiring of reference and law, errors and sizes.
 *
 * Unreachable branches of fj_loop.c (documented here as the task asks):
 *  - controller_field_index(): "field == NULL" and "strcmp(field, "Ts") == 0" — fj_controller_check
 *    always names a field on failure, and Ts = 1 / rate_hz with rate_hz in [10, 1e5] is positive,
 *    finite and < 2; and the "name too long" fallback — the longest field ("discretisation")
 *    fits the 40-byte buffer.
 *  - fj_config_check(): the fj_pid_init() failure — every value it checks (pid.* gains,
 *    nominal.N, controller.u_N, rate_hz) has already passed the table's ranges.
 *  - fj_loop_init(): the "st == FJ_OK" false arms after the check — fj_controller_init,
 *    fj_pid_init, fj_reference_init and fj_velocity_init re-check values fj_config_check accepted.
 */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "fj_lab_config.h"
#include "fj_loop.h"
#include "fj_params.h"
#include "fj_pid.h"
#include "fj_test.h"

#define TWO_PI 6.283185307179586

static uint32_t index_of(const char *name)
{
    uint32_t i = 0xFFFFFFFFU;
    FJ_CHECK(fj_param_find(name, &i) == FJ_OK);
    return i;
}

static bool same_bytes(const void *a, const void *b, size_t n) { return memcmp(a, b, n) == 0; }

static fj_sensor_sample_t sample(int32_t link, int32_t motor, uint16_t code)
{
    fj_sensor_sample_t s;
    s.link_counts = link;
    s.motor_counts = motor;
    s.current_code = code;
    return s;
}

/* ---------------------------------------------------------------------------------------------- */

static void test_config_default(void)
{
    fj_config_t cfg;
    memset(&cfg, 0xFF, sizeof cfg);
    fj_config_default(&cfg);
    FJ_CHECK_NEAR(cfg.rate_hz, 1000.0, 0.0);
    FJ_CHECK(cfg.law == (uint32_t)FJ_LAW_BACKSTEPPING);
    FJ_CHECK_NEAR(cfg.controller.c1, 100.0, 0.0); /* Section IV */
    FJ_CHECK_NEAR(cfg.controller.u_N, 10.0, 0.0);
    FJ_CHECK_NEAR(cfg.nominal.K, 30.0, 0.0);
    FJ_CHECK_NEAR(cfg.nominal.J1, 40.0, 0.0);
    FJ_CHECK_NEAR(cfg.nominal.N, 1.0, 0.0);
    FJ_CHECK_NEAR(cfg.nominal.Kt, 10.0, 0.0);
    FJ_CHECK_NEAR(cfg.nominal.J2, 40.0, 0.0);
    FJ_CHECK_NEAR(cfg.nominal.L, 300.0, 0.0);
    FJ_CHECK_NEAR(cfg.reference.phase, -1.0, 0.0);
    FJ_CHECK(cfg.sensors.encoder_cpr_link == 4096U);
    FJ_CHECK(cfg.sensors.encoder_cpr_motor == 4096U);
    FJ_CHECK(cfg.sensors.adc_bits == 12U);
    FJ_CHECK_NEAR(cfg.sensors.adc_range_a, 5.0, 0.0);
    FJ_CHECK_NEAR(cfg.estimator.omega_link, 1000.0, 0.0);
    FJ_CHECK_NEAR(cfg.estimator.omega_motor, 1000.0, 0.0);
    FJ_CHECK(cfg.estimator.method == (uint32_t)FJ_VEL_BACKWARD_EULER);
    uint32_t bad = 99U;
    FJ_CHECK(fj_config_check(&cfg, &bad) == FJ_OK);
    FJ_CHECK(bad == 0U);
    FJ_CHECK(fj_config_check(&cfg, NULL) == FJ_OK);
    fj_config_default(NULL); /* tolerated */
}

static void expect_culprit(const fj_config_t *cfg, fj_status_t want, uint32_t want_index)
{
    uint32_t bad = 0xFFFFFFFFU;
    FJ_CHECK(fj_config_check(cfg, &bad) == want);
    FJ_CHECK(bad == want_index);
    if (bad != want_index) {
        const fj_param_info_t *got = fj_param_info(bad);
        printf("   expected %s, got %s\n", fj_param_info(want_index)->name, (got != NULL) ? got->name : "?");
    }
    FJ_CHECK(fj_config_check(cfg, NULL) == want);
}

static void test_config_check_culprits(void)
{
    fj_config_t cfg;
    uint32_t bad = 0U;
    FJ_CHECK(fj_config_check(NULL, &bad) == FJ_ERR_NULL);

    /* A value outside its table range: that entry. */
    fj_config_default(&cfg);
    cfg.rate_hz = 5.0F;
    expect_culprit(&cfg, FJ_ERR_RANGE, index_of("control.rate_hz"));
    fj_config_default(&cfg);
    cfg.controller.c4 = 0.0F;
    expect_culprit(&cfg, FJ_ERR_RANGE, index_of("controller.c4"));
    fj_config_default(&cfg);
    cfg.reference.offset = NAN;
    expect_culprit(&cfg, FJ_ERR_NOT_FINITE, index_of("reference.offset"));
    fj_config_default(&cfg);
    cfg.controller.discretisation = 3U;
    expect_culprit(&cfg, FJ_ERR_RANGE, index_of("controller.discretisation"));
    fj_config_default(&cfg);
    cfg.estimator.method = 4U; /* 3 is the observer */
    expect_culprit(&cfg, FJ_ERR_RANGE, index_of("estimator.method"));
    fj_config_default(&cfg);
    cfg.law = 2U;
    expect_culprit(&cfg, FJ_ERR_RANGE, index_of("control.law"));

    /* Combinations. At 10 Hz, c1 Ts = 100 * 0.1 = 10 >= 2: the Euler update of r1 is unstable.
     * Every gain is in range; the code names controller.c1 (the first unstable rate), which is
     * sensible: lowering c1 (or raising the rate) fixes it. */
    fj_config_default(&cfg);
    cfg.rate_hz = 10.0F;
    expect_culprit(&cfg, FJ_ERR_UNSTABLE, index_of("controller.c1"));
    fj_config_default(&cfg);
    cfg.controller.c3 = 2500.0F; /* c3 Ts = 2.5 */
    expect_culprit(&cfg, FJ_ERR_UNSTABLE, index_of("controller.c3"));
    fj_config_default(&cfg);
    cfg.controller.sigma4 = 3000.0F;
    expect_culprit(&cfg, FJ_ERR_UNSTABLE, index_of("controller.sigma4"));
    fj_config_default(&cfg);
    cfg.controller.omega = 2000.0F; /* Euler: omega Ts = 2 >= 2 zeta = 1.8 */
    expect_culprit(&cfg, FJ_ERR_UNSTABLE, index_of("controller.omega"));
    fj_config_default(&cfg);
    cfg.controller.lpf_omega = 1500.0F; /* Euler: 1.5 >= sqrt 2 */
    expect_culprit(&cfg, FJ_ERR_UNSTABLE, index_of("controller.lpf_omega"));
    fj_config_default(&cfg);
    cfg.controller.zeta = 0.5F;
    cfg.controller.omega = 1000.0F; /* 1 >= 2 zeta = 1: the damping or the bandwidth */
    expect_culprit(&cfg, FJ_ERR_UNSTABLE, index_of("controller.omega"));

    /* Chain gains that are not floats point at the nominal plant: g2 = K/(J1 N) overflows when
     * J1 N underflows, g4 = Kt/J2 and g5 = 1/L when J2, L are subnormal. Any of the parameters of
     * the offending ratio is a sensible culprit; the code names the numerator (or L). */
    fj_config_default(&cfg);
    cfg.controller.scaling = true;
    cfg.nominal.J1 = 1.0e-30F;
    cfg.nominal.N = 1.0e-30F;
    uint32_t culprit = 0U;
    FJ_CHECK(fj_config_check(&cfg, &culprit) == FJ_ERR_NOT_FINITE);
    FJ_CHECK((culprit == index_of("nominal.K")) || (culprit == index_of("nominal.J1")) ||
             (culprit == index_of("nominal.N")));
    fj_config_default(&cfg);
    cfg.controller.scaling = true;
    cfg.nominal.J2 = 1.0e-40F;
    FJ_CHECK(fj_config_check(&cfg, &culprit) == FJ_ERR_NOT_FINITE);
    FJ_CHECK((culprit == index_of("nominal.Kt")) || (culprit == index_of("nominal.J2")));
    fj_config_default(&cfg);
    cfg.controller.scaling = true;
    cfg.nominal.L = 1.0e-40F;
    expect_culprit(&cfg, FJ_ERR_NOT_FINITE, index_of("nominal.L"));
    /* u_N g2 g4 g5 overflows although each gain is finite: some nominal parameter. */
    fj_config_default(&cfg);
    cfg.controller.scaling = true;
    cfg.nominal.K = 1.0e9F;
    cfg.nominal.J1 = 1.0e-9F;
    cfg.nominal.Kt = 1.0e9F;
    cfg.nominal.J2 = 1.0e-9F;
    cfg.nominal.L = 1.0e-9F; /* G = 1e18 * 1e18 * 1e9 = inf */
    FJ_CHECK(fj_config_check(&cfg, &culprit) == FJ_ERR_RANGE);
    const fj_param_info_t *info = fj_param_info(culprit);
    FJ_CHECK((info != NULL) && (strncmp(info->name, "nominal.", 8U) == 0));

    /* Speed estimators: the tracking loop needs omega T < 1; 1000 rad/s at 1 kHz is exactly 1. */
    fj_config_default(&cfg);
    cfg.estimator.method = (uint32_t)FJ_VEL_TRACKING_LOOP;
    expect_culprit(&cfg, FJ_ERR_RANGE, index_of("estimator.omega_link"));
    cfg.estimator.omega_link = 300.0F;
    expect_culprit(&cfg, FJ_ERR_RANGE, index_of("estimator.omega_motor"));
    cfg.estimator.omega_motor = 300.0F;
    FJ_CHECK(fj_config_check(&cfg, NULL) == FJ_OK);
    fj_config_default(&cfg);
    cfg.estimator.method = (uint32_t)FJ_VEL_TUSTIN;
    cfg.estimator.omega_motor = 2500.0F; /* Tustin: omega T < 2 */
    expect_culprit(&cfg, FJ_ERR_RANGE, index_of("estimator.omega_motor"));
}

/* ---------------------------------------------------------------------------------------------- */

static void test_init_errors_and_not_ready(void)
{
    fj_config_t cfg;
    fj_loop_t loop;
    fj_config_default(&cfg);
    FJ_CHECK(fj_loop_init(NULL, &cfg) == FJ_ERR_NULL);
    FJ_CHECK(fj_loop_init(&loop, NULL) == FJ_ERR_NULL);
    cfg.rate_hz = 10.0F; /* unstable, see above */
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_ERR_UNSTABLE);
    FJ_CHECK(!loop.ready);
    FJ_CHECK(loop.last_status == FJ_ERR_UNSTABLE);
    const fj_sensor_sample_t s = sample(100, 100, 3000);
    float u = 7.0F;
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_ERR_NOT_READY);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    FJ_CHECK(loop.k == 0U);
    /* Also with the PID law selected. */
    fj_config_default(&cfg);
    cfg.law = (uint32_t)FJ_LAW_PID;
    cfg.estimator.method = (uint32_t)FJ_VEL_TRACKING_LOOP; /* 1000 rad/s at 1 kHz: rejected */
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_ERR_RANGE);
    u = 7.0F;
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_ERR_NOT_READY);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
}

static void test_null_arguments(void)
{
    fj_config_t cfg;
    fj_loop_t loop;
    fj_config_default(&cfg);
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    const fj_sensor_sample_t s = sample(0, 0, 2048);
    float u = 7.0F;
    FJ_CHECK(fj_loop_step(&loop, &s, NULL) == FJ_ERR_NULL);
    FJ_CHECK(fj_loop_step(NULL, &s, &u) == FJ_ERR_NULL);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    u = 7.0F;
    FJ_CHECK(fj_loop_step(&loop, NULL, &u) == FJ_ERR_NULL);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    FJ_CHECK(loop.k == 0U);
}

static void test_decoding(void)
{
    fj_config_t cfg;
    fj_loop_t loop;
    fj_config_default(&cfg);
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    FJ_CHECK(loop.ready);
    float u = 0.0F;
    /* k = 0: count 0 is the interval [0, 1) counts, centre 0.5 count = pi/4096 rad; code 2048 of a
     * 12-bit ADC is 0 A; no speed yet. */
    fj_sensor_sample_t s = sample(0, 0, 2048);
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK_NEAR(loop.x[0], 7.669903939e-4, 1e-10);
    FJ_CHECK_NEAR(loop.x[2], 7.669903939e-4, 1e-10);
    FJ_CHECK_NEAR(loop.x[4], 0.0, 0.0);
    FJ_CHECK_NEAR(loop.x[1], 0.0, 0.0);
    FJ_CHECK_NEAR(loop.x[3], 0.0, 0.0);
    FJ_CHECK_NEAR(loop.t, 0.0, 0.0);
    /* k = 1: link +1024 counts (a quarter turn), motor -2048 (half a turn back), code 0 = -5 A.
     * x1 = 1024.5/4096 2 pi, x3 = -2047.5/4096 2 pi; backward-Euler speed with w T = 1:
     * w = 0.5 * 0 + 500 * dq: x2 = 500 * pi/2, x4 = 500 * (-pi). */
    s = sample(1024, -2048, 0);
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK_NEAR(loop.x[0], 1.5715633172, 2e-7);
    FJ_CHECK_NEAR(loop.x[2], -3.1408256632, 3e-7);
    FJ_CHECK_NEAR(loop.x[4], -5.0, 0.0);
    FJ_CHECK_NEAR(loop.x[1], 785.39816340, 1e-4);
    FJ_CHECK_NEAR(loop.x[3], -1570.7963268, 2e-4);
    FJ_CHECK_NEAR(loop.t, 0.001, 1e-9);
    /* Full scale: code 4095 = 2047 * 10/4096 A, code 3072 = +2.5 A, code 1024 = -2.5 A. */
    s = sample(1024, -2048, 4095);
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK_NEAR(loop.x[4], 4.99755859375, 1e-6);
    s.current_code = 3072U;
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK_NEAR(loop.x[4], 2.5, 1e-6);
    s.current_code = 1024U;
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK_NEAR(loop.x[4], -2.5, 1e-6);
    /* Beyond 12 bits: FJ_ERR_RANGE, 0 V, and the loop reports it (its clock: see the next test). */
    s.current_code = 4096U;
    u = 3.0F;
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_ERR_RANGE);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    FJ_CHECK_NEAR(loop.u, 0.0, 0.0);
    FJ_CHECK(loop.last_status == FJ_ERR_RANGE);
    s.current_code = 65535U;
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_ERR_RANGE);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    /* A good sample afterwards works again. */
    s.current_code = 2048U;
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK(loop.last_status == FJ_OK);
    FJ_CHECK_NEAR(loop.x[4], 0.0, 0.0);
}

static void test_adc_error_keeps_time_and_speed(void)
{
    /* The loop "is called exactly once per period" and t = k Ts is its clock (fj_loop.h). A sample
     * whose current code is out of range gives FJ_ERR_RANGE and 0 V, but the period still passed and
     * the encoders were read. So, on a constant-speed ramp of 10 counts per sample with a bad ADC
     * code at sample 50, sample 51 must still be at t = 51 Ts with the reference sin(51 Ts - 1), and
     * the speed estimate must stay at the true 15.34 rad/s.
     * BUG (see report): the rejected sample does not advance k nor consume the encoder counts, so
     * the clock lags one period for the rest of the run and the next increment (20 counts, two
     * periods) is taken as one period: x2 jumps to 23.0 rad/s (+50 %). */
    fj_config_t cfg;
    fj_loop_t loop;
    fj_config_default(&cfg);
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    float u = 0.0F;
    for (int32_t k = 0; k <= 51; k++) {
        const fj_sensor_sample_t s = sample(10 * k, -3 * k, (uint16_t)((k == 50) ? 5000 : 2048));
        const fj_status_t st = fj_loop_step(&loop, &s, &u);
        FJ_CHECK(st == ((k == 50) ? FJ_ERR_RANGE : FJ_OK));
    }
    FJ_CHECK_NEAR(loop.t, 0.051, 1e-7);
    FJ_CHECK_NEAR(loop.y_r, sin(0.051 - 1.0), 2e-6);
    FJ_CHECK_NEAR(loop.x[1], 15.339807879, 0.01 * 15.34);
    FJ_CHECK_NEAR(loop.x[3], -4.601942364, 0.01 * 4.60);
}

/* The lab arm's nominal model and the robust variant with the observer (scenarios/lab.toml's kind). */
static void lab_observer_config(fj_config_t *cfg)
{
    fj_config_default(cfg);
    fj_apply_lab_config(cfg); /* the lab arm's nominal chain (tests/c/fj_lab_config.h) */
    cfg->nominal.R = 2.6F;
    cfg->nominal.Kb = 0.03F;
    cfg->nominal.F1 = 5e-4F;
    cfg->nominal.F2 = 1e-6F;
    cfg->nominal.m = 0.1F;
    cfg->nominal.d = 0.1F;
    cfg->controller.variant = (uint32_t)FJ_VARIANT_ROBUST;
    cfg->controller.c1 = 10.0F;
    cfg->controller.c2 = 20.0F;
    cfg->controller.c3 = 25.0F;
    cfg->controller.c4 = 400.0F;
    cfg->controller.c5 = 600.0F;
    cfg->controller.omega = 250.0F;
    cfg->controller.u_N = 12.0F;
    cfg->estimator.method = (uint32_t)FJ_EST_OBSERVER;
}

/* With the observer the loop hands the law estimates: at rest the angles are the measured ones,
 * the speeds 0; a bad ADC code keeps the last current and still moves the estimate in time. */
static void test_observer_in_the_loop(void)
{
    fj_config_t cfg;
    lab_observer_config(&cfg);
    fj_loop_t loop;
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    FJ_CHECK(loop.obs.ready);
    float u = 0.0F;
    for (int32_t k = 0; k < 20; k++) {
        const fj_sensor_sample_t s = sample(100, 7000, (uint16_t)((k == 10) ? 5000 : 2048));
        FJ_CHECK(fj_loop_step(&loop, &s, &u) == ((k == 10) ? FJ_ERR_RANGE : FJ_OK));
    }
    const float rad = 6.28318531F / 4096.0F;
    FJ_CHECK_NEAR(loop.x[0], 100.5F * rad, 0.02F); /* the estimate stays near the measurement */
    FJ_CHECK(fabsf(loop.x[4]) < 0.01F);
    FJ_CHECK(isfinite(loop.d_hat[0]) && isfinite(loop.d_hat[1]));
    /* The gain accessor: entries of the running observer, 0 outside. */
    FJ_CHECK(fj_loop_observer_gain(&loop, 0U, 0U) > 0.0F);
    FJ_CHECK_NEAR(fj_loop_observer_gain(&loop, 6U, 0U), 0.0, 0.0);
    FJ_CHECK_NEAR(fj_loop_observer_gain(&loop, 0U, 2U), 0.0, 0.0);
    FJ_CHECK_NEAR(fj_loop_observer_gain(NULL, 0U, 0U), 0.0, 0.0);
    fj_config_default(&cfg); /* no observer: no gain */
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    FJ_CHECK_NEAR(fj_loop_observer_gain(&loop, 0U, 0U), 0.0, 0.0);
}

/* The observer's and the robust model's own checks name a parameter a user can change. */
static void test_observer_and_model_culprits(void)
{
    fj_config_t cfg;
    lab_observer_config(&cfg);
    FJ_CHECK(fj_config_check(&cfg, NULL) == FJ_OK);
    cfg.controller.variant = (uint32_t)FJ_VARIANT_PAPER; /* neither the law nor its scaling objects: */
    cfg.controller.scaling = false;
    cfg.nominal.J2 = 1.0e-35F; /* but K / (N^2 J2) overflows the observer's model */
    expect_culprit(&cfg, FJ_ERR_UNSTABLE, index_of("estimator.method"));
    fj_loop_t loop;
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_ERR_UNSTABLE);
    lab_observer_config(&cfg);
    lab_observer_config(&cfg);
    cfg.nominal.J1 = 1.0e-37F; /* every value in range, but b4 = g2 K / (N J2) overflows */
    cfg.nominal.Kt = 1.0e-30F;
    expect_culprit(&cfg, FJ_ERR_NOT_FINITE, index_of("nominal.J1"));
    cfg.controller.variant = (uint32_t)FJ_VARIANT_PAPER; /* the paper's law does not use the model */
    cfg.estimator.method = (uint32_t)FJ_EST_BACKWARD_EULER;
    FJ_CHECK(fj_config_check(&cfg, NULL) == FJ_OK);
    lab_observer_config(&cfg);
    cfg.controller.scaling = false; /* the robust model in unscaled coordinates */
    FJ_CHECK(fj_config_check(&cfg, NULL) == FJ_OK);
}

static void test_other_sensor_resolutions(void)
{
    /* 1000-count link encoder, 16-bit +/-20 A ADC (every uint16 code is valid). */
    fj_config_t cfg;
    fj_loop_t loop;
    fj_config_default(&cfg);
    cfg.sensors.encoder_cpr_link = 1000U;
    cfg.sensors.encoder_cpr_motor = 1U;
    cfg.sensors.adc_bits = 16U;
    cfg.sensors.adc_range_a = 20.0F;
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    float u = 0.0F;
    fj_sensor_sample_t s = sample(-250, 3, 65535U);
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK_NEAR(loop.x[0], -249.5 / 1000.0 * TWO_PI, 1e-6);
    FJ_CHECK_NEAR(loop.x[2], 3.5 * TWO_PI, 1e-5);
    FJ_CHECK_NEAR(loop.x[4], 32767.0 * 40.0 / 65536.0, 1e-5);
    s.current_code = 0U;
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK_NEAR(loop.x[4], -20.0, 0.0);
    /* 2-bit ADC: codes 0..3, 2 = 0 A, 4 is out of range. */
    cfg.sensors.adc_bits = 2U;
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    s.current_code = 3U;
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK_NEAR(loop.x[4], 10.0, 1e-6);
    s.current_code = 4U;
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_ERR_RANGE);
}

static void test_speed_from_counts(void)
{
    /* +10 counts and -3 counts per 1 ms sample: 10 * 2 pi / 4096 * 1000 = 15.3398 rad/s and
     * -4.6019 rad/s; the estimators (pole 0.5) settle within a few dozen samples. */
    const uint32_t methods[] = {FJ_VEL_BACKWARD_EULER, FJ_VEL_TUSTIN, FJ_VEL_TRACKING_LOOP};
    for (int m = 0; m < 3; m++) {
        fj_config_t cfg;
        fj_loop_t loop;
        fj_config_default(&cfg);
        cfg.estimator.method = methods[m];
        if (methods[m] == (uint32_t)FJ_VEL_TRACKING_LOOP) {
            cfg.estimator.omega_link = 300.0F;
            cfg.estimator.omega_motor = 300.0F;
        }
        FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
        float u = 0.0F;
        for (int32_t k = 0; k < 500; k++) {
            const fj_sensor_sample_t s = sample(1000 + 10 * k, 5 - 3 * k, 2048U);
            FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
        }
        FJ_CHECK_NEAR(loop.x[1], 15.339807879, 1e-4);
        FJ_CHECK_NEAR(loop.x[3], -4.601942364, 1e-4);
        FJ_CHECK(loop.k == 500U);
    }
}

static void test_int32_extremes(void)
{
    /* From INT32_MIN to INT32_MAX in one sample: the increment is 2^32 - 1 counts, which must not
     * wrap (in int32 it would be -1). x2 = 500 * (2^32 - 1) 2 pi / 4096 = 3.2942e9 rad/s. */
    fj_config_t cfg;
    fj_loop_t loop;
    fj_config_default(&cfg);
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    float u = 0.0F;
    fj_sensor_sample_t s = sample(INT32_MIN, INT32_MAX, 2048U);
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK_NEAR(loop.x[0], -3294198.6576, 1.0);
    FJ_CHECK_NEAR(loop.x[2], 3294198.6583, 1.0);
    s = sample(INT32_MAX, INT32_MIN, 2048U);
    const fj_status_t st = fj_loop_step(&loop, &s, &u);
    FJ_CHECK(st == FJ_OK);
    FJ_CHECK_NEAR(loop.x[1], 3294198657.56, 3294198657.56 * 1e-6);
    FJ_CHECK_NEAR(loop.x[3], -3294198657.56, 3294198657.56 * 1e-6);
    FJ_CHECK(isfinite(loop.x[0]) && isfinite(loop.x[2]));
    FJ_CHECK(fabsf(u) <= 10.0F);
    FJ_CHECK_NEAR(fabsf(u), 10.0, 0.0); /* an error of a million radians saturates */
}

static void test_time_reference_and_law_wiring(void)
{
    /* The loop is decode + reference(t = k Ts) + law. A separate controller fed the loop's own
     * decoded x and reference must produce the same voltage, bit for bit. */
    fj_config_t cfg;
    fj_loop_t loop;
    fj_controller_t ctrl;
    fj_config_default(&cfg);
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    FJ_CHECK(fj_controller_init(&ctrl, &cfg.controller, 0.001F, &(fj_chain_gains_t){1.0F, 1.0F, 1.0F}) == FJ_OK);
    bool same = true;
    bool ref_ok = true;
    for (int32_t k = 0; k < 300; k++) {
        const double t = 0.001 * (double)k;
        const int32_t link = (int32_t)lround(4096.0 / TWO_PI * (sin(t - 1.0) + 0.01 * sin(20.0 * t)));
        const fj_sensor_sample_t s = sample(link, link + 7, (uint16_t)(2048 + k % 50));
        float u = 0.0F;
        FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
        ref_ok = ref_ok && (fabs((double)loop.t - t) <= 1e-6) && (fabs((double)loop.y_r - sin(t - 1.0)) <= 2e-6) &&
                 (fabs((double)loop.y_r_dot - cos(t - 1.0)) <= 2e-6);
        float u_ref = 0.0F;
        FJ_CHECK(fj_controller_step(&ctrl, loop.y_r, loop.y_r_dot, loop.x, &u_ref) == FJ_OK);
        same = same && same_bytes(&u, &u_ref, sizeof u) && same_bytes(&loop.u, &u, sizeof u);
    }
    FJ_CHECK(ref_ok);
    FJ_CHECK(same);
    FJ_CHECK(loop.k == 300U);
    FJ_CHECK(loop.last_status == FJ_OK);
}

static void test_blend_starts_at_the_arm(void)
{
    /* With a start-up blend the first reference is the measured link angle. */
    fj_config_t cfg;
    fj_loop_t loop;
    fj_config_default(&cfg);
    cfg.reference.blend_s = 1.0F;
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    float u = 0.0F;
    const fj_sensor_sample_t s = sample(512, 512, 2048U); /* 512.5 counts = 0.786 rad */
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK_NEAR(loop.y_r, 512.5 / 4096.0 * TWO_PI, 1e-6);
    FJ_CHECK_NEAR(loop.y_r_dot, 0.0, 0.0);
}

static void test_pid_law_in_the_loop(void)
{
    /* Default conservative PID (kp_link = kp_motor = kp_current = 1, i_max = 1, N = 1, u_N = 10).
     * k = 0 with counts 0, 0 and 0 A: x1 = x3 = pi/4096 = 7.6699e-4, y_r = sin(-1), y_r' = cos(-1):
     * e = -0.8422384, m_ref = y_r + e = -1.6837094, i_ref = m_ref - x3 = -1.6844764 -> clipped to -1,
     * u = kp_current (i_ref - i) = -1 V. */
    fj_config_t cfg;
    fj_loop_t loop;
    fj_config_default(&cfg);
    cfg.law = (uint32_t)FJ_LAW_PID;
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    float u = 0.0F;
    fj_sensor_sample_t s = sample(0, 0, 2048U);
    FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
    FJ_CHECK_NEAR(u, -1.0, 1e-6);
    FJ_CHECK_NEAR(loop.pid.i_ref, -1.0, 0.0);
    FJ_CHECK(loop.ctrl.steps == 0U); /* the backstepping law did not run */
    /* Against a separate fj_pid fed the loop's decoded state: gains from pid.*, N from nominal.N and
     * u_N from controller.u_N (non-default values, so that a wrong wiring shows). */
    fj_config_default(&cfg);
    cfg.law = (uint32_t)FJ_LAW_PID;
    cfg.pid.kp_link = 2.0F;
    cfg.pid.ki_link = 10.0F;
    cfg.pid.kd_link = 0.5F;
    cfg.pid.kp_motor = 3.0F;
    cfg.pid.kd_motor = 0.2F;
    cfg.pid.kp_current = 4.0F;
    cfg.pid.ki_current = 100.0F;
    cfg.pid.i_max = 5.0F;
    cfg.nominal.N = 2.0F;
    cfg.controller.u_N = 3.0F;
    FJ_CHECK(fj_loop_init(&loop, &cfg) == FJ_OK);
    fj_pid_t pid;
    const fj_pid_params_t pp = {2.0F, 10.0F, 0.5F, 3.0F, 0.2F, 4.0F, 100.0F, 5.0F};
    FJ_CHECK(fj_pid_init(&pid, &pp, 2.0F, 3.0F, 0.001F) == FJ_OK);
    float u_ref = 0.0F;
    bool same = true;
    bool clipped = false;
    bool free_run = false;
    for (int32_t k = 0; k < 200; k++) {
        s = sample((k < 100) ? -600 + k : 2000, -1100 + 5 * k, (uint16_t)(2000 + k)); /* a jump at k = 100 */
        FJ_CHECK(fj_loop_step(&loop, &s, &u) == FJ_OK);
        FJ_CHECK(fj_pid_step(&pid, loop.y_r, loop.y_r_dot, loop.x, &u_ref) == FJ_OK);
        same = same && same_bytes(&u, &u_ref, sizeof u);
        clipped = clipped || (fabsf(u) >= 3.0F);
        free_run = free_run || (fabsf(u) < 3.0F);
    }
    FJ_CHECK(same);
    FJ_CHECK(clipped && free_run); /* both regimes were exercised */
}

static void test_sizes(void)
{
    size_t a = 0U;
    size_t b = 0U;
    fj_loop_sizes(&a, &b);
    FJ_CHECK(a == sizeof(fj_config_t));
    FJ_CHECK(b == sizeof(fj_loop_t));
    a = 0U;
    fj_loop_sizes(&a, NULL);
    FJ_CHECK(a == sizeof(fj_config_t));
    b = 0U;
    fj_loop_sizes(NULL, &b);
    FJ_CHECK(b == sizeof(fj_loop_t));
    fj_loop_sizes(NULL, NULL);
}

/* ---------------------------------------------------------------------------------------------- */
/* fj_pid */

/* The hand case's gains with the gear ratio and voltage limit fj_pid_init takes beside them. */
typedef struct {
    fj_pid_params_t g;
    float N, u_N;
} hand_pid_t;

static hand_pid_t pid_hand_params(void)
{
    const hand_pid_t p = {{2.0F, 10.0F, 0.5F, 3.0F, 0.2F, 4.0F, 100.0F, 5.0F}, 2.0F, 10.0F};
    return p;
}

static fj_status_t hand_init(fj_pid_t *pid, const hand_pid_t *p, float Ts)
{
    return fj_pid_init(pid, (p != NULL) ? &p->g : NULL, (p != NULL) ? p->N : 2.0F, (p != NULL) ? p->u_N : 10.0F, Ts);
}

static void test_pid_init_errors(void)
{
    fj_pid_t pid;
    hand_pid_t p = pid_hand_params();
    FJ_CHECK(hand_init(NULL, &p, 0.001F) == FJ_ERR_NULL);
    FJ_CHECK(hand_init(&pid, NULL, 0.001F) == FJ_ERR_NULL);
    /* Gains that may be 0 (but not negative or non-finite). */
    float *non_negative[] = {&p.g.kp_link, &p.g.ki_link, &p.g.kd_link, &p.g.kp_motor, &p.g.kd_motor, &p.g.ki_current};
    for (size_t i = 0U; i < sizeof non_negative / sizeof non_negative[0]; i++) {
        p = pid_hand_params();
        *non_negative[i] = 0.0F;
        FJ_CHECK(hand_init(&pid, &p, 0.001F) == FJ_OK);
        *non_negative[i] = -1.0F;
        FJ_CHECK(hand_init(&pid, &p, 0.001F) == FJ_ERR_RANGE);
        FJ_CHECK(!pid.ready);
        *non_negative[i] = NAN;
        FJ_CHECK(hand_init(&pid, &p, 0.001F) == FJ_ERR_NOT_FINITE);
    }
    /* Values that must be > 0. */
    float *positive[] = {&p.g.kp_current, &p.g.i_max, &p.N, &p.u_N};
    for (size_t i = 0U; i < sizeof positive / sizeof positive[0]; i++) {
        p = pid_hand_params();
        *positive[i] = 0.0F;
        FJ_CHECK(hand_init(&pid, &p, 0.001F) == FJ_ERR_RANGE);
        *positive[i] = -2.0F;
        FJ_CHECK(hand_init(&pid, &p, 0.001F) == FJ_ERR_RANGE);
        *positive[i] = INFINITY;
        FJ_CHECK(hand_init(&pid, &p, 0.001F) == FJ_ERR_NOT_FINITE);
    }
    p = pid_hand_params();
    FJ_CHECK(hand_init(&pid, &p, 0.0F) == FJ_ERR_RANGE);
    FJ_CHECK(hand_init(&pid, &p, NAN) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(hand_init(&pid, &p, 0.001F) == FJ_OK);
    FJ_CHECK(pid.ready);
}

static void test_pid_steps_by_hand(void)
{
    /* kp_link 2, ki_link 10, kd_link 0.5, kp_motor 3, kd_motor 0.2, kp_current 4, ki_current 100,
     * i_max 5, N 2, u_N 10, Ts 1 ms; y_r = 1, y_r' = 0.5, x = (0.8, 0.1, 1.4, 0.6, 0.3).
     * Step 1: e = 0.2; m_ref = 1 + 0.4 + 0 + 0.5 (0.4) = 1.6;
     *   i_ref = 3 (1.6 - 0.7) + 0.2 (0.5 - 0.3) = 2.74 (< 5); e_i = 2.44; u = 4 (2.44) = 9.76 (< 10);
     *   integrals: link 0.2 Ts = 2e-4, current 2.44 Ts = 2.44e-3.
     * Step 2: m_ref = 1.602, i_ref = 2.746, e_i = 2.446, u = 9.784 + 0.244 = 10.028 -> 10 (clipped):
     *   the current integral holds (anti-windup), the link one moves to 4e-4.
     * Step 3: m_ref = 1.604, i_ref = 2.752, u = 9.808 + 0.244 = 10.052 -> 10, current integral still held. */
    fj_pid_t pid;
    const hand_pid_t p = pid_hand_params();
    FJ_CHECK(hand_init(&pid, &p, 0.001F) == FJ_OK);
    const float x[5] = {0.8F, 0.1F, 1.4F, 0.6F, 0.3F};
    float u = 0.0F;
    FJ_CHECK(fj_pid_step(&pid, 1.0F, 0.5F, x, &u) == FJ_OK);
    FJ_CHECK_NEAR(u, 9.76, 2e-6);
    FJ_CHECK_NEAR(pid.i_ref, 2.74, 1e-6);
    FJ_CHECK_NEAR(pid.int_link, 2.0e-4, 1e-9);
    FJ_CHECK_NEAR(pid.int_current, 2.44e-3, 1e-9);
    FJ_CHECK(fj_pid_step(&pid, 1.0F, 0.5F, x, &u) == FJ_OK);
    FJ_CHECK_NEAR(u, 10.0, 0.0);
    FJ_CHECK_NEAR(pid.i_ref, 2.746, 1e-6);
    FJ_CHECK_NEAR(pid.int_link, 4.0e-4, 1e-9);
    FJ_CHECK_NEAR(pid.int_current, 2.44e-3, 1e-9);
    FJ_CHECK(fj_pid_step(&pid, 1.0F, 0.5F, x, &u) == FJ_OK);
    FJ_CHECK_NEAR(u, 10.0, 0.0);
    FJ_CHECK_NEAR(pid.i_ref, 2.752, 1e-6);
    FJ_CHECK_NEAR(pid.int_current, 2.44e-3, 1e-9);

    /* Current-reference clip: x1 = -5 gives e = 6, i_ref far above 5 -> 5, link integral held;
     * and the mirror case x1 = 7 -> -5 A, -10 V. */
    FJ_CHECK(hand_init(&pid, &p, 0.001F) == FJ_OK);
    const float low[5] = {-5.0F, 0.1F, 1.4F, 0.6F, 0.3F};
    FJ_CHECK(fj_pid_step(&pid, 1.0F, 0.5F, low, &u) == FJ_OK);
    FJ_CHECK_NEAR(pid.i_ref, 5.0, 0.0);
    FJ_CHECK_NEAR(pid.int_link, 0.0, 0.0);
    FJ_CHECK_NEAR(u, 10.0, 0.0); /* 4 (5 - 0.3) = 18.8 -> 10 */
    FJ_CHECK_NEAR(pid.int_current, 0.0, 0.0);
    const float high[5] = {7.0F, 0.1F, 1.4F, 0.6F, 0.3F};
    FJ_CHECK(fj_pid_step(&pid, 1.0F, 0.5F, high, &u) == FJ_OK);
    FJ_CHECK_NEAR(pid.i_ref, -5.0, 0.0);
    FJ_CHECK_NEAR(u, -10.0, 0.0);
    FJ_CHECK_NEAR(pid.int_link, 0.0, 0.0);
}

static void test_pid_step_errors(void)
{
    fj_pid_t pid;
    const hand_pid_t p = pid_hand_params();
    const float x[5] = {0.8F, 0.1F, 1.4F, 0.6F, 0.3F};
    float u = 1.0F;
    memset(&pid, 0, sizeof pid);
    FJ_CHECK(fj_pid_step(&pid, 1.0F, 0.5F, x, &u) == FJ_ERR_NOT_READY);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    FJ_CHECK(hand_init(&pid, &p, 0.001F) == FJ_OK);
    FJ_CHECK(fj_pid_step(&pid, 1.0F, 0.5F, x, NULL) == FJ_ERR_NULL);
    u = 1.0F;
    FJ_CHECK(fj_pid_step(NULL, 1.0F, 0.5F, x, &u) == FJ_ERR_NULL);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    u = 1.0F;
    FJ_CHECK(fj_pid_step(&pid, 1.0F, 0.5F, NULL, &u) == FJ_ERR_NULL);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    FJ_CHECK(fj_pid_step(&pid, 1.0F, 0.5F, x, &u) == FJ_OK); /* some state to protect */
    for (int pos = 0; pos < 7; pos++) {
        float in[7] = {1.0F, 0.5F, 0.8F, 0.1F, 1.4F, 0.6F, 0.3F};
        in[pos] = (pos % 2 == 0) ? NAN : -INFINITY;
        fj_pid_t before;
        memcpy(&before, &pid, sizeof pid);
        u = 1.0F;
        FJ_CHECK(fj_pid_step(&pid, in[0], in[1], &in[2], &u) == FJ_ERR_NOT_FINITE);
        FJ_CHECK_NEAR(u, 0.0, 0.0);
        FJ_CHECK(memcmp(&before, &pid, sizeof pid) == 0);
    }
}

int main(void)
{
    FJ_RUN(test_config_default);
    FJ_RUN(test_config_check_culprits);
    FJ_RUN(test_init_errors_and_not_ready);
    FJ_RUN(test_null_arguments);
    FJ_RUN(test_decoding);
    FJ_RUN(test_adc_error_keeps_time_and_speed);
    FJ_RUN(test_observer_in_the_loop);
    FJ_RUN(test_observer_and_model_culprits);
    FJ_RUN(test_other_sensor_resolutions);
    FJ_RUN(test_speed_from_counts);
    FJ_RUN(test_int32_extremes);
    FJ_RUN(test_time_reference_and_law_wiring);
    FJ_RUN(test_blend_starts_at_the_arm);
    FJ_RUN(test_pid_law_in_the_loop);
    FJ_RUN(test_sizes);
    FJ_RUN(test_pid_init_errors);
    FJ_RUN(test_pid_steps_by_hand);
    FJ_RUN(test_pid_step_errors);
    return FJ_TEST_END();
}
