"""The navigation loop: sense, decide, check, act.

The robot starts knowing only the map's size.  Each cycle its sensor writes
what it sees into the knowledge map (a clearance layer may then inflate the
known obstacles), the planner decides one move on that knowledge, and the
simulator checks the move against the *static* true map before the robot
carries it out.  A planner that tries to enter a static obstacle or cut a
corner has a bug: the run stops with :class:`IllegalMoveError`.  Moving
objects are not bugs but collisions, counted apart: robot-caused (the robot
moved into an object's cell or swapped cells with one) and object-caused (an
object walked into the robot).

Time is simulated on one clock shared with the moving objects.  A point robot
makes one move per control cycle (``cycle_s``); a diffdrive robot takes the
durations of its actions.  The clock never depends on measured compute time,
so a run is repeatable: the same inputs and seed give the same trajectory.
``sim_time_s`` then applies the paper's cycle model to the point robot: a
cycle lasts max(cycle time, compute time).

While moving objects are about, a planner that finds no way is not believed
at once: the robot waits (up to ``patience`` cycles in a row) and plans again,
since an object may be what blocks the way.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..planners.base import Cell, Planner, Problem
from ..robot.motion import DiffDrive, MotionModel, PointRobot
from ..sensing.clearance import Clearance
from ..sensing.knowledge import Knowledge
from ..sensing.sensors import Sensor, WindowSensor
from ..world.grid import BLOCKED, UNKNOWN, Grid, unique_cells
from ..world.moves import can_step, path_length
from .log import CycleLog
from .warmup import warm_up
from .world import DynamicWorld, MovingObject

DEFAULT_CYCLE_S = 0.020  # the paper's 20 ms cycle
DEFAULT_PATIENCE = 100  # cycles a robot waits for a moving object to clear the way
CLEARANCE_HORIZON = 10  # cells: obstacles farther away do not count for min_clearance


class IllegalMoveError(RuntimeError):
    """A planner asked for a move the true map does not allow (a planner bug)."""


@dataclass
class NavResult:
    """Outcome of one navigation run.

    ``status`` is ``"reached"``, ``"unreachable"``, ``"stuck"`` or
    ``"step_limit"``.  ``trajectory`` is an ``(n, 2)`` array of the cells
    occupied, start first.
    """

    status: str
    algo: str
    start: Cell
    goal: Cell
    trajectory: np.ndarray
    length: float
    expanded_total: int
    first_move_s: float | None
    cycle_time_s: float
    cycles: CycleLog = field(repr=False)
    knowledge: np.ndarray = field(repr=False)
    old_mask: np.ndarray | None = field(default=None, repr=False)
    collisions: int = 0
    object_collisions: int = 0
    waits: int = 0
    min_clearance: float | None = None
    actions: list[str] | None = None
    world_time_s: float = 0.0  # the simulated clock at the end of the run

    @property
    def steps(self) -> int:
        return int(len(self.trajectory) - 1)

    @property
    def cycle_stats(self) -> dict:
        """Median, 99th percentile and maximum compute time per cycle (s)."""
        c = np.asarray(self.cycles.compute_s)
        if c.size == 0:
            return {"median": None, "p99": None, "max": None}
        return {"median": float(np.median(c)), "p99": float(np.percentile(c, 99)),
                "max": float(c.max())}

    @property
    def sim_time_s(self) -> float:
        """Simulated time.  Point robot: each cycle lasts max(cycle time,
        compute time).  Diffdrive: the sum of its actions' durations."""
        if self.actions is not None:  # diffdrive: the clock is the sum of the actions
            return self.world_time_s
        c = np.asarray(self.cycles.compute_s)
        return float(np.maximum(c, self.cycle_time_s).sum()) if c.size else 0.0

    def to_json(self) -> dict:
        return {
            "status": self.status,
            "algo": self.algo,
            "start": list(self.start),
            "goal": list(self.goal),
            "trajectory": self.trajectory.tolist(),
            "steps": self.steps,
            "length": self.length,
            "expanded_total": self.expanded_total,
            "first_move_s": self.first_move_s,
            "cycle_s": self.cycle_stats,
            "sim_time_s": self.sim_time_s,
            "collisions": self.collisions,
            "object_collisions": self.object_collisions,
            "waits": self.waits,
            "min_clearance": self.min_clearance,
            "actions": self.actions,
        }


def check_move(world: np.ndarray, here: Cell, there: Cell, connectivity: int) -> None:
    """Raise :class:`IllegalMoveError` unless ``here -> there`` is one legal move."""
    dx, dy = there[0] - here[0], there[1] - here[1]
    ok = max(abs(dx), abs(dy)) == 1 and (connectivity == 8 or dx == 0 or dy == 0)
    if not ok or not can_step(world, here[0], here[1], dx, dy, False):
        raise IllegalMoveError(f"illegal move {here} -> {there}: blocked, off the map, "
                               f"corner-cutting or not a {connectivity}-connected step")


def true_clearance(state: np.ndarray, cell: Cell, horizon: int = CLEARANCE_HORIZON) -> float:
    """Euclidean distance from ``cell`` to the nearest obstacle within ``horizon`` (else inf)."""
    h, w = state.shape
    x, y = cell
    y0, y1, x0, x1 = max(0, y - horizon), min(h, y + horizon + 1), max(0, x - horizon), min(w, x + horizon + 1)
    by, bx = np.nonzero(state[y0:y1, x0:x1] == BLOCKED)
    if by.size == 0:
        return math.inf
    d = np.sqrt((bx + x0 - x) ** 2 + (by + y0 - y) ** 2).min()
    return float(d) if d <= horizon else math.inf


def navigate(grid: Grid, start: Cell, goal: Cell, planner: Planner,
             sensor: Sensor | None = None, *, cycle_s: float = DEFAULT_CYCLE_S,
             max_steps: int | None = None, known_map: bool = False,
             objects: list[MovingObject] | None = None, seed: int = 0,
             clearance: float = 0.0, robot: MotionModel | None = None,
             patience: int = DEFAULT_PATIENCE) -> NavResult:
    """Drive ``planner`` from ``start`` to ``goal`` through ``grid``.

    Parameters
    ----------
    grid : Grid
        The static true world.  Its UNKNOWN cells (ROS maps) are obstacles.
    planner : Planner
        Any navigation planner; its ``connectivity`` must match the robot's
        (4 for ``DiffDrive``).
    sensor : Sensor, optional
        Defaults to a window the size of the planner's detective range (or 1).
    cycle_s : float
        Control cycle (default 20 ms): the point robot's time per move.
    max_steps : int, optional
        Stop with status ``"step_limit"`` after this many decisions (moves and
        waits; default ``4 * width * height``).
    known_map : bool
        Give the robot the whole static map in advance.
    objects : list of MovingObject, optional
        Moving objects; ``seed`` seeds their random walks.
    clearance : float
        C: keep this many cells (Euclidean) from known obstacles (see
        :mod:`dplusplus.sensing.clearance`); 0 disables it.
    robot : MotionModel, optional
        :class:`~dplusplus.robot.motion.PointRobot` (default) or
        :class:`~dplusplus.robot.motion.DiffDrive`.
    patience : int
        With moving objects about, how many cycles in a row the robot waits
        when its planner finds no way, before the run ends "unreachable".

    Notes
    -----
    ``first_move_s`` runs from the planner's ``reset`` to the end of its first
    decision, the first sensor reading included.  The simulator's set-up (the
    world, the knowledge map; for a robot given the map, the list of every
    cell and the clearance layer over it) is off the clock, and is followed by
    :func:`~dplusplus.simulation.warmup.warm_up` run again (about 0.6 ms per
    call, which a sweep of many tiny runs will notice), so that the library's
    planners start with warm code whatever the map size.
    """
    problem = Problem(grid, start, goal)
    start, goal = problem.start, problem.goal
    if not (cycle_s >= 0 and math.isfinite(cycle_s)):
        raise ValueError(f"cycle time must be a finite number >= 0, got {cycle_s!r}")
    if int(patience) != patience or patience < 0:
        raise ValueError(f"patience must be an integer >= 0, got {patience!r}")
    motion = robot if robot is not None else PointRobot(cycle_s)
    conn = getattr(planner, "connectivity", 8)
    if motion.connectivity == 4 and conn != 4:
        raise ValueError(f"the {motion.name} robot moves along the axes only: "
                         f"give the planner connectivity 4")
    world = DynamicWorld(grid, objects, seed)
    if world.occupied_by_object(start):
        raise ValueError(f"start {start} is occupied by a moving object at time 0")
    if sensor is None:
        sensor = WindowSensor(max(1, getattr(planner, "detective_range", 1)))
    if max_steps is None:
        max_steps = 4 * grid.width * grid.height
    if max_steps < 0:
        raise ValueError(f"max_steps must be >= 0, got {max_steps!r}")
    layer = Clearance(clearance, grid.width, grid.height) if clearance > 0 else None

    # The simulator's own set-up (world, knowledge map, its bookkeeping) is
    # not the planner's latency: the clock starts when the planner is told
    # the problem.
    knowledge = Knowledge.full(Grid(world.static)) if known_map else Knowledge(grid.width, grid.height)
    # A robot given the map tells its planner, at the first decision, that every
    # cell is known (16.7 million cells, 268 MB, on 4096x4096: ~200 ms), and
    # builds its clearance layer over the whole map (5-7 s on 1024x1024): both
    # belong to loading the map, not to planning.
    will_decide = start != goal and max_steps > 0
    known_cells = None
    if known_map and will_decide:
        known_cells = np.argwhere(knowledge.state != UNKNOWN)[:, ::-1]
        if layer is not None:
            known_cells = layer.update(knowledge.state, known_cells, start, goal, conn)
    log = CycleLog()
    traj = [start]
    actions: list[str] = []
    here = start
    t = 0.0
    first_move_s = None
    expanded = collisions = object_collisions = waits = waited = 0
    min_clear = true_clearance(world.state, here)
    status = "reached"
    decisions = 0
    pending: list[np.ndarray] = []  # changed cells not yet reported to the planner
    # Nor is JIT loading, nor the caches that the set-up just flushed: making
    # the knowledge writes 5 bytes a cell (80 MiB on 4096x4096), which evicts
    # the planners' code from the CPU caches on big maps only, and made D++'s
    # first move 5x to 8x slower on 4096x4096 than on 100x100.  So the tiny
    # warm-up problems run again (~0.6 ms, untimed): the first move is timed
    # with the library planners' code warm whatever the map size.  (``dpp
    # bench growth`` also times the cold case.)
    if will_decide:
        warm_up(again=True)
    t_start = time.perf_counter()
    planner.reset(grid.width, grid.height, start, goal)

    def act(action: str, there: Cell) -> Cell:
        """Carry out one timed action; count the collisions it brings."""
        nonlocal t, collisions, object_collisions, min_clear
        dur = motion.duration(action) if isinstance(motion, DiffDrive) else cycle_s
        before = world.object_at(there)
        hits = world.advance(t + dur, robot=here)
        t += dur
        new = motion.apply(action, here, there)
        if new != here:
            swapped = before >= 0 and world.object_at(here) == before
            if world.object_at(new) >= 0 or swapped:
                collisions += 1  # the robot's move ran into an object
        else:
            object_collisions += hits  # an object walked into the robot standing still
        min_clear = min(min_clear, true_clearance(world.state, new))
        return new

    while here != goal:
        if decisions >= max_steps:
            status = "step_limit"
            break
        changed = sensor.observe(world.grid, knowledge, here[0], here[1], motion.heading_deg, t)
        if pending:  # cells learnt between decisions (felt, or seen after a turn)
            changed = np.concatenate(pending + [changed])
            changed = unique_cells(changed[:, 0], changed[:, 1], grid.height)
            pending = []
        if layer is not None:
            changed = layer.update(knowledge.state, changed, here, goal, conn)
            plan_map = layer.state
        else:
            plan_map = knowledge.state
        if known_cells is not None:  # the first decision of a robot given the map:
            changed, known_cells = known_cells, None  # every cell, so all that changed
        t0 = time.perf_counter()
        decision = planner.decide(plan_map, here, changed)
        t1 = time.perf_counter()
        decisions += 1
        if first_move_s is None:
            first_move_s = t1 - t_start
        log.add(t1 - t0, decision)
        expanded += decision.closed

        if decision.move is None:
            may_wait = decision.status == "wait" or (decision.status == "unreachable" and world.dynamic)
            if may_wait and waited < patience:
                waits += 1
                waited += 1
                actions.append("wait")
                act("wait", here)
                continue
            status = "unreachable" if decision.status == "wait" else decision.status
            break
        waited = 0
        move = (int(decision.move[0]), int(decision.move[1]))
        # Proximity check: cells the move needs but no sensor has reported
        # are felt before the robot commits (the paper's short-range IR role);
        # only a move the robot's knowledge allowed can be a planner bug.
        if not (grid.in_bounds(*move) and max(abs(move[0] - here[0]), abs(move[1] - here[1])) == 1):
            check_move(world.static, here, move, conn)  # raises: off the map or not one step
        need = [move] + ([(move[0], here[1]), (here[0], move[1])] if move[0] != here[0] and move[1] != here[1] else [])
        unseen = [c for c in need if knowledge.state[c[1], c[0]] == UNKNOWN]
        if unseen:
            xs, ys = zip(*unseen)
            pending.append(knowledge.record(np.array(xs), np.array(ys),
                                            world.state[list(ys), list(xs)], t))
            if any(knowledge.state[c[1], c[0]] == BLOCKED for c in unseen):
                continue  # plan again with what the robot just felt
        check_move(world.static, here, move, conn)
        for action in motion.actions_to(here, move):
            if action == "forward" and knowledge.state[move[1], move[0]] == BLOCKED:
                break  # seen after turning: an object stepped in front
            actions.append(action)
            here = act(action, move)
            if action in ("left", "right"):
                pending.append(sensor.observe(world.grid, knowledge, here[0], here[1],
                                              motion.heading_deg, t))
        if traj[-1] != here:
            traj.append(here)

    trajectory = np.asarray(traj, dtype=np.int64).reshape(-1, 2)
    return NavResult(status, planner.name, start, goal, trajectory,
                     float(path_length(trajectory)), expanded, first_move_s, cycle_s,
                     log, knowledge.state, getattr(planner, "old_mask", None),
                     collisions, object_collisions, waits,
                     None if math.isinf(min_clear) else min_clear,
                     actions if isinstance(motion, DiffDrive) else None, t)
