"""Baselines (issues 2 and 12): the robust law against frozen adaptation, lambda off, the paper's exact law and
a tuned cascaded PID."""

from __future__ import annotations

import pytest

from flexjoint import cli
from flexjoint.runs import compare


@pytest.fixture(scope="module")
def lab_compare() -> dict:
    return compare.run("lab", progress=False)


def test_all_variants_run_and_are_bounded(lab_compare) -> None:
    assert list(lab_compare) == [label for label, _ in compare.VARIANTS]
    for label, result in lab_compare.items():
        assert result.summary["bounded"], label


def test_variants_really_differ(lab_compare) -> None:
    law = lab_compare["robust law (tuned)"].series
    no_fls = lab_compare["adaptation frozen (theta = 0)"].series
    pid = lab_compare["cascaded PID (tuned)"].series
    assert law["drive.theta5_norm"][-1] > 0.0
    assert no_fls["drive.theta5_norm"].max() == 0.0
    assert abs(lab_compare["without saturation compensation"].series["drive.lambda"]).max() == 0.0
    assert abs(lab_compare["the paper's exact law (gains P1)"].series["drive.lambda"]).max() > 0.0
    assert (abs(pid["drive.u"] - law["drive.u"])).max() > 1.0


def test_pid_baseline_is_a_real_contender(lab_compare) -> None:
    """A straw man proves nothing: the tuned PID must track the lab arm too (flexjoint tune --law pid)."""
    assert lab_compare["cascaded PID (tuned)"].summary["rms_error_rad"] < 0.01


def test_the_paper_row_reproduces_issue_2(lab_compare) -> None:
    """The paper's exact law with P1 on lab: RMS 0.0232 rad (issue 2, NOTES.md), within 0.5 %.

    The law chatters between the rails, so its RMS follows the last bits of its inputs: y_r from
    libm's sinf at a float t gave 0.023156, from the exact phase of fj_reference 0.023114 (the two
    differ by about 1e-6 rad); picolibc's and glibc's sinf already made u differ in most steps."""
    assert lab_compare["the paper's exact law (gains P1)"].summary["rms_error_rad"] == pytest.approx(0.0232, rel=0.005)


def test_adaptation_pays_off_on_the_nominal_arm(lab_compare) -> None:
    frozen = lab_compare["adaptation frozen (theta = 0)"].summary["rms_error_rad"]
    assert lab_compare["robust law (tuned)"].summary["rms_error_rad"] * 2.0 < frozen


def test_table_and_files(tmp_path, lab_compare) -> None:
    compare.write(tmp_path, "lab", lab_compare)
    text = (tmp_path / "compare.md").read_text()
    for label, overrides in compare.VARIANTS:
        assert label in text and " ".join(overrides) in text
    assert (tmp_path / "compare.png").stat().st_size > 10_000


def test_cli_rejects_bad_settings_before_running(capsys) -> None:
    assert cli.main(["compare", "lab", "--set", "pid.kp_current=-1", "--no-progress"]) == 2
    assert "pid.kp_current" in capsys.readouterr().err
