"""The padded window a search runs on: cell codes, search modes, move offsets.

A search runs inside a rectangular *window* ``[x0, x1] x [y0, y1]`` of the map
(inclusive), copied by :func:`build_codes` with a one-cell ring around it, so
the inner loops need no bounds checks: a ring cell is ``C_BLOCKED`` (off the
map or an obstacle) or ``C_OUTSIDE`` (passable, but beyond the window:
reaching it means a wider window would see more).  Window cell (x, y) is node
``(y - y0 + 1) * ww + (x - x0 + 1)``, ``ww`` the padded row length.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ...world.moves import DX, DY, passable

if TYPE_CHECKING:
    from numpy.typing import NDArray

MODE_DIJKSTRA = 0
MODE_ASTAR = 1
MODE_GREEDY = 2

C_OPEN = 0
C_BLOCKED = 1
C_OUTSIDE = 2

# The orthogonal moves (bits k = 0..3) that each diagonal k = 4..7 needs free:
# the orthogonal loop notes which are blocked, so the diagonal one reads no
# corner cell again and is skipped at once in a corridor.
DIAG_CORNERS = np.array([0b0011, 0b0110, 0b1100, 0b1001], dtype=np.int64)


@njit(cache=True)
def build_codes(
    state: NDArray[np.uint8],
    allow_unknown: bool,
    x0: int,
    y0: int,
    x1: int,
    y1: int,
    codes: NDArray[np.uint8],
) -> int:
    """Copy window ``[x0, x1] x [y0, y1]`` of ``state`` into ``codes`` with a ring.

    Returns the padded row length ``ww``; window cell (x, y) is node
    ``(y - y0 + 1) * ww + (x - x0 + 1)``.
    """
    h, w = state.shape
    ww = x1 - x0 + 3
    wh = y1 - y0 + 3
    for ly in range(wh):
        y = y0 - 1 + ly
        ring_row = ly == 0 or ly == wh - 1
        for lx in range(ww):
            x = x0 - 1 + lx
            if x < 0 or y < 0 or x >= w or y >= h or not passable(state, x, y, allow_unknown):
                c = C_BLOCKED
            elif ring_row or lx == 0 or lx == ww - 1:
                c = C_OUTSIDE
            else:
                c = C_OPEN
            codes[ly * ww + lx] = c
    return ww


@njit(cache=True)
def move_offsets(ww: int) -> NDArray[np.int64]:
    """Node offsets ``DY[k] * ww + DX[k]`` of the eight moves in a padded window."""
    off = np.empty(8, dtype=np.int64)
    for k in range(8):
        off[k] = DY[k] * ww + DX[k]
    return off
