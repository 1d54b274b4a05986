"""Run inside the UML guest by test_emulate.py: ``flexjoint emulate`` as the README and the stm32g4
port's README use it, against a drive started by hand (fj-drive as a flashed board would be)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from flexjoint.runs import hil


def emulate_by_hand() -> dict[str, object]:
    """fj-drive --lockstep started by hand, then ``flexjoint emulate lab --can vcan0 --lockstep`` for a
    short run: the emulator configures and enables the drive over CAN, and the run tracks."""
    exe = hil.drive_binary(build=False)
    with tempfile.TemporaryDirectory() as tmp:
        drive = subprocess.Popen([str(exe), "--can", "vcan0", "--lockstep", "--insecure"], stderr=subprocess.DEVNULL)
        try:
            done = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "flexjoint",
                    "emulate",
                    "lab",
                    "--can",
                    "vcan0",
                    "--lockstep",
                    "--no-progress",
                    "--set",
                    "scenario.duration_s=3",
                    "--set",
                    "scenario.window_start_s=1",
                    "--set",
                    "scenario.window_end_s=3",
                    "--out",
                    str(Path(tmp) / "run"),
                ],
                capture_output=True,
                text=True,
                timeout=120,
            )
        finally:
            drive.terminate()
            drive.wait(timeout=10)
        summary_file = Path(tmp) / "run" / "summary.json"
        summary = json.loads(summary_file.read_text()) if summary_file.exists() else {}
    return {
        "returncode": done.returncode,
        "stderr": done.stderr[-2000:],
        "completed": summary.get("completed"),
        "rms_error_rad": summary.get("rms_error_rad"),
        "bounded": summary.get("bounded"),
        "mode": summary.get("mode"),
        "drive_exit": drive.returncode,
    }


if __name__ == "__main__":
    print(json.dumps(globals()[sys.argv[1]]()))
