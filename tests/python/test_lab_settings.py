"""tools/lab_settings.py, the one path from a scenario's TOML to C (the C tests, the fuzzers, the QEMU
benchmark and the stm32g4 images take their settings from it): the settings it writes configure the
drive exactly as the Python package's scenario loader does, for every built-in scenario."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flexjoint import core
from flexjoint.runs import scenario

ROOT = Path(__file__).resolve().parents[2]
ROW = re.compile(r'^\s*\{"([^"]+)", (\S+?)F\},$', re.M)


def written(name: str, out: Path) -> dict[str, float]:
    done = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "lab_settings.py"), name, "--out", str(out)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return {key: float(value) for key, value in ROW.findall(out.read_text())}


@pytest.mark.parametrize("name", scenario.builtin_names())
def test_the_c_settings_configure_the_drive_as_the_scenario_does(tmp_path: Path, name: str) -> None:
    settings = written(name, tmp_path / "settings.c")
    expected = scenario.load(name).drive_config()
    from_c = core.Config()
    for key, value in settings.items():
        from_c.set(key, value)
    table = core.params()
    assert set(settings) <= set(table) and len(settings) > 40
    for key in table:  # every parameter, written or left at the firmware's default
        assert np.float32(from_c.get(key)) == np.float32(expected.get(key)), key


def test_an_entry_it_cannot_read_is_an_error(tmp_path: Path) -> None:
    """A parameter table entry the generator cannot parse must stop it, never drop the setting."""
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import lab_settings
    finally:
        sys.path.pop(0)
    broken = tmp_path / "fj_params.c"
    broken.write_text(
        'PARAM("a.b", CFG(a.b), FJ_PARAM_FLOAT, 0.0F, 1.0F, 0U, "", "", "doc"),\n'
        'PARAM("c.d", CFG(c.d) FJ_PARAM_FLOAT, 0.0F, 1.0F, 0U, "", "", "doc"),\n'
    )
    with pytest.raises(lab_settings.SettingsError, match="2 parameter entries, 1 readable"):
        lab_settings.table((broken,))
