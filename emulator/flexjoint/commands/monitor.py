"""``flexjoint monitor``: a live terminal view of a running loop over LCM."""

from __future__ import annotations

import argparse
import sys
import time

from flexjoint.commands.common import EXIT_OK, Subparsers
from flexjoint.lcm.types import DEFAULT_URL


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "monitor",
        help="live terminal view of a running loop over LCM",
        description="Subscribes to FJ_TICK and FJ_HEARTBEAT and shows time, tracking error, voltage, "
        "drive state and lost ticks (from gaps in the tick counter).",
    )
    p.add_argument("--url", default=DEFAULT_URL, help="LCM URL (default: udpm on loopback, ttl 0)")
    p.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (default: until Ctrl-C)")
    p.add_argument("--count", type=int, default=0, help="stop after this many ticks")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from flexjoint.lcm.monitor import Monitor

    mon = Monitor(args.url)
    end = time.monotonic() + args.duration if args.duration else float("inf")
    tty = sys.stdout.isatty()
    last_print = 0.0
    while time.monotonic() < end and (not args.count or mon.received < args.count):
        mon.spin(0.1)
        if time.monotonic() - last_print >= 0.2:
            print(("\r" if tty else "") + mon.line(), end="" if tty else "\n", flush=True)
            last_print = time.monotonic()
    print(("\n" if tty else "") + f"received {mon.received} ticks, lost {mon.lost}")
    return EXIT_OK
