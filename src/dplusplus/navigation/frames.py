"""Snapshots of a run, one per control cycle, for live monitors and recordings.

A :class:`~dplusplus.navigation.loop.Navigation` given ``observers`` calls
each of them with a :class:`Frame` once after its set-up (``index`` 0, before
the planner's clock starts) and once after every control cycle, whatever the
body (``dpp navigate``, the ``dpp drive`` host, a body in process).  A frame carries what
changed since the previous one; the whole state (the true map, the knowledge,
the planner's OLD cells) stays readable on the run's read-only
:class:`~dplusplus.navigation.control.SimView` the observer is given.  Observers
change nothing: a change (a monitor's click) goes into the view's ``controls``,
which the loop carries out between cycles (:mod:`dplusplus.navigation.control`).
Observers run outside the planner's timed decision.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..planners.base import Cell, Decision, ShowsSearch
from ..sensing.ir import IRSensor
from ..sensing.occupancy import L_BUMP, L_MIN

if TYPE_CHECKING:
    from .body import Pose
    from .control import SimView
    from .loop import Navigation


@dataclass(frozen=True, kw_only=True)
class Frame:
    """The run after one control cycle.

    Attributes
    ----------
    index : int
        0 for the start, then one more per cycle.
    t : float
        The simulated clock, s.
    status : str
        ``"running"``, or the run's final status once it has ended.
    robot : (x, y)
        The robot's cell.
    heading_deg : float
        Its heading, degrees counter-clockwise from east (0 for a point robot).
    goal : (x, y)
        The goal cell.
    decision : Decision or None
        This cycle's decision (move, status, waypoint, range used, cells closed);
        ``None`` for the start.
    compute_s : float or None
        The planner's time for this cycle's decision, s.
    changed : numpy.ndarray
        ``(k, 3)`` int64 rows ``x, y, value``: knowledge cells changed since the
        previous frame, with their new FREE / BLOCKED / UNKNOWN value (none in
        frame 0: read ``sim.knowledge.state`` whole there).
    objects : tuple of (x, y)
        Cells of the moving objects.
    steps : int
        Cells moved so far.
    length : float
        Length of the trajectory so far, cells (octile).
    path : numpy.ndarray or None
        ``(n, 2)`` cells of the path this cycle's decision follows, from the
        cell it was made at (planners that show one: D++).
    window : (x0, y0, x1, y1) or None
        The window of the decision's last search (D++'s DETECTIVE RANGE).
    select : numpy.ndarray or None
        ``(k, 2)`` cells of D++'s SELECT list: the NEW cells that search closed.
    beams : tuple of (angle_deg, length, hit)
        Range sensors (IR) after this cycle: each beam's direction (degrees
        counter-clockwise from east), its reading in cells (its maximum range
        when nothing was within it, its minimum range when it gave no reading)
        and whether it reported an obstacle.
    evidence : numpy.ndarray or None
        ``(k, 3)`` int64 rows ``x, y, level``: the cells whose occupancy evidence
        changed since the previous frame, each with its new :func:`evidence_levels`
        level (tenths of log-odds, :data:`EVIDENCE_LOW` .. :data:`EVIDENCE_HIGH`);
        none in frame 0 (read ``sim.evidence()`` whole there).  ``None`` for a body
        that keeps no evidence (a simulation without a host).
    true_pose, estimate : (x, y, heading_deg) or None
        The robot's true pose and its own estimate of it, in cells (continuous: cell
        (x, y)'s centre is at ``(x + 0.5, y + 0.5)``) and degrees counter-clockwise from
        east (:data:`~dplusplus.navigation.body.Pose`), both or neither: only a body that
        knows both gives them (:class:`~dplusplus.navigation.body.KnowsPose`, a simulated
        body on wheels), else ``None``.
    """

    index: int
    t: float
    status: str
    robot: Cell
    heading_deg: float
    goal: Cell
    decision: Decision | None
    compute_s: float | None
    changed: np.ndarray
    objects: tuple[Cell, ...]
    steps: int
    length: float
    path: np.ndarray | None = None
    window: tuple[int, int, int, int] | None = None
    select: np.ndarray | None = None
    beams: tuple[tuple[float, float, bool], ...] = ()
    evidence: np.ndarray | None = None
    true_pose: Pose | None = None
    estimate: Pose | None = None


#: The range of an evidence level: the occupancy grid's clamps, in tenths of log-odds.
EVIDENCE_LOW = round(10 * L_MIN)
EVIDENCE_HIGH = round(10 * L_BUMP)


def evidence_levels(log_odds: np.ndarray) -> np.ndarray:
    """Log-odds of occupancy as small levels, tenths of log-odds rounded, ``int8`` in
    :data:`EVIDENCE_LOW` .. :data:`EVIDENCE_HIGH`: fine enough for a grey level, a byte a cell."""
    tenths = np.rint(np.asarray(log_odds, dtype=np.float32) * np.float32(10))
    levels: np.ndarray = np.clip(tenths, EVIDENCE_LOW, EVIDENCE_HIGH).astype(np.int8)
    return levels


#: An observer is called with the run's read-only view and its newest frame.
Observer = Callable[["SimView", Frame], None]

_NO_CELLS = np.zeros((0, 2), dtype=np.int64)


class FrameMaker:
    """Collects the knowledge changes of a run between frames and builds each :class:`Frame`."""

    def __init__(self) -> None:
        self.index = 0
        self._changed: list[np.ndarray] = []
        self._length = 0.0
        self._seen = 1  # trajectory cells already counted in the length
        self._old: np.ndarray | None = None  # the OLD cells at the previous frame
        self._evidence: np.ndarray | None = None  # the evidence levels at the previous frame
        self._log_odds: np.ndarray | None = None  # and the log-odds they were made from

    def forget_old(self) -> None:
        """The planner was reset: every cell is NEW again."""
        self._old = None

    def note(self, changed: np.ndarray) -> None:
        """Cells ``(k, 2)`` whose knowledge changed (any order, repeats allowed)."""
        if len(changed):
            self._changed.append(np.asarray(changed, dtype=np.int64).reshape(-1, 2))

    def make(self, sim: Navigation, decision: Decision | None, compute_s: float | None) -> Frame:
        """The frame of the cycle just run: the cells changed since the last frame, the pose, the path so far.

        Parameters
        ----------
        sim : Navigation
            The loop, read after the cycle.
        decision : Decision or None
            The cycle's decision (None: no decision this cycle); the planner's search view
            is added when it shows one.
        compute_s : float or None
            The decision's compute time, s.

        Returns
        -------
        Frame
            The frame; the changed cells gathered since the last one are cleared.
        """
        from ..world.moves import path_length

        cells = np.concatenate(self._changed) if self._changed else _NO_CELLS
        self._changed = []
        if len(cells):
            cells = np.unique(cells, axis=0)
        values = sim.knowledge.state[cells[:, 1], cells[:, 0]].astype(np.int64)
        traj = sim.trajectory
        if len(traj) > self._seen:
            self._length += float(path_length(np.asarray(traj[self._seen - 1 :])))
            self._seen = len(traj)
        view = None
        if decision is not None and isinstance(sim.planner, ShowsSearch):
            view = sim.planner.last_search(sim.decided_at, decision)
        select = None
        if view is not None and view.closed is not None:
            old = sim.planner.old_mask
            if old is not None:
                # SELECT = the NEW cells the search closed: NEW at the previous frame
                select = view.closed
                if self._old is not None:
                    select = select[~self._old[select[:, 1], select[:, 0]]]
                self._old = old.copy()
        frame = Frame(
            index=self.index,
            t=float(sim.t),
            status="running" if sim.status is None else str(sim.status),
            robot=(int(sim.here[0]), int(sim.here[1])),
            heading_deg=float(sim.motion.heading_deg),
            goal=sim.goal,
            decision=decision,
            compute_s=compute_s,
            changed=np.column_stack([cells, values]),
            objects=sim.body.objects(),
            steps=len(traj) - 1,
            length=self._length,
            path=view.path if view is not None else None,
            window=view.window if view is not None else None,
            select=select,
            beams=_beams(sim),
            evidence=self._evidence_changes(sim),
            **_poses(sim),
        )
        self.index += 1
        return frame

    def _evidence_changes(self, sim: Navigation) -> np.ndarray | None:
        """The cells whose evidence level changed since the previous frame, with their level."""
        ev = sim.view.evidence()
        if ev is None:
            self._evidence = self._log_odds = None
            return None
        if self._evidence is None or self._log_odds is None or self._evidence.shape != ev.shape:
            # the first: observers read it whole from the view
            self._log_odds, self._evidence = ev.copy(), evidence_levels(ev)
            return np.zeros((0, 3), dtype=np.int64)
        # compare the floats, quantise only the cells that moved: one pass over a large map
        ys, xs = np.divmod(np.flatnonzero(ev != self._log_odds), ev.shape[1])
        now = ev[ys, xs]
        self._log_odds[ys, xs] = now
        levels = evidence_levels(now)
        moved = levels != self._evidence[ys, xs]
        ys, xs, levels = ys[moved], xs[moved], levels[moved]
        self._evidence[ys, xs] = levels
        return np.column_stack([xs, ys, levels]).astype(np.int64)


def _poses(sim: Navigation) -> dict[str, Pose]:
    """The frame's ``true_pose`` and ``estimate``, as plain floats, when the body knows both."""
    both = sim.view.poses()
    if both is None:
        return {}
    true, est = (tuple(float(v) for v in p) for p in both)
    return {"true_pose": (true[0], true[1], true[2]), "estimate": (est[0], est[1], est[2])}


def _beams(sim: Navigation) -> tuple[tuple[float, float, bool], ...]:
    """The range sensors' last readings, as (direction, length in cells, hit)."""
    sensor = sim.sensor
    if not isinstance(sensor, IRSensor):
        return ()
    beams, cell_cm = sensor.beams, sensor.cell_cm
    ranges = sensor.last_ranges_cm  # what the last reading wrote from
    if not beams or ranges is None or not cell_cm:
        return ()
    heading = float(sim.motion.heading_deg)
    out = []
    for b, d in zip(beams, ranges):
        if math.isfinite(d):
            length, hit = d, True
        else:  # inf: nothing within the maximum range; NaN: no reading (nearer than the minimum)
            length, hit = (b.max_cm if d == math.inf else b.min_cm), False
        out.append(((heading + b.angle_deg) % 360.0, length / cell_cm, hit))
    return tuple(out)


__all__ = ["EVIDENCE_HIGH", "EVIDENCE_LOW", "Frame", "FrameMaker", "Observer", "evidence_levels"]
