"""Every sensor by its CLI name, built with one call (as planners are).

The factories import their sensor's module only when called, so listing the
names (``dpp navigate --help``) loads no kernel.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..errors import InputError
from .sensors import Sensor


def _window(reach: int, seed: int, **options: Any) -> Sensor:
    from .sensors import WindowSensor

    return WindowSensor(reach, **options)


def _los(reach: int, seed: int, **options: Any) -> Sensor:
    from .los import LineOfSightSensor

    return LineOfSightSensor(reach, **options)


def _ir(reach: int, seed: int, **options: Any) -> Sensor:
    # The beams' own ranges fix what the IR sensor sees; ``reach`` does not apply.
    from .ir import IRSensor

    return IRSensor(seed=seed, **options)


#: name -> (factory(reach, seed, **options), one-line description)
SENSORS: dict[str, tuple[Callable[..., Sensor], str]] = {
    "window": (_window, "sees the whole square of half-width S around the robot, through walls"),
    "los": (_los, "line of sight: the cells within radius S that no wall hides"),
    "ir": (_ir, "the paper's six infrared rays (their ranges are fixed; S does not apply)"),
}


def make_sensor(name: str, reach: int = 10, seed: int = 0, **options: Any) -> Sensor:
    """Build the sensor called ``name`` (see :data:`SENSORS`).

    Parameters
    ----------
    name : str
        ``"window"``, ``"los"`` or ``"ir"``.
    reach : int
        Window half-width or line-of-sight radius, cells (ignored by ``"ir"``).
    seed : int
        Seeds the sensor's noise (``"ir"``; the others are exact).
    **options
        Passed to the sensor's class (e.g. ``noise_cm``, ``dropout`` for ``"ir"``).

    Raises
    ------
    InputError
        For an unknown name or a bad value.
    """
    if name not in SENSORS:
        raise InputError(f"unknown sensor {name!r}; known: {', '.join(SENSORS)}")
    return SENSORS[name][0](reach, seed, **options)
