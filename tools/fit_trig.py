#!/usr/bin/env python3
"""The polynomial coefficients of firmware/core/fj_trig.c, reproducibly.

tanh y = y + y^3 (T1 + y^2 (T2 + ... + y^2 T5)) on [-0.55, 0.55], fitted the same way (relative error).

sin r = r + r^3 (S1 + r^2 (S2 + r^2 S3)) and cos r = 1 - r^2/2 + r^4 (C1 + r^2 (C2 + r^2 C3)) on
[-pi/4, pi/4], fitted by weighted least squares at 2000 Chebyshev nodes (relative error for sin,
absolute for cos: near-minimax), in float64, then rounded to float32. Prints the coefficients, the
three parts of pi/2 for the Cody-Waite reduction, and the largest error of the float32 evaluation
against float64 on a fine grid.

    python3 tools/fit_trig.py
"""

from collections.abc import Callable

import numpy as np


def _fit(f: Callable[[np.ndarray], np.ndarray], lead: int, a: float, terms: int, relative: bool) -> np.ndarray:
    """Coefficients c of f(x) = [x^lead-term part] + x^lead (c0 + c1 x^2 + ...) on (0, a], least squares
    at 2000 Chebyshev nodes, weighted for relative (or absolute) error, rounded to float32."""
    n = 2000
    xs = a * (np.cos(np.pi * (np.arange(n) + 0.5) / n) + 1) / 2
    xs = xs[xs > 1e-4]
    known = xs if lead == 3 else 1 - xs**2 / 2  # sin x and tanh x start with x, cos x with 1 - x^2/2
    powers = np.stack([xs ** (2 * i) for i in range(terms)], 1)
    w = xs**lead / (f(xs) if relative else 1.0)
    c, *_ = np.linalg.lstsq(powers * w[:, None], (f(xs) - known) / xs**lead * w, rcond=None)
    return c.astype(np.float32)


def fit() -> tuple[np.ndarray, np.ndarray]:
    """sin (relative error) and cos (absolute) on [0, pi/4]."""
    return _fit(np.sin, 3, np.pi / 4, 3, True), _fit(np.cos, 4, np.pi / 4, 3, False)


def fit_tanh() -> np.ndarray:
    return _fit(np.tanh, 3, 0.55, 5, True)


def main() -> None:
    s, c = fit()
    for name, v in zip(("S1", "S2", "S3", "C1", "C2", "C3"), [*s, *c], strict=True):
        print(f"#define FJ_{name} {float(v)!r}F")
    p1 = np.float32(1.5703125)  # 201/128: 8 significant bits
    p2 = np.float32(np.pi / 2 - float(p1))
    p3 = np.float32(np.pi / 2 - float(p1) - float(p2))
    print(f"pi/2 = {float(p1)!r} + {float(p2)!r} + {float(p3)!r}")
    x = np.linspace(-np.pi / 4, np.pi / 4, 200001).astype(np.float32)
    x2 = x * x
    sin32 = x + x * x2 * (s[0] + x2 * (s[1] + x2 * s[2]))
    cos32 = np.float32(1) - np.float32(0.5) * x2 + x2 * x2 * (c[0] + x2 * (c[1] + x2 * c[2]))
    exact = x.astype(np.float64)
    t = fit_tanh()
    for i, v in enumerate(t):
        print(f"#define FJ_T{i + 1} {float(v)!r}F")
    y = np.linspace(-0.55, 0.55, 200001).astype(np.float32)
    y2 = y * y
    poly = np.zeros_like(y)
    for v in t[::-1]:
        poly = poly * y2 + v
    tanh32 = y + y * y2 * poly
    exact_t = np.tanh(y.astype(np.float64))
    rel = np.max(np.abs(tanh32 - exact_t) / np.maximum(np.abs(exact_t), 1e-30))
    print(f"tanh: largest relative error {rel:.2g}")
    print(f"largest error: sin {np.max(np.abs(sin32 - np.sin(exact))):.2g}, cos {np.max(np.abs(cos32 - np.cos(exact))):.2g}")


if __name__ == "__main__":
    main()
