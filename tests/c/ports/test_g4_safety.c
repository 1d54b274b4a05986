/* The STM32G4 port's protection decisions (firmware/ports/stm32g4/fj_g4_safety.h), every branch:
 * duty and modulation limit, bus voltage and its monitor, the deadline bucket, the reset cause,
 * the current offset calibration and the trip thresholds, the IWDG setting and feed policy. */
#include <math.h>
#include <stdint.h>

#include "fj_g4_safety.h"
#include "fj_test.h"

#define ARR 4250U

static void test_duty_scales_by_the_measured_bus(void)
{
    const fj_g4_duty_t d = fj_g4_duty(6.0F, 24.0F, 0.95F, ARR, true); /* m = 0.25 */
    FJ_CHECK(d.enable);
    FJ_CHECK_NEAR(d.modulation, 0.25F, 1e-6F);
    FJ_CHECK_EQ_INT(d.ccr_a, 2656);                                      /* 2125 x 1.25 = 2656.25 */
    FJ_CHECK_EQ_INT(d.ccr_b, 1594);                                      /* 2125 x 0.75 = 1593.75 */
    const fj_g4_duty_t half = fj_g4_duty(6.0F, 12.0F, 0.95F, ARR, true); /* the same u, half the bus */
    FJ_CHECK_NEAR(half.modulation, 0.5F, 1e-6F);
    const fj_g4_duty_t neg = fj_g4_duty(-3.0F, 12.0F, 0.95F, ARR, true);
    FJ_CHECK_NEAR(neg.modulation, -0.25F, 1e-6F);
    FJ_CHECK(neg.ccr_a < neg.ccr_b);
}

static void test_duty_is_limited(void)
{
    const fj_g4_duty_t up = fj_g4_duty(30.0F, 12.0F, 0.95F, ARR, true);
    FJ_CHECK_NEAR(up.modulation, 0.95F, 1e-6F);
    FJ_CHECK_EQ_INT(up.ccr_a, 4144); /* 2125 x 1.95 = 4143.75 */
    FJ_CHECK_EQ_INT(up.ccr_b, 106);  /* each low side on for 2.5 % of a period at least */
    const fj_g4_duty_t down = fj_g4_duty(-30.0F, 12.0F, 0.95F, ARR, true);
    FJ_CHECK_NEAR(down.modulation, -0.95F, 1e-6F);
    FJ_CHECK_NEAR(fj_g4_duty(30.0F, 12.0F, 1.5F, ARR, true).modulation, 1.0F, 1e-6F); /* max <= 1 */
    const fj_g4_duty_t none = fj_g4_duty(30.0F, 12.0F, -0.1F, ARR, true);             /* max >= 0 */
    FJ_CHECK_NEAR(none.modulation, 0.0F, 0.0F);
    FJ_CHECK(none.enable);
    FJ_CHECK_NEAR(fj_g4_duty(3.0F, 12.0F, NAN, ARR, true).modulation, 0.0F, 0.0F);
}

static void test_duty_off(void)
{
    const float bad_u[] = {NAN, INFINITY};
    for (unsigned i = 0U; i < 2U; i++) {
        const fj_g4_duty_t d = fj_g4_duty(bad_u[i], 12.0F, 0.95F, ARR, true);
        FJ_CHECK(!d.enable);
        FJ_CHECK_EQ_INT(d.ccr_a, ARR / 2U);
        FJ_CHECK_EQ_INT(d.ccr_b, ARR / 2U);
    }
    FJ_CHECK(!fj_g4_duty(1.0F, 0.0F, 0.95F, ARR, true).enable);  /* no bus */
    FJ_CHECK(!fj_g4_duty(1.0F, -1.0F, 0.95F, ARR, true).enable); /* unreadable bus */
    FJ_CHECK(!fj_g4_duty(1.0F, NAN, 0.95F, ARR, true).enable);
    const fj_g4_duty_t off = fj_g4_duty(6.0F, 24.0F, 0.95F, ARR, false);
    FJ_CHECK(!off.enable);
    FJ_CHECK_NEAR(off.modulation, 0.0F, 0.0F);
}

static void test_vbus_volts(void)
{
    const float gain = 106.8F / 6.8F;
    FJ_CHECK_NEAR(fj_g4_vbus_volts(0U, gain), 0.0F, 0.0F);
    FJ_CHECK_NEAR(fj_g4_vbus_volts(4095U, gain), 51.83F, 0.01F);
    FJ_CHECK_NEAR(fj_g4_vbus_volts(1896U, gain), 24.0F, 0.02F); /* 24 V = 1.528 V at the pin */
    FJ_CHECK_NEAR(fj_g4_vbus_volts(4096U, gain), -1.0F, 0.0F);
    FJ_CHECK_NEAR(fj_g4_vbus_volts(0xFFFFU, gain), -1.0F, 0.0F);
}

static void test_vbus_monitor(void)
{
    fj_g4_vbus_monitor_t m = {9.0F, 28.0F, 3U, 0U};
    FJ_CHECK(!fj_g4_vbus_update(&m, 12.0F, true));
    FJ_CHECK(!fj_g4_vbus_update(&m, 5.0F, false)); /* not ENABLED: never, and the count restarts */
    FJ_CHECK_EQ_INT(m.count, 0);
    FJ_CHECK(!fj_g4_vbus_update(&m, 8.9F, true));
    FJ_CHECK(!fj_g4_vbus_update(&m, 30.0F, true));
    FJ_CHECK(fj_g4_vbus_update(&m, -1.0F, true)); /* the third in a row, unreadable counts */
    FJ_CHECK(fj_g4_vbus_update(&m, NAN, true));   /* stays due, the count saturates */
    FJ_CHECK_EQ_INT(m.count, 3);
    FJ_CHECK(!fj_g4_vbus_update(&m, 9.0F, true)); /* the limits are in range */
    FJ_CHECK(!fj_g4_vbus_update(&m, 28.0F, true));
    FJ_CHECK(!fj_g4_vbus_update(&m, 29.0F, true)); /* one glitch: no fault */
    FJ_CHECK(!fj_g4_vbus_update(&m, 12.0F, true));
    FJ_CHECK_EQ_INT(m.count, 0);
}

static void test_deadline_bucket(void)
{
    fj_g4_deadline_t d = {3U, 100U, 0U, 0U};
    FJ_CHECK(!fj_g4_deadline_update(&d, 3U, true)); /* at the limit: not beyond */
    for (unsigned i = 0U; i < 99U; i++) {
        FJ_CHECK(!fj_g4_deadline_update(&d, 0U, true));
    }
    FJ_CHECK_EQ_INT(d.level, 2); /* one leaked after 100 periods */
    FJ_CHECK(!fj_g4_deadline_update(&d, 1U, true));
    FJ_CHECK(fj_g4_deadline_update(&d, 1U, true));   /* 4 > 3 */
    FJ_CHECK(!fj_g4_deadline_update(&d, 7U, false)); /* outside ENABLED: emptied */
    FJ_CHECK_EQ_INT(d.level, 0);
    for (unsigned i = 0U; i < 200U; i++) { /* leaking an empty bucket stays at 0 */
        FJ_CHECK(!fj_g4_deadline_update(&d, 0U, true));
    }
    FJ_CHECK_EQ_INT(d.level, 0);
    d.level = UINT32_MAX - 1U;
    FJ_CHECK(fj_g4_deadline_update(&d, 5U, true)); /* saturates instead of wrapping */
    FJ_CHECK(d.level >= UINT32_MAX - 1U);
}

static void test_reset_cause(void)
{
    FJ_CHECK_EQ_INT(fj_g4_reset_cause(0U), FJ_G4_RESET_UNKNOWN);
    FJ_CHECK_EQ_INT(fj_g4_reset_cause(0x3U), FJ_G4_RESET_UNKNOWN); /* LSION, LSIRDY: no reset flag */
    FJ_CHECK_EQ_INT(fj_g4_reset_cause(FJ_G4_CSR_PINRSTF), FJ_G4_RESET_PIN);
    FJ_CHECK_EQ_INT(fj_g4_reset_cause(FJ_G4_CSR_PINRSTF | FJ_G4_CSR_BORRSTF), FJ_G4_RESET_BROWN_OUT);
    FJ_CHECK_EQ_INT(fj_g4_reset_cause(FJ_G4_CSR_PINRSTF | FJ_G4_CSR_SFTRSTF), FJ_G4_RESET_SOFTWARE);
    FJ_CHECK_EQ_INT(fj_g4_reset_cause(FJ_G4_CSR_PINRSTF | FJ_G4_CSR_IWDGRSTF), FJ_G4_RESET_IWDG);
    FJ_CHECK_EQ_INT(fj_g4_reset_cause(FJ_G4_CSR_PINRSTF | FJ_G4_CSR_WWDGRSTF), FJ_G4_RESET_WWDG);
    FJ_CHECK_EQ_INT(fj_g4_reset_cause(FJ_G4_CSR_PINRSTF | FJ_G4_CSR_LPWRRSTF), FJ_G4_RESET_LOW_POWER);
    FJ_CHECK_EQ_INT(fj_g4_reset_cause(FJ_G4_CSR_PINRSTF | FJ_G4_CSR_OBLRSTF), FJ_G4_RESET_OPTION_BYTES);
    /* accumulated flags (no RMVF in between): the watchdog wins over the power-on */
    FJ_CHECK_EQ_INT(fj_g4_reset_cause(FJ_G4_CSR_PINRSTF | FJ_G4_CSR_BORRSTF | FJ_G4_CSR_IWDGRSTF), FJ_G4_RESET_IWDG);
    FJ_CHECK_EQ_INT(fj_g4_reset_flags(FJ_G4_CSR_PINRSTF | FJ_G4_CSR_BORRSTF | 0x3U), 0x0C);
    FJ_CHECK_EQ_INT(fj_g4_reset_flags(0xFFFFFFFFUL), 0xFE); /* bit 24 is reserved */
}

static void fill(fj_g4_offset_acc_t *acc, uint16_t base, uint16_t spread, unsigned n)
{
    fj_g4_offset_start(acc);
    for (unsigned i = 0U; i < n; i++) {
        fj_g4_offset_add(acc, (uint16_t)(base + (i % 2U) * spread));
    }
}

static void test_offset_calibration(void)
{
    fj_g4_offset_acc_t acc;
    uint16_t offset = 0U;
    fill(&acc, 2100U, 4U, 64U); /* mean 2102 */
    FJ_CHECK(fj_g4_offset_result(&acc, 200U, 40U, &offset));
    FJ_CHECK_EQ_INT(offset, 2102);
    fill(&acc, 2249U, 0U, 64U); /* 201 counts off: an amplifier not at its reference, or a current */
    FJ_CHECK(!fj_g4_offset_result(&acc, 200U, 40U, &offset));
    FJ_CHECK_EQ_INT(offset, 2048);
    fill(&acc, 1848U, 0U, 64U); /* exactly 200 below: accepted */
    FJ_CHECK(fj_g4_offset_result(&acc, 200U, 40U, &offset));
    FJ_CHECK_EQ_INT(offset, 1848);
    fill(&acc, 2000U, 41U, 64U); /* noisy */
    FJ_CHECK(!fj_g4_offset_result(&acc, 200U, 40U, &offset));
    fj_g4_offset_start(&acc); /* no sample */
    FJ_CHECK(!fj_g4_offset_result(&acc, 200U, 40U, &offset));
    fill(&acc, 2048U, 0U, 8U);
    fj_g4_offset_add(&acc, 0xFFFFU); /* an ADC timeout */
    FJ_CHECK_EQ_INT(acc.n, 8);
    FJ_CHECK(!fj_g4_offset_result(&acc, 200U, 40U, &offset));
}

static void test_current_code(void)
{
    FJ_CHECK_EQ_INT(fj_g4_current_code(2100U, 2100U), 2048);
    FJ_CHECK_EQ_INT(fj_g4_current_code(2200U, 2100U), 2148);
    FJ_CHECK_EQ_INT(fj_g4_current_code(10U, 2100U), 0);        /* below: clamped */
    FJ_CHECK_EQ_INT(fj_g4_current_code(4095U, 1900U), 4095);   /* above: clamped */
    FJ_CHECK_EQ_INT(fj_g4_current_code(4096U, 2048U), 0xFFFF); /* unreadable stays unreadable */
}

static void test_trip_codes(void)
{
    uint16_t high = 0U;
    uint16_t low = 0U;
    fj_g4_trip_codes(2048U, 4.5F, 5.0F, &high, &low); /* 0.9 x 2048 = 1843 counts */
    FJ_CHECK_EQ_INT(high, 3891);
    FJ_CHECK_EQ_INT(low, 205);
    fj_g4_trip_codes(2148U, 4.5F, 5.0F, &high, &low); /* follows the offset */
    FJ_CHECK_EQ_INT(high, 3991);
    FJ_CHECK_EQ_INT(low, 305);
    fj_g4_trip_codes(2048U, 6.0F, 5.0F, &high, &low); /* beyond the range: the rails */
    FJ_CHECK_EQ_INT(high, 4095);
    FJ_CHECK_EQ_INT(low, 0);
    const float bad[][2] = {{0.0F, 5.0F}, {-1.0F, 5.0F}, {NAN, 5.0F}, {4.5F, 0.0F}, {INFINITY, 5.0F}};
    for (unsigned i = 0U; i < 5U; i++) { /* no valid threshold: trip at once */
        fj_g4_trip_codes(2048U, bad[i][0], bad[i][1], &high, &low);
        FJ_CHECK_EQ_INT(high, 0);
        FJ_CHECK_EQ_INT(low, 4095);
    }
}

static void test_iwdg_config(void)
{
    uint32_t pr = 99U;
    uint32_t rlr = 0U;
    fj_g4_iwdg_config(10000U, &pr, &rlr); /* 10 ms: /4 (8 kHz, 125 us ticks), 80 ticks */
    FJ_CHECK_EQ_INT(pr, 0);
    FJ_CHECK_EQ_INT(rlr, 79);
    fj_g4_iwdg_config(512000U, &pr, &rlr); /* the most /4 reaches: 4096 ticks */
    FJ_CHECK_EQ_INT(pr, 0);
    FJ_CHECK_EQ_INT(rlr, 4095);
    fj_g4_iwdg_config(512001U, &pr, &rlr); /* one more: /8 */
    FJ_CHECK_EQ_INT(pr, 1);
    FJ_CHECK_EQ_INT(rlr, 2048);
    fj_g4_iwdg_config(100U, &pr, &rlr); /* below one tick: the shortest */
    FJ_CHECK_EQ_INT(pr, 0);
    FJ_CHECK_EQ_INT(rlr, 1);
    fj_g4_iwdg_config(UINT32_MAX, &pr, &rlr); /* beyond 32.8 s: the longest */
    FJ_CHECK_EQ_INT(pr, 6);
    FJ_CHECK_EQ_INT(rlr, 4095);
    FJ_CHECK_EQ_INT(fj_g4_iwdg_timeout_us(1000U), 10000);   /* 1 kHz: the minimum */
    FJ_CHECK_EQ_INT(fj_g4_iwdg_timeout_us(10000U), 100000); /* 100 Hz: 10 periods */
    FJ_CHECK_EQ_INT(fj_g4_iwdg_timeout_us(UINT32_MAX), UINT32_MAX);
}

static void test_feed_policy(void)
{
    FJ_CHECK(fj_g4_feed_allowed(true, true, false, 0U, 400000U));
    FJ_CHECK(!fj_g4_feed_allowed(true, false, true, 0U, 400000U));       /* overran its period */
    FJ_CHECK(fj_g4_feed_allowed(false, false, true, 160000U, 400000U));  /* ENABLE's design, bridge off */
    FJ_CHECK(!fj_g4_feed_allowed(false, false, true, 400000U, 400000U)); /* a request that hangs */
    FJ_CHECK(!fj_g4_feed_allowed(false, false, false, 10U, 400000U));    /* the bridge on: never */
}

int main(void)
{
    FJ_RUN(test_duty_scales_by_the_measured_bus);
    FJ_RUN(test_duty_is_limited);
    FJ_RUN(test_duty_off);
    FJ_RUN(test_vbus_volts);
    FJ_RUN(test_vbus_monitor);
    FJ_RUN(test_deadline_bucket);
    FJ_RUN(test_reset_cause);
    FJ_RUN(test_offset_calibration);
    FJ_RUN(test_current_code);
    FJ_RUN(test_trip_codes);
    FJ_RUN(test_iwdg_config);
    FJ_RUN(test_feed_policy);
    return FJ_TEST_END();
}
