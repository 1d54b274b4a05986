/**
 * fj_g4_config: the drive parameters compiled into the image (a board has no --config FILE).
 *
 * fj_g4_config.c is generated at build time by gen_config.py from the CMake cache variable
 * FJ_STM32G4_SCENARIO (a built-in scenario such as lab, or a scenario .toml; empty: none) and
 * FJ_STM32G4_SET (NAME=VALUE overrides): the same settings `flexjoint hil` gives fj-drive. At boot
 * they are applied over fj_config_default() by name (fj_param_find, fj_param_set); a parameter
 * written over CAN (ParamRequest) later changes the running copy only.
 */
#ifndef FJ_G4_CONFIG_H
#define FJ_G4_CONFIG_H

#include <stdint.h>

typedef struct {
    const char *name; /**< fj_params.h name, e.g. "controller.c1" */
    float value;      /**< as fj_param_set takes it (enums by index, booleans 0/1) */
} fj_g4_setting_t;

extern const fj_g4_setting_t fj_g4_settings[];
extern const uint32_t fj_g4_settings_count;

#endif /* FJ_G4_CONFIG_H */
