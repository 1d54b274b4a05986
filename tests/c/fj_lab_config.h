/**
 * fj_lab_config.h: the `lab` scenario's drive settings (emulator/flexjoint/scenarios/lab.toml) for
 * C tests and fuzz targets: gains P1 with nominal-gain scaling over the lab joint's nominal plant
 * (NOTES.md). Applied over whatever cfg holds (usually fj_config_default()).
 */
#ifndef FJ_LAB_CONFIG_H
#define FJ_LAB_CONFIG_H

#include <stdbool.h>

#include "fj_loop.h"

static void fj_apply_lab_config(fj_config_t *cfg)
{
    cfg->controller.c1 = 33.0F;
    cfg->controller.c2 = 600.0F;
    cfg->controller.c3 = 620.0F;
    cfg->controller.c4 = 60.0F;
    cfg->controller.c5 = 10.0F;
    cfg->controller.omega = 270.0F;
    cfg->controller.u_N = 12.0F;
    cfg->controller.scaling = true;
    cfg->nominal.K = 1.5F;
    cfg->nominal.J1 = 4e-3F;
    cfg->nominal.N = 70.0F;
    cfg->nominal.Kt = 0.03F;
    cfg->nominal.J2 = 2e-6F;
    cfg->nominal.L = 1e-3F;
}

#endif /* FJ_LAB_CONFIG_H */
