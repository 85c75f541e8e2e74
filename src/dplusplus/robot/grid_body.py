"""A robot body on a grid map: the simulated half of ``dpp robot-sim``.

It moves in whole cells with the diffdrive durations (a quarter turn in
``turn_s``, one cell in ``forward_s``), reads the paper's six IR rangers from
the true map with :meth:`dplusplus.sensing.ir.IRSensor.measure`, and keeps
encoder counts and a gyro yaw consistent with the motions it made.  A motion
halted before its time does not happen (the body stays in its cell, facing
its way).  Driving into a blocked cell is a collision: counted, and the body
stays where it was, its encoders unchanged (which is how the firmware tells).
"""

from __future__ import annotations

from ..link.messages import Heading, Op, SensorSpec
from ..sensing.ir import PAPER_BEAMS, IRSensor
from ..sensing.noise import RangerNoise
from ..world.grid import BLOCKED, Grid
from ..world.motion import HEADING_DEG, check_duration
from .firmware import STEP, encode_ranges, sensor_specs

#: Encoder counts per cell driven (per wheel) and per quarter turn in place.
COUNTS_PER_CELL = 1000
COUNTS_PER_TURN = 400


class GridBody:
    """The body of a simulated robot on ``grid``.

    Parameters
    ----------
    grid : Grid
        The true map.
    x, y : int
        The start cell (free).
    heading : Heading
        The way it faces.
    turn_s, forward_s : float
        Durations of a quarter turn and of one cell forward, s.
    cell_mm : int
        The side of a cell (the paper: 300 mm).
    ranger_noise : RangerNoise, optional
        The rangers' noise profile (:mod:`dplusplus.sensing.noise`; default none).
    seed : int
        Seeds the rangers' noise.
    """

    def __init__(
        self,
        grid: Grid,
        x: int,
        y: int,
        heading: Heading,
        *,
        turn_s: float = 0.5,
        forward_s: float = 0.6,
        cell_mm: int = 300,
        ranger_noise: RangerNoise | None = None,
        seed: int = 0,
    ) -> None:
        grid.check_cell((x, y), "start")
        self.grid = grid
        self.x, self.y, self.heading = int(x), int(y), Heading(heading)
        self.turn_s = check_duration("--turn-s", turn_s)
        self.forward_s = check_duration("--forward-s", forward_s)
        self.cell_mm = int(cell_mm)
        self.ticks_per_cell = COUNTS_PER_CELL
        self.ir = IRSensor(PAPER_BEAMS, cell_cm=cell_mm / 10.0, seed=seed, ranger_noise=ranger_noise)
        self.sensors: tuple[SensorSpec, ...] = sensor_specs(PAPER_BEAMS)
        self.collisions = 0
        self.enc = [0, 0]
        self.yaw = 0
        self._op: Op | None = None
        self._until = 0.0

    @property
    def heading_deg(self) -> float:
        """The heading in degrees, as the rangers' angles are measured."""
        return HEADING_DEG[self.heading.name]

    def start(self, op: Op, now: float) -> None:
        """Begin ``op`` at ``now``; it completes after the forward or the turn duration."""
        self._op = op
        self._until = now + (self.forward_s if op == Op.FORWARD else self.turn_s)

    def done(self, now: float) -> bool:
        """Whether the motion begun last has finished by ``now``; a finished one is applied then.

        A FORWARD into a wall or off the map leaves the robot where it is, its encoders
        unchanged, and counts a collision; a turn moves the encoders and the gyro.
        """
        if self._op is None:
            return True
        if now < self._until:
            return False
        op, self._op = self._op, None
        if op == Op.FORWARD:
            dx, dy = STEP[self.heading]
            nx, ny = self.x + dx, self.y + dy
            if not self.grid.in_bounds(nx, ny) or self.grid.state[ny, nx] == BLOCKED:
                self.collisions += 1  # it would have hit the wall: it stays
            else:
                self.x, self.y = nx, ny
                self.enc[0] += COUNTS_PER_CELL
                self.enc[1] += COUNTS_PER_CELL
        else:
            turn = -1 if op == Op.LEFT else 1
            self.heading = Heading((self.heading + turn) % 4)
            self.enc[0] += turn * COUNTS_PER_TURN
            self.enc[1] -= turn * COUNTS_PER_TURN
            self.yaw -= turn * 9000  # counter-clockwise positive
        return True

    def halt(self, now: float) -> None:
        """Drop the motion under way: it never completes."""
        self._op = None

    def ranges_mm(self) -> tuple[int, ...]:
        """The IR rangers' readings from the robot's cell and heading, mm (encoded for the link)."""
        return encode_ranges(self.ir.measure(self.grid, self.x, self.y, self.heading_deg))

    def encoders(self) -> tuple[int, int]:
        """Left and right wheel encoder counts since power-up."""
        return self.enc[0], self.enc[1]

    def yaw_cdeg(self) -> int:
        """Gyro yaw since power-up, hundredths of a degree, counter-clockwise positive."""
        return self.yaw
