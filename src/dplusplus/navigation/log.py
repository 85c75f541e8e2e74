"""Per-cycle records of a navigation run."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..planners.base import Cell, Decision


@dataclass
class CycleLog:
    """Per-cycle records of a navigation run (one entry per decision)."""

    compute_s: list[float] = field(default_factory=list)
    closed: list[int] = field(default_factory=list)
    range_used: list[int] = field(default_factory=list)
    waypoint: list[Cell | None] = field(default_factory=list)

    def add(self, dt: float, d: Decision) -> None:
        """Record one decision: its compute time ``dt`` (s), cells closed, range used and waypoint."""
        self.compute_s.append(dt)
        self.closed.append(d.closed)
        self.range_used.append(d.range_used)
        self.waypoint.append(d.waypoint)
