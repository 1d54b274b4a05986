"""Tests for flexjoint.plant.sensors: encoder and ADC quantisation, noise, and the eq. (5) actuator."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from flexjoint.plant.sensors import Actuator, RawSample, SensorParams, Sensors

COUNT = 2.0 * math.pi / 4096  # one count of the default encoders [rad]


def _state(q1: float = 0.0, q2: float = 0.0, i: float = 0.0) -> tuple[float, ...]:
    return (q1, 123.0, q2, -456.0, i)  # speeds are not measured: odd values must not matter


# --------------------------------------------------------------------------------------------
# Encoders
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("q", "counts"),
    [
        (0.0, 0),
        (0.25 * COUNT, 0),
        (0.99 * COUNT, 0),
        (1.01 * COUNT, 1),
        (-0.25 * COUNT, -1),  # floor, not truncation: no double-width bin around 0
        (-1.01 * COUNT, -2),
        (2.0 * math.pi * 100 + 0.5 * COUNT, 409_600),  # multi-turn, unbounded counter
        (-2.0 * math.pi * 3 - 0.5 * COUNT, -12_289),
    ],
)
def test_encoder_counts_are_floor(q: float, counts: int) -> None:
    s = Sensors()
    raw = s.sample(_state(q1=q, q2=q))
    assert raw.link_counts == counts and raw.motor_counts == counts
    assert isinstance(raw.link_counts, int) and isinstance(raw.motor_counts, int)


def test_encoder_offsets_and_separate_resolutions() -> None:
    s = Sensors(SensorParams(encoder_cpr_link=1000, encoder_cpr_motor=512, encoder_offset_link=-7, encoder_offset_motor=1 << 40))
    raw = s.sample(_state(q1=math.pi + 0.3 * 2 * math.pi / 1000, q2=-math.pi / 2 - 1e-9))
    assert raw.link_counts == 500 - 7
    assert raw.motor_counts == -129 + (1 << 40)
    assert s.decode_link(raw.link_counts) == pytest.approx(math.pi + math.pi / 1000)
    assert s.decode_motor(raw.motor_counts) == pytest.approx(-math.pi / 2 - math.pi / 512)


@pytest.mark.parametrize(("cpr", "offset"), [(4096, 0), (1000, 12345), (70 * 4096, -99)])
def test_encoder_round_trip_within_half_a_count(cpr: int, offset: int) -> None:
    s = Sensors(
        SensorParams(encoder_cpr_link=cpr, encoder_cpr_motor=cpr, encoder_offset_link=offset, encoder_offset_motor=-offset)
    )
    half = math.pi / cpr
    worst = 0.0
    for q in np.random.default_rng(1).uniform(-50.0, 50.0, 5000):
        raw = s.sample(_state(q1=q, q2=q))
        err_link = abs(s.decode_link(raw.link_counts) - q)
        err_motor = abs(s.decode_motor(raw.motor_counts) - q)
        worst = max(worst, err_link, err_motor)
    assert worst <= half * (1 + 1e-9)
    assert worst > 0.9 * half  # the bound is tight: decode is the bin centre, not an edge


# --------------------------------------------------------------------------------------------
# Current ADC
# --------------------------------------------------------------------------------------------
LSB = 10.0 / 4096  # default: 12 bits over +/-5 A


@pytest.mark.parametrize(
    ("i", "code"),
    [
        (0.0, 2048),
        (3.2 * LSB, 2051),
        (-3.2 * LSB, 2045),
        (2047.4 * LSB, 4095),
        (4.99, 4092),  # round(2043.9) + 2048
        (5.0, 4095),  # +full scale would be code 4096: clamped
        (1e6, 4095),
        (-5.0, 0),
        (-5.2, 0),
        (-1e6, 0),
    ],
)
def test_adc_code_and_clamp(i: float, code: int) -> None:
    assert Sensors().sample(_state(i=i)).current_code == code


def test_adc_decode_round_trip_and_offset() -> None:
    s = Sensors()
    assert s.lsb_a == pytest.approx(LSB)
    currents = np.linspace(-4.99, 4.99, 2001)
    errors = [abs(s.decode_current(s.sample(_state(i=i)).current_code) - i) for i in currents]
    assert max(errors) <= 0.5 * LSB * (1 + 1e-9)
    biased = Sensors(SensorParams(current_offset_a=0.1))
    code = biased.sample(_state(i=1.0)).current_code
    assert biased.decode_current(code) == pytest.approx(1.1, abs=0.5 * LSB)  # the bias stays in


def test_adc_resolution_follows_bits_and_range() -> None:
    s = Sensors(SensorParams(adc_bits=16, adc_range_a=2.0))
    assert s.lsb_a == pytest.approx(4.0 / 65536)
    assert s.sample(_state(i=0.0)).current_code == 32768
    assert s.sample(_state(i=3.0)).current_code == 65535
    assert s.sample(_state(i=-3.0)).current_code == 0


def _codes(params: SensorParams, n: int = 200) -> list[int]:
    s = Sensors(params)
    return [s.sample(_state(i=0.3)).current_code for _ in range(n)]


def test_noise_is_reproducible_per_seed() -> None:
    noisy = SensorParams(current_noise_a=0.05, seed=42)
    first = _codes(noisy)
    assert first == _codes(noisy)  # same seed: same codes
    assert first != _codes(noisy.replace(seed=43))  # other seed: other codes
    assert len(set(first)) > 10  # really noisy (0.05 A is ~20 LSB)
    decoded = np.array([Sensors().decode_current(c) for c in _codes(noisy, 5000)])
    assert decoded.mean() == pytest.approx(0.3, abs=0.005)
    assert decoded.std() == pytest.approx(0.05, rel=0.05)


def test_no_noise_means_no_jitter() -> None:
    assert set(_codes(SensorParams(seed=7))) == {2048 + round(0.3 / LSB)}


def test_sample_type_and_nonfinite_state() -> None:
    raw = Sensors().sample(_state(q1=1.0, q2=2.0, i=0.1))
    assert isinstance(raw, RawSample)
    with pytest.raises(dataclasses.FrozenInstanceError):
        raw.link_counts = 0  # type: ignore[misc]
    with pytest.raises(ValueError, match=r"current must be finite"):
        Sensors().sample(_state(i=math.nan))
    with pytest.raises(ValueError, match=r"q2 must be finite"):
        Sensors().sample(_state(q2=math.inf))


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("field", "bad", "message"),
    [
        ("encoder_cpr_link", 0, r"must be an integer >= 1 \(got 0\)"),
        ("encoder_cpr_motor", 4096.0, r"must be an integer >= 1 \(got 4096\.0\)"),
        ("adc_bits", 1, r"must be an integer >= 2 \(got 1\)"),
        ("adc_bits", 33, r"must be <= 32 \(got 33\)"),
        ("adc_range_a", 0.0, r"must be finite and > 0 \(got 0\.0\)"),
        ("adc_range_a", math.inf, r"must be finite and > 0 \(got inf\)"),
        ("current_noise_a", -0.1, r"must be finite and >= 0 \(got -0\.1\)"),
        ("current_offset_a", math.nan, r"must be finite \(got nan\)"),
        ("encoder_offset_link", 0.5, r"must be an integer \(got 0\.5\)"),
        ("encoder_offset_motor", True, r"must be an integer \(got True\)"),
        ("seed", -1, r"must be an integer >= 0 \(got -1\)"),
    ],
)
def test_validation_names_the_field(field: str, bad: object, message: str) -> None:
    with pytest.raises(ValueError, match=rf"^sensors\.{field} {message}$"):
        Sensors(SensorParams().replace(**{field: bad}))


def test_valid_edge_values_are_accepted() -> None:
    params = SensorParams(encoder_cpr_link=1, adc_bits=32, current_offset_a=-0.0, encoder_offset_motor=-5, current_noise_a=0.0)
    assert params.validate() is params
    assert Sensors(params).sample(_state(i=0.0)).current_code == 1 << 31
    assert Sensors(SensorParams(encoder_cpr_motor=np.int64(2048))).params.encoder_cpr_motor == 2048


# --------------------------------------------------------------------------------------------
# Actuator (eq. 5)
# --------------------------------------------------------------------------------------------
def test_actuator_saturates_at_u_n() -> None:
    act = Actuator(12.0)
    requested = (0.0, 5.5, -11.99, 12.0, 13.0, -1e9)
    assert [act.apply(v) for v in requested] == [0.0, 5.5, -11.99, 12.0, 12.0, -12.0]
    assert act.applied_count == 6
    assert act.saturated_count == 3  # |v| >= u_N is the saturated branch of eq. (5)
    assert act.saturated_fraction == pytest.approx(0.5)
    assert act.nonfinite_count == 0


def test_actuator_never_moves_on_nonfinite() -> None:
    act = Actuator(10.0)
    assert act.saturated_fraction == 0.0  # defined before the first call
    assert [act.apply(v) for v in (math.nan, math.inf, -math.inf, 3.0)] == [0.0, 0.0, 0.0, 3.0]
    assert act.nonfinite_count == 3
    assert act.saturated_count == 0  # +/-inf is a fault, not saturation
    assert act.applied_count == 4


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_actuator_validation(bad: float) -> None:
    with pytest.raises(ValueError, match=r"^actuator\.u_N must be finite and > 0 \(got "):
        Actuator(bad)
