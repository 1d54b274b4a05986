/**
 * fj_config: every parameter of one control loop (fj_loop.h), the core's whole configuration.
 *
 * Math and the loop's own settings only: the rate, the law and its gains, the drive's belief about
 * the plant (nominal), the reference, the sensor scalings and the estimator. What a drive adds
 * around the loop (its bus node, watchdog, reporting) is firmware/drive/fj_drive_config.h.
 * fj_params.h lists these parameters by name and index.
 */
#ifndef FJ_CONFIG_H
#define FJ_CONFIG_H

#include <stdint.h>

#include "fj_controller.h"
#include "fj_pid.h"
#include "fj_reference.h"
#include "fj_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** The drive's belief about the plant (NOTES.md, nominal-gain scaling); not the arm's truth. */
typedef struct {
    float K;  /**< joint stiffness, N m/rad */
    float J1; /**< link inertia, kg m^2 */
    float N;  /**< gear ratio */
    float Kt; /**< torque constant, N m/A */
    float J2; /**< motor inertia, kg m^2 */
    float L;  /**< armature inductance, H */
    float R;  /**< armature resistance, ohm (the robust law's voltage feedforward) */
    float Kb; /**< back-emf constant, V s/rad (the robust law's voltage feedforward) */
    float F1; /**< link viscous friction, N m s/rad (observer, robust law) */
    float F2; /**< motor viscous friction, N m s/rad (observer, robust law) */
    float m;  /**< link mass, kg (gravity: observer, robust law) */
    float d;  /**< joint axis to centre of gravity, m */
    float g;  /**< gravitational acceleration, m/s^2 */
} fj_nominal_t;

/** How raw readings map to SI units. */
typedef struct {
    uint32_t encoder_cpr_link;  /**< counts per revolution of the link encoder */
    uint32_t encoder_cpr_motor; /**< counts per revolution of the motor-shaft encoder */
    uint32_t adc_bits;          /**< current ADC resolution; code 2^(bits-1) is 0 A */
    float adc_range_a;          /**< current ADC full scale is +/- this, A */
} fj_sensor_params_t;

/** How the loop estimates (q1, q1', q2, q2') from the encoders. */
typedef enum {
    FJ_EST_BACKWARD_EULER = 0, /**< angles as measured, speeds by fj_velocity (FJ_VEL_BACKWARD_EULER) */
    FJ_EST_TUSTIN = 1,         /**< the same, FJ_VEL_TUSTIN */
    FJ_EST_TRACKING_LOOP = 2,  /**< the same, FJ_VEL_TRACKING_LOOP */
    FJ_EST_OBSERVER = 3        /**< the Kalman observer on the nominal model (fj_observer.h) */
} fj_estimator_method_t;

typedef struct {
    float omega_link;  /**< link speed estimator bandwidth, rad/s */
    float omega_motor; /**< motor speed estimator bandwidth, rad/s */
    uint32_t method;   /**< fj_estimator_method_t */
    float obs_q_w1;    /**< observer: white link acceleration, (rad/s^2)^2 s */
    float obs_q_w2;    /**< observer: white motor acceleration (link side), (rad/s^2)^2 s */
    float obs_q_d1;    /**< observer: random walk of the link disturbance, (rad/s^2)^2 / s */
    float obs_q_d2;    /**< observer: random walk of the motor disturbance, (rad/s^2)^2 / s */
    float obs_r_link;  /**< observer: link encoder noise, counts RMS (quantisation: 0.29) */
    float obs_r_motor; /**< observer: motor encoder noise, counts RMS */
    float obs_delay_s; /**< observer: prediction horizon, the command's delay after the sample, s */
} fj_estimator_params_t;

/** Which law drives the motor. */
typedef enum {
    FJ_LAW_BACKSTEPPING = 0, /**< the paper's law (fj_controller) */
    FJ_LAW_PID = 1           /**< the cascaded PID baseline (fj_pid) */
} fj_law_t;

typedef struct {
    float rate_hz; /**< control rate; Ts = 1 / rate_hz */
    uint32_t law;  /**< fj_law_t */
    fj_controller_params_t controller;
    fj_pid_params_t pid; /**< its N and u_N: nominal.N and controller.u_N */
    fj_nominal_t nominal;
    fj_reference_params_t reference;
    fj_sensor_params_t sensors;
    fj_estimator_params_t estimator;
} fj_config_t;

/** Paper defaults (Section IV) at 1 kHz, with the sensors of the issue (4096-count encoders,
 *  12-bit +/-5 A ADC) and a 1000 rad/s dirty derivative. */
void fj_config_default(fj_config_t *cfg);

/**
 * Checks every parameter and the combinations (stability of Euler updates at this rate).
 * On failure *bad_index (if not NULL) is the fj_params.h index of the culprit.
 */
fj_status_t fj_config_check(const fj_config_t *cfg, uint32_t *bad_index);

#ifdef __cplusplus
}
#endif

#endif /* FJ_CONFIG_H */
