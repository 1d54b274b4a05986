"""Writes (or ``--check``s) protocol/vectors/secoc.json: MACs and frame sequences of the
authenticated-frame protocol, each step with its expected verdict (``fj_secoc.h``).

    python tests/python/secoc_vectors.py            # rewrite the file
    python tests/python/secoc_vectors.py --check    # exit 1 if the file is not what this writes

The verdicts are written here by hand, one per step, and this script fails if the Python twin
(flexjoint.can.secoc) disagrees with any; the MACs and trailers come from the twin. The C
implementation (tests/c/protocol/test_fj_secoc.c) and tests/python/test_secoc.py replay every
step of the file. Standard library and flexjoint only.
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
from pathlib import Path
from typing import Any

from flexjoint.can import secoc
from flexjoint.can.secoc import Status

PATH = Path(__file__).resolve().parents[2] / "protocol" / "vectors" / "secoc.json"
KEY = bytes.fromhex("0f1e2d3c4b5a69788796a5b4c3d2e1f0")
SENSOR, VOLTAGE, STATE_REQ = 0x022, 0x023, 0x021  # IDs of node 1's frames (protocol/README.md)
RESYNC_REQ, RESYNC = 0x7F0, 0x7F1  # resync frames (proposed, docs/authentication.md)


class Sequence:
    """One sender and one receiver under KEY; every call records a step with its expected result."""

    def __init__(self, name: str, description: str, last: int = 0, window: int = 8) -> None:
        self.tx = secoc.Sender(KEY, last)
        self.rx = secoc.Receiver(KEY, window)
        self.doc: dict[str, Any] = {
            "name": name,
            "description": description,
            "tx_last": last,
            "window": window,
            "steps": [],
        }

    def _step(self, **kw: Any) -> None:
        self.doc["steps"].append(kw)

    def protect(self, can_id: int, payload: bytes, status: Status = Status.OK) -> tuple[bytes, bytes]:
        try:
            trailer = self.tx.protect(can_id, payload)
            got = Status.OK
        except secoc.SecocError as e:
            trailer, got = b"", e.status
        assert got == status, (self.doc["name"], "protect", got, status)
        self._step(
            op="protect", can_id=can_id, payload=payload.hex(), trailer=trailer.hex(), status=status.name, last=self.tx.last
        )
        return payload, trailer

    def verify(self, can_id: int, payload: bytes, trailer: bytes, status: Status) -> None:
        got = self.rx.verify(can_id, payload, trailer)
        assert got == status, (self.doc["name"], "verify", len(self.doc["steps"]), got, status)
        self._step(
            op="verify", can_id=can_id, payload=payload.hex(), trailer=trailer.hex(), status=status.name, highest=self.rx.highest
        )

    def send(self, can_id: int, payload: bytes, status: Status = Status.OK) -> tuple[bytes, bytes]:
        frame = self.protect(can_id, payload)
        self.verify(can_id, *frame, status)
        return frame

    def challenge(self, nonce: int) -> tuple[bytes, bytes]:
        request = self.rx.challenge(nonce, RESYNC_REQ)
        self._step(op="challenge", can_id=RESYNC_REQ, nonce=nonce, payload=request[0].hex(), trailer=request[1].hex())
        return request

    def answer(self, request: tuple[bytes, bytes], status: Status = Status.OK) -> tuple[bytes, bytes]:
        try:
            resync = self.tx.answer(RESYNC_REQ, request[0], request[1], RESYNC)
            got = Status.OK
        except secoc.SecocError as e:
            resync, got = (b"", b""), e.status
        assert got == status, (self.doc["name"], "answer", got, status)
        self._step(
            op="answer",
            can_id=RESYNC_REQ,
            payload=request[0].hex(),
            trailer=request[1].hex(),
            resync_id=RESYNC,
            out=resync[0].hex(),
            out_trailer=resync[1].hex(),
            status=status.name,
            last=self.tx.last,
        )
        return resync

    def receive_resync(self, resync: tuple[bytes, bytes], status: Status) -> None:
        got = self.rx.resync(RESYNC, *resync)
        assert got == status, (self.doc["name"], "resync", got, status)
        self._step(
            op="resync",
            can_id=RESYNC,
            payload=resync[0].hex(),
            trailer=resync[1].hex(),
            status=status.name,
            highest=self.rx.highest,
        )

    def exchange(self, nonce: int) -> None:
        """The whole resync: challenge, answer, Resync received OK."""
        self.receive_resync(self.answer(self.challenge(nonce)), Status.OK)


def _flip(data: bytes, index: int, mask: int = 0x01) -> bytes:
    b = bytearray(data)
    b[index] ^= mask
    return bytes(b)


def _fv_plus(trailer: bytes, k: int) -> bytes:
    """The trailer with its 4-bit freshness field advanced by k (mod 16), the MAC kept."""
    fv = ((trailer[0] >> 4) + k) % secoc.FV_MOD
    return bytes([(fv << 4) | (trailer[0] & 0x0F)]) + trailer[1:]


def _forged_resync(freshness: int, nonce: int) -> tuple[bytes, bytes]:
    """A Resync with a valid MAC (made with the key, as only a key holder could)."""
    payload = struct.pack("<II", freshness, nonce)
    word = ((freshness % secoc.FV_MOD) << secoc.MAC_BITS) | secoc.mac(KEY, RESYNC, payload, freshness)
    return payload, struct.pack(">I", word)


def sequences() -> list[dict[str, Any]]:
    out = []
    sensor = bytes.fromhex("9c0d660812345678")
    volts = bytes.fromhex("7b0e010005000000")

    s = Sequence("not_synced_until_resync", "data frames before any resync are NOT_SYNCED; after it, in order")
    first = s.protect(SENSOR, sensor)
    s.verify(SENSOR, *first, Status.NOT_SYNCED)
    s.exchange(0x1234ABCD)
    for k in range(3):
        s.send(SENSOR, _flip(sensor, 7, k))
    s.send(VOLTAGE, volts)  # one counter per direction, whatever the ID
    out.append(s.doc)

    s = Sequence("replay_refused", "a frame accepted once is STALE when it comes again, the last one or earlier ones")
    s.exchange(7)
    frames = [s.send(SENSOR, _flip(sensor, 6, k)) for k in range(5)]
    s.verify(SENSOR, *frames[-1], Status.STALE)
    s.verify(SENSOR, *frames[1], Status.STALE)
    s.send(SENSOR, sensor)
    out.append(s.doc)

    s = Sequence(
        "lost_frames_within_window", "with window 8, up to 7 lost frames in a row are OK; 8 lost are STALE, until a resync"
    )
    s.exchange(99)
    s.send(SENSOR, sensor)
    for _ in range(7):
        s.protect(SENSOR, sensor)  # lost on the bus
    s.send(SENSOR, sensor)
    for _ in range(8):
        s.protect(SENSOR, sensor)
    s.send(SENSOR, sensor, Status.STALE)
    s.send(SENSOR, sensor, Status.STALE)  # still too far: the receiver does not move
    s.exchange(100)
    s.send(SENSOR, sensor)
    out.append(s.doc)

    s = Sequence("bad_mac_does_not_desync", "a tampered or forged frame is BAD_MAC and leaves the receiver where it was")
    s.exchange(0xCAFEF00D)
    s.send(SENSOR, sensor)
    payload, trailer = s.protect(SENSOR, sensor)
    s.verify(SENSOR, _flip(payload, 2), trailer, Status.BAD_MAC)  # a payload bit
    s.verify(VOLTAGE, payload, trailer, Status.BAD_MAC)  # another ID
    s.verify(SENSOR, payload, _flip(trailer, 3), Status.BAD_MAC)  # a MAC bit
    s.verify(SENSOR, payload, _fv_plus(trailer, 1), Status.BAD_MAC)  # the freshness (next but one)
    s.verify(SENSOR, payload[:7], trailer, Status.BAD_MAC)  # a shorter payload
    s.verify(SENSOR, payload, trailer, Status.OK)  # the real frame still passes
    s.send(SENSOR, sensor)
    out.append(s.doc)

    s = Sequence(
        "wrap_of_truncated_value",
        "the 4-bit value wraps every 16 frames; the receiver follows across the wrap and lost frames",
        last=9,
    )
    s.exchange(5)
    for k in range(20):
        frame = s.protect(SENSOR, bytes([k]) + sensor[1:])
        if k % 5 != 4:  # every fifth frame lost
            s.verify(SENSOR, *frame, Status.OK)
    out.append(s.doc)

    s = Sequence(
        "resync_rules",
        "a Resync counts only as the answer to the armed challenge, with a valid MAC, ahead of the highest accepted",
    )
    request = s.challenge(0x11111111)
    old = s.answer(request)
    s.receive_resync(_forged_resync(5, 0x22222222), Status.BAD_CHALLENGE)  # another nonce
    s.receive_resync((_flip(old[0], 0, 0x02), old[1]), Status.BAD_MAC)  # freshness changed, MAC not
    s.receive_resync((_flip(old[0], 0, 0x10), old[1]), Status.BAD_MAC)  # F + 16: the FV field agrees, the MAC not
    s.receive_resync((old[0], _flip(old[1], 0, 0x10)), Status.BAD_MAC)  # FV field not F's low bits
    s.receive_resync(old, Status.OK)
    s.receive_resync(old, Status.BAD_CHALLENGE)  # used up: no challenge armed
    s.send(SENSOR, sensor)
    s.send(SENSOR, sensor)
    s.challenge(0x33333333)
    s.receive_resync(old, Status.BAD_CHALLENGE)  # a recorded exchange does not answer a new challenge
    s.receive_resync(_forged_resync(2, 0x33333333), Status.STALE)  # behind the highest accepted (3)
    s.exchange(0x44444444)
    out.append(s.doc)

    s = Sequence("request_authenticated", "the sender answers only an authentic ResyncRequest; an old one cannot move it back")
    request = s.challenge(0xABCDEF01)
    s.answer((request[0], _flip(request[1], 2)), Status.BAD_MAC)
    s.answer((_flip(request[0], 4), request[1]), Status.BAD_MAC)  # a raised H, MAC not
    s.answer((request[0], _fv_plus(request[1], 1)), Status.BAD_MAC)  # a request carries FV 0
    s.receive_resync(s.answer(request), Status.OK)
    for _ in range(3):
        s.send(SENSOR, sensor)
    s.answer(request)  # replayed request: the counter goes on from its own last, not from H = 0
    s.send(SENSOR, sensor)
    out.append(s.doc)

    s = Sequence(
        "sender_moves_to_receiver", "a sender that restarted behind the receiver continues after the receiver's highest", last=0
    )
    s.exchange(1)
    for _ in range(4):
        s.send(SENSOR, sensor)
    s.tx.last = 0  # the sender restarted without its counter
    s.doc["steps"].append({"op": "tx_restart", "last": 0})
    s.send(SENSOR, sensor, Status.STALE)
    s.exchange(2)
    s.send(SENSOR, sensor)
    out.append(s.doc)

    s = Sequence(
        "exhausted", "the last freshness value is used once; then the sender stops and the receiver refuses", last=0xFFFFFFF0
    )
    s.exchange(3)  # Resync uses 0xFFFFFFF1
    for _ in range(14):
        s.send(SENSOR, sensor)
    s.protect(SENSOR, sensor, Status.EXHAUSTED)
    s.verify(SENSOR, *first, Status.STALE)  # nothing is newer than 2^32 - 1
    s.answer(s.challenge(4), Status.EXHAUSTED)
    out.append(s.doc)
    return out


def macs() -> list[dict[str, Any]]:
    cases = [
        (0x000, b"", 0),
        (0x021, bytes.fromhex("00"), 1),
        (0x022, bytes.fromhex("9c0d660812345678"), 0x00000010),
        (0x023, bytes.fromhex("7b0e010005000000"), 0xFFFFFFFF),
        (0x7FF, bytes(range(60)), 0x12345678),
    ]
    return [{"can_id": i, "payload": p.hex(), "freshness": f, "mac": f"0x{secoc.mac(KEY, i, p, f):07x}"} for i, p, f in cases]


def document() -> dict[str, Any]:
    return {
        "description": "Authenticated frames (firmware/protocol/fj_secoc.h): 28-bit MACs over CAN ID || payload || "
        "freshness under 'key', and sequences of one sender (initial 'tx_last') and one receiver ('window') under "
        "that key. Ops: protect (the sender's trailer, or its refusal, and its last afterwards), verify (the "
        "receiver's verdict and highest afterwards), challenge (the receiver's ResyncRequest for a nonce), answer "
        "(the sender's Resync for a request, or its refusal), resync (the receiver's verdict on a Resync), tx_restart (the "
        "sender's counter set to last). Written by tests/python/secoc_vectors.py.",
        "key": KEY.hex(),
        "macs": macs(),
        "sequences": sequences(),
    }


def render() -> str:
    return json.dumps(document(), indent=1) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the file differs from what this writes")
    args = ap.parse_args(argv)
    text = render()
    if args.check:
        if PATH.read_text() != text:
            print(f"{PATH} is not what tests/python/secoc_vectors.py writes: rerun it", file=sys.stderr)
            return 1
        return 0
    PATH.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
