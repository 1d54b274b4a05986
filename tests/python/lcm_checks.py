"""LCM checks over udpm multicast on loopback, run inside the vcan guest (tools/vcan-run sets up lo
multicast there) by test_lcm.py and test_bridge.py: `python lcm_checks.py NAME`; each prints one JSON
line."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import lcm
import numpy as np

from flexjoint.can import protocol as proto
from flexjoint.lcm import live as lcm_live
from flexjoint.lcm import log as lcm_log
from flexjoint.lcm import monitor as lcm_monitor
from flexjoint.lcm import types as lcm_types

URL = lcm_types.DEFAULT_URL


def subscriber(last_step: str, delay: str) -> None:
    """Receives until the closing tick (step == last_step) arrives, or 60 s."""
    mon = lcm_monitor.Monitor(URL, handler_delay_s=float(delay))
    print("ready", flush=True)
    end = time.monotonic() + 60.0
    while time.monotonic() < end and mon.last_step != int(last_step):
        mon.spin(0.05)
    print(json.dumps({"received": mon.received, "lost": mon.lost, "first": mon.first_step, "last": mon.last_step}))


def publish(n: int, delay_s: float, pace_s: float) -> dict[str, object]:
    """n ticks (paced, or as fast as possible), then a pause and the closing tick n."""
    sub = subprocess.Popen([sys.executable, __file__, "subscriber", str(n), str(delay_s)], stdout=subprocess.PIPE, text=True)
    assert sub.stdout is not None and sub.stdout.readline().strip() == "ready"
    pub = lcm_live.Publisher(URL, bundle_ticks=1)  # one message per tick: the subscriber's loss in messages
    for k in range(n):
        pub.tick(k, k * 1e-3, 0.0, (0.0,) * 5, 0.0, 0.0, (0.0, 0.0, 0.0), 2, 0)
        if pace_s:
            time.sleep(pace_s)
    time.sleep(1.0)  # let a slow subscriber drain, then one last tick closes the sequence
    pub.tick(n, n * 1e-3, 0.0, (0.0,) * 5, 0.0, 0.0, (0.0, 0.0, 0.0), 2, 0)
    out, _ = sub.communicate(timeout=90)
    return {"published": n + 1, **json.loads(out.strip().splitlines()[-1])}


def bridge(n: int, pace_s: float) -> dict[str, object]:
    """`flexjoint bridge` on vcan0 and lcm-logger on udpm: n VoltageCmd frames (python-can), two
    Heartbeats (the second latches a fault), a Sensor frame with a bad CRC, and an unknown ID by cansend."""
    import can

    with tempfile.TemporaryDirectory(dir="/dev/shm") as tmp:
        live = lcm_live.LiveLog(URL, Path(tmp) / "bridge.lcm")
        live.start()
        live.wait_recording(lcm.LCM(URL))
        proc = subprocess.Popen(
            [sys.executable, "-m", "flexjoint", "bridge", "--can", "vcan0", "--json"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert proc.stderr is not None and proc.stderr.readline().startswith("flexjoint bridge: vcan0")
        tx = proto.Sender(1)
        voltages = [round(-6.0 + 0.013 * (k % 900), 3) for k in range(n)]  # within the DBC range of +-24 V
        heartbeat = {
            "state": 2,
            "insecure": 0,
            "errors": 0,
            "seq_echo": 1,
            "frames_rejected": 0,
            "e2e_errors": 0,
            "deadline_misses": 0,
        }
        sensor = {"current_code": 2048, "link_counts": 5, "motor_counts": -5}
        with can.Bus(interface="socketcan", channel="vcan0") as bus:
            t0 = time.monotonic()
            for k, v in enumerate(voltages):
                bus.send(tx.message(proto.Cmd.VOLTAGE_CMD, {"active": 1, "voltage": v, "step": k, "sensor_counter": 0}))
                if pace_s:
                    time.sleep(pace_s)
            send_s = time.monotonic() - t0
            bus.send(tx.message(proto.Cmd.HEARTBEAT, heartbeat))
            bus.send(
                tx.message(proto.Cmd.HEARTBEAT, heartbeat | {"state": 3, "insecure": 0, "errors": proto.FAULT_BITS["DEADLINE"]})
            )
            bad = bytearray(tx.encode(proto.Cmd.SENSOR, sensor)[1])
            bad[0] ^= 0x5A
            bus.send(can.Message(arbitration_id=proto.can_id(1, proto.Cmd.SENSOR), data=bytes(bad), is_extended_id=False))
        subprocess.run(["cansend", "vcan0", "7FF#0011223344556677"], check=True)
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=30)
        live.stop()
        logged, _ = lcm_log.census(live.path)
        T = lcm_types.types()
        decoded = [
            T.can_signals_t.decode(e.data)
            for e in lcm.EventLog(str(live.path), "r")
            if e.channel == lcm_types.CH_SIGNALS_PREFIX + "VoltageCmd"
        ]
        faults = [T.fault_t.decode(e.data).fault for e in lcm.EventLog(str(live.path), "r") if e.channel == lcm_types.CH_FAULT]
    return {
        "sent": n + 4,
        "sent_good": n + 2,
        "send_rate_hz": round(n / send_s),
        "bridge": json.loads(out.splitlines()[-1]),
        "bridge_exit": proc.returncode,
        "logged": logged,
        "logger_problem": live.problem,
        "voltages_sent": voltages,
        "voltages_logged": [round(dict(zip(m.names, m.values, strict=True))["voltage"], 3) for m in decoded],
        "faults_logged": faults,
    }


def _udp_counters() -> dict[str, int]:
    """The guest's UDP counters (/proc/net/snmp): datagrams delivered, receive buffer errors, ..."""
    names, values = [line.split()[1:] for line in Path("/proc/net/snmp").read_text().splitlines() if line.startswith("Udp:")]
    return {n: int(v) for n, v in zip(names, values, strict=True)}


def _guest_cpu() -> tuple[int, int]:
    """(all, idle) jiffies of the guest's CPU since it booted (/proc/stat)."""
    fields = [int(v) for v in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    return sum(fields), fields[3] + fields[4]


def _cpu_s(pid: int) -> float:
    """User and system CPU seconds of process ``pid`` so far (/proc/PID/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def replay(speed: float, bundle_ticks: int) -> dict[str, object]:
    """A 5 s run.lcm (``flexjoint sim lab``: the scenario and 500 bundles of 5,000 periods; rewritten
    with ``bundle_ticks`` periods an event if that is not run.lcm's 10) replayed at ``speed`` by the
    real lcm-logplayer on udpm into the real lcm-logger (as ``flexjoint hil --lcm`` runs it): how long
    the replay took, whether the copy holds every message in order, what the guest's UDP counters
    saw, how busy the guest's one CPU was and the CPU seconds lcm-logger and lcm-logplayer took."""
    from flexjoint import cli

    with tempfile.TemporaryDirectory(dir="/dev/shm") as tmp:
        window = ["--set", "scenario.window_start_s=1", "--set", "scenario.window_end_s=5"]
        sim = ["sim", "lab", "--no-progress", "--out", f"{tmp}/run", "--set", "scenario.duration_s=5", *window]
        assert cli.main(sim) == 0
        log = f"{tmp}/run/run.lcm"
        if bundle_ticks != lcm_types.DEFAULT_BUNDLE_TICKS:
            with np.load(f"{tmp}/run/timeseries.npz") as npz:
                series = {k: npz[k] for k in npz.files}
            toml = Path(f"{tmp}/run/scenario.toml").read_text()
            log = f"{tmp}/rewritten.lcm"
            lcm_log.write_log(Path(log), "lab", toml, series, bundle_ticks=bundle_ticks)
        original = [(e.timestamp, e.channel, e.data) for e in lcm.EventLog(log, "r")]
        live = lcm_live.LiveLog(URL, Path(tmp) / "copy.lcm")
        live.start()
        live.wait_recording(lcm.LCM(URL))
        assert live.process is not None
        player = lcm_live.logger_binary().parent / "lcm-logplayer"
        udp_before, cpu_before, logger_before = _udp_counters(), _guest_cpu(), _cpu_s(live.process.pid)
        children_before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.monotonic()
        done = subprocess.run([str(player), f"--speed={speed:g}", "--lcm-url", URL, log], capture_output=True, text=True)
        replay_s = time.monotonic() - t0
        cpu, children = _guest_cpu(), resource.getrusage(resource.RUSAGE_CHILDREN)
        logger_cpu_s = _cpu_s(live.process.pid) - logger_before
        live.stop()
        udp = {k: v - udp_before[k] for k, v in _udp_counters().items()}
        copy = [(e.timestamp, e.channel, e.data) for e in lcm.EventLog(str(live.path), "r") if e.channel != lcm_types.CH_PROBE]
    return {
        "player_exit": done.returncode,
        "player_output": (done.stdout + done.stderr)[-300:],
        "logger_problem": live.problem,
        "bundle_ticks": bundle_ticks,
        "log_span_s": (original[-1][0] - original[0][0]) * 1e-6,
        "replay_s": round(replay_s, 3),
        "copy_span_s": (copy[-1][0] - copy[0][0]) * 1e-6 if copy else 0.0,
        "events": len(original),
        "copied": len(copy),
        "same_messages_in_order": [(c, d) for _, c, d in original] == [(c, d) for _, c, d in copy],
        "udp": udp,
        "guest_cpu_busy": round(1.0 - (cpu[1] - cpu_before[1]) / max(cpu[0] - cpu_before[0], 1), 3),
        "logger_cpu_s": round(logger_cpu_s, 2),
        "player_cpu_s": round(children.ru_utime + children.ru_stime - children_before.ru_utime - children_before.ru_stime, 2),
        "utimes_non_decreasing": all(a[0] <= b[0] for a, b in zip(original, original[1:], strict=False)),
    }


def bridge_overflow(n: int) -> dict[str, object]:
    """A Bridge whose RxQueue (the smallest receive buffer) is not read while bursts of Sensor frames
    with consecutive alive counters go out: the kernel drops most of each; read after each burst,
    every frame is either bridged or counted as dropped, and the gaps are no protocol fault."""
    import can

    from flexjoint.can.rxqueue import RxQueue
    from flexjoint.lcm import bridge as lcm_bridge

    queue = RxQueue("vcan0", rcvbuf=1)  # the kernel's minimum
    b = lcm_bridge.Bridge(lcm.LCM("memq://"))
    tx = proto.Sender(1)
    sensor = {"current_code": 2048, "link_counts": 5, "motor_counts": -5}
    bursts = 4
    with can.Bus(interface="socketcan", channel="vcan0") as bus:
        for _ in range(bursts):  # each burst overflows the queue; the next read sees the gap before it
            for _ in range(n // bursts):
                bus.send(tx.message(proto.Cmd.SENSOR, sensor))
            b.run(queue, duration_s=0.3)
    queue.shutdown()
    return {"sent": n // bursts * bursts, "rcvbuf": queue.rcvbuf, **b.counts.as_dict()}


def bridge_beside_hil(duration_s: float) -> dict[str, object]:
    """`flexjoint bridge` on vcan0 beside `flexjoint hil lab --realtime --lcm` (1 kHz): the bridge's
    counts against the frames that were on the bus (those the emulator sent and fj-drive's count of
    its own)."""
    with tempfile.TemporaryDirectory(dir="/dev/shm") as tmp:
        proc = subprocess.Popen(
            [sys.executable, "-m", "flexjoint", "bridge", "--can", "vcan0", "--json"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert proc.stderr is not None and proc.stderr.readline().startswith("flexjoint bridge: vcan0")
        window = ["--set", "scenario.window_start_s=1", "--set", f"scenario.window_end_s={duration_s:g}"]
        run = subprocess.run(
            [
                sys.executable,
                "-m",
                "flexjoint",
                "hil",
                "lab",
                "--realtime",
                "--lcm",
                "--no-progress",
                "--out",
                f"{tmp}/run",
                "--set",
                f"scenario.duration_s={duration_s:g}",
                *window,
            ],
            capture_output=True,
            text=True,
        )
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=30)
        summary = json.loads(Path(f"{tmp}/run/summary.json").read_text())
    frames = summary.get("frames") or {}
    return {
        "hil_exit": run.returncode,
        "hil_stderr": run.stderr[-500:],
        "on_the_bus": (frames.get("sent") or 0) + (frames.get("drive_tx") or 0),  # the emulator's and the drive's
        "hil_frames": frames,
        "hil_completed": summary["completed"],
        "hil_stop_reason": summary["stop_reason"],
        "lcm_live_lost": (summary.get("lcm_live") or {}).get("lost"),
        "bridge": json.loads(out.splitlines()[-1]),
    }


if __name__ == "__main__":
    if sys.argv[1] == "bridge":  # paced gently (a UML guest under load stalls); `bridge N 0`: as fast as it can
        print(
            json.dumps(bridge(int(sys.argv[2]) if len(sys.argv) > 2 else 100, float(sys.argv[3]) if len(sys.argv) > 3 else 0.01))
        )
    elif sys.argv[1] == "replay":
        # `replay [SPEED [PERIODS_PER_EVENT]]`: full speed and run.lcm as written by default
        speed, bundle = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0, int(sys.argv[3]) if len(sys.argv) > 3 else 0
        print(json.dumps(replay(speed, bundle or lcm_types.DEFAULT_BUNDLE_TICKS)))
    elif sys.argv[1] == "bridge_overflow":
        print(json.dumps(bridge_overflow(int(sys.argv[2]) if len(sys.argv) > 2 else 3000)))
    elif sys.argv[1] == "bridge_beside_hil":
        print(json.dumps(bridge_beside_hil(float(sys.argv[2]) if len(sys.argv) > 2 else 5.0)))
    elif sys.argv[1] == "subscriber":
        subscriber(sys.argv[2], sys.argv[3])
    elif sys.argv[1] == "overload":
        print(json.dumps(publish(20000, 0.001, 0.0)))  # a subscriber that needs 1 ms per message
    elif sys.argv[1] == "steady":
        print(json.dumps(publish(500, 0.0, 0.002)))  # 500 Hz, a subscriber that keeps up
