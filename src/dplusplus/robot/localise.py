"""The robot's own re-localisation: a scan match of its six rangers against the walls it has seen.

Dead reckoning cannot know of a shove: a moving object that pushes the robot
sideways makes the wheels skid, and the encoders count their turns, not the
ground's.  The rangers can: in a world of whole cells every wall face lies
on a cell edge, so a ranger looking along or across the heading that sees a
wall tells the robot's position *modulo a cell*, and the walls the robot has
seen before tell which cell.

:class:`WallMemory` is that robot-side map: evidence per cell (a hit counts
for a wall, a beam passing through against one), learnt from the six
rangers while the estimate is trusted, in the estimate's own frame (world
metres; cell ``(i, j)`` spans ``[i c, (i + 1) c) x [j c, (j + 1) c)``).
:meth:`WallMemory.relocalise` scores the estimate against it and, when the
readings disagree with what the memory predicts, tries the poses the
modulo-a-cell fixes allow in the estimate's cell and its eight neighbours,
keeping the one that explains the readings best.  A scan match on this
small candidate set was chosen over a particle filter: the world's walls
are a lattice, so the continuous search collapses to at most 27 poses per
check, and the estimate between shoves is already good to millimetres.

Nothing here imports MuJoCo; the physics body hands it its readings.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

#: Evidence a hit adds to a cell, a beam passing through takes away; the clamp on it.
HIT, MISS, CLAMP = 1.0, 0.5, 3.0
#: A reading's disagreement is capped at this (m), so one odd beam (an object) cannot dominate.
ERR_CAP_M = 0.15
#: The most a reading short of the memory's prediction costs (m): an object in the way.
SHORT_M = 0.05
#: Evidence from which a cell is a wall to the scan match: one hit, until a beam passes through
#: (a moving object glimpsed once is cleared by the next look).
WALL_EVIDENCE = 1.0
#: A reading within this (m) of the memory's prediction agrees with it.
AGREE_M = 0.04
#: The estimate is checked when its readings disagree by more than this in all (m) ...
CHECK_M = 0.06
#: ... and moved only to a pose that explains them better by at least this (m) and by half.
GAIN_M = 0.06
#: How nearly a beam must look along a world axis to count (cosine of the angle off it).
AXIS_COS = 0.99
#: How near a cell corner a beam across the lattice may end before its hit is not learnt, and
#: how far short of its end the cells it crossed are not taken as open, m.
CORNER_M = 0.03
#: Ray march step, m.
STEP_M = 0.01


@dataclass(frozen=True)
class Beam:
    """One ranger: mounting angle (rad, counter-clockwise from ahead) and its window (m)."""

    angle: float
    min_m: float
    max_m: float


class WallMemory:
    """Cells the robot has seen walls in, and the scan match that re-localises it.

    Parameters
    ----------
    beams : sequence of Beam
        The rangers, in the order their readings are given.
    cell_m : float
        The side of a cell, m.
    """

    def __init__(self, beams: Sequence[Beam], cell_m: float) -> None:
        self.beams, self.cell_m = tuple(beams), float(cell_m)
        self.evidence: dict[tuple[int, int], float] = {}
        self.fixes = 0  #: how often :meth:`relocalise` moved the estimate
        #: whether the last :meth:`relocalise` found the readings agreeing with the memory (or
        #: moved the estimate where they do): the pose to learn from
        self.trusted = True

    def _cell(self, x: float, y: float) -> tuple[int, int]:
        c = self.cell_m
        return math.floor(x / c), math.floor(y / c)

    def _add(self, cell: tuple[int, int], dv: float) -> None:
        v = self.evidence.get(cell, 0.0) + dv
        self.evidence[cell] = max(-CLAMP, min(CLAMP, v))

    def _axis(self, yaw: float, beam: Beam) -> tuple[int, int] | None:
        """The beam's direction as a unit step along a world axis, None when it looks across
        the lattice (a 45-degree beam passes cell corners, and which cell it hit is a guess)."""
        a = yaw + beam.angle
        ux, uy = math.cos(a), math.sin(a)
        if abs(ux) > AXIS_COS:
            return (1 if ux > 0 else -1), 0
        if abs(uy) > AXIS_COS:
            return 0, (1 if uy > 0 else -1)
        return None

    def learn(self, x: float, y: float, yaw: float, readings_m: Sequence[float]) -> None:
        """Add the readings (m; inf nothing in range, NaN no reading) taken at the pose (x, y, yaw).

        Only the rangers looking along an axis count.  A wall's face is on a cell
        edge, so the hit is the cell beyond the edge nearest the reading's end
        (the estimate may be centimetres off); the cells before it were open.
        """
        c = self.cell_m
        own = self._cell(x, y)
        for beam, r in zip(self.beams, readings_m):
            if math.isnan(r):
                continue
            step = self._axis(yaw, beam)
            if step is None:
                self._learn_across(x, y, yaw, beam, r)
                continue
            sx, sy = step
            if math.isfinite(r):
                # the edge nearest the reading's end, and the cell beyond it
                end = (x + sx * r) if sx else (y + sy * r)
                edge = round(end / c)
                k = edge if (sx or sy) > 0 else edge - 1
                hit = (k, own[1]) if sx else (own[0], k)
                n_open = abs((hit[0] - own[0]) if sx else (hit[1] - own[1])) - 1
            else:
                hit = None
                # every cell whose near edge is within the ranger's window
                n_open = math.floor(beam.max_m / c + 0.5)
            for i in range(1, n_open + 1):
                self._add((own[0] + sx * i, own[1] + sy * i), -MISS)
            if hit is not None and hit != own:
                self._add(hit, HIT)

    def _learn_across(self, x: float, y: float, yaw: float, beam: Beam, r: float) -> None:
        """A beam across the lattice: open where it passed well inside cells, a hit only where
        its end is clear of a cell corner (near one, which cell it met is a guess)."""
        c = self.cell_m
        a = yaw + beam.angle
        ux, uy = math.cos(a), math.sin(a)
        own = self._cell(x, y)
        end = min(r, beam.max_m) - CORNER_M
        seen = {own}
        d = beam.min_m
        while d < end:
            cell = self._cell(x + d * ux, y + d * uy)
            if cell not in seen:
                seen.add(cell)
                self._add(cell, -MISS)
            d += STEP_M
        if math.isfinite(r):
            px, py = x + r * ux, y + r * uy
            gap = min(abs(px - round(px / c) * c), abs(py - round(py / c) * c))
            corner = abs(px - round(px / c) * c) < CORNER_M and abs(py - round(py / c) * c) < CORNER_M
            hit = self._cell(px + STEP_M * ux, py + STEP_M * uy)
            if not corner and gap < CORNER_M and hit not in seen:
                self._add(hit, HIT)

    def predict(self, x: float, y: float, yaw: float, beam: Beam) -> float | None:
        """The reading (m, inf for none) the memory predicts for ``beam`` at the pose; None when
        the beam meets a cell it knows nothing of first."""
        a = yaw + beam.angle
        ux, uy = math.cos(a), math.sin(a)
        own = self._cell(x, y)
        d = STEP_M
        while d <= beam.max_m:
            cell = self._cell(x + d * ux, y + d * uy)
            if cell != own:
                v = self.evidence.get(cell)
                if v is None:
                    return None
                if v >= WALL_EVIDENCE:
                    # the face lies between the last step and this one: halve the gap
                    lo, hi = d - STEP_M, d
                    for _ in range(6):
                        mid = 0.5 * (lo + hi)
                        if self._cell(x + mid * ux, y + mid * uy) == cell:
                            hi = mid
                        else:
                            lo = mid
                    return hi
                if v >= 0:
                    return None  # neither a wall nor known open
            d += STEP_M
        return math.inf

    def _wall_evidence(self, x: float, y: float, yaw: float, beam: Beam, p: float) -> float:
        """The evidence of the wall cell ``beam`` is predicted to meet at ``p`` (m)."""
        a = yaw + beam.angle
        d = p + STEP_M / 2
        return self.evidence.get(self._cell(x + d * math.cos(a), y + d * math.sin(a)), 0.0)

    def score(
        self, x: float, y: float, yaw: float, readings_m: Sequence[float], *, firm: bool = False
    ) -> tuple[float, int, int]:
        """How badly the readings fit the memory at the pose: the summed cost (m), how many beams
        the memory predicted, and how many of them met a wall where it predicts one.

        ``firm`` leaves out the beams whose predicted wall has less than full evidence
        (:data:`CLAMP`): one an object standing for a while may have made.

        A reading beyond its prediction (or none where a wall is predicted) costs its error, at
        most :data:`ERR_CAP_M`; one short of it costs at most :data:`SHORT_M`, since a moving
        object in the way makes a reading short and never long.
        """
        total, n, walls = 0.0, 0, 0
        for beam, r in zip(self.beams, readings_m):
            if math.isnan(r):
                continue
            p = self.predict(x, y, yaw, beam)
            if p is None:
                continue
            if firm and math.isfinite(p) and self._wall_evidence(x, y, yaw, beam, p) < CLAMP:
                continue
            n += 1
            if math.isinf(r):
                total += 0.0 if math.isinf(p) else ERR_CAP_M
            elif math.isinf(p) or r < p:
                total += min(SHORT_M, p - r)
            else:
                total += min(ERR_CAP_M, r - p)
            if math.isfinite(p) and math.isfinite(r) and abs(r - p) <= AGREE_M:
                walls += 1
        return total, n, walls

    def _axis_fixes(self, x: float, y: float, yaw: float, readings_m: Sequence[float]) -> list[list[float]]:
        """Per world axis, the positions modulo a cell that the rangers looking along an axis
        give (a wall face lies on a multiple of the cell)."""
        c = self.cell_m
        fixes: list[list[float]] = [[], []]
        for beam, r in zip(self.beams, readings_m):
            if not math.isfinite(r):
                continue
            a = yaw + beam.angle
            ux, uy = math.cos(a), math.sin(a)
            if abs(ux) > 0.99:
                fixes[0].append((-r * ux) % c)
            elif abs(uy) > 0.99:
                fixes[1].append((-r * uy) % c)
        return fixes

    def candidates(
        self, x: float, y: float, yaw: float, readings_m: Sequence[float]
    ) -> list[tuple[float, float]]:
        """The poses to try: on each axis the position a fix gives in the estimate's cell and the
        two next to it (the estimate's own position where no ranger looks along that axis)."""
        c = self.cell_m
        out: list[list[float]] = []
        for p, fix in zip((x, y), self._axis_fixes(x, y, yaw, readings_m)):
            if not fix:
                out.append([p + k * c for k in (-1, 0, 1)])
                continue
            # the fixes' circular mean, so that 0.299 and 0.001 average to the cell edge
            ang = [2 * math.pi * f / c for f in fix]
            m = math.atan2(sum(map(math.sin, ang)), sum(map(math.cos, ang))) / (2 * math.pi) * c % c
            base = math.floor(p / c) * c + m
            out.append([base + k * c for k in (-2, -1, 0, 1, 2) if abs(base + k * c - p) < 1.5 * c])
        return [(cx, cy) for cx in out[0] for cy in out[1]]

    def relocalise(
        self, x: float, y: float, yaw: float, readings_m: Sequence[float]
    ) -> tuple[float, float] | None:
        """Check the estimate (x, y) against the readings; the better position, or None to keep it.

        Returns None when the readings agree with the memory's predictions (or
        the memory predicts too little); otherwise the candidate that explains
        them best, when it does so clearly better than the estimate.
        """
        s0, n0, _ = self.score(x, y, yaw, readings_m)
        self.trusted = n0 < 2 or s0 <= CHECK_M
        if not self.trusted:
            # the walls seen at full evidence agree: the others may have been objects (a waiting
            # object is seen as often as a wall for a while), and learning here clears them
            sf, nf, _ = self.score(x, y, yaw, readings_m, firm=True)
            self.trusted = nf >= 2 and sf <= CHECK_M
        if self.trusted:
            return None
        # best so far: (disagreement, distance from the estimate), the nearer winning a tie
        best: tuple[float, float] | None = None
        pick = (x, y)
        for cx, cy in self.candidates(x, y, yaw, readings_m):
            if self.evidence.get(self._cell(cx, cy), 0.0) >= WALL_EVIDENCE:
                continue  # the robot cannot stand in a wall
            s, n, walls = self.score(cx, cy, yaw, readings_m)
            if n < 2 or walls < 2:
                continue  # a pose must be explained by walls, not only by open floor
            key = (s, math.hypot(cx - x, cy - y))
            if best is None or key < best:
                best, pick = key, (cx, cy)
        if best is None or best[0] > s0 - GAIN_M or best[0] > s0 / 2:
            return None
        self.fixes += 1
        self.trusted = True
        return pick


__all__ = ["Beam", "WallMemory"]
