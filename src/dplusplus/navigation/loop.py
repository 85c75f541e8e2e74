"""The navigation loop: sense, decide, act, one cycle per :meth:`Navigation.step`.

One loop runs a :class:`~dplusplus.navigation.navigator.Navigator` (the
robot's mind) against a :class:`~dplusplus.navigation.body.Body` (the grid
world simulated here, a robot over the link, a MuJoCo body in process) and
owns the run's state: its status, the robot's cell as the body reports it,
the trajectory, the actions, the clock and the counts.  Nothing else writes
them: observers get a read-only :class:`~dplusplus.navigation.control.SimView`
and a :class:`~dplusplus.navigation.frames.Frame`, and the changes they ask
for go into the :class:`~dplusplus.navigation.control.ControlQueue` that the
loop drains between cycles.

While moving objects may be about, a planner that finds no way is not
believed at once: the robot waits (up to ``patience`` cycles in a row) and
plans again, since an object may be what blocks the way.  An object that waits for
the robot (the physics body's, ``--dyn-push wait``) may itself be held by the robot: one in
the dead end that holds the goal cannot come out while the robot stands at its mouth.  So a
robot that has waited ``give_way`` cycles in a row steps back to the cell it came from (known
free: it was there), as a person in a doorway steps aside; it goes on when its planner finds
a way, and after as many waits there it steps forward again to look, since from the side it
may not see the way clear.  Held again, it backs off one cell further along its way each
round, and further while the way forward stays blocked, so that an object in a corridor one
cell wide can come out past a side opening.  These give-way steps are not progress: the
waits on every cell count towards the same ``patience``; the result counts them
(``give_way_steps``).
"""

from __future__ import annotations

import math
import numbers
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..errors import InputError, InputTypeError, check_int, quote
from ..interrupts import answered, pending, raise_unanswered
from ..planners.base import Cell, Decision, Planner, Status
from ..sensing.clearance import Clearance
from ..sensing.knowledge import Knowledge
from ..sensing.sensors import Sensor
from ..world.grid import BLOCKED, FREE, Grid
from ..world.motion import MotionModel
from ..world.moves import can_step, path_length
from ..world.objects import DynamicWorld
from .body import Body, Doubts, EditableWorld, LinkStats, Outcome, Prepares
from .control import Command, ControlQueue, Pacer, SetGoal, SetObstacle, SimView
from .frames import FrameMaker, Observer
from .log import CycleLog
from .navigator import Navigator
from .result import NavResult

DEFAULT_CYCLE_S = 0.020  # the paper's 20 ms cycle
DEFAULT_PATIENCE = 100  # cycles a robot waits for a moving object to clear the way
#: Waits in a row at one cell after which the robot gives way (steps back), and as many
#: after which it steps forward again to look (0: never): a tenth of the default patience,
#: so that a run that waits its whole patience backs off five times (1 to 5 cells) and looks
#: again after four of them, or backs off up to 9 cells while what it waits for follows it.
DEFAULT_GIVE_WAY = 10
PROGRESS_DELAY_S = 2.0  # a run shows progress (on a terminal) once it has taken this long


def check_run_options(*, patience: int, clearance: float, max_steps: int | None) -> None:
    """Refuse options no run can take, naming the parameter.

    Raises
    ------
    InputTypeError
        For a patience or ``max_steps`` that is not an integer (a float or bool
        included) or a clearance that is not a number.
    InputError
        For a patience or ``max_steps`` below 0, or a clearance that is not a
        finite number >= 0.
    """
    check_int(patience, "patience", 0)
    if max_steps is not None:
        check_int(max_steps, "max_steps", 0)
    if isinstance(clearance, bool) or not isinstance(clearance, numbers.Real):
        raise InputTypeError(
            f"clearance must be a number, got {quote(clearance)} ({type(clearance).__name__})"
        )
    if not (clearance >= 0 and math.isfinite(clearance)):
        raise InputError(f"clearance must be a finite number >= 0, got {clearance!r}")


def check_give_way(give_way: int) -> int:
    """``give_way`` as an int, checked: waits in a row before a give-way step (0: never).

    Raises
    ------
    InputTypeError
        For a value that is not an integer (a float or bool included).
    InputError
        For an integer below 0.
    """
    return check_int(give_way, "give_way", 0)


class Navigation:
    """One run of a navigator against a body, one control cycle per :meth:`step`.

    The constructor ends the set-up: it calls ``before_clock(self)`` when
    given (and the run will decide), gives observers frame 0, lets the body
    begin (a robot over the link opens its session), then starts the
    planner's clock and tells the planner the problem.  Call :meth:`step`
    until it returns False, then :meth:`result`; or :meth:`run`.

    Parameters
    ----------
    navigator : Navigator
        The robot's knowledge, clearance layer, planner and cycle log.
    body : Body
        What senses and moves.
    grid : Grid
        The map the run plans on (its size; a host's blank map).
    start : (x, y)
        The robot's cell at the start.
    max_steps : int
        Decisions (moves and waits) after which the run ends ``step_limit``.
    cycle_s : float
        The control cycle, s (the point robot's time per move; see
        :attr:`NavResult.sim_time_s`).
    patience : int
        Waits in a row while objects may be about, before "no way" is believed.
    give_way : int
        Waits in a row at one cell after which the robot steps back the way it came (one
        cell further in each round at the cell it was held at), and after which it steps
        forward again (0: it never gives way); only with ``expect_objects``, since only an
        object can be held up.
    expect_objects : bool
        Whether moving objects may be about.
    observers : sequence of callables
        Called as ``observer(view, frame)`` after the set-up and after every cycle.
    link_stats : callable, optional
        The link's statistics now, for observers (``dpp drive``).
    before_clock : callable, optional
        Called as ``before_clock(self)`` after the set-up, before the clock
        starts, when the run will decide (a warm-up of the code the first move runs).

    Raises
    ------
    InputError
        For a ``give_way`` that is not an integer >= 0, or a planner whose connectivity
        the body's motion cannot follow.
    """

    def __init__(
        self,
        navigator: Navigator,
        body: Body,
        grid: Grid,
        start: Cell,
        *,
        max_steps: int,
        cycle_s: float = DEFAULT_CYCLE_S,
        patience: int = DEFAULT_PATIENCE,
        give_way: int = DEFAULT_GIVE_WAY,
        expect_objects: bool = False,
        observers: Sequence[Observer] = (),
        link_stats: LinkStats | None = None,
        before_clock: Callable[[Navigation], None] | None = None,
    ) -> None:
        if body.motion.connectivity == 4 and navigator.connectivity != 4:
            raise InputError(
                f"the {body.motion.name} robot moves along the axes only: give the planner connectivity 4"
            )
        self.navigator, self.body, self.grid, self.start = navigator, body, grid, start
        self.max_steps, self.cycle_s, self.patience = max_steps, cycle_s, patience
        self.expect_objects = bool(expect_objects)
        self.link_stats = link_stats
        self.trajectory: list[Cell] = [start]
        self.actions: list[str] = []
        self.here: Cell = start
        self.t = 0.0  # the run's clock, s: the sum of the body's times
        self.collisions = self.object_collisions = self.waits = 0
        self.waited = 0  # waits in a row (give-way steps do not end them)
        self.give_way = check_give_way(give_way)
        self.give_way_steps = 0  # give-way moves made, back and forward again
        self._held = 0  # waits in a row at this cell
        #: The way back while the robot gives way: the cell it was held at, then the cells it
        #: came by, nearest first (empty: not giving way).
        self._way: list[Cell] = []
        self._reach = 0  # how far back along _way the last give-way round went
        self._aim = 0  # the index on _way the robot walks to
        self.status: Status | None = None  # set when the run ends
        self.observers = list(observers)
        self._frames = FrameMaker() if self.observers else None
        #: Commands for the run (a live monitor's clicks), carried out between cycles.
        self.controls = ControlQueue()
        #: What observers are given: this run, read-only.
        self.view = SimView(self)
        if start != navigator.goal and max_steps > 0 and before_clock is not None:
            before_clock(self)
        self.emit(None)  # frame 0: observers read the knowledge whole
        if isinstance(body, Prepares):
            end = body.begin()
            if end is not None:
                self.status = Status(end)
                return
        navigator.start(start)
        self.conclude()

    # -- what observers and callers read ------------------------------------------
    @property
    def running(self) -> bool:
        """Whether the run goes on (the robot is not at the goal, and no end was met)."""
        return self.status is None

    @property
    def planner(self) -> Planner:
        """The navigator's planner."""
        return self.navigator.planner

    @property
    def knowledge(self) -> Knowledge:
        """The robot's knowledge the navigator keeps (read it; the loop writes it)."""
        return self.navigator.knowledge

    @property
    def layer(self) -> Clearance | None:
        """The navigator's clearance layer, or None when the run keeps no clearance."""
        return self.navigator.layer

    @property
    def log(self) -> CycleLog:
        """The log of the decisions so far: compute times, cells closed, ranges, waypoints."""
        return self.navigator.log

    @property
    def goal(self) -> Cell:
        """The goal the navigator steers to (a new goal from a page retargets it)."""
        return self.navigator.goal

    @property
    def connectivity(self) -> int:
        """The moves allowed: 8 (diagonals too) or 4."""
        return self.navigator.connectivity

    @property
    def decided_at(self) -> Cell:
        """The robot's cell at the last decision."""
        return self.navigator.decided_at

    @property
    def decisions(self) -> int:
        """Decisions made so far (moves and waits)."""
        return self.navigator.decisions

    @property
    def known_map(self) -> bool:
        """Whether the planner was given the whole map in advance (known-map planners)."""
        return self.navigator.known_map

    @property
    def sensor(self) -> Sensor:
        """The body's sensor."""
        return self.body.sensor

    @property
    def motion(self) -> MotionModel:
        """The body's motion model."""
        return self.body.motion

    @property
    def truth(self) -> Grid | None:
        """The true map observers show, or ``None`` (a robot's unknown world)."""
        return self.body.truth

    def true_state(self) -> np.ndarray | None:
        """The true map's cells as observers show them (with this world's edits), or ``None``."""
        return self.body.true_state()

    @property
    def world(self) -> DynamicWorld | None:
        """The true world when it is simulated here, else ``None``."""
        return self.body.world if isinstance(self.body, EditableWorld) else None

    # -- one cycle -----------------------------------------------------------------
    def step(self) -> bool:
        """One control cycle: sense, decide, act.

        Returns
        -------
        bool
            Whether the run goes on; once False, :meth:`result` is final.

        Raises
        ------
        IllegalMoveError
            If the planner asked for a move the true map does not allow.
        """
        if not self.running:
            return False
        nav, body = self.navigator, self.body
        sensed = body.sense(nav.knowledge, self.t)
        self.here = sensed.cell
        if self._frames is not None:
            self._frames.note(sensed.changed)
        plan_map, changed = nav.perceive(sensed.changed, self.here)
        decision = nav.decide(plan_map, self.here, changed)
        if decision.move is None:
            self._no_move(decision, plan_map)
        else:
            self.waited = 0  # a move ends a run of waits
            self._way = []  # and the planner has taken over from giving way
            self._move((int(decision.move[0]), int(decision.move[1])))
        self.conclude()
        self.emit(decision)
        return self.running

    def _move(self, move: Cell) -> None:
        """Carry out one move; the trajectory gets the cell the body reports after it."""
        self._held = 0
        self._take(self.body.execute(move, self.navigator.knowledge, self.t))
        if self.trajectory[-1] != self.here:
            self.trajectory.append(self.here)

    def _no_move(self, decision: Decision, plan_map: np.ndarray) -> None:
        """No move decided: wait (for a moving object, with patience), give way, or end the run."""
        may_wait = decision.status == Status.WAIT or (
            decision.status == Status.UNREACHABLE and self.expect_objects
        )
        if may_wait and self.waited < self.patience:
            # only an object can be held up: a planner's own wait (a search carried over)
            # in a world without objects is never given way to
            step = self._give_way_step(plan_map) if self.expect_objects else None
            if step is not None:
                moves = len(self.trajectory)
                self._move(step)
                # counted as the trajectory shows it: a step the body did not make is none
                self.give_way_steps += len(self.trajectory) - moves
                return
            self.waits += 1
            self.waited += 1
            self._held += 1
            self._take(self.body.wait(self.t))
            return
        if decision.status == Status.UNREACHABLE and isinstance(self.body, Doubts):
            doubted = self.body.doubt(self.navigator.knowledge, self.t)
            if len(doubted):  # the next cycle plans again, so the robot looks again
                if self._frames is not None:
                    self._frames.note(doubted)
                self.navigator.learn(doubted)
                return
        self.status = Status.UNREACHABLE if decision.status == Status.WAIT else Status(decision.status)

    def _give_way_step(self, plan_map: np.ndarray) -> Cell | None:
        """The give-way step due now, or ``None`` (wait on).

        After :attr:`give_way` waits in a row at the cell it is held at, the robot backs off
        along the way it came, one cell further in each round (1, 2, 3, ... cells), so that
        an object it holds up in a corridor one cell wide finds room at last to come out past
        a side opening; after as many waits at the far end it walks forward again to look,
        and when the step forward is blocked (the object comes on), it backs off one cell
        further instead.  A walk goes one cell a cycle and stops where a step is blocked.
        Every step is one the planner's map allows (a cell known free, no corner cut) onto a
        cell the robot stood on.  The first round is a single cell back and forward again.
        Why its own way: it is known free and leads back to where the corridor opened; and
        one cell more a round needs no guess of the corridor's shape from a partial map.
        """
        if self.give_way <= 0:
            return None
        if not self._way:
            if self._held < self.give_way:
                return None
            self._way, self._reach, self._aim = [self.here, *self._way_back()], 0, 0
        if self.here not in self._way:  # the body ended a step elsewhere: give way from here
            self._way = []
            return None
        at = self._way.index(self.here)
        if at == self._aim:
            if self._held < self.give_way:
                return None
            if at == 0:  # held where it gave way from: one cell further back than last time
                self._reach = self._aim = min(self._reach + 1, len(self._way) - 1)
            elif self._steppable(plan_map, self._way[at - 1]):
                self._aim = 0  # forward again, to look
            else:  # the way forward is blocked: make more room
                self._aim = min(at + 1, len(self._way) - 1)
                self._reach = max(self._reach, self._aim)
            if self._aim == at:  # nowhere further back to go
                return None
        back = self._aim > at
        step = self._way[at + 1] if back else self._way[at - 1]
        if self._steppable(plan_map, step):
            return step
        if at > 0:  # the walk stops here: after give_way waits here it goes on as from a far end
            self._aim = at
            if back:
                self._reach = at
        return None  # (held where it gave way from, it tries its step back each cycle)

    def _way_back(self) -> list[Cell]:
        """The cells the robot came by to this one, nearest first, each once: its trajectory
        backwards with its loops cut out, so that consecutive cells are one move apart."""
        back: list[Cell] = []
        where: dict[Cell, int] = {}  # each cell's index in back: one pass over a long run
        here = (int(self.here[0]), int(self.here[1]))
        for cell in ((int(x), int(y)) for x, y in reversed(self.trajectory)):
            if cell == here:
                back.clear()  # a loop through this cell: the way back starts after it
                where.clear()
            elif cell in where:
                cut = where[cell] + 1  # a loop through that cell: cut it out
                for dropped in back[cut:]:
                    del where[dropped]
                del back[cut:]
            else:
                where[cell] = len(back)
                back.append(cell)
        # no round can go further back than the patience leaves waits for
        return back[: self.patience // self.give_way + 1]

    def _steppable(self, plan_map: np.ndarray, cell: Cell) -> bool:
        """Whether ``here -> cell`` is one legal step of the planner's connectivity on ``plan_map``."""
        (x, y), (cx, cy) = self.here, cell
        dx, dy = cx - x, cy - y
        if max(abs(dx), abs(dy)) != 1 or (self.connectivity == 4 and dx != 0 and dy != 0):
            return False
        return bool(can_step(plan_map, x, y, dx, dy, False))

    def _take(self, outcome: Outcome) -> None:
        """What the body answered: the robot's cell, its actions, the time, what it learnt."""
        self.here = outcome.cell
        self.actions.extend(outcome.actions)
        self.t += outcome.elapsed_s
        self.collisions += outcome.collisions
        self.object_collisions += outcome.object_collisions
        for changed in outcome.learnt:
            if self._frames is not None:
                self._frames.note(changed)
            self.navigator.learn(changed)
        if outcome.end is not None:
            self.status = Status(outcome.end)

    def conclude(self) -> None:
        """End the run at the goal or at the step limit."""
        if self.running:
            if self.here == self.goal:
                self.status = Status.REACHED
            elif self.navigator.decisions >= self.max_steps:
                self.status = Status.STEP_LIMIT

    def end(self, status: Status) -> None:
        """End the run now with ``status``, an end met outside the cycle (the link lost
        while the session opened)."""
        self.status = Status(status)

    # -- observers and the queue of commands ------------------------------------------
    def emit(self, decision: Decision | None) -> None:
        """Give each observer this cycle's :class:`~dplusplus.navigation.frames.Frame`
        (``decision`` is ``None`` for the start) with :attr:`view`, then
        :meth:`between_cycles`."""
        if self._frames is not None:
            log = self.navigator.log
            compute_s = log.compute_s[-1] if decision is not None and log.compute_s else None
            frame = self._frames.make(self, decision, compute_s)
            for observer in self.observers:
                observer(self.view, frame)
        self.between_cycles()

    def between_cycles(self) -> None:
        """Carry out the queued :attr:`controls`; an observer that paces the run
        (:class:`~dplusplus.navigation.control.Pacer`) holds the loop meanwhile, the
        queue carried out at each item its ``between`` yields."""
        self.carry_out_controls()
        if self._frames is None:
            return
        for observer in self.observers:
            if isinstance(observer, Pacer):
                for _ in observer.between(self.view):
                    self.carry_out_controls()

    def carry_out_controls(self) -> None:
        """Carry out every queued command, in order, telling each asker its outcome."""
        for command, reply in self.controls.take():
            error: InputError | None = None
            try:
                self.apply(command)
            except InputError as e:
                error = e
            if reply is not None:
                reply(error)

    def apply(self, command: Command) -> None:
        """Carry out one command now (between cycles): :meth:`set_obstacle` (a
        ``blocked`` of ``None`` toggles the cell) or :meth:`set_goal`.

        Raises
        ------
        InputError
            As those methods do.
        """
        if isinstance(command, SetGoal):
            self.set_goal(command.cell)
            return
        if not isinstance(command, SetObstacle):
            raise TypeError(f"expected a SetObstacle or SetGoal, got {type(command).__name__}")
        blocked = command.blocked
        if blocked is None:
            x, y = self._check_cell(command.cell, "obstacle")
            state = self.true_state()
            blocked = state is None or bool(state[y, x] != BLOCKED)
        self.set_obstacle(command.cell, blocked)

    def set_obstacle(self, cell: Cell, blocked: bool = True) -> None:
        """Add (``blocked``) or remove a static obstacle of the true map, between cycles.

        Only the world changes: the robot learns of it when its sensors reach
        the cell, as of any obstacle it has not seen yet.

        Raises
        ------
        InputError
            For a cell off the map, the robot's cell, the goal or a moving
            object's cell, or a body whose world is not simulated here.
        """
        x, y = self._check_cell(cell, "obstacle")
        if not isinstance(self.body, EditableWorld):
            raise InputError("obstacle: the robot's world is its own, not simulated here")
        self.body.set_obstacle((x, y), blocked, self.here, self.goal)

    def set_goal(self, cell: Cell) -> None:
        """Move the goal, between cycles; the planner is reset for the new goal.

        A run that had ended goes on towards the new goal.

        Raises
        ------
        InputError
            For a cell off the map or blocked on the true map.
        """
        x, y = self._check_cell(cell, "goal")
        state = self.true_state()
        if state is not None and state[y, x] != FREE:
            raise InputError(f"goal: ({x}, {y}) is blocked")
        self.navigator.retarget((x, y), self.here)
        if self._frames is not None:
            self._frames.forget_old()
        if self.status is not None and self.status not in (
            Status.STEP_LIMIT,
            Status.LINK_LOST,
            Status.POSE_CONFLICT,
            Status.STUCK,
            Status.INTERRUPTED,
        ):
            self.status = None
        self.conclude()

    def _check_cell(self, cell: Cell, what: str) -> Cell:
        """``cell`` as two ints on the map (any value), else :class:`InputError`."""
        return Grid.empty(self.grid.width, self.grid.height).check_cell(cell, what)

    def start_clock(self) -> None:
        """(Re)start the planner's clock: ``first_move_s`` runs from here to the first move."""
        self.navigator.start_clock()

    # -- the whole run ---------------------------------------------------------------
    def run(self, progress: bool | None = None) -> NavResult:
        """Step to the end; returns :meth:`result`.

        A run stopped from outside (Ctrl-C: :class:`KeyboardInterrupt`; SIGTERM
        under :func:`~dplusplus.interrupts.terminate_as_interrupt`) ends with
        status ``INTERRUPTED``: the body is stopped as at any end (a robot over
        the link is sent STOP) and the result is returned.  So does a stop whose
        interrupt a library lost (a ctypes callback), a cycle later, and one it
        turned into an error of its own.

        Parameters
        ----------
        progress : bool, optional
            Show the number of steps on stderr once the run has taken
            :data:`PROGRESS_DELAY_S` after its first cycle.  Default: only
            when stderr is a terminal.
        """
        # The bar is set up after the first cycle: its terminal check is a system
        # call, and nothing but the planner's reset and first reading comes before
        # the first move.
        try:
            if self.step():
                with progress_bar(progress) as bar:
                    if bar is not None:
                        bar.update()
                    while True:
                        raise_unanswered()  # a stop whose interrupt a library lost
                        if not self.step():
                            break
                        if bar is not None:
                            bar.update()
        except KeyboardInterrupt:
            answered()
            self.status = Status.INTERRUPTED
        except Exception:
            if not pending():  # not a stop that a library turned into an error of its own
                raise
            answered()
            self.status = Status.INTERRUPTED
        if isinstance(self.body, Prepares) and self.status != Status.LINK_LOST:
            self.body.finish()
        return self.result()

    def result(self) -> NavResult:
        """The outcome of the run (once :meth:`step` has returned False)."""
        status = self.status
        if status is None:
            raise RuntimeError("the run is not over: call step() until it returns False")
        nav = self.navigator
        account = self.body.account()
        trajectory = np.asarray(self.trajectory, dtype=np.int64).reshape(-1, 2)
        clearance = account.min_clearance
        return NavResult(
            status,
            nav.planner.name,
            self.start,
            nav.goal,
            trajectory,
            float(path_length(trajectory)),
            nav.expanded,
            nav.first_move_s,
            self.cycle_s,
            nav.log,
            nav.knowledge.state,
            nav.planner.old_mask,
            self.collisions if account.collisions is None else account.collisions,
            self.object_collisions if account.object_collisions is None else account.object_collisions,
            self.waits,
            None if clearance is None or math.isinf(clearance) else clearance,
            self.actions if self.body.motion.records_actions else None,
            self.t,
            link=account.link,
            robot=account.robot,
            commands=account.commands,
            body=account.body,
            give_way_steps=self.give_way_steps,
        )


@contextmanager
def progress_bar(progress: bool | None = None, desc: str = "navigate") -> Iterator[Any]:
    """A run's progress on stderr (a tqdm bar shown once it has taken :data:`PROGRESS_DELAY_S`).

    Parameters
    ----------
    progress : bool, optional
        Whether to show it; default: only when stderr is a terminal.

    Yields
    ------
    tqdm or None
        The bar (``update()`` it once a step), or ``None`` when not shown.
    """
    if progress is None:
        progress = _is_terminal(sys.stderr)
    if not progress:
        yield None
        return
    from tqdm import tqdm

    with tqdm(desc=desc, unit="step", file=sys.stderr, delay=PROGRESS_DELAY_S, leave=False) as bar:
        yield bar


def _is_terminal(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


__all__ = [
    "DEFAULT_CYCLE_S",
    "DEFAULT_GIVE_WAY",
    "DEFAULT_PATIENCE",
    "PROGRESS_DELAY_S",
    "Navigation",
    "check_give_way",
    "check_run_options",
    "progress_bar",
]
