"""Transports: a real pty pair and a loopback socket at 9,600 baud, port errors,
the byte-time throttle."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from dplusplus.errors import InputError
from dplusplus.link.arq import CommandDone, CommandReceived, FakeClock, HelloReceived, HostLink, RobotLink
from dplusplus.link.faults import FaultLayer
from dplusplus.link.messages import AckStatus, Cmd, Op, Report, RobotHello, SensorSpec
from dplusplus.link.transport import (
    ByteThrottle,
    Driver,
    FdStream,
    Pty,
    SerialStream,
    SocketStream,
    open_port,
)
from helpers import wait_until

HELLO = RobotHello(
    300, [SensorSpec(a, 200, 1500) for a in (0, 45, -45)] + [SensorSpec(a, 40, 300) for a in (0, 90, -90)]
)
COMMANDS = [Cmd(Op.FORWARD, 1), Cmd(Op.LEFT, 1), Cmd(Op.FORWARD, 2), Cmd(Op.RIGHT, 1), Cmd(Op.STOP, 0)]
BAUD = 9600


class EchoRobot(threading.Thread):
    """A tiny robot: executes every command at once and reports after each one."""

    def __init__(self, stream, fault_out=None, fault_in=None):
        super().__init__(daemon=True)
        self.log: list = []
        self.link = RobotLink(HELLO, self._on_command)
        self.driver = Driver(
            self.link, stream, throttle=ByteThrottle(BAUD), fault_out=fault_out, fault_in=fault_in
        )
        self.stop = threading.Event()
        self.error: BaseException | None = None

    def _on_command(self, cmd, seq):
        self.log.append((seq, cmd))
        return AckStatus.OK

    def run(self):
        try:
            while not self.stop.is_set():
                for e in self.driver.step(0.02):
                    if isinstance(e, CommandReceived):
                        self.link.send_report(Report(x=len(self.log)))
                self.driver.flush()
        except BaseException as exc:  # noqa: BLE001 (surfaced by the test)
            self.error = exc


def _drive(host_stream, robot: EchoRobot, timeout: float = 30.0):
    host = HostLink(BAUD)
    driver = Driver(host, host_stream)
    t0 = time.monotonic()
    host.hello(t0)
    driver.run_until(lambda ev: any(isinstance(e, HelloReceived) for e in ev), timeout)
    hello_s = time.monotonic() - t0
    done = []
    for cmd in COMMANDS:
        host.send_command(cmd, time.monotonic())
        ev = driver.run_until(lambda ev: any(isinstance(e, CommandDone) for e in ev), timeout)
        done += [e for e in ev if isinstance(e, CommandDone)]
    return host, done, hello_s


def _check(host, done, robot, hello_s):
    assert robot.error is None
    assert [d.cmd for d in done] == COMMANDS and all(d.status == AckStatus.OK for d in done)
    assert [(s, c) for s, c, _ in host.log] == robot.log
    assert host.robot_hello == HELLO
    # The robot's HELLO is 54 bytes on the wire: at 10 bit times a byte it cannot
    # arrive in under 50 ms (a property of the line, measured loosely).
    assert hello_s >= 0.045


def test_end_to_end_over_a_pty_pair_at_9600_baud():
    with Pty() as pty:
        robot = EchoRobot(pty.stream())
        robot.start()
        port = open_port(pty.path, BAUD)
        try:
            host, done, hello_s = _drive(SerialStream(port), robot)
        finally:
            robot.stop.set()
            robot.join(5)
            port.close()
        _check(host, done, robot, hello_s)
        assert not robot.is_alive()


def test_end_to_end_over_a_loopback_socket_with_faults():
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    holder: dict = {}

    def serve():
        conn, _ = server.accept()
        holder["conn"] = conn
        robot = EchoRobot(
            SocketStream(conn),
            fault_out=FaultLayer("drop=0.01,flip=0.005", 1, start=time.monotonic()),
            fault_in=FaultLayer("drop=0.01,dup=0.1", 2, start=time.monotonic()),
        )
        holder["robot"] = robot
        robot.run()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    port = open_port(f"socket://127.0.0.1:{server.getsockname()[1]}", BAUD)
    try:
        wait_until(lambda: "robot" in holder, 10, "the echo robot to take the connection")
        host, done, hello_s = _drive(SerialStream(port), holder["robot"])
    finally:
        if "robot" in holder:
            holder["robot"].stop.set()
        thread.join(5)
        port.close()
        holder.get("conn") and holder["conn"].close()
        server.close()
    _check(host, done, holder["robot"], hello_s)
    assert not thread.is_alive()


def test_loop_url_echoes():
    port = open_port("loop://", BAUD, timeout=0.1)
    stream = SerialStream(port)
    stream.write(b"\x00abc\x00")
    assert stream.read(0.1) == b"\x00abc\x00"
    port.close()


def test_missing_busy_and_refused_ports_are_one_line_input_errors():
    with pytest.raises(InputError, match="no such device") as info:
        open_port("/dev/no-such-robot-port")
    assert "\n" not in str(info.value)
    with Pty() as pty:
        first = open_port(pty.path)
        try:
            with pytest.raises(InputError, match="busy"):
                open_port(pty.path)
        finally:
            first.close()
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    free = probe.getsockname()[1]
    probe.close()  # nothing listens there now
    with pytest.raises(InputError, match="refused"):
        open_port(f"socket://127.0.0.1:{free}")
    with pytest.raises(InputError, match="cannot open port"):
        open_port("nosuchscheme://x")
    for baud in (0, -9600, 9600.5):
        with pytest.raises(InputError, match="baud"):
            open_port("loop://", baud)


def test_throttle_spaces_bytes_at_ten_bit_times():
    clock = FakeClock()
    writes = []
    throttle = ByteThrottle(BAUD, clock=clock, sleep=clock.advance, chunk=4)
    throttle.write(lambda b: writes.append((clock(), b)), bytes(range(20)))
    assert b"".join(b for _, b in writes) == bytes(range(20))
    assert clock() == pytest.approx(20 * 10 / BAUD)
    assert [t for t, _ in writes] == pytest.approx([4 * k * 10 / BAUD for k in range(1, 6)])
    throttle.write(lambda b: None, b"x")  # the line was idle: no catching up
    assert clock() == pytest.approx(21 * 10 / BAUD)


def test_pty_is_raw():
    with Pty() as pty:
        port = open_port(pty.path)
        try:
            data = bytes(range(256))
            FdStream(pty.master_fd).write(data)
            got = b""
            deadline = time.monotonic() + 5
            while len(got) < 256 and time.monotonic() < deadline:
                got += SerialStream(port).read(0.1)
            assert got == data  # no echo, no CR/LF or control mangling
        finally:
            port.close()
