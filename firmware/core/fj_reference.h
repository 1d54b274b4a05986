/**
 * fj_reference: the desired link trajectory y_r(t) and its derivative.
 *
 *     y_r(t) = offset + amplitude sin(omega t + phase)      (Section IV: sin(t - 1))
 *
 * Start-up blend: the drive starts where the arm is. Over the first blend_s seconds the reference
 * moves from the link angle y0 measured at the first call to the trajectory with a quintic
 * smoothstep b(s) = 10 s^3 - 15 s^4 + 6 s^5, s = t / blend_s:
 *     y(t) = y0 + b(s) (y_r(t) - y0),  y'(t) = b'(s) / blend_s (y_r(t) - y0) + b(s) y_r'(t).
 * b has zero slope and curvature at both ends, so the command filters are not kicked at t = 0
 * (kappa1(0) = alpha(0) then starts near the arm's state, not 1e6 away). blend_s = 0 is the
 * paper's literal start (a step of y_r(0) - y0 at t = 0).
 */
#ifndef FJ_REFERENCE_H
#define FJ_REFERENCE_H

#include <stdbool.h>

#include "fj_status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    float amplitude; /**< rad */
    float omega;     /**< rad/s, >= 0 */
    float phase;     /**< rad */
    float offset;    /**< rad */
    float blend_s;   /**< start-up blend duration, s, >= 0 */
} fj_reference_params_t;

typedef struct {
    fj_reference_params_t p;
    float y0; /**< link angle at the first call */
    bool started;
} fj_reference_t;

/** sin(t - 1), no blend. */
void fj_reference_params_default(fj_reference_params_t *p);

fj_status_t fj_reference_init(fj_reference_t *ref, const fj_reference_params_t *p);

/** y_r and y_r' at time t (s since start); y_meas is the link angle, used only at the first call. */
void fj_reference_eval(fj_reference_t *ref, float t, float y_meas, float *y, float *y_dot);

#ifdef __cplusplus
}
#endif

#endif /* FJ_REFERENCE_H */
