#include "fj_g4_board.h"

#include "fj_g4_regs.h"
#include "fj_g4_safety.h"

#if (FJ_STM32G4_HSE_HZ % 4000000) != 0 || FJ_STM32G4_HSE_HZ > 48000000
#error "FJ_STM32G4_HSE_HZ must be 0 (HSI16) or a multiple of 4 MHz up to 48 MHz (PLLM = HSE / 4 MHz)"
#endif

#define FJ_G4_SYSTICK_RELOAD (FJ_G4_SYSCLK_HZ / 1000UL - 1UL)
#define FJ_G4_CYCLES_PER_US  (FJ_G4_SYSCLK_HZ / 1000000UL)

/* ---- clock (RM0440 RCC: "PLL configuration"; PWR: "Dynamic voltage scaling management") ---- */

static void spin(uint32_t n)
{
    for (volatile uint32_t i = 0U; i < n; i++) {
    }
}

/* The HSE (crystal, or an external clock with FJ_STM32G4_HSE_BYPASS); false if it is not ready
 * within FJ_G4_HSE_TIMEOUT_LOOPS (a missing crystal, a bypass source not wired): HSE off again. */
#define FJ_G4_HSE_TIMEOUT_LOOPS 50000U /* about 20 ms at 16 MHz; the crystal needs 2 ms (DS12288) */

static bool hse_start(void)
{
    if (FJ_STM32G4_HSE_BYPASS) {
        G4_RCC_CR |= G4_RCC_CR_HSEBYP; /* before HSEON (RM0440) */
    }
    G4_RCC_CR |= G4_RCC_CR_HSEON;
    for (uint32_t i = 0U; i < FJ_G4_HSE_TIMEOUT_LOOPS; i++) {
        if ((G4_RCC_CR & G4_RCC_CR_HSERDY) != 0U) {
            return true;
        }
    }
    G4_RCC_CR &= ~(G4_RCC_CR_HSEON | G4_RCC_CR_HSEBYP);
    return false;
}

bool fj_g4_clock_init(void)
{
    G4_RCC_APB1ENR1 |= G4_RCC_APB1ENR1_PWREN;
    (void)G4_RCC_APB1ENR1; /* the first access to PWR must wait for its clock */
    const bool want_hse = FJ_STM32G4_HSE_HZ > 0;
    const bool hse = want_hse && hse_start();
    uint32_t source = G4_RCC_PLLCFGR_SRC_HSE;
    uint32_t m = (uint32_t)FJ_STM32G4_HSE_HZ / 4000000UL;
    if (!hse) {
        G4_RCC_CR |= G4_RCC_CR_HSION; /* on after reset; made explicit */
        while ((G4_RCC_CR & G4_RCC_CR_HSIRDY) == 0U) {
        }
        source = G4_RCC_PLLCFGR_SRC_HSI16;
        m = 4U;
    }
    /* 4 MHz into the PLL (its input must be 2.66 .. 16 MHz), VCO 340 MHz, R output /2 = 170 MHz. */
    G4_RCC_PLLCFGR =
        source | G4_RCC_PLLCFGR_M(m) | G4_RCC_PLLCFGR_N(85U) | G4_RCC_PLLCFGR_R_DIV2 | G4_RCC_PLLCFGR_PLLREN;
    G4_RCC_CR |= G4_RCC_CR_PLLON;
    while ((G4_RCC_CR & G4_RCC_CR_PLLRDY) == 0U) {
    }
    /* Above 150 MHz: range 1 boost mode, entered with HCLK halved; 4 wait states at 170 MHz. */
    G4_RCC_CFGR = (G4_RCC_CFGR & ~G4_RCC_CFGR_HPRE_MASK) | G4_RCC_CFGR_HPRE_DIV2;
    G4_PWR_CR5 &= ~G4_PWR_CR5_R1MODE;
    G4_FLASH_ACR = (G4_FLASH_ACR & ~G4_FLASH_ACR_LATENCY_MASK) | 4U | G4_FLASH_ACR_PRFTEN | G4_FLASH_ACR_ICEN |
                   G4_FLASH_ACR_DCEN; /* read-modify-write keeps DBG_SWEN */
    while ((G4_FLASH_ACR & G4_FLASH_ACR_LATENCY_MASK) != 4U) {
    }
    G4_RCC_CFGR = (G4_RCC_CFGR & ~G4_RCC_CFGR_SW_MASK) | G4_RCC_CFGR_SW_PLL;
    while ((G4_RCC_CFGR & G4_RCC_CFGR_SWS_MASK) != G4_RCC_CFGR_SWS_PLL) {
    }
    spin(200U); /* at least 1 us at 85 MHz before HCLK goes to 170 MHz */
    G4_RCC_CFGR &= ~(G4_RCC_CFGR_HPRE_MASK | G4_RCC_CFGR_PPRE1_MASK | G4_RCC_CFGR_PPRE2_MASK);
    return hse == want_hse;
}

/* ---- reset cause, debugger freeze, watchdog (RM0440 RCC_CSR; DBGMCU; IWDG) ---- */

uint32_t fj_g4_reset_flags_take(void)
{
    const uint32_t csr = G4_RCC_CSR;
    G4_RCC_CSR = csr | G4_RCC_CSR_RMVF; /* the flags accumulate until cleared: clear for the next boot */
    return csr;
}

void fj_g4_debug_freeze(void)
{
    /* A debugger that halts the core stops the control timer, the watchdog and the PWM with it: a
     * breakpoint neither resets the board nor leaves the bridge switching at its last duty. */
    G4_DBGMCU_APB1FZR1 |= G4_DBGMCU_APB1FZR1_TIM6 | G4_DBGMCU_APB1FZR1_IWDG;
    G4_DBGMCU_APB2FZR |= G4_DBGMCU_APB2FZR_TIM1;
}

/* PR and RLR take effect once SR.PVU and SR.RVU are 0 again (at most 5 LSI periods, 160 us). */
static void iwdg_program(uint32_t timeout_us)
{
    uint32_t pr = 0U;
    uint32_t rlr = 0U;
    fj_g4_iwdg_config(timeout_us, &pr, &rlr);
    G4_IWDG_KR = G4_IWDG_KEY_ACCESS;
    G4_IWDG_PR = pr;
    G4_IWDG_RLR = rlr;
    for (uint32_t i = 0U; (i < 100000U) && ((G4_IWDG_SR & (G4_IWDG_SR_PVU | G4_IWDG_SR_RVU)) != 0U); i++) {
    }
    G4_IWDG_KR = G4_IWDG_KEY_RELOAD;
}

__attribute__((noinline)) void fj_g4_iwdg_start(uint32_t timeout_us)
{
    G4_IWDG_KR = G4_IWDG_KEY_ENABLE; /* starts LSI and the counter; nothing but a reset stops it */
    iwdg_program(timeout_us);
}

void fj_g4_iwdg_set_timeout(uint32_t timeout_us) { iwdg_program(timeout_us); }

void fj_g4_iwdg_feed(void) { G4_IWDG_KR = G4_IWDG_KEY_RELOAD; }

/* ---- time base ---- */

static volatile uint32_t millis_count;

void fj_g4_isr_systick(void) { millis_count++; }

void fj_g4_systick_init(void)
{
    G4_SCB_SHPR3 &= ~(0xFFUL << 24); /* SysTick priority 0 */
    G4_SYST_RVR = FJ_G4_SYSTICK_RELOAD;
    G4_SYST_CVR = 0U;
    G4_SYST_CSR = G4_SYST_CSR_CLKSOURCE | G4_SYST_CSR_TICKINT | G4_SYST_CSR_ENABLE;
}

uint32_t fj_g4_millis(void) { return millis_count; }

uint32_t fj_g4_micros(void)
{
    uint32_t ms = 0U;
    uint32_t down = 0U;
    bool pending = false;
    do {
        ms = millis_count;
        down = G4_SYST_CVR;
        pending = (G4_SCB_ICSR & G4_SCB_ICSR_PENDSTSET) != 0U;
    } while (ms != millis_count);
    if (pending && (down > FJ_G4_SYSTICK_RELOAD / 2U)) {
        ms++; /* the counter wrapped, its interrupt has not run yet (we run with it masked) */
    }
    return ms * 1000U + (FJ_G4_SYSTICK_RELOAD - down) / FJ_G4_CYCLES_PER_US;
}

void fj_g4_delay_us(uint32_t us)
{
    const uint32_t start = fj_g4_micros();
    while ((fj_g4_micros() - start) < us) {
    }
}

void fj_g4_irq_enable(uint32_t irq, uint32_t priority)
{
    G4_NVIC_IPR_BYTE(irq) = (uint8_t)((priority << (8U - G4_NVIC_PRIO_BITS)) & 0xFFU);
    G4_NVIC_ISER(irq / 32U) = G4_BIT(irq % 32U);
}

void fj_g4_irq_clear_pending(uint32_t irq) { G4_NVIC_ICPR(irq / 32U) = G4_BIT(irq % 32U); }

/* ---- GPIO ---- */

static void gpio_mode(uint32_t port, uint32_t pin, uint32_t mode)
{
    G4_GPIO_MODER(port) = (G4_GPIO_MODER(port) & ~(0x3UL << (2U * pin))) | (mode << (2U * pin));
}

void fj_g4_gpio_af(uint32_t port, uint32_t pin, uint32_t af)
{
    if (pin < 8U) {
        G4_GPIO_AFRL(port) = (G4_GPIO_AFRL(port) & ~(0xFUL << (4U * pin))) | (af << (4U * pin));
    } else {
        const uint32_t shift = 4U * (pin - 8U);
        G4_GPIO_AFRH(port) = (G4_GPIO_AFRH(port) & ~(0xFUL << shift)) | (af << shift);
    }
    G4_GPIO_OSPEEDR(port) |= 0x2UL << (2U * pin); /* high speed */
    gpio_mode(port, pin, G4_GPIO_MODE_AF);
}

static void gpio_pull_up(uint32_t port, uint32_t pin)
{
    G4_GPIO_PUPDR(port) = (G4_GPIO_PUPDR(port) & ~(0x3UL << (2U * pin))) | (0x1UL << (2U * pin));
}

void fj_g4_led_init(void)
{
    G4_RCC_AHB2ENR |= G4_RCC_AHB2ENR_GPIOAEN;
    (void)G4_RCC_AHB2ENR;
    gpio_mode(G4_GPIOA, 5U, G4_GPIO_MODE_OUTPUT);
}

void fj_g4_led_set(bool on) { G4_GPIO_BSRR(G4_GPIOA) = on ? G4_BIT(5) : G4_BIT(5U + 16U); }

/* ---- TIM6: the control-loop timer (RM0440 "Basic timers") ---- */

static uint32_t timer_us_per_tick = 1U;

static uint32_t timer_arr(uint32_t period_us)
{
    const uint32_t ticks = period_us / timer_us_per_tick;
    return (ticks < 2U) ? 1U : (ticks > 65536U) ? 65535U : ticks - 1U;
}

void fj_g4_timer_init(uint32_t max_period_us)
{
    G4_RCC_APB1ENR1 |= G4_RCC_APB1ENR1_TIM6EN;
    (void)G4_RCC_APB1ENR1;
    timer_us_per_tick = 1U + (max_period_us - ((max_period_us > 0U) ? 1U : 0U)) / 65536U;
    G4_TIM_CR1(G4_TIM6) = G4_TIM_CR1_URS; /* no preload: ARR writes apply at once */
    G4_TIM_PSC(G4_TIM6) = FJ_G4_CYCLES_PER_US * timer_us_per_tick - 1U;
    G4_TIM_ARR(G4_TIM6) = timer_arr(max_period_us);
    G4_TIM_EGR(G4_TIM6) = G4_TIM_EGR_UG; /* load the prescaler (URS: no interrupt for this) */
    G4_TIM_SR(G4_TIM6) = 0U;
    G4_TIM_DIER(G4_TIM6) = G4_TIM_DIER_UIE;
    G4_TIM_CR1(G4_TIM6) |= G4_TIM_CR1_CEN;
}

void fj_g4_timer_restart(uint32_t period_us)
{
    G4_TIM_CNT(G4_TIM6) = 0U;
    G4_TIM_ARR(G4_TIM6) = timer_arr(period_us);
    G4_TIM_SR(G4_TIM6) = 0U;
    fj_g4_irq_clear_pending(G4_IRQ_TIM6_DAC);
}

void fj_g4_timer_set_period(uint32_t period_us) { G4_TIM_ARR(G4_TIM6) = timer_arr(period_us); }

bool fj_g4_timer_ack(void)
{
    const bool was = (G4_TIM_SR(G4_TIM6) & G4_TIM_SR_UIF) != 0U;
    G4_TIM_SR(G4_TIM6) = 0U;
    return was;
}

uint32_t fj_g4_timer_elapsed_us(void) { return (G4_TIM_CNT(G4_TIM6) & 0xFFFFU) * timer_us_per_tick; }

/* ---- drive mode: encoders (RM0440 "General-purpose timers": encoder interface mode) ---- */

static void encoder_timer(uint32_t tim, uint32_t arr)
{
    G4_TIM_CR1(tim) = 0U;
    G4_TIM_SMCR(tim) = G4_TIM_SMCR_SMS_ENCODER3;
    G4_TIM_CCMR1(tim) = G4_TIM_CCMR1_CC1S_TI1 | G4_TIM_CCMR1_IC1F(3U) | /* 8 samples at 170 MHz */
                        G4_TIM_CCMR1_CC2S_TI2 | G4_TIM_CCMR1_IC2F(3U);
    G4_TIM_CCER(tim) = G4_TIM_CCER_CC1E | G4_TIM_CCER_CC2E; /* both polarities non-inverted */
    G4_TIM_ARR(tim) = arr;
    G4_TIM_CNT(tim) = 0U;
    G4_TIM_CR1(tim) = G4_TIM_CR1_CEN;
}

static uint16_t link_last;
static uint32_t link_total; /* two's complement bits of the multi-turn count */

void fj_g4_encoders_init(void)
{
    G4_RCC_AHB2ENR |= G4_RCC_AHB2ENR_GPIOAEN | G4_RCC_AHB2ENR_GPIOBEN;
    G4_RCC_APB1ENR1 |= G4_RCC_APB1ENR1_TIM2EN | G4_RCC_APB1ENR1_TIM3EN;
    (void)G4_RCC_APB1ENR1;
    fj_g4_gpio_af(G4_GPIOA, 0U, 1U); /* TIM2_CH1 */
    fj_g4_gpio_af(G4_GPIOA, 1U, 1U); /* TIM2_CH2 */
    fj_g4_gpio_af(G4_GPIOB, 4U, 2U); /* TIM3_CH1 */
    fj_g4_gpio_af(G4_GPIOB, 5U, 2U); /* TIM3_CH2 */
    gpio_pull_up(G4_GPIOA, 0U);
    gpio_pull_up(G4_GPIOA, 1U);
    gpio_pull_up(G4_GPIOB, 4U);
    gpio_pull_up(G4_GPIOB, 5U);
    encoder_timer(G4_TIM2, 0xFFFFFFFFUL);
    encoder_timer(G4_TIM3, 0xFFFFUL);
    link_last = 0U;
    link_total = 0U;
}

void fj_g4_encoders_read(int32_t *link_counts, int32_t *motor_counts)
{
    /* TIM3 is 16 bits: add the signed step since the last read (exact below 32768 counts per
     * period). TIM2 counts all 32 bits itself. */
    const uint16_t now = (uint16_t)(G4_TIM_CNT(G4_TIM3) & 0xFFFFU);
    const int16_t step = (int16_t)(uint16_t)(now - link_last);
    link_last = now;
    link_total += (uint32_t)(int32_t)step;
    *link_counts = (int32_t)link_total;
    *motor_counts = (int32_t)G4_TIM_CNT(G4_TIM2);
}

/* ---- drive mode: gate pins (RM0440 "General-purpose I/Os": GPIOx_BSRR, GPIOx_MODER) ---- */

/* PA8, PA9 (high sides), PB13, PB14 (low sides): a port's pins by MODER field. */
#define FJ_G4_GATES_A      (G4_BIT(8) | G4_BIT(9))
#define FJ_G4_GATES_B      (G4_BIT(13) | G4_BIT(14))
#define FJ_G4_MODER_MASK_A ((0x3UL << 16) | (0x3UL << 18))
#define FJ_G4_MODER_MASK_B ((0x3UL << 26) | (0x3UL << 28))
#define FJ_G4_MODER_OUT_A  ((G4_GPIO_MODE_OUTPUT << 16) | (G4_GPIO_MODE_OUTPUT << 18))
#define FJ_G4_MODER_OUT_B  ((G4_GPIO_MODE_OUTPUT << 26) | (G4_GPIO_MODE_OUTPUT << 28))

/* The gates low with no stack and no call: the fault handlers' first action. */
static inline void gates_force_low(void)
{
    G4_GPIO_BSRR(G4_GPIOA) = FJ_G4_GATES_A << 16U; /* output data low first, then output mode */
    G4_GPIO_BSRR(G4_GPIOB) = FJ_G4_GATES_B << 16U;
    G4_GPIO_MODER(G4_GPIOA) = (G4_GPIO_MODER(G4_GPIOA) & ~FJ_G4_MODER_MASK_A) | FJ_G4_MODER_OUT_A;
    G4_GPIO_MODER(G4_GPIOB) = (G4_GPIO_MODER(G4_GPIOB) & ~FJ_G4_MODER_MASK_B) | FJ_G4_MODER_OUT_B;
}

void fj_g4_gates_low(void)
{
    G4_RCC_AHB2ENR |= G4_RCC_AHB2ENR_GPIOAEN | G4_RCC_AHB2ENR_GPIOBEN;
    (void)G4_RCC_AHB2ENR;
    gates_force_low();
}

void fj_g4_fault_outputs_off(void)
{
    G4_TIM_BDTR(G4_TIM1) &= ~G4_TIM_BDTR_MOE;
    if ((G4_RCC_APB2ENR & G4_RCC_APB2ENR_TIM1EN) != 0U) { /* drive mode: TIM1 has the gate pins */
        gates_force_low();
    }
}

/* ---- drive mode: current and bus-voltage ADC (RM0440 "Analog-to-digital converters": ADC on-off
 *      control, calibration, injected conversions on an external trigger) ---- */

void fj_g4_adc_init(void)
{
    G4_RCC_AHB2ENR |= G4_RCC_AHB2ENR_GPIOAEN | G4_RCC_AHB2ENR_GPIOCEN | G4_RCC_AHB2ENR_ADC12EN;
    (void)G4_RCC_AHB2ENR;
    gpio_mode(G4_GPIOC, 1U, G4_GPIO_MODE_ANALOG); /* current: ADC1_IN7, COMP3_INP */
    gpio_mode(G4_GPIOC, 2U, G4_GPIO_MODE_ANALOG); /* bus voltage: ADC1_IN8 */
    gpio_mode(G4_GPIOA, 7U, G4_GPIO_MODE_ANALOG); /* current: COMP2_INP */
    G4_ADC12_CCR = G4_ADC12_CCR_CKMODE_HCLK_DIV4; /* 42.5 MHz, synchronous to HCLK */
    G4_ADC_CR(G4_ADC1) = 0U;                      /* leave deep power-down */
    G4_ADC_CR(G4_ADC1) = G4_ADC_CR_ADVREGEN;      /* regulator on, then tADCVREG_STUP (20 us) */
    fj_g4_delay_us(20U);
    G4_ADC_CR(G4_ADC1) = G4_ADC_CR_ADVREGEN | G4_ADC_CR_ADCAL; /* single-ended calibration */
    while ((G4_ADC_CR(G4_ADC1) & G4_ADC_CR_ADCAL) != 0U) {
    }
    fj_g4_delay_us(1U);
    G4_ADC_ISR(G4_ADC1) = G4_ADC_ISR_ADRDY;
    G4_ADC_CR(G4_ADC1) = G4_ADC_CR_ADVREGEN | G4_ADC_CR_ADEN;
    while ((G4_ADC_ISR(G4_ADC1) & G4_ADC_ISR_ADRDY) == 0U) {
    }
    /* 24.5 ADC clock cycles each (0.58 us; with 12.5 for the conversion 0.87 us per channel) */
    G4_ADC_SMPR1(G4_ADC1) = (0x3UL << (3U * FJ_G4_CURRENT_CHANNEL)) | (0x3UL << (3U * FJ_G4_VBUS_CHANNEL));
    /* Two injected conversions, current then bus voltage, on each rising TIM1 TRGO: TIM1's update
     * at its counter's underflow, the centre of the PWM period (fj_g4_pwm_init). */
    G4_ADC_JSQR(G4_ADC1) = G4_ADC_JSQR_JL(2U) | G4_ADC_JSQR_JEXTSEL_TIM1_TRGO | G4_ADC_JSQR_JEXTEN_RISING |
                           G4_ADC_JSQR_JSQ1(FJ_G4_CURRENT_CHANNEL) | G4_ADC_JSQR_JSQ2(FJ_G4_VBUS_CHANNEL);
    G4_ADC_ISR(G4_ADC1) = G4_ADC_ISR_JEOS;
    G4_ADC_CR(G4_ADC1) = G4_ADC_CR_ADVREGEN | G4_ADC_CR_ADEN | G4_ADC_CR_JADSTART;
}

bool fj_g4_adc_read(uint16_t *current_code, uint16_t *vbus_code)
{
    if ((G4_ADC_ISR(G4_ADC1) & G4_ADC_ISR_JEOS) == 0U) {
        *current_code = (uint16_t)FJ_G4_CODE_INVALID; /* no conversion since the last period */
        *vbus_code = (uint16_t)FJ_G4_CODE_INVALID;
        return false;
    }
    G4_ADC_ISR(G4_ADC1) = G4_ADC_ISR_JEOS; /* rc_w1 */
    *current_code = (uint16_t)(G4_ADC_JDR1(G4_ADC1) & 0xFFFFU);
    *vbus_code = (uint16_t)(G4_ADC_JDR2(G4_ADC1) & 0xFFFFU);
    return true;
}

bool fj_g4_adc_wait(uint16_t *current_code, uint16_t *vbus_code)
{
    /* a sequence every PWM period (50 us); 200 us is 4 of them */
    const uint32_t start = fj_g4_micros();
    while ((fj_g4_micros() - start) < 200U) {
        if (fj_g4_adc_read(current_code, vbus_code)) {
            return true;
        }
    }
    return false;
}

/* ---- drive mode: PWM (RM0440 "Advanced-control timers": PWM mode, complementary outputs and
 *      dead-time insertion, break function, TIMx_AF1; SYSCFG_CFGR2) ---- */

#define FJ_G4_PWM_ARR      4250U /* centre-aligned: 170 MHz / (2 x 4250) = 20 kHz */
#define FJ_G4_PWM_DEADTIME 85U   /* x 5.88 ns = 500 ns */

static volatile bool pwm_trip_pending; /* a break since the last fj_g4_pwm_trip_poll() */

void fj_g4_pwm_init(void)
{
    G4_RCC_AHB2ENR |= G4_RCC_AHB2ENR_GPIOAEN | G4_RCC_AHB2ENR_GPIOBEN;
    G4_RCC_APB2ENR |= G4_RCC_APB2ENR_TIM1EN | G4_RCC_APB2ENR_SYSCFGEN;
    (void)G4_RCC_APB2ENR;
    /* Break: active high (BKP, with every BKCMPxP = 0), on from here for the system break (LOCKUP,
     * below); fj_g4_overcurrent_init adds the comparators. AF1 = 0: no BKIN pin (its reset value
     * has BKINE set). MOE stays 0 (no AOE): only software sets it again after a break. */
    G4_TIM_AF1(G4_TIM1) = 0U;
    G4_TIM_BDTR(G4_TIM1) = G4_TIM_BDTR_DTG(FJ_G4_PWM_DEADTIME) | G4_TIM_BDTR_OSSI | G4_TIM_BDTR_OSSR | G4_TIM_BDTR_BKE |
                           G4_TIM_BDTR_BKP | G4_TIM_BDTR_BKF(2U); /* 4 samples: 24 ns */
    G4_TIM_CR1(G4_TIM1) = G4_TIM_CR1_CMS_CENTER1 | G4_TIM_CR1_ARPE;
    G4_TIM_CR2(G4_TIM1) = G4_TIM_CR2_MMS_UPDATE; /* TRGO: the ADC's trigger; OISx = 0: idle low */
    G4_TIM_PSC(G4_TIM1) = 0U;
    G4_TIM_ARR(G4_TIM1) = FJ_G4_PWM_ARR;
    G4_TIM_RCR(G4_TIM1) = 1U; /* one update per PWM period (at the underflow) */
    G4_TIM_CCMR1(G4_TIM1) = G4_TIM_CCMR1_OC1M_PWM1 | G4_TIM_CCMR1_OC1PE | G4_TIM_CCMR1_OC2M_PWM1 | G4_TIM_CCMR1_OC2PE;
    G4_TIM_CCR1(G4_TIM1) = FJ_G4_PWM_ARR / 2U;
    G4_TIM_CCR2(G4_TIM1) = FJ_G4_PWM_ARR / 2U;
    G4_TIM_CCER(G4_TIM1) = G4_TIM_CCER_CC1E | G4_TIM_CCER_CC1NE | G4_TIM_CCER_CC2E | G4_TIM_CCER_CC2NE;
    G4_TIM_EGR(G4_TIM1) = G4_TIM_EGR_UG;
    G4_TIM_CR1(G4_TIM1) |= G4_TIM_CR1_CEN; /* counting; the outputs stay off until MOE */
    /* A core lockup (a fault in a fault handler, an overflow during exception entry) breaks TIM1 in
     * hardware: the gates go off with no instruction run. Write-once until reset. */
    G4_SYSCFG_CFGR2 |= G4_SYSCFG_CFGR2_CLL;
    /* Only now the pins leave their low outputs (fj_g4_gates_low) for TIM1, whose outputs are off
     * (MOE = 0, OSSI: idle level low). */
    fj_g4_gpio_af(G4_GPIOA, 8U, 6U);  /* TIM1_CH1 */
    fj_g4_gpio_af(G4_GPIOB, 13U, 6U); /* TIM1_CH1N */
    fj_g4_gpio_af(G4_GPIOA, 9U, 6U);  /* TIM1_CH2 */
    fj_g4_gpio_af(G4_GPIOB, 14U, 6U); /* TIM1_CH2N */
}

__attribute__((noinline)) void fj_g4_overcurrent_init(uint16_t high_code, uint16_t low_code)
{
    G4_RCC_AHB2ENR |= G4_RCC_AHB2ENR_DAC3EN;
    G4_RCC_APB2ENR |= G4_RCC_APB2ENR_SYSCFGEN; /* COMP's clock */
    (void)G4_RCC_APB2ENR;
    /* DAC3, both channels internal (no pin, no buffer), HFSEL for HCLK > 160 MHz: the thresholds. */
    G4_DAC3_MCR =
        G4_DAC_MCR_HFSEL_160MHZ | G4_DAC_MCR_MODE_INTERNAL | (G4_DAC_MCR_MODE_INTERNAL << G4_DAC_MCR_MODE2_SHIFT);
    G4_DAC3_DHR12R1 = high_code;
    G4_DAC3_DHR12R2 = low_code;
    G4_DAC3_CR = G4_DAC_CR_EN1 | G4_DAC_CR_EN2;
    for (uint32_t i = 0U; (i < 10000U) && ((G4_DAC3_SR & (G4_DAC_SR_DAC1RDY | G4_DAC_SR_DAC2RDY)) !=
                                           (G4_DAC_SR_DAC1RDY | G4_DAC_SR_DAC2RDY));
         i++) {
    }
    /* COMP3: PC1 above DAC3_CH1 -> high. COMP2: PA7 below DAC3_CH2 -> high (output inverted).
     * 20 mV of hysteresis (60 mA at 0.33 V/A). */
    G4_COMP3_CSR = G4_COMP_CSR_INPSEL | G4_COMP_CSR_INMSEL_DAC3 | G4_COMP_CSR_HYST(2U) | G4_COMP_CSR_EN;
    G4_COMP2_CSR = G4_COMP_CSR_INMSEL_DAC3 | G4_COMP_CSR_POLARITY | G4_COMP_CSR_HYST(2U) | G4_COMP_CSR_EN;
    G4_COMP3_CSR |= G4_COMP_CSR_LOCK; /* no runaway write can disable the trip until reset */
    G4_COMP2_CSR |= G4_COMP_CSR_LOCK;
    fj_g4_delay_us(5U); /* the comparators' start-up time (DS12288: tSTART, at most 5 us) */
    /* Both outputs into TIM1's break (BKP active high, BKCMPxP = 0), and its interrupt. */
    G4_TIM_AF1(G4_TIM1) |= G4_TIM1_AF1_BKCMP2E | G4_TIM1_AF1_BKCMP3E;
    G4_TIM_SR(G4_TIM1) = ~(G4_TIM_SR_BIF | G4_TIM_SR_SBIF); /* rc_w0 */
    pwm_trip_pending = false;
    G4_TIM_DIER(G4_TIM1) |= G4_TIM_DIER_BIE;
    fj_g4_irq_enable(G4_IRQ_TIM1_BRK, FJ_G4_PRIO_BREAK);
}

void fj_g4_isr_tim1_brk(void)
{
    /* The hardware has cleared MOE already: the gates are at their idle level (low). Here only the
     * record, for the control period to latch OVER_CURRENT; the interrupt stays off until the input
     * is quiet again (fj_g4_pwm_trip_poll), so that a lasting over-current cannot storm the core. */
    if ((G4_TIM_SR(G4_TIM1) & (G4_TIM_SR_BIF | G4_TIM_SR_SBIF)) != 0U) {
        pwm_trip_pending = true;
        G4_TIM_DIER(G4_TIM1) &= ~G4_TIM_DIER_BIE;
    }
}

bool fj_g4_pwm_trip_poll(void)
{
    const bool tripped = pwm_trip_pending;
    if (tripped) {
        G4_TIM_SR(G4_TIM1) = ~(G4_TIM_SR_BIF | G4_TIM_SR_SBIF); /* clears only once the input is quiet */
        if ((G4_TIM_SR(G4_TIM1) & (G4_TIM_SR_BIF | G4_TIM_SR_SBIF)) == 0U) {
            pwm_trip_pending = false;
            G4_TIM_DIER(G4_TIM1) |= G4_TIM_DIER_BIE; /* armed for the next one */
        }
    }
    return tripped;
}

void fj_g4_pwm_apply(float volts, float vbus, bool enable)
{
    const fj_g4_duty_t d = fj_g4_duty(volts, vbus, FJ_STM32G4_MODULATION_MAX, FJ_G4_PWM_ARR, enable);
    G4_TIM_CCR1(G4_TIM1) = d.ccr_a;
    G4_TIM_CCR2(G4_TIM1) = d.ccr_b;
    if (d.enable && !pwm_trip_pending) { /* the hardware refuses MOE while the break input is active */
        G4_TIM_BDTR(G4_TIM1) |= G4_TIM_BDTR_MOE;
    } else {
        G4_TIM_BDTR(G4_TIM1) &= ~G4_TIM_BDTR_MOE;
    }
}

bool fj_g4_pwm_off(void) { return (G4_TIM_BDTR(G4_TIM1) & G4_TIM_BDTR_MOE) == 0U; }

void fj_g4_pwm_kill(void) { G4_TIM_BDTR(G4_TIM1) &= ~G4_TIM_BDTR_MOE; }
