"""General-purpose I/O ports A, B, C (RM0440 chapter "General-purpose I/Os (GPIO)"): mode, speed,
pull and alternate-function registers as plain storage, ODR driven through BSRR (set bits [15:0],
reset bits [31:16], set wins); IDR reads the outputs back (no external inputs are modelled)."""

from __future__ import annotations

from flexjoint.pil.peripherals.base import Clock, Peripheral

RESET_MODER = {"A": 0xABFF_FFFF, "B": 0xFFFF_FEBF, "C": 0xFFFF_FFFF}
RESET_OSPEEDR = {"A": 0x0C00_0000, "B": 0x0000_0000, "C": 0x0000_0000}
RESET_PUPDR = {"A": 0x6400_0000, "B": 0x0000_0100, "C": 0x0000_0000}


class Gpio(Peripheral):
    def __init__(self, port: str, base: int, clock: Clock) -> None:
        self.name = f"GPIO{port}"
        self.REGISTERS = {
            0x00: ("MODER", RESET_MODER[port]),
            0x04: ("OTYPER", 0),
            0x08: ("OSPEEDR", RESET_OSPEEDR[port]),
            0x0C: ("PUPDR", RESET_PUPDR[port]),
            0x10: ("IDR", 0),
            0x14: ("ODR", 0),
            0x18: ("BSRR", 0),
            0x1C: ("LCKR", 0),
            0x20: ("AFRL", 0),
            0x24: ("AFRH", 0),
            0x28: ("BRR", 0),
        }
        super().__init__(base, clock)

    def on_read(self, offset: int, value: int) -> int:
        if offset == 0x10:
            return self.regs[0x14] & 0xFFFF
        if offset in (0x18, 0x28):
            return 0  # write-only
        return value

    def on_write(self, offset: int, old: int, value: int) -> int:
        if offset == 0x18:
            odr = self.regs[0x14]
            self.regs[0x14] = (odr & ~((value >> 16) & 0xFFFF)) | (value & 0xFFFF)
            return 0
        if offset == 0x28:
            self.regs[0x14] &= ~(value & 0xFFFF)
            return 0
        if offset == 0x10:
            return old  # IDR is read-only
        return value

    def output(self, pin: int) -> bool:
        """The level the port drives on ``pin`` (ODR)."""
        return bool(self.regs[0x14] >> pin & 1)
