#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets: tests/fuzz/corpus/<target>/<name>.

    .venv/bin/python tests/fuzz/make_corpus.py          # rewrite them (then commit)
    .venv/bin/python tests/fuzz/make_corpus.py --check  # fail if the committed files differ

The input formats are documented at the top of each target (fuzz_proto_decode.c, fuzz_drive.c,
fuzz_params.c, fuzz_linux_port.c, fuzz_linux_args.c, fuzz_g4_can.c); the opcodes below must match the targets' enums. Frames are built with the Python
codec (flexjoint.can.protocol), parameter indices come from the core's table (flexjoint.core), and the
decoder's corpus is protocol/vectors/frames.json, the vectors both codecs are tested with.
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORPUS = Path(__file__).resolve().parent / "corpus"

# fuzz_drive.c opcodes
(OP_RAW, OP_PROTECTED, OP_STATE, OP_SENSOR, OP_PARAM, OP_REFERENCE, OP_TICK, OP_POLL, OP_SYNC,
 OP_FAULT, OP_TIMING, OP_SHUTDOWN, OP_RUN, OP_SYNC_MISSED, OP_FORGED, OP_REPLAY, OP_CHALLENGE) = range(17)
KEYED = 8  # fuzz_drive.c byte 0 bit 3: the drive has a key
DISABLE, READY, ENABLE, FAULT_RESET = 1, 2, 3, 4
CAN_EFF_FLAG, CAN_RTR_FLAG = 0x80000000, 0x40000000


def f32(x: float) -> bytes:
    return struct.pack("<f", x)


def u16(x: int) -> bytes:
    return struct.pack("<H", x & 0xFFFF)


def u32(x: int) -> bytes:
    return struct.pack("<I", x & 0xFFFFFFFF)


def i32(x: int) -> bytes:
    return struct.pack("<i", x)


def frame_record(can_id: int, dlc: int, data: bytes, size: int = 12) -> bytes:
    """id u32, dlc u8, data[size]: fj_can_frame_t's 12 bytes (up to a secured CAN FD frame's), or the
    classic 8 that fuzz_g4_can's SEND reads."""
    return u32(can_id) + bytes([dlc & 0xFF]) + (data + bytes(size))[:size]


# ----------------------------------------------------------------------------- proto decode

def proto_decode_corpus() -> dict[str, bytes]:
    vectors = json.loads((ROOT / "protocol" / "vectors" / "frames.json").read_text())["vectors"]
    out: dict[str, bytes] = {}
    for v in vectors:
        if v["expect"] == "encode_reject":
            continue
        data = bytes.fromhex(v["data"])
        can_id = int(v["can_id"], 16)
        if v.get("extended"):
            can_id |= CAN_EFF_FLAG
        if v.get("remote"):
            can_id |= CAN_RTR_FLAG
        dlc = int(v.get("dlc", len(data)))
        node = 0 if v["name"].startswith("reject_other_node") else int(v["node"])
        out[v["name"]] = bytes([node, 3]) + frame_record(can_id, dlc, data)
    # One receiver fed the same valid Sync three times: INITIAL, REPEATED, then a counter jump.
    sync = next(v for v in vectors if v["name"] == "sync_typical")
    rec = frame_record(int(sync["can_id"], 16), 8, bytes.fromhex(sync["data"]))
    out["e2e_repeated_sequence"] = bytes([1, 1]) + rec + rec + rec
    return out


# ------------------------------------------------------------------------------------ drive

class DriveSeed:
    def __init__(self, flags: int = 1, writes: list[tuple[int, float]] | None = None) -> None:
        writes = writes or []
        self.b = bytearray([flags, len(writes)])
        for index, value in writes:
            self.b += bytes([index]) + f32(value)

    def state(self, request: int, seq: int) -> DriveSeed:
        self.b += bytes([OP_STATE, request, seq & 0xFF])
        return self

    def run(self, periods: int, dlink: int = 1, dmotor: int = 70, code: int = 2048) -> DriveSeed:
        self.b += bytes([OP_RUN, periods, dlink & 0xFF, dmotor & 0xFF]) + u16(code)
        return self

    def sync_only(self, step: int) -> DriveSeed:
        self.b += bytes([OP_SYNC]) + u16(step)
        return self

    def tick(self, cap: int = 4) -> DriveSeed:
        self.b += bytes([OP_TICK, cap])
        return self

    def poll(self, cap: int = 4) -> DriveSeed:
        self.b += bytes([OP_POLL, cap])
        return self

    def sensor(self, link: int, motor: int, code: int) -> DriveSeed:
        self.b += bytes([OP_SENSOR]) + i32(link) + i32(motor) + u16(code)
        return self

    def param(self, op: int, index: int, value: float | int, as_int: bool = False) -> DriveSeed:
        bits = u32(int(value)) if as_int else f32(float(value))
        self.b += bytes([OP_PARAM, op, 1 if as_int else 0]) + u16(index) + bits
        return self

    def reference(self, field: int, kind: int, value: float) -> DriveSeed:
        self.b += bytes([OP_REFERENCE, field, kind]) + f32(value)
        return self

    def raw(self, can_id: int, dlc: int, data: bytes) -> DriveSeed:
        self.b += bytes([OP_RAW]) + frame_record(can_id, dlc, data)
        return self

    def protected(self, cmd: int, dlc: int, payload: bytes) -> DriveSeed:
        self.b += bytes([OP_PROTECTED, cmd, dlc]) + (payload + bytes(7))[:7]
        return self

    def fault(self, bits: int) -> DriveSeed:
        self.b += bytes([OP_FAULT]) + u16(bits)
        return self

    def timing(self, period: int, compute: int, latency: int, jitter: int, misses: int) -> DriveSeed:
        self.b += bytes([OP_TIMING]) + u16(period) + u16(compute) + u16(latency) + u16(jitter) + u32(misses)
        return self

    def shutdown(self) -> DriveSeed:
        self.b += bytes([OP_SHUTDOWN])
        return self

    def forged(self, cmd: int, data: bytes) -> DriveSeed:
        self.b += bytes([OP_FORGED, cmd]) + (data + bytes(8))[:8]
        return self

    def replay(self) -> DriveSeed:
        self.b += bytes([OP_REPLAY])
        return self

    def challenge(self, nonce: int) -> DriveSeed:
        self.b += bytes([OP_CHALLENGE]) + u32(nonce)
        return self

    def enable(self) -> DriveSeed:
        return self.state(READY, 1).poll().state(ENABLE, 2).poll()

    def data(self) -> bytes:
        return bytes(self.b)


def drive_corpus(idx: dict[str, int]) -> dict[str, bytes]:
    from flexjoint.can import protocol as proto

    codec = proto.Codec()
    other = codec.encode(proto.Cmd.STATE_REQUEST, {"e2e_counter": 0, "request": READY, "seq": 9})
    return {
        "enable_run_disable": DriveSeed().enable().run(63).run(63, -1, -70).state(DISABLE, 3).tick().data(),
        "paper_defaults": DriveSeed(flags=0).enable().run(40, 0, 0).data(),
        "pid_law": DriveSeed(flags=3).enable().run(63, 2, 140, 2100).data(),
        "sensor_timeout_and_reset": DriveSeed().enable().run(10).sync_only(11).sync_only(12)
        .sync_only(13).sync_only(14).state(FAULT_RESET, 3).poll().enable().run(5).data(),
        "param_write_while_enabled": DriveSeed().enable().run(5)
        .param(1, idx["controller.u_N"], 20.0).poll().param(0, idx["controller.u_N"], 0).poll().run(5).data(),
        "param_writes_disabled": DriveSeed().param(1, idx["controller.c1"], 40.0).poll()
        .param(1, idx["drive.sensor_timeout_periods"], 5, as_int=True).poll()
        .param(1, 999, 1.0).poll().param(1, idx["controller.u_N"], 2000.0).poll().enable().run(20).data(),
        "reference_commit": DriveSeed().reference(1, 1, 0.5).reference(2, 1, 2.0).reference(4, 1, 0.1)
        .reference(0, 1, 0.0).enable().run(30).reference(0, 0, 0.0).data(),
        "foreign_frames": DriveSeed().enable().run(3)
        .raw(proto.can_id(2, proto.Cmd.STATE_REQUEST), 8, other)
        .raw(proto.can_id(1, proto.Cmd.STATE_REQUEST) | CAN_EFF_FLAG, 8, other)
        .raw(0x7FF, 8, bytes(8)).raw(0x000, 8, bytes(8)).raw(proto.can_id(1, proto.Cmd.SENSOR), 3, bytes(3))
        .protected(17, 8, bytes(7)).protected(proto.Cmd.VOLTAGE_CMD, 8, bytes(7)).run(3).data(),
        "port_events": DriveSeed().timing(1000, 120, 60, 5, 3).enable().run(20).fault(0x0004).tick()
        .state(FAULT_RESET, 3).shutdown().tick().data(),
        "keyed_enable_run": DriveSeed(flags=1 | KEYED).enable().run(40).state(DISABLE, 3).tick().data(),
        "keyed_foreign_frames": DriveSeed(flags=1 | KEYED).enable().run(3).replay()
        .forged(proto.Cmd.STATE_REQUEST, bytes(8)).forged(proto.Cmd.SENSOR, bytes(range(8)))
        .raw(proto.can_id(1, proto.Cmd.STATE_REQUEST), 8, other).raw(proto.can_id(1, proto.Cmd.SENSOR), 12, bytes(12))
        .challenge(0x1234).run(3).forged(proto.Cmd.SYNC, bytes(8)).forged(proto.Cmd.PARAM_REQUEST, bytes(8))
        .forged(proto.Cmd.REFERENCE, bytes(8)).forged(proto.Cmd.SENSOR_AUX, bytes(8)).forged(proto.Cmd.SYNC, bytes(8))
        .forged(proto.Cmd.STATE_REQUEST, bytes(8)).tick().state(FAULT_RESET, 4).poll().data(),
        "extreme_sensors": DriveSeed().enable().sensor(0x7FFFFFFF, -0x80000000, 4095).tick()
        .sensor(0, 0, 0).tick().sensor(524287, -524288, 2048).tick().run(10, 127, -128, 0).data(),
    }


# ----------------------------------------------------------------------------------- params

def params_corpus(idx: dict[str, int]) -> dict[str, bytes]:
    def seed(flags: int, writes: list[tuple[int, float]], samples: bytes) -> bytes:
        b = bytearray([flags, len(writes)])
        for index, value in writes:
            b += (bytes([index]) if index < 255 else bytes([255]) + u32(index)) + f32(value)
        return bytes(b) + samples

    def deltas(n: int, dl: int, dm: int, code: int) -> bytes:
        return (bytes([0, dl & 0xFF, dm & 0xFF]) + u16(code)) * n

    def absolute(link: int, motor: int, code: int) -> bytes:
        return bytes([1]) + i32(link) + i32(motor) + u16(code)

    return {
        "defaults": seed(0, [], deltas(100, 1, 70, 2048)),
        "lab": seed(1, [(idx["control.rate_hz"], 2000.0), (idx["estimator.method"], 2.0)], deltas(200, 1, 70, 2100)),
        "pid": seed(3, [(idx["pid.ki_current"], 100.0)], deltas(150, -1, -70, 1900)),
        "refused_writes": seed(1, [(idx["controller.c1"], math.nan), (idx["controller.u_N"], math.inf),
                                   (idx["sensors.adc_bits"], 2.5), (200, 1.0), (1 << 20, 1.0),
                                   (idx["controller.zeta"], 1.5)], deltas(50, 3, 200, 0)),
        "extremes": seed(1, [(idx["sensors.adc_bits"], 16.0), (idx["controller.discretisation"], 2.0)],
                         absolute(0x7FFFFFFF, -0x80000000, 65535) + absolute(0, 0, 0)
                         + absolute(-0x80000000, 0x7FFFFFFF, 4095) + deltas(20, 127, -128, 32768)),
        "unstable_rate": seed(0, [(idx["control.rate_hz"], 10.0)], deltas(10, 1, 1, 2048)),
    }


# ------------------------------------------------------------------------------ linux port

# fuzz_linux_port.c opcodes
(LP_FRAMES, LP_TICK, LP_CLOCK, LP_SYNC, LP_LATE, LP_DEADLINE, LP_SEND_FAIL, LP_STEP) = range(8)
INTERRUPTED = 1  # fuzz_linux_port.c STEP's flags: a wait with nothing to read ends at once (EINTR)
WHOLE, SHORT_READ, FD_READ = 0, 1, 2  # the read's size, bits 1-2 of a frame's kind
LAB, LOCKSTEP = 1, 2  # fuzz_linux_port.c byte 0: the lab gains, a lockstep port


def linux_port_corpus() -> dict[str, bytes]:
    """fj-drive's port on the frames of a session: our frames are sent as "ours" (kind bit 0), so the
    target gives them the drive's node and valid E2E counters and CRCs."""
    sys.path.insert(0, str(ROOT / "emulator"))
    from flexjoint.can import protocol as proto

    codec = proto.Codec()

    def ours(cmd: proto.Cmd, signals: dict[str, int], read: int = WHOLE) -> bytes:
        data = codec.encode(cmd, {**signals, "e2e_counter": 0}, node=1)
        return bytes([1 | read << 1]) + frame_record(int(cmd), 8, data, size=8)

    def frames(*records: bytes) -> bytes:
        return bytes([LP_FRAMES, len(records)]) + b"".join(records)

    def tick(flags: int = 1, step_ns: int = 20_000) -> bytes:
        return bytes([LP_TICK, flags]) + u32(step_ns)

    def state(request: int, seq: int) -> bytes:
        return ours(proto.Cmd.STATE_REQUEST, {"request": request, "seq": seq})

    def sensor(k: int) -> bytes:
        return ours(proto.Cmd.SENSOR, {"current_code": 2048, "link_counts": k, "motor_counts": 70 * k})

    def period(k: int) -> bytes:  # one lockstep period: Sensor, Sync, the tick
        sync = ours(proto.Cmd.SYNC, {"time_us": 1000 * k, "step": k})
        return frames(sensor(k), sync) + tick(1) + bytes([LP_CLOCK]) + u32(1_000_000)

    def step(*records: bytes, flags: int = 0) -> bytes:  # a wake-up of the lockstep loop on these frames
        return bytes([LP_STEP, flags, len(records)]) + b"".join(records)

    def loop_period(k: int) -> bytes:  # a lockstep period through the loop's wake-up
        sync = ours(proto.Cmd.SYNC, {"time_us": 1000 * k, "step": k})
        return step(sensor(k), sync) + bytes([LP_CLOCK]) + u32(500_000)

    enable = frames(state(READY, 1)) + tick(0) + frames(state(ENABLE, 2)) + tick(0)
    # the loop: 20 periods (a timed tick among them), an interrupted wait, a silence to the backstop's
    # expiry and past it (waiting reads that time out, then the last stretch), a Sensor frame alone
    loop = (
        step()
        + enable
        + b"".join(loop_period(k) for k in range(1, 21))
        + step(flags=INTERRUPTED)
        + b"".join(step() for _ in range(12))
        + step(sensor(21))
        + loop_period(22)
    )
    lockstep = enable + b"".join(period(k) for k in range(1, 9))
    realtime = enable + b"".join(
        period(k) + bytes([LP_LATE, 0]) + u32(300_000) + bytes([LP_DEADLINE, 0, 1]) + u32(1_500_000) for k in range(1, 5)
    )
    stalled = enable + period(1) + b"".join(bytes([LP_CLOCK]) + u32(20_000_000) + bytes([LP_SYNC, 1]) for _ in range(6))
    # the host's periods go on without their Syncs: each Sensor frame after the first is a missed Sync
    sync_loss = enable + period(1) + b"".join(frames(sensor(k)) + bytes([LP_CLOCK]) + u32(1_000_000) for k in range(2, 9))
    batch = frames(*(ours(proto.Cmd.SENSOR, {"current_code": 2048, "link_counts": k, "motor_counts": k}) for k in range(20)))
    odd_reads = frames(
        ours(proto.Cmd.SYNC, {"time_us": 0, "step": 0}, SHORT_READ),
        ours(proto.Cmd.SYNC, {"time_us": 0, "step": 0}, FD_READ),
        bytes([0]) + frame_record(0x7FF, 15, bytes(range(8)), size=8),  # a DLC above 8, not ours
        bytes([0]) + frame_record(CAN_EFF_FLAG | 0x21, 8, bytes(8), size=8),
    )
    send_fail = enable + bytes([LP_SEND_FAIL, 2]) + period(1) + bytes([LP_SEND_FAIL, 255]) + period(2)
    timing = enable + tick(3, 0xFFFFFFFF) + bytes([LP_CLOCK, 0, 0, 0, 0]) + u32(0xFFFFFFFF) + tick(3, 7)
    return {
        "lockstep_session": bytes([LAB | LOCKSTEP]) + lockstep,
        "realtime_session": bytes([LAB]) + realtime,
        "sync_stall": bytes([LOCKSTEP]) + stalled,
        "sync_loss": bytes([LAB | LOCKSTEP]) + sync_loss,
        "full_batches": bytes([LOCKSTEP]) + batch,
        "odd_reads": bytes([0]) + odd_reads,
        "send_failures": bytes([LAB]) + send_fail,
        "huge_times": bytes([0]) + timing,
        "lockstep_loop": bytes([LAB | LOCKSTEP]) + loop,
    }


def linux_args_corpus() -> dict[str, bytes]:
    """fj-drive's command lines: the ones flexjoint hil gives it, and a few it must refuse."""

    def argv(*args: str) -> bytes:
        return b"\0".join(a.encode() for a in args)

    return {
        "hil_lockstep": argv("--can", "vcan0", "--node", "1", "--lockstep", "--stats", "out/stats.json"),
        "limits": argv("--supply-v", "12", "--max-sensor-timeout", "50", "--max-rate", "5000", "--sync-timeout-periods", "5"),
        "free_running": argv("--free-running", "--duration", "2", "--stats", "-"),
        "realtime_node": argv("--realtime", "--node", "63", "--duration", "0"),
        "bad_node": argv("--node", "64"),
        "bad_number": argv("--supply-v", "nan"),
        "incomplete": argv("--can"),
        "help": argv("--help"),
        "list": argv("--list-params"),
    }


# ---------------------------------------------------------------------------- stm32g4 CAN

# fuzz_g4_can.c opcodes, and the FDCAN element bits it reads (RM0440)
(G4_PUSH, G4_RECEIVE, G4_STATUS, G4_SEND, G4_TXFIFO, G4_SERVICE, G4_PUSH12) = range(7)
E0_XTD, E0_RTR, E1_BRS, E1_FDF = 1 << 30, 1 << 29, 1 << 20, 1 << 21
FD_DLC_12 = 9  # the DLC code of a secured frame's 12 bytes


def g4_can_corpus() -> dict[str, bytes]:
    """Rx FIFO 0 elements as FDCAN1 would store our frames (and the kinds its filters reject), sends
    through the Tx FIFO, interrupt flags."""
    sys.path.insert(0, str(ROOT / "emulator"))
    from flexjoint.can import protocol as proto

    codec = proto.Codec()

    def element(std_id: int, dlc: int, data: bytes, r0_flags: int = 0, r1_flags: int = 0) -> bytes:
        d = (data + bytes(8))[:8]
        return bytes([G4_PUSH]) + u32(std_id << 18 | r0_flags) + u32(dlc << 16 | r1_flags) + d[:4] + d[4:]

    def fd_element(std_id: int, data: bytes) -> bytes:
        """A secured frame as FDCAN1 stores it: CAN FD with BRS, DLC code 9, 12 bytes."""
        d = (data + bytes(12))[:12]
        return bytes([G4_PUSH12]) + u32(std_id << 18) + u32(FD_DLC_12 << 16 | E1_FDF | E1_BRS) + d

    sensor = codec.encode(proto.Cmd.SENSOR, {"current_code": 2048, "link_counts": 1, "motor_counts": 70, "e2e_counter": 0})
    sync = codec.encode(proto.Cmd.SYNC, {"time_us": 1000, "step": 1, "e2e_counter": 1})
    ours = element(proto.can_id(1, proto.Cmd.SENSOR), 8, sensor) + element(proto.can_id(1, proto.Cmd.SYNC), 8, sync)
    receive = bytes([G4_RECEIVE, 4])
    send = bytes([G4_SEND]) + frame_record(proto.can_id(1, proto.Cmd.VOLTAGE_CMD), 8, bytes(range(8)), size=8)
    return {
        "sensor_and_sync": bytes([0]) + ours + receive,
        "rejected_kinds": bytes([0])
        + element(0x21, 8, bytes(8), E0_XTD)
        + element(0x22, 0, b"", E0_RTR)
        + element(0x23, 15, bytes(range(8)), 0, E1_FDF)
        + receive
        + element(0x24, 15, bytes(range(8)))
        + receive,
        "fifo_full_and_status": bytes([5]) + ours + ours + bytes([G4_STATUS]) + u32(0x300) + receive + receive,
        "send_and_pump": bytes([0]) + send * 5 + bytes([G4_TXFIFO, 3, 2]) + send * 14 + bytes([G4_TXFIFO, 1, 0]),
        "service_bus_off": bytes([0]) + bytes([G4_SERVICE]) + u32((1 << 19) | (1 << 2)) + u32(1 << 7) + ours + receive,
        "secured_fd": bytes([0])
        + fd_element(proto.can_id(1, proto.Cmd.SENSOR), sensor + bytes.fromhex("01000000"))
        + fd_element(proto.can_id(1, proto.Cmd.SYNC), sync + bytes.fromhex("02000000"))
        + receive
        + bytes([G4_SEND])
        + frame_record(proto.can_id(1, proto.Cmd.VOLTAGE_CMD), 12, bytes(range(8)), size=8)
        + bytes([G4_TXFIFO, 3, 0]),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="compare with the committed corpus instead of writing")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / "emulator"))
    from flexjoint import core

    idx = {name: info.index for name, info in core.params().items()}
    corpora = {"fuzz_proto_decode": proto_decode_corpus(), "fuzz_drive": drive_corpus(idx),
               "fuzz_params": params_corpus(idx), "fuzz_linux_port": linux_port_corpus(),
               "fuzz_linux_args": linux_args_corpus(), "fuzz_g4_can": g4_can_corpus()}
    stale = []
    for target, files in corpora.items():
        d = CORPUS / target
        if args.check:
            have = {p.name for p in d.glob("*")} if d.is_dir() else set()
            if have != set(files) or any((d / n).read_bytes() != b for n, b in files.items()):
                stale.append(target)
            continue
        d.mkdir(parents=True, exist_ok=True)
        for p in d.glob("*"):
            if p.name not in files:
                p.unlink()
        for name, data in files.items():
            (d / name).write_bytes(data)
        print(f"{d.relative_to(ROOT)}: {len(files)} inputs, {sum(map(len, files.values()))} bytes")
    if stale:
        print("stale corpus: " + ", ".join(stale) + "; run .venv/bin/python tests/fuzz/make_corpus.py")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
