"""``flexjoint lcm-spy``: lcm-spy with the flexjoint types on its classpath."""

from __future__ import annotations

import argparse
import os

from flexjoint.commands.common import EXIT_FAILED, EXIT_OK, Subparsers
from flexjoint.lcm.types import DEFAULT_URL


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "lcm-spy",
        help="lcm-spy with the flexjoint types decoded (builds their jar once)",
        description="Builds the Java jar of protocol/lcm/flexjoint.lcm (lcm-gen -j, javac) and starts "
        "lcm-spy with it on the classpath.",
    )
    p.add_argument("--url", default=DEFAULT_URL, help="LCM URL (default: udpm on loopback, ttl 0)")
    p.add_argument("--print-classpath", action="store_true", help="only build the jar and print the classpath")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from flexjoint.lcm.types import check_url, java_types_jar, lcm_jar

    check_url(args.url)  # before the jar is built
    classpath = f"{lcm_jar()}{os.pathsep}{java_types_jar()}"
    if args.print_classpath:
        print(classpath)
        return EXIT_OK
    os.execvp("java", ["java", "-cp", classpath, "lcm.spy.Spy", f"--lcm-url={args.url}"])
    return EXIT_FAILED  # not reached
