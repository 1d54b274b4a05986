"""Checks that need a bus, run inside the vcan guest by test_hil.py: `python hil_checks.py NAME`.
Each prints one JSON line with what it measured."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import can

from flexjoint import core
from flexjoint.can import protocol as proto
from flexjoint.runs import hil, scenario
from flexjoint.runs.emulator import Emulator, EmulatorError


def killed_emulator() -> dict[str, object]:
    """Sensor frames stop (the emulator dies): how many periods until the drive is in FAULT at 0 V?

    The lab scenario as it is (1 kHz, watchdog 4 periods). The count of VoltageCmd frames up to the
    first inactive one is 4, or 5 when the answer to the last Sensor frame arrived after the
    emulator stopped reading: within the bar."""
    sc = scenario.load("lab", ["scenario.duration_s=1", "scenario.window_start_s=0", "scenario.window_end_s=1"])
    exe = hil.drive_binary(build=False)
    drive = subprocess.Popen([str(exe), "--realtime", "--insecure"], stderr=subprocess.DEVNULL)
    bus = can.Bus(interface="socketcan", channel="vcan0")
    try:
        time.sleep(0.2)
        e = Emulator(sc, bus, lockstep=False)
        e.configure()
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
    return {
        "commands_after_silence": len(after),
        "periods_to_fault": (inactive[0] + 1) if inactive else None,
        "voltage_at_fault": after[inactive[0]]["voltage"] if inactive else None,
        "state_before": state_before,
        "active_before": bool(after and after[0]["active"]),
        "state": e.drive_state,
        "errors": e.drive_errors,
        "emulator": {k: v for k, v in e.report().items() if k != "faults_injected"},
    }


def configured_over_can() -> dict[str, object]:
    """fj-drive as flashed (defaults), configured over CAN: a written control.rate_hz sets the period
    of a free-running drive (it re-reads the rate while not ENABLED), every parameter is stored as
    written, and a refusal names the parameter (drive.node is read-only; a write while ENABLED is
    refused too, test_emulator.py checks that on SimBus: an ENABLED drive without Sensor frames sends
    two frames a period here, more than a loaded guest reads in Python)."""
    sc = scenario.load("lab", ["control.rate_hz=800"])
    exe = hil.drive_binary(build=False)
    table = core.params()
    out: dict[str, object] = {}
    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / "stats.json"
        drive = subprocess.Popen(
            [str(exe), "--free-running", "--duration", "2", "--stats", str(stats)], stderr=subprocess.DEVNULL
        )
        bus = can.Bus(interface="socketcan", channel="vcan0")
        try:
            time.sleep(0.2)
            e = Emulator(sc, bus, lockstep=False)
            e.configure()
            try:
                e.write_param(table["drive.node"], 5.0)
                out["node_refusal"] = None
            except EmulatorError as err:
                out["node_refusal"] = str(err)
            answers = [
                f
                for f in (
                    proto.Codec().decode(i, d)
                    for _, i, d, tx in e.log.frames
                    if not tx and i & proto.CMD_MASK == proto.Cmd.PARAM_RESPONSE
                )
                if f.signals["value_type"] != proto.ValueType.ERROR
            ]
            out["written"] = len({f.signals["index"] for f in answers})  # a repeated request is answered again
            out["settings"] = len(sc.drive_settings())
            expected = sc.drive_config()
            out["mismatched"] = [
                name
                for name, info in table.items()
                if name != "drive.node"
                and any(
                    f.signals["index"] == info.index
                    and f.signals.get("value_float", f.signals.get("value_int")) != expected.get(name)
                    for f in answers
                )
            ]
        finally:
            bus.shutdown()
            drive.wait(timeout=10)
        s = json.loads(stats.read_text())
    out["period_p50_us"] = s["period_us"]["p50"]
    out["ticks"] = s["ticks"]
    return out


def raw_link() -> dict[str, object]:
    """link.RawSocketLink on vcan0: batches arrive whole and in order, kernel filters apply, the
    precise and the coarse timeouts return None in time, odd frames are flagged."""
    from flexjoint.can.link import BusLink, RawSocketLink, link_for

    a = can.Bus(interface="socketcan", channel="vcan0")
    b = can.Bus(interface="socketcan", channel="vcan0", can_filters=[{"can_id": 0x020, "can_mask": 0x7E0}])
    try:
        tx, rx = link_for(a), link_for(b)
        out: dict[str, object] = {
            "raw": isinstance(tx, RawSocketLink) and isinstance(rx, RawSocketLink),
            "bus_link_for_virtual": isinstance(link_for(can.Bus(interface="virtual")), BusLink),
        }
        frames = [(0x022, bytes([i] * 8)) for i in range(5)] + [(0x123, b"\x01"), (0x023, b"\x07" * 3)]
        tx.send_all(frames)
        got = []
        while (r := rx.recv(0.2)) is not None:
            got.append((r.can_id, r.data))
        out["in_order"] = got == [f for f in frames if f[0] != 0x123]  # 0x123 is not node 1: filtered
        t0 = time.monotonic()
        out["recv_none"] = rx.recv(0.01) is None
        out["recv_timeout_s"] = time.monotonic() - t0
        t0 = time.monotonic()
        out["wait_none"] = rx.wait(0.05) is None
        out["wait_timeout_s"] = time.monotonic() - t0
        a.send(can.Message(arbitration_id=0x021, is_remote_frame=True, is_extended_id=False, dlc=0))
        a.send(can.Message(arbitration_id=0x021, data=b"\x01", is_extended_id=True))
        remote, extended = rx.wait(0.5), rx.wait(0.5)
        out["remote_flagged"] = remote is not None and remote.remote and not remote.extended
        out["extended_flagged"] = extended is not None and extended.extended
        out["pending_false"] = not rx.pending()
    finally:
        a.shutdown()
        b.shutdown()
    return out


def _lines(path: Path) -> int:
    """Lines in a file written as a run goes (0 before it exists)."""
    try:
        return path.read_text().count("\n")
    except OSError:
        return 0


def _children_named(name: str) -> list[int]:
    """Pids of the processes called ``name`` (their /proc/PID/comm)."""
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and (proc / "comm").read_text().strip() == name:
                pids.append(int(proc.name))
        except OSError:
            continue
    return pids


def stopped_hil() -> dict[str, object]:
    """``flexjoint hil lab --lcm`` ended by SIGTERM of flexjoint, then one whose fj-drive is SIGKILLed:
    each leaves its run folder (completed false, the reason), and no fj-drive, lcm-logger or temp folder."""
    out: dict[str, object] = {}
    work = Path(tempfile.mkdtemp())
    temp_before = {p.name for p in Path(tempfile.gettempdir()).glob("flexjoint-hil-*")}
    for case in ("sigterm", "kill_drive"):
        folder = work / case
        run = subprocess.Popen(
            [sys.executable, "-m", "flexjoint", "hil", "lab", "--lcm", "--no-progress", "--out", str(folder)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 90
        while _lines(folder / "candump.log") < 2000 and time.monotonic() < deadline:  # running (written as it goes)
            time.sleep(0.1)
        if case == "sigterm":
            run.send_signal(signal.SIGTERM)
        else:
            for pid in _children_named("fj-drive"):
                os.kill(pid, signal.SIGKILL)
        _, err = run.communicate(timeout=60)
        summary = json.loads((folder / "summary.json").read_text()) if (folder / "summary.json").exists() else {}
        out[case] = {
            "exit": run.returncode,
            "stderr": err[-400:],
            "completed": summary.get("completed"),
            "interrupted": summary.get("interrupted"),
            "stop_reason": summary.get("stop_reason"),
            "simulated_s": summary.get("simulated_s"),
            "drive_exit_status": summary.get("drive_exit_status"),
            "run_lcm": (folder / "run.lcm").exists(),
            "left_fj_drive": len(_children_named("fj-drive")),
            "left_lcm_logger": len(_children_named("lcm-logger")),
        }
    out["temp_left"] = sorted({p.name for p in Path(tempfile.gettempdir()).glob("flexjoint-hil-*")} - temp_before)
    return out


def compiled_lockstep() -> dict[str, object]:
    """The same lockstep run with fj-drive, twice with one key: the emulator's periods in compiled code
    (runs.lockstep), then every period in Python. Whether the series and the frames from the first
    Sensor frame on (before it, the resync's nonces are random) are the same, bit for bit."""
    import numpy as np

    sc = scenario.load("lab", ["scenario.duration_s=2", "scenario.window_start_s=0", "scenario.window_end_s=2"])
    key = bytes(range(16))
    out: dict[str, object] = {}
    with tempfile.TemporaryDirectory() as tmp:
        runs = {}
        for compiled in (True, False):
            folder = Path(tmp) / str(compiled)
            summary = hil.run(sc, folder, lockstep=True, progress=False, key=key, compiled=compiled)
            lines = (folder / "candump.log").read_text().splitlines()
            first = next(i for i, line in enumerate(lines) if " 022#" in line)  # node 1's first Sensor frame
            runs[compiled] = (np.load(folder / "timeseries.npz"), lines[first:], summary)
            out[f"speed_{compiled}"] = summary["realtime_factor"]
            out[f"compiled_periods_{compiled}"] = summary["compiled_periods"]
        (a, lines_a, sa), (b, lines_b, sb) = runs[True], runs[False]
        out["series_differ"] = [k for k in a.files if not np.array_equal(a[k], b[k], equal_nan=True)]
        out["frames"] = len(lines_a)
        out["frames_same"] = lines_a == lines_b
        out["counts_same"] = all(sa[k] == sb[k] for k in ("command_timeouts", "stale_commands", "bounded", "rms_error_rad"))
        out["periods"] = sc.periods
    return out


if __name__ == "__main__":
    checks = {
        "compiled_lockstep": compiled_lockstep,
        "killed_emulator": killed_emulator,
        "configured_over_can": configured_over_can,
        "raw_link": raw_link,
        "stopped_hil": stopped_hil,
    }
    print(json.dumps(checks[sys.argv[1]]()))
