"""Checks that need a bus, run inside the vcan guest by test_hil.py: `python hil_checks.py NAME`.
Each prints one JSON line with what it measured."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import can

from flexjoint import hil, outputs, scenario
from flexjoint import protocol as proto
from flexjoint.emulator import Emulator


def killed_emulator() -> dict[str, object]:
    """Sensor frames stop (the emulator dies): how many periods until the drive is in FAULT at 0 V?

    At 100 Hz (the paper's gains allow it with ZOH filters) and a watchdog of 4 periods, so that a
    Python emulator inside a loaded UML guest keeps its schedule and the drive is surely ENABLED when
    the frames stop. The count of VoltageCmd frames up to the first inactive one is 4, or 5 when the
    answer to the last Sensor frame arrived after the emulator stopped reading: within the bar."""
    sc = scenario.load("paper", ["scenario.duration_s=1", "scenario.window_start_s=0", "scenario.window_end_s=1",
                                 "control.rate_hz=100", 'controller.discretisation="zoh"',
                                 "drive.sensor_timeout_periods=4"])
    exe = hil.drive_binary(build=False)
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "scenario.toml"
        config.write_text(outputs.scenario_toml(sc))
        drive = subprocess.Popen([str(exe), "--config", str(config), "--realtime"], stderr=subprocess.DEVNULL)
        bus = can.Bus(interface="socketcan", channel="vcan0")
        try:
            time.sleep(0.2)
            e = Emulator(sc, bus, lockstep=False)
            e.enable()
            e.run(progress=False)  # 1 s of sensor frames, then silence
            state_before = e.drive_state
            codec = proto.Codec()
            after: list[dict[str, object]] = []
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                msg = bus.recv(0.05)
                if msg is not None and msg.arbitration_id == proto.can_id(1, proto.Cmd.VOLTAGE_CMD):
                    after.append(codec.decode(msg.arbitration_id, msg.data).signals)
        finally:
            drive.send_signal(signal.SIGTERM)
            drive.wait(timeout=5)
            bus.shutdown()
    inactive = [i for i, s in enumerate(after) if not s["active"]]
    return {"commands_after_silence": len(after),
            "periods_to_fault": (inactive[0] + 1) if inactive else None,
            "voltage_at_fault": after[inactive[0]]["voltage"] if inactive else None,
            "state_before": state_before, "active_before": bool(after and after[0]["active"]),
            "state": e.drive_state, "errors": e.drive_errors, "emulator": {k: v for k, v in e.report().items() if k != "faults_injected"}}


if __name__ == "__main__":
    print(json.dumps({"killed_emulator": killed_emulator}[sys.argv[1]]()))
