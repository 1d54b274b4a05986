/**
 * fj_controller: the command-filtered adaptive fuzzy backstepping law with actuator saturation
 * compensation (paper, Section III), one fixed-period step at a time.
 *
 * docs/controller.md gives the exact discrete algorithm; the equation numbers below are the
 * paper's. The caller owns every byte of state; nothing here allocates, blocks or prints.
 *
 * Usage: fill fj_controller_params_t (fj_controller_params_default() gives Section IV), call
 * fj_controller_init() once, then fj_controller_step() every Ts seconds.
 */
#ifndef FJ_CONTROLLER_H
#define FJ_CONTROLLER_H

#include <stdbool.h>
#include <stdint.h>

#include "fj_filter2.h"
#include "fj_fuzzy.h"
#include "fj_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Which law of the paper's structure (docs/controller.md). */
typedef enum {
    FJ_VARIANT_PAPER = 0, /**< the paper's law exactly: five-rule FLS, sigma-modification */
    FJ_VARIANT_ROBUST = 1 /**< nominal-model feedforward, linear-in-parameters regressors, projection */
} fj_variant_t;

/** Design parameters of the law. Defaults: Section IV, eqs. (62)-(74). */
typedef struct {
    float c1, c2, c3, c4, c5;     /**< backstepping gains (23, 31, 38, 46, 55), > 0 */
    float eta2, eta4, eta5;       /**< adaptation gains (33, 48, 57), > 0 */
    float sigma2, sigma4, sigma5; /**< sigma-modification (33, 48, 57), > 0 */
    float omega;                  /**< command-filter bandwidth (18-19), rad/s, > 0 */
    float zeta;                   /**< command-filter damping (18-19), in (0, 1] */
    float lpf_omega;              /**< Butterworth cut-off for x3f, x5f, uf (4), rad/s, > 0 */
    float u_N;                    /**< actuator saturation (5), V, > 0 */
    uint32_t discretisation;      /**< fj_disc_t of all second-order filters */
    bool scaling;                 /**< nominal-gain scaling (NOTES.md); false = paper's literal form */
    bool fls;                     /**< fuzzy approximators on; false = theta stays 0 (ablation) */
    bool lambda_comp;             /**< saturation auxiliary lambda on; false = baseline */
    uint32_t variant;             /**< fj_variant_t */
    float theta_max;              /**< robust: projection box |theta_j[l]| <= theta_max (normalised regressors) */
    float ff5;                    /**< robust: fraction of the nominal electrical terms cancelled in (55), [0, 1] */
    float lambda_rate;            /**< robust: lambda' = -lambda_rate lambda + (sat(v) - v), 1/s, > 0 */
} fj_controller_params_t;

/**
 * The nominal model's coefficients that the robust variant cancels (docs/controller.md), in the
 * law's coordinates: z2' = z3 - a1 x1 - f1 x2 - ag cos x1, z4' = z5 + b4 (x1 - x3/N) - f2 z4,
 * z5' = G u - rl z5 - eb z4. All zero (no feedforward) until fj_controller_set_model().
 */
typedef struct {
    float a1;    /**< K/J1 */
    float f1;    /**< F1/J1 */
    float ag;    /**< m g d/J1 */
    float inv_N; /**< 1/N */
    float b4;    /**< g2 K/(N J2) */
    float f2;    /**< F2/J2 */
    float rl;    /**< R/L */
    float eb;    /**< g4 Kb/L */
} fj_controller_model_t;

/** Nominal chain gains of the drive's plant model (NOTES.md): g2 = K/(J1 N), g4 = Kt/J2, g5 = 1/L. */
typedef struct {
    float g2, g4, g5;
} fj_chain_gains_t;

/** Everything the last step computed, for telemetry and tests (names as in docs/controller.md). */
typedef struct {
    float z[5];          /**< controller coordinates (x1, x2, g2 x3, g2 x4, g2 g4 x5) */
    float lam[5];        /**< lambda_1..lambda_5, tracking errors (16) */
    float ve[5];         /**< v_1..v_5, compensated tracking errors (17) */
    float alpha[4];      /**< alpha_1..alpha_4, virtual controls (23, 31, 38, 46) */
    float xc[4];         /**< x_{2,c}..x_{5,c}, command-filter outputs */
    float xc_dot[4];     /**< their derivatives omega kappa2 */
    float r[5];          /**< r_1..r_5 used in this step (24, 32, 39, 47, 56) */
    float lambda;        /**< saturation auxiliary used in this step */
    float x3f, x5f, uf;  /**< Butterworth-filtered FLS inputs (4) */
    float theta_norm[3]; /**< |theta_2|, |theta_4|, |theta_5| used in this step */
    float v;             /**< control law output (55), controller units */
    float w;             /**< sat(v) (5), controller units; the voltage is w / (g2 g4 g5) (fj_loop_t.u) */
} fj_controller_signals_t;

typedef struct {
    fj_controller_params_t p;
    float Ts;                   /**< sample time, s */
    fj_chain_gains_t g;         /**< 1, 1, 1 unless p.scaling */
    fj_controller_model_t m;    /**< robust variant's nominal model (fj_controller_set_model) */
    float G;                    /**< g2 g4 g5 */
    float v_max;                /**< saturation bound in controller units: u_N G */
    fj_filter2_coef_t cf_coef;  /**< command filters (18-19) */
    fj_filter2_coef_t lpf_coef; /**< Butterworth LPFs (4) */
    fj_filter2_t cf[4];         /**< command filters 1..4: alpha_i -> x_{i+1,c} */
    fj_filter2_t lpf_x3, lpf_x5, lpf_u;
    float r[5]; /**< compensating signals r_1..r_5 */
    float theta2[FJ_FLS_RULES], theta4[FJ_FLS_RULES], theta5[FJ_FLS_RULES];
    float lambda;       /**< saturation auxiliary, lambda' = -lambda + tau(v) - v */
    float w_prev;       /**< sat(v) of the previous step, input of the u_f filter */
    float y_r_dot_prev; /**< robust: y_r' of the previous step, for y_r'' by a difference */
    uint32_t steps;
    bool ready;
    fj_controller_signals_t sig;
} fj_controller_t;

/** Section IV of the paper: c = (100, 13, 100, 10, 10), eta = (2, 1, 1), sigma = 50, omega = 200,
 *  zeta = 0.9, omega_c = 1, u_N = 10 V, Euler, no scaling, FLS and lambda on. */
void fj_controller_params_default(fj_controller_params_t *p);

/**
 * Checks parameters without touching any state. On failure *field (if field is not NULL) names the
 * culprit: a member of fj_controller_params_t ("c1", "omega", ...), "Ts", or "g2"/"g4"/"g5".
 */
fj_status_t fj_controller_check(const fj_controller_params_t *p, float Ts, const fj_chain_gains_t *gains,
                                const char **field);

/**
 * Checks parameters (fj_controller_check), designs the filters, zeroes all states (theta, r, lambda, filters).
 * Returns FJ_ERR_NOT_FINITE / FJ_ERR_RANGE for a bad value, FJ_ERR_UNSTABLE when an Euler update
 * could not be stable at this Ts (c_i Ts >= 2, sigma_j Ts >= 2, omega Ts >= 2 zeta). On error the
 * controller is left not ready and every later step outputs 0 V.
 */
fj_status_t fj_controller_init(fj_controller_t *c, const fj_controller_params_t *p, float Ts,
                               const fj_chain_gains_t *gains);

/** FJ_OK if every coefficient of the model is finite, else FJ_ERR_NOT_FINITE (FJ_ERR_NULL for NULL). */
fj_status_t fj_controller_check_model(const fj_controller_model_t *m);

/**
 * Gives the robust variant its nominal model (the paper's variant ignores it). Call after
 * fj_controller_init(); fails as fj_controller_check_model() does, leaving the model as it was.
 */
fj_status_t fj_controller_set_model(fj_controller_t *c, const fj_controller_model_t *m);

/**
 * One sample: reference y_r and y_r' , measured x = (q1, q1', q2, q2', i) in SI units.
 * Writes the voltage to *u (|u| <= u_N). Non-finite inputs, or a non-finite result, give
 * *u = 0 and FJ_ERR_NOT_FINITE / FJ_ERR_NUMERIC; the states are then left as they were.
 */
fj_status_t fj_controller_step(fj_controller_t *c, float y_r, float y_r_dot, const float x[5], float *u);

/**
 * Self-check (as fj_drive_invariants_hold): false for NULL; true for a controller that is not ready
 * (it outputs 0 V); else every state (r, theta, lambda) is finite, the robust variant's theta lie in
 * their projection box (|theta_j[l]| <= theta_max), and the last output |sat(v)| <= u_N G.
 */
bool fj_controller_invariants_hold(const fj_controller_t *c);

#ifdef __cplusplus
}
#endif

#endif /* FJ_CONTROLLER_H */
