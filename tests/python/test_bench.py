"""The firmware's budget on Cortex-M4F (issue 7), measured by `flexjoint bench` (flexjoint.host.bench).

One module-scoped run builds the presets cortex-m4f and release, runs the benchmark under QEMU and
on the host, and every test checks one acceptance bound on its figures. Without the cross compiler
or QEMU they fail (tools/setup.sh installs both).
"""

from __future__ import annotations

import json

import pytest

from conftest import require_tools
from flexjoint import cli
from flexjoint.host import bench


@pytest.fixture(scope="module")
def figures() -> dict[str, object]:
    require_tools(bench.missing_tools(), "Debian: apt-get install gcc-arm-none-eabi picolibc-arm-none-eabi qemu-system-arm")
    return bench.measure(steps=bench.DEFAULT_STEPS)


def test_controller_step_within_2500_instructions(figures) -> None:
    ctrl = figures["arm"]["controller_step_insns"]
    assert ctrl["n"] == figures["steps"]
    assert 500 < ctrl["min"] <= ctrl["mean"] <= ctrl["max"]  # the law really ran
    assert ctrl["max"] <= bench.BOUNDS["controller_step_insns"], bench.report(figures)
    # fj_loop_step holds the law: it costs more, by the decoding, estimators and reference
    assert figures["arm"]["loop_step_insns"]["min"] > ctrl["min"]


def test_loop_step_within_1800_instructions(figures) -> None:
    loop = figures["arm"]["loop_step_insns"]
    assert loop["n"] == figures["steps"]
    # the loop step holds the law, the observer and the reference: issue 17's bar is on all of it
    assert loop["max"] <= bench.BOUNDS["loop_step_insns"], bench.report(figures)
    assert loop["min"] > figures["arm"]["controller_step_insns"]["max"] // 2


def test_ram_as_linked_with_the_stack_within_2_kib(figures) -> None:
    sizes, arm = figures["sizes"], figures["arm"]
    # one fj_loop_t and one fj_config_t as a drive links them, more than the loop alone
    assert sizes["linked_core_ram_bytes"] > figures["compare"]["sizeof_fj_loop_t"]["arm"]
    assert sizes["linked_core_ram_bytes"] + arm["stack_bytes"] <= bench.BOUNDS["ram_with_stack_bytes"], bench.report(figures)


def test_enabling_the_drive_designs_the_observer_quickly(figures) -> None:
    design = figures["design"]
    # the doubling algorithm: a handful of steps, each doubling the Riccati recursion's horizon
    assert 3 <= design["iterations"] <= 30
    # both the check and the loop's start design the observer; the start does a little more
    assert 0 < design["config_check_insns"] < design["loop_init_insns"]
    # a few milliseconds at 170 MHz (the Riccati iteration it replaced took 12 million instructions)
    assert design["loop_init_insns"] < 1_000_000


def test_core_within_16_kib_of_flash(figures) -> None:
    sizes = figures["sizes"]
    assert sum(sizes["core_objects_flash_bytes"].values()) == sizes["core_flash_bytes"]
    # the bar counts what a drive links: the core's objects and the libm and libgcc code they pull in
    assert sizes["linked_core_flash_bytes"] <= bench.BOUNDS["linked_core_flash_bytes"], bench.report(figures)


def test_the_protocol_library_is_reported_by_object(figures) -> None:
    sizes = figures["sizes"]
    objects = sizes["protocol_objects_flash_bytes"]
    assert {"fj_proto", "fj_e2e", "fj_unwrap", "fj_siphash", "fj_secoc"} == set(objects)
    assert sum(objects.values()) == sizes["protocol_flash_bytes"] > 0
    assert f"libfj_protocol.a  {sizes['protocol_flash_bytes']} B flash" in bench.report(figures)


def test_one_drive_within_2_kib_of_ram(figures) -> None:
    assert figures["sizes"]["core_static_ram_bytes"] == 0  # the caller owns every byte of state
    loop_bytes = figures["compare"]["sizeof_fj_loop_t"]["arm"]
    assert loop_bytes + figures["sizes"]["core_static_ram_bytes"] <= bench.BOUNDS["ram_per_drive_bytes"]
    assert 0 < figures["arm"]["stack_bytes"] < 4096


def test_no_double_in_the_core(figures) -> None:
    assert figures["sizes"]["double_symbols"] == []


def test_bench_runs_the_lab_scenario_without_errors(figures) -> None:
    cmp = figures["compare"]
    assert cmp["config_hash"]["lab_scenario"] is not None, "the Python package's C core is not built"
    assert cmp["config_hash"]["arm"] == cmp["config_hash"]["host"] == cmp["config_hash"]["lab_scenario"]
    assert cmp["errors"] == {"arm": 0, "host": 0}
    assert set(cmp["exit_status"].values()) == {0}


def test_arm_equals_host_bit_for_bit_with_the_same_elementary_functions(figures) -> None:
    assert figures["compare"]["portable_identical"] is True


def test_arm_and_host_c_libraries_agree_within_the_stated_bound(figures) -> None:
    cmp = figures["compare"]
    assert cmp["u_max_abs_diff_v"] <= bench.BOUNDS["u_diff_v"], cmp["first_difference"]
    if not cmp["system_identical"]:
        assert cmp["first_difference"]["signal"]  # the report names where the two first part


def test_every_verdict_holds_and_the_figures_serialise(figures) -> None:
    failed = [v["text"] for v in figures["verdicts"] if not v["ok"]]
    assert failed == []
    assert json.loads(json.dumps(figures))["steps"] == figures["steps"]
    text = bench.report(figures)
    assert "cmake --preset cortex-m4f" in text and "qemu-system-arm" in text


def test_main_reports_and_exits_zero(capsys: pytest.CaptureFixture[str], figures) -> None:
    assert cli.main(["bench", "--no-build", "--quiet", "--steps", "200"]) == 0  # the builds of the fixture
    out = capsys.readouterr().out
    assert "instructions per step on Cortex-M4F" in out and "acceptance" in out


def test_authentication_per_frame_fits_the_tick_budget(figures) -> None:
    mac = figures["mac"]
    per_frame = mac["per_frame_insns"]
    for name, stats in per_frame.items():
        assert stats["n"] == mac["frames"]
        assert stats["min"] == stats["max"], name  # the same count for every message: no data-dependent branch
    # the whole per-frame work costs more than the primitive it calls, and the comparison costs far more
    assert 0 < per_frame["siphash24_words"]["max"] < per_frame["secoc_verify"]["max"] < per_frame["aes_cmac"]["max"]
    # the two words built from the frame's fields cost less than the byte-wise SipHash of the same 14
    # bytes, and give the same value for every message
    assert per_frame["siphash24_words"]["max"] < per_frame["siphash24"]["max"]
    assert mac["words_differ"] == {"arm": 0, "host": 0}
    # a real-time period that carries a SensorAux verifies it too: two verifies and the VoltageCmd's protect
    assert mac["verified_per_tick"] == 2
    assert mac["tick_insns"] == 2 * per_frame["secoc_verify"]["max"] + per_frame["secoc_protect"]["max"]
    assert mac["tick_insns"] <= bench.BOUNDS["secoc_tick_insns"], bench.report(figures)
    assert mac["verified"] == {"arm": mac["frames"], "host": mac["frames"]}
    assert mac["same_on_host"] is True
    flash = mac["flash_bytes"]
    assert set(flash) == {"fj_siphash", "fj_secoc", "bench_aes_cmac"} and min(flash.values()) > 0
    assert flash["bench_aes_cmac"] > 256  # at least its S-box


def test_the_whole_drive_tick_is_measured(figures) -> None:
    tick = figures["tick"]
    t = tick["tick_insns"]
    assert t["n"] == tick["periods"] == figures["steps"]
    assert t["min"] <= t["p50"] <= t["p99"] <= t["max"]
    # a window carries what the emulator sends in a real-time period: a Sensor frame, a SensorAux every 10th
    assert tick["frames_in"] == tick["periods"] + -(-tick["periods"] // 10)
    assert not tick["lockstep"]
    # a tick holds the loop's step, and more: the Sensor frame's decoding, the VoltageCmd's encoding, E2E
    assert t["min"] > figures["arm"]["loop_step_insns"]["min"]
    # one VoltageCmd a period, a Telemetry page every 4th (lab), a Heartbeat at 10 Hz
    assert tick["frames_out"] == tick["periods"] + tick["periods"] // 4 + tick["periods"] // 100
    assert "crc8_update" not in tick["profile_insns_per_tick"]  # the table-driven CRC is inlined
    assert t["p99"] <= bench.BOUNDS["tick_p99_insns"], bench.report(figures)  # issue 17's bar
    assert {v["name"]: v["ok"] for v in figures["verdicts"]}["tick_p99_insns"] is True


def test_the_drive_tick_with_authentication_is_within_its_bar(figures) -> None:
    """bench.c tick_auth=N: the same periods with a key. Each window verifies the Sensor frame (and
    every 10th the SensorAux) and secures the VoltageCmd (and the Heartbeat when due): it costs more
    than the E2E-only tick by about
    the per-frame figures of fj_secoc_verify and fj_secoc_protect, and what it adds to the p99 is within
    the share issue 17 gives authentication (4,500 - 3,000 instructions)."""
    plain, auth = figures["tick"], figures["tick_auth"]
    t, a = plain["tick_insns"], auth["tick_insns"]
    assert a["n"] == auth["periods"] == figures["steps"] and auth["frames_out"] == plain["frames_out"]
    per_frame = figures["mac"]["per_frame_insns"]
    extra = per_frame["secoc_verify"]["max"] + per_frame["secoc_protect"]["max"]
    assert a["min"] >= t["min"] + extra // 2, bench.report(figures)  # the MACs are really computed in the window
    assert bench.tick_auth_overhead(figures) == a["p99"] - t["p99"] <= bench.BOUNDS["secoc_tick_insns"], bench.report(figures)
    assert any("siphash" in name for name in auth["profile_insns_per_tick"])
    assert not any("siphash" in name for name in plain["profile_insns_per_tick"])
    assert a["p99"] <= bench.BOUNDS["tick_auth_p99_insns"], bench.report(figures)  # issue 17's bar
    verdicts = {v["name"]: v["ok"] for v in figures["verdicts"]}
    assert verdicts["tick_auth_overhead_insns"] is True and verdicts["tick_auth_p99_insns"] is True
    assert f"with authentication         p50 {a['p50']}, p99 {a['p99']}" in bench.report(figures)


def test_the_lockstep_tick_also_carries_the_sync(figures) -> None:
    """lockstep=1: each window ends with the Sync the emulator sends last in a lockstep period. The drive
    decodes it (and with a key verifies it), so the period costs more than in real time; no bar applies
    (the emulator waits for the VoltageCmd)."""
    for plain, lock in ((figures["tick"], figures["tick_lockstep"]), (figures["tick_auth"], figures["tick_auth_lockstep"])):
        assert lock["lockstep"] and lock["frames_in"] == plain["frames_in"] + plain["periods"]
        assert lock["frames_out"] == plain["frames_out"]  # the Sync changes what the drive sends in no period
        assert lock["tick_insns"]["min"] > plain["tick_insns"]["min"]
    # with a key the Sync's verification is the larger part of what it adds
    extra_plain = figures["tick_lockstep"]["tick_insns"]["p50"] - figures["tick"]["tick_insns"]["p50"]
    extra_auth = figures["tick_auth_lockstep"]["tick_insns"]["p50"] - figures["tick_auth"]["tick_insns"]["p50"]
    assert extra_auth > extra_plain + figures["mac"]["per_frame_insns"]["siphash24"]["max"] // 2
