"""``PhysicsBody``: the paper's robot in MuJoCo, behind the firmware's :class:`Body` interface.

:class:`~dplusplus.robot.firmware.Firmware` drives it exactly as it drives
the grid body.  What differs is underneath: the motion layer of the
robot's firmware runs here, at 100 Hz, on what the robot itself can sense.

Structure
---------
As in MuJoCo, the model and the data are apart from what drives them:

* the *plant*: this module's :class:`PhysicsBody`, which holds the scene's
  ``MjModel`` and ``MjData``, steps them, reads the sensors (encoders, gyro,
  rangers' rays, contacts) and moves the objects;
* the *estimator* and the *controller*, plain Python that needs no MuJoCo
  (:mod:`dplusplus.robot.control`): :class:`~dplusplus.robot.control.DeadReckoning`
  keeps the robot's own pose from its encoders and gyro, and
  :class:`~dplusplus.robot.control.MotionController` turns the motion under way
  (a typed plan) and that estimate into a torque per wheel;
* the *recording* (:class:`~dplusplus.physics.recording.Recording`,
  :attr:`PhysicsBody.recording`), the run's states that
  :mod:`dplusplus.physics.render` animates;
* the settings, one :class:`BodyConfig`.

The motion layer
----------------
* Wheel speeds come from the encoders (ticks per control period); the yaw
  from integrating the gyro's rate.  From these two the robot keeps a dead
  reckoned pose, its *estimate*; the simulator's true pose is separate
  (:meth:`PhysicsBody.true_pose`, :meth:`PhysicsBody.pose_error`).
* While it drives forward, the short-range rangers that see a wall at a
  cell edge (beside it, or ahead past the target cell) pull the estimate
  towards what they measure (walls are whole cells, so their faces lie on
  cell edges): in corridors the estimate stays with the truth, in the open
  it drifts.
* Before and after every motion, and every :data:`IDLE_CHECK_S` standing
  still, the six rangers are matched against the walls the robot has seen
  (:class:`~dplusplus.robot.localise.WallMemory`, :attr:`PhysicsBody.memory`)
  once an object has pushed the robot (its contact sensors felt a touch while
  the object came on); unpushed, it trusts its wheels and gyro and only learns.  After a shove
  the estimate moves where the readings put it, the firmware
  takes its cell (:meth:`PhysicsBody.relocalised`), and the next FORWARD
  steers back onto the cell's centre line.
* FORWARD drives to the centre of the next cell *of the estimate* along a
  trapezoidal profile that takes ``forward_s`` when the acceleration limit
  allows (longer otherwise), with heading hold on the gyro (and a small
  pull back onto the cell's centre line); LEFT and RIGHT turn 90 degrees on
  the gyro, on a profile of ``turn_s``.  Each wheel follows its speed
  through a PD loop whose output, a torque, is clipped to the motors'
  ``torque``.  A motion ends when the robot has settled on its target, or
  at a time-out (:attr:`PhysicsBody.outcome` then says ``timeout``).
* During FORWARD the short-range front ranger is read every control period
  through the IR model; when what it sees is nearer than the robot's front
  plus a margin plus its braking distance, the robot brakes and the motion
  ends early with :attr:`PhysicsBody.outcome` ``bumped`` (counted in
  :attr:`PhysicsBody.bumps`).  The firmware's own check before a FORWARD
  then reports the obstacle.

Physics steps of ``timestep`` (at most 5 ms) run in MuJoCo, several per
control period in one ``mj_step`` call.

Time
----
The body keeps its own clock, :attr:`PhysicsBody.sim_time`.  By default
``done(now)`` simulates the motion under way to its end and returns True,
whatever ``now`` is: a run goes as fast as the machine simulates, and time
only passes while the robot moves.  With ``lockstep=True`` the body's clock
follows the caller's instead: the first ``start`` fixes the offset, every
``start``, ``done`` and ``halt`` simulates up to ``now`` (the robot standing
still between motions, the objects moving on), and ``done`` is True once
the motion has finished in simulated time.

Contacts
--------
MuJoCo's contact sensors (the robot's subtree against the world body, which
holds the walls, and against each object) are read every control period;
contacts are counted once per touch: a contact that lasts, or that breaks and comes back within
:data:`CONTACT_GAP_S` (a push makes the bodies bounce), is one.  A touch of an object is
robot-caused when the robot closes on it at least as fast as it closes on the robot, else
object-caused (as ``navigate`` counts them).  A touch of a wall is robot-caused unless it begins
while an object pushes the robot (within :data:`CONTACT_GAP_S` of a touch in which the object
closed on it faster): a robot shoved into a wall did not drive there.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..link.messages import Heading, Op, SensorSpec
from ..robot.control import (
    CONTROL_DT,
    RECENTRE_STEER,
    STILL_MS,
    STILL_RADS,
    DeadReckoning,
    ForwardPlan,
    Geometry,
    MotionController,
    Outcome,
    TurnPlan,
    wrap,
)
from ..robot.firmware import STEP, encode_ranges, sensor_specs, short_front
from ..robot.localise import Beam, WallMemory
from ..sensing.ir import PAPER_BEAMS, IRBeam, IRSensor
from ..sensing.noise import NONE, RangerNoise
from ..world.grid import Grid
from ..world.motion import HEADING_DEG, check_duration
from ..world.objects import DynamicWorld, MovingObject
from . import robot as rb
from ._mujoco import load_mujoco
from .recording import RECORD_FPS, Recording
from .scene import GROUP_WORLD, OBJECT_GAP_M, cell_centre, scene_xml, world_to_cell

if TYPE_CHECKING:
    from ..navigation.body import Pose

mujoco = load_mujoco()

#: The longest physics step accepted, s.
MAX_TIMESTEP = 0.005
#: Longest stretch of standing still simulated in lockstep mode, s.
MAX_IDLE_S = 5.0
#: Feed-forward torque per wheel for the profiles' accelerations: half the robot's mass and,
#: for a turn, its yaw inertia over the track, times the wheel radius (N m per m/s^2, per rad/s^2).
FF_LIN = (rb.BODY_KG + 2 * rb.WHEEL_KG) / 2 * rb.WHEEL_R_M
FF_ANG = rb.YAW_INERTIA / (2 * rb.HALF_TRACK_M) * rb.WHEEL_R_M
#: What the controller knows of this robot.
GEOMETRY = Geometry(rb.WHEEL_R_M, rb.HALF_TRACK_M, rb.FRONT_M, FF_LIN, FF_ANG)
#: Contacts with the same wall or object closer together than this are one touch, s.
CONTACT_GAP_S = 0.2
#: How near the robot's chassis a waiting object comes, and the margin round the chassis of the
#: cells objects do not step into, m (its wheels and nose reach about 5 mm past the chassis,
#: and a turn sweeps them round).
WAIT_MARGIN_M = 0.04
#: How often a robot standing still checks its estimate against the walls it has seen, s
#: (a shove comes while it waits as often as while it drives).
IDLE_CHECK_S = 0.1
#: How far ahead (s, at the robot's present velocity) waiting objects keep out of its way.
WAIT_AHEAD_S = 0.3

#: Outcome of the last motion (:class:`~dplusplus.robot.control.Outcome`, equal to its string).
OK, BUMPED, TIMEOUT, HALTED = Outcome.OK, Outcome.BUMPED, Outcome.TIMEOUT, Outcome.HALTED

_YAW = {h: math.radians(HEADING_DEG[h.name]) for h in Heading}
# Where the contact sensors' counts start in the sensor data (after gyro and encoders).
_TOUCH = 5

#: How far (cm) this body's readings of a wall on a cell edge may be from that edge through
#: its pose error: the hit region a host needs (the occupancy grid's ``HIT_CM`` is as wide;
#: docs/physical-robot.md measures 1 cm too little on a long drive).
READING_TOLERANCE_CM = 5.0


def _positive(label: str, v: float) -> float:
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{label} must be a positive number, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class BodyConfig:
    """The settings of a :class:`PhysicsBody` (checked when made).

    Attributes
    ----------
    cell_mm : int
        The side of a cell (at least 250: the robot is 22 cm wide).
    seed : int
        Seeds the rangers' noise and dropout and the objects' random walks.
    turn_s, forward_s : float
        Planned durations of a quarter turn and of one cell forward, s
        (the acceleration limits may make them longer).
    torque : float
        Motor torque limit, N m per wheel.
    friction : float
        Sliding friction of floor and wheels.
    record : bool
        Keep the run's states (at 20 per second) in :attr:`PhysicsBody.recording`.
    ticks_per_turn : int
        Encoder ticks per wheel revolution.
    noise_cm, dropout : float
        The IR model's Gaussian noise and dropout (see :class:`~dplusplus.sensing.ir.IRSensor`).
    ranger_noise : RangerNoise
        The rangers' noise profile (:mod:`dplusplus.sensing.noise`; default none), for the
        six the host reads and the motion layer's own reads alike.
    timestep : float
        Physics step, s (at most and by default 5 ms; the control period, 10 ms, must be a
        whole number of them).
    lockstep : bool
        Follow the caller's clock (see "Time" in the module docstring).
    objects_wait : bool
        Moving objects wait for the robot as they wait for each other (default): no step into a
        cell the robot's chassis is in, and a glide that would touch the robot stops short of
        it and resumes when the way is clear.  False: the objects are kinematic and yield to
        nothing; one in the robot's way shoves it (``--dyn-push shove``).
    """

    cell_mm: int = 300
    seed: int = 0
    turn_s: float = 0.5
    forward_s: float = 0.6
    torque: float = 0.15
    friction: float = 1.0
    record: bool = False
    ticks_per_turn: int = 2000
    noise_cm: float = 0.0
    dropout: float = 0.0
    ranger_noise: RangerNoise = NONE
    timestep: float = 0.005
    lockstep: bool = False
    objects_wait: bool = True

    def __post_init__(self) -> None:
        cell_mm = self.cell_mm
        if int(cell_mm) < 250:
            raise InputError(f"cell_mm must be at least 250 (the robot is 22 cm wide), got {cell_mm!r}")
        check_duration("--turn-s", self.turn_s)
        check_duration("--forward-s", self.forward_s)
        _positive("torque", self.torque)
        _positive("friction", self.friction)
        ticks = self.ticks_per_turn
        if int(ticks) != ticks or ticks < 1:
            raise InputError(f"ticks_per_turn must be a positive whole number, got {ticks!r}")
        if not (0 < self.timestep <= MAX_TIMESTEP):
            raise InputError(f"timestep must be within (0, {MAX_TIMESTEP}] s, got {self.timestep!r}")
        if abs(self.substeps * self.timestep - CONTROL_DT) > 1e-9:
            raise InputError(f"timestep {self.timestep!r} does not divide the {CONTROL_DT} s control period")

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(CONTROL_DT / self.timestep)


class PhysicsBody:
    """The paper's robot in a MuJoCo scene of ``grid``.

    Parameters
    ----------
    grid : Grid
        The true map (UNKNOWN cells are walls).
    x, y : int
        The start cell (free); the robot starts on its centre.
    heading : Heading
        The way it faces.
    config : BodyConfig, optional
        The settings (the defaults when not given).
    objects : list of MovingObject, optional
        Moving objects (copied: the caller's stay as they are); they move on
        the body's clock as :class:`~dplusplus.world.objects.DynamicWorld`
        plays them, gliding from cell to cell.
    **options
        Any of :class:`BodyConfig`'s fields, over ``config``'s (``seed=3``,
        ``lockstep=True``, ...).
    """

    def __init__(
        self,
        grid: Grid,
        x: int,
        y: int,
        heading: Heading,
        config: BodyConfig | None = None,
        *,
        objects: list[MovingObject] | None = None,
        **options: Any,
    ) -> None:
        grid.check_cell((x, y), "start")
        cfg = self.config = dataclasses.replace(config or BodyConfig(), **options)
        self.grid = grid
        self.cell_mm, self.cell_m = int(cfg.cell_mm), int(cfg.cell_mm) / 1000.0
        self.turn_s, self.forward_s = float(cfg.turn_s), float(cfg.forward_s)
        self.torque, self.friction = float(cfg.torque), float(cfg.friction)
        self.ticks_per_turn, self.seed = int(cfg.ticks_per_turn), int(cfg.seed)
        self.timestep, self._nsub = float(cfg.timestep), cfg.substeps
        self.lockstep, self.record = bool(cfg.lockstep), bool(cfg.record)
        self.objects_wait = bool(cfg.objects_wait)

        self._make_rangers(cfg.noise_cm, cfg.dropout, cfg.ranger_noise)
        self.world = DynamicWorld(grid, copy.deepcopy(list(objects or [])), seed=self.seed)
        px, py = cell_centre(x, y, self.cell_m)
        self._yaw0 = _YAW[Heading(heading)]
        self._make_scene(px, py)

        #: The robot's own view: encoders, gyro yaw and the dead-reckoned pose.
        self.estimate = DeadReckoning(
            px, py, self._yaw0, rad_per_tick=2 * math.pi / self.ticks_per_turn, wheel_r_m=rb.WHEEL_R_M
        )
        #: The motion layer: plans and the wheels' torques.
        self.controller = MotionController(
            GEOMETRY, torque=self.torque, sides=self._sides, half_cell=self.cell_m / 2
        )
        #: The walls the robot has seen, in its estimate's frame: what re-localises it after a shove.
        self.memory = WallMemory(
            [Beam(math.radians(b.angle_deg), b.min_cm / 100.0, b.max_cm / 100.0) for b in PAPER_BEAMS],
            self.cell_m,
        )
        self._fixed_cell = False  # the estimate moved to another cell since the firmware last asked
        self._recentre = False  # the estimate was moved: the next FORWARD steers back harder
        self._next_check = 0.0
        self._true_travel = 0.0  # metres it drove
        self._slip_max = 0.0  # largest wheel slip of a control period, m/s
        self._true_prev = (px, py)

        self.sim_time = 0.0
        self.collisions = 0  # robot-caused (as GridBody's)
        self.contacts: dict[str, int] = {"robot": 0, "object": 0}
        self.touch_s = 0.0  # simulated time in contact with a wall or an object
        self._touching: dict[int, float] = {}  # 0 walls, 1 + i object i -> last touched
        self._pushed_at = -math.inf  # when an object last touched the robot closing on it
        #: an object pushed the robot (its contact sensors felt a touch while the object came on)
        #: and it has not yet found itself again: only then may its rangers move its estimate
        self._pushed = False
        self.bumps = 0
        self.outcome = OK
        self.motions = 0
        self.max_error = (0.0, 0.0)
        self._t0 = 0.0
        self._offset: float | None = None  # lockstep: caller's time minus sim_time
        #: The run's states, kept while :attr:`record` is True (it may be set on later).
        self.recording = Recording(self.model, grid, self.cell_m)
        self._next_frame = 0.0
        if self.record:
            self._snapshot()

    def _make_rangers(self, noise_cm: float, dropout: float, ranger_noise: RangerNoise) -> None:
        """The six rangers the host reads, and the short ones the motion layer reads itself."""

        def rangers(beams: Sequence[IRBeam], stream: int) -> IRSensor:
            # Each reader has its own random draws (``stream``), so one reader's reads never
            # shift another's readings.
            return IRSensor(
                beams,
                cell_cm=self.cell_mm / 10.0,
                noise_cm=noise_cm,
                dropout=dropout,
                seed=np.random.default_rng([self.seed, stream]),
                ranger_noise=ranger_noise,
            )

        self.ir = rangers(PAPER_BEAMS, 0)
        self.sensors: tuple[SensorSpec, ...] = sensor_specs(PAPER_BEAMS)
        front = short_front(self.sensors)
        if front is None:
            raise InputError("the physics body needs a short-range ranger looking ahead")
        self._front = front
        # The motion layer's own reads of the short-range rangers (ahead, left, right), and the
        # re-localisation's reads of all six.
        near = [front] + [self._short_side(a) for a in (90, -90)]
        self._near = [k for k in near if k is not None]
        self._sides = [(1.0 if PAPER_BEAMS[k].angle_deg > 0 else -1.0) for k in self._near[1:]]
        self._loc_ir = rangers(PAPER_BEAMS, 2)
        self._near_ir = rangers([PAPER_BEAMS[k] for k in self._near], 1)

    def _make_scene(self, px: float, py: float) -> None:
        """The plant: the MuJoCo model and data of the map, the robot at (px, py) and the objects."""
        obs = self.world.objects
        self.xml = scene_xml(
            self.grid,
            rb.robot_xml(px, py, self._yaw0, PAPER_BEAMS, friction=self.friction),
            rb.actuators_xml(self.torque),
            rb.sensors_xml(),
            cell_m=self.cell_m,
            friction=self.friction,
            timestep=self.timestep,
            objects=[o.position for o in obs],
            object_sizes=[o.size for o in obs],
        )
        self.model = m = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self._robot_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot")
        self._sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"ir_{b.name}") for b in PAPER_BEAMS]
        self._rays = np.array([b.max_cm / 100.0 for b in PAPER_BEAMS])
        self._groups = np.zeros(6, dtype=np.uint8)
        self._groups[GROUP_WORLD] = 1
        self._geomid = np.zeros(1, dtype=np.int32)
        if m.nsensordata != _TOUCH + 1 + len(obs):
            raise RuntimeError("the scene's sensors are not gyro, encoders and contact counts")
        self._mocap = [
            int(m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"object{i}")])
            for i in range(len(obs))
        ]
        self._obj_speed = np.array([o.speed * self.cell_m for o in obs])
        self._obj_vel = np.zeros((len(obs), 2))
        self._obj_held = [False] * len(obs)  # object i is not yet at its cell
        self._obj_cell = [o.position for o in obs]  # its cell (top-left) as last seen here
        self._obj_from = [o.position for o in obs]  # and the cell it came from

    # -- the Chassis interface (what the firmware drives) -------------------------------------------------------
    @property
    def x(self) -> int:
        """The cell the robot's centre is in (true)."""
        return world_to_cell(float(self.data.qpos[0]), float(self.data.qpos[1]), self.cell_m)[0]

    @property
    def y(self) -> int:
        """The row of the cell the robot's centre is in (true)."""
        return world_to_cell(float(self.data.qpos[0]), float(self.data.qpos[1]), self.cell_m)[1]

    @property
    def heading(self) -> Heading:
        """The heading nearest the robot's true yaw."""
        return self._nearest_heading(self._true_yaw())

    @property
    def heading_deg(self) -> float:
        """The true heading's angle in degrees (the heading nearest the true yaw)."""
        return HEADING_DEG[self.heading.name]

    def start(self, op: Op, now: float) -> None:
        """Begin ``op``: a forward plan to the next cell's centre, or a quarter turn, from the estimated pose.

        Raises
        ------
        ValueError
            ``op`` is not FORWARD, LEFT or RIGHT.
        """
        self._catch_up(now)
        op = Op(op)
        if op not in (Op.FORWARD, Op.LEFT, Op.RIGHT):
            raise ValueError(f"a body carries out FORWARD, LEFT or RIGHT, not {op.name}")
        self._t0, self.outcome = self.sim_time, OK
        self.motions += 1
        self._localise()
        est = self.estimate
        nominal = self._nearest_heading(est.yaw)
        if op == Op.FORWARD:
            cx, cy = world_to_cell(est.x, est.y, self.cell_m)
            dx, dy = STEP[nominal]
            tx, ty = cell_centre(cx + dx, cy + dy, self.cell_m)
            steer = {"steer": RECENTRE_STEER} if self._recentre else {}
            self._recentre = False
            self.controller.start(
                ForwardPlan.to(est.x, est.y, tx, ty, _YAW[nominal], self.forward_s, **steer)
            )
        else:
            turn = 1 if op == Op.LEFT else -1  # counter-clockwise positive
            self.controller.start(TurnPlan.quarter(est.yaw, _YAW[nominal], turn, est.x, est.y, self.turn_s))

    @property
    def moving(self) -> bool:
        """Whether a motion is under way."""
        return self.controller.plan is not None

    def done(self, now: float) -> bool:
        """Whether the motion has finished: in lockstep the simulation is caught up with ``now``, else the
        motion is simulated to its end."""
        if self.lockstep:
            self._catch_up(now)
        else:
            while self.moving:
                self._tick()
        return not self.moving

    def halt(self, now: float) -> None:
        """Stop the motion under way (outcome HALTED), then brake until the wheels stand still."""
        if self.moving:
            self.controller.stop()
            self.outcome = HALTED
            self._finish_motion()
        if self.lockstep:
            self._catch_up(now)
        else:  # brake to a stop
            for _ in range(int(0.5 / CONTROL_DT)):
                self._tick()
                speed = self.estimate.speed
                if abs(speed[0]) + abs(speed[1]) < STILL_MS / rb.WHEEL_R_M:
                    break

    def ranges_mm(self) -> tuple[int, ...]:
        """The rangers' readings now, mm: the true distances through the ranger model (its noise included)."""
        return encode_ranges(self.ir.read(self._true_ranges_cm(range(len(self._sites)))))

    @property
    def ticks_per_cell(self) -> int:
        """Encoder ticks per wheel for one cell driven forward (the firmware's yardstick)."""
        return round(self.cell_m / rb.WHEEL_R_M * self.ticks_per_turn / (2 * math.pi))

    def encoders(self) -> tuple[int, int]:
        """Left and right wheel encoder ticks since the start."""
        ticks = self.estimate.ticks
        return ticks[0], ticks[1]

    def yaw_cdeg(self) -> int:
        """Gyro yaw since the start, hundredths of a degree, counter-clockwise positive."""
        return round(math.degrees(self.estimate.yaw - self._yaw0) * 100)

    # -- what the simulator knows ---------------------------------------------------
    def true_pose(self) -> tuple[float, float, float]:
        """The robot's true pose: world x, y (m; see :mod:`dplusplus.physics.scene`), yaw (deg)."""
        return float(self.data.qpos[0]), float(self.data.qpos[1]), math.degrees(self._true_yaw())

    def estimated_pose(self) -> tuple[float, float, float]:
        """The robot's dead-reckoned pose (encoders and gyro), same units as :meth:`true_pose`."""
        est = self.estimate
        return est.x, est.y, math.degrees(wrap(est.yaw))

    def estimated_cell(self) -> tuple[int, int]:
        """The cell of the dead-reckoned pose."""
        return world_to_cell(self.estimate.x, self.estimate.y, self.cell_m)

    def poses(self) -> tuple[Pose, Pose]:
        """The true pose and the estimate in cells (:class:`~dplusplus.navigation.body.KnowsPose`):
        x and y over the cell side (the world's y is up, the rows' down), yaw as degrees."""
        c = self.cell_m
        (tx, ty, tyaw), (ex, ey, eyaw) = self.true_pose(), self.estimated_pose()
        return (tx / c, -ty / c, tyaw), (ex / c, -ey / c, eyaw)

    def pose_error(self) -> tuple[float, float]:
        """How far the estimate is from the truth: (metres, degrees)."""
        tx, ty, tyaw = self.true_pose()
        est = self.estimate
        return (math.hypot(tx - est.x, ty - est.y), abs(math.degrees(wrap(math.radians(tyaw) - est.yaw))))

    def cell_offset(self) -> tuple[float, float]:
        """How far the true pose is from its cell's centre and nominal heading: (m, deg)."""
        tx, ty, tyaw = self.true_pose()
        cx, cy = cell_centre(self.x, self.y, self.cell_m)
        return (
            math.hypot(tx - cx, ty - cy),
            abs(math.degrees(wrap(math.radians(tyaw) - _YAW[self.heading]))),
        )

    @property
    def slip(self) -> dict[str, float]:
        """Encoder travel against true travel (m), and the worst wheel slip speed (m/s)."""
        enc = self.estimate.travel
        return {
            "encoder_m": enc,
            "true_m": self._true_travel,
            "excess_m": enc - self._true_travel,
            "max_mps": self._slip_max,
        }

    def report(self) -> dict[str, Any]:
        """The physics side of a run, for JSON summaries."""
        tx, ty, tyaw = self.true_pose()
        ex, ey, eyaw = self.estimated_pose()
        err = self.pose_error()
        return {
            "sim_time_s": round(self.sim_time, 4),
            "true_pose": {"x_m": round(tx, 4), "y_m": round(ty, 4), "yaw_deg": round(tyaw, 2)},
            "estimated_pose": {"x_m": round(ex, 4), "y_m": round(ey, 4), "yaw_deg": round(eyaw, 2)},
            "pose_error": {"m": round(err[0], 4), "deg": round(err[1], 2)},
            "pose_error_max": {"m": round(self.max_error[0], 4), "deg": round(self.max_error[1], 2)},
            "contacts": dict(self.contacts),
            "touch_s": round(self.touch_s, 3),
            "bumps": self.bumps,
            "slip": {k: round(v, 4) for k, v in self.slip.items()},
            "motions": self.motions,
            "mujoco": mujoco.__version__,
        }

    # -- pictures ---------------------------------------------------------------------
    def frames(self, view: str = "angle", width: int = 480, height: int = 360) -> list[np.ndarray]:
        """The recorded run as RGB images (``record=True``), 20 per simulated second: a thin alias
        of :func:`dplusplus.physics.render.render_recording` of :attr:`recording`."""
        if not self.record:
            raise InputError("frames need a body made with record=True")
        from .render import render_recording

        return render_recording(self.recording, view=view, width=width, height=height)

    def save_animation(self, path: str, view: str = "angle", width: int = 480, height: int = 360) -> str:
        """Write the recorded run, every frame, as a GIF (or MP4 with imageio-ffmpeg); returns the
        path.  A thin alias of :func:`dplusplus.physics.render.save_run_animation`."""
        if not self.record:
            raise InputError("frames need a body made with record=True")
        from .render import save_run_animation

        return save_run_animation(
            self.recording, path, view=view, width=width, height=height, fps=RECORD_FPS, speedup=1.0
        )

    # -- the motion layer ---------------------------------------------------------------
    def _in_robot(self, b: int) -> bool:
        m = self.model
        while b > 0:
            if b == self._robot_id:
                return True
            b = int(m.body_parentid[b])
        return False

    def _short_side(self, angle: int) -> int | None:
        """The shortest-range ranger looking ``angle`` degrees to the side, if any."""
        side = [(s.max_mm, k) for k, s in enumerate(self.sensors) if s.angle_deg == angle]
        return min(side)[1] if side else None

    def _true_yaw(self) -> float:
        w, x, y, z = self.data.qpos[3:7]
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    @staticmethod
    def _nearest_heading(yaw: float) -> Heading:
        return min(Heading, key=lambda h: abs(wrap(yaw - _YAW[h])))

    def _sim_of(self, now: float) -> float:
        if self._offset is None:
            self._offset = now - self.sim_time
        return now - self._offset

    def _catch_up(self, now: float) -> None:
        """Lockstep: stand still (objects moving) up to ``now``, at most :data:`MAX_IDLE_S`."""
        if not self.lockstep:
            return
        target = self._sim_of(now)
        if target - self.sim_time > MAX_IDLE_S:
            self._offset = now - (self.sim_time + MAX_IDLE_S)
            target = self.sim_time + MAX_IDLE_S
        self._run_until(target)

    def _run_until(self, t: float) -> None:
        while self.sim_time + CONTROL_DT / 2 <= t:
            self._tick()

    def _true_ranges_cm(self, which: Sequence[int]) -> list[float]:
        """True distances (cm) along the given rangers' rays to walls and objects (inf: none within reach)."""
        d, m = self.data, self.model
        out = []
        for k in which:
            s = self._sites[k]
            r = mujoco.mj_ray(
                m, d, d.site_xpos[s], d.site_xmat[s].reshape(3, 3)[:, 2], self._groups, 1, -1, self._geomid
            )
            out.append(r * 100.0 if 0 <= r <= self._rays[k] else math.inf)
        return out

    def _tick(self) -> None:
        """One control period: sense, estimate, control, then the physics steps."""
        d = self.data
        dt = CONTROL_DT
        # -- sense: encoders and gyro (the values the robot's own hardware gives)
        sensed = d.sensordata.tolist()  # gyro x, y, z, left and right wheel angles
        est = self.estimate
        est.update([math.floor(sensed[3 + i] / est.rad_per_tick) for i in range(2)], sensed[2])
        # -- control: the wheels' torques for the motion under way
        ctl = self.controller
        if ctl.plan is None and self.sim_time >= self._next_check:
            self._next_check = self.sim_time + IDLE_CHECK_S
            self._localise()
        near = self._near_readings() if ctl.reads_rangers else []
        step = ctl.step(self.sim_time - self._t0, est, near)
        if step.bumped:
            self.outcome = BUMPED
            self.bumps += 1
        if step.ended is not None:
            self._end_motion(step.ended)
        d.ctrl[0], d.ctrl[1] = step.torques
        # -- the world moves: objects glide towards their cells
        if self._mocap:
            self._move_objects(dt)
        mujoco.mj_step(self.model, d, nstep=self._nsub)
        self.sim_time += dt
        self._after_step(dt)

    def _near_readings(self) -> list[float]:
        """The short-range rangers' readings (cm) through the IR model: ahead, then the sides."""
        true_cm = self._true_ranges_cm(self._near)
        if all(math.isinf(d) for d in true_cm):
            return true_cm  # nothing within their reach: nothing to read
        return self._near_ir.read(true_cm)

    def relocalised(self) -> tuple[int, int] | None:
        """The cell of the estimate when re-localisation moved it to another cell since the last
        call (None otherwise): the firmware's whole-cell estimate follows it."""
        if not self._fixed_cell:
            return None
        self._fixed_cell = False
        cx, cy = self.estimated_cell()
        # a cell off the map is no cell to report (the host knows the map's size)
        if not (0 <= cx < self.grid.width and 0 <= cy < self.grid.height):
            return None
        return cx, cy

    def _localise(self) -> None:
        """Check the estimate against the walls the robot has seen (:class:`WallMemory`); learn
        from the six rangers when it holds, move it when the readings say it is elsewhere."""
        est = self.estimate
        readings = [r / 100.0 for r in self._loc_ir.read(self._true_ranges_cm(range(len(self._sites))))]
        if not self._pushed:
            # nothing pushed the robot: its wheels and gyro are good to millimetres (where it
            # drove into something itself, its wall corrections see to it), and readings that
            # disagree with the memory are of things that moved, which learning clears
            self.memory.trusted = True
            self.memory.learn(est.x, est.y, est.yaw, readings)
            return
        if self.sim_time - self._pushed_at <= CONTACT_GAP_S:
            return  # still being pushed: what pushes it is in view, and it may move on
        before = self.estimated_cell()
        fix = self.memory.relocalise(est.x, est.y, est.yaw, readings)
        if fix is not None:
            est.x, est.y = fix
            self._recentre = True
            if self.estimated_cell() != before:
                self._fixed_cell = True
        # free again once walls confirm the estimate (a fix, or two readings that agree): a
        # memory that predicts too little here confirms nothing
        if self.memory.trusted and (
            fix is not None or self.memory.score(est.x, est.y, est.yaw, readings)[2] >= 2
        ):
            self._pushed = False
            self.memory.learn(est.x, est.y, est.yaw, readings)

    def _end_motion(self, outcome: Outcome) -> None:
        self.controller.stop()
        if self.outcome != BUMPED:
            self.outcome = outcome
        self._finish_motion()

    def _finish_motion(self) -> None:
        self._localise()
        err = self.pose_error()
        self.max_error = (max(self.max_error[0], err[0]), max(self.max_error[1], err[1]))

    def _move_objects(self, dt: float) -> None:
        d = self.data
        if self.objects_wait:
            # The robot's cells are kept out of the objects' steps, and an object still on its
            # way to its cell (held up by the robot) takes no new step until it is there.
            # Where the robot is and, at its present velocity, will be within WAIT_AHEAD_S: an
            # object does not step in front of a robot that could not stop short of it.
            rx, ry, vx, vy = float(d.qpos[0]), float(d.qpos[1]), float(d.qvel[0]), float(d.qvel[1])
            ahead = [(rx + vx * t, ry + vy * t) for t in np.linspace(0.0, WAIT_AHEAD_S, 4).tolist()]
            # and, while it moves or turns, just ahead of it, where it may go next from a stop
            # (a robot at rest, waiting, lets them pass in front of it)
            if math.hypot(vx, vy) > STILL_MS or abs(float(d.qvel[5])) > STILL_RADS:
                yaw = self._true_yaw()
                ahead += [(rx + s * math.cos(yaw), ry + s * math.sin(yaw)) for s in (0.1, 0.2)]
            keep: set[tuple[int, int]] = set()
            for px, py in ahead:
                keep.update(self._cells_near(px, py, rb.CHASSIS_R_M + WAIT_MARGIN_M))
            self.world.advance(
                self.sim_time,
                keep_out=keep,
                hold=[i for i in range(len(self._mocap)) if self._obj_held[i]],
            )
        else:
            self.world.advance(self.sim_time)
        for i, ob in enumerate(self.world.objects):
            k = self._mocap[i]
            tx, ty = cell_centre(
                ob.position[0] + (ob.size - 1) / 2, ob.position[1] + (ob.size - 1) / 2, self.cell_m
            )
            cx, cy = float(d.mocap_pos[k, 0]), float(d.mocap_pos[k, 1])
            gap = math.hypot(tx - cx, ty - cy)
            step = self._obj_speed[i] * dt
            if gap <= step or gap == 0:
                nx, ny = tx, ty
            else:
                nx, ny = cx + (tx - cx) * step / gap, cy + (ty - cy) * step / gap
            if self.objects_wait:
                if ob.position != self._obj_cell[i]:
                    self._obj_from[i], self._obj_cell[i] = self._obj_cell[i], ob.position
                half = ob.size * self.cell_m / 2 - OBJECT_GAP_M
                near = min(self._box_gap(nx, ny, half, px, py) for px, py in ahead)
                if (nx, ny) != (cx, cy) and near < WAIT_MARGIN_M:
                    now = min(self._box_gap(cx, cy, half, px, py) for px, py in ahead)
                    if near < now:
                        # the robot is, or is coming, in its way: it stops and goes back to the
                        # cell it came from, to try again later (or stays, when that is taken)
                        nx, ny = cx, cy
                        if self.world.move_back(i, self._obj_from[i]):
                            self._obj_cell[i] = self._obj_from[i]
                self._obj_held[i] = (nx, ny) != (tx, ty)
            self._obj_vel[i] = ((nx - cx) / dt, (ny - cy) / dt)
            d.mocap_pos[k, 0], d.mocap_pos[k, 1] = nx, ny

    def _cells_near(self, x: float, y: float, r: float) -> list[tuple[int, int]]:
        """The cells a disc of radius ``r`` (m) about (x, y) overlaps."""
        c = self.cell_m
        i0, j0 = world_to_cell(x - r, y + r, c)  # world y points up, map rows down
        i1, j1 = world_to_cell(x + r, y - r, c)
        return [(i, j) for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)]

    @staticmethod
    def _box_gap(bx: float, by: float, half: float, rx: float, ry: float) -> float:
        """How far a chassis at (rx, ry) is from a square of half-side ``half`` centred at (bx, by), m."""
        dx = max(abs(rx - bx) - half, 0.0)
        dy = max(abs(ry - by) - half, 0.0)
        return math.hypot(dx, dy) - rb.CHASSIS_R_M

    def _after_step(self, dt: float) -> None:
        d = self.data
        # True travel and slip: how far the axle moved against what the encoders counted.
        q = d.qpos.tolist()
        qv = d.qvel.tolist()
        px, py = q[0], q[1]
        self._true_travel += math.hypot(px - self._true_prev[0], py - self._true_prev[1])
        self._true_prev = (px, py)
        qw, qx, qy, qz = q[3:7]
        yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        v_fwd = qv[0] * math.cos(yaw) + qv[1] * math.sin(yaw)
        # Free joint: angular velocity in the body's frame, whose z stays up.
        w = qv[5]
        slip = max(
            abs(qv[6] * rb.WHEEL_R_M - (v_fwd - w * rb.HALF_TRACK_M)),
            abs(qv[7] * rb.WHEEL_R_M - (v_fwd + w * rb.HALF_TRACK_M)),
        )
        self._slip_max = max(self._slip_max, slip)
        self._contacts(d.sensordata.tolist(), dt)
        if self.record and self.sim_time + 1e-9 >= self._next_frame:
            self._snapshot()

    def _contacts(self, sensed: list[float], dt: float) -> None:
        """Count new touches from the contact sensors (walls, then each object).

        Objects first: a wall touch that begins while an object pushes the robot (within
        :data:`CONTACT_GAP_S` of a touch in which the object closed on the robot) is the
        object's doing, not the robot's.
        """
        found = sensed[_TOUCH:]
        for i, hit in enumerate(found[1:]):
            if hit > 0:
                robot, obj = self._closing(i)
                if obj > max(robot, 0.0):
                    self._pushed_at = self.sim_time
                    self._pushed = True
        touching = False
        for k, hit in enumerate(found):
            if hit <= 0:
                continue
            touching = True
            last = self._touching.get(k)
            self._touching[k] = self.sim_time
            if last is not None and self.sim_time - last <= CONTACT_GAP_S:
                continue  # the same touch, bouncing
            if k == 0:
                caused = self.sim_time - self._pushed_at > CONTACT_GAP_S
            else:
                robot, obj = self._closing(k - 1)
                caused = robot >= obj
            if caused:
                self.contacts["robot"] += 1
                self.collisions += 1
            else:
                self.contacts["object"] += 1
        if touching:
            self.touch_s += dt

    def _closing(self, i: int) -> tuple[float, float]:
        """Touching object ``i``: how fast the robot closes on it, and it on the robot (m/s)."""
        d = self.data
        ox, oy = float(d.mocap_pos[self._mocap[i], 0]), float(d.mocap_pos[self._mocap[i], 1])
        nx, ny = ox - float(d.qpos[0]), oy - float(d.qpos[1])
        norm = math.hypot(nx, ny) or 1.0
        nx, ny = nx / norm, ny / norm
        robot = float(d.qvel[0]) * nx + float(d.qvel[1]) * ny
        obj = -(self._obj_vel[i, 0] * nx + self._obj_vel[i, 1] * ny)
        return robot, float(obj)

    def _snapshot(self) -> None:
        self.recording.add(self.sim_time, self.data)
        self._next_frame = self.sim_time + 1.0 / RECORD_FPS


__all__ = ["BUMPED", "HALTED", "OK", "READING_TOLERANCE_CM", "TIMEOUT", "BodyConfig", "PhysicsBody"]
