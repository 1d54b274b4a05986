"""The timing model (timing.py): frame transmission at the bitrate, the power stage's dead time."""

from __future__ import annotations

import numpy as np
import pytest

from flexjoint.can.busload import frame_bits_worst
from flexjoint.can.protocol import Cmd
from flexjoint.plant.arm import Plant
from flexjoint.plant.sensors import Actuator
from flexjoint.plant.timing import PowerStage, Timing, period_frames
from flexjoint.runs import scenario, sim
from flexjoint.runs.scenario import ScenarioError

SHORT = ["scenario.duration_s=2", "scenario.window_start_s=1", "scenario.window_end_s=2"]


def timing(*overrides: str) -> Timing:
    return scenario.load("lab", list(overrides)).timing()


def test_period_frames_are_the_protocols_exchange() -> None:
    assert period_frames(0, lockstep=True) == (Cmd.SENSOR, Cmd.SENSOR_AUX, Cmd.SYNC)
    assert period_frames(3, lockstep=True) == (Cmd.SENSOR, Cmd.SYNC)
    assert period_frames(10, lockstep=False) == (Cmd.SENSOR, Cmd.SENSOR_AUX)
    assert period_frames(11, lockstep=False) == (Cmd.SENSOR,)


def test_a_frame_takes_its_worst_case_length_at_the_bitrate() -> None:
    assert frame_bits_worst(8) == 135
    assert timing().frame_s == pytest.approx(135e-6)
    assert timing("bus.bitrate=500000").frame_s == pytest.approx(270e-6)
    assert timing("bus.transmission_model=false").frame_s == 0.0


def test_the_command_arrives_after_the_frames_before_it_and_its_own() -> None:
    t = timing()
    assert t.command_offset_s(1) == pytest.approx(3 * 135e-6)  # Sensor, Sync, VoltageCmd
    assert t.command_offset_s(10) == pytest.approx(4 * 135e-6)  # with SensorAux
    assert timing("bus.transmission_model=false").command_offset_s(10) == 0.0


def stage(delay_s: float = 0.0, frame: bool = False) -> tuple[PowerStage, Plant]:
    sc = scenario.load("lab", [f"actuator.delay_s={delay_s}", f"bus.transmission_model={'true' if frame else 'false'}"])
    plant = Plant(sc.plant, x0=(0.0, 0.0, 0.0, 0.0, 0.0), substep_s=2.5e-4)
    return PowerStage(Actuator(12.0), sc.timing()), plant


def test_without_delays_a_command_holds_for_the_whole_period() -> None:
    power, plant = stage()
    reference = Plant(plant.params, x0=plant.state, substep_s=2.5e-4)
    power.command(0, 0.0, 5.0)
    power.advance(plant, 0)
    reference.advance(5.0, 1e-3)
    assert plant.state == reference.state
    assert power.applied == 5.0


def test_a_command_switches_the_voltage_inside_the_period() -> None:
    power, plant = stage(delay_s=4e-4)
    reference = Plant(plant.params, x0=plant.state, substep_s=2.5e-4)
    power.command(0, 1e-4, 6.0)  # arrives at 0.1 ms, acts at 0.5 ms
    power.advance(plant, 0)
    reference.advance(0.0, 5e-4)
    reference.advance(6.0, 5e-4)
    assert plant.state == pytest.approx(reference.state, rel=1e-12, abs=1e-15)
    assert power.applied == 6.0


def test_a_dead_time_longer_than_a_period_acts_in_a_later_period_in_order() -> None:
    power, plant = stage(delay_s=1.5e-3)
    power.command(0, 0.0, 3.0)
    power.command(1, 0.0, -3.0)
    power.advance(plant, 0)
    assert power.applied == 0.0  # nothing yet
    power.advance(plant, 1)
    assert power.applied == 3.0  # the first command, from 1.5 ms
    power.advance(plant, 2)
    assert power.applied == -3.0  # the second, from 2.5 ms


def test_saturation_and_the_watchdog_stop() -> None:
    power, plant = stage()
    power.command(0, 0.0, 40.0)
    power.advance(plant, 0)
    assert power.applied == 12.0 and power.actuator.saturated_count == 1
    power.command(1, 5e-4, 1.0)
    power.stop()  # no command: no voltage, and nothing pending
    power.advance(plant, 1)
    assert power.applied == 0.0


def test_the_delays_act_on_the_closed_loop_but_lab_still_tracks() -> None:
    base = sim.run(scenario.load("lab", SHORT + ["bus.transmission_model=false"]), progress=False).series
    slow = sim.run(scenario.load("lab", SHORT + ["actuator.delay_s=0.0005"]), progress=False)
    assert not np.array_equal(base["truth.q1"], slow.series["truth.q1"])
    assert slow.summary["bounded"] and slow.summary["rms_error_rad"] < 0.05


@pytest.mark.parametrize(
    "override, message",
    [
        ("actuator.delay_s=-1e-3", "actuator.delay_s"),
        ("bus.bitrate=5", "bus.bitrate"),
        ("bus.bitrate=2000000", "bus.bitrate"),
        ("bus.bitrate=1e6", "bus.bitrate"),
        ("bus.transmission_model=1", "bus.transmission_model"),
    ],
)
def test_bad_timing_settings_are_refused(override: str, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        scenario.load("lab", [override])
