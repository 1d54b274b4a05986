"""SIGTERM and SIGHUP unwound as Ctrl-C is, for the commands that must leave their evidence and stop
their children when they are stopped (a run over CAN: fj-drive, lcm-logger; a campaign's Dask
cluster and its worker processes)."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP of flexjoint: unwinds as Ctrl-C does (``signum``: the signal)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def reason(err: KeyboardInterrupt) -> str:
    """``interrupted by SIGINT`` (Ctrl-C), ``interrupted by SIGTERM``, ...: what ended a run early."""
    return f"interrupted by {signal.Signals(err.signum).name if isinstance(err, Terminated) else 'SIGINT'}"


@contextlib.contextmanager
def terminate_as_interrupt(caught: list[str] | None = None) -> Iterator[None]:
    """While the block runs (in the main thread; elsewhere signals cannot be handled), SIGTERM and
    SIGHUP raise ``Terminated``, a KeyboardInterrupt, so ``finally`` and ``with`` blocks run.
    ``caught``, if given, gets the name of every signal that came meanwhile, SIGINT included."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        if caught is not None:
            caught.append(signal.Signals(signum).name)
        raise Terminated(signum)

    def on_sigint(signum: int, frame: FrameType | None) -> None:
        if caught is not None:
            caught.append("SIGINT")
        signal.default_int_handler(signum, frame)

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGHUP)}
    if caught is not None:
        old[signal.SIGINT] = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
