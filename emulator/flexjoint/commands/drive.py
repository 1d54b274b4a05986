"""``flexjoint drive``: the host tool for one drive on a CAN bus (state, parameters, configuration,
reference, status, any frame), through the same client as the emulator (``can/client.py``)."""

from __future__ import annotations

import argparse
import atexit
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from flexjoint import core
from flexjoint.can import auth
from flexjoint.can import client as cl
from flexjoint.can import protocol as proto
from flexjoint.can.link import link_for
from flexjoint.commands.common import EXIT_OK, EXIT_USAGE, Subparsers

SIM = "sim"
"""``--interface sim``: the drive's firmware in this process (``SimBus``), not a python-can interface."""
SIM_BUSES: dict[str, Any] = {}
"""The in-process drives of ``--interface sim`` by channel (``--can``), kept for the process's life
as python-can keeps its ``virtual`` channels: in one process (a test, a Python session calling
``flexjoint.cli.main``) the same channel is the same drive; each ``flexjoint`` process starts a new one."""
MOTION = {
    "StateRequest": "request=ENABLE switches the power stage on: use `flexjoint drive state enable`",
    "VoltageCmd": "a power stage applies it",
    "Sensor": "an ENABLED drive computes a voltage from it",
    "Sync": "a lockstep drive runs a control period on it",
}
"""The frames ``send`` refuses without ``--allow-motion``, and why (``_moves``)."""


class ToolError(Exception):
    """Bad input for ``flexjoint drive``: one line, exit 2."""


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "drive",
        help="the host tool for a drive on a CAN bus: state, parameters, configuration, reference, status, any frame",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Talks to one drive (fj-drive, a board) on a CAN bus through its protocol (protocol/README.md),\n"
        "E2E counters and CRCs filled in, every answer checked. Examples:\n"
        "  flexjoint drive --can vcan0 status\n"
        "  flexjoint drive --can vcan0 param set controller.c1 40\n"
        "  flexjoint drive --can vcan0 config dump drive.toml\n"
        "  flexjoint drive --can vcan0 reference sine --amplitude 0.2 --omega 3\n"
        "  flexjoint drive --can vcan0 state enable\n"
        "  flexjoint drive --interface sim param list     # the firmware in this process, as flashed\n"
        "Nothing makes a motor move unless asked for: only `state enable` enables; `config restore`\n"
        "writes only while DISABLED; `send` refuses frames that move a motor without --allow-motion.",
        epilog="Exit status: 0 done; 2 bad arguments, a bus that does not open, no answer from the drive\n"
        "within --timeout, or a refusal by the drive (its state or ParamStatus named). On a kernel\n"
        "without SocketCAN: flexjoint vcan-run -- flexjoint drive --can vcan0 ...",
    )
    p.add_argument("--can", default="vcan0", metavar="IFACE", help="CAN channel (default vcan0)")
    p.add_argument(
        "--interface",
        default="socketcan",
        metavar="NAME",
        help="python-can interface (default socketcan; e.g. slcan, pcan), or `sim`: the drive's firmware in "
        "this process (SimBus, the firmware's defaults), for trying the tool and for tests",
    )
    p.add_argument("--node", type=int, default=proto.NODE_DEFAULT, help=f"the drive's node id (default {proto.NODE_DEFAULT})")
    p.add_argument("--timeout", type=float, default=1.0, metavar="S", help="wait at most S seconds for each answer (default 1)")
    p.add_argument(
        "--key",
        metavar="FILE",
        help="the drive's 16-byte key (a file of exactly 16 bytes, mode 0600 or stricter): authenticated CAN FD "
        "frames, both directions resynchronised first (docs/authentication.md); without it, a drive that has "
        "no key (fj-drive --insecure), classic frames",
    )
    what = p.add_subparsers(dest="action", required=True, metavar="ACTION")

    s = what.add_parser("state", help="ask for a state: ready, enable (READY then ENABLED), disable, reset (a fault)")
    s.add_argument("request", choices=("ready", "enable", "disable", "reset"))
    s.set_defaults(run=run, act=_state)

    par = what.add_parser("param", help="read or write parameters by name (flexjoint params lists them)")
    pw = par.add_subparsers(dest="param_action", required=True, metavar="get|set|list")
    g = pw.add_parser("get", help="one parameter's value")
    g.add_argument("name")
    g.set_defaults(run=run, act=_param_get)
    st = pw.add_parser("set", help="write one parameter (the drive refuses while ENABLED); prints what it stored")
    st.add_argument("name")
    st.add_argument("value", help="a number, true/false, or a choice's name (e.g. tustin)")
    st.set_defaults(run=run, act=_param_set)
    ls = pw.add_parser("list", help="every parameter's value, index and unit")
    ls.set_defaults(run=run, act=_param_list)

    cf = what.add_parser("config", help="dump every parameter to a TOML file, or restore one (only while DISABLED)")
    cw = cf.add_subparsers(dest="config_action", required=True, metavar="dump|restore")
    d = cw.add_parser("dump", help="write every parameter to FILE (tables as a scenario's: also a --set-file overlay)")
    d.add_argument("file", help="a TOML file to write (- for stdout)")
    d.add_argument("--force", action="store_true", help="replace FILE if it exists")
    d.set_defaults(run=run, act=_config_dump)
    r = cw.add_parser("restore", help="write FILE's parameters (all checked first; drive.node skipped) while DISABLED")
    r.add_argument("file", help="a TOML file of `config dump`, a scenario overlay, or a built-in overlay's name")
    r.set_defaults(run=run, act=_config_restore)

    ref = what.add_parser("reference", help="stage and COMMIT the trajectory (refused by the drive while ENABLED)")
    rk = ref.add_subparsers(dest="kind", required=True, metavar="sine|constant")
    sine = rk.add_parser("sine", help="y_r = offset + amplitude sin(omega t + phase)")
    sine.add_argument("--amplitude", type=float, required=True, metavar="RAD")
    sine.add_argument("--omega", type=float, required=True, metavar="RAD_S")
    sine.add_argument("--phase", type=float, metavar="RAD", help="(default: as staged, 0 after start-up)")
    sine.add_argument("--offset", type=float, metavar="RAD")
    sine.add_argument("--blend-s", type=float, metavar="S", help="start-up blend from the measured angle")
    sine.set_defaults(run=run, act=_reference, ref_kind=proto.RefKind.SINE)
    const = rk.add_parser("constant", help="y_r = offset")
    const.add_argument("--offset", type=float, required=True, metavar="RAD")
    const.add_argument("--blend-s", type=float, metavar="S", help="start-up blend from the measured angle")
    const.set_defaults(run=run, act=_reference, ref_kind=proto.RefKind.CONSTANT)

    stat = what.add_parser("status", help="state, faults by name and the drive's counters (a ping: changes nothing)")
    stat.add_argument("--watch", action="store_true", help="again every --interval until Ctrl-C (or --count)")
    stat.add_argument("--interval", type=float, default=0.5, metavar="S", help="--watch period (default 0.5 s)")
    stat.add_argument("--count", type=int, default=0, metavar="N", help="--watch: stop after N lines (default 0: no limit)")
    stat.set_defaults(run=run, act=_status)

    snd = what.add_parser(
        "send",
        help="send any DBC message, e.g. send StateRequest request=NONE seq=7 (E2E counter and CRC filled in)",
        description="Sends one frame of the DBC message MESSAGE to --node: every signal of its layout as NAME=VALUE\n"
        "(numbers, or a choice's name such as request=FAULT_RESET), the E2E counter and CRC filled in.",
    )
    snd.add_argument("message", help="a DBC message name (StateRequest, Reference, ParamRequest, ...)")
    snd.add_argument("signals", nargs="*", metavar="NAME=VALUE")
    snd.add_argument("--counter", type=int, metavar="N", help="the alive counter (0..15) instead of the tool's own")
    snd.add_argument(
        "--allow-motion", action="store_true", help="also send frames that can move a motor (ENABLE, VoltageCmd, Sensor, Sync)"
    )
    snd.set_defaults(run=run, act=_send)


def run(args: argparse.Namespace) -> int:
    try:
        _check_args(args)
        key = _key(args)
        bus = _open_bus(args, key)
    except ToolError as err:
        return _fail(str(err))
    try:
        iface = args.can if args.interface == "socketcan" else f"{args.can} ({args.interface})"
        client = cl.SessionClient(link_for(bus), args.node, iface, lockstep=args.interface == SIM, key=key)
        client.establish(args.timeout * 2)  # with a key: both directions' freshness first
        status: int = args.act(client, args)
        return status
    except (ToolError, proto.ProtocolError, cl.DriveError) as err:
        return _fail(str(err))
    finally:
        if args.interface != SIM:
            bus.shutdown()


def _key(args: argparse.Namespace) -> bytes | None:
    """``--key FILE``'s 16 bytes (``auth.read_key``), None without it; ToolError in one line."""
    if args.key is None:
        return None
    try:
        return auth.read_key(args.key)
    except auth.KeyFileError as err:
        raise ToolError(str(err)) from None


def _fail(message: str) -> int:
    print(f"flexjoint: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def _check_args(args: argparse.Namespace) -> None:
    if not 1 <= args.node <= proto.NODE_MAX:
        raise ToolError(f"--node must be 1..{proto.NODE_MAX} (got {args.node})")
    if not (math.isfinite(args.timeout) and 0 < args.timeout <= 60):
        raise ToolError(f"--timeout must be in (0, 60] s (got {args.timeout:g})")
    interval = getattr(args, "interval", 1.0)
    if not (math.isfinite(interval) and interval > 0):
        raise ToolError(f"--interval must be > 0 s (got {interval:g})")
    if getattr(args, "count", 0) < 0:
        raise ToolError(f"--count must be >= 0 (got {args.count})")


def _open_bus(args: argparse.Namespace, key: bytes | None) -> Any:
    """The bus of ``--interface``/``--can``, or why it does not open (``key``: CAN FD, the drive's keyed)."""
    if args.interface == SIM:
        return sim_bus(args.can, key)
    import can

    # Only what the tool reads (a drive running its periods sends a VoltageCmd in each: the kernel
    # drops those, or every exchange would wait behind them in a slow guest), and the resync's frames.
    read = (proto.Cmd.HEARTBEAT, proto.Cmd.PARAM_RESPONSE, proto.CMD_DRIVE_RESYNC_REQUEST, proto.CMD_DRIVE_RESYNC)
    answers = [{"can_id": proto.can_id(args.node, c), "can_mask": proto.ID_MAX} for c in read]
    try:
        return can.Bus(interface=args.interface, channel=args.can, can_filters=answers, fd=key is not None)
    except (can.CanError, OSError, ValueError, ImportError) as err:
        raise ToolError(f"cannot open CAN {args.can} ({args.interface}): {err}") from None


def sim_bus(channel: str, key: bytes | None = None) -> Any:
    """The in-process drive of ``channel`` (``SIM_BUSES``), new (the firmware's defaults; with ``key``,
    that key, else insecure) on first use."""
    from flexjoint.can.simbus import SimBus

    if channel not in SIM_BUSES:
        if not SIM_BUSES:
            atexit.register(_shutdown_sim_buses)
        SIM_BUSES[channel] = SimBus(core.Config(), channel=channel, key=key)
    return SIM_BUSES[channel]


def _shutdown_sim_buses() -> None:
    for bus in SIM_BUSES.values():
        bus.shutdown()
    SIM_BUSES.clear()


def _where(client: cl.DriveClient) -> str:
    return f"drive node {client.node} on {client.iface}"


def _param(name: str) -> core.ParamInfo:
    table = core.params()
    if name not in table:
        raise ToolError(f"{name}: not a parameter of the drive (flexjoint params lists them)")
    return table[name]


def _shown(info: core.ParamInfo, wire: float) -> str:
    """A parameter's value as a user writes it (``toml_value``: names, true/false, the shortest float
    that is the drive's float32)."""
    from flexjoint.runs.outputs import toml_value

    return toml_value(_user_value(info, wire))


def _user_value(info: core.ParamInfo, wire: float) -> object:
    value = core.from_wire(info, wire)
    return _short_float(value) if isinstance(value, float) else value


def _short_float(value: float) -> float:
    """The shortest decimal that reads back as the same float32 (0.1, not 0.10000000149011612)."""
    import numpy as np

    return float(repr(np.float32(value)).removeprefix("np.float32(").removesuffix(")"))


# ---- actions: each returns an exit status ----


def _state(client: cl.DriveClient, args: argparse.Namespace) -> int:
    timeout = args.timeout
    if args.request == "enable":
        client.request(proto.Request.READY, expect=proto.DriveState.READY, timeout=timeout)
        client.request(proto.Request.ENABLE, expect=proto.DriveState.ENABLED, timeout=timeout)
    elif args.request == "ready":
        client.request(proto.Request.READY, expect=proto.DriveState.READY, timeout=timeout)
    elif args.request == "disable":
        client.request(proto.Request.DISABLE, expect=proto.DriveState.DISABLED, timeout=timeout)
    else:
        client.request(proto.Request.FAULT_RESET, expect=None, timeout=timeout)
    print(_status_line(client, client.ping(timeout)))
    return EXIT_OK


def _param_get(client: cl.DriveClient, args: argparse.Namespace) -> int:
    info = _param(args.name)
    print(f"{info.name} = {_shown(info, client.read_param(info, args.timeout))}")
    return EXIT_OK


def _param_set(client: cl.DriveClient, args: argparse.Namespace) -> int:
    from flexjoint.runs.scenario import parse_override

    info = _param(args.name)
    _, value = parse_override(f"{info.name}={args.value}")
    try:
        wire = core.to_wire(info, value)
    except core.CoreError as err:
        raise ToolError(str(err)) from None
    client.write_param(info, wire, args.timeout)
    print(f"{info.name} = {_shown(info, client.read_param(info, args.timeout))}")
    return EXIT_OK


def _read_all(client: cl.DriveClient, timeout: float) -> dict[str, float]:
    return {name: client.read_param(info, timeout) for name, info in core.params().items()}


def _param_list(client: cl.DriveClient, args: argparse.Namespace) -> int:
    table = core.params()
    for name, wire in _read_all(client, args.timeout).items():
        info = table[name]
        unit = f"  {info.unit}" if info.unit and info.type == core.FJ_PARAM_FLOAT else ""
        print(f"{info.index:3d}  {name} = {_shown(info, wire)}{unit}")
    return EXIT_OK


def _config_dump(client: cl.DriveClient, args: argparse.Namespace) -> int:
    from flexjoint.runs.outputs import toml_tables

    target = None if args.file == "-" else Path(args.file)
    if target is not None and target.exists() and not args.force:
        raise ToolError(f"config dump {target}: exists (give another name, or --force to replace it)")
    if target is not None and not target.parent.is_dir():
        raise ToolError(f"config dump {target}: no folder {target.parent}")
    table = core.params()
    values = {name: _user_value(table[name], wire) for name, wire in _read_all(client, args.timeout).items()}
    text = f"# flexjoint drive config dump: {_where(client)}, {len(values)} parameters\n\n" + toml_tables(values)
    if target is None:
        sys.stdout.write(text)
        return EXIT_OK
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.")  # whole or not at all
    except OSError as err:
        raise ToolError(f"config dump {target}: {err.strerror or err}") from None
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, target)
    except BaseException as err:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(err, OSError):
            raise ToolError(f"config dump {target}: {err.strerror or err}") from None
        raise
    print(f"{_where(client)}: {len(values)} parameters written to {target}")
    return EXIT_OK


def _config_restore(client: cl.DriveClient, args: argparse.Namespace) -> int:
    from flexjoint.runs.scenario import ScenarioError, read_overlay

    try:
        settings = read_overlay(args.file)
    except ScenarioError as err:
        raise ToolError(f"config restore {str(err).removeprefix('--set-file ')}") from None
    table = core.params()
    unknown = sorted(set(settings) - set(table))
    if unknown:
        raise ToolError(f"config restore {args.file}: {unknown[0]} is not a parameter of the drive (flexjoint params)")
    for name, value in settings.items():  # every value checked before the drive is asked anything
        try:
            core.to_wire(table[name], value)
        except core.CoreError as err:
            raise ToolError(f"config restore {args.file}: {err}") from None
    heartbeat = client.ping(args.timeout)
    if heartbeat.state != proto.DriveState.DISABLED:
        raise ToolError(
            f"{_where(client)} is {heartbeat.state_name}: config restore writes only while DISABLED "
            "(flexjoint drive state disable)"
        )
    client.configure(settings, args.timeout)
    skipped = " (drive.node skipped: read-only over CAN)" if "drive.node" in settings else ""
    print(f"{_where(client)}: {len(settings) - bool(skipped)} parameters restored from {args.file}{skipped}")
    return EXIT_OK


def _reference(client: cl.DriveClient, args: argparse.Namespace) -> int:
    fields = {
        name: value
        for name, value in (
            ("amplitude", getattr(args, "amplitude", None)),
            ("omega", getattr(args, "omega", None)),
            ("phase", getattr(args, "phase", None)),
            ("offset", args.offset),
            ("blend_s", args.blend_s),
        )
        if value is not None
    }
    now = client.set_reference(args.ref_kind, fields, args.timeout)
    shown = ", ".join(f"{name} {_short_float(value):g}" for name, value in now.items())
    print(f"{_where(client)}: reference {args.ref_kind.name} committed: {shown}")
    return EXIT_OK


def _status_line(client: cl.DriveClient, h: cl.Heartbeat) -> str:
    return (
        f"{_where(client)}: {h.state_name}, faults {proto.fault_names(h.errors)}, frames rejected {h.frames_rejected}, "
        f"e2e errors {h.e2e_errors}, deadline misses {h.deadline_misses}"
    )


def _status(client: cl.DriveClient, args: argparse.Namespace) -> int:
    if not args.watch:
        print(_status_line(client, client.ping(args.timeout)))
        return EXIT_OK
    lines = 0
    try:
        while True:
            print(f"{time.strftime('%H:%M:%S')}  {_status_line(client, client.ping(args.timeout))}", flush=True)
            lines += 1
            if args.count and lines >= args.count:
                return EXIT_OK
            time.sleep(args.interval)
    except KeyboardInterrupt:
        return EXIT_OK


def _parse_signals(message: Any, items: list[str]) -> dict[str, Any]:
    """``NAME=VALUE`` items as the message's signals: numbers, or the name of one of a signal's choices."""
    by_name = {s.name: s for s in message.signals}
    signals: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise ToolError(f"send {message.name}: expected NAME=VALUE (got {item!r})")
        if name not in by_name or name in ("e2e_crc", "e2e_counter"):
            names = [s for s in by_name if not s.startswith("e2e_")]
            raise ToolError(f"send {message.name}: no signal {name!r} (signals: {', '.join(names)}; E2E is filled in)")
        choices = {str(v): int(k) for k, v in (by_name[name].choices or {}).items()}
        try:
            signals[name] = choices[text] if text in choices else (int(text) if text.lstrip("-").isdigit() else float(text))
        except ValueError:
            extra = f" or one of {', '.join(choices)}" if choices else ""
            raise ToolError(f"send {message.name}: {name}={text!r} is not a number{extra}") from None
    return signals


def _moves(name: str, signals: dict[str, Any]) -> bool:
    """Whether this frame can make a motor move (``MOTION``)."""
    if name == "StateRequest":
        return bool(signals.get("request") == proto.Request.ENABLE)
    if name == "VoltageCmd":
        return bool(signals.get("active"))
    return name in MOTION


def _send(client: cl.DriveClient, args: argparse.Namespace) -> int:
    codec = client.sender.codec
    names = [m.name for m in codec.db.messages]
    if args.message not in names:
        raise ToolError(f"send: no message {args.message!r} in the DBC (messages: {', '.join(names)})")
    cmd = codec.cmd_of(args.message)
    signals = _parse_signals(codec.message(cmd), args.signals)
    if _moves(args.message, signals) and not args.allow_motion:
        raise ToolError(f"send {args.message}: refused without --allow-motion ({MOTION[args.message]})")
    if args.counter is not None and not 0 <= args.counter <= 15:
        raise ToolError(f"--counter must be 0..15 (got {args.counter})")
    frames = client.send(cmd, signals, args.counter)
    for can_id, data in frames:
        shown = " ".join(f"{k}={v}" for k, v in codec.decode(can_id, data, client.node).signals.items())
        print(f"sent {can_id:03X}#{data.hex().upper()}  {args.message} {shown}")
    return EXIT_OK
