/**
 * fj_g4_safety: the decisions of the board's protections, as pure functions (no register, no
 * clock): they compile on the host and tests/c/ports/test_g4_safety.c takes every branch. The
 * register code that feeds them and acts on their answers is fj_g4_board.c and fj_drive_stm32g4.c;
 * README.md gives each protection's reason, figure and what the user sees when it trips.
 *
 *   fj_g4_duty            duty of both half-bridges from u and the measured bus voltage, modulation
 *                         limited (bootstrap gate drivers)
 *   fj_g4_vbus_volts      an ADC code of the bus divider in volts
 *   fj_g4_vbus_update     under/over-voltage: FJ_G4_VBUS_SAMPLES periods out of range while ENABLED
 *   fj_g4_deadline_update deadline misses into a leaky bucket: beyond its limit, DEADLINE
 *   fj_g4_reset_cause     the reset cause from an RCC_CSR value
 *   fj_g4_offset_*        current offset calibration with the bridge off: accept or reject
 *   fj_g4_current_code    a raw current code moved by the calibrated offset (2048 = 0 A for the drive)
 *   fj_g4_trip_codes      the over-current trip's DAC codes from the offset and the trip current
 *   fj_g4_iwdg_config     IWDG prescaler and reload for a timeout
 *   fj_g4_feed_allowed    the IWDG feed policy at the end of a control period
 */
#ifndef FJ_G4_SAFETY_H
#define FJ_G4_SAFETY_H

#include <stdbool.h>
#include <stdint.h>

#define FJ_G4_ADC_FULL_SCALE 4095U   /**< 12-bit ADC and DAC */
#define FJ_G4_ADC_MID        2048U   /**< 0 A for the drive (sensors.adc_bits = 12) */
#define FJ_G4_ADC_VREF_V     3.3F    /**< VREF+ = VDDA on the NUCLEO-G474RE */
#define FJ_G4_CODE_INVALID   0xFFFFU /**< an unreadable sample: beyond 12 bits, the drive faults on it */

/* ---- PWM duty ---- */

typedef struct {
    uint32_t ccr_a;   /**< half-bridge A: TIM1_CCR1 = arr x (1 + m) / 2 */
    uint32_t ccr_b;   /**< half-bridge B: TIM1_CCR2 = arr x (1 - m) / 2 */
    bool enable;      /**< MOE: false for a non-finite input, a bus voltage <= 0 or enable = false */
    float modulation; /**< m = u / vbus, clamped to +/- modulation_max; 0 when not enabled */
} fj_g4_duty_t;

/**
 * The bridge's compare values for volts across the motor with vbus_v measured on the bus:
 * m = volts / vbus_v within +/- modulation_max (itself clamped to [0, 1]); each leg's duty stays
 * within [(1 - max) / 2, (1 + max) / 2] so that each low side conducts in every period (the
 * bootstrap capacitors recharge). Not finite, vbus_v <= 0 or enable = false: m = 0, enable = false
 * (both legs at 50 %, MOE off).
 */
fj_g4_duty_t fj_g4_duty(float volts, float vbus_v, float modulation_max, uint32_t arr, bool enable);

/* ---- bus voltage ---- */

/** Volts on the bus for an ADC code of the divider (gain: Vbus / Vpin); code > 4095: -1 (unreadable). */
float fj_g4_vbus_volts(uint16_t code, float divider_gain);

typedef struct {
    float under_v;    /**< below: BUS_VOLTAGE */
    float over_v;     /**< above: BUS_VOLTAGE */
    uint32_t samples; /**< out of range this many periods in a row while ENABLED (>= 1) */
    uint32_t count;   /**< periods out of range in a row so far */
} fj_g4_vbus_monitor_t;

/** One period's bus voltage (negative: unreadable, counts as out of range). Returns true when the
 *  BUS_VOLTAGE fault is due: out of range for m->samples periods in a row while enabled. Outside
 *  ENABLED the count restarts (no fault before a motor is driven: a board may boot before its
 *  power stage is supplied). */
bool fj_g4_vbus_update(fj_g4_vbus_monitor_t *m, float vbus_v, bool enabled);

/* ---- deadline misses ---- */

typedef struct {
    uint32_t limit;        /**< the bucket beyond this: DEADLINE */
    uint32_t leak_periods; /**< one miss leaks out after this many periods (>= 1) */
    uint32_t level;        /**< misses in the bucket */
    uint32_t periods;      /**< periods since the last leak */
} fj_g4_deadline_t;

/** One control period with misses (periods skipped or late) since the previous one. While enabled
 *  the misses fill the bucket and it leaks one per leak_periods periods; returns true (DEADLINE
 *  due) when the level exceeds limit. Not enabled: the bucket empties. */
bool fj_g4_deadline_update(fj_g4_deadline_t *d, uint32_t misses, bool enabled);

/* ---- reset cause ---- */

/** RCC_CSR's reset flags (RM0440 "RCC clock control & status register"), bit positions. */
#define FJ_G4_CSR_OBLRSTF  (1UL << 25)
#define FJ_G4_CSR_PINRSTF  (1UL << 26)
#define FJ_G4_CSR_BORRSTF  (1UL << 27)
#define FJ_G4_CSR_SFTRSTF  (1UL << 28)
#define FJ_G4_CSR_IWDGRSTF (1UL << 29)
#define FJ_G4_CSR_WWDGRSTF (1UL << 30)
#define FJ_G4_CSR_LPWRRSTF (1UL << 31)

typedef enum {
    FJ_G4_RESET_UNKNOWN = 0, /**< no flag (flags cleared and no new reset) */
    FJ_G4_RESET_PIN,         /**< NRST pulled low from outside (the NUCLEO's reset button, ST-LINK) */
    FJ_G4_RESET_BROWN_OUT,   /**< power-on or brown-out (VDD below the BOR threshold) */
    FJ_G4_RESET_SOFTWARE,    /**< SYSRESETREQ (a debugger's reset, a firmware request) */
    FJ_G4_RESET_IWDG,        /**< the independent watchdog: a control loop that stopped */
    FJ_G4_RESET_WWDG,        /**< the window watchdog (not used by this firmware) */
    FJ_G4_RESET_LOW_POWER,   /**< an illegal Stop/Standby entry (option bytes) */
    FJ_G4_RESET_OPTION_BYTES /**< option byte loading (OBL_LAUNCH) */
} fj_g4_reset_cause_t;

/** The cause of the last reset from RCC_CSR: any internal reset also pulls NRST low, so PINRSTF
 *  goes with every other flag and counts only alone; a power-on sets BORRSTF (with PINRSTF). When
 *  several internal flags are set (they accumulate until RMVF), the most specific wins: LPWR, WWDG,
 *  IWDG, software, option bytes, brown-out, pin. */
fj_g4_reset_cause_t fj_g4_reset_cause(uint32_t csr);

/** RCC_CSR's flags byte, bits 31..24, as the BOARD telemetry page carries it (0 if none). */
uint8_t fj_g4_reset_flags(uint32_t csr);

/* ---- current offset calibration ---- */

typedef struct {
    uint32_t sum;
    uint32_t n;
    uint16_t min, max;
    bool unreadable; /**< a sample beyond 12 bits (an ADC timeout) */
} fj_g4_offset_acc_t;

void fj_g4_offset_start(fj_g4_offset_acc_t *acc);
void fj_g4_offset_add(fj_g4_offset_acc_t *acc, uint16_t code);

/** The calibration's verdict: the rounded mean in *offset and true when n >= 1, no sample was
 *  unreadable, |mean - 2048| <= max_deviation and max - min <= max_spread (a quiet amplifier output
 *  at its reference with the bridge off); else false (CONFIG fault), *offset = 2048. */
bool fj_g4_offset_result(const fj_g4_offset_acc_t *acc, uint16_t max_deviation, uint16_t max_spread, uint16_t *offset);

/** A raw current code in the drive's terms: raw - offset + 2048 within 0 .. 4095; raw > 4095 stays
 *  FJ_G4_CODE_INVALID (the drive faults on it). */
uint16_t fj_g4_current_code(uint16_t raw, uint16_t offset);

/** The over-current trip's thresholds in DAC codes (the DAC and the ADC share VREF+): offset +/-
 *  trip_a / range_a x 2048, within 0 .. 4095. A trip current <= 0, non-finite, or a range <= 0:
 *  high = 0 and low = 4095 (the comparators trip at once: no motor without a valid threshold). */
void fj_g4_trip_codes(uint16_t offset, float trip_a, float range_a, uint16_t *high, uint16_t *low);

/* ---- independent watchdog ---- */

#define FJ_G4_LSI_HZ 32000U /**< the IWDG's clock (RM0440: LSI, 32 kHz typical) */

/** The smallest IWDG prescaler (PR 0 .. 6: /4 .. /256) whose 12-bit reload reaches timeout_us at
 *  LSI 32 kHz, and that reload (RLR, 1 .. 4095: timeout = (RLR + 1) x 4 x 2^PR / 32 kHz, rounded
 *  up). Beyond 32.8 s: PR 6, RLR 4095. */
void fj_g4_iwdg_config(uint32_t timeout_us, uint32_t *pr, uint32_t *rlr);

/** The IWDG timeout for a control period: FJ_G4_IWDG_PERIODS periods, at least FJ_G4_IWDG_MIN_US. */
#define FJ_G4_IWDG_PERIODS 10U
#define FJ_G4_IWDG_MIN_US  10000U
uint32_t fj_g4_iwdg_timeout_us(uint32_t period_us);

/**
 * The feed policy, at the end of a control period: feed only when the period ran (the drive ticked
 * and its output was applied) and finished within its period. A latched fault does not stop the
 * feeding: the loop that holds the bridge off and reports the fault is alive, and a reset would
 * lose the fault. A period skipped because a CAN request was being handled (the drive is not
 * reentrant) counts only while the bridge is off and the request has taken less than max_busy_us
 * (ENABLE's observer design); else the watchdog is left to expire.
 */
bool fj_g4_feed_allowed(bool period_ran, bool in_time, bool bridge_off, uint32_t busy_us, uint32_t max_busy_us);

#endif /* FJ_G4_SAFETY_H */
