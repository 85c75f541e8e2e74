"""Rangers that lie: a noise model of the paper's two Sharp infrared rangers.

A Sharp ranger puts out a voltage that falls with distance; the robot's ADC
samples it and its driver turns the code back into a distance.  Each step has
its own error, and this module models them in that order:

1. **The curve.**  The mean output voltage at distance ``d`` (cm) is
   ``V(d) = a / (d + b) + c`` over the working range, a fit (least squares on
   the voltage) to points read off the typical curve of each datasheet's
   "analog output voltage vs distance to reflective object" figure
   (:attr:`SharpModel.points`; docs/worlds.md names the datasheets).
2. **Voltage noise.**  Gaussian, ``sigma_v`` volts, on the voltage: the curve
   flattens with distance, so the same noise is a larger error in cm far away.
3. **The ADC.**  ``adc_bits`` bits (10) over ``vref`` (5 V): the code's
   voltage (the middle of its step) goes back through the same curve, so the
   readings are quantised non-linearly, coarser far away.  ``adc_bits=0``
   leaves the voltage unquantised (for a simulated ADC downstream).
4. **Events.**  Per reading, with small rates: a *dropout* (no reading at
   all), a *spurious short* reading (a voltage uniformly between the true one
   and the minimum range's: a phantom obstacle nearer than the truth, or,
   where nothing is in range, anywhere in the window) or a *spurious long*
   one (a voltage uniformly between the true one and the maximum range's:
   the obstacle seen further away than it is).

Readings are clipped to the beam's window (the driver saturates).  A beam
with nothing in range (``inf``) stays ``inf`` except for a spurious short
reading; one with no usable reading (NaN: an object inside the minimum range)
stays NaN.

Profiles are named (:data:`PROFILES`): ``none`` changes nothing and draws no
random numbers, so that the sensor's readings without a profile are kept exactly; ``sharp`` is the
model above with :data:`SHARP`'s values.  :func:`parse_profile` reads the
``--ranger-noise`` option: ``none``, ``sharp``, or ``NAME:KEY=VALUE,...``
(``sharp:scale=2`` doubles the voltage noise and the three event rates).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError, parse_float, quote

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class SharpModel:
    """One Sharp ranger's typical output curve ``V(d) = a / (d + b) + c``.

    Attributes
    ----------
    name : str
        The part number.
    datasheet : str
        The datasheet it comes from (title and document number).
    min_cm, max_cm : float
        Its measuring range.
    a, b, c : float
        The fitted curve (V cm, cm, V).
    points : tuple of (float, float)
        The ``(cm, V)`` points read off the datasheet's typical curve that
        ``a, b, c`` were fitted to.
    """

    name: str
    datasheet: str
    min_cm: float
    max_cm: float
    a: float
    b: float
    c: float
    points: tuple[tuple[float, float], ...]

    def volts(self, d_cm: ArrayLike) -> NDArray[np.float64]:
        """The mean output voltage at ``d_cm`` (the fitted curve)."""
        return np.asarray(self.a / (np.asarray(d_cm, dtype=np.float64) + self.b) + self.c, dtype=np.float64)

    def distance(self, volts: ArrayLike) -> NDArray[np.float64]:
        """The distance (cm) the curve gives ``volts``; ``inf`` at or below ``c``."""
        v = np.asarray(volts, dtype=np.float64) - self.c
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(v > 0, self.a / np.where(v > 0, v, 1.0) - self.b, np.inf)
        return np.asarray(d, dtype=np.float64)


# Points (cm, V) read off each datasheet's typical curve (white paper, 90 % reflectance);
# the same points as the firmware's tables (firmware/src/ir.c), so both agree.
_LONG_POINTS = (
    (20.0, 2.50), (25.0, 2.20), (30.0, 2.00), (35.0, 1.75), (40.0, 1.55), (50.0, 1.25),
    (60.0, 1.05), (70.0, 0.90), (80.0, 0.80), (90.0, 0.72), (100.0, 0.65), (110.0, 0.59),
    (120.0, 0.54), (130.0, 0.50), (140.0, 0.46), (150.0, 0.42),
)  # fmt: skip
_SHORT_POINTS = (
    (4.0, 2.75), (5.0, 2.30), (6.0, 1.95), (7.0, 1.70), (8.0, 1.50), (10.0, 1.25),
    (12.0, 1.08), (14.0, 0.95), (16.0, 0.85), (18.0, 0.76), (20.0, 0.69), (22.0, 0.63),
    (24.0, 0.58), (26.0, 0.54), (28.0, 0.50), (30.0, 0.45),
)  # fmt: skip

#: Sharp GP2Y0A02YK0F, 20-150 cm (the paper's long-range rangers).
GP2Y0A02YK0F = SharpModel(
    "GP2Y0A02YK0F",
    "Sharp GP2Y0A02YK0F data sheet, Sheet No. E4-A00101EN",
    20.0,
    150.0,
    a=91.4757,
    b=13.9650,
    c=-0.15158,
    points=_LONG_POINTS,
)
#: Sharp GP2D120, 4-30 cm (the paper's short-range rangers).
GP2D120 = SharpModel(
    "GP2D120",
    "Sharp GP2D120 data sheet (GP2D120 Optoelectronic Device)",
    4.0,
    30.0,
    a=12.8669,
    b=0.7890,
    c=0.06198,
    points=_SHORT_POINTS,
)
#: Both datasheets' measuring period (38.3 ms typical): how long a ranger holds a reading, s.
SAMPLE_PERIOD_S = 0.0383
#: The range tolerance (cm) a noisy profile's readings are recorded with by the simulator: that
#: of a host reading the firmware's ADC (``dpp drive --range-tolerance``, docs/firmware.md).
READING_TOLERANCE_CM = 2.5
#: The Sharp models by part number.
SHARP_MODELS: dict[str, SharpModel] = {m.name: m for m in (GP2Y0A02YK0F, GP2D120)}


def sharp_model_for(min_cm: float, max_cm: float) -> SharpModel:
    """The Sharp model whose measuring range is nearest ``[min_cm, max_cm]`` (on a log scale)."""
    lo, hi = max(float(min_cm), 0.1), max(float(max_cm), 0.2)

    def gap(m: SharpModel) -> float:
        return abs(math.log(lo / m.min_cm)) + abs(math.log(hi / m.max_cm))

    return min(SHARP_MODELS.values(), key=gap)


@dataclass(frozen=True)
class RangerNoise:
    """A ranger noise profile (see the module docstring).

    Attributes
    ----------
    name : str
        The profile's name (``none``, ``sharp``).
    sigma_v : float
        Gaussian noise on the output voltage, V.
    dropout, short_rate, long_rate : float
        Per reading, the probability of no reading, of a spurious short one
        and of a spurious long one (together at most 1).
    adc_bits : int
        The ADC's resolution (0: no quantisation).
    vref : float
        The ADC's reference voltage, V.
    """

    name: str = "none"
    sigma_v: float = 0.0
    dropout: float = 0.0
    short_rate: float = 0.0
    long_rate: float = 0.0
    adc_bits: int = 0
    vref: float = 5.0

    def __post_init__(self) -> None:
        for label, v in (("sigma_v", self.sigma_v), ("vref", self.vref)):
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"ranger noise {self.name!r}: {label} must be >= 0, got {v!r}")
        rates = (self.dropout, self.short_rate, self.long_rate)
        if not all(math.isfinite(r) and 0.0 <= r <= 1.0 for r in rates) or sum(rates) > 1.0:
            raise InputError(
                f"ranger noise {self.name!r}: dropout, short and long rates must be within [0, 1] "
                f"and add up to at most 1, got {rates}"
            )
        if int(self.adc_bits) != self.adc_bits or not 0 <= self.adc_bits <= 24:
            raise InputError(f"ranger noise {self.name!r}: adc_bits must be 0-24, got {self.adc_bits!r}")
        if self.adc_bits and self.vref <= 0:
            raise InputError(f"ranger noise {self.name!r}: vref must be > 0 with an ADC")

    @property
    def tolerance_cm(self) -> float:
        """How far short of a wall its readings may be and still name the wall's cell when
        recorded: :data:`READING_TOLERANCE_CM`, 0 for a profile that changes nothing."""
        return 0.0 if self.is_none else READING_TOLERANCE_CM

    @property
    def is_none(self) -> bool:
        """True when it changes nothing (the readings pass through, no draws)."""
        return (
            self.sigma_v == 0 and self.dropout == 0 and self.short_rate == 0 and self.long_rate == 0
        ) and self.adc_bits == 0

    def scaled(self, k: float) -> RangerNoise:
        """This profile with the voltage noise and the three event rates times ``k``."""
        if not (math.isfinite(k) and k >= 0):
            raise InputError(f"ranger noise scale must be a number >= 0, got {k!r}")
        return dataclasses.replace(
            self,
            sigma_v=self.sigma_v * k,
            dropout=self.dropout * k,
            short_rate=self.short_rate * k,
            long_rate=self.long_rate * k,
        )

    def without_adc(self) -> RangerNoise:
        """This profile without its ADC step, for a ranger whose voltage a simulated ADC samples."""
        return self if self.adc_bits == 0 else dataclasses.replace(self, adc_bits=0)

    def quantise(self, volts: NDArray[np.float64]) -> NDArray[np.float64]:
        """The voltage of the ADC code ``volts`` falls in (the middle of its step)."""
        if self.adc_bits == 0:
            return volts
        steps = float(1 << int(self.adc_bits))
        code = np.clip(np.floor(volts / self.vref * steps), 0.0, steps - 1.0)
        return np.asarray((code + 0.5) * self.vref / steps, dtype=np.float64)

    def measure(
        self,
        true_cm: ArrayLike,
        models: Sequence[SharpModel],
        rng: np.random.Generator,
        window: Sequence[tuple[float, float]] | None = None,
    ) -> NDArray[np.float64]:
        """What the rangers read when the noiseless readings are ``true_cm``.

        Parameters
        ----------
        true_cm : array_like of float
            One per ranger: a distance (cm), ``inf`` (nothing in range) or
            NaN (no usable reading).
        models : sequence of SharpModel
            Each ranger's model (its curve).
        rng : numpy.random.Generator
            The draws; a profile that :attr:`is_none` draws nothing.
        window : sequence of (float, float), optional
            Each ranger's ``(min_cm, max_cm)``; defaults to its model's range.

        Returns
        -------
        numpy.ndarray
            The readings, in the same convention, clipped to each window.
        """
        d = np.array(true_cm, dtype=np.float64, ndmin=1)
        n = d.shape[0]
        if len(models) != n:
            raise ValueError(f"{n} readings but {len(models)} ranger models")
        if self.is_none:
            return d
        win = [(m.min_cm, m.max_cm) for m in models] if window is None else list(window)
        lo = np.array([w[0] for w in win], dtype=np.float64)
        hi = np.array([w[1] for w in win], dtype=np.float64)
        a = np.array([m.a for m in models])
        b = np.array([m.b for m in models])
        c = np.array([m.c for m in models])
        # The same draws whatever the readings are, so a seed fixes them all.
        event = rng.random(n)
        where = rng.random(n)
        noise = rng.normal(0.0, self.sigma_v, n) if self.sigma_v > 0 else np.zeros(n)

        finite = np.isfinite(d)
        v_lo = a / (np.maximum(lo, 0.0) + b) + c  # the window's ends in volts
        v_hi = a / (hi + b) + c
        v_true = np.where(finite, a / (np.where(finite, d, 0.0) + b) + c, v_hi)
        dropped = event < self.dropout
        short = ~dropped & (event < self.dropout + self.short_rate) & ~np.isnan(d)
        long = ~dropped & ~short & (event < self.dropout + self.short_rate + self.long_rate) & finite
        v = v_true + noise
        v = np.where(short, v_true + where * (v_lo - v_true), v)
        v = np.where(long, v_true - where * (v_true - v_hi), v)
        vq = self.quantise(v)
        with np.errstate(divide="ignore", invalid="ignore"):
            back = np.where(vq > c, a / np.where(vq > c, vq - c, 1.0) - b, np.inf)
        reading = np.clip(back, lo, hi)
        out = np.where(finite | short, reading, d)
        out = np.where(dropped, np.nan, out)
        return np.asarray(out, dtype=np.float64)


#: No noise: the readings as they were, no random numbers drawn.
NONE = RangerNoise("none")
#: The Sharp rangers as the module docstring models them.
SHARP = RangerNoise("sharp", sigma_v=0.010, dropout=0.01, short_rate=0.005, long_rate=0.005, adc_bits=10)
#: The named profiles of ``--ranger-noise``.
PROFILES: dict[str, RangerNoise] = {p.name: p for p in (NONE, SHARP)}

# SPEC keys: what each sets on the named profile.
_KEYS = {
    "sigma_v": "sigma_v",
    "dropout": "dropout",
    "short": "short_rate",
    "long": "long_rate",
    "adc_bits": "adc_bits",
}


def parse_profile(text: str, label: str = "--ranger-noise") -> RangerNoise:
    """``none``, ``sharp`` or ``NAME:KEY=VALUE,...`` -> the profile.

    Keys: ``scale`` (the voltage noise and the event rates times it, applied
    after the others), ``sigma_v`` (V), ``dropout``, ``short``, ``long``
    (rates) and ``adc_bits``.

    Raises
    ------
    InputError
        One line naming ``label``, for an unknown name or key or a bad value.
    """
    name, colon, rest = text.strip().partition(":")
    if name not in PROFILES:
        raise InputError(f"{label}: unknown profile {quote(name)}; known: {', '.join(PROFILES)}")
    profile = PROFILES[name]
    changes: dict[str, Any] = {}
    scale = 1.0
    if colon and not rest.strip():
        raise InputError(f"{label}: nothing after {quote(name + ':')}; give KEY=VALUE or just {name}")
    for item in (p.strip() for p in rest.split(",")) if colon else ():
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or (key not in _KEYS and key != "scale"):
            raise InputError(
                f"{label}: expected KEY=VALUE with KEY one of scale, {', '.join(_KEYS)}; got {quote(item)}"
            )
        number = parse_float(value.strip())
        if number is None:
            raise InputError(f"{label}: {key} must be a number, got {quote(value.strip())}")
        if not math.isfinite(number) or number < 0:
            raise InputError(f"{label}: {key} must be a finite number >= 0, got {quote(value.strip())}")
        if key == "scale":
            scale = number
        elif key == "adc_bits":
            if number != int(number):
                raise InputError(f"{label}: adc_bits must be a whole number, got {quote(value.strip())}")
            changes["adc_bits"] = int(number)
        else:
            changes[_KEYS[key]] = number
    try:
        return dataclasses.replace(profile, **changes).scaled(scale)
    except InputError as exc:
        raise InputError(f"{label}: {exc}") from None
