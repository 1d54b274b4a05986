"""Scenarios: one TOML file fixes the arm, the sensors, the drive's configuration and the run.

A scenario is flattened to dotted names (``plant.J1``, ``controller.c1``, ``reference.amplitude``).
``--set-file FILE`` overlays (TOML files with the same tables, applied in order) and then
``--set name=value`` items override any of them, so ``--set`` wins. Who owns which names:

* the drive (the C core's parameter table, ``fj_params.h``): ``control.*``, ``controller.*``,
  ``nominal.*``, ``reference.*``, ``estimator.*`` and the sensor scalings ``sensors.encoder_cpr_*``,
  ``sensors.adc_bits``, ``sensors.adc_range_a`` (read by both sides, so they always agree);
* the emulator: ``plant.*`` (the true arm: ``plant.preset`` fills the fields it does not set),
  ``actuator.supply_v``, ``actuator.delay_s`` and ``bus.*`` (the timing model, ``timing.py``), the other ``sensors.*`` (noise, offsets, seed) and ``faults.*`` (fault
  injection on the bus, ``faults.py``);
* the run: ``scenario.duration_s``, ``scenario.window_start_s``, ``scenario.window_end_s``;
* ``flexjoint compare``: ``[[compare.variants]]`` tables (``label = "..."``, ``set = ["NAME=VALUE", ...]``)
  add rows to its table (``Scenario.variants``).

``nominal.*`` (the drive's belief, used by the nominal-gain scaling) defaults to the preset's values,
not to the overridden ``plant.*``: ``--set plant.Kt=0.025`` changes the arm, not the drive.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import tomllib

from flexjoint import core
from flexjoint.plant.arm import PRESETS, PlantParams
from flexjoint.plant.faults import FaultParams, fault_keys
from flexjoint.plant.sensors import SensorParams
from flexjoint.plant.timing import Timing

NOMINAL_FIELDS = ("K", "J1", "N", "Kt", "J2", "L", "R", "Kb", "F1", "F2", "m", "d", "g")
OVERLAYS_KEY = "scenario.overlays"
RUN_KEYS = {"scenario.description": str, "scenario.duration_s": float,
            "scenario.window_start_s": float, "scenario.window_end_s": float}
EMULATOR_KEYS = {"plant.preset": str, "plant.x0": list, "plant.substep_s": float, "actuator.supply_v": float,
                 "actuator.delay_s": float, "bus.bitrate": int, "bus.transmission_model": bool}
EMULATOR_DEFAULTS = {"actuator.delay_s": 0.0, "bus.bitrate": 1_000_000, "bus.transmission_model": True}
VARIANTS_KEY = "compare.variants"

Variant = tuple[str, tuple[str, ...]]
"""A row of ``flexjoint compare``: its label and the ``--set`` items that make it."""


class ScenarioError(ValueError):
    """A scenario that cannot run, with a message naming the setting."""


def builtin_names() -> list[str]:
    folder = importlib.resources.files("flexjoint") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def _flatten(tree: Mapping[str, object], prefix: str = "") -> dict[str, object]:
    flat: dict[str, object] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def _parse(text: str, source: str) -> dict[str, object]:
    try:
        return _flatten(tomllib.loads(text))
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{source}: {err}") from None


def builtin_overlays() -> list[str]:
    """The overlays shipped with the package (``scenarios/overlays/NAME.toml``), by name."""
    folder = importlib.resources.files("flexjoint") / "scenarios" / "overlays"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def read_overlay(path: Path | str) -> dict[str, object]:
    """A ``--set-file`` overlay: a TOML file whose tables flatten to dotted names like a scenario's,
    or the name of a built-in one (``paper-p1``: the paper's exact law with the gains P1)."""
    if not Path(path).exists() and str(path) in builtin_overlays():
        text = (importlib.resources.files("flexjoint") / "scenarios" / "overlays" / f"{path}.toml").read_text()
        return _parse(text, f"--set-file {path}")
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as err:
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise ScenarioError(f"--set-file {path}: {reason}") from None
    return _parse(text, f"--set-file {path}")


def _variants(value: object) -> tuple[Variant, ...]:
    """The ``[[compare.variants]]`` tables of a scenario, checked."""
    rows = value if isinstance(value, list) else [value]
    ok = all(isinstance(v, dict) and set(v) == {"label", "set"} and isinstance(v["label"], str)
             and isinstance(v["set"], list) and all(isinstance(x, str) for x in v["set"]) for v in rows)
    if not ok:
        raise ScenarioError(f"{VARIANTS_KEY}: must be [[compare.variants]] tables with label = \"...\" "
                            "and set = [\"NAME=VALUE\", ...]")
    return tuple((v["label"], tuple(v["set"])) for v in rows)  # type: ignore[index]


def parse_override(text: str) -> tuple[str, object]:
    """``name=value``; the value is read as TOML (numbers, true/false, [lists], "strings") or else kept as text."""
    name, sep, raw = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ScenarioError(f"--set expects name=value (got {text!r})")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return name, value


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario."""

    name: str
    values: dict[str, object]
    variants: tuple[Variant, ...] = ()
    """Rows the scenario adds to ``flexjoint compare`` (``[[compare.variants]]``)."""

    def __getitem__(self, key: str) -> object:
        return self.values[key]

    @property
    def duration_s(self) -> float:
        return float(self.values["scenario.duration_s"])  # type: ignore[arg-type]

    @property
    def window_s(self) -> tuple[float, float]:
        return (float(self.values["scenario.window_start_s"]),  # type: ignore[arg-type]
                float(self.values["scenario.window_end_s"]))  # type: ignore[arg-type]

    @property
    def rate_hz(self) -> float:
        return float(self.values["control.rate_hz"])  # type: ignore[arg-type]

    def timing(self) -> Timing:
        """The bus and power-stage timing of this scenario (``plant.timing``)."""
        return Timing(int(self["bus.bitrate"]), bool(self["bus.transmission_model"]),  # type: ignore[call-overload]
                      float(self["actuator.delay_s"]), self.rate_hz)  # type: ignore[arg-type]

    def plant_params(self) -> PlantParams:
        fields = {f.name: self.values[f"plant.{f.name}"] for f in dataclasses.fields(PlantParams)}
        return PlantParams(**fields).validate()  # type: ignore[arg-type]

    def sensor_params(self) -> SensorParams:
        fields = {f.name: self.values[f"sensors.{f.name}"] for f in dataclasses.fields(SensorParams)}
        return SensorParams(**fields).validate()  # type: ignore[arg-type]

    def drive_settings(self) -> dict[str, object]:
        """The settings that configure the drive (the C core's parameter names)."""
        table = core.params()
        return {k: v for k, v in self.values.items() if k in table}

    def drive_config(self) -> core.Config:
        try:
            config = core.Config(self.drive_settings())
        except core.CoreError as err:
            raise ScenarioError(str(err)) from None
        try:
            config.check()
        except core.CoreError as err:
            raise ScenarioError(f"{err} (at control.rate_hz = {self.rate_hz:g})") from None
        return config


def known_keys() -> set[str]:
    keys = set(RUN_KEYS) | set(EMULATOR_KEYS) | set(core.params())
    keys |= {f"plant.{f.name}" for f in dataclasses.fields(PlantParams)}
    keys |= {f"sensors.{f.name}" for f in dataclasses.fields(SensorParams)}
    return keys | fault_keys()


def load(name_or_path: str, overrides: Iterable[str] = (), overlays: Iterable[Path | str] = ()) -> Scenario:
    """Loads a built-in scenario by name (``lab``, ``paper``) or a TOML file, applies the scenario's own
    ``scenario.overlays`` (built-in names or paths), then the ``--set-file`` ``overlays`` in order, then
    the ``--set`` overrides, and validates everything, so that nothing is written for a scenario that
    cannot run. The resolved scenario (``scenario.toml`` of a run) holds the values, not the overlays."""
    path = Path(name_or_path)
    if path.suffix == ".toml" and path.exists():
        text, name = path.read_text(), path.stem
    elif name_or_path in builtin_names():
        text = (importlib.resources.files("flexjoint") / "scenarios" / f"{name_or_path}.toml").read_text()
        name = name_or_path
    else:
        raise ScenarioError(f"no scenario {name_or_path!r}: built-in ones are {', '.join(builtin_names())}, "
                            "or give a path to a .toml file")
    values = _parse(text, name_or_path)
    own = values.pop(OVERLAYS_KEY, [])  # the scenario's own overlays (e.g. lab's tuned gains), first
    if not isinstance(own, list) or not all(isinstance(o, str) for o in own):
        raise ScenarioError(f"{name_or_path}: {OVERLAYS_KEY} = {own!r}: must be a list of overlay names or paths")
    for overlay in [*own, *overlays]:
        values.update(read_overlay(overlay))
    for item in overrides:
        key, value = parse_override(item)
        values[key] = value
    variants = _variants(values.pop(VARIANTS_KEY)) if VARIANTS_KEY in values else ()

    preset_name = values.get("plant.preset", "")
    if preset_name not in PRESETS:
        raise ScenarioError(f"plant.preset = {preset_name!r}: must be one of {', '.join(PRESETS)}")
    preset = PRESETS[str(preset_name)]
    for f in dataclasses.fields(PlantParams):
        values.setdefault(f"plant.{f.name}", getattr(preset, f.name))
    for field in NOMINAL_FIELDS:
        values.setdefault(f"nominal.{field}", getattr(preset, field))
    for f in dataclasses.fields(SensorParams):
        values.setdefault(f"sensors.{f.name}", f.default)
    for f in dataclasses.fields(FaultParams):
        values.setdefault(f"faults.{f.name}", f.default)
    values.setdefault("scenario.description", "")
    for key, default in EMULATOR_DEFAULTS.items():
        values.setdefault(key, default)
    defaults = core.Config()
    for key, info in core.params().items():
        if key not in values:
            values[key] = core.from_wire(info, defaults.get(key))

    unknown = sorted(set(values) - known_keys())
    if unknown:
        raise ScenarioError(f"unknown setting {unknown[0]!r}; `flexjoint params` lists the drive's, "
                            "and plant.*, sensors.*, actuator.*, bus.*, scenario.* are the emulator's")
    missing = sorted((set(RUN_KEYS) | set(EMULATOR_KEYS)) - set(values))
    if missing:
        raise ScenarioError(f"{name}: missing setting {missing[0]!r}")
    scenario = Scenario(name, values, variants)
    _validate(scenario)
    return scenario


def _number(name: str, value: object, minimum: float, inclusive: bool) -> float:
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
    if not ok or (value < minimum if inclusive else value <= minimum):  # type: ignore[operator]
        raise ScenarioError(f"{name} = {value!r}: must be a finite number {'>=' if inclusive else '>'} {minimum:g}")
    return float(value)  # type: ignore[arg-type]


def _validate(s: Scenario) -> None:
    duration = _number("scenario.duration_s", s["scenario.duration_s"], 0.0, inclusive=False)
    start = _number("scenario.window_start_s", s["scenario.window_start_s"], 0.0, inclusive=True)
    end = _number("scenario.window_end_s", s["scenario.window_end_s"], 0.0, inclusive=False)
    if not 0.0 <= start < end <= duration:
        raise ScenarioError(f"scenario window [{start:g}, {end:g}] s must lie inside [0, {duration:g}] s")
    _number("actuator.supply_v", s["actuator.supply_v"], 0.0, inclusive=False)
    _number("actuator.delay_s", s["actuator.delay_s"], 0.0, inclusive=True)
    bitrate = s["bus.bitrate"]
    if isinstance(bitrate, bool) or not isinstance(bitrate, int) or not 10_000 <= bitrate <= 1_000_000:
        raise ScenarioError(f"bus.bitrate = {bitrate!r}: must be an integer number of bit/s in [10000, 1000000] (classic CAN)")
    if not isinstance(s["bus.transmission_model"], bool):
        raise ScenarioError(f"bus.transmission_model = {s['bus.transmission_model']!r}: must be true or false")
    x0 = s["plant.x0"]
    if not isinstance(x0, list) or len(x0) != 5:
        raise ScenarioError(f"plant.x0 = {x0!r}: must be a list of 5 numbers (q1, q1', q2, q2', i)")
    try:
        s.plant_params()
        s.sensor_params()
        FaultParams(**{f.name: s[f"faults.{f.name}"] for f in dataclasses.fields(FaultParams)}).validate()
    except (TypeError, ValueError) as err:
        raise ScenarioError(str(err)) from None
    s.drive_config()
