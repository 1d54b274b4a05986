/* fj_plant: the emulated arm and the batched lockstep loop of `flexjoint sim` (fj_plant.h). Every
 * expression is written in the order of the Python it mirrors (plant/arm.py, plant/sensors.py,
 * plant/timing.py, can/protocol.py voltage_on_wire): equal results, bit for bit, need the same
 * operations in the same order. */
#include "fj_plant.h"

#include <math.h>
#include <stdbool.h>

#include "fj_signals.h"

#define FJ_VOLTAGE_LSB_V 0.001                 /* can/protocol.py VOLTAGE_LSB_V */
#define FJ_COUNT_LIMIT   4611686018427387904.0 /* 2^62: counts beyond are left to Python's integers */

/* Eq. (1) with L i' = u - R i - Kb q2' (plant/arm.py make_rhs). */
static void rhs(const fj_plant_t *p, const double s[5], double u, double out[5])
{
    const double twist = s[0] - s[2] * p->inv_n;
    out[0] = s[1];
    out[1] = -p->grav * cos(s[0]) - p->fric1 * s[1] - p->spring1 * twist;
    out[2] = s[3];
    out[3] = p->spring2 * twist - p->fric2 * s[3] + p->torque * s[4];
    out[4] = (u - p->res * s[4] - p->emf * s[3]) * p->inv_l;
}

void fj_plant_advance(const fj_plant_t *plant, double x[5], double u, double dt)
{
    const double steps = ceil(dt / plant->substep_s - 1e-9);
    const uint64_t n = steps < 1.0 ? 1U : (steps < 1.8e19 ? (uint64_t)steps : UINT64_MAX);
    const double h = dt / (double)n;
    const double h2 = 0.5 * h;
    const double h6 = h / 6.0;
    double a[5], b[5], c[5], d[5], s[5];
    for (uint64_t step = 0; step < n; ++step) {
        rhs(plant, x, u, a);
        for (int j = 0; j < 5; ++j) {
            s[j] = x[j] + h2 * a[j];
        }
        rhs(plant, s, u, b);
        for (int j = 0; j < 5; ++j) {
            s[j] = x[j] + h2 * b[j];
        }
        rhs(plant, s, u, c);
        for (int j = 0; j < 5; ++j) {
            s[j] = x[j] + h * c[j];
        }
        rhs(plant, s, u, d);
        for (int j = 0; j < 5; ++j) {
            x[j] += h6 * (a[j] + 2.0 * (b[j] + c[j]) + d[j]);
        }
    }
}

size_t fj_sim_size(void) { return sizeof(fj_sim_t); }

/* An encoder's counter (Sensors._count), as ctypes hands it to the core's int32 field: the low 32
 * bits. false when Python's integers would be needed (or the angle is not finite). */
static bool count(double q, double cpr, int64_t offset, int32_t *out)
{
    const double c = floor(q * cpr / FJ_TWO_PI);
    if (!(fabs(c) < FJ_COUNT_LIMIT)) {
        return false;
    }
    const uint32_t low = (uint32_t)((uint64_t)((int64_t)c + offset) & 0xFFFFFFFFU);
    const int64_t wrapped = low > (uint32_t)INT32_MAX ? (int64_t)low - 4294967296 : (int64_t)low;
    *out = (int32_t)wrapped;
    return true;
}

/* Sensors.sample; false when the batch leaves the period to Python. */
bool fj_sim_sample(const fj_sim_t *sim, const double *noise, fj_sensor_sample_t *raw)
{
    double i = sim->x[4];
    if (!isfinite(i)) {
        return false;
    }
    if (noise != NULL) {
        i += *noise;
    }
    const double r = rint((i + sim->current_offset_a) / sim->lsb_a); /* round(): ties to even */
    if (!isfinite(r)) {
        return false;
    }
    int64_t code;
    if (r < (double)-sim->adc_mid) {
        code = 0;
    } else if (r > (double)(sim->adc_max - sim->adc_mid)) {
        code = sim->adc_max;
    } else {
        code = (int64_t)r + sim->adc_mid;
    }
    raw->current_code = (uint16_t)((uint64_t)code & 0xFFFFU); /* ctypes' c_uint16 keeps the low bits */
    return count(sim->x[0], sim->cpr_link, sim->offset_link, &raw->link_counts) &&
           count(sim->x[2], sim->cpr_motor, sim->offset_motor, &raw->motor_counts);
}

/* voltage_on_wire: the drive's float32 u times 1000 in float32, to the nearest millivolt with ties
 * away from zero, scaled back. The core's u is always finite (it commits only finite values). */
static double on_wire(float u)
{
    const float x = u * 1000.0F;
    int64_t i = (int64_t)x;
    const float frac = x - (float)i;
    if (frac >= 0.5F) {
        i += 1;
    } else if (frac <= -0.5F) {
        i -= 1;
    }
    return (double)i * FJ_VOLTAGE_LSB_V;
}

/* Actuator.apply. */
static double apply(fj_sim_t *sim, double v)
{
    sim->applied_count += 1U;
    if (!isfinite(v)) {
        sim->nonfinite_count += 1U;
        return 0.0;
    }
    if (fabs(v) >= sim->u_N) {
        sim->saturated_count += 1U;
        return copysign(sim->u_N, v);
    }
    return v;
}

/* PowerStage.command with the lockstep offset of period k (its split precomputed in shift/at). */
void fj_sim_command(fj_sim_t *sim, uint32_t k, double v)
{
    const uint32_t slot = (sim->pending_head + sim->pending_count) % FJ_SIM_PENDING_MAX;
    const uint32_t r = k % sim->schedule_len;
    sim->pending_period[slot] = (uint64_t)k + sim->shift[r];
    sim->pending_at[slot] = sim->at[r];
    sim->pending_volts[slot] = apply(sim, v);
    sim->pending_count += 1U;
}

/* PowerStage.advance. */
void fj_sim_advance(fj_sim_t *sim, uint32_t k)
{
    double done = 0.0;
    while (sim->pending_count > 0U && sim->pending_period[sim->pending_head] <= k) {
        const uint32_t head = sim->pending_head;
        const double at = sim->pending_period[head] == k ? sim->pending_at[head] : 0.0;
        if (at > done) {
            fj_plant_advance(&sim->plant, sim->x, sim->applied, at - done);
            done = at;
        }
        sim->applied = sim->pending_volts[head];
        sim->pending_head = (head + 1U) % FJ_SIM_PENDING_MAX;
        sim->pending_count -= 1U;
    }
    if (sim->period_s > done) {
        fj_plant_advance(&sim->plant, sim->x, sim->applied, sim->period_s - done);
    }
}

/* Periods k0 .. k_end - 1 of one closed loop, each period's outputs at its offset k - k0 of the row
 * pointers (fj_sim_run passes its arrays at row k0, fj_sim_run_many each plant's rows). */
static uint32_t run(fj_sim_t *sim, fj_loop_t *loop, uint32_t k0, uint32_t k_end, const double *noise, double *truth,
                    double *applied, int32_t *status, float *signals, uint32_t signal_count)
{
    if (sim->schedule_len == 0U || sim->schedule_len > FJ_SIM_SCHEDULE_MAX) {
        return k0;
    }
    for (uint32_t k = k0; k < k_end; ++k) {
        const size_t row = (size_t)(k - k0);
        fj_sensor_sample_t raw = {0, 0, 0};
        if (sim->pending_count >= FJ_SIM_PENDING_MAX || !fj_sim_sample(sim, noise != NULL ? &noise[row] : NULL, &raw)) {
            return k;
        }
        for (size_t j = 0; j < 5U; ++j) {
            truth[(size_t)5 * row + j] = sim->x[j];
        }
        float u = 0.0F;
        const fj_status_t st = fj_loop_step(loop, &raw, &u);
        status[row] = (int32_t)st;
        (void)fj_signals_read(loop, &signals[(size_t)signal_count * row], signal_count);
        fj_sim_command(sim, k, on_wire(u));
        if (st != FJ_OK) {
            applied[row] = sim->applied; /* PlantSide.hold: the run ends in this period */
            return k + 1U;
        }
        fj_sim_advance(sim, k);
        applied[row] = sim->applied;
    }
    return k_end;
}

uint32_t fj_sim_run(fj_sim_t *sim, fj_loop_t *loop, uint32_t k0, uint32_t k_end, const double *noise, double *truth,
                    double *applied, int32_t *status, float *signals, uint32_t signal_count)
{
    return run(sim, loop, k0, k_end, noise, &truth[(size_t)5 * k0], &applied[k0], &status[k0],
               &signals[(size_t)signal_count * k0], signal_count);
}

void fj_sim_run_many(fj_sim_t *const *sims, fj_loop_t *const *loops, uint32_t count, uint32_t k0, uint32_t k_end,
                     const double *noise, double *truth, double *applied, int32_t *status, float *signals,
                     uint32_t signal_count, uint32_t *done)
{
    const size_t rows = k_end > k0 ? (size_t)(k_end - k0) : 0U;
    for (uint32_t m = 0; m < count; ++m) {
        const size_t first = (size_t)m * rows;
        done[m] = run(sims[m], loops[m], k0, k_end, noise, &truth[(size_t)5 * first], &applied[first], &status[first],
                      &signals[(size_t)signal_count * first], signal_count);
    }
}
