"""Property tests of the Python receivers (issue 14): random identifiers, lengths, bytes and sequences
through the codec (``can/protocol.py``), the raw-socket link (``can/link.py``), the emulator's receive
path (``runs/emulator.py``) and the bridge (``lcm/bridge.py``). They never raise anything but the
documented errors, never accept a frame whose E2E CRC is wrong, and the emulator never applies a
voltage from a frame it rejected. The C decoders are fuzzed with libFuzzer (tests/fuzz)."""

from __future__ import annotations

import copy
import socket
from collections import deque
from typing import Any

import can
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexjoint.can import link
from flexjoint.can import protocol as proto
from flexjoint.lcm.bridge import Bridge
from flexjoint.runs import scenario
from flexjoint.runs.emulator import Counters, Emulator

SETTINGS = settings(max_examples=200, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
CODEC = proto.Codec()
NODE = proto.NODE_DEFAULT

ids = st.one_of(
    st.integers(0, proto.ID_MAX),  # every 11-bit identifier
    st.builds(lambda cmd, node: proto.can_id(node, cmd), st.sampled_from(list(proto.Cmd)), st.just(NODE)),  # ours
    st.integers(0, 0xFFFFFFFF),  # flag bits and extended identifiers too
)
payloads = st.binary(min_size=0, max_size=16)


def _valid(cmd: proto.Cmd) -> tuple[int, bytes]:
    """A frame of ours as the drive or the emulator sends it (E2E counter and CRC right)."""
    signals = {
        proto.Cmd.VOLTAGE_CMD: {"active": 1, "voltage": 1.25, "step": 7, "sensor_counter": 3},
    }[cmd]
    return proto.Sender(NODE, CODEC).encode(cmd, signals)


def _protected(can_id: int, data: bytes) -> bytes:
    """``data`` with its E2E CRC made right (so that the checks after it are reached)."""
    return bytes([proto.e2e_crc(can_id, data), *data[1:]]) if len(data) >= 2 else data


frames = st.one_of(
    st.tuples(ids, payloads),
    st.tuples(ids, payloads).map(lambda f: (f[0], _protected(f[0] & proto.ID_MAX, f[1]))),
)


@SETTINGS
@given(st.lists(st.tuples(frames, st.booleans(), st.booleans()), max_size=40))
def test_the_receiver_classifies_every_frame_and_accepts_only_right_crcs(
    sequence: list[tuple[tuple[int, bytes], bool, bool]],
) -> None:
    rx = proto.Receiver(NODE, max_delta=3, codec=CODEC)
    for (can_id, data), extended, remote in sequence:
        got = rx.receive(can_id, data, extended=extended, remote=remote)
        assert isinstance(got.result, proto.ErrorCode) and isinstance(got.status, proto.E2EStatus)
        assert (got.frame is not None) == (got.result == proto.ErrorCode.OK)
        if got.frame is not None:
            assert not extended and not remote and len(data) == proto.DLC and 0 <= can_id <= proto.ID_MAX
            assert proto.e2e_crc(can_id, data) == data[0]  # never a wrong CRC
            assert got.status.usable and got.frame.node == NODE and got.frame.can_id == can_id
    assert sum(rx.count.values()) == len(sequence)  # every frame counted once


@SETTINGS
@given(frames)
def test_decode_raises_only_decode_errors_and_what_it_decodes_reencodes(frame: tuple[int, bytes]) -> None:
    can_id, data = frame
    try:
        decoded = CODEC.decode(can_id, data, proto.NODE_ANY)
    except proto.DecodeError as err:
        assert isinstance(err.code, proto.ErrorCode) and err.code != proto.ErrorCode.OK
        return
    again = CODEC.encode(decoded.cmd, decoded.signals, node=decoded.node)
    assert again[1:] == data[1:]  # the same bits (byte 0, the CRC, is computed by encode)


class _Socket:
    """What RawSocketLink reads from: recv gives the next datagram."""

    def __init__(self, datagrams: list[bytes]) -> None:
        self.datagrams = deque(datagrams)

    def setblocking(self, flag: bool) -> None:
        pass

    def recv(self, size: int) -> bytes:
        return self.datagrams.popleft()[:size]


@SETTINGS
@given(
    st.lists(
        st.one_of(
            st.binary(min_size=0, max_size=link.CANFD_FRAME.size + 8),
            st.binary(min_size=link.CAN_FRAME.size, max_size=link.CAN_FRAME.size),
            st.binary(min_size=link.CANFD_FRAME.size, max_size=link.CANFD_FRAME.size),
        ),
        min_size=1,
        max_size=10,
    )
)
def test_the_raw_socket_link_reads_any_datagram_as_a_frame_or_nothing(datagrams: list[bytes]) -> None:
    """A classic frame's 16 bytes (at most 8 of data) or a CAN FD frame's 72 (at most 64), else nothing."""
    sock = _Socket(datagrams)
    raw = link.RawSocketLink(sock)  # type: ignore[arg-type]  # a duck: what the link calls on a socket
    for datagram in datagrams:
        got = raw._read()
        datagram = datagram[: link.CANFD_FRAME.size]  # what one recv of a CAN FD frame's size reads
        if len(datagram) not in (link.CAN_FRAME.size, link.CANFD_FRAME.size):
            assert got is None
            continue
        assert got is not None and len(got.data) <= (8 if len(datagram) == link.CAN_FRAME.size else 64)
        assert len(got.data) == min(datagram[4], 8 if len(datagram) == link.CAN_FRAME.size else 64)
        assert 0 <= got.can_id <= (0x1FFFFFFF if got.extended else 0x7FF)
        flags = int.from_bytes(datagram[:4], "little" if socket.htons(1) != 1 else "big")
        assert got.remote == bool(flags & (link.CAN_RTR_FLAG | link.CAN_ERR_FLAG))


class _Bus:
    """A python-can bus that delivers the given frames, then nothing (the emulator's timeout)."""

    def __init__(self, frames: list[tuple[int, bytes, bool]]) -> None:
        self.queue = deque(frames)
        self.sent: list[Any] = []

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if not self.queue:
            return None
        can_id, data, extended = self.queue.popleft()
        return can.Message(arbitration_id=can_id, data=data, is_extended_id=extended, check=False)

    def send(self, msg: can.Message) -> None:
        self.sent.append(msg)

    def pending(self) -> int:  # frames waiting are read before a timeout is declared (BusLink.pending)
        return len(self.queue)


SHORT = scenario.load("lab", ["scenario.duration_s=0.05", "scenario.window_start_s=0", "scenario.window_end_s=0.05"])
STEP = 7


EMULATOR = Emulator(SHORT, _Bus([]), command_timeout_s=0.001)


def _emulator(frames: list[tuple[int, bytes, bool]]) -> Emulator:
    """The emulator on a bus that delivers ``frames``, with the receive state of a new one (one emulator
    for all examples: building its plant side and the drive's reference takes longer than a check)."""
    em = EMULATOR
    em.link = link.BusLink(_Bus(frames))
    em.receiver = proto.Receiver(em.node, max_delta=3, codec=em.sender.codec)
    em.counters = Counters()
    return em


def _corrupted(flips: list[tuple[int, int]]) -> tuple[int, bytes]:
    """The VoltageCmd answering STEP with bytes xored (position, mask), kept only if its CRC is now wrong."""
    can_id, data = _valid(proto.Cmd.VOLTAGE_CMD)
    out = bytearray(data)
    for at, mask in flips:
        out[at] ^= mask
    return can_id, bytes(out)


voltage_cmds = st.lists(st.tuples(st.integers(0, 7), st.integers(1, 255)), min_size=1, max_size=3).map(_corrupted)
garbage = st.tuples(ids, st.binary(min_size=0, max_size=8), st.booleans())


@SETTINGS
@given(st.lists(st.one_of(voltage_cmds.map(lambda f: (*f, False)), garbage), max_size=12))
def test_the_emulator_never_applies_a_voltage_from_a_rejected_frame(frames: list[tuple[int, bytes, bool]]) -> None:
    rx = proto.Receiver(NODE, max_delta=3, codec=CODEC)  # as the emulator's, over the frames it will see
    rejected: list[tuple[int, bytes, bool]] = []
    for f in frames:  # those rejected after the ones kept before them (a frame's E2E state depends on those)
        before = copy.deepcopy(rx.e2e)
        if rx.receive(f[0], f[1], extended=f[2]).result == proto.ErrorCode.OK:
            rx.e2e = before
        else:
            rejected.append(f)
    em = _emulator(rejected)
    assert em._await_command(STEP) is None  # every frame rejected: no voltage, the period times out
    assert em.counters.frames_received == len(rejected)
    assert sum(em.counters.rejected.values()) == len(rejected)
    # The right frame after them still counts: with the next alive counter (a rejected frame with a
    # right CRC, e.g. reserved bits set, took its counter).
    e2e = rx.e2e[proto.Cmd.VOLTAGE_CMD]
    counter = 0 if e2e.waiting_first else (e2e.last_counter + 1) % 16
    can_id = proto.can_id(NODE, proto.Cmd.VOLTAGE_CMD)
    signals = {"active": 1, "voltage": 1.25, "step": STEP, "sensor_counter": 3, "e2e_counter": counter}
    em = _emulator([*rejected, (can_id, CODEC.encode(proto.Cmd.VOLTAGE_CMD, signals, node=NODE), False)])
    assert em._await_command(STEP) == pytest.approx(1.25, abs=1e-3)


@SETTINGS
@given(st.lists(garbage, max_size=20))
def test_the_emulators_receive_returns_a_frame_of_ours_or_none(frames: list[tuple[int, bytes, bool]]) -> None:
    em = _emulator(frames)
    for can_id, data, extended in frames:
        got = em.receive(0.001)
        if got is not None:
            assert not extended and got.node == NODE and proto.e2e_crc(can_id, data) == data[0]
    assert em.receive(0.001) is None and em.silent


class _Lcm:
    def __init__(self) -> None:
        self.published: list[tuple[str, bytes]] = []

    def publish(self, channel: str, data: bytes) -> None:
        self.published.append((channel, data))


@SETTINGS
@given(st.lists(st.tuples(frames, st.booleans(), st.floats(0, 2e9)), max_size=30))
def test_the_bridge_publishes_every_frame_and_decodes_only_accepted_ones(
    sequence: list[tuple[tuple[int, bytes], bool, float]],
) -> None:
    lc = _Lcm()
    bridge = Bridge(lc, CODEC)
    accepted = 0
    for (can_id, data), extended, t in sequence:
        arb = can_id & (0x1FFFFFFF if extended else proto.ID_MAX)
        msg = can.Message(arbitration_id=arb, data=data[:8], is_extended_id=extended, timestamp=t, check=False)
        got = bridge.handle(msg)
        assert isinstance(got.result, proto.ErrorCode)
        if got.frame is not None:
            accepted += 1
            assert proto.e2e_crc(arb, data[:8]) == data[0]
    counts = bridge.counts
    assert counts.frames == len(sequence) and counts.decoded == accepted
    assert counts.decoded + sum(counts.rejected.values()) + counts.resync == len(sequence)  # resync: raw only
    channels = [ch for ch, _ in lc.published]
    assert channels.count("FJ_CAN") == len(sequence)  # every frame raw
    assert sum(ch.startswith("FJ_SIGNALS_") for ch in channels) == accepted  # decoded only when accepted
