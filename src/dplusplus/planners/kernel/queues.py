"""The priority queues of the planners: one lazy-deletion binary heap, one
indexed binary heap, and the bitmap of A*'s bucket queue.

Two binary heaps, because two kinds of user need different things:

* :func:`heap_push` / :func:`heap_pop` (**lazy deletion**) serve the kernel's
  A* and greedy search and the real-time planners' lookahead A*.  An improved
  node is pushed again and its stale entries are skipped when popped, so an
  entry is just a key and a node: no per-node slot index to keep up to date
  on every move of a sift, which is what the kernel's inner loops can afford.
  Keys sit in the heap itself (no indirection into node arrays).  The key is
  one float, or, with the optional ``ht`` array, a pair ``(key, tie)``
  compared lexicographically (the lookahead A* breaks ties in f by -g).
  Without ``ht`` the tie code is pruned when numba compiles the function, so
  the kernel's one-float heap pays nothing for it.  Order among entries with
  equal keys is left to the callers (A*'s plateau stack).  The heap holds
  stale entries, so its arrays are sized by the caller, who compacts it with
  :func:`heap_open_nodes` when it is nearly full.
* :func:`heap_insert`, :func:`heap_update`, :func:`heap_remove` on an
  :class:`IndexedHeap` (**decrease-key**) serve D* and D* Lite, which must
  change or delete the entry of an arbitrary queued vertex and ask "is u
  queued?" at every UpdateVertex: lazy deletion cannot answer that, nor
  remove an entry.  See below.

A*'s OPEN list above its lowest bucket is a circular array of ``N_BUCKETS``
linked lists with a bitmap of the non-empty ones (:func:`next_bucket`); the
lists themselves live in A* (``astar.py``), whose inner loop updates them in
place.

Indexed heap
------------
The incremental planners need more than push and pop.  D* Lite's ``U.Update``
and ``U.Remove`` and D*'s INSERT of a state already on the OPEN list change or
delete the entry of an arbitrary vertex, and "is u in U?" is asked at every
UpdateVertex.  This heap therefore records, for every node of the map, the slot
that holds it (``pos``, -1 when the node is not queued): membership is one array
read, and update (decrease- or increase-key) and removal are one O(log n) sift.

A node is queued at most once, so one slot per map node is always enough and
the arrays are allocated once per map.  Keys are pairs compared
lexicographically: ``[k1; k2]`` in D* Lite, ``[f_B; k]`` in D*.  A slot's key
sits next to it in ``keys`` (not behind an index into per-node arrays), so a
sift reads contiguous memory.

Key components are path costs, sums of steps of 1 and sqrt(2) (plus a
heuristic and D* Lite's k_m).  Two sums that are equal in exact arithmetic can
differ by a few ulps in floating point, and that must not decide the order:
both algorithms break ties in the first component with the second one, and D*
Lite is only correct if they do (a vertex whose k1 ties with the robot's must
be expanded when its k2 is smaller).  :func:`key_less` therefore takes
components closer than :data:`KEY_TOL` as equal.  Distinct sums of ``a`` unit
and ``b`` diagonal steps differ by at least about ``1 / (3 b)``, far above
``KEY_TOL`` for any map that fits in memory, and rounding errors stay far
below it, so the order is that of exact arithmetic.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

# LLVM's cttz, one instruction: numba's own intrinsic (in numba since before 0.59, our
# lowest version), though not in its documented API
from numba.cpython.unsafe.numbers import trailing_zeros

if TYPE_CHECKING:
    from typing import Any, TypeAlias

    from numpy.typing import NDArray

    #: an integer scalar as the kernels get them: Python's, or read from an array
    Int: TypeAlias = int | np.integer[Any]


# --------------------------------------------------------------------------
# The lazy-deletion heap
# --------------------------------------------------------------------------
# The helper takes the keys read by the caller, so that without a tie array
# it is one comparison of two floats, as in a hand-written one-key heap.
@njit(cache=True)
def _stops_below(
    key: float, tie: float, parent: float, ht: NDArray[np.float64] | None, p: int, equal_rises: bool
) -> bool:
    """Whether an entry ``(key, tie)`` sifting up stays below parent ``p``
    (key ``parent``).

    It rises above a parent that orders after it and, with ``equal_rises``,
    above one equal to it on both key and tie.
    """
    if ht is None:
        return key >= parent
    if equal_rises:
        return parent < key or (parent == key and ht[p] < tie)
    return key > parent or (key == parent and tie >= ht[p])


@njit(cache=True)
def _tie(ht: NDArray[np.float64] | None, i: int) -> float:
    """Entry ``i``'s tie (0 without a tie array)."""
    if ht is None:
        return 0.0
    return float(ht[i])


@njit(cache=True)
def heap_push(
    hk: NDArray[np.float64],
    hn: NDArray[np.int32],
    n: int,
    key: float,
    node: Int,
    ht: NDArray[np.float64] | None = None,
    tie: float = 0.0,
) -> int:
    """Add ``(key, node)`` (with ``tie`` in ``ht``) to the heap of size ``n``;
    returns the new size."""
    i = n
    while i > 0:
        p = (i - 1) >> 1
        if _stops_below(key, tie, hk[p], ht, p, False):
            break
        hk[i] = hk[p]
        if ht is not None:
            ht[i] = ht[p]
        hn[i] = hn[p]
        i = p
    hk[i] = key
    if ht is not None:
        ht[i] = tie
    hn[i] = node
    return n + 1


@njit(cache=True)
def heap_pop(
    hk: NDArray[np.float64], hn: NDArray[np.int32], n: int, ht: NDArray[np.float64] | None = None
) -> int:
    """Remove the top entry (read it first from ``hn[0]``, ``hk[0]``); returns the new size.

    Floyd's variant: the hole at the root walks down to a leaf along the
    smaller child (one comparison per level, added to the index: no branch), and
    the last entry then sifts up from there, which is rarely more than a level.
    """
    n -= 1
    key = hk[n]
    tie = _tie(ht, n)
    node = hn[n]
    i = 0
    c = 1
    while c + 1 < n:
        # Inline: a helper's result added to c kept numba's negative-index checks.
        if ht is None:
            c += hk[c + 1] < hk[c]
        else:
            c += hk[c + 1] < hk[c] or (hk[c + 1] == hk[c] and ht[c + 1] < ht[c])
        hk[i] = hk[c]
        if ht is not None:
            ht[i] = ht[c]
        hn[i] = hn[c]
        i = c
        c = 2 * c + 1
    if c < n:
        hk[i] = hk[c]
        if ht is not None:
            ht[i] = ht[c]
        hn[i] = hn[c]
        i = c
    while i > 0:
        p = (i - 1) >> 1
        # With a tie array the last entry rises above entries that tie with it
        # on both: they then end where a top-down sift would leave them (the
        # real-time planners' runs depend on that order).
        if _stops_below(key, tie, hk[p], ht, p, True):
            break
        hk[i] = hk[p]
        if ht is not None:
            ht[i] = ht[p]
        hn[i] = hn[p]
        i = p
    hk[i] = key
    if ht is not None:
        ht[i] = tie
    hn[i] = node
    return n


@njit(cache=True)
def heap_open_nodes(hn: NDArray[np.int32], n: int, stamp: NDArray[np.int32], gen: int) -> int:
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
# The bucket bitmap of A*'s OPEN list
# --------------------------------------------------------------------------
# Buckets of f-width 1 / BUCKETS_PER_UNIT in a circular array.  The
# heuristics are consistent, so a child's key lies in [f_cur, f_cur + 2 *
# step]: every OPEN key is within 2 sqrt(2) < 4 of the key being expanded,
# and 4 units of buckets hold all of OPEN with no collision.  The width is a
# trade of bucket count against nodes per bucket (see docs/performance.md).
BUCKETS_PER_UNIT = 1024
N_BUCKETS = 4 * BUCKETS_PER_UNIT
BUCKET_MASK = N_BUCKETS - 1
# The bitmap of non-empty buckets, in 64-bit words, and a summary word with a
# bit per non-zero word: the next non-empty bucket is then two bit scans away,
# however far (most buckets hold one node on a maze).
N_BUCKET_WORDS = N_BUCKETS // 64
assert N_BUCKET_WORDS <= 64, "the summary word has a bit per bitmap word"


@njit(cache=True)
def next_bucket(bitmap: NDArray[np.uint64], summary: np.uint64, slot: Int) -> int:
    """The first non-empty bucket at or after ``slot``, circularly; -1 if none.

    ``bitmap`` has a bit per bucket, ``summary`` a bit per non-zero word of it.
    """
    wi = slot >> 6
    word = bitmap[np.uint64(wi)] & (np.uint64(0xFFFFFFFFFFFFFFFF) << np.uint64(slot & 63))
    if word != 0:
        return int((wi << 6) + np.int64(trailing_zeros(word)))  # type: ignore[call-arg]  # numba intrinsic
    later = summary & ~((np.uint64(2) << np.uint64(wi)) - np.uint64(1))  # the words after wi
    if later == 0:
        later = summary  # round the circle (to the buckets below slot)
        if later == 0:
            return -1
    wl = np.int64(trailing_zeros(later))  # type: ignore[call-arg]  # numba intrinsic
    return int((wl << 6) + np.int64(trailing_zeros(bitmap[np.uint64(wl)])))


# --------------------------------------------------------------------------
# The indexed heap (D*, D* Lite)
# --------------------------------------------------------------------------
KEY_TOL = 1e-7


@njit(cache=True)
def key_less(a1: float, a2: float, b1: float, b2: float) -> bool:
    """``[a1; a2] < [b1; b2]`` in lexicographic order, components within ``KEY_TOL`` equal."""
    if a1 < b1 - KEY_TOL:
        return True
    if a1 > b1 + KEY_TOL:
        return False
    return a2 < b2 - KEY_TOL


@njit(cache=True)
def _sift_up(
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    i: int,
    k1: float,
    k2: float,
    node: int,
) -> None:
    """Place ``node`` with key ``[k1; k2]`` at slot ``i`` or above."""
    while i > 0:
        p = (i - 1) >> 1
        if not key_less(k1, k2, keys[p, 0], keys[p, 1]):
            break
        keys[i, 0] = keys[p, 0]
        keys[i, 1] = keys[p, 1]
        nodes[i] = nodes[p]
        pos[nodes[i]] = i
        i = p
    keys[i, 0] = k1
    keys[i, 1] = k2
    nodes[i] = node
    pos[node] = i


@njit(cache=True)
def _sift_down(
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    n: int,
    i: int,
    k1: float,
    k2: float,
    node: int,
) -> None:
    """Place ``node`` with key ``[k1; k2]`` at slot ``i`` or below (heap of size ``n``)."""
    while True:
        c = 2 * i + 1
        if c >= n:
            break
        if c + 1 < n and key_less(keys[c + 1, 0], keys[c + 1, 1], keys[c, 0], keys[c, 1]):
            c += 1
        if not key_less(keys[c, 0], keys[c, 1], k1, k2):
            break
        keys[i, 0] = keys[c, 0]
        keys[i, 1] = keys[c, 1]
        nodes[i] = nodes[c]
        pos[nodes[i]] = i
        i = c
    keys[i, 0] = k1
    keys[i, 1] = k2
    nodes[i] = node
    pos[node] = i


@njit(cache=True)
def heap_insert(
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    size: NDArray[np.int64],
    node: int,
    k1: float,
    k2: float,
) -> None:
    """Queue ``node`` (not queued yet) with key ``[k1; k2]``."""
    n = size[0]
    size[0] = n + 1
    _sift_up(keys, nodes, pos, n, k1, k2, node)


@njit(cache=True)
def heap_update(
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    size: NDArray[np.int64],
    node: int,
    k1: float,
    k2: float,
) -> None:
    """Change the key of the queued ``node`` to ``[k1; k2]`` (up or down)."""
    i = pos[node]
    if key_less(k1, k2, keys[i, 0], keys[i, 1]):
        _sift_up(keys, nodes, pos, i, k1, k2, node)
    else:
        _sift_down(keys, nodes, pos, size[0], i, k1, k2, node)


@njit(cache=True)
def heap_remove(
    keys: NDArray[np.float64],
    nodes: NDArray[np.int32],
    pos: NDArray[np.int32],
    size: NDArray[np.int64],
    node: int,
) -> None:
    """Take the queued ``node`` out of the heap, wherever it is."""
    i = pos[node]
    pos[node] = -1
    n = size[0] - 1
    size[0] = n
    if i == n:
        return
    # The last entry fills the hole; it may belong above or below it.
    last = nodes[n]
    k1 = keys[n, 0]
    k2 = keys[n, 1]
    if i > 0 and key_less(k1, k2, keys[(i - 1) >> 1, 0], keys[(i - 1) >> 1, 1]):
        _sift_up(keys, nodes, pos, i, k1, k2, last)
    else:
        _sift_down(keys, nodes, pos, n, i, k1, k2, last)


@njit(cache=True)
def heap_clear(nodes: NDArray[np.int32], pos: NDArray[np.int32], size: NDArray[np.int64]) -> None:
    """Empty the heap in O(size), leaving every node unqueued."""
    for i in range(size[0]):
        pos[nodes[i]] = -1
    size[0] = 0


class IndexedHeap:
    """The arrays of an indexed heap over ``capacity`` nodes (ids ``0 .. capacity-1``).

    The kernels above operate on :attr:`arrays`; the top entry is
    ``nodes[0]`` with key ``keys[0]`` whenever ``size[0] > 0``.

    Parameters
    ----------
    capacity : int
        Number of distinct nodes (a map's ``width * height``).
    """

    def __init__(self, capacity: int):
        capacity = max(1, int(capacity))
        self.capacity = capacity
        self.keys = np.empty((capacity, 2), dtype=np.float64)
        self.nodes = np.empty(capacity, dtype=np.int32)
        self.pos = np.full(capacity, -1, dtype=np.int32)
        self.size = np.zeros(1, dtype=np.int64)

    @property
    def arrays(self) -> tuple[NDArray[np.float64], NDArray[np.int32], NDArray[np.int32], NDArray[np.int64]]:
        """``(keys, nodes, pos, size)``, the order the kernels take them."""
        return self.keys, self.nodes, self.pos, self.size

    def clear(self) -> None:
        """Empty the heap, forgetting every node's position in it."""
        heap_clear(self.nodes, self.pos, self.size)

    def __len__(self) -> int:
        return int(self.size[0])

    def __contains__(self, node: int) -> bool:
        return bool(self.pos[node] >= 0)
