"""The few Linux process controls the emulator and the vcan launcher share."""

from __future__ import annotations

import ctypes
import os
import signal
from collections.abc import Callable


def prctl(option: int, arg: object) -> int:
    """libc ``prctl(option, arg, 0, 0, 0)``; -1 where it is unavailable or fails."""
    try:
        return int(ctypes.CDLL(None, use_errno=True).prctl(option, arg, 0, 0, 0))
    except (OSError, AttributeError, ctypes.ArgumentError):
        return -1


PR_SET_PDEATHSIG = 1


def die_with_parent(signum: int) -> Callable[[], None]:
    """A ``preexec_fn`` for ``subprocess.Popen``: the child gets ``signum`` when this process dies,
    even by SIGKILL (Linux ``PR_SET_PDEATHSIG``). Should this process be gone already when the child
    sets it (the race the man page names), the child kills itself at once."""
    parent = os.getpid()

    def preexec() -> None:
        prctl(PR_SET_PDEATHSIG, signum)
        if os.getppid() != parent:
            os.kill(os.getpid(), signal.SIGKILL)

    return preexec
