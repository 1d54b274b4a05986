"""``flexjoint monitor``'s view: ticks and heartbeats of a running loop, and the ticks lost."""

from __future__ import annotations

from typing import Any

import numpy as np

from flexjoint.can.protocol import STATE_NAMES
from flexjoint.lcm.log import gaps, logged_ticks
from flexjoint.lcm.types import CH_HEARTBEAT, CH_TICK, CH_TICK_BUNDLE, DEFAULT_URL, open_lcm, types


class Monitor:
    """Subscribes to ticks (single or bundled) and heartbeats; keeps the latest values and counts what it lost."""

    def __init__(self, url: str = DEFAULT_URL, handler_delay_s: float = 0.0, lc: Any = None) -> None:
        self.lc = lc if lc is not None else open_lcm(url)
        self.T = types()
        self.received = 0
        self.first_step: int | None = None
        self.last_step: int | None = None
        self.steps: set[int] = set()
        self.last: Any = None
        self.heartbeat: Any = None
        self.delay = handler_delay_s  # tests: a slow subscriber
        self.lc.subscribe(CH_TICK, self._on_tick)
        self.lc.subscribe(CH_TICK_BUNDLE, self._on_tick)
        self.lc.subscribe(CH_HEARTBEAT, self._on_heartbeat)

    def _on_tick(self, channel: str, data: bytes) -> None:
        for m in logged_ticks(channel, data):
            self.received += 1
            self.steps.add(m.step)
            self.first_step = m.step if self.first_step is None else min(self.first_step, m.step)
            self.last_step = m.step if self.last_step is None else max(self.last_step, m.step)
            self.last = m
        if self.delay:
            import time

            time.sleep(self.delay)

    def _on_heartbeat(self, _channel: str, data: bytes) -> None:
        self.heartbeat = self.T.heartbeat_t.decode(data)

    @property
    def lost(self) -> int:
        """Ticks missing between the first and the last one received."""
        return gaps(np.fromiter(self.steps, dtype=np.int64)) if self.steps else 0

    def spin(self, timeout_s: float) -> int:
        return int(self.lc.handle_timeout(int(timeout_s * 1000)))

    def line(self) -> str:
        if self.last is None:
            return "waiting for FJ_TICK ..."
        m = self.last
        err = m.x_true[0] - m.y_r
        state = STATE_NAMES.get(m.drive_state, "?")
        return (
            f"t {m.t:8.3f} s  error {err:+.4f} rad  u {m.u_applied:+7.3f} V  drive {state:8}  "
            f"ticks {self.received}  lost {self.lost}"
        )
