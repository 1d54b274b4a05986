"""The Cortex-M4's System Control Space at 0xE000E000 (ARMv7-M Architecture Reference Manual, ARM DDI
0403: "System Control Block", "The system timer, SysTick", "Nested Vectored Interrupt Controller"):
the SysTick timer, the NVIC's enable, pending and priority registers and the SCB registers the image
uses (ICSR, VTOR, AIRCR, SCR, CCR, SHPR1-3, SHCSR, the fault status and address registers CFSR,
HFSR, MMFAR, BFAR, CPACR) plus the FPU's FPCCR, and the MPU's registers (TYPE: 8 regions, CTRL,
RNR, RBAR, RASR and their aliases; ``mpu_regions``: the machine applies them). The STM32G474
implements 4 priority bits (RM0440 NVIC chapter) and 102 interrupts. AIRCR.SYSRESETREQ (with the
VECTKEY 0x05FA) asks for a system reset (``on_reset_request``: the machine's, with SFTRSTF);
CFSR and HFSR bits are write-1-to-clear, set by the machine when it takes a fault (``note_fault``).

Exception numbers are the architecture's: 15 SysTick, 16 + n external interrupt n. The machine
(``machine.py``) asks ``highest_pending`` which exception to take, and tells ``activate`` /
``deactivate`` when it enters and leaves one; interrupt requests of the peripherals are levels,
latched as pending by ``latch`` while the interrupt is not active (a level still high when its
handler returns makes it pending again, as ARMv7-M says of level-sensitive interrupts).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from flexjoint.pil.peripherals.base import Clock, Peripheral

SYSTICK = 15
IRQ_BASE = 16
IRQ_COUNT = 102
PRIO_BITS = 4
CSR, RVR, CVR, CALIB = 0x010, 0x014, 0x018, 0x01C
ICSR, VTOR, AIRCR, SCR, CCR = 0xD04, 0xD08, 0xD0C, 0xD10, 0xD14
SHPR1, SHPR2, SHPR3, SHCSR, CFSR, HFSR, CPACR, FPCCR = 0xD18, 0xD1C, 0xD20, 0xD24, 0xD28, 0xD2C, 0xD88, 0xF34
MMFAR, BFAR, AFSR = 0xD34, 0xD38, 0xD3C
MPU_TYPE, MPU_CTRL, MPU_RNR, MPU_RBAR, MPU_RASR = 0xD90, 0xD94, 0xD98, 0xD9C, 0xDA0
MPU_ENABLE, HFNMIENA, PRIVDEFENA = 1 << 0, 1 << 1, 1 << 2
MPU_REGIONS = 8
SYSRESETREQ, VECTKEY = 1 << 2, 0x05FA
NMI, HARDFAULT, MEMMANAGE, BUSFAULT, USAGEFAULT = 2, 3, 4, 5, 6
FAULT_ENABLE_BITS = {MEMMANAGE: 1 << 16, BUSFAULT: 1 << 17, USAGEFAULT: 1 << 18}  # SHCSR
FORCED = 1 << 30  # HFSR: a configurable fault escalated to HardFault
MMARVALID, BFARVALID = 1 << 7, 1 << 15  # CFSR
ISER, ICER, ISPR, ICPR, IABR, IPR = 0x100, 0x180, 0x200, 0x280, 0x300, 0x400
CSR_ENABLE, CSR_TICKINT, CSR_CLKSOURCE, CSR_COUNTFLAG = 1 << 0, 1 << 1, 1 << 2, 1 << 16
PENDSTSET, PENDSTCLR = 1 << 26, 1 << 25
NVIC_WORDS = (IRQ_COUNT + 31) // 32


@dataclass(frozen=True)
class MpuRegion:
    """One enabled MPU region (ARMv7-M "Protected Memory System Architecture, PMSAv7")."""

    number: int
    base: int
    size: int
    access: int  # RASR.AP
    subregions_off: int  # RASR.SRD: bit i disables the i-th eighth

    def holds(self, address: int) -> bool:
        if not self.base <= address < self.base + self.size:
            return False
        eighth = (address - self.base) * 8 // self.size if self.size >= 256 else -1
        return eighth < 0 or not self.subregions_off >> eighth & 1

    def denies(self, write: bool) -> bool:
        """Privileged access: AP 000 none, 101/110/111 read-only, the others read-write."""
        return self.access == 0 or (write and self.access in (5, 6, 7))


class Scs(Peripheral):
    name = "SCS"
    SIZE = 0x1000
    REGISTERS = {
        CSR: ("SYST_CSR", 0x0000_0004),
        RVR: ("SYST_RVR", 0),
        CVR: ("SYST_CVR", 0),
        CALIB: ("SYST_CALIB", 0x4000_0000 | (170_000_000 // 8 // 100 - 1)),  # NOREF; 10 ms at HCLK/8
        0xD00: ("CPUID", 0x410F_C241),  # Cortex-M4 r0p1
        ICSR: ("ICSR", 0),
        VTOR: ("VTOR", 0),
        AIRCR: ("AIRCR", 0xFA05_0000),
        SCR: ("SCR", 0),
        CCR: ("CCR", 0x0000_0200),  # STKALIGN
        SHPR1: ("SHPR1", 0),
        SHPR2: ("SHPR2", 0),
        SHPR3: ("SHPR3", 0),
        SHCSR: ("SHCSR", 0),
        CFSR: ("CFSR", 0),
        HFSR: ("HFSR", 0),
        MMFAR: ("MMFAR", 0),
        BFAR: ("BFAR", 0),
        AFSR: ("AFSR", 0),
        MPU_TYPE: ("MPU_TYPE", MPU_REGIONS << 8),
        MPU_CTRL: ("MPU_CTRL", 0),
        MPU_RNR: ("MPU_RNR", 0),
        **{MPU_RBAR + 8 * i: (f"MPU_RBAR{'_A' + str(i) if i else ''}", 0) for i in range(4)},
        **{MPU_RASR + 8 * i: (f"MPU_RASR{'_A' + str(i) if i else ''}", 0) for i in range(4)},
        CPACR: ("CPACR", 0),
        FPCCR: ("FPCCR", 0xC000_0000),  # ASPEN, LSPEN
        **{ISER + 4 * i: (f"NVIC_ISER{i}", 0) for i in range(NVIC_WORDS)},
        **{ICER + 4 * i: (f"NVIC_ICER{i}", 0) for i in range(NVIC_WORDS)},
        **{ISPR + 4 * i: (f"NVIC_ISPR{i}", 0) for i in range(NVIC_WORDS)},
        **{ICPR + 4 * i: (f"NVIC_ICPR{i}", 0) for i in range(NVIC_WORDS)},
        **{IABR + 4 * i: (f"NVIC_IABR{i}", 0) for i in range(NVIC_WORDS)},
        **{IPR + 4 * i: (f"NVIC_IPR{i}", 0) for i in range((IRQ_COUNT + 3) // 4)},
    }

    def __init__(self, base: int, clock: Clock) -> None:
        self.on_reset_request: Callable[[], None] = lambda: None
        self.on_mpu_change: Callable[[], None] = lambda: None
        super().__init__(base, clock)

    def reset(self) -> None:
        super().reset()
        self.mpu_rbar = [0] * MPU_REGIONS
        self.mpu_rasr = [0] * MPU_REGIONS
        self.enabled = [False] * IRQ_COUNT
        self.withheld: set[int] = set()  # interrupts the harness keeps from being taken (a hung loop), until a reset
        self.pending: set[int] = set()
        self.active: list[int] = []  # exceptions being handled, innermost last
        self._systick_zero = 0  # cycle at which the SysTick counter was last 0 (a CVR write, enabling)
        self._systick_wraps = 0  # wraps to 0 already handled since then

    # ---- SysTick ----

    def _systick_tick(self) -> int:
        return 1 if self.regs[CSR] & CSR_CLKSOURCE else 8

    def _systick_period(self) -> int:
        return (self.regs[RVR] & 0xFF_FFFF) + 1

    def systick_value(self) -> int:
        if not self.regs[CSR] & CSR_ENABLE:
            return self.regs[CVR]
        e = (self.clock.now - self._systick_zero) // self._systick_tick()
        period = self._systick_period()
        if e == 0 or period == 1:
            return 0
        if e % period == 0 and self._systick_wraps >= e // period:
            return period - 1  # the wrap at this very cycle was handled (its exception may have run): reloaded
        return period - 1 - (e - 1) % period

    def next_event(self) -> int | None:
        if not self.regs[CSR] & CSR_ENABLE or self._systick_period() == 1:
            return None
        return self._systick_zero + (self._systick_wraps + 1) * self._systick_period() * self._systick_tick()

    def run_events(self, now: int) -> None:
        while (t := self.next_event()) is not None and t <= now:
            self._systick_wraps += 1
            self.regs[CSR] |= CSR_COUNTFLAG
            if self.regs[CSR] & CSR_TICKINT:
                self.pending.add(SYSTICK)

    # ---- NVIC ----

    def priority(self, exception: int) -> int:
        """The group priority of an exception (0 .. 255, lower is more urgent; 4 bits implemented)."""
        if exception == SYSTICK:
            return self.regs[SHPR3] >> 24 & 0xF0
        if exception >= IRQ_BASE:
            irq = exception - IRQ_BASE
            return self.regs[IPR + (irq & ~3)] >> (8 * (irq & 3)) & 0xF0
        if 4 <= exception <= 11:
            return self.regs[SHPR1 + (exception - 4) // 4 * 4] >> (8 * (exception & 3)) & 0xF0
        return -2 if exception == NMI else -1  # NMI, HardFault: fixed above every configurable priority

    def latch(self, irq: int, level: bool) -> None:
        """A peripheral's request line: high and not being handled, the interrupt is pending."""
        exc = IRQ_BASE + irq
        if level and exc not in self.active:
            self.pending.add(exc)

    def highest_pending(self) -> int | None:
        """The pending, enabled exception that would be taken next, or None (priority, then number)."""
        best: int | None = None
        for exc in self.pending:
            if exc >= IRQ_BASE and (not self.enabled[exc - IRQ_BASE] or exc - IRQ_BASE in self.withheld):
                continue
            if best is None or (self.priority(exc), exc) < (self.priority(best), best):
                best = exc
        return best

    def execution_priority(self) -> int:
        """The running priority: the most urgent active exception's, 256 in thread mode."""
        return min((self.priority(e) for e in self.active), default=256)

    def activate(self, exception: int) -> None:
        self.pending.discard(exception)
        self.active.append(exception)

    def deactivate(self) -> int:
        return self.active.pop()

    # ---- faults and the MPU ----

    def fault_enabled(self, exception: int) -> bool:
        """SHCSR's enable of MemManage, BusFault or UsageFault (else they escalate to HardFault)."""
        return bool(self.regs[SHCSR] & FAULT_ENABLE_BITS.get(exception, 0))

    def note_fault(self, cfsr_bits: int, address: int | None = None, forced: bool = False) -> None:
        """A fault's status bits (CFSR), its address (MMFAR with MMARVALID, BFAR with BFARVALID), HFSR.FORCED."""
        self.regs[CFSR] |= cfsr_bits
        if address is not None and cfsr_bits & MMARVALID:
            self.regs[MMFAR] = address
        if address is not None and cfsr_bits & BFARVALID:
            self.regs[BFAR] = address
        if forced:
            self.regs[HFSR] |= FORCED

    def mpu_regions(self) -> list[MpuRegion]:
        """The enabled regions, lowest number first (a higher number wins where they overlap)."""
        out = []
        for i in range(MPU_REGIONS):
            rasr = self.mpu_rasr[i]
            if rasr & 1:
                size = 1 << ((rasr >> 1 & 0x1F) + 1)
                out.append(MpuRegion(i, self.mpu_rbar[i] & ~(size - 1) & 0xFFFF_FFE0, size, rasr >> 24 & 0x7, rasr >> 8 & 0xFF))
        return out

    def mpu_denies(self, address: int, write: bool, priority: int) -> bool:
        """Whether the MPU refuses a privileged access at ``address`` at execution ``priority``."""
        ctrl = self.regs[MPU_CTRL]
        if not ctrl & MPU_ENABLE or (priority < 0 and not ctrl & HFNMIENA):
            return False
        region = next((r for r in reversed(self.mpu_regions()) if r.holds(address)), None)
        if region is None:
            return not ctrl & PRIVDEFENA
        return region.denies(write)

    # ---- registers ----

    def _bits(self, offset: int, base: int, values: list[bool] | set[int]) -> int:
        word = (offset - base) // 4
        out = 0
        for bit in range(32):
            irq = 32 * word + bit
            if irq >= IRQ_COUNT:
                break
            on = values[irq] if isinstance(values, list) else (IRQ_BASE + irq) in values
            out |= int(on) << bit
        return out

    def on_read(self, offset: int, value: int) -> int:
        if offset == CVR:
            return self.systick_value()
        if offset == CSR:
            self.regs[CSR] &= ~CSR_COUNTFLAG  # COUNTFLAG clears on read
            return value
        if offset == ICSR:
            nxt = self.highest_pending()
            vect = self.active[-1] if self.active else 0
            return (
                vect
                | ((nxt or 0) << 12)
                | (int(any(e >= IRQ_BASE for e in self.pending)) << 22)
                | (int(SYSTICK in self.pending) << 26)
            )
        if ISER <= offset < ISER + 4 * NVIC_WORDS:
            return self._bits(offset, ISER, self.enabled)
        if ICER <= offset < ICER + 4 * NVIC_WORDS:
            return self._bits(offset, ICER, self.enabled)
        if ISPR <= offset < ISPR + 4 * NVIC_WORDS:
            return self._bits(offset, ISPR, self.pending)
        if ICPR <= offset < ICPR + 4 * NVIC_WORDS:
            return self._bits(offset, ICPR, self.pending)
        if IABR <= offset < IABR + 4 * NVIC_WORDS:
            return self._bits(offset, IABR, set(self.active))
        if MPU_RBAR <= offset <= MPU_RASR + 24:
            return self._mpu_read(offset)
        return value

    def on_write(self, offset: int, old: int, value: int) -> int:
        if offset == CSR:
            if (value ^ old) & CSR_ENABLE and value & CSR_ENABLE:
                self._systick_zero, self._systick_wraps = self.clock.now, 0
            return (value & 0x7) | (old & CSR_COUNTFLAG)
        if offset == CVR:  # any write clears the counter and COUNTFLAG
            self._systick_zero, self._systick_wraps = self.clock.now, 0
            self.regs[CSR] &= ~CSR_COUNTFLAG
            return 0
        if offset == RVR:
            return value & 0xFF_FFFF
        if offset == ICSR:
            if value & PENDSTSET:
                self.pending.add(SYSTICK)
            if value & PENDSTCLR:
                self.pending.discard(SYSTICK)
            return 0
        if offset == AIRCR:
            if value >> 16 != VECTKEY:
                return old  # a write without the key is ignored
            if value & SYSRESETREQ:
                self.on_reset_request()
            return 0xFA05_0000 | (value & 0x700)  # PRIGROUP; SYSRESETREQ reads 0
        if offset in (CFSR, HFSR):
            return old & ~value  # write 1 to clear
        if offset == MPU_RNR:
            return value & (MPU_REGIONS - 1)
        if MPU_RBAR <= offset <= MPU_RASR + 24:
            return self._mpu_write(offset, value)
        if offset == MPU_CTRL:
            self.regs[MPU_CTRL] = value & 0x7
            self.on_mpu_change()
            return value & 0x7
        for base, kind in ((ISER, "set"), (ICER, "clear"), (ISPR, "pend"), (ICPR, "unpend")):
            if base <= offset < base + 4 * NVIC_WORDS:
                for bit in range(32):
                    irq = 32 * ((offset - base) // 4) + bit
                    if not value >> bit & 1 or irq >= IRQ_COUNT:
                        continue
                    if kind in ("set", "clear"):
                        self.enabled[irq] = kind == "set"
                    elif kind == "pend":
                        self.pending.add(IRQ_BASE + irq)
                    else:
                        self.pending.discard(IRQ_BASE + irq)
                return 0
        if IPR <= offset < IPR + 4 * ((IRQ_COUNT + 3) // 4) or offset in (SHPR1, SHPR2, SHPR3):
            return value & 0xF0F0_F0F0  # the 4 implemented bits of each priority byte
        if offset == VTOR:
            return value & 0xFFFF_FF80
        return value

    def _mpu_write(self, offset: int, value: int) -> int:
        if (offset - MPU_RBAR) % 8 == 0:  # RBAR or an alias: VALID selects the region to write
            if value & 0x10:
                self.regs[MPU_RNR] = value & (MPU_REGIONS - 1)
            self.mpu_rbar[self.regs[MPU_RNR]] = value & 0xFFFF_FFE0
        else:
            self.mpu_rasr[self.regs[MPU_RNR]] = value
        self.on_mpu_change()
        return value

    def _mpu_read(self, offset: int) -> int:
        n = self.regs[MPU_RNR]
        return (self.mpu_rbar[n] | n) if (offset - MPU_RBAR) % 8 == 0 else self.mpu_rasr[n]
