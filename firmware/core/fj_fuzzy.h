/**
 * fj_fuzzy: the fuzzy basis functions of eq. (12) for the paper's rule base.
 *
 * Five rules l = 1..5; rule l uses, on every input, the Gaussian set
 * mu_l(z) = exp(-(z - c_l)^2 / 2) with centre c_l = l - 3 (NOTES.md item 5; the paper prints
 * the first membership with a sign typo). With product inference,
 *     log prod_i mu_l(z_i) = -sum_i z_i^2 / 2 + c_l S - n c_l^2 / 2,   S = sum_i z_i,
 * and the first term cancels in the normalisation (12). The basis is evaluated in log-sum-exp
 * form on s_l = c_l S - n c_l^2 / 2, so it is finite for every finite input (the textbook
 * product of exponentials gives 0/0 once an input exceeds about 20 in float32).
 */
#ifndef FJ_FUZZY_H
#define FJ_FUZZY_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define FJ_FLS_RULES 5U

/** phi_l(z_1..z_n), l = 1..5, eq. (12); the phi sum to 1. */
void fj_fuzzy_basis(const float *z, size_t n, float phi[FJ_FLS_RULES]);

/** theta^T phi. */
float fj_fuzzy_dot(const float theta[FJ_FLS_RULES], const float phi[FJ_FLS_RULES]);

/** Euclidean norm of theta (Figs. 8-10). */
float fj_fuzzy_norm(const float theta[FJ_FLS_RULES]);

#ifdef __cplusplus
}
#endif

#endif /* FJ_FUZZY_H */
