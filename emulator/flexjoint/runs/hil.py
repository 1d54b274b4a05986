"""``flexjoint hil``: the main job. The firmware (``fj-drive``) as its own process on SocketCAN,
the emulator on the same bus, closed loop, logged and scored.

Steps: build ``fj-drive`` if needed; make sure a CAN bus exists (native vcan, or re-run this very
command inside a User-Mode Linux guest with ``vcan0``, ``flexjoint.host.vcan_run``); start the drive
(its firmware defaults and the scenario's node, ``--node``); write the scenario's parameters over CAN
while it is DISABLED (``Emulator.configure``: ParamRequest WRITE, each confirmed, as a host tool
configures a flashed board; ``flexjoint emulate`` does the same to the drive already on the bus);
enable it through the protocol; run the scenario; disable; stop the drive (SIGTERM: 0 V, a last
Heartbeat, loop statistics); write the run folder.

With ``lcm_url`` (``--lcm``) the run also publishes live (``lcm.live.Publisher``) and records what
arrives with the real ``lcm-logger`` into ``live.lcm`` beside the complete ``run.lcm``; the summary's
``lcm_live`` compares the two counts (messages published, logged, lost; gaps in the tick steps).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np

from flexjoint.can import auth, fdload, secoc
from flexjoint.can.busload import frame_bits_exact
from flexjoint.can.client import DriveError
from flexjoint.can.protocol import fault_names
from flexjoint.lcm import live as lcmlive
from flexjoint.lcm import types as lcm_types
from flexjoint.osutil import die_with_parent
from flexjoint.resources import package_program, source_root
from flexjoint.runs import outputs
from flexjoint.runs.emulator import Emulator, EmulatorError
from flexjoint.runs.scenario import Scenario
from flexjoint.runs.signals import terminate_as_interrupt
from flexjoint.runs.summary import RunSummary, summarize


def drive_binary(build: bool = True) -> Path:
    """``fj-drive``: $FLEXJOINT_DRIVE; else, in a source checkout, the dev build (built or brought up
    to date here unless ``build`` is False), so that a changed firmware is the one that runs; else the
    copy an installed wheel carries (``flexjoint/bin/fj-drive``). ``EmulatorError`` (one line) when
    there is none."""
    override = os.environ.get("FLEXJOINT_DRIVE")
    if override:
        exe = Path(override)
        if not (exe.is_file() and os.access(exe, os.X_OK)):
            raise EmulatorError(f"FLEXJOINT_DRIVE={override}: no executable fj-drive there")
        return exe
    root = source_root()
    if root is None:
        installed = package_program("fj-drive")
        if installed is None:
            raise EmulatorError(
                "fj-drive not found: this flexjoint installation carries none in flexjoint/bin "
                "(reinstall it from a wheel built on Linux, or set FLEXJOINT_DRIVE to its path)"
            )
        return installed
    exe = root / "build" / "dev" / "firmware" / "ports" / "linux" / "fj-drive"
    if build:
        for cmd in (["cmake", "--preset", "dev"], ["cmake", "--build", "--preset", "dev", "--target", "fj-drive"]):
            done = subprocess.run(cmd, cwd=root, capture_output=True, text=True)
            if done.returncode != 0:
                raise EmulatorError(f"building fj-drive failed ({' '.join(cmd)}):\n{done.stdout}{done.stderr}")
    if not exe.exists():
        raise EmulatorError(f"fj-drive was not built at {exe} (cmake --build --preset dev --target fj-drive)")
    return exe


def bus_load(frames: list[tuple[float, int, bytes, bool]], duration_s: float, bitrate: int) -> dict[str, float]:
    """Bus time of the run's ``frames`` (those after the drive was configured and enabled) over its
    duration, as a share: a classic frame's bits on the wire with its stuff bits at ``bitrate`` (the
    scenario's ``bus.bitrate``); a secured CAN FD frame's worst case with BRS (``fdload``, the data
    phase at its default rate). ``bits``: that time in bits at ``bitrate``."""
    seconds = sum(
        frame_bits_exact(can_id, data) / bitrate if len(data) <= 8 else fdload.frame_time_worst(len(data), bitrate)
        for _, can_id, data, _ in frames
    )
    bits = round(seconds * bitrate)
    return {"bits": bits, "bitrate": bitrate, "fraction": seconds / duration_s if duration_s > 0 else 0.0}


def syscall_cost_us(calls: int = 400) -> float:
    """What one system call costs here now, us (``os.getppid`` in a loop). Every figure of a run over
    vcan scales with it: about 0.1 us natively, 20 to 130 us in a UML guest on this host, varying
    from minute to minute with the host's load (docs/emulator.md)."""
    t0 = time.perf_counter()
    for _ in range(calls):
        os.getppid()
    return (time.perf_counter() - t0) / calls * 1e6


def first_drive_error(frames: list[tuple[float, int, bytes, bool]], command_timeouts: int) -> str:
    """What stopped the loop, for ``summary["first_drive_error"]`` of a run over CAN.

    The emulator's status column is 1 when the drive is in FAULT or no command came (not an
    ``fj_status_t``), so the text comes from the drive's own latched fault bits: those of the first
    Heartbeat that reports any.
    """
    for t, _node, signals in lcm_types.heartbeats(frames):
        errors = int(signals["errors"])
        if errors:
            return lcm_types.drive_fault_text(errors, t)
    if command_timeouts:
        return f"no VoltageCmd in time ({command_timeouts} command timeouts)"
    return "drive in FAULT without fault bits in its Heartbeats"


def key_of(path: str | os.PathLike[str]) -> bytes:
    """The key of a ``--key FILE`` (``auth.read_key``: 16 bytes, mode 0600 or stricter); EmulatorError
    in one line otherwise."""
    try:
        return auth.read_key(path)
    except auth.KeyFileError as err:
        raise EmulatorError(str(err)) from None


def fresh_key_file(folder: Path) -> tuple[Path, bytes]:
    """A random key (``os.urandom``) for one run, written 0600 into ``folder`` (the run's temporary
    folder, never the run folder: the key is in no output) for fj-drive's ``--key``."""
    key = os.urandom(secoc.KEY_BYTES)
    path = folder / "drive.key"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(key)
    return path, key


def key_pipe(key: bytes) -> int:
    """The read end of a pipe that holds ``key`` and nothing else (16 bytes: well within a pipe's
    buffer), for fj-drive's ``--key-fd``: the key reaches the drive without a file, so nothing of it
    is ever on disk, not even when flexjoint is killed. The caller closes it once fj-drive started."""
    r, w = os.pipe()
    try:
        os.write(w, key)
    finally:
        os.close(w)
    return r


def _stop_drive(drive: subprocess.Popen[bytes]) -> int | None:
    """SIGTERM to fj-drive (0 V, a last Heartbeat, its statistics), SIGKILL after 5 s; returns the
    exit status it had already (it died during the run) or None."""
    died = drive.poll()
    if died is None:
        drive.send_signal(signal.SIGTERM)
        try:
            drive.wait(timeout=5)
        except subprocess.TimeoutExpired:
            drive.kill()
            drive.wait()
    return died


def _start_live_log(url: str, folder: Path, scenario: Scenario, bundle_ticks: int) -> tuple[lcmlive.LiveLog, lcmlive.Publisher]:
    """lcm-logger on ``url`` into ``folder/live.lcm`` (recording), and a Publisher that has sent the
    scenario first, so that live.lcm alone can be scored (``flexjoint report live.lcm``)."""
    try:
        publisher = lcmlive.Publisher(url, bundle_ticks=bundle_ticks)
    except (RuntimeError, ValueError) as err:  # lcm: "Couldn't create LCM"; a bad bundle size
        raise EmulatorError(f"--lcm {url}: {err}") from err
    live = lcmlive.LiveLog(url, folder / "live.lcm")
    live.start(preexec_fn=die_with_parent(signal.SIGINT))
    try:
        live.wait_recording(publisher.lc)
    except lcmlive.LoggerError as err:
        live.stop()
        raise EmulatorError(str(err)) from err
    publisher.scenario(scenario.name, outputs.scenario_toml(scenario))
    return live, publisher


STOP_UNKNOWN = "flexjoint ended before the run did (killed by SIGKILL, or still running)"


def _start_folder(out_dir: Path, scenario: Scenario) -> Path:
    """The run folder as the run starts (it replaces the previous one, as the final one would): the
    scenario and a summary that says the run did not complete, ``STOP_UNKNOWN``. The run writes into
    it as it goes (``candump.log``, ``fj-drive.log``, ``live.lcm``: no temporary folder), so a
    flexjoint killed by SIGKILL leaves this folder as its evidence; the complete folder replaces it
    at the end. Returns the folder (resolved)."""
    with outputs.atomic_dir(out_dir) as tmp:
        (tmp / "scenario.toml").write_text(outputs.scenario_toml(scenario))
        _write_early_summary(tmp, scenario, STOP_UNKNOWN)
    return out_dir.resolve()


def _write_early_summary(folder: Path, scenario: Scenario, stop_reason: str) -> None:
    """The summary of a run folder that the run itself did not complete."""
    outputs.write_json(
        folder / "summary.json",
        {
            "scenario": scenario.name,
            "completed": False,
            "interrupted": True,
            "stop_reason": stop_reason,
            "verdict": f"not scored: {stop_reason}",
        },
    )


def run(
    scenario: Scenario,
    out_dir: Path,
    lockstep: bool,
    iface: str = "vcan0",
    progress: bool | None = None,
    start_drive: bool = True,
    lcm_url: str | None = None,
    lcm_bundle: int = lcm_types.DEFAULT_BUNDLE_TICKS,
    key: bytes | None = None,
    compiled: bool = True,
) -> RunSummary:
    """One closed-loop run over CAN; with ``start_drive`` False the drive is already on the bus
    (``flexjoint emulate``: a flashed board, or an fj-drive started by hand). With ``lcm_url`` the
    run is published live and recorded by lcm-logger (``live.lcm``), ``lcm_bundle`` control periods
    a message (``lcmlive.Publisher``). ``key``: the drive's (16 bytes: authenticated frames); with
    ``start_drive`` and no key, a fresh one for this run; either handed to fj-drive through a pipe
    (``key_pipe``, ``--key-fd``: never a file); without a key and
    without ``start_drive``, the drive on the bus must run without one (``fj-drive --insecure``).
    ``compiled``: ``Emulator``'s (False: every period in Python)."""
    import can

    exe = drive_binary() if start_drive else None
    caught: list[str] = []
    with terminate_as_interrupt(caught):
        work = _start_folder(out_dir, scenario)
        try:
            stats_path = work / "drive_stats.json"
            drive_log = work / "fj-drive.log"
            drive: subprocess.Popen[bytes] | None = None
            drive_died: int | None = None
            if exe is not None:
                key = os.urandom(secoc.KEY_BYTES) if key is None else key  # without --key: a fresh one for this run
                key_fd = key_pipe(key)  # handed over through a pipe: no key file, not even after a SIGKILL
                try:
                    with drive_log.open("w") as log_file:
                        drive = subprocess.Popen(
                            [
                                str(exe),
                                "--node",
                                str(scenario.integer("drive.node")),
                                "--can",
                                iface,
                                "--lockstep" if lockstep else "--realtime",
                                "--key-fd",
                                str(key_fd),
                                "--stats",
                                str(stats_path),
                            ],
                            stdout=log_file,
                            stderr=subprocess.STDOUT,
                            pass_fds=(key_fd,),
                            preexec_fn=die_with_parent(signal.SIGTERM),  # flexjoint SIGKILLed: 0 V, its statistics, exit
                        )
                finally:
                    os.close(key_fd)
            bus = can.Bus(interface="socketcan", channel=iface, fd=True)  # the secured frames are CAN FD
            live: lcmlive.LiveLog | None = None
            publisher: lcmlive.Publisher | None = None
            wall = 0.0
            setup_frames = 0
            cost_before = cost_after = math.nan
            emulator: Emulator | None = None
            try:
                if lcm_url:
                    live, publisher = _start_live_log(lcm_url, work, scenario, lcm_bundle)
                emulator = Emulator(
                    scenario, bus, iface=iface, lockstep=lockstep, publisher=publisher, key=key, compiled=compiled
                )
                emulator.log.stream_to(work / "candump.log")
                if drive is not None:
                    started = drive
                    try:  # the resync of both directions: the drive challenges at its start
                        emulator.establish(5.0, alive=lambda: started.poll() is None)
                    except DriveError:
                        if drive.poll() is None:
                            raise
                    if drive.poll() is not None:
                        raise EmulatorError(f"fj-drive exited at start ({drive.returncode}):\n{drive_log.read_text()}")
                else:
                    emulator.establish(5.0)  # a drive with a key on the bus (without one: nothing to set up)
                emulator.configure()  # DISABLED: the scenario's parameters over CAN
                emulator.enable()
                setup_frames = len(emulator.log)  # the configuration and enable exchange, not in the bus load
                cost_before = syscall_cost_us()
                t0 = time.monotonic()
                series = emulator.run(progress=progress, disable_at_end=True)
                wall = time.monotonic() - t0
                cost_after = syscall_cost_us()
            finally:
                if drive is not None:
                    drive_died = _stop_drive(drive)
                bus.shutdown()
                if emulator is not None:
                    emulator.log.close_stream()
                if live is not None and publisher is not None:
                    publisher.close()
                    live.stop()
            drive_stats = json.loads(stats_path.read_text()) if stats_path.exists() else {}
            drive_output = drive_log.read_text() if drive_log.exists() else ""
            live_counts = lcmlive.live_loss(publisher, live) if live is not None and publisher is not None else None
            live_log = live.path.read_bytes() if live is not None else b""
        except BaseException as err:  # the run did not get as far as its own folder: say why in this one
            if isinstance(err, KeyboardInterrupt):
                why = f"interrupted by {caught[0] if caught else 'SIGINT'} before the run began"
            else:
                why = str(err) or type(err).__name__
            _write_early_summary(work, scenario, why)
            raise
    assert emulator is not None  # else the run raised

    report = emulator.report()
    stop_reason = emulator.stop_reason
    if emulator.interrupted:
        stop_reason = f"interrupted by {caught[0] if caught else 'SIGINT'}"
    elif drive_died is not None:
        stop_reason = f"fj-drive exited ({drive_died}) during the run" + (f": {stop_reason}" if stop_reason else "")
    summary = summarize(
        scenario,
        series,
        wall_s=wall,
        saturated_fraction=emulator.side.actuator.saturated_fraction,
        interrupted=emulator.interrupted,
        stop_reason=stop_reason,
        drive_fault=first_drive_error(emulator.log.frames, report["command_timeouts"])
        if np.count_nonzero(series["drive.status"])
        else None,
    )
    summary.update(
        {
            "mode": report["mode"],
            "latency_us": drive_stats.get("latency_us", {}),
            "deadline_misses": {"drive": drive_stats.get("deadline_misses"), "emulator": report["emulator_deadline_misses"]},
            "frames": {
                **report["frames"],
                "drive_rx": drive_stats.get("frames_rx"),
                "drive_tx": drive_stats.get("frames_tx"),
                "drive_rejected": drive_stats.get("frames_rejected"),
            },
            "bus_load": bus_load(
                emulator.log.frames[setup_frames:],
                float(series["t"][-1] + emulator.Ts) if len(series["t"]) else 0.0,
                scenario.bus.bitrate,
            ),
            "command_timeouts": report["command_timeouts"],
            "late_commands": report["late_commands"],
            "stale_commands": report["stale_commands"],
            "round_trip_us": report["round_trip_us"],
            "emulator_lateness_us": report["emulator_lateness_us"],
            "drive_final_state": report["drive_state"],
            "drive_errors_bits": report["drive_errors"],
            "faults_injected": len(report["faults_injected"]),
            "compiled_periods": report["compiled_periods"],
            "compiled_syscalls_per_period": report["compiled_syscalls_per_period"],
            "lcm_published": publisher.sent if publisher is not None else 0,
            "syscall_us": {"before": round(cost_before, 1), "after": round(cost_after, 1)},
            "lcm_live": live_counts,
            "drive_stats": drive_stats,
            "drive_last_fault": f"{fault_names(report['drive_errors'])} (errors 0x{report['drive_errors']:04X}, its last Heartbeat)"
            if report["drive_errors"]
            else None,
            "drive_exit_status": drive_died,
            "state_request_retries": emulator.state_request_retries,
        }
    )

    def extra(folder: Path) -> None:
        emulator.log.write(folder / "candump.log")
        (folder / "fj-drive.log").write_text(drive_output)
        outputs.write_json(folder / "faults.json", {"injected": report["faults_injected"]})
        if lcm_url:
            (folder / "live.lcm").write_bytes(live_log)

    outputs.write_run(
        out_dir,
        scenario,
        series,
        summary,
        extra=extra,
        frames=emulator.log.frames,
        faults=report["faults_injected"],
        round_trip_us=emulator.tick_round_trip_us,
    )
    return summary
