"""``flexjoint report``: a run's summary and figures computed from its LCM event log alone."""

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
    name, toml_text, series, counts = lcm_log.read_log(log)
    if not toml_text:
        raise scenario.ScenarioError(f"{log}: no {lcm_types.CH_SCENARIO} message: not a flexjoint run log")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scenario.toml"
        path.write_text(toml_text)
        sc = dataclasses.replace(scenario.load(str(path)), name=name)
    supply = sc.actuator.supply_v
    applied = series["truth.u_applied"]
    saturated = float(np.mean(np.abs(applied) >= supply)) if len(applied) else 0.0
    summary = summarize(sc, series, wall_s=math.nan, saturated_fraction=saturated)
    summary.pop("wall_time_s")
    summary.pop("realtime_factor")
    if summary["drive_errors"] and counts.get(lcm_types.CH_HEARTBEAT):  # a run over CAN: name the drive's fault bits
        fault = lcm_log.first_heartbeat_fault(log)
        summary["first_drive_error"] = (
            lcm_types.drive_fault_text(*fault)
            if fault is not None
            else "drive in FAULT or no command, without fault bits in its Heartbeats"
        )
    summary["log_messages"] = counts
    summary["missing_ticks"] = lcm_log.gaps(series["step"])
    if out_dir is not None:
        outputs.write_run(out_dir, sc, series, summary)
    return summary
