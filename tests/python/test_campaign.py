"""``flexjoint campaign`` (issue 12, item 3): Monte-Carlo robustness on Dask."""

from __future__ import annotations

import json
import math
import socket
from pathlib import Path

import numpy as np
import pytest

from cli_checks import fails_cleanly
from flexjoint import cli
from flexjoint.runs import campaign, compare, scenario

SHORT = ["--set", "scenario.duration_s=3", "--set", "scenario.window_start_s=1", "--set", "scenario.window_end_s=3"]
SHORT_ITEMS = tuple(SHORT[1::2])


def _run(tmp_path: Path, name: str, *args: str) -> dict:
    out = tmp_path / name
    assert (
        cli.main(["campaign", "lab", "--plants", "4", "--corners", "2", *SHORT, "--out", str(out), "--no-progress", *args]) == 0
    )
    return json.loads((out / "campaign.json").read_text())


def _without_run_facts(data: dict) -> dict:
    return {**data, "summary": {k: v for k, v in data["summary"].items() if k not in ("workers", "wall_time_s", "plant_cpu_ms")}}


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory) -> dict:
    return _run(tmp_path_factory.mktemp("one"), "c", "--workers", "1")


def test_draws_are_seeded_uniform_in_the_box_and_corners_are_corners() -> None:
    spec = campaign.CampaignSpec("lab", SHORT_ITEMS, plants=50, spread=0.2, seed=7, vary=("F1",), corners=6, with_nominal=True)
    base = scenario.load("lab", SHORT_ITEMS)
    draws = spec.draws(base)
    assert [d.index for d in draws] == list(range(57))
    assert [d.kind for d in draws] == ["random"] * 50 + ["corner"] * 6 + ["nominal"]
    assert spec.varied == (*campaign.DEFAULT_VARIED, "plant.F1")
    ratio = np.array([[d.values[n] / base.number(n) for n in spec.varied] for d in draws])
    assert np.all(np.abs(ratio[:50] - 1.0) <= 0.2) and np.ptp(ratio[:50]) > 0.3
    corners = ratio[50:56]
    assert np.allclose(np.abs(corners - 1.0), 0.2)
    assert len({tuple(np.sign(c - 1.0)) for c in corners}) == 6  # distinct
    assert np.allclose(ratio[56], 1.0)
    assert spec.draws(base) == draws  # the seed fixes them
    assert campaign.CampaignSpec("lab", plants=50, seed=8).draws(base) != campaign.CampaignSpec("lab", plants=50, seed=7).draws(
        base
    )


def test_an_arm_is_the_scenario_load_gives_for_its_items() -> None:
    spec = campaign.CampaignSpec("lab", SHORT_ITEMS, plants=3, spread=0.3, seed=2, vary=("F1", "N"), corners=2, with_nominal=True)
    base = scenario.load("lab", spec.base_overrides())
    for draw in spec.draws(base):
        assert campaign.arm_scenario(base, draw.values) == scenario.load("lab", [*spec.base_overrides(), *draw.overrides()])
    with pytest.raises(scenario.ScenarioError, match="plant.R"):
        campaign.arm_scenario(base, {"plant.R": -1.0})


def test_a_chunk_gives_each_arm_the_record_it_gets_alone() -> None:
    """The same draws through both paths: one task per arm (``run_plant``, ``sim.run``) and one task for
    them all (``run_plants``, ``sim.run_many``) give equal records, bit for bit."""
    spec = campaign.CampaignSpec("lab", (*SHORT_ITEMS, "sensors.current_noise_a=0.01"), plants=4, corners=2, with_nominal=True)
    base, draws = campaign.prepare(spec)
    chunk = campaign.run_plants(spec.scenario, spec.base_overrides(), [d.values for d in draws])
    alone = [campaign.run_plant(spec.scenario, [*spec.base_overrides(), *d.overrides()]) for d in draws]
    assert chunk.metrics == alone
    assert [campaign._record(d, m) for d, m in zip(draws, chunk.metrics, strict=True)] == [
        campaign._record(d, m) for d, m in zip(draws, alone, strict=True)
    ]
    assert 0.0 < chunk.loop_cpu_s <= chunk.cpu_s


def test_default_chunks_keep_every_worker_busy() -> None:
    assert campaign.default_chunk(200, 2) == 25 and campaign.default_chunk(47, 2) == 6
    assert campaign.default_chunk(2000, 2) == campaign.CHUNK_MAX and campaign.default_chunk(3, 8) == 1


def test_quantiles_count_nan_as_inf() -> None:
    assert campaign.quantile([1.0, 2.0, 3.0], 0.5) == 2.0
    assert campaign.quantile([1.0, 2.0, 3.0, 4.0], 0.95) == pytest.approx(np.percentile([1, 2, 3, 4], 95))
    stats = campaign.spread_stats([0.01, 0.02, math.nan])
    assert stats["median"] == 0.02 and stats["p95"] == math.inf and stats["max"] == math.inf


@pytest.mark.parametrize(
    "args, message",
    [
        (["--spread", "0"], "--spread"),
        (["--spread", "1"], "--spread"),
        (["--plants", "0"], "at least one plant"),
        (["--vary", "plant.preset"], "not a plant parameter"),
        (["--vary", "controller.c1"], "not a plant parameter"),
        (["--law", "lqr"], "--law"),
        (["--corners", "300"], "--corners"),
        (["--set", "controller.c1=-1"], "controller.c1"),
        (["--set", "plant.R=0", "--spread", "0.1"], "plant.R"),
        (["--workers", "0"], "--workers"),
        (["--chunk", "0"], "--chunk"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, args: list[str], message: str) -> None:
    out = tmp_path / "never"
    fails_cleanly(["campaign", "lab", "--out", str(out), "--no-progress", *args], out, capsys, message)


@pytest.mark.slow
def test_an_unreachable_scheduler_is_exit_2(tmp_path, capsys, monkeypatch) -> None:
    with socket.socket() as s:  # a local port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(campaign, "CONNECT_TIMEOUT_S", 1.0)
    out = tmp_path / "never"
    fails_cleanly(
        ["campaign", "lab", "--plants", "1", "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(out), "--no-progress"],
        out,
        capsys,
        "--scheduler",
    )


@pytest.mark.slow
def test_the_result_does_not_depend_on_the_worker_count_or_the_chunk_size(tmp_path, one_worker) -> None:
    two = _run(tmp_path, "two", "--workers", "2")
    assert two["summary"]["workers"] == 2 and one_worker["summary"]["workers"] == 1
    assert _without_run_facts(two) == _without_run_facts(one_worker)
    for chunk in ("1", "4"):  # 6 tasks of one arm; 2 tasks of 4 and 2 arms
        assert _without_run_facts(_run(tmp_path, f"chunk{chunk}", "--workers", "2", "--chunk", chunk)) == _without_run_facts(
            one_worker
        )
    cost = one_worker["summary"]["plant_cpu_ms"]
    assert cost["loop"] > 0.0 and cost["outside"] > 0.0
    plants = one_worker["plants"]
    assert [p["index"] for p in plants] == list(range(6)) and [p["corner"] for p in plants] == [False] * 4 + [True] * 2
    assert all(p["bounded"] and not p["diverged"] for p in plants)
    assert one_worker["summary"]["diverged"] == 0 and one_worker["summary"]["plants"] == 6
    for name in ("campaign.csv", "rms_vs_params.png", "rms_hist.png", "worst_plant.png"):
        assert (tmp_path / "two" / name).stat().st_size > 300, name


@pytest.mark.slow
def test_a_ninth_varied_parameter_gets_its_panel(tmp_path) -> None:
    """9 varied parameters on a grid of 4 columns: 12 cells, 3 spare (hidden), the figures written."""
    data = _run(tmp_path, "vary", "--vary", "F1", "--plants", "1", "--corners", "0", "--workers", "1")
    assert data["summary"]["vary"][-1] == "plant.F1" and len(data["summary"]["vary"]) == 9
    assert (tmp_path / "vary" / "rms_vs_params.png").stat().st_size > 300


@pytest.mark.slow
def test_an_existing_scheduler_runs_it(tmp_path, one_worker) -> None:
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        there = _run(tmp_path, "there", "--scheduler", cluster.scheduler_address)
    assert _without_run_facts(there) == _without_run_facts(one_worker)


@pytest.mark.slow
def test_compare_adds_the_campaign_columns(tmp_path) -> None:
    out = tmp_path / "cmp"
    assert (
        cli.main(["compare", "lab", *SHORT, "--campaign-plants", "2", "--workers", "2", "--out", str(out), "--no-progress"]) == 0
    )
    data = json.loads((out / "compare.json").read_text())
    assert list(data) == [label for label, _ in compare.VARIANTS]
    for row in data.values():
        assert row["campaign"]["plants"] == 2 and row["campaign"]["seed"] == 1
        assert set(row["campaign"]["rms_error_rad"]) == {"median", "p95", "max"}
    assert "p95 RMS over 2 plants" in (out / "compare.md").read_text()


def test_compare_checks_the_campaign_before_running(tmp_path, capsys) -> None:
    out = tmp_path / "never"
    fails_cleanly(
        ["compare", "lab", "--campaign-plants", "2", "--spread", "2", "--out", str(out), "--no-progress"], out, capsys, "--spread"
    )
