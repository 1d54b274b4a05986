/**
 * fj_plant: the emulated arm of the Python bench, compiled (not firmware: the plant is the
 * emulator's; the package's shared library carries it beside the core).
 *
 * fj_plant_advance integrates eq. (1) (emulator/flexjoint/plant/arm.py) with classic fixed-step RK4
 * under a zero-order hold: Plant.advance calls it, so `flexjoint sim` and the emulator on a bus
 * integrate with the same code. The arithmetic is that of the Python RK4 it replaced, operation for
 * operation, in double precision (compiled with -ffp-contract=off: no fused multiply-add), so the
 * trajectories are the ones the Python integrator gave, bit for bit
 * (tests/python/test_plant.py holds the Python RK4 as the reference).
 *
 * fj_sim_run steps the lockstep closed loop of `flexjoint sim` (runs/sim.py) in batches: per period
 * the sensors (plant/sensors.py), the drive's fj_loop_step, the VoltageCmd's 1 mV
 * (can/protocol.py voltage_on_wire), the power stage's saturation, bus timing and dead time
 * (plant/timing.py PowerStage) and the arm, exactly as runs/plant_side.py does one period at a
 * time; tests/python/test_sim.py checks the two paths equal bit for bit. fj_sim_run_many steps many
 * such loops per call (runs/sim.py run_many: a campaign's chunk of plants). Python owns every buffer.
 */
#ifndef FJ_PLANT_H
#define FJ_PLANT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fj_loop.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Eq. (1)'s coefficients, folded once (plant/arm.py `coefficients`), and the RK4 sub-step. */
typedef struct {
    double grav;      /**< m g d / J1 */
    double fric1;     /**< F1 / J1 */
    double spring1;   /**< K / J1 */
    double inv_n;     /**< 1 / N */
    double spring2;   /**< K / (J2 N) */
    double fric2;     /**< F2 / J2 */
    double torque;    /**< Kt / J2 */
    double res;       /**< R */
    double emf;       /**< Kb */
    double inv_l;     /**< 1 / L */
    double substep_s; /**< longest RK4 sub-step, s (> 0) */
} fj_plant_t;

/**
 * Integrates the state x = (q1, q1', q2, q2', i) over dt seconds with u held:
 * n = max(1, ceil(dt / substep_s - 1e-9)) equal RK4 sub-steps of dt / n. The caller checks that
 * u is finite and dt finite and > 0 (Plant.advance).
 */
void fj_plant_advance(const fj_plant_t *plant, double x[5], double u, double dt);

#define FJ_TWO_PI           6.283185307179586 /**< 2.0 * math.pi, as the sensor model's Python counts and decodes with it */
#define FJ_SIM_SCHEDULE_MAX 16U               /**< entries of fj_sim_t.shift/at (the timing's period in k) */
#define FJ_SIM_PENDING_MAX  64U               /**< commands the power stage holds at once (dead time in periods + 2) */

/**
 * One closed loop's plant side for fj_sim_run: the arm, the sensors, the actuator, the power stage's
 * queue. Filled by runs/plant_side.py; its state fields (x, the counts, applied, the queue) carry
 * over from one batch to the next and back to Python when a batch stops early.
 */
typedef struct {
    fj_plant_t plant;
    double x[5]; /**< the arm's state now */
    /* sensors (plant/sensors.py Sensors) */
    double cpr_link, cpr_motor;        /**< counts per revolution */
    int64_t offset_link, offset_motor; /**< counter values at 0 rad */
    double lsb_a;                      /**< the ADC's step, A */
    double current_offset_a;           /**< the current sensor's bias, A */
    int64_t adc_mid, adc_max;          /**< the code of 0 A and the largest code */
    /* actuator (plant/sensors.py Actuator) */
    double u_N; /**< saturation, V */
    uint64_t applied_count, saturated_count, nonfinite_count;
    /* timing (plant/timing.py): the command of period k acts in period k + shift[k % schedule_len],
       at[k % schedule_len] seconds into it */
    double period_s;
    uint32_t schedule_len;
    uint32_t shift[FJ_SIM_SCHEDULE_MAX];
    double at[FJ_SIM_SCHEDULE_MAX];
    /* power stage (plant/timing.py PowerStage): the voltage held and the commands not yet acting,
       a ring of pending_count entries from pending_head */
    double applied;
    uint32_t pending_head, pending_count;
    uint64_t pending_period[FJ_SIM_PENDING_MAX];
    double pending_at[FJ_SIM_PENDING_MAX];
    double pending_volts[FJ_SIM_PENDING_MAX];
} fj_sim_t;

/** sizeof(fj_sim_t), for the host that allocates it (core.py checks its own layout against it). */
size_t fj_sim_size(void);

/*
 * One period's plant side, as fj_sim_run steps it and fj_lockstep_run (fj_lockstep.h) too:
 * fj_sim_sample reads the sensors (Sensors.sample, *noise added to the current when noise is not
 * NULL; false, and *raw unusable, for a state the batch does not model exactly: Python samples it),
 * fj_sim_command hands the power stage period k's command (PowerStage.command at the lockstep
 * offset; the caller checks pending_count < FJ_SIM_PENDING_MAX first) and fj_sim_advance
 * integrates period k (PowerStage.advance).
 */
bool fj_sim_sample(const fj_sim_t *sim, const double *noise, fj_sensor_sample_t *raw);
void fj_sim_command(fj_sim_t *sim, uint32_t k, double v);
void fj_sim_advance(fj_sim_t *sim, uint32_t k);

/**
 * Runs periods k0 .. k_end - 1 and returns the first period not run. Per period k: the true state
 * goes to truth[5 k ..], the sensors read it (noise[k - k0] added to the current when noise is
 * not NULL), the loop steps, its status goes to status[k] and its first signal_count signals to
 * signals[signal_count k ..], the voltage goes through the wire's 1 mV and the power stage, the arm is
 * integrated to t_{k+1} and the voltage held at its end goes to applied[k].
 *
 * Stops early: after a period k whose status is not FJ_OK, returning k + 1 (the run ends there:
 * the period is recorded, applied[k] is the voltage held, the arm is not integrated, as
 * PlantSide.hold); and before a period k the batch does not model exactly as the Python path does (a
 * state the sensors cannot read: non-finite, or counts beyond 2^62; a full queue), returning k:
 * Python runs that period. Returns k0 for a schedule_len of 0 or above FJ_SIM_SCHEDULE_MAX.
 */
uint32_t fj_sim_run(fj_sim_t *sim, fj_loop_t *loop, uint32_t k0, uint32_t k_end, const double *noise, double *truth,
                    double *applied, int32_t *status, float *signals, uint32_t signal_count);

/**
 * The same batch of periods k0 .. k_end - 1 for `count` closed loops that share a sensor noise
 * (the plants of one campaign: their scenarios differ only in the arm, so their sensors, seed
 * included, are the same): sims[m] with loops[m] runs exactly as fj_sim_run runs it, and done[m]
 * gets what fj_sim_run would return. The outputs are one block of (k_end - k0) rows per loop, row
 * r of loop m at index m (k_end - k0) + r: truth (5 doubles a row), applied, status, signals
 * (signal_count floats a row); noise[r] (or NULL) is the current noise of period k0 + r for all.
 * Every loop is stepped (the caller passes only those still running); nothing is allocated.
 */
void fj_sim_run_many(fj_sim_t *const *sims, fj_loop_t *const *loops, uint32_t count, uint32_t k0, uint32_t k_end,
                     const double *noise, double *truth, double *applied, int32_t *status, float *signals,
                     uint32_t signal_count, uint32_t *done);

#ifdef __cplusplus
}
#endif

#endif /* FJ_PLANT_H */
