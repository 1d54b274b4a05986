"""``flexjoint sim``: the closed loop in process, the C core against the plant model, in lockstep."""

from __future__ import annotations

import argparse

from flexjoint.commands.common import (
    EXIT_FAILED,
    EXIT_OK,
    Subparsers,
    load_scenario,
    out_dir,
    print_summary,
    progress_of,
    scenario_args,
)


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "sim",
        help="closed loop in process: the C core against the plant model, in lockstep",
        description="Runs SCENARIO with the C core (libflexjoint_core.so) against the plant model "
        "and writes summary.json, timeseries.npz, scenario.toml and the paper's figures.",
    )
    scenario_args(p)
    p.add_argument(
        "--out", metavar="DIR", help="output folder (default: out/SCENARIO); replaced as a whole, if flexjoint wrote it"
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from flexjoint.runs import outputs, sim

    scenario = load_scenario(args)
    out = out_dir(args, scenario.name)
    result = sim.run(scenario, progress=progress_of(args))
    outputs.write_run(out, scenario, result.series, result.summary)
    print_summary(result.summary)
    print(f"  wrote {out}/summary.json, timeseries.npz, run.lcm, scenario.toml and figures")
    return EXIT_OK if result.summary["bounded"] else EXIT_FAILED
