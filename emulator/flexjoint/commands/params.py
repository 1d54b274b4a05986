"""``flexjoint params``: the drive's parameter table (index on CAN, name for --set, range, meaning)."""

from __future__ import annotations

import argparse

from flexjoint import core
from flexjoint.commands.common import EXIT_OK, Subparsers
from flexjoint.runs.scenario import load


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "params",
        help="list the drive's parameters (index, range, meaning)",
        description="Lists the C core's parameter table: the index used on CAN, the name used by --set, "
        "the valid range; with --scenario, the values that scenario gives them.",
    )
    p.add_argument("--scenario", help="also show this scenario's values")
    p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE", help="override a setting of --scenario"
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    scenario = load(args.scenario, args.overrides) if args.scenario else None
    for name, info in core.params().items():
        value = f" = {scenario[name]}" if scenario else ""
        print(f"{info.index:3d}  {name}{value}\n       {info.doc}; {info.describe_range()}")
    return EXIT_OK
