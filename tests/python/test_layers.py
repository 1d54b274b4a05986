"""The package's rooms (docs/architecture.md): every import of a flexjoint module, at module level or
inside a function, goes to its own room or to one below it. Host tooling (``host``) and the command
line (``commands``, ``cli``) are imported by nothing under them."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "emulator" / "flexjoint"

BASE = {"core", "osutil", "resources"}
ALLOWED: dict[str, set[str]] = {
    "core": set(),
    "osutil": set(),
    "resources": set(),
    "__init__": set(),
    "can": {"core", "resources"},
    "plant": {"core", "can"},
    "lcm": {"core", "can", "resources"},
    "runs": BASE | {"can", "plant", "lcm"},
    "host": BASE | {"can", "plant", "lcm", "runs"},
    "pil": BASE | {"can", "plant", "lcm", "runs"},
    "commands": BASE | {"can", "plant", "lcm", "runs", "host", "pil"},
    "cli": BASE | {"can", "plant", "lcm", "runs", "host", "pil", "commands"},
    "__main__": {"cli"},
}
"""Room -> the rooms it may import besides itself."""


def room_of(module: str) -> str:
    """``flexjoint.runs.sim`` -> ``runs``; ``flexjoint.core`` -> ``core``."""
    parts = module.split(".")
    assert parts[0] == "flexjoint", module
    return parts[1] if len(parts) > 1 else "__init__"


def module_of(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__" and len(parts) > 2:
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every flexjoint import in the file, wherever it stands."""
    return imports_in(path.read_text(), module_of(path), path.name == "__init__.py")


def imports_in(source: str, module: str, is_package: bool) -> list[tuple[int, str]]:
    tree = ast.parse(source)
    here = module.split(".")
    package = here if is_package else here[:-1]
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "flexjoint"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolved against this module's package
                base = package[: len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "flexjoint":
                continue
            if target == "flexjoint":  # from flexjoint import core, runs
                found += [(node.lineno, f"flexjoint.{a.name}") for a in node.names]
            else:
                found.append((node.lineno, target))
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py"))


def test_every_module_is_in_a_known_room() -> None:
    rooms = {room_of(module_of(p)) for p in MODULES}
    assert rooms <= set(ALLOWED), rooms - set(ALLOWED)
    assert {"can", "plant", "lcm", "runs", "host", "commands"} <= rooms


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_imports_upward(path: Path) -> None:
    room = room_of(module_of(path))
    bad = [
        f"line {line}: {target}"
        for line, target in imports_of(path)
        if room_of(target) != room and room_of(target) not in ALLOWED[room]
    ]
    assert not bad, f"{path.relative_to(PACKAGE)} ({room}) may import only {sorted(ALLOWED[room])}: {bad}"


def test_the_check_sees_an_upward_import() -> None:
    """The checker itself: a plant module importing runs, host and commands (relative, absolute, in a
    function) is caught on every line."""
    source = "from ..runs import sim\nfrom flexjoint.host import bench\n\ndef f():\n    import flexjoint.commands.sim\n"
    found = imports_in(source, "flexjoint.plant.probe", is_package=False)
    assert [t for _, t in found] == ["flexjoint.runs", "flexjoint.host", "flexjoint.commands.sim"]
    assert all(room_of(t) not in ALLOWED["plant"] for _, t in found)
    assert imports_in("from . import arm\nfrom .. import core\n", "flexjoint.plant.probe", False) == [
        (1, "flexjoint.plant"),
        (2, "flexjoint.core"),
    ]
