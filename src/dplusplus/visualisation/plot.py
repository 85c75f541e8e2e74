"""Pictures of maps and runs (PNG, with matplotlib's Agg backend).

Drawing is kept apart from the planners and the simulator: it reads a finished
:class:`~dplusplus.simulation.navigate.NavResult` and never runs inside a
search loop.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..world.grid import BLOCKED, UNKNOWN, Grid

if TYPE_CHECKING:
    from ..navigation.result import NavResult

# RGB colours of the paper's legend (Fig. 3) as near as a plain palette goes.
_FREE = (1.0, 1.0, 1.0)
_BLOCKED = (0.15, 0.15, 0.15)
_UNKNOWN = (0.78, 0.78, 0.78)
_OLD = (0.72, 0.85, 1.0)


def _base_image(grid: Grid, old_mask: np.ndarray | None) -> np.ndarray:
    img = np.empty((grid.height, grid.width, 3))
    img[:] = _FREE
    if old_mask is not None:
        img[old_mask] = _OLD
    img[grid.state == UNKNOWN] = _UNKNOWN
    img[grid.state == BLOCKED] = _BLOCKED
    return img


def render_run(
    grid: Grid,
    result: NavResult,
    path: str | Path,
    *,
    title: str | None = None,
    optimal_path: np.ndarray | None = None,
    dpi: int = 110,
    draw: Callable[[Any], None] | None = None,
    what: str = "render_run",
) -> Path:
    """Write a PNG of ``result``: map, OLD cells, trajectory, waypoints, start, goal.

    Parameters
    ----------
    grid : Grid
        The true map.
    result : NavResult
        A finished navigation run.
    path : str or Path
        Where the PNG goes.
    optimal_path : (n, 2) array, optional
        Known-map shortest path, drawn dashed for comparison.
    draw : callable, optional
        Called with the matplotlib axes after the map and the waypoints and before
        the trajectory, to add layers of its own (moving objects, for example).
    what : str
        The option or function that names the file, in the one line of a failed write.

    Raises
    ------
    dplusplus.outputs.OutputError
        If the file cannot be written (the old file is kept: see :mod:`dplusplus.outputs`).
    """
    import matplotlib as mpl

    mpl.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    scale = max(grid.width, grid.height)
    fig, ax = plt.subplots(figsize=(6.4, 6.4 * grid.height / grid.width + 0.6))
    ax.imshow(_base_image(grid, result.old_mask), interpolation="nearest", origin="upper")
    waypoints = [w for w in result.cycles.waypoint if w is not None]
    if waypoints:
        wp = np.unique(np.asarray(waypoints), axis=0)
        ax.scatter(
            wp[:, 0],
            wp[:, 1],
            s=max(2, 600 / scale),
            c="orange",
            marker="s",
            linewidths=0,
            label="waypoints",
            zorder=2,
        )
    if optimal_path is not None and len(optimal_path):
        ax.plot(
            optimal_path[:, 0],
            optimal_path[:, 1],
            "--",
            color="green",
            lw=1.0,
            label="optimal (known map)",
            zorder=3,
        )
    if draw is not None:
        draw(ax)
    t = result.trajectory
    ax.plot(t[:, 0], t[:, 1], "-", color="crimson", lw=1.6, label="trajectory", zorder=5)
    ax.plot(*result.start, "o", color="blue", ms=7, label="start", zorder=6)
    ax.plot(*result.goal, "*", color="gold", mec="black", ms=13, label="goal", zorder=6)
    ax.set_xlim(-0.5, grid.width - 0.5)
    ax.set_ylim(grid.height - 0.5, -0.5)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(
        title or f"{result.algo}: {result.status}, {result.steps} moves, length {result.length:.1f}",
        fontsize=10,
    )
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=3, fontsize=8, frameon=False)
    fig.tight_layout()
    from ..outputs import save_figure

    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        save_figure(fig, path, what, dpi=dpi)
    finally:
        plt.close(fig)
    return path
