"""Frames of a CAN log through the DBC and the protocol's checks (``flexjoint decode``).

Any log python-can reads (``can.LogReader``: candump ``-L`` ``.log``, Vector ``.asc``, ``.blf``, ...)
or candump ``-L`` lines from a stream. Each frame goes through the receive pipeline of the drive, the
emulator and the bridge (``protocol.Receiver``, one per node, E2E state per ID), so it comes out
with its E2E status (CRC, alive-counter sequence per message: ``INITIAL``, ``OK``,
``OK_SOME_LOST``, ``REPEATED``, ``WRONG_SEQUENCE``, ``WRONG_CRC``) and, when refused, the reason
(``protocol.ErrorCode``); its signals are those the DBC gives even for a frame that failed its E2E
check (marked rejected), as ``cantools decode`` would show them. A frame of no flexjoint message
(an extended or remote frame, node 0, an unknown command) is ``UNKNOWN``, not an error.

With the key (``--key FILE``), :class:`Authenticator` also checks every secured frame's MAC and
freshness as the drive and the host do (docs/authentication.md): per node and direction a
``secoc.Receiver`` that arms each ResyncRequest's nonce seen in the log and syncs on its answer, so
each frame comes out with its authentication status (``OK``, ``BAD_MAC``, ``STALE``,
``NOT_SYNCED``, ``BAD_CHALLENGE``); without the key it is ``NOT_CHECKED``.

A line that is not a frame raises :class:`LogLineError` (where, and why) from the candump reader,
which then goes on with the next line; the other formats' readers cannot resume, so reading them
stops there (:class:`LogStopped`).
"""

from __future__ import annotations

import io
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import IO, Any, TextIO, cast

from flexjoint.can import protocol as proto
from flexjoint.can import secoc
from flexjoint.can.auth import WINDOW
from flexjoint.can.client import DEFAULT_MAX_DELTA

UNKNOWN = "UNKNOWN"
"""The status of a frame of no flexjoint message (its ID is not one of ours)."""
NOT_CHECKED = "NOT_CHECKED"
"""The status of a frame of ours whose E2E was not checked (a DLC other than 8)."""
_NOT_OURS = (proto.ErrorCode.ID, proto.ErrorCode.NODE, proto.ErrorCode.CMD)


class LogError(ValueError):
    """A log that cannot be read at all (missing, an unknown format)."""


class LogLineError(ValueError):
    """One line (or, in a binary log, one object) that is not a frame; reading may go on."""

    def __init__(self, where: str, line: int, reason: str, unit: str = "line") -> None:
        super().__init__(f"{where} {unit} {line}: {reason}")
        self.line = line


class LogStopped(LogLineError):
    """A reader that failed mid-log and cannot go on."""


@dataclass(frozen=True)
class LoggedFrame:
    """One frame read from a log, with its line (text logs) or its number in the log (binary)."""

    line: int
    timestamp: float
    can_id: int
    data: bytes
    extended: bool = False
    remote: bool = False  # a remote or error frame


@dataclass(frozen=True)
class DecodedFrame:
    """A logged frame through the checks: ``status`` is the E2E status's name (or ``UNKNOWN``,
    ``NOT_CHECKED``), ``result`` the protocol's verdict (``OK`` or why it was rejected)."""

    frame: LoggedFrame
    message: str | None
    node: int | None
    status: str
    result: str
    detail: str = ""
    signals: dict[str, float | int] = field(default_factory=dict)
    auth: str = NOT_CHECKED
    """The authentication status (``secoc.Status`` names) with the key, else ``NOT_CHECKED``."""

    def as_dict(self) -> dict[str, object]:
        f = self.frame
        return {
            "line": f.line,
            "timestamp": f.timestamp,
            "can_id": f.can_id,
            "extended": f.extended,
            "remote": f.remote,
            "data": f.data.hex().upper(),
            "message": self.message,
            "node": self.node,
            "e2e": self.status,
            "auth": self.auth,
            "result": self.result,
            "detail": self.detail,
            "signals": self.signals,
        }

    def text(self) -> str:
        f = self.frame
        ident = f"{f.can_id:08X}" if f.extended else f"{f.can_id:03X}"
        where = f"{self.message} {self.node}" if self.message else "-"
        head = f"{f.line:6d}  ({f.timestamp:017.6f})  {ident}  {where:<16} {self.status:<14}"
        if self.auth != NOT_CHECKED:
            head = f"{head} auth {self.auth:<13}"
        if self.message is None:
            return f"{head} {f.data.hex().upper()}" + (" (remote/error)" if f.remote else "")
        verdict = {"OK": "", "E2E": "rejected"}.get(self.result, f"rejected {self.result}: {self.detail}")
        signals = " ".join(f"{k}={_value(v)}" for k, v in self.signals.items())
        return f"{head} {verdict}{'  ' if verdict and signals else ''}{signals}".rstrip()


def _value(v: float | int) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


class Authenticator:
    """The MACs and freshness of a log's secured frames under ``key``, checked in log order as the
    receivers on the bus check them: per node, one ``secoc.Receiver`` for the host's frames (the
    drive's receiver) and one for the drive's (the host's); each ResyncRequest arms its nonce, as
    its sender's receiver did, and the Resync that answers it syncs. A frame a receiver on the bus
    lost, this one still sees: its verdicts are those of a receiver that lost nothing."""

    def __init__(self, key: bytes) -> None:
        self.key = bytes(key)
        self._rx: dict[tuple[int, bool], secoc.Receiver] = {}

    def _receiver(self, node: int, from_drive: bool) -> secoc.Receiver:
        got = self._rx.get((node, from_drive))
        if got is None:
            got = self._rx[(node, from_drive)] = secoc.Receiver(self.key, WINDOW)
        return got

    def check(self, frame: LoggedFrame, from_drive: bool) -> str:
        """The frame's authentication status: a secured frame's verdict, a Resync's, a ResyncRequest's
        MAC (``OK`` arms its nonce), and ``NOT_CHECKED`` for a frame that carries no trailer."""
        node, cmd = proto.split_id(frame.can_id)
        if frame.extended or frame.remote or len(frame.data) != proto.FD_LENGTH:
            return NOT_CHECKED
        payload, trailer = frame.data[: proto.DLC], frame.data[proto.DLC :]
        if cmd in (proto.CMD_HOST_RESYNC_REQUEST, proto.CMD_DRIVE_RESYNC_REQUEST):
            if int.from_bytes(trailer, "big") != secoc.mac(self.key, frame.can_id, payload, 0):  # FV 0, MAC over F = 0
                return secoc.Status.BAD_MAC.name
            # its sender's receiver armed this nonce: the other side's answer is checked against it
            nonce = int.from_bytes(payload[:4], "little")
            self._receiver(node, cmd == proto.CMD_HOST_RESYNC_REQUEST).challenge(nonce, frame.can_id)
            return secoc.Status.OK.name
        if cmd in (proto.CMD_DRIVE_RESYNC, proto.CMD_HOST_RESYNC):
            return self._receiver(node, cmd == proto.CMD_DRIVE_RESYNC).resync(frame.can_id, payload, trailer).name
        if not proto.secured(cmd):
            return NOT_CHECKED
        return self._receiver(node, from_drive).verify(frame.can_id, payload, trailer).name


class Decoder:
    """Checks frames in log order: one ``protocol.Receiver`` per node (E2E state per ID), as the bridge."""

    def __init__(self, codec: proto.Codec | None = None, max_delta: int = DEFAULT_MAX_DELTA, key: bytes | None = None) -> None:
        self.codec = codec if codec is not None else proto.Codec()
        self.max_delta = max_delta
        self.auth = Authenticator(key) if key is not None else None
        """With the key: every secured frame's MAC and freshness checked (``DecodedFrame.auth``)."""
        self.auth_statuses: Counter[str] = Counter()
        """With the key: frames by authentication status."""
        self._from_drive = self.codec.from_drive()
        self._receivers = proto.BusReceivers(max_delta, self.codec)
        self.statuses: Counter[str] = Counter()
        """Frames by status (``E2EStatus`` names, ``UNKNOWN``, ``NOT_CHECKED``)."""
        self.rejected: Counter[str] = Counter()
        """Frames of ours that were rejected, by ``ErrorCode`` name."""

    def decode(self, frame: LoggedFrame) -> DecodedFrame:
        out = self._decode(frame)
        if self.auth is not None and out.message is not None:
            cmd = frame.can_id & proto.CMD_MASK
            out = replace(out, auth=self.auth.check(frame, self._from_drive.get(cmd, False)))
            self.auth_statuses[out.auth] += 1
        return out

    def _decode(self, frame: LoggedFrame) -> DecodedFrame:
        resync = _resync_frame(self.codec, frame)
        if resync is not None:
            self.statuses[resync.status] += 1
            return resync
        payload = proto.listened(frame.can_id, frame.data) if not frame.extended else frame.data
        got = self._receivers(frame.can_id).receive(frame.can_id, payload, extended=frame.extended, remote=frame.remote)
        if got.result in _NOT_OURS:
            out = DecodedFrame(frame, None, None, UNKNOWN, got.result.name, got.detail)
        else:
            node, cmd = proto.split_id(frame.can_id)
            status = NOT_CHECKED if got.result == proto.ErrorCode.DLC else got.status.name
            detail = got.detail.partition(": ")[2] or got.detail
            signals = got.frame.signals if got.frame is not None else self._fields(frame)
            out = DecodedFrame(frame, self.codec.name(cmd), node, status, got.result.name, detail, {**signals, **_trailer(frame)})
            if got.result != proto.ErrorCode.OK:
                self.rejected[got.result.name] += 1
        self.statuses[out.status] += 1
        return out

    def _fields(self, frame: LoggedFrame) -> dict[str, float | int]:
        """The signals of a rejected frame where its fields decode (without the E2E check)."""
        try:
            return self.codec.decode(frame.can_id, proto.listened(frame.can_id, frame.data), proto.NODE_ANY).signals
        except proto.DecodeError:
            return {}

    def summary(self) -> dict[str, object]:
        return {
            "frames": sum(self.statuses.values()),
            "e2e": dict(sorted(self.statuses.items())),
            "rejected": dict(sorted(self.rejected.items())),
            **({"auth": dict(sorted(self.auth_statuses.items()))} if self.auth is not None else {}),
        }

    def summary_line(self, corrupt: int) -> str:
        s = self.summary()
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(self.statuses.items())) or "none"
        rejected = ", ".join(f"{k} {v}" for k, v in sorted(self.rejected.items())) or "none"
        auth = ""
        if self.auth is not None:
            auth = "; auth: " + (", ".join(f"{k} {v}" for k, v in sorted(self.auth_statuses.items())) or "none")
        return f"frames {s['frames']}: {statuses}; rejected: {rejected}{auth}; corrupt lines {corrupt}"


def _trailer(frame: LoggedFrame) -> dict[str, float | int]:
    """A secured frame's SecOC trailer as signals (``secoc_fv``, ``secoc_mac``: shown, not verified:
    a log's reader has no key); nothing for another frame."""
    if frame.extended or len(frame.data) != proto.FD_LENGTH:
        return {}
    word = int.from_bytes(frame.data[proto.DLC :], "big")
    return {"secoc_fv": word >> 28, "secoc_mac": word & 0x0FFFFFFF}


def _resync_frame(codec: proto.Codec, frame: LoggedFrame) -> DecodedFrame | None:
    """A frame of the authenticated resync (HostResyncRequest, DriveResync, ...): its two words and
    trailer by the DBC's names, ``NOT_CHECKED`` (no E2E header; the MAC needs the key); None for
    another frame."""
    node, cmd = proto.split_id(frame.can_id)
    if frame.extended or frame.remote or not 1 <= node <= proto.NODE_MAX or cmd not in proto.RESYNC_CMDS:
        return None
    name = codec.db.get_message_by_frame_id(proto.can_id(proto.NODE_DEFAULT, cmd)).name
    if len(frame.data) != proto.FD_LENGTH:
        return DecodedFrame(frame, name, node, NOT_CHECKED, proto.ErrorCode.DLC.name, f"{len(frame.data)} bytes, not 12")
    msg = codec.db.get_message_by_name(name)
    words = [s.name.removeprefix(f"{name}_") for s in sorted(msg.signals, key=lambda s: s.start) if s.length == 32]
    values = {w: int.from_bytes(frame.data[4 * i : 4 * i + 4], "little") for i, w in enumerate(words)}
    return DecodedFrame(frame, name, node, NOT_CHECKED, proto.ErrorCode.OK.name, "", {**values, **_trailer(frame)})


def _frame_of(msg: Any, line: int) -> LoggedFrame:
    return LoggedFrame(
        line,
        float(msg.timestamp),
        int(msg.arbitration_id),
        bytes(msg.data or b""),
        bool(msg.is_extended_id),
        bool(msg.is_remote_frame) or bool(msg.is_error_frame),
    )


def candump_frames(lines: Iterable[str], where: str) -> Iterator[LoggedFrame | LogLineError]:
    """The frames of candump ``-L`` lines (python-can's reader, one line at a time), and a
    :class:`LogLineError` in place of each line that is not one."""
    import can

    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            msg = next(iter(can.io.CanutilsLogReader(io.StringIO(line))))
        except (ValueError, IndexError, StopIteration) as err:
            yield LogLineError(where, number, f"not a candump -L frame ({line.strip()[:60]!r}: {err or 'empty'})")
            continue
        yield _frame_of(msg, number)  # CAN FD too: the secured frames are (docs/authentication.md)


class _CountedLines:
    """A text file whose lines are counted as a reader takes them (for the line of an error)."""

    def __init__(self, f: IO[str]) -> None:
        self.f = f
        self.count = 0

    def __iter__(self) -> _CountedLines:
        return self

    def __next__(self) -> str:
        line = next(self.f)
        self.count += 1
        return line

    def read(self, size: int = -1) -> str:
        return self.f.read(size)

    def readline(self) -> str:
        self.count += 1
        return self.f.readline()

    def close(self) -> None:
        self.f.close()


def log_frames(path: str, stdin: IO[str] | None = None) -> Iterator[LoggedFrame | LogLineError]:
    """The frames of the log ``path`` (``-``: candump ``-L`` lines from ``stdin``), in order; a
    :class:`LogLineError` for each line that is not a frame (candump logs: reading goes on), a
    :class:`LogStopped` where another reader failed (the last item). Raises :class:`LogError` if the
    log cannot be opened."""
    import can

    if path == "-":
        yield from candump_frames(stdin if stdin is not None else io.StringIO(""), "stdin")
        return
    p = Path(path)
    if not p.is_file():
        raise LogError(f"{path}: no such file")
    suffix = p.suffix.lower()
    if suffix == ".log":
        with open(p, encoding="utf-8", errors="replace") as f:
            yield from candump_frames(f, path)
        return
    counted: _CountedLines | None = None
    try:
        if suffix in (".asc",):
            counted = _CountedLines(open(p, encoding="utf-8", errors="replace"))
            reader: Any = can.io.ASCReader(cast(TextIO, counted))
        else:
            reader = can.LogReader(p)
    except ValueError as err:  # an unknown suffix; a header python-can does not read
        raise LogError(f"{path}: {err} (.log is candump -L, .asc, .blf and python-can's others)") from None
    except OSError as err:
        raise LogError(f"{path}: {err.strerror or err}") from None
    number = 0
    try:
        for msg in reader:
            number += 1
            yield _frame_of(msg, counted.count if counted is not None else number)
    except Exception as err:  # python-can's readers raise anything on a damaged file
        reason = f"unreadable, reading stopped: {type(err).__name__}: {err}"
        if counted is not None:
            yield LogStopped(path, counted.count, reason)
        else:
            yield LogStopped(path, number + 1, reason, unit="frame")
    finally:
        reader.stop()
