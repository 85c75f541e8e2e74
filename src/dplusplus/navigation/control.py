"""Changes asked of a run while it goes on, and the read-only view its observers get.

A live monitor's clicks (an obstacle added or removed, the goal moved) are
:data:`Command` values.  Whoever asks puts them into the run's
:class:`ControlQueue` (``Navigation.controls``); the loop carries them out
between cycles (``Navigation.between_cycles``) and tells each asker the outcome.
Observers never change the run: they are given a :class:`SimView`, which reads
the run and refuses to write it.

An observer that paces the run (a monitor feed paused or slowed from a page)
also has a ``between(view)`` method, an iterator: the loop holds between
cycles while it runs and carries out the queue at each item it yields, so
that a click on a paused run takes effect at once.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from ..errors import InputError
from ..planners.base import Cell, Planner, Status

if TYPE_CHECKING:
    from ..sensing.clearance import Clearance
    from ..sensing.knowledge import Knowledge
    from ..sensing.sensors import Sensor
    from ..world.grid import Grid
    from ..world.motion import MotionModel
    from ..world.objects import DynamicWorld
    from .body import Pose
    from .loop import Navigation


@dataclass(frozen=True)
class SetObstacle:
    """Add (``blocked`` true) or remove a static obstacle of the true map at ``cell``;
    ``blocked`` ``None`` toggles it."""

    cell: Cell
    blocked: bool | None = None


@dataclass(frozen=True)
class SetGoal:
    """Move the goal to ``cell`` (the planner is reset for it)."""

    cell: Cell


Command = SetObstacle | SetGoal
#: Told the outcome of one command once the loop carried it out: ``None``, or the
#: :class:`~dplusplus.errors.InputError` that refused it.
Reply = Callable[[InputError | None], None]


class ControlQueue:
    """Commands waiting for the loop, put from any thread, taken in order."""

    def __init__(self) -> None:
        self._items: deque[tuple[Command, Reply | None]] = deque()
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._items)

    def put(self, command: Command, reply: Reply | None = None) -> None:
        """Queue ``command``; ``reply`` is called with its outcome when the loop carried it out."""
        if not isinstance(command, (SetObstacle, SetGoal)):
            raise TypeError(f"expected a SetObstacle or SetGoal, got {type(command).__name__}")
        with self._lock:
            self._items.append((command, reply))

    def take(self) -> list[tuple[Command, Reply | None]]:
        """Every queued command with its reply, oldest first; the queue is then empty."""
        if not self._items:
            return []
        with self._lock:
            items = list(self._items)
            self._items.clear()
        return items


class SimView:
    """What an observer may see of a run (:class:`~dplusplus.navigation.loop.Navigation`):
    its state, read-only.  Changes go into :attr:`controls`."""

    __slots__ = ("_sim",)
    _sim: Navigation

    def __init__(self, sim: Navigation) -> None:
        object.__setattr__(self, "_sim", sim)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"a SimView is read-only ({name!r}): put a command into its controls")

    # -- the problem and the robot ---------------------------------------------
    @property
    def grid(self) -> Grid:
        """The map the run plans on (its size; a host's blank map)."""
        return self._sim.grid

    @property
    def truth(self) -> Grid | None:
        """The true map observers show, or ``None`` (a robot's unknown world)."""
        return self._sim.truth

    def true_state(self) -> np.ndarray | None:
        """The true map's cells as observers show them (with this world's edits), or ``None``."""
        return self._sim.true_state()

    @property
    def start(self) -> Cell:
        """The run's start cell."""
        return self._sim.start

    @property
    def goal(self) -> Cell:
        """The run's goal cell (a page may have moved it)."""
        return self._sim.goal

    @property
    def here(self) -> Cell:
        """The robot's cell."""
        return self._sim.here

    @property
    def t(self) -> float:
        """The simulated clock, s."""
        return self._sim.t

    @property
    def trajectory(self) -> Sequence[Cell]:
        """The cells occupied so far, start first."""
        return self._sim.trajectory

    @property
    def status(self) -> Status | None:
        """The run's final status, ``None`` while it goes on."""
        return self._sim.status

    @property
    def running(self) -> bool:
        """Whether the run goes on (False once it has ended or stopped)."""
        return self._sim.running

    @property
    def planner(self) -> Planner:
        """The planner deciding the moves (read it; the loop drives it)."""
        return self._sim.planner

    @property
    def connectivity(self) -> int:
        """The moves allowed: 8 (diagonals too) or 4."""
        return self._sim.connectivity

    @property
    def decided_at(self) -> Cell:
        """The robot's cell at the last decision."""
        return self._sim.decided_at

    @property
    def knowledge(self) -> Knowledge:
        """The robot's knowledge (read it; the loop writes it)."""
        return self._sim.knowledge

    def evidence(self) -> np.ndarray | None:
        """The body's occupancy evidence (log-odds, ``float32``, read-only), or ``None``
        for a body that keeps none (:class:`~dplusplus.navigation.body.HasEvidence`)."""
        from .body import HasEvidence

        body = self._sim.body
        if not isinstance(body, HasEvidence):
            return None
        ev = body.evidence()
        if ev is None:
            return None
        view = ev.view()
        view.flags.writeable = False
        return view

    def poses(self) -> tuple[Pose, Pose] | None:
        """The robot's true pose and its own estimate, in cells, when the body knows both
        (:class:`~dplusplus.navigation.body.KnowsPose`), else ``None``."""
        from .body import KnowsPose

        body = self._sim.body
        return body.poses() if isinstance(body, KnowsPose) else None

    @property
    def layer(self) -> Clearance | None:
        """The clearance layer the planner plans on, or None when the run keeps no clearance."""
        return self._sim.layer

    @property
    def sensor(self) -> Sensor:
        """The sensor the body reads the world with."""
        return self._sim.sensor

    @property
    def motion(self) -> MotionModel:
        """The body's motion model (point robot or differential drive)."""
        return self._sim.motion

    @property
    def world(self) -> DynamicWorld | None:
        """The true world simulated here (read it; change it through :attr:`controls`),
        or ``None`` (a robot over the link)."""
        return self._sim.world

    @property
    def link_stats(self) -> Callable[[], dict[str, Any]] | None:
        """The link's statistics now (``dpp drive``), or ``None``."""
        return self._sim.link_stats

    @property
    def controls(self) -> ControlQueue:
        """Where commands for the run go; the loop carries them out between cycles."""
        return self._sim.controls


@runtime_checkable
class Pacer(Protocol):
    """An observer that may hold the loop between cycles (a paused monitor)."""

    def between(self, view: SimView) -> Iterator[None]:
        """Runs between two cycles; the loop carries out its queue at each item yielded."""
        ...


__all__ = ["Command", "ControlQueue", "Pacer", "Reply", "SetGoal", "SetObstacle", "SimView"]
