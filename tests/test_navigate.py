"""The simulator loop: sensing, legality checks, results."""

from __future__ import annotations

import numpy as np
import pytest

from dplusplus import (
    AStarReplan,
    Decision,
    DPlusPlus,
    Grid,
    IllegalMoveError,
    Knowledge,
    WindowSensor,
    navigate,
    plan,
)
from dplusplus.world.grid import BLOCKED, FREE, UNKNOWN
from helpers import NAV_FIELDS


class _Rammer:
    """A deliberately broken planner that drives straight right, walls or not."""

    name = "rammer"
    connectivity = 8
    detective_range = 0  # no window
    old_mask = None

    def reset(self, width, height, start, goal):
        pass

    def decide(self, knowledge, robot, changed=None):
        return Decision(move=(robot[0] + 1, robot[1]))


class _CornerCutter(_Rammer):
    def decide(self, knowledge, robot, changed=None):
        return Decision(move=(robot[0] + 1, robot[1] + 1))


def test_illegal_moves_fail_loudly():
    s = np.zeros((5, 5), dtype=np.uint8)
    s[2, 3] = BLOCKED
    with pytest.raises(IllegalMoveError, match="illegal move"):
        navigate(Grid(s), (0, 2), (4, 2), _Rammer())
    s = np.zeros((5, 5), dtype=np.uint8)
    s[0, 1] = BLOCKED  # (1, 0) blocks the diagonal (0, 0) -> (1, 1)
    with pytest.raises(IllegalMoveError):
        navigate(Grid(s), (0, 0), (4, 4), _CornerCutter())


def test_window_sensor_reveals_only_its_square():
    world = Grid(np.ones((9, 9), dtype=np.uint8) * BLOCKED)
    k = Knowledge(9, 9)
    WindowSensor(2).observe(world, k, 0, 4)
    seen = k.observed
    assert seen[2:7, 0:3].all() and seen.sum() == 15
    assert (k.state[~seen] == UNKNOWN).all()


def test_replanning_astar_reaches_and_is_at_least_optimal():
    s = np.zeros((30, 30), dtype=np.uint8)
    s[5:25, 15] = BLOCKED
    grid = Grid(s)
    res = navigate(grid, (2, 15), (28, 15), AStarReplan(), WindowSensor(3))
    assert res.status == "reached"
    assert res.length >= plan(grid, (2, 15), (28, 15)).length - 1e-9
    res = navigate(grid, (2, 15), (28, 15), AStarReplan(), known_map=True)
    assert res.length == pytest.approx(plan(grid, (2, 15), (28, 15)).length)


def test_replanning_astar_unreachable():
    s = np.zeros((10, 10), dtype=np.uint8)
    s[:, 5] = BLOCKED
    res = navigate(Grid(s), (0, 0), (9, 9), AStarReplan(), WindowSensor(2))
    assert res.status == "unreachable"


def test_result_fields_and_simulated_time():
    res = navigate(Grid.empty(20, 20), (0, 0), (19, 19), DPlusPlus(3), cycle_s=0.02)
    j = res.to_json()
    assert set(j) == NAV_FIELDS
    assert j["steps"] == 19 and len(j["trajectory"]) == 20
    assert j["waits"] == 0 and j["give_way_steps"] == 0  # no objects: nothing to give way to
    assert set(j["cycle_s"]) == {"median", "p99", "max"}
    assert j["first_move_s"] > 0
    # A 10 s cycle dwarfs any compute time: 19 moves take 190 s of simulated time.
    res = navigate(Grid.empty(20, 20), (0, 0), (19, 19), DPlusPlus(3), cycle_s=10.0)
    assert res.sim_time_s == pytest.approx(190.0)


def test_expanded_total_adds_up_the_planners_work():
    class Counted(_Rammer):
        def decide(self, knowledge, robot, changed=None):
            return Decision(move=(robot[0] + 1, robot[1]), closed=7)

    res = navigate(Grid.empty(6, 1), (0, 0), (5, 0), Counted())
    assert res.steps == 5 and res.expanded_total == 35


def test_felt_cells_reach_the_planner():
    # A sensor that sees nothing: the robot learns only by feeling the cell it
    # is about to enter; what it felt must be among the next cycle's changes.
    class Blind:
        name, reach = "blind", 0

        def observe(self, world, knowledge, x, y, heading_deg=0.0, t=0.0):
            return np.empty((0, 2), dtype=np.int64)

    class Recorder(_Rammer):
        def __init__(self):
            self.seen = []

        def decide(self, knowledge, robot, changed=None):
            self.seen.append([tuple(c) for c in changed.tolist()])
            if knowledge[robot[1], robot[0] + 1] == BLOCKED:
                return Decision(move=(robot[0], robot[1] + 1))
            return Decision(move=(robot[0] + 1, robot[1]))

    s = np.zeros((2, 4), dtype=np.uint8)
    s[0, 2] = BLOCKED
    rec = Recorder()
    res = navigate(Grid(s), (0, 0), (1, 1), rec, Blind())
    assert res.status == "reached"
    assert (1, 0) in rec.seen[1] and (2, 0) in rec.seen[2]


def test_step_limit_and_bad_arguments():
    res = navigate(Grid.empty(50, 50), (0, 0), (49, 49), DPlusPlus(2), max_steps=5)
    assert res.status == "step_limit" and res.steps == 5
    with pytest.raises(ValueError, match="outside"):
        navigate(Grid.empty(5, 5), (0, 0), (5, 5), DPlusPlus(2))
    with pytest.raises(ValueError, match="cycle"):
        navigate(Grid.empty(5, 5), (0, 0), (4, 4), DPlusPlus(2), cycle_s=-1)


def test_unknown_cells_of_a_true_map_are_obstacles():
    s = np.full((5, 5), FREE, dtype=np.uint8)
    s[:, 2] = UNKNOWN
    res = navigate(Grid(s), (0, 0), (4, 4), DPlusPlus(2))
    assert res.status == "unreachable"


def test_changed_cells_are_reported_to_planners():
    class Recorder(_Rammer):
        def __init__(self):
            self.seen = []

        def decide(self, knowledge, robot, changed=None):
            self.seen.append(changed.copy())
            return Decision(move=(robot[0] + 1, robot[1]))

    s = np.zeros((5, 8), dtype=np.uint8)
    s[0, 4] = BLOCKED
    rec = Recorder()
    navigate(Grid(s), (0, 2), (7, 2), rec, WindowSensor(2))
    assert len(rec.seen[0]) == 15  # the first 3x5 window: every cell is news
    assert rec.seen[1].tolist() == [[3, 0], [3, 1], [3, 2], [3, 3], [3, 4]]  # a new column
    assert [4, 0] in rec.seen[2].tolist()  # the obstacle, when it comes into view


def test_the_set_up_and_the_warm_up_come_before_the_clock(monkeypatch):
    # navigate's set-up writes a map-sized knowledge; the warm-up must then run again
    # (not just be skipped as already done), before the planner's clock starts at reset
    import sys
    import time

    from dplusplus.planners import warmup

    nav = sys.modules["dplusplus.simulation.navigate"]
    mind = sys.modules["dplusplus.navigation.navigator"]
    body = sys.modules["dplusplus.simulation.world_body"]
    events = []

    class Recording(Knowledge):
        def __init__(self, w, h):
            events.append("knowledge")
            super().__init__(w, h)

    class Planner(_Rammer):
        def reset(self, width, height, start, goal):
            events.append("reset")

    class Clock:  # navigate's time module, recording each reading
        @staticmethod
        def perf_counter():
            events.append("clock")
            return time.perf_counter()

    real, real_clearance, real_argwhere = warmup.warm_up_for, body.true_clearance, mind.np.argwhere
    monkeypatch.setattr(nav, "Knowledge", Recording)
    monkeypatch.setattr(mind, "time", Clock)
    monkeypatch.setattr(
        nav,
        "warm_up_for",
        lambda p, s, clearance=False, again=False: (
            events.append(("warm_up", again)),
            real(p, s, clearance=clearance, again=again),
        )[1],
    )
    monkeypatch.setattr(
        body, "true_clearance", lambda *a: (events.append("clearance"), real_clearance(*a))[1]
    )
    navigate(Grid.empty(4, 1), (0, 0), (3, 0), Planner())
    assert ("warm_up", True) not in events  # the simulator prepares nothing by itself
    events.clear()
    navigate(Grid.empty(4, 1), (0, 0), (3, 0), Planner(), before_clock=nav.prepare_run)
    # the simulator's clearance measure of the start is set-up too: off the clock, which
    # starts just before reset; then each decision is timed by two readings
    assert events[:6] == ["knowledge", "clearance", ("warm_up", True), "clock", "reset", "clock"]
    # a robot given the map: the list of all the cells its planner is told of is set-up too
    events.clear()
    monkeypatch.setattr(mind.np, "argwhere", lambda a: (events.append("argwhere"), real_argwhere(a))[1])
    navigate(Grid.empty(4, 1), (0, 0), (3, 0), Planner(), known_map=True, before_clock=nav.prepare_run)
    assert events[:5] == ["knowledge", "argwhere", "clearance", ("warm_up", True), "clock"]
    assert events.count("argwhere") == 1
    # ... and so is its clearance layer over the whole map: built before the clock, then
    # brought up to date once per decision, on the clock
    from dplusplus.sensing.clearance import Clearance

    real_update = Clearance.update
    monkeypatch.setattr(
        Clearance,
        "update",
        lambda self, *a, **k: (events.append(("layer", len(a[1]))), real_update(self, *a, **k))[1],
    )
    monkeypatch.setattr(
        nav, "warm_up_for", lambda p, s, clearance=False, again=False: events.append(("warm_up", again))
    )
    events.clear()  # (the warm-up's own tiny layer is left out of this record)
    r = navigate(
        Grid.empty(4, 1),
        (0, 0),
        (3, 0),
        Planner(),
        known_map=True,
        clearance=0.5,
        before_clock=nav.prepare_run,
    )
    assert r.status == "reached"
    assert events[:6] == ["knowledge", "argwhere", ("layer", 4), "clearance", ("warm_up", True), "clock"]
    first = events.index("clock")
    assert events[first + 1] == "reset" and events[first + 2][0] == "layer"


def test_the_rehearsal_runs_a_fresh_planner_before_the_clock(monkeypatch):
    # after the warm-up, a tiny run's first cycle goes through the simulator with a new
    # planner of the run's kind; the run's own planner is reset once, after the clock starts
    import sys
    import time

    from dplusplus.planners.dppm import DPlusPlusM

    nav = sys.modules["dplusplus.simulation.navigate"]
    events = []

    class Clock:
        @staticmethod
        def perf_counter():
            events.append("clock")
            return time.perf_counter()

    for cls, kwargs in ((DPlusPlus, {"connectivity": 4}), (DPlusPlusM, {})):
        real_reset = cls.reset
        monkeypatch.setattr(
            cls,
            "reset",
            lambda self, w, h, *a, _r=real_reset: (events.append((id(self), w, h)), _r(self, w, h, *a))[1],
        )
        monkeypatch.setattr(sys.modules["dplusplus.navigation.navigator"], "time", Clock)
        monkeypatch.setattr(
            nav, "rehearse", lambda *a, _r=nav.rehearse: (events.append("rehearse"), _r(*a))[1]
        )
        events.clear()
        planner = cls(3, **kwargs)
        s = np.zeros((9, 12), dtype=np.uint8)
        s[2:7, 5] = BLOCKED
        r = navigate(Grid(s), (0, 4), (11, 4), planner, WindowSensor(3), before_clock=nav.prepare_run)
        mine = [e for e in events if isinstance(e, tuple) and e[0] == id(planner)]
        rehearsal = events[events.index("rehearse") :]  # (the warm-up's own tiny runs come before)
        tiny = [e for e in rehearsal if isinstance(e, tuple) and e[0] != id(planner)]
        assert mine == [(id(planner), 12, 9)]
        assert tiny and all(e[1:3] == (nav.REHEARSAL_W, nav.REHEARSAL_H) for e in tiny)
        start = events.index(mine[0]) - 1
        assert events[start] == "clock" and events.index(tiny[-1]) < start
        monkeypatch.setattr(nav, "rehearse", lambda *a, **k: None)
        bare = navigate(
            Grid(s), (0, 4), (11, 4), cls(3, **kwargs), WindowSensor(3), before_clock=nav.prepare_run
        )
        assert r.status == bare.status == "reached"
        assert r.trajectory.tolist() == bare.trajectory.tolist()
        assert r.expanded_total == bare.expanded_total
        assert np.array_equal(r.knowledge, bare.knowledge)
        monkeypatch.undo()
    # a planner the library does not know is not rehearsed (it could not be made afresh),
    # nor a run with another sensor (whose first run would load the window's kernel too)
    from dplusplus.sensing.los import LineOfSightSensor

    calls = []
    real = nav.Simulator
    monkeypatch.setattr(
        nav,
        "Simulator",
        type(
            "Counting",
            (real,),
            {"__init__": lambda self, *a, **k: (calls.append(1), real.__init__(self, *a, **k))[1]},
        ),
    )
    nav.rehearse(_Rammer(), WindowSensor(2))
    nav.rehearse(DPlusPlus(3), LineOfSightSensor(2))
    assert calls == []
    nav.rehearse(DPlusPlus(3), WindowSensor(2))
    assert calls == [1]


def test_warm_up_again_reruns_the_tiny_problems(monkeypatch):
    from dplusplus.planners import warmup

    warmup.warm_up()
    calls = []
    real = DPlusPlus.decide
    monkeypatch.setattr(DPlusPlus, "decide", lambda self, *a, **k: (calls.append(1), real(self, *a, **k))[1])
    warmup.warm_up()
    assert calls == []  # done already: skipped
    warmup.warm_up(again=True)
    assert calls == [1]


def test_simulator_steps_to_the_same_result_as_navigate():
    from dplusplus.simulation.navigate import Simulator

    s = np.zeros((12, 16), dtype=np.uint8)
    s[3:10, 7] = BLOCKED
    grid = Grid(s)
    sim = Simulator(grid, (1, 6), (14, 6), DPlusPlus(3), clearance=1.0)
    with pytest.raises(RuntimeError, match="not over"):
        sim.result()
    steps = 1
    while sim.step():
        steps += 1
        assert sim.trajectory[-1] == sim.here
    assert sim.step() is False  # over: nothing more happens
    a = sim.result().to_json()
    b = navigate(grid, (1, 6), (14, 6), DPlusPlus(3), clearance=1.0).to_json()
    assert steps == sim.decisions == a["steps"]  # no waits or re-plans here: one move per step
    for key in ("status", "trajectory", "length", "expanded_total", "min_clearance", "actions"):
        assert a[key] == b[key]


def test_a_motion_model_of_ones_own_is_driven_through_the_interface():
    # Not a DiffDrive: what the loop needs comes from the model's own answers.
    from dplusplus.world.motion import PointRobot

    class Crawler(PointRobot):
        name = "crawler"
        records_actions = True  # keep the actions; the clock is the sum of their durations

        def duration(self, action):
            return 0.5 if action == "move" else 0.1

    res = navigate(Grid.empty(6, 3), (0, 1), (5, 1), DPlusPlus(2), robot=Crawler())
    assert res.status == "reached" and res.actions == ["move"] * 5
    assert res.sim_time_s == pytest.approx(2.5)


def test_bad_arguments_are_input_errors():
    from dplusplus.errors import InputError
    from dplusplus.world.motion import DiffDrive

    for kwargs, needle in (
        ({"cycle_s": 1e300}, "cycle time"),
        ({"cycle_s": float("nan")}, "cycle"),
        ({"patience": -1}, "patience"),
        ({"max_steps": -1}, "max_steps"),
        ({"clearance": -1.0}, "clearance"),
        ({"clearance": float("nan")}, "clearance"),
    ):
        with pytest.raises(InputError, match=needle):
            navigate(Grid.empty(5, 5), (0, 0), (4, 4), DPlusPlus(2), **kwargs)
    for kwargs in ({"forward_s": float("inf")}, {"turn_s": 0}, {"wait_s": 1e9}, {"heading": "Q"}):
        with pytest.raises(InputError):
            DiffDrive(**kwargs)


def test_the_loop_keeps_the_run_from_what_its_body_answers():
    """One loop for every body: the pose, the time, the actions, the cells learnt and an
    end come from the body's answers; its account's counts win over the outcomes' sum."""
    import numpy as np

    from dplusplus.navigation.body import Account, Body, Outcome, Sensed
    from dplusplus.navigation.loop import Navigation
    from dplusplus.navigation.navigator import Navigator
    from dplusplus.planners.base import Status
    from dplusplus.sensing.knowledge import Knowledge
    from dplusplus.sensing.sensors import WindowSensor
    from dplusplus.world.motion import DiffDrive

    class Scripted:  # a robot that reports where it is; its second move loses the link
        motion = DiffDrive(heading="E")
        sensor = WindowSensor(1)
        truth = None

        def __init__(self):
            self.here, self.moves = (0, 0), 0

        def true_state(self):
            return None

        def objects(self):
            return ()

        def sense(self, knowledge, t):
            return Sensed(self.here, np.zeros((0, 2), dtype=np.int64))

        def execute(self, move, knowledge, t):
            self.moves += 1
            if self.moves == 2:
                return Outcome(cell=self.here, elapsed_s=0.1, end=Status.LINK_LOST)
            self.here = move
            bumped = knowledge.record(np.array([2]), np.array([0]), np.array([BLOCKED]), t)
            return Outcome(cell=move, actions=("forward",), elapsed_s=0.5, learnt=(bumped,), collisions=1)

        def wait(self, t):
            raise AssertionError("no wait here")

        def account(self):
            return Account(collisions=7, link={"frames_sent": 3}, robot={"cell": list(self.here)})

    body = Scripted()
    assert isinstance(body, Body)
    frames = []
    navigator = Navigator(DPlusPlus(2, connectivity=4), Knowledge(6, 4), (5, 0), (0, 0))
    loop = Navigation(
        navigator, body, Grid.empty(6, 4), (0, 0), max_steps=50, observers=[lambda v, f: frames.append(f)]
    )
    assert loop.step() and (loop.here, loop.t, loop.actions, loop.collisions) == ((1, 0), 0.5, ["forward"], 1)
    assert loop.knowledge.state[0, 2] == BLOCKED  # what the body learnt is the planner's next change
    assert not loop.step()
    r = loop.result()
    assert r.status is Status.LINK_LOST and r.to_json()["status"] == "link_lost"
    assert r.trajectory.tolist() == [[0, 0], [1, 0]] and r.world_time_s == pytest.approx(0.6)
    assert r.collisions == 7 and r.link == {"frames_sent": 3} and r.to_json()["robot"] == {"cell": [1, 0]}
    assert [f.status for f in frames] == ["running", "running", "link_lost"]  # the end is shown
    with pytest.raises(AttributeError):
        loop.view.here = (0, 0)  # observers read only


def test_navigate_refuses_arguments_of_the_wrong_kind_saying_what_it_expected():
    from dplusplus.errors import InputError
    from dplusplus.world.objects import MovingObject

    g = Grid.empty(5, 5)
    for kwargs, match in (
        ({"sensor": "window"}, "sensor: expected a dplusplus sensor"),
        ({"robot": "diffdrive"}, "robot: expected a PointRobot or DiffDrive"),
        ({"objects": [1, 2]}, "objects: expected a list of MovingObject"),
        ({"knowledge": np.zeros((5, 5), dtype=np.uint8)}, "knowledge: expected a Grid"),
    ):
        with pytest.raises(TypeError, match=match):
            navigate(g, (0, 0), (4, 4), DPlusPlus(2), **kwargs)
    for steps in (2.5, True, "10", -1):
        with pytest.raises(InputError, match="max_steps must be an integer"):
            navigate(g, (0, 0), (4, 4), DPlusPlus(2), max_steps=steps)
    for patience in (2.0, "a", None, float("nan"), float("inf"), -1):
        with pytest.raises(InputError, match="patience must be an integer"):
            navigate(g, (0, 0), (4, 4), DPlusPlus(2), patience=patience)
    for clearance in ("a", None, True, float("nan"), -0.5):
        with pytest.raises(InputError, match="clearance must be a"):
            navigate(g, (0, 0), (4, 4), DPlusPlus(2), clearance=clearance)
    assert navigate(g, (0, 0), (4, 4), DPlusPlus(2), objects=[MovingObject((2, 0))]).status == "reached"
    assert navigate(g, (0, 0), (4, 4), DPlusPlus(2), max_steps=np.int64(50)).status == "reached"


def test_an_interrupted_run_returns_its_result_so_far():
    """Ctrl-C during ``navigate`` (here raised by an observer after the second cycle)
    ends the run ``interrupted`` with what the robot did and learnt until then."""
    from dplusplus.planners.base import Status

    def ctrl_c(view, frame):
        if frame.index == 2:
            raise KeyboardInterrupt

    r = navigate(Grid.empty(20, 20), (0, 0), (19, 19), DPlusPlus(3), observers=[ctrl_c])
    assert r.status is Status.INTERRUPTED and r.steps == 2
    assert (r.knowledge != UNKNOWN).any() and len(r.cycles.compute_s) == 2
