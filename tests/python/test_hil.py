"""The closed loop over real SocketCAN (issues 4 and 5): fj-drive and the emulator on vcan0.

Where this kernel has no vcan, everything runs inside a User-Mode Linux guest (tools/vcan-run);
each test boots one (about 2 s).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flexjoint.runs import scenario, sim
from guest import check_in_guest

pytestmark = pytest.mark.vcan

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["--set", "scenario.duration_s=2", "--set", "scenario.window_start_s=1", "--set", "scenario.window_end_s=2"]


def flexjoint(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "flexjoint", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=os.environ | {"PYTHONUNBUFFERED": "1"},
    )


def _steady(can_id: int, payload: bytes) -> bytes:
    """A payload without what the set-up left in it: a Heartbeat's frames_rejected (byte 5) counts the
    answers to a challenge the drive had replaced before they came (the resync at start, as timed)."""
    if can_id & 0x1F != 4:
        return payload
    return payload[:5] + b"\0" + payload[6:]


def run_frames(log: Path) -> list[tuple[float, int, bytes, bool]]:
    """A run's frames from its first Sync on: log time, ID, payload (the 8 bytes before the SecOC
    trailer, which a fresh key per run makes different), direction."""
    import can

    frames = [
        (m.timestamp, m.arbitration_id, _steady(m.arbitration_id, bytes(m.data[:8])), m.is_rx) for m in can.LogReader(str(log))
    ]
    first_sync = next(i for i, f in enumerate(frames) if f[1] & 0x1F == 0)
    return frames[first_sync:]


def test_hil_lockstep_reproduces_sim_and_its_own_frames(tmp_path: Path) -> None:
    runs = []
    for name in ("a", "b"):
        done = flexjoint("hil", "lab", "--lockstep", "--no-progress", "--out", str(tmp_path / name), *SHORT)
        assert done.returncode == 0, done.stderr[-3000:]
        runs.append(tmp_path / name)
    log_a, log_b = ((r / "candump.log").read_bytes() for r in runs)
    assert len(log_a.splitlines()) > 4000
    # The same frames from the first Sync on, whatever the machine's speed: each run has its own key and
    # nonces (so its MACs and resync frames differ), its payloads and times are the same.
    assert run_frames(runs[0] / "candump.log") == run_frames(runs[1] / "candump.log")
    import can

    sensors = [m for m in can.LogReader(str(runs[0] / "candump.log")) if m.arbitration_id == 0x022]
    assert sensors and all(m.is_fd and len(m.data) == 12 for m in sensors)  # secured: CAN FD, payload and trailer
    series = np.load(runs[0] / "timeseries.npz")
    reference = sim.run(scenario.load("lab", [s for s in SHORT if s != "--set"]), progress=False).series
    for key in ("truth.q1", "truth.q2", "truth.i", "truth.u_applied", "drive.y_r"):
        assert np.array_equal(series[key], reference[key]), key  # the same trajectory and reference, bit for bit
    summary = json.loads((runs[0] / "summary.json").read_text())
    assert summary["bounded"] and summary["command_timeouts"] == 0
    assert summary["compiled_periods"] == 2000  # every period in compiled code (runs.lockstep)
    assert summary["frames"]["drive_rejected"] == 0  # every frame of ours verified at the drive
    auth = summary["drive_stats"]["auth"]
    assert auth["ok"] > 4000 and auth["bad_mac"] == auth["stale"] == auth["bad_challenge"] == 0
    # the host: nothing refused but, at most, the drive's boot Heartbeat before the resync
    assert set(summary["frames"]["rejected_by_reason"]) <= {"NOT_SYNCED"} and summary["frames"]["rejected"] <= 1
    assert 0.0 < summary["bus_load"]["fraction"] < 0.5
    print(f"lockstep over vcan: {summary['realtime_factor']:.2f}x real time")
    # The run's LCM log alone gives the same summary (issue 6), with every frame and Heartbeat in it.
    from flexjoint.runs import report

    again = json.loads(json.dumps(report.from_log(runs[0] / "run.lcm")))
    for key in ("rms_error_rad", "max_error_rad", "saturated_fraction", "max_abs_voltage_v", "bounded", "theta_norms"):
        assert again[key] == summary[key], key
    assert again["missing_ticks"] == 0
    import lcm

    from flexjoint.lcm import types as lcm_types

    bundles = [
        lcm_types.types().tick_bundle_t.decode(e.data)
        for e in lcm.EventLog(str(runs[0] / "run.lcm"), "r")
        if e.channel == lcm_types.CH_TICK_BUNDLE
    ]
    assert sum(b.n_frames for b in bundles) == len(log_a.splitlines())  # every frame, 10 periods an event
    assert again["log_messages"]["FJ_HEARTBEAT"] >= 20  # 10 Hz over 2 s


@pytest.mark.realtime
def test_hil_realtime_runs_and_reports_its_timing(tmp_path: Path) -> None:
    done = flexjoint("hil", "lab", "--realtime", "--no-progress", "--out", str(tmp_path), *SHORT)
    assert done.returncode in (0, 1), done.stderr[-3000:]  # 1: not bounded (the drive faulted), judged below
    s = json.loads((tmp_path / "summary.json").read_text())
    for key in ("p50", "p99", "max"):
        assert s["latency_us"][key] >= 0 and s["emulator_lateness_us"][key] == s["emulator_lateness_us"][key]
    assert s["deadline_misses"]["drive"] is not None and s["deadline_misses"]["emulator"] >= 0
    assert s["mode"] == "realtime" and s["completed"] and s["max_abs_voltage_v"] <= 12.0
    window_us = 5 * 1000.0  # the lab drive's watchdog: Fault within 5 periods of the last Sensor frame
    if s["bounded"]:
        # The loop held 1 kHz: never in Fault, DISABLED by the request after the last period, and the
        # arm tracks (sim: 0.0263 rad over [1, 2] s, still in the start-up transient; a loop that lost
        # its schedule: 0.2 to 0.8). The 20 s bar (0.03 rad over [5, 20] s) is hil-bench's.
        assert s["drive_final_state"] == "DISABLED" and s["rms_error_rad"] < 0.06
    else:
        # The host stalled the emulator beyond the drive's watchdog (measured, the emulator's own
        # lateness): the drive must then have faulted on the missing Sensor frames, at 0 V, as it
        # would on a real bus; hil-bench reports such a host's floor.
        assert s["emulator_lateness_us"]["max"] > window_us, (s["first_drive_error"], s["emulator_lateness_us"])
        assert "SENSOR_TIMEOUT" in str(s["first_drive_error"]) and s["drive_final_state"] == "FAULT"
    print(
        f"realtime over vcan: RMS {s['rms_error_rad']:.4f} rad, drive latency {s['latency_us']}, "
        f"emulator lateness {s['emulator_lateness_us']}, misses {s['deadline_misses']}, "
        f"late commands {s['late_commands']}"
    )


def hil_check(name: str) -> dict[str, object]:
    """Runs ``hil_checks.py NAME`` where vcan0 exists; its JSON result."""
    return check_in_guest("hil_checks.py", name)


def test_compiled_lockstep_periods_are_the_python_periods_over_vcan() -> None:
    """runs.lockstep against fj-drive on vcan0: the same series and frames as every period in Python
    (tests/python/test_lockstep_compiled.py does the same against the drive in process, misbehaving too)."""
    r = hil_check("compiled_lockstep")
    assert r["compiled_periods_True"] == r["periods"] == 2000 and r["compiled_periods_False"] == 0
    assert r["series_differ"] == [] and r["frames_same"] and r["counts_same"]
    assert r["frames"] > 2000 * 3  # Sensor, Sync, VoltageCmd a period at least
    print(f"lockstep over vcan: {r['speed_True']:.2f}x compiled, {r['speed_False']:.2f}x in Python")


def test_the_raw_socket_link_on_vcan() -> None:
    r = hil_check("raw_link")
    assert r["raw"] and r["bus_link_for_virtual"]
    assert r["in_order"], "a batch must arrive whole, in order, through the kernel filter"
    assert r["recv_none"] and 0.009 <= r["recv_timeout_s"] < 0.2  # type: ignore[operator]
    assert r["wait_none"] and 0.04 <= r["wait_timeout_s"] < 0.5  # type: ignore[operator]
    assert r["remote_flagged"] and r["extended_flagged"] and r["pending_false"]


def test_a_killed_emulator_faults_the_drive_within_5_periods() -> None:
    result = hil_check("killed_emulator")
    assert result["state_before"] == 2 and result["active_before"]  # ENABLED and driving when it stopped
    assert result["periods_to_fault"] is not None and 4 <= result["periods_to_fault"] <= 5
    assert result["voltage_at_fault"] == 0.0


def test_a_stopped_hil_leaves_its_run_folder_and_no_process_behind() -> None:
    r = hil_check("stopped_hil")
    term, killed = r["sigterm"], r["kill_drive"]
    assert isinstance(term, dict) and isinstance(killed, dict)
    assert term["completed"] is False and term["interrupted"] is True and term["stop_reason"] == "interrupted by SIGTERM"
    assert term["run_lcm"] and term["simulated_s"] and "Traceback" not in term["stderr"]
    assert killed["completed"] is False and killed["drive_exit_status"] == -9 and killed["run_lcm"]
    assert "fj-drive exited (-9)" in str(killed["stop_reason"]) and "Traceback" not in killed["stderr"]
    for case in (term, killed):
        assert case["left_fj_drive"] == 0 and case["left_lcm_logger"] == 0
    assert r["temp_left"] == []


@pytest.mark.realtime
def test_fj_drive_is_configured_over_can_and_follows_a_written_rate() -> None:
    r = hil_check("configured_over_can")
    assert r["written"] == r["settings"] - 1 and r["mismatched"] == []  # all but drive.node, stored as written
    assert 1200 <= r["period_p50_us"] <= 1300  # type: ignore[operator]  # 800 Hz written over CAN
    assert 1300 <= r["ticks"] <= 1900  # type: ignore[operator]  # about 0.2 s at 1 kHz, then 1.8 s at 800 Hz
    assert "refused drive.node = 5 (parameter 47): READ_ONLY" in str(r["node_refusal"])


@pytest.mark.realtime
def test_hil_bench_measures_every_bar_and_the_floor(tmp_path: Path) -> None:
    done = flexjoint("hil-bench", "--duration", "3", "--no-progress", "--out", str(tmp_path))
    assert done.returncode in (0, 3), done.stderr[-3000:]  # 3: a bar not met here now (the table says which)
    result = json.loads((tmp_path / "bench.json").read_text())
    table = (tmp_path / "bench.md").read_text()
    assert table.count("| real-time lab:") == 4 and "| lockstep lab: speed" in table
    floor = result["floor"]
    # 3 s at 1 kHz: every period woken in, or counted as missed (a loaded host skips many)
    assert floor["syscall_us"] > 0 and floor["c_loop_lateness_us"]["count"] + floor["c_loop_deadline_misses"] > 2000
    # issue 17: the lateness bar is on the ratio to the floor of the same call, both p99s beside it
    late, floor_p99 = result["realtime"]["emulator_lateness_us"]["p99"], floor["c_loop_lateness_us"]["p99"]
    assert (result["emulator_lateness_p99_us"], result["floor_lateness_p99_us"]) == (late, floor_p99)
    assert result["emulator_lateness_ratio"] == pytest.approx(late / max(floor_p99, 1.0))
    row = next(line for line in table.splitlines() if "emulator lateness" in line)
    assert row.startswith("| real-time lab: emulator lateness p99 / the floor's p99 | <= 1.25 x |")
    assert f"{result['emulator_lateness_ratio']:.4g} x ({late:.0f} us against {floor_p99:.0f} us)" in row
    # One latency sample per tick a Sensor frame woke: 3000 on an idle host. A loaded host can
    # deliver two frames in one period (one tick, one sample), so the count is bounded, not exact.
    assert result["lockstep_speed"] > 0.2 and 2700 <= result["realtime"]["latency_us"]["count"] <= 3000
    # issue 17: every lockstep period in compiled code, faster than the same run with every period in Python
    lock, python = result["lockstep"], result["lockstep_python"]
    assert lock["compiled_periods"] == 3000 and python["compiled_periods"] == 0
    assert lock["realtime_factor"] == result["lockstep_speed"] > python["realtime_factor"] > 0
    assert f"{lock['realtime_factor']:.3g}x with the emulator's periods in compiled code (3000 of 3000 periods" in table
    assert f"{python['realtime_factor']:.3g}x with every period in Python" in table
    assert (done.returncode == 0) == all(
        line.endswith("| yes |")
        for line in table.splitlines()
        if line.startswith("| ") and "---" not in line and "figure" not in line
    )
    print(table)
