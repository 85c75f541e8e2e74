"""Navigation in the simulated grid world: :class:`Simulator` and :func:`navigate`.

The robot starts knowing only the map's size.  Each cycle its sensor writes
what it sees into the knowledge map (a clearance layer may then inflate the
known obstacles), the planner decides one move on that knowledge, and the
world checks the move against the *static* true map before the robot
carries it out (:mod:`dplusplus.simulation.world_body`).

:class:`Simulator` is the one navigation loop
(:class:`~dplusplus.navigation.loop.Navigation`) set up for the simulated
world: its :class:`~dplusplus.navigation.navigator.Navigator` and its
:class:`~dplusplus.simulation.world_body.WorldBody` built from the arguments
of :func:`navigate`, which runs it to the end.  ``sim_time_s`` applies the
paper's cycle model to the point robot: a cycle lasts max(cycle time,
compute time).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence

import numpy as np

from ..errors import InputError
from ..navigation.body import IllegalMoveError, check_move
from ..navigation.frames import Observer
from ..navigation.loop import (
    DEFAULT_CYCLE_S,
    DEFAULT_GIVE_WAY,
    DEFAULT_PATIENCE,
    PROGRESS_DELAY_S,
    Navigation,
    check_run_options,
    progress_bar,
)
from ..navigation.navigator import Navigator
from ..navigation.result import NavResult
from ..planners.base import Cell, Named, Planner, Problem
from ..planners.warmup import warm_up_for
from ..sensing.clearance import Clearance
from ..sensing.extent import clip_reach
from ..sensing.knowledge import Knowledge
from ..sensing.sensors import Sensor, WindowSensor
from ..world.grid import Grid
from ..world.motion import MAX_ACTION_S, MotionModel, PointRobot
from ..world.objects import DynamicWorld, MovingObject
from .world_body import CLEARANCE_HORIZON, WorldBody, true_clearance

#: the rehearsal's map (see :func:`rehearse`): big enough for a diagonal and a detour
REHEARSAL_W, REHEARSAL_H = 5, 4

#: per thread: ``twins`` (the rehearsal's planners by kind)
_rehearsing = threading.local()


def starting_knowledge(learnt: Grid, width: int, height: int) -> Knowledge:
    """A robot's starting knowledge from a map of what it learnt before (UNKNOWN cells stay so).

    Raises
    ------
    InputError
        If ``learnt`` is not ``width`` x ``height``.
    """
    if (learnt.width, learnt.height) != (width, height):
        name = learnt.name or "the knowledge map"
        raise InputError(
            f"{name}: the knowledge is {learnt.width}x{learnt.height} cells, the map {width}x{height}"
        )
    k = Knowledge.full(learnt)
    k.last_seen[~k.observed] = -np.inf
    return k


def check_planner(planner: object) -> None:
    """Refuse, with a :class:`TypeError` naming what is missing, an object that is no Planner."""
    if isinstance(planner, Planner):  # runtime_checkable: its attributes and methods
        return
    missing = [
        n
        for n in ("name", "connectivity", "detective_range", "old_mask", "reset", "decide")
        if not hasattr(planner, n)
    ]
    raise TypeError(
        f"expected a dplusplus.Planner, got {type(planner).__name__}"
        + (f" (missing {', '.join(missing)}; dplusplus.PlannerBase gives defaults)" if missing else "")
    )


def _check_types(*, sensor: object, robot: object, objects: object, knowledge: object) -> None:
    """Refuse, with a :class:`TypeError` saying what was expected, arguments of the wrong kind."""
    if sensor is not None and not isinstance(sensor, Sensor):
        raise TypeError(
            f"sensor: expected a dplusplus sensor (e.g. WindowSensor), got {type(sensor).__name__}"
        )
    if robot is not None and not isinstance(robot, MotionModel):
        raise TypeError(f"robot: expected a PointRobot or DiffDrive, got {type(robot).__name__}")
    if objects is not None and not (
        isinstance(objects, (list, tuple)) and all(isinstance(o, MovingObject) for o in objects)
    ):
        raise TypeError(f"objects: expected a list of MovingObject, got {objects!r:.60}")
    if knowledge is not None and not isinstance(knowledge, Grid):
        raise TypeError(
            f"knowledge: expected a Grid (the robot's starting map), got {type(knowledge).__name__}"
        )


class Simulator(Navigation):
    """One navigation run in the simulated grid world, one control cycle per :meth:`step`.

    The constructor is the set-up, all of it before the planner's clock
    starts: it validates the arguments (:class:`~dplusplus.errors.InputError`),
    builds the true world, the robot's body in it and its knowledge (for a
    robot given the map, the list of its cells and the clearance layer over
    it), calls ``before_clock(self)`` when it is given (and the run will
    decide), then starts the clock and calls ``planner.reset``.  Call
    :meth:`step` until it returns False, then :meth:`result`.

    It prepares nothing by itself: a caller that times the first move passes
    ``before_clock=prepare_run``, which warms the planner's and the sensor's
    code after the set-up (whose memory writes evict it from the CPU caches on
    big maps), or calls :func:`prepare` itself.

    The parameters are those of :func:`navigate`.
    """

    body: WorldBody

    def __init__(
        self,
        grid: Grid,
        start: Cell,
        goal: Cell,
        planner: Planner,
        sensor: Sensor | None = None,
        *,
        cycle_s: float = DEFAULT_CYCLE_S,
        max_steps: int | None = None,
        known_map: bool = False,
        objects: list[MovingObject] | None = None,
        seed: int = 0,
        clearance: float = 0.0,
        robot: MotionModel | None = None,
        patience: int = DEFAULT_PATIENCE,
        give_way: int = DEFAULT_GIVE_WAY,
        knowledge: Grid | None = None,
        observers: Sequence[Observer] = (),
        before_clock: Callable[[Navigation], None] | None = None,
    ) -> None:
        problem = Problem(grid, start, goal)
        start, goal = problem.start, problem.goal
        check_planner(planner)
        _check_types(sensor=sensor, robot=robot, objects=objects, knowledge=knowledge)
        if not (cycle_s >= 0 and math.isfinite(cycle_s) and cycle_s <= MAX_ACTION_S):
            raise InputError(
                f"cycle time must be a finite number >= 0 and at most {MAX_ACTION_S:g} s, got {cycle_s!r}"
            )
        check_run_options(patience=patience, clearance=clearance, max_steps=max_steps)
        motion = robot if robot is not None else PointRobot(cycle_s)
        conn = planner.connectivity
        world = DynamicWorld(grid, objects, seed)
        if world.dynamic:
            world.check_pace(motion.longest_duration())
        if world.occupied_by_object(start):
            raise InputError(f"start {start} is occupied by a moving object at time 0")
        if sensor is None:
            sensor = WindowSensor(clip_reach(max(1, int(planner.detective_range)), grid.width, grid.height))
        if max_steps is None:
            max_steps = 4 * grid.width * grid.height
        layer = Clearance(clearance, grid.width, grid.height) if clearance > 0 else None

        # The set-up (world, knowledge map, its bookkeeping) is not the planner's
        # latency: the clock starts when the planner is told the problem.
        if known_map:
            belief = Knowledge.full(Grid(world.static))
        elif knowledge is not None:  # what an earlier run learnt (its UNKNOWN cells stay so)
            belief = starting_knowledge(knowledge, grid.width, grid.height)
        else:
            belief = Knowledge(grid.width, grid.height)
        navigator = Navigator(
            planner,
            belief,
            goal,
            start,
            layer=layer,
            known_map=known_map,
            decides=start != goal and max_steps > 0,
        )
        body = WorldBody(world, start, sensor, motion, conn, truth=grid)
        super().__init__(
            navigator,
            body,
            grid,
            start,
            max_steps=max_steps,
            cycle_s=cycle_s,
            patience=patience,
            give_way=give_way,
            # with moving objects about, "no way" may be an object in the way: wait for it
            expect_objects=world.dynamic,
            observers=observers,
            before_clock=before_clock,
        )

    @property
    def world(self) -> DynamicWorld:
        """The true world: the static map and the moving objects."""
        return self.body.world


def rehearse(planner: Planner, sensor: Sensor, known_map: bool = False) -> None:
    """Run the first cycle of a tiny run through the simulator, with a planner
    and a sensor of the kinds of ``planner`` and ``sensor`` (untimed; neither
    is used itself).

    :func:`~dplusplus.planners.warmup.warm_up_for` brings the planner's and
    the sensor's kernels back into the CPU caches after the set-up's writes;
    this does the same for the rest of what the first move runs through: the
    simulator's own cycle (the sensor reading into a :class:`Knowledge`, the
    planner's reset and decision called from here, the cycle log), so that the
    first move finds it as warm on a big map as on a small one.  Only for the
    library's planners (by ``name``, of the class the registry builds), which
    can be made afresh, with a :class:`WindowSensor` (whose kernel is then
    loaded already); others are left alone.
    """
    from ..planners.registry import PLANNERS, make_planner

    name = planner.name if isinstance(planner, Named) else None
    if name not in PLANNERS or type(sensor) is not WindowSensor:
        return
    # One twin per kind and thread, made once: its decisions are thrown away, so
    # what a run left in it does not matter, and a sweep of tiny runs pays once.
    key = (name, 4 if planner.connectivity == 4 else 8)
    twins = _rehearsing.__dict__.setdefault("twins", {})
    if key not in twins:
        twins[key] = make_planner(name, connectivity=key[1])
    twin = twins[key]
    if type(twin) is not type(planner):
        return
    grid = Grid.empty(REHEARSAL_W, REHEARSAL_H)
    sim = Simulator(
        grid,
        (0, REHEARSAL_H - 1),
        (REHEARSAL_W - 1, 0),
        twin,
        WindowSensor(2),
        max_steps=1,
        known_map=known_map,
    )
    sim.step()


def prepare(planner: Planner, sensor: Sensor, *, known_map: bool = False, clearance: bool = False) -> None:
    """Make a run's first move find its code warm: untimed, before the clock starts.

    Runs the tiny warm-up problems of ``planner``, ``sensor`` and (with
    ``clearance``) the clearance layer again
    (:func:`~dplusplus.planners.warmup.warm_up_for` with ``again``: loading or
    compiling only their kernels the first time), then :func:`rehearse` a tiny
    run's first cycle through the simulator.  Timed callers (the CLI, ``dpp
    bench``) call it, or give :func:`prepare_run` to :class:`Simulator` as
    ``before_clock`` so that it runs after the set-up; the simulator does not
    call it by itself.
    """
    warm_up_for(planner, sensor, clearance=clearance, again=True)
    rehearse(planner, sensor, known_map)


def prepare_run(sim: Navigation) -> None:
    """:func:`prepare` for ``sim``'s planner, sensor, map and layer: a ``before_clock``
    for :class:`Simulator` and :func:`navigate`, run after the set-up, whose writes (the
    knowledge's 5 bytes a cell) evict the code from the CPU caches on a big map."""
    prepare(sim.planner, sim.sensor, known_map=sim.known_map, clearance=sim.layer is not None)


def navigate(
    grid: Grid,
    start: Cell,
    goal: Cell,
    planner: Planner,
    sensor: Sensor | None = None,
    *,
    cycle_s: float = DEFAULT_CYCLE_S,
    max_steps: int | None = None,
    known_map: bool = False,
    objects: list[MovingObject] | None = None,
    seed: int = 0,
    clearance: float = 0.0,
    robot: MotionModel | None = None,
    patience: int = DEFAULT_PATIENCE,
    give_way: int = DEFAULT_GIVE_WAY,
    progress: bool | None = None,
    knowledge: Grid | None = None,
    observers: Sequence[Observer] = (),
    before_clock: Callable[[Navigation], None] | None = None,
) -> NavResult:
    """Drive ``planner`` from ``start`` to ``goal`` through ``grid``.

    Parameters
    ----------
    grid : Grid
        The static true world.  Its UNKNOWN cells (ROS maps) are obstacles.
    planner : Planner
        Any navigation planner; its ``connectivity`` must match the robot's
        (4 for ``DiffDrive``).
    sensor : Sensor, optional
        Defaults to a window the size of the planner's ``detective_range``
        (1 for a planner without a window), clipped to the map's diagonal.
    cycle_s : float
        Control cycle (default 20 ms, at most :data:`~dplusplus.world.motion.MAX_ACTION_S`):
        the default point robot's time per move.
    max_steps : int, optional
        Stop with status ``"step_limit"`` after this many decisions (moves and
        waits; default ``4 * width * height``).
    known_map : bool
        Give the robot the whole static map in advance.
    objects : list of MovingObject, optional
        Moving objects; ``seed`` seeds their random walks.  An object that
        would take more than
        :data:`~dplusplus.world.objects.MAX_STEPS_PER_ACTION` steps during
        the robot's longest action is refused.
    clearance : float
        C: keep this many cells (Euclidean) from known obstacles (see
        :mod:`dplusplus.sensing.clearance`); 0 disables it.  Clipped to the
        map's diagonal.
    robot : MotionModel, optional
        :class:`~dplusplus.world.motion.PointRobot` (default, one move per
        ``cycle_s``) or :class:`~dplusplus.world.motion.DiffDrive`.  The clock
        advances by the durations the model gives.
    patience : int
        With moving objects about, how many cycles in a row the robot waits
        when its planner finds no way, before the run ends "unreachable".
    give_way : int
        Waits in a row at one cell after which the robot steps back the way it came (one
        cell further each round), and after as many there forward again to look (0: never); see
        :class:`~dplusplus.navigation.loop.Navigation`.
    progress : bool, optional
        Show the number of steps on stderr once the run has taken
        :data:`PROGRESS_DELAY_S`; default: only when stderr is a terminal.
    knowledge : Grid, optional
        The robot's starting knowledge (what an earlier run learnt, see
        :mod:`dplusplus.simulation.knowledge_file`): its FREE and BLOCKED
        cells are known from the start, its UNKNOWN cells are not.  Ignored
        with ``known_map``.
    observers : sequence of callables, optional
        Each is called as ``observer(view, frame)`` with the simulator's
        read-only :class:`~dplusplus.navigation.control.SimView` and a
        :class:`~dplusplus.navigation.frames.Frame` after the set-up and after
        every cycle (a live monitor, a recording); see
        :mod:`dplusplus.navigation.frames`.  Changes they ask for go into the
        view's ``controls`` and are carried out between cycles.
    before_clock : callable, optional
        Called as ``before_clock(simulator)`` after the set-up, just before
        the clock starts (when the run will decide): :func:`prepare_run` for
        a first move timed with warm code.  None (default): nothing is
        prepared, and the first run of a process pays for loading the kernels.

    Raises
    ------
    InputError
        For a bad argument (an off-map or blocked start or goal, a bad cycle
        time, a robot and planner that disagree on connectivity, ...).
    IllegalMoveError
        If the planner asks for a move the true map does not allow.

    Notes
    -----
    ``first_move_s`` runs from the planner's ``reset`` to the end of its first
    decision, the first sensor reading included.  The simulator's set-up (the
    world, the knowledge map; for a robot given the map, the list of every
    cell and the clearance layer over it) is off the clock; with
    ``before_clock=prepare_run`` it is followed by
    :func:`~dplusplus.planners.warmup.warm_up_for` run again and by
    :func:`rehearse` (a sweep of many tiny runs will notice their cost), so
    that the library's planners start with warm code whatever the map size.
    The progress bar is set up after the first cycle.  See :class:`Simulator`.
    """
    return Simulator(
        grid,
        start,
        goal,
        planner,
        sensor,
        cycle_s=cycle_s,
        max_steps=max_steps,
        known_map=known_map,
        objects=objects,
        seed=seed,
        clearance=clearance,
        robot=robot,
        patience=patience,
        give_way=give_way,
        knowledge=knowledge,
        observers=observers,
        before_clock=before_clock,
    ).run(progress)


__all__ = [
    "CLEARANCE_HORIZON",
    "DEFAULT_CYCLE_S",
    "DEFAULT_PATIENCE",
    "PROGRESS_DELAY_S",
    "IllegalMoveError",
    "NavResult",
    "Simulator",
    "check_move",
    "navigate",
    "prepare",
    "prepare_run",
    "progress_bar",
    "rehearse",
    "starting_knowledge",
    "true_clearance",
]
