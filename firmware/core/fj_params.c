#include "fj_params.h"

#include "fj_trig.h"

#include <math.h>
#include <stdbool.h>
#include <string.h>

#define CFG(member) offsetof(fj_config_t, member)
#define POS         FJ_PARAM_MIN_OPEN
#define BIG         1.0e9F

#define PARAM FJ_PARAM_ENTRY

/* The order is the core's index, append only, never reorder: the drive's parameter service serves
 * it by wire index, with its own table between entries 46 and 47 (firmware/drive/fj_drive_config.h). */
static const fj_param_info_t params[] = {
    PARAM("control.rate_hz", CFG(rate_hz), FJ_PARAM_FLOAT, 10.0F, 100000.0F, 0U, "Hz", "",
          "control rate; Ts = 1 / rate_hz"),
    PARAM("controller.c1", CFG(controller.c1), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "1/s", "",
          "gain of step 1 (23), r1 (24)"),
    PARAM("controller.c2", CFG(controller.c2), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "1/s", "",
          "gain of step 2 (31), r2 (32)"),
    PARAM("controller.c3", CFG(controller.c3), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "1/s", "",
          "gain of step 3 (38), r3 (39)"),
    PARAM("controller.c4", CFG(controller.c4), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "1/s", "",
          "gain of step 4 (46), r4 (47)"),
    PARAM("controller.c5", CFG(controller.c5), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "1/s", "",
          "gain of step 5 (55), r5 (56)"),
    PARAM("controller.eta2", CFG(controller.eta2), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "", "",
          "adaptation gain of theta2 (33)"),
    PARAM("controller.eta4", CFG(controller.eta4), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "", "",
          "adaptation gain of theta4 (48)"),
    PARAM("controller.eta5", CFG(controller.eta5), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "", "",
          "adaptation gain of theta5 (57)"),
    PARAM("controller.sigma2", CFG(controller.sigma2), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "1/s", "",
          "sigma-modification of theta2 (33)"),
    PARAM("controller.sigma4", CFG(controller.sigma4), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "1/s", "",
          "sigma-modification of theta4 (48)"),
    PARAM("controller.sigma5", CFG(controller.sigma5), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "1/s", "",
          "sigma-modification of theta5 (57)"),
    PARAM("controller.omega", CFG(controller.omega), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "rad/s", "",
          "command-filter bandwidth (18-19)"),
    PARAM("controller.zeta", CFG(controller.zeta), FJ_PARAM_FLOAT, 0.0F, 1.0F, POS, "", "",
          "command-filter damping (18-19)"),
    PARAM("controller.lpf_omega", CFG(controller.lpf_omega), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "rad/s", "",
          "Butterworth cut-off for x3f, x5f, uf (4)"),
    PARAM("controller.u_N", CFG(controller.u_N), FJ_PARAM_FLOAT, 0.0F, 1000.0F, POS, "V", "",
          "actuator saturation (5)"),
    PARAM("controller.discretisation", CFG(controller.discretisation), FJ_PARAM_ENUM, 0.0F, 2.0F, 0U, "",
          "euler,zoh,tustin", "discretisation of the command filters and LPFs"),
    PARAM("controller.scaling", CFG(controller.scaling), FJ_PARAM_BOOL, 0.0F, 1.0F, 0U, "", "",
          "nominal-gain scaling (NOTES.md); 0 = paper's literal form"),
    PARAM("controller.fls", CFG(controller.fls), FJ_PARAM_BOOL, 0.0F, 1.0F, 0U, "", "",
          "fuzzy approximators theta^T phi on (ablation: 0)"),
    PARAM("controller.lambda_comp", CFG(controller.lambda_comp), FJ_PARAM_BOOL, 0.0F, 1.0F, 0U, "", "",
          "saturation compensation lambda on (baseline: 0)"),
    PARAM("nominal.K", CFG(nominal.K), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "N m/rad", "",
          "drive's belief: joint stiffness"),
    PARAM("nominal.J1", CFG(nominal.J1), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "kg m^2", "", "drive's belief: link inertia"),
    PARAM("nominal.N", CFG(nominal.N), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "", "", "drive's belief: gear ratio"),
    PARAM("nominal.Kt", CFG(nominal.Kt), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "N m/A", "",
          "drive's belief: torque constant"),
    PARAM("nominal.J2", CFG(nominal.J2), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "kg m^2", "", "drive's belief: motor inertia"),
    PARAM("nominal.L", CFG(nominal.L), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "H", "", "drive's belief: armature inductance"),
    PARAM("reference.amplitude", CFG(reference.amplitude), FJ_PARAM_FLOAT, -100.0F, 100.0F, 0U, "rad", "",
          "y_r = offset + amplitude sin(omega t + phase)"),
    PARAM("reference.omega", CFG(reference.omega), FJ_PARAM_FLOAT, 0.0F, 10000.0F, 0U, "rad/s", "",
          "reference angular frequency"),
    PARAM("reference.phase", CFG(reference.phase), FJ_PARAM_FLOAT, -1000.0F, 1000.0F, 0U, "rad", "",
          "reference phase (Section IV: -1)"),
    PARAM("reference.offset", CFG(reference.offset), FJ_PARAM_FLOAT, -100.0F, 100.0F, 0U, "rad", "",
          "reference offset"),
    PARAM("reference.blend_s", CFG(reference.blend_s), FJ_PARAM_FLOAT, 0.0F, 3600.0F, 0U, "s", "",
          "start-up blend from the measured angle; 0 = paper's step"),
    PARAM("control.law", CFG(law), FJ_PARAM_ENUM, 0.0F, 1.0F, 0U, "", "backstepping,pid",
          "the paper's law or the cascaded PID baseline"),
    PARAM("pid.kp_link", CFG(pid.kp_link), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "", "", "PID baseline: link position gain"),
    PARAM("pid.ki_link", CFG(pid.ki_link), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "1/s", "",
          "PID baseline: link integral gain"),
    PARAM("pid.kd_link", CFG(pid.kd_link), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "s", "", "PID baseline: link speed gain"),
    PARAM("pid.kp_motor", CFG(pid.kp_motor), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "A/rad", "",
          "PID baseline: motor position gain (link side)"),
    PARAM("pid.kd_motor", CFG(pid.kd_motor), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "A s/rad", "",
          "PID baseline: motor speed gain (link side)"),
    PARAM("pid.kp_current", CFG(pid.kp_current), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "V/A", "",
          "PID baseline: current loop gain"),
    PARAM("pid.ki_current", CFG(pid.ki_current), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "V/(A s)", "",
          "PID baseline: current loop integral gain"),
    PARAM("pid.i_max", CFG(pid.i_max), FJ_PARAM_FLOAT, 0.0F, 1000.0F, POS, "A", "",
          "PID baseline: current reference limit"),
    PARAM("sensors.encoder_cpr_link", CFG(sensors.encoder_cpr_link), FJ_PARAM_UINT, 1.0F, 16777216.0F, 0U, "counts/rev",
          "", "link encoder resolution"),
    PARAM("sensors.encoder_cpr_motor", CFG(sensors.encoder_cpr_motor), FJ_PARAM_UINT, 1.0F, 16777216.0F, 0U,
          "counts/rev", "", "motor encoder resolution"),
    PARAM("sensors.adc_bits", CFG(sensors.adc_bits), FJ_PARAM_UINT, 2.0F, 16.0F, 0U, "bit", "",
          "current ADC resolution"),
    PARAM("sensors.adc_range_a", CFG(sensors.adc_range_a), FJ_PARAM_FLOAT, 0.0F, 10000.0F, POS, "A", "",
          "current ADC full scale +/-"),
    PARAM("estimator.omega_link", CFG(estimator.omega_link), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "rad/s", "",
          "bandwidth of the link speed estimator (x2)"),
    PARAM("estimator.omega_motor", CFG(estimator.omega_motor), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "rad/s", "",
          "bandwidth of the motor speed estimator (x4)"),
    PARAM(
        "estimator.method", CFG(estimator.method), FJ_PARAM_ENUM, 0.0F, 3.0F, 0U, "",
        "backward_euler,tustin,tracking_loop,observer",
        "speed estimator: dirty derivative (2 discretisations), tracking loop, or the Kalman observer (fj_observer.h)"),
    PARAM("controller.variant", CFG(controller.variant), FJ_PARAM_ENUM, 0.0F, 1.0F, 0U, "", "paper,robust",
          "the paper's exact law, or the robust variant (nominal feedforward, linear regressors, projection)"),
    PARAM("controller.theta_max", CFG(controller.theta_max), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "", "",
          "robust: projection box of theta_j (normalised regressors)"),
    PARAM("controller.ff5", CFG(controller.ff5), FJ_PARAM_FLOAT, 0.0F, 1.0F, 0U, "", "",
          "robust: fraction of the nominal R/L and back-emf terms cancelled in (55)"),
    PARAM("controller.lambda_rate", CFG(controller.lambda_rate), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "1/s", "",
          "robust: decay rate of the saturation auxiliary lambda (paper: 1)"),
    PARAM("nominal.R", CFG(nominal.R), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "ohm", "",
          "drive's belief: armature resistance"),
    PARAM("nominal.Kb", CFG(nominal.Kb), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "V s/rad", "",
          "drive's belief: back-emf constant"),
    PARAM("nominal.F1", CFG(nominal.F1), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "N m s/rad", "",
          "drive's belief: link viscous friction"),
    PARAM("nominal.F2", CFG(nominal.F2), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "N m s/rad", "",
          "drive's belief: motor viscous friction"),
    PARAM("nominal.m", CFG(nominal.m), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "kg", "", "drive's belief: link mass"),
    PARAM("nominal.d", CFG(nominal.d), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "m", "",
          "drive's belief: axis to centre of gravity"),
    PARAM("nominal.g", CFG(nominal.g), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "m/s^2", "",
          "drive's belief: gravitational acceleration"),
    PARAM("estimator.obs_q_w1", CFG(estimator.obs_q_w1), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "(rad/s^2)^2 s", "",
          "observer: white link acceleration noise"),
    PARAM("estimator.obs_q_w2", CFG(estimator.obs_q_w2), FJ_PARAM_FLOAT, 0.0F, BIG, 0U, "(rad/s^2)^2 s", "",
          "observer: white motor acceleration noise (link side)"),
    PARAM("estimator.obs_q_d1", CFG(estimator.obs_q_d1), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "(rad/s^2)^2/s", "",
          "observer: random walk of the link disturbance d1"),
    PARAM("estimator.obs_q_d2", CFG(estimator.obs_q_d2), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "(rad/s^2)^2/s", "",
          "observer: random walk of the motor disturbance d2"),
    PARAM("estimator.obs_r_link", CFG(estimator.obs_r_link), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "counts", "",
          "observer: link encoder noise, RMS"),
    PARAM("estimator.obs_r_motor", CFG(estimator.obs_r_motor), FJ_PARAM_FLOAT, 0.0F, BIG, POS, "counts", "",
          "observer: motor encoder noise, RMS"),
    PARAM("estimator.obs_delay_s", CFG(estimator.obs_delay_s), FJ_PARAM_FLOAT, 0.0F, 0.1F, 0U, "s", "",
          "observer: prediction horizon (the command's delay after the sample)"),
};

#define PARAM_COUNT ((uint32_t)(sizeof params / sizeof params[0]))

uint32_t fj_param_count(void) { return PARAM_COUNT; }

const fj_param_info_t *fj_param_info(uint32_t index) { return (index < PARAM_COUNT) ? &params[index] : NULL; }

bool fj_name_equal(const char *a, const char *b)
{
    size_t i = 0U;
    while ((a[i] == b[i]) && (a[i] != '\0')) {
        i++;
    }
    return a[i] == b[i];
}

/* Offsets are stored as 16 bits (fj_param_info_t). */
typedef char fj_config_fits_16_bit_offsets[(sizeof(fj_config_t) <= 65535U) ? 1 : -1];

fj_status_t fj_param_find(const char *name, uint32_t *index)
{
    if ((name == NULL) || (index == NULL)) {
        return FJ_ERR_NULL;
    }
    for (uint32_t i = 0U; i < PARAM_COUNT; i++) {
        if (fj_name_equal(params[i].name, name)) {
            *index = i;
            return FJ_OK;
        }
    }
    return FJ_ERR_UNKNOWN_PARAM;
}

fj_status_t fj_param_check(const fj_param_info_t *info, float value)
{
    if (info == NULL) {
        return FJ_ERR_UNKNOWN_PARAM;
    }
    if (!isfinite(value)) {
        return FJ_ERR_NOT_FINITE;
    }
    if ((info->type != FJ_PARAM_FLOAT) && (fj_floor(value) < value)) {
        return FJ_ERR_NOT_INTEGER;
    }
    const bool low = ((info->flags & FJ_PARAM_MIN_OPEN) != 0U) ? (value <= info->min) : (value < info->min);
    const bool high = ((info->flags & FJ_PARAM_MAX_OPEN) != 0U) ? (value >= info->max) : (value > info->max);
    return (low || high) ? FJ_ERR_RANGE : FJ_OK;
}

void fj_param_store(const fj_param_info_t *info, void *base, float value)
{
    unsigned char *field = (unsigned char *)base + info->offset;
    switch ((fj_param_type_t)info->type) {
    case FJ_PARAM_FLOAT:
        memcpy(field, &value, sizeof value);
        break;
    case FJ_PARAM_UINT:
    case FJ_PARAM_ENUM: {
        const uint32_t u = (uint32_t)value;
        memcpy(field, &u, sizeof u);
        break;
    }
    case FJ_PARAM_BOOL: {
        const bool b = value > 0.5F;
        memcpy(field, &b, sizeof b);
        break;
    }
    }
}

float fj_param_load(const fj_param_info_t *info, const void *base)
{
    const unsigned char *field = (const unsigned char *)base + info->offset;
    float value = 0.0F;
    switch ((fj_param_type_t)info->type) {
    case FJ_PARAM_FLOAT:
        memcpy(&value, field, sizeof value);
        break;
    case FJ_PARAM_UINT:
    case FJ_PARAM_ENUM: {
        uint32_t u;
        memcpy(&u, field, sizeof u);
        value = (float)u;
        break;
    }
    case FJ_PARAM_BOOL: {
        bool b;
        memcpy(&b, field, sizeof b);
        value = b ? 1.0F : 0.0F;
        break;
    }
    }
    return value;
}

fj_status_t fj_param_validate(uint32_t index, float value) { return fj_param_check(fj_param_info(index), value); }

fj_status_t fj_param_set(fj_config_t *cfg, uint32_t index, float value)
{
    if (cfg == NULL) {
        return FJ_ERR_NULL;
    }
    const fj_status_t st = fj_param_validate(index, value);
    if (st == FJ_OK) {
        fj_param_store(&params[index], cfg, value);
    }
    return st;
}

fj_status_t fj_param_get(const fj_config_t *cfg, uint32_t index, float *value)
{
    if ((cfg == NULL) || (value == NULL)) {
        return FJ_ERR_NULL;
    }
    if (index >= PARAM_COUNT) {
        return FJ_ERR_UNKNOWN_PARAM;
    }
    *value = fj_param_load(&params[index], cfg);
    return FJ_OK;
}
