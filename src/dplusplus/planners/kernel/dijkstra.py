"""Dijkstra's search with an OPEN list of three rotating cost buckets."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ...world.moves import SQRT2
from .window import C_BLOCKED, C_OUTSIDE, DIAG_CORNERS, move_offsets

if TYPE_CHECKING:
    from .workspace import SearchArrays


@njit(cache=True)
def dijkstra_buckets(
    a: SearchArrays, ww: int, s: int, t: int, diagonal: bool, stop_at_goal: bool, gen: int
) -> tuple[int, bool, bool]:
    """Dijkstra with an OPEN list of cost buckets [k, k+1).

    Every step costs at least 1, so no node of bucket k can improve another
    node of bucket k: when bucket k is the lowest non-empty one, all its nodes
    are final, in any order.  Steps cost at most sqrt(2) < 2, so only buckets
    k, k+1 and k+2 are ever in use: three rotating slots of ``bins`` (``n``
    nodes each) hold them, and the whole search needs no heap.  The distances and
    the set of closed cells are exactly a heap Dijkstra's; only the order of
    closing within a bucket, and the parent among equal-cost paths, may differ.
    ``a`` is the workspace's :class:`~.workspace.SearchArrays` (``hk``/``hn`` unused).
    """
    # Locals, read once: the loops then index plain arrays.
    codes = a.codes
    g = a.g
    parent = a.parent
    stamp = a.stamp
    closed = a.closed
    bins = a.bins
    cap = g.shape[0]
    off = move_offsets(ww)
    size = np.zeros(3, dtype=np.int64)
    bins[0] = s
    size[0] = 1
    n_closed = 0
    goal_closed = False
    hit_border = False
    k = 0
    live = 1  # entries in all three buckets
    while live > 0:
        slot = k % 3
        base = slot * cap
        i = 0
        while i < size[slot]:
            u = bins[base + i]
            i += 1
            if stamp[u] != gen:
                continue  # a stale entry: the node was closed from a lower bucket
            stamp[u] = -gen
            closed[n_closed] = u
            n_closed += 1
            if u == t:
                goal_closed = True
                if stop_at_goal:
                    return n_closed, goal_closed, hit_border
            gu = g[u]
            # The move rule of Eq. (1) and can_step, written out, in two loops:
            # the orthogonal moves, then the diagonal ones, so the step cost and
            # the corner test are not decided per move.  The relaxation is
            # therefore written twice, on purpose (faster than one loop, a
            # nested loop, a helper or a move table: docs/performance.md);
            # tests/test_planners.py checks that the copies stay the same.
            ng = gu + 1.0
            blocked = 0  # a bit per blocked orthogonal neighbour (see DIAG_CORNERS)
            for d in range(4):  # (k is the bucket)
                # Unsigned: numba then skips the negative-index wraparound on
                # every access (the padded window keeps neighbours >= 0).
                v = np.uint64(u + off[d])
                c = codes[v]
                if c == C_BLOCKED:
                    blocked |= 1 << d
                    continue
                if c == C_OUTSIDE:
                    hit_border = True
                    continue
                sv = stamp[v]
                if sv == -gen:
                    continue
                if sv != gen or ng < g[v]:
                    b = int(ng)
                    # one entry per node and bucket: an improvement within
                    # the same bucket just updates g
                    fresh = sv != gen or int(g[v]) != b
                    stamp[v] = gen
                    g[v] = ng
                    parent[v] = u
                    if fresh:
                        bs = b % 3
                        bins[bs * cap + size[bs]] = v
                        size[bs] += 1
                        live += 1
            if not diagonal or (blocked & 0b0101) == 0b0101 or (blocked & 0b1010) == 0b1010:
                continue  # both x or both y neighbours blocked: no diagonal move
            ng = gu + SQRT2
            for d in range(4, 8):  # no corner cutting: both orthogonal neighbours passable
                if blocked & DIAG_CORNERS[d - 4]:
                    continue
                v = np.uint64(u + off[d])
                c = codes[v]
                if c == C_BLOCKED:
                    continue
                if c == C_OUTSIDE:
                    hit_border = True
                    continue
                sv = stamp[v]
                if sv == -gen:
                    continue
                if sv != gen or ng < g[v]:
                    b = int(ng)
                    # one entry per node and bucket: an improvement within
                    # the same bucket just updates g
                    fresh = sv != gen or int(g[v]) != b
                    stamp[v] = gen
                    g[v] = ng
                    parent[v] = u
                    if fresh:
                        bs = b % 3
                        bins[bs * cap + size[bs]] = v
                        size[bs] += 1
                        live += 1
        live -= size[slot]
        size[slot] = 0
        k += 1
    return n_closed, goal_closed, hit_border


# A*'s costs are fixed-point integers: a path of n orthogonal and m diagonal
# steps costs n * FP_ONE + m * FP_SQRT2 whatever the order of its steps (float
# sums differ in their last bits with the order, and equal keys would then not
# compare equal, so the plateau stack would miss ties).  Limits: FP_SQRT2 is
# sqrt(2) rounded to 2**-32, so two different real keys are ordered correctly
