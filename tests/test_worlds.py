"""Dynamic worlds, collisions, waiting, clearance and the diffdrive robot."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from dplusplus import DPlusPlus, Grid, WindowSensor, navigate
from dplusplus.errors import InputError
from dplusplus.navigation.loop import DEFAULT_PATIENCE
from dplusplus.sensing.clearance import Clearance
from dplusplus.sensing.registry import make_sensor
from dplusplus.simulation.navigate import true_clearance
from dplusplus.simulation.scenarios import SCENARIOS, get_scenario, random_objects
from dplusplus.world.grid import BLOCKED, unique_cells
from dplusplus.world.io import data_path, load_map
from dplusplus.world.motion import DiffDrive, PointRobot
from dplusplus.world.objects import DynamicWorld, MovingObject
from helpers import Recorder


def run_scenario(name: str, seed: int, **kw):
    sc = get_scenario(name)
    st = sc.settings
    robot = DiffDrive() if st["robot"] == "diffdrive" else None
    conn = 4 if robot else 8
    return navigate(
        sc.make_grid(),
        sc.start,
        sc.goal,
        DPlusPlus(st["range"], connectivity=conn),
        objects=sc.make_objects(),
        seed=seed,
        clearance=st["clearance"],
        robot=robot,
        cycle_s=st["cycle_ms"] / 1000,
        **kw,
    )


def test_random_walk_stays_on_free_cells_and_is_seeded():
    s = np.zeros((12, 12), dtype=np.uint8)
    s[5, 2:10] = BLOCKED
    grid = Grid(s)
    tracks = []
    for _ in range(2):
        w = DynamicWorld(grid, [MovingObject((1, 1), 10.0), MovingObject((8, 8), 5.0, size=2)], seed=4)
        track = []
        for k in range(1, 200):
            w.advance(k * 0.05)
            cells = [c for ob in w.objects for c in ob.cells()]
            assert len(set(cells)) == len(cells)  # no overlap
            assert all(0 <= x < 12 and 0 <= y < 12 and s[y, x] == 0 for x, y in cells)
            track.append([ob.position for ob in w.objects])
        tracks.append(track)
    assert tracks[0] == tracks[1]
    # Speeds: 10 cells/s over 9.95 s is 99 steps for the first object.
    assert w.objects[0]._next_t == pytest.approx(100 / 10.0)


def test_scripted_bounce_and_loop():
    path = [(1, 1), (2, 1), (3, 1)]
    w = DynamicWorld(
        Grid.empty(5, 3),
        [MovingObject((1, 1), 1.0, "bounce", path), MovingObject((1, 2), 1.0, "loop", [(1, 2), (2, 2)])],
    )
    seen = []
    for k in range(1, 6):
        w.advance(float(k))
        seen.append((w.objects[0].position, w.objects[1].position))
    assert [p for p, _ in seen] == [(2, 1), (3, 1), (2, 1), (1, 1), (2, 1)]
    assert [q for _, q in seen] == [(2, 2), (1, 2), (2, 2), (1, 2), (2, 2)]
    with pytest.raises(ValueError, match="adjacent"):
        MovingObject((0, 0), 1.0, "loop", [(0, 0), (3, 3)])


def test_objects_walking_into_a_waiting_robot_are_object_collisions():
    # The robot waits (planner says "wait") while an object is scripted across its cell.
    class Waiter:
        name, connectivity, detective_range, old_mask = "waiter", 8, 0, None

        def reset(self, *a):
            pass

        def decide(self, knowledge, robot, changed=None):
            from dplusplus import Decision

            return Decision(move=None, status="wait")

    ob = MovingObject((0, 2), 10.0, "bounce", [(0, 2), (1, 2), (2, 2), (3, 2), (4, 2)])
    res = navigate(Grid.empty(5, 5), (2, 2), (4, 4), Waiter(), objects=[ob], patience=20)
    assert res.status == "unreachable" and res.waits == 20
    assert res.collisions == 0 and res.object_collisions >= 1


class _Blind:
    """Drives right every cycle, whatever it sees."""

    name, connectivity, detective_range, old_mask = "blind", 8, 0, None

    def reset(self, *a):
        pass

    def decide(self, knowledge, robot, changed=None):
        from dplusplus import Decision

        return Decision(move=(robot[0] + 1, robot[1]))


def test_robot_moving_into_an_object_is_a_robot_collision():
    # The object sits at (3, 1) until t = 1 s; the robot arrives at t = 0.06 s.
    ob = MovingObject((3, 1), 1.0, "bounce", [(3, 1), (3, 0)])
    res = navigate(Grid.empty(7, 3), (0, 1), (6, 1), _Blind(), WindowSensor(1), objects=[ob])
    assert res.status == "reached"
    assert (res.collisions, res.object_collisions) == (1, 0)


def test_swapping_cells_with_an_object_is_a_robot_collision():
    # Robot (1,1) -> (2,1) while the object steps (2,1) -> (1,1) in the same tick.
    ob = MovingObject((2, 1), 50.0, "bounce", [(2, 1), (1, 1), (0, 1)])
    res = navigate(Grid.empty(6, 3), (1, 1), (5, 1), _Blind(), WindowSensor(1), objects=[ob])
    assert res.collisions == 1 and res.object_collisions == 0


@pytest.mark.parametrize("seed", range(100))
def test_paper_dynamic_no_robot_caused_collisions(seed):
    res = run_scenario("paper-dynamic", seed)
    assert res.status == "reached"
    assert res.collisions == 0


def test_same_seed_same_run_twice():
    a = run_scenario("paper-dynamic", 7).to_json()
    b = run_scenario("paper-dynamic", 7).to_json()
    for key in ("status", "trajectory", "collisions", "object_collisions", "waits", "min_clearance"):
        assert a[key] == b[key]
    c = run_scenario("paper-dynamic", 8).to_json()
    assert c["trajectory"] != a["trajectory"] or c["object_collisions"] != a["object_collisions"]


def test_paper_robot_dynamic_scenario():
    res = run_scenario("paper-robot-dynamic", 0)
    assert res.status == "reached" and res.collisions == 0
    assert res.actions and set(res.actions) <= {"left", "right", "forward", "wait"}


def test_waiting_for_an_object_that_blocks_a_corridor():
    # A corridor (row 2) crossed by a channel (column 4) in which an object
    # bounces: it holds the crossing for the first second, then moves on.
    s = np.ones((5, 9), dtype=np.uint8)
    s[2, :] = 0
    s[:, 4] = 0
    ob = MovingObject((4, 2), 1.0, "bounce", [(4, 2), (4, 3), (4, 4)])
    res = navigate(Grid(s), (0, 2), (8, 2), DPlusPlus(3), objects=[ob])
    assert res.status == "reached" and res.collisions == 0
    assert 10 < res.waits < 100  # it waited for the crossing to clear, within its patience
    # Without patience, the blocked crossing ends the run.
    ob = MovingObject((4, 2), 1.0, "bounce", [(4, 2), (4, 3), (4, 4)])
    res = navigate(Grid(s), (0, 2), (8, 2), DPlusPlus(3), objects=[ob], patience=0)
    assert res.status == "unreachable"


class _PoliteWorld(DynamicWorld):
    """Objects that never step into the robot's cell: they wait for it, as the physics
    body's do (``--dyn-push wait``), so an object the robot holds up can stay held."""

    def advance(self, t, robot=None, *, keep_out=(), hold=()):
        return super().advance(t, robot, keep_out={*keep_out, *([robot] if robot else [])}, hold=hold)


def _loop_run(world, start, goal, planner, sensor, motion, **options):
    """One run of the navigation loop over ``world`` (``options`` go to :class:`Navigation`).

    The result's ``frame_give_ways`` is the number of cycles whose decision was no move and
    in which the robot moved all the same: the give-way steps, as the frames show them.
    """
    from dplusplus.navigation.loop import Navigation
    from dplusplus.navigation.navigator import Navigator
    from dplusplus.sensing.knowledge import Knowledge
    from dplusplus.simulation.world_body import WorldBody

    w, h = world.static.shape[1], world.static.shape[0]
    navigator = Navigator(planner, Knowledge(w, h), goal, start)
    body = WorldBody(world, start, sensor, motion, planner.connectivity)
    frames = []
    run = Navigation(
        navigator,
        body,
        Grid(world.static),
        start,
        max_steps=4 * w * h,
        expect_objects=True,
        observers=[lambda _view, frame: frames.append((frame.decision, frame.steps))],
        **options,
    )
    res = run.run(progress=False)
    res.frame_give_ways = sum(
        d is not None and d.move is None and steps > before
        for (_, before), (d, steps) in itertools.pairwise(frames)
    )
    return res


def test_a_planners_own_waits_in_a_world_without_objects_are_not_given_way_to():
    # A planner that stands still 15 cycles (as D++M does while it carries a search over)
    # holds up no object: the robot waits where it is and never steps back.
    from dplusplus.planners.base import Decision, Status

    class Thinks(Recorder):
        def decide(self, knowledge, robot, changed=None):
            if 2 <= len(self.decisions) < 17:
                self.decisions.append(Decision(move=None, status=Status.WAIT))
                return self.decisions[-1]
            return super().decide(knowledge, robot, changed)

    res = navigate(Grid.empty(8, 1), (0, 0), (7, 0), Thinks(DPlusPlus(2)), WindowSensor(2))
    assert res.status == "reached" and res.waits == 15 and res.give_way_steps == 0
    assert [tuple(c) for c in res.trajectory] == [(x, 0) for x in range(8)]


def test_robot_gives_way_to_an_object_it_holds_in_a_dead_end():
    # The fig. 20 maze: the goal (6, 5) is a dead end whose only way out is (6, 4).  An object
    # walks into it as the robot arrives at (6, 4), where the robot's side ranger sees it;
    # the object waits for the robot to leave, the robot for the goal to clear.
    grid = load_map(data_path("fig20_maze.txt"))
    start, goal = (0, 0), (6, 5)

    def run(**options):
        # the paper's IR rangers on the diffdrive robot, as the physics body has
        world = _PoliteWorld(grid, random_objects(grid, 2, 10.0, 66, avoid=(start, goal)), 66)
        planner = DPlusPlus(3, connectivity=4)
        sensor = make_sensor("ir", 3, 66)
        return _loop_run(world, start, goal, planner, sensor, DiffDrive(), **options), world

    held, world = run(give_way=0)  # a robot that never gives way: neither moves again
    assert held.status == "unreachable" and held.waits >= DEFAULT_PATIENCE
    assert tuple(held.trajectory[-1]) == (6, 4) and world.occupied_by_object(goal)
    assert held.give_way_steps == held.frame_give_ways == 0
    given, _ = run()
    assert given.status == "reached" and given.collisions == 0 and given.object_collisions == 0
    # it stepped back to where it came from, the object came out, it stepped forward to look
    assert [tuple(c) for c in given.trajectory[-4:]] == [(6, 4), (5, 4), (6, 4), (6, 5)]
    assert given.waits < held.waits
    # those two moves, and no other, were give-way steps
    assert given.give_way_steps == given.frame_give_ways == 2
    assert given.to_json()["give_way_steps"] == 2


def test_robot_backs_off_a_long_corridor_until_the_object_it_holds_can_leave():
    # A corridor one cell wide (row 1) to the goal at its far end, with one side opening, the
    # pocket (2, 0).  An object in the corridor comes out towards the pocket as the robot goes
    # in; each waits for the other.  One cell back is not room enough: the object follows
    # the robot cell by cell, and gets out of its way only once the robot stands past (2, 1).
    s = np.full((3, 10), BLOCKED, dtype=np.uint8)
    s[1, :] = 0
    s[0, 2] = 0
    start, goal, pocket = (0, 1), (9, 1), (2, 0)

    def run(**options):
        ob = MovingObject((7, 1), 10.0, "bounce", [*((x, 1) for x in range(7, 1, -1)), pocket])
        world = _PoliteWorld(Grid(s), [ob])
        return _loop_run(world, start, goal, DPlusPlus(3), WindowSensor(3), PointRobot(), **options)

    held = run(give_way=0)  # a robot that never gives way: neither moves again
    assert held.status == "unreachable" and held.waits >= DEFAULT_PATIENCE
    res = run()
    assert res.status == "reached" and res.collisions == 0 and res.object_collisions == 0
    cells = [tuple(c) for c in res.trajectory]
    held_at = cells.index((4, 1)) + 1
    # held at (4, 1), it backed off one cell at a time along its way in, to (1, 1), where the
    # object could turn into the pocket; then its planner took it on to the goal
    assert cells[held_at:] == [(3, 1), (2, 1), (1, 1), *((x, 1) for x in range(2, 10))]
    assert pocket not in cells
    assert res.give_way_steps == res.frame_give_ways == 3
    assert res.waits < held.waits


def test_giving_way_does_not_outlast_the_patience():
    # A planner that sees no way after its first moves: the robot gives way and comes back
    # while it waits, and the run still ends unreachable after ``patience`` waits.
    class Steps:
        name, connectivity, detective_range, old_mask = "steps", 4, 0, None

        def __init__(self, moves):
            self.moves = moves  # (dx, dy) of each move, then only waits

        def reset(self, *a):
            self.moved = 0

        def decide(self, knowledge, robot, changed=None):
            from dplusplus import Decision

            if self.moved < len(self.moves):
                (dx, dy), self.moved = self.moves[self.moved], self.moved + 1
                return Decision(move=(robot[0] + dx, robot[1] + dy))
            return Decision(move=None, status="wait")

    def run(moves=1, patience=40, **options):
        world = DynamicWorld(Grid.empty(8, 3), [MovingObject((4, 0), 1.0, "bounce", [(4, 0), (4, 1)])])
        steps = Steps([(1, 0)] * moves if isinstance(moves, int) else moves)
        return _loop_run(
            world, (0, 1), (5, 1), steps, WindowSensor(1), PointRobot(), patience=patience, **options
        )

    res = run()
    assert res.status == "unreachable" and res.waits == 40
    cells = [tuple(c) for c in res.trajectory]
    # 40 waits, a give-way step after each 10 at one cell: back, forward, back
    assert cells == [(0, 1), (1, 1), (0, 1), (1, 1), (0, 1)]
    assert res.give_way_steps == res.frame_give_ways == 3  # every move after the first
    # With a longer way back, each round at the cell it was held at backs off one cell further,
    # and the walk forward again goes back to that cell; the patience still ends the run.
    res = run(moves=3, patience=60)
    assert res.status == "unreachable" and res.waits == 60
    cells = [tuple(c) for c in res.trajectory]
    assert cells[:4] == [(0, 1), (1, 1), (2, 1), (3, 1)]  # the planner's moves; held at (3, 1)
    # back 1 and forward; back 2 and forward; back 3, where the patience ends: 6 times 10 waits
    assert cells[4:] == [(2, 1), (3, 1), (2, 1), (1, 1), (2, 1), (3, 1), (2, 1), (1, 1), (0, 1)]
    assert res.give_way_steps == res.frame_give_ways == len(cells) - 4
    # The way back leaves out a loop the robot drove: from (1, 2) it is (1, 1), (0, 1), not
    # round the loop (1, 1), (2, 1), (2, 0), (1, 0) it made before it came down to (1, 2).
    res = run(moves=[(1, 0), (0, -1), (1, 0), (0, 1), (-1, 0), (0, 1)])
    cells = [tuple(c) for c in res.trajectory]
    assert cells[:7] == [(0, 1), (1, 1), (1, 0), (2, 0), (2, 1), (1, 1), (1, 2)]
    assert res.status == "unreachable" and cells[7:] == [(1, 1), (1, 2), (1, 1), (0, 1)]
    never = run(give_way=0)
    assert [tuple(c) for c in never.trajectory] == [(0, 1), (1, 1)] and never.waits == 40
    assert never.give_way_steps == never.frame_give_ways == 0
    # every bad value is an InputError naming the parameter, never a ValueError or an
    # OverflowError from int() (a string, nan, inf) and never a float taken as its int
    for bad in (-1, 2.5, 2.0, True, None, "a", float("nan"), float("inf")):
        with pytest.raises(InputError, match="give_way must be an integer"):
            run(give_way=bad)


@pytest.mark.parametrize("c", [1.0, 1.5, 2.0])
def test_clearance_band_is_entered_only_to_leave_it(c):
    s = np.zeros((30, 30), dtype=np.uint8)
    s[8:22, 14] = BLOCKED
    s[14, 4:12] = BLOCKED
    grid = Grid(s)
    # start inside the band (next to the wall), goal far from walls
    res = navigate(grid, (13, 10), (26, 26), DPlusPlus(6), clearance=c)
    assert res.status == "reached"
    known_dist = []
    for x, y in res.trajectory:
        known_dist.append(true_clearance(grid.state, (int(x), int(y))))
    # Static, fully observed near the path: clearance along the run never
    # decreases while the robot is inside the band, and stays above C outside.
    for d0, d1 in itertools.pairwise(known_dist):
        if d1 <= c:
            assert d0 <= c and d1 > d0
    assert res.min_clearance == pytest.approx(min(known_dist))


def test_clearance_layer_updates_incrementally():
    k = np.zeros((10, 10), dtype=np.uint8)
    layer = Clearance(1.5, 10, 10)
    layer.update(k.copy(), np.empty((0, 2), dtype=np.int64), (0, 0), (9, 9))
    k[5, 5] = BLOCKED
    ch = layer.update(k, np.array([[5, 5]]), (0, 0), (9, 9))
    band = {(int(x), int(y)) for x, y in ch}
    assert band == {(x, y) for x in range(4, 7) for y in range(4, 7)}  # Euclid <= 1.5: the 3x3
    assert (layer.state == BLOCKED).sum() == 9
    k[5, 5] = 0  # the obstacle (a moving object) is gone
    layer.update(k, np.array([[5, 5]]), (0, 0), (9, 9))
    assert (layer.state == BLOCKED).sum() == 0


def test_diffdrive_actions_and_time():
    s = np.zeros((8, 8), dtype=np.uint8)
    s[3, 1:7] = BLOCKED
    robot = DiffDrive(heading="N", forward_s=0.7, turn_s=0.4)
    res = navigate(Grid(s), (1, 6), (6, 1), DPlusPlus(3, connectivity=4), robot=robot)
    assert res.status == "reached"
    # replay the actions: each forward moves one cell along the heading
    heading = "N"
    order = "NESW"
    step = {"N": (0, -1), "E": (1, 0), "S": (0, 1), "W": (-1, 0)}
    pos = (1, 6)
    cells = [pos]
    for a in res.actions:
        if a == "right":
            heading = order[(order.index(heading) + 1) % 4]
        elif a == "left":
            heading = order[(order.index(heading) - 1) % 4]
        elif a == "forward":
            pos = (pos[0] + step[heading][0], pos[1] + step[heading][1])
            cells.append(pos)
    assert cells == [tuple(c) for c in res.trajectory.tolist()]
    dur = {"forward": 0.7, "left": 0.4, "right": 0.4, "wait": robot.wait_s}
    assert res.sim_time_s == pytest.approx(sum(dur[a] for a in res.actions))
    assert np.all(np.abs(np.diff(res.trajectory, axis=0)).sum(axis=1) == 1)


def test_diffdrive_needs_four_connected_planner():
    with pytest.raises(ValueError, match="connectivity 4"):
        navigate(Grid.empty(5, 5), (0, 0), (4, 4), DPlusPlus(2), robot=DiffDrive())


def test_random_objects_placement():
    grid = Grid.empty(20, 20)
    obs = random_objects(grid, 5, 10.0, seed=2, avoid=((0, 0), (19, 19)))
    assert len({o.position for o in obs}) == 5
    for o in obs:  # none within two cells (Chebyshev) of the start or the goal
        assert max(abs(o.position[0] - 0), abs(o.position[1] - 0)) > 2
        assert max(abs(o.position[0] - 19), abs(o.position[1] - 19)) > 2
    assert (
        random_objects(grid, 5, 10.0, seed=2)[0].position == random_objects(grid, 5, 10.0, seed=2)[0].position
    )
    with pytest.raises(ValueError):
        random_objects(Grid.empty(3, 3), 50, 1.0, seed=0)


def test_random_objects_keep_off_the_cells_other_objects_take():
    # The paper's floor with its scripted object: a walker drawn onto that object is drawn again;
    # the others are where they were without it (their seeds' runs are unchanged).
    sc = get_scenario("paper-robot-dynamic")
    grid = sc.make_grid()
    taken = [c for ob in sc.make_objects() for c in ob.cells()]
    moved = 0
    for seed in range(40):
        before = [o.position for o in random_objects(grid, 2, 10.0, seed, avoid=(sc.start, sc.goal))]
        after = [
            o.position for o in random_objects(grid, 2, 10.0, seed, avoid=(sc.start, sc.goal), taken=taken)
        ]
        assert not set(after) & set(taken) and len(set(after)) == 2
        if set(before) & set(taken):
            moved += 1
        else:
            assert after == before
    assert moved >= 2  # seeds 11 and 14 met it
    DynamicWorld(grid, sc.make_objects() + random_objects(grid, 2, 10.0, 11, (sc.start, sc.goal), taken))


def test_objects_wait_for_kept_out_cells_and_held_ones_retry():
    grid = Grid.empty(5, 1)
    ob = MovingObject((0, 0), speed=1.0, mode="bounce", path=[(0, 0), (1, 0), (2, 0)])
    w = DynamicWorld(grid, [ob])
    w.advance(1.0, keep_out=[(1, 0)])  # its next cell is kept out: it waits
    assert ob.position == (0, 0)
    w.advance(2.0, hold=[0])  # held: no step now, retried a period later
    assert ob.position == (0, 0)
    w.advance(3.0)
    assert ob.position == (1, 0)
    assert not w.move_back(0, (1, 0))  # already there
    assert w.move_back(0, (0, 0)) and ob.position == (0, 0) and w.object_at((1, 0)) == -1
    walker = MovingObject((2, 0), speed=1.0, mode="random")
    w = DynamicWorld(grid, [walker], seed=3)
    for t in range(1, 20):  # a random walker goes another way, never into a kept-out cell
        w.advance(float(t), keep_out=[(3, 0)])
        assert walker.position != (3, 0)


def test_true_clearance():
    s = np.zeros((5, 5), dtype=np.uint8)
    s[0, 0] = BLOCKED
    assert true_clearance(s, (3, 4)) == pytest.approx(5.0)
    assert math.isinf(true_clearance(np.zeros((5, 5), dtype=np.uint8), (2, 2)))


def test_scenarios_are_listed():
    assert set(SCENARIOS) == {"paper-dynamic", "paper-robot-dynamic", "paper-robot-maze"}
    with pytest.raises(ValueError, match="unknown scenario"):
        get_scenario("nope")


def test_unique_cells_matches_numpy_row_unique():
    rng = np.random.default_rng(5)
    for h, w, n in ((1, 1, 3), (7, 3, 40), (64, 200, 5000)):
        xs, ys = rng.integers(0, w, n), rng.integers(0, h, n)
        expect = np.unique(np.stack([xs, ys], axis=1), axis=0)
        got = unique_cells(xs, ys, h)
        assert got.dtype == np.int64 and np.array_equal(got, expect)
    assert unique_cells(np.array([], dtype=np.int64), np.array([], dtype=np.int64), 4).shape == (0, 2)


def test_objects_too_fast_for_the_robot_are_refused():
    from dplusplus.errors import InputError
    from dplusplus.world.objects import MAX_STEPS_PER_ACTION

    grid = Grid.empty(10, 10)
    fast = MAX_STEPS_PER_ACTION / 0.02 * 1.01  # just over the limit in one 20 ms cycle
    with pytest.raises(InputError, match=r"steps during one 0\.02 s robot action"):
        navigate(grid, (0, 0), (9, 9), DPlusPlus(2), objects=[MovingObject((5, 5), fast)])
    # the robot's longest action counts: a diffdrive's 0.6 s forward move
    with pytest.raises(InputError, match=r"0\.6 s"):
        navigate(
            grid,
            (0, 0),
            (9, 9),
            DPlusPlus(2, connectivity=4),
            robot=DiffDrive(),
            objects=[MovingObject((5, 5), MAX_STEPS_PER_ACTION / 0.6 * 1.01)],
        )
    # just under the limit runs, and the world plays every step
    ob = MovingObject((5, 5), MAX_STEPS_PER_ACTION / 0.02 * 0.99)
    res = navigate(grid, (0, 0), (9, 9), DPlusPlus(2), objects=[ob], max_steps=3)
    assert res.steps + res.waits <= 3 and ob._next_t > 3 * 0.02
