"""A simulated robot as a ROS 2 robot (``dpp robot-sim MAP --ros2``).

A differential-drive robot on a map's true cells, driven by ``/cmd_vel``
(``geometry_msgs/Twist``, or ``TwistStamped``), publishing what a ROS 2 robot's
base and lidar driver publish: ``/odom`` (``nav_msgs/Odometry``), ``/tf``
(``odom -> base_link``), ``/tf_static`` (``map -> odom``: the simulator knows
where it is, so localisation is exact), ``/scan`` (``sensor_msgs/LaserScan``, a
2D lidar cast on the true map) and, by option, ``/map``: the true map, or the one
its scans build (free along each beam, blocked where it ends, the rest unknown),
as a SLAM node would give it.

The robot is a point that may not enter a blocked cell (a step into one is not
taken); its speeds are clipped to the given limits, and it stops when no
``/cmd_vel`` came for ``cmd_timeout`` seconds.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..interrupts import raise_unanswered
from ..planners.base import Cell
from ..world.grid import BLOCKED, FREE, UNKNOWN, Grid
from . import convert, dds
from .participant import Participant

MAP_MODES = ("none", "true", "built")


@dataclass
class RobotOptions:
    """The simulated ROS 2 robot's settings.

    Attributes
    ----------
    rate : float
        Simulation steps (and ``/odom``, ``/tf``) per second.
    scan_rate : float
        ``/scan`` messages per second.
    beams : int
        Lidar beams over 360 degrees.
    scan_range : float or None
        The lidar's range, metres (default 20 cells).
    max_speed, max_turn : float
        Limits of the commanded speeds, m/s and rad/s.
    cmd_timeout : float
        Seconds without ``/cmd_vel`` after which the robot stops.
    stamped : bool
        ``/cmd_vel`` is ``TwistStamped``.
    map_mode : str
        ``none``, ``true`` (publish the true map) or ``built`` (the map its scans build).
    """

    rate: float = 50.0
    scan_rate: float = 5.0
    beams: int = 180
    scan_range: float | None = None
    max_speed: float = 1.0
    max_turn: float = 2.0
    cmd_timeout: float = 0.5
    stamped: bool = False
    map_mode: str = "none"

    def check(self) -> None:
        """Refuse options no simulated robot can take.

        Raises
        ------
        InputError
            An unknown ``--ros2-map`` mode, a rate, speed or timeout that is not a positive
            number, or fewer than 3 lidar beams.
        """
        if self.map_mode not in MAP_MODES:
            raise InputError(f"--ros2-map must be one of {', '.join(MAP_MODES)}, got {self.map_mode!r}")
        for name in ("rate", "scan_rate", "max_speed", "max_turn", "cmd_timeout"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a positive number, got {v!r}")
        if self.beams < 3:
            raise InputError(f"the lidar needs at least 3 beams, got {self.beams}")


class RosRobot:
    """The simulated robot on a participant: :meth:`step` advances it, :meth:`run` in real time."""

    def __init__(
        self,
        participant: Participant,
        grid: Grid,
        start: Cell,
        heading_deg: float,
        options: RobotOptions | None = None,
    ) -> None:
        self.o = options or RobotOptions()
        self.o.check()
        self.p = participant
        self.grid = convert.with_geometry(grid)
        grid.check_cell(start, "start")
        self.res = float(self.grid.resolution or 1.0)
        x, y = self.grid.cell_to_world(*start)
        self.x, self.y, self.yaw = x, y, math.radians(heading_deg)
        self.v = self.w = 0.0
        self._cmd_at = -math.inf
        self.t = 0.0
        self.range = self.o.scan_range if self.o.scan_range is not None else 20 * self.res
        self.known = np.full(self.grid.state.shape, UNKNOWN, dtype=np.uint8)
        d = participant.distro
        self.d = d
        twist = "geometry_msgs/msg/TwistStamped" if self.o.stamped else "geometry_msgs/msg/Twist"
        self.r_cmd = participant.reader("cmd_vel", twist)
        self.w_odom = participant.writer("odom", "nav_msgs/msg/Odometry")
        self.w_tf = participant.writer("/tf", "tf2_msgs/msg/TFMessage", dds.QosSpec(depth=100))
        self.w_tf_static = participant.writer(
            "/tf_static", "tf2_msgs/msg/TFMessage", dds.QosSpec(transient_local=True, depth=1)
        )
        self.w_scan = participant.writer("scan", "sensor_msgs/msg/LaserScan", dds.SENSOR)
        self.w_map = (
            participant.writer("map", "nav_msgs/msg/OccupancyGrid", dds.LATCHED)
            if self.o.map_mode != "none"
            else None
        )
        self._map_sent = -math.inf
        self._scan_sent = -math.inf
        self._tf_static_sent = False
        self.collisions = 0

    # -- the body ------------------------------------------------------------------------
    def cell(self) -> Cell:
        """The cell the robot is in."""
        point = type("P", (), {"x": self.x, "y": self.y})
        return convert.cell_of_pose(self.grid, point)

    def _free(self, x: float, y: float) -> bool:
        point = type("P", (), {"x": x, "y": y})
        cx, cy = convert.cell_of_pose(self.grid, point)
        g = self.grid
        return 0 <= cx < g.width and 0 <= cy < g.height and g.state[cy, cx] != BLOCKED

    def _commands(self) -> None:
        for msg in self.r_cmd.take():
            twist = msg.twist if self.o.stamped else msg
            self.v = max(-self.o.max_speed, min(self.o.max_speed, float(twist.linear.x)))
            self.w = max(-self.o.max_turn, min(self.o.max_turn, float(twist.angular.z)))
            self._cmd_at = self.t

    def step(self, dt: float) -> None:
        """Advance ``dt`` seconds: take the commands, move, publish what is due."""
        self.t += dt
        self._commands()
        if self.t - self._cmd_at > self.o.cmd_timeout:
            self.v = self.w = 0.0
        yaw = self.yaw + self.w * dt
        nx = self.x + self.v * dt * math.cos((self.yaw + yaw) / 2)
        ny = self.y + self.v * dt * math.sin((self.yaw + yaw) / 2)
        self.yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        if self._free(nx, ny):
            self.x, self.y = nx, ny
        elif self.v:
            self.collisions += 1
        self.publish()

    # -- the messages --------------------------------------------------------------------
    def _stamp(self) -> Any:
        ns = time.time_ns()
        return dds.make("builtin_interfaces/msg/Time", self.d, sec=ns // 10**9, nanosec=ns % 10**9)

    def _tf(self, parent: str, child: str, x: float, y: float, yaw: float, stamp: Any) -> Any:
        d = self.d
        return dds.make(
            "geometry_msgs/msg/TransformStamped",
            d,
            header=dds.make("std_msgs/msg/Header", d, stamp=stamp, frame_id=parent),
            child_frame_id=child,
            transform=dds.make(
                "geometry_msgs/msg/Transform",
                d,
                translation=dds.make("geometry_msgs/msg/Vector3", d, x=x, y=y),
                rotation=dds.make(
                    "geometry_msgs/msg/Quaternion", d, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
                ),
            ),
        )

    def publish(self) -> None:
        """``/odom`` and ``/tf`` now; ``/tf_static`` once; ``/scan`` and ``/map`` when due."""
        d, stamp = self.d, self._stamp()
        if not self._tf_static_sent:
            self._tf_static_sent = True
            ident = self._tf("map", "odom", 0.0, 0.0, 0.0, stamp)
            self.w_tf_static.write(dds.make("tf2_msgs/msg/TFMessage", d, transforms=[ident]))
        self.w_tf.write(
            dds.make(
                "tf2_msgs/msg/TFMessage",
                d,
                transforms=[self._tf("odom", "base_link", self.x, self.y, self.yaw, stamp)],
            )
        )
        q = dds.make("geometry_msgs/msg/Quaternion", d, z=math.sin(self.yaw / 2), w=math.cos(self.yaw / 2))
        odom = dds.make(
            "nav_msgs/msg/Odometry",
            d,
            header=dds.make("std_msgs/msg/Header", d, stamp=stamp, frame_id="odom"),
            child_frame_id="base_link",
            pose=dds.make(
                "geometry_msgs/msg/PoseWithCovariance",
                d,
                pose=dds.make(
                    "geometry_msgs/msg/Pose",
                    d,
                    position=dds.make("geometry_msgs/msg/Point", d, x=self.x, y=self.y),
                    orientation=q,
                ),
            ),
            twist=dds.make(
                "geometry_msgs/msg/TwistWithCovariance",
                d,
                twist=dds.make(
                    "geometry_msgs/msg/Twist",
                    d,
                    linear=dds.make("geometry_msgs/msg/Vector3", d, x=self.v),
                    angular=dds.make("geometry_msgs/msg/Vector3", d, z=self.w),
                ),
            ),
        )
        self.w_odom.write(odom)
        if self.t - self._scan_sent >= 1.0 / self.o.scan_rate:
            self._scan_sent = self.t
            self.w_scan.write(self.scan(stamp))
        if self.w_map is not None and self.t - self._map_sent >= 1.0:
            self._map_sent = self.t
            state = self.grid.state if self.o.map_mode == "true" else self.known
            self.w_map.write(convert.occupancy_grid(self.grid, state=state, stamp_ns=time.time_ns()))

    def cast(self) -> tuple[np.ndarray, np.ndarray]:
        """The lidar's beams: their angles (robot frame) and ranges on the true map (inf: no hit).

        Each beam is walked in steps of a quarter cell; the cells it crosses are
        learnt free and the one it ends in blocked (the built map).
        """
        n = self.o.beams
        angles = np.linspace(-math.pi, math.pi, n, endpoint=False)
        step = self.res / 4
        dists = np.arange(step, self.range + step / 2, step)
        world = angles + self.yaw
        px = self.x + np.cos(world)[:, None] * dists[None, :]
        py = self.y + np.sin(world)[:, None] * dists[None, :]
        g = self.grid
        ox, oy = (g.origin or (0.0, 0.0, 0.0))[:2]
        cx = np.floor((px - ox) / self.res).astype(np.int64)
        cy = g.height - 1 - np.floor((py - oy) / self.res).astype(np.int64)
        inside = (cx >= 0) & (cx < g.width) & (cy >= 0) & (cy < g.height)
        blocked = np.zeros(cx.shape, dtype=bool)
        blocked[inside] = g.state[cy[inside], cx[inside]] == BLOCKED
        stop = ~inside | blocked
        hit_any = stop.any(axis=1)
        first = np.where(hit_any, stop.argmax(axis=1), len(dists))
        ranges = np.where(
            blocked[np.arange(n), np.minimum(first, len(dists) - 1)] & hit_any,
            dists[np.minimum(first, len(dists) - 1)],
            np.inf,
        )
        seen = np.arange(len(dists))[None, :] < first[:, None]
        self.known[cy[seen & inside], cx[seen & inside]] = FREE
        hit = hit_any & blocked[np.arange(n), np.minimum(first, len(dists) - 1)]
        rows = np.flatnonzero(hit)
        self.known[cy[rows, first[rows]], cx[rows, first[rows]]] = BLOCKED
        here = self.cell()
        self.known[here[1], here[0]] = FREE
        return angles, ranges

    def scan(self, stamp: Any) -> Any:
        """The ``sensor_msgs/LaserScan`` of :meth:`cast`."""
        angles, ranges = self.cast()
        n = len(angles)
        d = self.d
        return dds.make(
            "sensor_msgs/msg/LaserScan",
            d,
            header=dds.make("std_msgs/msg/Header", d, stamp=stamp, frame_id="base_link"),
            angle_min=float(angles[0]),
            angle_max=float(angles[-1]),
            angle_increment=float(2 * math.pi / n),
            time_increment=0.0,
            scan_time=float(1.0 / self.o.scan_rate),
            range_min=float(self.res / 4),
            range_max=float(self.range),
            ranges=ranges.astype(np.float32),
            intensities=np.zeros(0, dtype=np.float32),
        )

    def run(self, stop: threading.Event | None = None, duration: float | None = None) -> None:
        """Step in real time until ``stop`` is set (or ``duration`` seconds pass)."""
        stop = stop or threading.Event()
        period = 1.0 / self.o.rate
        t0 = last = time.monotonic()
        while not stop.is_set() and (duration is None or last - t0 < duration):
            raise_unanswered()  # a stop whose interrupt a library lost
            stop.wait(max(0.0, last + period - time.monotonic()))  # the simulation's clock
            now = time.monotonic()
            self.step(min(now - last, 5 * period))
            last = now


__all__ = ["MAP_MODES", "RobotOptions", "RosRobot"]
