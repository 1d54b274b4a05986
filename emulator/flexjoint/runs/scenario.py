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
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flexjoint import core
from flexjoint.plant.arm import PRESETS, PlantParams
from flexjoint.plant.faults import FaultParams, fault_keys
from flexjoint.plant.sensors import SensorParams
from flexjoint.plant.timing import Timing

NOMINAL_FIELDS = ("K", "J1", "N", "Kt", "J2", "L", "R", "Kb", "F1", "F2", "m", "d", "g")
OVERLAYS_KEY = "scenario.overlays"
RUN_KEYS = {
    "scenario.description": str,
    "scenario.duration_s": float,
    "scenario.window_start_s": float,
    "scenario.window_end_s": float,
}
EMULATOR_KEYS = {
    "plant.preset": str,
    "plant.x0": list,
    "plant.substep_s": float,
    "actuator.supply_v": float,
    "actuator.delay_s": float,
    "bus.bitrate": int,
    "bus.transmission_model": bool,
}
EMULATOR_DEFAULTS = {"actuator.delay_s": 0.0, "bus.bitrate": 1_000_000, "bus.transmission_model": True}
VARIANTS_KEY = "compare.variants"

Variant = tuple[str, tuple[str, ...]]
"""A row of ``flexjoint compare``: its label and the ``--set`` items that make it."""


MAX_PERIODS = 1_000_000
"""The longest run, in control periods (1000 s at 1 kHz): every period's series stay in memory,
about 200 bytes a period, so a run is bounded to some 200 MB."""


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
    ok = all(
        isinstance(v, dict)
        and set(v) == {"label", "set"}
        and isinstance(v["label"], str)
        and isinstance(v["set"], list)
        and all(isinstance(x, str) for x in v["set"])
        for v in rows
    )
    if not ok:
        raise ScenarioError(
            f'{VARIANTS_KEY}: must be [[compare.variants]] tables with label = "..." and set = ["NAME=VALUE", ...]'
        )
    tables: list[dict[str, Any]] = [v for v in rows if isinstance(v, dict)]
    return tuple((str(v["label"]), tuple(str(x) for x in v["set"])) for v in tables)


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
class RunSettings:
    """``[scenario]``: what a run covers."""

    description: str
    duration_s: float
    window_start_s: float
    window_end_s: float
    """The RMS window [start, end] of the summary, s."""


@dataclass(frozen=True)
class ActuatorSettings:
    """``[actuator]``: the power stage."""

    supply_v: float
    """It cannot exceed its supply (eq. (5))."""
    delay_s: float
    """Dead time from a command's arrival to the voltage, s."""


@dataclass(frozen=True)
class BusSettings:
    """``[bus]``: the timing model of the frames (``plant.timing``)."""

    bitrate: int
    transmission_model: bool


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario: typed sections for the emulator's and the run's settings, and
    ``values``, every setting by its dotted name (the drive's are the C core's parameter table, which
    ``drive_config`` checks; ``number``, ``integer`` and ``text`` read them typed)."""

    name: str
    values: dict[str, object]
    run: RunSettings
    plant: PlantParams
    x0: tuple[float, ...]
    """The arm's initial state (q1, q1', q2, q2', i)."""
    substep_s: float
    """The RK4 sub-step of the plant, s."""
    sensors: SensorParams
    actuator: ActuatorSettings
    bus: BusSettings
    faults: FaultParams
    variants: tuple[Variant, ...] = ()
    """Rows the scenario adds to ``flexjoint compare`` (``[[compare.variants]]``)."""

    def __getitem__(self, key: str) -> object:
        return self.values[key]

    def number(self, key: str) -> float:
        """A setting that is a number (``controller.u_N``, ``reference.amplitude``, ``plant.J1``)."""
        value = self.values[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{key} = {value!r}: not a number")
        return float(value)

    def integer(self, key: str) -> int:
        """A setting that is a whole number (``drive.node``)."""
        value = self.values[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value:
            raise ScenarioError(f"{key} = {value!r}: not a whole number")
        return int(value)

    def text(self, key: str) -> str:
        """A setting that is a name (``control.law``, ``controller.variant``)."""
        return str(self.values[key])

    @property
    def duration_s(self) -> float:
        return self.run.duration_s

    @property
    def window_s(self) -> tuple[float, float]:
        return (self.run.window_start_s, self.run.window_end_s)

    @property
    def rate_hz(self) -> float:
        return self.number("control.rate_hz")

    @property
    def periods(self) -> int:
        """Control periods of the whole run."""
        return int(round(self.duration_s * self.rate_hz))

    def timing(self) -> Timing:
        """The bus and power-stage timing of this scenario (``plant.timing``)."""
        return Timing(self.bus.bitrate, self.bus.transmission_model, self.actuator.delay_s, self.rate_hz)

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
        raise ScenarioError(
            f"no scenario {name_or_path!r}: built-in ones are {', '.join(builtin_names())}, or give a path to a .toml file"
        )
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
        raise ScenarioError(
            f"unknown setting {unknown[0]!r}; `flexjoint params` lists the drive's, "
            "and plant.*, sensors.*, actuator.*, bus.*, scenario.* are the emulator's"
        )
    missing = sorted((set(RUN_KEYS) | set(EMULATOR_KEYS)) - set(values))
    if missing:
        raise ScenarioError(f"{name}: missing setting {missing[0]!r}")
    return _typed(name, values, variants)


def _number(name: str, value: object, minimum: float, inclusive: bool) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or (value < minimum if inclusive else value <= minimum)
    ):
        raise ScenarioError(f"{name} = {value!r}: must be a finite number {'>=' if inclusive else '>'} {minimum:g}")
    return float(value)


def _fields(cls: type, prefix: str, values: dict[str, object]) -> dict[str, Any]:
    return {f.name: values[f"{prefix}.{f.name}"] for f in dataclasses.fields(cls)}


def _typed(name: str, values: dict[str, object], variants: tuple[Variant, ...]) -> Scenario:
    """The scenario of checked ``values``, every section typed; a ScenarioError names what is wrong."""
    duration = _number("scenario.duration_s", values["scenario.duration_s"], 0.0, inclusive=False)
    start = _number("scenario.window_start_s", values["scenario.window_start_s"], 0.0, inclusive=True)
    end = _number("scenario.window_end_s", values["scenario.window_end_s"], 0.0, inclusive=False)
    if not 0.0 <= start < end <= duration:
        raise ScenarioError(f"scenario window [{start:g}, {end:g}] s must lie inside [0, {duration:g}] s")
    rate = values["control.rate_hz"]
    if isinstance(rate, (int, float)) and not isinstance(rate, bool) and math.isfinite(rate) and rate > 0:
        if duration * rate > MAX_PERIODS:  # the drive's table checks the rate itself
            raise ScenarioError(
                f"scenario.duration_s = {duration:g} s is {duration * rate:.3g} control periods at "
                f"control.rate_hz = {rate:g}: at most {MAX_PERIODS} periods a run ({MAX_PERIODS / rate:g} s at that rate)"
            )
    actuator = ActuatorSettings(
        _number("actuator.supply_v", values["actuator.supply_v"], 0.0, inclusive=False),
        _number("actuator.delay_s", values["actuator.delay_s"], 0.0, inclusive=True),
    )
    u_n = values.get("controller.u_N")
    if isinstance(u_n, (int, float)) and not isinstance(u_n, bool) and u_n > actuator.supply_v:  # NaN: the drive's table
        raise ScenarioError(
            f"controller.u_N = {u_n:g} V exceeds actuator.supply_v = {actuator.supply_v:g} V: "
            "the drive cannot command more than its power stage's supply"
        )
    bitrate = values["bus.bitrate"]
    if isinstance(bitrate, bool) or not isinstance(bitrate, int) or not 10_000 <= bitrate <= 1_000_000:
        raise ScenarioError(f"bus.bitrate = {bitrate!r}: must be an integer number of bit/s in [10000, 1000000] (classic CAN)")
    transmission_model = values["bus.transmission_model"]
    if not isinstance(transmission_model, bool):
        raise ScenarioError(f"bus.transmission_model = {transmission_model!r}: must be true or false")
    x0 = values["plant.x0"]
    if (
        not isinstance(x0, list)
        or len(x0) != 5
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in x0)
    ):
        raise ScenarioError(f"plant.x0 = {x0!r}: must be a list of 5 numbers (q1, q1', q2, q2', i)")
    substep = _number("plant.substep_s", values["plant.substep_s"], 0.0, inclusive=False)
    try:
        plant = PlantParams(**_fields(PlantParams, "plant", values)).validate()
        sensors = SensorParams(**_fields(SensorParams, "sensors", values)).validate()
        faults = FaultParams(**_fields(FaultParams, "faults", values)).validate()
    except (TypeError, ValueError) as err:
        raise ScenarioError(str(err)) from None
    run = RunSettings(str(values["scenario.description"]), duration, start, end)
    scenario = Scenario(
        name,
        values,
        run,
        plant,
        tuple(float(v) for v in x0),
        substep,
        sensors,
        actuator,
        BusSettings(bitrate, transmission_model),
        faults,
        variants,
    )
    scenario.drive_config()
    return scenario
