"""Checks of the authenticated frames against the real fj-drive, run inside the vcan guest by
test_fault_matrix.py: ``python auth_checks.py NAME`` prints one JSON line with what it saw."""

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
from typing import Any

import can

from flexjoint import cli
from flexjoint.can import protocol as proto
from flexjoint.can import secoc
from flexjoint.can.client import DriveClient
from flexjoint.can.link import link_for
from flexjoint.runs import hil

FOREIGN_KEY = bytes(range(16, 32))
COMMANDS: list[tuple[proto.Cmd, dict[str, Any]]] = [
    (proto.Cmd.STATE_REQUEST, {"request": proto.Request.DISABLE, "seq": 99}),
    (proto.Cmd.PARAM_REQUEST, {"op": proto.ParamOp.WRITE, "value_type": proto.ValueType.FLOAT32, "index": 0, "value_float": 1.0}),
    (proto.Cmd.REFERENCE, {"field": proto.RefField.COMMIT, "kind": proto.RefKind.CONSTANT}),
    (proto.Cmd.SYNC, {"time_us": 0, "step": 0}),
    (proto.Cmd.SENSOR_AUX, {"bus_voltage": 1.0}),
    (proto.Cmd.SENSOR, {"current_code": 4095, "link_counts": 100000, "motor_counts": -100000}),
]


def _tool(*argv: str) -> dict[str, object]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = cli.main(["drive", "--can", "vcan0", *argv])
    return {"status": status, "out": out.getvalue().strip(), "err": err.getvalue().strip()}


def foreign_node() -> dict[str, object]:
    """fj-drive --lockstep with a key, enabled by the genuine host; a node without the key sends each
    command as a classic frame and as a secured one under another key (at the freshness the drive
    expects next); then the host pings and disables it. The drive's statistics count the refusals."""
    out: dict[str, object] = {}
    with tempfile.TemporaryDirectory() as tmp:
        key_path, key = hil.fresh_key_file(Path(tmp))
        stats = Path(tmp) / "stats.json"
        drive = subprocess.Popen(
            [str(hil.drive_binary(build=False)), "--lockstep", "--key", str(key_path), "--stats", str(stats)],
            stderr=subprocess.DEVNULL,
        )
        host_bus = can.Bus(interface="socketcan", channel="vcan0", fd=True)
        foreign_bus = can.Bus(interface="socketcan", channel="vcan0", fd=True)
        try:
            host = DriveClient(link_for(host_bus), 1, "vcan0", lockstep=True, key=key)
            host.establish(5.0, alive=lambda: drive.poll() is None)
            host.enable()
            out["enabled"] = host.drive_state
            foreign = proto.Sender(1)
            for cmd, signals in COMMANDS:
                can_id, data = foreign.encode(cmd, signals)
                foreign_bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
                can_id, data = foreign.encode(cmd, signals)
                assert host.session is not None
                trailer = secoc.Sender(FOREIGN_KEY, last=host.session.tx.last).protect(can_id, data)
                foreign_bus.send(
                    can.Message(arbitration_id=can_id, data=data + trailer, is_extended_id=False, is_fd=True, bitrate_switch=True)
                )
            time.sleep(0.3)
            beat = host.ping()
            out["after"] = {"state": beat.state, "errors": beat.errors, "insecure": beat.insecure}
            with contextlib.suppress(Exception):
                out["tool_with_key"] = _tool("--key", str(key_path), "status")
                out["tool_without_key"] = _tool("--timeout", "0.5", "status")
            host.disable()
        finally:
            host_bus.shutdown()
            foreign_bus.shutdown()
            drive.send_signal(signal.SIGTERM)
            drive.wait(timeout=10)
        out["auth"] = json.loads(stats.read_text())["auth"] if stats.exists() else {}
    out["commands"] = len(COMMANDS)
    return out


if __name__ == "__main__":
    checks = {"foreign_node": foreign_node}
    print(json.dumps(checks[sys.argv[1]]()))
