"""Load and save maps by file extension, and the file plumbing the readers share.

:func:`load_map` picks a reader from the file extension:

========================  =========================================
extension                 reader
========================  =========================================
``.map``                  :func:`~dplusplus.world.movingai.read_movingai_map`
``.yaml``, ``.yml``       :func:`~dplusplus.world.rosmap.read_ros_map`
``.png``, ``.bmp``,       :func:`~dplusplus.world.image.read_image_map`
``.pgm``
``.txt``                  :func:`~dplusplus.world.ascii.read_ascii_map`
========================  =========================================

Every problem with the file itself (missing, not a regular file, too large,
unreadable, not UTF-8, malformed) is raised as
:class:`~dplusplus.world.grid.MapError`, so a caller needs to catch only that
one type.  The rules every reader follows (regular files only, the size caps
:data:`~dplusplus.world._files.MAX_FILE_BYTES` and
:data:`~dplusplus.world._files.MAX_CELLS`) live in
:mod:`dplusplus.world._files`, which the format modules share.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import InputError, InputTypeError
from ._files import check_file
from .ascii import read_ascii_map, write_ascii_map
from .grid import Grid, MapError, as_grid
from .image import check_threshold, read_image_map, write_image_map
from .movingai import read_movingai_map, write_movingai_map
from .rosmap import read_ros_map, write_ros_map

__all__ = ["LOAD_EXTENSIONS", "SAVE_EXTENSIONS", "load_map", "save_map"]

#: Extensions :func:`load_map` understands, with the format each one means.
LOAD_EXTENSIONS: dict[str, str] = {
    ".map": "Moving AI map",
    ".yaml": "ROS map_server YAML",
    ".yml": "ROS map_server YAML",
    ".png": "image",
    ".bmp": "image",
    ".pgm": "image",
    ".txt": "ASCII map",
}

#: Extensions :func:`save_map` can write.
SAVE_EXTENSIONS: tuple[str, ...] = (".map", ".yaml", ".yml", ".txt", ".png", ".bmp", ".pgm")


# -- dispatch -----------------------------------------------------------------
def load_map(path: str | Path, *, threshold: int = 128) -> Grid:
    """Read a map file, choosing the reader from its extension.

    Parameters
    ----------
    path : str or pathlib.Path
        The map file.
    threshold : int, optional
        Gray level below which an image pixel is blocked (image files only,
        see :func:`~dplusplus.world.image.read_image_map`).

    Returns
    -------
    Grid
        The map.

    Raises
    ------
    MapError
        If the file is missing, not a regular file, too large, unreadable, of
        an unsupported type or malformed.
    InputError
        If ``threshold`` is out of range (a caller error, not a file error).
    """
    threshold = check_threshold(threshold)
    path = Path(path)
    check_file(path)
    suffix = path.suffix.lower()
    if suffix == ".map":
        return read_movingai_map(path)
    if suffix in (".yaml", ".yml"):
        return read_ros_map(path)
    if suffix in (".png", ".bmp", ".pgm"):
        return read_image_map(path, threshold=threshold)
    if suffix == ".txt":
        return read_ascii_map(path)
    hint = " (a scenario file: use read_scen)" if suffix == ".scen" else ""
    raise MapError(
        path,
        f"unsupported map file extension {suffix or '(none)'!r}{hint}; "
        f"supported: {', '.join(LOAD_EXTENSIONS)}",
    )


def save_map(grid: Grid, path: str | Path) -> Path:
    """Write ``grid`` in the format given by the extension of ``path``.

    ``.map`` writes Moving AI, ``.yaml``/``.yml`` a ROS map (YAML plus a PGM
    image beside it), ``.txt`` ASCII and ``.png``/``.bmp``/``.pgm`` a plain
    black-and-white image.

    Returns
    -------
    pathlib.Path
        The path written (for ROS maps, the YAML file).

    Raises
    ------
    InputError
        For an unsupported extension, or a grid the format cannot hold (for
        example ``UNKNOWN`` cells in a Moving AI, ASCII or image map).
    TypeError
        If ``grid`` is not a :class:`~dplusplus.world.grid.Grid` (an array: wrap it with
        ``Grid(states)``), or ``path`` is not a path.
    """
    grid = as_grid(grid)
    if not isinstance(path, (str, os.PathLike)):
        raise InputTypeError(f"path: expected a str or pathlib.Path, got {type(path).__name__}")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".map":
        write_movingai_map(grid, path)
    elif suffix in (".yaml", ".yml"):
        write_ros_map(grid, path)
    elif suffix == ".txt":
        write_ascii_map(grid, path)
    elif suffix in (".png", ".bmp", ".pgm"):
        write_image_map(grid, path)
    else:
        raise InputError(
            f"{path}: cannot save a map as {suffix or '(no extension)'!r}; "
            f"supported: {', '.join(SAVE_EXTENSIONS)}"
        )
    return path


def shipped_maps() -> list[str]:
    """The names of the maps shipped in the package (``dplusplus/world/data``)."""
    from importlib import resources

    folder = resources.files("dplusplus.world") / "data"
    return sorted(p.name for p in folder.iterdir() if p.name != "README.md" and p.is_file())


def data_path(name: str) -> Path:
    """The path of a map shipped in the package, e.g. ``data_path("maze-32-32-2.map")``.

    Raises
    ------
    InputError
        If no shipped map has that name (the message lists them).
    """
    from importlib import resources

    if name not in shipped_maps():
        raise InputError(f"no shipped map {name!r}; the package ships {', '.join(shipped_maps())}")
    # The package is installed as files (setuptools, editable or not), so this is a real path.
    return Path(str(resources.files("dplusplus.world") / "data" / name))
