/* fuzz_linux_args: fj-drive's command line (fj_linux_parse_args, firmware/ports/linux/fj_linux.c) on
 * arbitrary arguments, then fj_drive_init with what it read.
 *
 * Invariants:
 * - the result is one of the four documented ones; a refusal (BAD) says one line on err;
 * - after RUN: the limits are within what their options allow (--supply-v in (0, 24], the counts in
 *   [1, 1000000], --max-rate in (0, 100000]), --duration is 0 or in (0, 86400] (so that its
 *   nanoseconds fit the loop's uint64_t clock), the interface and stats path point into argv or
 *   are the defaults, and drive.node is in [1, 63];
 * - parsing is a function of argv alone: a second parse from the defaults gives the same;
 * - fj_drive_init on the result accepts or refuses it, and an accepted drive uses the node read.
 *
 * Input: the arguments after argv[0], separated by NUL bytes (at most 24 of them). */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "fj_drive.h"
#include "fj_fuzz.h"
#include "fj_linux.h"
#include "fj_params.h"

#define MAX_ARGS 24

static char text[4096 + 1];
static char *argv_of[MAX_ARGS + 2];
static fj_drive_t drive;

static bool points_into_argv(const char *p, int argc)
{
    for (int i = 1; i < argc; i++) {
        if (p == argv_of[i]) {
            return true;
        }
    }
    return false;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const size_t n = (size < sizeof text - 1U) ? size : sizeof text - 1U;
    memcpy(text, data, n);
    text[n] = '\0';
    static char name[] = "fj-drive";
    int argc = 0;
    argv_of[argc++] = name;
    for (size_t start = 0U; (start <= n) && (argc <= MAX_ARGS) && (n > 0U);) {
        argv_of[argc++] = &text[start];
        start += strlen(&text[start]) + 1U;
    }
    argv_of[argc] = NULL;
    static FILE *err = NULL;
    if (err == NULL) {
        err = fopen("/dev/null", "w");
    }
    FJ_FUZZ_CHECK(err != NULL);

    fj_linux_options_t o;
    fj_drive_config_t cfg;
    fj_linux_options_default(&o, &cfg);
    const char *default_iface = o.iface;
    const fj_linux_args_t r = fj_linux_parse_args(argc, argv_of, &o, &cfg, err);
    FJ_FUZZ_CHECK(r == FJ_LINUX_ARGS_RUN || r == FJ_LINUX_ARGS_HELP || r == FJ_LINUX_ARGS_LIST ||
                  r == FJ_LINUX_ARGS_BAD);

    fj_linux_options_t again;
    fj_drive_config_t cfg2;
    fj_linux_options_default(&again, &cfg2);
    FJ_FUZZ_CHECK(fj_linux_parse_args(argc, argv_of, &again, &cfg2, err) == r);
    FJ_FUZZ_CHECK(memcmp(&again, &o, sizeof o) == 0 && memcmp(&cfg2, &cfg, sizeof cfg) == 0);
    if (r != FJ_LINUX_ARGS_RUN) {
        return 0;
    }
    const fj_drive_limits_t *l = &o.limits;
    FJ_FUZZ_CHECK(l->supply_v > 0.0F && l->supply_v <= 24.0F);
    FJ_FUZZ_CHECK(l->max_rate_hz > 0.0F && l->max_rate_hz <= 100000.0F);
    FJ_FUZZ_CHECK(l->sync_timeout_periods >= 1U && l->sync_timeout_periods <= 1000000U);
    FJ_FUZZ_CHECK(l->max_sensor_timeout_periods >= 1U && l->max_sensor_timeout_periods <= 1000000U);
    FJ_FUZZ_CHECK(o.duration_s >= 0.0 && o.duration_s <= FJ_LINUX_MAX_DURATION_S);
    FJ_FUZZ_CHECK(o.duration_s * 1e9 < 18446744073709551615.0); /* the loop's end, in ns */
    FJ_FUZZ_CHECK(o.iface == default_iface || points_into_argv(o.iface, argc));
    FJ_FUZZ_CHECK(o.stats_path == NULL || points_into_argv(o.stats_path, argc));
    FJ_FUZZ_CHECK(o.clock == FJ_LINUX_REALTIME_SYNC || o.clock == FJ_LINUX_FREE_RUNNING ||
                  o.clock == FJ_LINUX_LOCKSTEP);
    uint32_t index = 0U;
    FJ_FUZZ_CHECK(fj_drive_param_find("drive.node", &index) == FJ_OK);
    float node = 0.0F;
    FJ_FUZZ_CHECK(fj_drive_param_get(&cfg, index, &node) == FJ_OK);
    FJ_FUZZ_CHECK(node >= 1.0F && node <= 63.0F);
    uint32_t bad = 0U;
    if (fj_drive_init(&drive, &cfg, l, &bad) == FJ_OK) {
        FJ_FUZZ_CHECK(fj_fuzz_same_float((float)fj_drive_node(&drive), node));
    }
    return 0;
}
