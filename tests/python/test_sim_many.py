"""``sim.run_many`` (issue 17, item 3): many arms of one scenario stepped together by one compiled call
per batch of periods, each arm scored exactly as its run alone (``sim.run``) scores it."""

from __future__ import annotations

import dataclasses

import pytest

from flexjoint.runs import campaign, scenario, sim
from flexjoint.runs.plant_side import PlantSide
from flexjoint.runs.summary import TrackingMetrics

SHORT = ("scenario.duration_s=3", "scenario.window_start_s=1", "scenario.window_end_s=3")


def _arms(items: tuple[str, ...] = (), plants: int = 4, seed: int = 3) -> list[scenario.Scenario]:
    spec = campaign.CampaignSpec("lab", (*SHORT, *items), plants=plants, seed=seed, corners=1, with_nominal=True)
    base = scenario.load("lab", spec.base_overrides())
    return [campaign.arm_scenario(base, d.values) for d in spec.draws(base)]


def _alone(s: scenario.Scenario) -> dict[str, object]:
    summary = sim.run(s, progress=False).summary
    return {key: summary[key] for key in TrackingMetrics.__annotations__}  # type: ignore[literal-required]


@pytest.mark.parametrize("items", [(), ("sensors.current_noise_a=0.02", "sensors.seed=7"), ('control.law="pid"',)])
def test_arms_stepped_together_score_as_each_alone(items: tuple[str, ...]) -> None:
    arms = _arms(items)
    many = sim.run_many(arms)
    assert [dict(m) for m in many.metrics] == [_alone(s) for s in arms]
    assert len({m["rms_error_rad"] for m in many.metrics}) == len(arms)  # each arm its own run, not copies of one
    assert all(m["bounded"] for m in many.metrics)
    assert 0.0 < many.loop_cpu_s <= many.cpu_s


def test_the_noise_is_the_one_each_arm_draws_alone() -> None:
    quiet, noisy = sim.run_many(_arms()), sim.run_many(_arms(("sensors.current_noise_a=0.05",)))
    assert all(q["rms_error_rad"] != n["rms_error_rad"] for q, n in zip(quiet.metrics, noisy.metrics, strict=True))


def test_a_scenario_the_batch_does_not_fit_runs_each_arm_alone() -> None:
    arms = _arms(("actuator.delay_s=0.1",), plants=2)  # 100 periods of dead time: more than the compiled queue holds
    assert not PlantSide(arms[0], 0).batched
    assert [dict(m) for m in sim.run_many(arms).metrics] == [_alone(s) for s in arms]


def test_an_arm_the_sensors_cannot_read_diverges_as_it_diverges_alone() -> None:
    arms = _arms(plants=1)
    arms[1] = campaign.arm_scenario(arms[1], {"plant.L": 1e-5})  # its current goes NaN: the batch leaves it to Python
    alone = sim.run(arms[1], progress=False).summary
    assert alone["completed"] is False and "diverged" in str(alone["stop_reason"])
    many = sim.run_many(arms).metrics
    assert not many[1]["bounded"] and repr(dict(many[1])) == repr(_alone(arms[1]))  # NaN scores: compared as text
    assert many[0]["bounded"]


def test_scenarios_that_differ_beyond_their_arm_are_refused() -> None:
    arms = _arms(plants=1)
    other = dataclasses.replace(arms[1], values={**arms[1].values, "controller.c1": 9.0})
    with pytest.raises(ValueError, match="more than their arm"):
        sim.run_many([arms[0], other])
