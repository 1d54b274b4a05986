"""Acceptance of issue 2 on the in-process closed loop (`flexjoint sim`)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from flexjoint import cli
from flexjoint.runs import scenario, sim

REQUIRED_FIELDS = (
    "scenario",
    "duration_s",
    "control_rate_hz",
    "rms_error_rad",
    "max_error_rad",
    "window_s",
    "saturated_fraction",
    "max_abs_voltage_v",
    "bounded",
    "theta_norms",
)


def test_lab_tracks_within_the_bar(lab_run: sim.SimResult) -> None:
    s = lab_run.summary
    assert s["completed"] and s["bounded"]
    assert s["control_rate_hz"] == 1000.0
    assert s["window_s"] == [5.0, 20.0]
    assert s["rms_error_rad"] <= 0.025
    assert s["max_error_rad"] < 0.05
    applied = lab_run.series["truth.u_applied"]
    assert np.max(np.abs(applied)) <= 12.0
    assert np.max(np.abs(lab_run.series["drive.u"])) <= 12.0  # the drive itself never asks for more
    assert s["tracks"] is True


def test_paper_runs_to_the_end_and_says_it_cannot_track(paper_run: sim.SimResult) -> None:
    s = paper_run.summary
    assert s["completed"] and s["bounded"]
    assert all(np.all(np.isfinite(v)) for v in paper_run.series.values())
    assert s["tracks"] is False
    assert s["rms_error_rad"] > 0.5  # NOTES.md: 0.716 rad with the physical sign
    assert s["saturated_fraction"] > 0.95
    need = s["tracking_needs"]["peak_voltage_v"]
    assert 780.0 < need < 830.0  # NOTES.md: about 804 V
    assert "804 V" in s["verdict"] and "10 V" in s["verdict"]


def test_summary_has_the_documented_fields(lab_run: sim.SimResult) -> None:
    for key in REQUIRED_FIELDS:
        assert key in lab_run.summary, key
    assert set(lab_run.summary["theta_norms"]) == {"theta2", "theta4", "theta5"}


def test_lab_simulates_at_least_5x_faster_than_real_time() -> None:
    s = scenario.load("lab")
    t0 = time.perf_counter()
    result = sim.run(s, progress=False)
    wall = time.perf_counter() - t0
    factor = s.duration_s / wall
    print(f"lab: {s.duration_s:g} s simulated in {wall:.2f} s wall = {factor:.1f}x real time")
    assert result.summary["completed"]
    assert factor >= 5.0


def test_plant_override_changes_the_arm_not_the_drive() -> None:
    s = scenario.load("lab", ["plant.Kt=0.025"])
    assert s.plant.Kt == 0.025
    assert s["nominal.Kt"] == pytest.approx(0.03)
    assert s.drive_settings()["nominal.Kt"] == pytest.approx(0.03)


def test_overrides_reach_the_drive() -> None:
    s = scenario.load("lab", ["controller.c1=40", "reference.amplitude=0.5", "control.rate_hz=2000"])
    cfg = s.drive_config()
    assert cfg.get("controller.c1") == 40.0
    assert cfg.get("reference.amplitude") == 0.5
    assert cfg.get("control.rate_hz") == 2000.0


def test_cli_writes_summary_series_and_figures(tmp_path) -> None:
    out = tmp_path / "run"
    code = cli.main(
        ["sim", "lab", "--out", str(out), "--no-progress", "--set", "scenario.duration_s=6", "--set", "scenario.window_end_s=6"]
    )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["duration_s"] == 6.0
    for name in summary["figures"]:
        assert (out / name).stat().st_size > 10_000  # a real picture, not an empty file
    series = np.load(out / "timeseries.npz")
    assert len(series["t"]) == 6000
    assert {"truth.q1", "drive.u", "drive.y_r", "truth.u_applied"} <= set(series.files)
    rerun = scenario.load(str(out / "scenario.toml"))  # the resolved scenario runs as it is
    assert rerun.values == scenario.load("lab", ["scenario.duration_s=6", "scenario.window_end_s=6"]).values


@pytest.mark.parametrize(
    "override, message",
    [
        ("controller.c1=-1", "controller.c1"),
        ("controller.zeta=nan", "controller.zeta"),
        ("controller.discretisation=rk4", "controller.discretisation"),
        ("control.rate_hz=20", "unstable"),
        ("plant.J1=0", "plant.J1"),
        ("plant.J7=1", "unknown setting"),
        ("scenario.window_end_s=99", "window"),
    ],
)
def test_invalid_settings_fail_cleanly_and_write_nothing(tmp_path, capsys, override: str, message: str) -> None:
    out = tmp_path / "never"
    code = cli.main(["sim", "lab", "--out", str(out), "--no-progress", "--set", override])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # not even a temporary folder is left behind
