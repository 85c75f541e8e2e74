"""The MuJoCo body: its motions, rangers, determinism and slip (needs the ``physics`` extra)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

# MuJoCo picks its OpenGL back end when first imported: offscreen EGL, unless chosen.
os.environ.setdefault("MUJOCO_GL", "egl")
pytestmark = pytest.mark.physics
pytest.importorskip("mujoco", reason="needs the physics extra (mujoco is not installed)")

from dplusplus.link.messages import Heading, Op
from dplusplus.physics import PhysicsBody
from dplusplus.physics.body import BUMPED, OK
from dplusplus.physics.scene import Box, cell_centre, merge_blocked
from dplusplus.robot.firmware import RANGE_INVALID, RANGE_NONE
from dplusplus.sensing.ir import PAPER_BEAMS
from dplusplus.world.grid import Grid
from dplusplus.world.objects import MovingObject


def grid_of(rows: list[str]) -> Grid:
    return Grid(np.array([[c == "#" for c in r] for r in rows], dtype=np.uint8))


def move(body: PhysicsBody, op: Op) -> str:
    body.start(op, 0.0)
    assert body.done(0.0)
    return body.outcome


OPEN = grid_of(["......."] * 5)


def test_forward_ends_on_the_next_cell_centre():
    b = PhysicsBody(OPEN, 1, 2, Heading.E)
    assert move(b, Op.FORWARD) == OK
    x, y, yaw = b.true_pose()
    cx, cy = cell_centre(2, 2, 0.3)
    assert math.hypot(x - cx, y - cy) <= 0.005
    assert abs(yaw) <= 1.0
    assert (b.x, b.y, b.heading) == (2, 2, Heading.E)
    assert b.estimated_cell() == (2, 2)
    # The encoders counted one cell (2000 ticks a wheel turn, 3.5 cm wheels).
    per_cell = 0.3 / (2 * math.pi * 0.035) * 2000
    assert all(abs(e - per_cell) < 0.03 * per_cell for e in b.encoders())


@pytest.mark.parametrize("heading", [Heading.N, Heading.S, Heading.W])
def test_forward_in_every_direction(heading):
    b = PhysicsBody(OPEN, 3, 2, heading)
    assert move(b, Op.FORWARD) == OK
    dx, dy = {Heading.N: (0, -1), Heading.S: (0, 1), Heading.W: (-1, 0)}[heading]
    x, y, _ = b.true_pose()
    cx, cy = cell_centre(3 + dx, 2 + dy, 0.3)
    assert math.hypot(x - cx, y - cy) <= 0.005


def test_left_and_right_turn_ninety_degrees_on_the_gyro():
    b = PhysicsBody(OPEN, 3, 2, Heading.E)
    assert move(b, Op.LEFT) == OK
    assert abs(b.true_pose()[2] - 90.0) <= 2.0
    assert b.heading == Heading.N and abs(b.yaw_cdeg() - 9000) <= 200
    left, right = b.encoders()
    assert left < 0 < right  # the wheels ran opposite ways
    assert move(b, Op.RIGHT) == OK and move(b, Op.RIGHT) == OK
    assert abs(b.true_pose()[2] + 90.0) <= 2.0 and b.heading == Heading.S
    # Turning in place keeps the robot in its cell.
    assert (b.x, b.y) == (3, 2) and b.cell_offset()[0] < 0.02


CORRIDOR = grid_of(["#######", "#.....#", "#######"])


def test_rangers_read_a_corridor_within_a_centimetre():
    b = PhysicsBody(CORRIDOR, 2, 1, Heading.E)
    expect_cm = {
        "long_front": 105.0,  # 3.5 cells to the end wall
        "long_left": 15.0 * math.sqrt(2),
        "long_right": 15.0 * math.sqrt(2),
        "short_front": math.inf,  # beyond its 30 cm
        "short_left": 15.0,
        "short_right": 15.0,
    }
    got = b.ranges_mm()
    for beam, mm in zip(PAPER_BEAMS, got):
        want = expect_cm[beam.name]
        if math.isinf(want):
            assert mm == RANGE_NONE, beam.name
        else:
            assert abs(mm / 10.0 - want) <= 1.0, (beam.name, mm, want)


def test_rangers_do_not_see_the_robot():
    # Nothing but the robot within every ranger's reach: all report no return.
    b = PhysicsBody(grid_of(["..........."] * 11), 5, 5, Heading.N)
    assert b.ranges_mm() == (RANGE_NONE,) * 6
    move(b, Op.LEFT)
    assert b.ranges_mm() == (RANGE_NONE,) * 6


@pytest.mark.parametrize("noise_cm", [0.0, 6.0])
def test_nothing_is_reported_below_a_minimum_range(noise_cm):
    # Facing the corridor's end wall from the last cell: 15 cm, below the long ranger's 20 cm.
    b = PhysicsBody(CORRIDOR, 5, 1, Heading.E, noise_cm=noise_cm, seed=3)
    seen = []
    for _ in range(30):
        got = b.ranges_mm()
        seen.append(got)
        assert got[0] == RANGE_INVALID  # long_front: fold-back, no reading
        for beam, mm in zip(PAPER_BEAMS, got):
            if mm not in (RANGE_NONE, RANGE_INVALID):
                assert beam.min_cm * 10 <= mm <= beam.max_cm * 10
    # The short front ranger sees the wall at 15 cm (within noise, clipped to its window).
    assert all(40 <= s[3] <= 300 for s in seen)
    if noise_cm:
        assert len({s[3] for s in seen}) > 1  # the noise is there


def test_the_same_seed_gives_the_same_trajectory():
    ops = [Op.FORWARD, Op.LEFT, Op.FORWARD, Op.RIGHT, Op.RIGHT, Op.FORWARD]

    def run():
        b = PhysicsBody(OPEN, 1, 2, Heading.E, seed=7, noise_cm=2.0, dropout=0.1)
        out = []
        for op in ops:
            move(b, op)
            out.append((b.true_pose(), b.encoders(), b.yaw_cdeg(), b.ranges_mm()))
        return out

    assert run() == run()


def test_high_torque_on_low_friction_slips_and_the_report_shows_it():
    ops = [Op.FORWARD, Op.FORWARD, Op.LEFT, Op.FORWARD]
    grippy = PhysicsBody(OPEN, 1, 2, Heading.E)
    slippy = PhysicsBody(OPEN, 1, 2, Heading.E, torque=2.0, friction=0.05)
    for op in ops:
        move(grippy, op)
        move(slippy, op)
    g, s = grippy.report(), slippy.report()
    assert g["slip"]["max_mps"] < 0.3
    assert s["slip"]["max_mps"] > 3 * g["slip"]["max_mps"]
    assert abs(s["slip"]["excess_m"]) > 0.02 > abs(g["slip"]["excess_m"])
    assert s["pose_error_max"]["m"] > 5 * max(g["pose_error_max"]["m"], 0.002)


def test_forward_stops_early_and_reports_bumped_when_something_comes_close():
    # An object two cells ahead comes head-on into the cell the robot drives to.
    ob = MovingObject((3, 2), speed=4.0, mode="bounce", path=[(3, 2), (2, 2)])
    b = PhysicsBody(OPEN, 1, 2, Heading.E, objects=[ob], objects_wait=False)  # it does not wait
    assert move(b, Op.FORWARD) == BUMPED
    assert b.bumps == 1
    x, _, _ = b.true_pose()
    assert x < cell_centre(2, 2, 0.3)[0] - 0.05  # it stopped short of the cell
    assert ob.position == (3, 2)  # the caller's object is not moved


def test_contacts_are_counted_once_per_touch_and_by_cause():
    # An object walks into the cell of the robot standing still: object-caused, one touch.
    ob = MovingObject((3, 2), speed=2.0, mode="bounce", path=[(3, 2), (2, 2), (1, 2)])
    b = PhysicsBody(OPEN, 1, 2, Heading.E, objects=[ob], lockstep=True, objects_wait=False)
    b.start(Op.LEFT, 0.0)
    t = 0.0
    while t < 1.4:
        t += 0.05
        b.done(t)
    assert b.contacts == {"robot": 0, "object": 1} and b.collisions == 0
    assert b.touch_s > 0.05
    # Driving into a wall is robot-caused.
    w = PhysicsBody(grid_of(["...#"]), 2, 0, Heading.E, lockstep=True)
    w.controller.bump = lambda reading, v, to_go: False  # blind the bump check: it must hit
    w.start(Op.FORWARD, 0.0)
    t = 0.0
    while not w.done(t):
        t += 0.05
    assert w.contacts["robot"] == 1 == w.collisions and w.contacts["object"] == 0


def test_a_wall_touch_while_an_object_pushes_is_the_objects_doing():
    # An object walks west through the robot's cell and on into the wall beyond it: the robot,
    # standing still, is shoved against the wall. Neither touch is the robot's.
    corridor = grid_of(["#######", "#......", "#######"])
    ob = MovingObject((4, 1), speed=2.0, mode="bounce", path=[(4, 1), (3, 1), (2, 1), (1, 1)])
    b = PhysicsBody(corridor, 2, 1, Heading.E, objects=[ob], lockstep=True, objects_wait=False)
    b.start(Op.LEFT, 0.0)
    t = 0.0
    while t < 2.0:
        t += 0.05
        b.done(t)
    assert b.true_pose()[0] < 0.3 + 0.12  # pushed into the cell by the wall, touching it
    assert b.contacts["robot"] == 0 == b.collisions
    assert b.contacts["object"] >= 2  # the object, and the wall it pushed the robot into


def test_objects_wait_for_the_robot_and_go_on_when_it_has_gone():
    # The same corridor, objects waiting (the default): the object stops short of the robot,
    # never touches it, and takes the robot's cell once the robot has driven on.
    corridor = grid_of(["#######", "#......", "#######"])
    ob = MovingObject((4, 1), speed=2.0, mode="bounce", path=[(4, 1), (3, 1), (2, 1), (1, 1)])
    b = PhysicsBody(corridor, 2, 1, Heading.E, objects=[ob], lockstep=True)
    t = 0.0
    while t < 2.0:
        t += 0.05
        b.done(t)
        assert b.world.objects[0].position != (2, 1)
    assert b.contacts == {"robot": 0, "object": 0} and b.touch_s == 0.0
    x, y, _ = b.true_pose()
    cx, cy = cell_centre(2, 1, 0.3)
    assert math.hypot(x - cx, y - cy) < 0.005  # not pushed
    assert b.world.objects[0].position == (3, 1)  # waiting next to the robot at rest
    # The robot turns round and leaves west: the object walks on into the cell it left.
    for op in (Op.LEFT, Op.LEFT):
        b.start(op, t)
        while not b.done(t):
            t += 0.05
    b.start(Op.FORWARD, t)
    while not b.done(t):
        t += 0.05
    assert (b.x, b.y) == (1, 1)
    while t < 6.0:
        t += 0.05
        b.done(t)
        if b.world.objects[0].position == (2, 1):
            break
    assert b.world.objects[0].position == (2, 1)  # the way clear, it walks on
    assert b.contacts["robot"] == 0 == b.collisions


def test_lockstep_follows_the_callers_clock():
    b = PhysicsBody(OPEN, 1, 2, Heading.E, lockstep=True)
    b.start(Op.FORWARD, 10.0)
    assert not b.done(10.3) and abs(b.sim_time - 0.3) < 0.011
    t = 10.3
    while not b.done(t):
        t += 0.1
    assert b.outcome == OK and (b.x, b.y) == (2, 2)


def test_walls_merge_into_long_boxes():
    blocked = np.array([[1, 1, 1, 1], [1, 0, 0, 1], [1, 0, 0, 1], [1, 1, 1, 1]], dtype=bool)
    boxes = merge_blocked(blocked)
    assert sorted(boxes, key=lambda b: (b.y, b.x)) == [
        Box(0, 0, 4, 1),
        Box(0, 1, 1, 2),
        Box(3, 1, 1, 2),
        Box(0, 3, 4, 1),
    ]
    cover = np.zeros_like(blocked)
    for bx in boxes:
        assert not cover[bx.y : bx.y + bx.h, bx.x : bx.x + bx.w].any()  # disjoint
        cover[bx.y : bx.y + bx.h, bx.x : bx.x + bx.w] = True
    assert np.array_equal(cover, blocked)


def test_bad_parameters_are_input_errors():
    from dplusplus.errors import InputError

    for kw in (
        {"torque": 0},
        {"friction": -1},
        {"timestep": 0.01},
        {"timestep": 0.003},
        {"ticks_per_turn": 0},
        {"forward_s": -1},
    ):
        with pytest.raises(InputError):
            PhysicsBody(OPEN, 1, 2, Heading.E, **kw)
    with pytest.raises(InputError):
        PhysicsBody(OPEN, 9, 2, Heading.E)


def test_the_fence_round_the_map_stops_the_robot_but_the_rangers_do_not_see_it():
    # As in the grid model, the map's edge is not a wall: a beam leaving the map returns nothing.
    b = PhysicsBody(grid_of(["..."] * 3), 1, 1, Heading.E)
    assert b.ranges_mm() == (RANGE_NONE,) * 6
    b = PhysicsBody(grid_of(["..."]), 2, 0, Heading.E, lockstep=True)
    b.controller.bump = lambda reading, v, to_go: False  # drive off the map's edge
    b.start(Op.FORWARD, 0.0)
    t = 0.0
    while not b.done(t):
        t += 0.05
    assert b.contacts["robot"] == 1 == b.collisions
    assert b.true_pose()[0] < 0.9 - 0.05  # it stayed on the map


def test_a_pose_corrected_after_a_shove():
    # A hall three cells high. The robot drives along the lower lane (learning its wall), then up
    # into the middle lane, facing east. An object that does not wait comes down from the upper
    # lane into the robot's cell and shoves it sideways, about a cell south, then goes back: the
    # wheels skid and the encoders see nothing of it.
    hall = grid_of(["#######", "#.....#", "#.....#", "#.....#", "#######"])
    ob = MovingObject((1, 1), speed=0.5, mode="bounce", path=[(1, 1), (2, 1), (3, 1), (3, 2)])
    b = PhysicsBody(hall, 1, 3, Heading.E, objects=[ob], lockstep=True, objects_wait=False)
    t = 0.0
    for op in (Op.FORWARD, Op.FORWARD, Op.LEFT, Op.FORWARD, Op.RIGHT):
        b.start(op, t)
        while not b.done(t):
            t += 0.05
        assert b.outcome == OK
    assert (b.x, b.y) == (3, 2) and b.contacts == {"robot": 0, "object": 0}
    while t < 11.0:
        t += 0.05
        b.done(t)
    assert b.contacts == {"robot": 0, "object": 1}
    _, y, _ = b.true_pose()
    assert cell_centre(3, 2, 0.3)[1] - y > 0.2  # shoved into (3, 3)
    # Once the push was over, the rangers placed it there (without them: 25 cm off).
    assert b.memory.fixes >= 1
    assert b.pose_error()[0] < 0.05
    assert b.relocalised() == (3, 3)
    # The next FORWARD re-centres: from the corrected estimate to the centre of (4, 3).
    b.start(Op.FORWARD, t)
    while not b.done(t):
        t += 0.05
    assert b.outcome == OK and (b.x, b.y) == (4, 3)
    assert b.pose_error()[0] < 0.01
    x, y, _ = b.true_pose()
    cx, cy = cell_centre(4, 3, 0.3)
    assert math.hypot(x - cx, y - cy) < 0.03


def test_a_robot_nothing_touched_keeps_its_estimate():
    # Moved without a touch (the simulator's hand, no contact): the robot trusts its wheels and
    # gyro, whatever its rangers say; only a felt touch lets them move its estimate.
    import mujoco

    hall = grid_of(["##########", "#........#", "#........#", "##########"])
    b = PhysicsBody(hall, 1, 2, Heading.E)
    for _ in range(4):
        assert move(b, Op.FORWARD) == OK
    b.data.qpos[0] -= 0.25
    mujoco.mj_forward(b.model, b.data)
    assert move(b, Op.FORWARD) == OK
    assert b.memory.fixes == 0 and b.relocalised() is None
