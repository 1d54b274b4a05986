"""The one progress bar of every long run (sim, a run over a bus, a campaign, a study)."""

from __future__ import annotations

from typing import Never

from tqdm import tqdm


def progress_bar(total: int, desc: str, unit: str, progress: bool | None) -> tqdm[Never]:  # no iterable: its item type is Never
    """A tqdm bar on stderr: ``progress`` None shows it on a terminal only, True always, False never;
    it redraws at most twice a second and clears itself at the end."""
    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        unit_scale=True,
        disable=None if progress is None else not progress,
        mininterval=0.5,
        leave=False,
    )
