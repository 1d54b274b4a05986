/**
 * fj_loop: one drive's control loop, from raw sensor readings to the armature voltage.
 *
 * Per sample: decode the encoders and the current ADC, estimate both shaft speeds (fj_velocity),
 * evaluate the reference (fj_reference), run the law (fj_controller). Time is the loop's own
 * sample counter k (t = k Ts): the loop is called exactly once per period, by a timer on hardware
 * or by the emulator's sync frames in lockstep runs. No I/O, no allocation.
 *
 * fj_config_t gathers every parameter of one drive; fj_params.h lists them by name and index.
 */
#ifndef FJ_LOOP_H
#define FJ_LOOP_H

#include <stddef.h>
#include <stdint.h>

#include "fj_controller.h"
#include "fj_observer.h"
#include "fj_pid.h"
#include "fj_reference.h"
#include "fj_status.h"
#include "fj_velocity.h"

#ifdef __cplusplus
extern "C" {
#endif

/** The drive's belief about the plant (NOTES.md, nominal-gain scaling); not the arm's truth. */
typedef struct {
    float K;   /**< joint stiffness, N m/rad */
    float J1;  /**< link inertia, kg m^2 */
    float N;   /**< gear ratio */
    float Kt;  /**< torque constant, N m/A */
    float J2;  /**< motor inertia, kg m^2 */
    float L;   /**< armature inductance, H */
    float R;   /**< armature resistance, ohm (the robust law's voltage feedforward) */
    float Kb;  /**< back-emf constant, V s/rad (the robust law's voltage feedforward) */
    float F1;  /**< link viscous friction, N m s/rad (observer, robust law) */
    float F2;  /**< motor viscous friction, N m s/rad (observer, robust law) */
    float m;   /**< link mass, kg (gravity: observer, robust law) */
    float d;   /**< joint axis to centre of gravity, m */
    float g;   /**< gravitational acceleration, m/s^2 */
} fj_nominal_t;

/** How raw readings map to SI units. */
typedef struct {
    uint32_t encoder_cpr_link;   /**< counts per revolution of the link encoder */
    uint32_t encoder_cpr_motor;  /**< counts per revolution of the motor-shaft encoder */
    uint32_t adc_bits;           /**< current ADC resolution; code 2^(bits-1) is 0 A */
    float adc_range_a;           /**< current ADC full scale is +/- this, A */
} fj_sensor_params_t;

/** How the loop estimates (q1, q1', q2, q2') from the encoders. */
typedef enum {
    FJ_EST_BACKWARD_EULER = 0, /**< angles as measured, speeds by fj_velocity (FJ_VEL_BACKWARD_EULER) */
    FJ_EST_TUSTIN = 1,         /**< the same, FJ_VEL_TUSTIN */
    FJ_EST_TRACKING_LOOP = 2,  /**< the same, FJ_VEL_TRACKING_LOOP */
    FJ_EST_OBSERVER = 3        /**< the Kalman observer on the nominal model (fj_observer.h) */
} fj_estimator_method_t;

typedef struct {
    float omega_link;   /**< link speed estimator bandwidth, rad/s */
    float omega_motor;  /**< motor speed estimator bandwidth, rad/s */
    uint32_t method;    /**< fj_estimator_method_t */
    float obs_q_w1;     /**< observer: white link acceleration, (rad/s^2)^2 s */
    float obs_q_w2;     /**< observer: white motor acceleration (link side), (rad/s^2)^2 s */
    float obs_q_d1;     /**< observer: random walk of the link disturbance, (rad/s^2)^2 / s */
    float obs_q_d2;     /**< observer: random walk of the motor disturbance, (rad/s^2)^2 / s */
    float obs_r_link;   /**< observer: link encoder noise, counts RMS (quantisation: 0.29) */
    float obs_r_motor;  /**< observer: motor encoder noise, counts RMS */
    float obs_delay_s;  /**< observer: prediction horizon, the command's delay after the sample, s */
} fj_estimator_params_t;

/** Which law drives the motor. */
typedef enum {
    FJ_LAW_BACKSTEPPING = 0,  /**< the paper's law (fj_controller) */
    FJ_LAW_PID = 1            /**< the cascaded PID baseline (fj_pid) */
} fj_law_t;

/** Gains of the PID baseline (fj_pid.h); N and u_N come from nominal.N and controller.u_N. */
typedef struct {
    float kp_link, ki_link, kd_link;
    float kp_motor, kd_motor;
    float kp_current, ki_current;
    float i_max;
} fj_pid_gains_t;

/** The drive around the loop (firmware/drive/fj_drive.h): bus node, watchdog, reporting. */
typedef struct {
    uint32_t node;                    /**< CAN node id, 1 .. 63 */
    uint32_t sensor_timeout_periods;  /**< periods without a valid new Sensor frame before Fault */
    float heartbeat_hz;               /**< Heartbeat rate (also sent on every state change) */
    uint32_t telemetry_divider;       /**< one Telemetry frame every this many periods; 0 = off */
} fj_drive_params_t;

typedef struct {
    float rate_hz;                      /**< control rate; Ts = 1 / rate_hz */
    uint32_t law;                       /**< fj_law_t */
    fj_controller_params_t controller;
    fj_pid_gains_t pid;
    fj_nominal_t nominal;
    fj_reference_params_t reference;
    fj_sensor_params_t sensors;
    fj_estimator_params_t estimator;
    fj_drive_params_t drive;
} fj_config_t;

/** One sample of raw sensor readings. */
typedef struct {
    int32_t link_counts;    /**< multi-turn link encoder count */
    int32_t motor_counts;   /**< multi-turn motor encoder count */
    uint16_t current_code;  /**< current ADC code */
} fj_sensor_sample_t;

typedef struct {
    fj_config_t cfg;
    fj_controller_t ctrl;
    fj_pid_t pid;
    fj_reference_t ref;
    fj_velocity_t vel_link;
    fj_velocity_t vel_motor;
    fj_observer_t obs;   /**< used when estimator.method = observer */
    float rad_per_count_link;
    float rad_per_count_motor;
    float amps_per_code;
    float adc_zero;
    int32_t prev_link_counts;
    int32_t prev_motor_counts;
    uint32_t k;          /**< samples done */
    float t;             /**< time of the last sample, s */
    float x[5];          /**< last measured state (q1, q1', q2, q2', i); estimated with the observer */
    float d_hat[2];      /**< observer: disturbance accelerations d1, d2 (rad/s^2, link side) */
    float y_r, y_r_dot;  /**< last reference */
    float u;             /**< last voltage */
    fj_status_t last_status;
    bool ready;
} fj_loop_t;

/** Paper defaults (Section IV) at 1 kHz, with the sensors of the issue (4096-count encoders,
 *  12-bit +/-5 A ADC) and a 1000 rad/s dirty derivative. */
void fj_config_default(fj_config_t *cfg);

/**
 * Checks every parameter and the combinations (stability of Euler updates at this rate).
 * On failure *bad_index (if not NULL) is the fj_params.h index of the culprit.
 */
fj_status_t fj_config_check(const fj_config_t *cfg, uint32_t *bad_index);

/** Checks (fj_config_check) and starts a loop at k = 0. On error the loop outputs 0 V. */
fj_status_t fj_loop_init(fj_loop_t *loop, const fj_config_t *cfg);

/**
 * One sample. *u is the voltage to apply until the next sample; it is 0 on any error
 * (an ADC code beyond its bits: FJ_ERR_RANGE for this period, while time and the speed
 * estimates still advance; controller errors: see fj_controller_step).
 */
fj_status_t fj_loop_step(fj_loop_t *loop, const fj_sensor_sample_t *raw, float *u);

/**
 * One entry of the observer's steady-state Kalman gain (fj_observer.h): row 0..5 (q1, w1, th, om,
 * d1, d2), column 0..1 (link, motor measurement). 0 when the loop does not use the observer or the
 * index is out of range. For tests and tools that check the gain against an offline design.
 */
float fj_loop_observer_gain(const fj_loop_t *loop, uint32_t row, uint32_t col);

/** sizeof(fj_config_t) and sizeof(fj_loop_t), for hosts that allocate them from another language. */
void fj_loop_sizes(size_t *config_size, size_t *loop_size);

#ifdef __cplusplus
}
#endif

#endif /* FJ_LOOP_H */
