/* The STM32G4 board code (firmware/ports/stm32g4/fj_g4_board.c, built for the host as it is, its
 * registers behind tests/c/ports/g4_host_board.h) against a register model that gives what the
 * code waits for (RCC ready bits and the clock switch, ADC calibration and ready, DAC ready,
 * SysTick counting): the values the protections write, as the README's register table lists them
 * from RM0440, and the behaviour around them (HSE fallback, the break's latch and re-arm, the duty
 * from the measured bus, the injected ADC pairs). */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "fj_g4_board.h"
#include "fj_g4_regs.h"
#include "fj_g4_safety.h"
#include "fj_test.h"

/* ---- the register model ---- */

#define SLOTS    512U
#define KR_EMPTY 0xFFFFFFFFUL

typedef struct {
    unsigned long addr;
    uint32_t value;
    bool used;
} slot_t;

static slot_t slots[SLOTS];
static bool hse_present = true;
static uint32_t kr_log[16]; /* IWDG_KR: every value written, in order */
static unsigned kr_count;

static uint32_t *slot(unsigned long addr)
{
    unsigned i = (unsigned)((addr >> 2) % SLOTS);
    while (slots[i].used && (slots[i].addr != addr)) {
        i = (i + 1U) % SLOTS;
    }
    if (!slots[i].used) {
        slots[i].used = true;
        slots[i].addr = addr;
        slots[i].value = (addr == 0x40003000UL) ? KR_EMPTY : 0U;
    }
    return &slots[i].value;
}

static uint32_t peek(unsigned long addr) { return *slot(addr); }

static void kr_flush(void)
{
    uint32_t *kr = slot(0x40003000UL);
    if ((*kr != KR_EMPTY) && (kr_count < 16U)) {
        kr_log[kr_count++] = *kr;
    }
    *kr = KR_EMPTY;
}

static void model_reset(void)
{
    memset(slots, 0, sizeof slots);
    hse_present = true;
    kr_count = 0U;
    *slot(0xE000E018UL) = FJ_G4_SYSCLK_HZ / 1000U - 1U; /* SYST_CVR */
}

volatile uint32_t *fj_g4_host_reg(unsigned long addr)
{
    FJ_CHECK((addr & 3UL) == 0UL);
    uint32_t *r = slot(addr);
    switch (addr) {
    case 0x40021000UL: /* RCC_CR: each oscillator ready once on (the HSE only if fitted) */
        *r = (*r & ~(G4_RCC_CR_HSIRDY | G4_RCC_CR_HSERDY | G4_RCC_CR_PLLRDY)) |
             (((*r & G4_RCC_CR_HSION) != 0U) ? G4_RCC_CR_HSIRDY : 0U) |
             ((((*r & G4_RCC_CR_HSEON) != 0U) && hse_present) ? G4_RCC_CR_HSERDY : 0U) |
             (((*r & G4_RCC_CR_PLLON) != 0U) ? G4_RCC_CR_PLLRDY : 0U);
        break;
    case 0x40021008UL: /* RCC_CFGR: SWS follows SW */
        *r = (uint32_t)((*r & ~G4_RCC_CFGR_SWS_MASK) | ((*r & G4_RCC_CFGR_SW_MASK) << 2));
        break;
    case 0xE000E018UL: /* SYST_CVR: 5 us per access, the SysTick interrupt at each wrap */
        if (*r < 850U) {
            *r += FJ_G4_SYSCLK_HZ / 1000U - 850U;
            fj_g4_isr_systick();
        } else {
            *r -= 850U;
        }
        break;
    case 0x50000008UL: /* ADC1_CR: the calibration ends at once */
        *r &= ~G4_ADC_CR_ADCAL;
        break;
    case 0x50000000UL: /* ADC1_ISR: ready */
        *r |= G4_ADC_ISR_ADRDY;
        break;
    case 0x50001034UL: /* DAC3_SR: both channels ready */
        *r |= G4_DAC_SR_DAC1RDY | G4_DAC_SR_DAC2RDY;
        break;
    case 0x40003000UL: /* IWDG_KR is write-only: the previous access's value is in the log */
        kr_flush();
        break;
    default:
        break;
    }
    return r;
}

volatile uint8_t *fj_g4_host_reg8(unsigned long addr)
{
    uint32_t *word = slot(addr & ~3UL);
    return (volatile uint8_t *)word + (addr & 3UL); /* little-endian byte lanes, as the target */
}

/* ---- tests ---- */

static void test_clock_hse_and_its_fallback(void)
{
    model_reset();
    FJ_CHECK(fj_g4_clock_init());
    FJ_CHECK_EQ_INT(peek(0x4002100CUL) & 0x3U, G4_RCC_PLLCFGR_SRC_HSE);
    FJ_CHECK_EQ_INT((peek(0x4002100CUL) >> 4) & 0xFU, 5); /* PLLM /6: 24 MHz to 4 MHz */
    FJ_CHECK_EQ_INT((peek(0x4002100CUL) >> 8) & 0x7FU, 85);
    FJ_CHECK((peek(0x40021000UL) & G4_RCC_CR_HSEBYP) == 0U); /* a crystal, not bypassed */
    model_reset();
    hse_present = false; /* no crystal: HSI16 and the report of it */
    FJ_CHECK(!fj_g4_clock_init());
    FJ_CHECK_EQ_INT(peek(0x4002100CUL) & 0x3U, G4_RCC_PLLCFGR_SRC_HSI16);
    FJ_CHECK_EQ_INT((peek(0x4002100CUL) >> 4) & 0xFU, 3); /* PLLM /4 */
    FJ_CHECK((peek(0x40021000UL) & G4_RCC_CR_HSEON) == 0U);
}

static void test_reset_flags_and_debug_freeze(void)
{
    model_reset();
    *slot(0x40021094UL) = FJ_G4_CSR_IWDGRSTF | FJ_G4_CSR_PINRSTF | G4_RCC_CSR_LSION;
    const uint32_t csr = fj_g4_reset_flags_take();
    FJ_CHECK_EQ_INT(fj_g4_reset_cause(csr), FJ_G4_RESET_IWDG);
    FJ_CHECK((peek(0x40021094UL) & G4_RCC_CSR_RMVF) != 0U); /* cleared for the next boot */
    fj_g4_debug_freeze();
    FJ_CHECK_EQ_INT(peek(0xE0042008UL), 0x1010);
    FJ_CHECK_EQ_INT(peek(0xE0042010UL), 0x800);
}

static void test_iwdg_start_sequence(void)
{
    model_reset();
    fj_g4_iwdg_start(fj_g4_iwdg_timeout_us(1000U));
    kr_flush();
    FJ_CHECK_EQ_INT(kr_count, 3);
    FJ_CHECK_EQ_INT(kr_log[0], 0xCCCC); /* start, unlock, then reload after PR and RLR */
    FJ_CHECK_EQ_INT(kr_log[1], 0x5555);
    FJ_CHECK_EQ_INT(kr_log[2], 0xAAAA);
    FJ_CHECK_EQ_INT(peek(0x40003004UL), 0);
    FJ_CHECK_EQ_INT(peek(0x40003008UL), 79);
    fj_g4_iwdg_feed();
    kr_flush();
    FJ_CHECK_EQ_INT(kr_count, 4);
    FJ_CHECK_EQ_INT(kr_log[3], 0xAAAA);
    fj_g4_iwdg_set_timeout(100000U); /* 100 Hz: 100 ms, no new start */
    kr_flush();
    FJ_CHECK_EQ_INT(kr_count, 6);
    FJ_CHECK_EQ_INT(kr_log[4], 0x5555);
    FJ_CHECK_EQ_INT(peek(0x40003008UL), 799);
}

static void test_gates_low_and_the_fault_path(void)
{
    model_reset();
    *slot(0x48000000UL) = 0xFFFFFFFFUL; /* MODER reset values: analog */
    *slot(0x48000400UL) = 0xFFFFFFFFUL;
    fj_g4_gates_low();
    FJ_CHECK_EQ_INT(peek(0x48000018UL), (G4_BIT(8) | G4_BIT(9)) << 16); /* BSRR: reset PA8, PA9 */
    FJ_CHECK_EQ_INT(peek(0x48000418UL), (G4_BIT(13) | G4_BIT(14)) << 16);
    FJ_CHECK_EQ_INT((peek(0x48000000UL) >> 16) & 0xFU, 0x5); /* PA8, PA9 outputs */
    FJ_CHECK_EQ_INT((peek(0x48000400UL) >> 26) & 0xFU, 0x5); /* PB13, PB14 outputs */
    FJ_CHECK_EQ_INT(peek(0x48000000UL) & 0xFFFFU, 0xFFFF);   /* the other pins untouched */
    /* HIL image (TIM1 not clocked): the fault path clears MOE and leaves the pins alone */
    model_reset();
    *slot(0x40012C44UL) = G4_TIM_BDTR_MOE | 0x55U;
    fj_g4_fault_outputs_off();
    FJ_CHECK_EQ_INT(peek(0x40012C44UL), 0x55);
    FJ_CHECK_EQ_INT(peek(0x48000000UL), 0);
    /* drive image: the pins too, from AF back to low outputs */
    *slot(0x40021060UL) = G4_RCC_APB2ENR_TIM1EN;
    *slot(0x48000000UL) = 0xAUL << 16; /* PA8, PA9 in AF */
    *slot(0x40012C44UL) = G4_TIM_BDTR_MOE;
    fj_g4_fault_outputs_off();
    FJ_CHECK_EQ_INT(peek(0x40012C44UL), 0);
    FJ_CHECK_EQ_INT(peek(0x48000000UL), 0x5UL << 16);
}

static void test_pwm_and_adc_setup(void)
{
    model_reset();
    fj_g4_pwm_init();
    FJ_CHECK_EQ_INT(peek(0x40012C44UL), 0x00023C55);          /* DTG 85, OSSI, OSSR, BKE, BKP, BKF 2; MOE 0 */
    FJ_CHECK_EQ_INT(peek(0x40012C60UL), 0);                   /* AF1: no break source yet */
    FJ_CHECK_EQ_INT(peek(0x40012C04UL), 0x20);                /* CR2: TRGO on update */
    FJ_CHECK_EQ_INT(peek(0x4001001CUL), 1);                   /* SYSCFG_CFGR2.CLL */
    FJ_CHECK_EQ_INT((peek(0x48000024UL) >> 0) & 0xFFU, 0x66); /* AFRH: PA8, PA9 AF6 */
    fj_g4_adc_init();
    FJ_CHECK_EQ_INT(peek(0x5000004CUL), 0x00040E81); /* JSQR */
    FJ_CHECK_EQ_INT(peek(0x50000014UL), 0x03600000); /* SMPR1 */
    FJ_CHECK((peek(0x50000008UL) & G4_ADC_CR_JADSTART) != 0U);
    FJ_CHECK_EQ_INT((peek(0x48000800UL) >> 2) & 0xFU, 0xF);  /* PC1, PC2 analog */
    FJ_CHECK_EQ_INT((peek(0x48000000UL) >> 14) & 0x3U, 0x3); /* PA7 analog */
    uint16_t i = 0U;
    uint16_t v = 0U;
    *slot(0x50000000UL) = 0U; /* no new pair */
    FJ_CHECK(!fj_g4_adc_read(&i, &v));
    FJ_CHECK(i == FJ_G4_CODE_INVALID && v == FJ_G4_CODE_INVALID);
    FJ_CHECK(!fj_g4_adc_wait(&i, &v)); /* at most 200 us of model time */
    *slot(0x50000000UL) = G4_ADC_ISR_JEOS;
    *slot(0x50000080UL) = 2100U;
    *slot(0x50000084UL) = 1896U;
    FJ_CHECK(fj_g4_adc_read(&i, &v));
    FJ_CHECK_EQ_INT(i, 2100);
    FJ_CHECK_EQ_INT(v, 1896);
}

static void test_duty_from_the_measured_bus(void)
{
    model_reset();
    fj_g4_pwm_init();
    fj_g4_pwm_apply(6.0F, 24.0F, true);
    FJ_CHECK_EQ_INT(peek(0x40012C34UL), 2656);
    FJ_CHECK_EQ_INT(peek(0x40012C38UL), 1594);
    FJ_CHECK(!fj_g4_pwm_off());
    fj_g4_pwm_apply(30.0F, 12.0F, true); /* limited to 95 % */
    FJ_CHECK_EQ_INT(peek(0x40012C34UL), 4144);
    fj_g4_pwm_apply(6.0F, -1.0F, true); /* unreadable bus: off */
    FJ_CHECK(fj_g4_pwm_off());
    fj_g4_pwm_apply(6.0F, 24.0F, false);
    FJ_CHECK(fj_g4_pwm_off());
}

static void test_overcurrent_trip(void)
{
    model_reset();
    fj_g4_pwm_init();
    fj_g4_overcurrent_init(3891U, 205U);
    FJ_CHECK_EQ_INT(peek(0x5000103CUL), 0x00038003); /* DAC3_MCR */
    FJ_CHECK_EQ_INT(peek(0x50001008UL), 3891);
    FJ_CHECK_EQ_INT(peek(0x50001014UL), 205);
    FJ_CHECK_EQ_INT(peek(0x50001000UL), 0x00010001);
    FJ_CHECK_EQ_INT(peek(0x40010208UL), 0x80020141); /* COMP3, locked */
    FJ_CHECK_EQ_INT(peek(0x40010204UL), 0x80028041); /* COMP2, inverted, locked */
    FJ_CHECK_EQ_INT(peek(0x40012C60UL), G4_TIM1_AF1_BKCMP2E | G4_TIM1_AF1_BKCMP3E);
    FJ_CHECK((peek(0x40012C0CUL) & G4_TIM_DIER_BIE) != 0U);
    FJ_CHECK_EQ_INT(peek(0xE000E418UL) & 0xFFU, 0x10); /* IPR[24]: priority 1 */
    FJ_CHECK((peek(0xE000E100UL) & G4_BIT(24)) != 0U);
    fj_g4_pwm_apply(6.0F, 24.0F, true);
    FJ_CHECK(!fj_g4_pwm_off());
    FJ_CHECK(!fj_g4_pwm_trip_poll());
    /* the break: the hardware clears MOE and sets BIF; the handler records it and masks itself */
    *slot(0x40012C44UL) &= ~G4_TIM_BDTR_MOE;
    *slot(0x40012C10UL) = G4_TIM_SR_BIF;
    fj_g4_isr_tim1_brk();
    FJ_CHECK((peek(0x40012C0CUL) & G4_TIM_DIER_BIE) == 0U);
    fj_g4_pwm_apply(6.0F, 24.0F, true); /* not before the port has latched the fault */
    FJ_CHECK(fj_g4_pwm_off());
    FJ_CHECK(fj_g4_pwm_trip_poll()); /* once: the input is quiet (BIF cleared by the write), armed again */
    FJ_CHECK((peek(0x40012C0CUL) & G4_TIM_DIER_BIE) != 0U);
    FJ_CHECK(!fj_g4_pwm_trip_poll());
    /* a spurious entry (TIM15 shares the vector): nothing */
    *slot(0x40012C10UL) = 0U;
    fj_g4_isr_tim1_brk();
    FJ_CHECK(!fj_g4_pwm_trip_poll());
}

int main(void)
{
    FJ_RUN(test_clock_hse_and_its_fallback);
    FJ_RUN(test_reset_flags_and_debug_freeze);
    FJ_RUN(test_iwdg_start_sequence);
    FJ_RUN(test_gates_low_and_the_fault_path);
    FJ_RUN(test_pwm_and_adc_setup);
    FJ_RUN(test_duty_from_the_measured_bus);
    FJ_RUN(test_overcurrent_trip);
    return FJ_TEST_END();
}
