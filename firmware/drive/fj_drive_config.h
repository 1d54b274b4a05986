/**
 * fj_drive_config: a drive's whole configuration, the core's (fj_config_t: the loop) and the
 * drive's own settings around it (bus node, watchdog, reporting), and the one parameter table the
 * drive's CAN parameter service and the Python bench serve.
 *
 * The wire index of a parameter (ParamRequest.index, protocol/vectors) never changes. The wire
 * table is a list of segments (fj_drive_config.c): the core's entries 0..46 are wire indices 0..46,
 * the drive's first four 47..50 (where they sat when both lived in one table), the core's 47..64 are
 * 51..68, and the drive's fifth (drive.host_timeout_ms) is 69. A new parameter of either table gets a
 * new segment at the end; a test checks that every entry of both tables has exactly one index.
 *
 * Needs only the core (no protocol): hosts and benchmarks that configure a drive link it alone.
 */
#ifndef FJ_DRIVE_CONFIG_H
#define FJ_DRIVE_CONFIG_H

#include <stddef.h>
#include <stdint.h>

#include "fj_config.h"
#include "fj_params.h"
#include "fj_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** The drive around the loop (fj_drive.h): bus node, watchdog, reporting. */
typedef struct {
    uint32_t node;                   /**< CAN node id, 1 .. 63 */
    uint32_t sensor_timeout_periods; /**< periods without a valid new Sensor frame before Fault */
    float heartbeat_hz;              /**< Heartbeat rate (also sent on every state change) */
    uint32_t telemetry_divider;      /**< one Telemetry frame every this many periods; 0 = off */
    float host_timeout_ms;           /**< ENABLED and no StateRequest, Reference or ParamRequest for this
                                          long: HOST_TIMEOUT at 0 V (moteus's watchdog_timeout); 0 = off */
} fj_drive_params_t;

/** core is the first member: a pointer to an fj_drive_config_t, converted, points to its core (a
 *  host holding one buffer may hand it to fj_loop_init). */
typedef struct {
    fj_config_t core;
    fj_drive_params_t drive;
} fj_drive_config_t;

/** Wire index of the first of the drive's own parameters (drive.node). */
#define FJ_DRIVE_PARAM_FIRST 47U

/** fj_config_default() and the drive's defaults: node 1, watchdog 3 periods, Heartbeat 10 Hz,
 *  Telemetry every 4 periods, no host timeout (a board that drives a motor on its own sensors sets
 *  one: firmware/ports/stm32g4). */
void fj_drive_config_default(fj_drive_config_t *cfg);

/** Every parameter in range, in wire order, then fj_config_check(): *bad_index (if not NULL) is
 *  the wire index of the culprit. */
fj_status_t fj_drive_config_check(const fj_drive_config_t *cfg, uint32_t *bad_index);

/** The wire index of the core's parameter core_index. */
uint32_t fj_drive_param_of_core(uint32_t core_index);

/** Number of parameters (the core's and the drive's). */
uint32_t fj_drive_param_count(void);

/** Entry at a wire index, or NULL beyond fj_drive_param_count(). Its offset is into the struct of
 *  its own table (fj_config_t or fj_drive_params_t). */
const fj_param_info_t *fj_drive_param_info(uint32_t index);

/** Wire index of the parameter with this exact name, or FJ_ERR_UNKNOWN_PARAM. */
fj_status_t fj_drive_param_find(const char *name, uint32_t *index);

/** Checks a value against the entry's type and range without storing it. */
fj_status_t fj_drive_param_validate(uint32_t index, float value);

/** Validates and stores; on error the configuration is unchanged. */
fj_status_t fj_drive_param_set(fj_drive_config_t *cfg, uint32_t index, float value);

/** Reads a parameter as float. */
fj_status_t fj_drive_param_get(const fj_drive_config_t *cfg, uint32_t index, float *value);

/** One setting by name, as tools/lab_settings.py writes a scenario's (enumerations by index,
 *  booleans 0/1): what a board compiles in instead of reading a file. */
typedef struct {
    const char *name;
    float value;
} fj_drive_setting_t;

/** Applies n settings in order (fj_drive_param_find, fj_drive_param_set). On the first that fails
 *  it stops with that status (FJ_ERR_UNKNOWN_PARAM for an unknown name) and *bad (if not NULL) is
 *  the setting's position in settings; the ones before it stay applied. */
fj_status_t fj_drive_config_apply(fj_drive_config_t *cfg, const fj_drive_setting_t *settings, uint32_t n,
                                  uint32_t *bad);

/** sizeof(fj_drive_config_t), for hosts that allocate it from another language. */
size_t fj_drive_config_size(void);

#ifdef __cplusplus
}
#endif

#endif /* FJ_DRIVE_CONFIG_H */
