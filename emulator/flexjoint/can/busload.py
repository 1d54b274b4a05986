"""Worst-case CAN bus load of the flexjoint frame set at a given control rate.

    flexjoint busload --rate-hz 1000             # table and total, default frame set
    flexjoint busload --rate-hz 1000 --limit 50  # exit status 1 above 50 %

The frames (names, IDs, DLC) come from ``protocol/flexjoint.dbc``; their rates from the model
in :func:`frame_set` (see ``protocol/README.md``): per node, Sync (lockstep), Sensor and VoltageCmd
every control period, Telemetry every ``telemetry_divider`` periods, Heartbeat and SensorAux at
their own rates, and an allowance for the sporadic frames (state requests, reference and
parameter traffic).

Frame length on the wire, classic CAN, including the 3-bit intermission (Davis et al. 2007):

* worst case with bit stuffing, 11-bit ID, n data bytes: ``47 + 8n + floor((34 + 8n - 1) / 4)``
  (29-bit ID: ``67 + 8n + floor((54 + 8n - 1) / 4)``); 135 bits for n = 8;
* without stuffing: ``47 + 8n`` (``67 + 8n``);
* exactly, for given bytes: :func:`frame_bits_exact` builds the bit stream, CRC-15 included,
  and counts the stuff bits (useful to model the transmission time of one frame).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

from flexjoint.can.protocol import NODE_DEFAULT, NODE_MAX, Cmd, Codec, can_id

__all__ = [
    "BITRATE_DEFAULT",
    "frame_bits_worst",
    "frame_bits_nominal",
    "frame_bits_exact",
    "can_crc15",
    "FrameRate",
    "LoadReport",
    "frame_set",
    "bus_load",
    "table",
]

BITRATE_DEFAULT = 1_000_000
_TAIL_BITS = 13  # CRC delimiter, ACK slot, ACK delimiter, 7 EOF, 3 intermission (not stuffed)


def frame_bits_worst(dlc: int, extended: bool = False) -> int:
    """Largest number of bits a classic data frame of ``dlc`` bytes can take, stuffing included."""
    n = _check_dlc(dlc)
    if extended:
        return 67 + 8 * n + (54 + 8 * n - 1) // 4
    return 47 + 8 * n + (34 + 8 * n - 1) // 4


def frame_bits_nominal(dlc: int, extended: bool = False) -> int:
    """Bits of a classic data frame without any stuff bit."""
    n = _check_dlc(dlc)
    return (67 if extended else 47) + 8 * n


def _check_dlc(dlc: int) -> int:
    if not 0 <= int(dlc) <= 8:
        raise ValueError(f"classic CAN carries 0..8 data bytes (got {dlc!r})")
    return int(dlc)


def can_crc15(bits: Sequence[int]) -> int:
    """CAN CRC-15 (polynomial 0x4599, initial value 0) of a bit sequence."""
    crc = 0
    for b in bits:
        top = ((crc >> 14) & 1) ^ (b & 1)
        crc = (crc << 1) & 0x7FFF
        if top:
            crc ^= 0x4599
    return crc


def _bits(value: int, width: int) -> list[int]:
    return [(value >> (width - 1 - i)) & 1 for i in range(width)]


def frame_bits_exact(can_id_: int, data: bytes | bytearray, extended: bool = False) -> int:
    """Bits on the wire of this very data frame: stream from SOF to CRC, stuffed, plus the tail."""
    n = _check_dlc(len(data))
    if extended:
        if not 0 <= can_id_ < (1 << 29):
            raise ValueError("29-bit identifier expected")
        head = [0] + _bits(can_id_ >> 18, 11) + [1, 1] + _bits(can_id_ & 0x3FFFF, 18) + [0, 0, 0]
    else:
        if not 0 <= can_id_ <= 0x7FF:
            raise ValueError("11-bit identifier expected")
        head = [0] + _bits(can_id_, 11) + [0, 0, 0]
    stream = head + _bits(n, 4)
    for byte in data:
        stream += _bits(byte, 8)
    stream += _bits(can_crc15(stream), 15)
    stuffed = 0
    run_bit, run_len = -1, 0
    for b in stream:
        if b == run_bit:
            run_len += 1
        else:
            run_bit, run_len = b, 1
        if run_len == 5:  # insert the complement; it starts the next run
            stuffed += 1
            run_bit, run_len = 1 - b, 1
    return len(stream) + stuffed + _TAIL_BITS


@dataclass(frozen=True)
class FrameRate:
    """One frame of the budget."""

    name: str
    node: int
    can_id: int
    dlc: int
    rate_hz: float
    sender: str
    bits: int = 0
    bits_per_s: float = 0.0
    load: float = 0.0
    """Fraction of the bit rate."""


@dataclass(frozen=True)
class LoadReport:
    bitrate: int
    stuffing: str
    frames: list[FrameRate]
    frames_per_s: float
    bits_per_s: float
    load: float
    """Total fraction of the bit rate (0.5 = 50 %)."""

    def as_dict(self) -> dict[str, object]:
        return {**asdict(self), "load_percent": 100.0 * self.load}


def frame_set(
    rate_hz: float = 1000.0,
    *,
    telemetry: bool = True,
    telemetry_divider: int = 4,
    sync: bool = True,
    heartbeat_hz: float = 10.0,
    aux_hz: float = 100.0,
    event_hz: float = 10.0,
    nodes: int = 1,
    codec: Codec | None = None,
) -> list[FrameRate]:
    """The frames of ``nodes`` drives (nodes 1..N) and their rates, sorted by CAN ID."""
    if rate_hz <= 0 or telemetry_divider < 1 or nodes < 1 or nodes > NODE_MAX:
        raise ValueError("rate_hz > 0, telemetry_divider >= 1 and 1 <= nodes <= 63 required")
    codec = codec if codec is not None else Codec()
    rates = {
        Cmd.SYNC: rate_hz if sync else 0.0,
        Cmd.STATE_REQUEST: event_hz,
        Cmd.SENSOR: rate_hz,
        Cmd.VOLTAGE_CMD: rate_hz,
        Cmd.HEARTBEAT: heartbeat_hz,
        Cmd.SENSOR_AUX: aux_hz,
        Cmd.REFERENCE: event_hz,
        Cmd.PARAM_REQUEST: event_hz,
        Cmd.PARAM_RESPONSE: event_hz,
        Cmd.TELEMETRY: rate_hz / telemetry_divider if telemetry else 0.0,
    }
    out = []
    for node in range(NODE_DEFAULT, NODE_DEFAULT + nodes):
        for cmd in Cmd:
            msg = codec.message(cmd)
            if rates[cmd] > 0:
                out.append(
                    FrameRate(
                        name=msg.name,
                        node=node,
                        can_id=can_id(node, cmd),
                        dlc=msg.length,
                        rate_hz=float(rates[cmd]),
                        sender=",".join(msg.senders),
                    )
                )
    return sorted(out, key=lambda f: f.can_id)


def bus_load(frames: Sequence[FrameRate], bitrate: int = BITRATE_DEFAULT, stuffing: str = "worst") -> LoadReport:
    """Bits per second of every frame and the total, as fractions of ``bitrate``."""
    if stuffing not in ("worst", "none"):
        raise ValueError("stuffing must be 'worst' or 'none'")
    if bitrate <= 0:
        raise ValueError("bitrate must be > 0")
    rows = []
    for f in frames:
        bits = frame_bits_worst(f.dlc) if stuffing == "worst" else frame_bits_nominal(f.dlc)
        bps = bits * f.rate_hz
        rows.append(FrameRate(**{**asdict(f), "bits": bits, "bits_per_s": bps, "load": bps / bitrate}))
    total = sum(r.bits_per_s for r in rows)
    return LoadReport(
        bitrate=bitrate,
        stuffing=stuffing,
        frames=rows,
        frames_per_s=sum(r.rate_hz for r in rows),
        bits_per_s=total,
        load=total / bitrate,
    )


def table(rep: LoadReport, header: str) -> str:
    lines = [
        header,
        f"{'frame':<14} {'node':>4} {'ID':>6} {'DLC':>3} {'bits':>4} {'rate/Hz':>9} {'bit/s':>9} {'load':>8}  sender",
    ]
    for r in rep.frames:
        lines.append(
            f"{r.name:<14} {r.node:>4} {f'0x{r.can_id:03X}':>6} {r.dlc:>3} {r.bits:>4} "
            f"{r.rate_hz:>9.1f} {r.bits_per_s:>9.0f} {100 * r.load:>7.2f}%  {r.sender}"
        )
    lines.append(
        f"{'total':<14} {'':>4} {'':>6} {'':>3} {'':>4} {rep.frames_per_s:>9.1f} {rep.bits_per_s:>9.0f} {100 * rep.load:>7.2f}%"
    )
    return "\n".join(lines)
