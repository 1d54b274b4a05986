"""The flexjoint CAN protocol in Python: DBC-driven codec, E2E protection, count unwrapping.

The twin of ``firmware/protocol`` (``fj_proto.h``, ``fj_e2e.h``, ``fj_unwrap.h``): the same frames,
error codes, E2E statuses and checks, in the same order; ``protocol/vectors/*.json`` is run by both.
``protocol/flexjoint.dbc`` is the single source of truth and is read with cantools; see
``protocol/README.md`` for every frame.

* :class:`Codec` encodes physical values (a dict keyed by DBC signal names, ``e2e_counter``
  included, ``e2e_crc`` computed) into the 8 data bytes of a frame and decodes them back into a
  :class:`Frame`, rejecting malformed frames with :class:`DecodeError` whose ``code`` is an
  :class:`ErrorCode` (the numbers of ``fj_proto_result_t``).
* :class:`Sender` and :class:`Receiver` add per-command alive counters and the receive pipeline
  (ID/node/command/DLC checks, then E2E, then fields), counting every outcome.
* :func:`e2e_crc`, :class:`E2EReceiver` (statuses :class:`E2EStatus`), :class:`Unwrapper`.

Example::

    codec = Codec()
    data = codec.encode(Cmd.VOLTAGE_CMD, {"e2e_counter": 0, "active": 1, "voltage": 1.5,
                                          "step": 7, "sensor_counter": 0})
    frame = codec.decode(can_id(1, Cmd.VOLTAGE_CMD), data)
    frame.signals["voltage"]   # 1.5
"""

from __future__ import annotations

import functools
import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Any

import cantools

from flexjoint.resources import data_file

__all__ = [
    "NODE_DEFAULT", "NODE_MAX", "NODE_ANY", "NODE_SHIFT", "CMD_MASK", "ID_MAX", "DLC",
    "COUNT_BITS", "ADC_ZERO", "ADC_AMPS_PER_CODE", "FAULT_BITS",
    "Cmd", "ErrorCode", "E2EStatus", "ProtocolError", "DecodeError", "EncodeError",
    "find_dbc", "can_id", "split_id", "crc8_sae_j1850", "e2e_crc", "e2e_protect",
    "E2ESender", "E2EReceiver", "sign_extend", "Unwrapper", "Frame", "Codec", "Sender",
    "Received", "Receiver", "adc_to_amps", "VOLTAGE_LSB_V", "voltage_on_wire",
]

NODE_DEFAULT = 1
NODE_MAX = 63
NODE_ANY = 0
"""``node`` argument of decoders: accept any node 1..63 (node 0 is never valid on the wire)."""
NODE_SHIFT = 5
CMD_MASK = 0x1F
ID_MAX = 0x7FF
DLC = 8
COUNT_BITS = 20
"""Encoder counts travel modulo 2**20 (two's complement); :class:`Unwrapper` rebuilds them."""
ADC_ZERO = 2048
ADC_AMPS_PER_CODE = 5.0 / 2048.0

FAULT_BITS = {
    "SENSOR_TIMEOUT": 0x0001, "SENSOR_E2E": 0x0002, "SYNC_TIMEOUT": 0x0004, "NUMERIC": 0x0008,
    "OVERCURRENT": 0x0010, "BUS_VOLTAGE": 0x0020, "CONFIG": 0x0040, "CAN_TX": 0x0080,
    "DEADLINE": 0x0100,
}
"""Heartbeat.errors bits, as ``FJ_PROTO_FAULT_*`` in ``fj_proto.h``."""


class Cmd(IntEnum):
    """Command numbers (the low 5 bits of the CAN ID), as ``fj_proto_cmd_t``."""

    SYNC = 0
    STATE_REQUEST = 1
    SENSOR = 2
    VOLTAGE_CMD = 3
    HEARTBEAT = 4
    SENSOR_AUX = 5
    REFERENCE = 6
    PARAM_REQUEST = 7
    PARAM_RESPONSE = 8
    TELEMETRY = 9


class ErrorCode(IntEnum):
    """Why a frame was rejected, as ``fj_proto_result_t`` (checked in this order, NULL aside)."""

    OK = 0
    NULL = 1
    ID = 2
    NODE = 3
    CMD = 4
    DLC = 5
    RANGE = 6
    RESERVED = 7
    E2E = 8


class E2EStatus(IntEnum):
    """Receiver-side E2E check results, AUTOSAR ``E2E_P01STATUS_*`` values (``fj_e2e_status_t``)."""

    OK = 0x00
    NO_NEW_DATA = 0x01
    WRONG_CRC = 0x02
    INITIAL = 0x04
    REPEATED = 0x08
    OK_SOME_LOST = 0x20
    WRONG_SEQUENCE = 0x40

    @property
    def usable(self) -> bool:
        """True for OK, OK_SOME_LOST and INITIAL: the frame's data may be used."""
        return self in (E2EStatus.OK, E2EStatus.OK_SOME_LOST, E2EStatus.INITIAL)


class ProtocolError(ValueError):
    """A frame or message that the protocol refuses; ``code`` says why."""

    def __init__(self, code: ErrorCode, message: str) -> None:
        super().__init__(f"{code.name}: {message}")
        self.code = code


class DecodeError(ProtocolError):
    """A received frame was rejected."""


class EncodeError(ProtocolError):
    """Values that cannot be sent."""


def find_dbc() -> Path:
    """The DBC: ``$FLEXJOINT_DBC``, else the installed package's copy, else the source tree's."""
    env = os.environ.get("FLEXJOINT_DBC")
    candidates = [Path(env)] if env else []
    candidates += data_file("flexjoint.dbc", "protocol/flexjoint.dbc")
    for c in candidates:
        if c.is_file():
            return c
    raise FileNotFoundError("flexjoint.dbc not found (set FLEXJOINT_DBC): tried "
                            + ", ".join(str(c) for c in candidates))


def can_id(node: int, cmd: int) -> int:
    """11-bit identifier ``node << 5 | cmd``."""
    if not 1 <= int(node) <= NODE_MAX:
        raise EncodeError(ErrorCode.NODE, f"node must be 1..{NODE_MAX} (got {node!r})")
    if not 0 <= int(cmd) <= CMD_MASK:
        raise EncodeError(ErrorCode.CMD, f"cmd must be 0..31 (got {cmd!r})")
    return (int(node) << NODE_SHIFT) | int(cmd)


def split_id(can_id_: int) -> tuple[int, int]:
    """``(node, cmd)`` of an 11-bit identifier."""
    return (can_id_ >> NODE_SHIFT) & 0x3F, can_id_ & CMD_MASK


# ------------------------------------------------------------------------------------- E2E

def _crc8_table() -> list[int]:
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = ((c << 1) ^ 0x1D) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        table.append(c)
    return table


_CRC8 = _crc8_table()


def _crc8_run(crc: int, data: bytes | bytearray) -> int:
    for b in data:
        crc = _CRC8[crc ^ b]
    return crc


def crc8_sae_j1850(data: bytes | bytearray) -> int:
    """CRC-8 SAE J1850: poly 0x1D, init 0xFF, final xor 0xFF (``b"123456789"`` -> 0x4B)."""
    return _crc8_run(0xFF, data) ^ 0xFF


def e2e_crc(data_id: int, data: bytes | bytearray) -> int:
    """E2E CRC of a frame: over data-ID low, data-ID high, ``data[1:]`` (byte 0 is the CRC)."""
    crc = _crc8_run(0xFF, bytes((data_id & 0xFF, (data_id >> 8) & 0xFF)))
    return _crc8_run(crc, bytes(data[1:])) ^ 0xFF


def e2e_protect(data_id: int, counter: int, data: bytes | bytearray) -> bytes:
    """Return ``data`` with the alive counter in byte 1 bits 0..3 and the CRC in byte 0."""
    out = bytearray(data)
    if len(out) < 2:
        raise EncodeError(ErrorCode.DLC, "an E2E frame needs at least 2 bytes")
    out[1] = (out[1] & 0xF0) | (counter & 0x0F)
    out[0] = e2e_crc(data_id, out)
    return bytes(out)


class E2ESender:
    """Alive counter of one data ID: :meth:`next` gives 0, 1, .., 15, 0, ..."""

    def __init__(self) -> None:
        self.counter = 0

    def next(self) -> int:
        c = self.counter & 0x0F
        self.counter = (c + 1) & 0x0F
        return c


class E2EReceiver:
    """E2E Profile 1 style check of one data ID (``fj_e2e_rx_t``; table in ``fj_e2e.h``).

    ``max_delta`` (1..15) is the largest counter jump still accepted as OK_SOME_LOST; every
    :meth:`check` without data (a period without a frame) widens it by one, up to 15.
    """

    MAX_DELTA_LIMIT = 15

    def __init__(self, max_delta: int = 1) -> None:
        self.max_delta_init = min(max(int(max_delta), 1), self.MAX_DELTA_LIMIT)
        self.reset()

    def reset(self) -> None:
        """The next valid frame is INITIAL."""
        self.max_delta = self.max_delta_init
        self.last_counter = 0
        self.lost = 0
        self.waiting_first = True
        self.status = E2EStatus.NO_NEW_DATA

    def _accept(self, counter: int, lost: int, status: E2EStatus) -> E2EStatus:
        self.last_counter = counter
        self.max_delta = self.max_delta_init
        self.lost = lost
        return status

    def _check(self, data_id: int, data: bytes | bytearray | None) -> E2EStatus:
        if data is None:
            if not self.waiting_first and self.max_delta < self.MAX_DELTA_LIMIT:
                self.max_delta += 1
            return E2EStatus.NO_NEW_DATA
        if len(data) < 2 or e2e_crc(data_id, data) != data[0]:
            return E2EStatus.WRONG_CRC
        counter = data[1] & 0x0F
        if self.waiting_first:
            self.waiting_first = False
            return self._accept(counter, 0, E2EStatus.INITIAL)
        delta = (counter - self.last_counter) & 0x0F
        if delta == 0:
            return E2EStatus.REPEATED
        if delta == 1:
            return self._accept(counter, 0, E2EStatus.OK)
        if delta <= self.max_delta:
            return self._accept(counter, delta - 1, E2EStatus.OK_SOME_LOST)
        return self._accept(counter, 0, E2EStatus.WRONG_SEQUENCE)

    def check(self, data_id: int, data: bytes | bytearray | None) -> E2EStatus:
        """Check one received frame's bytes, or ``None`` when no frame came this period."""
        self.status = self._check(data_id, data)
        return self.status


# ---------------------------------------------------------------------------------- counts

def sign_extend(raw: int, bits: int) -> int:
    """The low ``bits`` bits of ``raw`` as a two's complement number."""
    m = (1 << bits) - 1
    v = raw & m
    return v - (1 << bits) if v & (1 << (bits - 1)) else v


class Unwrapper:
    """Multi-turn int32 count from wrapping ``bits``-wide counts (``fj_unwrap_t``).

    Exact while the count moves by less than 2**(bits-1) between updates; the first update
    adopts the sign-extended value; the result wraps like an int32.
    """

    def __init__(self, bits: int = COUNT_BITS) -> None:
        self.bits = min(max(int(bits), 2), 32)
        self._mask = (1 << self.bits) - 1
        self._value = 0
        self._last = 0
        self.started = False

    @property
    def value(self) -> int:
        return sign_extend(self._value, 32)

    def update(self, raw: int) -> int:
        r = int(raw) & self._mask
        if not self.started:
            self.started = True
            self._value = sign_extend(r, self.bits) & 0xFFFFFFFF
        else:
            self._value = (self._value + sign_extend(r - self._last, self.bits)) & 0xFFFFFFFF
        self._last = r
        return self.value


VOLTAGE_LSB_V = 0.001
"""VoltageCmd.voltage resolution (DBC scale)."""


def voltage_on_wire(u: float) -> float:
    """The voltage a receiver decodes from a VoltageCmd the C drive encoded for ``u``.

    Twin of ``enc_voltage_cmd`` in ``fj_proto.c``: the drive's float32 ``u`` times 1000 in float32,
    rounded to the nearest millivolt with ties away from zero, then scaled back as the decoder does.
    In-process runs (``flexjoint sim``) apply exactly what a run over CAN applies.
    """
    import numpy as np  # numpy only where this is used

    x = np.float32(u) * np.float32(1000.0)
    i = int(x)  # truncates toward zero, as the C cast
    frac = float(np.float32(x - np.float32(i)))
    if frac >= 0.5:
        i += 1
    elif frac <= -0.5:
        i -= 1
    return i * VOLTAGE_LSB_V


def adc_to_amps(code: int) -> float:
    """Armature current of a 12-bit ADC code: ``(code - 2048) * 5/2048`` A."""
    return (code - ADC_ZERO) * ADC_AMPS_PER_CODE


# ----------------------------------------------------------------------------------- codec

@dataclass(frozen=True)
class Frame:
    """A decoded frame: DBC signal names to physical values (enumerations as integers).

    Float signals are Python floats: a signalling NaN in a Telemetry value comes back quiet
    (CPython's float32 conversion), so only such a frame does not re-encode bit for bit.
    """

    node: int
    cmd: Cmd
    name: str
    signals: dict[str, float | int] = field(default_factory=dict)

    @property
    def counter(self) -> int:
        return int(self.signals["e2e_counter"])

    @property
    def can_id(self) -> int:
        return can_id(self.node, self.cmd)


# Signals that travel modulo 2**COUNT_BITS (any int accepted when encoding).
_PLAIN_NUMBERS = (int, float)  # checked before the (slow) numbers ABCs
_WRAPPED = {("Sensor", "link_counts"), ("Sensor", "motor_counts")}
# Float signals that must be finite (the DBC gives them no range).
_FINITE = {("ParamRequest", "value_float"), ("ParamResponse", "value_float")}


def _sig_mask(sig: Any) -> int:
    return ((1 << sig.length) - 1) << sig.start


def _round_half_away(x: float) -> int:
    return int(math.floor(abs(x) + 0.5)) * (1 if x >= 0 else -1)


@dataclass
class _Layout:
    signals: list[Any]  # cantools signals active in this layout, e2e_crc excluded
    mask: int           # bits covered by the layout's signals (e2e_crc included)

    @functools.cached_property
    def names(self) -> frozenset[str]:
        return frozenset(s.name for s in self.signals)


class _MsgInfo:
    def __init__(self, msg: Any) -> None:
        self.msg = msg
        self.name: str = msg.name
        self.mux = next((s for s in msg.signals if s.is_multiplexer), None)
        plain = [s for s in msg.signals if not s.multiplexer_ids]
        self.layouts: dict[int | None, _Layout] = {}
        if self.mux is None:
            self.layouts[None] = self._layout(plain)
        else:
            ids = sorted({i for s in msg.signals for i in (s.multiplexer_ids or [])})
            for i in ids:
                muxed = [s for s in msg.signals if s.multiplexer_ids and i in s.multiplexer_ids]
                self.layouts[i] = self._layout(plain + muxed)

    @staticmethod
    def _layout(sigs: list[Any]) -> _Layout:
        mask = 0
        for s in sigs:
            mask |= _sig_mask(s)
        return _Layout([s for s in sigs if s.name != "e2e_crc"], mask)

    def mux_value(self, word: int) -> int:
        assert self.mux is not None
        return (word >> self.mux.start) & ((1 << self.mux.length) - 1)


def _in_dbc_range(sig: Any, value: float) -> bool:
    if sig.minimum is not None and not value >= sig.minimum:
        return False
    if sig.maximum is not None and not value <= sig.maximum:
        return False
    return True


def _bits_range(sig: Any) -> tuple[int, int]:
    if sig.is_signed:
        return -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
    return 0, (1 << sig.length) - 1


def _scaled(sig: Any) -> bool:
    return sig.scale != 1 or sig.offset != 0


class Codec:
    """Encoder/decoder of the flexjoint frames, built from the DBC (node 1 IDs, any node)."""

    def __init__(self, dbc: str | os.PathLike[str] | None = None) -> None:
        self.dbc_path = Path(dbc) if dbc is not None else find_dbc()
        self.db = cantools.database.load_file(str(self.dbc_path), strict=True)
        self._info: dict[int, _MsgInfo] = {}
        for m in self.db.messages:
            node, cmd = split_id(m.frame_id)
            if m.is_extended_frame or m.length != DLC or node != NODE_DEFAULT:
                raise ValueError(f"{self.dbc_path}: {m.name} is not an 8-byte node-1 frame")
            self._info[cmd] = _MsgInfo(m)
        missing = [c.name for c in Cmd if c.value not in self._info]
        if missing:
            raise ValueError(f"{self.dbc_path}: no message for {missing}")

    def message(self, cmd: int) -> Any:
        """The cantools message of a command."""
        return self._info[int(cmd)].msg

    def name(self, cmd: int) -> str:
        return self._info[int(cmd)].name

    def cmd_of(self, name: str) -> Cmd:
        """Command of a DBC message name, e.g. ``"VoltageCmd"``."""
        for cmd, info in self._info.items():
            if info.name == name:
                return Cmd(cmd)
        raise KeyError(name)

    # -------------------------------------------------------------------------- encoding

    def _raw_of(self, info: _MsgInfo, sig: Any, value: Any) -> int | float:
        where = f"{info.name}.{sig.name}"
        if isinstance(value, bool):
            value = int(value)
        if type(value) not in _PLAIN_NUMBERS and not isinstance(value, numbers.Real):
            raise EncodeError(ErrorCode.RANGE, f"{where} must be a number (got {value!r})")
        if sig.is_float:
            v = float(value)
            if (info.name, sig.name) in _FINITE and not math.isfinite(v):
                raise EncodeError(ErrorCode.RANGE, f"{where} must be finite (got {v!r})")
            if not _in_dbc_range(sig, v):
                raise EncodeError(ErrorCode.RANGE, f"{where} out of range (got {v!r})")
            return v
        if (info.name, sig.name) in _WRAPPED:
            if type(value) is not int and not isinstance(value, numbers.Integral):
                raise EncodeError(ErrorCode.RANGE, f"{where} must be an integer (got {value!r})")
            return sign_extend(int(value), sig.length)
        if _scaled(sig):
            v = float(value)
            if not math.isfinite(v) or not _in_dbc_range(sig, v):
                raise EncodeError(ErrorCode.RANGE, f"{where} out of range (got {v!r})")
            raw = _round_half_away((v - sig.offset) / sig.scale)
        else:
            if type(value) is not int and not isinstance(value, numbers.Integral):
                raise EncodeError(ErrorCode.RANGE, f"{where} must be an integer (got {value!r})")
            raw = int(value)
            if not _in_dbc_range(sig, raw):
                raise EncodeError(ErrorCode.RANGE, f"{where} out of range (got {raw!r})")
        lo, hi = _bits_range(sig)
        if not lo <= raw <= hi:
            raise EncodeError(ErrorCode.RANGE, f"{where} does not fit {sig.length} bits ({raw})")
        return raw

    def encode(self, cmd: int, signals: Mapping[str, Any], node: int = NODE_DEFAULT) -> bytes:
        """The 8 data bytes (CRC and counter included) of ``signals`` for ``node``.

        ``signals`` must hold exactly the signals of the frame's layout (the multiplexer value
        selects it), ``e2e_counter`` included and ``e2e_crc`` excluded.
        """
        if not 1 <= int(node) <= NODE_MAX:
            raise EncodeError(ErrorCode.NODE, f"node must be 1..{NODE_MAX} (got {node!r})")
        info = self._info.get(int(cmd))
        if info is None:
            raise EncodeError(ErrorCode.CMD, f"unknown command {cmd!r}")
        key: int | None = None
        if info.mux is not None:
            mv = signals.get(info.mux.name)
            if isinstance(mv, bool) or not isinstance(mv, numbers.Integral) or \
                    int(mv) not in info.layouts:
                raise EncodeError(ErrorCode.RANGE, f"{info.name}.{info.mux.name}: bad {mv!r}")
            key = int(mv)
        layout = info.layouts[key]
        names = layout.names
        if names != signals.keys():
            extra = sorted(set(signals) - names)
            missing = sorted(names - set(signals))
            raise EncodeError(ErrorCode.RANGE, f"{info.name}: signals {names}; "
                              f"unexpected {extra}, missing {missing}")
        raw = {s.name: self._raw_of(info, s, signals[s.name]) for s in layout.signals}
        raw["e2e_crc"] = 0
        data = info.msg.encode(raw, scaling=False, strict=False, padding=False)
        return e2e_protect(can_id(node, cmd), int(raw["e2e_counter"]), data)

    # -------------------------------------------------------------------------- decoding

    @staticmethod
    def classify(can_id_: int, dlc: int, node: int = NODE_DEFAULT, *, extended: bool = False,
                 remote: bool = False) -> Cmd:
        """ID, node, command and DLC checks (``fj_proto_classify``); raises DecodeError."""
        if extended or remote or not 0 <= can_id_ <= ID_MAX:
            raise DecodeError(ErrorCode.ID, f"not an 11-bit data frame: 0x{can_id_:X}")
        n, c = split_id(can_id_)
        if n == 0 or (node != NODE_ANY and n != node):
            raise DecodeError(ErrorCode.NODE, f"node {n} (expected {node or '1..63'})")
        if c not in Cmd._value2member_map_:
            raise DecodeError(ErrorCode.CMD, f"unknown command 0x{c:02X}")
        if dlc != DLC:
            raise DecodeError(ErrorCode.DLC, f"DLC {dlc} (expected {DLC})")
        return Cmd(c)

    def decode(self, can_id_: int, data: bytes | bytearray, node: int = NODE_DEFAULT, *,
               extended: bool = False, remote: bool = False) -> Frame:
        """Decode a frame without the E2E check (``fj_proto_decode``); raises DecodeError."""
        data = bytes(data)
        cmd = self.classify(can_id_, len(data), node, extended=extended, remote=remote)
        info = self._info[cmd]
        word = int.from_bytes(data, "little")
        key: int | None = None
        if info.mux is not None:
            key = info.mux_value(word)
            if key not in info.layouts or not _in_dbc_range(info.mux, key):
                raise DecodeError(ErrorCode.RANGE, f"{info.name}.{info.mux.name} = {key}")
        layout = info.layouts[key]
        if word & ~layout.mask:
            raise DecodeError(ErrorCode.RESERVED,
                              f"{info.name}: reserved bits set (0x{word & ~layout.mask:016X})")
        raw = info.msg.decode(data, scaling=False, decode_choices=False,
                              allow_truncated=False)
        out: dict[str, float | int] = {}
        for s in layout.signals:
            v = raw[s.name]
            where = f"{info.name}.{s.name}"
            if s.is_float:
                v = float(v)
                if (info.name, s.name) in _FINITE and not math.isfinite(v):
                    raise DecodeError(ErrorCode.RANGE, f"{where} is not finite")
                if not _in_dbc_range(s, v):
                    raise DecodeError(ErrorCode.RANGE, f"{where} = {v!r} out of range")
                out[s.name] = v
            elif _scaled(s):
                phys = v * s.scale + s.offset
                if not _in_dbc_range(s, phys):
                    raise DecodeError(ErrorCode.RANGE, f"{where} = {phys!r} out of range")
                out[s.name] = phys
            else:
                v = int(v)
                if (info.name, s.name) not in _WRAPPED and not _in_dbc_range(s, v):
                    raise DecodeError(ErrorCode.RANGE, f"{where} = {v} out of range")
                out[s.name] = v
        return Frame(node=split_id(can_id_)[0], cmd=cmd, name=info.name, signals=out)


# ------------------------------------------------------------------------- sender, receiver

class Sender:
    """Frames of one node with a running alive counter per command (``fj_proto_tx_t``)."""

    def __init__(self, node: int = NODE_DEFAULT, codec: Codec | None = None) -> None:
        can_id(node, 0)  # validates node
        self.node = node
        self.codec = codec if codec is not None else Codec()
        self._tx = {c: E2ESender() for c in Cmd}

    def encode(self, cmd: int, signals: Mapping[str, Any]) -> tuple[int, bytes]:
        """``(can_id, data)``; ``e2e_counter`` is supplied (and advanced only on success)."""
        tx = self._tx[Cmd(cmd)]
        data = self.codec.encode(cmd, {**signals, "e2e_counter": tx.counter}, node=self.node)
        tx.next()
        return can_id(self.node, cmd), data

    def last_counter(self, cmd: int) -> int:
        """The alive counter of the last frame sent for ``cmd`` (receivers echo it)."""
        return (self._tx[Cmd(cmd)].counter - 1) % 16

    def message(self, cmd: int, signals: Mapping[str, Any], timestamp: float = 0.0) -> Any:
        """A ``can.Message`` (python-can) of :meth:`encode`."""
        import can  # python-can only where a bus is used

        arb, data = self.encode(cmd, signals)
        return can.Message(arbitration_id=arb, data=data, is_extended_id=False,
                           timestamp=timestamp)


@dataclass(frozen=True)
class Received:
    """Outcome of :meth:`Receiver.receive`: ``frame`` is set only when ``result`` is OK."""

    result: ErrorCode
    status: E2EStatus
    frame: Frame | None = None
    detail: str = ""


class Receiver:
    """Receive pipeline of ``fj_proto_receive``: classify, E2E check, decode; all counted."""

    def __init__(self, node: int = NODE_DEFAULT, max_delta: int = 1,
                 codec: Codec | None = None) -> None:
        self.node = node
        self.codec = codec if codec is not None else Codec()
        self.e2e = {c: E2EReceiver(max_delta) for c in Cmd}
        self.count = {e: 0 for e in ErrorCode}
        """Frames by outcome: ``count[ErrorCode.OK]`` accepted, others rejected for that code."""
        self.e2e_wrong_crc = 0
        self.e2e_repeated = 0
        self.e2e_wrong_sequence = 0
        self.e2e_lost = 0

    def receive(self, can_id_: int, data: bytes | bytearray, *, extended: bool = False,
                remote: bool = False) -> Received:
        data = bytes(data)
        status = E2EStatus.NO_NEW_DATA
        try:
            cmd = self.codec.classify(can_id_, len(data), self.node, extended=extended,
                                      remote=remote)
            rx = self.e2e[cmd]
            status = rx.check(can_id_, data)
            if status is E2EStatus.WRONG_CRC:
                self.e2e_wrong_crc += 1
            elif status is E2EStatus.REPEATED:
                self.e2e_repeated += 1
            elif status is E2EStatus.WRONG_SEQUENCE:
                self.e2e_wrong_sequence += 1
            elif status is E2EStatus.OK_SOME_LOST:
                self.e2e_lost += rx.lost
            if not status.usable:
                self.count[ErrorCode.E2E] += 1
                return Received(ErrorCode.E2E, status, None, status.name)
            frame = self.codec.decode(can_id_, data, self.node)
        except DecodeError as e:
            self.count[e.code] += 1
            return Received(e.code, status, None, str(e))
        self.count[ErrorCode.OK] += 1
        return Received(ErrorCode.OK, status, frame)

    def receive_message(self, msg: Any) -> Received:
        """:meth:`receive` of a ``can.Message``."""
        return self.receive(msg.arbitration_id, msg.data, extended=bool(msg.is_extended_id),
                            remote=bool(msg.is_remote_frame) or bool(msg.is_error_frame))
