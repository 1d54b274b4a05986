/* fj_observer: argument checks, the Riccati gain, convergence and unbiasedness on its own model. */
#include <math.h>
#include <string.h>

#include "fj_observer.h"
#include "fj_test.h"

#define T_S 0.001F

static fj_observer_model_t lab_model(void)
{
    fj_observer_model_t m = {1.5F, 4.0e-3F, 70.0F, 0.03F, 2.0e-6F, 5.0e-4F, 1.0e-6F, 0.098F};
    return m;
}

static fj_observer_noise_t lab_noise(void)
{
    const float link = 6.2831853F / 4096.0F * 0.29F;
    const float motor = link / 70.0F;
    fj_observer_noise_t q = {1.0F, 1.0F, 100.0F, 100.0F, link * link, motor * motor, 0.0F};
    return q;
}

static void test_rejects_bad_arguments(void)
{
    fj_observer_t o;
    fj_observer_model_t m = lab_model();
    fj_observer_noise_t q = lab_noise();
    FJ_CHECK(fj_observer_init(NULL, &m, &q, T_S) == FJ_ERR_NULL);
    FJ_CHECK(fj_observer_init(&o, NULL, &q, T_S) == FJ_ERR_NULL);
    FJ_CHECK(fj_observer_init(&o, &m, NULL, T_S) == FJ_ERR_NULL);
    FJ_CHECK(fj_observer_init(&o, &m, &q, 0.0F) == FJ_ERR_RANGE);
    FJ_CHECK(fj_observer_init(&o, &m, &q, NAN) == FJ_ERR_NOT_FINITE);
    FJ_CHECK(!o.ready);
    m.J1 = -1.0F;
    FJ_CHECK(fj_observer_init(&o, &m, &q, T_S) == FJ_ERR_RANGE);
    m = lab_model();
    m.F1 = -1.0F; /* may be 0, not negative */
    FJ_CHECK(fj_observer_init(&o, &m, &q, T_S) == FJ_ERR_RANGE);
    m.F1 = INFINITY;
    FJ_CHECK(fj_observer_init(&o, &m, &q, T_S) == FJ_ERR_NOT_FINITE);
    m = lab_model();
    m.F1 = 0.0F;
    m.mgd = 0.0F;
    q.q_w1 = 0.0F;
    q.q_w2 = 0.0F;
    FJ_CHECK(fj_observer_init(&o, &m, &q, T_S) == FJ_OK); /* zeros allowed there */
    q = lab_noise();
    q.delay_s = -1.0e-4F;
    FJ_CHECK(fj_observer_init(&o, &m, &q, T_S) == FJ_ERR_RANGE);
}

static void test_riccati_diverges_is_an_error(void)
{
    fj_observer_t o;
    fj_observer_model_t m = lab_model();
    fj_observer_noise_t q = lab_noise();
    q.q_d1 = 3.0e38F; /* P overflows to inf */
    FJ_CHECK(fj_observer_init(&o, &m, &q, T_S) == FJ_ERR_UNSTABLE);
    FJ_CHECK(!o.ready);
}

/* Phi is the exact discretisation: a held current accelerates the motor by b i (link side). */
static void test_discretisation(void)
{
    fj_observer_t o;
    fj_observer_model_t m = lab_model();
    fj_observer_noise_t q = lab_noise();
    FJ_CHECK(fj_observer_init(&o, &m, &q, T_S) == FJ_OK);
    FJ_CHECK((o.iterations >= 5U) && (o.iterations <= 30U)); /* doubling: 2^iterations periods of the recursion */
    const float b = 0.03F / (70.0F * 2.0e-6F);
    FJ_CHECK_NEAR(o.b * o.M[3][5], b * T_S, 0.01F * b * T_S); /* over one short period ~ b T */
    FJ_CHECK_NEAR(o.M[1][4], T_S, 1.0e-6F);                   /* d1 (and gravity): w1' = ... + g + d1 */
    FJ_CHECK_NEAR(o.M[0][1], T_S, 1.0e-6F);
    FJ_CHECK_NEAR(o.MD[0][0], 1.0F, 0.0F); /* no prediction: the identity */
    FJ_CHECK_NEAR(o.MD[0][1], 0.0F, 0.0F);
    FJ_CHECK_NEAR(o.MD[3][5], 0.0F, 0.0F);
}

/* Phi of the 8 x 8 augmented system, rows d1, d2 included (the identity's: random walks). */
static float phi_of(const fj_observer_t *o, unsigned r, unsigned c)
{
    return (r < 4U) ? o->M[r][c] : ((r == c) ? 1.0F : 0.0F);
}

/* The closed observer (I - K H) Phi is stable: an initial error decays. */
static void test_error_decays(void)
{
    fj_observer_t o;
    fj_observer_model_t m = lab_model();
    fj_observer_noise_t q = lab_noise();
    FJ_CHECK(fj_observer_init(&o, &m, &q, T_S) == FJ_OK);
    float e[FJ_OBS_N] = {0.01F, 1.0F, -0.01F, 5.0F, 3.0F, -2.0F};
    for (int k = 0; k < 3000; k++) {
        float pred[FJ_OBS_N];
        for (unsigned r = 0U; r < FJ_OBS_N; r++) {
            float s = 0.0F;
            for (unsigned c = 0U; c < FJ_OBS_N; c++) {
                s += phi_of(&o, r, c) * e[c];
            }
            pred[r] = s;
        }
        for (unsigned r = 0U; r < FJ_OBS_N; r++) {
            e[r] = pred[r] - o.Kk[r][0] * pred[0] - o.Kk[r][1] * pred[2];
        }
    }
    for (unsigned r = 0U; r < FJ_OBS_N; r++) {
        FJ_CHECK(fabsf(e[r]) < 1.0e-4F);
    }
}

/* Against its own model with a constant unknown link torque: the estimate is unbiased, d1 finds it,
 * and the link angle is far better than the link encoder's quantisation. */
static void test_tracks_model_with_disturbance(void)
{
    fj_observer_t o;
    fj_observer_model_t m = lab_model();
    fj_observer_noise_t q = lab_noise();
    q.q_d1 = 5.0F; /* slowly varying disturbances: the link encoder corrects slowly */
    q.q_d2 = 1.0F;
    FJ_CHECK(fj_observer_init(&o, &m, &q, T_S) == FJ_OK);
    const double a1 = 1.5 / 4.0e-3, a2 = 1.5 / (4900.0 * 2.0e-6), b = 0.03 / (70.0 * 2.0e-6), ag = 0.098 / 4.0e-3;
    const double d1 = 5.0;                      /* rad/s^2: a heavier link than the model's */
    double x[4] = {0.1, 0.0, 0.1 + 0.065, 0.0}; /* q1, w1, th, om (link side) */
    const double link_lsb = 6.283185307 / 4096.0, motor_lsb = link_lsb / 70.0;
    double sq_q1 = 0.0;
    double th_at_sample = 0.0;
    float x_hat[4] = {0.0F};
    for (int k = 0; k < 4000; k++) {
        const double q1m = (floor(x[0] / link_lsb) + 0.5) * link_lsb;
        const double thm = (floor(x[2] / motor_lsb) + 0.5) * motor_lsb;
        const double i = 0.02 * sin(0.003 * k) - 0.5 * (x[2] - 0.2) - 0.02 * x[3]; /* a loose PD keeps it bounded */
        fj_observer_step(&o, (float)q1m, (float)(thm * 70.0), (float)i, x_hat);
        if (k > 2000) {
            sq_q1 += ((double)x_hat[0] - x[0]) * ((double)x_hat[0] - x[0]);
        }
        th_at_sample = x[2];
        for (int sub = 0; sub < 10; sub++) { /* the true arm, Euler at 0.1 ms */
            const double h = 1.0e-4, tw = x[0] - x[2];
            const double w1d = -a1 * tw - 0.125 * x[1] - ag * cos(x[0]) + d1, omd = a2 * tw - 0.5 * x[3] + b * i;
            x[0] += h * x[1];
            x[1] += h * w1d;
            x[2] += h * x[3];
            x[3] += h * omd;
        }
    }
    float d[2];
    fj_observer_disturbance(&o, d);
    FJ_CHECK_NEAR(d[0], d1, 0.5);
    FJ_CHECK(sqrt(sq_q1 / 1999.0) < 0.26 * link_lsb); /* the encoder alone: 0.29 LSB RMS (measured 0.24) */
    FJ_CHECK_NEAR(x_hat[2], th_at_sample * 70.0, 70.0 * motor_lsb);
}

/* The first sample starts at the measurement; a prediction horizon moves the output along the speed. */
static void test_first_sample_and_prediction(void)
{
    fj_observer_t o;
    fj_observer_model_t m = lab_model();
    fj_observer_noise_t q = lab_noise();
    q.delay_s = 0.0004F;
    FJ_CHECK(fj_observer_init(&o, &m, &q, T_S) == FJ_OK);
    FJ_CHECK(o.MD[0][1] > 0.0003F); /* q1 ahead = q1 + delay w1 + ... */
    float x_hat[4];
    m.mgd = 0.0F;
    FJ_CHECK(fj_observer_init(&o, &m, &q, T_S) == FJ_OK);
    fj_observer_step(&o, 0.5F, 35.0F, 0.0F, x_hat);
    FJ_CHECK_NEAR(x_hat[0], 0.5F, 1.0e-4F);
    FJ_CHECK_NEAR(x_hat[2], 35.0F, 1.0e-3F);
    FJ_CHECK_NEAR(x_hat[1], 0.0F, 1.0e-3F);
}

int main(void)
{
    FJ_RUN(test_rejects_bad_arguments);
    FJ_RUN(test_riccati_diverges_is_an_error);
    FJ_RUN(test_discretisation);
    FJ_RUN(test_error_decays);
    FJ_RUN(test_tracks_model_with_disturbance);
    FJ_RUN(test_first_sample_and_prediction);
    return FJ_TEST_END();
}
