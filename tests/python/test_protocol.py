"""The Python CAN codec (flexjoint.can.protocol) against the DBC and protocol/vectors/*.json.

The same vectors are run by the C tests (tests/c/protocol), so C and Python produce and accept
exactly the same bytes. A few checks here are built without the codec (struct, bit operations,
a bitwise CRC) so that the vectors do not only agree with the code that drafted them.
"""

from __future__ import annotations

import importlib.util
import json
import math
import random
import re
import struct
import sys
from pathlib import Path
from typing import Any

import cantools
import pytest

from flexjoint.can import protocol as P
from flexjoint.can import secoc
from flexjoint.can.protocol import (
    FD_LENGTH,
    RESYNC_CMDS,
    TRAILER_SIGNALS,
    Cmd,
    Codec,
    DecodeError,
    E2EReceiver,
    E2EStatus,
    EncodeError,
    ErrorCode,
    Receiver,
    Sender,
    Unwrapper,
    can_id,
    crc8_sae_j1850,
    e2e_crc,
    e2e_protect,
    secured,
)

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "protocol" / "vectors"
DBC = ROOT / "protocol" / "flexjoint.dbc"


def load(name: str) -> Any:
    return json.loads((VECTORS / name).read_text())


FRAMES = load("frames.json")["vectors"]
E2E = load("e2e.json")
UNWRAP = load("unwrap.json")["cases"]


def by_expect(kind: str) -> list[dict[str, Any]]:
    return [v for v in FRAMES if v["expect"] == kind]


def jfloat(v: Any) -> Any:
    if isinstance(v, str):
        return {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}[v]
    return v


def sigs(d: dict[str, Any]) -> dict[str, Any]:
    return {k: jfloat(v) for k, v in d.items()}


def same(a: Any, b: Any, tol: float = 0.0) -> bool:
    if a is None or b is None:
        return a is b
    if isinstance(a, float) or isinstance(b, float):
        a, b = float(a), float(b)
        if math.isnan(a) or math.isnan(b):  # NaNs differ by their (float32) payload bits
            return struct.pack("<f", a) == struct.pack("<f", b)
        return abs(a - b) <= tol and math.copysign(1.0, a) == math.copysign(1.0, b)
    return a == b


def data_of(v: dict[str, Any]) -> bytes:
    return bytes.fromhex(v["data"].replace(" ", ""))


@pytest.fixture(scope="module")
def codec() -> Codec:
    return Codec(DBC)


# ------------------------------------------------------------------------------------ DBC


def test_dbc_loads_strictly_and_matches_the_command_table() -> None:
    db = cantools.database.load_file(str(DBC), strict=True)
    assert sorted(m.frame_id for m in db.messages) == sorted([can_id(1, c) for c in Cmd] + [can_id(1, c) for c in RESYNC_CMDS])
    for m in db.messages:
        cmd = m.frame_id & 0x1F
        secured_frame = cmd in RESYNC_CMDS or secured(cmd)
        assert m.length == (FD_LENGTH if secured_frame else 8) and m.is_fd == secured_frame and not m.is_extended_frame
        # every signal is named Message_signal: one namespace for the whole database (ARXML)
        assert all(s.name.startswith(f"{m.name}_") for s in m.signals)
        payload = [s for s in m.signals if s.name.removeprefix(f"{m.name}_") not in TRAILER_SIGNALS]
        assert all(s.byte_order == "little_endian" and s.start + s.length <= 64 for s in payload)
        if secured_frame:  # the trailer: FV in bits 7..4 of byte 8, the MAC in the 28 bits after it (big-endian)
            fv, tag = m.get_signal_by_name(f"{m.name}_secoc_fv"), m.get_signal_by_name(f"{m.name}_secoc_mac")
            assert (fv.start, fv.length, tag.start, tag.length) == (71, 4, 67, 28)
            assert fv.byte_order == tag.byte_order == "big_endian"
        if cmd in RESYNC_CMDS:
            continue  # two words and the trailer: the MAC covers them, no E2E header
        crc, ctr = m.get_signal_by_name(f"{m.name}_e2e_crc"), m.get_signal_by_name(f"{m.name}_e2e_counter")
        assert (crc.start, crc.length, ctr.start, ctr.length) == (0, 8, 8, 4)


def test_the_dbc_decodes_a_secured_frame_trailer() -> None:
    """cantools on the DBC reads the trailer flexjoint.can.secoc writes: FV and MAC as the signals."""
    db = cantools.database.load_file(str(DBC), strict=True)
    key = bytes(range(16))
    payload = Codec(DBC).encode(Cmd.SYNC, {"e2e_counter": 3, "time_us": 1000, "step": 1})
    trailer = secoc.Sender(key, last=40).protect(can_id(1, Cmd.SYNC), payload)
    got = db.decode_message(can_id(1, Cmd.SYNC), payload + trailer)
    assert got["Sync_secoc_fv"] == 41 % 16 and got["Sync_step"] == 1
    assert got["Sync_secoc_mac"] == secoc.mac(key, can_id(1, Cmd.SYNC), payload, 41)


def test_dbc_is_what_the_generator_writes() -> None:
    spec = importlib.util.spec_from_file_location("make_dbc", ROOT / "protocol/tools/make_dbc.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    sys.modules["make_dbc"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    assert mod.is_current(DBC, 1)
    assert mod.main(["--check"]) == 0
    # other nodes: same frames, shifted IDs
    db3 = cantools.database.load_string(mod.dump(3), database_format="dbc")
    assert sorted(m.frame_id for m in db3.messages) == sorted(can_id(3, c) for c in [*Cmd, *RESYNC_CMDS])


def test_generated_code_is_what_the_table_gives() -> None:
    """fj_proto_ids.h, fj_proto_frames.h, fj_proto_codec.h and the generated part of
    flexjoint/can/protocol.py are current (protocol/tools/gen_proto.py --check)."""
    spec = importlib.util.spec_from_file_location("gen_proto", ROOT / "protocol/tools/gen_proto.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    sys.modules["gen_proto"] = mod
    spec.loader.exec_module(mod)
    assert mod.main(["--check"]) == 0


@pytest.mark.parametrize(
    "enum, frame, signal",
    [
        (P.DriveState, "Heartbeat", "state"),
        (P.Request, "StateRequest", "request"),
        (P.RefField, "Reference", "field"),
        (P.RefKind, "Reference", "kind"),
        (P.ParamOp, "ParamRequest", "op"),
        (P.ParamOp, "ParamResponse", "op"),
        (P.ValueType, "ParamResponse", "value_type"),
        (P.TelemetryPage, "Telemetry", "page"),
        (P.ParamStatus, "ParamResponse", "status"),
    ],
)
def test_enumerations_are_the_dbc_choices(enum: Any, frame: str, signal: str) -> None:
    db = cantools.database.load_file(str(DBC), strict=True)
    choices = {int(k): str(v) for k, v in db.get_message_by_name(frame).get_signal_by_name(f"{frame}_{signal}").choices.items()}
    off_wire = {0: "OK"} if enum is P.ParamStatus else {}  # status OK never travels
    assert {e.value: e.name for e in enum} == {**off_wire, **choices}


def test_state_and_fault_names_come_from_the_enumerations() -> None:
    assert P.STATE_NAMES == {0: "DISABLED", 1: "READY", 2: "ENABLED", 3: "FAULT"}
    assert P.FAULT_BITS["SENSOR_TIMEOUT"] == P.FaultBit.SENSOR_TIMEOUT == 0x0001
    assert P.fault_names(0) == "none"
    assert P.fault_names(0x0005) == "SENSOR_TIMEOUT|SYNC_TIMEOUT"
    assert P.fault_names(0x8003, " + ") == "SENSOR_TIMEOUT + SENSOR_E2E + 0x8000"


def _c_enum(header: str, prefix: str) -> dict[str, int]:
    text = (ROOT / "firmware" / "protocol" / header).read_text()
    return {m.group(1): int(m.group(2), 0) for m in re.finditer(rf"\b{prefix}(\w+) = (0x[0-9A-Fa-f]+|\d+)", text)}


def test_python_and_c_share_the_numbers() -> None:
    assert _c_enum("fj_proto_ids.h", "FJ_PROTO_ERR_") == {e.name: e.value for e in ErrorCode if e is not ErrorCode.OK}
    assert _c_enum("fj_e2e.h", "FJ_E2E_") == {s.name: s.value for s in E2EStatus}
    assert _c_enum("fj_proto_ids.h", "FJ_CMD_") == {c.name: c.value for c in Cmd}
    text = (ROOT / "firmware" / "protocol" / "fj_proto_ids.h").read_text()
    faults = {m.group(1): int(m.group(2), 16) for m in re.finditer(r"#define FJ_PROTO_FAULT_(\w+) (0x[0-9A-Fa-f]+)U", text)}
    assert faults == P.FAULT_BITS
    # the E2E statuses are AUTOSAR's E2E_P01STATUS_* codes
    assert [s.value for s in E2EStatus] == [0x00, 0x01, 0x02, 0x04, 0x08, 0x20, 0x40]


# ------------------------------------------------------------------------------------ E2E


def crc8_bitwise(data: bytes, crc: int = 0xFF) -> int:
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


@pytest.mark.parametrize("v", E2E["crc8_sae_j1850"], ids=lambda v: v["data"] or "empty")
def test_crc8_check_values(v: dict[str, Any]) -> None:
    data = bytes.fromhex(v["data"])
    assert crc8_sae_j1850(data) == int(v["crc"], 16) == crc8_bitwise(data)


def test_crc8_standard_check_value_and_table_against_bitwise() -> None:
    assert crc8_sae_j1850(b"123456789") == 0x4B
    rng = random.Random(3)
    for _ in range(500):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(12)))
        assert crc8_sae_j1850(data) == crc8_bitwise(data)


@pytest.mark.parametrize("v", E2E["e2e_crc"], ids=lambda v: v["data_id"])
def test_e2e_crc_vectors(v: dict[str, Any]) -> None:
    data_id, data = int(v["data_id"], 16), bytes.fromhex(v["data"].replace(" ", ""))
    assert e2e_crc(data_id, data) == int(v["crc"], 16)
    assert e2e_crc(data_id, data) == crc8_bitwise(bytes((data_id & 0xFF, data_id >> 8)) + data[1:])


@pytest.mark.parametrize("seq", E2E["sequences"], ids=lambda s: s["name"])
def test_e2e_sequences(seq: dict[str, Any]) -> None:
    rx = E2EReceiver(seq["max_delta"])
    data_id = int(seq["data_id"], 16)
    for k, step in enumerate(seq["steps"]):
        data = None if step["data"] is None else bytes.fromhex(step["data"].replace(" ", ""))
        got = rx.check(data_id, data)
        assert got.name == step["status"], f"step {k}"
        assert rx.status is got
        if got is E2EStatus.OK_SOME_LOST:
            assert rx.lost == step["lost"]


def test_e2e_vectors_cover_every_status_and_the_wrap() -> None:
    seen = {st["status"] for s in E2E["sequences"] for st in s["steps"]}
    assert seen == {s.name for s in E2EStatus}
    wrap = next(s for s in E2E["sequences"] if s["name"] == "in_order_across_wrap")
    counters = [bytes.fromhex(st["data"].replace(" ", ""))[1] & 0x0F for st in wrap["steps"]]
    assert counters == [13, 14, 15, 0, 1]


def test_e2e_sender_counts_0_to_15_and_protect_keeps_the_high_nibble() -> None:
    tx = P.E2ESender()
    assert [tx.next() for _ in range(34)] == [i % 16 for i in range(34)]
    out = e2e_protect(0x23, 0x1F, bytes([0, 0xA0, 1, 2, 3, 4, 5, 6]))
    assert out[1] == 0xAF and out[0] == e2e_crc(0x23, out)
    with pytest.raises(EncodeError):
        e2e_protect(0x23, 0, b"\x00")


def test_every_single_bit_error_is_a_wrong_crc(codec: Codec) -> None:
    for v in by_expect("ok"):
        data, cid = data_of(v), int(v["can_id"], 16)
        for bit in range(64):
            bad = bytearray(data)
            bad[bit // 8] ^= 1 << (bit % 8)
            rx = E2EReceiver()
            assert rx.check(cid, bytes(bad)) is E2EStatus.WRONG_CRC, (v["name"], bit)


# --------------------------------------------------------------------------------- frames


@pytest.mark.parametrize("v", by_expect("ok"), ids=lambda v: v["name"])
def test_frame_vectors_encode_and_decode(codec: Codec, v: dict[str, Any]) -> None:
    cmd, node, data = codec.cmd_of(v["frame"]), v["node"], data_of(v)
    assert can_id(node, cmd) == int(v["can_id"], 16)
    assert codec.encode(cmd, sigs(v["signals"]), node=node) == data
    frame = codec.decode(int(v["can_id"], 16), data, node)
    want = {**sigs(v["signals"]), **sigs(v.get("decoded", {}))}
    assert frame.node == node and frame.cmd is cmd and frame.name == v["frame"]
    assert set(frame.signals) == set(want)
    for k, x in want.items():
        scale = codec.message(cmd).get_signal_by_name(k).scale
        assert same(frame.signals[k], x, tol=1e-6 * scale), k
    # decode -> encode is the identity on bytes
    assert codec.encode(cmd, frame.signals, node=node) == data


@pytest.mark.parametrize("v", by_expect("reject"), ids=lambda v: v["name"])
def test_frame_vectors_rejected_with_their_code(codec: Codec, v: dict[str, Any]) -> None:
    data = data_of(v)
    dlc = v.get("dlc", len(data))
    code = ErrorCode[v["error"]]
    cid = int(v["can_id"], 16)
    kw = {"extended": v.get("extended", False), "remote": v.get("remote", False)}
    if dlc != len(data):  # DLC 9..15 with 8 data bytes: only the classifier sees the DLC
        with pytest.raises(DecodeError) as e:
            codec.classify(cid, dlc, v["node"], **kw)
        assert e.value.code is code
        return
    with pytest.raises(DecodeError) as e:
        codec.decode(cid, data, v["node"], **kw)
    assert e.value.code is code
    rx = Receiver(v["node"], codec=codec)
    got = rx.receive(cid, data, **kw)
    assert got.result is code and got.frame is None
    assert rx.count[code] == 1 and rx.count[ErrorCode.OK] == 0


@pytest.mark.parametrize("v", by_expect("encode_reject"), ids=lambda v: v["name"])
def test_frame_vectors_refused_by_the_encoder(codec: Codec, v: dict[str, Any]) -> None:
    with pytest.raises(EncodeError) as e:
        codec.encode(codec.cmd_of(v["frame"]), sigs(v["signals"]), node=v["node"])
    assert e.value.code is ErrorCode[v["error"]]


def test_decoders_ignore_the_crc_but_the_receiver_does_not(codec: Codec) -> None:
    for v in by_expect("decode_ok_e2e_fails"):
        data, cid = data_of(v), int(v["can_id"], 16)
        assert codec.decode(cid, data, v["node"]).signals == v["signals"]
        got = Receiver(v["node"], codec=codec).receive(cid, data)
        assert got.result is ErrorCode.E2E and got.status is E2EStatus.WRONG_CRC


def test_vectors_cover_every_frame_every_error_and_both_directions() -> None:
    assert {v["frame"] for v in by_expect("ok")} == {
        "Sync",
        "StateRequest",
        "Sensor",
        "VoltageCmd",
        "Heartbeat",
        "SensorAux",
        "Reference",
        "ParamRequest",
        "ParamResponse",
        "Telemetry",
    }
    assert {v["error"] for v in by_expect("reject")} == {"ID", "NODE", "CMD", "DLC", "RANGE", "RESERVED"}
    pages = {v["signals"]["page"] for v in by_expect("ok") if v["frame"] == "Telemetry"}
    assert pages == set(range(11))  # every page, BOARD (10) included
    fields = {v["signals"]["field"] for v in by_expect("ok") if v["frame"] == "Reference"}
    assert fields == set(range(6))


def test_independent_byte_layouts(codec: Codec) -> None:
    """VoltageCmd and Sensor packed by hand, without cantools or the codec."""
    payload = bytearray(8)
    payload[1] = 7 | (1 << 4)  # counter 7, active
    payload[2:4] = struct.pack("<h", 1234)  # 1.234 V in mV
    payload[4:6] = struct.pack("<H", 4321)  # step
    payload[6] = 6  # sensor_counter
    payload[0] = crc8_bitwise(bytes((0x23, 0x00)) + bytes(payload[1:]))
    assert codec.encode(
        Cmd.VOLTAGE_CMD, {"e2e_counter": 7, "active": 1, "voltage": 1.234, "step": 4321, "sensor_counter": 6}
    ) == bytes(payload)
    link, motor, code, ctr = -98765 & 0xFFFFF, 123456, 2150, 5
    word = ctr << 8 | code << 12 | link << 24 | motor << 44
    raw = bytearray(word.to_bytes(8, "little"))
    raw[0] = crc8_bitwise(bytes((0x22, 0x00)) + bytes(raw[1:]))
    assert (
        codec.encode(Cmd.SENSOR, {"e2e_counter": 5, "current_code": 2150, "link_counts": -98765, "motor_counts": 123456}) == raw
    )


def test_no_bit_is_silently_ignored(codec: Codec) -> None:
    """Flipping any payload bit of a valid frame changes a decoded value or is rejected."""
    for v in by_expect("ok"):
        data, cid = data_of(v), int(v["can_id"], 16)
        base = codec.decode(cid, data, v["node"]).signals
        for bit in range(8, 64):
            bad = bytearray(data)
            bad[bit // 8] ^= 1 << (bit % 8)
            try:
                got = codec.decode(cid, bytes(bad), v["node"]).signals
            except DecodeError as e:
                assert e.code in (ErrorCode.RANGE, ErrorCode.RESERVED)
                continue
            assert any(not same(got.get(k), base.get(k)) for k in set(got) | set(base)), (v["name"], bit)


def test_random_frames_never_crash_and_accepted_ones_round_trip(codec: Codec) -> None:
    rng = random.Random(7)
    accepted = 0
    for i in range(20000):
        cid = rng.randrange(0x800) if i % 4 == 0 else 0x20 | rng.randrange(12)
        n = rng.randrange(10) if i % 16 == 0 else 8
        data = bytearray(rng.randrange(256) for _ in range(n))
        if i % 3 == 0 and n == 8:
            for k in range(2, 8, 2):
                data[k] = 0
            data[1] &= 0x3F
        try:
            f = codec.decode(cid, bytes(data), P.NODE_ANY)
        except DecodeError as e:
            assert e.code in ErrorCode
            continue
        accepted += 1
        again = codec.encode(f.cmd, f.signals, node=f.node)
        assert again[1:] == bytes(data[1:])
    assert accepted > 100


def test_encoder_is_strict_about_signals(codec: Codec) -> None:
    good = {"e2e_counter": 0, "active": 1, "voltage": 1.0, "step": 0, "sensor_counter": 0}
    with pytest.raises(EncodeError):
        codec.encode(Cmd.VOLTAGE_CMD, {**good, "bogus": 1})
    with pytest.raises(EncodeError):
        codec.encode(Cmd.VOLTAGE_CMD, {k: v for k, v in good.items() if k != "step"})
    with pytest.raises(EncodeError):
        codec.encode(Cmd.VOLTAGE_CMD, {**good, "step": 70000})
    with pytest.raises(EncodeError):
        codec.encode(Cmd.VOLTAGE_CMD, {**good, "step": 1.5})
    with pytest.raises(EncodeError):
        codec.encode(Cmd.TELEMETRY, {"e2e_counter": 0, "page": 7, "tracking_error": 1.0, "step": 0})
    with pytest.raises(EncodeError) as e:
        codec.encode(12, good)
    assert e.value.code is ErrorCode.CMD
    # rounding to the nearest mV, ties away from zero like the C codec
    d = codec.encode(Cmd.VOLTAGE_CMD, {**good, "voltage": 2.0004})
    assert codec.decode(0x23, d).signals["voltage"] == pytest.approx(2.0)
    d = codec.encode(Cmd.VOLTAGE_CMD, {**good, "voltage": -2.0006})
    assert codec.decode(0x23, d).signals["voltage"] == pytest.approx(-2.001)


def test_node_addressing(codec: Codec) -> None:
    sig = {"e2e_counter": 0, "time_us": 5, "step": 6}
    for node in (1, 2, 31, 63):
        data = codec.encode(Cmd.SYNC, sig, node=node)
        cid = can_id(node, Cmd.SYNC)
        assert codec.decode(cid, data, node).node == node
        assert codec.decode(cid, data, P.NODE_ANY).node == node
        other = 1 if node != 1 else 2
        with pytest.raises(DecodeError) as e:
            codec.decode(cid, data, other)
        assert e.value.code is ErrorCode.NODE
        # a frame copied to another node's ID fails its CRC (data ID = CAN ID)
        assert e2e_crc(can_id(other, Cmd.SYNC), data) != data[0]
    assert P.split_id(0x7E9) == (63, 9)
    with pytest.raises(EncodeError):
        can_id(0, 1)


# ------------------------------------------------------------------------ sender/receiver


def test_sender_and_receiver_pipeline(codec: Codec) -> None:
    tx, rx = Sender(7, codec), Receiver(7, max_delta=2, codec=codec)
    sig = {"current_code": 2048, "link_counts": 0, "motor_counts": 0}
    results = []
    last = None
    for i in range(40):
        cid, data = tx.encode(Cmd.SENSOR, {**sig, "link_counts": i})
        assert cid == can_id(7, Cmd.SENSOR) and data[1] & 0x0F == i % 16
        if i in (20, 21):
            continue
        r = rx.receive(cid, data)
        results.append((r.result, r.status))
        if r.frame is not None:
            assert r.frame.signals["link_counts"] == i
        last = (cid, data)
    assert results[0] == (ErrorCode.OK, E2EStatus.INITIAL)
    assert results[20] == (ErrorCode.E2E, E2EStatus.WRONG_SEQUENCE)  # i = 22: jump of 3 > 2
    assert all(r == (ErrorCode.OK, E2EStatus.OK) for k, r in enumerate(results) if k not in (0, 20))
    assert last is not None
    assert rx.receive(*last).status is E2EStatus.REPEATED
    bad = bytearray(last[1])
    bad[3] ^= 1
    assert rx.receive(last[0], bytes(bad)).status is E2EStatus.WRONG_CRC
    tx.encode(Cmd.SENSOR, sig)
    r = rx.receive(*tx.encode(Cmd.SENSOR, sig))
    assert r.status is E2EStatus.OK_SOME_LOST and rx.e2e_lost == 1
    assert (rx.e2e_repeated, rx.e2e_wrong_crc, rx.e2e_wrong_sequence) == (1, 1, 1)
    assert rx.count[ErrorCode.OK] == 38 and rx.count[ErrorCode.E2E] == 3
    r = rx.receive(*Sender(8, codec).encode(Cmd.SENSOR, sig))
    assert r.result is ErrorCode.NODE and r.status is E2EStatus.NO_NEW_DATA
    # a failed encode does not consume a counter
    before = tx._tx[Cmd.HEARTBEAT].counter
    with pytest.raises(EncodeError):
        tx.encode(
            Cmd.HEARTBEAT,
            {"state": 9, "insecure": 0, "errors": 0, "seq_echo": 0, "frames_rejected": 0, "e2e_errors": 0, "deadline_misses": 0},
        )
    assert tx._tx[Cmd.HEARTBEAT].counter == before


def test_over_a_python_can_virtual_bus(codec: Codec) -> None:
    import can

    with can.Bus(interface="virtual", channel="fj-proto-test") as a, can.Bus(interface="virtual", channel="fj-proto-test") as b:
        tx, rx = Sender(1, codec), Receiver(1, codec=codec)
        a.send(tx.message(Cmd.VOLTAGE_CMD, {"active": 1, "voltage": -3.25, "step": 1, "sensor_counter": 0}))
        msg = b.recv(timeout=1.0)
        assert msg is not None
        got = rx.receive_message(msg)
        assert got.result is ErrorCode.OK and got.frame is not None
        assert got.frame.signals["voltage"] == pytest.approx(-3.25)
        a.send(can.Message(arbitration_id=0x23, data=msg.data, is_extended_id=True))
        assert rx.receive_message(b.recv(timeout=1.0)).result is ErrorCode.ID


# ------------------------------------------------------------------------------- unwrap


@pytest.mark.parametrize("case", UNWRAP, ids=lambda c: c["name"])
def test_unwrap_vectors(case: dict[str, Any]) -> None:
    u = Unwrapper(case["bits"])
    assert [u.update(r) for r in case["raw"]] == case["expected"]


def test_unwrap_random_walk_through_sensor_frames(codec: Codec) -> None:
    rng = random.Random(11)
    truth, u = -300000, Unwrapper()
    for _ in range(3000):
        truth += rng.randrange(-400000, 400001)
        data = codec.encode(Cmd.SENSOR, {"e2e_counter": 0, "current_code": 0, "link_counts": truth, "motor_counts": 0})
        wire = codec.decode(0x22, data).signals["link_counts"]
        assert -(1 << 19) <= wire < (1 << 19)
        assert u.update(wire) == truth
