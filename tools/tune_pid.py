#!/usr/bin/env python3
"""Tunes the cascaded PID baseline of a scenario (fj_pid.h) by Nelder-Mead on its RMS error.

The baseline must be a well-tuned one, or the comparison says nothing: this searches the seven
gains (in log space, from a physically sized start: current loop at ~600 rad/s by pole-zero
cancellation, motor loop at ~30 rad/s on the reflected inertia, a weak link loop) on the scenario itself with the
drive's own sensors, and prints the gains as TOML for the scenario's [pid] section.

    tools/tune_pid.py lab --evals 150
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np
from scipy.optimize import minimize

from flexjoint import scenario as scenario_mod
from flexjoint import sim

GAINS = ("kp_link", "ki_link", "kd_link", "kp_motor", "kd_motor", "kp_current", "ki_current")


def physical_start(s: scenario_mod.Scenario, omega_i: float = 600.0, omega_m: float = 30.0) -> dict[str, float]:
    p = s.plant_params()
    torque_per_amp = p.N * p.Kt          # at the link side
    j_motor = p.N ** 2 * p.J2            # motor inertia reflected to the link side
    return {
        # The link loop is not collocated with the motor (the spring sits between): start it weak.
        "kp_link": 0.1, "ki_link": 0.1, "kd_link": 0.01,
        "kp_motor": j_motor * omega_m ** 2 / torque_per_amp,
        "kd_motor": 2.0 * 0.7 * omega_m * j_motor / torque_per_amp,
        "kp_current": p.L * omega_i, "ki_current": p.R * omega_i,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", help="scenario name or .toml path")
    ap.add_argument("--evals", type=int, default=150, help="closed-loop runs the search may use (default 150)")
    ap.add_argument("--duration", type=float, default=8.0, help="seconds per run; the error is scored over the last 5 s")
    args = ap.parse_args(argv)
    base = scenario_mod.load(args.scenario)
    start = physical_start(base)
    fixed = [f"scenario.duration_s={args.duration}", f"scenario.window_start_s={args.duration - 5.0}",
             f"scenario.window_end_s={args.duration}", 'control.law="pid"']

    def cost(logk: np.ndarray) -> float:
        sets = fixed + [f"pid.{g}={math.exp(v):.6g}" for g, v in zip(GAINS, logk)]
        try:
            summary = sim.run(scenario_mod.load(args.scenario, sets), progress=False).summary
        except scenario_mod.ScenarioError:
            return 1e3
        rms = summary["rms_error_rad"]
        return float(rms) if summary["bounded"] and rms == rms else 1e3

    x0 = np.log([start[g] for g in GAINS])
    print(f"start: RMS {cost(x0):.5f} rad", file=sys.stderr)
    res = minimize(cost, x0, method="Nelder-Mead", options={"maxfev": args.evals, "xatol": 1e-2, "fatol": 1e-5})
    print(f"tuned: RMS {res.fun:.5f} rad after {res.nfev} runs", file=sys.stderr)
    print("[pid]")
    for g, v in zip(GAINS, res.x):
        print(f"{g} = {math.exp(v):.4g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
