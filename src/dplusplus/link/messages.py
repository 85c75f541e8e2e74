"""The link's messages: fixed little-endian layouts, one frozen dataclass each.

A frame is ``type u8 | seq u8 | ack u8 | payload | crc16 u16 LE``; the CRC
(:func:`~dplusplus.link.framing.crc16`) covers everything before it.  Types with
the high bit set travel from the robot to the host.  ``docs/protocol.md``
gives every layout byte by byte; the ``struct`` formats below are the
reference it is checked against.

:func:`decode` either returns exactly the message that was encoded or raises
:class:`FrameError`: a bad CRC, an unknown type, a wrong payload length or an
out-of-range enum field never becomes a message.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, ClassVar, TypeVar

from ..errors import InputError
from .framing import MAX_FRAME, crc16

#: Protocol version carried in both HELLOs; a peer with another version is refused.
#: Version 2 names each ranger's model in ROBOT_HELLO.
PROTOCOL_VERSION = 2
#: Range slots in every REPORT (the paper's robot has six IR rangers).
NUM_RANGES = 6

HEADER = struct.Struct("<BBB")
CRC = struct.Struct("<H")
#: Header plus CRC: the smallest frame.
OVERHEAD = HEADER.size + CRC.size


class LinkError(Exception):
    """Something on the link went wrong (a bad frame, a lost link)."""


class FrameError(LinkError):
    """A frame that does not decode into a message.

    Parameters
    ----------
    reason : str
        ``"crc"``, ``"type"``, ``"length"`` or ``"field"``.
    detail : str
        One line for a log.
    """

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


class VersionError(LinkError, InputError):
    """The peer's HELLO names a protocol version this side does not speak."""

    def __init__(self, version: int) -> None:
        super().__init__(
            f"the robot speaks link protocol version {version}; this host speaks version {PROTOCOL_VERSION}"
        )
        self.version = version


class MsgType(IntEnum):
    """The frame's first byte.  0x80 set: robot to host."""

    HOST_HELLO = 0x01
    CMD = 0x02
    PING = 0x03
    ROBOT_HELLO = 0x81
    ACK = 0x82
    REPORT = 0x83
    PONG = 0x84


class Op(IntEnum):
    """What a CMD asks for."""

    STOP = 0
    FORWARD = 1
    LEFT = 2
    RIGHT = 3


class AckStatus(IntEnum):
    """What the robot did with a command (see ``docs/protocol.md``).

    ``BUSY`` does not consume the command's seq: the host sends the same seq
    again later.  Every other status consumes it.
    """

    OK = 0
    BUSY = 1
    REFUSED = 2
    BUMPED = 3
    ESTOP = 4
    #: The seq was already consumed by a different command (same seq, other content):
    #: this command was not executed, and the seq stays the other command's.
    CONFLICT = 5


class RangerModel(IntEnum):
    """The kind of ranger a ROBOT_HELLO names, so that the host may model its noise.

    ``EXACT`` is an exact ranger, or one the robot does not name.
    """

    EXACT = 0
    #: Sharp GP2Y0A02YK0F, 20-150 cm.
    SHARP_GP2Y0A02YK0F = 1
    #: Sharp GP2D120, 4-30 cm.
    SHARP_GP2D120 = 2

    @classmethod
    def of_window(cls, min_mm: int, max_mm: int) -> RangerModel:
        """The Sharp model whose datasheet window is ``min_mm``-``max_mm``, else ``EXACT``."""
        return _SHARP_WINDOWS.get((int(min_mm), int(max_mm)), cls.EXACT)

    @classmethod
    def of_part(cls, part: str) -> RangerModel:
        """The code of the Sharp part named ``part`` (``"GP2D120"``), else ``EXACT``."""
        return next((m for m in cls if m.part == part), cls.EXACT)

    @property
    def part(self) -> str:
        """The Sharp part's name (as :attr:`dplusplus.sensing.ir.IRBeam.model` names it),
        ``""`` for ``EXACT``."""
        return self.name.removeprefix("SHARP_") if self is not RangerModel.EXACT else ""


#: The Sharp rangers' usable windows (mm), as their datasheets give them.
_SHARP_WINDOWS = {
    (200, 1500): RangerModel.SHARP_GP2Y0A02YK0F,
    (40, 300): RangerModel.SHARP_GP2D120,
}


class RobotState(IntEnum):
    """The robot's motion state in a REPORT."""

    IDLE = 0
    MOVING = 1
    TURNING = 2
    STOPPED = 3


class Heading(IntEnum):
    """Cardinal heading: 0 = north (towards row 0), clockwise."""

    N = 0
    E = 1
    S = 2
    W = 3


_E = TypeVar("_E", bound=IntEnum)


def _enum(kind: type[_E], value: int, name: str) -> _E:
    try:
        return kind(value)
    except ValueError:
        raise FrameError("field", f"{name}={value} is not a {kind.__name__}") from None


def _exact(payload: bytes, layout: struct.Struct, name: str) -> tuple[Any, ...]:
    if len(payload) != layout.size:
        raise FrameError("length", f"{name} payload has {len(payload)} bytes, not {layout.size}")
    return layout.unpack(payload)


def _pack(layout: struct.Struct, name: str, *values: int) -> bytes:
    try:
        return layout.pack(*values)
    except struct.error as exc:
        raise ValueError(f"{name}: a field is out of range ({exc})") from None


@dataclass(frozen=True)
class HostHello:
    """Host to robot: opens (or reopens) a session.  Payload ``version u8``."""

    version: int = PROTOCOL_VERSION
    TYPE: ClassVar[MsgType] = MsgType.HOST_HELLO
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<B")

    def pack(self) -> bytes:
        """Encode the message as its frame payload (the type byte and framing not included).

        Returns
        -------
        bytes
            The payload in the layout of :attr:`LAYOUT`.

        Raises
        ------
        ValueError
            A field does not fit its width in the layout.
        """
        return _pack(self.LAYOUT, "HostHello", self.version)

    @classmethod
    def unpack(cls, payload: bytes) -> HostHello:
        """Decode a HostHello payload (the frame's bytes after the type byte).

        Parameters
        ----------
        payload : bytes
            The payload, exactly as long as the layout.

        Returns
        -------
        HostHello
            The message.

        Raises
        ------
        FrameError
            ``"length"``: the payload is not the layout's size.
        VersionError
            The payload's first byte names a protocol version other than this side's.
        """
        if payload[:1] and payload[0] != PROTOCOL_VERSION:
            raise VersionError(payload[0])
        (version,) = _exact(payload, cls.LAYOUT, "HostHello")
        return cls(version)


@dataclass(frozen=True)
class Cmd:
    """Host to robot: one motion command.  Payload ``op u8 | count u8``.

    ``count`` repeats the motion (cells forward, quarter turns); STOP ignores it.
    The frame's ``seq`` is the command's sequence number.
    """

    op: Op
    count: int = 1
    TYPE: ClassVar[MsgType] = MsgType.CMD
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<BB")

    def pack(self) -> bytes:
        """Encode the message as its frame payload (the type byte and framing not included).

        Returns
        -------
        bytes
            The payload in the layout of :attr:`LAYOUT`.

        Raises
        ------
        ValueError
            A field does not fit its width in the layout.
        """
        return _pack(self.LAYOUT, "Cmd", int(self.op), self.count)

    @classmethod
    def unpack(cls, payload: bytes) -> Cmd:
        """Decode a Cmd payload (the frame's bytes after the type byte).

        Parameters
        ----------
        payload : bytes
            The payload, exactly as long as the layout.

        Returns
        -------
        Cmd
            The message.

        Raises
        ------
        FrameError
            ``"length"``: the payload is not the layout's size; ``"field"``: the op is not an :class:`Op`.
        """
        op, count = _exact(payload, cls.LAYOUT, "Cmd")
        return cls(_enum(Op, op, "op"), count)


@dataclass(frozen=True)
class Ping:
    """Host to robot: are you there?  Payload ``token u16``, echoed by PONG."""

    token: int = 0
    TYPE: ClassVar[MsgType] = MsgType.PING
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<H")

    def pack(self) -> bytes:
        """Encode the message as its frame payload (the type byte and framing not included).

        Returns
        -------
        bytes
            The payload in the layout of :attr:`LAYOUT`.

        Raises
        ------
        ValueError
            A field does not fit its width in the layout.
        """
        return _pack(self.LAYOUT, "Ping", self.token)

    @classmethod
    def unpack(cls, payload: bytes) -> Ping:
        """Decode a Ping payload (the frame's bytes after the type byte).

        Parameters
        ----------
        payload : bytes
            The payload, exactly as long as the layout.

        Returns
        -------
        Ping
            The message.

        Raises
        ------
        FrameError
            ``"length"``: the payload is not the layout's size.
        """
        return cls(*_exact(payload, cls.LAYOUT, "Ping"))


@dataclass(frozen=True)
class SensorSpec:
    """One ranger's mounting: angle in degrees (0 = ahead, positive = to the left),
    its usable range in millimetres and its model (:class:`RangerModel`)."""

    angle_deg: int
    min_mm: int
    max_mm: int
    model: RangerModel = RangerModel.EXACT
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<hHHB")


@dataclass(frozen=True)
class RobotHello:
    """Robot to host: its protocol version, cell size and rangers.

    Payload ``version u8 | cell_mm u16 | n u8`` then ``n`` times
    ``angle_deg i16 | min_mm u16 | max_mm u16 | model u8`` (0 <= n <= 6; ``model``
    a :class:`RangerModel`).  The frame's
    ``ack`` is the seq of the last command the robot executed (0 = none), from
    which the host numbers its next command.
    """

    cell_mm: int
    sensors: tuple[SensorSpec, ...] = ()
    version: int = PROTOCOL_VERSION
    TYPE: ClassVar[MsgType] = MsgType.ROBOT_HELLO
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<BHB")

    def __post_init__(self) -> None:
        object.__setattr__(self, "sensors", tuple(self.sensors))
        if len(self.sensors) > NUM_RANGES:
            raise ValueError(f"RobotHello: at most {NUM_RANGES} sensors, not {len(self.sensors)}")

    def pack(self) -> bytes:
        """Encode the message as its frame payload (the type byte and framing not included).

        Returns
        -------
        bytes
            The payload in the layout of :attr:`LAYOUT`, followed by one :class:`SensorSpec` per sensor.

        Raises
        ------
        ValueError
            A field does not fit its width in the layout.
        """
        head = _pack(self.LAYOUT, "RobotHello", self.version, self.cell_mm, len(self.sensors))
        return head + b"".join(
            _pack(SensorSpec.LAYOUT, "SensorSpec", s.angle_deg, s.min_mm, s.max_mm, int(s.model))
            for s in self.sensors
        )

    @classmethod
    def unpack(cls, payload: bytes) -> RobotHello:
        """Decode a RobotHello payload: the head, then one :class:`SensorSpec` per sensor.

        Parameters
        ----------
        payload : bytes
            The payload (the frame's bytes after the type byte).

        Returns
        -------
        RobotHello
            The message.

        Raises
        ------
        VersionError
            The payload's first byte names a protocol version other than this side's.
        FrameError
            ``"length"``: shorter than the head, or not as long as its sensor count says;
            ``"field"``: more than ``NUM_RANGES`` sensors, or a sensor model that is not a
            :class:`RangerModel`.
        """
        if payload[:1] and payload[0] != PROTOCOL_VERSION:
            raise VersionError(payload[0])
        if len(payload) < cls.LAYOUT.size:
            raise FrameError("length", f"RobotHello payload has {len(payload)} bytes")
        version, cell_mm, n = cls.LAYOUT.unpack_from(payload)
        if n > NUM_RANGES:
            raise FrameError("field", f"RobotHello has {n} sensors (at most {NUM_RANGES})")
        want = cls.LAYOUT.size + n * SensorSpec.LAYOUT.size
        if len(payload) != want:
            raise FrameError("length", f"RobotHello payload has {len(payload)} bytes, not {want}")
        sensors = []
        for i in range(n):
            angle, lo, hi, model = SensorSpec.LAYOUT.unpack_from(
                payload, cls.LAYOUT.size + SensorSpec.LAYOUT.size * i
            )
            sensors.append(SensorSpec(angle, lo, hi, _enum(RangerModel, model, "model")))
        return cls(cell_mm, tuple(sensors), version)


@dataclass(frozen=True)
class Ack:
    """Robot to host: the fate of command ``cmd_seq``.  Payload ``cmd_seq u8 | status u8``."""

    cmd_seq: int
    status: AckStatus = AckStatus.OK
    TYPE: ClassVar[MsgType] = MsgType.ACK
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<BB")

    def pack(self) -> bytes:
        """Encode the message as its frame payload (the type byte and framing not included).

        Returns
        -------
        bytes
            The payload in the layout of :attr:`LAYOUT`.

        Raises
        ------
        ValueError
            A field does not fit its width in the layout.
        """
        return _pack(self.LAYOUT, "Ack", self.cmd_seq, int(self.status))

    @classmethod
    def unpack(cls, payload: bytes) -> Ack:
        """Decode a Ack payload (the frame's bytes after the type byte).

        Parameters
        ----------
        payload : bytes
            The payload, exactly as long as the layout.

        Returns
        -------
        Ack
            The message.

        Raises
        ------
        FrameError
            ``"length"``: the payload is not the layout's size; ``"field"``: the status is not an
            :class:`AckStatus`.
        """
        seq, status = _exact(payload, cls.LAYOUT, "Ack")
        return cls(seq, _enum(AckStatus, status, "status"))


@dataclass(frozen=True)
class Report:
    """Robot to host: what the robot is doing and what its sensors see.

    Payload (33 bytes) ``state u8 | flags u8 | last_cmd_seq u8 | last_status u8 |
    x i16 | y i16 | heading u8 | enc_left i32 | enc_right i32 | yaw_cdeg i32 |
    ranges 6 x u16``.  ``flags`` bit 0 is the proximity flag; the other bits
    are sent as 0 and must be 0.  ``yaw_cdeg`` is the gyro's integrated yaw in
    hundredths of a degree since power-up (counter-clockwise positive, not
    wrapped).  A range of 0 means nothing in range.
    """

    state: RobotState = RobotState.IDLE
    x: int = 0
    y: int = 0
    heading: Heading = Heading.N
    enc_left: int = 0
    enc_right: int = 0
    yaw_cdeg: int = 0
    ranges: tuple[int, ...] = (0,) * NUM_RANGES
    proximity: bool = False
    last_cmd_seq: int = 0
    last_status: AckStatus = AckStatus.OK
    TYPE: ClassVar[MsgType] = MsgType.REPORT
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<BBBBhhBiii6H")

    def __post_init__(self) -> None:
        object.__setattr__(self, "ranges", tuple(self.ranges))
        if len(self.ranges) != NUM_RANGES:
            raise ValueError(f"Report: {NUM_RANGES} ranges, not {len(self.ranges)}")

    def pack(self) -> bytes:
        """Encode the message as its frame payload (the type byte and framing not included).

        Returns
        -------
        bytes
            The payload in the layout of :attr:`LAYOUT` (``proximity`` as bit 0 of the flags byte).

        Raises
        ------
        ValueError
            A field does not fit its width in the layout.
        """
        return _pack(
            self.LAYOUT,
            "Report",
            int(self.state),
            int(bool(self.proximity)),
            self.last_cmd_seq,
            int(self.last_status),
            self.x,
            self.y,
            int(self.heading),
            self.enc_left,
            self.enc_right,
            self.yaw_cdeg,
            *self.ranges,
        )

    @classmethod
    def unpack(cls, payload: bytes) -> Report:
        """Decode a Report payload (the frame's bytes after the type byte).

        Parameters
        ----------
        payload : bytes
            The payload, exactly as long as the layout.

        Returns
        -------
        Report
            The message.

        Raises
        ------
        FrameError
            ``"length"``: the payload is not the layout's size; ``"field"``: reserved flag bits set, or a
            state, heading or status out of its enum.
        """
        (state, flags, last, status, x, y, heading, el, er, yaw, *ranges) = _exact(
            payload, cls.LAYOUT, "Report"
        )
        if flags & ~1:
            raise FrameError("field", f"Report flags {flags:#04x} has reserved bits set")
        return cls(
            _enum(RobotState, state, "state"),
            x,
            y,
            _enum(Heading, heading, "heading"),
            el,
            er,
            yaw,
            tuple(ranges),
            bool(flags & 1),
            last,
            _enum(AckStatus, status, "last_status"),
        )


@dataclass(frozen=True)
class Pong:
    """Robot to host: the answer to PING.  Payload ``token u16`` (the PING's)."""

    token: int = 0
    TYPE: ClassVar[MsgType] = MsgType.PONG
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<H")

    def pack(self) -> bytes:
        """Encode the message as its frame payload (the type byte and framing not included).

        Returns
        -------
        bytes
            The payload in the layout of :attr:`LAYOUT`.

        Raises
        ------
        ValueError
            A field does not fit its width in the layout.
        """
        return _pack(self.LAYOUT, "Pong", self.token)

    @classmethod
    def unpack(cls, payload: bytes) -> Pong:
        """Decode a Pong payload (the frame's bytes after the type byte).

        Parameters
        ----------
        payload : bytes
            The payload, exactly as long as the layout.

        Returns
        -------
        Pong
            The message.

        Raises
        ------
        FrameError
            ``"length"``: the payload is not the layout's size.
        """
        return cls(*_exact(payload, cls.LAYOUT, "Pong"))


Message = HostHello | Cmd | Ping | RobotHello | Ack | Report | Pong
MESSAGES: dict[int, type[Message]] = {
    cls.TYPE: cls for cls in (HostHello, Cmd, Ping, RobotHello, Ack, Report, Pong)
}


def encode(msg: Message, seq: int, ack: int) -> bytes:
    """Build one frame: header, payload, CRC (not yet COBS-stuffed).

    Parameters
    ----------
    msg : Message
        The message.
    seq, ack : int
        The header's sequence and acknowledgement bytes (0-255).

    Returns
    -------
    bytes
        The frame; :func:`~dplusplus.link.framing.wrap` puts it on the wire.

    Raises
    ------
    ValueError
        A field out of its range, or a frame over ``MAX_FRAME`` bytes.
    """
    body = _pack(HEADER, "header", int(msg.TYPE), seq, ack) + msg.pack()
    if len(body) + CRC.size > MAX_FRAME:
        raise ValueError(f"frame of {len(body) + CRC.size} bytes is over {MAX_FRAME}")
    return body + CRC.pack(crc16(body))


def decode(frame: bytes) -> tuple[Message, int, int]:
    """Parse one frame (already unstuffed).

    Parameters
    ----------
    frame : bytes
        What :class:`~dplusplus.link.framing.FrameDecoder` yielded.

    Returns
    -------
    (Message, int, int)
        The message, the header's seq and ack.

    Raises
    ------
    FrameError
        Bad CRC, unknown type, wrong length or a field out of range.
    VersionError
        A HELLO (with a good CRC) from another protocol version.
    """
    if len(frame) < OVERHEAD:
        raise FrameError("length", f"frame has {len(frame)} bytes, fewer than {OVERHEAD}")
    body = frame[: -CRC.size]
    (crc,) = CRC.unpack(frame[-CRC.size :])
    if crc16(body) != crc:
        raise FrameError("crc", f"CRC {crc:#06x} != computed {crc16(body):#06x}")
    kind, seq, ack = HEADER.unpack_from(body)
    cls = MESSAGES.get(kind)
    if cls is None:
        raise FrameError("type", f"unknown message type {kind:#04x}")
    return cls.unpack(bytes(body[HEADER.size :])), seq, ack
