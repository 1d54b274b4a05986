"""A command on a pty of ours, for the tests of what a terminal shows (vcan-run's interactive use,
the progress bar of a run in the UML guest)."""

from __future__ import annotations

import fcntl
import os
import select
import struct
import subprocess
import termios
import time


class Terminal:
    """A command on a pty of ours, as in a terminal emulator: it leads a session whose controlling
    terminal is the pty; we type into the master side and read what it shows."""

    def __init__(self, args: list[str], env: dict[str, str], rows: int = 30, cols: int = 100) -> None:
        self.master, slave = os.openpty()
        self.resize(rows, cols)
        self.modes = termios.tcgetattr(slave)
        self.proc = subprocess.Popen(
            args,
            stdin=slave,
            stdout=slave,
            stderr=slave,
            env=env,
            start_new_session=True,
            preexec_fn=lambda: fcntl.ioctl(0, termios.TIOCSCTTY, 0),
        )
        os.close(slave)
        self.shown = b""

    def resize(self, rows: int, cols: int) -> None:
        fcntl.ioctl(self.master, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))

    def type(self, text: str) -> None:
        os.write(self.master, text.encode())

    def wait_for(self, text: str, timeout: float = 60) -> str:
        """What it shows from now up to and including text; fails if text does not show in time."""
        start, end = len(self.shown), time.monotonic() + timeout
        while text.encode() not in self.shown[start:]:
            left = end - time.monotonic()
            assert left > 0, f"{text!r} did not show; it shows {self.shown[-2000:]!r}"
            if select.select([self.master], [], [], left)[0]:
                try:
                    self.shown += os.read(self.master, 1 << 16)
                except OSError:  # EIO: the command has ended
                    raise AssertionError(f"{text!r} did not show before the end; it showed {self.shown[-2000:]!r}") from None
        at = self.shown.index(text.encode(), start) + len(text)
        return self.shown[start:at].decode(errors="replace")

    def close(self) -> None:
        """Kills the command if it still runs; closes our side."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        os.close(self.master)
