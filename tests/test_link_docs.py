"""docs/protocol.md agrees with the code: its layout tables with the struct
formats, its worked example with what the encoder produces."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from dplusplus.link.framing import crc16, wrap
from dplusplus.link.messages import (
    MESSAGES,
    Ack,
    AckStatus,
    Cmd,
    Heading,
    MsgType,
    Op,
    Report,
    RobotHello,
    RobotState,
    SensorSpec,
    decode,
    encode,
)

DOC = (Path(__file__).resolve().parents[1] / "docs" / "protocol.md").read_text()
TYPES = {"B": "u8", "b": "i8", "H": "u16", "h": "i16", "I": "u32", "i": "i32"}
SIZES = {"u8": 1, "i8": 1, "u16": 2, "i16": 2, "u32": 4, "i32": 4}


def _fields(fmt: str) -> list[str]:
    """``"<BBhh6H"`` -> ``["u8", "u8", "i16", "i16", "u16[6]"]``."""
    return [TYPES[c] + (f"[{n}]" if n else "") for n, c in re.findall(r"(\d*)([A-Za-z])", fmt.lstrip("<"))]


def _tables() -> dict[str, list[list[str]]]:
    """Message name -> rows (offset, size, type, field) of its first table."""
    out: dict[str, list[list[str]]] = {}
    for m in re.finditer(r"^### 0x([0-9A-F]{2}) (\w+)(.*?)(?=^### |^## |\Z)", DOC, re.MULTILINE | re.DOTALL):
        code, name, body = int(m.group(1), 16), m.group(2), m.group(3)
        assert MsgType[name] == code, name
        rows = [
            [c.strip() for c in line.strip().strip("|").split("|")]
            for line in body.splitlines()
            if line.startswith("| ")
        ]
        table = []
        for row in rows[1:]:  # the first row is the header
            if row[0] == "---":
                continue
            if row[0] == "status":
                break  # ACK's second table
            table.append(row)
        out[name] = table
    return out


def test_every_message_has_a_table():
    assert set(_tables()) == {t.name for t in MESSAGES}


@pytest.mark.parametrize("kind", list(MsgType), ids=lambda k: k.name)
def test_tables_match_struct_layouts(kind):
    cls = MESSAGES[kind]
    rows = _tables()[kind.name]
    fixed = [r for r in rows if r[0].isdigit()]
    repeated = [r for r in rows if not r[0].isdigit()]
    assert [r[2] for r in fixed] == _fields(cls.LAYOUT.format)
    offset = 0
    for off, size, typ, _field, _meaning in fixed:
        base, _, n = typ.partition("[")
        assert int(off) == offset and int(size) == SIZES[base] * int(n.rstrip("]") or 1)
        offset += int(size)
    assert offset == cls.LAYOUT.size
    if kind == MsgType.ROBOT_HELLO:  # the per-ranger block
        assert [r[2] for r in repeated] == _fields(SensorSpec.LAYOUT.format)
        assert [r[0] for r in repeated] == ["4 + 7k", "6 + 7k", "8 + 7k", "10 + 7k"]
    else:
        assert repeated == []


def _hex(label: str) -> bytes:
    m = re.search(rf"^{label}:\s+([0-9a-f ]+)$", DOC, re.MULTILINE)
    assert m, label
    return bytes.fromhex(m.group(1))


def test_worked_example_is_what_the_code_sends():
    cmd, ack = Cmd(Op.FORWARD, 1), Ack(1, AckStatus.OK)
    report = Report(
        state=RobotState.MOVING,
        x=2,
        y=5,
        heading=Heading.E,
        enc_left=1234,
        enc_right=1230,
        yaw_cdeg=-9000,
        ranges=(812, 0, 455, 0, 120, 0),
        last_cmd_seq=1,
        last_status=AckStatus.OK,
    )
    for label, msg, seq, ackb in (("CMD", cmd, 1, 4), ("ACK", ack, 5, 1), ("REPORT", report, 6, 1)):
        frame, wire = _hex(f"{label} frame"), _hex(f"{label} wire")
        assert encode(msg, seq, ackb) == frame and wrap(frame) == wire
        assert decode(frame) == (msg, seq, ackb)
    assert "0xDCEB" in DOC and crc16(_hex("CMD frame")[:-2]) == 0xDCEB


def test_doc_numbers():
    assert "0x29B1" in DOC and crc16(b"123456789") == 0x29B1
    assert "61 × 10 / 9600 + 0.05 = 0.1135 s" in DOC  # noqa: RUF001 - the docs' sign
    from dplusplus.link.arq import ack_timeout, hello_timeout

    assert round(ack_timeout(9600), 4) == 0.1135
    assert "104 × 10 / 9600 + 0.05 = 0.1583 s" in DOC and round(hello_timeout(9600), 4) == 0.1583  # noqa: RUF001
    assert len(wrap(encode(Report(), 0, 0))) == 41 and len(wrap(encode(Cmd(Op.STOP), 0, 0))) == 10
    assert len(wrap(encode(RobotHello(300, [SensorSpec(0, 1, 2)] * 6), 0, 0))) == 54


def test_the_paper_robot_s_hello_is_the_documented_bytes():
    from dplusplus.robot.firmware import sensor_specs
    from dplusplus.sensing.ir import PAPER_BEAMS

    m = re.search(r"For the paper's six rangers.*?```\n(.*?)```", DOC, re.DOTALL)
    assert m
    hello = RobotHello(300, sensor_specs(PAPER_BEAMS))
    assert hello.pack() == bytes.fromhex(m.group(1))
    assert [int(s.model) for s in hello.sensors] == [1, 1, 1, 2, 2, 2]
