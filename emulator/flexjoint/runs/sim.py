"""In-process closed loop: the C core against the plant model, in lockstep.

Per control period k (t_k = k Ts): the sensors sample the true state, the drive (the C core,
``fj_loop_step``) turns the raw readings into a voltage, which is rounded to the VoltageCmd
frame's 1 mV exactly as a run over CAN rounds it (``protocol.voltage_on_wire``); the power stage
saturates it at its supply and, from the instant the command would reach it over the bus
(``timing.py``: the frames of the lockstep exchange at ``bus.bitrate``, plus ``actuator.delay_s``),
holds it (zero-order hold) while the plant integrates to t_{k+1}. The emulator owns time: the
drive only counts periods. So ``flexjoint hil --lockstep`` over vcan reproduces this trajectory
bit for bit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from flexjoint import core
from flexjoint.can.protocol import voltage_on_wire
from flexjoint.runs.plant_side import PlantSide
from flexjoint.runs.progress import progress_bar
from flexjoint.runs.scenario import Scenario
from flexjoint.runs.summary import RunSummary, summarize


@dataclass
class SimResult:
    """Time series of one run (``series``) and its summary (``summary``)."""

    scenario: Scenario
    series: dict[str, np.ndarray]
    summary: RunSummary


CHUNK = 1000
"""Periods per compiled batch (``PlantSide.run``): Ctrl-C and the progress bar act between batches."""


def run(scenario: Scenario, progress: bool | None = None, batched: bool = True) -> SimResult:
    """Runs the scenario to its end (or to the first drive error, which stops the motor).

    ``progress``: show a progress bar (None: only on a terminal). ``batched``: step the loop in
    compiled batches of ``CHUNK`` periods (``PlantSide.run``); False steps every period through the
    Python methods, as the emulator on a bus does: the same series bit for bit, some 30 times slower.
    """
    loop = core.Loop(scenario.drive_config())
    n = scenario.periods
    side = PlantSide(scenario, n)
    names = core.signal_names()
    drive = np.zeros((n, len(names)), dtype=np.float32)
    status = np.zeros(n, dtype=np.int32)

    wall0 = time.perf_counter()
    steps = 0
    faulted = False
    interrupted = False
    with progress_bar(n, f"sim {scenario.name}", "step", progress) as bar:
        try:
            while steps < n and not faulted:
                start, end = steps, min(n, steps + CHUNK)
                if batched:
                    steps = side.run(loop, steps, end, drive, status)
                    faulted = steps > start and status[steps - 1] != 0
                while steps < end and not faulted:  # the periods a batch leaves to Python
                    k = steps
                    faulted = not _period(side, loop, k, drive, status)
                    steps = k + 1  # recorded, as an interrupted period is
                    if not faulted:
                        side.advance(k)
                bar.update(steps - start)
        except KeyboardInterrupt:  # Ctrl-C: keep what ran; the outputs (and the LCM log) are written
            interrupted = True
    wall = time.perf_counter() - wall0

    series = side.series(steps)
    for j, name in enumerate(names):
        series[f"drive.{name}"] = drive[:steps, j]
    series["drive.status"] = status[:steps]
    summary = summarize(
        scenario, series, wall_s=wall, saturated_fraction=side.actuator.saturated_fraction, interrupted=interrupted
    )
    return SimResult(scenario, series, summary)


def _period(side: PlantSide, loop: core.Loop, k: int, drive: np.ndarray, status: np.ndarray) -> bool:
    """Period k through the per-period methods up to its command (the caller integrates it); False
    when a drive fault ends the run there (0 V)."""
    raw = side.sample(k)
    u = loop.step(raw.link_counts, raw.motor_counts, raw.current_code)
    status[k] = loop.status
    drive[k] = loop.signals()
    side.command(k, voltage_on_wire(u))
    if loop.status != 0:
        side.hold(k)
        return False
    return True
