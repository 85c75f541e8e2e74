"""ASCII-art maps: ``#`` blocked, ``.`` free, one text line per row.

Handy for hand-written test maps::

    ......
    .##...
    ...#..
"""

from __future__ import annotations

from pathlib import Path

from ._files import (
    char_table,
    check_map_size,
    format_char_rows,
    parse_char_rows,
    read_text,
)
from .grid import BLOCKED, FREE, Grid, MapError

__all__ = ["read_ascii_map", "write_ascii_map"]

_ASCII_TABLE = char_table({".": FREE, "#": BLOCKED})


def read_ascii_map(path: str | Path) -> Grid:
    """Read an ASCII map.

    Trailing whitespace (including ``\\r``) is stripped from every line and
    blank lines at the end are ignored; all rows must then have the same
    length.

    Parameters
    ----------
    path : str or pathlib.Path
        A UTF-8 text file.

    Returns
    -------
    Grid
        Line 1 is grid row 0.

    Raises
    ------
    MapError
        For an empty file, a map larger than
        :data:`~dplusplus.world._files.MAX_CELLS`, rows of different lengths or a character other than
        ``#`` and ``.`` (with line and column).
    """
    path = Path(path)
    # Trailing blank lines go first, so the row count is known before the
    # text is split (a file of newlines alone must not become a huge list).
    text = read_text(path).rstrip()
    if not text:
        raise MapError(path, "empty map: no rows", 1)
    first = text.find("\n")
    width = len((text if first < 0 else text[:first]).rstrip())
    check_map_size(path, width, text.count("\n") + 1)
    rows = [line.rstrip() for line in text.split("\n")]
    if not rows[0]:
        raise MapError(path, "empty first row", 1)
    state = parse_char_rows(path, [row.encode("utf-8") for row in rows], 1, _ASCII_TABLE)
    return Grid(state, name=path.name, meta={"format": "ascii"})


def write_ascii_map(grid: Grid, path: str | Path) -> None:
    """Write ``grid`` as an ASCII map (``.`` free, ``#`` blocked, LF endings).

    Raises
    ------
    InputError
        If the grid has ``UNKNOWN`` cells.
    """
    from ..outputs import write_bytes

    write_bytes(path, format_char_rows(grid, {FREE: ".", BLOCKED: "#"}, "ASCII"), "save_map")
