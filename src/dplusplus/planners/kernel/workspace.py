"""The per-node search arrays (:class:`Workspace`), generation stamps, paths.

Per-node search state is indexed by the cell's node *inside the padded
window*, so a D++ cycle touches only window-sized memory.  Nodes carry a
generation stamp: a node whose stamp is not the current generation is unseen,
so nothing is ever cleared between searches.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numba import njit

from .queues import N_BUCKET_WORDS, N_BUCKETS

if TYPE_CHECKING:
    from numpy.typing import NDArray


class SearchArrays(NamedTuple):
    """The arrays a search works in, passed to the kernels as one argument
    (numba compiles a named tuple of arrays as a struct of them)."""

    codes: NDArray[np.uint8]
    """uint8 cell codes of the padded window (:func:`~.window.build_codes`)."""
    g: NDArray[np.float64]
    """float64 path cost of each node."""
    parent: NDArray[np.int32]
    """int32 parent node, -1 at the start."""
    stamp: NDArray[np.int32]
    """int32 generation stamp: ``gen`` open, ``-gen`` closed, else unseen."""
    hk: NDArray[np.float64]
    """float64 keys of the lazy-deletion heap (``2 n + 8`` entries)."""
    hn: NDArray[np.int32]
    """int32 nodes of the lazy-deletion heap."""
    closed: NDArray[np.int32]
    """int32 CLOSE list, in closing order."""
    bins: NDArray[np.int32]
    """int32 scratch of the search mode: see :func:`bins_size`."""


@njit(cache=True)
def bins_size(n: int) -> int:
    """Length of the Workspace's ``bins`` for ``n`` nodes: Dijkstra's three
    cost buckets of ``n`` each; greedy search's plateau stack; or A*'s
    record per node (fixed-point cost and two links, ``4 n``), bucket
    bitmap, plateau stack (``n``) and bucket heads."""
    return 5 * n + 2 * N_BUCKET_WORDS + N_BUCKETS


@njit(cache=True)
def trace_path(parent: NDArray[np.int32], node: int, x0: int, y0: int, ww: int) -> NDArray[np.int64]:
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


@njit(cache=True)
def next_gen(stamp: NDArray[np.int32], genbox: NDArray[np.int64]) -> int:
    """A fresh generation stamp; stamps are cleared once every ~2**30 searches."""
    if genbox[0] >= 1073741000:
        stamp[:] = 0
        genbox[0] = 0
    genbox[0] += 1
    return int(genbox[0])


class Workspace:
    """Reusable per-node search arrays, grown on demand, never cleared.

    The arrays are attributes (``codes``, ``g``, ``parent``, ...) and, all
    together, :attr:`arrays`, the :class:`SearchArrays` that
    :func:`~.search.grid_search` takes; ``genbox`` holds the last generation
    (:func:`next_gen`).  Growing replaces them all.

    Parameters
    ----------
    capacity : int
        Number of padded-window nodes the arrays can hold: ``(w + 2) * (h + 2)``
        for a ``w`` x ``h`` window.
    """

    arrays: SearchArrays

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
        self.arrays = SearchArrays(
            codes=np.empty(n, dtype=np.uint8),
            g=np.empty(n, dtype=np.float64),
            parent=np.empty(n, dtype=np.int32),
            stamp=np.zeros(n, dtype=np.int32),
            # Lazy deletion keeps stale entries; 2n + 8 bounds the heap because it
            # is compacted (to <= n live entries) whenever it is nearly full.
            hk=np.empty(2 * n + 8, dtype=np.float64),
            hn=np.empty(2 * n + 8, dtype=np.int32),
            closed=np.empty(n, dtype=np.int32),
            # Dijkstra's three cost buckets, or A*'s stack, links and buckets: see bins_size.
            bins=np.empty(bins_size(n), dtype=np.int32),
        )
        a = self.arrays  # and each array by name, for the callers that pass a few
        self.codes, self.g, self.parent, self.stamp = a.codes, a.g, a.parent, a.stamp
        self.hk, self.hn, self.closed, self.bins = a.hk, a.hn, a.closed, a.bins
        # New stamps start at zero: the generation count starts again.
        self.genbox = np.zeros(1, dtype=np.int64)

    @property
    def nbytes(self) -> int:
        """The bytes the workspace's arrays take."""
        return sum(a.nbytes for a in self.arrays)
