"""The one grid model every part of dplusplus shares.

Coordinates
-----------
A cell is addressed as ``(x, y)`` = (column, row), 0-based, with the origin at
the top-left cell, as the Moving AI benchmarks do.  The backing numpy array is
indexed ``state[y, x]``.  ROS maps keep their metric ``resolution`` and
``origin`` as metadata; the image row 0 (top) is the largest world y, exactly as
map_server reads the image (see :meth:`Grid.cell_to_world`).

Cell states
-----------
``FREE`` (0), ``BLOCKED`` (1) and ``UNKNOWN`` (2) are stored as ``uint8``.
Planners treat ``BLOCKED`` as impassable and, by default, ``UNKNOWN`` as free
(the freespace assumption).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError

FREE: int = 0
BLOCKED: int = 1
UNKNOWN: int = 2


def unique_cells(xs: np.ndarray, ys: np.ndarray, height: int) -> np.ndarray:
    """The distinct cells (x, y) as a ``(k, 2)`` int64 array, in the order of
    ``np.unique(np.stack([xs, ys], axis=1), axis=0)`` (by x, then y).

    Done on one int64 key per cell: ``np.unique(..., axis=0)`` sorts rows as
    opaque bytes, 28 s for the 26 million candidate cells of a whole
    1024x1024 map given in advance (the clearance layer), against about 2 s
    this way.
    """
    keys = np.unique(np.asarray(xs, dtype=np.int64) * height + np.asarray(ys, dtype=np.int64))
    return np.stack([keys // height, keys % height], axis=1)


class MapError(InputError):
    """A map or scenario file that cannot be read.

    The message names the file and, where there is one, the line number, so the
    CLI can print it on one line.
    """

    def __init__(self, path: str | Path, message: str, line: int | None = None):
        self.path = str(path)
        self.line = line
        self.reason = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


@dataclass
class Grid:
    """An occupancy grid.

    Parameters
    ----------
    state : numpy.ndarray
        ``(height, width)`` array of ``uint8`` cell states (``FREE``,
        ``BLOCKED``, ``UNKNOWN``), indexed ``[y, x]``.
    resolution : float, optional
        Metres per cell (ROS maps).
    origin : tuple of float, optional
        ``(x, y, yaw)`` of the lower-left pixel in the world frame (ROS maps).
    name : str
        A label, usually the file name.
    """

    state: np.ndarray
    resolution: float | None = None
    origin: tuple[float, float, float] | None = None
    name: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        state = np.ascontiguousarray(self.state, dtype=np.uint8)
        if state.ndim != 2 or state.shape[0] == 0 or state.shape[1] == 0:
            raise ValueError(f"a grid needs a non-empty 2-D array, got shape {state.shape}")
        if state.max(initial=0) > UNKNOWN:
            raise ValueError("grid cells must be FREE (0), BLOCKED (1) or UNKNOWN (2)")
        self.state = state

    # -- constructors -------------------------------------------------------
    @classmethod
    def from_passable(cls, passable: np.ndarray, **kwargs) -> "Grid":
        """Build a grid from a boolean array, ``True`` meaning passable."""
        passable = np.asarray(passable, dtype=bool)
        return cls(np.where(passable, FREE, BLOCKED).astype(np.uint8), **kwargs)

    @classmethod
    def empty(cls, width: int, height: int, **kwargs) -> "Grid":
        """An all-free ``width`` x ``height`` grid."""
        return cls(np.zeros((height, width), dtype=np.uint8), **kwargs)

    # -- queries ------------------------------------------------------------
    @property
    def width(self) -> int:
        return int(self.state.shape[1])

    @property
    def height(self) -> int:
        return int(self.state.shape[0])

    @property
    def passable(self) -> np.ndarray:
        """Boolean ``(height, width)`` array: ``True`` where the cell is free."""
        return self.state == FREE

    def in_bounds(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height

    def cell_to_world(self, x: int, y: int) -> tuple[float, float]:
        """Centre of cell ``(x, y)`` in the ROS world frame (needs resolution)."""
        if self.resolution is None:
            raise ValueError("this grid has no resolution/origin (not a ROS map)")
        ox, oy = (self.origin or (0.0, 0.0, 0.0))[:2]
        return (ox + (x + 0.5) * self.resolution,
                oy + (self.height - 1 - y + 0.5) * self.resolution)

    def check_cell(self, cell: tuple[int, int], what: str = "cell") -> tuple[int, int]:
        """Validate a start/goal cell; raise ``ValueError`` with a clear message."""
        try:
            x, y = int(cell[0]), int(cell[1])
        except (TypeError, ValueError, IndexError):
            raise ValueError(f"{what} must be a pair of integers (x, y), got {cell!r}") from None
        if not self.in_bounds(x, y):
            raise ValueError(f"{what} ({x}, {y}) is outside the {self.width}x{self.height} map")
        if self.state[y, x] == BLOCKED:
            raise ValueError(f"{what} ({x}, {y}) is on a blocked cell")
        return x, y

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return f"<Grid{label} {self.width}x{self.height}>"
