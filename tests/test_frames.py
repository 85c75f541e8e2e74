"""Per-cycle frames given to observers: they add up to the run's own result."""

import numpy as np
import pytest

import dplusplus as dpp
from dplusplus.simulation.navigate import navigate
from dplusplus.world.grid import UNKNOWN, Grid

MAZE = """\
..........
.######...
......#...
.####.#.#.
......#.#.
"""


@pytest.fixture
def maze():
    return Grid.from_passable(np.array([[c == "." for c in row] for row in MAZE.splitlines()]))


def test_frames_add_up_to_the_result(maze):
    frames = []
    res = navigate(
        maze,
        (0, 0),
        (9, 4),
        dpp.DPlusPlus(detective_range=3),
        observers=[lambda sim, f: frames.append((f, sim.knowledge.state.copy()))],
    )
    assert res.status == "reached"
    assert [f.index for f, _ in frames] == list(range(len(frames)))
    assert len(frames) == len(res.cycles.compute_s) + 1  # the start, then one per decision
    first, last = frames[0][0], frames[-1][0]
    assert first.decision is None and first.status == "running" and first.robot == (0, 0)
    assert last.status == "reached" and last.robot == (9, 4)
    assert all(f.status == "running" for f, _ in frames[:-1])
    assert last.steps == len(res.trajectory) - 1
    assert last.length == pytest.approx(res.length)
    # the robot cells seen frame by frame are the trajectory
    cells = [frames[0][0].robot] + [f.robot for f, _ in frames[1:] if f.decision.move is not None]
    assert cells == [tuple(c) for c in res.trajectory.tolist()]
    # replaying the changes rebuilds the knowledge after every frame
    known = np.full_like(frames[0][1], UNKNOWN)
    for f, state in frames:
        known[f.changed[:, 1], f.changed[:, 0]] = f.changed[:, 2]
        assert np.array_equal(known, state)
    assert [f.compute_s for f, _ in frames[1:]] == res.cycles.compute_s
    assert [f.decision.waypoint for f, _ in frames[1:]] == res.cycles.waypoint


def test_no_observers_no_frames(maze):
    sim = dpp.Simulator(maze, (0, 0), (9, 4), dpp.DPlusPlus(detective_range=3))
    assert sim._frames is None
    while sim.step():
        pass
    assert sim.result().status == "reached"


def test_frames_follow_a_diffdrive_robot(maze):
    from dplusplus.world.motion import DiffDrive

    frames = []
    res = navigate(
        maze,
        (0, 0),
        (9, 4),
        dpp.DPlusPlus(detective_range=3, connectivity=4),
        robot=DiffDrive(heading="E"),
        observers=[lambda sim, f: frames.append(f)],
    )
    assert res.status == "reached"
    assert frames[-1].t == pytest.approx(res.world_time_s)
    assert {f.heading_deg for f in frames} <= {0.0, 90.0, 180.0, 270.0}
    assert len({f.heading_deg for f in frames}) > 1


def test_a_body_on_wheels_gives_its_true_pose_and_its_estimate(maze):
    """The MuJoCo body knows both: every frame carries them, in cells, and the last frame's
    difference is the pose error the result reports."""
    import math

    from helpers import needs_extra

    needs_extra("physics", "mujoco")
    from dplusplus.system.embodied import run_embodied

    frames = []
    res = run_embodied(
        maze,
        (0, 0),
        (9, 4),
        dpp.DPlusPlus(detective_range=3, connectivity=4),
        body="physics",
        observers=[lambda sim, f: frames.append(f)],
    )
    assert res.status == "reached" and res.body is not None
    assert all(f.true_pose is not None and f.estimate is not None for f in frames)
    for f in frames:  # the robot settles in the cell it reports, heading as reported
        x, y, yaw = f.true_pose
        assert (math.floor(x), math.floor(y)) == f.robot
        assert abs((yaw - f.heading_deg + 180.0) % 360.0 - 180.0) < 5.0
    last = frames[-1]
    cell_m = 0.3  # run_embodied's default cell side
    (tx, ty, tyaw), (ex, ey, eyaw) = last.true_pose, last.estimate
    m, deg = res.body.pose_error_final
    assert math.hypot(tx - ex, ty - ey) * cell_m == pytest.approx(m, abs=1e-9)
    assert abs((tyaw - eyaw + 180.0) % 360.0 - 180.0) == pytest.approx(deg, abs=1e-9)
    assert frames[0].true_pose == frames[0].estimate == (0.5, 0.5, 0.0)  # the start, where it was put


def test_a_body_that_knows_one_pose_gives_neither(maze):
    """The grid world and the whole-cell body over the link: no pose beside the cell."""
    from dplusplus.system.embodied import run_embodied

    frames = []
    navigate(
        maze, (0, 0), (9, 4), dpp.DPlusPlus(detective_range=3), observers=[lambda s, f: frames.append(f)]
    )
    run_embodied(
        maze,
        (0, 0),
        (9, 4),
        dpp.DPlusPlus(detective_range=3, connectivity=4),
        body="grid",
        observers=[lambda s, f: frames.append(f)],
    )
    assert frames and all(f.true_pose is None and f.estimate is None for f in frames)
