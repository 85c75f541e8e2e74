"""One path follower for every planner that commits to a planned path.

D++ keeps the path to the goal once the goal is its WAYPOINT;
:class:`~dplusplus.planners.optimal.KnownMapPlanner` (A* and Dijkstra on a
known map) keeps the path it planned; LSS-LRTA*, RTAA* and greedy best-first
keep the path of their last search.  The simulator moves one cell per
``decide``, so each of them steps along its path with a :class:`PathFollower`
and searches again only when the follower asks for it.

A step of the path is legal when :func:`dplusplus.world.moves.can_step` allows
it on the current knowledge: its cell and, for a diagonal, both corner cells
passable (UNKNOWN counts as passable when the planner searches with the
freespace assumption).  The next step is always checked so; how much of the
path beyond it must still be clear is each planner's *horizon*.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import InputError, check_bool
from ..world.moves import can_step, passable
from .base import Cell

if TYPE_CHECKING:
    from numpy.typing import NDArray

#: How much of the path ahead must stay clear for the robot to keep to it.
HORIZONS = ("path", "cells", "step")


@njit(cache=True)
def path_is_clear(
    knowledge: NDArray[np.uint8],
    path: NDArray[np.int64],
    pos: int,
    n_steps: int,
    cells_after: bool,
    allow_unknown: bool,
) -> bool:
    """True if the path ahead of ``path[pos]`` is clear on the knowledge.

    ``path`` is an ``(n, 2)`` array of cells ``(x, y)``.  The steps
    ``path[i] -> path[i + 1]`` for ``pos <= i < pos + n_steps`` must be legal
    (:func:`~dplusplus.world.moves.can_step`); with ``cells_after``, every
    later cell of the path must be passable as well.
    """
    last = path.shape[0] - 1
    stop = min(pos + n_steps, last)
    for i in range(pos, stop):
        x = path[i, 0]
        y = path[i, 1]
        if not can_step(knowledge, x, y, path[i + 1, 0] - x, path[i + 1, 1] - y, allow_unknown):
            return False
    if cells_after:
        for i in range(stop + 1, last + 1):
            if not passable(knowledge, path[i, 0], path[i, 1], allow_unknown):
                return False
    return True


def warm() -> None:
    """Load (or compile) :func:`path_is_clear` for the arrays a follower passes it.

    A planner's warm-up calls this: its tiny problem may never follow a path, and
    the first real call would then load the kernel inside a timed cycle.
    """
    from ..world.grid import UNKNOWN

    knowledge = np.full((2, 2), UNKNOWN, dtype=np.uint8)
    path = np.array([[0, 0], [1, 1]], dtype=np.int64)
    path_is_clear(knowledge, path, 0, 1, True, True)


class PathFollower:
    """A planned path and the robot's place on it.

    Parameters
    ----------
    horizon : {"path", "cells", "step"}
        How much of the path beyond the next step must be clear.  ``"path"``:
        every remaining step must be legal, so the planner searches again as
        soon as its knowledge shows the path cannot be driven to its end (the
        real-time search papers' rule: stop when an action cost on the path
        increased).  ``"cells"``: every remaining cell must be passable; a
        blocked corner of a later diagonal counts when that step is next (D++'s
        rule for its path to the goal).  ``"step"``: nothing beyond the next
        step (a robot that knows the map and meets a moving object ahead keeps
        its plan until the object is in the way).
    allow_unknown : bool
        Whether UNKNOWN cells are passable: the rule the planner searched with.
    """

    def __init__(self, *, horizon: str = "path", allow_unknown: bool = True):
        if horizon not in HORIZONS:
            raise InputError(f"horizon must be one of {HORIZONS}, got {horizon!r}")
        self.horizon = horizon
        self.allow_unknown = check_bool(allow_unknown, "allow_unknown")
        # path_is_clear's arguments: steps checked with can_step, later cells passable
        self._n_steps = 1 << 62 if horizon == "path" else 1
        self._cells_after = horizon == "cells"
        self.path: np.ndarray | None = None
        self.pos = 0

    def clear(self) -> None:
        """Forget the path: the next :meth:`next_move` asks for a search."""
        self.path = None
        self.pos = 0

    def start(self, path: np.ndarray) -> Cell | None:
        """Adopt ``path`` (``(n, 2)`` int64, the robot's cell first) as the robot
        takes its first step; return that step, ``path[1]``.

        A path of fewer than two cells has no step: nothing is kept, and the
        result is ``None``.
        """
        if path.shape[0] < 2:
            self.clear()
            return None
        self.path = path
        self.pos = 1
        return int(path[1, 0]), int(path[1, 1])

    def next_move(self, knowledge: np.ndarray, robot: Cell) -> Cell | None:
        """The next cell of the path, or ``None`` when a new search is due.

        A search is due when there is no path, the robot is at its end or not
        at the path's current cell, or a step within the horizon is no longer
        legal.  Then nothing changes: the caller decides whether to
        :meth:`clear` or to :meth:`start` a new path.  Costs one legality check
        per step in the horizon, no search.
        """
        path, pos = self.path, self.pos
        if path is None or pos >= path.shape[0] - 1 or path[pos, 0] != robot[0] or path[pos, 1] != robot[1]:
            return None
        if not path_is_clear(knowledge, path, pos, self._n_steps, self._cells_after, self.allow_unknown):
            return None
        self.pos = pos + 1
        return int(path[pos + 1, 0]), int(path[pos + 1, 1])

    def remaining(self) -> np.ndarray:
        """The rest of the path, from the cell the last returned step starts at
        (the robot's cell when it was returned) to the end."""
        if self.path is None:
            raise RuntimeError("no path is being followed")
        return self.path[self.pos - 1 :]
