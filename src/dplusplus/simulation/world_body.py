"""The simulated grid world as a robot body: the true map, moving objects, a motion model.

:class:`WorldBody` answers the navigation loop
(:class:`~dplusplus.navigation.loop.Navigation`) as a robot would: its sensor
reads the true world at the robot's cell and heading, and a decided move is
checked against the *static* true map before the robot carries it out.  A
planner that tries to enter a static obstacle or cut a corner has a bug: the
run stops with :class:`~dplusplus.navigation.body.IllegalMoveError`.  Moving
objects are not bugs but collisions, counted apart: robot-caused (the robot
moved into an object's cell or swapped cells with one) and object-caused (an
object walked into the robot).

Time is simulated on the loop's clock, shared with the moving objects.  A
point robot makes one move per control cycle; a diffdrive robot takes the
durations of its actions.  The clock never depends on measured compute time,
so a run is repeatable: the same inputs and seed give the same trajectory.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..navigation.body import Account, Outcome, Sensed, check_move
from ..planners.base import Cell
from ..sensing.knowledge import Knowledge
from ..sensing.sensors import Sensor
from ..world.grid import BLOCKED, FREE, UNKNOWN, Grid
from ..world.motion import MotionModel
from ..world.objects import DynamicWorld

CLEARANCE_HORIZON = 10  # cells: obstacles farther away do not count for min_clearance


def true_clearance(state: np.ndarray, cell: Cell, horizon: int = CLEARANCE_HORIZON) -> float:
    """Euclidean distance from ``cell`` to the nearest obstacle within ``horizon`` (else inf)."""
    h, w = state.shape
    x, y = cell
    y0, y1, x0, x1 = (
        max(0, y - horizon),
        min(h, y + horizon + 1),
        max(0, x - horizon),
        min(w, x + horizon + 1),
    )
    by, bx = np.nonzero(state[y0:y1, x0:x1] == BLOCKED)
    if by.size == 0:
        return math.inf
    d = np.sqrt((bx + x0 - x) ** 2 + (by + y0 - y) ** 2).min()
    return float(d) if d <= horizon else math.inf


class WorldBody:
    """A robot in the simulated grid world.

    Parameters
    ----------
    world : DynamicWorld
        The true world: the static map and the moving objects.
    start : (x, y)
        The robot's cell.
    sensor : Sensor
        What it sees with.
    motion : MotionModel
        How a decided cell becomes timed actions.
    connectivity : int
        The planner's (a move is checked as one such step).
    truth : Grid, optional
        The map the world was built from, which observers show (default: the world's).
    """

    def __init__(
        self,
        world: DynamicWorld,
        start: Cell,
        sensor: Sensor,
        motion: MotionModel,
        connectivity: int,
        truth: Grid | None = None,
    ) -> None:
        self.world, self.sensor, self.motion = world, sensor, motion
        self._truth = truth if truth is not None else world.grid
        self.connectivity = connectivity
        self.here = start
        self.min_clear = true_clearance(world.state, start)

    @property
    def truth(self) -> Grid:
        """The true map as the run was given it, for observers."""
        return self._truth

    def true_state(self) -> np.ndarray:
        """The world's static cells (the map's unknown cells as obstacles, no moving objects)."""
        return self.world.static

    def objects(self) -> tuple[Cell, ...]:
        """The cells of the moving objects now."""
        return tuple((int(o.position[0]), int(o.position[1])) for o in self.world.objects)

    def sense(self, knowledge: Knowledge, t: float) -> Sensed:
        """Read the sensor at the robot's cell and heading."""
        x, y = self.here
        return Sensed(
            self.here, self.sensor.observe(self.world.grid, knowledge, x, y, self.motion.heading_deg, t)
        )

    def execute(self, move: Cell, knowledge: Knowledge, t: float) -> Outcome:
        """Feel the cells the move needs, check it, then carry out the motion model's actions.

        Raises
        ------
        IllegalMoveError
            If the move is not one legal step on the static true map.
        """
        learnt: list[np.ndarray] = []
        felt, blocked = self._feel(move, knowledge, t)
        if felt is not None:
            learnt.append(felt)
            if blocked:  # plan again with what was felt
                return Outcome(cell=self.here, learnt=tuple(learnt))
        check_move(self.world.static, self.here, move, self.connectivity)
        actions: list[str] = []
        start_t, robot, objects = t, 0, 0
        motion = self.motion
        for action in motion.actions_to(self.here, move):
            if motion.guarded(action) and knowledge.state[move[1], move[0]] == BLOCKED:
                break  # seen after turning: an object stepped in front
            actions.append(action)
            t, r, o = self._act(action, move, t)
            robot, objects = robot + r, objects + o
            if motion.turns(action):
                learnt.append(self.sense(knowledge, t).changed)
        return Outcome(
            cell=self.here,
            actions=tuple(actions),
            elapsed_s=t - start_t,
            learnt=tuple(learnt),
            collisions=robot,
            object_collisions=objects,
        )

    def wait(self, t: float) -> Outcome:
        """Stand still for the motion model's wait; the objects move meanwhile."""
        end, robot, objects = self._act("wait", self.here, t)
        return Outcome(
            cell=self.here, actions=("wait",), elapsed_s=end - t, collisions=robot, object_collisions=objects
        )

    def _feel(self, move: Cell, knowledge: Knowledge, t: float) -> tuple[np.ndarray | None, bool]:
        """The proximity check before the robot commits to ``move``.

        Cells the move needs (the target, and for a diagonal the two side
        cells) that no sensor has reported are felt (the paper's short-range
        IR role).  Returns the cells whose knowledge changed (``None`` when none
        was felt) and whether a felt cell is blocked.  So only a move the
        robot's knowledge allowed can be a planner bug.
        """
        here = self.here
        h, w = knowledge.state.shape
        in_map = 0 <= move[0] < w and 0 <= move[1] < h
        if not (in_map and max(abs(move[0] - here[0]), abs(move[1] - here[1])) == 1):
            check_move(
                self.world.static, here, move, self.connectivity
            )  # raises: off the map, or not one step
        state = knowledge.state
        diagonal = move[0] != here[0] and move[1] != here[1]
        need = [move] + ([(move[0], here[1]), (here[0], move[1])] if diagonal else [])
        unseen = [c for c in need if state[c[1], c[0]] == UNKNOWN]
        if not unseen:
            return None, False
        xs, ys = zip(*unseen, strict=True)
        changed: np.ndarray = knowledge.record(
            np.array(xs), np.array(ys), self.world.state[list(ys), list(xs)], t
        )
        return changed, any(state[c[1], c[0]] == BLOCKED for c in unseen)

    def _act(self, action: str, there: Cell, t: float) -> tuple[float, int, int]:
        """Carry out one timed action towards ``there``; returns the clock after it and the
        (robot-caused, object-caused) collisions it brought.

        The world's objects move for the action's duration on the shared clock.
        """
        here = self.here
        dur = self.motion.duration(action)
        before = self.world.object_at(there)
        hits = self.world.advance(t + dur, robot=here)
        new = self.motion.apply(action, here, there)
        robot = objects = 0
        if new != here:
            swapped = before >= 0 and self.world.object_at(here) == before
            if self.world.object_at(new) >= 0 or swapped:
                robot = 1  # the robot's move ran into an object
        else:
            objects = hits  # an object walked into the robot standing still
        self.min_clear = min(self.min_clear, true_clearance(self.world.state, new))
        self.here = new
        return t + dur, robot, objects

    def set_obstacle(self, cell: Cell, blocked: bool, here: Cell, goal: Cell) -> None:
        """Add (``blocked``) or remove a static obstacle of the true map.

        Raises
        ------
        InputError
            For the robot's cell, the goal or a moving object's cell.
        """
        x, y = cell
        if blocked and (x, y) in (here, goal):
            raise InputError(f"obstacle: ({x}, {y}) is the robot's cell or the goal")
        world = self.world
        if world.occupied_by_object((x, y)):
            raise InputError(f"obstacle: ({x}, {y}) is a moving object's cell")
        world.static[y, x] = BLOCKED if blocked else FREE
        world.state[y, x] = world.static[y, x]

    def account(self) -> Account:
        """The robot's nearest approach to a true obstacle (its collisions are the outcomes')."""
        return Account(min_clearance=self.min_clear)


__all__ = ["CLEARANCE_HORIZON", "WorldBody", "true_clearance"]
