"""Run a command with a working ``vcan0`` and loopback multicast for LCM (``tools/vcan-run``).

Natively when this kernel has SocketCAN and vcan (in a network namespace of our own when we may
create one), else inside a User-Mode Linux guest whose root is the host's filesystem (hostfs).
The command's exit code, stdout and stderr come back unchanged; 124 means timeout, 125 a failure
of the runner itself. On a terminal the guest's command gets one (a host pty relayed to ours).
See docs/vcan.md.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import fcntl
import glob
import os
import re
import select
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import termios
import threading
import time
import tty
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any, BinaryIO, TextIO

from flexjoint.osutil import prctl

EXIT_TIMEOUT = 124
EXIT_RUNNER = 125
PASSED_ENV = (
    "PATH",
    "HOME",
    "USER",
    "LOGNAME",
    "LANG",
    "LC_ALL",
    "LC_CTYPE",
    "TZ",
    "TERM",
    "VIRTUAL_ENV",
    "PYTHONPATH",
    "PYTHONUNBUFFERED",
    "PYTHONHASHSEED",
    "CI",
)
PASSED_PREFIXES = ("FLEXJOINT_",)
UML_MODULES = "/usr/lib/uml/modules"
CAN_MODULES = (
    "net/can/can.ko",
    "net/can/can-raw.ko",
    "net/can/can-bcm.ko",
    "drivers/net/can/dev/can-dev.ko",
    "drivers/net/can/vcan.ko",
)
# one `ip` process (every exec costs tens of ms in UML); it stops at the first failing line
NET_SETUP = (
    "ip -b - <<'EOF'\nlink set lo up\nlink set lo multicast on\nroute add 224.0.0.0/4 dev lo\n"
    "link add dev vcan0 type vcan\nlink set vcan0 up\nEOF"
)
_GUEST_MOUNTS = r"/(dev|proc|sys)(/|$)"  # the guest mounts its own there
SBIN = ("/usr/local/sbin", "/usr/sbin", "/sbin")
GUEST_HOSTNAME = "vcan-run"
GUEST_TTY = 1  # interactive: the command's terminal is the guest's /dev/tty1, UML's con1

# UML 6.1 hands the host a fixed 832-byte XSAVE buffer (x87/SSE/AVX) in PTRACE_SETREGSET, which a
# host with AVX-512, PKRU or AMX refuses (EFAULT): "userspace - ptrace set fp regs failed, errno =
# 14" and a panic at the first exec. Preloaded into `linux`, this widens those calls to the host's
# full size and keeps, per guest register buffer, the part UML does not know about.
XSTATE_SHIM_C = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdint.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/types.h>
#include <sys/uio.h>
#define PTRACE_GETREGSET 0x4204
#define PTRACE_SETREGSET 0x4205
#define NT_X86_XSTATE 0x202
#define XMAX 65536
#define SLOTS 4096
typedef long (*ptrace_fn)(int, pid_t, void *, void *);
static ptrace_fn real;
static size_t full_size;
static struct { void *key; unsigned char *buf; } slot[SLOTS];
static unsigned char scratch[XMAX];

static unsigned char *lookup(void *key, int create) {
    size_t h = ((uintptr_t)key >> 4) % SLOTS;
    for (size_t i = 0; i < SLOTS; i++, h = (h + 1) % SLOTS) {
        if (slot[h].key == key) return slot[h].buf;
        if (slot[h].key == NULL) {
            if (!create) return NULL;
            void *m = mmap(NULL, XMAX, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
            if (m == MAP_FAILED) return NULL;
            slot[h].key = key;
            slot[h].buf = m;
            return m;
        }
    }
    return NULL;
}

long ptrace(int req, pid_t pid, void *addr, void *data) {
    if (!real) real = (ptrace_fn)dlsym(RTLD_NEXT, "ptrace");
    if ((req != PTRACE_GETREGSET && req != PTRACE_SETREGSET) || (uintptr_t)addr != NT_X86_XSTATE)
        return real(req, pid, addr, data);
    struct iovec *iov = data;
    if (full_size && iov->iov_len >= full_size) return real(req, pid, addr, data);
    unsigned char *buf = lookup(iov->iov_base, req == PTRACE_GETREGSET);
    struct iovec whole = { buf ? buf : scratch, XMAX };
    if (req == PTRACE_GETREGSET || !buf) {
        long r = real(PTRACE_GETREGSET, pid, addr, &whole);
        if (r < 0) return r;
        full_size = whole.iov_len;
        if (req == PTRACE_GETREGSET) {
            size_t n = iov->iov_len < whole.iov_len ? iov->iov_len : whole.iov_len;
            memcpy(iov->iov_base, whole.iov_base, n);
            iov->iov_len = n;
            return r;
        }
    }
    memcpy(whole.iov_base, iov->iov_base, iov->iov_len);
    whole.iov_len = full_size;
    return real(PTRACE_SETREGSET, pid, addr, &whole);
}
"""


class RunnerError(Exception):
    """The runner itself failed (exit 125); the message says why."""


class _Interrupted(Exception):
    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@dataclass
class Options:
    command: list[str]
    timeout: float
    mem: str
    env_names: list[str]
    mode: str  # "auto", "native" or "uml"
    cpu: int | None = None  # UML: the host CPU the guest runs on (None: any)
    interactive: bool = False  # UML: stdin, stdout and stderr are a terminal: the command gets one


def parse_args(argv: Sequence[str]) -> Options:
    p = argparse.ArgumentParser(
        prog="vcan-run",
        description="Run COMMAND with a working vcan0 (and loopback multicast for LCM udpm): natively "
        "if this kernel has vcan, else inside a User-Mode Linux guest that sees the host's "
        "filesystem. Exit code: the command's own; 124 on timeout; 125 if the runner "
        "failed (the message says why).",
        epilog="In the guest the command runs as root in the caller's working directory, with only "
        "the environment variables named under --env. When stdin, stdout and stderr are a terminal, "
        "the command gets a terminal in the guest (window size, Ctrl-C, e.g. -- bash); else its "
        "stdin is /dev/null and its stdout and stderr stream back separately. Example: "
        "tools/vcan-run --timeout 60 -- sh -c "
        "'candump -n 1 vcan0 & sleep 0.2; cansend vcan0 123#DEADBEEF; wait'",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=600.0,
        metavar="SECONDS",
        help="wall-clock limit including the guest's boot (default 600); on expiry the command is stopped and vcan-run exits 124",
    )
    p.add_argument("--mem", default="512M", help="guest memory for UML, e.g. 512M or 1G (default 512M; 32M hangs)")
    p.add_argument(
        "--env",
        action="append",
        default=[],
        metavar="NAME",
        dest="env_names",
        help="also pass the caller's environment variable NAME into the guest (repeatable); "
        "always passed: " + ", ".join(PASSED_ENV) + " and FLEXJOINT_*",
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--native", dest="mode", action="store_const", const="native", help="run on this kernel's vcan, fail (125) if it has none"
    )
    mode.add_argument(
        "--uml", dest="mode", action="store_const", const="uml", help="run inside the UML guest even if this kernel has vcan"
    )
    p.add_argument(
        "--cpu",
        default="auto",
        metavar="N|auto|any",
        help="UML: run the guest on host CPU N only (default auto: the last CPU this process "
        "may use; any: do not pin). Pinned, a system call in the guest costs about 10-13 us "
        "on a 2-vCPU VM; spread over CPUs 40 to 130 us, because every one is a ptrace "
        "round trip between host processes",
    )
    p.add_argument("command", nargs=argparse.REMAINDER, help="the command and its arguments, after --")
    ns = p.parse_args(list(argv))
    command = list(ns.command)
    if command and command[0] == "--":
        command = command[1:]
    if not command:
        p.error("no command given (put it after --)")
    if ns.timeout <= 0:
        p.error("--timeout must be positive")
    if not re.fullmatch(r"[1-9][0-9]*[KMG]?", ns.mem):
        p.error(f"--mem {ns.mem!r}: expected a size like 512M or 1G")
    bad = [n for n in ns.env_names if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", n)]
    if bad:
        p.error(f"--env {bad[0]!r}: not a variable name")
    allowed = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    if ns.cpu == "any" or not allowed:
        cpu = None
    elif ns.cpu == "auto":
        cpu = allowed[-1]
    elif ns.cpu.isdigit() and int(ns.cpu) in allowed:
        cpu = int(ns.cpu)
    else:
        p.error(f"--cpu {ns.cpu!r}: expected auto, any or one of the CPUs {', '.join(map(str, allowed))}")
    interactive = all(os.isatty(fd) for fd in (0, 1, 2))
    return Options(command, ns.timeout, ns.mem, ns.env_names, ns.mode or "auto", cpu, interactive)


def _say(msg: str) -> None:
    print(f"vcan-run: {msg}", file=sys.stderr, flush=True)


def _run_quiet(cmd: list[str]) -> bool:
    try:
        return (
            subprocess.run(
                cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=20
            ).returncode
            == 0
        )
    except (OSError, subprocess.TimeoutExpired):
        return False


def native_plan() -> tuple[list[str] | None, str]:
    """The command prefix that gives a vcan0 on this kernel, or None and why not."""
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
    except (OSError, AttributeError) as e:
        return None, f"this kernel has no SocketCAN (socket(AF_CAN) fails: {e})"
    unshare = shutil.which("unshare")
    if unshare and shutil.which("ip"):
        for prefix in ([unshare, "--net"], [unshare, "--user", "--map-root-user", "--net"]):
            if _run_quiet([*prefix, "--", "sh", "-c", NET_SETUP]):
                setup = f"{{ {NET_SETUP}\n}} || {{ echo 'vcan-run: network setup failed' >&2; exit 125; }}\nexec \"$@\""
                return [*prefix, "--", "sh", "-c", setup, "sh"], "private network namespace"
    if not os.path.exists("/sys/class/net/vcan0"):
        if not _run_quiet(["ip", "link", "add", "dev", "vcan0", "type", "vcan"]):
            return None, "no vcan0 and `ip link add dev vcan0 type vcan` fails"
    if not _run_quiet(["ip", "link", "set", "vcan0", "up"]):
        return None, "vcan0 exists but `ip link set vcan0 up` fails"
    _say("note: using the host's vcan0; loopback multicast is left as the host has it")
    return [], "host vcan0"


def _fs_type(path: str) -> str:
    best, fstype = "", ""
    try:
        for line in Path("/proc/self/mounts").read_text().splitlines():
            mnt, typ = line.split()[1:3]
            if (path == mnt or path.startswith(mnt.rstrip("/") + "/")) and len(mnt) >= len(best):
                best, fstype = mnt, typ
    except (OSError, ValueError):
        pass
    return fstype


def _exec_tmpdir() -> str:
    """Where UML keeps its memory file: writable, exec allowed, preferably tmpfs (else it pages to disk)."""
    usable = [
        d
        for d in (os.environ.get("TMPDIR"), "/dev/shm", "/tmp")
        if d and os.path.isdir(d) and os.access(d, os.W_OK | os.X_OK) and not os.statvfs(d).f_flag & os.ST_NOEXEC
    ]
    if not usable:
        raise RunnerError("no writable tmpdir that allows exec ($TMPDIR, /dev/shm, /tmp): UML needs one")
    return next((d for d in usable if _fs_type(os.path.realpath(d)) == "tmpfs"), usable[0])


def _guest_visible_tmpdir() -> str:
    """A host directory that the guest sees at the same path (the guest mounts over /dev, /proc, /sys)."""
    for d in (os.environ.get("TMPDIR"), "/tmp", "/var/tmp"):
        if (
            d
            and os.path.isabs(d)
            and not re.match(_GUEST_MOUNTS, d)
            and not re.search(r"\s", d)
            and os.path.isdir(d)
            and os.access(d, os.W_OK)
        ):
            return d
    raise RunnerError("no writable directory for the guest's files ($TMPDIR, /tmp, /var/tmp)")


def guest_environment(env_names: Sequence[str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k in PASSED_ENV or k.startswith(PASSED_PREFIXES) or k in env_names}
    path = env.get("PATH", "/usr/local/bin:/usr/bin:/bin").split(":")
    env["PATH"] = ":".join(path + [d for d in SBIN if d not in path])
    return env


def guest_init(rundir: Path, cwd: str, env: dict[str, str], command: Sequence[str], interactive: bool = False) -> str:
    """The guest's /sbin/init: modules, vcan0, lo multicast, then the command; status over hostfs.
    ``interactive``: the command leads a session of its own whose terminal is /dev/tty1 (on the
    host, the pty that ``_TerminalRelay`` relays); else stdin /dev/null, stdout and stderr to files."""
    q = shlex.quote
    r = q(str(rundir))
    assignments = " ".join(q(f"{k}={v}") for k, v in sorted(env.items()))
    modules = " ".join(CAN_MODULES)
    if interactive:
        start = ': > "$R/started"; setsid --ctty '  # from now on keys are the command's
        redirect = f"< /dev/tty{GUEST_TTY} > /dev/tty{GUEST_TTY} 2>&1"
    else:
        start, redirect = "", '< /dev/null > "$R/stdout" 2> "$R/stderr"'
    return f"""#!/bin/sh
# generated by vcan-run: PID 1 of a User-Mode Linux guest
R={r}
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
fail() {{ echo "$*" > "$R/error"; echo {EXIT_RUNNER} > "$R/status"; sync; poweroff -f; }}
mount -t proc proc /proc; mount -t sysfs sysfs /sys
echo {GUEST_HOSTNAME} > /proc/sys/kernel/hostname  # a shell's prompt says where it is
mkdir -p /dev/shm /dev/pts; mount -t tmpfs tmpfs /dev/shm; mount -t devpts devpts /dev/pts
M={UML_MODULES}/$(uname -r)/kernel
(for m in {modules}; do insmod "$M/$m" || exit 1; done) 2> "$R/setup.log" \\
  || fail "loading the CAN modules from $M failed: $(cat "$R/setup.log")"
{{ {NET_SETUP}
}} 2> "$R/setup.log" || fail "network setup in the guest failed: $(cat "$R/setup.log")"
D={q(cwd)}
cd "$D" || fail "cannot cd to $D in the guest"
{start}env -i {assignments} /bin/sh -c 'exec "$@"' sh {" ".join(q(a) for a in command)} \\
  {redirect}
echo $? > "$R/status"
sync
poweroff -f
"""


class _Forward:
    """Copies what a file gains to one of our streams while the guest writes it over hostfs."""

    def __init__(self, path: Path, stream: TextIO) -> None:
        self.path, self.stream, self.pos, self.broken = path, stream, 0, False

    def _write(self, chunk: bytes) -> None:
        out: BinaryIO | None = getattr(self.stream, "buffer", None)
        if out is not None:
            out.write(chunk)
            out.flush()
        else:  # a text-only stream (e.g. a StringIO), when main() is called in-process
            self.stream.write(chunk.decode(errors="replace"))
            self.stream.flush()

    def pump(self) -> None:
        try:
            with open(self.path, "rb") as f:
                f.seek(self.pos)
                while chunk := f.read(1 << 16):
                    self.pos += len(chunk)
                    if not self.broken:
                        self._write(chunk)
        except FileNotFoundError:
            pass
        except BrokenPipeError:
            self.broken = True


class _TerminalRelay:
    """The guest command's terminal: a host pty whose slave UML serves as the guest's con1 (raw on
    the host side; the guest's tty does echo, line editing and Ctrl-C), relayed to our terminal,
    which is raw meanwhile. Window size changes are passed on (SIGWINCH); on exit our terminal's
    modes are restored. Until the file ``started`` exists (the guest's init makes it just before
    the command starts), Ctrl-C is ours: it stops vcan-run as SIGINT would."""

    def __init__(self, started: Path, fd_in: int = 0, fd_out: int = 1) -> None:
        self.started, self.fd_in, self.fd_out = started, fd_in, fd_out
        self.master, self.slave = os.openpty()
        os.set_blocking(self.master, False)
        self.saved: list[Any] | None = None  # termios.tcgetattr's
        self.old_winch: Callable[[int, FrameType | None], object] | int | None = None
        self.reading = True  # our terminal not at its end
        self.typed = b""  # keys read, not yet taken by the pty
        self.writing = True  # nor gone
        self.copy_size()

    def copy_size(self, *_: object) -> None:
        """Our terminal's size to the pty: UML reads it at start and on SIGWINCH, the guest's
        foreground process gets SIGWINCH in turn."""
        try:
            size = fcntl.ioctl(self.fd_in, termios.TIOCGWINSZ, b"\0" * 8)
            fcntl.ioctl(self.master, termios.TIOCSWINSZ, size)
        except OSError:
            pass

    def __enter__(self) -> _TerminalRelay:
        self.saved = termios.tcgetattr(self.fd_in)
        tty.setraw(self.fd_in, termios.TCSADRAIN)  # Ctrl-C is a byte for the guest's tty now
        if threading.current_thread() is threading.main_thread():
            self.old_winch = signal.signal(signal.SIGWINCH, self.copy_size)
        return self

    def __exit__(self, *_: object) -> None:
        try:
            while self._copy(0.0):  # the guest's last output (it has ended)
                pass
        finally:
            if self.old_winch is not None:
                signal.signal(signal.SIGWINCH, self.old_winch)
            if self.saved is not None:
                with contextlib.suppress(termios.error):  # our terminal is gone
                    termios.tcsetattr(self.fd_in, termios.TCSADRAIN, self.saved)
            os.close(self.master)
            os.close(self.slave)

    def pump(self, timeout: float) -> None:
        """Copies what comes either way, as it comes, for ``timeout`` s."""
        end = time.monotonic() + timeout
        while self._copy(max(0.0, end - time.monotonic())) and time.monotonic() < end:
            pass

    def _copy(self, timeout: float) -> bool:
        """One chunk either way, waiting up to ``timeout`` s for it; False if none came. Keys wait
        here while the guest takes none (we read no more of them meanwhile, and never block on
        it). A terminal that is gone (EIO) reads as its end and takes output no more."""
        keys = [self.fd_in] if self.reading and not self.typed else []
        ready, writable, _ = select.select([self.master, *keys], [self.master] if self.typed else [], [], timeout)
        if self.fd_in in ready:
            data = self._read(self.fd_in, 4096)
            self.reading = bool(data)
            if b"\x03" in data and not self.started.exists():  # Ctrl-C while the guest boots
                raise _Interrupted(signal.SIGINT)
            self.typed = data
        if self.typed:
            try:
                self.typed = self.typed[os.write(self.master, self.typed) :]
            except BlockingIOError:  # the guest's input is full: later
                pass
            except OSError:
                self.typed = b""
        if self.master in ready:
            data = self._read(self.master, 1 << 16)
            if self.writing:
                self.writing = self._write(self.fd_out, data)
            return bool(data)
        return bool(ready or writable)

    @staticmethod
    def _read(fd: int, n: int) -> bytes:
        try:
            return os.read(fd, n)
        except OSError:
            return b""

    @staticmethod
    def _write(fd: int, data: bytes) -> bool:
        try:
            while data:
                data = data[os.write(fd, data) :]
            return True
        except OSError:
            return False


def _is_subreaper() -> bool:
    flag = ctypes.c_int(0)
    return prctl(37, ctypes.byref(flag)) == 0 and flag.value != 0  # PR_GET_CHILD_SUBREAPER


def _stragglers(pgid: int, marker: str | None) -> list[tuple[int, int]]:
    """(pid, ppid) of the processes in group pgid, or whose command line holds marker (zombies
    only if they are ours to reap)."""
    found = []
    me = os.getpid()
    for d in glob.glob("/proc/[0-9]*"):
        try:
            fields = Path(d, "stat").read_text().rsplit(")", 1)[1].split()
            state, ppid, pgrp = fields[0], int(fields[1]), int(fields[2])
            if state == "Z" and ppid != me:
                continue
            if pgrp == pgid or (marker and marker.encode() in Path(d, "cmdline").read_bytes()):
                found.append((int(Path(d).name), ppid))
        except (OSError, IndexError, ValueError):
            continue
    return found


def _kill_all(pgid: int, marker: str | None) -> None:
    """SIGKILL the group, and (to be safe) any process whose command line names this run, and
    reap those that came back to us as orphans."""
    me = os.getpid()
    for _ in range(200):
        try:
            os.killpg(pgid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        found = [(pid, ppid) for pid, ppid in _stragglers(pgid, marker) if pid != me]
        if not found:
            return
        for pid, ppid in found:
            try:
                os.kill(pid, signal.SIGKILL)
                if ppid == me:
                    os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError, PermissionError):
                pass
        time.sleep(0.01)
    _say(f"warning: processes of group {pgid} would not die")


def _supervise(
    cmd: list[str],
    env: dict[str, str] | None,
    timeout: float,
    forwards: Sequence[_Forward],
    stdout: BinaryIO | None = None,
    stdin: int | None = None,
    marker: str | None = None,
    term_group: bool = True,
    grace: float = 5.0,
    cpu: int | None = None,
    pass_fds: Sequence[int] = (),
    idle: Callable[[float], None] = time.sleep,
) -> int | None:
    """Run cmd in a session of its own, copying forwards meanwhile; its exit code, or None on
    timeout. On timeout SIGTERM goes to its group (term_group) or to cmd alone (UML: it shuts
    down cleanly, its helpers too), then after grace seconds SIGKILL to all that is left. cmd
    also gets SIGTERM if we die. Nothing of it survives this call. ``cpu``: cmd (and all it
    starts) runs on that CPU only. ``pass_fds`` stay open in cmd; between two looks at cmd,
    ``idle(0.05)`` runs (a terminal relay's pump, else a sleep)."""

    def die_with_parent() -> None:
        prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG (after kill -9 UML's helpers would stay)

    was_subreaper = _is_subreaper()
    prctl(36, 1)  # PR_SET_CHILD_SUBREAPER: orphaned helpers come back to us to be reaped
    deadline = time.monotonic() + timeout
    try:
        with _affinity(None if cpu is None else {cpu}):  # the guest inherits it
            proc = subprocess.Popen(
                cmd,
                env=env,
                stdin=stdin,
                stdout=stdout,
                stderr=subprocess.STDOUT if stdout else None,
                start_new_session=True,
                pass_fds=tuple(pass_fds),
                # ctypes after fork is only safe in a single-threaded caller
                preexec_fn=die_with_parent if threading.active_count() == 1 else None,
            )
    except OSError:
        if not was_subreaper:
            prctl(36, 0)
        raise
    rc: int | None = None
    others = None if cpu is None else (os.sched_getaffinity(0) - {cpu}) or None
    try:
        with _affinity(others):  # this process stays off the guest's CPU while it supervises
            while (rc := proc.poll()) is None:
                idle(0.05)
                for f in forwards:
                    f.pump()
                if time.monotonic() > deadline:
                    try:
                        if term_group:
                            os.killpg(proc.pid, signal.SIGTERM)
                        else:
                            proc.terminate()
                        proc.wait(timeout=grace)
                    except (ProcessLookupError, subprocess.TimeoutExpired):
                        pass
                    rc = None
                    break
        return rc
    finally:
        _kill_all(proc.pid, marker)
        proc.wait()
        for f in forwards:
            f.pump()
        if not was_subreaper:
            prctl(36, 0)


def run_native(opts: Options, prefix: list[str]) -> int:
    try:
        rc = _supervise([*prefix, *opts.command], None, opts.timeout, ())
    except OSError as e:
        _say(f"cannot run {opts.command[0]}: {e.strerror}")
        return 127  # as a shell says, and as the guest's shell does
    if rc is None:
        _say(f"timed out after {opts.timeout:g} s; the command was stopped")
        return EXIT_TIMEOUT
    return rc if rc >= 0 else 128 - rc


def _build_shim(rundir: Path) -> str | None:
    cc = shutil.which("cc") or shutil.which("gcc")
    if not cc:
        return None
    src, so = rundir / "xstate_shim.c", rundir / "xstate_shim.so"
    src.write_text(XSTATE_SHIM_C)
    ok = _run_quiet([cc, "-O2", "-shared", "-fPIC", "-o", str(so), str(src), "-ldl"])
    return str(so) if ok else None


@contextlib.contextmanager
def _affinity(cpus: set[int] | None) -> Iterator[None]:
    """This thread on ``cpus`` only for the block (processes started meanwhile inherit it);
    None: unchanged."""
    if cpus is None:
        yield
        return
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, cpus)
    try:
        yield
    finally:
        os.sched_setaffinity(0, before)


def run_uml(opts: Options) -> int:
    linux = shutil.which("linux")
    if not linux:
        raise RunnerError("no `linux` (User-Mode Linux): apt-get install user-mode-linux kmod")
    if not glob.glob(f"{UML_MODULES}/*/kernel/drivers/net/can/vcan.ko"):
        raise RunnerError(f"no vcan.ko under {UML_MODULES}: apt-get install user-mode-linux")
    if not shutil.which("insmod"):
        raise RunnerError("no `insmod`: apt-get install kmod")
    mem_dir = _exec_tmpdir()
    try:
        cwd = os.getcwd()
    except FileNotFoundError:
        raise RunnerError("the working directory is gone") from None
    if re.match(_GUEST_MOUNTS, cwd):
        raise RunnerError(f"the guest has its own {cwd.split('/')[1]}: cannot run in {cwd}")
    rundir = Path(tempfile.mkdtemp(prefix="vcan-run.", dir=_guest_visible_tmpdir()))
    try:
        for name in ("stdout", "stderr"):
            (rundir / name).touch()
        init = rundir / "init.sh"
        init.write_text(guest_init(rundir, cwd, guest_environment(opts.env_names), opts.command, opts.interactive))
        init.chmod(0o755)
        (rundir / "uml").mkdir()
        host_env = {
            "PATH": os.environ.get("PATH", "/usr/bin:/bin"),
            "TMPDIR": mem_dir,
            "HOME": os.environ.get("HOME", str(rundir)),
        }
        shim = _build_shim(rundir)
        if shim:
            host_env["LD_PRELOAD"] = shim
        cmd = [
            linux,
            f"mem={opts.mem}",
            "root=/dev/root",
            "rootfstype=hostfs",
            "rootflags=/",
            "rw",
            f"init={init}",
            f"uml_dir={rundir / 'uml'}",
            "con=null",
            "con0=null,fd:1",
            "ssl=null",
        ]
        console = rundir / "console.log"
        sys.stdout.flush()
        sys.stderr.flush()
        with (
            open(console, "wb") as log,
            _TerminalRelay(rundir / "started") if opts.interactive else contextlib.nullcontext() as relay,
        ):
            if relay is not None:
                cmd.append(f"con{GUEST_TTY}=fd:{relay.slave}")
            rc = _supervise(
                cmd,
                host_env,
                opts.timeout,
                (_Forward(rundir / "stdout", sys.stdout), _Forward(rundir / "stderr", sys.stderr)),
                stdout=log,
                stdin=subprocess.DEVNULL,
                marker=f"init={init}",
                term_group=False,
                cpu=opts.cpu,
                pass_fds=(relay.slave,) if relay is not None else (),
                idle=relay.pump if relay is not None else time.sleep,
            )
        if rc is None:
            _say(f"timed out after {opts.timeout:g} s (including the guest's boot); guest stopped")
            return EXIT_TIMEOUT
        status = (rundir / "status").read_text().strip() if (rundir / "status").exists() else ""
        if (rundir / "error").exists():
            raise RunnerError((rundir / "error").read_text().strip())
        if not status.isdigit():
            tail = console.read_text(errors="replace").splitlines()[-25:]
            hint = "" if shim else " (no C compiler for the XSTATE shim: install gcc)"
            raise RunnerError(
                f"the guest ended (linux exit {rc}) without reporting the command's "
                f"exit status{hint}; last console lines:\n  " + "\n  ".join(tail)
            )
        return int(status)
    finally:
        shutil.rmtree(rundir, ignore_errors=True)


INSIDE_ENV = "FLEXJOINT_HIL_INSIDE"  # set when a command already runs where the bus is


def can_available(iface: str) -> bool:
    """True when a raw CAN socket can bind to iface here."""
    try:
        with socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW) as s:
            s.bind((iface,))
        return True
    except (AttributeError, OSError):
        return False


def reexec_with_vcan(argv: list[str], timeout_s: float) -> int:
    """Runs ``flexjoint ARGV`` again where vcan0 exists (tools/vcan-run); returns its exit code. Its
    output streams as it comes (python -u); on a terminal it has one (progress bar), else progress
    comes as lines (``FLEXJOINT_PROGRESS=lines``)."""
    from flexjoint.runs.progress import LINES_ENV

    print("flexjoint: no CAN interface here; booting a User-Mode Linux guest with vcan0 to run in", file=sys.stderr, flush=True)
    # for the guest only: this process may run more commands
    with _environ({INSIDE_ENV: "1", LINES_ENV: os.environ.get(LINES_ENV, "lines")}):
        return main(["--timeout", f"{timeout_s:g}", "--", sys.executable, "-u", "-m", "flexjoint", *argv])


@contextlib.contextmanager
def _environ(values: dict[str, str]) -> Iterator[None]:
    """``os.environ`` with ``values`` for the block, as it was after."""
    before = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def bus_or_guest(iface: str, argv: list[str], timeout_s: float, no_bus_status: int) -> int | None:
    """None when ``iface`` is usable here. Else ``flexjoint ARGV`` runs again inside a UML guest
    with vcan0 and its exit code is returned; where that cannot help (another interface than vcan0,
    or already inside the guest) a message says so and ``no_bus_status`` is returned."""
    if can_available(iface):
        if os.environ.get(INSIDE_ENV):  # rerun here by reexec_with_vcan: the guest is up
            print(f"flexjoint: {iface} is up in the guest", file=sys.stderr, flush=True)
        return None
    if os.environ.get(INSIDE_ENV) or iface != "vcan0":
        print(f"flexjoint: error: no CAN interface {iface}", file=sys.stderr)
        return no_bus_status
    return reexec_with_vcan(argv, timeout_s)


def main(argv: Sequence[str] | None = None) -> int:
    try:
        opts = parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as e:  # --help (0) or a usage error: a runner failure, 125 as timeout(1) says
        return 0 if e.code in (0, None) else EXIT_RUNNER

    def interrupted(signum: int, _frame: object) -> None:
        raise _Interrupted(signum)

    old = {}
    if threading.current_thread() is threading.main_thread():
        old = {s: signal.signal(s, interrupted) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        if opts.mode != "uml":
            prefix, why = native_plan()
            if prefix is not None:
                return run_native(opts, prefix)
            if opts.mode == "native":
                raise RunnerError(f"--native: {why}")
        return run_uml(opts)
    except RunnerError as e:
        _say(str(e))
        return EXIT_RUNNER
    except _Interrupted as e:
        _say(f"stopped by signal {e.signum}")
        return 128 + e.signum
    finally:
        for s, h in old.items():
            signal.signal(s, h)


if __name__ == "__main__":
    sys.exit(main())
