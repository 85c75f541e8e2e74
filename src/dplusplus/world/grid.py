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

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, InputTypeError, quote

FREE: int = 0
BLOCKED: int = 1
UNKNOWN: int = 2


def unique_cells(xs: np.ndarray, ys: np.ndarray, height: int) -> np.ndarray:
    """The distinct cells (x, y) as a ``(k, 2)`` int64 array, in the order of
    ``np.unique(np.stack([xs, ys], axis=1), axis=0)`` (by x, then y).

    Done on one int64 key per cell: ``np.unique(..., axis=0)`` sorts rows as
    opaque bytes, many times slower on the millions of cells of a whole map
    given in advance (docs/performance.md).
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


_STATES = "FREE (0), BLOCKED (1) or UNKNOWN (2)"

#: The largest map supported, in cells (8192 x 8192): every grid, whether read from a
#: file, built from an array or sized on the command line.  Loading and planning on a
#: map this size fits in a few GB of memory (see the README).
MAX_CELLS: int = 8192 * 8192

#: The longest side of a supported map, in cells.  Readers keep a Python object per
#: row, so a very tall, thin map would be slow long before it reached :data:`MAX_CELLS`.
MAX_SIDE: int = 65536


def size_problem(width: int, height: int) -> str | None:
    """Why a ``width`` x ``height`` map is not supported (too large), or None if it is."""
    if width * height > MAX_CELLS or width > MAX_SIDE or height > MAX_SIDE:
        return (
            f"map is {width}x{height} ({width * height:,} cells); the largest supported is "
            f"{MAX_CELLS:,} cells and {MAX_SIDE:,} cells a side"
        )
    return None


def check_size(width: object, height: object, what: str = "grid") -> tuple[int, int]:
    """``(width, height)`` as ints if they are a supported map size, else an error.

    Raises
    ------
    InputTypeError
        If either is not an integer (a bool is not one): a TypeError.
    InputError
        If either is below 1, or the map is larger than :data:`MAX_CELLS` cells or
        :data:`MAX_SIDE` cells a side.
    """
    w, h = _coordinate(width), _coordinate(height)
    if w is None or h is None:
        raise InputTypeError(
            f"{what}: width and height must be integers, got {quote(width)}, {quote(height)}"
        )
    if w < 1 or h < 1:
        raise InputError(f"{what}: width and height must be at least 1, got {w}x{h}")
    problem = size_problem(w, h)
    if problem is not None:
        raise InputError(f"{what}: {problem}")
    return w, h


def _real(value: object) -> float | None:
    """``value`` as a float if it is a real number (not a bool), else None."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        return None
    return float(value)


def _check_resolution(value: object) -> float | None:
    if value is None:
        return None
    v = _real(value)
    if v is None:
        raise InputTypeError(
            f"Grid resolution must be a number (metres per cell) or None, got {quote(value)}"
        )
    if not math.isfinite(v) or v <= 0:
        raise InputError(f"Grid resolution must be a finite number > 0 (metres per cell), got {quote(value)}")
    return v


def _check_origin(value: object) -> tuple[float, float, float] | None:
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or not hasattr(value, "__iter__"):
        raise InputTypeError(f"Grid origin must be (x, y, yaw), three numbers, or None, got {quote(value)}")
    items = list(value)
    xs = [_real(v) for v in items]
    if len(xs) != 3 or None in xs:
        raise InputTypeError(f"Grid origin must be (x, y, yaw), three numbers, or None, got {quote(value)}")
    x, y, yaw = (float(v) for v in xs if v is not None)
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise InputError(f"Grid origin must be three finite numbers (x, y, yaw), got {quote(value)}")
    return x, y, yaw


def _check_state(state: object) -> np.ndarray:
    """``state`` as a C-contiguous ``uint8`` array of cell states, or an InputError."""
    array = np.asarray(state)
    if array.dtype == np.bool_:
        raise InputError(
            "a boolean array is ambiguous as a grid: build it with "
            "Grid.from_passable(mask) (True = passable), or give cell states "
            f"{_STATES}"
        )
    if array.dtype.kind not in "iuf":
        raise InputError(f"grid cells must be numbers {_STATES}, got an array of {array.dtype}")
    if array.ndim != 2 or array.shape[0] == 0 or array.shape[1] == 0:
        raise InputError(f"a grid needs a non-empty 2-D array, got shape {array.shape}")
    if array.dtype.kind == "f":
        if not np.isfinite(array).all():
            raise InputError(f"grid cells must be {_STATES}; the float array holds NaN or infinity")
        if not (array == np.floor(array)).all():
            raise InputError(f"grid cells must be {_STATES}; the float array holds non-integral values")
    # uint8 cannot be negative; other types are checked before the cast wraps them.
    low = 0 if array.dtype == np.uint8 else array.min()
    if low < FREE or array.max() > UNKNOWN:
        raise InputError(f"grid cells must be {_STATES}, found values from {low} to {array.max()}")
    return np.ascontiguousarray(array, dtype=np.uint8)


def as_grid(obj: object, what: str = "grid") -> Grid:
    """``obj`` if it is a :class:`Grid`, else a ``TypeError`` saying what to do.

    Parameters
    ----------
    obj : object
        The value given where a grid is expected.
    what : str
        What it is called in the message.

    Raises
    ------
    TypeError
        If ``obj`` is not a :class:`Grid`.
    """
    if isinstance(obj, Grid):
        return obj
    kind = type(obj).__name__
    if isinstance(obj, (str, Path)):
        hint = "; load it with dpp.load_map(path)"
    elif isinstance(obj, np.ndarray):
        hint = "; wrap it with dpp.Grid(states) or dpp.Grid.from_passable(mask)"
    else:
        hint = ""
    raise InputTypeError(f"{what}: expected a dplusplus.Grid, got {kind}{hint}")


def _coordinate(value: object) -> int | None:
    # Python and numpy integers only: a float would be truncated, a bool is
    # almost certainly a mistake.
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        return None
    return int(value)


@dataclass
class Grid:
    """An occupancy grid.

    Parameters
    ----------
    state : numpy.ndarray
        ``(height, width)`` array of cell states (``FREE`` 0, ``BLOCKED`` 1,
        ``UNKNOWN`` 2), indexed ``[y, x]``, stored as ``uint8``.  Any integer
        array of those values is accepted (a C-contiguous ``uint8`` one is
        used as it is, not copied), and so is a float array holding exactly
        those values.  A boolean array is refused, since ``True`` could mean
        passable or blocked: use :meth:`from_passable` (``True`` = passable).
    resolution : float, optional
        Metres per cell (ROS maps).
    origin : tuple of float, optional
        ``(x, y, yaw)`` of the lower-left pixel in the world frame (ROS maps).
    name : str
        A label, usually the file name.

    Raises
    ------
    InputError
        A ``ValueError``: cells other than the three states, an empty array, more than
        :data:`MAX_CELLS` cells or :data:`MAX_SIDE` a side, a resolution that is not a
        finite number > 0, an origin with NaN or infinity.
    InputTypeError
        A ``TypeError`` (and an :class:`InputError`): a resolution that is not a number,
        an origin that is not three numbers.
    """

    state: np.ndarray
    resolution: float | None = None
    origin: tuple[float, float, float] | None = None
    name: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.state = _check_state(self.state)
        check_size(self.state.shape[1], self.state.shape[0])
        self.resolution = _check_resolution(self.resolution)
        self.origin = _check_origin(self.origin)

    # -- constructors -------------------------------------------------------
    @classmethod
    def from_passable(cls, passable: np.ndarray, **kwargs: Any) -> Grid:
        """Build a grid from a boolean array, ``True`` meaning passable."""
        passable = np.asarray(passable, dtype=bool)
        return cls(np.where(passable, FREE, BLOCKED).astype(np.uint8), **kwargs)

    @classmethod
    def empty(cls, width: int, height: int, **kwargs: Any) -> Grid:
        """An all-free ``width`` x ``height`` grid (checked by :func:`check_size` first)."""
        width, height = check_size(width, height)
        return cls(np.zeros((height, width), dtype=np.uint8), **kwargs)

    # -- queries ------------------------------------------------------------
    @property
    def width(self) -> int:
        """The number of columns (x)."""
        return int(self.state.shape[1])

    @property
    def height(self) -> int:
        """The number of rows (y)."""
        return int(self.state.shape[0])

    @property
    def passable(self) -> np.ndarray:
        """Boolean ``(height, width)`` array: ``True`` where the cell is free."""
        free: np.ndarray = self.state == FREE
        return free

    def in_bounds(self, x: int, y: int) -> bool:
        """Whether the cell ``(x, y)`` is on the map."""
        return 0 <= x < self.width and 0 <= y < self.height

    def cell_to_world(self, x: int, y: int) -> tuple[float, float]:
        """Centre of cell ``(x, y)`` in the ROS world frame (needs resolution)."""
        if self.resolution is None:
            raise InputError("this grid has no resolution/origin (not a ROS map)")
        ox, oy = (self.origin or (0.0, 0.0, 0.0))[:2]
        return (ox + (x + 0.5) * self.resolution, oy + (self.height - 1 - y + 0.5) * self.resolution)

    def check_cell(
        self, cell: tuple[int, int], what: str = "cell", *, allow_unknown: bool = False
    ) -> tuple[int, int]:
        """Validate a start/goal cell: a cell a search may enter.

        Parameters
        ----------
        cell : (x, y)
            Exactly two integers (Python or numpy; floats and bools are refused).
        what : str
            Its name in the message (``"start"``, ``"goal"``).
        allow_unknown : bool
            Whether an ``UNKNOWN`` cell is acceptable (it is when the search
            may cross unknown cells).

        Returns
        -------
        (int, int)
            The cell as Python ints.

        Raises
        ------
        InputError
            If ``cell`` is not two integers, or lies outside the map, on a
            ``BLOCKED`` cell, or on an ``UNKNOWN`` one without ``allow_unknown``.
        """
        try:
            n = len(cell)
        except TypeError:
            n = -1
        if isinstance(cell, (str, bytes)):
            n = -1
        xy = [_coordinate(v) for v in cell] if n == 2 else [None]
        if n != 2 or None in xy:
            raise InputError(f"{what} must be a pair of integers (x, y), got {quote(cell)}")
        x, y = xy[0], xy[1]
        assert x is not None and y is not None
        if not self.in_bounds(x, y):
            raise InputError(f"{what} ({x}, {y}) is outside the {self.width}x{self.height} map")
        state = self.state[y, x]
        if state == BLOCKED:
            raise InputError(f"{what} ({x}, {y}) is on a blocked cell")
        if state == UNKNOWN and not allow_unknown:
            raise InputError(
                f"{what} ({x}, {y}) is on an unknown cell, which the search may "
                f"not enter (allow unknown cells to use it)"
            )
        return x, y

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return f"<Grid{label} {self.width}x{self.height}>"
