"""``flexjoint hil-bench``: the timing bars of issues 4 and 5, measured over vcan, with the floor.

One run (in the UML guest where this kernel has no vcan, as ``flexjoint hil`` does) measures, in
this order:

1. **the platform's floor**: ``fj-drive --free-running`` alone on the bus, a C loop on absolute
   ``clock_nanosleep`` deadlines at the control rate (written over CAN as ``flexjoint hil`` configures
   the drive): its wake-up lateness is what no program can beat here and now; and the cost of one
   system call (``hil.syscall_cost_us``);
2. **lockstep** ``lab`` over vcan: speed against real time (issue 17's bar: at least 5x), with the
   emulator's periods in compiled code (``runs.lockstep``, as ``flexjoint hil`` runs them), and beside
   it the same run with every period in Python (``compiled=False``), the emulator before it: what the
   compiled periods gain, in the same guest, minutes apart;
3. **real time** ``lab`` over vcan: RMS error over the window (bar: at most 0.03 rad), the largest
   applied voltage (at most 12 V), the drive's sensor-to-command latency (p99 under 500 us), the
   emulator's lateness and the deadline misses. The lateness bar is on its ratio to the floor
   (issue 17: p99 at most 1.25 times the C loop's p99): no program wakes earlier than the platform
   lets it, so an absolute bar (issue 4's 200 us) measures the host, not the code. Both p99s stay
   in the table's row and in ``bench.json`` (``emulator_lateness_p99_us``,
   ``floor_lateness_p99_us``).

It writes ``bench.json`` and ``bench.md`` (a table: figure, bar, measured, met) to ``--out`` and
exits 0 when every bar is met, 3 when one is not (the table says which; on a loaded host the
floor shows why), 2 on bad arguments or no bus (1 is left to Python's own errors).
"""

from __future__ import annotations

import json
import math
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from flexjoint.runs import hil, scenario
from flexjoint.runs.emulator import Emulator, EmulatorError
from flexjoint.runs.scenario import Scenario

BAR_NOT_MET = 3
BARS = (  # (key, what, bar, unit, sense): met when measured <= bar ("max") or >= bar ("min")
    ("lockstep_speed", "lockstep lab: speed against real time", 5.0, "x", "min"),
    ("realtime_rms_rad", "real-time lab: RMS error over the window", 0.03, "rad", "max"),
    ("realtime_max_u_v", "real-time lab: largest applied voltage", 12.0, "V", "max"),
    ("drive_latency_p99_us", "real-time lab: drive sensor-to-command latency p99", 500.0, "us", "max"),
    ("emulator_lateness_ratio", "real-time lab: emulator lateness p99 / the floor's p99", 1.25, "x", "max"),
)
FLOOR_RESOLUTION_US = 1.0
"""The floor's p99 counts as at least this (its stats are whole microseconds): the ratio stays finite."""


def floor(duration_s: float, sc: Scenario, iface: str = "vcan0") -> dict[str, object]:
    """fj-drive free-running alone: the lateness of a C loop at the scenario's rate, and the syscall
    cost. The drive starts with its firmware defaults; the rate is written over CAN (ParamRequest,
    ``Emulator.configure``) about 0.2 s in, and a free-running drive follows it at once while not
    ENABLED, so all but those first 0.2 s run at the scenario's rate."""
    import can

    exe = hil.drive_binary(build=False)
    with tempfile.TemporaryDirectory(prefix="flexjoint-floor-") as tmp:
        stats = Path(tmp) / "stats.json"
        drive = subprocess.Popen(
            [
                str(exe),
                "--free-running",
                "--can",
                iface,
                "--node",
                str(sc.integer("drive.node")),
                "--duration",
                f"{duration_s:g}",
                "--stats",
                str(stats),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            bus = can.Bus(interface="socketcan", channel=iface)
            try:
                time.sleep(0.2)  # the drive opens its socket
                Emulator(sc, bus, iface=iface, lockstep=False).configure({"control.rate_hz": sc.rate_hz})
            finally:
                bus.shutdown()
            _, err = drive.communicate(timeout=duration_s + 30)
        finally:
            if drive.poll() is None:
                drive.kill()
                drive.wait()
        if drive.returncode != 0 or not stats.exists():
            raise EmulatorError(f"fj-drive --free-running failed ({drive.returncode}): {err.strip()}")
        s = json.loads(stats.read_text())
    return {
        "c_loop_lateness_us": s["lateness_us"],
        "c_loop_deadline_misses": s["deadline_misses"],
        "syscall_us": round(hil.syscall_cost_us(), 1),
    }


def measure(duration_s: float, out: Path, progress: bool) -> dict[str, object]:
    overrides = [
        f"scenario.duration_s={duration_s:g}",
        "scenario.window_start_s=5" if duration_s > 5 else "scenario.window_start_s=0",
        f"scenario.window_end_s={duration_s:g}",
    ]
    sc = scenario.load("lab", overrides)
    hil.drive_binary(build=True)
    result: dict[str, object] = {"duration_s": duration_s, "rate_hz": sc.rate_hz, "floor": floor(min(duration_s, 10.0), sc)}
    lock = hil.run(sc, out / "lockstep", lockstep=True, progress=progress)
    python = hil.run(sc, out / "lockstep-python", lockstep=True, progress=progress, compiled=False)
    result["lockstep_python"] = {k: python[k] for k in ("realtime_factor", "wall_time_s", "compiled_periods", "syscall_us")}
    real = hil.run(sc, out / "realtime", lockstep=False, progress=progress)
    late = real["emulator_lateness_us"]
    latency = real["latency_us"]
    fl = result["floor"]
    assert isinstance(fl, dict)
    late_p99 = float(late["p99"]) if isinstance(late, dict) else math.nan
    floor_p99 = float(fl["c_loop_lateness_us"]["p99"])
    result.update(
        {
            "lockstep_speed": lock["realtime_factor"],
            "realtime_rms_rad": real["rms_error_rad"],
            "realtime_max_u_v": real["max_abs_voltage_v"],
            "drive_latency_p99_us": latency.get("p99", math.nan) if isinstance(latency, dict) else math.nan,
            "emulator_lateness_p99_us": late_p99,
            "floor_lateness_p99_us": floor_p99,
            "emulator_lateness_ratio": late_p99 / max(floor_p99, FLOOR_RESOLUTION_US),
            "realtime": {
                k: real[k]
                for k in (
                    "emulator_lateness_us",
                    "latency_us",
                    "deadline_misses",
                    "late_commands",
                    "stale_commands",
                    "round_trip_us",
                    "syscall_us",
                    "drive_final_state",
                )
            },
            "lockstep": {k: lock[k] for k in ("realtime_factor", "wall_time_s", "latency_us", "syscall_us", "compiled_periods")},
        }
    )
    return result


def verdicts(result: dict[str, Any]) -> list[tuple[str, float, str, float, bool]]:
    rows = []
    for key, what, bar, unit, sense in BARS:
        value = float(result[key])
        met = math.isfinite(value) and (value >= bar if sense == "min" else value <= bar)
        rows.append((what, bar, unit, value, met))
    return rows


def table(result: dict[str, object]) -> str:
    fl = result["floor"]
    assert isinstance(fl, dict)
    lines = ["| figure | bar | measured | met |", "|---|---|---|---|"]
    for (key, *_, sense), (what, bar, unit, value, met) in zip(BARS, verdicts(result), strict=True):
        sign = ">=" if sense == "min" else "<="
        shown = f"{value:.4g} {unit}"
        if key == "emulator_lateness_ratio":  # the ratio beside the two figures it comes from
            shown += f" ({result['emulator_lateness_p99_us']:.0f} us against {result['floor_lateness_p99_us']:.0f} us)"
        lines.append(f"| {what} | {sign} {bar:g} {unit} | {shown} | {'yes' if met else 'no'} |")
    c = fl["c_loop_lateness_us"]
    lines += [
        "",
        f"Floor, same guest, just before: a C loop on absolute deadlines (fj-drive --free-running) wakes "
        f"late by p50 {c['p50']} / p99 {c['p99']} / max {c['max']} us; one system call costs "
        f"{fl['syscall_us']} us (natively about 0.1 us).",
    ]
    lock, python = result.get("lockstep"), result.get("lockstep_python")
    if isinstance(lock, dict) and isinstance(python, dict):
        rate = float(result["rate_hz"])  # type: ignore[arg-type]
        periods = round(float(result["duration_s"]) * rate)  # type: ignore[arg-type]
        lines += [
            "",
            f"Lockstep over vcan, same guest: {lock['realtime_factor']:.3g}x with the emulator's periods in compiled "
            f"code ({lock['compiled_periods']} of {periods} periods, runs.lockstep; "
            f"{1e6 / (rate * float(lock['realtime_factor'])):.0f} us a period), "
            f"{python['realtime_factor']:.3g}x with every period in Python, just after "
            f"({1e6 / (rate * float(python['realtime_factor'])):.0f} us a period).",
        ]
    return "\n".join(lines) + "\n"
