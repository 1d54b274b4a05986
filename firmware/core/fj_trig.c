#include "fj_trig.h"

#include <math.h>

/* tools/fit_trig.py: sin r = r + r^3 (S1 + r^2 (S2 + r^2 S3)), cos r = 1 - r^2/2 + r^4 (C1 + r^2 (C2 + r^2 C3)). */
#define FJ_S1 (-0.16666655242443085F)
#define FJ_S2 0.008332186378538609F
#define FJ_S3 (-0.0001951815065694973F)
#define FJ_C1 0.04166664555668831F
#define FJ_C2 (-0.0013887365348637104F)
#define FJ_C3 2.4438231776002795e-05F

/* tools/fit_trig.py: tanh y = y + y^3 (T1 + y^2 (T2 + y^2 (T3 + y^2 (T4 + y^2 T5)))) for |y| < 0.55. */
#define FJ_T1            (-0.33333319425582886F)
#define FJ_T2            0.13332617282867432F
#define FJ_T3            (-0.05385512113571167F)
#define FJ_T4            0.021082058548927307F
#define FJ_T5            (-0.006287662778049707F)
#define FJ_TANH_POLY_MAX 0.55F

/* pi/2 = P1 + P2 + P3; P1 = 201/128 has 8 significant bits, so n P1 is exact for |n| < 2^15. */
#define FJ_PIO2_1         1.5703125F
#define FJ_PIO2_2         0.0004838267923332751F
#define FJ_PIO2_3         2.5632829192545614e-12F
#define FJ_TWO_OVER_PI    0.63661975F
#define FJ_X_MAX          51471.0F       /* 2^15 quadrants */
#define FJ_RAD_PER_TURN32 1.4629181e-09F /* 2 pi / 2^32 */

/* sin r and cos r for |r| <= pi/4 (a little beyond is fine), rotated by quadrant q (mod 4). */
static void sincos_quadrant(float r, uint32_t q, float *s, float *c)
{
    const float r2 = r * r;
    const float sr = r + r * r2 * (FJ_S1 + r2 * (FJ_S2 + r2 * FJ_S3));
    const float cr = 1.0F - 0.5F * r2 + r2 * r2 * (FJ_C1 + r2 * (FJ_C2 + r2 * FJ_C3));
    switch (q & 3U) {
    case 0U:
        *s = sr;
        *c = cr;
        break;
    case 1U: /* x = r + pi/2 */
        *s = cr;
        *c = -sr;
        break;
    case 2U:
        *s = -sr;
        *c = -cr;
        break;
    default:
        *s = -cr;
        *c = sr;
        break;
    }
}

void fj_sincos(float x, float *s, float *c)
{
    if (!isfinite(x)) {
        *s = x - x; /* NaN */
        *c = x - x;
        return;
    }
    const float xc = (x > FJ_X_MAX) ? FJ_X_MAX : ((x < -FJ_X_MAX) ? -FJ_X_MAX : x);
    const float nf = xc * FJ_TWO_OVER_PI;
    const int32_t n = (int32_t)((nf >= 0.0F) ? (nf + 0.5F) : (nf - 0.5F)); /* nearest, |n| <= 2^15 */
    const float fn = (float)n;
    const float r = ((xc - fn * FJ_PIO2_1) - fn * FJ_PIO2_2) - fn * FJ_PIO2_3;
    sincos_quadrant(r, (uint32_t)n, s, c);
}

void fj_sincos_turns(uint32_t phase, float *s, float *c)
{
    const uint32_t q = (uint32_t)(phase + (uint32_t)0x20000000U) >> 30U; /* the nearest quadrant */
    const uint32_t d = phase - (q << 30); /* in [-2^29, 2^29) modulo 2^32: [-pi/4, pi/4) */
    const float rest = (d < 0x80000000UL) ? (float)d : -(float)(0U - d);
    sincos_quadrant(rest * FJ_RAD_PER_TURN32, q, s, c);
}

float fj_tanh(float y)
{
    const float a = fabsf(y);
    if (a < FJ_TANH_POLY_MAX) {
        const float y2 = y * y;
        return y + y * y2 * (FJ_T1 + y2 * (FJ_T2 + y2 * (FJ_T3 + y2 * (FJ_T4 + y2 * FJ_T5))));
    }
    if (!(a <= 9.0F)) { /* tanh 9 = 1 - 3e-8: 1 in float; NaN stays NaN */
        return (a > 9.0F) ? ((y > 0.0F) ? 1.0F : -1.0F) : y;
    }
    const float t = 1.0F - 2.0F / (expf(2.0F * a) + 1.0F);
    return (y > 0.0F) ? t : -t;
}

float fj_floor(float x)
{
    if (!(fabsf(x) < 8388608.0F)) { /* 2^23: every such float is an integer (or not finite) */
        return x;
    }
    const float t = (float)(int32_t)x; /* toward zero */
    return (t > x) ? (t - 1.0F) : t;
}
