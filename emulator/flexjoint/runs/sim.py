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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flexjoint import core
from flexjoint.can.protocol import voltage_on_wire
from flexjoint.runs.plant_side import PlantDiverged, PlantSide
from flexjoint.runs.progress import progress_bar
from flexjoint.runs.scenario import Scenario
from flexjoint.runs.summary import RunSummary, TrackingMetrics, summarize, tracking_metrics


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
    stop_reason: str | None = None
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
        except PlantDiverged as e:  # period `steps` could not be sampled: what ran before is kept
            stop_reason = str(e)
    wall = time.perf_counter() - wall0

    series = side.series(steps)
    for j, name in enumerate(names):
        series[f"drive.{name}"] = drive[:steps, j]
    series["drive.status"] = status[:steps]
    summary = summarize(
        scenario,
        series,
        wall_s=wall,
        saturated_fraction=side.actuator.saturated_fraction,
        interrupted=interrupted,
        stop_reason=stop_reason,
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


@dataclass
class ManyResult:
    """What :func:`run_many` gives: each plant's scores, in order, and the CPU seconds of the process
    in compiled batches (and in :func:`run` for a plant that ran alone: ``loop_cpu_s``) and in the
    whole call (``cpu_s``): what a plant costs, whatever else the machine runs."""

    metrics: list[TrackingMetrics]
    loop_cpu_s: float
    cpu_s: float


def run_many(scenarios: Sequence[Scenario]) -> ManyResult:
    """The campaign's scores (``summary.TrackingMetrics``) of scenarios that differ only in their arm
    (``plant.*``: a campaign's chunk of plants), their closed loops stepped together: per batch of
    ``CHUNK`` periods one call of compiled code (``core.SimBatch``, ``fj_sim_run_many``) steps every
    plant still running, from one ``fj_loop_init`` (the drive's configuration is the same) and one
    draw of the sensor noise for all (the same sensors and seed, so the same noise), and the scores
    come from ``summary.tracking_metrics`` over all of them at once. Each equals, bit for bit, the
    fields of ``run(scenario).summary`` (``tests/python/test_sim_many.py``): a plant that the batch
    leaves to Python (a state the sensors cannot read) or a scenario it does not fit runs alone
    through :func:`run`."""
    cpu0 = time.process_time()
    if not scenarios:
        return ManyResult([], 0.0, 0.0)
    first = scenarios[0]
    if any(_without_arm(s) != _without_arm(first) for s in scenarios[1:]):
        raise ValueError("run_many: the scenarios differ in more than their arm (plant.*)")
    n, count = first.periods, len(scenarios)
    sides = [PlantSide(s, 0) for s in scenarios]
    sims = [side.batch_state() for side in sides]
    batch_sims = [sim for sim in sims if sim is not None]
    if len(batch_sims) < count:  # a scenario the compiled loop does not fit (PlantSide.batched)
        runs = [_alone(s) for s in scenarios]
        return ManyResult([m for m, _ in runs], sum(s for _, s in runs), time.process_time() - cpu0)
    batch = core.SimBatch(core.Loop(first.drive_config()), batch_sims)
    noise = sides[0].sensors.peek_noise(n)
    names = core.signal_names()
    y_col, u_col = names.index("y_r"), names.index("u")
    q1, applied = np.zeros((count, n)), np.zeros((count, n))
    y_r, drive_u = np.zeros((count, n), dtype=np.float32), np.zeros((count, n), dtype=np.float32)
    errors, finite = np.zeros(count, dtype=np.int64), np.ones(count, dtype=bool)
    steps = np.full(count, n)
    alone: list[int] = []  # plants the batch left to Python
    block = (count, min(CHUNK, n))
    truth_buf, applied_buf = np.zeros((*block, 5)), np.zeros(block)
    status_buf, signals_buf = np.zeros(block, dtype=np.int32), np.zeros((*block, len(names)), dtype=np.float32)
    active = list(range(count))
    loop_cpu_s = 0.0
    for k0 in range(0, n, CHUNK):
        if not active:
            break
        k_end = min(n, k0 + CHUNK)
        shape = (len(active), k_end - k0)
        truth, app = _head(truth_buf, (*shape, 5)), _head(applied_buf, shape)
        status, signals = _head(status_buf, shape), _head(signals_buf, (*shape, len(names)))
        tick = time.process_time()
        done = batch.run(active, k0, k_end, None if noise is None else noise[k0:k_end], truth, app, status, signals)
        loop_cpu_s += time.process_time() - tick
        batch_rows = np.array(active)
        if np.all(done == k_end):  # every plant ran the whole batch: its rows in one go
            q1[batch_rows, k0:k_end], applied[batch_rows, k0:k_end] = truth[:, :, 0], app
            y_r[batch_rows, k0:k_end], drive_u[batch_rows, k0:k_end] = signals[:, :, y_col], signals[:, :, u_col]
            errors[batch_rows] += np.count_nonzero(status, axis=1)
            finite[batch_rows] &= (
                np.isfinite(truth).all(axis=(1, 2)) & np.isfinite(app).all(axis=1) & np.isfinite(signals).all(axis=(1, 2))
            )
            faulted = status[:, -1] != 0  # in the batch's last period: the run ends there
            steps[batch_rows[faulted]] = k_end
            active = [int(m) for m in batch_rows[~faulted]]
            continue
        running = []
        for j, m in enumerate(active):
            r = int(done[j]) - k0  # periods of this batch the plant ran
            q1[m, k0 : k0 + r] = truth[j, :r, 0]
            applied[m, k0 : k0 + r] = app[j, :r]
            y_r[m, k0 : k0 + r] = signals[j, :r, y_col]
            drive_u[m, k0 : k0 + r] = signals[j, :r, u_col]
            errors[m] += np.count_nonzero(status[j, :r])
            finite[m] &= bool(
                np.isfinite(truth[j, :r]).all() and np.isfinite(app[j, :r]).all() and np.isfinite(signals[j, :r]).all()
            )
            if r > 0 and status[j, r - 1] != 0:  # the drive faulted: the run ends there
                steps[m] = k0 + r
            elif r < k_end - k0:
                alone.append(m)
            else:
                running.append(m)
        active = running
    metrics: dict[int, TrackingMetrics] = {}
    for m in alone:
        metrics[m], seconds = _alone(scenarios[m])
        loop_cpu_s += seconds
    t = np.arange(n) * (1.0 / first.rate_hz)  # PlantSide.series
    for length in sorted({int(steps[m]) for m in range(count) if m not in metrics}):
        rows = [m for m in range(count) if m not in metrics and steps[m] == length]
        scores = tracking_metrics(
            first,
            t[:length],
            np.ascontiguousarray(q1[rows, :length]),
            np.ascontiguousarray(y_r[rows, :length]),
            np.ascontiguousarray(drive_u[rows, :length]),
            np.ascontiguousarray(applied[rows, :length]),
            errors[rows],
            finite[rows],
        )
        metrics.update(zip(rows, scores, strict=True))
    return ManyResult([metrics[m] for m in range(count)], loop_cpu_s, time.process_time() - cpu0)


def _without_arm(scenario: Scenario) -> tuple[object, ...]:
    """What the plants of one ``run_many`` share: everything but the arm's ``plant.*`` values."""
    values = {k: v for k, v in scenario.values.items() if not k.startswith("plant.") or k in ("plant.x0", "plant.substep_s")}
    return (values, scenario.run, scenario.x0, scenario.substep_s, scenario.sensors, scenario.actuator, scenario.bus)


def _head(buffer: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """The first elements of ``buffer`` as a C-contiguous array of ``shape`` (a view)."""
    return buffer.reshape(-1)[: int(np.prod(shape))].reshape(shape)


def _alone(scenario: Scenario) -> tuple[TrackingMetrics, float]:
    """One plant's scores through :func:`run` (the reference ``run_many`` equals) and its CPU seconds."""
    cpu0 = time.process_time()
    s = run(scenario, progress=False).summary
    return TrackingMetrics(
        rms_error_rad=s["rms_error_rad"],
        max_error_rad=s["max_error_rad"],
        saturated_fraction=s["saturated_fraction"],
        saturated_fraction_in_window=s["saturated_fraction_in_window"],
        voltage_step_rms_v=s["voltage_step_rms_v"],
        voltage_hf_rms_v=s["voltage_hf_rms_v"],
        bounded=s["bounded"],
    ), time.process_time() - cpu0
