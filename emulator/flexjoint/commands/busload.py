"""``flexjoint busload``: the worst-case CAN bus load of the frame set at a control rate."""

from __future__ import annotations

import argparse
import json
import sys

from flexjoint.can import busload, fdload, protocol
from flexjoint.commands.common import Subparsers


def add_parser(sub: Subparsers) -> None:
    ap = sub.add_parser(
        "busload",
        help="worst-case CAN bus load of the frame set",
        description="Worst-case CAN bus load of the flexjoint frames (protocol/flexjoint.dbc) "
        "at a given control rate: a table of every frame and the total. By default the frames as a "
        "drive with a key sends them (docs/authentication.md): each secured frame (its payload and "
        "the 4-byte SecOC trailer) a 12-byte CAN FD frame with bit-rate switching, Telemetry classic; "
        "--insecure: the classic 8-byte frames of a drive without a key.",
        epilog="Classic frame bits, 11-bit ID, n data bytes, with the 3-bit intermission: worst case "
        "47 + 8n + floor((34 + 8n - 1)/4) (135 for n = 8); without stuffing 47 + 8n. CAN FD: "
        "flexjoint.can.fdload (ISO 11898-1:2015, worst-case stuffing), the data phase at --data-bitrate.",
    )
    ap.add_argument(
        "--insecure",
        action="store_true",
        help="the classic 8-byte frames of a drive without a key (fj-drive --insecure), no CAN FD",
    )
    ap.add_argument(
        "--data-bitrate",
        type=int,
        default=fdload.DATA_BITRATE,
        metavar="BIT/S",
        help=f"CAN FD data-phase bit rate with BRS (default {fdload.DATA_BITRATE}: an assumption, as moteus "
        "uses; the bus's transceivers and controllers set it)",
    )
    ap.add_argument(
        "--rate-hz",
        type=float,
        default=1000.0,
        help="control rate: Sensor, VoltageCmd (and Sync) are sent once per period (default 1000)",
    )
    ap.add_argument("--bitrate", type=int, default=busload.BITRATE_DEFAULT, help="bus bit rate in bit/s (default 1000000)")
    ap.add_argument(
        "--nodes",
        type=int,
        default=1,
        help="number of drives on the bus, each with its own plant emulator (nodes 1..N, default 1)",
    )
    ap.add_argument(
        "--telemetry",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="include the Telemetry frame (default: on; --no-telemetry drops it)",
    )
    ap.add_argument("--telemetry-divider", type=int, default=4, help="one Telemetry page every N control periods (default 4)")
    ap.add_argument(
        "--sync",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="include the lockstep Sync frame, once per period (default: on, the worst case; --no-sync for real-time runs)",
    )
    ap.add_argument("--heartbeat-hz", type=float, default=10.0, help="Heartbeat rate (default 10)")
    ap.add_argument("--aux-hz", type=float, default=100.0, help="SensorAux (bus voltage) rate (default 100)")
    ap.add_argument(
        "--event-hz",
        type=float,
        default=10.0,
        help="allowance for each sporadic frame: StateRequest, Reference, "
        "ParamRequest, ParamResponse (default 10 per second each; 0 drops them)",
    )
    ap.add_argument(
        "--stuffing",
        choices=("worst", "none"),
        default="worst",
        help="bit stuffing: worst case (default) or none (nominal frame length)",
    )
    ap.add_argument(
        "--limit",
        type=float,
        default=None,
        metavar="PERCENT",
        help="exit with status 1 if the total load exceeds PERCENT of the bit rate",
    )
    ap.add_argument("--json", action="store_true", help="print the report as JSON instead of a table")
    ap.add_argument("--dbc", default=None, help="DBC file (default: protocol/flexjoint.dbc, or $FLEXJOINT_DBC)")
    ap.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """``flexjoint busload``: print the table (or JSON); 0, or 1 over ``--limit``, 2 on bad use."""
    try:
        frames = busload.frame_set(
            args.rate_hz,
            telemetry=args.telemetry,
            telemetry_divider=args.telemetry_divider,
            sync=args.sync,
            heartbeat_hz=args.heartbeat_hz,
            aux_hz=args.aux_hz,
            event_hz=args.event_hz,
            nodes=args.nodes,
            codec=protocol.Codec(args.dbc),
        )
        if not args.insecure and args.stuffing != "worst":
            raise ValueError("--stuffing none is for the classic frames (--insecure): the CAN FD model is worst-case")
        if not args.insecure and args.data_bitrate <= 0:
            raise ValueError(f"--data-bitrate must be > 0 (got {args.data_bitrate})")
        rep = busload.bus_load(frames, args.bitrate, args.stuffing)
        fd = None if args.insecure else fdload.fd_load(frames, args.bitrate, args.data_bitrate)
    except (ValueError, OSError) as e:
        print(f"flexjoint busload: error: {e}", file=sys.stderr)
        return 2
    if fd is not None:
        return _print_fd(args, fd)
    over = args.limit is not None and 100.0 * rep.load > args.limit
    if args.json:
        print(json.dumps({**rep.as_dict(), "limit_percent": args.limit, "over_limit": over}, indent=1))
    else:
        header = (
            f"flexjoint bus load: {args.nodes} node(s), control {args.rate_hz:g} Hz, "
            f"{args.bitrate} bit/s, {args.stuffing}-case bit stuffing, telemetry "
            f"{'1/' + str(args.telemetry_divider) if args.telemetry else 'off'}, "
            f"sync {'on' if args.sync else 'off'}"
        )
        print(busload.table(rep, header))
        if args.limit is not None:
            print(f"limit {args.limit:g} %: {'EXCEEDED' if over else 'ok'}")
    return 1 if over else 0


def _print_fd(args: argparse.Namespace, rep: fdload.FdLoad) -> int:
    """The authenticated frame set's table (or JSON); 0, or 1 over ``--limit``."""
    over = args.limit is not None and 100.0 * rep.load > args.limit
    if args.json:
        body = {
            "nominal_bitrate": rep.nominal_bitrate,
            "data_bitrate": rep.data_bitrate,
            "frames": [vars(f) for f in rep.frames],
            "load": rep.load,
            "load_percent": 100.0 * rep.load,
        }
        print(json.dumps({**body, "limit_percent": args.limit, "over_limit": over}, indent=1))
    else:
        print(
            f"flexjoint bus load: {args.nodes} node(s), control {args.rate_hz:g} Hz, telemetry "
            f"{'1/' + str(args.telemetry_divider) if args.telemetry else 'off'}, sync {'on' if args.sync else 'off'}, "
            "with authentication"
        )
        print(fdload.table(rep))
        if args.limit is not None:
            print(f"limit {args.limit:g} %: {'EXCEEDED' if over else 'ok'}")
    return 1 if over else 0
