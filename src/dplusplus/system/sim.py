"""``dpp robot-sim``: a simulated robot at the end of a serial line or a socket.

The :class:`~dplusplus.robot.firmware.Firmware` drives a
:class:`~dplusplus.robot.grid_body.GridBody` on the true map.  Its bytes go
out no faster than the baud rate allows (10 bit times a byte) and, with
``--faults``, through a seeded :class:`~dplusplus.link.faults.FaultLayer` in
each direction.  The faults' clock (``outage=D@T``) starts with the first
byte the host sends.

It serves one host at a time: on a pseudo-terminal (its device path is the
first line on stdout) or on a TCP socket (``socket://HOST:PORT`` is the first
line).  It ends when the host has sent STOP and closed the line, or when it
is killed (SIGTERM or SIGINT); it then prints one JSON line: the commands it
executed, its collisions, its pose and state, its watchdog stops and its
link counters.
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import sys
import time
from collections.abc import Callable
from types import FrameType
from typing import TYPE_CHECKING, Any, Protocol, TextIO

from ..errors import InputError, parse_int, quote
from ..interrupts import raise_unanswered
from ..link.faults import FaultLayer, FaultSpec
from ..link.messages import Heading
from ..link.signing import Signer
from ..link.transport import ByteThrottle, Driver, FdStream, Pty, SocketStream, check_baud
from ..planners.warmup import warm_up
from ..robot.firmware import Firmware
from ..robot.grid_body import GridBody
from ..world.grid import Grid
from ..world.motion import check_heading

if TYPE_CHECKING:
    from ..physics import PhysicsBody
    from ..sensing.noise import RangerNoise


class _Line(Protocol):
    """One host's byte stream; ``closed`` once the host has gone."""

    closed: bool

    def read(self, timeout: float) -> bytes: ...

    def write(self, data: bytes) -> None: ...


class _PtyLine(FdStream):
    """The master end of a pty.  Once the host has sent something, the slave
    end this process holds is closed, so that the host closing it reads as EIO."""

    def __init__(self, pty: Pty) -> None:
        super().__init__(pty.master_fd)
        self.pty = pty
        self.heard = False
        self.closed = False

    def _hung_up(self, timeout: float) -> bytes:
        if self.heard:
            self.closed = True
        time.sleep(max(0.0, min(timeout, 0.05)))  # no host on the line (yet)
        return b""

    def read(self, timeout: float) -> bytes:
        data = super().read(timeout)
        if data and not self.heard:
            self.heard = True
            os.close(self.pty.slave_fd)
            self.pty.slave_fd = -1
        return data


class _SocketLine(SocketStream):
    """A host's socket; any recv error means it has gone, and what cannot be sent is lost."""

    gone_errors = (OSError,)

    def write(self, data: bytes) -> None:
        try:
            super().write(data)
        except OSError:
            self.closed = True


def parse_listen(text: str) -> tuple[str, int]:
    """``HOST:PORT`` or ``PORT`` (loopback) -> (host, port)."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = "127.0.0.1", text
    number = parse_int(port)
    if number is None:
        raise InputError(f"--listen: expected HOST:PORT, got {quote(text)}")
    if not 0 <= number <= 65535:
        raise InputError(f"--listen: port {number} is not in 0-65535")
    return host or "127.0.0.1", number


class RobotSim:
    """The simulated robot process (one instance per ``dpp robot-sim``).

    Parameters
    ----------
    grid : Grid
        The true map.
    start : (x, y)
        Its start cell.
    heading : str
        ``N``, ``E``, ``S`` or ``W``.
    baud : int
        Line speed.
    faults : FaultSpec
        Faults in both directions.
    seed : int
        Seeds the faults.
    turn_s, forward_s : float
        Motion durations.
    watchdog : float
        Seconds of silence after which the robot stops.
    body : {"grid", "physics"}
        The robot's body: :class:`~dplusplus.robot.grid_body.GridBody`, or the
        MuJoCo :class:`~dplusplus.physics.PhysicsBody` (the ``physics`` extra)
        following the wall clock.
    ranger_noise : RangerNoise, optional
        The rangers' noise profile (:mod:`dplusplus.sensing.noise`; default none), seeded
        by ``seed``.
    signer : Signer, optional
        Sign the link (:mod:`~dplusplus.link.signing`): unsigned frames are refused.
    """

    def __init__(
        self,
        grid: Grid,
        start: tuple[int, int],
        heading: str,
        *,
        baud: int = 9600,
        faults: FaultSpec | None = None,
        seed: int = 0,
        turn_s: float = 0.5,
        forward_s: float = 0.6,
        watchdog: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        body: str = "grid",
        ranger_noise: RangerNoise | None = None,
        signer: Signer | None = None,
    ) -> None:
        check_heading(heading)
        if not (watchdog > 0):
            raise InputError(f"watchdog must be > 0 s, got {watchdog!r}")
        check_baud(baud)
        self.body: GridBody | PhysicsBody
        if body == "physics":
            from ..physics import PhysicsBody
            from ..sensing.noise import NONE

            self.body = PhysicsBody(
                grid,
                start[0],
                start[1],
                Heading[heading],
                seed=seed,
                turn_s=turn_s,
                forward_s=forward_s,
                lockstep=True,
                ranger_noise=ranger_noise or NONE,
            )
        elif body == "grid":
            self.body = GridBody(
                grid,
                start[0],
                start[1],
                Heading[heading],
                turn_s=turn_s,
                forward_s=forward_s,
                ranger_noise=ranger_noise,
                seed=seed,
            )
        else:
            raise InputError(f"body must be grid or physics, got {body!r}")
        self.firmware = Firmware(
            self.body, start[0], start[1], Heading[heading], watchdog=watchdog, signer=signer
        )
        self.baud, self.clock = baud, clock
        self._lay_faults(faults or FaultSpec(), seed)

    def _lay_faults(self, faults: FaultSpec, seed: int) -> None:
        """The fault layers on the robot's input and output (and the echo's start)."""
        # What the host sends arrives at the baud rate too (its own port may not pace it).
        self.fault_in = FaultLayer(faults, f"{seed}:in", start=self.clock(), baud=self.baud)
        out = faults.one_way()  # cut, flood and echo act on the robot's input only
        self.fault_out = FaultLayer(out, f"{seed}:out", start=self.clock()) if not out.clean else None
        self.echo = faults.echo
        self._heard = False

    def serve(self, line: _Line, until: Callable[[], bool] = lambda: False) -> None:
        """Run the robot on ``line`` until the host closes it or ``until()``."""
        drv = Driver(
            self.firmware,
            line,
            throttle=ByteThrottle(self.baud, clock=self.clock),
            clock=self.clock,
            fault_out=self.fault_out,
            fault_in=self.fault_in,
        )
        while not line.closed and not until():
            if not self._heard:  # silent until the host speaks: nothing piles up unread
                data = line.read(0.05)
                if data:
                    self._start_faults()
                    self._feed(drv, data)
                continue
            if self._echoing():
                # the line loops back at the robot's end: the host hears itself, the
                # robot neither hears nor is heard (its watchdog runs on)
                data = line.read(0.02)
                if data:
                    line.write(data)
                self.idle()
                continue
            drv.step(0.02)

    def _echoing(self) -> bool:
        return self.echo is not None and self.clock() - self.fault_in.start >= self.echo

    def idle(self) -> None:
        """Let the robot's time pass with no line: its motions finish, its watchdog
        stops it; what it would send is lost."""
        self.firmware.poll(self.clock())
        self.firmware.data_to_send()

    def _start_faults(self) -> None:
        self._heard = True
        now = self.clock()
        for layer in (self.fault_in, self.fault_out):
            if layer is not None:
                layer.start = now

    def _feed(self, drv: Driver, data: bytes) -> None:
        now = self.clock()
        if self.fault_in is not None:
            self.fault_in.push(data, now)
            data = self.fault_in.pull(now)
        if data:
            self.firmware.receive(data, now)
        drv.flush()

    def summary(self) -> dict[str, Any]:
        """The run's summary, the JSON line ``dpp robot-sim`` prints at its end.

        Returns
        -------
        dict
            The commands' log with their statuses, collisions, the true pose and the firmware's
            estimate, its state, watchdog stops, whether a STOP came, the link's counters, and
            a physics body's report.
        """
        fw, body = self.firmware, self.body
        return {
            "log": [[seq, cmd.op.name, cmd.count, status.name.lower()] for seq, cmd, status in fw.log],
            "collisions": body.collisions,
            "pose": {"cell": [body.x, body.y], "heading": body.heading.name},
            "estimate": {"cell": [fw.x, fw.y], "heading": fw.heading.name},
            "state": fw.state.name.lower(),
            "watchdog_stops": fw.watchdog_stops,
            "stop_received": fw.stop_received,
            "link": fw.link.stats_at(self.clock()).as_dict(),
            **({"physics": body.report()} if not isinstance(body, GridBody) else {}),
        }


class _Killed(Exception):
    pass


def _on_signal(signum: int, frame: FrameType | None) -> None:
    raise _Killed


def run(
    sim: RobotSim,
    *,
    pty: bool,
    listen: tuple[str, int] | None,
    out: TextIO = sys.stdout,
    finish: Callable[[], None] | None = None,
) -> int:
    """Serve hosts until one sends STOP and closes, or a signal; print the summary.

    The first stdout line is the device path (``pty``) or ``socket://HOST:PORT``.
    ``finish`` (writing the run's files) runs after the summary with SIGTERM and
    SIGINT ignored, so that a signal meanwhile cannot leave a file half written.
    """
    # Ready means ready: the rangers' kernel is loaded before the first line, so a
    # host that connects at once is answered within its link timeout.
    warm_up(sensors=["ir"])
    raise_unanswered()  # a stop while the kernel loaded, lost in its ctypes callback
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    server: socket.socket | None = None
    pair: Pty | None = None
    try:
        if pty:
            pair = Pty()
            print(pair.path, file=out, flush=True)
        else:
            assert listen is not None
            try:
                server = socket.create_server(listen)
            except OSError as exc:
                raise InputError(f"--listen {listen[0]}:{listen[1]}: {exc.strerror or exc}") from None
            host, port = server.getsockname()[:2]
            print(f"socket://{host}:{port}", file=out, flush=True)
        while True:
            if pair is not None:
                line: _Line = _PtyLine(pair)
            else:
                assert server is not None
                # the robot lives on while no host is connected: its watchdog still stops it
                while not select.select([server], [], [], 0.02)[0]:
                    sim.idle()
                conn, _ = server.accept()
                conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                line = _SocketLine(conn)
            sim.serve(line)
            if isinstance(line, _SocketLine):
                line.sock.close()
            if sim.firmware.stop_received:
                break
            if pair is not None:  # the host went without STOP: wait for the next one
                pair.slave_fd = os.open(pair.path, os.O_RDWR | os.O_NOCTTY)
    except _Killed:
        pass
    finally:
        for s in old:  # from here on a signal is ignored: the summary and files get written
            signal.signal(s, signal.SIG_IGN)
        if server is not None:
            server.close()
        if pair is not None:
            pair.close()
    try:
        print(json.dumps(sim.summary()), file=out, flush=True)
        if finish is not None:
            finish()
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    return 0
