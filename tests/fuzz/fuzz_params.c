/* fuzz_params: the parameter table and the loop on arbitrary parameter sets.
 *
 * fj_drive_param_set / _get / _validate (the one table by wire index: the core's and the drive's
 * parameters, fj_drive_config.h) on arbitrary indices and float bit patterns, then
 * fj_drive_config_check, fj_config_check, fj_loop_init and up to 512 fj_loop_step calls on
 * arbitrary sensor samples.
 *
 * Invariants:
 * - fj_param_set returns what fj_param_validate says; it refuses every non-finite value, every
 *   value outside the entry's range, and every unknown index; a refused write changes nothing; an
 *   accepted one reads back exactly (fj_param_get);
 * - fj_loop_init accepts exactly the sets fj_config_check accepts (same status), and
 *   fj_drive_config_check accepts a subset of them;
 * - every fj_loop_step gives a finite u with |u| <= controller.u_N, and u = 0 exactly when it
 *   returns an error or the loop was not initialised.
 *
 * Input: byte 0 base configuration (bit 0: lab gains with scaling, bit 1: PID law), byte 1
 * n = writes (% 32), then n x (index u8, 255 = an arbitrary u32 index follows; value f32), then
 * samples: a mode byte (bit 0: absolute i32 counts, else i8 increments) with the counts and a u16
 * ADC code, until the input ends. */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "fj_drive_config.h"
#include "fj_fuzz.h"
#include "fj_loop.h"
#include "fj_params.h"
#include "fj_lab_config.h"
#include "fj_signals.h"

#define MAX_STEPS 512U

static fj_drive_config_t cfg;
static fj_loop_t loop;

static void base_config(uint8_t flags)
{
    fj_drive_config_default(&cfg);
    if ((flags & 1U) != 0U) {
        fj_apply_lab_drive_config(&cfg);
    }
    if ((flags & 2U) != 0U) {
        cfg.core.law = (uint32_t)FJ_LAW_PID;
    }
}

static bool in_range(const fj_param_info_t *info, float v)
{
    const bool lo = ((info->flags & FJ_PARAM_MIN_OPEN) != 0U) ? (v > info->min) : (v >= info->min);
    const bool hi = ((info->flags & FJ_PARAM_MAX_OPEN) != 0U) ? (v < info->max) : (v <= info->max);
    return lo && hi;
}

static void write_param(uint32_t index, float value)
{
    static fj_drive_config_t before;
    before = cfg;
    const fj_status_t sv = fj_drive_param_validate(index, value);
    const fj_status_t st = fj_drive_param_set(&cfg, index, value);
    FJ_FUZZ_CHECK(st == sv);
    const fj_param_info_t *info = fj_drive_param_info(index);
    if (info == NULL) {
        FJ_FUZZ_CHECK(index >= fj_drive_param_count());
        FJ_FUZZ_CHECK(st == FJ_ERR_UNKNOWN_PARAM);
    }
    if (st != FJ_OK) {
        FJ_FUZZ_CHECK(memcmp(&cfg, &before, sizeof cfg) == 0);
        return;
    }
    FJ_FUZZ_CHECK(info != NULL);
    FJ_FUZZ_CHECK(isfinite(value));
    FJ_FUZZ_CHECK(in_range(info, value));
    if (info->type != FJ_PARAM_FLOAT) {
        FJ_FUZZ_CHECK(fj_fuzz_same_float(floorf(value), value) || fj_fuzz_is_zero(value));
    }
    float back = 0.0F;
    FJ_FUZZ_CHECK(fj_drive_param_get(&cfg, index, &back) == FJ_OK);
    FJ_FUZZ_CHECK(fj_fuzz_same_float(back, value) || (fj_fuzz_is_zero(back) && fj_fuzz_is_zero(value)));
}

static void check_step(const fj_sensor_sample_t *s, bool ready)
{
    float u = 1.0F;
    const fj_status_t st = fj_loop_step(&loop, s, &u);
    FJ_FUZZ_CHECK(isfinite(u));
    FJ_FUZZ_CHECK(fabsf(u) <= cfg.core.controller.u_N);
    if ((st != FJ_OK) || !ready) {
        FJ_FUZZ_CHECK(fj_fuzz_is_zero(u));
    }
    if (!ready) {
        FJ_FUZZ_CHECK(st == FJ_ERR_NOT_READY);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fj_fuzz_in_t in = {data, size, 0U};
    base_config(fj_fuzz_u8(&in));
    const uint32_t writes = fj_fuzz_u8(&in) % 32U;
    for (uint32_t i = 0U; i < writes; i++) {
        uint32_t index = fj_fuzz_u8(&in);
        if (index == 255U) {
            index = fj_fuzz_u32(&in);
        }
        write_param(index, fj_fuzz_f32(&in));
    }
    uint32_t bad = 0xFFFFFFFFU;
    const fj_status_t sd = fj_drive_config_check(&cfg, &bad);
    FJ_FUZZ_CHECK((sd == FJ_OK) || (bad < fj_drive_param_count()));
    bad = 0xFFFFFFFFU;
    const fj_status_t sc = fj_config_check(&cfg.core, &bad);
    const fj_status_t si = fj_loop_init(&loop, &cfg.core);
    FJ_FUZZ_CHECK(si == sc);
    FJ_FUZZ_CHECK((sd != FJ_OK) || (sc == FJ_OK));
    FJ_FUZZ_CHECK((sc == FJ_OK) || (bad < fj_param_count()));
    FJ_FUZZ_CHECK(fj_status_str(sc) != NULL);
    const bool ready = (si == FJ_OK);

    fj_sensor_sample_t s;
    memset(&s, 0, sizeof s);
    for (uint32_t k = 0U; (k < MAX_STEPS) && fj_fuzz_more(&in); k++) {
        const uint8_t mode = fj_fuzz_u8(&in);
        if ((mode & 1U) != 0U) {
            s.link_counts = fj_fuzz_i32(&in);
            s.motor_counts = fj_fuzz_i32(&in);
        } else {
            s.link_counts = (int32_t)((uint32_t)s.link_counts + (uint32_t)(int32_t)(int8_t)fj_fuzz_u8(&in));
            s.motor_counts = (int32_t)((uint32_t)s.motor_counts + (uint32_t)(int32_t)(int8_t)fj_fuzz_u8(&in));
        }
        s.current_code = fj_fuzz_u16(&in);
        check_step(&s, ready);
    }
    /* Signals are readable after any sequence (values may be anything, reading must be safe). */
    float sig[64];
    const uint32_t n = fj_signal_count();
    FJ_FUZZ_CHECK(fj_signals_read(&loop, sig, (n < 64U) ? n : 64U) == ((n < 64U) ? n : 64U));
    return 0;
}
