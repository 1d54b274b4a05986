"""The analog side of the board: the pins' voltages (``AnalogPins``, set by the run from the plant), the
DACs (RM0440 chapter "Digital-to-analog converter (DAC)") and the comparators (chapter "Comparator
(COMP)"), whose outputs reach TIM1's break inputs.

``AnalogPins``: each analog pin holds a voltage, constant or a linear ramp in time (the harness's
over-current ramp), clamped to 0 .. VDDA; a change tells the listeners (the comparators).

``Dac`` (DAC1 at 0x50000800, DAC3 at 0x50001000; DAC3's channels are internal, wired to the
comparators): CR.ENx sets SR.DACxRDY at once (the wake-up time is not modelled); DHR12Rx, DHR12Lx,
DHR8Rx and the dual registers load DORx one APB cycle later without a trigger (TENx = 0: at once
here) or on a software trigger (TENx = 1, TSELx = 0, SWTRGR); the output is VREF+ x DOR / 4096 while
enabled. Other triggers, the wave generators (noise, triangle, sawtooth), DMA and sample-and-hold
are refused (an unmodelled access); CCR, MCR, SHSRx, SHHR, SHRR, STRx, STMODR are storage.

``Comp`` (COMP1..7 at 0x40010200, one CSR each): with EN the output is (V(INP) > V(INM)) XOR
POLARITY, readable as CSR.VALUE; LOCK makes the CSR read-only until a system reset. The inputs of
RM0440's "COMPx non-inverting / inverting input assignment" tables that this board can use: INPSEL
0/1 the pins (``INP_PINS``), INMSEL 000..011 the VREFINT fractions (VREFINT 1.212 V, the
datasheet's typical value), 100 and 101 the DAC channels of ``INM_DACS``. A selection outside them
is refused when the comparator is enabled. Hysteresis, blanking and the propagation delay (about
20 ns) are not modelled: the switching edges that blanking masks are not modelled either.
"""

from __future__ import annotations

from collections.abc import Callable

from flexjoint.pil.peripherals.base import SYSCLK_HZ, Clock, Peripheral, Unmodelled

VDDA_V = 3.3  # VREF+ = VDDA on the NUCLEO-G474RE
VREFINT_V = 1.212

# ---- the pins ----


class AnalogPins:
    """Pin name (``"PC1"``) -> its voltage: (cycle it was set, volts then, volts per cycle)."""

    def __init__(self, clock: Clock) -> None:
        self.clock = clock
        self._levels: dict[str, tuple[int, float, float]] = {}
        self.listeners: list[Callable[[], None]] = []

    def set(self, pin: str, volts: float, per_second: float = 0.0) -> None:
        """``pin`` at ``volts`` from now on, changing at ``per_second`` V/s (0: constant)."""
        self._levels[pin] = (self.clock.now, volts, per_second / SYSCLK_HZ)
        for listener in self.listeners:
            listener()

    def volts(self, pin: str, at: int | None = None) -> float:
        t0, v0, slope = self._levels.get(pin, (0, 0.0, 0.0))
        t = self.clock.now if at is None else at
        return min(VDDA_V, max(0.0, v0 + slope * (t - t0)))

    def crossing(self, pin: str, threshold: float) -> int | None:
        """The first cycle from now at which ``pin`` has passed ``threshold`` (a ramp towards it), or None."""
        t0, v0, slope = self._levels.get(pin, (0, 0.0, 0.0))
        now = self.clock.now
        v = self.volts(pin)
        if slope == 0.0 or (slope > 0) == (v > threshold) or not 0.0 <= threshold <= VDDA_V:
            return None
        cycle = t0 + (threshold - v0) / slope
        return max(now + 1, int(cycle) + 1)


# ---- DAC ----

DAC_CR, SWTRGR, DHR12R1, DHR12L1, DHR8R1, DHR12R2, DHR12L2, DHR8R2 = 0x00, 0x04, 0x08, 0x0C, 0x10, 0x14, 0x18, 0x1C
DHR12RD, DHR12LD, DHR8RD, DOR1, DOR2, DAC_SR = 0x20, 0x24, 0x28, 0x2C, 0x30, 0x34
EN1, TEN1 = 1 << 0, 1 << 1
DAC1RDY = 1 << 11
DMAUDR = 1 << 13 | 1 << 29  # DMAUDR1, DMAUDR2


class Dac(Peripheral):
    """One DAC of two channels; ``channel_volts(1 or 2)`` is what it puts out."""

    REGISTERS = {
        DAC_CR: ("CR", 0), SWTRGR: ("SWTRGR", 0), DHR12R1: ("DHR12R1", 0), DHR12L1: ("DHR12L1", 0),
        DHR8R1: ("DHR8R1", 0), DHR12R2: ("DHR12R2", 0), DHR12L2: ("DHR12L2", 0), DHR8R2: ("DHR8R2", 0),
        DHR12RD: ("DHR12RD", 0), DHR12LD: ("DHR12LD", 0), DHR8RD: ("DHR8RD", 0), DOR1: ("DOR1", 0),
        DOR2: ("DOR2", 0), DAC_SR: ("SR", 0), 0x38: ("CCR", 0), 0x3C: ("MCR", 0), 0x40: ("SHSR1", 0),
        0x44: ("SHSR2", 0), 0x48: ("SHHR", 0x0001_0001), 0x4C: ("SHRR", 0x0001_0001), 0x58: ("STR1", 0),
        0x5C: ("STR2", 0), 0x60: ("STMODR", 0),
    }  # fmt: skip

    def __init__(self, name: str, base: int, clock: Clock) -> None:
        self.name = name
        self.on_change: Callable[[], None] = lambda: None
        super().__init__(base, clock)

    def reset(self) -> None:
        super().reset()
        self._dhr = [0, 0]  # the data holding value of each channel (12 bits, right-aligned)

    def channel_volts(self, channel: int) -> float:
        shift = 16 * (channel - 1)
        if not self.regs[DAC_CR] >> shift & EN1:
            return 0.0
        return VDDA_V * (self.regs[DOR1 + 4 * (channel - 1)] & 0xFFF) / 4096

    def _load(self, channel: int) -> None:
        self.regs[DOR1 + 4 * (channel - 1)] = self._dhr[channel - 1]
        self.on_change()

    def on_read(self, offset: int, value: int) -> int:
        return 0 if offset == SWTRGR else value

    def on_write(self, offset: int, old: int, value: int) -> int:
        if offset == DAC_CR:
            for ch in (1, 2):
                bits = value >> (16 * (ch - 1)) & 0xFFFF
                if bits & EN1 and (bits >> 6 & 0x3 or bits & (1 << 12) or (bits & TEN1 and bits >> 2 & 0xF)):
                    raise Unmodelled(f"write of 0x{value:X} to {self.name}_CR (a wave generator, DMA or a hardware trigger)")
            self.regs[DAC_SR] = (self.regs[DAC_SR] & ~(DAC1RDY | DAC1RDY << 16)) | (
                (DAC1RDY if value & EN1 else 0) | (DAC1RDY << 16 if value & EN1 << 16 else 0)
            )
            self.regs[DAC_CR] = value
            self.on_change()
            return value
        if offset == SWTRGR:
            for ch in (1, 2):
                if value >> (ch - 1) & 1:
                    self._load(ch)
            return 0
        if offset == DAC_SR:
            return old & ~(value & DMAUDR)  # DMAUDRx write 1 to clear; the rest read-only
        if offset in (DOR1, DOR2):
            return old  # read-only
        data = {
            DHR12R1: {1: value & 0xFFF}, DHR12L1: {1: value >> 4 & 0xFFF}, DHR8R1: {1: (value & 0xFF) << 4},
            DHR12R2: {2: value & 0xFFF}, DHR12L2: {2: value >> 4 & 0xFFF}, DHR8R2: {2: (value & 0xFF) << 4},
            DHR12RD: {1: value & 0xFFF, 2: value >> 16 & 0xFFF},
            DHR12LD: {1: value >> 4 & 0xFFF, 2: value >> 20 & 0xFFF},
            DHR8RD: {1: (value & 0xFF) << 4, 2: (value >> 8 & 0xFF) << 4},
        }.get(offset)  # fmt: skip
        if data is not None:
            for ch, code in data.items():
                self._dhr[ch - 1] = code
                if not self.regs[DAC_CR] >> (16 * (ch - 1)) & TEN1:
                    self._load(ch)  # no trigger: DOR follows the holding register
        return value


# ---- COMP ----

COMP_EN, INPSEL, POLARITY, VALUE, LOCK = 1 << 0, 1 << 8, 1 << 15, 1 << 30, 1 << 31
INP_PINS = {1: ("PA1", "PB1"), 2: ("PA7", "PA3"), 3: ("PA0", "PC1"), 4: ("PB0", "PE7"), 5: ("PB13", "PD12"),
            6: ("PB11", "PD11"), 7: ("PB14", "PD14")}  # fmt: skip
INM_DACS = {
    1: {0b100: ("DAC3", 1), 0b101: ("DAC1", 1)},
    2: {0b100: ("DAC3", 2), 0b101: ("DAC1", 2)},
    3: {0b100: ("DAC3", 1), 0b101: ("DAC1", 1)},
    4: {0b100: ("DAC3", 2), 0b101: ("DAC1", 1)},
}
VREFINT_FRACTIONS = {0b000: 0.25, 0b001: 0.5, 0b010: 0.75, 0b011: 1.0}


class Comp(Peripheral):
    """COMP1..7; ``on_output(n, level)`` is told each change of COMPn's output."""

    name = "COMP"
    REGISTERS = {4 * (n - 1): (f"COMP{n}_CSR", 0) for n in range(1, 8)}
    SIZE = 0x1C

    def __init__(self, base: int, clock: Clock, pins: AnalogPins, dacs: dict[str, Dac]) -> None:
        self.pins = pins
        self.dacs = dacs
        self.on_output: Callable[[int, bool], None] = lambda n, level: None
        super().__init__(base, clock)
        pins.listeners.append(self.update)
        for dac in dacs.values():
            dac.on_change = self.update

    def reset(self) -> None:
        super().reset()
        self.outputs = [False] * 8  # index n: COMPn

    def register_name(self, offset: int) -> str:
        entry = self.REGISTERS.get(offset & ~3)
        return entry[0] if entry else f"COMP+0x{offset:03X}"

    def _inputs(self, n: int) -> tuple[str, float]:
        """(the non-inverting input's pin, the inverting input's voltage) of COMPn."""
        csr = self.regs[4 * (n - 1)]
        inmsel = csr >> 4 & 0x7
        pin = INP_PINS[n][1 if csr & INPSEL else 0]
        if inmsel in VREFINT_FRACTIONS:
            return pin, VREFINT_V * VREFINT_FRACTIONS[inmsel]
        source = INM_DACS.get(n, {}).get(inmsel)
        if source is None or source[0] not in self.dacs:
            raise Unmodelled(f"enable of COMP{n} with INMSEL {inmsel:03b} (an input not modelled)")
        return pin, self.dacs[source[0]].channel_volts(source[1])

    def level(self, n: int) -> bool:
        csr = self.regs[4 * (n - 1)]
        if not csr & COMP_EN:
            return False
        pin, minus = self._inputs(n)
        return (self.pins.volts(pin) > minus) != bool(csr & POLARITY)

    def update(self) -> None:
        for n in range(1, 8):
            level = self.level(n)
            if level != self.outputs[n]:
                self.outputs[n] = level
                self.on_output(n, level)

    def next_event(self) -> int | None:
        times = []
        for n in range(1, 8):
            if self.regs[4 * (n - 1)] & COMP_EN:
                if self.level(n) != self.outputs[n]:
                    return self.clock.now  # an input has crossed: the output changes now
                pin, minus = self._inputs(n)
                t = self.pins.crossing(pin, minus)
                if t is not None:
                    times.append(t)
        return min(times) if times else None

    def run_events(self, now: int) -> None:
        self.update()

    def on_read(self, offset: int, value: int) -> int:
        n = offset // 4 + 1
        return (value & ~VALUE) | (VALUE if self.level(n) else 0)

    def on_write(self, offset: int, old: int, value: int) -> int:
        if old & LOCK:
            return old  # locked until a system reset
        self.regs[offset] = value & ~VALUE
        n = offset // 4 + 1
        if value & COMP_EN:
            self._inputs(n)  # refuses an input that is not modelled
        self.update()
        return value & ~VALUE
