"""``flexjoint decode LOG``: every frame of a CAN log decoded with the DBC and checked as the drive
checks it (E2E status, rejection reason), one line or one JSON object per frame, then the counts."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from flexjoint.can import auth, logdecode
from flexjoint.can import protocol as proto
from flexjoint.commands.common import EXIT_OK, EXIT_USAGE, Subparsers
from flexjoint.lcm.bridge import DEFAULT_MAX_DELTA


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "decode",
        help="decode a CAN log (candump -L, .asc, .blf; - for stdin) with the DBC and the E2E checks",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Reads a CAN log with python-can (candump -L .log, Vector .asc, .blf, or candump -L lines\n"
        "on stdin: candump -L vcan0 | flexjoint decode -) and runs each frame through the protocol's\n"
        "receive pipeline, the one of the drive and the bridge: its E2E status (INITIAL, OK,\n"
        "OK_SOME_LOST, REPEATED, WRONG_SEQUENCE, WRONG_CRC; alive counters per message and node),\n"
        "whether it is rejected and why, and its DBC signals. A frame of no flexjoint message is UNKNOWN.\n"
        "With --key, also each secured frame's authentication (MAC and freshness, as the receivers check them).\n"
        "One line per frame: the log's line, time, ID, message, E2E status, signals; the last line\n"
        "counts frames by status and rejections by reason.",
        epilog="A line that is not a frame is named on stderr (LOG line N: ...); a candump log is read on,\n"
        "an .asc or .blf log stops there. Exit status: 0 every line read; 2 a log or DBC that does not\n"
        "open, bad arguments, or a line that is not a frame.",
    )
    p.add_argument("log", help="the log (.log candump -L, .asc, .blf, ...), or - for candump -L lines on stdin")
    p.add_argument("--json", action="store_true", help="one JSON object per frame, and one for the counts")
    p.add_argument("--dbc", metavar="PATH", help="the DBC (default: $FLEXJOINT_DBC, else protocol/flexjoint.dbc)")
    p.add_argument(
        "--max-delta",
        type=int,
        default=DEFAULT_MAX_DELTA,
        metavar="N",
        help=f"largest alive-counter jump accepted as OK_SOME_LOST (1..15, default {DEFAULT_MAX_DELTA}, as the bridge)",
    )
    p.add_argument("--rejected", action="store_true", help="print only the frames that are rejected (the counts cover all)")
    p.add_argument(
        "--key",
        metavar="FILE",
        help="the drive's key (16 bytes, mode 0600, as fj-drive --key): also check each secured frame's MAC and "
        "freshness (auth OK, BAD_MAC, STALE, NOT_SYNCED, BAD_CHALLENGE); without it they are NOT_CHECKED",
    )
    p.set_defaults(run=run)


def _fail(message: str) -> int:
    print(f"flexjoint: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.max_delta <= proto.E2EReceiver.MAX_DELTA_LIMIT:
        return _fail(f"--max-delta must be 1..15 (got {args.max_delta})")
    try:
        codec = proto.Codec(Path(args.dbc) if args.dbc else None)
    except (OSError, ValueError) as err:  # missing file, not our DBC, cantools parse errors
        return _fail(f"DBC: {err}")
    key = None
    if args.key is not None:
        try:
            key = auth.read_key(args.key)
        except auth.KeyFileError as err:
            return _fail(str(err))
    decoder = logdecode.Decoder(codec, args.max_delta, key)
    corrupt = 0
    try:
        for item in logdecode.log_frames(args.log, sys.stdin):
            if isinstance(item, logdecode.LogLineError):
                corrupt += 1
                print(f"flexjoint decode: error: {item}", file=sys.stderr, flush=True)
                continue
            decoded = decoder.decode(item)
            if args.rejected and decoded.result == "OK":
                continue
            print(json.dumps(decoded.as_dict()) if args.json else decoded.text())
    except logdecode.LogError as err:
        return _fail(str(err))
    if args.json:
        print(json.dumps({"summary": {**decoder.summary(), "corrupt_lines": corrupt}}))
    else:
        print(decoder.summary_line(corrupt))
    return EXIT_USAGE if corrupt else EXIT_OK
