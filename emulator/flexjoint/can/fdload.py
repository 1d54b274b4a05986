"""Worst-case bus load of the flexjoint frame set as the drive and the host send it with a key:
the secured frames (``protocol.secured``) as CAN FD frames of 12 bytes with bit-rate switching, the
others (Telemetry) as classic 8-byte frames (docs/authentication.md). ``flexjoint busload`` prints it.

    python -c "from flexjoint.can import fdload; print(fdload.table(fdload.secured_load()))"

:mod:`flexjoint.can.busload` models classic frames only; this adds the CAN FD frame of ISO
11898-1:2015 (base format, 11-bit ID) and takes the frames and their rates from
:func:`flexjoint.can.busload.frame_set`. Worst-case length of an FD frame with ``n`` data bytes:

* arbitration phase, at the nominal bit rate: SOF, ID (11), RRS, IDE, FDF, res, BRS = 17 bits,
  with up to 4 dynamic stuff bits; then CRC delimiter, ACK slot, ACK delimiter, EOF (7) and the
  3-bit intermission = 13 bits: 34 bits in all (the BRS bit and the CRC delimiter, each half in
  either phase, are counted whole at the slower rate);
* data phase, at the data bit rate: ESI, DLC (4), 8n data bits, the rest of the dynamic stuff bits
  (at most ``floor((22 + 8n - 1) / 4)`` over SOF .. data, less the 4 counted above), the stuff
  count (4 bits: 3 Gray-coded and a parity bit), the CRC (17 bits up to 16 data bytes, 21 above)
  and its fixed stuff bits (one before the stuff count and one after every 4 bits: 6, or 7).

An FD frame carries 0..8, 12, 16, 20, 24, 32, 48 or 64 bytes: a payload is padded up to the next.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from flexjoint.can import secoc
from flexjoint.can.busload import FrameRate, frame_bits_worst, frame_set
from flexjoint.can.protocol import secured, split_id

__all__ = [
    "FD_LENGTHS",
    "NOMINAL_BITRATE",
    "DATA_BITRATE",
    "fd_length",
    "fd_bits_worst",
    "fd_frame_time_worst",
    "frame_time_worst",
    "FdFrame",
    "FdLoad",
    "fd_load",
    "secured_load",
    "table",
]

FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
NOMINAL_BITRATE = 1_000_000
DATA_BITRATE = 5_000_000  # moteus: 1 Mbit/s arbitration, 5 Mbit/s data
_ARBITRATION_BITS = 17  # SOF, 11-bit ID, RRS, IDE, FDF, res, BRS
_ARBITRATION_STUFF = (_ARBITRATION_BITS - 1) // 4
_TAIL_BITS = 13  # CRC delimiter, ACK slot, ACK delimiter, EOF, intermission


def fd_length(n: int) -> int:
    """The smallest CAN FD data length that holds ``n`` bytes."""
    for length in FD_LENGTHS:
        if length >= n:
            return length
    raise ValueError(f"a CAN FD frame carries at most 64 data bytes (got {n})")


def fd_bits_worst(n: int) -> tuple[int, int]:
    """(bits at the nominal rate, bits at the data rate) of an FD frame of ``n`` data bytes, worst-case stuffing."""
    if n not in FD_LENGTHS:
        raise ValueError(f"a CAN FD frame carries one of {FD_LENGTHS} data bytes (got {n})")
    dynamic_stuff = (22 + 8 * n - 1) // 4
    crc, fixed_stuff = (17, 6) if n <= 16 else (21, 7)
    data = 1 + 4 + 8 * n + (dynamic_stuff - _ARBITRATION_STUFF) + 4 + crc + fixed_stuff
    return _ARBITRATION_BITS + _ARBITRATION_STUFF + _TAIL_BITS, data


def fd_frame_time_worst(n: int, nominal: int = NOMINAL_BITRATE, data: int = DATA_BITRATE) -> float:
    """Seconds on the bus of an FD frame with bit-rate switching, ``n`` data bytes, worst case."""
    if nominal <= 0 or data <= 0:
        raise ValueError("bit rates must be > 0")
    slow, fast = fd_bits_worst(n)
    return slow / nominal + fast / data


@dataclass(frozen=True)
class FdFrame:
    name: str
    can_id: int
    payload: int
    """Bytes of the classic frame's payload (the E2E header and signals)."""
    secured: bool
    length: int
    """Data length on the wire: a secured frame's payload and 4-byte trailer as CAN FD (padded up to
    an FD length), else the classic payload."""
    rate_hz: float
    time_us: float
    load: float


@dataclass(frozen=True)
class FdLoad:
    nominal_bitrate: int
    data_bitrate: int
    frames: list[FdFrame]
    load: float


def frame_time_worst(n: int, nominal: int = NOMINAL_BITRATE, data: int = DATA_BITRATE) -> float:
    """Seconds on the bus of a frame of ``n`` data bytes as fj-drive and the host send it: a classic
    frame up to 8 bytes, else CAN FD with BRS (padded up to an FD length); worst-case stuffing."""
    if n <= 8:
        if nominal <= 0:
            raise ValueError("bit rates must be > 0")
        return frame_bits_worst(n) / nominal
    return fd_frame_time_worst(fd_length(n), nominal, data)


def fd_load(frames: Sequence[FrameRate], nominal: int = NOMINAL_BITRATE, data: int = DATA_BITRATE) -> FdLoad:
    """The load of ``frames`` (:func:`frame_set`'s, classic payloads) with a key: each secured one with
    the trailer as a CAN FD frame with BRS, the others classic (``frame_time_worst``)."""
    rows = []
    for f in frames:
        is_secured = secured(split_id(f.can_id)[1])
        length = f.dlc + (secoc.TRAILER_BYTES if is_secured else 0)
        length = fd_length(length) if length > 8 else length
        t = frame_time_worst(length, nominal, data)
        rows.append(FdFrame(f.name, f.can_id, f.dlc, is_secured, length, rate_hz=f.rate_hz, time_us=1e6 * t, load=t * f.rate_hz))
    return FdLoad(nominal, data, rows, sum(r.load for r in rows))


def secured_load(
    rate_hz: float = 1000.0, nominal: int = NOMINAL_BITRATE, data: int = DATA_BITRATE, telemetry: bool = True
) -> FdLoad:
    """:func:`fd_load` of :func:`frame_set` at ``rate_hz`` (its default rates, one node)."""
    return fd_load(frame_set(rate_hz, telemetry=telemetry), nominal, data)


def table(rep: FdLoad) -> str:
    lines = [
        f"authenticated frames: CAN FD with BRS, {rep.nominal_bitrate / 1e6:g} Mbit/s arbitration, "
        f"{rep.data_bitrate / 1e6:g} Mbit/s data; the others classic; worst-case stuffing",
        f"{'frame':<14} {'ID':>6} {'bytes':>5} {'MAC':>3} {'len':>3} {'us':>6} {'rate/Hz':>9} {'load':>8}",
    ]
    for r in rep.frames:
        lines.append(
            f"{r.name:<14} {f'0x{r.can_id:03X}':>6} {r.payload:>5} {'yes' if r.secured else 'no':>3} {r.length:>3} "
            f"{r.time_us:>6.1f} {r.rate_hz:>9.1f} {100 * r.load:>7.2f}%"
        )
    lines.append(f"{'total':<14} {'':>6} {'':>5} {'':>3} {'':>3} {'':>6} {'':>9} {100 * rep.load:>7.2f}%")
    return "\n".join(lines)
