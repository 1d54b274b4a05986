"""``flexjoint compare``: the scenario's law against its ablations and baselines (cf. Figs. 11-12).

Variants (each is the scenario plus ``--set`` overrides, so every row can be rerun alone):

* ``robust law (tuned)``: the scenario as it is (on ``lab``: the robust variant with the observer);
* ``adaptation frozen (theta = 0)``: ``controller.fls=false``, the same gains and feedforward;
* ``without saturation compensation``: ``controller.lambda_comp=false`` (lambda stays 0);
* ``the paper's exact law (gains P1)``: the built-in overlay ``paper-p1`` as ``--set`` items;
* ``cascaded PID (tuned)``: ``control.law=pid`` with the scenario's [pid] gains (``flexjoint tune --law pid``);

and the rows a scenario adds with ``[[compare.variants]]`` tables (``label``, ``set``). With
``campaign_plants`` > 0 every variant is also run as a campaign over that many drawn arms
(``campaign.run_campaign``, one Dask client for all), for the median, p95 and max RMS error.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path

from flexjoint.runs import campaign, outputs, scenario, sim
from flexjoint.runs.scenario import Variant

VARIANTS: list[Variant] = [
    ("robust law (tuned)", ()),
    ("adaptation frozen (theta = 0)", ("controller.fls=false",)),
    ("without saturation compensation", ("controller.lambda_comp=false",)),
    # the built-in overlay as --set items (as a campaign sends overlays), so that a row stays one list
    ("the paper's exact law (gains P1)", tuple(campaign.flat_overrides(["paper-p1"], ()))),
    ("cascaded PID (tuned)", ('control.law="pid"',)),
]

COLUMNS = (
    ("rms_error_rad", "RMS error [rad]", "{:.5f}"),
    ("max_error_rad", "max error [rad]", "{:.5f}"),
    ("saturated_fraction", "saturated", "{:.2%}"),
    ("max_abs_voltage_in_window_v", "peak u in window [V]", "{:.2f}"),
    ("bounded", "bounded", "{}"),
)
SPREAD_COLUMNS = ("median", "p95", "max")
"""The campaign columns: these statistics of the RMS error over the drawn arms."""

Paths = Iterable[Path | str]


def variants(name: str, overrides: Iterable[str] = (), overlays: Paths = ()) -> list[Variant]:
    """``VARIANTS`` and then the rows the scenario (or an overlay) adds."""
    return [*VARIANTS, *scenario.load(name, overrides, overlays).variants]


def run(
    name: str,
    overrides: Iterable[str] = (),
    progress: bool | None = None,
    overlays: Paths = (),
    rows: Sequence[Variant] | None = None,
) -> dict[str, sim.SimResult]:
    """All variants (``rows``, default ``variants(...)``) of one scenario; every scenario is validated
    before the first run starts."""
    overrides, overlays = list(overrides), list(overlays)
    rows = variants(name, overrides, overlays) if rows is None else rows
    scenarios = {label: scenario.load(name, [*overrides, *extra], overlays) for label, extra in rows}
    return {label: sim.run(s, progress=progress) for label, s in scenarios.items()}


def campaign_specs(
    name: str,
    rows: Sequence[Variant],
    overrides: Iterable[str] = (),
    overlays: Paths = (),
    plants: int = 0,
    seed: int = 1,
    spread: float = 0.3,
) -> dict[str, campaign.CampaignSpec]:
    """One campaign per variant on the same draws, each checked (``campaign.prepare``); empty for 0 plants."""
    if plants == 0:
        return {}
    base = campaign.flat_overrides(overlays, overrides)
    specs = {
        label: campaign.CampaignSpec(name, (*base, *extra), plants=plants, spread=spread, seed=seed) for label, extra in rows
    }
    for spec in specs.values():
        campaign.prepare(spec)
    return specs


def run_campaigns(
    specs: dict[str, campaign.CampaignSpec],
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> dict[str, campaign.CampaignSummary]:
    """The campaigns' summaries, all on one Dask client."""
    if not specs:
        return {}
    with campaign.open_client(workers, scheduler) as client:
        return {label: campaign.run_campaign(spec, client=client, progress=progress).summary for label, spec in specs.items()}


def _cell(value: object, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return fmt.format(value)


def table(
    results: dict[str, sim.SimResult],
    rows: Sequence[Variant] = VARIANTS,
    spreads: dict[str, campaign.CampaignSummary] | None = None,
) -> str:
    """A Markdown table of the variants (with the campaign columns when ``spreads`` has them)."""
    spreads = spreads or {}
    plants = next(iter(spreads.values()))["plants"] if spreads else 0
    extra = [f"{key} RMS over {plants} plants [rad]" for key in SPREAD_COLUMNS] if spreads else []
    head = "| variant | " + " | ".join([*(title for _, title, _ in COLUMNS), *extra]) + " | overrides |"
    rule = "|" + "---|" * (len(COLUMNS) + len(extra) + 2)
    sets = dict(rows)
    lines = []
    for label, r in results.items():
        values: dict[str, object] = {**r.summary}
        cells = [_cell(values[key], fmt) for key, _, fmt in COLUMNS]
        if spreads:
            cells += [_cell(spreads[label]["rms_error_rad"][key], "{:.5f}") for key in SPREAD_COLUMNS]
        lines.append(f"| {label} | " + " | ".join(cells) + f" | `{' '.join(sets.get(label, ())) or '(none)'}` |")
    return "\n".join([head, rule, *lines])


def write(
    out_dir: Path,
    name: str,
    results: dict[str, sim.SimResult],
    rows: Sequence[Variant] = VARIANTS,
    spreads: dict[str, campaign.CampaignSummary] | None = None,
) -> None:
    """``compare.md``, ``compare.json`` (each variant's summary, its overrides and, with campaigns, the
    campaign's summary under ``campaign``) and ``compare.png``, into ``out_dir`` as a whole
    (``outputs.atomic_dir``)."""
    with outputs.atomic_dir(out_dir) as tmp:
        _write(tmp, name, results, rows, spreads)


def _write(
    out_dir: Path,
    name: str,
    results: dict[str, sim.SimResult],
    rows: Sequence[Variant],
    spreads: dict[str, campaign.CampaignSummary] | None,
) -> None:
    fig, (ae, au) = outputs.pyplot().subplots(2, 1, figsize=(9, 7), sharex=True)
    for label, r in results.items():
        s = r.series
        ae.plot(s["t"], s["truth.q1"] - s["drive.y_r"], lw=0.8, label=f"{label} (RMS {r.summary['rms_error_rad']:.4f} rad)")
        au.plot(s["t"], s["truth.u_applied"], lw=0.5, alpha=0.7, label=label)
    first = next(iter(results.values())).summary
    w0, w1 = first["window_s"]
    ae.axvspan(w0, w1, color="0.92", zorder=0)
    ae.set_ylabel("tracking error, rad")
    ae.set_ylim(-0.2, 0.2)
    ae.legend(fontsize=8, loc="upper right")
    ae.set_title(f"{name}: the paper's law against its baselines (cf. Figs. 11-12)", fontsize=10)
    au.set_ylabel("u(v), V")
    au.set_xlabel("t, s")
    au.legend(fontsize=8, loc="upper right")
    outputs.save_figure(fig, out_dir / "compare.png")
    md = table(results, rows, spreads)
    (out_dir / "compare.md").write_text(f"# {name}\n\n{md}\n")
    sets = dict(rows)
    outputs.write_json(
        out_dir / "compare.json",
        {
            label: {**r.summary, "overrides": list(sets.get(label, ())), **({"campaign": spreads[label]} if spreads else {})}
            for label, r in results.items()
        },
    )
