"""A* with a bucket queue, and greedy best-first search with a binary heap."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ...world.moves import DX, DY, SQRT2, octile
from .queues import (
    BUCKET_MASK,
    BUCKETS_PER_UNIT,
    N_BUCKET_WORDS,
    N_BUCKETS,
    heap_open_nodes,
    heap_pop,
    heap_push,
    next_bucket,
)
from .window import C_BLOCKED, C_OUTSIDE, DIAG_CORNERS, move_offsets
from .workspace import bins_size

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from .workspace import SearchArrays

# A*'s costs are fixed-point integers: a path of n orthogonal and m diagonal
# steps costs n * FP_ONE + m * FP_SQRT2 whatever the order of its steps (float
# sums differ in their last bits with the order, and equal keys would then not
# compare equal, so the plateau stack would miss ties).  Limits: FP_SQRT2 is
# sqrt(2) rounded to 2**-32, so two different real keys are ordered correctly
# unless the paths' diagonal counts differ by more than 55,000 (the first
# misordered pair of the rounding needs 275,807, and differs by 2.6e-6);
# keys are exact as floats up to costs of 2**21 (beyond, distinct keys may
# merge, which keeps their order); int64 holds costs up to 2**31.
FP_BITS = 32
FP_ONE = 1 << FP_BITS
FP_SQRT2 = 6074001000  # round(sqrt(2) * 2**32)
FP_SCALE = 1.0 / FP_ONE


@njit(cache=True)
def fixed_h(x: int, y: int, tx: int, ty: int, diagonal: bool) -> np.int64:
    """The octile (or Manhattan) distance to (tx, ty) in A*'s fixed point."""
    dx = np.int64(abs(x - tx))  # int64 also without the JIT, where x may be int32
    dy = np.int64(abs(y - ty))
    if diagonal:
        m = min(dx, dy)
        return (dx + dy - 2 * m) * FP_ONE + m * FP_SQRT2
    return (dx + dy) * FP_ONE


@njit(cache=True)
def _compact_heap(
    hk: NDArray[np.float64],
    hn: NDArray[np.int32],
    n_open: int,
    stamp: NDArray[np.int32],
    gen: int,
    gfix: NDArray[np.int64],
    astar: bool,
    ww: int,
    tx: int,
    ty: int,
    diagonal: bool,
) -> int:
    """Rebuild the heap from its distinct OPEN nodes (<= n of them) with their
    current keys (A*'s ``gfix + fixed_h``, or greedy's h); returns the new size."""
    m = heap_open_nodes(hn, n_open, stamp, gen)
    n_open = 0
    for i in range(m):
        v = hn[i]
        if astar:
            key = float(gfix[v] + fixed_h(v % ww, v // ww, tx, ty, diagonal))
        else:
            key = octile(v % ww, v // ww, tx, ty, diagonal)
        n_open = heap_push(hk, hn, n_open, key, v)
    if n_open + 8 > hk.shape[0]:  # cannot happen with the Workspace's 2n + 8
        raise MemoryError("OPEN list buffer too small")
    return n_open


# A*'s OPEN list: the buckets of queues.py (f-width 1 / BUCKETS_PER_UNIT).
# Only the lowest bucket is ordered, by a heap; the others are linked lists.
# A fixed-point key's bucket is key >> BUCKET_SHIFT.
BUCKET_SHIFT = FP_BITS - (BUCKETS_PER_UNIT.bit_length() - 1)


@njit(cache=True)
def node_xy(v: int, ww: int, inv_ww: float) -> tuple[int, int]:
    """Padded-window coordinates (x, y) of node ``v``, for ``inv_ww = 1 / ww``.

    The row is found by a multiplication, not a division (a division is a
    large part of a search where most expansions also drain a bucket).  It is exact for
    nodes below 2**31: ``(v + 0.5) / ww`` is at least ``0.5 / ww`` from an
    integer, far more than the rounding error.
    """
    y = int((v + 0.5) * inv_ww)
    return v - y * ww, y


@njit(cache=True)
def astar_buckets(
    a: SearchArrays, ww: int, s: int, t: int, tx: int, ty: int, diagonal: bool, stop_at_goal: bool, gen: int
) -> tuple[int, bool, bool]:
    """A* whose OPEN list is a bucket queue with a heap for the lowest bucket.

    A child goes to the bucket of its key f = g + h (octile h), a doubly
    linked list through the nodes, unless it falls in the bucket being
    expanded: then onto the heap, or onto a LIFO plateau stack when its key
    equals the key being expanded (the latest generated first along a
    plateau of the octile heuristic, without heap operations).  When stack
    and heap are empty, the next non-empty bucket (found in a bitmap) is
    moved onto them.  Nodes therefore close in the order of their keys, as
    with one heap over all of OPEN; only the order among equal keys differs.
    An improved node leaves its bucket's list (the links make that O(1)) or,
    in the lowest bucket, is pushed again and its stale entry skipped.  An OPEN
    node is in a list exactly when the bucket of its key is above the lowest
    one: the lowest bucket only moves up, to the next non-empty list, which it
    then empties onto the stack and heap (or, when it holds one node, as
    most do on mazes, expands that node at once).  An empty bucket's head is
    -1, so a node joins a list without a branch: the back link of the old
    head goes to node 0, a ring cell that is never in OPEN.
    Costs are fixed point (``FP_ONE``).  At the end ``g`` gets them as
    floats (1e-11 high per diagonal step, from FP_SQRT2's rounding): the
    goal's when the search stopped there, else every closed node's.
    ``a`` is the workspace's :class:`~.workspace.SearchArrays`.
    """
    # Locals, read once: the loops then index plain arrays.
    codes = a.codes
    g = a.g
    parent = a.parent
    stamp = a.stamp
    hk = a.hk
    hn = a.hn
    closed = a.closed
    bins = a.bins
    n = g.shape[0]
    if bins.shape[0] < bins_size(n):
        raise ValueError("bins is shorter than bins_size(n)")
    # A node's cost and links share one 16-byte record: one cache line, not
    # two.  The 8-byte words come first, so they are aligned.
    record = bins[: 4 * n]
    gfix = record.view(np.int64).reshape((n, 2))[:, 0]
    links = record.reshape((n, 4))[:, 2:]  # next, previous (or -(bucket + 1) for a list's first)
    o = 4 * n + 2 * N_BUCKET_WORDS
    bitmap = bins[4 * n : o].view(np.uint64)
    bitmap[:] = 0
    summary = np.uint64(0)  # a bit per non-zero word of bitmap
    stack = bins[o : o + n]
    heads = bins[o + n : o + n + N_BUCKETS]
    heads[:] = -1  # an empty bucket's head is -1: an insertion then needs no branch
    off = move_offsets(ww)
    cap = hk.shape[0]
    inv_ww = 1.0 / ww

    gfix[s] = 0
    f0 = fixed_h(s % ww, s // ww, tx, ty, diagonal)
    f_cur = float(f0)  # keys are exact in a float up to costs of 2**21
    cur = f0 >> BUCKET_SHIFT  # the lowest bucket, counted without wrapping
    stack[0] = s
    n_stack = 1
    n_open = 0
    n_closed = 0
    goal_closed = False
    hit_border = False

    while True:
        # Take the OPEN node of least key and move it to CLOSE.
        if n_stack > 0:
            n_stack -= 1
            u = stack[n_stack]
        elif n_open > 0:
            u = hn[0]
            f_cur = hk[0]
            n_open = heap_pop(hk, hn, n_open)
        else:
            slot = next_bucket(bitmap, summary, (cur + 1) & BUCKET_MASK)
            if slot < 0:
                break  # OPEN is empty
            cur += (slot - cur) & BUCKET_MASK
            wi = np.uint64(slot >> 6)
            bitmap[wi] &= ~(np.uint64(1) << np.uint64(slot & 63))
            if bitmap[wi] == 0:
                summary &= ~(np.uint64(1) << wi)
            v = heads[slot]
            heads[slot] = -1
            if links[v, 0] < 0:
                # One node (most drains on a maze): expand it at once.
                vx, vy = node_xy(v, ww, inv_ww)
                f_cur = float(gfix[v] + fixed_h(vx, vy, tx, ty, diagonal))
                u = v
            else:
                # Its nodes go onto the stack while their keys equal the least
                # seen (usually all of them do), the others onto the heap.
                f_cur = math.inf
                while v >= 0:
                    vx, vy = node_xy(v, ww, inv_ww)
                    key = float(gfix[v] + fixed_h(vx, vy, tx, ty, diagonal))
                    if key < f_cur:  # a new least key: the stack's nodes go to the heap
                        for i in range(n_stack):
                            if n_open + 8 > cap:
                                n_open = _compact_heap(
                                    hk, hn, n_open, stamp, gen, gfix, True, ww, tx, ty, diagonal
                                )
                            n_open = heap_push(hk, hn, n_open, f_cur, stack[i])
                        n_stack = 0
                        f_cur = key
                    if key == f_cur:
                        stack[n_stack] = v
                        n_stack += 1
                    else:
                        if n_open + 8 > cap:
                            n_open = _compact_heap(
                                hk, hn, n_open, stamp, gen, gfix, True, ww, tx, ty, diagonal
                            )
                        n_open = heap_push(hk, hn, n_open, key, v)
                    v = links[v, 0]
                for i in range(n_stack // 2):  # the list is newest first: let that pop first
                    stack[i], stack[n_stack - 1 - i] = stack[n_stack - 1 - i], stack[i]
                # Expand the first of them now (the stack is not empty: each new
                # least key goes onto it), saving a second trip round the loop.
                n_stack -= 1
                u = stack[n_stack]
        if stamp[u] != gen:
            continue  # a stale entry of a node closed already
        stamp[u] = -gen
        closed[n_closed] = u
        n_closed += 1
        if u == t:
            goal_closed = True
            if stop_at_goal:
                break
        if n_open + 8 > cap:
            n_open = _compact_heap(hk, hn, n_open, stamp, gen, gfix, True, ww, tx, ty, diagonal)

        # Expand its children with the cost of Eq. (1): the orthogonal moves,
        # then the diagonal ones, in two loops with the relaxation written
        # twice, as in dijkstra_buckets (says why).  The bucket bit updates
        # are written out too (here and at the drain): numba counts the
        # references of each array argument of a helper on every call.
        # tests/test_planners.py checks that the copies stay the same.
        gu = gfix[u]
        ux, uy = node_xy(u, ww, inv_ww)
        ng = gu + FP_ONE
        blocked = 0  # a bit per blocked orthogonal neighbour (see DIAG_CORNERS)
        for k in range(4):
            v = np.uint64(u + off[k])  # unsigned, as in dijkstra_buckets (says why)
            c = codes[v]
            if c == C_BLOCKED:
                blocked |= 1 << k
                continue
            if c == C_OUTSIDE:
                hit_border = True
                continue
            sv = stamp[v]
            if sv == -gen:
                continue  # closed: with a consistent h its g is final
            if sv != gen or ng < gfix[v]:
                hv = fixed_h(ux + DX[k], uy + DY[k], tx, ty, diagonal)
                if sv == gen and (gfix[v] + hv) >> BUCKET_SHIFT > cur:  # in a list: leave it
                    p = links[v, 1]
                    q = links[v, 0]
                    if p >= 0:
                        links[p, 0] = q
                    else:
                        heads[-p - 1] = q
                        if q < 0:  # the list is empty now
                            wi = np.uint64((-p - 1) >> 6)
                            bitmap[wi] &= ~(np.uint64(1) << np.uint64((-p - 1) & 63))
                            if bitmap[wi] == 0:
                                summary &= ~(np.uint64(1) << wi)
                    if q >= 0:
                        links[q, 1] = p
                stamp[v] = gen
                gfix[v] = ng
                parent[v] = u
                f = ng + hv
                key = float(f)
                b = f >> BUCKET_SHIFT
                if b <= cur:  # the lowest bucket
                    if key == f_cur and n_stack < n:
                        stack[n_stack] = v
                        n_stack += 1
                    else:
                        n_open = heap_push(hk, hn, n_open, key, v)
                else:
                    slot = b & BUCKET_MASK
                    wi = np.uint64(slot >> 6)
                    bitmap[wi] |= np.uint64(1) << np.uint64(slot & 63)
                    summary |= np.uint64(1) << wi
                    head = heads[slot]  # -1 if empty: then node 0 (a ring cell) takes the write
                    links[v, 0] = head
                    links[np.uint64(max(head, 0)), 1] = v
                    heads[slot] = v
                    links[v, 1] = -(slot + 1)
        if not diagonal or (blocked & 0b0101) == 0b0101 or (blocked & 0b1010) == 0b1010:
            continue  # both x or both y neighbours blocked: no diagonal move
        ng = gu + FP_SQRT2
        for k in range(4, 8):  # no corner cutting: both orthogonal neighbours passable
            if blocked & DIAG_CORNERS[k - 4]:
                continue
            v = np.uint64(u + off[k])
            c = codes[v]
            if c == C_BLOCKED:
                continue
            if c == C_OUTSIDE:
                hit_border = True
                continue
            sv = stamp[v]
            if sv == -gen:
                continue  # closed: with a consistent h its g is final
            if sv != gen or ng < gfix[v]:
                hv = fixed_h(ux + DX[k], uy + DY[k], tx, ty, diagonal)
                if sv == gen and (gfix[v] + hv) >> BUCKET_SHIFT > cur:  # in a list: leave it
                    p = links[v, 1]
                    q = links[v, 0]
                    if p >= 0:
                        links[p, 0] = q
                    else:
                        heads[-p - 1] = q
                        if q < 0:  # the list is empty now
                            wi = np.uint64((-p - 1) >> 6)
                            bitmap[wi] &= ~(np.uint64(1) << np.uint64((-p - 1) & 63))
                            if bitmap[wi] == 0:
                                summary &= ~(np.uint64(1) << wi)
                    if q >= 0:
                        links[q, 1] = p
                stamp[v] = gen
                gfix[v] = ng
                parent[v] = u
                f = ng + hv
                key = float(f)
                b = f >> BUCKET_SHIFT
                if b <= cur:  # the lowest bucket
                    if key == f_cur and n_stack < n:
                        stack[n_stack] = v
                        n_stack += 1
                    else:
                        n_open = heap_push(hk, hn, n_open, key, v)
                else:
                    slot = b & BUCKET_MASK
                    wi = np.uint64(slot >> 6)
                    bitmap[wi] |= np.uint64(1) << np.uint64(slot & 63)
                    summary |= np.uint64(1) << wi
                    head = heads[slot]  # -1 if empty: then node 0 (a ring cell) takes the write
                    links[v, 0] = head
                    links[np.uint64(max(head, 0)), 1] = v
                    heads[slot] = v
                    links[v, 1] = -(slot + 1)
    # The costs as floats: the goal's, or every closed node's for a search
    # that ran on (a pass over all of CLOSE is not free, so only then).
    if stop_at_goal and goal_closed:
        g[t] = gfix[t] * FP_SCALE
    else:
        for i in range(n_closed):
            v = closed[i]
            g[v] = gfix[v] * FP_SCALE
    return n_closed, goal_closed, hit_border


@njit(cache=True)
def greedy_best_first(
    a: SearchArrays, ww: int, s: int, t: int, tx: int, ty: int, diagonal: bool, stop_at_goal: bool, gen: int
) -> tuple[int, bool, bool]:
    """Greedy best-first search (key h alone) with a binary heap as the OPEN list.

    Its keys can fall as well as rise, so A*'s bucket window does not apply.
    Children whose key equals the key being expanded skip the heap: they go
    on a LIFO stack (in ``bins``) that is emptied before the heap is popped again.
    ``a`` is the workspace's :class:`~.workspace.SearchArrays`.
    """
    codes = a.codes
    g = a.g
    parent = a.parent
    stamp = a.stamp
    hk = a.hk
    hn = a.hn
    closed = a.closed
    stack = a.bins
    n_dirs = 8 if diagonal else 4
    off = move_offsets(ww)
    cap = hk.shape[0]
    no_costs = np.empty(0, dtype=np.int64)  # for _compact_heap: greedy keys need no g
    n_open = heap_push(hk, hn, 0, octile(s % ww, s // ww, tx, ty, diagonal), s)
    n_stack = 0
    f_cur = 0.0
    n_closed = 0
    goal_closed = False
    hit_border = False

    while n_stack > 0 or n_open > 0:
        if n_stack > 0:
            n_stack -= 1
            u = stack[n_stack]
        else:
            u = hn[0]
            f_cur = hk[0]
            n_open = heap_pop(hk, hn, n_open)
        if stamp[u] != gen:
            continue  # a stale entry of a node closed already
        stamp[u] = -gen
        closed[n_closed] = u
        n_closed += 1
        if u == t:
            goal_closed = True
            if stop_at_goal:
                break
        if n_open + 8 > cap:
            n_open = _compact_heap(hk, hn, n_open, stamp, gen, no_costs, False, ww, tx, ty, diagonal)

        gu = g[u]
        ux = u % ww
        uy = u // ww
        for k in range(n_dirs):
            v = np.uint64(u + off[k])  # unsigned, as in dijkstra_buckets (says why)
            c = codes[v]
            if c == C_BLOCKED:
                continue
            if k >= 4:
                if codes[np.uint64(u + DX[k])] == C_BLOCKED or codes[np.uint64(u + DY[k] * ww)] == C_BLOCKED:
                    continue
                ng = gu + SQRT2
            else:
                ng = gu + 1.0
            if c == C_OUTSIDE:
                hit_border = True
                continue
            sv = stamp[v]
            if sv == -gen:
                continue  # closed (a shorter way to it may exist: not reopened)
            if sv != gen or ng < g[v]:
                stamp[v] = gen
                g[v] = ng
                parent[v] = u
                key = octile(ux + DX[k], uy + DY[k], tx, ty, diagonal)
                if key == f_cur:
                    stack[n_stack] = v
                    n_stack += 1
                else:
                    n_open = heap_push(hk, hn, n_open, key, v)
    return n_closed, goal_closed, hit_border
