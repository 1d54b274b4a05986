"""Tests of the float64 reference controller (tests/python/reference_controller.py).

The reference itself checks the C core; these tests check the reference against docs/controller.md,
against scipy's discretisations and against hand computation of the paper's eqs (67)-(74).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from reference_controller import (
    DEFAULTS,
    ReferenceController,
    SecondOrderFilter,
    fuzzy_basis,
    sat,
    tau,
)

TS = 1e-3


def _inputs(n: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(size=n)


def _run(f: SecondOrderFilter, a: np.ndarray) -> np.ndarray:
    """Full-state trajectory (k1, k2) of the filter for the input sequence a."""
    out = []
    for ak in a:
        f.step(ak)
        out.append((f.k1, f.k2))
    return np.array(out)


def _naive_basis(zs) -> list[float]:
    """Eq. (12) with memberships exp(-(z + 3 - l)^2 / 2), l = 1..5, as a product of exponentials."""
    prods = []
    for rule in range(1, 6):  # l of eq. (12)
        p = 1.0
        for z in zs:
            p *= math.exp(-((z + 3 - rule) ** 2) / 2.0)
        prods.append(p)
    s = sum(prods)
    return [p / s for p in prods]


# ------------------------------------------------------------------------------------------
# Second-order filter
# ------------------------------------------------------------------------------------------

FILTER_CASES = [(200.0, 0.9), (1.0, 1.0 / math.sqrt(2.0)), (700.0, 0.5)]


@pytest.mark.parametrize("omega,zeta", FILTER_CASES)
def test_filter_matrices(omega, zeta):
    f = SecondOrderFilter(omega, zeta, TS, "zoh")
    np.testing.assert_array_equal(f.A, [[0.0, omega], [-omega, -2.0 * zeta * omega]])
    np.testing.assert_array_equal(f.B, [[0.0], [omega]])


@pytest.mark.parametrize("omega,zeta", FILTER_CASES)
def test_zoh_matches_cont2discrete(omega, zeta):
    f = SecondOrderFilter(omega, zeta, TS, "zoh", kind="lpf")
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((f.A, f.B, np.eye(2), np.zeros((2, 1))), TS, method="zoh")
    np.testing.assert_allclose(f.Phi, ad, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(f.Gamma_prev, bd, rtol=1e-12, atol=1e-14)
    # propagation: x_k = Ad x_{k-1} + Bd a_{k-1}, x_0 = 0 (LPF init)
    a = _inputs(300)
    got = _run(f, a)
    x = np.zeros(2)
    ref = [x.copy()]
    for k in range(1, len(a)):
        x = ad @ x + bd[:, 0] * a[k - 1]
        ref.append(x.copy())
    np.testing.assert_allclose(got, np.array(ref), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("omega,zeta", FILTER_CASES)
@pytest.mark.parametrize("kind", ["lpf", "command"])
def test_tustin_matches_cont2discrete_bilinear(omega, zeta, kind):
    f = SecondOrderFilter(omega, zeta, TS, "tustin", kind=kind)
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((f.A, f.B, np.eye(2), np.zeros((2, 1))), TS, method="bilinear")
    a = _inputs(300, seed=2) + 0.5
    got = _run(f, a)
    # scipy's realisation: w_{k+1} = Ad w_k + Bd a_k, x_k = Cd w_k + Dd a_k (same transfer function)
    x0 = np.array([a[0], 0.0]) if kind == "command" else np.zeros(2)
    w = np.linalg.solve(cd, x0 - dd[:, 0] * a[0])
    ref = []
    for ak in a:
        ref.append(cd @ w + dd[:, 0] * ak)
        w = ad @ w + bd[:, 0] * ak
    np.testing.assert_allclose(got, np.array(ref), rtol=1e-9, atol=1e-11)


@pytest.mark.parametrize("omega,zeta", FILTER_CASES)
def test_euler_explicit_formula(omega, zeta):
    f = SecondOrderFilter(omega, zeta, TS, "euler", kind="command")
    a = _inputs(200, seed=3)
    got = _run(f, a)
    k1, k2 = a[0], 0.0
    ref = [(k1, k2)]
    for k in range(1, len(a)):
        k1, k2 = (k1 + TS * omega * k2, k2 + TS * (-2.0 * zeta * omega * k2 - omega * (k1 - a[k - 1])))
        ref.append((k1, k2))
    np.testing.assert_allclose(got, np.array(ref), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("method", ["euler", "zoh", "tustin"])
@pytest.mark.parametrize("omega,zeta,seconds", [(200.0, 0.9, 0.2), (1.0, 1.0 / math.sqrt(2.0), 25.0)])
def test_step_response_converges(method, omega, zeta, seconds):
    f = SecondOrderFilter(omega, zeta, TS, method, kind="lpf")
    value = deriv = None
    for _ in range(int(seconds / TS)):
        value, deriv = f.step(1.5)
    assert value == pytest.approx(1.5, abs=1e-5)
    assert deriv == pytest.approx(0.0, abs=1e-5)


@pytest.mark.parametrize("method", ["euler", "zoh", "tustin"])
def test_first_call_init(method):
    cf = SecondOrderFilter(200.0, 0.9, TS, method, kind="command")
    assert cf.step(-3.25) == (-3.25, 0.0)  # Lemma 1: kappa1(0) = alpha(0), kappa2(0) = 0
    lpf = SecondOrderFilter(1.0, 1.0 / math.sqrt(2.0), TS, method, kind="lpf")
    assert lpf.step(7.0) == (0.0, 0.0)
    # second call moves towards the input
    value, deriv = lpf.step(7.0)
    assert 0.0 <= value < 7.0
    if method == "euler":
        assert value == 0.0 and deriv == pytest.approx(TS * 1.0 * 7.0 * 1.0)
    assert deriv > 0.0
    cf.reset()
    assert cf.step(2.0) == (2.0, 0.0)


def test_filter_derivative_output_is_omega_k2():
    f = SecondOrderFilter(200.0, 0.9, TS, "zoh")
    for a in _inputs(50, seed=4):
        value, deriv = f.step(a)
        assert value == f.k1
        assert deriv == 200.0 * f.k2


def test_euler_stability_check():
    with pytest.raises(ValueError):
        SecondOrderFilter(200.0, 0.9, 0.01, "euler")  # Ts > 2 zeta / omega = 9 ms
    SecondOrderFilter(200.0, 0.9, 0.0089, "euler")
    SecondOrderFilter(200.0, 0.9, 0.01, "zoh")
    SecondOrderFilter(200.0, 0.9, 0.01, "tustin")
    with pytest.raises(ValueError):
        ReferenceController({"control.rate_hz": 100.0})
    ReferenceController({"control.rate_hz": 100.0, "controller.discretisation": "zoh"})
    with pytest.raises(ValueError):
        SecondOrderFilter(200.0, 0.9, TS, "backward")


# ------------------------------------------------------------------------------------------
# Fuzzy basis
# ------------------------------------------------------------------------------------------


def test_basis_matches_naive_product():
    rng = np.random.default_rng(5)
    for n in (3, 5, 6):
        for _ in range(200):
            zs = rng.uniform(-5.0, 5.0, size=n)
            got = fuzzy_basis(zs)
            ref = _naive_basis(zs)
            np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-15)
            assert math.fsum(got) == pytest.approx(1.0, abs=1e-15)
    # per-component |z| < 5 across the board
    for zs in ([4.9, -4.9, 4.9], [0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 2.0, -1.5, 0.3, 4.0, -2.0]):
        np.testing.assert_allclose(fuzzy_basis(zs), _naive_basis(zs), rtol=1e-9, atol=1e-15)


def test_basis_huge_inputs():
    for zs in ([1e9, 0.0, 0.0], [-1e9] * 5, [1e9, -3e8, 2.0, 1e9, 5.0, 7e8], [1e300, 1e300, 1e300]):
        phi = fuzzy_basis(zs)
        assert all(math.isfinite(p) for p in phi)
        assert math.fsum(phi) == pytest.approx(1.0)
        assert max(phi) == 1.0  # one rule dominates completely
    assert fuzzy_basis([1e9, 0.0, 0.0])[4] == 1.0
    assert fuzzy_basis([-1e9] * 5)[0] == 1.0
    # the naive product underflows to 0/0
    with np.errstate(invalid="ignore", divide="ignore"):
        zs = np.array([1e9, 0.0, 0.0])
        c = np.arange(-2.0, 3.0)
        prods = np.prod(np.exp(-((zs[None, :] - c[:, None]) ** 2) / 2.0), axis=1)
        naive = prods / prods.sum()
    assert np.isnan(naive).all()


def test_basis_symmetric_and_depends_on_sum():
    assert fuzzy_basis([0.0, 0.0, 0.0]) == pytest.approx(fuzzy_basis([0.0, 0.0, 0.0])[::-1])
    np.testing.assert_allclose(fuzzy_basis([1.0, -0.5, 0.2]), fuzzy_basis([0.7, 0.0, 0.0]), rtol=1e-14)


# ------------------------------------------------------------------------------------------
# Paper-literal eqs (62)-(74), hand computation with the defaults
# ------------------------------------------------------------------------------------------


def test_defaults_are_the_papers():
    assert DEFAULTS["control.rate_hz"] == 1000
    assert [DEFAULTS[f"controller.c{i}"] for i in range(1, 6)] == [100, 13, 100, 10, 10]
    assert [DEFAULTS[f"controller.eta{j}"] for j in (2, 4, 5)] == [2, 1, 1]
    assert [DEFAULTS[f"controller.sigma{j}"] for j in (2, 4, 5)] == [50, 50, 50]
    assert DEFAULTS["controller.omega"] == 200 and DEFAULTS["controller.zeta"] == 0.9
    assert DEFAULTS["controller.u_N"] == 10.0 and DEFAULTS["controller.lpf_omega"] == 1.0
    assert DEFAULTS["controller.discretisation"] == "euler"
    assert DEFAULTS["controller.scaling"] is False
    assert DEFAULTS["controller.fls"] is True and DEFAULTS["controller.lambda_comp"] is True
    ctrl = ReferenceController()
    assert ctrl.ts == pytest.approx(1e-3)
    assert ctrl.G == 1.0 and ctrl.v_max == 10.0


def test_unknown_key():
    with pytest.raises(KeyError, match="controller.c6"):
        ReferenceController({"controller.c6": 1.0})
    with pytest.raises(ValueError):
        ReferenceController({"controller.discretisation": "rk4"})


def test_hand_computed_first_two_steps():
    ctrl = ReferenceController()
    T, u_N = 1e-3, 10.0
    x = [0.03, 0.01, 0.0, 0.0, 0.0]  # the paper's initial state
    y_r, y_r_dot = math.sin(-1.0), math.cos(-1.0)
    o = ctrl.step(y_r, y_r_dot, x)

    lam1 = 0.03 - y_r
    alpha1 = -100.0 * lam1 + y_r_dot  # (67)
    assert o["lam1"] == pytest.approx(lam1, rel=1e-15)
    assert o["alpha1"] == pytest.approx(alpha1, rel=1e-15)
    assert (o["x2c"], o["x2c_dot"]) == (o["alpha1"], 0.0)  # kappa1(0) = alpha1(0)
    v1 = lam1
    lam2 = 0.01 - alpha1
    v2 = lam2
    alpha2 = -13.0 * lam2 - 0.0 - 0.5 * v2 - v1 + 0.0  # (68), theta2 = 0
    assert o["alpha2"] == pytest.approx(alpha2, rel=1e-14)
    lam3 = 0.0 - alpha2
    alpha3 = -100.0 * lam3 - v2  # (69)
    assert o["alpha3"] == pytest.approx(alpha3, rel=1e-14)
    v3 = lam3
    lam4 = 0.0 - alpha3
    v4 = lam4
    alpha4 = -10.0 * lam4 - v3 - 0.5 * v4 - 0.0  # (70)
    assert o["alpha4"] == pytest.approx(alpha4, rel=1e-14)
    lam5 = 0.0 - alpha4 - 0.0
    v5 = lam5
    v = -10.0 * lam5 - v4 - 0.0 - v5 - 0.0 + 0.0  # (71)
    assert o["v"] == pytest.approx(v, rel=1e-14)
    assert o["w"] == max(-u_N, min(u_N, v))
    assert o["u"] == o["w"]
    assert (o["x3f"], o["x5f"], o["uf"]) == (0.0, 0.0, 0.0)
    phi2 = _naive_basis([0.03, 0.01, 0.0])
    phi4 = _naive_basis([0.03, 0.01, 0.0, 0.0, 0.0])
    phi5 = _naive_basis([0.03, 0.01, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(o["phi2"], phi2, rtol=1e-13)
    np.testing.assert_allclose(o["phi5"], phi5, rtol=1e-13)
    for key in ("r1", "r2", "r3", "r4", "r5", "lambda", "theta2_norm", "theta4_norm", "theta5_norm"):
        assert o[key] == 0.0

    # Euler updates after step 0: (72)-(74) and the lambda auxiliary
    theta2 = [T * (2.0 * v2 * p) for p in phi2]
    theta4 = [T * (1.0 * v4 * p) for p in phi4]
    theta5 = [T * (1.0 * v5 * p) for p in phi5]
    lam_aux = T * (u_N * math.tanh(v / u_N) - v)

    # step 1, same measurement, reference one sample later
    y_r1, y_r1_dot = math.sin(T - 1.0), math.cos(T - 1.0)
    o1 = ctrl.step(y_r1, y_r1_dot, x)
    # r_i' = -c_i r_i + r_{i+1} + (x_{i+1,c} - alpha_i) = 0 at k = 0 because x_{i+1,c} = alpha_i
    for key in ("r1", "r2", "r3", "r4", "r5"):
        assert o1[key] == 0.0
    assert o1["lambda"] == pytest.approx(lam_aux, rel=1e-14)
    assert o1["theta2_norm"] == pytest.approx(math.hypot(*theta2), rel=1e-13)
    assert o1["theta4_norm"] == pytest.approx(math.hypot(*theta4), rel=1e-13)
    assert o1["theta5_norm"] == pytest.approx(math.hypot(*theta5), rel=1e-13)
    # Euler command filter: k1 = alpha(0) + T omega * 0, k2 = 0 + T(0 - omega (k1 - alpha(0))) = 0
    assert (o1["x2c"], o1["x2c_dot"]) == (alpha1, 0.0)
    lam1b = 0.03 - y_r1
    assert o1["alpha1"] == pytest.approx(-100.0 * lam1b + y_r1_dot, rel=1e-15)  # (67)
    lam2b = 0.01 - alpha1
    v2b = lam2b
    alpha2b = -13.0 * lam2b - float(np.dot(theta2, phi2)) - 0.5 * v2b - lam1b + 0.0  # (68), x3f still 0 -> same phi2
    np.testing.assert_allclose(o1["phi2"], phi2, rtol=1e-13)
    assert o1["alpha2"] == pytest.approx(alpha2b, rel=1e-13)
    # (71) with the lambda term: lam5 = -x5c - lambda, v5 = lam5
    lam5b = 0.0 - o1["x5c"] - lam_aux
    assert o1["lam5"] == pytest.approx(lam5b, rel=1e-13)
    th5phi5 = float(np.dot(theta5, o1["phi5"]))
    vb = -10.0 * lam5b - o1["v4"] - th5phi5 - lam5b - lam_aux + o1["x5c_dot"]
    assert o1["v"] == pytest.approx(vb, rel=1e-13)
    # uf is fed w of step 0; the Euler LPF still returns 0 at step 1 (input a_{k-1} = w_{-1} = 0)
    assert o1["uf"] == 0.0


@pytest.mark.parametrize("method", ["euler", "zoh", "tustin"])
def test_r5_stays_zero_and_compensators_move(method):
    ctrl = ReferenceController({"controller.discretisation": method})
    moved = False
    for k in range(3000):
        t = k * 1e-3
        x = [0.03 + 0.1 * math.sin(t), 0.01 * math.cos(3 * t), 0.05 * t, 0.1, -0.2]
        o = ctrl.step(math.sin(t - 1.0), math.cos(t - 1.0), x)
        assert o["r5"] == 0.0
        assert all(math.isfinite(o[key]) for key in ("u", "v", "r1", "r4", "lambda"))
        moved = moved or abs(o["r1"]) > 0.0
    assert moved
    assert ctrl.r[5] == 0.0


def test_returned_keys():
    o = ReferenceController().step(0.0, 0.0, [0.0] * 5)
    keys = (
        ["u", "v", "w", "lambda", "theta2_norm", "theta4_norm", "theta5_norm", "x3f", "x5f", "uf"]
        + [f"lam{i}" for i in range(1, 6)]
        + [f"v{i}" for i in range(1, 6)]
        + [f"r{i}" for i in range(1, 6)]
        + [f"alpha{i}" for i in range(1, 5)]
        + [f"x{i}c" for i in range(2, 6)]
        + [f"x{i}c_dot" for i in range(2, 6)]
    )
    for key in keys:
        assert isinstance(o[key], float), key
    for key in ("phi2", "phi4", "phi5"):
        assert len(o[key]) == 5


# ------------------------------------------------------------------------------------------
# Switches, saturation, scaling
# ------------------------------------------------------------------------------------------


def _drive(ctrl: ReferenceController, n: int):
    outs = []
    for k in range(n):
        t = k * 1e-3
        x = [0.03 + 0.2 * math.sin(2 * t), 0.4 * math.cos(2 * t), 0.1 * t, 0.1, 0.01 * k % 3]
        outs.append(ctrl.step(math.sin(t - 1.0), math.cos(t - 1.0), x))
    return outs


def test_fls_off_keeps_theta_zero():
    on = _drive(ReferenceController(), 200)
    assert on[-1]["theta2_norm"] > 0.0 and on[-1]["theta5_norm"] > 0.0
    ctrl = ReferenceController({"controller.fls": False})
    for o in _drive(ctrl, 200):
        assert o["theta2_norm"] == o["theta4_norm"] == o["theta5_norm"] == 0.0
        assert o["phi2"] == [0.0] * 5
    assert all(t == 0.0 for j in (2, 4, 5) for t in ctrl.theta[j])


def test_lambda_comp_off_keeps_lambda_zero():
    on = _drive(ReferenceController(), 50)
    assert any(o["lambda"] != 0.0 for o in on)
    ctrl = ReferenceController({"controller.lambda_comp": False})
    outs = _drive(ctrl, 200)
    assert any(abs(o["v"]) > 10.0 for o in outs)  # saturated, yet
    assert all(o["lambda"] == 0.0 for o in outs)
    assert ctrl.lam_aux == 0.0


@pytest.mark.parametrize("err", [50.0, -50.0])
def test_saturation_and_lambda_direction(err):
    ctrl = ReferenceController()
    x = [err, 0.0, 0.0, 0.0, 0.0]
    o = ctrl.step(0.0, 0.0, x)
    assert abs(o["v"]) > 1e3
    assert o["u"] == math.copysign(10.0, o["v"]) and o["w"] == o["u"]
    # lambda_1 = lambda_0 + T (-lambda_0 + tau(v) - v), lambda_0 = 0
    lam_new = ctrl.lam_aux
    assert lam_new == pytest.approx(1e-3 * (tau(o["v"], 10.0) - o["v"]), rel=1e-14)
    assert lam_new * o["v"] < 0.0
    # same state with and without the new lambda: v(lambda) - v(0) = c5 * lambda (eqs 16, 55),
    # so the update reduces |v|
    twin = ctrl.copy()
    twin.lam_aux = 0.0
    a = ctrl.step(0.0, 0.0, x)
    b = twin.step(0.0, 0.0, x)
    assert a["v"] - b["v"] == pytest.approx(10.0 * lam_new, rel=1e-9)
    assert abs(a["v"]) < abs(b["v"])
    assert abs(a["u"]) <= 10.0


def test_sat_and_tau():
    assert sat(3.0, 2.0) == 2.0 and sat(-3.0, 2.0) == -2.0 and sat(1.5, 2.0) == 1.5
    assert tau(1e9, 10.0) == pytest.approx(10.0)
    assert tau(1e-3, 10.0) == pytest.approx(1e-3, rel=1e-8)


def test_scaling():
    ctrl = ReferenceController({"controller.scaling": True})
    g2, g4, g5 = 30.0 / 40.0, 10.0 / 40.0, 1.0 / 300.0
    G = g2 * g4 * g5
    assert ctrl.G == pytest.approx(G, rel=1e-15)
    assert ctrl.v_max == pytest.approx(10.0 * G, rel=1e-15)
    x = [0.03, 0.01, 0.2, -0.1, 0.05]
    o = ctrl.step(math.sin(-1.0), math.cos(-1.0), x)
    assert [o[f"z{i}"] for i in range(1, 6)] == pytest.approx([0.03, 0.01, g2 * 0.2, g2 * -0.1, g2 * g4 * 0.05], rel=1e-15)
    assert o["lam3"] == pytest.approx(g2 * 0.2 - o["x3c"], rel=1e-14)
    for out in [o] + _drive(ctrl, 500):
        assert out["w"] == sat(out["v"], 10.0 * G)
        assert out["u"] == pytest.approx(out["w"] / G, rel=1e-14)
        assert abs(out["u"]) <= 10.0 * (1 + 1e-14)
    # saturated both ways with a huge error
    for err in (5.0, -5.0):
        o = ReferenceController({"controller.scaling": True}).step(0.0, 0.0, [err, 0, 0, 0, 0])
        assert o["u"] == pytest.approx(math.copysign(10.0, o["v"]), rel=1e-14)
    # nominal gains change with the nominal parameters
    c2 = ReferenceController(
        {
            "controller.scaling": True,
            "nominal.K": 1.5,
            "nominal.J1": 4e-3,
            "nominal.N": 70.0,
            "nominal.Kt": 0.03,
            "nominal.J2": 2e-6,
            "nominal.L": 1e-3,
        }
    )
    assert c2.G == pytest.approx((1.5 / (4e-3 * 70)) * (0.03 / 2e-6) * 1e3, rel=1e-14)
    # scaling off: unit gains whatever the nominal parameters
    assert ReferenceController({"nominal.K": 1.5}).G == 1.0
