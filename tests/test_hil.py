"""Hardware in the loop: the firmware image (``make -C firmware``) in simavr's
atmega1280 core behind ``dpp robot-sim --firmware``, driven by ``dpp drive`` over a
pseudo-terminal at 9,600 baud with faults on the line."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
import tty
from pathlib import Path

import pytest

from dplusplus.link import AckStatus, Cmd, HostLink, Op, RobotState
from dplusplus.link.transport import Driver, FdStream
from dplusplus.system.hil import tools_missing
from dplusplus.world.grid import UNKNOWN
from dplusplus.world.io import data_path, load_map
from helpers import drive_argv, robot_sim_argv, run_dpp, start_robot_sim

REPO = Path(__file__).resolve().parents[1]
FW = REPO / "firmware"
ELF = FW / "build" / "dpp_robot.elf"
MAZE = str(data_path("fig20_maze.txt"))
TIMEOUT_S = 240
#: The firmware's ADC steps make a long-range reading up to about 2 cm long; the host's
#: occupancy grid allows for it by itself, so this exercises the expert's override.
RESOLUTION = ["--range-tolerance", "2.5"]

needs_tools = pytest.mark.skipif(
    bool(tools_missing()), reason=f"HIL needs avr-gcc and simavr: missing {tools_missing()}"
)


def robot(
    procs, *argv: str, world: str = MAZE, start: str = "0,0", heading: str = "E"
) -> tuple[subprocess.Popen, str]:
    """``dpp robot-sim --pty --firmware`` on ``world``, started: the process and its device."""
    return start_robot_sim(
        procs,
        *robot_sim_argv("--pty", "--firmware", str(ELF), *argv, world=world, start=start, heading=heading),
        timeout=TIMEOUT_S,
    )


def linked(port: str, **link: object) -> tuple[int, HostLink, Driver]:
    """A host link at 9,600 baud (``link``: HostLink's options) over the robot's device, opened
    raw, once HELLO has made it ready: the descriptor (the caller closes it), the link, its driver."""
    fd = os.open(port, os.O_RDWR | os.O_NOCTTY)
    try:
        tty.setraw(fd)
        host = HostLink(9600, **link)
        drv = Driver(host, FdStream(fd))
        host.hello(time.monotonic())
        drv.run_until(lambda ev: host.ready, 60)
    except BaseException:
        os.close(fd)
        raise
    return fd, host, drv


def summary_of(p: subprocess.Popen) -> dict:
    try:
        out, err = p.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=60)
    assert p.returncode == 0 and "Traceback" not in err, err
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.firmware
@needs_tools
def test_the_image_fits_with_room_to_spare(built):
    flash = re.search(r"Program:\s+(\d+) bytes", built)
    ram = re.search(r"Data:\s+(\d+) bytes", built)
    assert flash and ram, built
    assert int(flash.group(1)) < 128 * 1024 // 2 and int(ram.group(1)) < 8 * 1024 // 2


@pytest.mark.slow
@pytest.mark.firmware
@needs_tools
def test_drive_reaches_the_fig20_goal_through_faults(built, procs):
    p, port = robot(procs, "--faults", "drop=0.1,flip=0.01,outage=3@4", "--seed", "3")
    d = run_dpp(*drive_argv(port, *RESOLUTION), timeout=TIMEOUT_S)
    assert d.returncode == 0, d.stderr
    got = json.loads(d.stdout)
    s = summary_of(p)
    assert got["status"] == "reached" and got["trajectory"][-1] == [6, 5]
    assert s["log"] == got["commands"]  # each command once, in order
    assert s["log"][-1][1] == "STOP" and s["stop_received"]
    assert s["collisions"] == 0 and got["collisions"] == 0
    # the body really is where the firmware and the host say
    assert s["pose"] == s["estimate"] == {"cell": got["robot"]["cell"], "heading": got["robot"]["heading"]}
    assert got["link"]["outages"] >= 1 and got["link"]["retransmissions"] > 0
    assert got["link"]["crc_errors"] + got["link"]["garbage_bytes"] > 0
    assert s["firmware"]["sim_time_s"] > 5 and s["firmware"]["pwm"] == [0, 0]


#: A 9x7 serpentine: every turn of it puts a wall corner on a 45-degree beam, where the
#: ADC's long readings used to be blamed on the diagonal cell.
SERPENTINE = """type octile
height 7
width 9
map
@@@@@@@@@
@.@...@.@
@.@.@.@.@
@.@.@.@.@
@.@.@.@.@
@...@...@
@@@@@@@@@
"""


@pytest.mark.slow
@pytest.mark.firmware
@needs_tools
def test_drive_reaches_through_the_adc_s_rounding_without_a_range_tolerance(built, procs, tmp_path):
    """The occupancy grid's hit region takes the firmware's ADC-long readings as they
    are: no ``--range-tolerance``, and every cell the host learnt is true."""
    maze = tmp_path / "maze.map"
    maze.write_text(SERPENTINE)
    p, port = robot(procs, world=str(maze), start="1,1", heading="S")
    out = tmp_path / "learnt.yaml"
    argv = drive_argv(port, "--knowledge-out", str(out), size="9x7", start="1,1", heading="S", goal="7,1")
    d = run_dpp(*argv, timeout=TIMEOUT_S)
    assert d.returncode == 0, d.stderr
    got = json.loads(d.stdout)
    s = summary_of(p)
    assert got["status"] == "reached" and got["trajectory"][-1] == [7, 1]
    assert s["collisions"] == 0 and got["collisions"] == 0
    truth = load_map(str(maze)).state
    learnt = load_map(str(out)).state
    seen = learnt != UNKNOWN
    assert seen.sum() > 20 and (learnt[seen] == truth[seen]).all()


@pytest.mark.slow
@pytest.mark.firmware
@needs_tools
def test_a_long_outage_stops_the_wheels(built, procs, tmp_path):
    """A FORWARD of eight cells down an open corridor, then the line goes dead: the
    firmware's watchdog, not the end of the motion, takes the PWM to zero a second
    (simulated time) after the last byte it heard."""
    corridor = tmp_path / "corridor.txt"
    corridor.write_text(("." * 12 + "\n") * 3)
    p, port = robot(procs, world=str(corridor), start="0,1")
    fd, host, drv = linked(port)
    try:
        host.send_command(Cmd(Op.FORWARD, 8), time.monotonic())
        drv.run_until(lambda ev: host.pending is None, 60)
        # the host falls silent (no PING, nothing): the silence is what is tested, its length below
        time.sleep(6.0)
    finally:
        os.close(fd)
    p.send_signal(signal.SIGTERM)
    s = summary_of(p)
    fw = s["firmware"]
    assert s["log"] == [[1, "FORWARD", 8, "ok"]]
    assert s["state"] == "stopped" and s["watchdog_stops"] == 1 and fw["pwm"] == [0, 0], s
    # the wheels ran on into the silence for the watchdog's second (and a control period)
    assert 0.9 <= fw["max_silent_drive_s"] <= 1.1, fw
    assert fw["longest_silence_s"] >= 1.5, fw
    assert 1 <= s["pose"]["cell"][0] < 8 and s["pose"]["cell"] == s["estimate"]["cell"], s


@pytest.mark.slow
@pytest.mark.firmware
@needs_tools
def test_a_forward_over_the_map_s_edge_is_bumped_and_the_pose_stays(built, procs, tmp_path):
    """The rangers see nothing past the map's edge, so the firmware accepts the FORWARD;
    the body's wheels stall at the edge, and the firmware backs off to its cell and
    reports bumped: its REPORT's cell is where the body is."""
    corridor = tmp_path / "corridor.txt"
    corridor.write_text("....\n")
    p, port = robot(procs, world=str(corridor), start="3,0")
    fd, host, drv = linked(port, keepalive=0.2)
    try:
        host.send_command(Cmd(Op.FORWARD, 1), time.monotonic())
        drv.run_until(lambda ev: host.pending is None, 60)

        def shown_done(ev) -> bool:
            rep = host.latest_report
            return rep is not None and rep.last_cmd_seq == 1 and rep.state == RobotState.IDLE

        drv.run_until(shown_done, 60)
        report = host.latest_report
        host.send_command(Cmd(Op.STOP, 0), time.monotonic())
        drv.run_until(lambda ev: host.pending is None, 60)
    finally:
        os.close(fd)
    p.send_signal(signal.SIGTERM)
    s = summary_of(p)
    assert host.log[0] == (1, Cmd(Op.FORWARD, 1), AckStatus.BUMPED)  # accepted, then amended
    assert report is not None and report.last_status == AckStatus.BUMPED
    assert (report.x, report.y) == (3, 0)
    assert s["collisions"] >= 1 and s["log"][0] == [1, "FORWARD", 1, "bumped"]
    assert s["pose"]["cell"] == s["estimate"]["cell"] == [3, 0], s


@pytest.mark.slow
@pytest.mark.firmware
@needs_tools
def test_swapped_size_against_the_firmware_is_not_reached(built, procs, tmp_path):
    """``dpp drive --size 5x10`` against the firmware on a 10x5 map: the wheels stall at the
    robot's edge, the firmware reports bumped and keeps its cell, so the goal (4, 9) that
    its map does not have is never reached."""
    wide = tmp_path / "wide.txt"
    wide.write_text(("." * 10 + "\n") * 5)
    p, port = robot(procs, world=str(wide))
    d = run_dpp(
        *drive_argv(port, *RESOLUTION, "--max-steps", "12", size="5x10", goal="4,9"), timeout=TIMEOUT_S
    )
    got = json.loads(d.stdout)
    s = summary_of(p)
    assert got["status"] != "reached" and d.returncode not in (0, 2, 70), (d.returncode, d.stderr)
    assert "bumped" in [c[3] for c in got["commands"]] and s["log"] == got["commands"]
    assert s["pose"]["cell"] == s["estimate"]["cell"] == got["robot"]["cell"], s
    x, y = got["robot"]["cell"]
    assert 0 <= x < 10 and 0 <= y < 5


def test_firmware_option_errors_are_one_line(tmp_path):
    d = run_dpp(*robot_sim_argv("--pty", "--firmware", str(tmp_path / "nope.elf")), timeout=60)
    assert d.returncode == 2 and "Traceback" not in d.stderr
    assert [line for line in d.stderr.splitlines() if not line.startswith("dpp: compiling")] == [
        line for line in d.stderr.splitlines() if "--firmware" in line
    ]


@pytest.mark.firmware
@needs_tools
def test_a_forged_command_s_seq_is_not_taken_as_the_host_s_duplicate(built, procs):
    """A CMD with a good CRC and the robot's next seq gets in first: the host's own command
    with that seq is answered ``conflict`` (not a duplicate's ``ok``) and not executed."""
    from dplusplus.link.framing import wrap
    from dplusplus.link.messages import encode

    p, port = robot(procs)
    fd, host, drv = linked(port, keepalive=0.2)
    try:
        os.write(fd, wrap(encode(Cmd(Op.LEFT, 1), 1, 0)))  # the forgery, seq 1
        drv.run_until(lambda ev: host.latest_report is not None and host.latest_report.last_cmd_seq == 1, 60)
        seq = host.send_command(Cmd(Op.RIGHT, 1), time.monotonic())
        drv.run_until(lambda ev: host.pending is None, 60)
    finally:
        os.close(fd)
    p.send_signal(signal.SIGTERM)
    s = summary_of(p)
    assert seq == 1 and host.log == [(1, Cmd(Op.RIGHT, 1), AckStatus.CONFLICT)]
    assert [entry[:2] for entry in s["log"]] == [[1, "LEFT"]]  # the forgery ran, the RIGHT did not


#: A signing key for the signed-link runs (docs/protocol.md 4.6's example key).
KEY = bytes(range(32))


@pytest.mark.slow
@pytest.mark.firmware
@needs_tools
def test_a_signed_drive_against_the_firmware_reaches_the_goal(built, procs, tmp_path):
    """The key provisioned into the firmware's EEPROM and ``dpp drive``'s key file sign the
    link both ways: the Fig. 20 run reaches through drops (each retransmission signed
    afresh) with nothing refused on either side, and an unsigned host is not heard."""
    key = tmp_path / "link.key"
    key.write_text(KEY.hex() + "\n")
    p, port = robot(procs, "--key-file", str(key), "--faults", "drop=0.15", "--seed", "5")
    unsigned = run_dpp(*drive_argv(port, "--link-timeout", "2"), timeout=TIMEOUT_S)
    assert unsigned.returncode == 6, unsigned.stderr  # the keyed firmware does not answer it
    d = run_dpp(*drive_argv(port, *RESOLUTION, "--key-file", str(key)), timeout=TIMEOUT_S)
    assert d.returncode == 0, d.stderr
    got = json.loads(d.stdout)
    s = summary_of(p)
    assert got["status"] == "reached" and got["trajectory"][-1] == [6, 5]
    assert s["log"] == got["commands"] and s["stop_received"]
    assert got["link"]["retransmissions"] > 0
    assert got["link"]["unsigned"] == got["link"]["bad_macs"] == got["link"]["replays"] == 0
    refused = s["firmware"]["refused"]
    assert refused["unsigned"] > 0 and refused["bad_macs"] == refused["replays"] == 0
    # MACs run a slice a pass: a control step (10 ms, on millis()'s 1.024 ms ticks) is held
    # back by at most a slice and the loop's other work, not by a whole MAC (about 9 ms)
    assert 9.5 <= s["firmware"]["control_gap_max_ms"] <= 13.0, s["firmware"]


@pytest.mark.firmware
@needs_tools
def test_the_keyed_firmware_refuses_unsigned_forged_and_replayed_frames(built, procs, tmp_path):
    """Each is counted by the firmware (unsigned, bad_macs, replays) and none is executed:
    the host's own signed command afterwards is the first the firmware runs."""
    from dplusplus.link.framing import wrap
    from dplusplus.link.messages import Ping, encode
    from dplusplus.link.signing import Signer

    key = tmp_path / "link.key"
    key.write_text(KEY.hex())
    p, port = robot(procs, "--key-file", str(key))
    fd, host, drv = linked(port, keepalive=0.2, signer=Signer(KEY, wall_clock=time.time))
    try:
        os.write(fd, wrap(encode(Cmd(Op.LEFT, 1), 1, 0)))  # unsigned
        os.write(fd, wrap(Signer(bytes(32), wall_clock=time.time).sign(encode(Cmd(Op.LEFT, 1), 1, 0))))
        ping = Signer(KEY, wall_clock=time.time).sign(encode(Ping(7), 0, 0))
        os.write(fd, wrap(ping))  # good: accepted (a PONG)
        os.write(fd, wrap(ping))  # the same bytes again: a replay
        seq = host.send_command(Cmd(Op.RIGHT, 1), time.monotonic())
        drv.run_until(lambda ev: host.pending is None, 60)
        time.sleep(0.2)  # a few harness steps, so its counters are read after the last frame
    finally:
        os.close(fd)
    p.send_signal(signal.SIGTERM)
    s = summary_of(p)
    assert seq == 1 and host.log == [(1, Cmd(Op.RIGHT, 1), AckStatus.OK)]
    assert [entry[:2] for entry in s["log"]] == [[1, "RIGHT"]]
    assert s["firmware"]["refused"] == {"unsigned": 1, "bad_macs": 1, "replays": 1}
    assert host.stats.bad_macs == host.stats.replays == host.stats.unsigned == 0


def test_a_key_longer_than_the_firmware_s_eeprom_holds_is_one_line(tmp_path):
    key = tmp_path / "long.key"
    key.write_text("ab" * 65)
    d = run_dpp(*robot_sim_argv("--pty", "--firmware", str(ELF), "--key-file", str(key)), timeout=60)
    assert d.returncode == 2 and d.stderr.count("\n") == 1 and "--key-file" in d.stderr and "64" in d.stderr
