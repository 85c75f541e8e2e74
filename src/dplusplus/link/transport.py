"""Ports, pseudo-terminals, a baud-rate throttle and a real-time driver.

:func:`open_port` opens anything pyserial's ``serial_for_url`` opens (a device
such as ``/dev/ttyUSB0`` or ``/dev/pts/N``, ``socket://HOST:PORT``,
``loop://``, ``rfc2217://``) and turns a missing or busy port into a one-line
:class:`~dplusplus.errors.InputError`.  :class:`Pty` makes a raw pseudo-terminal
pair, :class:`ByteThrottle` makes a simulated endpoint take 10 bit times per
byte, and :class:`Driver` runs a sans-I/O endpoint over any of these in real
time.
"""

from __future__ import annotations

import contextlib
import errno
import os
import select
import socket
import time
import tty
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol, Self

import serial

from ..errors import InputError, parse_int, quote

if TYPE_CHECKING:
    from .arq import Event
    from .faults import FaultLayer

DEFAULT_BAUD = 9600
#: The fastest line speed accepted, in baud (the fastest USB serial adapters run at
#: 12 Mbaud).  Beyond a C int, the operating system's call to set it would overflow.
MAX_BAUD = 12_000_000

_REASONS = {
    errno.ENOENT: "no such device",
    errno.ENXIO: "no such device",
    errno.ENODEV: "no such device",
    errno.EBUSY: "busy (another program has it open)",
    errno.EAGAIN: "busy (another program has it open)",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.ECONNREFUSED: "connection refused (is the robot listening?)",
}


def _reason(exc: BaseException) -> str:
    code = exc.args[0] if exc.args and isinstance(exc.args[0], int) else getattr(exc, "errno", None)
    if code in _REASONS:
        return _REASONS[code]
    text = " ".join(str(exc).split())
    for code, reason in _REASONS.items():
        if f"[Errno {code}]" in text:
            return reason
    return text or type(exc).__name__


def check_baud(baud: object) -> int:
    """``baud`` if it is a line speed (a whole number from 1 to :data:`MAX_BAUD`), else
    :class:`InputError`."""
    if not isinstance(baud, int) or isinstance(baud, bool) or not 1 <= baud <= MAX_BAUD:
        raise InputError(f"baud must be a whole number from 1 to {MAX_BAUD:,}, not {quote(baud)}")
    return baud


#: The URL schemes that name a network endpoint as HOST:PORT (pyserial's URL handlers).
NETWORK_SCHEMES = ("socket", "rfc2217")


def check_port_url(url: object) -> str:
    """``url`` if it can name a port, else :class:`InputError` (one line).

    A network URL (``socket://HOST:PORT``, ``rfc2217://HOST:PORT``) must name a host and
    a port from 1 to 65535 in plain digits: pyserial's own parsing of a bad one ends in
    messages that do not say what is wrong (its option syntax, a comparison with None).
    """
    if not isinstance(url, str):
        raise TypeError(f"port must be a string (a device path or a URL), got {quote(url)}")
    if not url:
        raise InputError("port must not be empty (a device path such as /dev/ttyUSB0, or a URL)")
    scheme, sep, rest = url.partition("://")
    if not sep or scheme.lower() not in NETWORK_SCHEMES:
        return url
    netloc = rest.partition("?")[0].partition("/")[0]
    host, colon, port = netloc.rpartition(":")
    if host.startswith("[") and host.endswith("]"):  # an IPv6 address
        host = host[1:-1]
    number = parse_int(port) if colon else None
    if not colon or not host:
        raise InputError(f"port {quote(url)}: expected {scheme}://HOST:PORT")
    if number is None or not 1 <= number <= 65535 or port.startswith(("+", "-")):
        raise InputError(f"port {quote(url)}: the port must be a number from 1 to 65535, got {quote(port)}")
    return url


def open_port(url: str, baud: int = DEFAULT_BAUD, *, timeout: float = 0.0) -> serial.Serial:
    """Open a serial port (or anything ``serial_for_url`` opens), exclusively.

    Parameters
    ----------
    url : str
        ``/dev/ttyUSB0``, ``/dev/pts/3``, ``socket://127.0.0.1:5000``, ``loop://``...
    baud : int
        Line speed in baud (default 9,600).
    timeout : float
        Read timeout in seconds (0: non-blocking).

    Returns
    -------
    serial.Serial
        The open port (pyserial's declared type; a URL handler's own ``Serial`` class).

    Raises
    ------
    InputError
        One line: the port does not exist, is busy, refuses, its URL is malformed
        (:func:`check_port_url`), or ``baud`` is bad.
    """
    check_port_url(url)
    check_baud(baud)
    try:
        return serial.serial_for_url(url, baudrate=baud, timeout=timeout, write_timeout=5.0, exclusive=True)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise InputError(f"cannot open port {url}: {_reason(exc)}") from None


class Stream(Protocol):
    """What :class:`Driver` needs of a byte stream."""

    def read(self, timeout: float) -> bytes:
        """The bytes that arrive within ``timeout`` seconds (empty when none did)."""

    def write(self, data: bytes) -> None:
        """Send ``data`` to the other end."""


class Endpoint(Protocol):
    """What :class:`Driver` needs of a sans-I/O endpoint (``next_deadline()`` is optional)."""

    def data_to_send(self) -> bytes:
        """The bytes the endpoint has queued for the wire, taken out of its queue."""

    def receive(self, data: bytes, now: float) -> list[Event]:
        """Feed bytes read from the wire at time ``now``; the events they complete."""

    def poll(self, now: float) -> list[Event]:
        """Let time ``now`` pass (timeouts, retransmissions); the events that fall due."""


class SerialStream:
    """A pyserial port as a :class:`Stream`."""

    def __init__(self, port: serial.Serial) -> None:
        self.port = port

    def read(self, timeout: float) -> bytes:
        """Wait up to ``timeout`` seconds for a first byte, then take whatever else is waiting.

        Returns
        -------
        bytes
            Empty when nothing came within ``timeout`` (rounded to the millisecond).
        """
        timeout = round(max(0.0, timeout), 3)
        if self.port.timeout != timeout:  # pyserial reconfigures the port on each set
            self.port.timeout = timeout
        first = self.port.read(1)
        if not first:
            return b""
        waiting = self.port.in_waiting
        return first + (self.port.read(waiting) if waiting else b"")

    def write(self, data: bytes) -> None:
        """Write ``data`` to the port and wait until it has gone out."""
        self.port.write(data)
        self.port.flush()


class FdStream:
    """A file descriptor (a pty master) as a :class:`Stream`."""

    def __init__(self, fd: int) -> None:
        self.fd = fd

    def read(self, timeout: float) -> bytes:
        """Up to 4096 bytes that arrive within ``timeout`` seconds.

        Returns
        -------
        bytes
            Empty when nothing came, or when the other side of the pty is closed (EIO).
        """
        ready, _, _ = select.select([self.fd], [], [], max(0.0, timeout))
        if not ready:
            return b""
        try:
            return os.read(self.fd, 4096)
        except OSError as exc:
            if exc.errno != errno.EIO:
                raise
            return self._hung_up(timeout)

    def _hung_up(self, timeout: float) -> bytes:
        """EIO: the other side of the pty is closed; nothing to read."""
        return b""

    def write(self, data: bytes) -> None:
        """Write ``data``; bytes that cannot go out within a second are lost, as on a radio
        link whose other end does not listen."""
        view = memoryview(data)
        while view:
            _, ready, _ = select.select([], [self.fd], [], 1.0)
            if not ready:
                return
            try:
                view = view[os.write(self.fd, view) :]
            except OSError:
                return


class SocketStream:
    """A connected socket as a :class:`Stream`; ``closed`` turns True once the peer has gone."""

    closed = False
    #: recv errors that mean the peer has gone (read then returns b"")
    gone_errors: tuple[type[OSError], ...] = (ConnectionResetError, BrokenPipeError)

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock

    def read(self, timeout: float) -> bytes:
        """Up to 4096 bytes that arrive within ``timeout`` seconds.

        Returns
        -------
        bytes
            Empty when nothing came; empty with :attr:`closed` set when the peer closed or
            reset the connection.
        """
        ready, _, _ = select.select([self.sock], [], [], max(0.0, timeout))
        if not ready:
            return b""
        try:
            data = self.sock.recv(4096)
        except self.gone_errors:
            data = b""
        if not data:  # readable but empty: the peer closed
            self.closed = True
        return data

    def write(self, data: bytes) -> None:
        """Send all of ``data`` on the socket."""
        self.sock.sendall(data)


class Pty:
    """A raw pseudo-terminal pair: the simulated end uses :attr:`master_fd`, the
    other program opens :attr:`path` as if it were a serial device.

    The slave end is held open too, so that reads on the master do not fail
    while no program has the device open.
    """

    def __init__(self) -> None:
        self.master_fd, self.slave_fd = os.openpty()
        tty.setraw(self.slave_fd)  # no echo, no line editing, no CR/LF mangling
        self.path = os.ttyname(self.slave_fd)

    def stream(self) -> FdStream:
        """The master end as a :class:`Stream`."""
        return FdStream(self.master_fd)

    def close(self) -> None:
        """Close both ends of the pty, ignoring an end already closed."""
        for fd in (self.master_fd, self.slave_fd):
            with contextlib.suppress(OSError):
                os.close(fd)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class ByteThrottle:
    """Hands bytes to a stream no faster than the baud rate allows.

    A byte takes 10 bit times (8N1).  Bytes are released in small chunks, each
    when the line would have finished sending it, so the far end sees them
    trickle in as from a real UART.

    Parameters
    ----------
    baud : float
        Line speed.
    clock, sleep : callables
        ``time.monotonic`` and ``time.sleep`` unless a test injects others.
    chunk : int
        Bytes released together.
    """

    def __init__(
        self,
        baud: float = DEFAULT_BAUD,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        chunk: int = 4,
    ) -> None:
        self.byte_s = 10.0 / baud
        self.clock, self.sleep, self.chunk = clock, sleep, max(1, chunk)
        self._free = float("-inf")

    def write(self, write: Callable[[bytes], None], data: bytes) -> None:
        """Pass ``data`` to ``write`` in chunks, each at its due time."""
        for i in range(0, len(data), self.chunk):
            piece = data[i : i + self.chunk]
            now = self.clock()
            done = max(now, self._free) + len(piece) * self.byte_s
            if done > now:
                self.sleep(done - now)
            write(piece)
            self._free = done


class Driver:
    """Runs one sans-I/O endpoint (:class:`~dplusplus.link.arq.HostLink` or
    :class:`~dplusplus.link.arq.RobotLink`) over a :class:`Stream` in real time.

    Parameters
    ----------
    endpoint
        The state machine.
    stream : Stream
        The byte stream.
    throttle : ByteThrottle, optional
        Pace writes at the baud rate (for a simulated endpoint on a pty or socket).
    clock : callable
        ``time.monotonic`` unless a test injects another.
    fault_out, fault_in : FaultLayer, optional
        Damage what this side sends / receives.
    """

    def __init__(
        self,
        endpoint: Endpoint,
        stream: Stream,
        *,
        throttle: ByteThrottle | None = None,
        clock: Callable[[], float] = time.monotonic,
        fault_out: FaultLayer | None = None,
        fault_in: FaultLayer | None = None,
    ) -> None:
        self.endpoint, self.stream, self.throttle, self.clock = endpoint, stream, throttle, clock
        self.fault_out, self.fault_in = fault_out, fault_in

    def flush(self) -> None:
        """Write what the endpoint has queued (and delayed bytes whose time has come)."""
        data = self.endpoint.data_to_send()
        if self.fault_out is not None:
            now = self.clock()
            self.fault_out.push(data, now)
            data = self.fault_out.pull(now)
        if not data:
            return
        if self.throttle is not None:
            self.throttle.write(self.stream.write, data)
        else:
            self.stream.write(data)

    def step(self, timeout: float = 0.01) -> list[Event]:
        """Read for up to ``timeout`` s, feed the endpoint, let its timers fire, write.

        Returns
        -------
        list
            The endpoint's events.
        """
        now = self.clock()
        for due in (
            getattr(self.endpoint, "next_deadline", lambda: None)(),
            self.fault_in.next_due() if self.fault_in is not None else None,
            self.fault_out.next_due() if self.fault_out is not None else None,
        ):
            if due is not None:
                timeout = min(timeout, max(0.0, due - now))
        data = self.stream.read(timeout)
        now = self.clock()
        if self.fault_in is not None:
            self.fault_in.push(data, now)
            data = self.fault_in.pull(now)
        events = self.endpoint.receive(data, now) if data else []
        events += self.endpoint.poll(self.clock())
        self.flush()
        return events

    def run_until(self, done: Callable[[list[Event]], bool], timeout: float) -> list[Event]:
        """Step until ``done(events_so_far)`` or ``timeout`` s; returns all events.

        Raises
        ------
        TimeoutError
            If ``done`` never held.
        """
        end = self.clock() + timeout
        events: list[Event] = []
        self.flush()
        while True:
            events += self.step(min(0.01, max(0.0, end - self.clock())))
            if done(events):
                return events
            if self.clock() >= end:
                raise TimeoutError(f"link: nothing settled within {timeout:g} s")
