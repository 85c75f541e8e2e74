"""``dpp demo``: D++ in three unknown worlds shipped with the package."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .planners.dpp import DPlusPlus
from .planners.optimal import plan
from .simulation.navigate import NavResult, navigate, prepare_run
from .visualisation.plot import render_run
from .world.grid import Grid
from .world.io import data_path, load_map


@dataclass(frozen=True)
class DemoCase:
    """One map of ``dpp demo``: a shipped map file, start, goal and D++'s detective range."""

    name: str
    file: str
    start: tuple[int, int]
    goal: tuple[int, int]
    detective_range: int


CASES = (
    DemoCase("u-trap", "u_trap.txt", (24, 24), (24, 3), 5),
    DemoCase("maze", "maze-32-32-2.map", (1, 1), (30, 31), 3),
    DemoCase("open-field", "open_field.txt", (1, 46), (62, 1), 10),
)


def demo_map(file: str) -> Grid:
    """Load one of the maps shipped in ``dplusplus/world/data``."""
    return load_map(data_path(file))


def run_demo(out_dir: str | Path) -> list[tuple[DemoCase, NavResult, float]]:
    """Run every demo case, write one PNG per case into ``out_dir``.

    Returns ``(case, result, optimal_length)`` triples.
    """
    out = Path(out_dir)
    rows = []
    for case in CASES:
        grid = demo_map(case.file)
        result = navigate(
            grid, case.start, case.goal, DPlusPlus(case.detective_range), before_clock=prepare_run
        )
        best = plan(grid, case.start, case.goal)
        render_run(
            grid,
            result,
            out / f"{case.name}.png",
            optimal_path=best.path,
            title=f"D++ (R={case.detective_range}) on {case.name}: {result.status}, "
            f"{result.steps} moves, length {result.length:.1f} "
            f"(optimal {best.length:.1f})",
        )
        assert best.length is not None  # every demo map is solvable
        rows.append((case, result, best.length))
    return rows
