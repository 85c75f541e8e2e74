"""The one result of a navigation run, whatever the body."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..planners.base import Cell, Status
from .body import BodyReport
from .log import CycleLog


@dataclass
class NavResult:
    """Outcome of one navigation run.

    ``status`` is a :class:`~dplusplus.planners.base.Status`: ``REACHED``,
    ``UNREACHABLE``, ``STUCK`` or ``STEP_LIMIT``, and for a run over a link
    also ``LINK_LOST`` or ``POSE_CONFLICT`` (each equal to its string, e.g.
    ``"reached"``).  ``trajectory`` is an ``(n, 2)`` array of the cells
    occupied, start first; ``cycles`` the per-decision records
    (``compute_s``, ``closed``, ``range_used``, ``waypoint``); ``knowledge``
    and ``old_mask`` the robot's final knowledge and the planner's OLD cells;
    ``give_way_steps`` the moves of ``trajectory`` that were give-way steps (see
    :mod:`dplusplus.navigation.loop`).

    A run over the link (``dpp drive``, a body in process) adds ``link`` (the
    link's counters), ``robot`` (the robot's last REPORT) and ``commands``
    (every command settled: seq, op, count, verdict); a body simulated in
    process adds ``body`` (:class:`~dplusplus.navigation.body.BodyReport`:
    its true poses, pose errors and contacts).
    """

    status: Status
    algo: str
    start: Cell
    goal: Cell
    trajectory: np.ndarray
    length: float
    expanded_total: int
    first_move_s: float | None
    cycle_time_s: float
    cycles: CycleLog = field(repr=False)
    knowledge: np.ndarray = field(repr=False)
    old_mask: np.ndarray | None = field(default=None, repr=False)
    collisions: int = 0
    object_collisions: int = 0
    waits: int = 0
    min_clearance: float | None = None
    actions: list[str] | None = None
    world_time_s: float = 0.0  # the simulated clock at the end of the run
    link: dict[str, Any] | None = None
    robot: dict[str, Any] | None = None
    commands: list[tuple[int, str, int, str]] | None = None
    body: BodyReport | None = None
    #: The moves that were give-way steps (back along the way from a cell held, and forward
    #: again to look).
    give_way_steps: int = 0

    @property
    def steps(self) -> int:
        """The moves made: the trajectory's cells less the start."""
        return int(len(self.trajectory) - 1)

    @property
    def cycle_stats(self) -> dict[str, float | None]:
        """Median, 99th percentile and maximum compute time per cycle (s)."""
        c = np.asarray(self.cycles.compute_s)
        if c.size == 0:
            return {"median": None, "p99": None, "max": None}
        return {"median": float(np.median(c)), "p99": float(np.percentile(c, 99)), "max": float(c.max())}

    @property
    def sim_time_s(self) -> float:
        """Simulated time.  Point robot: each cycle lasts max(cycle time,
        compute time).  Diffdrive: the sum of its actions' durations."""
        if self.actions is not None:  # diffdrive: the clock is the sum of the actions
            return self.world_time_s
        c = np.asarray(self.cycles.compute_s)
        return float(np.maximum(c, self.cycle_time_s).sum()) if c.size else 0.0

    def to_json(self) -> dict[str, Any]:
        """The result as a JSON-ready dict, the fields of ``navigate --json``."""
        out: dict[str, Any] = {
            "status": self.status,
            "algo": self.algo,
            "start": list(self.start),
            "goal": list(self.goal),
            "trajectory": self.trajectory.tolist(),
            "steps": self.steps,
            "length": self.length,
            "expanded_total": self.expanded_total,
            "first_move_s": self.first_move_s,
            "cycle_s": self.cycle_stats,
            "sim_time_s": self.sim_time_s,
            "collisions": self.collisions,
            "object_collisions": self.object_collisions,
            "waits": self.waits,
            "give_way_steps": self.give_way_steps,
            "min_clearance": self.min_clearance,
            "actions": self.actions,
        }
        if self.body is not None:
            b = self.body
            out["body"] = b.kind
            out["true_trajectory"] = b.true_trajectory
            out["pose_error_max"] = {"m": round(b.pose_error_max[0], 6), "deg": round(b.pose_error_max[1], 4)}
            out["pose_error_final"] = {
                "m": round(b.pose_error_final[0], 6),
                "deg": round(b.pose_error_final[1], 4),
            }
            out["contacts"] = b.contacts
            out["robot"] = self.robot
        elif self.link is not None:
            out["link"] = self.link
            out["robot"] = self.robot
            out["commands"] = [list(c) for c in self.commands or ()]
        return out


__all__ = ["NavResult"]
