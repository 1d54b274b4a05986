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

import math
import time
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from flexjoint import core
from flexjoint.can.protocol import voltage_on_wire
from flexjoint.plant.arm import flat_input, sine_derivatives
from flexjoint.runs.plant_side import PlantSide
from flexjoint.runs.scenario import Scenario


@dataclass
class SimResult:
    """Time series of one run (``series``) and its summary (``summary``)."""

    scenario: Scenario
    series: dict[str, np.ndarray]
    summary: dict[str, object] = field(default_factory=dict)


def run(scenario: Scenario, progress: bool | None = None) -> SimResult:
    """Runs the scenario to its end (or to the first drive error, which stops the motor).

    ``progress``: show a progress bar (None: only on a terminal).
    """
    loop = core.Loop(scenario.drive_config())
    n = scenario.periods
    side = PlantSide(scenario, n)
    names = core.signal_names()
    drive = np.zeros((n, len(names)), dtype=np.float32)
    status = np.zeros(n, dtype=np.int32)

    wall0 = time.perf_counter()
    steps = 0
    interrupted = False
    with tqdm(total=n, desc=f"sim {scenario.name}", unit="step", unit_scale=True, disable=None if progress is None else not progress,
              mininterval=0.5, leave=False) as bar:
        try:
            for k in range(n):
                raw = side.sample(k)
                u = loop.step(raw.link_counts, raw.motor_counts, raw.current_code)
                status[k] = loop.status
                drive[k] = loop.signals()
                side.command(k, voltage_on_wire(u))
                steps = k + 1
                if loop.status != 0:
                    side.hold(k)
                    break  # a drive fault: the output is 0 V and the run ends here
                side.advance(k)
                if k % 1000 == 999:
                    bar.update(1000)
        except KeyboardInterrupt:  # Ctrl-C: keep what ran; the outputs (and the LCM log) are written
            interrupted = True
    wall = time.perf_counter() - wall0

    series = side.series(steps)
    for j, name in enumerate(names):
        series[f"drive.{name}"] = drive[:steps, j]
    series["drive.status"] = status[:steps]
    result = SimResult(scenario, series)
    result.summary = summarize(scenario, series, wall_s=wall, saturated_fraction=side.actuator.saturated_fraction)
    result.summary["interrupted"] = interrupted
    return result


def required_voltage(scenario: Scenario) -> dict[str, float]:
    """What exact tracking of the (unsaturated) reference would need on the true arm (NOTES.md physics check)."""
    start, end = scenario.window_s
    t = np.linspace(start, end, 4001)
    y = sine_derivatives(t, *(scenario.number(f"reference.{k}") for k in ("amplitude", "omega", "phase", "offset")))
    need = flat_input(scenario.plant, y)
    return {"peak_voltage_v": float(np.max(np.abs(need["u"]))), "peak_current_a": float(np.max(np.abs(need["i"])))}


def high_frequency_rms(x: np.ndarray, rate_hz: float, cutoff_hz: float = 50.0) -> float:
    """RMS of the part of ``x`` (sampled at ``rate_hz``) above ``cutoff_hz``.

    The mean is removed, the segment is transformed with ``numpy.fft.rfft`` and only the bins with
    f > ``cutoff_hz`` are kept; by Parseval their power is the mean square of that part of ``x``
    (every bin but DC and, for an even length, Nyquist stands for two bins of the full spectrum).
    A sine of amplitude A at a frequency above the cutoff (an integer number of periods long) gives
    A / sqrt(2). NaN for an empty segment.
    """
    n = len(x)
    if n == 0:
        return math.nan
    spectrum = np.fft.rfft(x - np.mean(x))
    freq = np.fft.rfftfreq(n, d=1.0 / rate_hz)
    weight = np.full(len(spectrum), 2.0)
    weight[0] = 1.0
    if n % 2 == 0:
        weight[-1] = 1.0
    keep = freq > cutoff_hz
    return float(np.sqrt(np.sum(weight[keep] * np.abs(spectrum[keep]) ** 2)) / n)


def step_rms(x: np.ndarray) -> float:
    """RMS of ``x(k) - x(k-1)`` (NaN with fewer than two samples)."""
    return float(np.sqrt(np.mean(np.diff(x) ** 2))) if len(x) > 1 else math.nan


def summarize(scenario: Scenario, s: dict[str, np.ndarray], wall_s: float, saturated_fraction: float) -> dict[str, object]:
    start, end = scenario.window_s
    t = s["t"]
    e = s["truth.q1"] - s["drive.y_r"].astype(np.float64)
    in_window = (t >= start - 1e-9) & (t <= end + 1e-9)
    completed = len(t) == int(round(scenario.duration_s * scenario.rate_hz))
    finite = all(np.all(np.isfinite(v)) for v in s.values())
    drive_errors = int(np.count_nonzero(s["drive.status"]))
    u_N = scenario.number("controller.u_N")
    u = s["truth.u_applied"]
    saturated = np.abs(s["drive.u"]) >= u_N * (1.0 - 1e-6)
    need = required_voltage(scenario)
    scored = completed and bool(np.any(in_window))
    rms = float(np.sqrt(np.mean(e[in_window] ** 2))) if scored else math.nan
    max_err = float(np.max(np.abs(e[in_window]))) if scored else math.nan
    u_window = u[in_window]
    voltage_step = step_rms(u_window) if scored else math.nan
    voltage_hf = high_frequency_rms(u_window, scenario.rate_hz) if scored else math.nan
    theta = {f"theta{j}": float(s[f"drive.theta{j}_norm"][-1]) for j in (2, 4, 5)}
    supply = scenario.actuator.supply_v
    feasible = need["peak_voltage_v"] <= supply
    tracks = completed and finite and rms <= 0.05 * max(abs(scenario.number("reference.amplitude")), 1e-9)
    if tracks:
        verdict = f"tracks: RMS error {rms:.4f} rad over [{start:g}, {end:g}] s"
    elif not feasible:
        verdict = (f"does not track (RMS error {rms:.3f} rad): exact tracking needs {need['peak_voltage_v']:.0f} V peak "
                   f"on this arm, the supply gives {supply:g} V")
    else:
        verdict = f"does not track (RMS error {rms:.3f} rad) although {need['peak_voltage_v']:.2f} V peak would suffice"
    sat_end = float(t[saturated][-1]) if np.any(saturated) else 0.0
    return {
        "scenario": scenario.name,
        "description": scenario.run.description,
        "duration_s": scenario.duration_s,
        "completed": completed,
        "simulated_s": float(len(t) / scenario.rate_hz),
        "control_rate_hz": scenario.rate_hz,
        "window_s": [start, end],
        "rms_error_rad": rms,
        "max_error_rad": max_err,
        "saturated_fraction": float(np.mean(saturated)) if len(t) else 0.0,
        "saturated_fraction_in_window": float(np.mean(saturated[in_window])) if np.any(in_window) else 0.0,
        "actuator_saturated_fraction": saturated_fraction,
        "last_saturated_s": sat_end,
        "max_abs_voltage_v": float(np.max(np.abs(u))) if len(u) else 0.0,
        "max_abs_voltage_in_window_v": float(np.max(np.abs(u[in_window]))) if np.any(in_window) else 0.0,
        "voltage_step_rms_v": voltage_step,
        "voltage_hf_rms_v": voltage_hf,
        "bounded": bool(completed and finite and drive_errors == 0),
        "drive_errors": drive_errors,
        "first_drive_error": core.status_str(int(s["drive.status"][np.flatnonzero(s["drive.status"])[0]])) if drive_errors else None,
        "max_abs_state": {name: float(np.max(np.abs(s[f"truth.{name}"]))) for name in ("q1", "q1_dot", "q2", "q2_dot", "i")},
        "theta_norms": theta,
        "tracking_needs": need,
        "tracks": bool(tracks),
        "verdict": verdict,
        "wall_time_s": wall_s,
        "realtime_factor": float(len(t) / scenario.rate_hz / wall_s) if wall_s > 0 else math.inf,
    }
