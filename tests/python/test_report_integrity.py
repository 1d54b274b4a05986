"""``flexjoint report`` checks the log it scores (issue 14): a log cut mid-event, corrupt headers
(a bad sync word, a length beyond the file, event numbers out of sequence), payloads that do not
decode as our types, implausible and missing ticks are counted in ``log_integrity`` with the offset
of the first finding, the verdict says so, and the exit status is 1 (2 for a log it cannot read);
an intact log of a complete run exits 0."""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from flexjoint import cli
from flexjoint.lcm import log as lcm_log
from flexjoint.lcm import types as lcm_types
from flexjoint.runs import report

SHORT = ["--set", "scenario.duration_s=1", "--set", "scenario.window_start_s=0.2", "--set", "scenario.window_end_s=1"]
PERIODS = 1000
HEADER = struct.Struct(">Iqqii")  # sync, event number, utime, channel length, data length


@pytest.fixture(scope="module")
def intact(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """A sim run's log with one event per tick (as lcm-logger records ``hil --lcm-bundle 1``; run.lcm
    bundles 10 periods an event), so that each case below damages one tick."""
    out = tmp_path_factory.mktemp("run") / "run"
    assert cli.main(["sim", "lab", "--no-progress", "--out", str(out), *SHORT]) == 0
    with np.load(out / "timeseries.npz") as npz:
        series = {k: npz[k] for k in npz.files}
    lcm_log.write_log(out / "ticks.lcm", "lab", (out / "scenario.toml").read_text(), series, bundle_ticks=1)
    return (out / "ticks.lcm").read_bytes()


def _events(raw: bytes, tmp_path: Path) -> list[lcm_log.LoggedEvent]:
    (tmp_path / "in.lcm").write_bytes(raw)
    events, found = lcm_log.scan(tmp_path / "in.lcm")
    assert not found.damaged
    return events


def _pack(events: list[tuple[int, str, bytes]]) -> bytes:
    """An event log of (utime, channel, data), numbered from 0."""
    return b"".join(
        HEADER.pack(lcm_log.LOG_SYNC, n, utime, len(ch), len(data)) + ch.encode() + data
        for n, (utime, ch, data) in enumerate(events)
    )


def _report(tmp_path: Path, raw: bytes, capsys: pytest.CaptureFixture[str], out: bool = False) -> tuple[int, dict[str, Any], str]:
    """``flexjoint report`` on ``raw``: its exit status, its summary and what it said (summary.json with
    ``out``: the command writes its folder and figures; else the summary of ``report.from_log``)."""
    (tmp_path / "damaged.lcm").write_bytes(raw)
    if not out:
        status = cli.main(["report", str(tmp_path / "damaged.lcm")])
        screen = capsys.readouterr()
        summary = dict(report.from_log(tmp_path / "damaged.lcm")) if status != 2 else {}
        return status, summary, screen.out if status != 2 else screen.err
    status = cli.main(["report", str(tmp_path / "damaged.lcm"), "--out", str(tmp_path / "report")])
    screen = capsys.readouterr()
    return status, json.loads((tmp_path / "report" / "summary.json").read_text()), screen.out


def _tick_offset(events: list[lcm_log.LoggedEvent], k: int) -> int:
    """The file offset of step k's tick event."""
    return [e.offset for e in events if e.channel == lcm_types.CH_TICK][k]


def test_an_intact_log_of_a_complete_run_exits_0(tmp_path: Path, intact: bytes, capsys: pytest.CaptureFixture[str]) -> None:
    status, s, screen = _report(tmp_path, intact, capsys, out=True)
    integrity = s["log_integrity"]
    assert status == 0 and s["completed"] is True and str(s["verdict"]).startswith("tracks")
    assert integrity == {**integrity, "damaged": False, "truncated_at": None, "corrupt_headers": 0, "missing_ticks": 0}
    assert integrity["ticks"] == integrity["ticks_expected"] == PERIODS and integrity["first_problem"] is None
    assert f"log integrity: intact: {PERIODS + 1} events, {PERIODS} ticks, none missing" in screen


def test_a_log_cut_mid_event_is_truncated_and_not_scored(
    tmp_path: Path, intact: bytes, capsys: pytest.CaptureFixture[str]
) -> None:
    last = _tick_offset(_events(intact, tmp_path), PERIODS - 1)
    status, s, screen = _report(tmp_path, intact[: last + 100], capsys, out=True)
    integrity = s["log_integrity"]
    assert status == 1
    assert integrity["damaged"] is True and integrity["truncated_at"] == integrity["first_offset"] == last
    assert integrity["missing_ticks"] == 1 and integrity["ticks"] == PERIODS - 1
    assert s["completed"] is False and str(s["verdict"]).startswith(f"not scored: the log is damaged at byte {last}")
    assert "DAMAGED: truncated at byte" in screen


def test_a_log_missing_its_last_tick_counts_it_and_exits_1(
    tmp_path: Path, intact: bytes, capsys: pytest.CaptureFixture[str]
) -> None:
    """Cut at an event boundary: intact bytes, but the run it records is one period short (the case that
    used to report "RMS nan" with "missing ticks 0" and exit 0)."""
    last = _tick_offset(_events(intact, tmp_path), PERIODS - 1)
    status, s, _ = _report(tmp_path, intact[:last], capsys)
    integrity = s["log_integrity"]
    assert status == 1 and s["missing_ticks"] == integrity["missing_ticks"] == 1
    assert integrity["damaged"] is False and s["completed"] is False
    assert str(s["verdict"]).startswith("not scored: stopped early at 0.999 s of 1 s")


def test_a_tick_missing_inside_the_log_is_named_in_the_verdict(
    tmp_path: Path, intact: bytes, capsys: pytest.CaptureFixture[str]
) -> None:
    events = _events(intact, tmp_path)
    kept = [(e.utime, e.channel, e.data) for e in events if e.offset != _tick_offset(events, 500)]
    status, s, _ = _report(tmp_path, _pack(kept), capsys)
    assert status == 1 and s["missing_ticks"] == 1 and s["log_integrity"]["damaged"] is False
    assert str(s["verdict"]).startswith("not scored: 1 ticks missing from the log")


def test_a_bad_sync_word_is_skipped_to_the_next_event(tmp_path: Path, intact: bytes, capsys: pytest.CaptureFixture[str]) -> None:
    at = _tick_offset(_events(intact, tmp_path), 10)
    raw = bytearray(intact)
    raw[at + 3] ^= 0xFF
    status, s, _ = _report(tmp_path, bytes(raw), capsys)
    integrity = s["log_integrity"]
    assert status == 1 and integrity["corrupt_headers"] == 1 and integrity["first_offset"] == at
    assert integrity["first_problem"] == "bad sync word 0xEDA1DAFE"
    assert integrity["skipped_bytes"] == _tick_offset(_events(intact, tmp_path), 11) - at  # one event lost, no more
    assert integrity["missing_ticks"] == 1 and integrity["ticks"] == PERIODS - 1


def test_a_length_beyond_the_file_is_a_corrupt_header_not_the_end(
    tmp_path: Path, intact: bytes, capsys: pytest.CaptureFixture[str]
) -> None:
    at = _tick_offset(_events(intact, tmp_path), 20)
    raw = bytearray(intact)
    raw[at + 24 : at + 28] = struct.pack(">i", 1 << 30)
    status, s, _ = _report(tmp_path, bytes(raw), capsys)
    integrity = s["log_integrity"]
    assert status == 1 and integrity["truncated_at"] is None and integrity["corrupt_headers"] == 1
    assert integrity["first_offset"] == at and "a length beyond the file" in str(integrity["first_problem"])
    assert integrity["ticks"] == PERIODS - 1  # the ticks after it are read


def test_an_event_number_out_of_sequence_is_a_corrupt_header(
    tmp_path: Path, intact: bytes, capsys: pytest.CaptureFixture[str]
) -> None:
    at = _tick_offset(_events(intact, tmp_path), 30)
    raw = bytearray(intact)
    raw[at + 4] ^= 0x01  # the event number's top byte
    status, s, _ = _report(tmp_path, bytes(raw), capsys)
    integrity = s["log_integrity"]
    assert status == 1 and integrity["corrupt_headers"] == 1 and integrity["first_offset"] == at
    assert str(integrity["first_problem"]).startswith("event number ")
    assert s["completed"] is True and str(s["verdict"]).startswith("tracks") and "the log is damaged at byte" in str(s["verdict"])


@pytest.mark.parametrize(
    ("where", "value", "counted", "what"),  # where: a byte offset in tick_t's encoding (fingerprint, utime, step, t, ...)
    [
        (0, None, "undecodable_events", "does not decode"),  # a bit of the type's fingerprint
        (24, struct.pack(">d", 0.0123), "implausible_ticks", "not step / 1000 Hz"),  # t (x_true[1] at 96, u_applied at 144)
        (96, struct.pack(">d", float("nan")), "implausible_ticks", "not finite that are finite in most periods"),
        (144, struct.pack(">d", 3e5), "implausible_ticks", "beyond the 12 V supply"),  # u_applied
    ],
)
def test_a_corrupt_tick_payload_is_found_and_that_tick_dropped(
    tmp_path: Path,
    intact: bytes,
    capsys: pytest.CaptureFixture[str],
    where: int,
    value: bytes | None,
    counted: str,
    what: str,
) -> None:
    at = _tick_offset(_events(intact, tmp_path), 700)
    data = at + HEADER.size + len(lcm_types.CH_TICK) + where
    raw = bytearray(intact)
    raw[data : data + len(value or b"-")] = value if value is not None else bytes([raw[data] ^ 0x10])
    status, s, _ = _report(tmp_path, bytes(raw), capsys)
    integrity = s["log_integrity"]
    assert status == 1 and integrity[counted] == 1 and integrity["first_offset"] == at, integrity
    assert what in str(integrity["first_problem"])
    assert integrity["missing_ticks"] == 1 and s["completed"] is False  # scored from plausible ticks only


def test_events_on_other_channels_are_counted_not_damage(
    tmp_path: Path, intact: bytes, capsys: pytest.CaptureFixture[str]
) -> None:
    events = [(e.utime, e.channel, e.data) for e in _events(intact, tmp_path)]
    status, s, _ = _report(tmp_path, _pack([*events[:5], (events[4][0], "OTHER_APP", b"\x01\x02"), *events[5:]]), capsys)
    assert status == 0 and s["log_integrity"]["foreign_events"] == 1 and s["log_integrity"]["damaged"] is False


@pytest.mark.parametrize(
    ("cut", "said"),
    [
        (lambda raw: b"", "no event in its 0 bytes"),
        (lambda raw: raw[:10], "no event in its 10 bytes"),
        (lambda raw: bytes([raw[0] ^ 0xFF]) + raw[1:2000], "no event in its 2000 bytes"),
    ],
)
def test_a_log_without_a_readable_scenario_is_unreadable(
    tmp_path: Path, intact: bytes, capsys: pytest.CaptureFixture[str], cut: object, said: str
) -> None:
    assert callable(cut)
    status, _, err = _report(tmp_path, cut(intact), capsys)
    assert status == 2 and said in err and err.count("\n") == 1 and "Traceback" not in err


def test_a_corrupt_scenario_event_is_unreadable_and_says_where(
    tmp_path: Path, intact: bytes, capsys: pytest.CaptureFixture[str]
) -> None:
    raw = bytearray(intact)
    raw[0] ^= 0xFF  # the scenario's sync word: the ticks after it are still found
    status, _, err = _report(tmp_path, bytes(raw), capsys)
    assert status == 2 and "no readable FJ_SCENARIO message" in err and "first at byte 0: bad sync word" in err


def test_from_log_scores_the_plausible_ticks(tmp_path: Path, intact: bytes) -> None:
    last = _tick_offset(_events(intact, tmp_path), PERIODS - 1)
    (tmp_path / "cut.lcm").write_bytes(intact[: last + 5])
    s = report.from_log(tmp_path / "cut.lcm")
    assert s["simulated_s"] == 0.999 and report.exit_status(s) == 1
