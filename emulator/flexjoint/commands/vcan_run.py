"""``flexjoint vcan-run``: a command with a vcan0 (native, or in a User-Mode Linux guest). Its own options
are parsed by ``host.vcan_run`` (which ``tools/vcan-run`` runs without this package's CLI)."""

from __future__ import annotations

import argparse

from flexjoint.commands.common import Subparsers


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "vcan-run", add_help=False, help="run a command with a vcan0 (native or in a UML guest; flexjoint vcan-run --help)"
    )
    p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    p.set_defaults(run=run, takes_any=True)


def run(args: argparse.Namespace) -> int:
    from flexjoint.host import vcan_run

    return vcan_run.main(args.argv[1:])
