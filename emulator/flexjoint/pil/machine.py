"""The STM32G474 around the image: Unicorn's Cortex-M4 executes the instructions; this module gives it
the memory map, the peripheral models (memory-mapped through Unicorn's MMIO callbacks, page by
page), the exception model of ARMv7-M and the image's time.

Memory (RM0440 "Memory and bus architecture"): 512 KiB flash at 0x08000000 (read and execute only),
128 KiB SRAM at 0x20000000, the peripherals of ``board.py`` and the System Control Space at
0xE000E000. Any other address is an unmodelled access: the run stops there with the address and the
instruction (``PilError``).

Time: lockstep, owned by the machine. The image's clock (``Clock.now``, SYSCLK cycles) advances by
``CYCLES_PER_INSTRUCTION`` per executed instruction; while the core sleeps (WFI with no interrupt to
take) it jumps to the next event of a model (a timer overflow, SysTick, a frame's arrival or the
end of a transmission). The core runs in slices that end at the next event, at most ``SLICE_MAX``
instructions each (Unicorn's instruction count), so an event is handled at the instruction it falls
on, and a register that a slice reads (SysTick's CVR, a timer's CNT) sees the time of its slice's
start: within ``SLICE_MAX`` cycles (12 us).

Exceptions (ARMv7-M "Exception model"): between slices the most urgent pending and enabled
exception whose priority is above the running one (PRIMASK clear) is entered: the basic frame is
written to the main stack (with CONTROL.FPCA the extended frame's space is taken, its FP words not
written), 8-byte aligned (xPSR bit 9); LR gets the EXC_RETURN value and PC the vector read at VTOR.
An exception is not entered inside an IT block (Unicorn does not expose ITSTATE on M-class: the core
steps past any IT instruction just before PC). The return: Unicorn's QEMU core stops on a branch to
an architectural EXC_RETURN value, so LR holds an address of ours standing for it (``RETURN_PAGE``
+ its low byte), hooked: there the exception is deactivated and the interrupted state restored as
it was at entry (Unicorn's context: what the frame holds, and the callee-saved registers a C handler
preserves), a request still high pends its interrupt again and the next pending exception is
taken at once (tail-chaining without its timing). WFI (found in the image's code) with nothing to
take puts the core to sleep: Unicorn is sent onto a sled of NOPs for the rest of its slice, whose
length there gives the instructions not executed.

Faults (ARMv7-M "Fault behavior", "Lockup"): an access to an address of the memory map where
nothing is (not the peripheral space, whose holes are unmodelled accesses) is a precise BusFault,
an undefined instruction, a coprocessor instruction with the FPU off, an invalid state or an
unaligned access a UsageFault, a BKPT (no debugger) a HardFault, an access the MPU refuses a
MemManage fault (``mpu``), a frame that cannot be stacked (outside SRAM, or refused by the MPU) a
stacking fault (STKERR, MSTKERR). A configurable fault whose handler is disabled (SHCSR) or not
above the running priority (or with PRIMASK set) escalates to HardFault (HFSR.FORCED); CFSR,
MMFAR and BFAR record it. A fault at HardFault's or NMI's priority, or one while stacking for
HardFault, is a lockup: the core stops executing (PC 0xEFFFFFFE) until a reset, the peripherals
run on, and ``on_lockup`` is told (the board: TIM1's system break when SYSCFG_CFGR2.CLL is set).
A fault found by a memory hook is taken after its slice (Unicorn does not say how far the slice
got: the slice counts as executed in full, time errs by at most ``SLICE_MAX`` cycles at a fault);
its stacked return address is the faulting instruction's (a refused MPU access: the next one).
The harness injects faults (``inject_fault``): taken at the next instruction boundary.

Reset (``reset``): a system reset (the IWDG's, SYSRESETREQ's, the pin's: ``request_reset``)
puts every model back to its reset values (each keeps what the manual says a system reset keeps:
RCC_CSR's reset flags, DBGMCU), clears the exception state and lockup, and re-enters the image at
its reset vector with the initial stack pointer (SRAM's contents kept, as on the chip);
``on_reset`` is told the source (the board: the RCC reset flag). ``resets`` lists them.

Not modelled: PSP and unprivileged thread mode, BASEPRI and FAULTMASK, SVC and PendSV, the
sleep-on-exit bit, wait states and the ART cache (in the CPI), imprecise BusFaults, the MPU's
execute-never and unprivileged permissions.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import capstone
from unicorn import (
    UC_ARCH_ARM,
    UC_ERR_INSN_INVALID,
    UC_HOOK_CODE,
    UC_HOOK_INTR,
    UC_HOOK_MEM_FETCH_UNMAPPED,
    UC_HOOK_MEM_READ,
    UC_HOOK_MEM_READ_UNMAPPED,
    UC_HOOK_MEM_WRITE,
    UC_HOOK_MEM_WRITE_PROT,
    UC_HOOK_MEM_WRITE_UNMAPPED,
    UC_MEM_FETCH_UNMAPPED,
    UC_MEM_READ_UNMAPPED,
    UC_MEM_WRITE,
    UC_MEM_WRITE_UNMAPPED,
    UC_MODE_MCLASS,
    UC_MODE_THUMB,
    UC_PROT_ALL,
    UC_PROT_EXEC,
    UC_PROT_READ,
)
from unicorn import arm_const as r
from unicorn.arm_const import UC_CPU_ARM_CORTEX_M4
from unicorn.unicorn_py3.unicorn import Uc, UcContext, UcError

from flexjoint.pil.errors import PilError
from flexjoint.pil.image import Image
from flexjoint.pil.peripherals.base import Clock, Peripheral, Unmodelled
from flexjoint.pil.peripherals.system import (
    BFARVALID,
    BUSFAULT,
    HARDFAULT,
    MEMMANAGE,
    MMARVALID,
    USAGEFAULT,
    Scs,
)

FLASH_BASE, FLASH_SIZE = 0x0800_0000, 512 * 1024
SRAM_BASE, SRAM_SIZE = 0x2000_0000, 128 * 1024
SCS_BASE = 0xE000_E000
SLED_BASE, SLED_SIZE = 0x3000_0000, 0x1_0000  # unused by the STM32G4 (reserved in its memory map)
RETURN_PAGE = 0x3001_0000  # stands for EXC_RETURN 0xFFFFFFxx: RETURN_PAGE + xx (see the module's text)
CYCLES_PER_INSTRUCTION = 1
"""One cycle per instruction: the Cortex-M4's rate for most of its instructions with the flash behind
the ART accelerator (docs/pil.md). Loads, branches, divides and wait states make a real board's CPI
higher (about 1.2 to 1.5 for this kind of code): the cycle figures are a lower bound."""
SLICE_MAX = 2048
NOP = struct.pack("<H", 0xBF00)
WFI_OPCODES = (0xBF30, 0xBF20)  # WFI, WFE (16-bit encodings)
_FRAME_REGS = (
    r.UC_ARM_REG_R0,
    r.UC_ARM_REG_R1,
    r.UC_ARM_REG_R2,
    r.UC_ARM_REG_R3,
    r.UC_ARM_REG_R12,
    r.UC_ARM_REG_LR,
    r.UC_ARM_REG_PC,
    r.UC_ARM_REG_XPSR,
)
PERIPHERAL_SPACES = ((0x4000_0000, 0x6000_0000), (0xE000_0000, 0xE010_0000))
"""The peripheral regions and the private peripheral bus: a hole there is an unmodelled access."""
LOCKUP_PC = 0xEFFF_FFFE
IACCVIOL, DACCVIOL, MSTKERR = 1 << 0, 1 << 1, 1 << 4  # CFSR: MemManage
IBUSERR, PRECISERR, STKERR = 1 << 8, 1 << 9, 1 << 12  # CFSR: BusFault
UNDEFINSTR, INVSTATE, NOCP, UNALIGNED, DIVBYZERO = 1 << 16, 1 << 17, 1 << 19, 1 << 24, 1 << 25  # UsageFault
_CPU_FAULTS = {  # Unicorn's (QEMU's) exception number -> the ARMv7-M fault it is
    1: (USAGEFAULT, UNDEFINSTR, "an undefined instruction"),
    7: (HARDFAULT, 0, "a BKPT instruction with no debugger"),
    17: (USAGEFAULT, NOCP, "a coprocessor instruction with the FPU off"),
    18: (USAGEFAULT, INVSTATE, "an instruction in an invalid state"),
    22: (USAGEFAULT, UNALIGNED, "an unaligned access"),
    23: (USAGEFAULT, DIVBYZERO, "a division by zero"),
}
_EXC_NAMES = {2: "NMI", 3: "HardFault", 4: "MemManage", 5: "BusFault", 6: "UsageFault", 11: "SVCall", 14: "PendSV", 15: "SysTick"}


class EventSource(Protocol):
    """Anything with a time behaviour: peripherals and the CAN wire."""

    def next_event(self) -> int | None: ...
    def run_events(self, now: int) -> None: ...
    def irq_levels(self) -> Mapping[int, bool]: ...


@dataclass(frozen=True)
class Region:
    """An address range served by a model: ``read(offset, size)`` and ``write(offset, size, value)``."""

    base: int
    size: int
    name: str
    read: Callable[[int, int], int]
    write: Callable[[int, int, int], None]


def exception_name(number: int) -> str:
    return _EXC_NAMES.get(number, f"IRQ {number - 16}" if number >= 16 else f"exception {number}")


class Machine:
    """The image on the emulated board. ``peripherals``: the models with registers (their base and
    size); ``regions``: other memory-mapped models (the FDCAN message RAM); ``sources``: further
    event sources (the CAN wire)."""

    def __init__(
        self,
        image: Image,
        clock: Clock,
        scs: Scs,
        peripherals: Sequence[Peripheral],
        regions: Sequence[Region] = (),
        sources: Sequence[EventSource] = (),
    ) -> None:
        self.image = image
        self.clock = clock
        self.scs = scs
        self.instructions = 0
        self.exceptions_taken = 0
        self.sleeping = False
        self._sleep_pc = 0
        self._phantom = 0  # hooked pseudo-instructions (exception returns) the count included
        self._fault: str | None = None  # an unmodelled access: the run stops
        self._pending_fault: tuple[int, int, str, int | None] | None = None  # (exception, CFSR bits, what, address)
        self._reset_request: str | None = None
        self.locked_up = False
        self.faults: list[str] = []  # every fault taken (and lockup), with its time and instruction
        self.resets: list[tuple[int, str]] = []  # (cycle, source) of each system reset
        self.on_reset: list[Callable[[str], None]] = []
        self.on_lockup: list[Callable[[], None]] = []
        self._mpu_hooks: list[int] = []
        self._contexts: list[UcContext] = []  # the interrupted contexts of the active exceptions
        self._cs = capstone.Cs(capstone.CS_ARCH_ARM, capstone.CS_MODE_THUMB | capstone.CS_MODE_MCLASS)
        self.uc = uc = Uc(UC_ARCH_ARM, UC_MODE_THUMB | UC_MODE_MCLASS)
        uc.ctl_set_cpu_model(UC_CPU_ARM_CORTEX_M4)
        check_board(image)
        uc.mem_map(FLASH_BASE, FLASH_SIZE, UC_PROT_READ | UC_PROT_EXEC)
        uc.mem_map(SRAM_BASE, SRAM_SIZE, UC_PROT_ALL)
        for seg in image.segments:
            uc.mem_write(seg.address, seg.data)
        uc.mem_map(SLED_BASE, SLED_SIZE, UC_PROT_READ | UC_PROT_EXEC)
        uc.mem_write(SLED_BASE, NOP * (SLED_SIZE // 2))
        uc.mem_map(RETURN_PAGE, 0x1000, UC_PROT_READ | UC_PROT_EXEC)
        uc.mem_write(RETURN_PAGE, NOP * 0x800)
        self.models: list[Peripheral] = [scs, *peripherals]
        scs.on_reset_request = lambda: self.request_reset("SFT")
        scs.on_mpu_change = self._mpu_changed
        all_regions = [Region(p.base, p.size, p.name, p.read, p.write) for p in (scs, *peripherals)] + list(regions)
        self._map_regions(all_regions)
        everything: list[EventSource] = [scs, *peripherals, *sources]
        self.sources = [s for s in everything if _timed(s)]  # the models with a time behaviour
        self._irq_sources = [p for p in everything if p.irq_levels()]
        uc.hook_add(UC_HOOK_CODE, self._on_exc_return, begin=RETURN_PAGE, end=RETURN_PAGE + 0xFF)
        for addr in self._wfi_addresses():
            uc.hook_add(UC_HOOK_CODE, self._on_wfi, begin=addr, end=addr)
        uc.hook_add(
            UC_HOOK_MEM_READ_UNMAPPED | UC_HOOK_MEM_WRITE_UNMAPPED | UC_HOOK_MEM_FETCH_UNMAPPED | UC_HOOK_MEM_WRITE_PROT,
            self._on_bad_access,
        )
        uc.hook_add(UC_HOOK_INTR, self._on_cpu_exception)
        self._reset_core()

    # ---- set-up ----

    def _map_regions(self, regions: Iterable[Region]) -> None:
        pages: dict[int, list[Region]] = {}
        for reg in regions:
            for page in range(reg.base & ~0xFFF, reg.base + reg.size, 0x1000):
                pages.setdefault(page, []).append(reg)
        for page, regs in pages.items():
            self.uc.mmio_map(page, 0x1000, self._mmio_read, regs, self._mmio_write, regs)

    def _wfi_addresses(self) -> list[int]:
        found = []
        for seg in self.image.segments:
            if not FLASH_BASE <= seg.address < FLASH_BASE + FLASH_SIZE:
                continue
            for off in range(0, len(seg.data) - 1, 2):
                if int.from_bytes(seg.data[off : off + 2], "little") in WFI_OPCODES:
                    found.append(seg.address + off)
        return found

    def _reset_core(self) -> None:
        """The core after reset: registers cleared, MSP and PC from the vector table (at 0x08000000:
        the flash, as the boot pins of the NUCLEO-G474RE select it)."""
        uc = self.uc
        sp = struct.unpack("<I", bytes(uc.mem_read(FLASH_BASE, 4)))[0]
        reset = struct.unpack("<I", bytes(uc.mem_read(FLASH_BASE + 4, 4)))[0]
        for reg in range(r.UC_ARM_REG_R0, r.UC_ARM_REG_R12 + 1):
            uc.reg_write(reg, 0)
        for reg in (r.UC_ARM_REG_PRIMASK, r.UC_ARM_REG_BASEPRI, r.UC_ARM_REG_FAULTMASK, r.UC_ARM_REG_CONTROL):
            uc.reg_write(reg, 0)
        uc.reg_write(r.UC_ARM_REG_MSP, sp)
        uc.reg_write(r.UC_ARM_REG_SP, sp)
        uc.reg_write(r.UC_ARM_REG_LR, 0xFFFF_FFFF)
        uc.reg_write(r.UC_ARM_REG_PC, reset | 1)

    def request_reset(self, source: str) -> None:
        """A system reset from ``source`` (an RCC_CSR flag name: IWDG, SFT, PIN), done at the end of
        the current slice or event."""
        self._reset_request = source
        self.uc.emu_stop()

    def reset(self, source: str) -> None:
        """A system reset now (see the module's text)."""
        self._reset_request = None
        for model in self.models:
            model.reset()
        self._contexts.clear()
        self._pending_fault = None
        self.sleeping = self.locked_up = False
        self._mpu_changed()
        self._reset_core()
        self.resets.append((self.clock.now, source))
        for listener in self.on_reset:
            listener(source)

    # ---- errors ----

    def where(self, pc: int | None = None) -> str:
        """``0xADDR (function+0xOFF): mnemonic operands`` of the instruction at ``pc`` (default: PC)."""
        pc = self.uc.reg_read(r.UC_ARM_REG_PC) if pc is None else pc
        try:
            code = bytes(self.uc.mem_read(pc & ~1, 4))
            insn = next(self._cs.disasm(code, pc & ~1, 1), None)
            text = f"{insn.mnemonic} {insn.op_str}".strip() if insn is not None else f"undecodable {code.hex()}"
        except UcError:
            text = "no code there"
        sym = self.image.symbol_at(pc)
        return f"0x{pc & ~1:08X}{f' ({sym})' if sym else ''}: {text}"

    def _fail(self, message: str) -> None:
        if self._fault is None:
            self._fault = f"{message}, by the instruction at {self.where()}"
        self.uc.emu_stop()

    def _on_bad_access(self, uc: Uc, access: int, address: int, size: int, value: int, _data: object) -> bool:
        what = {
            UC_MEM_READ_UNMAPPED: f"{size}-byte read",
            UC_MEM_WRITE_UNMAPPED: f"{size}-byte write of 0x{value:X}",
            UC_MEM_FETCH_UNMAPPED: "instruction fetch",
        }.get(access)
        if what is not None and not any(lo <= address < hi for lo, hi in PERIPHERAL_SPACES):
            bits = IBUSERR if access == UC_MEM_FETCH_UNMAPPED else PRECISERR | BFARVALID
            self._raise_fault(BUSFAULT, bits, f"a {what} at 0x{address:08X}, where the memory map has nothing", address)
        elif what is not None:
            self._fail(f"unmodelled access: {what} at 0x{address:08X} (no model of this address)")
        else:  # UC_MEM_WRITE_PROT: flash (and the machine's own code pages) are read and execute only
            self._fail(f"unmodelled access: {size}-byte write of 0x{value:X} to read-only memory at 0x{address:08X}")
        return False

    def _on_cpu_exception(self, uc: Uc, intno: int, _data: object) -> None:
        fault = _CPU_FAULTS.get(intno)
        if fault is None:
            self._fail(f"the core raised CPU exception {intno} (an SVC or an exception not modelled)")
            return
        self._raise_fault(fault[0], fault[1], fault[2], None)

    # ---- faults ----

    def _raise_fault(self, exception: int, cfsr_bits: int, what: str, address: int | None) -> None:
        """A fault found inside a slice: the slice stops, the fault is taken after it."""
        if self._pending_fault is None:
            self._pending_fault = (exception, cfsr_bits, what, address)
        self.uc.emu_stop()

    def set_stack_pointer(self, sp: int) -> None:
        """The harness's stack overflow: the main stack pointer moved (to its guard's edge)."""
        self.uc.reg_write(r.UC_ARM_REG_MSP, sp)
        self.uc.reg_write(r.UC_ARM_REG_SP, sp)

    def inject_fault(self, exception: int = HARDFAULT, what: str = "injected by the harness") -> None:
        """A fault as if the next instruction raised it (the harness's HardFault, MemManage, ...)."""
        self._pending_fault = (
            exception,
            {MEMMANAGE: DACCVIOL, BUSFAULT: PRECISERR, USAGEFAULT: UNDEFINSTR}.get(exception, 0),
            what,
            None,
        )

    def _take_fault(self) -> None:
        assert self._pending_fault is not None
        exception, bits, what, address = self._pending_fault
        self._pending_fault = None
        where = self.where()
        taken = self._enter_fault(exception, bits, address)
        escalated = f" (taken as {taken})" if taken != exception_name(exception) else ""
        self.faults.append(
            f"{exception_name(exception)} at {self.clock.seconds:.6f} s{escalated}: {what}, by the instruction at {where}"
        )

    def _enter_fault(self, exception: int, bits: int, address: int | None) -> str:
        """Enters the fault (or what it escalates to); returns what was entered (or "lockup")."""
        scs = self.scs
        forced = False
        if exception != HARDFAULT and (
            not scs.fault_enabled(exception)
            or scs.priority(exception) >= scs.execution_priority()
            or self.uc.reg_read(r.UC_ARM_REG_PRIMASK) & 1
        ):
            exception, forced = HARDFAULT, True
        scs.note_fault(bits, address, forced)
        if exception == HARDFAULT and scs.execution_priority() < 0:
            self._lockup("a fault at HardFault's or NMI's priority")
            return "lockup"
        self.sleeping = False
        saved = self._push_frame(exception)
        if isinstance(saved, int):  # the frame could not be stacked: the derived fault escalates
            if exception == HARDFAULT:
                self._lockup("HardFault's exception frame could not be stacked")
                return "lockup"
            scs.note_fault(MSTKERR if saved == MEMMANAGE else STKERR)
            return self._enter_fault(HARDFAULT, 0, None)
        scs.activate(exception)
        self._contexts.append(saved)
        self.exceptions_taken += 1
        return exception_name(exception)

    def _lockup(self, why: str) -> None:
        self.locked_up = True
        self.sleeping = False
        self.faults.append(f"lockup at {self.clock.seconds:.6f} s: {why}")
        self.uc.reg_write(r.UC_ARM_REG_PC, LOCKUP_PC)
        for listener in self.on_lockup:
            listener()

    # ---- the MPU ----

    def _mpu_changed(self) -> None:
        """Hooks on the regions the MPU refuses (the machine checks them; everything else runs free)."""
        for hook in self._mpu_hooks:
            self.uc.hook_del(hook)
        self._mpu_hooks = []
        if not self.scs.regs[0xD94] & 1:  # MPU_CTRL.ENABLE
            return
        if not self.scs.regs[0xD94] & 4:
            self._fail("unmodelled access: the MPU enabled without PRIVDEFENA (a map of regions for all memory)")
            return
        for region in self.scs.mpu_regions():
            if region.denies(write=True):
                self._mpu_hooks.append(
                    self.uc.hook_add(
                        UC_HOOK_MEM_READ | UC_HOOK_MEM_WRITE,
                        self._on_mpu_access,
                        begin=region.base,
                        end=region.base + region.size - 1,
                    )
                )

    def _on_mpu_access(self, uc: Uc, access: int, address: int, size: int, value: int, _data: object) -> None:
        write = access == UC_MEM_WRITE
        if self.scs.mpu_denies(address, write, self.scs.execution_priority()):
            self._raise_fault(
                MEMMANAGE,
                DACCVIOL | MMARVALID,
                f"a {size}-byte {'write' if write else 'read'} at 0x{address:08X} the MPU refuses",
                address,
            )

    def _mmio_read(self, uc: Uc, offset: int, size: int, regs: list[Region]) -> int:
        addr = self._page_address(regs, offset)
        for reg in regs:
            if reg.base <= addr < reg.base + reg.size:
                try:
                    return reg.read(addr - reg.base, size)
                except Unmodelled as err:
                    self._fail(f"unmodelled access: {size}-byte {err} (0x{addr:08X})")
                    return 0
        self._fail(f"unmodelled access: {size}-byte read at 0x{addr:08X} (no model of this address)")
        return 0

    def _mmio_write(self, uc: Uc, offset: int, size: int, value: int, regs: list[Region]) -> None:
        addr = self._page_address(regs, offset)
        for reg in regs:
            if reg.base <= addr < reg.base + reg.size:
                try:
                    reg.write(addr - reg.base, size, value)
                except Unmodelled as err:
                    self._fail(f"unmodelled access: {size}-byte {err} (0x{addr:08X})")
                return
        self._fail(f"unmodelled access: {size}-byte write of 0x{value:X} at 0x{addr:08X} (no model of this address)")

    @staticmethod
    def _page_address(regs: list[Region], offset: int) -> int:
        return (regs[0].base & ~0xFFF) + offset

    # ---- exceptions ----

    def _push_frame(self, exception: int) -> UcContext | int:
        """Exception entry (before the exception is active); returns the interrupted context
        (Unicorn's copy of the core's state), or the stacking fault when the frame cannot be stacked
        there (BUSFAULT: outside SRAM, MEMMANAGE: refused by the MPU)."""
        uc = self.uc
        saved = uc.context_save()
        r0, r1, r2, r3, r12, lr, pc, xpsr, sp, control = uc.reg_read_batch(_FRAME_REGS + (r.UC_ARM_REG_SP, r.UC_ARM_REG_CONTROL))
        extended = bool(control & 0x4)
        size = 0x68 if extended else 0x20
        frame = (sp - size) & ~7
        priority = self.scs.priority(exception)
        if not SRAM_BASE <= frame <= SRAM_BASE + SRAM_SIZE - size:
            return BUSFAULT
        if any(self.scs.mpu_denies(a, True, priority) for a in range(frame, frame + size, 4)):
            return MEMMANAGE
        xpsr = (xpsr & ~0x3FF) | (self.scs.active[-1] if self.scs.active else 0) | ((1 << 9) if (sp - size) & 4 else 0)
        words = [r0, r1, r2, r3, r12, lr, pc, xpsr]  # the extended frame's FP words: space only (see above)
        uc.mem_write(frame, struct.pack(f"<{len(words)}I", *words))
        exc_return = (0xFFFF_FFE1 if extended else 0xFFFF_FFF1) | (0 if self.scs.active else 0x8)
        vtor = self.scs.regs[0xD08]
        vector = struct.unpack("<I", bytes(uc.mem_read((vtor if vtor else FLASH_BASE) + 4 * exception, 4)))[0]
        uc.reg_write_batch(
            [
                (r.UC_ARM_REG_SP, frame),
                (r.UC_ARM_REG_LR, RETURN_PAGE + (exc_return & 0xFF)),
                (r.UC_ARM_REG_CONTROL, control & ~0x4),
            ]
        )
        uc.reg_write(r.UC_ARM_REG_PC, vector | 1)  # alone: inside a hook only this write redirects the core
        return saved

    def _take(self, in_hook: bool = False) -> bool:
        """Enters the exception to take now, if any; True if one was entered. ``in_hook``: at an
        exception return (no IT block is open there)."""
        exc = self.scs.highest_pending()
        if exc is None or self.scs.priority(exc) >= self.scs.execution_priority() or self.uc.reg_read(r.UC_ARM_REG_PRIMASK) & 1:
            return False
        while not in_hook and not self.sleeping and self._maybe_in_it_block():
            self._run_slice(1)  # not inside an IT block: step to its end
        if self.sleeping:
            self.sleeping = False
            self.uc.reg_write(r.UC_ARM_REG_PC, self._sleep_pc | 1)
        saved = self._push_frame(exc)
        if isinstance(saved, int):  # stacking failed: the interrupt stays pending, the stacking fault is taken
            sp = self.uc.reg_read(r.UC_ARM_REG_SP)
            taken = self._enter_fault(saved, MSTKERR if saved == MEMMANAGE else STKERR, None)
            self.faults.append(
                f"{exception_name(saved)} at {self.clock.seconds:.6f} s (taken as {taken}): "
                f"{exception_name(exc)}'s frame could not be stacked below SP 0x{sp:08X}"
            )
            return True
        self.scs.activate(exc)
        self._contexts.append(saved)
        self.exceptions_taken += 1
        return True

    def _maybe_in_it_block(self) -> bool:
        """Whether PC may be inside an IT block: an IT instruction (0xBFxy, mask y != 0) among the 8
        halfwords before it (Unicorn does not expose ITSTATE on M-class; a false alarm costs a step)."""
        pc = self.uc.reg_read(r.UC_ARM_REG_PC) & ~1
        if not FLASH_BASE + 16 <= pc < FLASH_BASE + FLASH_SIZE:
            return False
        before = struct.unpack("<8H", bytes(self.uc.mem_read(pc - 16, 16)))
        return any(hw & 0xFF00 == 0xBF00 and hw & 0xF for hw in before)

    def _on_exc_return(self, uc: Uc, address: int, _size: int, _data: object) -> None:
        self._phantom += 1
        exc_return = 0xFFFF_FF00 | (address & 0xFF) | 1
        if not self.scs.active:
            self._fail(f"a branch to 0x{exc_return:08X} (EXC_RETURN) in thread mode")
            return
        self.scs.deactivate()
        saved = self._contexts.pop()
        uc.context_restore(saved)  # r0-r3, r12, lr, pc, xPSR, s0-s15, FPSCR as stacked; SP as before entry
        uc.reg_write(r.UC_ARM_REG_PC, saved.reg_read(r.UC_ARM_REG_PC) | 1)
        self._latch(self._levels())
        self._take(in_hook=True)

    def _on_wfi(self, uc: Uc, address: int, _size: int, _data: object) -> None:
        exc = self.scs.highest_pending()
        if exc is not None and self.scs.priority(exc) < self.scs.execution_priority():
            uc.reg_write(r.UC_ARM_REG_PC, (address + 2) | 1)  # an interrupt is pending: WFI does not sleep
            return
        self._sleep_pc = address + 2
        uc.reg_write(r.UC_ARM_REG_PC, SLED_BASE | 1)

    # ---- time ----

    def _levels(self) -> list[tuple[int, bool]]:
        return [item for src in self._irq_sources for item in src.irq_levels().items()]

    def _latch(self, levels: Iterable[tuple[int, bool]]) -> None:
        for irq, level in levels:
            self.scs.latch(irq, level)

    def _events(self) -> int | None:
        """Handles the events due now, latches the interrupt requests; returns the next event's cycle.
        An event of one model may schedule one of another's (a comparator's output into TIM1's break
        filter): after any event ran, the sources are asked again."""
        now = self.clock.now
        ran = True
        nxt: int | None = None
        while ran:
            ran, nxt = False, None
            for src in self.sources:
                t = src.next_event()
                if t is not None and t <= now:
                    src.run_events(now)
                    ran = True
                    t = src.next_event()
                if t is not None and (nxt is None or t < nxt):
                    nxt = t
            if ran:
                nxt = self.next_event()
                ran = nxt is not None and nxt <= now
        self._latch(self._levels())
        return nxt

    def next_event(self) -> int | None:
        times = [t for t in (s.next_event() for s in self.sources) if t is not None]
        return min(times) if times else None

    def _run_slice(self, count: int) -> int:
        """Runs up to ``count`` instructions; returns how many the image executed."""
        uc = self.uc
        self._phantom = 0
        pc = uc.reg_read(r.UC_ARM_REG_PC)
        try:
            uc.emu_start(pc | 1, 0xFFFF_FFFF_FFFF, count=count)
        except UcError as err:
            if err.errno == UC_ERR_INSN_INVALID and self._pending_fault is None:
                self._pending_fault = (USAGEFAULT, UNDEFINSTR, "an undefined instruction", None)
            if self._fault is None and self._pending_fault is None:
                self._fault = f"the image stopped: {err}, at the instruction {self.where()}"
        if self._fault is not None:
            raise PilError(self._fault)
        executed = count - self._phantom
        pc = uc.reg_read(r.UC_ARM_REG_PC)
        if SLED_BASE <= pc < SLED_BASE + SLED_SIZE:
            executed -= (pc - SLED_BASE) // 2  # the NOPs run after the WFI (which counts as executed)
            self.sleeping = True
            uc.reg_write(r.UC_ARM_REG_PC, self._sleep_pc | 1)
        self.instructions += executed
        self.clock.now += executed * CYCLES_PER_INSTRUCTION
        if self._pending_fault is not None and self._reset_request is None:
            self._take_fault()
        return executed

    def run_until(self, t_end: int, stop: Callable[[], bool] = lambda: False) -> None:
        """Runs the image until cycle ``t_end`` or until ``stop()`` holds (checked after each event)."""
        while True:
            nxt = self._events()
            if self._reset_request is not None:
                self.reset(self._reset_request)
                continue
            if stop() or self.clock.now >= t_end:
                return
            if self._pending_fault is not None and not self.locked_up:
                self._take_fault()  # injected by the harness
            if not self.locked_up:
                self._take()
            horizon = t_end if nxt is None else min(nxt, t_end)
            if self.sleeping or self.locked_up:
                self.clock.now = max(self.clock.now, horizon)
                continue
            self._run_slice(max(1, min(SLICE_MAX, (horizon - self.clock.now) // CYCLES_PER_INSTRUCTION)))

    def run_to_idle(self, max_cycles: int) -> bool:
        """Runs until the core first sleeps (the end of the image's start-up); False if not within ``max_cycles``."""
        end = self.clock.now + max_cycles
        self.run_until(end, stop=lambda: self.sleeping or self.locked_up)
        return self.sleeping


def _timed(source: EventSource) -> bool:
    """Whether ``source`` has events of its own (a model without overrides ``Peripheral.next_event``)."""
    return not isinstance(source, Peripheral) or type(source).next_event is not Peripheral.next_event


def check_board(image: Image) -> None:
    """PilError unless ``image`` is for this board: every segment in the STM32G474's flash or SRAM,
    an initial stack pointer in SRAM and a Thumb reset vector in flash at 0x08000000."""
    for seg in image.segments:
        end = seg.address + len(seg.data)
        in_flash = FLASH_BASE <= seg.address and end <= FLASH_BASE + FLASH_SIZE
        if not in_flash:
            raise PilError(
                f"image {image.path}: not an STM32G474 image: a segment loads at 0x{seg.address:08X}, outside the "
                f"flash (0x{FLASH_BASE:08X}, {FLASH_SIZE // 1024} KiB) where this board's images live"
            )
    sp, reset = image.word(FLASH_BASE), image.word(FLASH_BASE + 4)
    if sp is None or reset is None or not SRAM_BASE < sp <= SRAM_BASE + SRAM_SIZE:
        raise PilError(f"image {image.path}: not an STM32G474 image: no initial stack pointer in SRAM at 0x{FLASH_BASE:08X}")
    if not reset & 1 or not FLASH_BASE <= reset < FLASH_BASE + FLASH_SIZE:
        raise PilError(f"image {image.path}: not an STM32G474 image: the reset vector 0x{reset:08X} is not Thumb code in flash")
