"""A run's summary (``summary.json``): one typed record, built here for every kind of run.

``summarize`` computes the fields of every run (sim, over a bus, from a log) from its series;
a run over a bus adds ``BusRunFields`` (``runs.hil``), a report from a log ``LogFields``
(``runs.report``). The RMS error is over the scenario's window, of q1 - y_r with y_r the drive's.
"""

from __future__ import annotations

import math
from typing import Any, TypedDict

import numpy as np

from flexjoint import core
from flexjoint.plant.arm import flat_input, sine_derivatives
from flexjoint.runs.plant_side import TRUTH_NAMES
from flexjoint.runs.scenario import Scenario


class TrackingNeeds(TypedDict):
    """What exact tracking of the unsaturated reference needs on the true arm."""

    peak_voltage_v: float
    peak_current_a: float


class _RunFields(TypedDict):
    scenario: str
    description: str
    duration_s: float
    completed: bool
    simulated_s: float
    control_rate_hz: float
    window_s: list[float]
    rms_error_rad: float
    max_error_rad: float
    saturated_fraction: float
    saturated_fraction_in_window: float
    actuator_saturated_fraction: float
    last_saturated_s: float
    max_abs_voltage_v: float
    max_abs_voltage_in_window_v: float
    voltage_step_rms_v: float
    voltage_hf_rms_v: float
    bounded: bool
    drive_errors: int
    first_drive_error: str | None
    max_abs_state: dict[str, float]
    theta_norms: dict[str, float]
    tracking_needs: TrackingNeeds
    tracks: bool
    verdict: str


class RunSummary(_RunFields, total=False):
    """``summary.json``: the fields of every run, and those of a run in time (wall time and speed;
    not of a report from a log), an interrupted run, a run over a bus and a report from a log."""

    wall_time_s: float
    realtime_factor: float
    speed_x: float
    interrupted: bool
    stop_reason: str | None
    # a run over a bus (runs.hil)
    mode: str
    latency_us: dict[str, Any]
    deadline_misses: dict[str, Any]
    frames: dict[str, Any]
    bus_load: dict[str, float]
    command_timeouts: int
    late_commands: int
    stale_commands: int
    round_trip_us: dict[str, float]
    emulator_lateness_us: dict[str, float]
    drive_final_state: str
    drive_errors_bits: int
    faults_injected: int
    compiled_periods: int  # lockstep periods run in compiled code (runs.lockstep)
    compiled_syscalls_per_period: float  # the emulator's system calls in those periods, a period
    lcm_published: int
    syscall_us: dict[str, float]
    lcm_live: dict[str, Any] | None
    drive_stats: dict[str, Any]
    drive_last_fault: str | None
    drive_exit_status: int | None
    state_request_retries: int
    # a report from a log (runs.report)
    log_messages: dict[str, int]
    missing_ticks: int
    log_integrity: dict[str, Any]


def required_voltage(scenario: Scenario) -> TrackingNeeds:
    """What exact tracking of the (unsaturated) reference would need on the true arm (NOTES.md physics check)."""
    start, end = scenario.window_s
    t = np.linspace(start, end, 4001)
    y = sine_derivatives(t, *(scenario.number(f"reference.{k}") for k in ("amplitude", "omega", "phase", "offset")))
    need = flat_input(scenario.plant, y)
    return TrackingNeeds(peak_voltage_v=float(np.max(np.abs(need["u"]))), peak_current_a=float(np.max(np.abs(need["i"]))))


def high_frequency_rms(x: np.ndarray, rate_hz: float, cutoff_hz: float = 50.0) -> float:
    """RMS of the part of ``x`` (sampled at ``rate_hz``) above ``cutoff_hz``.

    The mean is removed, the segment is transformed with ``numpy.fft.rfft`` and only the bins with
    f > ``cutoff_hz`` are kept; by Parseval their power is the mean square of that part of ``x``
    (every bin but DC and, for an even length, Nyquist stands for two bins of the full spectrum).
    A sine of amplitude A at a frequency above the cutoff (an integer number of periods long) gives
    A / sqrt(2). NaN for an empty segment.
    """
    return float(_high_frequency_rms_rows(x[np.newaxis], rate_hz, cutoff_hz)[0])


def _high_frequency_rms_rows(x: np.ndarray, rate_hz: float, cutoff_hz: float = 50.0) -> np.ndarray:
    """:func:`high_frequency_rms` of each row of ``x``."""
    n = x.shape[1]
    if n == 0:
        return np.full(len(x), math.nan)
    spectrum = np.fft.rfft(x - np.mean(x, axis=1, keepdims=True), axis=1)
    freq = np.fft.rfftfreq(n, d=1.0 / rate_hz)
    weight = np.full(spectrum.shape[1], 2.0)
    weight[0] = 1.0
    if n % 2 == 0:
        weight[-1] = 1.0
    keep = freq > cutoff_hz
    power = np.ascontiguousarray(weight[keep] * np.abs(spectrum[:, keep]) ** 2)  # C order: each row summed alone
    result: np.ndarray = np.sqrt(np.sum(power, axis=1)) / n
    return result


def step_rms(x: np.ndarray) -> float:
    """RMS of ``x(k) - x(k-1)`` (NaN with fewer than two samples)."""
    return float(_step_rms_rows(x[np.newaxis])[0])


def _step_rms_rows(x: np.ndarray) -> np.ndarray:
    """:func:`step_rms` of each row of ``x``."""
    if x.shape[1] < 2:
        return np.full(len(x), math.nan)
    result: np.ndarray = np.sqrt(np.mean(np.diff(x, axis=1) ** 2, axis=1))
    return result


class TrackingMetrics(TypedDict):
    """What a campaign keeps of a run's summary (``campaign.RUN_METRICS`` and ``bounded``)."""

    rms_error_rad: float
    max_error_rad: float
    saturated_fraction: float
    saturated_fraction_in_window: float
    voltage_step_rms_v: float
    voltage_hf_rms_v: float
    bounded: bool


def _in_window(scenario: Scenario, t: np.ndarray) -> np.ndarray:
    start, end = scenario.window_s
    mask: np.ndarray = (t >= start - 1e-9) & (t <= end + 1e-9)
    return mask


def _saturated(scenario: Scenario, drive_u: np.ndarray) -> np.ndarray:
    """The periods whose command is at the drive's limit u_N."""
    mask: np.ndarray = np.abs(drive_u) >= scenario.number("controller.u_N") * (1.0 - 1e-6)
    return mask


def tracking_metrics(
    scenario: Scenario,
    t: np.ndarray,
    q1: np.ndarray,
    y_r: np.ndarray,
    drive_u: np.ndarray,
    u_applied: np.ndarray,
    drive_errors: np.ndarray,
    finite: np.ndarray,
) -> list[TrackingMetrics]:
    """These fields of :func:`summarize` for runs of ``scenario`` over the same periods (time ``t``),
    one run a row of ``truth.q1``, ``drive.y_r``, ``drive.u`` and ``truth.u_applied``, with each
    run's count of periods with a drive error and whether all its series are finite. Vectorised
    over the runs, and row m gives what run m alone gives, bit for bit: numpy reduces each row of
    a C-contiguous array as it reduces that row by itself (``tests/python/test_sim_many.py``)."""
    runs = len(q1)
    in_window = _in_window(scenario, t)
    completed = len(t) == int(round(scenario.duration_s * scenario.rate_hz))
    scored = completed and bool(np.any(in_window))
    saturated = _saturated(scenario, drive_u)
    nan = np.full(runs, math.nan)
    # a mask along axis 1 gives a Fortran-ordered array: made C-contiguous, so each row is reduced alone
    e = np.ascontiguousarray(q1[:, in_window] - y_r[:, in_window].astype(np.float64))
    u_window = np.ascontiguousarray(u_applied[:, in_window])
    rms = np.sqrt(np.mean(e**2, axis=1)) if scored else nan
    max_err = np.max(np.abs(e), axis=1) if scored else nan
    voltage_step = _step_rms_rows(u_window) if scored else nan
    voltage_hf = _high_frequency_rms_rows(u_window, scenario.rate_hz) if scored else nan
    fraction = np.mean(saturated, axis=1) if len(t) else np.zeros(runs)
    fraction_in_window = np.mean(np.ascontiguousarray(saturated[:, in_window]), axis=1) if np.any(in_window) else np.zeros(runs)
    bounded = completed & finite & (drive_errors == 0)
    return [
        TrackingMetrics(
            rms_error_rad=float(rms[m]),
            max_error_rad=float(max_err[m]),
            saturated_fraction=float(fraction[m]),
            saturated_fraction_in_window=float(fraction_in_window[m]),
            voltage_step_rms_v=float(voltage_step[m]),
            voltage_hf_rms_v=float(voltage_hf[m]),
            bounded=bool(bounded[m]),
        )
        for m in range(runs)
    ]


def _fault_phrase(first_error: str) -> str:
    """The verdict's words for the drive's first error: a run over CAN names it already
    (``lcm.types.drive_fault_text``: "drive fault SYNC_TIMEOUT (...)"), the core's status does not."""
    return first_error if first_error.startswith("drive fault") else f"drive fault: {first_error}"


def summarize(
    scenario: Scenario,
    s: dict[str, np.ndarray],
    wall_s: float,
    saturated_fraction: float,
    interrupted: bool = False,
    stop_reason: str | None = None,
    drive_fault: str | None = None,
) -> RunSummary:
    """The summary of a run's series (docs/outputs.md). ``interrupted``: Ctrl-C or SIGTERM ended it;
    ``stop_reason``: what else ended it early (the drive died, ...); ``drive_fault``: the drive's fault
    in words where the series' status column cannot say it (runs over CAN: its Heartbeat's bits).
    A run that did not complete is not scored, and its verdict says why instead. ``wall_s``: the
    loop's wall time (outputs and figures excluded), NaN for a report from a log; ``speed_x`` (and
    its older name ``realtime_factor``) is simulated seconds per wall second of it."""
    start, end = scenario.window_s
    t = s["t"]
    in_window = _in_window(scenario, t)
    completed = len(t) == int(round(scenario.duration_s * scenario.rate_hz))
    finite = all(np.all(np.isfinite(v)) for v in s.values())
    drive_errors = int(np.count_nonzero(s["drive.status"]))
    u = s["truth.u_applied"]
    saturated = _saturated(scenario, s["drive.u"])
    need = required_voltage(scenario)
    (metrics,) = tracking_metrics(
        scenario,
        t,
        s["truth.q1"][np.newaxis],
        s["drive.y_r"][np.newaxis],
        s["drive.u"][np.newaxis],
        u[np.newaxis],
        np.array([drive_errors]),
        np.array([finite]),
    )
    rms = metrics["rms_error_rad"]
    theta = {f"theta{j}": float(s[f"drive.theta{j}_norm"][-1]) for j in (2, 4, 5)}
    supply = scenario.actuator.supply_v
    feasible = need["peak_voltage_v"] <= supply
    tracks = completed and finite and rms <= 0.05 * max(abs(scenario.number("reference.amplitude")), 1e-9)
    first_error = (
        (drive_fault or core.status_str(int(s["drive.status"][np.flatnonzero(s["drive.status"])[0]]))) if drive_errors else None
    )
    simulated = float(len(t) / scenario.rate_hz)
    if interrupted:
        stop_reason = stop_reason or "interrupted (Ctrl-C or SIGTERM)"
    elif stop_reason is None:
        stop_reason = f"the drive faulted: {first_error}" if first_error is not None else "stopped early"
    if not completed:
        verdict = f"not scored: {stop_reason} at {simulated:.3f} s of {scenario.duration_s:g} s"
        if first_error is not None and first_error not in stop_reason:
            verdict += f"; {_fault_phrase(first_error)}"
    elif tracks:
        verdict = f"tracks: RMS error {rms:.4f} rad over [{start:g}, {end:g}] s"
    elif not feasible:
        verdict = (
            f"does not track (RMS error {rms:.3f} rad): exact tracking needs {need['peak_voltage_v']:.0f} V peak "
            f"on this arm, the supply gives {supply:g} V"
        )
    else:
        verdict = f"does not track (RMS error {rms:.3f} rad) although {need['peak_voltage_v']:.2f} V peak would suffice"
    if completed and first_error is not None:
        verdict += f"; {_fault_phrase(first_error)}"
    sat_end = float(t[saturated][-1]) if np.any(saturated) else 0.0
    speed = simulated / wall_s if wall_s > 0 else math.inf
    summary: RunSummary = {
        "scenario": scenario.name,
        "description": scenario.run.description,
        "duration_s": scenario.duration_s,
        "completed": completed,
        "simulated_s": simulated,
        "interrupted": interrupted,
        "stop_reason": None if completed else stop_reason,
        "control_rate_hz": scenario.rate_hz,
        "window_s": [start, end],
        "rms_error_rad": rms,
        "max_error_rad": metrics["max_error_rad"],
        "saturated_fraction": metrics["saturated_fraction"],
        "saturated_fraction_in_window": metrics["saturated_fraction_in_window"],
        "actuator_saturated_fraction": saturated_fraction,
        "last_saturated_s": sat_end,
        "max_abs_voltage_v": float(np.max(np.abs(u))) if len(u) else 0.0,
        "max_abs_voltage_in_window_v": float(np.max(np.abs(u[in_window]))) if np.any(in_window) else 0.0,
        "voltage_step_rms_v": metrics["voltage_step_rms_v"],
        "voltage_hf_rms_v": metrics["voltage_hf_rms_v"],
        "bounded": metrics["bounded"],
        "drive_errors": drive_errors,
        "first_drive_error": first_error,
        "max_abs_state": {name: float(np.max(np.abs(s[f"truth.{name}"]))) for name in TRUTH_NAMES},
        "theta_norms": theta,
        "tracking_needs": need,
        "tracks": bool(tracks),
        "verdict": verdict,
        "wall_time_s": wall_s,
        "realtime_factor": speed,
    }
    if math.isfinite(wall_s):  # a run in time, not a report from a log (wall_s NaN)
        summary["speed_x"] = speed
    return summary
