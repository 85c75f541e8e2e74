"""Our grid, cells and headings <-> ROS 2 messages (no ROS install needed).

The ROS map convention, as map_server and nav2 use it (one copy of it:
:func:`dplusplus.world.rosmap.message_rows` for the rows,
:meth:`dplusplus.world.grid.Grid.cell_to_world` for the metres):

* a ``nav_msgs/OccupancyGrid``'s cell ``(0, 0)`` is the map's **lower-left**
  cell, its lower-left corner at ``info.origin``; rows go up (+y).  Our cell
  ``(x, y)`` counts rows down from the top, so message row ``height - 1 - y``
  holds our row ``y``;
* ``info.resolution`` is metres per cell: the map's own (a ROS map's YAML),
  else :data:`~dplusplus.world.rosmap.DEFAULT_RESOLUTION`;
* a cell's position is its centre in metres, in the map frame (``"map"``);
* values: FREE -> 0, BLOCKED -> 100, UNKNOWN -> -1 (any other value reads
  back as nav2's static layer reads it: >= 100 blocked, else free);
* a heading (degrees counter-clockwise from east, the way our motion models
  give it) is the yaw about +z: north (up the picture, -y in cells) is +y in
  metres, 90 degrees.

The message objects are ``rosbags``' (:mod:`.messages`); the functions that
read messages (:func:`grid_from_occupancy`, :func:`cell_of_pose`,
:func:`cells_of_path`, :func:`heading_of`) only read attributes, so they take
rclpy's or ``mcap_ros2``'s decoded messages as well.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from ..errors import InputError
from ..planners.base import Cell
from ..world.grid import Grid
from ..world.rosmap import DEFAULT_RESOLUTION, message_rows, occupancy_to_state, state_to_occupancy
from .messages import make, typestore

FRAME = "map"


def _types() -> dict[str, Any]:
    types: dict[str, Any] = typestore().types  # the message classes, for the messages made many at a time
    return types


def with_geometry(
    grid: Grid, resolution: float | None = None, origin: tuple[float, float, float] | None = None
) -> Grid:
    """``grid`` with a resolution and an origin: the given ones, else its own, else the defaults.

    The cells are shared, not copied; a grid that has both is returned as it is.
    """
    if resolution is None and origin is None and grid.resolution is not None and grid.origin is not None:
        return grid
    res = resolution if resolution is not None else grid.resolution
    res = DEFAULT_RESOLUTION if res is None else float(res)
    if not (math.isfinite(res) and res > 0):
        raise InputError(f"resolution must be a positive number of metres, got {res!r}")
    org = origin if origin is not None else (grid.origin or (0.0, 0.0, 0.0))
    ox, oy, yaw = (float(v) for v in org)
    return dataclasses.replace(grid, resolution=res, origin=(ox, oy, yaw))


def time_msg(ns: int) -> Any:
    """``builtin_interfaces/Time`` for a time in nanoseconds."""
    return make("builtin_interfaces/msg/Time", sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def header(ns: int, frame_id: str = FRAME) -> Any:
    """A ``std_msgs/Header`` stamped ``ns`` nanoseconds, in frame ``frame_id``."""
    return make("std_msgs/msg/Header", stamp=time_msg(ns), frame_id=frame_id)


def quaternion(yaw_deg: float) -> Any:
    """The rotation by ``yaw_deg`` about +z."""
    half = math.radians(yaw_deg) / 2.0
    return _types()["geometry_msgs/msg/Quaternion"](0.0, 0.0, math.sin(half), math.cos(half))


def heading_of(q: Any) -> float:
    """The yaw of a quaternion, degrees in ``[0, 360)``."""
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return math.degrees(yaw) % 360.0


# -- maps --------------------------------------------------------------------------
def occupancy_grid(
    grid: Grid, *, state: np.ndarray | None = None, stamp_ns: int = 0, frame_id: str = FRAME
) -> Any:
    """``nav_msgs/OccupancyGrid`` of ``grid`` (or of ``state``, cells of its size, e.g. a knowledge map).

    ``grid``'s resolution and origin place it (:func:`with_geometry` gives
    them to a map that has none).
    """
    geo = with_geometry(grid)
    cells = grid.state if state is None else np.asarray(state)
    if cells.shape != (grid.height, grid.width):
        raise InputError(f"state is {cells.shape[1]}x{cells.shape[0]}, the map {grid.width}x{grid.height}")
    ox, oy, yaw = geo.origin or (0.0, 0.0, 0.0)
    origin = make(
        "geometry_msgs/msg/Pose",
        position=make("geometry_msgs/msg/Point", x=ox, y=oy, z=0.0),
        orientation=quaternion(math.degrees(yaw)),
    )
    info = make(
        "nav_msgs/msg/MapMetaData",
        map_load_time=time_msg(stamp_ns),
        resolution=float(geo.resolution or DEFAULT_RESOLUTION),
        width=grid.width,
        height=grid.height,
        origin=origin,
    )
    # the lookup of the flipped rows writes the message's cells in one pass, contiguous
    data = state_to_occupancy(message_rows(cells)).reshape(-1)
    return make("nav_msgs/msg/OccupancyGrid", header=header(stamp_ns, frame_id), info=info, data=data)


def grid_from_occupancy(msg: Any, name: str = "") -> Grid:
    """Our :class:`Grid` of an ``OccupancyGrid`` message, with its resolution and origin.

    ``meta["occupancy"]`` keeps the message's values in our orientation (row
    0 = top), as :func:`~dplusplus.world.rosmap.read_ros_map` does (a view of
    the message's data, not a copy).

    Raises
    ------
    InputError
        If the data does not hold ``width * height`` values.
    """
    w, h = int(msg.info.width), int(msg.info.height)
    data = np.asarray(msg.data, dtype=np.int8)
    if w < 1 or h < 1 or data.size != w * h:
        raise InputError(f"an OccupancyGrid of {w}x{h} cells holds {data.size} values")
    occupancy = message_rows(data.reshape(h, w))  # a view: the lookup below makes the one copy
    p = msg.info.origin.position
    yaw = math.radians(heading_of(msg.info.origin.orientation))
    yaw = yaw - 2 * math.pi if yaw > math.pi else yaw
    return Grid(
        occupancy_to_state(occupancy),
        resolution=float(msg.info.resolution),
        origin=(float(p.x), float(p.y), yaw),
        name=name,
        meta={"format": "ros-msg", "occupancy": occupancy},
    )


# -- poses and paths -----------------------------------------------------------------
def centres(grid: Grid, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres in metres of ``(k, 2)`` cells (x, y): :meth:`Grid.cell_to_world`, all at once."""
    cells = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
    xs, ys = with_geometry(grid).cell_to_world(cells[:, 0], cells[:, 1])  # type: ignore[arg-type]
    return np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)


def points(grid: Grid, cells: np.ndarray, z: float = 0.0) -> list[Any]:
    """``geometry_msgs/Point`` at the centre of each cell (a marker's points)."""
    point = _types()["geometry_msgs/msg/Point"]
    xs, ys = centres(grid, cells)
    return [point(x, y, z) for x, y in zip(xs.tolist(), ys.tolist())]


def pose(grid: Grid, cell: Cell, heading_deg: float = 0.0) -> Any:
    """``geometry_msgs/Pose`` at the centre of ``cell``, facing ``heading_deg``."""
    x, y = with_geometry(grid).cell_to_world(int(cell[0]), int(cell[1]))
    t = _types()
    return t["geometry_msgs/msg/Pose"](t["geometry_msgs/msg/Point"](x, y, 0.0), quaternion(heading_deg))


def pose_at(grid: Grid, x: float, y: float, heading_deg: float = 0.0) -> Any:
    """``geometry_msgs/Pose`` at a point in cells (continuous: cell (x, y)'s centre is at
    ``(x + 0.5, y + 0.5)``, rows counted down), facing ``heading_deg``: :func:`pose` off the centre."""
    geo = with_geometry(grid)
    ox, oy = (geo.origin or (0.0, 0.0, 0.0))[:2]
    res = float(geo.resolution or DEFAULT_RESOLUTION)
    t = _types()
    point = t["geometry_msgs/msg/Point"](ox + x * res, oy + (grid.height - y) * res, 0.0)
    return t["geometry_msgs/msg/Pose"](point, quaternion(heading_deg))


def pose_stamped(
    grid: Grid, cell: Cell, heading_deg: float = 0.0, stamp_ns: int = 0, frame_id: str = FRAME
) -> Any:
    """``geometry_msgs/PoseStamped`` of :func:`pose`."""
    return make(
        "geometry_msgs/msg/PoseStamped", header=header(stamp_ns, frame_id), pose=pose(grid, cell, heading_deg)
    )


def cell_of_pose(grid: Grid, p: Any) -> Cell:
    """The cell a ``Pose`` (or a ``Point``) lies in; the inverse of :func:`pose`."""
    geo = with_geometry(grid)
    point = getattr(p, "position", p)
    ox, oy = (geo.origin or (0.0, 0.0, 0.0))[:2]
    res = float(geo.resolution or DEFAULT_RESOLUTION)
    col = math.floor((float(point.x) - ox) / res)
    row_up = math.floor((float(point.y) - oy) / res)
    return col, grid.height - 1 - row_up


def path(grid: Grid, cells: Iterable[Cell] | np.ndarray, stamp_ns: int = 0, frame_id: str = FRAME) -> Any:
    """``nav_msgs/Path`` through the centres of ``cells``; each pose faces the next cell
    (the last one as the step before it)."""
    t = _types()
    point, pose_t, stamped = (
        t["geometry_msgs/msg/Point"],
        t["geometry_msgs/msg/Pose"],
        t["geometry_msgs/msg/PoseStamped"],
    )
    c = np.asarray(cells if isinstance(cells, np.ndarray) else list(cells), dtype=np.int64).reshape(-1, 2)
    head = header(stamp_ns, frame_id)  # one header object for every pose: they share the stamp
    if not len(c):
        return make("nav_msgs/msg/Path", header=head, poses=[])
    step = np.diff(c, axis=0)
    step = np.vstack([step, step[-1:]]) if len(step) else np.zeros((1, 2), dtype=np.int64)
    yaws = np.degrees(np.arctan2(-step[:, 1], step[:, 0])) % 360.0
    xs, ys = centres(grid, c)
    quats: dict[float, Any] = {}
    poses = []
    for x, y, yaw in zip(xs.tolist(), ys.tolist(), yaws.tolist()):
        q = quats.get(yaw)
        if q is None:
            q = quats[yaw] = quaternion(yaw)
        poses.append(stamped(head, pose_t(point(x, y, 0.0), q)))
    return make("nav_msgs/msg/Path", header=head, poses=poses)


def cells_of_path(grid: Grid, msg: Any) -> list[Cell]:
    """The cells of a ``nav_msgs/Path``; the inverse of :func:`path`."""
    return [cell_of_pose(grid, p.pose) for p in msg.poses]


__all__ = [
    "FRAME",
    "cell_of_pose",
    "cells_of_path",
    "centres",
    "grid_from_occupancy",
    "header",
    "heading_of",
    "occupancy_grid",
    "path",
    "points",
    "pose",
    "pose_at",
    "pose_stamped",
    "quaternion",
    "time_msg",
    "with_geometry",
]
