"""The ``flexjoint`` command line. ``flexjoint --help`` and ``flexjoint COMMAND --help`` explain every flag."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.metadata
import os
import sys
from collections.abc import Sequence

from flexjoint import core
from flexjoint.commands import COMMANDS
from flexjoint.commands.common import EXIT_USAGE
from flexjoint.lcm.log import LogError
from flexjoint.lcm.types import LcmMissingError, LcmUrlError
from flexjoint.runs.campaign import CampaignError
from flexjoint.runs.emulator import EmulatorError
from flexjoint.runs.outputs import OutputError, record_command
from flexjoint.runs.scenario import ScenarioError

ERRORS = (ScenarioError, core.CoreError, EmulatorError, CampaignError, OutputError, LogError, LcmUrlError, LcmMissingError)
"""What a command reports as ``flexjoint: error: ...`` with exit status 2 (bad input, a missing tool, an
output folder that is not ours to replace, a log that does not read, an LCM URL that does not open, a
part of LCM that is not installed)."""


def package_version() -> str:
    """The installed package's version (pyproject.toml), or "unknown" outside an installation."""
    try:
        return importlib.metadata.version("flexjoint")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flexjoint", description="The flexjoint command line: flexjoint COMMAND --help explains every flag of a command."
    )
    parser.add_argument("--version", action="version", version=f"flexjoint {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"flexjoint.commands.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and not getattr(args, "takes_any", False):  # in the words of the command's own parser
        subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        subparsers.choices[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    record_command(argv)  # named in the marker of every folder the command writes
    args.argv = argv  # a command that reruns itself elsewhere (hil in a UML guest) needs them as given
    try:
        return int(args.run(args))
    except ERRORS as err:
        print(f"flexjoint: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("flexjoint: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # flexjoint ... | head: the reader left; say nothing more
        with contextlib.suppress(OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
