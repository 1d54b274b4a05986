"""The float32 C core against the independent float64 reference, sample by sample.

The reference gets exactly the inputs the C core got (its recorded y_r, y_r' and measured x), so
the two are compared on the same trajectory. Documented tolerance (docs/controller.md): over a whole
`lab` run, |u_C - u_ref| <= 10 mV at every sample and <= 0.1 mV RMS.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexjoint.runs import scenario, sim
from reference_controller import DEFAULTS, ReferenceController

MAX_TOL_V = 0.010
RMS_TOL_V = 1.0e-4


def _replay(run: sim.SimResult, key: str = "u") -> np.ndarray:
    settings = {k: v for k, v in run.scenario.values.items() if k in DEFAULTS}  # the law's own parameters
    ref = ReferenceController(settings)
    s = run.series
    x = np.stack([s[f"drive.x{i}"] for i in range(1, 6)], axis=1).astype(float)
    y_r, y_r_dot = s["drive.y_r"].astype(float), s["drive.y_r_dot"].astype(float)
    return np.array([ref.step(y_r[k], y_r_dot[k], x[k])[key] for k in range(len(s["t"]))])


@pytest.fixture(scope="module")
def lab_p1_run() -> sim.SimResult:
    """The reference implements the paper's exact law: `lab` with the built-in overlay paper-p1."""
    return sim.run(scenario.load("lab", overlays=["paper-p1"]), progress=False)


def test_lab_whole_run_matches_float64(lab_p1_run: sim.SimResult) -> None:
    du = _replay(lab_p1_run) - lab_p1_run.series["drive.u"]
    print(f"lab euler: max |du| = {np.max(np.abs(du)):.2e} V, RMS {np.sqrt(np.mean(du**2)):.2e} V")
    assert len(du) == 20_000
    assert np.max(np.abs(du)) <= MAX_TOL_V
    assert np.sqrt(np.mean(du**2)) <= RMS_TOL_V


@pytest.mark.parametrize("disc", ["zoh", "tustin"])
def test_lab_other_discretisations_match_float64(disc: str) -> None:
    run = sim.run(
        scenario.load(
            "lab",
            [f'controller.discretisation="{disc}"', "scenario.duration_s=8", "scenario.window_end_s=8"],
            overlays=["paper-p1"],
        ),
        progress=False,
    )
    du = _replay(run) - run.series["drive.u"]
    assert np.max(np.abs(du)) <= MAX_TOL_V
    assert np.sqrt(np.mean(du**2)) <= RMS_TOL_V


def test_paper_whole_run_matches_float64_except_at_sign_flips(paper_run: sim.SimResult) -> None:
    """The paper's law is saturated all the time and v is a difference of terms near 1e7: there
    float32 resolves v to about 1 %, so u = +/-u_N may differ where v crosses 0, and nowhere else."""
    v_ref = _replay(paper_run, "v")
    v_c = paper_run.series["drive.v"]
    relative = np.abs(v_c - v_ref) / np.maximum(1.0, np.abs(v_ref))
    assert np.percentile(relative, 99) <= 0.02
    u_ref = np.clip(v_ref, -10.0, 10.0)  # scaling off: u = sat(v)
    flips = np.abs(u_ref - paper_run.series["drive.u"]) > MAX_TOL_V
    assert np.count_nonzero(flips) <= 20  # of 20 000 samples
    assert np.all(np.abs(v_ref[flips]) < 0.01 * np.median(np.abs(v_ref)))  # only where v is near 0
