"""LCM (issue 6): types generated from protocol/lcm/flexjoint.lcm, complete event logs,
flexjoint report from a log alone, the Java types for lcm-spy, loss accounting over udpm."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import lcm
import pytest

from flexjoint import cli, lcmlog, report

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["--set", "scenario.duration_s=3", "--set", "scenario.window_start_s=1", "--set", "scenario.window_end_s=3"]
AGREE = ("rms_error_rad", "max_error_rad", "saturated_fraction", "max_abs_voltage_v", "bounded", "theta_norms",
         "tracks", "verdict", "actuator_saturated_fraction", "last_saturated_s", "completed", "drive_errors")


def test_sim_log_has_every_tick_and_report_reproduces_the_summary(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert cli.main(["sim", "lab", "--no-progress", "--out", str(out), *SHORT]) == 0
    summary = json.loads((out / "summary.json").read_text())
    steps = [lcmlog.types().tick_t.decode(e.data).step for e in lcm.EventLog(str(out / "run.lcm"), "r")
             if e.channel == lcmlog.CH_TICK]
    assert steps == list(range(3000))  # every control period, in order, no gaps
    again = json.loads(json.dumps(report.from_log(out / "run.lcm", tmp_path / "report")))
    for key in AGREE:
        assert again[key] == summary[key], key
    assert again["missing_ticks"] == 0
    assert (tmp_path / "report" / "fig4_tracking.png").exists()


def test_java_types_build_and_decode_what_python_encodes(tmp_path: Path) -> None:
    jar = lcmlog.java_types_jar()
    classpath = f"{lcmlog.lcm_jar()}:{jar}"
    subprocess.run(["javac", "-cp", classpath, "-d", str(tmp_path), str(ROOT / "tests" / "java" / "DecodeTick.java")],
                   check=True)
    m = next(lcmlog.tick_messages({"t": __import__("numpy").array([0.25]),
                                   **{f"truth.{k}": __import__("numpy").array([v]) for k, v in
                                      zip(("q1", "q1_dot", "q2", "q2_dot", "i"), (0.5, 0, 0, 0, 0))},
                                   "truth.u_applied": __import__("numpy").array([1.5]),
                                   "drive.u": __import__("numpy").array([1.5]),
                                   "drive.status": __import__("numpy").array([0])}))
    m.step, m.drive_state = 42, 2
    (tmp_path / "tick.bin").write_bytes(m.encode())
    done = subprocess.run(["java", "-cp", f"{classpath}:{tmp_path}", "DecodeTick", str(tmp_path / "tick.bin")],
                          capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["42", "0.25", "0.5", "1.5", "2"]


def test_python_decodes_what_the_generated_c_types_encode(tmp_path: Path) -> None:
    """C, Python and Java all come from one .lcm file; here C encodes (tests/c/lcm) and Python decodes."""
    exe = ROOT / "build" / "dev" / "tests" / "c" / "lcm" / "test_lcm_types"
    for cmd in (["cmake", "--preset", "dev"], ["cmake", "--build", "--preset", "dev", "--target", "test_lcm_types"]):
        subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
    subprocess.run([str(exe), str(tmp_path / "tick.bin")], check=True, capture_output=True)
    m = lcmlog.types().tick_t.decode((tmp_path / "tick.bin").read_bytes())
    assert (m.step, m.t, m.x_true[0], m.u_applied, m.drive_state, m.latency_us) == (42, 0.25, 0.5, 1.5, 2, 61.0)


def test_cli_rejects_a_log_that_is_not_a_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = lcm.EventLog(str(tmp_path / "other.lcm"), "w", overwrite=True)
    log.write_event(0, "OTHER", b"x")
    log.close()
    assert cli.main(["report", str(tmp_path / "other.lcm")]) == 2
    assert "not a flexjoint run log" in capsys.readouterr().err


def _in_guest(check: str) -> dict[str, object]:
    done = subprocess.run([str(ROOT / "tools" / "vcan-run"), "--timeout", "120", "--", sys.executable,
                           str(ROOT / "tests" / "python" / "lcm_checks.py"), check],
                          cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.vcan
def test_live_ticks_arrive_over_udpm_multicast_on_loopback() -> None:
    r = _in_guest("steady")
    assert r["received"] == r["published"] and r["lost"] == 0


@pytest.mark.vcan
def test_an_overloaded_subscriber_counts_what_it_lost() -> None:
    r = _in_guest("overload")
    print(r)
    assert r["first"] == 0 and r["last"] == r["published"] - 1  # the sequence is closed at both ends
    assert r["lost"] > 0  # udpm dropped messages for the slow subscriber ...
    assert r["received"] + r["lost"] == r["published"]  # ... and every one of them is counted
