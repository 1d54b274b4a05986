/*
 * size_core.c: the smallest image that holds one drive's core, for `flexjoint bench`'s flash and
 * RAM figures. It calls every fj_core entry point a drive uses (defaults, the parameter table, the
 * loop, the signal table), so --gc-sections keeps exactly what a drive links, libm included.
 * size_empty.c is the same image without the core; the difference of the two is the core's share.
 */
#include <stdint.h>

#include "fj_loop.h"
#include "fj_params.h"
#include "fj_signals.h"

static fj_config_t cfg;
static fj_loop_t loop; /* the one drive instance */
static volatile float sink;

int main(void)
{
    static volatile int32_t counts = 0;
    float signals[8];
    float u = 0.0F;
    uint32_t index = 0U;
    float value = 0.0F;
    fj_config_default(&cfg);
    (void)fj_param_find("control.rate_hz", &index);
    (void)fj_param_set(&cfg, index, 1000.0F);
    (void)fj_param_get(&cfg, index, &value);
    (void)fj_loop_init(&loop, &cfg);
    fj_sensor_sample_t raw = {0, 0, 2048U};
    raw.link_counts = counts;
    const fj_status_t st = fj_loop_step(&loop, &raw, &u);
    (void)fj_signals_read(&loop, signals, 8U);
    sink = u + signals[7] + value;
    return (st == FJ_OK) ? 0 : 1;
}
