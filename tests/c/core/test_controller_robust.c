/*
 * Black-box tests of the robust variant of fj_controller (docs/controller.md, "The robust variant"):
 * its parameter checks, the nominal-model feedforward of steps 2, 4 and 5, the linear regressors,
 * the projection box, the freeze under saturation and lambda's sat(v) - v form. Expected numbers
 * are derived by hand from docs/controller.md, as in test_controller.c.
 */
#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "fj_controller.h"
#include "fj_hand_case.h"
#include "fj_test.h"

static const fj_chain_gains_t unit_gains = {1.0F, 1.0F, 1.0F};

/* A model with round coefficients: a1 = 2, f1 = 0.5, ag = 1, 1/N = 0.5, b4 = 3, f2 = 0.25, rl = 4, eb = 1. */
static const fj_controller_model_t hand_model = {2.0F, 0.5F, 1.0F, 0.5F, 3.0F, 0.25F, 4.0F, 1.0F};

static void test_check_robust_fields(void)
{
    fj_controller_params_t p;
    hand_params(&p);
    const char *field = NULL;
    p.variant = 2U;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_ERR_RANGE);
    FJ_CHECK(field != NULL && strcmp(field, "variant") == 0);
    hand_params(&p);
    p.theta_max = 0.0F;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_ERR_RANGE);
    FJ_CHECK(field != NULL && strcmp(field, "theta_max") == 0);
    p.theta_max = NAN;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_ERR_NOT_FINITE);
    hand_params(&p);
    p.lambda_rate = -1.0F;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_ERR_RANGE);
    FJ_CHECK(field != NULL && strcmp(field, "lambda_rate") == 0);
    p.lambda_rate = INFINITY;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_ERR_NOT_FINITE);
    p.lambda_rate = 2500.0F; /* Euler: lambda_rate Ts < 2, checked for the robust variant only */
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_OK);
    p.variant = (uint32_t)FJ_VARIANT_ROBUST;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_ERR_UNSTABLE);
    FJ_CHECK(field != NULL && strcmp(field, "lambda_rate") == 0);
    hand_params(&p);
    p.ff5 = 1.5F;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_ERR_RANGE);
    FJ_CHECK(field != NULL && strcmp(field, "ff5") == 0);
    p.ff5 = -0.1F;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_ERR_RANGE);
    p.ff5 = NAN;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_ERR_NOT_FINITE);
    p.ff5 = 1.0F;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_OK);
}

static void test_set_model(void)
{
    fj_controller_params_t p;
    hand_params(&p);
    fj_controller_t c;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    FJ_CHECK(fj_controller_set_model(NULL, &hand_model) == FJ_ERR_NULL);
    FJ_CHECK(fj_controller_set_model(&c, NULL) == FJ_ERR_NULL);
    fj_controller_model_t bad = hand_model;
    bad.eb = NAN;
    FJ_CHECK(fj_controller_set_model(&c, &bad) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(c.m.eb < 0.5F); /* unchanged: still zero */
    FJ_CHECK(fj_controller_set_model(&c, &hand_model) == FJ_OK);
    FJ_CHECK_NEAR(c.m.eb, 1.0F, 0.0F);
}

/*
 * First step with FLS off: the robust variant's alphas differ from the paper's by the feedforward
 * alone. With x = (0.6, 0.1, 0.2, -0.3, 0.05), the twist is x1 - x3/N = 0.6 - 0.1 = 0.5:
 *   ff2 = -a1 x1 - f1 x2 - ag cos x1 = -1.2 - 0.05 - cos 0.6 = -2.0753356
 *   alpha2 = -0.275 - ff2 = 1.8003356, so lam3 = z3 - alpha2 = -1.6003356.
 * -ff2 bypasses command filter 2 with its derivative: ff2' = -a1 x2 - f1 x2' + ag sin(x1) x2 with
 * x2' = z3 + ff2 = -1.8753356 is -0.2 + 0.9376678 + 0.0564642 = 0.7941320, so x3c' = -0.7941320 and
 *   alpha3 = -c3 lam3 - v2 + x3c' = 6.4013424 - 0.05 - 0.7941320 = 5.5572104.
 * The later steps change accordingly; test only the first two exactly and that the paper's
 * variant ignores the model.
 */
static void test_feedforward_of_step_2(void)
{
    fj_controller_params_t p;
    hand_params(&p);
    fj_controller_t paper;
    fj_controller_t robust;
    FJ_CHECK(fj_controller_init(&paper, &p, 0.001F, &unit_gains) == FJ_OK);
    FJ_CHECK(fj_controller_set_model(&paper, &hand_model) == FJ_OK); /* ignored by the paper's law */
    p.variant = (uint32_t)FJ_VARIANT_ROBUST;
    FJ_CHECK(fj_controller_init(&robust, &p, 0.001F, &unit_gains) == FJ_OK);
    FJ_CHECK(fj_controller_set_model(&robust, &hand_model) == FJ_OK);
    float u_paper = 0.0F;
    float u_robust = 0.0F;
    FJ_CHECK(fj_controller_step(&paper, 0.5F, 0.25F, hand_x, &u_paper) == FJ_OK);
    FJ_CHECK(fj_controller_step(&robust, 0.5F, 0.25F, hand_x, &u_robust) == FJ_OK);
    FJ_CHECK_NEAR(paper.sig.alpha[1], -0.275, 1e-5);
    FJ_CHECK_NEAR(paper.sig.v, -68.85, 1e-4); /* the hand value of test_controller.c */
    FJ_CHECK_NEAR(robust.sig.alpha[0], paper.sig.alpha[0], 0.0);
    FJ_CHECK_NEAR(robust.sig.alpha[1], 1.8003356, 1e-5);
    FJ_CHECK_NEAR(robust.sig.lam[2], -1.6003356, 1e-5);
    FJ_CHECK_NEAR(robust.sig.xc[1], robust.sig.alpha[1], 1e-6); /* the filter starts at its input */
    FJ_CHECK_NEAR(robust.sig.xc_dot[1], -0.7941320, 1e-5);
    FJ_CHECK_NEAR(robust.sig.alpha[2], 5.5572104, 2e-5);
    /* Step 4: ff4 = b4 twist - f2 z4 = 1.5 + 0.075 = 1.575, alpha4 = -c4 lam4 - v3 - v4/2 - ff4 with
     * lam4 = -0.3 - 5.5572104 = -5.8572104: 29.286052 + 1.6003356 + 2.9286052 - 1.575 = 32.2399928. */
    FJ_CHECK_NEAR(robust.sig.alpha[3], 32.2399928, 1e-4);
    /* -ff4 bypasses filter 4: ff4' = b4 (x2 - x4/N) - f2 (z5 + ff4) = 0.75 - 0.40625, x5c' = -0.34375.
     * Step 5 with ff5 = 0.5 (default): ff5 = 0.5 (-rl z5 - eb z4) = 0.5 (-0.2 + 0.3) = 0.05;
     * lam5 = 0.05 - 32.2399928 = -32.1899928,
     * v = -(c5 + 1) lam5 - v4 - ff5 + x5c' = 225.3299496 + 5.8572104 - 0.05 - 0.34375 = 230.79341. */
    FJ_CHECK_NEAR(robust.sig.xc_dot[3], -0.34375, 1e-5);
    FJ_CHECK_NEAR(robust.sig.v, 230.79341, 1e-3);
    FJ_CHECK_NEAR(u_robust, 100.0, 0.0); /* saturated at u_N */
    /* y_r' bypasses command filter 1 with y_r'' by a difference: 0.25 -> 0.35 in one 1 ms step is 100;
     * the filter (at its input, alpha1 - y_r' unchanged) adds nothing. */
    FJ_CHECK_NEAR(robust.sig.xc_dot[0], 0.0, 0.0); /* the first step has no difference yet */
    FJ_CHECK(fj_controller_step(&robust, 0.5F, 0.35F, hand_x, &u_robust) == FJ_OK);
    FJ_CHECK_NEAR(robust.sig.xc[0], robust.sig.alpha[0], 1e-6);
    FJ_CHECK_NEAR(robust.sig.xc_dot[0], 100.0, 1e-3);
}

/* Robust adaptation: the box holds theta, saturation freezes it, lambda stays 0 while unsaturated. */
static void test_projection_freeze_and_lambda(void)
{
    fj_controller_params_t p;
    hand_params(&p);
    p.variant = (uint32_t)FJ_VARIANT_ROBUST;
    p.fls = true;
    p.eta2 = 1000.0F;
    p.eta4 = 1000.0F;
    p.eta5 = 1000.0F;
    p.theta_max = 0.01F;
    p.u_N = 1.0e6F; /* never saturates */
    fj_controller_t c;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    FJ_CHECK(fj_controller_set_model(&c, &hand_model) == FJ_OK);
    float u = 0.0F;
    for (int k = 0; k < 50; k++) {
        FJ_CHECK(fj_controller_step(&c, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
    }
    bool boxed = true;
    bool moved = false;
    for (unsigned l = 0U; l < FJ_FLS_RULES; l++) {
        boxed =
            boxed && (fabsf(c.theta2[l]) <= 0.01F) && (fabsf(c.theta4[l]) <= 0.01F) && (fabsf(c.theta5[l]) <= 0.01F);
        moved = moved || (fabsf(c.theta2[l]) > 0.009F);
    }
    FJ_CHECK(boxed);
    FJ_CHECK(moved);
    FJ_CHECK(fabsf(c.theta2[4]) < 1e-30F); /* the fifth slot has no regressor in the robust variant */
    FJ_CHECK_NEAR(c.lambda, 0.0, 0.0);     /* sat(v) - v = 0 while unsaturated */

    p.u_N = 1.0e-3F; /* always saturated: theta frozen at 0, lambda moves */
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    FJ_CHECK(fj_controller_set_model(&c, &hand_model) == FJ_OK);
    for (int k = 0; k < 10; k++) {
        FJ_CHECK(fj_controller_step(&c, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
    }
    FJ_CHECK_NEAR(fj_fuzzy_norm(c.theta2) + fj_fuzzy_norm(c.theta4) + fj_fuzzy_norm(c.theta5), 0.0, 0.0);
    FJ_CHECK(fabsf(c.lambda) > 0.0F);
    FJ_CHECK_NEAR(fabsf(u), 1.0e-3, 1e-9);
}

/* fj_controller_invariants_hold: every state finite, theta in the robust box, |sat(v)| <= v_max. */
static void test_invariants(void)
{
    fj_controller_t c;
    memset(&c, 0, sizeof c);
    FJ_CHECK(!fj_controller_invariants_hold(NULL));
    FJ_CHECK(fj_controller_invariants_hold(&c)); /* not ready: outputs 0 V, nothing to check */
    fj_controller_params_t p;
    hand_params(&p);
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    float u = 0.0F;
    for (int k = 0; k < 20; k++) {
        FJ_CHECK(fj_controller_step(&c, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
        FJ_CHECK(fj_controller_invariants_hold(&c));
    }
    fj_controller_t bad = c;
    bad.r[4] = NAN;
    FJ_CHECK(!fj_controller_invariants_hold(&bad));
    bad = c;
    bad.lambda = INFINITY;
    FJ_CHECK(!fj_controller_invariants_hold(&bad));
    bad = c;
    bad.theta2[0] = NAN;
    FJ_CHECK(!fj_controller_invariants_hold(&bad));
    bad = c;
    bad.theta4[1] = -INFINITY;
    FJ_CHECK(!fj_controller_invariants_hold(&bad));
    bad = c;
    bad.theta5[2] = NAN;
    FJ_CHECK(!fj_controller_invariants_hold(&bad));
    bad = c;
    bad.w_prev = 2.0F * c.v_max; /* beyond the saturation */
    FJ_CHECK(!fj_controller_invariants_hold(&bad));
    bad = c;
    bad.theta2[0] = 1.0e30F; /* the paper's variant has no box: large but finite is fine */
    FJ_CHECK(fj_controller_invariants_hold(&bad));
    p.variant = (uint32_t)FJ_VARIANT_ROBUST;
    p.fls = true;
    p.theta_max = 0.01F;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    FJ_CHECK(fj_controller_set_model(&c, &hand_model) == FJ_OK);
    for (int k = 0; k < 20; k++) {
        FJ_CHECK(fj_controller_step(&c, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
        FJ_CHECK(fj_controller_invariants_hold(&c));
    }
    bad = c;
    bad.theta4[0] = 0.02F; /* outside the projection box */
    FJ_CHECK(!fj_controller_invariants_hold(&bad));
}

int main(void)
{
    FJ_RUN(test_check_robust_fields);
    FJ_RUN(test_set_model);
    FJ_RUN(test_feedforward_of_step_2);
    FJ_RUN(test_projection_freeze_and_lambda);
    FJ_RUN(test_invariants);
    return FJ_TEST_END();
}
