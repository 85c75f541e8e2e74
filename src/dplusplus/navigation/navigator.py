"""The robot's mind: what it knows, the layer it plans on, its planner and the cycle log.

A :class:`Navigator` is told which knowledge cells changed (:meth:`~Navigator.perceive`
for a reading, :meth:`~Navigator.learn` for cells learnt between decisions),
decides one move at a time (:meth:`~Navigator.decide`, timed into its
:class:`~dplusplus.navigation.log.CycleLog`) and can be given a new goal
(:meth:`~Navigator.retarget`).  It knows nothing of bodies, clocks or ends:
the loop (:class:`~dplusplus.navigation.loop.Navigation`) keeps those.
"""

from __future__ import annotations

import time

import numpy as np

from ..planners.base import Cell, Decision, Planner
from ..sensing.clearance import Clearance
from ..sensing.knowledge import Knowledge
from ..world.grid import UNKNOWN, unique_cells
from .log import CycleLog


class Navigator:
    """The knowledge, the clearance layer over it, the planner and the cycle log.

    Parameters
    ----------
    planner : Planner
        Any navigation planner.
    knowledge : Knowledge
        The robot's starting knowledge (written by the body's sensors).
    goal : (x, y)
        Where the robot goes.
    start : (x, y)
        Where it starts (the clearance layer keeps it and the goal free).
    layer : Clearance, optional
        The clearance layer the planner plans on instead of the knowledge.
    known_map : bool
        The robot was given the whole map.
    decides : bool
        Whether the run will decide at all (not at the goal already): only then is the
        first decision's list of known cells made, and the clearance layer built over them.
    known_cells : numpy.ndarray, optional
        ``(k, 2)`` cells (x, y) the knowledge holds (not UNKNOWN), when the caller has them
        already (a node that plans many goals on one map lists them once).
    """

    def __init__(
        self,
        planner: Planner,
        knowledge: Knowledge,
        goal: Cell,
        start: Cell,
        *,
        layer: Clearance | None = None,
        known_map: bool = False,
        decides: bool = True,
        known_cells: np.ndarray | None = None,
    ) -> None:
        self.planner, self.knowledge, self.layer, self.goal = planner, knowledge, layer, goal
        self.height, self.width = knowledge.state.shape
        self.connectivity: int = planner.connectivity
        self.known_map = bool(known_map)
        self.log = CycleLog()
        self.first_move_s: float | None = None
        self.expanded = 0  # cells closed by every decision
        self.decisions = 0
        self.decided_at: Cell = start  # the robot's cell at the last decision
        self._pending: list[np.ndarray] = []  # changed cells not yet told to the planner
        # A robot that starts knowing cells tells its planner of every one at the first
        # decision, the clearance layer built over them: both belong to loading the map.
        self._known_cells: np.ndarray | None = None
        if decides and (known_cells is not None or bool(knowledge.observed.any())):
            cells = (
                known_cells if known_cells is not None else np.argwhere(knowledge.state != UNKNOWN)[:, ::-1]
            )
            if layer is not None:
                cells = layer.update(knowledge.state, cells, start, goal, self.connectivity)
            self._known_cells = cells
        self._t_start = 0.0  # set by start()

    @property
    def plan_map(self) -> np.ndarray:
        """The map the planner plans on: the clearance layer once built, else the knowledge."""
        if self.layer is not None and self.layer.state is not None:
            return self.layer.state
        return self.knowledge.state

    def start(self, here: Cell) -> None:
        """Start the planner's clock and tell the planner the problem."""
        self.start_clock()
        self.planner.reset(self.width, self.height, here, self.goal)

    def start_clock(self) -> None:
        """(Re)start the planner's clock: ``first_move_s`` runs from here to the first move."""
        self._t_start = time.perf_counter()

    def learn(self, changed: np.ndarray) -> None:
        """Cells whose knowledge changed between decisions (felt, or seen after a turn):
        the planner is told of them with the next decision's changes."""
        self._pending.append(changed)

    def perceive(self, changed: np.ndarray, here: Cell) -> tuple[np.ndarray, np.ndarray]:
        """What the planner is given this cycle, from the cells a reading changed.

        Adds the cells learnt since the last decision, then brings the clearance
        layer up to date.

        Returns
        -------
        plan_map : numpy.ndarray
            The map the planner plans on (the knowledge, or its clearance layer).
        changed : numpy.ndarray
            ``(k, 2)`` cells (x, y) of ``plan_map`` changed since the last decision.
        """
        if self._pending:
            changed = np.concatenate([*self._pending, changed])
            changed = unique_cells(changed[:, 0], changed[:, 1], self.height)
            self._pending = []
        plan_map = self.knowledge.state
        if self.layer is not None:
            changed = self.layer.update(self.knowledge.state, changed, here, self.goal, self.connectivity)
            if self.layer.state is not None:  # (always, once updated)
                plan_map = self.layer.state
        if self._known_cells is not None:  # the first decision after the map was given:
            changed, self._known_cells = self._known_cells, None  # every cell, so all that changed
        return plan_map, changed

    def decide(self, plan_map: np.ndarray, here: Cell, changed: np.ndarray) -> Decision:
        """Ask the planner for one move, timed; the time goes into the cycle log."""
        t0 = time.perf_counter()
        decision = self.planner.decide(plan_map, here, changed)
        t1 = time.perf_counter()
        self.decisions += 1
        self.decided_at = here
        if self.first_move_s is None:
            self.first_move_s = t1 - self._t_start
        self.log.add(t1 - t0, decision)
        self.expanded += decision.closed
        return decision

    def retarget(self, goal: Cell, here: Cell) -> None:
        """A new goal: the planner is reset for it and told, at the next decision, of
        every cell the robot knows (as at the first decision of a robot given the map)."""
        self.goal = goal
        self.planner.reset(self.width, self.height, here, goal)
        self._known_cells = np.argwhere(self.plan_map != UNKNOWN)[:, ::-1].astype(np.int64)


__all__ = ["Navigator"]
