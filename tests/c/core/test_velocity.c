/*
 * Black-box tests of fj_velocity (fj_velocity.h): coefficients, hand-computed first steps,
 * convergence to the true speed on a constant-speed ramp for all three methods, range errors.
 */
#include <math.h>
#include <stdint.h>

#include "fj_test.h"
#include "fj_velocity.h"

static void test_coefficients(void)
{
    fj_velocity_t v;
    /* Backward Euler, w T = 1: a = 1/(1 + wT) = 0.5, b = w/(1 + wT) = 500. */
    FJ_CHECK(fj_velocity_init(&v, 1000.0F, 0.001F, FJ_VEL_BACKWARD_EULER) == FJ_OK);
    FJ_CHECK_NEAR(v.a, 0.5, 1e-6);
    FJ_CHECK_NEAR(v.b, 500.0, 1e-3);
    FJ_CHECK_NEAR(v.w, 0.0, 0.0);
    /* Tustin, w T = 1: a = (2 - 1)/(2 + 1) = 1/3, b = 2 w/(2 + wT) = 2000/3. */
    FJ_CHECK(fj_velocity_init(&v, 1000.0F, 0.001F, FJ_VEL_TUSTIN) == FJ_OK);
    FJ_CHECK_NEAR(v.a, 1.0 / 3.0, 1e-6);
    FJ_CHECK_NEAR(v.b, 2000.0 / 3.0, 1e-3);
    /* Tracking loop, w = 100, T = 1 ms: a = T, b = T w^2 = 10, c = 1 - 2 w T = 0.8. */
    FJ_CHECK(fj_velocity_init(&v, 100.0F, 0.001F, FJ_VEL_TRACKING_LOOP) == FJ_OK);
    FJ_CHECK_NEAR(v.a, 0.001, 1e-9);
    FJ_CHECK_NEAR(v.b, 10.0, 1e-5);
    FJ_CHECK_NEAR(v.c, 0.8, 1e-6);
    FJ_CHECK_NEAR(v.e, 0.0, 0.0);
    FJ_CHECK_NEAR(v.w, 0.0, 0.0);
}

static void test_first_steps_by_hand(void)
{
    fj_velocity_t v;
    /* Backward Euler (w = 1000, T = 1 ms): w1 = 0.5 * 0 + 500 * 0.003 = 1.5;
     * w2 = 0.5 * 1.5 + 500 * 0.003 = 2.25. */
    FJ_CHECK(fj_velocity_init(&v, 1000.0F, 0.001F, FJ_VEL_BACKWARD_EULER) == FJ_OK);
    FJ_CHECK_NEAR(fj_velocity_step(&v, 0.003F), 1.5, 1e-6);
    FJ_CHECK_NEAR(fj_velocity_step(&v, 0.003F), 2.25, 1e-6);
    FJ_CHECK_NEAR(v.w, 2.25, 1e-6);
    /* Tustin: w1 = 2000/3 * 0.003 = 2; w2 = 2/3 + 2 = 2.6667. */
    FJ_CHECK(fj_velocity_init(&v, 1000.0F, 0.001F, FJ_VEL_TUSTIN) == FJ_OK);
    FJ_CHECK_NEAR(fj_velocity_step(&v, 0.003F), 2.0, 1e-5);
    FJ_CHECK_NEAR(fj_velocity_step(&v, 0.003F), 8.0 / 3.0, 1e-5);
    /* Tracking loop (w = 100, T = 1 ms), dq = 0.003 each step:
     * e = 0.003, w = 10 * 0.003 = 0.03, e <- 0.8 * 0.003 = 0.0024;
     * e = 0.0024 + 0.003 - 0.001 * 0.03 = 0.00537, w = 0.03 + 0.0537 = 0.0837, e <- 0.004296. */
    FJ_CHECK(fj_velocity_init(&v, 100.0F, 0.001F, FJ_VEL_TRACKING_LOOP) == FJ_OK);
    FJ_CHECK_NEAR(fj_velocity_step(&v, 0.003F), 0.03, 1e-7);
    FJ_CHECK_NEAR(v.e, 0.0024, 1e-9);
    FJ_CHECK_NEAR(fj_velocity_step(&v, 0.003F), 0.0837, 1e-7);
    FJ_CHECK_NEAR(v.e, 0.004296, 1e-9);
}

/* Feeds n increments of a constant speed and returns the last estimate. */
static float ramp(fj_velocity_t *v, float speed, float T, int n)
{
    float w = 0.0F;
    for (int k = 0; k < n; k++) {
        w = fj_velocity_step(v, speed * T);
    }
    return w;
}

static void test_ramp_converges_to_true_speed(void)
{
    const uint32_t methods[] = {FJ_VEL_BACKWARD_EULER, FJ_VEL_TUSTIN, FJ_VEL_TRACKING_LOOP};
    const float omegas[] = {1000.0F, 1000.0F, 300.0F};
    for (int i = 0; i < 3; i++) {
        fj_velocity_t v;
        FJ_CHECK(fj_velocity_init(&v, omegas[i], 0.001F, methods[i]) == FJ_OK);
        /* 1 s = 300 to 1000 time constants. */
        FJ_CHECK_NEAR(ramp(&v, 3.0F, 0.001F, 1000), 3.0, 1e-4);
        /* Reverse direction and a different speed. */
        FJ_CHECK_NEAR(ramp(&v, -12.5F, 0.001F, 1000), -12.5, 1e-3);
    }
    /* The tracking loop has no lag on a ramp: its position residual returns to 0. */
    fj_velocity_t v;
    FJ_CHECK(fj_velocity_init(&v, 300.0F, 0.001F, FJ_VEL_TRACKING_LOOP) == FJ_OK);
    (void)ramp(&v, 3.0F, 0.001F, 1000);
    FJ_CHECK_NEAR(v.e, 0.0, 1e-7);
    /* At rest the estimate decays back to 0. */
    FJ_CHECK_NEAR(ramp(&v, 0.0F, 0.001F, 1000), 0.0, 1e-4);
}

static void test_dirty_derivative_time_constant(void)
{
    /* Backward Euler: a speed step reaches 1 - a^k of its value after k samples, a = 1/(1 + wT).
     * w = 100, T = 1 ms: a = 1/1.1; after 10 samples 1 - 1.1^-10 = 0.614457. */
    fj_velocity_t v;
    FJ_CHECK(fj_velocity_init(&v, 100.0F, 0.001F, FJ_VEL_BACKWARD_EULER) == FJ_OK);
    FJ_CHECK_NEAR(ramp(&v, 1.0F, 0.001F, 10), 1.0 - pow(1.1, -10.0), 1e-5);
}

static void test_tracking_loop_accepted_range_is_stable(void)
{
    /* Every configuration init accepts must converge on a ramp. The loop's error dynamics on (e, w)
     * are [[c, -c T], [b, 1 - b T]], characteristic z^2 - (2 - 2x - x^2) z + (1 - 2x), x = w T; by
     * Jury's test they are stable only for x^2 + 4x < 4, i.e. x < 2 (sqrt 2 - 1) = 0.8284.
     * At x = 0.9 (poles -1.25 and 0.64) the loop diverges, so init must reject it.
     * (Regression: init used to accept every x < 1.) */
    fj_velocity_t v;
    FJ_CHECK(fj_velocity_init(&v, 800.0F, 0.001F, FJ_VEL_TRACKING_LOOP) == FJ_OK);
    FJ_CHECK_NEAR(ramp(&v, 3.0F, 0.001F, 2000), 3.0, 1e-3);
    const float accepted[] = {820.0F, 827.0F}; /* just under the limit: slow but convergent */
    for (int i = 0; i < 2; i++) {
        FJ_CHECK(fj_velocity_init(&v, accepted[i], 0.001F, FJ_VEL_TRACKING_LOOP) == FJ_OK);
        FJ_CHECK_NEAR(ramp(&v, 3.0F, 0.001F, 20000), 3.0, 1e-3);
    }
    const float rejected[] = {829.0F, 850.0F, 900.0F, 999.0F};
    for (int i = 0; i < 4; i++) {
        const fj_status_t st = fj_velocity_init(&v, rejected[i], 0.001F, FJ_VEL_TRACKING_LOOP);
        FJ_CHECK(st == FJ_ERR_RANGE);
        if (st == FJ_OK) { /* if it were accepted, it would have to converge */
            FJ_CHECK_NEAR(ramp(&v, 3.0F, 0.001F, 2000), 3.0, 1e-3);
        }
    }
}

static void test_errors(void)
{
    fj_velocity_t v;
    const float T = 0.0009765625F; /* 2^-10: the limits below are exact in float */
    FJ_CHECK(fj_velocity_init(NULL, 1000.0F, 0.001F, FJ_VEL_TUSTIN) == FJ_ERR_NULL);
    FJ_CHECK(fj_velocity_init(&v, NAN, 0.001F, FJ_VEL_TUSTIN) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_velocity_init(&v, 1000.0F, NAN, FJ_VEL_TUSTIN) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_velocity_init(&v, INFINITY, 0.001F, FJ_VEL_BACKWARD_EULER) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_velocity_init(&v, 0.0F, 0.001F, FJ_VEL_BACKWARD_EULER) == FJ_ERR_RANGE);
    FJ_CHECK(fj_velocity_init(&v, -5.0F, 0.001F, FJ_VEL_BACKWARD_EULER) == FJ_ERR_RANGE);
    FJ_CHECK(fj_velocity_init(&v, 1000.0F, 0.0F, FJ_VEL_BACKWARD_EULER) == FJ_ERR_RANGE);
    FJ_CHECK(fj_velocity_init(&v, 1000.0F, -0.001F, FJ_VEL_BACKWARD_EULER) == FJ_ERR_RANGE);
    /* Backward Euler has no upper limit. */
    FJ_CHECK(fj_velocity_init(&v, 1.0e6F, 0.001F, FJ_VEL_BACKWARD_EULER) == FJ_OK);
    /* Tustin: w T < 2. */
    FJ_CHECK(fj_velocity_init(&v, 2048.0F, T, FJ_VEL_TUSTIN) == FJ_ERR_RANGE);
    FJ_CHECK(fj_velocity_init(&v, 2047.0F, T, FJ_VEL_TUSTIN) == FJ_OK);
    /* Tracking loop: w T < 2 (sqrt 2 - 1), see above; w T = 1 is far outside. */
    FJ_CHECK(fj_velocity_init(&v, 1024.0F, T, FJ_VEL_TRACKING_LOOP) == FJ_ERR_RANGE);
    FJ_CHECK(fj_velocity_init(&v, 2000.0F, T, FJ_VEL_TRACKING_LOOP) == FJ_ERR_RANGE);
    /* Not a method. */
    FJ_CHECK(fj_velocity_init(&v, 100.0F, 0.001F, 3U) == FJ_ERR_RANGE);
    FJ_CHECK(fj_velocity_init(&v, 100.0F, 0.001F, 0xFFFFFFFFU) == FJ_ERR_RANGE);
    /* A failed init leaves an estimator that outputs 0 ("starts at 0"). */
    FJ_CHECK(fj_velocity_init(&v, 1024.0F, T, FJ_VEL_TRACKING_LOOP) == FJ_ERR_RANGE);
    FJ_CHECK_NEAR(v.w, 0.0, 0.0);
    FJ_CHECK_NEAR(fj_velocity_step(&v, 1.0F), 0.0, 0.0);
}

int main(void)
{
    FJ_RUN(test_coefficients);
    FJ_RUN(test_first_steps_by_hand);
    FJ_RUN(test_ramp_converges_to_true_speed);
    FJ_RUN(test_dirty_derivative_time_constant);
    FJ_RUN(test_tracking_loop_accepted_range_is_stable);
    FJ_RUN(test_errors);
    return FJ_TEST_END();
}
