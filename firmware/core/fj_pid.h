/**
 * fj_pid: a cascaded PID position controller for the same joint, the baseline that the paper's
 * law is compared against (its Figs. 11-12 compare with another design; we compare with the
 * controller a drive would ship by default).
 *
 * Three loops, each the textbook form, inner loops collocated with the motor:
 *   link position:  e = y_r - q1
 *                   m_ref = y_r + kp_link e + ki_link int(e) + kd_link (y_r' - q1')    [rad, link side]
 *   motor position: i_ref = kp_motor (m_ref - q2/N) + kd_motor (y_r' - q2'/N), |i_ref| <= i_max
 *   current:        u = kp_current (i_ref - i) + ki_current int(i_ref - i),         |u| <= u_N
 * Integrators use forward Euler and stop integrating while their output is clipped (anti-windup).
 */
#ifndef FJ_PID_H
#define FJ_PID_H

#include <stdbool.h>

#include "fj_status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    float kp_link, ki_link, kd_link; /**< outer loop, 1, 1/s, s */
    float kp_motor, kd_motor;        /**< middle loop, A/rad, A s/rad */
    float kp_current, ki_current;    /**< inner loop, V/A, V/(A s) */
    float i_max;                     /**< current reference limit, A */
} fj_pid_params_t;

typedef struct {
    fj_pid_params_t p;
    float N;   /**< gear ratio (the drive's nominal value) */
    float u_N; /**< voltage limit, V */
    float Ts;
    float int_link;    /**< integral of the link error, rad s */
    float int_current; /**< integral of the current error, A s */
    float i_ref;       /**< last current reference, A */
    bool ready;
} fj_pid_t;

/** Gains >= 0 (kp_current, i_max, N, u_N, Ts > 0), all finite. N is the gear ratio and u_N the
 *  voltage limit (fj_config_t: nominal.N, controller.u_N). */
fj_status_t fj_pid_init(fj_pid_t *pid, const fj_pid_params_t *p, float N, float u_N, float Ts);

/** One sample; x = (q1, q1', q2, q2', i). Non-finite input: *u = 0 and FJ_ERR_NOT_FINITE. */
fj_status_t fj_pid_step(fj_pid_t *pid, float y_r, float y_r_dot, const float x[5], float *u);

#ifdef __cplusplus
}
#endif

#endif /* FJ_PID_H */
