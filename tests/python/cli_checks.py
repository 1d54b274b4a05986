"""The check every bad-input test of the CLI shares: one line ``flexjoint: error: ...``, exit 2, nothing written."""

from __future__ import annotations

from pathlib import Path

import pytest

from flexjoint import cli


def fails_cleanly(argv: list[str], out: Path, capsys: pytest.CaptureFixture[str], message: str) -> None:
    """``flexjoint ARGV`` (which names ``out`` as its output folder) exits 2 with ``message`` in one line,
    and neither ``out`` nor a temporary sibling of it exists."""
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexjoint: error: ") and err.count("\n") == 1 and message in err, err
    assert [p.name for p in out.parent.iterdir() if p.name.lstrip(".").startswith(out.name)] == []
