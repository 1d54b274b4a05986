"""The board's protections in the loop (issue 13): the drive-mode image (fj-drive-stm32g4-drive.elf,
as flashed) in the machine with the plant, each fault injected by the harness (``pil/harness.py``)
and the protection's reaction measured; two mutation tests show the protections are what makes
two of them pass (the function that starts each one patched to ``bx lr``).

Each session boots the image, configures and enables it over CAN (``lab`` with the settings below)
and runs ``ONSET`` periods before its injection: a few seconds each, most of them the observer's
gains computed at ENABLE. The sessions are cached: the tests and the fault matrix's section
(``test_pil_fault_matrix_section_is_current``, docs/fault-matrix.md "On the board (processor in
the loop)") share them. Regenerate that section with

    FJ_UPDATE_DOCS=1 .venv/bin/python -m pytest -m slow tests/python/test_pil_faults.py
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from flexjoint.can import protocol as proto
from flexjoint.pil import run as pil
from flexjoint.pil.harness import Bench, Period
from flexjoint.pil.peripherals.base import SYSCLK_HZ
from flexjoint.runs import scenario

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "fault-matrix.md"
HEADING = "## On the board (processor in the loop)"
REGENERATE = "FJ_UPDATE_DOCS=1 .venv/bin/python -m pytest -m slow tests/python/test_pil_faults.py"
SETTINGS = ["scenario.duration_s=1", "scenario.window_start_s=0.5", "scenario.window_end_s=1"]
ONSET = 20  # periods ENABLED before an injection
PWM_PERIOD_CYCLES = 2 * 4250  # TIM1 centre-aligned, ARR 4250: 20 kHz (fj_g4_board.c)
MODULATION_MAX = 0.95  # FJ_STM32G4_MODULATION_MAX, the image's default
OVER_CURRENT = proto.FAULT_BITS["OVERCURRENT"]
HOST_TIMEOUT = proto.FAULT_BITS["HOST_TIMEOUT"]
HOST_TIMEOUT_MS = 20.0


@functools.cache
def image() -> Path:
    return pil.default_image("drive")  # built here when missing (preset stm32g4)


def bench(*settings: str, patches: tuple[str, ...] = ()) -> Bench:
    return Bench(scenario.load("lab", SETTINGS + list(settings)), image(), patches)


def period_s(b: Bench) -> float:
    return 1.0 / b.scenario.rate_hz


def image_time(b: Bench, cycle: int) -> float:
    return (cycle - b.loop.t0) / SYSCLK_HZ


def switching(periods: list[Period]) -> bool:
    """The bridge was on: ENABLED, MOE set, a gate input switching, in every one of these periods."""
    return all(p.state == proto.DriveState.ENABLED and p.moe and not p.gates_off for p in periods)


# ------------------------------------------------------------------------------------ sessions


@dataclass(frozen=True)
class Hang:
    switching_before: bool
    iwdg_running: bool
    window_s: float  # the IWDG's timeout as the image configured it
    reset_after_s: float | None  # from the hang to the first reset
    reset_source: str | None
    gates_off_at_reset: bool
    gates_off_after: bool  # in every period from the reset on
    causes: list[list[str]]  # every BOARD page's reset flags


@functools.cache
def hang_session(patched: bool = False) -> Hang:
    """The control loop hangs (TIM6_DAC no longer delivered) after ONSET periods; 40 periods later,
    and the reboot (the BOARD page of the new boot)."""
    b = bench(patches=("fj_g4_iwdg_start",) if patched else ())
    try:
        before = b.run(ONSET)
        running, window = b.board.iwdg.running, b.board.iwdg.timeout_s()
        t_hang = b.time_s()
        at_reset: list[bool] = []
        b.machine.on_reset.append(lambda source: at_reset.append(b.board.gates_off()))
        b.hang()
        after = b.run(40)
        resets = b.machine.resets
        if resets:
            b.run(150)  # the reboot: its first period sends the BOARD page
        first = resets[0] if resets else None
        return Hang(
            switching(before),
            running,
            window,
            image_time(b, first[0]) - t_hang if first else None,
            first[1] if first else None,
            bool(at_reset) and at_reset[0],
            bool(first) and all(p.gates_off for p in after if p.t_s >= image_time(b, first[0])),
            b.reset_causes(),
        )
    finally:
        b.shutdown()


@dataclass(frozen=True)
class GatesOff:
    switching_before: bool
    off_after_s: float | None  # from the injection to every gate input low (and staying low)
    faults: list[str]  # the machine's record (the fault, its escalation)
    locked_up: bool


def gates_off_session(inject: Callable[[Bench], object]) -> GatesOff:
    b = bench()
    try:
        before = b.run(ONSET)
        t0 = b.machine.clock.now
        inject(b)
        after = b.run(3)
        off = b.gates_off_at if all(p.gates_off and not p.moe for p in after) else None
        return GatesOff(
            switching(before),
            (max(off, t0) - t0) / SYSCLK_HZ if off is not None else None,  # off already: 0
            list(b.machine.faults),
            b.machine.locked_up,
        )
    finally:
        b.shutdown()


@functools.cache
def hardfault_session() -> GatesOff:
    return gates_off_session(Bench.force_hardfault)


@functools.cache
def stack_session() -> GatesOff:
    return gates_off_session(Bench.overflow_stack)


@dataclass(frozen=True)
class OverCurrent:
    switching_before: bool
    trip_after_cycles: int | None  # from the ramp crossing the image's threshold to TIM1's break
    threshold_a: float
    latched: bool  # the drive reported OVER_CURRENT and stayed in FAULT at 0 V
    errors: int
    gates_off_after: bool


@functools.cache
def overcurrent_session(patched: bool = False) -> OverCurrent:
    """The sensed current ramps at 2000 A/s from ONSET on (from about 0 A past the 4.5 A trip in
    about 2 ms); 10 periods."""
    b = bench(patches=("fj_g4_overcurrent_init",) if patched else ())
    try:
        before = b.run(ONSET)
        per_amp = 1.65 / b.scenario.number("sensors.adc_range_a")  # V/A at the amplifier's output
        threshold_v = 1.65 + 4.5 * per_amp  # FJ_STM32G4_TRIP_A; the image's DAC3_CH1 when it set one
        if b.board.dacs["DAC3"].channel_volts(1) > 0:
            threshold_v = b.board.dacs["DAC3"].channel_volts(1)
        t0, v0 = b.machine.clock.now, b.board.pins.volts("PC1")
        b.ramp_current(2000.0)
        after = b.run(10)
        crossing = t0 + (threshold_v - v0) / (2000.0 * per_amp) * SYSCLK_HZ
        trips = [c for c in b.board.tim1.break_cycles if c >= t0]
        last = after[-1]
        latched = last.state == proto.DriveState.FAULT and bool(last.errors & OVER_CURRENT) and last.applied_v == 0.0
        return OverCurrent(
            switching(before),
            round(trips[0] - crossing) if trips else None,
            (threshold_v - 1.65) / per_amp,
            latched,
            last.errors,
            all(p.gates_off for p in after[-3:]),
        )
    finally:
        b.shutdown()


@dataclass(frozen=True)
class HostSilence:
    switching_before: bool
    fault_after_s: float | None
    errors: int
    at_0v: bool


@functools.cache
def host_session() -> HostSilence:
    b = bench(f"drive.host_timeout_ms={HOST_TIMEOUT_MS:g}")
    try:
        before = b.run(ONSET)
        t0 = b.time_s()
        b.silence_host()
        after = b.run(40)
        first = next((p for p in after if p.state == proto.DriveState.FAULT), None)
        return HostSilence(
            switching(before),
            first.t_s - t0 if first else None,
            first.errors if first else 0,
            first is not None and all(p.applied_v == 0.0 and p.gates_off for p in after if p.k >= first.k),
        )
    finally:
        b.shutdown()


@dataclass(frozen=True)
class BusStep:
    switching: bool
    worst_error_v: float  # max |duty x Vbus - u| over the periods after the step (the first excluded)
    worst_error_12v: float  # the same before the step
    u_max: float


@functools.cache
def bus_session() -> BusStep:
    """The supply steps from 12 V to 18 V after ONSET periods; 30 periods on."""
    b = bench()
    try:
        before = b.run(ONSET)
        b.step_bus(18.0)
        after = b.run(30)
        return BusStep(
            switching(before + after),
            max(abs(p.applied_v - p.u) for p in after[1:]),
            max(abs(p.applied_v - p.u) for p in before[1:]),
            max(abs(p.u) for p in before + after),
        )
    finally:
        b.shutdown()


@dataclass(frozen=True)
class DutyLimit:
    u_max: float
    duty_max: float
    saturated: bool  # some period asked for more than the limit x Vbus


@functools.cache
def duty_session() -> DutyLimit:
    """A reference the arm cannot follow (30 rad/s, no blend): the law asks for its limit u_N = 12 V."""
    b = bench("reference.omega=30", "reference.blend_s=0.01")
    try:
        ps = [p for p in b.run(40) if p.state == proto.DriveState.ENABLED]
        return DutyLimit(
            max((abs(p.u) for p in ps), default=0.0),
            max((abs(p.duty) for p in ps), default=0.0),
            any(abs(p.u) > MODULATION_MAX * p.bus_v for p in ps),
        )
    finally:
        b.shutdown()


# -------------------------------------------------------------------------------- the checks


def assert_iwdg_reset(r: Hang) -> None:
    """A hung loop ends in an IWDG reset within the configured window, the gates low from there."""
    assert r.reset_after_s is not None, "no reset after the hang"
    assert r.reset_source == "IWDG"
    assert r.reset_after_s <= r.window_s + 1e-3, (r.reset_after_s, r.window_s)
    assert r.gates_off_at_reset and r.gates_off_after


def assert_break(r: OverCurrent) -> None:
    """The over-current ramp trips TIM1's break within one PWM period and latches OVER_CURRENT."""
    assert r.trip_after_cycles is not None, "no break"
    assert 0 <= r.trip_after_cycles <= PWM_PERIOD_CYCLES, r.trip_after_cycles
    assert r.latched and r.gates_off_after, hex(r.errors)


def test_a_hung_loop_ends_in_an_iwdg_reset_with_the_gates_off() -> None:
    r = hang_session()
    assert r.switching_before and r.iwdg_running and r.window_s == pytest.approx(0.010, rel=0.01)
    assert_iwdg_reset(r)


def test_the_reset_cause_is_reported_after_each_reset() -> None:
    """The BOARD page of each boot: power-on (BORRSTF with PINRSTF), then the IWDG's (IWDGRSTF with
    PINRSTF: the flags were cleared by the first boot, RMVF)."""
    r = hang_session()
    assert [sorted(c) for c in r.causes] == [["BOR", "PIN"], ["IWDG", "PIN"]]


def test_mutation_without_the_iwdg_the_hang_is_not_reset() -> None:
    """fj_g4_iwdg_start patched to ``bx lr``: the watchdog never starts and the hang test's assertion fails."""
    r = hang_session(patched=True)
    assert not r.iwdg_running
    with pytest.raises(AssertionError, match="no reset after the hang"):
        assert_iwdg_reset(r)
    assert r.reset_after_s is None and r.causes == [["PIN", "BOR"]]


def test_a_hardfault_turns_the_gates_off() -> None:
    r = hardfault_session()
    assert r.switching_before and r.faults and r.faults[0].startswith("HardFault")
    assert r.off_after_s is not None and r.off_after_s <= 50e-6 and not r.locked_up  # within a PWM period


def test_a_stack_overflow_turns_the_gates_off() -> None:
    """The stack at its guard: the next exception's frame goes into the MPU's no-access region
    (MemManage, a stacking error), escalated to HardFault, whose frame is stacked with the MPU off:
    the stackless fault handler switches the gates off."""
    r = stack_session()
    assert r.switching_before and any("could not be stacked" in f for f in r.faults), r.faults
    assert r.off_after_s is not None and r.off_after_s <= 1e-3 and not r.locked_up  # at the next interrupt's entry


def test_an_over_current_ramp_trips_the_break_within_a_pwm_period() -> None:
    r = overcurrent_session()
    assert r.switching_before and r.threshold_a == pytest.approx(4.5, abs=0.01)
    assert_break(r)


def test_mutation_without_the_comparators_there_is_no_break() -> None:
    """fj_g4_overcurrent_init patched to ``bx lr``: no comparator is armed and the over-current test's assertion fails."""
    r = overcurrent_session(patched=True)
    with pytest.raises(AssertionError, match="no break"):
        assert_break(r)
    assert r.trip_after_cycles is None


def test_host_silence_faults_at_0v_within_the_host_timeout() -> None:
    r = host_session()
    assert r.switching_before and r.fault_after_s is not None
    assert r.fault_after_s <= HOST_TIMEOUT_MS / 1000 + 1e-3, r.fault_after_s
    assert r.errors & HOST_TIMEOUT and r.at_0v


def test_a_bus_voltage_step_keeps_the_applied_voltage() -> None:
    """duty x Vbus = u from the first period after a 12 V -> 18 V step, within the ADC's and the
    compare registers' resolution (13 mV of bus, 1/4250 of duty)."""
    r = bus_session()
    assert r.switching and r.u_max > 1.0
    assert r.worst_error_v < 0.02 and r.worst_error_12v < 0.02, (r.worst_error_v, r.worst_error_12v)


def test_the_duty_never_exceeds_the_modulation_limit() -> None:
    r = duty_session()
    assert r.saturated and r.u_max == pytest.approx(12.0)
    assert r.duty_max <= MODULATION_MAX + 1 / 4250, r.duty_max


# ------------------------------------------------------------------------- the fault matrix


def rows() -> list[tuple[str, str, str, str, str]]:
    """(fault, injection, expected, reaction measured, time to react) of each session."""
    h, hm, hf, so = hang_session(), hang_session(patched=True), hardfault_session(), stack_session()
    oc, ocm, host, bus, duty = (
        overcurrent_session(),
        overcurrent_session(patched=True),
        host_session(),
        bus_session(),
        duty_session(),
    )

    def ms(s: float | None) -> str:
        return "never" if s is None else f"{s * 1000:.3f} ms"

    def pre(switching_before: bool) -> str:
        return (
            ""
            if switching_before
            else "**the bridge was not switching before the injection** (the drive not ENABLED, or MOE clear); "
        )

    return [
        ("hung control loop", "TIM6_DAC no longer delivered after 20 enabled periods", "IWDG reset, gates off",
         pre(h.switching_before) + f"IWDG reset (its window {h.window_s * 1000:g} ms), every gate input low from the reset on, reboot", ms(h.reset_after_s)),
        ("reset cause", "each boot of the hung-loop run", "reported after each reset",
         "BOARD page: " + ", then ".join("+".join(sorted(c)) for c in h.causes), "first period of each boot"),
        ("HardFault", "a HardFault forced at an instruction boundary", "gates off",
         pre(hf.switching_before) + f"the stackless fault handler clears MOE and drives the gates low ({hf.faults[0].split(':')[0] if hf.faults else 'none'})",
         ms(hf.off_after_s)),
        ("stack overflow", "the stack pointer at the MPU guard's top", "gates off",
         pre(so.switching_before) + ("MemManage stacking error escalated to HardFault (stacked with the MPU off), gates low, no lockup"
         if not so.locked_up else "lockup"), ms(so.off_after_s)),
        ("over-current", "the sensed current ramps at 2000 A/s", "hardware break within 1 PWM period, OVER_CURRENT latched",
         pre(oc.switching_before) + f"COMP3 over DAC3 at {oc.threshold_a:.2f} A trips TIM1's break; Fault {proto.fault_names(oc.errors, ' + ')}, 0 V",
         "never" if oc.trip_after_cycles is None else f"{oc.trip_after_cycles} cycles ({oc.trip_after_cycles / SYSCLK_HZ * 1e6:.3f} us)"),
        ("host silence (drive mode)", f"no keep-alive StateRequest after 20 periods, drive.host_timeout_ms = {HOST_TIMEOUT_MS:g}",
         "fault at 0 V within the timeout", pre(host.switching_before) + f"Fault {proto.fault_names(host.errors, ' + ')}, 0 V, gates low", ms(host.fault_after_s)),
        ("bus-voltage step", "the supply steps 12 V -> 18 V", "duty x Vbus = commanded u",
         pre(bus.switching) + f"max abs(duty x Vbus - u) {bus.worst_error_12v * 1000:.1f} mV at 12 V, {bus.worst_error_v * 1000:.1f} mV at 18 V", "next period"),
        ("modulation limit", "a reference the arm cannot follow (u = 12 V on a 12 V bus)", f"duty within {MODULATION_MAX:g}",
         f"max abs(duty) {duty.duty_max:.4f} while asked for {duty.u_max:.1f} V" if duty.saturated
         else f"**not saturated** (max abs(u) {duty.u_max:.1f} V, max abs(duty) {duty.duty_max:.4f})", "every period"),
        ("mutation: IWDG", "fj_g4_iwdg_start patched to bx lr, then the hang", "the hang test fails",
         ("no reset" + (": the gates keep switching at the last duty" if hm.switching_before else "")) if hm.reset_after_s is None
         else "reset (the mutation did not bite)",
         ms(hm.reset_after_s)),
        ("mutation: over-current trip", "fj_g4_overcurrent_init patched to bx lr, then the ramp", "the over-current test fails",
         "no break" if ocm.trip_after_cycles is None else "break (the mutation did not bite)",
         "never" if ocm.trip_after_cycles is None else f"{ocm.trip_after_cycles} cycles"),
    ]  # fmt: skip


def render_section() -> str:
    lines = [
        HEADING,
        "",
        "Generated by `tests/python/test_pil_faults.py` (regenerate with",
        f"`{REGENERATE}`). Every row is a test: the drive-mode image",
        "(`fj-drive-stm32g4-drive.elf`, as flashed) in `flexjoint pil`'s machine with the `lab` arm, enabled",
        'over CAN, the fault injected by the harness (docs/pil.md, "The fault harness") after 20 periods;',
        "times are the image's, from the injection (the over-current: from the ramp crossing the trip",
        "threshold) to the reaction, seen at the end of a control period (1 ms) for the drive's state and",
        "within a slice of the machine (at most 12 us) for the gates. The two mutation rows run the same",
        "tests with the protection's start-up function patched to return at once.",
        "",
        "| fault | injection | expected | reaction (measured) | time to react |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| {' | '.join(row)} |" for row in rows()]
    return "\n".join(lines) + "\n"


def test_pil_fault_matrix_section_is_current(tmp_path: Path) -> None:
    text = DOC.read_text()
    above = text.split(HEADING)[0].rstrip("\n")
    new = f"{above}\n\n{render_section()}"
    if os.environ.get("FJ_UPDATE_DOCS") == "1":
        DOC.write_text(new)
    out = tmp_path / "fault-matrix.md"
    out.write_text(new)
    assert DOC.read_text() == new, (
        f"docs/fault-matrix.md's section {HEADING!r} is not what the PIL fault tests measure (new version: {out}); "
        f"regenerate it with `{REGENERATE}` and commit it"
    )
