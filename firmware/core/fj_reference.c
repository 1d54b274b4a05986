#include "fj_reference.h"

#include <math.h>
#include <stddef.h>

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

fj_status_t fj_reference_init(fj_reference_t *ref, const fj_reference_params_t *p)
{
    if ((ref == NULL) || (p == NULL)) {
        return FJ_ERR_NULL;
    }
    ref->started = false;
    ref->y0 = 0.0F;
    ref->p = *p;
    if (!isfinite(p->amplitude) || !isfinite(p->omega) || !isfinite(p->phase) || !isfinite(p->offset) ||
        !isfinite(p->blend_s)) {
        return FJ_ERR_NOT_FINITE;
    }
    if ((p->omega < 0.0F) || (p->blend_s < 0.0F)) {
        return FJ_ERR_RANGE;
    }
    return FJ_OK;
}

void fj_reference_eval(fj_reference_t *ref, float t, float y_meas, float *y, float *y_dot)
{
    const fj_reference_params_t *p = &ref->p;
    if (!ref->started) {
        ref->y0 = y_meas;
        ref->started = true;
    }
    const float arg = p->omega * t + p->phase;
    const float yr = p->offset + p->amplitude * sinf(arg);
    const float yr_dot = p->amplitude * p->omega * cosf(arg);
    if ((p->blend_s > 0.0F) && (t < p->blend_s)) {
        const float s = (t > 0.0F) ? (t / p->blend_s) : 0.0F;
        const float b = s * s * s * (10.0F + s * (-15.0F + 6.0F * s));
        const float b_dot = 30.0F * s * s * (1.0F - s) * (1.0F - s) / p->blend_s;
        *y = ref->y0 + b * (yr - ref->y0);
        *y_dot = b_dot * (yr - ref->y0) + b * yr_dot;
    } else {
        *y = yr;
        *y_dot = yr_dot;
    }
}
