"""The physical half of every closed loop: the true arm, its sensors, the power stage in front of it,
and the record of what really happened. ``sim`` (the C core in process) and the emulator on a bus
(``runs.emulator``) both drive one ``PlantSide``, so they sample, hold and integrate alike by
construction; the bit-exact test of sim against ``hil --lockstep`` checks the rest (the bus).

Per control period k: ``sample(k)`` records the true state at t_k and reads the sensors;
``command(k, v)`` hands a voltage request to the power stage (timed by the bus, ``plant.timing``);
``advance(k)`` integrates the arm to t_{k+1} under the held voltage; ``series(steps)`` gives the
time axis and the truth of the periods run.
"""

from __future__ import annotations

import numpy as np

from flexjoint.plant.arm import Plant
from flexjoint.plant.sensors import Actuator, RawSample, Sensors
from flexjoint.plant.timing import PowerStage
from flexjoint.runs.scenario import Scenario

TRUTH_NAMES = ("q1", "q1_dot", "q2", "q2_dot", "i")
"""The arm's state (eq. (1)), as ``truth.<name>`` in a run's series."""


class PlantSide:
    """Arm, sensors, actuator and power stage of ``scenario``, recording ``periods`` periods."""

    def __init__(self, scenario: Scenario, periods: int) -> None:
        self.scenario = scenario
        self.plant = Plant(scenario.plant, x0=scenario.x0, substep_s=scenario.substep_s)
        self.sensors = Sensors(scenario.sensors)
        self.actuator = Actuator(scenario.actuator.supply_v)
        self.timing = scenario.timing()
        self.power = PowerStage(self.actuator, self.timing)
        self.Ts = 1.0 / scenario.rate_hz
        # np.full writes every page now (np.zeros maps them lazily: a page fault each 4 KiB later,
        # inside the loop, and a page fault is a host round trip in a UML guest).
        self.truth = np.full((periods, len(TRUTH_NAMES)), 0.0)
        self.applied = np.full(periods, 0.0)

    def sample(self, k: int) -> RawSample:
        """Period k starts: the true state is recorded and the sensors read it."""
        x = self.plant.state
        self.truth[k] = x
        return self.sensors.sample(x)

    def command(self, k: int, v: float, offset_s: float | None = None) -> None:
        """A voltage request of period k reaching the power stage ``offset_s`` after t_k (default:
        when the lockstep exchange of period k delivers it, ``Timing.command_offset_s``)."""
        self.power.command(k, self.timing.command_offset_s(k) if offset_s is None else offset_s, v)

    def stop(self) -> None:
        """The power stage's own watchdog: no command, no voltage."""
        self.power.stop()

    def advance(self, k: int) -> None:
        """Integrates period k (t_k to t_{k+1}); records the voltage held at its end."""
        self.power.advance(self.plant, k)
        self.applied[k] = self.power.applied

    def hold(self, k: int) -> None:
        """The run ends in period k without integrating it (a drive fault): records the voltage held."""
        self.applied[k] = self.power.applied

    def series(self, steps: int) -> dict[str, np.ndarray]:
        """``t``, ``truth.*`` and ``truth.u_applied`` of the first ``steps`` periods."""
        s: dict[str, np.ndarray] = {"t": np.arange(steps) * self.Ts}
        for j, name in enumerate(TRUTH_NAMES):
            s[f"truth.{name}"] = self.truth[:steps, j]
        s["truth.u_applied"] = self.applied[:steps]
        return s
