/*
 * Black-box tests of fj_filter2 (fj_filter2.h): coefficients of each discretisation against
 * closed forms computed independently here (in double), responses against the exact continuous
 * response, first-call initialisation, and design errors.
 *
 * Continuous system (header): A = [[0, w], [-w, -2 z w]], B = [0, w]^T, k1/a = w^2/(s^2 + 2 z w s + w^2).
 *
 * Unreachable branch (documented here as the task asks): in fj_filter2.c, is_positive()'s
 * "!isfinite(x)" arm — fj_filter2_design() rejects non-finite omega, zeta and T before calling it.
 */
#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "fj_filter2.h"
#include "fj_test.h"

/* Float coefficients computed from O(1) quantities: a few ulps of 1. */
#define COEF_TOL 2.0e-6

typedef struct {
    double m[2][2];
} mat2_t;

static mat2_t mat_mul(mat2_t a, mat2_t b)
{
    mat2_t r;
    for (int i = 0; i < 2; i++) {
        for (int j = 0; j < 2; j++) {
            r.m[i][j] = a.m[i][0] * b.m[0][j] + a.m[i][1] * b.m[1][j];
        }
    }
    return r;
}

/*
 * e^{AT} and Gamma = int_0^T e^{As} ds B by their Taylor series (40 terms, |A T| <= 2 here, so
 * the remainder is below 2^40 / 40! ~ 1e-36): a method independent of the closed form in the code.
 */
static void zoh_by_series(double w, double z, double T, mat2_t *phi, double gamma[2])
{
    mat2_t A = {{{0.0, w}, {-w, -2.0 * z * w}}};
    mat2_t term = {{{1.0, 0.0}, {0.0, 1.0}}}; /* (A T)^k / k! */
    mat2_t sum_phi = term;
    mat2_t sum_int = {{{T, 0.0}, {0.0, T}}}; /* sum (A T)^k T / (k + 1)! */
    for (int k = 1; k < 40; k++) {
        term = mat_mul(term, A);
        for (int i = 0; i < 2; i++) {
            for (int j = 0; j < 2; j++) {
                term.m[i][j] *= T / (double)k;
                sum_phi.m[i][j] += term.m[i][j];
                sum_int.m[i][j] += term.m[i][j] * T / (double)(k + 1);
            }
        }
    }
    *phi = sum_phi;
    gamma[0] = sum_int.m[0][1] * w; /* B = [0, w]^T */
    gamma[1] = sum_int.m[1][1] * w;
}

static void check_coef(const fj_filter2_coef_t *c, const mat2_t *phi, const double gp[2], const double gn[2],
                       double omega)
{
    FJ_CHECK_NEAR(c->phi[0][0], phi->m[0][0], COEF_TOL);
    FJ_CHECK_NEAR(c->phi[0][1], phi->m[0][1], COEF_TOL);
    FJ_CHECK_NEAR(c->phi[1][0], phi->m[1][0], COEF_TOL);
    FJ_CHECK_NEAR(c->phi[1][1], phi->m[1][1], COEF_TOL);
    FJ_CHECK_NEAR(c->gp[0], gp[0], COEF_TOL);
    FJ_CHECK_NEAR(c->gp[1], gp[1], COEF_TOL);
    FJ_CHECK_NEAR(c->gn[0], gn[0], COEF_TOL);
    FJ_CHECK_NEAR(c->gn[1], gn[1], COEF_TOL);
    FJ_CHECK_NEAR(c->omega, omega, 1e-6 * omega);
}

static void test_euler_coefficients(void)
{
    /* Phi = I + A T, Gp = B T, Gn = 0. w = 200, z = 0.9, T = 1 ms: w T = 0.2, 2 z w T = 0.36. */
    fj_filter2_coef_t c;
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, 0.001F, FJ_DISC_EULER) == FJ_OK);
    const mat2_t phi = {{{1.0, 0.2}, {-0.2, 0.64}}};
    const double gp[2] = {0.0, 0.2};
    const double gn[2] = {0.0, 0.0};
    check_coef(&c, &phi, gp, gn, 200.0);
}

static void test_euler_stability_limit(void)
{
    /* Euler is stable only for w T < 2 z. Dyadic values make the boundary exact in float:
     * w = 1000, T = 2^-10 -> w T = 0.9765625; z = 0.48828125 -> 2 z = 0.9765625. */
    fj_filter2_coef_t c;
    const float T = 0.0009765625F;
    FJ_CHECK(fj_filter2_design(&c, 1000.0F, 0.48828125F, T, FJ_DISC_EULER) == FJ_ERR_UNSTABLE);
    FJ_CHECK(fj_filter2_design(&c, 999.0F, 0.48828125F, T, FJ_DISC_EULER) == FJ_OK);
    FJ_CHECK(fj_filter2_design(&c, 2000.0F, 0.5F, 0.001F, FJ_DISC_EULER) == FJ_ERR_UNSTABLE);
    /* ZOH and Tustin have no such limit. */
    FJ_CHECK(fj_filter2_design(&c, 2000.0F, 0.5F, 0.001F, FJ_DISC_ZOH) == FJ_OK);
    FJ_CHECK(fj_filter2_design(&c, 2000.0F, 0.5F, 0.001F, FJ_DISC_TUSTIN) == FJ_OK);
}

static void test_zoh_critically_damped(void)
{
    /* z = 1: double pole at -w, e^{AT} = e^{-wT} (I + (A + w I) T)
     *        = e^{-wT} [[1 + wT, wT], [-wT, 1 - wT]];
     * the held-step response is k1 = 1 - e^{-wT}(1 + wT), k2 = k1'/w = wT e^{-wT}. */
    const double w = 200.0;
    const double T = 0.001;
    const double e = exp(-w * T);
    const mat2_t phi = {{{e * (1.0 + w * T), e * w * T}, {-e * w * T, e * (1.0 - w * T)}}};
    const double gp[2] = {1.0 - e * (1.0 + w * T), e * w * T};
    const double gn[2] = {0.0, 0.0};
    fj_filter2_coef_t c;
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 1.0F, 0.001F, FJ_DISC_ZOH) == FJ_OK);
    check_coef(&c, &phi, gp, gn, w);
    /* The same against the Taylor series. */
    mat2_t ps;
    double gs[2];
    zoh_by_series(w, 1.0, T, &ps, gs);
    check_coef(&c, &ps, gs, gn, w);
}

static void test_zoh_underdamped(void)
{
    /* z = 0.6, w = 10, T = 0.1: w T = 1, wd T = 0.8 (above the series threshold of the code). */
    fj_filter2_coef_t c;
    FJ_CHECK(fj_filter2_design(&c, 10.0F, 0.6F, 0.1F, FJ_DISC_ZOH) == FJ_OK);
    mat2_t ps;
    double gs[2];
    zoh_by_series(10.0, 0.6, 0.1, &ps, gs);
    const double gn[2] = {0.0, 0.0};
    check_coef(&c, &ps, gs, gn, 10.0);
    /* Textbook underdamped step response at t = T: k1 = 1 - e^{-s t}(cos wd t + s/wd sin wd t),
     * s = z w = 6, wd = 8; k2 = k1'/w = (w / wd) e^{-s t} sin(wd t). This is Gamma. */
    const double et = exp(-0.6);
    FJ_CHECK_NEAR(c.gp[0], 1.0 - et * (cos(0.8) + 0.75 * sin(0.8)), COEF_TOL);
    FJ_CHECK_NEAR(c.gp[1], 1.25 * et * sin(0.8), COEF_TOL);
    /* Small wd T (series branch of the code) with z < 1: z = 0.9, w = 200, T = 1e-5. */
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, 1.0e-5F, FJ_DISC_ZOH) == FJ_OK);
    zoh_by_series(200.0, 0.9, 1.0e-5, &ps, gs);
    check_coef(&c, &ps, gs, gn, 200.0);
    /* A Butterworth LPF at 1 rad/s, 1 kHz. */
    FJ_CHECK(fj_filter2_design(&c, 1.0F, FJ_BUTTERWORTH_ZETA, 0.001F, FJ_DISC_ZOH) == FJ_OK);
    zoh_by_series(1.0, 1.0 / sqrt(2.0), 0.001, &ps, gs);
    check_coef(&c, &ps, gs, gn, 1.0);
}

static void test_steady_state_gain_is_one(void)
{
    /* The fixed point of x = Phi x + (Gp + Gn) a for a constant input a is (k1, k2) = (a, 0):
     * Phi [1, 0]^T + Gp + Gn = [1, 0]^T. Holds for every discretisation. */
    const fj_disc_t discs[] = {FJ_DISC_EULER, FJ_DISC_ZOH, FJ_DISC_TUSTIN};
    for (size_t i = 0U; i < 3U; i++) {
        fj_filter2_coef_t c;
        FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, 0.001F, discs[i]) == FJ_OK);
        FJ_CHECK_NEAR(c.phi[0][0] + c.gp[0] + c.gn[0], 1.0, 1e-6);
        FJ_CHECK_NEAR(c.phi[1][0] + c.gp[1] + c.gn[1], 0.0, 1e-6);
        /* And by running: an LPF fed a constant 2.5 for 1 s (200 time constants) settles at 2.5. */
        fj_filter2_t f;
        fj_filter2_reset(&f);
        float y = 0.0F;
        float r = 1.0F;
        for (int k = 0; k < 1000; k++) {
            fj_filter2_step(&f, &f, &c, 2.5F, false, &y, &r);
        }
        FJ_CHECK_NEAR(y, 2.5, 1e-5);
        FJ_CHECK_NEAR(r, 0.0, 1e-3);
    }
}

static void test_tustin_coefficients(void)
{
    /* w = 2, z = 1, T = 1: A T / 2 = [[0, 1], [-1, -2]].
     * P = I - A T/2 = [[1, -1], [1, 3]], det P = 4, P^-1 = [[3, 1], [-1, 1]] / 4;
     * Q = I + A T/2 = [[1, 1], [-1, -1]]; Phi = P^-1 Q = [[0.5, 0.5], [-0.5, -0.5]];
     * Gp = Gn = P^-1 B T / 2 = P^-1 [0, 1]^T = [0.25, 0.25]. */
    fj_filter2_coef_t c;
    FJ_CHECK(fj_filter2_design(&c, 2.0F, 1.0F, 1.0F, FJ_DISC_TUSTIN) == FJ_OK);
    const mat2_t phi = {{{0.5, 0.5}, {-0.5, -0.5}}};
    const double g[2] = {0.25, 0.25};
    check_coef(&c, &phi, g, g, 2.0);
}

/* Exact continuous unit-step response of the filter (z < 1), value and rate. */
static void exact_step(double w, double z, double t, double *y, double *rate)
{
    const double s = z * w;
    const double wd = w * sqrt(1.0 - z * z);
    const double e = exp(-s * t);
    *y = 1.0 - e * (cos(wd * t) + s / wd * sin(wd * t));
    *rate = (w * w / wd) * e * sin(wd * t);
}

/* Largest error of value and rate/w over n samples of an LPF (at rest) fed a unit step. */
static void step_error(fj_disc_t disc, double w, double z, double T, int n, double *err_y, double *err_r)
{
    fj_filter2_coef_t c;
    FJ_CHECK(fj_filter2_design(&c, (float)w, (float)z, (float)T, disc) == FJ_OK);
    fj_filter2_t f;
    fj_filter2_reset(&f);
    *err_y = 0.0;
    *err_r = 0.0;
    for (int k = 0; k < n; k++) {
        float y = 0.0F;
        float r = 0.0F;
        fj_filter2_step(&f, &f, &c, 1.0F, false, &y, &r);
        double ye = 0.0;
        double re = 0.0;
        exact_step(w, z, (double)k * T, &ye, &re);
        *err_y = fmax(*err_y, fabs((double)y - ye));
        *err_r = fmax(*err_r, fabs((double)r - re) / w);
    }
}

static void test_step_response_against_exact(void)
{
    /* w = 10, z = 0.5, 2 s (20 rad of w t). The input is 1 from k = 0 on, so with T = 0.01
     * (w T = 0.1): ZOH is exact for a held input (float rounding only); Tustin is second order,
     * global error O((w T)^2); forward Euler first order, O(w T). */
    double ey = 0.0;
    double er = 0.0;
    step_error(FJ_DISC_ZOH, 10.0, 0.5, 0.01, 200, &ey, &er);
    FJ_CHECK(ey < 1e-5);
    FJ_CHECK(er < 1e-5);
    step_error(FJ_DISC_TUSTIN, 10.0, 0.5, 0.01, 200, &ey, &er);
    FJ_CHECK(ey < 0.1 * 0.1);
    FJ_CHECK(er < 0.1 * 0.1);
    FJ_CHECK(ey > 1e-5); /* and it is not exact: this really is the bilinear map */
    step_error(FJ_DISC_EULER, 10.0, 0.5, 0.01, 200, &ey, &er);
    FJ_CHECK(ey < 0.1);
    FJ_CHECK(er < 0.1);
    /* Halving T: Tustin error drops by ~4, Euler by ~2 (their orders). */
    double ey2 = 0.0;
    double ey1 = 0.0;
    step_error(FJ_DISC_TUSTIN, 10.0, 0.5, 0.01, 200, &ey1, &er);
    step_error(FJ_DISC_TUSTIN, 10.0, 0.5, 0.005, 400, &ey2, &er);
    FJ_CHECK((ey1 / ey2 > 3.5) && (ey1 / ey2 < 4.5));
    step_error(FJ_DISC_EULER, 10.0, 0.5, 0.01, 200, &ey1, &er);
    step_error(FJ_DISC_EULER, 10.0, 0.5, 0.005, 400, &ey2, &er);
    FJ_CHECK((ey1 / ey2 > 1.7) && (ey1 / ey2 < 2.3));
}

static void test_first_call_initialisation(void)
{
    const fj_disc_t discs[] = {FJ_DISC_EULER, FJ_DISC_ZOH, FJ_DISC_TUSTIN};
    for (size_t i = 0U; i < 3U; i++) {
        fj_filter2_coef_t c;
        FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, 0.001F, discs[i]) == FJ_OK);
        fj_filter2_t cf;
        fj_filter2_t lpf;
        fj_filter2_reset(&cf);
        fj_filter2_reset(&lpf);
        float y = -1.0F;
        float r = -1.0F;
        /* Command filter: k1 = a_0, k2 = 0 (Lemma 1). */
        fj_filter2_step(&cf, &cf, &c, 3.5F, true, &y, &r);
        FJ_CHECK_NEAR(y, 3.5, 0.0);
        FJ_CHECK_NEAR(r, 0.0, 0.0);
        /* A constant input keeps it there: it started at its own fixed point. */
        for (int k = 0; k < 10; k++) {
            fj_filter2_step(&cf, &cf, &c, 3.5F, true, &y, &r);
        }
        FJ_CHECK_NEAR(y, 3.5, 1e-5);
        FJ_CHECK_NEAR(r, 0.0, 1e-3);
        /* LPF: starts at rest whatever the input. */
        fj_filter2_step(&lpf, &lpf, &c, 3.5F, false, &y, &r);
        FJ_CHECK_NEAR(y, 0.0, 0.0);
        FJ_CHECK_NEAR(r, 0.0, 0.0);
    }
    /* Second Euler step of the LPF by hand: k1 = 0 + w T k2 = 0, k2 = w T a_0 = 0.2 * 3.5,
     * so the rate output is w k2 = 200 * 0.7 = 140. */
    fj_filter2_coef_t c;
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, 0.001F, FJ_DISC_EULER) == FJ_OK);
    fj_filter2_t lpf;
    fj_filter2_reset(&lpf);
    float y = 0.0F;
    float r = 0.0F;
    fj_filter2_step(&lpf, &lpf, &c, 3.5F, false, &y, &r);
    fj_filter2_step(&lpf, &lpf, &c, 0.0F, false, &y, &r); /* Euler uses a_{k-1} = 3.5, not a_k = 0 */
    FJ_CHECK_NEAR(y, 0.0, 1e-6);
    FJ_CHECK_NEAR(r, 140.0, 1e-3);
    /* Tustin uses the average of a_{k-1} and a_k: with a_{k-1} = -a_k = 3.5 nothing moves. */
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, 0.001F, FJ_DISC_TUSTIN) == FJ_OK);
    fj_filter2_reset(&lpf);
    fj_filter2_step(&lpf, &lpf, &c, 3.5F, false, &y, &r);
    fj_filter2_step(&lpf, &lpf, &c, -3.5F, false, &y, &r);
    FJ_CHECK_NEAR(y, 0.0, 1e-6);
    FJ_CHECK_NEAR(r, 0.0, 1e-4);
}

static void test_reset(void)
{
    fj_filter2_coef_t c;
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, 0.001F, FJ_DISC_ZOH) == FJ_OK);
    fj_filter2_t f;
    fj_filter2_reset(&f);
    FJ_CHECK(!f.started);
    float y = 0.0F;
    float r = 0.0F;
    for (int k = 0; k < 5; k++) {
        fj_filter2_step(&f, &f, &c, (float)k, true, &y, &r);
    }
    FJ_CHECK(f.started);
    fj_filter2_reset(&f);
    FJ_CHECK(!f.started);
    FJ_CHECK_NEAR(f.k1, 0.0, 0.0);
    FJ_CHECK_NEAR(f.k2, 0.0, 0.0);
    FJ_CHECK_NEAR(f.a_prev, 0.0, 0.0);
    /* After a reset the next call is a first call again. */
    fj_filter2_step(&f, &f, &c, -7.0F, true, &y, &r);
    FJ_CHECK_NEAR(y, -7.0, 0.0);
    FJ_CHECK_NEAR(r, 0.0, 0.0);
    fj_filter2_reset(NULL); /* tolerated (no-op): must not crash */
}

static void test_design_errors(void)
{
    fj_filter2_coef_t c;
    const float nan = NAN;
    const float inf = INFINITY;
    FJ_CHECK(fj_filter2_design(NULL, 200.0F, 0.9F, 0.001F, FJ_DISC_EULER) == FJ_ERR_NULL);
    FJ_CHECK(fj_filter2_design(&c, nan, 0.9F, 0.001F, FJ_DISC_EULER) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_filter2_design(&c, 200.0F, nan, 0.001F, FJ_DISC_EULER) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, nan, FJ_DISC_EULER) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_filter2_design(&c, inf, 0.9F, 0.001F, FJ_DISC_ZOH) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, -inf, FJ_DISC_ZOH) == FJ_ERR_NOT_FINITE);
    /* omega > 0 */
    FJ_CHECK(fj_filter2_design(&c, 0.0F, 0.9F, 0.001F, FJ_DISC_ZOH) == FJ_ERR_RANGE);
    FJ_CHECK(fj_filter2_design(&c, -200.0F, 0.9F, 0.001F, FJ_DISC_ZOH) == FJ_ERR_RANGE);
    /* zeta in (0, 1] */
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.0F, 0.001F, FJ_DISC_ZOH) == FJ_ERR_RANGE);
    FJ_CHECK(fj_filter2_design(&c, 200.0F, -0.5F, 0.001F, FJ_DISC_TUSTIN) == FJ_ERR_RANGE);
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 1.0000001F, 0.001F, FJ_DISC_TUSTIN) == FJ_ERR_RANGE);
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 1.5F, 0.001F, FJ_DISC_ZOH) == FJ_ERR_RANGE);
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 1.0F, 0.001F, FJ_DISC_ZOH) == FJ_OK);
    FJ_CHECK(fj_filter2_design(&c, 200.0F, FLT_MIN, 0.001F, FJ_DISC_ZOH) == FJ_OK);
    /* T > 0 */
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, 0.0F, FJ_DISC_EULER) == FJ_ERR_RANGE);
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, -0.001F, FJ_DISC_EULER) == FJ_ERR_RANGE);
    /* Not one of fj_disc_t. */
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, 0.001F, (fj_disc_t)3) == FJ_ERR_RANGE);
    FJ_CHECK(fj_filter2_design(&c, 200.0F, 0.9F, 0.001F, (fj_disc_t)-1) == FJ_ERR_RANGE);
}

int main(void)
{
    FJ_RUN(test_euler_coefficients);
    FJ_RUN(test_euler_stability_limit);
    FJ_RUN(test_zoh_critically_damped);
    FJ_RUN(test_zoh_underdamped);
    FJ_RUN(test_steady_state_gain_is_one);
    FJ_RUN(test_tustin_coefficients);
    FJ_RUN(test_step_response_against_exact);
    FJ_RUN(test_first_call_initialisation);
    FJ_RUN(test_reset);
    FJ_RUN(test_design_errors);
    return FJ_TEST_END();
}
