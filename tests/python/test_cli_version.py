"""`flexjoint --version`: the installed package's version, as pyproject.toml gives it."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from flexjoint import cli

ROOT = Path(__file__).resolve().parents[2]


def test_version_is_the_packages(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        cli.main(["--version"])
    assert done.value.code == 0
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert capsys.readouterr().out.strip() == f"flexjoint {version}"
