"""Message layouts: round trips, and nothing malformed decodes."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dplusplus.errors import InputError
from dplusplus.link.framing import crc16
from dplusplus.link.messages import (
    CRC,
    HEADER,
    MESSAGES,
    NUM_RANGES,
    PROTOCOL_VERSION,
    Ack,
    AckStatus,
    Cmd,
    FrameError,
    Heading,
    HostHello,
    MsgType,
    Op,
    Ping,
    Pong,
    Report,
    RobotHello,
    RobotState,
    SensorSpec,
    VersionError,
    decode,
    encode,
)

u8, u16 = st.integers(0, 255), st.integers(0, 0xFFFF)
i16, i32 = st.integers(-(2**15), 2**15 - 1), st.integers(-(2**31), 2**31 - 1)
sensor = st.builds(SensorSpec, i16, u16, u16)
MESSAGE = st.one_of(
    st.just(HostHello()),
    st.builds(Cmd, st.sampled_from(Op), u8),
    st.builds(Ping, u16),
    st.builds(RobotHello, u16, st.lists(sensor, max_size=NUM_RANGES).map(tuple)),
    st.builds(Ack, u8, st.sampled_from(AckStatus)),
    st.builds(
        Report,
        st.sampled_from(RobotState),
        i16,
        i16,
        st.sampled_from(Heading),
        i32,
        i32,
        i32,
        st.lists(u16, min_size=6, max_size=6).map(tuple),
        st.booleans(),
        u8,
        st.sampled_from(AckStatus),
    ),
    st.builds(Pong, u16),
)


def _frame(kind: int, payload: bytes, seq: int = 1, ack: int = 0) -> bytes:
    body = HEADER.pack(kind, seq, ack) + payload
    return body + CRC.pack(crc16(body))


@given(MESSAGE, u8, u8)
@settings(max_examples=500, deadline=None)
def test_round_trip(msg, seq, ack):
    got, s, a = decode(encode(msg, seq, ack))
    assert (got, s, a) == (msg, seq, ack) and type(got) is type(msg)


def test_layout_sizes():
    assert Report.LAYOUT.size == 33 and len(encode(Report(), 0, 0)) == 38
    assert len(encode(Cmd(Op.LEFT), 0, 0)) == 7
    assert SensorSpec.LAYOUT.size == 7  # version 2: the model byte
    assert len(encode(RobotHello(300, [SensorSpec(0, 200, 1500)] * 6), 0, 0)) == 51
    assert all((t & 0x80) == (cls in (RobotHello, Ack, Report, Pong)) * 0x80 for t, cls in MESSAGES.items())


def test_little_endian_fields():
    frame = encode(Report(enc_left=0x01020304, ranges=(0x0A0B, 0, 0, 0, 0, 0)), 0, 0)
    assert frame[3 + 9 : 3 + 13] == bytes([4, 3, 2, 1])
    assert frame[3 + 21 : 3 + 23] == bytes([0x0B, 0x0A])


@given(MESSAGE, u8, u8, st.integers(-3, 3).filter(bool))
@settings(max_examples=300, deadline=None)
def test_wrong_length_is_rejected_even_with_a_good_crc(msg, seq, ack, delta):
    body = encode(msg, seq, ack)[:-2]
    body = body + bytes(delta) if delta > 0 else body[: max(3, len(body) + delta)]
    if body == encode(msg, seq, ack)[:-2]:
        return
    with pytest.raises(FrameError) as info:
        decode(body + CRC.pack(crc16(body)))
    assert info.value.reason in ("length", "field")


def test_unknown_type_and_bad_fields_are_rejected():
    with pytest.raises(FrameError, match="type"):
        decode(_frame(0x42, b""))
    with pytest.raises(FrameError, match="field"):
        decode(_frame(MsgType.CMD, bytes([7, 1])))  # op 7
    with pytest.raises(FrameError, match="field"):
        decode(_frame(MsgType.ACK, bytes([1, 9])))  # status 9
    bad_flags = bytearray(Report().pack())
    bad_flags[1] = 0x02
    with pytest.raises(FrameError, match="field"):
        decode(_frame(MsgType.REPORT, bytes(bad_flags)))
    seven = RobotHello.LAYOUT.pack(PROTOCOL_VERSION, 300, 7) + SensorSpec.LAYOUT.pack(0, 1, 2, 0) * 7
    with pytest.raises(FrameError, match="field"):
        decode(_frame(MsgType.ROBOT_HELLO, seven))
    bad_model = RobotHello.LAYOUT.pack(PROTOCOL_VERSION, 300, 1) + SensorSpec.LAYOUT.pack(0, 1, 2, 3)
    with pytest.raises(FrameError, match="model=3"):
        decode(_frame(MsgType.ROBOT_HELLO, bad_model))
    short = RobotHello.LAYOUT.pack(PROTOCOL_VERSION, 300, 1) + SensorSpec.LAYOUT.pack(0, 1, 2, 0)[:6]
    with pytest.raises(FrameError, match="length"):
        decode(_frame(MsgType.ROBOT_HELLO, short))  # a version-1 ranger: no model byte
    good = encode(Ping(1), 0, 0)
    with pytest.raises(FrameError, match="crc"):
        decode(good[:-1] + bytes([good[-1] ^ 1]))
    with pytest.raises(FrameError, match="length"):
        decode(b"\x03\x00")


def test_other_protocol_version_is_a_version_error():
    frame = _frame(MsgType.ROBOT_HELLO, bytes([PROTOCOL_VERSION + 1, 9, 9]))
    with pytest.raises(VersionError) as info:
        decode(frame)
    assert info.value.version == PROTOCOL_VERSION + 1
    assert isinstance(info.value, InputError) and "\n" not in str(info.value)
    with pytest.raises(VersionError):
        decode(_frame(MsgType.HOST_HELLO, bytes([0])))


def test_encode_rejects_out_of_range_fields():
    for msg in (Cmd(Op.FORWARD, 256), Ack(-1), Report(x=40000), Ping(70000)):
        with pytest.raises(ValueError):
            encode(msg, 0, 0)
    with pytest.raises(ValueError):
        encode(Ping(), 256, 0)
    with pytest.raises(ValueError):
        Report(ranges=(1, 2, 3))
    with pytest.raises(ValueError):
        RobotHello(300, [SensorSpec(0, 1, 2)] * 7)
