/* Host shim of the STM32G4 registers, for the fuzz targets only (tests/fuzz/fuzz_g4_can.c): the
 * board's register map (firmware/ports/stm32g4/fj_g4_regs.h, unchanged), with every access going
 * to fj_g4_host_reg() instead of the bus. The target's every file is compiled with `-include` of
 * this header, so it comes before the map's own inclusion (which its include guard then skips) and
 * firmware/ports/stm32g4/fj_g4_can.c builds for the host as it is; the board images never see it. */
#ifndef FJ_G4_HOST_REGS_H
#define FJ_G4_HOST_REGS_H

#include <stdint.h>

#include "../../../firmware/ports/stm32g4/fj_g4_regs.h"

/* The storage of the register at addr (a peripheral address of the board's map); the fuzz target
 * models the FDCAN's side effects in it (fj_g4_host.h). */
volatile uint32_t *fj_g4_host_reg(unsigned long addr);

#undef G4_REG
#define G4_REG(addr) (*fj_g4_host_reg(addr))

/* A bit of a 32-bit register: unsigned long is 32 bits on the Cortex-M4F, 64 on this host. */
#undef G4_BIT
#define G4_BIT(n) ((uint32_t)(1UL << (n)))

#endif /* FJ_G4_HOST_REGS_H */
