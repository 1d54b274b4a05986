"""``flexjoint lcm-spy``: lcm-spy with the flexjoint types on its classpath.

It starts the JVM the way LCM's own ``lcm-spy`` launcher script does (the ``bin/lcm-spy`` of the
``lcm`` package): ``lcm.jar``, then ``jchart2d-3.2.2.jar`` (beside lcm.jar, else in
``/usr/share/java``) and the two jars jchart2d needs from the same folder, ``xmlgraphics-commons``
and ``jide-oss`` (without them lcm-spy's charts fail with NoClassDefFoundError), the user's
``CLASSPATH``, IPv4 sockets (udpm), ``LCM_JVM_OPT`` or its default heap; and, last, the jar of our
types.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from flexjoint.commands.common import EXIT_FAILED, EXIT_OK, Subparsers
from flexjoint.lcm.types import DEFAULT_URL

CHART_JAR = "jchart2d-3.2.2.jar"
CHART_DEPENDENCIES = ("xmlgraphics-commons-1.3.1.jar", "jide-oss-2.9.7.jar")  # beside jchart2d (LCM's launcher)
SYSTEM_JARS = Path("/usr/share/java")
DEFAULT_JVM_OPT = "-Xmx128m -Xms64m"  # LCM's launcher, when LCM_JVM_OPT is not set


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "lcm-spy",
        help="lcm-spy with the flexjoint types decoded (builds their jar once)",
        description="Builds the Java jar of protocol/lcm/flexjoint.lcm (lcm-gen -j, javac) and starts "
        "lcm-spy as LCM's own launcher does (lcm.jar, jchart2d and its jars for the charts), with our "
        "types on the classpath. LCM_JVM_OPT and CLASSPATH are honoured as by that launcher.",
    )
    p.add_argument("--url", default=DEFAULT_URL, help="LCM URL (default: udpm on loopback, ttl 0)")
    p.add_argument("--print-classpath", action="store_true", help="only build the jar and print the classpath")
    p.set_defaults(run=run)


def spy_jars(lcm_jar: Path) -> list[Path]:
    """The jars lcm-spy needs, found as LCM's launcher finds them (``FileNotFoundError`` naming the
    first one missing)."""
    chart_dir = next((d for d in (lcm_jar.parent, SYSTEM_JARS) if (d / CHART_JAR).is_file()), None)
    if chart_dir is None:
        raise FileNotFoundError(f"{CHART_JAR} not found beside {lcm_jar} nor in {SYSTEM_JARS} (pip install lcm ships it)")
    jars = [lcm_jar, chart_dir / CHART_JAR, *(chart_dir / name for name in CHART_DEPENDENCIES)]
    for jar in jars:
        if not jar.is_file():
            raise FileNotFoundError(f"{jar.name} not found in {jar.parent} (lcm-spy's charts need it)")
    return jars


def classpath(types_jar: Path, lcm_jar: Path) -> str:
    """lcm-spy's jars, the user's ``CLASSPATH`` if set, then ``types_jar``."""
    parts = [str(j) for j in spy_jars(lcm_jar)]
    if os.environ.get("CLASSPATH"):
        parts.append(os.environ["CLASSPATH"])
    return os.pathsep.join([*parts, str(types_jar)])


def java_command(cp: str, url: str) -> list[str]:
    """The JVM command of LCM's launcher, with ``cp`` and ``--lcm-url``."""
    jvm_opt = shlex.split(os.environ.get("LCM_JVM_OPT") or DEFAULT_JVM_OPT)
    return ["java", "-server", "-Djava.net.preferIPv4Stack=true", *jvm_opt, "-ea", "-cp", cp, "lcm.spy.Spy", f"--lcm-url={url}"]


def run(args: argparse.Namespace) -> int:
    from flexjoint.lcm.types import check_url, java_types_jar, lcm_jar

    check_url(args.url)  # before the jar is built
    try:
        cp = classpath(java_types_jar(), lcm_jar())
    except FileNotFoundError as err:
        print(f"flexjoint lcm-spy: error: {err}", file=sys.stderr)
        return EXIT_FAILED
    if args.print_classpath:
        print(cp)
        return EXIT_OK
    command = java_command(cp, args.url)
    os.execvp(command[0], command)
    return EXIT_FAILED  # not reached
