"""What a run leaves in its output folder (documented in docs/outputs.md).

``summary.json``, ``timeseries.npz`` (every series of the run, float arrays keyed by name,
``t`` in seconds), ``scenario.toml`` (the complete, resolved scenario, rerunnable as it is),
``run.lcm`` (an LCM event log of the run: lcm-logplayer, lcm-spy, ``flexjoint report``) and the
figures of the paper's Figs. 4-10. A folder is written in full or not at all: everything goes to a
temporary sibling folder first, which then replaces the target.

Nothing is lost: every folder written here carries a marker file (``.flexjoint-run``: the command and
the package's version), and an existing folder is replaced only when it carries one or is empty; any
other folder, a file or a place that cannot be written is refused (``OutputError``) before a run
starts (``check_out_dir``) and again just before the replacement.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import json
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from flexjoint.runs.scenario import Scenario
from flexjoint.runs.summary import RunSummary

if TYPE_CHECKING:
    from matplotlib.figure import Figure


MARKER = ".flexjoint-run"
"""The file that marks a folder as written by flexjoint (and so replaceable by a later run)."""

_command: list[str] = []
"""The command line that writes the folders of this process (``record_command``; else ``sys.argv``)."""


class OutputError(ValueError):
    """An output folder that must not be replaced or cannot be written."""


def record_command(argv: list[str]) -> None:
    """The command line to name in the marker of every folder this process writes (``cli.main``)."""
    _command[:] = ["flexjoint", *argv]


def marker_text() -> str:
    """The marker's content: who wrote the folder, with which command and version."""
    try:
        version = importlib.metadata.version("flexjoint")
    except importlib.metadata.PackageNotFoundError:
        version = "unknown"
    command = _command or ["flexjoint", *sys.argv[1:]]
    return json.dumps({"written_by": "flexjoint", "version": version, "command": command}) + "\n"


def _replaceable(out: Path, shown: Path) -> None:
    """Raises OutputError unless ``out`` is absent, empty or a folder flexjoint wrote."""
    if not (out.exists() or out.is_symlink()):
        return
    if not out.is_dir():
        raise OutputError(f"--out {shown}: is a file, not a folder; refusing to replace it")
    try:
        ours = (out / MARKER).is_file() or not any(out.iterdir())
    except OSError as err:
        raise OutputError(f"--out {shown}: cannot read it ({err.strerror})") from None
    if not ours:
        raise OutputError(
            f"--out {shown}: exists and was not written by flexjoint (no {MARKER} in it); "
            "refusing to replace it: remove it or choose another folder"
        )


def check_out_dir(out_dir: Path) -> Path:
    """``out_dir`` resolved, once it is known that a run may write it: absent, empty or marked as
    flexjoint's (else ``OutputError``), and its nearest existing parent a folder where a temporary
    sibling can be made (tried, and removed again: nothing is left behind)."""
    try:
        out = out_dir.resolve()
    except (OSError, RuntimeError) as err:
        raise OutputError(f"--out {out_dir}: {err}") from None
    _replaceable(out, out_dir)
    parent = out.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"--out {out_dir}: {parent} is a file, not a folder")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
    except OSError as err:
        raise OutputError(f"--out {out_dir}: cannot write in {parent} ({err.strerror})") from None
    return out


def claim_dir(out_dir: Path) -> Path:
    """For a folder written in place (a tune study, the hil-bench folder): checked as ``check_out_dir``,
    created, and marked as flexjoint's."""
    out = check_out_dir(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / MARKER).write_text(marker_text())
    except OSError as err:
        raise OutputError(f"--out {out_dir}: cannot write it ({err.strerror})") from None
    return out


def _json_default(value: object) -> object:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _clean(value: object) -> object:
    """JSON has no NaN: non-finite numbers become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_clean(v) for v in value]
    return value


def write_json(path: Path, data: dict[str, object]) -> None:
    path.write_text(json.dumps(_clean(data), indent=2, default=_json_default) + "\n")


def toml_tables(values: dict[str, object]) -> str:
    """Dotted names and their values as TOML tables, one per section (``[pid]``, ``[plant]``, ...)."""
    sections: dict[str, list[str]] = {}
    for key in sorted(values):
        section, _, name = key.rpartition(".")
        sections.setdefault(section, []).append(f"{name} = {toml_value(values[key])}")
    return "".join(f"[{s}]\n" + "\n".join(lines) + "\n\n" for s, lines in sections.items())


def scenario_toml(scenario: Scenario) -> str:
    """The resolved scenario as TOML, grouped by section (and its ``[[compare.variants]]``)."""
    rows = "".join(
        f"[[compare.variants]]\nlabel = {toml_value(label)}\nset = {toml_value(list(sets))}\n\n"
        for label, sets in scenario.variants
    )
    return toml_tables(scenario.values) + rows


def toml_value(value: object) -> str:
    """One value as TOML (floats with ``repr``, so they read back exactly)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return repr(float(value)) if isinstance(value, float) else str(value)


def write_run(
    out_dir: Path,
    scenario: Scenario,
    series: dict[str, np.ndarray],
    summary: RunSummary,
    extra: Callable[[Path], None] | None = None,
    frames: list[tuple[float, int, bytes, bool]] | None = None,
    faults: list[dict[str, object]] | None = None,
    round_trip_us: np.ndarray | None = None,
) -> None:
    """Writes a run's folder atomically (see the module docstring); ``frames``, ``faults`` and
    ``round_trip_us`` (per period, NaN where not timed) of runs over CAN go into run.lcm."""
    from flexjoint.lcm import log as lcm_log
    from flexjoint.lcm import types as lcm_types

    with atomic_dir(out_dir) as tmp:
        arrays: dict[str, Any] = dict(series)  # numpy's stubs type **kwds of savez as its own keywords
        np.savez(tmp / "timeseries.npz", **arrays)
        (tmp / "scenario.toml").write_text(scenario_toml(scenario))
        record: dict[str, object] = {**summary}
        record["lcm_log"] = lcm_log.write_log(
            tmp / "run.lcm",
            scenario.name,
            scenario_toml(scenario),
            series,
            frames,
            faults,
            round_trip_us,
            bundle_ticks=lcm_types.DEFAULT_BUNDLE_TICKS,
        )
        record["figures"] = plot_run(tmp, series, summary, u_limit=scenario.number("controller.u_N"))
        if extra is not None:
            extra(tmp)
        write_json(tmp / "summary.json", record)


@contextlib.contextmanager
def atomic_dir(out_dir: Path) -> Iterator[Path]:
    """A temporary sibling folder of ``out_dir`` to write into, with the marker in it; on success it
    replaces ``out_dir`` as a whole (only an absent, empty or marked one: ``OutputError`` otherwise,
    checked again at the end), on any error it is removed and ``out_dir`` stays as it was."""
    shown = out_dir
    out_dir = check_out_dir(out_dir)
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=out_dir.parent))
    except OSError as err:
        raise OutputError(f"--out {shown}: cannot write it ({err.strerror})") from None
    try:
        (tmp / MARKER).write_text(marker_text())
        yield tmp
        _replaceable(out_dir, shown)  # still ours: nothing else took the name meanwhile
        old = None
        if out_dir.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old.", dir=out_dir.parent))
            out_dir.rename(old / "previous")  # the old run stays until the new one is in place
        try:
            tmp.rename(out_dir)
        except BaseException:
            if old is not None:
                (old / "previous").rename(out_dir)
                old.rmdir()
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` on the Agg backend (files only, no display), imported at the first figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Figure, path: Path) -> str:
    """Every figure of the project: laid out, 110 dpi, closed; returns the file's name."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    pyplot().close(fig)
    return path.name


def _panels(rows: int, **kwargs: Any) -> tuple[Figure, Any]:
    """A figure of ``rows`` panels one above the other (pyplot's ``subplots``, typed)."""
    fig, axes = pyplot().subplots(rows, 1, **kwargs)
    return cast("Figure", fig), axes


def _states_figure(s: dict[str, np.ndarray], title: str, rows: list[tuple[str, str, str]]) -> Figure:
    """One panel per state: the true value and what the drive measured or estimated."""
    fig, axes = _panels(len(rows), figsize=(8, 2.4 * len(rows)), sharex=True)
    for ax, (truth, drive, label) in zip(axes, rows, strict=True):
        ax.plot(s["t"], s[f"truth.{truth}"], label="true")
        if f"drive.{drive}" in s:  # runs over CAN see the drive only through its frames
            ax.plot(s["t"], s[f"drive.{drive}"], lw=0.7, alpha=0.8, label="drive")
        ax.set_ylabel(label)
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_title(title, fontsize=9)
    axes[-1].set_xlabel("t, s")
    return fig


def zoom_span(t: np.ndarray, window_s: tuple[float, float], length_s: float = 1.0) -> tuple[float, float]:
    """The last ``length_s`` of the scored window (within the run): where Fig. 7 zooms in on the
    voltage's period-to-period steps."""
    end = min(float(window_s[1]), float(t[-1]))
    start = max(float(window_s[0]), float(t[0]), end - length_s)
    return start, end


def amplitude_spectrum(t: np.ndarray, u: np.ndarray, span: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of ``u`` over ``span`` (s): frequencies in Hz and the amplitude
    in V of a sine at each (mean removed, Hann window, amplitude-corrected)."""
    inside = (t >= span[0]) & (t <= span[1])
    x = np.asarray(u[inside], dtype=float)
    if x.size < 4:
        return np.zeros(0), np.zeros(0)
    dt = float(np.median(np.diff(t[inside])))
    w = np.hanning(x.size)
    amp = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / float(w.sum())
    return np.fft.rfftfreq(x.size, dt), amp


def _limit_lines(ax: Any, u_limit: float | None, label: bool = True) -> None:
    if u_limit is not None:
        for sign in (1.0, -1.0):
            ax.axhline(
                sign * u_limit, color="C3", ls="--", lw=0.8, label=f"±u_N = ±{u_limit:g} V" if label and sign > 0 else None
            )


def _voltage_figure(s: dict[str, np.ndarray], summary: RunSummary, u_limit: float | None) -> Figure:
    """Fig. 7: the applied voltage over the run against the limits ±u_N; a zoom on the last second
    of the scored window, period by period, where chatter shows; its amplitude spectrum over the
    whole window."""
    t, u = s["t"], s["truth.u_applied"]
    w0, w1 = summary["window_s"]
    fig, (ax, az, af) = _panels(3, figsize=(8, 8.5), gridspec_kw={"height_ratios": [1.2, 1, 1]})
    ax.plot(t, u, lw=0.6, label="u applied")
    _limit_lines(ax, u_limit)
    ax.axvspan(w0, w1, color="0.92", zorder=0, label="scored window")
    ax.set_ylabel("u(v), V")
    ax.set_xlabel("t, s")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"Fig. 7: applied voltage (saturated {100 * float(summary['saturated_fraction']):.1f} % of periods)", fontsize=9)

    z0, z1 = zoom_span(t, (w0, w1))
    inside = (t >= z0) & (t <= z1)
    az.plot(t[inside], u[inside], lw=0.8, drawstyle="steps-post", label="u applied, per period")
    if u_limit is not None and inside.any() and float(np.max(np.abs(u[inside]))) > 0.5 * u_limit:
        _limit_lines(az, u_limit)
    az.set_ylabel("u(v), V")
    az.set_xlabel("t, s")
    az.legend(loc="upper right", fontsize=8)
    az.set_title(f"zoom on the last second of the window: {z0:.2f} to {z1:.2f} s", fontsize=9)

    freq, amp = amplitude_spectrum(t, u, (w0, w1))
    if freq.size > 1:
        af.semilogy(freq[1:], np.maximum(amp[1:], 1e-9), lw=0.7)
        af.axvline(50.0, color="0.5", ls=":", lw=0.8, label="50 Hz (voltage_hf_rms_v: the part above)")
        af.legend(loc="upper right", fontsize=8)
    af.set_xlabel("f, Hz")
    af.set_ylabel("|U(f)|, V")
    af.set_title(f"amplitude spectrum of u over the scored window [{w0:g}, {w1:g}] s (mean removed, Hann)", fontsize=9)
    return fig


def _theta_figure(s: dict[str, np.ndarray]) -> Figure:
    """Figs. 8-10: the norms of the adaptive parameter vectors, on log axes (they span decades;
    theta2 = 0 is the nominal arm). A norm that is never positive (a law without adaptation) stays
    on a linear axis and says so."""
    t = s["t"]
    fig, axes = _panels(3, figsize=(8, 6), sharex=True)
    for ax, j in zip(axes, (2, 4, 5), strict=True):
        norm = s[f"drive.theta{j}_norm"]
        ax.plot(t, norm)
        ax.set_ylabel(f"‖θ{j}‖, mixed units")
        positive = norm[np.isfinite(norm) & (norm > 0)]
        if positive.size:
            ax.set_yscale("log")  # the start-up from 0 is cut at 3 decades below the peak
            ax.set_ylim(bottom=max(float(positive.min()), 1e-3 * float(positive.max())))
        else:
            ax.text(0.5, 0.5, "never > 0 (no adaptation in this run)", transform=ax.transAxes, ha="center", fontsize=8)
    axes[0].set_title("Figs. 8-10: norms of the adaptive parameters", fontsize=9)
    axes[-1].set_xlabel("t, s")
    return fig


def run_figures(s: dict[str, np.ndarray], summary: RunSummary, u_limit: float | None = None) -> dict[str, Figure]:
    """The paper's Figs. 4-10 of one run by file name, not yet saved (``plot_run`` saves them);
    ``u_limit`` is the drive's voltage limit u_N, drawn on the voltage plots."""
    t = s["t"]
    title = f"{summary['scenario']}: {summary['verdict']}"
    figures: dict[str, Figure] = {}

    fig, (ax, ae) = _panels(2, figsize=(8, 6), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    ax.plot(t, s["truth.q1"], label="y = q1 (true)")
    ax.plot(t, s["drive.y_r"], "--", label="y_r")
    ax.set_ylabel("y, y_r, rad")
    ax.legend(loc="upper right")
    ax.set_title("Fig. 4: tracking\n" + title, fontsize=9)
    ae.plot(t, s["truth.q1"] - s["drive.y_r"], color="C3")
    w0, w1 = summary["window_s"]
    ae.axvspan(w0, w1, color="0.9", zorder=0, label="scored window")
    ae.set_ylabel("y - y_r, rad")
    ae.set_xlabel("t, s")
    ae.legend(loc="upper right")
    figures["fig4_tracking.png"] = fig

    figures["fig5_states_x1_x3.png"] = _states_figure(
        s,
        "Fig. 5: states x1, x2, x3",
        [("q1", "x1", "x1 = q1, rad"), ("q1_dot", "x2", "x2 = q1', rad/s"), ("q2", "x3", "x3 = q2, rad")],
    )
    figures["fig6_states_x4_x5.png"] = _states_figure(
        s, "Fig. 6: states x4, x5", [("q2_dot", "x4", "x4 = q2', rad/s"), ("i", "x5", "x5 = i, A")]
    )
    figures["fig7_voltage.png"] = _voltage_figure(s, summary, u_limit)
    figures["fig8_10_theta_norms.png"] = _theta_figure(s)
    return figures


def plot_run(folder: Path, s: dict[str, np.ndarray], summary: RunSummary, u_limit: float | None = None) -> list[str]:
    """The paper's Figs. 4-10 for one run, written into ``folder``; returns the file names."""
    return [save_figure(fig, folder / name) for name, fig in run_figures(s, summary, u_limit).items()]
