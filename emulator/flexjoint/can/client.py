"""A host's side of one drive on a bus: state requests, the parameter service, the reference, the
Heartbeat, exactly as the protocol says (protocol/README.md).

``DriveClient`` is what the emulator (``runs/emulator.py``, a subclass that adds the plant) and
``flexjoint drive`` share: one frame built in :meth:`DriveClient.encode` (the alive counter and CRC,
and with a key the SecOC trailer of ``can/auth.py``), sent through a ``link.Link``, each received
frame verified (with a key), checked by the protocol's receive pipeline (``protocol.Receiver``) and
the drive's Heartbeat kept; :meth:`DriveClient.establish` sets up both directions' freshness. The hooks ``_frames_of``, ``_on_received``, ``_on_rejected`` and ``handle`` let the
emulator inject faults, log and count without a second copy of any exchange.

Every exchange is bounded in time and raises :class:`DriveError` with a message naming the drive,
the request and the parameter: no answer, a refusal (the drive's ``ParamStatus`` by name), a state
other than the one asked for.
"""

from __future__ import annotations

import itertools
import math
import random
import struct
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from flexjoint import core
from flexjoint.can import auth
from flexjoint.can import protocol as proto
from flexjoint.can.link import Link, Received

RETRY_S = 0.1
"""A ParamRequest without an answer this long is sent again, on a drive that runs its own periods
(``DriveClient.lockstep`` False): a write or a read is idempotent."""
RESYNC_S = 0.1
"""A HostResyncRequest is sent again after this long without its answer (and at most this often when
the drive's frames come NOT_SYNCED or STALE), as the drive repeats its own challenge."""
RESYNC_LOST_S = 0.01
"""At most this often a HostResyncRequest when the drive's frames come NOT_SYNCED or STALE (after a
burst of frames lost in a stalled host: the drive's counter is then more than the window ahead)."""
REQUEST_BACKOFF_S = (0.1, 0.2, 0.4, 0.8)
"""A StateRequest without its Heartbeat this long is sent again (a new seq), the waits growing to the
last one and bounded by the request's timeout (``DriveClient.request``): one stray frame that shifts
the drive's E2E counter costs a retry, not the exchange."""
FLUSH_MAX_FRAMES = 4096
"""Frames read before a parameter exchange at most (a bound, should the drive babble)."""
DEFAULT_MAX_DELTA = 3
"""Largest alive-counter jump of the drive's frames still accepted (as OK_SOME_LOST)."""
REFERENCE_FIELDS: dict[str, proto.RefField] = {
    "amplitude": proto.RefField.AMPLITUDE,
    "omega": proto.RefField.OMEGA,
    "phase": proto.RefField.PHASE,
    "offset": proto.RefField.OFFSET,
    "blend_s": proto.RefField.BLEND,
}
"""The Reference frame's staged fields (its signal names) by multiplexer value; each is also the
drive parameter ``reference.<name>`` that a COMMIT writes."""


class DriveError(RuntimeError):
    """The drive did not do what the protocol asks (no answer, refused, faulted)."""


@dataclass(frozen=True)
class Heartbeat:
    """The drive's last Heartbeat (its signals, protocol/README.md)."""

    state: int
    errors: int
    seq_echo: int
    frames_rejected: int
    e2e_errors: int
    deadline_misses: int
    insecure: int = 0  # 1: a drive without a key (fj-drive --insecure)

    @classmethod
    def of(cls, frame: proto.Frame) -> Heartbeat:
        s = frame.signals
        names = ("state", "errors", "seq_echo", "frames_rejected", "e2e_errors", "deadline_misses", "insecure")
        return cls(*(int(s[k]) for k in names))

    @property
    def state_name(self) -> str:
        return state_name(self.state)


def state_name(state: int) -> str:
    """A drive state by name (``DriveState``), or its number."""
    return proto.STATE_NAMES.get(state, str(state))


def param_status(code: int) -> str:
    """A ParamResponse status by name (``ParamStatus``), or its number if the drive sent another."""
    try:
        return proto.ParamStatus(code).name
    except ValueError:
        return str(code)


def float32(value: float) -> float:
    """``value`` as the drive stores it (IEEE binary32)."""
    result: float = struct.unpack("<f", struct.pack("<f", value))[0]
    return result


class DriveClient:
    """The host's side of drive ``node`` on ``link``.

    ``lockstep``: the drive sends nothing unasked (``fj-drive --lockstep``, ``SimBus``), so each
    ParamRequest is sent once; otherwise (a drive running its periods, which sends a VoltageCmd in
    each) what waits in the socket is read first and a request is repeated every ``RETRY_S``.
    ``iface`` only names the bus in messages."""

    def __init__(
        self,
        link: Link,
        node: int,
        iface: str,
        lockstep: bool,
        max_delta: int = DEFAULT_MAX_DELTA,
        codec: proto.Codec | None = None,
        key: bytes | None = None,
    ) -> None:
        self.link = link
        self.node = node
        self.iface = iface
        self.lockstep = lockstep
        self.session = auth.Session(node, key) if key is not None else None
        """With a key: the freshness of both directions (``can/auth.py``); None: classic frames."""
        self._challenged = -math.inf  # monotonic time of our last HostResyncRequest
        self.sender = proto.Sender(node, codec)
        self.receiver = proto.Receiver(node, max_delta=max_delta, codec=self.sender.codec)
        self.drive_state = -1  # the last Heartbeat's, -1 before any
        self.drive_errors = 0
        self.seq_echo = -1
        self.heartbeat: Heartbeat | None = None
        self.silent = False  # the last receive() timed out without any frame
        self.state_request_retries = 0  # StateRequests sent again for want of an answer
        self.rejected: dict[str, int] = {}  # frames from the bus the protocol refused, by reason
        self._seq = 0

    # ---- frames ----

    def encode(self, cmd: proto.Cmd, signals: Mapping[str, Any], counter: int | None = None) -> tuple[int, bytes]:
        """The one place a frame for the drive is built: ``(can_id, data)`` with its alive counter
        (the next of this ID, ``protocol.Sender``, or ``counter``) and CRC, and with a key the SecOC
        trailer (the next freshness value: a secured CAN FD frame of 12 bytes)."""
        if counter is None:
            can_id, data = self.sender.encode(cmd, signals)
        else:
            can_id = proto.can_id(self.node, cmd)
            data = self.sender.codec.encode(cmd, {**signals, "e2e_counter": counter}, node=self.node)
        return can_id, (self.session.protect(can_id, data) if self.session is not None else data)

    def _frames_of(self, cmd: proto.Cmd, signals: Mapping[str, Any]) -> list[tuple[int, bytes]]:
        """What goes on the bus for one frame of ours (the emulator's fault injection may change it)."""
        return [self.encode(cmd, signals)]

    def send(self, cmd: proto.Cmd, signals: Mapping[str, Any], counter: int | None = None) -> list[tuple[int, bytes]]:
        """Sends one frame (``counter``: with this alive counter, as it is); returns what went on the bus."""
        frames = self._frames_of(cmd, signals) if counter is None else [self.encode(cmd, signals, counter)]
        self._transmit_all(frames)
        return frames

    def _transmit_all(self, frames: list[tuple[int, bytes]]) -> None:
        self.link.send_all(frames)

    def _has_pending(self) -> bool:
        """Frames already waiting are read before any timeout is declared (a slow host is not a
        silent drive)."""
        return self.link.pending()

    def _on_received(self, raw: Received) -> None:
        """Every frame read from the bus, before the checks (the emulator logs it)."""

    def _on_rejected(self, reason: str) -> None:
        """A frame the protocol refused: its ``ErrorCode`` name, or the E2E status for ``E2E``."""
        self.rejected[reason] = self.rejected.get(reason, 0) + 1

    def handle(self, frame: proto.Frame) -> None:
        """A frame that passed the checks: the Heartbeat's state, errors and echo are kept."""
        if frame.cmd == proto.Cmd.HEARTBEAT:
            self.keep_heartbeat(Heartbeat.of(frame))

    def keep_heartbeat(self, heartbeat: Heartbeat) -> None:
        """The drive's latest Heartbeat: its state, errors and echo."""
        self.heartbeat = heartbeat
        self.drive_state = heartbeat.state
        self.drive_errors = heartbeat.errors
        self.seq_echo = heartbeat.seq_echo

    def receive(self, timeout: float, precise: bool = True) -> proto.Frame | None:
        """One frame from the drive (decoded, E2E-checked), or None on timeout or a bad frame.
        ``precise`` False: the timeout is only a bound (a cheaper wait, ``link.py``)."""
        raw = self.link.recv(timeout) if precise else self.link.wait(timeout)
        self.silent = raw is None
        if raw is None:
            return None
        self._on_received(raw)
        data = raw.data
        if self.session is not None and not (raw.extended or raw.remote):
            accepted = self.session.accept(raw.can_id, raw.data)
            if accepted.replies:
                self._transmit_all(accepted.replies)  # HostResync: the drive's receiver syncs on it
            if accepted.verdict:
                self._on_rejected(accepted.verdict)
                if accepted.verdict in ("NOT_SYNCED", "STALE"):
                    self.resync(min_interval=RESYNC_LOST_S)
            if accepted.payload is None:
                return None
            data = accepted.payload
        got = self.receiver.receive(raw.can_id, data, extended=raw.extended, remote=raw.remote)
        if got.frame is None:
            self._on_rejected(got.status.name if got.result == proto.ErrorCode.E2E else got.result.name)
            return None
        self.handle(got.frame)
        return got.frame

    def _read_pending(self) -> None:
        """Reads (and handles) the frames waiting in the socket, up to ``FLUSH_MAX_FRAMES``."""
        for _ in range(FLUSH_MAX_FRAMES):
            if not self._has_pending():
                return
            self.receive(0.0)

    # ---- authentication ----

    def resync(self, min_interval: float = 0.0) -> bool:
        """With a key, sends a HostResyncRequest (its answer, DriveResync, syncs our receiver), at most
        once per ``min_interval`` s; True if one was sent."""
        now = time.monotonic()
        if self.session is None or now - self._challenged < min_interval:
            return False
        self._challenged = now
        self._transmit_all([self.session.challenge()])
        return True

    def establish(self, timeout: float = 2.0, alive: Callable[[], bool] | None = None) -> None:
        """With a key, sets up both directions' freshness before any other exchange: our challenge
        (HostResyncRequest) answered by the drive (DriveResync), and the drive's challenge back
        (DriveResyncRequest: sent for every HostResyncRequest it takes, at its start and every 100 ms
        while it has none) answered by us, before any data frame of ours, whose counter may have
        started again (a new session). Our challenge is repeated every ``RESYNC_S``. Raises DriveError naming what is missing after ``timeout`` (or once ``alive``
        says the drive's process ended). Without a key it does nothing."""
        session = self.session
        if session is None:
            return
        for _ in range(FLUSH_MAX_FRAMES):  # from before this session (challenges the drive has replaced since)
            if not self._has_pending() or self.link.recv(0.0) is None:
                break
        end = time.monotonic() + timeout
        answered = session.answered
        while not (session.synced and session.answered > answered):
            if time.monotonic() >= end or (alive is not None and not alive()):
                missing = [
                    *([] if session.synced else ["no DriveResync answered our HostResyncRequest"]),
                    *([] if session.answered > answered else ["no DriveResyncRequest came to answer"]),
                ]
                raise DriveError(
                    f"drive node {self.node} did not set up authentication within {timeout:g} s: {'; '.join(missing)} "
                    f"(refused: {session.counts or 'none'}; does it have the same key? is a drive running on {self.iface}?)"
                )
            self.resync(min_interval=RESYNC_S)  # each one also makes the drive challenge us back
            self.receive(0.02)
        # Our answer may have met a challenge the drive had replaced since (it repeats its own every
        # 100 ms): a ping, repeated with back-off until its Heartbeat verifies, shows that the drive
        # takes our frames (should it refuse one, it challenges us again and receive() answers).
        try:
            self.ping(max(end - time.monotonic(), 1.0))
        except DriveError:
            raise DriveError(
                f"drive node {self.node} did not take our frames after the resync within {timeout:g} s "
                f"(challenges answered: {session.answered}; does it have the same key?)"
            ) from None

    # ---- the state machine, through the protocol ----

    def await_heartbeat(self, timeout: float, alive: Callable[[], bool] | None = None) -> bool:
        """Waits up to ``timeout`` for the drive's first Heartbeat (it announces itself at start);
        False if none came (it may have spoken before this socket opened: the state requests ask it
        again). ``alive``: whether the drive's process still runs, checked every 50 ms; once it is not,
        the wait ends (False)."""
        end = time.monotonic() + timeout
        while (left := end - time.monotonic()) > 0:
            if alive is not None and not alive():
                return False
            frame = self.receive(min(left, 0.05))
            if frame is not None and frame.cmd == proto.Cmd.HEARTBEAT:
                return True
        return False

    def request(self, request: proto.Request, expect: proto.DriveState | None, timeout: float = 2.0) -> None:
        """Sends a StateRequest and waits for the Heartbeat that echoes it; without one it sends the
        request again with a new seq after a bounded back-off (``REQUEST_BACKOFF_S``) until ``timeout``.
        A Heartbeat echoing any of these seqs answers it. ``Request.NONE`` is a ping: the answer only
        brings the drive's state (``heartbeat``)."""
        end = time.monotonic() + timeout
        sent: set[int] = set()
        for attempt in itertools.count():
            now = time.monotonic()
            if now >= end:
                break
            self._seq = self._next_seq()
            sent.add(self._seq)
            self.state_request_retries += 1 if attempt else 0
            self.send(proto.Cmd.STATE_REQUEST, {"request": request, "seq": self._seq})
            resend = min(end, now + REQUEST_BACKOFF_S[min(attempt, len(REQUEST_BACKOFF_S) - 1)])
            while (left := resend - time.monotonic()) > 0:
                frame = self.receive(left)
                if frame is None or frame.cmd != proto.Cmd.HEARTBEAT or self.seq_echo not in sent:
                    continue
                if expect is not None and self.drive_state != expect:
                    if self.seq_echo != self._seq:
                        continue  # an earlier try's answer: the latest one decides
                    raise DriveError(
                        f"drive node {self.node} answered request {request.name} with state "
                        f"{state_name(self.drive_state)}, faults {proto.fault_names(self.drive_errors)} "
                        f"(errors 0x{self.drive_errors:04X}), expected {expect.name}"
                    )
                return
        raise DriveError(
            f"no Heartbeat from drive node {self.node} answering {request.name} within {timeout:g} s "
            f"({len(sent)} tries; is a drive running on {self.iface}?)"
        )

    def _next_seq(self) -> int:
        """The seq of the next StateRequest."""
        return (self._seq + 1) % 256

    def ping(self, timeout: float = 2.0) -> Heartbeat:
        """The drive's Heartbeat in answer to a StateRequest NONE (which changes nothing)."""
        self.request(proto.Request.NONE, expect=None, timeout=timeout)
        assert self.heartbeat is not None  # request() returns only on a Heartbeat
        return self.heartbeat

    def enable(self) -> None:
        self.request(proto.Request.READY, expect=proto.DriveState.READY)
        self.request(proto.Request.ENABLE, expect=proto.DriveState.ENABLED)

    def disable(self) -> None:
        self.request(proto.Request.DISABLE, expect=None)

    # ---- the parameter service ----

    def configure(self, settings: Mapping[str, object], timeout: float = 2.0) -> None:
        """Writes the parameters ``settings`` (the C core's names, ``flexjoint params``; values as a
        scenario gives them) through the drive's parameter service, as a host tool configures a flashed
        board: one ParamRequest WRITE at a time, each confirmed by the ParamResponse with its index, the
        value the drive stored being the one written (as float32). Every name and value is checked
        before the first write. Call while the drive is DISABLED or READY (it refuses writes while
        ENABLED). ``drive.node`` is skipped: read-only over CAN, it is the node this client talks to.
        Raises DriveError naming the parameter on a refusal, a wrong echo or no answer in ``timeout``."""
        table = core.params()
        writes: list[tuple[core.ParamInfo, float]] = []
        for name, value in settings.items():
            if name == "drive.node":
                continue
            if name not in table:
                raise DriveError(f"{name}: not a parameter of the drive (flexjoint params)")
            try:
                writes.append((table[name], core.to_wire(table[name], value)))
            except core.CoreError as err:
                raise DriveError(str(err)) from None
        for info, wire in writes:
            self.write_param(info, wire, timeout)

    def write_param(self, info: core.ParamInfo, wire: float, timeout: float = 2.0) -> None:
        """One ParamRequest WRITE of ``wire`` (``core.to_wire``): FLOAT32 for a float parameter, INT32 for
        a whole value of a uint, bool or enum one (a fraction goes as FLOAT32, for the drive to refuse
        as NOT_INTEGER); waits for its ParamResponse (``_exchange``)."""
        integer = info.type != core.FJ_PARAM_FLOAT and wire.is_integer() and abs(wire) < 2.0**31
        signals: dict[str, Any] = {"op": proto.ParamOp.WRITE, "index": info.index}
        if integer:
            signals.update(value_type=proto.ValueType.INT32, value_int=int(wire))
        else:
            signals.update(value_type=proto.ValueType.FLOAT32, value_float=wire)
        frame = self._exchange(info, signals, timeout)
        if int(frame.signals["value_type"]) == proto.ValueType.ERROR:
            raise DriveError(
                f"drive node {self.node} refused {info.name} = {wire:g} "
                f"(parameter {info.index}): {param_status(int(frame.signals['status']))}"
            )
        stored = _value_of(frame)
        if stored != float32(wire):
            raise DriveError(
                f"drive node {self.node} stored {info.name} = {stored:g} (parameter {info.index}), not the {wire:g} written"
            )

    def read_param(self, info: core.ParamInfo, timeout: float = 2.0) -> float:
        """The value in effect of one parameter (a ParamRequest READ), as the table's float
        (``core.from_wire`` turns it into a name, a bool or an int)."""
        signals = {"op": proto.ParamOp.READ, "index": info.index, "value_type": proto.ValueType.FLOAT32, "value_float": 0.0}
        frame = self._exchange(info, signals, timeout)
        if int(frame.signals["value_type"]) == proto.ValueType.ERROR:
            raise DriveError(
                f"drive node {self.node} refused to read {info.name} (parameter {info.index}): "
                f"{param_status(int(frame.signals['status']))}"
            )
        return _value_of(frame)

    def _exchange(self, info: core.ParamInfo, signals: Mapping[str, Any], timeout: float) -> proto.Frame:
        """Sends one ParamRequest and returns the ParamResponse with its index and op. In real time a
        drive that is not ENABLED still runs its periods and sends a VoltageCmd (0 V) in each, so frames
        queue up in our socket from the moment it is open; what is waiting is read before the request
        (a full receive queue drops the answer), and the request is repeated every ``RETRY_S`` without
        an answer. In lockstep the drive sends nothing unasked: one request, so a frame log stays the
        same run to run. Frames meanwhile (Heartbeats, VoltageCmd) are handled as usual."""
        if not self.lockstep:
            self._read_pending()
        end = time.monotonic() + timeout
        while (now := time.monotonic()) < end:
            self.send(proto.Cmd.PARAM_REQUEST, signals)
            resend = end if self.lockstep else min(end, now + RETRY_S)
            while (left := resend - time.monotonic()) > 0:
                frame = self.receive(left)
                if (
                    frame is not None
                    and frame.cmd == proto.Cmd.PARAM_RESPONSE
                    and int(frame.signals["index"]) == info.index
                    and int(frame.signals["op"]) == signals["op"]
                ):
                    return frame
        raise DriveError(
            f"no ParamResponse from drive node {self.node} for {info.name} (parameter "
            f"{info.index}) within {timeout:g} s (is a drive running on {self.iface}?)"
        )

    # ---- the reference ----

    def set_reference(self, kind: proto.RefKind, fields: Mapping[str, float], timeout: float = 2.0) -> dict[str, float]:
        """Stages the Reference ``fields`` (``REFERENCE_FIELDS``' names; the others keep what is
        staged) and COMMITs them as ``kind``. A COMMIT has no answer of its own, and the drive refuses it
        silently while ENABLED or when a value is outside its parameter's range; so the
        ``reference.*`` parameters are read back and compared: returns them by field name (as float32),
        raises DriveError if the drive did not take the trajectory."""
        unknown = sorted(set(fields) - set(REFERENCE_FIELDS))
        if unknown:
            raise DriveError(f"Reference has no field {unknown[0]!r} (fields: {', '.join(REFERENCE_FIELDS)})")
        frames: list[tuple[int, bytes]] = []
        for name, value in fields.items():
            frames += self._frames_of(proto.Cmd.REFERENCE, {"field": REFERENCE_FIELDS[name], name: float(value)})
        frames += self._frames_of(proto.Cmd.REFERENCE, {"field": proto.RefField.COMMIT, "kind": kind})
        self._transmit_all(frames)  # in one batch (one sendmmsg on SocketCAN)
        table = core.params()
        now = {name: self.read_param(table[f"reference.{name}"], timeout) for name in REFERENCE_FIELDS}
        expected = {**fields, **({"amplitude": 0.0} if kind == proto.RefKind.CONSTANT else {})}
        differ = [name for name, value in expected.items() if now[name] != float32(float(value))]
        if differ:
            heartbeat = self.ping(timeout)
            raise DriveError(
                f"drive node {self.node} did not take the Reference ({', '.join(f'{n} is {now[n]:g}' for n in differ)}; "
                f"state {heartbeat.state_name}: a COMMIT is refused while ENABLED or beyond a parameter's range)"
            )
        return now


def _value_of(frame: proto.Frame) -> float:
    """The value a FLOAT32 or INT32 ParamResponse carries."""
    if int(frame.signals["value_type"]) == proto.ValueType.INT32:
        return float(frame.signals["value_int"])
    return float(frame.signals["value_float"])


class SessionClient(DriveClient):
    """A ``DriveClient`` for one short session (a ``flexjoint drive`` command): its alive counters
    start at 0 while the drive's E2E receiver remembers the last counter of the previous session's
    frames, so the first frame of an ID would most likely be a WRONG_SEQUENCE, rejected (it
    resynchronises the drive's counter: the next is accepted). So before the first frame of each ID
    it sends a harmless frame of that ID, :func:`aligning_frame`, whose fate does not matter: the
    frames after it are in sequence. Frames without a harmless twin go as they are.

    Likewise the drive's Heartbeats echo the seq of the last StateRequest it took, another session's
    until this one's is taken: the seqs start at a random value, what waits in the socket is read
    before a request (a queued Heartbeat is no answer) and a seq the drive echoes is never used."""

    def __init__(
        self,
        link: Link,
        node: int,
        iface: str,
        lockstep: bool,
        max_delta: int = DEFAULT_MAX_DELTA,
        codec: proto.Codec | None = None,
        key: bytes | None = None,
    ) -> None:
        super().__init__(link, node, iface, lockstep, max_delta, codec, key)
        self._aligned: set[proto.Cmd] = set()
        self._seq = random.randrange(256)

    def request(self, request: proto.Request, expect: proto.DriveState | None, timeout: float = 2.0) -> None:
        if not self.lockstep:
            self._read_pending()
        super().request(request, expect, timeout)

    def _next_seq(self) -> int:
        seq = (self._seq + 1) % 256
        return (seq + 1) % 256 if seq == self.seq_echo else seq

    def _frames_of(self, cmd: proto.Cmd, signals: Mapping[str, Any]) -> list[tuple[int, bytes]]:
        frames: list[tuple[int, bytes]] = []
        if cmd not in self._aligned:
            self._aligned.add(cmd)
            twin = aligning_frame(cmd, signals)
            if twin is not None:
                frames.append(self.encode(cmd, twin))
        return [*frames, self.encode(cmd, signals)]


def aligning_frame(cmd: proto.Cmd, signals: Mapping[str, Any]) -> dict[str, Any] | None:
    """A frame of ``cmd`` that changes nothing on the drive, to send before ``signals``: a ping
    (StateRequest NONE, with a seq the request does not wait for), a READ of the same parameter, the
    same Reference field staged again (a COMMIT has none); None for the other frames."""
    if cmd == proto.Cmd.STATE_REQUEST:
        return {"request": proto.Request.NONE, "seq": (int(signals.get("seq", 0)) - 1) % 256}
    if cmd == proto.Cmd.PARAM_REQUEST:
        index = signals.get("index", 0)
        return {"op": proto.ParamOp.READ, "index": index, "value_type": proto.ValueType.FLOAT32, "value_float": 0.0}
    if cmd == proto.Cmd.REFERENCE and signals.get("field", proto.RefField.COMMIT) != proto.RefField.COMMIT:
        return dict(signals)
    return None
