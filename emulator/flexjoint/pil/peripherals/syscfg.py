"""The system configuration controller and the MCU debug component (RM0440 chapters "System
configuration controller (SYSCFG)" and "Debug support (DBG)": "DBGMCU registers").

SYSCFG: MEMRMP, CFGR1, EXTICR1-4, SCSR, SWPR, SKR as storage; CFGR2's lock bits (CLL: the core's
LOCKUP output to the timers' break inputs, SPL, PVDL, ECCL) can be set and are cleared only by a
system reset, SPF is write-1-to-clear. ``lockup_to_break`` tells the machine whether a lockup trips
TIM1's break (``machine.py``).

DBGMCU: IDCODE (DEV_ID 0x469, the STM32G47x/G48x), CR and the freeze registers APB1FZR1, APB1FZR2,
APB2FZR as storage, recorded (``frozen``): they act only while a debugger halts the core, which
never happens here. DBGMCU is reset by power-on only, not by a system reset.
"""

from __future__ import annotations

from flexjoint.pil.peripherals.base import Clock, Peripheral

CFGR2 = 0x1C
CLL, SPL, PVDL, ECCL, SPF = 1 << 0, 1 << 1, 1 << 2, 1 << 3, 1 << 8
LOCKS = CLL | SPL | PVDL | ECCL
IDCODE, DBG_CR, APB1FZR1, APB1FZR2, APB2FZR = 0x00, 0x04, 0x08, 0x0C, 0x10
FREEZE_BITS = {
    APB1FZR1: {0: "TIM2", 1: "TIM3", 2: "TIM4", 3: "TIM5", 4: "TIM6", 5: "TIM7", 10: "RTC", 11: "WWDG", 12: "IWDG",
               21: "I2C1", 22: "I2C2", 30: "I2C3", 31: "LPTIM1"},
    APB1FZR2: {1: "I2C4"},
    APB2FZR: {11: "TIM1", 13: "TIM8", 16: "TIM15", 17: "TIM16", 18: "TIM17", 20: "TIM20", 26: "HRTIM"},
}  # fmt: skip


class Syscfg(Peripheral):
    name = "SYSCFG"
    REGISTERS = {
        0x00: ("MEMRMP", 0),
        0x04: ("CFGR1", 0x7C00_0001),
        0x08: ("EXTICR1", 0),
        0x0C: ("EXTICR2", 0),
        0x10: ("EXTICR3", 0),
        0x14: ("EXTICR4", 0),
        0x18: ("SCSR", 0),
        CFGR2: ("CFGR2", 0),
        0x20: ("SWPR", 0),
        0x24: ("SKR", 0),
    }
    SIZE = 0x30  # VREFBUF follows at 0x40010030

    def on_write(self, offset: int, old: int, value: int) -> int:
        if offset == CFGR2:
            return (old | value) & LOCKS | (old & SPF & ~value)
        return value

    def lockup_to_break(self) -> bool:
        """SYSCFG_CFGR2.CLL: a core lockup is a break event of TIM1 (and the other advanced timers)."""
        return bool(self.regs[CFGR2] & CLL)


class Dbgmcu(Peripheral):
    name = "DBGMCU"
    REGISTERS = {
        IDCODE: ("IDCODE", 0x0000_0469),
        DBG_CR: ("CR", 0),
        APB1FZR1: ("APB1FZR1", 0),
        APB1FZR2: ("APB1FZR2", 0),
        APB2FZR: ("APB2FZR", 0),
    }
    SIZE = 0x14

    def __init__(self, base: int, clock: Clock) -> None:
        self._powered = False
        super().__init__(base, clock)

    def reset(self) -> None:
        if not self._powered:  # power-on only: a system reset keeps what the debugger or image set
            super().reset()
            self._powered = True

    def on_write(self, offset: int, old: int, value: int) -> int:
        return old if offset == IDCODE else value

    def frozen(self) -> list[str]:
        """The peripherals the image asked to be stopped while the core is halted by a debugger."""
        return [name for reg, bits in FREEZE_BITS.items() for bit, name in bits.items() if self.regs[reg] >> bit & 1]
