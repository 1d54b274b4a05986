"""LCM for the whole loop: types from protocol/lcm/flexjoint.lcm, event logs, live publishing.

* The types are generated with ``lcm-gen`` (from the ``lcm`` package) at first use into a cache
  folder keyed by the .lcm file's hash; nothing generated is committed.
* A run's event log (``run.lcm``) is the lcm-logger format (``lcm.EventLog``): lcm-logplayer,
  lcm-spy (``tools/lcm-spy``) and ``flexjoint report`` read it. It is written from what the run
  recorded, so it holds every control period; ``tick_t.step`` has no gaps in a complete log.
* ``Publisher`` sends the same messages live to an LCM URL (default udpm on loopback, ttl 0) for
  ``flexjoint monitor`` and lcm-spy; a subscriber counts what it lost from gaps in ``step``.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import math
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"
CH_TICK, CH_CAN, CH_HEARTBEAT, CH_FAULT, CH_SCENARIO = "FJ_TICK", "FJ_CAN", "FJ_HEARTBEAT", "FJ_FAULT", "FJ_SCENARIO"
NAN = float("nan")


def lcm_file() -> Path:
    here = Path(__file__).resolve().parent
    for c in (here / "data" / "flexjoint.lcm", here.parents[1] / "protocol" / "lcm" / "flexjoint.lcm"):
        if c.is_file():
            return c
    raise FileNotFoundError("protocol/lcm/flexjoint.lcm not found")


def _tool(name: str) -> str:
    for candidate in (Path(sys.executable).parent / name, shutil.which(name)):
        if candidate and Path(candidate).exists():
            return str(candidate)
    raise FileNotFoundError(f"{name} not found: pip install lcm")


def cache_dir(kind: str) -> Path:
    source = lcm_file()
    digest = hashlib.sha256(source.read_bytes()).hexdigest()[:12]
    here = Path(__file__).resolve().parents[2]
    base = here / "build" if (here / "CMakeLists.txt").exists() else Path(tempfile.gettempdir())
    return base / "lcm" / f"{kind}-{digest}"


@functools.cache
def types() -> Any:
    """The generated Python package ``fjlcm`` (tick_t, can_frame_t, heartbeat_t, fault_t, scenario_t)."""
    out = cache_dir("python")
    if not (out / "fjlcm" / "__init__.py").exists():
        tmp = Path(tempfile.mkdtemp(prefix=".gen-", dir=out.parent if out.parent.exists() else None))
        subprocess.run([_tool("lcm-gen"), "-p", "--ppath", str(tmp), str(lcm_file())], check=True, capture_output=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        if not out.exists():
            tmp.rename(out)
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    if str(out) not in sys.path:
        sys.path.insert(0, str(out))
    return importlib.import_module("fjlcm")


def lcm_jar() -> Path:
    import lcm

    root = Path(lcm.__file__).resolve().parents[1]
    for c in (root / "share" / "java" / "lcm.jar", Path(sys.prefix) / "share" / "java" / "lcm.jar"):
        if c.exists():
            return c
    raise FileNotFoundError("lcm.jar not found (pip install lcm ships it under site-packages/share/java)")


def java_types_jar() -> Path:
    """Builds (once) the jar of the generated Java types, for lcm-spy's classpath."""
    jar = cache_dir("java") / "fjlcm.jar"
    if jar.exists():
        return jar
    work = Path(tempfile.mkdtemp(prefix="fjlcm-java-"))
    try:
        subprocess.run([_tool("lcm-gen"), "-j", "--jpath", str(work / "src"), str(lcm_file())], check=True, capture_output=True)
        sources = [str(p) for p in (work / "src").rglob("*.java")]
        subprocess.run(["javac", "-nowarn", "-cp", str(lcm_jar()), "-d", str(work / "classes"), *sources], check=True,
                       capture_output=True)
        jar.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["jar", "cf", str(jar), "-C", str(work / "classes"), "."], check=True, capture_output=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return jar


def _utime(t: float) -> int:
    return int(round(t * 1e6))


def tick_messages(series: dict[str, np.ndarray], round_trip_us: np.ndarray | None = None) -> Iterator[Any]:
    """One tick_t per control period of a run's series (sim or over CAN)."""
    T = types()
    n = len(series["t"])

    def col(name: str) -> np.ndarray:
        return series[name] if name in series else np.full(n, NAN)

    meas = [col(f"drive.x{i}") for i in range(1, 6)]
    truth = [series[f"truth.{k}"] for k in ("q1", "q1_dot", "q2", "q2_dot", "i")]
    alpha = [col(f"drive.alpha{i}") for i in range(1, 5)]
    r = [col(f"drive.r{i}") for i in range(1, 6)]
    theta = [col(f"drive.theta{j}_norm") for j in (2, 4, 5)]
    v, lam, y_r, y_r_dot = col("drive.v"), col("drive.lambda"), col("drive.y_r"), col("drive.y_r_dot")
    state = col("drive.state") if "drive.state" in series else np.full(n, -1)
    for k in range(n):
        m = T.tick_t()
        m.utime, m.step, m.t = _utime(float(series["t"][k])), k, float(series["t"][k])
        m.y_r, m.y_r_dot = float(y_r[k]), float(y_r_dot[k])
        m.x_meas = [float(a[k]) for a in meas]
        m.x_true = [float(a[k]) for a in truth]
        m.v, m.lambda_aux = float(v[k]), float(lam[k])
        m.u_cmd, m.u_applied = float(series["drive.u"][k]), float(series["truth.u_applied"][k])
        m.alpha, m.r, m.theta_norm = [float(a[k]) for a in alpha], [float(a[k]) for a in r], [float(a[k]) for a in theta]
        m.drive_state = int(state[k])
        m.drive_errors = 0
        m.status = int(series["drive.status"][k])
        m.latency_us = float(round_trip_us[k]) if round_trip_us is not None else NAN
        yield m


def write_log(path: Path, scenario_name: str, scenario_toml: str, series: dict[str, np.ndarray],
              frames: list[tuple[float, int, bytes, bool]] | None = None,
              faults: list[dict[str, Any]] | None = None) -> dict[str, int]:
    """Writes a run's event log (lcm-logger format); returns the message count per channel."""
    import lcm

    T = types()
    counts = {CH_SCENARIO: 0, CH_TICK: 0, CH_CAN: 0, CH_FAULT: 0}
    log = lcm.EventLog(str(path), "w", overwrite=True)
    try:
        s = T.scenario_t()
        s.utime, s.name, s.toml = 0, scenario_name, scenario_toml
        log.write_event(0, CH_SCENARIO, s.encode())
        counts[CH_SCENARIO] += 1
        for m in tick_messages(series):
            log.write_event(m.utime, CH_TICK, m.encode())
            counts[CH_TICK] += 1
        codec = None
        for t, can_id, data, tx in frames or []:
            f = T.can_frame_t()
            f.utime, f.id, f.dlc, f.data, f.tx = _utime(t), can_id, len(data), list(data[:8].ljust(8, b"\0")), tx
            log.write_event(f.utime, CH_CAN, f.encode())
            counts[CH_CAN] += 1
            if not tx and (can_id & 0x1F) == 4:  # the drive's Heartbeat, decoded
                from . import protocol  # noqa: PLC0415

                codec = codec or protocol.Codec()
                try:
                    sig = codec.decode(can_id, data, protocol.NODE_ANY).signals
                except protocol.DecodeError:
                    continue
                h = T.heartbeat_t()
                h.utime, h.state, h.errors, h.seq_echo = f.utime, int(sig["state"]), int(sig["errors"]), int(sig["seq_echo"])
                h.frames_rejected, h.e2e_errors = int(sig["frames_rejected"]), int(sig["e2e_errors"])
                h.deadline_misses = int(sig["deadline_misses"])
                log.write_event(h.utime, CH_HEARTBEAT, h.encode())
                counts[CH_HEARTBEAT] = counts.get(CH_HEARTBEAT, 0) + 1
        for event in faults or []:
            f = T.fault_t()
            f.utime, f.t, f.fault = _utime(float(event["t"])), float(event["t"]), str(event["fault"])
            f.detail = ", ".join(f"{k}={v}" for k, v in event.items() if k not in ("t", "fault"))
            log.write_event(f.utime, CH_FAULT, f.encode())
            counts[CH_FAULT] += 1
    finally:
        log.close()
    return counts


def read_log(path: Path) -> tuple[str, str, dict[str, np.ndarray], dict[str, int]]:
    """(scenario name, scenario TOML, series, messages per channel) from an event log."""
    import lcm

    T = types()
    name, toml_text = "", ""
    ticks: list[Any] = []
    counts: dict[str, int] = {}
    for event in lcm.EventLog(str(path), "r"):
        counts[event.channel] = counts.get(event.channel, 0) + 1
        if event.channel == CH_TICK:
            ticks.append(T.tick_t.decode(event.data))
        elif event.channel == CH_SCENARIO:
            s = T.scenario_t.decode(event.data)
            name, toml_text = s.name, s.toml
    ticks.sort(key=lambda m: m.step)
    series: dict[str, np.ndarray] = {"t": np.array([m.t for m in ticks])}
    for i, key in enumerate(("q1", "q1_dot", "q2", "q2_dot", "i")):
        series[f"truth.{key}"] = np.array([m.x_true[i] for m in ticks])
    for i in range(5):
        column = np.array([m.x_meas[i] for m in ticks])
        if not np.all(np.isnan(column)):  # runs over CAN do not see the drive's own estimates
            series[f"drive.x{i + 1}"] = column
    series["truth.u_applied"] = np.array([m.u_applied for m in ticks])
    series["drive.u"] = np.array([m.u_cmd for m in ticks])
    series["drive.y_r"] = np.array([m.y_r for m in ticks])
    series["drive.status"] = np.array([m.status for m in ticks], dtype=np.int32)
    for i, j in enumerate((2, 4, 5)):
        series[f"drive.theta{j}_norm"] = np.array([m.theta_norm[i] for m in ticks])
    series["step"] = np.array([m.step for m in ticks], dtype=np.int64)
    return name, toml_text, series, counts


def gaps(steps: np.ndarray) -> int:
    """Control periods missing from a sequence of tick steps."""
    if len(steps) == 0:
        return 0
    s = np.unique(steps)
    return int(s[-1] - s[0] + 1 - len(s))


class Publisher:
    """Live LCM messages of a running loop (``--lcm URL``); monitors count losses from step gaps."""

    def __init__(self, url: str = DEFAULT_URL) -> None:
        import lcm

        self.lc = lcm.LCM(url)
        self.T = types()
        self.sent = 0

    def tick(self, k: int, t: float, y_r: float, x_true: tuple[float, ...], u_cmd: float, u_applied: float,
             theta: tuple[float, float, float], state: int, status: int) -> None:
        m = self.T.tick_t()
        m.utime, m.step, m.t, m.y_r, m.y_r_dot = _utime(t), k, t, y_r, NAN
        m.x_meas, m.x_true = [NAN] * 5, [float(v) for v in x_true]
        m.v = m.lambda_aux = NAN
        m.u_cmd, m.u_applied = float(u_cmd), float(u_applied)
        m.alpha, m.r, m.theta_norm = [NAN] * 4, [NAN] * 5, [float(v) for v in theta]
        m.drive_state, m.drive_errors, m.status, m.latency_us = state, 0, status, NAN
        self.lc.publish(CH_TICK, m.encode())
        self.sent += 1

    def frame(self, t: float, can_id: int, data: bytes, tx: bool) -> None:
        f = self.T.can_frame_t()
        f.utime, f.id, f.dlc, f.data, f.tx = _utime(t), can_id, len(data), list(data[:8].ljust(8, b"\0")), tx
        self.lc.publish(CH_CAN, f.encode())
        self.sent += 1


class Monitor:
    """Subscribes to ticks and heartbeats; keeps the latest values and counts what it lost."""

    def __init__(self, url: str = DEFAULT_URL, handler_delay_s: float = 0.0) -> None:
        import lcm

        self.lc = lcm.LCM(url)
        self.T = types()
        self.received = 0
        self.first_step: int | None = None
        self.last_step: int | None = None
        self.steps: set[int] = set()
        self.last: Any = None
        self.heartbeat: Any = None
        self.delay = handler_delay_s  # tests: a slow subscriber
        self.lc.subscribe(CH_TICK, self._on_tick)
        self.lc.subscribe(CH_HEARTBEAT, self._on_heartbeat)

    def _on_tick(self, _channel: str, data: bytes) -> None:
        m = self.T.tick_t.decode(data)
        self.received += 1
        self.steps.add(m.step)
        self.first_step = m.step if self.first_step is None else min(self.first_step, m.step)
        self.last_step = m.step if self.last_step is None else max(self.last_step, m.step)
        self.last = m
        if self.delay:
            import time  # noqa: PLC0415

            time.sleep(self.delay)

    def _on_heartbeat(self, _channel: str, data: bytes) -> None:
        self.heartbeat = self.T.heartbeat_t.decode(data)

    @property
    def lost(self) -> int:
        """Ticks missing between the first and the last one received."""
        return gaps(np.fromiter(self.steps, dtype=np.int64)) if self.steps else 0

    def spin(self, timeout_s: float) -> int:
        return self.lc.handle_timeout(int(timeout_s * 1000))

    def line(self) -> str:
        if self.last is None:
            return "waiting for FJ_TICK ..."
        m = self.last
        err = m.x_true[0] - m.y_r
        state = {0: "DISABLED", 1: "READY", 2: "ENABLED", 3: "FAULT"}.get(m.drive_state, "?")
        return (f"t {m.t:8.3f} s  error {err:+.4f} rad  u {m.u_applied:+7.3f} V  drive {state:8}  "
                f"ticks {self.received}  lost {self.lost}")
