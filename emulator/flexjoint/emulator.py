"""The plant emulator as a CAN node (``flexjoint emulate``): power stage, sensors and arm.

It talks to a drive (``fj-drive``, or a flashed board) over any python-can bus, exactly as the
protocol says (protocol/README.md): it sends Sensor frames (and, in lockstep, a Sync frame per
step), applies the VoltageCmd it gets back through the actuator model, integrates the plant and
records the ground truth.

Two clocks, one protocol:

* **lockstep**: the emulator owns time. Step k sends Sensor(k) and Sync(k), waits for the
  VoltageCmd answering step k (with a reported timeout), then integrates the plant over one
  period. Frame logs are stamped with simulated time, so the same scenario and seed give
  byte-identical logs on any machine.
* **realtime**: paced by absolute deadlines on the monotonic clock. Step k sends Sensor(k) at its
  deadline; a VoltageCmd is applied from the moment it arrives (the plant is integrated piecewise
  over the period), so the drive's real latency acts on the arm. Deadline misses, lateness and
  late commands are counted, never assumed away; after an overrun of more than a period the
  schedule is re-anchored (the arm's time then falls behind the wall clock, and that is counted).

Bad input (undecodable frames, bad E2E, a voltage out of range) is counted by reason and ignored.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import protocol as proto
from .faults import FaultInjector
from .plant import Plant
from .scenario import Scenario
from .sensors import Actuator, Sensors

STATE_NAMES = {0: "DISABLED", 1: "READY", 2: "ENABLED", 3: "FAULT"}
TRUTH_NAMES = ("q1", "q1_dot", "q2", "q2_dot", "i")


class EmulatorError(RuntimeError):
    """The drive did not do what the protocol asks (no answer, refused, faulted)."""


class FrameLog:
    """All frames seen by the emulator, in order: ``(t, can_id, data, tx)``. ``lines`` gives them in
    candump log format (``candump -L``): ``(seconds.micro) IFACE ID#DATA``."""

    def __init__(self, iface: str) -> None:
        self.iface = iface
        self.frames: list[tuple[float, int, bytes, bool]] = []

    def add(self, t: float, can_id: int, data: bytes, tx: bool) -> None:
        self.frames.append((t, can_id, data, tx))

    @property
    def lines(self) -> list[str]:
        return [f"({t:017.6f}) {self.iface} {i:03X}#{d.hex().upper()}" for t, i, d, _ in self.frames]

    def write(self, path: Path) -> None:
        lines = self.lines
        path.write_text("\n".join(lines) + ("\n" if lines else ""))


@dataclass
class Counters:
    """What the emulator counted; all of it goes into the summary."""

    frames_sent: int = 0
    frames_received: int = 0
    rejected: dict[str, int] = field(default_factory=dict)   # by protocol error / E2E status
    command_timeouts: int = 0      # lockstep: no VoltageCmd for a step in time
    late_commands: int = 0         # realtime: VoltageCmd after the next deadline
    stale_commands: int = 0        # answers to an older step (lockstep) or sensor frame
    deadline_misses: int = 0       # realtime: a period started more than one period late
    lateness_us: list[float] = field(default_factory=list)
    round_trip_us: list[float] = field(default_factory=list)

    def reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1


def _percentiles(values: list[float]) -> dict[str, float]:
    if not values:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan}
    a = np.asarray(values)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}


class Emulator:
    """One plant on one bus, talking to the drive ``scenario['drive.node']``."""

    def __init__(self, scenario: Scenario, bus: Any, iface: str = "vcan0", lockstep: bool = True,
                 command_timeout_s: float = 1.0, max_consecutive_timeouts: int = 5,
                 faults: FaultInjector | None = None, publisher: Any = None) -> None:
        self.scenario = scenario
        self.bus = bus
        self.lockstep = lockstep
        self.node = int(scenario["drive.node"])  # type: ignore[call-overload]
        self.sender = proto.Sender(self.node)
        self.receiver = proto.Receiver(self.node, max_delta=3, codec=self.sender.codec)
        self.log = FrameLog(iface)
        self.counters = Counters()
        self.faults = faults if faults is not None else FaultInjector.from_scenario(scenario)
        self.publisher = publisher  # lcmlog.Publisher: live ticks and frames for monitors
        self.command_timeout_s = command_timeout_s
        self.max_consecutive_timeouts = max_consecutive_timeouts
        self.plant = Plant(scenario.plant_params(), x0=scenario["plant.x0"],  # type: ignore[arg-type]
                           substep_s=float(scenario["plant.substep_s"]))  # type: ignore[arg-type]
        self.sensors = Sensors(scenario.sensor_params())
        self.actuator = Actuator(float(scenario["actuator.supply_v"]))  # type: ignore[arg-type]
        self.Ts = 1.0 / scenario.rate_hz
        self.drive_state = -1
        self.drive_errors = 0
        self.seq_echo = -1
        self.theta = {2: 0.0, 4: 0.0, 5: 0.0}
        self._seq = 0
        self._clock = 0.0  # log time: simulated time in lockstep, wall time since start in realtime
        self._wall0 = time.monotonic()

    # ---- frames ----

    def _now(self) -> float:
        return self._clock if self.lockstep else time.monotonic() - self._wall0

    def send(self, cmd: proto.Cmd, signals: dict[str, Any]) -> None:
        can_id, data = self.sender.encode(cmd, signals)
        for frame_id, frame_data in self.faults.outgoing(self._now(), cmd, can_id, data):
            self._transmit(frame_id, frame_data)

    def _transmit(self, can_id: int, data: bytes) -> None:
        import can  # noqa: PLC0415

        self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
        self.log.add(self._now(), can_id, data, True)
        if self.publisher is not None:
            self.publisher.frame(self._now(), can_id, data, True)
        self.counters.frames_sent += 1

    def _has_pending(self) -> bool:
        """Frames already waiting are read before any timeout is declared (a slow host is not a
        silent drive)."""
        pending = getattr(self.bus, "pending", None)
        return bool(pending()) if callable(pending) else False

    def receive(self, timeout: float) -> proto.Frame | None:
        """One frame from the drive (decoded, E2E-checked), or None on timeout or a bad frame."""
        msg = self.bus.recv(timeout)
        if msg is None:
            return None
        self.counters.frames_received += 1
        self.log.add(self._now(), msg.arbitration_id, bytes(msg.data), False)
        if self.publisher is not None:
            self.publisher.frame(self._now(), msg.arbitration_id, bytes(msg.data), False)
        got = self.receiver.receive_message(msg)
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
        return frame

    # ---- state machine of the drive, through the protocol ----

    def request(self, request: int, expect: int | None, timeout: float = 2.0) -> None:
        """Sends a StateRequest and waits for the Heartbeat that echoes it."""
        self._seq = (self._seq + 1) % 256
        self.send(proto.Cmd.STATE_REQUEST, {"request": request, "seq": self._seq})
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            frame = self.receive(max(0.0, end - time.monotonic()))
            if frame is not None and frame.cmd == proto.Cmd.HEARTBEAT and self.seq_echo == self._seq:
                if expect is not None and self.drive_state != expect:
                    raise EmulatorError(
                        f"drive node {self.node} answered request {request} with state "
                        f"{STATE_NAMES.get(self.drive_state, self.drive_state)} (errors 0x{self.drive_errors:04X}), "
                        f"expected {STATE_NAMES[expect]}")
                return
        raise EmulatorError(f"no Heartbeat from drive node {self.node} within {timeout:g} s "
                            f"(is fj-drive running on {self.log.iface}?)")

    def enable(self) -> None:
        self.request(2, expect=1)  # READY
        self.request(3, expect=2)  # ENABLE

    def disable(self) -> None:
        self.request(1, expect=None)

    # ---- the run ----

    def run(self, progress: bool | None = None) -> dict[str, np.ndarray]:
        from tqdm import tqdm  # noqa: PLC0415

        n = int(round(self.scenario.duration_s * self.scenario.rate_hz))
        truth = np.zeros((n, 5))
        applied = np.zeros(n)
        commanded = np.zeros(n)
        status = np.zeros(n, dtype=np.int32)
        theta = np.zeros((n, 3))
        steps = 0
        consecutive_timeouts = 0
        u = 0.0
        t_start = time.monotonic()
        self.interrupted = False
        with tqdm(total=n, desc=f"{'lockstep' if self.lockstep else 'realtime'} {self.scenario.name}",
                  unit="step", unit_scale=True, disable=None if progress is None else not progress,
                  mininterval=0.5, leave=False) as bar:
            try:
                for k in range(n):
                    deadline = t_start + k * self.Ts
                    if not self.lockstep:
                        late = self._wait_until(deadline)
                        if late > self.Ts:  # overrun: re-anchor the schedule instead of bursting
                            t_start += late
                            deadline += late
                    self._clock = k * self.Ts
                    truth[k] = self.plant.state
                    self._send_sensors(k)
                    if self.lockstep:
                        got = self._await_command(k)
                        if got is None:
                            consecutive_timeouts += 1
                            self.counters.command_timeouts += 1
                            u = 0.0  # the power stage's own watchdog: no command, no voltage
                        else:
                            consecutive_timeouts = 0
                            u = got
                        applied[k] = self.actuator.apply(u)
                        self.plant.advance(applied[k], self.Ts)
                    else:
                        u, applied[k] = self._realtime_period(k, deadline, u)
                    commanded[k] = u
                    status[k] = 1 if (self.drive_state == 3 or consecutive_timeouts > 0) else 0
                    theta[k] = (self.theta[2], self.theta[4], self.theta[5])
                    if self.publisher is not None:
                        t_k = k * self.Ts
                        self.publisher.tick(k, t_k, float(reference(self.scenario, np.array(t_k))), tuple(truth[k]),
                                            u, applied[k], tuple(theta[k]), self.drive_state, int(status[k]))
                    steps = k + 1
                    if consecutive_timeouts >= self.max_consecutive_timeouts:
                        break
                    if k % 1000 == 999:
                        bar.update(1000)
            except KeyboardInterrupt:  # Ctrl-C: keep what ran; outputs and the LCM log are written
                self.interrupted = True
        s: dict[str, np.ndarray] = {"t": np.arange(steps) * self.Ts}
        for j, name in enumerate(TRUTH_NAMES):
            s[f"truth.{name}"] = truth[:steps, j]
        s["truth.u_applied"] = applied[:steps]
        s["drive.u"] = commanded[:steps]
        s["drive.status"] = status[:steps]
        s["drive.y_r"] = reference(self.scenario, s["t"])
        for i, j in enumerate((2, 4, 5)):
            s[f"drive.theta{j}_norm"] = theta[:steps, i]
        return s

    def _send_sensors(self, k: int) -> None:
        raw = self.faults.sensors(self._now(), self.sensors.sample(self.plant.state))
        self.send(proto.Cmd.SENSOR, {"current_code": raw.current_code, "link_counts": raw.link_counts,
                                     "motor_counts": raw.motor_counts})
        if k % 10 == 0:
            self.send(proto.Cmd.SENSOR_AUX, {"bus_voltage": float(self.scenario["actuator.supply_v"])})  # type: ignore[arg-type]
        if self.lockstep:
            self.send(proto.Cmd.SYNC, {"time_us": int(round(k * self.Ts * 1e6)) % (1 << 32), "step": k % (1 << 16)})
        self.faults.extra(self._now(), self._transmit)

    def _voltage_of(self, frame: proto.Frame) -> float | None:
        """The commanded voltage of a VoltageCmd, or None if it is not usable."""
        v = float(frame.signals["voltage"])
        if not frame.signals["active"]:
            return 0.0
        if not math.isfinite(v) or abs(v) > float(self.scenario["controller.u_N"]) + 1e-9:  # type: ignore[arg-type]
            self.counters.reject("VOLTAGE_OUT_OF_RANGE")
            return None
        return v

    def _await_command(self, k: int) -> float | None:
        sent = time.monotonic()
        end = sent + self.command_timeout_s
        while True:
            left = end - time.monotonic()
            if left < 0 and not self._has_pending():
                return None
            frame = self.receive(max(left, 0.0))
            if frame is None or frame.cmd != proto.Cmd.VOLTAGE_CMD:
                continue
            if int(frame.signals["step"]) != k % (1 << 16):
                self.counters.stale_commands += 1
                continue
            self.counters.round_trip_us.append((time.monotonic() - sent) * 1e6)
            v = self._voltage_of(frame)
            if v is not None:
                return v

    def _wait_until(self, deadline: float) -> float:
        """Waits for the deadline (handling frames meanwhile); returns how late it woke, s."""
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            self.receive(left)
        late = time.monotonic() - deadline
        self.counters.lateness_us.append(late * 1e6)
        if late > self.Ts:
            self.counters.deadline_misses += 1
        return late

    def _realtime_period(self, k: int, deadline: float, u: float) -> tuple[float, float]:
        """Integrates the plant over one period, switching the voltage when the command arrives."""
        sent = time.monotonic()
        counter = self.sender.last_counter(proto.Cmd.SENSOR)
        period_end = deadline + self.Ts
        done = 0.0
        current = self.actuator.apply(u)
        answered = False
        while True:
            left = period_end - time.monotonic()
            if left <= 0:
                break
            frame = self.receive(left)
            if frame is None or frame.cmd != proto.Cmd.VOLTAGE_CMD:
                continue
            if int(frame.signals["sensor_counter"]) != counter:
                self.counters.stale_commands += 1  # answers an older Sensor frame: arrived too late
                continue
            v = self._voltage_of(frame)
            if v is None:
                continue
            at = min(max(time.monotonic() - deadline, 0.0), self.Ts)
            self.counters.round_trip_us.append((time.monotonic() - sent) * 1e6)
            if at > done:
                self.plant.advance(current, at - done)
                done = at
            u, current, answered = v, self.actuator.apply(v), True
        if done < self.Ts:
            self.plant.advance(current, self.Ts - done)
        if not answered and k > 0:
            self.counters.late_commands += 1
        return u, current

    def report(self) -> dict[str, object]:
        c = self.counters
        return {
            "mode": "lockstep" if self.lockstep else "realtime",
            "frames": {"sent": c.frames_sent, "received": c.frames_received,
                       "rejected": sum(c.rejected.values()), "rejected_by_reason": dict(c.rejected),
                       "lost": self.receiver.e2e_lost},
            "command_timeouts": c.command_timeouts,
            "late_commands": c.late_commands,
            "stale_commands": c.stale_commands,
            "emulator_deadline_misses": c.deadline_misses,
            "emulator_lateness_us": _percentiles(c.lateness_us),
            "round_trip_us": _percentiles(c.round_trip_us),
            "drive_state": STATE_NAMES.get(self.drive_state, str(self.drive_state)),
            "drive_errors": self.drive_errors,
            "faults_injected": self.faults.log,
        }


def reference(scenario: Scenario, t: np.ndarray) -> np.ndarray:
    """The reference trajectory y_r(t) the drive follows (fj_reference.h, after its start-up blend)."""
    amp, omega, phase, offset = (float(scenario[f"reference.{k}"]) for k in ("amplitude", "omega", "phase", "offset"))  # type: ignore[arg-type]
    return offset + amp * np.sin(omega * t + phase)
