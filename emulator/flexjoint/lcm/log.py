"""A run's event log (``run.lcm``), in the lcm-logger format (``lcm.EventLog``): lcm-logplayer, lcm-spy
and ``flexjoint report`` read it. It is written from what the run recorded, so it holds every control
period; ``tick_t.step`` has no gaps in a complete log. A run writes its ticks and CAN frames in
bundles of ``DEFAULT_BUNDLE_TICKS`` periods (``Bundler``, as the live stream carries them): 1,000
events a second are more than lcm-logger records in full beside lcm-logplayer in the UML guest
(docs/lcm.md).
"""

from __future__ import annotations

import dataclasses
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexjoint.lcm.types import (
    CH_CAN,
    CH_FAULT,
    CH_HEARTBEAT,
    CH_PROBE,
    CH_SCENARIO,
    CH_SIGNALS_PREFIX,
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


MAX_BUNDLE_FRAMES = 256
"""A bundle holds at most this many frames: many frames and no tick (a drive being configured) go
out in bundles of their own, so no message grows large."""


class Bundler:
    """Ticks and CAN frames as the live stream and run.lcm carry them: with ``bundle_ticks`` N > 1,
    one ``tick_bundle_t`` on FJ_TICK_BUNDLE per N ticks with the frames since the previous bundle
    (or per ``MAX_BUNDLE_FRAMES`` frames, and what is left at :meth:`flush`), stamped with the time of
    the last tick or frame in it; with N = 1 each tick a ``tick_t`` on FJ_TICK and each frame a
    ``can_frame_t`` on FJ_CAN. Give it ticks and frames in time order; ``emit(channel, message)``
    sends or writes each message."""

    def __init__(self, bundle_ticks: int, emit: Callable[[str, Any], None]) -> None:
        if bundle_ticks < 1:
            raise ValueError(f"ticks per bundle must be at least 1 (got {bundle_ticks})")
        self.bundle_ticks = bundle_ticks
        self._emit = emit
        self._ticks: list[Any] = []
        self._frames: list[Any] = []
        self._last_utime = 0

    def tick(self, m: Any) -> None:
        self._last_utime = max(self._last_utime, m.utime)
        if self.bundle_ticks == 1:
            self._emit(CH_TICK, m)
            return
        self._ticks.append(m)
        if len(self._ticks) >= self.bundle_ticks:
            self.flush()

    def frame(self, f: Any) -> None:
        if self.bundle_ticks == 1:
            self._emit(CH_CAN, f)
            return
        self._frames.append(f)
        if len(self._frames) >= MAX_BUNDLE_FRAMES:
            self.flush()

    def flush(self) -> None:
        """Sends the ticks and frames still waiting for their bundle, if any."""
        if not self._ticks and not self._frames:
            return
        b = types().tick_bundle_t()
        b.utime = max([self._last_utime] + [f.utime for f in self._frames[-1:]])
        b.n_ticks, b.ticks, b.n_frames, b.frames = len(self._ticks), self._ticks, len(self._frames), self._frames
        self._ticks, self._frames = [], []
        self._emit(CH_TICK_BUNDLE, b)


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
    bundle_ticks: int = 1,
) -> dict[str, int]:
    """Writes a run's event log (lcm-logger format) in time order: event utimes never decrease across
    channels; ticks and frames bundled ``bundle_ticks`` periods an event (``Bundler``; runs write
    ``DEFAULT_BUNDLE_TICKS``; 1: an event each, as lcm-logger records ``hil --lcm-bundle 1``), the drive's Heartbeats and faults events of their own, equal times in the order of
    ``SCENARIO_RANK`` < ``EVENT_RANK`` < ``TICK_RANK`` and otherwise as recorded (so a Heartbeat
    comes before the bundle that holds its frame); returns the message count per channel.
    ``round_trip_us``: per period, the round trip the emulator timed
    (``Emulator.tick_round_trip_us``), for ``tick_t.latency_us``."""
    import lcm

    T = types()
    pending: list[tuple[int, int, int, str, Any]] = []  # (utime, rank, order recorded, channel, message)

    def add(utime: int, rank: int, channel: str, message: Any) -> None:
        pending.append((utime, rank, len(pending), channel, message))

    s = T.scenario_t()
    s.utime, s.name, s.toml = 0, scenario_name, scenario_toml
    add(0, SCENARIO_RANK, CH_SCENARIO, s)
    for m in tick_messages(series, round_trip_us, frames):
        add(m.utime, TICK_RANK, CH_TICK, m)
    watch = DriveFaultWatch()
    for t, can_id, data, tx in frames or []:
        f = can_frame_message(utime_of(t), can_id, data, tx)
        add(f.utime, EVENT_RANK, CH_CAN, f)
        for _t, node, sig in heartbeats([(t, can_id, data, tx)]):
            h = heartbeat_message(utime_of(t), sig)
            add(h.utime, EVENT_RANK, CH_HEARTBEAT, h)
            change = watch.update(h.utime, node, h.errors)
            if change is not None:
                add(change.utime, EVENT_RANK, CH_FAULT, change)
    for event in faults or []:
        f = T.fault_t()
        f.utime, f.t, f.fault = utime_of(float(event["t"])), float(event["t"]), str(event["fault"])
        f.detail = ", ".join(f"{k}={v}" for k, v in event.items() if k not in ("t", "fault"))
        add(f.utime, EVENT_RANK, CH_FAULT, f)
    pending.sort(key=lambda e: (e[0], e[1], e[2]))
    counts = {CH_SCENARIO: 0, CH_TICK_BUNDLE if bundle_ticks > 1 else CH_TICK: 0, CH_FAULT: 0}
    log = lcm.EventLog(str(path), "w", overwrite=True)

    def write(channel: str, message: Any) -> None:
        log.write_event(message.utime, channel, message.encode())
        counts[channel] = counts.get(channel, 0) + 1

    bundler = Bundler(bundle_ticks, write)
    try:
        for _utime, _rank, _order, channel, message in pending:
            if channel == CH_TICK:
                bundler.tick(message)
            elif channel == CH_CAN:
                bundler.frame(message)
            else:
                write(channel, message)
        bundler.flush()
    finally:
        log.close()
    return counts


LOG_SYNC = 0xEDA1DA01
"""The sync word that starts every event of an lcm-logger event log."""
_EVENT_HEADER = struct.Struct(">Iqqii")
"""An event's header, big-endian: sync word, event number, utime, channel length, data length; then the
channel name and the data (the format of the LCM library's ``eventlog.c``; it has no checksum)."""
MAX_CHANNEL_LEN = 255
"""The longest channel name a header may announce (a generous bound: ours are at most 30 bytes)."""


@dataclass(frozen=True)
class LoggedEvent:
    """One event whose header was read whole: where it starts in the file, its header and data."""

    offset: int
    eventnum: int
    utime: int
    channel: str
    data: bytes


@dataclass
class LogIntegrity:
    """What reading an event log found (``flexjoint report``'s ``log_integrity``). The format has no
    checksum, so damage is found where it breaks the framing (sync word, lengths, the event numbers'
    sequence, times that go back), the types (a payload that does not decode as its channel's type, or
    does not re-encode to the same bytes) or a tick's plausibility (``check_ticks``). Offsets are bytes
    from the start of the file; ``first_problem`` names the first finding, at ``first_offset``."""

    size_bytes: int = 0
    events: int = 0
    truncated_at: int | None = None
    corrupt_headers: int = 0
    skipped_bytes: int = 0
    undecodable_events: int = 0
    implausible_ticks: int = 0
    foreign_events: int = 0
    ticks: int = 0
    ticks_expected: int | None = None
    missing_ticks: int = 0
    first_offset: int | None = None
    first_problem: str | None = None

    def found(self, offset: int, problem: str) -> None:
        """Keeps the first finding (by file offset)."""
        if self.first_offset is None or offset < self.first_offset:
            self.first_offset, self.first_problem = offset, problem

    @property
    def damaged(self) -> bool:
        """The log's bytes are not what a complete writer left: truncated, corrupt or undecodable events,
        implausible ticks (missing ticks alone are not damage: an interrupted run logs fewer)."""
        return bool(self.truncated_at is not None or self.corrupt_headers or self.undecodable_events or self.implausible_ticks)

    def as_dict(self) -> dict[str, Any]:
        """The record of ``summary.json``'s ``log_integrity``: ``damaged``, the fields, ``text``."""
        return {"damaged": self.damaged, **dataclasses.asdict(self), "text": self.text()}

    def text(self) -> str:
        """One line for the screen."""
        if not self.damaged and not self.missing_ticks:
            return f"intact: {self.events} events, {self.ticks} ticks, none missing"
        parts = [
            *([f"truncated at byte {self.truncated_at}"] if self.truncated_at is not None else []),
            *([f"{self.corrupt_headers} corrupt headers ({self.skipped_bytes} bytes skipped)"] if self.corrupt_headers else []),
            *([f"{self.undecodable_events} events that do not decode"] if self.undecodable_events else []),
            *([f"{self.implausible_ticks} implausible ticks"] if self.implausible_ticks else []),
            f"{self.missing_ticks} of {self.ticks_expected} ticks missing",
        ]
        first = f"; first at byte {self.first_offset}: {self.first_problem}" if self.first_problem else ""
        return ("DAMAGED: " if self.damaged else "incomplete: ") + ", ".join(parts) + first


def scan(path: Path) -> tuple[list[LoggedEvent], LogIntegrity]:
    """Every event of an event log whose header reads whole, and what was wrong with the rest. A corrupt
    header (no sync word, a length beyond the file or a channel name that cannot be one, an event
    number out of sequence, a time before the previous event's) is skipped up to the next sync word
    after it; an event cut off by the end of the file is a truncation. A LogError for a file that
    cannot be read or holds no event at all."""
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise LogError(f"{path}: cannot read it ({err.strerror or err})") from None
    found = LogIntegrity(size_bytes=len(raw))
    out: list[LoggedEvent] = []
    sync = _EVENT_HEADER.pack(LOG_SYNC, 0, 0, 0, 0)[:4]
    pos, last_num, last_utime, skipped = 0, -1, 0, 0

    def resync(at: int, problem: str) -> int:
        found.corrupt_headers += 1
        found.found(at, problem)
        nxt = raw.find(sync, at + 1)
        nxt = len(raw) if nxt < 0 else nxt
        found.skipped_bytes += nxt - at
        return nxt

    while pos < len(raw):
        if len(raw) - pos < _EVENT_HEADER.size:
            if sync.startswith(raw[pos : pos + 4]):
                found.truncated_at = pos
                found.found(pos, f"the file ends inside an event header ({len(raw) - pos} of {_EVENT_HEADER.size} bytes)")
                break
            pos = resync(pos, "bytes after the last event that are not an event")
            continue
        magic, num, utime, chlen, datalen = _EVENT_HEADER.unpack_from(raw, pos)
        if magic != LOG_SYNC:
            pos = resync(pos, f"bad sync word 0x{magic:08X}")
            continue
        end = pos + _EVENT_HEADER.size + chlen + datalen
        if not 0 < chlen <= MAX_CHANNEL_LEN or datalen < 0:
            pos = resync(pos, f"impossible lengths (channel {chlen}, data {datalen} bytes)")
            continue
        if end > len(raw):
            if raw.find(sync, pos + 1) >= 0:
                pos = resync(pos, f"event {num}: a length beyond the file ({datalen} data bytes)")
                continue
            found.truncated_at = pos
            found.found(pos, f"event {num} is cut off by the end of the file ({end - len(raw)} bytes short)")
            break
        name = raw[pos + _EVENT_HEADER.size : pos + _EVENT_HEADER.size + chlen]
        if not all(0x21 <= c < 0x7F for c in name):
            pos = resync(pos, f"event {num}: a channel name that is not printable ASCII")
            continue
        if out and num != last_num + 1 and skipped == found.skipped_bytes:  # after a skip, any number may follow
            found.corrupt_headers += 1
            found.found(pos, f"event number {num} after {last_num}")
            num = last_num + 1  # the number it should have: the next event's is checked against that
        if utime < last_utime:
            found.corrupt_headers += 1
            found.found(pos, f"event {num}: utime {utime} before the previous event's {last_utime}")
        out.append(LoggedEvent(pos, num, utime, name.decode("ascii"), raw[end - datalen : end]))
        last_num, last_utime, skipped = num, utime, found.skipped_bytes
        pos = end
    found.events = len(out)
    if not out:
        raise LogError(f"{path}: not an LCM event log (no event in its {len(raw)} bytes)")
    return out, found


def decoded(event: LoggedEvent) -> Any:
    """The message of one of our events (its channel's type), None for a channel that is not ours;
    ValueError when the data does not decode as that type or does not re-encode to the same bytes."""
    T = types()
    kind = {
        CH_TICK: T.tick_t,
        CH_TICK_BUNDLE: T.tick_bundle_t,
        CH_CAN: T.can_frame_t,
        CH_HEARTBEAT: T.heartbeat_t,
        CH_FAULT: T.fault_t,
        CH_SCENARIO: T.scenario_t,
    }.get(event.channel)
    if kind is None and event.channel.startswith(CH_SIGNALS_PREFIX):
        kind = T.can_signals_t
    if kind is None:
        return None
    try:
        message = kind.decode(event.data)
        same = message.encode() == event.data
    except (ValueError, struct.error, UnicodeError, OverflowError) as err:
        raise ValueError(str(err) or type(err).__name__) from None
    if not same:
        raise ValueError(f"does not re-encode as {kind.__name__} to the same {len(event.data)} bytes")
    return message


@dataclass
class RunLog:
    """What ``read_log`` read: the scenario, the ticks (with the offset of their event), the drive's
    first Heartbeat fault, the events per channel, and what was wrong with the file."""

    name: str
    toml: str
    ticks: list[tuple[int, Any]]
    counts: dict[str, int]
    first_fault: tuple[int, float] | None
    integrity: LogIntegrity


def read_log(path: Path) -> RunLog:
    """An event log, read event by event (``scan``, ``decoded``): damage is counted in ``integrity``,
    never raised; a LogError for a file that cannot be read or holds no event."""
    events_read, integrity = scan(path)
    log = RunLog("", "", [], {}, None, integrity)
    for event in events_read:
        log.counts[event.channel] = log.counts.get(event.channel, 0) + 1
        if event.channel == CH_PROBE:
            continue
        try:
            message = decoded(event)
        except ValueError as err:
            integrity.undecodable_events += 1
            integrity.found(event.offset, f"event {event.eventnum} on {event.channel} does not decode ({err})")
            continue
        if message is None:
            integrity.foreign_events += 1
        elif event.channel == CH_SCENARIO and not log.toml:
            log.name, log.toml = message.name, message.toml
        elif event.channel == CH_TICK:
            log.ticks.append((event.offset, message))
        elif event.channel == CH_TICK_BUNDLE:
            log.ticks += [(event.offset, m) for m in message.ticks]
        elif event.channel == CH_HEARTBEAT and message.errors and log.first_fault is None:
            log.first_fault = int(message.errors) & 0xFFFF, message.utime * 1e-6
    return log


def _tick_values(m: Any) -> list[float]:
    """A tick's float fields (``latency_us`` aside: NaN wherever the emulator did not time a period)."""
    return [m.t, m.y_r, m.y_r_dot, *m.x_meas, *m.x_true, m.v, m.u_cmd, m.u_applied, m.lambda_aux, *m.alpha, *m.r, *m.theta_norm]


def check_ticks(log: RunLog, rate_hz: float, periods: int, supply_v: float) -> list[Any]:
    """The plausible ticks of a log, one per step, in step order; counts the others in
    ``log.integrity``: a step outside the run's ``periods``, a time that is not step / ``rate_hz``, an
    applied voltage beyond the supply, a value that is not finite where it is finite in most periods
    without a drive error (a source that cannot see a value logs NaN in every period), a step logged
    twice with different values (neither copy is kept). Sets ``ticks``, ``ticks_expected`` and
    ``missing_ticks`` (steps of the run without a plausible tick)."""
    found = log.integrity
    values = np.array([_tick_values(m) for _offset, m in log.ticks], dtype=np.float64).reshape(len(log.ticks), -1)
    finite = np.isfinite(values)
    ok = np.array([m.status == 0 for _offset, m in log.ticks], dtype=bool)
    usually_finite = np.mean(finite[ok], axis=0) > 0.5 if np.any(ok) else np.zeros(values.shape[1], dtype=bool)
    by_step: dict[int, Any] = {}
    bad: set[int] = set()
    for row, (offset, m) in enumerate(log.ticks):
        odd = np.flatnonzero(usually_finite & ~finite[row]) if ok[row] else np.array([], dtype=np.int64)
        problem = (
            f"step {m.step} outside the run's {periods} periods"
            if not 0 <= m.step < periods
            else f"step {m.step} at t = {m.t!r} s, not step / {rate_hz:g} Hz"
            if not abs(m.t * rate_hz - m.step) <= 1e-6 * max(1, m.step)
            else f"step {m.step}: applied voltage {m.u_applied!r} V beyond the {supply_v:g} V supply"
            if not abs(m.u_applied) <= supply_v * (1.0 + 1e-9)
            else f"step {m.step}: {len(odd)} values not finite that are finite in most periods"
            if len(odd)
            else f"step {m.step} logged twice with different values"
            if m.step in by_step and by_step[m.step].encode() != m.encode()
            else None
        )
        if problem is not None:
            found.implausible_ticks += 1
            found.found(offset, problem)
            if m.step in by_step:
                bad.add(m.step)  # neither copy can be trusted
            continue
        by_step.setdefault(m.step, m)
    ticks = [by_step[k] for k in sorted(by_step) if k not in bad]
    found.ticks, found.ticks_expected, found.missing_ticks = len(ticks), periods, periods - len(ticks)
    return ticks


def tick_series(ticks: list[Any]) -> dict[str, np.ndarray]:
    """A run's series (as ``timeseries.npz`` names them) from its ticks, in the order given."""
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
    return series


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
