"""The true world of a simulation: static obstacles plus moving objects.

Time is simulated.  Every object moves one cell per ``1 / speed`` seconds on
the same clock as the robot; :meth:`DynamicWorld.advance` plays all object
steps up to a given time, in time order (ties: object order), and reports
whether any of them entered a given cell (an object running into the robot).

Objects
-------
* ``"random"``: a seeded random walk, 4-connected, that never enters a static
  obstacle, leaves the map or overlaps another object (it stays put when every
  move is barred).  Objects do *not* avoid the robot: when one walks into it,
  that is an object-caused collision.
* ``"loop"`` / ``"bounce"``: a scripted path of adjacent cells, followed
  round and round, or back and forth.

An object is one cell, or a ``size`` x ``size`` block whose top-left cell is
its position.

Pace
----
:meth:`DynamicWorld.advance` plays object steps one by one, so its cost grows
with speed x elapsed time.  A world refuses (:meth:`DynamicWorld.check_pace`)
an object that would take more than :data:`MAX_STEPS_PER_ACTION` steps while
the robot carries out its longest action: at that pace the objects jump
around the map between two looks of the robot, which no longer simulates
anything, and one cycle would take minutes.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, check_int
from .grid import BLOCKED, FREE, UNKNOWN, Grid

_STEPS4 = ((1, 0), (0, 1), (-1, 0), (0, -1))
MODES = ("random", "loop", "bounce")
#: The most steps one object may take during one robot action (see "Pace").
MAX_STEPS_PER_ACTION = 100


@dataclass
class MovingObject:
    """One moving object.

    Parameters
    ----------
    position : (x, y)
        Top-left cell at time 0.
    speed : float
        Cells per second (> 0).
    mode : {"random", "loop", "bounce"}
    path : list of (x, y), optional
        The scripted cells (``loop``/``bounce``), starting at ``position``.
    size : int
        Side of the square block it occupies.
    """

    position: tuple[int, int]
    speed: float = 10.0
    mode: str = "random"
    path: list[tuple[int, int]] | None = None
    size: int = 1
    _index: int = field(default=0, repr=False)
    _direction: int = field(default=1, repr=False)
    _next_t: float = field(default=0.0, repr=False)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InputError(f"object mode must be one of {MODES}, got {self.mode!r}")
        if not (self.speed > 0 and np.isfinite(self.speed)):
            raise InputError(f"object speed must be a positive number of cells/s, got {self.speed!r}")
        self.size = check_int(self.size, "object size", 1)
        self.position = (int(self.position[0]), int(self.position[1]))
        if self.mode != "random":
            if not self.path or len(self.path) < 2:
                raise InputError(f"a {self.mode!r} object needs a path of at least two cells")
            self.path = [(int(x), int(y)) for x, y in self.path]
            for a, b in zip(self.path, self.path[1:] + ([self.path[0]] if self.mode == "loop" else [])):
                if max(abs(a[0] - b[0]), abs(a[1] - b[1])) > 1:
                    raise InputError(f"scripted path cells {a} and {b} are not adjacent")
            self.position = self.path[0]
        self._next_t = 1.0 / self.speed

    def cells(self, at: tuple[int, int] | None = None) -> list[tuple[int, int]]:
        """The cells the object covers (at ``at`` if given)."""
        x, y = self.position if at is None else at
        return [(x + i, y + j) for j in range(self.size) for i in range(self.size)]


class DynamicWorld:
    """Static map plus moving objects; ``state`` is the occupancy right now.

    The static map's UNKNOWN cells count as obstacles.
    """

    def __init__(self, grid: Grid, objects: list[MovingObject] | None = None, seed: int = 0):
        static = np.where(grid.state == UNKNOWN, BLOCKED, grid.state).astype(np.uint8)
        self.static = static
        self.state = static.copy()
        self.grid = Grid(self.state, name=grid.name)  # a view the sensors read
        self.objects = list(objects or [])
        self.rng = np.random.default_rng(seed)
        self.t = 0.0
        self._owner = -np.ones(static.shape, dtype=np.int32)  # object index per cell
        self._keep_out: frozenset[tuple[int, int]] = frozenset()  # cells no object steps into now
        for i, ob in enumerate(self.objects):
            for x, y in ob.cells():
                if not (0 <= x < grid.width and 0 <= y < grid.height):
                    raise InputError(f"object {i} at {ob.position} lies off the map")
                if static[y, x] != FREE:
                    raise InputError(f"object {i} at {ob.position} lies on a static obstacle")
                if self._owner[y, x] >= 0:
                    raise InputError(f"objects {self._owner[y, x]} and {i} overlap at {(x, y)}")
                self._owner[y, x] = i
                self.state[y, x] = BLOCKED

    @property
    def dynamic(self) -> bool:
        """Whether the world has moving objects."""
        return bool(self.objects)

    def check_pace(self, action_s: float) -> None:
        """Refuse objects that would take more than :data:`MAX_STEPS_PER_ACTION`
        steps in ``action_s`` seconds (the robot's longest action).

        Raises
        ------
        InputError
            Naming the first object too fast, its speed and the action time.
        """
        for i, ob in enumerate(self.objects):
            steps = ob.speed * action_s
            if steps > MAX_STEPS_PER_ACTION:
                raise InputError(
                    f"moving object {i} would take {steps:.3g} steps during one {action_s:g} s robot "
                    f"action (speed {ob.speed:g} cells/s); at most {MAX_STEPS_PER_ACTION} are "
                    f"simulated: lower the object speed or the cycle time"
                )

    def object_at(self, cell: tuple[int, int]) -> int:
        """Index of the object covering ``cell``, or -1."""
        return int(self._owner[cell[1], cell[0]])

    def occupied_by_object(self, cell: tuple[int, int]) -> bool:
        """Whether a moving object is on ``cell`` now."""
        return self.object_at(cell) >= 0

    def _fits(self, i: int, pos: tuple[int, int]) -> bool:
        h, w = self.static.shape
        for x, y in self.objects[i].cells(pos):
            if not (0 <= x < w and 0 <= y < h) or self.static[y, x] != FREE:
                return False
            if (x, y) in self._keep_out:
                return False
            o = self._owner[y, x]
            if o >= 0 and o != i:
                return False
        return True

    def _place(self, i: int, pos: tuple[int, int]) -> None:
        ob = self.objects[i]
        for x, y in ob.cells():
            self._owner[y, x] = -1
            self.state[y, x] = self.static[y, x]
        ob.position = pos
        for x, y in ob.cells():
            self._owner[y, x] = i
            self.state[y, x] = BLOCKED

    def _next_position(self, i: int) -> tuple[int, int]:
        ob = self.objects[i]
        if ob.mode == "random":
            options = [(ob.position[0] + dx, ob.position[1] + dy) for dx, dy in _STEPS4]
            options = [p for p in options if self._fits(i, p)]
            if not options:
                return ob.position
            return options[int(self.rng.integers(len(options)))]
        assert ob.path is not None  # a scripted object has a path (checked when it is made)
        n = len(ob.path)
        if ob.mode == "loop":
            nxt = (ob._index + 1) % n
        else:
            if not 0 <= ob._index + ob._direction < n:
                ob._direction = -ob._direction
            nxt = ob._index + ob._direction
        pos = ob.path[nxt]
        if not self._fits(i, pos):
            return ob.position  # blocked by another object: wait, keep the script's place
        ob._index = nxt
        return pos

    def move_back(self, i: int, pos: tuple[int, int]) -> bool:
        """Put object ``i`` back at ``pos`` (top-left cell), the cell it came from, when it fits
        there; whether it did.  A body that holds an object up on its way uses it."""
        if pos == self.objects[i].position or not self._fits(i, pos):
            return False
        self._place(i, pos)
        return True

    def advance(
        self,
        t: float,
        robot: tuple[int, int] | None = None,
        *,
        keep_out: Collection[tuple[int, int]] = (),
        hold: Collection[int] = (),
    ) -> int:
        """Play every object step due up to time ``t``.

        ``keep_out`` are cells no object may step into (a body standing there: an object
        blocked by it waits, or a random walker goes another way, as when blocked by another
        object); the objects in ``hold`` take no step now and retry it one step period later
        (one still on its way to its cell).  Both default to none: the objects of before.

        Returns how many steps moved an object onto ``robot`` (the robot's cell
        during this interval).
        """
        hits = 0
        self._keep_out = frozenset(keep_out)
        while self.objects:
            i = min(range(len(self.objects)), key=lambda j: (self.objects[j]._next_t, j))
            ob = self.objects[i]
            if ob._next_t > t + 1e-12:
                break
            if i not in hold:
                pos = self._next_position(i)
                if pos != ob.position:
                    self._place(i, pos)
                    if robot is not None and robot in ob.cells():
                        hits += 1
            ob._next_t += 1.0 / ob.speed
        self._keep_out = frozenset()
        self.t = t
        return hits
