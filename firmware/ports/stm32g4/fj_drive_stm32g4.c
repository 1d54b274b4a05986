/*
 * fj-drive-stm32g4: the flexjoint drive on an STM32G474 (NUCLEO-G474RE and a CAN transceiver).
 *
 * Like firmware/ports/linux/fj_drive_main.c, this file is only the drive's HAL: FDCAN1 instead
 * of a SocketCAN socket, SysTick and TIM6 instead of the monotonic clock. The state machine, the
 * watchdog, the parameter service and the law are firmware/drive and firmware/core, unchanged.
 *
 * Two sensor sources, chosen when building (FJ_STM32G4_DRIVE_MODE; CMake builds both images):
 *
 *   HIL mode (0: fj-drive-stm32g4.elf): sensors and voltage over CAN, exactly as fj-drive. Sensor
 *     frames come from the plant emulator (`flexjoint emulate SCENARIO --can can0`), VoltageCmd
 *     goes back; nothing drives a motor. The loop is clocked as fj-drive clocks it:
 *       - realtime (fj-drive --realtime): a period runs as soon as a new Sensor frame is received,
 *         and TIM6 runs one 1.5 periods after the last one if none comes (then every period), so
 *         a silent bus still ticks and trips the drive's watchdog;
 *       - lockstep (fj-drive --lockstep), chosen by the bus: once Sync frames arrive, one period
 *         per Sync frame, and TIM6 restarted one period on from each: every TIM6 period without
 *         a Sync is fj_drive_sync_missed(), so FJ_G4_SYNC_TIMEOUT_PERIODS of them while ENABLED
 *         latch SYNC_TIMEOUT (as fj-drive's --sync-timeout-periods); no Sync for
 *         FJ_G4_LOCKSTEP_END_MS returns to realtime. The first Sync of a
 *         lockstep run comes right after a Sensor frame that already ran a realtime period, so
 *         that step is answered twice; the emulator counts the first answer as stale.
 *
 *   drive mode (1: fj-drive-stm32g4-drive.elf): the board's own sensors and power stage. TIM6
 *     runs every period: encoders (TIM2, TIM3) and the current ADC are sampled, the drive runs
 *     its period, and fj_drive_voltage() goes to the PWM (TIM1), which is switched off unless the
 *     drive is ENABLED. CAN still carries the state machine, parameters and telemetry; Sensor
 *     frames from the bus are ignored. The samples reach the drive through fj_drive_set_sample().
 *
 * Every handler that touches the drive runs at one priority (fj_g4_board.h); main() sleeps.
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fj_drive.h"
#include "fj_drive_config.h"
#include "fj_params.h"

#include "fj_g4_board.h"
#include "fj_g4_can.h"
#include "fj_g4_config.h"
#include "fj_g4_regs.h"

#ifndef FJ_STM32G4_DRIVE_MODE
#define FJ_STM32G4_DRIVE_MODE 0
#endif

#define FJ_G4_LOCKSTEP_END_MS 2000U

typedef struct {
    uint32_t period_us; /* 1 / control.rate_hz */
    uint32_t last_tick_us;
    bool ticked;
    bool lockstep; /* HIL: Sync frames clock the loop */
    uint32_t last_sync_ms;
    uint32_t lateness_max_us; /* timer-driven periods: interrupt entry after the period's end */
    uint32_t deadline_misses;
    bool sample_pending; /* HIL: a Sensor frame was accepted since the last period */
} port_t;

static fj_drive_t drive; /* about 3 KiB, in .bss */
static port_t port;

static uint16_t saturate_u16(uint32_t v) { return (v > 65535U) ? 65535U : (uint16_t)v; }

/* TIM6: every period in drive mode; in HIL mode a fallback up to 1.5 periods long. */
static void timer_program(void)
{
    port.period_us = fj_drive_period_us(&drive);
    const uint32_t longest = FJ_STM32G4_DRIVE_MODE ? port.period_us : port.period_us + port.period_us / 2U;
    fj_g4_timer_init(longest);
}

static void send_frames(const fj_can_frame_t *frames, size_t n)
{
    for (size_t i = 0U; i < n; i++) {
        if (!fj_g4_can_send(&frames[i]) && (fj_drive_state(&drive) == FJ_STATE_ENABLED)) {
            fj_drive_fault(&drive, FJ_PROTO_FAULT_CAN_TX); /* the bus cannot take our frames */
        }
    }
}

static void send_due_frames(void)
{
    fj_can_frame_t out[FJ_DRIVE_MAX_TX];
    send_frames(out, fj_drive_poll(&drive, out, FJ_DRIVE_MAX_TX));
}

static void show_state(void)
{
    const uint32_t ms = fj_g4_millis();
    switch (fj_drive_state(&drive)) {
    case FJ_STATE_ENABLED:
        fj_g4_led_set(true);
        break;
    case FJ_STATE_FAULT:
        fj_g4_led_set(((ms / 125U) & 1U) != 0U);
        break;
    case FJ_STATE_DISABLED:
    case FJ_STATE_READY:
        fj_g4_led_set(((ms / 500U) & 1U) != 0U);
        break;
    }
}

#if FJ_STM32G4_DRIVE_MODE
static void feed_board_sample(void)
{
    fj_sensor_sample_t s;
    fj_g4_encoders_read(&s.link_counts, &s.motor_counts);
    s.current_code = fj_g4_adc_read();
    fj_drive_set_sample(&drive, &s);
}
#endif

/* One control period. sensor_rx_us: when the Sensor frame it answers arrived (0: no such frame). */
static void control_period(uint32_t sensor_rx_us)
{
    const uint32_t t0 = fj_g4_micros();
#if FJ_STM32G4_DRIVE_MODE
    feed_board_sample();
#endif
    fj_can_frame_t out[FJ_DRIVE_MAX_TX];
    const size_t n = fj_drive_tick(&drive, out, FJ_DRIVE_MAX_TX);
    port.sample_pending = false;
#if FJ_STM32G4_DRIVE_MODE
    fj_g4_pwm_apply(fj_drive_voltage(&drive), FJ_STM32G4_VBUS_V, fj_drive_state(&drive) == FJ_STATE_ENABLED);
#endif
    send_frames(out, n);
    const uint32_t t1 = fj_g4_micros();
    if (!port.lockstep) { /* as fj-drive: no wall-clock telemetry when the emulator owns time */
        fj_drive_timing_t timing;
        timing.period_us = port.ticked ? saturate_u16(t0 - port.last_tick_us) : 0U;
        timing.compute_us = saturate_u16(t1 - t0);
        timing.latency_us = (sensor_rx_us != 0U) ? saturate_u16(t1 - sensor_rx_us) : 0U;
        timing.jitter_us = saturate_u16(port.lateness_max_us);
        timing.deadline_misses = port.deadline_misses;
        fj_drive_set_timing(&drive, &timing);
    }
    port.last_tick_us = t0;
    port.ticked = true;
    show_state();
    if ((fj_drive_state(&drive) != FJ_STATE_ENABLED) && (fj_drive_period_us(&drive) != port.period_us)) {
        timer_program(); /* control.rate_hz was written over CAN (refused while ENABLED) */
    }
}

static void note_lateness(uint32_t late_us)
{
    port.lateness_max_us = (late_us > port.lateness_max_us) ? late_us : port.lateness_max_us;
    if (late_us > port.period_us) {
        port.deadline_misses += late_us / port.period_us;
    }
}

void fj_g4_isr_fdcan1_it0(void)
{
    const uint32_t bus_off_before = fj_g4_can_stats()->bus_off;
    (void)fj_g4_can_service();
    if ((fj_g4_can_stats()->bus_off != bus_off_before) && (fj_drive_state(&drive) == FJ_STATE_ENABLED)) {
        fj_drive_fault(&drive, FJ_PROTO_FAULT_CAN_TX);
    }
    bool sensor = false;
    bool sync = false;
    uint32_t sensor_rx_us = 0U;
    fj_can_frame_t frame;
    while (fj_g4_can_receive(&frame)) {
        const uint32_t cmd = frame.id & FJ_PROTO_CMD_MASK;
        if (FJ_STM32G4_DRIVE_MODE && (cmd == (uint32_t)FJ_CMD_SENSOR)) {
            continue; /* drive mode: the board's own sensors are the only ones */
        }
        const fj_drive_rx_t rx = fj_drive_receive(&drive, &frame);
        if (((rx & FJ_DRIVE_RX_SAMPLE) != 0U) && !port.sample_pending) {
            sensor = true;
            sensor_rx_us = fj_g4_micros();
        }
        port.sample_pending = port.sample_pending || ((rx & FJ_DRIVE_RX_SAMPLE) != 0U);
        sync = sync || ((rx & FJ_DRIVE_RX_SYNC) != 0U);
    }
    send_due_frames(); /* answers due between periods (Heartbeat, ParamResponse) */
    if (!FJ_STM32G4_DRIVE_MODE) {
        if (sync) { /* the emulator's step: its Sensor frame came just before */
            port.lockstep = true;
            port.last_sync_ms = fj_g4_millis();
            control_period((sensor || port.sample_pending) ? fj_g4_micros() : 0U);
            fj_g4_timer_restart(port.period_us); /* the Sync watchdog: one period of ours from now */
        } else if (sensor && !port.lockstep) {
            control_period(sensor_rx_us);
            fj_g4_timer_restart(port.period_us + port.period_us / 2U);
        }
    }
    fj_g4_can_pump(); /* a finished transmission (TC) frees a Tx FIFO element */
}

void fj_g4_isr_tim6_dac(void)
{
    const uint32_t late_us = fj_g4_timer_elapsed_us();
    if (!fj_g4_timer_ack()) {
        return; /* the DAC's underrun shares this vector; no DAC is used */
    }
    if (FJ_STM32G4_DRIVE_MODE) {
        note_lateness(late_us);
        control_period(0U);
        if (fj_g4_timer_ack()) {
            port.deadline_misses++; /* the period took longer than a period: that one is skipped */
        }
        return;
    }
    if (port.lockstep) { /* time is the emulator's; a period of ours without a Sync counts */
        if (fj_drive_sync_missed(&drive)) {
            send_due_frames(); /* SYNC_TIMEOUT's Heartbeat (nothing when it was sent already) */
        }
        fj_g4_timer_set_period(port.period_us);
        if ((fj_g4_millis() - port.last_sync_ms) > FJ_G4_LOCKSTEP_END_MS) {
            port.lockstep = false; /* no emulator any more: realtime from the next Sensor frame */
        }
        return;
    }
    note_lateness(late_us);
    control_period(0U); /* no new Sensor frame for 1.5 periods (or one since the last fallback) */
    fj_g4_timer_set_period(port.period_us);
}

/* The compiled-in settings (fj_g4_config.h) over the defaults; *bad_index: the failing setting's position. */
/* The board's limits, from fj_g4_config.h and the power stage's supply. */
static const fj_drive_limits_t board_limits = {FJ_STM32G4_VBUS_V, FJ_G4_MAX_SENSOR_TIMEOUT_PERIODS,
                                               FJ_G4_SYNC_TIMEOUT_PERIODS, FJ_G4_MAX_RATE_HZ};

static fj_status_t load_config(fj_drive_config_t *cfg, uint32_t *bad_index)
{
    fj_drive_config_default(cfg);
    return fj_drive_config_apply(cfg, fj_g4_settings, fj_g4_settings_count, bad_index);
}

int main(void)
{
    fj_g4_clock_init();
    fj_g4_systick_init();
    fj_g4_led_init();

    static fj_drive_config_t cfg; /* static: no 1 KiB on the stack */
    uint32_t bad_index = 0U;
    fj_status_t st = load_config(&cfg, &bad_index);
    if (st == FJ_OK) {
        st = fj_drive_init(&drive, &cfg, &board_limits, &bad_index);
    }
    if (st != FJ_OK) {
        /* Built-in settings that do not hold: run with the defaults and a latched CONFIG fault,
         * so that the host sees why in the first Heartbeat (a debugger: st and bad_index). */
        fj_drive_config_default(&cfg);
        if (fj_drive_init(&drive, &cfg, &board_limits, NULL) != FJ_OK) {
            for (;;) {
                fj_g4_led_set(((fj_g4_millis() / 50U) & 1U) != 0U);
            }
        }
        fj_drive_fault(&drive, FJ_PROTO_FAULT_CONFIG);
    }
    fj_drive_allow_insecure(&drive); /* classic CAN, no key this round (docs/authentication.md) */

#if FJ_STM32G4_DRIVE_MODE
    fj_g4_pwm_init(); /* outputs off until ENABLED */
    fj_g4_encoders_init();
    fj_g4_adc_init();
#endif
    fj_g4_can_init(fj_drive_node(&drive));
    timer_program();
    fj_g4_irq_enable(G4_IRQ_FDCAN1_IT0, FJ_G4_PRIO_CONTROL);
    fj_g4_irq_enable(G4_IRQ_TIM6_DAC, FJ_G4_PRIO_CONTROL);
    for (;;) {
        __asm__ volatile("wfi");
    }
}
