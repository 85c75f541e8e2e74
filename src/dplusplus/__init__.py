"""dplusplus: mobile-robot grid navigation with the D++ algorithm.

Quick tour::

    import dplusplus as dpp
    grid = dpp.load_map("map.map")                     # Moving AI, ROS YAML, PNG/BMP, text
    best = dpp.plan(grid, (0, 0), (10, 5), "astar")   # known-map optimum
    run = dpp.navigate(grid, (0, 0), (10, 5), dpp.DPlusPlus(10),
                       dpp.WindowSensor(10))           # unknown world, one cell per cycle

Cells are ``(x, y)`` = (column, row), 0-based, origin at the top-left cell.

The public names are loaded on first use (PEP 562, with ``lazy_loader``; the
list is ``__init__.pyi``, which type checkers read), so that ``import
dplusplus`` and the command line's help and input checks do not pay for
importing numba and the planners.
"""

from __future__ import annotations

from typing import Any

import lazy_loader as _lazy

from . import _numba_cache

# Before any kernel is defined: this package's kernels get their own cache folder.
_numba_cache.install()

# The names and the subpackages (``dplusplus.world``) are those of __init__.pyi.
_lazy_getattr, __dir__, _names = _lazy.attach_stub(__name__, __file__)
_SUBPACKAGES = {"bench", "navigation", "planners", "robot", "sensing", "simulation", "visualisation", "world"}
__all__ = [name for name in sorted(_names) if name not in _SUBPACKAGES]


def _version() -> str:
    """The installed distribution's version: the one place it is written is pyproject.toml."""
    from importlib import metadata  # not at import: it takes longer than the rest of the CLI's set-up

    try:
        return metadata.version("dplusplus")
    except metadata.PackageNotFoundError:  # a source tree on sys.path, not installed
        return "0+unknown"


def __getattr__(name: str) -> Any:
    if name == "__version__":
        globals()["__version__"] = version = _version()
        return version
    return _lazy_getattr(name)
