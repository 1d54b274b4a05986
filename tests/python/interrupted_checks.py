"""Checks of runs that flexjoint itself does not survive, run inside the UML guest (guest.py): the
script prints its result as one JSON line, last."""

from __future__ import annotations

import io
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import can
import lcm

from hil_checks import _children_named, _lines


def killed_hil() -> dict[str, object]:
    """``flexjoint hil lab --lcm`` SIGKILLed while it runs: what its run folder holds, and what is left
    of fj-drive, lcm-logger and temp folders a few seconds later."""
    work = Path(tempfile.mkdtemp())
    folder = work / "run"
    temp_before = sorted(p.name for p in Path(tempfile.gettempdir()).iterdir())
    run = subprocess.Popen(
        [sys.executable, "-m", "flexjoint", "hil", "lab", "--lcm", "--no-progress", "--out", str(folder)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 90
    while _lines(folder / "candump.log") < 2000 and time.monotonic() < deadline:  # running (written as it goes)
        time.sleep(0.1)
    run.send_signal(signal.SIGKILL)
    run.wait()
    left_at = time.monotonic()
    while (_children_named("fj-drive") or _children_named("lcm-logger")) and time.monotonic() < left_at + 10:
        time.sleep(0.05)
    summary = json.loads((folder / "summary.json").read_text()) if (folder / "summary.json").exists() else {}
    text = (folder / "candump.log").read_text() if (folder / "candump.log").exists() else ""
    complete = text[: text.rfind("\n") + 1]  # the file's buffer is written whole or not at all, not line by line
    candump = complete.splitlines()
    live = folder / "live.lcm"
    channels: dict[str, int] = {}
    if live.exists():
        for event in lcm.EventLog(str(live), "r"):
            channels[event.channel] = channels.get(event.channel, 0) + 1
    return {
        "exit": run.returncode,
        "summary": summary,
        "files": sorted(p.name for p in folder.iterdir()) if folder.is_dir() else [],
        "candump_lines": len(candump),
        "candump_last": candump[-1] if candump else "",
        "live_lcm_channels": channels,
        "candump_frames": sum(1 for _ in can.CanutilsLogReader(io.StringIO(complete))),
        "children_gone_s": round(time.monotonic() - left_at, 2),
        "left_fj_drive": len(_children_named("fj-drive")),
        "left_lcm_logger": len(_children_named("lcm-logger")),
        "siblings": sorted(p.name for p in work.iterdir()),
        "temp_new": sorted(
            n
            for n in {p.name for p in Path(tempfile.gettempdir()).iterdir()} - set(temp_before)
            if "flexjoint" in n or "lcm" in n
        ),
        "drive_stats": json.loads((folder / "drive_stats.json").read_text()) if (folder / "drive_stats.json").exists() else {},
        "drive_log_tail": (folder / "fj-drive.log").read_text()[-300:] if (folder / "fj-drive.log").exists() else "",
    }


if __name__ == "__main__":
    checks = {"killed_hil": killed_hil}
    print(json.dumps(checks[sys.argv[1]]()))
