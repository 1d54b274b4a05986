"""Runs one of this folder's check scripts inside the UML guest with vcan0 (tools/vcan-run), for the
vcan tests: the script prints its result as one JSON line, last."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]


def check_in_guest(script: str, check: str, timeout_s: int = 120) -> dict[str, Any]:
    """``python tests/python/SCRIPT CHECK`` in the guest; its last output line, parsed as JSON."""
    done = subprocess.run(
        [
            str(ROOT / "tools" / "vcan-run"),
            "--timeout",
            str(timeout_s),
            "--",
            sys.executable,
            str(ROOT / "tests" / "python" / script),
            check,
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout_s + 60,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    result: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    print(result)
    return result
