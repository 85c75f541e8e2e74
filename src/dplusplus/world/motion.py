"""Motion models: how a decided cell becomes timed actions.

* :class:`PointRobot` (default, the paper's simulations): 8-connected, one
  cell per control cycle.
* :class:`DiffDrive` (the paper's robot, section 3 and Fig. 19): two driven
  wheels, 4-connected, a heading N/E/S/W and three actions: ``left`` and
  ``right`` (turn 90 degrees in place) and ``forward`` (one cell along the
  heading), each with its own duration.  A half turn is two ``right`` turns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError

# Headings as (dx, dy) on the map (y grows down): north points up.
HEADINGS = {"N": (0, -1), "E": (1, 0), "S": (0, 1), "W": (-1, 0)}
_ORDER = ("N", "E", "S", "W")  # clockwise
HEADING_DEG = {"E": 0.0, "N": 90.0, "W": 180.0, "S": 270.0}


Cell = tuple[int, int]

#: The longest action (or control cycle) a motion model accepts, s: longer
#: ones are unit mistakes, and would let moving objects take millions of
#: steps while the robot carries out one action.
MAX_ACTION_S = 3600.0


def check_duration(label: str, value: float, *, zero_ok: bool = False) -> float:
    """``value`` as a float if it is a duration a motion model accepts, else :class:`InputError`."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{label} must be a number of seconds, got {value!r}") from None
    if not (math.isfinite(v) and (v >= 0 if zero_ok else v > 0) and v <= MAX_ACTION_S):
        bound = ">= 0" if zero_ok else "> 0"
        raise InputError(
            f"{label} must be a finite number of seconds {bound} and at most {MAX_ACTION_S:g}, got {value!r}"
        )
    return v


def check_heading(heading: object) -> str:
    """``heading`` if it is one of ``N``, ``E``, ``S``, ``W``, else :class:`InputError`."""
    if not isinstance(heading, str) or heading not in HEADINGS:
        raise InputError(f"heading must be one of N, E, S, W, got {heading!r}")
    return heading


class MotionModel:
    """The interface the simulator drives a robot through.

    A model turns a decided neighbour cell into timed actions
    (:meth:`actions_to`), carries each out (:meth:`apply`) and says how long
    it takes (:meth:`duration`); the simulator's clock and the moving objects
    advance by that duration.
    """

    name = "motion"
    #: The connectivity the planners must search (a 4-connected robot needs a 4-connected plan).
    connectivity = 8
    #: Whether a run keeps the list of actions (``NavResult.actions``); the
    #: simulated time is then the sum of their durations.
    records_actions = False
    #: Every action the model knows, ``"wait"`` (stand still for a cycle) included.
    actions: tuple[str, ...] = ("wait",)

    @property
    def heading_deg(self) -> float:
        """Direction the robot faces, degrees counter-clockwise from east (the
        sensors that look one way read it)."""
        return 0.0

    def actions_to(self, here: Cell, there: Cell) -> list[str]:
        """The actions that take the robot from ``here`` to the neighbour ``there``."""
        raise NotImplementedError

    def apply(self, action: str, here: Cell, there: Cell) -> Cell:
        """Carry out one action (towards ``there``); returns the robot's cell afterwards."""
        raise NotImplementedError

    def duration(self, action: str) -> float:
        """How long ``action`` takes, s."""
        raise NotImplementedError

    def turns(self, action: str) -> bool:
        """Whether the robot faces a new way after ``action`` (its sensors are read again)."""
        return False

    def guarded(self, action: str) -> bool:
        """Whether the robot checks its knowledge of the target cell just before
        ``action`` and holds back if it is known blocked (an object it saw after turning)."""
        return False

    def longest_duration(self) -> float:
        """The longest of its actions, s: bounds what the world does during one action."""
        return max(self.duration(a) for a in self.actions)


@dataclass
class PointRobot(MotionModel):
    """One cell (8 directions) per control cycle of ``cycle_s`` seconds."""

    cycle_s: float = 0.020
    name = "point"
    connectivity = 8
    actions = ("move", "wait")
    heading_deg: float = 0.0

    def __post_init__(self) -> None:
        # A cycle of 0 s is allowed: time then stands still (objects never move).
        self.cycle_s = check_duration("cycle time", self.cycle_s, zero_ok=True)

    def actions_to(self, here: Cell, there: Cell) -> list[str]:
        """One ``move`` action: a point robot steps straight to any neighbour."""
        return ["move"]

    def apply(self, action: str, here: Cell, there: Cell) -> Cell:
        """Carry out one action; returns the robot's cell afterwards."""
        if action == "wait" or there == here:
            return here
        # Heading follows the last move (the IR sensors look that way).
        self.heading_deg = math.degrees(math.atan2(-(there[1] - here[1]), there[0] - here[0])) % 360.0
        return there

    def duration(self, action: str) -> float:
        """One control cycle, whatever the action."""
        return self.cycle_s


@dataclass
class DiffDrive(MotionModel):
    """The paper's differential-drive robot on 30 cm cells.

    Default durations (the paper gives none): ``forward`` 0.6 s (one 30 cm
    cell at 0.5 m/s), ``left``/``right`` 0.5 s (a 90-degree turn in place),
    ``wait`` one control cycle.
    """

    heading: str = "E"
    forward_s: float = 0.6
    turn_s: float = 0.5
    wait_s: float = 0.020
    name = "diffdrive"
    connectivity = 4
    records_actions = True
    actions = ("forward", "left", "right", "wait")

    def __post_init__(self) -> None:
        check_heading(self.heading)
        self.forward_s = check_duration("forward duration", self.forward_s)
        self.turn_s = check_duration("turn duration", self.turn_s)
        self.wait_s = check_duration("wait duration", self.wait_s)

    @property
    def heading_deg(self) -> float:
        """The heading's angle in degrees, as the sensors take it."""
        return HEADING_DEG[self.heading]

    def actions_to(self, here: Cell, there: Cell) -> list[str]:
        """Turns that face ``there`` (a 4-neighbour), then ``forward``."""
        d = (there[0] - here[0], there[1] - here[1])
        want = next((h for h, v in HEADINGS.items() if v == d), None)
        if want is None:
            raise ValueError(f"diffdrive moves one cell along an axis, not {here} -> {there}")
        turns = (_ORDER.index(want) - _ORDER.index(self.heading)) % 4
        return {0: [], 1: ["right"], 2: ["right", "right"], 3: ["left"]}[turns] + ["forward"]

    def apply(self, action: str, here: Cell, there: Cell) -> Cell:
        """Carry out one action; returns the robot's cell afterwards."""
        i = _ORDER.index(self.heading)
        if action == "right":
            self.heading = _ORDER[(i + 1) % 4]
        elif action == "left":
            self.heading = _ORDER[(i - 1) % 4]
        elif action == "forward":
            dx, dy = HEADINGS[self.heading]
            return (here[0] + dx, here[1] + dy)
        return here

    def duration(self, action: str) -> float:
        """How long ``action`` takes, s: a cell forward, a quarter turn, or a wait."""
        return {"forward": self.forward_s, "left": self.turn_s, "right": self.turn_s, "wait": self.wait_s}[
            action
        ]

    def turns(self, action: str) -> bool:
        """Whether ``action`` is a turn (the sensors are read again after it)."""
        return action in ("left", "right")

    def guarded(self, action: str) -> bool:
        """Whether the target cell is checked before ``action``: only before ``forward``."""
        # After a turn the robot may see an object in front: it does not drive into it.
        return action == "forward"
