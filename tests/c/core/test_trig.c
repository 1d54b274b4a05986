/*
 * Black-box tests of fj_trig (fj_trig.h): sin and cos against double precision over the angles the
 * step sees and at every quadrant boundary, the phase in turns, non-finite and huge arguments.
 */
#include <math.h>

#include "fj_test.h"
#include "fj_trig.h"

static const double two_pi = 6.28318530717958647692;

static void test_sincos_is_within_a_unit_in_the_last_place(void)
{
    double worst = 0.0;
    for (int i = -200000; i <= 200000; i++) {
        const float x = (float)i * 1.0e-4F; /* [-20, 20] rad: six turns */
        float s = 2.0F;
        float c = 2.0F;
        fj_sincos(x, &s, &c);
        worst = fmax(worst, fabs((double)s - sin((double)x)));
        worst = fmax(worst, fabs((double)c - cos((double)x)));
    }
    FJ_CHECK(worst < 1.2e-7);
    /* far out (the reduction's error grows with the quadrant count n as n 2^-24 P3-free bits) */
    const float far[] = {804.0F, -804.0F, 12345.678F, 51000.0F};
    for (unsigned i = 0U; i < sizeof far / sizeof far[0]; i++) {
        float s = 2.0F;
        float c = 2.0F;
        fj_sincos(far[i], &s, &c);
        FJ_CHECK_NEAR(s, sin((double)far[i]), 2e-6);
        FJ_CHECK_NEAR(c, cos((double)far[i]), 2e-6);
    }
}

static void test_quadrant_boundaries(void)
{
    for (int q = -8; q <= 8; q++) {
        for (int side = -1; side <= 1; side++) {
            const float x = (float)((double)q * two_pi / 8.0) + (float)side * 1.0e-6F; /* +-pi/4 multiples */
            float s = 2.0F;
            float c = 2.0F;
            fj_sincos(x, &s, &c);
            FJ_CHECK_NEAR(s, sin((double)x), 1.2e-7);
            FJ_CHECK_NEAR(c, cos((double)x), 1.2e-7);
        }
    }
    float s = 1.0F;
    float c = 0.0F;
    fj_sincos(0.0F, &s, &c);
    FJ_CHECK_NEAR(s, 0.0, 0.0);
    FJ_CHECK_NEAR(c, 1.0, 0.0);
}

static void test_non_finite_and_huge(void)
{
    const float bad[] = {NAN, INFINITY, -INFINITY};
    for (unsigned i = 0U; i < 3U; i++) {
        float s = 0.0F;
        float c = 0.0F;
        fj_sincos(bad[i], &s, &c);
        FJ_CHECK(isnan(s) && isnan(c));
    }
    const float huge[] = {1.0e6F, -3.0e38F, 3.0e38F};
    for (unsigned i = 0U; i < 3U; i++) {
        float s = 2.0F;
        float c = 2.0F;
        fj_sincos(huge[i], &s, &c); /* the angle is clamped: some angle's sine and cosine */
        FJ_CHECK((fabsf(s) <= 1.0F) && (fabsf(c) <= 1.0F));
        FJ_CHECK_NEAR((double)s * (double)s + (double)c * (double)c, 1.0, 1e-6);
    }
}

static void test_turns(void)
{
    double worst = 0.0;
    for (uint32_t i = 0U; i < 65536U; i++) {
        const uint32_t phase = i * 65537U + 12345U; /* spread over all 2^32, every quadrant */
        float s = 2.0F;
        float c = 2.0F;
        fj_sincos_turns(phase, &s, &c);
        const double a = two_pi * (double)phase / 4294967296.0;
        worst = fmax(worst, fmax(fabs((double)s - sin(a)), fabs((double)c - cos(a))));
    }
    FJ_CHECK(worst < 1.2e-7);
    const uint32_t exact[] = {0U, 0x40000000UL, 0x80000000UL, 0xC0000000UL, 0xFFFFFFFFUL, 0x20000000UL, 0xDFFFFFFFUL};
    for (unsigned i = 0U; i < sizeof exact / sizeof exact[0]; i++) {
        float s = 2.0F;
        float c = 2.0F;
        fj_sincos_turns(exact[i], &s, &c);
        const double a = two_pi * (double)exact[i] / 4294967296.0;
        FJ_CHECK_NEAR(s, sin(a), 1.2e-7);
        FJ_CHECK_NEAR(c, cos(a), 1.2e-7);
    }
}

static void test_tanh(void)
{
    double worst = 0.0;
    for (int i = -120000; i <= 120000; i++) {
        const float y = (float)i * 1.0e-4F; /* [-12, 12]: both branches and the limit */
        const double exact = tanh((double)y);
        const double err = fabs((double)fj_tanh(y) - exact);
        worst = fmax(worst, err / fmax(fabs(exact), 1e-30));
    }
    FJ_CHECK(worst < 2.5e-7);
    FJ_CHECK_NEAR(fj_tanh(0.0F), 0.0, 0.0);
    FJ_CHECK_NEAR(fj_tanh(1.0e-30F), 1.0e-30, 1e-37);
    FJ_CHECK_NEAR(fj_tanh(50.0F), 1.0, 0.0);
    FJ_CHECK_NEAR(fj_tanh(-3.0e38F), -1.0, 0.0);
    FJ_CHECK_NEAR(fj_tanh(INFINITY), 1.0, 0.0);
    FJ_CHECK_NEAR(fj_tanh(-INFINITY), -1.0, 0.0);
    FJ_CHECK(isnan(fj_tanh(NAN)));
}

static void test_floor(void)
{
    const float x[] = {0.0F, 0.5F, 1.0F, -0.5F, -1.0F, -2.5F, 2.5F, 8388607.5F, -8388607.5F, 1.0e10F, -1.0e10F};
    const float expected[] = {0.0F, 0.0F, 1.0F, -1.0F, -1.0F, -3.0F, 2.0F, 8388607.0F, -8388608.0F, 1.0e10F, -1.0e10F};
    for (unsigned i = 0U; i < sizeof x / sizeof x[0]; i++) {
        FJ_CHECK_NEAR(fj_floor(x[i]), expected[i], 0.0);
    }
    FJ_CHECK(isnan(fj_floor(NAN)));
    FJ_CHECK(isinf(fj_floor(-INFINITY)));
}

int main(void)
{
    FJ_RUN(test_sincos_is_within_a_unit_in_the_last_place);
    FJ_RUN(test_quadrant_boundaries);
    FJ_RUN(test_non_finite_and_huge);
    FJ_RUN(test_turns);
    FJ_RUN(test_tanh);
    FJ_RUN(test_floor);
    return FJ_TEST_END();
}
