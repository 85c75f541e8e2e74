"""The physics body's motion layer without MuJoCo: profiles, dead reckoning and the controller.

:mod:`dplusplus.robot.control` is plain Python; here it drives a toy plant
(each wheel a mass on a wheel, no slip) instead of the MuJoCo scene.
"""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from dplusplus.robot.control import (
    CONTROL_DT,
    BrakePlan,
    DeadReckoning,
    ForwardPlan,
    Geometry,
    MotionController,
    Outcome,
    Profile,
    TurnPlan,
    wrap,
)

R, HT, KG = 0.035, 0.085, 1.7
#: Each wheel carries half the mass: wheel inertia, referred to the wheel, of m/2 r^2.
J = KG / 2 * R * R
GEOMETRY = Geometry(wheel_r_m=R, half_track_m=HT, front_m=0.10, ff_lin=KG / 2 * R, ff_ang=KG / 2 * R * HT)
TICKS_PER_TURN = 2000
RAD_PER_TICK = 2 * math.pi / TICKS_PER_TURN


class ToyPlant:
    """Two wheels, each driving half the robot's mass, rolling without slip."""

    def __init__(self) -> None:
        self.angle = [0.0, 0.0]
        self.omega = [0.0, 0.0]
        self.x = self.y = self.yaw = 0.0
        self.rate = 0.0

    def step(self, torques: tuple[float, float], dt: float = CONTROL_DT, n: int = 10) -> None:
        h = dt / n
        for _ in range(n):
            for i in range(2):
                self.omega[i] += torques[i] / J * h
                self.angle[i] += self.omega[i] * h
            v = R * (self.omega[0] + self.omega[1]) / 2
            self.rate = R * (self.omega[1] - self.omega[0]) / (2 * HT)
            self.x += v * math.cos(self.yaw) * h
            self.y += v * math.sin(self.yaw) * h
            self.yaw += self.rate * h

    def ticks(self) -> list[int]:
        return [math.floor(a / RAD_PER_TICK) for a in self.angle]


def run(
    plan,
    near=lambda plant: [math.inf, math.inf, math.inf],
    torque: float = 0.15,
    limit_s: float = 5.0,
    stuck: bool = False,
):
    plant = ToyPlant()
    est = DeadReckoning(0.0, 0.0, 0.0, rad_per_tick=RAD_PER_TICK, wheel_r_m=R)
    ctl = MotionController(GEOMETRY, torque=torque, sides=(1.0, -1.0), half_cell=0.15)
    ctl.start(plan)
    t, steps = 0.0, []
    while t < limit_s:
        est.update(plant.ticks(), plant.rate)
        step = ctl.step(t, est, near(plant) if ctl.reads_rangers else [])
        steps.append(step)
        if not stuck:
            plant.step(step.torques)
        t += CONTROL_DT
        if step.ended is not None:
            break
    return plant, est, ctl, steps


def test_the_controller_needs_no_mujoco():
    code = (
        "import sys; sys.modules['mujoco'] = None\n"
        "import dplusplus.robot.control\n"
        "assert 'dplusplus.physics' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize(("dist", "duration"), [(0.3, 0.6), (0.3, 0.2), (0.0, 0.6)])
def test_a_profile_covers_its_distance(dist, duration):
    p = Profile.over(dist, duration, 2.0)
    assert p.total >= duration or dist == 0
    assert p.at(0.0) == (0.0, 0.0, 0.0) or dist == 0
    assert p.at(p.total + 1) == (dist, 0.0, 0.0)
    if dist:
        assert p.peak <= 2.0 * p.ramp + 1e-12  # the acceleration limit holds
        s, v, _ = p.at(p.total / 2)
        assert s == pytest.approx(dist / 2) and v == pytest.approx(p.peak)
    if duration == 0.2:  # too short: a triangle, longer
        assert p.total == pytest.approx(2 * math.sqrt(dist / 2.0)) and p.total > duration


def test_dead_reckoning_integrates_encoders_and_gyro():
    est = DeadReckoning(1.0, -1.0, 0.0, rad_per_tick=RAD_PER_TICK, wheel_r_m=R)
    est.update([100, 100], 0.0)  # straight ahead
    d = 100 * RAD_PER_TICK * R
    assert (est.x, est.y, est.yaw) == pytest.approx((1.0 + d, -1.0, 0.0))
    assert est.v == pytest.approx(d / CONTROL_DT) and est.travel == pytest.approx(d)
    assert est.speed == pytest.approx([100 * RAD_PER_TICK / CONTROL_DT] * 2)
    est.update([100, 100], 1.0)  # the gyro's rate: trapezoids
    est.update([100, 100], 1.0)
    assert est.yaw == pytest.approx(0.5 * CONTROL_DT + CONTROL_DT)
    assert est.ticks == [100, 100] and est.rate == 1.0


def test_forward_settles_on_the_target():
    plan = ForwardPlan.to(0.0, 0.0, 0.3, 0.0, 0.0, 0.6)
    plant, est, ctl, steps = run(plan)
    assert steps[-1].ended is Outcome.OK and ctl.plan is None
    assert len(steps) * CONTROL_DT >= plan.profile.total
    assert plant.x == pytest.approx(0.3, abs=0.005) and abs(plant.y) < 0.005
    assert est.x == pytest.approx(0.3, abs=0.003)
    assert all(abs(u) <= 0.15 for s in steps for u in s.torques)


@pytest.mark.parametrize("sign", [1, -1])
def test_a_turn_settles_a_quarter_round(sign):
    plan = TurnPlan.quarter(0.0, 0.0, sign, 0.0, 0.0, 0.5)
    plant, est, _, steps = run(plan)
    assert steps[-1].ended is Outcome.OK
    assert wrap(est.yaw - sign * math.pi / 2) == pytest.approx(0.0, abs=math.radians(0.3))
    assert plant.yaw == pytest.approx(sign * math.pi / 2, abs=math.radians(1))
    assert math.hypot(plant.x, plant.y) < 0.005


def test_an_obstacle_ahead_brakes_and_ends_bumped():
    # A wall 30 cm ahead of the start: the front ranger reads its distance from the robot.
    plan = ForwardPlan.to(0.0, 0.0, 0.3, 0.0, 0.0, 0.6)
    plant, _, ctl, steps = run(plan, near=lambda p: [100 * (0.25 - p.x), math.inf, math.inf])
    assert sum(s.bumped for s in steps) == 1
    assert steps[-1].ended is Outcome.BUMPED and ctl.plan is None
    # It stopped at the wall (the toy plant has none to push against: not 2 cm past it).
    assert plant.x + GEOMETRY.front_m < 0.25 + 0.02


def test_a_bump_turns_the_plan_into_braking():
    ctl = MotionController(GEOMETRY, torque=0.15)
    est = DeadReckoning(0.0, 0.0, 0.0, rad_per_tick=RAD_PER_TICK, wheel_r_m=R)
    est.v = 0.4
    ctl.start(ForwardPlan.to(0.0, 0.0, 0.3, 0.0, 0.0, 0.6))
    step = ctl.step(0.19, est, [5.0])
    assert not step.bumped  # one short reading may be a spike: it goes on
    step = ctl.step(0.2, est, [5.0])
    assert step.bumped and step.ended is None  # the second in a row is an obstacle
    assert ctl.plan == BrakePlan(yaw=0.0, t=0.2, v=0.4)


def test_a_single_spurious_short_reading_does_not_stop_a_forward():
    ctl = MotionController(GEOMETRY, torque=0.15)
    est = DeadReckoning(0.0, 0.0, 0.0, rad_per_tick=RAD_PER_TICK, wheel_r_m=R)
    est.v = 0.4
    ctl.start(ForwardPlan.to(0.0, 0.0, 0.3, 0.0, 0.0, 0.6))
    for k, reading in enumerate([5.0, float("inf"), 5.0, float("inf"), 5.0]):
        assert not ctl.step(0.1 + 0.01 * k, est, [reading]).bumped
    assert isinstance(ctl.plan, ForwardPlan)


def test_a_stalled_wheel_times_out():
    plan = ForwardPlan.to(0.0, 0.0, 0.3, 0.0, 0.0, 0.6)
    _, _, _, steps = run(plan, stuck=True)
    assert steps[-1].ended is Outcome.TIMEOUT
    assert len(steps) * CONTROL_DT == pytest.approx(plan.profile.total + 1.5, abs=0.02)
    assert all(abs(u) <= 0.15 for s in steps for u in s.torques)  # clipped to the motors


def test_holding_still_commands_no_speed():
    ctl = MotionController(GEOMETRY, torque=0.15)
    est = DeadReckoning(0.0, 0.0, 0.0, rad_per_tick=RAD_PER_TICK, wheel_r_m=R)
    assert not ctl.reads_rangers
    assert ctl.step(0.0, est).torques == (0.0, 0.0)
    est.speed = [2.0, -2.0]  # wheels still turning: the PD brakes them
    left, right = ctl.step(0.01, est).torques
    assert left < 0 < right


def test_outcomes_are_their_strings():
    assert Outcome.OK == "ok" and f"{Outcome.BUMPED}" == "bumped"
