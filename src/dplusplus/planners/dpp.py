"""D++: Dijkstra inside a DETECTIVE RANGE, NEW/OLD cells, and a WAYPOINT.

This module follows the cycle of the paper's Fig. 4 (P.-Y. Cheng et al.,
"Navigation of mobile robot by using D++ algorithm"):

* Step 1  - every cell is NEW (:meth:`DPlusPlus.reset`).
* Step 2  - clear the OPEN, CLOSE and SELECT lists; the robot's own cell is
  OLD (it is visited), so it is never a WAYPOINT.
* Steps 3-7 - Dijkstra from the robot with the costs of Eq. (1), never leaving
  the DETECTIVE RANGE (a square window of half-width R centred on the robot);
  every closed NEW cell goes to the SELECT list (Step 6).
* Step 8  - if SELECT is empty (and the goal was not closed), widen the range
  to the smallest R' > R whose search closes a NEW cell or the goal.  If the
  window already holds every cell the robot can reach, the goal is
  unreachable.
* Step 9  - the WAYPOINT is the SELECT cell nearest the GOAL by Eq. (2)
  (ties: lower path cost, then lower (y, x)); if the goal was closed, the goal
  is the WAYPOINT.
* Step 10 - trace the parents from the WAYPOINT back to the robot; the first
  cell of that path is the next move.
* Step 11 - every cell closed in this cycle becomes OLD; the range goes back
  to its set value.  (Step 12, "at the goal?", is the simulator's loop.)

One addition the paper does not need to state: once a cycle makes the goal
the WAYPOINT, the robot keeps to the path traced to it until a cell of that
path turns out blocked (:meth:`DPlusPlus._follow_goal_path` says why); those
cycles search nothing and report ``closed = 0``, ``range_used = 0``.

Decisions are ``Status.MOVE`` or ``Status.UNREACHABLE`` (Step 8 found no
window that closes a NEW cell or the goal).

The search runs over the robot's knowledge with the freespace assumption:
unknown cells are searched as free.  With ``mark_old="observed"`` only cells
the robot has observed become OLD.

Widening (Step 8) uses a galloping search: R+1, R+2, R+4, ... until a window
succeeds, then bisection between the last failure and the first success.  A
window closes a superset of what any smaller window closes, so success is
monotone in R' and this finds exactly the R' of the simple R' = R+1 loop
(``widening="linear"``) at a cost of O(R'^2 log^2 R') instead of O(R'^3).
"""

from __future__ import annotations

import mmap
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from ..errors import InputError, check_int
from ..world.grid import UNKNOWN
from .base import Cell, Decision, PlannerBase, SearchView, check_decide_call
from .codes import MOVE, NEED_CAPACITY, UNREACHABLE, to_status
from .follow import PathFollower
from .kernel import MODE_DIJKSTRA, SearchArrays, Workspace, build_codes, grid_search, next_gen, trace_path

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from .kernel.queues import Int

NEW = 0
OLD = 1

# The NEW/OLD status of cell (x, y) is ``status[y >> TILE_BITS, x >> TILE_BITS,
# y & TILE_MASK, x & TILE_MASK]``: 64 x 64 tiles of one 4 KiB page each, so a
# DETECTIVE RANGE touches a few pages whatever the map's width (row-major, a
# 4096-wide map would touch a page per window row).
TILE_BITS = 6
TILE = 1 << TILE_BITS
TILE_MASK = TILE - 1


@njit(cache=True)
def tile_index(x: int, y: int) -> tuple[np.uint64, np.uint64, int, int]:
    """The index of cell (x, y) in the tiled status array; the cell must be on
    the map (>= 0: a negative one would index far outside, unchecked).

    The two tile indices are unsigned, so numba skips the negative-index
    wraparound for them, a large part of a window scan's time.
    """
    return np.uint64(y >> TILE_BITS), np.uint64(x >> TILE_BITS), y & TILE_MASK, x & TILE_MASK


def new_status(width: int, height: int) -> np.ndarray:
    """Step 1: every cell NEW, as tiles in an anonymous memory map.

    The OS hands out its zero (NEW) pages on first touch, so making the array
    costs the same for any map size, and the pages the robot never comes near
    are never made.  (``np.zeros`` may instead clear all of it up front, when
    the allocator reuses freed memory.)
    """
    th = (height + TILE_MASK) >> TILE_BITS
    tw = (width + TILE_MASK) >> TILE_BITS
    # Private: a forked copy of the planner must not share its NEW/OLD map.
    buf = mmap.mmap(
        -1,
        th * tw * TILE * TILE,
        flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS,
        prot=mmap.PROT_READ | mmap.PROT_WRITE,
    )
    return np.frombuffer(buf, dtype=np.uint8).reshape(th, tw, TILE, TILE)


def status_mask(status: np.ndarray, width: int, height: int, value: int) -> np.ndarray:
    """Boolean ``(height, width)`` map of the cells whose tiled status is ``value``.

    Converted one row of tiles at a time, so no second map-sized copy of the
    status is made.
    """
    th, tw = status.shape[:2]
    out = np.empty((th * TILE, tw * TILE), dtype=bool)
    for ty in range(th):
        row = status[ty].transpose(1, 0, 2).reshape(TILE, tw * TILE)
        np.equal(row, value, out=out[ty * TILE : (ty + 1) * TILE])
    return out[:height, :width]


WIDENINGS = ("gallop", "linear")
MARK_OLD = ("closed", "observed")


@njit(cache=True)
def detective_window(rx: int, ry: int, r: int, w: int, h: int) -> tuple[int, int, int, int]:
    """The DETECTIVE RANGE of half-width ``r`` around the robot, clipped to the map."""
    return max(0, rx - r), max(0, ry - r), min(w - 1, rx + r), min(h - 1, ry + r)


@njit(cache=True)
def search_detective_range(
    knowledge: NDArray[np.uint8],
    status: NDArray[np.uint8],
    rx: int,
    ry: int,
    gx: int,
    gy: int,
    r: int,
    diagonal: bool,
    codes: NDArray[np.uint8],
    g: NDArray[np.float64],
    parent: NDArray[np.int32],
    stamp: NDArray[np.int32],
    hk: NDArray[np.float64],
    hn: NDArray[np.int32],
    closed: NDArray[np.int32],
    bins: NDArray[np.int32],
    genbox: NDArray[np.int64],
) -> tuple[Int, int, bool, int]:
    """Steps 2-7 and 9: one Dijkstra search from the robot inside range ``r``.

    Returns ``(waypoint, n_closed, hit_border, needed)``: ``waypoint`` is the
    window node Step 9 picks, -1 when the SELECT list is empty and the goal
    was not closed; ``needed`` > 0 (and nothing searched) when the workspace
    is smaller than the window.
    """
    h, w = knowledge.shape
    x0, y0, x1, y1 = detective_window(rx, ry, r, w, h)
    if (x1 - x0 + 3) * (y1 - y0 + 3) > g.shape[0]:
        return -1, 0, False, (x1 - x0 + 3) * (y1 - y0 + 3)
    # Freespace assumption: unknown cells are searched as free.
    ww = build_codes(knowledge, True, x0, y0, x1, y1, codes)
    s = (ry - y0 + 1) * ww + (rx - x0 + 1)
    tx = gx - x0 + 1
    ty = gy - y0 + 1
    t = ty * ww + tx if (x0 <= gx <= x1 and y0 <= gy <= y1) else -1
    gen = next_gen(stamp, genbox)
    arrays = SearchArrays(
        codes=codes, g=g, parent=parent, stamp=stamp, hk=hk, hn=hn, closed=closed, bins=bins
    )
    n_closed, goal_closed, hit_border = grid_search(
        arrays, ww, s, t, tx, ty, diagonal, MODE_DIJKSTRA, False, gen
    )
    if goal_closed:
        return t, n_closed, hit_border, 0
    return select_waypoint(status, stamp, gen, g, x0, y0, x1, y1, ww, gx, gy), n_closed, hit_border, 0


@njit(cache=True)
def select_waypoint(
    status: NDArray[np.uint8],
    stamp: NDArray[np.int32],
    gen: int,
    g: NDArray[np.float64],
    x0: int,
    y0: int,
    x1: int,
    y1: int,
    ww: int,
    gx: int,
    gy: int,
) -> np.int64:
    """Steps 6 and 9: the closed NEW cell (the SELECT list) nearest the GOAL
    by Eq. (2); -1 when there is none.

    Ties go to the lower path cost, then the lower (y, x): the window is
    scanned in (y, x) order and only a strictly better cell replaces the best,
    so no division by the row length is needed per cell.
    """
    best = np.int64(-1)
    best_d2 = 0
    best_g = 0.0
    for y in range(y0, y1 + 1):
        row = (y - y0 + 1) * ww + 1 - x0
        for x in range(x0, x1 + 1):
            u = np.uint64(row + x)  # unsigned, as in tile_index
            if stamp[u] != -gen or status[tile_index(x, y)] != NEW:
                continue
            d2 = (gx - x) * (gx - x) + (gy - y) * (gy - y)  # Eq. (2), squared: exact
            if best < 0 or d2 < best_d2 or (d2 == best_d2 and g[u] < best_g):
                best, best_d2, best_g = np.int64(u), d2, g[u]
    return best


@njit(cache=True)
def mark_old(
    knowledge: NDArray[np.uint8],
    status: NDArray[np.uint8],
    stamp: NDArray[np.int32],
    gen: Int,
    x0: int,
    y0: int,
    x1: int,
    y1: int,
    ww: int,
    observed_only: bool,
) -> None:
    """Step 11: every cell closed by search ``gen`` becomes OLD (with
    ``observed_only``, only those the robot has observed)."""
    for y in range(y0, y1 + 1):
        row = (y - y0 + 1) * ww + 1 - x0
        for x in range(x0, x1 + 1):
            if stamp[np.uint64(row + x)] == -gen and (
                not observed_only or knowledge[np.uint64(y), np.uint64(x)] != UNKNOWN
            ):
                status[tile_index(x, y)] = OLD


@njit(cache=True)
def dpp_cycle(
    knowledge: NDArray[np.uint8],
    status: NDArray[np.uint8],
    rx: int,
    ry: int,
    gx: int,
    gy: int,
    r_set: int,
    diagonal: bool,
    linear: bool,
    observed_only: bool,
    codes: NDArray[np.uint8],
    g: NDArray[np.float64],
    parent: NDArray[np.int32],
    stamp: NDArray[np.int32],
    hk: NDArray[np.float64],
    hn: NDArray[np.int32],
    closed: NDArray[np.int32],
    bins: NDArray[np.int32],
    genbox: NDArray[np.int64],
    out: NDArray[np.int64],
) -> int:
    """One D++ cycle (Fig. 4, steps 2-11) for a robot at (rx, ry).

    Writes ``out = [move_x, move_y, waypoint_x, waypoint_y, range_used,
    cells_closed_in_all_searches, needed_capacity]`` and returns ``MOVE``,
    ``UNREACHABLE`` or ``NEED_CAPACITY`` (the caller grows the workspace to
    ``out[6]`` nodes and calls again; nothing was changed).
    """
    h, w = knowledge.shape
    # Step 2: the robot's cell is visited, hence OLD.
    status[tile_index(rx, ry)] = OLD

    # Steps 3-7 within the set DETECTIVE RANGE.
    r = r_set
    wp, n_closed, hit_border, needed = search_detective_range(
        knowledge, status, rx, ry, gx, gy, r, diagonal, codes, g, parent, stamp, hk, hn, closed, bins, genbox
    )
    work = n_closed
    if needed > 0:
        out[6] = needed
        return NEED_CAPACITY

    # Step 8: SELECT is empty -> widen to the smallest R' > R that finds a NEW cell or the goal.
    if wp < 0:
        if not hit_border:
            out[5] = work
            return UNREACHABLE
        r_max = max(rx, w - 1 - rx, ry, h - 1 - ry)  # this window holds the whole map
        lo = r  # known to fail
        hi = r
        step = 1
        while True:  # linear: R+1, R+2, ...; gallop: R+1, R+2, R+4, ...
            hi = min(hi + 1, r_max) if linear else min(r + step, r_max)
            wp, n_closed, hit_border, needed = search_detective_range(
                knowledge,
                status,
                rx,
                ry,
                gx,
                gy,
                hi,
                diagonal,
                codes,
                g,
                parent,
                stamp,
                hk,
                hn,
                closed,
                bins,
                genbox,
            )
            work += n_closed
            if needed > 0:
                out[6] = needed
                return NEED_CAPACITY
            if wp >= 0:
                break
            if not hit_border:
                out[5] = work
                return UNREACHABLE
            lo = hi
            step *= 2
        last = hi
        while hi - lo > 1:  # bisection: lo fails, hi succeeds
            mid = (lo + hi) // 2
            wp, n_closed, hit_border, needed = search_detective_range(
                knowledge,
                status,
                rx,
                ry,
                gx,
                gy,
                mid,
                diagonal,
                codes,
                g,
                parent,
                stamp,
                hk,
                hn,
                closed,
                bins,
                genbox,
            )
            work += n_closed
            last = mid
            if wp >= 0:
                hi = mid
            else:
                lo = mid
        if last != hi:  # Steps 9-11 need the search at R' itself
            wp, n_closed, hit_border, needed = search_detective_range(
                knowledge,
                status,
                rx,
                ry,
                gx,
                gy,
                hi,
                diagonal,
                codes,
                g,
                parent,
                stamp,
                hk,
                hn,
                closed,
                bins,
                genbox,
            )
            work += n_closed
        r = hi

    # Step 9: the WAYPOINT ``wp`` is that of the last search, the one at range r.
    x0, y0, x1, y1 = detective_window(rx, ry, r, w, h)
    ww = x1 - x0 + 3

    # Step 10: trace the parents from the WAYPOINT back to the robot.
    step_node = wp
    while parent[step_node] >= 0 and parent[parent[step_node]] >= 0:
        step_node = parent[step_node]

    # Step 11: every cell closed in this cycle becomes OLD.
    mark_old(knowledge, status, stamp, genbox[0], x0, y0, x1, y1, ww, observed_only)

    out[0] = x0 - 1 + step_node % ww
    out[1] = y0 - 1 + step_node // ww
    out[2] = x0 - 1 + wp % ww
    out[3] = y0 - 1 + wp // ww
    out[4] = r
    out[5] = work
    return MOVE


class DPlusPlus(PlannerBase):
    """The D++ navigation planner.

    Parameters
    ----------
    detective_range : int
        R, the half-width of the square search window (R = 1: the 8
        neighbours, as the paper's Fig. 6).
    connectivity : {8, 4}
        Moves searched (4 for a robot that only drives along the axes).
    mark_old : {"closed", "observed"}
        Which closed cells become OLD: all of them (default), or only those
        the robot has observed (unknown cells then stay NEW).
    widening : {"gallop", "linear"}
        How Step 8 finds the smallest sufficient range (same result).

    The settings are read by :meth:`reset`: changing one takes effect with
    the next run.
    """

    name = "dpp"

    def __init__(
        self,
        detective_range: int = 10,
        *,
        connectivity: int = 8,
        mark_old: str = "closed",
        widening: str = "gallop",
    ):
        detective_range = check_int(detective_range, "detective_range", 1)
        if connectivity not in (4, 8):
            raise InputError(f"connectivity must be 4 or 8, got {connectivity!r}")
        if mark_old not in MARK_OLD:
            raise InputError(f"mark_old must be one of {MARK_OLD}, got {mark_old!r}")
        if widening not in WIDENINGS:
            raise InputError(f"widening must be one of {WIDENINGS}, got {widening!r}")
        self.detective_range = int(detective_range)
        self.connectivity = connectivity
        self.mark_old = mark_old
        self.widening = widening
        self.status = new_status(1, 1)
        self._shape = (1, 1)
        self.goal: Cell = (0, 0)

    def reset(self, width: int, height: int, start: Cell, goal: Cell) -> None:
        """Start a run: every cell NEW (Step 1), and a search workspace sized for the detective window."""
        # Step 1: every cell is NEW (see new_status: a large map costs
        # nothing until the robot gets there).
        self.status = new_status(width, height)
        self._shape = (height, width)
        self.goal = goal
        # A window of half-width max(width, height) already holds the whole map from any
        # cell: a larger R searches nothing more, and would overflow the kernel's integers.
        r = min(self.detective_range, max(width, height))
        side = 2 * r + 1
        self._ws = Workspace(Workspace.nodes_for(min(side, width), min(side, height)))
        self._out = np.zeros(7, dtype=np.int64)
        # dpp_cycle's arguments after the robot and goal, made once per run
        self._flags = (r, self.connectivity == 8, self.widening == "linear", self.mark_old == "observed")
        self._kernel_arrays = self._arrays_for(self._ws)
        self._goal_path = PathFollower(horizon="cells", allow_unknown=True)  # see _follow_goal_path

    def _arrays_for(self, ws: Workspace) -> tuple[NDArray[Any], ...]:
        """dpp_cycle's array arguments.  One by one, not ``ws.arrays``: numba types a
        named tuple passed from Python far slower than arrays, and a cycle is short."""
        a = ws.arrays
        return (a.codes, a.g, a.parent, a.stamp, a.hk, a.hn, a.closed, a.bins, ws.genbox, self._out)

    def _follow_goal_path(self, knowledge: np.ndarray, robot: Cell) -> Decision | None:
        """Keep driving the path to the goal that a cycle found, while it is clear.

        Once a search closes the goal, the goal is the WAYPOINT (Step 9) and no
        NEW cell is used up.  Re-centring the window each cycle can then flip
        the in-window shortest path to the goal from one side to the other and
        back, and the robot would shuttle between two cells for ever (seen on
        Moving AI's maze-32-32-2 at R = 15).  So the robot follows the traced
        path to the goal and searches again only when a cell of it turns out
        blocked, its next step is no longer legal (a corner of a diagonal
        blocked) or the robot is off the path: in a static world that happens
        a finite number of times, so every run ends.
        """
        move = self._goal_path.next_move(knowledge, robot)
        if move is None:
            self._goal_path.clear()
            return None
        return Decision(move=move, waypoint=self.goal)

    def decide(self, knowledge: np.ndarray, robot: Cell, changed: np.ndarray | None = None) -> Decision:
        """One D++ cycle: Dijkstra in the DETECTIVE RANGE to the NEW cell nearest the goal, widening when none
        is left.

        Once a search has closed the goal, the path to it is kept and followed while it stays clear.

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
            The first move towards the WAYPOINT, with the range used and the cells closed; UNREACHABLE when
            even the widest range holds no way.
        """
        h, w = knowledge.shape
        # The kernels index without bounds checks (and tile_index unsigned), so
        # a bad call must stop here, not write outside the status map.
        check_decide_call(knowledge, robot, self._shape)
        following = self._follow_goal_path(knowledge, robot)
        if following is not None:
            return following
        ws = self._ws
        while True:
            code = dpp_cycle(
                knowledge,
                self.status,
                robot[0],
                robot[1],
                self.goal[0],
                self.goal[1],
                *self._flags,
                *self._kernel_arrays,
            )
            if code != NEED_CAPACITY:
                break
            # A wide Step 8: grow geometrically so this happens O(log) times a run.
            ws.ensure(min(max(int(self._out[6]), 2 * ws.capacity), Workspace.nodes_for(w, h)))
            self._kernel_arrays = self._arrays_for(ws)
        # one conversion of the outputs: reading numpy scalars one by one costs more
        move_x, move_y, wp_x, wp_y, r, work, _ = self._out.tolist()
        if code == UNREACHABLE:
            return Decision(move=None, status=to_status(code), closed=work)
        waypoint = (wp_x, wp_y)
        if waypoint == self.goal:
            # Step 10's traced path, kept: see _follow_goal_path.
            x0, y0, x1, _ = detective_window(robot[0], robot[1], r, w, h)
            ww = x1 - x0 + 3
            node = (self.goal[1] - y0 + 1) * ww + (self.goal[0] - x0 + 1)
            self._goal_path.start(trace_path(ws.parent, node, x0, y0, ww))
        return Decision(
            move=(move_x, move_y), status=to_status(code), closed=work, range_used=r, waypoint=waypoint
        )

    @property
    def old_mask(self) -> np.ndarray:
        """Boolean ``(height, width)`` map of the OLD cells."""
        h, w = self._shape
        return status_mask(self.status, w, h, OLD)

    def last_search(self, robot: Cell, decision: Decision) -> SearchView | None:
        """The path to the WAYPOINT, the DETECTIVE RANGE and the cells closed by the
        last search of the decision made at ``robot`` (read from the workspace that
        search left; a cycle that kept to the path to the goal shows that path only).
        """
        if decision.move is None:
            return None
        if decision.range_used == 0:  # kept to the path to the goal: no search this cycle
            if self._goal_path.path is None:
                return None
            return SearchView(path=self._goal_path.remaining().copy())
        h, w = self._shape
        x0, y0, x1, y1 = detective_window(robot[0], robot[1], decision.range_used, w, h)
        ww = x1 - x0 + 3
        ws = self._ws
        ys, xs = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
        nodes = (ys - y0 + 1) * ww + (xs - x0 + 1)
        done = ws.stamp[nodes] == -ws.genbox[0]  # closed by the last search (see grid_search)
        closed = np.column_stack([xs[done], ys[done]]).astype(np.int64)
        wp = decision.waypoint if decision.waypoint is not None else decision.move
        node = (wp[1] - y0 + 1) * ww + (wp[0] - x0 + 1)
        return SearchView(
            path=trace_path(ws.parent, node, x0, y0, ww), window=(x0, y0, x1, y1), closed=closed
        )
