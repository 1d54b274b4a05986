/**
 * fj_matrix: the few dense float matrix operations that init-time designs need (fj_observer's
 * discretisation and the doubling algorithm of its Kalman gain). Square n x n matrices, row-major, caller-owned; no heap.
 *
 * They live in their own translation unit on purpose: with the dimension a run-time argument the
 * loops stay loops (at -O3 a compiler unrolls constant 8 x 8 products completely: fj_observer.o
 * was 9.9 KiB of Cortex-M4F flash that way in `flexjoint bench`), and none of this runs per sample.
 */
#ifndef FJ_MATRIX_H
#define FJ_MATRIX_H

#include <stdbool.h>
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/** out = a b, or a b^T with transpose_b (out must not alias a or b); b's rows are ldb floats apart (n for
 *  a square matrix of its own, more for a block of a wider one). */
void fj_mat_mul(size_t n, const float *a, const float *b, size_t ldb, bool transpose_b, float *out);

/**
 * out = e^m by scaling and squaring of a 12-term Taylor series (the norm is brought under 1/2).
 * work holds 2 n^2 floats. out must not alias m or work.
 */
void fj_mat_expm(size_t n, const float *m, float *out, float *work);

/**
 * Solves a x = b for x, b with m columns, by Gauss-Jordan elimination with partial pivoting, on
 * ab = [a b] (n rows of n + m floats, row-major): on return its last m columns hold x. False (ab
 * then undefined) when a pivot is 0 or NaN; an infinite value gives NaN in x, for the caller to find.
 */
bool fj_mat_solve(size_t n, size_t m, float *ab);

#ifdef __cplusplus
}
#endif

#endif /* FJ_MATRIX_H */
