"""The bus budget tool (flexjoint.can.busload): frame lengths, the frame set, the 50 % budget."""

from __future__ import annotations

import json
import random

import pytest

from flexjoint import cli
from flexjoint.can import busload as B
from flexjoint.can.protocol import Cmd, Codec, can_id


def test_worst_case_formula() -> None:
    assert B.frame_bits_worst(8) == 135  # 47 + 64 + floor(97 / 4)
    assert B.frame_bits_worst(0) == 55  # 47 + floor(33 / 4)
    assert B.frame_bits_worst(8, extended=True) == 160
    assert B.frame_bits_nominal(8) == 111
    assert [B.frame_bits_worst(n) for n in range(9)] == [47 + 8 * n + (34 + 8 * n - 1) // 4 for n in range(9)]
    with pytest.raises(ValueError):
        B.frame_bits_worst(9)


def test_exact_length_of_a_frame_of_zeros() -> None:
    # ID 0, DLC 0: SOF..DLC is 19 dominant bits and the CRC-15 of zeros is 0: 34 zeros get a
    # stuff bit after every 5 (6 in all), plus the 13-bit tail.
    assert B.can_crc15([0] * 19) == 0
    assert B.frame_bits_exact(0, b"") == 34 + 6 + 13


def test_crc15_against_a_bitwise_reference() -> None:
    rng = random.Random(5)
    for _ in range(200):
        bits = [rng.randrange(2) for _ in range(rng.randrange(1, 100))]
        # polynomial division of bits * x^15 by x^15 + x^14 + x^10 + x^8 + x^7 + x^4 + x^3 + 1
        reg = bits + [0] * 15
        for i in range(len(bits)):
            if reg[i]:
                for j, p in enumerate(format(0xC599, "016b")):
                    reg[i + j] ^= int(p)
        assert B.can_crc15(bits) == int("".join(map(str, reg[-15:])), 2)


def test_exact_lengths_are_within_the_bounds() -> None:
    rng = random.Random(1)
    for i in range(3000):
        n = rng.randrange(9)
        data = bytes(rng.choice([0x00, 0xFF, 0x0F, 0xF0, rng.randrange(256)]) for _ in range(n))
        ext = i % 5 == 0
        cid = rng.randrange(1 << 29) if ext else rng.randrange(0x800)
        bits = B.frame_bits_exact(cid, data, extended=ext)
        assert B.frame_bits_nominal(n, ext) <= bits <= B.frame_bits_worst(n, ext)


def test_flexjoint_frames_at_1khz_fit_half_of_1_mbit() -> None:
    rep = B.bus_load(B.frame_set(1000.0, telemetry=True), 1_000_000)
    assert rep.load <= 0.50
    assert rep.load == pytest.approx(0.459)  # 3400 frames/s x 135 bits
    assert {f.name for f in rep.frames} == {Codec().name(c) for c in Cmd}
    assert all(f.bits == 135 for f in rep.frames)
    by = {f.name: f for f in rep.frames}
    assert by["Sensor"].rate_hz == by["VoltageCmd"].rate_hz == by["Sync"].rate_hz == 1000.0
    assert by["Telemetry"].rate_hz == 250.0 and by["Heartbeat"].rate_hz == 10.0
    assert [f.can_id for f in rep.frames] == sorted(can_id(1, c) for c in Cmd)


def test_options_change_the_frame_set() -> None:
    base = B.bus_load(B.frame_set(1000.0)).bits_per_s
    no_tel = B.bus_load(B.frame_set(1000.0, telemetry=False)).bits_per_s
    assert base - no_tel == pytest.approx(250 * 135)
    no_sync = B.bus_load(B.frame_set(1000.0, sync=False)).bits_per_s
    assert base - no_sync == pytest.approx(1000 * 135)
    assert B.bus_load(B.frame_set(1000.0, nodes=2)).bits_per_s == pytest.approx(2 * base)
    every = B.bus_load(B.frame_set(1000.0, telemetry_divider=1))
    assert every.load > 0.5  # why the default divider is 4
    nominal = B.bus_load(B.frame_set(1000.0), stuffing="none")
    assert nominal.bits_per_s == pytest.approx(base * 111 / 135)
    with pytest.raises(ValueError):
        B.frame_set(1000.0, nodes=0)


def test_cli_prints_the_table_and_the_total(capsys: pytest.CaptureFixture[str]) -> None:
    """--insecure: the classic frames of a drive without a key, counted bit by bit here."""
    classic = ["busload", "--insecure"]
    assert cli.main([*classic, "--rate-hz", "1000", "--bitrate", "1000000", "--nodes", "1", "--telemetry", "--limit", "50"]) == 0
    out = capsys.readouterr().out
    assert "45.90%" in out and "limit 50 %: ok" in out
    for name in ("Sync", "Sensor", "VoltageCmd", "Heartbeat", "Telemetry", "total"):
        assert name in out
    assert cli.main([*classic, "--limit", "40"]) == 1
    capsys.readouterr()
    assert cli.main([*classic, "--no-telemetry", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["load_percent"] == pytest.approx(42.525)
    assert all(f["name"] != "Telemetry" for f in rep["frames"])
    assert cli.main(["busload", "--nodes", "0"]) == 2


def test_cli_default_is_the_authenticated_fd_frame_set_within_40_percent(capsys: pytest.CaptureFixture[str]) -> None:
    """Without --insecure: the frames with a key (the secured ones CAN FD with BRS at 5 Mbit/s data,
    Telemetry classic), issue 17's bar of 40 % of 1 Mbit/s at 1 kHz with telemetry."""
    from flexjoint.can import fdload

    assert cli.main(["busload", "--rate-hz", "1000", "--telemetry", "--limit", "40", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    frames = {f["name"]: f for f in rep["frames"]}
    assert frames["Sensor"]["length"] == 12 and frames["Sensor"]["secured"] and frames["Telemetry"]["length"] == 8
    secured_s = fdload.fd_frame_time_worst(12)  # each secured frame once per period or slower
    telemetry_s = B.frame_bits_worst(8) / 1e6
    by_hand = secured_s * (3 * 1000 + 10 * 4 + 10 + 100) + telemetry_s * 250  # Sync, Sensor, VoltageCmd; events; HB; aux
    assert rep["load"] == pytest.approx(by_hand) and rep["load_percent"] <= 40.0 and not rep["over_limit"]
    assert rep["data_bitrate"] == fdload.DATA_BITRATE
    assert cli.main(["busload", "--data-bitrate", "1000000", "--limit", "40"]) == 1  # without BRS: over
    assert "EXCEEDED" in capsys.readouterr().out
    assert cli.main(["busload", "--stuffing", "none"]) == 2  # the FD model is worst-case only
    assert "--stuffing none" in capsys.readouterr().err


def test_cli_help_explains_every_flag(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        cli.main(["busload", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for flag in (
        "--rate-hz",
        "--bitrate",
        "--nodes",
        "--telemetry",
        "--no-telemetry",
        "--telemetry-divider",
        "--sync",
        "--heartbeat-hz",
        "--aux-hz",
        "--event-hz",
        "--stuffing",
        "--limit",
        "--json",
        "--dbc",
        "--insecure",
        "--data-bitrate",
    ):
        assert flag in out
    sub = next(a for a in cli.build_parser()._actions if a.choices and "busload" in a.choices)
    for action in sub.choices["busload"]._actions:
        assert action.help, action.option_strings
