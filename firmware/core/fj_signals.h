/**
 * fj_signals: the loop's internal signals by name and index, for telemetry and logs.
 *
 * Every entry is one float of fj_loop_t after the last fj_loop_step(); names follow
 * docs/controller.md (lam1 = lambda_1 of eq. 16, v1 = v_1 of eq. 17, lambda = the saturation
 * auxiliary, v = the law's output (55), w = sat(v), u = volts).
 */
#ifndef FJ_SIGNALS_H
#define FJ_SIGNALS_H

#include <stddef.h>
#include <stdint.h>

#include "fj_loop.h"
#include "fj_status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    const char *name;
    size_t offset; /**< offsetof(fj_loop_t, ...), a float */
    const char *unit;
} fj_signal_info_t;

uint32_t fj_signal_count(void);

/** Entry at index, or NULL when index >= fj_signal_count(). */
const fj_signal_info_t *fj_signal_info(uint32_t index);

/** Index of the signal with this exact name into *index, or FJ_ERR_UNKNOWN_PARAM (*index unchanged). */
fj_status_t fj_signal_find(const char *name, uint32_t *index);

/** The value of one signal after the last fj_loop_step(); 0 for a NULL loop or an index beyond
 *  fj_signal_count(). */
float fj_signal_value(const fj_loop_t *loop, uint32_t index);

/** Copies the first n signals (n <= fj_signal_count()) into out; returns how many were written. */
uint32_t fj_signals_read(const fj_loop_t *loop, float *out, uint32_t n);

#ifdef __cplusplus
}
#endif

#endif /* FJ_SIGNALS_H */
