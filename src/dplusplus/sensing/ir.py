"""The paper's six infrared range sensors, on a grid of 30 cm cells.

Section 3 of the D++ paper describes the robot's detection system: three
Sharp GP2Y0A02 (20-150 cm, for far obstacles) and three Sharp GP2D120
(4-30 cm, for near ones), with 30 cm x 30 cm cells and 90-degree turns.  The
mounting angles are only drawn (Fig. 18), never given in the text, so the
defaults here are an assumption: the long-range sensors look ahead and 45
degrees to either side, the short-range ones ahead and 90 degrees to either
side (a forward fan for planning, side bumpers for the collision avoidance the
paper mentions).  Pass your own :class:`IRBeam` list to change them.

The model, beam by beam
-----------------------
* The beam is a ray from the robot's cell centre at ``heading + angle``;
  distances are measured from that centre (the robot, 20 cm across, sits in
  one 30 cm cell, so the mounting offset is below the grid's resolution).
* The true range is the distance at which the ray enters the first BLOCKED
  cell, found by the shared traversal of :mod:`dplusplus.sensing.raycast`
  (a beam through a lattice corner is stopped if either side cell is
  blocked, and that corner is where it hits).  Leaving the map is "no
  return": the grid edge is not a wall.
* A reading exists iff the true range is within ``[min_cm, max_cm]``.
  Nearer than ``min_cm`` a Sharp sensor's output folds back (a very near
  object gives the voltage of a far one), so the reading is ambiguous and
  the model reports nothing; beyond ``max_cm`` there is no return.
* Noise (``noise_cm``, Gaussian sigma) perturbs the reported value, which is
  then clipped to ``[min_cm, max_cm]`` (the driver saturates): noise never
  decides *whether* a beam reports, only dropout does.  A dropped beam
  (probability ``dropout``) reports nothing and writes nothing.

What a beam writes into the knowledge
-------------------------------------
* A cell is written FREE only if the beam entered it at a distance
  ``>= min_cm``: because of the fold-back, a reading cannot prove the part of
  the ray below the minimum range empty.  (With the defaults the short-range
  sensors, min 4 cm, cover the cells the long-range ones, min 20 cm, cannot.)
  The robot's own cell (entered at 0) is never written.
* Reading at distance d: the cells entered before d (and beyond the minimum)
  are FREE, the cell the reading ends in is BLOCKED.  Without noise that is
  exactly the hit cell (two cells when the beam hit a corner whose two side
  cells are blocked).  With noise a short reading marks the cell it ends in
  as a (phantom) obstacle; a long reading still ends at the true hit cell,
  as the beam physically stopped there, so noise never reveals anything
  behind the first wall.
* No reading because nothing is within ``max_cm``: the cells entered at a
  distance in ``[min_cm, max_cm]`` are FREE (blocked cells are whole cells,
  so a beam that crossed part of a cell and found nothing proves it free).
* No reading because the obstacle is nearer than ``min_cm``, or a dropout:
  nothing is written.
* Beams overlap (the two forward ones share cells); a cell written by
  several beams is recorded once, BLOCKED winning over FREE (only possible
  with noise), so that the ``changed`` array holds each cell once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import InputError
from ..world.grid import BLOCKED, FREE, Grid
from .knowledge import Knowledge
from .raycast import CORNER_EPS, cast_ray, check_position, ray_capacity


@dataclass(frozen=True)
class IRBeam:
    """One IR range sensor on the robot.

    Parameters
    ----------
    angle_deg : float
        Mounting angle, counter-clockwise from the robot's heading.
    min_cm, max_cm : float
        The sensor's detection window; ``0 <= min_cm < max_cm``.
    name : str
        Label used in :attr:`IRSensor.last_readings`.
    """

    angle_deg: float
    min_cm: float
    max_cm: float
    name: str

    def __post_init__(self) -> None:
        if not (math.isfinite(self.angle_deg) and math.isfinite(self.min_cm)
                and math.isfinite(self.max_cm)):
            raise InputError(f"IR beam {self.name!r}: angle and range must be finite")
        if not 0.0 <= self.min_cm < self.max_cm:
            raise InputError(f"IR beam {self.name!r}: need 0 <= min_cm < max_cm, "
                             f"got {self.min_cm} and {self.max_cm}")


#: Sharp GP2Y0A02YK0F detection window (cm).
GP2Y0A02_RANGE_CM: tuple[float, float] = (20.0, 150.0)
#: Sharp GP2D120 detection window (cm).
GP2D120_RANGE_CM: tuple[float, float] = (4.0, 30.0)

#: The paper's six sensors.  The angles are assumed (see the module docstring).
PAPER_BEAMS: tuple[IRBeam, ...] = (
    IRBeam(0.0, *GP2Y0A02_RANGE_CM, name="long_front"),
    IRBeam(45.0, *GP2Y0A02_RANGE_CM, name="long_left"),
    IRBeam(-45.0, *GP2Y0A02_RANGE_CM, name="long_right"),
    IRBeam(0.0, *GP2D120_RANGE_CM, name="short_front"),
    IRBeam(90.0, *GP2D120_RANGE_CM, name="short_left"),
    IRBeam(-90.0, *GP2D120_RANGE_CM, name="short_right"),
)


@njit(cache=True)
def _ir_kernel(state, x, y, heading_rad, angles, min_c, max_c, noise_c, dropped,
               ray_x, ray_y, ray_t, window, reach, out_x, out_y, out_s, readings):
    """Cast every beam from (x, y); collect the cells to write, once each.

    Distances are in cells.  ``noise_c[i]`` is beam i's range error and
    ``dropped[i]`` whether it drops out.  ``window`` is a ``(2 reach + 1)^2``
    scratch of -1 mapping a cell near the robot to its slot in ``out_*``; it
    is restored to -1 before returning.  ``readings[i]`` receives the reported
    distance, or NaN.  Returns the number of cells in ``out_*``.
    """
    n = 0
    side = 2 * reach + 1
    for b in range(angles.shape[0]):
        readings[b] = math.nan
        if dropped[b]:
            continue
        a = heading_rad + angles[b]
        # Map y grows down, so counter-clockwise (up the map) is -y.
        m, n_hit = cast_ray(state, x, y, math.cos(a), -math.sin(a), max_c[b], ray_x, ray_y, ray_t)
        n_free = m  # ray cells [0, n_free) are FREE candidates, [n_free, n_end) BLOCKED
        n_end = m
        if n_hit > 0:
            d_true = ray_t[m - n_hit]
            if d_true < min_c[b] or d_true > max_c[b]:
                continue  # fold-back below the minimum range: ambiguous, nothing
            d = min(max(d_true + noise_c[b], min_c[b]), max_c[b])
            readings[b] = d
            if d + CORNER_EPS >= d_true:
                n_free = m - n_hit
            else:
                # A short (noisy) reading ends in an earlier, free cell: the
                # last one the beam entered at or before d.
                j = m - n_hit - 1
                while j > 0 and ray_t[j] > d + CORNER_EPS:
                    j -= 1
                n_free = j
                n_end = j + 1
        for i in range(1, n_end):  # slot 0 is the robot's own cell: never written
            if i < n_free:
                if ray_t[i] < min_c[b]:
                    continue  # not provably free below the minimum range
                s = FREE
            else:
                s = BLOCKED
            cx = ray_x[i]
            cy = ray_y[i]
            k = (cy - y + reach) * side + (cx - x + reach)
            slot = window[k]
            if slot < 0:
                window[k] = n
                out_x[n] = cx
                out_y[n] = cy
                out_s[n] = s
                n += 1
            elif s == BLOCKED:
                out_s[slot] = BLOCKED  # wins over another beam's FREE
    for i in range(n):
        window[(out_y[i] - y + reach) * side + (out_x[i] - x + reach)] = -1
    return n


class IRSensor:
    """The paper's IR range sensors (three long-range, three short-range).

    Parameters
    ----------
    beams : sequence of IRBeam, optional
        The sensors; defaults to :data:`PAPER_BEAMS`.  Names must be unique.
    cell_cm : float
        Cell size in cm (the paper's 30 cm).
    noise_cm : float
        Standard deviation of the Gaussian range error, in cm (default 0).
    dropout : float
        Probability that a beam returns nothing on an observation (default 0).
    seed : int, numpy.random.Generator or None
        Seeds the noise and dropout; the same seed and the same calls give the
        same readings.

    Attributes
    ----------
    last_readings : list of (str, float or None)
        After each :meth:`observe`, one ``(beam name, distance_cm)`` per beam,
        in beam order; ``None`` when the beam reported nothing.

    Notes
    -----
    See the module docstring for the sensor model and what gets written.
    """

    name = "ir"

    def __init__(self, beams: Sequence[IRBeam] | None = None, cell_cm: float = 30.0,
                 noise_cm: float = 0.0, dropout: float = 0.0,
                 seed: int | np.random.Generator | None = None):
        beams = tuple(PAPER_BEAMS if beams is None else beams)
        if not beams:
            raise InputError("an IR sensor needs at least one beam")
        if not all(isinstance(b, IRBeam) for b in beams):
            raise InputError("beams must be IRBeam instances")
        names = [b.name for b in beams]
        if len(set(names)) != len(names):
            raise InputError(f"IR beam names must be unique, got {names}")
        if not (math.isfinite(cell_cm) and cell_cm > 0):
            raise InputError(f"cell_cm must be > 0, got {cell_cm!r}")
        if not (math.isfinite(noise_cm) and noise_cm >= 0):
            raise InputError(f"noise_cm must be >= 0, got {noise_cm!r}")
        if not 0.0 <= dropout <= 1.0:
            raise InputError(f"dropout must be within [0, 1], got {dropout!r}")
        self.beams = beams
        self.cell_cm = float(cell_cm)
        self.noise_cm = float(noise_cm)
        self.dropout = float(dropout)
        self.rng = np.random.default_rng(seed)
        self.last_readings: list[tuple[str, float | None]] = [(b.name, None) for b in beams]

        self._angles = np.radians([b.angle_deg for b in beams]).astype(np.float64)
        self._min_c = np.array([b.min_cm for b in beams], dtype=np.float64) / self.cell_cm
        self._max_c = np.array([b.max_cm for b in beams], dtype=np.float64) / self.cell_cm
        self._reach = math.ceil(float(self._max_c.max())) + 1
        # Scratch, allocated once; observe() allocates nothing map-sized.
        cap = ray_capacity(float(self._max_c.max()))
        self._ray_x = np.empty(cap, dtype=np.int64)
        self._ray_y = np.empty(cap, dtype=np.int64)
        self._ray_t = np.empty(cap, dtype=np.float64)
        self._window = np.full((2 * self._reach + 1) ** 2, -1, dtype=np.int64)
        out_cap = cap * len(beams)
        self._out_x = np.empty(out_cap, dtype=np.int64)
        self._out_y = np.empty(out_cap, dtype=np.int64)
        self._out_s = np.empty(out_cap, dtype=np.uint8)
        self._readings = np.empty(len(beams), dtype=np.float64)
        self._no_noise = np.zeros(len(beams), dtype=np.float64)
        self._no_drop = np.zeros(len(beams), dtype=np.bool_)

    @property
    def reach(self) -> int:
        """``ceil(longest max range in cells) + 1``."""
        return self._reach

    def observe(self, world: Grid, knowledge: Knowledge, x: int, y: int,
                heading_deg: float = 0.0, t: float = 0.0) -> np.ndarray:
        """Fire every beam from (x, y) with the robot facing ``heading_deg``.

        Updates :attr:`last_readings` and returns the ``(k, 2)`` array of
        cells (x, y) whose knowledge changed.
        """
        x, y = int(x), int(y)
        check_position(world.state, knowledge.state, x, y)
        if not math.isfinite(heading_deg):
            raise ValueError(f"heading must be finite, got {heading_deg!r}")
        k = len(self.beams)
        # Draw only what is used, so a noiseless sensor consumes no randomness.
        noise = (self.rng.normal(0.0, self.noise_cm / self.cell_cm, k)
                 if self.noise_cm > 0 else self._no_noise)
        dropped = self.rng.random(k) < self.dropout if self.dropout > 0 else self._no_drop
        n = _ir_kernel(world.state, x, y, math.radians(float(heading_deg)), self._angles,
                       self._min_c, self._max_c, noise, dropped, self._ray_x, self._ray_y,
                       self._ray_t, self._window, self._reach, self._out_x, self._out_y,
                       self._out_s, self._readings)
        self.last_readings = [
            (b.name, None if math.isnan(d) else self._to_cm(d, b))
            for b, d in zip(self.beams, self._readings.tolist())
        ]
        return knowledge.record(self._out_x[:n], self._out_y[:n], self._out_s[:n], t)

    def _to_cm(self, d_cells: float, beam: IRBeam) -> float:
        # Clip again after the unit change so a reading never leaves its
        # window by a rounding error.
        return min(max(d_cells * self.cell_cm, beam.min_cm), beam.max_cm)

    def __repr__(self) -> str:
        return (f"IRSensor({len(self.beams)} beams, cell_cm={self.cell_cm}, "
                f"noise_cm={self.noise_cm}, dropout={self.dropout})")
