/**
 * fj_lab_config.h: the `lab` scenario's drive settings (emulator/flexjoint/scenarios/lab.toml with
 * its overlays) for C tests and fuzz targets, generated at build time by tools/lab_settings.py
 * (cmake/fj_settings.cmake): the same settings `flexjoint` gives the drive for lab.
 */
#ifndef FJ_LAB_CONFIG_H
#define FJ_LAB_CONFIG_H

#include <stdint.h>

#include "fj_config.h"
#include "fj_drive_config.h"

extern const fj_drive_setting_t fj_lab_settings[];
extern const uint32_t fj_lab_settings_count;

/** Applies the lab settings over whatever cfg holds (usually fj_drive_config_default()). */
void fj_apply_lab_drive_config(fj_drive_config_t *cfg);

/** The same for the core's part only (the drive's own settings are left out). */
void fj_apply_lab_config(fj_config_t *cfg);

#endif /* FJ_LAB_CONFIG_H */
