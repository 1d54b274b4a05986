/**
 * fj_loop: one drive's control loop, from raw sensor readings to the armature voltage.
 *
 * Per sample: decode the encoders and the current ADC, estimate both shaft speeds (fj_velocity),
 * evaluate the reference (fj_reference), run the law (fj_controller). Time is the loop's own
 * sample counter k (t = k Ts): the loop is called exactly once per period, by a timer on hardware
 * or by the emulator's sync frames in lockstep runs. No I/O, no allocation.
 *
 * Its configuration, fj_config_t, is fj_config.h; fj_params.h lists its parameters by name and index.
 */
#ifndef FJ_LOOP_H
#define FJ_LOOP_H

#include <stddef.h>
#include <stdint.h>

#include "fj_config.h"
#include "fj_controller.h"
#include "fj_observer.h"
#include "fj_pid.h"
#include "fj_reference.h"
#include "fj_status.h"
#include "fj_velocity.h"

#ifdef __cplusplus
extern "C" {
#endif

/** One sample of raw sensor readings. */
typedef struct {
    int32_t link_counts;   /**< multi-turn link encoder count */
    int32_t motor_counts;  /**< multi-turn motor encoder count */
    uint16_t current_code; /**< current ADC code */
} fj_sensor_sample_t;

typedef struct {
    /* The loop's own fields first: within reach of one load's offset (1 KiB on Cortex-M4F). */
    float rad_per_count_link;
    float rad_per_count_motor;
    float amps_per_code;
    float adc_zero;
    uint32_t adc_codes; /**< 2^sensors.adc_bits: codes at or above it are not valid */
    uint32_t method;    /**< estimator.method (fj_estimator_method_t) */
    uint32_t law;       /**< fj_law_t */
    int32_t prev_link_counts;
    int32_t prev_motor_counts;
    uint32_t k;         /**< samples done */
    float t;            /**< time of the last sample, s */
    float x[5];         /**< last measured state (q1, q1', q2, q2', i); estimated with the observer */
    float d_hat[2];     /**< observer: disturbance accelerations d1, d2 (rad/s^2, link side) */
    float y_r, y_r_dot; /**< last reference */
    float u;            /**< last voltage */
    fj_status_t last_status;
    bool ready;
    fj_controller_t ctrl; /* each part keeps the parameters it needs: no copy of the whole fj_config_t */
    fj_pid_t pid;
    fj_reference_t ref;
    fj_velocity_t vel_link;
    fj_velocity_t vel_motor;
    fj_observer_t obs; /**< used when estimator.method = observer */
} fj_loop_t;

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
