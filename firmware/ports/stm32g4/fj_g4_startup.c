/*
 * Start-up of the STM32G474: the vector table at 0x08000000 and the reset handler (FPU on, .data
 * copied, .bss zeroed, picolibc's TLS pointer set, main). Symbols fj_ld_* come from stm32g474re.ld.
 *
 * The faults (NMI, HardFault, MemManage, BusFault, UsageFault) go to fj_g4_isr_fault: the gates off
 * before anything else, with no stack (fj_g4_fault_outputs_off), then a halt (in drive mode the IWDG
 * resets the board; a debugger finds the cause in IPSR and the CFSR). Every other exception and
 * interrupt without a handler of its own goes to fj_g4_isr_default, which does the same.
 *
 * The stack is at the top of SRAM, growing down towards .bss; the MPU makes the
 * FJ_G4_STACK_GUARD bytes below it (fj_ld_stack_guard) inaccessible, so an overflow faults
 * (MemManage) before it corrupts any data, and the fault handler, which needs no stack, still
 * runs. A fault on the fault's own exception entry locks the core up: SYSCFG_CFGR2.CLL turns that
 * into a TIM1 break in hardware (fj_g4_pwm_init).
 */
#include <stdint.h>

#ifdef __has_include
#if __has_include(<picotls.h>)
#include <picotls.h>
#endif
#endif

#include "fj_g4_board.h"
#include "fj_g4_regs.h"

extern uint32_t fj_ld_stack_top[];
extern uint32_t fj_ld_stack_guard[];
extern uint32_t fj_ld_data_load[];
extern uint32_t fj_ld_data_start[];
extern uint32_t fj_ld_data_end[];
extern uint32_t fj_ld_bss_start[];
extern uint32_t fj_ld_bss_end[];
extern uint32_t fj_ld_tls_base[];

typedef void (*fj_g4_vector_t)(void);

/* ARMv7-M: word 0 is the initial stack pointer, words 1 .. 15 the system exceptions, then the
 * device's interrupts (RM0440 NVIC chapter, "STM32G4 Series vector table"). A struct, so that the
 * stack pointer needs no cast between object and function pointers. */
typedef struct {
    uint32_t *initial_sp;
    fj_g4_vector_t exceptions[15];
    fj_g4_vector_t irq[G4_IRQ_COUNT];
} fj_g4_vector_table_t;

#define D  fj_g4_isr_default
#define F  fj_g4_isr_fault
#define D8 D, D, D, D, D, D, D, D

__attribute__((section(".vectors"), used)) static const fj_g4_vector_table_t fj_g4_vectors = {
    fj_ld_stack_top,
    {
        fj_g4_isr_reset,  /*  1 Reset */
        F,                /*  2 NMI */
        F,                /*  3 HardFault */
        F,                /*  4 MemManage */
        F,                /*  5 BusFault */
        F,                /*  6 UsageFault */
        0, 0, 0, 0,       /*  7 .. 10 reserved */
        D,                /* 11 SVCall */
        D,                /* 12 DebugMonitor */
        0,                /* 13 reserved */
        D,                /* 14 PendSV */
        fj_g4_isr_systick /* 15 SysTick */
    },
    {
        D8,
        D8, /*  0 .. 15 */
        D,
        D,
        D,
        D,
        D,                    /* 16 .. 20 */
        fj_g4_isr_fdcan1_it0, /* 21 FDCAN1_IT0 */
        D,
        D,                  /* 22 .. 23 */
        fj_g4_isr_tim1_brk, /* 24 TIM1_BRK_TIM15 */
        D8,
        D8,
        D8,
        D,
        D,
        D,
        D,
        D,                  /* 25 .. 53 */
        fj_g4_isr_tim6_dac, /* 54 TIM6_DAC */
        D8,
        D8,
        D8,
        D8,
        D8,
        D,
        D,
        D,
        D,
        D,
        D,
        D /* 55 .. 101 */
    },
};

/* The table has exactly 16 + 102 words (the linker script checks its place and size too). */
typedef char fj_g4_vector_table_check[(sizeof fj_g4_vectors == 4U * (16U + G4_IRQ_COUNT)) ? 1 : -1];

/* Naked: no prologue, nothing pushed on a stack that may have overflowed. */
__attribute__((naked)) void fj_g4_isr_fault(void)
{
    __asm__ volatile("bl fj_g4_fault_outputs_off\n\t"
                     "b .\n");
}

void fj_g4_isr_default(void)
{
    fj_g4_fault_outputs_off();
    for (;;) {
    }
}

/* The stack guard (ARMv7-M PMSAv7): region 0, FJ_G4_STACK_GUARD bytes at fj_ld_stack_guard, no
 * access and no execution; the default memory map elsewhere (PRIVDEFENA); HFNMIENA = 0, so that
 * HardFault and NMI run with the MPU off. MemManage, BusFault and UsageFault get their own
 * vectors instead of escalating. */
#define FJ_G4_STACK_GUARD_LOG2 8U /* 256 bytes */

static void stack_guard_init(void)
{
    G4_MPU_RNR = 0U;
    G4_MPU_RBAR = (uint32_t)(uintptr_t)fj_ld_stack_guard;
    G4_MPU_RASR = G4_MPU_RASR_XN | G4_MPU_RASR_AP_NONE | G4_MPU_RASR_SIZE(FJ_G4_STACK_GUARD_LOG2) | G4_MPU_RASR_ENABLE;
    G4_MPU_CTRL = G4_MPU_CTRL_PRIVDEFENA | G4_MPU_CTRL_ENABLE;
    G4_SCB_SHCSR |= G4_SCB_SHCSR_MEMFAULTENA | G4_SCB_SHCSR_BUSFAULTENA | G4_SCB_SHCSR_USGFAULTENA;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
}

void fj_g4_isr_reset(void)
{
    G4_SCB_CPACR |= G4_CPACR_CP10_CP11_FULL; /* the FPU, before any floating-point instruction */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    /* Sizes from addresses (the symbols are distinct objects to C, so no pointer comparison). */
    const uintptr_t data_words = ((uintptr_t)fj_ld_data_end - (uintptr_t)fj_ld_data_start) / 4U;
    for (uintptr_t i = 0U; i < data_words; i++) {
        fj_ld_data_start[i] = fj_ld_data_load[i];
    }
    const uintptr_t bss_words = ((uintptr_t)fj_ld_bss_end - (uintptr_t)fj_ld_bss_start) / 4U;
    for (uintptr_t i = 0U; i < bss_words; i++) {
        fj_ld_bss_start[i] = 0U;
    }
#ifdef PICOLIBC_TLS
    _set_tls(fj_ld_tls_base); /* errno of the C library is thread-local */
#endif
    G4_SCB_VTOR = (uint32_t)(uintptr_t)&fj_g4_vectors;
    stack_guard_init();
    (void)main();
    for (;;) {
    }
}
