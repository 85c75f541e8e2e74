"""Sensors write what they observe of the true world into the knowledge map.

Every sensor has one method, ``observe(world, knowledge, x, y, heading_deg, t)``,
which records what the robot at cell (x, y) sees and returns the cells whose
knowledge changed.  ``heading_deg`` is the robot's heading in degrees,
counter-clockwise from east (+x), with north (90) pointing *up* the map (-y);
sensors that look all around ignore it.  ``t`` is the simulated time.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import check_int
from ..world.grid import Grid
from .knowledge import Knowledge


@runtime_checkable
class Sensor(Protocol):
    """The interface of every sensor."""

    name: str

    @property
    def reach(self) -> int:
        """Half-width (cells) of the square that holds everything it can see."""

    def observe(
        self, world: Grid, knowledge: Knowledge, x: int, y: int, heading_deg: float = 0.0, t: float = 0.0
    ) -> np.ndarray:
        """Update ``knowledge`` with what is seen from cell (x, y).

        Returns the ``(k, 2)`` array of cells (x, y) whose knowledge changed.
        """


class WindowSensor:
    """Sees every cell of the square of half-width ``half_width`` around the
    robot, through walls (the D++ paper's DETECTIVE RANGE taken as a sensor).

    Parameters
    ----------
    half_width : int
        S >= 1, so the robot always knows its 8 neighbours before it moves.
    """

    name = "window"

    def __init__(self, half_width: int):
        self.half_width = check_int(half_width, "sensor range (half_width)", 1)
        from .window import read_window  # numba: not on the registry's import path

        self._read = read_window

    @property
    def reach(self) -> int:
        """The window's half-width, cells."""
        return self.half_width

    def observe(
        self, world: Grid, knowledge: Knowledge, x: int, y: int, heading_deg: float = 0.0, t: float = 0.0
    ) -> np.ndarray:
        """Copy the world's square of half-width :attr:`reach` around ``(x, y)`` into the knowledge, through
        walls.

        Parameters
        ----------
        world : Grid
            The world as it is now.
        knowledge : Knowledge
            The robot's knowledge, updated in place (its ``last_seen`` stamped ``t``).
        x, y : int
            The robot's cell.
        heading_deg : float
            Not used: the window sees all round.
        t : float
            The time of the reading, s.

        Returns
        -------
        numpy.ndarray
            The ``(k, 2)`` cells whose knowledge changed.
        """
        s = self.half_width
        state, shape = knowledge.state, world.state.shape
        y0, y1 = max(0, y - s), min(shape[0], y + s + 1)
        x0, x1 = max(0, x - s), min(shape[1], x + s + 1)
        if (
            0 <= x < shape[1]
            and 0 <= y < shape[0]
            and state.shape == shape
            and knowledge.last_seen.shape == shape
        ):
            return self._read(world.state, state, knowledge.last_seen, x0, y0, x1, y1, t)
        # a robot off the map or a knowledge of another size: numpy's slicing rules
        seen = world.state[y0:y1, x0:x1]
        known = knowledge.state[y0:y1, x0:x1]
        rows, cols = np.nonzero(seen != known)
        known[:] = seen
        knowledge.last_seen[y0:y1, x0:x1] = t
        return np.stack([cols + x0, rows + y0], axis=1)
