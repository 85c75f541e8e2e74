"""Load (or compile, the first time) every numba kernel before anything is timed.

numba caches compiled kernels on disk (``cache=True``); the first call in a
process still pays for loading them.  Timed code calls :func:`warm_up` first so
that first-move latencies and cycle times measure the search, not the loader.
``warm_up(again=True)`` runs the tiny problems even when that is done: after a
large memory write (navigate's set-up), it brings the planners' code back into
the CPU caches before a timing starts.
"""

from __future__ import annotations

import numpy as np

_done = False


def warm_up(again: bool = False) -> None:
    """Run each kernel once on a tiny map (without ``again``: only the first call
    does anything).

    Parameters
    ----------
    again : bool
        Run the tiny problems even if done before (about 0.6 ms): after a
        large memory write, this brings the planners' code and interpreter
        state back into the CPU caches, so that the next timing does not pay
        for the write (see :func:`~dplusplus.simulation.navigate.navigate`).
    """
    global _done
    if _done and not again:
        return
    from ..planners.dpp import DPlusPlus
    from ..planners.optimal import AStarReplan, GridSearch
    from ..world.grid import Grid

    grid = Grid(np.zeros((4, 5), dtype=np.uint8))
    for algo in ("astar", "dijkstra"):
        GridSearch(algo).search(grid.state, (0, 0), (4, 3))
    knowledge = np.full((4, 5), 2, dtype=np.uint8)
    from ..planners.dstar import DStar
    from ..planners.dstar_lite import DStarLite
    from ..planners.local import GreedyBestFirst, PotentialField
    from ..planners.optimal import KnownMapPlanner
    from ..planners.realtime import LRTAStar, LSSLRTAStar, RTAAStar

    for planner in (DPlusPlus(1), AStarReplan(), KnownMapPlanner("astar"), DStarLite(), DStar(),
                    DStar(focused=True), LRTAStar(), LRTAStar(2), LSSLRTAStar(4), RTAAStar(4),
                    GreedyBestFirst(), PotentialField()):
        planner.reset(5, 4, (0, 0), (4, 3))
        planner.decide(knowledge, (0, 0))
    from ..sensing import Clearance, IRSensor, Knowledge, LineOfSightSensor

    knowledge[1, 1] = 1
    Clearance(1.0, 5, 4).update(knowledge, np.array([[1, 1]]), (0, 0), (4, 3))
    for sensor in (LineOfSightSensor(2), IRSensor(noise_cm=1.0, dropout=0.1, seed=0)):
        sensor.observe(grid, Knowledge(5, 4), 0, 0, 0.0, 0.0)
    _done = True
