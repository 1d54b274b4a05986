"""The emulator's CAN link: send and receive ``(can_id, data)`` on a python-can bus, cheaply.

python-can opens, binds and filters the bus (any interface: ``socketcan``, ``virtual``, the
in-process ``SimBus``). On a SocketCAN bus the hot path then uses the bus's own raw socket
directly: the frames of one period in one ``sendmmsg`` (:meth:`Link.send_all`: a drive woken by
the first frame would otherwise run twice per period), and per received frame one ``select`` plus one ``recv`` with a
precise timeout (:meth:`Link.recv`), or a single blocking ``recv`` whose timeout the kernel keeps
(``SO_RCVTIMEO``, coarse: a few milliseconds) for waits that only need a bound (:meth:`Link.wait`).
``SocketcanBus.send`` adds a ``select``, ``time.time()`` calls and a ``Message`` object per frame,
and ``recv`` a ``recvmsg`` with ancillary data: inside a User-Mode Linux guest, where every system
call costs tens of microseconds (docs/vcan.md), that is what kept a Python emulator from holding a
1 kHz schedule. Other buses go through python-can's ``send``/``recv`` unchanged.
"""

from __future__ import annotations

import ctypes
import select
import socket
import struct
from collections import deque
from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol

CAN_FRAME = struct.Struct("=IB3x8s")  # struct can_frame: can_id, can_dlc, pad, res0, res1, data[8]
CANFD_FRAME = struct.Struct("=IBB2x64s")  # struct canfd_frame: can_id, len, flags, res0, res1, data[64]
CAN_EFF_FLAG, CAN_RTR_FLAG, CAN_ERR_FLAG = 0x80000000, 0x40000000, 0x20000000
CANFD_BRS, CANFD_FDF = 0x01, 0x04  # bit-rate switching; a CAN FD frame (linux/can.h)
CLASSIC_MAX = 8  # data bytes of a classic frame: longer ones (the secured frames, 12) go as CAN FD with BRS


def pack_frame(can_id: int, data: bytes) -> bytes:
    """One frame as the kernel takes it: ``struct can_frame`` (up to 8 bytes), else ``struct
    canfd_frame`` with bit-rate switching (a socket with CAN_RAW_FD_FRAMES, python-can ``fd=True``)."""
    if len(data) <= CLASSIC_MAX:
        return CAN_FRAME.pack(can_id, len(data), data)
    return CANFD_FRAME.pack(can_id, len(data), CANFD_BRS | CANFD_FDF, data)


class Received(NamedTuple):
    can_id: int
    data: bytes
    extended: bool
    remote: bool  # a remote or error frame (never one of ours)


def unpack_frame(raw: bytes) -> Received | None:
    """A datagram of a raw CAN socket: ``struct can_frame`` (16 bytes: its DLC, at most 8 bytes of
    data) or, on a socket with CAN_RAW_FD_FRAMES, ``struct canfd_frame`` (72 bytes: its length); any
    other size is no frame (None)."""
    if len(raw) == CANFD_FRAME.size:
        can_id, length, _flags, data = CANFD_FRAME.unpack(raw)
    elif len(raw) == CAN_FRAME.size:
        can_id, length, data = CAN_FRAME.unpack(raw)
    else:
        return None
    extended = bool(can_id & CAN_EFF_FLAG)
    return Received(
        can_id & (0x1FFFFFFF if extended else 0x7FF),
        data[: min(length, len(data))],
        extended,
        bool(can_id & (CAN_RTR_FLAG | CAN_ERR_FLAG)),
    )


class Link(Protocol):
    """What the emulator needs from a bus."""

    def send(self, can_id: int, data: bytes) -> None: ...

    def send_all(self, frames: Sequence[tuple[int, bytes]]) -> None:
        """Sends the frames in order, at once where the bus can."""
        ...

    def recv(self, timeout: float) -> Received | None:
        """The next frame within ``timeout`` s (to within the timer slack), else None."""
        ...

    def wait(self, bound: float) -> Received | None:
        """The next frame, or None after roughly ``bound`` s (coarse; cheaper than :meth:`recv`)."""
        ...

    def pending(self) -> bool:
        """A frame is already waiting (read before a timeout is declared)."""
        ...


class BusLink:
    """Any python-can bus, through ``send``/``recv``."""

    def __init__(self, bus: Any) -> None:
        import can

        self.bus = bus
        self._message = can.Message

    def send(self, can_id: int, data: bytes) -> None:
        fd = len(data) > CLASSIC_MAX
        self.bus.send(self._message(arbitration_id=can_id, data=data, is_extended_id=False, is_fd=fd, bitrate_switch=fd))

    def send_all(self, frames: Sequence[tuple[int, bytes]]) -> None:
        for can_id, data in frames:
            self.send(can_id, data)

    def recv(self, timeout: float) -> Received | None:
        msg = self.bus.recv(timeout)
        if msg is None:
            return None
        return Received(
            msg.arbitration_id, bytes(msg.data), bool(msg.is_extended_id), bool(msg.is_remote_frame) or bool(msg.is_error_frame)
        )

    def wait(self, bound: float) -> Received | None:
        return self.recv(bound)

    def pending(self) -> bool:
        count = getattr(self.bus, "pending", None)
        return bool(count()) if callable(count) else False


class RawSocketLink:
    """The raw ``AF_CAN`` socket of a python-can ``SocketcanBus`` (filters set by python-can apply)."""

    def __init__(self, sock: socket.socket) -> None:
        sock.setblocking(True)  # blocking reads, bounded by SO_RCVTIMEO (wait) or after select (recv)
        self.sock = sock
        self._wait = [sock]
        self._bound = -1.0  # SO_RCVTIMEO now set on the socket, s
        self._unread: deque[Received] = deque()  # frames read elsewhere, to be read first (unread)

    def bound(self, seconds: float) -> None:
        """Sets the socket's SO_RCVTIMEO (the bound of :meth:`wait`, and of a compiled reader's
        blocking reads on the same socket: ``runs.lockstep``), unless it is set already."""
        seconds = max(seconds, 1e-3)  # 0 would mean "forever"
        if seconds != self._bound:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, struct.pack("ll", int(seconds), int(seconds % 1.0 * 1e6)))
            self._bound = seconds

    def unread(self, frames: Sequence[Received]) -> None:
        """Frames read from the socket elsewhere and not handled (``runs.lockstep``): the next
        reads return them first, in order."""
        self._unread.extend(frames)

    def wait(self, bound: float) -> Received | None:
        if self._unread:
            return self._unread.popleft()
        self.bound(bound)
        try:
            return self._read()
        except (BlockingIOError, TimeoutError):
            return None

    def send(self, can_id: int, data: bytes) -> None:
        self.sock.send(pack_frame(can_id, data))

    def send_all(self, frames: Sequence[tuple[int, bytes]]) -> None:
        if len(frames) > 1 and _SENDMMSG.call is not None and len(frames) <= _SENDMMSG.capacity:
            for i, (can_id, data) in enumerate(frames):
                _SENDMMSG.put(i, pack_frame(can_id, data))
            sent = _SENDMMSG.call(self.sock.fileno(), _SENDMMSG.headers, len(frames), 0)
            if sent == len(frames):
                return
            frames = frames[max(sent, 0) :]  # the rest one by one (raises on a real error)
        for can_id, data in frames:
            self.send(can_id, data)

    def recv(self, timeout: float) -> Received | None:
        if self._unread:
            return self._unread.popleft()
        if not select.select(self._wait, [], [], max(timeout, 0.0))[0]:
            return None
        return self._read()

    def _read(self) -> Received | None:
        return unpack_frame(self.sock.recv(CANFD_FRAME.size))

    def pending(self) -> bool:
        return bool(self._unread) or bool(select.select(self._wait, [], [], 0.0)[0])


class _Iovec(ctypes.Structure):
    _fields_ = [("base", ctypes.c_void_p), ("len", ctypes.c_size_t)]


class _MsgHdr(ctypes.Structure):  # struct msghdr
    _fields_ = [
        ("name", ctypes.c_void_p),
        ("namelen", ctypes.c_uint32),
        ("iov", ctypes.POINTER(_Iovec)),
        ("iovlen", ctypes.c_size_t),
        ("control", ctypes.c_void_p),
        ("controllen", ctypes.c_size_t),
        ("flags", ctypes.c_int),
    ]


class _MMsgHdr(ctypes.Structure):  # struct mmsghdr
    _fields_ = [("hdr", _MsgHdr), ("len", ctypes.c_uint)]


class _Sendmmsg:
    """libc ``sendmmsg`` (Linux) over a fixed buffer of ``capacity`` CAN frames (Python has none),
    each slot as large as a CAN FD frame; a slot's iov length is its frame's (:meth:`put`)."""

    capacity = 8

    def __init__(self) -> None:
        self.buffer = ctypes.create_string_buffer(CANFD_FRAME.size * self.capacity)
        self.iov = (_Iovec * self.capacity)()
        self.headers = (_MMsgHdr * self.capacity)()
        base = ctypes.addressof(self.buffer)
        for i in range(self.capacity):
            self.iov[i].base, self.iov[i].len = base + i * CANFD_FRAME.size, CAN_FRAME.size
            self.headers[i].hdr.iov, self.headers[i].hdr.iovlen = ctypes.pointer(self.iov[i]), 1

        try:
            self.call: Any = ctypes.CDLL(None, use_errno=True).sendmmsg
        except (OSError, AttributeError):
            self.call = None

    def put(self, i: int, frame: bytes) -> None:
        """Frame i of the next call: ``pack_frame``'s bytes (16 classic, 72 CAN FD)."""
        ctypes.memmove(ctypes.addressof(self.buffer) + i * CANFD_FRAME.size, frame, len(frame))
        self.iov[i].len = len(frame)


_SENDMMSG = _Sendmmsg()


def link_for(bus: Any) -> Link:
    """The cheapest link for ``bus``: its raw socket when it is a SocketCAN bus; a socket itself (one
    of datagrams in the raw CAN socket's layout, as tests/python/test_lockstep_compiled.py pairs one
    with an in-process drive) as it is."""
    if isinstance(bus, socket.socket):
        return RawSocketLink(bus)
    sock = getattr(bus, "socket", None)
    if type(bus).__name__ == "SocketcanBus" and isinstance(sock, socket.socket):
        return RawSocketLink(sock)
    return BusLink(bus)
