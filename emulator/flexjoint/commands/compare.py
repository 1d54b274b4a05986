"""``flexjoint compare``: the scenario's law beside its variants (no compensation, no FLS, the PID, ...)."""

from __future__ import annotations

import argparse
from pathlib import Path

from flexjoint.commands.common import EXIT_OK, Subparsers, add_cluster_args, out_dir, progress_of, scenario_args


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "compare",
        help="the paper's law vs. no saturation compensation, FLS off and a cascaded PID",
        description="Runs SCENARIO once per variant (the paper's law; lambda off; FLS off; the cascaded "
        "PID baseline; the scenario's [[compare.variants]]) and writes a table (compare.md, "
        "compare.json) and a figure (compare.png); with --campaign-plants also the spread "
        "of the RMS error over drawn arms.",
    )
    scenario_args(p)
    p.add_argument(
        "--campaign-plants",
        type=int,
        default=0,
        metavar="N",
        help="also run every variant over N drawn arms (flexjoint campaign) for the median, p95 and max "
        "RMS error (default 0: off)",
    )
    p.add_argument("--campaign-seed", type=int, default=1, help="seed of those draws (default 1)")
    p.add_argument("--spread", type=float, default=0.3, help="their spread, as in flexjoint campaign (default 0.3)")
    add_cluster_args(p)
    p.add_argument(
        "--out", metavar="DIR", help="output folder (default: out/compare-SCENARIO); replaced as a whole, if flexjoint wrote it"
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from flexjoint.runs import compare

    progress = progress_of(args)
    rows = compare.variants(args.scenario, args.overrides, args.overlays)
    specs = compare.campaign_specs(
        args.scenario,
        rows,
        args.overrides,
        args.overlays,
        plants=args.campaign_plants,
        seed=args.campaign_seed,
        spread=args.spread,
    )  # checked before the first run
    out = out_dir(args, f"compare-{Path(args.scenario).stem}")
    results = compare.run(args.scenario, args.overrides, progress, overlays=args.overlays, rows=rows)
    spreads = compare.run_campaigns(specs, workers=args.workers, scheduler=args.scheduler, progress=progress)
    compare.write(out, args.scenario, results, rows, spreads)
    print(compare.table(results, rows, spreads))
    print(f"wrote {out}/compare.md, compare.json, compare.png")
    return EXIT_OK
