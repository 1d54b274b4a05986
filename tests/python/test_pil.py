"""``flexjoint pil`` (docs/pil.md): the board's image run in the machine, closed loop with the plant
emulator over the emulated FDCAN1; bad input to it (a missing, non-ARM or other board's image, an
image touching what is not modelled) ends in one line and exit status 2."""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from pathlib import Path

import pytest

from cli_checks import fails_cleanly
from flexjoint import cli
from flexjoint.pil import image as elf
from flexjoint.pil import run as pil
from flexjoint.pil.board import build
from flexjoint.pil.bus import Wire
from flexjoint.pil.errors import PilError
from flexjoint.pil.peripherals.system import IRQ_BASE, SYSTICK


def write_elf(path: Path, address: int, code: bytes, machine: int = 40) -> Path:
    """A one-segment ELF32 executable: ``code`` loaded at ``address``."""
    header = b"\x7fELF" + bytes((1, 1, 1)) + bytes(9)
    header += struct.pack("<HHIIIIIHHHHHH", 2, machine, 1, address | 1, 52, 0, 0x0500_0000, 52, 32, 1, 40, 0, 0)
    program = struct.pack("<IIIIIIII", 1, 84, address, address, len(code), len(code), 5, 4)
    path.write_bytes(header + program + code)
    return path


def stm32_image(path: Path, peripheral: int) -> Path:
    """A board image whose reset handler reads a word at ``peripheral`` (``ldr r1, [r0]``), then spins."""
    vectors = struct.pack("<II", 0x2000_1000, 0x0800_0009)
    code = struct.pack("<HHHH", 0x4801, 0x6801, 0xE7FE, 0xBF00) + struct.pack("<I", peripheral)
    return write_elf(path, 0x0800_0000, vectors + code)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p / "absent.elf", "absent.elf: No such file"),
        (lambda p: (p / "notes.txt").write_text("no ELF") and p / "notes.txt", "not an ELF file"),
        (lambda p: write_elf(p / "x86.elf", 0x0800_0000, bytes(16), machine=3), "not an ARM image (ELF machine x86)"),
        (
            lambda p: write_elf(p / "mps2.elf", 0x0, struct.pack("<II", 0x2040_0000, 0x41) + bytes(64)),
            "not an STM32G474 image: a segment loads at 0x00000000",
        ),
        (
            lambda p: stm32_image(p / "spi.elf", 0x4001_3000),
            "read at 0x40013000 (no model of this address), by the instruction at 0x0800000A: ldr r1, [r0]",
        ),
        (lambda p: stm32_image(p / "rcc.elf", 0x4002_1090), "read of RCC+0x090 (0x40021090), by the instruction at 0x0800000A"),
    ],
    ids=["missing", "not-elf", "not-arm", "other-board", "unmodelled-peripheral", "unmodelled-register"],
)
def test_bad_images_fail_cleanly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], make: Callable[[Path], Path], message: str
) -> None:
    image = make(tmp_path)
    out = tmp_path / "out"
    fails_cleanly(["pil", "lab", "--image", str(image), "--out", str(out), "--no-progress"], out, capsys, message)


def test_the_qemu_bench_image_is_not_for_this_board(tmp_path: Path) -> None:
    """An image for the mps2-an386 (QEMU's Cortex-M4F board): its vector table at 0, RAM at 0x20000000
    up to 4 MiB; refused before anything runs."""
    image = write_elf(tmp_path / "bench.elf", 0x0, struct.pack("<II", 0x2040_0000, 0x0000_0201) + bytes(512))
    with pytest.raises(PilError, match="not an STM32G474 image"):
        build(elf.load(image), 1, lambda f: None, [Wire()])


@pytest.fixture(scope="module")
def hil_image() -> Path:
    return pil.default_image("hil")  # built here when missing (preset stm32g4)


def test_the_image_boots_to_its_idle_loop(hil_image: Path) -> None:
    """From reset to main's WFI: the clock tree set to 170 MHz, SysTick at 1 kHz (priority 0), FDCAN1_IT0
    and TIM6_DAC enabled at priority 2, FDCAN1 out of initialisation with its node-1 filter, and the
    vector table's handlers reached through the machine's exception entry and return."""
    board = build(elf.load(hil_image), 22950, lambda f: None, [Wire()])
    machine = board.machine
    assert machine.run_to_idle(int(pil.BOOT_MAX_S * 170e6))
    assert board.rcc.sysclk_hz() == board.rcc.hclk_hz() == 170e6
    scs = board.scs
    assert scs.regs[0x014] == 170_000 - 1 and scs.regs[0x010] & 0x7 == 0x7 and scs.priority(SYSTICK) == 0
    assert scs.enabled[21] and scs.enabled[54] and scs.priority(IRQ_BASE + 21) == scs.priority(IRQ_BASE + 54) == 0x20
    assert not board.fdcan.regs[0x018] & 1 and board.fdcan.ram[0] == 0x2 << 30 | 0x1 << 27 | 0x020 << 16 | 0x7E0
    assert machine.exceptions_taken > 0 and scs.active == []  # SysTick ran during the boot and returned
    assert machine.sleeping and "(main+" in machine.where()  # after main's WFI


def test_the_drive_image_arms_its_protections_at_boot() -> None:
    """The drive-mode image from reset to its idle loop on the protections' models: the PLL on the
    24 MHz HSE, the IWDG started with its 10 ms window, the debugger freeze of TIM1, TIM6 and the
    IWDG, the lockup into TIM1's break (CLL), COMP3 / COMP2 over DAC3's thresholds locked into TIM1's
    BRK (active high), ADC1's injected pair (IN7 current, IN8 bus) on TIM1_TRGO armed, the offset
    calibrated at mid-scale with the bridge off, every gate input low; no fault, no reset."""
    board = build(elf.load(pil.default_image("drive")), 22950, lambda f: None, [Wire()])
    assert board.machine.run_to_idle(int(pil.BOOT_MAX_S * 170e6))
    assert board.rcc.sysclk_hz() == 170e6 and board.rcc.regs[0x0C] & 0x3 == 0x3  # PLLSRC = HSE
    assert board.iwdg.running and board.iwdg.timeout_s() == pytest.approx(0.010, rel=0.01)
    assert set(board.dbgmcu.frozen()) >= {"TIM1", "TIM6", "IWDG"} and board.syscfg.lockup_to_break()
    for n, dac_channel in ((3, 1), (2, 2)):
        csr = board.comp.regs[4 * (n - 1)]
        assert csr & 1 and csr >> 31 and csr >> 4 & 0x7 == 0b100  # EN, LOCK, INM = DAC3 channel
        assert board.tim1.regs[0x60] >> n & 1 and board.dacs["DAC3"].channel_volts(dac_channel) > 0
    assert board.tim1.regs[0x44] & (1 << 12 | 1 << 13) == 1 << 12 | 1 << 13  # BKE, BKP
    assert board.adc.regs[0x4C] >> 9 & 0x1F == 7 and board.adc.regs[0x4C] >> 15 & 0x1F == 8 and board.adc.regs[0x08] & 1 << 3
    assert board.adc.conversions > 64 and board.gates_off() and not board.tim1.regs[0x44] & 1 << 15
    assert board.machine.faults == [] and board.machine.resets == [] and board.rcc.reset_cause() == []  # RMVF


@pytest.mark.slow
def test_pil_lab_tracks_as_sim_does(hil_image: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The acceptance of issue 13's first stage: the image closes the loop on ``lab`` with an RMS error
    within 5 % of ``flexjoint sim lab``'s (the image's libm is the ARM toolchain's, so not bit for bit),
    and reports its instructions per control period."""
    assert cli.main(["sim", "lab", "--out", str(tmp_path / "sim"), "--no-progress"]) == 0
    assert cli.main(["pil", "lab", "--out", str(tmp_path / "pil"), "--no-progress"]) == 0
    assert "instructions per period" in capsys.readouterr().out
    sim = json.loads((tmp_path / "sim" / "summary.json").read_text())
    run = json.loads((tmp_path / "pil" / "summary.json").read_text())
    assert run["tracks"] and run["completed"] and run["command_timeouts"] == 0
    assert abs(run["rms_error_rad"] / sim["rms_error_rad"] - 1.0) < 0.05, (run["rms_error_rad"], sim["rms_error_rad"])
    insn = run["pil"]["instructions_per_period"]
    assert 1000 < insn["p50"] <= insn["p99"] <= insn["max"] < 170_000  # a period of the image fits its 1 ms
    assert run["pil"]["cycles_per_period_at_170mhz_us"]["max"] == pytest.approx(insn["max"] / 170.0)
    assert run["pil"]["sysclk_configured_hz"] == 170e6 and run["pil"]["late_bursts"] == 0
    assert (tmp_path / "pil" / "candump.log").read_text().count("\n") == run["frames"]["sent"] + run["frames"]["received"]
    for name in ("timeseries.npz", "run.lcm", "fig4_tracking.png"):
        assert (tmp_path / "pil" / name).exists()


@pytest.mark.slow
def test_pil_lab_drive_mode_tracks(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The drive-mode image (its encoders, current ADC and PWM wired to the plant, its own TIM6 clocking
    the loop) tracks ``lab`` within 5 % of ``flexjoint sim lab``'s RMS error."""
    assert cli.main(["sim", "lab", "--out", str(tmp_path / "sim"), "--no-progress"]) == 0
    assert cli.main(["pil", "lab", "--mode", "drive", "--out", str(tmp_path / "pil"), "--no-progress"]) == 0
    sim = json.loads((tmp_path / "sim" / "summary.json").read_text())
    run = json.loads((tmp_path / "pil" / "summary.json").read_text())
    assert run["tracks"] and run["completed"] and run["pil"]["image_mode"] == "drive"
    assert run["pil"]["image"].endswith("fj-drive-stm32g4-drive.elf")
    assert abs(run["rms_error_rad"] / sim["rms_error_rad"] - 1.0) < 0.05, (run["rms_error_rad"], sim["rms_error_rad"])
    assert 1000 < run["pil"]["instructions_per_period"]["p50"] < 170_000
