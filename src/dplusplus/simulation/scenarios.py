"""Named scenarios that reproduce the paper's dynamic and robot experiments.

``dpp navigate --scenario NAME`` takes the map, start, goal, objects and
settings from one of these; any option given on the command line overrides
the scenario's value.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ..errors import InputError

if TYPE_CHECKING:  # at run time imported where used: listing the scenarios (dpp --help) needs no numpy
    from ..world.grid import Grid
    from ..world.objects import MovingObject


@dataclass(frozen=True)
class Scenario:
    """A shipped scenario: a map, start and goal, moving objects, and the options it sets.

    Attributes
    ----------
    name, description : str
        The name ``--scenario`` takes, and one line about it.
    make_grid : callable
        Makes the map.
    start, goal : (int, int)
        The cells.
    make_objects : callable
        Makes the moving objects (a fresh list each run).
    settings : dict
        Defaults of navigate's options that the command line overrides.
    """

    name: str
    description: str
    make_grid: Callable[[], Grid]
    start: tuple[int, int]
    goal: tuple[int, int]
    make_objects: Callable[[], list[MovingObject]]
    settings: dict[str, Any] = field(default_factory=dict)  # defaults for navigate options


def _paper_dynamic_objects() -> list[MovingObject]:
    from ..world.objects import MovingObject

    # Nine objects clustered in the middle (Fig. 9), one cell per 100 ms each.
    return [
        MovingObject((28 + 2 * i, 28 + 2 * j), speed=10.0, mode="random") for j in range(3) for i in range(3)
    ]


def _paper_robot_grid() -> Grid:
    import numpy as np

    from ..world.grid import FREE, Grid

    # A 12 x 9 lab floor of 30 cm cells with a wall stub on each side of the
    # middle, so the object's crossing is the short way through.
    s = np.full((9, 12), FREE, dtype=np.uint8)
    s[0, :] = s[-1, :] = 1
    s[:, 0] = s[:, -1] = 1
    s[1:3, 6] = 1
    s[6:8, 6] = 1
    return Grid(s, name="paper-robot-floor")


def _paper_maze_grid() -> Grid:
    from ..world.io import data_path, load_map

    return load_map(data_path("fig20_maze.txt"))


def _no_objects() -> list[MovingObject]:
    return []


def _paper_dynamic_grid() -> Grid:
    from ..world.grid import Grid

    return Grid.empty(60, 60, name="paper-dynamic")


def _paper_robot_objects() -> list[MovingObject]:
    from ..world.objects import MovingObject

    # Fig. 25-27: one object moving forward (back and forth) across the middle.
    path = [(5, y) for y in range(1, 8)]
    return [MovingObject(path[0], speed=1.0, mode="bounce", path=path)]


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "paper-dynamic",
            "Fig. 9-10: 60x60 open map, nine objects clustered in the middle moving "
            "randomly one cell per 100 ms, D++ range 10, clearance 1",
            _paper_dynamic_grid,
            (2, 57),
            (57, 2),
            _paper_dynamic_objects,
            {"range": 10, "clearance": 1.0, "cycle_ms": 20.0, "robot": "point"},
        ),
        Scenario(
            "paper-robot-dynamic",
            "Fig. 25-27: the paper's robot (diffdrive, 30 cm cells) crossing a 12x9 floor "
            "while one object moves back and forth across the middle, D++ range 5",
            _paper_robot_grid,
            (2, 4),
            (10, 4),
            _paper_robot_objects,
            {"range": 5, "clearance": 0.0, "cycle_ms": 20.0, "robot": "diffdrive"},
        ),
        Scenario(
            "paper-robot-maze",
            "Fig. 20-22: the paper's robot (diffdrive, 30 cm cells, its six IR rangers) in "
            "the 7x6-cell maze, unknown in advance, D++ range 3",
            _paper_maze_grid,
            (0, 0),
            (6, 5),
            _no_objects,
            {"range": 3, "clearance": 0.0, "cycle_ms": 20.0, "robot": "diffdrive", "sensor": "ir"},
        ),
    )
}


def get_scenario(name: str) -> Scenario:
    """The shipped scenario named ``name``.

    Raises
    ------
    InputError
        No scenario has that name (the known ones are listed).
    """
    try:
        return SCENARIOS[name]
    except KeyError:
        raise InputError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}") from None


def random_objects(
    grid: Grid,
    n: int,
    speed: float,
    seed: int,
    avoid: tuple[tuple[int, int], ...] = (),
    taken: Collection[tuple[int, int]] = (),
) -> list[MovingObject]:
    """``n`` one-cell random walkers on distinct free cells (seeded), away from ``avoid``.

    ``taken`` are cells other objects stand on: a walker drawn onto one is drawn again from
    the same generator, so that the walkers that do not meet one are where they were without it.
    """
    import numpy as np

    from ..world.grid import FREE
    from ..world.objects import MovingObject

    if n < 0:
        raise InputError(f"number of objects must be >= 0, got {n}")
    free = np.argwhere(grid.state == FREE)  # (y, x)
    keep = np.ones(len(free), dtype=bool)
    for ax, ay in avoid:
        keep &= np.maximum(abs(free[:, 1] - ax), abs(free[:, 0] - ay)) > 2
    free = free[keep]
    if n > len(free):
        raise InputError(f"cannot place {n} objects: only {len(free)} free cells away from start and goal")
    rng = np.random.default_rng(seed)
    idx = [int(k) for k in rng.choice(len(free), size=n, replace=False)] if n else []
    taken_set = set(taken)
    if any((int(free[k, 1]), int(free[k, 0])) in taken_set for k in idx):
        left = [k for k in range(len(free)) if (int(free[k, 1]), int(free[k, 0])) not in taken_set]
        if n > len(left):
            raise InputError(f"cannot place {n} objects: only {len(left)} free cells besides the others")
        for j in range(len(idx)):
            while (int(free[idx[j], 1]), int(free[idx[j], 0])) in taken_set or idx[j] in idx[:j] + idx[
                j + 1 :
            ]:
                idx[j] = left[int(rng.integers(len(left)))]
    picks = free[idx] if n else free[:0]
    return [MovingObject((int(x), int(y)), speed=speed, mode="random") for y, x in picks]
