"""A line-of-sight sensor: sees the cells within a radius that no wall hides.

A cell is observed when its centre is within Euclidean distance ``radius`` of
the robot's cell centre and the segment between the two centres does not
touch any BLOCKED cell other than the target itself (the first wall is seen,
what is behind it is not).  The segment is walked with the shared supercover
traversal of :mod:`dplusplus.sensing.raycast`, whose lattice-corner rule is
conservative: a segment through a corner is blocked if *either* of the two
side cells at that corner is blocked (see that module for why).  Together
this is exactly: target visible  <=>  the closed segment meets the closed
square of no BLOCKED cell other than the target and the robot's own cell.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import check_int
from ..world.grid import Grid
from .extent import clip_reach
from .knowledge import Knowledge
from .raycast import cast_ray, check_position, ray_capacity

if TYPE_CHECKING:
    from numpy.typing import NDArray


@njit(cache=True)
def _los_kernel(
    state: NDArray[np.uint8],
    x: int,
    y: int,
    offsets: NDArray[np.int64],
    ray_x: NDArray[np.int64],
    ray_y: NDArray[np.int64],
    ray_t: NDArray[np.float64],
    out_x: NDArray[np.int64],
    out_y: NDArray[np.int64],
    out_s: NDArray[np.uint8],
) -> int:
    """Write the visible cells around (x, y) into ``out_*``; return their number.

    ``offsets`` is the ``(k, 2)`` disc of (dx, dy) to try; ``ray_*`` are the
    scratch buffers of :func:`cast_ray`; ``out_s`` receives the world state
    of each visible cell.
    """
    h, w = state.shape
    n = 0
    for i in range(offsets.shape[0]):
        ox = offsets[i, 0]
        oy = offsets[i, 1]
        tx = x + ox
        ty = y + oy
        if tx < 0 or tx >= w or ty < 0 or ty >= h:
            continue
        if ox != 0 or oy != 0:
            # Walk exactly to the target centre: the target is the last cell
            # entered before that length, so it was reached iff it is listed
            # last (a corner hit lists side cells last, never the target).
            m, _ = cast_ray(
                state, x, y, float(ox), float(oy), math.sqrt(ox * ox + oy * oy), ray_x, ray_y, ray_t
            )
            if ray_x[m - 1] != tx or ray_y[m - 1] != ty:
                continue
        out_x[n] = tx
        out_y[n] = ty
        out_s[n] = state[ty, tx]
        n += 1
    return n


def _disc_offsets(radius: int) -> np.ndarray:
    """The (dx, dy) whose centre is within ``radius`` of (0, 0), nearest first."""
    r = np.arange(-radius, radius + 1)
    dx, dy = np.meshgrid(r, r)
    d2 = dx * dx + dy * dy
    keep = d2 <= radius * radius  # integers: exact, no tolerance needed
    order = np.argsort(d2[keep], kind="stable")
    return np.ascontiguousarray(np.stack([dx[keep], dy[keep]], axis=1)[order], dtype=np.int64)


#: Discs up to this radius are built with the sensor, larger ones when a map needs them.
EAGER_RADIUS = 512


class LineOfSightSensor:
    """Sees every cell within a Euclidean ``radius`` that no wall hides.

    Unlike :class:`~dplusplus.sensing.sensors.WindowSensor` it does not see
    through walls: a BLOCKED cell is seen, the cells behind it are not.  It
    looks all around, so ``heading_deg`` is ignored.  Each visible cell is
    recorded with its true world state (``UNKNOWN`` cells of the world are
    copied as such, like ``WindowSensor`` does); only ``BLOCKED`` occludes.

    Parameters
    ----------
    radius : int
        Range in cells, an integer >= 1 (so the robot always sees its four
        edge neighbours).

    Raises
    ------
    InputError
        If ``radius`` is not an integer >= 1.
    """

    name = "los"

    def __init__(self, radius: int):
        self.radius = check_int(radius, "sensor radius", 1)
        # A radius beyond the map's diagonal sees nothing more, so a huge one
        # is built at the first observation, only as far as that map needs;
        # offsets off the map are skipped, so the cells seen and their order
        # do not depend on how far the disc was built.
        self._build(min(self.radius, EAGER_RADIUS))

    def _build(self, radius: int) -> None:
        """The disc of offsets and the scratch buffers for ``radius``."""
        self._built = radius
        self._offsets = _disc_offsets(radius)
        # Scratch buffers, allocated with the disc: observe() allocates
        # nothing map-sized, only the small arrays Knowledge.record returns.
        cap = ray_capacity(radius)
        self._ray_x = np.empty(cap, dtype=np.int64)
        self._ray_y = np.empty(cap, dtype=np.int64)
        self._ray_t = np.empty(cap, dtype=np.float64)
        k = self._offsets.shape[0]
        self._out_x = np.empty(k, dtype=np.int64)
        self._out_y = np.empty(k, dtype=np.int64)
        self._out_s = np.empty(k, dtype=np.uint8)

    @property
    def reach(self) -> int:
        """The sensor's radius, cells."""
        return self.radius

    def observe(
        self, world: Grid, knowledge: Knowledge, x: int, y: int, heading_deg: float = 0.0, t: float = 0.0
    ) -> np.ndarray:
        """Record the visible cells around (x, y) at time ``t``.

        Returns the ``(k, 2)`` array of cells (x, y) whose knowledge changed.
        """
        x, y = int(x), int(y)
        check_position(world.state, knowledge.state, x, y)
        if self.radius > EAGER_RADIUS:  # built as far as this map needs
            need = clip_reach(self.radius, world.width, world.height)
            if need != self._built:
                self._build(need)
        n = _los_kernel(
            world.state,
            x,
            y,
            self._offsets,
            self._ray_x,
            self._ray_y,
            self._ray_t,
            self._out_x,
            self._out_y,
            self._out_s,
        )
        return knowledge.record(self._out_x[:n], self._out_y[:n], self._out_s[:n], t)

    def __repr__(self) -> str:
        return f"LineOfSightSensor(radius={self.radius})"
