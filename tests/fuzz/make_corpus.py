#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets: tests/fuzz/corpus/<target>/<name>.

    .venv/bin/python tests/fuzz/make_corpus.py          # rewrite them (then commit)
    .venv/bin/python tests/fuzz/make_corpus.py --check  # fail if the committed files differ

The input formats are documented at the top of each target (fuzz_proto_decode.c, fuzz_drive.c,
fuzz_params.c); the opcodes below must match fuzz_drive.c's enum. Frames are built with the Python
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
 OP_FAULT, OP_TIMING, OP_SHUTDOWN, OP_RUN, OP_SYNC_MISSED) = range(14)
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


def frame_record(can_id: int, dlc: int, data: bytes) -> bytes:
    return u32(can_id) + bytes([dlc & 0xFF]) + (data + bytes(8))[:8]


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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="compare with the committed corpus instead of writing")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / "emulator"))
    from flexjoint import core

    idx = {name: info.index for name, info in core.params().items()}
    corpora = {"fuzz_proto_decode": proto_decode_corpus(), "fuzz_drive": drive_corpus(idx),
               "fuzz_params": params_corpus(idx)}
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
