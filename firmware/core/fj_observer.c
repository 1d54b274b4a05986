#include "fj_observer.h"

#include "fj_matrix.h"
#include "fj_trig.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define NA                (FJ_OBS_N + 2U) /* augmented with the two held inputs (i, g) */
#define DOUBLING_MAX_ITER 64U             /* a horizon of 2^64 periods */
#define DOUBLING_TOL      1.0e-6F
#define AUG_W             ((size_t)FJ_OBS_N * 3U) /* [W A G] of the doubling: its row length */
#define AUG_G             ((size_t)FJ_OBS_N * 2U) /* where its block G starts */

enum { Q1 = 0, W1 = 1, TH = 2, OM = 3, D1 = 4, D2 = 5 };

static bool nonneg(float x) { return isfinite(x) && (x >= 0.0F); }
static bool positive(float x) { return isfinite(x) && (x > 0.0F); }

static fj_status_t check(const fj_observer_model_t *m, const fj_observer_noise_t *q, float T)
{
    /* the first ten must be > 0, the others (friction, gravity, white accelerations, delay) may be 0 */
    const float values[] = {m->K,       m->J1, m->N,  m->Kt, m->J2,  q->q_d1, q->q_d2, q->r_link,
                            q->r_motor, T,     m->F1, m->F2, m->mgd, q->q_w1, q->q_w2, q->delay_s};
    for (size_t i = 0U; i < sizeof values / sizeof values[0]; i++) {
        if (!((i < 10U) ? positive(values[i]) : nonneg(values[i]))) {
            return isfinite(values[i]) ? FJ_ERR_RANGE : FJ_ERR_NOT_FINITE;
        }
    }
    return FJ_OK;
}

/* The largest power of two <= x for a positive normal x (its exponent bits alone), else x. */
static float pow2_below(float x)
{
    uint32_t bits;
    memcpy(&bits, &x, sizeof bits);
    const uint32_t exponent = bits & 0x7F800000UL;
    if ((exponent == 0U) || (exponent == 0x7F800000UL) || ((bits & 0x80000000UL) != 0U)) {
        return x; /* 0, subnormal, inf, NaN or negative: the checks before rule these out */
    }
    bits = exponent;
    memcpy(&x, &bits, sizeof x);
    return x;
}

/* The steady-state a priori covariance P of the filter Riccati equation
 *     P = Phi P Phi' - Phi P H' (H P H' + R)^-1 H P Phi' + Qd,
 * by the structure-preserving doubling algorithm (Chu, Fan and Lin 2005) on its dual, the control
 * form with A = Phi', G = H' R^-1 H and H_0 = Qd:
 *     W = I + G_k H_k,  A_{k+1} = A_k W^-1 A_k,  G_{k+1} = G_k + A_k W^-1 G_k A_k',
 *     H_{k+1} = H_k + A_k' H_k W^-1 A_k.
 * H_k is the Riccati recursion's P after 2^k steps from P = Qd, so it converges quadratically where
 * the recursion itself took thousands of steps. Converged once no entry of H moved by more than
 * DOUBLING_TOL of its scale sqrt(H_ii H_jj). */
/* X += (D + D')/2, adding 0 * every step to *acc; true when no entry moved by more than DOUBLING_TOL of its
 * scale sqrt(X_ii X_jj) (the bound of |X_ij| for a covariance). */
static bool add_symmetric(float X[FJ_OBS_N][FJ_OBS_N], float D[FJ_OBS_N][FJ_OBS_N], float *acc)
{
    bool converged = true;
    for (size_t r = 0U; r < FJ_OBS_N; r++) {
        for (size_t c = 0U; c < FJ_OBS_N; c++) {
            const float step = 0.5F * (D[r][c] + D[c][r]);
            X[r][c] += step;
            *acc += 0.0F * step;
            converged = converged && (step * step <= (DOUBLING_TOL * DOUBLING_TOL) * X[r][r] * X[c][c]);
        }
    }
    return converged;
}

/* P = S P~ S: the balanced states' covariance in the model's own. */
static void unbalance(float P[FJ_OBS_N][FJ_OBS_N], const float S[FJ_OBS_N])
{
    for (size_t r = 0U; r < FJ_OBS_N; r++) {
        for (size_t c = 0U; c < FJ_OBS_N; c++) {
            P[r][c] *= S[r] * S[c];
        }
    }
}

static fj_status_t doubling(float P[FJ_OBS_N][FJ_OBS_N], float Phi[FJ_OBS_N][FJ_OBS_N], const fj_observer_noise_t *q,
                            float T, uint32_t *iterations)
{
    float A[FJ_OBS_N][FJ_OBS_N];
    float At[FJ_OBS_N][FJ_OBS_N]; /* A' */
    float G[FJ_OBS_N][FJ_OBS_N] = {{0.0F}};
    float aug[FJ_OBS_N][AUG_W]; /* [I + G H, A, G], then [I, W^-1 A, W^-1 G] */
    float tmp[FJ_OBS_N][FJ_OBS_N];
    float next[FJ_OBS_N][FJ_OBS_N];
    const float qd[FJ_OBS_N] = {0.0F, q->q_w1 * T, 0.0F, q->q_w2 * T, q->q_d1 * T, q->q_d2 * T};
    /* In float the equation must be balanced first (unscaled, W's condition number is 1e8 on lab and
     * the gain's slow rows came out 20 % off): states in units of their encoder's noise per period
     * (x = S x~), each S_i a power of two so that the scaling itself is exact. */
    const float s1 = sqrtf(q->r_link);
    const float s2 = sqrtf(q->r_motor);
    const float inv_T = 1.0F / T;
    const float S[FJ_OBS_N] = {pow2_below(s1),         pow2_below(s1 * inv_T),         pow2_below(s2),
                               pow2_below(s2 * inv_T), pow2_below(s1 * inv_T * inv_T), pow2_below(s2 * inv_T * inv_T)};
    memset(P, 0, sizeof(float) * FJ_OBS_N * FJ_OBS_N);
    for (size_t r = 0U; r < FJ_OBS_N; r++) {
        for (size_t c = 0U; c < FJ_OBS_N; c++) {
            A[c][r] = Phi[r][c] * (S[c] / S[r]); /* A = Phi~' */
        }
        P[r][r] = qd[r] / (S[r] * S[r]);
    }
    G[Q1][Q1] = (S[Q1] * S[Q1]) / q->r_link;
    G[TH][TH] = (S[TH] * S[TH]) / q->r_motor;
    const float *WA = &aug[0][FJ_OBS_N]; /* W^-1 A and W^-1 G, rows 3 n apart */
    const float *WG = &aug[0][AUG_G];
    for (uint32_t it = 1U; it <= DOUBLING_MAX_ITER; it++) {
        fj_mat_mul(FJ_OBS_N, &G[0][0], &P[0][0], FJ_OBS_N, false, &tmp[0][0]);
        for (size_t r = 0U; r < FJ_OBS_N; r++) {
            for (size_t c = 0U; c < FJ_OBS_N; c++) {
                aug[r][c] = tmp[r][c] + ((r == c) ? 1.0F : 0.0F);
                aug[r][FJ_OBS_N + c] = A[r][c];
                aug[r][AUG_G + c] = G[r][c];
                At[c][r] = A[r][c];
            }
        }
        if (!fj_mat_solve(FJ_OBS_N, AUG_G, &aug[0][0])) {
            return FJ_ERR_UNSTABLE;
        }
        float acc = 0.0F;
        fj_mat_mul(FJ_OBS_N, &A[0][0], WG, AUG_W, false, &tmp[0][0]); /* G + A W^-1 G A' */
        fj_mat_mul(FJ_OBS_N, &tmp[0][0], &A[0][0], FJ_OBS_N, true, &next[0][0]);
        (void)add_symmetric(G, next, &acc);
        fj_mat_mul(FJ_OBS_N, &P[0][0], WA, AUG_W, false, &tmp[0][0]); /* H + A' H W^-1 A */
        fj_mat_mul(FJ_OBS_N, &At[0][0], &tmp[0][0], FJ_OBS_N, false, &next[0][0]);
        const bool converged = add_symmetric(P, next, &acc);
        fj_mat_mul(FJ_OBS_N, &A[0][0], WA, AUG_W, false, &next[0][0]); /* A W^-1 A */
        memcpy(A, next, sizeof A);
        if (!isfinite(acc)) {
            return FJ_ERR_UNSTABLE;
        }
        if (converged) {
            unbalance(P, S);
            *iterations = it;
            return FJ_OK;
        }
    }
    return FJ_ERR_UNSTABLE;
}

/* The steady-state gain K = P H' (H P H' + R)^-1 (a posteriori form) of the measurements q1 and th. */
static fj_status_t gain(fj_observer_t *o, const fj_observer_noise_t *q, float Phi[FJ_OBS_N][FJ_OBS_N], float T)
{
    float P[FJ_OBS_N][FJ_OBS_N];
    const fj_status_t st = doubling(P, Phi, q, T, &o->iterations);
    if (st != FJ_OK) {
        return st;
    }
    const float s00 = P[Q1][Q1] + q->r_link;
    const float s01 = P[Q1][TH];
    const float s11 = P[TH][TH] + q->r_motor;
    const float det = s00 * s11 - s01 * s01;
    if (!(det > 0.0F) || !isfinite(det)) {
        return FJ_ERR_UNSTABLE;
    }
    float acc = 0.0F;
    for (size_t r = 0U; r < FJ_OBS_N; r++) {
        o->Kk[r][0] = (P[r][Q1] * s11 - P[r][TH] * s01) / det;
        o->Kk[r][1] = (P[r][TH] * s00 - P[r][Q1] * s01) / det;
        acc += 0.0F * (o->Kk[r][0] + o->Kk[r][1]);
    }
    return isfinite(acc) ? FJ_OK : FJ_ERR_UNSTABLE;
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
    fj_mat_expm(NA, &M[0][0], &E[0][0], work);
    float Phi[FJ_OBS_N][FJ_OBS_N]; /* rows d1, d2 are the identity's: random walks */
    for (size_t r = 0U; r < FJ_OBS_N; r++) {
        for (size_t c = 0U; c < FJ_OBS_N; c++) {
            Phi[r][c] = E[r][c];
        }
    }
    for (size_t r = 0U; r < 4U; r++) { /* Phi over a period and over the delay, rows q1..om */
        for (size_t c = 0U; c < FJ_OBS_N; c++) {
            o->M[r][c] = E[r][c];
            o->MD[r][c] = ED[r][c];
        }
    }
    o->b = m->Kt / (m->N * m->J2); /* Gamma's columns: g enters as d1 does, i as d2 / b */
    o->ag = m->mgd / m->J1;
    o->N = m->N;
    st = gain(o, q, Phi, T);
    if (st != FJ_OK) {
        memset(o, 0, sizeof *o);
        return st;
    }
    o->ready = true;
    return FJ_OK;
}

/* out = the 4 rows of m (M or MD of fj_observer_t) times (x, i, g) held in v: g is added to the link
 * disturbance d1 and b i to the motor's d2, which enter the model as they do, so Gamma is Phi's columns
 * d1 and d2 (e^{A T} of the augmented model has them equal: held inputs and random walks alike). v's
 * entries are read once, into registers. */
static void rows_times(const float *m, const float v[FJ_OBS_N + 2U], float b, float out[4])
{
    const float x0 = v[Q1];
    const float x1 = v[W1];
    const float x2 = v[TH];
    const float x3 = v[OM];
    const float link = v[D1] + v[FJ_OBS_N + 1U];
    const float motor = v[D2] + b * v[FJ_OBS_N];
    for (size_t r = 0U; r < 4U; r++) {
        const float *k = &m[r * FJ_OBS_N];
        out[r] = ((((k[0] * x0 + k[1] * x1) + k[2] * x2) + k[3] * x3) + k[4] * link) + k[5] * motor;
    }
}

void fj_observer_step(fj_observer_t *o, float q1, float q2, float i, float x_hat[4])
{
    float *x = o->x; /* the estimate, then the inputs held over the next period (i, g) */
    const float th = q2 / o->N;
    if (!o->started) {
        memset(o->x, 0, sizeof o->x);
        x[Q1] = q1;
        x[TH] = th;
        o->started = true;
    } else {
        float p[4]; /* gravity at the last estimate and the current, both held; d1, d2 are random walks */
        rows_times(&o->M[0][0], x, o->b, p);
        const float e_link = q1 - p[Q1];
        const float e_motor = th - p[TH];
        x[D1] = x[D1] + o->Kk[D1][0] * e_link + o->Kk[D1][1] * e_motor;
        x[D2] = x[D2] + o->Kk[D2][0] * e_link + o->Kk[D2][1] * e_motor;
        for (size_t r = 0U; r < 4U; r++) {
            x[r] = p[r] + o->Kk[r][0] * e_link + o->Kk[r][1] * e_motor;
        }
    }
    float sin_q1;
    float cos_q1;
    fj_sincos(x[Q1], &sin_q1, &cos_q1);
    x[FJ_OBS_N] = i;
    x[FJ_OBS_N + 1U] = -o->ag * cos_q1;
    rows_times(&o->MD[0][0], x, o->b, x_hat);
    x_hat[2] *= o->N; /* th, om to the motor side again */
    x_hat[3] *= o->N;
}

void fj_observer_disturbance(const fj_observer_t *o, float d[2])
{
    d[0] = o->x[D1];
    d[1] = o->x[D2];
}
