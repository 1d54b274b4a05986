"""``flexjoint tune`` (issue 12, item 4): an Optuna study over a fixed plant set, resumable, best.toml."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest

from cli_checks import fails_cleanly
from flexjoint import cli
from flexjoint.runs import campaign, scenario, tune

SHORT = ["--set", "scenario.duration_s=3", "--set", "scenario.window_start_s=1", "--set", "scenario.window_end_s=3"]
CHEAP = [
    "--law",
    "pid",
    "--plants",
    "1",
    "--corners",
    "1",
    "--workers",
    "1",
    "--no-progress",
    *SHORT,
    "--set",
    "pid.kd_motor=0.3",
]  # not lab.toml's 0.2615, so every trial's gains differ from lab's


def _tune(out: Path, storage: str, trials: int, *args: str) -> int:
    return cli.main(["tune", "lab", *CHEAP, "--trials", str(trials), "--storage", storage, "--out", str(out), *args])


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> tuple[Path, str]:
    """Two calls on one sqlite storage: 2 trials, then 1 more."""
    folder = tmp_path_factory.mktemp("tune")
    storage = f"sqlite:///{folder / 'study.db'}"
    assert _tune(folder / "out", storage, 2) == 0
    assert _tune(folder / "out", storage, 1) == 0
    return folder / "out", storage


def test_search_space_covers_the_shipped_gains() -> None:
    lab = scenario.load("lab")
    for law, gains in tune.SEARCH_SPACE.items():
        for g in gains:
            assert g.low < float(lab[g.name]) < g.high, (law, g.name)  # type: ignore[arg-type]
            scenario.load("lab", [f"{g.name}={g.low}"])  # the drive accepts both ends
            scenario.load("lab", [f"{g.name}={g.high}"])


def test_cost_is_finite_when_plants_diverge() -> None:
    summary = {
        "rms_error_rad": {"p95": math.inf},
        "voltage_step_rms_v": {"p95": math.inf},
        "diverged": 2,
        "saturated_fraction_in_window": 0.5,
    }
    assert tune.cost(summary, 0.02, 12.0) == pytest.approx(campaign.DIVERGED_RMS_RAD + 0.02 * 24.0 + 2.0 + 0.5)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--storage", "sqlite:////nonexistent/dir/x.db"], "--storage"),
        (["--storage", "bogus://"], "--storage"),
        (["--law", "lqr"], "--law"),
        (["--trials", "0"], "--trials"),
        (["--sampler", "random"], "--sampler"),
        (["--spread", "1.2"], "--spread"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, args: list[str], message: str) -> None:
    out = tmp_path / "never"
    fails_cleanly(["tune", "lab", "--trials", "1", "--no-progress", "--out", str(out), *args], out, capsys, message)


@pytest.mark.slow
def test_a_rerun_adds_trials_to_the_study(study) -> None:
    import optuna

    out, storage = study
    s = optuna.load_study(study_name="lab-pid", storage=storage)
    assert len(s.trials) == 3
    lab = scenario.load("lab", ["pid.kd_motor=0.3"])
    assert s.trials[0].params == {g.name: float(lab[g.name]) for g in tune.SEARCH_SPACE["pid"]}  # the shipped gains first
    assert s.user_attrs["plant_seed"] == 1000 and s.user_attrs["evaluation_seed"] == 1
    assert s.user_attrs["plants"] == 1 and s.user_attrs["corners"] == 1 and s.user_attrs["law"] == "pid"
    assert len((out / "trials.csv").read_text().splitlines()) == 4
    assert (out / "history.png").stat().st_size > 1000


@pytest.mark.slow
def test_best_toml_loads_with_set_file_and_sets_the_gains(study) -> None:
    out, _ = study
    best = out / "best.toml"
    text = best.read_text()
    assert "seed 1000" in text and "spread 0.3" in text and "cost" in text
    assert text.startswith("# completed: true (1 of 1 trials of this call completed)")  # the second call's
    gains = tomllib.loads(text)["pid"]
    tuned = scenario.load("lab", overlays=[best])
    assert all(tuned[f"pid.{k}"] == v for k, v in gains.items())
    lab = scenario.load("lab")
    assert any(tuned[f"pid.{k}"] != lab[f"pid.{k}"] for k in gains)


@pytest.mark.slow
def test_a_study_resumed_with_another_plant_set_is_refused(study, capsys) -> None:
    out, storage = study
    assert _tune(out, storage, 1, "--seed", "5") == 2
    assert "plant_seed" in capsys.readouterr().err
