"""``dpp ros2``'s node against the Fast DDS test peer (tests/ros2_peer): the rest of a ROS 2
system on ROS 2's default middleware's library gives the map, the pose and the goal, and
checks what the node publishes (frames, the plan's first and last pose, the markers, cmd_vel).

The node runs on Cyclone DDS confined to loopback, the peer on its own loopback-only
configuration; each test on a domain of its own."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

pytest.importorskip("cyclonedds", reason="needs the ros2 extra (cyclonedds is not installed)")

from dplusplus.ros.node import NodeOptions, PlanNode
from dplusplus.ros.participant import Participant
from dplusplus.world.grid import BLOCKED
from helpers import fresh_domain, wait_until
from test_ros2_fastdds import WAIT_S, Running, _build

pytestmark = [pytest.mark.ros2, pytest.mark.slow]

RES = 0.1
START = (2, 25)  # cells (x, y), row 0 at the top, of the 40x30 map below
GOAL = (35, 5)


@pytest.fixture(scope="module")
def peer() -> Path:
    return _build("jazzy")


@pytest.fixture
def domain() -> int:
    return fresh_domain()


def centre(cell: tuple[int, int], height: int = 30) -> tuple[float, float]:
    """A cell's centre in metres (origin 0, 0 at the lower-left corner, as ROS maps have it)."""
    return (cell[0] + 0.5) * RES, (height - 1 - cell[1] + 0.5) * RES


@pytest.fixture
def pgm(tmp_path: Path) -> Path:
    """A 40x30 map_server PGM: free, with a wall across row 15 from x 5 to 39."""
    pixels = np.full((30, 40), 254, dtype=np.uint8)
    pixels[15, 5:] = 0
    path = tmp_path / "map.pgm"
    Image.fromarray(pixels, mode="L").save(path)
    return path


@pytest.fixture
def node(domain: int) -> Iterator[PlanNode]:
    """The planning node (A*, driving) spinning in a thread on the test's domain."""
    p = Participant("dpp_planner", domain=domain, loopback=True)
    n = PlanNode(p, NodeOptions(planner="astar", drive=True, rate=10.0), warn=lambda line: None)
    stop = threading.Event()
    thread = threading.Thread(target=n.run, args=(stop,), daemon=True)
    thread.start()
    yield n
    stop.set()
    thread.join(timeout=WAIT_S)
    p.close()


def run_peer(peer: Path, domain: int, pgm: Path, *argv: str) -> Running:
    gx, gy = centre(GOAL)
    base = [str(peer), "--domain", str(domain), "--map", str(pgm), "--resolution", str(RES)]
    base += ["--origin", "0,0", "--goal", f"{gx},{gy},0", "--repeat-ms", "2000", "--timeout", "60"]
    return Running([*base, *argv])


def check_plan(line: dict) -> None:
    assert line["frame_id"] == "map" and line["pose_frame_id"] == "map", line
    assert line["first"][:2] == pytest.approx(centre(START), abs=1e-6), line
    assert line["last"][:2] == pytest.approx(centre(GOAL), abs=1e-6), line
    assert line["poses"] >= 33  # around the wall's free end, at least the cells between


def test_the_peers_map_initialpose_and_goal_give_a_plan_and_markers(peer, domain, pgm, node) -> None:
    sx, sy = centre(START)
    p = run_peer(peer, domain, pgm, "--initialpose", f"{sx},{sy},0", "--expect", "/plan,/dpp/markers")
    try:
        summary = p.finish(timeout=90)
    finally:
        p.stop()
    assert summary["ok"] is True, (summary, p.errors)
    check_plan(p.messages("/plan")[0])
    markers = p.messages("/dpp/markers")[0]
    assert markers["frame_id"] == "map" and markers["markers"] == 4, markers
    assert set(markers["ns"]) == {"old", "select", "waypoint", "detective_range"}
    assert node.maps >= 1 and node.grid is not None and (node.grid.width, node.grid.height) == (40, 30)


def test_the_peers_tf_places_the_robot_and_the_node_drives(peer, domain, pgm, node) -> None:
    sx, sy = centre(START)
    p = run_peer(
        peer,
        domain,
        pgm,
        "--tf",
        f"{sx},{sy},0",
        "--rate",
        "10",
        "--expect",
        "/plan,/cmd_vel",
        "--count",
        "5",
    )
    try:
        summary = p.finish(timeout=90)
    finally:
        p.stop()
    assert summary["ok"] is True, (summary, p.errors)
    check_plan(p.messages("/plan")[0])
    twists = p.messages("/cmd_vel")
    assert all(len(t["linear"]) == 3 and len(t["angular"]) == 3 for t in twists)
    # (a zero comes before the first plan); then the robot turns or drives forward, never backs
    moving = [t for t in twists if t["linear"][0] != 0 or t["angular"][2] != 0]
    assert moving, twists
    assert all(t["linear"][0] >= 0.0 for t in twists), twists


def drive_to_the_peers_goal(
    peer: Path,
    domain: int,
    procs: list,
    map_path: Path,
    start: tuple[int, int],
    heading: str,
    goal: tuple[int, int],
) -> None:
    """``robot-sim MAP --ros2`` (building its map from its scans) driven by ``dpp ros2 --drive``
    reaches ``goal``, which the Fast DDS peer gives; the peer sees the robot's odometry and
    scans on the way, and both processes end cleanly."""
    import subprocess
    import sys

    from dplusplus.ros import convert
    from dplusplus.world.io import load_map
    from helpers import subprocess_env

    grid = convert.with_geometry(load_map(map_path))
    env = dict(subprocess_env(), ROS_DOMAIN_ID=str(domain))
    for argv in (
        [
            "robot-sim",
            str(map_path),
            "--start",
            f"{start[0]},{start[1]}",
            "--heading",
            heading,
            "--ros2",
            "--ros2-map",
            "built",
            "--loopback",
        ],
        ["ros2", "--drive", "--loopback", "--range", "3", "--rate", "10"],
    ):
        procs.append(
            subprocess.Popen(
                [sys.executable, "-m", "dplusplus.cli", *argv],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
                env=env,
            )
        )
    gx, gy = grid.cell_to_world(*goal)
    argv = [str(peer), "--domain", str(domain), "--goal", f"{gx},{gy},0", "--repeat-ms", "5000"]
    p = Running([*argv, "--expect", "/odom,/scan", "--count", "1000000", "--timeout", "120"])
    try:

        def at_goal() -> bool:
            odom = p.messages("/odom")
            if not odom:
                return False
            x, y = odom[-1]["pose"][:2]
            point = type("P", (), {"x": x, "y": y})
            return convert.cell_of_pose(grid, point) == goal

        wait_until(at_goal, 100.0, f"the robot at the goal {goal}")
        scans = p.messages("/scan")
        assert scans and scans[-1]["ranges"] == 180 and scans[-1]["frame_id"] == "base_link"
        assert p.messages("/odom")[-1]["frame_id"] == "odom"
    finally:
        p.stop()
    for pr in procs:
        pr.terminate()
    for pr in procs:
        _, err = pr.communicate(timeout=WAIT_S)
        assert pr.returncode == 0 and "Traceback" not in err, err


def test_robot_sim_ros2_and_dpp_ros2_take_the_peers_goal_on_the_maze(peer, domain, procs) -> None:
    """The paper's maze, from its corner to the cell (6, 5)."""
    from dplusplus.world.io import data_path

    drive_to_the_peers_goal(peer, domain, procs, Path(data_path("fig20_maze.txt")), (0, 0), "E", (6, 5))


def test_robot_sim_ros2_and_dpp_ros2_take_the_peers_goal_on_a_moving_ai_crop(
    peer, domain, procs, tmp_path
) -> None:
    """A window of a bundled Moving AI map (room-64-64-16, as the robustness benchmark crops
    it): the goal is behind a wall, through its one door."""
    from dplusplus.bench.robust import CROPS, crop_problem
    from dplusplus.world.io import save_map
    from helpers import BUNDLED_MOVINGAI

    rel, origin = next(c for c in CROPS if c[0] == "mapf/room-64-64-16.map")
    problem = crop_problem(BUNDLED_MOVINGAI, rel, origin)
    # a wall down column 6 between the start and the goal, with a one-cell door
    assert problem.start[0] < 6 < problem.goal[0]
    assert (problem.grid.state[:, 6] == BLOCKED).sum() == problem.grid.height - 1
    path = save_map(problem.grid, tmp_path / "crop.map")
    drive_to_the_peers_goal(peer, domain, procs, path, problem.start, problem.heading, problem.goal)
