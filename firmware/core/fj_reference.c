#include "fj_reference.h"

#include <math.h>
#include <stddef.h>

#include "fj_trig.h"

#define FJ_INV_TWO_PI       0.15915494F
#define FJ_TWO_POW_32       4294967296.0F
#define FJ_BELOW_TWO_POW_32 4294967040.0F /* the largest float below 2^32 */

void fj_reference_params_default(fj_reference_params_t *p)
{
    if (p != NULL) {
        p->amplitude = 1.0F;
        p->omega = 1.0F;
        p->phase = -1.0F;
        p->offset = 0.0F;
        p->blend_s = 0.0F;
    }
}

/* A float in [0, 2^32) as uint32 (values a hair below 2^32 after rounding stay in range). */
static uint32_t to_u32(float v) { return (v >= FJ_BELOW_TWO_POW_32) ? 0xFFFFFF00UL : (uint32_t)v; }

/* The fraction of a number of turns (any finite float) in 2^-64 turns; exact to the float's own bits. */
static uint64_t turns64(float turns)
{
    const float whole = fj_floor(turns);
    const float hi = (turns - whole) * FJ_TWO_POW_32; /* [0, 2^32): exact (a power of two) */
    const uint32_t hi_u = to_u32(hi);
    const uint32_t lo_u = to_u32((hi - (float)hi_u) * FJ_TWO_POW_32); /* 0 once hi >= 2^24 */
    return ((uint64_t)hi_u << 32) | (uint64_t)lo_u;
}

fj_status_t fj_reference_init(fj_reference_t *ref, const fj_reference_params_t *p, float Ts)
{
    if ((ref == NULL) || (p == NULL)) {
        return FJ_ERR_NULL;
    }
    ref->p = *p;
    ref->k = 0U;
    ref->y0 = 0.0F;
    ref->Ts = Ts;
    ref->turns = 0U;
    ref->turns_inc = 0U;
    if (!isfinite(p->amplitude) || !isfinite(p->omega) || !isfinite(p->phase) || !isfinite(p->offset) ||
        !isfinite(p->blend_s) || !isfinite(Ts)) {
        return FJ_ERR_NOT_FINITE;
    }
    if ((p->omega < 0.0F) || (p->blend_s < 0.0F) || !(Ts > 0.0F)) {
        return FJ_ERR_RANGE;
    }
    ref->turns = turns64(p->phase * FJ_INV_TWO_PI);
    ref->turns_inc = turns64(p->omega * Ts * FJ_INV_TWO_PI);
    return FJ_OK;
}

void fj_reference_step(fj_reference_t *ref, float y_meas, float *y, float *y_dot)
{
    const fj_reference_params_t *p = &ref->p;
    if (ref->k == 0U) {
        ref->y0 = y_meas;
    }
    float s;
    float c;
    fj_sincos_turns((uint32_t)(ref->turns >> 32), &s, &c);
    const float yr = p->offset + p->amplitude * s;
    const float yr_dot = p->amplitude * p->omega * c;
    const float t = (float)ref->k * ref->Ts;
    if ((p->blend_s > 0.0F) && (t < p->blend_s)) {
        const float b_s = t / p->blend_s;
        const float b = b_s * b_s * b_s * (10.0F + b_s * (-15.0F + 6.0F * b_s));
        const float b_dot = 30.0F * b_s * b_s * (1.0F - b_s) * (1.0F - b_s) / p->blend_s;
        *y = ref->y0 + b * (yr - ref->y0);
        *y_dot = b_dot * (yr - ref->y0) + b * yr_dot;
    } else {
        *y = yr;
        *y_dot = yr_dot;
    }
    ref->turns += ref->turns_inc;
    if (ref->k < UINT32_MAX) {
        ref->k++; /* the blend is long over once k saturates (49 days at 1 kHz) */
    }
}
