"""``flexjoint compare``: the paper's law against its baselines on one scenario (cf. Figs. 11-12).

Variants (each is the scenario plus ``--set`` overrides, so every row can be rerun alone):

* ``adaptive fuzzy backstepping``: the scenario as it is (the paper's law);
* ``without saturation compensation``: ``controller.lambda_comp=false`` (lambda stays 0);
* ``FLS off (ablation)``: ``controller.fls=false`` (theta stays 0);
* ``cascaded PID``: ``control.law=pid`` with the scenario's [pid] gains (``tools/tune_pid.py``).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from . import outputs, scenario, sim  # noqa: E402

VARIANTS: dict[str, list[str]] = {
    "adaptive fuzzy backstepping": [],
    "without saturation compensation": ["controller.lambda_comp=false"],
    "FLS off (ablation)": ["controller.fls=false"],
    "cascaded PID": ['control.law="pid"'],
}

COLUMNS = (("rms_error_rad", "RMS error [rad]", "{:.5f}"), ("max_error_rad", "max error [rad]", "{:.5f}"),
           ("saturated_fraction", "saturated", "{:.2%}"), ("max_abs_voltage_in_window_v", "peak u in window [V]", "{:.2f}"),
           ("bounded", "bounded", "{}"))


def run(name: str, overrides: Iterable[str] = (), progress: bool | None = None) -> dict[str, sim.SimResult]:
    """All variants of one scenario; every scenario is validated before the first run starts."""
    scenarios = {label: scenario.load(name, [*overrides, *extra]) for label, extra in VARIANTS.items()}
    return {label: sim.run(s, progress=progress) for label, s in scenarios.items()}


def table(results: dict[str, sim.SimResult]) -> str:
    """A Markdown table of the variants."""
    head = "| variant | " + " | ".join(title for _, title, _ in COLUMNS) + " | overrides |"
    rule = "|" + "---|" * (len(COLUMNS) + 2)
    rows = []
    for label, r in results.items():
        cells = [fmt.format(r.summary[key]) if r.summary[key] is not None else "n/a" for key, _, fmt in COLUMNS]
        rows.append(f"| {label} | " + " | ".join(cells) + f" | `{' '.join(VARIANTS[label]) or '(none)'}` |")
    return "\n".join([head, rule, *rows])


def write(out_dir: Path, name: str, results: dict[str, sim.SimResult]) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    fig, (ae, au) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for label, r in results.items():
        s = r.series
        ae.plot(s["t"], s["truth.q1"] - s["drive.y_r"], lw=0.8, label=f"{label} (RMS {r.summary['rms_error_rad']:.4f} rad)")
        au.plot(s["t"], s["truth.u_applied"], lw=0.5, alpha=0.7, label=label)
    first = next(iter(results.values())).summary
    w0, w1 = first["window_s"]  # type: ignore[misc]
    ae.axvspan(w0, w1, color="0.92", zorder=0)
    ae.set_ylabel("tracking error, rad")
    ae.set_ylim(-0.2, 0.2)
    ae.legend(fontsize=8, loc="upper right")
    ae.set_title(f"{name}: the paper's law against its baselines (cf. Figs. 11-12)", fontsize=10)
    au.set_ylabel("u(v), V")
    au.set_xlabel("t, s")
    au.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(out_dir / "compare.png", dpi=110)
    plt.close(fig)
    md = table(results)
    (out_dir / "compare.md").write_text(f"# {name}\n\n{md}\n")
    outputs.write_json(out_dir / "compare.json", {label: r.summary for label, r in results.items()})
