"""The ``flexjoint`` command line. ``flexjoint --help`` and ``flexjoint COMMAND --help`` explain every flag."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from flexjoint.runs import campaign
from flexjoint import core
from flexjoint.runs import tune
from flexjoint.runs.campaign import CampaignError
from flexjoint.runs.emulator import EmulatorError
from flexjoint.lcm.log import DEFAULT_BUNDLE_TICKS
from flexjoint.lcm.log import DEFAULT_URL as DEFAULT_LCM_URL
from flexjoint.runs.scenario import Scenario, ScenarioError, builtin_names, load

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1 (got {value})")
    return value


def _scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help=f"built-in scenario ({', '.join(builtin_names())}) or a path to a .toml file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE",
                   help="override one setting, e.g. --set controller.c1=40 --set plant.J1=0.005 "
                        "(repeatable; `flexjoint params` lists the drive's settings)")
    p.add_argument("--set-file", dest="overlays", action="append", default=[], metavar="FILE",
                   help="a TOML overlay with the scenario's tables (e.g. [pid] gains, a tuned best.toml), applied "
                        "after the scenario and before the --set items (repeatable, in order)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (it shows only on a terminal anyway)")


def _load(args: argparse.Namespace) -> Scenario:
    """The scenario of a command with ``_scenario_args``: the file, its ``--set-file`` overlays, its ``--set`` items."""
    return load(args.scenario, args.overrides, args.overlays)


def _print_summary(summary: dict[str, object]) -> None:
    rows = [
        ("scenario", summary["scenario"]),
        ("verdict", summary["verdict"]),
        ("RMS error [rad]", f"{summary['rms_error_rad']:.5f}  over t in {summary['window_s']} s"),
        ("max error [rad]", f"{summary['max_error_rad']:.5f}"),
        ("max |u| [V]", f"{summary['max_abs_voltage_v']:.3f}  (in window: {summary['max_abs_voltage_in_window_v']:.3f})"),
        ("saturated", f"{100 * float(summary['saturated_fraction']):.2f} % of periods (last at {summary['last_saturated_s']:.3f} s)"),  # type: ignore[arg-type]
        ("voltage steps", f"{summary['voltage_step_rms_v']:.3f} V RMS per period, "
                          f"{summary['voltage_hf_rms_v']:.3f} V RMS above 50 Hz"),
        ("tracking needs", f"{summary['tracking_needs']['peak_voltage_v']:.3g} V peak on the true arm"),  # type: ignore[index]
        ("bounded", summary["bounded"]),
        ("theta norms", ", ".join(f"{k} {v:.4g}" for k, v in summary["theta_norms"].items())),  # type: ignore[union-attr]
    ]
    if "realtime_factor" in summary:  # a run, not a report from a log
        rows.append(("speed", f"{summary['realtime_factor']:.1f}x real time ({summary['wall_time_s']:.2f} s wall)"))
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"  {key:<{width}}  {value}")


def cmd_sim(args: argparse.Namespace) -> int:
    from flexjoint.runs import outputs
    from flexjoint.runs import sim

    scenario = _load(args)
    out = Path(args.out) if args.out else Path("out") / scenario.name
    result = sim.run(scenario, progress=False if args.no_progress else None)
    outputs.write_run(out, scenario, result.series, result.summary)
    _print_summary(result.summary)
    print(f"  wrote {out}/summary.json, timeseries.npz, run.lcm, scenario.toml and figures")
    return EXIT_OK if result.summary["bounded"] else EXIT_FAILED


def _bus_run(args: argparse.Namespace, start_drive: bool) -> int:
    from flexjoint.host import vcan_run
    from flexjoint.runs import hil

    scenario = _load(args)  # validated before anything starts
    elsewhere = vcan_run.bus_or_guest(args.can, sys.argv[1:] if args.argv is None else args.argv,
                                 timeout_s=120.0 + 20.0 * scenario.duration_s, no_bus_status=EXIT_FAILED)
    if elsewhere is not None:
        return elsewhere
    out = Path(args.out) if args.out else Path("out") / f"{args.command}-{scenario.name}"
    summary = hil.run(scenario, out, lockstep=args.lockstep, iface=args.can,
                      progress=False if args.no_progress else None, start_drive=start_drive, lcm_url=args.lcm,
                      lcm_bundle=args.lcm_bundle)
    _print_summary(summary)
    keys = ["mode", "latency_us", "deadline_misses", "command_timeouts", "late_commands", "bus_load", "syscall_us"]
    if summary["mode"] == "realtime":
        keys[3:3] = ["emulator_lateness_us"]
    for key in keys:
        value = summary[key]
        if isinstance(value, dict):
            value = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in value.items())
        print(f"  {key:<16} {value}")
    live = summary.get("lcm_live")
    if isinstance(live, dict):
        print(f"  {'lcm live':<16} published {live['published']}, logged {live['logged']}, lost {live['lost']}, "
              f"tick gaps {live['tick_gaps']} ({live['ticks_logged']}/{live['ticks_published']} ticks in live.lcm)"
              + (f"; {live['logger_problem']}" if live["logger_problem"] else ""))
    print(f"  wrote {out}/summary.json, candump.log, run.lcm{', live.lcm' if live else ''}, timeseries.npz and figures")
    return EXIT_OK if summary["bounded"] else EXIT_FAILED


def cmd_hil(args: argparse.Namespace) -> int:
    return _bus_run(args, start_drive=True)


def cmd_emulate(args: argparse.Namespace) -> int:
    return _bus_run(args, start_drive=False)


def cmd_report(args: argparse.Namespace) -> int:
    from flexjoint.runs import report

    summary = report.from_log(Path(args.log), Path(args.out) if args.out else None)
    _print_summary(summary)
    print(f"  log: {summary['log_messages']}, missing ticks {summary['missing_ticks']}")
    return EXIT_OK


def cmd_monitor(args: argparse.Namespace) -> int:
    import time

    from flexjoint.lcm.log import Monitor

    mon = Monitor(args.url)
    end = time.monotonic() + args.duration if args.duration else float("inf")
    tty = sys.stdout.isatty()
    last_print = 0.0
    while time.monotonic() < end and (not args.count or mon.received < args.count):
        mon.spin(0.1)
        if time.monotonic() - last_print >= 0.2:
            print(("\r" if tty else "") + mon.line(), end="" if tty else "\n", flush=True)
            last_print = time.monotonic()
    print(("\n" if tty else "") + f"received {mon.received} ticks, lost {mon.lost}")
    return EXIT_OK


def cmd_lcm_spy(args: argparse.Namespace) -> int:
    import os

    from flexjoint.lcm.log import java_types_jar, lcm_jar

    classpath = f"{lcm_jar()}{os.pathsep}{java_types_jar()}"
    if args.print_classpath:
        print(classpath)
        return EXIT_OK
    os.execvp("java", ["java", "-cp", classpath, "lcm.spy.Spy", f"--lcm-url={args.url}"])
    return EXIT_FAILED  # not reached


def cmd_compare(args: argparse.Namespace) -> int:
    from flexjoint.runs import compare

    progress = False if args.no_progress else None
    rows = compare.variants(args.scenario, args.overrides, args.overlays)
    specs = compare.campaign_specs(args.scenario, rows, args.overrides, args.overlays, plants=args.campaign_plants,
                                   seed=args.campaign_seed, spread=args.spread)  # checked before the first run
    results = compare.run(args.scenario, args.overrides, progress, overlays=args.overlays, rows=rows)
    spreads = compare.run_campaigns(specs, workers=args.workers, scheduler=args.scheduler, progress=progress)
    out = Path(args.out) if args.out else Path("out") / f"compare-{Path(args.scenario).stem}"
    compare.write(out, args.scenario, results, rows, spreads)
    print(compare.table(results, rows, spreads))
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

    for name, func, text in (
        ("hil", cmd_hil, "the main job: fj-drive (the firmware, Linux port) and the emulator over SocketCAN"),
        ("emulate", cmd_emulate, "the emulator alone on a CAN bus, against a drive already there (fj-drive, a board)"),
    ):
        p = sub.add_parser(name, help=text, description=text + ". Without a usable vcan0 here, the command reruns "
                           "itself inside a User-Mode Linux guest that has one (docs/vcan.md).")
        _scenario_args(p)
        p.add_argument("--can", default="vcan0", metavar="IFACE", help="SocketCAN interface (default vcan0)")
        clock = p.add_mutually_exclusive_group()
        clock.add_argument("--lockstep", dest="lockstep", action="store_true", default=True,
                           help="(default) the emulator owns time: one step per Sync frame, deterministic logs")
        clock.add_argument("--realtime", dest="lockstep", action="store_false",
                           help="paced by the monotonic clock at the control rate; misses and latency counted")
        p.add_argument("--out", metavar="DIR", help=f"output folder (default: out/{name}-SCENARIO)")
        p.add_argument("--lcm", metavar="URL", nargs="?", const=DEFAULT_LCM_URL, default=None,
                       help=f"also publish every tick and frame live on LCM (default URL {DEFAULT_LCM_URL}; watch with "
                            "flexjoint monitor or lcm-spy) and record them with lcm-logger into live.lcm; the summary's "
                            "lcm_live counts what the logger lost. The complete run.lcm is written either way")
        p.add_argument("--lcm-bundle", type=_positive_int, default=DEFAULT_BUNDLE_TICKS, metavar="N",
                       help=f"control periods per live message (default {DEFAULT_BUNDLE_TICKS}: one FJ_TICK_BUNDLE with "
                            "their ticks and frames); 1: one FJ_TICK per period and one FJ_CAN per frame, 4-5 messages "
                            "per period, which a loaded UML guest does not log without loss (docs/lcm.md)")
        p.set_defaults(func=func, argv=None)

    p = sub.add_parser("report", help="the summary and figures of a run from its LCM log alone",
                       description="Reads an LCM event log (a run's run.lcm, or one recorded by lcm-logger) and computes "
                                   "the summary.json fields and the paper's figures from it.")
    p.add_argument("log", help="LCM event log")
    p.add_argument("--out", metavar="DIR", help="write summary.json and figures there (default: print only)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("lcm-spy", help="lcm-spy with the flexjoint types decoded (builds their jar once)",
                       description="Builds the Java jar of protocol/lcm/flexjoint.lcm (lcm-gen -j, javac) and starts "
                                   "lcm-spy with it on the classpath.")
    p.add_argument("--url", default=DEFAULT_LCM_URL, help="LCM URL (default: udpm on loopback, ttl 0)")
    p.add_argument("--print-classpath", action="store_true", help="only build the jar and print the classpath")
    p.set_defaults(func=cmd_lcm_spy)

    p = sub.add_parser("monitor", help="live terminal view of a running loop over LCM",
                       description="Subscribes to FJ_TICK and FJ_HEARTBEAT and shows time, tracking error, voltage, "
                                   "drive state and lost ticks (from gaps in the tick counter).")
    p.add_argument("--url", default=DEFAULT_LCM_URL, help="LCM URL (default: udpm on loopback, ttl 0)")
    p.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (default: until Ctrl-C)")
    p.add_argument("--count", type=int, default=0, help="stop after this many ticks")
    p.set_defaults(func=cmd_monitor)

    p = sub.add_parser("compare", help="the paper's law vs. no saturation compensation, FLS off and a cascaded PID",
                       description="Runs SCENARIO once per variant (the paper's law; lambda off; FLS off; the cascaded "
                                   "PID baseline; the scenario's [[compare.variants]]) and writes a table (compare.md, "
                                   "compare.json) and a figure (compare.png); with --campaign-plants also the spread "
                                   "of the RMS error over drawn arms.")
    _scenario_args(p)
    p.add_argument("--campaign-plants", type=int, default=0, metavar="N",
                   help="also run every variant over N drawn arms (flexjoint campaign) for the median, p95 and max "
                        "RMS error (default 0: off)")
    p.add_argument("--campaign-seed", type=int, default=1, help="seed of those draws (default 1)")
    p.add_argument("--spread", type=float, default=0.3, help="their spread, as in flexjoint campaign (default 0.3)")
    campaign.add_cluster_args(p)
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/compare-SCENARIO)")
    p.set_defaults(func=cmd_compare)

    campaign.add_parser(sub, _scenario_args)
    tune.add_parser(sub, _scenario_args)

    p = sub.add_parser("params", help="list the drive's parameters (index, range, meaning)",
                       description="Lists the C core's parameter table: the index used on CAN, the name used by --set, "
                                   "the valid range; with --scenario, the values that scenario gives them.")
    p.add_argument("--scenario", help="also show this scenario's values")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE",
                   help="override a setting of --scenario")
    p.set_defaults(func=cmd_params)

    # Listed for --help; main() hands their arguments on unparsed.
    sub.add_parser("busload", help="worst-case CAN bus load of the frame set (flexjoint busload --help)", add_help=False)
    sub.add_parser("bench", help="flash, RAM and instructions per step on Cortex-M4F (QEMU), host ns and "
                   "callgrind per step, ARM vs host results (flexjoint bench --help)", add_help=False)
    sub.add_parser("hil-bench", help="the timing bars over vcan (lockstep speed, real-time RMS, latency, "
                   "lateness) next to the platform's floor (flexjoint hil-bench --help)", add_help=False)
    sub.add_parser("vcan-run", help="run a command with a vcan0 (native or in a UML guest; flexjoint vcan-run --help)",
                   add_help=False)
    sub.add_parser("bridge", help="CAN -> LCM: every frame of a bus raw and decoded with the DBC, heartbeats and "
                   "drive faults (flexjoint bridge --help)", add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["busload"]:
        from flexjoint.can import busload

        return busload.main(argv[1:])
    if argv[:1] == ["hil-bench"]:
        from flexjoint.host import hilbench

        return hilbench.main(argv[1:])
    if argv[:1] == ["bench"]:
        from flexjoint.host import bench

        return bench.main(argv[1:])
    if argv[:1] == ["vcan-run"]:
        from flexjoint.host import vcan_run

        return vcan_run.main(argv[1:])
    if argv[:1] == ["bridge"]:
        from flexjoint.lcm import bridge

        return bridge.main(argv[1:])
    args = build_parser().parse_args(argv)
    if hasattr(args, "argv"):
        args.argv = argv
    try:
        return int(args.func(args))
    except (ScenarioError, core.CoreError, EmulatorError, CampaignError) as err:
        print(f"flexjoint: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("flexjoint: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
