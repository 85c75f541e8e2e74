"""The host's occupancy grid: the inverse sensor model on hand-worked readings, the
evidence rules (a spike, a wall read twice, a moving object, the clamps), and that
noise-free readings map exactly as :meth:`IRSensor.record` does."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dplusplus.robot.firmware import RANGE_RESOLUTION_CM
from dplusplus.sensing.ir import PAPER_BEAMS, IRBeam, IRSensor
from dplusplus.sensing.knowledge import Knowledge
from dplusplus.sensing.occupancy import (
    L_BUMP,
    L_HIT,
    L_MAX,
    L_MIN,
    OccupancyGrid,
    thresholded,
)
from dplusplus.world.grid import BLOCKED, FREE, UNKNOWN, Grid
from dplusplus.world.io import data_path, load_map

#: One long-range ranger looking ahead, on 30 cm cells.
AHEAD = IRSensor([IRBeam(0.0, 4.0, 150.0, "ahead")], cell_cm=30.0)
#: One ranger 45 degrees to the left.
LEFT45 = IRSensor([IRBeam(45.0, 4.0, 150.0, "left45")], cell_cm=30.0)
INF, NAN = math.inf, math.nan


def row(grid: OccupancyGrid, y: int = 1) -> list[int]:
    return grid.state[y].tolist()


# -- the inverse sensor model, hand-worked ---------------------------------------


@pytest.mark.parametrize("reading", [105.0, 107.5, 101.0])
def test_a_beam_along_a_row_frees_before_the_hit_marks_it_and_leaves_what_lies_beyond(reading):
    """From (0, 1) facing east the beam enters cell k at 30 k - 15 cm: 105 cm is cell 4's edge.
    A reading 2.5 cm long (the ADC) or 4 cm short (a robot off its cell's centre) names it too."""
    g = OccupancyGrid(8, 3)
    g.update(AHEAD, 0, 1, 0.0, [reading])
    assert g.log_odds[1].tolist() == [0.0, L_MIN, L_MIN, L_MIN, L_HIT, 0.0, 0.0, 0.0]
    assert row(g) == [UNKNOWN, FREE, FREE, FREE, BLOCKED, UNKNOWN, UNKNOWN, UNKNOWN]
    assert (g.state[[0, 2]] == UNKNOWN).all()  # nothing off the beam


def test_a_reading_far_from_any_edge_marks_the_cell_it_ends_in():
    g = OccupancyGrid(8, 3)
    g.update(AHEAD, 0, 1, 0.0, [90.0])  # mid-cell 3: no edge within 5 cm
    assert row(g) == [UNKNOWN, FREE, FREE, BLOCKED, UNKNOWN, UNKNOWN, UNKNOWN, UNKNOWN]


def test_no_return_clears_to_the_maximum_range_and_no_reading_says_nothing():
    g = OccupancyGrid(8, 3)
    g.update(AHEAD, 0, 1, 0.0, [NAN])
    assert (g.log_odds == 0).all()
    g.update(AHEAD, 0, 1, 0.0, [INF])  # 150 cm enters cells 1..5 (cell 5 at 135 cm)
    assert row(g) == [UNKNOWN, FREE, FREE, FREE, FREE, FREE, UNKNOWN, UNKNOWN]


def test_cells_nearer_than_the_minimum_range_are_not_proved_free():
    near_blind = IRSensor([IRBeam(0.0, 40.0, 150.0, "far")], cell_cm=30.0)
    g = OccupancyGrid(8, 3)
    g.update(near_blind, 0, 1, 0.0, [105.0])  # cell 1 is entered at 15 cm, below 40
    assert row(g) == [UNKNOWN, UNKNOWN, FREE, FREE, BLOCKED, UNKNOWN, UNKNOWN, UNKNOWN]


def test_no_return_does_not_clear_the_entry_a_reading_at_the_maximum_would_name():
    """The 45-degree beam from (0, 5) enters (1, 4), (2, 3), (3, 2) and (4, 1) at their corners,
    15 sqrt 2 (2 k + 1) cm out: 21.2, 63.6, 106.1 and 148.5 cm.  150 cm passes 1.5 cm into
    (4, 1), well within the 5 cm hit region: a reading at the maximum would name that entry,
    so "nothing within 150 cm" does not prove it free.  With no allowance it is crossed."""
    g = OccupancyGrid(6, 6)
    g.update(LEFT45, 0, 5, 0.0, [INF])
    crossed = [(1, 4), (2, 3), (3, 2)]
    assert sorted(zip(*np.nonzero(g.state == FREE)[::-1], strict=True)) == crossed
    assert g.log_odds[1, 4] == 0.0 and (g.state[g.state != FREE] == UNKNOWN).all()
    exact = OccupancyGrid(6, 6, hit_cm=0.0)
    exact.update(LEFT45, 0, 5, 0.0, [INF])
    assert sorted(zip(*np.nonzero(exact.state == FREE)[::-1], strict=True)) == [*crossed, (4, 1)]


def test_the_physical_robot_s_clear_diagonal_on_the_u_trap_leaves_the_wall_s_corner_unknown():
    """REPORT 44 of the MuJoCo body on the U trap, at (32, 14) facing E: the right diagonal
    saw nothing within 150 cm from a few cm off the cell's centre, though the wall's corner
    cell (36, 18) is entered 148.5 cm out from it.  The cells before it are free, it is not."""
    truth = load_map(str(data_path("u_trap.txt"))).state
    g, k = OccupancyGrid(48, 40), Knowledge(48, 40)
    g.record(k, IRSensor(PAPER_BEAMS, cell_cm=30.0), 32, 14, 0.0, [106.1, 66.4, INF, INF, INF, INF])
    assert truth[18, 36] == BLOCKED and k.state[18, 36] == UNKNOWN
    assert [k.state[14 + i, 32 + i] for i in (1, 2, 3)] == [FREE] * 3
    seen = k.state != UNKNOWN
    assert (k.state[seen] == truth[seen]).all()


@pytest.mark.parametrize("long_cm", [0.0, 2.5])
def test_a_hit_at_a_corner_goes_to_the_one_cell_there_not_known_free(long_cm):
    """The 45-degree beam from (1, 2) reaches the corner of (1, 2), (2, 2), (1, 1), (2, 1) at
    15 sqrt 2 cm; with both side cells known free the hit is the diagonal cell (2, 1)."""
    d = 15.0 * math.sqrt(2.0) + long_cm
    g = OccupancyGrid(4, 4)
    g.update(LEFT45, 1, 2, 0.0, [d])
    assert (g.state == UNKNOWN).all()  # three candidates: no evidence
    k = Knowledge(4, 4)
    k.record(np.array([2, 1]), np.array([2, 1]), np.array([FREE, FREE]))
    g.record(k, LEFT45, 1, 2, 0.0, [d])
    assert k.state[1, 2] == BLOCKED and k.state[2, 2] == FREE and k.state[1, 1] == FREE


# -- evidence ------------------------------------------------------------------------


def corridor() -> tuple[OccupancyGrid, Knowledge]:
    """A 1 x 8 corridor seen clear from its west end (cells 1..5 FREE)."""
    g, k = OccupancyGrid(8, 1), Knowledge(8, 1)
    g.record(k, AHEAD, 0, 0, 0.0, [INF])
    assert k.state[0].tolist() == [UNKNOWN, *[FREE] * 5, UNKNOWN, UNKNOWN]
    return g, k


def test_one_spike_does_not_block_a_corridor():
    g, k = corridor()
    changed = g.record(k, AHEAD, 0, 0, 0.0, [45.0], t=1.0)  # a spike: "a wall in cell 2"
    assert changed.size == 0 and k.state[0, 2] == FREE
    assert k.last_seen[0, 2] == 1.0  # it was looked at
    g.record(k, AHEAD, 0, 0, 0.0, [INF], t=2.0)
    assert k.state[0].tolist() == [UNKNOWN, *[FREE] * 5, UNKNOWN, UNKNOWN]
    # and the next spike after that clear look is one spike again
    g.record(k, AHEAD, 0, 0, 0.0, [45.0], t=3.0)
    assert k.state[0, 2] == FREE


def test_a_spike_into_the_unknown_is_cleared_by_the_next_clear_reading():
    g, k = OccupancyGrid(8, 1), Knowledge(8, 1)
    g.record(k, AHEAD, 0, 0, 0.0, [45.0])
    assert k.state[0, 2] == BLOCKED  # nothing said otherwise
    changed = g.record(k, AHEAD, 0, 0, 0.0, [INF])
    assert k.state[0, 2] == FREE and [2, 0] in changed.tolist()


def test_a_wall_read_twice_is_there():
    g, k = corridor()
    g.record(k, AHEAD, 0, 0, 0.0, [45.0])
    changed = g.record(k, AHEAD, 0, 0, 0.0, [45.0])
    assert k.state[0, 2] == BLOCKED and changed.tolist() == [[2, 0]]
    assert k.state[0, 1] == FREE and k.state[0, 3] == FREE  # beyond the wall: what was known


def test_a_moving_object_s_cell_clears_when_seen_free():
    g, k = OccupancyGrid(8, 1), Knowledge(8, 1)
    for _ in range(5):  # the object stood in cell 3 for a while
        g.record(k, AHEAD, 0, 0, 0.0, [75.0])
    assert k.state[0, 3] == BLOCKED and g.log_odds[0, 3] == L_MAX
    g.record(k, AHEAD, 0, 0, 0.0, [INF])  # it walked on
    assert k.state[0, 3] == FREE


def test_clamping():
    g = OccupancyGrid(8, 1)
    for _ in range(20):
        g.update(AHEAD, 0, 0, 0.0, [75.0])
    assert g.log_odds[0, 3] == L_MAX and (g.log_odds[0, 1:3] == L_MIN).all()
    for _ in range(20):
        g.update(AHEAD, 0, 0, 0.0, [INF])
    assert (g.log_odds[0, 1:6] == L_MIN).all()
    assert g.log_odds.dtype == np.float32


def test_a_bump_is_strong_evidence_that_two_clear_readings_undo():
    g, k = OccupancyGrid(8, 1), Knowledge(8, 1)
    k.record(np.array([1]), np.array([0]), g.bump(np.array([1]), np.array([0])))
    assert k.state[0, 1] == BLOCKED and g.log_odds[0, 1] == L_BUMP
    g.record(k, AHEAD, 0, 0, 0.0, [15.0])  # a hit never lowers it
    assert g.log_odds[0, 1] == L_BUMP
    g.record(k, AHEAD, 0, 0, 0.0, [INF])
    assert k.state[0, 1] == BLOCKED
    g.record(k, AHEAD, 0, 0, 0.0, [INF])
    assert k.state[0, 1] == FREE


def test_doubt_forgets_weak_walls_once_and_keeps_strong_ones():
    g, k = OccupancyGrid(8, 1), Knowledge(8, 1)
    g.record(k, AHEAD, 0, 0, 0.0, [45.0])  # one hit on cell 2, never seen before: 1.0
    k.record(np.array([6]), np.array([0]), g.bump(np.array([6]), np.array([0])))  # felt
    g.log_odds[0, 5] = L_MAX  # read as a wall again and again
    g.state[0, 5] = k.state[0, 5] = BLOCKED
    changed = g.doubt(k, t=4.0)
    assert changed.tolist() == [[2, 0]]
    assert k.state[0, 2] == UNKNOWN and g.log_odds[0, 2] == 0.0 and k.last_seen[0, 2] == 4.0
    assert k.state[0, 5] == BLOCKED and k.state[0, 6] == BLOCKED  # the wall read often, the bump
    g.record(k, AHEAD, 0, 0, 0.0, [45.0])  # read as a wall once more: there, for good
    assert k.state[0, 2] == BLOCKED
    assert g.doubt(k).size == 0 and k.state[0, 2] == BLOCKED


def test_doubt_keeps_what_the_knowledge_was_given():
    g, k = OccupancyGrid(4, 1), Knowledge(4, 1)
    k.record(np.array([1]), np.array([0]), np.array([BLOCKED]))  # from a knowledge file
    assert g.doubt(k).size == 0 and k.state[0, 1] == BLOCKED


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from(["hit", "miss", "bump"]), min_size=1, max_size=30))
def test_an_observed_cell_never_returns_to_unknown(events):
    g = OccupancyGrid(2, 1)
    for e in events:
        if e == "bump":
            g.bump(np.array([1]), np.array([0]))
        else:
            g.update(AHEAD, 0, 0, 0.0, [15.0 if e == "hit" else INF])
        assert g.state[0, 1] != UNKNOWN
        assert L_MIN <= g.log_odds[0, 1] <= L_BUMP


def test_the_grid_takes_what_the_knowledge_holds():
    k = Knowledge(8, 1)
    k.state[0, 4] = BLOCKED  # a starting map
    k.state[0, 2] = FREE
    g = OccupancyGrid(8, 1)
    g.record(k, AHEAD, 0, 0, 0.0, [NAN])
    assert g.state[0, 4] == BLOCKED and g.log_odds[0, 4] == L_MAX and g.log_odds[0, 2] == L_MIN


def test_thresholds():
    lo = np.array([-1.5, -0.5, -0.3, 0.0, 0.3, 0.5, 4.0], dtype=np.float32)
    assert thresholded(lo).tolist() == [FREE, FREE, UNKNOWN, UNKNOWN, UNKNOWN, BLOCKED, BLOCKED]


def test_bad_input_is_refused():
    g = OccupancyGrid(4, 4)
    with pytest.raises(ValueError, match="outside"):
        g.update(AHEAD, 4, 0, 0.0, [INF])
    with pytest.raises(ValueError, match="1 readings expected"):
        g.update(AHEAD, 0, 0, 0.0, [INF, INF])
    with pytest.raises(ValueError, match="hit_cm"):
        OccupancyGrid(4, 4, hit_cm=-1.0)
    with pytest.raises(ValueError, match="does not match"):
        g.record(Knowledge(3, 4), AHEAD, 0, 0, 0.0, [INF])


# -- against IRSensor.record -------------------------------------------------------------


@st.composite
def worlds_and_walks(draw, quarter: bool = False):
    """A random map and a walk of robot poses on its free cells (quarter headings, or any)."""
    w = draw(st.integers(1, 12))
    h = draw(st.integers(1, 12))
    density = draw(st.sampled_from([0.0, 0.1, 0.25, 0.45]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    state = (rng.random((h, w)) < density).astype(np.uint8)
    free = np.argwhere(state == FREE)
    if free.size == 0:
        state[0, 0] = FREE
        free = np.array([[0, 0]])
    headings = st.sampled_from([0.0, 90.0, 180.0, 270.0])
    if not quarter:
        headings = st.one_of(headings, st.floats(0.0, 360.0))
    poses = draw(st.lists(st.tuples(st.integers(0, len(free) - 1), headings), min_size=1, max_size=12))
    return Grid(state), [(int(free[i][1]), int(free[i][0]), hd) for i, hd in poses]


def walk_both(world: Grid, walk, resolution: float):
    """Each reading of ``walk`` recorded by ``IRSensor.record`` and by an occupancy grid that
    makes no allowance for noise: yields the two knowledges and the two changed arrays after each."""
    sensor = IRSensor(PAPER_BEAMS)
    theirs = Knowledge(world.width, world.height)
    ours = Knowledge(world.width, world.height)
    grid = OccupancyGrid(world.width, world.height, hit_cm=0.0, wire_cm=resolution)
    for t, (x, y, hd) in enumerate(walk):
        readings = sensor.measure(world, x, y, hd)
        want = sensor.record(theirs, x, y, hd, readings, float(t), resolution_cm=resolution)
        got = grid.record(ours, sensor, x, y, hd, readings, float(t))
        assert (grid.state == ours.state).all()
        yield theirs, ours, want, got


def same(theirs: Knowledge, ours: Knowledge, want: np.ndarray, got: np.ndarray) -> None:
    assert (ours.state == theirs.state).all()
    assert sorted(map(tuple, got.tolist())) == sorted(map(tuple, want.tolist()))
    assert (ours.last_seen == theirs.last_seen).all()


@settings(max_examples=300, deadline=None)
@given(worlds_and_walks(quarter=True), st.sampled_from([0.0, RANGE_RESOLUTION_CM]))
def test_noise_free_readings_on_quarter_headings_map_as_ir_record_does_reading_by_reading(case, resolution):
    """The host's headings, with the wire's rounding allowed for or not: the same knowledge,
    the same changed cells, the same time stamps, after every reading."""
    for step in walk_both(*case, resolution):
        same(*step)


@settings(max_examples=300, deadline=None)
@given(worlds_and_walks())
def test_noise_free_readings_at_any_heading_map_as_ir_record_does(case):
    """Any heading, the readings taken as exact (as the simulator's ``ir`` sensor takes them)."""
    for step in walk_both(*case, 0.0):
        same(*step)


@settings(max_examples=300, deadline=None)
@given(worlds_and_walks())
def test_at_any_heading_with_the_wire_s_rounding_the_grid_learns_no_cell_wrong(case):
    """Off the quarter turns a beam can enter two cells within the wire's 0.05 cm of each
    other (beside a corner, farther apart than ``CORNER_EPS``); ``IRSensor.record`` then
    blames the later one and may learn a cell wrong.  The grid names the entry nearest the
    reading: every cell it knows is true (the two maps may differ there)."""
    world = case[0]
    for _, ours, _, _ in walk_both(*case, RANGE_RESOLUTION_CM):
        seen = ours.state != UNKNOWN
        assert (ours.state[seen] == world.state[seen]).all()


@settings(max_examples=300, deadline=None)
@given(worlds_and_walks(quarter=True))
def test_noise_free_readings_with_the_hit_region_learn_a_subset_of_what_ir_record_learns(case):
    """With the default 5 cm allowance a no-return beam leaves its last entry unknown when it
    lies within 5 cm of the maximum: what the grid learns is true and ``IRSensor.record``
    learns it too."""
    world, walk = case
    sensor = IRSensor(PAPER_BEAMS)
    theirs, ours = Knowledge(world.width, world.height), Knowledge(world.width, world.height)
    grid = OccupancyGrid(world.width, world.height)
    for t, (x, y, hd) in enumerate(walk):
        readings = sensor.measure(world, x, y, hd)
        sensor.record(theirs, x, y, hd, readings, float(t))
        grid.record(ours, sensor, x, y, hd, readings, float(t))
        seen = ours.state != UNKNOWN
        assert (ours.state[seen] == world.state[seen]).all()
        assert (ours.state[seen] == theirs.state[seen]).all()


@settings(max_examples=300, deadline=None)
@given(worlds_and_walks(), st.lists(st.floats(-4.9, 2.5), min_size=6, max_size=6))
def test_readings_a_few_cm_off_learn_no_cell_wrong(case, errors_cm):
    """Up to 2.5 cm long (the firmware's ADC rounds up) or 4.9 cm short (a robot off its
    cell's centre): every cell learnt is true, on quarter headings as the host drives."""
    world, walk = case
    sensor = IRSensor(PAPER_BEAMS)
    known = Knowledge(world.width, world.height)
    grid = OccupancyGrid(world.width, world.height)
    for t, (x, y, hd) in enumerate(walk):
        quarter = 90.0 * round(hd / 90.0)
        true = sensor.measure(world, x, y, quarter)
        readings = [
            d if not math.isfinite(d) else min(max(d + e, b.min_cm), b.max_cm)
            for d, e, b in zip(true, errors_cm, sensor.beams)
        ]
        grid.record(known, sensor, x, y, quarter, readings, float(t))
        seen = known.state != UNKNOWN
        assert (known.state[seen] == world.state[seen]).all()


def test_the_physical_robot_s_short_diagonal_reading_on_the_u_trap_leaves_a_free_cell_free():
    """Two readings the MuJoCo body sent from (9, 24) on the U trap, a few cm off its cell's
    centre.  Both diagonals look at the corner of the wall 106.1 cm away: facing N, the right
    one reads 101.3 cm (within the 5 cm hit region), crossing (11, 22); facing E, the left
    one reads 100.6 cm (beyond it), which ends in (11, 22), free on the true map.  The grid keeps the cell the first reading
    crossed free; the tolerance match, which writes each reading as it stands, blocks it."""
    truth = load_map(str(data_path("u_trap.txt"))).state
    sensor = IRSensor(PAPER_BEAMS, cell_cm=30.0)
    north = [INF, INF, 101.3, INF, INF, INF]
    east = [71.9, 100.6, 102.7, INF, INF, INF]
    g, k = OccupancyGrid(48, 40), Knowledge(48, 40)
    g.record(k, sensor, 9, 24, 90.0, north)
    assert k.state[22, 11] == FREE
    g.record(k, sensor, 9, 24, 0.0, east)
    assert k.state[22, 11] == FREE == truth[22, 11]
    assert k.state[24, 12] == BLOCKED == truth[24, 12]  # the wall ahead, 3.1 cm short
    assert g.log_odds[22, 11] == L_MIN + L_HIT
    matched = Knowledge(48, 40)
    for heading, readings in ((90.0, north), (0.0, east)):
        sensor.record(matched, 9, 24, heading, readings, resolution_cm=5.0)
    assert matched.state[22, 11] == BLOCKED != truth[22, 11]
