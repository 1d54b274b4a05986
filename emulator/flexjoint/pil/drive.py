"""Drive mode (``flexjoint pil --mode drive``): the drive-mode image (``fj-drive-stm32g4-drive.elf``)
reads the plant through the board's own sensors and drives it through its PWM, clocked by its own
TIM6; CAN carries the state machine, the parameters and the telemetry only (its Sensor frames are
ignored by the image, so none are sent).

Per control period k, from the k-th TIM6 update event after ENABLE (t_k): the arm's state is sampled
(``PlantSide.sample``) into the encoder timers' positions (TIM3: link, TIM2: motor shaft, the
counts the Sensor frame would carry) and the current-sense amplifier's output (its 12-bit code as
a voltage on the pins it is wired to, ``board.CURRENT_PINS``: ADC1 and the comparators read it);
the image runs until the next update event; every write of TIM1's CCR1, CCR2 or BDTR, and every
break, during the period becomes a voltage request at its instant: the bus voltage x (CCR1 - CCR2)
/ ARR with BDTR.MOE set (the H-bridge's mean voltage: half-bridge A at duty CCR1/ARR, B at
CCR2/ARR), 0 V with MOE clear (every gate off; the motor's freewheeling current is not modelled);
the power stage (saturation, ``actuator.delay_s``) holds it while the arm is integrated to t_{k+1}.
The bus voltage is the scenario's supply (``actuator.supply_v``) unless the harness steps it
(``Board.set_bus_voltage``), measured by the image through the divider on PC2. The PWM's
switching ripple, the dead time and the ADC's sampling instant within the period are not modelled
(an ADC conversion triggered by TIM1 converts the inputs as they are at its trigger).
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np

from flexjoint.can import protocol as proto
from flexjoint.pil.board import Board
from flexjoint.pil.bus import PilBus
from flexjoint.pil.errors import PilError
from flexjoint.pil.peripherals.base import SYSCLK_HZ
from flexjoint.pil.peripherals.timers import ARR, BDTR, CCR1, CCR2, Timer
from flexjoint.pil.session import PilEmulator
from flexjoint.runs.progress import progress_bar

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
    board.set_current_code(raw.current_code)
    board.set_bus_voltage(emulator.scenario.actuator.supply_v)


class DriveLoop:
    """The drive-mode periods, one ``step`` at a time (``run_periods`` runs them all; the fault
    harness, ``harness.py``, steps them with its injections in between). ``before_period(k)``, if
    set, runs after the plant's sample is presented and before the image runs the period (an
    injection that overrides a sensor there)."""

    def __init__(self, emulator: PilEmulator, board: Board, bus: PilBus, periods: int) -> None:
        self.emulator, self.board, self.bus, self.periods = emulator, board, bus, periods
        self.changes: list[tuple[int, float]] = []
        board.tim1.on_output = lambda t: self.changes.append((board.machine.clock.now, pwm_volts(t, board.bus_v)))
        self.commanded = np.full(periods, 0.0)
        self.status = np.full(periods, 0, dtype=np.int32)
        self.theta = np.full((periods, 3), 0.0)
        self.log_t = np.full(periods, 0.0)
        self.starts: list[int] = []
        self.y_full = emulator.drive_reference(periods + REF_SEARCH)  # from the arm as it is now, as the drive's first sample
        self.y_refs: list[tuple[int, float]] = []  # (period, the drive's y_r from a Telemetry Y_REF page in it)
        self.frames: list[tuple[int, proto.Frame]] = []  # (period, frame) of every valid frame the image sent
        self.before_period: Callable[[int], None] | None = None
        self.steps = 0
        nxt = board.tim6.next_event()
        if nxt is None:
            raise PilError(
                "TIM6 is not running after ENABLE: not a drive-mode image (--mode drive runs fj-drive-stm32g4-drive.elf)"
            )
        board.machine.run_until(nxt)
        self.t0 = nxt
        self.period_cycles = round(SYSCLK_HZ / emulator.scenario.rate_hz)

    def step(self, k: int) -> None:
        """Period k: sample, run the image to its next TIM6 update, apply its voltage, advance the arm."""
        emulator, board, machine, side = self.emulator, self.board, self.board.machine, self.emulator.side
        t_k = machine.clock.now
        self.starts.append(machine.instructions)
        raw = side.sample(k)
        board.timers["TIM3"].position, board.timers["TIM2"].position = raw.link_counts, raw.motor_counts
        board.set_current_code(raw.current_code)
        if self.before_period is not None:
            self.before_period(k)
        self.changes.clear()
        end = board.tim6.next_event()
        machine.run_until(end if end is not None and end > t_k else t_k + self.period_cycles)
        emulator.at((machine.clock.now - self.t0) / SYSCLK_HZ)
        while self.bus.pending():
            frame = emulator.receive(0.0)
            if frame is None:
                continue
            self.frames.append((k, frame))
            if frame.cmd == proto.Cmd.TELEMETRY and frame.signals["page"] == proto.TelemetryPage.Y_REF:
                self.y_refs.append((k, float(frame.signals["y_ref"])))
        for t, v in self.changes:
            side.command(k, v, offset_s=(t - t_k) / SYSCLK_HZ)
        side.advance(k)
        self.commanded[k] = pwm_volts(board.tim1, board.bus_v)
        self.status[k] = 1 if emulator.drive_state == proto.DriveState.FAULT else 0
        self.theta[k] = (emulator.theta[2], emulator.theta[4], emulator.theta[5])
        self.log_t[k] = (machine.clock.now - self.t0) / SYSCLK_HZ
        self.steps = k + 1

    def series(self) -> dict[str, np.ndarray]:
        """The time series of the periods run (as ``flexjoint hil`` writes them)."""
        steps, emulator = self.steps, self.emulator
        emulator.at(steps / emulator.scenario.rate_hz)
        s = emulator.side.series(steps)
        s["drive.u"] = self.commanded[:steps]
        s["drive.status"] = self.status[:steps]
        shift = reference_shift(self.y_full, self.y_refs)
        if shift is None:
            emulator.stop_reason = (
                emulator.stop_reason or "the drive's reference (Telemetry Y_REF) matches no shift of the scenario's"
            )
            shift = 0
        s["drive.y_r"] = self.y_full[shift : shift + steps]
        for i, j in enumerate((2, 4, 5)):
            s[f"drive.theta{j}_norm"] = self.theta[:steps, i]
        s["emulator.log_t"] = self.log_t[:steps]
        return s


def run_periods(
    emulator: PilEmulator, board: Board, bus: PilBus, progress: bool | None = None
) -> tuple[dict[str, np.ndarray], list[int]]:
    """Runs the scenario's periods in drive mode; returns the series and the image's instruction
    count at each period's start."""
    n = emulator.scenario.periods
    loop = DriveLoop(emulator, board, bus, n)
    with progress_bar(n, f"pil drive {emulator.scenario.name}", "step", progress) as bar:
        try:
            for k in range(n):
                loop.step(k)
                if k % 1000 == 999:
                    bar.update(1000)
        except KeyboardInterrupt:
            emulator.interrupted = True
    loop.starts.append(board.machine.instructions)
    return loop.series(), loop.starts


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
