""":func:`grid_search`, the one entry point of the search kernels."""

from __future__ import annotations

from typing import TYPE_CHECKING

from numba import njit

from .astar import astar_buckets, greedy_best_first
from .dijkstra import dijkstra_buckets
from .window import MODE_ASTAR, MODE_DIJKSTRA

if TYPE_CHECKING:
    from .workspace import SearchArrays


@njit(cache=True)
def grid_search(
    arrays: SearchArrays,
    ww: int,
    s: int,
    t: int,
    tx: int,
    ty: int,
    diagonal: bool,
    mode: int,
    stop_at_goal: bool,
    gen: int,
) -> tuple[int, bool, bool]:
    """Dijkstra, A* or greedy best-first search on a padded window.

    Parameters
    ----------
    arrays : SearchArrays
        The workspace's arrays (:attr:`Workspace.arrays`); ``arrays.codes``
        holds the window, from :func:`build_codes`.
    ww : int
        The padded row length (``build_codes``'s result).
    s, t : int
        Start node and goal node (-1 when the goal lies outside the window).
    tx, ty : int
        The goal in padded-window coordinates, for the heuristic.
    diagonal : bool
        8-connected moves (else 4-connected).
    mode : int
        ``MODE_DIJKSTRA`` (key g), ``MODE_ASTAR`` (key g + h, h the octile
        distance) or ``MODE_GREEDY`` (key h).
    stop_at_goal : bool
        Stop when the goal is closed (else search the whole window).
    gen : int
        The generation stamp of this search (:func:`next_gen`).

    A node is open when ``stamp == gen`` and closed when ``stamp == -gen``;
    ``g`` holds the cost of every closed node, except that A* stopped at the
    goal fills in the goal's alone.  The CLOSE list is ``closed``, in closing
    order.

    Returns
    -------
    n_closed : int
        Number of closed nodes (the first ``n_closed`` entries of ``closed``).
    goal_closed : bool
        Whether the goal was closed (its ``g`` is then its cost).
    hit_border : bool
        Whether some legal move was refused only because it left the window,
        i.e. a wider window could reach more cells.
    """
    arrays.stamp[s] = gen
    arrays.g[s] = 0.0
    arrays.parent[s] = -1
    if mode == MODE_DIJKSTRA:
        return dijkstra_buckets(arrays, ww, s, t, diagonal, stop_at_goal, gen)
    if mode == MODE_ASTAR:
        return astar_buckets(arrays, ww, s, t, tx, ty, diagonal, stop_at_goal, gen)
    return greedy_best_first(arrays, ww, s, t, tx, ty, diagonal, stop_at_goal, gen)
