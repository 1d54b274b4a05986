"""The emulator's lockstep periods in compiled code (``runs.lockstep``, fj_lockstep.h) against the same
periods in Python, bit for bit: the records, the frame log and the counts.

The emulator's socket is one end of a datagram socket pair (the raw CAN socket's frame layout); at
the other end a thread hands every frame to the C drive in process (SimBus) and writes back what it
sends, so the test needs no kernel CAN and runs in the quick lane. The bridge can also misbehave on
cue, the same way in both runs: a foreign node's frame, a corrupted Telemetry frame, a VoltageCmd
withheld, each of which the compiled batch hands back to the Python period. The same comparison
over vcan, with fj-drive, is ``-k compiled`` in tests/python/test_hil.py.
"""

from __future__ import annotations

import socket
import threading
from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np
import pytest

from flexjoint import core
from flexjoint.can import protocol as proto
from flexjoint.can.link import CAN_EFF_FLAG, link_for, pack_frame, unpack_frame
from flexjoint.can.simbus import SimBus
from flexjoint.runs import emulator as em
from flexjoint.runs import lockstep, scenario

SHORT = ["scenario.duration_s=1.5", "scenario.window_start_s=0", "scenario.window_end_s=1.5"]
KEY = bytes(range(16))


@dataclass
class Misbehaviour:
    """What the bridge does on its own, counted in Sync frames: every ``foreign_every``-th, a frame of
    node 7 after the drive's answer; from ``corrupt_at`` on, the drive's next Telemetry frame gets a
    bad CRC; at ``withhold_at``, the VoltageCmd is dropped (the emulator times out)."""

    foreign_every: int = 0
    corrupt_at: int = -1
    withhold_at: int = -1


class Bridge(threading.Thread):
    """The in-process drive at the far end of ``sock``."""

    def __init__(self, sock: socket.socket, bus: SimBus, bad: Misbehaviour) -> None:
        super().__init__(daemon=True)
        self.sock, self.bus, self.bad = sock, bus, bad
        self.stop = threading.Event()
        self.syncs = 0
        self.corrupted = False
        sock.settimeout(0.02)
        self._flush()  # the boot Heartbeat and the drive's challenge

    def _flush(self, sync: int = -1) -> None:
        while self.bus.pending():
            msg = self.bus.recv(0)
            assert msg is not None
            data = bytearray(msg.data)
            cmd = msg.arbitration_id & proto.CMD_MASK
            if sync == self.bad.withhold_at and cmd == proto.Cmd.VOLTAGE_CMD:
                continue
            if 0 <= self.bad.corrupt_at <= sync and cmd == proto.Cmd.TELEMETRY and not self.corrupted:
                data[0] ^= 0x5A
                self.corrupted = True
            self.sock.send(pack_frame(msg.arbitration_id, bytes(data)))
        if self.bad.foreign_every and sync >= 0 and sync % self.bad.foreign_every == 0:
            self.sock.send(pack_frame(proto.can_id(7, proto.Cmd.HEARTBEAT), bytes(8)))

    def run(self) -> None:
        while not self.stop.is_set():
            try:
                raw = self.sock.recv(72)
            except TimeoutError:
                continue
            frame = unpack_frame(raw)
            assert frame is not None
            fd = len(frame.data) > 8
            self.bus.send(can.Message(arbitration_id=frame.can_id, data=frame.data, is_extended_id=False, is_fd=fd))
            sync = -1
            if frame.can_id & proto.CMD_MASK == proto.Cmd.SYNC:
                sync = self.syncs
                self.syncs += 1
            self._flush(sync)


class Recorder:
    """A live publisher's calls (``lcm.live.Publisher.frame`` and ``tick``), in order."""

    def __init__(self) -> None:
        self.calls: list[tuple[object, ...]] = []

    def frame(self, *args: object) -> None:
        self.calls.append(("frame", *args))

    def tick(self, *args: object) -> None:
        self.calls.append(("tick", *args))


def run_pair(
    compiled: bool,
    bad: Misbehaviour,
    key: bytes | None = KEY,
    overrides: tuple[str, ...] = (),
    publisher: Recorder | None = None,
    stream: Path | None = None,
    iface: str = "pair",
) -> em.Emulator:
    sc = scenario.load("lab", SHORT + list(overrides))
    ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    bus = SimBus(sc.drive_config(), limits=core.DriveLimits.default(sc.number("actuator.supply_v")), key=key)
    bridge = Bridge(theirs, bus, bad)
    bridge.start()
    try:
        e = em.Emulator(
            sc, ours, iface=iface, lockstep=True, key=key, compiled=compiled, command_timeout_s=0.05, publisher=publisher
        )
        if stream is not None:
            e.log.stream_to(stream)
        e.establish(5.0)
        e.configure()
        e.enable()
        e.series = e.run(progress=False, disable_at_end=True)  # type: ignore[attr-defined]
        e.log.close_stream()
        return e
    finally:
        bridge.stop.set()
        bridge.join()
        ours.close()
        theirs.close()
        bus.shutdown()


def _run_frames(e: em.Emulator) -> list[tuple[float, int, bytes, bool]]:
    """The log from the first Sensor frame on (the resync before it has random nonces)."""
    frames = e.log.frames
    first = next(i for i, f in enumerate(frames) if f[1] & proto.CMD_MASK == proto.Cmd.SENSOR)
    return frames[first:]


def assert_same(a: em.Emulator, b: em.Emulator) -> None:
    sa, sb = a.series, b.series  # type: ignore[attr-defined]
    assert sa.keys() == sb.keys()
    for name in sa:
        assert np.array_equal(sa[name], sb[name], equal_nan=True), name
    assert _run_frames(a) == _run_frames(b)
    ra, rb = a.report(), b.report()
    for r in (ra, rb):
        r.pop("round_trip_us")  # wall time
        r.pop("compiled_periods")  # how, not what
        r.pop("compiled_syscalls_per_period")
    assert ra == rb
    assert (a.drive_state, a.heartbeat, a.receiver.count, a.receiver.e2e_lost) == (
        b.drive_state,
        b.heartbeat,
        b.receiver.count,
        b.receiver.e2e_lost,
    )
    assert a.sender.counter(proto.Cmd.SENSOR) == b.sender.counter(proto.Cmd.SENSOR)
    assert a.session is not None and b.session is not None
    assert (a.session.tx.last, a.session.rx.highest) == (b.session.tx.last, b.session.rx.highest)


def test_the_compiled_periods_are_the_python_periods() -> None:
    compiled, python = run_pair(True, Misbehaviour()), run_pair(False, Misbehaviour())
    n = len(compiled.series["t"])  # type: ignore[attr-defined]
    assert n == compiled.scenario.periods and compiled.compiled_periods == n  # every period compiled
    assert python.compiled_periods == 0
    assert_same(compiled, python)
    assert compiled.report()["frames"]["rejected"] == 0


def test_frames_the_batch_does_not_handle_go_to_the_python_period(tmp_path: Path) -> None:
    bad = Misbehaviour(foreign_every=97, corrupt_at=300, withhold_at=700)
    compiled, python = run_pair(True, bad, stream=tmp_path / "c.log"), run_pair(False, bad, stream=tmp_path / "p.log")
    assert_same(compiled, python)
    # the log streamed as it came, its batches' lines formatted in C: python-can's lines of the whole log
    assert (tmp_path / "c.log").read_text() == compiled.log.text()
    assert (tmp_path / "p.log").read_text() == python.log.text()
    r = compiled.report()
    assert r["command_timeouts"] == 1  # the withheld VoltageCmd
    assert r["frames"]["rejected_by_reason"] == {"NODE": 1500 // 97 + 1, "WRONG_CRC": 1}
    n = compiled.scenario.periods
    assert 0 < n - compiled.compiled_periods <= 1500 // 97 + 3  # each one's period finished in Python


def test_a_live_publisher_gets_what_the_python_periods_give_it() -> None:
    """hil --lcm: each batch's frames and ticks, after it, in the order the Python periods publish them."""
    bad = Misbehaviour(foreign_every=211, withhold_at=400)
    live = {compiled: Recorder() for compiled in (True, False)}
    compiled, python = (run_pair(c, bad, publisher=live[c]) for c in (True, False))
    assert_same(compiled, python)
    assert compiled.compiled_periods > 0.9 * compiled.scenario.periods
    assert sum(c[0] == "tick" for c in live[True].calls) == compiled.scenario.periods

    def from_first_sensor(calls: list[tuple[object, ...]]) -> list[tuple[object, ...]]:
        first = next(i for i, c in enumerate(calls) if c[0] == "frame" and int(c[2]) & proto.CMD_MASK == proto.Cmd.SENSOR)  # type: ignore[call-overload]
        return calls[first:]

    assert from_first_sensor(live[True].calls) == from_first_sensor(live[False].calls)


@pytest.mark.parametrize("iface", ["7", "an-interface-name-of-30-chars!"])
def test_the_streamed_log_names_the_channel_as_python_can_does(tmp_path: Path, iface: str) -> None:
    """A number n is channel can<n>; a name too long for fj_lockstep_t.channel has its lines formatted in Python."""
    e = run_pair(True, Misbehaviour(), stream=tmp_path / "c.log", iface=iface)
    assert e.compiled_periods == e.scenario.periods
    assert (tmp_path / "c.log").read_text() == e.log.text()


def test_without_a_key_classic_frames() -> None:
    compiled, python = run_pair(True, Misbehaviour(), key=None), run_pair(False, Misbehaviour(), key=None)
    assert compiled.compiled_periods == compiled.scenario.periods
    sa, sb = compiled.series, python.series  # type: ignore[attr-defined]
    assert all(np.array_equal(sa[k], sb[k], equal_nan=True) for k in sa)
    assert compiled.log.frames == python.log.frames
    assert all(len(data) <= 8 for _, _, data, _ in compiled.log.frames)


def test_the_batch_is_not_used_where_python_must_run_each_period() -> None:
    sc = scenario.load("lab", SHORT + ["faults.loss_rate=0.01"])
    ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    try:
        assert not lockstep.usable(em.Emulator(sc, ours, iface="pair", lockstep=True))  # fault injection
        assert not lockstep.usable(em.Emulator(scenario.load("lab", SHORT), ours, iface="pair", lockstep=False))
        bus = SimBus(core.Config())
        try:
            assert not lockstep.usable(em.Emulator(scenario.load("lab", SHORT), bus, iface="sim", lockstep=True))
        finally:
            bus.shutdown()
        assert lockstep.usable(em.Emulator(scenario.load("lab", SHORT), ours, iface="pair", lockstep=True))

        class DropsFrames(em.Emulator):  # as tests/python/sync_checks.py drops the Syncs
            def _transmit_all(self, frames: list[tuple[int, bytes]]) -> None:
                super()._transmit_all(frames[:1])

        assert not lockstep.usable(DropsFrames(scenario.load("lab", SHORT), ours, iface="pair", lockstep=True))
    finally:
        ours.close()
        theirs.close()


@pytest.mark.parametrize("extended", [False, True])
def test_unread_frames_come_first(extended: bool) -> None:
    ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    try:
        link = link_for(ours)
        can_id = 0x123 | (CAN_EFF_FLAG if extended else 0)
        theirs.send(pack_frame(can_id, b"\x02"))
        first = unpack_frame(pack_frame(0x42, b"\x01"))
        assert first is not None
        link.unread([first])  # type: ignore[attr-defined]
        assert link.pending()
        assert link.wait(0.1) == first
        got = link.recv(0.1)
        assert got is not None and got.data == b"\x02" and got.extended == extended
        assert not link.pending()
    finally:
        ours.close()
        theirs.close()


def test_the_mirrored_counts_are_the_c_headers() -> None:
    """core.ProtoTx and ProtoRx mirror fj_proto_tx_t and fj_proto_rx_t: arrays of these lengths."""
    import re

    ids = (Path(__file__).resolve().parents[2] / "firmware" / "protocol" / "fj_proto_ids.h").read_text()
    counts = {m[1]: int(m[2]) for m in re.finditer(r"#define FJ_PROTO_(CMD_COUNT|RESULT_COUNT) (\d+)U", ids)}
    assert counts == {"CMD_COUNT": core.PROTO_CMD_COUNT, "RESULT_COUNT": core.PROTO_RESULT_COUNT}
    assert len(proto.Cmd) == core.PROTO_CMD_COUNT and len(proto.ErrorCode) == core.PROTO_RESULT_COUNT
