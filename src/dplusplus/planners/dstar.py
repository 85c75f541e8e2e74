"""D*: A. Stentz, "Optimal and Efficient Path Planning for Partially-Known
Environments" (ICRA 1994), and its focussed variant, A. Stentz, "The Focussed
D* Algorithm for Real-Time Replanning" (IJCAI 1995).

Every state ``X`` (a cell) has a tag ``t(X)`` (NEW, OPEN or CLOSED), a path
cost ``h(X)`` to the goal, a backpointer ``b(X)`` (the next state towards the
goal) and a key ``k(X)``: the least ``h(X)`` since ``X`` was last put on OPEN.
An OPEN state with ``k(X) = h(X)`` is a LOWER state, one with ``k(X) < h(X)``
a RAISE state, whose cost rose.  PROCESS-STATE takes the least state off OPEN:
a RAISE state first tries to lower its cost through a neighbour that is
already optimal, then passes its cost on to the states whose backpointers run
through it; a LOWER state passes its cost on and redirects neighbours that it
offers a cheaper path.  When an arc's cost changes, MODIFY-COST puts the arc's
head back on OPEN, and PROCESS-STATE runs until the robot's own cost is known
to be optimal; the robot then follows the backpointers.

Stentz writes ``c(X, Y)`` for the cost of the arc from ``Y`` to ``X``; the code
and comments here write the direction out: ``cost(Y -> X)``.

Focussed D* (``focused=True``) orders OPEN by ``f(X) = k(X) + g(X, R)``, with
the focussing heuristic ``g(X, R)`` the octile (Manhattan) distance from the
robot's state ``R``, so a replan expands towards the robot rather than in
circles around the changed cells.  To avoid re-keying OPEN whenever the robot
moves, a state is stored under the *biased* value ``f_B(X) = f(X) + d_curr``
where ``d_curr`` grows by ``g(R, R_curr) + epsilon`` each time the robot ``R``
has moved away from ``R_curr``, the robot state of the last replan; a stored
``f_B`` is thus a lower bound of the up-to-date one, and MIN-STATE re-keys a
state queued for an older robot state ``r(X)`` when it reaches the top.  Ties
in ``f_B`` go to the smaller ``k``.  The paper tags a queued state with the
robot state it was queued for, ``r(X)``; since ``d_curr`` grows strictly each
time ``R_curr`` changes, the tag here is that ``d_curr`` instead, which also
tells apart two visits of the robot to the same cell (with the robot's cell as
the tag, a state queued at an earlier visit, under a smaller ``d_curr``, would
pass for up to date and be processed out of order).  Basic D* is the focussed algorithm with
a zero focussing heuristic (``f_B = f = k``), so one implementation serves
both: with ``g = 0`` every comparison below reduces to the 1994 paper's
(``LESSEQ(COST(Y), val)`` is ``h(Y) <= k_old``, ``LESS(val, COST(Y))`` is
``k_old < h(Y)``, and the loop runs while ``k_min < h(R)``).

The graph and the cell-to-edge bookkeeping are D* Lite's
(:func:`~dplusplus.planners.dstar_lite.edge_cost`,
:func:`~dplusplus.planners.dstar_lite.cell_cost_changes`): cells with the move
rules of :func:`~dplusplus.world.moves.can_step` and the freespace
assumption, on the planner's own copy ``belief`` of the knowledge, updated one
changed cell at a time.  Arcs that become impassable get an infinite cost;
the planner handles both increases and decreases (a cell blocked, then freed).
All map-sized arrays are allocated in :meth:`DStar.reset`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..world.grid import UNKNOWN
from ..world.moves import DX, DY, octile
from ._incremental import IncrementalPlanner
from .base import Cell, Decision
from .dstar_lite import cell_cost_changes, cost_changes_pending, edge_cost
from .kernel.queues import heap_insert, heap_remove, heap_update, key_less

if TYPE_CHECKING:
    from numpy.typing import NDArray

INF = math.inf

NEW = 0
OPEN = 1
CLOSED = 2

# The focussed D* paper's "small positive number": d_curr must grow strictly
# each time the robot moves, by more than the rounding of the f values.
EPSILON = 1e-6


@njit(cache=True)
def gval(x: int, r: int, w: int, focus: bool, diagonal: bool) -> float:
    """The focussing heuristic g(X, R): 0 for basic D*, else the octile distance."""
    if not focus:
        return 0.0
    return octile(x % w, x // w, r % w, r // w, diagonal)


@njit(cache=True)
def insert(
    x: int,
    h_new: float,
    t: NDArray[np.uint8],
    h: NDArray[np.float64],
    k: NDArray[np.float64],
    r: NDArray[np.float64],
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    size: NDArray[np.int64],
    w: int,
    r_curr: int,
    d_curr: float,
    focus: bool,
    diagonal: bool,
) -> None:
    """INSERT(X, h_new): put X on OPEN (or re-key it) with path cost ``h_new``."""
    if t[x] == NEW:
        k[x] = h_new
    elif t[x] == OPEN:
        k[x] = min(k[x], h_new)
    else:
        k[x] = min(h[x], h_new)
    h[x] = h_new
    r[x] = d_curr
    f_b = k[x] + gval(x, r_curr, w, focus, diagonal) + d_curr
    if t[x] == OPEN:
        heap_update(keys, nodes, pos, size, x, f_b, k[x])
    else:
        heap_insert(keys, nodes, pos, size, x, f_b, k[x])
    t[x] = OPEN


@njit(cache=True)
def min_state(
    k: NDArray[np.float64],
    r: NDArray[np.float64],
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    size: NDArray[np.int64],
    w: int,
    r_curr: int,
    d_curr: float,
    focus: bool,
    diagonal: bool,
) -> int:
    """MIN-STATE(): the OPEN state of least ``[f; k]`` for the robot at ``r_curr``, or -1.

    A state queued for an older robot state has a biased value that is only a
    lower bound: re-key it (same ``h`` and ``k``) and look again.
    """
    while size[0] > 0:
        x = nodes[0]
        if r[x] == d_curr:
            return int(x)
        r[x] = d_curr
        heap_update(keys, nodes, pos, size, x, k[x] + gval(x, r_curr, w, focus, diagonal) + d_curr, k[x])
    return -1


@njit(cache=True)
def process_state(
    x: int,
    belief: NDArray[np.uint8],
    t: NDArray[np.uint8],
    h: NDArray[np.float64],
    k: NDArray[np.float64],
    b: NDArray[np.int32],
    r: NDArray[np.float64],
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    size: NDArray[np.int64],
    r_curr: int,
    d_curr: float,
    focus: bool,
    diagonal: bool,
) -> None:
    """PROCESS-STATE() for ``x = MIN-STATE()`` (the caller has just found it)."""
    hgt, w = belief.shape
    n_dirs = 8 if diagonal else 4
    k_val = k[x]
    val_f = k_val + gval(x, r_curr, w, focus, diagonal)  # val = <f(X), k(X)>
    heap_remove(keys, nodes, pos, size, x)  # DELETE(X)
    t[x] = CLOSED
    xx = x % w
    xy = x // w

    if k_val < h[x]:
        # RAISE state: can a neighbour whose cost is already optimal lower h(X)?
        for d in range(n_dirs):
            yx = xx + DX[d]
            yy = xy + DY[d]
            if yx < 0 or yy < 0 or yx >= w or yy >= hgt:
                continue
            y = yy * w + yx
            if t[y] == NEW:
                continue
            c_xy = edge_cost(belief, xx, xy, DX[d], DY[d])  # cost(X -> Y)
            cost_f = h[y] + gval(y, r_curr, w, focus, diagonal)  # COST(Y) = <cost_f, h(Y)>
            # LESSEQ(COST(Y), val), i.e. not LESS(val, COST(Y)): h(Y) is optimal already.
            if not key_less(val_f, k_val, cost_f, h[y]) and h[x] > h[y] + c_xy:
                b[x] = y
                h[x] = h[y] + c_xy

    for d in range(n_dirs):
        yx = xx + DX[d]
        yy = xy + DY[d]
        if yx < 0 or yy < 0 or yx >= w or yy >= hgt:
            continue
        y = yy * w + yx
        h_via_x = h[x] + edge_cost(belief, yx, yy, -DX[d], -DY[d])  # h(X) + cost(Y -> X)
        if t[y] == NEW and h_via_x == INF:
            continue  # an infinite cost tells a NEW state nothing
        if k_val == h[x]:
            # LOWER state: give Y the path through X if it is Y's path or a cheaper one.
            if t[y] == NEW or (b[y] == x and h[y] != h_via_x) or (b[y] != x and h[y] > h_via_x):
                b[y] = x
                insert(y, h_via_x, t, h, k, r, keys, nodes, pos, size, w, r_curr, d_curr, focus, diagonal)
        elif t[y] == NEW or (b[y] == x and h[y] != h_via_x):
            # RAISE state: the states pointing through X inherit its raised cost.
            b[y] = x
            insert(y, h_via_x, t, h, k, r, keys, nodes, pos, size, w, r_curr, d_curr, focus, diagonal)
        elif b[y] != x and h[y] > h_via_x:
            # X could lower Y, but its own cost is not optimal yet: process X again as LOWER.
            insert(x, h[x], t, h, k, r, keys, nodes, pos, size, w, r_curr, d_curr, focus, diagonal)
        elif b[y] != x and t[y] == CLOSED:
            c_xy = edge_cost(belief, xx, xy, DX[d], DY[d])
            cost_f = h[y] + gval(y, r_curr, w, focus, diagonal)
            if h[x] > h[y] + c_xy and key_less(val_f, k_val, cost_f, h[y]):
                # Y could lower X but is suboptimal itself (LESS(val, COST(Y))): reopen Y.
                insert(y, h[y], t, h, k, r, keys, nodes, pos, size, w, r_curr, d_curr, focus, diagonal)


@njit(cache=True)
def dstar_cycle(
    knowledge: NDArray[np.uint8],
    changed: NDArray[np.int64],
    scan_all: bool,
    replan: bool,
    belief: NDArray[np.uint8],
    t: NDArray[np.uint8],
    h: NDArray[np.float64],
    k: NDArray[np.float64],
    b: NDArray[np.int32],
    r: NDArray[np.float64],
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    size: NDArray[np.int64],
    enodes: NDArray[np.int64],
    ecost: NDArray[np.float64],
    robot: int,
    r_curr: int,
    d_curr: float,
    focus: bool,
    diagonal: bool,
) -> tuple[int, float, int, int, float]:
    """One pass of MOVE-ROBOT's loop for the robot at state ``robot``.

    Applies the cost changes (MODIFY-COST), then calls PROCESS-STATE until the
    least value on OPEN is no less than ``COST(R)``.  ``replan`` forces that
    loop (first cycle, or the robot is not where its last move took it).

    Returns ``(move, h(R), processed, r_curr, d_curr)``; ``move`` is ``b(R)``,
    or -1 when the goal is unreachable.
    """
    hgt, w = belief.shape
    processed = 0
    if replan or cost_changes_pending(knowledge, changed, scan_all, belief):
        if focus and r_curr != robot:
            d_curr += gval(robot, r_curr, w, focus, diagonal) + EPSILON
            r_curr = robot
        # MODIFY-COST for every arc whose cost changed: its head goes back on OPEN.
        m = hgt * w if scan_all else changed.shape[0]
        for i in range(m):
            if scan_all:
                cx = i % w
                cy = i // w
            else:
                cx = changed[i, 0]
                cy = changed[i, 1]
            ne = cell_cost_changes(belief, knowledge[cy, cx], cx, cy, diagonal, enodes, ecost)
            for e in range(ne):
                head = enodes[e, 1]
                if t[head] == CLOSED:
                    insert(
                        head, h[head], t, h, k, r, keys, nodes, pos, size, w, r_curr, d_curr, focus, diagonal
                    )
        # PROCESS-STATE while LESS(val, COST(R)), or until the robot's state is reached.
        while True:
            x = min_state(k, r, keys, nodes, pos, size, w, r_curr, d_curr, focus, diagonal)
            if x < 0:
                break
            if t[robot] != NEW:
                cost_f = h[robot] + gval(robot, r_curr, w, focus, diagonal)
                if not key_less(k[x] + gval(x, r_curr, w, focus, diagonal), k[x], cost_f, h[robot]):
                    break
            process_state(x, belief, t, h, k, b, r, keys, nodes, pos, size, r_curr, d_curr, focus, diagonal)
            processed += 1
    elif scan_all:
        belief[:, :] = knowledge  # FREE <-> UNKNOWN only: no cost changed
    else:
        for i in range(changed.shape[0]):
            belief[changed[i, 1], changed[i, 0]] = knowledge[changed[i, 1], changed[i, 0]]
    if t[robot] == NEW or h[robot] == INF:
        return -1, INF, processed, r_curr, d_curr
    return b[robot], h[robot], processed, r_curr, d_curr


class DStar(IncrementalPlanner):
    """Stentz's D* with the freespace assumption; optionally Focussed D*.

    Parameters
    ----------
    connectivity : {8, 4}
        8: orthogonal and diagonal moves (no corner cutting); 4: orthogonal only.
    focused : bool
        Focussed D* (1995): OPEN ordered by biased ``f = k + g(X, R)`` values
        (``g`` the octile or Manhattan distance to the robot).  Default: the
        1994 algorithm, OPEN ordered by ``k``.

    Attributes
    ----------
    t, h, k, b : numpy.ndarray
        Per-state tag, path cost, key and backpointer (flat, node ``y * width + x``).
    open_list : IndexedHeap
        The OPEN list.
    belief : numpy.ndarray
        The knowledge map the arc costs are taken from.
    """

    name = "dstar"

    def __init__(self, *, connectivity: int = 8, focused: bool = False):
        super().__init__(connectivity=connectivity)
        self.focused = bool(focused)
        if self.focused:
            self.name = "dstar-focused"

    def _allocate(self, width: int, height: int) -> bool:
        """Map-sized arrays, made once per map size and refilled by :meth:`reset`."""
        if not super()._allocate(width, height):
            return False
        n = width * height
        self.t = np.empty(n, dtype=np.uint8)
        self.h = np.empty(n, dtype=np.float64)
        self.k = np.empty(n, dtype=np.float64)
        self.b = np.empty(n, dtype=np.int32)
        self.r = np.empty(n, dtype=np.float64)  # r(X), as the d_curr X was queued under
        return True

    def reset(self, width: int, height: int, start: Cell, goal: Cell) -> None:
        """MOVE-ROBOT's start: every state NEW, then INSERT(G, 0)."""
        self._allocate(width, height)
        self.goal = (int(goal[0]), int(goal[1]))
        self.t.fill(NEW)
        self.h.fill(INF)
        self.k.fill(INF)
        self.b.fill(-1)
        self.belief.fill(UNKNOWN)
        self.open_list.clear()
        self.d_curr = 0.0
        self.r_curr = int(start[1]) * width + int(start[0])
        s_goal = self.goal[1] * width + self.goal[0]
        insert(
            s_goal,
            0.0,
            self.t,
            self.h,
            self.k,
            self.r,
            *self.open_list.arrays,
            width,
            self.r_curr,
            self.d_curr,
            self.focused,
            self.connectivity == 8,
        )
        self._expected = -1  # where the last move takes the robot; -1: replan

    def decide(self, knowledge: np.ndarray, robot: Cell, changed: np.ndarray | None = None) -> Decision:
        """One cycle: MODIFY-COST for the changed cells, PROCESS-STATE, follow b(R).

        Parameters
        ----------
        knowledge : numpy.ndarray
            The robot's ``(height, width)`` ``uint8`` map (read only).
        robot : (x, y)
            The robot's cell, ``R``.
        changed : numpy.ndarray, optional
            ``(k, 2)`` cells (x, y) whose knowledge changed since the last
            call; ``None`` compares the whole map with the planner's belief.

        Returns
        -------
        Decision
            The move to ``b(R)`` with ``plan_cost = h(R)`` and ``closed`` the
            states processed; ``Status.UNREACHABLE`` when ``h(R)`` is
            infinite; ``Status.WAIT`` (no move) when the robot is at the goal.
        """
        begun = self._begin(knowledge, robot, changed)
        if begun is None:
            return self._at_goal(self.goal)
        state, scan_all, cells = begun
        move, cost, processed, self.r_curr, self.d_curr = dstar_cycle(
            knowledge,
            cells,
            scan_all,
            state != self._expected,
            self.belief,
            self.t,
            self.h,
            self.k,
            self.b,
            self.r,
            *self.open_list.arrays,
            self._enodes,
            self._ecost,
            state,
            self.r_curr,
            self.d_curr,
            self.focused,
            self.connectivity == 8,
        )
        return self._finish(move, cost, processed)
