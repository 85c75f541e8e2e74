"""The robot's knowledge map: UNKNOWN until a sensor reports a cell."""

from __future__ import annotations

import numpy as np

from ..world.grid import UNKNOWN, Grid


class Knowledge:
    """What the robot believes about each cell (FREE / BLOCKED / UNKNOWN), and
    when it last observed it.

    A cell seen BLOCKED (say, by a moving object) and later seen FREE becomes
    FREE again: the latest observation wins.

    Parameters
    ----------
    width, height : int
        The map size, the only thing the robot knows at the start.
    """

    def __init__(self, width: int, height: int):
        self.state = np.full((height, width), UNKNOWN, dtype=np.uint8)
        # Simulated time (s) of the last observation of each cell; -inf = never.
        self.last_seen = np.full((height, width), -np.inf, dtype=np.float32)

    @classmethod
    def full(cls, grid: Grid) -> Knowledge:
        """Knowledge of a robot that was given the whole map in advance."""
        k = cls(grid.width, grid.height)
        k.state[:] = grid.state
        k.last_seen[:] = 0.0
        return k

    @classmethod
    def given(cls, state: np.ndarray) -> Knowledge:
        """Knowledge that is ``state`` itself (kept, not copied): a map received whole.

        Its cells count as seen at time 0, as :meth:`full`'s do; the stamps start as
        zeros the system hands out untouched, so a large map costs no pass over them.
        """
        k = cls.__new__(cls)
        k.state = np.ascontiguousarray(state, dtype=np.uint8)
        k.last_seen = np.zeros(k.state.shape, dtype=np.float32)
        return k

    def record(self, xs: np.ndarray, ys: np.ndarray, states: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Write observations of cells (xs[i], ys[i]) with ``states[i]`` at time ``t``.

        Returns the ``(k, 2)`` array of the cells (x, y) whose state changed.
        """
        xs = np.asarray(xs, dtype=np.int64)
        ys = np.asarray(ys, dtype=np.int64)
        states = np.asarray(states, dtype=np.uint8)
        diff = self.state[ys, xs] != states
        self.state[ys, xs] = states
        self.last_seen[ys, xs] = t
        return np.stack([xs[diff], ys[diff]], axis=1)

    @property
    def observed(self) -> np.ndarray:
        """Boolean map of the cells observed at least once."""
        observed: np.ndarray = self.state != UNKNOWN
        return observed
