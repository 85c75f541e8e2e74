"""``dpp ros2``: a ROS 2 node that plans with any of our planners for a ROS 2 robot.

In: ``/map`` (``nav_msgs/OccupancyGrid``, the robot's knowledge: -1 unknown),
``/goal_pose`` (``geometry_msgs/PoseStamped``), the robot's pose from ``/tf`` and
``/tf_static`` (``map -> odom -> base_link``) or ``/odom``
(``nav_msgs/Odometry``), and ``/initialpose``
(``geometry_msgs/PoseWithCovarianceStamped``), which places the robot where no
``map -> odom`` transform is published (as AMCL would, once).  Out: ``/plan``
(``nav_msgs/Path``, planned each cycle), ``/cmd_vel`` (``geometry_msgs/Twist``
or ``TwistStamped``, with ``drive``), ``/dpp/markers``
(``visualization_msgs/MarkerArray``: the DETECTIVE RANGE, the OLD and SELECT
cells, the WAYPOINT) and the node's ``ros_discovery_info``.

The planning is the navigation package's: a
:class:`~dplusplus.navigation.navigator.Navigator` per goal, told of the map's
changed cells, deciding from the robot's cell each cycle; the plan is the path
its decision follows (:class:`~dplusplus.planners.base.SearchView`), from the
robot to the WAYPOINT or the goal.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..interrupts import raise_unanswered
from ..navigation.navigator import Navigator
from ..planners.base import Cell, Decision, Planner, ShowsSearch, Status
from ..planners.optimal import GridSearch
from ..planners.registry import make_planner
from ..planners.warmup import warm_up_for
from ..sensing.knowledge import Knowledge
from ..world.grid import BLOCKED, UNKNOWN, Grid
from . import convert, dds
from .participant import Participant

MAP_TYPE = "nav_msgs/msg/OccupancyGrid"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
INITIAL_TYPE = "geometry_msgs/msg/PoseWithCovarianceStamped"
TF_TYPE = "tf2_msgs/msg/TFMessage"
ODOM_TYPE = "nav_msgs/msg/Odometry"
PATH_TYPE = "nav_msgs/msg/Path"
TWIST_TYPE = "geometry_msgs/msg/Twist"
TWIST_STAMPED_TYPE = "geometry_msgs/msg/TwistStamped"
MARKERS_TYPE = "visualization_msgs/msg/MarkerArray"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"

#: Each topic the node uses, by its name before remapping.
TOPICS = {
    "map": MAP_TYPE,
    "goal_pose": POSE_TYPE,
    "initialpose": INITIAL_TYPE,
    "odom": ODOM_TYPE,
    "/tf": TF_TYPE,
    "/tf_static": TF_TYPE,
    "/clock": CLOCK_TYPE,
    "plan": PATH_TYPE,
    "cmd_vel": TWIST_TYPE,
    "dpp/markers": MARKERS_TYPE,
}

MARKERS_EVERY_S = 1.0

Pose2 = tuple[float, float, float]  # x, y (m), yaw (rad)


def compose(a: Pose2, b: Pose2) -> Pose2:
    """``a * b``: pose ``b`` given in frame ``a``, in ``a``'s parent frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2]


def inverse(a: Pose2) -> Pose2:
    """The inverse of the 2D pose ``a``: ``compose(a, inverse(a))`` is the identity."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return -c * a[0] - s * a[1], s * a[0] - c * a[1], -a[2]


def yaw_of(q: Any) -> float:
    """The yaw (rotation about z, rad) of a quaternion with fields ``x, y, z, w``."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def pose2(p: Any) -> Pose2:
    """The 2D pose of a ``geometry_msgs/Pose``."""
    return float(p.position.x), float(p.position.y), yaw_of(p.orientation)


def wrap(angle: float) -> float:
    """``angle`` in radians brought into ``[-pi, pi)``."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


@dataclass
class NodeOptions:
    """What ``dpp ros2`` plans with and how it drives.

    Attributes
    ----------
    planner, detective_range, connectivity, lookahead
        The planner (a name of :data:`~dplusplus.planners.registry.PLANNERS`) and its options.
    rate : float
        Planning cycles per second.
    drive : bool
        Publish ``/cmd_vel`` from the path follower.
    stamped : bool
        ``/cmd_vel`` as ``TwistStamped`` (ROS 2 Jazzy's nav2 default) instead of ``Twist``.
    max_speed, max_turn : float
        The follower's limits: m/s forward, rad/s turning.
    lookahead_m : float or None
        Within this distance of the next cell's centre the follower steers at the cell after
        it (default 0.3 cells).
    goal_tolerance : float or None
        The robot is at the goal within this many metres (default half a cell).
    map_frame, odom_frame, base_frame : str
        The frames of the map, of odometry and of the robot.
    use_sim_time : bool
        Stamp messages with ``/clock``'s time.
    """

    planner: str = "dpp"
    detective_range: int = 10
    connectivity: int = 8
    lookahead: int | None = None
    rate: float = 5.0
    drive: bool = False
    stamped: bool = False
    max_speed: float = 0.25
    max_turn: float = 1.0
    lookahead_m: float | None = None
    goal_tolerance: float | None = None
    map_frame: str = "map"
    odom_frame: str = "odom"
    base_frame: str = "base_link"
    use_sim_time: bool = False

    def check(self) -> None:
        """InputError for a value no node can take."""
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise InputError(f"--rate must be a positive number of cycles per second, got {self.rate!r}")
        for name in ("max_speed", "max_turn"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"--{name.replace('_', '-')} must be a positive number, got {value!r}")
        for name in ("lookahead_m", "goal_tolerance"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise InputError(f"--{name.replace('_', '-')} must be a positive number, got {value!r}")
        self.make_planner()

    def make_planner(self) -> Planner:
        """A new planner of these options."""
        return make_planner(
            self.planner,
            detective_range=self.detective_range,
            connectivity=self.connectivity,
            lookahead=self.lookahead,
        )


class PlanNode:
    """The planning node on a :class:`~.participant.Participant`.

    :meth:`spin_once` takes what arrived and plans when a cycle is due (or a new goal
    came); :meth:`run` does so until stopped.  Counts and the last plan are kept for
    observers (``plans``, ``cycles``, ``last_plan``, ``warnings``).
    """

    def __init__(
        self,
        participant: Participant,
        options: NodeOptions | None = None,
        *,
        warn: Callable[[str], None] | None = None,
    ) -> None:
        self.p = participant
        self.o = options or NodeOptions()
        self.o.check()
        warm_up_for(self.o.make_planner())  # the planner's kernels compiled before the first goal
        convert.path(Grid(np.zeros((2, 2), dtype=np.uint8)), [(0, 0), (1, 1)])  # the message classes too
        self._warn_out = warn or (lambda line: print(line, file=sys.stderr, flush=True))
        p = participant
        self.r_map = p.reader("map", MAP_TYPE, dds.LATCHED)
        self.r_goal = p.reader("goal_pose", POSE_TYPE)
        self.r_initial = p.reader("initialpose", INITIAL_TYPE)
        self.r_odom = p.reader("odom", ODOM_TYPE, dds.SENSOR)
        self.r_tf = p.reader("/tf", TF_TYPE, dds.QosSpec(reliable=False, depth=100))
        self.r_tf_static = p.reader("/tf_static", TF_TYPE, dds.QosSpec(transient_local=True, depth=100))
        self.r_clock = p.reader("/clock", CLOCK_TYPE, dds.SENSOR) if self.o.use_sim_time else None
        self.w_plan = p.writer("plan", PATH_TYPE)
        self.w_markers = p.writer("dpp/markers", MARKERS_TYPE)
        self.w_cmd = (
            p.writer("cmd_vel", TWIST_STAMPED_TYPE if self.o.stamped else TWIST_TYPE)
            if self.o.drive
            else None
        )
        self.grid: Grid | None = None
        self.knowledge: Knowledge | None = None
        self.navigator: Navigator | None = None
        self.goal: Cell | None = None
        self.goal_xy: tuple[float, float] | None = None
        self._tf: dict[str, tuple[str, Pose2]] = {}  # child -> (parent, pose in the parent)
        self._odom: Pose2 | None = None  # base in odom, from /odom
        self._map_odom: Pose2 | None = None  # from /initialpose, where no map -> odom is published
        self._fixed: Pose2 | None = None  # from /initialpose, where no odometry is either
        self._sim_ns: int | None = None
        self._old: np.ndarray | None = None
        self._warned: set[str] = set()
        self.reached = False
        self.cycles = 0
        self.plans = 0
        self.maps = 0
        self.goals = 0
        self.last_plan: list[Cell] | None = None
        self.warnings: list[str] = []
        self._next = 0.0
        self._search: GridSearch | None = None
        self._known: np.ndarray | None = None  # the known cells of the map, (k, 2)
        self._markers_next = 0.0

    # -- time and warnings ---------------------------------------------------------------
    def now_ns(self) -> int:
        """The node's clock: ``/clock``'s time with ``use_sim_time``, else the wall clock."""
        if self.o.use_sim_time:
            return self._sim_ns or 0
        return time.time_ns()

    def warn(self, key: str, text: str) -> None:
        """One warning line on stderr for ``key`` until :meth:`_clear_warning` (no repeats per cycle)."""
        if key in self._warned:
            return
        self._warned.add(key)
        line = f"dpp ros2: warning: {text}"
        self.warnings.append(line)
        self._warn_out(line)

    def _clear_warning(self, prefix: str) -> None:
        self._warned = {k for k in self._warned if not k.startswith(prefix)}

    # -- input ---------------------------------------------------------------------------
    def take(self) -> bool:
        """Take every message that arrived; whether a new goal or map came (plan at once)."""
        if self.r_clock is not None:
            for c in self.r_clock.take():
                self._sim_ns = int(c.clock.sec) * 1_000_000_000 + int(c.clock.nanosec)
        maps = self.r_map.take()
        if maps:
            self._on_map(maps[-1])
        for reader in (self.r_tf_static, self.r_tf):
            for msg in reader.take(256):
                for tr in msg.transforms:
                    t, q = tr.transform.translation, tr.transform.rotation
                    parent = tr.header.frame_id.lstrip("/")
                    self._tf[tr.child_frame_id.lstrip("/")] = (parent, (float(t.x), float(t.y), yaw_of(q)))
        for odom in self.r_odom.take():
            self._odom = pose2(odom.pose.pose)
        for initial in self.r_initial.take():
            self._on_initial(initial)
        goals = self.r_goal.take()
        if goals:
            self._on_goal(goals[-1])
        return bool(goals) or bool(maps)

    def _lookup(self, target: str, source: str) -> Pose2 | None:
        """Frame ``source``'s pose in frame ``target`` from the transforms received."""
        chain: Pose2 = (0.0, 0.0, 0.0)
        frame = source
        for _ in range(16):  # a tree's depth; a loop of frames stops here
            if frame == target:
                return chain
            link = self._tf.get(frame)
            if link is None:
                return None
            parent, rel = link
            chain = compose(rel, chain)
            frame = parent
        return None

    def _odom_base(self) -> Pose2 | None:
        """The robot in the odometry frame: ``/tf``'s ``odom -> base_link``, else ``/odom``."""
        found = self._lookup(self.o.odom_frame, self.o.base_frame)
        return found if found is not None else self._odom

    def robot_pose(self) -> Pose2 | None:
        """The robot in the map frame, or None while nothing gives it."""
        direct = self._lookup(self.o.map_frame, self.o.base_frame)
        if direct is not None:
            return direct
        odom = self._odom_base()
        if odom is not None:
            map_odom = self._lookup(self.o.map_frame, self.o.odom_frame) or self._map_odom
            return compose(map_odom or (0.0, 0.0, 0.0), odom)
        return self._fixed

    def _on_initial(self, msg: Any) -> None:
        if not self._in_map_frame(msg.header.frame_id, "/initialpose"):
            return
        at = pose2(msg.pose.pose)
        odom = self._odom_base()
        if odom is not None:
            self._map_odom = compose(at, inverse(odom))
        else:
            self._fixed = at

    def _in_map_frame(self, frame: str, topic: str) -> bool:
        frame = frame.lstrip("/")
        if frame in ("", self.o.map_frame):
            return True
        self.warn(f"frame:{topic}:{frame}", f"{topic} in frame {frame!r}, not {self.o.map_frame!r}: ignored")
        return False

    def _on_map(self, msg: Any) -> None:
        try:
            grid = convert.grid_from_occupancy(msg, name="map")
        except InputError as exc:
            self.warn("map:bad", f"/map ignored: {exc}")
            return
        self._clear_warning("map:")
        self.maps += 1
        old = self.grid
        same = (
            old is not None
            and self.knowledge is not None
            and old.state.shape == grid.state.shape
            and old.resolution == grid.resolution
            and old.origin == grid.origin
        )
        self.grid = grid
        if same and self.knowledge is not None:
            xs, ys = changed_cells(self.knowledge.state, grid.state)
            if len(xs):
                changed = self.knowledge.record(xs, ys, grid.state[ys, xs])
                if self.navigator is not None:
                    self.navigator.learn(changed)
                self._known = None
            return
        # a new map, or one of another size or place: the planning starts over on it
        # (the knowledge is a copy: the grid stays the map as received)
        self.knowledge = Knowledge.given(grid.state.copy())
        self._known = None
        self.navigator = None
        self._old = None
        if self.goal_xy is not None:
            self._set_goal(*self.goal_xy)

    def _list_known(self) -> np.ndarray:
        """The known cells, (k, 2) (x, y), that every new goal's first decision is told of:
        listed at the first goal on a map, not at every goal (nor as the map comes in)."""
        assert self.knowledge is not None
        width = self.knowledge.state.shape[1]
        flat = np.flatnonzero(self.knowledge.state != UNKNOWN)  # far faster than argwhere
        cells = np.empty((len(flat), 2), dtype=np.int64)
        np.remainder(flat, width, out=cells[:, 0])
        np.floor_divide(flat, width, out=cells[:, 1])
        return cells

    def _on_goal(self, msg: Any) -> None:
        if not self._in_map_frame(msg.header.frame_id, "/goal_pose"):
            return
        self.goals += 1
        self._clear_warning("goal:")
        self.reached = False
        self._set_goal(float(msg.pose.position.x), float(msg.pose.position.y))

    def _set_goal(self, x: float, y: float) -> None:
        self.goal_xy = (x, y)
        self.navigator = None
        self.goal = None
        grid = self.grid
        if grid is None:
            self.warn("goal:nomap", f"goal ({x:.2f}, {y:.2f}) m: no /map yet; planning once one comes")
            return
        cell = self._cell(x, y)
        if cell is None:
            self.warn("goal:off", f"goal ({x:.2f}, {y:.2f}) m is off the map: no plan")
            return
        if grid.state[cell[1], cell[0]] == BLOCKED:
            self.warn(
                "goal:wall", f"goal ({x:.2f}, {y:.2f}) m is in a wall (cell {cell[0]}, {cell[1]}): no plan"
            )
            return
        self.goal = cell

    def _cell(self, x: float, y: float) -> Cell | None:
        grid = self.grid
        assert grid is not None
        point = type("P", (), {"x": x, "y": y})
        cx, cy = convert.cell_of_pose(grid, point)
        if not (0 <= cx < grid.width and 0 <= cy < grid.height):
            return None
        return int(cx), int(cy)

    # -- planning ------------------------------------------------------------------------
    def cycle(self) -> Decision | None:
        """One planning cycle: decide from the robot's cell, publish the plan and the markers."""
        self.cycles += 1
        grid, goal, knowledge = self.grid, self.goal, self.knowledge
        pose = self.robot_pose()
        if grid is None or goal is None or knowledge is None:
            self._stop()
            return None
        if pose is None:
            self.warn("pose:none", "no robot pose yet (/tf, /odom or /initialpose): no plan")
            self._stop()
            return None
        self._clear_warning("pose:none")
        here = self._cell(pose[0], pose[1])
        if here is None or grid.state[here[1], here[0]] == BLOCKED:
            where = "off the map" if here is None else "in a wall"
            self.warn("pose:bad", f"the robot ({pose[0]:.2f}, {pose[1]:.2f}) m is {where}: no plan")
            self._stop()
            return None
        self._clear_warning("pose:bad")
        if self.reached or self._at_goal(pose):
            self.reached = True
            self._stop()
            return None
        nav = self.navigator
        if nav is None:
            planner = self.o.make_planner()
            if self._known is None:
                self._known = self._list_known()
            nav = self.navigator = Navigator(planner, knowledge, goal, here, known_cells=self._known)
            nav.start(here)
            self._old = None
        if here == goal:
            cells = [here]
            decision = Decision(move=None, status=Status.WAIT)
        else:
            plan_map, changed = nav.perceive(np.empty((0, 2), dtype=np.int64), here)
            decision = nav.decide(plan_map, here, changed)
            if decision.status == Status.UNREACHABLE:
                self.warn("goal:unreachable", "the goal cannot be reached on the map: no plan")
                self._stop()
                return decision
            found = self._path(here, plan_map, decision)
            if found is None:
                self._stop()
                return decision
            cells = found
        stamp = self.now_ns()
        self.w_plan.write(convert.path(grid, cells, stamp, self.o.map_frame))
        self.plans += 1
        self.last_plan = cells
        now = time.monotonic()
        if now >= self._markers_next:  # at most once a second: a big OLD set is slow to send
            self._markers_next = now + MARKERS_EVERY_S
            self.w_markers.write(self._markers(grid, decision, stamp))
        if self.w_cmd is not None:
            self._drive(grid, pose, cells, stamp)
        return decision

    def _path(self, here: Cell, plan_map: np.ndarray, decision: Decision) -> list[Cell] | None:
        """The path the decision follows: the planner's own (D++ shows it), else the shortest
        one on what the robot knows to where the planner steers (its WAYPOINT or the goal),
        as the recordings draw it."""
        nav = self.navigator
        planner = nav.planner if nav is not None else None
        if isinstance(planner, ShowsSearch):
            view = planner.last_search(here, decision)
            if view is not None and view.path is not None and len(view.path):
                return [(int(x), int(y)) for x, y in np.asarray(view.path).reshape(-1, 2)]
        if decision.move is None:
            return None
        target = decision.waypoint or self.goal or decision.move
        if self._search is None or self._search.connectivity != self.o.connectivity:
            self._search = GridSearch("astar", connectivity=self.o.connectivity, allow_unknown=True)
        found, _ = self._search.search(plan_map, here, target)
        if found is None or len(found) < 2:
            return [here, decision.move]
        return [(int(x), int(y)) for x, y in found]

    def _at_goal(self, pose: Pose2) -> bool:
        grid = self.grid
        if grid is None or self.goal is None:
            return False
        gx, gy = convert.with_geometry(grid).cell_to_world(*self.goal)
        res = float(grid.resolution or 1.0)
        tolerance = self.o.goal_tolerance if self.o.goal_tolerance is not None else res / 2
        return math.hypot(pose[0] - gx, pose[1] - gy) <= tolerance

    # -- driving -------------------------------------------------------------------------
    def _drive(self, grid: Grid, pose: Pose2, cells: list[Cell], stamp: int) -> None:
        """Steer along the plan: towards the centre of the next cell, turning first when off.

        The plan starts at the robot's cell, so the segment from the robot to the next
        cell's centre stays in those two cells (and, for a diagonal step, in the two
        corner cells, which the planners keep free): it never cuts a wall.  Once near that
        centre, the one after it is the target.
        """
        xs, ys = convert.centres(grid, np.asarray(cells, dtype=np.int64))
        res = float(grid.resolution or 1.0)
        near = self.o.lookahead_m if self.o.lookahead_m is not None else 0.3 * res
        i = min(1, len(cells) - 1)
        if i + 1 < len(cells) and math.hypot(xs[i] - pose[0], ys[i] - pose[1]) < near:
            i += 1
        tx, ty = float(xs[i]), float(ys[i])
        err = wrap(math.atan2(ty - pose[1], tx - pose[0]) - pose[2])
        gx, gy = convert.with_geometry(grid).cell_to_world(*cells[-1])
        to_end = math.hypot(gx - pose[0], gy - pose[1])
        if abs(err) > math.radians(35):
            v, w = 0.0, math.copysign(self.o.max_turn, err)
        else:
            # at most half a cell a cycle, whatever the cell size: the next cycle corrects it
            v = min(self.o.max_speed, 0.5 * res * self.o.rate, 1.5 * to_end + 0.2 * res) * math.cos(err)
            w = max(-self.o.max_turn, min(self.o.max_turn, 2.5 * err))
        self._send_twist(v, w, stamp)

    def _send_twist(self, v: float, w: float, stamp: int) -> None:
        if self.w_cmd is None:
            return
        d = self.p.distro
        twist = dds.make(
            TWIST_TYPE,
            d,
            linear=dds.make("geometry_msgs/msg/Vector3", d, x=float(v)),
            angular=dds.make("geometry_msgs/msg/Vector3", d, z=float(w)),
        )
        if self.o.stamped:
            head = dds.make(
                "std_msgs/msg/Header",
                d,
                stamp=dds.make("builtin_interfaces/msg/Time", d, sec=stamp // 10**9, nanosec=stamp % 10**9),
                frame_id=self.o.base_frame,
            )
            self.w_cmd.write(dds.make(TWIST_STAMPED_TYPE, d, header=head, twist=twist))
        else:
            self.w_cmd.write(twist)

    def _stop(self) -> None:
        self._send_twist(0.0, 0.0, self.now_ns())

    # -- markers -------------------------------------------------------------------------
    def _markers(self, grid: Grid, decision: Decision, stamp: int) -> Any:
        d = self.p.distro
        res = float(grid.resolution or 1.0)
        frame = self.o.map_frame
        markers: list[Any] = []

        def marker(
            ns: str, mid: int, kind: int, pts: list[Any], rgba: tuple[float, ...], scale: float
        ) -> None:
            r, g, b, a = rgba
            markers.append(
                dds.make(
                    "visualization_msgs/msg/Marker",
                    d,
                    header=convert.header(stamp, frame),
                    ns=ns,
                    id=mid,
                    type=kind,
                    action=0 if pts else 2,  # ADD, else DELETE
                    pose=dds.make(
                        "geometry_msgs/msg/Pose",
                        d,
                        orientation=dds.make("geometry_msgs/msg/Quaternion", d, w=1.0),
                    ),
                    scale=dds.make("geometry_msgs/msg/Vector3", d, x=scale, y=scale, z=0.01),
                    color=dds.make("std_msgs/msg/ColorRGBA", d, r=r, g=g, b=b, a=a),
                    points=pts,
                )
            )

        def cells_of(mask: np.ndarray | None) -> np.ndarray:
            if mask is None:
                return np.empty((0, 2), dtype=np.int64)
            ys, xs = np.nonzero(mask)
            return np.column_stack([xs, ys])

        planner = self.navigator.planner if self.navigator is not None else None
        old = None if planner is None else planner.old_mask
        old = None if old is None or np.shape(old) != grid.state.shape else np.asarray(old, dtype=bool)
        select = None
        if old is not None:
            select = old if self._old is None else old & ~self._old
            self._old = old.copy()
        # CUBE_LIST 6, SPHERE_LIST 7, LINE_STRIP 4
        marker("old", 1, 6, convert.points(grid, cells_of(old), 0.002), (0.55, 0.55, 0.55, 0.6), res)
        marker("select", 2, 6, convert.points(grid, cells_of(select), 0.004), (1.0, 0.85, 0.1, 0.8), res)
        wp = decision.waypoint
        marker(
            "waypoint",
            3,
            7,
            convert.points(grid, np.asarray([wp] if wp else [], dtype=np.int64).reshape(-1, 2), 0.01),
            (1.0, 0.5, 0.0, 1.0),
            res,
        )
        window = self._window(decision)
        pts: list[Any] = []
        if window is not None:
            x0, y0, x1, y1 = window
            ox, oy = (convert.with_geometry(grid).origin or (0.0, 0.0, 0.0))[:2]
            left, right = ox + x0 * res, ox + (x1 + 1) * res
            bottom, top = oy + (grid.height - 1 - y1) * res, oy + (grid.height - y0) * res
            corners = [(left, bottom), (right, bottom), (right, top), (left, top), (left, bottom)]
            pts = [dds.make("geometry_msgs/msg/Point", d, x=a, y=b, z=0.01) for a, b in corners]
        marker("detective_range", 4, 4, pts, (0.2, 0.6, 1.0, 1.0), res / 10)
        return dds.make(MARKERS_TYPE, d, markers=markers)

    def _window(self, decision: Decision) -> tuple[int, int, int, int] | None:
        nav = self.navigator
        if nav is None or not isinstance(nav.planner, ShowsSearch):
            return None
        view = nav.planner.last_search(nav.decided_at, decision)
        return None if view is None else view.window

    # -- running -------------------------------------------------------------------------
    def spin_once(self) -> bool:
        """Take what arrived; plan if a cycle is due or a goal came.  Whether it planned."""
        news = self.take()
        now = time.monotonic()
        if news or now >= self._next:
            self._next = now + 1.0 / self.o.rate
            self.cycle()
            return True
        return False

    def run(self, stop: threading.Event | None = None, duration: float | None = None) -> None:
        """Spin until ``stop`` is set (or ``duration`` seconds pass); the robot is stopped at the end."""
        stop = stop or threading.Event()
        end = None if duration is None else time.monotonic() + duration
        waitset = self._waitset()
        try:
            while not stop.is_set() and (end is None or time.monotonic() < end):
                raise_unanswered()  # a stop whose interrupt a library lost (a kernel's loading)
                self.spin_once()
                # wake at the next cycle, or as soon as a goal or a map arrives
                left = max(0.0, min(self._next - time.monotonic(), 0.05))
                waitset(left)
        finally:
            self._stop()

    def _waitset(self) -> Callable[[float], None]:
        core = dds._cyclone("cyclonedds.core")
        util = dds._cyclone("cyclonedds.util")
        ws = core.WaitSet(self.p.dp)
        for reader in (self.r_goal, self.r_map):
            ws.attach(
                core.ReadCondition(
                    reader.entity, core.SampleState.NotRead | core.ViewState.Any | core.InstanceState.Any
                )
            )

        def wait(seconds: float) -> None:
            ws.wait(util.duration(seconds=seconds))

        return wait


def changed_cells(old: np.ndarray, new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cells (xs, ys) where two maps of one shape differ.

    A SLAM node sends its whole map for a few changed cells: the rows are compared
    eight cells at a time, and only the words that differ are looked into.
    """
    w = old.shape[1]
    if w % 8 or not (old.flags.c_contiguous and new.flags.c_contiguous):
        ys, xs = np.nonzero(old != new)
        return xs, ys
    words = np.flatnonzero(old.view(np.uint64) != new.view(np.uint64))
    if not len(words):
        empty = np.empty(0, dtype=np.int64)
        return empty, empty
    flat = (words[:, None] * 8 + np.arange(8)).reshape(-1)
    flat = flat[old.reshape(-1)[flat] != new.reshape(-1)[flat]]
    return flat % w, flat // w


__all__ = ["TOPICS", "NodeOptions", "PlanNode", "changed_cells", "compose", "inverse"]
