#!/usr/bin/env python3
"""Writes a scenario's drive settings as C: the one path from a scenario's TOML to the firmware.

The settings are what ``flexjoint`` hands the drive for that scenario: every value of the
scenario's own file, of its ``scenario.overlays`` (in order) and of the ``--set`` items that names a
parameter of the drive's table (firmware/core/fj_params.c and firmware/drive/fj_drive_config.c),
and ``nominal.*`` from the ``plant.preset`` where the scenario leaves them, enumerations and booleans
as their indices. The C file defines one ``fj_drive_setting_t`` array (fj_drive_config.h), applied
over ``fj_drive_config_default()`` with ``fj_drive_config_apply()``:

    lab_settings.py lab --out fj_lab_settings.c --symbol fj_lab_settings     # tests, fuzzers, bench.c
    lab_settings.py lab --out fj_g4_config.c --symbol fj_g4_settings --set controller.c1=40
    lab_settings.py out/hil-lab/scenario.toml --out ... ;  lab_settings.py "" --out ...  (no settings)

Standard library only (tomllib): a build reads the TOML files and the C tables as text and imports
nothing of the flexjoint package (the plant presets are read from its source with ``ast``). CMake runs
it at build time (cmake/fj_settings.cmake). The file is rewritten only when its text changes.
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "emulator" / "flexjoint"
TABLES = (ROOT / "firmware" / "core" / "fj_params.c", ROOT / "firmware" / "drive" / "fj_drive_config.c")
# A table entry, over as many lines as the formatter gives it:
# PARAM("name", offset, FJ_PARAM_TYPE, min, max, flags, "unit", "choices", ...
ENTRY = re.compile(
    r'\b(?:PARAM|FJ_PARAM_ENTRY)\(\s*"([^"]+)",\s*\w+\([^)]*\),\s*(FJ_PARAM_\w+),\s*[^,]+,\s*[^,]+,'
    r'\s*[^,]+,\s*"[^"]*",\s*"([^"]*)"'
)
STARTS = re.compile(r'\b(?:PARAM|FJ_PARAM_ENTRY)\(\s*"')
"""Where an entry starts: every one of them must parse (a missed one would drop a setting silently)."""


class SettingsError(ValueError):
    """A scenario whose settings cannot be written, with a message naming the file or setting."""


def table(paths: tuple[Path, ...] = TABLES) -> dict[str, tuple[str, tuple[str, ...]]]:
    """The drive's parameters by name: (type, enumeration choices)."""
    entries: dict[str, tuple[str, tuple[str, ...]]] = {}
    for path in paths:
        text = path.read_text()
        found = ENTRY.findall(text)
        if len(found) != len(STARTS.findall(text)):
            raise SettingsError(f"{path}: {len(STARTS.findall(text))} parameter entries, {len(found)} readable")
        for name, kind, choices in found:
            entries[name] = (kind, tuple(c for c in choices.split(",") if c))
    if not entries:
        raise SettingsError(f"no parameter entries found in {', '.join(map(str, paths))}")
    return entries


def presets(package: Path = PACKAGE) -> dict[str, dict[str, float]]:
    """The plant presets (``PRESETS = {"lab": PlantParams(J1=..., ...), ...}``) read from the package's
    source without importing it."""
    for path in sorted(package.rglob("*.py")):
        text = path.read_text()
        if "PRESETS" not in text:
            continue
        for node in ast.walk(ast.parse(text)):
            target = (
                node.target
                if isinstance(node, ast.AnnAssign)
                else (node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1 else None)
            )
            if isinstance(target, ast.Name) and target.id == "PRESETS" and isinstance(node.value, ast.Dict):
                found = {}
                for key, call in zip(node.value.keys, node.value.values, strict=True):
                    if isinstance(key, ast.Constant) and isinstance(call, ast.Call):
                        found[str(key.value)] = {
                            k.arg: float(ast.literal_eval(k.value)) for k in call.keywords if k.arg is not None
                        }
                return found
    raise SettingsError(f"no PRESETS table in {package}")


def _flatten(tree: dict[str, object], prefix: str = "") -> dict[str, object]:
    flat: dict[str, object] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _read(path: Path) -> dict[str, object]:
    try:
        return _flatten(tomllib.loads(path.read_text()))
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise SettingsError(f"{path}: {err}") from None


def _overlay_path(name: str, package: Path) -> Path:
    path = Path(name)
    return path if path.suffix == ".toml" and path.exists() else package / "scenarios" / "overlays" / f"{name}.toml"


def _override(item: str) -> tuple[str, object]:
    key, sep, text = item.partition("=")
    if not sep or not key.strip():
        raise SettingsError(f"--set {item!r}: expected NAME=VALUE")
    try:
        return key.strip(), tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return key.strip(), text.strip()


def resolve(scenario: str, overrides: list[str], package: Path = PACKAGE) -> tuple[dict[str, object], list[Path]]:
    """The scenario's flattened values (own file, its overlays, the overrides) and the files read."""
    path = Path(scenario)
    if not (path.suffix == ".toml" and path.exists()):
        path = package / "scenarios" / f"{scenario}.toml"
    if not path.exists():
        raise SettingsError(f"no scenario {scenario!r} (a built-in name or a path to a .toml file)")
    values = _read(path)
    files = [path]
    own = values.pop("scenario.overlays", [])
    if not isinstance(own, list):
        raise SettingsError(f"{path}: scenario.overlays must be a list")
    for name in own:
        overlay = _overlay_path(str(name), package)
        values.update(_read(overlay))
        files.append(overlay)
    for item in overrides:
        key, value = _override(item)
        values[key] = value
    return values, files


def wire_value(name: str, value: object, kind: str, choices: tuple[str, ...]) -> float:
    """A scenario value as the float the table takes (enumerations by index, booleans 0/1)."""
    if kind == "FJ_PARAM_ENUM" and isinstance(value, str):
        if value not in choices:
            raise SettingsError(f"{name} = {value!r}: must be one of {', '.join(choices)}")
        return float(choices.index(value))
    if isinstance(value, bool):
        return 1.0 if value else 0.0
    if isinstance(value, (int, float)):
        return float(value)
    raise SettingsError(f"{name} = {value!r}: not a number")


def settings(
    scenario: str, overrides: list[str], package: Path = PACKAGE, tables: tuple[Path, ...] = TABLES
) -> tuple[list[tuple[str, float]], list[Path]]:
    """The drive settings of a scenario in table order, and the files they came from."""
    params = table(tables)
    values, files = resolve(scenario, overrides, package)
    preset_name = values.get("plant.preset")
    if preset_name is not None:
        plant = presets(package)
        if preset_name not in plant:
            raise SettingsError(f"plant.preset = {preset_name!r}: must be one of {', '.join(plant)}")
        for field, value in plant[str(preset_name)].items():
            if f"nominal.{field}" in params:
                values.setdefault(f"nominal.{field}", value)  # the drive's belief defaults to the preset
    order = list(params)
    items = [(k, wire_value(k, v, *params[k])) for k, v in values.items() if k in params]
    return sorted(items, key=lambda kv: order.index(kv[0])), files


def c_float(value: float) -> str:
    text = repr(float(value))  # the shortest decimal that round-trips; the compiler rounds it to float
    if "inf" in text or "nan" in text:
        raise SettingsError(f"not a finite number: {value}")
    return text + "F"


def render(source: str, symbol: str, entries: list[tuple[str, float]]) -> str:
    lines = [
        f"/* Generated by tools/lab_settings.py; do not edit. Settings: {source.replace('*/', '* /')}. */\n",
        '#include "fj_drive_config.h"\n\n',
    ]
    if entries:
        lines.append(f"const fj_drive_setting_t {symbol}[] = {{\n")
        lines += [f'    {{"{name}", {c_float(value)}}},\n' for name, value in entries]
        lines.append("};\n")
    else:
        lines.append(f'const fj_drive_setting_t {symbol}[] = {{{{"", 0.0F}}}}; /* C99: no empty arrays */\n')
    lines.append(f"const uint32_t {symbol}_count = {len(entries)}U;\n")
    return "".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="lab", help="built-in name or a .toml; empty: no settings")
    parser.add_argument("--out", type=Path, help="the C file to write (default: print it)")
    parser.add_argument("--symbol", default="fj_lab_settings", help="the array's name (and NAME_count)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args(argv)
    try:
        if args.scenario:
            entries, _ = settings(args.scenario, args.overrides)
            source = f"scenario {Path(args.scenario).stem}" + "".join(f" --set {o}" for o in args.overrides)
        elif args.overrides:
            raise SettingsError("--set needs a scenario")
        else:
            entries, source = [], "fj_drive_config_default() (paper, Section IV)"
        text = render(source, args.symbol, entries)
    except SettingsError as err:
        print(f"lab_settings.py: {err}", file=sys.stderr)
        return 2
    if args.out is None:
        sys.stdout.write(text)
    elif not args.out.exists() or args.out.read_text() != text:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
