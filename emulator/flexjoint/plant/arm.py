"""Plant model: single-link flexible joint driven by a brushed DC motor (paper, Section II.A, eq. 1).

States ``x = (q1, q1', q2, q2', i)`` (the paper's x1..x5): link angle [rad], link speed [rad/s],
motor-shaft angle [rad], motor-shaft speed [rad/s], armature current [A]. Input ``u``: armature
voltage [V]. Eq. (1)::

    J1 q1'' + F1 q1' + K (q1 - q2/N) + m g d cos q1 = 0
    J2 q2'' + F2 q2' - (K/N) (q1 - q2/N)            = Kt i
    L i' + R i + Kb q2'                             = u

The electrical equation is used with the physically correct sign, ``L i' = u - R i - Kb q2'``; the
paper's eq. (2) prints ``-u/L``, which reverses the control direction (see NOTES.md).

``cos q1`` means q1 = 0 is the horizontal link: gravity torque is largest there.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from flexjoint import core

__all__ = [
    "State",
    "Rhs",
    "PlantParams",
    "PRESETS",
    "Coefficients",
    "coefficients",
    "make_rhs",
    "derivatives",
    "Plant",
    "flat_input",
    "sine_derivatives",
]

State = tuple[float, float, float, float, float]
"""Plant state ``(q1, q1', q2, q2', i)`` in rad, rad/s, rad, rad/s, A."""

Rhs = Callable[[float, float, float, float, float, float], State]
"""Compiled right-hand side ``f(q1, q1', q2, q2', i, u) -> x'`` for one parameter set."""

_POSITIVE = frozenset({"J1", "J2", "Kt", "R", "L", "K", "N", "g"})

_BOUND_TEXT = {"any": "", ">0": " and > 0", ">=0": " and >= 0"}


def _require_real(name: str, value: object, bound: Literal["any", ">0", ">=0"] = "any") -> float:
    """Return ``value`` as a float, or raise ``ValueError("<name> must be finite ... (got ...)")``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be finite{_BOUND_TEXT[bound]} (got {value!r})")
    x = float(value)
    if (bound == ">0" and not x > 0) or (bound == ">=0" and not x >= 0):
        raise ValueError(f"{name} must be finite{_BOUND_TEXT[bound]} (got {value!r})")
    return x


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of eq. (1), SI units. Call :meth:`validate` before use."""

    J1: float
    """Link inertia about the joint axis [kg m^2] (> 0)."""
    J2: float
    """Motor rotor inertia, motor side of the gear [kg m^2] (> 0)."""
    Kt: float
    """Motor torque constant [N m/A] (> 0)."""
    Kb: float
    """Back-emf constant [V s/rad] (>= 0; the paper labels it N m/A)."""
    R: float
    """Armature resistance [ohm] (> 0)."""
    L: float
    """Armature inductance [H] (> 0)."""
    K: float
    """Joint spring stiffness, link side [N m/rad] (> 0)."""
    N: float
    """Gear ratio, motor angle / link angle (> 0)."""
    F1: float
    """Link viscous friction [N m s/rad] (>= 0)."""
    F2: float
    """Motor viscous friction [N m s/rad] (>= 0)."""
    m: float
    """Link mass [kg] (>= 0)."""
    d: float
    """Distance from the joint axis to the link's centre of gravity [m] (>= 0)."""
    g: float
    """Gravitational acceleration [m/s^2] (> 0)."""

    def validate(self) -> PlantParams:
        """Check every field; raise ``ValueError`` naming the first bad one as ``plant.<name>``.

        All fields must be finite real numbers; J1, J2, Kt, R, L, K, N, g must be > 0 and
        Kb, F1, F2, m, d must be >= 0. Returns ``self`` so calls can be chained.
        """
        for f in dataclasses.fields(self):
            bound: Literal[">0", ">=0"] = ">0" if f.name in _POSITIVE else ">=0"
            _require_real(f"plant.{f.name}", getattr(self, f.name), bound)
        return self

    def replace(self, **changes: float) -> PlantParams:
        """Return a copy with some fields changed (``dataclasses.replace``); not validated."""
        return dataclasses.replace(self, **changes)


PRESETS: dict[str, PlantParams] = {
    # Section IV of the paper (Kb is given there in N m/A; it is V s/rad).
    "paper": PlantParams(
        J1=40.0,
        J2=40.0,
        Kt=10.0,
        Kb=0.976,
        R=4.5,
        L=300.0,
        K=30.0,
        N=1.0,
        F1=0.05,
        F2=0.05,
        m=0.102,
        d=0.4,
        g=9.8,
    ),
    # NOTES.md, "a realistic lab joint": Quanser-like rotary flexible joint, geared DC motor.
    "lab": PlantParams(
        J1=4e-3,
        J2=2e-6,
        Kt=0.03,
        Kb=0.03,
        R=2.6,
        L=1e-3,
        K=1.5,
        N=70.0,
        F1=5e-4,
        F2=1e-6,
        m=0.1,
        d=0.1,
        g=9.8,
    ),
}
"""Named parameter sets: ``"paper"`` (Section IV) and ``"lab"`` (NOTES.md)."""


Coefficients = tuple[float, float, float, float, float, float, float, float, float, float]
"""Eq. (1) folded for one parameter set: ``(grav, fric1, spring1, inv_n, spring2, fric2, torque, res,
emf, inv_l)`` as :func:`make_rhs` names them (the fields of the compiled ``fj_plant_t``)."""


def coefficients(p: PlantParams) -> Coefficients:
    """The coefficients of eq. (1) for ``p``, folded once (:func:`make_rhs` and the compiled arm)."""
    return (
        p.m * p.g * p.d / p.J1,
        p.F1 / p.J1,
        p.K / p.J1,
        1.0 / p.N,
        p.K / (p.J2 * p.N),
        p.F2 / p.J2,
        p.Kt / p.J2,
        p.R,
        p.Kb,
        1.0 / p.L,
    )


def make_rhs(p: PlantParams) -> Rhs:
    """Compile eq. (1) for ``p`` into a scalar function ``f(q1, q1', q2, q2', i, u) -> x'``.

    The coefficients are folded once (:func:`coefficients`); the returned closure uses plain floats
    and ``math`` only. It is the reference of the compiled right-hand side that :class:`Plant`
    integrates (``fj_plant.c`` evaluates the same expressions in the same order)::

        q1'' = (-m g d cos q1 - F1 q1' - K (q1 - q2/N)) / J1
        q2'' = ((K/N) (q1 - q2/N) - F2 q2' + Kt i) / J2
        i'   = (u - R i - Kb q2') / L
    """
    grav, fric1, spring1, inv_n, spring2, fric2, torque, res, emf, inv_l = coefficients(p)
    cos = math.cos

    def rhs(q1: float, w1: float, q2: float, w2: float, i: float, u: float) -> State:
        twist = q1 - q2 * inv_n
        return (
            w1,
            -grav * cos(q1) - fric1 * w1 - spring1 * twist,
            w2,
            spring2 * twist - fric2 * w2 + torque * i,
            (u - res * i - emf * w2) * inv_l,
        )

    return rhs


def derivatives(x: Sequence[float], u: float, p: PlantParams) -> State:
    """Time derivative of the state, eq. (1) with ``L i' = u - R i - Kb q2'``.

    ``x = (q1, q1', q2, q2', i)``, ``u`` the armature voltage. ``p`` is not validated here
    (hot path); :class:`Plant` validates at construction.
    """
    q1, w1, q2, w2, i = x
    return make_rhs(p)(float(q1), float(w1), float(q2), float(w2), float(i), float(u))


class Plant:
    """Eq. (1) integrated with classic fixed-step RK4 under a zero-order-hold input.

    ``advance(u, dt)`` holds ``u`` constant over ``dt`` and takes
    ``n = ceil(dt / substep_s - 1e-9)`` equal RK4 sub-steps of ``dt / n``, in compiled code
    (``fj_plant_advance`` in the package's library, ``firmware/ports/python/fj_plant.h``): the
    operations of an RK4 over :func:`make_rhs` in Python, in the same order, so the same numbers bit
    for bit (``tests/python/test_plant.py`` holds that Python RK4 as the reference).
    """

    def __init__(
        self,
        params: PlantParams,
        x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0, 0.0),
        substep_s: float = 2.5e-4,
    ) -> None:
        self._params = params.validate()
        self._substep = _require_real("plant.substep_s", substep_s, ">0")
        self.model = core.PlantModel(*coefficients(params), self._substep)
        """The compiled arm's coefficients (``fj_plant_t``), for the batched loop of ``runs.sim``."""
        self._buf = (ctypes.c_double * 5)()
        self._advance = core.lib().fj_plant_advance
        self._x: State = self._check_state(x0)
        self._t = 0.0

    @staticmethod
    def _check_state(x: Sequence[float]) -> State:
        if len(x) != 5:
            raise ValueError(f"plant.x0 must have 5 entries (q1, q1', q2, q2', i) (got {len(x)})")
        q1, w1, q2, w2, i = (_require_real(f"plant.x0[{k}]", v) for k, v in enumerate(x))
        return (q1, w1, q2, w2, i)

    @property
    def params(self) -> PlantParams:
        """The (validated) parameters."""
        return self._params

    @property
    def state(self) -> State:
        """Current state ``(q1, q1', q2, q2', i)``."""
        return self._x

    @property
    def t(self) -> float:
        """Simulated time since construction or the last :meth:`reset` [s]."""
        return self._t

    def reset(self, x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0, 0.0), t: float = 0.0) -> None:
        """Set the state and the clock."""
        self._x = self._check_state(x0)
        self._t = _require_real("plant.t", t)

    def set_state(self, x: State, t: float) -> None:
        """Sets the state and the clock as they are, unchecked (a diverged arm's too): where a batch
        of periods integrated elsewhere (``runs.plant_side``) left them."""
        self._x = x
        self._t = t

    def advance(self, u: float, dt: float) -> State:
        """Integrate over ``dt`` seconds with the voltage ``u`` held constant; return the new state.

        Raises ``ValueError`` for a non-finite ``u`` (an actuator must never pass NaN on) or a
        ``dt`` that is not finite and > 0.
        """
        if not math.isfinite(u):
            raise ValueError(f"plant.advance: u must be finite (got {u!r})")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"plant.advance: dt must be finite and > 0 (got {dt!r})")
        buf = self._buf
        buf[:] = list(self._x)
        self._advance(ctypes.byref(self.model), buf, u, dt)
        q1, w1, q2, w2, i = buf
        self._x = (q1, w1, q2, w2, i)
        self._t += dt
        return self._x


def flat_input(p: PlantParams, y: Sequence[np.ndarray]) -> dict[str, np.ndarray]:
    """Inverse dynamics of eq. (1): what makes the link follow ``q1 = y`` exactly.

    The link angle is a flat output. ``y = [y, y', y'', y''', y'''', y^(5)]`` (six arrays of equal
    shape, or scalars). From the link equation and its derivatives::

        q2   = N (y + (J1 y'' + F1 y' + m g d cos y) / K)
        q2'  = N (y'   + (J1 y'''  + F1 y''  - m g d sin y y') / K)
        q2'' = N (y''  + (J1 y'''' + F1 y''' - m g d (cos y y'^2 + sin y y'')) / K)
        q2'''= N (y''' + (J1 y^(5) + F1 y'''' - m g d (3 cos y y' y'' + sin y (y''' - y'^3))) / K)
        i    = (J2 q2''  + F2 q2'  - (K/N) (y  - q2/N))  / Kt
        i'   = (J2 q2''' + F2 q2'' - (K/N) (y' - q2'/N)) / Kt
        u    = L i' + R i + Kb q2'

    Returns ``{"q2", "q2_dot", "i", "u"}`` as float64 arrays. No saturation is applied: this is
    the voltage tracking *needs*.
    """
    if len(y) != 6:
        raise ValueError(f"flat_input: y must hold y and its first 5 derivatives (got {len(y)} arrays)")
    y0, y1, y2, y3, y4, y5 = (np.asarray(a, dtype=np.float64) for a in y)
    mgd = p.m * p.g * p.d
    c, s = np.cos(y0), np.sin(y0)
    scale = p.N / p.K
    q2 = p.N * y0 + scale * (p.J1 * y2 + p.F1 * y1 + mgd * c)
    q2d = p.N * y1 + scale * (p.J1 * y3 + p.F1 * y2 - mgd * s * y1)
    q2dd = p.N * y2 + scale * (p.J1 * y4 + p.F1 * y3 - mgd * (c * y1**2 + s * y2))
    q2ddd = p.N * y3 + scale * (p.J1 * y5 + p.F1 * y4 - mgd * (3.0 * c * y1 * y2 + s * (y3 - y1**3)))
    k_n = p.K / p.N
    i = (p.J2 * q2dd + p.F2 * q2d - k_n * (y0 - q2 / p.N)) / p.Kt
    i_dot = (p.J2 * q2ddd + p.F2 * q2dd - k_n * (y1 - q2d / p.N)) / p.Kt
    u = p.L * i_dot + p.R * i + p.Kb * q2d
    return {"q2": q2, "q2_dot": q2d, "i": i, "u": u}


def sine_derivatives(
    t: np.ndarray | float,
    amplitude: float = 1.0,
    omega: float = 1.0,
    phase: float = -1.0,
    offset: float = 0.0,
) -> list[np.ndarray]:
    """``[y, y', ..., y^(5)]`` for ``y = offset + amplitude sin(omega t + phase)``.

    The defaults give the paper's reference ``y_r = sin(t - 1)`` (Section IV).
    """
    arg = omega * np.asarray(t, dtype=np.float64) + phase
    s, c = np.sin(arg), np.cos(arg)
    # k-th derivative of sin is sin(arg + k pi/2): cycle s, c, -s, -c.
    cycle = (s, c, -s, -c)
    out = [amplitude * omega**k * cycle[k % 4] for k in range(6)]
    out[0] = out[0] + offset
    return out
