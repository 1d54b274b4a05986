"""``flexjoint bridge``: CAN -> LCM, every frame of a bus raw and decoded, heartbeats and drive faults."""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import Any

from flexjoint.can import protocol as proto
from flexjoint.can.rxqueue import RxQueue
from flexjoint.commands.common import EXIT_FAILED, EXIT_OK, EXIT_USAGE, Subparsers
from flexjoint.lcm import bridge
from flexjoint.lcm import types as lcm_types
from flexjoint.lcm.types import DEFAULT_URL


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "bridge",
        help="CAN -> LCM: every frame of a bus raw and decoded with the DBC, heartbeats and drive faults",
        formatter_class=argparse.RawDescriptionHelpFormatter,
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
        "On socketcan, frames the kernel dropped because the bridge fell behind count as dropped (its\n"
        "socket's SO_RXQ_OVFL), never as protocol faults: the alive counters start again after them.\n"
        "On exit (Ctrl-C, SIGTERM, --duration) it prints frames, decoded, rejected by reason, e2e lost,\n"
        "dropped and published by channel. Exit status: 0 after a stop; 1 the bus cannot be opened; 2 bad arguments,\n"
        "DBC or LCM URL. On a kernel without SocketCAN: flexjoint vcan-run -- flexjoint bridge ...",
    )
    p.add_argument("--can", default="vcan0", metavar="IFACE", help="CAN channel to read (default vcan0)")
    p.add_argument(
        "--interface",
        default="socketcan",
        metavar="NAME",
        help="python-can interface (default socketcan; e.g. virtual, slcan, pcan)",
    )
    p.add_argument(
        "--lcm",
        default=DEFAULT_URL,
        metavar="URL",
        help=f"LCM URL to publish on (default {DEFAULT_URL}: multicast kept on this host; memq:// or file:// need no network)",
    )
    p.add_argument("--dbc", metavar="PATH", help="the DBC (default: $FLEXJOINT_DBC, else protocol/flexjoint.dbc)")
    p.add_argument(
        "--duration", type=float, default=0.0, metavar="S", help="stop after S seconds (default 0: until Ctrl-C or SIGTERM)"
    )
    p.add_argument(
        "--max-delta",
        type=int,
        default=bridge.DEFAULT_MAX_DELTA,
        metavar="N",
        help=f"largest alive-counter jump accepted as some frames lost (1..15, default {bridge.DEFAULT_MAX_DELTA})",
    )
    p.add_argument("--json", action="store_true", help="print the counts as one JSON line instead of a table")
    p.set_defaults(run=run)


def _open(args: argparse.Namespace) -> tuple[bridge.Bridge, Any] | bridge.OpenError:
    """(bridge, bus), or why something cannot be opened."""
    import can

    try:
        codec = proto.Codec(Path(args.dbc) if args.dbc else None)
    except (OSError, ValueError) as err:  # missing file, not our DBC, cantools parse errors
        return bridge.OpenError(EXIT_USAGE, f"DBC: {err}")
    try:
        lcm_types.check_url(args.lcm)
    except lcm_types.LcmUrlError as err:
        return bridge.OpenError(EXIT_USAGE, str(err))
    try:  # the bus first: nothing joins a network when there is no bus to bridge
        if args.interface == "socketcan":  # a raw socket that reports the kernel's drops (lcm/bridge.py)
            bus: Any = RxQueue(args.can)
        else:
            bus = can.Bus(interface=args.interface, channel=args.can)
    except (can.CanError, OSError, ValueError, ImportError) as err:
        return bridge.OpenError(EXIT_FAILED, f"cannot open CAN {args.can} ({args.interface}): {err}")
    try:
        lc = lcm_types.open_lcm(args.lcm)
    except lcm_types.LcmUrlError as err:
        bus.shutdown()
        return bridge.OpenError(EXIT_USAGE, str(err))
    return bridge.Bridge(lc, codec, args.max_delta), bus


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.max_delta <= proto.E2EReceiver.MAX_DELTA_LIMIT:
        print(f"flexjoint bridge: error: --max-delta must be 1..15 (got {args.max_delta})", file=sys.stderr)
        return EXIT_USAGE
    opened = _open(args)
    if isinstance(opened, bridge.OpenError):
        print(f"flexjoint bridge: error: {opened.message}", file=sys.stderr)
        return opened.status
    node, bus = opened
    stopping = False

    def on_sigterm(_signum: int, _frame: FrameType | None) -> None:
        nonlocal stopping
        stopping = True

    previous = signal.signal(signal.SIGTERM, on_sigterm)
    try:  # from here on, Ctrl-C and SIGTERM end in the counts
        print(
            f"flexjoint bridge: {args.can} ({args.interface}) -> {args.lcm}, DBC {node.codec.dbc_path}",
            file=sys.stderr,
            flush=True,
        )
        node.run(bus, args.duration, lambda: stopping)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        bus.shutdown()
    if args.json:
        print(json.dumps(node.counts.as_dict()), flush=True)
    else:
        print("\n".join(["flexjoint bridge: stopped", *node.counts.lines()]), flush=True)
    return EXIT_OK
