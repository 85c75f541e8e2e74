"""``dpp robot-sim --body physics`` and ``dpp bench physics`` as a user meets them."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest

from dplusplus.world.io import data_path
from helpers import drive_argv, robot_sim_argv, run_dpp, start_robot_sim, subprocess_env

MAZE = str(data_path("fig20_maze.txt"))
TIMEOUT_S = 60
# A child that cannot import mujoco, whatever is installed.
NO_MUJOCO = (
    "import sys; sys.modules['mujoco'] = None; from dplusplus.cli import main; sys.exit(main(sys.argv[1:]))"
)


def _no_mujoco(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", NO_MUJOCO, *argv],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        env=subprocess_env(),
        check=False,
    )


def _one_line(p: subprocess.CompletedProcess) -> str:
    lines = [x for x in p.stderr.splitlines() if not x.startswith("dpp: compiling")]
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    return lines[0]


def test_without_mujoco_the_physics_body_is_one_line_naming_the_extra():
    p = _no_mujoco("robot-sim", MAZE, "--start", "0,0", "--heading", "E", "--pty", "--body", "physics")
    assert p.returncode == 2 and p.stdout == ""
    assert "needs the physics extra" in _one_line(p) and "pip install -e '.[physics]'" in _one_line(p)
    p = _no_mujoco("bench", "physics", "--out", "/nonexistent-never-written")
    assert p.returncode == 2 and "pip install -e '.[physics]'" in _one_line(p)


def test_grid_stays_the_default_body_and_imports_no_mujoco():
    code = "import sys; import dplusplus.system.sim, dplusplus.cli; print('mujoco' in sys.modules)"
    p = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        env=subprocess_env(),
        check=False,
    )
    assert p.stdout.strip() == "False", p.stderr
    p = run_dpp("robot-sim", "--help", timeout=TIMEOUT_S)
    assert "--body {grid,physics}" in p.stdout


@pytest.mark.slow
@pytest.mark.physics
def test_robot_sim_with_the_physics_body_serves_dpp_drive(procs, tmp_path):
    pytest.importorskip("mujoco", reason="needs the physics extra (mujoco is not installed)")
    # An open floor: the route is straight whatever millimetres the readings are off by
    # (in a maze they can write phantom walls; docs/physics.md, "What a host should expect").
    floor = tmp_path / "floor.txt"
    floor.write_text("......\n" * 3)
    robot, url = start_robot_sim(
        procs,
        *robot_sim_argv("--listen", "127.0.0.1:0", "--body", "physics", world=floor, start="0,1"),
        timeout=TIMEOUT_S,
    )
    assert url.startswith("socket://"), robot.stderr.read()
    t0 = time.monotonic()
    drive = run_dpp(*drive_argv(url, size="6x3", start="0,1", goal="3,1"), timeout=TIMEOUT_S)
    wall = time.monotonic() - t0
    assert drive.returncode == 0, drive.stderr
    host = json.loads(drive.stdout)
    assert host["status"] == "reached" and host["actions"] == ["forward"] * 3
    robot.send_signal(signal.SIGTERM)
    out, err = robot.communicate(timeout=TIMEOUT_S)
    assert robot.returncode == 0 and "Traceback" not in err, err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["pose"]["cell"] == [3, 1] and summary["collisions"] == 0
    phys = summary["physics"]
    assert phys["contacts"] == {"robot": 0, "object": 0} and phys["motions"] == 3
    # The body followed the wall clock: three cells took physical time, within the run's time.
    assert 1.0 < phys["sim_time_s"] < wall + 1.0
    assert phys["pose_error"]["m"] < 0.02


@pytest.mark.slow
@pytest.mark.physics
def test_navigate_give_way_frees_the_dead_end_and_zero_reproduces_the_deadlock():
    pytest.importorskip("mujoco", reason="needs the physics extra (mujoco is not installed)")
    # Maze seed 5 (docs/physical-robot.md): an object walks into the dead end that holds the
    # goal (6, 5) as the robot reaches its mouth (6, 4), and waits for the robot to leave.
    argv = ("navigate", MAZE, "--start", "0,0", "--goal", "6,5", "--range", "3", "--robot", "physics")
    argv += ("--dynamic", "2", "--seed", "5", "--json")
    runs = {}
    for give_way in ("10", "0"):
        p = run_dpp(*argv, "--give-way", give_way, timeout=TIMEOUT_S)
        assert "Traceback" not in p.stderr, p.stderr
        runs[give_way] = (p.returncode, json.loads(p.stdout))
    code, given = runs["10"]
    assert code == 0 and given["status"] == "reached"
    # back to (5, 4), forward to (6, 4) again, then in: two give-way steps
    assert given["trajectory"][-4:] == [[6, 4], [5, 4], [6, 4], [6, 5]]
    assert given["give_way_steps"] == 2
    code, held = runs["0"]
    assert code == 3 and held["status"] == "unreachable" and held["give_way_steps"] == 0
    assert held["trajectory"][-1] == [6, 4] and held["waits"] >= given["waits"]
    # the default is 10: no option gives the same run
    p = run_dpp(*argv, timeout=TIMEOUT_S)
    assert p.returncode == 0 and json.loads(p.stdout)["trajectory"] == given["trajectory"]
