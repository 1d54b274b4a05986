"""``flexjoint report``: the summary and figures of a run from its LCM log alone."""

from __future__ import annotations

import argparse
from pathlib import Path

from flexjoint.commands.common import Subparsers, print_summary


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "report",
        help="the summary and figures of a run from its LCM log alone",
        description="Reads an LCM event log (a run's run.lcm, or one recorded by lcm-logger) and computes "
        "the summary.json fields and the paper's figures from it, and checks the log: truncation, corrupt "
        "or undecodable events, implausible and missing ticks (log_integrity). Exit status: 0 an intact log "
        "of a complete run, 1 a damaged log or missing ticks (the summary says what was found), "
        "2 a log that cannot be read (docs/outputs.md).",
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
    print(f"  log integrity: {summary['log_integrity']['text']}")
    return report.exit_status(summary)
