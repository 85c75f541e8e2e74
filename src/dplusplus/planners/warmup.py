"""Load (or compile, the first time) the numba kernels a caller uses, before anything is timed.

numba caches compiled kernels on disk (``cache=True``); the first call in a
process still pays for loading them, and the very first run after an install
or an upgrade pays for compiling them.  Timed code calls :func:`warm_up`
first so that first-move latencies and cycle times measure the search, not
the loader.  A caller that needs a few planners names them
(``warm_up(planners=("astar",))``), so that it loads and compiles only their
kernels; ``warm_up()`` does every planner and sensor.  ``warm_up(again=True)``
runs the tiny problems even when that is done: after a large memory write
(navigate's set-up), it brings the planners' code back into the CPU caches
before a timing starts.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from ..sensing.knowledge import Knowledge
    from ..world.grid import Grid
    from .base import Planner


class _Observes(Protocol):
    """What the warm-up calls of a sensor."""

    def observe(
        self, world: Grid, knowledge: Knowledge, x: int, y: int, heading_deg: float = 0.0, t: float = 0.0
    ) -> np.ndarray: ...


#: what has been warmed in this process
_done: set[str] = set()

_W, _H = 5, 4  # the tiny map: big enough for a diagonal and a detour


def _tiny_state() -> np.ndarray:
    return np.zeros((_H, _W), dtype=np.uint8)


def _unknown() -> np.ndarray:
    from ..world.grid import UNKNOWN

    return np.full((_H, _W), UNKNOWN, dtype=np.uint8)


def _decide(make: Callable[[], Planner]) -> Callable[[], None]:
    """A warmer that runs one decision of a planner built by ``make`` on the tiny unknown map."""

    def run() -> None:
        from .follow import warm

        planner = make()
        planner.reset(_W, _H, (0, 0), (_W - 1, _H - 1))
        planner.decide(_unknown(), (0, 0))
        warm()  # one decision may not follow a path: the follower's kernel too

    return run


def _grid_search(algo: str) -> Callable[[], None]:
    def run() -> None:
        from .optimal import GridSearch, KnownMapPlanner

        GridSearch(algo).search(_tiny_state(), (0, 0), (_W - 1, _H - 1))
        _decide(lambda: KnownMapPlanner(algo))()

    return run


def _planner(name: str, *, detective_range: int = 10, lookahead: int | None = None) -> Callable[[], None]:
    def make() -> Planner:
        from .registry import make_planner

        return make_planner(name, detective_range=detective_range, lookahead=lookahead)

    return _decide(make)


def _both(*warmers: Callable[[], None]) -> Callable[[], None]:
    def run() -> None:
        for w in warmers:
            w()

    return run


def _clearance() -> None:
    from ..sensing.clearance import Clearance

    knowledge = _unknown()
    knowledge[1, 1] = 1
    Clearance(1.0, _W, _H).update(knowledge, np.array([[1, 1]]), (0, 0), (_W - 1, _H - 1))


def _sensor(make: Callable[[], _Observes]) -> Callable[[], None]:
    def run() -> None:
        from ..sensing.knowledge import Knowledge
        from ..world.grid import Grid

        make().observe(Grid(_tiny_state()), Knowledge(_W, _H), 0, 0, 0.0, 0.0)

    return run


def _window() -> _Observes:
    from ..sensing.sensors import WindowSensor

    return WindowSensor(2)


def _los() -> _Observes:
    from ..sensing.los import LineOfSightSensor

    return LineOfSightSensor(2)


def _ir() -> _Observes:
    from ..sensing.ir import IRSensor

    return IRSensor(noise_cm=1.0, dropout=0.1, seed=0)


def _occupancy() -> None:
    """The host's occupancy grid, fed one reading of each kind (a hit, nothing, no reading)."""
    import math

    from ..sensing.ir import IRSensor
    from ..sensing.occupancy import OccupancyGrid

    sensor = IRSensor(cell_cm=30.0)
    warm = [15.0, math.inf, math.nan] + [math.inf] * (len(sensor.beams) - 3)
    OccupancyGrid(3, 3).update(sensor, 1, 1, 0.0, warm)


#: planner name (as :data:`~dplusplus.planners.registry.PLANNERS`) -> its tiny problem
PLANNER_WARMERS: dict[str, Callable[[], None]] = {
    "dpp": _planner("dpp", detective_range=1),
    "dppm": _planner("dppm", detective_range=1),
    "astar": _grid_search("astar"),
    "dijkstra": _grid_search("dijkstra"),
    "astar-replan": _planner("astar-replan"),
    "dstar": _planner("dstar"),
    "dstar-focused": _planner("dstar-focused"),
    "dstar-lite": _planner("dstar-lite"),
    "apf": _planner("apf"),
    "greedy": _planner("greedy"),
    "lrta": _both(_planner("lrta"), _planner("lrta", lookahead=2)),
    "lss-lrta": _planner("lss-lrta", lookahead=4),
    "rtaa": _planner("rtaa", lookahead=4),
}

#: sensor or layer name -> its tiny problem
SENSOR_WARMERS: dict[str, Callable[[], None]] = {
    "clearance": _clearance,
    "window": _sensor(_window),
    "los": _sensor(_los),
    "ir": _sensor(_ir),
    "occupancy": _occupancy,
}


def _names(given: Iterable[str] | None, known: dict[str, Callable[[], None]], what: str) -> list[str]:
    names = list(dict.fromkeys(given or ()))
    bad = [n for n in names if n not in known]
    if bad:
        raise ValueError(f"warm_up: unknown {what} {bad[0]!r}; known: {', '.join(known)}")
    return names


def warm_up(
    again: bool = False, *, planners: Iterable[str] | None = None, sensors: Iterable[str] | None = None
) -> None:
    """Run the kernels of the named planners and sensors once on a tiny map.

    Parameters
    ----------
    again : bool
        Run the tiny problems even if done before (they are cheap):
        after a large memory write, this brings the planners' code and
        interpreter state back into the CPU caches, so that the next timing
        does not pay for the write (see
        :func:`~dplusplus.simulation.navigate.navigate`).  Without it, what
        was warmed before in this process is skipped.
    planners : iterable of str, optional
        Planner names as :data:`~dplusplus.planners.registry.PLANNERS` has
        them (``"astar"`` and ``"dijkstra"`` also cover
        :class:`~dplusplus.planners.optimal.GridSearch`).
    sensors : iterable of str, optional
        Any of ``"clearance"`` (the inflation layer), ``"window"``, ``"los"``
        and ``"ir"`` (the sensors, as ``dpp navigate --sensor`` names them).

    When neither ``planners`` nor ``sensors`` is given, every planner and
    sensor is warmed; when one is given, only what is named.

    Raises
    ------
    ValueError
        For a name that is not known.
    """
    if planners is None and sensors is None:
        todo = [*PLANNER_WARMERS, *SENSOR_WARMERS]
    else:
        todo = [*_names(planners, PLANNER_WARMERS, "planner"), *_names(sensors, SENSOR_WARMERS, "sensor")]
    warmers = {**PLANNER_WARMERS, **SENSOR_WARMERS}
    for name in todo:
        if again or name not in _done:
            warmers[name]()
            _done.add(name)


def warm_up_for(
    planner: object, sensor: object | None = None, *, clearance: bool = False, again: bool = False
) -> None:
    """Warm what one navigation run uses: its planner's and sensor's kernels, found by their
    ``name`` (a planner or sensor of another package has none here), and the clearance
    layer's when ``clearance``.  ``again`` as for :func:`warm_up`."""
    from .base import Named

    name = planner.name if isinstance(planner, Named) else None
    sensor_name = sensor.name if isinstance(sensor, Named) else None
    warm_up(
        again,
        planners=[name] if name in PLANNER_WARMERS else [],
        sensors=[s for s in (sensor_name, "clearance" if clearance else None) if s in SENSOR_WARMERS],
    )
