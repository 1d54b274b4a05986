"""The emulator as a CAN node (issue 4), on SimBus: the C drive in process, no kernel needed.

The same Emulator runs over vcan in test_hil.py; here its logic is checked fast and exactly.
"""

from __future__ import annotations

import can
import numpy as np
import pytest

from flexjoint import core
from flexjoint.can import protocol as proto
from flexjoint.can.simbus import SimBus
from flexjoint.plant.timing import period_frames
from flexjoint.runs import emulator as em
from flexjoint.runs import scenario, sim
from flexjoint.runs import summary as summary_mod

SHORT = ["scenario.duration_s=2", "scenario.window_start_s=1", "scenario.window_end_s=2"]


def run_on_simbus(overrides: list[str], prepare=None) -> tuple[em.Emulator, dict[str, np.ndarray]]:
    """The drive as flashed (the firmware's defaults), configured over CAN as flexjoint hil does."""
    sc = scenario.load("lab", SHORT + overrides)
    bus = SimBus(core.Config())
    try:
        e = em.Emulator(sc, bus, iface="sim", lockstep=True, command_timeout_s=0.05)
        e.configure()
        e.enable()
        if prepare is not None:
            prepare(e, bus)
        return e, e.run(progress=False)
    finally:
        bus.shutdown()


@pytest.mark.parametrize(
    "timing", [[], ["bus.bitrate=125000", "actuator.delay_s=0.0012"]], ids=["1Mbit", "125kbit-dead-time-over-a-period"]
)
def test_lockstep_over_the_protocol_equals_the_in_process_loop(timing: list[str]) -> None:
    e, series = run_on_simbus(timing)
    reference = sim.run(scenario.load("lab", SHORT + timing), progress=False).series
    for key in ("truth.q1", "truth.q1_dot", "truth.q2", "truth.q2_dot", "truth.i", "truth.u_applied", "drive.y_r"):
        assert np.array_equal(series[key], reference[key]), key
    assert e.counters.command_timeouts == 0 and sum(e.counters.rejected.values()) == 0
    assert e.drive_state == 2  # still ENABLED


def test_lockstep_logs_are_byte_identical_run_to_run() -> None:
    first, _ = run_on_simbus([])
    second, _ = run_on_simbus([])
    assert len(first.log.lines) > 4000
    assert first.log.lines == second.log.lines
    assert first.log.lines[0].startswith("(0.000000) sim 027#")  # candump -L format; a ParamRequest
    assert first.log.lines[0].endswith(" T") and first.log.lines[1].endswith(" R")  # ours sent, the drive's answer


@pytest.mark.parametrize("bitrate", [1_000_000, 125_000])
def test_lockstep_log_stamps_each_frame_at_its_end_of_transmission_with_its_direction(tmp_path, bitrate: int) -> None:
    """candump.log as python-can writes and reads it (R/T flags); in lockstep each frame ends one
    frame time after the one before it, from t_k on (the timing model), so the Sensor-to-VoltageCmd
    time read from the log is the modelled one, not 0."""
    e, series = run_on_simbus(
        [f"bus.bitrate={bitrate}", "scenario.duration_s=0.05", "scenario.window_start_s=0", "scenario.window_end_s=0.05"]
    )
    e.log.write(tmp_path / "candump.log")
    messages = list(can.LogReader(tmp_path / "candump.log"))
    assert len(messages) == len(e.log)
    frame_s = e.side.timing.frame_s
    assert frame_s == pytest.approx(135 / bitrate)
    times = [m.timestamp for m in messages]
    assert times == sorted(times)
    cmd = [m.arbitration_id & proto.CMD_MASK for m in messages]
    assert {
        m.is_rx for c, m in zip(cmd, messages, strict=True) if c in (proto.Cmd.SENSOR, proto.Cmd.SYNC, proto.Cmd.PARAM_REQUEST)
    } == {False}
    assert {m.is_rx for c, m in zip(cmd, messages, strict=True) if c in (proto.Cmd.VOLTAGE_CMD, proto.Cmd.HEARTBEAT)} == {True}
    first = next(i for i, m in enumerate(messages) if m.timestamp > 0)  # the configuration, before t_0, is at 0
    assert cmd[first - 1] == proto.Cmd.HEARTBEAT and cmd[first] == proto.Cmd.SENSOR
    run = messages[first:]
    bus_end = 0.0
    for m in run:  # one frame at a time on the bus, each frame_s long, none before its period's t_k
        k = int((m.timestamp - frame_s) / e.Ts + 1e-9)
        bus_end = max(bus_end, k * e.Ts) + frame_s
        assert m.timestamp == pytest.approx(bus_end, abs=1e-6)
    answers = [m.timestamp for c, m in zip(cmd[first:], run, strict=True) if c == proto.Cmd.VOLTAGE_CMD]
    assert len(answers) == 50
    np.testing.assert_allclose(series["emulator.log_t"], answers, atol=1e-6)  # each tick at its exchange's end
    if bitrate == 1_000_000:  # a free bus at each t_k: the answer ends where the model puts the command
        for k in range(50):  # its frames, then those of the drive read before the answer (last period's Telemetry)
            period = [c for c, m in zip(cmd[first:], run, strict=True) if k * e.Ts < m.timestamp <= answers[k]]
            assert period[: len(period_frames(k, True))] == list(period_frames(k, True)) and period[-1] == proto.Cmd.VOLTAGE_CMD
            assert answers[k] - k * e.Ts == pytest.approx(
                e.side.timing.command_offset_s(k) + (len(period) - len(period_frames(k, True)) - 1) * frame_s, abs=1e-6
            )


FAULT_CASES = [
    ("faults.loss_rate=0.05", "loss"),
    ("faults.delay_periods=2", "delay"),
    ("faults.corrupt_rate=0.05", "corrupt"),
    ("faults.bad_crc_rate=0.05", "bad_crc"),
    ("faults.duplicate_rate=0.05", "duplicate"),
    ("faults.replay_rate=0.05", "replay"),
    ("faults.glitch_rate=0.01", "glitch"),
    ("faults.stuck_at_s=0.5 faults.stuck_for_s=0.2", "stuck_start"),
    ("faults.silence_at_s=0.5 faults.silence_for_s=0.002", "silence_start"),
    ("faults.babble_at_s=0.5 faults.babble_for_s=0.01", "babble_start"),
]


@pytest.mark.parametrize("settings, logged", FAULT_CASES)
def test_every_fault_class_is_injected_and_logged_with_its_time(settings: str, logged: str) -> None:
    e, series = run_on_simbus(settings.split())
    events = [f for f in e.faults.log if f["fault"] == logged]
    assert events, f"{logged} not in the fault log"
    assert all(0.0 <= f["t"] <= 2.0 for f in events)
    assert len(series["t"]) == 2000  # the run went on: bad input never crashes anything


def test_drive_sees_the_corruption_the_emulator_injects() -> None:
    e, _ = run_on_simbus(["faults.bad_crc_rate=0.2", "faults.seed=3"])
    injected = sum(1 for f in e.faults.log if f["fault"] == "bad_crc")
    assert injected > 300
    assert e.counters.command_timeouts == 0  # the drive holds its voltage over single bad frames


def test_lockstep_silence_stops_time_and_is_reported() -> None:
    """In lockstep, time is the emulator's Sync frames: when it falls silent no period runs on the
    drive (fj-drive's own SYNC_TIMEOUT watchdog catches that over vcan, test_hil.py), and the
    emulator reports each step without an answer and gives up after a few."""
    e, series = run_on_simbus(["faults.silence_at_s=1.0", "faults.silence_for_s=0.5"])
    assert e.counters.command_timeouts == e.max_consecutive_timeouts
    assert len(series["t"]) == 1000 + e.max_consecutive_timeouts
    assert series["drive.status"][-1] == 1
    assert np.all(series["truth.u_applied"][1000:] == 0.0)  # no command, no voltage


def test_bad_input_is_counted_and_never_crashes() -> None:
    def inject(e: em.Emulator, bus: SimBus) -> None:
        codec = proto.Codec()
        good = codec.encode(
            proto.Cmd.VOLTAGE_CMD, {"e2e_counter": 15, "active": 1, "voltage": 20.0, "step": 0, "sensor_counter": 0}
        )
        bad_crc = bytes([good[0] ^ 0xFF]) + good[1:]
        for can_id, data in (
            (proto.can_id(1, proto.Cmd.VOLTAGE_CMD), bad_crc),  # wrong CRC
            (proto.can_id(1, 17), bytes(8)),  # unknown command
            (proto.can_id(1, proto.Cmd.VOLTAGE_CMD), bytes(5)),  # wrong DLC
            (proto.can_id(1, proto.Cmd.VOLTAGE_CMD), good),
        ):  # 20 V > u_N = 12 V
            bus._pending.append(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))

    e, series = run_on_simbus([], prepare=inject)
    assert e.counters.rejected == {"WRONG_CRC": 1, "CMD": 1, "DLC": 1, "VOLTAGE_OUT_OF_RANGE": 1}
    assert np.max(np.abs(series["truth.u_applied"])) <= 12.0
    assert e.counters.command_timeouts == 0


def test_a_drive_that_refuses_is_reported() -> None:
    sc = scenario.load("lab", SHORT)
    bus = SimBus(sc.drive_config())
    try:
        e = em.Emulator(sc, bus, iface="sim")
        with pytest.raises(em.EmulatorError, match="expected ENABLED"):
            e.request(proto.Request.ENABLE, expect=proto.DriveState.ENABLED)  # from DISABLED: refused
    finally:
        bus.shutdown()


def test_configure_writes_every_drive_setting_but_the_node_each_confirmed() -> None:
    sc = scenario.load("lab", SHORT)
    bus = SimBus(core.Config())  # the firmware's defaults, not lab's
    try:
        e = em.Emulator(sc, bus, iface="sim")
        e.configure()
        sent = [f for f in e.log.frames if f[3]]
        got = [proto.Codec().decode(i, d) for _, i, d, tx in e.log.frames if not tx and i & proto.CMD_MASK == 8]
        assert len(sent) == len(got) == len(sc.drive_settings()) - 1  # drive.node is read-only over CAN
        assert all(f.signals["value_type"] != proto.ValueType.ERROR for f in got)
        expected = sc.drive_config()
        table = core.params()
        for name in ("controller.c1", "controller.discretisation", "estimator.method", "control.law"):
            echo = next(f for f in got if f.signals["index"] == table[name].index)  # the value the drive stored
            assert echo.signals.get("value_float", echo.signals.get("value_int")) == expected.get(name), name
        e.configure({"drive.node": 7})  # skipped: nothing sent
        assert len([f for f in e.log.frames if f[3]]) == len(sent)
    finally:
        bus.shutdown()


@pytest.mark.parametrize(
    "settings, status", [({"controller.zeta": 2.0}, "OUT_OF_RANGE"), ({"drive.sensor_timeout_periods": 4.5}, "NOT_INTEGER")]
)
def test_configure_names_the_parameter_the_drive_refuses(settings: dict[str, object], status: str) -> None:
    sc = scenario.load("lab", SHORT)
    bus = SimBus(core.Config())
    try:
        e = em.Emulator(sc, bus, iface="sim")
        with pytest.raises(em.EmulatorError, match=f"refused {next(iter(settings))} .*: {status}"):
            e.configure(settings)
    finally:
        bus.shutdown()


def test_configure_is_refused_while_enabled_and_times_out_without_a_drive() -> None:
    sc = scenario.load("lab", SHORT)
    bus = SimBus(sc.drive_config())
    try:
        e = em.Emulator(sc, bus, iface="sim")
        e.enable()
        with pytest.raises(em.EmulatorError, match="refused controller.c1 = 40 .*: REFUSED_STATE"):
            e.configure({"controller.c1": 40})
    finally:
        bus.shutdown()
    empty = can.Bus(interface="virtual", channel="nobody-here")
    try:
        e = em.Emulator(sc, empty, iface="virtual")
        with pytest.raises(em.EmulatorError, match="no ParamResponse .* for control.rate_hz"):
            e.configure({"control.rate_hz": 500}, timeout=0.05)
    finally:
        empty.shutdown()


def test_a_diverging_plant_ends_a_run_over_can_as_sim_ends_it() -> None:
    """plant.L = 1e-5 H (test_sim's diverging arm) over the protocol: the emulator stops at the period
    it cannot sample, keeps the periods before it (finite), says why, and the summary is not scored
    with that reason, where PlantDiverged used to escape hil's run with what ran lost."""
    e, series = run_on_simbus(["plant.L=1e-5"])
    reference = sim.run(scenario.load("lab", SHORT + ["plant.L=1e-5"]), progress=False)
    steps = len(series["t"])
    assert 0 < steps == len(reference.series["t"]) < scenario.load("lab", SHORT).periods
    assert e.stop_reason == reference.summary["stop_reason"] and e.stop_reason.startswith("the plant diverged in period ")
    assert np.all(np.isfinite(series["truth.q1"]))
    summary = summary_mod.summarize(scenario.load("lab", SHORT + ["plant.L=1e-5"]), series, 1.0, 0.0, stop_reason=e.stop_reason)
    assert summary["completed"] is False and summary["verdict"].startswith("not scored: the plant diverged in period ")


def test_a_drive_fault_is_named_from_the_log_alone(tmp_path) -> None:
    """report.from_log on a run over CAN names the drive's latched fault bits (its Heartbeats), as
    flexjoint hil does, not an fj_status text (the emulator's status column is 1 = FAULT)."""
    from flexjoint.runs import outputs, report

    def sensors_stop_after_500(e: em.Emulator, bus: SimBus) -> None:
        send, seen = bus.send, [0]

        def send_some(msg: can.Message, timeout: float | None = None) -> None:
            if msg.arbitration_id & proto.CMD_MASK == proto.Cmd.SENSOR:
                seen[0] += 1
                if seen[0] > 500:
                    return  # the sensor cable is cut: the drive's watchdog trips
            send(msg, timeout)

        bus.send = send_some  # type: ignore[method-assign]

    e, series = run_on_simbus([], prepare=sensors_stop_after_500)
    sc = scenario.load("lab", SHORT)
    summary = summary_mod.summarize(sc, series, wall_s=1.0, saturated_fraction=0.0)
    outputs.write_run(tmp_path, sc, series, summary, frames=e.log.frames, faults=e.faults.log)
    again = report.from_log(tmp_path / "run.lcm")
    assert e.drive_state == 3 and again["drive_errors"] > 0
    assert str(again["first_drive_error"]).startswith("drive fault SENSOR_TIMEOUT (errors 0x0001")


def test_the_bus_load_of_a_run_over_can_is_a_share_of_the_scenarios_bitrate() -> None:
    from flexjoint.runs import hil

    e, series = run_on_simbus(["bus.bitrate=125000"])
    duration = float(series["t"][-1]) + e.Ts
    slow = hil.bus_load(e.log.frames, duration, e.scenario.bus.bitrate)
    fast = hil.bus_load(e.log.frames, duration, 1_000_000)
    assert slow["bitrate"] == 125_000 and slow["bits"] == fast["bits"]
    assert slow["fraction"] == pytest.approx(8 * fast["fraction"])


def test_run_log_of_an_emulator_run_is_in_time_order_with_the_drive_state_of_its_heartbeats(tmp_path) -> None:
    import lcm

    from flexjoint.lcm import log as lcm_log
    from flexjoint.lcm import types as lcm_types

    e, series = run_on_simbus([])
    path = tmp_path / "run.lcm"
    lcm_log.write_log(path, "lab", "", series, e.log.frames, e.faults.log, e.tick_round_trip_us)
    assert all(np.all(np.isfinite(v)) for v in series.values())  # a bounded run: the summary checks that
    T = lcm_types.types()
    events = list(lcm.EventLog(str(path), "r"))
    utimes = [ev.timestamp for ev in events]
    assert utimes == sorted(utimes)  # every channel interleaved in time order
    assert events[0].channel == lcm_types.CH_SCENARIO
    state, ticks, beats = -1, [], 0
    for ev in events:
        if ev.channel == lcm_types.CH_HEARTBEAT:
            state, beats = T.heartbeat_t.decode(ev.data).state, beats + 1
        elif ev.channel == lcm_types.CH_TICK:
            m = T.tick_t.decode(ev.data)
            assert m.utime == ev.timestamp
            assert m.drive_state == state, m.step  # the last Heartbeat at or before the tick
            ticks.append(m)
    assert beats > 10 and [m.step for m in ticks] == list(range(2000))
    assert {m.drive_state for m in ticks} == {2}  # ENABLED throughout
    timed = [m for m in ticks if m.latency_us == m.latency_us]
    assert [m.step for m in timed] == list(range(0, 2000, em.ROUND_TRIP_EVERY))  # the sampled round trips
    assert all(m.latency_us > 0 for m in timed)
    # a frame's tick comes after the frames of its period: the VoltageCmd answering step k precedes tick k
    last_cmd_step, order = -1, []
    for ev in events:
        if ev.channel == lcm_types.CH_CAN:
            f = T.can_frame_t.decode(ev.data)
            if not f.tx and (f.id & proto.CMD_MASK) == proto.Cmd.VOLTAGE_CMD:
                last_cmd_step += 1
        elif ev.channel == lcm_types.CH_TICK:
            order.append(last_cmd_step - T.tick_t.decode(ev.data).step)
    assert set(order) == {0}


def test_the_final_disable_is_logged_after_the_last_tick(tmp_path) -> None:
    import lcm

    from flexjoint.lcm import log as lcm_log
    from flexjoint.lcm import types as lcm_types

    sc = scenario.load("lab", SHORT)
    bus = SimBus(core.Config())
    try:
        e = em.Emulator(sc, bus, iface="sim", lockstep=True, command_timeout_s=0.05)
        e.configure()
        e.enable()
        series = e.run(progress=False, disable_at_end=True)
    finally:
        bus.shutdown()
    lcm_log.write_log(tmp_path / "run.lcm", "lab", "", series, e.log.frames, None, e.tick_round_trip_us)
    T = lcm_types.types()
    events = list(lcm.EventLog(str(tmp_path / "run.lcm"), "r"))
    ticks = [i for i, ev in enumerate(events) if ev.channel == lcm_types.CH_TICK]
    assert T.tick_t.decode(events[ticks[-1]].data).drive_state == 2  # ENABLED in its last period
    after = [T.heartbeat_t.decode(ev.data).state for ev in events[ticks[-1] :] if ev.channel == lcm_types.CH_HEARTBEAT]
    assert after == [0]  # the DISABLE's answer, after n Ts
    assert events[-1].timestamp == 2_000_000 + round(2 * e.side.timing.frame_s * 1e6)  # the request, then it


def test_the_series_of_a_run_over_can_holds_what_the_drive_received_and_reported() -> None:
    """hil's timeseries.npz has the drive's side too, as sim's has: drive.x1, x3, x5 are the Sensor
    frames decoded as the drive decodes them, drive.v and drive.lambda the values of its Telemetry
    pages, held from the page that brought them (sim's values of those periods, float32 on the wire)."""
    e, series = run_on_simbus([])
    reference = sim.run(scenario.load("lab", SHORT), progress=False).series
    for x in ("x1", "x3", "x5"):
        assert len(series[f"drive.{x}"]) == len(series["t"]) and np.all(np.isfinite(series[f"drive.{x}"]))
    lsb = 2 * np.pi / 4096  # lab's encoders
    assert np.max(np.abs(series["drive.x1"] - series["truth.q1"])) <= lsb
    assert np.max(np.abs(series["drive.x3"] - series["truth.q2"])) <= lsb
    np.testing.assert_array_equal(series["drive.x5"].astype(np.float32), reference["drive.x5"])  # the measured current
    for name in ("v", "lambda"):
        held = series[f"drive.{name}"]
        reported = held[np.flatnonzero(np.diff(held, prepend=0.0))]  # each new page's value
        assert len(reported) > 20, name
        assert np.all(np.isin(reported.astype(np.float32), reference[f"drive.{name}"])), name  # values the core computed


def test_a_streamed_log_is_written_as_a_copy_of_its_stream_only_when_that_holds_every_frame(tmp_path) -> None:
    """FrameLog.write copies the file the log was streamed to (the same lines as text()); a frame
    added after the stream was closed is not in that file, so then it formats the log itself."""
    log = em.FrameLog("vcan0")
    log.add(0.0, 0x02A, bytes(12), True)
    log.stream_to(tmp_path / "stream.log")
    log.add(0.001, 0x023, bytes(8), False)
    log.write(tmp_path / "open.log")  # the stream still open: flushed, then copied
    log.close_stream()
    log.write(tmp_path / "closed.log")
    assert (tmp_path / "open.log").read_text() == (tmp_path / "closed.log").read_text() == log.text()
    (tmp_path / "stream.log").write_text("not the log\n")  # a copy, not a rendering: the file itself is what goes
    log.write(tmp_path / "copied.log")
    assert (tmp_path / "copied.log").read_text() == "not the log\n"
    log.add(0.002, 0x022, bytes(12), True)  # after the stream: the log is formatted again
    log.write(tmp_path / "after.log")
    assert (tmp_path / "after.log").read_text() == log.text() and len(log.lines) == 3
