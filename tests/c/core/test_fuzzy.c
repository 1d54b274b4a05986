/*
 * Black-box tests of fj_fuzzy (fj_fuzzy.h): the basis of eq. (12) against the textbook product of
 * Gaussians (computed in double here), its invariants, and its behaviour for huge inputs.
 */
#include <float.h>
#include <math.h>
#include <stdbool.h>

#include "fj_fuzzy.h"
#include "fj_test.h"

/* Textbook eq. (12): phi_l = prod_i mu_l(z_i) / sum_j prod_i mu_j(z_i), mu_l(z) = exp(-(z - c_l)^2 / 2),
 * c_l = l - 3 for l = 1..5. Only valid for moderate inputs (no underflow in double). */
static void textbook_basis(const double *z, size_t n, double phi[5])
{
    double total = 0.0;
    for (int l = 0; l < 5; l++) {
        const double centre = (double)(l + 1 - 3);
        double prod = 1.0;
        for (size_t i = 0U; i < n; i++) {
            prod *= exp(-(z[i] - centre) * (z[i] - centre) / 2.0);
        }
        phi[l] = prod;
        total += prod;
    }
    for (int l = 0; l < 5; l++) {
        phi[l] /= total;
    }
}

static double sum5(const float phi[5])
{
    double s = 0.0;
    for (int l = 0; l < 5; l++) {
        s += (double)phi[l];
    }
    return s;
}

static bool all_finite5(const float phi[5])
{
    for (int l = 0; l < 5; l++) {
        if (!isfinite(phi[l])) {
            return false;
        }
    }
    return true;
}

static const float cases[][6] = {
    {0.0F, 0.0F, 0.0F, 0.0F, 0.0F, 0.0F},   {0.3F, -0.2F, 1.1F, 0.0F, -0.7F, 0.25F},
    {1.0F, 2.0F, -3.0F, 0.5F, 0.5F, -1.5F}, {-4.0F, -2.5F, 3.5F, 2.0F, 1.0F, 0.0F},
    {5.0F, 4.0F, 3.0F, 6.0F, -2.0F, 7.0F},
};

static void test_matches_product_of_gaussians(void)
{
    for (size_t k = 0U; k < sizeof cases / sizeof cases[0]; k++) {
        for (size_t n = 1U; n <= 6U; n++) {
            float phi[FJ_FLS_RULES];
            double ref[5];
            double zd[6];
            for (size_t i = 0U; i < n; i++) {
                zd[i] = (double)cases[k][i];
            }
            fj_fuzzy_basis(cases[k], n, phi);
            textbook_basis(zd, n, ref);
            for (int l = 0; l < 5; l++) {
                FJ_CHECK_NEAR(phi[l], ref[l], 2e-6);
            }
        }
    }
    /* One hand value: n = 1, z = 0: weights e^-2, e^-1/2, 1, e^-1/2, e^-2. */
    const float z0 = 0.0F;
    float phi[FJ_FLS_RULES];
    fj_fuzzy_basis(&z0, 1U, phi);
    const double tot = 1.0 + 2.0 * exp(-0.5) + 2.0 * exp(-2.0);
    FJ_CHECK_NEAR(phi[2], 1.0 / tot, 1e-6);
    FJ_CHECK_NEAR(phi[1], exp(-0.5) / tot, 1e-6);
    FJ_CHECK_NEAR(phi[0], exp(-2.0) / tot, 1e-6);
}

static void test_sums_to_one_and_symmetric(void)
{
    for (size_t k = 0U; k < sizeof cases / sizeof cases[0]; k++) {
        for (size_t n = 1U; n <= 6U; n++) {
            float phi[FJ_FLS_RULES];
            float phi_neg[FJ_FLS_RULES];
            float neg[6];
            for (size_t i = 0U; i < n; i++) {
                neg[i] = -cases[k][i];
            }
            fj_fuzzy_basis(cases[k], n, phi);
            fj_fuzzy_basis(neg, n, phi_neg);
            FJ_CHECK_NEAR(sum5(phi), 1.0, 1e-6);
            for (int l = 0; l < 5; l++) {
                FJ_CHECK(phi[l] >= 0.0F);
                /* Centres are symmetric about 0: phi_l(-z) = phi_{6-l}(z). */
                FJ_CHECK_NEAR(phi_neg[l], phi[4 - l], 1e-6);
            }
        }
    }
}

static void test_no_inputs(void)
{
    /* n = 0: every rule has the empty product 1, so phi_l = 1/5. */
    const float dummy = 123.0F;
    float phi[FJ_FLS_RULES];
    fj_fuzzy_basis(&dummy, 0U, phi);
    for (int l = 0; l < 5; l++) {
        FJ_CHECK_NEAR(phi[l], 0.2, 1e-7);
    }
}

static void check_one_hot(const float phi[5], int hot)
{
    FJ_CHECK(all_finite5(phi));
    for (int l = 0; l < 5; l++) {
        FJ_CHECK_NEAR(phi[l], (l == hot) ? 1.0 : 0.0, 1e-7);
    }
}

static void test_huge_inputs_are_one_hot(void)
{
    /* Far right of every set, the rule with the largest centre (c_5 = 2) takes all the weight;
     * far left, c_1 = -2. The textbook product would be 0/0 here. */
    float phi[FJ_FLS_RULES];
    const float big3[3] = {1.0e9F, 1.0e9F, 1.0e9F};
    const float neg3[3] = {-1.0e9F, -1.0e9F, -1.0e9F};
    const float big1[1] = {1.0e9F};
    const float mixed[5] = {1.0e9F, 2.0F, -3.0F, 0.0F, 1.0F};
    const float at30[3] = {30.0F, 30.0F, 30.0F}; /* beyond float underflow of the product form */
    fj_fuzzy_basis(big3, 3U, phi);
    check_one_hot(phi, 4);
    fj_fuzzy_basis(neg3, 3U, phi);
    check_one_hot(phi, 0);
    fj_fuzzy_basis(big1, 1U, phi);
    check_one_hot(phi, 4);
    fj_fuzzy_basis(mixed, 5U, phi);
    check_one_hot(phi, 4);
    fj_fuzzy_basis(at30, 3U, phi);
    check_one_hot(phi, 4);
}

static void test_extreme_finite_inputs(void)
{
    /* The header promises a finite basis "for every finite input". For |c_l S| beyond FLT_MAX
     * (here S = 3e38, c_5 S = 6e38), or a sum S that overflows, the expected value is the same
     * one-hot vector as for 1e9 (an unclamped c_l S would give inf - inf = NaN here). */
    float phi[FJ_FLS_RULES];
    const float huge1[1] = {3.0e38F};
    const float huge2[2] = {-FLT_MAX, -FLT_MAX};
    fj_fuzzy_basis(huge1, 1U, phi);
    check_one_hot(phi, 4);
    fj_fuzzy_basis(huge2, 2U, phi);
    check_one_hot(phi, 0);
}

static void test_dot_and_norm(void)
{
    const float theta[5] = {1.0F, 2.0F, 3.0F, 4.0F, 5.0F};
    const float phi[5] = {0.5F, 0.25F, 0.125F, 0.0625F, 0.0625F};
    /* 0.5 + 0.5 + 0.375 + 0.25 + 0.3125 */
    FJ_CHECK_NEAR(fj_fuzzy_dot(theta, phi), 1.9375, 1e-7);
    const float t345[5] = {3.0F, 0.0F, -4.0F, 0.0F, 0.0F};
    FJ_CHECK_NEAR(fj_fuzzy_norm(t345), 5.0, 1e-6);
    const float ones[5] = {1.0F, -1.0F, 1.0F, -1.0F, 1.0F};
    FJ_CHECK_NEAR(fj_fuzzy_norm(ones), sqrt(5.0), 1e-6);
    const float zeros[5] = {0.0F, 0.0F, 0.0F, 0.0F, 0.0F};
    FJ_CHECK_NEAR(fj_fuzzy_norm(zeros), 0.0, 0.0);
}

int main(void)
{
    FJ_RUN(test_matches_product_of_gaussians);
    FJ_RUN(test_sums_to_one_and_symmetric);
    FJ_RUN(test_no_inputs);
    FJ_RUN(test_huge_inputs_are_one_hot);
    FJ_RUN(test_extreme_finite_inputs);
    FJ_RUN(test_dot_and_norm);
    return FJ_TEST_END();
}
