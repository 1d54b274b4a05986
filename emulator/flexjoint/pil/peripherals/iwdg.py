"""The independent watchdog (RM0440 chapter "Independent watchdog (IWDG)"): a 12-bit down-counter on
the 32 kHz LSI, whose time here is derived from the machine's cycle clock (``LSI_HZ`` against
``SYSCLK_HZ``: the LSI's own +/-5 % tolerance is not modelled).

Modelled, as the manual's "IWDG functional description" and "Register access protection" give it:
KR = 0xCCCC starts the watchdog (it cannot be stopped but by a reset), 0xAAAA reloads the counter
with RLR (and, outside the window, resets the machine), 0x5555 opens PR, RLR and WINR to writes and
any other key closes them again. A write of PR, RLR or WINR sets its busy flag in SR (PVU, RVU, WVU)
for ``UPDATE_LSI_CYCLES`` LSI cycles, the time the value takes to reach the LSI domain; a reload then
uses the values that arrived (a WINR update reloads the counter itself). The counter counts LSI /
4 x 2^PR (PR 6 and 7: /256) and when it reaches 0 the watchdog resets the machine (``on_timeout``,
the machine's reset with IWDGRSTF); the timeout is (RLR + 1) x prescaler / LSI_HZ. A refresh while
the counter is above WINR (window mode, WINR < RLR) resets the machine too. Not modelled: the
hardware watchdog option (IWDG_SW) and the stop and standby freeze options (option bytes), the
debug freeze (DBGMCU APB1FZR1.DBG_IWDG_STOP matters only with a debugger halting the core).
"""

from __future__ import annotations

from collections.abc import Callable

from flexjoint.pil.peripherals.base import SYSCLK_HZ, Clock, Peripheral

LSI_HZ = 32_000
KR, PR, RLR, SR, WINR = 0x00, 0x04, 0x08, 0x0C, 0x10
KEY_RELOAD, KEY_ACCESS, KEY_START = 0xAAAA, 0x5555, 0xCCCC
PVU, RVU, WVU = 1 << 0, 1 << 1, 1 << 2
UPDATE_LSI_CYCLES = 5
"""LSI cycles a PR, RLR or WINR write takes to reach the counter's domain (its busy flag meanwhile)."""
_BUSY = {PR: PVU, RLR: RVU, WINR: WVU}


def lsi_ticks(cycle: int) -> int:
    """LSI cycles elapsed at SYSCLK cycle ``cycle``."""
    return cycle * LSI_HZ // SYSCLK_HZ


def cycle_of_lsi_tick(tick: int) -> int:
    """The first SYSCLK cycle at which ``tick`` LSI cycles have elapsed."""
    return -(-tick * SYSCLK_HZ // LSI_HZ)


def prescaler(pr: int) -> int:
    return 4 << min(pr & 0x7, 6)


class Iwdg(Peripheral):
    """The watchdog; ``on_timeout(reason)`` is called when it resets the machine."""

    name = "IWDG"
    REGISTERS = {KR: ("KR", 0), PR: ("PR", 0), RLR: ("RLR", 0xFFF), SR: ("SR", 0), WINR: ("WINR", 0xFFF)}

    def __init__(self, base: int, clock: Clock, on_timeout: Callable[[str], None] = lambda reason: None) -> None:
        self.on_timeout = on_timeout
        super().__init__(base, clock)

    def reset(self) -> None:
        super().reset()
        self.running = False
        self.access = False
        self.reloads = 0
        self._reload_tick = 0  # LSI tick of the last reload
        self._active = {PR: 0, RLR: 0xFFF, WINR: 0xFFF}  # the values the counter's domain has
        self._busy: dict[int, tuple[int, int]] = {}  # register -> (LSI tick it arrives, value)

    # ---- the counter ----

    def _settle(self, tick: int) -> None:
        for reg, (due, value) in list(self._busy.items()):
            if due <= tick:
                del self._busy[reg]
                self._active[reg] = value
                if reg == WINR and self.running:
                    self._reload_tick = due  # a window update reloads the counter

    def timeout_s(self) -> float:
        """The watchdog's period with the values in use: (RLR + 1) x prescaler / LSI."""
        return (self._active[RLR] + 1) * prescaler(self._active[PR]) / LSI_HZ

    def counter(self) -> int:
        """The down-counter now (RLR when stopped)."""
        tick = lsi_ticks(self.clock.now)
        self._settle(tick)
        if not self.running:
            return self._active[RLR]
        return max(0, self._active[RLR] - (tick - self._reload_tick) // prescaler(self._active[PR]))

    def _timeout_tick(self) -> int:
        return self._reload_tick + (self._active[RLR] + 1) * prescaler(self._active[PR])

    def next_event(self) -> int | None:
        ticks = [due for due, _v in self._busy.values()]
        if self.running:
            ticks.append(self._timeout_tick())
        return cycle_of_lsi_tick(min(ticks)) if ticks else None

    def run_events(self, now: int) -> None:
        tick = lsi_ticks(now)
        while self._busy and min(due for due, _v in self._busy.values()) <= tick:
            self._settle(min(due for due, _v in self._busy.values()))
            if self.running and self._timeout_tick() <= tick:
                break
        if self.running and self._timeout_tick() <= tick:
            self.running = False  # the reset that follows puts the model back to reset values
            self.on_timeout("counter reached 0")

    # ---- registers ----

    def on_read(self, offset: int, value: int) -> int:
        if offset == SR:
            self._settle(lsi_ticks(self.clock.now))
            return sum(_BUSY[reg] for reg in self._busy)
        if offset == KR:
            return 0  # write-only
        return value

    def on_write(self, offset: int, old: int, value: int) -> int:
        tick = lsi_ticks(self.clock.now)
        self._settle(tick)
        if offset == KR:
            key = value & 0xFFFF
            self.access = key == KEY_ACCESS
            if key == KEY_START and not self.running:
                self.running = True
                self._reload_tick = tick
            elif key == KEY_RELOAD and self.running:
                if self.counter() > self._active[WINR]:
                    self.running = False
                    self.on_timeout("refreshed outside its window (counter above WINR)")
                    return 0
                self._reload_tick = tick
                self.reloads += 1
            return 0
        if offset == SR:
            return old  # read-only
        if not self.access:
            return old  # write-protected: ignored (RM0440 "Register access protection")
        masked = value & (0x7 if offset == PR else 0xFFF)
        self._busy[offset] = (tick + UPDATE_LSI_CYCLES, masked)
        return masked
