"""The simulated robot: its firmware over a grid body (on a fake clock), the
one path from ranges to knowledge, and the ``dpp robot-sim`` process."""

from __future__ import annotations

import contextlib
import json
import math
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from dplusplus.link import AckStatus, Cmd, Heading, HostLink, Op, RobotState
from dplusplus.link.framing import FrameDecoder, wrap
from dplusplus.link.messages import Ack, decode, encode
from dplusplus.link.transport import open_port
from dplusplus.robot.firmware import (
    RANGE_INVALID,
    RANGE_NONE,
    RANGE_RESOLUTION_CM,
    Firmware,
    decode_ranges,
    encode_ranges,
)
from dplusplus.robot.grid_body import GridBody
from dplusplus.sensing.ir import PAPER_BEAMS, IRSensor
from dplusplus.sensing.knowledge import Knowledge
from dplusplus.world.grid import Grid
from dplusplus.world.io import data_path, load_map
from helpers import LinkBench, start_robot_sim, subprocess_env, wait_until
from helpers import run_dpp as dpp

REPO = Path(__file__).resolve().parents[1]
TIMEOUT_S = 60


def grid_of(rows: list[str]) -> Grid:
    return Grid(np.array([[c == "#" for c in r] for r in rows], dtype=np.uint8))


def Bench(rows: list[str], x: int, y: int, heading: Heading, **kw) -> LinkBench:  # noqa: N802 - named as the bench it makes
    """A host link and a robot's firmware on a grid body, joined by a perfect line."""
    body = GridBody(
        grid_of(rows), x, y, heading, turn_s=kw.pop("turn_s", 0.5), forward_s=kw.pop("forward_s", 0.6)
    )
    return LinkBench(body, x, y, heading, **kw)


def test_forward_turns_and_dead_reckoning():
    b = Bench(["....", "....", "...."], 0, 1, Heading.E)
    assert b.command(Op.FORWARD) == AckStatus.OK
    assert b.fw.state == RobotState.MOVING
    b.idle()
    assert (b.body.x, b.body.y) == (b.fw.x, b.fw.y) == (1, 1)
    assert b.command(Op.LEFT) == AckStatus.OK
    b.idle()
    assert b.fw.heading == b.body.heading == Heading.N
    assert b.body.yaw_cdeg() == 9000  # counter-clockwise positive
    left, right = b.body.encoders()
    assert right > left  # turning left: the right wheel leads
    b.pump(lambda: b.host.latest_report is not None and b.host.latest_report.heading == Heading.N)
    rep = b.host.latest_report
    assert (rep.x, rep.y, rep.state) == (1, 1, RobotState.IDLE) and rep.yaw_cdeg == 9000


def test_forward_into_a_seen_wall_is_refused_and_nothing_moves():
    b = Bench([".#.."], 0, 0, Heading.E)
    assert b.command(Op.FORWARD) == AckStatus.REFUSED
    assert (b.body.x, b.body.y) == (0, 0) and b.body.collisions == 0
    assert b.fw.log == b.host.log and b.fw.state == RobotState.IDLE


def test_forward_into_the_map_s_edge_is_bumped_and_the_pose_stays():
    """The rangers see nothing past the edge, so the FORWARD is accepted; the body stays
    (its encoders did not move) and so does the firmware's pose: its REPORTs say bumped."""
    b = Bench(["...."], 3, 0, Heading.E)
    assert b.command(Op.FORWARD) == AckStatus.OK
    b.idle()
    assert b.body.collisions == 1 and (b.body.x, b.body.y) == (b.fw.x, b.fw.y) == (3, 0)
    b.pump(lambda: b.host.latest_report is not None and b.host.latest_report.state == RobotState.IDLE)
    rep = b.host.latest_report
    assert (rep.x, rep.y, rep.last_cmd_seq, rep.last_status) == (3, 0, 1, AckStatus.BUMPED)
    assert b.fw.link.last_status == AckStatus.BUMPED
    # a late duplicate of that command is re-acked with what really happened, not run
    b.fw.data_to_send()
    b.fw.receive(wrap(encode(Cmd(Op.FORWARD, 1), 1, 0)), b.clock())
    frames = FrameDecoder().feed(b.fw.data_to_send())
    acks = [m for m in (decode(f)[0] for f in frames) if isinstance(m, Ack)]
    assert acks == [Ack(1, AckStatus.BUMPED)] and len(b.fw.log) == 1
    assert b.command(Op.LEFT) == AckStatus.OK  # the robot carries on from where it is
    b.idle()
    assert (b.fw.x, b.fw.y, b.fw.heading) == (3, 0, Heading.N)


def test_forward_into_an_unseen_wall_is_bumped():
    """A blocked cell the rangers miss (a dropout): the body bumps, the pose stays."""
    b = Bench(["..#."], 1, 0, Heading.E)
    b.body.ranges_mm = lambda: (RANGE_NONE,) * 6  # every ranger blind
    assert b.command(Op.FORWARD) == AckStatus.OK
    b.idle()
    b.pump(lambda: b.host.latest_report is not None and b.host.latest_report.state == RobotState.IDLE)
    rep = b.host.latest_report
    assert (rep.x, rep.last_status) == (1, AckStatus.BUMPED) and b.body.collisions == 1


def test_busy_while_moving_then_the_same_seq_runs_once():
    b = Bench(["....."], 0, 0, Heading.E, forward_s=1.0)
    assert b.command(Op.FORWARD) == AckStatus.OK
    seq = b.host.send_command(Cmd(Op.FORWARD, 1), b.clock())
    b.pump(lambda: b.host.pending is None)  # BUSY until the first cell is done
    assert b.host.log[-1] == (seq, Cmd(Op.FORWARD, 1), AckStatus.OK)
    b.idle()
    assert b.body.x == 2 and [s for s, _, _ in b.fw.log] == [1, 2]


def test_duplicate_command_frame_is_not_executed_again():
    b = Bench(["....."], 0, 0, Heading.E, forward_s=0.1)
    b.host.send_command(Cmd(Op.FORWARD, 1), 0.0)
    frame = b.host.data_to_send()
    for _ in range(3):
        b.fw.receive(frame, b.clock())
    b.pump(lambda: b.fw.state == RobotState.IDLE and b.host.pending is None)
    assert b.body.x == 1 and len(b.fw.log) == 1 and b.fw.link.stats.duplicates == 2


def test_watchdog_stops_a_motion_on_silence_and_the_host_restarts_it():
    b = Bench(["....."], 0, 0, Heading.E, forward_s=2.0, watchdog=0.5)
    assert b.command(Op.FORWARD) == AckStatus.OK
    t = b.clock()
    while b.clock() < t + 1.0:  # the host falls silent
        b.fw.poll(b.clock())
        b.clock.advance(0.01)
    assert b.fw.state == RobotState.STOPPED and b.fw.watchdog_stops == 1
    assert (b.body.x, b.fw.x) == (0, 0)  # the halted motion did not happen
    b.body.done(b.clock() + 10)  # nor does it later
    assert b.body.x == 0
    assert b.fw.report().state == RobotState.STOPPED
    assert b.command(Op.FORWARD) == AckStatus.OK
    b.idle()
    assert b.body.x == b.fw.x == 1


def test_stop_halts_and_is_remembered():
    b = Bench(["....."], 0, 0, Heading.E, forward_s=2.0)
    b.command(Op.FORWARD)
    b.pump(lambda: True)
    seq = b.host.send_command(Cmd(Op.STOP, 0), b.clock())
    b.pump(lambda: b.host.pending is None and b.host.log[-1][0] == seq)
    assert b.fw.stop_received and b.fw.state == RobotState.STOPPED and b.body.x == 0


def test_range_slots_round_trip():
    readings = [105.0, math.inf, math.nan, 21.21, 15.0, math.inf]
    slots = encode_ranges(readings)
    assert slots == (1050, RANGE_NONE, RANGE_INVALID, 212, 150, RANGE_NONE)
    back = decode_ranges(slots, 6)
    assert back[0] == 105.0 and math.isinf(back[1]) and math.isnan(back[2])
    assert abs(back[3] - 21.21) <= RANGE_RESOLUTION_CM


def test_one_path_from_ranges_to_cells():
    """What the simulator's ir sensor writes equals what a host writes from the
    REPORT's millimetres, at every free cell and heading of the shipped maze."""
    grid = load_map(data_path("fig20_maze.txt"))
    body_k, host_k = Knowledge(grid.width, grid.height), Knowledge(grid.width, grid.height)
    sim, host = IRSensor(), IRSensor(PAPER_BEAMS, cell_cm=30.0)
    for y in range(grid.height):
        for x in range(grid.width):
            if grid.state[y, x]:
                continue
            for heading in (0.0, 90.0, 180.0, 270.0):
                a = sim.observe(grid, body_k, x, y, heading)
                slots = encode_ranges(sim.measure(grid, x, y, heading))
                b = host.record(
                    host_k, x, y, heading, decode_ranges(slots, 6), resolution_cm=RANGE_RESOLUTION_CM
                )
                assert np.array_equal(a, b)
                assert np.array_equal(body_k.state, host_k.state)
    seen = body_k.state != 2
    assert seen.sum() > 30 and np.array_equal(body_k.state[seen], grid.state[seen])


# -- the process ----------------------------------------------------------------------


def _env() -> dict:
    return subprocess_env()


def start_robot(procs, *argv: str) -> tuple[subprocess.Popen, str]:
    p, first = start_robot_sim(procs, "robot-sim", *argv, timeout=TIMEOUT_S)
    assert first, p.stderr.read()
    return p, first


def finish(p: subprocess.Popen) -> dict:
    """SIGTERM the robot; its last stdout line is its summary."""
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 0, err
    assert "Traceback" not in err
    return json.loads(out.strip().splitlines()[-1])


MAZE = str(data_path("fig20_maze.txt"))


def test_pty_path_is_the_first_line_and_a_host_can_talk_to_it(procs):
    p, path = start_robot(
        procs, MAZE, "--start", "0,0", "--heading", "E", "--pty", "--turn-s", "0.05", "--forward-s", "0.05"
    )
    assert path.startswith("/dev/")
    port = open_port(path, 9600)
    try:
        host = HostLink(9600)
        from dplusplus.link.transport import Driver, SerialStream

        drv = Driver(host, SerialStream(port))
        host.hello(time.monotonic())
        drv.run_until(lambda ev: host.ready, 10.0)
        assert [s.max_mm for s in host.robot_hello.sensors] == [1500, 1500, 1500, 300, 300, 300]
        host.send_command(Cmd(Op.LEFT), time.monotonic())
        drv.run_until(lambda ev: host.pending is None, 10.0)
        drv.run_until(lambda ev: host.latest_report.heading == Heading.N, 10.0)
    finally:
        port.close()
    summary = finish(p)
    assert summary["log"] == [[1, "LEFT", 1, "ok"]] and summary["pose"]["heading"] == "N"


def test_listen_serves_loopback_and_watchdog_stops_it(procs):
    import socket

    p, url = start_robot(
        procs, MAZE, "--start", "0,0", "--heading", "E", "--listen", "127.0.0.1:0", "--watchdog", "0.3"
    )
    assert url.startswith("socket://127.0.0.1:")
    host, port = url[len("socket://") :].rsplit(":", 1)
    with socket.create_connection((host, int(port)), timeout=10) as s:
        hello = HostLink(9600)
        hello.hello(0.0)
        s.sendall(hello.data_to_send())
        s.settimeout(0.1)

        def stopped() -> bool:  # reads what the robot says; the host sends nothing more
            with contextlib.suppress(TimeoutError):
                hello.receive(s.recv(4096), 0.0)
            return hello.latest_report is not None and hello.latest_report.state == RobotState.STOPPED

        wait_until(stopped, TIMEOUT_S, "the REPORT of a robot its watchdog stopped")
    summary = finish(p)
    assert summary["state"] == "stopped" and summary["watchdog_stops"] >= 1
    assert summary["log"] == [] and summary["collisions"] == 0


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--faults", "drop=2"], "--faults: drop=2 is a probability"),
        (["--faults", "jitter=1"], "--faults: 'jitter=1' is not one of"),
        (["--start", "3,0"], "start"),
        (["--listen", "127.0.0.1:99999"], "--listen: port 99999"),
    ],
)
def test_bad_input_is_one_line_exit_2(argv, needle):
    base = {"--start": "0,0", "--heading": "E"}
    args = [MAZE, "--pty"] if "--listen" not in argv else [MAZE]
    for k, v in base.items():
        if k not in argv:
            args += [k, v]
    p = dpp("robot-sim", *args, *argv)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [x for x in p.stderr.splitlines() if not x.startswith("dpp: compiling")]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in p.stderr


def test_a_clock_far_from_zero_counts_no_outage_before_the_first_frame():
    """A driver that asks when to poll before any byte arrived must not start the link's
    clock at 0: the first HELLO at t = 10,000 s is not a 10,000 s outage."""
    body = GridBody(grid_of(["...", "..."]), 0, 0, Heading.E)
    fw = Firmware(body, 0, 0, Heading.E)
    assert fw.next_deadline() is None
    host = HostLink(9600, keepalive=0.2)
    host.hello(10_000.0)
    fw.receive(host.data_to_send(), 10_000.0)
    fw.poll(10_000.1)
    assert fw.next_deadline() is not None
    stats = fw.link.stats_at(10_000.2)
    assert stats.outages == 0 and stats.outage_s == 0.0


def test_a_signal_while_the_run_s_files_are_written_loses_nothing(tmp_path):
    """``run``'s ``finish`` (robot-sim's --animation/--scene-png pictures) runs
    after the summary with SIGTERM ignored: a kill then does not cut the files short."""
    import io
    import os
    import threading

    from dplusplus.system.sim import RobotSim, run

    sim = RobotSim(load_map(MAZE), (0, 0), "E")
    out = io.StringIO()
    picture = tmp_path / "run.png"

    def write() -> None:
        os.kill(os.getpid(), signal.SIGTERM)  # a second kill, while writing
        time.sleep(0.2)
        picture.write_bytes(b"complete")

    before = signal.getsignal(signal.SIGTERM)
    threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGTERM)).start()  # ends the serving
    assert run(sim, pty=False, listen=("127.0.0.1", 0), out=out, finish=write) == 0
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("socket://127.0.0.1:") and json.loads(lines[1])["log"] == []
    assert picture.read_bytes() == b"complete"
    assert signal.getsignal(signal.SIGTERM) is before


class _ReckoningBody:
    """A body that keeps its own pose estimate: each FORWARD advances the encoders by
    ``progress`` ticks and leaves the estimate in ``cell``."""

    cell_mm = 300
    ticks_per_cell = 1000
    sensors = ()

    def __init__(self, progress: int, cell: tuple[int, int]) -> None:
        self.progress, self.cell, self.ticks = progress, cell, 0

    def start(self, op, now):
        self.ticks += self.progress

    def done(self, now):
        return True

    def halt(self, now):
        pass

    def ranges_mm(self):
        return ()

    def encoders(self):
        return self.ticks, self.ticks

    def yaw_cdeg(self):
        return 0

    def estimated_cell(self):
        return self.cell


@pytest.mark.parametrize(
    ("progress", "cell", "made"),
    [
        (520, (2, 7), False),  # half a cell of progress, from behind its cell's centre: still in it
        (400, (3, 7), True),  # less than half a cell, from past its centre: in the next cell
        (1000, (3, 7), True),
    ],
)
def test_a_forward_counts_where_the_body_s_own_estimate_is(progress, cell, made):
    """The physics body drives a FORWARD to the next cell of its estimate; the firmware
    counts the cell the same way, not by half a cell of progress from where it began."""
    body = _ReckoningBody(progress, cell)
    fw = Firmware(body, 2, 7, Heading.E)
    assert fw._on_command(Cmd(Op.FORWARD, 1), 1) == AckStatus.OK
    fw.poll(0.01)
    assert ((fw.x, fw.y) == (3, 7)) == made
    assert (fw.log[-1][2] == AckStatus.OK) == made  # not made: amended to bumped
