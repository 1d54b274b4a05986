#include "fj_filter2.h"

#include <math.h>
#include <stddef.h>

#include "fj_trig.h"

static bool is_positive(float x) { return isfinite(x) && (x > 0.0F); }

fj_status_t fj_filter2_design(fj_filter2_coef_t *coef, float omega, float zeta, float T, fj_disc_t disc)
{
    if (coef == NULL) {
        return FJ_ERR_NULL;
    }
    if (!isfinite(omega) || !isfinite(zeta) || !isfinite(T)) {
        return FJ_ERR_NOT_FINITE;
    }
    if (!is_positive(omega) || !is_positive(zeta) || (zeta > 1.0F) || !is_positive(T)) {
        return FJ_ERR_RANGE;
    }
    /* Continuous system: A = [[0, w], [-w, -2 z w]], B = [0, w]^T (eqs. 18-19). */
    const float a01 = omega;
    const float a10 = -omega;
    const float a11 = -2.0F * zeta * omega;
    coef->omega = omega;
    switch (disc) {
    case FJ_DISC_EULER: {
        if (omega * T >= 2.0F * zeta) {
            return FJ_ERR_UNSTABLE; /* |1 + lambda T| >= 1 for the filter's poles */
        }
        coef->phi[0][0] = 1.0F;
        coef->phi[0][1] = a01 * T;
        coef->phi[1][0] = a10 * T;
        coef->phi[1][1] = 1.0F + a11 * T;
        coef->gp[0] = 0.0F;
        coef->gp[1] = omega * T;
        coef->gn[0] = 0.0F;
        coef->gn[1] = 0.0F;
        return FJ_OK;
    }
    case FJ_DISC_ZOH: {
        /* e^{AT} = e^{-z w T} (c I + s M), M = A + z w I, M^2 = -wd^2 I, wd = w sqrt(1 - z^2). */
        const float wd = omega * sqrtf(1.0F - zeta * zeta);
        const float x = wd * T;
        float c;
        float s;
        if (x < 1.0e-3F) { /* series of cos and sin(x)/x: exact to float precision, covers zeta = 1 */
            c = 1.0F - 0.5F * x * x;
            s = T * (1.0F - x * x / 6.0F);
        } else {
            fj_sincos(x, &s, &c);
            s /= wd;
        }
        const float e = expf(-zeta * omega * T);
        const float m00 = zeta * omega;
        coef->phi[0][0] = e * (c + s * m00);
        coef->phi[0][1] = e * s * a01;
        coef->phi[1][0] = e * s * a10;
        coef->phi[1][1] = e * (c - s * m00);
        /* Gamma = A^{-1} (Phi - I) B = [1 - Phi11 - 2 z Phi01, Phi01]. */
        coef->gp[0] = 1.0F - coef->phi[1][1] - 2.0F * zeta * coef->phi[0][1];
        coef->gp[1] = coef->phi[0][1];
        coef->gn[0] = 0.0F;
        coef->gn[1] = 0.0F;
        return FJ_OK;
    }
    case FJ_DISC_TUSTIN: {
        /* P = I - A T/2, Q = I + A T/2; Phi = P^{-1} Q, Gp = Gn = P^{-1} B T / 2. */
        const float h = 0.5F * T;
        const float p00 = 1.0F;
        const float p01 = -a01 * h;
        const float p10 = -a10 * h;
        const float p11 = 1.0F - a11 * h;
        const float det = p00 * p11 - p01 * p10; /* = 1 + z w T + (w T / 2)^2 > 1 */
        const float i00 = p11 / det;
        const float i01 = -p01 / det;
        const float i10 = -p10 / det;
        const float i11 = p00 / det;
        const float q00 = 1.0F;
        const float q01 = a01 * h;
        const float q10 = a10 * h;
        const float q11 = 1.0F + a11 * h;
        coef->phi[0][0] = i00 * q00 + i01 * q10;
        coef->phi[0][1] = i00 * q01 + i01 * q11;
        coef->phi[1][0] = i10 * q00 + i11 * q10;
        coef->phi[1][1] = i10 * q01 + i11 * q11;
        coef->gp[0] = i01 * omega * h;
        coef->gp[1] = i11 * omega * h;
        coef->gn[0] = coef->gp[0];
        coef->gn[1] = coef->gp[1];
        return FJ_OK;
    }
    }
    return FJ_ERR_RANGE; /* not one of fj_disc_t */
}

void fj_filter2_reset(fj_filter2_t *filter)
{
    if (filter != NULL) {
        filter->k1 = 0.0F;
        filter->k2 = 0.0F;
        filter->a_prev = 0.0F;
        filter->started = false;
    }
}

void fj_filter2_step(const fj_filter2_t *from, fj_filter2_t *to, const fj_filter2_coef_t *coef, float a,
                     bool start_at_input, float *value, float *rate)
{
    if (!from->started) {
        to->k1 = start_at_input ? a : 0.0F; /* kappa1(0) = alpha(0), kappa2(0) = 0 (Lemma 1) */
        to->k2 = 0.0F;
    } else {
        const float k1 = from->k1;
        const float k2 = from->k2;
        const float a_prev = from->a_prev;
        to->k1 = coef->phi[0][0] * k1 + coef->phi[0][1] * k2 + coef->gp[0] * a_prev + coef->gn[0] * a;
        to->k2 = coef->phi[1][0] * k1 + coef->phi[1][1] * k2 + coef->gp[1] * a_prev + coef->gn[1] * a;
    }
    to->started = true;
    to->a_prev = a;
    *value = to->k1;
    *rate = coef->omega * to->k2;
}
