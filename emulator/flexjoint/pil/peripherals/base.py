"""What every peripheral model is: a register file at a base address, read and written by the image
(``read``/``write``, called from the machine's memory hooks), with a clock shared by all of them.

A register not in a model's table is an unmodelled access (``Unmodelled``): the machine stops the
image there with the address and the instruction. Sub-word accesses read or merge into the
register's word (GPIO, the NVIC's priority bytes). Models with a time behaviour (timers, SysTick,
FDCAN transmissions) give the machine the cycle of their next event (``next_event``) and handle it
(``run_events``); an interrupt request is a level (``irq_levels``) that the NVIC latches as pending.
A system reset (``Machine.reset``) puts every model back to its reset values (``reset``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

SYSCLK_HZ = 170_000_000
"""The image's core and bus clock (fj_g4_board.h): the machine's time unit is one cycle of it."""


class Unmodelled(Exception):
    """An access outside a model's registers (or one the model refuses); the machine adds where."""


@dataclass
class Clock:
    """The image's time, in SYSCLK cycles since reset (the machine advances it)."""

    now: int = 0

    @property
    def seconds(self) -> float:
        return self.now / SYSCLK_HZ


class Peripheral:
    """A block of 32-bit registers at ``base``: ``REGISTERS`` maps an offset to (name, reset value)."""

    name = "peripheral"
    REGISTERS: Mapping[int, tuple[str, int]] = {}
    SIZE = 0x400

    def __init__(self, base: int, clock: Clock) -> None:
        self.base = base
        self.clock = clock
        self.regs: dict[int, int] = {}
        self.watchers: list[Callable[[], None]] = []  # told after every write of the image (the harness)
        self.reset()

    def reset(self) -> None:
        """Back to the state after a system reset: the registers' reset values (a model with state of
        its own extends this; what a reset keeps, such as RCC_CSR's reset flags, it keeps)."""
        self.regs = {off: reset for off, (_n, reset) in self.REGISTERS.items()}

    @property
    def size(self) -> int:
        return self.SIZE

    def register_name(self, offset: int) -> str:
        entry = self.REGISTERS.get(offset & ~3)
        return f"{self.name}_{entry[0]}" if entry else f"{self.name}+0x{offset:03X}"

    # ---- the image's accesses ----

    def read(self, offset: int, size: int) -> int:
        word_off, shift = offset & ~3, 8 * (offset & 3)
        if word_off not in self.regs:
            raise Unmodelled(f"read of {self.register_name(offset)}")
        value = self.on_read(word_off, self.regs[word_off])
        return (value >> shift) & ((1 << (8 * size)) - 1)

    def write(self, offset: int, size: int, value: int) -> None:
        word_off, shift = offset & ~3, 8 * (offset & 3)
        if word_off not in self.regs:
            raise Unmodelled(f"write of 0x{value:X} to {self.register_name(offset)}")
        old = self.regs[word_off]
        if size < 4:
            mask = ((1 << (8 * size)) - 1) << shift
            value = (old & ~mask) | ((value << shift) & mask)
        self.regs[word_off] = self.on_write(word_off, old, value & 0xFFFFFFFF) & 0xFFFFFFFF
        for watcher in self.watchers:
            watcher()

    def on_read(self, offset: int, value: int) -> int:
        """The value a read of the register at ``offset`` returns (default: what is stored)."""
        return value

    def on_write(self, offset: int, old: int, value: int) -> int:
        """What a write of ``value`` leaves in the register (default: the value)."""
        return value

    # ---- time and interrupts ----

    def next_event(self) -> int | None:
        """The cycle of this model's next event (an overflow, a transmission's end), or None."""
        return None

    def run_events(self, now: int) -> None:
        """Handles the events due at or before ``now``."""

    def irq_levels(self) -> Mapping[int, bool]:
        """Interrupt number -> whether this model requests it now."""
        return {}
