"""Mapping from evidence: an occupancy grid in log-odds for the IR rangers.

A host that gets ranges over a link from a real robot cannot trust one
reading: a Sharp ranger spikes short, an ADC rounds a range by centimetres,
an object walks into a cell and out again.  :class:`OccupancyGrid` keeps, per
cell, the log-odds ``l = log(p / (1 - p))`` that the cell is occupied
(``float32``, 0 = no evidence), adds each reading's evidence through an
inverse sensor model and clamps the sum, as occupancy grid mapping does
(Thrun, Burgard and Fox, *Probabilistic Robotics*, ch. 9; OctoMap's clamped
log-odds; nav2's obstacle layer, which clears along every ray it traces).
Thresholds turn the log-odds into the FREE / BLOCKED / UNKNOWN cells the
planners read (:mod:`dplusplus.world.grid`).

The inverse sensor model, beam by beam
--------------------------------------
The beam is traced from the robot's cell centre at ``heading + angle`` with
the shared traversal (:func:`~dplusplus.sensing.raycast.cast_ray`, on an
all-free map: the host does not know the map), and its cells are sorted by
the distance at which the beam enters them:

* **Reading at distance d.**  Walls fill whole cells and the beam starts at a
  cell centre, so a true range is a distance at which the beam *enters* a
  cell.  The hit is the entry nearest ``d`` among those before it (or past it
  by no more than the wire's rounding) when it lies within ``hit_cm`` of
  ``d`` (a long reading: the firmware's ADC rounds ranges up), else the first
  entry within ``hit_cm`` after ``d`` (a short reading: a robot on wheels off
  its cell's centre), else the cell ``d`` ends in.  The hit cell gets :data:`L_HIT`;
  every cell entered before it, at or beyond the ranger's minimum range, gets
  :data:`L_MISS`; cells beyond get nothing.
* **A hit at a lattice corner** (a 45-degree beam from a cell centre passes
  through corners only) does not say which of the three cells there stopped
  the beam (either side cell, or the diagonal one).  It is evidence for the
  one cell of the three that is not FREE (in the thresholded map before the
  reading, or crossed by another beam of it); with two or three candidates
  it says nothing.  Splitting the hit between them would let repeated
  glances build a wall out of a cell that is free.
* **No return** (``inf``, nothing within the maximum range): every cell
  entered within ``[min_cm, max_cm]`` gets :data:`L_MISS` (ray-trace clearing),
  but the one a reading at ``max_cm`` would name (an entry within ``hit_cm`` of
  it, by the rule above) gets nothing: the ranger's maximum is known no better
  than a range, and the beam may have ended there.  This is the miss's side of
  the corner rule: a 45-degree beam of 150 cm on 30 cm cells enters its last
  cell at its corner, 148.5 cm out, and passes 1.5 cm into it; from a robot a
  few centimetres off its cell's centre that beam may have stopped short of
  the cell or grazed its corner, so the cell is not proved free.
* **No reading** (NaN) says nothing.  The ranger reports it for an object
  nearer than its minimum range, where the Sharp output folds back, and for a
  dropout; the two cannot be told apart on the wire, and a fold-back reading
  does not name a cell, so any evidence drawn from it would be a guess.  The
  short-range rangers (minimum 4 cm) cover the cells the long-range ones
  (20 cm) cannot.
* **One observation per cell per reading.**  The forward beams overlap and
  see the same cells from the same pose at the same moment; counting each
  beam would count one glance twice.  A cell that any beam of a reading hits
  gets that reading's hit (as :meth:`~dplusplus.sensing.ir.IRSensor.record`
  lets BLOCKED win), else its miss.

Parameters and thresholds
-------------------------
===================  =======  ====================================================
name                 value    meaning
===================  =======  ====================================================
:data:`L_HIT`        +1.0     a hit (p = 0.73)
:data:`L_MISS`       -3.5     a beam crossed the cell (p = 0.03)
:data:`L_MIN`        -1.5     lower clamp (p = 0.18)
:data:`L_MAX`        +2.0     upper clamp for the rangers' evidence (p = 0.88)
:data:`L_BUMP`       +4.0     the robot bumped or refused: it felt the cell taken
:data:`T_BLOCKED`    +0.4     BLOCKED above this (p = 0.6)
:data:`T_FREE`       -0.4     FREE below this (p = 0.4); UNKNOWN between
===================  =======  ====================================================

Why these:

* A cell nothing has been learnt of (``l = 0``) is BLOCKED after one hit
  (1.0) and FREE after one miss (-1.5 after the clamp).  With readings of a
  static world that never contradict each other (no noise) every update
  therefore gives the state :meth:`IRSensor.record` writes, reading by
  reading, when the grid makes no allowance for noise (``hit_cm`` 0).  With
  an allowance, a no-return beam leaves the entry within ``hit_cm`` of its
  maximum unknown where ``IRSensor.record`` writes it free (above), and what
  the grid learns is a part of what ``IRSensor.record`` learns.  A second
  difference: off the quarter turns (never the host's headings) a beam can
  enter two cells within the wire's rounding of each other, beside a corner
  but farther apart than ``CORNER_EPS``; ``IRSensor.record`` with that
  rounding names the later cell, this grid the one nearest the reading (the
  true one), so the two maps may differ there.
* A miss outweighs the whole clamped range (2.0 - 3.5 < -1.5): a cell a
  clear reading crossed is at the lower clamp, whatever it was before, so the
  next clear reading through a cell clears it, a spike's and a moving
  object's alike.
* A cell so seen FREE (-1.5) stays FREE after one spike (-0.5) and is BLOCKED
  after the second hit in a row (0.5): one spurious short reading does not
  block a corridor, a wall (or an object) read twice is there.  The
  asymmetry is the navigation's: a phantom wall can make the goal
  unreachable, a wall wrongly cleared costs one FORWARD the robot refuses
  (its own ranger sees the cell taken), and that refusal is learnt as
  :data:`L_BUMP`, which takes two clear readings to clear (4.0 - 3.5 = 0.5,
  still BLOCKED, then -1.5).
* Once observed, no cell returns to UNKNOWN by a reading (only
  :meth:`OccupancyGrid.doubt` forgets a weak wall, once, before a run would
  end ``unreachable``): the values a cell can take are
  0 (never observed), -1.5, -0.5, 0.5, 1.0, 1.5, 2.0 and 4.0, none of them
  between the thresholds.  (With a weaker miss, three hits, a miss and a hit
  would sum to 0 and leave the cell UNKNOWN.)
* The values are exact in ``float32``.

``hit_cm`` (default :data:`HIT_CM`, 5 cm) is how far a reading may be from
the entry it names: the firmware's ADC makes a long-range reading up to
2.5 cm long (docs/firmware.md), a robot on wheels stands a few centimetres
off its cell's centre after a long drive (docs/physical-robot.md).  It is a
sixth of the paper's 30 cm cell, well below half the spacing of the entries
along the paper's beams (30 cm straight, 42 cm diagonal), so it cannot name
the wrong one of two entries on them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..world.grid import BLOCKED, FREE, UNKNOWN
from .ir import IRSensor
from .knowledge import Knowledge
from .raycast import CORNER_EPS, cast_ray, ray_capacity

if TYPE_CHECKING:
    from numpy.typing import NDArray

#: Log-odds a hit adds to its cell.
L_HIT: float = 1.0
#: Log-odds a beam that crossed a cell adds to it.
L_MISS: float = -3.5
#: The lower clamp.
L_MIN: float = -1.5
#: The upper clamp of the rangers' evidence.
L_MAX: float = 2.0
#: A cell the robot bumped into or refused to enter (its own contact or ranger felt it).
L_BUMP: float = 4.0
#: Above this a cell is BLOCKED.
T_BLOCKED: float = 0.4
#: Below this a cell is FREE; between the thresholds it is UNKNOWN.
T_FREE: float = -0.4
#: How far (cm) a reading may be from the cell entry it names, by default.
HIT_CM: float = 5.0
#: Half the wire's unit (1 mm), cm: a reading this far past an entry still ends at it.
WIRE_CM: float = 0.05


@njit(cache=True)
def _named_entry(ray_t: NDArray[np.float64], m: int, d: float, hit_c: float, eps_c: float) -> int:
    """The index of the cell entry a range ``d`` names among ``ray_t[:m]`` (the module docstring).

    The entry nearest ``d`` up to ``eps_c`` (the wire's rounding) past it, if within
    ``hit_c`` of ``d``; else (a short reading) the first entry within ``hit_c`` after it;
    else the cell ``d`` ends in.  Index 0, the robot's own cell, is named only when
    no other entry lies at or before ``d``.
    """
    j = 0
    for i in range(1, m):
        if ray_t[i] <= d + eps_c and abs(ray_t[i] - d) <= abs(ray_t[j] - d):
            j = i
    if d - ray_t[j] > hit_c:
        for i in range(j + 1, m):
            if ray_t[i] - d <= hit_c:
                return i
    return j


@njit(cache=True)
def _evidence_kernel(
    empty: NDArray[np.uint8],
    pad: int,
    known: NDArray[np.uint8],
    x: int,
    y: int,
    heading_rad: float,
    angles: NDArray[np.float64],
    min_c: NDArray[np.float64],
    max_c: NDArray[np.float64],
    readings: NDArray[np.float64],
    hit_c: float,
    eps_c: float,
    ray_x: NDArray[np.int64],
    ray_y: NDArray[np.int64],
    ray_t: NDArray[np.float64],
    out_x: NDArray[np.int64],
    out_y: NDArray[np.int64],
    out_hit: NDArray[np.bool_],
    corners: NDArray[np.int64],
) -> int:
    """The inverse sensor model of the module docstring: each beam's cells, hit or missed.

    Fills ``out_*`` (a cell may appear once per beam) and returns their number.
    ``empty`` is an all-FREE map of ``known``'s size plus ``pad`` cells on every
    side, so that a beam is traced past the map's edge too.  ``known`` is the
    thresholded map before the reading (for the corner rule).  Distances are in
    cells; ``eps_c`` is the wire's rounding, ``hit_c`` the hit region's
    half-width.  ``corners`` (``(n_beams, 6)``) is scratch.
    """
    n = 0
    h, w = known.shape
    n_corner = 0
    for b in range(angles.shape[0]):
        d = readings[b]
        if math.isnan(d):
            continue
        a = heading_rad + angles[b]
        clear = math.isinf(d)
        # past the range by the hit region, and by the wire's rounding when there is none
        length = (max_c[b] if clear else d) + max(hit_c, eps_c)
        m, _ = cast_ray(empty, x + pad, y + pad, math.cos(a), -math.sin(a), length, ray_x, ray_y, ray_t)
        if clear:
            # "nothing before the maximum", known as well as a range is: the entry a reading
            # at the maximum would name may have stopped the beam, so it is not crossed; an
            # entry more than the hit region before it is the cell the maximum ends in
            j = _named_entry(ray_t, m, max_c[b], hit_c, eps_c)
            if max_c[b] - ray_t[j] > hit_c:
                j += 1
        else:
            j = _named_entry(ray_t, m, d, hit_c, eps_c)
        for i in range(1, min(j, m)):  # slot 0 is the robot's own cell: never written
            cx = ray_x[i] - pad
            cy = ray_y[i] - pad
            if ray_t[i] >= min_c[b] and 0 <= cx < w and 0 <= cy < h:
                out_x[n] = cx
                out_y[n] = cy
                out_hit[n] = False
                n += 1
        if clear or j < 1:
            continue
        hx, hy = ray_x[j] - pad, ray_y[j] - pad
        px, py = ray_x[j - 1] - pad, ray_y[j - 1] - pad
        if hx != px and hy != py and abs(d - ray_t[j]) <= hit_c:  # at a corner: resolved below
            corners[n_corner, 0] = hx
            corners[n_corner, 1] = hy
            corners[n_corner, 2] = hx
            corners[n_corner, 3] = py
            corners[n_corner, 4] = px
            corners[n_corner, 5] = hy
            n_corner += 1
        elif 0 <= hx < w and 0 <= hy < h:
            out_x[n] = hx
            out_y[n] = hy
            out_hit[n] = True
            n += 1
    n_direct = n
    for c in range(n_corner):
        open_n = 0
        ox = 0
        oy = 0
        for q in range(3):
            cx = corners[c, 2 * q]
            cy = corners[c, 2 * q + 1]
            if not (0 <= cx < w and 0 <= cy < h) or known[cy, cx] == FREE:
                continue
            crossed = False
            hit = False
            for k in range(n_direct):
                if out_x[k] == cx and out_y[k] == cy:
                    if out_hit[k]:
                        hit = True
                    else:
                        crossed = True
            if crossed and not hit:  # another beam of this reading crossed it
                continue
            open_n += 1
            ox = cx
            oy = cy
        if open_n == 1:
            out_x[n] = ox
            out_y[n] = oy
            out_hit[n] = True
            n += 1
    return n


def thresholded(log_odds: np.ndarray) -> np.ndarray:
    """The cell states the planners read: BLOCKED above :data:`T_BLOCKED`, FREE below
    :data:`T_FREE`, UNKNOWN between (``uint8``, the shape of ``log_odds``)."""
    state = np.full(log_odds.shape, UNKNOWN, dtype=np.uint8)
    state[log_odds > T_BLOCKED] = BLOCKED
    state[log_odds < T_FREE] = FREE
    return state


#: The log-odds each state (FREE, BLOCKED, UNKNOWN) stands for when the grid takes it from
#: elsewhere (a knowledge file, a cell written by hand): as certain as the rangers make a cell.
_SEED = np.zeros(3, dtype=np.float32)
_SEED[FREE], _SEED[BLOCKED], _SEED[UNKNOWN] = L_MIN, L_MAX, 0.0


class OccupancyGrid:
    """Per-cell log-odds of occupancy, updated from IR readings (see the module docstring).

    Parameters
    ----------
    width, height : int
        The map's size in cells.
    hit_cm : float
        How far a reading may be from the cell entry it names, cm (default
        :data:`HIT_CM`); ``>= 0``.
    wire_cm : float
        The readings' rounding, cm (default :data:`WIRE_CM`, the link's): a
        reading this far past an entry ends at that entry.  0 for ranges that
        were never rounded (the simulator's own).

    Attributes
    ----------
    log_odds : numpy.ndarray
        ``(height, width)`` ``float32``, clamped to ``[L_MIN, L_BUMP]``.
    state : numpy.ndarray
        ``(height, width)`` ``uint8``: :func:`thresholded` ``(log_odds)``.
    doubted : numpy.ndarray
        ``(height, width)`` ``bool``: the cells :meth:`doubt` has forgotten once.
    """

    def __init__(self, width: int, height: int, hit_cm: float = HIT_CM, wire_cm: float = WIRE_CM) -> None:
        for label, v in (("hit_cm", hit_cm), ("wire_cm", wire_cm)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{label} must be a finite number of cm >= 0, got {v!r}")
        self.hit_cm = float(hit_cm)
        self.wire_cm = float(wire_cm)
        self.log_odds = np.zeros((height, width), dtype=np.float32)
        self.state = np.full((height, width), UNKNOWN, dtype=np.uint8)
        self.doubted = np.zeros((height, width), dtype=np.bool_)
        self._empty = np.zeros((0, 0), dtype=np.uint8)

    def take(self, knowledge: Knowledge) -> None:
        """Adopt what ``knowledge`` holds where it differs from this grid's thresholded state.

        The grid learns a starting map (a knowledge file) this way, and any cell
        written into the knowledge by another hand, so that the two never disagree.
        """
        differ = knowledge.state != self.state
        if differ.any():
            given = knowledge.state[differ]
            self.log_odds[differ] = _SEED[given]
            self.state[differ] = given

    def update(
        self,
        sensor: IRSensor,
        x: int,
        y: int,
        heading_deg: float,
        readings_cm: Sequence[float],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Add one reading's evidence: every beam of ``sensor`` fired from cell (x, y).

        Parameters
        ----------
        sensor : IRSensor
            The rangers (their angles, windows and cell size).
        x, y : int
            The robot's cell.
        heading_deg : float
            Its heading.
        readings_cm : sequence of float
            One per beam: a distance, ``inf`` (no return) or NaN (no reading).

        Returns
        -------
        xs, ys, states : numpy.ndarray
            The cells the reading observed (each once) and their thresholded
            states after it.
        """
        h, w = self.log_odds.shape
        x, y = int(x), int(y)
        if not (0 <= x < w and 0 <= y < h):
            raise ValueError(f"robot cell ({x}, {y}) is outside the {w}x{h} map")
        if not math.isfinite(heading_deg):
            raise ValueError(f"heading must be finite, got {heading_deg!r}")
        beams = sensor.beams
        if len(readings_cm) != len(beams):
            raise ValueError(f"{len(beams)} readings expected, got {len(readings_cm)}")
        cell = sensor.cell_cm
        min_c = np.array([b.min_cm for b in beams], dtype=np.float64) / cell
        max_c = np.array([b.max_cm for b in beams], dtype=np.float64) / cell
        hit_c = max(self.hit_cm, self.wire_cm) / cell
        reach = float(max_c.max()) + hit_c
        pad = math.ceil(reach) + 2
        if self._empty.shape != (h + 2 * pad, w + 2 * pad):
            self._empty = np.zeros((h + 2 * pad, w + 2 * pad), dtype=np.uint8)
        cap = ray_capacity(reach)
        ray_x = np.empty(cap, dtype=np.int64)
        ray_y = np.empty(cap, dtype=np.int64)
        ray_t = np.empty(cap, dtype=np.float64)
        out_cap = cap * len(beams) + len(beams)
        out_x = np.empty(out_cap, dtype=np.int64)
        out_y = np.empty(out_cap, dtype=np.int64)
        out_hit = np.empty(out_cap, dtype=np.bool_)
        n = _evidence_kernel(
            self._empty,
            pad,
            self.state,
            x,
            y,
            math.radians(float(heading_deg)),
            np.radians([b.angle_deg for b in beams]).astype(np.float64),
            min_c,
            max_c,
            np.array([float(d) for d in readings_cm], dtype=np.float64) / cell,
            hit_c,
            CORNER_EPS + self.wire_cm / cell,
            ray_x,
            ray_y,
            ray_t,
            out_x,
            out_y,
            out_hit,
            np.zeros((len(beams), 6), dtype=np.int64),
        )
        keys, where = np.unique(out_y[:n] * w + out_x[:n], return_inverse=True)
        hit = np.zeros(keys.shape[0], dtype=np.bool_)
        np.logical_or.at(hit, where, out_hit[:n])
        return self._add(keys % w, keys // w, hit)

    def _add(
        self, xs: np.ndarray, ys: np.ndarray, hit: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One observation of each cell (xs[i], ys[i]): a hit or a miss; the new states."""
        before = self.log_odds[ys, xs]
        # a hit never lowers the evidence of a bump, which lies above the rangers' clamp
        raised = np.maximum(before, np.minimum(before + np.float32(L_HIT), np.float32(L_MAX)))
        lowered = np.maximum(before + np.float32(L_MISS), np.float32(L_MIN))
        after = np.where(hit, raised, lowered).astype(np.float32)
        self.log_odds[ys, xs] = after
        states = thresholded(after)
        self.state[ys, xs] = states
        return xs, ys, states

    def bump(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """The robot felt cells (xs, ys) taken (a bump, a refused FORWARD): :data:`L_BUMP`.

        Returns their thresholded states (BLOCKED).
        """
        xs = np.asarray(xs, dtype=np.int64)
        ys = np.asarray(ys, dtype=np.int64)
        self.log_odds[ys, xs] = np.float32(L_BUMP)
        self.state[ys, xs] = BLOCKED
        return np.full(xs.shape, BLOCKED, dtype=np.uint8)

    def doubt(self, knowledge: Knowledge, t: float = 0.0) -> np.ndarray:
        """Forget the walls the rangers saw only weakly, each cell once: back to UNKNOWN.

        A weak wall is BLOCKED by the rangers' evidence below the clamp
        (:data:`T_BLOCKED` < l < :data:`L_MAX`): one hit on a cell never seen, or a hit
        more than misses after it was seen free.  A bump (:data:`L_BUMP`), a wall read
        twice (:data:`L_MAX`) and a cell the knowledge was given stay.  A doubted cell
        read again as a hit is BLOCKED again and is not doubted a second time, so a
        robot asks this a bounded number of times.

        Returns
        -------
        numpy.ndarray
            ``(k, 2)`` cells (x, y) whose knowledge changed (written UNKNOWN at ``t``).
        """
        self.take(knowledge)
        weak = (self.log_odds > T_BLOCKED) & (self.log_odds < L_MAX) & ~self.doubted
        ys, xs = np.nonzero(weak)
        self.doubted[ys, xs] = True
        self.log_odds[ys, xs] = 0.0
        self.state[ys, xs] = UNKNOWN
        return knowledge.record(xs, ys, np.full(xs.shape, UNKNOWN, dtype=np.uint8), t)

    def record(
        self,
        knowledge: Knowledge,
        sensor: IRSensor,
        x: int,
        y: int,
        heading_deg: float,
        readings_cm: Sequence[float],
        t: float = 0.0,
    ) -> np.ndarray:
        """:meth:`update` from a reading and write the result into ``knowledge``.

        The knowledge first lends this grid any cell it holds otherwise
        (:meth:`take`).  Every cell the reading observed is written with its
        thresholded state, so the knowledge's ``last_seen`` stamps every cell
        the reading saw, as :meth:`IRSensor.record` does; the cells whose state
        changed are returned.

        Returns
        -------
        numpy.ndarray
            ``(k, 2)`` cells (x, y) whose knowledge changed.
        """
        if knowledge.state.shape != self.state.shape:
            raise ValueError(
                f"knowledge map {knowledge.state.shape[::-1]} does not match the grid {self.state.shape[::-1]}"
            )
        self.take(knowledge)
        sensor.last_ranges_cm = [float(d) for d in readings_cm]
        xs, ys, states = self.update(sensor, x, y, heading_deg, readings_cm)
        return knowledge.record(xs, ys, states, t)


__all__ = [
    "HIT_CM",
    "L_BUMP",
    "L_HIT",
    "L_MAX",
    "L_MIN",
    "L_MISS",
    "T_BLOCKED",
    "T_FREE",
    "WIRE_CM",
    "OccupancyGrid",
    "thresholded",
]
