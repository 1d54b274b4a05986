"""Checks of ``flexjoint drive`` against the real fj-drive, run inside the vcan guest by
test_drive_tool.py: ``python drive_checks.py NAME`` prints one JSON line with what it saw."""

from __future__ import annotations

import contextlib
import io
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from flexjoint import cli
from flexjoint.runs import hil


def _tool(*argv: str) -> dict[str, object]:
    """``flexjoint drive --can vcan0 ARGV`` in this process (``cli.main``; a Python start costs
    seconds in the guest): each call is a new session with its own client, as a new process is."""
    out, err = io.StringIO(), io.StringIO()
    t0 = time.monotonic()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = cli.main(["drive", "--can", "vcan0", *argv])
    return {"status": status, "out": out.getvalue().strip(), "err": err.getvalue(), "took_s": time.monotonic() - t0}


def _process(*argv: str) -> dict[str, object]:
    """The same as a user runs it: ``python -m flexjoint drive --can vcan0 ARGV``."""
    done = subprocess.run(
        [sys.executable, "-m", "flexjoint", "drive", "--can", "vcan0", *argv], capture_output=True, text=True, timeout=60
    )
    return {"status": done.returncode, "out": done.stdout.strip(), "err": done.stderr}


def tool_session() -> dict[str, object]:
    """fj-drive as flashed (``--realtime``, its default: a VoltageCmd every period even when
    DISABLED), then one ``flexjoint drive`` process per step, as a user would type them."""
    drive = subprocess.Popen([str(hil.drive_binary(build=False)), "--insecure"], stderr=subprocess.DEVNULL)
    out: dict[str, object] = {}
    try:
        time.sleep(0.2)
        out["status"] = _process("status")
        out["set"] = _tool("param", "set", "controller.c1", "40.5")
        out["get"] = _tool("param", "get", "controller.c1")
        with tempfile.TemporaryDirectory() as tmp:
            dump = Path(tmp) / "drive.toml"
            out["dump"] = _tool("config", "dump", str(dump))
            out["dump_text"] = dump.read_text() if dump.exists() else ""
            out["changed"] = _tool("param", "set", "controller.c1", "30")
            out["restore"] = _tool("config", "restore", str(dump))
            out["after_restore"] = _tool("param", "get", "controller.c1")
            out["reference"] = _tool("reference", "sine", "--amplitude", "0.2", "--omega", "3")
            out["omega"] = _tool("param", "get", "reference.omega")
            out["enable"] = _tool("state", "enable")
            out["restore_while_enabled"] = _tool("config", "restore", str(dump))
            out["disable"] = _tool("state", "disable")
            out["last_status"] = _tool("status")
    finally:
        drive.send_signal(signal.SIGTERM)
        drive.wait(timeout=10)
    out["no_drive"] = _tool("--timeout", "1", "status")
    return out


if __name__ == "__main__":
    checks = {"tool_session": tool_session}
    print(json.dumps(checks[sys.argv[1]]()))
