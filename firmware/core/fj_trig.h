/**
 * fj_trig: sine and cosine for the step, without libm.
 *
 * libm's sinf/cosf reduce any argument exactly (Payne-Hanek: __kernel_rem_pio2f and a 792-byte table
 * of 2/pi), about 160 instructions a call on Cortex-M4F and 3.4 KiB of flash. The step needs much less:
 *   - the reference's phase is an integer count of 2^-32 turns (fj_sincos_turns): the quadrant is its
 *     top two bits, the rest an exact angle in [-pi/4, pi/4);
 *   - the link angle (fj_sincos) is a few turns at most; it is reduced to [-pi/4, pi/4] by
 *     Cody-Waite with pi/2 in three parts, exact in the first for |x| < 2^15 quadrants (51471 rad).
 * On [-pi/4, pi/4] both are polynomials (degree 9 and 10) fitted at Chebyshev nodes by
 * tools/fit_trig.py: largest error 4.2e-8 (sin) and 7.3e-8 (cos) against float64, about one
 * float32 unit in the last place, as libm's float functions (3.7e-8).
 *
 * tanh (the paper's smooth saturation tau, eq. 6) likewise without libm's tanhf and its expm1f
 * (840 bytes): an odd polynomial of degree 13 for |y| < 0.55 (relative error 6.4e-8), else
 * 1 - 2 / (e^{2|y|} + 1) with the expf the fuzzy basis links anyway (2.1e-7); tools/fit_trig.py.
 */
#ifndef FJ_TRIG_H
#define FJ_TRIG_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** sin x and cos x. NaN for non-finite x; for |x| >= 51471 rad the angle is clamped (still |s|, |c| <= 1). */
void fj_sincos(float x, float *s, float *c);

/** sin and cos of phase * 2 pi / 2^32 (phase in 2^-32 turns: wraps exactly). */
void fj_sincos_turns(uint32_t phase, float *s, float *c);

/** tanh y: +-1 beyond |y| = 9, NaN for NaN. */
float fj_tanh(float y);

/** The largest integer <= x (x itself when |x| >= 2^23 or not finite), without libm's floorf. */
float fj_floor(float x);

#ifdef __cplusplus
}
#endif

#endif /* FJ_TRIG_H */
