"""Where the package finds its data and programs: the installed copy (``flexjoint/data``,
``flexjoint/bin``) or the source checkout."""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
DATA_DIR = PACKAGE_DIR / "data"  # what a wheel installs (the DBC, the LCM types)


def source_root() -> Path | None:
    """The checkout this package runs from (``pip install -e .``), or None for an installed wheel."""
    root = PACKAGE_DIR.parents[1]
    return root if (root / "CMakeLists.txt").exists() and (root / "firmware").is_dir() else None


def data_file(name: str, in_source: str) -> list[Path]:
    """The places to look for a data file, in order: the package's copy, then ``in_source`` in the checkout."""
    root = source_root()
    return [DATA_DIR / name] + ([root / in_source] if root is not None else [])


def package_program(name: str) -> Path | None:
    """A program the installed package carries in ``flexjoint/bin`` (``fj-drive``, which a wheel
    built by ``pip install .`` installs there), or None when it has none that runs. Looked up through
    the package's resources, so that an editable install's copy is seen too."""
    exe = Path(str(importlib.resources.files("flexjoint") / "bin" / name))
    return exe if exe.is_file() and os.access(exe, os.X_OK) else None
