"""The STM32G474 port (firmware/ports/stm32g4, issue 7 item 2): the images build and are what a
flash tool and the chip will read.

The port cannot run here (no board, and QEMU has no STM32G4 model), so this checks its build: the
preset stm32g4 configures and builds both images (warnings are errors); .elf, .bin and .hex exist
and agree; the vector table starts with an initial stack pointer inside SRAM and a Thumb reset
vector inside flash, and its SysTick, FDCAN1_IT0, TIM1_BRK, TIM6_DAC and fault entries are the
port's handlers; the fault path touches no stack and the stack ends at the top of SRAM over its
guard; the two mutation targets are functions of their own; no double-precision helper is linked;
the images fit the STM32G474RE (512 KiB flash, 128 KiB SRAM).
Skipped only when arm-none-eabi-gcc is missing (CI installs it).
"""

from __future__ import annotations

import re
import shutil
import struct
import subprocess
from pathlib import Path

import pytest

from conftest import require_tools

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "build" / "stm32g4" / "firmware" / "ports" / "stm32g4"
IMAGES = ("fj-drive-stm32g4", "fj-drive-stm32g4-drive")  # HIL mode, drive mode
FLASH_ORIGIN, FLASH_SIZE = 0x08000000, 512 * 1024
SRAM_ORIGIN, SRAM_SIZE = 0x20000000, 128 * 1024
VECTOR_WORDS = 16 + 102  # ARMv7-M system exceptions, then the STM32G474's 102 interrupts
IRQ_FDCAN1_IT0, IRQ_TIM1_BRK, IRQ_TIM6_DAC = 21, 24, 54
FAULT_VECTORS = (2, 3, 4, 5, 6)  # NMI, HardFault, MemManage, BusFault, UsageFault
# The two protections the PIL mutation test removes by patching their first instruction (bx lr).
MUTATION_TARGETS = ("fj_g4_iwdg_start", "fj_g4_overcurrent_init")
DRIVE_MODE_HOOKS = ("fj_g4_encoders_read", "fj_g4_adc_read", "fj_g4_pwm_apply")
# Double precision in a linked image: the AEABI helpers (libgcc's generic names, __adddf3,
# __truncdfsf2, __floatsidf, ..., as well) and the C library's double functions.
DOUBLE_HELPER = re.compile(
    r"^__aeabi_(d[a-z0-9]+|f2d|i2d|ui2d|l2d|ul2d)$"
    r"|^__(add|sub|mul|div|neg|extend|trunc|fix|float|eq|ne|lt|le|gt|ge|unord|cmp)\w*df\w*$"
)
DOUBLE_LIBM = {"sin", "cos", "tan", "exp", "expm1", "log", "pow", "sqrt", "tanh", "floor", "ceil", "fabs", "atan2"}


@pytest.fixture(autouse=True, scope="module")
def _toolchain() -> None:
    missing = [] if shutil.which("arm-none-eabi-gcc") else ["arm-none-eabi-gcc"]
    require_tools(missing, "Debian: apt-get install gcc-arm-none-eabi picolibc-arm-none-eabi")


@pytest.fixture(scope="module")
def built() -> None:
    for cmd in (["cmake", "--preset", "stm32g4"], ["cmake", "--build", "--preset", "stm32g4"]):
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        assert done.returncode == 0, f"{' '.join(cmd)} failed:\n{done.stdout}\n{done.stderr}"


def symbols(elf: Path) -> dict[str, int]:
    text = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    table: dict[str, int] = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 3:
            table[parts[2]] = int(parts[0], 16)
    return table


def sections(elf: Path) -> dict[str, tuple[int, int]]:
    """name -> (size, address) of the loaded sections, from arm-none-eabi-size -A."""
    text = subprocess.run(["arm-none-eabi-size", "-A", "-d", str(elf)], capture_output=True, text=True, check=True).stdout
    found: dict[str, tuple[int, int]] = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1].isdigit() and parts[2].isdigit() and int(parts[2]) != 0:
            found[parts[0]] = (int(parts[1]), int(parts[2]))
    return found


def ihex_bytes(path: Path) -> dict[int, int]:
    """address -> byte of an Intel HEX file, every record's checksum checked."""
    memory: dict[int, int] = {}
    base = 0
    for line in path.read_text().split():
        assert line.startswith(":"), line
        record = bytes.fromhex(line[1:])
        assert sum(record) % 256 == 0, f"bad checksum: {line}"
        count, offset, kind, data = record[0], int.from_bytes(record[1:3], "big"), record[3], record[4:-1]
        assert len(data) == count
        if kind == 0:
            memory.update({base + offset + i: b for i, b in enumerate(data)})
        elif kind == 4:
            base = int.from_bytes(data, "big") << 16
        elif kind == 1:
            break
    return memory


@pytest.mark.parametrize("image", IMAGES)
def test_elf_bin_and_hex_exist_and_agree(built, image: str) -> None:
    elf, binary, hexfile = (OUT / f"{image}{ext}" for ext in (".elf", ".bin", ".hex"))
    for f in (elf, binary, hexfile):
        assert f.is_file() and f.stat().st_size > 0, f
    image_bytes = binary.read_bytes()
    memory = ihex_bytes(hexfile)
    assert min(memory) == FLASH_ORIGIN
    assert bytes(memory.get(FLASH_ORIGIN + i, 0) for i in range(len(image_bytes))) == image_bytes
    assert elf.read_bytes()[:4] == b"\x7fELF"


@pytest.mark.parametrize("image", IMAGES)
def test_vector_table(built, image: str) -> None:
    words = struct.unpack(f"<{VECTOR_WORDS}I", (OUT / f"{image}.bin").read_bytes()[: 4 * VECTOR_WORDS])
    sp, reset = words[0], words[1]
    assert SRAM_ORIGIN < sp <= SRAM_ORIGIN + SRAM_SIZE and sp % 8 == 0, hex(sp)
    assert reset & 1 == 1, "the reset vector must be a Thumb address (odd)"
    assert FLASH_ORIGIN <= reset < FLASH_ORIGIN + FLASH_SIZE, hex(reset)
    sym = symbols(OUT / f"{image}.elf")
    assert reset == sym["fj_g4_isr_reset"] | 1
    assert words[15] == sym["fj_g4_isr_systick"] | 1
    assert words[16 + IRQ_FDCAN1_IT0] == sym["fj_g4_isr_fdcan1_it0"] | 1
    assert words[16 + IRQ_TIM6_DAC] == sym["fj_g4_isr_tim6_dac"] | 1
    assert words[16 + IRQ_TIM1_BRK] == sym["fj_g4_isr_tim1_brk"] | 1
    assert all(words[n] == sym["fj_g4_isr_fault"] | 1 for n in FAULT_VECTORS)
    for n, vector in enumerate(words[2:], start=2):
        if n in (7, 8, 9, 10, 13):  # reserved
            assert vector == 0
        else:
            assert vector & 1 and FLASH_ORIGIN <= vector < FLASH_ORIGIN + FLASH_SIZE, (n, hex(vector))


@pytest.mark.parametrize("image", IMAGES)
def test_no_double_precision_helper_is_linked(built, image: str) -> None:
    doubles = sorted(s for s in symbols(OUT / f"{image}.elf") if DOUBLE_HELPER.match(s) or s in DOUBLE_LIBM)
    assert doubles == []


@pytest.mark.parametrize("image", IMAGES)
def test_images_fit_the_stm32g474re(built, image: str) -> None:
    found = sections(OUT / f"{image}.elf")
    in_sram = {n: s for n, (s, a) in found.items() if SRAM_ORIGIN <= a < SRAM_ORIGIN + SRAM_SIZE}
    flash_bytes = (OUT / f"{image}.bin").stat().st_size  # vectors, code, constants and .data's image
    ram_bytes = sum(in_sram.values())  # stack, .data, .bss
    assert found[".vectors"][1] == FLASH_ORIGIN
    assert flash_bytes <= FLASH_SIZE and ram_bytes <= SRAM_SIZE, (flash_bytes, ram_bytes)
    for name, (size, address) in found.items():
        region = (SRAM_ORIGIN, SRAM_SIZE) if address >= SRAM_ORIGIN else (FLASH_ORIGIN, FLASH_SIZE)
        assert region[0] <= address and address + size <= region[0] + region[1], name
    assert in_sram[".stack"] >= 4096  # the control period needs under 4 KiB (flexjoint bench)


def test_only_the_drive_mode_image_drives_a_motor(built) -> None:
    hil, drive = (symbols(OUT / f"{image}.elf") for image in IMAGES)
    assert all(hook in drive for hook in DRIVE_MODE_HOOKS)
    assert not any(hook in hil for hook in DRIVE_MODE_HOOKS)  # HIL: no PWM, encoders or ADC at all


def test_the_lab_parameters_are_compiled_in(built) -> None:
    from flexjoint.runs import scenario

    generated = (OUT / "fj_g4_config.c").read_text()  # gen_config.py, FJ_STM32G4_SCENARIO=lab
    assert "scenario lab" in generated
    lab = scenario.load("lab")
    for name in ("controller.c1", "controller.u_N", "nominal.Kt", "drive.sensor_timeout_periods"):
        assert f'{{"{name}", {float(lab[name])!r}F}},' in generated, name


def disassembly(elf: Path, function: str) -> list[str]:
    """The instructions of one function: 'mnemonic operands' per line."""
    text = subprocess.run(
        ["arm-none-eabi-objdump", "-d", f"--disassemble={function}", str(elf)], capture_output=True, text=True, check=True
    ).stdout
    return [" ".join(m.group(1).split()) for m in re.finditer(r"^\s+[0-9a-f]+:\s+(?:[0-9a-f]{4} ?){1,2}\s+(.*)$", text, re.M)]


@pytest.mark.parametrize("image", IMAGES)
def test_the_fault_path_needs_no_stack(built, image: str) -> None:
    """The stack may be what failed: the fault handler and every function it reaches (by bl or a
    tail branch) touch no stack, and the stack sits at the top of SRAM over its MPU guard."""
    elf = OUT / f"{image}.elf"
    todo, seen = ["fj_g4_isr_fault"], set()
    while todo:
        function = todo.pop()
        seen.add(function)
        code = disassembly(elf, function)
        assert code, function
        for insn in code:
            assert not re.search(r"\b(push|pop|stmdb|ldmia)\b|\bsp\b", insn), (function, insn)
            called = re.search(r"^(?:bl|b\.w|b)\s+[0-9a-f]+ <(\w+)>", insn)
            if called and called.group(1) != function and called.group(1) not in seen:
                todo.append(called.group(1))
    assert seen >= {"fj_g4_isr_fault", "fj_g4_fault_outputs_off"}
    sym = symbols(elf)
    assert sym["fj_ld_stack_top"] == SRAM_ORIGIN + SRAM_SIZE
    assert sym["fj_ld_stack_guard"] % 256 == 0 and sym["fj_ld_bss_end"] <= sym["fj_ld_stack_guard"]


def test_the_mutation_targets_are_functions_of_their_own(built) -> None:
    """fj_g4_iwdg_start and fj_g4_overcurrent_init: global functions in the drive image's symbol
    table (not inlined), each called once, so that patching its first instruction removes exactly
    that protection."""
    elf = OUT / f"{IMAGES[1]}.elf"
    table = subprocess.run(["arm-none-eabi-readelf", "-sW", str(elf)], capture_output=True, text=True, check=True).stdout
    for name in MUTATION_TARGETS:
        row = [line.split() for line in table.splitlines() if line.endswith(f" {name}")]
        assert len(row) == 1 and row[0][3:5] == ["FUNC", "GLOBAL"], (name, row)
        everything = subprocess.run(["arm-none-eabi-objdump", "-d", str(elf)], capture_output=True, text=True, check=True)
        assert len(re.findall(rf"\tbl\s+[0-9a-f]+ <{name}>", everything.stdout)) == 1, name


def configure(build: Path, *options: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["cmake", "--preset", "stm32g4", "-B", str(build), *options], cwd=ROOT, capture_output=True, text=True)


def test_the_key_option_takes_a_16_byte_file_into_the_build_tree_only(tmp_path: Path) -> None:
    """FJ_STM32G4_KEY_FILE (README.md, Authentication): a file of another size, or a key together with
    FJ_STM32G4_INSECURE=ON, is a configure error naming it; a 16-byte key becomes fj_g4_key.c in the
    build tree, mode 0600, in a build tree of mode 0700 (its object and the images hold the key too),
    and nowhere in the source tree or the cache (which holds its path only); a key file others can
    read is refused as fj-drive --key refuses it."""
    key = tmp_path / "drive.key"
    key.write_bytes(bytes(range(15)))
    key.chmod(0o600)
    build = tmp_path / "build"
    done = configure(build, f"-DFJ_STM32G4_KEY_FILE={key}")
    assert done.returncode != 0 and "15 bytes; a key file holds exactly 16" in done.stderr
    key.write_bytes(bytes(range(0xA0, 0xB0)))
    done = configure(build, f"-DFJ_STM32G4_KEY_FILE={key}", "-DFJ_STM32G4_INSECURE=ON")
    assert done.returncode != 0 and "exclude each other" in done.stderr
    key.chmod(0o644)
    done = configure(build, f"-DFJ_STM32G4_KEY_FILE={key}", "-DFJ_STM32G4_INSECURE=OFF")
    assert done.returncode != 0 and "mode 644, readable or writable by others" in done.stderr
    key.chmod(0o600)
    link = tmp_path / "link.key"  # a link to it: the file it names counts (mode 0600), as for fj-drive --key
    link.symlink_to(key)
    done = configure(build, f"-DFJ_STM32G4_KEY_FILE={link}", "-DFJ_STM32G4_INSECURE=OFF")
    assert done.returncode == 0, done.stderr
    source = build / "firmware" / "ports" / "stm32g4" / "fj_g4_key.c"
    assert source.stat().st_mode & 0o777 == 0o600
    # the key also lands in the object and the images: the whole build tree is the owner's alone
    assert build.stat().st_mode & 0o777 == 0o700
    assert "{true, false, {0xa0U, 0xa1U," in source.read_text()
    assert "a0a1a2" not in (build / "CMakeCache.txt").read_text().lower()
    assert not list((ROOT / "firmware").rglob("fj_g4_key.c"))
