"""A robot body in process (``dpp navigate --robot physics``): the host's own loop against
the firmware over an in-memory line on a simulated clock."""

from __future__ import annotations

import importlib.util
import json
import sys

import numpy as np
import pytest

from dplusplus.cli import main
from dplusplus.link import FakeClock, Heading
from dplusplus.planners.base import Decision, PlannerBase, Status
from dplusplus.planners.registry import make_planner
from dplusplus.robot.firmware import Firmware
from dplusplus.robot.grid_body import GridBody
from dplusplus.sensing.registry import make_sensor
from dplusplus.simulation.navigate import navigate
from dplusplus.system.embodied import LocalLine, make_body, run_embodied
from dplusplus.system.host import Host
from dplusplus.world.grid import Grid
from dplusplus.world.io import data_path, load_map
from dplusplus.world.motion import DiffDrive
from helpers import FirmwareLine, needs_extra

MAZE = str(data_path("fig20_maze.txt"))
START, GOAL = (0, 0), (6, 5)
HAS_PHYSICS = (
    importlib.util.find_spec("mujoco") is not None
    and importlib.util.find_spec("dplusplus.physics") is not None
)


def dpp3():
    return make_planner("dpp", detective_range=3, connectivity=4)


def test_grid_body_in_process_is_drive_against_robot_sim():
    grid = load_map(MAZE)
    r = run_embodied(grid, START, GOAL, dpp3(), body="grid")
    assert r.status == "reached" and r.collisions == 0
    # the host over a serial-speed line to the same firmware and body
    clock = FakeClock()
    body = GridBody(grid, *START, Heading.E)
    fw = Firmware(body, *START, Heading.E)
    wired = Host(FirmwareLine(fw, clock), (7, 6), START, GOAL, "E", dpp3(), clock=clock).run()
    assert r.trajectory.tolist() == wired.trajectory.tolist()
    assert r.actions == wired.actions
    assert [c[1:] for c in r.commands] == [c[1:] for c in wired.commands]
    # and navigate's diffdrive robot with the ir sensor, which dpp drive equals (test_drive)
    n = navigate(grid, START, GOAL, dpp3(), make_sensor("ir", 3, 0), robot=DiffDrive())
    assert r.trajectory.tolist() == n.trajectory.tolist() and r.actions == n.actions
    # the robot's time is its motions' (0.6 s forward, 0.5 s a turn), not the line's
    assert r.sim_time_s == pytest.approx(n.sim_time_s, abs=0.05)
    assert wired.sim_time_s > r.sim_time_s


def test_true_trajectory_is_sampled_per_command_in_metres():
    r = run_embodied(load_map(MAZE), START, GOAL, dpp3(), body="grid")
    j = r.to_json()
    tt = j["true_trajectory"]
    motions = [c for c in r.commands if c[1] != "STOP"]
    assert len(tt) == len(motions) + 1 == len(r.actions) + 1
    assert tt[0] == [0.15, -0.15, 0.0]  # cell (0, 0)'s centre, facing east
    x, y = j["trajectory"][-1]
    assert tt[-1][:2] == pytest.approx([(x + 0.5) * 0.3, -(y + 0.5) * 0.3])
    assert j["pose_error_max"] == {"m": 0.0, "deg": 0.0} and j["pose_error_final"]["m"] == 0.0
    assert j["body"] == "grid" and j["contacts"] == {}
    assert j["robot"]["cell"] == [6, 5]
    for key in ("status", "trajectory", "steps", "length", "actions", "sim_time_s", "collisions"):
        assert key in j


def test_local_line_lets_time_pass_only_when_read():
    grid = load_map(MAZE)
    clock = FakeClock()
    fw = Firmware(GridBody(grid, 0, 0, Heading.E), 0, 0, Heading.E)
    line = LocalLine(fw, clock)
    assert clock() == 0.0
    out = line.read(0.3)  # the firmware's first REPORT is due at once
    assert out and clock() == 0.0
    assert line.read(0.1) == b"" and clock() == pytest.approx(0.1)
    line.read(1.0)  # the next periodic REPORT (every 0.25 s)
    assert clock() == pytest.approx(0.25)


class WaitThenGo(PlannerBase):
    """WAITs ``n`` times, then walks east along row 0."""

    name = "wait-then-go"
    connectivity = 4
    detective_range = 1

    def __init__(self, n: int) -> None:
        self.n = n

    def reset(self, width, height, start, goal) -> None:
        pass

    def decide(self, knowledge, here, changed) -> Decision:
        if self.n > 0:
            self.n -= 1
            return Decision(move=None, status=Status.WAIT)
        return Decision(move=(here[0] + 1, here[1]), status=Status.MOVE)


def test_a_wait_lets_time_pass_and_the_run_goes_on():
    grid = Grid.empty(4, 1)
    r = run_embodied(grid, (0, 0), (3, 0), WaitThenGo(3), body="grid", wait_s=0.1)
    assert r.status == "reached" and r.waits == 3
    assert r.actions == ["wait"] * 3 + ["forward"] * 3
    assert r.sim_time_s == pytest.approx(3 * 0.1 + 3 * 0.6, abs=0.05)


def test_a_beam_past_the_edge_of_the_map_saw_nothing_on_it():
    from dplusplus.sensing.ir import PAPER_BEAMS, IRSensor
    from dplusplus.system.host import off_the_map

    ir = IRSensor(PAPER_BEAMS, cell_cm=30.0)
    # at (5, 1) facing east on a 7x3 map: the edge is 45 cm ahead of the cell's centre
    readings = [44.8, 63.4, 30.0, float("inf"), float("nan"), 15.0]
    got = off_the_map(ir, (5, 1), 0.0, readings, (7, 3), 3.0)
    assert got[0] == float("inf")  # 44.8 + 3 cm ends past x = 7 cells
    assert got[1] == float("inf")  # 45 degrees left, out through the top
    assert got[2] == 30.0 and got[5] == 15.0  # both end on the map
    assert got[3] == float("inf") and got[4] != got[4]
    assert off_the_map(ir, (5, 1), 0.0, readings, (9, 3), 3.0)[0] == 44.8


def test_grid_body_has_no_moving_objects():
    from dplusplus.world.objects import MovingObject

    with pytest.raises(ValueError, match="no moving objects"):
        make_body("grid", Grid.empty(4, 4), 0, 0, Heading.E, objects=[MovingObject((2, 2))])


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def errors_of(err: str) -> list[str]:
    return [line for line in err.splitlines() if not line.startswith("dpp: compiling")]


def test_physics_without_mujoco_is_one_line_naming_the_extra(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    for name in [m for m in sys.modules if m.startswith("dplusplus.physics")]:
        monkeypatch.delitem(sys.modules, name)
    code, out, err = run(capsys, "navigate", "--scenario", "paper-robot-maze", "--robot", "physics")
    lines = errors_of(err)
    assert code == 2 and out == "" and len(lines) == 1, err
    assert lines[0].startswith("dpp: error: ") and "needs the physics extra" in lines[0]
    assert "pip install -e '.[physics]'" in lines[0]


@pytest.mark.physics
def test_physics_refuses_another_sensor_and_map_given_planners(capsys):
    needs_extra("physics", "mujoco")  # without it, that is what the command line says first
    code, _, err = run(
        capsys, "navigate", "--scenario", "paper-robot-maze", "--robot", "physics", "--sensor", "window"
    )
    assert code == 2 and "its own IR rangers" in errors_of(err)[0]
    code, _, err = run(
        capsys, "navigate", "--scenario", "paper-robot-maze", "--robot", "physics", "--algo", "astar"
    )
    assert code == 2 and "needs the whole map" in errors_of(err)[0]


# -- the physics body (MuJoCo) ---------------------------------------------------


@pytest.mark.physics
@pytest.mark.skipif(not HAS_PHYSICS, reason="needs the physics extra (mujoco is not installed)")
def test_physics_maze_reaches_without_collisions(capsys):
    code, out, err = run(capsys, "navigate", "--scenario", "paper-robot-maze", "--robot", "physics", "--json")
    assert code == 0, err
    j = json.loads(out)
    assert j["status"] == "reached" and j["collisions"] == 0
    assert j["trajectory"][-1] == [6, 5] and j["robot"]["cell"] == [6, 5]
    assert len(j["true_trajectory"]) >= len(j["actions"]) + 1
    x_m, y_m, _ = j["true_trajectory"][-1]
    assert abs(x_m - 6.5 * 0.3) < 0.1 and abs(y_m + 5.5 * 0.3) < 0.1  # within the goal cell
    assert j["pose_error_max"]["m"] < 0.15
    assert set(j["contacts"]) >= {"robot", "object"} and j["contacts"]["robot"] == 0


@pytest.mark.physics
@pytest.mark.skipif(not HAS_PHYSICS, reason="needs the physics extra (mujoco is not installed)")
def test_physics_learns_only_what_is_true_and_repeats_itself(tmp_path):
    """Off its cells' centres by millimetres, in a walled room: no maze cell learnt wrong, and
    the same inputs give the same run twice."""
    grid = load_map(MAZE)
    runs = [
        run_embodied(
            grid, START, GOAL, make_planner("dpp", detective_range=3, connectivity=4), body="physics"
        )
        for _ in range(2)
    ]
    r = runs[0]
    assert r.status == "reached" and r.collisions == 0
    known = r.knowledge != 2
    assert known.sum() > 20
    assert (r.knowledge[known] == grid.state[known]).all()
    assert r.body.pose_error_max[0] > 0  # it does drift, a little
    assert runs[1].body.true_trajectory == r.body.true_trajectory
    assert runs[1].trajectory.tolist() == r.trajectory.tolist()
    # a longer drive, centimetres off: a cell or so in a hundred learnt wrong, no contact
    trap = load_map(str(data_path("u_trap.txt")))
    t = run_embodied(
        trap, (24, 24), (24, 3), make_planner("dpp", detective_range=3, connectivity=4), body="physics"
    )
    known = t.knowledge != 2
    assert t.status == "reached" and t.collisions == 0 and t.body.pose_error_max[0] > 0.01
    wrong = int((t.knowledge[known] != trap.state[known]).sum())
    assert wrong <= 0.01 * known.sum()


@pytest.mark.physics
@pytest.mark.skipif(not HAS_PHYSICS, reason="needs the physics extra (mujoco is not installed)")
def test_physics_dynamic_scenario_reaches(capsys):
    code, out, err = run(
        capsys, "navigate", "--scenario", "paper-robot-dynamic", "--robot", "physics", "--json"
    )
    assert code == 0, err
    j = json.loads(out)
    assert j["status"] == "reached" and j["collisions"] == 0 and j["object_collisions"] == 0


def test_paper_section_sets_the_grid_beside_the_physical_robot(tmp_path):
    from dplusplus.report.paper import Run, _physics_available, physical

    sec = physical(Run(tmp_path, True))
    rows = sec.facts["rows"]
    robots = {r["robot"] for r in rows}
    assert robots == ({"diffdrive", "physics"} if _physics_available() else {"diffdrive"})
    assert sec.facts["physics"] == _physics_available()
    grid = {r["key"]: r for r in rows if r["robot"] == "diffdrive"}
    assert set(grid) == {"fig22", "fig23", "fig24", "fig27"}
    assert all(r["status"] == "reached" and r["collisions"] == 0 for r in grid.values())
    assert grid["fig24"]["moves"] <= grid["fig23"]["moves"]
    phys = [r for r in rows if r["robot"] == "physics"]
    assert all(r["status"] == "reached" and r["collisions"] == 0 for r in phys)
    for r in phys:  # the same path as the grid's, seen from a wheeled body
        assert r["trajectory"] == grid[r["key"]]["trajectory"]
        assert r["time_s"] > grid[r["key"]]["time_s"] and r["pose_error_max_m"] > 0
    text = "\n".join(sec.lines)
    assert "| Fig. 24 | grid | yes |" in text
    assert ("Not run: MuJoCo" in text) != _physics_available()


def test_an_embodied_run_records_and_shows_the_true_map_and_takes_no_edits(tmp_path):
    needs_extra("record", "rosbags", "mcap")
    from dplusplus.monitor.encode import FrameEncoder, decode_tile
    from dplusplus.monitor.feed import PACE_CONTROLS, MonitorFeed
    from dplusplus.ros import Recorder, read_frames

    grid = load_map(MAZE)
    sent: list[dict] = []

    class Socket:  # a monitor that takes every message and sends no command
        def send(self, text):
            sent.append(json.loads(text))

        def recv(self, timeout=None):
            raise TimeoutError

        def close(self):
            pass

    feed = MonitorFeed("1", speed=2000.0)
    feed._ws = Socket()
    shown: list = []
    path = tmp_path / "embodied.mcap"
    with Recorder(path) as rec:
        r = run_embodied(
            grid,
            START,
            GOAL,
            dpp3(),
            body="grid",
            observers=[
                rec,
                feed,
                lambda sim, frame: shown.append(FrameEncoder().run_messages(sim, "navigate")),
            ],
        )
        rec.finish(r.status)
    assert r.status == "reached"
    assert np.array_equal(np.array(list(read_frames(path))[-1]["true_map"]), grid.state)
    run, *tiles = shown[0]
    assert run["truth"] == "tiles" and grid.state.any()
    assert np.array_equal(np.vstack([decode_tile(t, (grid.width, grid.height)) for t in tiles]), grid.state)
    run = sent[0]
    assert run["type"] == "run" and run["truth"] == "tiles" and run["controls"] == list(PACE_CONTROLS)
    frames = [m for m in sent if m["type"] == "frame"]
    assert all(m.get("truth") in (None, []) for m in frames)  # the true map does not change
    feed._ws = Socket()
    feed._command(None, json.dumps({"type": "command", "command": {"type": "obstacle", "cell": [1, 1]}}))
    assert sent[-1]["type"] == "error" and "does not apply" in sent[-1]["error"]


def test_physics_takes_the_lookahead(capsys, monkeypatch):
    from dplusplus import cli
    from dplusplus.system import embodied

    got = {}

    def stop(grid, start, goal, planner, **kw):
        got["lookahead"] = planner.lookahead
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_require_extras", lambda a: None)  # runs without mujoco too
    monkeypatch.setattr(embodied, "require_body", lambda body: None)
    monkeypatch.setattr(embodied, "run_embodied", stop)
    run(
        capsys,
        "navigate",
        "--scenario",
        "paper-robot-maze",
        "--robot",
        "physics",
        "--algo",
        "lrta",
        "--lookahead",
        "7",
    )
    assert got == {"lookahead": 7}


def test_an_embodied_run_shows_its_progress_as_navigate_does(capsys, monkeypatch):
    import importlib

    monkeypatch.setattr(importlib.import_module("dplusplus.navigation.loop"), "PROGRESS_DELAY_S", 0.0)
    r = run_embodied(load_map(MAZE), START, GOAL, dpp3(), body="grid", progress=True)
    err = capsys.readouterr().err
    assert r.status == "reached" and "navigate: 0step" in err  # tqdm throttles the later counts
    run_embodied(load_map(MAZE), START, GOAL, dpp3(), body="grid", progress=False)
    assert capsys.readouterr().err == ""


def test_the_result_gives_the_body_s_own_collision_counts():
    """A body simulated in process knows what it hit: the result is built with its counts."""
    grid = load_map(MAZE)

    def make(kind, grid, x, y, heading, **kwargs):
        body = make_body(kind, grid, x, y, heading, **kwargs)
        body.collisions = 4  # as if it had hit something the host never heard of
        body.contacts = {"robot": 4, "object": 2}
        return body

    r = run_embodied(grid, START, GOAL, dpp3(), body="grid", make=make)
    j = r.to_json()
    assert r.status == "reached" and (j["collisions"], j["object_collisions"]) == (4, 2)


def test_a_body_in_process_whose_account_jumps_ends_pose_conflict_with_its_reason(monkeypatch):
    """``run_embodied`` hands the reason of a ``pose_conflict`` to its caller, as ``drive`` does."""
    import dplusplus.system.embodied as embodied
    from dplusplus.link import Op
    from dplusplus.robot.firmware import STEP

    class Jumping(Firmware):
        def _complete(self, op):
            made = super()._complete(op)
            if op == Op.FORWARD:
                dx, dy = STEP[self.heading]
                self.x, self.y = self.x + dx, self.y + dy  # two cells for one
            return made

    monkeypatch.setattr(embodied, "Firmware", Jumping)
    reasons: list[str] = []
    r = run_embodied(load_map(MAZE), START, GOAL, dpp3(), on_conflict=reasons.append)
    assert r.status is Status.POSE_CONFLICT
    assert len(reasons) == 1 and "after forward from (0, 0) facing " in reasons[0], reasons
