"""Real-time heuristic search: LRTA*, LSS-LRTA* and RTAA* on the robot's knowledge.

Real-time heuristic search bounds the work done before every move and makes
up for its short-sightedness by *learning*: it keeps a heuristic value h(s)
for every cell, initialised to the octile distance to the goal (Manhattan for
4-connected moves), raises h where the local search shows it is too low, and
so escapes the heuristic depressions (dead ends, U-shaped obstacles) that trap
a purely greedy agent.

* :class:`LRTAStar` - Learning Real-Time A* (R. E. Korf, "Real-time heuristic
  search", Artificial Intelligence 42, 1990): a value-update step on the
  current state from a depth-``k`` minimin lookahead, then a move to the best
  successor.
* :class:`LSSLRTAStar` - LSS-LRTA* (S. Koenig and X. Sun, "Comparing real-time
  and incremental heuristic search for real-time situated agents", JAAMAS 18,
  2009): an A* search from the robot for ``lookahead`` expansions, a
  Dijkstra-style update of the h-values of the *local search space* (the
  closed states), and a move towards the best OPEN state.
* :class:`RTAAStar` - Real-Time Adaptive A* (S. Koenig and M. Likhachev,
  "Real-time adaptive A*", AAMAS 2006): the same A* search, then the cheaper
  update h(s) := g(s_bar) + h(s_bar) - g(s) of every closed state.

All three search the robot's knowledge with the freespace assumption (UNKNOWN
cells are traversable) under the move rules
(:func:`~dplusplus.world.moves.can_step`: no corner cutting); their decisions
are ``Status.MOVE`` or ``Status.UNREACHABLE``.  In a static world the
knowledge only ever gains obstacles, i.e. action costs only increase, so
h-values that were admissible (and consistent) for the knowledge stay so, and
they are admissible for the true map as well.  Every update
below takes ``max(old, new)``: the papers prove the new value is never lower
for a consistent h, and the ``max`` keeps that exact under floating-point
rounding (two sums of 1 and sqrt(2) in a different order can differ by an
ulp), so h never decreases.

Why not :func:`~dplusplus.planners.kernel.grid_search`: the A* of LSS-LRTA*
and RTAA* must (a) order OPEN by the *learned* h, not the kernel's octile
distance, (b) stop after ``lookahead`` expansions or when the goal is about to
be expanded, leaving OPEN intact so the best OPEN state can be read, and
(c) touch only what it expands, not build a padded window of the map first.
:func:`lookahead_astar` is that search; it reuses the kernel's move rule,
generation stamps and :class:`Workspace`.  Its OPEN list is the kernel's
heap with a tie array (:mod:`.kernel.queues`), ordered by (f, -g), so that
equal f goes to the larger g as in A* with the usual tie-break: f alone
leaves LSS-LRTA* and RTAA* more moves (docs/performance.md).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import InputError, check_int
from ..world.moves import DX, DY, SQRT2, can_step, octile
from .base import Cell, Decision, PlannerBase, Status
from .codes import MOVE, UNREACHABLE
from .follow import PathFollower
from .kernel import Workspace, heap_open_nodes, heap_pop, heap_push, next_gen, trace_path

if TYPE_CHECKING:
    from numpy.typing import NDArray

INF = math.inf


def _check(lookahead: int, connectivity: int) -> None:
    check_int(lookahead, "lookahead", 1)
    if connectivity not in (4, 8):
        raise InputError(f"connectivity must be 4 or 8, got {connectivity!r}")


# --------------------------------------------------------------------------
# Shared pieces
# --------------------------------------------------------------------------
@njit(cache=True)
def init_heuristic(h: NDArray[np.float64], gx: int, gy: int, diagonal: bool) -> None:
    """Fill ``h[y, x]`` with the octile (8-conn) or Manhattan (4-conn) distance to the goal."""
    hh, w = h.shape
    for y in range(hh):
        for x in range(w):
            h[y, x] = octile(x, y, gx, gy, diagonal)


@njit(cache=True)
def _opposite(k: int) -> int:
    """The direction index that undoes move ``k`` of the kernel's DX/DY order."""
    if k < 4:
        return (k + 2) % 4
    return 4 + (k - 2) % 4


# --------------------------------------------------------------------------
# LRTA*: minimin lookahead and the value-update step
# --------------------------------------------------------------------------
@njit(cache=True)
def _minimin(
    knowledge: NDArray[np.uint8],
    h: NDArray[np.float64],
    x: int,
    y: int,
    g0: float,
    came: int,
    depth: int,
    gx: int,
    gy: int,
    diagonal: bool,
    alpha: float,
    sx: NDArray[np.int64],
    sy: NDArray[np.int64],
    sg: NDArray[np.float64],
    sf: NDArray[np.float64],
    sc: NDArray[np.int64],
    sk: NDArray[np.int64],
) -> tuple[float, int]:
    """Korf's minimin lookahead below successor (x, y), with alpha pruning.

    (x, y) lies at depth 1 (``g0`` = cost from the robot, reached by move
    ``came``); the frontier is every state at depth ``depth`` and the goal at
    any depth.  A lookahead path is valued by the largest f = g + h of its
    states (*pathmax*): for a consistent h that is Korf's g + h of the
    frontier state, but learning makes h inconsistent, and without pathmax
    the raised h of interior states would be ignored - the agent then
    oscillates forever between two cells whose learned values it never reads.
    A path whose value reaches ``alpha`` (the best frontier value found so
    far) is pruned; with pathmax, f never decreases along a path, so the
    pruning is exact.  Immediate reversals are not searched: the way back is
    never part of a shortest path.

    Returns ``(value, expanded)``: the least frontier value below ``alpha``
    (``inf`` if none) and the number of states expanded.  The value never
    exceeds the robot's true goal distance h* when h is admissible: every
    state n on a shortest path has g(n) + h(n) <= h*, so that path's value
    is <= h*.
    """
    n_dirs = 8 if diagonal else 4
    best = alpha
    top = 0
    sx[0] = x
    sy[0] = y
    sg[0] = g0
    sf[0] = g0 + h[y, x]
    sc[0] = came
    sk[0] = 0
    expanded = 1
    while top >= 0:
        k = sk[top]
        if k >= n_dirs:
            top -= 1
            continue
        sk[top] = k + 1
        if k == _opposite(sc[top]):
            continue
        ux = sx[top]
        uy = sy[top]
        if not can_step(knowledge, ux, uy, DX[k], DY[k], True):
            continue
        nx = ux + DX[k]
        ny = uy + DY[k]
        ng = sg[top] + (1.0 if k < 4 else SQRT2)
        f = max(sf[top], ng + h[ny, nx])  # pathmax
        if f >= best:
            continue  # alpha pruning
        if top + 2 == depth or (nx == gx and ny == gy):
            best = f  # a frontier state
            continue
        top += 1
        sx[top] = nx
        sy[top] = ny
        sg[top] = ng
        sf[top] = f
        sc[top] = k
        sk[top] = 0
        expanded += 1
    return (best if best < alpha else INF), expanded


@njit(cache=True)
def lrta_decide(
    knowledge: NDArray[np.uint8],
    h: NDArray[np.float64],
    rx: int,
    ry: int,
    gx: int,
    gy: int,
    diagonal: bool,
    depth: int,
    sx: NDArray[np.int64],
    sy: NDArray[np.int64],
    sg: NDArray[np.float64],
    sf: NDArray[np.float64],
    sc: NDArray[np.int64],
    sk: NDArray[np.int64],
    out: NDArray[np.int64],
) -> int:
    """One LRTA* trial step from the robot at (rx, ry).

    Looks at every legal successor s' on the knowledge, values it
    c(s, s') + h(s') (``depth`` 1) or by its minimin value (:func:`_minimin`,
    ``depth`` > 1), applies the value-update step h(s) := max(h(s), min value) and
    selects the successor of least value; ties go to the first successor in
    the kernel's DX/DY order (E, S, W, N, SE, SW, NW, NE).

    Writes ``out = [move_x, move_y, states_expanded]`` and returns ``MOVE``, or
    ``UNREACHABLE`` when the robot has no legal successor (or, for
    ``depth`` > 1, when no frontier state exists: the robot's component of the
    knowledge is smaller than the lookahead and holds no goal).
    """
    n_dirs = 8 if diagonal else 4
    best = INF
    best_k = -1
    any_move = False
    expanded = 1  # the robot's own state
    for k in range(n_dirs):
        if not can_step(knowledge, rx, ry, DX[k], DY[k], True):
            continue
        any_move = True
        nx = rx + DX[k]
        ny = ry + DY[k]
        c = 1.0 if k < 4 else SQRT2
        if depth == 1 or (nx == gx and ny == gy):
            v = c + h[ny, nx]
        elif c + h[ny, nx] >= best:
            continue  # alpha pruning of the successor itself
        else:
            v, n_exp = _minimin(
                knowledge, h, nx, ny, c, k, depth, gx, gy, diagonal, best, sx, sy, sg, sf, sc, sk
            )
            expanded += n_exp
        if v < best:
            best = v
            best_k = k
    out[2] = expanded
    if not any_move or best_k < 0:
        if any_move:
            h[ry, rx] = INF  # no frontier: the goal is provably out of reach
        return UNREACHABLE
    h[ry, rx] = max(h[ry, rx], best)
    out[0] = rx + DX[best_k]
    out[1] = ry + DY[best_k]
    return MOVE


# --------------------------------------------------------------------------
# LSS-LRTA* and RTAA*: bounded A*, then learning over the local search space
# --------------------------------------------------------------------------
@njit(cache=True)
def lookahead_astar(
    knowledge: NDArray[np.uint8],
    h: NDArray[np.float64],
    sx: int,
    sy: int,
    gx: int,
    gy: int,
    diagonal: bool,
    lookahead: int,
    g: NDArray[np.float64],
    parent: NDArray[np.int32],
    stamp: NDArray[np.int32],
    hk: NDArray[np.float64],
    ht: NDArray[np.float64],
    hn: NDArray[np.int32],
    closed: NDArray[np.int32],
    gen: int,
) -> tuple[int, int, int]:
    """A* from the robot on the knowledge, ordered by g + (learned) h.

    As in both papers, the search stops when the state it would expand next
    is the goal or when it has expanded ``lookahead`` states; that next state
    (s_bar) stays in OPEN.  Nodes are map indices ``y * width + x``; a node is
    open when ``stamp == gen`` and closed when ``stamp == -gen``; equal f goes
    to the larger g.

    Returns
    -------
    n_closed : int
        States expanded (the first ``n_closed`` entries of ``closed``).
    best : int
        s_bar, the OPEN state of least f, or -1 when OPEN ran empty (no path
        to the goal on the knowledge: the goal is unreachable).
    n_open : int
        Size of the heap (with stale entries) that holds OPEN.
    """
    w = knowledge.shape[1]
    n_dirs = 8 if diagonal else 4
    cap = hk.shape[0]
    hf = h.reshape(-1)
    s = sy * w + sx
    t = gy * w + gx
    stamp[s] = gen
    g[s] = 0.0
    parent[s] = -1
    n_open = heap_push(hk, hn, 0, hf[s], s, ht, 0.0)
    n_closed = 0
    while n_open > 0:
        u = hn[0]
        if stamp[u] != gen:  # a stale entry of a node closed already
            n_open = heap_pop(hk, hn, n_open, ht)
            continue
        if u == t or n_closed >= lookahead:
            return n_closed, u, n_open
        n_open = heap_pop(hk, hn, n_open, ht)
        stamp[u] = -gen
        closed[n_closed] = u
        n_closed += 1
        if n_open + 8 > cap:
            m = heap_open_nodes(hn, n_open, stamp, gen)
            n_open = 0
            for i in range(m):
                v = hn[i]
                n_open = heap_push(hk, hn, n_open, g[v] + hf[v], v, ht, -g[v])
        ux = u % w
        uy = u // w
        gu = g[u]
        for k in range(n_dirs):
            if not can_step(knowledge, ux, uy, DX[k], DY[k], True):
                continue
            v = u + DY[k] * w + DX[k]
            sv = stamp[v]
            if sv == -gen:
                continue  # h stays consistent, so a closed state is never reopened
            ng = gu + (1.0 if k < 4 else SQRT2)
            if sv != gen or ng < g[v]:
                stamp[v] = gen
                g[v] = ng
                parent[v] = u
                n_open = heap_push(hk, hn, n_open, ng + hf[v], v, ht, -ng)
    return n_closed, -1, 0


@njit(cache=True)
def lss_dijkstra_update(
    knowledge: NDArray[np.uint8],
    h: NDArray[np.float64],
    diagonal: bool,
    closed: NDArray[np.int32],
    n_closed: int,
    n_open: int,
    hsave: NDArray[np.float64],
    g: NDArray[np.float64],
    stamp: NDArray[np.int32],
    hk: NDArray[np.float64],
    hn: NDArray[np.int32],
    gen: int,
    dk: NDArray[np.float64],
    dn: NDArray[np.int32],
) -> None:
    """LSS-LRTA*'s Dijkstra() over the local search space (Koenig & Sun 2009).

    Every closed state gets h := inf; then, from the OPEN states of the A*
    (keyed now by h), a Dijkstra search backwards over the closed states sets
    h(s) := min over s' of c(s, s') + h(s'), i.e. each closed state's h
    becomes the cost of its cheapest path through the local search space to
    an OPEN state plus that state's h.  Moves are symmetric, so the
    predecessors of a state are its successors.  Finally
    h(s) := max(old h(s), new h(s)) (see the module docstring).

    ``dk``/``dn`` is this search's own heap: it holds the <= 8 *
    ``n_closed`` OPEN states plus at most one entry per (closed state,
    neighbour) improvement, so ``16 * lookahead + 16`` entries always suffice
    (the A*'s heap is bounded by the map, not the lookahead).
    """
    w = knowledge.shape[1]
    n_dirs = 8 if diagonal else 4
    hf = h.reshape(-1)
    # OPEN := the A*'s OPEN states, one entry each (compaction drops the
    # stale duplicates), keyed by h.
    m = heap_open_nodes(hn, n_open, stamp, gen)
    n = 0
    for i in range(m):
        v = hn[i]
        n = heap_push(dk, dn, n, hf[v], v)
    for i in range(n_closed):
        u = closed[i]
        hsave[i] = hf[u]
        hf[u] = INF
    left = n_closed
    while left > 0 and n > 0:
        u = dn[0]
        key = dk[0]
        n = heap_pop(dk, dn, n)
        if key != hf[u]:
            continue  # stale: h(u) was lowered after this entry was pushed
        if stamp[u] == -gen:  # u in CLOSED: delete it from CLOSED
            stamp[u] = 0
            left -= 1
        ux = u % w
        uy = u // w
        hu = hf[u]
        for k in range(n_dirs):
            if not can_step(knowledge, ux, uy, DX[k], DY[k], True):
                continue
            v = u + DY[k] * w + DX[k]
            if stamp[v] != -gen:
                continue  # only states still in CLOSED are updated
            nh = hu + (1.0 if k < 4 else SQRT2)
            if nh < hf[v]:
                hf[v] = nh
                n = heap_push(dk, dn, n, nh, v)
    for i in range(n_closed):
        u = closed[i]
        hf[u] = max(hf[u], hsave[i])


@njit(cache=True)
def rtaa_update(
    h: NDArray[np.float64], g: NDArray[np.float64], closed: NDArray[np.int32], n_closed: int, best: int
) -> None:
    """RTAA*'s update: h(s) := g(s_bar) + h(s_bar) - g(s) for every closed s."""
    hf = h.reshape(-1)
    f_bar = g[best] + hf[best]
    for i in range(n_closed):
        u = closed[i]
        nh = f_bar - g[u]
        hf[u] = max(hf[u], nh)


# --------------------------------------------------------------------------
# Planners
# --------------------------------------------------------------------------
class LRTAStar(PlannerBase):
    """Learning Real-Time A* (Korf 1990) on the robot's knowledge.

    Each cycle, for the robot's state s, every legal successor s' on the
    knowledge is valued c(s, s') + h(s'); the value-update step sets
    h(s) := max(h(s), min value) and the robot moves to the successor of
    least value (ties: the first in the kernel's DX/DY order, E, S, W, N, SE,
    SW, NW, NE, so runs are deterministic; Korf breaks ties randomly).

    Parameters
    ----------
    lookahead : int
        Depth k of the lookahead.  k = 1 is the LRTA* above.  k > 1 is Korf's
        depth-limited *minimin* lookahead with alpha pruning: a successor is
        valued by the least g + h over the states k moves away from the robot
        (or the goal, if nearer) below it, taken with pathmax so that learned
        h-values of interior states count (see :func:`_minimin`); the update
        uses that value and the robot still moves one cell.  Work grows like
        7^(k-1) per successor before pruning, so keep k small (<= 5 or so).
    connectivity : {8, 4}
        Moves searched.

    Attributes
    ----------
    h : numpy.ndarray
        ``(height, width)`` float64 learned heuristic (after :meth:`reset`).
    """

    name = "lrta"

    def __init__(self, lookahead: int = 1, *, connectivity: int = 8):
        _check(lookahead, connectivity)
        self.lookahead = int(lookahead)
        self.connectivity = int(connectivity)
        self.goal: Cell = (0, 0)
        self.h = np.zeros((1, 1), dtype=np.float64)
        # The minimin DFS stack holds one state per depth below the robot.
        d = self.lookahead + 1
        self._sx = np.empty(d, dtype=np.int64)
        self._sy = np.empty(d, dtype=np.int64)
        self._sg = np.empty(d, dtype=np.float64)
        self._sf = np.empty(d, dtype=np.float64)
        self._sc = np.empty(d, dtype=np.int64)
        self._sk = np.empty(d, dtype=np.int64)
        self._out = np.zeros(3, dtype=np.int64)

    def reset(self, width: int, height: int, start: Cell, goal: Cell) -> None:
        """Start a run: the heuristic h set to the distance to the goal on an empty map."""
        self.goal = (int(goal[0]), int(goal[1]))
        self.h = np.empty((height, width), dtype=np.float64)
        init_heuristic(self.h, self.goal[0], self.goal[1], self.connectivity == 8)

    def decide(self, knowledge: np.ndarray, robot: Cell, changed: np.ndarray | None = None) -> Decision:
        """One LRTA* step: raise h of the robot's cell to its best successor's value and move there.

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
            The move to the successor of least c + h; UNREACHABLE when the robot has no legal successor.
        """
        out = self._out
        code = lrta_decide(
            knowledge,
            self.h,
            robot[0],
            robot[1],
            self.goal[0],
            self.goal[1],
            self.connectivity == 8,
            self.lookahead,
            self._sx,
            self._sy,
            self._sg,
            self._sf,
            self._sc,
            self._sk,
            out,
        )
        if code == UNREACHABLE:
            return Decision(move=None, status=Status.UNREACHABLE, closed=int(out[2]))
        move = (int(out[0]), int(out[1]))
        return Decision(move=move, closed=int(out[2]), waypoint=move)


class _LocalSearchSpaceAgent(PlannerBase):
    """What LSS-LRTA* and RTAA* share: the lookahead A*, the path, the h map.

    Each search cycle: A* from the robot for ``lookahead`` expansions
    (:func:`lookahead_astar`), learning over its closed states (the subclass's
    :meth:`_learn`), and the path from the robot to s_bar, the best OPEN state.
    Both papers move the agent along that whole path (stopping early if action
    costs on it increase); the simulator moves one cell per :meth:`decide`, so
    the path is kept and followed one cell per cycle, and a new search starts
    when the robot is at its end or when a remaining step of it is no longer
    legal on the knowledge (a newly observed obstacle on it or on a corner it
    passes), exactly the papers' stopping rule.  Following the path costs
    O(path length) <= O(lookahead) per cycle and no search (``closed = 0``).
    """

    name = "local-search-space"

    def __init__(self, lookahead: int = 100, *, connectivity: int = 8):
        _check(lookahead, connectivity)
        self.lookahead = int(lookahead)
        self.connectivity = int(connectivity)
        self.goal: Cell = (0, 0)
        self.h = np.zeros((1, 1), dtype=np.float64)
        self._follow = PathFollower(horizon="path", allow_unknown=True)
        self._target: Cell | None = None

    def reset(self, width: int, height: int, start: Cell, goal: Cell) -> None:
        self.goal = (int(goal[0]), int(goal[1]))
        self.h = np.empty((height, width), dtype=np.float64)
        init_heuristic(self.h, self.goal[0], self.goal[1], self.connectivity == 8)
        # Map-indexed search state (no padding: the A* checks bounds itself).
        self._ws = Workspace(width * height)
        kk = min(self.lookahead, width * height)
        self._hsave = np.empty(kk, dtype=np.float64)
        self._dk = np.empty(16 * kk + 16, dtype=np.float64)
        self._ht = np.empty(self._ws.hk.shape[0], dtype=np.float64)  # the A*'s ties
        self._dn = np.empty(16 * kk + 16, dtype=np.int32)
        self._follow.clear()
        self._target = None

    def _learn(self, knowledge: np.ndarray, n_closed: int, best: int, n_open: int, gen: int) -> None:
        """Update h over the local search space (the A*'s closed states)."""
        raise NotImplementedError

    def decide(self, knowledge: np.ndarray, robot: Cell, changed: np.ndarray | None = None) -> Decision:
        move = self._follow.next_move(knowledge, robot)
        if move is not None:
            return Decision(move=move, waypoint=self._target)

        ws = self._ws
        w = knowledge.shape[1]
        gen = next_gen(ws.stamp, ws.genbox)
        n_closed, best, n_open = lookahead_astar(
            knowledge,
            self.h,
            robot[0],
            robot[1],
            self.goal[0],
            self.goal[1],
            self.connectivity == 8,
            self.lookahead,
            ws.g,
            ws.parent,
            ws.stamp,
            ws.hk,
            self._ht,
            ws.hn,
            ws.closed,
            gen,
        )
        if best < 0:
            self._follow.clear()
            return Decision(move=None, status=Status.UNREACHABLE, closed=int(n_closed))
        # Node v is cell (v % w, v // w): trace_path with a window origin of (1, 1).
        move = self._follow.start(trace_path(ws.parent, best, 1, 1, w))
        self._target = (int(best % w), int(best // w))
        self._learn(knowledge, n_closed, best, n_open, gen)
        return Decision(move=move, closed=int(n_closed), waypoint=self._target)


class LSSLRTAStar(_LocalSearchSpaceAgent):
    """LSS-LRTA* (Koenig & Sun 2009) on the robot's knowledge.

    Each search cycle: A* from the robot until ``lookahead`` states are
    expanded or the goal is about to be expanded; if OPEN is empty the goal
    is unreachable.  Otherwise the Dijkstra-style update
    (:func:`lss_dijkstra_update`) makes every closed state's h the least
    c(path through the local search space) + h(OPEN state), and the robot
    follows the A* path to s_bar, the OPEN state of least f, one cell per
    cycle (see :class:`_LocalSearchSpaceAgent` for when it searches again).
    With ``lookahead = 1`` this is LRTA* (:class:`LRTAStar`) up to tie-breaking.

    Parameters
    ----------
    lookahead : int
        States expanded by each A* search (default 100).
    connectivity : {8, 4}
        Moves searched.
    """

    name = "lss-lrta"

    def _learn(self, knowledge: np.ndarray, n_closed: int, best: int, n_open: int, gen: int) -> None:
        ws = self._ws
        lss_dijkstra_update(
            knowledge,
            self.h,
            self.connectivity == 8,
            ws.closed,
            n_closed,
            n_open,
            self._hsave,
            ws.g,
            ws.stamp,
            ws.hk,
            ws.hn,
            gen,
            self._dk,
            self._dn,
        )


class RTAAStar(_LocalSearchSpaceAgent):
    """Real-Time Adaptive A* (Koenig & Likhachev 2006) on the robot's knowledge.

    Each search cycle: the same bounded A* as :class:`LSSLRTAStar`; then, with
    s_bar the OPEN state of least f, every closed state s gets
    h(s) := g(s_bar) + h(s_bar) - g(s) (:func:`rtaa_update`), and the robot
    follows the A* path to s_bar one cell per cycle.

    Parameters
    ----------
    lookahead : int
        States expanded by each A* search (default 100).
    connectivity : {8, 4}
        Moves searched.
    """

    name = "rtaa"

    def _learn(self, knowledge: np.ndarray, n_closed: int, best: int, n_open: int, gen: int) -> None:
        rtaa_update(self.h, self._ws.g, self._ws.closed, n_closed, best)
