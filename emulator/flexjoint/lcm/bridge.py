"""``flexjoint bridge``: every frame of a CAN bus, decoded with the DBC, published on LCM.

A passive listener (it never sends) on any python-can bus: SocketCAN ``vcan0`` or a real
interface, python-can's ``virtual`` bus in tests, or anything else python-can opens. Each frame
read is published as

* ``FJ_CAN`` (``fjlcm.can_frame_t``): the raw frame, whatever it holds; ``tx`` is true for
  frames that the DBC says are not sent by the DRIVE (the emulator's and the host's);
* ``FJ_SIGNALS_<message>`` (``fjlcm.can_signals_t``, e.g. ``FJ_SIGNALS_VoltageCmd``): its DBC
  signals with scaling, when it passed the protocol's checks and E2E (CRC, alive counter). The
  checks are those of the drive and the emulator (``protocol.Receiver``, one per node);
* ``FJ_HEARTBEAT`` (``fjlcm.heartbeat_t``) for the drive's Heartbeat, and ``FJ_FAULT``
  (``fjlcm.fault_t``, fault ``drive_fault`` or ``drive_fault_cleared``) when its latched fault
  bits change.

A frame that is not ours (unknown ID or command, wrong DLC, reserved bits, out of range) or that
fails E2E is published raw only and counted by reason: the protocol's error code (``ID``,
``NODE``, ``CMD``, ``DLC``, ``RANGE``, ``RESERVED``) or the E2E status (``WRONG_CRC``,
``REPEATED``, ``WRONG_SEQUENCE``). On exit (Ctrl-C, SIGTERM, ``--duration``) it prints the counts
and exits 0.

Example (inside ``flexjoint vcan-run -- bash`` on a kernel without SocketCAN)::

    flexjoint bridge --can vcan0 --duration 10 &
    flexjoint hil lab --set scenario.duration_s=5
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from flexjoint.can import protocol as proto
from flexjoint.lcm import types as lcm_types

DEFAULT_MAX_DELTA = 3
"""Largest alive-counter jump still accepted (as OK_SOME_LOST): the emulator's setting."""
EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class OpenError(NamedTuple):
    """Why the bridge could not start, and its exit status."""

    status: int
    message: str


@dataclass
class BridgeCounts:
    """What the bridge saw and did; ``rejected`` by reason, ``published`` by channel."""

    frames: int = 0
    decoded: int = 0
    rejected: dict[str, int] = field(default_factory=dict)
    e2e_lost: int = 0  # frames missing according to the alive counters (from OK_SOME_LOST)
    published: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        return {
            "frames": self.frames,
            "decoded": self.decoded,
            "rejected": sum(self.rejected.values()),
            "rejected_by_reason": dict(sorted(self.rejected.items())),
            "e2e_lost": self.e2e_lost,
            "published": sum(self.published.values()),
            "published_by_channel": dict(sorted(self.published.items())),
        }

    def lines(self) -> list[str]:
        reasons = ", ".join(f"{k} {v}" for k, v in sorted(self.rejected.items()))
        signals = sum(n for ch, n in self.published.items() if ch.startswith(lcm_types.CH_SIGNALS_PREFIX))
        channels = {ch: n for ch, n in self.published.items() if not ch.startswith(lcm_types.CH_SIGNALS_PREFIX)}
        if signals:
            channels[lcm_types.CH_SIGNALS_PREFIX + "*"] = signals
        return [
            f"  frames      {self.frames}",
            f"  decoded     {self.decoded}",
            f"  rejected    {sum(self.rejected.values())}" + (f"  ({reasons})" if reasons else ""),
            f"  e2e lost    {self.e2e_lost}  (frames missing by the alive counters)",
            f"  published   {sum(self.published.values())}  ("
            + (", ".join(f"{k} {v}" for k, v in sorted(channels.items())) or "none")
            + ")",
        ]


class Bridge:
    """Decodes frames (:meth:`handle`) and publishes them on an ``lcm.LCM``; counts everything."""

    def __init__(self, lc: Any, codec: proto.Codec | None = None, max_delta: int = DEFAULT_MAX_DELTA) -> None:
        self.lc = lc
        self.codec = codec if codec is not None else proto.Codec()
        self.max_delta = max_delta
        self.counts = BridgeCounts()
        self._receivers: dict[int, proto.Receiver] = {}
        self._faults = lcm_types.DriveFaultWatch()
        self.T = lcm_types.types()
        self._from_drive = {int(cmd): "DRIVE" in (self.codec.message(cmd).senders or []) for cmd in proto.Cmd}

    def _publish(self, channel: str, message: Any) -> None:
        self.lc.publish(channel, message.encode())
        self.counts.published[channel] = self.counts.published.get(channel, 0) + 1

    def _receiver(self, can_id: int) -> proto.Receiver:
        """One receive pipeline (E2E state) per node; IDs of no valid node share one that rejects them."""
        node, _ = proto.split_id(can_id)
        key = node if 1 <= node <= proto.NODE_MAX and can_id <= proto.ID_MAX else proto.NODE_ANY
        if key not in self._receivers:
            self._receivers[key] = proto.Receiver(key, max_delta=self.max_delta, codec=self.codec)
        return self._receivers[key]

    def handle(self, msg: Any) -> proto.Received:
        """Publishes one ``can.Message`` raw, and decoded when it passes the checks; returns the outcome."""
        utime = lcm_types.utime_of(msg.timestamp or time.time())
        data = bytes(msg.data)
        cmd = msg.arbitration_id & proto.CMD_MASK
        tx = not self._from_drive.get(cmd, False)  # unknown commands: not the drive's
        self.counts.frames += 1
        self._publish(lcm_types.CH_CAN, lcm_types.can_frame_message(utime, msg.arbitration_id, data, tx))
        receiver = self._receiver(msg.arbitration_id)
        lost_before = receiver.e2e_lost
        got = receiver.receive_message(msg)
        self.counts.e2e_lost += receiver.e2e_lost - lost_before
        if got.frame is None:
            reason = got.status.name if got.result == proto.ErrorCode.E2E else got.result.name
            self.counts.rejected[reason] = self.counts.rejected.get(reason, 0) + 1
            return got
        self.counts.decoded += 1
        self._publish_signals(utime, got)
        return got

    def _publish_signals(self, utime: int, got: proto.Received) -> None:
        frame = got.frame
        assert frame is not None
        s = self.T.can_signals_t()
        s.utime, s.can_id, s.node, s.message = utime, frame.can_id, frame.node, frame.name
        s.sender = ",".join(self.codec.message(frame.cmd).senders or [])
        s.e2e = got.status.name
        s.n, s.names, s.values = len(frame.signals), list(frame.signals), [float(v) for v in frame.signals.values()]
        self._publish(lcm_types.CH_SIGNALS_PREFIX + frame.name, s)
        if frame.cmd == proto.Cmd.HEARTBEAT:
            h = lcm_types.heartbeat_message(utime, frame.signals)
            self._publish(lcm_types.CH_HEARTBEAT, h)
            change = self._faults.update(utime, frame.node, h.errors)
            if change is not None:
                self._publish(lcm_types.CH_FAULT, change)

    def run(self, bus: Any, duration_s: float = 0.0, should_stop: Callable[[], bool] = lambda: False) -> BridgeCounts:
        """Reads ``bus`` until ``should_stop()``, ``duration_s`` (0: no limit) or Ctrl-C (propagated)."""
        end = time.monotonic() + duration_s if duration_s > 0 else float("inf")
        while not should_stop():
            left = end - time.monotonic()
            if left <= 0:
                break
            msg = bus.recv(min(0.1, left))
            if msg is not None:
                self.handle(msg)
        return self.counts
