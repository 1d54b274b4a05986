#include "fj_lab_config.h"

#include <stdio.h>
#include <stdlib.h>

void fj_apply_lab_drive_config(fj_drive_config_t *cfg)
{
    uint32_t bad = 0U;
    if (fj_drive_config_apply(cfg, fj_lab_settings, fj_lab_settings_count, &bad) != FJ_OK) {
        (void)fprintf(stderr, "fj_lab_config: setting %s does not apply\n", fj_lab_settings[bad].name);
        abort(); /* a generated table the tables refuse: tools/lab_settings.py and the C disagree */
    }
}

void fj_apply_lab_config(fj_config_t *cfg)
{
    static fj_drive_config_t whole; /* static: no 1 KiB on the stack */
    fj_drive_config_default(&whole);
    whole.core = *cfg;
    fj_apply_lab_drive_config(&whole);
    *cfg = whole.core;
}
