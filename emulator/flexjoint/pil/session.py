"""The plant emulator as ``flexjoint pil`` uses it: ``runs.emulator.Emulator`` through its public API,
with the waits the emulated image needs and, for drive mode (where the image's own timer clocks the
loop, not the emulator's Sync), the log time set by the run."""

from __future__ import annotations

from flexjoint.can import protocol as proto
from flexjoint.runs.emulator import Emulator

ENABLE_TIMEOUT_S = 120.0
"""Wall time the emulator waits for ENABLE's Heartbeat: the image computes its observer's gains in the
FDCAN1 interrupt on ENABLE (about 27 million instructions, 0.16 s on the board), which takes the
machine seconds to tens of seconds of this host."""


class PilEmulator(Emulator):
    """The emulator, waiting as long as the emulated image needs for its answers (``ENABLE_TIMEOUT_S``)."""

    def enable(self) -> None:
        self.request(proto.Request.READY, expect=proto.DriveState.READY, timeout=ENABLE_TIMEOUT_S)
        self.request(proto.Request.ENABLE, expect=proto.DriveState.ENABLED, timeout=ENABLE_TIMEOUT_S)

    def at(self, t: float) -> None:
        """Drive mode: the frames logged from now on are stamped ``t`` (the image's time since the run's start)."""
        self._clock = t
