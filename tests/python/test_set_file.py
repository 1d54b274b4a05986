"""``--set-file FILE``: TOML overlays between the scenario and the ``--set`` items (issue 12)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cli_checks import fails_cleanly
from flexjoint import cli
from flexjoint.runs import compare, outputs, scenario


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_overlays_apply_in_order_and_set_wins(tmp_path) -> None:
    first = _write(tmp_path / "a.toml", "[pid]\nkp_link = 0.2\nki_link = 5.0\n[plant]\nJ1 = 0.005\n")
    second = _write(tmp_path / "b.toml", "[pid]\nki_link = 6.0\n")
    s = scenario.load("lab", ["pid.kp_link=0.3"], [first, second])
    assert s["pid.kp_link"] == 0.3  # --set wins
    assert s["pid.ki_link"] == 6.0  # the later overlay wins
    assert s.plant.J1 == 0.005
    assert s["pid.kd_link"] == scenario.load("lab")["pid.kd_link"]  # the rest stays the scenario's
    assert s.drive_config().get("pid.ki_link") == pytest.approx(6.0)


@pytest.mark.parametrize(
    "text, message",
    [
        (None, "No such file"),
        ("[pid\nkp_link = 1", "--set-file"),
        ("[pid]\nkp_lnk = 1.0\n", "unknown setting 'pid.kp_lnk'"),
        ("[pid]\nkp_current = -1.0\n", "pid.kp_current"),
    ],
)
def test_a_bad_overlay_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, text: str | None, message: str) -> None:
    overlay = tmp_path / "overlay.toml"
    if text is not None:
        overlay.write_text(text)
    out = tmp_path / "never"
    fails_cleanly(["sim", "lab", "--set-file", str(overlay), "--out", str(out), "--no-progress"], out, capsys, message)


def test_cli_sim_uses_the_overlay(tmp_path) -> None:
    overlay = _write(tmp_path / "short.toml", "[scenario]\nduration_s = 2.0\nwindow_start_s = 1.0\nwindow_end_s = 2.0\n")
    out = tmp_path / "run"
    assert (
        cli.main(
            ["sim", "lab", "--set-file", str(overlay), "--set", "scenario.window_start_s=0.5", "--out", str(out), "--no-progress"]
        )
        == 0
    )
    rerun = scenario.load(str(out / "scenario.toml"))
    assert rerun.duration_s == 2.0 and rerun.window_s == (0.5, 2.0)


def test_an_overlay_can_add_compare_rows_and_they_survive_scenario_toml(tmp_path) -> None:
    overlay = _write(tmp_path / "rows.toml", '[[compare.variants]]\nlabel = "stiff c1"\nset = ["controller.c1=40"]\n')
    rows = compare.variants("lab", overlays=[overlay])
    assert rows[: len(compare.VARIANTS)] == compare.VARIANTS
    assert rows[-1] == ("stiff c1", ("controller.c1=40",))
    s = scenario.load("lab", overlays=[overlay])
    again = scenario.load(str(_write(tmp_path / "resolved.toml", outputs.scenario_toml(s))))
    assert again.variants == s.variants and again.values == s.values
    bad = _write(tmp_path / "bad.toml", '[[compare.variants]]\nlabel = "x"\n')
    with pytest.raises(scenario.ScenarioError, match="compare.variants"):
        scenario.load("lab", overlays=[bad])
