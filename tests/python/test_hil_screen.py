"""What ``flexjoint hil`` shows while it runs (issue 15): read through pipes as a CI log does, its
first line at once, the run's output as it comes (not all at its end), progress as lines, and a
faulted run's summary that names the drive's fault first; on a terminal, tqdm's bar.

Where this kernel has no vcan, the run is in a User-Mode Linux guest (tools/vcan-run)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import IO

import pytest

from flexjoint.host.vcan_run import can_available
from terminal import Terminal

pytestmark = [pytest.mark.vcan, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[2]


def timed_lines(args: list[str], timeout: float) -> tuple[int, list[tuple[float, str, str]]]:
    """Runs args with stdout and stderr on pipes; its exit code and every line as (seconds since
    the start, "out" or "err", the line), in the order they arrived."""
    lines: list[tuple[float, str, str]] = []
    start = time.monotonic()
    env = {k: v for k, v in os.environ.items() if k != "FLEXJOINT_PROGRESS"}  # its default
    proc = subprocess.Popen(args, cwd=ROOT, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE)

    def read(stream: IO[bytes], name: str) -> None:
        for raw in stream:
            lines.append((time.monotonic() - start, name, raw.decode(errors="replace").rstrip("\n")))

    readers = [threading.Thread(target=read, args=(s, n)) for s, n in ((proc.stdout, "out"), (proc.stderr, "err"))]
    for r in readers:
        r.start()
    try:
        rc = proc.wait(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for r in readers:
            r.join()
    return rc, sorted(lines)


def test_a_faulted_run_streams_progress_and_names_its_fault_first(tmp_path: Path) -> None:
    out = tmp_path / "run"
    cli_start = time.monotonic()  # how long the CLI takes to start on this machine, now
    subprocess.run([sys.executable, "-m", "flexjoint", "--version"], check=True, capture_output=True)
    cli_start = time.monotonic() - cli_start
    rc, lines = timed_lines(
        [
            sys.executable,
            "-m",
            "flexjoint",
            "hil",
            "lab",
            "--out",
            str(out),
            "--set",
            "faults.silence_at_s=8",  # the emulator goes quiet at 8 s: the drive's watchdog faults
            "--set",
            "faults.silence_for_s=0.1",
        ],
        timeout=400,
    )
    shown = "\n".join(f"{t:7.2f} {n} {text}" for t, n, text in lines)
    assert rc == 1, shown  # not bounded: a failed run
    summary = json.loads((out / "summary.json").read_text())
    fault = summary["first_drive_error"]
    assert fault and "drive fault" in fault, shown

    first_t, _, _ = lines[0]
    # the first line at once: within 1 s of the CLI's start-up (a UML boot takes 2 to 5 s more)
    assert first_t < cli_start + 1.0, f"CLI start-up {cli_start:.2f} s\n{shown}"
    out_lines = [(t, text) for t, n, text in lines if n == "out"]
    assert out_lines[0][1] == f"hil lab: {fault}", shown  # the summary's headline: the fault
    assert any("verdict" in text and fault in text for _, text in out_lines), shown
    summary_t = out_lines[0][0]

    progress = [(t, text) for t, n, text in lines if n == "err" and text.startswith("lockstep lab:")]
    assert len(progress) >= 2, shown  # the start, and more as it ran
    assert all("\r" not in text and "%" in text for _, text in progress), shown  # lines for a log, no bar
    started, last = progress[0], progress[-1]
    rate = summary["control_rate_hz"]
    periods = round(summary["duration_s"] * rate)
    assert f" 0% (0/{periods} steps" in started[1], shown
    # the fault stopped it early: the last line says how far it came (it counts in thousands)
    steps = round(summary["simulated_s"] * rate)
    came = int(last[1].split("(")[1].split("/")[0])
    assert 0 < came <= steps < came + 1000 < periods, shown
    # streamed: the run's own lines came while it ran, seconds before its summary did
    assert started[0] < summary_t - 2.0, shown
    if not can_available("vcan0"):  # rerun in a guest: it says so at once, then that the guest is up
        assert "booting a User-Mode Linux guest" in lines[0][2], shown
        guest_up = [t for t, n, text in lines if n == "err" and text == "flexjoint: vcan0 is up in the guest"]
        assert len(guest_up) == 1 and guest_up[0] < started[0], shown


def test_on_a_terminal_the_run_draws_its_bar(tmp_path: Path) -> None:
    # all 20 s of lab: at 10x real time (lockstep in compiled code) still four of tqdm's half-second redraws
    env = {k: v for k, v in os.environ.items() if k != "FLEXJOINT_PROGRESS"}
    term = Terminal([sys.executable, "-m", "flexjoint", "hil", "lab", "--out", str(tmp_path / "run")], env)
    try:
        shown = term.wait_for("wrote ", timeout=300)
        assert term.proc.wait(timeout=60) == 0, shown
    finally:
        term.close()
    # tqdm's bar, redrawn in place on one line (at least twice: a short run may end between two redraws,
    # and a bar that leaves nothing is cleared without a last one at 100 %): no progress lines
    assert shown.count("lockstep lab:") >= 2 and "\rlockstep lab:" in shown and "/20.0k [" in shown, shown
    assert "steps, " not in shown, shown
    assert "\r  scenario         lab\r\n" in shown and "\r\n  verdict          tracks" in shown, shown
