"""What a robot body does for the navigation loop, and what it answers.

A :class:`Body` is whatever carries the robot's sensors and wheels: the
simulated grid world (:class:`~dplusplus.simulation.world_body.WorldBody`), a
robot over the link (:class:`~dplusplus.system.host.Host`, which a MuJoCo body
in process answers too).  The loop (:class:`~dplusplus.navigation.loop.Navigation`)
asks it three things, each at the loop's clock ``t``:

* :meth:`Body.sense`: read the sensors into the robot's knowledge; answers a
  :class:`Sensed` (where the body is, which cells changed);
* :meth:`Body.execute`: carry out one decided move; answers an :class:`Outcome`;
* :meth:`Body.wait`: stand still for one wait; answers an :class:`Outcome`.

A body writes only the knowledge it is handed (its sensors' readings, the cells
it felt or bumped into) and its own state; the loop keeps the run's state
(status, pose, trajectory, clock, counts) from what the answers say.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from ..planners.base import Cell, Status
from ..world.moves import can_step

if TYPE_CHECKING:
    from ..sensing.knowledge import Knowledge
    from ..sensing.sensors import Sensor
    from ..world.grid import Grid
    from ..world.motion import MotionModel
    from ..world.objects import DynamicWorld

_NO_CELLS = np.zeros((0, 2), dtype=np.int64)


class IllegalMoveError(RuntimeError):
    """A planner asked for a move the true map does not allow (a planner bug)."""


def check_move(world: np.ndarray, here: Cell, there: Cell, connectivity: int) -> None:
    """Raise :class:`IllegalMoveError` unless ``here -> there`` is one legal move on ``world``."""
    dx, dy = there[0] - here[0], there[1] - here[1]
    ok = max(abs(dx), abs(dy)) == 1 and (connectivity == 8 or dx == 0 or dy == 0)
    if not ok or not can_step(world, here[0], here[1], dx, dy, False):
        raise IllegalMoveError(
            f"illegal move {here} -> {there}: blocked, off the map, "
            f"corner-cutting or not a {connectivity}-connected step"
        )


@dataclass(frozen=True)
class Sensed:
    """A body's answer to :meth:`Body.sense`: its cell, and the knowledge cells the reading changed."""

    cell: Cell
    changed: np.ndarray


@dataclass(frozen=True, kw_only=True)
class Outcome:
    """A body's answer to :meth:`Body.execute` or :meth:`Body.wait`.

    Attributes
    ----------
    cell : (x, y)
        Where the robot is afterwards, as the body knows it.
    actions : tuple of str
        The motion model's actions carried out as asked (``"wait"`` for a wait).
    elapsed_s : float
        Time taken, s.
    learnt : tuple of numpy.ndarray
        ``(k, 2)`` knowledge cells changed on the way (felt before the move,
        seen after a turn, refused or bumped into); the planner is told of
        them at the next decision.
    collisions : int
        Robot-caused collisions on the way (it moved into an object, or bumped).
    object_collisions : int
        Object-caused collisions (an object walked into the robot standing still).
    end : Status or None
        An end the body met (a latched emergency stop: ``STUCK``; the link
        lost: ``LINK_LOST``; a robot whose reported pose is off the map or
        contradicts its commands: ``POSE_CONFLICT``), else ``None``.
    """

    cell: Cell
    actions: tuple[str, ...] = ()
    elapsed_s: float = 0.0
    learnt: tuple[np.ndarray, ...] = ()
    collisions: int = 0
    object_collisions: int = 0
    end: Status | None = None


@dataclass(frozen=True, kw_only=True)
class BodyReport:
    """What a simulated body knows of a run that a robot cannot tell: the truth.

    Attributes
    ----------
    kind : str
        The body (``grid``, ``physics``).
    true_trajectory : list of [x_m, y_m, yaw_deg]
        Its true pose, sampled once per command settled.
    pose_error_max, pose_error_final : (m, deg)
        How far the robot's own estimate was from the truth, at worst and at the end.
    contacts : dict
        The body's contact counts (``robot``, ``object``).
    instance : object
        The body itself, for pictures of the run (not in the JSON).
    """

    kind: str
    true_trajectory: list[list[float]] = field(default_factory=list)
    pose_error_max: tuple[float, float] = (0.0, 0.0)
    pose_error_final: tuple[float, float] = (0.0, 0.0)
    contacts: dict[str, int] = field(default_factory=dict)
    instance: Any = field(default=None, repr=False, compare=False)


@dataclass(frozen=True, kw_only=True)
class Account:
    """A body's own account of a run, given once it has ended (:meth:`Body.account`).

    ``collisions`` and ``object_collisions`` are the body's counts when it
    knows better than the sum of its outcomes (a simulated body knows what it
    hit), else ``None``; ``min_clearance`` is the nearest the robot came to a
    true obstacle (cells, ``None`` when the body does not know the true map).
    A robot over the link adds ``link`` (its counters), ``robot`` (its last
    REPORT) and ``commands``; a body simulated in process adds ``body``.
    """

    collisions: int | None = None
    object_collisions: int | None = None
    min_clearance: float | None = None
    link: dict[str, Any] | None = None
    robot: dict[str, Any] | None = None
    commands: list[tuple[int, str, int, str]] | None = None
    body: BodyReport | None = None


@runtime_checkable
class Body(Protocol):
    """A robot body the navigation loop drives (see the module's text)."""

    @property
    def motion(self) -> MotionModel:
        """The body's motion model (its heading, its actions and their durations)."""
        ...

    @property
    def sensor(self) -> Sensor:
        """The sensor its readings are written through (the frames draw its beams)."""
        ...

    @property
    def truth(self) -> Grid | None:
        """The true map observers may show, or ``None`` (a real robot's world is unknown)."""
        ...

    def true_state(self) -> np.ndarray | None:
        """The true map's cells now (with any edits), or ``None``."""
        ...

    def objects(self) -> tuple[Cell, ...]:
        """The cells of the moving objects the body knows of (none for a real robot)."""
        ...

    def sense(self, knowledge: Knowledge, t: float) -> Sensed:
        """Read the sensors into ``knowledge``."""
        ...

    def execute(self, move: Cell, knowledge: Knowledge, t: float) -> Outcome:
        """Carry out one decided move to the neighbour cell ``move``."""
        ...

    def wait(self, t: float) -> Outcome:
        """Stand still for one wait."""
        ...

    def account(self) -> Account:
        """The body's own account of the run, once it has ended."""
        ...


@runtime_checkable
class EditableWorld(Protocol):
    """A body whose true world is simulated here, which the run may change between cycles
    (a live monitor's clicks)."""

    @property
    def world(self) -> DynamicWorld:
        """The true world: the static map and the moving objects."""
        ...

    def set_obstacle(self, cell: Cell, blocked: bool, here: Cell, goal: Cell) -> None:
        """Add (``blocked``) or remove a static obstacle of the true map."""
        ...


@runtime_checkable
class Prepares(Protocol):
    """A body with a step of its own before the robot's clock starts (opening a session)."""

    def begin(self) -> Status | None:
        """Called once the loop is set up, before the planner's clock starts for the robot;
        returns an end met on the way (the link lost: ``LINK_LOST``), else ``None``."""
        ...

    def finish(self) -> None:
        """Called once the run has ended by itself (not on an error)."""
        ...


@runtime_checkable
class Doubts(Protocol):
    """A body whose map is built from evidence that can be wrong (a ranger's spike).

    Before a run ends ``unreachable`` the loop asks it to doubt the walls it saw only
    weakly: a phantom wall across the one way on, or on the goal, would otherwise end
    the run without the robot looking again.
    """

    def doubt(self, knowledge: Knowledge, t: float) -> np.ndarray:
        """Write the weakly seen walls of ``knowledge`` back to UNKNOWN, each cell at most
        once a run, and return the ``(k, 2)`` cells (x, y) that changed (none: the run
        ends)."""
        ...


@runtime_checkable
class HasEvidence(Protocol):
    """A body that keeps the evidence its map is built from (the host's occupancy grid)."""

    def evidence(self) -> np.ndarray | None:
        """The log-odds of occupancy, ``(height, width)`` ``float32``, read-only (a view
        the body goes on writing), or ``None`` while it has none."""
        ...


#: A pose in cells: ``x``, ``y`` (cell (x, y) spans ``[x, x + 1) x [y, y + 1)``, its centre at
#: ``(x + 0.5, y + 0.5)``; y grows downwards, as the rows) and the heading, degrees
#: counter-clockwise from east.
Pose = tuple[float, float, float]


@runtime_checkable
class KnowsPose(Protocol):
    """A body that knows both the robot's true pose and the robot's own estimate of it, which
    may differ (a simulated body on wheels: the simulator's state beside the dead reckoning)."""

    def poses(self) -> tuple[Pose, Pose] | None:
        """The true pose and the estimate now, in cells (:data:`Pose`), or ``None`` while the
        body does not know both."""
        ...


#: The link's statistics now, for monitors (``dpp drive``).
LinkStats = Callable[[], dict[str, Any]]

__all__ = [
    "Account",
    "Body",
    "BodyReport",
    "Doubts",
    "EditableWorld",
    "HasEvidence",
    "IllegalMoveError",
    "KnowsPose",
    "LinkStats",
    "Outcome",
    "Pose",
    "Prepares",
    "Sensed",
    "check_move",
]
