#include "fj_observer.h"

#include "fj_matrix.h"
#include "fj_trig.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define NA               (FJ_OBS_N + 2U) /* augmented with the two held inputs (i, g) */
#define RICCATI_MAX_ITER 200000U
#define RICCATI_TOL      1.0e-6F

enum { Q1 = 0, W1 = 1, TH = 2, OM = 3, D1 = 4, D2 = 5 };

static bool nonneg(float x) { return isfinite(x) && (x >= 0.0F); }
static bool positive(float x) { return isfinite(x) && (x > 0.0F); }

static fj_status_t check(const fj_observer_model_t *m, const fj_observer_noise_t *q, float T)
{
    const float must_be_positive[] = {m->K, m->J1, m->N, m->Kt, m->J2, q->q_d1, q->q_d2, q->r_link, q->r_motor, T};
    const float may_be_zero[] = {m->F1, m->F2, m->mgd, q->q_w1, q->q_w2, q->delay_s};
    for (size_t i = 0U; i < sizeof must_be_positive / sizeof must_be_positive[0]; i++) {
        if (!positive(must_be_positive[i])) {
            return isfinite(must_be_positive[i]) ? FJ_ERR_RANGE : FJ_ERR_NOT_FINITE;
        }
    }
    for (size_t i = 0U; i < sizeof may_be_zero / sizeof may_be_zero[0]; i++) {
        if (!nonneg(may_be_zero[i])) {
            return isfinite(may_be_zero[i]) ? FJ_ERR_RANGE : FJ_ERR_NOT_FINITE;
        }
    }
    return FJ_OK;
}

/* The larger of a and b, NaN if either is (as the convergence test below needs). */
static float larger(float a, float b) { return (isnan(a) || (a > b)) ? a : b; }

/* K = P H' S^-1 for the measurements q1 and th; true when every row of K moved by at most RICCATI_TOL of
 * that row's size since the last iteration. */
static bool gain_update(fj_observer_t *o, float P[FJ_OBS_N][FJ_OBS_N], const float S_inv[3], bool *finite)
{
    bool converged = true;
    for (size_t r = 0U; r < FJ_OBS_N; r++) {
        const float k0 = P[r][Q1] * S_inv[0] + P[r][TH] * S_inv[1];
        const float k1 = P[r][Q1] * S_inv[1] + P[r][TH] * S_inv[2];
        const float change = larger(fabsf(k0 - o->Kk[r][0]), fabsf(k1 - o->Kk[r][1]));
        const float size = larger(fabsf(k0), fabsf(k1));
        converged = converged && (change <= RICCATI_TOL * size);
        *finite = *finite && isfinite(size) && isfinite(change);
        o->Kk[r][0] = k0;
        o->Kk[r][1] = k1;
    }
    return converged;
}

/* P <- Phi (P - K H P) Phi' + Qd, kept symmetric. */
static void covariance_update(const fj_observer_t *o, float P[FJ_OBS_N][FJ_OBS_N], const float qd[FJ_OBS_N])
{
    float Pp[FJ_OBS_N][FJ_OBS_N];
    float tmp[FJ_OBS_N][FJ_OBS_N];
    for (size_t r = 0U; r < FJ_OBS_N; r++) { /* a posteriori */
        for (size_t c = r; c < FJ_OBS_N; c++) {
            const float v = P[r][c] - (o->Kk[r][0] * P[Q1][c] + o->Kk[r][1] * P[TH][c]);
            Pp[r][c] = v;
            Pp[c][r] = v;
        }
    }
    fj_mat_mul(FJ_OBS_N, &o->Phi[0][0], &Pp[0][0], false, &tmp[0][0]);
    fj_mat_mul(FJ_OBS_N, &tmp[0][0], &o->Phi[0][0], true, &P[0][0]);
    for (size_t r = 0U; r < FJ_OBS_N; r++) {
        P[r][r] += qd[r];
        for (size_t c = 0U; c < r; c++) {
            const float v = 0.5F * (P[r][c] + P[c][r]);
            P[r][c] = v;
            P[c][r] = v;
        }
    }
}

/* Steady-state Kalman gain: P <- Phi (P - K H P) Phi' + Qd with K = P H' (H P H' + R)^-1. */
static fj_status_t riccati(fj_observer_t *o, const fj_observer_noise_t *q, float T)
{
    const float qd[FJ_OBS_N] = {0.0F, q->q_w1 * T, 0.0F, q->q_w2 * T, q->q_d1 * T, q->q_d2 * T};
    float P[FJ_OBS_N][FJ_OBS_N] = {{0.0F}};
    for (size_t i = 0U; i < FJ_OBS_N; i++) {
        P[i][i] = qd[i] + ((i == Q1) ? q->r_link : ((i == TH) ? q->r_motor : 0.0F));
    }
    for (uint32_t it = 1U; it <= RICCATI_MAX_ITER; it++) {
        const float s00 = P[Q1][Q1] + q->r_link;
        const float s01 = P[Q1][TH];
        const float s11 = P[TH][TH] + q->r_motor;
        const float det = s00 * s11 - s01 * s01;
        if (!(det > 0.0F) || !isfinite(det)) {
            return FJ_ERR_UNSTABLE;
        }
        const float S_inv[3] = {s11 / det, -s01 / det, s00 / det}; /* (H P H' + R)^-1: 00, 01, 11 */
        bool finite = true;
        const bool converged = gain_update(o, P, S_inv, &finite);
        covariance_update(o, P, qd);
        if (!finite) {
            return FJ_ERR_UNSTABLE;
        }
        if ((it > 10U) && converged) {
            o->iterations = it;
            return FJ_OK;
        }
    }
    return FJ_ERR_UNSTABLE;
}

fj_status_t fj_observer_init(fj_observer_t *o, const fj_observer_model_t *m, const fj_observer_noise_t *q, float T)
{
    if ((o == NULL) || (m == NULL) || (q == NULL)) {
        return FJ_ERR_NULL;
    }
    memset(o, 0, sizeof *o);
    fj_status_t st = check(m, q, T);
    if (st != FJ_OK) {
        return st;
    }
    const float a1 = m->K / m->J1;
    const float a2 = m->K / (m->N * m->N * m->J2);
    float M[NA][NA] = {{0.0F}};
    M[Q1][W1] = T;       /* q1' = w1 */
    M[W1][Q1] = -a1 * T; /* w1' = -a1 (q1 - th) - f1 w1 + g + d1 */
    M[W1][W1] = -(m->F1 / m->J1) * T;
    M[W1][TH] = a1 * T;
    M[W1][D1] = T;
    M[W1][FJ_OBS_N + 1U] = T;
    M[TH][OM] = T;      /* th' = om */
    M[OM][Q1] = a2 * T; /* om' = a2 (q1 - th) - f2 om + b i + d2 */
    M[OM][TH] = -a2 * T;
    M[OM][OM] = -(m->F2 / m->J2) * T;
    M[OM][D2] = T;
    M[OM][FJ_OBS_N] = (m->Kt / (m->N * m->J2)) * T;
    float E[NA][NA];
    const float horizon = q->delay_s / T;
    for (size_t r = 0U; r < NA; r++) { /* the prediction first: M scaled to the delay */
        for (size_t c = 0U; c < NA; c++) {
            E[r][c] = M[r][c] * horizon;
        }
    }
    float ED[NA][NA];
    float work[2U * NA * NA];
    fj_mat_expm(NA, &E[0][0], &ED[0][0], work);
    for (size_t r = 0U; r < 4U; r++) {
        for (size_t c = 0U; c < FJ_OBS_N; c++) {
            o->PhiD[r][c] = ED[r][c];
        }
        o->GamD[r][0] = ED[r][FJ_OBS_N];
        o->GamD[r][1] = ED[r][FJ_OBS_N + 1U];
    }
    fj_mat_expm(NA, &M[0][0], &E[0][0], work);
    for (size_t r = 0U; r < FJ_OBS_N; r++) {
        for (size_t c = 0U; c < FJ_OBS_N; c++) {
            o->Phi[r][c] = E[r][c];
        }
        o->Gam[r][0] = E[r][FJ_OBS_N];
        o->Gam[r][1] = E[r][FJ_OBS_N + 1U];
    }
    o->ag = m->mgd / m->J1;
    o->N = m->N;
    st = riccati(o, q, T);
    if (st != FJ_OK) {
        memset(o, 0, sizeof *o);
        return st;
    }
    o->ready = true;
    return FJ_OK;
}

void fj_observer_step(fj_observer_t *o, float q1, float q2, float i, float x_hat[4])
{
    const float th = q2 / o->N;
    if (!o->started) {
        memset(o->x, 0, sizeof o->x);
        o->x[Q1] = q1;
        o->x[TH] = th;
        o->started = true;
    } else {
        float pred[FJ_OBS_N]; /* gravity at the last estimate and the current, both held */
        for (size_t r = 0U; r < FJ_OBS_N; r++) {
            float s = o->Gam[r][0] * o->i_prev + o->Gam[r][1] * o->g_prev;
            for (size_t c = 0U; c < FJ_OBS_N; c++) {
                s += o->Phi[r][c] * o->x[c];
            }
            pred[r] = s;
        }
        const float e_link = q1 - pred[Q1];
        const float e_motor = th - pred[TH];
        for (size_t r = 0U; r < FJ_OBS_N; r++) {
            o->x[r] = pred[r] + o->Kk[r][0] * e_link + o->Kk[r][1] * e_motor;
        }
    }
    o->i_prev = i;
    float sin_q1;
    float cos_q1;
    fj_sincos(o->x[Q1], &sin_q1, &cos_q1);
    const float g_now = -o->ag * cos_q1;
    o->g_prev = g_now;
    float ahead[4];
    for (size_t r = 0U; r < 4U; r++) {
        float s = o->GamD[r][0] * i + o->GamD[r][1] * g_now;
        for (size_t c = 0U; c < FJ_OBS_N; c++) {
            s += o->PhiD[r][c] * o->x[c];
        }
        ahead[r] = s;
    }
    x_hat[0] = ahead[Q1];
    x_hat[1] = ahead[W1];
    x_hat[2] = ahead[TH] * o->N;
    x_hat[3] = ahead[OM] * o->N;
}

void fj_observer_disturbance(const fj_observer_t *o, float d[2])
{
    d[0] = o->x[D1];
    d[1] = o->x[D2];
}
