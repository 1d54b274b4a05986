"""runs.progress: the bar shows on a terminal only; FLEXJOINT_PROGRESS=lines gives whole lines instead
where there is none (a run in the UML guest through a pipe, docs/vcan.md)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from flexjoint.runs.progress import LINE_INTERVAL_S, LINES_ENV

# Advances a clock of its own, 1 s of it per update, so the lines fall due without any waiting.
SCRIPT = """
import sys
import tqdm.std
from flexjoint.runs import progress
now = [1000.0]
tqdm.std.time = lambda: now[0]  # the clock each bar reads
with progress.progress_bar(20000, "lockstep lab", "step", None if sys.argv[1] == "auto" else False) as bar:
    for _ in range(20):
        now[0] += 1.0
        bar.update(1000)
"""


def progress_output(env: dict[str, str], progress: str = "auto") -> str:
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, progress], env=env, capture_output=True, text=True, timeout=60, check=True
    )
    assert done.stdout == ""
    return done.stderr


def test_no_terminal_no_bar(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(LINES_ENV, raising=False)
    assert progress_output(dict(os.environ)) == ""


def test_lines_for_a_log_every_interval_and_at_the_end() -> None:
    shown = progress_output({**os.environ, LINES_ENV: "lines"})
    assert "\r" not in shown and "\x1b" not in shown
    lines = shown.splitlines()
    steps = [int(line.split("(")[1].split("/")[0]) for line in lines]
    per_line = round(LINE_INTERVAL_S) * 1000  # 1000 steps a second of the fake clock
    assert steps == [*range(0, 20000, per_line), 20000]  # the start, one per interval, the end
    assert lines[0].startswith("lockstep lab:   0% (0/20000 steps")
    assert lines[-1].startswith("lockstep lab: 100% (20000/20000 steps, 00:20 elapsed")


def test_no_progress_stays_silent_with_lines() -> None:
    assert progress_output({**os.environ, LINES_ENV: "lines"}, progress="off") == ""
