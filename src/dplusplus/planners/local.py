"""Local (reactive) navigation: greedy best-first search and an artificial potential field.

* :class:`GreedyBestFirst` - each cycle, greedy best-first search (the
  kernel's ``MODE_GREEDY``: OPEN ordered by h alone, h the octile distance to
  the goal) from the robot to the goal on the robot's knowledge, unknown cells
  assumed free; the robot takes the first step of the path found.  The D++
  paper notes that D++ with a small DETECTIVE RANGE behaves like this.
* :class:`PotentialField` - O. Khatib, "Real-time obstacle avoidance for
  manipulators and mobile robots", IJRR 5(1), 1986, on the grid: an
  attractive potential towards the goal plus Khatib's FIRAS repulsive
  potential of every known obstacle cell within the influence distance; the
  robot steps to its legal neighbour of least potential, and gives up
  (``Status.STUCK``) at a local minimum or when it keeps coming back to a cell.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import InputError, check_int
from ..world.grid import BLOCKED
from ..world.moves import DX, DY, can_step, path_length
from .base import Cell, Decision, PlannerBase, Status
from .codes import MOVE, STUCK, UNREACHABLE, to_status
from .follow import PathFollower
from .kernel import Workspace
from .optimal import GridSearch, _check_connectivity

if TYPE_CHECKING:
    from numpy.typing import NDArray

ATTRACTIVE = ("quadratic", "conic")


REPLAN = ("blocked", "always")


class GreedyBestFirst(PlannerBase):
    """Greedy best-first search from the robot to the goal on the knowledge.

    The search is :class:`~dplusplus.planners.optimal.GridSearch` in
    ``"greedy"`` mode (one call of the shared kernel, key h alone) over the
    whole knowledge map with the freespace assumption.  It finds a path
    whenever the knowledge has one, not the shortest; the robot takes its
    first step.

    Parameters
    ----------
    replan : {"blocked", "always"}
        ``"always"``: search again every cycle and take the first step.  That
        can oscillate for ever: the greedy path from the next cell need not
        be the rest of the path from this one (in the demo U-trap, from
        (24, 24) to (24, 3), the robot ends up alternating under the top wall
        with nothing new to learn).  ``"blocked"`` (default): keep the path
        and follow it one cell per cycle, and search again only when a step
        of it is no longer legal on the knowledge.  Every new search is then
        caused by a newly observed obstacle on the path, which can happen
        only finitely often, so the robot reaches the goal whenever it is
        reachable.
    connectivity : {8, 4}
        Moves searched.

    Decisions are ``Status.MOVE`` or ``Status.UNREACHABLE`` (no path on the
    knowledge).
    """

    name = "greedy"

    def __init__(self, *, replan: str = "blocked", connectivity: int = 8):
        if replan not in REPLAN:
            raise InputError(f"replan must be one of {REPLAN}, got {replan!r}")
        self.replan = replan
        self.connectivity = _check_connectivity(connectivity)
        self._search = GridSearch("greedy", connectivity=connectivity, allow_unknown=True)
        self._follow = PathFollower(horizon="path", allow_unknown=True)
        self.goal: Cell = (0, 0)

    def reset(self, width: int, height: int, start: Cell, goal: Cell) -> None:
        """Start a run: the map-sized search arrays made, no path kept."""
        self.goal = (int(goal[0]), int(goal[1]))
        # Allocate the map-sized search arrays once per run, as AStarReplan does.
        self._search._ws = Workspace(Workspace.nodes_for(width, height))
        self._follow.clear()

    def decide(self, knowledge: np.ndarray, robot: Cell, changed: np.ndarray | None = None) -> Decision:
        """Greedy best-first search from the robot to the goal; the first move of its path.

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
            The next move of the path (with ``replan="blocked"``, of the path kept while it stays clear);
            UNREACHABLE when the knowledge has no path.
        """
        if self.replan == "blocked":
            move = self._follow.next_move(knowledge, robot)
            if move is not None:
                return Decision(
                    move=move, waypoint=self.goal, plan_cost=float(path_length(self._follow.remaining()))
                )
        path, expanded = self._search.search(knowledge, robot, self.goal)
        if path is None or len(path) < 2:
            self._follow.clear()
            return Decision(move=None, status=Status.UNREACHABLE, closed=expanded)
        move = self._follow.start(path)
        return Decision(move=move, closed=expanded, waypoint=self.goal, plan_cost=float(path_length(path)))


# --------------------------------------------------------------------------
# Artificial potential field
# --------------------------------------------------------------------------
@njit(cache=True)
def potential(
    knowledge: NDArray[np.uint8],
    x: int,
    y: int,
    gx: int,
    gy: int,
    k_att: float,
    k_rep: float,
    d0: float,
    conic: bool,
) -> float:
    """Potential U of cell (x, y): attractive + repulsive (Khatib 1986).

    Attractive: ``0.5 * k_att * d^2`` (quadratic, Khatib's form) or
    ``k_att * d`` (conic), d the Euclidean distance to the goal.  Repulsive:
    Khatib's FIRAS term ``0.5 * k_rep * (1/rho - 1/d0)^2`` summed over every
    known BLOCKED cell whose centre lies within ``d0`` of the cell's centre
    (rho that distance, >= 1 since the cell itself is free).  Only the
    ``(2 floor(d0) + 1)^2`` square around the cell is read, so the work is
    bounded by ``d0``, not by the map.
    """
    hh, w = knowledge.shape
    dxg = float(x - gx)
    dyg = float(y - gy)
    d = math.sqrt(dxg * dxg + dyg * dyg)
    u = k_att * d if conic else 0.5 * k_att * d * d
    r = int(math.floor(d0))  # noqa: RUF046  (an explicit integer type for numba)
    for oy in range(max(0, y - r), min(hh, y + r + 1)):
        for ox in range(max(0, x - r), min(w, x + r + 1)):
            if knowledge[oy, ox] != BLOCKED:
                continue  # unknown cells are assumed free: they do not repel
            rho = math.sqrt(float((ox - x) * (ox - x) + (oy - y) * (oy - y)))
            if rho < d0:
                q = 1.0 / rho - 1.0 / d0
                u += 0.5 * k_rep * q * q
    return u


@njit(cache=True)
def apf_decide(
    knowledge: NDArray[np.uint8],
    rx: int,
    ry: int,
    gx: int,
    gy: int,
    diagonal: bool,
    k_att: float,
    k_rep: float,
    d0: float,
    conic: bool,
    out: NDArray[np.int64],
) -> int:
    """Steepest descent of the potential by one cell from (rx, ry).

    The robot moves to the legal neighbour of least potential (ties: the
    first in the kernel's DX/DY order).  Writes ``out = [move_x, move_y,
    cells_evaluated]``; returns ``MOVE``, ``STUCK`` (a local minimum: no legal
    neighbour has a potential strictly below the robot's cell) or
    ``UNREACHABLE`` (no legal neighbour at all).
    """
    n_dirs = 8 if diagonal else 4
    u0 = potential(knowledge, rx, ry, gx, gy, k_att, k_rep, d0, conic)
    best = math.inf
    best_k = -1
    evaluated = 1
    for k in range(n_dirs):
        if not can_step(knowledge, rx, ry, DX[k], DY[k], True):
            continue
        u = potential(knowledge, rx + DX[k], ry + DY[k], gx, gy, k_att, k_rep, d0, conic)
        evaluated += 1
        if u < best:
            best = u
            best_k = k
    out[2] = evaluated
    if best_k < 0:
        return UNREACHABLE
    if not best < u0:
        return STUCK
    out[0] = rx + DX[best_k]
    out[1] = ry + DY[best_k]
    return MOVE


class PotentialField(PlannerBase):
    """Artificial potential field navigation (Khatib 1986) on the grid.

    Each cycle the robot steps to its legal neighbour (no corner cutting,
    unknown cells free) of least potential U = attractive + repulsive, see
    :func:`potential`; only known obstacles repel.

    The run ends with ``Status.STUCK`` when

    * the robot is at a local minimum: no legal neighbour has a potential
      strictly lower than its own cell's; or
    * it oscillates: every :meth:`decide` counts a visit of the robot's cell,
      and the visit that makes a cell's count exceed ``max_revisits`` ends
      the run.  (On fixed knowledge strict descent cannot revisit a cell;
      revisits happen when newly seen obstacles raise the potential ahead, the
      classic APF oscillation in front of a trap or in a corridor.)

    ``Status.UNREACHABLE`` is returned only when the robot has no legal move;
    every other decision is ``Status.MOVE``.

    Parameters
    ----------
    k_att : float
        Attractive gain.
    k_rep : float
        Repulsive gain (Khatib's eta).
    influence : float
        d0, the distance (in cells, between cell centres) beyond which an
        obstacle does not repel; > 1 so that adjacent obstacles repel.
    max_revisits : int
        Visits of one cell allowed before the run counts as oscillating.
    attractive : {"quadratic", "conic"}
        Khatib's quadratic well ``0.5 k_att d^2`` (default), or the conic
        ``k_att d``, whose pull does not grow with the distance to the goal,
        so the balance against the repulsion is the same near and far from
        the goal.
    connectivity : {8, 4}
        Moves considered.
    """

    name = "apf"

    def __init__(
        self,
        k_att: float = 1.0,
        k_rep: float = 10.0,
        influence: float = 3.0,
        max_revisits: int = 3,
        *,
        attractive: str = "quadratic",
        connectivity: int = 8,
    ):
        if not k_att > 0 or not k_rep >= 0:
            raise InputError(f"need k_att > 0 and k_rep >= 0, got {k_att!r}, {k_rep!r}")
        if not influence > 1:
            raise InputError(f"influence distance must be > 1 cell, got {influence!r}")
        check_int(max_revisits, "max_revisits", 1)
        if attractive not in ATTRACTIVE:
            raise InputError(f"attractive must be one of {ATTRACTIVE}, got {attractive!r}")
        self.k_att = float(k_att)
        self.k_rep = float(k_rep)
        self.influence = float(influence)
        self.max_revisits = int(max_revisits)
        self.attractive = attractive
        self.connectivity = _check_connectivity(connectivity)
        self.goal: Cell = (0, 0)
        self.visits = np.zeros((1, 1), dtype=np.int32)
        self._out = np.zeros(3, dtype=np.int64)

    def reset(self, width: int, height: int, start: Cell, goal: Cell) -> None:
        """Start a run: the goal set and no cell visited."""
        self.goal = (int(goal[0]), int(goal[1]))
        self.visits = np.zeros((height, width), dtype=np.int32)

    def decide(self, knowledge: np.ndarray, robot: Cell, changed: np.ndarray | None = None) -> Decision:
        """Step to the neighbour of least potential U; STUCK at a local minimum or at a cell visited too
        often.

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
            The move; or none, STUCK when no neighbour is lower or this cell has had more than
            ``max_revisits`` visits, UNREACHABLE when no neighbour is legal.
        """
        x, y = robot
        self.visits[y, x] += 1
        if self.visits[y, x] > self.max_revisits:
            return Decision(move=None, status=Status.STUCK, waypoint=self.goal)
        out = self._out
        code = apf_decide(
            knowledge,
            x,
            y,
            self.goal[0],
            self.goal[1],
            self.connectivity == 8,
            self.k_att,
            self.k_rep,
            self.influence,
            self.attractive == "conic",
            out,
        )
        move = (int(out[0]), int(out[1])) if code == MOVE else None
        return Decision(move=move, status=to_status(code), closed=int(out[2]), waypoint=self.goal)
