"""The ranger noise profiles: the Sharp curves, the ADC, the events, the seeds, and
``--ranger-noise`` on the command line."""

from __future__ import annotations

import json
import math
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from dplusplus.errors import InputError
from dplusplus.link import Heading
from dplusplus.robot.grid_body import GridBody
from dplusplus.sensing.ir import PAPER_BEAMS, IRBeam, IRSensor
from dplusplus.sensing.noise import (
    GP2D120,
    GP2Y0A02YK0F,
    NONE,
    SHARP,
    SHARP_MODELS,
    RangerNoise,
    parse_profile,
    sharp_model_for,
)
from dplusplus.world.grid import Grid
from dplusplus.world.io import data_path
from helpers import run_dpp as dpp

#: How far (V) the fitted curves may be from the datasheet points they were fitted to.
CURVE_TOLERANCE_V = 0.075
MAZE = str(data_path("fig20_maze.txt"))
REPO = Path(__file__).resolve().parents[1]


def walls(rows: list[str]) -> Grid:
    return Grid(np.array([[c == "#" for c in r] for r in rows], dtype=np.uint8))


ROOM = walls(["#########", "#.......#", "#...#...#", "#.......#", "#########"])
POSES = [(x, y, h) for x in range(1, 8) for y in (1, 3) for h in (0.0, 90.0, 180.0, 270.0)]


# -- the curves --------------------------------------------------------------
@pytest.mark.parametrize("model", [GP2Y0A02YK0F, GP2D120], ids=lambda m: m.name)
def test_curve_passes_the_datasheet_points(model):
    d = np.array([p[0] for p in model.points])
    v = np.array([p[1] for p in model.points])
    assert np.abs(model.volts(d) - v).max() <= CURVE_TOLERANCE_V
    assert d.min() == model.min_cm and d.max() == model.max_cm
    # and through the inverse: the curve gives the distance back
    np.testing.assert_allclose(model.distance(model.volts(d)), d, rtol=1e-9)


def test_curves_agree_with_the_datasheets_tabulated_typicals():
    # typical output at the maximum range and the swing over the range (electro-optical tables)
    for model, at_max, swing in ((GP2Y0A02YK0F, 0.4, 2.05), (GP2D120, 0.4, 2.25)):
        lo, hi = model.volts([model.min_cm, model.max_cm])
        assert 0.25 <= hi <= 0.55  # the tables' min/max at the maximum range
        assert abs(hi - at_max) < 0.1
        assert abs((lo - hi) - swing) < 0.15


def test_beams_carry_their_sharp_model():
    assert [b.model for b in PAPER_BEAMS] == ["GP2Y0A02YK0F"] * 3 + ["GP2D120"] * 3
    assert IRBeam(0.0, 20.0, 150.0, "x").model == "GP2Y0A02YK0F"
    assert IRBeam(0.0, 4.0, 30.0, "x").model == "GP2D120"
    assert IRBeam(0.0, 3.0, 40.0, "x").model == "GP2D120"  # nearest range
    assert sharp_model_for(15.0, 120.0) is GP2Y0A02YK0F
    assert set(SHARP_MODELS) == {"GP2Y0A02YK0F", "GP2D120"}
    with pytest.raises(InputError, match="unknown Sharp model"):
        IRBeam(0.0, 4.0, 30.0, "x", model="GP2Y0A21")


# -- none is the plain sensor ---------------------------------------------------
def test_none_is_the_plain_sensor_s_readings_exactly():
    for kw in ({}, {"noise_cm": 2.0, "dropout": 0.2}):
        plain = IRSensor(seed=5, **kw)
        with_none = IRSensor(seed=5, ranger_noise=NONE, **kw)
        for x, y, h in POSES:
            a = plain.measure(ROOM, x, y, h)
            b = with_none.measure(ROOM, x, y, h)
            assert np.array_equal(np.array(a), np.array(b), equal_nan=True)
        # and the random stream is where it was: no draws of its own
        assert plain.rng.random() == with_none.rng.random()
    true = [45.0, math.inf, 20.0, 10.0, 3.0, 29.0]
    assert np.array_equal(
        np.array(IRSensor(seed=1).read(true)),
        np.array(IRSensor(seed=1, ranger_noise=NONE).read(true)),
        equal_nan=True,
    )


def test_none_draws_nothing_and_passes_through():
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    d = np.array([25.0, math.inf, math.nan])
    out = NONE.measure(d, [GP2Y0A02YK0F] * 3, rng)
    assert np.array_equal(out, d, equal_nan=True)
    assert rng.bit_generator.state == state


# -- the ADC ------------------------------------------------------------------
def test_quantisation_steps_grow_with_distance():
    adc_only = parse_profile("sharp:scale=0")  # no noise, no events: the ADC alone
    assert adc_only.adc_bits == 10 and adc_only.sigma_v == 0
    for model in (GP2Y0A02YK0F, GP2D120):
        d = np.linspace(model.min_cm, model.max_cm, 20001)
        got = adc_only.measure(d, [model] * d.size, np.random.default_rng(0))
        assert np.all(np.abs(got - d) <= 0.02 * d + 0.1)  # close to the truth, clipped to the window
        levels = np.unique(got)
        steps = np.diff(levels)
        mid = levels[:-1]
        near = steps[mid < model.min_cm + 0.2 * (model.max_cm - model.min_cm)]
        far = steps[mid > model.max_cm - 0.2 * (model.max_cm - model.min_cm)]
        assert far.mean() > 5 * near.mean()
        # monotone: every step at least as wide as the one nearer (up to float noise)
        interior = steps[1:-1]
        assert np.all(np.diff(interior) > -1e-6 * interior[1:])
    # the long ranger's step at its far end: about 1.4 cm (4.9 mV over 3.4 mV/cm)
    far_step = np.diff(
        np.unique(
            adc_only.measure(np.linspace(140, 150, 2001), [GP2Y0A02YK0F] * 2001, np.random.default_rng(0))
        )
    )
    assert 1.0 < far_step[1:-1].mean() < 2.0


def test_noise_in_cm_grows_with_distance():
    only_noise = parse_profile("sharp:dropout=0,short=0,long=0,adc_bits=0")
    rng = np.random.default_rng(3)
    n = 20000
    near = only_noise.measure(np.full(n, 30.0), [GP2Y0A02YK0F] * n, rng)
    far = only_noise.measure(np.full(n, 120.0), [GP2Y0A02YK0F] * n, rng)
    assert 2 * near.std() < far.std()
    # the voltage's sigma through the curve's slope at 120 cm
    slope = GP2Y0A02YK0F.a / (120.0 + GP2Y0A02YK0F.b) ** 2
    assert far.std() == pytest.approx(SHARP.sigma_v / slope, rel=0.05)


# -- the events ----------------------------------------------------------------
def test_dropout_and_spike_rates():
    n = 200_000
    rng = np.random.default_rng(2024)
    true = np.full(n, 80.0)
    got = SHARP.measure(true, [GP2Y0A02YK0F] * n, rng)
    # without events a reading stays within a few sigma (3 cm) of the truth
    dropped = np.isnan(got)
    short = got < 80.0 - 15.0
    long = got > 80.0 + 15.0

    def within(count: int, p: float) -> bool:
        sd = math.sqrt(n * p * (1 - p))
        return abs(count - n * p) < 6 * sd  # a fixed seed: this cannot flake

    assert within(int(dropped.sum()), SHARP.dropout)
    # a spike lands uniformly in voltage between the truth and the window's end: a share of
    # them within 15 cm of the truth is not counted; it is that share of the rate
    v80, v65, v95 = GP2Y0A02YK0F.volts([80.0, 65.0, 95.0])
    v20, v150 = GP2Y0A02YK0F.volts([20.0, 150.0])
    p_short = SHARP.short_rate * (v20 - v65) / (v20 - v80)
    p_long = SHARP.long_rate * (v95 - v150) / (v80 - v150)
    assert within(int(short.sum()), p_short)
    assert within(int(long.sum()), p_long)
    assert not np.isinf(got).any()  # spikes stay in the window
    assert got[~dropped].min() >= 20.0 and got[~dropped].max() <= 150.0


def test_scale_doubles_noise_and_rates():
    twice = parse_profile("sharp:scale=2")
    assert twice.sigma_v == 2 * SHARP.sigma_v
    assert (twice.dropout, twice.short_rate, twice.long_rate) == (
        2 * SHARP.dropout,
        2 * SHARP.short_rate,
        2 * SHARP.long_rate,
    )
    assert twice.adc_bits == SHARP.adc_bits
    assert parse_profile("sharp") == SHARP and parse_profile("none") == NONE
    assert parse_profile("sharp:dropout=0.1").dropout == 0.1


def test_nothing_in_range_and_fold_back():
    rng = np.random.default_rng(7)
    n = 50_000
    noisy = parse_profile("sharp:scale=10")
    out = noisy.measure(np.full(n, math.inf), [GP2D120] * n, rng)
    assert np.isinf(out).mean() > 0.8  # mostly still no return
    phantom = out[np.isfinite(out)]
    assert phantom.size and phantom.min() >= 4.0 and phantom.max() <= 30.0  # short spikes: phantoms
    out = noisy.measure(np.full(n, math.nan), [GP2D120] * n, rng)
    assert np.isnan(out).all()  # inside the minimum range nothing is usable


# -- seeds ---------------------------------------------------------------------
def test_seeded_runs_repeat():
    def run(seed: int) -> list[list[float]]:
        s = IRSensor(seed=seed, ranger_noise=parse_profile("sharp:scale=5"))
        return [s.measure(ROOM, x, y, h) for x, y, h in POSES]

    a, b, c = run(11), run(11), run(12)
    assert np.array_equal(np.array(a), np.array(b), equal_nan=True)
    assert not np.array_equal(np.array(a), np.array(c), equal_nan=True)
    plain = IRSensor(seed=11)
    clean = [plain.measure(ROOM, x, y, h) for x, y, h in POSES]
    assert not np.array_equal(np.array(a), np.array(clean), equal_nan=True)


def test_grid_body_takes_the_profile():
    plain = GridBody(ROOM, 1, 1, Heading.E)
    none = GridBody(ROOM, 1, 1, Heading.E, ranger_noise=NONE, seed=3)
    assert plain.ranges_mm() == none.ranges_mm()
    noisy = [GridBody(ROOM, 1, 1, Heading.E, ranger_noise=SHARP, seed=3) for _ in range(2)]
    assert noisy[0].ranges_mm() == noisy[1].ranges_mm()
    assert noisy[0].ir.ranger_noise is SHARP


# -- the profile's checks and the command line ---------------------------------
@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("loud", "unknown profile"),
        ("sharp:", "nothing after"),
        ("sharp:scale", "KEY=VALUE"),
        ("sharp:volume=2", "KEY=VALUE"),
        ("sharp:scale=x", "must be a number"),
        ("sharp:scale=-1", ">= 0"),
        ("sharp:scale=nan", ">= 0"),
        ("sharp:adc_bits=9.5", "whole number"),
        ("sharp:dropout=0.7,short=0.5", "at most 1"),
    ],
)
def test_bad_specs(spec, message):
    with pytest.raises(InputError, match=message) as info:
        parse_profile(spec)
    assert "\n" not in str(info.value) and str(info.value).startswith("--ranger-noise: ")


def test_profile_checks_its_values():
    with pytest.raises(InputError, match="at most 1"):
        RangerNoise("x", dropout=0.5, short_rate=0.3, long_rate=0.3)
    with pytest.raises(InputError, match="sigma_v"):
        RangerNoise("x", sigma_v=-1.0)
    with pytest.raises(ValueError, match="ranger models"):
        SHARP.measure([1.0, 2.0], [GP2D120], np.random.default_rng(0))


def test_navigate_option():
    base = [
        "navigate",
        MAZE,
        "--start",
        "0,0",
        "--goal",
        "6,5",
        "--robot",
        "diffdrive",
        "--sensor",
        "ir",
        "--json",
    ]
    clean = dpp(*base)
    assert clean.returncode == 0, clean.stderr
    none = dpp(*base, "--ranger-noise", "none")
    assert json.loads(none.stdout)["trajectory"] == json.loads(clean.stdout)["trajectory"]
    noisy = dpp(*base, "--ranger-noise", "sharp:scale=2", "--seed", "4")
    assert noisy.returncode in (0, 3, 4, 5), noisy.stderr
    again = dpp(*base, "--ranger-noise", "sharp:scale=2", "--seed", "4")
    assert json.loads(again.stdout)["trajectory"] == json.loads(noisy.stdout)["trajectory"]


@pytest.mark.parametrize(
    "argv",
    [
        [
            "navigate",
            MAZE,
            "--start",
            "0,0",
            "--goal",
            "6,5",
            "--sensor",
            "ir",
            "--ranger-noise",
            "sharp:scale=x",
        ],
        ["navigate", MAZE, "--start", "0,0", "--goal", "6,5", "--ranger-noise", "sharp"],
        ["robot-sim", MAZE, "--start", "0,0", "--heading", "E", "--pty", "--ranger-noise", "loud"],
    ],
    ids=["bad-spec", "not-ir", "robot-sim-bad"],
)
def test_bad_option_is_one_line_and_exit_2(argv):
    r = dpp(*argv)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "ranger-noise" in r.stderr


def test_help_names_the_option():
    for command in ("navigate", "robot-sim"):
        r = dpp(command, "--help")
        assert "--ranger-noise PROFILE" in r.stdout


# -- the physics body ---------------------------------------------------------
@pytest.mark.physics
def test_physics_body_takes_the_profile():
    pytest.importorskip("mujoco", reason="needs the physics extra (mujoco is not installed)")
    from dplusplus.physics import PhysicsBody

    corridor = walls(["########", "#......#", "########"])
    plain = PhysicsBody(corridor, 2, 1, Heading.E, seed=3)
    none = PhysicsBody(corridor, 2, 1, Heading.E, seed=3, ranger_noise=NONE)
    assert [plain.ranges_mm() for _ in range(5)] == [none.ranges_mm() for _ in range(5)]

    def noisy() -> list[tuple[int, ...]]:
        b = PhysicsBody(corridor, 2, 1, Heading.E, seed=3, ranger_noise=parse_profile("sharp:scale=3"))
        assert b.ir.ranger_noise.sigma_v == 3 * SHARP.sigma_v and b._near_ir.ranger_noise is b.ir.ranger_noise
        return [b.ranges_mm() for _ in range(40)]

    a = noisy()
    assert a == noisy()
    assert len({r[0] for r in a}) > 1  # the long front ranger's reading varies


# -- the simavr harness's bodies -----------------------------------------------
def test_wheel_body_holds_each_reading_for_the_measuring_period():
    from dplusplus.sensing.noise import SAMPLE_PERIOD_S
    from dplusplus.system.hil import WheelBody

    geometry = {"ticks_per_cell": 1000, "cell_mm": 300, "wheel_base_mm": 200, "full_speed": 2000}
    plain = WheelBody(ROOM, 1, 1, Heading.E, **geometry)
    none = WheelBody(ROOM, 1, 1, Heading.E, ranger_noise=NONE, **geometry)
    assert plain.ranges_mm() == none.ranges_mm()

    def run() -> list[tuple[int, ...]]:
        b = WheelBody(ROOM, 1, 1, Heading.E, ranger_noise=parse_profile("sharp:scale=5"), seed=2, **geometry)
        assert b.ir.ranger_noise.adc_bits == 0  # simavr's ADC quantises
        out = []
        for _ in range(400):  # standing still, 1 ms steps
            b.step(0.001, 0, 0)
            out.append(b.ranges_mm())
        return out

    got = run()
    assert got == run()
    period = round(SAMPLE_PERIOD_S / 0.001)
    changes = sum(a != b for a, b in pairwise(got))
    assert 1 <= changes <= 400 // period + 1  # a new reading at most once a period


def robot_sim_drive(procs, *extra: str) -> tuple[dict, dict]:
    """``dpp robot-sim`` on the maze with ``--ranger-noise sharp`` and ``extra``, driven by
    ``dpp drive``: the drive's result and robot-sim's summary."""
    from helpers import drive_argv, robot_sim_argv, start_robot_sim

    argv = robot_sim_argv("--pty", *extra, "--ranger-noise", "sharp", "--seed", "1", world=MAZE)
    p, port = start_robot_sim(procs, *argv, timeout=240)
    d = dpp(*drive_argv(port, "--range-tolerance", "2.5"), timeout=240)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0 and "Traceback" not in err, err
    assert d.returncode in (0, 3, 5), d.stderr  # the rangers lie: reaching the goal is not promised
    return json.loads(d.stdout), json.loads(out.strip().splitlines()[-1])


def test_robot_sim_takes_the_profile(procs):
    got, summary = robot_sim_drive(procs)
    assert summary["stop_received"] and got["steps"] >= 1


@pytest.mark.slow
@pytest.mark.firmware
def test_firmware_robot_sim_takes_the_profile(built, procs):
    from dplusplus.system.hil import tools_missing

    if tools_missing():
        pytest.skip(f"HIL needs avr-gcc and simavr: missing {tools_missing()}")
    _, summary = robot_sim_drive(procs, "--firmware", str(REPO / "firmware" / "build" / "dpp_robot.elf"))
    assert summary["stop_received"]


@pytest.mark.physics
def test_navigate_physics_takes_the_profile():
    pytest.importorskip("mujoco", reason="needs the physics extra (mujoco is not installed)")
    argv = ["navigate", "--scenario", "paper-robot-maze", "--robot", "physics", "--json", "--seed", "2"]
    runs = [dpp(*argv, "--ranger-noise", "sharp", timeout=600) for _ in range(2)]
    for r in runs:
        assert r.returncode in (0, 3, 4, 5), r.stderr
    a, b = (json.loads(r.stdout) for r in runs)
    assert a["true_trajectory"] == b["true_trajectory"]  # seeded: the same run


def test_observe_records_noisy_readings_with_a_tolerance():
    from dplusplus.sensing.knowledge import Knowledge
    from dplusplus.sensing.noise import READING_TOLERANCE_CM
    from dplusplus.world.grid import BLOCKED, FREE

    assert NONE.tolerance_cm == 0.0 and SHARP.tolerance_cm == READING_TOLERANCE_CM
    s = IRSensor(seed=1, ranger_noise=SHARP)
    phantom = blocked = 0
    for x, y, h in POSES:
        k = Knowledge(ROOM.width, ROOM.height)
        s.observe(ROOM, k, x, y, h)
        b = k.state == BLOCKED
        blocked += int(b.sum())
        phantom += int((b & (ROOM.state == FREE)).sum())
    # walls lie on cell faces: a reading a little short of one still names the wall's cell
    assert blocked > 50 and phantom <= 0.05 * blocked
