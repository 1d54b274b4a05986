"""Independent float64 reference of the controller in docs/controller.md.

Written from docs/controller.md and the paper (Sections III-IV), for tests only: it checks the
float32 C core (firmware/core/fj_controller.c) sample by sample. Straightforward textbook form,
plain Python floats; equation numbers are the paper's.

    ctrl = ReferenceController({"controller.discretisation": "zoh"})
    out = ctrl.step(y_r, y_r_dot, x)      # one sample; out["u"] is the voltage
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.linalg

__all__ = [
    "DEFAULTS",
    "DISCRETISATIONS",
    "ReferenceController",
    "SecondOrderFilter",
    "fuzzy_basis",
    "sat",
    "tau",
]

# Section IV of the paper (eqs 62-74), plus the product's switches and the drive's nominal gains.
DEFAULTS: dict[str, float | str | bool] = {
    "control.rate_hz": 1000.0,
    "controller.c1": 100.0,  # (67)
    "controller.c2": 13.0,  # (64), (68)
    "controller.c3": 100.0,  # (69)
    "controller.c4": 10.0,  # (65), (70)
    "controller.c5": 10.0,  # (66), (71)
    "controller.eta2": 2.0,  # (72)
    "controller.eta4": 1.0,  # (73)
    "controller.eta5": 1.0,  # (74)
    "controller.sigma2": 50.0,  # (72)
    "controller.sigma4": 50.0,  # (73)
    "controller.sigma5": 50.0,  # (74)
    "controller.omega": 200.0,  # (62)
    "controller.zeta": 0.9,  # (63)
    "controller.lpf_omega": 1.0,  # H_L(s) = 1/(s^2 + 1.414 s + 1)
    "controller.u_N": 10.0,  # (5)
    "controller.discretisation": "euler",
    "controller.scaling": False,
    "controller.fls": True,
    "controller.lambda_comp": True,
    "nominal.K": 30.0,
    "nominal.J1": 40.0,
    "nominal.N": 1.0,
    "nominal.Kt": 10.0,
    "nominal.J2": 40.0,
    "nominal.L": 300.0,
}

DISCRETISATIONS = ("euler", "zoh", "tustin")

_BOOL_KEYS = ("controller.scaling", "controller.fls", "controller.lambda_comp")
_STR_KEYS = ("controller.discretisation",)

# Fuzzy-set centres c_l = l - 3, l = 1..5 (memberships exp(-(z + 3 - l)^2 / 2), Section IV).
CENTRES = (-2.0, -1.0, 0.0, 1.0, 2.0)

BUTTERWORTH_ZETA = 1.0 / math.sqrt(2.0)  # 2 zeta = 1.414 in H_L(s)


# --------------------------------------------------------------------------------------------
# Building blocks
# --------------------------------------------------------------------------------------------


def sat(v: float, v_max: float) -> float:
    """Saturation (5)."""
    if v > v_max:
        return v_max
    if v < -v_max:
        return -v_max
    return v


def tau(v: float, v_max: float) -> float:
    """Smooth approximation of the saturation (6)."""
    return v_max * math.tanh(v / v_max)


def fuzzy_basis(inputs: Sequence[float]) -> list[float]:
    """Fuzzy basis functions (12) of the five diagonal rules, in log-sum-exp form.

    Rule l uses the l-th set, centre c_l, on every input:
    log prod_i mu(z_i) = -sum_i (z_i - c_l)^2 / 2 = -sum_i z_i^2 / 2 + c_l S - n c_l^2 / 2,
    S = sum_i z_i. The first term is common to all rules and cancels in the ratio (12).
    """
    n = len(inputs)
    total = math.fsum(float(z) for z in inputs)
    s = [c * total - 0.5 * n * c * c for c in CENTRES]
    m = max(s)
    e = [math.exp(sl - m) for sl in s]
    den = math.fsum(e)
    return [el / den for el in e]


class SecondOrderFilter:
    """F(omega, zeta): k1' = omega k2, k2' = -2 zeta omega k2 - omega (k1 - a)   (18-19).

    State x = (k1, k2), x' = A x + B a with A = [[0, omega], [-omega, -2 zeta omega]],
    B = [0, omega]^T; outputs k1 and its derivative omega k2. With zeta = 1/sqrt(2) it is the
    Butterworth omega^2 / (s^2 + sqrt(2) omega s + omega^2).

    kind = "command": the first call sets k1 = a_0, k2 = 0 (Lemma 1);
    kind = "lpf":     the first call sets k1 = k2 = 0.
    Later calls propagate from sample k-1 to k with "euler", "zoh" or "tustin".
    """

    def __init__(self, omega: float, zeta: float, ts: float, method: str = "euler", kind: str = "command") -> None:
        if method not in DISCRETISATIONS:
            raise ValueError(f"unknown discretisation {method!r}; expected one of {DISCRETISATIONS}")
        if kind not in ("command", "lpf"):
            raise ValueError(f"unknown filter kind {kind!r}")
        if not (omega > 0.0 and zeta > 0.0 and ts > 0.0):
            raise ValueError("filter needs omega > 0, zeta > 0, Ts > 0")
        self.omega = float(omega)
        self.zeta = float(zeta)
        self.ts = float(ts)
        self.method = method
        self.kind = kind
        self.A = np.array([[0.0, self.omega], [-self.omega, -2.0 * self.zeta * self.omega]])
        self.B = np.array([[0.0], [self.omega]])
        eye = np.eye(2)
        T = self.ts
        if method == "euler":
            # Forward Euler is stable iff the eigenvalues of I + T A lie in the unit disc;
            # for zeta <= 1 that is T < 2 zeta / omega.
            rho = max(abs(np.linalg.eigvals(eye + T * self.A)))
            if not rho < 1.0:
                raise ValueError(
                    f"forward Euler unstable for omega={omega}, zeta={zeta}, Ts={ts} "
                    f"(needs Ts < 2 zeta / omega = {2.0 * zeta / omega})"
                )
            phi = eye + T * self.A
            gam_prev = T * self.B
            gam_cur = np.zeros((2, 1))
        elif method == "zoh":
            phi = scipy.linalg.expm(self.A * T)  # Phi = e^{A T}
            gam_prev = np.linalg.solve(self.A, (phi - eye) @ self.B)  # A^{-1}(Phi - I) B
            gam_cur = np.zeros((2, 1))
        else:  # tustin
            m = np.linalg.inv(eye - 0.5 * T * self.A)
            phi = m @ (eye + 0.5 * T * self.A)
            gam_prev = 0.5 * T * (m @ self.B)
            gam_cur = gam_prev.copy()
        self.Phi = phi
        self.Gamma_prev = gam_prev  # multiplies a_{k-1}
        self.Gamma_cur = gam_cur  # multiplies a_k (tustin only)
        # plain-float copies for the per-sample arithmetic
        self._p = (float(phi[0, 0]), float(phi[0, 1]), float(phi[1, 0]), float(phi[1, 1]))
        self._gp = (float(gam_prev[0, 0]), float(gam_prev[1, 0]))
        self._gc = (float(gam_cur[0, 0]), float(gam_cur[1, 0]))
        self.reset()

    def reset(self) -> None:
        self.k1 = 0.0
        self.k2 = 0.0
        self.a_prev = 0.0
        self.started = False

    def step(self, a: float) -> tuple[float, float]:
        """Feed input a_k; return (k1, omega k2) at sample k."""
        a = float(a)
        if not self.started:
            self.started = True
            if self.kind == "command":
                self.k1, self.k2 = a, 0.0  # Lemma 1: kappa1(0) = alpha(0), kappa2(0) = 0
            else:
                self.k1, self.k2 = 0.0, 0.0
        else:
            p00, p01, p10, p11 = self._p
            k1 = p00 * self.k1 + p01 * self.k2 + self._gp[0] * self.a_prev + self._gc[0] * a
            k2 = p10 * self.k1 + p11 * self.k2 + self._gp[1] * self.a_prev + self._gc[1] * a
            self.k1, self.k2 = k1, k2
        self.a_prev = a
        return self.k1, self.omega * self.k2


# --------------------------------------------------------------------------------------------
# The controller
# --------------------------------------------------------------------------------------------


def _merge(params: Mapping[str, object] | None) -> dict[str, float | str | bool]:
    p: dict[str, float | str | bool] = dict(DEFAULTS)
    for key, value in (params or {}).items():
        if key not in DEFAULTS:
            raise KeyError(key)
        if key in _BOOL_KEYS:
            if isinstance(value, (bool, np.bool_)) or value in (0, 1):
                p[key] = bool(value)
            else:
                raise TypeError(f"{key} must be a bool, got {value!r}")
        elif key in _STR_KEYS:
            if not isinstance(value, str):
                raise TypeError(f"{key} must be a string, got {value!r}")
            p[key] = value
        else:
            p[key] = float(value)  # type: ignore[arg-type]
    return p


class ReferenceController:
    """Float64 reference of docs/controller.md ("One control step")."""

    def __init__(self, params: Mapping[str, object] | None = None) -> None:
        p = _merge(params)
        self.params = p
        rate = float(p["control.rate_hz"])
        if not rate > 0.0:
            raise ValueError("control.rate_hz must be > 0")
        self.ts = 1.0 / rate
        self.c = {i: float(p[f"controller.c{i}"]) for i in range(1, 6)}
        self.eta = {j: float(p[f"controller.eta{j}"]) for j in (2, 4, 5)}
        self.sigma = {j: float(p[f"controller.sigma{j}"]) for j in (2, 4, 5)}
        self.u_N = float(p["controller.u_N"])
        if not self.u_N > 0.0:
            raise ValueError("controller.u_N must be > 0")
        self.fls = bool(p["controller.fls"])
        self.lambda_comp = bool(p["controller.lambda_comp"])
        self.scaling = bool(p["controller.scaling"])
        method = str(p["controller.discretisation"])
        if method not in DISCRETISATIONS:
            raise ValueError(f"controller.discretisation must be one of {DISCRETISATIONS}, got {method!r}")
        self.method = method

        # Nominal chain gains (NOTES.md, "nominal-gain scaling"); unit gains = paper's literal form.
        if self.scaling:
            self.g2 = float(p["nominal.K"]) / (float(p["nominal.J1"]) * float(p["nominal.N"]))
            self.g4 = float(p["nominal.Kt"]) / float(p["nominal.J2"])
            self.g5 = 1.0 / float(p["nominal.L"])
        else:
            self.g2 = self.g4 = self.g5 = 1.0
        self.G = self.g2 * self.g4 * self.g5
        self.v_max = self.u_N * self.G  # saturation bound in z units

        omega = float(p["controller.omega"])
        zeta = float(p["controller.zeta"])
        lpf_omega = float(p["controller.lpf_omega"])
        # Command filters CF1..CF4 (18-19): alpha_i -> x_{i+1,c}
        self.cf = [SecondOrderFilter(omega, zeta, self.ts, method, "command") for _ in range(4)]
        # Butterworth LPFs H_L(s) for x3f, x5f, uf (4)
        self.lpf3 = SecondOrderFilter(lpf_omega, BUTTERWORTH_ZETA, self.ts, method, "lpf")
        self.lpf5 = SecondOrderFilter(lpf_omega, BUTTERWORTH_ZETA, self.ts, method, "lpf")
        self.lpfu = SecondOrderFilter(lpf_omega, BUTTERWORTH_ZETA, self.ts, method, "lpf")
        self.reset()

    def reset(self) -> None:
        """All states at 0 (NOTES.md, interpretation 4); filters back to their first call."""
        self.r = [0.0] * 6  # r[1..5]; r[0] unused
        self.theta = {j: [0.0] * 5 for j in (2, 4, 5)}
        self.lam_aux = 0.0  # the auxiliary lambda of step 5
        self.w_prev = 0.0  # sat(v) of the previous step (0 at k = 0)
        for f in (*self.cf, self.lpf3, self.lpf5, self.lpfu):
            f.reset()
        self.k = 0

    def copy(self) -> ReferenceController:
        return copy.deepcopy(self)

    def scale(self, x: Sequence[float]) -> list[float]:
        """z = (x1, x2, g2 x3, g2 x4, g2 g4 x5)."""
        return [float(x[0]), float(x[1]), self.g2 * float(x[2]), self.g2 * float(x[3]), self.g2 * self.g4 * float(x[4])]

    @staticmethod
    def _dot(a: Sequence[float], b: Sequence[float]) -> float:
        return math.fsum(ai * bi for ai, bi in zip(a, b, strict=True))

    def step(self, y_r: float, y_r_dot: float, x: Sequence[float]) -> dict[str, float]:
        if len(x) != 5:
            raise ValueError(f"x must have 5 entries, got {len(x)}")
        y_r = float(y_r)
        y_r_dot = float(y_r_dot)
        c = self.c
        r = self.r
        th = self.theta
        lam = self.lam_aux
        zero5 = [0.0] * 5

        z = self.scale(x)
        z1, z2, z3, z4, z5 = z

        # Step 1
        lam1 = z1 - y_r  # (16)
        v1 = lam1 - r[1]  # (17)
        alpha1 = -c[1] * lam1 + y_r_dot  # (23), (67)
        x2c, x2c_dot = self.cf[0].step(alpha1)  # (18-19)

        # Step 2
        lam2 = z2 - x2c  # (16)
        v2 = lam2 - r[2]  # (17)
        x3f = self.lpf3.step(z3)[0]  # (4)
        phi2 = fuzzy_basis((z1, z2, x3f)) if self.fls else list(zero5)  # (12)
        th2phi2 = self._dot(th[2], phi2) if self.fls else 0.0
        alpha2 = -c[2] * lam2 - th2phi2 - 0.5 * v2 - v1 + x2c_dot  # (31), (68)
        x3c, x3c_dot = self.cf[1].step(alpha2)

        # Step 3
        lam3 = z3 - x3c
        v3 = lam3 - r[3]
        alpha3 = -c[3] * lam3 - v2 + x3c_dot  # (38), (69)
        x4c, x4c_dot = self.cf[2].step(alpha3)

        # Step 4
        lam4 = z4 - x4c
        v4 = lam4 - r[4]
        x5f = self.lpf5.step(z5)[0]
        phi4 = fuzzy_basis((z1, z2, z3, z4, x5f)) if self.fls else list(zero5)
        th4phi4 = self._dot(th[4], phi4) if self.fls else 0.0
        alpha4 = -c[4] * lam4 - v3 - 0.5 * v4 - th4phi4 + x4c_dot  # (46), (70)
        x5c, x5c_dot = self.cf[3].step(alpha4)

        # Step 5
        lam5 = z5 - x5c - lam  # (16)
        v5 = lam5 - r[5]  # (17)
        uf = self.lpfu.step(self.w_prev)[0]  # u_f = H_L(s) u, one sample late
        phi5 = fuzzy_basis((z1, z2, z3, z4, z5, uf)) if self.fls else list(zero5)
        th5phi5 = self._dot(th[5], phi5) if self.fls else 0.0
        v = -c[5] * lam5 - v4 - th5phi5 - v5 - lam + x5c_dot  # (55), (71)
        w = sat(v, self.v_max)  # (5)
        u = w / self.G
        tau_v = tau(v, self.v_max)  # (6)

        out: dict[str, float] = {
            "k": float(self.k),
            "u": u,
            "v": v,
            "w": w,
            "tau": tau_v,
            "G": self.G,
            "v_max": self.v_max,
            "z1": z1,
            "z2": z2,
            "z3": z3,
            "z4": z4,
            "z5": z5,
            "lam1": lam1,
            "lam2": lam2,
            "lam3": lam3,
            "lam4": lam4,
            "lam5": lam5,
            "v1": v1,
            "v2": v2,
            "v3": v3,
            "v4": v4,
            "v5": v5,
            "alpha1": alpha1,
            "alpha2": alpha2,
            "alpha3": alpha3,
            "alpha4": alpha4,
            "x2c": x2c,
            "x3c": x3c,
            "x4c": x4c,
            "x5c": x5c,
            "x2c_dot": x2c_dot,
            "x3c_dot": x3c_dot,
            "x4c_dot": x4c_dot,
            "x5c_dot": x5c_dot,
            "r1": r[1],
            "r2": r[2],
            "r3": r[3],
            "r4": r[4],
            "r5": r[5],
            "lambda": lam,
            "theta2_norm": math.sqrt(self._dot(th[2], th[2])),
            "theta4_norm": math.sqrt(self._dot(th[4], th[4])),
            "theta5_norm": math.sqrt(self._dot(th[5], th[5])),
            "theta2": list(th[2]),
            "theta4": list(th[4]),
            "theta5": list(th[5]),
            "x3f": x3f,
            "x5f": x5f,
            "uf": uf,
            "phi2": phi2,
            "phi4": phi4,
            "phi5": phi5,
        }  # type: ignore[dict-item]

        # Forward Euler of every state, derivatives from this step's values.
        T = self.ts
        dr1 = -c[1] * r[1] + r[2] + (x2c - alpha1)  # (24)
        dr2 = -c[2] * r[2] + r[3] + (x3c - alpha2)  # (32), (64)
        dr3 = -c[3] * r[3] + r[4] + (x4c - alpha3)  # (39)
        dr4 = -c[4] * r[4] + r[5] + (x5c - alpha4)  # (47), (65)
        dr5 = -c[5] * r[5]  # (56), (66)
        if self.fls:
            dth = {
                2: [self.eta[2] * v2 * p - self.sigma[2] * t for p, t in zip(phi2, th[2], strict=True)],  # (33), (72)
                4: [self.eta[4] * v4 * p - self.sigma[4] * t for p, t in zip(phi4, th[4], strict=True)],  # (48), (73)
                5: [self.eta[5] * v5 * p - self.sigma[5] * t for p, t in zip(phi5, th[5], strict=True)],  # (57), (74)
            }
        dlam = (-lam + (tau_v - v)) if self.lambda_comp else 0.0  # below (50)

        self.r = [0.0, r[1] + T * dr1, r[2] + T * dr2, r[3] + T * dr3, r[4] + T * dr4, r[5] + T * dr5]
        if self.fls:
            self.theta = {j: [t + T * d for t, d in zip(th[j], dth[j], strict=True)] for j in (2, 4, 5)}
        self.lam_aux = lam + T * dlam if self.lambda_comp else 0.0
        self.w_prev = w
        self.k += 1
        return out
