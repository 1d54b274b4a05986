/**
 * fj_velocity: shaft speed from encoder increments, by a "dirty derivative".
 *
 * Transfer function from angle to speed estimate: omega_v s / (s + omega_v), i.e. a derivative
 * rolled off at omega_v rad/s. The input of each step is the angle increment since the previous
 * sample (computed from integer encoder counts, so it is exact), not the angle itself.
 * Discretisations (sample time T, increment dq_k):
 *   backward Euler: w_k = (w_{k-1} + omega_v dq_k) / (1 + omega_v T)
 *   Tustin:         w_k = ((2 - omega_v T) w_{k-1} + 2 omega_v dq_k) / (2 + omega_v T)
 *
 * Or a tracking loop (the "encoder PLL" of motor drives such as ODrive): a position estimate
 * p runs at the speed estimate w and is pulled towards the measured angle q by the residual e:
 *   e_k = e_{k-1} + dq_k - T w_{k-1}       (residual q - p after the prediction p += T w)
 *   w_k = w_{k-1} + T omega_v^2 e_k,  then e_k <- (1 - 2 omega_v T) e_k   (p += T 2 omega_v e)
 * i.e. a critically damped type-2 loop with bandwidth omega_v: no lag on a ramp, and its speed
 * estimate is a second-order (not first-order) low-pass of the derivative, so encoder
 * quantisation reaches the controller much attenuated. Its error dynamics have the characteristic
 * polynomial z^2 - (2 - 2x - x^2) z + (1 - 2x), x = omega_v T, stable (Jury) only for
 * x < 2 (sqrt 2 - 1) = 0.828; init rejects x >= FJ_VEL_TRACKING_LOOP_MAX_WT.
 * Only the residual is stored, never the absolute angle, so precision does not decay with turns.
 */
#ifndef FJ_VELOCITY_H
#define FJ_VELOCITY_H

#include <stdint.h>

#include "fj_status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { FJ_VEL_BACKWARD_EULER = 0, FJ_VEL_TUSTIN = 1, FJ_VEL_TRACKING_LOOP = 2 } fj_velocity_method_t;

typedef struct {
    uint32_t method; /**< fj_velocity_method_t */
    float a;         /**< dirty derivative: weight of the previous estimate; loop: T */
    float b;         /**< dirty derivative: weight of the increment; loop: T omega_v^2 */
    float c;         /**< loop: 1 - 2 omega_v T */
    float e;         /**< loop: position residual, rad */
    float w;         /**< current estimate, rad/s */
} fj_velocity_t;

/** Largest omega_v T the tracking loop accepts, just under 2 (sqrt 2 - 1). */
#define FJ_VEL_TRACKING_LOOP_MAX_WT 0.828F

/** omega_v > 0 rad/s, T > 0 s; Tustin needs omega_v T < 2, the tracking loop omega_v T < 0.828
 *  (else FJ_ERR_RANGE). Starts at 0. */
fj_status_t fj_velocity_init(fj_velocity_t *est, float omega_v, float T, uint32_t method);

/** Feeds one increment dq (rad) and returns the new estimate (rad/s). */
float fj_velocity_step(fj_velocity_t *est, float dq);

#ifdef __cplusplus
}
#endif

#endif /* FJ_VELOCITY_H */
