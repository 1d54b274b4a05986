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


@pytest.fixture(scope="session")
def lab_run() -> sim.SimResult:
    return sim.run(scenario.load("lab"), progress=False)


@pytest.fixture(scope="session")
def paper_run() -> sim.SimResult:
    return sim.run(scenario.load("paper"), progress=False)
