"""Acceptance of issue 2 on the in-process closed loop (`flexjoint sim`)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from flexjoint import cli, core
from flexjoint.can.protocol import voltage_on_wire
from flexjoint.runs import scenario, sim
from flexjoint.runs.plant_side import PlantDiverged, PlantSide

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


def test_speed_x_is_the_loops_simulated_seconds_per_wall_second(lab_run: sim.SimResult) -> None:
    """speed_x: simulated seconds over the loop's wall seconds (outputs and figures are not in it),
    the same figure as realtime_factor. Issue 17's bar is 100x on the 2-core machine; the test's limit
    is half of it, for a loaded CI runner."""
    s = lab_run.summary
    assert s["speed_x"] == s["realtime_factor"] == s["simulated_s"] / s["wall_time_s"]
    assert s["simulated_s"] == 20.0 and 0.0 < s["wall_time_s"] < 20.0
    print(f"lab: speed_x {s['speed_x']:.0f} ({s['wall_time_s'] * 1e3:.0f} ms wall for 20 s)")
    assert s["speed_x"] >= 50.0, f"speed_x {s['speed_x']:.1f} (bar 100x, CI limit 50x)"


SHORT = ["scenario.duration_s=2", "scenario.window_start_s=1", "scenario.window_end_s=2"]


@pytest.mark.parametrize(
    "overrides",
    [
        [],
        ["sensors.current_noise_a=0.02", "sensors.current_offset_a=0.013", "sensors.encoder_offset_link=-100000"],
        ["actuator.delay_s=0.0023"],  # a command acts two periods later (three after a SensorAux)
        ["bus.bitrate=125000"],  # 1.08 ms frames: the command acts in a later period
        ["bus.transmission_model=false"],  # at t_k itself
        ["control.rate_hz=2000", "sensors.encoder_cpr_link=1000", "plant.J1=0.002"],
        ["reference.amplitude=3.0", "actuator.supply_v=6", "controller.u_N=6"],  # saturated
    ],
    ids=["lab", "noise-offsets", "dead-time", "slow-bus", "no-transmission", "2kHz", "saturated"],
)
def test_batched_loop_equals_the_per_period_path_bit_for_bit(overrides: list[str]) -> None:
    """The compiled batches (PlantSide.run) against the per-period methods the emulator on a bus
    uses: every series and summary figure equal, to the last bit."""
    s = scenario.load("lab", SHORT + overrides)
    assert PlantSide(s, 1).batched
    fast, slow = sim.run(s, progress=False), sim.run(s, progress=False, batched=False)
    assert fast.series.keys() == slow.series.keys()
    for name, values in fast.series.items():
        np.testing.assert_array_equal(values, slow.series[name], err_msg=name)
    timing = ("wall_time_s", "realtime_factor", "speed_x")
    assert {k: v for k, v in fast.summary.items() if k not in timing} == {
        k: v for k, v in slow.summary.items() if k not in timing
    }
    assert fast.summary["completed"]


def test_a_dead_time_beyond_the_batch_queue_steps_in_python() -> None:
    """0.2 s of dead time is 200 commands pending at 1 kHz, more than the compiled queue holds
    (core.SIM_PENDING_MAX): the run steps every period in Python, and still tracks as it must."""
    s = scenario.load("lab", SHORT + ["actuator.delay_s=0.2"])
    assert not PlantSide(s, 1).batched
    assert PlantSide(scenario.load("lab", SHORT + ["actuator.delay_s=0.05"]), 1).batched
    result = sim.run(s, progress=False)
    assert result.summary["completed"] and len(result.series["t"]) == 2000


def _sides(s: scenario.Scenario, loop_settings: dict[str, object]) -> tuple[PlantSide, core.Loop, PlantSide, core.Loop]:
    def loop() -> core.Loop:
        config = s.drive_config()
        for name, value in loop_settings.items():
            config.set(name, value)
        return core.Loop(config)

    return PlantSide(s, s.periods), loop(), PlantSide(s, s.periods), loop()


def _arrays(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((n, len(core.signal_names())), dtype=np.float32), np.zeros(n, dtype=np.int32)


def test_a_drive_error_ends_a_batch_after_its_period_as_it_ends_the_per_period_loop() -> None:
    """A drive that reads 8-bit ADC codes from a 12-bit ADC: FJ_ERR_RANGE in period 0. The batch stops
    after it, the voltage held recorded and the arm not integrated, exactly as sim's per-period loop."""
    s = scenario.load("lab", SHORT)
    fast, fast_loop, slow, slow_loop = _sides(s, {"sensors.adc_bits": 8})
    signals, status = _arrays(s.periods)
    assert fast.run(fast_loop, 0, 100, signals, status) == 1
    assert status[0] != 0 and fast_loop.status == status[0]
    raw = slow.sample(0)
    u = slow_loop.step(raw.link_counts, raw.motor_counts, raw.current_code)
    slow.command(0, voltage_on_wire(u))
    slow.hold(0)
    assert slow_loop.status == status[0]
    assert np.array_equal(fast.truth[:1], slow.truth[:1]) and fast.applied[0] == slow.applied[0]
    assert fast.plant.state == slow.plant.state == s.x0
    assert fast.power.pending == slow.power.pending and fast.actuator.applied_count == 1


def test_a_state_the_sensors_cannot_read_is_left_to_python_which_says_so() -> None:
    """A diverged arm (a NaN current) is not sampled in compiled code: the batch returns before the
    period, and the per-period sample says the plant diverged (sim ends the run there)."""
    s = scenario.load("lab", SHORT)
    side, loop, _, _ = _sides(s, {})
    signals, status = _arrays(s.periods)
    assert side.run(loop, 0, 10, signals, status) == 10
    side.plant.set_state((*side.plant.state[:4], float("nan")), side.plant.t)
    assert side.run(loop, 10, 20, signals, status) == 10
    with pytest.raises(PlantDiverged, match=r"^the plant diverged in period 10 \(its state is not finite"):
        side.sample(10)


def test_a_diverging_plant_ends_the_run_as_not_completed_with_its_reason_not_a_traceback(tmp_path, capsys) -> None:
    """plant.L = 1e-5 H: an electrical time constant far below the integration step, the integration
    blows up within milliseconds. The run stops there, keeps what ran, says why, exits 1."""
    out = tmp_path / "run"
    code = cli.main(["sim", "lab", "--out", str(out), "--no-progress", "--set", "plant.L=1e-5"])
    assert code == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False and summary["stop_reason"].startswith("the plant diverged in period ")
    assert "Traceback" not in capsys.readouterr().err
    series = np.load(out / "timeseries.npz")
    assert 0 < len(series["t"]) < 1000 and np.all(np.isfinite(series["truth.q1"]))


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
