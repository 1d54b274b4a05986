"""The emulator's lockstep periods in compiled code (``fj_lockstep_run``, firmware/ports/python/fj_lockstep.h).

A lockstep period of ``runs.emulator`` in Python costs about 190 us in a UML guest (the codec, SipHash,
the plant through ctypes): more than issue 17's whole budget of 200 us a period at 5x real time.
``fj_lockstep_run`` does the same periods in C over the emulator's own SocketCAN socket, with the
drive's protocol library, in batches; :class:`Batch` hands it the state of the Python objects before
a batch and takes the state back after it (the E2E counters and receivers, the SecOC freshness, the
drive's Heartbeat and Telemetry, the plant side, the counts, the frame log), so the Python period
carries on from exactly there whenever the batch hands a period back: a frame it does not handle
(a refusal, a resync, another node's frame), a timeout, a state the batch does not model.

Used only where the Python period would do nothing the batch leaves out: lockstep over a raw
SocketCAN socket, no fault injection, no subclass hooks (``Emulator.hooks_are_ours``), a plant side
that fits ``fj_sim_t`` (``PlantSide.batched``).
A live LCM publisher gets each batch's frames and ticks after it, in the Python periods' order. ``tests/python/test_lockstep_compiled.py`` runs the same
scenario both ways over vcan and compares the records and the frame logs bit for bit.
"""

from __future__ import annotations

import ctypes
import functools
import math
import os
from collections.abc import Collection, Iterator
from enum import IntEnum
from typing import TYPE_CHECKING, Any

import numpy as np

from flexjoint import core
from flexjoint.can import protocol as proto
from flexjoint.can import secoc
from flexjoint.can.client import Heartbeat
from flexjoint.can.link import RawSocketLink, unpack_frame
from flexjoint.plant.timing import AUX_DIVIDER

if TYPE_CHECKING:
    from flexjoint.runs.emulator import Emulator

QUEUE = 16  # FJ_LOCKSTEP_QUEUE
RAW_BYTES = 72  # FJ_LOCKSTEP_RAW_BYTES
DATA_MAX = core.CanFrame.DATA_MAX
LOG_CAP = 4096
LINE_MAX = 96  # FJ_LOCKSTEP_LINE_MAX
CHANNEL_BYTES = 24  # FJ_LOCKSTEP_CHANNEL
"""Frames a batch logs at most before it returns for the host to take them (a few hundred periods)."""


class Reason(IntEnum):
    """``fj_lockstep_reason_t``: why a batch returned."""

    DONE = 0
    PYTHON = 1
    AWAITING = 2
    TIMEOUT = 3
    ERROR = 4


class LoggedFrames(Collection[tuple[float, int, bytes, bool]]):
    """A batch's frames as the log keeps them: copies of its arrays, made into ``(t, can_id, data,
    tx)`` only when the log is read (after the run, not inside it)."""

    def __init__(self, t: np.ndarray, ids: np.ndarray, lengths: np.ndarray, tx: np.ndarray, data: np.ndarray) -> None:
        self._t, self._ids, self._lengths, self._tx, self._data = t.copy(), ids.copy(), lengths.copy(), tx.copy(), data.copy()

    def __len__(self) -> int:
        return len(self._t)

    def __iter__(self) -> Iterator[tuple[float, int, bytes, bool]]:
        data = self._data.tobytes()
        rows = zip(self._t.tolist(), self._ids.tolist(), self._lengths.tolist(), self._tx.tolist(), strict=True)
        for r, (t, can_id, length, tx) in enumerate(rows):
            yield t, can_id, data[r * DATA_MAX : r * DATA_MAX + length], tx == 1

    def __contains__(self, frame: object) -> bool:
        return any(f == frame for f in self)


class _Raw(ctypes.Structure):
    _fields_ = [("len", ctypes.c_uint32), ("raw", ctypes.c_uint8 * RAW_BYTES)]


class _Lockstep(ctypes.Structure):
    """``fj_lockstep_t``."""

    _fields_ = [
        ("fd", ctypes.c_int32),
        ("node", ctypes.c_uint8),
        ("keyed", ctypes.c_bool),
        ("period_s", ctypes.c_double),
        ("frame_s", ctypes.c_double),
        ("bus_voltage", ctypes.c_float),
        ("u_limit", ctypes.c_double),
        ("command_timeout_s", ctypes.c_double),
        ("aux_divider", ctypes.c_uint32),
        ("round_trip_every", ctypes.c_uint32),
        ("channel", ctypes.c_char * CHANNEL_BYTES),
        ("tx", core.ProtoTx),
        ("rx", core.ProtoRx),
        ("sec_tx", core.SecocTx),
        ("sec_rx", core.SecocRx),
        ("drive_state", ctypes.c_int32),
        ("errors", ctypes.c_uint16),
        ("seq_echo", ctypes.c_uint8),
        ("frames_rejected", ctypes.c_uint8),
        ("e2e_errors", ctypes.c_uint8),
        ("deadline_misses", ctypes.c_uint8),
        ("insecure", ctypes.c_bool),
        ("heartbeat", ctypes.c_bool),
        ("theta", ctypes.c_double * 3),
        ("telemetry", ctypes.c_double * 2),
        ("sensed", ctypes.c_double * 3),
        ("bus_end", ctypes.c_double),
        ("frames_sent", ctypes.c_uint64),
        ("frames_received", ctypes.c_uint64),
        ("stale_commands", ctypes.c_uint64),
        ("voltage_rejects", ctypes.c_uint64),
        ("syscalls", ctypes.c_uint64),
        ("error_number", ctypes.c_int32),
        ("queued", ctypes.c_uint32),
        ("queue", _Raw * QUEUE),
    ]


class _Out(ctypes.Structure):
    """``fj_lockstep_out_t``."""

    _fields_ = [
        *((name, ctypes.c_void_p) for name in ("commanded", "status", "drive_state", "theta", "sensed", "telemetry", "log_t")),
        *((name, ctypes.c_void_p) for name in ("round_trip_us", "truth", "applied", "noise")),
        ("log_cap", ctypes.c_uint32),
        ("log_count", ctypes.c_uint32),
        *((name, ctypes.c_void_p) for name in ("frame_t", "frame_id", "frame_len", "frame_tx", "frame_data")),
        ("text", ctypes.c_void_p),
        ("text_cap", ctypes.c_uint32),
        ("text_len", ctypes.c_uint32),
        ("text_first", ctypes.c_double),
        ("next_k", ctypes.c_uint32),
        ("reason", ctypes.c_uint32),
    ]


@functools.cache
def _run() -> Any:
    """``fj_lockstep_run``, or None in a library built without it (no protocol, not Linux)."""
    so = core.lib()
    if not hasattr(so, "fj_lockstep_run"):
        return None
    for name, struct in (("fj_lockstep_size", _Lockstep), ("fj_lockstep_out_size", _Out)):
        fn = getattr(so, name)
        fn.restype, fn.argtypes = ctypes.c_size_t, []
        if fn() != ctypes.sizeof(struct):
            raise core.CoreError(f"{core.library_path()}: {name}() is {fn()}, runs.lockstep mirrors {ctypes.sizeof(struct)}", 8)
    run = so.fj_lockstep_run
    run.restype = ctypes.c_uint32
    run.argtypes = [
        ctypes.POINTER(_Lockstep),
        ctypes.POINTER(core.SimPlant),
        ctypes.c_uint32,
        ctypes.c_uint32,
        ctypes.POINTER(_Out),
    ]
    return run


def usable(emulator: Emulator) -> bool:
    """Whether :class:`Batch` can run ``emulator``'s periods (see the module's doc)."""
    return (
        emulator.lockstep
        and isinstance(emulator.link, RawSocketLink)
        and not emulator.faults.active
        and emulator.hooks_are_ours()
        and emulator.side.batched
        and _run() is not None
    )


def _ptr(a: np.ndarray) -> int:
    assert a.flags.c_contiguous
    return int(a.ctypes.data)


class Batch:
    """``fj_lockstep_run`` for one :class:`~flexjoint.runs.emulator.Emulator` run: its record arrays
    (``records``: name -> the run's array, as ``Emulator.run`` allocates them), the log's buffer;
    the round trip is timed every ``round_trip_every`` periods."""

    def __init__(self, emulator: Emulator, records: dict[str, np.ndarray], round_trip_every: int) -> None:
        e = emulator
        assert isinstance(e.link, RawSocketLink)
        self.e = e
        self.link = e.link
        self.records = records
        ls = self.ls = _Lockstep()
        ls.fd = e.link.sock.fileno()
        ls.node = e.node
        ls.keyed = e.session is not None
        ls.period_s = e.Ts
        ls.frame_s = e.side.timing.frame_s
        ls.bus_voltage = e.scenario.actuator.supply_v
        ls.u_limit = e.scenario.number("controller.u_N") + 1e-9
        ls.command_timeout_s = e.command_timeout_s
        ls.aux_divider = AUX_DIVIDER
        ls.round_trip_every = round_trip_every
        channel = e.log.channel.encode()
        self.text = ctypes.create_string_buffer(LOG_CAP * LINE_MAX) if len(channel) < CHANNEL_BYTES else None
        ls.channel = channel if self.text is not None else b""  # a longer name: the lines are formatted in Python
        self.frame_t = np.full(LOG_CAP, 0.0)
        self.frame_id = np.full(LOG_CAP, 0, dtype=np.uint32)
        self.frame_len = np.full(LOG_CAP, 0, dtype=np.uint8)
        self.frame_tx = np.full(LOG_CAP, 0, dtype=np.uint8)
        self.frame_data = np.full((LOG_CAP, DATA_MAX), 0, dtype=np.uint8)
        out = self.out = _Out()
        self.drive_state = np.full(len(records["status"]), -1, dtype=np.int32)  # a period's, for the live publisher
        out.drive_state = _ptr(self.drive_state)
        for name in ("commanded", "status", "theta", "sensed", "telemetry", "log_t", "round_trip_us"):
            setattr(out, name, _ptr(records[name]))
        out.truth, out.applied = _ptr(e.side.truth), _ptr(e.side.applied)
        out.log_cap = LOG_CAP
        for name in ("frame_t", "frame_id", "frame_len", "frame_tx", "frame_data"):
            setattr(out, name, _ptr(getattr(self, name)))
        self.completed = 0  # the periods completed so far (after an interrupted call too)
        self.logged = LoggedFrames(*(np.zeros(0) for _ in range(5)))  # the frames the last call logged

    def run(self, k0: int, k_end: int) -> tuple[int, Reason]:
        """Periods ``k0 ..`` up to ``k_end``; returns the first period it did not complete and why
        (the Python period then runs it: whole for DONE and PYTHON, from the wait for its command
        for AWAITING and TIMEOUT). Raises OSError for ERROR, as the Python link's socket would."""
        e, ls, out, link = self.e, self.ls, self.out, self.link
        sim = e.side.batch_state()
        assert sim is not None
        noise = e.side.sensors.peek_noise(k_end - k0)
        out.noise = None if noise is None else _ptr(noise)
        out.log_count = 0
        first = e.log.stream_first
        out.text = None if first is None or self.text is None else ctypes.addressof(self.text)
        out.text_cap, out.text_len, out.text_first = LOG_CAP * LINE_MAX, 0, -math.inf if first is None else first
        link.bound(e.command_timeout_s)  # SO_RCVTIMEO: the batch's blocking reads end there
        self._load()
        interrupted = False
        try:
            _run()(ctypes.byref(ls), ctypes.byref(sim), k0, k_end, ctypes.byref(out))
        except KeyboardInterrupt:  # raised as the call returns (a signal ends its wait): the state first
            interrupted = True
        next_k, reason = int(out.next_k), Reason(out.reason)
        started = reason in (Reason.AWAITING, Reason.TIMEOUT, Reason.ERROR)  # period next_k was sampled
        e.side.restore_batch(sim, next_k - k0 + (1 if started else 0), next_k)
        self._store()
        for v in self.records["round_trip_us"][k0:next_k].tolist():
            if not math.isnan(v):
                e.counters.round_trip_us.append(v)
        self.completed = next_k
        if e.publisher is not None:
            self._publish(k0, next_k)
        if interrupted:
            raise KeyboardInterrupt
        if reason is Reason.ERROR:
            raise OSError(ls.error_number, f"lockstep on {e.iface}: {os.strerror(ls.error_number)}")
        return next_k, reason

    def _publish(self, k0: int, k_end: int) -> None:
        """What the Python periods tell the live publisher (``lcm.live.Publisher``), in their order:
        each period's frames (those logged up to its log time), then its tick; then the frames of a
        period the batch started and Python finishes."""
        e, r = self.e, self.records
        assert e.publisher is not None
        frames = list(self.logged)
        ends = np.searchsorted(np.array([f[0] for f in frames]), r["log_t"][k0:k_end], side="right").tolist()
        done = 0
        for k, end in zip(range(k0, k_end), ends, strict=True):
            for frame in frames[done:end]:
                e.publisher.frame(*frame)
            done = end
            e.publisher.tick(
                k,
                k * e.Ts,
                float(e.y_r[k]),
                tuple(e.side.truth[k]),
                float(r["commanded"][k]),
                float(e.side.applied[k]),
                tuple(r["theta"][k]),
                int(self.drive_state[k]),
                int(r["status"][k]),
            )
        for frame in frames[done:]:
            e.publisher.frame(*frame)

    # ---- the state, to C and back ----

    def _load(self) -> None:
        e, ls = self.e, self.ls
        for cmd in proto.Cmd:
            ls.tx.tx[cmd].counter = e.sender.counter(cmd)
            rx, c = e.receiver.e2e[cmd], ls.rx.e2e[cmd]
            c.max_delta_init, c.max_delta, c.last_counter, c.lost = rx.max_delta_init, rx.max_delta, rx.last_counter, rx.lost
            c.waiting_first, c.status = rx.waiting_first, int(rx.status)
        ls.tx.node = ls.rx.node = e.node
        r = e.receiver
        for code in proto.ErrorCode:
            ls.rx.count[code] = r.count[code]
        ls.rx.e2e_wrong_crc, ls.rx.e2e_repeated = r.e2e_wrong_crc, r.e2e_repeated
        ls.rx.e2e_wrong_sequence, ls.rx.e2e_lost = r.e2e_wrong_sequence, r.e2e_lost
        if e.session is not None:
            tx, rxs = e.session.tx, e.session.rx
            for c_key, key in ((ls.sec_tx.key, tx.key), (ls.sec_rx.key, rxs.key)):
                c_key.k0, c_key.k1 = int.from_bytes(key[:8], "little"), int.from_bytes(key[8:], "little")
            ls.sec_tx.last = tx.last
            s = ls.sec_rx
            s.highest, s.nonce, s.window, s.synced, s.armed, s.status = (
                rxs.highest,
                rxs.nonce,
                rxs.window,
                rxs.synced,
                rxs.armed,
                int(rxs.status),
            )
        ls.drive_state = e.drive_state
        ls.theta[:] = (e.theta[2], e.theta[4], e.theta[5])
        ls.telemetry[:] = tuple(e.telemetry.values())
        ls.sensed[:] = e.sensed
        ls.bus_end = e._bus_end
        ls.frames_sent = ls.frames_received = ls.stale_commands = ls.voltage_rejects = ls.syscalls = 0
        ls.queued = 0

    def _store(self) -> None:
        e, ls, out = self.e, self.ls, self.out
        for cmd in proto.Cmd:
            e.sender.set_counter(cmd, ls.tx.tx[cmd].counter)
            rx, c = e.receiver.e2e[cmd], ls.rx.e2e[cmd]
            rx.max_delta_init, rx.max_delta, rx.last_counter, rx.lost = c.max_delta_init, c.max_delta, c.last_counter, c.lost
            rx.waiting_first, rx.status = bool(c.waiting_first), proto.E2EStatus(c.status)
        r = e.receiver
        for code in proto.ErrorCode:
            r.count[code] = int(ls.rx.count[code])
        r.e2e_wrong_crc, r.e2e_repeated = int(ls.rx.e2e_wrong_crc), int(ls.rx.e2e_repeated)
        r.e2e_wrong_sequence, r.e2e_lost = int(ls.rx.e2e_wrong_sequence), int(ls.rx.e2e_lost)
        if e.session is not None:
            e.session.tx.last = int(ls.sec_tx.last)
            s, rxs = ls.sec_rx, e.session.rx
            rxs.highest, rxs.nonce, rxs.synced, rxs.armed = int(s.highest), int(s.nonce), bool(s.synced), bool(s.armed)
            rxs.status = secoc.Status(s.status)
        if ls.heartbeat:
            e.keep_heartbeat(
                Heartbeat(
                    ls.drive_state,
                    ls.errors,
                    ls.seq_echo,
                    ls.frames_rejected,
                    ls.e2e_errors,
                    ls.deadline_misses,
                    int(ls.insecure),
                )
            )
        e.theta[2], e.theta[4], e.theta[5] = ls.theta
        e.telemetry.update(zip(e.telemetry, ls.telemetry, strict=True))
        e.sensed = (ls.sensed[0], ls.sensed[1], ls.sensed[2])
        e._bus_end = float(ls.bus_end)
        c = e.counters
        c.frames_sent += int(ls.frames_sent)
        c.frames_received += int(ls.frames_received)
        c.stale_commands += int(ls.stale_commands)
        c.compiled_syscalls += int(ls.syscalls)
        for _ in range(int(ls.voltage_rejects)):
            c.reject("VOLTAGE_OUT_OF_RANGE")
        e.silent = False
        n = int(out.log_count)
        self.logged = LoggedFrames(
            self.frame_t[:n], self.frame_id[:n], self.frame_len[:n], self.frame_tx[:n], self.frame_data[:n]
        )
        text = None if out.text is None or self.text is None else self.text.raw[: out.text_len].decode("ascii")
        e.log.add_batch(self.logged, text)
        frames = [unpack_frame(bytes(ls.queue[i].raw)[: ls.queue[i].len]) for i in range(int(ls.queued))]
        self.link.unread([f for f in frames if f is not None])
