#include "fj_drive_config.h"

#include <string.h>

#define DRV(member) offsetof(fj_drive_params_t, member)

/* The drive's own parameters, wire indices FJ_DRIVE_PARAM_FIRST .. +3 (where they stood before the
 * core and drive tables were split); never reorder. A fifth one needs a range of its own after the
 * core's last index in locate(), or the core's indices from 51 on would move. */
static const fj_param_info_t drive_params[] = {
    FJ_PARAM_ENTRY("drive.node", DRV(node), FJ_PARAM_UINT, 1.0F, 63.0F, 0U, "", "",
                   "CAN node id (IDs are node << 5 | cmd)"),
    FJ_PARAM_ENTRY("drive.sensor_timeout_periods", DRV(sensor_timeout_periods), FJ_PARAM_UINT, 1.0F, 1000.0F, 0U,
                   "periods", "", "watchdog: periods without valid new sensor data before Fault"),
    FJ_PARAM_ENTRY("drive.heartbeat_hz", DRV(heartbeat_hz), FJ_PARAM_FLOAT, 0.0F, 1000.0F, FJ_PARAM_MIN_OPEN, "Hz", "",
                   "Heartbeat rate (and on every state change)"),
    FJ_PARAM_ENTRY("drive.telemetry_divider", DRV(telemetry_divider), FJ_PARAM_UINT, 0.0F, 100000.0F, 0U, "periods", "",
                   "one Telemetry frame every N periods while Enabled; 0 = off"),
};

#define DRIVE_COUNT ((uint32_t)(sizeof drive_params / sizeof drive_params[0]))
#define DRIVE_END   (FJ_DRIVE_PARAM_FIRST + DRIVE_COUNT)

/* Wire index -> the entry and the struct it lives in: [0, 47) core 0..46, [47, 51) the drive's,
 * [51, ...) core 47... *core_index is the core's index (drive entries: UINT32_MAX). */
static const fj_param_info_t *locate(uint32_t index, uint32_t *core_index)
{
    *core_index = UINT32_MAX;
    if ((index >= FJ_DRIVE_PARAM_FIRST) && (index < DRIVE_END)) {
        return &drive_params[index - FJ_DRIVE_PARAM_FIRST];
    }
    *core_index = (index < FJ_DRIVE_PARAM_FIRST) ? index : (index - DRIVE_COUNT);
    return fj_param_info(*core_index);
}

uint32_t fj_drive_param_of_core(uint32_t core_index)
{
    return (core_index < FJ_DRIVE_PARAM_FIRST) ? core_index : (core_index + DRIVE_COUNT);
}

void fj_drive_config_default(fj_drive_config_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    memset(cfg, 0, sizeof *cfg);
    fj_config_default(&cfg->core);
    cfg->drive.node = 1U;
    cfg->drive.sensor_timeout_periods = 3U;
    cfg->drive.heartbeat_hz = 10.0F;
    cfg->drive.telemetry_divider = 4U;
}

uint32_t fj_drive_param_count(void) { return fj_param_count() + DRIVE_COUNT; }

const fj_param_info_t *fj_drive_param_info(uint32_t index)
{
    uint32_t core_index;
    return locate(index, &core_index);
}

fj_status_t fj_drive_param_find(const char *name, uint32_t *index)
{
    if ((name == NULL) || (index == NULL)) {
        return FJ_ERR_NULL;
    }
    uint32_t core_index = 0U;
    if (fj_param_find(name, &core_index) == FJ_OK) {
        *index = fj_drive_param_of_core(core_index);
        return FJ_OK;
    }
    for (uint32_t i = 0U; i < DRIVE_COUNT; i++) {
        if (strcmp(drive_params[i].name, name) == 0) {
            *index = FJ_DRIVE_PARAM_FIRST + i;
            return FJ_OK;
        }
    }
    return FJ_ERR_UNKNOWN_PARAM;
}

fj_status_t fj_drive_param_validate(uint32_t index, float value)
{
    return fj_param_check(fj_drive_param_info(index), value);
}

/* The struct that holds the entry's field (drive entries: core_index UINT32_MAX). */
static const void *base_of(const fj_drive_config_t *cfg, uint32_t core_index)
{
    return (core_index == UINT32_MAX) ? (const void *)&cfg->drive : (const void *)&cfg->core;
}

static void *mutable_base_of(fj_drive_config_t *cfg, uint32_t core_index)
{
    return (core_index == UINT32_MAX) ? (void *)&cfg->drive : (void *)&cfg->core;
}

fj_status_t fj_drive_param_set(fj_drive_config_t *cfg, uint32_t index, float value)
{
    if (cfg == NULL) {
        return FJ_ERR_NULL;
    }
    uint32_t core_index;
    const fj_param_info_t *info = locate(index, &core_index);
    const fj_status_t st = fj_param_check(info, value);
    if (st == FJ_OK) {
        fj_param_store(info, mutable_base_of(cfg, core_index), value);
    }
    return st;
}

fj_status_t fj_drive_param_get(const fj_drive_config_t *cfg, uint32_t index, float *value)
{
    if ((cfg == NULL) || (value == NULL)) {
        return FJ_ERR_NULL;
    }
    uint32_t core_index;
    const fj_param_info_t *info = locate(index, &core_index);
    if (info == NULL) {
        return FJ_ERR_UNKNOWN_PARAM;
    }
    *value = fj_param_load(info, base_of(cfg, core_index));
    return FJ_OK;
}

fj_status_t fj_drive_config_check(const fj_drive_config_t *cfg, uint32_t *bad_index)
{
    uint32_t unused = 0U;
    uint32_t *bad = (bad_index != NULL) ? bad_index : &unused;
    *bad = 0U;
    if (cfg == NULL) {
        return FJ_ERR_NULL;
    }
    for (uint32_t i = 0U; i < fj_drive_param_count(); i++) { /* in wire order, as one table was */
        float value = 0.0F;
        (void)fj_drive_param_get(cfg, i, &value);
        const fj_status_t st = fj_drive_param_validate(i, value);
        if (st != FJ_OK) {
            *bad = i;
            return st;
        }
    }
    uint32_t core_index = 0U;
    const fj_status_t st = fj_config_check(&cfg->core, &core_index);
    *bad = (st != FJ_OK) ? fj_drive_param_of_core(core_index) : 0U;
    return st;
}

fj_status_t fj_drive_config_apply(fj_drive_config_t *cfg, const fj_drive_setting_t *settings, uint32_t n, uint32_t *bad)
{
    if ((cfg == NULL) || ((settings == NULL) && (n > 0U))) {
        return FJ_ERR_NULL;
    }
    for (uint32_t i = 0U; i < n; i++) {
        uint32_t index = 0U;
        fj_status_t st = fj_drive_param_find(settings[i].name, &index);
        if (st == FJ_OK) {
            st = fj_drive_param_set(cfg, index, settings[i].value);
        }
        if (st != FJ_OK) {
            if (bad != NULL) {
                *bad = i;
            }
            return st;
        }
    }
    return FJ_OK;
}

size_t fj_drive_config_size(void) { return sizeof(fj_drive_config_t); }
