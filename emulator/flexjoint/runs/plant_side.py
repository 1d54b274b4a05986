"""The physical half of every closed loop: the true arm, its sensors, the power stage in front of it,
and the record of what really happened. ``sim`` (the C core in process) and the emulator on a bus
(``runs.emulator``) both drive one ``PlantSide``, so they sample, hold and integrate alike by
construction; the bit-exact test of sim against ``hil --lockstep`` checks the rest (the bus).

Per control period k: ``sample(k)`` records the true state at t_k and reads the sensors;
``command(k, v)`` hands a voltage request to the power stage (timed by the bus, ``plant.timing``);
``advance(k)`` integrates the arm to t_{k+1} under the held voltage; ``series(steps)`` gives the
time axis and the truth of the periods run.

``run(loop, k0, k_end, ...)`` does all of that and the drive's step for many periods in one call of
compiled code (``fj_sim_run``, ``firmware/ports/python/fj_plant.h``): the lockstep loop of ``sim``
without Python in each period. Its sensors, wire rounding and power stage are the compiled twins of
the per-period methods (the arm is the same compiled integrator); ``tests/python/test_sim.py`` holds
the two paths equal bit for bit, and the bit-exact test of sim against ``hil --lockstep`` (which steps
one period at a time) checks it again. A batch hands its state back to the Python objects, so the
per-period methods carry on wherever it stops.
"""

from __future__ import annotations

import numpy as np

from flexjoint import core
from flexjoint.plant.arm import Plant
from flexjoint.plant.sensors import Actuator, RawSample, Sensors
from flexjoint.plant.timing import PowerStage
from flexjoint.runs.scenario import Scenario

TRUTH_NAMES = ("q1", "q1_dot", "q2", "q2_dot", "i")
"""The arm's state (eq. (1)), as ``truth.<name>`` in a run's series."""

_INT64_SAFE = 1 << 62  # integers the batch holds as int64 (a count plus an offset stays below 2**63)


class PlantDiverged(ValueError):
    """The arm's integrated state is no longer finite: the integration is unstable for these
    parameters (e.g. an electrical time constant far below the integration step). The run ends there
    and counts as diverged; it is not a crash."""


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
        self._batch = self._compiled()

    def sample(self, k: int) -> RawSample:
        """Period k starts: the true state is recorded and the sensors read it."""
        x = self.plant.state
        self.truth[k] = x
        if not np.all(np.isfinite(x)):
            raise PlantDiverged(
                f"the plant diverged in period {k} (its state is not finite: its integration is unstable with these parameters)"
            )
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

    @property
    def batched(self) -> bool:
        """Whether :meth:`run` steps in compiled code (a dead time of more than about 60 periods does
        not fit its queue, nor do encoder offsets beyond 2**62: those scenarios step in Python)."""
        return self._batch is not None

    def _compiled(self) -> core.SimPlant | None:
        """The batch's plant side (``fj_sim_t``), or None when the scenario does not fit it."""
        p = self.sensors.params
        schedule = self.power.lockstep_schedule()
        if (
            max(shift for shift, _ in schedule) + 2 > core.SIM_PENDING_MAX
            or len(schedule) > core.SIM_SCHEDULE_MAX
            or any(
                abs(v) >= _INT64_SAFE
                for v in (p.encoder_cpr_link, p.encoder_cpr_motor, p.encoder_offset_link, p.encoder_offset_motor)
            )
        ):
            return None
        sim = core.SimPlant()
        sim.plant = self.plant.model
        sim.cpr_link, sim.cpr_motor = float(p.encoder_cpr_link), float(p.encoder_cpr_motor)
        sim.offset_link, sim.offset_motor = p.encoder_offset_link, p.encoder_offset_motor
        sim.lsb_a, sim.current_offset_a = self.sensors.lsb_a, p.current_offset_a
        sim.adc_mid, sim.adc_max = self.sensors.adc_mid, self.sensors.adc_max
        sim.u_N = self.actuator.u_N
        sim.period_s = self.timing.period_s
        sim.schedule_len = len(schedule)
        for r, (shift, at) in enumerate(schedule):
            sim.shift[r], sim.at[r] = shift, at
        return sim

    def batch_state(self) -> core.SimPlant | None:
        """The batch's plant side (``fj_sim_t``) loaded with the state now, as :meth:`run` hands it to
        compiled code (``sim.run_many`` hands many at once), or None when the scenario does not fit
        it (:attr:`batched`)."""
        sim = self._batch
        if sim is None:
            return None
        a = self.actuator
        sim.x[:] = self.plant.state
        sim.applied_count, sim.saturated_count, sim.nonfinite_count = a.applied_count, a.saturated_count, a.nonfinite_count
        sim.applied = self.power.applied
        pending = self.power.pending
        sim.pending_head, sim.pending_count = 0, len(pending)
        for j, (period, at, volts) in enumerate(pending):
            sim.pending_period[j], sim.pending_at[j], sim.pending_volts[j] = period, at, volts
        return sim

    def run(self, loop: core.Loop, k0: int, k_end: int, signals: np.ndarray, status: np.ndarray) -> int:
        """Periods ``k0 .. k_end - 1`` of ``sim``'s lockstep loop in one call: per period what
        :meth:`sample`, the drive's ``loop.step`` (its signals to ``signals[k]``, its status to
        ``status[k]``), :meth:`command` of the voltage on the wire and :meth:`advance` (or, after a
        drive error, :meth:`hold`) do. Returns the first period not run: ``k_end``, the period after
        a drive error, or a period the batch leaves to the per-period methods (a state that cannot be
        sampled, a scenario that does not fit: :attr:`batched`), which carry on from there."""
        sim = self.batch_state()
        if sim is None:
            return k0
        noise = self.sensors.peek_noise(k_end - k0)
        done = loop.run_with_plant(sim, k0, k_end, noise, self.truth, self.applied, status, signals)
        self.restore_batch(sim, done - k0, done)
        return done

    def restore_batch(self, sim: core.SimPlant, sampled: int, k: int) -> None:
        """Takes back the state a batch of compiled periods left in ``sim`` (:meth:`batch_state`):
        the arm at t_k, the actuator's counts, the power stage's queue; the sensors' noise of the
        ``sampled`` readings the batch took is drawn here."""
        a = self.actuator
        self.sensors.skip_noise(sampled)
        q1, w1, q2, w2, i = sim.x
        self.plant.set_state((q1, w1, q2, w2, i), k * self.Ts)
        a.applied_count, a.saturated_count, a.nonfinite_count = sim.applied_count, sim.saturated_count, sim.nonfinite_count
        ring = core.SIM_PENDING_MAX
        self.power.restore(
            sim.applied,
            (
                (sim.pending_period[j % ring], sim.pending_at[j % ring], sim.pending_volts[j % ring])
                for j in range(sim.pending_head, sim.pending_head + sim.pending_count)
            ),
        )

    def series(self, steps: int) -> dict[str, np.ndarray]:
        """``t``, ``truth.*`` and ``truth.u_applied`` of the first ``steps`` periods."""
        s: dict[str, np.ndarray] = {"t": np.arange(steps) * self.Ts}
        for j, name in enumerate(TRUTH_NAMES):
            s[f"truth.{name}"] = self.truth[:steps, j]
        s["truth.u_applied"] = self.applied[:steps]
        return s
