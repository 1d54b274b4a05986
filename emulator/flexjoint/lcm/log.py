"""LCM for the whole loop: types from protocol/lcm/flexjoint.lcm, event logs, live publishing.

* The types are generated with ``lcm-gen`` (from the ``lcm`` package) at first use into a cache
  folder keyed by the .lcm file's hash; nothing generated is committed.
* A run's event log (``run.lcm``) is the lcm-logger format (``lcm.EventLog``): lcm-logplayer,
  lcm-spy (``tools/lcm-spy``) and ``flexjoint report`` read it. It is written from what the run
  recorded, so it holds every control period; ``tick_t.step`` has no gaps in a complete log.
* ``Publisher`` sends the same messages live to an LCM URL (default udpm on loopback, ttl 0) for
  ``flexjoint monitor`` and lcm-spy; a subscriber counts what it lost from gaps in ``step``. Ticks
  and frames go out bundled (``tick_bundle_t``, one message per ``bundle_ticks`` periods) unless
  asked otherwise: a 1 kHz loop with one message per tick and frame sends 4,000 to 5,000 a second,
  and LCM queues only 30 unhandled messages per subscriber, which a stall of the UML guest
  overflows (docs/lcm.md has the measurements).
* ``LiveLog`` runs the real ``lcm-logger`` binary of the ``lcm`` package on a URL (``flexjoint hil
  --lcm`` records ``live.lcm`` with it) and ``live_loss`` compares what a Publisher sent with what
  the logger recorded: lost messages are counted, never silent.
* The bridge (``flexjoint.lcm.bridge``) and the Publisher share the message builders here
  (``can_frame_message``, ``heartbeat_message``, ``DriveFaultWatch``).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from flexjoint.resources import data_file, source_root

DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"
CH_TICK, CH_CAN, CH_HEARTBEAT, CH_FAULT, CH_SCENARIO = "FJ_TICK", "FJ_CAN", "FJ_HEARTBEAT", "FJ_FAULT", "FJ_SCENARIO"
CH_TICK_BUNDLE, CH_PROBE = "FJ_TICK_BUNDLE", "FJ_LOGGER_PROBE"
CH_SIGNALS_PREFIX = "FJ_SIGNALS_"
"""Decoded frames go to ``FJ_SIGNALS_<DBC message name>`` (subscribe to ``FJ_SIGNALS_.*`` for all)."""
DEFAULT_BUNDLE_TICKS = 10
"""Control periods per live message (``--lcm-bundle``); 1 sends one FJ_TICK per period, one FJ_CAN per frame."""
HEARTBEAT_CMD = 4  # protocol.Cmd.HEARTBEAT, without importing cantools where no frame is decoded
NAN = float("nan")


def lcm_file() -> Path:
    for c in data_file("flexjoint.lcm", "protocol/lcm/flexjoint.lcm"):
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
    root = source_root()
    base = root / "build" if root is not None else Path(tempfile.gettempdir())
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


def utime_of(t: float) -> int:
    """Seconds to LCM's integer microseconds."""
    return round(t * 1e6)


def can_frame_message(utime: int, can_id: int, data: bytes, tx: bool) -> Any:
    """A ``can_frame_t`` (data zero padded or cut to 8 bytes, ``dlc`` the real length)."""
    f = types().can_frame_t()
    f.utime, f.id, f.dlc, f.data, f.tx = utime, can_id, len(data), list(data[:8].ljust(8, b"\0")), tx
    return f


def heartbeat_message(utime: int, signals: dict[str, float | int]) -> Any:
    """A ``heartbeat_t`` of a decoded Heartbeat frame's signals."""
    h = types().heartbeat_t()
    h.utime, h.state, h.errors, h.seq_echo = utime, int(signals["state"]), int(signals["errors"]), int(signals["seq_echo"])
    h.frames_rejected, h.e2e_errors = int(signals["frames_rejected"]), int(signals["e2e_errors"])
    h.deadline_misses = int(signals["deadline_misses"])
    return h


def fault_names(bits: int) -> str:
    """The drive's fault bits by name (``protocol.FAULT_BITS``), e.g. ``"SENSOR_TIMEOUT|SYNC_TIMEOUT"``."""
    from flexjoint.can.protocol import FAULT_BITS  # noqa: PLC0415

    names = [name for name, bit in FAULT_BITS.items() if bits & bit]
    unknown = bits & ~sum(FAULT_BITS.values())
    if unknown:
        names.append(f"0x{unknown:04X}")
    return "|".join(names) if names else "none"


class DriveFaultWatch:
    """Turns the drive's Heartbeat ``errors`` (latched fault bits) into ``fault_t`` events on change."""

    def __init__(self) -> None:
        self.errors: dict[int, int] = {}  # by node; a node is fault-free until a Heartbeat says otherwise

    def update(self, utime: int, node: int, errors: int) -> Any | None:
        """The ``fault_t`` for a change of ``node``'s bits, or None when they did not change."""
        before = self.errors.get(node, 0)
        self.errors[node] = errors
        if errors == before:
            return None
        f = types().fault_t()
        f.utime, f.t = utime, utime * 1e-6
        f.fault = "drive_fault" if errors else "drive_fault_cleared"
        f.detail = (f"node={node}, errors=0x{errors:04X} ({fault_names(errors)}), set={fault_names(errors & ~before)}, "
                    f"cleared={fault_names(before & ~errors)}")
        return f


def drive_fault_text(errors: int, t: float) -> str:
    """``first_drive_error`` of a run over CAN: the drive's latched fault bits by name, and when."""
    return f"drive fault {fault_names(errors)} (errors 0x{errors:04X}, first reported at {t:.3f} s)"


def first_heartbeat_fault(path: Path) -> tuple[int, float] | None:
    """``(errors, t)`` of the first Heartbeat in an event log that reports fault bits, or None."""
    import lcm

    T = types()
    for event in lcm.EventLog(str(path), "r"):
        if event.channel == CH_HEARTBEAT:
            hb = T.heartbeat_t.decode(event.data)
            if hb.errors:
                return int(hb.errors) & 0xFFFF, hb.utime * 1e-6
    return None


@functools.cache
def _codec() -> Any:
    """The protocol's codec (the repository's DBC), built at the first Heartbeat to decode."""
    from flexjoint.can import protocol  # noqa: PLC0415

    return protocol.Codec()


def heartbeats(frames: Iterable[tuple[float, int, bytes, bool]]) -> Iterator[tuple[float, int, dict[str, float | int]]]:
    """``(t, node, signals)`` of every well-formed Heartbeat the drive sent among a run's frames (no E2E check)."""
    from flexjoint.can import protocol  # noqa: PLC0415

    for t, can_id, data, tx in frames:
        if tx or (can_id & protocol.CMD_MASK) != HEARTBEAT_CMD:
            continue
        try:
            yield t, can_id >> protocol.NODE_SHIFT, _codec().decode(can_id, data, protocol.NODE_ANY).signals
        except protocol.DecodeError:
            continue  # the emulator counts bad frames; a log or monitor only misses one Heartbeat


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
        m.utime, m.step, m.t = utime_of(float(series["t"][k])), k, float(series["t"][k])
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
        for t, can_id, data, tx in frames or []:
            f = can_frame_message(utime_of(t), can_id, data, tx)
            log.write_event(f.utime, CH_CAN, f.encode())
            counts[CH_CAN] += 1
        watch = DriveFaultWatch()
        for t, node, sig in heartbeats(frames or []):
            h = heartbeat_message(utime_of(t), sig)
            log.write_event(h.utime, CH_HEARTBEAT, h.encode())
            counts[CH_HEARTBEAT] = counts.get(CH_HEARTBEAT, 0) + 1
            change = watch.update(h.utime, node, h.errors)
            if change is not None:
                log.write_event(change.utime, CH_FAULT, change.encode())
                counts[CH_FAULT] += 1
        for event in faults or []:
            f = T.fault_t()
            f.utime, f.t, f.fault = utime_of(float(event["t"])), float(event["t"]), str(event["fault"])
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
        ticks += logged_ticks(event.channel, event.data)
        if event.channel == CH_SCENARIO:
            s = T.scenario_t.decode(event.data)
            name, toml_text = s.name, s.toml
    ticks = sorted({m.step: m for m in ticks}.values(), key=lambda m: m.step)  # a tick logged twice counts once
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
    """Live LCM messages of a running loop (``--lcm URL``); monitors count losses from step gaps.

    With ``bundle_ticks`` N > 1 (default 10) the ticks and CAN frames of N control periods go out as
    one ``tick_bundle_t`` on FJ_TICK_BUNDLE (and what is left at :meth:`close`); with N = 1 each tick
    is a ``tick_t`` on FJ_TICK and each frame a ``can_frame_t`` on FJ_CAN. The drive's Heartbeats go
    out at once, decoded, on FJ_HEARTBEAT, with a ``fault_t`` on FJ_FAULT when its latched fault bits
    change; ``tick_t.drive_errors`` carries the latest bits. ``sent`` counts the messages published,
    ``sent_by_channel`` per channel, ``ticks_sent`` the ticks in them. ``lc``: an ``lcm.LCM`` to
    publish on instead of one of ``url`` (``memq://`` delivers only within one instance).
    """

    def __init__(self, url: str = DEFAULT_URL, bundle_ticks: int = DEFAULT_BUNDLE_TICKS, lc: Any = None) -> None:
        import lcm

        if bundle_ticks < 1:
            raise ValueError(f"ticks per bundle must be at least 1 (got {bundle_ticks})")
        self.url = url
        self.lc = lc if lc is not None else lcm.LCM(url)
        self.T = types()
        self.bundle_ticks = bundle_ticks
        self.sent_by_channel: dict[str, int] = {}
        self.ticks_sent = 0
        self.drive_errors = 0
        self._ticks: list[Any] = []
        self._frames: list[Any] = []
        self._last_utime = 0
        self._faults = DriveFaultWatch()

    @property
    def sent(self) -> int:
        return sum(self.sent_by_channel.values())

    def _publish(self, channel: str, message: Any) -> None:
        self.lc.publish(channel, message.encode())
        self.sent_by_channel[channel] = self.sent_by_channel.get(channel, 0) + 1

    def scenario(self, name: str, toml_text: str) -> None:
        """The run's resolved scenario on FJ_SCENARIO, so that a live log alone can be scored."""
        s = self.T.scenario_t()
        s.utime, s.name, s.toml = self._last_utime, name, toml_text
        self._publish(CH_SCENARIO, s)

    def tick(self, k: int, t: float, y_r: float, x_true: tuple[float, ...], u_cmd: float, u_applied: float,
             theta: tuple[float, float, float], state: int, status: int) -> None:
        m = self.T.tick_t()
        m.utime, m.step, m.t, m.y_r, m.y_r_dot = utime_of(t), k, t, y_r, NAN
        m.x_meas, m.x_true = [NAN] * 5, [float(v) for v in x_true]
        m.v = m.lambda_aux = NAN
        m.u_cmd, m.u_applied = float(u_cmd), float(u_applied)
        m.alpha, m.r, m.theta_norm = [NAN] * 4, [NAN] * 5, [float(v) for v in theta]
        m.drive_state, m.drive_errors, m.status, m.latency_us = state, self.drive_errors, status, NAN
        self._last_utime = m.utime
        self.ticks_sent += 1
        if self.bundle_ticks == 1:
            self._publish(CH_TICK, m)
            return
        self._ticks.append(m)
        if len(self._ticks) >= self.bundle_ticks:
            self._flush()

    def frame(self, t: float, can_id: int, data: bytes, tx: bool) -> None:
        f = can_frame_message(utime_of(t), can_id, data, tx)
        if self.bundle_ticks == 1:
            self._publish(CH_CAN, f)
        else:
            self._frames.append(f)
            if len(self._frames) >= 256:  # many frames and no tick (start-up): keep messages small
                self._flush()
        if tx or (can_id & 0x1F) != HEARTBEAT_CMD:  # the common case, before anything is decoded
            return
        for _, node, signals in heartbeats([(t, can_id, data, tx)]):
            h = heartbeat_message(f.utime, signals)
            self.drive_errors = h.errors
            self._publish(CH_HEARTBEAT, h)
            change = self._faults.update(f.utime, node, h.errors)
            if change is not None:
                self._publish(CH_FAULT, change)

    def _flush(self) -> None:
        if not self._ticks and not self._frames:
            return
        b = self.T.tick_bundle_t()
        b.utime = max([self._last_utime] + [f.utime for f in self._frames[-1:]])
        b.n_ticks, b.ticks, b.n_frames, b.frames = len(self._ticks), self._ticks, len(self._frames), self._frames
        self._ticks, self._frames = [], []
        self._publish(CH_TICK_BUNDLE, b)

    def close(self) -> None:
        """Sends the ticks and frames still waiting for their bundle."""
        self._flush()


def logger_binary() -> Path:
    """The real ``lcm-logger`` of the ``lcm`` package (its ``bin/``), not the pip wrapper script:
    a signal to the wrapper would leave the logger itself running."""
    import lcm

    exe = Path(getattr(lcm, "LCM_BIN_DIR", Path(lcm.__file__).parent / ".." / "bin")).resolve() / "lcm-logger"
    if not exe.is_file():
        raise FileNotFoundError(f"lcm-logger not found at {exe} (pip install lcm ships it)")
    return exe


def logged_ticks(channel: str, data: bytes) -> list[Any]:
    """The ``tick_t`` messages of one event: a tick (FJ_TICK), a bundle's ticks, or none."""
    T = types()
    if channel == CH_TICK:
        return [T.tick_t.decode(data)]
    if channel == CH_TICK_BUNDLE:
        return list(T.tick_bundle_t.decode(data).ticks)
    return []


def census(path: Path) -> tuple[dict[str, int], np.ndarray]:
    """(events per channel, tick steps in file order, bundles unpacked) of an event log."""
    import lcm

    counts: dict[str, int] = {}
    steps: list[int] = []
    for event in lcm.EventLog(str(path), "r"):
        counts[event.channel] = counts.get(event.channel, 0) + 1
        steps += [m.step for m in logged_ticks(event.channel, event.data)]
    return counts, np.array(steps, dtype=np.int64)


class LoggerError(RuntimeError):
    """lcm-logger did not start, did not record, or did not stop."""


@dataclass
class LiveLog:
    """``lcm-logger`` recording ``url`` into ``path``: :meth:`start`, :meth:`wait_recording`, :meth:`stop`.

    The logger runs in its own session, so a Ctrl-C at the terminal does not cut its log short: the
    run stops it itself (SIGINT, which makes lcm-logger close its file cleanly) once the file has
    stopped growing, i.e. everything still queued has been written.
    """

    url: str
    path: Path
    flush_ms: int = 50
    process: subprocess.Popen[bytes] | None = field(default=None, init=False)
    problem: str = field(default="", init=False)  # how the logger ended, when not cleanly

    @property
    def output(self) -> Path:
        return self.path.with_suffix(".logger.txt")

    def start(self) -> None:
        with self.output.open("wb") as out:
            self.process = subprocess.Popen(
                [str(logger_binary()), "--quiet", "--force", f"--flush-interval={self.flush_ms}", "--lcm-url", self.url,
                 str(self.path)], stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True)

    def _channels(self) -> dict[str, int]:
        try:
            return census(self.path)[0]
        except (OSError, ValueError):  # not created or not flushed yet
            return {}

    def wait_recording(self, lc: Any, timeout_s: float = 10.0) -> None:
        """Publishes probes (FJ_LOGGER_PROBE) on ``lc`` until the log holds one: from then on the logger
        records what is published (the probes are not part of the run and not counted as its messages)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if self.process is not None and self.process.poll() is not None:
                raise LoggerError(f"lcm-logger exited ({self.process.returncode}): {self.output.read_text().strip()}")
            lc.publish(CH_PROBE, b"probe")
            time.sleep(2 * self.flush_ms / 1000)
            if self._channels().get(CH_PROBE):
                return
        raise LoggerError(f"lcm-logger recorded nothing from {self.url} within {timeout_s:g} s "
                          "(udpm needs multicast on loopback: flexjoint vcan-run sets it up)")

    def stop(self, quiet_s: float = 0.3, timeout_s: float = 10.0) -> None:
        """Waits until the log has not grown for ``quiet_s`` (at most ``timeout_s``), then SIGINT.
        A logger that exited by itself or had to be killed is noted in :attr:`problem`."""
        if self.process is None:
            return
        end = time.monotonic() + timeout_s
        size, still_since = -1, time.monotonic()
        while time.monotonic() < end and self.process.poll() is None:
            now_size = self.path.stat().st_size if self.path.exists() else 0
            if now_size != size:
                size, still_since = now_size, time.monotonic()
            elif time.monotonic() - still_since >= quiet_s:
                break
            time.sleep(self.flush_ms / 1000)
        if self.process.poll() is not None:
            self.problem = f"lcm-logger exited by itself ({self.process.returncode}): {self.output.read_text().strip()}"
        else:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
                self.problem = "lcm-logger did not stop on SIGINT within 5 s (killed; its log may be cut short)"
        self.process = None


def live_loss(publisher: Publisher, live: LiveLog) -> dict[str, object]:
    """What a Publisher sent against what the logger recorded (``summary.json`` ``lcm_live``).

    ``lost`` is over the Publisher's own channels, never netted across them; messages of other
    publishers on the same URL are counted apart (``foreign``); the logger's probes are neither.
    """
    logged, steps = census(live.path)
    by_channel = {ch: {"published": n, "logged": logged.get(ch, 0)} for ch, n in publisher.sent_by_channel.items()}
    own_logged = sum(v["logged"] for v in by_channel.values())
    return {
        "url": publisher.url,
        "log": live.path.name,
        "logger_problem": live.problem or None,
        "ticks_per_message": publisher.bundle_ticks,
        "published": publisher.sent,
        "logged": own_logged,
        "lost": sum(max(v["published"] - v["logged"], 0) for v in by_channel.values()),
        "foreign": sum(n for ch, n in logged.items() if ch not in by_channel and ch != CH_PROBE),
        "ticks_published": publisher.ticks_sent,
        "ticks_logged": len(steps),
        "tick_gaps": gaps(steps),
        "by_channel": by_channel,
    }


class Monitor:
    """Subscribes to ticks (single or bundled) and heartbeats; keeps the latest values and counts what it lost."""

    def __init__(self, url: str = DEFAULT_URL, handler_delay_s: float = 0.0, lc: Any = None) -> None:
        import lcm

        self.lc = lc if lc is not None else lcm.LCM(url)
        self.T = types()
        self.received = 0
        self.first_step: int | None = None
        self.last_step: int | None = None
        self.steps: set[int] = set()
        self.last: Any = None
        self.heartbeat: Any = None
        self.delay = handler_delay_s  # tests: a slow subscriber
        self.lc.subscribe(CH_TICK, self._on_tick)
        self.lc.subscribe(CH_TICK_BUNDLE, self._on_tick)
        self.lc.subscribe(CH_HEARTBEAT, self._on_heartbeat)

    def _on_tick(self, channel: str, data: bytes) -> None:
        for m in logged_ticks(channel, data):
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
