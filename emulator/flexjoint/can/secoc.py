"""Authenticated CAN frames (SecOC style) in Python: SipHash-2-4, the truncated MAC, the freshness
manager.

The twin of ``firmware/protocol/fj_siphash.h`` and ``fj_secoc.h``: the same MAC, trailer layout,
statuses (:class:`Status`, the numbers of ``fj_secoc_status_t``) and checks in the same order;
``protocol/vectors/siphash.json`` (the published vectors) and ``protocol/vectors/secoc.json``
(MACs and frame sequences with the expected verdict of every step) are run by both. The design,
threat model and lengths are in ``docs/authentication.md``.

* :func:`siphash24`: SipHash-2-4 as Aumasson and Bernstein's paper specifies it (16-byte key,
  64-bit result; the reference implementation's 8 output bytes are its little-endian bytes).
* :func:`mac`: the 28-bit MAC over CAN ID (2 bytes LE) || payload || freshness (4 bytes LE).
* :class:`Sender` and :class:`Receiver`: one direction's 32-bit freshness counter, the 4-byte
  trailer (4 bits of freshness, 28 of MAC), reconstruction within a window, and the resync
  (:meth:`Receiver.challenge`, :meth:`Sender.answer`, :meth:`Receiver.resync`).

Example::

    tx, rx = Sender(key), Receiver(key, window=8)
    request = rx.challenge(nonce=0x1234, request_id=0x7F0)
    resync = tx.answer(0x7F0, *request, resync_id=0x7F1)
    rx.resync(0x7F1, *resync)             # Status.OK
    trailer = tx.protect(0x021, payload)
    rx.verify(0x021, payload, trailer)    # Status.OK; the same frame again: Status.STALE
"""

from __future__ import annotations

import struct
from enum import IntEnum

__all__ = [
    "KEY_BYTES",
    "FV_BITS",
    "MAC_BITS",
    "TRAILER_BYTES",
    "MAX_PAYLOAD",
    "RESYNC_BYTES",
    "WINDOW_MAX",
    "Status",
    "SecocError",
    "siphash24",
    "mac",
    "Sender",
    "Receiver",
]

KEY_BYTES = 16
FV_BITS = 4
FV_MOD = 1 << FV_BITS
MAC_BITS = 28
MAC_MASK = (1 << MAC_BITS) - 1
TRAILER_BYTES = 4
MAX_PAYLOAD = 60
RESYNC_BYTES = 8
WINDOW_MAX = 16
U32_MAX = 0xFFFFFFFF
_M64 = 0xFFFFFFFFFFFFFFFF


class Status(IntEnum):
    """``fj_secoc_status_t``."""

    OK = 0
    BAD_MAC = 1
    STALE = 2
    NOT_SYNCED = 3
    BAD_LENGTH = 4
    BAD_CHALLENGE = 5
    EXHAUSTED = 6


class SecocError(ValueError):
    """A sender could not secure a frame; ``status`` says why (BAD_LENGTH, BAD_MAC, EXHAUSTED)."""

    def __init__(self, status: Status, message: str) -> None:
        super().__init__(message)
        self.status = status


# ------------------------------------------------------------------------------------ SipHash


def _rotl(x: int, b: int) -> int:
    return ((x << b) | (x >> (64 - b))) & _M64


def _sipround(v: list[int]) -> None:
    v0, v1, v2, v3 = v
    v0 = (v0 + v1) & _M64
    v1 = _rotl(v1, 13) ^ v0
    v0 = _rotl(v0, 32)
    v2 = (v2 + v3) & _M64
    v3 = _rotl(v3, 16) ^ v2
    v0 = (v0 + v3) & _M64
    v3 = _rotl(v3, 21) ^ v0
    v2 = (v2 + v1) & _M64
    v1 = _rotl(v1, 17) ^ v2
    v2 = _rotl(v2, 32)
    v[:] = [v0, v1, v2, v3]


def siphash24(key: bytes, msg: bytes) -> int:
    """SipHash-2-4 of ``msg`` under the 16-byte ``key``, as a 64-bit integer."""
    if len(key) != KEY_BYTES:
        raise ValueError(f"a SipHash key has {KEY_BYTES} bytes, not {len(key)}")
    k0, k1 = struct.unpack("<QQ", key)
    v: list[int] = [k0 ^ 0x736F6D6570736575, k1 ^ 0x646F72616E646F6D, k0 ^ 0x6C7967656E657261, k1 ^ 0x7465646279746573]
    tail = len(msg) % 8
    words = [int.from_bytes(msg[i : i + 8], "little") for i in range(0, len(msg) - tail, 8)]
    words.append(int.from_bytes(msg[len(msg) - tail :], "little") | ((len(msg) & 0xFF) << 56))
    for m in words:
        v[3] ^= m
        _sipround(v)
        _sipround(v)
        v[0] ^= m
    v[2] ^= 0xFF
    for _ in range(4):
        _sipround(v)
    return v[0] ^ v[1] ^ v[2] ^ v[3]


# ------------------------------------------------------------------------------------ frames


def mac(key: bytes, can_id: int, payload: bytes, freshness: int) -> int:
    """``fj_secoc_mac``: the 28 most significant bits of SipHash-2-4 over the data to authenticate."""
    if len(payload) > MAX_PAYLOAD:
        raise SecocError(Status.BAD_LENGTH, f"a secured payload has at most {MAX_PAYLOAD} bytes, not {len(payload)}")
    msg = struct.pack("<H", can_id & 0xFFFF) + bytes(payload) + struct.pack("<I", freshness & U32_MAX)
    return siphash24(key, msg) >> (64 - MAC_BITS)


def _trailer(freshness: int, tag: int) -> bytes:
    return struct.pack(">I", ((freshness % FV_MOD) << MAC_BITS) | (tag & MAC_MASK))


def _trailer_word(trailer: bytes) -> int:
    if len(trailer) != TRAILER_BYTES:
        raise SecocError(Status.BAD_LENGTH, f"a trailer has {TRAILER_BYTES} bytes, not {len(trailer)}")
    return int(struct.unpack(">I", trailer)[0])


class Sender:
    """One direction's sender (``fj_secoc_tx_t``): the next frame uses freshness ``last + 1``."""

    def __init__(self, key: bytes, last: int = 0) -> None:
        if len(key) != KEY_BYTES:
            raise ValueError(f"a key has {KEY_BYTES} bytes, not {len(key)}")
        self._key = bytes(key)
        self.last = last & U32_MAX

    @property
    def key(self) -> bytes:
        return self._key

    def protect(self, can_id: int, payload: bytes) -> bytes:
        """The 4-byte trailer of the next secured frame; :class:`SecocError` if it cannot be sent."""
        if len(payload) > MAX_PAYLOAD:
            raise SecocError(Status.BAD_LENGTH, f"a secured payload has at most {MAX_PAYLOAD} bytes")
        if self.last == U32_MAX:
            raise SecocError(Status.EXHAUSTED, "the freshness counter is exhausted: provision a new key")
        self.last += 1
        return _trailer(self.last, mac(self._key, can_id, payload, self.last))

    def answer(self, request_id: int, request: bytes, request_trailer: bytes, resync_id: int) -> tuple[bytes, bytes]:
        """The Resync frame (payload, trailer) answering an authentic ResyncRequest."""
        if len(request) != RESYNC_BYTES or len(request_trailer) != TRAILER_BYTES:
            raise SecocError(Status.BAD_LENGTH, f"a ResyncRequest has {RESYNC_BYTES} bytes and a {TRAILER_BYTES}-byte trailer")
        word = _trailer_word(request_trailer)
        if (word >> MAC_BITS) != 0 or (word & MAC_MASK) != mac(self._key, request_id, request, 0):
            raise SecocError(Status.BAD_MAC, "the ResyncRequest is not authentic")
        nonce, highest = struct.unpack("<II", request)
        start = max(highest, self.last)
        if start == U32_MAX:
            raise SecocError(Status.EXHAUSTED, "the freshness counter is exhausted: provision a new key")
        self.last = start + 1
        resync = struct.pack("<II", self.last, nonce)
        return resync, _trailer(self.last, mac(self._key, resync_id, resync, self.last))


class Receiver:
    """One direction's receiver (``fj_secoc_rx_t``); the table of verdicts is in ``fj_secoc.h``."""

    def __init__(self, key: bytes, window: int = 8) -> None:
        if len(key) != KEY_BYTES:
            raise ValueError(f"a key has {KEY_BYTES} bytes, not {len(key)}")
        self._key = bytes(key)
        self.window = min(max(int(window), 1), WINDOW_MAX)
        self.highest = 0
        self.nonce = 0
        self.synced = False
        self.armed = False
        self.status = Status.NOT_SYNCED

    @property
    def key(self) -> bytes:
        return self._key

    def _verify(self, can_id: int, payload: bytes, trailer: bytes) -> Status:
        if len(trailer) != TRAILER_BYTES or len(payload) > MAX_PAYLOAD:
            return Status.BAD_LENGTH
        if not self.synced:
            return Status.NOT_SYNCED
        word = _trailer_word(trailer)
        delta = (((word >> MAC_BITS) - (self.highest + 1)) % FV_MOD) + 1
        if delta > self.window or self.highest > U32_MAX - delta:
            return Status.STALE
        freshness = self.highest + delta
        if (word & MAC_MASK) != mac(self._key, can_id, payload, freshness):
            return Status.BAD_MAC
        self.highest = freshness
        return Status.OK

    def verify(self, can_id: int, payload: bytes, trailer: bytes) -> Status:
        """Checks one secured frame; only OK changes the state."""
        self.status = self._verify(can_id, bytes(payload), bytes(trailer))
        return self.status

    def challenge(self, nonce: int, request_id: int) -> tuple[bytes, bytes]:
        """Arms ``nonce`` and returns the ResyncRequest (payload, trailer)."""
        self.nonce = nonce & U32_MAX
        self.armed = True
        request = struct.pack("<II", self.nonce, self.highest if self.synced else 0)
        return request, _trailer(0, mac(self._key, request_id, request, 0))

    def _resync(self, resync_id: int, resync: bytes, trailer: bytes) -> Status:
        if len(resync) != RESYNC_BYTES or len(trailer) != TRAILER_BYTES:
            return Status.BAD_LENGTH
        freshness, nonce = struct.unpack("<II", resync)
        if not self.armed or nonce != self.nonce:
            return Status.BAD_CHALLENGE
        word = _trailer_word(trailer)
        if (word >> MAC_BITS) != freshness % FV_MOD or (word & MAC_MASK) != mac(self._key, resync_id, resync, freshness):
            return Status.BAD_MAC
        if self.synced and freshness <= self.highest:
            return Status.STALE
        self.highest, self.synced, self.armed = freshness, True, False
        return Status.OK

    def resync(self, resync_id: int, resync: bytes, trailer: bytes) -> Status:
        """Checks a Resync frame against the armed challenge."""
        self.status = self._resync(resync_id, bytes(resync), bytes(trailer))
        return self.status
