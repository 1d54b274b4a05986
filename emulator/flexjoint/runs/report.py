"""``flexjoint report``: a run's summary and figures computed from its LCM event log alone, and what
reading the log found wrong with it (``log_integrity``: truncation, corrupt or undecodable events,
implausible and missing ticks; ``lcm.log.LogIntegrity``)."""

from __future__ import annotations

import dataclasses
import math
import tempfile
from pathlib import Path

import numpy as np

from flexjoint.lcm import log as lcm_log
from flexjoint.lcm import types as lcm_types
from flexjoint.runs import outputs, scenario
from flexjoint.runs.summary import RunSummary, summarize


def from_log(log: Path, out_dir: Path | None = None) -> RunSummary:
    """The summary of the run in ``log`` (with ``log_integrity``, ``log_messages``, ``missing_ticks``),
    and its folder in ``out_dir`` if given. A damaged log is scored from its plausible ticks, and its
    verdict says it is damaged; a log without a readable scenario or tick is a LogError."""
    run_log = lcm_log.read_log(log)
    integrity = run_log.integrity
    if not run_log.toml:
        damage = f" ({integrity.text()})" if integrity.damaged else ""
        raise lcm_log.LogError(f"{log}: no readable {lcm_types.CH_SCENARIO} message: not a flexjoint run log{damage}")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scenario.toml"
        path.write_text(run_log.toml)
        sc = dataclasses.replace(scenario.load(str(path)), name=run_log.name)
    ticks = lcm_log.check_ticks(run_log, sc.rate_hz, sc.periods, sc.actuator.supply_v)
    if not ticks:
        raise lcm_log.LogError(f"{log}: no readable tick in it ({integrity.text()})")
    series = lcm_log.tick_series(ticks)
    inner_gaps = lcm_log.gaps(series["step"]) + int(series["step"][0])  # missing before the last tick logged
    stop_reason = (
        f"the log is damaged at byte {integrity.first_offset}: {integrity.first_problem}"
        if integrity.damaged
        else f"{inner_gaps} ticks missing from the log"
        if inner_gaps
        else None
    )
    supply = sc.actuator.supply_v
    applied = series["truth.u_applied"]
    saturated = float(np.mean(np.abs(applied) >= supply)) if len(applied) else 0.0
    summary = summarize(sc, series, wall_s=math.nan, saturated_fraction=saturated, stop_reason=stop_reason)
    summary.pop("wall_time_s")
    summary.pop("realtime_factor")
    if summary["completed"] and stop_reason is not None:  # every tick is there, something else is broken
        summary["verdict"] += f"; {stop_reason}"
    if summary["drive_errors"] and run_log.counts.get(lcm_types.CH_HEARTBEAT):  # over CAN: the drive's fault bits
        summary["first_drive_error"] = (
            lcm_types.drive_fault_text(*run_log.first_fault)
            if run_log.first_fault is not None
            else "drive in FAULT or no command, without fault bits in its Heartbeats"
        )
    summary["log_messages"] = run_log.counts
    summary["missing_ticks"] = integrity.missing_ticks
    summary["log_integrity"] = integrity.as_dict()
    if out_dir is not None:
        outputs.write_run(out_dir, sc, series, summary)
    return summary


def exit_status(summary: RunSummary) -> int:
    """``flexjoint report``'s exit status for a log it could score (docs/outputs.md): 0 for an intact
    log of a complete run, 1 for a damaged log or one with missing ticks (a run that did not complete,
    or a log that lost some); an unreadable log never gets here (2)."""
    integrity = summary["log_integrity"]
    return 1 if integrity["damaged"] or integrity["missing_ticks"] else 0
