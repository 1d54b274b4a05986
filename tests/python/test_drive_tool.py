"""``flexjoint drive`` (issue 15, item 1): the host tool, over the in-process SimBus (the firmware's
drive, as flashed: ``--interface sim``; one channel is one drive for the test's process) and against
the real ``fj-drive`` over vcan in the UML guest (``drive_checks.py``)."""

from __future__ import annotations

import itertools
import time
from pathlib import Path

import can
import numpy as np
import pytest

from flexjoint import cli, core
from flexjoint.can import protocol as proto
from flexjoint.commands import drive as drive_cmd
from guest import check_in_guest

_channels = itertools.count()


@pytest.fixture
def sim(capsys: pytest.CaptureFixture[str]):
    """``tool(*argv)`` -> (exit status, stdout, stderr) of ``flexjoint drive --interface sim --can CH ...``
    against one fresh in-process drive, and that drive's SimBus."""
    channel = f"test-drive-{next(_channels)}"

    def tool(*argv: str) -> tuple[int, str, str]:
        capsys.readouterr()
        status = cli.main(["drive", "--interface", "sim", "--can", channel, *argv])
        out, err = capsys.readouterr()
        return status, out, err

    yield tool, drive_cmd.sim_bus(channel)
    drive_cmd.SIM_BUSES.pop(channel).shutdown()


def ok(result: tuple[int, str, str]) -> str:
    status, out, err = result
    assert status == 0 and err == "", err
    return out


def refused(result: tuple[int, str, str], message: str) -> None:
    """Exit 2 and one line on stderr with ``message``, nothing on stdout."""
    status, out, err = result
    assert status == 2 and out == "" and err.startswith("flexjoint: error: ") and err.count("\n") == 1, (status, out, err)
    assert message in err, err


def test_state_requests_walk_the_drive_through_its_states(sim) -> None:
    tool, _ = sim
    assert "DISABLED, faults none, frames rejected 0, e2e errors 0, deadline misses 0" in ok(tool("status"))
    assert ": READY," in ok(tool("state", "ready"))
    assert ": ENABLED," in ok(tool("state", "enable"))
    assert ": ENABLED," in ok(tool("status"))
    assert ": DISABLED," in ok(tool("state", "disable"))
    assert ": ENABLED," in ok(tool("state", "enable"))  # from DISABLED: READY, then ENABLED
    assert ": ENABLED," in ok(tool("state", "reset"))  # no fault: a no-op, the state is reported
    # Every session starts its alive counters at 0 while the drive remembers the last session's: the
    # tool's first StateRequest of a session is a ping that aligns them (the drive counts that jump,
    # one E2E error a session at most), so each request above was taken at its first try.
    assert "frames rejected 7, e2e errors 7" in ok(tool("status"))  # the 8th session


def test_a_parameter_is_written_read_and_refused_while_enabled(sim) -> None:
    tool, _ = sim
    assert ok(tool("param", "get", "controller.c1")) == "controller.c1 = 100.0\n"  # the firmware's default
    assert ok(tool("param", "set", "controller.c1", "40.5")) == "controller.c1 = 40.5\n"
    assert ok(tool("param", "get", "controller.c1")) == "controller.c1 = 40.5\n"
    assert ok(tool("param", "set", "controller.discretisation", "tustin")) == 'controller.discretisation = "tustin"\n'
    assert ok(tool("param", "set", "controller.zeta", "0.1")) == "controller.zeta = 0.1\n"  # float32, shown shortest
    refused(tool("param", "set", "controller.zeta", "2"), "refused controller.zeta = 2 (parameter 13): OUT_OF_RANGE")
    refused(tool("param", "set", "drive.node", "5"), "refused drive.node = 5 (parameter 47): READ_ONLY")
    refused(tool("param", "set", "controller.c9", "1"), "controller.c9: not a parameter of the drive")
    refused(tool("param", "set", "controller.fls", "maybe"), "controller.fls = 'maybe': must be true or false")
    ok(tool("state", "enable"))
    refused(tool("param", "set", "controller.c1", "41"), "refused controller.c1 = 41 (parameter 1): REFUSED_STATE")
    assert ok(tool("param", "get", "controller.c1")) == "controller.c1 = 40.5\n"  # reads are always answered
    listed = ok(tool("param", "list")).splitlines()
    assert len(listed) == len(core.params()) and "  1  controller.c1 = 40.5  1/s" in listed


def test_a_configuration_is_dumped_and_restored_only_while_disabled(sim, tmp_path: Path, capsys) -> None:
    tool, _ = sim
    ok(tool("param", "set", "controller.c1", "42"))
    ok(tool("param", "set", "estimator.method", "observer"))
    dump = tmp_path / "drive.toml"
    every = len(core.params())
    assert f"{every} parameters written to" in ok(tool("config", "dump", str(dump)))
    text = dump.read_text()
    assert "[controller]\n" in text and "c1 = 42.0\n" in text and 'method = "observer"\n' in text
    refused(tool("config", "dump", str(dump)), "exists (give another name, or --force")
    assert dump.read_text() == text  # not replaced

    # Into a second drive, as flashed: it ends with the first one's configuration.
    channel = "test-drive-restore-target"
    try:
        assert cli.main(["drive", "--interface", "sim", "--can", channel, "config", "restore", str(dump)]) == 0
        assert f"{every - 1} parameters restored" in capsys.readouterr().out  # drive.node skipped: read-only over CAN
        again = tmp_path / "again.toml"
        assert cli.main(["drive", "--interface", "sim", "--can", channel, "config", "dump", str(again)]) == 0
        assert again.read_text().split("\n", 1)[1] == text.split("\n", 1)[1]  # all but the header naming the bus
    finally:
        drive_cmd.SIM_BUSES.pop(channel).shutdown()

    # Not while READY or ENABLED; a bad file is refused before the drive is asked anything.
    ok(tool("param", "set", "controller.c1", "43"))
    ok(tool("state", "ready"))
    refused(tool("config", "restore", str(dump)), "is READY: config restore writes only while DISABLED")
    ok(tool("state", "disable"))
    bad = tmp_path / "bad.toml"
    bad.write_text("[controller]\nc1 = 44.0\nzeta = 'wobbly'\n")
    refused(tool("config", "restore", str(bad)), "controller.zeta = 'wobbly': must be a number")
    bad.write_text("[controller]\nc1 = 44.0\n[plant]\nJ1 = 0.1\n")
    refused(tool("config", "restore", str(bad)), "plant.J1 is not a parameter of the drive")
    refused(tool("config", "restore", str(tmp_path / "missing.toml")), "missing.toml")
    assert ok(tool("param", "get", "controller.c1")) == "controller.c1 = 43.0\n"  # nothing was written
    assert f"{every - 1} parameters restored" in ok(tool("config", "restore", str(dump)))
    assert ok(tool("param", "get", "controller.c1")) == "controller.c1 = 42.0\n"


def _run_periods(bus, periods: int) -> dict[int, float]:
    """The plant's side for ``periods`` lockstep periods (a Sensor frame at rest and a Sync each);
    the drive's Telemetry y_ref by step."""
    plant = proto.Sender(1)
    receiver = proto.Receiver(1, max_delta=3)
    y_ref: dict[int, float] = {}
    for k in range(periods):
        for cmd, signals in (
            (proto.Cmd.SENSOR, {"current_code": 2048, "link_counts": 0, "motor_counts": 0}),
            (proto.Cmd.SYNC, {"time_us": k * 1000, "step": k}),
        ):
            arb, data = plant.encode(cmd, signals)
            bus.send(can.Message(arbitration_id=arb, data=data, is_extended_id=False))
        while (msg := bus.recv(0)) is not None:
            got = receiver.receive_message(msg)
            if got.frame is not None and got.frame.cmd == proto.Cmd.TELEMETRY and got.frame.signals["page"] == 1:
                y_ref[int(got.frame.signals["step"])] = float(got.frame.signals["y_ref"])
    return y_ref


def test_a_committed_reference_is_the_one_the_drive_runs(sim) -> None:
    tool, bus = sim
    out = ok(tool("reference", "sine", "--amplitude", "0.2", "--omega", "3", "--phase", "0", "--offset", "0.1", "--blend-s", "0"))
    assert "reference SINE committed: amplitude 0.2, omega 3, phase 0, offset 0.1, blend_s 0" in out
    assert ok(tool("param", "get", "reference.omega")) == "reference.omega = 3.0\n"
    ok(tool("param", "set", "drive.telemetry_divider", "1"))  # a page every period: Y_REF every 10th
    ok(tool("state", "enable"))
    refused(tool("reference", "constant", "--offset", "0.5"), "did not take the Reference (offset is 0.1")
    y_ref = _run_periods(bus, 400)
    steps = np.array(sorted(y_ref))
    assert len(steps) >= 35
    # The drive's own trajectory for that reference (core.drive_reference) from the first sample; a
    # Telemetry page's step is the count of periods run, so it carries y_r of the period before.
    config = core.Config({"reference.amplitude": 0.2, "reference.omega": 3.0, "reference.phase": 0.0, "reference.offset": 0.1})
    config.set("reference.blend_s", 0.0)
    expected = core.drive_reference(config, (0, 0, 2048), 400)
    assert [y_ref[k] for k in steps] == [float(np.float32(expected[k - 1])) for k in steps]
    assert ": ENABLED, faults none" in ok(tool("status"))


def test_send_fills_in_e2e_and_refuses_what_moves_a_motor(sim) -> None:
    tool, _ = sim
    out = ok(tool("send", "StateRequest", "request=READY", "seq=9"))
    assert out.splitlines()[-1].startswith("sent 021#") and "e2e_counter=1 request=2 seq=9" in out  # after the ping
    assert ": READY," in ok(tool("status"))  # the drive took it: CRC and counter right
    for argv, why in (
        (["StateRequest", "request=ENABLE", "seq=1"], "refused without --allow-motion (request=ENABLE"),
        (["VoltageCmd", "active=ON", "voltage=1", "step=0", "sensor_counter=0"], "a power stage applies it"),
        (["Sync", "time_us=0", "step=0"], "a lockstep drive runs a control period"),
        (["Sensor", "current_code=2048", "link_counts=0", "motor_counts=0"], "an ENABLED drive computes"),
    ):
        refused(tool("send", *argv), why)
    refused(tool("send", "Nonsense"), "no message 'Nonsense' in the DBC (messages: Sync, StateRequest")
    refused(tool("send", "StateRequest", "request=NONE"), "missing ['seq']")
    refused(tool("send", "StateRequest", "request=PLEASE", "seq=1"), "request='PLEASE' is not a number or one of NONE")
    refused(tool("send", "StateRequest", "request=NONE", "seq=1", "e2e_crc=3"), "no signal 'e2e_crc'")
    refused(tool("send", "StateRequest", "request=NONE", "seq=1", "--counter", "16"), "--counter must be 0..15")
    assert ": READY," in ok(tool("status"))
    ok(tool("send", "--allow-motion", "StateRequest", "request=ENABLE", "seq=3"))
    assert ": ENABLED," in ok(tool("status"))


def test_no_drive_answering_is_one_line_and_exit_2_in_bounded_time(capsys) -> None:
    for argv in (["status"], ["param", "get", "controller.c1"], ["state", "enable"]):
        t0 = time.monotonic()
        status = cli.main(["drive", "--interface", "virtual", "--can", "nobody-here", "--timeout", "0.3", *argv])
        took = time.monotonic() - t0
        out, err = capsys.readouterr()
        assert status == 2 and out == "" and err.count("\n") == 1 and "within 0.3 s" in err, err
        assert took < 1.0, took


@pytest.mark.vcan
def test_the_tool_against_fj_drive_over_vcan() -> None:
    """One ``flexjoint drive`` process per step against fj-drive as flashed (real time: a VoltageCmd
    every period, so each exchange reads past them), as a user types them."""
    r = check_in_guest("drive_checks.py", "tool_session")
    for key in ("status", "set", "get", "dump", "changed", "restore", "after_restore", "reference", "omega", "enable"):
        assert r[key]["status"] == 0 and r[key]["err"] == "", (key, r[key])
    for key in ("disable", "last_status"):
        assert r[key]["status"] == 0 and r[key]["err"] == "", (key, r[key])
    # (deadline misses: the drive's own, of its fallback deadline in a loaded guest; not the tool's)
    assert "DISABLED, faults none, frames rejected 0, e2e errors 0, deadline misses" in r["status"]["out"]
    assert r["set"]["out"] == r["get"]["out"] == "controller.c1 = 40.5"
    assert "c1 = 40.5\n" in r["dump_text"] and f"{len(core.params())} parameters written" in r["dump"]["out"]
    assert r["changed"]["out"] == "controller.c1 = 30.0" and r["after_restore"]["out"] == "controller.c1 = 40.5"
    assert "reference SINE committed: amplitude 0.2, omega 3," in r["reference"]["out"]
    assert r["omega"]["out"] == "reference.omega = 3.0"
    assert ": ENABLED, faults none," in r["enable"]["out"]
    refusal = r["restore_while_enabled"]
    assert (
        refusal["status"] == 2 and refusal["err"].count("\n") == 1 and "is ENABLED: config restore writes only" in refusal["err"]
    )
    # Each session's first frame of an ID aligns the alive counters: the drive counts that jump (at
    # most one E2E error per ID and session) and rejected nothing else.
    last = r["last_status"]["out"]
    assert ": DISABLED, faults none," in last, last
    rejected, e2e = (int(last.split(word)[1].split(",")[0]) for word in ("frames rejected ", "e2e errors "))
    assert rejected == e2e <= 2 * 13, last  # 13 sessions, StateRequest and ParamRequest
    silent = r["no_drive"]
    assert silent["status"] == 2 and silent["out"] == "" and silent["err"].count("\n") == 1, silent
    assert "no Heartbeat from drive node 1 answering NONE within 1 s" in silent["err"] and silent["took_s"] < 2.0
