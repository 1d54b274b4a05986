"""The ``flexjoint`` command line. ``flexjoint --help`` and ``flexjoint COMMAND --help`` explain every flag."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from . import core
from .scenario import ScenarioError, builtin_names, load

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def _scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help=f"built-in scenario ({', '.join(builtin_names())}) or a path to a .toml file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE",
                   help="override one setting, e.g. --set controller.c1=40 --set plant.J1=0.005 "
                        "(repeatable; `flexjoint params` lists the drive's settings)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (it shows only on a terminal anyway)")


def _print_summary(summary: dict[str, object]) -> None:
    rows = [
        ("scenario", summary["scenario"]),
        ("verdict", summary["verdict"]),
        ("RMS error [rad]", f"{summary['rms_error_rad']:.5f}  over t in {summary['window_s']} s"),
        ("max error [rad]", f"{summary['max_error_rad']:.5f}"),
        ("max |u| [V]", f"{summary['max_abs_voltage_v']:.3f}  (in window: {summary['max_abs_voltage_in_window_v']:.3f})"),
        ("saturated", f"{100 * float(summary['saturated_fraction']):.2f} % of periods (last at {summary['last_saturated_s']:.3f} s)"),  # type: ignore[arg-type]
        ("tracking needs", f"{summary['tracking_needs']['peak_voltage_v']:.3g} V peak on the true arm"),  # type: ignore[index]
        ("bounded", summary["bounded"]),
        ("theta norms", ", ".join(f"{k} {v:.4g}" for k, v in summary["theta_norms"].items())),  # type: ignore[union-attr]
        ("speed", f"{summary['realtime_factor']:.1f}x real time ({summary['wall_time_s']:.2f} s wall)"),
    ]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"  {key:<{width}}  {value}")


def cmd_sim(args: argparse.Namespace) -> int:
    from . import outputs, sim

    scenario = load(args.scenario, args.overrides)
    out = Path(args.out) if args.out else Path("out") / scenario.name
    result = sim.run(scenario, progress=False if args.no_progress else None)
    outputs.write_run(out, scenario, result.series, result.summary)
    _print_summary(result.summary)
    print(f"  wrote {out}/summary.json, timeseries.npz, scenario.toml and figures")
    return EXIT_OK if result.summary["bounded"] else EXIT_FAILED


def cmd_compare(args: argparse.Namespace) -> int:
    from . import compare

    results = compare.run(args.scenario, args.overrides, progress=False if args.no_progress else None)
    out = Path(args.out) if args.out else Path("out") / f"compare-{Path(args.scenario).stem}"
    compare.write(out, args.scenario, results)
    print(compare.table(results))
    print(f"wrote {out}/compare.md, compare.json, compare.png")
    return EXIT_OK


def cmd_params(args: argparse.Namespace) -> int:
    scenario = load(args.scenario, args.overrides) if args.scenario else None
    for name, info in core.params().items():
        value = f" = {scenario[name]}" if scenario else ""
        print(f"{info.index:3d}  {name}{value}\n       {info.doc}; {info.describe_range()}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="flexjoint", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("sim", help="closed loop in process: the C core against the plant model, in lockstep",
                       description="Runs SCENARIO with the C core (libflexjoint_core.so) against the plant model "
                                   "and writes summary.json, timeseries.npz, scenario.toml and the paper's figures.")
    _scenario_args(p)
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/SCENARIO); replaced as a whole")
    p.set_defaults(func=cmd_sim)

    p = sub.add_parser("compare", help="the paper's law vs. no saturation compensation, FLS off and a cascaded PID",
                       description="Runs SCENARIO four times (the paper's law; lambda off; FLS off; the cascaded PID "
                                   "baseline) and writes a table (compare.md, compare.json) and a figure (compare.png).")
    _scenario_args(p)
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/compare-SCENARIO)")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("params", help="list the drive's parameters (index, range, meaning)",
                       description="Lists the C core's parameter table: the index used on CAN, the name used by --set, "
                                   "the valid range; with --scenario, the values that scenario gives them.")
    p.add_argument("--scenario", help="also show this scenario's values")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE",
                   help="override a setting of --scenario")
    p.set_defaults(func=cmd_params)

    # Listed for --help; main() hands its arguments to flexjoint.busload unparsed.
    sub.add_parser("busload", help="worst-case CAN bus load of the frame set (flexjoint busload --help)", add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["busload"]:
        from . import busload

        return busload.main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (ScenarioError, core.CoreError) as err:
        print(f"flexjoint: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("flexjoint: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
