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

import argparse
import json
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, NamedTuple

from flexjoint.lcm import log as lcmlog
from flexjoint.can import protocol as proto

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
        return {"frames": self.frames, "decoded": self.decoded, "rejected": sum(self.rejected.values()),
                "rejected_by_reason": dict(sorted(self.rejected.items())), "e2e_lost": self.e2e_lost,
                "published": sum(self.published.values()), "published_by_channel": dict(sorted(self.published.items()))}

    def lines(self) -> list[str]:
        reasons = ", ".join(f"{k} {v}" for k, v in sorted(self.rejected.items()))
        signals = sum(n for ch, n in self.published.items() if ch.startswith(lcmlog.CH_SIGNALS_PREFIX))
        channels = {ch: n for ch, n in self.published.items() if not ch.startswith(lcmlog.CH_SIGNALS_PREFIX)}
        if signals:
            channels[lcmlog.CH_SIGNALS_PREFIX + "*"] = signals
        return [f"  frames      {self.frames}",
                f"  decoded     {self.decoded}",
                f"  rejected    {sum(self.rejected.values())}" + (f"  ({reasons})" if reasons else ""),
                f"  e2e lost    {self.e2e_lost}  (frames missing by the alive counters)",
                f"  published   {sum(self.published.values())}  ("
                + (", ".join(f"{k} {v}" for k, v in sorted(channels.items())) or "none") + ")"]


class Bridge:
    """Decodes frames (:meth:`handle`) and publishes them on an ``lcm.LCM``; counts everything."""

    def __init__(self, lc: Any, codec: proto.Codec | None = None, max_delta: int = DEFAULT_MAX_DELTA) -> None:
        self.lc = lc
        self.codec = codec if codec is not None else proto.Codec()
        self.max_delta = max_delta
        self.counts = BridgeCounts()
        self._receivers: dict[int, proto.Receiver] = {}
        self._faults = lcmlog.DriveFaultWatch()
        self.T = lcmlog.types()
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
        utime = lcmlog.utime_of(msg.timestamp or time.time())
        data = bytes(msg.data)
        cmd = msg.arbitration_id & proto.CMD_MASK
        tx = not self._from_drive.get(cmd, False)  # unknown commands: not the drive's
        self.counts.frames += 1
        self._publish(lcmlog.CH_CAN, lcmlog.can_frame_message(utime, msg.arbitration_id, data, tx))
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
        self._publish(lcmlog.CH_SIGNALS_PREFIX + frame.name, s)
        if frame.cmd == proto.Cmd.HEARTBEAT:
            h = lcmlog.heartbeat_message(utime, frame.signals)
            self._publish(lcmlog.CH_HEARTBEAT, h)
            change = self._faults.update(utime, frame.node, h.errors)
            if change is not None:
                self._publish(lcmlog.CH_FAULT, change)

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


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="flexjoint bridge", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Reads every frame on a CAN bus (python-can), decodes it with the DBC (cantools) and publishes\n"
                    "it on LCM; it never sends on the bus. Channels:\n"
                    "  FJ_CAN               every frame, raw (can_frame_t)\n"
                    "  FJ_SIGNALS_<message> its DBC signals (can_signals_t), e.g. FJ_SIGNALS_VoltageCmd, when the frame\n"
                    "                       passed the protocol's checks and E2E (CRC, alive counter)\n"
                    "  FJ_HEARTBEAT         the drive's Heartbeat, decoded (heartbeat_t)\n"
                    "  FJ_FAULT             a change of the drive's latched fault bits (fault_t)\n"
                    "Types: protocol/lcm/flexjoint.lcm (flexjoint lcm-spy shows them decoded).",
        epilog="Frames that are rejected are published raw only and counted by reason:\n"
               "  ID (not an 11-bit data frame), NODE (node 0), CMD (unknown command), DLC (not 8 bytes),\n"
               "  RANGE (a value out of its DBC range), RESERVED (unused bits set); E2E: WRONG_CRC, REPEATED,\n"
               "  WRONG_SEQUENCE (counter jump above --max-delta). Smaller jumps count as e2e lost.\n"
               "On exit (Ctrl-C, SIGTERM, --duration) it prints frames, decoded, rejected by reason and\n"
               "published by channel. Exit status: 0 after a stop; 1 the bus cannot be opened; 2 bad arguments,\n"
               "DBC or LCM URL. On a kernel without SocketCAN: flexjoint vcan-run -- flexjoint bridge ...")
    p.add_argument("--can", default="vcan0", metavar="IFACE", help="CAN channel to read (default vcan0)")
    p.add_argument("--interface", default="socketcan", metavar="NAME",
                   help="python-can interface (default socketcan; e.g. virtual, slcan, pcan)")
    p.add_argument("--lcm", default=lcmlog.DEFAULT_URL, metavar="URL",
                   help=f"LCM URL to publish on (default {lcmlog.DEFAULT_URL}: multicast kept on this host; "
                        "memq:// or file:// need no network)")
    p.add_argument("--dbc", metavar="PATH", help="the DBC (default: $FLEXJOINT_DBC, else protocol/flexjoint.dbc)")
    p.add_argument("--duration", type=float, default=0.0, metavar="S",
                   help="stop after S seconds (default 0: until Ctrl-C or SIGTERM)")
    p.add_argument("--max-delta", type=int, default=DEFAULT_MAX_DELTA, metavar="N",
                   help=f"largest alive-counter jump accepted as some frames lost (1..15, default {DEFAULT_MAX_DELTA})")
    p.add_argument("--json", action="store_true", help="print the counts as one JSON line instead of a table")
    return p


def _open(args: argparse.Namespace) -> tuple[Bridge, Any] | OpenError:
    """(bridge, bus), or why something cannot be opened."""
    import can
    import lcm

    try:
        codec = proto.Codec(Path(args.dbc) if args.dbc else None)
    except (OSError, ValueError) as err:  # missing file, not our DBC, cantools parse errors
        return OpenError(EXIT_USAGE, f"DBC: {err}")
    try:  # the bus first: nothing joins a network when there is no bus to bridge
        bus = can.Bus(interface=args.interface, channel=args.can)
    except (can.CanError, OSError, ValueError, ImportError) as err:
        return OpenError(EXIT_FAILED, f"cannot open CAN {args.can} ({args.interface}): {err}")
    try:
        lc = lcm.LCM(args.lcm)
    except (RuntimeError, OSError) as err:
        bus.shutdown()
        return OpenError(EXIT_USAGE, f"LCM URL {args.lcm}: {err}")
    return Bridge(lc, codec, args.max_delta), bus


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not 1 <= args.max_delta <= proto.E2EReceiver.MAX_DELTA_LIMIT:
        print(f"flexjoint bridge: error: --max-delta must be 1..15 (got {args.max_delta})", file=sys.stderr)
        return EXIT_USAGE
    opened = _open(args)
    if isinstance(opened, OpenError):
        print(f"flexjoint bridge: error: {opened.message}", file=sys.stderr)
        return opened.status
    bridge, bus = opened
    stopping = False

    def on_sigterm(_signum: int, _frame: FrameType | None) -> None:
        nonlocal stopping
        stopping = True

    previous = signal.signal(signal.SIGTERM, on_sigterm)
    try:  # from here on, Ctrl-C and SIGTERM end in the counts
        print(f"flexjoint bridge: {args.can} ({args.interface}) -> {args.lcm}, DBC {bridge.codec.dbc_path}",
              file=sys.stderr, flush=True)
        bridge.run(bus, args.duration, lambda: stopping)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        bus.shutdown()
    if args.json:
        print(json.dumps(bridge.counts.as_dict()), flush=True)
    else:
        print("\n".join(["flexjoint bridge: stopped", *bridge.counts.lines()]), flush=True)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
