#include "fj_g4_safety.h"

#include <math.h>

fj_g4_duty_t fj_g4_duty(float volts, float vbus_v, float modulation_max, uint32_t arr, bool enable)
{
    fj_g4_duty_t d;
    float max = modulation_max;
    if (!(max > 0.0F)) { /* also NaN */
        max = 0.0F;
    } else if (max > 1.0F) {
        max = 1.0F;
    }
    float m = (vbus_v > 0.0F) ? (volts / vbus_v) : NAN;
    d.enable = enable && isfinite(m);
    if (!d.enable) {
        m = 0.0F;
    } else if (m > max) {
        m = max;
    } else if (m < -max) {
        m = -max;
    }
    const float half = (float)arr * 0.5F;
    d.ccr_a = (uint32_t)lroundf(half * (1.0F + m));
    d.ccr_b = (uint32_t)lroundf(half * (1.0F - m));
    d.modulation = m;
    return d;
}

float fj_g4_vbus_volts(uint16_t code, float divider_gain)
{
    if (code > FJ_G4_ADC_FULL_SCALE) {
        return -1.0F;
    }
    return (float)code * (FJ_G4_ADC_VREF_V / (float)FJ_G4_ADC_FULL_SCALE) * divider_gain;
}

bool fj_g4_vbus_update(fj_g4_vbus_monitor_t *m, float vbus_v, bool enabled)
{
    const bool in_range = (vbus_v >= m->under_v) && (vbus_v <= m->over_v); /* false for NaN too */
    if (!enabled || in_range) {
        m->count = 0U;
        return false;
    }
    if (m->count < m->samples) {
        m->count++;
    }
    return m->count >= m->samples;
}

bool fj_g4_deadline_update(fj_g4_deadline_t *d, uint32_t misses, bool enabled)
{
    if (!enabled) {
        d->level = 0U;
        d->periods = 0U;
        return false;
    }
    d->level = (misses > (UINT32_MAX - d->level)) ? UINT32_MAX : d->level + misses;
    d->periods++;
    if (d->periods >= d->leak_periods) {
        d->periods = 0U;
        d->level = (d->level > 0U) ? d->level - 1U : 0U;
    }
    return d->level > d->limit;
}

fj_g4_reset_cause_t fj_g4_reset_cause(uint32_t csr)
{
    static const struct {
        uint32_t flag;
        fj_g4_reset_cause_t cause;
    } order[] = {
        {FJ_G4_CSR_LPWRRSTF, FJ_G4_RESET_LOW_POWER},   {FJ_G4_CSR_WWDGRSTF, FJ_G4_RESET_WWDG},
        {FJ_G4_CSR_IWDGRSTF, FJ_G4_RESET_IWDG},        {FJ_G4_CSR_SFTRSTF, FJ_G4_RESET_SOFTWARE},
        {FJ_G4_CSR_OBLRSTF, FJ_G4_RESET_OPTION_BYTES}, {FJ_G4_CSR_BORRSTF, FJ_G4_RESET_BROWN_OUT},
        {FJ_G4_CSR_PINRSTF, FJ_G4_RESET_PIN},
    };
    for (uint32_t i = 0U; i < (uint32_t)(sizeof order / sizeof order[0]); i++) {
        if ((csr & order[i].flag) != 0U) {
            return order[i].cause;
        }
    }
    return FJ_G4_RESET_UNKNOWN;
}

uint8_t fj_g4_reset_flags(uint32_t csr) { return (uint8_t)((csr >> 24) & 0xFEU); /* bit 24: reserved */ }

void fj_g4_offset_start(fj_g4_offset_acc_t *acc)
{
    acc->sum = 0U;
    acc->n = 0U;
    acc->min = 0xFFFFU;
    acc->max = 0U;
    acc->unreadable = false;
}

void fj_g4_offset_add(fj_g4_offset_acc_t *acc, uint16_t code)
{
    if (code > FJ_G4_ADC_FULL_SCALE) {
        acc->unreadable = true;
        return;
    }
    acc->sum += code;
    acc->n++;
    acc->min = (code < acc->min) ? code : acc->min;
    acc->max = (code > acc->max) ? code : acc->max;
}

bool fj_g4_offset_result(const fj_g4_offset_acc_t *acc, uint16_t max_deviation, uint16_t max_spread, uint16_t *offset)
{
    *offset = (uint16_t)FJ_G4_ADC_MID;
    if ((acc->n == 0U) || acc->unreadable) {
        return false;
    }
    const uint32_t mean = (acc->sum + acc->n / 2U) / acc->n;
    const uint32_t deviation = (mean > FJ_G4_ADC_MID) ? (mean - FJ_G4_ADC_MID) : (FJ_G4_ADC_MID - mean);
    if ((deviation > max_deviation) || ((uint32_t)(acc->max - acc->min) > max_spread)) {
        return false;
    }
    *offset = (uint16_t)mean;
    return true;
}

uint16_t fj_g4_current_code(uint16_t raw, uint16_t offset)
{
    if (raw > FJ_G4_ADC_FULL_SCALE) {
        return (uint16_t)FJ_G4_CODE_INVALID;
    }
    const int32_t code = (int32_t)raw - (int32_t)offset + (int32_t)FJ_G4_ADC_MID;
    if (code < 0) {
        return 0U;
    }
    return (code > (int32_t)FJ_G4_ADC_FULL_SCALE) ? (uint16_t)FJ_G4_ADC_FULL_SCALE : (uint16_t)code;
}

static uint16_t clamp_code(float code)
{
    if (code <= 0.0F) {
        return 0U;
    }
    return (code >= (float)FJ_G4_ADC_FULL_SCALE) ? (uint16_t)FJ_G4_ADC_FULL_SCALE : (uint16_t)lroundf(code);
}

void fj_g4_trip_codes(uint16_t offset, float trip_a, float range_a, uint16_t *high, uint16_t *low)
{
    const float counts = trip_a / range_a * (float)FJ_G4_ADC_MID;
    if (!(trip_a > 0.0F) || !(range_a > 0.0F) || !isfinite(counts)) {
        *high = 0U;
        *low = (uint16_t)FJ_G4_ADC_FULL_SCALE;
        return;
    }
    *high = clamp_code((float)offset + counts);
    *low = clamp_code((float)offset - counts);
}

void fj_g4_iwdg_config(uint32_t timeout_us, uint32_t *pr, uint32_t *rlr)
{
    for (uint32_t p = 0U; p <= 6U; p++) {
        const uint64_t tick_den = (uint64_t)(4UL << p) * 1000000ULL; /* ticks = timeout_us x LSI / tick_den */
        const uint64_t ticks = ((uint64_t)timeout_us * FJ_G4_LSI_HZ + tick_den - 1U) / tick_den;
        if ((ticks <= 4096U) || (p == 6U)) {
            *pr = p;
            *rlr = (ticks < 2U) ? 1U : ((ticks > 4096U) ? 4095U : (uint32_t)(ticks - 1U));
            return;
        }
    }
}

uint32_t fj_g4_iwdg_timeout_us(uint32_t period_us)
{
    const uint64_t t = (uint64_t)period_us * FJ_G4_IWDG_PERIODS;
    if (t < FJ_G4_IWDG_MIN_US) {
        return FJ_G4_IWDG_MIN_US;
    }
    return (t > UINT32_MAX) ? UINT32_MAX : (uint32_t)t;
}

bool fj_g4_feed_allowed(bool period_ran, bool in_time, bool bridge_off, uint32_t busy_us, uint32_t max_busy_us)
{
    if (period_ran) {
        return in_time;
    }
    return bridge_off && (busy_us < max_busy_us);
}
