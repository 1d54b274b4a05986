#include "fj_g4_board.h"

#include <math.h>

#include "fj_g4_regs.h"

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

void fj_g4_clock_init(void)
{
    G4_RCC_APB1ENR1 |= G4_RCC_APB1ENR1_PWREN;
    (void)G4_RCC_APB1ENR1; /* the first access to PWR must wait for its clock */
#if FJ_STM32G4_HSE_HZ > 0
    G4_RCC_CR |= G4_RCC_CR_HSEON;
    while ((G4_RCC_CR & G4_RCC_CR_HSERDY) == 0U) {
    }
    const uint32_t source = G4_RCC_PLLCFGR_SRC_HSE;
    const uint32_t m = (uint32_t)FJ_STM32G4_HSE_HZ / 4000000UL;
#else
    G4_RCC_CR |= G4_RCC_CR_HSION; /* on after reset; made explicit */
    while ((G4_RCC_CR & G4_RCC_CR_HSIRDY) == 0U) {
    }
    const uint32_t source = G4_RCC_PLLCFGR_SRC_HSI16;
    const uint32_t m = 4U;
#endif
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
}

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

/* ---- drive mode: current ADC (RM0440 "Analog-to-digital converters": ADC on-off control,
 *      calibration, single conversion mode) ---- */

#define FJ_G4_ADC_CHANNEL 6U /* ADC1_IN6 = PC0 */

void fj_g4_adc_init(void)
{
    G4_RCC_AHB2ENR |= G4_RCC_AHB2ENR_GPIOCEN | G4_RCC_AHB2ENR_ADC12EN;
    (void)G4_RCC_AHB2ENR;
    gpio_mode(G4_GPIOC, 0U, G4_GPIO_MODE_ANALOG);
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
    G4_ADC_SMPR1(G4_ADC1) = 0x3UL << (3U * FJ_G4_ADC_CHANNEL); /* 24.5 ADC clock cycles */
    G4_ADC_SQR1(G4_ADC1) = FJ_G4_ADC_CHANNEL << 6;             /* one conversion: SQ1 = IN6 */
}

uint16_t fj_g4_adc_read(void)
{
    G4_ADC_CR(G4_ADC1) = G4_ADC_CR_ADVREGEN | G4_ADC_CR_ADEN | G4_ADC_CR_ADSTART;
    for (uint32_t i = 0U; i < 2000U; i++) { /* a conversion takes 37 ADC clocks, under 1 us */
        if ((G4_ADC_ISR(G4_ADC1) & G4_ADC_ISR_EOC) != 0U) {
            return (uint16_t)(G4_ADC_DR(G4_ADC1) & 0xFFFFU); /* reading DR clears EOC */
        }
    }
    return 0xFFFFU;
}

/* ---- drive mode: PWM (RM0440 "Advanced-control timers": PWM mode, complementary outputs and
 *      dead-time insertion, break and dead-time register) ---- */

#define FJ_G4_PWM_ARR      4250U /* centre-aligned: 170 MHz / (2 x 4250) = 20 kHz */
#define FJ_G4_PWM_DEADTIME 85U   /* x 5.88 ns = 500 ns */

void fj_g4_pwm_init(void)
{
    G4_RCC_AHB2ENR |= G4_RCC_AHB2ENR_GPIOAEN | G4_RCC_AHB2ENR_GPIOBEN;
    G4_RCC_APB2ENR |= G4_RCC_APB2ENR_TIM1EN;
    (void)G4_RCC_APB2ENR;
    G4_TIM_BDTR(G4_TIM1) = G4_TIM_BDTR_DTG(FJ_G4_PWM_DEADTIME) | G4_TIM_BDTR_OSSI | G4_TIM_BDTR_OSSR;
    G4_TIM_CR1(G4_TIM1) = G4_TIM_CR1_CMS_CENTER1 | G4_TIM_CR1_ARPE;
    G4_TIM_PSC(G4_TIM1) = 0U;
    G4_TIM_ARR(G4_TIM1) = FJ_G4_PWM_ARR;
    G4_TIM_RCR(G4_TIM1) = 1U; /* one update per PWM period (at the underflow) */
    G4_TIM_CCMR1(G4_TIM1) = G4_TIM_CCMR1_OC1M_PWM1 | G4_TIM_CCMR1_OC1PE | G4_TIM_CCMR1_OC2M_PWM1 | G4_TIM_CCMR1_OC2PE;
    G4_TIM_CCR1(G4_TIM1) = FJ_G4_PWM_ARR / 2U;
    G4_TIM_CCR2(G4_TIM1) = FJ_G4_PWM_ARR / 2U;
    G4_TIM_CCER(G4_TIM1) = G4_TIM_CCER_CC1E | G4_TIM_CCER_CC1NE | G4_TIM_CCER_CC2E | G4_TIM_CCER_CC2NE;
    G4_TIM_EGR(G4_TIM1) = G4_TIM_EGR_UG;
    G4_TIM_CR1(G4_TIM1) |= G4_TIM_CR1_CEN; /* counting; the outputs stay off until MOE */
    fj_g4_gpio_af(G4_GPIOA, 8U, 6U);       /* TIM1_CH1 */
    fj_g4_gpio_af(G4_GPIOB, 13U, 6U);      /* TIM1_CH1N */
    fj_g4_gpio_af(G4_GPIOA, 9U, 6U);       /* TIM1_CH2 */
    fj_g4_gpio_af(G4_GPIOB, 14U, 6U);      /* TIM1_CH2N */
}

void fj_g4_pwm_apply(float volts, float vbus, bool enable)
{
    float m = (vbus > 0.0F) ? (volts / vbus) : 0.0F;
    if (!isfinite(m)) {
        m = 0.0F;
        enable = false;
    }
    m = (m > 1.0F) ? 1.0F : ((m < -1.0F) ? -1.0F : m);
    const float half = (float)FJ_G4_PWM_ARR * 0.5F;
    G4_TIM_CCR1(G4_TIM1) = (uint32_t)(half * (1.0F + m) + 0.5F);
    G4_TIM_CCR2(G4_TIM1) = (uint32_t)(half * (1.0F - m) + 0.5F);
    if (enable) {
        G4_TIM_BDTR(G4_TIM1) |= G4_TIM_BDTR_MOE;
    } else {
        G4_TIM_BDTR(G4_TIM1) &= ~G4_TIM_BDTR_MOE;
    }
}

void fj_g4_pwm_kill(void) { G4_TIM_BDTR(G4_TIM1) &= ~G4_TIM_BDTR_MOE; }
