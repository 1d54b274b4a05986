"""``flexjoint emulate`` against a drive that is already on the bus (README, firmware/ports/stm32g4/README.md)."""

from __future__ import annotations

import pytest

from guest import check_in_guest

pytestmark = pytest.mark.vcan


def test_emulate_runs_against_a_drive_started_by_hand() -> None:
    r = check_in_guest("emulate_checks.py", "emulate_by_hand")
    assert r["returncode"] == 0, r["stderr"]
    assert r["completed"] is True and r["bounded"] is True and r["mode"] == "lockstep"
    assert 0.0 < r["rms_error_rad"] < 0.01  # type: ignore[operator]  # tracks over [1, 3] s
    assert r["drive_exit"] == 0  # SIGTERM: 0 V, a final Heartbeat, exit 0
