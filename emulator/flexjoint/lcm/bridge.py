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

On SocketCAN it reads through ``can.rxqueue.RxQueue`` (a raw socket with a large receive buffer,
read in batches, that reports what the kernel dropped): frames the kernel dropped because the
bridge fell behind are counted as ``kernel_dropped``, and the alive counters of every node start
again after such a gap (its next frames are INITIAL), so a gap the kernel explains is never taken
for a protocol fault (WRONG_SEQUENCE, REPEATED) nor counted as ``e2e_lost``. Other buses (python-can's
``virtual``, a serial adapter) are read through python-can, whose drops, if any, nobody reports.

Example (inside ``flexjoint vcan-run -- bash`` on a kernel without SocketCAN)::

    flexjoint bridge --can vcan0 --duration 10 &
    flexjoint hil lab --set scenario.duration_s=5 --set scenario.window_start_s=1 --set scenario.window_end_s=5
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from flexjoint.can import protocol as proto
from flexjoint.can.rxqueue import RxFrame, RxQueue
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
    kernel_dropped: int = 0  # frames the kernel dropped from the bridge's full receive queue (SocketCAN)
    resync: int = 0  # frames of the authenticated resync (no E2E header; their MAC needs the key): raw only
    published: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        return {
            "frames": self.frames,
            "decoded": self.decoded,
            "rejected": sum(self.rejected.values()),
            "rejected_by_reason": dict(sorted(self.rejected.items())),
            "e2e_lost": self.e2e_lost,
            "kernel_dropped": self.kernel_dropped,
            "resync": self.resync,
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
            f"  dropped     {self.kernel_dropped}  (by the kernel: the bridge's receive queue was full)",
            f"  resync      {self.resync}  (the authenticated resync's frames: published raw, their MAC needs the key)",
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
        self._receivers = proto.BusReceivers(max_delta, self.codec)
        self._faults = lcm_types.DriveFaultWatch()
        self.T = lcm_types.types()
        self._from_drive = self.codec.from_drive()

    def _publish(self, channel: str, message: Any) -> None:
        self.lc.publish(channel, message.encode())
        self.counts.published[channel] = self.counts.published.get(channel, 0) + 1

    def handle(self, msg: Any) -> proto.Received:
        """Publishes one ``can.Message`` raw, and decoded when it passes the checks; returns the outcome."""
        return self.handle_frame(_frame_of(msg))

    def kernel_dropped(self, total: int) -> None:
        """The kernel's drop count of the bus socket is ``total`` now: the frames dropped since the last
        count are counted, and every alive counter starts again (the next frame of each is INITIAL)."""
        if total > self.counts.kernel_dropped:
            self.counts.kernel_dropped = total
            self._receivers.clear()

    def handle_frame(self, f: RxFrame) -> proto.Received:
        """:meth:`handle` of a frame read from an ``RxQueue`` (its drop count first)."""
        self.kernel_dropped(f.dropped)
        utime = lcm_types.utime_of(f.timestamp or time.time())
        cmd = f.can_id & proto.CMD_MASK
        tx = not self._from_drive.get(cmd, False)  # unknown commands: not the drive's
        self.counts.frames += 1
        self._publish(lcm_types.CH_CAN, lcm_types.can_frame_message(utime, f.can_id, f.data, tx))
        if not f.extended and cmd in proto.RESYNC_CMDS and f.can_id <= proto.ID_MAX:
            self.counts.resync += 1  # published raw above: a listener without the key cannot check it
            return proto.Received(proto.ErrorCode.OK, proto.E2EStatus.NO_NEW_DATA, None, "resync frame")
        receiver = self._receivers(f.can_id)
        lost_before = receiver.e2e_lost
        got = receiver.receive(f.can_id, proto.listened(f.can_id, f.data), extended=f.extended, remote=f.remote)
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
        """Reads ``bus`` (an ``RxQueue``, or any python-can bus) until ``should_stop()``, ``duration_s``
        (0: no limit) or Ctrl-C (propagated); an RxQueue's last drop count is taken at the end."""
        source = bus if isinstance(bus, RxQueue) else BusReader(bus)
        end = time.monotonic() + duration_s if duration_s > 0 else float("inf")
        try:
            while not should_stop():
                left = end - time.monotonic()
                if left <= 0:
                    break
                for frame in source.read(min(0.1, left)):
                    self.handle_frame(frame)
        finally:
            if isinstance(source, RxQueue):
                self.kernel_dropped(source.kernel_drops())
        return self.counts


def _frame_of(msg: Any) -> RxFrame:
    return RxFrame(
        msg.timestamp,
        msg.arbitration_id,
        bytes(msg.data),
        bool(msg.is_extended_id),
        bool(msg.is_remote_frame) or bool(msg.is_error_frame),
        0,
    )


class BusReader:
    """A python-can bus read as an ``RxQueue`` is (one frame a call; no drop count)."""

    def __init__(self, bus: Any) -> None:
        self.bus = bus

    def read(self, timeout: float) -> list[RxFrame]:
        msg = self.bus.recv(timeout)
        return [] if msg is None else [_frame_of(msg)]
