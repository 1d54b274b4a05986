"""A part of LCM that is not installed is one line and exit 2, not a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

from flexjoint import cli
from flexjoint.lcm import types as lcm_types


def test_a_missing_lcm_gen_is_one_line_and_exit_2(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(lcm_types, "cache_dir", lambda kind: tmp_path / "cache" / kind)  # nothing generated yet
    monkeypatch.setattr(lcm_types.shutil, "which", lambda name: None)
    monkeypatch.setattr(lcm_types.sys, "executable", str(tmp_path / "bin" / "python"))  # no lcm-gen beside it
    lcm_types.types.cache_clear()
    try:
        assert cli.main(["sim", "lab", "--no-progress", "--out", str(tmp_path / "out")]) == 2
    finally:
        lcm_types.types.cache_clear()
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["flexjoint: error: lcm-gen not found: pip install lcm"]
    assert not (tmp_path / "out").exists()  # found before anything was written
