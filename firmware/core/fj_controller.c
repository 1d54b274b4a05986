#include "fj_controller.h"

#include <float.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "fj_trig.h"

void fj_controller_params_default(fj_controller_params_t *p)
{
    if (p == NULL) {
        return;
    }
    /* Section IV: eqs. (62)-(74). */
    p->c1 = 100.0F;
    p->c2 = 13.0F;
    p->c3 = 100.0F;
    p->c4 = 10.0F;
    p->c5 = 10.0F;
    p->eta2 = 2.0F;
    p->eta4 = 1.0F;
    p->eta5 = 1.0F;
    p->sigma2 = 50.0F;
    p->sigma4 = 50.0F;
    p->sigma5 = 50.0F;
    p->omega = 200.0F;
    p->zeta = 0.9F;
    p->lpf_omega = 1.0F;
    p->u_N = 10.0F;
    p->discretisation = (uint32_t)FJ_DISC_EULER;
    p->scaling = false;
    p->fls = true;
    p->lambda_comp = true;
    p->variant = (uint32_t)FJ_VARIANT_PAPER;
    p->theta_max = 1.0F;
    p->ff5 = 0.5F;
    p->lambda_rate = 1.0F;
}

static bool positive(float x) { return isfinite(x) && (x > 0.0F); }

/* FJ_OK if x is finite and > 0, else the status for it with *bad = name. */
static fj_status_t check_positive(float x, const char *name, const char **bad)
{
    if (positive(x)) {
        return FJ_OK;
    }
    *bad = name;
    return isfinite(x) ? FJ_ERR_RANGE : FJ_ERR_NOT_FINITE;
}

/* The robust variant's own parameters (checked whatever the variant, so a switch is always valid). */
static fj_status_t check_robust(const fj_controller_params_t *p, const char **bad)
{
    if (p->variant > (uint32_t)FJ_VARIANT_ROBUST) {
        *bad = "variant";
        return FJ_ERR_RANGE;
    }
    fj_status_t st = check_positive(p->theta_max, "theta_max", bad);
    st = (st == FJ_OK) ? check_positive(p->lambda_rate, "lambda_rate", bad) : st;
    if ((st == FJ_OK) && (!isfinite(p->ff5) || (p->ff5 < 0.0F) || (p->ff5 > 1.0F))) {
        *bad = "ff5";
        return isfinite(p->ff5) ? FJ_ERR_RANGE : FJ_ERR_NOT_FINITE;
    }
    return st;
}

/* The members that must be finite and > 0, c1 to u_N: the first floats of fj_controller_params_t, in
 * this order (the array below fails to compile if they move), by the names fj_controller_check()
 * reports; bit i of POSITIVE_RATES: member i is also the rate k of a forward Euler update
 * y' = -k y + ..., stable only for k Ts < 2 (c_i for r_i in 24-56, sigma_j for theta_j in 33-57). */
static const char *const positive_names[] = {"c1",     "c2",     "c3",     "c4",    "c5",   "eta2",      "eta4", "eta5",
                                             "sigma2", "sigma4", "sigma5", "omega", "zeta", "lpf_omega", "u_N"};
#define FJ_POSITIVE_COUNT (sizeof positive_names / sizeof positive_names[0])
#define POSITIVE_RATES    0x071FU /* c1..c5, sigma2..sigma5 */
typedef char positive_block_is_contiguous
    [(offsetof(fj_controller_params_t, u_N) == (FJ_POSITIVE_COUNT - 1U) * sizeof(float)) ? 1 : -1];

/* Member i of the block above. */
static float positive_member(const fj_controller_params_t *p, size_t i)
{
    return *(const float *)(const void *)((const unsigned char *)p + i * sizeof(float));
}

/* Every rate k of a forward Euler update at Ts: FJ_ERR_UNSTABLE unless k Ts < 2. */
static fj_status_t check_rates(const fj_controller_params_t *p, float Ts, const char **bad)
{
    for (size_t i = 0U; i < FJ_POSITIVE_COUNT; i++) {
        if ((((POSITIVE_RATES >> i) & 1U) != 0U) && (positive_member(p, i) * Ts >= 2.0F)) {
            *bad = positive_names[i];
            return FJ_ERR_UNSTABLE;
        }
    }
    /* the paper's lambda has rate 1 (its limit is the Ts check of fj_controller_check); the robust one its own */
    if ((p->variant == (uint32_t)FJ_VARIANT_ROBUST) && (p->lambda_rate * Ts >= 2.0F)) {
        *bad = "lambda_rate";
        return FJ_ERR_UNSTABLE;
    }
    return FJ_OK;
}

fj_status_t fj_controller_check(const fj_controller_params_t *p, float Ts, const fj_chain_gains_t *g,
                                const char **field)
{
    const char *unused = NULL;
    const char **bad = (field != NULL) ? field : &unused;
    *bad = NULL;
    if ((p == NULL) || (g == NULL)) {
        return FJ_ERR_NULL;
    }
    fj_status_t st = FJ_OK;
    for (size_t i = 0U; (st == FJ_OK) && (i < FJ_POSITIVE_COUNT); i++) {
        st = check_positive(positive_member(p, i), positive_names[i], bad);
    }
    st = (st == FJ_OK) ? check_positive(Ts, "Ts", bad) : st;
    if (p->scaling) { /* the chain gains matter only with scaling on */
        st = (st == FJ_OK) ? check_positive(g->g2, "g2", bad) : st;
        st = (st == FJ_OK) ? check_positive(g->g4, "g4", bad) : st;
        st = (st == FJ_OK) ? check_positive(g->g5, "g5", bad) : st;
    }
    if (st != FJ_OK) {
        return st;
    }
    if (p->zeta > 1.0F) {
        *bad = "zeta";
        return FJ_ERR_RANGE;
    }
    st = check_robust(p, bad);
    if (st != FJ_OK) {
        return st;
    }
    if (p->discretisation > (uint32_t)FJ_DISC_TUSTIN) {
        *bad = "discretisation";
        return FJ_ERR_RANGE;
    }
    st = check_rates(p, Ts, bad);
    if (st != FJ_OK) {
        return st;
    }
    fj_filter2_coef_t scratch; /* the filters' own design checks (Euler: omega Ts < 2 zeta) */
    st = fj_filter2_design(&scratch, p->omega, p->zeta, Ts, (fj_disc_t)p->discretisation);
    if (st != FJ_OK) {
        *bad = "omega";
        return st;
    }
    st = fj_filter2_design(&scratch, p->lpf_omega, FJ_BUTTERWORTH_ZETA, Ts, (fj_disc_t)p->discretisation);
    if (st != FJ_OK) {
        *bad = "lpf_omega";
        return st;
    }
    if ((Ts >= 2.0F) || (p->scaling && !positive(p->u_N * g->g2 * g->g4 * g->g5))) {
        *bad = (Ts >= 2.0F) ? "Ts" : "g5"; /* lambda's own rate is 1; u_N G must be a float */
        return FJ_ERR_RANGE;
    }
    return FJ_OK;
}

fj_status_t fj_controller_init(fj_controller_t *c, const fj_controller_params_t *p, float Ts,
                               const fj_chain_gains_t *gains)
{
    if ((c == NULL) || (p == NULL) || (gains == NULL)) {
        return FJ_ERR_NULL;
    }
    memset(c, 0, sizeof *c); /* theta, r, lambda and filter states start at 0 (NOTES.md item 4) */
    fj_status_t st = fj_controller_check(p, Ts, gains, NULL);
    if (st != FJ_OK) {
        return st;
    }
    const fj_disc_t disc = (fj_disc_t)p->discretisation;
    st = fj_filter2_design(&c->cf_coef, p->omega, p->zeta, Ts, disc);
    if (st != FJ_OK) {
        return st;
    }
    st = fj_filter2_design(&c->lpf_coef, p->lpf_omega, FJ_BUTTERWORTH_ZETA, Ts, disc);
    if (st != FJ_OK) {
        return st;
    }
    c->p = *p;
    c->Ts = Ts;
    if (p->scaling) {
        c->g = *gains;
    } else {
        c->g.g2 = 1.0F;
        c->g.g4 = 1.0F;
        c->g.g5 = 1.0F;
    }
    c->G = c->g.g2 * c->g.g4 * c->g.g5;
    c->v_max = p->u_N * c->G;
    c->ready = true;
    return FJ_OK;
}

fj_status_t fj_controller_check_model(const fj_controller_model_t *m)
{
    if (m == NULL) {
        return FJ_ERR_NULL;
    }
    const float k[] = {m->a1, m->f1, m->ag, m->inv_N, m->b4, m->f2, m->rl, m->eb};
    for (size_t i = 0U; i < sizeof k / sizeof k[0]; i++) {
        if (!isfinite(k[i])) {
            return FJ_ERR_NOT_FINITE;
        }
    }
    return FJ_OK;
}

fj_status_t fj_controller_set_model(fj_controller_t *c, const fj_controller_model_t *m)
{
    if (c == NULL) {
        return FJ_ERR_NULL;
    }
    const fj_status_t st = fj_controller_check_model(m);
    if (st == FJ_OK) {
        c->m = *m;
    }
    return st;
}

static float sat(float v, float v_max) /* (5) */ { return (v > v_max) ? v_max : ((v < -v_max) ? -v_max : v); }

/* theta_j' = eta_j v_j phi_j - sigma_j theta_j (33, 48, 57), one Euler step, then clamped to |theta_j[l]| <= box:
 * the robust variant's projection (box = theta_max; step = 0 while the command saturates: the error then is
 * not the law's), or nothing for the paper's law (box = infinity, which passes every value and NaN as it is).
 * ev = eta_j v_j; only the first `rules` entries are in use, the others are copied. Returns 0 * the sum of
 * the new values: NaN unless all are finite. */
static float adapt(const float theta[FJ_FLS_RULES], const float phi[FJ_FLS_RULES], size_t rules, float ev, float sigma,
                   float step, float box, float next[FJ_FLS_RULES])
{
    const float low = -box;
    float acc = 0.0F;
    for (size_t l = 0U; l < rules; l++) {
        const float t = theta[l] + step * (ev * phi[l] - sigma * theta[l]);
        next[l] = (t > box) ? box : ((t < low) ? low : t);
        acc += 0.0F * next[l];
    }
    for (size_t l = rules; l < FJ_FLS_RULES; l++) {
        next[l] = theta[l]; /* not in use: as it was (0) */
    }
    return acc;
}

/* The approximators' outputs theta_j . phi_j and squared norms theta_j . theta_j (for telemetry), j = 2, 4, 5,
 * in one pass over the first `rules` entries (the others are 0). */
static void approximate(const fj_controller_t *c, const float phi2[FJ_FLS_RULES], const float phi4[FJ_FLS_RULES],
                        const float phi5[FJ_FLS_RULES], size_t rules, float out[3], float square[3])
{
    float d2 = 0.0F;
    float d4 = 0.0F;
    float d5 = 0.0F;
    float q2 = 0.0F;
    float q4 = 0.0F;
    float q5 = 0.0F;
    for (size_t l = 0U; l < rules; l++) {
        d2 += c->theta2[l] * phi2[l];
        q2 += c->theta2[l] * c->theta2[l];
        d4 += c->theta4[l] * phi4[l];
        q4 += c->theta4[l] * c->theta4[l];
        d5 += c->theta5[l] * phi5[l];
        q5 += c->theta5[l] * c->theta5[l];
    }
    out[0] = d2;
    out[1] = d4;
    out[2] = d5;
    square[0] = q2;
    square[1] = q4;
    square[2] = q5;
}

static float tau(float v, float v_max) /* (6) */ { return v_max * fj_tanh(v / v_max); }

/* 0 * a is +-0 for every finite a and NaN for an infinite or NaN one, so a sum of such terms is finite
 * exactly when all the a are: one test for many values, no branch per value. */
static float zero_if_finite(float a, float b) { return 0.0F * a + 0.0F * b; }

/* The robust variant's nominal terms (docs/controller.md): what steps 2, 4 and 5 cancel, and the
 * derivatives with which the first two bypass their command filters. */
typedef struct {
    float ff2, ff2_dot; /* f2 = -a1 x1 - f1 x2 - ag cos x1; f2' with x2' = z3 + f2 */
    float ff4, ff4_dot; /* f4 = b4 (x1 - x3/N) - f2 z4; f4' with z4' = z5 + f4 */
    float ff5;          /* the fraction ff5 of f5 = -rl z5 - eb z4 */
} fj_terms_t;

/* Robust: the nominal terms, and with the approximators on their linear regressors, replacing the
 * paper's FLS (which depends only on the sum of its inputs and cannot represent the spring or gravity):
 *   phi2 = (a1 (x1 - x3/N), ag cos x1, x2, ag)    spring, gravity, friction, bias
 *   phi4 = (b4 (x1 - x3/N), z5, z4, b4/10)        spring reaction, Kt/J2, friction, bias
 *   phi5 = (rl z5, eb z4, w_{k-1}, G)             resistance, back-emf, input gain (1/L), a 1 V bias */
static void robust_terms(const fj_controller_t *c, const float x[5], const float z[5], float phi2[FJ_FLS_RULES],
                         float phi4[FJ_FLS_RULES], float phi5[FJ_FLS_RULES], fj_terms_t *t)
{
    const fj_controller_model_t *m = &c->m;
    const float twist = x[0] - x[2] * m->inv_N; /* x1 - x3/N, the spring's deflection */
    float sin_x1;
    float cos_x1;
    fj_sincos(x[0], &sin_x1, &cos_x1);
    t->ff2 = -m->a1 * x[0] - m->f1 * x[1] - m->ag * cos_x1;
    t->ff2_dot = -m->a1 * x[1] - m->f1 * (z[2] + t->ff2) + m->ag * sin_x1 * x[1];
    t->ff4 = m->b4 * twist - m->f2 * z[3];
    t->ff4_dot = m->b4 * (x[1] - x[3] * m->inv_N) - m->f2 * (z[4] + t->ff4);
    t->ff5 = c->p.ff5 * (-m->rl * z[4] - m->eb * z[3]);
    if (c->p.fls) { /* four regressors: the fifth of the paper's five rules is not used (its theta stays 0) */
        phi2[0] = m->a1 * twist;
        phi2[1] = m->ag * cos_x1;
        phi2[2] = x[1];
        phi2[3] = m->ag;
        phi4[0] = m->b4 * twist;
        phi4[1] = z[4];
        phi4[2] = z[3];
        phi4[3] = 0.1F * m->b4;
        phi5[0] = m->rl * z[4];
        phi5[1] = m->eb * z[3];
        phi5[2] = c->w_prev;
        phi5[3] = c->G;
    }
}

/* The paper's five-rule FLS (12): phi2(z1, z2, x3f), phi4(z1..z4, x5f), phi5(z1..z5, uf). */
static void paper_basis(const fj_controller_signals_t *s, float phi2[FJ_FLS_RULES], float phi4[FJ_FLS_RULES],
                        float phi5[FJ_FLS_RULES])
{
    const float in2[3] = {s->z[0], s->z[1], s->x3f};
    const float in4[5] = {s->z[0], s->z[1], s->z[2], s->z[3], s->x5f};
    const float in5[6] = {s->z[0], s->z[1], s->z[2], s->z[3], s->z[4], s->uf};
    fj_fuzzy_basis(in2, 3U, phi2);
    fj_fuzzy_basis(in4, 5U, phi4);
    fj_fuzzy_basis(in5, 6U, phi5);
}

/* The approximators' inputs and regressors, and the robust variant's nominal terms, of this step (uf
 * is fed one sample late, docs/controller.md). The LPFs (stepped into lpf = x3, x5, u) feed only the
 * paper's basis: with the robust variant or the FLS off they are not stepped and read 0. */
static void approximators(const fj_controller_t *c, const float x[5], fj_controller_signals_t *s, fj_filter2_t lpf[3],
                          float phi2[FJ_FLS_RULES], float phi4[FJ_FLS_RULES], float phi5[FJ_FLS_RULES], fj_terms_t *t)
{
    const bool robust = (c->p.variant == (uint32_t)FJ_VARIANT_ROBUST);
    s->x3f = 0.0F;
    s->x5f = 0.0F;
    s->uf = 0.0F;
    if (robust) {
        robust_terms(c, x, s->z, phi2, phi4, phi5, t);
    } else {
        t->ff2 = 0.0F;
        t->ff2_dot = 0.0F;
        t->ff4 = 0.0F;
        t->ff4_dot = 0.0F;
        t->ff5 = 0.0F;
    }
    if (!robust && c->p.fls) {
        float rate; /* the LPFs' derivative outputs are not used */
        fj_filter2_step(&c->lpf_x3, &lpf[0], &c->lpf_coef, s->z[2], false, &s->x3f, &rate);
        fj_filter2_step(&c->lpf_x5, &lpf[1], &c->lpf_coef, s->z[4], false, &s->x5f, &rate);
        fj_filter2_step(&c->lpf_u, &lpf[2], &c->lpf_coef, c->w_prev, false, &s->uf, &rate);
        paper_basis(s, phi2, phi4, phi5);
    }
}

fj_status_t fj_controller_step(fj_controller_t *c, float y_r, float y_r_dot, const float x[5], float *u)
{
    if (u == NULL) {
        return FJ_ERR_NULL;
    }
    *u = 0.0F;
    if ((c == NULL) || (x == NULL)) {
        return FJ_ERR_NULL;
    }
    if (!c->ready) {
        return FJ_ERR_NOT_READY;
    }
    const fj_controller_params_t *p = &c->p;
    fj_controller_signals_t s;
    /* Every state advances into a local next state (filters from c into cf and lpf, r_next, theta, lambda), committed
     * only once every new value is finite: a failed step leaves the controller as it was. */
    fj_filter2_t cf[4]; /* the filters' next states, from c->cf */
    float phi2[FJ_FLS_RULES];
    float phi4[FJ_FLS_RULES];
    float phi5[FJ_FLS_RULES];
    fj_terms_t t;
    const bool robust = (p->variant == (uint32_t)FJ_VARIANT_ROBUST);

    /* Unit-gain coordinates (NOTES.md): z = (x1, x2, g2 x3, g2 x4, g2 g4 x5). */
    s.z[0] = x[0];
    s.z[1] = x[1];
    s.z[2] = c->g.g2 * x[2];
    s.z[3] = c->g.g2 * x[3];
    s.z[4] = c->g.g2 * c->g.g4 * x[4];
    memcpy(s.r, c->r, sizeof s.r);
    s.lambda = c->lambda;
    const bool lpfs = !robust && p->fls; /* the LPFs feed only the paper's basis */
    fj_filter2_t lpf[3];                 /* their next states, from c->lpf_x3, lpf_x5, lpf_u */
    approximators(c, x, &s, lpf, phi2, phi4, phi5, &t);
    /* the approximators' entries in use: the paper's five rules, the robust variant's four regressors,
     * none with the FLS off (theta stays 0: its output and norm are 0) */
    const size_t rules = !p->fls ? 0U : (robust ? (FJ_FLS_RULES - 1U) : FJ_FLS_RULES);
    float fls[3];
    float sq[3];
    approximate(c, phi2, phi4, phi5, rules, fls, sq);
    const float fls2 = fls[0];
    const float fls4 = fls[1];
    const float fls5 = fls[2];
    s.theta_norm[0] = sqrtf(sq[0]);
    s.theta_norm[1] = sqrtf(sq[1]);
    s.theta_norm[2] = sqrtf(sq[2]);

    /* Step 1 */
    s.lam[0] = s.z[0] - y_r;                  /* (16) */
    s.ve[0] = s.lam[0] - s.r[0];              /* (17) */
    s.alpha[0] = -p->c1 * s.lam[0] + y_r_dot; /* (23) */
    /* Robust: y_r' bypasses command filter 1 with y_r'' (a difference of the reference's own y_r',
     * noise-free), as the nominal terms of steps 2 and 4 bypass theirs. */
    const float bypass1 = robust ? y_r_dot : 0.0F;
    const float bypass1_dot = (robust && (c->steps > 0U)) ? (y_r_dot - c->y_r_dot_prev) / c->Ts : 0.0F;
    fj_filter2_step(&c->cf[0], &cf[0], &c->cf_coef, s.alpha[0] - bypass1, true, &s.xc[0], &s.xc_dot[0]); /* (18-19) */
    s.xc[0] += bypass1;
    s.xc_dot[0] += bypass1_dot;
    /* Step 2; robust: -ff2 (the nominal f2) added, and it bypasses command filter 2 with its exact
     * derivative, the filter seeing only the feedback part: its lag of the spring term was the tracking
     * error (r1 = 0.0073 of lam1 = 0.0078 rad, docs/controller.md). */
    s.lam[1] = s.z[1] - s.xc[0];
    s.ve[1] = s.lam[1] - s.r[1];
    s.alpha[1] = -p->c2 * s.lam[1] - t.ff2 - fls2 - 0.5F * s.ve[1] - s.ve[0] + s.xc_dot[0]; /* (31) */
    fj_filter2_step(&c->cf[1], &cf[1], &c->cf_coef, s.alpha[1] + t.ff2, true, &s.xc[1], &s.xc_dot[1]);
    s.xc[1] -= t.ff2;
    s.xc_dot[1] -= t.ff2_dot;
    /* Step 3 */
    s.lam[2] = s.z[2] - s.xc[1];
    s.ve[2] = s.lam[2] - s.r[2];
    s.alpha[2] = -p->c3 * s.lam[2] - s.ve[1] + s.xc_dot[1]; /* (38) */
    fj_filter2_step(&c->cf[2], &cf[2], &c->cf_coef, s.alpha[2], true, &s.xc[2], &s.xc_dot[2]);
    /* Step 4; robust: -ff4 added and bypassing command filter 4 likewise */
    s.lam[3] = s.z[3] - s.xc[2];
    s.ve[3] = s.lam[3] - s.r[3];
    s.alpha[3] = -p->c4 * s.lam[3] - s.ve[2] - 0.5F * s.ve[3] - t.ff4 - fls4 + s.xc_dot[2]; /* (46) */
    fj_filter2_step(&c->cf[3], &cf[3], &c->cf_coef, s.alpha[3] + t.ff4, true, &s.xc[3], &s.xc_dot[3]);
    s.xc[3] -= t.ff4;
    s.xc_dot[3] -= t.ff4_dot;
    /* Step 5 */
    s.lam[4] = s.z[4] - s.xc[3] - s.lambda; /* (16) */
    s.ve[4] = s.lam[4] - s.r[4];
    s.v = -p->c5 * s.lam[4] - s.ve[3] - t.ff5 - fls5 - s.ve[4] - s.lambda + s.xc_dot[3]; /* (55) */
    s.w = sat(s.v, c->v_max);                                                            /* (5) */
    const float u_out = sat(s.w / c->G, p->u_N); /* the division may round a hair above u_N: clamp again */

    /* Derivatives of the states, all from this step's values. */
    /* Step 5 (below eq. 50): lambda' = -lambda + (tau(v) - v). Robust variant: lambda' = -lambda_rate lambda +
     * (sat(v) - v), zero unless the command saturates; tau(v) - v is not, and with the paper's unit rate the
     * start-up saturation left lambda at -2e5 (2.3 A of current demand) 4 s later: RMS 0.27 rad against 0.0012
     * without lambda, ideal sensors at 10 kHz (docs/controller.md). */
    const float lambda_dot = !p->lambda_comp ? 0.0F
                                             : (robust ? (-p->lambda_rate * s.lambda + (s.w - s.v))
                                                       : (-s.lambda + (tau(s.v, c->v_max) - s.v)));
    const float Ts = c->Ts;
    float r_next[5];                                                               /* r_i + Ts r_i' */
    r_next[0] = s.r[0] + Ts * (-p->c1 * s.r[0] + s.r[1] + (s.xc[0] - s.alpha[0])); /* (24) */
    r_next[1] = s.r[1] + Ts * (-p->c2 * s.r[1] + s.r[2] + (s.xc[1] - s.alpha[1])); /* (32) */
    r_next[2] = s.r[2] + Ts * (-p->c3 * s.r[2] + s.r[3] + (s.xc[2] - s.alpha[2])); /* (39) */
    r_next[3] = s.r[3] + Ts * (-p->c4 * s.r[3] + s.r[4] + (s.xc[3] - s.alpha[3])); /* (47) */
    r_next[4] = s.r[4] + Ts * (-p->c5 * s.r[4]);                                   /* (56) */
    float acc = zero_if_finite(s.v, u_out) + zero_if_finite(r_next[0], r_next[1]) +
                zero_if_finite(r_next[2], r_next[3]) + 0.0F * r_next[4]; /* NaN unless every new value is finite */
    float theta2[FJ_FLS_RULES];
    float theta4[FJ_FLS_RULES];
    float theta5[FJ_FLS_RULES];
    const bool frozen = robust && ((s.v > c->v_max) || (s.v < -c->v_max)); /* saturated: no adaptation */
    const float step = frozen ? 0.0F : Ts;
    const float box = robust ? p->theta_max : INFINITY;
    acc += adapt(c->theta2, phi2, rules, p->eta2 * s.ve[1], p->sigma2, step, box, theta2); /* (33, 48, 57) */
    acc += adapt(c->theta4, phi4, rules, p->eta4 * s.ve[3], p->sigma4, step, box, theta4);
    acc += adapt(c->theta5, phi5, rules, p->eta5 * s.ve[4], p->sigma5, step, box, theta5);
    const float lambda_next = s.lambda + Ts * lambda_dot;
    acc += 0.0F * lambda_next;

    if (!isfinite(acc)) { /* every input reaches v: a non-finite one ends here too, and is told apart */
        const float in =
            zero_if_finite(y_r, y_r_dot) + zero_if_finite(x[0], x[1]) + zero_if_finite(x[2], x[3]) + 0.0F * x[4];
        return isfinite(in) ? FJ_ERR_NUMERIC : FJ_ERR_NOT_FINITE;
    }
    /* Commit. */
    memcpy(c->cf, cf, sizeof cf);
    if (lpfs) {
        c->lpf_x3 = lpf[0];
        c->lpf_x5 = lpf[1];
        c->lpf_u = lpf[2];
    }
    memcpy(c->r, r_next, sizeof r_next);
    memcpy(c->theta2, theta2, sizeof theta2);
    memcpy(c->theta4, theta4, sizeof theta4);
    memcpy(c->theta5, theta5, sizeof theta5);
    c->lambda = lambda_next;
    c->w_prev = s.w;
    c->y_r_dot_prev = y_r_dot;
    c->steps++;
    c->sig = s;
    *u = u_out;
    return FJ_OK;
}

/* Every |a[i]| <= bound (false for NaN; with bound FLT_MAX: every a[i] finite). */
static bool bounded(const float *a, size_t n, float bound)
{
    for (size_t i = 0U; i < n; i++) {
        if (!(fabsf(a[i]) <= bound)) {
            return false;
        }
    }
    return true;
}

bool fj_controller_invariants_hold(const fj_controller_t *c)
{
    if (c == NULL) {
        return false;
    }
    if (!c->ready) {
        return true;
    }
    const float box = (c->p.variant == (uint32_t)FJ_VARIANT_ROBUST) ? c->p.theta_max : FLT_MAX;
    return bounded(c->r, 5U, FLT_MAX) && bounded(&c->lambda, 1U, FLT_MAX) && bounded(c->theta2, FJ_FLS_RULES, box) &&
           bounded(c->theta4, FJ_FLS_RULES, box) && bounded(c->theta5, FJ_FLS_RULES, box) &&
           bounded(&c->w_prev, 1U, c->v_max);
}
