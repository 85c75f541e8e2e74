"""The host-robot wire protocol: COBS frames with a CRC-16, stop-and-wait
commands, newest-wins reports, a fault layer and serial/socket/pty transports.

It knows nothing of planning.  ``docs/protocol.md`` describes every byte.
The transports need ``pyserial`` and the framing ``cobs`` (the ``link`` extra).
"""

from .arq import (CommandDone, CommandReceived, FakeClock, HelloReceived, HostLink, LinkStats,
                  PongReceived, ReportReceived, RobotLink, ack_timeout, byte_time, next_seq)
from .faults import FaultLayer, FaultSpec, FaultyLink
from .framing import MAX_FRAME, FrameDecoder, crc16, wrap
from .messages import (PROTOCOL_VERSION, Ack, AckStatus, Cmd, FrameError, Heading, HostHello,
                       LinkError, Message, Op, Ping, Pong, Report, RobotHello, RobotState,
                       SensorSpec, VersionError, decode, encode)

__all__ = [
    "Ack", "AckStatus", "Cmd", "CommandDone", "CommandReceived", "FakeClock", "FaultLayer",
    "FaultSpec", "FaultyLink", "FrameDecoder", "FrameError", "Heading", "HelloReceived",
    "HostHello", "HostLink", "LinkError", "LinkStats", "MAX_FRAME", "Message", "Op",
    "PROTOCOL_VERSION", "Ping", "Pong", "PongReceived", "Report", "ReportReceived", "RobotHello",
    "RobotLink", "RobotState", "SensorSpec", "VersionError", "ack_timeout", "byte_time", "crc16",
    "decode", "encode", "next_seq", "wrap",
]
