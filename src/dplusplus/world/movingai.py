"""Moving AI grid benchmarks: ``.map`` maps and ``.scen`` scenario files.

Formats (Sturtevant, "Benchmarks for Grid-Based Pathfinding", 2012, and
movingai.com/benchmarks/formats.html):

* ``.map``: the header lines ``type octile``, ``height H``, ``width W`` and
  ``map``, then ``H`` rows of ``W`` characters.  ``.``, ``G`` and ``S`` are
  passable; ``@``, ``O``, ``T`` (trees) and ``W`` (water) are not.
* ``.scen``: a ``version 1`` line (bg512 files say ``version 1.0``), then one
  problem per line: bucket, map, map width, map height, start x, start y,
  goal x, goal y, optimal length.  Fields are tab-separated, except in the
  bg512 files, which use spaces.

Both readers accept CRLF line endings (the street maps use them).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np

from ..errors import InputError, quote, shorten
from ._files import (
    MAX_SCEN_BYTES,
    char_table,
    check_map_size,
    format_char_rows,
    parse_char_rows,
    read_bytes,
    read_text,
)
from .grid import BLOCKED, FREE, Grid, MapError

__all__ = [
    "ScenProblem",
    "check_scen_against_map",
    "read_movingai_map",
    "read_scen",
    "scen_map_path",
    "write_movingai_map",
]

_MAP_TABLE = char_table(
    {".": FREE, "G": FREE, "S": FREE, "@": BLOCKED, "O": BLOCKED, "T": BLOCKED, "W": BLOCKED}
)


# -- .map -----------------------------------------------------------------------
_SPACE = re.compile(rb"\s*")
_HEADER_CHARS = 256  # a longer line is no header line


def _header_int(path: Path, key: str, value: str, line: int) -> int:
    try:
        number = int(value) if len(value) <= 20 else 0
    except ValueError:
        number = 0
    if number <= 0:
        raise MapError(path, f"{key} must be a positive integer, got {quote(value)}", line)
    return number


def read_movingai_map(path: str | Path) -> Grid:
    """Read a Moving AI ``.map`` file.

    Header keys are case-insensitive and may carry extra whitespace; a UTF-8
    byte-order mark, CRLF line endings, trailing whitespace on rows and blank
    lines after the last row are accepted.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.map`` file.

    Returns
    -------
    Grid
        ``FREE`` for ``.``/``G``/``S``, ``BLOCKED`` for ``@``/``O``/``T``/``W``;
        ``grid.name`` is the file name.

    Raises
    ------
    MapError
        For a missing or malformed header, a map larger than
        :data:`~dplusplus.world._files.MAX_CELLS`, a wrong number of rows, a
        row of the wrong length or an unknown character (with line and column).
    """
    path = Path(path)
    data = read_bytes(path, text=True)

    # The header is scanned line by line from the start, so a huge file is
    # never split whole: only its header lines and then `height` rows are.
    header: dict[str, int | str] = {}
    map_line = None  # 1-based line number of the "map" line
    pos = 0
    while True:
        blank = _SPACE.match(data, pos)  # skip blank lines in one step; always matches
        pos = blank.end() if blank else pos
        if pos >= len(data):
            break
        end = data.find(b"\n", pos)
        end = len(data) if end < 0 else end
        line = data.count(b"\n", 0, pos) + 1
        raw = data[pos:end]
        pos = end + 1
        words = raw[:_HEADER_CHARS].decode("ascii", "replace").split()
        key, values = words[0].lower(), words[1:]
        if key == "map" and not values and len(raw) <= _HEADER_CHARS:
            map_line = line
            break
        if key not in ("type", "height", "width") or len(values) != 1 or len(raw) > _HEADER_CHARS:
            expected = "'type octile', 'height H', 'width W' or 'map'"
            text = (
                raw.decode("ascii", "replace").strip()
                if len(raw) <= _HEADER_CHARS
                else raw[:_HEADER_CHARS].decode("ascii", "replace")
            )
            raise MapError(path, f"bad header line {quote(text)}; expected {expected}", line)
        if key in header:
            raise MapError(path, f"duplicate header key {key!r}", line)
        if key == "type":
            if values[0].lower() != "octile":
                raise MapError(path, f"unsupported map type {quote(values[0])} (expected 'octile')", line)
            header[key] = values[0]
        else:
            header[key] = _header_int(path, key, values[0], line)
    if map_line is None:
        raise MapError(path, "missing 'map' line ending the header", data.count(b"\n") + 1)
    for key in ("type", "height", "width"):
        if key not in header:
            raise MapError(path, f"header has no {key!r} line", map_line)
    height, width = int(header["height"]), int(header["width"])
    check_map_size(path, width, height, map_line)

    pieces = data[pos:].split(b"\n", height) if pos < len(data) else []
    rest = pieces[height] if len(pieces) > height else b""
    rows = [raw.rstrip(b" \t\r") for raw in pieces[:height]]
    if rest.strip():
        raise MapError(path, f"more than the {height} map rows the header gives", map_line + height + 1)
    while rows and not rows[-1]:
        rows.pop()
    if len(rows) < height:
        raise MapError(path, f"expected {height} map rows, found {len(rows)}", map_line + len(rows) + 1)
    state = parse_char_rows(path, rows, map_line + 1, _MAP_TABLE, width)
    return Grid(state, name=path.name, meta={"format": "movingai"})


def write_movingai_map(grid: Grid, path: str | Path) -> None:
    """Write ``grid`` as a Moving AI ``.map`` file (``.`` free, ``@`` blocked, LF).

    Raises
    ------
    ValueError
        If the grid has ``UNKNOWN`` cells, which the format cannot express.
    """
    body = format_char_rows(grid, {FREE: ".", BLOCKED: "@"}, "Moving AI")
    header = f"type octile\nheight {grid.height}\nwidth {grid.width}\nmap\n".encode("ascii")
    from ..outputs import write_bytes

    write_bytes(path, header + body, "save_map")


# -- .scen ----------------------------------------------------------------------
@dataclass(frozen=True)
class ScenProblem:
    """One line of a Moving AI scenario file.

    Parameters
    ----------
    index : int
        0-based position among the file's problems.
    bucket : int
        The bucket (problems of similar length share one).
    map_name : str
        The map field exactly as written, e.g. ``maps/dao/arena.map``.
    width, height : int
        The map size the problem was made for.
    start, goal : tuple of int
        ``(x, y)`` cells, ``(0, 0)`` top-left.
    optimal : float
        The optimal octile path length (no corner cutting).
    line : int, optional
        1-based line number in the source file.
    """

    index: int
    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal: float
    line: int | None = None


_SCEN_FIELDS = (
    "bucket",
    "map",
    "width",
    "height",
    "start x",
    "start y",
    "goal x",
    "goal y",
    "optimal length",
)


def _parse_version(path: Path, first: str) -> None:
    words = first[:_HEADER_CHARS].split() if len(first) <= _HEADER_CHARS else []
    if len(words) == 2 and words[0].lower() == "version":
        try:
            version = float(words[1])
        except ValueError:
            version = math.nan
        if 1.0 <= version < 2.0:
            return
        raise MapError(path, f"unsupported scenario version {quote(words[1])} (expected 1)", 1)
    raise MapError(path, "missing 'version 1' header line", 1)


def _parse_scen_line(path: Path, text: str, line: int, index: int) -> ScenProblem:
    # Tabs separate fields in most files (so a map name could hold a space);
    # bg512 files use spaces.
    fields = [f.strip() for f in text.split("\t")] if "\t" in text else text.split()
    if len(fields) != len(_SCEN_FIELDS):
        raise MapError(
            path,
            f"expected {len(_SCEN_FIELDS)} fields (bucket, map, width, height, "
            f"start x, start y, goal x, goal y, optimal length), "
            f"found {len(fields)}",
            line,
        )
    numbers: list[int] = []
    for k in (0, 2, 3, 4, 5, 6, 7):
        try:
            numbers.append(int(fields[k]))
        except ValueError:
            raise MapError(
                path, f"field {k + 1} ({_SCEN_FIELDS[k]}) is not an integer: {quote(fields[k])}", line
            ) from None
    try:
        optimal = float(fields[8]) if len(fields[8]) <= 40 else math.nan
    except ValueError:
        optimal = math.nan
    if not math.isfinite(optimal) or optimal < 0:
        raise MapError(
            path, f"field 9 (optimal length) is not a non-negative number: {quote(fields[8])}", line
        )
    bucket, width, height, sx, sy, gx, gy = numbers
    return ScenProblem(
        index=index,
        bucket=bucket,
        map_name=fields[1],
        width=width,
        height=height,
        start=(sx, sy),
        goal=(gx, gy),
        optimal=optimal,
        line=line,
    )


def read_scen(path: str | Path) -> list[ScenProblem]:
    """Read a Moving AI ``.scen`` scenario file.

    Parameters
    ----------
    path : str or pathlib.Path
        The scenario file.  The first line must be ``version 1`` (any
        ``version 1.x``); blank lines are skipped; fields are separated by
        tabs or spaces; CRLF line endings are accepted.

    Returns
    -------
    list of ScenProblem
        In file order, each with its source ``line``.

    Raises
    ------
    MapError
        For a missing version header, or a line with the wrong number of fields
        or a non-numeric field (with its line number).
    """
    path = Path(path)
    lines = read_text(path, MAX_SCEN_BYTES).split("\n")
    _parse_version(path, lines[0])
    problems: list[ScenProblem] = []
    for number, raw in enumerate(lines[1:], start=2):
        text = raw.rstrip("\r")
        if text.strip():
            problems.append(_parse_scen_line(path, text, number, len(problems)))
    return problems


def spread_evenly(n_total: int, limit: int | None) -> list[int]:
    """``limit`` indices spread evenly over ``range(n_total)``, first and last included.

    A ``.scen`` file lists its problems by increasing bucket (length), so this
    samples every difficulty; ``limit == 1`` gives the last (longest) problem,
    and ``None`` or a ``limit >= n_total`` gives every index.
    """
    if limit is None or limit >= n_total:
        return list(range(n_total))
    if limit <= 0:
        return []
    if limit == 1:
        return [n_total - 1]
    return sorted(set(np.linspace(0, n_total - 1, limit).round().astype(int).tolist()))


def _basename(map_name: str) -> str:
    # Generators wrote paths like maps/dao/arena.map (or with backslashes).
    return PurePosixPath(map_name.replace("\\", "/")).name


def scen_map_path(scen_path: str | Path, problems: Sequence[ScenProblem]) -> Path:
    """The map file the problems name, looked up beside the scenario file.

    The map field is matched by its basename: ``maps/bgmaps/AR0011SR.map`` in
    ``bg512/AR0011SR.map.scen`` resolves to ``bg512/AR0011SR.map``.

    Raises
    ------
    MapError
        If there are no problems, they name more than one map, or the map file
        does not exist (the message gives the path looked for and points to
        the CLI's ``--map`` option).
    """
    scen_path = Path(scen_path)
    if not problems:
        raise MapError(scen_path, "no problems, so no map is named")
    names = {_basename(p.map_name) for p in problems}
    if len(names) > 1:
        raise MapError(
            scen_path, f"problems name {len(names)} different maps: {shorten(', '.join(sorted(names)))}"
        )
    name = names.pop()
    map_path = scen_path.parent / name
    if not map_path.is_file():
        # No file name is longer than 255 bytes; a longer one is quoted short.
        looked = map_path if len(name) <= 255 else scen_path.parent / shorten(name)
        raise MapError(
            scen_path,
            f"map {quote(problems[0].map_name)} not found beside the "
            f".scen (looked for {looked}); give it with --map MAP",
            problems[0].line,
        )
    return map_path


def check_scen_against_map(
    scen_path: str | Path, problems: Sequence[ScenProblem], grid: Grid, *, allow_unknown: bool = False
) -> None:
    """Check that every problem fits ``grid``.

    Start and goal follow :class:`~dplusplus.planners.base.Problem`'s rule:
    on the map, not blocked, and ``UNKNOWN`` only with ``allow_unknown``.

    Raises
    ------
    MapError
        At the first problem whose width/height differ from the map's, or whose
        start or goal is out of bounds, on a blocked cell or on an unknown one
        without ``allow_unknown`` (with its line).
    """
    for p in problems:
        if (p.width, p.height) != (grid.width, grid.height):
            raise MapError(
                scen_path,
                f"problem is for a {p.width}x{p.height} map but "
                f"{grid.name or 'the map'} is {grid.width}x{grid.height}",
                p.line,
            )
        for what, cell in (("start", p.start), ("goal", p.goal)):
            try:
                grid.check_cell(cell, what, allow_unknown=allow_unknown)
            except InputError as exc:
                raise MapError(scen_path, str(exc), p.line) from None
