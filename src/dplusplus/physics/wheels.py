"""``PhysicsWheels``: the MuJoCo robot driven at wheel level, for hardware in the loop.

``dpp robot-sim MAP --firmware ELF --body physics`` runs the firmware image in
simavr against this body instead of :class:`~dplusplus.system.hil.WheelBody`:

* the firmware's PWM and DIR pins (a signed PWM per wheel, -255 .. 255) drive
  the scene's wheel motors through a DC motor's law: the torque is the stall
  torque times the PWM's share of full voltage less the back-EMF share
  (wheel speed over the unloaded speed at full PWM, the firmware's own
  ``MOTOR_SPEED_AT_FULL``), clipped to the stall torque;
* MuJoCo steps in lockstep with simavr: each harness step runs whole physics
  steps of :data:`TIMESTEP`;
* the wheel joints' angles become the encoder counts the harness toggles
  onto the encoder pins, the gyro sensor the gyro's rate, and the rangefinders,
  through the project's Sharp model (:class:`~dplusplus.sensing.ir.IRSensor`),
  the ranges the harness turns into the rangers' voltages.

The scene, the robot's MJCF, the rangefinders, the Sharp model and the contact
counting are :class:`~dplusplus.physics.PhysicsBody`'s; only the robot's wheel
radius and track are set from the firmware's header, so that a tick means on
this body what it means to the firmware.  The motion layer of
:class:`~dplusplus.physics.PhysicsBody` (its ``start``/``done``/``halt``) is not
used: the firmware is the controller.
"""

from __future__ import annotations

import math
from typing import Any

from ..errors import InputError
from ..link.messages import Heading
from ..robot.control import wrap
from ..robot.harness_line import body_line
from ..sensing.ir import PAPER_BEAMS
from ..sensing.noise import NONE, SAMPLE_PERIOD_S, RangerNoise
from ..world.grid import Grid
from . import robot as rb
from .body import PhysicsBody, mujoco
from .scene import cell_centre, scene_xml

#: The firmware's wheel diameter, mm (``WHEEL_DIAMETER_MM`` in firmware/src/config.h; the
#: harness does not send it, tests/test_hil_physics.py checks the two agree).
FIRMWARE_WHEEL_DIAMETER_MM = 65
#: Physics step, s (a harness step is a whole number of them).
TIMESTEP = 0.001
#: Each wheel motor's torque at full PWM with the wheel held (the slope of its torque-speed
#: line), N m, and the most the driver's current lets it give, N m.
STALL_TORQUE = 0.6
TORQUE_LIMIT = 0.12
#: Wheels standing still this long after a motion: the pose is sampled for the rest error, s.
REST_S = 0.1


class PhysicsWheels(PhysicsBody):
    """The MuJoCo robot on ``grid`` with the firmware's wheel geometry, moved by wheel PWM.

    Parameters
    ----------
    grid : Grid
        The true map.
    x, y : int
        The start cell; the robot starts on its centre.
    heading : Heading
        The way it faces.
    ticks_per_cell, cell_mm, wheel_base_mm, full_speed : int
        The firmware's geometry as the harness sends it: encoder ticks per cell, the
        cell's side, the wheel base (mm) and the unloaded wheel speed at PWM 255 (ticks/s).
    wheel_diameter_mm : float
        The firmware's wheel diameter.
    stall_torque : float
        Each motor's torque at full PWM with the wheel held, N m.
    torque_limit : float
        The most torque the driver's current allows each motor, N m (the actuators'
        range).
    friction : float
        Sliding friction of floor and wheels.
    seed, noise_cm, dropout
        The Sharp model's seed, noise and dropout (see :class:`~dplusplus.sensing.ir.IRSensor`).
    ranger_noise : RangerNoise, optional
        The rangers' noise profile (:mod:`dplusplus.sensing.noise`), as
        :class:`~dplusplus.system.hil.WheelBody` takes it: without its ADC step.
    """

    def __init__(
        self,
        grid: Grid,
        x: int,
        y: int,
        heading: Heading,
        *,
        ticks_per_cell: int,
        cell_mm: int,
        wheel_base_mm: int,
        full_speed: int,
        wheel_diameter_mm: float = FIRMWARE_WHEEL_DIAMETER_MM,
        stall_torque: float = STALL_TORQUE,
        torque_limit: float = TORQUE_LIMIT,
        friction: float = 1.0,
        seed: int = 0,
        noise_cm: float = 0.0,
        dropout: float = 0.0,
        ranger_noise: RangerNoise | None = None,
    ) -> None:
        for label, v in (
            ("ticks_per_cell", ticks_per_cell),
            ("wheel_base_mm", wheel_base_mm),
            ("full_speed", full_speed),
            ("wheel_diameter_mm", wheel_diameter_mm),
        ):
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"--firmware: the harness gave {label} = {v!r}")
        self.wheel_r_m = wheel_diameter_mm / 2000.0
        self.half_track_m = wheel_base_mm / 2000.0
        #: Encoder ticks per radian of wheel: the firmware's ticks per mm times the radius.
        self.ticks_per_rad = ticks_per_cell / cell_mm * (wheel_diameter_mm / 2.0)
        self.free_speed = full_speed / self.ticks_per_rad  # rad/s at PWM 255, unloaded
        if not (math.isfinite(stall_torque) and stall_torque > 0):
            raise InputError(f"stall_torque must be a positive number, got {stall_torque!r}")
        self.stall_torque = float(stall_torque)
        super().__init__(
            grid,
            x,
            y,
            heading,
            cell_mm=cell_mm,
            seed=seed,
            torque=torque_limit,
            friction=friction,
            ticks_per_turn=max(1, round(2 * math.pi * self.ticks_per_rad)),
            noise_cm=noise_cm,
            dropout=dropout,
            ranger_noise=(ranger_noise or NONE).without_adc(),
            timestep=TIMESTEP,
        )
        # The same scene and robot, with the wheels where the firmware's header puts them
        # (the body names, sites and sensors, hence their ids, are those already resolved).
        px, py = cell_centre(x, y, self.cell_m)
        robot = rb.robot_xml(
            px,
            py,
            self._yaw0,
            PAPER_BEAMS,
            friction=self.friction,
            wheel_r_m=self.wheel_r_m,
            half_track_m=self.half_track_m,
        )
        self.xml = scene_xml(
            grid,
            robot,
            rb.actuators_xml(self.torque),
            rb.sensors_xml(),
            cell_m=self.cell_m,
            friction=self.friction,
            timestep=self.timestep,
        )
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.recording.model = self.model
        self._wheel_dofs = [
            int(self.model.jnt_dofadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, f"wheel_{n}")])
            for n in ("left", "right")
        ]
        self.rate = 0.0  # gyro, rad/s, CCW positive
        self.pwm = (0, 0)
        self._still_s = 0.0
        self._moved = False
        self.rest_offset_max = (0.0, 0.0)  # worst (m, deg) off a cell's centre at rest
        self.rests = 0
        self._held: tuple[int, tuple[int, ...]] | None = None  # (sample period, ranges)

    @property
    def cell(self) -> tuple[int, int]:
        """The cell the robot's centre is in (true)."""
        return self.x, self.y

    def step(self, dt: float, pwm_left: int, pwm_right: int) -> None:
        """Advance ``dt`` seconds (a whole number of physics steps) with these wheel PWMs."""
        nsub = round(dt / self.timestep)
        if nsub < 1 or abs(nsub * self.timestep - dt) > 1e-9:
            raise InputError(
                f"--firmware: the harness step {dt!r} s is not a whole number of "
                f"{self.timestep} s physics steps"
            )
        d = self.data
        self.pwm = (pwm_left, pwm_right)
        for i, pwm in enumerate(self.pwm):
            omega = float(d.qvel[self._wheel_dofs[i]])
            u = self.stall_torque * (pwm / 255.0 - omega / self.free_speed)
            d.ctrl[i] = max(-self.torque, min(self.torque, u))
        yaw0 = self._true_yaw()
        mujoco.mj_step(self.model, d, nstep=nsub)
        self.sim_time += dt
        # The harness holds the rate for the whole step: the step's mean rate makes the
        # firmware's integral of it the yaw the body turned (the gyro sensor's rate is the
        # step's last instant's).
        self.rate = wrap(self._true_yaw() - yaw0) / dt
        self._contacts(d.sensordata.tolist(), dt)
        self._rest(dt)
        if self.record and self.sim_time + 1e-9 >= self._next_frame:
            self._snapshot()

    def _rest(self, dt: float) -> None:
        """After each motion, once the wheels have stood still a while, how far off its cell."""
        if self.pwm != (0, 0):
            self._still_s, self._moved = 0.0, True
            return
        self._still_s += dt
        if self._moved and self._still_s >= REST_S:
            self._moved = False
            self.rests += 1
            off = self.cell_offset()
            self.rest_offset_max = (
                max(self.rest_offset_max[0], off[0]),
                max(self.rest_offset_max[1], off[1]),
            )

    def encoder_ticks(self) -> tuple[int, int]:
        """The encoders' counts: each wheel joint's angle in the firmware's ticks."""
        s = self.data.sensordata
        return math.floor(s[3] * self.ticks_per_rad), math.floor(s[4] * self.ticks_per_rad)

    def ranges_mm(self) -> tuple[int, ...]:
        """The rangers' readings, mm; with a noise profile, one reading per measuring period, held in between."""
        # A Sharp ranger puts out a new reading once per measuring period and holds it:
        # with a noise profile, one draw per period rather than one per harness step.
        if self.config.ranger_noise.is_none:
            return super().ranges_mm()
        k = int(self.sim_time // SAMPLE_PERIOD_S)
        if self._held is None or self._held[0] != k:
            self._held = (k, super().ranges_mm())
        return self._held[1]

    def line(self) -> str:
        """The harness's input line: encoders, gyro rate (cdeg/s), ranges (mm)."""
        left, right = self.encoder_ticks()
        return body_line(left, right, self.rate, self.ranges_mm())

    def report(self) -> dict[str, Any]:
        """The physics side of a run: true pose, how far off a cell's centre, contacts."""
        tx, ty, tyaw = self.true_pose()
        off = self.cell_offset()
        return {
            "sim_time_s": round(self.sim_time, 4),
            "true_pose": {"x_m": round(tx, 4), "y_m": round(ty, 4), "yaw_deg": round(tyaw, 2)},
            "cell_offset": {"m": round(off[0], 4), "deg": round(off[1], 2)},
            "rest_offset_max": {
                "m": round(self.rest_offset_max[0], 4),
                "deg": round(self.rest_offset_max[1], 2),
            },
            "rests": self.rests,
            "contacts": dict(self.contacts),
            "touch_s": round(self.touch_s, 3),
            "geometry": {
                "wheel_r_m": self.wheel_r_m,
                "half_track_m": self.half_track_m,
                "ticks_per_turn": round(2 * math.pi * self.ticks_per_rad, 2),
            },
            "mujoco": mujoco.__version__,
        }


__all__ = ["FIRMWARE_WHEEL_DIAMETER_MM", "PhysicsWheels"]
