#!/usr/bin/env python3
"""Write the shared test vectors protocol/vectors/{frames,e2e,unwrap}.json.

The vectors are the frozen contract between the C codec (firmware/protocol) and the Python one
(emulator/flexjoint/can/protocol.py): both test suites run every vector. This script only drafts them
from the Python codec; once checked in they are reviewed data, and a change to any byte is a
protocol change (bump the DBC VERSION and say so in protocol/README.md).

    PYTHONPATH=emulator python3 protocol/tools/make_vectors.py          # rewrite the files
    PYTHONPATH=emulator python3 protocol/tools/make_vectors.py --check  # exit 1 if they differ

Format (see protocol/README.md, "Test vectors"): hex strings are the 8 data bytes as sent, byte 0
first; floats are float32-exact; non-finite floats are written as the strings "nan", "inf",
"-inf".
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "emulator"))

from flexjoint.can.protocol import (  # noqa: E402 (the package from this checkout, by the line above)
    Cmd,
    Codec,
    E2EReceiver,
    Unwrapper,
    can_id,
    crc8_sae_j1850,
    e2e_crc,
    e2e_protect,
)

OUT = ROOT / "protocol" / "vectors"


def f32(x: float) -> float:
    """The float32 nearest to x, as a Python float."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def jval(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return v


def jsig(sigs: dict[str, Any]) -> dict[str, Any]:
    return {k: jval(v) for k, v in sigs.items()}


# ------------------------------------------------------------------------- frame vectors


def frame_vectors(codec: Codec) -> list[dict[str, Any]]:
    vecs: list[dict[str, Any]] = []

    def ok(name: str, cmd: Cmd, sigs: dict[str, Any], node: int = 1, decoded: dict[str, Any] | None = None) -> None:
        data = codec.encode(cmd, sigs, node=node)
        v: dict[str, Any] = {
            "name": name,
            "expect": "ok",
            "frame": codec.name(cmd),
            "node": node,
            "can_id": f"0x{can_id(node, cmd):03X}",
            "data": data.hex(" "),
            "signals": jsig(sigs),
        }
        if decoded is not None:
            v["decoded"] = jsig(decoded)
        # Self-check: what we write must decode back.
        got = codec.decode(can_id(node, cmd), data, node).signals
        want = {**sigs, **(decoded or {})}
        assert set(got) == set(want), (name, got, want)
        vecs.append(v)

    def reject(
        name: str,
        error: str,
        cid: int,
        payload: bytes,
        *,
        node: int = 1,
        dlc: int | None = None,
        extended: bool = False,
        remote: bool = False,
        protect: bool = True,
        note: str = "",
    ) -> None:
        data = e2e_protect(cid & 0x7FF, payload[1] & 0x0F, payload) if protect and len(payload) >= 2 else payload
        v: dict[str, Any] = {
            "name": name,
            "expect": "reject",
            "error": error,
            "node": node,
            "can_id": f"0x{cid:03X}",
            "data": data.hex(" "),
        }
        if dlc is not None:
            v["dlc"] = dlc
        if extended:
            v["extended"] = True
        if remote:
            v["remote"] = True
        if note:
            v["note"] = note
        vecs.append(v)

    def enc_reject(name: str, error: str, cmd: Cmd, sigs: dict[str, Any], node: int = 1) -> None:
        vecs.append(
            {
                "name": name,
                "expect": "encode_reject",
                "error": error,
                "frame": codec.name(cmd),
                "node": node,
                "signals": jsig(sigs),
            }
        )

    S = Cmd
    # Sync
    ok("sync_typical", S.SYNC, {"e2e_counter": 0, "time_us": 1234567, "step": 1234})
    ok("sync_zero", S.SYNC, {"e2e_counter": 0, "time_us": 0, "step": 0})
    ok("sync_max", S.SYNC, {"e2e_counter": 15, "time_us": 4294967295, "step": 65535})
    # StateRequest
    for req, nm in enumerate(["none", "disable", "ready", "enable", "fault_reset"]):
        ok(f"state_request_{nm}", S.STATE_REQUEST, {"e2e_counter": req, "request": req, "seq": 17 * req + 3})
    ok("state_request_seq_max", S.STATE_REQUEST, {"e2e_counter": 15, "request": 3, "seq": 255})
    # Sensor
    ok("sensor_typical", S.SENSOR, {"e2e_counter": 5, "current_code": 2150, "link_counts": 1234, "motor_counts": -98765})
    ok("sensor_zero_current", S.SENSOR, {"e2e_counter": 0, "current_code": 2048, "link_counts": 0, "motor_counts": 0})
    ok(
        "sensor_code_min_counts_min",
        S.SENSOR,
        {"e2e_counter": 14, "current_code": 0, "link_counts": -524288, "motor_counts": -524288},
    )
    ok(
        "sensor_code_max_counts_max",
        S.SENSOR,
        {"e2e_counter": 15, "current_code": 4095, "link_counts": 524287, "motor_counts": 524287},
    )
    ok(
        "sensor_counts_wrap",
        S.SENSOR,
        {"e2e_counter": 1, "current_code": 1000, "link_counts": 524288, "motor_counts": 1000000},
        decoded={"link_counts": -524288, "motor_counts": -48576},
    )
    ok(
        "sensor_counts_wrap_negative",
        S.SENSOR,
        {"e2e_counter": 2, "current_code": 3000, "link_counts": -1000000, "motor_counts": 2147483647},
        decoded={"link_counts": 48576, "motor_counts": -1},
    )
    # VoltageCmd
    ok("voltage_off", S.VOLTAGE_CMD, {"e2e_counter": 0, "active": 0, "voltage": 0.0, "step": 0, "sensor_counter": 0})
    ok("voltage_typical", S.VOLTAGE_CMD, {"e2e_counter": 7, "active": 1, "voltage": 1.234, "step": 4321, "sensor_counter": 6})
    ok(
        "voltage_negative",
        S.VOLTAGE_CMD,
        {"e2e_counter": 8, "active": 1, "voltage": -11.999, "step": 65535, "sensor_counter": 15},
    )
    ok("voltage_max", S.VOLTAGE_CMD, {"e2e_counter": 9, "active": 1, "voltage": 24.0, "step": 1, "sensor_counter": 1})
    ok("voltage_min", S.VOLTAGE_CMD, {"e2e_counter": 10, "active": 1, "voltage": -24.0, "step": 2, "sensor_counter": 2})
    ok("voltage_one_lsb", S.VOLTAGE_CMD, {"e2e_counter": 11, "active": 1, "voltage": -0.001, "step": 3, "sensor_counter": 3})
    # Heartbeat
    for st, nm in enumerate(["disabled", "ready", "enabled", "fault"]):
        ok(
            f"heartbeat_{nm}",
            S.HEARTBEAT,
            {
                "e2e_counter": st,
                "state": st,
                "insecure": st % 2,
                "errors": 0 if st < 3 else 0x0009,
                "seq_echo": 40 + st,
                "frames_rejected": st,
                "e2e_errors": 2 * st,
                "deadline_misses": 3 * st,
            },
        )
    ok(
        "heartbeat_all_max",
        S.HEARTBEAT,
        {
            "e2e_counter": 15,
            "state": 3,
            "insecure": 1,
            "errors": 65535,
            "seq_echo": 255,
            "frames_rejected": 255,
            "e2e_errors": 255,
            "deadline_misses": 255,
        },
    )
    # SensorAux
    ok("sensor_aux_24v", S.SENSOR_AUX, {"e2e_counter": 3, "bus_voltage": 24.0})
    ok("sensor_aux_zero", S.SENSOR_AUX, {"e2e_counter": 0, "bus_voltage": 0.0})
    ok("sensor_aux_max", S.SENSOR_AUX, {"e2e_counter": 15, "bus_voltage": 60.0})
    ok("sensor_aux_fraction", S.SENSOR_AUX, {"e2e_counter": 4, "bus_voltage": 12.345})
    # Reference
    ok("reference_commit_sine", S.REFERENCE, {"e2e_counter": 0, "field": 0, "kind": 1})
    ok("reference_commit_constant", S.REFERENCE, {"e2e_counter": 1, "field": 0, "kind": 0})
    ok("reference_amplitude", S.REFERENCE, {"e2e_counter": 2, "field": 1, "amplitude": 1.0})
    ok("reference_omega", S.REFERENCE, {"e2e_counter": 3, "field": 2, "omega": f32(6.2831855)})
    ok("reference_phase", S.REFERENCE, {"e2e_counter": 4, "field": 3, "phase": -1.0})
    ok("reference_offset", S.REFERENCE, {"e2e_counter": 5, "field": 4, "offset": f32(0.1)})
    ok("reference_blend", S.REFERENCE, {"e2e_counter": 6, "field": 5, "blend_s": 2.5})
    ok("reference_amplitude_min", S.REFERENCE, {"e2e_counter": 7, "field": 1, "amplitude": -10.0})
    ok("reference_omega_max", S.REFERENCE, {"e2e_counter": 8, "field": 2, "omega": 1000.0})
    ok("reference_blend_max", S.REFERENCE, {"e2e_counter": 9, "field": 5, "blend_s": 100.0})
    # ParamRequest
    ok("param_read_float", S.PARAM_REQUEST, {"e2e_counter": 0, "op": 0, "value_type": 0, "index": 3, "value_float": 0.0})
    ok("param_write_float", S.PARAM_REQUEST, {"e2e_counter": 1, "op": 1, "value_type": 0, "index": 12, "value_float": f32(0.05)})
    ok("param_write_int", S.PARAM_REQUEST, {"e2e_counter": 2, "op": 1, "value_type": 1, "index": 65535, "value_int": -7})
    ok("param_write_int_min", S.PARAM_REQUEST, {"e2e_counter": 3, "op": 1, "value_type": 1, "index": 0, "value_int": -2147483648})
    ok(
        "param_write_float_huge",
        S.PARAM_REQUEST,
        {"e2e_counter": 4, "op": 1, "value_type": 0, "index": 1, "value_float": f32(3.0e38)},
    )
    # ParamResponse
    ok(
        "param_response_float",
        S.PARAM_RESPONSE,
        {"e2e_counter": 0, "op": 0, "value_type": 0, "index": 3, "value_float": f32(-2.75)},
    )
    ok(
        "param_response_int",
        S.PARAM_RESPONSE,
        {"e2e_counter": 1, "op": 1, "value_type": 1, "index": 200, "value_int": 2147483647},
    )
    for status, nm in [
        (1, "unknown_index"),
        (2, "read_only"),
        (4, "out_of_range"),
        (5, "not_finite"),
        (7, "refused_state"),
        (8, "failed"),
    ]:
        ok(
            f"param_response_error_{nm}",
            S.PARAM_RESPONSE,
            {"e2e_counter": status, "op": 1, "value_type": 2, "index": 100 + status, "status": status},
        )
    # Telemetry
    floats = {
        0: ("tracking_error", f32(-0.0123)),
        1: ("y_ref", f32(0.8414709)),
        2: ("v", f32(-1.5e5)),
        3: ("lambda", f32(0.25)),
        4: ("theta2_norm", f32(3.5)),
        5: ("theta4_norm", 0.0),
        6: ("theta5_norm", f32(1e-7)),
    }
    for page, (sig, val) in floats.items():
        ok(f"telemetry_{sig}", S.TELEMETRY, {"e2e_counter": page, "page": page, sig: val, "step": 1000 + page})
    ok("telemetry_nan_v", S.TELEMETRY, {"e2e_counter": 10, "page": 2, "v": math.nan, "step": 7})
    ok("telemetry_timing_a", S.TELEMETRY, {"e2e_counter": 7, "page": 7, "period_us": 1000, "compute_us": 37, "step": 1007})
    ok("telemetry_timing_b", S.TELEMETRY, {"e2e_counter": 8, "page": 8, "latency_us": 212, "jitter_us": 65535, "step": 1008})
    ok("telemetry_deadlines", S.TELEMETRY, {"e2e_counter": 9, "page": 9, "deadline_misses": 4294967295, "step": 65535})
    ok(
        "telemetry_board",
        S.TELEMETRY,
        {"e2e_counter": 10, "page": 10, "reset_flags": 0x24, "bus_voltage": 23.98, "current_offset": 2101, "step": 3},
    )
    # Other nodes
    ok("node2_voltage", S.VOLTAGE_CMD, {"e2e_counter": 4, "active": 1, "voltage": 3.3, "step": 9, "sensor_counter": 4}, node=2)
    ok("node63_telemetry", S.TELEMETRY, {"e2e_counter": 12, "page": 9, "deadline_misses": 3, "step": 4}, node=63)

    # ---- decode rejections (payloads carry a valid E2E CRC unless said otherwise)
    good = bytes.fromhex(vecs[[v["name"] for v in vecs].index("voltage_typical")]["data"].replace(" ", ""))
    vid = can_id(1, S.VOLTAGE_CMD)
    reject(
        "reject_extended_id",
        "ID",
        vid,
        good,
        extended=True,
        note="same bytes as voltage_typical, 29-bit frame (C: id | 0x80000000)",
    )
    reject("reject_remote", "ID", vid, good, remote=True, note="C: id | 0x40000000")
    reject("reject_id_above_11_bits", "ID", 0x800 | vid, good)
    reject("reject_node0", "NODE", S.VOLTAGE_CMD, good)
    reject("reject_other_node", "NODE", can_id(2, S.VOLTAGE_CMD), good, note="node 2 frame, decoder expects node 1")
    reject("reject_node63_for_node1", "NODE", can_id(63, S.SENSOR), good)
    reject("reject_unknown_cmd_10", "CMD", can_id(1, 10), good)
    reject("reject_unknown_cmd_31", "CMD", can_id(1, 31), good)
    reject("reject_dlc0", "DLC", vid, b"", protect=False)
    reject("reject_dlc7", "DLC", vid, good[:7], protect=False)
    reject("reject_dlc9", "DLC", vid, good, dlc=9, protect=False, note="DLC code 9 with 8 data bytes")

    def payload(*pairs: tuple[int, int], counter: int = 3) -> bytes:
        b = bytearray(8)
        b[1] = counter
        for i, v in pairs:
            b[i] |= v
        return bytes(b)

    r = "RANGE"
    reject("reject_voltage_above_24v", r, vid, payload((2, 0xC1), (3, 0x5D), (1, 0x10)), note="raw 24001 mV")
    reject("reject_voltage_below_minus_24v", r, vid, payload((2, 0x3F), (3, 0xA2), (1, 0x10)), note="raw -24001 mV")
    reject("reject_heartbeat_state_4", r, can_id(1, S.HEARTBEAT), payload((1, 0x40)))
    reject("reject_state_request_5", r, can_id(1, S.STATE_REQUEST), payload((1, 0x50)))
    reject("reject_state_request_15", r, can_id(1, S.STATE_REQUEST), payload((1, 0xF0)))
    reject("reject_bus_voltage_above_60v", r, can_id(1, S.SENSOR_AUX), payload((2, 0x61), (3, 0xEA)), note="raw 60001 mV")
    ref = can_id(1, S.REFERENCE)
    reject("reject_reference_field_6", r, ref, payload((1, 0x60)))
    reject("reject_reference_field_15", r, ref, payload((1, 0xF0), (2, 0xFF)))
    reject("reject_reference_kind_2", r, ref, payload((2, 0x02)))

    def with_f32(base: bytes, at: int, x: float) -> bytes:
        b = bytearray(base)
        b[at : at + 4] = struct.pack("<f", x)
        return bytes(b)

    reject("reject_reference_amplitude_10_5", r, ref, with_f32(payload((1, 0x10)), 2, 10.5))
    reject("reject_reference_omega_negative", r, ref, with_f32(payload((1, 0x20)), 2, -1.0))
    reject("reject_reference_phase_nan", r, ref, with_f32(payload((1, 0x30)), 2, math.nan))
    reject("reject_reference_blend_inf", r, ref, with_f32(payload((1, 0x50)), 2, math.inf))
    preq = can_id(1, S.PARAM_REQUEST)
    reject("reject_param_request_type_2", r, preq, payload((1, 0x40)))
    reject("reject_param_request_type_3", r, preq, payload((1, 0x60)))
    reject("reject_param_request_nan", r, preq, with_f32(payload((1, 0x10)), 4, math.nan))
    reject("reject_param_request_inf", r, preq, with_f32(payload((1, 0x10)), 4, -math.inf))
    pres = can_id(1, S.PARAM_RESPONSE)
    reject("reject_param_response_type_3", r, pres, payload((1, 0x60)))
    reject("reject_param_response_status_0", r, pres, payload((1, 0x40)))
    reject("reject_param_response_status_9", r, pres, payload((1, 0x40), (4, 0x09)))
    reject("reject_param_response_nan", r, pres, with_f32(payload(), 4, math.nan))
    tel = can_id(1, S.TELEMETRY)
    reject("reject_telemetry_page_11", r, tel, payload((1, 0xB0)))
    reject("reject_telemetry_page_15", r, tel, payload((1, 0xF0)))
    x = "RESERVED"
    reject("reject_sync_reserved_bit12", x, can_id(1, S.SYNC), payload((1, 0x10)))
    reject("reject_state_request_reserved_byte3", x, can_id(1, S.STATE_REQUEST), payload((1, 0x30), (3, 0x01)))
    reject("reject_state_request_reserved_byte7", x, can_id(1, S.STATE_REQUEST), payload((7, 0x80)))
    reject("reject_voltage_reserved_bit13", x, vid, payload((1, 0x20)))
    reject("reject_voltage_reserved_bit52", x, vid, payload((6, 0x10)))
    reject("reject_sensor_aux_reserved_byte4", x, can_id(1, S.SENSOR_AUX), payload((4, 0x01)))
    reject("reject_reference_commit_reserved_byte3", x, ref, payload((2, 0x01), (3, 0x01)))
    reject("reject_reference_float_reserved_byte6", x, ref, with_f32(payload((1, 0x10), (6, 0x01)), 2, 1.0))
    reject("reject_param_request_reserved_bit15", x, preq, payload((1, 0x80)))
    reject("reject_param_response_error_reserved_byte5", x, pres, payload((1, 0x40), (4, 0x01), (5, 0x01)))
    reject(
        "reject_heartbeat_wrong_crc_still_decodes",
        "OK",
        can_id(1, S.HEARTBEAT),
        payload((1, 0x10)),
        protect=False,
        note="decoders do not check the CRC: decode succeeds, receive reports E2E/WRONG_CRC",
    )
    vecs[-1]["expect"] = "decode_ok_e2e_fails"
    vecs[-1]["frame"] = "Heartbeat"
    vecs[-1]["signals"] = {
        "e2e_counter": 3,
        "state": 1,
        "insecure": 0,
        "errors": 0,
        "seq_echo": 0,
        "frames_rejected": 0,
        "e2e_errors": 0,
        "deadline_misses": 0,
    }
    del vecs[-1]["error"]

    # ---- encode rejections (values that no encoder may put on the bus)
    enc_reject(
        "encode_voltage_above_24v",
        r,
        S.VOLTAGE_CMD,
        {"e2e_counter": 0, "active": 1, "voltage": 24.5, "step": 0, "sensor_counter": 0},
    )
    enc_reject(
        "encode_voltage_nan",
        r,
        S.VOLTAGE_CMD,
        {"e2e_counter": 0, "active": 1, "voltage": math.nan, "step": 0, "sensor_counter": 0},
    )
    enc_reject(
        "encode_voltage_minus_inf",
        r,
        S.VOLTAGE_CMD,
        {"e2e_counter": 0, "active": 1, "voltage": -math.inf, "step": 0, "sensor_counter": 0},
    )
    enc_reject("encode_counter_16", r, S.SYNC, {"e2e_counter": 16, "time_us": 0, "step": 0})
    enc_reject(
        "encode_current_code_4096", r, S.SENSOR, {"e2e_counter": 0, "current_code": 4096, "link_counts": 0, "motor_counts": 0}
    )
    enc_reject(
        "encode_state_4",
        r,
        S.HEARTBEAT,
        {
            "e2e_counter": 0,
            "state": 4,
            "insecure": 0,
            "errors": 0,
            "seq_echo": 0,
            "frames_rejected": 0,
            "e2e_errors": 0,
            "deadline_misses": 0,
        },
    )
    enc_reject("encode_request_5", r, S.STATE_REQUEST, {"e2e_counter": 0, "request": 5, "seq": 0})
    enc_reject("encode_bus_voltage_negative", r, S.SENSOR_AUX, {"e2e_counter": 0, "bus_voltage": -0.5})
    enc_reject("encode_reference_amplitude_11", r, S.REFERENCE, {"e2e_counter": 0, "field": 1, "amplitude": 11.0})
    enc_reject("encode_reference_field_6", r, S.REFERENCE, {"e2e_counter": 0, "field": 6})
    enc_reject("encode_reference_kind_2", r, S.REFERENCE, {"e2e_counter": 0, "field": 0, "kind": 2})
    enc_reject(
        "encode_param_nan", r, S.PARAM_REQUEST, {"e2e_counter": 0, "op": 1, "value_type": 0, "index": 1, "value_float": math.nan}
    )
    enc_reject("encode_param_type_2_request", r, S.PARAM_REQUEST, {"e2e_counter": 0, "op": 1, "value_type": 2, "index": 1})
    enc_reject(
        "encode_param_status_9", r, S.PARAM_RESPONSE, {"e2e_counter": 0, "op": 0, "value_type": 2, "index": 1, "status": 9}
    )
    enc_reject("encode_telemetry_page_11", r, S.TELEMETRY, {"e2e_counter": 0, "page": 11, "step": 0})
    enc_reject("encode_telemetry_board_bus_82v", r, S.TELEMETRY, {"e2e_counter": 0, "page": 10, "bus_voltage": 82.0, "step": 0})
    enc_reject("encode_node_0", "NODE", S.SYNC, {"e2e_counter": 0, "time_us": 0, "step": 0}, node=0)
    enc_reject("encode_node_64", "NODE", S.SYNC, {"e2e_counter": 0, "time_us": 0, "step": 0}, node=64)
    return vecs


# --------------------------------------------------------------------------- E2E vectors


def e2e_vectors() -> dict[str, Any]:
    crc_cases = [
        "",
        "313233343536373839",
        "00000000",
        "F20183",
        "0FAA0055",
        "00FF5511",
        "332255AABBCCDDEEFF",
        "926B55",
        "FFFFFFFF",
    ]
    crc8 = [{"data": h.lower(), "crc": f"0x{crc8_sae_j1850(bytes.fromhex(h)):02X}"} for h in crc_cases]
    frames = [
        (0x022, "00 05 66 08 d2 04 00 00"),
        (0x023, "00 07 00 00 00 00 00 00"),
        (0x7E9, "00 ff ff ff ff ff ff ff"),
        (0x000, "00 00 00 00 00 00 00 00"),
    ]
    e2e = [
        {"data_id": f"0x{i:03X}", "data": d, "crc": f"0x{e2e_crc(i, bytes.fromhex(d.replace(' ', ''))):02X}"} for i, d in frames
    ]

    base = bytes.fromhex("0000660812345678")
    data_id = 0x022

    def frame(counter: int, did: int = data_id) -> bytes:
        return e2e_protect(did, counter, base)

    def corrupt(counter: int) -> bytes:
        b = bytearray(frame(counter))
        b[5] ^= 0x04
        return bytes(b)

    seqs: list[dict[str, Any]] = []

    def seq(name: str, max_delta: int, steps: list[tuple[str, Any]], note: str = "") -> None:
        rx = E2EReceiver(max_delta)
        out = []
        for kind, arg in steps:
            if kind == "none":
                data = None
            elif kind == "ok":
                data = frame(arg)
            elif kind == "bad":
                data = corrupt(arg)
            elif kind == "id":
                data = frame(arg[0], arg[1])
            elif kind == "raw":
                data = bytes.fromhex(arg)
            else:
                raise ValueError(kind)
            st = rx.check(data_id, data)
            step: dict[str, Any] = {"data": None if data is None else data.hex(" "), "status": st.name}
            if st.name == "OK_SOME_LOST":
                step["lost"] = rx.lost
            out.append(step)
        v: dict[str, Any] = {"name": name, "max_delta": max_delta, "data_id": f"0x{data_id:03X}", "steps": out}
        if note:
            v["note"] = note
        seqs.append(v)

    seq("in_order_across_wrap", 1, [("ok", 13), ("ok", 14), ("ok", 15), ("ok", 0), ("ok", 1)])
    seq("repeated", 1, [("ok", 5), ("ok", 5), ("ok", 5), ("ok", 6)])
    seq(
        "some_lost_then_wrong_sequence",
        3,
        [("ok", 0), ("ok", 2), ("ok", 5), ("ok", 9), ("ok", 10)],
        "jumps of 2 and 3 are within max_delta 3; a jump of 4 is not; resync after it",
    )
    seq("some_lost_across_wrap", 3, [("ok", 14), ("ok", 1), ("ok", 2)])
    seq("wrong_crc_keeps_state", 1, [("ok", 0), ("bad", 1), ("ok", 1), ("ok", 2)])
    seq("wrong_crc_before_first", 1, [("bad", 4), ("ok", 4), ("ok", 5)])
    seq(
        "wrong_data_id",
        1,
        [("ok", 0), ("id", (1, 0x042)), ("ok", 1)],
        "a frame protected for data ID 0x042 fails the CRC of 0x022",
    )
    seq(
        "no_new_data_widens_window",
        1,
        [("ok", 0), ("none", None), ("none", None), ("ok", 3), ("ok", 5)],
        "two silent periods allow a jump of 3 once; then the window is back to 1",
    )
    seq("no_new_data_before_first", 1, [("none", None), ("none", None), ("ok", 7), ("ok", 8)])
    seq("backwards_is_wrong_sequence", 2, [("ok", 8), ("ok", 7), ("ok", 8)])
    seq(
        "window_capped_at_15",
        1,
        [("ok", 0)] + [("none", None)] * 20 + [("ok", 0), ("ok", 15)],
        "delta 0 is always REPEATED; the window never exceeds 15",
    )
    seq("max_delta_0_is_1", 0, [("ok", 0), ("ok", 2)])
    seq("max_delta_20_is_15", 20, [("ok", 0), ("ok", 15), ("ok", 14)])
    seq("short_frame", 1, [("raw", "00"), ("ok", 3)])
    return {"crc8_sae_j1850": crc8, "e2e_crc": e2e, "sequences": seqs}


# ------------------------------------------------------------------------ unwrap vectors


def unwrap_vectors() -> list[dict[str, Any]]:
    cases: list[tuple[str, int, list[int]]] = [
        ("forward_across_wrap", 20, [524280, 524287, -524288, -524280]),
        ("backward_across_wrap", 20, [-524280, -524288, 524287, 524000]),
        ("first_negative", 20, [-5, -3, 2]),
        ("unsigned_raw_same_as_signed", 20, [0xFFFFF, 0x00001, 0xFFFFE]),
        ("many_turns_forward", 20, [(300000 * k) & 0xFFFFF for k in range(12)]),
        ("many_turns_backward", 20, [(-250000 * k) & 0xFFFFF for k in range(12)]),
        ("largest_step", 20, [0, 524287, 1048574 & 0xFFFFF]),
        ("int32_wraps_bits32", 32, [2147483600, -2147483600, -2147483000]),
        ("bits16", 16, [32767, -32768, 0, 32767]),
    ]
    out = []
    for name, bits, raws in cases:
        u = Unwrapper(bits)
        out.append({"name": name, "bits": bits, "raw": raws, "expected": [u.update(r) for r in raws]})
    return out


def render() -> dict[str, str]:
    codec = Codec()
    docs = {
        "frames.json": {
            "description": "flexjoint frames: physical values <-> exact bytes (node addressing, "
            "E2E CRC and counter included) and frames every decoder must reject. "
            "Run by tests/c/protocol and tests/python/test_protocol.py.",
            "dbc": "protocol/flexjoint.dbc",
            "expect": {
                "ok": "encode(signals) == data and decode(data) == signals (with 'decoded' overriding fields that wrap)",
                "reject": "decode(can_id, data[:dlc]) fails with error",
                "encode_reject": "encode(signals) fails with error",
                "decode_ok_e2e_fails": "decode succeeds; the E2E check says WRONG_CRC",
            },
            "vectors": frame_vectors(codec),
        },
        "e2e.json": {
            "description": "CRC-8 SAE J1850 check values, E2E CRCs over data ID + bytes 1..7, "
            "and receiver sequences with the expected status of every step "
            "(data null = no frame this period).",
            **e2e_vectors(),
        },
        "unwrap.json": {
            "description": "Wrapping counts (only the low 'bits' bits count) and the multi-turn "
            "int32 the unwrapper must return after each.",
            "cases": unwrap_vectors(),
        },
    }
    return {k: json.dumps(v, indent=1) + "\n" for k, v in docs.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="do not write; exit 1 if a checked-in vector file differs")
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    rc = 0
    for name, text in render().items():
        path = OUT / name
        if args.check:
            same = path.exists() and path.read_text() == text
            print(f"{path}: {'up to date' if same else 'DIFFERS'}")
            rc |= 0 if same else 1
        else:
            path.write_text(text)
    return rc


if __name__ == "__main__":
    sys.exit(main())
