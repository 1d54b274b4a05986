"""The host's end of one drive's authenticated frames (docs/authentication.md): the freshness of both
directions under one pre-shared key, as ``firmware/drive/fj_drive.c`` keeps the drive's end.

* host -> drive: one :class:`flexjoint.can.secoc.Sender` for every frame the host sends (Sync,
  StateRequest, Sensor, SensorAux, Reference, ParamRequest: the emulator and the master are one
  sender), :meth:`Session.protect` appends the trailer; the drive challenges it with
  DriveResyncRequest, which :meth:`Session.accept` answers (HostResync);
* drive -> host: one :class:`flexjoint.can.secoc.Receiver`, :meth:`Session.accept` verifies every
  secured frame of the drive and hands on its payload; :meth:`Session.challenge` is the
  HostResyncRequest that the DriveResync answer syncs it with.

Every frame the session refuses is counted by its verdict (``counts``: ``BAD_MAC``, ``STALE``,
``NOT_SYNCED``, ``BAD_LENGTH``, ``BAD_CHALLENGE``), and nothing refused changes any freshness.
Pure Python, no I/O: :class:`flexjoint.can.client.DriveClient` sends what the session returns.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field

from flexjoint.can import protocol as proto
from flexjoint.can import secoc

__all__ = ["WINDOW", "Accepted", "Session", "read_key", "KeyFileError"]

WINDOW = 8
"""The drive's frames may come this many freshness values ahead (as the drive's window for ours):
up to 7 lost in a row are absorbed, a replay of the last 8 is STALE."""


class KeyFileError(ValueError):
    """A key file that must not be used: its one-line reason."""


def read_key(path: str | os.PathLike[str]) -> bytes:
    """The 16 bytes of a key file, as ``fj-drive --key`` reads it: a regular file of exactly 16 bytes,
    neither group- nor world-accessible (mode 0600 or stricter). :class:`KeyFileError` says why not."""
    name = os.fspath(path)
    try:
        fd = os.open(name, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError as err:
        raise KeyFileError(f"key file {name}: {err.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f"key file {name}: not a regular file")
        if st.st_mode & 0o077:
            raise KeyFileError(
                f"key file {name}: mode {st.st_mode & 0o777:04o}, readable or writable by others than its owner (chmod 600 {name})"
            )
        key = os.read(fd, secoc.KEY_BYTES + 1)
    finally:
        os.close(fd)
    if len(key) != secoc.KEY_BYTES:
        size = f"{len(key)} bytes" if len(key) < secoc.KEY_BYTES else f"more than {secoc.KEY_BYTES} bytes"
        raise KeyFileError(f"key file {name}: {size}; a key file holds exactly {secoc.KEY_BYTES}")
    return key


@dataclass(frozen=True)
class Accepted:
    """What :meth:`Session.accept` made of a frame: ``payload`` (the 8 bytes for the codec) when it
    verified or needs no verifying; ``replies`` to send (a HostResync); ``verdict`` the refusal's
    ``secoc.Status`` name, or "" when none."""

    payload: bytes | None
    replies: list[tuple[int, bytes]] = field(default_factory=list)
    verdict: str = ""


class Session:
    """Both directions of drive ``node``'s authenticated frames under ``key`` (16 bytes)."""

    def __init__(self, node: int, key: bytes) -> None:
        self.node = node
        self.tx = secoc.Sender(key)
        self.rx = secoc.Receiver(key, WINDOW)
        self.counts: dict[str, int] = {}
        """Frames of the drive refused, by verdict (``secoc.Status`` names)."""
        self.answered = 0
        """DriveResyncRequests answered (the drive's receiver syncs on each)."""

    @property
    def synced(self) -> bool:
        """The drive's frames can be verified (a DriveResync was accepted)."""
        return self.rx.synced

    def protect(self, can_id: int, data: bytes) -> bytes:
        """``data`` of one of our frames, with its trailer when its command is secured."""
        if not proto.secured(can_id & proto.CMD_MASK):
            return data
        return data + self.tx.protect(can_id, data)

    def challenge(self) -> tuple[int, bytes]:
        """A HostResyncRequest, arming a fresh nonce (``os.urandom``), or again with the armed one
        while its answer is outstanding: on a loaded host the drive's answer to one copy can come
        after the next copy is sent, and must still match (a fresh nonce per copy refused every late
        answer as BAD_CHALLENGE, and a real-time session never got set up). The nonce is used up
        by the answer that syncs us; a recorded answer matches no later session's nonce."""
        request_id = proto.can_id(self.node, proto.CMD_HOST_RESYNC_REQUEST)
        nonce = self.rx.nonce if self.rx.armed else int.from_bytes(os.urandom(4), "little")
        payload, trailer = self.rx.challenge(nonce, request_id)
        return request_id, payload + trailer

    def _refused(self, status: secoc.Status) -> Accepted:
        self.counts[status.name] = self.counts.get(status.name, 0) + 1
        return Accepted(None, [], status.name)

    def accept(self, can_id: int, data: bytes) -> Accepted:
        """One frame from the bus: a resync frame of the drive is answered or checked; a secured frame
        of the drive is verified and its payload handed on; anything else (another node's, a command
        that is not secured) goes to the codec as it is, to be checked there."""
        node, cmd = proto.split_id(can_id)
        if node != self.node or can_id > proto.ID_MAX:
            return Accepted(data)
        split = proto.DLC
        if cmd == proto.CMD_DRIVE_RESYNC_REQUEST:
            if len(data) != proto.FD_LENGTH:
                return self._refused(secoc.Status.BAD_LENGTH)
            answer_id = proto.can_id(self.node, proto.CMD_HOST_RESYNC)
            try:
                payload, trailer = self.tx.answer(can_id, data[:split], data[split:], answer_id)
            except secoc.SecocError as err:
                return self._refused(err.status)
            self.answered += 1
            return Accepted(None, [(answer_id, payload + trailer)])
        if cmd == proto.CMD_DRIVE_RESYNC:
            if len(data) != proto.FD_LENGTH:
                return self._refused(secoc.Status.BAD_LENGTH)
            status = self.rx.resync(can_id, data[:split], data[split:])
            return Accepted(None) if status is secoc.Status.OK else self._refused(status)
        if cmd in proto.RESYNC_CMDS or not proto.secured(cmd):
            return Accepted(data)  # ours (another device claims the node), or Telemetry: the codec's
        if len(data) != proto.FD_LENGTH:
            return self._refused(secoc.Status.BAD_LENGTH)
        status = self.rx.verify(can_id, data[:split], data[split:])
        return Accepted(data[:split]) if status is secoc.Status.OK else self._refused(status)
