"""Shared fixtures: whole-scenario runs are computed once per test session."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # reference_controller.py lives beside the tests

from flexjoint.runs import (
    scenario,
    sim,
)


def require_tools(missing: list[str], install: str) -> None:
    """Fails the calling test when a tool it measures with is missing: tools/setup.sh installs every
    one, so a missing tool is a broken set-up, never a skipped (and silently passed) test."""
    if missing:
        pytest.fail(f"needs {' and '.join(missing)}: run tools/setup.sh ({install})", pytrace=False)


@pytest.fixture(scope="session")
def lab_run() -> sim.SimResult:
    return sim.run(scenario.load("lab"), progress=False)


@pytest.fixture(scope="session")
def paper_run() -> sim.SimResult:
    return sim.run(scenario.load("paper"), progress=False)
