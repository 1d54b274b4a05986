"""Keys and the host's end of authentication: key files (fj-drive --key, ``auth.read_key``, the
commands' --key), the per-run key of ``flexjoint hil``, and ``can/auth.py``'s session over SimBus."""

from __future__ import annotations

import os
import stat
import subprocess
from pathlib import Path

import pytest

from flexjoint import cli, core
from flexjoint.can import auth, secoc
from flexjoint.can import protocol as proto
from flexjoint.can.client import DriveClient, DriveError
from flexjoint.can.link import link_for
from flexjoint.can.simbus import SimBus
from flexjoint.runs import hil
from flexjoint.runs.emulator import EmulatorError

KEY = bytes(range(16))


def key_file(folder: Path, data: bytes, mode: int = 0o600, name: str = "drive.key") -> Path:
    path = folder / name
    path.write_bytes(data)
    os.chmod(path, mode)
    return path


@pytest.mark.parametrize(
    ("data", "mode", "why"),
    [
        (KEY, 0o644, "readable or writable by others"),
        (KEY, 0o660, "readable or writable by others"),
        (KEY[:15], 0o600, "exactly 16 bytes"),
        (KEY + b"\n", 0o600, "exactly 16 bytes"),
    ],
)
def test_fj_drive_refuses_a_bad_key_file_in_one_line(tmp_path: Path, data: bytes, mode: int, why: str) -> None:
    path = key_file(tmp_path, data, mode)
    done = subprocess.run([str(hil.drive_binary()), "--key", str(path)], capture_output=True, text=True, timeout=30)
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1
    assert done.stderr.startswith(f"fj-drive: --key {path}: ") and why in done.stderr
    missing = subprocess.run([str(hil.drive_binary()), "--key", str(tmp_path / "none")], capture_output=True, text=True)
    assert missing.returncode == 2 and "No such file" in missing.stderr
    both = subprocess.run([str(hil.drive_binary()), "--insecure", "--key", str(path)], capture_output=True, text=True)
    assert both.returncode == 2 and "exclude each other" in both.stderr


def _fj_drive_with_key_pipe(data: bytes, *args: str) -> subprocess.CompletedProcess[str]:
    """fj-drive --key-fd N with ``data`` in a pipe (as ``flexjoint hil`` hands its key over)."""
    fd = hil.key_pipe(data)
    try:
        return subprocess.run(
            [str(hil.drive_binary()), "--key-fd", str(fd), *args], capture_output=True, text=True, timeout=30, pass_fds=(fd,)
        )
    finally:
        os.close(fd)


def test_fj_drive_takes_its_key_through_a_pipe_and_refuses_a_bad_one_in_one_line(tmp_path: Path) -> None:
    """``--key-fd``: the key without a file (``flexjoint hil`` leaves none behind, not even when
    killed). A good key gets fj-drive past its key to the CAN interface (a missing one here: exit 3)."""
    good = _fj_drive_with_key_pipe(KEY, "--can", "fj-no-such-if")
    assert good.returncode == 3 and "key" not in good.stderr
    for data in (KEY[:15], KEY + b"\n", b""):
        bad = _fj_drive_with_key_pipe(data)
        assert (
            bad.returncode == 2
            and bad.stderr.splitlines() == [bad.stderr.strip()]
            and bad.stderr.startswith("fj-drive: --key-fd ")
            and "exactly 16 bytes" in bad.stderr
        )
    path = key_file(tmp_path, KEY)
    for args, why in (
        (["--key-fd", "2"], "must be an open descriptor in [3, 65535]"),
        (["--key-fd", "x"], "must be an open descriptor"),
        (["--key-fd", "999"], "Bad file descriptor"),
        (["--key-fd", "3", "--key", str(path)], "--key and --key-fd exclude each other"),
        (["--key-fd", "3", "--insecure"], "exclude each other"),
    ):
        done = subprocess.run([str(hil.drive_binary()), *args], capture_output=True, text=True, timeout=30)
        assert done.returncode == 2 and why in done.stderr and len(done.stderr.splitlines()) == 1, (args, done.stderr)


def test_read_key_takes_only_an_owner_only_file_of_16_bytes(tmp_path: Path) -> None:
    assert auth.read_key(key_file(tmp_path, KEY)) == KEY
    for data, mode, why in (
        (KEY, 0o604, "readable or writable by others"),
        (KEY * 2, 0o600, "more than 16"),
        (b"", 0o400, "0 bytes"),
    ):
        with pytest.raises(auth.KeyFileError, match=why):
            auth.read_key(key_file(tmp_path, data, mode, name=f"k{mode}{len(data)}"))
    with pytest.raises(auth.KeyFileError, match="not a regular file"):
        auth.read_key(tmp_path)
    os.symlink(key_file(tmp_path, KEY, name="real"), tmp_path / "link")
    with pytest.raises(auth.KeyFileError):
        auth.read_key(tmp_path / "link")  # not followed
    with pytest.raises(EmulatorError, match="readable or writable by others"):
        hil.key_of(key_file(tmp_path, KEY, 0o640, name="open"))


def test_a_fresh_key_per_run_is_random_and_owner_only(tmp_path: Path) -> None:
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    path_a, key_a = hil.fresh_key_file(tmp_path / "a")
    path_b, key_b = hil.fresh_key_file(tmp_path / "b")
    assert key_a != key_b and len(key_a) == len(key_b) == secoc.KEY_BYTES
    assert stat.S_IMODE(path_a.stat().st_mode) == 0o600 and path_a.read_bytes() == key_a
    assert auth.read_key(path_b) == key_b


@pytest.mark.parametrize("command", [["hil", "lab"], ["emulate", "lab"], ["drive", "status"]])
def test_commands_refuse_a_bad_key_file_with_exit_2(
    tmp_path: Path, command: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    path = key_file(tmp_path, KEY, 0o644)
    args = [*command[:1], "--key", str(path), *command[1:]] if command[0] == "drive" else [*command, "--key", str(path)]
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "readable or writable by others" in err and "Traceback" not in err


def test_drive_tool_with_a_key_on_the_in_process_drive(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`flexjoint drive --interface sim --key FILE`: a keyed in-process drive, each call its own session
    (its freshness starting again from 1: the drive challenges it and the resync moves it on)."""
    path = key_file(tmp_path, KEY)
    base = ["drive", "--interface", "sim", "--can", "authtest", "--key", str(path)]
    assert cli.main([*base, "param", "set", "controller.c1", "41"]) == 0
    assert cli.main([*base, "param", "get", "controller.c1"]) == 0
    assert cli.main([*base, "state", "enable"]) == 0
    assert cli.main([*base, "status"]) == 0
    out = capsys.readouterr().out
    assert "41" in out and "ENABLED" in out
    other = key_file(tmp_path, bytes(range(1, 17)), name="other.key")
    assert cli.main(["drive", "--interface", "sim", "--can", "authtest", "--key", str(other), "--timeout", "0.3", "status"]) == 2
    assert "authentication" in capsys.readouterr().err


def test_session_over_simbus_refuses_forgeries_and_counts_them() -> None:
    bus = SimBus(core.Config(), key=KEY)
    try:
        client = DriveClient(link_for(bus), 1, "sim", lockstep=True, key=KEY)
        client.establish()
        assert client.session is not None and client.session.synced and client.session.answered >= 1
        client.enable()
        assert client.drive_state == proto.DriveState.ENABLED and client.heartbeat is not None
        assert client.heartbeat.insecure == 0
        # the drive's frames under another key, and a replay, refused by the host
        can_id = proto.can_id(1, proto.Cmd.HEARTBEAT)
        forged = secoc.Sender(bytes(16), last=client.session.rx.highest).protect
        data = bytes(8)
        assert client.session.accept(can_id, data + forged(can_id, data)).verdict == "BAD_MAC"
        assert client.session.accept(can_id, data).verdict == "BAD_LENGTH"
        assert client.session.counts == {"BAD_MAC": 1, "BAD_LENGTH": 1}  # (the boot Heartbeat: before the session)
    finally:
        bus.shutdown()


def test_a_drive_without_a_key_refuses_enable_unless_insecure() -> None:
    for insecure, state in ((False, proto.DriveState.READY), (True, proto.DriveState.ENABLED)):
        drive = core.Drive(core.Config(), insecure=insecure)
        host = proto.Sender(1)
        for seq, request in enumerate((proto.Request.READY, proto.Request.ENABLE)):
            drive.receive(*host.encode(proto.Cmd.STATE_REQUEST, {"request": request, "seq": seq}))
        beat = [f for f in drive.poll() if f[0] & 0x1F == proto.Cmd.HEARTBEAT]
        signals = proto.Codec().decode(*beat[-1]).signals
        assert signals["state"] == state and signals["insecure"] == 1
    with pytest.raises(DriveError):
        bus = SimBus(core.Config(), key=KEY)
        try:
            DriveClient(link_for(bus), 1, "sim", lockstep=True, key=bytes(range(1, 17))).establish(0.3)
        finally:
            bus.shutdown()
