#include "fj_fuzzy.h"

#include <math.h>

void fj_fuzzy_basis(const float *z, size_t n, float phi[FJ_FLS_RULES])
{
    float sum_z = 0.0F;
    for (size_t i = 0U; i < n; i++) {
        sum_z += z[i];
    }
    /* Once |S| exceeds ~1e2 the basis is one-hot to float precision, so clamping S changes no
     * result; it keeps c_l S finite for any finite inputs, even when their sum overflows. */
    const float s_limit = 1.0e30F;
    sum_z = (sum_z > s_limit) ? s_limit : ((sum_z < -s_limit) ? -s_limit : sum_z);
    const float n_half = 0.5F * (float)n;
    float s[FJ_FLS_RULES];
    float s_max = -INFINITY;
    for (size_t l = 0U; l < FJ_FLS_RULES; l++) {
        const float c = (float)l - 2.0F; /* c_l = l - 3 for l = 1..5 */
        s[l] = c * sum_z - n_half * c * c;
        s_max = (s[l] > s_max) ? s[l] : s_max;
    }
    float total = 0.0F;
    for (size_t l = 0U; l < FJ_FLS_RULES; l++) {
        phi[l] = expf(s[l] - s_max); /* the largest term is exp(0) = 1, so total >= 1 */
        total += phi[l];
    }
    for (size_t l = 0U; l < FJ_FLS_RULES; l++) {
        phi[l] /= total;
    }
}

float fj_fuzzy_dot(const float theta[FJ_FLS_RULES], const float phi[FJ_FLS_RULES])
{
    float acc = 0.0F;
    for (size_t l = 0U; l < FJ_FLS_RULES; l++) {
        acc += theta[l] * phi[l];
    }
    return acc;
}

float fj_fuzzy_norm(const float theta[FJ_FLS_RULES]) { return sqrtf(fj_fuzzy_dot(theta, theta)); }
