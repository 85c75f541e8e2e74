"""The one grid-search kernel that Dijkstra, A*, replanning A* and D++ share.

Everything here is compiled with numba (``cache=True``) and is the only copy of
the search: there is no separate "slow reference" version.

Moves follow the paper's Eq. (1) and the Moving AI rules: 8-connected (or
4-connected), orthogonal step 1, diagonal step sqrt(2), and no corner cutting
(a diagonal move needs both orthogonal neighbours passable).

A search runs inside a rectangular *window* ``[x0, x1] x [y0, y1]`` of the map
(inclusive).  Known-map planners pass the whole map; D++ passes its DETECTIVE
RANGE.  Per-node search state lives in a :class:`Workspace` indexed by the
cell's position *inside the window*, so a D++ cycle touches only window-sized
memory.  Nodes carry a generation stamp: a node whose stamp is not the current
generation is unseen, so nothing is ever cleared between searches.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
# LLVM's cttz, one instruction: numba's own intrinsic (in numba since before 0.59, our
# lowest version), though not in its documented API
from numba.cpython.unsafe.numbers import trailing_zeros

from ..world.moves import DX, DY, SQRT2, can_step, octile, passable, path_length  # noqa: F401

# The orthogonal moves (bits k = 0..3) that each diagonal k = 4..7 needs free:
# the orthogonal loop notes which are blocked, so the diagonal one reads no
# corner cell again, and is skipped when both x or both y neighbours are
# blocked, as in a corridor (the two: 0.80x to 0.88x the time of a Dijkstra
# search on maze512-1-0 in three runs).
DIAG_CORNERS = np.array([0b0011, 0b0110, 0b1100, 0b1001], dtype=np.int64)


# Cell codes of the padded window a search runs on.  The window is copied with
# a one-cell ring around it, so the inner loop needs no bounds checks: a ring
# cell is BLOCKED (off the map or an obstacle) or OUTSIDE (passable, but beyond
# the window: reaching it means a wider window would see more).
MODE_DIJKSTRA = 0
MODE_ASTAR = 1
MODE_GREEDY = 2

C_OPEN = 0
C_BLOCKED = 1
C_OUTSIDE = 2


@njit(cache=True)
def build_codes(state, allow_unknown, x0, y0, x1, y1, codes):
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


# --------------------------------------------------------------------------
# OPEN list: a binary heap of (key, node) with lazy deletion: an improved node
# is pushed again and its stale entries are skipped when popped.  Keys sit in
# the heap itself (no indirection into node arrays) and are compared alone:
# order among equal keys is left to the callers (A*'s plateau stack below).
# One float key per entry keeps the sift loops short and free of branches
# that the CPU cannot predict.  (A* keeps only its lowest bucket here; greedy
# search keeps all of OPEN.)
# --------------------------------------------------------------------------
@njit(cache=True)
def heap_push(hk, hn, n, key, node):
    """Add ``(key, node)`` to the heap of size ``n``; returns the new size."""
    i = n
    while i > 0:
        p = (i - 1) >> 1
        if key >= hk[p]:
            break
        hk[i] = hk[p]
        hn[i] = hn[p]
        i = p
    hk[i] = key
    hn[i] = node
    return n + 1


@njit(cache=True)
def heap_pop(hk, hn, n):
    """Remove the top entry (read it first from ``hn[0]``); returns the new size.

    Floyd's variant: the hole at the root walks down to a leaf along the
    smaller child (one comparison per level, added to the index: no branch), and
    the last entry then sifts up from there, which is rarely more than a level.
    """
    n -= 1
    key = hk[n]
    node = hn[n]
    i = 0
    c = 1
    while c + 1 < n:
        c += hk[c + 1] < hk[c]
        hk[i] = hk[c]
        hn[i] = hn[c]
        i = c
        c = 2 * c + 1
    if c < n:
        hk[i] = hk[c]
        hn[i] = hn[c]
        i = c
    while i > 0:
        p = (i - 1) >> 1
        if key >= hk[p]:
            break
        hk[i] = hk[p]
        hn[i] = hn[p]
        i = p
    hk[i] = key
    hn[i] = node
    return n


@njit(cache=True)
def heap_open_nodes(hn, n, stamp, gen):
    """Move the distinct OPEN nodes (``stamp == gen``) of the heap's ``n``
    entries to ``hn[:m]`` and return ``m``; stale entries and duplicates go.

    The caller re-pushes them with their current keys (``heap_push`` at size
    ``i`` only writes ``hn[:i + 1]``, so it can refill the heap in place).
    """
    m = 0
    for i in range(n):
        v = hn[i]
        if stamp[v] != gen:
            continue
        stamp[v] = gen + 1  # first entry of v: keep it, skip later duplicates
        hn[m] = v
        m += 1
    for i in range(m):
        stamp[hn[i]] = gen
    return m


# --------------------------------------------------------------------------
# The search
# --------------------------------------------------------------------------
@njit(cache=True)
def move_offsets(ww):
    """Node offsets ``DY[k] * ww + DX[k]`` of the eight moves in a padded window."""
    off = np.empty(8, dtype=np.int64)
    for k in range(8):
        off[k] = DY[k] * ww + DX[k]
    return off


@njit(cache=True)
def grid_search(codes, ww, s, t, tx, ty, diagonal, mode, stop_at_goal,
                g, parent, stamp, hk, hn, closed, bins, gen):
    """Dijkstra, A* or greedy best-first search on a padded window.

    ``mode`` is ``MODE_DIJKSTRA`` (key g), ``MODE_ASTAR`` (key g + h, h the
    octile distance) or ``MODE_GREEDY`` (key h).  ``codes`` comes from
    :func:`build_codes`; ``s`` is the start node, ``t`` the goal node (-1 when
    the goal lies outside the window) and (tx, ty) the goal in padded-window
    coordinates, for the heuristic.  The CLOSE list is ``closed``, in closing
    order.  A node is open when ``stamp == gen`` and closed when
    ``stamp == -gen``; ``g`` holds the cost of every closed node, except that
    A* stopped at the goal fills in the goal's alone.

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
    stamp[s] = gen
    g[s] = 0.0
    parent[s] = -1
    if mode == MODE_DIJKSTRA:
        return _dijkstra_buckets(codes, ww, s, t, diagonal, stop_at_goal, g, parent, stamp,
                                 closed, bins, gen)
    if mode == MODE_ASTAR:
        return _astar_buckets(codes, ww, s, t, tx, ty, diagonal, stop_at_goal,
                              g, parent, stamp, hk, hn, closed, bins, gen)
    return _greedy_best_first(codes, ww, s, t, tx, ty, diagonal, stop_at_goal,
                              g, parent, stamp, hk, hn, closed, bins, gen)


@njit(cache=True)
def _dijkstra_buckets(codes, ww, s, t, diagonal, stop_at_goal, g, parent, stamp, closed, bins, gen):
    """Dijkstra with an OPEN list of cost buckets [k, k+1).

    Every step costs at least 1, so no node of bucket k can improve another
    node of bucket k: when bucket k is the lowest non-empty one, all its nodes
    are final, in any order.  Steps cost at most sqrt(2) < 2, so only buckets
    k, k+1 and k+2 are ever in use: three rotating slots of ``bins`` (``n``
    nodes each) hold them, and the whole search needs no heap.  The distances and
    the set of closed cells are exactly a heap Dijkstra's; only the order of
    closing within a bucket, and the parent among equal-cost paths, may differ.
    """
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
            # therefore written twice (also in _astar_buckets): one loop over
            # the 8 moves cost 10% to 35% more on whole Moving AI maps (5% in
            # D++ windows), and so did two halves of one nested loop; a call
            # to a helper taking the arrays cost 3x to 6x (numba passes each
            # array as a struct and counts its references, per call).  A table
            # of moves indexed by the blocked neighbours was 20% faster on
            # uniformly random obstacles but 1.4-1.6x slower on the Moving AI
            # maps, whose tests the CPU predicts well, so the tests stay.
            ng = gu + 1.0
            blocked = 0  # a bit per blocked orthogonal neighbour (see DIAG_CORNERS)
            for d in range(4):  # (k is the bucket)
                # Unsigned: numba then skips the negative-index wraparound on
                # every access (the padded window keeps neighbours >= 0); that
                # was 12-16% of a whole-map search.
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
# unless the paths' diagonal counts differ by more than 55,000 (the first
# misordered pair of this rounding needs 275,807, and differs by 2.6e-6);
# keys are exact as floats up to costs of 2**21 (beyond, distinct keys may
# merge, which keeps their order); int64 holds costs up to 2**31.
FP_BITS = 32
FP_ONE = 1 << FP_BITS
FP_SQRT2 = 6074001000  # round(sqrt(2) * 2**32)
FP_SCALE = 1.0 / FP_ONE


@njit(cache=True)
def fixed_h(x, y, tx, ty, diagonal):
    """The octile (or Manhattan) distance to (tx, ty) in A*'s fixed point."""
    dx = np.int64(abs(x - tx))  # int64 also without the JIT, where x may be int32
    dy = np.int64(abs(y - ty))
    if diagonal:
        m = min(dx, dy)
        return (dx + dy - 2 * m) * FP_ONE + m * FP_SQRT2
    return (dx + dy) * FP_ONE


@njit(cache=True)
def _compact_heap(hk, hn, n_open, stamp, gen, gfix, astar, ww, tx, ty, diagonal):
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


# A*'s OPEN list: buckets of f-width 1 / BUCKETS_PER_UNIT in a circular array.
# The heuristics here are consistent, so a child's key lies in
# [f_cur, f_cur + 2 * step]: every OPEN key is within 2 sqrt(2) < 4 of the key
# being expanded, and 4 units of buckets hold all of OPEN with no collision.
# Only the lowest bucket is ordered, by a heap; the others are linked lists.
# (1/1024 measured faster than 1/4096 and 1/256: the heads fit the L1 cache.)
BUCKETS_PER_UNIT = 1024
# a fixed-point key's bucket is key >> BUCKET_SHIFT
BUCKET_SHIFT = FP_BITS - (BUCKETS_PER_UNIT.bit_length() - 1)
N_BUCKETS = 4 * BUCKETS_PER_UNIT
BUCKET_MASK = N_BUCKETS - 1
# The bitmap of non-empty buckets, in 64-bit words, and a summary word with a
# bit per non-zero word: the next non-empty bucket is then two bit scans away,
# however far (on maze512-1-0, where most buckets hold one node, walking the
# words instead cost 3.5% of a search).
N_BUCKET_WORDS = N_BUCKETS // 64
assert N_BUCKET_WORDS <= 64, "the summary word has a bit per bitmap word"


@njit(cache=True)
def bins_size(n: int) -> int:
    """Length of the Workspace's ``bins`` for ``n`` nodes: Dijkstra's three
    cost buckets of ``n`` each; greedy search's plateau stack; or A*'s
    record per node (fixed-point cost and two links, ``4 n``), bucket
    bitmap, plateau stack (``n``) and bucket heads."""
    return 5 * n + 2 * N_BUCKET_WORDS + N_BUCKETS


@njit(cache=True)
def _next_bucket(bitmap, summary, slot):
    """The first non-empty bucket at or after ``slot``, circularly; -1 if none.

    ``bitmap`` has a bit per bucket, ``summary`` a bit per non-zero word of it.
    """
    wi = slot >> 6
    word = bitmap[np.uint64(wi)] & (np.uint64(0xFFFFFFFFFFFFFFFF) << np.uint64(slot & 63))
    if word != 0:
        return (wi << 6) + np.int64(trailing_zeros(word))
    later = summary & ~((np.uint64(2) << np.uint64(wi)) - np.uint64(1))  # the words after wi
    if later == 0:
        later = summary  # round the circle (to the buckets below slot)
        if later == 0:
            return -1
    wi = np.int64(trailing_zeros(later))
    return (wi << 6) + np.int64(trailing_zeros(bitmap[np.uint64(wi)]))


@njit(cache=True)
def node_xy(v, ww, inv_ww):
    """Padded-window coordinates (x, y) of node ``v``, for ``inv_ww = 1 / ww``.

    The row is found by a multiplication, not a division (7% of a search on
    maze512-1-0, where most expansions also drain a bucket).  It is exact for
    nodes below 2**31: ``(v + 0.5) / ww`` is at least ``0.5 / ww`` from an
    integer, far more than the rounding error.
    """
    y = int((v + 0.5) * inv_ww)
    return v - y * ww, y


@njit(cache=True)
def _astar_buckets(codes, ww, s, t, tx, ty, diagonal, stop_at_goal,
                   g, parent, stamp, hk, hn, closed, bins, gen):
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
    """
    n = g.shape[0]
    if bins.shape[0] < bins_size(n):
        raise ValueError("bins is shorter than bins_size(n)")
    # A node's cost and links share one 16-byte record: one cache line, not
    # two (6% on Berlin_0_1024).  The 8-byte words come first, so
    # they are aligned.
    record = bins[:4 * n]
    gfix = record.view(np.int64).reshape((n, 2))[:, 0]
    links = record.reshape((n, 4))[:, 2:]  # next, previous (or -(bucket + 1) for a list's first)
    o = 4 * n + 2 * N_BUCKET_WORDS
    bitmap = bins[4 * n:o].view(np.uint64)
    bitmap[:] = 0
    summary = np.uint64(0)  # a bit per non-zero word of bitmap
    stack = bins[o:o + n]
    heads = bins[o + n:o + n + N_BUCKETS]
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
            slot = _next_bucket(bitmap, summary, (cur + 1) & BUCKET_MASK)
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
                                n_open = _compact_heap(hk, hn, n_open, stamp, gen, gfix, True,
                                                       ww, tx, ty, diagonal)
                            n_open = heap_push(hk, hn, n_open, f_cur, stack[i])
                        n_stack = 0
                        f_cur = key
                    if key == f_cur:
                        stack[n_stack] = v
                        n_stack += 1
                    else:
                        if n_open + 8 > cap:
                            n_open = _compact_heap(hk, hn, n_open, stamp, gen, gfix, True,
                                                   ww, tx, ty, diagonal)
                        n_open = heap_push(hk, hn, n_open, key, v)
                    v = links[v, 0]
                for i in range(n_stack // 2):  # the list is newest first: let that pop first
                    stack[i], stack[n_stack - 1 - i] = stack[n_stack - 1 - i], stack[i]
                # Expand the first of them now (the stack is not empty: each new
                # least key goes onto it): a second trip round the loop cost ~3% on mazes.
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
        # twice, as in _dijkstra_buckets (says why).  The bucket bit updates
        # are written out too (here and at the drain): as helper functions
        # taking the bitmap they cost 1-8% (numba counts the references of
        # each array argument on every call).
        gu = gfix[u]
        ux, uy = node_xy(u, ww, inv_ww)
        ng = gu + FP_ONE
        blocked = 0  # a bit per blocked orthogonal neighbour (see DIAG_CORNERS)
        for k in range(4):
            v = np.uint64(u + off[k])  # unsigned, as in _dijkstra_buckets (says why)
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
    # that ran on (a pass over all of CLOSE costs ~7% of a maze search).
    if stop_at_goal and goal_closed:
        g[t] = gfix[t] * FP_SCALE
    else:
        for i in range(n_closed):
            v = closed[i]
            g[v] = gfix[v] * FP_SCALE
    return n_closed, goal_closed, hit_border


@njit(cache=True)
def _greedy_best_first(codes, ww, s, t, tx, ty, diagonal, stop_at_goal,
                       g, parent, stamp, hk, hn, closed, stack, gen):
    """Greedy best-first search (key h alone) with a binary heap as the OPEN list.

    Its keys can fall as well as rise, so A*'s bucket window does not apply.
    Children whose key equals the key being expanded skip the heap: they go
    on a LIFO ``stack`` that is emptied before the heap is popped again.
    """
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
            v = np.uint64(u + off[k])  # unsigned, as in _dijkstra_buckets (says why)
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


@njit(cache=True)
def trace_path(parent, node, x0, y0, ww):
    """Cells from the search's start to ``node`` as an (n, 2) array of (x, y).

    ``(x0, y0)`` is the map cell of the window's first inner node, i.e. node
    ``v`` is cell ``(x0 - 1 + v % ww, y0 - 1 + v // ww)``.
    """
    n = 0
    v = node
    while v >= 0:
        n += 1
        v = parent[v]
    out = np.empty((n, 2), dtype=np.int64)
    v = node
    for i in range(n - 1, -1, -1):
        out[i, 0] = x0 - 1 + v % ww
        out[i, 1] = y0 - 1 + v // ww
        v = parent[v]
    return out


# --------------------------------------------------------------------------
# Workspace
# --------------------------------------------------------------------------
@njit(cache=True)
def next_gen(stamp, genbox):
    """A fresh generation stamp; stamps are cleared once every ~2**30 searches."""
    if genbox[0] >= 1073741000:
        stamp[:] = 0
        genbox[0] = 0
    genbox[0] += 1
    return genbox[0]


class Workspace:
    """Reusable per-node search arrays, grown on demand, never cleared.

    Parameters
    ----------
    capacity : int
        Number of padded-window nodes the arrays can hold: ``(w + 2) * (h + 2)``
        for a ``w`` x ``h`` window.
    """

    def __init__(self, capacity: int):
        self.capacity = 0
        self.ensure(max(9, int(capacity)))

    @staticmethod
    def nodes_for(width: int, height: int) -> int:
        """Capacity needed for a ``width`` x ``height`` window."""
        return (width + 2) * (height + 2)

    def ensure(self, n: int) -> None:
        """Grow to hold at least ``n`` nodes (a no-op when it already does)."""
        if n <= self.capacity:
            return
        self.capacity = int(n)
        self.codes = np.empty(n, dtype=np.uint8)
        self.g = np.empty(n, dtype=np.float64)
        self.parent = np.empty(n, dtype=np.int32)
        self.stamp = np.zeros(n, dtype=np.int32)
        self.closed = np.empty(n, dtype=np.int32)
        # Dijkstra's three cost buckets, or A*'s stack, links and buckets: see bins_size.
        self.bins = np.empty(bins_size(n), dtype=np.int32)
        # Lazy deletion keeps stale entries; 2n + 8 bounds the heap because it
        # is compacted (to <= n live entries) whenever it is nearly full.
        self.hk = np.empty(2 * n + 8, dtype=np.float64)
        self.hn = np.empty(2 * n + 8, dtype=np.int32)
        self.genbox = np.zeros(1, dtype=np.int64)

    @property
    def arrays(self) -> tuple:
        """The arrays in the order ``grid_search`` takes them after its scalars."""
        return (self.g, self.parent, self.stamp, self.hk, self.hn, self.closed, self.bins)

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.codes, *self.arrays))
