"""The robot's re-localisation against the walls it has seen, and the firmware taking its cell
(plain Python, no MuJoCo)."""

from __future__ import annotations

import math

import numpy as np

from dplusplus.link.messages import Heading
from dplusplus.robot.firmware import Firmware
from dplusplus.robot.grid_body import GridBody
from dplusplus.robot.localise import Beam, WallMemory
from dplusplus.world.grid import Grid

#: The paper's six rangers: long ahead and at +-45 degrees, short ahead and to each side.
BEAMS = [
    Beam(0.0, 0.2, 1.5),
    Beam(math.radians(45), 0.2, 1.5),
    Beam(math.radians(-45), 0.2, 1.5),
    Beam(0.0, 0.04, 0.3),
    Beam(math.radians(90), 0.04, 0.3),
    Beam(math.radians(-90), 0.04, 0.3),
]
C = 0.3

# A corridor two cells wide, running east, walled above, below and at its east end:
#   row j = 2: wall      ##########
#   rows 0, 1: floor     ........ #
#   row j = -1: wall     ##########
WALLS = {(i, 2) for i in range(-1, 10)} | {(i, -1) for i in range(-1, 10)} | {(9, 0), (9, 1)}


def true_reading(x: float, y: float, yaw: float, beam: Beam) -> float:
    """What a noise-free ranger reads in the corridor (m, inf for nothing in its window)."""
    a = yaw + beam.angle
    d = 0.0
    while d <= beam.max_m:
        if (math.floor((x + d * math.cos(a)) / C), math.floor((y + d * math.sin(a)) / C)) in WALLS:
            return d if d >= beam.min_m else math.nan
        d += 0.001
    return math.inf


def readings(x: float, y: float, yaw: float = 0.0) -> list[float]:
    return [true_reading(x, y, yaw, b) for b in BEAMS]


def learnt_memory() -> WallMemory:
    """A memory that drove both lanes of the corridor east, its estimate true (a few mm off)."""
    mem = WallMemory(BEAMS, C)
    for lane in (0, 1):
        for i in range(9):
            for _ in range(3):  # read as often as a robot checks while it drives past: full evidence
                x, y = (i + 0.5) * C, (lane + 0.5) * C
                mem.learn(x + 0.004, y - 0.003, 0.0, readings(x, y))
    return mem


def test_an_estimate_the_walls_agree_with_is_kept():
    mem = learnt_memory()
    x, y = 4.5 * C + 0.003, 0.5 * C - 0.002  # millimetres off: dead reckoning's usual
    assert mem.relocalise(x, y, 0.0, readings(x, y)) is None
    assert mem.trusted and mem.fixes == 0


def test_a_shove_to_the_next_lane_is_found():
    # An object shoved the robot 25 cm across the corridor into the upper lane; the encoders
    # saw nothing, so the estimate still says the lower lane's centre.
    mem = learnt_memory()
    true_x, true_y = 4.5 * C, 0.5 * C + 0.25
    fix = mem.relocalise(4.5 * C, 0.5 * C, 0.0, readings(true_x, true_y))
    assert fix is not None
    assert math.hypot(fix[0] - true_x, fix[1] - true_y) < 0.01
    assert mem.fixes == 1


def test_a_shove_along_the_corridor_is_found_from_its_end_wall():
    mem = learnt_memory()
    true_x, true_y = 7.5 * C + 0.22, 0.5 * C
    fix = mem.relocalise(7.5 * C, 0.5 * C, 0.0, readings(true_x, true_y))
    assert fix is not None
    assert math.hypot(fix[0] - true_x, fix[1] - true_y) < 0.01


def test_an_object_in_view_does_not_move_the_estimate():
    # Something nearer than the wall ahead and beside: short readings, which an object explains.
    mem = learnt_memory()
    x, y = 4.5 * C, 0.5 * C
    r = readings(x, y)
    r[0], r[1], r[3] = 0.25, 0.3, 0.2
    assert mem.relocalise(x, y, 0.0, r) is None


def test_a_wall_an_object_made_does_not_move_the_estimate_when_it_has_gone():
    # An object waited two cells ahead long enough to be remembered as a wall (four looks at a
    # cell seen open before); it has walked off, and the long ranger now reads the end wall through its cell. The walls
    # seen at full evidence agree with the estimate: it stays, and learning clears the cell.
    mem = learnt_memory()
    x, y = 4.5 * C, 0.5 * C
    seen = readings(x, y)
    seen[0] = 6 * C - x  # the object's face
    for _ in range(4):
        mem.learn(x, y, 0.0, seen)
    assert mem.evidence[(6, 0)] >= 1.0
    r = readings(x, y)
    assert mem.score(x, y, 0.0, r)[0] > 0.06  # by all its memory, the estimate is off
    assert mem.relocalise(x, y, 0.0, r) is None
    assert mem.trusted and mem.fixes == 0
    for _ in range(4):
        mem.learn(x, y, 0.0, r)
    assert mem.evidence[(6, 0)] < 1.0


class ShovedBody(GridBody):
    """A grid body whose estimate a shove moved to ``fix`` (what the physics body reports)."""

    fix: tuple[int, int] | None = None

    def relocalised(self) -> tuple[int, int] | None:
        fix, self.fix = self.fix, None
        return fix


def test_the_firmware_reports_the_cell_its_body_relocalised_to():
    grid = Grid(np.zeros((3, 4), dtype=np.uint8))
    body = ShovedBody(grid, 1, 1, Heading.E)
    fw = Firmware(body, 1, 1, Heading.E)
    fw.poll(0.0)
    body.fix = (2, 1)
    fw.poll(0.05)  # too soon after the last command or motion: the host may be mid-move
    assert (fw.x, fw.y) == (1, 1)
    fw.poll(0.2)
    assert (fw.x, fw.y) == (2, 1)
    assert (fw.report().x, fw.report().y) == (2, 1)
    body.fix = (3, 3)  # two cells off: not a shove's fix
    fw.poll(0.4)
    assert (fw.x, fw.y) == (2, 1)
