/**
 * fj_g4_config: the drive parameters compiled into the image (a board has no --config FILE).
 *
 * fj_g4_config.c is generated at build time by tools/lab_settings.py (the one generator of a
 * scenario's C settings, cmake/fj_settings.cmake) from the CMake cache variable FJ_STM32G4_SCENARIO
 * (a built-in scenario such as lab, or a scenario .toml; empty: none) and FJ_STM32G4_SET (NAME=VALUE
 * overrides): the same settings `flexjoint hil` gives fj-drive. At boot they are applied over
 * fj_drive_config_default() by name (fj_drive_config_apply); a parameter written over CAN
 * (ParamRequest) later changes the running copy only.
 */
#ifndef FJ_G4_CONFIG_H
#define FJ_G4_CONFIG_H

#include <stdint.h>

#include "fj_drive_config.h"

/* The board's limits (fj_drive_limits_t), fixed in the image: no parameter written over CAN lifts
 * them. The supply is the power stage's (FJ_STM32G4_VBUS_V, the CMake cache variable of that name);
 * the others may be given with -D at build time. */
#ifndef FJ_G4_MAX_SENSOR_TIMEOUT_PERIODS
#define FJ_G4_MAX_SENSOR_TIMEOUT_PERIODS 10U
#endif
#ifndef FJ_G4_SYNC_TIMEOUT_PERIODS
#define FJ_G4_SYNC_TIMEOUT_PERIODS 5U /* lockstep: TIM6 periods without a Sync while ENABLED */
#endif
#ifndef FJ_G4_MAX_RATE_HZ
#define FJ_G4_MAX_RATE_HZ 10000.0F
#endif

extern const fj_drive_setting_t fj_g4_settings[];
extern const uint32_t fj_g4_settings_count;

#endif /* FJ_G4_CONFIG_H */
