"""Pieces the benchmark suites share: where the data is, the test maps, D++'s
cycle times, path checks and the machine's description.

Every suite imports from here and this module imports no suite, so no suite
imports one that imports it back.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import TypedDict

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from ..errors import InputError
from ..world.grid import Grid

__all__ = [
    "DATA_ENV",
    "DATA_HINT",
    "GET_DATA",
    "available",
    "corner_cuts",
    "dpp_cycles",
    "machine",
    "movingai_dir",
    "movingai_missing",
    "random_grid",
]

#: The environment variable naming the Moving AI data folder.
DATA_ENV = "DPP_MOVINGAI"
#: Where to learn how to get the data, for every message that misses it.
GET_DATA = "to get the data see scripts/get-movingai.sh or docs/benchmarks.md"
#: How to point the suites at the data, and where to get it, for "not found" messages.
DATA_HINT = f"give --data DIR or set {DATA_ENV}; {GET_DATA}"


def movingai_dir(override: str | os.PathLike[str] | None = None) -> Path | None:
    """The Moving AI data folder: the one rule of ``dpp bench``, the scripts and the tests.

    Parameters
    ----------
    override : str or path-like, optional
        A folder given by the user (``dpp bench --data DIR``); it must exist.

    Returns
    -------
    pathlib.Path or None
        ``override`` if given, else ``$DPP_MOVINGAI`` if that is a folder; ``None``
        otherwise (:func:`movingai_missing` says why).  There is no default
        location: a checkout or an installed package finds the data only where
        the user says it is.

    Raises
    ------
    InputError
        If ``override`` is given and is not a folder.
    """
    if override is not None:
        path = Path(override).expanduser()
        if not path.is_dir():
            raise InputError(f"Moving AI data folder not found: {str(override)[:200]!r}")
        return path
    env = os.environ.get(DATA_ENV)
    if env and Path(env).expanduser().is_dir():
        return Path(env).expanduser()
    return None


def movingai_missing() -> str:
    """Why :func:`movingai_dir` finds no folder, and what to do: one line."""
    env = os.environ.get(DATA_ENV)
    why = f"{DATA_ENV}={env[:200]!r} is not a folder" if env else f"{DATA_ENV} is not set"
    return f"{why} ({DATA_HINT})"


def random_grid(size: int, density: float = 0.2, seed: int = 0) -> Grid:
    """A ``size`` x ``size`` map with ``density`` random obstacles, corners cleared."""
    rng = np.random.default_rng(seed)
    state = (rng.random((size, size), dtype=np.float32) < density).astype(np.uint8)
    state[:3, -3:] = 0
    state[-3:, :3] = 0
    return Grid(state, name=f"random{size}-{int(density * 100)}")


def dpp_cycles(grid: Grid, r: int, cycles: int) -> NDArray[np.float64]:
    """Per-cycle compute times of D++ driving from the lower-left corner towards
    the upper-right one for at most ``cycles`` moves.

    Only cycles that searched count: once a cycle has traced a path to the
    goal, the robot follows it without searching (``closed == 0``), and
    those near-free cycles would pull the median down.
    """
    # Imported here so that finding the data or making a map loads no kernel.
    from ..planners.dpp import DPlusPlus
    from ..simulation.navigate import navigate, prepare_run

    res = navigate(
        grid,
        (1, grid.height - 2),
        (grid.width - 2, 1),
        DPlusPlus(r),
        max_steps=cycles,
        before_clock=prepare_run,
    )
    searched = np.asarray(res.cycles.closed) > 0
    return np.asarray(res.cycles.compute_s)[searched]


def corner_cuts(state: NDArray[np.uint8], path_xy: NDArray[np.int_]) -> int:
    """How many diagonal steps of ``path_xy`` (``(x, y)`` rows) pass a blocked corner.

    A diagonal step cuts a corner when either orthogonal neighbour it passes
    is not free in ``state`` (indexed ``[y, x]``).
    """
    a, b = path_xy[:-1], path_xy[1:]
    diag = (a[:, 0] != b[:, 0]) & (a[:, 1] != b[:, 1])
    a, b = a[diag], b[diag]
    return int(np.count_nonzero((state[a[:, 1], b[:, 0]] != 0) | (state[b[:, 1], a[:, 0]] != 0)))


def available(module: str) -> bool:
    """Whether ``module`` (a peer library) can be imported."""
    try:
        __import__(module)
        return True
    except ImportError:
        return False


class Machine(TypedDict):
    """What :func:`machine` tells of the package and the machine."""

    version: str
    python: str
    machine: str
    cpus: int | None
    platform: str


def machine() -> Machine:
    """The package version and the machine the figures come from."""
    return {
        "version": __version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "platform": platform.platform(),
    }
