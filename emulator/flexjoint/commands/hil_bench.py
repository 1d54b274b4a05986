"""``flexjoint hil-bench``: the timing bars over vcan beside the platform's floor."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flexjoint.commands.common import EXIT_USAGE, Subparsers
from flexjoint.host import hilbench, vcan_run
from flexjoint.runs import outputs


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "hil-bench",
        help="the timing bars over vcan (lockstep speed, real-time RMS, latency; lateness as a ratio to the platform's floor)",
        description="The timing bars of issues 4, 5 and 17, measured over vcan, with the platform's floor "
        "(emulator/flexjoint/host/hilbench.py says how).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Exit code: 0 every bar met, 3 some bar not met, 2 bad arguments or no bus.",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=20.0,
        metavar="S",
        help="seconds of the lab scenario per run (default 20, as the issues ask)",
    )
    p.add_argument(
        "--out",
        default="out/hil-bench",
        help="output folder (default out/hil-bench); written in place, if new, empty or written by flexjoint",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if not 1.0 <= args.duration <= 600.0:
        print("flexjoint hil-bench: error: --duration must be in [1, 600] s", file=sys.stderr)
        return EXIT_USAGE
    try:
        outputs.check_out_dir(Path(args.out))
    except outputs.OutputError as err:
        print(f"flexjoint hil-bench: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    elsewhere = vcan_run.bus_or_guest("vcan0", args.argv, timeout_s=300.0 + 8.0 * args.duration, no_bus_status=EXIT_USAGE)
    if elsewhere is not None:
        return elsewhere
    out = outputs.claim_dir(Path(args.out))  # written in place (bench.json, bench.md, a run folder per mode)
    result = hilbench.measure(args.duration, out, progress=not args.no_progress)
    outputs.write_json(out / "bench.json", result)
    text = hilbench.table(result)
    (out / "bench.md").write_text(text)
    print(text, end="")
    print(f"wrote {out}/bench.json, bench.md and the two run folders")
    return 0 if all(met for *_, met in hilbench.verdicts(result)) else hilbench.BAR_NOT_MET
