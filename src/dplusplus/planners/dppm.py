"""D++M: D++'s DETECTIVE RANGE with a memory and a hard per-cycle budget.

D++ (:mod:`.dpp`) clears its OPEN and CLOSE lists every cycle and keeps only
the NEW/OLD marks, so in a dead end its Step 8 widens the range until the
window holds a NEW cell: a search of everything explored so far, in one
cycle.  D++M keeps what makes D++ D++ - a Dijkstra search from the robot
that never expands a cell outside the DETECTIVE RANGE, a WAYPOINT chosen
among the cells that search reaches, the first cell of the traced path as
the move - and adds two things that survive between cycles:

* a learned cost-to-goal ``h`` for every cell: initially the octile
  (Manhattan for 4-connected moves) distance, after every search raised over
  the cells it closed by RTAA*'s update (Koenig and Likhachev 2006),
  ``h(s) = f* - g(s)`` with f* the least ``g + h`` on the frontier
  (:func:`rtaa_update`; ``update="lss"``: LSS-LRTA*'s Dijkstra from the
  frontier, :func:`learn`).  ``h`` stays admissible for the true map in a
  static world (the knowledge only gains obstacles) and never decreases, so a
  dead end, once searched, *stays* expensive: the robot does not re-enter it
  and no widening is needed.
* an OLD mark for every cell the robot has stood on, D++'s NEW/OLD, here
  the tie-break between frontier cells of equal ``g + h`` (NEW first).
* a Dijkstra from the goal (:func:`goal_search`), carried over from cycle
  to cycle in the expansions the other searches leave (path-following
  cycles, searches that end early), that raises ``h`` to the freespace
  distance to the goal on the knowledge, pass after pass.  RTAA*'s update
  only raises the cells the robot's searches close, one lookahead at a
  time, so a large heuristic depression (a dead-end region seen from the
  inside) is filled slowly; the goal search raises all of it, as D* Lite's
  distances would, without ever searching more than a budget in a cycle.

A search has two parts that share one OPEN list and one budget: the window
search (Dijkstra from the robot, never expanding a cell outside the range,
on rotating cost buckets as the kernel's), then, with the expansions it
leaves, an A* ordered by ``g + h`` from the window's frontier on beyond the
range (:func:`astar_extend`, LSS-LRTA*'s lookahead).  The WAYPOINT replaces
D++'s Steps 6-9: it is the frontier cell (open, not closed) of least
``g + h`` (ties: NEW first, then the larger g).  Step 8's widening is gone:
the learned ``h`` takes its place.  The robot then drives the traced path to
the WAYPOINT while every step of it stays legal on its knowledge, and
searches again at its end or when it is not (the real-time search papers'
rule); those cycles search nothing.  The first cycle is D++'s window search
alone, on window-sized scratch arrays (:func:`first_cycle`), so the first
move costs what D++'s costs whatever the map's size.

The budget: every cycle expands at most ``budget`` cells in all.  The search
gets ``budget - reserve`` of them (``reserve = max(1, budget // 4)``); the
reserve feeds a flood fill of the robot's component that is carried over
from cycle to cycle and proves a goal unreachable (below).  A search cut by
the budget still moves: its frontier holds the cells it did not get to;
except in a heuristic depression (its f* above the robot's h by more than
``rise``), where the search is carried over (as Time-Bounded A*'s): the
robot waits while it goes on, a budget a cycle, for at most ``carry``
cycles or until it reaches the goal.  A carried search is dropped when the
robot's knowledge changes.

Completeness on static maps.  When the goal is reachable, LSS-LRTA*'s and
RTAA*'s argument applies (finite map, admissible non-decreasing ``h``, moves towards
the frontier cell of least ``g + h``).  When it is not, either the window
search closes the robot's whole component (an empty frontier:
``unreachable`` at once), or the carried-over flood fill does: it starts
once the run has taken more cycles than a doubling threshold, expands at
most ``reserve`` cells a cycle, and tests each step against the knowledge
of the cycle that expands it.  In a static world a step found blocked is
blocked in truth, so the flood covers at least the robot's true component;
if it ends without reaching the goal, the goal is unreachable.  If it
reaches the goal (through unknown cells), it stops and a later one starts
again at twice the threshold.

With moving objects the knowledge also loses obstacles, ``h`` may then
overestimate for a while; the robot still never steps onto a cell its
knowledge shows blocked: every move is a step of a path the follower has just
checked against the knowledge of this cycle, or the first step of one found
in it.
"""

from __future__ import annotations

import math
import mmap
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import InputError, check_bool, check_int
from ..world.grid import BLOCKED
from ..world.moves import DX, DY, SQRT2, can_step, octile
from .base import Cell, Decision, PlannerBase, Status, check_decide_call
from .codes import MOVE, UNREACHABLE
from .dpp import TILE, TILE_BITS, TILE_MASK, detective_window
from .follow import PathFollower
from .follow import warm as warm_follow
from .kernel import heap_pop, heap_push

if TYPE_CHECKING:
    from numpy.typing import NDArray

INF = math.inf

#: :func:`dppm_cycle`'s code for "the goal is the WAYPOINT" (beside the shared codes)
GOAL = 16
#: :func:`dppm_cycle`'s code for "the search goes on next cycle": the robot waits
CARRY = 17

DEFAULT_BUDGET = 4096
DEFAULT_CARRY = 4
#: The most cells one carried-over search may close, ``budget`` x ``carry``: the work
#: arrays are sized for it when the planner is made (about 400 bytes a cell, so 1.7 GB
#: here; the defaults use 16,384 cells).
MAX_CARRIED = 2**22

#: :func:`dppm_cycle`'s ``memory``: how h is learned after a search
UPDATE_NONE, UPDATE_RTAA, UPDATE_LSS = 0, 1, 2
UPDATES = {"rtaa": UPDATE_RTAA, "lss": UPDATE_LSS}
#: ``DPlusPlusM(ties=...)``: how equally good frontier cells and parents are chosen
TIES = ("deep", "straight", "fan", "start")
#: The codes of the ``ties`` names (the kernels take the first three; "start" is the
#: straight or the deep order, the planner choosing per cycle)
TIE_DEEP, TIE_STRAIGHT, TIE_FAN, TIE_START = 0, 1, 2, 3

#: Ties in f between frontier cells go to the larger g (deeper first, as
#: LSS-LRTA*'s lookahead): the A* key is ``f - TIE_EPS * g``, one float, so
#: the heap compares one number (a pair-key heap is several times slower).
#: Distinct f closer than ``TIE_EPS * g`` may swap: a slack far below any
#: step cost, which only changes the order of near-ties.
TIE_EPS = 1e-9
#: A closed cell is reopened when a path shorter by more than this reaches it
#: (a lesser gain is a rounding difference between equal paths).
REOPEN_TOL = 1e-9
#: With ``ties="straight"``, costs closer than this are equal (sums of 1 and sqrt 2 in
#: different orders differ by rounding only; distinct path costs differ far more).
TIE_TOL = 1e-6


def lazy_zeros(n: int, dtype: type) -> np.ndarray:
    """``n`` zeros in an anonymous private memory map.

    The OS maps a zero page on first touch, so a map-sized array costs only
    what the searches touch.  Not ``np.zeros``: numpy asks for huge pages on
    large arrays, and the first touch of each then clears 2 MiB, which on a
    4096-wide map made the first move pay for every tile row it crosses.
    """
    size = max(1, n * np.dtype(dtype).itemsize)
    buf = mmap.mmap(
        -1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS, prot=mmap.PROT_READ | mmap.PROT_WRITE
    )
    return np.frombuffer(buf, dtype=dtype, count=n)


@njit(cache=True)
def node_of(
    x: int,
    y: int,
    tw: int,
) -> int:
    """The node of cell (x, y): its index in 64 x 64 tiles of ``tw`` tiles a row.

    Tiled as D++'s NEW/OLD map (:mod:`.dpp`): a search near the robot touches a
    few pages of each per-cell array whatever the map's width, so the first
    move does not pay for one fresh page per window row on a wide map.
    """
    return (
        (((y >> TILE_BITS) * tw + (x >> TILE_BITS)) << (2 * TILE_BITS))
        + ((y & TILE_MASK) << TILE_BITS)
        + (x & TILE_MASK)
    )


@njit(cache=True)
def cell_of(
    v: int,
    tw: int,
) -> tuple[int, int]:
    """The cell (x, y) of node ``v`` (inverse of :func:`node_of`)."""
    tile = v >> (2 * TILE_BITS)
    ty = tile // tw
    tx = tile - ty * tw
    return tx * TILE + (v & TILE_MASK), ty * TILE + ((v >> TILE_BITS) & TILE_MASK)


@njit(cache=True)
def trace_nodes(
    parent: NDArray[np.int32],
    node: int,
    tw: int,
    ox: int,
    oy: int,
) -> NDArray[np.int64]:
    """Cells from the search's start to ``node`` as an (n, 2) array of (x, y);
    the nodes are those of the part of the map from (ox, oy) (as :func:`window_search`)."""
    n = 0
    v = node
    while v >= 0:
        n += 1
        v = parent[v]
    out = np.empty((n, 2), dtype=np.int64)
    v = node
    for i in range(n - 1, -1, -1):
        x, y = cell_of(v, tw)
        out[i, 0] = x + ox
        out[i, 1] = y + oy
        v = parent[v]
    return out


@njit(cache=True)
def _hv(
    hl: NDArray[np.float64],
    v: int,
    tw: int,
    gx: int,
    gy: int,
    diagonal: bool,
) -> float:
    """The learned h of node ``v``; 0 stores "not learned yet": every learned
    value off the goal is >= the octile distance > 0."""
    hv = hl[v]
    if hv > 0.0:
        return float(hv)
    x, y = cell_of(v, tw)
    return octile(x, y, gx, gy, diagonal)


@njit(cache=True)
def _straight_at(
    ties: int,
    hl: NDArray[np.float64],
    v: int,
    tw: int,
    gx: int,
    gy: int,
    diagonal: bool,
) -> bool:
    """Whether the straight-first order applies at node ``v``: everywhere with
    ``ties="straight"``; with ``ties="fan"`` where h is still the octile distance (to
    :data:`TIE_TOL`), so that every cell between the straight and the diagonal line
    to the goal is equally short and only the order picks the route."""
    if ties == TIE_STRAIGHT:
        return True
    if ties != TIE_FAN:
        return False
    hv = hl[v]
    if hv <= 0.0:
        return True  # not learned: the octile distance
    x, y = cell_of(v, tw)
    return bool(hv <= octile(x, y, gx, gy, diagonal) + TIE_TOL)


@njit(cache=True)
def _diagonal_into(
    parent: NDArray[np.int32],
    v: int,
    tn: int,
) -> bool:
    """Whether the step from ``v``'s parent into ``v`` is diagonal."""
    px, py = cell_of(parent[v], tn)
    vx, vy = cell_of(v, tn)
    return px != vx and py != vy


@njit(cache=True)
def _left_open(
    bins: NDArray[np.int32],
    size: NDArray[np.int64],
    slot_cap: int,
    stamp: NDArray[np.int32],
    gen: int,
    front: NDArray[np.int32],
    n_out: int,
    tn: int,
    ox: int,
    oy: int,
    x0: int,
    y0: int,
    x1: int,
    y1: int,
) -> int:
    """Add the open nodes in the range still in the buckets to ``front`` (once
    each; those outside are on it already); returns its new size."""
    m = n_out
    for slot in range(3):
        for i in range(size[slot]):
            v = bins[slot * slot_cap + i]
            if stamp[v] != gen:
                continue
            vx, vy = cell_of(v, tn)
            if x0 <= vx + ox <= x1 and y0 <= vy + oy <= y1:
                stamp[v] = gen + 1  # listed: skip its other entries
                front[m] = v
                m += 1
    for i in range(n_out, m):
        stamp[front[i]] = gen
    return m


@njit(cache=True)
def window_search(
    knowledge: NDArray[np.uint8],
    rx: int,
    ry: int,
    gx: int,
    gy: int,
    r: int,
    diagonal: bool,
    cap: int,
    g: NDArray[np.float64],
    sec: NDArray[np.float64],
    parent: NDArray[np.int32],
    stamp: NDArray[np.int32],
    bins: NDArray[np.int32],
    closed: NDArray[np.int32],
    front: NDArray[np.int32],
    gen: int,
    ox: int,
    oy: int,
    tn: int,
    ex: int,
    ey: int,
    hl: NDArray[np.float64],
    ties: int = TIE_DEEP,
) -> tuple[int, int, bool]:
    """Dijkstra from the robot that expands only cells in the DETECTIVE RANGE.

    Nodes are tiled cell indices (:func:`node_of`); ``stamp == gen`` open, ``-gen``
    closed.  A neighbour outside the range is generated (g, parent) and put
    on the frontier list ``front``, never expanded.  The search stops when it
    is to expand the goal, or after ``cap`` expansions; the open nodes left
    in the range then join the frontier.  OPEN is three rotating cost buckets [k, k+1), as
    in the kernel's :func:`~.kernel.dijkstra.dijkstra_buckets` (every step
    costs 1 to sqrt(2), so the lowest bucket's nodes are final in any order):
    no heap.  ``bins`` holds ``3 * (2r+1)^2`` nodes.

    The nodes are those of an ``ex`` x ``ey`` part of the map from (ox, oy),
    tiled ``tn`` tiles a row: the whole map (``0, 0, tw, w, h``), or, for the
    first cycle, a window-sized scratch (:func:`first_cycle`).

    ``ties``: where the straight order applies (:func:`_straight_at`, ``hl`` the
    learned h; ``ox = oy = 0`` then), of two equally short paths into a cell (to
    :data:`TIE_TOL`) the one whose last step is diagonal, so that traced paths run
    straight first.

    Returns ``(n_closed, n_front, goal_next)``: cells closed, frontier size,
    and whether the goal was reached (then ``front`` is not filled).
    """
    h, w = knowledge.shape
    keep_sec = ties != TIE_DEEP
    n_dirs = 8 if diagonal else 4
    x0, y0, x1, y1 = detective_window(rx, ry, r, w, h)
    slot_cap = bins.shape[0] // 3
    s = node_of(rx - ox, ry - oy, tn)
    t = -1  # the goal, if it is among the nodes
    if ox <= gx < ox + ex and oy <= gy < oy + ey:
        t = node_of(gx - ox, gy - oy, tn)
    stamp[s] = gen
    g[s] = 0.0
    parent[s] = -1
    if keep_sec:
        sec[s] = 0.0
    size = np.zeros(3, dtype=np.int64)
    bins[0] = s
    size[0] = 1
    live = 1
    n_closed = 0
    n_out = 0
    k = 0
    while live > 0:
        slot = k % 3
        base = slot * slot_cap
        i = 0
        while i < size[slot]:
            u = bins[base + i]
            i += 1
            if stamp[u] != gen:
                continue  # stale: closed from a lower bucket already
            if u == t:
                return n_closed, 0, True
            if n_closed >= cap:
                return (
                    n_closed,
                    _left_open(bins, size, slot_cap, stamp, gen, front, n_out, tn, ox, oy, x0, y0, x1, y1),
                    False,
                )
            stamp[u] = -gen
            closed[n_closed] = u
            n_closed += 1
            ux, uy = cell_of(u, tn)
            ux += ox
            uy += oy
            gu = g[u]
            for d in range(n_dirs):
                if not can_step(knowledge, ux, uy, DX[d], DY[d], True):
                    continue
                nx = ux + DX[d]
                ny = uy + DY[d]
                v = node_of(nx - ox, ny - oy, tn)
                sv = stamp[v]
                if sv == -gen:
                    continue
                ng = gu + (1.0 if d < 4 else SQRT2)
                st = sv == gen and keep_sec and _straight_at(ties, hl, v, tn, gx, gy, diagonal)
                if sv != gen or ng < g[v] - (TIE_TOL if st else 0.0):
                    inside = x0 <= nx <= x1 and y0 <= ny <= y1
                    if not inside and sv != gen:
                        front[n_out] = v
                        n_out += 1
                    b = int(ng)
                    fresh = sv != gen or int(g[v]) != b  # one entry per node and bucket
                    stamp[v] = gen
                    g[v] = ng
                    parent[v] = u
                    if keep_sec:
                        sec[v] = sec[u] + (2.0 if d < 4 else 1.0)
                    if (inside or v == t) and fresh:
                        bs = b % 3
                        bins[bs * slot_cap + size[bs]] = v
                        size[bs] += 1
                        live += 1
                elif st and d >= 4 and ng <= g[v] + TIE_TOL and not _diagonal_into(parent, v, tn):
                    parent[v] = u  # an equal path whose last step is diagonal
        live -= size[slot]
        size[slot] = 0
        k += 1
    return n_closed, n_out, False


@njit(cache=True)
def astar_extend(
    knowledge: NDArray[np.uint8],
    hl: NDArray[np.float64],
    gx: int,
    gy: int,
    diagonal: bool,
    cap: int,
    n_closed: int,
    front: NDArray[np.int32],
    n_front: int,
    n_heap: int,
    g: NDArray[np.float64],
    sec: NDArray[np.float64],
    parent: NDArray[np.int32],
    stamp: NDArray[np.int32],
    ak: NDArray[np.float64],
    an: NDArray[np.int32],
    closed: NDArray[np.int32],
    gen: int,
    ties: int = TIE_DEEP,
) -> tuple[int, int, bool]:
    """Spend what is left of the budget on an A* beyond the DETECTIVE RANGE.

    The window search's frontier (``front[:n_front]``) becomes the OPEN list,
    ordered by g + h (learned h; equal f to the larger g: :data:`TIE_EPS`), and
    the search goes on, anywhere on the map, until ``cap`` cells are closed in
    all or the goal is next (as LSS-LRTA*'s lookahead).  With ``n_heap > 0``
    the heap ``ak``/``an`` of a carried-over search is taken up as it was
    left instead.  :func:`collect_front` lists the OPEN cells afterwards.
    ``ties``: where the straight order applies (:func:`_straight_at`), equal f goes
    to the larger ``sec`` instead of the larger g, and parents among equal paths are
    chosen as :func:`window_search`'s.

    Returns ``(n_closed, n_heap, goal_next)``.
    """
    keep_sec = ties != TIE_DEEP
    w = knowledge.shape[1]
    tw = (w + TILE_MASK) >> TILE_BITS
    n_dirs = 8 if diagonal else 4
    t = node_of(gx, gy, tw)
    n = n_heap
    if n == 0:
        for i in range(n_front):
            v = front[i]
            gv = g[v]
            tie = sec[v] if keep_sec and _straight_at(ties, hl, v, tw, gx, gy, diagonal) else gv
            n = heap_push(ak, an, n, gv + _hv(hl, v, tw, gx, gy, diagonal) - TIE_EPS * tie, v)
    while n > 0:
        u = an[0]
        key = ak[0]
        gu = g[u]
        if stamp[u] != gen or key != gu + _hv(hl, u, tw, gx, gy, diagonal) - TIE_EPS * (
            sec[u] if keep_sec and _straight_at(ties, hl, u, tw, gx, gy, diagonal) else gu
        ):
            n = heap_pop(ak, an, n)  # stale
            continue
        if u == t:
            return n_closed, n, True
        if n_closed >= cap:
            break
        n = heap_pop(ak, an, n)
        stamp[u] = -gen
        closed[n_closed] = u
        n_closed += 1
        ux, uy = cell_of(u, tw)
        for d in range(n_dirs):
            if not can_step(knowledge, ux, uy, DX[d], DY[d], True):
                continue
            v = node_of(ux + DX[d], uy + DY[d], tw)
            sv = stamp[v]
            ng = gu + (1.0 if d < 4 else SQRT2)
            st = keep_sec and _straight_at(ties, hl, v, tw, gx, gy, diagonal)
            if sv == -gen and g[v] <= ng + REOPEN_TOL:
                if st and d >= 4 and ng <= g[v] + TIE_TOL and not _diagonal_into(parent, v, tw):
                    parent[v] = u  # an equal path whose last step is diagonal
                continue
            # A closed cell is reopened when a path reaches it cheaper: one around
            # the range that the window search could not take, or one past the edge
            # of a goal search pass (where h is not consistent): then every closed cell
            # s keeps g(v) <= g(s) + c(s, v) for its neighbours v, which the
            # RTAA* update (rtaa_update) needs.
            if sv != gen or ng < g[v] - (TIE_TOL if st else 0.0):
                stamp[v] = gen
                g[v] = ng
                parent[v] = u
                tie = ng
                if keep_sec:
                    sec[v] = sec[u] + (2.0 if d < 4 else 1.0)
                    if st:
                        tie = sec[v]
                n = heap_push(ak, an, n, ng + _hv(hl, v, tw, gx, gy, diagonal) - TIE_EPS * tie, v)
            elif st and d >= 4 and ng <= g[v] + TIE_TOL and not _diagonal_into(parent, v, tw):
                parent[v] = u
    return n_closed, n, False


@njit(cache=True)
def collect_front(
    an: NDArray[np.int32],
    n: int,
    stamp: NDArray[np.int32],
    gen: int,
    front: NDArray[np.int32],
) -> int:
    """List the distinct OPEN nodes among the heap's ``n`` entries in ``front``
    (the heap is left as it is); returns how many."""
    m = 0
    for i in range(n):
        v = an[i]
        if stamp[v] != gen:
            continue
        stamp[v] = gen + 1  # listed: skip its other entries
        front[m] = v
        m += 1
    for i in range(m):
        stamp[front[i]] = gen
    return m


@njit(cache=True)
def learn(
    knowledge: NDArray[np.uint8],
    hl: NDArray[np.float64],
    gx: int,
    gy: int,
    diagonal: bool,
    closed: NDArray[np.int32],
    n_closed: int,
    front: NDArray[np.int32],
    n_front: int,
    stamp: NDArray[np.int32],
    gen: int,
    hsave: NDArray[np.float64],
    hf: NDArray[np.float64],
    bins: NDArray[np.int32],
) -> None:
    """LSS-LRTA*'s Dijkstra update of h over the search's closed cells.

    Every closed cell's h becomes the least cost of a path through closed
    cells to a frontier cell f plus h(f), and never less than it was
    (``max``: exact under rounding).  Moves are symmetric, so the search runs
    backwards from the frontier over the same move rule.  A multi-source
    Dijkstra on three rotating cost buckets (as :func:`window_search`): the
    frontier cells, sorted by h, join the OPEN list when its lowest bucket
    reaches their key.  ``bins`` holds ``3 * (n_closed + n_front)`` nodes.
    """
    w = knowledge.shape[1]
    tw = (w + TILE_MASK) >> TILE_BITS
    n_dirs = 8 if diagonal else 4
    if n_front == 0 or n_closed == 0:
        return
    for i in range(n_front):
        hf[i] = _hv(hl, front[i], tw, gx, gy, diagonal)
    order = np.argsort(hf[:n_front])
    for i in range(n_closed):
        u = closed[i]
        hsave[i] = _hv(hl, u, tw, gx, gy, diagonal)  # INF: u is listed twice (reopened)
        hl[u] = INF
    slot_cap = bins.shape[0] // 3
    size = np.zeros(3, dtype=np.int64)
    k = int(hf[order[0]])
    src = 0
    live = 0
    left = n_closed
    while left > 0 and (live > 0 or src < n_front):
        if live == 0:
            k = int(hf[order[src]])  # skip empty buckets up to the next source
        while src < n_front and int(hf[order[src]]) == k:
            bs = k % 3
            bins[bs * slot_cap + size[bs]] = front[order[src]]
            size[bs] += 1
            live += 1
            src += 1
        slot = k % 3
        base = slot * slot_cap
        i = 0
        while i < size[slot]:
            u = bins[base + i]
            i += 1
            su = stamp[u]
            if su == gen:
                stamp[u] = gen + 1  # a source: relax it once (it may sit in a bucket twice)
                hu = _hv(hl, u, tw, gx, gy, diagonal)
            elif su == -gen:
                stamp[u] = 0  # out of CLOSED: its h is final
                left -= 1
                hu = hl[u]
            else:
                continue  # done already: a stale entry, or a source relaxed before
            ux, uy = cell_of(u, tw)
            for d in range(n_dirs):
                if not can_step(knowledge, ux, uy, DX[d], DY[d], True):
                    continue
                v = node_of(ux + DX[d], uy + DY[d], tw)
                if stamp[v] != -gen:
                    continue
                nh = hu + (1.0 if d < 4 else SQRT2)
                if nh < hl[v]:
                    b = int(nh)
                    fresh = hl[v] == INF or int(hl[v]) != b
                    hl[v] = nh
                    if fresh:
                        bs = b % 3
                        bins[bs * slot_cap + size[bs]] = v
                        size[bs] += 1
                        live += 1
        live -= size[slot]
        size[slot] = 0
        k += 1
    for i in range(n_front):
        if stamp[front[i]] == gen + 1:
            stamp[front[i]] = gen
    for i in range(n_closed):
        u = closed[i]
        if hsave[i] < INF:
            hl[u] = max(hl[u], hsave[i])


@njit(cache=True)
def rtaa_update(
    hl: NDArray[np.float64],
    gx: int,
    gy: int,
    diagonal: bool,
    tw: int,
    closed: NDArray[np.int32],
    n_closed: int,
    g: NDArray[np.float64],
    f_best: float,
) -> None:
    """RTAA*'s update (Koenig and Likhachev 2006): ``h(s) := f* - g(s)`` for
    every closed cell s, where f* is the least g + h on the frontier; never
    lowered (``max``).

    Admissible: a shortest path from s to the goal leaves the closed cells at
    a frontier cell f with ``g(f) <= g(s) + dist(s, f)`` (every closed cell's
    neighbours have ``g <= g(s) + step``: :func:`astar_extend` reopens a cell
    that breaks it), so ``dist(s, goal) >= g(f) - g(s) + h(f) >= f* - g(s)``.
    One pass over the closed cells, no search: far cheaper than
    :func:`learn`, so the budget goes to a deeper lookahead instead.
    """
    for i in range(n_closed):
        u = closed[i]
        nh = f_best - g[u]
        if nh > _hv(hl, u, tw, gx, gy, diagonal):
            hl[u] = nh


@njit(cache=True)
def goal_search(
    knowledge: NDArray[np.uint8],
    hl: NDArray[np.float64],
    dist: NDArray[np.float64],
    bstamp: NDArray[np.int32],
    bins: NDArray[np.int32],
    bs: NDArray[np.int64],
    gx: int,
    gy: int,
    diagonal: bool,
    quota: int,
) -> int:
    """Expand up to ``quota`` cells of a Dijkstra from the GOAL carried over
    between cycles, and raise the learned h of each cell it closes to its
    distance from the goal (``max``: h never decreases).

    The moves are symmetric, so the search runs from the goal over the same
    move rule, on the knowledge of the cycle that expands each cell, unknown
    = free.  In a static world a step legal now was legal in every older
    knowledge, so a path to the goal legal in the final knowledge leaves the
    closed cells through a step that was legal when its closed end was
    expanded: every closed distance is at most the true one (admissible),
    whatever cycle closed it.  This is D* Lite's freespace distance,
    gathered in the budget the other searches leave, never in one cycle.
    When a pass has closed every cell it reaches it starts again from the
    goal, on the knowledge then, so later passes see more obstacles.  OPEN
    is three rotating cost buckets as in :func:`window_search`; ``bins``
    holds ``3 * slot`` nodes, ``bs = [generation, bucket, position in it,
    size of each of the three buckets, entries left]``.  Returns the cells
    expanded.
    """
    w = knowledge.shape[1]
    tw = (w + TILE_MASK) >> TILE_BITS
    n_dirs = 8 if diagonal else 4
    slot_cap = bins.shape[0] // 3
    gen = bs[0]
    k = bs[1]
    i = bs[2]
    live = bs[6]
    if live == 0:
        gen += 1
        k = 0
        i = 0
        t = node_of(gx, gy, tw)
        bstamp[t] = gen
        dist[t] = 0.0
        bins[0] = t
        bs[3] = 1
        bs[4] = 0
        bs[5] = 0
        live = 1
    done = 0
    while live > 0 and done < quota:
        slot = k % 3
        if i >= bs[3 + slot]:
            live -= bs[3 + slot]
            bs[3 + slot] = 0
            k += 1
            i = 0
            continue
        u = bins[slot * slot_cap + i]
        i += 1
        if bstamp[u] != gen:
            continue  # stale: closed from a lower bucket already
        bstamp[u] = -gen
        done += 1
        du = dist[u]
        if du > _hv(hl, u, tw, gx, gy, diagonal):
            hl[u] = du
        ux, uy = cell_of(u, tw)
        for d in range(n_dirs):
            if not can_step(knowledge, ux, uy, DX[d], DY[d], True):
                continue
            v = node_of(ux + DX[d], uy + DY[d], tw)
            sv = bstamp[v]
            if sv == -gen:
                continue
            nd = du + (1.0 if d < 4 else SQRT2)
            if sv != gen or nd < dist[v]:
                b = int(nd)
                fresh = sv != gen or int(dist[v]) != b  # one entry per node and bucket
                bstamp[v] = gen
                dist[v] = nd
                if fresh:
                    bsl = b % 3
                    bins[bsl * slot_cap + bs[3 + bsl]] = v
                    bs[3 + bsl] += 1
                    live += 1
    bs[0] = gen
    bs[1] = k
    bs[2] = i
    bs[6] = live
    return done


@njit(cache=True)
def goal_repair_level(
    xs: NDArray[np.int64],
    ys: NDArray[np.int64],
    dist: NDArray[np.float64],
    bstamp: NDArray[np.int32],
    bs: NDArray[np.int64],
    rs: NDArray[np.int64],
    tw: int,
) -> float:
    """The least goal distance among the newly blocked cells ``(xs, ys)`` that the goal
    search's distances may depend on (``inf``: none).

    Those are the cells the current pass closed and the cells it kept from the last one
    (below its kept level ``rs[4]``); a cell the pass has not closed yet is tested when
    the pass gets to it.
    """
    gen = bs[0]
    best = INF
    for j in range(xs.size):
        v = node_of(xs[j], ys[j], tw)
        sv = bstamp[v]
        if (sv == -gen or (sv < 0 and -sv >= rs[5] and dist[v] < rs[4])) and dist[v] < best:
            best = dist[v]
    return best


@njit(cache=True)
def goal_repair_start(
    dist: NDArray[np.float64],
    bs: NDArray[np.int64],
    order: NDArray[np.int32],
    rs: NDArray[np.int64],
    level: float,
) -> None:
    """Begin a repair pass of the goal search below the least distance ``level`` at
    which an obstacle was learned since the last pass began.

    Distances only grow when cells become blocked, and a cell below ``level - sqrt 2``
    is reached by no path through one, so the cells of the last whole pass below the
    bucket ``k0 = floor(level - sqrt 2) - 2`` keep their distances; those of the two
    buckets ``[k0, k0 + 2)`` (wider than one step, so every path to the goal from a
    farther cell crosses them) seed a Dijkstra at their old distances, which are at
    most their true ones; every cell beyond is derived again on the knowledge.  The
    last pass's closing order (``order``, bucket by bucket) finds the seeds by
    bisection.  ``rs = [seeding, next seed, end of seeds, cells closed in the field,
    kept level, generation of the last full pass]``.
    """
    k0 = max(0, int(level - SQRT2) - 2)
    n = rs[3]
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if int(dist[order[mid]]) < k0:
            lo = mid + 1
        else:
            hi = mid
    cut = lo
    hi = n
    while lo < hi:
        mid = (lo + hi) // 2
        if int(dist[order[mid]]) < k0 + 2:
            lo = mid + 1
        else:
            hi = mid
    bs[0] += 1
    bs[1] = k0
    bs[2] = 0
    bs[3] = 0
    bs[4] = 0
    bs[5] = 0
    bs[6] = 0
    rs[0] = 1
    rs[1] = cut
    rs[2] = lo
    rs[3] = cut
    rs[4] = k0 + 2


@njit(cache=True)
def goal_repair_search(
    knowledge: NDArray[np.uint8],
    hl: NDArray[np.float64],
    dist: NDArray[np.float64],
    bstamp: NDArray[np.int32],
    bins: NDArray[np.int32],
    bs: NDArray[np.int64],
    order: NDArray[np.int32],
    rs: NDArray[np.int64],
    gx: int,
    gy: int,
    diagonal: bool,
    quota: int,
) -> int:
    """:func:`goal_search` that keeps the closing order and runs the repair passes of
    :func:`goal_repair_start`: up to ``quota`` cells (a seed read counts as one), the
    kept cells of the last pass are not entered.  Returns the cells expanded."""
    w = knowledge.shape[1]
    tw = (w + TILE_MASK) >> TILE_BITS
    n_dirs = 8 if diagonal else 4
    slot_cap = bins.shape[0] // 3
    gen = bs[0]
    k = bs[1]
    i = bs[2]
    live = bs[6]
    if live == 0 and rs[0] == 0:  # a full pass from the goal
        gen += 1
        k = 0
        i = 0
        t = node_of(gx, gy, tw)
        bstamp[t] = gen
        dist[t] = 0.0
        bins[0] = t
        bs[3] = 1
        bs[4] = 0
        bs[5] = 0
        live = 1
        rs[3] = 0
        rs[4] = 0
        rs[5] = gen
    done = 0
    while rs[0] == 1 and done < quota:
        if rs[1] >= rs[2]:
            rs[0] = 0
            break
        v = order[rs[1]]
        rs[1] += 1
        done += 1
        bstamp[v] = gen
        bsl = int(dist[v]) % 3
        bins[bsl * slot_cap + bs[3 + bsl]] = v
        bs[3 + bsl] += 1
        live += 1
    if rs[0] == 1 and rs[1] >= rs[2]:
        rs[0] = 0
    kept = rs[4]
    full = rs[5]
    while rs[0] == 0 and live > 0 and done < quota:
        slot = k % 3
        if i >= bs[3 + slot]:
            live -= bs[3 + slot]
            bs[3 + slot] = 0
            k += 1
            i = 0
            continue
        u = bins[slot * slot_cap + i]
        i += 1
        if bstamp[u] != gen:
            continue  # stale: closed from a lower bucket already
        ux, uy = cell_of(u, tw)
        if knowledge[uy, ux] == BLOCKED:
            continue  # learned blocked since it was reached (or a seed): no way through it
        bstamp[u] = -gen
        order[rs[3]] = u
        rs[3] += 1
        done += 1
        du = dist[u]
        if du > _hv(hl, u, tw, gx, gy, diagonal):
            hl[u] = du
        for d in range(n_dirs):
            if not can_step(knowledge, ux, uy, DX[d], DY[d], True):
                continue
            v = node_of(ux + DX[d], uy + DY[d], tw)
            sv = bstamp[v]
            if sv == -gen or (sv < 0 and -sv >= full and dist[v] < kept):
                continue  # closed in this pass, or kept from the last one
            nd = du + (1.0 if d < 4 else SQRT2)
            if sv != gen or nd < dist[v]:
                b = int(nd)
                fresh = sv != gen or int(dist[v]) != b  # one entry per node and bucket
                bstamp[v] = gen
                dist[v] = nd
                if fresh:
                    bsl = b % 3
                    bins[bsl * slot_cap + bs[3 + bsl]] = v
                    bs[3 + bsl] += 1
                    live += 1
    bs[0] = gen
    bs[1] = k
    bs[2] = i
    bs[6] = live
    return done


@njit(cache=True)
def flood_start(
    fmark: NDArray[np.int32],
    fq: NDArray[np.int32],
    fs: NDArray[np.int64],
    rx: int,
    ry: int,
    w: int,
) -> None:
    """Start a new flood fill of the robot's component from (rx, ry)."""
    fs[3] += 1
    s = ry * w + rx
    fmark[s] = fs[3]
    fq[0] = s
    fs[0] = 1
    fs[1] = 0
    fs[2] = 1


@njit(cache=True)
def flood_step(
    knowledge: NDArray[np.uint8],
    fmark: NDArray[np.int32],
    fq: NDArray[np.int32],
    fs: NDArray[np.int64],
    gx: int,
    gy: int,
    diagonal: bool,
    quota: int,
) -> tuple[int, int]:
    """Expand up to ``quota`` cells of the carried-over flood fill.

    Returns ``(expanded, result)``: result 0 going on (or idle), 1 it reached
    the goal (it stops), 2 it ran out of cells: the goal is unreachable.
    ``fs = [active, head, tail, flood id]``.
    """
    if fs[0] == 0:
        return 0, 0
    w = knowledge.shape[1]
    n_dirs = 8 if diagonal else 4
    t = gy * w + gx
    fid = fs[3]
    head = fs[1]
    tail = fs[2]
    done = 0
    while done < quota:
        if head == tail:
            fs[0] = 0
            return done, 2
        u = fq[head]
        head += 1
        done += 1
        ux = u % w
        uy = u // w
        for k in range(n_dirs):
            if not can_step(knowledge, ux, uy, DX[k], DY[k], True):
                continue
            v = u + DY[k] * w + DX[k]
            if fmark[v] == fid:
                continue
            if v == t:
                fs[0] = 0
                return done, 1
            fmark[v] = fid
            fq[tail] = v
            tail += 1
    fs[1] = head
    fs[2] = tail
    return done, 0


@njit(cache=True)
def preferred(
    f: float, o: np.int64, gv: float, best_f: float, best_old: np.int64, best_g: float
) -> bool | np.bool_:
    """The WAYPOINT rule: a frontier cell of f = g + h, OLD mark o (0 NEW, 1 OLD) and
    g = gv beats the best so far if its f is less; equal f: NEW before OLD, then the
    larger g."""
    return f < best_f or (f == best_f and (o < best_old or (o == best_old and gv > best_g)))


@njit(cache=True)
def preferred_straight(
    f: float, o: np.int64, sv: float, best_f: float, best_old: np.int64, best_s: float
) -> bool | np.bool_:
    """The WAYPOINT rule of ``ties="straight"``: f equal to :data:`TIE_TOL` is a tie;
    ties NEW before OLD, then the larger ``sec`` (steps plus straight steps on the
    traced path: deeper first, and of equally deep paths the one with more straight
    steps, so that the robot goes straight first)."""
    if f < best_f - TIE_TOL:
        return True
    if f > best_f + TIE_TOL:
        return False
    return o < best_old or (o == best_old and sv > best_s)


@njit(cache=True)
def first_step(
    parent: NDArray[np.int32],
    node: int,
) -> int:
    """The node after the search's root on the traced path to ``node`` (``node``
    itself when it is next to the root)."""
    while parent[node] >= 0 and parent[parent[node]] >= 0:
        node = parent[node]
    return node


@njit(cache=True)
def first_cycle(
    knowledge: NDArray[np.uint8],
    old: NDArray[np.uint8],
    rx: int,
    ry: int,
    gx: int,
    gy: int,
    r: int,
    diagonal: bool,
    cap: int,
    sg: NDArray[np.float64],
    sparent: NDArray[np.int32],
    sstamp: NDArray[np.int32],
    wbins: NDArray[np.int32],
    closed: NDArray[np.int32],
    front: NDArray[np.int32],
    out: NDArray[np.int64],
) -> int:
    """The first cycle: D++'s window search alone, on window-sized scratch arrays.

    Nothing is learned yet, so h is the octile distance and the map-sized
    arrays are not touched but for the robot's OLD mark: the first move costs
    a window search and a few fresh pages whatever the map's size.  The
    scratch holds the window and the ring of cells around it, from
    ``(out[8], out[9])``, ``out[10]`` tiles a row.  Writes ``out`` as
    :func:`dppm_cycle` and returns ``MOVE``, ``GOAL`` or ``UNREACHABLE``.
    """
    h, w = knowledge.shape
    tw = (w + TILE_MASK) >> TILE_BITS
    ox, oy = max(0, rx - r - 1), max(0, ry - r - 1)
    ex, ey = min(w, rx + r + 2) - ox, min(h, ry + r + 2) - oy
    tn = (ex + TILE_MASK) >> TILE_BITS
    sstamp[:] = 0
    old[node_of(rx, ry, tw)] = 1  # the robot's cell is visited: OLD
    n_closed, n_front, goal_next = window_search(
        knowledge,
        rx,
        ry,
        gx,
        gy,
        r,
        diagonal,
        cap,
        sg,
        sg,  # not written: the first cycle keeps the deep order
        sparent,
        sstamp,
        wbins,
        closed,
        front,
        1,
        ox,
        oy,
        tn,
        ex,
        ey,
        sg,  # not read: the first cycle keeps the deep order
    )
    out[4] = n_closed
    out[5] = 0
    out[8], out[9], out[10] = ox, oy, tn
    if goal_next:
        wp = node_of(gx - ox, gy - oy, tn)
        code = GOAL
    else:
        if n_front == 0:
            return UNREACHABLE
        wp = -1
        best_f = INF
        best_old = np.int64(2)
        best_g = -1.0
        for i in range(n_front):
            v = front[i]
            vx, vy = cell_of(v, tn)
            f = sg[v] + octile(vx + ox, vy + oy, gx, gy, diagonal)
            o = np.int64(old[node_of(vx + ox, vy + oy, tw)])
            if preferred(f, o, sg[v], best_f, best_old, best_g):
                wp, best_f, best_old, best_g = v, f, o, sg[v]
        code = MOVE
    x, y = cell_of(first_step(sparent, wp), tn)
    out[0], out[1] = x + ox, y + oy
    x, y = cell_of(wp, tn)
    out[2], out[3] = x + ox, y + oy
    return code


@njit(cache=True)
def dppm_cycle(
    knowledge: NDArray[np.uint8],
    hl: NDArray[np.float64],
    old: NDArray[np.uint8],
    rx: int,
    ry: int,
    gx: int,
    gy: int,
    r: int,
    diagonal: bool,
    cap: int,
    deep_cap: int,
    extend: bool,
    memory: int,
    rise: float,
    g: NDArray[np.float64],
    sec: NDArray[np.float64],
    parent: NDArray[np.int32],
    stamp: NDArray[np.int32],
    wbins: NDArray[np.int32],
    closed: NDArray[np.int32],
    front: NDArray[np.int32],
    genbox: NDArray[np.int64],
    hsave: NDArray[np.float64],
    hf: NDArray[np.float64],
    ak: NDArray[np.float64],
    an: NDArray[np.int32],
    lbins: NDArray[np.int32],
    out: NDArray[np.int64],
    ties: int = TIE_DEEP,
) -> int:
    """One D++M search cycle for a robot at (rx, ry).

    A new search (``out[5] == 0``) closes at most ``cap`` cells.  If its best
    frontier cell's f exceeds the robot's h by more than ``rise`` (the robot
    is in a heuristic depression), it is carried over instead of acted on:
    the next cycles go on with it (same generation, closed cells and
    frontier; the caller checks that the robot and its knowledge are as they
    were), ``cap`` more cells each, until it reaches the goal or has closed
    ``deep_cap`` cells.

    Writes ``out = [move_x, move_y, waypoint_x, waypoint_y, cells_closed,
    carried, n_closed_total, n_front]`` (``cells_closed``: this cycle's
    expansions) and returns ``MOVE``, ``GOAL`` (the goal is the WAYPOINT: the
    path to it is in ``parent``), ``UNREACHABLE`` (the search closed the
    robot's whole component) or ``CARRY`` (the search goes on next cycle).
    ``ties``: :data:`TIE_DEEP`, :data:`TIE_STRAIGHT` or :data:`TIE_FAN`, as
    ``DPlusPlusM(ties=...)`` (:func:`preferred_straight` where the straight order applies).
    """
    w = knowledge.shape[1]
    tw = (w + TILE_MASK) >> TILE_BITS
    s = node_of(rx, ry, tw)
    carried = out[5] != 0
    out[5] = 0
    if not carried:
        old[s] = 1  # the robot's cell is visited: OLD
        genbox[0] += 1
        gen = genbox[0]
        n_closed, n_front, goal_next = window_search(
            knowledge,
            rx,
            ry,
            gx,
            gy,
            r,
            diagonal,
            cap,
            g,
            sec,
            parent,
            stamp,
            wbins,
            closed,
            front,
            gen,
            0,
            0,
            tw,
            w,
            knowledge.shape[0],
            hl,
            ties,
        )
        n_heap = 0
        if not goal_next and extend and n_front > 0 and n_closed < cap:
            n_closed, n_heap, goal_next = astar_extend(
                knowledge,
                hl,
                gx,
                gy,
                diagonal,
                cap,
                n_closed,
                front,
                n_front,
                0,
                g,
                sec,
                parent,
                stamp,
                ak,
                an,
                closed,
                gen,
                ties,
            )
            n_front = collect_front(an, n_heap, stamp, gen, front)
        out[4] = n_closed
    else:
        gen = genbox[0]
        before = out[6]
        n_closed, n_heap, goal_next = astar_extend(
            knowledge,
            hl,
            gx,
            gy,
            diagonal,
            min(before + cap, deep_cap),
            before,
            front,
            0,
            out[7],
            g,
            sec,
            parent,
            stamp,
            ak,
            an,
            closed,
            gen,
            ties,
        )
        out[4] = n_closed - before
        if not goal_next and n_heap > 0 and n_closed < deep_cap:
            out[5] = 1  # the depression is why it was carried: on to deep_cap
            out[6] = n_closed
            out[7] = n_heap
            return CARRY
        n_front = collect_front(an, n_heap, stamp, gen, front)
    if goal_next:
        wp = node_of(gx, gy, tw)
        code = GOAL
    else:
        if n_front == 0:
            return UNREACHABLE
        # the WAYPOINT: least g + h; ties NEW first, then the larger g
        wp = -1
        best_f = INF
        best_old = np.int64(2)
        best_g = -1.0
        for i in range(n_front):
            v = front[i]
            f = g[v] + _hv(hl, v, tw, gx, gy, diagonal)
            o = np.int64(old[v])
            st = ties != TIE_DEEP and _straight_at(ties, hl, v, tw, gx, gy, diagonal)
            second = sec[v] if st else g[v]
            if (
                preferred_straight(f, o, second, best_f, best_old, best_g)
                if st
                else preferred(f, o, second, best_f, best_old, best_g)
            ):
                wp, best_f, best_old, best_g = v, f, o, second
        if n_heap > 0 and n_closed < deep_cap and best_f > _hv(hl, s, tw, gx, gy, diagonal) + rise:
            out[5] = 1
            out[6] = n_closed
            out[7] = n_heap
            return CARRY
        if memory == UPDATE_RTAA:
            rtaa_update(hl, gx, gy, diagonal, tw, closed, n_closed, g, best_f)
        elif memory == UPDATE_LSS:
            learn(
                knowledge,
                hl,
                gx,
                gy,
                diagonal,
                closed,
                n_closed,
                front,
                n_front,
                stamp,
                gen,
                hsave,
                hf,
                lbins,
            )
        code = MOVE
    out[0], out[1] = cell_of(first_step(parent, wp), tw)
    out[2], out[3] = cell_of(wp, tw)
    return code


_warm = False  # whether this process has run warm_kernels


def warm_kernels() -> None:
    """Compile (or load from numba's cache) every kernel D++M calls, once a process.

    The planner's first ``reset`` calls it (making a planner compiles
    nothing), and so does D++M's warm-up problem
    (:data:`~dplusplus.planners.warmup.PLANNER_WARMERS`), which a timed caller
    runs before its clock (``prepare``): so no first call of a kernel that
    only later cycles use (the search beyond the first, the flood, the path
    tracing) lands in a timed cycle.
    """
    global _warm
    if _warm:
        return
    _warm = True
    from ..world.grid import UNKNOWN

    knowledge = np.full((5, 6), UNKNOWN, dtype=np.uint8)
    knowledge[0:4, 2] = BLOCKED
    for update in UPDATES:
        p = DPlusPlusM(1, budget=16, update=update)
        p.reset(6, 5, (0, 0), (5, 0))
        for robot in ((0, 0), (1, 1)):  # the first cycle, then a search beyond the range
            p.decide(knowledge, robot)
    fmark = lazy_zeros(30, np.int32)
    fq = lazy_zeros(30, np.int32)
    fs = np.zeros(4, dtype=np.int64)
    flood_start(fmark, fq, fs, 0, 0, 6)
    flood_step(knowledge, fmark, fq, fs, 5, 0, True, 4)
    p._out[5] = 0
    p._goal_step(knowledge, 4)
    trace_nodes(p._parent, p._node((0, 0)), p._tw, 0, 0)
    # goal_repair's kernels, on the arrays its planner makes
    dist = lazy_zeros(p._nodes, np.float64)
    bstamp = lazy_zeros(p._nodes, np.int32)
    bins = lazy_zeros(3 * p._nodes, np.int32)
    order = lazy_zeros(p._nodes, np.int32)
    bs = np.zeros(7, dtype=np.int64)
    rs = np.zeros(6, dtype=np.int64)
    goal_repair_search(knowledge, p._hl, dist, bstamp, bins, bs, order, rs, 5, 0, True, 64)
    cells = np.zeros(1, dtype=np.int64)
    goal_repair_level(cells, cells, dist, bstamp, bs, rs, p._tw)
    goal_repair_start(dist, bs, order, rs, 1.0)
    goal_repair_search(knowledge, p._hl, dist, bstamp, bins, bs, order, rs, 5, 0, True, 64)
    warm_follow()


class DPlusPlusM(PlannerBase):
    """D++M: D++'s window search with a learned cost-to-goal and a hard budget.

    Parameters
    ----------
    range : int
        R, the half-width of the DETECTIVE RANGE (as D++'s ``detective_range``).
    budget : int
        Most cells expanded in one cycle, all searches included (>= 8; ``budget`` x
        ``carry`` at most :data:`MAX_CARRIED`).
    connectivity : {8, 4}
        Moves searched (4 for a robot that only drives along the axes).
    extend : bool
        Spend the budget the window search leaves on an A* beyond the range
        (:func:`astar_extend`); off, each search is the window alone.
    follow : bool
        Drive the whole path to the WAYPOINT before searching again (while it
        stays legal on the knowledge), as LSS-LRTA* does; off, every cycle
        searches, as D++ does.
    memory : bool
        Learn h (default).  Off, h stays the octile distance: for measuring
        what the memory contributes only - the planner is then not complete
        (it can circle in a dead end until the step limit).
    carry : int
        Most cycles one search may run (>= 1; 1: never carried over).  A
        search that finds the robot in a heuristic depression (its best
        frontier f above the robot's h by more than ``rise``) is carried
        over: the robot waits while it goes on, the search's share of the
        budget a cycle, until it reaches the goal or has closed ``carry``
        times a cycle's cells.
    rise : float, optional
        The rise of h that carries a search over; default half the range R.
    update : {"rtaa", "lss"}
        How h is learned: RTAA*'s ``h(s) = f* - g(s)`` over the closed cells
        (default: one pass, :func:`rtaa_update`) or LSS-LRTA*'s Dijkstra from
        the frontier (tighter, a second search per cycle: :func:`learn`).
    goal_search : bool
        Spend the budget a cycle leaves (path following, a short search) on
        a Dijkstra from the goal carried over between cycles, which raises h
        to the freespace distance on the knowledge (:func:`goal_search`;
        with ``memory`` only).
    goal_share : float
        The part (0 to 1) of the search's share of the budget that a
        path-following cycle, which searches nothing else, gives the goal
        search; default all of it, so that a pass spans few cycles.
    spare_reserve : bool
        Give the goal search also the part of the flood's reserve that the
        flood did not use this cycle (all of it while no flood runs); the
        cycle still closes at most ``budget`` cells.
    goal_skip : bool
        Start no new goal-search pass while no obstacle has been learned since
        the last one began: it would write the values of the last one again
        (the ``changed`` cells of :meth:`decide` tell; without them every
        pass is run).
    goal_rest : float
        While the robot follows a path to the goal, the goal search rests if
        the last whole pass closed at most ``goal_rest`` x ``budget`` cells:
        h decides nothing on that path, and when it breaks a pass brings h
        up to date within about that many cycles.  0: never rests.
    goal_repair : bool
        Begin a pass after obstacles were learned not at the goal but just below the
        least goal distance at which one was learned (:func:`goal_repair_start`): the
        cells nearer the goal keep their distances, so a pass reaches the robot's
        region in fewer cycles.  A cell known blocked that becomes free again, or
        changes not given to :meth:`decide`, bring a full pass.
    ties : {"deep", "straight", "fan", "start"}
        How the search chooses among equally good cells.  ``"deep"``
        (default): the larger g first, so paths run diagonally first.
        ``"straight"``: the A*'s OPEN cells of equal g + h go first by the
        larger count of steps plus straight steps, the WAYPOINT likewise, and
        of two equal paths into a cell the one whose last step is diagonal, so
        that paths run straight first and diagonally last.  ``"fan"``: the
        straight order at cells whose h is still the octile distance (no
        obstacle known between them and the goal, so the fan of cells between
        the straight and the diagonal line is equally short), the deep order
        at the others.  ``"start"``: the straight order until the robot first
        stands on a cell whose h exceeds its octile distance (an obstacle has
        lengthened its way to the goal), the deep order from then on.  The
        first cycle, D++'s window search, is the same in all.

    """

    name = "dppm"

    def __init__(
        self,
        range: int = 10,  # noqa: A002 - the paper's R, the keyword users pass
        *,
        budget: int = DEFAULT_BUDGET,
        connectivity: int = 8,
        extend: bool = True,
        follow: bool = True,
        memory: bool = True,
        carry: int = DEFAULT_CARRY,
        rise: float | None = None,
        update: str = "rtaa",
        goal_search: bool = True,
        goal_share: float = 1.0,
        spare_reserve: bool = True,
        goal_skip: bool = True,
        goal_rest: float = 16.0,
        goal_repair: bool = False,
        ties: str = "deep",
        detective_range: int | None = None,
    ):
        if detective_range is not None:
            range = detective_range  # noqa: A001
        range = check_int(range, "range", 1)  # noqa: A001
        budget = check_int(budget, "budget", 8, MAX_CARRIED)
        if connectivity not in (4, 8):
            raise InputError(f"connectivity must be 4 or 8, got {connectivity!r}")
        carry = check_int(carry, "carry", 1)
        if budget * carry > MAX_CARRIED:
            raise InputError(
                f"budget x carry must be at most {MAX_CARRIED:,} cells (the work arrays hold "
                f"that many), got {budget:,} x {carry:,}"
            )
        extend, follow = check_bool(extend, "extend"), check_bool(follow, "follow")
        memory, goal_search = check_bool(memory, "memory"), check_bool(goal_search, "goal_search")
        goal_skip = check_bool(goal_skip, "goal_skip")
        if not goal_rest >= 0:
            raise InputError(f"goal_rest must be >= 0, got {goal_rest!r}")
        if rise is not None and not rise >= 0:
            raise InputError(f"rise must be >= 0, got {rise!r}")
        if not 0 <= goal_share <= 1:
            raise InputError(f"goal_share must be between 0 and 1, got {goal_share!r}")
        if ties not in TIES:
            raise InputError(f"ties must be one of {sorted(TIES)}, got {ties!r}")
        if update not in UPDATES:
            raise InputError(f"update must be one of {sorted(UPDATES)}, got {update!r}")
        self.detective_range = int(range)
        self.budget = int(budget)
        self.connectivity = int(connectivity)
        self.extend = bool(extend)
        self.follow = bool(follow)
        self.memory = bool(memory)
        self.update = update
        self.carry = int(carry)
        self.goal_search = bool(goal_search)
        self.goal_share = float(goal_share)
        self.spare_reserve = bool(spare_reserve)
        self.goal_skip = goal_skip
        self.goal_rest = float(goal_rest)
        self.goal_repair = check_bool(goal_repair, "goal_repair")
        self.ties = ties
        self._ties = TIES.index(ties)  # TIE_DEEP ... TIE_START; "start" is resolved per cycle
        self.rise = float(self.detective_range / 2 if rise is None else rise)
        self._update = UPDATES[update] if self.memory else UPDATE_NONE
        self.goal: Cell = (0, 0)
        self._shape = (1, 1)
        self._tw = self._th = 1
        self._hl = np.zeros(TILE * TILE, dtype=np.float64)
        self._old = np.zeros(TILE * TILE, dtype=np.uint8)
        # The work arrays depend on the budget and the range only, not on the
        # map: made once here, so that reset (and the first move) does not pay for them.
        cap = self.budget - self.reserve
        self._cap = cap
        self._follow_quota = int(cap * self.goal_share)
        side = 2 * self.detective_range + 1
        deep = cap * self.carry  # a carried-over search's cells
        self._deep_cap = deep
        n_front = 8 * deep + 16  # a search's frontier: at most 8 cells per expansion
        self._wbins = np.empty(3 * (side * side + 1), dtype=np.int32)  # the range, and the goal
        self._closed = np.empty(deep, dtype=np.int32)
        self._front = np.empty(n_front, dtype=np.int32)
        self._hsave = np.empty(deep, dtype=np.float64)
        self._hf = np.empty(n_front, dtype=np.float64)
        self._ak = np.empty(n_front + 8 * deep, dtype=np.float64)
        self._an = np.empty(n_front + 8 * deep, dtype=np.int32)
        self._lbins = np.empty(3 * (deep + n_front), dtype=np.int32)
        # the first cycle's scratch: the range and the ring around it, tiled as node_of
        tiles = (side + 2 + TILE_MASK) >> TILE_BITS
        self._sg = np.zeros(tiles * tiles * TILE * TILE, dtype=np.float64)
        self._sparent = np.zeros(tiles * tiles * TILE * TILE, dtype=np.int32)
        self._sstamp = np.zeros(tiles * tiles * TILE * TILE, dtype=np.int32)

    @property
    def reserve(self) -> int:
        """Expansions of every cycle kept for the flood fill that proves unreachability."""
        return max(1, self.budget // 4)

    def reset(self, width: int, height: int, start: Cell, goal: Cell) -> None:
        """Start a run: every cell NEW with h unlearned, the searches' node arrays lazily zeroed.

        Parameters
        ----------
        width, height : int
            The map's size in cells.
        start, goal : Cell
            The robot's first cell (it sets when the flood fill first starts) and the GOAL.
        """
        warm_kernels()  # once a process; the warm-up (``prepare``) runs it before a clock
        self.goal = (int(goal[0]), int(goal[1]))
        self._shape = (height, width)
        self._tw = (width + TILE_MASK) >> TILE_BITS
        self._th = (height + TILE_MASK) >> TILE_BITS
        n = self._th * self._tw * TILE * TILE  # nodes: whole tiles (node_of)
        # One lazily zeroed map for the per-node arrays: a 4096 x 4096 map costs
        # nothing until the searches touch it, and one mmap call, not five.
        nodes = lazy_zeros(n * 33, np.uint8)  # 8 + 8 + 8 + 4 + 4 + 1 bytes a node
        self._hl = nodes[: 8 * n].view(np.float64)
        self._g = nodes[8 * n : 16 * n].view(np.float64)
        self._sec = nodes[16 * n : 24 * n].view(np.float64)  # the tie key of ties="straight" and "fan"
        self._parent = nodes[24 * n : 28 * n].view(np.int32)
        self._stamp = nodes[28 * n : 32 * n].view(np.int32)
        self._old = nodes[32 * n :]
        self._r = min(self.detective_range, max(width, height))
        self._carry_from: Cell | None = None  # where the robot waits for a carried search
        self._no_carry_until = 0
        self._genbox = np.zeros(1, dtype=np.int64)
        self._out = np.zeros(11, dtype=np.int64)
        # the flood's arrays (row-major), made when it starts
        self._fmark: np.ndarray | None = None
        self._fq: np.ndarray | None = None
        self._fs = np.zeros(4, dtype=np.int64)
        # the goal search's arrays (per node, as h), made when it starts
        self._bdist: np.ndarray | None = None
        self._bs = np.zeros(7, dtype=np.int64)
        # goal_repair: the closing order, the repair's state (goal_repair_start), the
        # least distance at which an obstacle was learned since the pass began, whether
        # a full pass is due, and the cells ever learned blocked
        self._border: np.ndarray | None = None
        self._rs = np.zeros(6, dtype=np.int64)
        self._news_level = INF
        self._news_full = False
        self._ever_blocked: np.ndarray | None = None
        # whether an obstacle was learned since the goal search's pass began (a new
        # pass on unchanged obstacles would write the values of the last one again)
        self._obstacle_news = True
        self._pass_cells = 0  # cells the goal search's pass has closed so far
        self._last_pass = -1  # cells of the last pass that ended (-1: none yet)
        self._nodes = n
        diag = self.connectivity == 8
        # The flood starts once the run has taken this many cycles (doubled each
        # time a flood reaches the goal through cells not known yet).
        self._trigger = 2 * int(octile(start[0], start[1], goal[0], goal[1], diag)) + 4 * self._r + 16
        self._cycles = 0
        self._in_fan = True  # ties="start": no obstacle has lengthened the robot's way yet
        self._goal_path = PathFollower(horizon="cells", allow_unknown=True)
        self._path = PathFollower(horizon="path", allow_unknown=True)
        self._target: Cell | None = None

    def decide(self, knowledge: np.ndarray, robot: Cell, changed: np.ndarray | None = None) -> Decision:
        """One D++M cycle within the hard budget: follow a known path, or search, learn and pick a WAYPOINT.

        Parameters
        ----------
        knowledge : numpy.ndarray
            The robot's ``(height, width)`` map of FREE, BLOCKED and UNKNOWN cells.
        robot : Cell
            The robot's cell, never the goal.
        changed : numpy.ndarray or None
            The ``(k, 2)`` cells the last reading changed (None: unknown which); a new
            obstacle among them lets the goal search start a new pass.

        Returns
        -------
        Decision
            The next move with the cells closed and the WAYPOINT; WAIT while a search is
            carried over; UNREACHABLE when the flood fill closes the robot's component
            without the goal.
        """
        w = knowledge.shape[1]
        check_decide_call(knowledge, robot, self._shape)
        self._cycles += 1
        diag = self.connectivity == 8
        if not self._obstacle_news:
            self._obstacle_news = changed is None or bool(
                len(changed) and (knowledge[changed[:, 1], changed[:, 0]] == BLOCKED).any()
            )
        if self.goal_repair:
            self._repair_news(knowledge, changed)
        # the flood fill carried over between cycles (see the module docstring)
        if self._fs[0] == 0 and self._cycles >= self._trigger:
            if self._fmark is None or self._fq is None:  # made together, on the first flood
                h = knowledge.shape[0]
                self._fmark = lazy_zeros(w * h, np.int32)
                self._fq = lazy_zeros(w * h, np.int32)
            flood_start(self._fmark, self._fq, self._fs, robot[0], robot[1], w)
        flooded = result = 0
        if self._fs[0] and self._fmark is not None and self._fq is not None:  # a flood is on
            flooded, result = flood_step(
                knowledge, self._fmark, self._fq, self._fs, self.goal[0], self.goal[1], diag, self.reserve
            )
        if result == 2:
            return Decision(move=None, status=Status.UNREACHABLE, closed=int(flooded))
        if result == 1:
            self._trigger = 2 * self._cycles
        move = self._goal_path.next_move(knowledge, robot)
        if move is not None:
            # A path to the goal is known: h decides nothing while it holds (goal_rest)
            quota = 0 if self._may_rest() else self._follow_quota + self._spare(flooded)
            work = int(flooded) + self._goal_step(knowledge, quota)
            return Decision(move=move, closed=work, waypoint=self.goal)
        self._goal_path.clear()
        move = self._path.next_move(knowledge, robot)
        if move is not None:
            work = int(flooded) + self._goal_step(knowledge, self._follow_quota + self._spare(flooded))
            return Decision(move=move, closed=work, waypoint=self._target)
        self._path.clear()
        out = self._out
        robot = (int(robot[0]), int(robot[1]))
        if out[5] and (robot != self._carry_from or (changed is not None and len(changed))):
            # The carried search is stale: the robot was moved, or its knowledge
            # changed (a moving object).  Drop it, and search afresh without
            # carrying for a while, so that a busy view cannot keep the robot waiting.
            out[5] = 0
            self._no_carry_until = self._cycles + 2 * self._r
        if self._cycles == 1:  # a first move that costs a window search, as D++'s
            return self._first(knowledge, robot, int(flooded))
        may_carry = self.extend and self._cycles >= self._no_carry_until
        ties = self._ties
        if ties == TIE_START:
            # straight while the robot's h is still its octile distance (it has met no
            # obstacle that lengthens its way); deep from then on.  Never while a search
            # is carried over: its heap's keys are of one order.
            if self._in_fan and not out[5]:
                octile_r = octile(robot[0], robot[1], self.goal[0], self.goal[1], diag)
                self._in_fan = bool(self._hl[self._node(robot)] <= octile_r + TIE_TOL)
            ties = TIE_STRAIGHT if self._in_fan else TIE_DEEP
        code = dppm_cycle(
            knowledge,
            self._hl,
            self._old,
            robot[0],
            robot[1],
            self.goal[0],
            self.goal[1],
            self._r,
            diag,
            self._cap,
            self._deep_cap,
            self.extend,
            self._update,
            self.rise if may_carry else INF,
            self._g,
            self._sec,
            self._parent,
            self._stamp,
            self._wbins,
            self._closed,
            self._front,
            self._genbox,
            self._hsave,
            self._hf,
            self._ak,
            self._an,
            self._lbins,
            out,
            ties,
        )
        if code == CARRY:
            self._carry_from = robot
            return Decision(
                move=None, status=Status.WAIT, closed=int(out[4]) + int(flooded), range_used=self._r
            )
        move_x, move_y, wp_x, wp_y, n_closed = out[:5].tolist()
        work = n_closed + int(flooded)
        if code == UNREACHABLE:
            return Decision(move=None, status=Status.UNREACHABLE, closed=work)
        if not (code == GOAL and self._may_rest()):
            work += self._goal_step(knowledge, self._cap - n_closed + self._spare(flooded))
        if code == GOAL:
            # Keep to the path to the goal while it stays clear, as D++ does.
            self._goal_path.start(trace_nodes(self._parent, self._node(self.goal), self._tw, 0, 0))
        elif self.follow:
            self._target = (wp_x, wp_y)
            self._path.start(trace_nodes(self._parent, self._node((wp_x, wp_y)), self._tw, 0, 0))
        return Decision(move=(move_x, move_y), closed=work, range_used=self._r, waypoint=(wp_x, wp_y))

    def _may_rest(self) -> bool:
        """Whether the goal search may rest while the robot follows a path to the goal.

        On that path h decides nothing.  It rests only where a whole pass takes at most
        ``goal_rest`` cycles of the budget, so that when the path breaks, h is a
        Dijkstra distance on the knowledge again within about that many cycles."""
        return 0 <= self._last_pass <= self.goal_rest * self.budget

    def _spare(self, flooded: int) -> int:
        """The flood's reserve this cycle's flood left unused (all of it while no
        flood runs): the goal search may spend it, within the budget."""
        return self.reserve - int(flooded) if self.spare_reserve else 0

    def _goal_step(self, knowledge: np.ndarray, quota: int) -> int:
        """Run the goal search (:func:`goal_search`) for up to ``quota`` cells;
        returns the cells expanded.  Not while a search is carried over: its
        OPEN list is keyed on the h it started with."""
        if not (self.goal_search and self._update != UPDATE_NONE) or quota <= 0 or self._out[5]:
            return 0
        if self._bs[6] == 0 and self._rs[0] == 0:  # the last pass is over (or none began)
            if self.goal_skip and not self._obstacle_news and self._bs[0] > 0:
                return 0  # it would repeat the last pass: no obstacle learned since it began
            self._obstacle_news = False
            if self.goal_repair and self._bdist is not None and self._border is not None:
                if not self._news_full and self._rs[3] > 0 and self._news_level < INF:
                    goal_repair_start(self._bdist, self._bs, self._border, self._rs, self._news_level)
                elif not self._news_full and self._rs[3] > 0 and self.goal_skip:
                    return 0  # the obstacles learned touch no distance of the last pass
                self._news_level, self._news_full = INF, False
        if self._bdist is None:
            n = self._nodes
            self._bdist = lazy_zeros(n, np.float64)
            self._bstamp = lazy_zeros(n, np.int32)
            self._bbins = lazy_zeros(3 * n, np.int32)  # a bucket holds a node at most once
            self._border = lazy_zeros(n, np.int32)
        diag = self.connectivity == 8
        if self.goal_repair and self._border is not None and self._may_restart():
            goal_repair_start(self._bdist, self._bs, self._border, self._rs, self._news_level)
            self._news_level = INF
        if self.goal_repair and self._border is not None:
            done = int(
                goal_repair_search(
                    knowledge,
                    self._hl,
                    self._bdist,
                    self._bstamp,
                    self._bbins,
                    self._bs,
                    self._border,
                    self._rs,
                    self.goal[0],
                    self.goal[1],
                    diag,
                    quota,
                )
            )
        else:
            done = int(
                goal_search(
                    knowledge,
                    self._hl,
                    self._bdist,
                    self._bstamp,
                    self._bbins,
                    self._bs,
                    self.goal[0],
                    self.goal[1],
                    diag,
                    quota,
                )
            )
        self._pass_cells += done
        if self._bs[6] == 0 and self._rs[0] == 0:  # the pass ended
            self._last_pass, self._pass_cells = self._pass_cells, 0
        return done

    def _may_restart(self) -> bool:
        """goal_repair: whether the pass under way may begin again below the obstacles
        learned since it began (nearer the goal than the cells it re-derives).

        Only where the distances it would keep and seed from are of this pass or kept by
        it: below the bucket it has reached and, in a repair pass, below its kept level
        (cells above that level it has not reached yet hold older distances)."""
        if self._news_full or self._news_level == INF or self._rs[0] != 0:
            return False
        if self._bs[6] == 0:  # no pass under way
            return False
        new = max(0, int(self._news_level - SQRT2) - 2) + 2
        limit = int(self._bs[1]) if self._rs[5] == self._bs[0] else min(int(self._bs[1]), int(self._rs[4]))
        return new <= limit

    def _repair_news(self, knowledge: np.ndarray, changed: np.ndarray | None) -> None:
        """goal_repair: lower the level the next pass repairs from to the least goal
        distance of the cells learned blocked this cycle, or make it a full pass."""
        if changed is None:
            self._news_full = True
            return
        if not len(changed):
            return
        if self._ever_blocked is None:
            self._ever_blocked = lazy_zeros(knowledge.size, np.uint8)
        xs, ys = changed[:, 0].astype(np.int64), changed[:, 1].astype(np.int64)
        now = knowledge[ys, xs] == BLOCKED
        flat = ys * knowledge.shape[1] + xs
        freed = bool((self._ever_blocked[flat[~now]] != 0).any())
        self._ever_blocked[flat[now]] = 1  # before any pass too: a later pass's seeds hold them
        if self._bdist is None:
            return  # no pass has begun: the first is a full one
        if freed:
            self._news_full = True  # a cell is free again: distances may shrink
        if now.any():
            level = goal_repair_level(
                xs[now], ys[now], self._bdist, self._bstamp, self._bs, self._rs, self._tw
            )
            self._news_level = min(self._news_level, float(level))

    def _first(self, knowledge: np.ndarray, robot: Cell, flooded: int) -> Decision:
        """The first cycle (:func:`first_cycle`): its WAYPOINT saw the window only, so
        its path is not kept, but a path to the goal is."""
        out = self._out
        code = first_cycle(
            knowledge,
            self._old,
            robot[0],
            robot[1],
            self.goal[0],
            self.goal[1],
            self._r,
            self.connectivity == 8,
            self._cap,
            self._sg,
            self._sparent,
            self._sstamp,
            self._wbins,
            self._closed,
            self._front,
            out,
        )
        move_x, move_y, wp_x, wp_y, n_closed = out[:5].tolist()
        work = n_closed + flooded
        if code == UNREACHABLE:
            return Decision(move=None, status=Status.UNREACHABLE, closed=work)
        if code == GOAL:
            ox, oy, tn = out[8:11].tolist()
            goal = int(node_of(self.goal[0] - ox, self.goal[1] - oy, tn))
            self._goal_path.start(trace_nodes(self._sparent, goal, tn, ox, oy))
        return Decision(move=(move_x, move_y), closed=work, range_used=self._r, waypoint=(wp_x, wp_y))

    def _node(self, cell: Cell) -> int:
        return int(node_of(cell[0], cell[1], self._tw))

    def _untile(self, a: np.ndarray) -> np.ndarray:
        """A per-node array as its ``(height, width)`` map."""
        h, w = self._shape
        t = a.reshape(self._th, self._tw, TILE, TILE).transpose(0, 2, 1, 3)
        return t.reshape(self._th * TILE, self._tw * TILE)[:h, :w]

    @property
    def h(self) -> np.ndarray:
        """The learned h as a ``(height, width)`` copy; 0 where nothing was learned
        yet (the octile distance holds there)."""
        return self._untile(self._hl).copy()

    @property
    def old_mask(self) -> np.ndarray:
        """Boolean ``(height, width)`` map of the OLD cells (those the robot stood on)."""
        return self._untile(self._old).astype(bool)
