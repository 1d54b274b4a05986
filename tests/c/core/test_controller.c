/*
 * Black-box tests of fj_controller (fj_controller.h, docs/controller.md).
 *
 * Expected numbers are derived by hand from the algorithm as written in docs/controller.md
 * (see the comments next to each), never by re-running the code's expressions.
 *
 * Unreachable branches of fj_controller.c (documented here as the task asks):
 *  - fj_controller_init(): the two "st != FJ_OK" returns after fj_filter2_design(): init first runs
 *    fj_controller_check(), which performs the very same two designs and fails on their errors.
 *  - fj_controller_check(): "st != FJ_OK" of both designs can only be reached through the Euler
 *    limit (omega Ts >= 2 zeta) because every other design error is caught before; that is tested.
 *  - fj_controller_step(): "!isfinite(s.u)" with s.v finite: |w| <= v_max = u_N G, with G > 0 finite
 *    and u_N G a positive float (checked by init), so w / G is finite.
 */
#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "fj_controller.h"
#include "fj_hand_case.h"
#include "fj_test.h"

static const fj_chain_gains_t unit_gains = {1.0F, 1.0F, 1.0F};
/* Section IV plant: g2 = K/(J1 N) = 30/40, g4 = Kt/J2 = 10/40, g5 = 1/L = 1/300; G = 6.25e-4. */
static const fj_chain_gains_t paper_gains = {0.75F, 0.25F, 1.0F / 300.0F};

static bool same_bytes(const void *a, const void *b, size_t n) { return memcmp(a, b, n) == 0; }

static bool is_zero(float x) { return !(x < 0.0F) && !(x > 0.0F); }

/* ---------------------------------------------------------------------------------------------- */

static void test_defaults_are_section_iv(void)
{
    fj_controller_params_t p;
    memset(&p, 0xFF, sizeof p);
    fj_controller_params_default(&p);
    FJ_CHECK_NEAR(p.c1, 100.0, 0.0);
    FJ_CHECK_NEAR(p.c2, 13.0, 0.0);
    FJ_CHECK_NEAR(p.c3, 100.0, 0.0);
    FJ_CHECK_NEAR(p.c4, 10.0, 0.0);
    FJ_CHECK_NEAR(p.c5, 10.0, 0.0);
    FJ_CHECK_NEAR(p.eta2, 2.0, 0.0);
    FJ_CHECK_NEAR(p.eta4, 1.0, 0.0);
    FJ_CHECK_NEAR(p.eta5, 1.0, 0.0);
    FJ_CHECK_NEAR(p.sigma2, 50.0, 0.0);
    FJ_CHECK_NEAR(p.sigma4, 50.0, 0.0);
    FJ_CHECK_NEAR(p.sigma5, 50.0, 0.0);
    FJ_CHECK_NEAR(p.omega, 200.0, 0.0);
    FJ_CHECK_NEAR(p.zeta, 0.9, 1e-7);
    FJ_CHECK_NEAR(p.lpf_omega, 1.0, 0.0);
    FJ_CHECK_NEAR(p.u_N, 10.0, 0.0);
    FJ_CHECK(p.discretisation == (uint32_t)FJ_DISC_EULER);
    FJ_CHECK(!p.scaling);
    FJ_CHECK(p.fls);
    FJ_CHECK(p.lambda_comp);
    fj_controller_params_default(NULL); /* tolerated */
    /* The defaults are valid at 1 kHz. */
    const char *field = "x";
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, &field) == FJ_OK);
    FJ_CHECK(field == NULL);
}

/* ---------------------------------------------------------------------------------------------- */

typedef struct {
    const char *name;
    float *value;
} field_ref_t;

static void check_field(const fj_controller_params_t *p, float Ts, const fj_chain_gains_t *g, fj_status_t want,
                        const char *want_field)
{
    const char *field = NULL;
    FJ_CHECK(fj_controller_check(p, Ts, g, &field) == want);
    FJ_CHECK((field != NULL) && (strcmp(field, want_field) == 0));
    if ((field == NULL) || (strcmp(field, want_field) != 0)) {
        printf("   expected field %s, got %s\n", want_field, (field != NULL) ? field : "(null)");
    }
    FJ_CHECK(fj_controller_check(p, Ts, g, NULL) == want); /* field pointer is optional */
    /* init fails the same way and leaves the controller not ready: it outputs 0 V. */
    fj_controller_t c;
    FJ_CHECK(fj_controller_init(&c, p, Ts, g) == want);
    FJ_CHECK(!c.ready);
    const float x[5] = {1.0F, 0.0F, 0.0F, 0.0F, 0.0F};
    float u = 5.0F;
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, &u) == FJ_ERR_NOT_READY);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
}

static void test_check_names_each_positive_field(void)
{
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    const field_ref_t fields[] = {
        {"c1", &p.c1},         {"c2", &p.c2},
        {"c3", &p.c3},         {"c4", &p.c4},
        {"c5", &p.c5},         {"eta2", &p.eta2},
        {"eta4", &p.eta4},     {"eta5", &p.eta5},
        {"sigma2", &p.sigma2}, {"sigma4", &p.sigma4},
        {"sigma5", &p.sigma5}, {"omega", &p.omega},
        {"zeta", &p.zeta},     {"lpf_omega", &p.lpf_omega},
        {"u_N", &p.u_N},
    };
    for (size_t i = 0U; i < sizeof fields / sizeof fields[0]; i++) {
        const float keep = *fields[i].value;
        *fields[i].value = NAN;
        check_field(&p, 0.001F, &unit_gains, FJ_ERR_NOT_FINITE, fields[i].name);
        *fields[i].value = INFINITY;
        check_field(&p, 0.001F, &unit_gains, FJ_ERR_NOT_FINITE, fields[i].name);
        *fields[i].value = 0.0F;
        check_field(&p, 0.001F, &unit_gains, FJ_ERR_RANGE, fields[i].name);
        *fields[i].value = -1.0F;
        check_field(&p, 0.001F, &unit_gains, FJ_ERR_RANGE, fields[i].name);
        *fields[i].value = keep;
    }
    /* Ts and the chain gains. */
    check_field(&p, NAN, &unit_gains, FJ_ERR_NOT_FINITE, "Ts");
    check_field(&p, 0.0F, &unit_gains, FJ_ERR_RANGE, "Ts");
    check_field(&p, -0.001F, &unit_gains, FJ_ERR_RANGE, "Ts");
    p.scaling = true;
    fj_chain_gains_t g = paper_gains;
    g.g2 = 0.0F;
    check_field(&p, 0.001F, &g, FJ_ERR_RANGE, "g2");
    g.g2 = -0.75F;
    check_field(&p, 0.001F, &g, FJ_ERR_RANGE, "g2");
    g.g2 = NAN;
    check_field(&p, 0.001F, &g, FJ_ERR_NOT_FINITE, "g2");
    g = paper_gains;
    g.g4 = 0.0F;
    check_field(&p, 0.001F, &g, FJ_ERR_RANGE, "g4");
    g = paper_gains;
    g.g5 = INFINITY;
    check_field(&p, 0.001F, &g, FJ_ERR_NOT_FINITE, "g5");
}

static void test_check_zeta_and_discretisation(void)
{
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    p.zeta = 1.5F;
    check_field(&p, 0.001F, &unit_gains, FJ_ERR_RANGE, "zeta");
    p.zeta = 1.0000001F;
    check_field(&p, 0.001F, &unit_gains, FJ_ERR_RANGE, "zeta");
    p.zeta = 1.0F; /* closed end */
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, NULL) == FJ_OK);
    fj_controller_params_default(&p);
    p.discretisation = 3U;
    check_field(&p, 0.001F, &unit_gains, FJ_ERR_RANGE, "discretisation");
    p.discretisation = 0xFFFFFFFFU;
    check_field(&p, 0.001F, &unit_gains, FJ_ERR_RANGE, "discretisation");
    for (uint32_t d = 0U; d <= 2U; d++) {
        p.discretisation = d;
        FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, NULL) == FJ_OK);
    }
}

static void test_check_euler_stability_of_each_rate(void)
{
    /* Forward Euler of y' = -k y is stable only for k Ts < 2. Ts = 2^-10 makes k = 2048 the exact
     * boundary in float. */
    const float Ts = 0.0009765625F;
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    const field_ref_t rates[] = {
        {"c1", &p.c1}, {"c2", &p.c2},         {"c3", &p.c3},         {"c4", &p.c4},
        {"c5", &p.c5}, {"sigma2", &p.sigma2}, {"sigma4", &p.sigma4}, {"sigma5", &p.sigma5},
    };
    for (size_t i = 0U; i < sizeof rates / sizeof rates[0]; i++) {
        const float keep = *rates[i].value;
        *rates[i].value = 2048.0F;
        check_field(&p, Ts, &unit_gains, FJ_ERR_UNSTABLE, rates[i].name);
        *rates[i].value = 2047.0F;
        FJ_CHECK(fj_controller_check(&p, Ts, &unit_gains, NULL) == FJ_OK);
        *rates[i].value = keep;
    }
    /* The task's example: c3 Ts >= 2 at 1 kHz. */
    p.c3 = 2500.0F;
    check_field(&p, 0.001F, &unit_gains, FJ_ERR_UNSTABLE, "c3");
    /* At 10 Hz the first rate that fails is c1 = 100 (c1 Ts = 10). */
    fj_controller_params_default(&p);
    check_field(&p, 0.1F, &unit_gains, FJ_ERR_UNSTABLE, "c1");
}

static void test_check_filter_limits(void)
{
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    /* Command filter, Euler: omega Ts < 2 zeta = 1.8. omega = 2000 at 1 kHz: 2 >= 1.8. */
    p.omega = 2000.0F;
    check_field(&p, 0.001F, &unit_gains, FJ_ERR_UNSTABLE, "omega");
    p.discretisation = (uint32_t)FJ_DISC_ZOH; /* no such limit for ZOH or Tustin */
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, NULL) == FJ_OK);
    p.discretisation = (uint32_t)FJ_DISC_TUSTIN;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, NULL) == FJ_OK);
    /* Butterworth LPFs, Euler: lpf_omega Ts < 2 / sqrt 2 = 1.414. */
    fj_controller_params_default(&p);
    p.lpf_omega = 1500.0F;
    check_field(&p, 0.001F, &unit_gains, FJ_ERR_UNSTABLE, "lpf_omega");
    p.lpf_omega = 1400.0F;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &unit_gains, NULL) == FJ_OK);
}

static void test_check_ts_limit_of_lambda(void)
{
    /* lambda' = -lambda + ... has rate 1: Euler needs Ts < 2. Slow gains so nothing else fails first. */
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    p.c1 = p.c2 = p.c3 = p.c4 = p.c5 = 0.5F;
    p.sigma2 = p.sigma4 = p.sigma5 = 0.5F;
    p.omega = 0.5F;
    p.lpf_omega = 0.5F;
    check_field(&p, 2.0F, &unit_gains, FJ_ERR_RANGE, "Ts");
    check_field(&p, 2.5F, &unit_gains, FJ_ERR_RANGE, "Ts");
    FJ_CHECK(fj_controller_check(&p, 1.9F, &unit_gains, NULL) == FJ_OK);
}

static void test_check_scaled_bound_must_be_a_float(void)
{
    /* With scaling, v_max = u_N g2 g4 g5 must be a positive finite float. */
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    const fj_chain_gains_t huge = {1.0e20F, 1.0e20F, 1.0e10F};       /* 10 * 1e50 = inf */
    const fj_chain_gains_t tiny = {1.0e-20F, 1.0e-20F, 1.0e-20F};    /* 1e-59 -> 0 */
    FJ_CHECK(fj_controller_check(&p, 0.001F, &huge, NULL) == FJ_OK); /* unused without scaling */
    FJ_CHECK(fj_controller_check(&p, 0.001F, &tiny, NULL) == FJ_OK);
    p.scaling = true;
    check_field(&p, 0.001F, &huge, FJ_ERR_RANGE, "g5");
    check_field(&p, 0.001F, &tiny, FJ_ERR_RANGE, "g5");
    FJ_CHECK(fj_controller_check(&p, 0.001F, &paper_gains, NULL) == FJ_OK);
}

static void test_null_pointers(void)
{
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    fj_controller_t c;
    const char *field = "x";
    FJ_CHECK(fj_controller_check(NULL, 0.001F, &unit_gains, &field) == FJ_ERR_NULL);
    FJ_CHECK(field == NULL);
    FJ_CHECK(fj_controller_check(&p, 0.001F, NULL, &field) == FJ_ERR_NULL);
    FJ_CHECK(fj_controller_init(NULL, &p, 0.001F, &unit_gains) == FJ_ERR_NULL);
    FJ_CHECK(fj_controller_init(&c, NULL, 0.001F, &unit_gains) == FJ_ERR_NULL);
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, NULL) == FJ_ERR_NULL);
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    const float x[5] = {0.0F, 0.0F, 0.0F, 0.0F, 0.0F};
    float u = 1.0F;
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, NULL) == FJ_ERR_NULL);
    FJ_CHECK(fj_controller_step(NULL, 0.0F, 0.0F, x, &u) == FJ_ERR_NULL);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    u = 1.0F;
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, NULL, &u) == FJ_ERR_NULL);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    FJ_CHECK(c.steps == 0U);
}

static void test_not_ready(void)
{
    fj_controller_t c;
    memset(&c, 0, sizeof c); /* never initialised */
    const float x[5] = {1.0F, 0.0F, 0.0F, 0.0F, 0.0F};
    float u = 3.0F;
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, &u) == FJ_ERR_NOT_READY);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    /* A failed init after a good one also leaves it not ready. */
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, &u) == FJ_OK);
    p.c1 = -1.0F;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_ERR_RANGE);
    u = 3.0F;
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, &u) == FJ_ERR_NOT_READY);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
}

/* ---------------------------------------------------------------------------------------------- */
/* Hand-computed steps. c = (2, 3, 4, 5, 6), u_N = 100, FLS off, Euler, Ts = 1 ms,
 * y_r = 0.5, y_r' = 0.25, x = (0.6, 0.1, 0.2, -0.3, 0.05). At the first step every command filter
 * starts at its input (x_{i+1,c} = alpha_i, x'_{i+1,c} = 0), the LPFs at 0, and r = lambda = 0:
 *   lam1 = 0.6 - 0.5 = 0.1                  v1 = 0.1
 *   alpha1 = -2 (0.1) + 0.25 = 0.05          x2c = 0.05
 *   lam2 = 0.1 - 0.05 = 0.05                 v2 = 0.05
 *   alpha2 = -3 (0.05) - 0.05/2 - 0.1 + 0 = -0.275
 *   lam3 = 0.2 + 0.275 = 0.475               v3 = 0.475
 *   alpha3 = -4 (0.475) - 0.05 + 0 = -1.95
 *   lam4 = -0.3 + 1.95 = 1.65                v4 = 1.65
 *   alpha4 = -5 (1.65) - 0.475 - 1.65/2 + 0 = -9.55
 *   lam5 = 0.05 + 9.55 - 0 = 9.6             v5 = 9.6
 *   v = -6 (9.6) - 1.65 - 9.6 - 0 + 0 = -68.85,   w = v (|v| < 100),   u = -68.85 V.
 * Then lambda_1 = Ts (tau(v) - v) = 1e-3 (100 tanh(-0.6885) + 68.85) = 0.00914824902, r stays 0
 * (x_{i+1,c} - alpha_i = 0). Tolerances: the inputs are float (0.6F = 0.6 + 2.4e-8, ...), and the
 * law multiplies them by up to ~1500 on the way to v, so v is within ~4e-5 of the decimal value. */

#define HAND_TOL 2e-6

static void test_first_step_by_hand(void)
{
    fj_controller_params_t p;
    hand_params(&p);
    fj_controller_t c;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    FJ_CHECK(c.ready);
    float u = 0.0F;
    FJ_CHECK(fj_controller_step(&c, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
    const fj_controller_signals_t *s = &c.sig;
    for (int i = 0; i < 5; i++) {
        FJ_CHECK_NEAR(s->z[i], hand_x[i], 0.0);
        FJ_CHECK(is_zero(s->r[i]));
    }
    const double lam[5] = {0.1, 0.05, 0.475, 1.65, 9.6};
    const double alpha[4] = {0.05, -0.275, -1.95, -9.55};
    for (int i = 0; i < 5; i++) {
        FJ_CHECK_NEAR(s->lam[i], lam[i], HAND_TOL * 10.0);
        FJ_CHECK_NEAR(s->ve[i], lam[i], HAND_TOL * 10.0);
    }
    for (int i = 0; i < 4; i++) {
        FJ_CHECK_NEAR(s->alpha[i], alpha[i], HAND_TOL * 10.0);
        FJ_CHECK_NEAR(s->xc[i], alpha[i], HAND_TOL * 10.0);
        FJ_CHECK_NEAR(s->xc_dot[i], 0.0, 0.0);
    }
    FJ_CHECK_NEAR(s->lambda, 0.0, 0.0);
    FJ_CHECK_NEAR(s->x3f, 0.0, 0.0);
    FJ_CHECK_NEAR(s->x5f, 0.0, 0.0);
    FJ_CHECK_NEAR(s->uf, 0.0, 0.0);
    for (int j = 0; j < 3; j++) {
        FJ_CHECK_NEAR(s->theta_norm[j], 0.0, 0.0);
    }
    FJ_CHECK_NEAR(s->v, -68.85, 1e-4);
    FJ_CHECK_NEAR(s->w, -68.85, 1e-4);
    FJ_CHECK_NEAR(u, -68.85, 1e-4);
    FJ_CHECK(c.steps == 1U);
    /* States after the step. */
    FJ_CHECK_NEAR(c.lambda, 0.00914824902, 5e-8);
    for (int i = 0; i < 5; i++) {
        FJ_CHECK_NEAR(c.r[i], 0.0, 1e-9);
    }

    /* Step 2, same inputs. Euler command filters that started at their input stay there
     * (k1 = alpha, k2 = 0), so every x_{i+1,c} = alpha_i and x'_{i+1,c} = 0 again and all alphas
     * repeat; only lambda enters: lam5 = 9.6 - lambda_1, v5 = lam5 and
     * v = -(c5 + 1) lam5 - v4 - lambda_1 = -68.85 + c5 lambda_1 = -68.7951105. */
    FJ_CHECK(fj_controller_step(&c, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
    FJ_CHECK_NEAR(s->lambda, 0.00914824902, 5e-8);
    FJ_CHECK_NEAR(s->lam[4], 9.6 - 0.00914824902, 1e-5);
    for (int i = 0; i < 4; i++) {
        FJ_CHECK_NEAR(s->xc[i], alpha[i], HAND_TOL * 10.0);
        FJ_CHECK_NEAR(s->xc_dot[i], 0.0, 1e-4);
    }
    FJ_CHECK_NEAR(u, -68.85 + 6.0 * 0.00914824902, 1e-4);
    /* lambda_2 = lambda_1 + Ts (-lambda_1 + tau(v_2) - v_2). */
    const double v2 = -68.85 + 6.0 * 0.00914824902;
    const double lambda2 = 0.00914824902 + 0.001 * (-0.00914824902 + 100.0 * tanh(v2 / 100.0) - v2);
    FJ_CHECK_NEAR(c.lambda, lambda2, 1e-7);

    /* Step 3: y_r' jumps by 0.5, so alpha1 = 0.55 while the command filter still holds 0.05 (it
     * sees a new input one sample late): r1' = -c1 r1 + r2 + (x2c - alpha1) = 0.05 - 0.55, and
     * r1 = Ts (-0.5) = -5e-4 appears at step 4. alpha2 is unchanged (lam2, v1 and x2c' are), so
     * r2..r5 stay 0. */
    FJ_CHECK(fj_controller_step(&c, 0.5F, 0.75F, hand_x, &u) == FJ_OK);
    FJ_CHECK_NEAR(s->alpha[0], 0.55, 1e-6);
    FJ_CHECK_NEAR(s->xc[0], 0.05, 1e-6);
    FJ_CHECK_NEAR(c.r[0], -5.0e-4, 1e-9);
    for (int i = 1; i < 5; i++) {
        FJ_CHECK_NEAR(c.r[i], 0.0, 1e-9);
    }
    FJ_CHECK(fj_controller_step(&c, 0.5F, 0.75F, hand_x, &u) == FJ_OK);
    FJ_CHECK_NEAR(s->r[0], -5.0e-4, 1e-9);
    FJ_CHECK_NEAR(s->ve[0], 0.1 + 5.0e-4, 1e-6); /* v1 = lam1 - r1 */
}

/* Textbook basis (12), product of Gaussians with centres -2..2, in double. */
static void textbook_basis(const double *z, int n, double phi[5])
{
    double total = 0.0;
    for (int l = 0; l < 5; l++) {
        double prod = 1.0;
        for (int i = 0; i < n; i++) {
            prod *= exp(-(z[i] - (double)(l - 2)) * (z[i] - (double)(l - 2)) / 2.0);
        }
        phi[l] = prod;
        total += prod;
    }
    for (int l = 0; l < 5; l++) {
        phi[l] /= total;
    }
}

static double norm5(const double a[5])
{
    double s = 0.0;
    for (int l = 0; l < 5; l++) {
        s += a[l] * a[l];
    }
    return sqrt(s);
}

static void test_first_step_with_fls(void)
{
    /* theta starts at 0, so the first step's output is that of the FLS-off law; the adaptive laws
     * then give theta_j = Ts eta_j v_j phi_j, i.e. |theta_j| = Ts eta_j |v_j| |phi_j|, with
     * phi2 = basis(z1, z2, x3f = 0), phi4 = basis(z1..z4, x5f = 0), phi5 = basis(z1..z5, uf = 0). */
    fj_controller_params_t p;
    hand_params(&p);
    p.fls = true;
    p.eta4 = 3.0F; /* distinct adaptation gains: eta = (2, 3, 0.5) */
    p.eta5 = 0.5F;
    fj_controller_t c;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    float u = 0.0F;
    FJ_CHECK(fj_controller_step(&c, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
    FJ_CHECK_NEAR(u, -68.85, 1e-4);
    const double z2[3] = {0.6, 0.1, 0.0};
    const double z4[5] = {0.6, 0.1, 0.2, -0.3, 0.0};
    const double z5[6] = {0.6, 0.1, 0.2, -0.3, 0.05, 0.0};
    double phi[5];
    textbook_basis(z2, 3, phi);
    const double n2 = 0.001 * 2.0 * 0.05 * norm5(phi);
    textbook_basis(z4, 5, phi);
    const double n4 = 0.001 * 3.0 * 1.65 * norm5(phi);
    textbook_basis(z5, 6, phi);
    const double n5 = 0.001 * 0.5 * 9.6 * norm5(phi);
    FJ_CHECK_NEAR(fj_fuzzy_norm(c.theta2), n2, 1e-6 * n2);
    FJ_CHECK_NEAR(fj_fuzzy_norm(c.theta4), n4, 1e-5 * n4);
    FJ_CHECK_NEAR(fj_fuzzy_norm(c.theta5), n5, 1e-5 * n5);
    /* Signs: theta_j' = eta v_j phi_j with v_j > 0 and phi > 0: every weight positive. */
    for (size_t l = 0U; l < FJ_FLS_RULES; l++) {
        FJ_CHECK(c.theta2[l] > 0.0F);
        FJ_CHECK(c.theta5[l] > 0.0F);
    }
    /* The norms reported at step 2 are those used in it. */
    FJ_CHECK(fj_controller_step(&c, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
    FJ_CHECK_NEAR(c.sig.theta_norm[0], n2, 1e-6 * n2);
    FJ_CHECK_NEAR(c.sig.theta_norm[1], n4, 1e-5 * n4);
    FJ_CHECK_NEAR(c.sig.theta_norm[2], n5, 1e-5 * n5);
}

static void test_sigma_modification(void)
{
    /* theta_j(k+1) = theta_j(k) + Ts (eta_j v_j phi_j - sigma_j theta_j(k)). Two controllers that
     * differ only in sigma have the same theta after step 1 (theta(0) = 0) and the same v_j, phi_j at
     * step 2 (they use theta(1)), so after step 2
     *     theta_B - theta_A = Ts (sigma_A - sigma_B) theta(1)   for each of j = 2, 4, 5. */
    fj_controller_params_t p;
    hand_params(&p);
    p.fls = true;
    fj_controller_t a;
    fj_controller_t b;
    FJ_CHECK(fj_controller_init(&a, &p, 0.001F, &unit_gains) == FJ_OK);
    p.sigma2 = 10.0F;
    p.sigma4 = 20.0F;
    p.sigma5 = 40.0F;
    FJ_CHECK(fj_controller_init(&b, &p, 0.001F, &unit_gains) == FJ_OK);
    float u = 0.0F;
    FJ_CHECK(fj_controller_step(&a, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
    FJ_CHECK(fj_controller_step(&b, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
    float t2[FJ_FLS_RULES];
    float t4[FJ_FLS_RULES];
    float t5[FJ_FLS_RULES];
    memcpy(t2, a.theta2, sizeof t2);
    memcpy(t4, a.theta4, sizeof t4);
    memcpy(t5, a.theta5, sizeof t5);
    FJ_CHECK(same_bytes(a.theta5, b.theta5, sizeof t5));
    FJ_CHECK(fj_controller_step(&a, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
    FJ_CHECK(fj_controller_step(&b, 0.5F, 0.25F, hand_x, &u) == FJ_OK);
    for (size_t l = 0U; l < FJ_FLS_RULES; l++) {
        FJ_CHECK_NEAR((double)b.theta2[l] - (double)a.theta2[l], 0.001 * 40.0 * (double)t2[l],
                      1e-6 * fabs((double)t2[l]) + 1e-12);
        FJ_CHECK_NEAR((double)b.theta4[l] - (double)a.theta4[l], 0.001 * 30.0 * (double)t4[l],
                      1e-6 * fabs((double)t4[l]) + 1e-12);
        FJ_CHECK_NEAR((double)b.theta5[l] - (double)a.theta5[l], 0.001 * 10.0 * (double)t5[l],
                      1e-6 * fabs((double)t5[l]) + 1e-12);
    }
}

/* ---------------------------------------------------------------------------------------------- */

/* Deterministic pseudo-random numbers in [-1, 1). */
static uint32_t lcg_state = 12345U;
static float rnd(void)
{
    lcg_state = lcg_state * 1664525U + 1013904223U;
    return (float)(lcg_state >> 8) / 8388608.0F - 1.0F;
}

/* |a - b| small relative to the magnitude of the terms that made b. */
static bool near_rel(double a, double b, double scale) { return fabs(a - b) <= 1e-5 * scale + 1e-12; }

static void test_filtered_fls_inputs(void)
{
    /* x3f = LPF(z3), x5f = LPF(z5), uf = LPF(w_{k-1}) (docs/controller.md), Butterworth at
     * lpf_omega, LPFs starting at rest. With ZOH the filter is exact for inputs held over each
     * sample, so for constant z3, z5 the outputs are the continuous step response y(t) of
     * w^2/(s^2 + sqrt2 w s + w^2) at t = k Ts, and uf - fed 0 at k = 0, then the constant saturated
     * w - is w y((k - 1) Ts): one sample late. The LPFs run only for the paper's FLS: adaptation
     * at a negligible rate keeps theta (and so the law) at 0. With the FLS off they stay at 0. */
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    p.discretisation = (uint32_t)FJ_DISC_ZOH;
    p.lpf_omega = 20.0F;
    p.u_N = 2.0F;
    p.fls = false;
    fj_controller_t c;
    const float x[5] = {0.0F, 0.0F, 0.5F, 0.0F, 0.25F};
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    for (int k = 0; k < 3; k++) {
        float u = 0.0F;
        FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, &u) == FJ_OK);
        FJ_CHECK_NEAR(c.sig.x3f, 0.0, 0.0);
        FJ_CHECK_NEAR(c.sig.x5f, 0.0, 0.0);
        FJ_CHECK_NEAR(c.sig.uf, 0.0, 0.0);
    }
    p.fls = true;
    p.eta2 = 1e-20F;
    p.eta4 = 1e-20F;
    p.eta5 = 1e-20F;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    const double w = 20.0;
    const double zs = 1.0 / sqrt(2.0);
    const double wd = w * sqrt(1.0 - zs * zs);
    bool ok3 = true;
    bool ok5 = true;
    bool oku = true;
    bool w_const = true;
    for (int k = 0; k < 400; k++) {
        float u = 0.0F;
        FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, &u) == FJ_OK);
        const double t = 0.001 * (double)k;
        const double y = 1.0 - exp(-zs * w * t) * (cos(wd * t) + zs * w / wd * sin(wd * t));
        const double t1 = 0.001 * (double)(k - 1);
        const double y1 = (k == 0) ? 0.0 : 1.0 - exp(-zs * w * t1) * (cos(wd * t1) + zs * w / wd * sin(wd * t1));
        ok3 = ok3 && (fabs((double)c.sig.x3f - 0.5 * y) <= 1e-5);
        ok5 = ok5 && (fabs((double)c.sig.x5f - 0.25 * y) <= 1e-5);
        oku = oku && (fabs((double)c.sig.uf - (-2.0) * y1) <= 4e-5);
        w_const = w_const && (fabs((double)c.sig.w + 2.0) <= 0.0); /* v stays deeply negative */
    }
    FJ_CHECK(w_const);
    FJ_CHECK(ok3);
    FJ_CHECK(ok5);
    FJ_CHECK(oku);
}

static void test_state_updates_follow_docs(void)
{
    /* Over a run with varied inputs, every state moves by forward Euler with the derivatives of
     * docs/controller.md evaluated on this step's reported signals:
     *   r_i' = -c_i r_i + r_{i+1} + (x_{i+1,c} - alpha_i),  lambda' = -lambda + tau(v) - v,
     *   theta_j' = eta_j v_j phi_j - sigma_j theta_j,
     * with phi_j the textbook product-of-Gaussians basis (in double) of the documented inputs
     * (z1, z2, x3f), (z1..z4, x5f), (z1..z5, uf). Distinct gains so that no two are confused. */
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    p.c1 = 30.0F;
    p.c2 = 13.0F;
    p.c3 = 20.0F;
    p.c4 = 10.0F;
    p.c5 = 7.0F;
    p.eta2 = 2.0F;
    p.eta4 = 3.0F;
    p.eta5 = 0.5F;
    p.sigma2 = 50.0F;
    p.sigma4 = 20.0F;
    p.sigma5 = 35.0F;
    p.lpf_omega = 30.0F;
    p.u_N = 2.0F;
    const double cg[5] = {30.0, 13.0, 20.0, 10.0, 7.0};
    const double Ts = 0.001;
    for (uint32_t d = 0U; d <= 2U; d++) {
        p.discretisation = d;
        fj_controller_t c;
        FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
        bool r_ok = true;
        bool lambda_ok = true;
        bool theta_ok = true;
        bool law_ok = true;
        bool r_moved[4] = {false, false, false, false};
        for (int k = 0; k < 400; k++) {
            const float t = 0.001F * (float)k;
            const float x[5] = {0.01F * rnd() + 0.3F * sinf(2.0F * t), 0.1F * rnd(), 0.2F * rnd(), 0.2F * rnd(),
                                0.3F * rnd()};
            float th_before[3][FJ_FLS_RULES];
            memcpy(th_before[0], c.theta2, sizeof th_before[0]);
            memcpy(th_before[1], c.theta4, sizeof th_before[1]);
            memcpy(th_before[2], c.theta5, sizeof th_before[2]);
            float u = 0.0F;
            const float y_r = 0.3F * sinf(t);
            const float y_r_dot = 0.6F * cosf(2.0F * t);
            FJ_CHECK(fj_controller_step(&c, y_r, y_r_dot, x, &u) == FJ_OK);
            const fj_controller_signals_t *s = &c.sig;
            for (int i = 0; i < 4; i++) {
                const double ri = (double)s->r[i];
                const double d_r = -cg[i] * ri + (double)s->r[i + 1] + ((double)s->xc[i] - (double)s->alpha[i]);
                const double scale = fabs(ri) + Ts * (cg[i] * fabs(ri) + fabs((double)s->r[i + 1]) +
                                                      fabs((double)s->xc[i]) + fabs((double)s->alpha[i]));
                r_ok = r_ok && (fabs((double)c.r[i] - (ri + Ts * d_r)) <= 1e-6 * scale + 1e-15);
                r_moved[i] = r_moved[i] || (fabs((double)c.r[i]) > 1e-9);
            }
            const double v = (double)s->v;
            const double vm = 2.0;
            const double lam = (double)s->lambda;
            const double lam_next = lam + Ts * (-lam + vm * tanh(v / vm) - v);
            lambda_ok = lambda_ok && (fabs((double)c.lambda - lam_next) <= 1e-6 * (fabs(lam) + Ts * fabs(v)) + 1e-12);
            const double in2[3] = {(double)s->z[0], (double)s->z[1], (double)s->x3f};
            const double in4[5] = {(double)s->z[0], (double)s->z[1], (double)s->z[2], (double)s->z[3], (double)s->x5f};
            const double in5[6] = {(double)s->z[0], (double)s->z[1], (double)s->z[2],
                                   (double)s->z[3], (double)s->z[4], (double)s->uf};
            double phi[3][5];
            textbook_basis(in2, 3, phi[0]);
            textbook_basis(in4, 5, phi[1]);
            textbook_basis(in5, 6, phi[2]);
            const double eta[3] = {2.0, 3.0, 0.5};
            const double sigma[3] = {50.0, 20.0, 35.0};
            const double vj[3] = {(double)s->ve[1], (double)s->ve[3], (double)s->ve[4]};
            const float *after[3] = {c.theta2, c.theta4, c.theta5};
            /* The law itself, with theta(k) (the weights used in this step): */
            double fls[3] = {0.0, 0.0, 0.0};
            for (int j = 0; j < 3; j++) {
                for (int l = 0; l < 5; l++) {
                    fls[j] += (double)th_before[j][l] * phi[j][l];
                }
            }
            double lamd[5];
            double ved[5];
            double al[4];
            double xc[4];
            double xcd[4];
            for (int i = 0; i < 5; i++) {
                lamd[i] = (double)s->lam[i];
                ved[i] = (double)s->ve[i];
                law_ok = law_ok &&
                         near_rel(ved[i], lamd[i] - (double)s->r[i], fabs(lamd[i]) + fabs((double)s->r[i])); /* (17) */
                law_ok = law_ok && near_rel((double)s->z[i], (double)x[i], fabs((double)x[i]));
            }
            for (int i = 0; i < 4; i++) {
                al[i] = (double)s->alpha[i];
                xc[i] = (double)s->xc[i];
                xcd[i] = (double)s->xc_dot[i];
            }
            const double *L = lamd;
            /* (16) */
            law_ok = law_ok && near_rel(L[0], (double)x[0] - (double)y_r, fabs((double)x[0]) + fabs((double)y_r));
            for (int i = 1; i < 4; i++) {
                law_ok = law_ok && near_rel(L[i], (double)s->z[i] - xc[i - 1], fabs((double)s->z[i]) + fabs(xc[i - 1]));
            }
            law_ok = law_ok &&
                     near_rel(L[4], (double)s->z[4] - xc[3] - lam, fabs((double)s->z[4]) + fabs(xc[3]) + fabs(lam));
            /* (23), (31), (38), (46), (55) */
            const double a1 = -cg[0] * L[0] + (double)y_r_dot;
            const double a2 = -cg[1] * L[1] - fls[0] - 0.5 * ved[1] - ved[0] + xcd[0];
            const double a3 = -cg[2] * L[2] - ved[1] + xcd[1];
            const double a4 = -cg[3] * L[3] - ved[2] - 0.5 * ved[3] - fls[1] + xcd[2];
            const double vv = -cg[4] * L[4] - ved[3] - fls[2] - ved[4] - lam + xcd[3];
            law_ok = law_ok && near_rel(al[0], a1, cg[0] * fabs(L[0]) + fabs((double)y_r_dot));
            law_ok = law_ok && near_rel(al[1], a2,
                                        cg[1] * fabs(L[1]) + fabs(fls[0]) + fabs(ved[1]) + fabs(ved[0]) + fabs(xcd[0]));
            law_ok = law_ok && near_rel(al[2], a3, cg[2] * fabs(L[2]) + fabs(ved[1]) + fabs(xcd[1]));
            law_ok = law_ok && near_rel(al[3], a4,
                                        cg[3] * fabs(L[3]) + fabs(ved[2]) + fabs(ved[3]) + fabs(fls[1]) + fabs(xcd[2]));
            law_ok = law_ok && near_rel(v, vv,
                                        cg[4] * fabs(L[4]) + fabs(ved[3]) + fabs(fls[2]) + fabs(ved[4]) + fabs(lam) +
                                            fabs(xcd[3]));
            /* (5): w = sat(v), u = w (no scaling). */
            law_ok =
                law_ok && near_rel((double)s->w, fmin(fmax(v, -vm), vm), vm) && near_rel((double)u, (double)s->w, vm);
            for (int j = 0; j < 3; j++) {
                for (int l = 0; l < 5; l++) {
                    const double th = (double)th_before[j][l];
                    const double want = th + Ts * (eta[j] * vj[j] * phi[j][l] - sigma[j] * th);
                    const double tol = 1e-5 * (fabs(th) + Ts * eta[j] * fabs(vj[j])) + 1e-15;
                    theta_ok = theta_ok && (fabs((double)after[j][l] - want) <= tol);
                }
            }
        }
        FJ_CHECK(r_ok);
        FJ_CHECK(lambda_ok);
        FJ_CHECK(theta_ok);
        FJ_CHECK(law_ok);
        for (int i = 0; i < 4; i++) {
            FJ_CHECK(r_moved[i]); /* each r_i was exercised */
        }
    }
}

static void test_r5_stays_zero(void)
{
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    for (uint32_t d = 0U; d <= 2U; d++) {
        p.discretisation = d;
        fj_controller_t c;
        FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
        bool r5_zero = true;
        bool others_moved = false;
        for (int k = 0; k < 500; k++) {
            const float t = 0.001F * (float)k;
            const float x[5] = {sinf(3.0F * t), 0.5F * rnd(), rnd(), rnd(), 2.0F * rnd()};
            float u = 0.0F;
            FJ_CHECK(fj_controller_step(&c, sinf(t - 1.0F), cosf(t - 1.0F), x, &u) == FJ_OK);
            r5_zero = r5_zero && is_zero(c.sig.r[4]) && is_zero(c.r[4]);
            others_moved = others_moved || !is_zero(c.r[0]);
        }
        FJ_CHECK(r5_zero);
        FJ_CHECK(others_moved); /* the test would be vacuous otherwise */
    }
}

static void test_saturation(void)
{
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    fj_controller_t c;
    /* |u| <= u_N always, over random states, with and without scaling. */
    const bool scaled[2] = {false, true};
    for (int m = 0; m < 2; m++) {
        p.scaling = scaled[m];
        FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &paper_gains) == FJ_OK);
        bool bounded = true;
        bool hit = false;
        for (int k = 0; k < 2000; k++) {
            const float x[5] = {2.0F * rnd(), 5.0F * rnd(), 2.0F * rnd(), 5.0F * rnd(), 10.0F * rnd()};
            float u = 0.0F;
            FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, &u) == FJ_OK);
            bounded = bounded && (fabsf(u) <= 10.0F) && (fabsf(c.sig.w) <= c.v_max);
            hit = hit || (fabsf(u) >= 10.0F);
        }
        FJ_CHECK(bounded);
        FJ_CHECK(hit);
    }
    /* A large error drives u to exactly -u_N (x1 above y_r) or +u_N (below). */
    p.scaling = false;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    const float above[5] = {1.0F, 0.0F, 0.0F, 0.0F, 0.0F};
    float u = 0.0F;
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, above, &u) == FJ_OK);
    FJ_CHECK_NEAR(u, -10.0, 0.0);
    FJ_CHECK(c.sig.v < -10.0F);
    FJ_CHECK_NEAR(c.sig.w, -10.0, 0.0);
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    const float below[5] = {-1.0F, 0.0F, 0.0F, 0.0F, 0.0F};
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, below, &u) == FJ_OK);
    FJ_CHECK_NEAR(u, 10.0, 0.0);
    /* Another bound: u_N = 24 V. */
    p.u_N = 24.0F;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, below, &u) == FJ_OK);
    FJ_CHECK_NEAR(u, 24.0, 0.0);
}

static void test_saturation_bound_with_scaling_is_exact(void)
{
    /* The header promises |u| <= u_N. With scaling, u = sat(v)/G = (u_N G)/G, which in float is not
     * always <= u_N: with G = 0.97 and u_N = 10, (10 * 0.97) / 0.97 rounds to 10.000001. Both signs.
     * (Regression: the voltage was not clamped after the division.) */
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    p.scaling = true;
    const fj_chain_gains_t g = {0.97F, 1.0F, 1.0F};
    const float errors[2] = {-1.0F, 1.0F};
    for (int i = 0; i < 2; i++) {
        fj_controller_t c;
        FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &g) == FJ_OK);
        const float x[5] = {errors[i], 0.0F, 0.0F, 0.0F, 0.0F};
        float u = 0.0F;
        FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, &u) == FJ_OK);
        FJ_CHECK_NEAR(u, -10.0 * (double)errors[i], 1e-5);
        FJ_CHECK(fabsf(u) <= p.u_N);
    }
}

static void test_lambda_reduces_v_under_saturation(void)
{
    /* FLS off, constant input with a large error: every command filter sits at its input and r = 0,
     * so the only state that moves is lambda. With lambda on, lam5 and v5 both drop by lambda and
     * the law (55) gives v_on = v_off + c5 lambda exactly. Under negative saturation tau(v) - v > 0,
     * so lambda grows positive and |v| shrinks; at the fixed point lambda = tau(v) - v = -v_max - v
     * (tanh = -1), hence v = (v_off - c5 v_max) / (1 + c5). */
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    p.fls = false;
    fj_controller_t on;
    fj_controller_t off;
    FJ_CHECK(fj_controller_init(&on, &p, 0.001F, &unit_gains) == FJ_OK);
    p.lambda_comp = false;
    FJ_CHECK(fj_controller_init(&off, &p, 0.001F, &unit_gains) == FJ_OK);
    const float x[5] = {0.05F, 0.0F, 0.0F, 0.0F, 0.0F};
    bool relation = true;
    bool smaller = true;
    bool lambda_positive = true;
    bool off_zero = true;
    float u_on = 0.0F;
    float u_off = 0.0F;
    for (int k = 0; k < 3000; k++) {
        FJ_CHECK(fj_controller_step(&on, 0.0F, 0.0F, x, &u_on) == FJ_OK);
        FJ_CHECK(fj_controller_step(&off, 0.0F, 0.0F, x, &u_off) == FJ_OK);
        const double expect = (double)off.sig.v + 10.0 * (double)on.sig.lambda;
        relation = relation && (fabs((double)on.sig.v - expect) <= 1e-6 * fabs(expect));
        if (k > 0) {
            smaller = smaller && (fabsf(on.sig.v) < fabsf(off.sig.v));
            lambda_positive = lambda_positive && (on.sig.lambda > 0.0F);
        }
        off_zero = off_zero && is_zero(off.sig.lambda) && is_zero(off.lambda);
    }
    FJ_CHECK(relation);
    FJ_CHECK(smaller);
    FJ_CHECK(lambda_positive);
    FJ_CHECK(off_zero);
    FJ_CHECK(off.sig.v < -1.0e5F); /* deep saturation throughout */
    FJ_CHECK_NEAR(on.sig.v, ((double)off.sig.v - 100.0) / 11.0, 1e-3 * fabs((double)off.sig.v) / 11.0);
    FJ_CHECK_NEAR(u_on, -10.0, 0.0);
    FJ_CHECK_NEAR(u_off, -10.0, 0.0);
}

static void test_fls_off_keeps_theta_zero(void)
{
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    for (int m = 0; m < 2; m++) {
        p.fls = (m == 1);
        fj_controller_t c;
        FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
        bool zero = true;
        for (int k = 0; k < 300; k++) {
            const float x[5] = {0.2F * rnd(), rnd(), rnd(), rnd(), rnd()};
            float u = 0.0F;
            FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, &u) == FJ_OK);
            for (int j = 0; j < 3; j++) {
                zero = zero && is_zero(c.sig.theta_norm[j]);
            }
            for (size_t l = 0U; l < FJ_FLS_RULES; l++) {
                zero = zero && is_zero(c.theta2[l]) && is_zero(c.theta4[l]) && is_zero(c.theta5[l]);
            }
        }
        FJ_CHECK(zero == !p.fls); /* off: all zero; on: the weights do adapt */
    }
}

static void test_scaling(void)
{
    /* z = (x1, x2, g2 x3, g2 x4, g2 g4 x5), v_max = u_N G, u = sat(v) / G, G = 6.25e-4. */
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    p.scaling = true;
    fj_controller_t c;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &paper_gains) == FJ_OK);
    FJ_CHECK_NEAR(c.G, 6.25e-4, 1e-10);
    FJ_CHECK_NEAR(c.v_max, 6.25e-3, 1e-9);
    const float x[5] = {0.3F, -0.2F, 0.4F, 1.0F, 2.0F};
    float u = 0.0F;
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, &u) == FJ_OK);
    FJ_CHECK_NEAR(c.sig.z[0], 0.3, 1e-7);
    FJ_CHECK_NEAR(c.sig.z[1], -0.2, 1e-7);
    FJ_CHECK_NEAR(c.sig.z[2], 0.3, 1e-7);
    FJ_CHECK_NEAR(c.sig.z[3], 0.75, 1e-7);
    FJ_CHECK_NEAR(c.sig.z[4], 0.375, 1e-7);
    FJ_CHECK_NEAR(u, -10.0, 1e-5); /* far outside v_max: the full negative voltage */
    FJ_CHECK_NEAR(c.sig.w, -6.25e-3, 1e-9);
    /* Without scaling the gains are ignored: z = x. */
    p.scaling = false;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &paper_gains) == FJ_OK);
    FJ_CHECK_NEAR(c.G, 1.0, 0.0);
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x, &u) == FJ_OK);
    for (int i = 0; i < 5; i++) {
        FJ_CHECK_NEAR(c.sig.z[i], x[i], 0.0);
    }
}

static void test_scaling_equivalence(void)
{
    /* The law runs on z: a scaled controller fed x3/g2, x4/g2, x5/(g2 g4) with u_N / G sees the same
     * z as an unscaled one fed x with u_N, so it computes the same v and w, and applies u / G. */
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    fj_controller_t a;
    fj_controller_t b;
    FJ_CHECK(fj_controller_init(&a, &p, 0.001F, &unit_gains) == FJ_OK);
    const float G = 0.75F * 0.25F * (1.0F / 300.0F);
    p.scaling = true;
    p.u_N = 10.0F / G;
    FJ_CHECK(fj_controller_init(&b, &p, 0.001F, &paper_gains) == FJ_OK);
    bool same_v = true;
    bool same_u = true;
    for (int k = 0; k < 400; k++) {
        const float t = 0.001F * (float)k;
        const float xa[5] = {0.01F * sinf(5.0F * t), 0.02F * cosf(3.0F * t), 0.01F * sinf(t), 0.02F, 0.03F * cosf(t)};
        const float xb[5] = {xa[0], xa[1], xa[2] / 0.75F, xa[3] / 0.75F, xa[4] / (0.75F * 0.25F)};
        float ua = 0.0F;
        float ub = 0.0F;
        FJ_CHECK(fj_controller_step(&a, 0.0F, 0.0F, xa, &ua) == FJ_OK);
        FJ_CHECK(fj_controller_step(&b, 0.0F, 0.0F, xb, &ub) == FJ_OK);
        same_v = same_v && (fabs((double)a.sig.v - (double)b.sig.v) <= 1e-4 * (1.0 + fabs((double)a.sig.v)));
        same_u = same_u && (fabs((double)ua / (double)G - (double)ub) <= 1e-4 * (1.0 + fabs((double)ub)));
    }
    FJ_CHECK(same_v);
    FJ_CHECK(same_u);
}

/* ---------------------------------------------------------------------------------------------- */

static void run_good(fj_controller_t *c, int k0, int n, float *u_last)
{
    for (int k = k0; k < k0 + n; k++) {
        const float t = 0.001F * (float)k;
        const float x[5] = {0.1F * sinf(t), 0.1F * cosf(t), 0.05F, -0.02F, 0.01F * (float)k};
        FJ_CHECK(fj_controller_step(c, sinf(t - 1.0F), cosf(t - 1.0F), x, u_last) == FJ_OK);
    }
}

static bool same_state(const fj_controller_t *a, const fj_controller_t *b)
{
    return same_bytes(a->r, b->r, sizeof a->r) && same_bytes(a->theta2, b->theta2, sizeof a->theta2) &&
           same_bytes(a->theta4, b->theta4, sizeof a->theta4) && same_bytes(a->theta5, b->theta5, sizeof a->theta5) &&
           same_bytes(&a->lambda, &b->lambda, sizeof a->lambda) &&
           same_bytes(&a->w_prev, &b->w_prev, sizeof a->w_prev) && same_bytes(a->cf, b->cf, sizeof a->cf) &&
           same_bytes(&a->sig, &b->sig, sizeof a->sig) && (a->steps == b->steps);
}

static void test_non_finite_inputs(void)
{
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    const float bad[3] = {NAN, INFINITY, -INFINITY};
    for (int pos = 0; pos < 7; pos++) {
        for (int b = 0; b < 3; b++) {
            fj_controller_t c;
            fj_controller_t fresh;
            FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
            FJ_CHECK(fj_controller_init(&fresh, &p, 0.001F, &unit_gains) == FJ_OK);
            float u = 0.0F;
            float uf = 0.0F;
            run_good(&c, 0, 20, &u);
            run_good(&fresh, 0, 20, &uf);
            fj_controller_t before;
            memcpy(&before, &c, sizeof c);
            float in[7] = {0.1F, 0.2F, 0.0F, 0.0F, 0.0F, 0.0F, 0.0F}; /* y_r, y_r', x1..x5 */
            in[pos] = bad[b];
            u = 42.0F;
            FJ_CHECK(fj_controller_step(&c, in[0], in[1], &in[2], &u) == FJ_ERR_NOT_FINITE);
            FJ_CHECK_NEAR(u, 0.0, 0.0);
            FJ_CHECK(memcmp(&before, &c, sizeof c) == 0); /* nothing moved */
            /* Good inputs afterwards: exactly as if the bad sample never happened. */
            run_good(&c, 20, 30, &u);
            run_good(&fresh, 20, 30, &uf);
            FJ_CHECK(same_bytes(&u, &uf, sizeof u));
            FJ_CHECK(same_state(&c, &fresh));
        }
    }
}

/* Steps once and checks for FJ_ERR_NUMERIC with u = 0 and an untouched controller. */
static void expect_numeric(fj_controller_t *c, float y_r, float y_r_dot, const float x[5])
{
    fj_controller_t before;
    memcpy(&before, c, sizeof *c);
    float u = 42.0F;
    FJ_CHECK(fj_controller_step(c, y_r, y_r_dot, x, &u) == FJ_ERR_NUMERIC);
    FJ_CHECK_NEAR(u, 0.0, 0.0);
    FJ_CHECK(memcmp(&before, c, sizeof *c) == 0);
}

static void test_numeric_faults(void)
{
    fj_controller_params_t p;
    fj_controller_t c;
    float u = 0.0F;
    const float zero[5] = {0.0F, 0.0F, 0.0F, 0.0F, 0.0F};

    /* v overflows: lam5 = 3e38, v = -(c5 + 1) 3e38 = -inf. */
    fj_controller_params_default(&p);
    p.fls = false;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    const float big5[5] = {0.0F, 0.0F, 0.0F, 0.0F, 3.0e38F};
    expect_numeric(&c, 0.0F, 0.0F, big5);
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, zero, &u) == FJ_OK); /* and it recovers */

    /* r4 overflows while v stays finite. Only x4 is nonzero, c5 = 0.1, FLS off. Step 1, x4 = -2e37:
     * lam4 = v4 = -2e37, alpha4 = -c4 lam4 - v4/2 = 2.1e38 = x5c, lam5 = v5 = -2.1e38 and
     * v = -c5 lam5 - v4 - v5 = 2.51e38 (finite). Step 2, x4 = +2e37: alpha4 = -2.1e38 while the
     * command filter still holds x5c = 2.1e38 (x5c' = 0), so v is again finite but
     * r4' = x5c - alpha4 = 4.2e38 = inf. (A non-finite alpha cannot be used for this: it reaches the
     * command filter as 0 * inf = NaN and makes v NaN, which is the first case.) */
    fj_controller_params_default(&p);
    p.c5 = 0.1F;
    p.fls = false;
    FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
    const float x4_neg[5] = {0.0F, 0.0F, 0.0F, -2.0e37F, 0.0F};
    const float x4_pos[5] = {0.0F, 0.0F, 0.0F, 2.0e37F, 0.0F};
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x4_neg, &u) == FJ_OK);
    FJ_CHECK_NEAR(c.sig.alpha[3], 2.1e38, 1e32);
    FJ_CHECK_NEAR(c.sig.v, 2.51e38, 1e33);
    FJ_CHECK_NEAR(u, 10.0, 0.0);
    expect_numeric(&c, 0.0F, 0.0F, x4_pos);

    /* lambda overflows while v, r and theta are finite: Ts = 1.9 (slow gains so init accepts it),
     * x5 = 1.5e38: v = -(c5 + 1) x5 = -3e38 (finite), lambda = Ts (tau(v) - v) = 1.9 * 3e38 = inf. */
    fj_controller_params_default(&p);
    p.c1 = p.c2 = p.c3 = p.c4 = p.c5 = 1.0F;
    p.sigma2 = p.sigma4 = p.sigma5 = 1.0F;
    p.omega = 0.5F;
    p.lpf_omega = 0.5F;
    p.fls = false;
    FJ_CHECK(fj_controller_init(&c, &p, 1.9F, &unit_gains) == FJ_OK);
    const float x5[5] = {0.0F, 0.0F, 0.0F, 0.0F, 1.5e38F};
    expect_numeric(&c, 0.0F, 0.0F, x5);
    p.lambda_comp = false; /* the same step without lambda is fine: only lambda overflowed */
    FJ_CHECK(fj_controller_init(&c, &p, 1.9F, &unit_gains) == FJ_OK);
    FJ_CHECK(fj_controller_step(&c, 0.0F, 0.0F, x5, &u) == FJ_OK);
    FJ_CHECK_NEAR(u, -10.0, 0.0);

    /* theta_j overflows through a huge adaptation gain (eta_j v_j phi_j = inf); the step's own v
     * uses the old theta = 0 and is finite. One case per approximator. */
    const float err[5] = {1.0F, 0.0F, 0.0F, 0.0F, 0.0F}; /* v2 = 100, v4, v5 larger, all nonzero */
    for (int j = 0; j < 3; j++) {
        fj_controller_params_default(&p);
        if (j == 0) {
            p.eta2 = 3.0e38F;
        } else if (j == 1) {
            p.eta4 = 3.0e38F;
        } else {
            p.eta5 = 3.0e38F;
        }
        FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
        expect_numeric(&c, 0.0F, 0.0F, err);
    }
}

/* ---------------------------------------------------------------------------------------------- */

static void test_closed_loop_integrator_chain(void)
{
    /* A plant in the law's own strict-feedback form with unit gains and no unknown terms:
     * x1' = x2, x2' = x3, x3' = x4, x4' = x5, x5' = u, started on the trajectory y_r = sin(t - 1)
     * (x = (y_r, y_r', y_r'', y_r''', y_r'''') at t = 0) and integrated exactly over each sample for
     * the held u (Taylor polynomial of the chain). Gains c_i = 5, omega = 200, FLS off, u_N = 1000
     * (never reached). With ideal command filters the law makes the lam-dynamics
     * lam' = diag(-c) lam + skew coupling; with real ones the compensated errors v_i -> 0 and the
     * tracking error that remains is r1, driven by the filter lag (about 2 zeta / omega = 9 ms on
     * alpha1 = cos(t - 1), so |r1| ~ 0.009 / c1 = 1.8e-3). (The Section IV gains c1 = c3 = 100 are
     * tuned for the paper's plant and are not meant for this chain at omega = 200.) */
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    p.c1 = p.c2 = p.c3 = p.c4 = p.c5 = 5.0F;
    p.fls = false;
    p.u_N = 1000.0F;
    for (uint32_t d = 0U; d <= 2U; d++) {
        p.discretisation = d;
        fj_controller_t c;
        FJ_CHECK(fj_controller_init(&c, &p, 0.001F, &unit_gains) == FJ_OK);
        double x[5] = {sin(-1.0), cos(-1.0), -sin(-1.0), -cos(-1.0), sin(-1.0)};
        const double T = 0.001;
        double worst_e = 0.0;
        double worst_v1 = 0.0;
        double worst_u = 0.0;
        bool ok = true;
        for (int k = 0; k < 20000; k++) {
            const double t = (double)k * T;
            const float xf[5] = {(float)x[0], (float)x[1], (float)x[2], (float)x[3], (float)x[4]};
            float u = 0.0F;
            ok = ok && (fj_controller_step(&c, (float)sin(t - 1.0), (float)cos(t - 1.0), xf, &u) == FJ_OK);
            if (k >= 10000) {
                worst_e = fmax(worst_e, fabs(x[0] - sin(t - 1.0)));
                worst_v1 = fmax(worst_v1, fabs((double)c.sig.ve[0]));
                worst_u = fmax(worst_u, fabs((double)u));
            }
            const double ud = (double)u;
            double n[5];
            n[0] = x[0] + T * x[1] + T * T / 2.0 * x[2] + T * T * T / 6.0 * x[3] + T * T * T * T / 24.0 * x[4] +
                   T * T * T * T * T / 120.0 * ud;
            n[1] = x[1] + T * x[2] + T * T / 2.0 * x[3] + T * T * T / 6.0 * x[4] + T * T * T * T / 24.0 * ud;
            n[2] = x[2] + T * x[3] + T * T / 2.0 * x[4] + T * T * T / 6.0 * ud;
            n[3] = x[3] + T * x[4] + T * T / 2.0 * ud;
            n[4] = x[4] + T * ud;
            memcpy(x, n, sizeof x);
        }
        FJ_CHECK(ok);
        FJ_CHECK(worst_e < 3.0e-3);
        FJ_CHECK(worst_u < 1000.0); /* never saturated: this is the linear law */
        if (d == (uint32_t)FJ_DISC_EULER) {
            FJ_CHECK(worst_v1 < 0.05 * worst_e); /* the error left is r1, not v1 */
        }
        printf("   discretisation %u: over 10..20 s max |x1 - y_r| = %.2e, max |v1| = %.2e\n", (unsigned)d, worst_e,
               worst_v1);
    }
}

static void test_chain_gains_checked_only_with_scaling(void)
{
    /* fj_config_default: the nominal plant is used only with scaling on, so only then may a
     * degenerate chain gain be rejected. */
    fj_controller_params_t p;
    fj_controller_params_default(&p);
    const fj_chain_gains_t zero_g2 = {0.0F, 1.0F, 1.0F};
    const char *field = NULL;
    p.scaling = false;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &zero_g2, &field) == FJ_OK);
    FJ_CHECK(field == NULL);
    p.scaling = true;
    FJ_CHECK(fj_controller_check(&p, 0.001F, &zero_g2, &field) == FJ_ERR_RANGE);
    FJ_CHECK((field != NULL) && (strcmp(field, "g2") == 0));
}

int main(void)
{
    FJ_RUN(test_defaults_are_section_iv);
    FJ_RUN(test_check_names_each_positive_field);
    FJ_RUN(test_check_zeta_and_discretisation);
    FJ_RUN(test_check_euler_stability_of_each_rate);
    FJ_RUN(test_check_filter_limits);
    FJ_RUN(test_check_ts_limit_of_lambda);
    FJ_RUN(test_check_scaled_bound_must_be_a_float);
    FJ_RUN(test_null_pointers);
    FJ_RUN(test_not_ready);
    FJ_RUN(test_first_step_by_hand);
    FJ_RUN(test_first_step_with_fls);
    FJ_RUN(test_sigma_modification);
    FJ_RUN(test_filtered_fls_inputs);
    FJ_RUN(test_state_updates_follow_docs);
    FJ_RUN(test_r5_stays_zero);
    FJ_RUN(test_saturation);
    FJ_RUN(test_saturation_bound_with_scaling_is_exact);
    FJ_RUN(test_lambda_reduces_v_under_saturation);
    FJ_RUN(test_fls_off_keeps_theta_zero);
    FJ_RUN(test_scaling);
    FJ_RUN(test_scaling_equivalence);
    FJ_RUN(test_non_finite_inputs);
    FJ_RUN(test_numeric_faults);
    FJ_RUN(test_closed_loop_integrator_chain);
    FJ_RUN(test_chain_gains_checked_only_with_scaling);
    return FJ_TEST_END();
}
