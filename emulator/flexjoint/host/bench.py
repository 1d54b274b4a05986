"""``flexjoint bench``: the firmware's budget on Cortex-M4F, measured by commands anyone can rerun.

    flexjoint bench                 # build (presets cortex-m4f and release), measure, report
    flexjoint bench --no-build      # measure the existing builds
    flexjoint bench --json out.json # the figures as JSON too

Everything runs the benchmark ``firmware/ports/qemu-mps2/bench.c`` (the ``lab`` scenario's drive
settings on a synthetic integer sensor sequence), once built for Cortex-M4F and run under QEMU
(machine mps2-an386, semihosting) and once built for the host:

* flash and RAM: ``arm-none-eabi-size`` of ``libfj_core.a`` (the core's own code and data), of
  ``fj_size_core.elf`` minus ``fj_size_empty.elf`` (the core as a drive links it, with the libm
  and libgcc functions it pulls in) and of the QEMU image; ``sizeof(fj_loop_t)`` on Cortex-M4F
  (one drive's whole state) and the stack one step uses;
* instructions per step on Cortex-M4F: the TCG plugin ``tools/qemu-insn-count`` counts every
  executed instruction of each ``fj_controller_step`` call (entry to return address: the law
  with its three FLSs, filters, adaptive laws and saturation) and of each ``fj_loop_step`` call
  (raw sensors to volts: the law plus encoder and ADC decoding, speed estimators, reference),
  and profiles the latter by function;
* enabling the drive on Cortex-M4F (``bench.c``'s ``design=1``): the instructions of ``fj_config_check``
  and of ``fj_loop_init``, each of which designs the observer (its discretisation and steady-state
  Kalman gain), and the iterations the gain took;
* host: nanoseconds per ``fj_loop_step`` (best of several runs, processor time) and callgrind's
  instruction counts of both functions;
* authentication per frame on Cortex-M4F (``bench.c``'s ``mac=N``, docs/authentication.md): the
  instructions of SipHash-2-4 over a frame's 14 bytes (CAN ID, 8 payload bytes, 32-bit
  freshness), of ``fj_secoc_protect`` and ``fj_secoc_verify`` (the whole per-frame work) and of
  AES-128-CMAC over the same bytes (``bench_aes_cmac.c``, the comparison), each key set-up once,
  with the flash of each candidate's objects; the MACs agree between Cortex-M4F and the host;
* ARM against host: the float32 bits of every signal after every step. With the C libraries'
  ``expf``/``sinf``/``cosf``/``tanhf`` (glibc, picolibc) they may differ in the last bit, so the
  check there is a stated bound on ``u``; with ``bench_libm.c`` on both (``fj_bench_portable``)
  the bits must be identical.

Exit status: 0 when every bound holds, 1 when one does not, 2 when a tool or build fails.
"""

from __future__ import annotations

import platform
import re
import shlex
import shutil
import struct
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from flexjoint import resources

__all__ = ["BOUNDS", "BenchError", "source_root", "missing_tools", "measure", "verdicts", "report", "tick_auth_overhead"]

BOUNDS = {
    "controller_step_insns": 2500,  # issue 7: the law's step on Cortex-M4F, worst step of the run
    "loop_step_insns": 1800,  # issue 17: the loop step (law + observer + reference), worst step of the run
    "linked_core_flash_bytes": 16 * 1024,  # the core's flash as a drive links it, with libm and libgcc
    "ram_per_drive_bytes": 2 * 1024,  # issue 7: sizeof(fj_loop_t) + the core's static RAM
    "ram_with_stack_bytes": 2 * 1024,  # issue 17: the core's RAM as a drive links it + the step's stack
    "u_diff_v": 1e-3,  # ARM vs host with the C libraries' libm: |u_arm - u_host|
    "tick_p99_insns": 3000,  # issue 17: the whole enabled drive tick with E2E only, p99
    "secoc_tick_insns": 4500 - 3000,  # issue 17: a period's verifies (Sensor, SensorAux) + one protect
    "tick_auth_p99_insns": 4500,  # issue 17: the whole enabled drive tick with authentication, p99
}
"""The acceptance bounds. ``u_diff_v``: 1 mV is a sixth of one step of a 12-bit PWM over +/-12 V.
``tick_p99_insns``: the whole enabled drive tick with E2E only (bench.c ``tick=N``), p99.
``secoc_tick_insns``: the difference of issue 17's two bars on the enabled drive tick's p99, 4,500
instructions with authentication and 3,000 with E2E only: what a real-time period may spend on
verifying the frames the emulator sends in it (the Sensor frame, and every 10th period the
SensorAux: two in the periods that set the p99) and securing one (VoltageCmd). ``tick_auth_p99_insns``: the bar itself, on
the whole drive tick with a key (bench.c ``tick_auth=N``), p99; a further verdict is on what
authentication adds to the E2E-only tick's p99 (``tick_auth_overhead``), within ``secoc_tick_insns``."""

ARM_PRESET, HOST_PRESET = "cortex-m4f", "release"
DEFAULT_STEPS = 5000
CLOCK_HZ = 170e6  # the STM32G474's clock (firmware/ports/stm32g4): instructions to milliseconds, at best
MAC_FRAMES = 200  # frames per authentication candidate (every one costs the same: no data-dependent branch)
REQUIRED_TOOLS = ("arm-none-eabi-gcc", "qemu-system-arm")
OTHER_TOOLS = ("cmake", "ninja", "cc", "arm-none-eabi-size", "arm-none-eabi-nm", "arm-none-eabi-objdump")
PORT = "firmware/ports/qemu-mps2"
PLUGIN_SRC = "tools/qemu-insn-count/insn_count.c"
PLUGIN = "build/qemu-insn-count/libinsn_count.so"
LOG_DIR = "build/bench"
HOST_REPEAT = 20
FNV_OFFSET, FNV_PRIME = 2166136261, 16777619
# Undefined symbols that would mean double arithmetic in the core: AEABI/libgcc double helpers, or
# a libm function called without its f suffix.
_DOUBLE_HELPER = re.compile(r"^__aeabi_(d[a-z0-9]+|f2d|i2d|ui2d|l2d|ul2d)$|^__\w*df\d?$")
_DOUBLE_LIBM = frozenset(
    "sin cos tan asin acos atan atan2 sinh cosh tanh exp exp2 expm1 log log10 log1p log2 pow sqrt "
    "cbrt hypot fabs floor ceil round trunc fmod ldexp frexp modf fmin fmax".split()
)


class BenchError(RuntimeError):
    """A tool is missing or a build or run failed; the message names the command."""


def source_root() -> Path:
    """The checkout this package runs from (``flexjoint bench`` needs the sources, not a wheel)."""
    root = resources.source_root()
    if root is None or not (root / PORT / "bench.c").exists():
        raise BenchError(
            f"flexjoint bench runs from a source checkout (no {PORT}/bench.c under {root}); install with `pip install -e .`"
        )
    return root


def missing_tools(tools: Sequence[str] = REQUIRED_TOOLS) -> list[str]:
    return [t for t in tools if shutil.which(t) is None]


class _Runner:
    """Runs commands from the checkout's root and keeps them, as a shell would take them."""

    def __init__(self, root: Path, log: Callable[[str], None]) -> None:
        self.root = root
        self.log = log
        self.commands: list[str] = []

    def run(self, cmd: Sequence[str], *, check: bool = True, quiet: bool = False) -> subprocess.CompletedProcess[str]:
        line = shlex.join(cmd)
        if line not in self.commands:
            self.commands.append(line)
        if not quiet:
            self.log(f"$ {line}")
        proc = subprocess.run(
            list(cmd),
            cwd=self.root,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            check=False,
        )
        if check and proc.returncode != 0:
            tail = "\n".join(proc.stdout.splitlines()[-25:])
            raise BenchError(f"`{line}` failed with exit status {proc.returncode}:\n{tail}")
        return proc


# --------------------------------------------------------------------------------------------------
# builds


def _build(r: _Runner) -> None:
    r.run(["cmake", "--preset", ARM_PRESET])
    r.run(
        [
            "cmake",
            "--build",
            "--preset",
            ARM_PRESET,
            "--target",
            "fj_core",
            "fj_bench",
            "fj_bench_portable",
            "fj_size_core",
            "fj_size_empty",
        ]
    )
    r.run(["cmake", "--preset", HOST_PRESET])
    r.run(["cmake", "--build", "--preset", HOST_PRESET, "--target", "fj_bench", "fj_bench_portable"])
    (r.root / PLUGIN).parent.mkdir(parents=True, exist_ok=True)
    r.run(["cc", "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-o", PLUGIN, PLUGIN_SRC])


def _arm_dir() -> str:
    return f"build/{ARM_PRESET}"


def _arm_elf(name: str) -> str:
    return f"{_arm_dir()}/{PORT}/{name}.elf"


def _host_exe(name: str) -> str:
    return f"build/{HOST_PRESET}/{PORT}/{name}"


# --------------------------------------------------------------------------------------------------
# running the bench


def _qemu(elf: str, args: Sequence[str], plugin_args: str | None = None, log_file: str | None = None) -> list[str]:
    semi = ",".join(["enable=on", "target=native", "arg=fj_bench", *(f"arg={a}" for a in args)])
    cmd = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-semihosting-config", semi]
    if plugin_args is not None:
        cmd += ["-plugin", f"{PLUGIN},{plugin_args}", "-d", "plugin", "-D", str(log_file)]
    return cmd + ["-kernel", elf]


def _parse_bench(text: str) -> dict[str, Any]:
    """The bench's "key value" lines; ``sig`` lines into ``signals``, ``trace`` lines into ``trace``."""
    out: dict[str, Any] = {}
    signals: dict[str, int] = {}
    trace: list[list[int]] = []
    for line in text.splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[0] == "trace":
            trace.append([int(p, 16) for p in parts[2:]])
        elif len(parts) == 3 and parts[0] == "sig":
            signals[parts[1]] = int(parts[2], 16)
        elif len(parts) == 2:
            out[parts[0]] = parts[1]
    if "u_hash" not in out:
        raise BenchError("the bench printed no result:\n" + "\n".join(text.splitlines()[-15:]))
    out["signals"] = signals
    out["trace"] = trace
    return out


def _run_bench(r: _Runner, arm: bool, name: str, args: Sequence[str]) -> dict[str, Any]:
    cmd = _qemu(_arm_elf(name), args) if arm else [_host_exe(name), *args]
    proc = r.run(cmd, check=False)
    res = _parse_bench(proc.stdout)
    res["exit_status"] = proc.returncode
    return res


_COMPARED = ("config_hash", "errors", "saturated_steps", "u_hash", "signals_hash")


def _same_bits(a: dict[str, Any], b: dict[str, Any]) -> bool:
    return all(a.get(k) == b.get(k) for k in _COMPARED) and a["signals"] == b["signals"]


def _f32(bits: int) -> float:
    return float(struct.unpack("<f", struct.pack("<I", bits))[0])


def _lab_config_hash() -> str | None:
    """FNV-1a of every parameter of the lab scenario's configuration, as bench.c computes it."""
    try:
        from flexjoint import core
        from flexjoint.runs import scenario

        cfg = scenario.load("lab").drive_config()
        h = FNV_OFFSET
        for name in core.params():
            word = struct.unpack("<I", struct.pack("<f", cfg.get(name)))[0]
            h = ((h ^ word) * FNV_PRIME) & 0xFFFFFFFF
        return f"0x{h:08x}"
    except (FileNotFoundError, OSError):  # the Python package's C core is not built
        return None


# --------------------------------------------------------------------------------------------------
# sizes


def _size_rows(r: _Runner, args: Sequence[str]) -> list[tuple[int, int, int, str]]:
    proc = r.run(["arm-none-eabi-size", *args], quiet=True)
    rows = []
    for line in proc.stdout.splitlines()[1:]:
        p = line.split(None, 5)
        if len(p) == 6 and p[0].isdigit():
            rows.append((int(p[0]), int(p[1]), int(p[2]), p[5]))
    return rows


def _library(r: _Runner, lib: str) -> tuple[dict[str, int], tuple[int, int, int]]:
    """A static library of the Cortex-M4F build: text + data of each object, largest first, and the
    library's (text, data, bss)."""
    rows = _size_rows(r, ["-t", lib])
    objects = {Path(n.split(" ")[0]).name.removesuffix(".c.obj"): t + d for t, d, _, n in rows if "(TOTALS)" not in n}
    text, data, bss, _ = next(row for row in rows if "(TOTALS)" in row[3])
    return dict(sorted(objects.items(), key=lambda kv: -kv[1])), (text, data, bss)


def _sizes(r: _Runner) -> dict[str, Any]:
    lib = f"{_arm_dir()}/firmware/libfj_core.a"
    objects, (text, data, bss) = _library(r, lib)
    protocol, (p_text, p_data, _) = _library(r, f"{_arm_dir()}/firmware/protocol/libfj_protocol.a")
    images = {
        Path(n).stem: (t, d, b)
        for t, d, b, n in _size_rows(r, [_arm_elf("fj_size_core"), _arm_elf("fj_size_empty"), _arm_elf("fj_bench")])
    }
    core_img, empty_img = images["fj_size_core"], images["fj_size_empty"]
    undefined = {
        line.split()[-1]
        for line in r.run(["arm-none-eabi-nm", "-u", lib], quiet=True).stdout.splitlines()
        if line.strip().startswith("U ")
    }
    doubles = sorted(s for s in undefined if _DOUBLE_HELPER.match(s) or s in _DOUBLE_LIBM)
    linked = _linked_extras(r)
    return {
        "core_flash_bytes": text + data,
        "core_static_ram_bytes": data + bss,
        "core_objects_flash_bytes": objects,
        "protocol_flash_bytes": p_text + p_data,
        "protocol_objects_flash_bytes": protocol,
        "linked_core_flash_bytes": (core_img[0] + core_img[1]) - (empty_img[0] + empty_img[1]),
        "linked_core_ram_bytes": (core_img[1] + core_img[2]) - (empty_img[1] + empty_img[2]),
        "linked_extras_bytes": linked,
        "qemu_image": dict(zip(("text", "data", "bss"), images["fj_bench"], strict=True)),
        "double_symbols": doubles,
    }


def _linked_extras(r: _Runner) -> dict[str, int]:
    """The largest functions and tables fj_size_core.elf has beyond fj_size_empty.elf, not in fj_core."""

    def symbols(elf: str) -> dict[int, tuple[str, int]]:
        out = r.run(["arm-none-eabi-nm", "-S", "--size-sort", elf], quiet=True).stdout
        by_addr: dict[int, tuple[str, int]] = {}
        for line in out.splitlines():
            p = line.split()
            if len(p) == 4 and p[2] in "TtRrDd":
                by_addr.setdefault(int(p[0], 16), (p[3], int(p[1], 16)))  # one name per address
        return by_addr

    core_syms = symbols(_arm_elf("fj_size_core"))
    empty_names = {name for name, _ in symbols(_arm_elf("fj_size_empty")).values()}
    lib_out = r.run(["arm-none-eabi-nm", "--defined-only", f"{_arm_dir()}/firmware/libfj_core.a"], quiet=True).stdout
    lib_names = {line.split()[-1] for line in lib_out.splitlines() if len(line.split()) == 3}
    extras = {
        name: size
        for name, size in core_syms.values()
        if name not in empty_names and name not in lib_names and name not in ("cfg", "loop")
    }
    return dict(sorted(extras.items(), key=lambda kv: -kv[1])[:8])


# --------------------------------------------------------------------------------------------------
# instruction counts


def _symbol(r: _Runner, elf: str, name: str) -> int:
    for line in r.run(["arm-none-eabi-nm", elf], quiet=True).stdout.splitlines():
        p = line.split()
        if len(p) == 3 and p[2] == name:
            return int(p[0], 16) & ~1
    raise BenchError(f"{elf} has no symbol {name}")


def _call_return_address(r: _Runner, elf: str, caller: str, callee: str) -> int:
    """Address after the one ``bl callee`` in ``caller`` (Thumb-2 BL is 4 bytes)."""
    out = r.run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", elf], quiet=True).stdout
    inside, calls = False, []
    for line in out.splitlines():
        if re.match(r"^[0-9a-f]+ <", line):
            inside = line.endswith(f"<{caller}>:")
            continue
        m = re.match(rf"^\s*([0-9a-f]+):\s+bl\s+[0-9a-f]+ <{re.escape(callee)}>", line)
        if inside and m:
            calls.append(int(m.group(1), 16) + 4)
    if len(calls) != 1:
        raise BenchError(f"expected one `bl {callee}` in {caller} of {elf}, found {len(calls)}")
    return calls[0]


def _stats(values: Sequence[int]) -> dict[str, float]:
    return {"mean": sum(values) / len(values), "min": min(values), "max": max(values), "first": values[0], "n": len(values)}


def _windows(log: Path) -> tuple[list[int], dict[str, int]]:
    windows, profile = [], {}
    for line in log.read_text().splitlines():
        p = line.split()
        if p[:2] == ["insn-count", "window"]:
            windows.append(int(p[2]))
        elif p[:2] == ["insn-count", "symbol"]:
            profile[p[2]] = int(p[3])
    return windows, profile


def _count_insns(r: _Runner, steps: int) -> dict[str, Any]:
    elf = _arm_elf("fj_bench")
    logs = r.root / LOG_DIR
    logs.mkdir(parents=True, exist_ok=True)
    mark = _symbol(r, elf, "fj_bench_mark")
    entry = _symbol(r, elf, "fj_controller_step")
    ret = _call_return_address(r, elf, "fj_loop_step", "fj_controller_step")
    args = [f"steps={steps}"]

    loop_log = f"{LOG_DIR}/insn-loop-step.log"
    r.run(_qemu(elf, args, f"mark=0x{mark:x},profile=1", loop_log))
    windows, profile = _windows(r.root / loop_log)
    if len(windows) != steps + 1:
        raise BenchError(f"{loop_log}: {len(windows)} windows, expected {steps + 1}")
    empty = windows[0]  # two marks in a row: what the bracketing costs
    loop_step = [w - empty for w in windows[1:]]

    ctrl_log = f"{LOG_DIR}/insn-controller-step.log"
    out = _parse_bench(r.run(_qemu(elf, args, f"open=0x{entry:x},close=0x{ret:x}", ctrl_log)).stdout)
    ctrl, _ = _windows(r.root / ctrl_log)
    if len(ctrl) != steps:
        raise BenchError(f"{ctrl_log}: {len(ctrl)} windows, expected {steps}")
    for name in ("run", "run.constprop.0", "run.constprop.1", "fj_bench_mark"):
        profile.pop(name, None)  # the bracketing, not the step
    per_step = {k: v / steps for k, v in sorted(profile.items(), key=lambda kv: -kv[1])}
    return {
        "controller_step_insns": _stats(ctrl),
        "loop_step_insns": _stats(loop_step),
        "bracket_insns": empty,
        "profile_insns_per_step": per_step,
        "stack_bytes": int(str(out["stack_bytes"])),
    }


def _percentile(values: Sequence[int], q: int) -> int:
    """The q-th percentile (0..100) by the nearest-rank method: a value that occurred."""
    ordered = sorted(values)
    rank = -(-len(ordered) * q // 100)  # ceil(n q / 100)
    return ordered[max(0, min(len(ordered) - 1, rank - 1))]


def _lab_bus_mv() -> int:
    """The bus voltage the emulator's SensorAux frames carry in the lab scenario
    (``actuator.supply_v``), in mV: the wire's resolution."""
    from flexjoint.runs import scenario

    return round(scenario.load("lab").actuator.supply_v * 1000)


def _count_tick_insns(r: _Runner, periods: int, auth: bool = False, lockstep: bool = False) -> dict[str, Any]:
    """bench.c tick=N (E2E only, a drive without a key) or tick_auth=N (with a key: every frame in
    verified, VoltageCmd and Heartbeat secured) under the counting plugin: one window per enabled
    period of the whole drive, with the frames the emulator sends in that period
    (``timing.period_frames``: Sensor, SensorAux every ``AUX_DIVIDER``-th, Sync in lockstep)."""
    from flexjoint.plant.timing import AUX_DIVIDER, period_frames

    elf = _arm_elf("fj_bench")
    (r.root / LOG_DIR).mkdir(parents=True, exist_ok=True)
    mark = _symbol(r, elf, "fj_bench_mark")
    mode = "tick_auth" if auth else "tick"
    args = [f"{mode}={periods}", f"bus_mv={_lab_bus_mv()}", *(["lockstep=1"] if lockstep else [])]
    log = f"{LOG_DIR}/insn-{mode.replace('_', '-')}{'-lockstep' if lockstep else ''}.log"
    out = _parse_ints(r.run(_qemu(elf, args, f"mark=0x{mark:x},profile=1", log)).stdout, "tick_enabled", "drive tick")
    windows, profile = _windows(r.root / log)
    frames_in = sum(len(period_frames(k, lockstep)) for k in range(periods))
    if (
        len(windows) != periods + 1
        or out.get("tick_enabled") != 1
        or out.get("tick_bad_mac", 0) != 0
        or out.get("tick_frames_in") != frames_in
    ):
        raise BenchError(
            f"{log}: {len(windows)} windows (expected {periods + 1}), enabled {out.get('tick_enabled')}, "
            f"bad MACs {out.get('tick_bad_mac')}, frames in {out.get('tick_frames_in')} (expected {frames_in})"
        )
    ticks = [w - windows[0] for w in windows[1:]]
    for name in [n for n in profile if n == "fj_bench_mark" or n.startswith("run_tick")]:
        profile.pop(name)  # the bracketing and the port's loop over the period's frames
    return {
        "periods": periods,
        "lockstep": lockstep,
        "aux_divider": AUX_DIVIDER,
        "frames_in": frames_in,
        "frames_out": out["tick_frames_out"],
        "tick_insns": {**_stats(ticks), "p50": _percentile(ticks, 50), "p99": _percentile(ticks, 99)},
        "profile_insns_per_tick": {k: v / periods for k, v in sorted(profile.items(), key=lambda kv: -kv[1])[:12]},
    }


def _count_design_insns(r: _Runner) -> dict[str, Any]:
    """bench.c design=1 under the counting plugin: the core's work when the drive is enabled."""
    elf = _arm_elf("fj_bench")
    (r.root / LOG_DIR).mkdir(parents=True, exist_ok=True)
    mark = _symbol(r, elf, "fj_bench_mark")
    log = f"{LOG_DIR}/insn-design.log"
    out = _parse_ints(r.run(_qemu(elf, ["design=1"], f"mark=0x{mark:x}", log)).stdout, "design_iterations", "observer design")
    windows, _ = _windows(r.root / log)
    if len(windows) != 3:
        raise BenchError(f"{log}: {len(windows)} windows, expected 3")
    return {
        "config_check_insns": windows[1] - windows[0],
        "loop_init_insns": windows[2] - windows[0],
        "iterations": out["design_iterations"],
    }


# --------------------------------------------------------------------------------------------------
# authentication per frame

_MAC_PASSES = ("siphash24", "secoc_protect", "secoc_verify", "aes_cmac", "siphash24_words")


def _count_mac_insns(r: _Runner, frames: int) -> dict[str, Any]:
    """bench.c mac=N under the counting plugin: the key set-ups, then N windows per candidate."""
    elf = _arm_elf("fj_bench")
    (r.root / LOG_DIR).mkdir(parents=True, exist_ok=True)
    mark = _symbol(r, elf, "fj_bench_mark")
    log = f"{LOG_DIR}/insn-mac.log"
    args = [f"mac={frames}"]
    arm = _parse_mac(r.run(_qemu(elf, args, f"mark=0x{mark:x}", log)).stdout)
    windows, _ = _windows(r.root / log)
    if len(windows) != 3 + len(_MAC_PASSES) * frames:
        raise BenchError(f"{log}: {len(windows)} windows, expected {3 + len(_MAC_PASSES) * frames}")
    empty = windows[0]
    per_frame = {
        name: _stats([w - empty for w in windows[3 + i * frames : 3 + (i + 1) * frames]]) for i, name in enumerate(_MAC_PASSES)
    }
    host = _parse_mac(r.run([_host_exe("fj_bench"), *args]).stdout)
    verified = _frames_per_tick()
    return {
        "frames": frames,
        "message_bytes": 14,
        "setup_insns": {"siphash24": windows[1] - empty, "aes_cmac": windows[2] - empty},
        "per_frame_insns": per_frame,
        "verified_per_tick": verified,
        "tick_insns": verified * per_frame["secoc_verify"]["max"] + per_frame["secoc_protect"]["max"],
        "flash_bytes": _mac_flash(r),
        "state_bytes": {"fj_secoc_rx_t": arm["sizeof_fj_secoc_rx_t"], "bench_cmac_t": arm["sizeof_bench_cmac_t"]},
        "verified": {"arm": arm["secoc_verified"], "host": host["secoc_verified"]},
        "words_differ": {"arm": arm["siphash_words_differ"], "host": host["siphash_words_differ"]},
        "same_on_host": all(arm[k] == host[k] for k in ("siphash_hash", "cmac_hash")),
    }


def _frames_per_tick() -> int:
    """The most frames the drive verifies in one real-time period: those the emulator sends in it
    (``timing.period_frames``: Sensor, and SensorAux every ``AUX_DIVIDER``-th period)."""
    from flexjoint.plant.timing import AUX_DIVIDER, period_frames

    return max(len(period_frames(k, lockstep=False)) for k in range(AUX_DIVIDER))


def _parse_ints(text: str, required: str, what: str) -> dict[str, Any]:
    """The bench's "key integer" lines; ``required`` must be among them."""
    out: dict[str, Any] = {}
    for line in text.splitlines():
        p = line.split()
        if len(p) == 2:
            out[p[0]] = int(p[1], 0)
    if required not in out:
        raise BenchError(f"the bench printed no {what} result:\n" + "\n".join(text.splitlines()[-15:]))
    return out


def _parse_mac(text: str) -> dict[str, Any]:
    return _parse_ints(text, "secoc_verified", "authentication")


def _mac_flash(r: _Runner) -> dict[str, int]:
    """text + data of each object in the Cortex-M4F build (arm-none-eabi-size): the library's primitive
    and freshness manager, and the bench program's AES-CMAC."""
    lib = f"{_arm_dir()}/firmware/protocol/libfj_protocol.a"
    objs = {
        "fj_siphash": lib,
        "fj_secoc": lib,
        "bench_aes_cmac": f"{_arm_dir()}/{PORT}/CMakeFiles/fj_bench.dir/bench_aes_cmac.c.obj",
    }
    sizes: dict[str, int] = {}
    for path in sorted(set(objs.values())):
        for t, d, _, name in _size_rows(r, [path]):
            obj = Path(name.split(" ")[0]).name.removesuffix(".c.obj")
            if obj in objs:
                sizes[obj] = t + d
    missing = sorted(set(objs) - set(sizes))
    if missing:
        raise BenchError(f"arm-none-eabi-size found no {', '.join(missing)} in the {ARM_PRESET} build")
    return sizes


# --------------------------------------------------------------------------------------------------
# host


def _host_timing(r: _Runner, steps: int) -> dict[str, Any]:
    out = _parse_bench(r.run([_host_exe("fj_bench"), f"steps={steps}", "time=1", f"repeat={HOST_REPEAT}"]).stdout)
    res: dict[str, Any] = {"ns_per_loop_step": float(str(out["host_ns_per_step"])), "machine": platform.machine()}
    if shutil.which("valgrind") is None:
        res["callgrind"] = "skipped: valgrind is not installed"
        return res
    for fn in ("fj_loop_step", "fj_controller_step"):
        proc = r.run(
            [
                "valgrind",
                "--tool=callgrind",
                f"--callgrind-out-file={LOG_DIR}/callgrind.{fn}.out",
                f"--toggle-collect={fn}",
                _host_exe("fj_bench"),
                f"steps={steps}",
            ]
        )
        m = re.search(r"Collected\s*:\s*(\d+)", proc.stdout)
        if m is None:
            raise BenchError("callgrind printed no 'Collected' count")
        res[f"callgrind_{fn}_insns"] = int(m.group(1)) / steps
    return res


# --------------------------------------------------------------------------------------------------
# ARM against host


def _compare(r: _Runner, steps: int) -> dict[str, Any]:
    trace = [f"steps={steps}", "trace=1"]
    arm, host = _run_bench(r, True, "fj_bench", trace), _run_bench(r, False, "fj_bench", trace)
    arm_p = _run_bench(r, True, "fj_bench_portable", [f"steps={steps}"])
    host_p = _run_bench(r, False, "fj_bench_portable", [f"steps={steps}"])
    res: dict[str, Any] = {
        "exit_status": {
            "arm": arm["exit_status"],
            "host": host["exit_status"],
            "arm_portable": arm_p["exit_status"],
            "host_portable": host_p["exit_status"],
        },
        "errors": {"arm": int(str(arm["errors"])), "host": int(str(host["errors"]))},
        "config_hash": {"arm": arm["config_hash"], "host": host["config_hash"], "lab_scenario": _lab_config_hash()},
        "sizeof_fj_loop_t": {"arm": int(str(arm["sizeof_fj_loop_t"])), "host": int(str(host["sizeof_fj_loop_t"]))},
        "saturated_steps": int(str(arm["saturated_steps"])),
        "portable_identical": _same_bits(arm_p, host_p),
        "system_identical": _same_bits(arm, host),
    }
    ua = [row[0] for row in arm["trace"]]
    uh = [row[0] for row in host["trace"]]
    if len(ua) != steps or len(uh) != steps:
        raise BenchError(f"trace: {len(ua)} (ARM) and {len(uh)} (host) steps, expected {steps}")
    diffs = [abs(_f32(a) - _f32(h)) for a, h in zip(ua, uh, strict=True)]
    res["u_max_abs_diff_v"] = max(diffs)
    res["u_steps_differing"] = sum(a != h for a, h in zip(ua, uh, strict=True))
    res["first_difference"] = None if res["system_identical"] else _first_difference(r, arm, host, ua, uh)
    return res


def _first_difference(
    r: _Runner, arm: dict[str, Any], host: dict[str, Any], ua: Sequence[int], uh: Sequence[int]
) -> dict[str, Any]:
    """The first step where any signal differs, and the first signal (in fj_signals.h order) there."""
    step = next((k for k, (a, h) in enumerate(zip(ua, uh, strict=True)) if a != h), len(ua) - 1)
    args = [f"steps={step + 1}", "trace=2"]
    a_rows = _run_bench(r, True, "fj_bench", args)["trace"]
    h_rows = _run_bench(r, False, "fj_bench", args)["trace"]
    names = ["u", *arm["signals"]]
    for k, (ra, rh) in enumerate(zip(a_rows, h_rows, strict=True)):
        for i, (va, vh) in enumerate(zip(ra, rh, strict=True)):
            if i > 0 and va != vh:
                return {
                    "step": k,
                    "signal": names[i],
                    "arm": f"0x{va:08x}",
                    "host": f"0x{vh:08x}",
                    "arm_value": _f32(va),
                    "host_value": _f32(vh),
                }
    return {"step": step, "signal": "u"}


# --------------------------------------------------------------------------------------------------


def measure(
    root: Path | None = None, steps: int = DEFAULT_STEPS, build: bool = True, log: Callable[[str], None] = lambda s: None
) -> dict[str, Any]:
    """Builds (unless ``build`` is false), runs every measurement, returns the figures."""
    root = source_root() if root is None else root
    missing = missing_tools(REQUIRED_TOOLS + OTHER_TOOLS)
    if missing:
        raise BenchError(
            f"missing tools: {', '.join(missing)} (Debian: gcc-arm-none-eabi picolibc-arm-none-eabi "
            "qemu-system-arm cmake ninja-build build-essential)"
        )
    if steps < 1:
        raise BenchError("--steps must be at least 1")
    r = _Runner(root, log)
    if build:
        _build(r)
    for path in (_arm_elf("fj_bench"), _host_exe("fj_bench"), PLUGIN):
        if not (root / path).exists():
            raise BenchError(f"{path} is not built (run without --no-build)")
    figures: dict[str, Any] = {"scenario": "lab", "steps": steps}
    figures["sizes"] = _sizes(r)
    figures["arm"] = _count_insns(r, steps)
    figures["mac"] = _count_mac_insns(r, MAC_FRAMES)
    figures["tick"] = _count_tick_insns(r, steps)
    figures["design"] = _count_design_insns(r)
    figures["tick_auth"] = _count_tick_insns(r, steps, auth=True)
    figures["tick_lockstep"] = _count_tick_insns(r, steps, lockstep=True)
    figures["tick_auth_lockstep"] = _count_tick_insns(r, steps, auth=True, lockstep=True)
    figures["compare"] = _compare(r, steps)
    figures["host"] = _host_timing(r, steps)
    figures["bounds"] = dict(BOUNDS)
    figures["commands"] = list(r.commands)
    figures["verdicts"] = [{"name": n, "ok": ok, "text": t} for n, ok, t in verdicts(figures)]
    return figures


def verdicts(f: dict[str, Any]) -> list[tuple[str, bool, str]]:
    """(name, holds, explanation) for every acceptance check."""
    s, a, c, m = f["sizes"], f["arm"], f["compare"], f["mac"]
    assert isinstance(s, dict) and isinstance(a, dict) and isinstance(c, dict) and isinstance(m, dict)
    ctrl_max = a["controller_step_insns"]["max"]
    loop_max = a["loop_step_insns"]["max"]
    ram_stack = s["linked_core_ram_bytes"] + a["stack_bytes"]
    ram = c["sizeof_fj_loop_t"]["arm"] + s["core_static_ram_bytes"]
    cfg = c["config_hash"]
    out = [
        (
            "controller_step_insns",
            ctrl_max <= BOUNDS["controller_step_insns"],
            f"fj_controller_step, worst of {f['steps']} steps: {ctrl_max} <= {BOUNDS['controller_step_insns']} instructions",
        ),
        (
            "loop_step_insns",
            loop_max <= BOUNDS["loop_step_insns"],
            f"fj_loop_step (law + observer + reference), worst of {f['steps']} steps: {loop_max} <= "
            f"{BOUNDS['loop_step_insns']} instructions",
        ),
        (
            "linked_core_flash_bytes",
            s["linked_core_flash_bytes"] <= BOUNDS["linked_core_flash_bytes"],
            f"the core as a drive links it (with libm, libgcc): {s['linked_core_flash_bytes']} <= "
            f"{BOUNDS['linked_core_flash_bytes']} B",
        ),
        (
            "ram_per_drive_bytes",
            ram <= BOUNDS["ram_per_drive_bytes"],
            f"sizeof(fj_loop_t) + static RAM of the core: {ram} <= {BOUNDS['ram_per_drive_bytes']} B",
        ),
        (
            "ram_with_stack_bytes",
            ram_stack <= BOUNDS["ram_with_stack_bytes"],
            f"the core's RAM as a drive links it + the stack of a step: {s['linked_core_ram_bytes']} + "
            f"{a['stack_bytes']} = {ram_stack} <= {BOUNDS['ram_with_stack_bytes']} B",
        ),
        (
            "no_double",
            not s["double_symbols"],
            "no double helper or double libm call in libfj_core.a"
            if not s["double_symbols"]
            else f"libfj_core.a calls {', '.join(s['double_symbols'])}",
        ),
        (
            "bench_ok",
            c["errors"] == {"arm": 0, "host": 0} and set(c["exit_status"].values()) == {0},
            f"every step FJ_OK on both machines (exit status {c['exit_status']})",
        ),
        (
            "lab_configuration",
            cfg["arm"] == cfg["host"] and cfg["lab_scenario"] in (None, cfg["arm"]),
            f"bench configuration = lab scenario: {cfg['arm']} (ARM), {cfg['host']} (host), "
            f"{cfg['lab_scenario'] or 'not checked: the Python core is not built'} (scenarios/lab.toml)",
        ),
        (
            "portable_identical",
            bool(c["portable_identical"]),
            "fj_bench_portable (same elementary functions on both): every signal after every step has the "
            "same float32 bits on Cortex-M4F and the host"
            if c["portable_identical"]
            else "fj_bench_portable: Cortex-M4F and host DIFFER although both use bench_libm.c",
        ),
        (
            "u_diff_v",
            c["u_max_abs_diff_v"] <= BOUNDS["u_diff_v"],
            f"fj_bench (picolibc vs {'glibc' if sys.platform.startswith('linux') else 'host libm'}): "
            f"max |u_arm - u_host| = {c['u_max_abs_diff_v']:.3g} V <= {BOUNDS['u_diff_v']:g} V",
        ),
        (
            "secoc_tick_insns",
            m["tick_insns"] <= BOUNDS["secoc_tick_insns"],
            f"authentication per enabled tick ({m['verified_per_tick']} x fj_secoc_verify (Sensor, SensorAux) + "
            f"fj_secoc_protect (VoltageCmd), worst of {m['frames']} frames): {m['tick_insns']} <= "
            f"{BOUNDS['secoc_tick_insns']} instructions",
        ),
        (
            "tick_p99_insns",
            f["tick"]["tick_insns"]["p99"] <= BOUNDS["tick_p99_insns"],
            f"the whole enabled drive tick with E2E only, p99 of {f['tick']['periods']} periods: "
            f"{f['tick']['tick_insns']['p99']} <= {BOUNDS['tick_p99_insns']} instructions",
        ),
        (
            "tick_auth_p99_insns",
            f["tick_auth"]["tick_insns"]["p99"] <= BOUNDS["tick_auth_p99_insns"],
            f"the whole enabled drive tick with authentication, p99 of {f['tick_auth']['periods']} periods: "
            f"{f['tick_auth']['tick_insns']['p99']} <= {BOUNDS['tick_auth_p99_insns']} instructions",
        ),
        (
            "tick_auth_overhead_insns",
            tick_auth_overhead(f) <= BOUNDS["secoc_tick_insns"],
            f"authentication on the whole enabled drive tick: p99 {f['tick_auth']['tick_insns']['p99']} with a key - "
            f"{f['tick']['tick_insns']['p99']} E2E only = {tick_auth_overhead(f)} <= {BOUNDS['secoc_tick_insns']} instructions",
        ),
        (
            "secoc_same_on_host",
            bool(m["same_on_host"])
            and m["verified"] == {"arm": m["frames"], "host": m["frames"]}
            and m["words_differ"] == {"arm": 0, "host": 0},
            f"SipHash-2-4 and AES-CMAC give the same MACs on Cortex-M4F and the host; {m['verified']['arm']} of "
            f"{m['frames']} secured frames verified OK; fj_siphash24_words = fj_siphash24 on "
            f"{m['frames'] - m['words_differ']['arm']} of {m['frames']} messages",
        ),
    ]
    return out


def tick_auth_overhead(f: dict[str, Any]) -> int:
    """What authentication adds to the whole enabled drive tick's p99 (``tick_auth`` - ``tick``)."""
    return int(f["tick_auth"]["tick_insns"]["p99"]) - int(f["tick"]["tick_insns"]["p99"])


def report(f: dict[str, Any]) -> str:
    s, a, c, h = f["sizes"], f["arm"], f["compare"], f["host"]
    assert isinstance(s, dict) and isinstance(a, dict) and isinstance(c, dict) and isinstance(h, dict)
    lines = [
        f"flexjoint bench: scenario lab, {f['steps']} steps of fj_loop_step, Cortex-M4F (QEMU mps2-an386, "
        f"preset {ARM_PRESET}) and host ({h['machine']}, preset {HOST_PRESET})",
        "",
        "commands (from the checkout's root; logs in build/bench/)",
    ]
    lines += [f"  {cmd}" for cmd in f["commands"]]

    def st(x: dict[str, float]) -> str:
        return f"mean {x['mean']:.0f}, min {x['min']}, max {x['max']}, first step {x['first']}"

    objs = ", ".join(f"{k} {v}" for k, v in list(s["core_objects_flash_bytes"].items())[:4])
    extras = ", ".join(f"{k} {v}" for k, v in list(s["linked_extras_bytes"].items())[:6])
    img = s["qemu_image"]
    prof = ", ".join(f"{k} {v:.0f}" for k, v in list(a["profile_insns_per_step"].items())[:8])
    t = f["tick"]
    ti = t["tick_insns"]
    d = f["design"]
    tprof = ", ".join(f"{k} {v:.0f}" for k, v in list(t["profile_insns_per_tick"].items())[:8])
    ta = f["tick_auth"]
    tai = ta["tick_insns"]
    taprof = ", ".join(f"{k} {v:.0f}" for k, v in list(ta["profile_insns_per_tick"].items())[:8])
    tl, tal = f["tick_lockstep"]["tick_insns"], f["tick_auth_lockstep"]["tick_insns"]
    lines += [
        "",
        "flash and RAM (arm-none-eabi-size)",
        f"  core, libfj_core.a          {s['core_flash_bytes']} B flash (text + data), {s['core_static_ram_bytes']} B "
        f"static RAM; largest: {objs}",
        f"  core as a drive links it    {s['linked_core_flash_bytes']} B flash, {s['linked_core_ram_bytes']} B RAM "
        "(fj_size_core.elf - fj_size_empty.elf: one fj_loop_t and fj_config_t, with libm and libgcc)",
        f"    beyond fj_core            {extras}",
        f"  protocol, libfj_protocol.a  {s['protocol_flash_bytes']} B flash (text + data): "
        + ", ".join(f"{k} {v}" for k, v in s["protocol_objects_flash_bytes"].items()),
        f"  one drive instance          sizeof(fj_loop_t) = {c['sizeof_fj_loop_t']['arm']} B on Cortex-M4F "
        f"({c['sizeof_fj_loop_t']['host']} B on the host); stack of a step {a['stack_bytes']} B",
        f"  QEMU image fj_bench.elf     text {img['text']}, data {img['data']}, bss {img['bss']} B",
        f"  double in the core          {', '.join(s['double_symbols']) or 'none'}",
        "",
        "instructions per step on Cortex-M4F (tools/qemu-insn-count, exact counts)",
        f"  fj_controller_step (the law, 3 FLSs, filters, adaptive laws, saturation)  {st(a['controller_step_insns'])}",
        f"  fj_loop_step (+ decoding, speed estimators, reference)                     {st(a['loop_step_insns'])}",
        f"  fj_loop_step by function (self, per step): {prof}",
        "",
        f"the whole enabled drive tick on Cortex-M4F ({t['periods']} periods in real time; a window: fj_drive_receive of the "
        f"period's frames, a Sensor and every {t['aux_divider']}th period a SensorAux ({t['frames_in']} frames in), then fj_drive_tick)",
        f"  E2E only (no key)           p50 {ti['p50']}, p99 {ti['p99']}, max {ti['max']}, mean {ti['mean']:.0f}; "
        f"{t['frames_out']} frames sent",
        f"    by function (self, per period): {tprof}",
        f"  with authentication         p50 {tai['p50']}, p99 {tai['p99']}, max {tai['max']}, mean {tai['mean']:.0f}; "
        f"{ta['frames_out']} frames sent (Sensor and SensorAux verified; VoltageCmd, Heartbeat secured)",
        f"    by function (self, per period): {taprof}",
        f"  lockstep (a Sync last too; no deadline, no bar)  E2E only p50 {tl['p50']}, p99 {tl['p99']}, max {tl['max']}; "
        f"with authentication p50 {tal['p50']}, p99 {tal['p99']}, max {tal['max']}",
        f"  issue 17's bars             p99 <= {BOUNDS['tick_p99_insns']} E2E only: "
        f"{'met' if ti['p99'] <= BOUNDS['tick_p99_insns'] else 'NOT met'}; "
        f"p99 <= {BOUNDS['tick_auth_p99_insns']} with authentication: "
        f"{'met' if tai['p99'] <= BOUNDS['tick_auth_p99_insns'] else 'NOT met'} (authentication adds {tick_auth_overhead(f)}, "
        f"within its {BOUNDS['secoc_tick_insns']}: the rest is the E2E-only tick's)",
        "",
        "enabling the drive on Cortex-M4F (the core's share: the check and the start of the loop, the observer's design in each)",
        f"  fj_config_check             {d['config_check_insns']} instructions",
        f"  fj_loop_init                {d['loop_init_insns']} instructions ({d['iterations']} iterations of the "
        f"observer's gain; {d['loop_init_insns'] / CLOCK_HZ * 1e3:.2f} ms at {CLOCK_HZ / 1e6:.0f} MHz, one instruction a cycle)",
        "",
        f"host ({h['machine']})",
        f"  fj_loop_step                {h['ns_per_loop_step']:.0f} ns (best of {HOST_REPEAT} runs, processor time)",
    ]
    if "callgrind_fj_loop_step_insns" in h:
        lines.append(
            f"  callgrind instructions      fj_loop_step {h['callgrind_fj_loop_step_insns']:.0f}, "
            f"fj_controller_step {h['callgrind_fj_controller_step_insns']:.0f} per step"
        )
    else:
        lines.append(f"  callgrind                   {h['callgrind']}")
    fd = c["first_difference"]
    lines += ["", "Cortex-M4F against host (float32 bits of every signal after every step)"]
    if c["system_identical"]:
        lines.append("  C libraries' libm           identical")
    else:
        lines.append(
            f"  C libraries' libm           differ: first at step {fd['step']} in {fd['signal']} "
            f"({fd.get('arm')} on ARM, {fd.get('host')} on the host); u differs in "
            f"{c['u_steps_differing']} of {f['steps']} steps, max |du| = {c['u_max_abs_diff_v']:.3g} V"
        )
    lines.append(f"  bench_libm.c on both        {'identical' if c['portable_identical'] else 'DIFFER'}")
    m = f["mac"]
    assert isinstance(m, dict)
    pf, fl = m["per_frame_insns"], m["flash_bytes"]

    def mac_row(name: str) -> str:
        x = pf[name]
        return f"min {x['min']}, max {x['max']}"

    lines += [
        "",
        f"authentication per frame on Cortex-M4F ({m['message_bytes']} bytes: CAN ID 2, payload 8, freshness 4; "
        f"{m['frames']} frames each; docs/authentication.md)",
        f"  SipHash-2-4 (fj_siphash24)              {mac_row('siphash24')}; key set-up {m['setup_insns']['siphash24']}; "
        f"flash {fl['fj_siphash']} B (fj_siphash.c)",
        f"  the same as two words (fj_siphash24_words, as fj_secoc_mac calls it)  {mac_row('siphash24_words')}",
        f"  fj_secoc_protect (MAC, trailer, count)  {mac_row('secoc_protect')}",
        f"  fj_secoc_verify (freshness, MAC)        {mac_row('secoc_verify')}; state {m['state_bytes']['fj_secoc_rx_t']} B; "
        f"flash {fl['fj_secoc']} B (fj_secoc.c)",
        f"  AES-128-CMAC (bench_aes_cmac.c)         {mac_row('aes_cmac')}; key set-up {m['setup_insns']['aes_cmac']}; "
        f"flash {fl['bench_aes_cmac']} B; state {m['state_bytes']['bench_cmac_t']} B",
    ]
    lines += ["", "acceptance"]
    for _name, ok, text in verdicts(f):
        lines.append(f"  {'ok  ' if ok else 'FAIL'}  {text}")
    return "\n".join(lines)
