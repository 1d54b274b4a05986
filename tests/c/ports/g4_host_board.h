/* Included (-include) before every file of test_g4_board: the host shim of the STM32G4 registers
 * that the fuzz targets use (tests/fuzz/g4_host/fj_g4_host_regs.h: every G4_REG access goes to
 * fj_g4_host_reg()), plus the byte lanes (G4_REG8, NVIC_IPR) through fj_g4_host_reg8(). The board
 * images never see it. */
#ifndef FJ_G4_HOST_BOARD_H
#define FJ_G4_HOST_BOARD_H

#include "../../fuzz/g4_host/fj_g4_host_regs.h"

volatile uint8_t *fj_g4_host_reg8(unsigned long addr);

#undef G4_REG8
#define G4_REG8(addr) (*fj_g4_host_reg8(addr))

#endif /* FJ_G4_HOST_BOARD_H */
