"""D* Lite: S. Koenig and M. Likhachev, "D* Lite", AAAI 2002 (Fig. 4, the optimised version).

The search runs backwards, from the goal ``s_goal`` towards the robot
``s_start``.  ``g(s)`` estimates the cost of a shortest path from ``s`` to the
goal; ``rhs(s)`` is its one-step lookahead, ``min over s' in Succ(s) of
c(s, s') + g(s')`` (0 at the goal).  A vertex with ``g(s) != rhs(s)`` is locally
inconsistent and waits in the priority queue ``U`` under the key
``CalculateKey(s) = [min(g, rhs) + h(s_start, s) + k_m; min(g, rhs)]``.
ComputeShortestPath expands the vertex of least key until ``s_start`` is
consistent and no queued key is below its own; the robot then moves to the
successor ``s'`` minimising ``c(s_start, s') + g(s')``.

When the robot has moved from ``s_last`` to ``s_start``, the keys already in
``U`` overestimate by at most ``h(s_last, s_start)``: rather than re-key the
whole queue, D* Lite adds that amount to ``k_m`` for every key computed from now
on, and a popped vertex whose stored key is out of date is re-queued
(``k_old < k_new``) instead of expanded.  As in the paper's Main(), ``k_m`` and
``s_last`` are updated, and ComputeShortestPath runs, only in a cycle in which
some edge cost changed: while nothing changes and the robot takes the moves it
is given, the current plan stays optimal.  A robot found anywhere else than
where its last move took it (or the first cycle) triggers the same update.

The graph
---------
Vertices are the cells of the map (node ``y * width + x``); the move rules are
those of :func:`dplusplus.world.moves.can_step`, on the planner's *belief*
with the freespace assumption (UNKNOWN cells are free): ``c(u, v)`` is 1 for an
orthogonal and sqrt(2) for a diagonal step that ``can_step`` allows, and
infinite otherwise.  As in the kernel's A*, the cost of leaving ``u`` does not
depend on the state of ``u`` itself, so the graph is directed and ``Pred`` and
``Succ`` differ.

Edge-cost changes
-----------------
The planner keeps ``belief``, its own copy of the knowledge map, for which
the current ``g`` and ``rhs`` values hold.  Each cycle it applies the changed
cells to it one at a time.  A cell's state enters the cost of every edge into
the cell and, through the no-corner-cutting rule, of the diagonal edges
between its orthogonal neighbours: :func:`cell_cost_changes` lists those whose
cost changed, with ``c_old`` and ``c_new``, and each one updates ``rhs`` of its
source exactly as Fig. 4's main loop does (both increases and decreases, so a
cell that is blocked and later freed again is handled).

All map-sized arrays (``g``, ``rhs``, ``belief`` and the indexed heap ``U``)
are allocated in :meth:`DStarLite.reset`; a cycle allocates none.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..world.grid import UNKNOWN
from ..world.moves import DX, DY, SQRT2, can_step, octile, passable
from ._incremental import IncrementalPlanner
from .base import Cell, Decision
from .kernel.queues import IndexedHeap, heap_insert, heap_remove, heap_update, key_less

if TYPE_CHECKING:
    from numpy.typing import NDArray

INF = math.inf


# --------------------------------------------------------------------------
# The grid graph (shared with D*, dstar.py)
# --------------------------------------------------------------------------
@njit(cache=True)
def edge_cost(belief: NDArray[np.uint8], ux: int, uy: int, dx: int, dy: int) -> float:
    """``c(u, v)`` for the move ``u = (ux, uy) -> v = (ux + dx, uy + dy)``.

    1 or sqrt(2) when :func:`~dplusplus.world.moves.can_step` allows it on
    ``belief`` with unknown cells free, infinite otherwise (also when ``u`` is
    off the map).
    """
    h, w = belief.shape
    if ux < 0 or uy < 0 or ux >= w or uy >= h:
        return INF
    if not can_step(belief, ux, uy, dx, dy, True):
        return INF
    return 1.0 if dx == 0 or dy == 0 else SQRT2


@njit(cache=True)
def affected_edge(cx: int, cy: int, e: int) -> tuple[int, int, int, int]:
    """Edge number ``e`` of those whose cost depends on cell ``(cx, cy)``.

    Edges 0-7 are the moves into the cell from its neighbours (0-3 the
    orthogonal ones, all that 4-connected moves have); edges 8-15 are the
    diagonal moves between two orthogonal neighbours, which cut the cell's
    corner.  Returns ``(ux, uy, dx, dy)``: the move ``u -> u + (dx, dy)``.
    """
    if e < 8:
        return cx - DX[e], cy - DY[e], DX[e], DY[e]
    j = 4 + ((e - 8) >> 1)  # the diagonal (dx, dy) of the corner square
    dx = DX[j]
    dy = DY[j]
    if (e & 1) == 0:
        return cx + dx, cy, -dx, dy  # (cx+dx, cy) -> (cx, cy+dy)
    return cx, cy + dy, dx, -dy  # (cx, cy+dy) -> (cx+dx, cy)


@njit(cache=True)
def cell_cost_changes(
    belief: NDArray[np.uint8],
    new_state: int,
    cx: int,
    cy: int,
    diagonal: bool,
    enodes: NDArray[np.int64],
    ecost: NDArray[np.float64],
) -> int:
    """Set ``belief[cy, cx] = new_state`` and list the edge costs that changed.

    Row ``i < m`` of ``enodes`` gets the edge ``(u, v)`` (node ids) and row ``i``
    of ``ecost`` its ``(c_old, c_new)``; both buffers hold 16 rows.  Returns
    ``m``.  A change between FREE and UNKNOWN changes no cost (freespace
    assumption), so only cells that become or stop being BLOCKED count.
    """
    h, w = belief.shape
    old_state = belief[cy, cx]
    was_passable = passable(belief, cx, cy, True)
    belief[cy, cx] = new_state
    if passable(belief, cx, cy, True) == was_passable:
        return 0
    m = 0
    for e in range(16 if diagonal else 4):
        ux, uy, dx, dy = affected_edge(cx, cy, e)
        if ux < 0 or uy < 0 or ux >= w or uy >= h:
            continue
        c_new = edge_cost(belief, ux, uy, dx, dy)
        belief[cy, cx] = old_state
        c_old = edge_cost(belief, ux, uy, dx, dy)
        belief[cy, cx] = new_state
        if c_old != c_new:
            enodes[m, 0] = uy * w + ux
            enodes[m, 1] = (uy + dy) * w + ux + dx
            ecost[m, 0] = c_old
            ecost[m, 1] = c_new
            m += 1
    return m


@njit(cache=True)
def cost_changes_pending(
    knowledge: NDArray[np.uint8], changed: NDArray[np.int64], scan_all: bool, belief: NDArray[np.uint8]
) -> bool:
    """Whether some cell's passability differs between ``knowledge`` and ``belief``.

    Only the ``changed`` cells are compared, or every cell when ``scan_all``.
    """
    h, w = belief.shape
    m = h * w if scan_all else changed.shape[0]
    for i in range(m):
        if scan_all:
            x = i % w
            y = i // w
        else:
            x = changed[i, 0]
            y = changed[i, 1]
        if passable(knowledge, x, y, True) != passable(belief, x, y, True):
            return True
    return False


# --------------------------------------------------------------------------
# D* Lite, Fig. 4
# --------------------------------------------------------------------------
@njit(cache=True)
def calculate_key(
    g: NDArray[np.float64],
    rhs: NDArray[np.float64],
    s: int,
    w: int,
    start: int,
    k_m: float,
    diagonal: bool,
) -> tuple[float, float]:
    """CalculateKey(s) = [min(g(s), rhs(s)) + h(s_start, s) + k_m; min(g(s), rhs(s))]."""
    m = min(g[s], rhs[s])
    if m == INF:
        return INF, INF
    return m + octile(start % w, start // w, s % w, s // w, diagonal) + k_m, m


@njit(cache=True)
def update_vertex(
    u: int,
    g: NDArray[np.float64],
    rhs: NDArray[np.float64],
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    size: NDArray[np.int64],
    w: int,
    start: int,
    k_m: float,
    diagonal: bool,
) -> None:
    """UpdateVertex(u): queue u iff it is locally inconsistent, under its current key."""
    if g[u] != rhs[u]:
        k1, k2 = calculate_key(g, rhs, u, w, start, k_m, diagonal)
        if pos[u] >= 0:
            heap_update(keys, nodes, pos, size, u, k1, k2)
        else:
            heap_insert(keys, nodes, pos, size, u, k1, k2)
    elif pos[u] >= 0:
        heap_remove(keys, nodes, pos, size, u)


@njit(cache=True)
def min_successor(
    belief: NDArray[np.uint8], g: NDArray[np.float64], u: int, diagonal: bool
) -> tuple[float, int]:
    """``min over s' in Succ(u) of c(u, s') + g(s')`` and the minimising ``s'`` (-1: none)."""
    w = belief.shape[1]
    ux = u % w
    uy = u // w
    best = INF
    arg = -1
    for k in range(8 if diagonal else 4):
        c = edge_cost(belief, ux, uy, DX[k], DY[k])
        if c == INF:
            continue
        v = u + DY[k] * w + DX[k]
        val = c + g[v]
        if val < best:
            best = val
            arg = v
    return best, arg


@njit(cache=True)
def compute_shortest_path(
    belief: NDArray[np.uint8],
    g: NDArray[np.float64],
    rhs: NDArray[np.float64],
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    size: NDArray[np.int64],
    start: int,
    goal: int,
    k_m: float,
    diagonal: bool,
) -> int:
    """ComputeShortestPath(); returns the number of vertices expanded."""
    w = belief.shape[1]
    n_dirs = 8 if diagonal else 4
    expanded = 0
    while size[0] > 0:  # U.TopKey() of an empty queue is [inf; inf]
        u = nodes[0]
        k_old1 = keys[0, 0]
        k_old2 = keys[0, 1]
        ks1, ks2 = calculate_key(g, rhs, start, w, start, k_m, diagonal)
        if not (key_less(k_old1, k_old2, ks1, ks2) or rhs[start] > g[start]):
            break
        k_new1, k_new2 = calculate_key(g, rhs, u, w, start, k_m, diagonal)
        if key_less(k_old1, k_old2, k_new1, k_new2):
            # Queued before the robot moved: its key was a lower bound only.
            heap_update(keys, nodes, pos, size, u, k_new1, k_new2)
            continue
        expanded += 1
        ux = u % w
        uy = u // w
        if g[u] > rhs[u]:
            # Overconsistent: g(u) becomes final; the predecessors may improve.
            g[u] = rhs[u]
            heap_remove(keys, nodes, pos, size, u)
            for k in range(n_dirs):
                sx = ux - DX[k]
                sy = uy - DY[k]
                c = edge_cost(belief, sx, sy, DX[k], DY[k])
                if c == INF:
                    continue  # s is no predecessor of u
                s = sy * w + sx
                if s != goal:
                    rhs[s] = min(rhs[s], c + g[u])
                update_vertex(s, g, rhs, keys, nodes, pos, size, w, start, k_m, diagonal)
        else:
            # Underconsistent: forget g(u); predecessors that relied on it look again.
            g_old = g[u]
            g[u] = INF
            for k in range(n_dirs):
                sx = ux - DX[k]
                sy = uy - DY[k]
                c = edge_cost(belief, sx, sy, DX[k], DY[k])
                if c == INF:
                    continue
                s = sy * w + sx
                if rhs[s] == c + g_old and s != goal:
                    rhs[s] = min_successor(belief, g, s, diagonal)[0]
                update_vertex(s, g, rhs, keys, nodes, pos, size, w, start, k_m, diagonal)
            # u itself (Pred(u) u {u}): rhs(u) does not depend on g(u), but u may now be queued.
            update_vertex(u, g, rhs, keys, nodes, pos, size, w, start, k_m, diagonal)
    return expanded


@njit(cache=True)
def update_edge_costs(
    knowledge: NDArray[np.uint8],
    changed: NDArray[np.int64],
    scan_all: bool,
    belief: NDArray[np.uint8],
    g: NDArray[np.float64],
    rhs: NDArray[np.float64],
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    size: NDArray[np.int64],
    enodes: NDArray[np.int64],
    ecost: NDArray[np.float64],
    start: int,
    goal: int,
    k_m: float,
    diagonal: bool,
) -> int:
    """Fig. 4's main loop body for every edge whose cost changed; returns how many did."""
    h, w = belief.shape
    m = h * w if scan_all else changed.shape[0]
    n_changed = 0
    for i in range(m):
        if scan_all:
            x = i % w
            y = i // w
        else:
            x = changed[i, 0]
            y = changed[i, 1]
        ne = cell_cost_changes(belief, knowledge[y, x], x, y, diagonal, enodes, ecost)
        n_changed += ne
        for e in range(ne):
            u = enodes[e, 0]
            v = enodes[e, 1]
            c_old = ecost[e, 0]
            c_new = ecost[e, 1]
            if c_old > c_new:
                if u != goal:
                    rhs[u] = min(rhs[u], c_new + g[v])
            elif rhs[u] == c_old + g[v] and u != goal:
                rhs[u] = min_successor(belief, g, u, diagonal)[0]
            update_vertex(u, g, rhs, keys, nodes, pos, size, w, start, k_m, diagonal)
    return n_changed


@njit(cache=True)
def dstar_lite_cycle(
    knowledge: NDArray[np.uint8],
    changed: NDArray[np.int64],
    scan_all: bool,
    replan: bool,
    belief: NDArray[np.uint8],
    g: NDArray[np.float64],
    rhs: NDArray[np.float64],
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    size: NDArray[np.int64],
    enodes: NDArray[np.int64],
    ecost: NDArray[np.float64],
    start: int,
    goal: int,
    s_last: int,
    k_m: float,
    diagonal: bool,
) -> tuple[int, float, int, int, float]:
    """One cycle of Fig. 4's Main() for the robot at ``start``.

    ``replan`` forces the update of ``k_m`` and a ComputeShortestPath even
    when no edge cost changed (first cycle, or the robot is not where the last
    move would have taken it).  Returns ``(move, plan_cost, expanded, s_last,
    k_m)``: ``move`` is the successor minimising ``c(s_start, s') + g(s')``
    (-1 when ``g(s_start)`` is infinite) and ``plan_cost`` is ``rhs(s_start)``.
    """
    w = belief.shape[1]
    expanded = 0
    if replan or cost_changes_pending(knowledge, changed, scan_all, belief):
        # The keys in U were computed for s_last: k_m = k_m + h(s_last, s_start).
        k_m += octile(s_last % w, s_last // w, start % w, start // w, diagonal)
        s_last = start
        update_edge_costs(
            knowledge,
            changed,
            scan_all,
            belief,
            g,
            rhs,
            keys,
            nodes,
            pos,
            size,
            enodes,
            ecost,
            start,
            goal,
            k_m,
            diagonal,
        )
        expanded = compute_shortest_path(belief, g, rhs, keys, nodes, pos, size, start, goal, k_m, diagonal)
    elif scan_all:
        # Changes between FREE and UNKNOWN cost nothing but keep belief a copy of knowledge.
        belief[:, :] = knowledge
    else:
        for i in range(changed.shape[0]):
            belief[changed[i, 1], changed[i, 0]] = knowledge[changed[i, 1], changed[i, 0]]
    best, move = min_successor(belief, g, start, diagonal)
    if best == INF:
        move = -1
    return move, rhs[start], expanded, s_last, k_m


class DStarLite(IncrementalPlanner):
    """D* Lite (optimised, Fig. 4) with the freespace assumption.

    Parameters
    ----------
    connectivity : {8, 4}
        8: orthogonal and diagonal moves (no corner cutting), octile
        heuristic; 4: orthogonal moves only, Manhattan heuristic.

    Attributes
    ----------
    g, rhs : numpy.ndarray
        Per-cell goal distances and lookaheads (flat, node ``y * width + x``).
    U : IndexedHeap
        The priority queue.
    belief : numpy.ndarray
        The knowledge map the current ``g`` and ``rhs`` are for.
    k_m : float
        The key modifier.
    """

    name = "dstar-lite"

    def _allocate(self, width: int, height: int) -> bool:
        """Map-sized arrays, made once per map size and refilled by :meth:`reset`."""
        if not super()._allocate(width, height):
            return False
        n = width * height
        self.g = np.empty(n, dtype=np.float64)
        self.rhs = np.empty(n, dtype=np.float64)
        return True

    @property
    def U(self) -> IndexedHeap:  # noqa: N802 - the paper's name
        """The priority queue U of the paper (the shared OPEN list)."""
        return self.open_list

    def reset(self, width: int, height: int, start: Cell, goal: Cell) -> None:
        """Initialize(): every g and rhs infinite, rhs(s_goal) = 0, U = {s_goal}."""
        self._allocate(width, height)
        self.goal = (int(goal[0]), int(goal[1]))
        self.g.fill(INF)
        self.rhs.fill(INF)
        self.belief.fill(UNKNOWN)
        self.U.clear()
        s_goal = self.goal[1] * width + self.goal[0]
        s_start = int(start[1]) * width + int(start[0])
        self.rhs[s_goal] = 0.0
        diagonal = self.connectivity == 8
        heap_insert(*self.U.arrays, s_goal, octile(start[0], start[1], goal[0], goal[1], diagonal), 0.0)
        self.k_m = 0.0
        self.s_last = s_start
        self._expected = -1  # where the last move takes the robot; -1: replan

    def decide(self, knowledge: np.ndarray, robot: Cell, changed: np.ndarray | None = None) -> Decision:
        """One cycle: apply the changed edge costs, ComputeShortestPath, move.

        Parameters
        ----------
        knowledge : numpy.ndarray
            The robot's ``(height, width)`` ``uint8`` map (read only).
        robot : (x, y)
            The robot's cell, ``s_start``.
        changed : numpy.ndarray, optional
            ``(k, 2)`` cells (x, y) whose knowledge changed since the last
            call; ``None`` compares the whole map with the planner's belief.

        Returns
        -------
        Decision
            The successor minimising ``c(s_start, s') + g(s')`` with
            ``plan_cost = rhs(s_start)`` and ``closed`` the vertices expanded,
            ``Status.UNREACHABLE`` when ``rhs(s_start)`` is infinite, and
            ``Status.WAIT`` (no move) when the robot is at the goal.
        """
        begun = self._begin(knowledge, robot, changed)
        if begun is None:
            return self._at_goal(self.goal)
        start, scan_all, cells = begun
        width = self._width
        move, cost, expanded, self.s_last, self.k_m = dstar_lite_cycle(
            knowledge,
            cells,
            scan_all,
            start != self._expected,
            self.belief,
            self.g,
            self.rhs,
            *self.U.arrays,
            self._enodes,
            self._ecost,
            start,
            self.goal[1] * width + self.goal[0],
            self.s_last,
            self.k_m,
            self.connectivity == 8,
        )
        return self._finish(move, cost, expanded)
