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
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np

from .grid import BLOCKED, FREE, Grid, MapError
from .io import char_table, format_char_rows, parse_char_rows, read_bytes, read_text

__all__ = [
    "ScenProblem",
    "check_scen_against_map",
    "read_movingai_map",
    "read_scen",
    "scen_map_path",
    "write_movingai_map",
]

_MAP_TABLE = char_table({".": FREE, "G": FREE, "S": FREE,
                         "@": BLOCKED, "O": BLOCKED, "T": BLOCKED, "W": BLOCKED})


# -- .map -----------------------------------------------------------------------
def _header_int(path: Path, key: str, value: str, line: int) -> int:
    try:
        number = int(value)
    except ValueError:
        number = 0
    if number <= 0:
        raise MapError(path, f"{key} must be a positive integer, got {value!r}", line)
    return number


def read_movingai_map(path: str | Path) -> Grid:
    """Read a Moving AI ``.map`` file.

    Header keys are case-insensitive and may carry extra whitespace; CRLF line
    endings, trailing whitespace on rows and blank lines after the last row are
    accepted.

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
        For a missing or malformed header, a wrong number of rows, a row of the
        wrong length or an unknown character (with line and column).
    """
    path = Path(path)
    lines = read_bytes(path).split(b"\n")

    header: dict[str, int | str] = {}
    map_line = None  # 1-based line number of the "map" line
    for i, raw in enumerate(lines):
        words = raw.decode("ascii", "replace").split()
        if not words:
            continue
        key, values = words[0].lower(), words[1:]
        if key == "map" and not values:
            map_line = i + 1
            break
        if key not in ("type", "height", "width") or len(values) != 1:
            expected = "'type octile', 'height H', 'width W' or 'map'"
            raise MapError(path, f"bad header line {raw.decode('ascii', 'replace').strip()!r}; "
                                 f"expected {expected}", i + 1)
        if key in header:
            raise MapError(path, f"duplicate header key {key!r}", i + 1)
        if key == "type":
            if values[0].lower() != "octile":
                raise MapError(path, f"unsupported map type {values[0]!r} (expected 'octile')",
                               i + 1)
            header[key] = values[0]
        else:
            header[key] = _header_int(path, key, values[0], i + 1)
    if map_line is None:
        raise MapError(path, "missing 'map' line ending the header", len(lines))
    for key in ("type", "height", "width"):
        if key not in header:
            raise MapError(path, f"header has no {key!r} line", map_line)
    height, width = int(header["height"]), int(header["width"])

    rows = [raw.rstrip(b" \t\r") for raw in lines[map_line:]]
    while rows and not rows[-1]:
        rows.pop()
    if len(rows) < height:
        raise MapError(path, f"expected {height} map rows, found {len(rows)}",
                       map_line + len(rows) + 1)
    if len(rows) > height:
        raise MapError(path, f"more than the {height} map rows the header gives",
                       map_line + height + 1)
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
    Path(path).write_bytes(header + body)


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


_SCEN_FIELDS = ("bucket", "map", "width", "height", "start x", "start y",
                "goal x", "goal y", "optimal length")


def _parse_version(path: Path, first: str) -> None:
    words = first.split()
    if len(words) == 2 and words[0].lower() == "version":
        try:
            version = float(words[1])
        except ValueError:
            version = math.nan
        if 1.0 <= version < 2.0:
            return
        raise MapError(path, f"unsupported scenario version {words[1]!r} (expected 1)", 1)
    raise MapError(path, "missing 'version 1' header line", 1)


def _parse_scen_line(path: Path, text: str, line: int, index: int) -> ScenProblem:
    # Tabs separate fields in most files (so a map name could hold a space);
    # bg512 files use spaces.
    fields = [f.strip() for f in text.split("\t")] if "\t" in text else text.split()
    if len(fields) != len(_SCEN_FIELDS):
        raise MapError(path, f"expected {len(_SCEN_FIELDS)} fields (bucket, map, width, height, "
                             f"start x, start y, goal x, goal y, optimal length), "
                             f"found {len(fields)}", line)
    numbers: list[int] = []
    for k in (0, 2, 3, 4, 5, 6, 7):
        try:
            numbers.append(int(fields[k]))
        except ValueError:
            raise MapError(path, f"field {k + 1} ({_SCEN_FIELDS[k]}) is not an integer: "
                                 f"{fields[k]!r}", line) from None
    try:
        optimal = float(fields[8])
    except ValueError:
        optimal = math.nan
    if not math.isfinite(optimal) or optimal < 0:
        raise MapError(path, f"field 9 (optimal length) is not a non-negative number: "
                             f"{fields[8]!r}", line)
    bucket, width, height, sx, sy, gx, gy = numbers
    return ScenProblem(index=index, bucket=bucket, map_name=fields[1], width=width,
                       height=height, start=(sx, sy), goal=(gx, gy), optimal=optimal,
                       line=line)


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
    lines = read_text(path).split("\n")
    _parse_version(path, lines[0])
    problems: list[ScenProblem] = []
    for number, text in enumerate(lines[1:], start=2):
        text = text.rstrip("\r")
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
        does not exist (the message gives the path looked for).
    """
    scen_path = Path(scen_path)
    if not problems:
        raise MapError(scen_path, "no problems, so no map is named")
    names = {_basename(p.map_name) for p in problems}
    if len(names) > 1:
        raise MapError(scen_path, f"problems name {len(names)} different maps: "
                                  f"{', '.join(sorted(names))}")
    map_path = scen_path.parent / names.pop()
    if not map_path.is_file():
        raise MapError(scen_path, f"map {problems[0].map_name!r} not found: expected {map_path}",
                       problems[0].line)
    return map_path


def check_scen_against_map(scen_path: str | Path, problems: Sequence[ScenProblem],
                           grid: Grid) -> None:
    """Check that every problem fits ``grid``.

    Raises
    ------
    MapError
        At the first problem whose width/height differ from the map's, or whose
        start or goal is out of bounds or on a blocked cell (with its line).
    """
    for p in problems:
        if (p.width, p.height) != (grid.width, grid.height):
            raise MapError(scen_path, f"problem is for a {p.width}x{p.height} map but "
                                      f"{grid.name or 'the map'} is {grid.width}x{grid.height}",
                           p.line)
        for what, cell in (("start", p.start), ("goal", p.goal)):
            try:
                grid.check_cell(cell, what)
            except ValueError as exc:
                raise MapError(scen_path, str(exc), p.line) from None
