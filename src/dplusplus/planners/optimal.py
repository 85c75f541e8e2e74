"""Optimal planners: Dijkstra and A* on a known map, and replanning A*.

All three are thin users of :func:`dplusplus.planners.kernel.grid_search`.
A planner object keeps one :class:`~dplusplus.planners.kernel.Workspace`, so a
batch of queries on the same map allocates nothing after the first.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator

import numpy as np

from ..errors import InputError, check_bool
from ..world.grid import Grid
from ..world.moves import path_length
from .base import Cell, Decision, PlannerBase, PlanResult, Problem, Status
from .follow import PathFollower
from .kernel import (
    MODE_ASTAR,
    MODE_DIJKSTRA,
    MODE_GREEDY,
    Workspace,
    build_codes,
    grid_search,
    next_gen,
    trace_path,
)

ALGOS = ("astar", "dijkstra", "greedy")
_MODES = {"astar": MODE_ASTAR, "dijkstra": MODE_DIJKSTRA, "greedy": MODE_GREEDY}


def _check_connectivity(connectivity: int) -> int:
    if connectivity not in (4, 8):
        raise InputError(f"connectivity must be 4 or 8, got {connectivity!r}")
    return int(connectivity)


class GridSearch:
    """Dijkstra or A* (octile heuristic) over a whole, known map.

    Parameters
    ----------
    algo : {"astar", "dijkstra", "greedy"}
        "greedy" is greedy best-first search (key h alone): it finds a path
        when one exists, not the shortest.
    connectivity : {8, 4}
        8: orthogonal and diagonal moves (no corner cutting); 4: orthogonal only.
    allow_unknown : bool
        Whether UNKNOWN cells may be crossed (as nav2's ``allow_unknown``).

    :meth:`plan` answers a :class:`PlanResult` with status ``Status.FOUND`` or
    ``Status.UNREACHABLE``.
    """

    def __init__(self, algo: str = "astar", *, connectivity: int = 8, allow_unknown: bool = False):
        if algo not in ALGOS:
            raise InputError(f"algo must be one of {', '.join(ALGOS)}, got {algo!r}")
        self.name = algo
        self.connectivity = _check_connectivity(connectivity)
        self.allow_unknown = check_bool(allow_unknown, "allow_unknown")
        self._mode = _MODES[algo]
        self._ws: Workspace | None = None

    def _workspace(self, w: int, h: int) -> Workspace:
        if self._ws is None:
            self._ws = Workspace(Workspace.nodes_for(w, h))
        self._ws.ensure(Workspace.nodes_for(w, h))
        return self._ws

    def load(self, state: np.ndarray) -> None:
        """Copy a ``uint8`` state array into the search buffer (once per map)."""
        h, w = state.shape
        ws = self._workspace(w, h)
        build_codes(state, self.allow_unknown, 0, 0, w - 1, h - 1, ws.codes)
        self._shape = (h, w)

    def search_loaded(self, start: Cell, goal: Cell) -> tuple[np.ndarray | None, int]:
        """Shortest path on the last :meth:`load`-ed map: ``(path or None, expanded)``."""
        _, w = self._shape
        ws = self._ws
        if ws is None:
            raise RuntimeError("load() a map before search_loaded()")
        ww = w + 2
        s = (start[1] + 1) * ww + start[0] + 1
        t = (goal[1] + 1) * ww + goal[0] + 1
        gen = next_gen(ws.stamp, ws.genbox)
        n_closed, reached, _ = grid_search(
            ws.arrays, ww, s, t, goal[0] + 1, goal[1] + 1, self.connectivity == 8, self._mode, True, gen
        )
        if not reached:
            return None, int(n_closed)
        return trace_path(ws.parent, t, 0, 0, ww), int(n_closed)

    def search(self, state: np.ndarray, start: Cell, goal: Cell) -> tuple[np.ndarray | None, int]:
        """Shortest path on a raw ``uint8`` state array: ``(path or None, expanded)``."""
        self.load(state)
        return self.search_loaded(start, goal)

    def _result(self, problem: Problem, path: np.ndarray | None, expanded: int, dt: float) -> PlanResult:
        if path is None:
            return PlanResult(
                Status.UNREACHABLE,
                self.name,
                problem.start,
                problem.goal,
                np.empty((0, 2), dtype=np.int64),
                None,
                expanded,
                dt,
            )
        return PlanResult(
            Status.FOUND, self.name, problem.start, problem.goal, path, float(path_length(path)), expanded, dt
        )

    def plan(self, problem: Problem) -> PlanResult:
        """Solve ``problem`` on its (fully known) map."""
        t0 = time.perf_counter()
        path, expanded = self.search(problem.grid.state, problem.start, problem.goal)
        return self._result(problem, path, expanded, time.perf_counter() - t0)

    def plan_many(self, grid: Grid, pairs: Iterable[tuple[Cell, Cell]]) -> Iterator[PlanResult]:
        """Solve many (start, goal) pairs on one map, copying the map once.

        Yields one :class:`PlanResult` per pair; ``plan_time_s`` counts the
        search only (the one copy of the map is not charged to any query).
        """
        self.load(grid.state)
        for start, goal in pairs:
            problem = Problem(grid, start, goal, allow_unknown=self.allow_unknown)
            t0 = time.perf_counter()
            path, expanded = self.search_loaded(problem.start, problem.goal)
            yield self._result(problem, path, expanded, time.perf_counter() - t0)


def plan(
    grid: Grid,
    start: Cell,
    goal: Cell,
    algo: str = "astar",
    *,
    connectivity: int = 8,
    allow_unknown: bool = False,
) -> PlanResult:
    """Shortest path from ``start`` to ``goal`` on a known ``grid``.

    Examples
    --------
    >>> from dplusplus import Grid, plan
    >>> plan(Grid.empty(10, 10), (0, 9), (9, 0)).length  # doctest: +ELLIPSIS
    12.72792...
    """
    problem = Problem(grid, start, goal, allow_unknown=allow_unknown)
    return GridSearch(algo, connectivity=connectivity, allow_unknown=allow_unknown).plan(problem)


class AStarReplan(PlannerBase):
    """Replanning A*: A* from the robot to the goal on what the robot knows,
    unknown cells assumed free, solved again every cycle; the robot takes the
    first step of the path.

    Decisions are ``Status.MOVE`` or ``Status.UNREACHABLE`` (no path on the
    knowledge).
    """

    name = "astar-replan"

    def __init__(self, *, connectivity: int = 8):
        self.connectivity = _check_connectivity(connectivity)
        self._search = GridSearch("astar", connectivity=connectivity, allow_unknown=True)
        self.goal: Cell = (0, 0)

    def reset(self, width: int, height: int, start: Cell, goal: Cell) -> None:
        """Start a run: the goal set and the map-sized search arrays made."""
        self.goal = goal
        self._search._ws = Workspace(Workspace.nodes_for(width, height))

    def decide(self, knowledge: np.ndarray, robot: Cell, changed: np.ndarray | None = None) -> Decision:
        """A* from the robot to the goal on the knowledge (unknown cells free), every cycle; the path's first
        move.

        Parameters
        ----------
        knowledge : numpy.ndarray
            The robot's ``(height, width)`` map of FREE, BLOCKED and UNKNOWN cells.
        robot : Cell
            The robot's cell, never the goal.
        changed : numpy.ndarray or None
            The ``(k, 2)`` cells the last reading changed (None: unknown which); not used.

        Returns
        -------
        Decision
            The first move of the shortest path; UNREACHABLE when the knowledge has none.
        """
        path, expanded = self._search.search(knowledge, robot, self.goal)
        if path is None or len(path) < 2:
            return Decision(move=None, status=Status.UNREACHABLE, closed=expanded)
        return Decision(
            move=(int(path[1, 0]), int(path[1, 1])),
            closed=expanded,
            waypoint=self.goal,
            plan_cost=float(path_length(path)),
        )


class KnownMapPlanner(PlannerBase):
    """Dijkstra or A* as the paper uses them: on the whole map, known in advance.

    The first :meth:`decide` plans the whole path (so the first-move latency
    includes the whole search); later cycles follow it.  When the next step
    is no longer legal (its cell, or a corner of a diagonal, turned BLOCKED:
    a moving object, or a cell felt on an unknown map), it plans again from
    where it is; an object further along the path may be gone when the robot
    gets there, so only the next step is checked.
    Run it with ``navigate(..., known_map=True)``.

    Decisions are ``Status.MOVE`` or ``Status.UNREACHABLE``.
    """

    def __init__(self, algo: str = "astar", *, connectivity: int = 8):
        self._search = GridSearch(algo, connectivity=connectivity, allow_unknown=True)
        self.name = algo
        self.connectivity = self._search.connectivity
        self._follow = PathFollower(horizon="step", allow_unknown=True)

    def reset(self, width: int, height: int, start: Cell, goal: Cell) -> None:
        """Start a run: the goal set, no path kept, the map-sized search arrays made."""
        self.goal = goal
        self._follow.clear()
        self._search._ws = Workspace(Workspace.nodes_for(width, height))

    def decide(self, knowledge: np.ndarray, robot: Cell, changed: np.ndarray | None = None) -> Decision:
        """Follow the shortest path found on the known map; search again only when its next step is not clear.

        Parameters
        ----------
        knowledge : numpy.ndarray
            The robot's ``(height, width)`` map of FREE, BLOCKED and UNKNOWN cells.
        robot : Cell
            The robot's cell, never the goal.
        changed : numpy.ndarray or None
            The ``(k, 2)`` cells the last reading changed (None: unknown which); not used.

        Returns
        -------
        Decision
            The next move of the path; UNREACHABLE when no path is left (the path kept stays, for after a
            wait).
        """
        expanded = 0
        move = self._follow.next_move(knowledge, robot)
        if move is None:
            path, expanded = self._search.search(knowledge, robot, self.goal)
            if path is None or len(path) < 2:
                # The path kept (if any) stays: after a wait it may be clear again.
                return Decision(move=None, status=Status.UNREACHABLE, closed=expanded)
            move = self._follow.start(path)
        return Decision(
            move=move,
            closed=expanded,
            waypoint=self.goal,
            plan_cost=float(path_length(self._follow.remaining())),
        )
