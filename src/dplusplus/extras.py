"""The optional extras: what each one brings, and the one rule for a missing one.

The base install runs every planner, the simulator, ``dpp drive``, ``dpp robot-sim``
(the grid body) and ``dpp paper``.  Some features need more (``pyproject.toml``'s
optional dependencies):

==========  ===================================================  ==============================
extra       packages (import names)                              for
==========  ===================================================  ==============================
physics     mujoco, imageio, imageio_ffmpeg                      the MuJoCo robot body, its
                                                                 pictures and animations
record      rosbags, mcap, mcap_ros2                             recordings (``--record``)
monitor     starlette, uvicorn, websockets                       ``dpp monitor``, ``--monitor``
ros2        cyclonedds, rosbags                                  ``dpp ros2``, ``robot-sim --ros2``
bench       pyastar2d, pathfinding, scipy, networkx, dask, ...   the benchmarks' peers, sweeps
                                                                 on a dask scheduler
==========  ===================================================  ==============================

A feature that needs an extra calls :func:`require` before any work starts
(the command line does so for every command and option before it opens a
link or starts a run), or imports its package with :func:`load`.  Without
the package either raises :class:`MissingExtraError`: an :class:`ImportError`
whose message is one line naming the feature, the extra and how to install
it.  The command line prints it as ``dpp: error: ...`` and exits with 2.
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

#: Each extra's packages, by the names they are imported as.
EXTRAS: dict[str, tuple[str, ...]] = {
    "physics": ("mujoco", "imageio", "imageio_ffmpeg"),
    "record": ("rosbags", "mcap", "mcap_ros2"),
    "monitor": ("starlette", "uvicorn", "websockets"),
    "ros2": ("cyclonedds", "rosbags"),
    "bench": ("pyastar2d", "pathfinding", "scipy", "networkx", "dask", "distributed", "psutil"),
}

#: The base install's packages, by import name (``pyproject.toml``'s dependencies).
DEPENDENCIES: tuple[str, ...] = (
    "numpy",
    "numba",
    "PIL",
    "yaml",
    "matplotlib",
    "tqdm",
    "lazy_loader",
    "serial",
    "cobs",
    "markdown",
)


def install_hint(extra: str) -> str:
    """How to install ``extra`` (the package is installed from a clone of its repository)."""
    return f"pip install -e '.[{extra}]' in a clone"


class MissingExtraError(ImportError):
    """A feature needs an optional extra that is not installed.

    Attributes
    ----------
    extra : str
        The extra to install (a key of :data:`EXTRAS`).
    feature : str
        What needs it (``"the physics body"``, ``"navigate --record"``).
    missing : tuple of str
        The packages that cannot be imported; ``name`` is the first of them.
    """

    def __init__(
        self, extra: str, feature: str, missing: tuple[str, ...] | list[str], why: str | None = None
    ) -> None:
        self.extra, self.feature, self.missing = extra, feature, tuple(missing)
        names = ", ".join(self.missing)
        what = why or (f"{names} {'is' if len(self.missing) == 1 else 'are'} not installed")
        super().__init__(
            f"{feature} needs the {extra} extra ({what}; {install_hint(extra)})",
            name=self.missing[0] if self.missing else None,
        )


def _found(module: str) -> bool:
    """Whether top-level ``module`` can be found (without importing it)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a module set to None in sys.modules, a bad name
        return False


def missing(extra: str, *modules: str) -> list[str]:
    """Those of ``modules`` (default: all of ``extra``'s) that are not installed."""
    if extra not in EXTRAS:
        raise KeyError(f"no extra {extra!r}; known: {', '.join(EXTRAS)}")
    return [m for m in (modules or EXTRAS[extra]) if not _found(m.partition(".")[0])]


def available(extra: str, *modules: str) -> bool:
    """Whether ``modules`` (default: all of ``extra``'s packages) are installed."""
    return not missing(extra, *modules)


def require(extra: str, feature: str, *modules: str) -> None:
    """Raise :class:`MissingExtraError` unless ``modules`` are installed.

    A cheap check (:func:`importlib.util.find_spec`, nothing is imported), to
    make before any work starts.

    Parameters
    ----------
    extra : str
        The extra that brings them (a key of :data:`EXTRAS`).
    feature : str
        What needs them, as the message names it.
    modules : str
        The packages the feature imports; default: all of the extra's.
    """
    absent = missing(extra, *modules)
    if absent:
        raise MissingExtraError(extra, feature, absent)


def load(extra: str, feature: str, module: str) -> ModuleType:
    """Import ``module`` (``"mcap.writer"``); :class:`MissingExtraError` when it cannot be.

    When the package is there but its import fails (a broken install, a
    missing system library), the message says why, still on one line.
    """
    top = module.partition(".")[0]
    try:
        return importlib.import_module(module)
    except MissingExtraError:
        raise
    except ImportError as exc:
        absent = (exc.name or top).partition(".")[0]
        why = None
        if _found(absent):  # there, but its import fails
            why = f"{absent} cannot be imported: {' '.join(str(exc).split())[:120]}"
        raise MissingExtraError(extra, feature, [absent], why) from None


def explain(exc: ImportError, feature: str) -> str | None:
    """One line for ``exc`` when it names an extra's package or a dependency, else None.

    The last resort for an import that no :func:`require` came before: the
    command line then still prints one line naming what to install.
    """
    if isinstance(exc, MissingExtraError):
        return str(exc)
    top = (exc.name or "").partition(".")[0]
    for extra, modules in EXTRAS.items():
        if top in modules:
            return str(MissingExtraError(extra, feature, [top]))
    if top in DEPENDENCIES:
        return (
            f"{feature} needs {top}, a dependency of dplusplus that is not installed "
            f"(pip install -e . in a clone)"
        )
    return None


__all__ = [
    "DEPENDENCIES",
    "EXTRAS",
    "MissingExtraError",
    "available",
    "explain",
    "install_hint",
    "load",
    "missing",
    "require",
]
