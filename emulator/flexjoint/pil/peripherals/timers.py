"""The timers (RM0440 chapters "Basic timers (TIM6/TIM7)", "General-purpose timers (TIM2/TIM3/TIM4/
TIM5)", "Advanced-control timers (TIM1/TIM8/TIM20)"), which share their register offsets.

Modelled: the up-counter of every timer clocked at 170 MHz / (PSC + 1) while CR1.CEN is set, ARR
applied at once (ARPE's preload is not modelled), PSC loaded at an update event (an
overflow or EGR.UG), the update flag SR.UIF on overflow (and on UG unless CR1.URS), and the update
interrupt request UIF & DIER.UIE. CNT reads the counter at the machine's time. The capture/compare,
encoder, slave-mode, repetition and break registers are storage, for the drive mode and later
stages (the TIM1 break path) to give them behaviour, except two: in encoder mode (SMCR.SMS =
001..011) CNT is the encoder inputs' position (``position``, set by the run; a CNT write sets the
offset), and a write of CCR1, CCR2 or BDTR tells ``on_output`` (the run reads the PWM from them).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from flexjoint.pil.peripherals.base import Clock, Peripheral

CR1, SMCR, DIER, SR, EGR, CCMR1, CCMR2, CCER, CNT, PSC, ARR, RCR, CCR1, CCR2, CCR3, CCR4, BDTR = (
    0x00, 0x08, 0x0C, 0x10, 0x14, 0x18, 0x1C, 0x20, 0x24, 0x28, 0x2C, 0x30, 0x34, 0x38, 0x3C, 0x40, 0x44,
)  # fmt: skip
CEN, URS, ARPE = 1 << 0, 1 << 2, 1 << 7
UIE = UIF = UG = 1 << 0

BASIC = {CR1: "CR1", 0x04: "CR2", DIER: "DIER", SR: "SR", EGR: "EGR", CNT: "CNT", PSC: "PSC", ARR: "ARR"}
GENERAL = {**BASIC, SMCR: "SMCR", CCMR1: "CCMR1", CCMR2: "CCMR2", CCER: "CCER", CCR1: "CCR1", CCR2: "CCR2",
           CCR3: "CCR3", CCR4: "CCR4"}  # fmt: skip
ADVANCED = {**GENERAL, RCR: "RCR", BDTR: "BDTR"}


class Timer(Peripheral):
    """One timer; ``kind``: BASIC, GENERAL or ADVANCED; ``bits``: 16 or 32 (TIM2); ``irq``: its
    update interrupt (TIM6_DAC is 54), or None when the image does not use it."""

    def __init__(
        self, name: str, base: int, clock: Clock, kind: Mapping[int, str], bits: int = 16, irq: int | None = None
    ) -> None:
        self.name = name
        self.REGISTERS = {off: (reg, 0xFFFF_FFFF if (off == ARR and bits == 32) else 0xFFFF if off == ARR else 0)
                          for off, reg in kind.items()}  # fmt: skip
        super().__init__(base, clock)
        self.mask = (1 << bits) - 1
        self.irq = irq
        self.psc_active = 0  # the prescaler in use (PSC is preloaded)
        self._cnt0 = 0  # CNT at cycle _t0
        self._t0 = 0
        self.position = 0  # encoder mode: the counts of the encoder's inputs (set by the run)
        self._encoder_offset = 0  # CNT - position, set by a CNT write in encoder mode
        self.on_output: Callable[[Timer], None] | None = None  # a compare or BDTR write (PWM outputs changed)

    def encoder_mode(self) -> bool:
        """SMCR.SMS = 001, 010 or 011: the counter follows TI1/TI2 edges (encoder interface mode)."""
        return (self.regs.get(SMCR, 0) & 0x7) in (1, 2, 3) and not self.regs.get(SMCR, 0) >> 16 & 1

    # ---- the counter ----

    def _tick_cycles(self) -> int:
        return self.psc_active + 1

    def count(self) -> int:
        """CNT now (stopped: as last set; in encoder mode the encoder's position)."""
        if self.encoder_mode():
            return (self.position + self._encoder_offset) & self.mask if self.regs[CR1] & CEN else self._cnt0
        if not self.regs[CR1] & CEN:
            return self._cnt0
        arr = self.regs[ARR] & self.mask
        ticks = (self.clock.now - self._t0) // self._tick_cycles()
        return (self._cnt0 + ticks) % (arr + 1) if arr else 0

    def _set_count(self, value: int) -> None:
        self._cnt0, self._t0 = value & self.mask, self.clock.now

    def next_event(self) -> int | None:
        if not self.regs[CR1] & CEN or self.encoder_mode():
            return None
        arr = self.regs[ARR] & self.mask
        to_go = arr - self._cnt0 + 1 if self._cnt0 <= arr else (self.mask - self._cnt0 + 1) + arr + 1
        return self._t0 + to_go * self._tick_cycles()

    def run_events(self, now: int) -> None:
        while (t := self.next_event()) is not None and t <= now:
            self._cnt0, self._t0 = 0, t  # overflow: the update event
            self._update_event(overflow=True)

    def _update_event(self, overflow: bool) -> None:
        self.psc_active = self.regs[PSC] & 0xFFFF
        if overflow or not self.regs[CR1] & URS:
            self.regs[SR] |= UIF

    def irq_levels(self) -> Mapping[int, bool]:
        if self.irq is None:
            return {}
        return {self.irq: bool(self.regs[SR] & UIF and self.regs[DIER] & UIE)}

    # ---- registers ----

    def on_read(self, offset: int, value: int) -> int:
        if offset == CNT:
            return self.count()
        if offset == EGR:
            return 0
        return value

    def on_write(self, offset: int, old: int, value: int) -> int:
        if offset == CR1:
            if (value ^ old) & CEN:  # starting or stopping: keep the count where it is
                self._set_count(self.count() if old & CEN else self._cnt0)
                self._encoder_offset = self._cnt0 - self.position
            return value
        if offset == CNT:
            self._set_count(value)
            self._encoder_offset = (value & self.mask) - self.position
            return value & self.mask
        if offset in (CCR1, CCR2, BDTR) and self.on_output is not None:
            self.regs[offset] = value
            self.on_output(self)
            return value
        if offset == SR:
            return old & value  # rc_w0: writing 0 clears a flag, 1 leaves it
        if offset == EGR:
            if value & UG:
                self._set_count(0)
                self._update_event(overflow=False)
            return 0
        if offset == ARR:
            self.regs[CNT] = self.count()
            self._set_count(self.count())  # the period changes from the current count on
        return value
