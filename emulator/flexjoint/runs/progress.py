"""The one progress bar of every long run (sim, a run over a bus, a campaign, a study)."""

from __future__ import annotations

import os
import sys
from typing import Never

from tqdm import tqdm

LINES_ENV = "FLEXJOINT_PROGRESS"
"""Set to ``lines``: where the bar would not show (stderr is no terminal), a plain progress line every
``LINE_INTERVAL_S`` instead, for logs (a run in the UML guest without a terminal sets it, docs/vcan.md)."""
LINE_INTERVAL_S = 5.0


class _Lines(tqdm):  # type: ignore[type-arg]  # tqdm[Never], as progress_bar's
    """Progress as whole lines (a state every ``mininterval`` and the last one), never a ``\\r``."""

    monitor_interval = 0  # no monitor thread: lines come from update() only
    printed = ""

    def display(self, msg: str | None = None, pos: int | None = None) -> bool:
        line = str(self)
        if msg in (None, "") and line != self.printed:  # "": close() clearing the bar: the last state
            self.printed = line
            self.fp.write(line + "\n")
            self.fp.flush()
        return False  # nothing on the line to clear


def progress_bar(total: int, desc: str, unit: str, progress: bool | None) -> tqdm[Never]:  # no iterable: its item type is Never
    """A tqdm bar on stderr: ``progress`` None shows it on a terminal only, True always, False never;
    it redraws at most twice a second and clears itself at the end. With ``progress`` None, no
    terminal and ``FLEXJOINT_PROGRESS=lines``: a line every 5 s and one at the end instead."""
    if progress is None and os.environ.get(LINES_ENV) == "lines" and not sys.stderr.isatty():
        lines: tqdm[Never] = _Lines(
            total=total,
            desc=desc,
            unit=unit,
            file=sys.stderr,
            mininterval=LINE_INTERVAL_S,
            miniters=1,  # a look at the clock at every update, however the rate changes
            bar_format="{desc}: {percentage:3.0f}% ({n_fmt}/{total_fmt} {unit}s, {elapsed} elapsed, {remaining} to go)",
            leave=False,
        )
        return lines
    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        unit_scale=True,
        disable=None if progress is None else not progress,
        mininterval=0.5,
        leave=False,
    )
