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
import struct
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, TypedDict, TypeVar

import numpy as np

from flexjoint import core
from flexjoint.can import protocol as proto
from flexjoint.can.link import link_for
from flexjoint.osutil import prctl
from flexjoint.plant.faults import FaultInjector
from flexjoint.plant.timing import period_frames
from flexjoint.runs.plant_side import PlantSide
from flexjoint.runs.progress import progress_bar
from flexjoint.runs.scenario import Scenario

TELEMETRY_SIGNALS = {2: "v", 3: "lambda"}
"""Telemetry pages whose signal goes into the series (``drive.v``, ``drive.lambda``), held from the
page that brought it (the theta norms' pages too: ``drive.theta*_norm``)."""
ROUND_TRIP_EVERY = 16  # lockstep: the round trip is sampled, not timed every step
SPIN_S = 2.5e-4  # realtime: the last part of a wait is spent reading the clock, not asleep
RETRY_S = 0.1  # realtime: a ParamRequest without an answer this long is sent again (Emulator.configure)
REQUEST_BACKOFF_S = (0.1, 0.2, 0.4, 0.8)
"""A StateRequest without its Heartbeat this long is sent again (a new seq), the waits growing to the
last one and bounded by the request's timeout (``Emulator.request``): one stray frame that shifts the
drive's E2E counter costs a retry, not the run."""
FLUSH_MAX_FRAMES = 4096  # realtime: frames read before configuring at most (a bound, should the drive babble)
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


class EmulatorError(RuntimeError):
    """The drive did not do what the protocol asks (no answer, refused, faulted)."""


class Chunked(Generic[T]):
    """An append-only list kept in chunks of ``CHUNK`` items, for the records of a real-time run.

    A plain list of 70,000 frames grows by reallocating and copying half a megabyte; inside a UML
    guest, where each page fault is a round trip through the host, that stalled the emulator for
    about 5 ms at the same step of every run, long enough for the drive's watchdog to trip."""

    CHUNK = 2048

    def __init__(self) -> None:
        self._chunks: list[list[T]] = [[]]

    def append(self, item: T) -> None:
        chunk = self._chunks[-1]
        if len(chunk) >= self.CHUNK:
            chunk = []
            self._chunks.append(chunk)
        chunk.append(item)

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
        self._stream: Any = None  # a CanutilsLogWriter appending each frame as it comes (stream_to)

    def add(self, t: float, can_id: int, data: bytes, tx: bool) -> None:
        self._frames.append((t, can_id, data, tx))
        if self._stream is not None:
            self._stream.on_message_received(_message(t, can_id, data, tx))

    def stream_to(self, path: Path) -> None:
        """From now on each frame also goes to ``path`` as it comes (the frames so far first), through
        the file's buffer (a write every few hundred frames): the evidence of a run that is killed
        before it can write its folder (``runs.hil``). :meth:`close_stream` ends it."""
        import can

        self.close_stream()
        self._stream = can.CanutilsLogWriter(path, channel=self.iface)
        for t, can_id, data, tx in self._frames:
            self._stream.on_message_received(_message(t, can_id, data, tx))

    def close_stream(self) -> None:
        if self._stream is not None:
            self._stream.stop()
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
        path.write_text(self.text())


def _message(t: float, can_id: int, data: bytes, tx: bool) -> Any:
    """A frame of the log as a ``can.Message`` (``is_rx``: not sent by the emulator)."""
    import can

    return can.Message(timestamp=t, arbitration_id=can_id, data=data, is_extended_id=can_id > 0x7FF, is_rx=not tx)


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
    lateness_us: Chunked[float] = field(default_factory=Chunked)
    round_trip_us: Chunked[float] = field(default_factory=Chunked)

    def reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1


def _percentiles(values: Chunked[float]) -> dict[str, float]:
    a = np.fromiter(values, dtype=float)
    if not len(a):
        return {"p50": math.nan, "p99": math.nan, "max": math.nan}
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}


class Emulator:
    """One plant on one bus, talking to the drive ``scenario['drive.node']``."""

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
    ) -> None:
        self.scenario = scenario
        self.link = link_for(bus)
        self.lockstep = lockstep
        self.node = scenario.integer("drive.node")
        self.sender = proto.Sender(self.node)
        self.receiver = proto.Receiver(self.node, max_delta=3, codec=self.sender.codec)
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
        self.drive_state = -1
        self.drive_errors = 0
        self.seq_echo = -1
        self.theta = {2: 0.0, 4: 0.0, 5: 0.0}
        self.telemetry = dict.fromkeys(TELEMETRY_SIGNALS.values(), 0.0)  # the latest page of each, held
        self.sensed = (0.0, 0.0, 0.0)  # x1, x3, x5 of the last Sensor frame, decoded as the drive does
        self.step_round_trip_us = math.nan  # the round trip timed in the current period, if any
        # After run(): the round trip timed in each period, NaN where none was (tick_t.latency_us in
        # run.lcm); not in the series, whose values are all finite in a bounded run.
        self.tick_round_trip_us: np.ndarray = np.full(0, math.nan)
        self._seq = 0
        # Log time: simulated time in lockstep; in realtime the wall time since start, read once
        # per wake-up and per received frame (a clock read is a system call in a UML guest).
        self._clock = 0.0
        self._bus_timed = False  # lockstep, from the first period on: frames stamped by the timing model
        self._bus_end = 0.0  # lockstep: the end of transmission of the last frame logged
        self._wall0 = time.monotonic()
        self.rx_wall = 0.0  # realtime: monotonic time the last frame was read
        self.silent = False  # the last receive() timed out without any frame
        self.state_request_retries = 0  # StateRequests sent again for want of an answer
        self.interrupted = False
        self.stop_reason: str | None = None  # why the run ended before its last period, if not Ctrl-C

    # ---- frames ----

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

    def send(self, cmd: proto.Cmd, signals: dict[str, Any]) -> None:
        self._transmit_all(self._frames_of(cmd, signals))

    def _frames_of(self, cmd: proto.Cmd, signals: dict[str, Any]) -> list[tuple[int, bytes]]:
        """What really goes on the bus for one frame of ours (fault injection may change it)."""
        can_id, data = self.sender.encode(cmd, signals)
        return self.faults.outgoing(self._now(), cmd, can_id, data)

    def _transmit_all(self, frames: list[tuple[int, bytes]]) -> None:
        self.link.send_all(frames)
        for can_id, data in frames:
            t = self._stamp()
            self.log.add(t, can_id, data, True)
            if self.publisher is not None:
                self.publisher.frame(t, can_id, data, True)
        self.counters.frames_sent += len(frames)

    def _has_pending(self) -> bool:
        """Frames already waiting are read before any timeout is declared (a slow host is not a
        silent drive)."""
        return self.link.pending()

    def receive(self, timeout: float, precise: bool = True) -> proto.Frame | None:
        """One frame from the drive (decoded, E2E-checked), or None on timeout or a bad frame.
        ``precise`` False: the timeout is only a bound (a cheaper wait, ``link.py``)."""
        raw = self.link.recv(timeout) if precise else self.link.wait(timeout)
        self.silent = raw is None
        if raw is None:
            return None
        can_id, data = raw.can_id, raw.data
        if not self.lockstep:
            self.rx_wall = self._tick_clock()
        self.counters.frames_received += 1
        t = self._stamp()
        self.log.add(t, can_id, data, False)
        if self.publisher is not None:
            self.publisher.frame(t, can_id, data, False)
        got = self.receiver.receive(can_id, data, extended=raw.extended, remote=raw.remote)
        if got.frame is None:
            reason = got.status.name if got.result == proto.ErrorCode.E2E else got.result.name
            self.counters.reject(reason)
            return None
        frame = got.frame
        if frame.cmd == proto.Cmd.HEARTBEAT:
            self.drive_state = int(frame.signals["state"])
            self.drive_errors = int(frame.signals["errors"])
            self.seq_echo = int(frame.signals["seq_echo"])
        elif frame.cmd == proto.Cmd.TELEMETRY:
            page = int(frame.signals["page"])
            for j, page_no in ((2, 4), (4, 5), (5, 6)):
                if page == page_no:
                    self.theta[j] = float(frame.signals[f"theta{j}_norm"])
            if page in TELEMETRY_SIGNALS:
                name = TELEMETRY_SIGNALS[page]
                self.telemetry[name] = float(frame.signals[name])
        return frame

    # ---- state machine of the drive, through the protocol ----

    def await_heartbeat(self, timeout: float, alive: Callable[[], bool] | None = None) -> bool:
        """Waits up to ``timeout`` for the drive's first Heartbeat (it announces itself at start);
        False if none came (it may have spoken before this socket opened: the state requests ask it
        again). ``alive``: whether the drive's process still runs, checked every 50 ms; once it is not,
        the wait ends (False)."""
        end = time.monotonic() + timeout
        while (left := end - time.monotonic()) > 0:
            if alive is not None and not alive():
                return False
            frame = self.receive(min(left, 0.05))
            if frame is not None and frame.cmd == proto.Cmd.HEARTBEAT:
                return True
        return False

    def request(self, request: proto.Request, expect: proto.DriveState | None, timeout: float = 2.0) -> None:
        """Sends a StateRequest and waits for the Heartbeat that echoes it; without one it sends the
        request again with a new seq after a bounded back-off (``REQUEST_BACKOFF_S``) until ``timeout``.
        A Heartbeat echoing any of these seqs answers it."""
        end = time.monotonic() + timeout
        sent: set[int] = set()
        for attempt in itertools.count():
            now = time.monotonic()
            if now >= end:
                break
            self._seq = (self._seq + 1) % 256
            sent.add(self._seq)
            self.state_request_retries += 1 if attempt else 0
            self.send(proto.Cmd.STATE_REQUEST, {"request": request, "seq": self._seq})
            resend = min(end, now + REQUEST_BACKOFF_S[min(attempt, len(REQUEST_BACKOFF_S) - 1)])
            while (left := resend - time.monotonic()) > 0:
                frame = self.receive(left)
                if frame is None or frame.cmd != proto.Cmd.HEARTBEAT or self.seq_echo not in sent:
                    continue
                if expect is not None and self.drive_state != expect:
                    if self.seq_echo != self._seq:
                        continue  # an earlier try's answer: the latest one decides
                    raise EmulatorError(
                        f"drive node {self.node} answered request {request} with state "
                        f"{proto.STATE_NAMES.get(self.drive_state, self.drive_state)} (errors 0x{self.drive_errors:04X}), "
                        f"expected {expect.name}"
                    )
                return
        raise EmulatorError(
            f"no Heartbeat from drive node {self.node} answering {request.name} within {timeout:g} s "
            f"({len(sent)} tries; is fj-drive running on {self.log.iface}?)"
        )

    def configure(self, settings: Mapping[str, object] | None = None, timeout: float = 2.0) -> None:
        """Writes the drive's parameters (default: the scenario's ``drive_settings``) through its
        parameter service, as a host tool configures a flashed board: one ParamRequest WRITE at a time,
        each confirmed by the ParamResponse with its index, the value the drive stored being the one
        written (as float32). Call while the drive is DISABLED or READY (it refuses writes while
        ENABLED). ``drive.node`` is skipped: read-only over CAN, it is the node this emulator talks to.
        Raises EmulatorError naming the parameter on a refusal, a wrong echo or no answer in ``timeout``.

        In real time a drive that is not ENABLED still runs its periods and sends a VoltageCmd (0 V)
        in each, so frames queue up in our socket from the moment it is open; what is waiting is read
        before each request (a full receive queue drops the answer), and a request is repeated every
        ``RETRY_S`` without an answer (a write is idempotent). In lockstep the drive sends nothing unasked: one
        request each, so the frame log stays the same run to run."""
        table = core.params()
        for name, value in (self.scenario.drive_settings() if settings is None else settings).items():
            if name == "drive.node":
                continue
            if name not in table:
                raise EmulatorError(f"{name}: not a parameter of the drive (flexjoint params)")
            try:
                wire = core.to_wire(table[name], value)
            except core.CoreError as err:
                raise EmulatorError(str(err)) from None
            self.write_param(table[name], wire, timeout)

    def write_param(self, info: core.ParamInfo, wire: float, timeout: float = 2.0) -> None:
        """One ParamRequest WRITE of ``wire`` (``core.to_wire``): FLOAT32 for a float parameter, INT32 for
        a whole value of a uint, bool or enum one (a fraction goes as FLOAT32, for the drive to refuse
        as NOT_INTEGER); waits for its ParamResponse, repeating the request every ``RETRY_S`` in real
        time (``configure``). Frames meanwhile (Heartbeats, VoltageCmd) are handled as usual."""
        integer = info.type != core.FJ_PARAM_FLOAT and wire.is_integer() and abs(wire) < 2.0**31
        signals: dict[str, Any] = {"op": proto.ParamOp.WRITE, "index": info.index}
        if integer:
            signals.update(value_type=proto.ValueType.INT32, value_int=int(wire))
        else:
            signals.update(value_type=proto.ValueType.FLOAT32, value_float=wire)
        if not self.lockstep:
            self._read_pending()
        end = time.monotonic() + timeout
        while (now := time.monotonic()) < end:
            self.send(proto.Cmd.PARAM_REQUEST, signals)
            resend = end if self.lockstep else min(end, now + RETRY_S)
            while (left := resend - time.monotonic()) > 0:
                frame = self.receive(left)
                if frame is None or frame.cmd != proto.Cmd.PARAM_RESPONSE or int(frame.signals["index"]) != info.index:
                    continue
                value_type = int(frame.signals["value_type"])
                if value_type == proto.ValueType.ERROR:
                    raise EmulatorError(
                        f"drive node {self.node} refused {info.name} = {wire:g} "
                        f"(parameter {info.index}): {_param_status(int(frame.signals['status']))}"
                    )
                stored = float(
                    frame.signals["value_int"] if value_type == proto.ValueType.INT32 else frame.signals["value_float"]
                )
                if stored != struct.unpack("<f", struct.pack("<f", wire))[0]:
                    raise EmulatorError(
                        f"drive node {self.node} stored {info.name} = {stored:g} "
                        f"(parameter {info.index}), not the {wire:g} written"
                    )
                return
        raise EmulatorError(
            f"no ParamResponse from drive node {self.node} for {info.name} (parameter "
            f"{info.index}) within {timeout:g} s (is fj-drive running on {self.log.iface}?)"
        )

    def _read_pending(self) -> None:
        """Reads (and logs, and handles) the frames waiting in the socket, up to ``FLUSH_MAX_FRAMES``."""
        for _ in range(FLUSH_MAX_FRAMES):
            if not self._has_pending():
                return
            self.receive(0.0)

    def enable(self) -> None:
        self.request(proto.Request.READY, expect=proto.DriveState.READY)
        self.request(proto.Request.ENABLE, expect=proto.DriveState.ENABLED)

    def disable(self) -> None:
        self.request(proto.Request.DISABLE, expect=None)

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
            try:
                for k in range(n):
                    t_k = t_start + k * self.Ts  # wall time of sample k (realtime)
                    self.step_round_trip_us = math.nan
                    if self.lockstep:
                        self._clock = k * self.Ts
                    else:
                        late = self._wait_until(t_k + side.timing.frame_s)  # Sensor(k) "arrives" now
                        if late > self.Ts:  # overrun: re-anchor the schedule instead of bursting
                            t_start += late
                            t_k += late
                    self._send_sensors(k)
                    if self.lockstep:
                        got = self._await_command(k)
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
            except KeyboardInterrupt:  # Ctrl-C (or SIGTERM, runs.hil): keep what ran; outputs and the LCM log are written
                self.interrupted = True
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

        A timed wait wakes up late by the host's timer latency (about 100 us in a UML guest), so
        it sleeps until ``spin_s`` before the deadline and reads the clock from there on; frames
        arriving meanwhile wait in the socket."""
        while True:
            now = self._tick_clock()
            left = deadline - now
            if left <= 0:
                break
            if left > self.spin_s:
                self.receive(left - self.spin_s)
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
        }


def _param_status(code: int) -> str:
    """A ParamResponse status by name (ParamStatus), or its number if the drive sent another."""
    try:
        return proto.ParamStatus(code).name
    except ValueError:
        return str(code)


@contextmanager
def _schedule_friendly(realtime: bool) -> Iterator[None]:
    """During a run: no garbage-collector pauses; in realtime also a 1 ns timer slack (Linux), so
    that a wake-up is not deferred by the default 50 us. (Not SCHED_FIFO: a real-time task that
    spins starves the kernel threads that deliver vcan frames; measured in UML, it made the
    schedule worse by orders of magnitude.)"""
    gc_was_enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    slack = _timer_slack(1) if realtime else None
    try:
        yield
    finally:
        if slack is not None:
            _timer_slack(slack)
        if gc_was_enabled:
            gc.enable()


def _timer_slack(ns: int) -> int | None:
    """Sets this thread's timer slack (prctl PR_SET_TIMERSLACK); returns the old one, or None."""
    if not sys.platform.startswith("linux"):
        return None
    old = prctl(30, 0)  # PR_GET_TIMERSLACK
    return old if old >= 0 and prctl(29, ctypes.c_ulong(ns)) == 0 else None  # PR_SET_TIMERSLACK
