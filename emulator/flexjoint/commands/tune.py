"""``flexjoint tune``: an Optuna study of a law's gains over a fixed set of drawn arms, on Dask."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from flexjoint.commands.common import (
    EXIT_FAILED,
    EXIT_OK,
    Subparsers,
    add_cluster_args,
    add_draw_args,
    out_dir,
    progress_of,
    scenario_args,
    spec_from_args,
)
from flexjoint.runs.scenario import load


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "tune",
        help="Optuna study of a law's gains over a fixed set of drawn arms, on Dask",
        description="Tunes the gains of SEARCH_SPACE (emulator/flexjoint/runs/tune.py) for the p95 RMS "
        "error over a fixed plant set (random arms, corners, the nominal arm) plus "
        "penalties, and writes best.toml (for --set-file), trials.csv and history.png "
        "(docs/campaigns.md).",
    )
    scenario_args(p)
    p.add_argument("--law", default=None, help="backstepping or pid (default: the scenario's control.law)")
    add_draw_args(p, plants=12, seed=1000, corners=8)
    p.add_argument("--trials", type=int, default=40, help="trials to add to the study (default 40)")
    p.add_argument("--sampler", default="tpe", help="tpe (default) or cmaes")
    p.add_argument("--w-step", type=float, default=0.02, help="cost per V of p95 voltage step RMS (default 0.02)")
    p.add_argument(
        "--storage",
        default=None,
        metavar="URL",
        help="Optuna RDB storage (default sqlite:///OUT/study.db); a rerun adds trials to the study",
    )
    p.add_argument("--study-name", default=None, help="default SCENARIO-LAW")
    add_cluster_args(p)
    p.add_argument(
        "--out",
        metavar="DIR",
        help="output folder (default: out/tune-SCENARIO-LAW); written in place, if new, empty or written by flexjoint",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from flexjoint.runs import tune

    law = args.law or str(load(args.scenario, args.overrides, args.overlays)["control.law"])
    stem = Path(args.scenario).stem
    out = out_dir(args, f"tune-{stem}-{law}")
    plants = spec_from_args(args, law=law, with_nominal=True)
    spec = tune.TuneSpec(
        plants=plants,
        law=law,
        trials=args.trials,
        w_step=args.w_step,
        sampler=args.sampler,
        storage=args.storage or tune.default_storage(out),
        study_name=args.study_name or f"{stem}-{law}",
    )
    result = tune.run(spec, out, workers=args.workers, scheduler=args.scheduler, progress=progress_of(args))
    study = result.study
    done = [t for t in study.trials if t.value is not None]
    rows = [("study", f"{spec.study_name}: {len(study.trials)} trials in {tune.shown_url(spec.storage)}")]
    if not result.completed:
        rows.append(
            ("completed", f"no: {result.stop_reason} after {result.trials_done} of {result.trials_asked} trials of this call")
        )
    if done:
        best = study.best_trial
        rows += [
            (
                "best",
                f"trial {best.number}, cost {best.value:.5g} (p95 RMS {best.user_attrs.get('rms_error_rad_p95', math.nan):.5g} "
                f"rad, {best.user_attrs.get('diverged', '?')} diverged)",
            ),
            *((name, f"{value:.5g}") for name, value in best.params.items()),
        ]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"  {key:<{width}}  {value}")
    if not done:
        print(f"  wrote {out}/trials.csv (no trial completed: no best.toml)")
    elif result.completed:
        print(f"  wrote {out}/best.toml (use with --set-file), trials.csv, history.png")
    else:
        print(f"  wrote {out}/best.toml (the best so far, marked completed: false; use with --set-file), trials.csv, history.png")
    return EXIT_OK if result.completed else EXIT_FAILED
