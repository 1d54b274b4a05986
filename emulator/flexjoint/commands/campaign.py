"""``flexjoint campaign``: Monte-Carlo robustness of a scenario over drawn arms, on Dask."""

from __future__ import annotations

import argparse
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


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "campaign",
        help="Monte-Carlo robustness: the closed loop over many drawn arms, on Dask",
        description="Draws arms around the scenario's (each varied plant.* value uniform within "
        "+-SPREAD; the drive's nominal model stays), runs each closed loop as a Dask task "
        "and writes campaign.json, campaign.csv and figures (docs/campaigns.md).",
    )
    scenario_args(p)
    add_draw_args(p, plants=50, seed=1, corners=0)
    p.add_argument("--with-nominal", action="store_true", help="add the scenario's own arm")
    p.add_argument("--law", default=None, help="backstepping or pid (default: the scenario's control.law)")
    add_cluster_args(p)
    p.add_argument(
        "--chunk",
        type=int,
        default=None,
        metavar="N",
        help="arms per Dask task, their closed loops stepped together (default: about 4 tasks per worker, "
        "at most 32 arms each); the results do not depend on it",
    )
    p.add_argument(
        "--out", metavar="DIR", help="output folder (default: out/campaign-SCENARIO); replaced as a whole, if flexjoint wrote it"
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from flexjoint.runs import campaign

    spec = spec_from_args(args, with_nominal=args.with_nominal)
    out = out_dir(args, f"campaign-{Path(args.scenario).stem}")
    try:
        result = campaign.run_campaign(
            spec, workers=args.workers, scheduler=args.scheduler, progress=progress_of(args), chunk=args.chunk
        )
    except campaign.CampaignInterrupted as stopped:  # the cluster is stopped: keep the plants done
        campaign.write(out, stopped.result)
        campaign.print_summary(stopped.result.summary)
        print(f"  wrote {out}/campaign.json, campaign.csv (the plants done; no figures)")
        return EXIT_FAILED
    campaign.write(out, result)
    campaign.print_summary(result.summary)
    print(f"  wrote {out}/campaign.json, campaign.csv, rms_vs_params.png, rms_hist.png, worst_plant.png")
    return EXIT_OK
