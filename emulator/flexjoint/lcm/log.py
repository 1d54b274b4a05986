"""A run's event log (``run.lcm``), in the lcm-logger format (``lcm.EventLog``): lcm-logplayer, lcm-spy
and ``flexjoint report`` read it. It is written from what the run recorded, so it holds every control
period; ``tick_t.step`` has no gaps in a complete log.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from flexjoint.lcm.types import (
    CH_CAN,
    CH_FAULT,
    CH_HEARTBEAT,
    CH_SCENARIO,
    CH_TICK,
    CH_TICK_BUNDLE,
    NAN,
    DriveFaultWatch,
    c_stderr,
    can_frame_message,
    heartbeat_message,
    heartbeats,
    types,
    utime_of,
)


class LogError(ValueError):
    """An event log that cannot be read: missing, unreadable, not an LCM log, or a message in it that
    does not decode."""


def events(path: Path) -> list[Any]:
    """Every event of an event log, in file order, or a LogError that says why it cannot be read.
    Reading stops at the first event whose header is broken (the LCM library's own rule; it says so
    on stderr, which is captured here)."""
    import lcm

    with c_stderr():
        try:
            return list(lcm.EventLog(str(path), "r"))
        except OSError as err:
            raise LogError(f"{path}: cannot read it ({err.strerror or err})") from None
        except (RuntimeError, ValueError) as err:
            raise LogError(f"{path}: not an LCM event log ({err})") from None


def first_heartbeat_fault(path: Path) -> tuple[int, float] | None:
    """``(errors, t)`` of the first Heartbeat in an event log that reports fault bits, or None."""
    T = types()
    for event in events(path):
        if event.channel == CH_HEARTBEAT:
            hb = T.heartbeat_t.decode(event.data)
            if hb.errors:
                return int(hb.errors) & 0xFFFF, hb.utime * 1e-6
    return None


def tick_utimes(series: dict[str, np.ndarray]) -> np.ndarray:
    """The log time (LCM utime) of each control period's tick: the emulator's log clock at the end of
    the period's exchange (``emulator.log_t``: the time base of its frames; simulated time in
    lockstep, wall time since the emulator started in realtime), else ``t``."""
    t = series["emulator.log_t"] if "emulator.log_t" in series else series["t"]
    return np.array([utime_of(float(x)) for x in t], dtype=np.int64)


def heartbeat_states(utimes: np.ndarray, frames: list[tuple[float, int, bytes, bool]] | None) -> np.ndarray:
    """Per tick (at ``utimes``): the state of the drive's last Heartbeat among ``frames`` at or before
    it, -1 before the first one (and for runs without Heartbeats)."""
    beats = [(utime_of(t), int(sig["state"])) for t, _node, sig in heartbeats(frames or [])]
    if not beats:
        return np.full(len(utimes), -1, dtype=np.int64)
    at = np.array([b[0] for b in beats], dtype=np.int64)
    order = np.argsort(at, kind="stable")  # recorded order within equal times: the later one counts
    at, states = at[order], np.array([b[1] for b in beats], dtype=np.int64)[order]
    last = np.searchsorted(at, utimes, side="right") - 1
    return np.where(last >= 0, states[np.maximum(last, 0)], -1)


def tick_messages(
    series: dict[str, np.ndarray],
    round_trip_us: np.ndarray | None = None,
    frames: list[tuple[float, int, bytes, bool]] | None = None,
) -> Iterator[Any]:
    """One tick_t per control period of a run's series (sim or over CAN). ``drive_state``: the
    series' ``drive.state`` if it has one, else the last Heartbeat among ``frames`` at or before the
    tick (-1 before the first); ``latency_us``: ``round_trip_us`` per period (the emulator's sampled
    Sensor -> VoltageCmd round trip), NaN where it has none and in sim runs."""
    T = types()
    n = len(series["t"])

    def col(name: str) -> np.ndarray:
        return series[name] if name in series else np.full(n, NAN)

    meas = [col(f"drive.x{i}") for i in range(1, 6)]
    truth = [series[f"truth.{k}"] for k in ("q1", "q1_dot", "q2", "q2_dot", "i")]
    alpha = [col(f"drive.alpha{i}") for i in range(1, 5)]
    r = [col(f"drive.r{i}") for i in range(1, 6)]
    theta = [col(f"drive.theta{j}_norm") for j in (2, 4, 5)]
    v, lam, y_r, y_r_dot = col("drive.v"), col("drive.lambda"), col("drive.y_r"), col("drive.y_r_dot")
    utimes = tick_utimes(series)
    state = series["drive.state"] if "drive.state" in series else heartbeat_states(utimes, frames)
    latency = round_trip_us if round_trip_us is not None and len(round_trip_us) == n else np.full(n, NAN)
    for k in range(n):
        m = T.tick_t()
        m.utime, m.step, m.t = int(utimes[k]), k, float(series["t"][k])
        m.y_r, m.y_r_dot = float(y_r[k]), float(y_r_dot[k])
        m.x_meas = [float(a[k]) for a in meas]
        m.x_true = [float(a[k]) for a in truth]
        m.v, m.lambda_aux = float(v[k]), float(lam[k])
        m.u_cmd, m.u_applied = float(series["drive.u"][k]), float(series["truth.u_applied"][k])
        m.alpha, m.r, m.theta_norm = [float(a[k]) for a in alpha], [float(a[k]) for a in r], [float(a[k]) for a in theta]
        m.drive_state = int(state[k])
        m.drive_errors = 0
        m.status = int(series["drive.status"][k])
        m.latency_us = float(latency[k])
        yield m


SCENARIO_RANK, EVENT_RANK, TICK_RANK = 0, 1, 2
"""The order of events at the same log time: the scenario, then a period's frames (each Heartbeat
and fault right after the frame it came from; injected faults), then the period's tick."""


def write_log(
    path: Path,
    scenario_name: str,
    scenario_toml: str,
    series: dict[str, np.ndarray],
    frames: list[tuple[float, int, bytes, bool]] | None = None,
    faults: list[dict[str, Any]] | None = None,
    round_trip_us: np.ndarray | None = None,
) -> dict[str, int]:
    """Writes a run's event log (lcm-logger format) in time order: event utimes never decrease across
    channels, equal times in the order of ``SCENARIO_RANK`` < ``EVENT_RANK`` < ``TICK_RANK`` and
    otherwise as recorded; returns the message count per channel. ``round_trip_us``: per period, the
    round trip the emulator timed (``Emulator.tick_round_trip_us``), for ``tick_t.latency_us``."""
    import lcm

    T = types()
    counts = {CH_SCENARIO: 0, CH_TICK: 0, CH_CAN: 0, CH_FAULT: 0}
    pending: list[tuple[int, int, int, str, bytes]] = []  # (utime, rank, order recorded, channel, data)

    def add(utime: int, rank: int, channel: str, data: bytes) -> None:
        pending.append((utime, rank, len(pending), channel, data))
        counts[channel] = counts.get(channel, 0) + 1

    s = T.scenario_t()
    s.utime, s.name, s.toml = 0, scenario_name, scenario_toml
    add(0, SCENARIO_RANK, CH_SCENARIO, s.encode())
    for m in tick_messages(series, round_trip_us, frames):
        add(m.utime, TICK_RANK, CH_TICK, m.encode())
    watch = DriveFaultWatch()
    for t, can_id, data, tx in frames or []:
        f = can_frame_message(utime_of(t), can_id, data, tx)
        add(f.utime, EVENT_RANK, CH_CAN, f.encode())
        for _t, node, sig in heartbeats([(t, can_id, data, tx)]):
            h = heartbeat_message(utime_of(t), sig)
            add(h.utime, EVENT_RANK, CH_HEARTBEAT, h.encode())
            change = watch.update(h.utime, node, h.errors)
            if change is not None:
                add(change.utime, EVENT_RANK, CH_FAULT, change.encode())
    for event in faults or []:
        f = T.fault_t()
        f.utime, f.t, f.fault = utime_of(float(event["t"])), float(event["t"]), str(event["fault"])
        f.detail = ", ".join(f"{k}={v}" for k, v in event.items() if k not in ("t", "fault"))
        add(f.utime, EVENT_RANK, CH_FAULT, f.encode())
    pending.sort(key=lambda e: (e[0], e[1], e[2]))
    log = lcm.EventLog(str(path), "w", overwrite=True)
    try:
        for utime, _rank, _order, channel, data in pending:
            log.write_event(utime, channel, data)
    finally:
        log.close()
    return counts


def read_log(path: Path) -> tuple[str, str, dict[str, np.ndarray], dict[str, int]]:
    """(scenario name, scenario TOML, series, messages per channel) from an event log; a LogError
    for a log that cannot be read or a message that does not decode."""
    T = types()
    name, toml_text = "", ""
    ticks: list[Any] = []
    counts: dict[str, int] = {}
    for n, event in enumerate(events(path)):
        counts[event.channel] = counts.get(event.channel, 0) + 1
        try:
            ticks += logged_ticks(event.channel, event.data)
            if event.channel == CH_SCENARIO:
                s = T.scenario_t.decode(event.data)
                name, toml_text = s.name, s.toml
        except (ValueError, struct.error, UnicodeDecodeError) as err:
            raise LogError(f"{path}: event {n} on {event.channel} does not decode ({err}): a corrupt log") from None
    ticks = sorted({m.step: m for m in ticks}.values(), key=lambda m: m.step)  # a tick logged twice counts once
    series: dict[str, np.ndarray] = {"t": np.array([m.t for m in ticks])}
    for i, key in enumerate(("q1", "q1_dot", "q2", "q2_dot", "i")):
        series[f"truth.{key}"] = np.array([m.x_true[i] for m in ticks])
    for i in range(5):
        column = np.array([m.x_meas[i] for m in ticks])
        if not np.all(np.isnan(column)):  # runs over CAN do not see the drive's own estimates
            series[f"drive.x{i + 1}"] = column
    series["truth.u_applied"] = np.array([m.u_applied for m in ticks])
    series["drive.u"] = np.array([m.u_cmd for m in ticks])
    series["drive.y_r"] = np.array([m.y_r for m in ticks])
    series["drive.status"] = np.array([m.status for m in ticks], dtype=np.int32)
    for i, j in enumerate((2, 4, 5)):
        series[f"drive.theta{j}_norm"] = np.array([m.theta_norm[i] for m in ticks])
    series["step"] = np.array([m.step for m in ticks], dtype=np.int64)
    return name, toml_text, series, counts


def gaps(steps: np.ndarray) -> int:
    """Control periods missing from a sequence of tick steps."""
    if len(steps) == 0:
        return 0
    s = np.unique(steps)
    return int(s[-1] - s[0] + 1 - len(s))


def logged_ticks(channel: str, data: bytes) -> list[Any]:
    """The ``tick_t`` messages of one event: a tick (FJ_TICK), a bundle's ticks, or none."""
    T = types()
    if channel == CH_TICK:
        return [T.tick_t.decode(data)]
    if channel == CH_TICK_BUNDLE:
        return list(T.tick_bundle_t.decode(data).ticks)
    return []


def census(path: Path) -> tuple[dict[str, int], np.ndarray]:
    """(events per channel, tick steps in file order, bundles unpacked) of an event log."""
    counts: dict[str, int] = {}
    steps: list[int] = []
    for event in events(path):
        counts[event.channel] = counts.get(event.channel, 0) + 1
        steps += [m.step for m in logged_ticks(event.channel, event.data)]
    return counts, np.array(steps, dtype=np.int64)
