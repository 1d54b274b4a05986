"""The C observer's steady-state Kalman gain (float32 Riccati iteration at init, fj_observer.c)
against SciPy's discrete algebraic Riccati solver in float64, on the same nominal model."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from flexjoint import core
from flexjoint.runs import scenario


def offline_gain(sc: scenario.Scenario) -> np.ndarray:
    """The textbook design (docs/controller.md, "State estimation") in float64."""
    g = {k: sc.number(f"nominal.{k}") for k in ("K", "J1", "N", "Kt", "J2", "F1", "F2")}
    T = 1.0 / sc.rate_hz
    a1, a2 = g["K"] / g["J1"], g["K"] / (g["N"] ** 2 * g["J2"])
    A = np.zeros((6, 6))
    A[0, 1] = 1.0
    A[1, [0, 1, 2, 4]] = [-a1, -g["F1"] / g["J1"], a1, 1.0]
    A[2, 3] = 1.0
    A[3, [0, 2, 3, 5]] = [a2, -a2, -g["F2"] / g["J2"], 1.0]
    Phi = scipy.linalg.expm(A * T)
    q = {k: sc.number(f"estimator.obs_{k}") for k in ("q_w1", "q_w2", "q_d1", "q_d2", "r_link", "r_motor")}
    Q = np.diag([0.0, q["q_w1"], 0.0, q["q_w2"], q["q_d1"], q["q_d2"]]) * T
    link = q["r_link"] * 2 * math.pi / sc.number("sensors.encoder_cpr_link")
    motor = q["r_motor"] * 2 * math.pi / (sc.number("sensors.encoder_cpr_motor") * g["N"])
    R = np.diag([link**2, motor**2])
    H = np.zeros((2, 6))
    H[0, 0] = H[1, 2] = 1.0
    P = scipy.linalg.solve_discrete_are(Phi.T, H.T, Q, R)
    return P @ H.T @ np.linalg.inv(H @ P @ H.T + R)


@pytest.mark.parametrize(
    "extra",
    [
        [],
        ["estimator.obs_q_d1=1", "estimator.obs_q_d2=10000", "estimator.obs_r_link=1"],
        ["nominal.K=1.2", "nominal.J1=0.005", "control.rate_hz=2000"],
    ],
)
def test_gain_matches_scipy(extra: list[str]) -> None:
    sc = scenario.load("lab", ['estimator.method="observer"', *extra])
    loop = core.Loop(sc.drive_config())
    got, want = loop.observer_gain(), offline_gain(sc)
    assert np.all(np.abs(got - want) <= 1e-3 * np.abs(want) + 1e-9), (got, want)  # float32 Riccati: 0.06 % on the slow d1 row


def test_no_gain_without_the_observer() -> None:
    loop = core.Loop(scenario.load("lab", ['estimator.method="backward_euler"']).drive_config())
    assert not np.any(loop.observer_gain())
