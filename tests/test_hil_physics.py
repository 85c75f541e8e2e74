"""The firmware image in simavr driving the MuJoCo robot: ``dpp robot-sim --firmware ELF
--body physics`` (:mod:`dplusplus.physics.wheels`), and the wheel geometry that the
firmware's header and the MuJoCo robot must share."""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import signal
import subprocess
import time
import tty

import pytest

from dplusplus.link import Cmd, HostLink, Op
from dplusplus.link.messages import RobotState
from dplusplus.link.transport import Driver, FdStream
from helpers import drive_argv, run_dpp
from test_hil import FW, MAZE, RESOLUTION, TIMEOUT_S, needs_tools, summary_of
from test_hil import robot as hil_robot

# MuJoCo picks its OpenGL back end when first imported: offscreen EGL, unless chosen.
os.environ.setdefault("MUJOCO_GL", "egl")
pytestmark = [pytest.mark.physics, pytest.mark.firmware]
mujoco = pytest.importorskip("mujoco", reason="needs the physics extra (mujoco is not installed)")

CONFIG = FW / "src" / "config.h"
# RESOLUTION (test_hil's) holds with the physics body too: docs/firmware.md, "The physics
# body in the loop", says why the robot's offset from its cell's centre needs no more.


def header() -> dict[str, int]:
    """The integer ``#define``s of the firmware's config.h."""
    out = {}
    for m in re.finditer(r"^#define\s+(\w+)\s+(\d+)L?U?L?\b", CONFIG.read_text(), re.MULTILINE):
        out[m.group(1)] = int(m.group(2))
    return out


def test_the_mujoco_wheels_are_the_firmware_headers():
    """Radius, track and ticks per turn of the HIL body come from config.h's values; a
    wheel turned once counts TICKS_PER_REV."""
    from dplusplus.link.messages import Heading
    from dplusplus.physics.wheels import FIRMWARE_WHEEL_DIAMETER_MM, PhysicsWheels
    from dplusplus.world.grid import Grid

    h = header()
    assert h["WHEEL_DIAMETER_MM"] == FIRMWARE_WHEEL_DIAMETER_MM
    assert h["CELL_MM"] == 300
    body = PhysicsWheels(
        Grid.empty(3, 3),
        1,
        1,
        Heading.E,
        ticks_per_cell=h["TICKS_PER_CELL"],
        cell_mm=h["CELL_MM"],
        wheel_base_mm=h["WHEEL_BASE_MM"],
        full_speed=h["MOTOR_SPEED_AT_FULL"],
    )
    m = body.model
    for name, side in (("left", 1), ("right", -1)):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"wheel_{name}")
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"wheel_{name}")
        assert m.geom_size[g][0] == pytest.approx(h["WHEEL_DIAMETER_MM"] / 2000)
        assert m.body_pos[b][1] == pytest.approx(side * h["WHEEL_BASE_MM"] / 2000)
    assert 2 * math.pi * body.ticks_per_rad == pytest.approx(h["TICKS_PER_REV"], abs=0.5)
    for name in ("left", "right"):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"wheel_{name}")
        body.data.qpos[m.jnt_qposadr[j]] = 2 * math.pi
    mujoco.mj_forward(m, body.data)
    assert all(abs(t - h["TICKS_PER_REV"]) <= 1 for t in body.encoder_ticks())


def robot(procs, world: str = MAZE, start: str = "0,0") -> tuple[subprocess.Popen, str]:
    """``dpp robot-sim --firmware`` (test_hil's) with the MuJoCo body."""
    return hil_robot(procs, "--body", "physics", world=world, start=start)


@pytest.mark.slow
@needs_tools
def test_drive_reaches_the_fig20_goal_on_the_mujoco_body(built, procs):
    p, port = robot(procs)
    d = run_dpp(*drive_argv(port, *RESOLUTION), timeout=TIMEOUT_S)
    assert d.returncode == 0, d.stderr
    got = json.loads(d.stdout)
    s = summary_of(p)
    assert got["status"] == "reached" and got["trajectory"][-1] == [6, 5]
    assert s["log"] == got["commands"] and s["log"][-1][1] == "STOP"
    phys = s["physics"]
    # no MuJoCo contact of the robot with a wall, ever
    assert phys["contacts"] == {"robot": 0, "object": 0} and phys["touch_s"] == 0, phys
    assert s["collisions"] == 0 and got["collisions"] == 0
    # the true pose is in the cell the firmware and the host say
    assert s["pose"] == s["estimate"] == {"cell": got["robot"]["cell"], "heading": got["robot"]["heading"]}
    # near its cell's centre at the end, and at every rest between moves (how many rests
    # there are depends on how soon the host answers, which the machine's load decides)
    assert phys["cell_offset"]["m"] < 0.1 and phys["rest_offset_max"]["m"] < 0.1, phys


@needs_tools
def test_one_forward_ends_near_the_next_cell_centre(built, procs, tmp_path):
    corridor = tmp_path / "open.txt"
    corridor.write_text(("." * 5 + "\n") * 3)
    p, port = robot(procs, world=str(corridor), start="0,1")
    fd = os.open(port, os.O_RDWR | os.O_NOCTTY)
    tty.setraw(fd)
    host = HostLink(9600)
    drv = Driver(host, FdStream(fd))
    seen: set[RobotState] = set()

    def settled(_events: list) -> bool:
        r = host.latest_report
        if r is not None:
            seen.add(r.state)
        return RobotState.MOVING in seen and r is not None and r.state == RobotState.IDLE

    try:
        host.hello(time.monotonic())
        drv.run_until(lambda ev: host.ready, 60)
        host.send_command(Cmd(Op.FORWARD, 1), time.monotonic())
        drv.run_until(settled, 60)
        with contextlib.suppress(TimeoutError):  # the wheels come to rest
            drv.run_until(lambda ev: False, 0.5)
        host.send_command(Cmd(Op.STOP), time.monotonic())
        drv.run_until(lambda ev: host.pending is None, 60)
    finally:
        os.close(fd)
    p.send_signal(signal.SIGTERM)
    s = summary_of(p)
    assert s["log"][0] == [1, "FORWARD", 1, "ok"]
    assert s["pose"] == s["estimate"] == {"cell": [1, 1], "heading": "E"}, s
    off = s["physics"]["cell_offset"]
    assert off["m"] < 0.005 and off["deg"] < 1.0, off
    assert s["physics"]["contacts"]["robot"] == 0
