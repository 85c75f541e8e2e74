"""The tests' plain helpers: where the Moving AI data is, child processes, waiting, the link
on a fake clock, optional extras.  Fixtures and hooks are in conftest.py."""

from __future__ import annotations

import os
import random
import select
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import pytest

REPO = Path(__file__).resolve().parents[1]
#: The U trap shipped in the package, and ``dpp navigate``'s arguments for its run from
#: (24, 24) to (24, 3), which many tests make.
U_TRAP = REPO / "src" / "dplusplus" / "world" / "data" / "u_trap.txt"
U_TRAP_RUN = ("navigate", str(U_TRAP), "--start", "24,24", "--goal", "24,3")
#: The paper's Fig. 20 maze shipped in the package: the world of ``drive_argv``'s and
#: ``robot_sim_argv``'s run by default.
MAZE = REPO / "src" / "dplusplus" / "world" / "data" / "fig20_maze.txt"
#: The few Moving AI files in the repository (tests/data/movingai/PROVENANCE.md): every
#: test but those of the full set reads these, so the default suite needs nothing else.
BUNDLED_MOVINGAI = REPO / "tests" / "data" / "movingai"
#: Why the tests of the full set are skipped when it is not there.
FULL_SET_MISSING = (
    "needs the full Moving AI set: set DPP_MOVINGAI to its folder (to get it: bash scripts/get-movingai.sh)"
)

# `dpp navigate --json` fields: the run's, then those of the worlds with moving objects.
NAV_FIELDS = {
    "status",
    "algo",
    "start",
    "goal",
    "trajectory",
    "steps",
    "length",
    "expanded_total",
    "first_move_s",
    "cycle_s",
    "sim_time_s",
    "collisions",
    "object_collisions",
    "waits",
    "give_way_steps",
    "min_clearance",
    "actions",
}


#: How long a ``dpp`` child may take by default: generous for a loaded machine; a hang or a
#: blow-up still ends here.
DPP_TIMEOUT_S = 120.0


def _full_set() -> Path | None:
    from dplusplus.bench.common import movingai_dir  # the package's one rule

    return movingai_dir()


#: The full Moving AI set: the folder ``$DPP_MOVINGAI`` names when the tests start, else None.
FULL_MOVINGAI = _full_set()


def full_movingai_dir() -> Path | None:
    """The full Moving AI set (``$DPP_MOVINGAI`` as the run started), else None."""
    return FULL_MOVINGAI


def full_movingai() -> Path:
    """The full Moving AI set; skips the calling test (FULL_SET_MISSING) when it is not there."""
    if FULL_MOVINGAI is None:
        pytest.skip(FULL_SET_MISSING)
    return FULL_MOVINGAI


#: For ``@needs_full_set``: tests that read the full set itself, not only the bundled files.
needs_full_set = pytest.mark.skipif(FULL_MOVINGAI is None, reason=FULL_SET_MISSING)


def subprocess_env() -> dict:
    """The environment for a ``python -m dplusplus.cli`` child: this checkout's sources,
    no DPP_DEBUG (its tracebacks would change what the tests read)."""
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    env.pop("DPP_DEBUG", None)
    return env


def run_dpp(*argv: str, timeout: float = DPP_TIMEOUT_S) -> subprocess.CompletedProcess:
    """Run ``dpp ARGV`` in a child process and capture its output; a hang ends at ``timeout``."""
    return subprocess.run(
        [sys.executable, "-m", "dplusplus.cli", *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=subprocess_env(),
        check=False,
    )


def spawn_dpp(*argv: str, stdout: int = subprocess.PIPE) -> subprocess.Popen:
    """Start ``dpp ARGV`` in a child process (this checkout's sources, :func:`subprocess_env`),
    its standard error and, by default, its standard output piped as text."""
    return subprocess.Popen(
        [sys.executable, "-m", "dplusplus.cli", *argv],
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
        env=subprocess_env(),
    )


def drive_argv(
    port: str,
    *extra: str,
    size: str = "7x6",
    start: str = "0,0",
    heading: str = "E",
    goal: str = "6,5",
    run: bool = True,
) -> list[str]:
    """``dpp drive``'s arguments over ``port``, by default for the Fig. 20 run (the 7x6 maze,
    (0, 0) facing E to (6, 5)); with ``run``, D++ R = 3 and ``--json`` (the refusals, which
    stop before any run, leave them out); then ``extra``."""
    argv = ["drive", "--port", port, "--size", size, "--start", start, "--heading", heading, "--goal", goal]
    return [*argv, *(("--range", "3", "--json") if run else ()), *extra]


def robot_sim_argv(
    *extra: str, world: str | Path = MAZE, start: str = "0,0", heading: str = "E"
) -> list[str]:
    """``dpp robot-sim``'s arguments for a robot on ``world`` at ``start`` facing ``heading``, by
    default the Fig. 20 run's (the 7x6 maze, (0, 0) facing E, as ``drive_argv``); then ``extra``
    (the line: ``--pty``, ``--listen``; the body, faults and so on)."""
    return ["robot-sim", str(world), "--start", start, "--heading", heading, *extra]


def start_robot_sim(procs: list, *argv: str, timeout: float = DPP_TIMEOUT_S) -> tuple[subprocess.Popen, str]:
    """Start ``dpp ARGV`` (``robot_sim_argv(...)``; added to ``procs``, the fixture that kills it
    after the test) and wait for the first line it prints, its line's address: the process and
    that address."""
    p = spawn_dpp(*argv)
    procs.append(p)
    ready, _, _ = select.select([p.stdout], [], [], timeout)
    assert ready, "robot-sim printed nothing"
    return p, p.stdout.readline().strip()


def wait_until(predicate: Callable[[], object], timeout: float, what: str, interval: float = 0.01) -> None:
    """Poll ``predicate`` until it is true; after ``timeout`` s fail, naming ``what`` was awaited
    (at the caller's line)."""
    __tracebackhide__ = True
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() >= end:
            pytest.fail(f"waited {timeout:g} s for {what}")
        time.sleep(interval)


class FirmwareLine:
    """The host's stream to a robot's firmware on a fake clock, through a faulty line at
    9,600 baud (``spec`` as ``dpp robot-sim --faults``; empty: a perfect line)."""

    def __init__(self, fw, clock, spec: str = "", seed: int = 0) -> None:
        from dplusplus.link import FaultyLink

        self.fw, self.clock = fw, clock
        self.line = FaultyLink(spec, seed, baud=9600)

    def write(self, data: bytes) -> None:
        self.line.a_to_b.push(data, self.clock())

    def read(self, timeout: float) -> bytes:
        end = self.clock() + max(timeout, 0.002)
        while True:
            now = self.clock()
            data = self.line.a_to_b.pull(now)
            if data:
                self.fw.receive(data, now)
            self.fw.poll(now)
            self.line.b_to_a.push(self.fw.data_to_send(), now)
            out = self.line.b_to_a.pull(now)
            if out or now >= end:
                return out
            self.clock.advance(0.002)


class RunningMonitor(NamedTuple):
    """A ``dpp monitor`` child process, once it printed its URL."""

    proc: subprocess.Popen
    url: str
    port: int


def start_monitor(procs: list, *args: str) -> RunningMonitor:
    """Start ``dpp monitor --port 0 ARGS`` (added to ``procs``, the fixture that kills it after
    the test) and wait for the URL it prints first; its port is the one the system gave."""
    p = spawn_dpp("monitor", "--port", "0", *args)
    procs.append(p)
    url = p.stdout.readline().strip() if p.stdout is not None else ""
    assert url.startswith("http://127.0.0.1:") and url.endswith("/"), (
        url,
        p.stderr.read() if p.poll() is not None and p.stderr is not None else "",
    )
    return RunningMonitor(p, url, int(url.rsplit(":", 1)[1].strip("/")))


def maze_host(*observers, poses=None):
    """A ``dpp drive`` host (with its occupancy evidence) over the in-process firmware line to
    a whole-cell body on the paper's maze, (0, 0) to (6, 5); ``poses(body)``: what a body
    simulated in process tells of the robot's true pose and estimate (none by default)."""
    from dplusplus.link import FakeClock, Heading
    from dplusplus.planners.registry import make_planner
    from dplusplus.robot.firmware import Firmware
    from dplusplus.robot.grid_body import GridBody
    from dplusplus.system.host import Host
    from dplusplus.world.io import data_path, load_map

    grid = load_map(data_path("fig20_maze.txt"))
    clock = FakeClock()
    body = GridBody(grid, 0, 0, Heading.E, turn_s=0.05, forward_s=0.05)
    fw = Firmware(body, 0, 0, Heading.E)
    planner = make_planner("dpp", detective_range=3, connectivity=4)
    return Host(
        FirmwareLine(fw, clock),
        (grid.width, grid.height),
        (0, 0),
        (6, 5),
        "E",
        planner,
        clock=clock,
        observers=list(observers),
        poses=None if poses is None else lambda: poses(body),
    )


def drifting_poses(body):
    """A whole-cell body's pose as the truth, and an estimate a little off it."""
    yaw = {"E": 0.0, "N": 90.0, "W": 180.0, "S": -90.0}[body.heading.name]
    return (body.x + 0.5, body.y + 0.5, yaw), (body.x + 0.62, body.y + 0.41, yaw + 1.5)


class LinkBench:
    """A host link and a robot's firmware on ``body`` joined by a perfect in-memory line,
    on a fake clock."""

    def __init__(self, body, x: int, y: int, heading, **firmware_kw) -> None:
        from dplusplus.link import FakeClock, HostLink
        from dplusplus.robot.firmware import Firmware

        self.clock = FakeClock()
        self.body = body
        self.fw = Firmware(body, x, y, heading, **firmware_kw)
        self.host = HostLink(9600, keepalive=0.2)  # feeds the watchdog
        self.host.hello(0.0)
        self.pump(lambda: self.host.ready)

    def pump(self, done, limit: float = 30.0, dt: float = 0.01) -> None:
        end = self.clock() + limit
        while not done():
            now = self.clock()
            data = self.host.data_to_send()
            if data:
                self.fw.receive(data, now)
            self.fw.poll(now)
            data = self.fw.data_to_send()
            if data:
                self.host.receive(data, now)
            self.host.poll(now)
            assert now < end, "nothing settled"
            self.clock.advance(dt)

    def command(self, op):
        """Send one command; its ACK status once the host has it."""
        from dplusplus.link import Cmd

        seq = self.host.send_command(Cmd(op, 1), self.clock())
        self.pump(lambda: self.host.pending is None)
        assert self.host.log[-1][0] == seq
        return self.host.log[-1][2]

    def idle(self) -> None:
        from dplusplus.link import RobotState

        self.pump(lambda: self.fw.state == RobotState.IDLE)


# -- optional extras ---------------------------------------------------------------
def needs_extra(extra: str, *modules: str) -> None:
    """Skip the calling test (or, at module level, the module) unless ``extra``'s packages
    (``modules``, default all of them) can be imported; the reason names the extra."""
    __tracebackhide__ = True  # the skip is reported at the caller's line, not this one
    from dplusplus.extras import EXTRAS

    for module in modules or EXTRAS[extra]:
        pytest.importorskip(module, reason=f"needs the {extra} extra ({module} is not installed)")


# -- DDS domains -------------------------------------------------------------------
_DOMAINS_GIVEN: set[int] = set()


def fresh_domain() -> int:
    """A ROS domain id (1..199, so every port stays below 65536) that no other test in this
    process had: Cyclone allows one configured Domain per id in a process, and
    ``dplusplus.ros.participant`` keeps the ones it made."""
    from dplusplus.ros import participant

    free = sorted(set(range(1, 200)) - _DOMAINS_GIVEN - set(participant._domains))
    if not free:
        pytest.fail("every DDS domain id of 1..199 is already used in this test process")
    d = random.SystemRandom().choice(free)
    _DOMAINS_GIVEN.add(d)
    return d


class Recorder:
    """Wraps a planner and keeps every Decision it returns."""

    def __init__(self, planner):
        self.inner = planner
        self.decisions = []
        self.name = planner.name
        self.connectivity = planner.connectivity
        self.detective_range = planner.detective_range

    @property
    def old_mask(self):
        return self.inner.old_mask

    def reset(self, width, height, start, goal):
        self.inner.reset(width, height, start, goal)

    def decide(self, knowledge, robot, changed=None):
        d = self.inner.decide(knowledge, robot, changed)
        self.decisions.append(d)
        return d
