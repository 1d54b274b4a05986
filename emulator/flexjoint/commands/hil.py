"""``flexjoint hil`` (the main job: fj-drive and the emulator over SocketCAN) and ``flexjoint emulate``
(the emulator alone, against a drive already on the bus)."""

from __future__ import annotations

import argparse

from flexjoint.commands.common import (
    EXIT_FAILED,
    EXIT_OK,
    Subparsers,
    load_scenario,
    out_dir,
    positive_int,
    print_summary,
    progress_of,
    scenario_args,
)
from flexjoint.lcm.types import DEFAULT_BUNDLE_TICKS, DEFAULT_URL, check_url

COMMANDS = (
    ("hil", True, "the main job: fj-drive (the firmware, Linux port) and the emulator over SocketCAN"),
    ("emulate", False, "the emulator alone on a CAN bus, against a drive already there (fj-drive, a board)"),
)


def add_parser(sub: Subparsers) -> None:
    for name, start_drive, text in COMMANDS:
        p = sub.add_parser(
            name,
            help=text,
            description=text + ". Without a usable vcan0 here, the command reruns "
            "itself inside a User-Mode Linux guest that has one (docs/vcan.md).",
        )
        scenario_args(p)
        p.add_argument("--can", default="vcan0", metavar="IFACE", help="SocketCAN interface (default vcan0)")
        clock = p.add_mutually_exclusive_group()
        clock.add_argument(
            "--lockstep",
            dest="lockstep",
            action="store_true",
            default=True,
            help="(default) the emulator owns time: one step per Sync frame, deterministic logs",
        )
        clock.add_argument(
            "--realtime",
            dest="lockstep",
            action="store_false",
            help="paced by the monotonic clock at the control rate; misses and latency counted",
        )
        p.add_argument(
            "--key",
            metavar="FILE",
            help="the drive's 16-byte key (a file of exactly 16 bytes, mode 0600 or stricter): authenticated "
            "CAN FD frames both ways (docs/authentication.md). "
            + (
                "Default: a fresh random key for this run, handed to fj-drive in a temporary file"
                if start_drive
                else "Default: none, for a drive started without a key (fj-drive --insecure), classic frames"
            ),
        )
        p.add_argument(
            "--out",
            metavar="DIR",
            help=f"output folder (default: out/{name}-SCENARIO); replaced as a whole, if flexjoint wrote it",
        )
        p.add_argument(
            "--lcm",
            metavar="URL",
            nargs="?",
            const=DEFAULT_URL,
            default=None,
            help=f"also publish every tick and frame live on LCM (default URL {DEFAULT_URL}; watch with "
            "flexjoint monitor or lcm-spy) and record them with lcm-logger into live.lcm; the summary's "
            "lcm_live counts what the logger lost. The complete run.lcm is written either way",
        )
        p.add_argument(
            "--lcm-bundle",
            type=positive_int,
            default=DEFAULT_BUNDLE_TICKS,
            metavar="N",
            help=f"control periods per live message (default {DEFAULT_BUNDLE_TICKS}: one FJ_TICK_BUNDLE with "
            "their ticks and frames); 1: one FJ_TICK per period and one FJ_CAN per frame, 4-5 messages "
            "per period, which a loaded UML guest does not log without loss (docs/lcm.md)",
        )
        p.set_defaults(run=run, start_drive=start_drive)


def run(args: argparse.Namespace) -> int:
    from flexjoint.host import vcan_run

    scenario = load_scenario(args)  # validated before anything starts
    out = out_dir(args, f"{args.command}-{scenario.name}")  # so is the output folder
    if args.lcm:
        check_url(args.lcm)  # and the --lcm URL
    if args.key is not None:
        from flexjoint.runs.hil import key_of

        key_of(args.key)  # and the key file, before any guest boots
    if args.start_drive:
        from flexjoint.runs.hil import drive_binary

        drive_binary()  # and fj-drive is there (built in a source tree) before any guest boots
    elsewhere = vcan_run.bus_or_guest(
        args.can, args.argv, timeout_s=120.0 + 20.0 * scenario.duration_s, no_bus_status=EXIT_FAILED
    )
    if elsewhere is not None:
        return elsewhere
    from flexjoint.runs import hil  # here: a rerun in the guest says so without waiting for it

    drive_key = hil.key_of(args.key) if args.key is not None else None

    summary = hil.run(
        scenario,
        out,
        lockstep=args.lockstep,
        iface=args.can,
        progress=progress_of(args),
        start_drive=args.start_drive,
        lcm_url=args.lcm,
        lcm_bundle=args.lcm_bundle,
        key=drive_key,
    )
    if summary["first_drive_error"]:  # the headline of a faulted run, before the table
        print(f"{args.command} {scenario.name}: {summary['first_drive_error']}")
    print_summary(summary)
    keys = ["mode", "latency_us", "deadline_misses", "command_timeouts", "late_commands", "bus_load", "syscall_us"]
    if summary["mode"] == "realtime":
        keys[3:3] = ["emulator_lateness_us"]
    fields: dict[str, object] = {**summary}
    for key in keys:
        value = fields[key]
        if isinstance(value, dict):
            value = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in value.items())
        print(f"  {key:<16} {value}")
    live = summary.get("lcm_live")
    if isinstance(live, dict):
        print(
            f"  {'lcm live':<16} published {live['published']}, logged {live['logged']}, lost {live['lost']}, "
            f"tick gaps {live['tick_gaps']} ({live['ticks_logged']}/{live['ticks_published']} ticks in live.lcm)"
            + (f"; {live['logger_problem']}" if live["logger_problem"] else "")
        )
    print(f"  wrote {out}/summary.json, candump.log, run.lcm{', live.lcm' if live else ''}, timeseries.npz and figures")
    return EXIT_OK if summary["bounded"] else EXIT_FAILED
