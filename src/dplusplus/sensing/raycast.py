"""The one grid ray traversal every ray-based sensor shares.

Geometry
--------
Cell (x, y) is the unit square centred on the integer point (x, y); ``state``
is indexed ``[y, x]``.  A ray starts at the centre of the robot's cell and is
walked with the Amanatides-Woo algorithm: at each step it moves into whichever
neighbour it reaches first, so the cells are listed in the order the ray
enters them, each with the distance (in cells) at which it enters.  The walk
stops at the first ``BLOCKED`` cell (the first wall is seen, nothing behind it
is), at ``length`` or at the map edge.

Lattice corners (the rule)
--------------------------
When the ray passes *exactly* through a lattice corner it goes from the cell
it is in straight into the diagonal cell, and the two other cells sharing the
corner (the "side" cells) are touched at a single point only.  The
traversal is a supercover: it inspects those side cells too, and the ray is
**stopped at the corner if EITHER side cell is BLOCKED**.

Why: a geometric ray of zero width would slip between two diagonal walls,
or graze a lone corner, and "see" the diagonal cell.  A real beam (IR cone,
camera pixel footprint, robot body) has a positive width, so even one blocked
side cell occludes part of it and both block it completely; the real sensor
would not deliver a clean view of the diagonal cell.  Stopping at either is
the conservative choice: it never reveals a cell that a real ray could not
reach, at the price of occasionally hiding one it could.  It also matches how
the planners move: a diagonal step past a blocked corner is not allowed.  The
blocked side cell(s) are reported as the hit (the beam reflects off that
corner), even when the other side cell is off the map; free side cells are
not listed as crossed, since a point contact says nothing about a cell's
interior.

"Exactly" is taken with a tolerance of ``CORNER_EPS`` cells, so that rays that
pass through a corner in exact arithmetic (a 45-degree beam from a cell
centre, a ray to a cell centre at offset (3, 1), ...) are treated as such even
though ``cos(pi/4) != sin(pi/4)`` in floating point.

Caching
-------
``cast_ray`` is compiled into its callers (``los._los_kernel``,
``ir._measure_kernel``, ``ir._readings_kernel``, ``occupancy._evidence_kernel``)
and numba's on-disk cache only checks the caller's own source file: after
editing this module, delete the callers' ``*.nbi``/``*.nbc`` files in
``sensing/__pycache__`` or they keep the old traversal.

A ray from a cell centre never runs *along* a cell edge (edges lie on
half-integer lines; an axis-parallel ray from an integer point stays on an
integer line), so edges need no rule of their own.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..world.grid import BLOCKED

if TYPE_CHECKING:
    from numpy.typing import NDArray

#: Two boundary crossings closer than this (in cells) are one corner crossing.
CORNER_EPS: float = 1e-9
#: Components of a direction smaller than this are taken as exactly zero, so
#: that ``cos(pi/2)`` (6e-17) gives an axis-parallel ray.
DIRECTION_EPS: float = 1e-12


def ray_capacity(length: float) -> int:
    """Buffer size that holds every cell :func:`cast_ray` can list for ``length``.

    A ray of length L crosses at most ``(|dx| + |dy|) L + 2 <= sqrt(2) L + 2``
    cell edges; add the start cell and up to two corner hits, plus a margin.
    """
    return math.ceil(2.0 * float(length)) + 8


@njit(cache=True)
def cast_ray(
    state: NDArray[np.uint8],
    x0: int,
    y0: int,
    dx: float,
    dy: float,
    length: float,
    out_x: NDArray[np.int64],
    out_y: NDArray[np.int64],
    out_t: NDArray[np.float64],
) -> tuple[int, int]:
    """Walk a ray from the centre of cell (x0, y0) through the grid.

    Parameters
    ----------
    state : numpy.ndarray
        ``(h, w)`` ``uint8`` cell states; only ``BLOCKED`` stops the ray.
    x0, y0 : int
        The start cell; it must be on the map.  It is always listed first
        (entry distance 0) and never stops the ray, so a robot standing in a
        cell the world marks blocked still sees out of it.
    dx, dy : float
        Direction in map coordinates (+y is *down* the map); any non-zero
        length, it is normalised here.
    length : float
        How far to walk, in cells.  Cells entered at a distance ``<= length``
        are listed.
    out_x, out_y : numpy.ndarray of int64
        Receive the listed cells, in the order the ray enters them.
    out_t : numpy.ndarray of float64
        Receives each listed cell's entry distance (cells from the start
        centre).  The buffers need :func:`ray_capacity` ``(length)`` entries.

    Returns
    -------
    n : int
        Number of cells listed.
    n_hit : int
        0 if the ray ended at ``length`` or left the map; otherwise 1 or 2:
        the last ``n_hit`` listed cells are the BLOCKED cell(s) that stopped
        it (2 when both side cells of a corner are blocked; they share one
        entry distance).  All earlier listed cells are not BLOCKED.
    """
    h, w = state.shape
    out_x[0] = x0
    out_y[0] = y0
    out_t[0] = 0.0
    n = 1
    norm = math.sqrt(dx * dx + dy * dy)
    if norm == 0.0:
        return n, 0
    ux = dx / norm
    uy = dy / norm
    if abs(ux) < DIRECTION_EPS:
        ux = 0.0
    if abs(uy) < DIRECTION_EPS:
        uy = 0.0
    sx = 1 if ux > 0.0 else (-1 if ux < 0.0 else 0)
    sy = 1 if uy > 0.0 else (-1 if uy < 0.0 else 0)
    # Distance between successive x (y) edge crossings; the first edge is half
    # a cell away because the ray starts at a centre.  The k-th crossing is
    # computed as (k + 0.5) * delta rather than by accumulation, so corners
    # far along the ray are still recognised within CORNER_EPS.
    tdx = 1.0 / abs(ux) if sx != 0 else math.inf
    tdy = 1.0 / abs(uy) if sy != 0 else math.inf
    kx = 0
    ky = 0
    cx = x0
    cy = y0
    while True:
        tmx = (kx + 0.5) * tdx
        tmy = (ky + 0.5) * tdy
        if sx != 0 and sy != 0 and abs(tmx - tmy) <= CORNER_EPS:
            t = min(tmx, tmy)
            if t > length:
                break
            ax = cx + sx  # side cell (ax, cy), across the x edge
            by = cy + sy  # side cell (cx, by), across the y edge
            a_in = 0 <= ax < w
            b_in = 0 <= by < h
            n_hit = 0
            if a_in and state[cy, ax] == BLOCKED:
                out_x[n] = ax
                out_y[n] = cy
                out_t[n] = t
                n += 1
                n_hit += 1
            if b_in and state[by, cx] == BLOCKED:
                out_x[n] = cx
                out_y[n] = by
                out_t[n] = t
                n += 1
                n_hit += 1
            if n_hit > 0:
                return n, n_hit
            # A side cell off the map means the diagonal cell is off it too.
            if not (a_in and b_in):
                break
            cx = ax
            cy = by
            kx += 1
            ky += 1
        elif tmx < tmy:
            t = tmx
            if t > length:
                break
            cx += sx
            kx += 1
        else:
            t = tmy
            if t > length:
                break
            cy += sy
            ky += 1
        if cx < 0 or cx >= w or cy < 0 or cy >= h:
            break
        out_x[n] = cx
        out_y[n] = cy
        out_t[n] = t
        n += 1
        if state[cy, cx] == BLOCKED:
            return n, 1
    return n, 0


def check_position(world_state: np.ndarray, knowledge_state: np.ndarray, x: int, y: int) -> None:
    """Refuse a robot cell off the map or a knowledge map of another size.

    The numba kernels index without bounds checks, so this is what stands
    between a bad call and a silent out-of-bounds read.
    """
    h, w = world_state.shape
    if not (0 <= x < w and 0 <= y < h):
        raise ValueError(f"robot cell ({x}, {y}) is outside the {w}x{h} map")
    if knowledge_state.shape != world_state.shape:
        raise ValueError(
            f"knowledge map {knowledge_state.shape[::-1]} does not match the world {world_state.shape[::-1]}"
        )
