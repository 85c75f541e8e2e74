"""Optional frame signing in the style of MAVLink 2's message signing (sans-I/O).

Both ends hold the same secret key.  A signed frame sets bit 0x40 of its type
byte and carries, between its payload and its CRC, a 48-bit timestamp and the
first 6 bytes of HMAC-SHA256 under the key of every byte before the MAC::

    type|0x40 u8 | seq u8 | ack u8 | payload | timestamp u48 LE | mac 6 bytes | crc16 u16 LE

The CRC covers everything before it, as for an unsigned frame.  A receiver with
a key refuses an unsigned frame, a frame whose MAC does not match, and a frame
whose timestamp is not newer than the newest it accepted from its peer (a
replay).  The timestamp counts 10 µs steps since 2015-01-01 00:00 UTC (as
MAVLink's): an end with a clock (the host) sends the later of its clock and
its last timestamp plus one; an end without one (a robot) sends its last plus
one, having first taken over the newest timestamp it accepted.  So every
frame one end sends is newer than the last, retransmissions included (each is
signed afresh).  ``docs/protocol.md`` gives the bytes.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
from collections.abc import Callable

from .framing import crc16
from .messages import CRC, HEADER, FrameError

#: Bit of the type byte that marks a signed frame.
SIGNED = 0x40
#: Bytes of the MAC kept (of HMAC-SHA256's 32).
MAC_BYTES = 6
_STAMP = struct.Struct("<Q")
STAMP_BYTES = 6
#: Bytes a signature adds to a frame: the timestamp and the MAC.
SIGNATURE_BYTES = STAMP_BYTES + MAC_BYTES
#: Seconds from the Unix epoch to 2015-01-01 00:00 UTC, the timestamps' origin.
EPOCH_2015 = 1420070400.0
#: Shortest key accepted, bytes.
MIN_KEY_BYTES = 16


def stamp_of(unix_s: float) -> int:
    """The timestamp (10 µs steps since 2015) of a Unix time."""
    return max(0, int((unix_s - EPOCH_2015) * 100_000))


class Signer:
    """Signs what one end sends and checks what it receives.

    Parameters
    ----------
    key : bytes
        The shared secret, at least :data:`MIN_KEY_BYTES` bytes.
    wall_clock : callable, optional
        Unix seconds (``time.time``) for an end with a clock; ``None`` for one
        without, whose timestamps follow the newest it accepted.
    """

    def __init__(self, key: bytes, wall_clock: Callable[[], float] | None = None) -> None:
        if len(key) < MIN_KEY_BYTES:
            raise ValueError(f"a signing key needs at least {MIN_KEY_BYTES} bytes, got {len(key)}")
        self._key = bytes(key)
        self.wall_clock = wall_clock
        self.sent_stamp = 0  # the last timestamp sent
        self.peer_stamp = 0  # the newest timestamp accepted from the peer

    def _mac(self, data: bytes) -> bytes:
        return hmac.new(self._key, data, hashlib.sha256).digest()[:MAC_BYTES]

    def _next_stamp(self) -> int:
        now = stamp_of(self.wall_clock()) if self.wall_clock is not None else 0
        self.sent_stamp = max(self.sent_stamp + 1, self.peer_stamp + 1, now)
        return self.sent_stamp

    def sign(self, frame: bytes) -> bytes:
        """An unsigned frame (header, payload, CRC) as a signed one."""
        body = bytearray(frame[: -CRC.size])
        body[0] |= SIGNED
        body += _STAMP.pack(self._next_stamp())[:STAMP_BYTES]
        body += self._mac(bytes(body))
        return bytes(body) + CRC.pack(crc16(bytes(body)))

    def verify(self, frame: bytes) -> bytes:
        """A received signed frame as the unsigned frame it signs.

        Raises
        ------
        FrameError
            ``crc`` (a damaged frame), ``unsigned``, ``mac`` (a wrong key or a
            forgery) or ``replay`` (a timestamp not newer than the last accepted).
        """
        body = frame[: -CRC.size]
        if len(frame) < CRC.size or crc16(body) != CRC.unpack(frame[-CRC.size :])[0]:
            raise FrameError("crc", "a damaged frame")
        if len(frame) < HEADER.size + SIGNATURE_BYTES + CRC.size or not body[0] & SIGNED:
            raise FrameError("unsigned", "an unsigned frame on a signed link")
        signed, mac = body[:-MAC_BYTES], body[-MAC_BYTES:]
        if not hmac.compare_digest(self._mac(signed), mac):
            raise FrameError("mac", "the frame's MAC does not match the key")
        (stamp,) = _STAMP.unpack(signed[-STAMP_BYTES:] + b"\x00\x00")
        if stamp <= self.peer_stamp:
            raise FrameError("replay", f"timestamp {stamp} is not newer than {self.peer_stamp}")
        self.peer_stamp = stamp
        plain = bytes([signed[0] & ~SIGNED]) + signed[1:-STAMP_BYTES]
        return plain + CRC.pack(crc16(plain))


def read_key(text: str) -> bytes:
    """A key written as hex (32 digits or more, as in a key file)."""
    try:
        key = bytes.fromhex(text.strip())
    except ValueError:
        raise ValueError("a signing key is written as hexadecimal digits") from None
    if len(key) < MIN_KEY_BYTES:
        raise ValueError(
            f"a signing key needs at least {MIN_KEY_BYTES} bytes ({2 * MIN_KEY_BYTES} hex digits)"
        )
    return key


__all__ = ["MAC_BYTES", "SIGNATURE_BYTES", "SIGNED", "Signer", "read_key", "stamp_of"]
