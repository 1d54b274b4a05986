"""Voltage metrics of the summary (issue 12, item 3): steps per period and the part above 50 Hz."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexjoint import core
from flexjoint.runs import scenario, sim
from flexjoint.runs import summary as summary_mod
from flexjoint.runs.plant_side import TRUTH_NAMES

RATE = 1000.0


def test_a_sine_above_the_cutoff_has_its_rms() -> None:
    t = np.arange(2000) / RATE
    amplitude = 1.7
    x = 0.4 + amplitude * np.sin(2 * np.pi * 100.0 * t)  # the mean is removed
    assert summary_mod.high_frequency_rms(x, RATE) == pytest.approx(amplitude / math.sqrt(2), rel=1e-9)


def test_the_slow_part_and_the_nyquist_bin_are_counted_right() -> None:
    t = np.arange(1000) / RATE
    slow = 3.0 * np.sin(2 * np.pi * 5.0 * t)
    nyquist = 0.5 * np.cos(np.pi * RATE * t)  # +-0.5 alternating: RMS 0.5, in the single Nyquist bin
    assert summary_mod.high_frequency_rms(slow, RATE) == pytest.approx(0.0, abs=1e-12)
    assert summary_mod.high_frequency_rms(slow + nyquist, RATE) == pytest.approx(0.5, rel=1e-9)
    assert summary_mod.high_frequency_rms(slow[:-1] + nyquist[:-1], RATE) == pytest.approx(0.5, rel=2e-3)  # odd length


def test_a_ramp_has_its_slope_as_step_rms() -> None:
    assert summary_mod.step_rms(0.01 * np.arange(500)) == pytest.approx(0.01, rel=1e-12)
    assert math.isnan(summary_mod.step_rms(np.array([1.0])))
    assert math.isnan(summary_mod.high_frequency_rms(np.array([]), RATE))


def _series(n: int, u: np.ndarray) -> dict[str, np.ndarray]:
    """A synthetic run of n periods: the arm on its reference, the power stage holding u."""
    s: dict[str, np.ndarray] = {name: np.zeros(n, dtype=np.float32) for name in (f"drive.{x}" for x in core.signal_names())}
    s["t"] = np.arange(n) / RATE
    for name in TRUTH_NAMES:
        s[f"truth.{name}"] = np.zeros(n)
    s["truth.u_applied"] = u
    s["drive.status"] = np.zeros(n, dtype=np.int32)
    return s


def test_summary_scores_the_window_and_is_nan_for_an_unfinished_run() -> None:
    sc = scenario.load("lab", ["scenario.duration_s=2", "scenario.window_start_s=1", "scenario.window_end_s=2"])
    n = 2000
    k = np.arange(n)
    before = k < 1000  # the window is t in [1, 2] s: periods 1000..1999
    ramp = np.where(before, 5.0 * np.sin(k), 0.002 * k)
    summary = summary_mod.summarize(sc, _series(n, ramp), wall_s=1.0, saturated_fraction=0.0)
    assert summary["voltage_step_rms_v"] == pytest.approx(0.002, rel=1e-9)  # the window's ramp alone
    tones = np.where(
        before, 5.0 * np.sin(k), 2.0 * np.sin(2 * np.pi * 10.0 * k / RATE) + 0.3 * np.sin(2 * np.pi * 200.0 * k / RATE)
    )
    summary = summary_mod.summarize(sc, _series(n, tones), wall_s=1.0, saturated_fraction=0.0)
    assert summary["voltage_hf_rms_v"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-9)  # the 200 Hz tone alone
    short = summary_mod.summarize(sc, _series(1500, tones[:1500]), wall_s=1.0, saturated_fraction=0.0)
    assert math.isnan(short["voltage_step_rms_v"]) and math.isnan(short["voltage_hf_rms_v"])


def test_every_run_reports_them(lab_run: sim.SimResult) -> None:
    s = lab_run.summary
    assert 0.0 < s["voltage_hf_rms_v"] < 24.0
    assert 0.0 < s["voltage_step_rms_v"] < 24.0
