#include "fj_drive_config.h"

#include <string.h>

#define DRV(member) offsetof(fj_drive_params_t, member)

/* The drive's own parameters, in the order of their wire segments below; never reorder. */
static const fj_param_info_t drive_params[] = {
    FJ_PARAM_ENTRY("drive.node", DRV(node), FJ_PARAM_UINT, 1.0F, 63.0F, 0U, "", "",
                   "CAN node id (IDs are node << 5 | cmd)"),
    FJ_PARAM_ENTRY("drive.sensor_timeout_periods", DRV(sensor_timeout_periods), FJ_PARAM_UINT, 1.0F, 1000.0F, 0U,
                   "periods", "", "watchdog: periods without valid new sensor data before Fault"),
    FJ_PARAM_ENTRY("drive.heartbeat_hz", DRV(heartbeat_hz), FJ_PARAM_FLOAT, 0.0F, 1000.0F, FJ_PARAM_MIN_OPEN, "Hz", "",
                   "Heartbeat rate (and on every state change)"),
    FJ_PARAM_ENTRY("drive.telemetry_divider", DRV(telemetry_divider), FJ_PARAM_UINT, 0.0F, 100000.0F, 0U, "periods", "",
                   "one Telemetry frame every N periods while Enabled; 0 = off"),
    FJ_PARAM_ENTRY("drive.host_timeout_ms", DRV(host_timeout_ms), FJ_PARAM_FLOAT, 0.0F, 60000.0F, 0U, "ms", "",
                   "Enabled without a host frame (StateRequest, Reference, ParamRequest) this long: Fault; 0 = off"),
};

#define DRIVE_COUNT ((uint32_t)(sizeof drive_params / sizeof drive_params[0]))

/* The wire table: consecutive wire indices, each segment a run of one table's entries. Append only. */
typedef struct {
    bool drive;           /* drive_params, else the core's table */
    uint16_t entry_first; /* its first entry in that table */
    uint16_t count;
} segment_t;

static const segment_t segments[] = {
    {false, 0U, 47U},  /* wire 0..46: controller, nominal, reference, sensors, estimator (part) */
    {true, 0U, 4U},    /* wire 47..50: drive.node .. drive.telemetry_divider */
    {false, 47U, 18U}, /* wire 51..68: the core's entries of the observer, robust law and PID */
    {true, 4U, 1U},    /* wire 69: drive.host_timeout_ms */
};

#define SEGMENT_COUNT ((uint32_t)(sizeof segments / sizeof segments[0]))

/* Wire index -> the entry and the struct it lives in; *core_index is the core's index (drive
 * entries: UINT32_MAX). NULL beyond the table. */
static const fj_param_info_t *locate(uint32_t index, uint32_t *core_index)
{
    *core_index = UINT32_MAX;
    uint32_t first = 0U;
    for (uint32_t i = 0U; i < SEGMENT_COUNT; i++) {
        const segment_t *seg = &segments[i];
        if (index < first + seg->count) {
            const uint32_t entry = seg->entry_first + (index - first);
            if (seg->drive) {
                return &drive_params[entry];
            }
            *core_index = entry;
            return fj_param_info(entry);
        }
        first += seg->count;
    }
    return NULL;
}

uint32_t fj_drive_param_of_core(uint32_t core_index)
{
    uint32_t first = 0U;
    for (uint32_t i = 0U; i < SEGMENT_COUNT; i++) {
        const segment_t *seg = &segments[i];
        if (!seg->drive && (core_index >= seg->entry_first) && (core_index < seg->entry_first + seg->count)) {
            return first + (core_index - seg->entry_first);
        }
        first += seg->count;
    }
    return UINT32_MAX; /* not on the wire (a core entry newer than the segments) */
}

static uint32_t wire_of_drive(uint32_t entry)
{
    uint32_t first = 0U;
    for (uint32_t i = 0U; i < SEGMENT_COUNT; i++) {
        const segment_t *seg = &segments[i];
        if (seg->drive && (entry >= seg->entry_first) && (entry < seg->entry_first + seg->count)) {
            return first + (entry - seg->entry_first);
        }
        first += seg->count;
    }
    return UINT32_MAX;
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
    cfg->drive.host_timeout_ms = 0.0F;
}

uint32_t fj_drive_param_count(void)
{
    uint32_t n = 0U;
    for (uint32_t i = 0U; i < SEGMENT_COUNT; i++) {
        n += segments[i].count;
    }
    return n;
}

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
        const uint32_t wire = fj_drive_param_of_core(core_index);
        if (wire == UINT32_MAX) {
            return FJ_ERR_UNKNOWN_PARAM;
        }
        *index = wire;
        return FJ_OK;
    }
    for (uint32_t i = 0U; i < DRIVE_COUNT; i++) {
        if (fj_name_equal(drive_params[i].name, name)) {
            *index = wire_of_drive(i);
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
