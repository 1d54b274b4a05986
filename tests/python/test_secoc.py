"""Authenticated frames in Python (flexjoint.can.secoc) against protocol/vectors/siphash.json (the
published SipHash-2-4 vectors) and secoc.json (MACs and frame sequences with the verdict of every
step), which the C tests (tests/c/protocol/test_fj_secoc.c) run against firmware/protocol too; the
C headers' constants and status numbers against the twin's; and the C library (through the core's
shared library) against the twin on random messages and random traffic.
"""

from __future__ import annotations

import ctypes
import json
import random
import re
import struct
from pathlib import Path
from typing import Any

import pytest

import secoc_vectors  # beside the tests (conftest.py puts this folder on the path)
from flexjoint import core
from flexjoint.can import secoc
from flexjoint.can.secoc import Receiver, SecocError, Sender, Status

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "protocol" / "vectors"
HEADER = ROOT / "firmware" / "protocol" / "fj_secoc.h"
SIPHASH = json.loads((VECTORS / "siphash.json").read_text())
SECOC = json.loads((VECTORS / "secoc.json").read_text())
KEY = bytes.fromhex(SECOC["key"])


@pytest.mark.parametrize("v", SIPHASH["vectors"], ids=lambda v: f"len{v['len']}")
def test_siphash_reference_vectors(v: dict[str, Any]) -> None:
    key = bytes.fromhex(SIPHASH["key"])
    assert secoc.siphash24(key, bytes(range(v["len"]))) == int(v["hash"], 16)


def test_siphash_vectors_are_the_published_ones() -> None:
    assert len(SIPHASH["vectors"]) == 64 and SIPHASH["key"] == bytes(range(16)).hex()
    # the paper's Appendix A example and the first bytes of the reference's vectors.h
    assert SIPHASH["vectors"][15]["hash"] == "0xa129ca6149be45e5"
    assert int(SIPHASH["vectors"][0]["hash"], 16).to_bytes(8, "little") == bytes.fromhex("310e0edd47db6f72")


def test_siphash_refuses_a_key_of_the_wrong_length() -> None:
    with pytest.raises(ValueError, match="16 bytes"):
        secoc.siphash24(bytes(15), b"")


@pytest.mark.parametrize("v", SECOC["macs"], ids=lambda v: f"id{v['can_id']:03x}")
def test_mac_vectors(v: dict[str, Any]) -> None:
    assert secoc.mac(KEY, v["can_id"], bytes.fromhex(v["payload"]), v["freshness"]) == int(v["mac"], 16)


def test_mac_is_siphash_of_the_data_to_authenticate() -> None:
    """Built with struct here, not with the module's own packing."""
    payload = bytes.fromhex("9c0d660812345678")
    msg = struct.pack("<H", 0x022) + payload + struct.pack("<I", 0x10)
    assert secoc.mac(KEY, 0x022, payload, 0x10) == secoc.siphash24(KEY, msg) >> 36
    with pytest.raises(SecocError) as e:
        secoc.mac(KEY, 0x022, bytes(61), 0)
    assert e.value.status is Status.BAD_LENGTH


def _run(seq: dict[str, Any]) -> list[str]:
    """Replays a sequence on the twin; returns one line per step whose result differs."""
    tx, rx = Sender(KEY, seq["tx_last"]), Receiver(KEY, seq["window"])
    bad = []
    for k, st in enumerate(seq["steps"]):
        op, payload, trailer = st["op"], bytes.fromhex(st.get("payload", "")), bytes.fromhex(st.get("trailer", ""))
        got: dict[str, Any] = {}
        want = {key: st[key] for key in ("status", "highest", "last", "trailer", "out", "out_trailer") if key in st}
        if op == "protect":
            try:
                got = {"status": "OK", "trailer": tx.protect(st["can_id"], payload).hex()}
            except SecocError as e:
                got = {"status": e.status.name, "trailer": ""}
            got["last"] = tx.last
        elif op == "verify":
            got = {"status": rx.verify(st["can_id"], payload, trailer).name, "highest": rx.highest}
            want.pop("trailer")
        elif op == "challenge":
            request = rx.challenge(st["nonce"], st["can_id"])
            got = {"trailer": request[1].hex()}
            if request[0].hex() != st["payload"]:
                bad.append(f"{seq['name']} step {k}: request {request[0].hex()}")
        elif op == "answer":
            try:
                out, out_trailer = tx.answer(st["can_id"], payload, trailer, st["resync_id"])
                got = {"status": "OK", "out": out.hex(), "out_trailer": out_trailer.hex()}
            except SecocError as e:
                got = {"status": e.status.name, "out": "", "out_trailer": ""}
            got["last"] = tx.last
            want.pop("trailer")
        elif op == "resync":
            got = {"status": rx.resync(st["can_id"], payload, trailer).name, "highest": rx.highest}
            want.pop("trailer")
        elif op == "tx_restart":
            tx.last = st["last"]
            got = {"last": tx.last}
        else:
            bad.append(f"{seq['name']} step {k}: unknown op {op}")
        if got != want:
            bad.append(f"{seq['name']} step {k} ({op}): {got} != {want}")
    return bad


@pytest.mark.parametrize("seq", SECOC["sequences"], ids=lambda s: s["name"])
def test_sequences(seq: dict[str, Any]) -> None:
    assert _run(seq) == []


def test_sequences_cover_every_verdict_and_operation() -> None:
    statuses = {st["status"] for seq in SECOC["sequences"] for st in seq["steps"] if "status" in st}
    assert statuses == {s.name for s in Status} - {"BAD_LENGTH"}  # BAD_LENGTH: the C and Python unit checks
    ops = {st["op"] for seq in SECOC["sequences"] for st in seq["steps"]}
    assert ops == {"protect", "verify", "challenge", "answer", "resync", "tx_restart"}
    names = {seq["name"] for seq in SECOC["sequences"]}
    for required in ("replay_refused", "bad_mac_does_not_desync", "wrap_of_truncated_value", "resync_rules"):
        assert required in names


def test_a_changed_verdict_is_caught() -> None:
    """The replay is only worth something if a wrong expectation fails it."""
    seq = json.loads(json.dumps(SECOC["sequences"][1]))
    step = next(st for st in seq["steps"] if st["op"] == "verify" and st["status"] == "STALE")
    step["status"] = "OK"
    assert len(_run(seq)) == 1


def test_vectors_file_is_what_the_generator_writes() -> None:
    assert secoc_vectors.main(["--check"]) == 0


def test_bad_lengths_and_limits() -> None:
    tx, rx = Sender(KEY), Receiver(KEY, window=99)
    assert rx.window == secoc.WINDOW_MAX and Receiver(KEY, window=0).window == 1
    with pytest.raises(SecocError) as e:
        tx.protect(0x22, bytes(secoc.MAX_PAYLOAD + 1))
    assert e.value.status is Status.BAD_LENGTH and tx.last == 0
    assert rx.verify(0x22, b"", b"\x00\x00\x00") is Status.BAD_LENGTH
    assert rx.verify(0x22, bytes(61), bytes(4)) is Status.BAD_LENGTH
    assert rx.resync(0x7F1, bytes(7), bytes(4)) is Status.BAD_LENGTH
    with pytest.raises(SecocError) as e:
        tx.answer(0x7F0, bytes(7), bytes(4), 0x7F1)
    assert e.value.status is Status.BAD_LENGTH
    with pytest.raises(ValueError, match="16 bytes"):
        Sender(bytes(8))
    with pytest.raises(ValueError, match="16 bytes"):
        Receiver(bytes(17))


def test_another_key_cannot_resync_or_send() -> None:
    rx, intruder = Receiver(KEY), Sender(bytes(16))
    request = rx.challenge(5, 0x7F0)
    with pytest.raises(SecocError) as e:
        intruder.answer(0x7F0, *request, 0x7F1)
    assert e.value.status is Status.BAD_MAC
    resync = Sender(KEY).answer(0x7F0, *request, 0x7F1)
    assert rx.resync(0x7F1, *resync) is Status.OK
    intruder.last = rx.highest
    assert rx.verify(0x22, b"x", intruder.protect(0x22, b"x")) is Status.BAD_MAC


def _c_defines() -> dict[str, int]:
    text = HEADER.read_text()
    return {m[1]: int(m[2], 0) for m in re.finditer(r"#define (FJ_SECOC_\w+)\s+(0x[0-9A-Fa-f]+|\d+)U", text)}


def test_constants_and_statuses_match_the_c_header() -> None:
    d = _c_defines()
    assert d["FJ_SECOC_FV_BITS"] == secoc.FV_BITS and d["FJ_SECOC_MAC_BITS"] == secoc.MAC_BITS
    assert d["FJ_SECOC_TRAILER_BYTES"] == secoc.TRAILER_BYTES and d["FJ_SECOC_MAX_PAYLOAD"] == secoc.MAX_PAYLOAD
    assert d["FJ_SECOC_RESYNC_BYTES"] == secoc.RESYNC_BYTES and d["FJ_SECOC_WINDOW_MAX"] == secoc.WINDOW_MAX
    c_status = {m[1]: int(m[2]) for m in re.finditer(r"FJ_SECOC_(\w+) = (\d+)", HEADER.read_text())}
    assert c_status == {s.name: int(s) for s in Status}


# ---------------------------------------------------------------------- C against Python, at random


_Key, _Tx, _Rx = core.SipKey, core.SecocTx, core.SecocRx  # fj_siphash_key_t, fj_secoc_tx_t, fj_secoc_rx_t


def _c() -> ctypes.CDLL:
    """The C core's library (firmware/ports/python links fj_protocol into it) with fj_secoc declared."""
    so = core.lib()
    u8p, u16, u32, size = ctypes.c_char_p, ctypes.c_uint16, ctypes.c_uint32, ctypes.c_size_t
    so.fj_siphash24.restype, so.fj_siphash24.argtypes = ctypes.c_uint64, [ctypes.POINTER(_Key), u8p, size]
    so.fj_siphash_key_init.restype, so.fj_siphash_key_init.argtypes = None, [ctypes.POINTER(_Key), u8p]
    so.fj_secoc_tx_init.restype, so.fj_secoc_tx_init.argtypes = None, [ctypes.POINTER(_Tx), u8p, u32]
    so.fj_secoc_rx_init.restype, so.fj_secoc_rx_init.argtypes = None, [ctypes.POINTER(_Rx), u8p, ctypes.c_uint8]
    buf = ctypes.c_char * 4
    so.fj_secoc_protect.restype = ctypes.c_int
    so.fj_secoc_protect.argtypes = [ctypes.POINTER(_Tx), u16, u8p, size, buf]
    so.fj_secoc_verify.restype = ctypes.c_int
    so.fj_secoc_verify.argtypes = [ctypes.POINTER(_Rx), u16, u8p, size, u8p]
    return so


def test_c_and_python_siphash_agree_on_random_messages() -> None:
    so, rng = _c(), random.Random(14)
    for _ in range(500):
        key, msg = rng.randbytes(16), rng.randbytes(rng.randrange(0, 100))
        k = _Key()
        so.fj_siphash_key_init(ctypes.byref(k), key)
        assert so.fj_siphash24(ctypes.byref(k), msg, len(msg)) == secoc.siphash24(key, msg)


def test_c_and_python_agree_on_random_traffic() -> None:
    """One sender, one receiver each side; frames lost, repeated, replayed, tampered or forged at random."""
    so, rng = _c(), random.Random(17)
    assert ctypes.sizeof(_Rx) == 32  # the layout of fj_secoc_rx_t on 32- and 64-bit targets alike
    seen: set[Status] = set()
    for run in range(20):
        key, window, last = rng.randbytes(16), rng.randrange(1, 17), rng.choice([0, 100, 0xFFFFFFE0])
        ctx, crx = _Tx(), _Rx()
        so.fj_secoc_tx_init(ctypes.byref(ctx), key, last)
        so.fj_secoc_rx_init(ctypes.byref(crx), key, window)
        ptx, prx = Sender(key, last), Receiver(key, window)
        crx.synced, crx.highest = True, last  # as after a resync (the vectors test the exchange)
        prx.synced, prx.highest = True, last
        sent: list[tuple[int, bytes, bytes]] = []
        for k in range(300):
            can_id, payload = rng.choice([0x021, 0x022, 0x023, 0x7FF]), rng.randbytes(rng.randrange(0, 13))
            trailer = ctypes.create_string_buffer(4)
            cst = so.fj_secoc_protect(ctypes.byref(ctx), can_id, payload, len(payload), trailer)
            try:
                pt = ptx.protect(can_id, payload)
                pst = Status.OK
            except SecocError as e:
                pt, pst = b"", e.status
            assert cst == pst and ctx.last == ptx.last, (run, k)
            seen.add(pst)
            if pst is Status.OK:
                assert trailer.raw == pt
                sent.append((can_id, payload, pt))
            fate = rng.random()
            if not sent or fate < 0.15:
                continue  # lost
            frame = sent[-1] if fate < 0.8 else rng.choice(sent)  # delivered, or an older one replayed
            if fate > 0.95:  # tampered or forged
                frame = (frame[0], frame[1], bytes([frame[2][0] ^ (1 << rng.randrange(8))]) + frame[2][1:])
            c_status = so.fj_secoc_verify(ctypes.byref(crx), frame[0], frame[1], len(frame[1]), frame[2])
            assert c_status == prx.verify(*frame) and crx.highest == prx.highest, (run, k)
            seen.add(Status(c_status))
    assert seen == {Status.OK, Status.STALE, Status.BAD_MAC, Status.EXHAUSTED}
