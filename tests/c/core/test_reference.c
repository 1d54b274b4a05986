/*
 * Black-box tests of fj_reference (fj_reference.h): sin(t - 1) and its derivative, the start-up
 * blend (values, C1 continuity at both ends), parameter errors.
 */
#include <math.h>
#include <string.h>

#include "fj_reference.h"
#include "fj_test.h"

static void test_default_is_sin_t_minus_1(void)
{
    fj_reference_params_t p;
    memset(&p, 0xA5, sizeof p);
    fj_reference_params_default(&p);
    FJ_CHECK_NEAR(p.amplitude, 1.0, 0.0);
    FJ_CHECK_NEAR(p.omega, 1.0, 0.0);
    FJ_CHECK_NEAR(p.phase, -1.0, 0.0);
    FJ_CHECK_NEAR(p.offset, 0.0, 0.0);
    FJ_CHECK_NEAR(p.blend_s, 0.0, 0.0);
    fj_reference_params_default(NULL); /* tolerated */

    fj_reference_t r;
    FJ_CHECK(fj_reference_init(&r, &p) == FJ_OK);
    float y = 0.0F;
    float yd = 0.0F;
    /* sin(-1) = -0.8414709848, cos(-1) = 0.5403023059; y_meas is irrelevant without a blend. */
    fj_reference_eval(&r, 0.0F, 5.0F, &y, &yd);
    FJ_CHECK_NEAR(y, -0.8414709848, 1e-6);
    FJ_CHECK_NEAR(yd, 0.5403023059, 1e-6);
    fj_reference_eval(&r, 1.0F, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, 0.0, 1e-7);
    FJ_CHECK_NEAR(yd, 1.0, 1e-7);
    /* sin(1.5) = 0.9974949866, cos(1.5) = 0.0707372017 */
    fj_reference_eval(&r, 2.5F, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, 0.9974949866, 1e-6);
    FJ_CHECK_NEAR(yd, 0.0707372017, 1e-6);
    /* 1 + pi / 2: the maximum. */
    fj_reference_eval(&r, 2.5707963F, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, 1.0, 1e-7);
    FJ_CHECK_NEAR(yd, 0.0, 1e-6);
}

static void test_general_trajectory_and_derivative(void)
{
    /* y = 0.2 + 0.5 sin(3 t + 0.4), y' = 1.5 cos(3 t + 0.4). */
    const fj_reference_params_t p = {0.5F, 3.0F, 0.4F, 0.2F, 0.0F};
    fj_reference_t r;
    FJ_CHECK(fj_reference_init(&r, &p) == FJ_OK);
    for (int k = 0; k < 50; k++) {
        const float t = 0.1F * (float)k;
        float y = 0.0F;
        float yd = 0.0F;
        fj_reference_eval(&r, t, 0.0F, &y, &yd);
        FJ_CHECK_NEAR(y, 0.2 + 0.5 * sin(3.0 * (double)t + 0.4), 2e-6);
        FJ_CHECK_NEAR(yd, 1.5 * cos(3.0 * (double)t + 0.4), 5e-6);
    }
    /* omega = 0: a constant offset + amplitude sin(phase), zero derivative. */
    const fj_reference_params_t c = {2.0F, 0.0F, 0.5235988F, -1.0F, 0.0F};
    FJ_CHECK(fj_reference_init(&r, &c) == FJ_OK);
    float y = 0.0F;
    float yd = 1.0F;
    fj_reference_eval(&r, 7.0F, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, 0.0, 1e-6); /* -1 + 2 sin(pi/6) */
    FJ_CHECK_NEAR(yd, 0.0, 0.0);
}

static void test_blend(void)
{
    fj_reference_params_t p;
    fj_reference_params_default(&p);
    p.blend_s = 2.0F;
    fj_reference_t r;
    FJ_CHECK(fj_reference_init(&r, &p) == FJ_OK);
    float y = 0.0F;
    float yd = 1.0F;
    /* t = 0: the arm's angle, at rest (b(0) = b'(0) = 0). */
    fj_reference_eval(&r, 0.0F, 0.3F, &y, &yd);
    FJ_CHECK_NEAR(y, 0.3, 1e-7);
    FJ_CHECK_NEAR(yd, 0.0, 0.0);
    /* y0 is latched at the first call; later y_meas is ignored.
     * t = 1 (s = 1/2): b = 10/8 - 15/16 + 6/32 = 1/2, b' = 30 (1/4)(1/4) = 1.875 per unit s;
     * y_r(1) = sin 0 = 0, y_r'(1) = 1. y = 0.3 + 0.5 (0 - 0.3) = 0.15,
     * y' = 1.875 / 2 * (0 - 0.3) + 0.5 * 1 = 0.21875. */
    fj_reference_eval(&r, 1.0F, -9.0F, &y, &yd);
    FJ_CHECK_NEAR(r.y0, 0.3, 1e-7);
    FJ_CHECK_NEAR(y, 0.15, 1e-6);
    FJ_CHECK_NEAR(yd, 0.21875, 1e-6);
    /* t = blend_s: exactly the trajectory sin(1), cos(1). */
    fj_reference_eval(&r, 2.0F, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, 0.8414709848, 1e-6);
    FJ_CHECK_NEAR(yd, 0.5403023059, 1e-6);
    /* C1 at the end: just before, 1 - b ~ 10 (1 - s)^3 and b' ~ 30 (1 - s)^2, s = 1 - 2.5e-4;
     * the gap to the trajectory is ~1e-10 in value and ~1e-6 in slope. */
    fj_reference_eval(&r, 2.0F - 0.0005F, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, sin(1.0 - 0.0005), 1e-6);
    FJ_CHECK_NEAR(yd, cos(1.0 - 0.0005), 1e-5);
    /* After the blend: the trajectory. */
    fj_reference_eval(&r, 3.0F, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, sin(2.0), 1e-6);
    FJ_CHECK_NEAR(yd, cos(2.0), 1e-6);
    /* Near t = 0 the blend is flat: y - y0 ~ 10 s^3 (y_r(0) - y0). */
    fj_reference_eval(&r, 0.002F, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, 0.3, 5e-8);
    FJ_CHECK(fabs((double)yd) < 1e-4);
    /* Negative time (before start) stays at y0 with zero slope. */
    fj_reference_eval(&r, -1.0F, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, 0.3, 1e-7);
    FJ_CHECK_NEAR(yd, 0.0, 0.0);
}

static void test_blend_derivative_is_consistent(void)
{
    /* y' returned must be the derivative of y: central differences over the blend. */
    const fj_reference_params_t p = {0.8F, 2.0F, 0.3F, 0.1F, 1.5F};
    fj_reference_t r;
    FJ_CHECK(fj_reference_init(&r, &p) == FJ_OK);
    float y = 0.0F;
    float yd = 0.0F;
    fj_reference_eval(&r, 0.0F, -0.6F, &y, &yd);
    const float h = 1.0e-3F;
    for (int k = 1; k < 30; k++) {
        const float t = 0.05F * (float)k;
        float ym = 0.0F;
        float yp = 0.0F;
        float ydm = 0.0F;
        float ydp = 0.0F;
        fj_reference_eval(&r, t - h, 0.0F, &ym, &ydm);
        fj_reference_eval(&r, t + h, 0.0F, &yp, &ydp);
        fj_reference_eval(&r, t, 0.0F, &y, &yd);
        FJ_CHECK_NEAR(yd, ((double)yp - (double)ym) / (2.0 * (double)h), 2e-3);
    }
}

static void test_init_errors(void)
{
    fj_reference_params_t p;
    fj_reference_t r;
    fj_reference_params_default(&p);
    FJ_CHECK(fj_reference_init(NULL, &p) == FJ_ERR_NULL);
    FJ_CHECK(fj_reference_init(&r, NULL) == FJ_ERR_NULL);
    float *fields[] = {&p.amplitude, &p.omega, &p.phase, &p.offset, &p.blend_s};
    for (int i = 0; i < 5; i++) {
        fj_reference_params_default(&p);
        *fields[i] = NAN;
        FJ_CHECK(fj_reference_init(&r, &p) == FJ_ERR_NOT_FINITE);
        *fields[i] = -INFINITY;
        FJ_CHECK(fj_reference_init(&r, &p) == FJ_ERR_NOT_FINITE);
    }
    fj_reference_params_default(&p);
    p.omega = -1.0F;
    FJ_CHECK(fj_reference_init(&r, &p) == FJ_ERR_RANGE);
    fj_reference_params_default(&p);
    p.blend_s = -0.1F;
    FJ_CHECK(fj_reference_init(&r, &p) == FJ_ERR_RANGE);
    /* Negative amplitude, phase and offset are fine. */
    fj_reference_params_default(&p);
    p.amplitude = -2.0F;
    p.offset = -3.0F;
    p.phase = -100.0F;
    FJ_CHECK(fj_reference_init(&r, &p) == FJ_OK);
}

int main(void)
{
    FJ_RUN(test_default_is_sin_t_minus_1);
    FJ_RUN(test_general_trajectory_and_derivative);
    FJ_RUN(test_blend);
    FJ_RUN(test_blend_derivative_is_consistent);
    FJ_RUN(test_init_errors);
    return FJ_TEST_END();
}
