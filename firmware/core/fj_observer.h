/**
 * fj_observer: a steady-state Kalman filter for the flexible joint's mechanical states.
 *
 * Why (docs/controller.md, "State estimation"): the 4096-count link encoder is 70 times coarser at
 * the link than the motor encoder is through the gear, and its quantisation, differentiated and
 * multiplied through the backstepping cascade, made the voltage chatter. This observer carries the
 * fast link states on the motor encoder and the drive's nominal model, and lets the link encoder
 * correct them only as fast as its noise allows.
 *
 * Model (nominal parameters, link-side motor angle th = q2 / N, om = q2' / N):
 *
 *     q1' = w1                 w1' = -a1 (q1 - th) - f1 w1 + g + d1
 *     th' = om                 om' =  a2 (q1 - th) - f2 om + b i + d2
 *     d1' = 0 (random walk)    d2' = 0 (random walk)
 *
 * with a1 = K/J1, f1 = F1/J1, a2 = K/(N^2 J2), f2 = F2/J2, b = Kt/(N J2) and the gravity
 * acceleration g = -(m g d / J1) cos q1 evaluated at the estimate. The measured current i and g are
 * inputs held over a period (zero-order hold); d1 and d2 are disturbance accelerations that keep
 * the estimate unbiased under model mismatch (a stiffer spring, a heavier link, a weaker motor).
 * Measurements: the link angle q1 and th, each with its encoder's quantisation noise.
 *
 * Prediction: the command computed at sample k acts delay_s later (the bus and the power stage), so
 * the estimate handed to the law is the model's prediction over that delay.
 *
 * Discretisation: exact for the held inputs, Phi = e^{A T}, Gamma = int_0^T e^{A s} ds B, by
 * scaling and squaring of the augmented matrix at init; rows d1, d2 of Phi are the identity's and
 * of Gamma zero, so only the rows q1..om are kept, and Gamma is Phi's columns d1 and d2 (g enters the
 * model as d1 does, b i as d2). Gains: the steady-state Kalman gain of
 * (Phi, H, Q T, R), by the doubling algorithm of the Riccati equation at init (about 15 steps, each
 * doubling the horizon; no heap, no double). All in float; nothing here allocates, blocks or prints.
 */
#ifndef FJ_OBSERVER_H
#define FJ_OBSERVER_H

#include <stdbool.h>
#include <stdint.h>

#include "fj_status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define FJ_OBS_N 6U /**< states: q1, w1, th, om, d1, d2 */
#define FJ_OBS_M 2U /**< measurements: q1, th */

/** The drive's nominal model, SI units (the same belief the law's scaling uses). */
typedef struct {
    float K, J1, N, Kt, J2; /**< spring, link inertia, gear ratio, torque constant, motor inertia */
    float F1, F2;           /**< viscous friction of link and motor */
    float mgd;              /**< gravity torque amplitude m g d, N m */
} fj_observer_model_t;

/** Noise weights: process noise spectral densities and measurement variances. */
typedef struct {
    float q_w1;    /**< white link acceleration, (rad/s^2)^2 s */
    float q_w2;    /**< white motor acceleration (link side), (rad/s^2)^2 s */
    float q_d1;    /**< random walk of d1, (rad/s^2)^2 / s */
    float q_d2;    /**< random walk of d2, (rad/s^2)^2 / s */
    float r_link;  /**< variance of the link angle measurement, rad^2 */
    float r_motor; /**< variance of th = q2 / N, rad^2 */
    float delay_s; /**< prediction horizon: the estimate is carried this far past the sample, s (0: none) */
} fj_observer_noise_t;

typedef struct {
    float M[4][FJ_OBS_N];  /**< rows q1, w1, th, om of Phi = e^{A T}; Gamma is its columns d1 (g) and d2 (i / b) */
    float MD[4][FJ_OBS_N]; /**< the same over delay_s: the prediction over the command delay */
    float b;               /**< Kt / (N J2): the current's acceleration of the motor, link side */
    float Kk[FJ_OBS_N][FJ_OBS_M]; /**< steady-state Kalman gain (a posteriori form) */
    float ag;                     /**< m g d / J1 */
    float N;                      /**< gear ratio */
    float x[FJ_OBS_N + 2U];       /**< estimate at the last sample, then the inputs held over the next period: i, g */
    uint32_t iterations;          /**< doubling steps the gain took: a horizon of 2^iterations periods */
    bool started;
    bool ready;
} fj_observer_t;

/**
 * Discretises the model at sample time T and computes the Kalman gain. FJ_ERR_NOT_FINITE or
 * FJ_ERR_RANGE for a bad value (every model and noise value must be finite and > 0, except F1, F2,
 * mgd, q_w1, q_w2 which may be 0), FJ_ERR_UNSTABLE if the doubling does not converge in 64 steps.
 */
fj_status_t fj_observer_init(fj_observer_t *o, const fj_observer_model_t *m, const fj_observer_noise_t *q, float T);

/**
 * One sample: the measured link angle q1 and motor angle q2 (rad, motor side) and the measured
 * current i (A, the value at this sample, held over the next period). On the first call the
 * estimate starts at the measurement with zero speeds and disturbances. Writes
 * x_hat = (q1, q1', q2, q2') with q2 and q2' on the motor side again, predicted delay_s ahead (the
 * instant the command computed from it reaches the motor) with the current held.
 */
void fj_observer_step(fj_observer_t *o, float q1, float q2, float i, float x_hat[4]);

/** The estimated disturbance accelerations d1, d2 (rad/s^2, link side), for telemetry. */
void fj_observer_disturbance(const fj_observer_t *o, float d[2]);

#ifdef __cplusplus
}
#endif

#endif /* FJ_OBSERVER_H */
