"""The problem, the results, and the one planner interface.

As in OMPL, the *problem* (map, start, goal), the *planner* and the validity
rules (:func:`dplusplus.world.moves.can_step`) are separate objects.

Two kinds of use share these types:

* known-map planning: ``planner.plan(problem) -> PlanResult`` (Dijkstra, A*);
* navigation, where the robot knows only what it has sensed: every navigation
  algorithm implements :class:`Planner` (``reset`` once, then ``decide`` once
  per cycle) and the simulator drives it.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from ..errors import check_bool
from ..world.grid import Grid, as_grid

if TYPE_CHECKING:
    from numpy.typing import NDArray

Cell = tuple[int, int]


class Status(StrEnum):
    """Every status a search, a decision or a navigation run can end in.

    A :class:`~enum.StrEnum`: each member equals its string (``Status.FOUND ==
    "found"``) and is written as that string in JSON.

    * known-map search (:class:`PlanResult`): ``FOUND`` or ``UNREACHABLE``;
    * one cycle's decision (:class:`Decision`): ``MOVE``, ``WAIT`` (the planner
      asks to stand still for a cycle; D* and D* Lite answer it when asked at
      the goal), ``UNREACHABLE`` (proved on the planner's knowledge) or
      ``STUCK`` (a local method gave up);
    * a navigation run (``NavResult``): ``REACHED``, ``UNREACHABLE``, ``STUCK``
      or ``STEP_LIMIT``; a run driving a robot over a link (``dpp drive``) may
      also end ``LINK_LOST`` (no valid frame for the link timeout) or
      ``POSE_CONFLICT`` (the robot reported a pose off the host's map, or one
      its commands and the protocol cannot explain);
    * a run stopped from outside (Ctrl-C, SIGTERM): ``INTERRUPTED`` (what a
      recording's last cycle says).
    """

    FOUND = "found"
    MOVE = "move"
    WAIT = "wait"
    REACHED = "reached"
    UNREACHABLE = "unreachable"
    STUCK = "stuck"
    STEP_LIMIT = "step_limit"
    LINK_LOST = "link_lost"
    POSE_CONFLICT = "pose_conflict"
    INTERRUPTED = "interrupted"


@dataclass(frozen=True)
class Problem:
    """A start and a goal on a map; validated on construction.

    The rule for start and goal: each must be a pair of integers ``(x, y)``
    on the map, on a cell the search may enter, that is a ``FREE`` cell, or
    an ``UNKNOWN`` one only when ``allow_unknown`` is true (as it is for a
    search that may cross unknown cells).  A ``BLOCKED`` cell is never
    accepted.

    Parameters
    ----------
    grid : Grid
        The map.
    start, goal : (x, y)
        Cells (Python or numpy integers; floats, bools and a third value are
        refused).
    allow_unknown : bool
        Whether start and goal may be ``UNKNOWN`` cells; give the search's
        own ``allow_unknown``.

    Raises
    ------
    TypeError
        If ``grid`` is not a :class:`~dplusplus.world.grid.Grid` (a map path,
        an array).
    InputError
        Naming ``start`` or ``goal``, the cell and what is wrong with it.
    """

    grid: Grid
    start: Cell
    goal: Cell
    allow_unknown: bool = False

    def __post_init__(self) -> None:
        grid = as_grid(self.grid)
        object.__setattr__(self, "allow_unknown", check_bool(self.allow_unknown, "allow_unknown"))
        for what in ("start", "goal"):
            cell = grid.check_cell(getattr(self, what), what, allow_unknown=self.allow_unknown)
            object.__setattr__(self, what, cell)


@dataclass
class PlanResult:
    """Outcome of a known-map search.

    ``status`` is ``Status.FOUND`` or ``Status.UNREACHABLE``.  ``path`` is an
    ``(n, 2)`` integer array of ``(x, y)`` from start to goal (empty when the
    goal is unreachable, and ``length`` is then ``None``).
    """

    status: Status
    algo: str
    start: Cell
    goal: Cell
    path: np.ndarray
    length: float | None
    expanded: int
    plan_time_s: float

    @property
    def found(self) -> bool:
        """Whether a path was found."""
        return self.status == Status.FOUND

    def to_json(self) -> dict[str, object]:
        """The result as a JSON-ready dict, the fields of ``plan --json``."""
        return {
            "status": self.status,
            "algo": self.algo,
            "start": list(self.start),
            "goal": list(self.goal),
            "path": self.path.tolist(),
            "length": self.length,
            "expanded": self.expanded,
            "plan_time_s": self.plan_time_s,
        }


@dataclass(kw_only=True)
class Decision:
    """What a navigation planner decided in one cycle.

    Every field is keyword-only: ``Decision(move=(3, 4), closed=12)``.

    Attributes
    ----------
    move : (x, y) or None
        The neighbour cell to move to; ``None`` when ``status`` is not ``MOVE``.
    status : Status
        ``MOVE``, ``WAIT`` (stand still for a cycle), ``UNREACHABLE`` (the
        planner proved the goal cannot be reached on its knowledge) or
        ``STUCK`` (a local method gave up).
    closed : int
        Cells closed by all searches of this cycle (work done).
    range_used : int
        Search window half-width actually used (after any widening); 0 when the
        planner has no window.
    waypoint : (x, y) or None
        The cell the planner steered towards.
    plan_cost : float or None
        Cost of the whole path the planner currently plans from the robot to
        the goal on its knowledge, for planners that keep one (A*, D*, D* Lite).
    """

    move: Cell | None
    status: Status = Status.MOVE
    closed: int = 0
    range_used: int = 0
    waypoint: Cell | None = None
    plan_cost: float | None = None


@runtime_checkable
class Planner(Protocol):
    """The interface every navigation algorithm implements.

    ``knowledge`` is the robot's ``(height, width)`` ``uint8`` map of FREE /
    BLOCKED / UNKNOWN cells; planners read it and never write it.  ``changed``
    is an ``(k, 2)`` integer array of the cells (x, y) whose knowledge changed
    since the previous call (all observed cells on the first call), so that
    incremental planners (D*, D* Lite) need not compare whole maps.

    Attributes
    ----------
    name : str
        The planner's name (its CLI name for the library's planners).
    connectivity : int
        8 (orthogonal and diagonal moves, no corner cutting) or 4.
    detective_range : int
        Half-width of the planner's search window (D++'s DETECTIVE RANGE); 0
        when the planner has no window.
    old_mask : numpy.ndarray or None
        Boolean ``(height, width)`` map of the cells the planner counts as
        visited (D++'s OLD cells); ``None`` when it keeps none.

    :class:`PlannerBase` gives a planner the defaults of the last three.
    """

    name: str
    connectivity: int
    detective_range: int

    @property
    def old_mask(self) -> np.ndarray | None:
        """Boolean map of the cells the planner counts as visited, or ``None``."""

    def reset(self, width: int, height: int, start: Cell, goal: Cell) -> None:
        """Forget everything; a new run on a ``width`` x ``height`` map begins."""

    def decide(self, knowledge: np.ndarray, robot: Cell, changed: np.ndarray | None = None) -> Decision:
        """Choose the next move from ``robot`` (never called at the goal)."""


@dataclass(frozen=True)
class SearchView:
    """What a planner's last decision looked at, for monitors and recordings.

    Attributes
    ----------
    path : numpy.ndarray or None
        ``(n, 2)`` cells (x, y) of the path the decision follows, from the cell
        the robot decided at to where the planner steers (its WAYPOINT or the goal).
    window : (x0, y0, x1, y1) or None
        The search window of the decision's last search (D++'s DETECTIVE RANGE,
        clipped to the map); ``None`` when the decision searched nothing.
    closed : numpy.ndarray or None
        ``(k, 2)`` cells closed by that search.
    """

    path: np.ndarray | None = None
    window: tuple[int, int, int, int] | None = None
    closed: np.ndarray | None = None


# Optional capabilities: small protocols that observers test with ``isinstance``
# instead of probing attributes, so that a planner of another package can offer them.


@runtime_checkable
class Named(Protocol):
    """Has a ``name``: a planner or a sensor, which the warm-up looks up by it."""

    name: str


@runtime_checkable
class ShowsSearch(Protocol):
    """Shows what its last decision looked at (every :class:`PlannerBase` does)."""

    def last_search(self, robot: Cell, decision: Decision) -> SearchView | None:
        """What the last decision, made at ``robot`` and answered ``decision``, looked at."""


@runtime_checkable
class LooksAhead(Protocol):
    """Searches a bounded lookahead before each move (the real-time planners).

    Attributes
    ----------
    lookahead : int
        States expanded (or depth searched) per decision.
    """

    lookahead: int


@runtime_checkable
class TagsStates(Protocol):
    """Keeps D*'s per-state tags, NEW (0), OPEN or CLOSED, flat (node ``y * width + x``).

    Attributes
    ----------
    t : numpy.ndarray
        The tags, ``uint8``; set from the first :meth:`~Planner.reset` on.
    """

    t: NDArray[np.uint8]


class PlannerBase:
    """Defaults of the :class:`Planner` attributes: 8-connected, no search
    window (``detective_range = 0``) and no visited-cell map (``old_mask`` is
    ``None``).  Planners that have them set or override them."""

    connectivity: int = 8
    detective_range: int = 0

    @property
    def old_mask(self) -> np.ndarray | None:
        """``None``: the planner keeps no map of visited cells."""
        return None

    def last_search(self, robot: Cell, decision: Decision) -> SearchView | None:
        """What the last :meth:`decide` (made at ``robot``, answered ``decision``) looked at.

        Read after the decision, outside its timing, and only by observers
        (a monitor, a recording): it changes nothing.  ``None`` (the default):
        the planner shows nothing.
        """
        return None


def check_decide_call(knowledge: np.ndarray, robot: Cell, shape: tuple[int, int]) -> None:
    """Raise ``ValueError`` unless ``knowledge`` is the ``shape`` the planner was reset for
    and ``robot`` is on it (kernels that index without bounds checks call this first)."""
    h, w = knowledge.shape
    if (h, w) != shape:
        raise ValueError(f"knowledge is {w}x{h}, but the planner was reset for {shape[1]}x{shape[0]}")
    if not (0 <= robot[0] < w and 0 <= robot[1] < h):
        raise ValueError(f"robot cell ({robot[0]}, {robot[1]}) is outside the {w}x{h} map")
