"""How far anything can reach on a map: the one limit of size-like values.

A detective range, a sensor range, a line-of-sight radius or a clearance
larger than the map's diagonal sees (or blocks) nothing more than the
diagonal itself does, since no two cells of the map are farther apart,
Euclidean or Chebyshev.  Such values are clipped to :func:`map_diagonal`, so
that an absurd value costs what the whole map costs and no more.  A value that
counts cells (a lookahead) is clipped to the map's number of cells.
"""

from __future__ import annotations

import math
from typing import TypeVar

Size = TypeVar("Size", int, float)


def map_diagonal(width: int, height: int) -> int:
    """``ceil(hypot(width, height))``: at least the distance between any two cells."""
    return math.ceil(math.hypot(width, height))


def clip_reach(value: Size, width: int, height: int) -> Size:
    """``value`` clipped to :func:`map_diagonal` (an int stays an int, a float a float)."""
    d = map_diagonal(width, height)
    return value if value <= d else type(value)(d)


def clip_count(value: int, width: int, height: int) -> int:
    """``value`` clipped to the map's number of cells."""
    return min(value, width * height)
