"""tools/vcan-run: a real vcan0 (native, or a booted User-Mode Linux guest here), exit codes,
separate stdout/stderr, timeout without stray processes, cwd and environment, LCM over udpm, an
interactive shell on a terminal."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import termios
import time
from pathlib import Path

import pytest

from conftest import require_tools
from terminal import Terminal

ROOT = Path(__file__).resolve().parents[2]
TOOL = ROOT / "tools" / "vcan-run"


def _native_can() -> bool:
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
        return True
    except (OSError, AttributeError):
        return False


HAVE_BUS = _native_can() or shutil.which("linux") is not None
pytestmark = pytest.mark.vcan


@pytest.fixture(autouse=True, scope="module")
def _bus() -> None:
    require_tools([] if HAVE_BUS else ["native vcan or User-Mode Linux"], "Debian: apt-get install user-mode-linux")


def run(
    *args: str, cwd: Path | None = None, env: dict[str, str] | None = None, timeout: float = 60
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(TOOL), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
    )


def _stray(marker: Path) -> list[str]:
    """Processes whose command line names marker (the guest's run directory lies under it)."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if str(marker).encode() in cmdline.read_bytes():
                found.append(cmdline.parent.name)
        except OSError:
            pass
    return found


def test_ctrl_c_while_the_guest_boots_stops_vcan_run(tmp_path: Path) -> None:
    """Before the command runs, Ctrl-C is vcan-run's: it stops the guest, 130, terminal restored."""
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    term = Terminal([str(TOOL), "--", "sh", "-c", "echo ran"], env)
    try:
        deadline = time.monotonic() + 30
        while termios.tcgetattr(term.master)[3] & termios.ICANON:  # until vcan-run made it raw
            assert time.monotonic() < deadline and term.proc.poll() is None
            time.sleep(0.01)
        term.type("\x03")
        assert term.proc.wait(timeout=30) == 130
        assert "stopped by signal 2" in term.wait_for("stopped by signal 2", timeout=5)
        assert b"ran" not in term.shown
        assert termios.tcgetattr(term.master) == term.modes
    finally:
        term.close()
    assert _stray(tmp_path) == []
    assert list(tmp_path.iterdir()) == []


def _python_with(module: str) -> str | None:
    for py in (sys.executable, shutil.which("python3")):
        if py and subprocess.run([py, "-c", f"import {module}"], capture_output=True).returncode == 0:
            return py
    return None


def test_help_explains_every_flag() -> None:
    r = run("--help")
    assert r.returncode == 0
    for flag in ("--timeout", "--mem", "--env", "--native", "--uml", "124", "125"):
        assert flag in r.stdout


def test_usage_error_is_a_runner_failure() -> None:
    r = run("--timeout", "0", "--", "true")
    assert r.returncode == 125 and "--timeout" in r.stderr


@pytest.mark.skipif(_native_can(), reason="this kernel has SocketCAN")
def test_native_refused_without_socketcan() -> None:
    r = run("--native", "--", "true")
    assert r.returncode == 125
    assert "SocketCAN" in r.stderr


def test_candump_sees_cansend() -> None:
    r = run("--", "sh", "-c", "candump -n 1 vcan0 & sleep 0.3; cansend vcan0 123#DEADBEEF; wait")
    assert r.returncode == 0, r.stderr
    assert "123   [4]  DE AD BE EF" in r.stdout


def test_python_can_round_trip() -> None:
    code = (
        "import can\n"
        "with can.Bus(interface='socketcan', channel='vcan0') as a, "
        "can.Bus(interface='socketcan', channel='vcan0') as b:\n"
        "    a.send(can.Message(arbitration_id=0x321, data=b'\\x01\\x02', is_extended_id=False))\n"
        "    m = b.recv(5.0)\n"
        "    print(hex(m.arbitration_id), m.data.hex())\n"
    )
    r = run("--", sys.executable, "-c", code)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "0x321 0102\n"


def test_exit_code_and_separate_ordered_streams() -> None:
    r = run("--", "sh", "-c", "echo out1; echo err1 >&2; seq 1 100000; echo err2 >&2; exit 7")
    assert r.returncode == 7
    assert r.stdout == "out1\n" + "".join(f"{i}\n" for i in range(1, 100001))
    assert r.stderr == "err1\nerr2\n"  # nothing of the runner's or the guest's console


def test_working_directory_and_environment(tmp_path: Path) -> None:
    work = tmp_path / "dir with space"
    work.mkdir()
    env = {**os.environ, "FLEXJOINT_PROBE": "a b'c $HOME", "EXTRA_PROBE": "x", "NOT_PASSED_PROBE": "y"}
    code = "import os, json; print(json.dumps({'cwd': os.getcwd(), 'env': dict(os.environ)}))"
    r = run("--env", "EXTRA_PROBE", "--", sys.executable, "-c", code, cwd=work, env=env)
    assert r.returncode == 0, r.stderr
    seen = json.loads(r.stdout)
    assert seen["cwd"] == str(work)
    assert seen["env"]["FLEXJOINT_PROBE"] == "a b'c $HOME"
    assert seen["env"]["EXTRA_PROBE"] == "x"
    assert "NOT_PASSED_PROBE" not in seen["env"]
    assert seen["env"]["PATH"].startswith(os.environ["PATH"])
    for name in ("HOME", "VIRTUAL_ENV", "PYTHONPATH"):
        assert seen["env"].get(name) == os.environ.get(name)


def test_timeout_gives_124_and_leaves_no_process(tmp_path: Path) -> None:
    env = {**os.environ, "TMPDIR": str(tmp_path)}  # the guest's files, hence its command line
    start = time.monotonic()
    r = run("--timeout", "5", "--", "sleep", "60", env=env)
    elapsed = time.monotonic() - start
    assert r.returncode == 124 and "timed out" in r.stderr
    assert elapsed < 15
    assert _stray(tmp_path) == []
    assert list(tmp_path.iterdir()) == []  # its run directory is gone too


def test_a_shell_on_a_terminal_is_interactive(tmp_path: Path) -> None:
    """`flexjoint vcan-run -- bash` in a terminal: the shell gets one in the guest (its size, and
    the size after a resize), runs what we type against vcan0, Ctrl-C stops its command and not
    the guest, `exit 3` comes back as 3, our terminal's modes are as before, nothing is left."""
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    term = Terminal([sys.executable, "-m", "flexjoint", "vcan-run", "--", "bash", "--norc"], env, rows=30, cols=100)
    try:
        term.wait_for("# ", timeout=120)  # root's prompt
        term.type("stty size; ip -details link show vcan0; echo listed-$?\r")
        shown = term.wait_for("listed-0")
        assert "\r30 100\r\n" in shown  # (after bash's bracketed-paste mode switch)
        assert "vcan0: <NOARP,UP,LOWER_UP>" in shown and "link/can" in shown and "\n    vcan " in shown
        term.type("candump -n 1 vcan0 & sleep 0.5; cansend vcan0 123#BEEF; wait; echo dumped-$?\r")
        assert "vcan0  123   [2]  BE EF" in term.wait_for("dumped-0")
        term.resize(40, 120)
        time.sleep(0.5)  # SIGWINCH: to vcan-run, to UML's watcher, to the guest's shell
        term.type("stty size\r")
        assert "\r40 120\r\n" in term.wait_for("40 120\r\n")
        term.type("sleep 60; echo not-interrupted\r")
        term.wait_for("sleep 60; echo not-interrupted\r\n")  # its echo: bash runs it now
        time.sleep(1)
        started = time.monotonic()
        term.type("\x03")
        term.wait_for("# ")  # the prompt again, well before 60 s
        assert time.monotonic() - started < 20
        term.type("echo alive-$((6 * 7))\r")
        term.wait_for("alive-42")
        assert term.proc.poll() is None
        term.type("exit 3\r")
        assert term.proc.wait(timeout=60) == 3
        assert termios.tcgetattr(term.master) == term.modes  # raw while it ran, restored at its end
        assert b"not-interrupted" not in term.shown.replace(b"echo not-interrupted", b"")
    finally:
        term.close()
    assert _stray(tmp_path) == []
    assert list(tmp_path.iterdir()) == []


def test_lcm_udpm_multicast_on_loopback() -> None:
    py = _python_with("lcm")
    require_tools([] if py is not None else ["a python with the lcm package"], "pip install lcm")
    assert py is not None
    code = (
        "import lcm\n"
        "url = 'udpm://239.255.76.67:7667?ttl=0'\n"
        "sub, pub = lcm.LCM(url), lcm.LCM(url)\n"
        "got = []\n"
        "sub.subscribe('FJ_PROBE', lambda ch, data: got.append(data))\n"
        "pub.publish('FJ_PROBE', b'hello')\n"
        "sub.handle_timeout(3000)\n"
        "print(got)\n"
    )
    r = run("--", str(py), "-c", code)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "[b'hello']\n"


def test_guest_dying_without_status_is_a_runner_failure() -> None:
    if _native_can():
        pytest.skip("native mode: no guest to lose")
    r = run("--", "poweroff", "-f")
    assert r.returncode == 125
    assert "without reporting" in r.stderr


def test_the_guest_is_pinned_to_one_cpu_and_the_supervisor_steps_aside() -> None:
    from flexjoint.host import vcan_run

    allowed = sorted(os.sched_getaffinity(0))
    assert vcan_run.parse_args(["--", "true"]).cpu == allowed[-1]  # auto: the last CPU
    assert vcan_run.parse_args(["--cpu", "any", "--", "true"]).cpu is None
    assert vcan_run.parse_args(["--cpu", str(allowed[0]), "--", "true"]).cpu == allowed[0]
    cpu = allowed[-1]
    code = "import os; print(sorted(os.sched_getaffinity(0)))"
    with vcan_run._affinity({cpu}):
        child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert child.stdout.strip() == str([cpu])
    assert sorted(os.sched_getaffinity(0)) == allowed  # restored
    with vcan_run._affinity(None):
        assert sorted(os.sched_getaffinity(0)) == allowed
    # _supervise: the child on the guest's CPU, the supervisor on the others while it waits
    probe = "import os, sys; print(sorted(os.sched_getaffinity(0)), sorted(os.sched_getaffinity(os.getppid())))"
    out = tempfile.TemporaryFile()
    assert vcan_run._supervise([sys.executable, "-c", probe], None, 30, (), stdout=out, cpu=cpu) == 0  # type: ignore[arg-type]
    out.seek(0)
    child_cpus, parent_cpus = out.read().decode().strip().split("] [")
    assert child_cpus + "]" == str([cpu])
    assert "[" + parent_cpus == str([c for c in allowed if c != cpu] or allowed)
    assert sorted(os.sched_getaffinity(0)) == allowed


def test_a_cpu_that_is_not_ours_is_a_usage_error() -> None:
    r = run("--cpu", "4096", "--", "true")
    assert r.returncode == 125 and "--cpu" in r.stderr
