"""``--knowledge-out`` / ``--knowledge-in``: the robot's learned map saved after a run and
loaded as the starting knowledge of the next (``navigate`` and ``drive``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dplusplus.cli import main
from dplusplus.link import FakeClock, Heading
from dplusplus.planners.base import Problem
from dplusplus.planners.optimal import GridSearch
from dplusplus.planners.registry import make_planner
from dplusplus.robot.firmware import Firmware
from dplusplus.robot.grid_body import GridBody
from dplusplus.sensing.registry import make_sensor
from dplusplus.simulation.knowledge_file import load_knowledge, save_knowledge
from dplusplus.simulation.navigate import navigate
from dplusplus.system.embodied import LocalLine
from dplusplus.system.host import Host
from dplusplus.world.grid import BLOCKED, FREE, UNKNOWN, Grid
from dplusplus.world.io import data_path, load_map
from dplusplus.world.motion import DiffDrive
from helpers import drive_argv

MAZE = str(data_path("fig20_maze.txt"))
TRAP = str(data_path("u_trap.txt"))


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def errors_of(err: str) -> list[str]:
    return [line for line in err.splitlines() if not line.startswith("dpp: compiling")]


def nav_json(capsys, *argv: str) -> dict:
    code, out, err = run(capsys, "navigate", *argv, "--json")
    assert code == 0, err
    return json.loads(out)


def optimal_4(path: str, start, goal) -> float:
    return GridSearch("astar", connectivity=4).plan(Problem(load_map(path), start, goal)).length


def test_round_trip_keeps_free_blocked_and_unknown(tmp_path):
    state = np.full((6, 7), UNKNOWN, dtype=np.uint8)
    state[0, :4] = FREE
    state[2, 1:3] = BLOCKED
    state[5, 6] = BLOCKED
    written = save_knowledge(state, tmp_path / "k.yaml")
    assert written == tmp_path / "k.yaml" and (tmp_path / "k.pgm").is_file()
    back = load_knowledge(written, 7, 6)
    assert np.array_equal(back.state, state)
    assert back.resolution == pytest.approx(0.3)


def test_second_maze_run_takes_the_shortest_path(capsys, tmp_path):
    """Fig. 24: the map learnt at R = 20 given to the next run: no longer, and the optimum."""
    k = tmp_path / "fig23.yaml"
    opts = ["--scenario", "paper-robot-maze", "--range", "20"]
    first = nav_json(capsys, *opts, "--knowledge-out", str(k))
    learnt = load_knowledge(k, 7, 6).state
    assert np.array_equal(learnt, np.array(first_knowledge(first["trajectory"])))
    second = nav_json(capsys, *opts, "--knowledge-in", str(k))
    assert first["status"] == second["status"] == "reached"
    assert second["length"] <= first["length"]
    assert second["length"] == optimal_4(MAZE, (0, 0), (6, 5))


def first_knowledge(trajectory: list) -> np.ndarray:
    """What the first maze run knows at its end, recomputed in process (same inputs)."""
    grid = load_map(MAZE)
    r = navigate(
        grid,
        (0, 0),
        (6, 5),
        make_planner("dpp", detective_range=20, connectivity=4),
        make_sensor("ir", 20, 0),
        robot=DiffDrive(),
    )
    assert r.trajectory.tolist() == trajectory
    k = r.knowledge.copy()
    xs, ys = r.trajectory.T
    assert (k[ys, xs] != BLOCKED).all()
    k[ys, xs] = FREE  # where it stood (its start: no sensor reports it)
    return k


def test_knowledge_shortens_a_trap_run_and_unknown_cells_stay_unknown(capsys, tmp_path):
    k = tmp_path / "trap.yaml"
    opts = [
        TRAP,
        "--start",
        "24,24",
        "--goal",
        "24,3",
        "--robot",
        "diffdrive",
        "--sensor",
        "ir",
        "--range",
        "3",
    ]
    first = nav_json(capsys, *opts, "--knowledge-out", str(k))
    learnt = load_knowledge(k, 48, 40).state
    assert (learnt == UNKNOWN).any() and (learnt == BLOCKED).any()  # the sensors saw a part
    second = nav_json(capsys, *opts, "--knowledge-in", str(k))
    assert first["status"] == second["status"] == "reached"
    assert second["steps"] < first["steps"]
    assert second["length"] >= optimal_4(TRAP, (24, 24), (24, 3))


def test_a_full_map_as_knowledge_is_a_robot_given_the_map(capsys):
    """Any map the reader reads is knowledge: the true map itself means nothing is unknown."""
    got = nav_json(
        capsys,
        TRAP,
        "--start",
        "24,24",
        "--goal",
        "24,3",
        "--robot",
        "diffdrive",
        "--sensor",
        "ir",
        "--range",
        "3",
        "--knowledge-in",
        TRAP,
    )
    grid = load_map(TRAP)
    want = navigate(
        grid,
        (24, 24),
        (24, 3),
        make_planner("dpp", detective_range=3, connectivity=4),
        make_sensor("ir", 3, 0),
        robot=DiffDrive(),
        knowledge=grid,
    )
    assert got["trajectory"] == want.trajectory.tolist()
    first = nav_json(
        capsys,
        TRAP,
        "--start",
        "24,24",
        "--goal",
        "24,3",
        "--robot",
        "diffdrive",
        "--sensor",
        "ir",
        "--range",
        "3",
    )
    assert got["steps"] < first["steps"]


def test_drive_host_uses_the_knowledge_as_navigate_does(tmp_path):
    """The host (``dpp drive``) given the learnt map plans as ``navigate`` given it."""
    grid = load_map(TRAP)
    start, goal = (24, 24), (24, 3)
    first = navigate(
        grid,
        start,
        goal,
        make_planner("dpp", detective_range=3, connectivity=4),
        make_sensor("ir", 3, 0),
        robot=DiffDrive(),
    )
    save_knowledge(first.knowledge, tmp_path / "k.yaml")
    knowledge = load_knowledge(tmp_path / "k.yaml", 48, 40)
    want = navigate(
        grid,
        start,
        goal,
        make_planner("dpp", detective_range=3, connectivity=4),
        make_sensor("ir", 3, 0),
        robot=DiffDrive(),
        knowledge=knowledge,
    )
    clock = FakeClock()
    body = GridBody(grid, *start, Heading.E)
    fw = Firmware(body, *start, Heading.E)
    host = Host(
        LocalLine(fw, clock),
        (48, 40),
        start,
        goal,
        "E",
        make_planner("dpp", detective_range=3, connectivity=4),
        clock=clock,
        knowledge=knowledge,
    )
    got = host.run()
    assert got.status == want.status == "reached"
    assert got.trajectory.tolist() == want.trajectory.tolist()
    assert got.steps < first.steps and body.collisions == 0


def test_bad_knowledge_files_are_one_line_exit_2(capsys, tmp_path):
    maze = [MAZE, "--start", "0,0", "--goal", "6,5", "--robot", "diffdrive", "--sensor", "ir"]
    small = tmp_path / "small.yaml"
    save_knowledge(np.zeros((5, 5), dtype=np.uint8), small)
    bad = tmp_path / "bad.txt"
    bad.write_text("..x\n...\n")
    cases = [
        (["--knowledge-in", str(small)], "the knowledge is 5x5 cells, the map 7x6"),
        (["--knowledge-in", str(tmp_path / "none.yaml")], "none.yaml"),
        (["--knowledge-in", str(bad)], "bad.txt"),
        (["--knowledge-out", str(tmp_path / "k.txt")], "name it *.yaml"),
        (["--knowledge-out", str(tmp_path / "no" / "k.yaml")], "no such folder"),
    ]
    for extra, needle in cases:
        code, out, err = run(capsys, "navigate", *maze, *extra)
        lines = errors_of(err)
        assert code == 2 and len(lines) == 1 and needle in lines[0], (extra, err)
        assert out == ""
    assert not (tmp_path / "k.txt").exists()
    # drive checks it before it opens the port (which does not exist here)
    code, _, err = run(capsys, *drive_argv("/dev/no-such-tty", "--knowledge-in", str(small), run=False))
    assert code == 2 and "the knowledge is 5x5 cells, the map 7x6" in errors_of(err)[0]
    code, _, err = run(capsys, *drive_argv("/dev/no-such-tty", "--knowledge-out", "k.png", run=False))
    assert code == 2 and "name it *.yaml" in errors_of(err)[0]


def test_navigate_api_refuses_knowledge_of_another_size():
    grid = load_map(MAZE)
    with pytest.raises(ValueError, match="the knowledge is 3x3 cells, the map 7x6"):
        navigate(grid, (0, 0), (6, 5), make_planner("dpp", detective_range=3), knowledge=Grid.empty(3, 3))


@pytest.mark.slow
def test_drive_saves_and_loads_knowledge_over_the_link(procs, tmp_path):
    """``dpp drive --knowledge-out`` against ``dpp robot-sim``, then ``--knowledge-in``."""
    from helpers import robot_sim_argv, run_dpp, start_robot_sim

    def robot() -> str:
        fast = ("--turn-s", "0.02", "--forward-s", "0.02", "--pty")
        return start_robot_sim(procs, *robot_sim_argv(*fast, world=TRAP, start="24,24"), timeout=90)[1]

    k = tmp_path / "k.yaml"
    runs = []
    for extra in (["--knowledge-out", str(k)], ["--knowledge-in", str(k)]):
        argv = drive_argv(robot(), "--baud", "115200", *extra, size="48x40", start="24,24", goal="24,3")
        d = run_dpp(*argv, timeout=300)
        assert d.returncode == 0, d.stderr
        runs.append(json.loads(d.stdout))
        if len(runs) == 1:
            learnt = load_knowledge(k, 48, 40).state
            xs, ys = np.array(runs[0]["trajectory"]).T
            assert (learnt[ys, xs] == FREE).all()
            known = learnt != UNKNOWN
            assert (learnt[known] == load_map(TRAP).state[known]).all()
    assert runs[0]["status"] == runs[1]["status"] == "reached"
    assert runs[1]["steps"] < runs[0]["steps"]
