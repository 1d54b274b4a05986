#include "fj_pid.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

static float clamp(float v, float limit) { return (v > limit) ? limit : ((v < -limit) ? -limit : v); }

fj_status_t fj_pid_init(fj_pid_t *pid, const fj_pid_params_t *p, float N, float u_N, float Ts)
{
    if ((pid == NULL) || (p == NULL)) {
        return FJ_ERR_NULL;
    }
    memset(pid, 0, sizeof *pid);
    const float non_negative[] = {p->kp_link, p->ki_link, p->kd_link, p->kp_motor, p->kd_motor, p->ki_current};
    const float positive[] = {p->kp_current, p->i_max, N, u_N, Ts};
    for (size_t i = 0U; i < sizeof non_negative / sizeof non_negative[0]; i++) {
        if (!isfinite(non_negative[i])) {
            return FJ_ERR_NOT_FINITE;
        }
        if (non_negative[i] < 0.0F) {
            return FJ_ERR_RANGE;
        }
    }
    for (size_t i = 0U; i < sizeof positive / sizeof positive[0]; i++) {
        if (!isfinite(positive[i])) {
            return FJ_ERR_NOT_FINITE;
        }
        if (positive[i] <= 0.0F) {
            return FJ_ERR_RANGE;
        }
    }
    pid->p = *p;
    pid->N = N;
    pid->u_N = u_N;
    pid->Ts = Ts;
    pid->ready = true;
    return FJ_OK;
}

fj_status_t fj_pid_step(fj_pid_t *pid, float y_r, float y_r_dot, const float x[5], float *u)
{
    if (u == NULL) {
        return FJ_ERR_NULL;
    }
    *u = 0.0F;
    if ((pid == NULL) || (x == NULL)) {
        return FJ_ERR_NULL;
    }
    if (!pid->ready) {
        return FJ_ERR_NOT_READY;
    }
    if (!isfinite(y_r) || !isfinite(y_r_dot) || !isfinite(x[0]) || !isfinite(x[1]) || !isfinite(x[2]) ||
        !isfinite(x[3]) || !isfinite(x[4])) {
        return FJ_ERR_NOT_FINITE;
    }
    const fj_pid_params_t *p = &pid->p;
    const float e = y_r - x[0];
    const float m_ref = y_r + p->kp_link * e + p->ki_link * pid->int_link + p->kd_link * (y_r_dot - x[1]);
    const float i_unclipped = p->kp_motor * (m_ref - x[2] / pid->N) + p->kd_motor * (y_r_dot - x[3] / pid->N);
    const float i_ref = clamp(i_unclipped, p->i_max);
    const float e_i = i_ref - x[4];
    const float u_unclipped = p->kp_current * e_i + p->ki_current * pid->int_current;
    /* Finite inputs can still overflow (x2 / N with a tiny N, 0 * inf, a diverged integrator):
     * a non-finite intermediate is a numeric fault, 0 V, the states left as they were. */
    if (!isfinite(i_unclipped) || !isfinite(u_unclipped)) {
        return FJ_ERR_NUMERIC;
    }
    const float out = clamp(u_unclipped, pid->u_N);
    /* Anti-windup: an integrator moves only while the loop it feeds is not clipped. */
    if (fabsf(i_unclipped) <= p->i_max) {
        pid->int_link += pid->Ts * e;
    }
    if (fabsf(u_unclipped) <= pid->u_N) {
        pid->int_current += pid->Ts * e_i;
    }
    pid->i_ref = i_ref;
    *u = out;
    return FJ_OK;
}
