"""The plant emulator as a CAN node (``flexjoint emulate``): power stage, sensors and arm.

It talks to a drive (``fj-drive``, or a flashed board) over any python-can bus, exactly as the
protocol says (protocol/README.md): it sends Sensor frames (and, in lockstep, a Sync frame per
step), applies the VoltageCmd it gets back through the actuator model, integrates the plant and
records the ground truth. Before a run it configures the drive through its parameter service
(``configure``: the scenario's drive settings, one confirmed ParamRequest WRITE each, while the drive
is DISABLED), the one way any drive is configured, fj-drive as a flashed board, then enables it.

Two clocks, one protocol:

* **lockstep**: the emulator owns time. Step k sends Sensor(k) and Sync(k), waits for the
  VoltageCmd answering step k (with a reported timeout), then integrates the plant over one
  period, the command acting from when it would have reached the power stage over the bus
  (``timing.py``). Frame logs are stamped with simulated time, so the same scenario and seed give
  byte-identical logs on any machine.
* **realtime**: paced by absolute deadlines on the monotonic clock. Step k samples the arm at
  t_k and sends Sensor(k) at t_k + T_frame (when it would have arrived over the bus); a VoltageCmd
  acts T_frame (+ ``actuator.delay_s``) after it really arrived, so the drive's real latency acts on
  the arm. Once the answer is in, the period is integrated at once, so the next deadline finds the
  emulator idle. Deadline misses, lateness and late commands are counted, never assumed away;
  after an overrun of more than a period the schedule is re-anchored (the arm's time then falls
  behind the wall clock, and that is counted). For the schedule's sake the garbage collector is
  paused during a run and the timer slack set to 1 ns (Linux).

Bad input (undecodable frames, bad E2E, a voltage out of range) is counted by reason and ignored.
"""

from __future__ import annotations

import copy
import ctypes
import gc
import io
import itertools
import math
import os
import shutil
import sys
import time
from collections.abc import Collection, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, TypedDict, TypeVar

import numpy as np

from flexjoint import core
from flexjoint.can import protocol as proto
from flexjoint.can.client import DriveClient, DriveError
from flexjoint.can.link import Received, link_for
from flexjoint.osutil import prctl
from flexjoint.plant.faults import FaultInjector
from flexjoint.plant.timing import period_frames
from flexjoint.runs import lockstep
from flexjoint.runs.plant_side import PlantDiverged, PlantSide
from flexjoint.runs.progress import progress_bar
from flexjoint.runs.scenario import Scenario

TELEMETRY_SIGNALS = {2: "v", 3: "lambda"}
"""Telemetry pages whose signal goes into the series (``drive.v``, ``drive.lambda``), held from the
page that brought it (the theta norms' pages too: ``drive.theta*_norm``)."""
ROUND_TRIP_EVERY = 16  # lockstep: the round trip is sampled, not timed every step
BATCH_PERIODS = 1000  # lockstep in compiled code (runs.lockstep): periods a call at most, the progress bar's step
BATCH_PERIODS_LIVE = 100  # the same with a live publisher, which gets a batch's ticks after it
SPIN_S = 2.5e-4  # realtime: the last part of a wait is one absolute sleep to the deadline, frames left queued
T = TypeVar("T")


class FrameCounts(TypedDict):
    sent: int
    received: int
    rejected: int
    rejected_by_reason: dict[str, int]
    lost: int


class EmulatorReport(TypedDict):
    """What the emulator counted over a run (``Emulator.report``)."""

    mode: str
    frames: FrameCounts
    command_timeouts: int
    late_commands: int
    stale_commands: int
    emulator_deadline_misses: int
    emulator_lateness_us: dict[str, float]
    round_trip_us: dict[str, float]
    drive_state: str
    drive_errors: int
    faults_injected: list[dict[str, object]]
    compiled_periods: int
    compiled_syscalls_per_period: float


EmulatorError = DriveError
"""The drive did not do what the protocol asks (no answer, refused, faulted): ``client.DriveError``,
raised by the exchanges the emulator shares with ``flexjoint drive``."""


class Chunked(Generic[T]):
    """An append-only list kept in chunks of ``CHUNK`` items, for the records of a real-time run.

    A plain list of 70,000 frames grows by reallocating and copying half a megabyte; inside a UML
    guest, where each page fault is a round trip through the host, that stalled the emulator for
    about 5 ms at the same step of every run, long enough for the drive's watchdog to trip."""

    CHUNK = 2048

    def __init__(self) -> None:
        self._chunks: list[Collection[T]] = [[]]

    def append(self, item: T) -> None:
        chunk = self._chunks[-1]
        if not isinstance(chunk, list) or len(chunk) >= self.CHUNK:
            chunk = []
            self._chunks.append(chunk)
        chunk.append(item)

    def append_chunk(self, items: Collection[T]) -> None:
        """Appends ``items`` as one chunk of their own, as they are (a compiled batch's frames, read
        only when the log is: ``runs.lockstep``)."""
        self._chunks.append(items)

    def __len__(self) -> int:
        return sum(len(c) for c in self._chunks)

    def __iter__(self) -> Iterator[T]:
        return itertools.chain.from_iterable(self._chunks)


class FrameLog:
    """All frames seen by the emulator, in order: ``(t, can_id, data, tx)``. ``lines`` gives them in
    the candump log format as python-can's ``CanutilsLogWriter`` writes it (``candump -L`` with the
    direction flag): ``(seconds.micro) IFACE ID#DATA R`` for a frame received, ``T`` for one sent;
    ``can.LogReader`` reads it back with ``is_rx``."""

    def __init__(self, iface: str) -> None:
        self.iface = iface
        self._frames: Chunked[tuple[float, int, bytes, bool]] = Chunked()
        self._stream: CandumpStream | None = None  # appends each frame as it comes (stream_to)
        self._streamed: tuple[Path, int] | None = None  # a closed stream's file and the frames in it

    def add(self, t: float, can_id: int, data: bytes, tx: bool) -> None:
        self._frames.append((t, can_id, data, tx))
        if self._stream is not None:
            self._stream.write(((t, can_id, data, tx),))

    def add_batch(self, frames: Collection[tuple[float, int, bytes, bool]], text: str | None) -> None:
        """:meth:`add` of each of ``frames``, in order, whose lines in the stream's format are ``text``
        (a compiled batch's, ``runs.lockstep``: formatted there, from :attr:`stream_first` on;
        tests/python/test_lockstep_compiled.py holds them to :class:`CandumpStream`'s), or formatted
        here when None."""
        self._frames.append_chunk(frames)
        if self._stream is not None:
            if text is None:
                self._stream.write(list(frames))
            else:
                self._stream.write_text(text, frames)

    @property
    def channel(self) -> str:
        """The channel the log's lines name (``CandumpStream.channel_of``)."""
        return CandumpStream.channel_of(self.iface)

    @property
    def stream_first(self) -> float | None:
        """While streaming, the earliest time a line may show (``CandumpStream.first_or_none``); else None."""
        return None if self._stream is None else self._stream.first_or_none

    def stream_to(self, path: Path) -> None:
        """From now on each frame also goes to ``path`` as it comes (the frames so far first), through
        the file's buffer (a write every few hundred frames): the evidence of a run that is killed
        before it can write its folder (``runs.hil``). :meth:`close_stream` ends it."""
        self.close_stream()
        self._stream = CandumpStream(path, self.iface)
        self._stream.write(list(self._frames))

    def close_stream(self) -> None:
        if self._stream is not None:
            self._stream.close()
            self._streamed = (self._stream.path, len(self._frames))
            self._stream = None

    def __len__(self) -> int:
        return len(self._frames)

    @property
    def frames(self) -> list[tuple[float, int, bytes, bool]]:
        return list(self._frames)

    @property
    def lines(self) -> list[str]:
        return self.text().splitlines()

    def text(self) -> str:
        """The whole log in candump format (``CanutilsLogWriter``)."""
        import can

        out = io.StringIO()
        writer = can.CanutilsLogWriter(out, channel=self.iface)
        for t, can_id, data, tx in self._frames:
            writer.on_message_received(_message(t, can_id, data, tx))
        return out.getvalue()

    def write(self, path: Path) -> None:
        """The whole log to ``path``: a copy of the file it was streamed to when that holds every frame
        (its lines are :meth:`text`'s: ``CandumpStream``), else :meth:`text` (not formatting the frames
        of the whole run again, a ``can.Message`` a frame, at the end of every run over CAN)."""
        streamed = self._streamed
        if self._stream is not None:
            self._stream.file.flush()
            streamed = (self._stream.path, len(self._frames))
        if streamed is not None and streamed[1] == len(self._frames) and streamed[0].resolve() != path.resolve():
            shutil.copyfile(streamed[0], path)
            return
        path.write_text(self.text())


class CandumpStream:
    """A log file in the candump format, appended to as frames come: the lines python-can's
    ``CanutilsLogWriter`` writes for the emulator's frames (``FrameLog.text``; tests/python/test_emulator.py
    holds the two equal), without a ``can.Message`` per frame, which cost the compiled lockstep
    periods more than the periods themselves (``runs.lockstep``)."""

    def __init__(self, path: Path, iface: str) -> None:
        self.path = path
        self.file = path.open("w")
        self.channel = self.channel_of(iface)
        self.first: float | None = None  # CanutilsLogWriter: no line earlier than the first frame's time

    def write(self, frames: Sequence[tuple[float, int, bytes, bool]]) -> None:
        if not frames:
            return
        if self.first is None:
            self.first = frames[0][0] or 0.0
        first, channel = self.first, self.channel
        self.file.write(
            "".join(
                f"({t if t >= first else first:f}) {channel} {can_id:{'08X' if can_id > 0x7FF else '03X'}}#"
                f"{'#1' if len(data) > 8 else ''}{data.hex().upper()} {'T' if tx else 'R'}\n"
                for t, can_id, data, tx in frames
            )
        )

    @staticmethod
    def channel_of(iface: str) -> str:
        """The channel a line names (``CanutilsLogWriter``: a number n is ``can<n>``)."""
        return f"can{iface}" if iface.isdigit() else iface

    def write_text(self, text: str, frames: Collection[tuple[float, int, bytes, bool]]) -> None:
        """The lines of ``frames`` formatted elsewhere (``runs.lockstep``, with :attr:`first_or_none`
        as the earliest time a line may show)."""
        if self.first is None:
            for t, *_ in frames:
                self.first = t or 0.0
                break
        self.file.write(text)

    @property
    def first_or_none(self) -> float:
        """The earliest time a line may show: the first frame's, or -inf before any."""
        return -math.inf if self.first is None else self.first

    def close(self) -> None:
        self.file.close()


def _message(t: float, can_id: int, data: bytes, tx: bool) -> Any:
    """A frame of the log as a ``can.Message`` (``is_rx``: not sent by the emulator)."""
    import can

    fd = len(data) > 8  # a secured frame: CAN FD with bit-rate switching
    return can.Message(
        timestamp=t, arbitration_id=can_id, data=data, is_extended_id=can_id > 0x7FF, is_rx=not tx, is_fd=fd, bitrate_switch=fd
    )


@dataclass
class Counters:
    """What the emulator counted; all of it goes into the summary."""

    frames_sent: int = 0
    frames_received: int = 0
    rejected: dict[str, int] = field(default_factory=dict)  # by protocol error / E2E status
    command_timeouts: int = 0  # lockstep: no VoltageCmd for a step in time
    late_commands: int = 0  # realtime: VoltageCmd after the next deadline
    stale_commands: int = 0  # answers to an older step (lockstep) or sensor frame
    deadline_misses: int = 0  # realtime: a period started more than one period late
    compiled_syscalls: int = 0  # the system calls of the periods run in compiled code (runs.lockstep)
    lateness_us: Chunked[float] = field(default_factory=Chunked)
    round_trip_us: Chunked[float] = field(default_factory=Chunked)

    def reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1


def _percentiles(values: Chunked[float]) -> dict[str, float]:
    a = np.fromiter(values, dtype=float)
    if not len(a):
        return {"p50": math.nan, "p99": math.nan, "max": math.nan}
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}


class Emulator(DriveClient):
    """One plant on one bus, talking to the drive ``scenario['drive.node']``: a ``DriveClient`` (the
    state requests and the parameter service) that logs and counts every frame, injects the
    scenario's faults into what it sends and runs the plant's side of each period."""

    def __init__(
        self,
        scenario: Scenario,
        bus: Any,
        iface: str = "vcan0",
        lockstep: bool = True,
        command_timeout_s: float = 1.0,
        max_consecutive_timeouts: int = 5,
        faults: FaultInjector | None = None,
        publisher: Any = None,
        key: bytes | None = None,
        compiled: bool = True,
    ) -> None:
        """``key``: the drive's (authenticated CAN FD frames both ways, ``DriveClient.establish`` sets
        them up); None: classic frames, a drive without a key (``fj-drive --insecure``).
        ``compiled``: lockstep periods in compiled code where they can be (``runs.lockstep``);
        False: every period in Python (the reference the compiled periods are tested against)."""
        super().__init__(link_for(bus), scenario.integer("drive.node"), iface, lockstep, max_delta=3, key=key)
        self.scenario = scenario
        self.log = FrameLog(iface)
        self.counters = Counters()
        self.faults = faults if faults is not None else FaultInjector.from_scenario(scenario)
        self.publisher = publisher  # lcm.live.Publisher: live ticks and frames for monitors
        self.command_timeout_s = command_timeout_s
        self.spin_s = min(SPIN_S, 0.25 / scenario.rate_hz)
        self.max_consecutive_timeouts = max_consecutive_timeouts
        self.side = PlantSide(scenario, scenario.periods)  # the arm, its sensors, the power stage
        # Before the drive is enabled: once it is, a real-time drive faults on a late first Sensor frame.
        self.y_r = self.drive_reference(scenario.periods)
        self.Ts = 1.0 / scenario.rate_hz
        self.theta = {2: 0.0, 4: 0.0, 5: 0.0}
        self.telemetry = dict.fromkeys(TELEMETRY_SIGNALS.values(), 0.0)  # the latest page of each, held
        self.sensed = (0.0, 0.0, 0.0)  # x1, x3, x5 of the last Sensor frame, decoded as the drive does
        self.step_round_trip_us = math.nan  # the round trip timed in the current period, if any
        # After run(): the round trip timed in each period, NaN where none was (tick_t.latency_us in
        # run.lcm); not in the series, whose values are all finite in a bounded run.
        self.tick_round_trip_us: np.ndarray = np.full(0, math.nan)
        # Log time: simulated time in lockstep; in realtime the wall time since start, read once
        # per wake-up and per received frame (a clock read is a system call in a UML guest).
        self._clock = 0.0
        self._bus_timed = False  # lockstep, from the first period on: frames stamped by the timing model
        self._bus_end = 0.0  # lockstep: the end of transmission of the last frame logged
        self._wall0 = time.monotonic()
        self.rx_wall = 0.0  # realtime: monotonic time the last frame was read
        self.interrupted = False
        self.stop_reason: str | None = None  # why the run ended before its last period, if not Ctrl-C
        self.compiled = compiled
        self.compiled_periods = 0  # after run(): the periods run in compiled code (runs.lockstep)

    # ---- frames ----

    BATCH_BYPASSES = (
        *("encode", "receive", "handle", "_frames_of", "_transmit_all", "_on_received", "_stamp"),
        *("_send_sensors", "_await_command", "_voltage_of"),
    )
    """The methods a compiled lockstep period (``runs.lockstep``) does the work of without calling them."""

    def hooks_are_ours(self) -> bool:
        """Whether every method in :attr:`BATCH_BYPASSES` is Emulator's own: a subclass (or an instance)
        that replaces one (to drop or alter frames, as tests/python/sync_checks.py does) has every
        period in Python."""
        return all(
            name not in vars(self) and getattr(type(self), name) is getattr(Emulator, name) for name in self.BATCH_BYPASSES
        )

    def _now(self) -> float:
        return self._clock

    def _stamp(self) -> float:
        """The log time of a frame put on or read from the bus now: in lockstep during the run, its
        end of transmission in the timing model (the bus carries one frame at a time, each
        ``frame_s`` long, from t_k on, in the order the emulator sent and read them); else the
        log clock."""
        if not self._bus_timed:
            return self._clock
        self._bus_end = max(self._bus_end, self._clock) + self.side.timing.frame_s
        return self._bus_end

    def _tick_clock(self) -> float:
        """Realtime only: reads the monotonic clock into the log time; returns it (monotonic)."""
        now = time.monotonic()
        self._clock = now - self._wall0
        return now

    def _frames_of(self, cmd: proto.Cmd, signals: Mapping[str, Any]) -> list[tuple[int, bytes]]:
        """What really goes on the bus for one frame of ours (fault injection may change it)."""
        can_id, data = self.encode(cmd, signals)
        return self.faults.outgoing(self._now(), cmd, can_id, data)

    def _transmit_all(self, frames: list[tuple[int, bytes]]) -> None:
        self.link.send_all(frames)
        for can_id, data in frames:
            t = self._stamp()
            self.log.add(t, can_id, data, True)
            if self.publisher is not None:
                self.publisher.frame(t, can_id, data, True)
        self.counters.frames_sent += len(frames)

    def _on_received(self, raw: Received) -> None:
        if not self.lockstep:
            self.rx_wall = self._tick_clock()
        self.counters.frames_received += 1
        t = self._stamp()
        self.log.add(t, raw.can_id, raw.data, False)
        if self.publisher is not None:
            self.publisher.frame(t, raw.can_id, raw.data, False)

    def _on_rejected(self, reason: str) -> None:
        self.counters.reject(reason)

    def handle(self, frame: proto.Frame) -> None:
        """The Heartbeat (``DriveClient.handle``), the adaptive weights' norms and the signals of
        ``TELEMETRY_SIGNALS`` from Telemetry."""
        super().handle(frame)
        if frame.cmd == proto.Cmd.TELEMETRY:
            page = int(frame.signals["page"])
            for j, page_no in ((2, 4), (4, 5), (5, 6)):
                if page == page_no:
                    self.theta[j] = float(frame.signals[f"theta{j}_norm"])
            if page in TELEMETRY_SIGNALS:
                name = TELEMETRY_SIGNALS[page]
                self.telemetry[name] = float(frame.signals[name])

    # ---- the drive's configuration ----

    def configure(self, settings: Mapping[str, object] | None = None, timeout: float = 2.0) -> None:
        """Writes the drive's parameters (default: the scenario's ``drive_settings``) through its
        parameter service (``DriveClient.configure``), before a run: the one way any drive is
        configured, fj-drive as a flashed board."""
        super().configure(self.scenario.drive_settings() if settings is None else settings, timeout)

    # ---- the run ----

    def run(self, progress: bool | None = None, disable_at_end: bool = False) -> dict[str, np.ndarray]:
        """Runs the scenario's periods; returns the time series. ``disable_at_end``: disable the drive
        right after the last period, before its watchdog sees the Sensor frames stop (else, in real
        time, it latches SENSOR_TIMEOUT a few periods later, as it must)."""

        n = self.scenario.periods
        side = self.side
        y_r = self.y_r
        # np.full writes every page now (np.zeros maps them lazily: a page fault each 4 KiB later,
        # inside the loop, and a page fault is a host round trip in a UML guest).
        commanded = np.full(n, 0.0)
        status = np.full(n, 0, dtype=np.int32)
        theta = np.full((n, 3), 0.0)
        sensed = np.full((n, 3), 0.0)
        telemetry = np.full((n, len(TELEMETRY_SIGNALS)), 0.0)
        log_t = np.full(n, 0.0)  # the log clock at the end of each period's exchange (its tick in run.lcm)
        round_trip = np.full(n, math.nan)  # the round trip timed in that period, NaN where none was
        steps = 0
        consecutive_timeouts = 0
        u = 0.0
        self.interrupted = False
        self._bus_timed = self.lockstep
        with (
            progress_bar(n, f"{'lockstep' if self.lockstep else 'realtime'} {self.scenario.name}", "step", progress) as bar,
            _schedule_friendly(not self.lockstep),
        ):
            t_start = time.monotonic() + self.Ts  # t_0: the first sample, one period from now
            records = {"commanded": commanded, "status": status, "theta": theta, "sensed": sensed}
            records.update(telemetry=telemetry, log_t=log_t, round_trip_us=round_trip)
            batch = lockstep.Batch(self, records, ROUND_TRIP_EVERY) if self.compiled and lockstep.usable(self) else None
            self.compiled_periods = 0
            k = 0
            try:
                while k < n:
                    phase = lockstep.Reason.PYTHON  # how the Python period k starts: from its first frame
                    if batch is not None:  # periods in compiled code, until one is left to Python
                        first = k
                        k, phase = batch.run(k, min(n, k + (BATCH_PERIODS_LIVE if self.publisher else BATCH_PERIODS)))
                        if k > first:
                            consecutive_timeouts = 0
                            u = float(commanded[k - 1])
                            bar.update(k // 1000 * 1000 - steps // 1000 * 1000)
                            steps = k
                            self.compiled_periods += k - first
                        if k >= n or phase is lockstep.Reason.DONE:
                            continue
                    t_k = t_start + k * self.Ts  # wall time of sample k (realtime)
                    self.step_round_trip_us = math.nan
                    if self.lockstep:
                        self._clock = k * self.Ts
                    else:
                        late = self._wait_until(t_k + side.timing.frame_s)  # Sensor(k) "arrives" now
                        if late > self.Ts:  # overrun: re-anchor the schedule instead of bursting
                            t_start += late
                            t_k += late
                    if phase is lockstep.Reason.PYTHON:
                        self._send_sensors(k)
                    # else the batch sent period k's frames: the wait for its command goes on here
                    if self.lockstep:
                        got = None if phase is lockstep.Reason.TIMEOUT else self._await_command(k)
                        if got is None:
                            consecutive_timeouts += 1
                            self.counters.command_timeouts += 1
                            side.stop()  # the power stage's own watchdog: no command, no voltage
                            u = 0.0
                        else:
                            consecutive_timeouts = 0
                            u = got
                            side.command(k, u)
                    else:
                        u = self._realtime_command(k, t_k, u)
                    side.advance(k)
                    commanded[k] = u
                    status[k] = 1 if (self.drive_state == proto.DriveState.FAULT or consecutive_timeouts > 0) else 0
                    theta[k] = (self.theta[2], self.theta[4], self.theta[5])
                    sensed[k] = self.sensed
                    telemetry[k] = tuple(self.telemetry.values())
                    log_t[k] = max(self._clock, self._bus_end) if self.lockstep else self._clock
                    round_trip[k] = self.step_round_trip_us
                    if self.publisher is not None:
                        t_k = k * self.Ts
                        self.publisher.tick(
                            k,
                            t_k,
                            float(y_r[k]),
                            tuple(side.truth[k]),
                            u,
                            side.applied[k],
                            tuple(theta[k]),
                            self.drive_state,
                            int(status[k]),
                        )
                    steps = k + 1
                    if consecutive_timeouts >= self.max_consecutive_timeouts:
                        self.stop_reason = f"no VoltageCmd from the drive for {consecutive_timeouts} periods"
                        break
                    if k % 1000 == 999:
                        bar.update(1000)
                    k += 1
            except KeyboardInterrupt:  # Ctrl-C (or SIGTERM, runs.hil): keep what ran; outputs and the LCM log are written
                self.interrupted = True
                if batch is not None:
                    steps = max(steps, batch.completed)
            except PlantDiverged as err:  # period `steps` could not be sampled: what ran before is kept, as in sim
                self.stop_reason = str(err)
            if disable_at_end:
                if self.lockstep:  # after the last period: its frames are not logged with that period's
                    self._clock = steps * self.Ts
                try:
                    self.disable()
                except EmulatorError as err:  # a drive that died: what ran is kept all the same
                    self.stop_reason = self.stop_reason or f"the drive did not answer the final DISABLE ({err})"
        s = side.series(steps)
        s["drive.u"] = commanded[:steps]
        s["drive.status"] = status[:steps]
        s["drive.y_r"] = y_r[:steps]
        for i, j in enumerate((2, 4, 5)):
            s[f"drive.theta{j}_norm"] = theta[:steps, i]
        for i, x in enumerate(("x1", "x3", "x5")):
            s[f"drive.{x}"] = sensed[:steps, i]
        for i, name in enumerate(self.telemetry):
            s[f"drive.{name}"] = telemetry[:steps, i]
        s["emulator.log_t"] = log_t[:steps]
        self.tick_round_trip_us = round_trip[:steps]
        return s

    def drive_reference(self, periods: int) -> np.ndarray:
        """The y_r the drive follows (``core.drive_reference``), from the sample it gets first: the
        sensors' next reading, taken on a copy so the run's own readings are not disturbed."""
        first = copy.deepcopy(self.side.sensors).sample(self.side.plant.state)
        return core.drive_reference(
            self.scenario.drive_config(), (first.link_counts, first.motor_counts, first.current_code), periods
        )

    def _send_sensors(self, k: int) -> None:
        """The frames of period k (``timing.period_frames``), handed to the bus at once."""
        frames: list[tuple[int, bytes]] = []
        for cmd in period_frames(k, self.lockstep):
            if cmd == proto.Cmd.SENSOR:
                raw = self.faults.sensors(self._now(), self.side.sample(k))
                sensors = self.side.sensors
                self.sensed = (
                    sensors.decode_link(raw.link_counts),
                    sensors.decode_motor(raw.motor_counts),
                    sensors.decode_current(raw.current_code),
                )
                signals: dict[str, Any] = {
                    "current_code": raw.current_code,
                    "link_counts": raw.link_counts,
                    "motor_counts": raw.motor_counts,
                }
            elif cmd == proto.Cmd.SENSOR_AUX:
                signals = {"bus_voltage": self.scenario.actuator.supply_v}
            else:
                signals = {"time_us": int(round(k * self.Ts * 1e6)) % (1 << 32), "step": k % (1 << 16)}
            frames += self._frames_of(cmd, signals)
        self.faults.extra(self._now(), lambda can_id, data: frames.append((can_id, data)))
        self._transmit_all(frames)

    def _voltage_of(self, frame: proto.Frame) -> float | None:
        """The commanded voltage of a VoltageCmd, or None if it is not usable."""
        v = float(frame.signals["voltage"])
        if not frame.signals["active"]:
            return 0.0
        if not math.isfinite(v) or abs(v) > self.scenario.number("controller.u_N") + 1e-9:
            self.counters.reject("VOLTAGE_OUT_OF_RANGE")
            return None
        return v

    def _await_command(self, k: int) -> float | None:
        """Lockstep: the VoltageCmd answering step k; None when no frame comes for
        ``command_timeout_s``, or that long after the first frame that was not the answer.

        The clock is read only where needed (a system call costs 20 to 100 us in a UML guest): after
        a frame that is not the answer (for the timeout), and every ``ROUND_TRIP_EVERY`` steps
        around the exchange to sample the round trip."""
        timed = k % ROUND_TRIP_EVERY == 0
        sent = time.monotonic() if timed else math.nan
        end = math.inf
        while True:
            frame = self.receive(self.command_timeout_s, precise=False)
            if frame is not None and frame.cmd == proto.Cmd.VOLTAGE_CMD and int(frame.signals["step"]) == k % (1 << 16):
                if timed:
                    self.step_round_trip_us = (time.monotonic() - sent) * 1e6
                    self.counters.round_trip_us.append(self.step_round_trip_us)
                v = self._voltage_of(frame)
                if v is not None:
                    return v
            elif frame is not None and frame.cmd == proto.Cmd.VOLTAGE_CMD:
                self.counters.stale_commands += 1
            if self.silent:  # nothing at all for command_timeout_s
                return None
            now = time.monotonic()
            end = min(end, now + self.command_timeout_s)  # counted from the first frame that was not the answer
            if now >= end and not self._has_pending():
                return None

    def _wait_until(self, deadline: float) -> float:
        """Waits for the deadline (handling frames meanwhile); returns how late it woke, s.

        Until ``spin_s`` before the deadline it handles frames as they come; the rest is one sleep
        to the deadline itself on the monotonic clock (``_sleep_until``, as the floor's C loop
        waits), frames arriving meanwhile waiting in the socket. (Reading the clock in a loop
        instead, each read a system call in a UML guest, took the CPU the drive needed and made
        p99 worse on a loaded host: docs/emulator.md.)"""
        while True:
            now = self._tick_clock()
            left = deadline - now
            if left <= 0:
                break
            if left > self.spin_s:
                self.receive(left - self.spin_s)
            else:
                _sleep_until(deadline)
        late = now - deadline
        self.counters.lateness_us.append(late * 1e6)
        if late > self.Ts:
            self.counters.deadline_misses += 1
        return late

    def _realtime_command(self, k: int, t_k: float, u: float) -> float:
        """Realtime: waits (at most until the next sample) for the VoltageCmd answering Sensor(k)
        and passes it to the power stage, timed from when it arrived; returns the command in force."""
        counter = self.sender.last_counter(proto.Cmd.SENSOR)
        sent = self.rx_wall = self._wall0 + self._clock  # when Sensor(k) went out
        period_end = t_k + self.Ts
        while True:
            left = period_end - self.rx_wall
            if left <= 0:
                break
            frame = self.receive(left)
            if frame is None:
                self.rx_wall = self._tick_clock()
                continue
            if frame.cmd != proto.Cmd.VOLTAGE_CMD:
                continue
            if int(frame.signals["sensor_counter"]) != counter:
                self.counters.stale_commands += 1  # answers an older Sensor frame: arrived too late
                continue
            v = self._voltage_of(frame)
            if v is None:
                continue
            self.step_round_trip_us = (self.rx_wall - sent) * 1e6
            self.counters.round_trip_us.append(self.step_round_trip_us)
            self.side.command(k, v, offset_s=self.rx_wall - t_k + self.side.timing.frame_s)
            return v
        if k > 0:
            self.counters.late_commands += 1
        return u

    def report(self) -> EmulatorReport:
        c = self.counters
        return {
            "mode": "lockstep" if self.lockstep else "realtime",
            "frames": {
                "sent": c.frames_sent,
                "received": c.frames_received,
                "rejected": sum(c.rejected.values()),
                "rejected_by_reason": dict(c.rejected),
                "lost": self.receiver.e2e_lost,
            },
            "command_timeouts": c.command_timeouts,
            "late_commands": c.late_commands,
            "stale_commands": c.stale_commands,
            "emulator_deadline_misses": c.deadline_misses,
            "emulator_lateness_us": _percentiles(c.lateness_us),
            "round_trip_us": _percentiles(c.round_trip_us),
            "drive_state": proto.STATE_NAMES.get(self.drive_state, str(self.drive_state)),
            "drive_errors": self.drive_errors,
            "faults_injected": self.faults.log,
            "compiled_periods": self.compiled_periods,
            "compiled_syscalls_per_period": c.compiled_syscalls / self.compiled_periods if self.compiled_periods else math.nan,
        }


@contextmanager
def _schedule_friendly(realtime: bool) -> Iterator[None]:
    """During a run: no garbage-collector pauses; in realtime also a 1 ns timer slack (Linux), so
    that a wake-up is not deferred by the default 50 us (not SCHED_FIFO: a real-time task that
    spins starves the kernel threads that deliver vcan frames; measured in UML, it made the
    schedule worse by orders of magnitude); in lockstep SCHED_BATCH (``_batch_policy``)."""
    gc_was_enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    slack = _timer_slack(1) if realtime else None
    policy = None if realtime else _batch_policy()
    try:
        yield
    finally:
        if policy is not None:
            os.sched_setscheduler(0, policy, os.sched_param(0))
        if slack is not None:
            _timer_slack(slack)
        if gc_was_enabled:
            gc.enable()


def _batch_policy() -> int | None:
    """Lockstep: this thread becomes SCHED_BATCH (Linux); returns the policy it had, or None.

    A SCHED_BATCH task that is woken does not preempt the one that woke it. fj-drive in lockstep runs
    SCHED_BATCH too, so neither side is woken by the first frame of a period's sendmmsg and runs
    while the rest are still being sent: each side gets a period's frames in one recvmmsg
    (docs/emulator.md, "Lockstep in compiled code"). Real time keeps SCHED_OTHER: there a woken
    drive must run at once."""
    if not hasattr(os, "SCHED_BATCH"):
        return None
    try:
        old = os.sched_getscheduler(0)
        if old != os.SCHED_OTHER:
            return None  # a policy the user chose (e.g. with chrt) is left alone
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    except OSError:
        return None
    return old


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


_CLOCK_MONOTONIC, _TIMER_ABSTIME, _EINTR = 1, 1, 4
_LIBC = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None


def _sleep_until(deadline: float) -> None:
    """Sleeps until ``deadline`` on ``time.monotonic``'s clock: on Linux one ``clock_nanosleep`` with
    an absolute CLOCK_MONOTONIC deadline (no clock read before it, no drift by a relative timeout);
    elsewhere ``time.sleep`` of what is left."""
    if _LIBC is None:
        time.sleep(max(deadline - time.monotonic(), 0.0))
        return
    ts = _Timespec(int(deadline), int((deadline - int(deadline)) * 1e9))
    while _LIBC.clock_nanosleep(_CLOCK_MONOTONIC, _TIMER_ABSTIME, ctypes.byref(ts), None) == _EINTR:
        pass


def _timer_slack(ns: int) -> int | None:
    """Sets this thread's timer slack (prctl PR_SET_TIMERSLACK); returns the old one, or None."""
    if not sys.platform.startswith("linux"):
        return None
    old = prctl(30, 0)  # PR_GET_TIMERSLACK
    return old if old >= 0 and prctl(29, ctypes.c_ulong(ns)) == 0 else None  # PR_SET_TIMERSLACK
