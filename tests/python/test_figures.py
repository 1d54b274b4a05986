"""The figures of a run (issue 15): each file a sim run writes, the ±u_N lines and the chatter views
of the voltage, the theta norms on log axes, a unit on every axis. The figures are inspected as
matplotlib objects (``outputs.run_figures``) before anything is saved."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from flexjoint import cli
from flexjoint.runs import outputs, sim

ROOT = Path(__file__).resolve().parents[2]
FIGURES = ["fig4_tracking.png", "fig5_states_x1_x3.png", "fig6_states_x4_x5.png", "fig7_voltage.png", "fig8_10_theta_norms.png"]
SHORT = ["--set", "scenario.duration_s=2", "--set", "scenario.window_start_s=1", "--set", "scenario.window_end_s=2"]
UNIT = re.compile(r", (rad|rad/s|A|V|s|Hz|mixed units)$")  # "name, unit" as every axis of the project


def test_a_sim_run_writes_each_figure_that_outputs_md_lists(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert cli.main(["sim", "lab", "--no-progress", "--out", str(out), *SHORT]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["figures"] == FIGURES
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    documented = (ROOT / "docs" / "outputs.md").read_text()
    assert all(f"`{name}`" in documented for name in FIGURES)


@pytest.fixture(scope="module")
def figures(lab_run: sim.SimResult) -> dict[str, object]:
    figs = outputs.run_figures(lab_run.series, lab_run.summary, u_limit=lab_run.scenario.number("controller.u_N"))
    yield figs  # type: ignore[misc]
    for fig in figs.values():
        outputs.pyplot().close(fig)


def test_every_axis_is_labelled_with_its_unit(figures: dict[str, object]) -> None:
    for name, fig in figures.items():
        for ax in fig.axes:  # type: ignore[attr-defined]
            assert UNIT.search(ax.get_ylabel()), (name, ax.get_ylabel())
            shared = ax.get_shared_x_axes().get_siblings(ax)
            labelled = [a.get_xlabel() for a in shared if a.get_xlabel()]
            assert labelled and all(UNIT.search(x) for x in labelled), (name, labelled)


def test_theta_norms_are_on_log_axes(figures: dict[str, object]) -> None:
    axes = figures["fig8_10_theta_norms.png"].axes  # type: ignore[attr-defined]
    assert [ax.get_yscale() for ax in axes] == ["log", "log", "log"]


def test_the_voltage_plots_show_u_n_and_the_chatter(figures: dict[str, object], lab_run: sim.SimResult) -> None:
    u_n = lab_run.scenario.number("controller.u_N")
    full, zoom, spectrum = figures["fig7_voltage.png"].axes  # type: ignore[attr-defined]
    levels = sorted(float(line.get_ydata()[0]) for line in full.get_lines() if len(set(line.get_ydata())) == 1)
    assert levels == [-u_n, u_n]
    w0, w1 = lab_run.summary["window_s"]
    t0, t1 = zoom.get_lines()[0].get_xdata()[[0, -1]]
    dt = 1.0 / lab_run.scenario.number("control.rate_hz")
    assert w0 <= t0 and w1 - 2 * dt <= t1 <= w1 and 1.0 - dt <= t1 - t0 <= 1.0 + 1e-9  # the window's last second
    assert zoom.get_lines()[0].get_drawstyle() == "steps-post"
    assert spectrum.get_yscale() == "log" and spectrum.get_xlabel() == "f, Hz"
    f = spectrum.get_lines()[0].get_xdata()
    assert f[-1] == pytest.approx(lab_run.scenario.number("control.rate_hz") / 2)  # up to Nyquist


def test_amplitude_spectrum_gives_a_sines_amplitude() -> None:
    t = np.arange(0, 4.0, 1e-3)
    u = 1.0 + 0.3 * np.sin(2 * np.pi * 125.0 * t) + 0.05 * np.sin(2 * np.pi * 250.0 * t)
    f, amp = outputs.amplitude_spectrum(t, u, (0.0, 4.0))
    assert f[np.argmax(amp)] == pytest.approx(125.0, abs=0.5)
    assert amp.max() == pytest.approx(0.3, rel=0.01)
    assert amp[np.argmin(np.abs(f - 250.0))] == pytest.approx(0.05, rel=0.02)
    assert amp[0] < 1e-3  # the mean is removed


def test_zoom_is_the_last_second_of_the_window_within_the_run() -> None:
    t = np.arange(0, 20.0, 1e-3)
    assert outputs.zoom_span(t, (5.0, 20.0)) == pytest.approx((20.0 - 1e-3 - 1.0, 20.0 - 1e-3))
    assert outputs.zoom_span(t, (5.0, 5.5)) == (5.0, 5.5)


def test_norms_that_never_leave_zero_stay_on_a_linear_axis(lab_run: sim.SimResult) -> None:
    series = dict(lab_run.series) | {"drive.theta4_norm": np.zeros_like(lab_run.series["t"])}
    fig = outputs.run_figures(series, lab_run.summary)["fig8_10_theta_norms.png"]
    try:
        assert [ax.get_yscale() for ax in fig.axes] == ["log", "linear", "log"]
        assert any("never > 0" in text.get_text() for text in fig.axes[1].texts)
    finally:
        outputs.pyplot().close(fig)
