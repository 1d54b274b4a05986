"""``flexjoint bench``: the firmware's budget on Cortex-M4F (QEMU) and on the host."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from flexjoint.commands.common import Subparsers
from flexjoint.host import bench


def add_parser(sub: Subparsers) -> None:
    ap = sub.add_parser(
        "bench",
        help="flash, RAM and instructions per step on Cortex-M4F (QEMU), host ns and callgrind per step, ARM vs host results",
        description="Builds the Cortex-M4F firmware (preset cortex-m4f) and the host benchmark (preset release), "
        "runs firmware/ports/qemu-mps2/bench.c under QEMU and on the host, and prints flash, RAM, "
        "instructions per step, host time per step and the ARM-vs-host comparison, each with the "
        "command that produced it.",
        epilog="Needs arm-none-eabi-gcc, picolibc, qemu-system-arm, cmake, ninja, a host C compiler; valgrind "
        "for the callgrind figures.",
    )
    ap.add_argument(
        "--steps",
        type=int,
        default=bench.DEFAULT_STEPS,
        help=f"controller steps per run (default {bench.DEFAULT_STEPS}, 5 s of the lab scenario)",
    )
    ap.add_argument("--no-build", action="store_true", help="use the existing builds instead of building first")
    ap.add_argument("--json", metavar="FILE", help="also write every figure to FILE as JSON")
    ap.add_argument("--quiet", action="store_true", help="do not echo the commands while they run")
    ap.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """``flexjoint bench``: 0 when every bound holds, 1 when one fails, 2 on bad use or when a tool or build fails."""
    if args.steps < 1:
        print(f"flexjoint bench: error: --steps must be at least 1 (got {args.steps})", file=sys.stderr)
        return 2
    if args.json and not Path(args.json).resolve().parent.is_dir():
        print(f"flexjoint bench: error: --json {args.json}: its folder does not exist", file=sys.stderr)
        return 2
    try:
        fig = bench.measure(
            steps=args.steps,
            build=not args.no_build,
            log=(lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True)),
        )
    except bench.BenchError as err:
        print(f"flexjoint bench: {err}", file=sys.stderr)
        return 2
    print(bench.report(fig))
    if args.json:
        Path(args.json).write_text(json.dumps(fig, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0 if all(v["ok"] for v in fig["verdicts"]) else 1
