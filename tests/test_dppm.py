"""D++M: D++'s window search with a learned cost-to-goal and a hard budget."""

from __future__ import annotations

import heapq
import itertools
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dplusplus as dpp
from dplusplus import Grid, WindowSensor, navigate, plan
from dplusplus.errors import InputError
from dplusplus.planners.dpp import DPlusPlus
from dplusplus.planners.dppm import DPlusPlusM
from dplusplus.planners.registry import make_planner
from dplusplus.simulation.scenarios import get_scenario
from dplusplus.world.grid import BLOCKED
from dplusplus.world.motion import DiffDrive
from dplusplus.world.moves import DX, DY, SQRT2, can_step
from helpers import Recorder


def u_trap() -> np.ndarray:
    """A U open towards the start, whose bottom faces the goal."""
    s = np.zeros((60, 60), dtype=np.uint8)
    s[10:50, 40] = 1
    s[10, 15:41] = 1
    s[49, 15:41] = 1
    return s


def goal_distances(state: np.ndarray, goal) -> np.ndarray:
    """True cost to ``goal`` of every cell (8-connected, no corner cutting): Dijkstra."""
    h, w = state.shape
    dist = np.full((h, w), np.inf)
    dist[goal[1], goal[0]] = 0.0
    queue = [(0.0, goal)]
    while queue:
        d, (x, y) = heapq.heappop(queue)
        if d > dist[y, x]:
            continue
        for k in range(8):
            if can_step(state, x, y, DX[k], DY[k], False):
                nx, ny = x + int(DX[k]), y + int(DY[k])
                nd = d + (1.0 if k < 4 else SQRT2)
                if nd < dist[ny, nx]:
                    dist[ny, nx] = nd
                    heapq.heappush(queue, (nd, (nx, ny)))
    return dist


def test_api_names_and_registry():
    assert dpp.DPlusPlusM is DPlusPlusM
    p = make_planner("dppm", detective_range=7, connectivity=4)
    assert isinstance(p, DPlusPlusM) and p.name == "dppm"
    assert p.detective_range == 7 and p.connectivity == 4
    q = DPlusPlusM(range=5, budget=100)
    assert q.detective_range == 5 and q.budget == 100 and q.reserve == 25


@pytest.mark.parametrize(
    "kwargs",
    [
        {"range": 0},
        {"range": 2.5},
        {"budget": 7},
        {"budget": 100.5},
        {"connectivity": 6},
        {"update": "lrta"},
        {"carry": 0},
        {"carry": 1.5},
        {"rise": -1.0},
    ],
)
def test_bad_options(kwargs):
    with pytest.raises(InputError):
        DPlusPlusM(**kwargs)


def test_straight_line_on_an_empty_map():
    res = navigate(Grid.empty(30, 30), (0, 0), (29, 29), DPlusPlusM(5), WindowSensor(5))
    assert res.status == "reached" and res.steps == 29


def test_u_trap_escape_is_shorter_than_dpp_and_budgeted():
    grid = Grid(u_trap())
    rec = Recorder(DPlusPlusM(3, budget=64))
    res = navigate(grid, (30, 30), (55, 30), rec, WindowSensor(3))
    assert res.status == "reached"
    assert max(d.closed for d in rec.decisions) <= 64
    ref = Recorder(DPlusPlus(3))
    navigate(grid, (30, 30), (55, 30), ref, WindowSensor(3))
    # D++ widens in the U: one cycle searches far beyond the budget.
    assert max(d.closed for d in ref.decisions) > 64


@pytest.mark.parametrize(("update", "repair"), [("rtaa", False), ("lss", False), ("rtaa", True)])
def test_learned_h_never_decreases_and_stays_admissible(update, repair):
    state = u_trap()
    grid = Grid(state)
    goal = (55, 30)
    p = DPlusPlusM(3, budget=64, update=update, goal_repair=repair)
    snapshots = []

    class Watch(Recorder):
        def decide(self, knowledge, robot, changed=None):
            d = super().decide(knowledge, robot, changed)
            snapshots.append(self.inner.h.copy())
            return d

    navigate(grid, (30, 30), goal, Watch(p), WindowSensor(3))
    for a, b in itertools.pairwise(snapshots):
        learned = a > 0
        assert (b[learned] >= a[learned]).all()
    final = snapshots[-1]
    learned = final > 0
    assert learned.sum() > 100
    # admissible: never above the true cost to the goal, on every learned cell
    true = goal_distances(state, goal)
    assert (final[learned] <= true[learned] + 1e-9).all()


def test_goal_search_raises_h_to_the_distance_to_the_goal_within_its_quota():
    state = u_trap()
    goal = (55, 30)
    # goal_skip off: no cycle runs here to report an obstacle learned, so that a
    # second pass starts (on the same knowledge) when the first ends
    p = DPlusPlusM(3, budget=64, goal_skip=False)
    p.reset(60, 60, (30, 30), goal)
    knowledge = state.copy()  # the whole map known: a pass is the exact distance
    done = []
    while p._bs[0] < 2:  # until the first pass has closed every cell and a second starts
        done.append(p._goal_step(knowledge, 16))
    assert max(done) == 16 and sum(done) > 3000
    true = goal_distances(state, goal)
    h = p.h
    free = np.isfinite(true) & (true > 0)
    # h is the larger of the octile distance (stored as 0) and the true distance
    assert np.allclose(h[free & (h > 0)], true[free & (h > 0)])
    assert (h[free] > 0).sum() > 1000  # behind the U the octile distance is far too low
    learned_before = h.copy()
    off = DPlusPlusM(3, budget=64, goal_search=False)
    off.reset(60, 60, (30, 30), goal)
    assert off._goal_step(knowledge, 16) == 0 and not (off.h > 0).any()
    # a second pass on a knowledge with fewer obstacles never lowers h
    for _ in range(500):
        p._goal_step(np.zeros_like(state), 16)
    assert (p.h >= learned_before).all()


def test_a_search_carried_over_in_a_dead_end_waits_within_the_budget():
    grid = Grid(u_trap())
    runs = {}
    for carry in (1, 8):
        rec = Recorder(DPlusPlusM(3, budget=64, carry=carry, rise=0.0))
        res = navigate(grid, (30, 30), (55, 30), rec, WindowSensor(3))
        assert res.status == "reached"
        assert all(d.closed <= 64 for d in rec.decisions)
        waits = [d for d in rec.decisions if d.status == "wait"]
        runs[carry] = (res, waits)
    assert not runs[1][1]  # carry 1: every search is acted on at once
    res, waits = runs[8]
    assert waits and all(d.move is None and d.closed > 0 for d in waits)
    # the robot waits where it stood: waits add cycles, not trajectory
    assert res.waits == len(waits) and len(res.trajectory) == res.steps + 1


@pytest.mark.parametrize("budget", [8, 30, 200])
def test_budget_is_never_exceeded(budget):
    rng = np.random.default_rng(3)
    state = (rng.random((40, 40)) < 0.3).astype(np.uint8)
    start, goal = (1, 1), (38, 38)
    state[1, 1] = state[38, 38] = 0
    grid = Grid(state)
    rec = Recorder(DPlusPlusM(6, budget=budget))
    res = navigate(grid, start, goal, rec, WindowSensor(6))
    assert res.status == ("reached" if plan(grid, start, goal).found else "unreachable")
    assert rec.decisions and all(d.closed <= budget for d in rec.decisions)
    if budget < 169:  # the window holds more cells than the search may close
        assert any(d.closed == budget - rec.inner.reserve for d in rec.decisions)


def test_first_move_work_does_not_grow_with_the_map():
    closed = []
    for n in (256, 4096):
        p = DPlusPlusM(10)
        p.reset(n, n, (5, 5), (250, 250))
        knowledge = np.full((n, n), 2, dtype=np.uint8)  # all unknown
        d = p.decide(knowledge, (5, 5))
        assert d.move == (6, 6)
        closed.append(d.closed)
    assert closed[0] == closed[1] <= p.budget - p.reserve


NO_LOAD_IN_A_CYCLE = """
import sys
from numba.core.registry import CPUDispatcher
import dplusplus as dpp
from dplusplus.planners.dppm import DPlusPlusM

def signatures():
    return {(m, n): len(f.signatures) for m, mod in list(sys.modules.items())
            if m.startswith("dplusplus") for n, f in vars(mod).items() if isinstance(f, CPUDispatcher)}

loaded = []
class Watched(DPlusPlusM):
    def decide(self, knowledge, robot, changed=None):
        before = signatures()
        d = super().decide(knowledge, robot, changed)
        after = signatures()
        loaded.extend(k for k in after if after[k] != before.get(k, 0))
        return d

import numpy as np
from dplusplus.world.grid import BLOCKED
state = np.zeros((18, 30), dtype=np.uint8)
state[12, 12:] = BLOCKED  # a wall to go round: searches, then paths followed
grid = dpp.Grid(state)
r = dpp.navigate(grid, (0, 0), (29, 17), Watched(3, goal_repair=sys.argv[1] == "repair"),
                 dpp.WindowSensor(3), max_steps=400)
print(r.status, sorted(set(loaded)))
"""


@pytest.mark.parametrize("mode", ["default", "repair"])
def test_no_kernel_is_loaded_inside_a_cycle(tmp_path, mode):
    # A fresh process: in this one, other tests have loaded every kernel already.
    from helpers import subprocess_env

    out = subprocess.run(
        [sys.executable, "-c", NO_LOAD_IN_A_CYCLE, mode],
        capture_output=True,
        text=True,
        timeout=300,
        env=subprocess_env(),
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[0] == "reached"
    assert out.stdout.strip().endswith("[]"), out.stdout


def test_unreachable_when_enclosed():
    s = np.zeros((40, 40), dtype=np.uint8)
    s[8:13, 8] = s[8:13, 12] = s[8, 8:13] = s[12, 8:13] = 1
    res = navigate(Grid(s), (10, 10), (30, 30), DPlusPlusM(5))
    assert res.status == "unreachable" and res.steps <= 2


def test_unreachable_goal_in_a_closed_box_ends():
    s = np.zeros((40, 40), dtype=np.uint8)
    s[28:33, 28] = s[28:33, 32] = s[28, 28:33] = s[32, 28:33] = 1
    for r in (1, 4):
        res = navigate(Grid(s), (2, 2), (30, 30), DPlusPlusM(r, budget=64))
        assert res.status == "unreachable" and res.steps < 4 * 40 * 40


def test_four_connected_moves_only_along_axes():
    res = navigate(Grid.empty(12, 12), (0, 0), (11, 11), DPlusPlusM(3, connectivity=4), WindowSensor(3))
    assert res.status == "reached"
    steps = np.diff(np.array(res.trajectory), axis=0)
    assert (np.abs(steps).sum(axis=1) == 1).all()


def run_scenario(name: str, seed: int):
    sc = get_scenario(name)
    s = sc.settings
    robot = DiffDrive() if s["robot"] == "diffdrive" else None
    planner = DPlusPlusM(s["range"], connectivity=4 if robot else 8)
    return navigate(
        sc.make_grid(),
        sc.start,
        sc.goal,
        planner,
        objects=sc.make_objects(),
        seed=seed,
        clearance=s["clearance"],
        robot=robot,
        cycle_s=s["cycle_ms"] / 1000,
    )


@pytest.mark.parametrize("seed", range(5))
def test_paper_dynamic_no_robot_caused_collisions(seed):
    res = run_scenario("paper-dynamic", seed)
    assert res.status == "reached" and res.collisions == 0


def test_diffdrive_robot_scenario():
    res = run_scenario("paper-robot-dynamic", 0)
    assert res.status == "reached" and res.collisions == 0
    assert set(res.actions) <= {"left", "right", "forward", "wait"}


def test_clearance_is_kept():
    s = np.zeros((20, 30), dtype=np.uint8)
    s[0:14, 10] = 1
    s[6:20, 20] = 1
    res = navigate(Grid(s), (2, 2), (27, 17), DPlusPlusM(4), WindowSensor(4), clearance=1.0)
    assert res.status == "reached" and res.collisions == 0
    assert res.min_clearance >= 1.0


def test_decide_refuses_a_robot_off_the_map_or_another_map_size():
    p = DPlusPlusM(3)
    p.reset(20, 10, (0, 0), (19, 9))
    knowledge = np.full((10, 20), 2, dtype=np.uint8)
    with pytest.raises(ValueError, match="outside the 20x10 map"):
        p.decide(knowledge, (20, 0))
    with pytest.raises(ValueError, match="reset for 20x10"):
        p.decide(np.full((20, 20), 2, dtype=np.uint8), (0, 0))


maps = st.integers(3, 12).flatmap(
    lambda w: st.integers(3, 12).flatmap(
        lambda h: st.tuples(
            st.just((w, h)),
            st.lists(st.integers(0, 99), min_size=w * h, max_size=w * h),
            st.integers(5, 45),
            st.integers(0, w * h - 1),
            st.integers(0, w * h - 1),
            st.integers(1, 6),
            st.integers(1, 6),
            st.sampled_from([4, 8]),
            st.sampled_from([8, 20, 2048]),
            st.booleans(),
            st.booleans(),
            st.sampled_from(["rtaa", "lss"]),
            st.sampled_from([1, 3]),
            st.sampled_from([0.0, None]),
            st.booleans(),
            st.booleans(),
            st.sampled_from([0.0, 1.0, 16.0]),
            st.sampled_from(["straight", "deep", "fan", "start"]),
            st.booleans(),
        )
    )
)


@settings(max_examples=400, deadline=None)
@given(maps)
def test_property_reaches_iff_astar_finds_a_path(case):
    (
        (w, h),
        noise,
        density,
        si,
        gi,
        r,
        s,
        conn,
        budget,
        extend,
        follow,
        update,
        carry,
        rise,
        gs,
        skip,
        rest,
        ties,
        repair,
    ) = case
    state = (np.array(noise).reshape(h, w) < density).astype(np.uint8)
    start, goal = (si % w, si // w), (gi % w, gi // w)
    state[start[1], start[0]] = state[goal[1], goal[0]] = 0
    grid = Grid(state)
    solvable = plan(grid, start, goal, connectivity=conn).found
    rec = Recorder(
        DPlusPlusM(
            r,
            budget=budget,
            connectivity=conn,
            extend=extend,
            follow=follow,
            update=update,
            carry=carry,
            rise=rise,
            goal_search=gs,
            goal_skip=skip,
            goal_rest=rest,
            ties=ties,
            goal_repair=repair,
        )
    )
    # navigate() checks every move against the true map and raises on an illegal one.
    res = navigate(grid, start, goal, rec, WindowSensor(s), max_steps=4 * w * h)
    assert res.status == ("reached" if solvable else "unreachable")
    assert all(state[y, x] == 0 for x, y in res.trajectory)
    assert all(d.closed <= budget for d in rec.decisions)


def test_unknown_suite_and_warm_up_know_dppm():
    from dplusplus.bench import unknown
    from dplusplus.planners.warmup import PLANNER_WARMERS

    for quick in (True, False):
        rows = [c for c in unknown.planner_configs(quick) if c["planner"] == "dppm"]
        assert rows and all(c["sensor"] == unknown.BASELINE_SENSOR for c in rows)
    assert "dppm" in PLANNER_WARMERS
    PLANNER_WARMERS["dppm"]()


def test_goal_search_spends_what_the_cycle_leaves_within_the_budget():
    # An open map with a wall: the robot follows paths for many cycles, and the goal
    # search's pass (about 3,600 cells) outlasts a cycle's budget of 64.
    state = np.zeros((60, 60), dtype=np.uint8)
    state[5:55, 30] = 1
    grid = Grid(state)
    runs = {}
    for share, spare in ((1.0, True), (0.25, False)):
        rec = Recorder(DPlusPlusM(3, budget=64, goal_share=share, spare_reserve=spare))
        res = navigate(grid, (5, 30), (55, 30), rec, WindowSensor(3))
        assert res.status == "reached"
        assert all(d.closed <= 64 for d in rec.decisions)
        runs[share] = rec
    # with the flood idle, a path-following cycle gives the goal search all of the
    # budget: the search's share and the flood's unused reserve
    assert max(d.closed for d in runs[1.0].decisions) == 64
    # the share of the older rule leaves most of a path-following cycle idle
    cap = 64 - runs[0.25].inner.reserve
    assert max(d.closed for d in runs[0.25].decisions) <= cap
    # so a goal-search pass ends sooner: more passes in the same run
    assert runs[1.0].inner._bs[0] > runs[0.25].inner._bs[0]


def test_goal_share_is_checked():
    with pytest.raises(InputError, match="goal_share"):
        DPlusPlusM(3, goal_share=1.5)
    with pytest.raises(InputError, match="goal_rest"):
        DPlusPlusM(3, goal_rest=-0.1)


def test_goal_search_starts_no_pass_while_no_obstacle_was_learned_since_the_last_began():
    state = u_trap()
    grid = Grid(state)
    runs = {}
    for skip in (True, False):
        # the sensor sees the whole map in the first cycle: no obstacle is learned later
        rec = Recorder(DPlusPlusM(3, budget=512, goal_skip=skip, goal_rest=0))
        res = navigate(grid, (30, 30), (55, 30), rec, WindowSensor(60))
        assert res.status == "reached"
        runs[skip] = (rec.inner, res)
    skipping, repeating = runs[True][0], runs[False][0]
    assert repeating._bs[0] > 1  # without the rule, pass after pass on the same knowledge
    assert skipping._bs[0] == 1  # with it, the one pass: the others would repeat it
    # the passes skipped would have written the same values: the same h, the same run
    assert np.array_equal(skipping.h, repeating.h)
    assert np.array_equal(runs[True][1].trajectory, runs[False][1].trajectory)
    assert runs[True][1].expanded_total < runs[False][1].expanded_total
    # obstacles learned on the way start new passes
    rec = Recorder(DPlusPlusM(3, budget=512, goal_rest=0))
    assert navigate(grid, (30, 30), (55, 30), rec, WindowSensor(3)).status == "reached"
    assert rec.inner._bs[0] > 1


def test_goal_search_rests_on_a_path_to_the_goal_where_a_pass_is_short():
    grid = Grid(np.zeros((40, 40), dtype=np.uint8))
    runs = {}
    for rest in (1.0, 0.0):
        # goal_skip off: on this empty map it would end the goal search after one pass
        rec = Recorder(DPlusPlusM(3, goal_rest=rest, goal_skip=False))
        res = navigate(grid, (2, 2), (30, 30), rec, WindowSensor(3))
        assert res.status == "reached"
        runs[rest] = (rec, res)
    rec, res = runs[1.0]
    found = next(i for i, d in enumerate(rec.decisions) if d.waypoint == (30, 30))
    # the first pass (1,600 cells, within one cycle's budget) ends in the cycle that
    # found the path to the goal; then the goal search rests (the flood's trigger is later)
    assert 0 < rec.inner._last_pass <= rec.inner.budget
    assert all(d.closed == 0 for d in rec.decisions[found + 1 :])
    assert len(rec.decisions) > found + 10
    # with goal_rest 0 it runs on; h decides nothing on this path: the same run
    rec0, res0 = runs[0.0]
    assert sum(d.closed for d in rec0.decisions[found + 1 :]) > 0
    assert np.array_equal(res.trajectory, res0.trajectory)


def test_straight_ties_drive_straight_first_and_diagonally_last():
    # open ground: every path that runs monotonically towards the goal is shortest, and
    # the two tie orders pick the two ends of that fan
    grid = Grid(np.zeros((20, 50), dtype=np.uint8))
    start, goal = (2, 2), (40, 12)
    runs = {}
    for ties in ("straight", "deep"):
        res = navigate(grid, start, goal, DPlusPlusM(3, ties=ties), WindowSensor(3))
        assert res.status == "reached"
        steps = np.diff(res.trajectory, axis=0)
        runs[ties] = (res, (steps != 0).all(axis=1))  # True: a diagonal step
    optimal = 28 + 10 * SQRT2
    for res, _ in runs.values():
        assert res.length == pytest.approx(optimal)
    # after D++'s first move (the window search, the same in both), straight steps
    # first and then only diagonal ones
    diagonal = runs["straight"][1][1:]
    first = int(np.argmax(diagonal))
    assert not diagonal[:first].any() and diagonal[first:].all() and first > 10
    # the larger-g order dives diagonally first
    assert runs["deep"][1][1:6].all()


def test_fan_ties_drive_the_straight_order_on_open_ground():
    # nothing known between the robot and the goal: h stays the octile distance, every
    # cell of the fan is equally short, and "fan" drives the straight order's route
    grid = Grid(np.zeros((20, 50), dtype=np.uint8))
    start, goal = (2, 2), (40, 12)
    trajectories = {}
    for ties in ("fan", "straight", "deep"):
        res = navigate(grid, start, goal, DPlusPlusM(3, ties=ties), WindowSensor(3))
        assert res.status == "reached"
        assert res.length == pytest.approx(28 + 10 * SQRT2)
        trajectories[ties] = np.asarray(res.trajectory)
    assert np.array_equal(trajectories["fan"], trajectories["straight"])
    assert not np.array_equal(trajectories["fan"], trajectories["deep"])
    # D++'s first move (the first cycle's window search) is the deep order's in all
    assert {tuple(t[1]) for t in trajectories.values()} == {tuple(trajectories["deep"][1])}


def test_start_ties_go_straight_until_an_obstacle_lengthens_the_way_then_deep():
    # a wall across the straight line: both orders drive straight along it until its
    # end; past it "start" has left the open start (the robot's h rose above the octile
    # distance) and dives diagonally, as the deep order does, where "straight" goes on
    # straight first
    state = np.zeros((24, 60), dtype=np.uint8)
    state[0:10, 8] = BLOCKED
    start, goal = (4, 3), (50, 20)
    runs = {}
    for ties in ("start", "straight"):
        planner = DPlusPlusM(3, ties=ties)
        res = navigate(Grid(state), start, goal, planner, WindowSensor(3))
        assert res.status == "reached"
        t = np.asarray(res.trajectory)
        past = int(np.argmax(t[:, 1] >= 10))  # where the robot clears the wall's end
        diagonal = (np.diff(t[past:], axis=0) != 0).all(axis=1)
        runs[ties] = (planner, t, past, diagonal)
    planner, t, past, diagonal = runs["start"]
    assert not planner._in_fan
    assert np.array_equal(t[: past + 1], runs["straight"][1][: past + 1])
    first_straight = int(np.argmin(diagonal))
    assert first_straight > 5 and not diagonal[first_straight:].any()  # diagonal, then straight
    _, _, _, diagonal = runs["straight"]
    first_diagonal = int(np.argmax(diagonal))
    assert first_diagonal > 5 and diagonal[first_diagonal:].all()  # straight, then diagonal


def test_fan_ties_keep_the_deep_order_where_h_was_learned():
    from dplusplus.planners.dppm import TIE_DEEP, TIE_FAN, TIE_STRAIGHT, TIE_TOL, TILE, _straight_at, node_of

    tw, gx, gy = 1, 10, 0  # a map of one tile
    hl = np.zeros(TILE * TILE, dtype=np.float64)
    v = node_of(2, 3, tw)  # octile distance to (10, 0): 8 - 3 + 3 sqrt 2
    octile_v = 5 + 3 * SQRT2
    assert _straight_at(TIE_FAN, hl, v, tw, gx, gy, True)  # not learned yet
    hl[v] = octile_v + TIE_TOL / 10  # a goal search pass found the straight-line distance
    assert _straight_at(TIE_FAN, hl, v, tw, gx, gy, True)
    hl[v] = octile_v + 2.0  # an obstacle known between the cell and the goal
    assert not _straight_at(TIE_FAN, hl, v, tw, gx, gy, True)
    assert _straight_at(TIE_STRAIGHT, hl, v, tw, gx, gy, True)
    hl[v] = 0.0
    assert not _straight_at(TIE_DEEP, hl, v, tw, gx, gy, True)


def test_straight_waypoint_rule_counts_near_equal_f_as_a_tie():
    from dplusplus.planners.dppm import TIE_TOL, preferred_straight

    new, old = np.int64(0), np.int64(1)
    # f equal but for rounding: the larger step count wins, NEW before OLD first
    assert preferred_straight(10.0 + TIE_TOL / 10, new, 8.0, 10.0, new, 7.0)
    assert not preferred_straight(10.0 - TIE_TOL / 10, new, 6.0, 10.0, new, 7.0)
    assert preferred_straight(10.0, new, 1.0, 10.0, old, 7.0)
    # a lower f beyond the tolerance wins whatever its count
    assert preferred_straight(10.0 - 10 * TIE_TOL, old, 0.0, 10.0, new, 7.0)


def test_ties_is_checked():
    with pytest.raises(InputError, match="ties"):
        DPlusPlusM(3, ties="wide")


def test_goal_repair_passes_start_below_the_learned_obstacles_and_keep_h_admissible():
    # A 64 x 64 map of wall rows with gaps: the robot learns walls far from the goal, so
    # a repair pass keeps the cells nearer the goal and closes fewer cells than a full one.
    state = np.zeros((64, 64), dtype=np.uint8)
    for y in range(8, 60, 8):
        state[y, :] = 1
        state[y, (y * 7) % 60 + 2] = 0
    grid = Grid(state)
    start, goal = (60, 62), (2, 1)

    class Watch(Recorder):
        """Records, at each pass's start, its kept level, the cells of the last pass and
        whether it began while another was under way."""

        levels: list[int]
        passes: list[int]
        restarts: list[bool]

        def decide(self, knowledge, robot, changed=None):
            p = self.inner
            before, live = int(p._bs[0]), bool(p._bs[6] or p._rs[0])
            d = super().decide(knowledge, robot, changed)
            if int(p._bs[0]) != before:  # a pass began
                self.levels.append(int(p._rs[4]))
                self.passes.append(p._last_pass)
                self.restarts.append(live)
            return d

    runs = {}
    for repair in (False, True):
        p = DPlusPlusM(3, budget=64, goal_repair=repair, goal_rest=0)
        rec = Watch(p)
        rec.levels, rec.passes, rec.restarts = [], [], []
        res = navigate(grid, start, goal, rec, WindowSensor(3))
        assert res.status == "reached"
        assert all(d.closed <= 64 for d in rec.decisions)
        final = p.h
        learned = final > 0
        true = goal_distances(state, goal)
        assert (final[learned] <= true[learned] + 1e-9).all()
        runs[repair] = (rec.levels, [c for c in rec.passes if c > 0], rec.restarts)
    full_levels, full_passes, full_restarts = runs[False]
    levels, passes, restarts = runs[True]
    assert set(full_levels) == {0}  # without goal_repair every pass starts at the goal
    assert not any(full_restarts)  # and only once the last one ended
    assert max(levels) > 0  # repair passes kept the cells below a level
    assert any(restarts)  # obstacles learned nearer the goal began a pass again
    assert min(passes) < min(full_passes)


def test_goal_repair_after_a_cell_learned_blocked_in_the_first_cycle_is_free_again():
    # A cell learned blocked before the goal search's first pass and free once a pass has
    # run: the next pass is a full one (a repair's seeds could exceed the true distances).
    from dplusplus.world.grid import BLOCKED, FREE, UNKNOWN

    p = DPlusPlusM(3, budget=64, goal_repair=True, goal_rest=0)
    p.reset(20, 20, (0, 0), (19, 19))
    knowledge = np.full((20, 20), UNKNOWN, dtype=np.uint8)
    knowledge[0:4, 0:4] = FREE
    knowledge[1, 2] = BLOCKED
    seen = np.array([(x, y) for y in range(4) for x in range(4)], dtype=np.int64)
    p.decide(knowledge, (0, 0), seen)  # the first cycle: no pass yet
    p.decide(knowledge, (0, 0), seen[:0])
    assert p._bdist is not None and not p._news_full  # a pass began; nothing freed
    knowledge[1, 2] = FREE
    p.decide(knowledge, (0, 0), np.array([(2, 1)], dtype=np.int64))
    assert p._news_full


def test_goal_repair_is_checked():
    with pytest.raises(InputError, match="goal_repair"):
        DPlusPlusM(3, goal_repair="yes")
