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

/* ---- drive mode: the protections (README.md, a section each). The FJ_STM32G4_* ones are CMake cache
 *      variables of the same name; the FJ_G4_* ones may be given with -D. ---- */
#ifndef FJ_STM32G4_VBUS_MIN_V
#define FJ_STM32G4_VBUS_MIN_V 9.0F /* BUS_VOLTAGE below (12 V supply - 25 %; bootstrap drivers' UVLO) */
#endif
#ifndef FJ_STM32G4_VBUS_MAX_V
#define FJ_STM32G4_VBUS_MAX_V 28.0F /* BUS_VOLTAGE above (24 V + 17 %; 40 V MOSFETs with margin) */
#endif
#define FJ_G4_VBUS_SAMPLES 3U /* periods out of range in a row while ENABLED */
#ifndef FJ_STM32G4_TRIP_A
#define FJ_STM32G4_TRIP_A 4.5F /* hardware over-current trip, A (90 % of the lab's +/- 5 A range) */
#endif
#ifndef FJ_STM32G4_HOST_TIMEOUT_MS
#define FJ_STM32G4_HOST_TIMEOUT_MS 200.0F /* drive.host_timeout_ms of the drive image */
#endif
#ifndef FJ_G4_DEADLINE_LIMIT
#define FJ_G4_DEADLINE_LIMIT 5U /* misses in the bucket beyond this: DEADLINE */
#endif
#ifndef FJ_G4_DEADLINE_LEAK_PERIODS
#define FJ_G4_DEADLINE_LEAK_PERIODS 1000U /* one miss leaks out per 1000 periods (1 s at 1 kHz) */
#endif
#define FJ_G4_OFFSET_SAMPLES       64U     /* 3.2 ms of PWM periods */
#define FJ_G4_OFFSET_MAX_DEVIATION 200U    /* counts from 2048: 0.16 V at the pin, 0.49 A at +/- 5 A */
#define FJ_G4_OFFSET_MAX_SPREAD    64U     /* counts max - min: 52 mV of noise */
#define FJ_G4_BUSY_MAX_US          400000U /* a request may hold the drive this long with the bridge off */

extern const fj_drive_setting_t fj_g4_settings[];
extern const uint32_t fj_g4_settings_count;

#endif /* FJ_G4_CONFIG_H */
