/**
 * fj_filter2: the second-order linear filter of the paper, used twice.
 *
 * Continuous form (eqs. 18-19), input a, state (k1, k2):
 *     k1' = omega k2
 *     k2' = -2 zeta omega k2 - omega (k1 - a)
 * i.e. k1 / a = omega^2 / (s^2 + 2 zeta omega s + omega^2). Outputs: value k1 and rate omega k2.
 *
 * - As the command filter of step i it takes alpha_i and gives x_{i+1,c} = k1 and
 *   x'_{i+1,c} = omega k2; it starts at k1 = alpha_i(0), k2 = 0 (Lemma 1).
 * - With omega = omega_c and zeta = 1/sqrt(2) it is the Butterworth low-pass filter
 *   H(s) = 1 / (s^2 + 1.414 s + 1) of eq. (4) (omega_c = 1); it starts at rest (k1 = k2 = 0).
 *
 * Discretisation with sample time T, all written as x_k = Phi x_{k-1} + Gp a_{k-1} + Gn a_k:
 * forward Euler (stable only for omega T < 2 zeta), exact zero-order hold, or Tustin.
 * See docs/controller.md.
 */
#ifndef FJ_FILTER2_H
#define FJ_FILTER2_H

#include <stdbool.h>

#include "fj_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Damping of the second-order Butterworth filter, 1/sqrt(2). */
#define FJ_BUTTERWORTH_ZETA 0.70710678F

typedef enum {
    FJ_DISC_EULER = 0, /**< forward Euler */
    FJ_DISC_ZOH = 1,   /**< exact for an input held over the sample */
    FJ_DISC_TUSTIN = 2 /**< bilinear (trapezoidal) */
} fj_disc_t;

/** Coefficients of one discretised filter; shared by all filters of the same design. */
typedef struct {
    float phi[2][2]; /**< state transition over one sample */
    float gp[2];     /**< weight of the previous input a_{k-1} */
    float gn[2];     /**< weight of the current input a_k (Tustin only) */
    float omega;     /**< rad/s, scales k2 into the rate output */
} fj_filter2_coef_t;

/** State of one filter instance. */
typedef struct {
    float k1;     /**< value */
    float k2;     /**< rate / omega */
    float a_prev; /**< previous input */
    bool started; /**< false until the first step */
} fj_filter2_t;

/**
 * Designs the coefficients. Requires finite omega > 0, zeta in (0, 1], T > 0 and, for Euler,
 * omega T < 2 zeta (else FJ_ERR_UNSTABLE).
 */
fj_status_t fj_filter2_design(fj_filter2_coef_t *coef, float omega, float zeta, float T, fj_disc_t disc);

/** Puts a filter back to "not started". */
void fj_filter2_reset(fj_filter2_t *filter);

/**
 * Advances to sample k with input a_k and returns the outputs at sample k: the state from *from, the
 * new one into *to (the same filter, or a copy that a caller commits only when its whole step holds).
 * The first call initialises: k1 = a_0 if start_at_input (command filter), else k1 = 0 (LPF); k2 = 0.
 */
void fj_filter2_step(const fj_filter2_t *from, fj_filter2_t *to, const fj_filter2_coef_t *coef, float a,
                     bool start_at_input, float *value, float *rate);

#ifdef __cplusplus
}
#endif

#endif /* FJ_FILTER2_H */
