"""``flexjoint report``: the summary and figures of a run from its LCM log alone."""

from __future__ import annotations

import argparse
from pathlib import Path

from flexjoint.commands.common import EXIT_OK, Subparsers, print_summary


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "report",
        help="the summary and figures of a run from its LCM log alone",
        description="Reads an LCM event log (a run's run.lcm, or one recorded by lcm-logger) and computes "
        "the summary.json fields and the paper's figures from it.",
    )
    p.add_argument("log", help="LCM event log")
    p.add_argument("--out", metavar="DIR", help="write summary.json and figures there (default: print only)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from flexjoint.runs import outputs, report

    out = outputs.check_out_dir(Path(args.out)) if args.out else None  # before the log is read
    summary = report.from_log(Path(args.log), out)
    print_summary(summary)
    print(f"  log: {summary['log_messages']}, missing ticks {summary['missing_ticks']}")
    return EXIT_OK
