"""The robot's motion layer in plain Python: dead reckoning, motion plans and the controller.

This is what the firmware does at 100 Hz between a command and its
acknowledgement, written for :class:`~dplusplus.physics.PhysicsBody` but
needing no simulator: it reads the robot's own sensors (encoder counts, the
gyro's rate, the short-range rangers' readings) and gives a torque per
wheel.  The plant (the MuJoCo model and data) stays in
:mod:`dplusplus.physics.body`; that module turns the plant's sensor data
into the readings below, and the torques into its motors' controls.

* :class:`DeadReckoning` keeps the robot's estimate of its pose from the
  encoders and the gyro, and pulls it towards walls the rangers see at cell
  edges (:meth:`DeadReckoning.wall_fix`).
* :class:`ForwardPlan`, :class:`TurnPlan` and :class:`BrakePlan` are the
  motions under way, each on a trapezoidal :class:`Profile`.
* :class:`MotionController` follows a plan: outer position and heading
  loops give the axle's speed and yaw rate, a PD loop per wheel gives its
  torque (plus the profile's feed-forward), clipped to the motors' limit;
  it says when a motion has settled, bumped or timed out (:class:`Outcome`).

The gains against ``firmware/src/config.h``
-------------------------------------------
Only the control period mirrors the firmware: :data:`CONTROL_DT` is
``CONTROL_PERIOD_MS`` (10 ms).  The rest are this model's own, because the
two loops differ in kind: the firmware drives each wheel's PWM from a
speed setpoint that falls with the distance left (no profile, no
feed-forward of acceleration, integer units), where this controller drives
each wheel's *torque* along a timed trapezoid.  Where a gain plays the same
part, the firmware's value in this controller's units is, for comparison
(300 mm cells of ``TICKS_PER_CELL`` 999, ``WHEEL_BASE_MM`` 150):

==================  ===============================  ===============================
this module         firmware/src/config.h            the firmware's value here
==================  ===============================  ===============================
:data:`KP_POS`      ``FWD_DECEL_PER_TICK`` 8         8 1/s (speed per distance left)
:data:`KP_YAW`      ``HEADING_KP`` 4 (per wheel)     about 0.9 1/s on a FORWARD;
                    ``TURN_DECEL_PER_CDEG`` 3        about 6.9 1/s in a turn
:data:`KP_WHEEL`,   ``SPEED_KP_PERMILLE`` 60,        PWM, not torque: not comparable
:data:`KD_WHEEL`    ``SPEED_KD_PERMILLE`` 4
:data:`SETTLE_M`    ``FWD_DONE_TICKS`` 3             0.9 mm (here 2 mm)
:data:`SETTLE_RAD`  ``TURN_DONE_CDEG`` 60            0.6 degrees (here 0.3)
:data:`TIMEOUT_S`   ``MOTION_TIMEOUT_MS`` 4000       4 s per motion (here 1.5 s past
                                                     the profile's end)
==================  ===============================  ===============================
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

#: Control period (the firmware's ``CONTROL_PERIOD_MS``: its motion loop runs at 100 Hz), s.
CONTROL_DT = 0.01
#: Linear acceleration limit of the motion profiles, m/s^2 (keeps the robot off its rear skid).
ACCEL = 2.0
#: Angular acceleration limit of a turn, rad/s^2.
ANG_ACCEL = 30.0
#: Clearance the bump check keeps in front of the chassis, m.
BUMP_MARGIN_M = 0.02
#: Readings in a row that a bump needs: one spurious short reading (a Sharp part's spike)
#: must not stop a FORWARD half-way; the stop distance grows by the periods waited.
BUMP_CONFIRM = 2
#: Wall corrections of the estimate during FORWARD: the largest disagreement believed (m) and
#: the share of it corrected each control period.
WALL_GATE_M, WALL_GAIN = 0.04, 0.1
#: The steering bound of a FORWARD after re-localisation moved the estimate (rad): enough to
#: come back onto the cell's centre line from a shove within one cell.
RECENTRE_STEER = 0.35
#: Braking deceleration after a bump, m/s^2.
BRAKE = 3.0
#: A motion settles when within these of its target (m, rad) and nearly still (m/s, rad/s).
SETTLE_M, SETTLE_RAD = 0.002, math.radians(0.3)
STILL_MS, STILL_RADS = 0.015, 0.05
#: Time allowed past a profile's end before a motion is given up, s.
TIMEOUT_S = 1.5
#: Wheel speed PD (N m per rad/s, N m per rad/s^2), outer position and heading gains (1/s).
KP_WHEEL, KD_WHEEL = 0.02, 0.0002
KP_POS, KP_YAW, KP_CROSS = 12.0, 10.0, 3.0


class Outcome(StrEnum):
    """How a motion ended (a string: ``"ok"``, ``"bumped"``, ``"timeout"``, ``"halted"``)."""

    OK = "ok"
    BUMPED = "bumped"
    TIMEOUT = "timeout"
    HALTED = "halted"


def wrap(a: float) -> float:
    """An angle in (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


@dataclass(frozen=True)
class Profile:
    """A trapezoidal profile over ``dist`` (>= 0): peak speed, ramp time and total time."""

    dist: float
    peak: float
    ramp: float
    total: float

    @classmethod
    def over(cls, dist: float, duration: float, accel: float) -> Profile:
        """The profile that takes ``duration`` when the acceleration limit allows, else a
        triangle at ``accel`` (which takes longer)."""
        if dist <= 0:
            return cls(dist, 0.0, 0.0, 0.0)
        disc = duration * duration - 4.0 * dist / accel
        if disc < 0:
            t_ramp = math.sqrt(dist / accel)
            return cls(dist, accel * t_ramp, t_ramp, 2 * t_ramp)
        v = accel * (duration - math.sqrt(disc)) / 2.0
        return cls(dist, v, v / accel, duration)

    def at(self, t: float) -> tuple[float, float, float]:
        """Position, speed and acceleration at time ``t`` from the start."""
        dist, v, t_ramp, total = self.dist, self.peak, self.ramp, self.total
        if total <= 0:
            return dist, 0.0, 0.0
        a = v / t_ramp if t_ramp > 0 else 0.0
        if t <= 0:
            return 0.0, 0.0, 0.0
        if t < t_ramp:
            return 0.5 * a * t * t, a * t, a
        if t < total - t_ramp:
            return 0.5 * a * t_ramp * t_ramp + v * (t - t_ramp), v, 0.0
        if t < total:
            r = total - t
            return dist - 0.5 * a * r * r, a * r, -a
        return dist, 0.0, 0.0


@dataclass(frozen=True)
class ForwardPlan:
    """One cell forward: from (``x0``, ``y0``) to the target cell's centre (``tx``, ``ty``)
    along the unit vector (``ux``, ``uy``) of the nominal heading ``yaw``, steering at most
    ``steer`` (rad) off it to close on the centre line."""

    x0: float
    y0: float
    tx: float
    ty: float
    ux: float
    uy: float
    yaw: float
    profile: Profile
    steer: float = 0.1

    @classmethod
    def to(
        cls, x0: float, y0: float, tx: float, ty: float, yaw: float, duration: float, *, steer: float = 0.1
    ) -> ForwardPlan:
        """From the estimate (``x0``, ``y0``) to the centre (``tx``, ``ty``), heading ``yaw``.

        ``steer`` (rad) bounds the pull back onto the centre line: the default
        keeps a millimetre's drift from swinging the robot, :data:`RECENTRE_STEER`
        brings it back across centimetres after a shove.
        """
        ux, uy = math.cos(yaw), math.sin(yaw)
        dist = max(0.0, (tx - x0) * ux + (ty - y0) * uy)
        return cls(x0, y0, tx, ty, ux, uy, yaw, Profile.over(dist, duration, ACCEL), steer)

    def along(self, x: float, y: float) -> float:
        """How far (x, y) is along the way from the start, m."""
        return (x - self.x0) * self.ux + (y - self.y0) * self.uy

    def cross(self, x: float, y: float) -> float:
        """Signed offset of (x, y) from the target cell's centre line, left positive, m."""
        cross = -(x - self.x0) * self.uy + (y - self.y0) * self.ux
        return cross - (-(self.tx - self.x0) * self.uy + (self.ty - self.y0) * self.ux)


@dataclass(frozen=True)
class TurnPlan:
    """A quarter turn in place from yaw ``yaw0`` to ``target`` (``sign`` +1 left, -1 right),
    holding the axle on (``x0``, ``y0``)."""

    yaw0: float
    target: float
    sign: int
    x0: float
    y0: float
    profile: Profile

    @classmethod
    def quarter(
        cls, yaw0: float, nominal: float, sign: int, x0: float, y0: float, duration: float
    ) -> TurnPlan:
        """From the estimated yaw ``yaw0`` to a quarter turn past the ``nominal`` heading."""
        target = nominal + sign * math.pi / 2
        ang = abs(wrap(target - yaw0))
        return cls(yaw0, target, sign, x0, y0, Profile.over(ang, duration, ANG_ACCEL))


@dataclass(frozen=True)
class BrakePlan:
    """Braking after a bump: from speed ``v`` at time ``t`` at :data:`BRAKE`, holding ``yaw``."""

    yaw: float
    t: float
    v: float


Plan = ForwardPlan | TurnPlan | BrakePlan


class DeadReckoning:
    """The robot's estimate of its pose from its encoders and gyro.

    Parameters
    ----------
    x, y, yaw : float
        The start pose (m, m, rad), which the robot is told.
    rad_per_tick : float
        Wheel angle of one encoder tick.
    wheel_r_m : float
        Wheel radius.
    dt : float
        The period of :meth:`update`.
    """

    def __init__(
        self, x: float, y: float, yaw: float, *, rad_per_tick: float, wheel_r_m: float, dt: float = CONTROL_DT
    ) -> None:
        self.x, self.y, self.yaw = x, y, yaw
        self.rad_per_tick, self.wheel_r_m, self.dt = rad_per_tick, wheel_r_m, dt
        self.ticks = [0, 0]
        self.speed = [0.0, 0.0]  #: wheel speeds from the last period's ticks, rad/s
        self.v = 0.0  #: the axle's speed, m/s
        self.rate = 0.0  #: the gyro's last rate, rad/s
        self.travel = 0.0  #: how far the encoders say the axle drove, m
        self._rate_prev = 0.0

    def update(self, ticks: Sequence[int], rate: float) -> None:
        """One period: the encoders' counts (left, right) and the gyro's yaw rate (rad/s)."""
        dt = self.dt
        ds = [0.0, 0.0]
        for i in range(2):
            dticks = ticks[i] - self.ticks[i]
            self.ticks[i] = ticks[i]
            self.speed[i] = dticks * self.rad_per_tick / dt
            ds[i] = dticks * self.rad_per_tick * self.wheel_r_m
        yaw_prev = self.yaw
        self.yaw += 0.5 * (rate + self._rate_prev) * dt
        self._rate_prev = rate
        step = 0.5 * (ds[0] + ds[1])
        mid = 0.5 * (yaw_prev + self.yaw)
        self.x += step * math.cos(mid)
        self.y += step * math.sin(mid)
        self.travel += abs(step)
        self.v = step / dt
        self.rate = rate

    def wall_fix(
        self, plan: ForwardPlan, half_cell: float, sides: Sequence[float], near: Sequence[float]
    ) -> None:
        """Pull the estimate towards what the short rangers say of walls at cell edges.

        ``near`` holds the readings (cm, inf for none) ahead and then of the
        sides (``sides``: +1 left, -1 right).  Walls are whole cells, so a
        wall seen beside or ahead has its face on a cell edge: ``half_cell``
        from the centre line, or beyond the target cell's centre.  A reading
        within :data:`WALL_GATE_M` of where the estimate puts that face
        corrects the estimate by :data:`WALL_GAIN` of the difference.
        """
        ux, uy = plan.ux, plan.uy
        ex, ey = self.x - plan.tx, self.y - plan.ty
        cross = -ex * uy + ey * ux  # left of the centre line, m
        along = ex * ux + ey * uy  # past the target cell's centre, m
        for side, r in zip(sides, near[1:]):
            if math.isfinite(r):
                measured = side * (half_cell - r / 100.0)
                if abs(measured - cross) < WALL_GATE_M:
                    k = WALL_GAIN * (measured - cross)
                    self.x -= k * uy
                    self.y += k * ux
        r = near[0]
        if math.isfinite(r):
            measured = half_cell - r / 100.0
            if abs(measured - along) < WALL_GATE_M:
                k = WALL_GAIN * (measured - along)
                self.x += k * ux
                self.y += k * uy


@dataclass(frozen=True)
class Geometry:
    """What the controller knows of the robot: wheel radius and half track (m), how far its
    front is from the axle (m), and the feed-forward torque per wheel for an acceleration
    (N m per m/s^2) and an angular acceleration (N m per rad/s^2)."""

    wheel_r_m: float
    half_track_m: float
    front_m: float
    ff_lin: float
    ff_ang: float


@dataclass(frozen=True)
class Step:
    """What one control period gives: a torque per wheel (N m, left and right), whether the
    motion bumped in this period, and how it ended (None: still under way, or none)."""

    torques: tuple[float, float]
    bumped: bool = False
    ended: Outcome | None = None


class MotionController:
    """Follows a motion plan on the estimate; gives the wheels' torques.

    Parameters
    ----------
    geometry : Geometry
        The robot's wheels, front and feed-forward.
    torque : float
        The motors' torque limit, N m per wheel.
    sides : sequence of float
        For the side rangers read during a FORWARD: +1 looking left, -1 right.
    half_cell : float
        Half a cell, m (where walls' faces lie from a cell's centre).
    dt : float
        The control period.
    """

    def __init__(
        self,
        geometry: Geometry,
        *,
        torque: float,
        sides: Sequence[float] = (),
        half_cell: float = 0.15,
        dt: float = CONTROL_DT,
    ) -> None:
        self.geometry, self.torque = geometry, float(torque)
        self.sides, self.half_cell, self.dt = tuple(sides), half_cell, dt
        self.plan: Plan | None = None  #: the motion under way (None: holding still)
        self._err_prev = [0.0, 0.0]
        self._near_in_a_row = 0  # short front readings in a row nearer than the stop distance

    @property
    def reads_rangers(self) -> bool:
        """Whether the next :meth:`step` wants the short rangers' readings (during FORWARD)."""
        return isinstance(self.plan, ForwardPlan)

    def start(self, plan: Plan) -> None:
        """Begin ``plan`` (its times count from the ``t`` given to :meth:`step`'s caller)."""
        self.plan = plan
        self._near_in_a_row = 0

    def stop(self) -> None:
        """Hold still: wheel speeds zero from now on."""
        self.plan = None

    def bump(self, reading: float, v: float, to_go: float) -> bool:
        """Whether the short front ranger's readings (cm), ``reading`` the newest, say it is
        too near to go on: :data:`BUMP_CONFIRM` of them in a row."""
        v = max(v, 0.0)
        # the distance covered while the bump is confirmed comes on top of the braking distance
        wait_m = v * self.dt * (BUMP_CONFIRM - 1)
        stop = self.geometry.front_m + BUMP_MARGIN_M + v**2 / (2 * BRAKE) + wait_m
        near = math.isfinite(reading) and reading / 100.0 < stop and to_go > SETTLE_M
        self._near_in_a_row = self._near_in_a_row + 1 if near else 0
        return self._near_in_a_row >= BUMP_CONFIRM

    def step(self, t: float, est: DeadReckoning, near: Sequence[float] = ()) -> Step:
        """One control period, ``t`` seconds into the motion, on the estimate ``est``.

        ``near`` holds the short rangers' readings (cm: ahead, then the sides)
        when :attr:`reads_rangers`; during FORWARD they correct ``est``
        (:meth:`DeadReckoning.wall_fix`) and may stop the motion (a bump).
        """
        p = self.plan
        v_cmd = w_cmd = 0.0
        ff_lin = ff_ang = 0.0  # feed-forward accelerations, m/s^2 and rad/s^2
        bumped = False
        ended: Outcome | None = None
        if isinstance(p, ForwardPlan):
            est.wall_fix(p, self.half_cell, self.sides, near)
            s = p.along(est.x, est.y)
            if self.bump(near[0], est.v, p.profile.dist - s):
                bumped = True
                p = self.plan = BrakePlan(p.yaw, t, max(est.v, 0.0))
            else:
                s_ref, v_ref, ff_lin = p.profile.at(t)
                cross = p.cross(est.x, est.y)
                yaw_ref = p.yaw - max(-p.steer, min(p.steer, KP_CROSS * cross)) * (
                    1.0 if v_ref > 0.05 else 0.0
                )
                v_cmd = v_ref + KP_POS * (s_ref - s)
                w_cmd = KP_YAW * wrap(yaw_ref - est.yaw)
                if t >= p.profile.total and abs(p.profile.dist - s) < SETTLE_M and abs(est.v) < STILL_MS:
                    ended = Outcome.OK
                elif t >= p.profile.total + TIMEOUT_S:
                    ended = Outcome.TIMEOUT
        if isinstance(p, BrakePlan):
            v_cmd = max(0.0, p.v - BRAKE * (t - p.t))
            w_cmd = KP_YAW * wrap(p.yaw - est.yaw)
            if (v_cmd == 0.0 and abs(est.v) < STILL_MS) or t - p.t > TIMEOUT_S:
                ended = Outcome.BUMPED
        elif isinstance(p, TurnPlan):
            a_ref, w_ref, ff_ang = p.profile.at(t)
            ff_ang *= p.sign
            yaw_ref = p.yaw0 + p.sign * a_ref
            w_cmd = p.sign * w_ref + KP_YAW * wrap(yaw_ref - est.yaw)
            # hold the centre: no translation of the axle
            ux, uy = math.cos(est.yaw), math.sin(est.yaw)
            v_cmd = -KP_POS * ((est.x - p.x0) * ux + (est.y - p.y0) * uy)
            err = abs(wrap(p.target - est.yaw))
            if t >= p.profile.total and err < SETTLE_RAD and abs(est.rate) < STILL_RADS:
                ended = Outcome.OK
            elif t >= p.profile.total + TIMEOUT_S:
                ended = Outcome.TIMEOUT
        if ended is not None:
            self.plan = None
        return Step(self.wheel_torques(v_cmd, w_cmd, ff_lin, ff_ang, est.speed), bumped, ended)

    def wheel_torques(
        self, v_cmd: float, w_cmd: float, ff_lin: float, ff_ang: float, speed: Sequence[float]
    ) -> tuple[float, float]:
        """The wheel-speed PD plus the profile's torque, clipped to the motors' torque.

        ``v_cmd`` (m/s) and ``w_cmd`` (rad/s) are the axle's commanded speed and
        yaw rate, ``ff_lin`` and ``ff_ang`` the profile's accelerations, ``speed``
        the wheels' measured speeds (rad/s).
        """
        g, dt = self.geometry, self.dt
        wheel_ref = (
            (v_cmd - w_cmd * g.half_track_m) / g.wheel_r_m,
            (v_cmd + w_cmd * g.half_track_m) / g.wheel_r_m,
        )
        ff = (g.ff_lin * ff_lin - g.ff_ang * ff_ang, g.ff_lin * ff_lin + g.ff_ang * ff_ang)
        out = [0.0, 0.0]
        for i in range(2):
            e = wheel_ref[i] - speed[i]
            u = KP_WHEEL * e + KD_WHEEL * (e - self._err_prev[i]) / dt + ff[i]
            self._err_prev[i] = e
            out[i] = max(-self.torque, min(self.torque, u))
        return out[0], out[1]


__all__ = [
    "CONTROL_DT",
    "RECENTRE_STEER",
    "BrakePlan",
    "DeadReckoning",
    "ForwardPlan",
    "Geometry",
    "MotionController",
    "Outcome",
    "Plan",
    "Profile",
    "Step",
    "TurnPlan",
    "wrap",
]
