"""Fault injection for the emulator (``faults.*`` settings of a scenario or ``--set``).

Every fault acts on what the emulator puts on the bus, and every injection is logged with its
time (``FaultInjector.log``, written to ``faults.json`` and the summary). All randomness comes from
one generator seeded with ``faults.seed``, so a lockstep run injects the same faults every time.

| setting | fault |
|---|---|
| ``faults.loss_rate`` | each Sensor frame is dropped with this probability |
| ``faults.delay_periods`` | Sensor frames go out this many periods late |
| ``faults.corrupt_rate`` | a bit of a Sensor frame's payload is flipped (its CRC fails) |
| ``faults.bad_crc_rate`` | a Sensor frame's CRC byte is replaced (payload intact) |
| ``faults.duplicate_rate`` | a Sensor frame is sent twice (same alive counter: REPEATED) |
| ``faults.replay_rate`` | an old Sensor frame is sent again (stale counter) |
| ``faults.glitch_rate``, ``faults.glitch_counts`` | the link encoder reads this many counts off for one sample |
| ``faults.stuck_at_s``, ``faults.stuck_for_s`` | the sensors repeat their last sample |
| ``faults.silence_at_s``, ``faults.silence_for_s`` | the emulator sends nothing at all |
| ``faults.babble_at_s``, ``faults.babble_for_s``, ``faults.babble_id``, ``faults.babble_per_period`` | a babbling node floods a high-priority ID |
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexjoint.can import protocol as proto
from flexjoint.plant.sensors import RawSample


@dataclass(frozen=True)
class FaultParams:
    seed: int = 0
    loss_rate: float = 0.0
    delay_periods: int = 0
    corrupt_rate: float = 0.0
    bad_crc_rate: float = 0.0
    duplicate_rate: float = 0.0
    replay_rate: float = 0.0
    glitch_rate: float = 0.0
    glitch_counts: int = 200
    stuck_at_s: float = 0.0
    stuck_for_s: float = 0.0
    silence_at_s: float = 0.0
    silence_for_s: float = 0.0
    babble_at_s: float = 0.0
    babble_for_s: float = 0.0
    babble_id: int = 0x000
    babble_per_period: int = 4

    def validate(self) -> FaultParams:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            name = f"faults.{f.name}"
            if f.type == "int" or isinstance(f.default, int):
                if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                    raise ValueError(f"{name} must be a whole number >= 0 (got {v!r})")
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or not (v >= 0.0) or v == float("inf"):
                raise ValueError(f"{name} must be a finite number >= 0 (got {v!r})")
            if f.name.endswith("_rate") and v > 1.0:
                raise ValueError(f"{name} is a probability: 0 .. 1 (got {v!r})")
        if self.babble_id > proto.ID_MAX:
            raise ValueError(f"faults.babble_id must be an 11-bit identifier (got {self.babble_id!r})")
        return self


def fault_keys() -> set[str]:
    return {f"faults.{f.name}" for f in dataclasses.fields(FaultParams)}


def _window(t: float, at: float, length: float) -> bool:
    return length > 0.0 and at <= t < at + length


class FaultInjector:
    def __init__(self, params: FaultParams | None = None) -> None:
        self.p = (params or FaultParams()).validate()
        self.rng = np.random.default_rng(self.p.seed)
        self.log: list[dict[str, Any]] = []
        self._delayed: deque[tuple[int, bytes]] = deque()
        self._history: deque[tuple[int, bytes]] = deque(maxlen=8)
        self._last_sample: RawSample | None = None
        self._in = {"stuck": False, "silence": False, "babble": False}

    @classmethod
    def from_scenario(cls, scenario: Any) -> FaultInjector:
        values = {
            f.name: scenario.values[f"faults.{f.name}"]
            for f in dataclasses.fields(FaultParams)
            if f"faults.{f.name}" in scenario.values
        }
        return cls(FaultParams(**values))

    @property
    def active(self) -> bool:
        return self.p != FaultParams(seed=self.p.seed)

    def _note(self, t: float, fault: str, **detail: Any) -> None:
        self.log.append({"t": round(t, 6), "fault": fault, **detail})

    def _edge(self, t: float, name: str, on: bool) -> None:
        if on != self._in[name]:
            self._note(t, f"{name}_{'start' if on else 'end'}")
            self._in[name] = on

    def _chance(self, rate: float) -> bool:
        return rate > 0.0 and float(self.rng.random()) < rate

    def sensors(self, t: float, sample: RawSample) -> RawSample:
        """The sample the sensors report (stuck or glitching sensors)."""
        stuck = _window(t, self.p.stuck_at_s, self.p.stuck_for_s)
        self._edge(t, "stuck", stuck)
        if stuck and self._last_sample is not None:
            return self._last_sample
        if self._chance(self.p.glitch_rate):
            self._note(t, "glitch", counts=self.p.glitch_counts)
            sample = dataclasses.replace(sample, link_counts=sample.link_counts + self.p.glitch_counts)
        self._last_sample = sample
        return sample

    def outgoing(self, t: float, cmd: int, can_id: int, data: bytes) -> list[tuple[int, bytes]]:
        """The frames that really go on the bus for one frame the emulator sends."""
        silent = _window(t, self.p.silence_at_s, self.p.silence_for_s)
        self._edge(t, "silence", silent)
        if silent:
            return []
        if cmd != proto.Cmd.SENSOR:
            return [(can_id, data)]
        frames = [(can_id, data)]
        if self._chance(self.p.loss_rate):
            self._note(t, "loss")
            frames = []
        elif self._chance(self.p.corrupt_rate):
            bit = int(self.rng.integers(8, 64))  # not the CRC byte
            b = bytearray(data)
            b[bit // 8] ^= 1 << (bit % 8)
            self._note(t, "corrupt", bit=bit)
            frames = [(can_id, bytes(b))]
        elif self._chance(self.p.bad_crc_rate):
            b = bytearray(data)
            b[0] ^= 0x5A
            self._note(t, "bad_crc")
            frames = [(can_id, bytes(b))]
        elif self._chance(self.p.duplicate_rate):
            self._note(t, "duplicate")
            frames = [(can_id, data), (can_id, data)]
        elif self._chance(self.p.replay_rate) and len(self._history) >= 4:
            old = self._history[0]
            self._note(t, "replay", age_frames=len(self._history))
            frames = [(can_id, data), old]
        self._history.append((can_id, data))
        if self.p.delay_periods > 0:
            self._delayed.extend(frames)
            if len(self._delayed) <= self.p.delay_periods:
                self._note(t, "delay", periods=self.p.delay_periods)
                return []
            return [self._delayed.popleft()]
        return frames

    def extra(self, t: float, transmit: Callable[[int, bytes], None]) -> None:
        """Frames of other (misbehaving) nodes, once per period."""
        babble = _window(t, self.p.babble_at_s, self.p.babble_for_s)
        self._edge(t, "babble", babble)
        if babble:
            for _ in range(self.p.babble_per_period):
                transmit(self.p.babble_id, bytes(self.rng.integers(0, 256, 8, dtype=np.uint8)))
