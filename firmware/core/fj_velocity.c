#include "fj_velocity.h"

#include <math.h>
#include <stddef.h>

fj_status_t fj_velocity_init(fj_velocity_t *est, float omega_v, float T, uint32_t method)
{
    if (est == NULL) {
        return FJ_ERR_NULL;
    }
    est->method = method;
    est->a = 0.0F;
    est->b = 0.0F;
    est->c = 0.0F;
    est->e = 0.0F;
    est->w = 0.0F;
    if (!isfinite(omega_v) || !isfinite(T)) {
        return FJ_ERR_NOT_FINITE;
    }
    if ((omega_v <= 0.0F) || (T <= 0.0F)) {
        return FJ_ERR_RANGE;
    }
    const float wT = omega_v * T;
    switch ((fj_velocity_method_t)method) {
    case FJ_VEL_BACKWARD_EULER:
        est->a = 1.0F / (1.0F + wT);
        est->b = omega_v / (1.0F + wT);
        return FJ_OK;
    case FJ_VEL_TUSTIN:
        if (wT >= 2.0F) {
            return FJ_ERR_RANGE; /* the pole (2 - wT)/(2 + wT) would be <= 0: ringing at Nyquist */
        }
        est->a = (2.0F - wT) / (2.0F + wT);
        est->b = 2.0F * omega_v / (2.0F + wT);
        return FJ_OK;
    case FJ_VEL_TRACKING_LOOP:
        if (wT >= FJ_VEL_TRACKING_LOOP_MAX_WT) {
            return FJ_ERR_RANGE; /* Jury: the error dynamics are stable only for (wT)^2 + 4 wT < 4 */
        }
        est->a = T;
        est->b = T * omega_v * omega_v;
        est->c = 1.0F - 2.0F * wT;
        return FJ_OK;
    }
    return FJ_ERR_RANGE;
}

float fj_velocity_step(fj_velocity_t *est, float dq)
{
    if (est->method == (uint32_t)FJ_VEL_TRACKING_LOOP) {
        est->e += dq - est->a * est->w; /* predict with the last speed */
        est->w += est->b * est->e;      /* integral action: the speed */
        est->e *= est->c;               /* proportional action: the position */
    } else {
        est->w = est->a * est->w + est->b * dq;
    }
    return est->w;
}
