"""``flexjoint campaign``: Monte-Carlo robustness of a scenario over a distribution of arms, on Dask.

A campaign draws ``plants`` arms around the scenario's true arm: each varied ``plant.*`` value
(J1 K Kt Kb R L J2 m, plus any ``--vary`` name) uniform within +-``spread`` of the scenario's, from
``numpy.random.default_rng(seed)``; optionally ``corners`` distinct corners of that box (every
varied value at -spread or +spread) and the nominal arm itself. The drive's model (``nominal.*``)
stays the scenario's, so every draw is a model mismatch. The arms run in chunks, one task each on a
Dask cluster (an embedded ``LocalCluster`` by default, or an existing scheduler): the task gets
plain data (the scenario's name or path, its ``--set`` items and the chunk's drawn values), steps
the chunk's closed loops together (``sim.run_many``) and returns a few numbers per arm, and the
results are ordered by plant index, so they depend neither on how many workers ran them nor on the
chunk size.

``run_campaign`` is the library API (``flexjoint tune`` and ``flexjoint compare`` reuse it, with one
client for all their campaigns: ``open_client``); ``write`` leaves ``campaign.json``,
``campaign.csv`` and three figures (docs/campaigns.md). Ctrl-C or SIGTERM stops the cluster and raises
``CampaignInterrupted`` with the plants done so far, which ``write`` leaves as a partial folder.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import logging
import math
import os
import textwrap
import time
import warnings
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flexjoint.plant.arm import PlantParams
from flexjoint.runs import scenario as scenario_mod
from flexjoint.runs import signals
from flexjoint.runs.progress import progress_bar

if TYPE_CHECKING:
    from distributed import Client

DEFAULT_VARIED = ("plant.J1", "plant.K", "plant.Kt", "plant.Kb", "plant.R", "plant.L", "plant.J2", "plant.m")
LAWS = ("backstepping", "pid")
DIVERGED_RMS_RAD = 0.5
"""A run counts as diverged when it is not bounded, its RMS error is NaN or above this."""
CONNECT_TIMEOUT_S = 5.0
"""How long ``--scheduler`` may take to answer."""
CHUNK_MAX = 32
"""The most arms one task steps together (``default_chunk``)."""
CHUNKS_PER_WORKER = 4
"""Tasks per worker ``default_chunk`` aims at: the workers stay evenly busy to the end."""
RUN_METRICS = (
    "rms_error_rad",
    "max_error_rad",
    "saturated_fraction",
    "saturated_fraction_in_window",
    "voltage_step_rms_v",
    "voltage_hf_rms_v",
)
CampaignSummary = dict[str, Any]
"""``campaign.json``'s summary: the median, p95 and max of each metric over the plants, and the campaign's own
settings (a JSON record; its fields are listed in ``summarize``)."""
PlantRecord = dict[str, Any]
"""One plant of a campaign: its draw and its run's metrics (a row of ``campaign.csv``)."""
SPREAD_METRICS = ("rms_error_rad", "max_error_rad", "voltage_step_rms_v", "voltage_hf_rms_v")


class CampaignError(ValueError):
    """A campaign (or a study of ``flexjoint tune``) that cannot run, with a one-line reason."""


@dataclass(frozen=True)
class Draw:
    """One arm of a campaign: its index, how it was drawn (random, corner, nominal), its varied values."""

    index: int
    kind: str
    values: dict[str, float]

    def overrides(self) -> list[str]:
        return [f"{name}={value!r}" for name, value in self.values.items()]


@dataclass(frozen=True)
class CampaignSpec:
    """What a campaign runs. ``scenario``: a built-in name or a .toml path (workers load it themselves);
    ``overrides``: ``--set`` items for every plant (``flat_overrides`` turns ``--set-file`` overlays
    into such items); ``law``: sets ``control.law`` (None: the scenario's)."""

    scenario: str
    overrides: tuple[str, ...] = ()
    plants: int = 50
    spread: float = 0.3
    seed: int = 1
    vary: tuple[str, ...] = ()
    law: str | None = None
    corners: int = 0
    with_nominal: bool = False

    @property
    def varied(self) -> tuple[str, ...]:
        """The varied ``plant.*`` names: the default set, then the ``vary`` ones (``J1`` means ``plant.J1``)."""
        names = [*DEFAULT_VARIED, *(n if n.startswith("plant.") else f"plant.{n}" for n in self.vary)]
        return tuple(dict.fromkeys(names))

    def base_overrides(self) -> list[str]:
        """The items every plant gets: ``overrides``, then the law."""
        return [*self.overrides, *([f'control.law="{self.law}"'] if self.law is not None else [])]

    def check(self) -> None:
        """Raise ``CampaignError`` for settings no campaign can run with."""
        if not 0.0 < self.spread < 1.0:  # also false for NaN
            raise CampaignError(f"--spread {self.spread:g}: must lie in (0, 1) (a fraction of each value)")
        fields = {f"plant.{f.name}" for f in dataclasses.fields(PlantParams)}
        for name in self.varied:
            if name not in fields:
                raise CampaignError(f"--vary {name}: not a plant parameter; one of {', '.join(sorted(fields))}")
        if self.law is not None and self.law not in LAWS:
            raise CampaignError(f"--law {self.law}: must be one of {', '.join(LAWS)}")
        box = 2 ** len(self.varied)
        if not 0 <= self.corners <= box:
            raise CampaignError(f"--corners {self.corners}: must lie in [0, {box}] ({len(self.varied)} varied parameters)")
        if self.plants < 0 or self.plants + self.corners + int(self.with_nominal) == 0:
            raise CampaignError(f"--plants {self.plants}: a campaign needs at least one plant")

    def draws(self, base: scenario_mod.Scenario) -> list[Draw]:
        """The arms, in index order: the random ones, then the corners, then the nominal arm."""
        rng = np.random.default_rng(self.seed)
        names = self.varied
        center = np.array([base.number(n) for n in names])
        factors = [("random", f) for f in rng.uniform(-self.spread, self.spread, size=(self.plants, len(names)))]
        for corner in rng.choice(2 ** len(names), size=self.corners, replace=False):
            bits = (int(corner) >> np.arange(len(names))) & 1
            factors.append(("corner", np.where(bits == 1, self.spread, -self.spread)))
        if self.with_nominal:
            factors.append(("nominal", np.zeros(len(names))))
        return [
            Draw(i, kind, {n: float(v) for n, v in zip(names, center * (1.0 + f), strict=True)})
            for i, (kind, f) in enumerate(factors)
        ]


@dataclass
class CampaignResult:
    """A campaign: its spec, base scenario, arms, one record per arm run (all of them, unless it was
    interrupted: ``summary["completed"]`` false) and the summary."""

    spec: CampaignSpec
    scenario: scenario_mod.Scenario
    draws: list[Draw]
    plants: list[PlantRecord]
    summary: CampaignSummary


class CampaignInterrupted(KeyboardInterrupt):
    """Ctrl-C, SIGTERM or SIGHUP during a campaign, once its cluster is stopped: ``result`` holds the
    plants done so far (in index order) and a summary with ``completed`` false and the reason."""

    def __init__(self, result: CampaignResult) -> None:
        super().__init__(result.summary["stop_reason"])
        self.result = result


def flat_overrides(overlays: Iterable[Path | str], overrides: Iterable[str]) -> list[str]:
    """``--set-file`` overlays (in order) and then ``--set`` items as one list of ``--set`` items, so that
    a worker on another machine needs neither file."""
    from flexjoint.runs.outputs import toml_value

    items = [
        f"{key}={toml_value(value)}"
        for path in overlays
        for key, value in scenario_mod.read_overlay(path).items()
        if key != scenario_mod.VARIANTS_KEY
    ]
    return [*items, *overrides]


def arm_scenario(base: scenario_mod.Scenario, values: dict[str, float]) -> scenario_mod.Scenario:
    """``base`` with an arm's drawn ``plant.*`` values, checked: the scenario that ``scenario.load``
    gives for the base's items plus the draw's (``Draw.overrides``; ``tests/python/test_campaign.py``
    holds the two equal), without reading and parsing it again."""
    try:
        plant = base.plant.replace(**{name.removeprefix("plant."): value for name, value in values.items()}).validate()
    except (TypeError, ValueError) as err:
        raise scenario_mod.ScenarioError(str(err)) from None
    return dataclasses.replace(base, values={**base.values, **values}, plant=plant)


def prepare(spec: CampaignSpec) -> tuple[scenario_mod.Scenario, list[Draw]]:
    """Checks the spec, loads the scenario and checks every plant's (so a bad one stops the campaign
    before a cluster starts) and returns the base scenario and the arms."""
    spec.check()
    base = scenario_mod.load(spec.scenario, spec.base_overrides())
    draws = spec.draws(base)
    for draw in draws:
        arm_scenario(base, draw.values)
    return base, draws


def default_chunk(plants: int, workers: int) -> int:
    """Arms per task: ``CHUNKS_PER_WORKER`` tasks a worker, at most ``CHUNK_MAX`` arms a task."""
    return max(1, min(CHUNK_MAX, math.ceil(plants / (CHUNKS_PER_WORKER * max(1, workers)))))


@contextlib.contextmanager
def open_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Client]:
    """A Dask client: on the cluster of ``scheduler`` (``tcp://HOST:8786``, started with ``dask scheduler``
    and ``dask worker``), else on an embedded ``LocalCluster`` of ``workers`` single-threaded processes
    (default: one per CPU). While it is open, SIGTERM and SIGHUP unwind as Ctrl-C does, so the embedded
    cluster and its worker processes are stopped whichever of them ends the command."""
    with signals.terminate_as_interrupt(), _client(workers, scheduler) as client:
        yield client


@contextlib.contextmanager
def _client(workers: int | None, scheduler: str | None) -> Iterator[Client]:
    import dask.config
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as err:
            reason = str(err).splitlines()[0] if str(err) else type(err).__name__
            raise CampaignError(f"--scheduler {scheduler}: cannot connect within {CONNECT_TIMEOUT_S:g} s ({reason})") from None
        with client:
            yield client
        return
    if workers is not None and workers < 1:
        raise CampaignError(f"--workers {workers}: must be at least 1")
    # The workers without Dask's statistical profiler, which samples their task thread every 10 ms
    # (for a dashboard they do not have): CPU an arm would pay for nothing.
    with warnings.catch_warnings(), dask.config.set({"distributed.worker.profile.enabled": False}):
        # Without a dashboard the scheduler still serves /health on port 8787 and warns when another
        # cluster (a second campaign) holds it, before it takes a free port: nothing to act on.
        warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,  # the workers' own log lines (their shutdown's CancelledErrors)
        )
    with cluster, Client(cluster) as client:
        try:
            yield client
        except BaseException:  # Ctrl-C, SIGTERM: the cluster stops mid-task; its tasks' cancellations are expected
            # (the scheduler logs even as CRITICAL, with a traceback, a task's result it cannot send
            # to the client that has just closed: expected too)
            for name in ("distributed", "tornado", "asyncio"):
                logging.getLogger(name).setLevel(logging.CRITICAL + 1)
            raise


def run_plant(scenario: str, overrides: list[str]) -> PlantRecord:
    """One arm's closed loop alone (``sim.run``): rebuilds the scenario from plain data and returns its
    metrics. What :func:`run_plants` gives for that arm, bit for bit."""
    from flexjoint.runs import sim

    summary: PlantRecord = {**sim.run(scenario_mod.load(scenario, overrides), progress=False).summary}
    return {**{key: summary[key] for key in RUN_METRICS}, "bounded": summary["bounded"]}


@dataclass(frozen=True)
class ChunkResult:
    """A task's result: each arm's metrics, in order, and the worker's CPU seconds in compiled batches
    (``loop_cpu_s``) and in the whole task (``cpu_s``)."""

    metrics: list[PlantRecord]
    loop_cpu_s: float
    cpu_s: float


def run_plants(scenario: str, overrides: list[str], arms: list[dict[str, float]]) -> ChunkResult:
    """A chunk of arms, on a worker: loads the scenario with ``overrides`` once, gives each arm its
    drawn ``plant.*`` values (:func:`arm_scenario`) and steps their closed loops together
    (``sim.run_many``). Each arm's metrics equal :func:`run_plant`'s, bit for bit."""
    from flexjoint.runs import sim

    start = time.process_time()
    base = scenario_mod.load(scenario, overrides)
    many = sim.run_many([arm_scenario(base, values) for values in arms])
    return ChunkResult([dict(metrics) for metrics in many.metrics], many.loop_cpu_s, time.process_time() - start)


def _record(draw: Draw, metrics: PlantRecord) -> PlantRecord:
    rms = float(metrics["rms_error_rad"])
    diverged = not metrics["bounded"] or not rms <= DIVERGED_RMS_RAD  # NaN is not <=
    return {
        "index": draw.index,
        "corner": draw.kind == "corner",
        "nominal": draw.kind == "nominal",
        **draw.values,
        **metrics,
        "diverged": diverged,
    }


def _gather(
    client: Client,
    spec: CampaignSpec,
    draws: Sequence[Draw],
    progress: bool | None,
    records: dict[int, PlantRecord],
    chunk: int,
    cost: list[float],
) -> None:
    """Runs the draws on ``client`` in tasks of ``chunk`` arms, each arm's record into ``records`` (by
    plant index) as its task returns, and adds the tasks' CPU seconds in and out of compiled batches
    to ``cost``; on Ctrl-C or SIGTERM it re-raises (what was recorded stays), after cancelling the tasks
    not finished on a shared cluster."""
    from distributed import as_completed

    chunks = [list(draws[i : i + chunk]) for i in range(0, len(draws), chunk)]
    futures = {
        client.submit(run_plants, spec.scenario, spec.base_overrides(), [d.values for d in part], pure=False): part
        for part in chunks
    }
    try:
        with progress_bar(len(draws), f"campaign {Path(spec.scenario).stem}", "plant", progress) as bar:
            for future in as_completed(futures):
                part, result = futures[future], future.result()
                for draw, metrics in zip(part, result.metrics, strict=True):
                    records[draw.index] = _record(draw, metrics)
                cost[0] += result.loop_cpu_s
                cost[1] += result.cpu_s - result.loop_cpu_s
                bar.update(len(part))
    except KeyboardInterrupt:
        if client.cluster is None:  # a shared cluster: drop our tasks (an embedded one is closed with them)
            with contextlib.suppress(Exception):
                client.cancel(list(futures), force=True)
        raise


def _nan_as_inf(value: float) -> float:
    return math.inf if math.isnan(value) else value


def quantile(values: Iterable[float], q: float) -> float:
    """The q-quantile (0..1) with numpy's default linear interpolation, where NaN counts as +inf and
    interpolating towards +inf gives +inf (numpy would give NaN)."""
    x = sorted(_nan_as_inf(v) for v in values)
    h = (len(x) - 1) * q
    lo = math.floor(h)
    frac = h - lo
    if frac == 0.0 or x[lo] == x[lo + 1]:
        return x[lo]
    return math.inf if math.isinf(x[lo + 1]) else x[lo] + frac * (x[lo + 1] - x[lo])


def spread_stats(values: Sequence[float]) -> dict[str, float]:
    """Median, p95 and max over the plants; the NaN of a run that did not complete counts as +inf."""
    return {"median": quantile(values, 0.5), "p95": quantile(values, 0.95), "max": quantile(values, 1.0)}


def _by_rms(plants: Sequence[PlantRecord]) -> list[int]:
    """Plant positions from the best RMS error to the worst (NaN last)."""
    return sorted(range(len(plants)), key=lambda i: _nan_as_inf(float(plants[i]["rms_error_rad"])))


def summarize(
    spec: CampaignSpec,
    base: scenario_mod.Scenario,
    plants: Sequence[PlantRecord],
    workers: int,
    wall_s: float,
    stop_reason: str | None = None,
    asked: int | None = None,
    cost: Sequence[float] = (math.nan, math.nan),
) -> CampaignSummary:
    """The campaign's summary. RMS and max error, voltage steps and high-frequency voltage: median,
    p95 and max over the plants, where a diverged run's NaN counts as +inf (so p95 and max are +inf,
    null in JSON, as soon as enough plants diverge). ``saturated_fraction_in_window`` is the median
    plant's (by RMS error; the lower middle one for an even count). ``stop_reason``: why the campaign
    ended before all its ``asked`` plants ran (then ``completed`` is false; with no plant done the
    statistics are NaN, null in JSON). ``cost``: the workers' CPU seconds in compiled batches
    and outside them, over all plants (``plant_cpu_ms``: per plant)."""
    order = _by_rms(plants)
    mid = plants[order[(len(order) - 1) // 2]] if plants else None
    none = dict.fromkeys(("median", "p95", "max"), math.nan)
    summary: CampaignSummary = {
        "scenario": base.name,
        "completed": stop_reason is None,
        "stop_reason": stop_reason,
        **{m: spread_stats([float(p[m]) for p in plants]) if plants else none for m in SPREAD_METRICS},
        "saturated_fraction_in_window": mid["saturated_fraction_in_window"] if mid is not None else math.nan,
        "median_plant": mid["index"] if mid is not None else None,
        "worst_plant": plants[order[-1]]["index"] if plants else None,
        "diverged": sum(bool(p["diverged"]) for p in plants),
        "plants": len(plants),
        "plants_asked": len(plants) if asked is None else asked,
        "corners": spec.corners,
        "with_nominal": spec.with_nominal,
        "spread": spec.spread,
        "seed": spec.seed,
        "vary": list(spec.varied),
        "law": base["control.law"],
        "overrides": list(spec.overrides),
        "workers": workers,
        "wall_time_s": wall_s,
        "plant_cpu_ms": {
            part: 1000.0 * seconds / len(plants) if plants else math.nan
            for part, seconds in zip(("loop", "outside"), cost, strict=True)
        },
    }
    return summary


def run_campaign(
    spec: CampaignSpec,
    client: Client | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    chunk: int | None = None,
) -> CampaignResult:
    """Runs the campaign on ``client`` (or on a client of ``open_client(workers, scheduler)`` for this
    campaign alone). Every plant is validated first; ``progress``: a bar over the finished plants;
    ``chunk``: arms per task (None: ``default_chunk`` for the cluster's workers)."""
    if chunk is not None and chunk < 1:
        raise CampaignError(f"--chunk {chunk}: must be at least 1")
    base, draws = prepare(spec)
    wall0 = time.perf_counter()
    records: dict[int, PlantRecord] = {}
    cost = [0.0, 0.0]
    n_workers = 0
    try:
        with (
            signals.terminate_as_interrupt(),
            contextlib.nullcontext(client) if client is not None else open_client(workers, scheduler) as c,
        ):
            n_workers = len(c.scheduler_info()["workers"])
            _gather(c, spec, draws, progress, records, chunk or default_chunk(len(draws), n_workers), cost)
            n_workers = len(c.scheduler_info()["workers"])
    except KeyboardInterrupt as err:  # the embedded cluster is stopped, a shared one has no task of ours left
        done = [records[d.index] for d in draws if d.index in records]
        summary = summarize(spec, base, done, n_workers, time.perf_counter() - wall0, signals.reason(err), len(draws), cost)
        raise CampaignInterrupted(CampaignResult(spec, base, draws, done, summary)) from None
    plants = [records[d.index] for d in draws]
    summary = summarize(spec, base, plants, n_workers, time.perf_counter() - wall0, cost=cost)
    return CampaignResult(spec, base, draws, plants, summary)


def csv_fields(spec: CampaignSpec) -> list[str]:
    """The columns of ``campaign.csv`` (the keys of every plant record, in order)."""
    return ["index", "corner", "nominal", *spec.varied, *RUN_METRICS, "bounded", "diverged"]


def write(out_dir: Path, result: CampaignResult) -> None:
    """``campaign.json``, ``campaign.csv`` and the figures, into ``out_dir`` as a whole (or not at all);
    an interrupted campaign's folder has the plants done so far and no figures."""
    from flexjoint.runs import outputs

    with outputs.atomic_dir(out_dir) as tmp:
        outputs.write_json(tmp / "campaign.json", {"summary": result.summary, "plants": result.plants})
        with open(tmp / "campaign.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=csv_fields(result.spec))
            writer.writeheader()
            writer.writerows(result.plants)
        if result.summary["completed"]:
            _plot(tmp, result)


def _plot(folder: Path, result: CampaignResult) -> None:
    from flexjoint.runs.outputs import pyplot, save_figure

    plt = pyplot()

    from flexjoint.runs import sim

    names = result.spec.varied
    rms = np.array([float(p["rms_error_rad"]) for p in result.plants])
    finite = np.isfinite(rms) & (rms > 0)
    top = float(np.max(rms[finite])) * 2.0 if np.any(finite) else 1.0
    title = (
        f"{result.scenario.name}: {len(rms)} plants, +-{100 * result.spec.spread:g} %, seed {result.spec.seed}, "
        f"{result.summary['diverged']} diverged"
    )

    cols = min(4, len(names))
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False, sharey=True)
    for ax, name in zip(axes.flat, names, strict=False):  # the grid has spare cells, hidden below
        x = np.array([float(p[name]) for p in result.plants])
        ax.plot(x[finite], rms[finite], ".", ms=4)
        if not np.all(finite):
            ax.plot(x[~finite], np.full(np.count_nonzero(~finite), top), "x", color="C3", label="diverged")
        ax.axvline(result.scenario.number(name), color="0.6", lw=0.8)
        ax.set_yscale("log")
        ax.set_xlabel(name)
    for ax in axes.flat[len(names) :]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("RMS error, rad")
    fig.suptitle(title, fontsize=9)
    save_figure(fig, folder / "rms_vs_params.png")

    fig, ax = plt.subplots(figsize=(7, 3.5))
    if np.any(finite):
        lo, hi = float(np.min(rms[finite])), float(np.max(rms[finite]))
        ax.hist(rms[finite], bins=np.geomspace(lo / 1.05, hi * 1.05, 30))
        ax.set_xscale("log")
    ax.set_xlabel("RMS error over the window, rad")
    ax.set_ylabel("plants")
    ax.set_title(title, fontsize=9)
    save_figure(fig, folder / "rms_hist.png")

    worst = result.draws[_by_rms(result.plants)[-1]]
    s = sim.run(
        scenario_mod.load(result.spec.scenario, [*result.spec.base_overrides(), *worst.overrides()]), progress=False
    ).series
    fig, (ae, au) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    ae.plot(s["t"], s["truth.q1"] - s["drive.y_r"], lw=0.8, color="C3")
    ae.axvspan(*result.scenario.window_s, color="0.92", zorder=0)
    ae.set_ylabel("tracking error, rad")
    values = ", ".join(f"{n.removeprefix('plant.')} {v:.4g}" for n, v in worst.values.items())
    ae.set_title(
        textwrap.fill(
            f"worst plant #{worst.index} ({worst.kind}, RMS "
            f"{float(result.plants[worst.index]['rms_error_rad']):.4g} rad): {values}",
            100,
        ),
        fontsize=8,
    )
    au.plot(s["t"], s["truth.u_applied"], lw=0.5)
    au.set_ylabel("u(v), V")
    au.set_xlabel("t, s")
    save_figure(fig, folder / "worst_plant.png")


def _fmt_stats(stats: dict[str, float], fmt: str, unit: str = "") -> str:
    return ", ".join(f"{k} {format(stats[k], fmt)}{unit}" for k in ("median", "p95", "max"))


def print_summary(summary: CampaignSummary) -> None:
    """The summary as a short table on screen."""
    done, asked = summary["plants"], summary["plants_asked"]
    stopped = [("completed", f"no: {summary['stop_reason']} after {done} of {asked} plants")] if not summary["completed"] else []
    head = (
        "campaign",
        f"{summary['scenario']}, law {summary['law']}: {summary['plants']} plants, +-{100 * float(summary['spread']):g} % "
        f"of {' '.join(str(n).removeprefix('plant.') for n in summary['vary'])} (seed {summary['seed']})",
    )
    wall = ("wall time", f"{float(summary['wall_time_s']):.1f} s on {summary['workers']} workers")
    cpu = summary["plant_cpu_ms"]
    cost = ("CPU per plant", f"{cpu['loop']:.1f} ms in the loop, {cpu['outside']:.1f} ms outside it (on the workers)")
    rows = (
        [*stopped, head, wall]
        if done == 0
        else [  # no plant done: no statistics to show
            *stopped,
            head,
            ("RMS error [rad]", _fmt_stats(summary["rms_error_rad"], ".4g")),
            ("max error [rad]", _fmt_stats(summary["max_error_rad"], ".4g")),
            ("voltage steps", _fmt_stats(summary["voltage_step_rms_v"], ".3g", " V") + " RMS per period"),
            ("voltage > 50 Hz", _fmt_stats(summary["voltage_hf_rms_v"], ".3g", " V") + " RMS"),
            (
                "saturated",
                f"{100 * float(summary['saturated_fraction_in_window']):.2f} % of the window (median plant #{summary['median_plant']})",
            ),
            ("diverged", f"{summary['diverged']} of {done} (worst plant #{summary['worst_plant']})"),
            wall,
            cost,
        ]
    )
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"  {key:<{width}}  {value}")
