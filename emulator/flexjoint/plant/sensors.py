"""Sensor and actuator models between the plant (eq. 1) and the drive.

* Two incremental encoders (link angle q1, motor-shaft angle q2) and a bipolar current ADC
  (armature current i) turn the plant state into the raw integers the drive reads
  (:class:`Sensors`, :class:`RawSample`).
* The power stage applies the saturated voltage ``sat(v)`` of eq. (5) (:class:`Actuator`).

The ``decode_*`` methods are the reference for how the drive converts raw values back to SI units.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexjoint.plant.arm import _require_real

__all__ = ["SensorParams", "RawSample", "Sensors", "Actuator"]

_TWO_PI = 2.0 * math.pi

# Integer fields and their lower bound (None: any integer).
_INT_FIELDS: dict[str, int | None] = {
    "encoder_cpr_link": 1,
    "encoder_cpr_motor": 1,
    "adc_bits": 2,
    "encoder_offset_link": None,
    "encoder_offset_motor": None,
    "seed": 0,
}
_ADC_BITS_MAX = 32


def _require_int(name: str, value: object, minimum: int | None) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or (minimum is not None and int(value) < minimum):
        bound = "" if minimum is None else f" >= {minimum}"
        raise ValueError(f"{name} must be an integer{bound} (got {value!r})")
    return int(value)


@dataclass(frozen=True)
class SensorParams:
    """Encoder and current-ADC characteristics. Call :meth:`validate` before use."""

    encoder_cpr_link: int = 4096
    """Link encoder resolution [counts per revolution] (> 0)."""
    encoder_cpr_motor: int = 4096
    """Motor-shaft encoder resolution [counts per revolution] (> 0)."""
    adc_bits: int = 12
    """Current ADC resolution [bits] (2..32)."""
    adc_range_a: float = 5.0
    """ADC full scale: it spans -adc_range_a .. +adc_range_a [A] (> 0)."""
    current_noise_a: float = 0.0
    """Standard deviation of Gaussian noise added to i before quantisation [A] (>= 0)."""
    current_offset_a: float = 0.0
    """Bias of the current sensor [A], unknown to the drive (not removed by decode_current)."""
    encoder_offset_link: int = 0
    """Link counter value at q1 = 0 [counts]."""
    encoder_offset_motor: int = 0
    """Motor counter value at q2 = 0 [counts]."""
    seed: int = 0
    """Seed of the noise generator (``numpy.random.default_rng``) (>= 0)."""

    def validate(self) -> SensorParams:
        """Check every field; raise ``ValueError`` naming the first bad one as ``sensors.<name>``.

        Returns ``self`` so calls can be chained.
        """
        for f in dataclasses.fields(self):
            name, value = f"sensors.{f.name}", getattr(self, f.name)
            if f.name in _INT_FIELDS:
                _require_int(name, value, _INT_FIELDS[f.name])
            elif f.name == "current_offset_a":
                _require_real(name, value)
            else:
                _require_real(name, value, ">0" if f.name == "adc_range_a" else ">=0")
        if self.adc_bits > _ADC_BITS_MAX:
            raise ValueError(f"sensors.adc_bits must be <= {_ADC_BITS_MAX} (got {self.adc_bits!r})")
        return self

    def replace(self, **changes: Any) -> SensorParams:
        """Return a copy with some fields changed (``dataclasses.replace``); not validated."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class RawSample:
    """What the drive reads in one sample."""

    link_counts: int
    """Link encoder counter (unbounded; wraps only in the drive's own register width)."""
    motor_counts: int
    """Motor-shaft encoder counter."""
    current_code: int
    """Current ADC code, 0 .. 2**adc_bits - 1; mid-scale 2**(adc_bits-1) is 0 A."""


class Sensors:
    """Quantising sensors: ``sample(x)`` maps a plant state to a :class:`RawSample`.

    * Encoders: ``counts = floor(q cpr / 2 pi) + offset`` (floor, so negative angles count down
      without a dead band at 0).
    * ADC: ``lsb = 2 range / 2**bits``;
      ``code = clamp(round((i + offset + noise) / lsb) + 2**(bits-1), 0, 2**bits - 1)``
      with Python's ``round`` (ties to even).
    """

    def __init__(self, params: SensorParams | None = None) -> None:
        self._params = (SensorParams() if params is None else params).validate()
        p = self._params
        self._mid = 1 << (p.adc_bits - 1)
        self._code_max = (1 << p.adc_bits) - 1
        self._lsb = 2.0 * p.adc_range_a / (1 << p.adc_bits)
        self._rng = np.random.default_rng(p.seed)

    @property
    def params(self) -> SensorParams:
        """The (validated) parameters."""
        return self._params

    @property
    def lsb_a(self) -> float:
        """Current ADC step [A]."""
        return self._lsb

    @staticmethod
    def _count(name: str, q: float, cpr: int, offset: int) -> int:
        if not math.isfinite(q):
            raise ValueError(f"sensors: {name} must be finite to be counted (got {q!r})")
        return math.floor(q * cpr / _TWO_PI) + offset

    def sample(self, x: Sequence[float]) -> RawSample:
        """Read the plant state ``x = (q1, q1', q2, q2', i)``; speeds are not measured."""
        p = self._params
        i = float(x[4])
        if not math.isfinite(i):
            raise ValueError(f"sensors: current must be finite to be converted (got {i!r})")
        if p.current_noise_a > 0.0:
            i += float(self._rng.normal(0.0, p.current_noise_a))
        code = round((i + p.current_offset_a) / self._lsb) + self._mid
        return RawSample(
            link_counts=self._count("q1", float(x[0]), p.encoder_cpr_link, p.encoder_offset_link),
            motor_counts=self._count("q2", float(x[2]), p.encoder_cpr_motor, p.encoder_offset_motor),
            current_code=min(max(code, 0), self._code_max),
        )

    def peek_noise(self, count: int) -> np.ndarray | None:
        """The current noise [A] the next ``count`` calls of :meth:`sample` add, without drawing it
        (:meth:`skip_noise` does); None without noise. The same numbers: numpy's generator gives a
        batch of draws as it gives them one by one."""
        p = self._params
        return copy.deepcopy(self._rng).normal(0.0, p.current_noise_a, count) if p.current_noise_a > 0.0 else None

    def skip_noise(self, count: int) -> None:
        """Draws the noise of ``count`` samples taken elsewhere (``runs.plant_side``'s batches)."""
        if self._params.current_noise_a > 0.0:
            self._rng.normal(0.0, self._params.current_noise_a, count)

    @property
    def adc_mid(self) -> int:
        """The ADC code of 0 A, 2**(bits-1)."""
        return self._mid

    @property
    def adc_max(self) -> int:
        """The largest ADC code, 2**bits - 1."""
        return self._code_max

    def decode_link(self, counts: int) -> float:
        """Link angle [rad] at the centre of the count interval."""
        return self._decode(counts, self._params.encoder_cpr_link, self._params.encoder_offset_link)

    def decode_motor(self, counts: int) -> float:
        """Motor-shaft angle [rad] at the centre of the count interval."""
        return self._decode(counts, self._params.encoder_cpr_motor, self._params.encoder_offset_motor)

    @staticmethod
    def _decode(counts: int, cpr: int, offset: int) -> float:
        return (counts - offset + 0.5) * _TWO_PI / cpr

    def decode_current(self, code: int) -> float:
        """Current [A] of an ADC code: ``(code - 2**(bits-1)) lsb`` (the sensor bias stays in)."""
        return (code - self._mid) * self._lsb


class Actuator:
    """Power stage: applies ``sat(v)`` (eq. 5) at ``+/-u_N`` and keeps statistics.

    A non-finite request applies 0.0 V (the motor never moves on NaN) and is counted in
    :attr:`nonfinite_count`. ``|v| >= u_N`` is counted as saturated (the first branch of eq. 5).
    """

    def __init__(self, u_N: float) -> None:
        self.u_N = _require_real("actuator.u_N", u_N, ">0")
        self.applied_count = 0
        """Number of :meth:`apply` calls."""
        self.saturated_count = 0
        """Calls with a finite ``|v| >= u_N``."""
        self.nonfinite_count = 0
        """Calls with a NaN or infinite ``v`` (0.0 V applied)."""

    def apply(self, v: float) -> float:
        """Return the voltage actually applied for the requested ``v`` [V]."""
        self.applied_count += 1
        v = float(v)
        if not math.isfinite(v):
            self.nonfinite_count += 1
            return 0.0
        if abs(v) >= self.u_N:
            self.saturated_count += 1
            return math.copysign(self.u_N, v)
        return v

    @property
    def saturated_fraction(self) -> float:
        """``saturated_count / applied_count`` (0.0 before the first call)."""
        return self.saturated_count / self.applied_count if self.applied_count else 0.0
