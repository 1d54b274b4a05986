"""The models of the board's protections on their own (docs/pil.md, "What is modelled"): the IWDG,
RCC_CSR's reset flags, SYSCFG and DBGMCU, the DACs and comparators into TIM1's break, TIM1's
centre-aligned counting, its trigger output into ADC1's injected conversions; and the machine's
reset, fault and lockup semantics on small hand-assembled images (Thumb encodings, ARM DDI 0403)."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from flexjoint.pil import image as elf
from flexjoint.pil.board import Board, build
from flexjoint.pil.bus import Wire
from flexjoint.pil.peripherals.adc import Adc12
from flexjoint.pil.peripherals.analog import AnalogPins, Comp, Dac
from flexjoint.pil.peripherals.base import SYSCLK_HZ, Clock, Unmodelled
from flexjoint.pil.peripherals.iwdg import LSI_HZ, Iwdg
from flexjoint.pil.peripherals.rcc import Rcc
from flexjoint.pil.peripherals.syscfg import Dbgmcu, Syscfg
from flexjoint.pil.peripherals.system import Scs
from flexjoint.pil.peripherals.timers import ADVANCED, Timer
from test_pil import write_elf

BDTR_MOE, BDTR_BKE, BDTR_BKP, BDTR_OSSI = 1 << 15, 1 << 12, 1 << 13, 1 << 10


# ---------------------------------------------------------------------------------------- IWDG


def test_iwdg_the_hal_sequence_and_its_timeout() -> None:
    """HAL_IWDG_Init: KR 0xCCCC (start), 0x5555 (unlock), PR, RLR, wait for SR = 0 (PVU, RVU busy for
    5 LSI cycles), 0xAAAA (reload); then the counter reaches 0 after (RLR + 1) x 4 x 2^PR / 32 kHz."""
    clock = Clock()
    resets: list[str] = []
    iwdg = Iwdg(0x4000_3000, clock, resets.append)
    assert [iwdg.read(off, 4) for off in (0x04, 0x08, 0x0C, 0x10)] == [0, 0xFFF, 0, 0xFFF]
    assert iwdg.next_event() is None  # not started
    iwdg.write(0x00, 4, 0xCCCC)
    assert iwdg.timeout_s() == pytest.approx(4096 * 4 / LSI_HZ)  # 512 ms from reset values
    iwdg.write(0x04, 4, 1)  # still write-protected: ignored
    assert iwdg.read(0x04, 4) == 0 and iwdg.read(0x0C, 4) == 0
    iwdg.write(0x00, 4, 0x5555)
    iwdg.write(0x04, 4, 1)  # /8
    iwdg.write(0x08, 4, 399)  # (399 + 1) x 8 / 32 kHz = 100 ms
    assert iwdg.read(0x0C, 4) == 0x3  # PVU | RVU: on their way to the LSI domain
    clock.now = 5 * SYSCLK_HZ // LSI_HZ + 1
    assert iwdg.read(0x0C, 4) == 0
    iwdg.write(0x00, 4, 0xAAAA)
    reload = clock.now
    assert iwdg.timeout_s() == pytest.approx(0.1) and iwdg.counter() == 399
    due = iwdg.next_event()
    assert due is not None and abs(due - reload - 0.1 * SYSCLK_HZ) <= SYSCLK_HZ // LSI_HZ
    clock.now = due - 1
    iwdg.run_events(clock.now)
    assert resets == [] and iwdg.counter() == 0
    clock.now = due
    iwdg.run_events(clock.now)
    assert resets == ["counter reached 0"]


def test_iwdg_a_refresh_keeps_it_quiet_and_the_window_is_enforced() -> None:
    clock = Clock()
    resets: list[str] = []
    iwdg = Iwdg(0x4000_3000, clock, resets.append)
    iwdg.write(0x00, 4, 0xCCCC)
    for _ in range(5):  # a refresh every 400 ms: the 512 ms timeout never comes
        clock.now += int(0.4 * SYSCLK_HZ)
        iwdg.run_events(clock.now)
        iwdg.write(0x00, 4, 0xAAAA)
    assert resets == [] and iwdg.reloads == 5
    iwdg.write(0x00, 4, 0x5555)
    iwdg.write(0x10, 4, 0x800)  # window: a refresh only once the counter is below 0x800
    clock.now += int(0.01 * SYSCLK_HZ)
    iwdg.run_events(clock.now)  # the window's update reloads the counter
    iwdg.write(0x00, 4, 0xAAAA)  # counter near 0xFFF, above the window
    assert resets == ["refreshed outside its window (counter above WINR)"]


# ------------------------------------------------------------------------------ RCC_CSR flags


def test_rcc_csr_reset_flags() -> None:
    """Power-on: BORRSTF and PINRSTF; a system reset keeps the flags and sets its own with PINRSTF;
    RMVF clears them; LSIRDY follows LSION."""
    rcc = Rcc(0x4002_1000, Clock())
    assert rcc.read(0x94, 4) == 0x0C00_0000 and rcc.reset_cause() == ["BOR", "PIN"]
    rcc.write(0x94, 4, 1)
    assert rcc.read(0x94, 4) == 0x0C00_0003  # LSION, LSIRDY
    rcc.write(0x94, 4, 1 << 23)  # RMVF
    assert rcc.read(0x94, 4) == 0
    rcc.reset()
    rcc.note_reset("IWDG")
    assert rcc.read(0x94, 4) == (1 << 29) | (1 << 26) and rcc.reset_cause() == ["IWDG", "PIN"]
    rcc.reset()
    rcc.note_reset("SFT")
    assert rcc.reset_cause() == ["IWDG", "SFT", "PIN"]  # the flags add up until RMVF
    rcc.write(0x94, 4, 0xFFFF_FFFF ^ (1 << 23))  # the flags are read-only
    assert rcc.reset_cause() == ["IWDG", "SFT", "PIN"]


# -------------------------------------------------------------------------- SYSCFG, DBGMCU


def test_syscfg_lock_bits_are_set_only_and_dbgmcu_records_the_freeze() -> None:
    syscfg = Syscfg(0x4001_0000, Clock())
    assert syscfg.read(0x04, 4) == 0x7C00_0001 and not syscfg.lockup_to_break()
    syscfg.write(0x1C, 4, 1)  # CLL
    syscfg.write(0x1C, 4, 0)  # cannot be cleared but by a reset
    assert syscfg.lockup_to_break() and syscfg.read(0x1C, 4) == 1
    syscfg.reset()
    assert not syscfg.lockup_to_break()
    dbg = Dbgmcu(0xE004_2000, Clock())
    assert dbg.read(0x00, 4) & 0xFFF == 0x469
    dbg.write(0x08, 4, 1 << 4 | 1 << 12)  # APB1FZR1: TIM6, IWDG
    dbg.write(0x10, 4, 1 << 11)  # APB2FZR: TIM1
    dbg.reset()  # a system reset keeps them (power-on only)
    assert dbg.frozen() == ["TIM6", "IWDG", "TIM1"]


# -------------------------------------------------------------------- DAC, COMP, TIM1 break


def _analog() -> tuple[Clock, AnalogPins, Dac, Comp, Timer]:
    clock = Clock()
    pins = AnalogPins(clock)
    dac3 = Dac("DAC3", 0x5000_1000, clock)
    comp = Comp(0x4001_0200, clock, pins, {"DAC3": dac3})
    tim1 = Timer("TIM1", 0x4001_2C00, clock, ADVANCED, break_irq=24)
    comp.on_output = lambda n, level: tim1.set_break_source(f"COMP{n}", level)
    return clock, pins, dac3, comp, tim1


def test_dac_enable_and_dhr12r1_to_the_output() -> None:
    _clock, _pins, dac, _comp, _tim1 = _analog()
    assert dac.read(0x34, 4) == 0 and dac.channel_volts(1) == 0.0
    dac.write(0x00, 4, 1)  # EN1
    assert dac.read(0x34, 4) & 1 << 11  # DAC1RDY
    dac.write(0x08, 4, 3000)  # DHR12R1: no trigger, DOR1 follows
    assert dac.read(0x2C, 4) == 3000 and dac.channel_volts(1) == pytest.approx(3.3 * 3000 / 4096)
    dac.write(0x0C, 4, 1000 << 4)  # DHR12L1
    assert dac.read(0x2C, 4) == 1000
    dac.write(0x00, 4, 1 | 1 << 1)  # TEN1, TSEL1 = 0: software trigger
    dac.write(0x08, 4, 2000)
    assert dac.read(0x2C, 4) == 1000
    dac.write(0x04, 4, 1)  # SWTRGR
    assert dac.read(0x2C, 4) == 2000 and dac.read(0x04, 4) == 0
    with pytest.raises(Unmodelled, match="wave generator"):
        dac.write(0x00, 4, 1 | 1 << 6)  # noise


def test_comp_from_its_pin_and_dac_with_polarity_and_lock() -> None:
    _clock, pins, dac, comp, _tim1 = _analog()
    dac.write(0x00, 4, 1)
    dac.write(0x08, 4, 3072)  # 2.475 V
    csr = 1 | 0b100 << 4 | 1 << 8  # COMP3: EN, INM = DAC3_CH1, INP = PC1
    comp.write(0x08, 4, csr)
    pins.set("PC1", 2.0)
    assert not comp.read(0x08, 4) & 1 << 30
    pins.set("PC1", 2.6)
    assert comp.read(0x08, 4) & 1 << 30 and comp.outputs[3]
    comp.write(0x08, 4, csr | 1 << 15)  # POLARITY: inverted
    assert not comp.outputs[3]
    comp.write(0x08, 4, csr | 1 << 31)  # LOCK
    comp.write(0x08, 4, 0)
    assert comp.read(0x08, 4) & 1 and comp.outputs[3]  # read-only until reset
    comp.reset()
    assert comp.read(0x08, 4) == 0
    with pytest.raises(Unmodelled, match="INMSEL 110"):
        comp.write(0x08, 4, 1 | 0b110 << 4)  # PF1: not modelled


def test_an_over_current_ramp_trips_tim1s_break_at_its_crossing() -> None:
    """COMP3 (PC1 against DAC3_CH1) into TIM1 BRK (AF1.BKCMP3E, BKP active high, BKF 3 = 8 cycles):
    a ramp crossing the threshold clears MOE 8 cycles after the crossing, sets BIF, requests IRQ 24;
    MOE cannot be set again while the break is active; the gates go to their idle level."""
    clock, pins, dac, comp, tim1 = _analog()
    dac.write(0x00, 4, 1)
    dac.write(0x08, 4, 2048 + 1000)  # 2.456 V
    comp.write(0x08, 4, 1 | 0b100 << 4 | 1 << 8)
    tim1.write(0x60, 4, 1 << 3)  # AF1: BKCMP3E only
    tim1.write(0x0C, 4, 1 << 7)  # DIER.BIE
    tim1.write(0x2C, 4, 4250)
    tim1.write(0x34, 4, 3000)
    tim1.write(0x20, 4, 0x55)  # CC1E, CC1NE, CC2E, CC2NE
    tim1.write(0x44, 4, 85 | BDTR_OSSI | BDTR_BKE | BDTR_BKP | 3 << 16 | BDTR_MOE)
    assert tim1.regs[0x44] & BDTR_MOE and tim1.output_duty("CH1") == pytest.approx(3000 / 4250)
    pins.set("PC1", 1.65, per_second=1000.0)  # 1 V/ms
    crossing = (3.3 * 3048 / 4096 - 1.65) / 1000.0 * SYSCLK_HZ
    t = comp.next_event()
    assert t is not None and abs(t - crossing) <= 2
    clock.now = t
    comp.run_events(t)
    assert comp.outputs[3] and tim1.regs[0x44] & BDTR_MOE  # the filter's 8 samples
    due = tim1.next_event()
    assert due == t + 8
    clock.now = due
    tim1.run_events(due)
    assert not tim1.regs[0x44] & BDTR_MOE and tim1.regs[0x10] & 1 << 7 and tim1.irq_levels()[24]
    assert tim1.breaks == 1 and tim1.output_duty("CH1") == 0.0 and tim1.output_duty("CH2N") == 0.0  # OIS = 0
    tim1.write(0x44, 4, tim1.regs[0x44] | BDTR_MOE)
    assert not tim1.regs[0x44] & BDTR_MOE  # still active: MOE stays clear


def test_tim1_centre_aligned_trgo_triggers_adc1_injected_at_the_underflow() -> None:
    """fj_g4_pwm_init's TIM1: centre-aligned, ARR 4250, RCR 1, MMS = update: TRGO once per PWM
    period (8500 cycles), at the counter's underflow (CNT 0); ADC1's injected sequence JSQ1 = IN7
    (PC1), JSQ2 = IN8 (PC2) on JEXTSEL 0 (TIM1_TRGO), rising edge, converts there."""
    clock = Clock()
    pins = AnalogPins(clock)
    adc = Adc12(0x5000_0000, clock, pins)
    tim1 = Timer("TIM1", 0x4001_2C00, clock, ADVANCED)
    tim1.trgo_listeners.append(adc.trigger)
    adc.write(0x08, 4, 0)
    adc.write(0x08, 4, 1 << 28)
    adc.write(0x08, 4, 1 << 28 | 1)  # ADEN
    adc.write(0x4C, 4, 1 | 0 << 2 | 1 << 7 | 7 << 9 | 8 << 15)  # JL = 2 conversions, JEXTEN rising
    adc.write(0x08, 4, 1 << 28 | 1 | 1 << 3)  # JADSTART: armed
    assert adc.read(0x08, 4) & 1 << 3 and adc.conversions == 0
    pins.set("PC1", 1.65)
    pins.set("PC2", 12.0 / (106.8 / 6.8))
    tim1.write(0x00, 4, 1 << 5 | 1 << 7)  # CMS = 01, ARPE
    tim1.write(0x2C, 4, 4250)
    tim1.write(0x30, 4, 1)  # RCR
    tim1.write(0x04, 4, 0b010 << 4)  # CR2.MMS = update
    tim1.write(0x14, 4, 1)  # UG (also a TRGO: not counted below, the conversions restart)
    adc.conversions, adc.injected_at = 0, []
    tim1.write(0x00, 4, tim1.read(0x00, 4) | 1)
    clock.now = 4250
    assert tim1.read(0x24, 4) == 4250  # the top of the triangle
    assert tim1.next_event() == 8500
    clock.now = 8500
    tim1.run_events(8500)
    assert tim1.read(0x24, 4) == 0 and adc.injected_at == [8500] and adc.conversions == 2
    assert adc.read(0x80, 4) == 2048 and adc.read(0x84, 4) == round(12.0 / (106.8 / 6.8) / 3.3 * 4096)
    assert adc.read(0x00, 4) & 0x60 == 0x60  # JEOC, JEOS
    assert tim1.next_event() == 17000
    with pytest.raises(Unmodelled, match="offset"):
        adc.write(0x60, 4, 1 << 31 | 7 << 26 | 2048)


# -------------------------------------------------------- the machine: reset, faults, lockup

SCB_AIRCR, BOOT_COUNT = 0xE000_ED0C, 0x2000_0100


def tiny_image(path: Path, code: bytes, hardfault: bytes = b"\xfe\xe7", sp: int = 0x2000_1000) -> Path:
    """Vectors (SP, reset at 0x40, HardFault at 0x80), the code at 0x40, the HardFault handler at 0x80."""
    vectors = struct.pack("<4I", sp, 0x0800_0041, 0x0800_0081, 0x0800_0081) + bytes(0x30)
    return write_elf(path, 0x0800_0000, vectors + code.ljust(0x40, b"\x00") + hardfault + bytes(16))


def _board(path: Path) -> Board:
    return build(elf.load(path), 22950, lambda f: None, [Wire()])


def _words(*halfwords: int) -> bytes:
    return struct.pack(f"<{len(halfwords)}H", *halfwords)


# Boot: count boots in SRAM at 0x20000100 (kept across a reset), request a software reset on the first.
BOOT_AND_RESET = _words(
    0x4B05,  # 0x40 ldr r3, [pc, #20]   (0x58: BOOT_COUNT)
    0x681A,  # 0x42 ldr r2, [r3]
    0x3201,  # 0x44 adds r2, #1
    0x601A,  # 0x46 str r2, [r3]
    0x2A01,  # 0x48 cmp r2, #1
    0xD102,  # 0x4A bne 0x52
    0x4803,  # 0x4C ldr r0, [pc, #12]   (0x5C: SCB_AIRCR)
    0x4904,  # 0x4E ldr r1, [pc, #16]   (0x60: VECTKEY | SYSRESETREQ)
    0x6001,  # 0x50 str r1, [r0]
    0xE7FE,  # 0x52 b .
    0xBF00,
    0xBF00,
) + struct.pack("<3I", BOOT_COUNT, SCB_AIRCR, 0x05FA_0004)


def _boots(board: Board) -> int:
    return int(struct.unpack("<I", bytes(board.machine.uc.mem_read(BOOT_COUNT, 4)))[0])


def test_sysresetreq_resets_the_machine_into_its_reset_vector(tmp_path: Path) -> None:
    board = _board(tiny_image(tmp_path / "sft.elf", BOOT_AND_RESET))
    board.tim6.write(0x28, 4, 99)  # a peripheral register: back to its reset value after the reset
    board.machine.run_until(10_000)
    assert _boots(board) == 2 and [s for _t, s in board.machine.resets] == ["SFT"]
    assert board.rcc.reset_cause() == ["SFT", "BOR", "PIN"] and board.tim6.read(0x28, 4) == 0
    assert "0x08000052" in board.machine.where()  # the second boot spins
    board.rcc.write(0x94, 4, 1 << 23)  # RMVF
    board.machine.request_reset("PIN")  # the reset button
    board.machine.run_until(20_000)
    assert _boots(board) == 3 and board.rcc.reset_cause() == ["PIN"]


def test_the_iwdg_resets_a_spinning_image(tmp_path: Path) -> None:
    spin_after_boot = _words(0x4B02, 0x681A, 0x3201, 0x601A, 0xE7FE, 0xBF00) + struct.pack("<I", BOOT_COUNT)
    board = _board(tiny_image(tmp_path / "spin.elf", spin_after_boot))
    iwdg = board.iwdg
    for off, value in ((0x00, 0xCCCC), (0x00, 0x5555), (0x08, 9)):  # 10 x 4 / 32 kHz = 1.25 ms
        iwdg.write(off, 4, value)
    board.machine.run_until(int(0.002 * SYSCLK_HZ))
    assert _boots(board) == 2 and [s for _t, s in board.machine.resets] == ["IWDG"]
    t_reset = board.machine.resets[0][0] / SYSCLK_HZ
    assert 1.25e-3 <= t_reset < 1.25e-3 + 2 / LSI_HZ  # the timeout (RLR arrives 5 LSI cycles after start)
    assert board.rcc.reset_cause() == ["IWDG", "BOR", "PIN"] and not iwdg.running


MARK = _words(0x4B01, 0x22AB, 0x601A, 0xE7FE) + struct.pack("<I", 0x2000_0200)  # HardFault: *0x20000200 = 0xAB; spin


def test_an_undefined_instruction_escalates_to_hardfault(tmp_path: Path) -> None:
    board = _board(tiny_image(tmp_path / "udf.elf", _words(0xBF00, 0xDE00, 0xE7FE), hardfault=MARK))
    board.machine.run_until(5000)
    scs = board.scs
    assert scs.active == [3] and scs.regs[0xD28] & 1 << 16 and scs.regs[0xD2C] & 1 << 30  # UNDEFINSTR, FORCED
    assert struct.unpack("<I", bytes(board.machine.uc.mem_read(0x2000_0200, 4)))[0] == 0xAB
    assert not board.machine.locked_up and board.machine.faults[0].startswith("UsageFault at 0.000")
    assert "(taken as HardFault): an undefined instruction, by the instruction at 0x08000042: udf #0" in board.machine.faults[0]
    frame = struct.unpack("<8I", bytes(board.machine.uc.mem_read(0x2000_1000 - 32, 32)))
    assert frame[6] == 0x0800_0042  # the stacked return address: the faulting instruction


def test_a_fault_in_hardfault_locks_the_core_up_and_cll_trips_tim1(tmp_path: Path) -> None:
    board = _board(tiny_image(tmp_path / "lock.elf", _words(0xDE00, 0xE7FE), hardfault=_words(0xDE00, 0xE7FE)))
    board.syscfg.write(0x1C, 4, 1)  # CLL
    board.tim1.write(0x44, 4, BDTR_MOE)
    board.machine.run_until(5000)
    assert board.machine.locked_up and "lockup" in board.machine.faults[-1]
    assert not board.tim1.regs[0x44] & BDTR_MOE and board.tim1.regs[0x10] & (1 << 13 | 1 << 7)  # SBIF, BIF
    insns = board.machine.instructions
    board.machine.run_until(50_000)
    assert board.machine.instructions == insns  # the core stays stopped; time goes on


def test_a_stack_overflow_without_guard_locks_up(tmp_path: Path) -> None:
    """SP 16 bytes above SRAM's bottom (the stack at the bottom of SRAM): a push reaches 0x1FFFFFF0,
    nothing there (BusFault); HardFault's frame cannot be stacked either: lockup."""
    board = _board(tiny_image(tmp_path / "ovf.elf", _words(0xB4FF, 0xE7FE), hardfault=MARK, sp=0x2000_0010))
    board.machine.run_until(5000)
    assert board.machine.locked_up and board.scs.regs[0xD28] & 1 << 9  # PRECISERR
    assert board.scs.regs[0xD38] == 0x1FFF_FFF0 or board.scs.regs[0xD38] >> 4 == 0x1FFF_FFF


def test_an_mpu_guard_catches_the_overflow_and_hardfault_runs(tmp_path: Path) -> None:
    """An MPU region with no access at the stack's bottom (0x20000000, 256 bytes), PRIVDEFENA: the push
    into it is a MemManage fault, escalated to HardFault, whose frame is stacked with the MPU off
    (HFNMIENA clear): the handler runs."""
    board = _board(tiny_image(tmp_path / "mpu.elf", _words(0xB4FF, 0xB4FF, 0xE7FE), hardfault=MARK, sp=0x2000_0120))
    scs = board.scs
    scs.write(0xD9C, 4, 0x2000_0000 | 1 << 4 | 0)  # RBAR, VALID, region 0
    scs.write(0xDA0, 4, 7 << 1 | 1)  # RASR: 256 bytes, AP = 000, enabled
    scs.write(0xD94, 4, 1 | 1 << 2)  # CTRL: ENABLE, PRIVDEFENA
    board.machine.run_until(5000)
    assert not board.machine.locked_up and scs.active == [3]
    assert scs.regs[0xD28] & (1 << 1 | 1 << 7) and scs.regs[0xD34] >> 8 == 0x2000_00  # DACCVIOL, MMARVALID, MMFAR
    assert struct.unpack("<I", bytes(board.machine.uc.mem_read(0x2000_0200, 4)))[0] == 0xAB


def test_systick_read_at_its_wrap_after_the_handler_ran() -> None:
    """A read of CVR in the cycle of a wrap whose exception was already taken sees the reload (as on
    the chip, where the handler's entry takes cycles): fj_g4_micros() stays monotonic."""
    clock = Clock()
    scs = Scs(0xE000_E000, clock)
    scs.write(0x014, 4, 170_000 - 1)
    scs.write(0x018, 4, 0)
    scs.write(0x010, 4, 0x7)
    clock.now = 170_000 - 1
    assert scs.read(0x018, 4) == 1
    clock.now = 170_000
    assert scs.read(0x018, 4) == 0  # the wrap not handled yet
    scs.run_events(clock.now)
    assert scs.read(0x018, 4) == 170_000 - 1


def test_a_ramp_trips_the_break_through_the_machine_at_its_crossing(tmp_path: Path) -> None:
    """On the board, with the core spinning: COMP3 (PC1 over DAC3_CH1) into TIM1's BRK with BKF 2 (4
    cycles), as fj_g4_overcurrent_init sets them: MOE clears 4 cycles after the ramp's crossing
    (the comparator's event schedules the filter's, in the same pass of the machine's events)."""
    board = _board(tiny_image(tmp_path / "spin.elf", _words(0xE7FE)))
    dac3, tim1 = board.dacs["DAC3"], board.tim1
    dac3.write(0x00, 4, 1)
    dac3.write(0x08, 4, 3891)
    board.comp.write(0x08, 4, 1 | 0b100 << 4 | 1 << 8)
    tim1.write(0x60, 4, 1 << 3)
    tim1.write(0x44, 4, BDTR_BKE | BDTR_BKP | 2 << 16 | BDTR_MOE)
    board.set_current_volts(1.65, per_second=660.0)  # 2000 A/s at 0.33 V/A
    crossing = (3.3 * 3891 / 4096 - 1.65) / 660.0 * SYSCLK_HZ
    board.machine.run_until(int(0.005 * SYSCLK_HZ))
    assert tim1.break_cycles and 4 <= tim1.break_cycles[0] - crossing <= 6, (tim1.break_cycles, crossing)
    assert not tim1.regs[0x44] & BDTR_MOE
