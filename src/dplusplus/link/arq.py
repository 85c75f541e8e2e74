"""Stop-and-wait reliability for commands, newest-wins for reports (sans-I/O).

:class:`HostLink` and :class:`RobotLink` are protocol state machines: they are
fed received bytes and the current time, and they queue bytes to send
(:meth:`_Endpoint.data_to_send`).  They never read a clock or touch a port, so
the same code runs over a serial line, a socket, a pty, or a fake clock in a
test.  The rules they follow are set out in ``docs/protocol.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any

from .framing import FrameDecoder, wire_length, wrap
from .messages import (
    OVERHEAD,
    Ack,
    AckStatus,
    Cmd,
    FrameError,
    HostHello,
    Message,
    Ping,
    Pong,
    Report,
    RobotHello,
    SensorSpec,
    VersionError,
    decode,
    encode,
)
from .signing import SIGNATURE_BYTES, Signer

#: A quiet spell longer than this (s) without a valid frame counts as an outage.
OUTAGE_AFTER = 1.0
#: Cap on the host's exponentially backed-off retransmission timeout (s).
MAX_RTO = 1.0


class FakeClock:
    """A clock for tests: time moves only when told to.

    Parameters
    ----------
    start : float
        The first reading.
    """

    def __init__(self, start: float = 0.0) -> None:
        self.t = float(start)

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        """Move time on by ``dt`` seconds (never back)."""
        self.t += max(0.0, dt)

    sleep = advance


def next_seq(seq: int) -> int:
    """The command seq after ``seq``: 1..255, wrapping past 0 (0 means "none yet")."""
    return seq % 255 + 1


def is_newer(seq: int, than: int | None) -> bool:
    """Serial-number order on a u8: ``seq`` is newer if 1-127 steps ahead of ``than``."""
    return than is None or 1 <= (seq - than) % 256 <= 127


def byte_time(baud: float) -> float:
    """Seconds one byte takes on an 8N1 line (10 bit times)."""
    return 10.0 / baud


#: Wire bytes of the largest robot frame a reply may queue behind (a REPORT).
_REPORT_WIRE = wire_length(OVERHEAD + Report.LAYOUT.size)
_CMD_WIRE = wire_length(OVERHEAD + Cmd.LAYOUT.size)
_ACK_WIRE = wire_length(OVERHEAD + Ack.LAYOUT.size)
_HOST_HELLO_WIRE = wire_length(OVERHEAD + HostHello.LAYOUT.size)
_ROBOT_HELLO_WIRE = wire_length(OVERHEAD + RobotHello.LAYOUT.size + 6 * SensorSpec.LAYOUT.size)


def ack_timeout(baud: float, margin: float = 0.05) -> float:
    """The first retransmission timeout for a command.

    The CMD out, the ACK back, and one REPORT the ACK may wait behind, at 10
    bit times a byte, plus ``margin`` seconds for the robot to answer.
    """
    return (_CMD_WIRE + _ACK_WIRE + _REPORT_WIRE) * byte_time(baud) + margin


def hello_timeout(baud: float, margin: float = 0.05) -> float:
    """The first retransmission timeout for a HELLO: as :func:`ack_timeout`, with
    the HELLOs (the robot's with six rangers) in place of the CMD and its ACK."""
    return (_HOST_HELLO_WIRE + _ROBOT_HELLO_WIRE + _REPORT_WIRE) * byte_time(baud) + margin


@dataclass
class LinkStats:
    """Counters of one endpoint (JSON-ready via :meth:`as_dict`)."""

    frames_sent: int = 0
    frames_received: int = 0
    retransmissions: int = 0
    crc_errors: int = 0
    bad_frames: int = 0
    duplicates: int = 0
    stale: int = 0
    healed_acks: int = 0
    garbage_bytes: int = 0
    wrong_direction: int = 0
    conflicts: int = 0
    unsigned: int = 0
    bad_macs: int = 0
    replays: int = 0
    outages: int = 0
    outage_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """The counters as a JSON-ready dict, ``outage_s`` rounded to the microsecond."""
        out = asdict(self)
        out["outage_s"] = round(self.outage_s, 6)
        return out


# -- events a state machine hands to its owner ------------------------------------------


@dataclass(frozen=True)
class HelloReceived:
    """The peer's HELLO arrived (host side: the robot's description)."""

    hello: Message


@dataclass(frozen=True)
class CommandDone:
    """Host side: command ``seq`` is settled with ``status`` (``healed``: learnt
    from a REPORT because its ACK was lost)."""

    seq: int
    cmd: Cmd
    status: AckStatus
    healed: bool = False


@dataclass(frozen=True)
class CommandReceived:
    """Robot side: command ``seq`` was new and the handler settled it as ``status``."""

    seq: int
    cmd: Cmd
    status: AckStatus


@dataclass(frozen=True)
class ReportReceived:
    """Host side: a REPORT newer than any before it."""

    report: Report
    seq: int


@dataclass(frozen=True)
class PongReceived:
    """Host side: the answer to a PING."""

    token: int


Event = HelloReceived | CommandDone | CommandReceived | ReportReceived | PongReceived


#: Why a signed link refused a frame -> the counter of :class:`LinkStats` it goes to.
_REFUSED = {"unsigned": "unsigned", "mac": "bad_macs", "replay": "replays"}


class _Endpoint:
    """What both ends share: the decoder, the counters, the outbox, outage tracking."""

    #: The messages this end receives; a valid frame of any other type (one of its
    #: own, come back on an echoing line) is counted as bad and does not count as heard.
    INBOUND: tuple[type, ...] = ()

    def __init__(self, outage_after: float, signer: Signer | None = None) -> None:
        self.signer = signer
        self.stats = LinkStats()
        self.outage_after = outage_after
        self._decoder = FrameDecoder()
        self._rejected_bytes = 0
        self._out = bytearray()
        self._t0: float | None = None
        self._last_rx: float | None = None
        self.peer_seq: int | None = None  # header seq of the newest valid frame

    # outbox
    def data_to_send(self) -> bytes:
        """Take the bytes queued for the line (and clear the queue)."""
        data = bytes(self._out)
        self._out.clear()
        return data

    def _send(self, msg: Message, seq: int, ack: int) -> None:
        frame = encode(msg, seq, ack)
        self._out += wrap(self.signer.sign(frame) if self.signer is not None else frame)
        self.stats.frames_sent += 1

    # time
    def _touch(self, now: float) -> float:
        """Start the clock on the first call; return when it started."""
        if self._t0 is None:
            self._t0 = now
        return self._t0

    @property
    def silence_started(self) -> bool:
        """Whether the clock of :meth:`silence` has started (a first call set it)."""
        return self._t0 is not None

    def silence(self, now: float) -> float:
        """Seconds since the last valid frame (or since this endpoint first ran)."""
        t0 = self._touch(now)
        return now - (self._last_rx if self._last_rx is not None else t0)

    def _heard(self, now: float) -> None:
        gap = self.silence(now)
        if gap > self.outage_after:
            self.stats.outages += 1
            self.stats.outage_s += gap
        self._last_rx = now

    def stats_at(self, now: float) -> LinkStats:
        """The counters, counting a silence still going on at ``now`` as an outage."""
        out = replace(self.stats)
        gap = self.silence(now)
        if gap > self.outage_after:
            out.outages += 1
            out.outage_s += gap
        return out

    # input
    def poll(self, now: float) -> list[Event]:
        """Let timers fire at ``now``; returns the events that causes."""
        self._touch(now)
        return []

    def receive(self, data: bytes, now: float) -> list[Event]:
        """Take bytes from the line at time ``now``.

        Returns
        -------
        list
            Events, oldest first.  Bad frames are counted and dropped.

        Raises
        ------
        VersionError
            Host side: the robot's HELLO names another protocol version.
        """
        self._touch(now)
        events: list[Event] = []
        for raw in self._decoder.feed(data):
            try:
                frame = self.signer.verify(raw) if self.signer is not None else raw
                msg, seq, ack = decode(frame)
            except VersionError as exc:
                self._heard(now)
                self.stats.frames_received += 1
                events += self._on_version(exc)
                continue
            except FrameError as exc:
                if exc.reason == "crc":
                    self.stats.crc_errors += 1
                elif exc.reason in _REFUSED:
                    # a signed link: neither heard nor acted on
                    setattr(self.stats, _REFUSED[exc.reason], getattr(self.stats, _REFUSED[exc.reason]) + 1)
                else:
                    self.stats.bad_frames += 1
                self._rejected_bytes += len(raw) + 1  # its stuffed length
                continue
            if not isinstance(msg, self.INBOUND):
                # a frame of our own direction (an echoing line): not the peer, not heard
                self.stats.bad_frames += 1
                self.stats.wrong_direction += 1
                continue
            self._heard(now)
            self.stats.frames_received += 1
            events += self._handle(msg, seq, ack, now)
        self.stats.garbage_bytes = self._decoder.garbage_bytes + self._rejected_bytes
        return events

    def _on_version(self, exc: VersionError) -> list[Event]:
        raise NotImplementedError

    def _handle(self, msg: Message, seq: int, ack: int, now: float) -> list[Event]:
        raise NotImplementedError


class HostLink(_Endpoint):
    """The host's side: HELLO, then one command at a time until its ACK.

    Parameters
    ----------
    baud : float
        Line speed; the first retransmission timeout is :func:`ack_timeout`.
    margin : float
        Seconds added to the wire time for the robot to answer.
    backoff : float
        Each retransmission multiplies the timeout by this ...
    max_rto : float
        ... up to this many seconds (or the first timeout, if longer).
    keepalive : float or None
        Send a PING when nothing was sent for this long (feeds the robot's
        watchdog while no command is pending).
    outage_after : float
        Silence (s) that counts as an outage.
    signer : Signer, optional
        Sign every frame sent and accept only signed frames
        (:mod:`~dplusplus.link.signing`); the timeouts allow for the longer frames.
    """

    INBOUND = (RobotHello, Ack, Report, Pong)

    def __init__(
        self,
        baud: float = 9600,
        *,
        margin: float = 0.05,
        backoff: float = 2.0,
        max_rto: float = MAX_RTO,
        keepalive: float | None = None,
        outage_after: float = OUTAGE_AFTER,
        signer: Signer | None = None,
    ) -> None:
        super().__init__(outage_after, signer)
        # a signature lengthens each of the three frames a timeout counts
        signed = 3 * SIGNATURE_BYTES * byte_time(baud) if signer is not None else 0.0
        self.rto0 = ack_timeout(baud, margin) + signed
        self.hello_rto0 = hello_timeout(baud, margin) + signed
        self.backoff = backoff
        self.max_rto = max(max_rto, self.hello_rto0)
        self.keepalive = keepalive
        self.robot_hello: RobotHello | None = None
        self.latest_report: Report | None = None
        self.latest_report_at: float | None = None
        self.log: list[tuple[int, Cmd, AckStatus]] = []
        self._next = 1
        self._pending: tuple[int, Message] | None = None  # (seq, CMD) or (0, HELLO)
        self._deadline = 0.0
        self._rto = self.rto0
        self._last_tx: float | None = None
        self._report_seq: int | None = None
        self._ping_token = 0
        # Liveness: when the oldest request not yet answered went out (None: every
        # request answered), and when the robot last answered one.
        self._asked_at: float | None = None
        self.answered_at: float | None = None

    @property
    def ready(self) -> bool:
        """True once the robot's HELLO has been received."""
        return self.robot_hello is not None

    @property
    def pending(self) -> int | None:
        """The seq of the command awaiting its ACK (0 for a HELLO), or None."""
        return None if self._pending is None else self._pending[0]

    def _ack_byte(self) -> int:
        return self.peer_seq or 0

    def _asked(self, now: float) -> None:
        if self._asked_at is None:
            self._asked_at = now

    def _answered(self, now: float) -> None:
        self._asked_at = None
        self.answered_at = now

    def unanswered(self, now: float) -> float:
        """Seconds the oldest request of ours (a HELLO, a CMD, a PING) has waited
        unanswered at ``now`` (0 when every one was answered).

        This is the link's liveness: frames that arrive (REPORTs on a line that
        fails one way, our own frames on an echoing line) do not answer a request;
        only the robot's HELLO, an ACK of the pending command (or a REPORT naming
        it) and a PONG do.
        """
        return 0.0 if self._asked_at is None else max(0.0, now - self._asked_at)

    def _transmit(self, now: float) -> None:
        if self._pending is None:
            raise RuntimeError("nothing awaits transmission")
        seq, msg = self._pending
        self._send(msg, seq, self._ack_byte())
        self._last_tx = now
        self._asked(now)

    def _arm(self, now: float, msg: Message, seq: int) -> None:
        self._pending = (seq, msg)
        self._rto = self.hello_rto0 if seq == 0 else self.rto0
        self._deadline = now + self._rto
        self._transmit(now)

    def hello(self, now: float) -> None:
        """Open the session: send HELLO until the robot's HELLO answers."""
        self._touch(now)
        if self._pending is not None and self._pending[0] != 0:
            raise RuntimeError("HELLO while a command awaits its ACK")
        self.robot_hello = None
        self._arm(now, HostHello(), 0)

    def send_command(self, cmd: Cmd, now: float) -> int:
        """Send ``cmd``; it is resent by :meth:`poll` until settled.

        Returns
        -------
        int
            Its seq; a :class:`CommandDone` with it follows.
        """
        self._touch(now)
        if not self.ready:
            raise RuntimeError("send_command before the robot's HELLO")
        if self._pending is not None:
            raise RuntimeError(f"command {self._pending[0]} still awaits its ACK")
        seq = self._next
        self._arm(now, cmd, seq)
        return seq

    def ping(self, now: float) -> int:
        """Send one PING (not retransmitted); returns its token."""
        self._touch(now)
        self._ping_token = (self._ping_token + 1) & 0xFFFF
        self._send(Ping(self._ping_token), 0, self._ack_byte())
        self._last_tx = now
        self._asked(now)
        return self._ping_token

    def next_deadline(self) -> float | None:
        """When :meth:`poll` next has something to do (None: nothing timed)."""
        if self._pending is not None:
            return self._deadline  # retransmissions keep the robot's watchdog fed
        if self.keepalive is not None and self._last_tx is not None:
            return self._last_tx + self.keepalive
        return None

    def poll(self, now: float) -> list[Event]:
        """Retransmit a command whose timeout ran out; send a keep-alive PING."""
        self._touch(now)
        if self._pending is not None and now >= self._deadline:
            self.stats.retransmissions += 1
            self._rto = min(self._rto * self.backoff, self.max_rto)
            self._deadline = now + self._rto
            self._transmit(now)
        elif (
            self.keepalive is not None and self._last_tx is not None and now - self._last_tx >= self.keepalive
        ):
            self.ping(now)
        return []

    def _settle(self, status: AckStatus, healed: bool) -> list[Event]:
        if self._pending is None:
            raise RuntimeError("no command awaits its ACK")
        seq, cmd = self._pending
        if not isinstance(cmd, Cmd):  # seq 0 is the HELLO, which is never settled
            raise TypeError(f"pending message {seq} is a {type(cmd).__name__}, not a Cmd")
        self._pending = None
        self._next = next_seq(seq)
        self.log.append((seq, cmd, status))
        if healed:
            self.stats.healed_acks += 1
        return [CommandDone(seq, cmd, status, healed)]

    def _on_version(self, exc: VersionError) -> list[Event]:
        self._pending = None
        raise exc

    def _handle(self, msg: Message, seq: int, ack: int, now: float) -> list[Event]:
        if isinstance(msg, RobotHello):
            self.peer_seq = seq
            if self._pending is not None and self._pending[0] == 0:
                self._pending = None
                self.robot_hello = msg
                self._next = next_seq(ack)  # ack = the robot's last executed seq
                self._report_seq = seq
                self._answered(now)
                return [HelloReceived(msg)]
            self.stats.duplicates += 1
            return []
        if isinstance(msg, Ack):
            self.peer_seq = seq
            if self._pending is not None and self._pending[0] != 0 and msg.cmd_seq == self._pending[0]:
                self._answered(now)
                if msg.status == AckStatus.BUSY:
                    # Not consumed: the same seq goes again when the timer runs out.
                    self._deadline = now + self._rto
                    return []
                return self._settle(msg.status, healed=False)
            self.stats.duplicates += 1
            return []
        if isinstance(msg, Report):
            if not is_newer(seq, self._report_seq):
                if seq == self._report_seq:
                    self.stats.duplicates += 1
                else:
                    self.stats.stale += 1
                return []
            self.peer_seq = seq
            self._report_seq = seq
            self.latest_report = msg
            self.latest_report_at = now
            events: list[Event] = [ReportReceived(msg, seq)]
            if self._pending is not None and self._pending[0] != 0 and msg.last_cmd_seq == self._pending[0]:
                self._answered(now)
                events += self._settle(msg.last_status, healed=True)
            elif self.log and self.log[-1][0] == msg.last_cmd_seq and self.log[-1][2] != msg.last_status:
                # the robot amended the command it accepted (a FORWARD its body could not do)
                self.log[-1] = (msg.last_cmd_seq, self.log[-1][1], msg.last_status)
            return events
        if isinstance(msg, Pong):
            if (self._ping_token - msg.token) % 0x10000 < 0x8000:
                self._answered(now)  # a PONG of a PING we sent lately
            return [PongReceived(msg.token)]
        self.stats.bad_frames += 1  # a host-to-robot message coming back
        return []


CommandHandler = Callable[[Cmd, int], AckStatus]


class RobotLink(_Endpoint):
    """The robot's side: answer HELLO and PING, execute each command seq once.

    Parameters
    ----------
    hello : RobotHello
        What the robot says about itself.
    on_command : callable
        ``on_command(cmd, seq) -> AckStatus``, called once per new seq.
        Returning ``BUSY`` leaves the seq unconsumed (the host resends it).
    outage_after : float
        Silence (s) that counts as an outage.
    signer : Signer, optional
        As for :class:`HostLink`.
    """

    INBOUND = (HostHello, Cmd, Ping)

    def __init__(
        self,
        hello: RobotHello,
        on_command: CommandHandler,
        *,
        outage_after: float = OUTAGE_AFTER,
        signer: Signer | None = None,
    ) -> None:
        super().__init__(outage_after, signer)
        self.hello = hello
        self.on_command = on_command
        self.last_seq = 0
        self.last_status = AckStatus.OK
        self.last_cmd: Cmd | None = None  # what command last_seq was: a duplicate is the same
        self._tx = 0

    def _send_robot(self, msg: Message) -> None:
        self._tx = (self._tx + 1) & 0xFF
        self._send(msg, self._tx, self.last_seq)

    def send_report(self, report: Report) -> None:
        """Queue a REPORT; its last-command fields are set from the link's state."""
        self._send_robot(replace(report, last_cmd_seq=self.last_seq, last_status=self.last_status))

    def amend(self, seq: int, status: AckStatus) -> None:
        """Command ``seq``, consumed as ok, did not go as accepted (a FORWARD the body
        could not complete): later REPORTs, and the re-ACK of a duplicate, say ``status``.

        Only the last command consumed can be amended; any other ``seq`` is ignored.
        """
        if seq == self.last_seq and seq != 0:
            self.last_status = AckStatus(status)

    def _on_version(self, exc: VersionError) -> list[Event]:
        self._send_robot(self.hello)  # let the host see our version and refuse
        return []

    def _handle(self, msg: Message, seq: int, ack: int, now: float) -> list[Event]:
        if isinstance(msg, HostHello):
            self._send_robot(self.hello)
            return [HelloReceived(msg)]
        if isinstance(msg, Cmd):
            if seq == self.last_seq and seq != 0:
                if msg != self.last_cmd:
                    # the seq was consumed by another command (a forged or corrupted frame
                    # with a good CRC): say so rather than acknowledge this one done
                    self.stats.conflicts += 1
                    self._send_robot(Ack(seq, AckStatus.CONFLICT))
                    return []
                self.stats.duplicates += 1
                self._send_robot(Ack(seq, self.last_status))
                return []
            if seq != next_seq(self.last_seq):
                self.stats.stale += 1  # an old copy overtaken by newer commands
                return []
            status = AckStatus(self.on_command(msg, seq))
            if status != AckStatus.BUSY:
                self.last_seq, self.last_status, self.last_cmd = seq, status, msg
            self._send_robot(Ack(seq, status))
            return [CommandReceived(seq, msg, status)]
        if isinstance(msg, Ping):
            self._send_robot(Pong(msg.token))
            return []
        self.stats.bad_frames += 1  # a robot-to-host message coming back
        return []


__all__ = [
    "MAX_RTO",
    "OUTAGE_AFTER",
    "CommandDone",
    "CommandReceived",
    "Event",
    "FakeClock",
    "HelloReceived",
    "HostLink",
    "LinkStats",
    "PongReceived",
    "ReportReceived",
    "RobotLink",
    "ack_timeout",
    "byte_time",
    "hello_timeout",
    "is_newer",
    "next_seq",
]
