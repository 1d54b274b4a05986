"""What several commands share: exit codes, the scenario arguments, the summary table, the campaign options."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TypeAlias

from flexjoint.runs import campaign
from flexjoint.runs.scenario import Scenario, builtin_names, load
from flexjoint.runs.summary import RunSummary

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2

Subparsers: TypeAlias = "argparse._SubParsersAction[argparse.ArgumentParser]"
"""What ``add_subparsers`` returns (argparse gives it no public name)."""


def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1 (got {value})")
    return value


def progress_of(args: argparse.Namespace) -> bool | None:
    """``--no-progress``: no bar; else a bar on a terminal only (tqdm's None)."""
    return False if args.no_progress else None


def out_dir(args: argparse.Namespace, default: str) -> Path:
    """``--out`` (or ``out/DEFAULT``), checked before anything runs: absent, empty or a folder that
    flexjoint wrote (its ``.flexjoint-run`` marker), and writable (``outputs.OutputError`` otherwise)."""
    from flexjoint.runs import outputs

    path = Path(args.out) if args.out else Path("out") / default
    outputs.check_out_dir(path)
    return path


def scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help=f"built-in scenario ({', '.join(builtin_names())}) or a path to a .toml file")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override one setting, e.g. --set controller.c1=40 --set plant.J1=0.005 "
        "(repeatable; `flexjoint params` lists the drive's settings)",
    )
    p.add_argument(
        "--set-file",
        dest="overlays",
        action="append",
        default=[],
        metavar="FILE",
        help="a TOML overlay with the scenario's tables (e.g. [pid] gains, a tuned best.toml), applied "
        "after the scenario and before the --set items (repeatable, in order)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar (it shows only on a terminal anyway)")


def load_scenario(args: argparse.Namespace) -> Scenario:
    """The scenario of a command with ``scenario_args``: the file, its ``--set-file`` overlays, its ``--set`` items."""
    return load(args.scenario, args.overrides, args.overlays)


def print_summary(summary: RunSummary) -> None:
    rows = [
        ("scenario", summary["scenario"]),
        ("verdict", summary["verdict"]),
        *([("completed", f"no: {summary['stop_reason']} at {summary['simulated_s']:.3f} s")] if not summary["completed"] else []),
        *([("drive fault", summary["first_drive_error"])] if summary["first_drive_error"] else []),
        ("RMS error [rad]", f"{summary['rms_error_rad']:.5f}  over t in {summary['window_s']} s"),
        ("max error [rad]", f"{summary['max_error_rad']:.5f}"),
        ("max |u| [V]", f"{summary['max_abs_voltage_v']:.3f}  (in window: {summary['max_abs_voltage_in_window_v']:.3f})"),
        (
            "saturated",
            f"{100 * float(summary['saturated_fraction']):.2f} % of periods (last at {summary['last_saturated_s']:.3f} s)",
        ),
        (
            "voltage steps",
            f"{summary['voltage_step_rms_v']:.3f} V RMS per period, {summary['voltage_hf_rms_v']:.3f} V RMS above 50 Hz",
        ),
        ("tracking needs", f"{summary['tracking_needs']['peak_voltage_v']:.3g} V peak on the true arm"),
        ("bounded", summary["bounded"]),
        ("theta norms", ", ".join(f"{k} {v:.4g}" for k, v in summary["theta_norms"].items())),
    ]
    if "realtime_factor" in summary:  # a run, not a report from a log
        rows.append(("speed", f"{summary['realtime_factor']:.1f}x real time ({summary['wall_time_s']:.2f} s wall)"))
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"  {key:<{width}}  {value}")


def add_cluster_args(p: argparse.ArgumentParser) -> None:
    """``--workers`` and ``--scheduler``, for every command that runs campaigns."""
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="processes of the embedded Dask LocalCluster (default: one per CPU)",
    )
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:8786",
        default=None,
        help="run on an existing Dask cluster (`dask scheduler`, `dask worker tcp://HOST:8786`) instead",
    )


def add_draw_args(p: argparse.ArgumentParser, plants: int, seed: int, corners: int) -> None:
    """The options that fix a campaign's plant set (defaults differ between ``campaign`` and ``tune``)."""
    p.add_argument("--plants", type=int, default=plants, help=f"random plants (default {plants})")
    p.add_argument("--spread", type=float, default=0.3, help="each value uniform within +-SPREAD of the scenario's (default 0.3)")
    p.add_argument("--seed", type=int, default=seed, help=f"numpy.random.default_rng seed of the draws (default {seed})")
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="NAME",
        help=f"vary this plant.* parameter too (repeatable; always varied: {' '.join(campaign.DEFAULT_VARIED)})",
    )
    p.add_argument(
        "--corners", type=int, default=corners, help=f"add this many distinct corners of the +-SPREAD box (default {corners})"
    )


def spec_from_args(args: argparse.Namespace, **changes: object) -> campaign.CampaignSpec:
    """The spec of the common campaign options of ``args`` (``changes`` replace fields)."""
    fields = dict(
        scenario=args.scenario,
        overrides=tuple(campaign.flat_overrides(args.overlays, args.overrides)),
        plants=args.plants,
        spread=args.spread,
        seed=args.seed,
        vary=tuple(args.vary),
        law=args.law,
        corners=args.corners,
    )
    return campaign.CampaignSpec(**{**fields, **changes})
