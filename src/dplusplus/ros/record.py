"""Recordings of a run: an MCAP file of ROS 2 messages, and reading it back.

:class:`Recorder` is an observer (:mod:`dplusplus.navigation.frames`): give it
to ``navigate(..., observers=[rec])``, ``Simulator`` or ``drive`` and it writes
one group of messages per frame.  The file is a single ROS 2 MCAP file
(profile ``ros2``, schemas ``ros2msg`` as rosbag2 writes them, messages
``cdr``), which Foxglove, Lichtblick, Rerun and ``ros2 bag`` open.
docs/recordings.md lists the topics.  :func:`read_frames` reads it back, one
dict per frame, for replay.

The file is written as ``RUN.partial.mcap`` beside ``RUN.mcap`` and renamed to
that name by :meth:`Recorder.finish` (summary and footer written), which the
context manager calls on any exit, an exception or Ctrl-C included: an old
``RUN.mcap`` is replaced only by a finished recording.  A run that fails before
its first frame (a bad start cell, a port that does not open) leaves no file and
the old one as it was.  Messages go out in chunks as they come, each written
whole to the operating system: a run killed midway (``kill -9``) or a disk that
fills leaves ``RUN.partial.mcap`` readable up to its last whole chunk, which
:func:`read_frames` reads, warning that it was cut off
(:class:`~dplusplus.outputs.CutOffWarning`).
"""

from __future__ import annotations

import contextlib
import json
import math
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING, Any, Self, cast

import numpy as np

from ..errors import InputError
from ..extras import MissingExtraError
from ..navigation.tiles import MAX_LIST_CELLS, apply_evidence, evidence_tiles
from ..outputs import CutOffWarning
from ..planners.base import Status
from ..world.grid import BLOCKED, FREE, Grid
from . import convert
from .messages import deserialize, make, msgdef, require, serialize, typestore

if TYPE_CHECKING:
    from ..navigation.control import SimView
    from ..navigation.frames import Frame

#: Topic -> message type, in the order they are written each frame.
TOPICS: dict[str, str] = {
    "/map_true": "nav_msgs/msg/OccupancyGrid",
    "/map": "nav_msgs/msg/OccupancyGrid",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/robot_pose": "geometry_msgs/msg/PoseStamped",
    "/trajectory": "nav_msgs/msg/Path",
    "/plan": "nav_msgs/msg/Path",
    "/dpp/old": "nav_msgs/msg/OccupancyGrid",
    "/dpp/markers": "visualization_msgs/msg/MarkerArray",
    "/dpp/cycle": "std_msgs/msg/String",
}
#: A body that knows the robot's true pose beside its estimate (``navigate --robot physics``):
#: both, each frame, off the cell's centre as they are (``/robot_pose`` is the robot's cell).
POSE_TOPICS: dict[str, str] = {
    "/dpp/true_pose": "geometry_msgs/msg/PoseStamped",
    "/dpp/estimate": "geometry_msgs/msg/PoseStamped",
}
#: Each IR beam's readings go to ``/ir/<beam name>`` as ``sensor_msgs/msg/Range``.
RANGE_TOPIC = "/ir/{}"
RANGE_TYPE = "sensor_msgs/msg/Range"
ROBOT_FRAME = "base_link"
#: Nominal cone drawn for an IR beam (the model's beam is a ray).
IR_FIELD_OF_VIEW_RAD = math.radians(5.0)
#: Frames at the same simulated time (a cycle time of 0) are spread this far apart.
MIN_STEP_NS = 1_000_000
_CHUNK_BYTES = 256 * 1024  # small chunks: what a killed run had recorded is mostly on disk
#: Above this many cells a map goes out at most every ``cells // MAP_CELLS_PER_FRAME``
#: frames (and at the end), so a big map's messages do not grow the file by a map a cycle.
MAP_CELLS_PER_FRAME = 256 * 256
#: The same for ``/trajectory`` and ``/plan``, in poses: long paths are not sent whole every cycle.
PATH_POSES_PER_FRAME = 250
#: The bytes an MCAP file starts and ends with.
MCAP0_MAGIC = b"\x89MCAP0\r\n"
_LATCHED = ("/map_true", "/map", "/tf_static", "/dpp/old")


def _qos(latched: bool) -> str:
    """rosbag2's ``offered_qos_profiles`` (its integer form, which every ROS 2 release reads)."""
    import yaml

    never = {"sec": 2147483647, "nsec": 4294967295}
    profile = {
        "history": 3,
        "depth": 0,
        "reliability": 1,
        "durability": 1 if latched else 2,
        "deadline": never,
        "lifespan": never,
        "liveliness": 1,
        "liveliness_lease_duration": never,
        "avoid_ros_namespace_conventions": False,
    }
    dumped: str = yaml.safe_dump([profile], sort_keys=False)
    return dumped.strip()


#: Every message type a recording writes, nested ones included.
_WRITTEN_TYPES = (
    "geometry_msgs/msg/Point",
    "geometry_msgs/msg/Pose",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/Quaternion",
    "geometry_msgs/msg/Transform",
    "geometry_msgs/msg/TransformStamped",
    "nav_msgs/msg/MapMetaData",
    "nav_msgs/msg/OccupancyGrid",
    "nav_msgs/msg/Path",
    "sensor_msgs/msg/Range",
    "std_msgs/msg/ColorRGBA",
    "std_msgs/msg/Header",
    "std_msgs/msg/String",
    "tf2_msgs/msg/TFMessage",
    "visualization_msgs/msg/Marker",
    "visualization_msgs/msg/MarkerArray",
)


class Recorder:
    """An observer that writes a run to ``path`` as a ROS 2 MCAP file.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.mcap`` file; ``RUN.partial.mcap`` is created beside it at once, and
        renamed to ``path`` when the recording is finished.
    true_map : bool
        Write the simulator's true map once on ``/map_true`` (``False`` for
        ``dpp drive``, whose host has none).
    resolution : float, optional
        Metres per cell.  Default: the map's own (a ROS map), else the IR
        sensor's cell size, else :data:`~dplusplus.world.rosmap.DEFAULT_RESOLUTION`.
    plan : bool
        Write ``/plan``: the shortest path from the robot to the goal on its
        knowledge, unknown cells counted free (A*, computed here: planners
        keep no whole path; on a big map, or for a plan of more than
        :data:`PATH_POSES_PER_FRAME` cells, it is computed again only every few frames).

    Raises
    ------
    MissingExtraError
        If the ``record`` extra is missing; before anything runs.
    InputError
        If the file cannot be created (missing folder, not writable); before anything runs.
        A write that fails later (a full disk) stops the recording, not the run:
        :attr:`failure` says why, and :meth:`finish` raises it as an
        :class:`~dplusplus.outputs.OutputError`.
    """

    def __init__(
        self, path: str | Path, *, true_map: bool = True, resolution: float | None = None, plan: bool = True
    ) -> None:
        writer_mod = require("mcap.writer")
        store = typestore()
        # rosbags compiles a type's (de)serialiser on its first use, by exec of a string; a
        # Ctrl-C or SIGTERM inside that exec makes CPython end the process by SIGINT even once
        # the run has caught it and ended "interrupted" (exit 130): compile them all here.
        for typename in _WRITTEN_TYPES:
            store.get_msgdef(typename)
        from ..outputs import AtomicFile, partial_path

        self.path = Path(path)
        self.partial = partial_path(self.path)
        self._out = AtomicFile(self.path, "--record", temp=self.partial)
        #: Why the recording stopped before the run's end (a failed write), or None.
        self.failure: str | None = None
        from .. import __version__

        try:
            self._writer = writer_mod.Writer(
                cast("IO[bytes]", self._out.file),
                chunk_size=_CHUNK_BYTES,
                compression=writer_mod.CompressionType.ZSTD,
            )
            self._writer.start(profile="ros2", library=f"dplusplus-{__version__}")
        except OSError as exc:  # a disk already full: refused before the run, no file left
            self._out.abort()
            raise self._out.error(exc) from None
        self.true_map, self.resolution, self.plan = true_map, resolution, plan
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._t0 = time.time_ns()
        self._last_ns: int | None = None
        self._geo: Grid | None = None
        self._beams: tuple[Any, ...] | None = None
        self._search: Any = None
        self._path: list[tuple[int, int]] | None = None
        self._old: np.ndarray | None = None
        self._last: dict[str, Any] | None = None
        self._sim: Any = None
        self._stale: set[str] = set()  # topics whose content changed since they were sent
        self._sent_at: dict[str, int] = {}  # topic -> the frame it was last sent in
        self._trajectory_len = 0
        self._plan_dirty = True  # the knowledge changed since the plan was made
        self._evidence_sent = False  # the whole evidence went out in a cycle's evidence_tiles
        self.frames = 0
        self.finished = False

    # -- writing ----------------------------------------------------------------------
    def _channel(self, topic: str, typename: str) -> int:
        channel = self._channels.get(topic)
        if channel is None:
            schema = self._schemas.get(typename)
            if schema is None:
                schema = self._writer.register_schema(
                    name=typename, encoding="ros2msg", data=msgdef(typename).encode()
                )
                self._schemas[typename] = schema
            channel = self._writer.register_channel(
                topic=topic,
                message_encoding="cdr",
                schema_id=schema,
                metadata={"offered_qos_profiles": _qos(topic in _LATCHED)},
            )
            self._channels[topic] = channel
        return channel

    def _write(self, topic: str, message: Any, ns: int) -> None:
        self._writer.add_message(
            channel_id=self._channel(topic, message.__msgtype__),
            log_time=ns,
            publish_time=ns,
            data=serialize(message),
        )

    def _stamp(self, t: float) -> int:
        ns = self._t0 + round(t * 1e9)
        if self._last_ns is not None:
            ns = max(ns, self._last_ns + MIN_STEP_NS)
        self._last_ns = ns
        return ns

    # -- one frame ----------------------------------------------------------------------
    def __call__(self, sim: SimView, frame: Frame) -> None:
        if self.finished or self.failure is not None:
            return
        try:
            self._record(sim, frame)
        except OSError as exc:  # a full disk: the run goes on, the recording stops here
            self._fail(exc)

    def _fail(self, exc: OSError) -> None:
        self.failure = str(self._out.error(exc, f"; what was recorded is in {self.partial.name}, cut off"))
        self._out.abort(keep=True)

    def _record(self, sim: SimView, frame: Frame) -> None:
        ns = self._stamp(frame.t)
        if self._geo is None:
            self._geo = convert.with_geometry(sim.grid, self.resolution or _sensor_resolution(sim))
            truth = sim.true_state() if self.true_map else None
            if truth is not None:
                self._write("/map_true", convert.occupancy_grid(self._geo, state=truth, stamp_ns=ns), ns)
        geo = self._geo
        self._sim = sim
        if frame.index == 0 or len(frame.changed):
            self._stale.add("/map")
            self._plan_dirty = True
        if len(sim.trajectory) != self._trajectory_len:
            self._trajectory_len = len(sim.trajectory)
            self._stale.add("/trajectory")
        final = frame.status != "running"
        self._flush_grids(frame.index, final, ns)
        # No reading before the first cycle (and dpp drive learns the robot's rangers then).
        ranges = self._ranges(sim, geo, ns) if frame.index else None
        robot_pose = convert.pose(geo, frame.robot, frame.heading_deg)
        self._write(
            "/tf",
            make(
                "tf2_msgs/msg/TFMessage", transforms=[_transform(convert.FRAME, ROBOT_FRAME, robot_pose, ns)]
            ),
            ns,
        )
        self._write(
            "/robot_pose",
            make("geometry_msgs/msg/PoseStamped", header=convert.header(ns), pose=robot_pose),
            ns,
        )
        if "/trajectory" in self._stale and self._due(
            "/trajectory", len(sim.trajectory), PATH_POSES_PER_FRAME, frame.index, final
        ):
            self._send("/trajectory", frame.index, ns)
        # A search over the whole map: as often as the map itself on a big one
        if self.plan and self._due(
            "/plan",
            max(
                len(self._path or ()) * MAP_CELLS_PER_FRAME // PATH_POSES_PER_FRAME, sim.knowledge.state.size
            ),
            MAP_CELLS_PER_FRAME,
            frame.index,
            final,
        ):
            self._write("/plan", convert.path(geo, self._plan(sim, frame) or [], ns), ns)
            self._sent_at["/plan"] = frame.index
        if frame.true_pose is not None and frame.estimate is not None:
            for topic, (x, y, heading) in zip(POSE_TOPICS, (frame.true_pose, frame.estimate), strict=True):
                pose = convert.pose_at(geo, x, y, heading)
                self._write(
                    topic, make("geometry_msgs/msg/PoseStamped", header=convert.header(ns), pose=pose), ns
                )
        select = self._select(sim, frame, ns)
        decision = frame.decision
        info = {
            "index": frame.index,
            "t": frame.t,
            "status": frame.status,
            "robot": list(frame.robot),
            "heading_deg": frame.heading_deg,
            "goal": list(frame.goal),
            "waypoint": list(decision.waypoint) if decision and decision.waypoint else None,
            "range_used": int(decision.range_used) if decision else 0,
            "compute_s": frame.compute_s,
            "closed": int(decision.closed) if decision else 0,
            "steps": frame.steps,
            "length": frame.length,
            "objects": [list(o) for o in frame.objects],
            "changed": frame.changed.tolist(),
            "select": select,
            "ranges": ranges,
            "width": geo.width,
            "height": geo.height,
            "resolution": geo.resolution,
            "origin": list(geo.origin or (0.0, 0.0, 0.0)),
            "algo": sim.planner.name,
            **self._evidence(sim, frame),
            "true_pose": _pose(frame.true_pose),
            "estimate": _pose(frame.estimate),
        }
        self._write("/dpp/markers", self._markers(sim, frame, info, ns), ns)
        self._write("/dpp/cycle", make("std_msgs/msg/String", data=json.dumps(info, allow_nan=False)), ns)
        self._last = info
        self.frames += 1

    def _evidence(self, sim: SimView, frame: Frame) -> dict[str, Any]:
        """The cycle's ``evidence`` (the cells whose level changed; ``None``: the body keeps
        none) and, the first time and for a change too large for a list, ``evidence_tiles``:
        the whole picture as the monitor's ``tiles``."""
        changed = frame.evidence
        if changed is None:
            self._evidence_sent = False
            return {"evidence": None}
        if not self._evidence_sent or len(changed) > MAX_LIST_CELLS:
            whole = sim.evidence()
            if whole is not None:
                self._evidence_sent = True
                return {"evidence": [], "evidence_tiles": evidence_tiles(whole)}
        return {"evidence": changed.tolist()}

    def _ranges(self, sim: SimView, geo: Grid, ns: int) -> list[dict[str, Any]] | None:
        sensor = sim.sensor
        beams: tuple[Any, ...] | None = getattr(sensor, "beams", None)
        readings = getattr(sensor, "last_ranges_cm", None)
        if beams is None or readings is None:
            return None
        if beams is not self._beams:  # the sensor's mounting, once (again if the host learns it)
            self._beams = beams
            self._write(
                "/tf_static",
                make(
                    "tf2_msgs/msg/TFMessage",
                    transforms=[
                        _transform(
                            ROBOT_FRAME,
                            f"ir_{b.name}",
                            make("geometry_msgs/msg/Pose", orientation=convert.quaternion(b.angle_deg)),
                            ns,
                        )
                        for b in beams
                    ],
                ),
                ns,
            )
        out = []
        for beam, cm in zip(beams, readings):
            # REP 117: +inf is "nothing within range"; NaN is no usable reading.
            metres = cm / 100.0 if math.isfinite(cm) else (math.inf if cm > 0 else math.nan)
            self._write(
                RANGE_TOPIC.format(beam.name),
                make(
                    RANGE_TYPE,
                    header=convert.header(ns, f"ir_{beam.name}"),
                    radiation_type=1,
                    field_of_view=IR_FIELD_OF_VIEW_RAD,
                    min_range=beam.min_cm / 100.0,
                    max_range=beam.max_cm / 100.0,
                    range=metres,
                ),
                ns,
            )
            out.append(
                {"name": beam.name, "angle_deg": beam.angle_deg, "cm": cm if math.isfinite(cm) else None}
            )
        return out

    def _plan(self, sim: SimView, frame: Frame) -> list[tuple[int, int]] | None:
        here = frame.robot
        if here == frame.goal:
            self._path = [here]
            return self._path
        path = self._path
        if path is not None and not self._plan_dirty and here in path:
            self._path = path[path.index(here) :]  # still clear: the knowledge did not change
            return self._path
        if self._search is None:
            from ..planners.optimal import GridSearch

            self._search = GridSearch("astar", connectivity=sim.connectivity, allow_unknown=True)
        found, _ = self._search.search(sim.knowledge.state, here, frame.goal)
        self._plan_dirty = False
        self._path = None if found is None else [(int(x), int(y)) for x, y in found]
        return self._path

    def _select(self, sim: SimView, frame: Frame, ns: int) -> list[list[int]]:
        """The cells that turned OLD this cycle (the SELECT list of a D++ cycle); the OLD
        cells go to ``/dpp/old`` when they change."""
        old = sim.planner.old_mask
        if old is None:
            return []
        old = np.asarray(old, dtype=bool)
        if old.shape != sim.knowledge.state.shape:  # frame 0 comes before the planner's reset
            old = np.zeros(sim.knowledge.state.shape, dtype=bool)
        before = self._old
        new = old if before is None else old & ~before
        if before is None or new.any():
            self._old = old.copy()
            self._stale.add("/dpp/old")
        if "/dpp/old" in self._stale and self._due(
            "/dpp/old", old.size, MAP_CELLS_PER_FRAME, frame.index, frame.status != "running"
        ):
            self._send("/dpp/old", frame.index, ns)
        if before is None:
            return []
        rows = np.flatnonzero(new.any(axis=1))  # the rows first: most of a big map has none
        if not len(rows):
            return []
        ys, xs = np.nonzero(new[rows[0] : rows[-1] + 1])
        cells: list[list[int]] = np.column_stack([xs, ys + rows[0]]).tolist()
        return cells

    # -- the messages that grow with the map or the run ------------------------------------
    def _flush_grids(self, index: int, final: bool, ns: int) -> None:
        sim = self._sim
        if "/map" in self._stale and self._due(
            "/map", sim.knowledge.state.size, MAP_CELLS_PER_FRAME, index, final
        ):
            self._send("/map", index, ns)

    def _due(self, topic: str, size: int, per_frame: int, index: int, final: bool) -> bool:
        """Whether a changed message of ``size`` units goes out in frame ``index``."""
        every = max(1, size // per_frame)
        return final or index - self._sent_at.get(topic, -every) >= every

    def _send(self, topic: str, index: int, ns: int) -> None:
        sim, geo = self._sim, self._geo
        assert geo is not None
        if topic == "/map":
            message = convert.occupancy_grid(geo, state=sim.knowledge.state, stamp_ns=ns)
        elif topic == "/dpp/old":
            assert self._old is not None
            message = convert.occupancy_grid(
                geo, state=np.where(self._old, BLOCKED, FREE).astype(np.uint8), stamp_ns=ns
            )
        else:
            message = convert.path(geo, sim.trajectory, ns)
        self._write(topic, message, ns)
        self._stale.discard(topic)
        self._sent_at[topic] = index

    def _markers(self, sim: SimView, frame: Frame, info: dict[str, Any], ns: int) -> Any:
        geo = self._geo
        assert geo is not None
        res = float(geo.resolution or 1.0)
        markers = []

        def cells(
            ns_name: str, mid: int, cells: list[Any], rgba: tuple[float, ...], z: float, kind: int = 6
        ) -> None:
            pts = convert.points(geo, np.asarray(cells, dtype=np.int64), z)
            markers.append(
                _marker(ns_name, mid, kind, pts, rgba, (res, res, 0.01), ns, action=0 if pts else 2)
            )

        cells("select", 1, info["select"], (1.0, 0.85, 0.1, 0.8), 0.004)
        cells("objects", 2, [tuple(o) for o in frame.objects], (0.9, 0.1, 0.1, 0.9), 0.006)
        wp = info["waypoint"]
        cells("waypoint", 3, [tuple(wp)] if wp else [], (1.0, 0.5, 0.0, 1.0), 0.01, kind=7)
        cells("goal", 4, [frame.goal], (0.1, 0.8, 0.2, 1.0), 0.01, kind=7)
        if frame.window is not None:  # the window the decision actually searched, its outline
            x0, y0, x1, y1 = frame.window
            ox, oy = (geo.origin or (0.0, 0.0, 0.0))[:2]
            left, right = ox + x0 * res, ox + (x1 + 1) * res
            bottom, top = oy + (geo.height - 1 - y1) * res, oy + (geo.height - y0) * res
            corners = [(left, bottom), (right, bottom), (right, top), (left, top), (left, bottom)]
            pts = [make("geometry_msgs/msg/Point", x=a, y=b, z=0.01) for a, b in corners]
            markers.append(_marker("window", 5, 4, pts, (0.2, 0.6, 1.0, 1.0), (res / 10, 0, 0), ns))
        else:
            markers.append(_marker("window", 5, 4, [], (0, 0, 0, 0), (0, 0, 0), ns, action=2))
        ms = "-" if frame.compute_s is None else f"{frame.compute_s * 1e3:.3f} ms"
        text = f"{frame.status} | step {frame.steps} | R {info['range_used']} | {ms}"
        tx, ty = geo.cell_to_world(*frame.robot)
        label = _marker("info", 6, 9, [], (1.0, 1.0, 1.0, 1.0), (0, 0, res), ns, text=text)
        label.pose.position.x, label.pose.position.y, label.pose.position.z = tx, ty, 2 * res
        markers.append(label)
        return make("visualization_msgs/msg/MarkerArray", markers=markers)

    # -- the end ------------------------------------------------------------------------
    def finish(self, status: str | None = None) -> None:
        """Finish the file; idempotent.

        ``status``: how the run ended.  When it is not the last frame's
        (``link_lost``, ``interrupted``, ``error``), one more ``/dpp/cycle``
        message repeats the last frame with that status and ``"end": true``.
        """
        if self.finished:
            return
        self.finished = True
        if self.failure is not None:
            self._raise_failure()
        try:
            last = self._last
            ns = self._last_ns or self._t0
            for topic in sorted(self._stale):  # what a big map's or a long run's end left unsent
                self._send(topic, last["index"] if last else 0, ns)
            if status is not None and last is not None and last["status"] != str(status):
                end: dict[str, Any] = dict(
                    last,
                    index=last["index"] + 1,
                    status=str(status),
                    end=True,
                    changed=[],
                    select=[],
                    compute_s=None,
                    closed=0,
                )
                ns = (self._last_ns or self._t0) + MIN_STEP_NS
                self._write(
                    "/dpp/cycle", make("std_msgs/msg/String", data=json.dumps(end, allow_nan=False)), ns
                )
            self._writer.finish()
        except OSError as exc:
            self._fail(exc)
            self._raise_failure()
        except BaseException:
            self._out.abort(keep=True)
            raise
        self._out.commit()

    def _raise_failure(self) -> None:
        from ..outputs import OutputError

        raise OutputError(self.failure)

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if kind is None:
            self.finish()
            return
        if not self.frames:  # it failed before its start (a bad map, a missing port): no file
            self.finished = True
            self._out.abort()
            return
        from ..outputs import OutputError

        with contextlib.suppress(OutputError):  # the exception under way is the one to tell
            self.finish(Status.INTERRUPTED if issubclass(kind, KeyboardInterrupt) else "error")


def _pose(p: tuple[float, float, float] | None) -> list[float] | None:
    """A pose in cells for the cycle's JSON (a tenth of a millimetre on 30 cm cells)."""
    return None if p is None else [round(float(v), 4) for v in p]


def _sensor_resolution(sim: SimView) -> float | None:
    cell_cm = getattr(sim.sensor, "cell_cm", None)
    return float(cell_cm) / 100.0 if cell_cm else None


def _transform(parent: str, child: str, pose: Any, ns: int) -> Any:
    p, q = pose.position, pose.orientation
    return make(
        "geometry_msgs/msg/TransformStamped",
        header=convert.header(ns, parent),
        child_frame_id=child,
        transform=make(
            "geometry_msgs/msg/Transform",
            translation=make("geometry_msgs/msg/Vector3", x=p.x, y=p.y, z=p.z),
            rotation=make("geometry_msgs/msg/Quaternion", x=q.x, y=q.y, z=q.z, w=q.w),
        ),
    )


def _marker(
    ns_name: str,
    mid: int,
    kind: int,
    points: list[Any],
    rgba: tuple[float, ...],
    scale: tuple[float, float, float],
    ns: int,
    action: int = 0,
    text: str = "",
) -> Any:
    r, g, b, a = (float(v) for v in rgba)
    return make(
        "visualization_msgs/msg/Marker",
        header=convert.header(ns),
        ns=ns_name,
        id=mid,
        type=kind,
        action=action,
        pose=make("geometry_msgs/msg/Pose", orientation=make("geometry_msgs/msg/Quaternion", w=1.0)),
        scale=make("geometry_msgs/msg/Vector3", x=float(scale[0]), y=float(scale[1]), z=float(scale[2])),
        color=make("std_msgs/msg/ColorRGBA", r=r, g=g, b=b, a=a),
        points=points,
        text=text,
    )


# -- reading --------------------------------------------------------------------------
def read_frames(path: str | Path) -> Iterator[dict[str, Any]]:
    """The frames of a recording, in order, one dict per recorded cycle.

    Read with the ``mcap`` reader; the ROS messages are decoded with
    ``rosbags`` and converted back with :mod:`dplusplus.ros.convert`.

    Parameters
    ----------
    path : str or pathlib.Path
        A file written by :class:`Recorder` (``--record RUN.mcap``).

    Yields
    ------
    dict
        ``index`` (int)
            0 for the start, then one per cycle.
        ``t`` (float)
            The run's clock, s (simulated; for ``dpp drive``, the time its actions took).
        ``status`` (str)
            ``"running"``, or the run's end (``"reached"``, ``"unreachable"``,
            ``"stuck"``, ``"step_limit"``, ``"link_lost"``, and for a run
            stopped by an error or Ctrl-C ``"error"`` / ``"interrupted"``).
        ``end`` (bool)
            True only for a last dict added because the run ended without a
            cycle (link lost, an error): it repeats the last frame's state.
        ``robot``, ``goal`` ([x, y])
            Cells (from ``/robot_pose``; the goal from ``/dpp/cycle``).
        ``heading_deg`` (float)
            Degrees counter-clockwise from east (0 for a point robot).
        ``path`` (list of [x, y] or None)
            ``/plan``: the shortest path from the robot to the goal on its
            knowledge (on a big map or a long plan, that of a frame or a few
            before); ``None`` when there is
            none (or it was not recorded).
        ``trajectory`` (list of [x, y])
            The cells visited so far, start first (``/trajectory``).
        ``knowledge`` (list of lists of int)
            The robot's knowledge, ``knowledge[y][x]`` in FREE (0) / BLOCKED
            (1) / UNKNOWN (2) (from ``/map`` and the changed cells).  The same
            list object is given again while the knowledge does not change:
            copy it before changing it (``old`` and ``true_map`` likewise).
        ``changed`` (list of [x, y, value])
            Knowledge cells changed since the previous frame.
        ``true_map`` (list of lists of int or None)
            The true map (``/map_true``), ``None`` for ``dpp drive``.
        ``old``, ``select`` (list of [x, y])
            The planner's OLD cells; the cells that turned OLD this cycle
            (D++'s SELECT list).
        ``waypoint`` ([x, y] or None)
            The cell the planner steered towards.
        ``range_used`` (int)
            Its search window half-width after any widening (0: no window).
        ``compute_s`` (float or None)
            The planner's time for this decision, s (``None`` at the start).
        ``closed`` (int)
            Cells its searches closed this cycle.
        ``steps`` (int), ``length`` (float)
            Moves so far; trajectory length so far, cells (octile).
        ``objects`` (list of [x, y])
            Moving objects' cells.
        ``ranges`` (list of dict or None)
            IR readings ``{"name", "angle_deg", "cm"}`` (``cm`` None: no
            reading); ``None`` when the sensor is not an IR sensor.
        ``width``, ``height`` (int), ``resolution`` (float), ``origin`` ([x, y, yaw])
            The map's size and its placement in metres.
        ``algo`` (str)
            The planner's name.
        ``evidence`` (list of [x, y, level] or None)
            The cells whose occupancy evidence level (tenths of log-odds, -15..40) changed
            since the previous frame; ``None`` when the body keeps no evidence (a simulation
            without a host), and in recordings made before it was recorded.
        ``evidence_levels`` (list of lists of int or None)
            The whole evidence so far, ``evidence_levels[y][x]`` (the same list again while
            it does not change, as ``knowledge``), or ``None``.
        ``true_pose``, ``estimate`` ([x, y, heading_deg] or None)
            The robot's true pose and its own estimate, in cells (continuous), when the
            body knew both (``navigate --robot physics``), else ``None``.

    Warns
    -----
    dplusplus.outputs.CutOffWarning
        If the file was cut off (no footer: its run was killed, or its disk filled,
        e.g. a ``RUN.partial.mcap``): its frames up to its last whole chunk are
        given, then this warning says how many.

    Raises
    ------
    InputError
        If the file is missing or is not a recording.
    MissingExtraError
        If the ``record`` extra is missing.
    """
    reader_mod = require("mcap.reader")
    path = Path(path)
    try:
        stream = open(path, "rb")  # noqa: SIM115 - the with below closes it
    except OSError as exc:
        raise InputError(f"cannot read the recording {path}: {exc.strerror or exc}") from None
    with stream:
        if not _finished(stream):
            yield from _cut_off(reader_mod.NonSeekingReader(stream), path)
            return
        try:
            reader = reader_mod.make_reader(stream)
            messages = reader.iter_messages(log_time_order=False)
            yield from _frames(messages)
        except (InputError, MissingExtraError):
            raise
        except Exception as exc:  # noqa: BLE001 - the mcap reader and the decoders raise many types
            raise InputError(f"{path}: not a readable recording ({type(exc).__name__}: {exc})") from None


def _finished(stream: IO[bytes]) -> bool:
    """Whether a file ends as a finished MCAP does (its footer, then the magic)."""
    try:
        stream.seek(0, 2)
        size = stream.tell()
        if size < 2 * len(MCAP0_MAGIC):
            return size == 0  # an empty file: the reader says what is wrong
        stream.seek(size - len(MCAP0_MAGIC))
        end = stream.read(len(MCAP0_MAGIC))
        stream.seek(0)
    except OSError:  # not seekable (a pipe): read it as it comes
        return False
    return bool(end == MCAP0_MAGIC)


def _cut_off(reader: Any, path: Path) -> Iterator[dict[str, Any]]:
    """The frames of a recording that has no end, as far as its last whole chunk."""
    frames = 0
    try:
        for frame in _frames(reader.iter_messages(log_time_order=False)):
            frames += 1
            yield frame
    except (InputError, MissingExtraError):
        raise
    except Exception as exc:  # noqa: BLE001 - a record cut in two: the reader's EndOfFile and kin
        if frames == 0 and not isinstance(exc, _cut_errors()):
            raise InputError(f"{path}: not a readable recording ({type(exc).__name__}: {exc})") from None
    warn_cut_off(path, frames, stacklevel=3)


def warn_cut_off(path: str | Path, frames: int, stacklevel: int = 2) -> None:
    """Say (a :class:`~dplusplus.outputs.CutOffWarning`) that the recording at ``path`` was
    cut off and how many of its frames were read."""
    warnings.warn(
        f"{path} was cut off (its run was killed or its disk filled): "
        f"read up to its last whole chunk, {frames} frames",
        CutOffWarning,
        stacklevel=stacklevel,
    )


def is_cut_off(stream: IO[bytes]) -> bool:
    """Whether the recording open in ``stream`` has no end (no footer): its run was killed,
    or its disk filled.  The stream is left at its start."""
    return not _finished(stream)


class CutOffReader:
    """Reads a recording that has no end as far as its last whole chunk, as mcap's readers
    are read: :meth:`iter_messages` (in the file's order, which is the run's)."""

    def __init__(self, stream: IO[bytes]) -> None:
        self._stream = stream

    def iter_messages(
        self,
        log_time_order: bool = True,  # the file's order is the log time's
        starting_at: int | None = None,
        ending_before: int | None = None,
    ) -> Iterator[tuple[Any, Any, Any]]:
        """The messages logged at ``starting_at`` (ns) or later and before ``ending_before``."""
        reader_mod = require("mcap.reader")
        self._stream.seek(0)
        reader = reader_mod.NonSeekingReader(self._stream)
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                t = int(message.log_time)
                if starting_at is not None and t < starting_at:
                    continue
                if ending_before is not None and t >= ending_before:
                    return
                yield schema, channel, message
        except _cut_errors():
            return


def _cut_errors() -> tuple[type[BaseException], ...]:
    from mcap.exceptions import EndOfFile

    return (EndOfFile, EOFError)


def _frames(messages: Iterator[tuple[Any, Any, Any]]) -> Iterator[dict[str, Any]]:
    # /map, /dpp/old and /trajectory may skip frames on a big map or a long run; the cycle's
    # JSON (its changed cells, its SELECT cells) and its pose fill in between, exactly.
    known: np.ndarray | None = None
    known_list: list[Any] | None = None
    true_map: list[Any] | None = None
    geo: Grid | None = None
    robot: list[int] | None = None
    trajectory: list[list[int]] = []
    plan: list[list[int]] | None = None
    old: np.ndarray | None = None
    old_list: list[Any] | None = None
    levels: np.ndarray | None = None
    levels_list: list[Any] | None = None
    for schema, channel, message in messages:
        topic = channel.topic
        if topic in ("/map", "/map_true"):
            grid = convert.grid_from_occupancy(deserialize(message.data, schema.name))
            geo = grid
            if topic == "/map":
                known, known_list = grid.state.copy(), None
            else:
                true_map = grid.state.tolist()
        elif geo is None:
            continue
        elif topic == "/robot_pose":
            robot = list(convert.cell_of_pose(geo, deserialize(message.data, schema.name).pose))
        elif topic == "/trajectory":
            trajectory = [list(c) for c in convert.cells_of_path(geo, deserialize(message.data, schema.name))]
        elif topic == "/plan":
            cells = convert.cells_of_path(geo, deserialize(message.data, schema.name))
            plan = [list(c) for c in cells] or None
        elif topic == "/dpp/old":
            old = convert.grid_from_occupancy(deserialize(message.data, schema.name)).state == BLOCKED
            old_list = None
        elif topic == "/dpp/cycle":
            info = json.loads(deserialize(message.data, schema.name).data)
            if known is not None and info["changed"]:
                changed = np.asarray(info["changed"], dtype=np.int64)
                known[changed[:, 1], changed[:, 0]] = changed[:, 2]
                known_list = None
            if old is not None and info["select"]:
                select = np.asarray(info["select"], dtype=np.int64)
                old[select[:, 1], select[:, 0]] = True
                old_list = None
            levels, fresh = apply_evidence(levels, info)
            if fresh:
                levels_list = None
            if known is not None and known_list is None:
                known_list = known.tolist()
            if levels is not None and levels_list is None:
                levels_list = levels.tolist()
            if old_list is None:
                old_list = [] if old is None else np.argwhere(old)[:, ::-1].tolist()
            here = robot if robot is not None else info["robot"]
            if not trajectory or trajectory[-1] != here:
                trajectory.append(list(here))
            info.setdefault("end", False)
            info.setdefault("evidence", None)
            info.setdefault("true_pose", None)
            info.setdefault("estimate", None)
            info.update(
                evidence_levels=levels_list,
                robot=here,
                path=plan,
                trajectory=list(trajectory),
                knowledge=known_list,
                true_map=true_map,
                old=old_list,
            )
            yield info


__all__ = [
    "POSE_TOPICS",
    "RANGE_TOPIC",
    "TOPICS",
    "CutOffReader",
    "Recorder",
    "is_cut_off",
    "read_frames",
    "warn_cut_off",
]
