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
* A ranger noise profile (``ranger_noise``, :mod:`dplusplus.sensing.noise`;
  ``none`` by default) then acts on each reading through the beam's Sharp
  model (:attr:`IRBeam.model`): voltage noise, the ADC's quantisation,
  dropouts and spurious short and long readings.  Unlike ``noise_cm`` it may
  make a reading longer than the true range, as a real ranger does.

What the readings write into the knowledge
------------------------------------------
Only the readings are used (:meth:`IRSensor.record`), never the true map: a
host that gets the ranges over a link from a real robot writes exactly what
this simulator writes (``dpp drive`` calls the same method).

* A cell is written FREE only if the beam entered it at a distance
  ``>= min_cm``: because of the fold-back, a reading cannot prove the part of
  the ray below the minimum range empty.  (With the defaults the short-range
  sensors, min 4 cm, cover the cells the long-range ones, min 20 cm, cannot.)
  The robot's own cell (entered at 0) is never written.
* Reading at distance d: the cells entered before d (and beyond the minimum)
  are FREE, the cell the reading ends in is BLOCKED.  Without noise that is
  the hit cell.  A reading that ends exactly where the beam passes a lattice
  corner does not say which of the three cells there stopped it (either side
  cell, or the diagonal one): it is written only when exactly one of them is
  not known FREE (from earlier knowledge or another beam of the same
  reading).  With noise a short reading marks the cell it ends in as a
  (phantom) obstacle; a reading is never longer than the true range (the
  beam physically stopped at the wall), so noise never reveals anything
  behind the first wall; a ranger noise profile's readings may (see above).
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
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..errors import InputError
from ..world.grid import BLOCKED, FREE, Grid
from .knowledge import Knowledge
from .noise import NONE, SHARP_MODELS, RangerNoise, sharp_model_for
from .raycast import CORNER_EPS, cast_ray, check_position, ray_capacity

if TYPE_CHECKING:
    from numpy.typing import NDArray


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
    model : str
        Which Sharp ranger it is (a key of
        :data:`~dplusplus.sensing.noise.SHARP_MODELS`), whose curve a ranger noise
        profile uses; by default the one whose range is nearest the window.
    """

    angle_deg: float
    min_cm: float
    max_cm: float
    name: str
    model: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.angle_deg) and math.isfinite(self.min_cm) and math.isfinite(self.max_cm)):
            raise InputError(f"IR beam {self.name!r}: angle and range must be finite")
        if not 0.0 <= self.min_cm < self.max_cm:
            raise InputError(
                f"IR beam {self.name!r}: need 0 <= min_cm < max_cm, got {self.min_cm} and {self.max_cm}"
            )
        if not self.model:
            # frozen: the default is filled in once, here
            object.__setattr__(self, "model", sharp_model_for(self.min_cm, self.max_cm).name)
        elif self.model not in SHARP_MODELS:
            raise InputError(
                f"IR beam {self.name!r}: unknown Sharp model {self.model!r}; known: {', '.join(SHARP_MODELS)}"
            )


#: Sharp GP2Y0A02YK0F detection window (cm).
GP2Y0A02_RANGE_CM: tuple[float, float] = (20.0, 150.0)
#: Sharp GP2D120 detection window (cm).
GP2D120_RANGE_CM: tuple[float, float] = (4.0, 30.0)

#: The paper's six sensors.  The angles are assumed (see the module docstring).
PAPER_BEAMS: tuple[IRBeam, ...] = (
    IRBeam(0.0, *GP2Y0A02_RANGE_CM, name="long_front", model="GP2Y0A02YK0F"),
    IRBeam(45.0, *GP2Y0A02_RANGE_CM, name="long_left", model="GP2Y0A02YK0F"),
    IRBeam(-45.0, *GP2Y0A02_RANGE_CM, name="long_right", model="GP2Y0A02YK0F"),
    IRBeam(0.0, *GP2D120_RANGE_CM, name="short_front", model="GP2D120"),
    IRBeam(90.0, *GP2D120_RANGE_CM, name="short_left", model="GP2D120"),
    IRBeam(-90.0, *GP2D120_RANGE_CM, name="short_right", model="GP2D120"),
)


#: A reading that saw nothing within the beam's maximum range (its cells are free).
NO_RETURN = math.inf
#: No usable reading: an object nearer than the minimum range (fold-back), or a dropout.
NO_READING = math.nan


@njit(cache=True)
def _sharp(d_true: float, lo: float, hi: float, noise: float, dropped: bool) -> float:
    """One beam's reading of an obstacle ``d_true`` away (``inf``: none in its way).

    The window, fold-back, noise and clipping rule of the module docstring,
    in whatever unit the arguments share.
    """
    if dropped:
        return math.nan
    if math.isinf(d_true):
        return math.inf
    if d_true < lo or d_true > hi:
        return math.nan  # fold-back below the minimum range: ambiguous
    return min(max(d_true + noise, lo), hi, d_true)


@njit(cache=True)
def _sharp_kernel(
    d_true: NDArray[np.float64],
    min_c: NDArray[np.float64],
    max_c: NDArray[np.float64],
    noise_c: NDArray[np.float64],
    dropped: NDArray[np.bool_],
    readings: NDArray[np.float64],
) -> None:
    """:func:`_sharp` for every beam, true ranges ``d_true`` given (in cells)."""
    for b in range(d_true.shape[0]):
        readings[b] = _sharp(d_true[b], min_c[b], max_c[b], noise_c[b], dropped[b])


@njit(cache=True)
def _measure_kernel(
    state: NDArray[np.uint8],
    x: int,
    y: int,
    heading_rad: float,
    angles: NDArray[np.float64],
    min_c: NDArray[np.float64],
    max_c: NDArray[np.float64],
    noise_c: NDArray[np.float64],
    dropped: NDArray[np.bool_],
    ray_x: NDArray[np.int64],
    ray_y: NDArray[np.int64],
    ray_t: NDArray[np.float64],
    readings: NDArray[np.float64],
) -> None:
    """What every beam reads from (x, y) on the true map, in cells.

    ``readings[i]`` receives a distance, ``inf`` (nothing within the maximum
    range) or NaN (fold-back below the minimum range, or dropped).  Noise
    ``noise_c[i]`` is added and the result clipped to the window; a reading is
    never longer than the true one (the beam stopped at the wall), so noise
    never reveals what lies behind it.
    """
    for b in range(angles.shape[0]):
        if dropped[b]:
            readings[b] = math.nan
            continue
        a = heading_rad + angles[b]
        # Map y grows down, so counter-clockwise (up the map) is -y.
        m, n_hit = cast_ray(state, x, y, math.cos(a), -math.sin(a), max_c[b], ray_x, ray_y, ray_t)
        d_true = math.inf if n_hit == 0 else ray_t[m - n_hit]
        readings[b] = _sharp(d_true, min_c[b], max_c[b], noise_c[b], False)


@njit(cache=True)
def _add(
    window: NDArray[np.int64],
    side: int,
    reach: int,
    x: int,
    y: int,
    cx: int,
    cy: int,
    s: int,
    out_x: NDArray[np.int64],
    out_y: NDArray[np.int64],
    out_s: NDArray[np.uint8],
    n: int,
) -> int:
    """Put cell (cx, cy) with state ``s`` into ``out_*`` once (BLOCKED wins); returns n."""
    k = (cy - y + reach) * side + (cx - x + reach)
    slot = window[k]
    if slot < 0:
        window[k] = n
        out_x[n] = cx
        out_y[n] = cy
        out_s[n] = s
        return n + 1
    if s == BLOCKED:
        out_s[slot] = BLOCKED  # wins over another beam's FREE
    return n


@njit(cache=True)
def _readings_kernel(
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
    tol: float,
    ray_x: NDArray[np.int64],
    ray_y: NDArray[np.int64],
    ray_t: NDArray[np.float64],
    window: NDArray[np.int64],
    reach: int,
    out_x: NDArray[np.int64],
    out_y: NDArray[np.int64],
    out_s: NDArray[np.uint8],
    corners: NDArray[np.int64],
) -> int:
    """The cells a set of readings proves FREE or BLOCKED; returns their number.

    ``empty`` is an all-FREE map of the world's size plus ``pad`` cells on
    every side: the beams are traced geometrically (whoever reads the ranges
    does not know the map), past the edge too, where a beam may graze a
    corner of the map's last cells.
    ``known`` is the knowledge before these readings.  A reading d (cells,
    known to within ``tol``) makes the cells entered before it (and at or
    beyond the minimum range) FREE and the cell it ends in BLOCKED.  A reading
    that ends where the beam passed a lattice corner names no single cell
    (either side cell or the diagonal one may have stopped it): the hit is
    written only if exactly one of the three is not known FREE (from
    ``known`` or another beam of these readings).  ``inf``: the cells entered
    within the window are FREE.  NaN: nothing.  ``window`` (``(2 reach +
    1)^2`` of -1) and ``corners`` (``(n_beams, 6)``) are scratch.
    """
    n = 0
    side = 2 * reach + 1
    h, w = known.shape
    n_corner = 0
    for b in range(angles.shape[0]):
        d = readings[b]
        if math.isnan(d):
            continue
        a = heading_rad + angles[b]
        length = max_c[b] if math.isinf(d) else d + tol
        m, _ = cast_ray(empty, x + pad, y + pad, math.cos(a), -math.sin(a), length, ray_x, ray_y, ray_t)
        n_free = m if math.isinf(d) else m - 1
        for i in range(1, n_free):  # slot 0 is the robot's own cell: never written
            cx = ray_x[i] - pad
            cy = ray_y[i] - pad
            # not provably free below the minimum range; nothing off the map
            if ray_t[i] >= min_c[b] and 0 <= cx < w and 0 <= cy < h:
                n = _add(window, side, reach, x, y, cx, cy, FREE, out_x, out_y, out_s, n)
        if math.isinf(d) or m < 2:
            continue
        j = m - 1
        hx, hy = ray_x[j] - pad, ray_y[j] - pad
        px, py = ray_x[j - 1] - pad, ray_y[j - 1] - pad
        if hx != px and hy != py and d - ray_t[j] <= tol:  # ends at a corner: resolved below
            corners[n_corner, 0] = hx
            corners[n_corner, 1] = hy
            corners[n_corner, 2] = hx
            corners[n_corner, 3] = py
            corners[n_corner, 4] = px
            corners[n_corner, 5] = hy
            n_corner += 1
        elif 0 <= hx < w and 0 <= hy < h:
            n = _add(window, side, reach, x, y, hx, hy, BLOCKED, out_x, out_y, out_s, n)
    for c in range(n_corner):
        open_n = 0
        ox = 0
        oy = 0
        for q in range(3):
            cx = corners[c, 2 * q]
            cy = corners[c, 2 * q + 1]
            if not (0 <= cx < w and 0 <= cy < h):
                continue
            if known[cy, cx] == FREE:
                continue
            slot = window[(cy - y + reach) * side + (cx - x + reach)]
            if slot >= 0 and out_s[slot] == FREE:
                continue
            open_n += 1
            ox = cx
            oy = cy
        if open_n == 1:
            n = _add(window, side, reach, x, y, ox, oy, BLOCKED, out_x, out_y, out_s, n)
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
    ranger_noise : RangerNoise, optional
        A ranger noise profile (:mod:`dplusplus.sensing.noise`) applied to each
        reading after ``noise_cm`` and ``dropout``, with each beam's Sharp model;
        the default ``none`` changes nothing.  Its spurious long readings and its
        voltage noise may make a reading longer than the true range.

    Attributes
    ----------
    last_readings : list of (str, float or None)
        After each :meth:`observe`, one ``(beam name, distance_cm)`` per beam,
        in beam order; ``None`` when the beam reported nothing.
    last_ranges_cm : list of float
        After each :meth:`record` (so after each :meth:`observe` too), the
        readings it was given, one per beam: a distance, ``inf`` (no return)
        or NaN (no reading); what a recording's range messages carry.

    Notes
    -----
    See the module docstring for the sensor model and what gets written.
    """

    name = "ir"

    def __init__(
        self,
        beams: Sequence[IRBeam] | None = None,
        cell_cm: float = 30.0,
        noise_cm: float = 0.0,
        dropout: float = 0.0,
        seed: int | np.random.Generator | None = None,
        ranger_noise: RangerNoise | None = None,
    ):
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
        self.ranger_noise = NONE if ranger_noise is None else ranger_noise
        if not isinstance(self.ranger_noise, RangerNoise):
            raise InputError(f"ranger_noise must be a RangerNoise, got {type(ranger_noise).__name__}")
        self._models = [SHARP_MODELS[b.model] for b in beams]
        self._windows = [(b.min_cm, b.max_cm) for b in beams]
        self.last_readings: list[tuple[str, float | None]] = [(b.name, None) for b in beams]
        self.last_ranges_cm: list[float] = [math.nan] * len(beams)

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
        self._corners = np.zeros((len(beams), 6), dtype=np.int64)
        self._empty = np.zeros((0, 0), dtype=np.uint8)  # all-FREE, the map's size and a margin

    @property
    def reach(self) -> int:
        """``ceil(longest max range in cells) + 1``."""
        return self._reach

    def observe(
        self, world: Grid, knowledge: Knowledge, x: int, y: int, heading_deg: float = 0.0, t: float = 0.0
    ) -> np.ndarray:
        """Fire every beam from (x, y) with the robot facing ``heading_deg``.

        :meth:`measure` on the true map, then :meth:`record` of those
        readings (the path a host that only gets the ranges takes too).
        Updates :attr:`last_readings` and returns the ``(k, 2)`` array of
        cells (x, y) whose knowledge changed.
        """
        check_position(world.state, knowledge.state, int(x), int(y))
        readings = self.measure(world, x, y, heading_deg)
        # A noisy profile's readings fall short of a wall by a little as often as long: the
        # tolerance a host would record them with keeps them naming the wall's cell.
        return self.record(knowledge, x, y, heading_deg, readings, t, self.ranger_noise.tolerance_cm)

    def measure(self, world: Grid, x: int, y: int, heading_deg: float = 0.0) -> list[float]:
        """What each beam reads from (x, y) on the true map, in cm.

        Returns
        -------
        list of float
            One per beam: a distance within the beam's window,
            :data:`NO_RETURN` (``inf``: nothing within its maximum range) or
            :data:`NO_READING` (NaN: fold-back below the minimum range, or a
            dropout).  Sets :attr:`last_readings`.
        """
        x, y = int(x), int(y)
        check_position(world.state, world.state, x, y)
        if not math.isfinite(heading_deg):
            raise ValueError(f"heading must be finite, got {heading_deg!r}")
        noise, dropped = self._draw()
        _measure_kernel(
            world.state,
            x,
            y,
            math.radians(float(heading_deg)),
            self._angles,
            self._min_c,
            self._max_c,
            noise,
            dropped,
            self._ray_x,
            self._ray_y,
            self._ray_t,
            self._readings,
        )
        self._lie()
        return self._readings_cm()

    def read(self, true_cm: Sequence[float]) -> list[float]:
        """What each beam reads when its ray meets an obstacle ``true_cm`` away.

        The same sensor model as :meth:`measure` (window, fold-back, noise,
        dropout, the same random draws), for ranges found by another
        geometry, e.g. a physics engine's ray casts.

        Parameters
        ----------
        true_cm : sequence of float
            One true range per beam, cm from the robot's centre; ``inf``
            when nothing lies within the beam's maximum range.

        Returns
        -------
        list of float
            As :meth:`measure` returns them.  Sets :attr:`last_readings`.
        """
        if len(true_cm) != len(self.beams):
            raise ValueError(f"{len(self.beams)} ranges expected, got {len(true_cm)}")
        d = np.array(true_cm, dtype=np.float64) / self.cell_cm
        if np.isnan(d).any() or (d < 0).any():
            raise ValueError(f"true ranges must be >= 0 or inf, got {list(true_cm)}")
        noise, dropped = self._draw()
        _sharp_kernel(d, self._min_c, self._max_c, noise, dropped, self._readings)
        self._lie()
        return self._readings_cm()

    def _draw(self) -> tuple[np.ndarray, np.ndarray]:
        """This observation's noise (cells) and dropouts, one per beam."""
        k = len(self.beams)
        # Draw only what is used, so a noiseless sensor consumes no randomness.
        noise = self.rng.normal(0.0, self.noise_cm / self.cell_cm, k) if self.noise_cm > 0 else self._no_noise
        dropped = self.rng.random(k) < self.dropout if self.dropout > 0 else self._no_drop
        return noise, dropped

    def _lie(self) -> None:
        """The ranger noise profile on this observation's readings (cells), in place."""
        if self.ranger_noise.is_none:
            return  # no draws: the readings and the random stream stay as they were
        cm = self.ranger_noise.measure(self._readings * self.cell_cm, self._models, self.rng, self._windows)
        self._readings[:] = cm / self.cell_cm

    def _readings_cm(self) -> list[float]:
        """The kernel's readings (cells) in cm; sets :attr:`last_readings`."""
        out = [
            d if not math.isfinite(d) else self._to_cm(d, b)
            for b, d in zip(self.beams, self._readings.tolist())
        ]
        self.last_readings = [(b.name, d if math.isfinite(d) else None) for b, d in zip(self.beams, out)]
        return out

    def record(
        self,
        knowledge: Knowledge,
        x: int,
        y: int,
        heading_deg: float,
        readings_cm: Sequence[float],
        t: float = 0.0,
        resolution_cm: float = 0.0,
    ) -> np.ndarray:
        """Write what the readings prove into ``knowledge``: the one path from
        ranges to cells, for this simulator and for a host driving a robot.

        Parameters
        ----------
        knowledge : Knowledge
            The robot's knowledge; the beams are traced on its size only.
        x, y, heading_deg
            The robot's cell and heading when it read them.
        readings_cm : sequence of float
            One per beam, as :meth:`measure` returns them (``inf``: no return,
            NaN: no reading).
        t : float
            Time stamp for the written cells.
        resolution_cm : float
            How far a reading may be from the true range by rounding (half
            the unit it travelled in), so it still names the cell it ended in.

        Returns
        -------
        numpy.ndarray
            ``(k, 2)`` cells (x, y) whose knowledge changed.
        """
        x, y = int(x), int(y)
        h, w = knowledge.state.shape
        if not (0 <= x < w and 0 <= y < h):
            raise ValueError(f"robot cell ({x}, {y}) is outside the {w}x{h} map")
        if not math.isfinite(heading_deg):
            raise ValueError(f"heading must be finite, got {heading_deg!r}")
        if len(readings_cm) != len(self.beams):
            raise ValueError(f"{len(self.beams)} readings expected, got {len(readings_cm)}")
        pad = self._reach + 1
        if self._empty.shape != (h + 2 * pad, w + 2 * pad):
            self._empty = np.zeros((h + 2 * pad, w + 2 * pad), dtype=np.uint8)
        self.last_ranges_cm = [float(d) for d in readings_cm]
        for i, d in enumerate(readings_cm):
            self._readings[i] = float(d) / self.cell_cm
        tol = CORNER_EPS + max(0.0, float(resolution_cm)) / self.cell_cm
        n = _readings_kernel(
            self._empty,
            pad,
            knowledge.state,
            x,
            y,
            math.radians(float(heading_deg)),
            self._angles,
            self._min_c,
            self._max_c,
            self._readings,
            tol,
            self._ray_x,
            self._ray_y,
            self._ray_t,
            self._window,
            self._reach,
            self._out_x,
            self._out_y,
            self._out_s,
            self._corners,
        )
        return knowledge.record(self._out_x[:n], self._out_y[:n], self._out_s[:n], t)

    def _to_cm(self, d_cells: float, beam: IRBeam) -> float:
        # Clip again after the unit change so a reading never leaves its
        # window by a rounding error.
        return min(max(d_cells * self.cell_cm, beam.min_cm), beam.max_cm)

    def __repr__(self) -> str:
        return (
            f"IRSensor({len(self.beams)} beams, cell_cm={self.cell_cm}, "
            f"noise_cm={self.noise_cm}, dropout={self.dropout})"
        )
