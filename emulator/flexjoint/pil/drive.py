"""Drive mode (``flexjoint pil --mode drive``): the drive-mode image (``fj-drive-stm32g4-drive.elf``)
reads the plant through the board's own sensors and drives it through its PWM, clocked by its own
TIM6; CAN carries the state machine, the parameters and the telemetry only (its Sensor frames are
ignored by the image, so none are sent).

Per control period k, from the k-th TIM6 update event after ENABLE (t_k): the arm's state is sampled
(``PlantSide.sample``) into the encoder timers' positions (TIM3: link, TIM2: motor shaft, the
counts the Sensor frame would carry) and the current input of ADC1 (IN6); the image runs until the
next update event; every write of TIM1's CCR1, CCR2 or BDTR during the period becomes a voltage
request at its instant: supply x (CCR1 - CCR2) / ARR with BDTR.MOE set (the H-bridge's mean
voltage: half-bridge A at duty CCR1/ARR, B at CCR2/ARR), 0 V with MOE clear (every gate off; the
motor's freewheeling current is not modelled); the power stage (saturation, ``actuator.delay_s``)
holds it while the arm is integrated to t_{k+1}. The PWM's switching ripple, the dead time and
the ADC's sampling instant within the period are not modelled.
"""

from __future__ import annotations

import copy

import numpy as np

from flexjoint.can import protocol as proto
from flexjoint.pil.board import Board
from flexjoint.pil.bus import PilBus
from flexjoint.pil.errors import PilError
from flexjoint.pil.peripherals.base import SYSCLK_HZ
from flexjoint.pil.peripherals.timers import ARR, BDTR, CCR1, CCR2, Timer
from flexjoint.pil.session import PilEmulator
from flexjoint.runs.progress import progress_bar

ADC_CHANNEL = 6  # ADC1_IN6 = PC0 (fj_g4_board.c)
MOE = 1 << 15
REF_SEARCH = 16  # the drive may have run this many periods ENABLED before the run's first, at most


def pwm_volts(tim1: Timer, supply_v: float) -> float:
    """The H-bridge's mean voltage from TIM1's compare registers and MOE."""
    arr = tim1.regs[ARR] & 0xFFFF
    if not tim1.regs[BDTR] & MOE or arr == 0:
        return 0.0
    return supply_v * ((tim1.regs[CCR1] & 0xFFFF) - (tim1.regs[CCR2] & 0xFFFF)) / arr


def present_sensors(board: Board, emulator: PilEmulator) -> None:
    """The sensors' reading of the arm as it is now (on a copy of the sensors: the run's own readings
    are not disturbed), for the image's periods before the run starts."""
    raw = copy.deepcopy(emulator.side.sensors).sample(emulator.side.plant.state)
    board.timers["TIM3"].position, board.timers["TIM2"].position = raw.link_counts, raw.motor_counts
    board.adc.inputs[ADC_CHANNEL] = raw.current_code


def run_periods(
    emulator: PilEmulator, board: Board, bus: PilBus, progress: bool | None = None
) -> tuple[dict[str, np.ndarray], list[int]]:
    """Runs the scenario's periods in drive mode; returns the series and the image's instruction
    count at each period's start."""
    scenario, side, machine = emulator.scenario, emulator.side, board.machine
    supply = scenario.actuator.supply_v
    tim1, tim6 = board.timers["TIM1"], board.tim6
    changes: list[tuple[int, float]] = []
    tim1.on_output = lambda t: changes.append((machine.clock.now, pwm_volts(t, supply)))
    n = scenario.periods
    commanded = np.full(n, 0.0)
    status = np.full(n, 0, dtype=np.int32)
    theta = np.full((n, 3), 0.0)
    log_t = np.full(n, 0.0)
    starts: list[int] = []
    y_full = emulator.drive_reference(n + REF_SEARCH)  # from the arm as it is now, as the drive's first sample
    y_refs: list[tuple[int, float]] = []  # (period, the drive's y_r from a Telemetry Y_REF page in it)
    nxt = tim6.next_event()
    if nxt is None:
        raise PilError("TIM6 is not running after ENABLE: not a drive-mode image (--mode drive runs fj-drive-stm32g4-drive.elf)")
    machine.run_until(nxt)
    t0 = nxt
    steps = 0
    with progress_bar(n, f"pil drive {scenario.name}", "step", progress) as bar:
        try:
            for k in range(n):
                t_k = machine.clock.now
                starts.append(machine.instructions)
                raw = side.sample(k)
                board.timers["TIM3"].position, board.timers["TIM2"].position = raw.link_counts, raw.motor_counts
                board.adc.inputs[ADC_CHANNEL] = raw.current_code
                changes.clear()
                end = tim6.next_event()
                machine.run_until(end if end is not None else t_k + round(SYSCLK_HZ / scenario.rate_hz))
                emulator.at((machine.clock.now - t0) / SYSCLK_HZ)
                while bus.pending():
                    frame = emulator.receive(0.0)
                    if (
                        frame is not None
                        and frame.cmd == proto.Cmd.TELEMETRY
                        and frame.signals["page"] == proto.TelemetryPage.Y_REF
                    ):
                        y_refs.append((k, float(frame.signals["y_ref"])))
                for t, v in changes:
                    side.command(k, v, offset_s=(t - t_k) / SYSCLK_HZ)
                side.advance(k)
                commanded[k] = pwm_volts(tim1, supply)
                status[k] = 1 if emulator.drive_state == proto.DriveState.FAULT else 0
                theta[k] = (emulator.theta[2], emulator.theta[4], emulator.theta[5])
                log_t[k] = (machine.clock.now - t0) / SYSCLK_HZ
                steps = k + 1
                if k % 1000 == 999:
                    bar.update(1000)
        except KeyboardInterrupt:
            emulator.interrupted = True
    starts.append(machine.instructions)
    emulator.at(steps / scenario.rate_hz)
    s = side.series(steps)
    s["drive.u"] = commanded[:steps]
    s["drive.status"] = status[:steps]
    shift = reference_shift(y_full, y_refs)
    if shift is None:
        emulator.stop_reason = (
            emulator.stop_reason or "the drive's reference (Telemetry Y_REF) matches no shift of the scenario's"
        )
        shift = 0
    s["drive.y_r"] = y_full[shift : shift + steps]
    for i, j in enumerate((2, 4, 5)):
        s[f"drive.theta{j}_norm"] = theta[:steps, i]
    s["emulator.log_t"] = log_t[:steps]
    return s, starts


def reference_shift(y_full: np.ndarray, y_refs: list[tuple[int, float]]) -> int | None:
    """How many of its periods the drive ran ENABLED before the run's first (0 .. REF_SEARCH - 1): the
    shift of the scenario's reference that the drive's reported y_r (float32) matches, or None."""
    if not y_refs:
        return None
    best: tuple[float, int] | None = None
    for shift in range(REF_SEARCH):
        err = max(abs(float(y_full[k + shift]) - y) for k, y in y_refs if k + shift < len(y_full))
        best = (err, shift) if best is None or err < best[0] else best
    return best[1] if best is not None and best[0] < 1e-5 else None
