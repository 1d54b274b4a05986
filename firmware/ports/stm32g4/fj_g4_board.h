/**
 * fj_g4_board: the STM32G474 (NUCLEO-G474RE) below the drive: clock, time base, the control-loop
 * timer, and the drive-mode hooks (encoders, current ADC, PWM). Register-level (fj_g4_regs.h).
 *
 * Clock: HSI16 (or an HSE crystal, FJ_STM32G4_HSE_HZ) -> PLL (/M to 4 MHz, x85, /2) = 170 MHz
 * SYSCLK = HCLK = PCLK1 = PCLK2, range 1 boost mode, 4 flash wait states. Timers run at 170 MHz.
 *
 * Pins (NUCLEO-G474RE; the README's wiring table gives the external parts of each):
 *   PA5            LD2, on while ENABLED, blinking otherwise (slow: alive, fast: FAULT)
 *   PA11/PA12 AF9  FDCAN1 RX/TX (fj_g4_can.h)
 *   PA0/PA1 AF1    TIM2 CH1/CH2: motor-shaft encoder A/B (32-bit counter)       drive mode only
 *   PB4/PB5 AF2    TIM3 CH1/CH2: link encoder A/B (16-bit, extended to 32 bits)  drive mode only
 *   PC1 analog     current-sense amplifier output: ADC1_IN7 (injected JSQ1) and  drive mode only
 *                  COMP3_INP (INPSEL = 1), the over-current trip's + threshold
 *   PA7 analog     the same amplifier output (a wire from PC1): COMP2_INP        drive mode only
 *                  (INPSEL = 0), the trip's - threshold (COMP3 has no second pin for it)
 *   PC2 analog     bus voltage through the divider: ADC1_IN8 (injected JSQ2)    drive mode only
 *   PA8/PB13 AF6   TIM1 CH1/CH1N: half-bridge A high/low gate                  drive mode only
 *   PA9/PB14 AF6   TIM1 CH2/CH2N: half-bridge B high/low gate                  drive mode only
 *                  (all four: output low from reset, before TIM1 takes them; 10 kohm pull-downs)
 *
 * Internal paths of drive mode (no pins): DAC3_CH1 -> COMP3_INM (INMSEL = 100) and DAC3_CH2 ->
 * COMP2_INM (INMSEL = 100), the trip thresholds; COMP3 and COMP2 outputs -> TIM1 BRK (TIM1_AF1
 * BKCMP3E, BKCMP2E); Cortex-M4 LOCKUP -> TIM1 BRK (SYSCFG_CFGR2.CLL); TIM1 TRGO (update, at the
 * counter's underflow = the PWM period's centre) -> ADC1 injected trigger (JEXTSEL 0, rising).
 *
 * Interrupt priorities (0 = most urgent): SysTick 0 (fj_g4_micros), TIM1 break FJ_G4_PRIO_BREAK (it only
 * records the trip: the hardware has switched the gates off already), TIM6 FJ_G4_PRIO_CONTROL, FDCAN1
 * line 0 at FJ_G4_PRIO_CONTROL too in HIL mode and one level below in drive mode
 * (fj_drive_stm32g4.c: a long request never holds the control period off; the drive is still touched
 * by one handler at a time). main() only sleeps.
 */
#ifndef FJ_G4_BOARD_H
#define FJ_G4_BOARD_H

#include <stdbool.h>
#include <stdint.h>

#define FJ_G4_SYSCLK_HZ    170000000UL
#define FJ_G4_PRIO_BREAK   1U
#define FJ_G4_PRIO_CONTROL 2U
#define FJ_G4_PRIO_CAN_LOW 3U /* drive mode: FDCAN1 below the control period */

/** The PLL's source: the HSE of this many Hz (a multiple of 4 MHz: 8, 12, 16, 24 MHz; the
 *  NUCLEO-G474RE's crystal X3 is 24 MHz, the default), or 0: the internal HSI16. */
#ifndef FJ_STM32G4_HSE_HZ
#define FJ_STM32G4_HSE_HZ 24000000
#endif
/** 1: the HSE is an external clock on OSC_IN (HSEBYP: an oscillator, the ST-LINK's MCO), not a crystal. */
#ifndef FJ_STM32G4_HSE_BYPASS
#define FJ_STM32G4_HSE_BYPASS 0
#endif

/** Drive mode: the largest |u| / Vbus (bootstrap gate drivers need each low side on in every period). */
#ifndef FJ_STM32G4_MODULATION_MAX
#define FJ_STM32G4_MODULATION_MAX 0.95F
#endif

/** Drive mode: the power stage's nominal supply, V: the drive's supply limit (fj_drive_limits_t); the
 *  duty divides by the measured bus voltage (FJ_G4_VBUS_CHANNEL). */
#ifndef FJ_STM32G4_VBUS_V
#define FJ_STM32G4_VBUS_V 12.0F
#endif

/* ---- drive-mode analog channels (ADC1, 12 bits, VREF+ = VDDA = 3.3 V) ---- */
#define FJ_G4_CURRENT_CHANNEL 7U /**< ADC1_IN7 = PC1: current-sense amplifier, 0 A at mid-scale */
#define FJ_G4_VBUS_CHANNEL    8U /**< ADC1_IN8 = PC2: bus voltage x FJ_G4_VBUS_DIVIDER_GAIN */
/** The bus divider: 100 kohm over 6.8 kohm, Vbus = Vpin x (100 + 6.8) / 6.8 (3.3 V at the pin = 51.8 V). */
#define FJ_G4_VBUS_DIVIDER_GAIN (106.8F / 6.8F)

/** 170 MHz from the PLL (see above). Call first, before any peripheral. False when the HSE was
 *  asked for and did not start (no crystal, nothing on OSC_IN): the PLL then runs from HSI16. */
bool fj_g4_clock_init(void);

/** RCC_CSR as it was at boot (the reset flags, fj_g4_reset_cause()), then the flags cleared (RMVF). */
uint32_t fj_g4_reset_flags_take(void);
/** TIM6, IWDG and TIM1 stop while a debugger halts the core (DBGMCU). */
void fj_g4_debug_freeze(void);

/** Starts the independent watchdog (LSI 32 kHz) with this timeout (fj_g4_iwdg_config); from then on
 *  only a reset stops it. Not inlined, in the symbol table: the PIL mutation test removes it. */
void fj_g4_iwdg_start(uint32_t timeout_us);
void fj_g4_iwdg_set_timeout(uint32_t timeout_us);
void fj_g4_iwdg_feed(void);

/** SysTick at 1 kHz (priority 0): fj_g4_millis() and, from its counter, fj_g4_micros(). */
void fj_g4_systick_init(void);
uint32_t fj_g4_millis(void);
uint32_t fj_g4_micros(void); /**< wraps every 71.6 minutes; subtract as uint32_t */
void fj_g4_delay_us(uint32_t us);

/** NVIC: priority (0 .. 15, 0 = most urgent) and enable; clear a pending request. */
void fj_g4_irq_enable(uint32_t irq, uint32_t priority);
void fj_g4_irq_clear_pending(uint32_t irq);

/** A pin to alternate function af (high speed, push-pull); port: G4_GPIOA .. G4_GPIOC. */
void fj_g4_gpio_af(uint32_t port, uint32_t pin, uint32_t af);

void fj_g4_led_init(void);
void fj_g4_led_set(bool on);

/**
 * TIM6, the control-loop timer: 1 us ticks (n us when max_period_us exceeds n x 65.5 ms), update
 * interrupt (TIM6_DAC) when a period ends. max_period_us: the longest period it will be given.
 */
void fj_g4_timer_init(uint32_t max_period_us);
/** Starts a new period of period_us now (counter to 0, a pending update discarded). */
void fj_g4_timer_restart(uint32_t period_us);
/** The length of the periods after the current one (call from the update interrupt). */
void fj_g4_timer_set_period(uint32_t period_us);
/** Clears the update flag; true if it was set. */
bool fj_g4_timer_ack(void);
/** Microseconds since the last update event (at ISR entry: the interrupt's lateness). */
uint32_t fj_g4_timer_elapsed_us(void);

/* ---- drive-mode hooks ---- */

/** TIM2 and TIM3 in encoder mode 3 (x4: counts per revolution = 4 x lines), inputs filtered. */
void fj_g4_encoders_init(void);
/** Multi-turn counts since start: link (TIM3, software-extended), motor (TIM2). */
void fj_g4_encoders_read(int32_t *link_counts, int32_t *motor_counts);

/** PA8, PA9, PB13, PB14 (the four gate inputs) as outputs driven low: first thing after reset, before
 *  TIM1 takes them, and in every fault handler. */
void fj_g4_gates_low(void);

/** ADC1: two injected conversions on each TIM1 TRGO (the PWM period's centre, 20 kHz): current
 *  (FJ_G4_CURRENT_CHANNEL) and bus voltage (FJ_G4_VBUS_CHANNEL), 12 bits, 24.5 cycles sampling.
 *  After fj_g4_pwm_init (TIM1 must be counting for the conversions to run). */
void fj_g4_adc_init(void);
/** The latest pair if one was converted since the last call (true); else both FJ_G4_CODE_INVALID. */
bool fj_g4_adc_read(uint16_t *current_code, uint16_t *vbus_code);
/** fj_g4_adc_read until a new pair comes, at most 200 us (4 PWM periods); false after that. */
bool fj_g4_adc_wait(uint16_t *current_code, uint16_t *vbus_code);

/** TIM1, centre-aligned 20 kHz, complementary outputs with 500 ns dead time, outputs off (MOE = 0),
 *  TRGO at each update (the ADC's trigger), break enabled active high; SYSCFG_CFGR2.CLL: a core
 *  lockup breaks TIM1. Then the gate pins go to TIM1. */
void fj_g4_pwm_init(void);
/** The hardware over-current trip: DAC3 CH1/CH2 thresholds (codes, fj_g4_trip_codes) into COMP3
 *  (PC1 above high) and COMP2 (PA7 below low), both into TIM1's break, and the break interrupt.
 *  After fj_g4_pwm_init. Not inlined, in the symbol table: the PIL mutation test removes it. */
void fj_g4_overcurrent_init(uint16_t high_code, uint16_t low_code);
/** True if TIM1's break tripped since the last call (the port latches OVER_CURRENT); re-arms the
 *  break interrupt once the break input is quiet. */
bool fj_g4_pwm_trip_poll(void);
/** An H-bridge of two half-bridges, fj_g4_duty(): m = u / vbus within +/-
 *  FJ_STM32G4_MODULATION_MAX, A = (1 + m)/2, B = (1 - m)/2; enable = false, a non-finite u, vbus <= 0
 *  or a trip not yet polled switch every gate off (MOE = 0, OSSI: idle level low). */
void fj_g4_pwm_apply(float volts, float vbus, bool enable);
/** True while MOE is 0 (every gate off). */
bool fj_g4_pwm_off(void);
/** All gates off at once. */
void fj_g4_pwm_kill(void);
/** The fault handlers' action: MOE off and, once TIM1 is in use, the gate pins low as outputs. A
 *  leaf that uses no stack (the stack may be what failed). */
void fj_g4_fault_outputs_off(void);

/* ---- interrupt handlers, placed by the vector table (fj_g4_startup.c) ---- */
void fj_g4_isr_reset(void);
void fj_g4_isr_default(void);
void fj_g4_isr_fault(void); /* NMI, HardFault, MemManage, BusFault, UsageFault */
void fj_g4_isr_tim1_brk(void);
void fj_g4_isr_systick(void);
void fj_g4_isr_fdcan1_it0(void); /* fj_drive_stm32g4.c */
void fj_g4_isr_tim6_dac(void);   /* fj_drive_stm32g4.c */

int main(void);

#endif /* FJ_G4_BOARD_H */
