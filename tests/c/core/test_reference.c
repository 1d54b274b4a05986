/*
 * Black-box tests of fj_reference (fj_reference.h): sin(t - 1) and its derivative at t = k Ts, the
 * start-up blend (values, C1 continuity at both ends), a phase that keeps its resolution over days,
 * parameter errors.
 */
#include <math.h>
#include <string.h>

#include "fj_reference.h"
#include "fj_test.h"

/* Steps the reference to step k (from its current step) and returns y, y' there. */
static void step_to(fj_reference_t *r, uint32_t k, float y_meas, float *y, float *yd)
{
    while (r->k < k) {
        fj_reference_step(r, y_meas, y, yd);
    }
    fj_reference_step(r, y_meas, y, yd);
}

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
    FJ_CHECK(fj_reference_init(&r, &p, 0.5F) == FJ_OK);
    float y = 0.0F;
    float yd = 0.0F;
    /* sin(-1) = -0.8414709848, cos(-1) = 0.5403023059; y_meas is irrelevant without a blend. */
    step_to(&r, 0U, 5.0F, &y, &yd);
    FJ_CHECK_NEAR(y, -0.8414709848, 1e-6);
    FJ_CHECK_NEAR(yd, 0.5403023059, 1e-6);
    step_to(&r, 2U, 0.0F, &y, &yd); /* t = 1 */
    FJ_CHECK_NEAR(y, 0.0, 1e-7);
    FJ_CHECK_NEAR(yd, 1.0, 1e-7);
    /* sin(1.5) = 0.9974949866, cos(1.5) = 0.0707372017 */
    step_to(&r, 5U, 0.0F, &y, &yd); /* t = 2.5 */
    FJ_CHECK_NEAR(y, 0.9974949866, 1e-6);
    FJ_CHECK_NEAR(yd, 0.0707372017, 1e-6);
    FJ_CHECK(r.k == 6U);
}

static void test_general_trajectory_and_derivative(void)
{
    /* y = 0.2 + 0.5 sin(3 t + 0.4), y' = 1.5 cos(3 t + 0.4), over 20 s at 1 kHz: every quadrant. */
    const fj_reference_params_t p = {0.5F, 3.0F, 0.4F, 0.2F, 0.0F};
    fj_reference_t r;
    FJ_CHECK(fj_reference_init(&r, &p, 1.0e-3F) == FJ_OK);
    double worst_y = 0.0;
    double worst_yd = 0.0;
    for (uint32_t k = 0U; k < 20000U; k++) {
        float y = 0.0F;
        float yd = 0.0F;
        fj_reference_step(&r, 0.0F, &y, &yd);
        const double t = (double)k * (double)1.0e-3F;
        worst_y = fmax(worst_y, fabs((double)y - (0.2 + 0.5 * sin(3.0 * t + 0.4))));
        worst_yd = fmax(worst_yd, fabs((double)yd - 1.5 * cos(3.0 * t + 0.4)));
    }
    /* omega Ts / 2 pi is a float: a relative 6e-8 in frequency, 60 rad x 6e-8 of phase after 20 s */
    FJ_CHECK(worst_y < 5e-6);
    FJ_CHECK(worst_yd < 1.5e-5);
    /* omega = 0: a constant offset + amplitude sin(phase), zero derivative. */
    const fj_reference_params_t c = {2.0F, 0.0F, 0.5235988F, -1.0F, 0.0F};
    FJ_CHECK(fj_reference_init(&r, &c, 1.0e-3F) == FJ_OK);
    float y = 0.0F;
    float yd = 1.0F;
    step_to(&r, 7000U, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, 0.0, 1e-6); /* -1 + 2 sin(pi/6) */
    FJ_CHECK_NEAR(yd, 0.0, 0.0);
    /* A negative phase many turns away, and omega Ts beyond a turn per step, are the same angles. */
    const fj_reference_params_t far = {1.0F, 7000.0F, -100.0F, 0.0F, 0.0F};
    FJ_CHECK(fj_reference_init(&r, &far, 1.0e-3F) == FJ_OK);
    step_to(&r, 3U, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, sin(7000.0 * 3.0 * (double)1.0e-3F - 100.0), 2e-5);
}

static void test_the_phase_keeps_its_resolution(void)
{
    /* After 5.5 h a float t = k Ts has a resolution of 2 ms; the phase must not care: at 2e6 steps
     * of 10 ms y_r is still sin(omega k Ts + phase) to the increment's float rounding. */
    const fj_reference_params_t p = {1.0F, 3.0F, 0.0F, 0.0F, 0.0F};
    fj_reference_t r;
    FJ_CHECK(fj_reference_init(&r, &p, 1.0e-2F) == FJ_OK);
    const uint32_t k_end = 2000000U;
    float y = 0.0F;
    float yd = 0.0F;
    step_to(&r, k_end - 1U, 0.0F, &y, &yd);
    float y_next = 0.0F;
    float yd_next = 0.0F;
    fj_reference_step(&r, 0.0F, &y_next, &yd_next);
    /* consecutive steps differ by omega Ts in angle: y' Ts to first order, however late */
    FJ_CHECK_NEAR((double)y_next - (double)y, (double)yd * 1.0e-2, 5e-4); /* + O((omega Ts)^2) */
    /* and the angle is the exact product of the float increment and k (in turns, modulo 1) */
    const double turns_inc = (double)r.turns_inc / 18446744073709551616.0;
    const double turns = fmod(turns_inc * (double)k_end, 1.0);
    FJ_CHECK_NEAR(y_next, sin(2.0 * 3.14159265358979323846 * turns), 2e-7);
}

static void test_blend(void)
{
    fj_reference_params_t p;
    fj_reference_params_default(&p);
    p.blend_s = 2.0F;
    fj_reference_t r;
    FJ_CHECK(fj_reference_init(&r, &p, 0.0005F) == FJ_OK);
    float y = 0.0F;
    float yd = 1.0F;
    /* t = 0: the arm's angle, at rest (b(0) = b'(0) = 0). */
    step_to(&r, 0U, 0.3F, &y, &yd);
    FJ_CHECK_NEAR(y, 0.3, 1e-7);
    FJ_CHECK_NEAR(yd, 0.0, 0.0);
    /* Near t = 0 the blend is flat: y - y0 ~ 10 s^3 (y_r(0) - y0). */
    step_to(&r, 4U, 0.0F, &y, &yd); /* t = 0.002 */
    FJ_CHECK_NEAR(y, 0.3, 5e-8);
    FJ_CHECK(fabs((double)yd) < 1e-4);
    /* y0 is latched at the first step; later y_meas is ignored.
     * t = 1 (s = 1/2): b = 10/8 - 15/16 + 6/32 = 1/2, b' = 30 (1/4)(1/4) = 1.875 per unit s;
     * y_r(1) = sin 0 = 0, y_r'(1) = 1. y = 0.3 + 0.5 (0 - 0.3) = 0.15,
     * y' = 1.875 / 2 * (0 - 0.3) + 0.5 * 1 = 0.21875. */
    step_to(&r, 2000U, -9.0F, &y, &yd);
    FJ_CHECK_NEAR(r.y0, 0.3, 1e-7);
    FJ_CHECK_NEAR(y, 0.15, 1e-6);
    FJ_CHECK_NEAR(yd, 0.21875, 1e-6);
    /* C1 at the end: just before, 1 - b ~ 10 (1 - s)^3 and b' ~ 30 (1 - s)^2, s = 1 - 2.5e-4;
     * the gap to the trajectory is ~1e-10 in value and ~1e-6 in slope. */
    step_to(&r, 3999U, 0.0F, &y, &yd); /* t = 2 - 0.0005 */
    FJ_CHECK_NEAR(y, sin(1.0 - 0.0005), 1e-6);
    FJ_CHECK_NEAR(yd, cos(1.0 - 0.0005), 1e-5);
    /* t = blend_s: exactly the trajectory sin(1), cos(1). */
    step_to(&r, 4000U, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, 0.8414709848, 1e-6);
    FJ_CHECK_NEAR(yd, 0.5403023059, 1e-6);
    /* After the blend: the trajectory. */
    step_to(&r, 6000U, 0.0F, &y, &yd);
    FJ_CHECK_NEAR(y, sin(2.0), 1e-6);
    FJ_CHECK_NEAR(yd, cos(2.0), 1e-6);
}

static void test_blend_derivative_is_consistent(void)
{
    /* y' returned must be the derivative of y: central differences over the blend. */
    const fj_reference_params_t p = {0.8F, 2.0F, 0.3F, 0.1F, 1.5F};
    fj_reference_t r;
    const float h = 1.0e-3F;
    FJ_CHECK(fj_reference_init(&r, &p, h) == FJ_OK);
    float ym = 0.0F;
    float ydm = 0.0F;
    float y = 0.0F;
    float yd = 0.0F;
    fj_reference_step(&r, -0.6F, &ym, &ydm);
    fj_reference_step(&r, 0.0F, &y, &yd);
    for (uint32_t k = 2U; k < 1600U; k++) {
        float yp = 0.0F;
        float ydp = 0.0F;
        fj_reference_step(&r, 0.0F, &yp, &ydp);
        FJ_CHECK_NEAR(yd, ((double)yp - (double)ym) / (2.0 * (double)h), 2e-3);
        ym = y;
        y = yp;
        yd = ydp;
    }
}

static void test_init_errors(void)
{
    fj_reference_params_t p;
    fj_reference_t r;
    fj_reference_params_default(&p);
    FJ_CHECK(fj_reference_init(NULL, &p, 1e-3F) == FJ_ERR_NULL);
    FJ_CHECK(fj_reference_init(&r, NULL, 1e-3F) == FJ_ERR_NULL);
    float *fields[] = {&p.amplitude, &p.omega, &p.phase, &p.offset, &p.blend_s};
    for (int i = 0; i < 5; i++) {
        fj_reference_params_default(&p);
        *fields[i] = NAN;
        FJ_CHECK(fj_reference_init(&r, &p, 1e-3F) == FJ_ERR_NOT_FINITE);
        *fields[i] = -INFINITY;
        FJ_CHECK(fj_reference_init(&r, &p, 1e-3F) == FJ_ERR_NOT_FINITE);
    }
    fj_reference_params_default(&p);
    FJ_CHECK(fj_reference_init(&r, &p, NAN) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_reference_init(&r, &p, 0.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_reference_init(&r, &p, -1e-3F) == FJ_ERR_RANGE);
    p.omega = -1.0F;
    FJ_CHECK(fj_reference_init(&r, &p, 1e-3F) == FJ_ERR_RANGE);
    fj_reference_params_default(&p);
    p.blend_s = -0.1F;
    FJ_CHECK(fj_reference_init(&r, &p, 1e-3F) == FJ_ERR_RANGE);
    /* Negative amplitude, phase and offset are fine. */
    fj_reference_params_default(&p);
    p.amplitude = -2.0F;
    p.offset = -3.0F;
    p.phase = -100.0F;
    FJ_CHECK(fj_reference_init(&r, &p, 1e-3F) == FJ_OK);
}

int main(void)
{
    FJ_RUN(test_default_is_sin_t_minus_1);
    FJ_RUN(test_general_trajectory_and_derivative);
    FJ_RUN(test_the_phase_keeps_its_resolution);
    FJ_RUN(test_blend);
    FJ_RUN(test_blend_derivative_is_consistent);
    FJ_RUN(test_init_errors);
    return FJ_TEST_END();
}
