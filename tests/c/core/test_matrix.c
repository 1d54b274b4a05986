/*
 * Black-box tests of fj_matrix (fj_matrix.h), the init-time algebra of the observer's design: the
 * product with a strided or transposed operand, Gauss-Jordan elimination with partial pivoting on
 * [a b], and what it refuses.
 */
#include <math.h>
#include <stdbool.h>

#include "fj_matrix.h"
#include "fj_test.h"

/* b's rows ldb floats apart: a 2 x 2 block of a 2 x 4 matrix, plain and transposed. */
static void test_mul_of_a_block(void)
{
    const float a[4] = {1.0F, 2.0F, 3.0F, 4.0F};
    const float wide[8] = {9.0F, 9.0F, 5.0F, 6.0F, 9.0F, 9.0F, 7.0F, 8.0F}; /* the block [5 6; 7 8] */
    float out[4];
    fj_mat_mul(2U, a, &wide[2], 4U, false, out);
    FJ_CHECK_NEAR(out[0], 19.0F, 0.0F); /* [1 2; 3 4] [5 6; 7 8] */
    FJ_CHECK_NEAR(out[1], 22.0F, 0.0F);
    FJ_CHECK_NEAR(out[2], 43.0F, 0.0F);
    FJ_CHECK_NEAR(out[3], 50.0F, 0.0F);
    fj_mat_mul(2U, a, &wide[2], 4U, true, out);
    FJ_CHECK_NEAR(out[0], 17.0F, 0.0F); /* [1 2; 3 4] [5 7; 6 8] */
    FJ_CHECK_NEAR(out[1], 23.0F, 0.0F);
    FJ_CHECK_NEAR(out[2], 39.0F, 0.0F);
    FJ_CHECK_NEAR(out[3], 53.0F, 0.0F);
}

/* A system whose first pivot is 0 (it needs a row swap), with two right-hand sides. */
static void test_solve_pivots(void)
{
    /* a = [0 2 1; 1 1 0; 2 0 3], x = [1 -1; 2 0; -1 4]; b = a x */
    float ab[3][5] = {
        {0.0F, 2.0F, 1.0F, 3.0F, 4.0F}, {1.0F, 1.0F, 0.0F, 3.0F, -1.0F}, {2.0F, 0.0F, 3.0F, -1.0F, 10.0F}};
    FJ_CHECK(fj_mat_solve(3U, 2U, &ab[0][0]));
    const float x[3][2] = {{1.0F, -1.0F}, {2.0F, 0.0F}, {-1.0F, 4.0F}};
    for (unsigned r = 0U; r < 3U; r++) {
        FJ_CHECK_NEAR(ab[r][3], x[r][0], 1.0e-6F);
        FJ_CHECK_NEAR(ab[r][4], x[r][1], 1.0e-6F);
    }
}

/* Badly scaled rows are no problem for the pivoting: a diagonal of 1e-20 and 1e20. */
static void test_solve_scaled(void)
{
    float ab[2][3] = {{1.0e-20F, 0.0F, 3.0e-20F}, {0.0F, 1.0e20F, -2.0e20F}};
    FJ_CHECK(fj_mat_solve(2U, 1U, &ab[0][0]));
    FJ_CHECK_NEAR(ab[0][2], 3.0F, 1.0e-6F);
    FJ_CHECK_NEAR(ab[1][2], -2.0F, 1.0e-6F);
}

static void test_solve_refuses_singular_and_nan(void)
{
    float singular[2][3] = {{1.0F, 2.0F, 1.0F}, {2.0F, 4.0F, 2.0F}};
    FJ_CHECK(!fj_mat_solve(2U, 1U, &singular[0][0]));
    float nan_pivot[2][3] = {{NAN, 0.0F, 1.0F}, {0.0F, 1.0F, 1.0F}};
    FJ_CHECK(!fj_mat_solve(2U, 1U, &nan_pivot[0][0]));
    float inf_rhs[2][3] = {{1.0F, 0.0F, INFINITY}, {0.0F, 1.0F, 1.0F}}; /* left for the caller to find */
    FJ_CHECK(fj_mat_solve(2U, 1U, &inf_rhs[0][0]));
    FJ_CHECK(!isfinite(inf_rhs[0][2]));
}

/* e^m of a nilpotent m is exact: e^[0 t; 0 0] = [1 t; 0 1]. */
static void test_expm_nilpotent(void)
{
    const float m[4] = {0.0F, 0.25F, 0.0F, 0.0F};
    float out[4];
    float work[8];
    fj_mat_expm(2U, m, out, work);
    FJ_CHECK_NEAR(out[0], 1.0F, 0.0F);
    FJ_CHECK_NEAR(out[1], 0.25F, 1.0e-7F);
    FJ_CHECK_NEAR(out[2], 0.0F, 0.0F);
    FJ_CHECK_NEAR(out[3], 1.0F, 0.0F);
}

int main(void)
{
    FJ_RUN(test_mul_of_a_block);
    FJ_RUN(test_solve_pivots);
    FJ_RUN(test_solve_scaled);
    FJ_RUN(test_solve_refuses_singular_and_nan);
    FJ_RUN(test_expm_nilpotent);
    return FJ_TEST_END();
}
