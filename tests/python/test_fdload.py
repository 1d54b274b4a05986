"""The CAN FD bus-load model of the authenticated frame set (flexjoint.can.fdload): the frame length
of ISO 11898-1:2015 counted field by field here, and issue 17's bound (<= 40 % of 1 Mbit/s at 1 kHz
with telemetry) on the proposed layouts of docs/authentication.md."""

from __future__ import annotations

import pytest

from flexjoint.can import busload, fdload, secoc
from flexjoint.can.protocol import Cmd


def test_payloads_pad_up_to_an_fd_length() -> None:
    assert [fdload.fd_length(n) for n in (0, 8, 9, 12, 13, 17, 33, 64)] == [0, 8, 12, 12, 16, 20, 48, 64]
    with pytest.raises(ValueError, match="at most 64"):
        fdload.fd_length(65)
    with pytest.raises(ValueError, match="one of"):
        fdload.fd_bits_worst(10)


@pytest.mark.parametrize("n", [0, 8, 12, 16, 20, 64])
def test_frame_bits_field_by_field(n: int) -> None:
    arbitration = 1 + 11 + 1 + 1 + 1 + 1 + 1  # SOF, ID, RRS, IDE, FDF, res, BRS
    control = 1 + 4  # ESI, DLC
    crc_field = 4 + (17 if n <= 16 else 21)  # stuff count, CRC
    fixed_stuff = 1 + crc_field // 4  # before the stuff count, then after every 4 bits
    tail = 1 + 1 + 1 + 7 + 3  # CRC delimiter, ACK slot, ACK delimiter, EOF, intermission
    dynamic = (arbitration + control + 8 * n - 1) // 4  # worst case over SOF .. data
    slow, fast = fdload.fd_bits_worst(n)
    assert slow + fast == arbitration + control + 8 * n + dynamic + crc_field + fixed_stuff + tail
    assert slow == arbitration + (arbitration - 1) // 4 + tail


def test_fd_costs_more_bits_than_classic_but_less_time_with_brs() -> None:
    classic_s = busload.frame_bits_worst(8) / 1e6
    assert fdload.fd_frame_time_worst(8, 1_000_000, 1_000_000) > classic_s  # no switch: FD is longer
    assert fdload.fd_frame_time_worst(12) < 0.5 * classic_s  # 5 Mbit/s data: 12 bytes in under half
    with pytest.raises(ValueError):
        fdload.fd_frame_time_worst(8, 0, 1)


def test_secured_frame_set_within_40_percent_at_1_khz() -> None:
    rep = fdload.secured_load(1000.0)
    assert rep.load <= 0.40, fdload.table(rep)
    by_name = {f.name: f for f in rep.frames}
    assert set(by_name) == {f.name for f in busload.frame_set(1000.0)}  # the same frames as the classic model
    for f in rep.frames:
        assert f.length >= f.payload + (secoc.TRAILER_BYTES if f.secured else 0)
    assert by_name["VoltageCmd"].secured and by_name["Sensor"].secured and not by_name["Telemetry"].secured
    assert sum(r.secured for r in rep.frames) == len(Cmd) - 1  # all but Telemetry (protocol.secured)
    telemetry = next(r for r in rep.frames if r.name == "Telemetry")
    assert not telemetry.secured and telemetry.length == 8  # a classic frame, as fj-drive sends it
    assert telemetry.time_us == busload.frame_bits_worst(8)
    # the same frames without bit-rate switching would not fit: BRS is what makes room for the MAC
    assert fdload.secured_load(1000.0, data=1_000_000).load > 0.40
    assert "total" in fdload.table(rep)
