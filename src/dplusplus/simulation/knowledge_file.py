"""The robot's learned knowledge on disk (``--knowledge-out`` / ``--knowledge-in``).

A knowledge file is a ROS map_server map (a ``.yaml`` file and a ``.pgm``
image beside it, trinary: free, blocked, unknown), as ``docs/knowledge-files.md``
describes: the cells the robot saw free or blocked, and UNKNOWN for the cells
it never saw.  :func:`dplusplus.world.io.load_map` reads it like any map, and
any map that reader reads can be given as starting knowledge (a map without
unknown cells is a robot that knows everything).  Its size must be the map's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..world.grid import BLOCKED, FREE, UNKNOWN, Grid

#: Extensions a knowledge file is written with (a ROS map: the only format with unknown cells).
KNOWLEDGE_EXTENSIONS = (".yaml", ".yml")
#: Metres per cell written when the caller gives none (the paper's 30 cm cells).
DEFAULT_CELL_M = 0.3


def check_knowledge_out(
    path: str | Path,
    keep: str | Path | None = None,
    *,
    inputs: tuple[tuple[str, str | Path | None], ...] = (),
) -> Path:
    """Refuse, before a run, a knowledge file name that could not be written, or that would
    overwrite ``keep`` (the run's map) or one of ``inputs`` (``--knowledge-in``), by the
    rule of :func:`dplusplus.outputs.check_destination`.

    Raises
    ------
    InputError
        For an extension other than ``.yaml`` / ``.yml``, a folder that does not exist or
        cannot be written, or a name (or its image's) that is an input's.
    """
    from ..outputs import OutputError, check_destination

    path = Path(path)
    if path.suffix.lower() not in KNOWLEDGE_EXTENSIONS:
        raise OutputError(
            f"--knowledge-out {path}: a knowledge file is a ROS map, name it "
            f"*.yaml (it keeps the unknown cells; an image goes beside it)"
        )
    return check_destination(
        path, "--knowledge-out", KNOWLEDGE_EXTENSIONS, inputs=(("the map", keep), *inputs), beside=(".pgm",)
    )


def load_knowledge(
    path: str | Path, width: int, height: int, cells: dict[str, tuple[int, int]] | None = None
) -> Grid:
    """Read a knowledge file (any map :func:`~dplusplus.world.io.load_map` reads).

    ``cells`` names cells the knowledge must not say are blocked (``{"start": (x, y),
    "goal": (x, y)}``): such a run could only end unreachable.

    Raises
    ------
    InputError
        For a file that cannot be read as a map (a :class:`~dplusplus.world.grid.MapError`),
        or one whose size is not ``width`` x ``height``, or that blocks one of ``cells``.
    """
    from ..world.io import load_map

    grid = load_map(path)
    if (grid.width, grid.height) != (width, height):
        raise InputError(
            f"--knowledge-in {path}: the knowledge is {grid.width}x{grid.height} "
            f"cells, the map {width}x{height}"
        )
    for name, cell in (cells or {}).items():
        if grid.state[cell[1], cell[0]] == BLOCKED:
            raise InputError(f"--knowledge-in {path}: it says the {name} {tuple(cell)} is blocked")
    return grid


def save_knowledge(
    state: np.ndarray, path: str | Path, *, cell_m: float = DEFAULT_CELL_M, visited: np.ndarray | None = None
) -> Path:
    """Write a knowledge map (FREE / BLOCKED / UNKNOWN per cell) as a ROS map.

    ``visited`` (``(n, 2)`` cells x, y: the run's trajectory) are written FREE
    where the sensors left them UNKNOWN: the robot stood there (its own cell
    is never one its rangers report).

    Returns
    -------
    pathlib.Path
        The YAML file written (the ``.pgm`` image is beside it).
    """
    from ..world.rosmap import write_ros_map

    path = check_knowledge_out(path)
    return write_ros_map(learnt_map(state, visited), path, resolution=cell_m, what="--knowledge-out")


def learnt_map(state: np.ndarray, visited: np.ndarray | None = None) -> Grid:
    """What a run learnt, as the next run's starting knowledge: ``state`` with the
    ``visited`` cells (x, y) FREE where the sensors left them UNKNOWN (what a
    knowledge file holds, without the file)."""
    state = np.array(state, dtype=np.uint8)
    if visited is not None and len(visited):
        xs, ys = np.asarray(visited, dtype=np.int64).reshape(-1, 2).T
        unseen = state[ys, xs] == UNKNOWN
        state[ys[unseen], xs[unseen]] = FREE
    return Grid(state)


__all__ = ["KNOWLEDGE_EXTENSIONS", "check_knowledge_out", "learnt_map", "load_knowledge", "save_knowledge"]
