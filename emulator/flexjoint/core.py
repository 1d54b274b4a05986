"""ctypes binding of the C99 firmware core (firmware/core), built as ``libflexjoint_core.so``.

The Python side never mirrors the C configuration structs: parameters go through the drive's one
table (``fj_drive_config.h``: the core's ``fj_params.h`` entries and the drive's own, by the wire
index the CAN parameter service uses) by name, and internal signals come back through
``fj_signals.h``. So a parameter or signal added in C appears here without any Python change.

The library is the one ``pip install -e .`` built into ``flexjoint/_native``; the environment
variable ``FLEXJOINT_CORE_LIB`` points at another build (e.g. one with sanitizers).
"""

from __future__ import annotations

import ctypes
import functools
import importlib.resources
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

LIB_NAME = "libflexjoint_core.so"

FJ_PARAM_FLOAT, FJ_PARAM_UINT, FJ_PARAM_BOOL, FJ_PARAM_ENUM = 0, 1, 2, 3
FJ_PARAM_MIN_OPEN, FJ_PARAM_MAX_OPEN = 1, 2


class CoreError(ValueError):
    """A status other than FJ_OK from the C core, with a message naming the parameter."""

    def __init__(self, message: str, status: int) -> None:
        super().__init__(message)
        self.status = status


class _ParamInfo(ctypes.Structure):
    """fj_param_info_t (fj_params.h), as the host build has it (with unit and doc)."""

    _fields_ = [
        ("name", ctypes.c_char_p),
        ("min", ctypes.c_float),
        ("max", ctypes.c_float),
        ("choices", ctypes.c_char_p),
        ("unit", ctypes.c_char_p),
        ("doc", ctypes.c_char_p),
        ("offset", ctypes.c_uint16),
        ("type", ctypes.c_uint8),
        ("flags", ctypes.c_uint8),
    ]


class _SignalInfo(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("offset", ctypes.c_size_t), ("unit", ctypes.c_char_p)]


class SensorSample(ctypes.Structure):
    """fj_sensor_sample_t."""

    _fields_ = [
        ("link_counts", ctypes.c_int32),
        ("motor_counts", ctypes.c_int32),
        ("current_code", ctypes.c_uint16),
    ]


class PlantModel(ctypes.Structure):
    """fj_plant_t (firmware/ports/python/fj_plant.h): the emulated arm's coefficients, not the core's."""

    _fields_ = [
        (name, ctypes.c_double)
        for name in ("grav", "fric1", "spring1", "inv_n", "spring2", "fric2", "torque", "res", "emf", "inv_l", "substep_s")
    ]


SIM_SCHEDULE_MAX = 16
"""FJ_SIM_SCHEDULE_MAX: entries of ``SimPlant.shift`` and ``SimPlant.at``."""
SIM_PENDING_MAX = 64
"""FJ_SIM_PENDING_MAX: commands the batched power stage holds at once."""


class SimPlant(ctypes.Structure):
    """fj_sim_t (fj_plant.h): the plant side of one closed loop for :meth:`Loop.run_with_plant`, filled
    and read back by ``runs.plant_side``."""

    _fields_ = [
        ("plant", PlantModel),
        ("x", ctypes.c_double * 5),
        ("cpr_link", ctypes.c_double),
        ("cpr_motor", ctypes.c_double),
        ("offset_link", ctypes.c_int64),
        ("offset_motor", ctypes.c_int64),
        ("lsb_a", ctypes.c_double),
        ("current_offset_a", ctypes.c_double),
        ("adc_mid", ctypes.c_int64),
        ("adc_max", ctypes.c_int64),
        ("u_N", ctypes.c_double),
        ("applied_count", ctypes.c_uint64),
        ("saturated_count", ctypes.c_uint64),
        ("nonfinite_count", ctypes.c_uint64),
        ("period_s", ctypes.c_double),
        ("schedule_len", ctypes.c_uint32),
        ("shift", ctypes.c_uint32 * SIM_SCHEDULE_MAX),
        ("at", ctypes.c_double * SIM_SCHEDULE_MAX),
        ("applied", ctypes.c_double),
        ("pending_head", ctypes.c_uint32),
        ("pending_count", ctypes.c_uint32),
        ("pending_period", ctypes.c_uint64 * SIM_PENDING_MAX),
        ("pending_at", ctypes.c_double * SIM_PENDING_MAX),
        ("pending_volts", ctypes.c_double * SIM_PENDING_MAX),
    ]


class CanFrame(ctypes.Structure):
    """fj_can_frame_t."""

    DATA_MAX = 12  # FJ_CAN_DATA_MAX: a secured CAN FD frame (payload and SecOC trailer)
    _fields_ = [("id", ctypes.c_uint32), ("dlc", ctypes.c_uint8), ("data", ctypes.c_uint8 * DATA_MAX)]


PROTO_CMD_COUNT = 10  # FJ_PROTO_CMD_COUNT
PROTO_RESULT_COUNT = 9  # FJ_PROTO_RESULT_COUNT


class E2eTx(ctypes.Structure):
    """fj_e2e_tx_t."""

    _fields_ = [("counter", ctypes.c_uint8)]


class E2eRx(ctypes.Structure):
    """fj_e2e_rx_t."""

    _fields_ = [
        ("max_delta_init", ctypes.c_uint8),
        ("max_delta", ctypes.c_uint8),
        ("last_counter", ctypes.c_uint8),
        ("lost", ctypes.c_uint8),
        ("waiting_first", ctypes.c_bool),
        ("status", ctypes.c_int),
    ]


class ProtoTx(ctypes.Structure):
    """fj_proto_tx_t."""

    _fields_ = [("node", ctypes.c_uint8), ("tx", E2eTx * PROTO_CMD_COUNT)]


class ProtoRx(ctypes.Structure):
    """fj_proto_rx_t."""

    _fields_ = [
        ("node", ctypes.c_uint8),
        ("e2e", E2eRx * PROTO_CMD_COUNT),
        ("count", ctypes.c_uint32 * PROTO_RESULT_COUNT),
        ("e2e_wrong_crc", ctypes.c_uint32),
        ("e2e_repeated", ctypes.c_uint32),
        ("e2e_wrong_sequence", ctypes.c_uint32),
        ("e2e_lost", ctypes.c_uint32),
    ]


class SipKey(ctypes.Structure):
    """fj_siphash_key_t."""

    _fields_ = [("k0", ctypes.c_uint64), ("k1", ctypes.c_uint64)]


class SecocTx(ctypes.Structure):
    """fj_secoc_tx_t."""

    _fields_ = [("key", SipKey), ("last", ctypes.c_uint32)]


class SecocRx(ctypes.Structure):
    """fj_secoc_rx_t."""

    _fields_ = [
        ("key", SipKey),
        ("highest", ctypes.c_uint32),
        ("nonce", ctypes.c_uint32),
        ("window", ctypes.c_uint8),
        ("synced", ctypes.c_bool),
        ("armed", ctypes.c_bool),
        ("status", ctypes.c_int),
    ]


@dataclass(frozen=True)
class ParamInfo:
    """One entry of the core's parameter table."""

    index: int
    name: str
    type: int
    min: float
    max: float
    flags: int
    unit: str
    choices: tuple[str, ...]
    doc: str

    def describe_range(self) -> str:
        if self.type == FJ_PARAM_BOOL:
            return "true or false"
        if self.type == FJ_PARAM_ENUM:
            return "one of " + ", ".join(self.choices)
        lo = "(" if self.flags & FJ_PARAM_MIN_OPEN else "["
        hi = ")" if self.flags & FJ_PARAM_MAX_OPEN else "]"
        kind = "a whole number in " if self.type == FJ_PARAM_UINT else ""
        return f"{kind}{lo}{self.min:g}, {self.max:g}{hi}" + (f" {self.unit}" if self.unit else "")


def library_path() -> Path:
    override = os.environ.get("FLEXJOINT_CORE_LIB")
    if override:
        return Path(override)
    return Path(str(importlib.resources.files("flexjoint") / "_native" / LIB_NAME))


@functools.cache
def lib() -> ctypes.CDLL:
    """Loads the core once and declares every function's signature."""
    path = library_path()
    if not path.exists():
        raise FileNotFoundError(f"the C core {path} is not built: run `pip install -e .` (or set FLEXJOINT_CORE_LIB)")
    so = ctypes.CDLL(str(path))
    c_p, u32, f32 = ctypes.c_void_p, ctypes.c_uint32, ctypes.c_float
    decl = {
        "fj_status_str": (ctypes.c_char_p, [ctypes.c_int]),
        "fj_param_count": (u32, []),
        "fj_param_info": (ctypes.POINTER(_ParamInfo), [u32]),
        "fj_param_set": (ctypes.c_int, [c_p, u32, f32]),
        "fj_param_get": (ctypes.c_int, [c_p, u32, ctypes.POINTER(f32)]),
        "fj_config_default": (None, [c_p]),
        "fj_config_check": (ctypes.c_int, [c_p, ctypes.POINTER(u32)]),
        "fj_loop_init": (ctypes.c_int, [c_p, c_p]),
        "fj_loop_step": (ctypes.c_int, [c_p, ctypes.POINTER(SensorSample), ctypes.POINTER(f32)]),
        "fj_signal_count": (u32, []),
        "fj_signal_info": (ctypes.POINTER(_SignalInfo), [u32]),
        "fj_signals_read": (u32, [c_p, ctypes.POINTER(f32), u32]),
        "fj_loop_sizes": (None, [ctypes.POINTER(ctypes.c_size_t), ctypes.POINTER(ctypes.c_size_t)]),
        "fj_loop_observer_gain": (f32, [c_p, u32, u32]),
        "fj_drive_param_count": (u32, []),
        "fj_drive_param_info": (ctypes.POINTER(_ParamInfo), [u32]),
        "fj_drive_param_set": (ctypes.c_int, [c_p, u32, f32]),
        "fj_drive_param_get": (ctypes.c_int, [c_p, u32, ctypes.POINTER(f32)]),
        "fj_drive_config_default": (None, [c_p]),
        "fj_drive_config_check": (ctypes.c_int, [c_p, ctypes.POINTER(u32)]),
        "fj_drive_config_size": (ctypes.c_size_t, []),
        "fj_plant_advance": (
            None,
            [ctypes.POINTER(PlantModel), ctypes.POINTER(ctypes.c_double), ctypes.c_double, ctypes.c_double],
        ),
        "fj_sim_size": (ctypes.c_size_t, []),
        "fj_sim_run": (u32, [ctypes.POINTER(SimPlant), c_p, u32, u32, c_p, c_p, c_p, c_p, c_p, u32]),
        "fj_sim_run_many": (None, [c_p, c_p, u32, u32, u32, c_p, c_p, c_p, c_p, c_p, u32, c_p]),
    }
    if hasattr(so, "fj_drive_init"):  # built with the CAN protocol (needs cantools at build time)
        frame_p = ctypes.POINTER(CanFrame)
        decl.update(
            {
                "fj_drive_size": (ctypes.c_size_t, []),
                "fj_drive_init": (ctypes.c_int, [c_p, c_p, ctypes.POINTER(DriveLimits), ctypes.POINTER(u32)]),
                "fj_drive_limits_default": (None, [ctypes.POINTER(DriveLimits)]),
                "fj_drive_sync_missed": (ctypes.c_bool, [c_p]),
                "fj_drive_voltage_limit": (f32, [c_p]),
                "fj_drive_receive": (u32, [c_p, frame_p]),  # fj_drive_rx_t: 0 = rejected
                "fj_drive_tick": (ctypes.c_size_t, [c_p, frame_p, ctypes.c_size_t]),
                "fj_drive_poll": (ctypes.c_size_t, [c_p, frame_p, ctypes.c_size_t]),
                "fj_drive_voltage": (f32, [c_p]),
                "fj_drive_invariants_hold": (ctypes.c_bool, [c_p]),
                "fj_drive_set_key": (None, [c_p, ctypes.c_char_p]),
                "fj_drive_allow_insecure": (None, [c_p]),
                "fj_drive_needs_resync": (ctypes.c_bool, [c_p]),
                "fj_drive_challenge": (None, [c_p, u32]),
                "fj_drive_auth_count": (u32, [c_p, ctypes.c_int]),
            }
        )
    for name, (restype, argtypes) in decl.items():
        fn = getattr(so, name)
        fn.restype = restype
        fn.argtypes = argtypes
    return so


def status_str(status: int) -> str:
    text: bytes = lib().fj_status_str(status)
    return text.decode()


@functools.cache
def params() -> dict[str, ParamInfo]:
    """The drive's parameter table (the core's and the drive's own), by name, in wire index order."""
    so = lib()
    table: dict[str, ParamInfo] = {}
    for i in range(so.fj_drive_param_count()):
        e = so.fj_drive_param_info(i).contents
        choices = tuple(c for c in e.choices.decode().split(",") if c)
        info = ParamInfo(i, e.name.decode(), e.type, e.min, e.max, e.flags, e.unit.decode(), choices, e.doc.decode())
        table[info.name] = info
    return table


@functools.cache
def signal_names() -> tuple[str, ...]:
    so = lib()
    return tuple(so.fj_signal_info(i).contents.name.decode() for i in range(so.fj_signal_count()))


def _sizes() -> tuple[int, int]:
    """sizeof(fj_drive_config_t) (whose first member is the core's fj_config_t) and sizeof(fj_loop_t)."""
    cfg, loop = ctypes.c_size_t(), ctypes.c_size_t()
    lib().fj_loop_sizes(ctypes.byref(cfg), ctypes.byref(loop))
    return int(lib().fj_drive_config_size()), loop.value


def to_wire(info: ParamInfo, value: object) -> float:
    """A user value (number, bool, or enum name) as the float the core's table takes."""
    if info.type == FJ_PARAM_ENUM and isinstance(value, str):
        if value not in info.choices:
            raise CoreError(f"{info.name} = {value!r}: must be {info.describe_range()}", 3)
        return float(info.choices.index(value))
    if info.type == FJ_PARAM_BOOL and isinstance(value, str):
        if value.lower() not in ("true", "false", "1", "0", "on", "off"):
            raise CoreError(f"{info.name} = {value!r}: must be true or false", 3)
        return 1.0 if value.lower() in ("true", "1", "on") else 0.0
    if isinstance(value, bool):
        return 1.0 if value else 0.0
    try:
        if not isinstance(value, (int, float, str)):
            raise TypeError(value)
        return float(value)
    except (TypeError, ValueError):
        raise CoreError(f"{info.name} = {value!r}: must be a number in {info.describe_range()}", 3) from None


def from_wire(info: ParamInfo, value: float) -> object:
    """The inverse of :func:`to_wire`: enum names, bools, ints and floats as a user writes them."""
    if info.type == FJ_PARAM_ENUM:
        return info.choices[int(value)]
    if info.type == FJ_PARAM_BOOL:
        return value != 0.0
    if info.type == FJ_PARAM_UINT:
        return int(value)
    return value


class Config:
    """An fj_drive_config_t owned by Python, starting from the defaults (paper, Section IV); its first
    member is the core's fj_config_t, so the same buffer configures an fj_loop_t."""

    def __init__(self, settings: Mapping[str, object] | None = None) -> None:
        cfg_size, _ = _sizes()
        self._buf = ctypes.create_string_buffer(cfg_size)
        lib().fj_drive_config_default(self._buf)
        for name, value in (settings or {}).items():
            self.set(name, value)

    def set(self, name: str, value: object) -> None:
        table = params()
        if name not in table:
            raise CoreError(f"unknown parameter {name!r}", 5)
        info = table[name]
        wire = to_wire(info, value)
        st = lib().fj_drive_param_set(self._buf, info.index, wire)
        if st != 0:
            raise CoreError(f"{name} = {value!r}: {status_str(st)}; must be {info.describe_range()}", st)

    def get(self, name: str) -> float:
        out = ctypes.c_float()
        st = lib().fj_drive_param_get(self._buf, params()[name].index, ctypes.byref(out))
        if st != 0:
            raise CoreError(f"{name}: {status_str(st)}", st)
        return out.value

    def check(self) -> None:
        """fj_drive_config_check: raises CoreError naming the culprit parameter."""
        bad = ctypes.c_uint32()
        st = lib().fj_drive_config_check(self._buf, ctypes.byref(bad))
        if st != 0:
            info = list(params().values())[bad.value]
            raise CoreError(f"{info.name} = {self.get(info.name):g}: {status_str(st)}", st)


class Loop:
    """One drive's control loop (fj_loop_t): raw sensors in, volts out, once per period."""

    def __init__(self, config: Config) -> None:
        config.check()
        _, loop_size = _sizes()
        self._buf = ctypes.create_string_buffer(loop_size)
        st = lib().fj_loop_init(self._buf, config._buf)
        if st != 0:
            raise CoreError(f"fj_loop_init: {status_str(st)}", st)
        self._sample = SensorSample()
        self._u = ctypes.c_float()
        self._signals = np.zeros(len(signal_names()), dtype=np.float32)
        self._signals_ptr = self._signals.ctypes.data_as(ctypes.POINTER(ctypes.c_float))
        self._step = lib().fj_loop_step
        self._read = lib().fj_signals_read
        self.status = 0

    def step(self, link_counts: int, motor_counts: int, current_code: int) -> float:
        """One sample; returns the voltage (0.0 on any error, with ``self.status`` set)."""
        s = self._sample
        s.link_counts, s.motor_counts, s.current_code = link_counts, motor_counts, current_code
        self.status = self._step(self._buf, ctypes.byref(s), ctypes.byref(self._u))
        return self._u.value

    def run_with_plant(
        self,
        sim: SimPlant,
        k0: int,
        k_end: int,
        noise: np.ndarray | None,
        truth: np.ndarray,
        applied: np.ndarray,
        status: np.ndarray,
        signals: np.ndarray,
    ) -> int:
        """Steps periods ``k0 .. k_end - 1`` against the plant side ``sim`` in one call
        (``fj_sim_run``, fj_plant.h); returns the first period not run (``k_end``, or earlier: after a
        period with a drive error, or before one the batch leaves to Python). Writes rows of
        ``truth`` (float64, periods x 5), ``applied`` (float64), ``status`` (int32) and ``signals``
        (float32, periods x ``signal_names()``); ``noise``: float64 current noise of periods ``k0 ..``,
        or None. ``status`` afterwards is that of the last period run."""
        if ctypes.sizeof(SimPlant) != lib().fj_sim_size():
            raise CoreError(
                f"{library_path()}: fj_sim_t is {lib().fj_sim_size()} bytes, core.SimPlant {ctypes.sizeof(SimPlant)}", 8
            )
        rows = min(len(truth), len(applied), len(status), len(signals))
        if not 0 <= k0 <= k_end <= rows or (noise is not None and len(noise) < k_end - k0):
            raise ValueError(f"run_with_plant: periods {k0}..{k_end} do not fit the arrays ({rows} rows)")
        for name, array, dtype in (
            ("truth", truth, np.float64),
            ("applied", applied, np.float64),
            ("status", status, np.int32),
            ("signals", signals, np.float32),
            ("noise", noise, np.float64),
        ):
            if array is not None and (array.dtype != dtype or not array.flags.c_contiguous):
                raise ValueError(f"run_with_plant: {name} must be a C-contiguous {np.dtype(dtype).name} array")
        if truth.shape[1:] != (5,) or signals.shape[1:] != (len(self._signals),):
            raise ValueError("run_with_plant: truth must have 5 columns and signals one per signal")
        done: int = lib().fj_sim_run(
            ctypes.byref(sim),
            self._buf,
            k0,
            k_end,
            None if noise is None else noise.ctypes.data,
            truth.ctypes.data,
            applied.ctypes.data,
            status.ctypes.data,
            signals.ctypes.data,
            len(self._signals),
        )
        if done > k0:
            self.status = int(status[done - 1])
        return done

    def observer_gain(self) -> np.ndarray:
        """The observer's steady-state Kalman gain (6 x 2: rows q1, w1, th, om, d1, d2; columns link,
        motor), all zero unless ``estimator.method = "observer"``."""
        gain = lib().fj_loop_observer_gain
        return np.array([[gain(self._buf, r, c) for c in range(2)] for r in range(6)], dtype=np.float64)

    def signals(self) -> np.ndarray:
        """The signals of the last step (names: ``signal_names()``); a view, overwritten by the next call."""
        self._read(self._buf, self._signals_ptr, len(self._signals))
        return self._signals


class DriveLimits(ctypes.Structure):
    """fj_drive_limits_t: the board's limits, fixed when the drive starts; no parameter write lifts them."""

    _fields_ = [
        ("supply_v", ctypes.c_float),
        ("max_sensor_timeout_periods", ctypes.c_uint32),
        ("sync_timeout_periods", ctypes.c_uint32),
        ("max_rate_hz", ctypes.c_float),
    ]

    @classmethod
    def default(cls, supply_v: float | None = None) -> DriveLimits:
        """fj_drive_limits_default (a 12 V board), with the supply ``supply_v`` if given (a
        scenario's ``actuator.supply_v``)."""
        limits = cls()
        lib().fj_drive_limits_default(ctypes.byref(limits))
        if supply_v is not None:
            limits.supply_v = supply_v
        return limits


class Drive:
    """The drive's firmware (fj_drive: state machine, watchdog, parameter service, the law) in
    process: CAN frames in, CAN frames out, exactly as fj-drive runs it on SocketCAN."""

    MAX_TX = 4

    def __init__(
        self, config: Config, limits: DriveLimits | None = None, key: bytes | None = None, insecure: bool = False
    ) -> None:
        """``limits``: the board's (``DriveLimits.default()``, a 12 V board, when None). ``key``: the
        16-byte key (``fj_drive_set_key``: secured CAN FD frames, both directions NOT_SYNCED until the
        resync); without one the drive refuses ENABLE unless ``insecure`` (``fj_drive_allow_insecure``)."""
        so = lib()
        if not hasattr(so, "fj_drive_init"):
            raise CoreError(f"{library_path()} was built without the CAN protocol (cantools missing at build time)", 8)
        self._buf = ctypes.create_string_buffer(so.fj_drive_size())
        self.limits = limits if limits is not None else DriveLimits.default()
        bad = ctypes.c_uint32()
        st = so.fj_drive_init(self._buf, config._buf, ctypes.byref(self.limits), ctypes.byref(bad))
        if st != 0 and bad.value == 0xFFFFFFFF:
            raise CoreError(f"drive limits do not hold: {status_str(st)}", st)
        if st != 0:
            info = list(params().values())[bad.value]
            raise CoreError(f"{info.name} = {config.get(info.name):g}: {status_str(st)}", st)
        self._out = (CanFrame * self.MAX_TX)()
        self._frame = CanFrame()
        if key is not None:
            if len(key) != 16:
                raise CoreError(f"a drive key has 16 bytes, not {len(key)}", 8)
            so.fj_drive_set_key(self._buf, bytes(key))
        elif insecure:
            so.fj_drive_allow_insecure(self._buf)

    def receive(self, can_id: int, data: bytes) -> bool:
        """Hands one frame to the drive; True when it was accepted."""
        f = self._frame
        n = min(len(data), CanFrame.DATA_MAX)
        f.id, f.dlc = can_id, len(data)
        f.data[:] = list(data[:n]) + [0] * (CanFrame.DATA_MAX - n)
        return bool(lib().fj_drive_receive(self._buf, ctypes.byref(f)))

    @property
    def needs_resync(self) -> bool:
        """With a key: the host-to-drive direction has no freshness (``fj_drive_needs_resync``)."""
        return bool(lib().fj_drive_needs_resync(self._buf))

    def challenge(self, nonce: int) -> None:
        """Queues a DriveResyncRequest with ``nonce`` for the next :meth:`poll` (``fj_drive_challenge``)."""
        lib().fj_drive_challenge(self._buf, nonce & 0xFFFFFFFF)

    def auth_count(self, status: int) -> int:
        """Secured frames received with the ``fj_secoc_status_t`` verdict ``status``."""
        return int(lib().fj_drive_auth_count(self._buf, int(status)))

    def _frames(self, n: int) -> list[tuple[int, bytes]]:
        return [(self._out[i].id, bytes(self._out[i].data[: self._out[i].dlc])) for i in range(n)]

    def tick(self) -> list[tuple[int, bytes]]:
        """One control period; the frames to send (VoltageCmd last)."""
        return self._frames(lib().fj_drive_tick(self._buf, self._out, self.MAX_TX))

    def poll(self) -> list[tuple[int, bytes]]:
        """Frames due between periods (Heartbeat after a request, ParamResponse)."""
        return self._frames(lib().fj_drive_poll(self._buf, self._out, self.MAX_TX))

    def sync_missed(self) -> bool:
        """Lockstep: one missed Sync (``fj_drive_sync_missed``): the port saw a period of the host's pass
        without one (fj-drive: a Sensor frame after another with no Sync between them, or 20 ms of
        silence; the board: a period of its timer); True when the drive is in FAULT afterwards."""
        return bool(lib().fj_drive_sync_missed(self._buf))

    @property
    def voltage(self) -> float:
        return float(lib().fj_drive_voltage(self._buf))

    @property
    def voltage_limit(self) -> float:
        """min(u_N, the board's supply, the measured bus voltage), V."""
        return float(lib().fj_drive_voltage_limit(self._buf))

    def invariants_hold(self) -> bool:
        return bool(lib().fj_drive_invariants_hold(self._buf))


class _ReferenceParams(ctypes.Structure):
    """fj_reference_params_t."""

    _fields_ = [(name, ctypes.c_float) for name in ("amplitude", "omega", "phase", "offset", "blend_s")]


class _Reference(ctypes.Structure):
    """fj_reference_t."""

    _fields_ = [
        ("p", _ReferenceParams),
        ("turns", ctypes.c_uint64),
        ("turns_inc", ctypes.c_uint64),
        ("Ts", ctypes.c_float),
        ("k", ctypes.c_uint32),
        ("y0", ctypes.c_float),
    ]


REFERENCE_FIELDS = tuple(name for name, _ in _ReferenceParams._fields_)
"""The ``reference.*`` settings the drive's trajectory takes (fj_reference.h)."""


def reference(settings: dict[str, float], rate_hz: float, periods: int, y0: float) -> np.ndarray:
    """The drive's reference y_r at its control steps k = 0 .. periods-1 (float32, as fj_loop steps it
    with Ts = 1.0F / rate_hz), by the C core's own fj_reference; ``settings``: the ``reference.*``
    values; ``y0``: the link angle of the first step, where the start-up blend begins."""
    so = lib()
    init, step = so.fj_reference_init, so.fj_reference_step
    f32, f32_p = ctypes.c_float, ctypes.POINTER(ctypes.c_float)
    init.restype, init.argtypes = ctypes.c_int, [ctypes.POINTER(_Reference), ctypes.POINTER(_ReferenceParams), f32]
    step.restype, step.argtypes = None, [ctypes.POINTER(_Reference), f32, f32_p, f32_p]
    params = _ReferenceParams(*(settings[f"reference.{name}"] for name in REFERENCE_FIELDS))
    ref = _Reference()
    st = init(ctypes.byref(ref), ctypes.byref(params), float(np.float32(1.0) / np.float32(rate_hz)))
    if st != 0:
        raise CoreError(f"fj_reference_init: {status_str(st)}", st)
    y, y_dot = ctypes.c_float(), ctypes.c_float()
    out = np.empty(periods, dtype=np.float32)
    for k in range(periods):
        step(ctypes.byref(ref), y0, ctypes.byref(y), ctypes.byref(y_dot))
        out[k] = y.value
    return out


def drive_reference(config: Config, first: tuple[int, int, int], periods: int) -> np.ndarray:
    """The reference y_r a drive of ``config`` follows over ``periods`` steps when its first sample is
    ``first`` (link counts, motor counts, current code): the C core's own trajectory, from the link
    angle its first step estimates (where the start-up blend begins), so a run over a bus records
    exactly the y_r the drive tracks."""
    loop = Loop(config)
    loop.step(*first)
    y0 = float(loop.signals()[signal_names().index("y_r")])  # y_r(0) = y0: the blend starts there
    settings = {f"reference.{name}": config.get(f"reference.{name}") for name in REFERENCE_FIELDS}
    return reference(settings, config.get("control.rate_hz"), periods, y0)


# --- Many closed loops at once (fj_sim_run_many, fj_plant.h): a campaign's chunk of plants ----------------


class SimBatch:
    """Closed loops of one drive configuration stepped together by ``fj_sim_run_many``: ``sims[m]``
    (each filled as for :meth:`Loop.run_with_plant`) against the m-th copy of ``loop`` as it is now.
    fj_loop_t is plain data (its configuration held by value, no pointer), so a copy of an
    initialised loop is that loop: one ``fj_loop_init`` serves every plant of a chunk."""

    def __init__(self, loop: Loop, sims: list[SimPlant]) -> None:
        if ctypes.sizeof(SimPlant) != lib().fj_sim_size():
            raise CoreError(
                f"{library_path()}: fj_sim_t is {lib().fj_sim_size()} bytes, core.SimPlant {ctypes.sizeof(SimPlant)}", 8
            )
        self.sims = sims
        self._loops = [ctypes.create_string_buffer(loop._buf.raw, len(loop._buf)) for _ in sims]
        self._signal_count = len(loop._signals)

    def run(
        self,
        active: list[int],
        k0: int,
        k_end: int,
        noise: np.ndarray | None,
        truth: np.ndarray,
        applied: np.ndarray,
        status: np.ndarray,
        signals: np.ndarray,
    ) -> np.ndarray:
        """Steps periods ``k0 .. k_end - 1`` of the loops ``active`` (indices into ``sims``) in one call;
        block j of the outputs is loop ``active[j]``'s, row r its period k0 + r: ``truth`` (float64,
        loops x periods x 5), ``applied`` (float64, loops x periods), ``status`` (int32, loops x
        periods), ``signals`` (float32, loops x periods x ``signal_names()``); ``noise``: the float64
        current noise of periods ``k0 ..`` shared by all, or None. Returns, per active loop, the first
        period not run (as :meth:`Loop.run_with_plant` returns it)."""
        rows, count = k_end - k0, len(active)
        if not 0 <= k0 <= k_end or (noise is not None and len(noise) < rows) or not all(0 <= m < len(self.sims) for m in active):
            raise ValueError(f"SimBatch.run: periods {k0}..{k_end} or loops {active} do not fit")
        for name, array, dtype, shape in (
            ("truth", truth, np.float64, (count, rows, 5)),
            ("applied", applied, np.float64, (count, rows)),
            ("status", status, np.int32, (count, rows)),
            ("signals", signals, np.float32, (count, rows, self._signal_count)),
        ):
            if array.dtype != dtype or not array.flags.c_contiguous or array.shape != shape:
                raise ValueError(f"SimBatch.run: {name} must be a C-contiguous {np.dtype(dtype).name} array of shape {shape}")
        if noise is not None and (noise.dtype != np.float64 or not noise.flags.c_contiguous):
            raise ValueError("SimBatch.run: noise must be a C-contiguous float64 array")
        sims = (ctypes.c_void_p * count)(*(ctypes.addressof(self.sims[m]) for m in active))
        loops = (ctypes.c_void_p * count)(*(ctypes.addressof(self._loops[m]) for m in active))
        done = np.zeros(count, dtype=np.uint32)
        lib().fj_sim_run_many(
            sims,
            loops,
            count,
            k0,
            k_end,
            None if noise is None else noise.ctypes.data,
            truth.ctypes.data,
            applied.ctypes.data,
            status.ctypes.data,
            signals.ctypes.data,
            self._signal_count,
            done.ctypes.data,
        )
        return done.astype(np.int64)
