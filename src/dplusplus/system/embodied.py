"""A robot body in process: ``dpp navigate --robot physics``.

The run is ``dpp drive`` against ``dpp robot-sim`` without the serial line:
the host (:class:`~dplusplus.system.host.Host`, the one decision loop)
talks to the robot's :class:`~dplusplus.robot.firmware.Firmware` through
:class:`LocalLine`, an in-memory byte pipe on a simulated clock
(:class:`~dplusplus.link.arq.FakeClock`).  The host speaks the same protocol
and cannot tell the difference; time moves only when the host waits for the
robot, and then straight to the firmware's next deadline, so a run goes as
fast as the body can be simulated (no sleeps).

The body comes from :func:`make_body`: ``grid`` (the whole-cell
:class:`~dplusplus.robot.grid_body.GridBody` of ``dpp robot-sim``) or
``physics`` (:class:`dplusplus.physics.PhysicsBody`, imported only then; the
optional extra ``[physics]``).  The simulator knows the body's true pose:
the result adds it, sampled once per command, beside the robot's own
estimate.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from ..errors import InputError
from ..extras import require
from ..link.arq import FakeClock
from ..link.messages import Heading
from ..navigation.body import BodyReport, KnowsPose
from ..navigation.frames import Observer
from ..navigation.loop import DEFAULT_CYCLE_S, DEFAULT_GIVE_WAY, DEFAULT_PATIENCE, progress_bar
from ..navigation.result import NavResult
from ..planners.base import Cell, Planner, Status
from ..robot.firmware import Chassis, Firmware
from ..robot.grid_body import GridBody
from ..world.grid import Grid
from ..world.motion import check_heading
from ..world.objects import MovingObject
from .host import Host

if TYPE_CHECKING:
    from ..physics import PhysicsBody
    from ..sensing.noise import RangerNoise

#: The bodies :func:`make_body` builds.
BODIES = ("grid", "physics")
#: The shortest step the simulated clock takes, s (a zero timeout must still let time pass).
MIN_STEP_S = 0.001


class LocalLine:
    """The host's byte stream to a firmware in the same process, on a simulated clock.

    What the host writes reaches the firmware at once; a read lets simulated
    time pass (the firmware polled at each of its deadlines, so a moving body
    is stepped as often as on the robot) until the firmware has something to
    say or ``timeout`` has passed.

    Parameters
    ----------
    firmware : Firmware
        The robot's side.
    clock : FakeClock
        The clock both sides read.
    """

    def __init__(self, firmware: Firmware, clock: FakeClock) -> None:
        self.firmware, self.clock = firmware, clock

    def write(self, data: bytes) -> None:
        """Hand ``data`` to the firmware at once, at the simulated clock's time."""
        self.firmware.receive(data, self.clock())

    def read(self, timeout: float) -> bytes:
        """Let simulated time pass until the firmware has bytes to send or ``timeout`` is over.

        The firmware is polled at each of its deadlines (at least ``MIN_STEP_S`` apart), so a
        moving body keeps moving while the host waits.

        Returns
        -------
        bytes
            What the firmware sent; empty when it sent nothing within ``timeout``.
        """
        fw, clock = self.firmware, self.clock
        end = clock() + max(timeout, MIN_STEP_S)
        while True:
            now = clock()
            fw.poll(now)
            out = fw.data_to_send()
            if out or now >= end:
                return out
            due = fw.next_deadline()
            step = end if due is None else min(end, max(due, now + MIN_STEP_S))
            clock.advance(step - now)


def require_body(kind: str) -> None:
    """Refuse, before anything is built, a body whose optional extra is not installed.

    Raises
    ------
    MissingExtraError
        ``physics`` without MuJoCo: one line naming the extra.
    """
    if kind == "physics":
        require("physics", "the physics body", "mujoco")


def _physics_body() -> type[PhysicsBody]:
    """The PhysicsBody class (:class:`~dplusplus.extras.MissingExtraError` without MuJoCo)."""
    require_body("physics")
    from ..physics import PhysicsBody

    return PhysicsBody


def _tolerance_cm(body: str) -> float:
    """The range tolerance the host records a body's readings with: the physics body's own
    (it stands a few mm off its cell's centre), none for the exact grid body."""
    if body != "physics":
        return 0.0
    from ..physics.body import READING_TOLERANCE_CM

    return READING_TOLERANCE_CM


def make_body(
    kind: str,
    grid: Grid,
    x: int,
    y: int,
    heading: Heading,
    *,
    cell_mm: int = 300,
    seed: int = 0,
    objects: list[MovingObject] | None = None,
    record: bool = False,
    ranger_noise: RangerNoise | None = None,
    objects_wait: bool = True,
) -> Chassis:
    """The robot body ``kind`` (one of :data:`BODIES`) at cell (x, y) on the true map ``grid``.

    ``record`` keeps the physics body's poses for an animation of the run;
    ``ranger_noise`` is its rangers' noise profile (:mod:`dplusplus.sensing.noise`), seeded
    by ``seed``; ``objects_wait`` False makes the physics body's moving objects kinematic
    (they shove the robot) instead of waiting for it.

    Raises
    ------
    InputError
        For an unknown kind, moving objects or ``record`` for the grid body (it
        has neither).
    MissingExtraError
        ``physics`` without MuJoCo installed (one line naming the extra).
    """
    if kind == "grid":
        if objects:
            raise InputError(
                "the grid body has no moving objects: use --robot physics, "
                "or --robot diffdrive for the grid simulation"
            )
        if record:
            raise InputError("the grid body has no scene to record: pictures need --robot physics")
        return GridBody(grid, x, y, heading, cell_mm=cell_mm, ranger_noise=ranger_noise, seed=seed)
    if kind == "physics":
        from ..sensing.noise import NONE

        # Lockstep: the body's clock is the host's, so objects move on while the robot
        # stands and plans, and the host's waits take simulated time.
        return _physics_body()(
            grid,
            x,
            y,
            heading,
            cell_mm=cell_mm,
            seed=seed,
            objects=objects,
            lockstep=True,
            record=record,
            ranger_noise=ranger_noise or NONE,
            objects_wait=objects_wait,
        )
    raise InputError(f"unknown robot body {kind!r}; known: {', '.join(BODIES)}")


@runtime_checkable
class OnCells(Protocol):
    """A whole-cell body (the grid body): its cell and heading are its true pose."""

    cell_mm: int
    x: int
    y: int
    heading: Heading


@runtime_checkable
class OnWheels(Protocol):
    """A body on wheels (the physics body): its true pose and its estimate's error."""

    def true_pose(self) -> tuple[float, float, float]:
        """``(x_m, y_m, yaw_deg)`` in the scene's coordinates."""
        ...

    def pose_error(self) -> tuple[float, float]:
        """How far the robot's own estimate is from the truth ``(m, deg)``."""
        ...


@runtime_checkable
class Collides(Protocol):
    """A body that counts the collisions it caused (the grid and physics bodies)."""

    collisions: int


@runtime_checkable
class Touches(Protocol):
    """A body that counts its contacts by what was touched (``robot``, ``object``)."""

    contacts: dict[str, int]


def contacts_of(body: Chassis) -> dict[str, int]:
    """A copy of the body's contact counts (empty for one that does not count them)."""
    return dict(body.contacts) if isinstance(body, Touches) else {}


def true_pose(body: Chassis) -> tuple[float, float, float]:
    """The body's true pose ``(x_m, y_m, yaw_deg)``: the body's own, else its cell's centre.

    World coordinates as the physics scene's (:mod:`dplusplus.physics.scene`):
    metres from the map's top-left corner, x along the columns and y up, so
    that a row's y is negative (cell (x, y)'s centre is ``((x + 0.5) c,
    -(y + 0.5) c)`` for cells of side c); yaw counter-clockwise from east,
    degrees, as the gyro.
    """
    if isinstance(body, OnWheels):
        x_m, y_m, yaw = body.true_pose()
        return float(x_m), float(y_m), float(yaw)
    if not isinstance(body, OnCells):
        raise TypeError(f"a {type(body).__name__} tells neither its true pose nor its cell")
    cell_m = body.cell_mm / 1000.0
    yaw = (90.0, 0.0, -90.0, 180.0)[Heading(body.heading)]
    return (body.x + 0.5) * cell_m, -(body.y + 0.5) * cell_m, yaw


def pose_error(body: Chassis) -> tuple[float, float]:
    """How far the robot's estimate is from the truth ``(m, deg)`` (0 for a grid body)."""
    if not isinstance(body, OnWheels):
        return 0.0, 0.0
    m, deg = body.pose_error()
    return float(m), float(deg)


#: What :func:`run_embodied` returns: the one result type, with its link and body parts.
EmbodiedResult = NavResult


def run_embodied(
    grid: Grid,
    start: Cell,
    goal: Cell,
    planner: Planner,
    *,
    body: str = "grid",
    heading: str = "E",
    clearance: float = 0.0,
    max_steps: int | None = None,
    objects: list[MovingObject] | None = None,
    seed: int = 0,
    patience: int = DEFAULT_PATIENCE,
    give_way: int = DEFAULT_GIVE_WAY,
    wait_s: float = DEFAULT_CYCLE_S,
    knowledge: Grid | None = None,
    cell_mm: int = 300,
    make: Callable[..., Chassis] = make_body,
    observers: Sequence[Observer] = (),
    record: bool = False,
    progress: bool | None = None,
    ranger_noise: RangerNoise | None = None,
    on_conflict: Callable[[str], None] | None = None,
    objects_wait: bool = True,
) -> NavResult:
    """Drive ``planner`` from ``start`` to ``goal`` with a simulated robot body on ``grid``.

    Parameters
    ----------
    grid : Grid
        The true map; the host knows its size only.
    body : str
        ``grid`` or ``physics`` (see :func:`make_body`).
    heading : str
        The robot's heading at the start (``N``, ``E``, ``S``, ``W``).
    objects : list of MovingObject, optional
        Moving objects (the physics body moves them in its scene).
    knowledge : Grid, optional
        The robot's starting knowledge (what an earlier run learnt).
    observers : sequence of callables, optional
        Called with each cycle's :class:`~dplusplus.navigation.frames.Frame`
        (a recording, a live monitor), as for ``dpp navigate``.
    record : bool
        Keep the physics body's poses for an animation
        (:func:`dplusplus.physics.render.save_run_animation` of the result's ``body.instance``).
    progress : bool, optional
        Show the number of steps on stderr as ``dpp navigate`` does
        (:func:`~dplusplus.simulation.navigate.progress_bar`); default: only
        when stderr is a terminal.
    ranger_noise : RangerNoise, optional
        The body's rangers' noise profile (:mod:`dplusplus.sensing.noise`; default none).
    on_conflict : callable, optional
        Called with the one-line reason of a run that ended ``pose_conflict``
        (:attr:`~dplusplus.system.host.Host.conflict`), as for :func:`~dplusplus.system.host.drive`.
    objects_wait : bool
        Whether the physics body's moving objects wait for the robot (default) or shove it
        (:class:`~dplusplus.physics.body.BodyConfig`'s ``objects_wait``).

    The other parameters are ``dpp navigate``'s.

    Raises
    ------
    InputError
        For bad input, as ``dpp navigate`` and ``dpp drive``.
    """
    check_heading(heading)
    grid.check_cell(start, "start")
    grid.check_cell(goal, "goal")
    # record and ranger_noise only when asked: a caller's own ``make`` need not know of them
    robot = make(
        body,
        grid,
        start[0],
        start[1],
        Heading[heading],
        cell_mm=cell_mm,
        seed=seed,
        objects=objects,
        **({"record": True} if record else {}),
        **({"ranger_noise": ranger_noise} if ranger_noise is not None and not ranger_noise.is_none else {}),
        **({} if objects_wait else {"objects_wait": False}),
    )
    clock = FakeClock()
    # The watchdog is the robot's: a host in process is never silent that long.
    firmware = Firmware(robot, start[0], start[1], Heading[heading])
    samples: list[list[float]] = []
    worst = [0.0, 0.0]

    def observe() -> None:
        x_m, y_m, yaw = true_pose(robot)
        samples.append([round(x_m, 6), round(y_m, 6), round(yaw, 4)])
        m, deg = pose_error(robot)
        worst[0], worst[1] = max(worst[0], m), max(worst[1], deg)

    def body_collisions() -> tuple[int | None, int | None]:
        # The simulator knows what the robot hit (the host only what it was told: bumps).
        objects = contacts_of(robot).get("object")
        return robot.collisions if isinstance(robot, Collides) else None, objects

    def body_report() -> BodyReport:
        return BodyReport(
            kind=body,
            true_trajectory=samples,
            pose_error_max=(worst[0], worst[1]),
            pose_error_final=pose_error(robot),
            contacts=contacts_of(robot),
            instance=robot,
        )

    with progress_bar(progress) as bar:

        def count(sim: Any, frame: Any) -> None:
            if frame.index > 0:
                bar.update()

        host = Host(
            LocalLine(firmware, clock),
            (grid.width, grid.height),
            start,
            goal,
            heading,
            planner,
            clearance=clearance,
            max_steps=max_steps,
            clock=clock,
            knowledge=knowledge,
            expect_objects=bool(objects),
            patience=patience,
            give_way=give_way,
            wait_s=wait_s,
            observe=observe,
            observers=[*observers, count] if bar is not None else observers,
            truth=grid,
            range_tolerance_cm=_tolerance_cm(body),
            body_collisions=body_collisions,
            body_report=body_report,
            poses=robot.poses if isinstance(robot, KnowsPose) else None,
        )
        result = host.run()
    if result.status == Status.POSE_CONFLICT and host.conflict is not None and on_conflict is not None:
        on_conflict(host.conflict)
    return result


__all__ = [
    "BODIES",
    "EmbodiedResult",
    "LocalLine",
    "make_body",
    "pose_error",
    "require_body",
    "run_embodied",
    "true_pose",
]
