"""Tests for flexjoint.plant.arm: eq. (1) of the paper, RK4 integration and the flat (inverse) input."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexjoint.plant.arm import (
    PRESETS,
    Plant,
    PlantParams,
    derivatives,
    flat_input,
    make_rhs,
    sine_derivatives,
)

LAB = PRESETS["lab"]
PAPER = PRESETS["paper"]


# --------------------------------------------------------------------------------------------
# Independent oracle: eq. (1) transcribed as M x' = b(x, u), M = diag(1, J1, 1, J2, L).
# --------------------------------------------------------------------------------------------
def _oracle_rhs(p: PlantParams):
    mass = np.array([1.0, p.J1, 1.0, p.J2, p.L])

    def rhs(_t: float, x: np.ndarray, u: float) -> np.ndarray:
        q1, w1, q2, w2, i = x
        twist = q1 - q2 / p.N
        b = np.array(
            [
                w1,
                -p.F1 * w1 - p.K * twist - p.m * p.g * p.d * math.cos(q1),
                w2,
                -p.F2 * w2 + (p.K / p.N) * twist + p.Kt * i,
                u - p.R * i - p.Kb * w2,
            ]
        )
        return b / mass

    return rhs


def _reference(p: PlantParams, x0, inputs, hold_s: float) -> np.ndarray:
    """LSODA (rtol 1e-10, atol 1e-12), restarted at every ZOH edge; states at the edges."""
    rhs = _oracle_rhs(p)
    x = np.asarray(x0, dtype=float)
    out = [x]
    for k, u in enumerate(inputs):
        sol = solve_ivp(rhs, (k * hold_s, (k + 1) * hold_s), x, method="LSODA", rtol=1e-10, atol=1e-12, args=(u,))
        assert sol.success, sol.message
        x = sol.y[:, -1]
        out.append(x)
    return np.array(out)


def _run_plant(p: PlantParams, x0, inputs, hold_s: float, substep_s: float = 2.5e-4) -> np.ndarray:
    plant = Plant(p, x0, substep_s=substep_s)
    return np.array([plant.state] + [plant.advance(u, hold_s) for u in inputs])


def _relative_error(x: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Per-state max |x - ref| divided by the state's range over the run."""
    span = ref.max(axis=0) - ref.min(axis=0)
    assert np.all(span > 0), f"degenerate test trajectory, state ranges {span}"
    return np.abs(x - ref).max(axis=0) / span


# Lab joint: 2 sin(3t) V held per 1 ms, 2 s, from rest with the link horizontal (gravity acts).
LAB_CASE = dict(x0=(0.0, 0.0, 0.0, 0.0, 0.0), hold_s=1e-3, inputs=[2.0 * math.sin(3e-3 * k) for k in range(2000)])
# Paper joint: slow (L/R = 67 s), so a 10 ms hold of 10 sin(3t) V, link released at 0.3 rad.
PAPER_CASE = dict(x0=(0.3, 0.0, 0.0, 0.0, 0.0), hold_s=1e-2, inputs=[10.0 * math.sin(3e-2 * k) for k in range(200)])


@pytest.fixture(scope="module")
def lab_reference() -> np.ndarray:
    return _reference(LAB, LAB_CASE["x0"], LAB_CASE["inputs"], LAB_CASE["hold_s"])


def test_rk4_matches_lsoda_lab(lab_reference: np.ndarray) -> None:
    """Lab preset at the default 0.25 ms sub-step.

    Bounds (relative to each state's range over the 2 s run): 1e-8 for q1, q1', q2; 2e-7 for
    q2'; 3e-5 for i. The current is the loosest because the electrical pole R/L = 2600 /s gives
    h R/L = 0.65 per sub-step and every ZOH edge re-excites it; the absolute error (~1.3e-6 A) is
    still ~2000 times below one LSB of the 12-bit +/-5 A ADC.
    """
    x = _run_plant(LAB, LAB_CASE["x0"], LAB_CASE["inputs"], LAB_CASE["hold_s"])
    rel = _relative_error(x, lab_reference)
    bounds = np.array([1e-8, 1e-8, 1e-8, 2e-7, 3e-5])
    assert np.all(rel < bounds), f"relative errors {rel} exceed {bounds}"


def test_rk4_is_fourth_order(lab_reference: np.ndarray) -> None:
    """Halving the sub-step cuts the dominant (current) error by ~2^4; demand more than 10x."""
    coarse = _run_plant(LAB, LAB_CASE["x0"], LAB_CASE["inputs"], LAB_CASE["hold_s"], substep_s=2.5e-4)
    fine = _run_plant(LAB, LAB_CASE["x0"], LAB_CASE["inputs"], LAB_CASE["hold_s"], substep_s=1.25e-4)
    e_coarse = _relative_error(coarse, lab_reference)[4]
    e_fine = _relative_error(fine, lab_reference)[4]
    assert e_coarse / e_fine > 10.0, (e_coarse, e_fine)


def test_rk4_matches_lsoda_paper() -> None:
    """Paper preset, 10 ms hold (40 sub-steps per hold): every state within 1e-7 of its range."""
    ref = _reference(PAPER, PAPER_CASE["x0"], PAPER_CASE["inputs"], PAPER_CASE["hold_s"])
    x = _run_plant(PAPER, PAPER_CASE["x0"], PAPER_CASE["inputs"], PAPER_CASE["hold_s"])
    rel = _relative_error(x, ref)
    assert np.all(rel < 1e-7), f"relative errors {rel}"


def _equilibrium(p: PlantParams, q1: float) -> tuple[tuple[float, ...], float]:
    """Static equilibrium at link angle q1: the spring holds gravity, the motor holds the spring."""
    tau_g = p.m * p.g * p.d * math.cos(q1)
    q2 = p.N * (q1 + tau_g / p.K)
    i = tau_g / (p.N * p.Kt)
    return (q1, 0.0, q2, 0.0, i), p.R * i


@pytest.mark.parametrize("name", ["paper", "lab"])
def test_static_equilibrium(name: str) -> None:
    p = PRESETS[name]
    x_eq, u_eq = _equilibrium(p, 0.3)
    assert x_eq[4] > 0 and u_eq > 0  # holding the link up at 0.3 rad takes positive current
    assert derivatives(x_eq, u_eq, p) == pytest.approx((0.0,) * 5, abs=1e-12)
    plant = Plant(p, x_eq)
    for _ in range(1000):
        plant.advance(u_eq, 1e-3)
    assert plant.t == pytest.approx(1.0)
    assert plant.state == pytest.approx(x_eq, rel=1e-9, abs=1e-12)
    # ... and away from it the derivatives are not zero (gravity is really in the model).
    assert derivatives(x_eq, 0.0, p)[4] < 0.0
    assert derivatives((0.3, 0.0, 0.0, 0.0, 0.0), 0.0, p)[1] < 0.0


@pytest.mark.parametrize("name", ["paper", "lab"])
def test_positive_voltage_drives_positive_current_and_motion(name: str) -> None:
    """The physical sign L i' = u - R i - Kb q2' (eq. 2 of the paper prints -u/L)."""
    p = PRESETS[name]
    x_eq, u_eq = _equilibrium(p, 0.0)
    dx = derivatives(x_eq, u_eq + 1.0, p)
    assert dx[4] == pytest.approx(1.0 / p.L)  # exactly the extra volt over L
    assert dx[3] == pytest.approx(0.0, abs=1e-9)  # no extra torque until current builds up
    plant = Plant(p, x_eq)
    x = plant.advance(u_eq + 1.0, 1e-3)
    assert x[4] > x_eq[4]  # more current
    assert x[3] > 0.0  # motor accelerates forward
    for _ in range(1999):
        x = plant.advance(u_eq + 1.0, 1e-3)
    assert x[2] > x_eq[2] and x[0] > x_eq[0]  # and drags the link forward through the spring


def test_a_dt_far_below_a_substep_is_one_step() -> None:
    """The power stage can switch 1e-15 s after the last switch (a float difference): one tiny RK4 step,
    not a division by zero sub-steps."""
    plant = Plant(PAPER, (0.3, 0.0, 0.0, 0.0, 0.0), substep_s=2.5e-4)
    state = plant.advance(5.0, 1e-15)
    assert all(math.isfinite(v) for v in state) and state[0] == pytest.approx(0.3, abs=1e-12)


def test_substep_count_is_ceil_with_tolerance() -> None:
    """3 * 0.1 / 0.1 == 3.0000000000000004 in floats: the -1e-9 slack keeps it at 3 sub-steps."""
    dt = 3 * 0.1
    assert dt / 0.1 > 3.0  # the float quirk this test is about
    x0 = (0.3, 0.0, 0.0, 0.0, 0.0)
    one_call = Plant(PAPER, x0, substep_s=0.1)
    one_call.advance(5.0, dt)
    stepped = Plant(PAPER, x0, substep_s=0.1)
    for _ in range(3):
        stepped.advance(5.0, 0.1)
    four = Plant(PAPER, x0, substep_s=0.075)
    four.advance(5.0, dt)
    a, b, c = (np.array(s.state) for s in (one_call, stepped, four))
    assert np.max(np.abs(a - b)) < 1e-14
    assert np.max(np.abs(a - c)) > 1e-11  # the check above can tell 3 from 4 sub-steps
    assert one_call.t == pytest.approx(dt)


def test_advance_splits_into_equal_substeps_exactly() -> None:
    a = Plant(LAB)
    a.advance(1.5, 1e-3)  # 4 sub-steps of 0.25 ms
    b = Plant(LAB)
    for _ in range(4):
        b.advance(1.5, 2.5e-4)
    assert a.state == b.state


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(PlantParams)])
def test_validation_names_the_field(field: str) -> None:
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match=rf"^plant\.{field} must be finite and >=? 0 \(got "):
            LAB.replace(**{field: bad}).validate()
    zero = LAB.replace(**{field: 0.0})
    if field in {"J1", "J2", "Kt", "R", "L", "K", "N", "g"}:
        with pytest.raises(ValueError, match=rf"^plant\.{field} must be finite and > 0 \(got 0\.0\)$"):
            Plant(zero)
    else:
        Plant(zero)  # Kb, F1, F2, m, d may be zero


def test_validation_message_format_and_plant_arguments() -> None:
    with pytest.raises(ValueError, match=r"^plant\.J1 must be finite and > 0 \(got -1\.0\)$"):
        LAB.replace(J1=-1.0).validate()
    with pytest.raises(ValueError, match=r"^plant\.m must be finite and >= 0 \(got True\)$"):
        LAB.replace(m=True).validate()
    assert PRESETS["paper"].validate() is PRESETS["paper"]
    with pytest.raises(ValueError, match=r"plant\.x0 must have 5 entries"):
        Plant(LAB, (0.0, 0.0))
    with pytest.raises(ValueError, match=r"plant\.x0\[4\] must be finite"):
        Plant(LAB, (0.0, 0.0, 0.0, 0.0, math.nan))
    with pytest.raises(ValueError, match=r"plant\.substep_s must be finite and > 0"):
        Plant(LAB, substep_s=0.0)
    plant = Plant(LAB)
    with pytest.raises(ValueError, match=r"u must be finite \(got nan\)"):
        plant.advance(math.nan, 1e-3)
    with pytest.raises(ValueError, match=r"dt must be finite and > 0 \(got -0\.001\)"):
        plant.advance(0.0, -1e-3)
    assert plant.state == (0.0,) * 5 and plant.t == 0.0  # rejected calls change nothing


def test_performance_20k_steps_lab() -> None:
    """Budget: 20 000 x advance(u, 1 ms) (80 000 RK4 sub-steps) under 1 s; CI margin 2 s."""
    plant = Plant(LAB)
    start = time.perf_counter()
    for k in range(20_000):
        plant.advance(1.0 if k & 1 else -0.5, 1e-3)
    elapsed = time.perf_counter() - start
    print(f"\n20000 x Plant.advance(u, 1e-3), lab preset: {elapsed:.3f} s")
    assert all(math.isfinite(v) for v in plant.state)
    assert elapsed < 2.0, f"20000 advance() calls took {elapsed:.3f} s (budget 1 s, CI limit 2 s)"


# --------------------------------------------------------------------------------------------
# The compiled integrator (fj_plant_advance) against the Python RK4 it replaced
# --------------------------------------------------------------------------------------------
def _python_rk4(p: PlantParams, x, u: float, dt: float, substep_s: float):
    """Plant.advance as it was written in Python before it was compiled: the reference. Documented
    tolerance: none (the same IEEE double operations in the same order, no fused multiply-add)."""
    f = make_rhs(p)
    n = max(1, math.ceil(dt / substep_s - 1e-9))
    h = dt / n
    h2 = 0.5 * h
    h6 = h / 6.0
    q1, w1, q2, w2, i = x
    for _ in range(n):
        a1, a2, a3, a4, a5 = f(q1, w1, q2, w2, i, u)
        b1, b2, b3, b4, b5 = f(q1 + h2 * a1, w1 + h2 * a2, q2 + h2 * a3, w2 + h2 * a4, i + h2 * a5, u)
        c1, c2, c3, c4, c5 = f(q1 + h2 * b1, w1 + h2 * b2, q2 + h2 * b3, w2 + h2 * b4, i + h2 * b5, u)
        d1, d2, d3, d4, d5 = f(q1 + h * c1, w1 + h * c2, q2 + h * c3, w2 + h * c4, i + h * c5, u)
        q1 += h6 * (a1 + 2.0 * (b1 + c1) + d1)
        w1 += h6 * (a2 + 2.0 * (b2 + c2) + d2)
        q2 += h6 * (a3 + 2.0 * (b3 + c3) + d3)
        w2 += h6 * (a4 + 2.0 * (b4 + c4) + d4)
        i += h6 * (a5 + 2.0 * (b5 + c5) + d5)
    return (q1, w1, q2, w2, i)


@pytest.mark.parametrize("preset", ["lab", "paper"])
def test_compiled_integrator_equals_the_python_rk4_bit_for_bit(preset: str) -> None:
    """2,000 intervals of the lengths the power stage integrates (the 405 us before a command acts,
    the rest of the period, whole periods, a float difference, several sub-steps) under a voltage
    that switches every interval: every state equal, to the last bit."""
    p = PRESETS[preset]
    rng = np.random.default_rng(17)
    x0 = (0.3, -0.2, 0.3 * p.N, 0.1, 0.05)
    plant = Plant(p, x0, substep_s=2.5e-4)
    x = x0
    lengths = (4.05e-4, 1e-3 - 4.05e-4, 1e-3, 1e-15, 3.3e-3)
    for k in range(2_000):
        u, dt = float(rng.uniform(-12.0, 12.0)), lengths[k % len(lengths)]
        x = _python_rk4(p, x, u, dt, 2.5e-4)
        assert plant.advance(u, dt) == x, f"interval {k}: u {u}, dt {dt}"
    assert plant.t == pytest.approx(2_000 / len(lengths) * sum(lengths))


# --------------------------------------------------------------------------------------------
# Flatness: flat_input and sine_derivatives
# --------------------------------------------------------------------------------------------
def test_sine_derivatives_are_derivatives() -> None:
    t = np.linspace(0.0, 3.0, 30001)
    ys = sine_derivatives(t, amplitude=0.7, omega=2.0, phase=0.4, offset=0.25)
    assert ys[0] == pytest.approx(0.25 + 0.7 * np.sin(2.0 * t + 0.4))
    assert ys[5] == pytest.approx(0.7 * 32.0 * np.cos(2.0 * t + 0.4))
    for k in range(5):
        np.testing.assert_allclose(np.gradient(ys[k], t)[1:-1], ys[k + 1][1:-1], atol=1e-5 * 2.0 ** (k + 1))


def test_flat_input_satisfies_eq1_along_the_trajectory() -> None:
    """Plug the flat trajectory into eq. (1): x' must equal the time derivative of x."""
    t = np.linspace(0.0, 2.0, 20001)
    ys = sine_derivatives(t, amplitude=0.8, omega=2.0)
    flat = flat_input(LAB, ys)
    states = np.column_stack([ys[0], ys[1], flat["q2"], flat["q2_dot"], flat["i"]])
    dx = np.array([derivatives(x, u, LAB) for x, u in zip(states, flat["u"], strict=True)])
    np.testing.assert_allclose(dx[:, 1], ys[2], atol=1e-9)  # link equation holds exactly
    np.testing.assert_allclose(dx[:, 2], flat["q2_dot"], rtol=0, atol=0)
    np.testing.assert_allclose(dx[1:-1, 3], np.gradient(flat["q2_dot"], t)[1:-1], atol=1e-3)
    np.testing.assert_allclose(dx[1:-1, 4], np.gradient(flat["i"], t)[1:-1], atol=1e-5)


@pytest.mark.parametrize(("hold_s", "bound_rad"), [(1e-3, 1e-6), (1e-4, 1e-8)])
def test_flat_input_open_loop_tracks_reference(hold_s: float, bound_rad: float) -> None:
    """Feed flat_input's u (sampled mid-interval, held) to the lab plant from the flat state.

    The only error left is the ZOH of u, O(hold^2): about 1.3e-7 rad at 1 ms and 1.3e-9 rad at
    0.1 ms over 2 s; a wrong term anywhere in the inverse would show up as a drift far above that.
    """
    n = round(2.0 / hold_s)
    edges = np.arange(n + 1) * hold_s
    y0 = sine_derivatives(np.zeros(1))
    start = flat_input(LAB, y0)
    x0 = (y0[0][0], y0[1][0], start["q2"][0], start["q2_dot"][0], start["i"][0])
    u = flat_input(LAB, sine_derivatives(edges[:-1] + 0.5 * hold_s))["u"]
    plant = Plant(LAB, x0)
    q1 = np.array([x0[0]] + [plant.advance(float(uk), hold_s)[0] for uk in u])
    err = np.abs(q1 - sine_derivatives(edges)[0])
    assert err.max() < bound_rad, f"max tracking error {err.max():.3g} rad"
    q2_end = flat_input(LAB, sine_derivatives(np.array([2.0])))["q2"][0]
    assert plant.state[2] == pytest.approx(q2_end, abs=1e-4)  # the motor followed its flat path


def _peaks(p: PlantParams) -> dict[str, float]:
    t = np.linspace(0.0, 2.0 * math.pi, 100_001)  # one full period of sin(t - 1)
    flat = flat_input(p, sine_derivatives(t))
    l_di_dt = flat["u"] - p.R * flat["i"] - p.Kb * flat["q2_dot"]
    return {
        "u": float(np.max(np.abs(flat["u"]))),
        "i": float(np.max(np.abs(flat["i"]))),
        "L_di_dt": float(np.max(np.abs(l_di_dt))),
    }


def test_paper_preset_needs_about_804_volts() -> None:
    """NOTES.md: tracking sin(t - 1) on the paper's plant needs ~804 V, ~803 V of it L di/dt."""
    peaks = _peaks(PAPER)
    assert peaks["u"] == pytest.approx(804.0, rel=0.01)
    assert peaks["L_di_dt"] == pytest.approx(803.0, rel=0.01)


def test_lab_preset_needs_about_2_2_volts_and_50_milliamps() -> None:
    peaks = _peaks(LAB)
    assert peaks["u"] == pytest.approx(2.2, rel=0.03)
    assert peaks["i"] == pytest.approx(0.05, rel=0.03)
    assert peaks["u"] < 12.0  # well inside the 12 V supply


def test_flat_input_rejects_short_derivative_list() -> None:
    with pytest.raises(ValueError, match=r"first 5 derivatives \(got 3 arrays\)"):
        flat_input(LAB, sine_derivatives(np.zeros(2))[:3])
