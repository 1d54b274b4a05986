"""The timers (RM0440 chapters "Basic timers (TIM6/TIM7)", "General-purpose timers (TIM2/TIM3/TIM4/
TIM5)", "Advanced-control timers (TIM1/TIM8/TIM20)"), which share their register offsets.

Modelled: the counter of every timer clocked at 170 MHz / (PSC + 1) while CR1.CEN is set, up-counting
or, with CR1.CMS != 0, centre-aligned (up to ARR, down to 0); ARR applied at once (ARPE's preload is
not modelled), PSC loaded at an update event; the update event on overflow (and underflow) once
every RCR + 1 of them (the repetition counter, advanced timers: with RCR = 1 in centre-aligned mode,
at each underflow) and on EGR.UG; the update flag SR.UIF (not on UG with CR1.URS), the update
interrupt request UIF & DIER.UIE; TRGO and TRGO2 on the update event (CR2.MMS = 010, MMS2 = 0010),
told to ``trgo_listeners`` (the ADC's triggers). CNT reads the counter at the machine's time. In
encoder mode (SMCR.SMS = 001..011) CNT is the encoder inputs' position (``position``, set by the run;
a CNT write sets the offset). A write of CCR1, CCR2 or BDTR tells ``on_output`` (the run reads the
PWM from them).

TIM1's break ("Using the break function"): the break input BRK is the OR of its enabled sources
(TIM1_AF1: BKINE the BKIN pin, BKCMPxE comparator x, each inverted by its BKINP / BKCMPxP), active
at the level BDTR.BKP, after the BKF filter (its N samples at fCK_INT or fDTS, as the manual's
table gives); BRK2 likewise from TIM1_AF2 with BK2P and BK2F. While BKE (BK2E) is set, an active
break clears BDTR.MOE at once and keeps it clear (a MOE write is ignored while the break is active),
sets SR.BIF (B2IF) and requests the break interrupt (BIF & DIER.BIE: TIM1_BRK_TIM15, IRQ 24). The
system break (``system_break``: the core's lockup with SYSCFG_CFGR2.CLL) bypasses polarity, filter
and BKE and sets SBIF and BIF. AOE sets MOE again at the next update event once no break is active.
The outputs (``output_duty``): with MOE clear each channel sits at its idle level (CR2.OISx) with
OSSI set, and is not driven (the board's pull-downs hold it low) without; with MOE set an enabled
channel switches at CCRx / ARR of the period (PWM mode 1; its complementary output at the rest,
dead time ignored), a disabled one sits inactive. Capture/compare modes other than the PWM, the
bidirectional break (BKBID), break disarming (BKDSRM) and the other TIM1 registers are storage.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from flexjoint.pil.peripherals.base import Clock, Peripheral

CR1, CR2, SMCR, DIER, SR, EGR, CCMR1, CCMR2, CCER, CNT, PSC, ARR, RCR, CCR1, CCR2, CCR3, CCR4, BDTR = (
    0x00, 0x04, 0x08, 0x0C, 0x10, 0x14, 0x18, 0x1C, 0x20, 0x24, 0x28, 0x2C, 0x30, 0x34, 0x38, 0x3C, 0x40, 0x44,
)  # fmt: skip
AF1, AF2 = 0x60, 0x64
CEN, URS, ARPE = 1 << 0, 1 << 2, 1 << 7
UIE = UIF = UG = 1 << 0
BIE = BIF = 1 << 7
B2IF, SBIF = 1 << 8, 1 << 13
BKE, BKP, AOE, MOE, BK2E, BK2P = 1 << 12, 1 << 13, 1 << 14, 1 << 15, 1 << 24, 1 << 25
OSSI = 1 << 10
IRQ_TIM1_BRK = 24
CHANNELS = {"CH1": (0, 8, CCR1), "CH1N": (2, 9, CCR1), "CH2": (4, 10, CCR2), "CH2N": (6, 11, CCR2),
            "CH3": (8, 12, CCR3), "CH3N": (10, 13, CCR3), "CH4": (12, 14, CCR4)}  # fmt: skip
"""Output -> (its CCER enable bit; the polarity bit is the next one), its CR2 idle-state bit OISx, its CCR."""
_FILTER = {0: (0, False), 1: (2, False), 2: (4, False), 3: (8, False), 4: (12, True), 5: (16, True), 6: (24, True),
           7: (32, True), 8: (48, True), 9: (64, True), 10: (80, True), 11: (96, True), 12: (128, True),
           13: (160, True), 14: (192, True), 15: (256, True)}  # fmt: skip
"""BKF / BK2F -> (the filter's length in clock cycles: N samples x the sampling divider; True: of fDTS)."""

BASIC = {CR1: "CR1", CR2: "CR2", DIER: "DIER", SR: "SR", EGR: "EGR", CNT: "CNT", PSC: "PSC", ARR: "ARR"}
GENERAL = {**BASIC, SMCR: "SMCR", CCMR1: "CCMR1", CCMR2: "CCMR2", CCER: "CCER", CCR1: "CCR1", CCR2: "CCR2",
           CCR3: "CCR3", CCR4: "CCR4"}  # fmt: skip
ADVANCED = {**GENERAL, RCR: "RCR", BDTR: "BDTR", 0x48: "CCR5", 0x4C: "CCR6", 0x50: "CCMR3", 0x54: "DTR2",
            0x58: "ECR", 0x5C: "TISEL", AF1: "AF1", AF2: "AF2"}  # fmt: skip


class Timer(Peripheral):
    """One timer; ``kind``: BASIC, GENERAL or ADVANCED; ``bits``: 16 or 32 (TIM2); ``irq``: its
    update interrupt (TIM6_DAC is 54), or None when the image does not use it; ``break_irq``: the
    break interrupt (TIM1: 24)."""

    def __init__(
        self,
        name: str,
        base: int,
        clock: Clock,
        kind: Mapping[int, str],
        bits: int = 16,
        irq: int | None = None,
        break_irq: int | None = None,
    ) -> None:
        self.name = name
        self.REGISTERS = {off: (reg, _reset_value(off, bits)) for off, reg in kind.items()}
        self.mask = (1 << bits) - 1
        self.irq = irq
        self.break_irq = break_irq
        self.position = 0  # encoder mode: the counts of the encoder's inputs (set by the run)
        self.on_output: Callable[[Timer], None] | None = None  # a compare or BDTR write (PWM outputs changed)
        self.trgo_listeners: list[Callable[[str], None]] = []  # told "TRGO" / "TRGO2" with its timer's name
        super().__init__(base, clock)

    def reset(self) -> None:
        super().reset()
        self.psc_active = 0  # the prescaler in use (PSC is preloaded)
        self._cnt0 = 0  # CNT at cycle _t0 (centre-aligned: the phase 0 .. 2 ARR - 1)
        self._t0 = 0
        self._rep = 0  # over/underflows left before the next update event (the repetition counter)
        self._encoder_offset = 0  # CNT - position, set by a CNT write in encoder mode
        self.break_sources: dict[str, bool] = {}  # "BKIN", "COMP3", ...: each input's level now
        self.breaks = 0  # break events (BRK, BRK2 or the system break) that cleared MOE
        self.break_cycles: list[int] = []  # the cycle of each of them
        self._break_due: dict[int, int] = {}  # BRK (1) / BRK2 (2) -> cycle its filter lets it through
        self._system_break = False

    def encoder_mode(self) -> bool:
        """SMCR.SMS = 001, 010 or 011: the counter follows TI1/TI2 edges (encoder interface mode)."""
        return (self.regs.get(SMCR, 0) & 0x7) in (1, 2, 3) and not self.regs.get(SMCR, 0) >> 16 & 1

    def centre_aligned(self) -> bool:
        return bool(self.regs[CR1] >> 5 & 0x3)

    # ---- the counter ----

    def _tick_cycles(self) -> int:
        return self.psc_active + 1

    def _phase(self) -> int:
        """Ticks since the start of the counter's cycle (edge: CNT; centre: 0 .. 2 ARR - 1)."""
        arr = self.regs[ARR] & self.mask
        ticks = (self.clock.now - self._t0) // self._tick_cycles() if self.regs[CR1] & CEN else 0
        span = 2 * arr if self.centre_aligned() else arr + 1
        return (self._cnt0 + ticks) % span if arr else 0

    def count(self) -> int:
        """CNT now (stopped: as last set; in encoder mode the encoder's position)."""
        if self.encoder_mode():
            return (self.position + self._encoder_offset) & self.mask if self.regs[CR1] & CEN else self._cnt0
        phase, arr = self._phase(), self.regs[ARR] & self.mask
        return 2 * arr - phase if self.centre_aligned() and phase > arr else phase

    def _set_count(self, value: int) -> None:
        self._cnt0, self._t0 = value & self.mask, self.clock.now

    def _repetitions(self) -> int:
        return self.regs.get(RCR, 0) & 0xFFFF

    def next_event(self) -> int | None:
        times = [t for t in self._break_due.values()]
        if self.regs[CR1] & CEN and not self.encoder_mode():
            arr = self.regs[ARR] & self.mask
            if self.centre_aligned():  # over/underflows at the phases ARR and 0
                to_go = (arr - self._cnt0 % arr if arr else 1) + self._rep * arr
            else:
                to_go = arr - self._cnt0 + 1 if self._cnt0 <= arr else (self.mask - self._cnt0 + 1) + arr + 1
                to_go += self._rep * (arr + 1)
            times.append(self._t0 + max(1, to_go) * self._tick_cycles())
        return min(times) if times else None

    def _next_update(self) -> int | None:
        if not self.regs[CR1] & CEN or self.encoder_mode():
            return None
        saved, self._break_due = self._break_due, {}
        t = self.next_event()
        self._break_due = saved
        return t

    def run_events(self, now: int) -> None:
        for which, due in list(self._break_due.items()):
            if due <= now:
                del self._break_due[which]
                if self._break_input(which):
                    self._trip(which)
        while (t := self._next_update()) is not None and t <= now:
            arr = self.regs[ARR] & self.mask
            if self.centre_aligned():
                self._cnt0 = (self._cnt0 - self._cnt0 % arr + (self._rep + 1) * arr) % (2 * arr) if arr else 0
            else:
                self._cnt0 = 0
            self._t0 = t
            self._rep = self._repetitions()
            self._update_event(overflow=True)

    def _update_event(self, overflow: bool) -> None:
        self.psc_active = self.regs[PSC] & 0xFFFF
        if overflow or not self.regs[CR1] & URS:
            self.regs[SR] |= UIF
        if BDTR in self.regs and self.regs[BDTR] & AOE and not self._break_active():
            self.regs[BDTR] |= MOE  # automatic output enable
        cr2 = self.regs[CR2]
        for trigger, on in (("TRGO", cr2 >> 4 & 0x7 == 0b010 and not cr2 >> 25 & 1), ("TRGO2", cr2 >> 20 & 0xF == 0b0010)):
            if on:
                for listener in self.trgo_listeners:
                    listener(f"{self.name}_{trigger}")

    def irq_levels(self) -> Mapping[int, bool]:
        levels: dict[int, bool] = {}
        if self.irq is not None:
            levels[self.irq] = bool(self.regs[SR] & UIF and self.regs[DIER] & UIE)
        if self.break_irq is not None:
            levels[self.break_irq] = bool(self.regs[SR] & (BIF | B2IF) and self.regs[DIER] & BIE)
        return levels

    # ---- the break (TIM1) ----

    def _break_input(self, which: int) -> bool:
        """BRK (1) or BRK2 (2) active now: its sources, their polarities and BKP / BK2P."""
        af = self.regs.get(AF1 if which == 1 else AF2, 0)
        level = bool(af & 1) and self.break_sources.get("BKIN" if which == 1 else "BKIN2", False) != bool(af >> 9 & 1)
        for n in range(1, 8):
            if af >> n & 1:
                inverted = n <= 4 and bool(af >> (9 + n) & 1)
                level = level or (self.break_sources.get(f"COMP{n}", False) != inverted)
        bdtr = self.regs.get(BDTR, 0)
        return level == bool(bdtr & (BKP if which == 1 else BK2P))

    def _break_active(self) -> bool:
        bdtr = self.regs[BDTR]
        return self._system_break or any(bdtr & enable and self._break_input(which) for which, enable in ((1, BKE), (2, BK2E)))

    def _filter_cycles(self, which: int) -> int:
        length, of_dts = _FILTER[self.regs[BDTR] >> (16 if which == 1 else 20) & 0xF]
        return length * (1 << min(self.regs[CR1] >> 8 & 0x3, 2) if of_dts else 1)

    def _trip(self, which: int) -> None:
        if self.regs[BDTR] & MOE:
            self.breaks += 1
            self.break_cycles.append(self.clock.now)
        self.regs[BDTR] &= ~MOE
        self.regs[SR] |= BIF if which in (1, 0) else B2IF
        if which == 0:
            self.regs[SR] |= SBIF
        if self.on_output is not None:
            self.on_output(self)
        for watcher in self.watchers:
            watcher()

    def _check_breaks(self) -> None:
        if BDTR not in self.regs:
            return
        for which, enable in ((1, BKE), (2, BK2E)):
            if self.regs[BDTR] & enable and self._break_input(which):
                delay = self._filter_cycles(which)
                if delay == 0:
                    self._trip(which)
                elif which not in self._break_due:
                    self._break_due[which] = self.clock.now + delay
            else:
                self._break_due.pop(which, None)

    def set_break_source(self, source: str, level: bool) -> None:
        """A break input's level changed: ``source`` is BKIN, BKIN2 or COMPn."""
        self.break_sources[source] = level
        self._check_breaks()

    def system_break(self) -> None:
        """The system break (the core's LOCKUP with SYSCFG_CFGR2.CLL): MOE cleared, SBIF and BIF set."""
        self._system_break = True
        self._trip(0)

    def output_duty(self, channel: str) -> float:
        """The fraction of each PWM period during which ``channel`` (CH1, CH1N, ...) is high (0 or 1
        when it does not switch); NaN when it is not driven (MOE clear without OSSI)."""
        enable_bit, ois_bit, ccr = CHANNELS[channel]
        ccer, bdtr = self.regs[CCER], self.regs.get(BDTR, MOE)
        polarity = bool(ccer >> (enable_bit + 1) & 1)
        if not bdtr & MOE:
            return float(self.regs[CR2] >> ois_bit & 1) if bdtr & OSSI else float("nan")
        if not ccer >> enable_bit & 1:
            return float(polarity)  # inactive level (OSSR: driven; either way not switching)
        arr = self.regs[ARR] & self.mask
        duty = min(1.0, (self.regs[ccr] & 0xFFFF) / arr) if arr else 0.0
        high = 1.0 - duty if channel.endswith("N") else duty
        return 1.0 - high if polarity else high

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
                self._set_count(self._phase() if old & CEN else self._cnt0)
                self._encoder_offset = self._cnt0 - self.position
            return value
        if offset == CNT:
            self._set_count(value)
            self._encoder_offset = (value & self.mask) - self.position
            return value & self.mask
        if offset == BDTR:
            if self._break_active():
                value &= ~MOE  # MOE cannot be set while a break is active
            self.regs[offset] = value
            self._check_breaks()
            value = self.regs[offset]
            if self.on_output is not None:
                self.on_output(self)
            return value
        if offset in (AF1, AF2):
            self.regs[offset] = value
            self._check_breaks()
            return value
        if offset in (CCR1, CCR2) and self.on_output is not None:
            self.regs[offset] = value
            self.on_output(self)
            return value
        if offset == SR:
            return old & value  # rc_w0: writing 0 clears a flag, 1 leaves it
        if offset == EGR:
            if value & UG:
                self._set_count(0)
                self._rep = self._repetitions()
                self._update_event(overflow=False)
            if value & BIF:  # BG: a break generated by software
                self._trip(1)
            return 0
        if offset == ARR:
            self._set_count(self._phase())  # the period changes from the current count on
        return value


def _reset_value(offset: int, bits: int) -> int:
    if offset == ARR:
        return 0xFFFF_FFFF if bits == 32 else 0xFFFF
    return 1 if offset in (AF1, AF2) else 0  # TIMx_AF1/AF2: BKINE / BK2INE set after reset
