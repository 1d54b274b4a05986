#include "fj_loop.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <string.h>

#include "fj_params.h"

#define FJ_TWO_PI 6.28318531F

void fj_config_default(fj_config_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    memset(cfg, 0, sizeof *cfg);
    cfg->rate_hz = 1000.0F;
    cfg->law = (uint32_t)FJ_LAW_BACKSTEPPING;
    fj_controller_params_default(&cfg->controller);
    /* A conservative PID: the scenarios carry gains tuned for their arm (tools/tune_pid.py). */
    cfg->pid.kp_link = 1.0F;
    cfg->pid.ki_link = 0.0F;
    cfg->pid.kd_link = 0.0F;
    cfg->pid.kp_motor = 1.0F;
    cfg->pid.kd_motor = 0.0F;
    cfg->pid.kp_current = 1.0F;
    cfg->pid.ki_current = 0.0F;
    cfg->pid.i_max = 1.0F;
    /* Section IV: J1 = J2 = 40, Kt = 10, K = 30, L = 300, N = 1 (used only with scaling on). */
    cfg->nominal.K = 30.0F;
    cfg->nominal.J1 = 40.0F;
    cfg->nominal.N = 1.0F;
    cfg->nominal.Kt = 10.0F;
    cfg->nominal.J2 = 40.0F;
    cfg->nominal.L = 300.0F;
    cfg->nominal.R = 4.5F;
    cfg->nominal.Kb = 0.976F;
    cfg->nominal.F1 = 0.05F;
    cfg->nominal.F2 = 0.05F;
    cfg->nominal.m = 0.102F;
    cfg->nominal.d = 0.4F;
    cfg->nominal.g = 9.8F;
    fj_reference_params_default(&cfg->reference);
    cfg->sensors.encoder_cpr_link = 4096U;
    cfg->sensors.encoder_cpr_motor = 4096U;
    cfg->sensors.adc_bits = 12U;
    cfg->sensors.adc_range_a = 5.0F;
    cfg->estimator.omega_link = 1000.0F;
    cfg->estimator.omega_motor = 1000.0F;
    cfg->estimator.method = (uint32_t)FJ_EST_BACKWARD_EULER;
    cfg->estimator.obs_q_w1 = 1.0F;
    cfg->estimator.obs_q_w2 = 1.0F;
    cfg->estimator.obs_q_d1 = 100.0F;
    cfg->estimator.obs_q_d2 = 100.0F;
    cfg->estimator.obs_r_link = 0.29F; /* a uniform quantisation error has 1/sqrt(12) counts RMS */
    cfg->estimator.obs_r_motor = 0.29F;
}

static fj_chain_gains_t chain_gains(const fj_nominal_t *n)
{
    fj_chain_gains_t g;
    g.g2 = n->K / (n->J1 * n->N);
    g.g4 = n->Kt / n->J2;
    g.g5 = 1.0F / n->L;
    return g;
}

/* The chain gains the law works with: the nominal ones with scaling on, else 1 (fj_controller_init). */
static fj_chain_gains_t law_gains(const fj_config_t *cfg)
{
    const fj_chain_gains_t unit = {1.0F, 1.0F, 1.0F};
    return cfg->controller.scaling ? chain_gains(&cfg->nominal) : unit;
}

/* The robust law's nominal coefficients (fj_controller_model_t) in its coordinates. */
static fj_controller_model_t controller_model(const fj_nominal_t *n, const fj_chain_gains_t *g)
{
    fj_controller_model_t m;
    m.a1 = n->K / n->J1;
    m.f1 = n->F1 / n->J1;
    m.ag = n->m * n->g * n->d / n->J1;
    m.inv_N = 1.0F / n->N;
    m.b4 = g->g2 * n->K / (n->N * n->J2);
    m.f2 = n->F2 / n->J2;
    m.rl = n->R / n->L;
    m.eb = g->g4 * n->Kb / n->L;
    return m;
}

static void observer_of(const fj_config_t *cfg, fj_observer_model_t *m, fj_observer_noise_t *q)
{
    const fj_nominal_t *n = &cfg->nominal;
    m->K = n->K;
    m->J1 = n->J1;
    m->N = n->N;
    m->Kt = n->Kt;
    m->J2 = n->J2;
    m->F1 = n->F1;
    m->F2 = n->F2;
    m->mgd = n->m * n->g * n->d;
    const fj_estimator_params_t *e = &cfg->estimator;
    const float link = e->obs_r_link * FJ_TWO_PI / (float)cfg->sensors.encoder_cpr_link;
    const float motor = e->obs_r_motor * FJ_TWO_PI / ((float)cfg->sensors.encoder_cpr_motor * n->N);
    q->q_w1 = e->obs_q_w1;
    q->q_w2 = e->obs_q_w2;
    q->q_d1 = e->obs_q_d1;
    q->q_d2 = e->obs_q_d2;
    q->r_link = link * link;
    q->r_motor = motor * motor;
    q->delay_s = e->obs_delay_s;
}

/* The speed estimators' method: the observer mode keeps them (unused) as dirty derivatives. */
static uint32_t velocity_method(const fj_config_t *cfg)
{
    return (cfg->estimator.method == (uint32_t)FJ_EST_OBSERVER) ? (uint32_t)FJ_VEL_BACKWARD_EULER
                                                                : cfg->estimator.method;
}

/* Index of a parameter whose name is known to be in the table. */
static uint32_t param_index(const char *name)
{
    uint32_t index = 0U;
    (void)fj_param_find(name, &index);
    return index;
}

/* Maps a field named by fj_controller_check() to the parameter a user would change. */
static uint32_t controller_field_index(const char *field)
{
    static const char prefix[] = "controller.";
    char name[40];
    if ((field == NULL) || fj_name_equal(field, "Ts")) {
        return param_index("control.rate_hz");
    }
    if (field[0] == 'g') { /* g2, g4, g5 come from the nominal plant */
        return param_index((field[1] == '2') ? "nominal.K" : ((field[1] == '4') ? "nominal.Kt" : "nominal.L"));
    }
    memcpy(name, prefix, sizeof prefix - 1U);
    size_t i = 0U;
    for (; (field[i] != '\0') && (sizeof prefix + i < sizeof name); i++) {
        name[sizeof prefix - 1U + i] = field[i];
    }
    if (field[i] != '\0') { /* longer than any parameter's name */
        return param_index("control.rate_hz");
    }
    name[sizeof prefix - 1U + i] = '\0';
    return param_index(name);
}

/* The parts check_config() starts as it checks them: scratches for a check alone, the loop's own in
 * fj_loop_init(), so that each is started once there (the observer's design above all). */
typedef struct {
    fj_pid_t *pid;
    fj_velocity_t *vel_link;
    fj_velocity_t *vel_motor;
    fj_observer_t *obs; /* designed only when the configuration has the observer */
} loop_parts_t;

/* fj_config_check(), starting the PID, both speed estimators and (when the configuration has one) the
 * observer into *into. */
static fj_status_t check_config(const fj_config_t *cfg, uint32_t *bad_index, const loop_parts_t *into)
{
    uint32_t unused = 0U;
    uint32_t *bad = (bad_index != NULL) ? bad_index : &unused;
    *bad = 0U;
    if (cfg == NULL) {
        return FJ_ERR_NULL;
    }
    for (uint32_t i = 0U; i < fj_param_count(); i++) {
        float value = 0.0F;
        (void)fj_param_get(cfg, i, &value);
        const fj_status_t st = fj_param_validate(i, value);
        if (st != FJ_OK) {
            *bad = i;
            return st;
        }
    }
    const float Ts = 1.0F / cfg->rate_hz;
    const fj_chain_gains_t g = chain_gains(&cfg->nominal);
    const char *field = NULL;
    fj_status_t st = fj_controller_check(&cfg->controller, Ts, &g, &field);
    if (st != FJ_OK) {
        *bad = controller_field_index(field);
        return st;
    }
    if (cfg->controller.variant == (uint32_t)FJ_VARIANT_ROBUST) {
        /* the robust variant's model must be finite too (e.g. J1 = 1e-37 is not) */
        const fj_chain_gains_t used = law_gains(cfg);
        const fj_controller_model_t model = controller_model(&cfg->nominal, &used);
        st = fj_controller_check_model(&model);
        if (st != FJ_OK) {
            *bad = param_index("nominal.J1");
            return st;
        }
    }
    st = fj_pid_init(into->pid, &cfg->pid, cfg->nominal.N, cfg->controller.u_N, Ts);
    if (st != FJ_OK) {
        *bad = param_index("pid.kp_link"); /* the table's ranges already caught a single bad gain */
        return st;
    }
    st = fj_velocity_init(into->vel_link, cfg->estimator.omega_link, Ts, velocity_method(cfg));
    if (st != FJ_OK) {
        *bad = param_index("estimator.omega_link");
        return st;
    }
    st = fj_velocity_init(into->vel_motor, cfg->estimator.omega_motor, Ts, velocity_method(cfg));
    if (st != FJ_OK) {
        *bad = param_index("estimator.omega_motor");
        return st;
    }
    if (cfg->estimator.method == (uint32_t)FJ_EST_OBSERVER) {
        fj_observer_model_t om;
        fj_observer_noise_t on;
        observer_of(cfg, &om, &on);
        st = fj_observer_init(into->obs, &om, &on, Ts);
        if (st != FJ_OK) { /* no observer can be designed for this model and these weights */
            *bad = param_index("estimator.method");
            return st;
        }
    }
    return FJ_OK;
}

fj_status_t fj_config_check(const fj_config_t *cfg, uint32_t *bad_index)
{
    fj_pid_t pid;
    fj_velocity_t vel_link;
    fj_velocity_t vel_motor;
    fj_observer_t obs;
    const loop_parts_t scratch = {&pid, &vel_link, &vel_motor, &obs};
    return check_config(cfg, bad_index, &scratch);
}

fj_status_t fj_loop_init(fj_loop_t *loop, const fj_config_t *cfg)
{
    if ((loop == NULL) || (cfg == NULL)) {
        return FJ_ERR_NULL;
    }
    memset(loop, 0, sizeof *loop);
    const loop_parts_t parts = {&loop->pid, &loop->vel_link, &loop->vel_motor, &loop->obs};
    fj_status_t st = check_config(cfg, NULL, &parts); /* starts these parts: the observer designed once */
    if (st != FJ_OK) {
        loop->last_status = st;
        return st;
    }
    loop->method = cfg->estimator.method;
    loop->law = cfg->law;
    const float Ts = 1.0F / cfg->rate_hz;
    const fj_chain_gains_t g = chain_gains(&cfg->nominal);
    st = fj_controller_init(&loop->ctrl, &cfg->controller, Ts, &g);
    if ((st == FJ_OK) && (cfg->controller.variant == (uint32_t)FJ_VARIANT_ROBUST)) {
        const fj_chain_gains_t used = law_gains(cfg);
        const fj_controller_model_t model = controller_model(&cfg->nominal, &used);
        st = fj_controller_set_model(&loop->ctrl, &model);
    }
    if (st == FJ_OK) {
        st = fj_reference_init(&loop->ref, &cfg->reference, Ts);
    }
    loop->rad_per_count_link = FJ_TWO_PI / (float)cfg->sensors.encoder_cpr_link;
    loop->rad_per_count_motor = FJ_TWO_PI / (float)cfg->sensors.encoder_cpr_motor;
    loop->adc_codes = (uint32_t)(1UL << cfg->sensors.adc_bits);
    loop->adc_zero = (float)(1UL << (cfg->sensors.adc_bits - 1U));
    loop->amps_per_code = 2.0F * cfg->sensors.adc_range_a / (float)(1UL << cfg->sensors.adc_bits);
    loop->last_status = st;
    loop->ready = (st == FJ_OK);
    return st;
}

/* b - a counts as a float: exact from integer counts (int64 cannot overflow for any two int32),
 * converted without the soft-float int64 helper (__aeabi_l2f); a difference beyond int32 (a jump of
 * 2^31 counts, never a real encoder's) is the difference of the two counts as floats. */
static float count_delta(int32_t b, int32_t a)
{
    const int64_t d = (int64_t)b - (int64_t)a;
    if ((d >= (int64_t)INT32_MIN) && (d <= (int64_t)INT32_MAX)) {
        return (float)(int32_t)d;
    }
    return (float)b - (float)a;
}

fj_status_t fj_loop_step(fj_loop_t *loop, const fj_sensor_sample_t *raw, float *u)
{
    if (u == NULL) {
        return FJ_ERR_NULL;
    }
    *u = 0.0F;
    if ((loop == NULL) || (raw == NULL)) {
        return FJ_ERR_NULL;
    }
    if (!loop->ready) {
        return FJ_ERR_NOT_READY;
    }
    const float Ts = loop->ctrl.Ts;
    loop->t = (float)loop->k * Ts;
    /* Encoders count edges: the angle is the centre of the current count interval. */
    loop->x[0] = ((float)raw->link_counts + 0.5F) * loop->rad_per_count_link;
    loop->x[2] = ((float)raw->motor_counts + 0.5F) * loop->rad_per_count_motor;
    const bool current_ok = (uint32_t)raw->current_code < loop->adc_codes;
    if (current_ok) {
        loop->x[4] = ((float)raw->current_code - loop->adc_zero) * loop->amps_per_code;
    }
    if (loop->method == (uint32_t)FJ_EST_OBSERVER) {
        /* the estimate replaces the measured angles (passed by value); a bad ADC code: the last good
         * current stands in for this period */
        fj_observer_step(&loop->obs, loop->x[0], loop->x[2], loop->x[4], loop->x);
        fj_observer_disturbance(&loop->obs, loop->d_hat);
    } else if (loop->k > 0U) {
        loop->x[1] = fj_velocity_step(&loop->vel_link,
                                      count_delta(raw->link_counts, loop->prev_link_counts) * loop->rad_per_count_link);
        loop->x[3] = fj_velocity_step(&loop->vel_motor, count_delta(raw->motor_counts, loop->prev_motor_counts) *
                                                            loop->rad_per_count_motor);
    }
    loop->prev_link_counts = raw->link_counts;
    loop->prev_motor_counts = raw->motor_counts;
    fj_reference_step(&loop->ref, loop->x[0], &loop->y_r, &loop->y_r_dot);
    fj_status_t st = FJ_ERR_RANGE;
    if (current_ok) {
        st = (loop->law == (uint32_t)FJ_LAW_PID)
                 ? fj_pid_step(&loop->pid, loop->y_r, loop->y_r_dot, loop->x, u)
                 : fj_controller_step(&loop->ctrl, loop->y_r, loop->y_r_dot, loop->x, u);
    }
    /* A bad ADC code gives 0 V for this period only; time and the speed estimates still advance. */
    loop->u = *u;
    loop->last_status = st;
    loop->k++;
    return st;
}

float fj_loop_observer_gain(const fj_loop_t *loop, uint32_t row, uint32_t col)
{
    if ((loop == NULL) || !loop->obs.ready || (row >= FJ_OBS_N) || (col >= FJ_OBS_M)) {
        return 0.0F;
    }
    return loop->obs.Kk[row][col];
}

void fj_loop_sizes(size_t *config_size, size_t *loop_size)
{
    if (config_size != NULL) {
        *config_size = sizeof(fj_config_t);
    }
    if (loop_size != NULL) {
        *loop_size = sizeof(fj_loop_t);
    }
}
