"""The host gives up on a dead line, and the robot stops without a host.

Liveness is "a request of the host's was answered within ``--link-timeout``": a
line that fails one way (the robot's REPORTs still arrive, it hears nothing), a
line that echoes the host's own frames, and a flood of garbage on the robot's
input all end ``link_lost`` (exit 6) within the link timeout plus one
retransmission interval; over TCP the simulated robot's watchdog runs while it
waits for its next host; and a command that reuses a consumed seq with other
content is not acknowledged as a duplicate.
"""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import time

import pytest

from dplusplus.link import AckStatus, Cmd, FakeClock, Heading, HostLink, Op, RobotState
from dplusplus.link.arq import MAX_RTO, CommandDone, RobotLink
from dplusplus.link.faults import FaultLayer, FaultSpec
from dplusplus.link.framing import FrameDecoder, wrap
from dplusplus.link.messages import Ack, RobotHello, decode, encode
from dplusplus.planners.base import Status
from dplusplus.planners.registry import make_planner
from dplusplus.robot.firmware import Firmware
from dplusplus.robot.grid_body import GridBody
from dplusplus.system.host import KEEPALIVE_S, Host
from dplusplus.world.io import data_path, load_map
from helpers import (
    FirmwareLine,
    drive_argv,
    robot_sim_argv,
    spawn_dpp,
    start_robot_sim,
    wait_until,
)
from helpers import run_dpp as dpp

MAZE = str(data_path("fig20_maze.txt"))
START, GOAL = (0, 0), (6, 5)
TIMEOUT_S = 90
#: What the host may take beyond the link timeout to give up: one keep-alive or
#: retransmission interval, and the driver's 10 ms step.
GRACE_S = max(KEEPALIVE_S, MAX_RTO) + 0.05


class _Bounded(FirmwareLine):
    """A fake-clock line that fails the test, rather than hang it, if the host never gives up."""

    def read(self, timeout: float) -> bytes:
        assert self.clock() < 120.0, "the host never gave the dead line up"
        return super().read(timeout)


def host_over(stream, clock, link_timeout: float) -> Host:
    grid = load_map(MAZE)
    return Host(
        stream,
        (grid.width, grid.height),
        START,
        GOAL,
        "E",
        make_planner("dpp", detective_range=3, connectivity=4),
        link_timeout=link_timeout,
        clock=clock,
    )


def test_fake_clock_a_line_that_fails_one_way_is_lost_though_reports_arrive():
    clock = FakeClock()
    body = GridBody(load_map(MAZE), *START, Heading.E, turn_s=0.5, forward_s=0.6)
    fw = Firmware(body, *START, Heading.E, watchdog=0.5)
    line = _Bounded(fw, clock, "cut=3")
    line.line.b_to_a = FaultLayer(FaultSpec.parse("cut=3").one_way(), "out", baud=9600)
    r = host_over(line, clock, link_timeout=1.0).run()
    assert r.status is Status.LINK_LOST
    link = r.link
    # the robot's REPORTs kept coming: the line was not silent, the host still gave up
    assert r.robot is not None and r.robot["age_s"] < 0.5
    assert 1.0 <= link["gave_up_after_s"] <= 1.0 + GRACE_S, link
    assert link["last_ack_age_s"] == link["gave_up_after_s"] and link["unanswered_s"] >= 1.0
    assert fw.state is RobotState.STOPPED and fw.watchdog_stops >= 1
    assert line.line.a_to_b.counts.bytes_cut > 0
    assert [tuple(c) for c in r.commands] == [(s, c.op.name, c.count, st.name.lower()) for s, c, st in fw.log]


class _Echo:
    """A line looped back on itself (``loop://``): the host hears only its own frames."""

    def __init__(self, clock: FakeClock) -> None:
        self.clock, self.buf = clock, bytearray()

    def write(self, data: bytes) -> None:
        self.buf += data

    def read(self, timeout: float) -> bytes:
        assert self.clock() < 120.0, "the host never gave the echoing line up"
        self.clock.advance(max(timeout, 0.002))
        out, self.buf = bytes(self.buf), bytearray()
        return out


def test_fake_clock_an_echoing_line_is_lost_and_its_frames_are_not_heard():
    clock = FakeClock()
    host = host_over(_Echo(clock), clock, link_timeout=1.5)
    r = host.run()
    assert r.status is Status.LINK_LOST and r.robot is None
    link = r.link
    assert link["wrong_direction"] >= 2 and link["frames_received"] == 0, link
    assert link["last_ack_age_s"] is None and 1.5 <= link["gave_up_after_s"] <= 1.5 + GRACE_S


def test_frames_of_our_own_direction_do_not_reset_the_silence():
    host = HostLink(9600)
    host.hello(0.0)
    own = host.data_to_send()
    host.receive(own, 2.0)  # the HOST_HELLO came back
    assert host.silence(2.0) == 2.0 and host.stats.wrong_direction == 1 and not host.ready
    assert host.unanswered(2.0) == 2.0
    robot = RobotLink(RobotHello(300, ()), lambda cmd, seq: AckStatus.OK)
    robot.receive(wrap(encode(Ack(1, AckStatus.OK), 1, 0)), 1.0)  # a robot frame come back
    assert robot.stats.wrong_direction == 1 and robot.silence(1.0) == 0.0 and robot.data_to_send() == b""


def test_only_answers_to_our_requests_count_as_alive():
    host = HostLink(9600)
    robot = RobotLink(RobotHello(300, ()), lambda cmd, seq: AckStatus.OK)
    host.hello(0.0)
    robot.receive(host.data_to_send(), 0.1)
    host.receive(robot.data_to_send(), 0.2)
    assert host.ready and host.unanswered(0.2) == 0.0 and host.answered_at == 0.2
    host.ping(1.0)
    assert host.unanswered(1.5) == 0.5
    robot.receive(host.data_to_send(), 1.6)
    host.receive(robot.data_to_send(), 1.7)  # the PONG
    assert host.unanswered(1.7) == 0.0 and host.answered_at == 1.7


def _exchange(robot: RobotLink, frame: bytes, now: float) -> list[Ack]:
    robot.receive(wrap(frame), now)
    acks = []
    for f in FrameDecoder().feed(robot.data_to_send()):
        msg, _, _ = decode(f)
        if isinstance(msg, Ack):
            acks.append(msg)
    return acks


def test_a_duplicate_seq_with_other_content_is_a_conflict_not_an_ok():
    ran: list[tuple[int, Cmd]] = []

    def run(cmd: Cmd, seq: int) -> AckStatus:
        ran.append((seq, cmd))
        return AckStatus.OK

    robot = RobotLink(RobotHello(300, ()), run)
    forged = encode(Cmd(Op.RIGHT, 1), 1, 0)
    assert _exchange(robot, forged, 0.0) == [Ack(1, AckStatus.OK)]
    # the host's own command 1 (LEFT) comes after: not "ok", and not executed
    assert _exchange(robot, encode(Cmd(Op.LEFT, 1), 1, 0), 0.1) == [Ack(1, AckStatus.CONFLICT)]
    assert ran == [(1, Cmd(Op.RIGHT, 1))] and robot.stats.conflicts == 1 and robot.stats.duplicates == 0
    # a true duplicate (the same bytes again) is still re-acknowledged with its status
    assert _exchange(robot, forged, 0.2) == [Ack(1, AckStatus.OK)] and robot.stats.duplicates == 1
    # and the host hears the conflict as the command's verdict
    host = HostLink(9600)
    host.hello(0.0)
    host.receive(wrap(encode(RobotHello(300, ()), 1, 0)), 0.0)
    seq = host.send_command(Cmd(Op.LEFT, 1), 0.0)
    events = host.receive(wrap(encode(Ack(seq, AckStatus.CONFLICT), 2, 0)), 0.1)
    assert [e.status for e in events if isinstance(e, CommandDone)] == [AckStatus.CONFLICT]


def test_fault_spec_one_way_parts_parse_and_round_trip():
    spec = FaultSpec.parse("drop=0.1,cut=2,flood=20000@1.5,echo=3")
    assert (spec.cut, spec.flood, spec.flood_start, spec.echo) == (2.0, 20000.0, 1.5, 3.0)
    assert FaultSpec.parse(str(spec)) == spec and not spec.clean
    assert spec.one_way() == FaultSpec(drop=0.1)
    layer = FaultLayer(spec, 0, baud=9600)
    assert layer.pull(1.4) == b"" and len(layer.pull(1.5 + 20000 / 960 + 0.01)) >= 20000
    layer.push(b"\x00abc\x00", 2.5)
    assert layer.counts.bytes_cut == 5


# -- the real programs -------------------------------------------------------------------


def robot(procs, *argv: str) -> tuple[subprocess.Popen, str]:
    return start_robot_sim(procs, *robot_sim_argv(*argv), timeout=TIMEOUT_S)


def summary_of(p: subprocess.Popen) -> dict:
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 0 and "Traceback" not in err, err
    return json.loads(out.strip().splitlines()[-1])


LINK_TIMEOUT = 1.5


@pytest.mark.slow
@pytest.mark.parametrize("where", ["pty", "socket"])
@pytest.mark.parametrize("dead", ["cut=1.5", "echo=1.5", "flood=20000@1.5"])
def test_drive_gives_up_on_a_dead_line(procs, where, dead):
    """One way, echoing, flooded: each ends ``link_lost`` (exit 6, the JSON written) within
    the link timeout plus one retransmission interval of the robot's last answer."""
    p, port = robot(
        procs,
        "--pty" if where == "pty" else "--listen=127.0.0.1:0",
        "--turn-s",
        "0.5",
        "--forward-s",
        "0.6",
        "--watchdog",
        "0.5",
        "--faults",
        dead,
    )
    d = dpp(*drive_argv(port, "--link-timeout", str(LINK_TIMEOUT)), timeout=TIMEOUT_S)
    assert d.returncode == 6, d.stderr
    got = json.loads(d.stdout)
    link = got["link"]
    assert got["status"] == "link_lost" and got["robot"] is not None, link
    assert LINK_TIMEOUT <= link["gave_up_after_s"] <= LINK_TIMEOUT + GRACE_S, link
    if dead.startswith("echo"):
        assert link["wrong_direction"] > 0
    s = summary_of(p)
    assert not s["stop_received"] and s["state"] == "stopped" and s["watchdog_stops"] >= 1
    # every settled command executed once (one more may have reached the robot unacknowledged)
    settled = [list(c) for c in got["commands"]]
    assert s["log"][: len(settled)] == settled and len(s["log"]) <= len(settled) + 1


@pytest.mark.slow
def test_drive_on_a_loopback_port_gives_up():
    t0 = time.monotonic()
    d = dpp(*drive_argv("loop://", "--link-timeout", "1"), timeout=TIMEOUT_S)
    assert d.returncode == 6, d.stderr
    got = json.loads(d.stdout)
    assert got["status"] == "link_lost" and got["link"]["wrong_direction"] > 0
    assert 1.0 <= got["link"]["gave_up_after_s"] <= 1.0 + GRACE_S
    assert time.monotonic() - t0 < TIMEOUT_S


@pytest.mark.slow
def test_over_tcp_the_robot_stops_by_its_watchdog_while_no_host_is_connected(procs):
    p, url = robot(procs, "--listen=127.0.0.1:0", "--turn-s", "30", "--watchdog", "0.4")
    host, port = url[len("socket://") :].rsplit(":", 1)
    link = HostLink(9600)
    with socket.create_connection((host, int(port)), timeout=10) as s:
        s.settimeout(0.05)

        def pump() -> None:
            try:
                data = s.recv(4096)
            except TimeoutError:
                data = b""
            link.receive(data, time.monotonic())
            link.poll(time.monotonic())
            s.sendall(link.data_to_send())

        link.hello(time.monotonic())
        s.sendall(link.data_to_send())
        wait_until(lambda: (pump(), link.ready)[1], TIMEOUT_S, "the robot's HELLO")
        link.send_command(Cmd(Op.LEFT), time.monotonic())
        s.sendall(link.data_to_send())
        wait_until(lambda: (pump(), link.pending is None)[1], TIMEOUT_S, "the LEFT's ACK")
    # the host has gone mid-turn (30 s); within its 0.4 s watchdog the robot stops
    time.sleep(1.5)
    s = summary_of(p)
    assert s["log"] == [[1, "LEFT", 1, "ok"]]
    assert s["state"] == "stopped" and s["watchdog_stops"] >= 1 and not s["stop_received"]


@pytest.mark.slow
def test_ctrl_c_on_drive_stops_the_robot_and_writes_json_and_knowledge(procs, tmp_path):
    from test_record import relay  # a loopback relay that shows the robot's REPORTs

    p, url = robot(procs, "--listen=127.0.0.1:0", "--turn-s", "0.5", "--forward-s", "0.6")
    port, reports = relay(url)
    out = tmp_path / "k.yaml"
    host = spawn_dpp(*drive_argv(port, "--knowledge-out", str(out)))
    procs.append(host)
    wait_until(lambda: any((r.x, r.y) != START for r in reports), TIMEOUT_S, "the robot's first move")
    host.send_signal(signal.SIGINT)
    stdout, err = host.communicate(timeout=TIMEOUT_S)
    assert host.returncode == 130 and "Traceback" not in err, err
    got = json.loads(stdout)
    assert got["status"] == "interrupted" and got["commands"][-1][1] == "STOP"
    assert out.exists() and out.with_suffix(".pgm").exists()
    s = summary_of(p)
    assert s["stop_received"] and s["log"] == got["commands"]


def test_ctrl_c_on_navigate_writes_json_and_knowledge(capsys, monkeypatch, tmp_path):
    """Ctrl-C a few moves into ``dpp navigate``: exit 130, its JSON and ``--knowledge-out``."""
    from dplusplus.cli import main
    from dplusplus.navigation.loop import Navigation

    step, calls = Navigation.step, []

    def interrupted(self):
        calls.append(1)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return step(self)

    monkeypatch.setattr(Navigation, "step", interrupted)
    out = tmp_path / "k.yaml"
    argv = ["navigate", MAZE, "--start", "0,0", "--goal", "6,5", "--json", "--knowledge-out", str(out)]
    assert main(argv) == 130
    got = json.loads(capsys.readouterr().out)
    assert got["status"] == "interrupted" and 1 <= got["steps"] <= 3
    assert out.exists() and out.with_suffix(".pgm").exists()
