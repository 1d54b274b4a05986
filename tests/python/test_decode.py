"""``flexjoint decode`` (issue 15, item 2): a CAN log through the DBC and the protocol's checks. The
logs are the frames of a real exchange (the emulator and the C drive over SimBus), then damaged:
one flipped byte (a bad CRC) and frames cut out (an alive-counter jump)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import can
import pytest

from flexjoint import cli, core
from flexjoint.can import logdecode
from flexjoint.can import protocol as proto
from flexjoint.can.simbus import SimBus
from flexjoint.runs import emulator as em
from flexjoint.runs import scenario

SENSOR_ID = f"{proto.can_id(1, proto.Cmd.SENSOR):03X}#"
KEY = bytes(range(16))  # the keyed exchange's


def lockstep_log(key: bytes | None = None) -> list[str]:
    """candump -L lines of a lockstep run of 50 periods over SimBus: (with a key, the resync of both
    directions, then) configuration, enable, Sensor/Sync/VoltageCmd (with a key: CAN FD, 12 bytes)."""
    sc = scenario.load("lab", ["scenario.duration_s=0.05", "scenario.window_start_s=0", "scenario.window_end_s=0.05"])
    bus = SimBus(core.Config(), key=key)
    try:
        e = em.Emulator(sc, bus, iface="vcan0", lockstep=True, command_timeout_s=0.05, key=key)
        e.establish(5.0)  # nothing to set up without a key
        e.configure()
        e.enable()
        e.run(progress=False)
    finally:
        bus.shutdown()
    return e.log.lines


@pytest.fixture(scope="module")
def exchange() -> list[str]:
    return lockstep_log()


def damaged(lines: list[str]) -> tuple[list[str], int, int]:
    """The log with byte 3 of the 10th Sensor frame flipped and the 20th to 25th Sensor frames cut
    out; the (1-based) lines of the flipped frame and of the Sensor frame after the cut."""
    sensors = [i for i, line in enumerate(lines) if SENSOR_ID in line]
    out = list(lines)
    head, data = out[sensors[9]].split("#")
    out[sensors[9]] = f"{head}#{data[:6]}{int(data[6:8], 16) ^ 0xFF:02X}{data[8:]}"
    cut = set(sensors[19:25])
    flipped_at = sensors[9] + 1
    jump_at = sensors[25] + 1 - len(cut)
    return [line for i, line in enumerate(out) if i not in cut], flipped_at, jump_at


def decode(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, list[str], str]:
    status = cli.main(["decode", *argv])
    out, err = capsys.readouterr()
    return status, out.splitlines(), err


def test_an_undamaged_exchange_decodes_clean(exchange: list[str], tmp_path: Path, capsys) -> None:
    log = tmp_path / "run.log"
    log.write_text("\n".join(exchange) + "\n")
    status, lines, err = decode(capsys, str(log))
    assert status == 0 and err == ""
    assert len(lines) == len(exchange) + 1
    counts = lines[-1]
    assert counts.startswith(f"frames {len(exchange)}: INITIAL ") and "WRONG" not in counts and "rejected: none" in counts
    assert "VoltageCmd 1" in lines[-2] and " OK " in lines[-2] and "voltage=" in lines[-2]


def test_a_flipped_byte_and_a_counter_jump_are_flagged_in_text_and_json(exchange: list[str], tmp_path: Path, capsys) -> None:
    lines, flipped_at, jump_at = damaged(exchange)
    log = tmp_path / "damaged.log"
    log.write_text("\n".join(lines) + "\n")

    status, text, err = decode(capsys, str(log))
    assert status == 0 and err == ""
    bad = [line for line in text[:-1] if line.split()[5] not in ("OK", "INITIAL", "OK_SOME_LOST")]
    assert len(bad) == 2, bad
    after = next(line for line in text if int(line.split()[0]) > flipped_at and "Sensor 1" in line)
    assert "OK_SOME_LOST" in after  # the next Sensor frame: one lost, by the alive counter
    assert bad[0].split()[0] == str(flipped_at) and "Sensor 1" in bad[0] and "WRONG_CRC      rejected" in bad[0]
    assert bad[1].split()[0] == str(jump_at) and "Sensor 1" in bad[1] and "WRONG_SEQUENCE rejected" in bad[1]
    assert text[-1].endswith("WRONG_CRC 1, WRONG_SEQUENCE 1; rejected: E2E 2; corrupt lines 0"), text[-1]

    status, rows, err = decode(capsys, "--json", str(log))
    assert status == 0 and err == ""
    frames = [json.loads(r) for r in rows[:-1]]
    assert len(frames) == len(lines)
    by_line = {f["line"]: f for f in frames}
    crc, jump = by_line[flipped_at], by_line[jump_at]
    assert crc["message"] == "Sensor" and crc["e2e"] == "WRONG_CRC" and crc["result"] == "E2E"
    assert jump["e2e"] == "WRONG_SEQUENCE" and jump["result"] == "E2E"
    before = max((f for f in frames if f["message"] == "Sensor" and f["line"] < jump_at), key=lambda f: f["line"])
    assert (jump["signals"]["e2e_counter"] - before["signals"]["e2e_counter"]) % 16 == 7  # 6 cut out
    summary = json.loads(rows[-1])["summary"]
    assert summary["e2e"]["WRONG_CRC"] == 1 and summary["e2e"]["WRONG_SEQUENCE"] == 1 and summary["rejected"] == {"E2E": 2}
    assert summary["frames"] == len(lines) and summary["corrupt_lines"] == 0

    status, only, _ = decode(capsys, "--rejected", str(log))
    assert only[:-1] == bad and only[-1] == text[-1]


def test_stdin_asc_and_blf_give_the_same_verdicts(exchange: list[str], tmp_path: Path, capsys, monkeypatch) -> None:
    lines, _, _ = damaged(exchange)
    text = "\n".join(lines) + "\n"
    (tmp_path / "d.log").write_text(text)
    _, reference, _ = decode(capsys, "--json", str(tmp_path / "d.log"))
    verdicts = [(f["can_id"], f["data"], f["e2e"], f["result"]) for f in map(json.loads, reference[:-1])]

    monkeypatch.setattr("sys.stdin", io.StringIO(text))  # candump -L vcan0 | flexjoint decode -
    _, piped, _ = decode(capsys, "--json", "-")
    assert piped == reference

    messages = list(can.io.CanutilsLogReader(io.StringIO(text)))
    for suffix, writer in ((".asc", can.ASCWriter), (".blf", can.BLFWriter)):
        path = tmp_path / f"d{suffix}"
        with writer(path) as w:
            for msg in messages:
                w.on_message_received(msg)
        status, rows, err = decode(capsys, "--json", str(path))
        assert status == 0 and err == "", err
        got = [(f["can_id"], f["data"], f["e2e"], f["result"]) for f in map(json.loads, rows[:-1])]
        assert got == verdicts, suffix


def test_unknown_ids_are_shown_not_errors_and_a_corrupt_line_is_named(exchange: list[str], tmp_path: Path, capsys) -> None:
    log = tmp_path / "mixed.log"
    log.write_text(
        "\n".join(
            [
                exchange[0],
                "(0000000001.000000) vcan0 7FF#0102",  # node 63, command 31: none of ours
                "(0000000001.000100) vcan0 1ABCDEF0#00",  # extended
                "(0000000001.000200) vcan0 this-is-no-frame",
                "",
                "(0000000001.000300) vcan0 021#R",  # a remote frame on StateRequest's ID
                exchange[1],
            ]
        )
        + "\n"
    )
    status, lines, err = decode(capsys, str(log))
    assert status == 2  # the log is not all frames; everything else was read
    assert err.count("\n") == 1 and f"{log} line 4: not a candump -L frame" in err and "Traceback" not in err
    assert [line.split()[0] for line in lines[:-1]] == ["1", "2", "3", "6", "7"]
    assert lines[1].split()[3:5] == ["-", "UNKNOWN"] and lines[1].endswith("0102")
    assert "1ABCDEF0  -" in lines[2] and "UNKNOWN" in lines[2] and "(remote/error)" in lines[3]
    assert lines[-1].endswith("; rejected: none; corrupt lines 1") and "UNKNOWN 3" in lines[-1]


def test_a_damaged_binary_log_stops_cleanly_with_where(exchange: list[str], tmp_path: Path, capsys) -> None:
    path = tmp_path / "d.blf"
    with can.BLFWriter(path) as w:
        for msg in can.io.CanutilsLogReader(io.StringIO("\n".join(exchange))):
            w.on_message_received(msg)
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2] + b"\x00LOBJ" + b"\xff" * 64)
    status, lines, err = decode(capsys, str(path))
    assert status == 2 and err.count("\n") == 1 and "Traceback" not in err and " frame " in err, err
    assert lines[-1].endswith("corrupt lines 1")


def test_the_decoder_keeps_e2e_state_per_node_and_message() -> None:
    """Two nodes and two messages interleaved: each ID's counter is its own (as on the drive)."""
    decoder = logdecode.Decoder()
    senders = {node: proto.Sender(node) for node in (1, 2)}
    statuses = []
    for k in range(4):
        for node, cmd in ((1, proto.Cmd.SYNC), (2, proto.Cmd.SYNC), (1, proto.Cmd.STATE_REQUEST)):
            signals = {"time_us": k, "step": k} if cmd == proto.Cmd.SYNC else {"request": 0, "seq": k}
            can_id, data = senders[node].encode(cmd, signals)
            statuses.append(decoder.decode(logdecode.LoggedFrame(k, 0.0, can_id, data)).status)
    assert statuses == ["INITIAL"] * 3 + ["OK"] * 9


@pytest.fixture(scope="module")
def secured_exchange() -> list[str]:
    return lockstep_log(KEY)


def test_with_the_key_every_secured_frame_verifies_and_a_forgery_or_replay_is_named(
    secured_exchange: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    key = tmp_path / "drive.key"
    key.write_bytes(KEY)
    key.chmod(0o600)
    log = tmp_path / "run.log"
    log.write_text("\n".join(secured_exchange) + "\n")
    status, lines, _ = decode(capsys, str(log), "--key", str(key), "--json")
    assert status == 0
    frames = [json.loads(line) for line in lines[:-1]]
    auth = json.loads(lines[-1])["summary"]["auth"]
    secured = [f for f in frames if len(f["data"]) == 2 * proto.FD_LENGTH]
    assert len(secured) > 100 and {f["auth"] for f in secured} == {"OK"}  # every MAC and freshness right
    assert auth == {"OK": len(secured), **({"NOT_CHECKED": len(frames) - len(secured)} if len(frames) > len(secured) else {})}
    # without the key: the same frames, their authentication not checked
    status, lines, _ = decode(capsys, str(log), "--json")
    assert status == 0 and {json.loads(line)["auth"] for line in lines[:-1]} == {"NOT_CHECKED"}
    assert "auth" not in json.loads(lines[-1])["summary"]
    # a flipped MAC bit, and a Sensor frame replayed right after itself
    sensors = [i for i, line in enumerate(secured_exchange) if SENSOR_ID in line]
    tampered = list(secured_exchange)
    body, direction = tampered[sensors[10]].rsplit(" ", 1)  # "(t) vcan0 ID##FDATA", "T" or "R"
    tampered[sensors[10]] = f"{body[:-2]}{int(body[-2:], 16) ^ 0x01:02X} {direction}"  # the MAC's last bit
    tampered.insert(sensors[20] + 1, secured_exchange[sensors[20]])
    log.write_text("\n".join(tampered) + "\n")
    status, lines, _ = decode(capsys, str(log), "--key", str(key), "--json")
    frames = [json.loads(line) for line in lines[:-1]]
    assert frames[sensors[10]]["auth"] == "BAD_MAC"
    assert frames[sensors[20]]["auth"] == "OK" and frames[sensors[20] + 1]["auth"] == "STALE"
    assert json.loads(lines[-1])["summary"]["auth"].get("BAD_MAC") == 1
    text = decode(capsys, str(log), "--key", str(key))[1]
    assert " auth BAD_MAC " in text[sensors[10]] and text[-1].count("auth: ") == 1


def test_a_bad_key_file_is_one_line_and_exit_2(exchange: list[str], tmp_path: Path, capsys) -> None:
    log = tmp_path / "run.log"
    log.write_text("\n".join(exchange) + "\n")
    key = tmp_path / "open.key"
    key.write_bytes(KEY)
    key.chmod(0o644)
    status, lines, err = decode(capsys, str(log), "--key", str(key))
    assert status == 2 and lines == [] and len(err.strip().splitlines()) == 1 and "readable or writable" in err
