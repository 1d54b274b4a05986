"""The few Linux process controls the emulator and the vcan launcher share."""

from __future__ import annotations

import ctypes


def prctl(option: int, arg: object) -> int:
    """libc ``prctl(option, arg, 0, 0, 0)``; -1 where it is unavailable or fails."""
    try:
        return int(ctypes.CDLL(None, use_errno=True).prctl(option, arg, 0, 0, 0))
    except (OSError, AttributeError, ctypes.ArgumentError):
        return -1
