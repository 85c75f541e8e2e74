"""File plumbing the map readers share; not part of the public API.

One rule for every reader (``.map``, ``.scen``, ``.yaml``, images, ``.txt``):

* only a regular file is read.  A FIFO, a device (``/dev/zero``,
  ``/dev/urandom``) or a directory is refused from its ``stat``, before it is
  opened, so nothing blocks or streams without end;
* a file larger than :data:`MAX_FILE_BYTES` is refused from its size, without
  reading it;
* a map larger than :data:`~dplusplus.world.grid.MAX_CELLS` cells, or
  :data:`~dplusplus.world.grid.MAX_SIDE` cells a side (the rule of every grid),
  is refused from its header (for images, before any pixel is decoded);
* a leading UTF-8 byte-order mark is dropped from every text file;
* an error message quotes at most a short prefix of what it found
  (:func:`dplusplus.errors.quote`).

Every refusal is a one-line :class:`~dplusplus.world.grid.MapError`.
"""

from __future__ import annotations

import io
import os
import stat
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from PIL import Image

from ..errors import InputError, shorten
from .grid import MAX_CELLS, Grid, MapError, as_grid, size_problem
from .grid import MAX_SIDE as MAX_SIDE  # re-exported: the readers' side limit

#: The most bytes any reader takes from a file.  A Moving AI or ASCII map of
#: :data:`MAX_CELLS` cells with CRLF line ends, and an uncompressed 32-bit
#: BMP of that many pixels, stay within it.
MAX_FILE_BYTES: int = 4 * MAX_CELLS + 2**20

#: The most bytes the ``.scen`` reader takes (about 200,000 problems; the
#: Moving AI benchmark files hold at most a few thousand each).
MAX_SCEN_BYTES: int = 16 * 2**20

#: The most bytes the ROS map YAML reader takes (a map YAML is a few lines;
#: PyYAML's pure-Python parser, needed to refuse aliases, is slow on big files).
MAX_YAML_BYTES: int = 16 * 2**10

_UTF8_BOM = b"\xef\xbb\xbf"


def describe_size(width: int, height: int) -> str:
    """``"8192x8192 (67,108,864 cells)"``."""
    return f"{width}x{height} ({width * height:,} cells)"


def check_map_size(path: str | Path, width: int, height: int, line: int | None = None) -> None:
    """Raise :class:`MapError` if a ``width`` x ``height`` map is larger than supported
    (:func:`~dplusplus.world.grid.size_problem`, the rule every grid keeps)."""
    problem = size_problem(width, height)
    if problem is not None:
        raise MapError(path, problem, line)


# -- file access ----------------------------------------------------------------
def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _check_stat(path: Path, st: os.stat_result, limit: int) -> None:
    if not stat.S_ISREG(st.st_mode):
        raise MapError(path, f"is {_kind(st.st_mode)}, not a map file")
    if st.st_size > limit:
        raise MapError(path, f"file is {st.st_size:,} bytes, more than the {limit:,} this reader takes")


def check_file(path: str | Path, limit: int = MAX_FILE_BYTES) -> None:
    """Raise :class:`MapError` unless ``path`` is a regular file of at most ``limit`` bytes."""
    path = Path(path)
    try:
        st = os.stat(path)  # stat never blocks, unlike opening a FIFO
    except OSError as exc:
        raise _open_error(path, exc) from None
    _check_stat(path, st, limit)


def _open_error(path: Path, exc: OSError) -> MapError:
    """The one-line error for a file that cannot be stat'ed or opened."""
    if isinstance(exc, FileNotFoundError):
        return MapError(path, "no such file")
    if isinstance(exc, PermissionError):
        return MapError(path, "permission denied")
    return MapError(path, f"cannot read file: {exc.strerror or exc}")


def read_bytes(path: str | Path, *, text: bool = False, limit: int = MAX_FILE_BYTES) -> bytes:
    """The contents of a regular file of at most ``limit`` bytes.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    text : bool
        Drop a leading UTF-8 byte-order mark (text formats).
    limit : int
        The most bytes to take; a larger file is refused from its size.

    Raises
    ------
    MapError
        If the file is missing, not a regular file, too large or unreadable.
    """
    path = Path(path)
    check_file(path, limit)
    try:
        # O_NONBLOCK: should the file have turned into a FIFO since the stat,
        # the open still returns at once, and the fstat below refuses it.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise _open_error(path, exc) from None
    with os.fdopen(fd, "rb") as f:
        _check_stat(path, os.fstat(fd), limit)
        try:
            data = f.read(limit + 1)
        except OSError as exc:
            raise MapError(path, f"cannot read file: {exc.strerror or exc}") from None
    if len(data) > limit:  # it grew after the stat
        raise MapError(path, f"file is more than the {limit:,} bytes this reader takes")
    if text and data.startswith(_UTF8_BOM):
        data = data[len(_UTF8_BOM) :]
    return data


def read_text(path: str | Path, limit: int = MAX_FILE_BYTES) -> str:
    """The contents of ``path`` decoded as UTF-8 (a leading BOM is dropped)."""
    path = Path(path)
    data = read_bytes(path, text=True, limit=limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise MapError(
            path, f"column {column}: not UTF-8 text (byte 0x{data[exc.start]:02x})", line
        ) from None


def open_image(path: str | Path) -> Image.Image:
    """Open and fully decode an image with Pillow, after checking its size.

    The size in the image header is checked against :data:`MAX_CELLS` before
    any pixel is decoded.  Pillow's own decompression-bomb limits sit above
    :data:`MAX_CELLS`; its warning is kept out of the output and its error
    becomes a :class:`MapError`.

    Raises
    ------
    MapError
        If the file is missing, too large, or Pillow cannot decode it.
    """
    path = Path(path)
    data = read_bytes(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img = Image.open(io.BytesIO(data))
    except Image.DecompressionBombError:
        raise MapError(
            path, f"image is larger than the largest map supported ({MAX_CELLS:,} cells)"
        ) from None
    except Exception as exc:  # noqa: BLE001 - Pillow's decoders raise many types
        raise MapError(path, f"cannot read image: {shorten(str(exc))}") from None
    with img:
        check_map_size(path, *img.size)
        try:
            img.load()
        except Exception as exc:  # noqa: BLE001
            raise MapError(path, f"cannot read image: {shorten(str(exc))}") from None
        # copy() keeps the pixels (and info) after the file is closed.
        return img.copy()


# -- character grids (Moving AI and ASCII) --------------------------------------
_INVALID = 255


def char_table(symbols: Mapping[str, int]) -> np.ndarray:
    """A 256-entry byte -> cell-state lookup table; other bytes map to invalid."""
    table = np.full(256, _INVALID, dtype=np.uint8)
    for char, state in symbols.items():
        table[ord(char)] = state
    return table


def _bad_char(path: Path, row: bytes, line: int, column: int, table: np.ndarray) -> MapError:
    # Decode from the offending byte so a multi-byte character shows whole.
    char = row[column : column + 4].decode("utf-8", "replace")[:1]
    allowed = " ".join(repr(chr(b)) for b in np.flatnonzero(table != _INVALID))
    return MapError(path, f"column {column + 1}: unexpected character {char!r} (allowed: {allowed})", line)


def parse_char_rows(
    path: str | Path, rows: Sequence[bytes], first_line: int, table: np.ndarray, width: int | None = None
) -> np.ndarray:
    """Turn rows of map characters into a ``(len(rows), width)`` state array.

    Parameters
    ----------
    path : str or pathlib.Path
        The file, for error messages.
    rows : sequence of bytes
        The map rows, line endings already removed.
    first_line : int
        1-based file line number of ``rows[0]``.
    table : numpy.ndarray
        Lookup table from :func:`char_table`.
    width : int, optional
        Required row length; by default the length of the first row.

    Raises
    ------
    MapError
        At the first row of the wrong length or the first unknown character
        (line and 1-based column).
    """
    path = Path(path)
    width = len(rows[0]) if width is None else width
    for i, row in enumerate(rows):
        if len(row) != width:
            # A stray character is the likelier cause; report it if there is one.
            bad = np.flatnonzero(table[np.frombuffer(row, dtype=np.uint8)] == _INVALID)
            if bad.size:
                raise _bad_char(path, row, first_line + i, int(bad[0]), table)
            raise MapError(path, f"row has {len(row)} characters, expected {width}", first_line + i)
    # One vectorised lookup for the whole map: per-character Python loops are
    # far too slow on 1000x1000 maps.
    codes = np.frombuffer(b"".join(rows), dtype=np.uint8).reshape(len(rows), width)
    state = table[codes]
    bad = np.flatnonzero(state == _INVALID)
    if bad.size:
        r, c = divmod(int(bad[0]), width)
        raise _bad_char(path, rows[r], first_line + r, c, table)
    return state


def format_char_rows(grid: Grid, symbols: Mapping[int, str], format_name: str) -> bytes:
    """The grid as ``\\n``-terminated rows of ``symbols[state]`` characters.

    Raises
    ------
    InputError
        If the grid holds a state that ``symbols`` has no character for.
    TypeError
        If ``grid`` is not a :class:`~dplusplus.world.grid.Grid`.
    """
    grid = as_grid(grid)
    missing = sorted(set(np.unique(grid.state).tolist()) - set(symbols))
    if missing:
        names = {0: "FREE", 1: "BLOCKED", 2: "UNKNOWN"}
        raise InputError(
            f"{format_name} maps cannot store {', '.join(names.get(m, str(m)) for m in missing)} cells"
        )
    table = np.zeros(256, dtype=np.uint8)
    for state, char in symbols.items():
        table[state] = ord(char)
    out = np.empty((grid.height, grid.width + 1), dtype=np.uint8)
    out[:, :-1] = table[grid.state]
    out[:, -1] = ord("\n")
    return out.tobytes()
