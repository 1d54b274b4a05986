"""Baselines (issue 2, item 4): the paper's law against lambda off, FLS off and a cascaded PID."""

from __future__ import annotations

import pytest

from flexjoint import cli, compare


@pytest.fixture(scope="module")
def lab_compare() -> dict:
    return compare.run("lab", progress=False)


def test_all_variants_run_and_are_bounded(lab_compare) -> None:
    assert list(lab_compare) == list(compare.VARIANTS)
    for label, result in lab_compare.items():
        assert result.summary["bounded"], label


def test_variants_really_differ(lab_compare) -> None:
    law = lab_compare["adaptive fuzzy backstepping"].series
    no_fls = lab_compare["FLS off (ablation)"].series
    pid = lab_compare["cascaded PID"].series
    assert law["drive.theta5_norm"][-1] > 0.0
    assert no_fls["drive.theta5_norm"].max() == 0.0
    assert lab_compare["without saturation compensation"].series["drive.lambda"].max() == 0.0
    assert abs(law["drive.lambda"]).max() > 0.0
    assert (abs(pid["drive.u"] - law["drive.u"])).max() > 1.0


def test_pid_baseline_is_a_real_contender(lab_compare) -> None:
    """A straw man proves nothing: the tuned PID must track the lab arm too (tools/tune_pid.py)."""
    assert lab_compare["cascaded PID"].summary["rms_error_rad"] < 0.05


def test_table_and_files(tmp_path, lab_compare) -> None:
    compare.write(tmp_path, "lab", lab_compare)
    text = (tmp_path / "compare.md").read_text()
    for label in compare.VARIANTS:
        assert label in text
    assert (tmp_path / "compare.png").stat().st_size > 10_000


def test_cli_rejects_bad_settings_before_running(capsys) -> None:
    assert cli.main(["compare", "lab", "--set", "pid.kp_current=-1", "--no-progress"]) == 2
    assert "pid.kp_current" in capsys.readouterr().err
