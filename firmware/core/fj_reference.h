/**
 * fj_reference: the desired link trajectory y_r and its derivative, one control step at a time.
 *
 *     y_r(k Ts) = offset + amplitude sin(omega k Ts + phase)      (Section IV: sin(t - 1))
 *
 * The phase is an integer count of 2^-64 turns advanced by a fixed increment each step, so it wraps
 * exactly and never loses resolution (a float t = k Ts does after about 4.7 h at 1 kHz: its unit in
 * the last place reaches Ts); its sine and cosine come from fj_sincos_turns, without libm. The only
 * error is the increment's own, omega Ts rounded as a float (a relative 6e-8 in frequency).
 *
 * Start-up blend: the drive starts where the arm is. Over the first blend_s seconds the reference
 * moves from the link angle y0 measured at the first step to the trajectory with a quintic
 * smoothstep b(s) = 10 s^3 - 15 s^4 + 6 s^5, s = t / blend_s:
 *     y(t) = y0 + b(s) (y_r(t) - y0),  y'(t) = b'(s) / blend_s (y_r(t) - y0) + b(s) y_r'(t).
 * b has zero slope and curvature at both ends, so the command filters are not kicked at t = 0
 * (kappa1(0) = alpha(0) then starts near the arm's state, not 1e6 away). blend_s = 0 is the
 * paper's literal start (a step of y_r(0) - y0 at t = 0).
 */
#ifndef FJ_REFERENCE_H
#define FJ_REFERENCE_H

#include <stdbool.h>
#include <stdint.h>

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
    uint64_t turns;     /**< omega k Ts + phase, in 2^-64 turns (mod 1 turn) */
    uint64_t turns_inc; /**< omega Ts in 2^-64 turns */
    float Ts;           /**< s */
    uint32_t k;         /**< steps done */
    float y0;           /**< link angle at the first step */
} fj_reference_t;

/** sin(t - 1), no blend. */
void fj_reference_params_default(fj_reference_params_t *p);

/** Starts the trajectory at k = 0 for a step of Ts seconds (Ts > 0). */
fj_status_t fj_reference_init(fj_reference_t *ref, const fj_reference_params_t *p, float Ts);

/** y_r and y_r' at this step (t = k Ts), then advances to the next; y_meas is the link angle, used
 *  only at the first step (k = 0). */
void fj_reference_step(fj_reference_t *ref, float y_meas, float *y, float *y_dot);

#ifdef __cplusplus
}
#endif

#endif /* FJ_REFERENCE_H */
