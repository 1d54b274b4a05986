#include "fj_matrix.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

void fj_mat_mul(size_t n, const float *a, const float *b, size_t ldb, bool transpose_b, float *out)
{
    const size_t row_step = transpose_b ? 1U : ldb; /* b[k][c], or b[c][k] for b^T */
    const size_t col_step = transpose_b ? ldb : 1U;
    for (size_t r = 0U; r < n; r++) {
        for (size_t c = 0U; c < n; c++) {
            float s = 0.0F;
            for (size_t k = 0U; k < n; k++) {
                s += a[r * n + k] * b[k * row_step + c * col_step];
            }
            out[r * n + c] = s;
        }
    }
}

void fj_mat_expm(size_t n, const float *m, float *out, float *work)
{
    float *term = work;
    float *next = work + n * n;
    float norm = 0.0F; /* infinity norm */
    for (size_t r = 0U; r < n; r++) {
        float row = 0.0F;
        for (size_t c = 0U; c < n; c++) {
            row += fabsf(m[r * n + c]);
        }
        norm = (row > norm) ? row : norm;
    }
    uint32_t squarings = 0U;
    float scale = 1.0F;
    while ((norm * scale > 0.5F) && (squarings < 40U)) {
        scale *= 0.5F;
        squarings++;
    }
    for (size_t i = 0U; i < n * n; i++) {
        term[i] = ((i % (n + 1U)) == 0U) ? 1.0F : 0.0F; /* the identity */
        out[i] = term[i];
    }
    for (uint32_t k = 1U; k <= 12U; k++) { /* term <- term (m scale) / k */
        for (size_t r = 0U; r < n; r++) {
            for (size_t c = 0U; c < n; c++) {
                float s = 0.0F;
                for (size_t j = 0U; j < n; j++) {
                    s += term[r * n + j] * m[j * n + c];
                }
                next[r * n + c] = s * scale / (float)k;
            }
        }
        for (size_t i = 0U; i < n * n; i++) {
            term[i] = next[i];
            out[i] += term[i];
        }
    }
    for (uint32_t s = 0U; s < squarings; s++) {
        fj_mat_mul(n, out, out, n, false, next);
        memcpy(out, next, n * n * sizeof *out);
    }
}

bool fj_mat_solve(size_t n, size_t m, float *ab)
{
    const size_t w = n + m;           /* row length of [a b] */
    for (size_t k = 0U; k < n; k++) { /* Gauss-Jordan: column k cleared in every other row */
        size_t pivot = k;             /* the largest magnitude in column k at or below the diagonal */
        for (size_t r = k + 1U; r < n; r++) {
            pivot = (fabsf(ab[r * w + k]) > fabsf(ab[pivot * w + k])) ? r : pivot;
        }
        const float d = ab[pivot * w + k];
        if (!(fabsf(d) > 0.0F)) { /* 0 or NaN */
            return false;
        }
        for (size_t c = k; c < w; c++) { /* row k <- the pivot's row / d */
            const float t = ab[k * w + c];
            ab[k * w + c] = ab[pivot * w + c];
            ab[pivot * w + c] = t;
            ab[k * w + c] /= d;
        }
        for (size_t r = 0U; r < n; r++) {
            const float f = (r == k) ? 0.0F : ab[r * w + k];
            for (size_t c = k; c < w; c++) {
                ab[r * w + c] -= f * ab[k * w + c];
            }
        }
    }
    return true;
}
