"""Time between the sensors and the arm: frames on the wire, and the power stage's dead time.

Per control period k (sensors sampled at t_k = k Ts) the emulator models:

* **transmission**: each frame occupies the bus for its worst-case length at ``bus.bitrate``
  (135 bits for our 8-byte frames, stuff bits included: :func:`busload.frame_bits_worst`; 135 us at
  1 Mbit/s). The worst case, not the exact length of each payload, so that the in-process
  ``flexjoint sim`` models the same delays as a lockstep run over CAN without building frames.
  ``bus.transmission_model = false`` makes frames instantaneous (as vcan is).
* **the exchange**: the emulator sends :func:`period_frames` (Sensor, SensorAux every
  ``AUX_DIVIDER`` periods, and Sync in lockstep) back to back; the drive answers with one
  VoltageCmd. In lockstep and in ``flexjoint sim`` the command therefore reaches the power stage
  at ``t_k + (n_k + 1) T_frame`` (:meth:`Timing.command_offset_s`); in real time the Sensor frame
  goes out at ``t_k + T_frame`` (when it would have arrived) and the command acts
  ``T_frame`` after it really arrived.
* **dead time**: the power stage applies a command ``actuator.delay_s`` after it arrives
  (computation and PWM update delay; 0 by default), then holds it (zero-order hold).

:class:`PowerStage` integrates the plant over a period through these switching instants; the
delays may exceed a period (commands then act in a later period, in order).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

from flexjoint.can.busload import frame_bits_worst
from flexjoint.can.protocol import Cmd
from flexjoint.plant.arm import Plant
from flexjoint.plant.sensors import Actuator

AUX_DIVIDER = 10  # SensorAux (bus voltage) every 10 periods


def period_frames(k: int, lockstep: bool) -> tuple[Cmd, ...]:
    """The frames the emulator sends at the start of period k, in this order."""
    frames = (Cmd.SENSOR, Cmd.SENSOR_AUX) if k % AUX_DIVIDER == 0 else (Cmd.SENSOR,)
    return frames + (Cmd.SYNC,) if lockstep else frames


class Timing:
    """A scenario's timing model: ``bus.bitrate``, ``bus.transmission_model``, ``actuator.delay_s``
    and the control rate."""

    def __init__(self, bitrate: int, transmission_model: bool, delay_s: float, rate_hz: float) -> None:
        self.bitrate = bitrate
        self.frame_s = frame_bits_worst(8) / bitrate if transmission_model else 0.0
        """Time one 8-byte frame occupies the bus, s."""
        self.delay_s = delay_s
        self.period_s = 1.0 / rate_hz

    def command_offset_s(self, k: int) -> float:
        """When the VoltageCmd of period k reaches the power stage in lockstep, counted from t_k."""
        return (len(period_frames(k, lockstep=True)) + 1) * self.frame_s


class PowerStage:
    """Saturation (:class:`sensors.Actuator`), dead time and zero-order hold in front of the plant.

    ``command(k, offset_s, v)``: a voltage request that reached the power stage ``offset_s`` after
    t_k; it acts ``delay_s`` later. ``advance(plant, k)`` integrates period k (t_k to t_k + Ts),
    switching the held voltage at each instant that falls in it. ``applied``: the voltage held now.
    """

    def __init__(self, actuator: Actuator, timing: Timing) -> None:
        self.actuator = actuator
        self.timing = timing
        self.applied = 0.0
        self._pending: deque[tuple[int, float, float]] = deque()  # (period, offset in it, volts)

    def due(self, offset_s: float) -> tuple[int, float]:
        """A command that reached the power stage ``offset_s`` after t_k acts in period k + the first
        value, the second value after its start."""
        at = offset_s + self.timing.delay_s
        periods = int(at // self.timing.period_s)
        return periods, at - periods * self.timing.period_s

    def lockstep_schedule(self) -> list[tuple[int, float]]:
        """:meth:`due` of the lockstep command of period k, for k % AUX_DIVIDER = 0, 1, ...: the
        exchange (:func:`period_frames`) repeats every AUX_DIVIDER periods."""
        return [self.due(self.timing.command_offset_s(r)) for r in range(AUX_DIVIDER)]

    def command(self, k: int, offset_s: float, v: float) -> None:
        periods, at = self.due(offset_s)
        self._pending.append((k + periods, at, self.actuator.apply(v)))

    @property
    def pending(self) -> tuple[tuple[int, float, float], ...]:
        """The commands that do not act yet, oldest first: (period, offset in it, volts applied)."""
        return tuple(self._pending)

    def restore(self, applied: float, pending: Iterable[tuple[int, float, float]]) -> None:
        """Sets the voltage held and the commands pending (as :attr:`pending` gives them), where a
        batch of periods run elsewhere (``runs.plant_side``) left them."""
        self.applied = applied
        self._pending = deque(pending)

    def advance(self, plant: Plant, k: int) -> None:
        done = 0.0
        while self._pending and self._pending[0][0] <= k:
            period, at, volts = self._pending.popleft()
            at = at if period == k else 0.0  # due in a period already integrated: act at once
            if at > done:
                plant.advance(self.applied, at - done)
                done = at
            self.applied = volts
        if self.timing.period_s > done:
            plant.advance(self.applied, self.timing.period_s - done)

    def stop(self) -> None:
        """The power stage's own watchdog: no command, no voltage (from now on)."""
        self._pending.clear()
        self.applied = 0.0
