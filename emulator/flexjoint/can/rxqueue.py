"""A SocketCAN receive socket that says what the kernel dropped (``flexjoint bridge``).

A listener that falls behind loses frames in its socket's receive queue, silently to python-can's
``SocketcanBus`` (which reads no ``SO_RXQ_OVFL``). This reader is a plain ``AF_CAN`` raw socket with

* ``SO_RXQ_OVFL``: every frame carries, as ancillary data, how many frames the kernel has dropped
  on this socket so far, so a gap in what was read is known to be the kernel's, and counted;
* ``CAN_RAW_FD_FRAMES``: the secured CAN FD frames as well as the classic ones;
* ``SO_TIMESTAMP``: the time each frame arrived (not when it was read, which is late in a batch);
* a large receive buffer (``SO_RCVBUFFORCE`` as root, else ``SO_RCVBUF`` up to ``rmem_max``): a
  stall of the reader of a second or more at the rate of a lockstep run;
* batch reads: after a wait for the first frame, everything already queued is read without
  waiting again (:meth:`RxQueue.read`).
"""

from __future__ import annotations

import select
import socket
import struct
from typing import NamedTuple

from flexjoint.can.link import CANFD_FRAME, unpack_frame

SO_TIMESTAMP, SO_RXQ_OVFL, SO_RCVBUFFORCE = 29, 40, 33  # <asm-generic/socket.h>
TIMEVAL = struct.Struct("@ll")
DROPS = struct.Struct("@I")
SO_MEMINFO, SK_MEMINFO_DROPS = 55, 8  # <linux/sock_diag.h>: u32 sk_meminfo[SK_MEMINFO_VARS]
MEMINFO = struct.Struct("@9I")
RCVBUF_BYTES = 8 << 20
"""Receive buffer asked for: at about 1 KiB of kernel memory per queued frame, several thousand
frames, over a second of a lockstep run's 3,400 frames/s."""
BATCH = 512  # frames read at most per call of read()


class RxFrame(NamedTuple):
    """One frame read: arrival time (s, the kernel's clock), ID, data, flags, and the socket's
    cumulative kernel drop count when it was queued."""

    timestamp: float
    can_id: int
    data: bytes
    extended: bool
    remote: bool  # a remote or error frame (never one of ours)
    dropped: int


class RxQueue:
    """A raw CAN socket on ``channel`` for reading only; ``dropped`` is the kernel's count of frames
    it could not queue for this socket since it was opened; ``rcvbuf`` the buffer size granted."""

    def __init__(self, channel: str, rcvbuf: int = RCVBUF_BYTES) -> None:
        self.channel = channel
        self.sock = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, SO_RXQ_OVFL, 1)
            self.sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMP, 1)
            try:
                self.sock.setsockopt(socket.SOL_SOCKET, SO_RCVBUFFORCE, rcvbuf)  # root: beyond rmem_max
            except PermissionError:
                self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
            self.rcvbuf = self.sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
            self.sock.setsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FD_FRAMES, 1)  # the secured frames too
            self.sock.bind((channel,))
        except OSError:
            self.sock.close()
            raise
        self.dropped = 0
        self._anc = socket.CMSG_SPACE(TIMEVAL.size) + socket.CMSG_SPACE(DROPS.size)

    def read(self, timeout: float) -> list[RxFrame]:
        """The frames queued now, waiting up to ``timeout`` s for the first; at most ``BATCH``."""
        if not select.select([self.sock], [], [], max(timeout, 0.0))[0]:
            return []
        frames: list[RxFrame] = []
        while len(frames) < BATCH:
            try:
                raw, anc, _flags, _addr = self.sock.recvmsg(CANFD_FRAME.size, self._anc, socket.MSG_DONTWAIT)
            except BlockingIOError:
                break
            frame = unpack_frame(raw)
            if frame is None:
                continue
            stamp = 0.0
            for level, kind, value in anc:
                if level == socket.SOL_SOCKET and kind == SO_TIMESTAMP and len(value) >= TIMEVAL.size:
                    sec, usec = TIMEVAL.unpack_from(value)
                    stamp = sec + usec * 1e-6
                elif level == socket.SOL_SOCKET and kind == SO_RXQ_OVFL and len(value) >= DROPS.size:
                    self.dropped = DROPS.unpack_from(value)[0]
            frames.append(RxFrame(stamp, frame.can_id, frame.data, frame.extended, frame.remote, self.dropped))
        return frames

    def kernel_drops(self) -> int:
        """The kernel's drop count now (``SO_MEMINFO``), also of drops after the last frame read; the
        count of the last frame read where that option is missing."""
        try:
            info = self.sock.getsockopt(socket.SOL_SOCKET, SO_MEMINFO, MEMINFO.size)
        except OSError:
            return self.dropped
        if len(info) < MEMINFO.size:
            return self.dropped
        self.dropped = max(self.dropped, MEMINFO.unpack(info)[SK_MEMINFO_DROPS])
        return self.dropped

    def shutdown(self) -> None:
        """Closes the socket (python-can's name for it)."""
        self.sock.close()
