"""The LCM types of protocol/lcm/flexjoint.lcm and the messages built from them.

* The types are generated with ``lcm-gen`` (from the ``lcm`` package) at first use into a cache
  folder keyed by the .lcm file's hash; nothing generated is committed.
* The bridge (``flexjoint.lcm.bridge``) and the live Publisher share the message builders here
  (``can_frame_message``, ``heartbeat_message``, ``DriveFaultWatch``).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from flexjoint.can import protocol
from flexjoint.can.protocol import fault_names
from flexjoint.resources import data_file, source_root

DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"
CH_TICK, CH_CAN, CH_HEARTBEAT, CH_FAULT, CH_SCENARIO = "FJ_TICK", "FJ_CAN", "FJ_HEARTBEAT", "FJ_FAULT", "FJ_SCENARIO"
CH_TICK_BUNDLE, CH_PROBE = "FJ_TICK_BUNDLE", "FJ_LOGGER_PROBE"
CH_SIGNALS_PREFIX = "FJ_SIGNALS_"
"""Decoded frames go to ``FJ_SIGNALS_<DBC message name>`` (subscribe to ``FJ_SIGNALS_.*`` for all)."""
DEFAULT_BUNDLE_TICKS = 10
"""Control periods per live message (``--lcm-bundle``); 1 sends one FJ_TICK per period, one FJ_CAN per frame."""
NAN = float("nan")


class LcmUrlError(ValueError):
    """An LCM URL that does not open (an unknown provider, a bad address)."""


class LcmMissingError(FileNotFoundError):
    """A part of LCM or of our types that is not installed (lcm-gen, lcm.jar, flexjoint.lcm)."""


@contextlib.contextmanager
def c_stderr() -> Iterator[list[str]]:
    """Captures what C code writes to file descriptor 2 meanwhile (the LCM library prints its errors
    there, e.g. ``Error: LCM provider "bogus" not found``) into the list it yields, stripped, one
    item per line, so that a command can say it in its own one line instead."""
    lines: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as capture:
        os.dup2(capture.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            capture.seek(0)
            lines += [line.strip() for line in capture.read().decode(errors="replace").splitlines() if line.strip()]


LCM_PROVIDERS = ("udpm", "mpudpm", "tcpq", "memq", "file")
"""The transports of the LCM library (``lcm_create``'s providers)."""


def check_url(url: str) -> str:
    """``url`` if it names an LCM provider (``udpm://...``, ``file://...``), else an LcmUrlError: a
    check a command can make before it starts anything (a guest, a run) without opening the URL."""
    provider, sep, _ = url.partition("://")
    if not sep or provider not in LCM_PROVIDERS:
        raise LcmUrlError(f"LCM URL {url}: must be PROVIDER://... with PROVIDER one of {', '.join(LCM_PROVIDERS)}")
    return url


def open_lcm(url: str) -> Any:
    """``lcm.LCM(url)``, or an LcmUrlError with the library's own reason in one line."""
    import lcm

    with c_stderr() as said:
        try:
            return lcm.LCM(url)
        except (RuntimeError, OSError, ValueError) as err:
            failed: Exception = err
    reason = "; ".join(line.removeprefix("Error: ") for line in said) or str(failed)
    raise LcmUrlError(f"LCM URL {url} does not open: {reason}") from None


def lcm_file() -> Path:
    for c in data_file("flexjoint.lcm", "protocol/lcm/flexjoint.lcm"):
        if c.is_file():
            return c
    raise LcmMissingError("protocol/lcm/flexjoint.lcm not found")


def _tool(name: str) -> str:
    for candidate in (Path(sys.executable).parent / name, shutil.which(name)):
        if candidate and Path(candidate).exists():
            return str(candidate)
    raise LcmMissingError(f"{name} not found: pip install lcm")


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
    raise LcmMissingError("lcm.jar not found (pip install lcm ships it under site-packages/share/java)")


def java_types_jar() -> Path:
    """Builds (once) the jar of the generated Java types, for lcm-spy's classpath."""
    jar = cache_dir("java") / "fjlcm.jar"
    if jar.exists():
        return jar
    work = Path(tempfile.mkdtemp(prefix="fjlcm-java-"))
    try:
        subprocess.run([_tool("lcm-gen"), "-j", "--jpath", str(work / "src"), str(lcm_file())], check=True, capture_output=True)
        sources = [str(p) for p in (work / "src").rglob("*.java")]
        subprocess.run(
            ["javac", "-nowarn", "-cp", str(lcm_jar()), "-d", str(work / "classes"), *sources], check=True, capture_output=True
        )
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
        f.detail = (
            f"node={node}, errors=0x{errors:04X} ({fault_names(errors)}), set={fault_names(errors & ~before)}, "
            f"cleared={fault_names(before & ~errors)}"
        )
        return f


def drive_fault_text(errors: int, t: float) -> str:
    """``first_drive_error`` of a run over CAN: the drive's latched fault bits by name, and when."""
    return f"drive fault {fault_names(errors)} (errors 0x{errors:04X}, first reported at {t:.3f} s)"


@functools.cache
def _codec() -> Any:
    """The protocol's codec (the repository's DBC), built at the first Heartbeat to decode."""
    return protocol.Codec()


def heartbeats(frames: Iterable[tuple[float, int, bytes, bool]]) -> Iterator[tuple[float, int, dict[str, float | int]]]:
    """``(t, node, signals)`` of every well-formed Heartbeat the drive sent among a run's frames (no E2E check)."""
    for t, can_id, data, tx in frames:
        if tx or (can_id & protocol.CMD_MASK) != protocol.Cmd.HEARTBEAT:
            continue
        try:
            yield (
                t,
                can_id >> protocol.NODE_SHIFT,
                _codec().decode(can_id, protocol.listened(can_id, data), protocol.NODE_ANY).signals,
            )
        except protocol.DecodeError:
            continue  # the emulator counts bad frames; a log or monitor only misses one Heartbeat
