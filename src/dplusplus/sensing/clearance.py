"""Safety clearance: the paper's "buffer distance", as a costmap layer.

Like nav2's inflation layer, this sits between the robot's knowledge and the
planners and never inside a planner: planners are handed :attr:`Clearance.state`,
the knowledge with every cell within ``radius`` of a known obstacle (Euclidean
distance between cell centres, static or moving obstacle alike) turned BLOCKED.

Two exceptions keep the robot able to act:

* when the robot is already inside the band, the cells it can reach from
  there by steps that each strictly increase its clearance stay open, so it
  can move out (and only out);
* the same holds, backwards, for the goal: a goal inside the band stays
  reachable along strictly decreasing clearance.

The layer is updated from the cells whose knowledge changed, at a cost of
O(cells within radius of a change x radius^2) per cycle, each cell once: nothing map-sized is recomputed per cycle.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import InputError
from ..world.grid import BLOCKED, unique_cells
from .extent import clip_reach

if TYPE_CHECKING:
    from numpy.typing import NDArray

_INF = np.inf


@njit(cache=True)
def _refresh(
    knowledge: NDArray[np.uint8],
    dist: NDArray[np.float64],
    layer: NDArray[np.uint8],
    qxs: NDArray[np.int64],
    qys: NDArray[np.int64],
    radius: float,
    out_x: NDArray[np.int64],
    out_y: NDArray[np.int64],
) -> int:
    """Recompute ``dist`` (distance to the nearest known obstacle, if within
    ``radius``; else inf) and ``layer`` at each cell (qxs[i], qys[i]); write the
    layer cells that changed to ``out_x``/``out_y``, return their number."""
    h, w = knowledge.shape
    r = math.ceil(radius)
    n_out = 0
    for i in range(qxs.shape[0]):
        qx = qxs[i]
        qy = qys[i]
        best = _INF
        for by in range(max(0, qy - r), min(h, qy + r + 1)):
            for bx in range(max(0, qx - r), min(w, qx + r + 1)):
                if knowledge[by, bx] == BLOCKED:
                    d = math.sqrt((bx - qx) ** 2 + (by - qy) ** 2)
                    best = min(best, d)
        dist[qy, qx] = best if best <= radius else _INF
        new = BLOCKED if (knowledge[qy, qx] == BLOCKED or best <= radius) else knowledge[qy, qx]
        if layer[qy, qx] != new:
            layer[qy, qx] = new
            out_x[n_out] = qx
            out_y[n_out] = qy
            n_out += 1
    return n_out


class Clearance:
    """Keep ``radius`` cells between the robot and known obstacles.

    Parameters
    ----------
    radius : float
        C >= 0 (0 disables the layer).  A radius beyond the map's diagonal
        blocks nothing more than the diagonal does, and is clipped to it
        (:func:`~dplusplus.sensing.extent.clip_reach`).
    width, height : int
        Map size.
    """

    def __init__(self, radius: float, width: int, height: int):
        if not (radius >= 0 and np.isfinite(radius)):
            raise InputError(f"clearance must be a finite number >= 0, got {radius!r}")
        self.radius = float(clip_reach(radius, width, height))
        self.dist = np.full((height, width), np.inf)
        self.state: np.ndarray | None = None
        self._opened: list[tuple[int, int]] = []

    def in_band(self, cell: tuple[int, int]) -> bool:
        """Whether ``cell`` lies within the clearance radius of a known obstacle."""
        return bool(self.dist[cell[1], cell[0]] <= self.radius)

    def _funnel(self, start: tuple[int, int], conn: int) -> list[tuple[int, int]]:
        """Band cells reachable from ``start`` by strictly increasing clearance."""
        if not self.in_band(start):
            return []
        h, w = self.dist.shape
        steps = [(1, 0), (0, 1), (-1, 0), (0, -1)] + (
            [(1, 1), (1, -1), (-1, 1), (-1, -1)] if conn == 8 else []
        )
        seen = {start}
        todo = [start]
        while todo:
            x, y = todo.pop()
            for dx, dy in steps:
                q = (x + dx, y + dy)
                if (
                    0 <= q[0] < w
                    and 0 <= q[1] < h
                    and q not in seen
                    and self.in_band(q)
                    and self._knowledge[q[1], q[0]] != BLOCKED
                    and self.dist[q[1], q[0]] > self.dist[y, x]
                ):
                    seen.add(q)
                    todo.append(q)
        return list(seen)

    def update(
        self,
        knowledge: np.ndarray,
        changed: np.ndarray,
        robot: tuple[int, int],
        goal: tuple[int, int],
        connectivity: int = 8,
    ) -> np.ndarray:
        """Bring the layer up to date from the knowledge cells in ``changed``.

        Returns the cells to report to planners: ``changed`` and every cell
        whose layer state changed.
        """
        self._knowledge = knowledge
        if self.state is None:
            self.state = knowledge.copy()  # no band yet: it grows from the changed cells
        if self.radius <= 0:
            self.state[:] = knowledge
            return changed
        # Close last cycle's escape funnel again before recomputing.
        reopened = self._opened
        for x, y in reopened:
            self.state[y, x] = (
                BLOCKED if (knowledge[y, x] == BLOCKED or self.in_band((x, y))) else knowledge[y, x]
            )
        # Every cell within r of a changed cell may change, each refreshed once.
        # (Refreshing a cell no change is near leaves it as it is, so when the
        # squares around the changes would list the map several times over,
        # every cell is refreshed instead: memory stays map-sized.)
        r = math.ceil(self.radius)
        h, w = knowledge.shape
        rx, ry = min(r, w - 1), min(r, h - 1)
        if len(changed) * (2 * rx + 1) * (2 * ry + 1) > max(4 * w * h, 1 << 20):
            xx, yy = np.divmod(np.arange(w * h, dtype=np.int64), h)  # by x, then y, as below
            q = np.stack([xx, yy], axis=1)
        else:
            dy, dx = np.meshgrid(np.arange(-ry, ry + 1), np.arange(-rx, rx + 1), indexing="ij")
            qx = (changed[:, 0, None] + dx.ravel()[None, :]).ravel()
            qy = (changed[:, 1, None] + dy.ravel()[None, :]).ravel()
            keep = (qx >= 0) & (qy >= 0) & (qx < w) & (qy < h)
            q = unique_cells(qx[keep], qy[keep], h)
        ox = np.empty(len(q), dtype=np.int64)
        oy = np.empty(len(q), dtype=np.int64)
        n = _refresh(
            knowledge,
            self.dist,
            self.state,
            np.ascontiguousarray(q[:, 0]),
            np.ascontiguousarray(q[:, 1]),
            self.radius,
            ox,
            oy,
        )
        opened = self._funnel(robot, connectivity) + self._funnel(goal, connectivity)
        for x, y in opened:
            if knowledge[y, x] != BLOCKED:
                self.state[y, x] = knowledge[y, x]
        self._opened = opened
        parts = [
            np.stack([ox[:n], oy[:n]], axis=1),
            np.asarray(changed, dtype=np.int64).reshape(-1, 2),
            np.asarray(reopened + opened, dtype=np.int64).reshape(-1, 2),
        ]
        cells = np.concatenate(parts)
        return unique_cells(cells[:, 0], cells[:, 1], h)
