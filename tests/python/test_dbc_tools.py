"""protocol/flexjoint.dbc in other CAN tools (issue 15): `cantools decode` names every fault bit of a
Heartbeat, canmatrix exports the DBC to ARXML and cantools loads that ARXML back with every message
and signal, and make_dbc.py writes the DBC of another node. The wire format itself is pinned by
test_protocol.py and protocol/vectors."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import canmatrix.formats
import cantools
import pytest

from flexjoint.can import protocol as P
from flexjoint.can import secoc

ROOT = Path(__file__).resolve().parents[2]
DBC = ROOT / "protocol" / "flexjoint.dbc"
MAKE_DBC = ROOT / "protocol" / "tools" / "make_dbc.py"


def make_dbc() -> ModuleType:
    spec = importlib.util.spec_from_file_location("make_dbc", MAKE_DBC)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    sys.modules["make_dbc"] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def heartbeat(errors: int) -> tuple[int, bytes]:
    """A secured Heartbeat as the bus carries it with a key: its payload and the SecOC trailer (CAN FD, 12 bytes)."""
    tx = P.Sender(1)
    can_id, data = tx.encode(
        P.Cmd.HEARTBEAT,
        {"state": 3, "insecure": 0, "errors": errors, "seq_echo": 7, "frames_rejected": 0, "e2e_errors": 0, "deadline_misses": 0},
    )
    return can_id, data + secoc.Sender(bytes(16)).protect(can_id, data)


# canmatrix's ARXML writer prints a factor with one decimal: these 0.001 V and 0.02 V scales are lost
CANMATRIX_LOSES_SCALE = frozenset({"VoltageCmd_voltage", "SensorAux_bus_voltage", "Telemetry_bus_voltage"})


def layout(db: Any, mux: bool = True) -> dict[int, tuple[str, set[tuple[object, ...]]]]:
    """Per frame ID: the message name and what each signal is on the wire (with ``mux``, how it is
    multiplexed too; the scale unless canmatrix loses it)."""
    return {
        m.frame_id: (
            m.name.removeprefix("FRAME_"),  # canmatrix names an ARXML frame FRAME_<message>
            {
                (s.name, s.start, s.length, s.byte_order, s.is_signed, s.is_float, s.offset)
                + ((s.scale,) if s.name not in CANMATRIX_LOSES_SCALE else ())
                + ((s.is_multiplexer, tuple(s.multiplexer_ids or ())) if mux else ())
                for s in m.signals
            },
        )
        for m in db.messages
    }


def test_cantools_decode_names_each_fault_bit() -> None:
    """A candump line of a Heartbeat with two faults latched, through the `cantools decode` command:
    each fault is a signal of its own, set or not."""
    can_id, data = heartbeat(int(P.FaultBit.SENSOR_TIMEOUT | P.FaultBit.DEADLINE))
    line = f"  vcan0  {can_id:03X}  [12]  " + " ".join(f"{b:02X}" for b in data) + "\n"
    done = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", "--single-line", str(DBC)],
        input=line,
        capture_output=True,
        text=True,
        check=True,
    )
    shown = dict(re.findall(r"Heartbeat_(\w+): (\w+)", done.stdout))
    assert shown["state"] == "FAULT"
    flags = {name: int(shown[f"errors_{name}"]) for name in P.FAULT_BITS}
    assert flags == {name: int(name in ("SENSOR_TIMEOUT", "DEADLINE")) for name in P.FAULT_BITS}
    assert shown["errors_unassigned"] == "0"


@pytest.mark.parametrize("bit", list(P.FaultBit))
def test_fault_bit_signals_are_the_bits_of_errors(bit: P.FaultBit) -> None:
    """Each one-bit signal sits on its bit of the u16 errors (bits 16..31) and decodes it alone."""
    db = cantools.database.load_file(str(DBC), strict=True)
    msg = db.get_message_by_name("Heartbeat")
    sig = msg.get_signal_by_name(f"Heartbeat_errors_{bit.name}")
    assert (sig.start, sig.length) == (16 + int(bit).bit_length() - 1, 1)
    decoded = msg.decode(heartbeat(int(bit))[1])
    assert [k for k, v in decoded.items() if k.startswith("Heartbeat_errors_") and v] == [sig.name]


def test_bit_signals_cover_errors_exactly() -> None:
    """Flags and the unassigned rest tile bits 16..31 (no overlap, no gap), so the DBC's reserved
    bits are the codec's, and the codec still sees one u16 ``errors``."""
    db = cantools.database.load_file(str(DBC), strict=True)
    bits = sorted(
        b
        for s in db.get_message_by_name("Heartbeat").signals
        if s.name.startswith("Heartbeat_errors_")
        for b in range(s.start, s.start + s.length)
    )
    assert bits == list(range(16, 32))
    errors = P.Codec(DBC).message(P.Cmd.HEARTBEAT).get_signal_by_name("errors")
    assert (errors.start, errors.length, errors.minimum, errors.maximum) == (16, 16, 0, 0xFFFF)
    can_id, data = heartbeat(0x8001)
    frame = P.Codec(DBC).decode(can_id, data[: P.DLC])  # a bit without a name still travels (the payload)
    assert frame.signals["errors"] == 0x8001


def test_signal_names_are_unique_in_the_database() -> None:
    db = cantools.database.load_file(str(DBC), strict=True)
    names = [s.name for m in db.messages for s in m.signals]
    assert len(names) == len(set(names))


def _fill_base_type_encodings(arxml: Path) -> None:
    """canmatrix (1.3) writes BASE-TYPE-ENCODING only for IEEE754 types; AUTOSAR makes it optional,
    cantools requires it. Give each integer base type the encoding its name says."""
    text = arxml.read_text()

    def encoded(m: re.Match[str]) -> str:
        body = m.group(0)
        if "BASE-TYPE-ENCODING" in body:
            return body
        name = re.search(r"<SHORT-NAME>(\w+)</SHORT-NAME>", body)
        assert name is not None
        enc = "2C" if name.group(1).startswith("sint") else "NONE"
        return body.replace("</SW-BASE-TYPE>", f"<BASE-TYPE-ENCODING>{enc}</BASE-TYPE-ENCODING></SW-BASE-TYPE>")

    arxml.write_text(re.sub(r"<SW-BASE-TYPE>.*?</SW-BASE-TYPE>", encoded, text, flags=re.S))


def test_arxml_export_by_canmatrix_reloads_in_cantools(tmp_path: Path) -> None:
    """DBC -> canmatrix -> ARXML 4 -> cantools: the same messages and signals, each with its name,
    bits, type and offset. (Names repeated across messages, e2e_crc in every one, made this fail:
    one ARXML path each.) What canmatrix 1.3's writer loses is pinned here and listed in
    protocol/README.md: a multiplexed frame becomes one plain PDU (cantools loads it only without its
    overlap check), the 0.001 scales of VoltageCmd_voltage and SensorAux_bus_voltage become 0 (the
    0.02 of Telemetry_bus_voltage 1), and the CAN FD flag of the secured frames is dropped before the
    export (their 12 bytes stay)."""
    arxml = tmp_path / "flexjoint.arxml"
    matrix = canmatrix.formats.loadp_flat(str(DBC))
    for frame in matrix.frames:  # canmatrix 1.3 writes a CAN FD frame's Rx behaviour twice, which cantools refuses
        frame.is_fd = False
    canmatrix.formats.dumpp({"": matrix}, str(arxml), arVersion="4.1.0")
    _fill_base_type_encodings(arxml)
    back = cantools.database.load_file(str(arxml), strict=False)
    dbc = cantools.database.load_file(str(DBC), strict=True)
    assert layout(back, mux=False) == layout(dbc, mux=False)
    lossy = {s.name for m in dbc.messages for s in m.signals if float(f"{s.scale:.1f}") != s.scale}
    assert lossy == CANMATRIX_LOSES_SCALE
    assert sum(len(m.signals) for m in back.messages) == sum(len(m.signals) for m in dbc.messages)
    plain = {m.frame_id for m in dbc.messages if not m.is_multiplexed()}
    assert {k: v for k, v in layout(back).items() if k in plain} == {k: v for k, v in layout(dbc).items() if k in plain}


def test_node_option_writes_that_nodes_ids(tmp_path: Path) -> None:
    out = tmp_path / "node3.dbc"
    subprocess.run([sys.executable, str(MAKE_DBC), "--node", "3", "-o", str(out)], check=True)
    db3 = cantools.database.load_file(str(out), strict=True)
    assert sorted(m.frame_id for m in db3.messages) == sorted(P.can_id(3, c) for c in [*P.Cmd, *P.RESYNC_CMDS])
    assert {m.name for m in db3.messages} == {m.name for m in cantools.database.load_file(str(DBC)).messages}
    assert make_dbc().is_current(out, 3) and not make_dbc().is_current(out, 1)


def test_nodes_option_writes_one_dbc_for_a_bus_of_drives(tmp_path: Path) -> None:
    """--nodes 1-3: every frame of every drive, named Node<N>_<frame>; a Heartbeat of drive 2
    through `cantools decode` is that drive's, its faults by name."""
    out = tmp_path / "bus.dbc"
    subprocess.run([sys.executable, str(MAKE_DBC), "--nodes", "1-3", "-o", str(out)], check=True)
    bus = cantools.database.load_file(str(out), strict=True)
    assert sorted(m.frame_id for m in bus.messages) == sorted(P.can_id(n, c) for n in (1, 2, 3) for c in [*P.Cmd, *P.RESYNC_CMDS])
    assert bus.get_message_by_frame_id(P.can_id(2, P.Cmd.HEARTBEAT)).name == "Node2_Heartbeat"
    names = [s.name for m in bus.messages for s in m.signals]
    assert len(names) == len(set(names))
    can_id, data = P.Sender(2).encode(
        P.Cmd.HEARTBEAT,
        {
            "state": 3,
            "insecure": 0,
            "errors": int(P.FaultBit.CONFIG),
            "seq_echo": 0,
            "frames_rejected": 0,
            "e2e_errors": 0,
            "deadline_misses": 0,
        },
    )
    decoded = bus.decode_message(can_id, data + bytes(P.TRAILER_BYTES))  # as a secured frame carries it
    assert [k for k, v in decoded.items() if "_errors_" in k and v] == ["Node2_Heartbeat_errors_CONFIG"]
    assert make_dbc().is_current(out, nodes=[1, 2, 3])


@pytest.mark.parametrize("args", [["--nodes", "1,1", "-o", "x.dbc"], ["--nodes", "2-1", "-o", "x.dbc"], ["--nodes", "1-3"]])
def test_nodes_option_refuses_a_bad_list_in_one_line(args: list[str], tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, str(MAKE_DBC), *args], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 2 and "--nodes" in done.stderr.splitlines()[-1] and "Traceback" not in done.stderr
    assert not (tmp_path / "x.dbc").exists()
    assert make_dbc().is_current(DBC)  # the checked-in DBC untouched


@pytest.mark.parametrize("node", ["0", "64", "x"])
def test_node_option_refuses_a_bad_node_in_one_line(node: str, tmp_path: Path) -> None:
    out = tmp_path / "bad.dbc"
    done = subprocess.run([sys.executable, str(MAKE_DBC), "--node", node, "-o", str(out)], capture_output=True, text=True)
    assert done.returncode == 2 and "--node" in done.stderr and "Traceback" not in done.stderr
    assert not out.exists()


@pytest.mark.parametrize("counter", ["frames_rejected", "e2e_errors", "deadline_misses"])
def test_heartbeat_counters_say_they_saturate(counter: str) -> None:
    """One truth: the DBC comment says what protocol/README.md and the drive do."""
    db = cantools.database.load_file(str(DBC), strict=True)
    sig = db.get_message_by_name("Heartbeat").get_signal_by_name(f"Heartbeat_{counter}")
    assert sig.comment.endswith("saturating at 255") and sig.maximum == 255
    readme = (ROOT / "protocol" / "README.md").read_text()
    assert re.search(rf"`{counter}` \| u8 \| [^|]*saturating at 255 \|", readme)
