"""``dpp drive`` against the simulated robot: on a fake clock through the
fault layer (many seeds), then the real programs over a pseudo-terminal pair
and a loopback socket."""

from __future__ import annotations

import contextlib
import json
import signal
import socket
import subprocess
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dplusplus.errors import InputError
from dplusplus.link import FakeClock, Heading, Op, RangerModel, RobotHello
from dplusplus.link.framing import wrap
from dplusplus.link.messages import encode
from dplusplus.link.transport import open_port
from dplusplus.navigation.frames import EVIDENCE_HIGH, EVIDENCE_LOW, evidence_levels
from dplusplus.planners.base import Status
from dplusplus.planners.registry import make_planner
from dplusplus.robot.firmware import RANGE_INVALID, STEP, Firmware
from dplusplus.robot.grid_body import GridBody
from dplusplus.sensing.ir import PAPER_BEAMS
from dplusplus.system.host import LINK_LOST, Host
from dplusplus.world.grid import Grid
from dplusplus.world.io import data_path, load_map
from helpers import NAV_FIELDS, FirmwareLine, drive_argv, robot_sim_argv, start_robot_sim, subprocess_env
from helpers import run_dpp as dpp

REPO = Path(__file__).resolve().parents[1]
TIMEOUT_S = 90
MAZE = str(data_path("fig20_maze.txt"))
START, GOAL = (0, 0), (6, 5)
FAST = ["--turn-s", "0.05", "--forward-s", "0.05"]


def fake_run(spec: str, seed: int, link_timeout: float = 5.0, watchdog: float = 1.0):
    grid = load_map(MAZE)
    clock = FakeClock()
    body = GridBody(grid, *START, Heading.E, turn_s=0.5, forward_s=0.6)
    fw = Firmware(body, *START, Heading.E, watchdog=watchdog)
    host = Host(
        FirmwareLine(fw, clock, spec, seed),
        (grid.width, grid.height),
        START,
        GOAL,
        "E",
        make_planner("dpp", detective_range=3, connectivity=4),
        link_timeout=link_timeout,
        clock=clock,
    )
    return host.run(), fw, body


def test_fake_clock_faulty_link_reaches_with_logs_equal():
    """Drops, flips, duplicates, delays and an outage shorter than the link timeout:
    every run reaches, each command once and in order, the host's pose is the robot's."""
    clean, _, _ = fake_run("", 0)
    assert clean.status == "reached"
    outages = retrans = 0
    for seed in range(12):
        r, fw, body = fake_run("drop=0.1,flip=0.01,dup=0.02,delay=0.05,outage=3@6", seed)
        assert r.status == "reached", seed
        assert [list(c) for c in r.commands] == [
            [s, c.op.name, c.count, st.name.lower()] for s, c, st in fw.log
        ], seed
        assert r.robot["cell"] == [body.x, body.y] == list(r.trajectory[-1]) == list(GOAL), seed
        assert r.robot["heading"] == body.heading.name and body.collisions == 0
        assert r.trajectory.tolist() == clean.trajectory.tolist()
        outages += r.link["outages"]
        retrans += r.link["retransmissions"]
    assert outages >= 12 and retrans > 0


def test_the_host_counts_give_way_steps_and_checks_give_way():
    r, _, _ = fake_run("", 0)  # no objects, no waits: nothing to give way to
    j = r.to_json()
    assert j["status"] == "reached" and j["waits"] == 0 and j["give_way_steps"] == 0
    assert set(NAV_FIELDS) <= set(j)
    for bad in (-1, 2.5, True):
        clock = FakeClock()
        body = GridBody(load_map(MAZE), *START, Heading.E)
        with pytest.raises(InputError, match="give_way"):
            fake_host(Firmware(body, *START, Heading.E), (7, 6), GOAL, clock, give_way=bad).run()


def fake_host(fw, size, goal, clock, **kw) -> Host:
    return Host(
        FirmwareLine(fw, clock),
        size,
        START,
        goal,
        "E",
        make_planner("dpp", detective_range=3, connectivity=4),
        clock=clock,
        **kw,
    )


def test_fake_clock_swapped_size_is_not_reached():
    """The host thinks the map is 5x10, the robot's is 10x5: every FORWARD over the robot's
    edge comes back bumped, the robot's pose stays on its map, and the goal (4, 9), which
    that map does not have, is never reached."""
    grid = Grid.empty(10, 5)
    clock = FakeClock()
    body = GridBody(grid, *START, Heading.E, turn_s=0.05, forward_s=0.05)
    fw = Firmware(body, *START, Heading.E)
    r = fake_host(fw, (5, 10), (4, 9), clock, max_steps=60).run()
    assert r.status != Status.REACHED and body.collisions > 0
    assert (fw.x, fw.y) == (body.x, body.y) and grid.in_bounds(fw.x, fw.y)
    assert r.robot["cell"] == [body.x, body.y] == list(r.trajectory[-1])
    assert "bumped" in [c[3] for c in r.commands]
    assert all(grid.in_bounds(int(x), int(y)) for x, y in r.trajectory)


def test_fake_clock_an_interrupted_run_stops_the_robot_and_returns_its_result():
    """Ctrl-C (a KeyboardInterrupt, here from an observer after the third cycle) ends the
    run ``interrupted``: the robot is sent STOP and the result is the robot's last account."""
    grid = load_map(MAZE)
    clock = FakeClock()
    body = GridBody(grid, *START, Heading.E, turn_s=0.05, forward_s=0.05)
    fw = Firmware(body, *START, Heading.E)

    def ctrl_c(view, frame):
        if frame.index == 3:
            raise KeyboardInterrupt

    r = fake_host(fw, (grid.width, grid.height), GOAL, clock, observers=[ctrl_c]).run()
    assert r.status is Status.INTERRUPTED and r.to_json()["status"] == "interrupted"
    assert fw.stop_received and r.commands[-1][1] == "STOP"
    assert r.robot["cell"] == [body.x, body.y] == list(r.trajectory[-1])
    assert 1 <= r.steps < 10


def test_fake_clock_the_host_s_evidence_reaches_the_frames():
    """Frame 0 reads the host's occupancy evidence whole from the view; each later frame
    carries the cells whose level changed, so that the levels the frames add up to are the
    host's own after every cycle, and the view cannot be written."""
    grid = load_map(MAZE)
    clock = FakeClock()
    body = GridBody(grid, *START, Heading.E, turn_s=0.05, forward_s=0.05)
    fw = Firmware(body, *START, Heading.E)
    seen: dict[str, Any] = {"levels": None, "changes": 0, "frames": 0}

    def watch(view, frame):
        ev = view.evidence()
        assert ev is not None and ev.dtype == np.float32
        with pytest.raises(ValueError, match="read-only"):
            ev[0, 0] = 1.0
        if frame.index == 0:
            assert frame.evidence is not None and len(frame.evidence) == 0
            seen["levels"] = evidence_levels(ev).copy()
        else:
            for x, y, level in frame.evidence:
                assert seen["levels"][y, x] != level  # only cells that changed
                seen["levels"][y, x] = level
            seen["changes"] += len(frame.evidence)
        assert np.array_equal(seen["levels"], evidence_levels(host.occupancy.log_odds))
        seen["frames"] += 1

    host = fake_host(fw, (grid.width, grid.height), GOAL, clock, observers=[watch])
    r = host.run()
    assert r.status == "reached" and seen["frames"] == r.steps + 1
    assert seen["changes"] > 0
    levels = seen["levels"]
    assert levels.min() < 0 < levels.max()  # cells seen free and cells seen taken
    assert levels.min() >= EVIDENCE_LOW and levels.max() <= EVIDENCE_HIGH


class FlickeringBody(GridBody):
    """A body whose short front ranger reads "too near" at every third look (a noisy part)."""

    looks = 0

    def ranges_mm(self):
        ranges = list(super().ranges_mm())
        self.looks += 1
        if self.looks % 3 == 0:
            ranges[3] = RANGE_INVALID  # slot 3: the short front ranger of the paper's robot
        return tuple(ranges)


def test_fake_clock_a_noisy_front_ranger_never_makes_an_ok_that_did_nothing():
    """The robot looks at the next cell once per FORWARD: whatever a later look reads, an
    accepted FORWARD moves the robot, and one that does not move it is not acknowledged ok."""
    grid = Grid.empty(8, 1)
    clock = FakeClock()
    body = FlickeringBody(grid, *START, Heading.E, turn_s=0.05, forward_s=0.05)
    host = fake_host(Firmware(body, *START, Heading.E), (9, 1), (8, 0), clock)
    assert host.begin() is None
    seen = set()
    for _ in range(7):
        x = body.x
        status, report = host.command(Op.FORWARD)
        seen.add(status.name)
        assert report.x == body.x == (x + 1 if status.name == "OK" else x), status
    assert "OK" in seen and body.looks > 14  # the front ranger was looked at again meanwhile
    host.stop()


class JumpingFirmware(Firmware):
    """A robot whose account cannot be believed: its FORWARDs count ``step`` cells."""

    def __init__(self, *a, step: int, **kw) -> None:
        super().__init__(*a, **kw)
        self.step = step

    def _complete(self, op):
        made = super()._complete(op)
        if op == Op.FORWARD:
            dx, dy = STEP[self.heading]
            self.x, self.y = self.x + (self.step - 1) * dx, self.y + (self.step - 1) * dy
        return made


@pytest.mark.parametrize(
    ("step", "needle"),
    [(2, ", not ("), (0, " (ok), not ("), (-1, ", off the 7x6 map")],
    ids=["a jump", "ok but not moved", "off the map"],
)
def test_fake_clock_a_pose_the_commands_cannot_explain_is_a_pose_conflict(step, needle):
    grid = load_map(MAZE)
    clock = FakeClock()
    body = GridBody(grid, *START, Heading.E, turn_s=0.05, forward_s=0.05)
    fw = JumpingFirmware(body, *START, Heading.E, step=step)
    host = fake_host(fw, (grid.width, grid.height), GOAL, clock)
    r = host.run()
    assert r.status is Status.POSE_CONFLICT and r.to_json()["status"] == "pose_conflict"
    assert host.conflict is not None and needle in host.conflict, host.conflict
    assert "after forward from (0, 0) facing " in host.conflict
    assert r.trajectory.tolist() == [[0, 0]]  # nothing the robot said after that is taken
    assert fw.stop_received  # the robot is stopped


def test_the_host_keeps_each_ranger_s_model_on_its_beams():
    grid = load_map(MAZE)
    clock = FakeClock()
    body = GridBody(grid, *START, Heading.E)
    host = fake_host(Firmware(body, *START, Heading.E), (grid.width, grid.height), GOAL, clock)
    assert host.begin() is None
    long, short = RangerModel.SHARP_GP2Y0A02YK0F.part, RangerModel.SHARP_GP2D120.part
    beams = host.sensor.beams
    assert (
        [b.model for b in beams] == [long, long, long, short, short, short] == [b.model for b in PAPER_BEAMS]
    )
    assert [(b.min_cm, b.max_cm) for b in beams[:4]] == [(20.0, 150.0)] * 3 + [(4.0, 30.0)]
    host.stop()


def test_fake_clock_long_outage_is_link_lost_and_the_robot_stops():
    r, fw, _body = fake_run("outage=10@4", 1, link_timeout=1.0, watchdog=0.5)
    assert r.status == LINK_LOST and r.link["outages"] == 1
    assert r.status is Status.LINK_LOST and r.to_json()["status"] == "link_lost"
    assert r.robot is not None and fw.state.name == "STOPPED" and fw.watchdog_stops >= 1


# -- the real programs ---------------------------------------------------------------


def _env() -> dict:
    return subprocess_env()


def robot(procs, *argv: str, world: str = MAZE) -> tuple[subprocess.Popen, str]:
    return start_robot_sim(procs, *robot_sim_argv(*FAST, *argv, world=world), timeout=TIMEOUT_S)


def summary_of(p: subprocess.Popen) -> dict:
    try:
        out, err = p.communicate(timeout=5)  # it ends by itself after STOP and close
    except subprocess.TimeoutExpired:
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 0 and "Traceback" not in err, err
    return json.loads(out.strip().splitlines()[-1])


def drive(port: str, *argv: str) -> subprocess.CompletedProcess:
    return dpp(*drive_argv(port, *argv))


@pytest.mark.slow
def test_drive_and_navigate_give_the_same_trajectory(procs):
    p, path = robot(procs, "--pty")
    d = drive(path)
    assert d.returncode == 0, d.stderr
    got = json.loads(d.stdout)
    n = dpp(
        "navigate",
        MAZE,
        "--start",
        "0,0",
        "--goal",
        "6,5",
        "--robot",
        "diffdrive",
        "--sensor",
        "ir",
        "--range",
        "3",
        "--json",
    )
    assert n.returncode == 0, n.stderr
    want = json.loads(n.stdout)
    assert got["status"] == want["status"] == "reached"
    assert got["trajectory"] == want["trajectory"] and got["actions"] == want["actions"]
    for key in ("steps", "length", "first_move_s", "cycle_s", "sim_time_s", "collisions", "link"):
        assert key in got
    assert got["link"]["frames_sent"] > 0 and got["link"]["wall_s"] > 0
    s = summary_of(p)
    assert s["log"] == got["commands"] and s["collisions"] == 0 and s["stop_received"]


@pytest.mark.slow
@pytest.mark.parametrize("where", ["pty", "socket"])
def test_maze_with_faults_and_an_outage_reaches(procs, where):
    p, port = robot(
        procs,
        "--pty" if where == "pty" else "--listen=127.0.0.1:0",
        "--faults",
        "drop=0.1,flip=0.01,outage=3@1.5",
        "--seed",
        "5",
    )
    d = drive(port)
    assert d.returncode == 0, d.stderr
    got = json.loads(d.stdout)
    s = summary_of(p)
    assert got["status"] == "reached" and got["collisions"] == 0 and s["collisions"] == 0
    assert s["log"] == got["commands"]  # once each, in order
    assert s["pose"] == {"cell": got["robot"]["cell"], "heading": got["robot"]["heading"]}
    assert got["trajectory"][-1] == [6, 5]
    assert got["link"]["outages"] >= 1 and got["link"]["outage_s"] >= 2.5


@pytest.mark.slow
def test_long_outage_exits_6_and_the_robot_is_stopped(procs):
    # The outage starts 2 s after the host's first byte: time for HELLO and the
    # first REPORT even on a loaded machine, and well before the goal.
    p, port = robot(procs, "--listen=127.0.0.1:0", "--faults", "outage=10@0.5", "--watchdog", "0.5")
    d = drive(port, "--link-timeout", "1")
    assert d.returncode == 6, d.stderr
    got = json.loads(d.stdout)
    assert got["status"] == "link_lost" and got["robot"] is not None, (got["link"], d.stderr)
    assert got["robot"]["cell"] is not None
    p.send_signal(signal.SIGTERM)
    s = summary_of(p)
    assert s["state"] == "stopped" and s["watchdog_stops"] >= 1 and not s["stop_received"]
    assert s["estimate"]["cell"] == s["pose"]["cell"]


@pytest.mark.slow
def test_swapped_size_is_not_reached(procs, tmp_path):
    """``--size 5x10`` against a robot on a 10x5 map: the goal (4, 9) is not on the robot's
    map.  Its FORWARDs over the edge come back bumped and its pose stays on its map, so
    the run cannot end ``reached``."""
    wide = tmp_path / "wide.txt"
    wide.write_text(("." * 10 + "\n") * 5)
    p, port = robot(procs, "--listen=127.0.0.1:0", world=str(wide))
    d = dpp(*drive_argv(port, "--max-steps", "40", size="5x10", goal="4,9"))
    got = json.loads(d.stdout)
    s = summary_of(p)
    assert got["status"] != "reached" and d.returncode not in (0, 2, 70), (d.returncode, d.stderr)
    assert s["collisions"] >= 1 and "bumped" in [c[3] for c in got["commands"]]
    assert s["pose"] == s["estimate"] == {"cell": got["robot"]["cell"], "heading": got["robot"]["heading"]}
    x, y = got["robot"]["cell"]
    assert 0 <= x < 10 and 0 <= y < 5
    assert s["log"] == got["commands"]


def test_a_robot_off_the_map_is_a_pose_conflict_exit_7():
    """A robot that acknowledges every command and then reports a cell off the map."""
    from dplusplus.link import Ack, Cmd, HostHello, Report, SensorSpec
    from dplusplus.link.framing import FrameDecoder
    from dplusplus.link.messages import decode

    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    sensors = tuple(SensorSpec(a, 200, 1500) for a in (0, 45, -45))

    def robot_off_the_map():
        conn, _ = server.accept()
        dec, tx = FrameDecoder(), 0

        def send(msg, last):
            nonlocal tx
            tx += 1
            conn.sendall(wrap(encode(msg, tx, last)))

        with conn:
            conn.settimeout(TIMEOUT_S)
            with contextlib.suppress(OSError):
                while data := conn.recv(256):
                    for frame in dec.feed(data):
                        msg, seq, _ = decode(frame)
                        if isinstance(msg, HostHello):
                            send(RobotHello(300, sensors), 0)
                            send(Report(x=0, y=0, heading=Heading.E), 0)
                        elif isinstance(msg, Cmd):
                            send(Ack(seq), seq)
                            send(Report(x=-1, y=0, heading=Heading.E, last_cmd_seq=seq), seq)

    t = threading.Thread(target=robot_off_the_map, daemon=True)
    t.start()
    try:
        d = drive(f"socket://127.0.0.1:{port}")
    finally:
        server.close()
    t.join(TIMEOUT_S)
    assert d.returncode == 7, (d.stdout, d.stderr)
    assert json.loads(d.stdout)["status"] == "pose_conflict"
    lines = errors_of(d.stderr)
    assert len(lines) == 1 and lines[0].startswith("dpp: drive: pose conflict: the robot reports (-1, 0)")
    assert "off the 7x6 map" in lines[0] and "Traceback" not in d.stderr


# -- bad input -----------------------------------------------------------------------


def errors_of(stderr: str) -> list[str]:
    """stderr without the one-off notice of a first run that compiles the kernels."""
    return [line for line in stderr.splitlines() if not line.startswith("dpp: compiling")]


def one_line_exit_2(d: subprocess.CompletedProcess, needle: str) -> None:
    assert d.returncode == 2, (d.stdout, d.stderr)
    lines = errors_of(d.stderr)
    assert len(lines) == 1 and needle in lines[0], d.stderr
    assert "Traceback" not in d.stderr


def test_a_robot_of_protocol_version_1_is_refused():
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]

    def robot_of_the_future():
        conn, _ = server.accept()
        with conn:
            conn.settimeout(TIMEOUT_S)
            conn.recv(64)
            conn.sendall(wrap(encode(RobotHello(300, (), version=1), 1, 0)))
            with contextlib.suppress(OSError):
                conn.recv(64)

    t = threading.Thread(target=robot_of_the_future, daemon=True)
    t.start()
    try:
        d = drive(f"socket://127.0.0.1:{port}")
    finally:
        server.close()
    t.join(TIMEOUT_S)
    one_line_exit_2(d, "the robot speaks link protocol version 1; this host speaks version 2")


def test_a_robot_that_hangs_up_is_a_lost_link():
    from dplusplus.link import Report, SensorSpec

    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    sensors = tuple(SensorSpec(a, 200, 1500) for a in (0, 45, -45))

    def robot_that_hangs_up():
        conn, _ = server.accept()
        with conn:
            conn.settimeout(TIMEOUT_S)
            conn.recv(64)
            conn.sendall(
                wrap(encode(RobotHello(300, sensors), 1, 0))
                + wrap(encode(Report(x=0, y=0, heading=Heading.E), 2, 0))
            )
            conn.recv(64)  # its first command: then the line goes dead

    t = threading.Thread(target=robot_that_hangs_up, daemon=True)
    t.start()
    try:
        d = drive(f"socket://127.0.0.1:{port}")
    finally:
        server.close()
    t.join(TIMEOUT_S)
    assert d.returncode == 6, d.stderr
    got = json.loads(d.stdout)
    assert got["status"] == "link_lost" and got["robot"]["cell"] == [0, 0]


def test_missing_and_busy_ports(procs):
    one_line_exit_2(drive("/dev/no-such-tty"), "no such device")
    p, path = robot(procs, "--pty")
    holder = open_port(path, 9600)  # another program has it
    try:
        one_line_exit_2(drive(path), "busy")
    finally:
        holder.close()
    p.kill()
    p.wait(10)


def test_a_robot_elsewhere_is_refused(procs):
    p, path = robot(procs, "--pty")
    d = dpp(*drive_argv(path, heading="S", run=False))
    one_line_exit_2(d, "the robot reports it is at (0, 0) facing E")
    p.send_signal(signal.SIGTERM)
    assert summary_of(p)["log"] == []  # nothing was sent to it but HELLO


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--size", "6x6"], "goal"),
        (["--size", "7x6", "--start", "7,0"], "start"),
        (["--size", "7"], "WxH"),
    ],
)
def test_size_must_contain_start_and_goal(argv, needle):
    given = {k.removeprefix("--"): v for k, v in zip(argv[::2], argv[1::2])}
    d = dpp(*drive_argv("/dev/null", run=False, **given))
    one_line_exit_2(d, needle)


def test_fake_clock_a_wall_on_the_goal_read_again_and_again_ends_unreachable():
    """A goal that is truly walled is no weak wall: the run ends ``unreachable``."""
    grid = Grid.empty(6, 1)
    grid.state[0, 4] = 1  # BLOCKED
    clock = FakeClock()
    body = GridBody(grid, *START, Heading.E, turn_s=0.05, forward_s=0.05)
    host = fake_host(Firmware(body, *START, Heading.E), (6, 1), (4, 0), clock)
    r = host.run()
    assert r.status is Status.UNREACHABLE
    assert r.knowledge[0, 4] == 1 and not host.occupancy.doubted.any()
